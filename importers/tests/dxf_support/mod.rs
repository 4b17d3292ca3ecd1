//! Shared helpers of the DXF/DWG tests: corpus paths, reading without panicking, and
//! comparing drawings curve by curve.

#![allow(dead_code)]

use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, ImportError};
use std::path::{Path, PathBuf};

/// `../shared/corpus/<sub>` relative to the checkout.
pub fn corpus(sub: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/corpus")
        .join(sub)
}

/// All files of a corpus folder with one of the extensions (case-insensitive), sorted.
pub fn corpus_files(sub: &str, exts: &[&str]) -> Vec<PathBuf> {
    let dir = corpus(sub);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| exts.iter().any(|x| x.eq_ignore_ascii_case(e)))
        })
        .collect();
    v.sort();
    v
}

/// Reads through `qdconvert_importers::read`, turning a panic into a test failure that
/// names the file.
pub fn read(path: &Path) -> Result<Drawing, ImportError> {
    read_with(path, |p| qdconvert_importers::read(p, &Default::default()))
}

/// Runs a reader on `path`, failing the test if it panics.
pub fn read_with(
    path: &Path,
    f: impl Fn(&Path) -> Result<Drawing, ImportError>,
) -> Result<Drawing, ImportError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(path))) {
        Ok(r) => r,
        Err(_) => panic!("{}: the reader panicked", path.display()),
    }
}

/// Number of curves whose source kind is `kind`.
pub fn count_kind(d: &Drawing, kind: &str) -> usize {
    d.curves.iter().filter(|e| e.meta.kind == kind).count()
}

/// Number of curves of a geometric kind (`"line"`, `"arc"`, `"elliptic arc"`, `"nurbs"`).
pub fn count_curve(d: &Drawing, kind: &str) -> usize {
    d.curves.iter().filter(|e| e.curve.kind() == kind).count()
}

/// Whether an arc is a full circle.
pub fn is_circle(c: &Curve) -> bool {
    matches!(c, Curve::Arc(a) if (a.sweep.abs() - std::f64::consts::TAU).abs() < 1e-12)
}

/// Points along a curve at 0, ¼, ½, ¾ and 1 of its parameter range.
pub fn samples(c: &Curve) -> Vec<P2> {
    let (a, b) = c.range();
    (0..=4)
        .map(|i| c.eval(a + (b - a) * i as f64 / 4.0))
        .collect()
}

/// Whether two curves trace the same points (either direction) within `tol`.
pub fn same_curve(a: &Curve, b: &Curve, tol: f64) -> bool {
    if a.kind() != b.kind() {
        return false;
    }
    let (sa, mut sb) = (samples(a), samples(b));
    let close = |x: &[P2], y: &[P2]| x.iter().zip(y).all(|(p, q)| p.dist(*q) <= tol);
    if close(&sa, &sb) {
        return true;
    }
    sb.reverse();
    if close(&sa, &sb) {
        return true;
    }
    // A full circle or ellipse may start elsewhere: compare by distance to the other curve.
    let closed = |c: &Curve| c.start().dist(c.end()) <= tol;
    closed(a)
        && closed(b)
        && sa.iter().all(|p| b.closest(*p).1 <= tol)
        && samples(b).iter().all(|p| a.closest(*p).1 <= tol)
}

/// Matches every curve of `a` to a distinct curve of `b` (same geometry within `tol`);
/// returns descriptions of the curves of `a` left unmatched.
pub fn unmatched(a: &Drawing, b: &Drawing, tol: f64) -> Vec<String> {
    let mut used = vec![false; b.curves.len()];
    let mut out = Vec::new();
    for ea in &a.curves {
        let hit = b
            .curves
            .iter()
            .enumerate()
            .position(|(i, eb)| !used[i] && same_curve(&ea.curve, &eb.curve, tol));
        match hit {
            Some(i) => used[i] = true,
            None => out.push(format!("{} {:?}", ea.meta.label(), ea.curve)),
        }
    }
    out
}

/// Largest gap between consecutive curves of a loop (either orientation of each).
pub fn loop_gap(d: &Drawing, ids: &[usize]) -> f64 {
    let n = ids.len();
    (0..n)
        .map(|i| {
            let (a, b) = (&d.curves[ids[i]].curve, &d.curves[ids[(i + 1) % n]].curve);
            [
                a.end().dist(b.start()),
                a.end().dist(b.end()),
                a.start().dist(b.start()),
                a.start().dist(b.end()),
            ]
            .into_iter()
            .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}
