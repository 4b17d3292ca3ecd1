//! Hostile sizes fail fast with an error naming the limit (issue "robustness"): a grid of
//! crossing lines past the healing budget, a mesh request past `max_elements` (predicted, or
//! a partition growing past its share of the budget), coordinates
//! beyond what the arithmetic holds; and a drawing meshes the same at any scale it accepts.

use qdconvert::engine::EngineError;
use qdconvert::heal::{heal, HealError, HealOptions};
use qdconvert::model::Mcp;
use qdconvert::pipeline::{self, ConvertOptions};
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit, Meta};
use std::time::{Duration, Instant};

fn add(d: &mut Drawing, c: Curve) {
    let m = Meta::new("LINE", Some(format!("{:X}", d.curves.len() + 1)));
    d.add_curve(c, m);
}

/// A square of side `s` with a circle of radius 0.3 s inside, unitless. (A radius of 0.25 s
/// makes the circle touch the grid lines x, y = 0.25 s, 0.75 s: slivers whose quality,
/// about 1e-7, moves by percents with the rounding of the scaled input.)
fn plate(s: f64) -> Drawing {
    let mut d = Drawing::new("plate.dxf", LengthUnit::Unitless);
    let c = [(0.0, 0.0), (s, 0.0), (s, s), (0.0, s)].map(|(x, y)| P2::new(x, y));
    for i in 0..4 {
        add(&mut d, Curve::line(c[i], c[(i + 1) % 4]));
    }
    add(&mut d, Curve::circle(P2::new(0.5 * s, 0.5 * s), 0.3 * s));
    d
}

#[test]
fn a_grid_of_crossings_past_the_budget_is_refused_quickly() {
    // 3 000 x 3 000 crossing lines: 9 million crossings
    let mut d = Drawing::new("grid.dxf", LengthUnit::Millimetre);
    let n = 3000;
    for i in 0..n {
        let x = i as f64;
        add(&mut d, Curve::line(P2::new(x, -1.0), P2::new(x, n as f64)));
        add(&mut d, Curve::line(P2::new(-1.0, x), P2::new(n as f64, x)));
    }
    let t = Instant::now();
    match heal(&d, &HealOptions::default()) {
        Err(HealError::TooLarge { file, what }) => {
            assert_eq!(file, "grid.dxf");
            assert!(what.contains("crossings"), "{what}");
        }
        other => panic!(
            "expected a refusal, got {:?}",
            other.map(|h| h.report.summary())
        ),
    }
    assert!(t.elapsed() < Duration::from_secs(120), "{:?}", t.elapsed());
}

