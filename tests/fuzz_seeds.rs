//! The fuzz targets' bodies (`fuzz/src/lib.rs`, issue "robustness") over their committed seed
//! corpora (`fuzz/corpus/<target>/`) and the inputs fuzzing found (`fuzz/regressions/<target>/`,
//! each a bug fixed since): every input must run through without a bug (module docs of
//! `fuzz/src/lib.rs`), and a fixed bug's input must mesh (within the bodies' small budgets)
//! unless its file name ends in `.refused`. The fuzzers themselves run outside the suite (README "Fuzzing").

#[path = "../fuzz/src/lib.rs"]
#[allow(dead_code)]
mod bodies;

use std::path::{Path, PathBuf};

/// The files of `fuzz/<dir>/<target>`, sorted; the directory must exist and, for the seed
/// corpora, hold something.
fn inputs(dir: &str, target: &str) -> Vec<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join(dir)
        .join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&d)
        .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.file_name() != Some("README".as_ref()))
        .collect();
    v.sort();
    v
}

/// Runs `body` over the seeds and regressions of `target`; at least `done` seeds must get
/// all the way through (a seed corpus that only reaches the first error is no seed corpus).
fn run(target: &str, body: fn(&[u8]) -> bodies::Outcome, done: usize) {
    let seeds = inputs("corpus", target);
    assert!(
        seeds.len() >= 5,
        "fuzz/corpus/{target}: {} seeds",
        seeds.len()
    );
    let found = inputs("regressions", target);
    let mut meshed = 0;
    for (k, p) in seeds.iter().chain(&found).enumerate() {
        let data = std::fs::read(p).unwrap();
        let r = std::panic::catch_unwind(|| body(&data));
        match r {
            Ok(bodies::Outcome::Done) if k < seeds.len() => meshed += 1,
            Ok(bodies::Outcome::Done) => {}
            // a fixed bug's input meshes now, unless its name says it is refused cleanly
            // (hostile input that used to crash); a timeout that became a refusal by a
            // budget would hide the runaway it was
            Ok(_) if k >= seeds.len() && !p.to_string_lossy().ends_with(".refused") => {
                panic!("{}: refused, but it should mesh", p.display())
            }
            Ok(_) => {}
            Err(_) => panic!("{}: the fuzz body found a bug", p.display()),
        }
    }
    assert!(
        meshed >= done,
        "fuzz/corpus/{target}: {meshed} of {} seeds get through, want {done}",
        seeds.len()
    );
}

#[test]
fn dxf_seeds_and_regressions() {
    run("dxf", bodies::dxf, 9);
}

#[test]
fn svg_seeds_and_regressions() {
    run("svg", bodies::svg, 5);
}

#[test]
fn heal_soup_seeds_and_regressions() {
    run("heal_soup", bodies::heal_soup, 3);
}

#[test]
fn pipeline_seeds_and_regressions() {
    run("pipeline", bodies::pipeline, 7);
}

/// The inputs fuzzing found whose bugs are not fixed yet (`fuzz/known/README.md` says what
/// each shows). Run with `--ignored`; each that passes moves to `fuzz/regressions/`.
#[test]
#[ignore = "known bugs found by fuzzing: fuzz/known/README.md"]
fn known_fuzz_bugs() {
    let mut failed = Vec::new();
    for (target, body) in [
        (
            "heal_soup",
            bodies::heal_soup as fn(&[u8]) -> bodies::Outcome,
        ),
        ("pipeline", bodies::pipeline),
        ("dxf", bodies::dxf),
        ("svg", bodies::svg),
    ] {
        // no directory: no known bug of that target
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fuzz/known")
            .join(target);
        if !dir.is_dir() {
            continue;
        }
        for p in inputs("known", target) {
            let data = std::fs::read(&p).unwrap();
            if std::panic::catch_unwind(|| body(&data)).is_err() {
                failed.push(p.display().to_string());
            }
        }
    }
    assert!(failed.is_empty(), "still failing: {failed:?}");
}
