//! Hostile and broken SVG input: truncated and byte-flipped copies of the corpus, deep
//! nesting, `<use>` bombs and cycles, huge numbers. Every case ends in a `Drawing` or an
//! `ImportError` naming the file; none panics or runs away.

mod svg_support;

use qdconvert_importers::svg::parse_svg;
use qdconvert_importers::{ImportError, StrokeMode};
use std::path::Path;
use std::time::{Duration, Instant};
use svg_support::*;

const SOURCE: &str = "case.svg";

/// Parses in every stroke mode; fails the test on a panic and returns the outline result.
fn run(text: &str) -> Result<(), String> {
    let mut first = None;
    for mode in [
        StrokeMode::Outline,
        StrokeMode::Centerline,
        StrokeMode::Ignore,
    ] {
        let r = std::panic::catch_unwind(|| parse_svg(text, Path::new(SOURCE), &opts(mode)));
        let r = r.unwrap_or_else(|_| {
            panic!(
                "panic on input ({mode:?}):\n{}",
                text.chars().take(400).collect::<String>()
            )
        });
        let r = match r {
            Ok(d) => {
                for e in &d.curves {
                    e.curve
                        .validate()
                        .unwrap_or_else(|err| panic!("invalid curve {err} from\n{text}"));
                }
                Ok(())
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.starts_with(SOURCE),
                    "error does not name the file: {msg}"
                );
                Err(msg)
            }
        };
        first.get_or_insert(r);
    }
    first.unwrap()
}

fn expect_err(text: &str, needle: &str) {
    match run(text) {
        Ok(()) => {
            panic!(
                "accepted, expected an error with {needle:?}:\n{}",
                text.chars().take(300).collect::<String>()
            )
        }
        Err(m) => assert!(m.contains(needle), "error {m:?} lacks {needle:?}"),
    }
}

/// A small deterministic generator (64-bit LCG) for the fuzzed copies.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
}

#[test]
fn truncated_corpus_files() {
    let mut errors = 0;
    let mut cases = 0;
    for p in corpus_svgs() {
        let text = std::fs::read_to_string(&p).unwrap();
        let n = text.len();
        for k in 0..32 {
            let mut cut = n * k / 32;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            cases += 1;
            if run(&text[..cut]).is_err() {
                errors += 1;
            }
        }
    }
    // a cut inside the document is malformed XML: nearly all of them fail
    assert!(
        errors * 10 >= cases * 9,
        "{errors} errors in {cases} truncations"
    );
}

#[test]
fn byte_flipped_corpus_files() {
    let mut rng = Lcg(0x0005_eed0_f5a5);
    let mut outcomes = [0usize; 2];
    let interesting = b"<>/=\"' #.-+eE0123456789MmLlAaZzCcQqSsTtHhVv,;:()";
    for p in corpus_svgs() {
        let bytes = std::fs::read(&p).unwrap();
        for _ in 0..48 {
            let mut b = bytes.clone();
            let flips = 1 + rng.next() % 4;
            for _ in 0..flips {
                let at = (rng.next() as usize) % b.len();
                b[at] = if rng.next() % 2 == 0 {
                    interesting[(rng.next() as usize) % interesting.len()]
                } else {
                    (rng.next() & 0xff) as u8
                };
            }
            let text = String::from_utf8_lossy(&b);
            outcomes[usize::from(run(&text).is_err())] += 1;
        }
    }
    assert!(
        outcomes[0] > 0 && outcomes[1] > 0,
        "expected both readable and refused variants: {outcomes:?}"
    );
}