#[test]
fn a_mesh_past_max_elements_is_refused_before_it_is_made() {
    let mut opts = ConvertOptions::default();
    let p = pipeline::prepare(plate(1.0), &opts, 0.0).unwrap();
    // depth 16 over the whole square: about 8.6e9 triangles, more than 2^31 nodes
    opts.mesh.partition.default_face_mcp = Some(Mcp::Depth(16));
    let t = Instant::now();
    let e = pipeline::mesh_and_write(&p, None, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--max-elements") && e.contains("triangles"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(120), "{:?}", t.elapsed());
    // an explicit budget
    opts.mesh.partition.default_face_mcp = Some(Mcp::Depth(6));
    opts.mesh.max_elements = Some(1000);
    let e = qdconvert::mesh_model(&p.model, &opts.mesh).unwrap_err();
    match e {
        EngineError::TooLarge {
            triangles, limit, ..
        } => {
            assert_eq!(limit, 1000);
            assert!(triangles > 1000);
        }
        other => panic!("{other}"),
    }
    opts.mesh.max_elements = Some(100_000);
    assert!(qdconvert::mesh_model(&p.model, &opts.mesh).is_ok());
}

/// A slot 0.9 long and 1e-4 wide inside a square (ten times the healing's snap distance),
/// automatic sizes: the partition refines along the whole strip (tens of thousands of
/// cells). With an element budget of 5 000 it stops at four cells per allowed triangle and
/// says where and what to change, instead of building the whole tree before the budget is
/// checked.
#[test]
fn a_partition_past_the_budget_stops_while_it_is_built() {
    let mut d = plate(1.0);
    let slot =
        [(0.05, 0.1), (0.95, 0.1), (0.95, 0.1001), (0.05, 0.1001)].map(|(x, y)| P2::new(x, y));
    for i in 0..4 {
        add(&mut d, Curve::line(slot[i], slot[(i + 1) % 4]));
    }
    let mut opts = ConvertOptions {
        sizing: pipeline::Sizing::Auto,
        ..Default::default()
    };
    let p = pipeline::prepare(d, &opts, 0.0).unwrap();
    opts.mesh.max_elements = Some(5_000);
    let t = Instant::now();
    match pipeline::mesh_and_write(&p, None, &opts) {
        Ok(c) => panic!("meshed: {} triangles", c.stats.triangles),
        Err(e) => {
            let e = e.to_string();
            assert!(
                e.contains("20000 cells") && e.contains("--max-elements") && e.contains("near (0."),
                "{e}"
            );
        }
    }
    assert!(t.elapsed() < Duration::from_secs(60), "{:?}", t.elapsed());
    // with room for it, the same model meshes
    opts.mesh.max_elements = Some(2_000_000);
    let c = pipeline::mesh_and_write(&p, None, &opts).unwrap();
    assert!(c.stats.triangles > 5_000, "{}", c.stats.triangles);
}

/// The plate at scales from 1e-200 to 1e200 (and a millimetre drawing, whose snap floor is
/// an absolute length): the same faces, counts and qualities as at scale 1, node
/// coordinates the unit mesh's times the scale, areas in the drawing's units (null in JSON
/// once they pass the floating-point range); beyond 1e290 or below 1e-290, a clear refusal.
/// Drawings outside 2^±64 are meshed in a power-of-two multiple of their units
/// (`qdconvert::frame`), which the error messages name.
#[test]
fn the_same_mesh_at_any_accepted_scale_and_a_clear_error_beyond() {
    let opts = ConvertOptions {
        sizing: pipeline::Sizing::Auto,
        ..Default::default()
    };
    struct Run {
        counts: (usize, usize, usize, usize),
        q_min: f64,
        min_angle: f64,
        width: f64,
        area: f64,
        tolerance: f64,
    }
    let run = |d: Drawing| {
        let p = pipeline::prepare(d, &opts, 0.0).unwrap();
        let c = pipeline::mesh_and_write(&p, None, &opts).unwrap();
        let xs = c.mesh.nodes.iter().map(|n| n[0]);
        let width = xs.clone().fold(f64::MIN, f64::max) - xs.fold(f64::MAX, f64::min);
        Run {
            counts: (
                c.stats.triangles,
                c.stats.nodes,
                c.stats.lines,
                c.stats.surfaces.len(),
            ),
            q_min: c.stats.quality.q_min,
            min_angle: c.stats.quality.min_angle_deg,
            width,
            area: c.stats.surfaces.iter().map(|s| s.area).sum(),
            tolerance: c.heal_report.tolerance,
        }
    };
    for mm in [false, true] {
        let drawing = |s: f64| {
            let mut d = plate(s);
            if mm {
                d.unit = LengthUnit::Millimetre;
            }
            d
        };
        let unit = run(drawing(1.0));
        for s in [
            1e-200, 1e-100, 1e-57, 1e-20, 1e-3, 1e3, 1e20, 1e57, 1e100, 1e200,
        ] {
            let r = run(drawing(s));
            let at = format!("scale {s}, millimetres {mm}");
            assert_eq!(r.counts, unit.counts, "{at}");
            assert!(
                (r.q_min - unit.q_min).abs() < 1e-9,
                "{at}: Q min {} vs {}",
                r.q_min,
                unit.q_min
            );
            assert!(
                (r.min_angle - unit.min_angle).abs() < 1e-9,
                "{at}: min angle {} vs {}",
                r.min_angle,
                unit.min_angle
            );
            assert!(
                (r.width / s - unit.width).abs() < 1e-12,
                "{at}: width {}",
                r.width
            );
            // the snap rule: 1e-5 of the extent; a millimetre drawing snaps at no less than
            // 1 nm, or 1e-4 of its extent when that is smaller
            let extent = s * 2f64.sqrt();
            let snap = if mm {
                (1e-5 * extent).max((1e-4 * extent).min(1e-6))
            } else {
                1e-5 * extent
            };
            assert!(
                (r.tolerance / snap - 1.0).abs() < 1e-9,
                "{at}: tolerance {} vs {snap}",
                r.tolerance
            );
            let area = unit.area * s * s;
            if area.is_finite() && area > 1e-280 {
                assert!(
                    (r.area / area - 1.0).abs() < 1e-9,
                    "{at}: area {} vs {area}",
                    r.area
                );
            } else if area.is_infinite() {
                assert!(r.area.is_infinite(), "{at}: area {}", r.area);
            } else if area < 1e-300 {
                assert!(r.area.is_nan(), "{at}: area {}", r.area);
            }
        }
    }
    for (s, why) in [(1e300, "beyond 1e290"), (1e-300, "below 1e-290")] {
        let e = pipeline::prepare(plate(s), &opts, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("plate.dxf") && e.contains(why), "{e}");
    }
}
