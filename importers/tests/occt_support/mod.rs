//! Shared helpers of the STEP/IGES tests: corpus paths, the worker, and the exact area,
//! centroid and topology of a drawing's regions computed from their curves.

#![allow(dead_code)]

use qdconvert_geom::{Curve, P2};
use qdconvert_importers::occt;
use qdconvert_importers::{Drawing, ImportError, ImportOptions, OcctRun, Region};
use std::path::{Path, PathBuf};
use std::process::Command;

/// `../shared/corpus/<sub>` relative to the checkout.
pub fn corpus(sub: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/corpus")
        .join(sub)
}

/// The STEP and IGES files of the corpus, sorted.
pub fn corpus_files() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for sub in ["step", "iges"] {
        let dir = corpus(sub);
        for e in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            v.push(e.unwrap().path());
        }
    }
    v.sort();
    v
}

/// The worker program built with these tests.
pub fn worker() -> Command {
    Command::new(env!("CARGO_BIN_EXE_qdconvert-occt-worker"))
}

/// Options that run Open CASCADE in the test's worker.
pub fn isolated() -> ImportOptions {
    ImportOptions {
        occt: OcctRun::Worker {
            program: PathBuf::from(env!("CARGO_BIN_EXE_qdconvert-occt-worker")),
            args: Vec::new(),
            timeout: occt::DEFAULT_TIMEOUT,
        },
        ..ImportOptions::default()
    }
}

/// Reads a corpus file in the worker with `opts` (whose `occt` field is ignored).
pub fn read_isolated(sub: &str, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    occt::read_isolated(&corpus(sub), opts, worker())
}

/// Reads a corpus file in the worker with the default options, failing on an error.
pub fn drawing(sub: &str) -> Drawing {
    read_isolated(sub, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Gauss–Legendre nodes and weights on [-1, 1], 8 points.
const GAUSS: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Parameter breakpoints of a curve: its range split at the NURBS knots, each span into
/// `n` pieces.
fn pieces(c: &Curve, n: usize) -> Vec<f64> {
    let (t0, t1) = c.range();
    let mut brk = vec![t0];
    if let Curve::Nurbs(nu) = c {
        for &k in &nu.knots {
            if k > t0 && k < t1 && *brk.last().unwrap() < k {
                brk.push(k);
            }
        }
    }
    if let Curve::Polyline(p) = c {
        brk = (0..p.len()).map(|i| i as f64).collect();
    }
    brk.push(t1);
    brk.dedup();
    let mut out = vec![brk[0]];
    for w in brk.windows(2) {
        for i in 1..=n {
            out.push(w[0] + (w[1] - w[0]) * i as f64 / n as f64);
        }
    }
    out
}

/// `(∮ x dy, ∮ x² dy / 2, -∮ y² dx / 2)` along a curve in its own direction: its
/// contribution to the area and the first moments of a closed loop (Green's theorem).
fn moments(c: &Curve) -> [f64; 3] {
    let mut m = [0.0; 3];
    let ts = pieces(c, 16);
    for w in ts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let h = (b - a) / 2.0;
        for (x, wt) in GAUSS {
            let t = a + h * (x + 1.0);
            let p = c.eval(t);
            let d = c.deriv(t);
            m[0] += wt * h * p.x * d.y;
            m[1] += wt * h * p.x * p.x * d.y / 2.0;
            m[2] -= wt * h * p.y * p.y * d.x / 2.0;
        }
    }
    m
}

/// A loop's signed area and first moments, its curves chained end to end (each curve run
/// the way that continues the chain); the largest gap between consecutive curves too.
pub fn loop_moments(d: &Drawing, lp: &[usize]) -> ([f64; 3], f64) {
    let mut total = [0.0; 3];
    let mut gap: f64 = 0.0;
    let first = &d.curves[lp[0]].curve;
    // Orient the first curve so that its end meets the second curve.
    let mut forward = true;
    if lp.len() > 1 {
        let next = &d.curves[lp[1]].curve;
        let dist = |p: P2| p.dist(next.start()).min(p.dist(next.end()));
        forward = dist(first.end()) <= dist(first.start());
    }
    let mut at = if forward { first.end() } else { first.start() };
    let start = if forward { first.start() } else { first.end() };
    let add = |total: &mut [f64; 3], c: &Curve, fwd: bool| {
        let m = moments(c);
        let s = if fwd { 1.0 } else { -1.0 };
        for k in 0..3 {
            total[k] += s * m[k];
        }
    };
    add(&mut total, first, forward);
    for &ci in &lp[1..] {
        let c = &d.curves[ci].curve;
        let (ds, de) = (at.dist(c.start()), at.dist(c.end()));
        let fwd = ds <= de;
        gap = gap.max(ds.min(de));
        add(&mut total, c, fwd);
        at = if fwd { c.end() } else { c.start() };
    }
    gap = gap.max(at.dist(start));
    (total, gap)
}

/// Area, centroid (2D) and holes of a region: the loop of largest area is the outer one,
/// the others are holes in it; the largest gap of its loops.
pub struct RegionGeom {
    /// Area of the outer loop minus the holes.
    pub area: f64,
    /// Centre of area.
    pub centroid: P2,
    /// Number of holes.
    pub holes: usize,
    /// Number of distinct curves.
    pub curves: usize,
    /// Largest distance between consecutive curve ends of a loop.
    pub gap: f64,
}

pub fn region_geom(d: &Drawing, r: &Region) -> RegionGeom {
    let loops: Vec<([f64; 3], f64)> = r.loops.iter().map(|l| loop_moments(d, l)).collect();
    let outer = (0..loops.len())
        .max_by(|&a, &b| loops[a].0[0].abs().total_cmp(&loops[b].0[0].abs()))
        .expect("a region without loops");
    let mut m = [0.0; 3];
    let mut gap: f64 = 0.0;
    for (i, (lm, g)) in loops.iter().enumerate() {
        let s = lm[0].signum() * if i == outer { 1.0 } else { -1.0 };
        for k in 0..3 {
            m[k] += s * lm[k];
        }
        gap = gap.max(*g);
    }
    let mut curves: Vec<usize> = r.loops.iter().flatten().copied().collect();
    curves.sort_unstable();
    curves.dedup();
    RegionGeom {
        area: m[0],
        centroid: P2::new(m[1] / m[0], m[2] / m[0]),
        holes: loops.len() - 1,
        curves: curves.len(),
        gap,
    }
}

/// The 3D point of a drawing's 2D point.
pub fn to_3d(d: &Drawing, p: P2) -> [f64; 3] {
    d.plane
        .expect("a STEP/IGES drawing has a plane")
        .to_3d(p.x, p.y)
}

/// Whether an error message names the file.
pub fn names_file(e: &ImportError, path: &Path) -> bool {
    e.to_string().contains(&path.display().to_string())
}
