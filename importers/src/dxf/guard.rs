//! Checks run on the raw bytes before the DXF parser sees them, and the panic guard around
//! every parser call.
//!
//! The pre-scan tokenises the group-code pairs exactly as acadrust 0.6.8 does (ASCII: a
//! code line and a value line; binary: the sentinel, then 1- or 2-byte codes with typed
//! values) and stops at `0/EOF`, as the parser does. It rejects the files on which the
//! parser would allocate from an unchecked declared count: in HATCH and MPOLYGON records
//! the counts of boundary-path vertices and edges (93), spline-edge knots and control
//! points (95, 96), source objects or fit points (97) and seed points (98); in the DGN
//! line-style components (LSSTROKEPATTERNCOMPONENT, LSPOINTCOMPONENT, LSINTERNALCOMPONENT)
//! the stroke and symbol counts (93); in ASSOCVARIABLE the dependency count (90). Such a
//! count is accepted only when it is not negative and does not exceed the number of pairs
//! left in the file (each counted item needs at least one pair), or is small enough to be
//! harmless (up to [`HARMLESS_COUNT`]). A 160-byte HATCH declaring 10⁹ vertices is
//! therefore refused before the parser reserves 24 GB for it. The scan also counts the
//! records of the ENTITIES section, so that a model space that comes back empty from a
//! non-empty ENTITIES section is recognised.

use crate::ImportError;
use std::cell::{Cell, RefCell};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Once;

/// Declared counts up to this are accepted whatever the file length: the parser's
/// allocation for them stays below a few tens of megabytes.
pub(crate) const HARMLESS_COUNT: i64 = 1 << 16;

/// What the pre-scan learned about a DXF file.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Prescan {
    /// Binary DXF.
    pub binary: bool,
    /// Group-code pairs up to `0/EOF` (or the end of the data).
    pub pairs: usize,
    /// Entity records in the ENTITIES section that belong to model space (no `67/1`),
    /// not counting VERTEX, SEQEND and ATTRIB sub-records.
    pub model_entities: usize,
    /// Whether a HEADER section was present.
    pub has_header: bool,
    /// Whether the data stopped before `0/EOF` (a truncated file).
    pub truncated: bool,
    /// Bytes after the `0/EOF` pair (ignored, like the parser does).
    pub trailing_bytes: usize,
}

/// One group-code pair as the tokenizer sees it.
struct Pair<'a> {
    code: i32,
    /// The value as text (ASCII) or its decoded string/number (binary).
    value: Value<'a>,
}

enum Value<'a> {
    Text(&'a [u8]),
    Int(i64),
    Other,
}

impl Value<'_> {
    fn int(&self) -> Option<i64> {
        match self {
            Value::Int(v) => Some(*v),
            Value::Text(t) => std::str::from_utf8(t).ok()?.trim().parse().ok(),
            Value::Other => None,
        }
    }
}

fn trim_ascii(t: &[u8]) -> &[u8] {
    let start = t
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(t.len());
    let end = t
        .iter()
        .rposition(|b| !b.is_ascii_whitespace())
        .map_or(start, |e| e + 1);
    &t[start..end]
}

const BINARY_SENTINEL: &[u8] = b"AutoCAD Binary DXF\r\n\x1a\x00";

/// Tokeniser over the whole file. Yields pairs until the data ends or cannot be tokenised;
/// [`Tokens::clean_end`] tells the two apart.
struct Tokens<'a> {
    data: &'a [u8],
    pos: usize,
    binary: bool,
    single_byte_codes: bool,
    failed: bool,
}

