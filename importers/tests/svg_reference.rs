//! Cross-check against an independent reader: svgelements (PyPI) reads every corpus SVG,
//! and the bounding box and length of every shape agree with ours to 1e-6 relative.
//!
//! The interpreter is `$QDCONVERT_PYTHON`, else `$HOME/.cache/qdconvert-venv/bin/python`,
//! made by `scripts/setup-reference-tools.sh`. Without it (or without svgelements) the
//! test fails and says so.

mod svg_support;

use qdconvert_geom::{BBox, Curve, P2};
use qdconvert_importers::svg::read_svg_scene;
use qdconvert_importers::StrokeMode;
use std::path::{Path, PathBuf};
use std::process::Command;
use svg_support::*;

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("QDCONVERT_PYTHON") {
        return PathBuf::from(p);
    }
    let home = std::env::var_os("HOME").expect("HOME is not set");
    Path::new(&home).join(".cache/qdconvert-venv/bin/python")
}

/// The extreme of `f ∘ curve` on `[a, b]` around a sampled extreme, by ternary search.
fn refine(c: &Curve, f: &dyn Fn(P2) -> f64, mut a: f64, mut b: f64) -> f64 {
    for _ in 0..200 {
        let m1 = a + (b - a) / 3.0;
        let m2 = b - (b - a) / 3.0;
        if f(c.eval(m1)) < f(c.eval(m2)) {
            a = m1;
        } else {
            b = m2;
        }
    }
    f(c.eval(0.5 * (a + b)))
}

/// A tight bounding box of a curve: exact for lines and arcs, refined extremes of dense
/// samples for NURBS.
fn tight_bbox(c: &Curve) -> BBox {
    if !matches!(c, Curve::Nurbs(_)) {
        return c.bbox();
    }
    let (t0, t1) = c.range();
    let n = 256;
    let ts: Vec<f64> = (0..=n)
        .map(|i| t0 + (t1 - t0) * i as f64 / n as f64)
        .collect();
    let ext = |f: &dyn Fn(P2) -> f64| {
        let k = (0..=n)
            .max_by(|&i, &j| f(c.eval(ts[i])).total_cmp(&f(c.eval(ts[j]))))
            .unwrap();
        refine(c, f, ts[k.saturating_sub(1)], ts[(k + 1).min(n)]).max(f(c.eval(ts[k])))
    };
    let b = BBox {
        min: P2::new(-ext(&|p| -p.x), -ext(&|p| -p.y)),
        max: P2::new(ext(&|p| p.x), ext(&|p| p.y)),
    };
    b.union(BBox::of_points([c.start(), c.end()]))
}

#[test]
fn corpus_agrees_with_svgelements() {
    let py = python();
    if !py.exists() {
        panic!(
            "reference interpreter {} is missing: run scripts/setup-reference-tools.sh (or set QDCONVERT_PYTHON)",
            py.display()
        );
    }
    let probe = Command::new(&py)
        .args(["-c", "import svgelements"])
        .output()
        .expect("cannot run the reference python");
    assert!(
        probe.status.success(),
        "python module svgelements is missing in {}: run scripts/setup-reference-tools.sh\n{}",
        py.display(),
        String::from_utf8_lossy(&probe.stderr)
    );
    let files = corpus_svgs();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/svg_svgelements.py");
    let out = Command::new(&py)
        .arg(&script)
        .args(&files)
        .output()
        .expect("cannot run the reference script");
    assert!(
        out.status.success(),
        "reference script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let refs: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("reference output is not JSON");

    let o = opts(StrokeMode::Outline);
    let mut compared = 0;
    let (mut worst_box, mut worst_len) = (0.0f64, 0.0f64);
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let r = &refs[f.to_str().unwrap()];
        assert!(
            r.get("error").is_none(),
            "svgelements failed on {name}: {}",
            r["error"]
        );
        let Ok(scene) = read_svg_scene(f, &o) else {
            // the one malformed file of the corpus: we refuse it, svgelements renders the
            // path up to the error
            assert!(name.contains("out-of-range-sweep-flag"), "{name} failed");
            continue;
        };
        let back = scene.viewport_to_drawing.inverse().unwrap();
        let scale = 96.0 / 25.4;
        let ours: Vec<(String, Option<String>, BBox, f64)> = scene
            .shapes
            .iter()
            .filter_map(|s| {
                let curves: Vec<&Curve> =
                    s.subpaths.iter().flat_map(|sp| sp.curves.iter()).collect();
                let len: f64 = curves
                    .iter()
                    .map(|c| c.length(c.range().0, c.range().1))
                    .sum::<f64>()
                    * scale;
                if len == 0.0 {
                    return None;
                }
                let b = curves
                    .iter()
                    .fold(BBox::EMPTY, |b, c| b.union(tight_bbox(c)));
                let b = BBox::of_points([back.apply(b.min), back.apply(b.max)]);
                Some((s.meta.kind.clone(), s.meta.source_id.clone(), b, len))
            })
            .collect();
        let theirs = r["shapes"].as_array().unwrap();
        assert_eq!(
            ours.len(),
            theirs.len(),
            "{name}: {} shapes here, {} in svgelements",
            ours.len(),
            theirs.len()
        );
        let extent = ours
            .iter()
            .fold(BBox::EMPTY, |b, s| b.union(s.2))
            .diagonal();
        for (k, (mine, t)) in ours.iter().zip(theirs).enumerate() {
            let tid = t["id"].as_str().map(str::to_string);
            assert_eq!(mine.1, tid, "{name}: shape {k} ids differ");
            assert_eq!(
                mine.0,
                t["tag"].as_str().unwrap(),
                "{name}: shape {k} kinds differ"
            );
            let tb: Vec<f64> = t["bbox"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let mb = [mine.2.min.x, mine.2.min.y, mine.2.max.x, mine.2.max.y];
            for i in 0..4 {
                worst_box = worst_box.max((mb[i] - tb[i]).abs() / extent);
                assert!(
                    (mb[i] - tb[i]).abs() <= 1e-6 * extent,
                    "{name}: shape {k} ({:?}) bbox {mb:?} vs svgelements {tb:?}",
                    mine.1
                );
            }
            let tl = t["length"].as_f64().unwrap();
            worst_len = worst_len.max((mine.3 - tl).abs() / tl);
            assert!(
                close(mine.3, tl, 1e-6),
                "{name}: shape {k} ({:?}) length {} vs svgelements {tl}",
                mine.1,
                mine.3
            );
            compared += 1;
        }
    }
    eprintln!(
        "{compared} shapes compared; largest differences: box {worst_box:.1e} of the extent, length {worst_len:.1e}"
    );
    assert!(compared >= 30, "only {compared} shapes compared");
}