#[test]
fn broken_files_on_disk() {
    let dir = std::env::temp_dir().join(format!("qdconvert-svg-robustness-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases: [(&str, &[u8], &str); 4] = [
        (
            "latin1.svg",
            b"<svg xmlns=\"http://www.w3.org/2000/svg\"><title>\xe9</title></svg>",
            "not UTF-8",
        ),
        ("packed.svg", b"\x1f\x8b\x08\x00\x00\x00", "svgz"),
        ("empty.svg", b"", "malformed XML"),
        ("html.svg", b"<html><body/></html>", "not <svg>"),
    ];
    for (name, bytes, needle) in cases {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = qdconvert_importers::read(&p, &opts(StrokeMode::Outline)).expect_err(name);
        let msg = e.to_string();
        assert!(msg.contains(name) && msg.contains(needle), "{msg}");
        assert!(matches!(e, ImportError::Invalid { .. }), "{e:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn svg(body: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm" viewBox="0 0 10 10">{body}</svg>"#
    )
}

#[test]
fn deep_nesting_is_refused() {
    let n = 500_000;
    let text = svg(&format!(
        "{}<rect width=\"1\" height=\"1\"/>{}",
        "<g>".repeat(n),
        "</g>".repeat(n)
    ));
    expect_err(&text, "nested more than");
    // definitions nested as deep are only scanned, never drawn: no error, no overflow
    let text = svg(&format!(
        "<defs>{}<linearGradient/>{}</defs><rect width=\"1\" height=\"1\"/>",
        "<g>".repeat(n),
        "</g>".repeat(n)
    ));
    run(&text).unwrap();
    // moderate nesting is fine
    let text = svg(&format!(
        "{}<rect width=\"1\" height=\"1\"/>{}",
        "<g>".repeat(100),
        "</g>".repeat(100)
    ));
    run(&text).unwrap();
}

#[test]
fn use_bombs_cycles_and_chains() {
    // 10^12 instances: refused by the rendering cap, quickly
    let mut body = String::from(r#"<defs><rect id="l0" width="1" height="1"/>"#);
    for k in 1..=12 {
        body.push_str(&format!(r#"<g id="l{k}">"#));
        for _ in 0..10 {
            body.push_str(&format!(r##"<use href="#l{}"/>"##, k - 1));
        }
        body.push_str("</g>");
    }
    body.push_str(r##"</defs><use href="#l12"/>"##);
    let t = Instant::now();
    expect_err(&svg(&body), "elements to draw");
    assert!(
        t.elapsed() < Duration::from_secs(60),
        "the cap took {:?}",
        t.elapsed()
    );

    expect_err(
        &svg(r##"<use id="u" href="#u"/>"##),
        "use#u: cyclic <use> reference to #u",
    );
    expect_err(
        &svg(r##"<g id="a"><rect width="1" height="1"/><use href="#a"/></g>"##),
        "cyclic <use>",
    );
    expect_err(
        &svg(
            r##"<defs><g id="a"><use href="#b"/></g><g id="b"><use href="#a"/></g></defs><use href="#a"/>"##,
        ),
        "cyclic <use>",
    );
    let mut chain = String::from(r#"<defs><rect id="u0" width="1" height="1"/>"#);
    for k in 1..=40 {
        chain.push_str(&format!(r##"<use id="u{k}" href="#u{}"/>"##, k - 1));
    }
    chain.push_str(r##"</defs><use href="#u40"/>"##);
    expect_err(&svg(&chain), "chained more than");
}

#[test]
fn huge_and_bad_numbers() {
    // drawn up to the error, as SVG renderers do: here nothing but the move-to
    let d = parse_svg(
        &svg(r#"<path id="p" d="M 0 0 L 1e999 0" stroke="black"/>"#),
        Path::new(SOURCE),
        &opts(StrokeMode::Outline),
    )
    .unwrap();
    assert!(d.curves.is_empty());
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("path#p: bad path data at byte 8: invalid or non-finite number")),
        "{:?}",
        d.report.warnings
    );
    expect_err(
        &svg(r#"<path id="p" d="M 1e308 0 L -1e308 5" transform="scale(10)" fill="black"/>"#),
        "overflow",
    );
    expect_err(
        &svg(r#"<rect width="1e999" height="1"/>"#),
        "bad length in attribute width",
    );
    expect_err(
        &svg(r#"<g transform="scale(1e300) scale(1e300)"><rect width="1" height="1"/></g>"#),
        "not finite",
    );
    expect_err(
        &svg(r#"<g transform="rotate(30"><rect width="1" height="1"/></g>"#),
        "bad transform",
    );
    expect_err(
        &svg(r#"<polygon points="1 2 3"/>"#),
        "odd number of coordinates",
    );
    expect_err(
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 0 10"/>"#,
        "bad viewBox",
    );
    // a stroke far wider than the coordinates can hold
    let _ = run(&svg(
        r#"<path d="M 0 0 C 1e300 1e300 -1e300 1e300 1 0" stroke="black" stroke-width="1e300"/>"#,
    ));
    // tiny and huge but finite drawings read
    run(&svg(r#"<path d="M 1e-300 0 L 2e-300 1e-300 L 0 2e-300 Z" stroke="black" stroke-width="1e-300"/>"#)).unwrap();
    run(&svg(
        r#"<path d="M 1e150 0 L 2e150 1e150 L 0 2e150 Z" stroke="black" stroke-width="1e149"/>"#,
    ))
    .unwrap();
}

#[test]
fn entity_expansion_is_bounded() {
    let mut dtd = String::from("<!DOCTYPE svg [<!ENTITY a0 \"xxxxxxxxxx\">");
    for k in 1..10 {
        dtd.push_str(&format!(
            "<!ENTITY a{k} \"{}\">",
            format!("&a{};", k - 1).repeat(10)
        ));
    }
    dtd.push(']');
    dtd.push('>');
    let text = format!(r#"{dtd}<svg xmlns="http://www.w3.org/2000/svg"><title>&a9;</title></svg>"#);
    let t = Instant::now();
    let _ = run(&text);
    assert!(t.elapsed() < Duration::from_secs(30));
}

#[test]
fn wide_entities_and_dense_dashes_are_refused_before_expansion() {
    // one 100 kB entity referenced 40 000 times: 4 GB of text
    let text = format!(
        r#"<!DOCTYPE svg [<!ENTITY a "{}">]><svg xmlns="http://www.w3.org/2000/svg"><title>{}</title><rect width="1" height="1"/></svg>"#,
        "x".repeat(100_000),
        "&a;".repeat(40_000)
    );
    let t = Instant::now();
    expect_err(&text, "XML entities expand into about");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    // a dash pattern of 0.002 along a path 1e6 long: 1e9 dashes
    let text = svg(
        r#"<path d="M0 5 L1000000 5" stroke="black" stroke-width="1" stroke-dasharray="0.001 0.001"/>"#,
    );
    let t = Instant::now();
    let r = std::panic::catch_unwind(|| {
        parse_svg(&text, Path::new(SOURCE), &opts(StrokeMode::Outline))
    })
    .expect("no panic");
    let e = r.expect_err("refused").to_string();
    assert!(
        e.contains("dashes") && e.contains("more than the limit"),
        "{e}"
    );
    assert!(!e.contains("internal error"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
}
