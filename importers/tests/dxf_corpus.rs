//! The DXF/DWG reader on every corpus file (`../shared/corpus/dxf`, `../shared/corpus/dwg`):
//! each gives a drawing with geometry or a clear error naming the file, and the facts the
//! corpus manifest states hold.

mod dxf_support;

use dxf_support::*;
use qdconvert_geom::Curve;
use qdconvert_importers::dxf::{read_dwg_keep_empty, read_dxf_keep_empty};
use qdconvert_importers::{Drawing, ImportOptions, LengthUnit};
use std::collections::BTreeSet;
use std::path::Path;

fn dxf(name: &str) -> Drawing {
    let p = corpus("dxf").join(name);
    read(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn err(sub: &str, name: &str) -> String {
    let p = corpus(sub).join(name);
    match read(&p) {
        Ok(d) => panic!("{name}: expected an error, read {} curves", d.curves.len()),
        Err(e) => e.to_string(),
    }
}

/// Files of the corpus that hold no 2D geometry at all, and why.
const NO_GEOMETRY: &[(&str, &str)] = &[
    ("ezdxf_Minimal_DXF_AC1009.dxf", "holds no entities"),
    ("ezdxf_POLI-ALL210_12.DXF", "30 POLYLINE"),
    ("ezdxf_bin_dxf_r2000.dxf", "1 TEXT"),
    ("ezdxf_circle_radius_le_0.dxf", "radius -1 is not positive"),
];

#[test]
fn every_corpus_file_reads_or_fails_naming_the_file() {
    let mut files = corpus_files("dxf", &["dxf"]);
    files.extend(corpus_files("dwg", &["dxf", "dwg"]));
    assert!(
        files.len() >= 51,
        "corpus incomplete: {} files",
        files.len()
    );
    let mut failed = BTreeSet::new();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        match read(f) {
            Ok(d) => {
                assert!(
                    !(d.curves.is_empty() && d.points.is_empty() && d.regions.is_empty()),
                    "{name}: empty drawing"
                );
                for e in &d.curves {
                    e.curve
                        .validate()
                        .unwrap_or_else(|err| panic!("{name}: {}: {err}", e.meta.label()));
                    assert!(
                        !e.meta.kind.is_empty() && e.meta.layer.is_some(),
                        "{name}: {:?}",
                        e.meta
                    );
                }
                for r in &d.regions {
                    for l in &r.loops {
                        assert!(
                            !l.is_empty() && l.iter().all(|&i| i < d.curves.len()),
                            "{name}: bad loop {l:?}"
                        );
                    }
                }
                let b = d.bbox();
                assert!(b.min.is_finite() && b.max.is_finite(), "{name}: bbox {b:?}");
                let n: usize = d.report.read.values().sum();
                assert!(n > 0, "{name}: nothing counted as read");
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(&name), "error does not name the file: {msg}");
                let why = NO_GEOMETRY.iter().find(|(n, _)| *n == name).map(|x| x.1);
                let why = why.unwrap_or_else(|| panic!("{name}: unexpected error: {msg}"));
                assert!(
                    msg.contains(why),
                    "{name}: error does not say '{why}': {msg}"
                );
                failed.insert(name);
            }
        }
    }
    let expected: BTreeSet<String> = NO_GEOMETRY.iter().map(|x| x.0.to_string()).collect();
    assert_eq!(failed, expected, "the files without 2D geometry");
    println!(
        "{} files: {} read, {} refused without 2D geometry",
        files.len(),
        files.len() - failed.len(),
        failed.len()
    );
}

#[test]
fn cq_mc_12x31_is_one_closed_chain_with_four_exact_arcs() {
    let d = dxf("cq_MC_12x31.dxf");
    // 13 vertices, the last repeating the first, no closed flag: 12 segments.
    assert_eq!(d.curves.len(), 12);
    assert_eq!(count_curve(&d, "arc"), 4);
    assert_eq!(count_curve(&d, "line"), 8);
    assert_eq!(d.unit, LengthUnit::Millimetre);
    let ids: Vec<usize> = (0..d.curves.len()).collect();
    let size = d.bbox().size();
    assert!(loop_gap(&d, &ids) < 1e-9 * size.x, "chain does not close");
    // $INSUNITS = 1: inches to millimetres.
    assert!(
        (size.x - 3.67 * 25.4).abs() < 1e-9 && (size.y - 12.0 * 25.4).abs() < 1e-9,
        "{size:?}"
    );
    assert!(d.regions.is_empty(), "a closed polyline is not a region");
}

