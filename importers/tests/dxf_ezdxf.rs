//! Cross-checks of the DXF reader against ezdxf (run by `tests/reference/dxf_ezdxf.py` with
//! the reference interpreter: `$QDCONVERT_PYTHON`, default
//! `$HOME/.cache/qdconvert-venv/bin/python`, set up by `scripts/setup-reference-tools.sh`).
//!
//! * For every corpus DXF that ezdxf reads: the model-space entity counts per type, with
//!   every INSERT exploded the same way on both sides, equal what this reader counts as read
//!   plus skipped.
//! * For files with blocks (rotation, mirroring, nesting), ellipses and splines: the
//!   exploded LINE, ARC, CIRCLE, LWPOLYLINE and ELLIPSE geometry equals ezdxf's
//!   `virtual_entities()` within 1e-9 of the extent, and ezdxf's points along each SPLINE lie
//!   on one of ours within 1e-9 of the extent; ezdxf's exact points along every HATCH
//!   boundary path lie on the matching loop of the hatch's region within 1e-9.

mod dxf_support;

use dxf_support::*;
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::dxf::read_dxf_keep_empty;
use qdconvert_importers::{Drawing, ImportOptions};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn python() -> PathBuf {
    let py = std::env::var_os("QDCONVERT_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let home = std::env::var_os("HOME").expect("HOME is not set");
            PathBuf::from(home).join(".cache/qdconvert-venv/bin/python")
        });
    assert!(
        py.exists(),
        "reference Python interpreter {} is missing: run scripts/setup-reference-tools.sh (or set QDCONVERT_PYTHON)",
        py.display()
    );
    let ok = Command::new(&py)
        .args(["-c", "import ezdxf"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        ok,
        "ezdxf is not installed for {}: run scripts/setup-reference-tools.sh",
        py.display()
    );
    py
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference/dxf_ezdxf.py")
}

fn run(args: &[&Path]) -> Value {
    let out = Command::new(python())
        .arg(script())
        .args(args)
        .output()
        .expect("cannot run the reference script");
    assert!(
        out.status.success(),
        "reference script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("reference script printed no JSON")
}

fn ours(d: &Drawing) -> BTreeMap<String, u64> {
    let mut m = BTreeMap::new();
    for (k, n) in d.report.read.iter().chain(&d.report.skipped) {
        *m.entry(k.clone()).or_insert(0) += *n as u64;
    }
    m
}

#[test]
fn entity_counts_match_ezdxf() {
    let mut files = corpus_files("dxf", &["dxf"]);
    files.extend(corpus_files("dwg", &["dxf"]));
    let mut args: Vec<&Path> = vec![Path::new("counts")];
    args.extend(files.iter().map(|p| p.as_path()));
    let reference = run(&args);
    let (mut compared, mut mismatches, mut ezdxf_failed) = (0, Vec::new(), Vec::new());
    for f in &files {
        let key = f.to_string_lossy();
        let r = &reference[key.as_ref()];
        if r["ok"] != Value::Bool(true) {
            ezdxf_failed.push(format!("{}: {}", f.display(), r["error"]));
            continue;
        }
        let theirs: BTreeMap<String, u64> = r["counts"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), v.as_u64().unwrap()))
            .collect();
        let d = read_with(f, |p| read_dxf_keep_empty(p, &ImportOptions::default()));
        let mine = match d {
            Ok(d) => ours(&d),
            // An empty file is refused before it is counted; ezdxf must agree it is empty.
            Err(e) => {
                assert!(theirs.is_empty(), "{e} but ezdxf counts {theirs:?}");
                BTreeMap::new()
            }
        };
        compared += 1;
        if mine != theirs {
            mismatches.push(format!(
                "{}:\n  ours  {mine:?}\n  ezdxf {theirs:?}",
                f.display()
            ));
        }
    }
    println!(
        "compared {compared} files with ezdxf; ezdxf could not read {}: {ezdxf_failed:?}",
        ezdxf_failed.len()
    );
    assert!(compared >= 44, "only {compared} files compared");
    assert!(
        mismatches.is_empty(),
        "{} files differ from ezdxf:\n{}",
        mismatches.len(),
        mismatches.join("\n")
    );
}