impl<'a> Tokens<'a> {
    fn new(data: &'a [u8]) -> Tokens<'a> {
        if data.starts_with(BINARY_SENTINEL) {
            let probe = &data[BINARY_SENTINEL.len()..];
            let single = probe.len() >= 2 && probe[0] == 0 && (0x20..0x7F).contains(&probe[1]);
            Tokens {
                data,
                pos: BINARY_SENTINEL.len(),
                binary: true,
                single_byte_codes: single,
                failed: false,
            }
        } else {
            Tokens {
                data,
                pos: 0,
                binary: false,
                single_byte_codes: false,
                failed: false,
            }
        }
    }

    fn line(&mut self) -> Option<&'a [u8]> {
        if self.pos >= self.data.len() {
            return None;
        }
        let rest = &self.data[self.pos..];
        let (line, used) = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => (&rest[..i], i + 1),
            None => (rest, rest.len()),
        };
        self.pos += used;
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }

    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        if end > self.data.len() {
            return None;
        }
        let s = &self.data[self.pos..end];
        self.pos = end;
        Some(s)
    }

    fn next_text(&mut self) -> Option<Pair<'a>> {
        let code_line = self.line()?;
        let code = std::str::from_utf8(code_line)
            .ok()
            .and_then(|s| s.trim().parse::<i32>().ok());
        let Some(code) = code else {
            self.failed = true;
            return None;
        };
        let Some(value) = self.line() else {
            self.failed = true;
            return None;
        };
        Some(Pair {
            code,
            value: Value::Text(value),
        })
    }

    fn next_binary(&mut self) -> Option<Pair<'a>> {
        use acadrust::io::dxf::GroupCodeValueType as T;
        if self.pos >= self.data.len() {
            return None;
        }
        let code = if self.single_byte_codes {
            let b = self.take(1)?[0];
            if b == 255 {
                let Some(c) = self.take(2) else {
                    self.failed = true;
                    return None;
                };
                i16::from_le_bytes([c[0], c[1]]) as i32
            } else {
                b as i32
            }
        } else {
            let Some(c) = self.take(2) else {
                self.failed = true;
                return None;
            };
            i16::from_le_bytes([c[0], c[1]]) as i32
        };
        let value = match T::from_raw_code(code) {
            T::Double => self.take(8).map(|_| Value::Other),
            T::Int16 | T::Byte => self
                .take(2)
                .map(|b| Value::Int(i16::from_le_bytes([b[0], b[1]]) as i64)),
            T::Int32 => self
                .take(4)
                .map(|b| Value::Int(i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64)),
            T::Int64 => self
                .take(8)
                .map(|b| Value::Int(i64::from_le_bytes(b.try_into().unwrap_or([0; 8])))),
            T::Bool => self.take(1).map(|b| Value::Int(b[0] as i64)),
            T::BinaryData => match self.take(1) {
                Some(len) => self.take(len[0] as usize).map(|_| Value::Other),
                None => None,
            },
            _ => {
                let rest = &self.data[self.pos..];
                let end = rest.iter().position(|&b| b == 0);
                let s = &rest[..end.unwrap_or(rest.len())];
                self.pos += s.len() + usize::from(end.is_some());
                Some(Value::Text(s))
            }
        };
        match value {
            Some(value) => Some(Pair { code, value }),
            None => {
                self.failed = true;
                None
            }
        }
    }

    fn next_pair(&mut self) -> Option<Pair<'a>> {
        if self.failed {
            return None;
        }
        if self.binary {
            self.next_binary()
        } else {
            self.next_text()
        }
    }
}

/// Which declared counts of the current record are checked.
fn checked_codes(record: &[u8]) -> &'static [i32] {
    match record {
        b"HATCH" | b"MPOLYGON" => &[93, 95, 96, 97, 98],
        b"LSSTROKEPATTERNCOMPONENT" | b"LSPOINTCOMPONENT" | b"LSINTERNALCOMPONENT" => &[93],
        b"ASSOCVARIABLE" => &[90],
        _ => &[],
    }
}

/// Runs the pre-scan over a DXF file's bytes (see the module docs).
pub(crate) fn prescan(path: &Path, data: &[u8]) -> Result<Prescan, ImportError> {
    let mut toks = Tokens::new(data);
    let mut scan = Prescan {
        binary: toks.binary,
        ..Prescan::default()
    };
    // (pair index, code, value, record type, record handle) of counts to check once the
    // number of pairs is known.
    let mut counts: Vec<(usize, i32, i64, String, Option<String>)> = Vec::new();
    let mut record: Vec<u8> = Vec::new();
    let mut handle: Option<String> = None;
    let mut section: Vec<u8> = Vec::new();
    let mut expect_section_name = false;
    let mut in_entity = false;
    let mut entity_paper = false;
    let mut saw_eof = false;
    while let Some(pair) = toks.next_pair() {
        let index = scan.pairs;
        scan.pairs += 1;
        if pair.code == 0 {
            if in_entity && !entity_paper {
                scan.model_entities += 1;
            }
            in_entity = false;
            record = match &pair.value {
                Value::Text(t) => trim_ascii(t).to_vec(),
                _ => Vec::new(),
            };
            handle = None;
            if record == b"EOF" {
                saw_eof = true;
                break;
            }
            if record == b"SECTION" {
                expect_section_name = true;
            } else if record == b"ENDSEC" {
                section.clear();
            } else if section == b"ENTITIES"
                && !matches!(record.as_slice(), b"VERTEX" | b"SEQEND" | b"ATTRIB")
            {
                in_entity = true;
                entity_paper = false;
            }
            continue;
        }
        if expect_section_name && pair.code == 2 {
            if let Value::Text(t) = &pair.value {
                section = trim_ascii(t).to_vec();
                if section == b"HEADER" {
                    scan.has_header = true;
                }
            }
            expect_section_name = false;
            continue;
        }
        if pair.code == 5 {
            if let Value::Text(t) = &pair.value {
                handle = Some(String::from_utf8_lossy(trim_ascii(t)).into_owned());
            }
        }
        if in_entity && pair.code == 67 && pair.value.int() == Some(1) {
            entity_paper = true;
        }
        if checked_codes(&record).contains(&pair.code) {
            if let Some(v) = pair.value.int() {
                // The parser reads these through a 32-bit accessor; wider values become 0.
                if i32::try_from(v).is_ok() {
                    counts.push((
                        index,
                        pair.code,
                        v,
                        String::from_utf8_lossy(&record).into_owned(),
                        handle.clone(),
                    ));
                }
            }
        }
    }
    if in_entity && !entity_paper {
        scan.model_entities += 1;
    }
    scan.truncated = !saw_eof;
    if saw_eof {
        scan.trailing_bytes = data.len().saturating_sub(toks.pos);
    }
    for (index, code, value, rec, handle) in counts {
        let left = (scan.pairs - index - 1) as i64;
        if value < 0 || (value > left && value > HARMLESS_COUNT) {
            let entity = Some(match handle {
                Some(h) => format!("{rec} #{h}"),
                None => rec,
            });
            return Err(ImportError::invalid(
                path,
                entity,
                format!(
                    "group {code} declares a count of {value}, but only {left} group pairs follow in the file; refusing to read it"
                ),
            ));
        }
    }
    Ok(scan)
}

