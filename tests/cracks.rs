//! Thesis §3.7, Fig. 3.21: two squares drawn to touch, left 1e-3 apart by a poor CAD tool.
//! With `close_cracks` and the thesis's fMCP = 4, they become two faces sharing an edge (the
//! crack is narrower than the merge distance of their cells) and the mesh has no sliver;
//! without it the crack is kept and named in the heal report.

use qdconvert::check::sanity_check;
use qdconvert::model::{Mcp, Side};
use qdconvert::pipeline::{self, ConvertOptions};
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit, Meta};

fn squares(gap: f64) -> Drawing {
    let mut d = Drawing::new("squares.dxf", LengthUnit::Millimetre);
    for x0 in [0.0, 1.0 + gap] {
        let c =
            [(x0, 0.0), (x0 + 1.0, 0.0), (x0 + 1.0, 1.0), (x0, 1.0)].map(|(x, y)| P2::new(x, y));
        for i in 0..4 {
            let m = Meta::new("LINE", Some(format!("{:X}", d.curves.len() + 1)));
            d.add_curve(Curve::line(c[i], c[(i + 1) % 4]), m);
        }
    }
    d
}

fn run(close: bool) -> (pipeline::Prepared, pipeline::Converted) {
    let mut opts = ConvertOptions {
        close_cracks: close,
        ..Default::default()
    };
    opts.mesh.partition.default_face_mcp = Some(Mcp::Depth(4));
    let p = pipeline::prepare(squares(1e-3), &opts, 0.0).unwrap();
    let c = pipeline::mesh_and_write(&p, None, &opts).unwrap();
    sanity_check(&p.model, &c.mesh).unwrap();
    (p, c)
}

#[test]
fn two_squares_a_hair_apart_share_an_edge_when_cracks_close() {
    let (p, c) = run(true);
    let m = &p.model;
    assert_eq!(m.faces.len(), 2);
    let shared = m
        .sides
        .iter()
        .filter(|s| matches!(s, [Side::Face(a), Side::Face(b)] if a != b))
        .count();
    assert_eq!(shared, 1, "{}", p.heal_report.summary());
    assert!(
        p.heal_report
            .warnings
            .iter()
            .any(|w| w.starts_with("closed 7 crack(s)")),
        "{:?}",
        p.heal_report.warnings
    );
    // the thesis's plain CDT has its worst quality in the thousandths; the merged quadtree
    // mesh has none below the 45° right triangles' neighbourhood
    let q = &c.stats.quality;
    assert!(q.q_min > 0.5, "Q min {}", q.q_min);
    assert!(q.min_angle_deg > 40.0, "min angle {}", q.min_angle_deg);
    assert!((c.stats.surfaces.iter().map(|s| s.area).sum::<f64>() - 2.001).abs() < 1e-9);
}

#[test]
fn cracks_are_kept_and_named_by_default() {
    let (p, _) = run(false);
    let shared = p
        .model
        .sides
        .iter()
        .filter(|s| matches!(s, [Side::Face(a), Side::Face(b)] if a != b))
        .count();
    assert_eq!(shared, 0);
    assert!(
        p.heal_report
            .warnings
            .iter()
            .any(|w| w.contains("only 1.000e-3 apart") && w.contains("--close-cracks")),
        "{:?}",
        p.heal_report.warnings
    );
}
