//! The unit of an IGES file, checked from its global section before Open CASCADE reads it.
//!
//! OCCT replaces a missing or invalid unit flag (global parameter 14) by inches when the
//! file names no unit either (parameter 15), without an error. A guessed unit scales the
//! whole model by 25.4 when the guess is wrong, so such a header is refused here. Records
//! are the fixed 80-column lines of IGES 5.3 §2.1, with or without line ends (some writers
//! put the whole file on one line); parameters follow §2.2.3 (delimiters from parameters
//! 1 and 2, Hollerith strings `nH…`).

/// IGES unit flags 1–11 (IGES 5.3 table 3) and their names.
const UNITS: &[(i64, &[&str])] = &[
    (1, &["IN", "INCH"]),
    (2, &["MM"]),
    (4, &["FT"]),
    (5, &["MI"]),
    (6, &["M"]),
    (7, &["KM"]),
    (8, &["MIL"]),
    (9, &["UM"]),
    (10, &["CM"]),
    (11, &["UIN"]),
];

/// Bytes of the file looked at: the start and global sections come first.
pub(crate) const HEAD_BYTES: usize = 1 << 20;

/// Checks the unit of the global section of `head` (the file's first bytes): `Err` with
/// the reason when the file states no usable unit, `Ok` otherwise (also when the global
/// section cannot be found in `head`: OCCT's own checks then apply).
pub(crate) fn check_unit(head: &[u8]) -> Result<(), String> {
    let Some(global) = global_section(head) else {
        return Ok(());
    };
    let params = parameters(&global);
    let flag_text = params.get(13).map(|s| s.trim()).unwrap_or("");
    let name = params
        .get(14)
        .map(|s| s.trim().to_ascii_uppercase())
        .unwrap_or_default();
    let flag: Option<i64> = if flag_text.is_empty() {
        None
    } else {
        flag_text.parse().ok()
    };
    let known_flag = flag.filter(|f| (1..=11).contains(f));
    let named = UNITS
        .iter()
        .any(|(_, names)| names.iter().any(|n| *n == name));
    match known_flag {
        Some(3) if name.is_empty() => Err(
            "IGES global section: unit flag 3 (unit given by name) but no unit name (parameter \
             15); the coordinates' unit is unknown"
                .into(),
        ),
        Some(_) => Ok(()),
        None if named => Ok(()),
        None => Err(format!(
            "IGES global section: no valid unit: unit flag (parameter 14) is {} and the unit \
             name (parameter 15) is {}; refusing to guess the unit (Open CASCADE would assume \
             inches)",
            if flag_text.is_empty() {
                "empty".to_string()
            } else {
                format!("\"{flag_text}\"")
            },
            if name.is_empty() {
                "empty".to_string()
            } else {
                format!("\"{name}\"")
            }
        )),
    }
}

/// The 80-column records of `head`.
fn records(head: &[u8]) -> Vec<&[u8]> {
    let text = head;
    let has_newlines = text.iter().take(400).any(|&b| b == b'\n');
    if has_newlines {
        text.split(|&b| b == b'\n')
            .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
            .collect()
    } else {
        text.chunks(80).collect()
    }
}

/// Columns 1–72 of the `G` records, joined.
fn global_section(head: &[u8]) -> Option<String> {
    let mut out = String::new();
    let mut seen = false;
    for r in records(head) {
        if r.len() < 73 {
            continue;
        }
        match r[72] {
            b'G' => {
                seen = true;
                out.push_str(&String::from_utf8_lossy(&r[..72]));
            }
            b'D' | b'P' | b'T' if seen => break,
            _ => {}
        }
    }
    seen.then_some(out)
}

