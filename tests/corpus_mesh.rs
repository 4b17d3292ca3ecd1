//! Every DXF, DWG and SVG of `../shared/corpus` through the whole pipeline (import, heal,
//! automatic sizes, mesh with the default warp merging, with the thesis's snap merging and
//! without merging): each either meshes — and every mesh passes the invariant checker —
//! or fails with an error; none panics. Files that once failed inside the engine (a
//! vertex an ulp beside the root's bisector; a rounded corner drawn twice; a stroke outline
//! piece shrunk to a point) must mesh.

mod common;
use qdconvert::check::sanity_check;
use qdconvert::pipeline::{self, ConvertError, ConvertOptions};
use qdconvert::quadtree::{MergeMode, MergeOptions};
use std::path::{Path, PathBuf};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus")
}

/// Meshes `path` with automatic sizes, with warp merging (the default), snap merging and
/// none; every mesh must pass the invariant checker.
fn mesh_file(path: &Path) -> Result<usize, ConvertError> {
    let mut opts = ConvertOptions::default();
    let (d, t) = pipeline::import(path, &opts)?;
    let p = pipeline::prepare(d, &opts, t)?;
    let c = pipeline::mesh_and_write(&p, None, &opts)?;
    if let Err(e) = sanity_check(&p.model, &c.mesh) {
        panic!("{}: mesh fails the invariant checker: {e}", path.display());
    }
    for (what, merge) in [
        (
            "snap-merged",
            MergeOptions {
                mode: MergeMode::Snap,
                tolerance: 0.3,
            },
        ),
        ("plain", MergeOptions::off()),
    ] {
        opts.mesh.partition.merge = merge;
        let m = pipeline::mesh_and_write(&p, None, &opts)?;
        if let Err(e) = sanity_check(&p.model, &m.mesh) {
            panic!(
                "{}: {what} mesh fails the invariant checker: {e}",
                path.display()
            );
        }
    }
    Ok(c.mesh.triangles.len())
}

#[test]
fn once_failing_drawings_mesh() {
    for rel in [
        "svg/resvg_circle_simple-case.svg",
        "svg/resvg_rect_rounded-rect.svg",
        "svg/resvg_path_M-A-s.svg",
        "dxf/spotistation_edge-cuts.dxf",
    ] {
        let path = corpus().join(rel);
        match mesh_file(&path) {
            Ok(n) => assert!(n > 0, "{rel}: no triangles"),
            Err(e) => panic!("{rel}: {e}"),
        }
    }
}

#[test]
fn corpus_sweep_meshes_or_fails_cleanly() {
    let files = common::corpus_files(&["dxf", "dwg", "svg"], None);
    let (mut ok, mut failed) = (0, Vec::new());
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let r = std::panic::catch_unwind(|| mesh_file(f));
        match r {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                let msg = e.to_string();
                assert!(!msg.trim().is_empty(), "{name}: empty error");
                assert!(!msg.contains("internal"), "{name}: internal error: {msg}");
                failed.push(format!("{name}: {msg}"));
            }
            Err(_) => panic!("{name}: panicked"),
        }
    }
    eprintln!(
        "{ok} of {} meshed; failures:\n{}",
        files.len(),
        failed.join("\n")
    );
    // 57 of the 69 files mesh; the others are drawings of open curves only (no closed
    // region to mesh) and empty, 3D-only or annotation-only files. Fewer is a regression.
    assert!(ok >= 57, "only {ok} of {} files meshed", files.len());
}