/// Millimetres per unit of the `$INSUNITS` codes used below.
fn unit_scale(code: i64) -> f64 {
    match code {
        0 | 4 => 1.0,
        1 => 25.4,
        5 => 10.0,
        6 => 1000.0,
        other => panic!("no scale for $INSUNITS {other} in this test"),
    }
}

fn pt(v: &Value, i: usize, s: f64) -> P2 {
    P2::new(v[i].as_f64().unwrap() * s, v[i + 1].as_f64().unwrap() * s)
}

fn of_kind<'a>(d: &'a Drawing, kind: &'a str) -> impl Iterator<Item = &'a Curve> + 'a {
    d.curves
        .iter()
        .filter(move |e| e.meta.kind == kind)
        .map(|e| &e.curve)
}

fn check_geometry(name: &str) {
    let path = corpus("dxf").join(name);
    let r = run(&[Path::new("geometry"), &path]);
    let d = read(&path).unwrap_or_else(|e| panic!("{e}"));
    let s = unit_scale(r["insunits"].as_i64().unwrap());
    let tol = 1e-9 * d.bbox().diagonal();
    let of_kind = |k: &'static str| of_kind(&d, k);
    let near = |a: P2, b: P2| a.dist(b) <= tol;

    let lines = r["lines"].as_array().unwrap();
    assert_eq!(lines.len(), of_kind("LINE").count(), "{name}: LINE count");
    for l in lines {
        let (a, b) = (pt(l, 0, s), pt(l, 2, s));
        let hit = of_kind("LINE").any(|c| {
            (near(c.start(), a) && near(c.end(), b)) || (near(c.start(), b) && near(c.end(), a))
        });
        assert!(hit, "{name}: no line {a:?} -> {b:?}");
    }
    let circles = r["circles"].as_array().unwrap();
    assert_eq!(
        circles.len(),
        of_kind("CIRCLE").count(),
        "{name}: CIRCLE count"
    );
    for c in circles {
        let (center, radius) = (pt(c, 0, s), c[2].as_f64().unwrap() * s);
        let hit = of_kind("CIRCLE").any(|k| matches!(k, Curve::Arc(a) if near(a.center, center) && (a.radius - radius).abs() <= tol));
        assert!(hit, "{name}: no circle at {center:?} r {radius}");
    }
    let arcs = r["arcs"].as_array().unwrap();
    assert_eq!(arcs.len(), of_kind("ARC").count(), "{name}: ARC count");
    for a in arcs {
        let (center, radius, p0, p1) = (
            pt(a, 0, s),
            a[2].as_f64().unwrap() * s,
            pt(a, 3, s),
            pt(a, 5, s),
        );
        let hit = of_kind("ARC").any(|k| match k {
            Curve::Arc(arc) => {
                near(arc.center, center)
                    && (arc.radius - radius).abs() <= tol
                    && ((near(k.start(), p0) && near(k.end(), p1))
                        || (near(k.start(), p1) && near(k.end(), p0)))
            }
            _ => false,
        });
        assert!(
            hit,
            "{name}: no arc at {center:?} r {radius} from {p0:?} to {p1:?}"
        );
    }
    // Polylines whose vertices all coincide are refused (and reported) by this reader.
    let polylines: Vec<Vec<P2>> = r["polylines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|pl| {
            pl.as_array()
                .unwrap()
                .iter()
                .map(|v| pt(v, 0, s))
                .collect::<Vec<P2>>()
        })
        .filter(|pl| pl.iter().any(|p| *p != pl[0]))
        .collect();
    let ends: Vec<P2> = of_kind("LWPOLYLINE")
        .flat_map(|c| [c.start(), c.end()])
        .collect();
    for pl in &polylines {
        for p in pl {
            assert!(
                ends.iter().any(|q| near(*q, *p)),
                "{name}: no polyline vertex at {p:?}"
            );
        }
    }
    assert_eq!(
        polylines.len(),
        *d.report.read.get("LWPOLYLINE").unwrap_or(&0),
        "{name}: LWPOLYLINE count"
    );
    let ellipses = r["ellipses"].as_array().unwrap();
    assert_eq!(
        ellipses.len(),
        of_kind("ELLIPSE").count(),
        "{name}: ELLIPSE count"
    );
    for e in ellipses {
        let (p0, pm, p1) = (pt(e, 0, s), pt(e, 2, s), pt(e, 4, s));
        let hit = of_kind("ELLIPSE").any(|k| {
            let mid = k.eval(0.5);
            near(mid, pm)
                && ((near(k.start(), p0) && near(k.end(), p1))
                    || (near(k.start(), p1) && near(k.end(), p0)))
        });
        assert!(hit, "{name}: no ellipse through {p0:?}, {pm:?}, {p1:?}");
    }
    // Splines: every sampled point of each ezdxf spline lies on one of ours.
    let splines = r["splines"].as_array().unwrap();
    for sp in splines {
        let pts: Vec<P2> = sp.as_array().unwrap().iter().map(|v| pt(v, 0, s)).collect();
        let hit = of_kind("SPLINE").any(|k| {
            pts.iter()
                .all(|p| k.closest(*p).1 <= 1e-9 * d.bbox().diagonal())
        });
        assert!(hit, "{name}: no spline through {pts:?}");
    }
    // Hatch boundaries: every point ezdxf puts on path i lies on loop i of the region.
    let hatches = r["hatches"].as_array().unwrap();
    for h in hatches {
        let handle = h["handle"].as_str().unwrap();
        let region = d
            .regions
            .iter()
            .find(|g| g.meta.source_id.as_deref() == Some(handle));
        let region = region.unwrap_or_else(|| panic!("{name}: no region for HATCH #{handle}"));
        let paths = h["paths"].as_array().unwrap();
        assert_eq!(
            region.loops.len(),
            paths.len(),
            "{name}: HATCH #{handle} loops"
        );
        for (lp, path) in region.loops.iter().zip(paths) {
            for v in path.as_array().unwrap() {
                let p = pt(v, 0, s);
                let dist = lp
                    .iter()
                    .map(|&i| d.curves[i].curve.closest(p).1)
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    dist <= 1e-9 * d.bbox().diagonal(),
                    "{name}: HATCH #{handle}: {p:?} is {dist} off its loop"
                );
            }
        }
    }
    println!(
        "{name}: {} lines, {} circles, {} arcs, {} polylines, {} ellipses, {} splines, {} hatches agree with ezdxf",
        lines.len(),
        circles.len(),
        arcs.len(),
        polylines.len(),
        ellipses.len(),
        splines.len(),
        hatches.len()
    );
}

#[test]
fn exploded_geometry_matches_ezdxf() {
    // Rotated inserts of a block with a circle and a polyline.
    check_geometry("ezdxf_custom_blocks.dxf");
    // Inserts mirrored in x and in y, rotated, and nested one level deeper.
    check_geometry("ezdxf_insert_bricscad_level_1.dxf");
    // One block per entity type, blocks inside blocks.
    check_geometry("qcad_entities.dxf");
    // Elliptic arcs, open and closed splines, a spline and an ellipse next to hatches.
    check_geometry("qcad_test_ellipses.dxf");
    check_geometry("qcad_flange.dxf");
    check_geometry("cq_genshi.dxf");
    check_geometry("ezdxf_no_layouts.dxf");
    check_geometry("ezdxf_hatches_2.dxf");
    // Hatch boundary paths: polyline paths with islands, clockwise arc edges.
    check_geometry("ezdxf_hatches_1.dxf");
    check_geometry("ezdxf_clockwise_arcs_hatch.dxf");
    check_geometry("qcad_HatchFromSelectionIslands.dxf");
}