/// The global parameters, Hollerith strings decoded, up to the record delimiter.
fn parameters(g: &str) -> Vec<String> {
    let chars: Vec<char> = g.chars().collect();
    let mut pd = ',';
    let mut rd = ';';
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    // Parameters 1 and 2 may change the delimiters: `1Hx` each, or empty for the default.
    for k in 0..2 {
        if i + 2 < chars.len() && chars[i] == '1' && chars[i + 1] == 'H' {
            let d = chars[i + 2];
            if k == 0 {
                pd = d;
            } else {
                rd = d;
            }
            out.push(d.to_string());
            i += 3;
        } else {
            out.push(String::new());
        }
        if i < chars.len() && (chars[i] == pd || chars[i] == rd) {
            if chars[i] == rd {
                return out;
            }
            i += 1;
        }
    }
    let mut cur = String::new();
    while i < chars.len() {
        let c = chars[i];
        if c == pd || c == rd {
            out.push(std::mem::take(&mut cur));
            if c == rd {
                return out;
            }
            i += 1;
            continue;
        }
        if c == 'H' && !cur.is_empty() && cur.trim().chars().all(|d| d.is_ascii_digit()) {
            let n: usize = cur.trim().parse().unwrap_or(0);
            let s: String = chars.iter().skip(i + 1).take(n).collect();
            i += 1 + n;
            cur = s;
            continue;
        }
        cur.push(c);
        i += 1;
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(global: &str) -> Vec<u8> {
        let mut out = String::new();
        out.push_str(&format!("{:72}S{:7}\n", "", 1));
        for (i, chunk) in global.as_bytes().chunks(72).enumerate() {
            out.push_str(&format!(
                "{:72}G{:7}\n",
                String::from_utf8_lossy(chunk),
                i + 1
            ));
        }
        out.push_str(&format!("{:72}D{:7}\n", "     110", 1));
        out.into_bytes()
    }

    #[test]
    fn good_units_pass() {
        let g = "1H,,1H;,4HSEND,5HF.IGS,3HSYS,3HPRE,32,38,6,308,15,,1.0,2,2HMM,1,0.01,\
                 13H010101.000000,1E-07,100.0,,,11,0;";
        assert_eq!(check_unit(&file(g)), Ok(()));
        // Default delimiters, unit by name only.
        let g = ",,4HSEND,5HF.IGS,3HSYS,3HPRE,32,38,6,308,15,,1.0,,4HINCH,1,0.01;";
        assert_eq!(check_unit(&file(g)), Ok(()));
        // No global section at all: left to OCCT.
        assert_eq!(check_unit(b"garbage"), Ok(()));
    }

    #[test]
    fn missing_units_are_refused() {
        let g = "1H,,1H;,,16HC:\\My Documents\\,26HRhinoceros ( Sep 24 1998 ),\
                 31HTrout Lake IGES 009 Sep  1 1998,32,38,6,308,15,,1.0D0,0,,1,0.01D0,\
                 13H000403.035850,0.01D0,2.125195984702439D0,,,10,0,13H000403.035850;";
        let e = check_unit(&file(g)).unwrap_err();
        assert!(e.contains("\"0\""), "{e}");
        let g = ",,4HSEND,5HF.IGS,3HSYS,3HPRE,32,38,6,308,15,,1.0,3,,1,0.01;";
        assert!(check_unit(&file(g)).unwrap_err().contains("flag 3"));
    }

    #[test]
    fn records_without_line_ends() {
        let g = "1H,,1H;,,5HF.IGS,3HSYS,3HPRE,32,38,6,308,15,,1.0,2,2HMM,1,0.01;";
        let with = file(g);
        let without: Vec<u8> = with.iter().copied().filter(|&b| b != b'\n').collect();
        assert_eq!(check_unit(&without), Ok(()));
        let bad = "1H,,1H;,,5HF.IGS,3HSYS,3HPRE,32,38,6,308,15,,1.0,0,,1,0.01;";
        let without: Vec<u8> = file(bad).into_iter().filter(|&b| b != b'\n').collect();
        assert!(check_unit(&without).is_err());
    }
}
