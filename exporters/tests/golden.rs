//! Golden files: every variant of every small mesh, byte for byte.
//!
//! The files live in `testdata/golden/exporters/`. After an intended change of output,
//! regenerate them with `QDCONVERT_BLESS=1 cargo test -p qdconvert-exporters --test golden`
//! and review the diff.

mod common;

use std::path::{Path, PathBuf};

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../testdata/golden/exporters")
}

fn check(
    name: &str,
    mesh: &qdconvert_exporters::Mesh,
    variants: &[common::Variant],
    bless: bool,
    failures: &mut Vec<String>,
) {
    let dir = tempfile::tempdir().unwrap();
    for v in variants {
        for path in common::write_variant(mesh, dir.path(), name, v) {
            let file = path.file_name().unwrap().to_owned();
            let got = std::fs::read(&path).unwrap();
            let golden = golden_dir().join(&file);
            if bless {
                std::fs::create_dir_all(golden_dir()).unwrap();
                std::fs::write(&golden, &got).unwrap();
                continue;
            }
            match std::fs::read(&golden) {
                Ok(want) if want == got => {}
                Ok(_) => failures.push(format!(
                    "{} differs from its golden file",
                    file.to_string_lossy()
                )),
                Err(e) => failures.push(format!(
                    "golden file {} cannot be read: {e}",
                    golden.display()
                )),
            }
        }
    }
}

#[test]
fn outputs_match_golden_files() {
    let bless = std::env::var_os("QDCONVERT_BLESS").is_some();
    let mut failures = Vec::new();
    for (name, mesh) in common::meshes::cases() {
        check(name, &mesh, &common::variants(), bless, &mut failures);
        if mesh.plane.is_some() {
            check(name, &mesh, &common::variants_3d(), bless, &mut failures);
        }
    }
    assert!(
        failures.is_empty(),
        "{} output(s) changed (if intended, rerun with QDCONVERT_BLESS=1 and review the diff):\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn output_is_identical_on_every_run() {
    for (name, mesh) in common::meshes::cases() {
        for v in common::variants() {
            let a = tempfile::tempdir().unwrap();
            let b = tempfile::tempdir().unwrap();
            let fa = common::write_variant(&mesh, a.path(), name, &v);
            let fb = common::write_variant(&mesh.clone(), b.path(), name, &v);
            assert_eq!(fa.len(), fb.len());
            for (x, y) in fa.iter().zip(&fb) {
                assert_eq!(
                    std::fs::read(x).unwrap(),
                    std::fs::read(y).unwrap(),
                    "{} differs between runs",
                    x.display()
                );
            }
        }
    }
}
