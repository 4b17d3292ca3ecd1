//! Shared helpers of the SVG tests.
#![allow(dead_code)]

use qdconvert_geom::{BBox, Curve, P2};
use qdconvert_importers::{Drawing, ImportOptions, StrokeMode};
use std::path::{Path, PathBuf};

/// The shared corpus folder.
pub fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/corpus")
}

/// Every SVG of the corpus, sorted.
pub fn corpus_svgs() -> Vec<PathBuf> {
    let dir = corpus().join("svg");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("corpus folder {} not readable: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no SVG in {}", dir.display());
    v
}

/// Options with a stroke mode.
pub fn opts(strokes: StrokeMode) -> ImportOptions {
    ImportOptions {
        strokes,
        ..ImportOptions::default()
    }
}

/// Parses inline SVG text.
pub fn parse(text: &str, strokes: StrokeMode) -> Drawing {
    qdconvert_importers::svg::parse_svg(text, Path::new("inline.svg"), &opts(strokes))
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Points along a curve, ends included.
pub fn samples(c: &Curve, n: usize) -> Vec<P2> {
    let (t0, t1) = c.range();
    (0..=n)
        .map(|i| c.eval(t0 + (t1 - t0) * i as f64 / n as f64))
        .collect()
}

/// A tight bounding box of curves, from dense samples (exact for lines).
pub fn sampled_bbox<'a>(curves: impl IntoIterator<Item = &'a Curve>) -> BBox {
    let mut b = BBox::EMPTY;
    for c in curves {
        match c {
            Curve::Line(_) | Curve::Arc(_) | Curve::Elliptic(_) | Curve::Polyline(_) => {
                b = b.union(c.bbox())
            }
            Curve::Nurbs(_) => {
                for p in samples(c, 2000) {
                    b.add(p);
                }
            }
        }
    }
    b
}

/// The curves of a drawing's region, loop by loop.
pub fn region_loops(d: &Drawing, r: usize) -> Vec<Vec<&Curve>> {
    d.regions[r]
        .loops
        .iter()
        .map(|l| l.iter().map(|&i| &d.curves[i].curve).collect())
        .collect()
}

/// Checks that a loop is closed end to end within `tol`, whatever the direction of each
/// curve along it.
pub fn assert_closed_loop(curves: &[&Curve], tol: f64) {
    assert!(!curves.is_empty());
    for k in 0..curves.len() {
        let a = curves[k].end();
        let b = curves[(k + 1) % curves.len()].start();
        assert!(
            a.dist(b) <= tol,
            "gap of {} between curves {k} and {}: {a:?} -> {b:?}",
            a.dist(b),
            (k + 1) % curves.len()
        );
    }
}

/// Relative closeness.
pub fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0)
}