#[test]
fn spotistation_outline_and_mounting_holes() {
    let d = dxf("spotistation_edge-cuts.dxf");
    assert_eq!(count_kind(&d, "LINE"), 4);
    assert_eq!(count_kind(&d, "ARC"), 4);
    assert_eq!(count_kind(&d, "CIRCLE"), 2);
    assert_eq!(d.curves.iter().filter(|e| is_circle(&e.curve)).count(), 2);
    assert_eq!(d.unit, LengthUnit::Millimetre);
    let s = d.bbox().size();
    assert!(
        (s.x - 65.0).abs() < 1e-6 && (s.y - 23.0).abs() < 1e-6,
        "{s:?}"
    );
    assert!(d.regions.is_empty());
}

#[test]
fn qcad_flange_counts() {
    let d = dxf("qcad_flange.dxf");
    let r = &d.report.read;
    for (k, n) in [
        ("LINE", 153),
        ("ELLIPSE", 24),
        ("CIRCLE", 18),
        ("ARC", 18),
        ("HATCH", 1),
        ("POINT", 2),
    ] {
        assert_eq!(r.get(k), Some(&n), "read {k}: {r:?}");
    }
    assert_eq!(d.report.skipped.get("DIMENSION"), Some(&6));
    assert_eq!(d.report.skipped.get("MTEXT"), Some(&1));
    assert_eq!(count_curve(&d, "elliptic arc"), 24);
    assert_eq!(d.points.len(), 2);
    assert_eq!(d.regions.len(), 1);
    assert!(
        d.report.warnings.iter().any(|w| w.contains("paper-space")),
        "{:?}",
        d.report.warnings
    );
}