thread_local! {
    /// Depth of [`guarded`] calls on this thread: while positive, panics are not printed.
    static QUIET: Cell<u32> = const { Cell::new(0) };
    /// The message and location of the last quiet panic on this thread.
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

static HOOK: Once = Once::new();

/// Installs, once per process, a panic hook that keeps panics inside [`guarded`] off
/// stderr (recording them for the error message instead) and hands every other panic to
/// the hook that was installed before.
fn install_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if QUIET.with(|q| q.get()) > 0 {
                let msg = if let Some(s) = info.payload().downcast_ref::<&str>() {
                    (*s).to_string()
                } else if let Some(s) = info.payload().downcast_ref::<String>() {
                    s.clone()
                } else {
                    "panic".to_string()
                };
                let at = info
                    .location()
                    .map(|l| format!(" at {}:{}", l.file(), l.line()))
                    .unwrap_or_default();
                LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{msg}{at}")));
            } else {
                previous(info);
            }
        }));
    });
}

/// Runs `f`, turning a panic into `Err` with the panic's message and location, without
/// printing it.
pub(crate) fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    install_hook();
    QUIET.with(|q| q.set(q.get() + 1));
    LAST_PANIC.with(|p| p.borrow_mut().take());
    let r = catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(q.get() - 1));
    r.map_err(|_| {
        LAST_PANIC
            .with(|p| p.borrow_mut().take())
            .unwrap_or_else(|| "panic".to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ascii(pairs: &[(i32, &str)]) -> Vec<u8> {
        let mut s = String::new();
        for (c, v) in pairs {
            s.push_str(&format!("{c}\n{v}\n"));
        }
        s.into_bytes()
    }

    #[test]
    fn counts_model_space_entities_and_stops_at_eof() {
        let mut data = ascii(&[
            (0, "SECTION"),
            (2, "ENTITIES"),
            (0, "LINE"),
            (8, "0"),
            (0, "LINE"),
            (67, "1"),
            (0, "POLYLINE"),
            (0, "VERTEX"),
            (0, "SEQEND"),
            (0, "ENDSEC"),
            (0, "EOF"),
        ]);
        data.extend_from_slice(b"garbage after the end\n");
        let s = prescan(Path::new("t.dxf"), &data).unwrap();
        assert_eq!(s.model_entities, 2);
        assert!(!s.truncated && !s.has_header);
        assert_eq!(s.trailing_bytes, 22);
    }

    #[test]
    fn refuses_huge_declared_hatch_count() {
        let data = ascii(&[
            (0, "SECTION"),
            (2, "ENTITIES"),
            (0, "HATCH"),
            (5, "2F"),
            (91, "1"),
            (92, "2"),
            (72, "0"),
            (73, "1"),
            (93, "1000000000"),
            (0, "ENDSEC"),
            (0, "EOF"),
        ]);
        let e = prescan(Path::new("t.dxf"), &data).unwrap_err().to_string();
        assert!(e.contains("HATCH #2F") && e.contains("1000000000"), "{e}");
        let ok = ascii(&[
            (0, "SECTION"),
            (2, "ENTITIES"),
            (0, "HATCH"),
            (93, "4"),
            (0, "ENDSEC"),
            (0, "EOF"),
        ]);
        assert!(prescan(Path::new("t.dxf"), &ok).is_ok());
        let negative = ascii(&[(0, "HATCH"), (98, "-5"), (0, "EOF")]);
        assert!(prescan(Path::new("t.dxf"), &negative).is_err());
    }

    #[test]
    fn binary_tokens() {
        let mut data = BINARY_SENTINEL.to_vec();
        // R13+ layout: 2-byte codes.
        let mut put = |code: i16, v: &[u8]| {
            data.extend_from_slice(&code.to_le_bytes());
            data.extend_from_slice(v);
        };
        put(0, b"SECTION\0");
        put(2, b"ENTITIES\0");
        put(0, b"HATCH\0");
        put(93, &2_000_000_000i32.to_le_bytes());
        put(0, b"EOF\0");
        let e = prescan(Path::new("b.dxf"), &data).unwrap_err().to_string();
        assert!(e.contains("2000000000"), "{e}");
    }

    #[test]
    fn guarded_catches_quietly() {
        let r: Result<(), String> = guarded(|| panic!("boom {}", 7));
        let msg = r.unwrap_err();
        assert!(msg.starts_with("boom 7 at "), "{msg}");
        assert_eq!(guarded(|| 3), Ok(3));
    }
}
