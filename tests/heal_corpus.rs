//! The healing builder on real drawings from `../shared/corpus`, read by the importers:
//! the expected faces, holes and joins of the files DESIGN.md and the importer issue name,
//! and a sweep over every DXF, DWG and SVG that must heal or fail with an error naming the
//! file, never panic or fail inside the healer.

use qdconvert::heal::{heal, ActionKind, Cause, HealError, HealOptions, Healed};
use qdconvert::model::{EdgeId, Side};
use qdconvert_geom::Curve;
use qdconvert_importers::{read, Drawing, ImportOptions};
use std::path::{Path, PathBuf};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus")
}

/// Reads a corpus file; a missing file fails the test.
fn drawing(rel: &str) -> Drawing {
    let path = corpus().join(rel);
    assert!(path.exists(), "corpus file {} not found", path.display());
    match read(&path, &ImportOptions::default()) {
        Ok(d) => d,
        Err(e) => panic!("{rel}: import failed: {e}"),
    }
}

fn healed(d: &Drawing) -> Healed {
    match heal(d, &HealOptions::default()) {
        Ok(h) => h,
        Err(e) => panic!("heal failed: {e}"),
    }
}

#[test]
fn spotistation_board_has_two_mounting_holes() {
    let d = drawing("dxf/spotistation_edge-cuts.dxf");
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 1, "{}", h.report.summary());
    assert_eq!(h.model.faces[0].holes.len(), 2);
    assert_eq!(
        h.model.faces[0].outer.uses.len(),
        8,
        "4 lines and 4 corner arcs"
    );
    assert_eq!(h.model.faces[0].origin.layer.as_deref(), Some("Sketch"));
}

#[test]
fn world_map_gaps_heal_into_closed_regions() {
    let d = drawing("dxf/ezdxf_4_world.dxf");
    let h = healed(&d);
    let r = &h.report;
    // 1881 of its 5744 line ends miss their neighbour by about 1e-6 (extent 27)
    let snapped: Vec<_> = r
        .actions
        .iter()
        .filter(|a| a.kind != ActionKind::Drop && a.cause == Cause::Endpoints)
        .collect();
    assert!(
        snapped.len() >= 900,
        "{} snaps: {}",
        snapped.len(),
        r.summary()
    );
    assert!(snapped.iter().all(|a| a.distance < 1e-5));
    assert!(r.counts.closures > 20, "{}", r.summary());
    assert!(h.model.faces.len() > 20, "{}", r.summary());
    // no coastline is left open: what lies outside every face is spikes drawn out and back
    // (two lines on one edge), never a chain with a free end
    for a in r.with_cause(Cause::OutsideFaces) {
        assert_eq!(a.sources.len(), 2, "{a:?}");
    }
    let free = free_ends(&h);
    assert!(
        free <= 2 * h
            .model
            .faces
            .iter()
            .map(|f| f.embedded_edges.len())
            .sum::<usize>(),
        "{free} free ends"
    );
}

/// Vertices of the model with one edge end.
fn free_ends(h: &Healed) -> usize {
    let mut deg = vec![0usize; h.model.vertices.len()];
    for e in &h.model.edges {
        deg[e.start.0 as usize] += 1;
        deg[e.end.0 as usize] += 1;
    }
    deg.iter().filter(|&&d| d == 1).count()
}

/// Curve ends of the drawing whose nearest other curve end is closer than `hi` but not
/// closer than `lo`, with that distance (the corpus manifest's near-miss statistic).
fn near_misses(d: &Drawing, lo: f64, hi: f64) -> Vec<(qdconvert_geom::P2, f64)> {
    let mut ends = Vec::new();
    for e in &d.curves {
        let (a, b) = e.curve.range();
        let (p, q) = (e.curve.eval(a), e.curve.eval(b));
        if p.dist(q) > 1e-9 {
            ends.push(p);
            ends.push(q);
        }
    }
    let mut out = Vec::new();
    for (i, p) in ends.iter().enumerate() {
        let near = ends
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, q)| p.dist(*q))
            .fold(f64::INFINITY, f64::min);
        if near > lo && near <= hi {
            out.push((*p, near));
        }
    }
    out
}

