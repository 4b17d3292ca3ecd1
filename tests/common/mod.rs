//! Helpers shared by the engine's integration tests: the reference-tool venv (the tests
//! fail, never skip, when a tool is missing) and the signature of a mesh that survives
//! translation, scaling and thread count.

#![allow(dead_code)]

pub mod board;

use qdconvert::Meshed;
use std::path::PathBuf;

const SETUP: &str = "run scripts/setup-reference-tools.sh";

/// The interpreter of the reference venv (env `QDCONVERT_PYTHON`, default
/// `$HOME/.cache/qdconvert-venv/bin/python`); fails when it is missing.
pub fn python() -> PathBuf {
    let p = match std::env::var_os("QDCONVERT_PYTHON").filter(|p| !p.is_empty()) {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(std::env::var_os("HOME").expect("HOME is not set"))
            .join(".cache/qdconvert-venv/bin/python"),
    };
    assert!(
        p.exists(),
        "reference Python {} is missing ({SETUP})",
        p.display()
    );
    p
}

/// The `palace` launcher beside the reference interpreter (env `QDCONVERT_PALACE`
/// overrides); fails when it is missing.
pub fn palace() -> PathBuf {
    if let Some(p) = std::env::var_os("QDCONVERT_PALACE").filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    let p = python().with_file_name("palace");
    assert!(
        p.is_file(),
        "Palace is missing at {} ({SETUP})",
        p.display()
    );
    p
}

/// Node count, triangle count and the sorted triangle qualities (to 1e-6) of a mesh.
pub fn signature(r: &Meshed) -> (usize, usize, Vec<i64>) {
    let mut q: Vec<i64> = r
        .mesh
        .triangle_quality
        .iter()
        .map(|&x| (x * 1e6).round() as i64)
        .collect();
    q.sort_unstable();
    (r.mesh.nodes.len(), r.mesh.triangles.len(), q)
}

/// `model` meshed with `opts` on a pool of `threads` worker threads (for the tests that the
/// output does not depend on the thread count).
pub fn mesh_with_threads(
    model: &qdconvert::model::Model,
    opts: &qdconvert::MeshOptions,
    threads: usize,
) -> Meshed {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(|| qdconvert::mesh_model(model, opts).expect("the model meshes"))
}

/// The files of the corpus folders `subs` (`../shared/corpus/<sub>`), those ending in
/// `.ext` only when given, sorted; a folder that cannot be read fails the test.
pub fn corpus_files(subs: &[&str], ext: Option<&str>) -> Vec<PathBuf> {
    let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus");
    let mut files = Vec::new();
    for sub in subs {
        let dir = corpus.join(sub);
        let rd = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        files.extend(
            rd.map(|e| e.unwrap().path())
                .filter(|p| ext.is_none_or(|x| p.extension().is_some_and(|e| e == x))),
        );
    }
    files.sort();
    files
}

/// Each triangle's area (unsigned).
pub fn triangle_areas(mesh: &qdconvert_exporters::Mesh) -> Vec<f64> {
    let p = |v: u32| qdconvert_geom::P2::new(mesh.nodes[v as usize][0], mesh.nodes[v as usize][1]);
    mesh.triangles
        .iter()
        .map(|t| 0.5 * (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).abs())
        .collect()
}

/// The area of the largest triangle of `mesh`.
pub fn largest_triangle(mesh: &qdconvert_exporters::Mesh) -> f64 {
    triangle_areas(mesh).into_iter().fold(0.0, f64::max)
}

/// The thesis's disk in a box (Fig. 3.5): the unit square with a disk of radius 0.3 at its
/// centre, both faces; the disk with its own largest triangle area when given.
pub fn disk_in_box(disk_area: Option<f64>) -> qdconvert::model::Model {
    use qdconvert_geom::P2;
    let mut b = qdconvert::model::ModelBuilder::new();
    let outer = b
        .polygon(&[
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, 1.0),
            P2::new(0.0, 1.0),
        ])
        .0;
    let disk = b.circle(P2::new(0.5, 0.5), 0.3);
    b.face(outer, vec![disk.clone()]);
    let d = b.face(disk, vec![]);
    b.face_attrs(d).max_area = disk_area;
    b.build().unwrap()
}

/// A square plate of side `side` with an `n` × `n` grid of round holes, centres
/// `0.4 + pitch × (i, j)`, radii `r + dr × ((7i + 3j) mod 5)`: many boundary leaves.
pub fn holes_plate(side: f64, n: usize, pitch: f64, r: f64, dr: f64) -> qdconvert::model::Model {
    use qdconvert_geom::P2;
    let mut b = qdconvert::model::ModelBuilder::new();
    let outer = b
        .polygon(&[
            P2::new(0.0, 0.0),
            P2::new(side, 0.0),
            P2::new(side, side),
            P2::new(0.0, side),
        ])
        .0;
    let mut holes = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let c = P2::new(0.4 + pitch * i as f64, 0.4 + pitch * j as f64);
            holes.push(b.circle(c, r + dr * ((i * 7 + j * 3) % 5) as f64));
        }
    }
    b.face(outer, holes);
    b.build().unwrap()
}