#[test]
fn bad_circles_are_reported_not_fatal_to_the_process() {
    let msg = err("dxf", "ezdxf_circle_radius_le_0.dxf");
    assert!(
        msg.contains("CIRCLE #2D: radius 0 is not positive"),
        "{msg}"
    );
    assert!(
        msg.contains("CIRCLE #2E: radius -1 is not positive"),
        "{msg}"
    );
    let d = read_dxf_keep_empty(
        &corpus("dxf").join("ezdxf_circle_radius_le_0.dxf"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert!(d.curves.is_empty());
    assert_eq!(d.report.skipped.get("CIRCLE"), Some(&2));
    assert_eq!(
        d.report
            .warnings
            .iter()
            .filter(|w| w.contains("is not positive"))
            .count(),
        2
    );
}

#[test]
fn binary_dxf() {
    let d = dxf("ezdxf_bin_dxf_r12.dxf");
    assert_eq!(count_kind(&d, "LINE"), 3);
    let msg = err("dxf", "ezdxf_bin_dxf_r2000.dxf");
    assert!(
        msg.contains("no 2D geometry") && msg.contains("1 TEXT"),
        "{msg}"
    );
    let d = read_dxf_keep_empty(
        &corpus("dxf").join("ezdxf_bin_dxf_r2000.dxf"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(d.report.skipped.get("TEXT"), Some(&1));
}

#[test]
fn headerless_kicad_and_trailing_garbage() {
    let d = dxf("fabconvert_test2-F_Cu.dxf");
    assert_eq!(count_kind(&d, "LINE"), 212);
    assert_eq!(count_kind(&d, "CIRCLE"), 4);
    assert_eq!(d.curves.len(), 216);
    // A HEADER without $ACADVER or $INSUNITS.
    assert_eq!(d.unit, LengthUnit::Unitless);
    let d = dxf("ezdxf_R12_with_trash_beyond_EOF.dxf");
    assert_eq!(d.curves.len(), 1);
    assert!(is_circle(&d.curves[0].curve));
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("after the 0/EOF")),
        "{:?}",
        d.report.warnings
    );
    assert!(
        d.report.warnings.iter().any(|w| w.contains("no HEADER")),
        "{:?}",
        d.report.warnings
    );
}

#[test]
fn hatch_with_clockwise_arc_edges_closes() {
    let d = dxf("ezdxf_clockwise_arcs_hatch.dxf");
    assert_eq!(d.regions.len(), 1);
    let r = &d.regions[0];
    assert_eq!(r.loops.len(), 2);
    assert_eq!(count_curve(&d, "line"), 20);
    assert_eq!(count_curve(&d, "arc"), 17);
    let ext = d.bbox().diagonal();
    for l in &r.loops {
        let gap = loop_gap(&d, l);
        assert!(
            gap < 1e-9 * ext,
            "loop of {} edges has a gap of {gap}",
            l.len()
        );
    }
    // Clockwise edges keep their orientation: some arcs run clockwise.
    assert!(d
        .curves
        .iter()
        .any(|e| matches!(e.curve, Curve::Arc(a) if a.sweep < 0.0)));
    assert!(d
        .curves
        .iter()
        .all(|e| e.meta.kind == "HATCH" && e.meta.source_id.as_deref() == Some("2D")));
}

#[test]
fn hatch_islands_become_loops() {
    let d = dxf("ezdxf_hatches_1.dxf");
    assert_eq!(d.regions.len(), 10);
    let loops: Vec<usize> = d.regions.iter().map(|r| r.loops.len()).collect();
    assert_eq!(loops, [2, 1, 2, 3, 1, 4, 1, 2, 1, 2]);
    let ext = d.bbox().diagonal();
    for r in &d.regions {
        for l in &r.loops {
            assert!(loop_gap(&d, l) < 1e-9 * ext);
        }
    }
    let d = dxf("qcad_HatchFromSelectionIslands.dxf");
    assert_eq!(
        d.regions.iter().map(|r| r.loops.len()).collect::<Vec<_>>(),
        [1, 2]
    );
    // Spline and ellipse edges.
    let d = dxf("ezdxf_hatches_2.dxf");
    let hatch_kinds: BTreeSet<&str> = d
        .curves
        .iter()
        .filter(|e| e.meta.kind == "HATCH")
        .map(|e| e.curve.kind())
        .collect();
    assert!(
        hatch_kinds.contains("nurbs") && hatch_kinds.contains("elliptic arc"),
        "{hatch_kinds:?}"
    );
    for r in &d.regions {
        for l in &r.loops {
            assert!(loop_gap(&d, l) < 1e-6 * d.bbox().diagonal());
        }
    }
}

#[test]
fn splines_rational_periodic_and_fit_points() {
    let d = dxf("cq_rational_spline.dxf");
    let Curve::Nurbs(n) = &d.curves[0].curve else {
        panic!("{:?}", d.curves[0].curve)
    };
    assert!(n.weights.is_some(), "rational");
    // Four control points in the compact periodic layout, unwrapped to 4 + 3.
    assert_eq!(n.ctrl.len(), 7);
    let c = &d.curves[0].curve;
    assert!(
        c.start().dist(c.end()) < 1e-9 * c.bbox().diagonal(),
        "periodic spline closes"
    );
    let d = dxf("ezdxf_no_layouts.dxf");
    assert_eq!(count_curve(&d, "nurbs"), 2);
    for e in &d.curves {
        assert!(e.curve.start().dist(e.curve.end()) < 1e-9 * e.curve.bbox().diagonal());
    }
    // Fit-point-only splines in blocks (qcad "spline_fp", "spline_fp_closed").
    let d = dxf("qcad_entities.dxf");
    let fp: Vec<_> = d
        .curves
        .iter()
        .filter(|e| {
            e.meta.kind == "SPLINE"
                && e.meta
                    .name
                    .as_deref()
                    .is_some_and(|n| n.starts_with("spline_fp"))
        })
        .collect();
    assert_eq!(fp.len(), 2, "fit-point splines");
    let closed = fp
        .iter()
        .find(|e| e.meta.name.as_deref() == Some("spline_fp_closed"))
        .unwrap();
    assert!(closed.curve.start().dist(closed.curve.end()) < 1e-9 * closed.curve.bbox().diagonal());
}

#[test]
fn three_d_entities_are_skipped_and_counted() {
    let msg = err("dxf", "ezdxf_POLI-ALL210_12.DXF");
    assert!(
        msg.contains("3D") && msg.contains("30 POLYLINE") && msg.contains("1 3DFACE"),
        "{msg}"
    );
    let d = dxf("ezdxf_uncommon.dxf");
    let s = &d.report.skipped;
    for (k, n) in [
        ("RAY", 3),
        ("XLINE", 2),
        ("MESH", 1),
        ("3DSOLID", 1),
        ("DIMENSION", 13),
        ("MTEXT", 19),
        ("MULTILEADER", 2),
    ] {
        assert_eq!(s.get(k), Some(&n), "skipped {k}: {s:?}");
    }
    assert_eq!(d.points.len(), 6);
    assert_eq!(d.report.read.get("POINT"), Some(&6));
    // Entities at several elevations: read, projected, with a warning; the tilted ones skipped.
    let p = corpus("dwg").join("libredwg_r11_entities-2d.dxf");
    let d = read(&p).unwrap();
    assert_eq!(
        d.report.skipped.get("LINE"),
        Some(&2),
        "two LINEs have varying Z"
    );
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("different elevations")),
        "{:?}",
        d.report.warnings
    );
    assert_eq!(d.regions.len(), 2, "SOLID and TRACE are filled regions");
    assert_eq!(d.points.len(), 1);
}