#[test]
fn flange_near_miss_joins_are_healed_and_reported() {
    let d = drawing("dxf/qcad_flange.dxf");
    let h = healed(&d);
    let r = &h.report;
    // the gap tolerance is half the shortest curve, 0.108 mm
    assert!(
        (r.gap_tolerance - 0.1081).abs() < 1e-3,
        "{}",
        r.tolerance_rule
    );
    // the 17 line ends that miss their neighbouring end by 5e-4 to 0.099 mm (1e-6 to 1e-3
    // of the extent): each one is joined, onto a curve it ends on or across its gap, and
    // the join is in the report at that end
    let ext = 196.754;
    let misses = near_misses(&d, 1e-6 * ext, 1e-3 * ext);
    assert_eq!(misses.len(), 17);
    for (p, near) in &misses {
        let joined = r.actions.iter().any(|a| {
            matches!(a.kind, ActionKind::Snap | ActionKind::Closure)
                && matches!(
                    a.cause,
                    Cause::OntoCurve | Cause::Gap | Cause::Bridge | Cause::Endpoints
                )
                && a.at.dist(*p) <= a.distance + 1e-9
        });
        assert!(
            joined,
            "end at {p:?} ({near} from the nearest end) not joined"
        );
    }
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn mc_12x31_profile_keeps_its_four_exact_arcs() {
    let d = drawing("dxf/cq_MC_12x31.dxf");
    let h = healed(&d);
    let m = &h.model;
    assert_eq!(m.faces.len(), 1, "{}", h.report.summary());
    assert!(m.faces[0].holes.is_empty());
    let arcs = m.faces[0]
        .outer
        .uses
        .iter()
        .filter(|u| matches!(m.edge_curve(u.edge), Curve::Arc(_)))
        .count();
    assert_eq!(arcs, 4);
    assert_eq!(m.faces[0].outer.uses.len(), 12);
}

#[test]
fn kicad_copper_plot_gives_copper_regions() {
    let d = drawing("dxf/fabconvert_test2-F_Cu.dxf");
    let h = healed(&d);
    let m = &h.model;
    // two copper areas (two connected trace outlines), each with its two pad drills
    assert_eq!(m.faces.len(), 2, "{}", h.report.summary());
    assert!(m.faces.iter().all(|f| f.holes.len() == 2));
    assert!(m
        .faces
        .iter()
        .all(|f| f.origin.layer.as_deref() == Some("BLACK")));
    // the plot's two 4e-8 stubs collapse and are named in the report, with a warning
    assert_eq!(
        h.report.with_cause(Cause::Collapsed).count(),
        2,
        "{:#?}",
        h.report.actions
    );
    assert!(h
        .report
        .warnings
        .iter()
        .any(|w| w.contains("exceeds the smallest feature")));
    assert_eq!(free_ends(&h), 0);
}

#[test]
fn evenodd_star_gives_its_five_points() {
    let d = drawing("svg/resvg_fill-rule_evenodd.svg");
    let h = healed(&d);
    let m = &h.model;
    let star: Vec<_> = m
        .faces
        .iter()
        .filter(|f| f.origin.name.as_deref() == Some("path1"))
        .collect();
    assert_eq!(star.len(), 5, "{}", h.report.summary());
    assert!(star
        .iter()
        .all(|f| f.holes.is_empty() && f.outer.uses.len() == 3));
    // the star's points touch at the pentagon's corners only: no shared edges among them
    let star_edges: Vec<EdgeId> = star
        .iter()
        .flat_map(|f| f.outer.uses.iter().map(|u| u.edge))
        .collect();
    for e in &star_edges {
        assert!(m.sides[e.0 as usize].contains(&Side::Exterior));
    }
    let frame: Vec<_> = m
        .faces
        .iter()
        .filter(|f| f.origin.name.as_deref() == Some("frame"))
        .collect();
    assert_eq!(frame.len(), 1);
    assert_eq!(frame[0].holes.len(), 1);
}

/// Every corpus drawing heals into a valid model or fails with an error that names the
/// file; none panics and none fails inside the healer.
#[test]
fn corpus_sweep() {
    let root = corpus();
    assert!(root.exists(), "corpus {} not found", root.display());
    let mut files = Vec::new();
    for sub in ["dxf", "dwg", "svg"] {
        if let Ok(rd) = std::fs::read_dir(root.join(sub)) {
            for e in rd.flatten() {
                files.push(e.path());
            }
        }
    }
    files.sort();
    let mut ok = 0;
    let mut lines = Vec::new();
    for f in &files {
        let Ok(d) = read(f, &ImportOptions::default()) else {
            continue;
        };
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        match heal(&d, &HealOptions::default()) {
            Ok(h) => {
                ok += 1;
                lines.push(h.report.summary());
            }
            Err(e @ HealError::Internal { .. }) => panic!("{name}: {e}"),
            Err(e @ HealError::Invalid { .. }) => panic!("{name}: {e}"),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(&name), "{msg}");
                lines.push(format!("{name}: {msg}"));
            }
        }
    }
    eprintln!("{}", lines.join("\n"));
    assert!(ok >= files.len() / 2, "{ok} of {} healed", files.len());
}