#[test]
fn blocks_mirrors_and_units() {
    // Six arrows, mirrored in x and y, nested one level deeper.
    let d = dxf("ezdxf_insert_bricscad_level_1.dxf");
    assert_eq!(d.report.read.get("INSERT"), Some(&60));
    assert_eq!(count_kind(&d, "LINE"), 324);
    assert!(
        d.curves.iter().any(|e| e
            .meta
            .source_id
            .as_deref()
            .is_some_and(|s| s.matches('/').count() == 2)),
        "nested source ids"
    );
    assert!(d
        .curves
        .iter()
        .filter(|e| e.meta.kind == "LINE")
        .all(|e| e.meta.name.is_some()));
    let d = dxf("kicad_large_coords_test.dxf");
    assert_eq!(d.unit, LengthUnit::Millimetre);
    let b = d.bbox();
    assert!(b.min.x > 2000.0 && b.min.y > 1000.0, "{b:?}");
    let d = dxf("qcad_test_ellipses.dxf");
    assert_eq!(count_curve(&d, "elliptic arc"), 5);
}

#[test]
fn degenerate_polylines_are_named() {
    let d = dxf("cq_genshi.dxf");
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.starts_with("LWPOLYLINE #10E:")),
        "{:?}",
        d.report.warnings
    );
    assert_eq!(d.report.skipped.get("LWPOLYLINE"), Some(&1));
    assert_eq!(count_curve(&d, "nurbs"), 12);
}

/// Each DWG with a DXF twin from the same source gives the same drawing.
#[test]
fn dwg_matches_its_dxf_twin() {
    let pairs = [
        "libredwg_r11_entities-2d",
        "libredwg_sample_2000",
        "libredwg_2007_Polyline",
        "libredwg_sample_2018",
    ];
    for stem in pairs {
        let dwg =
            read(&corpus("dwg").join(format!("{stem}.dwg"))).unwrap_or_else(|e| panic!("{e}"));
        let dxf =
            read(&corpus("dwg").join(format!("{stem}.dxf"))).unwrap_or_else(|e| panic!("{e}"));
        compare_twins(stem, &dwg, &dxf);
    }
    // The same drawing saved as R2000 and R2018 DWG.
    let a = read(&corpus("dwg").join("libredwg_sample_2000.dwg")).unwrap();
    let b = read(&corpus("dwg").join("libredwg_sample_2018.dwg")).unwrap();
    compare_twins("sample 2000/2018", &a, &b);
}

fn compare_twins(what: &str, a: &Drawing, b: &Drawing) {
    assert_eq!(a.unit, b.unit, "{what}: unit");
    assert_eq!(a.report.read, b.report.read, "{what}: read");
    assert_eq!(a.report.skipped, b.report.skipped, "{what}: skipped");
    assert_eq!(a.curves.len(), b.curves.len(), "{what}: curves");
    assert_eq!(a.points.len(), b.points.len(), "{what}: points");
    assert_eq!(a.regions.len(), b.regions.len(), "{what}: regions");
    let tol = 1e-6 * a.bbox().diagonal().max(b.bbox().diagonal());
    let left = unmatched(a, b, tol);
    assert!(left.is_empty(), "{what}: curves without a twin: {left:#?}");
    for (p, q) in a.points.iter().zip(&b.points) {
        assert!(
            p.at.dist(q.at) <= tol,
            "{what}: point {:?} vs {:?}",
            p.at,
            q.at
        );
    }
}

#[test]
fn dwg_versions_read() {
    for (name, kind, n) in [
        ("libredwg_r14_v.dwg", "LINE", 16),
        ("libredwg_2013_Arc.dwg", "ARC", 1),
        ("acadrust_poly_self_intersection.dwg", "SPLINE", 3),
    ] {
        let d = read(&corpus("dwg").join(name)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(count_kind(&d, kind), n, "{name}");
    }
    let d = read_dwg_keep_empty(
        &corpus("dwg").join("libredwg_r14_v.dwg"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(d.report.skipped.get("TEXT"), Some(&1));
    assert_eq!(d.unit, LengthUnit::Unitless);
    let d = read(&corpus("dwg").join("acadrust_poly_self_intersection.dwg")).unwrap();
    assert_eq!(d.report.read.get("LWPOLYLINE"), Some(&5));
    assert!(Path::new(&d.source).ends_with("acadrust_poly_self_intersection.dwg"));
}
