//! Unit tests of the whole healing pipeline on small drawings built in code.

use super::*;
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit, Meta};

fn p(x: f64, y: f64) -> P2 {
    P2::new(x, y)
}

fn line(d: &mut Drawing, a: P2, b: P2) -> usize {
    let id = d.curves.len();
    d.add_curve(Curve::line(a, b), Meta::new("LINE", Some(format!("{id}"))))
}

#[test]
fn single_square() {
    let mut d = Drawing::new("square.dxf", LengthUnit::Millimetre);
    let c = [p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.)];
    for i in 0..4 {
        line(&mut d, c[i], c[(i + 1) % 4]);
    }
    let h = heal(&d, &HealOptions::default()).unwrap();
    assert_eq!(h.model.faces.len(), 1);
    assert_eq!(h.model.edges.len(), 4);
    assert_eq!(h.model.vertices.len(), 4);
}

/// A circle drawn again as a full-turn arc starting at 357.19°, its radius 1e-8 larger (the
/// fuzzing find `fuzz/regressions/heal_soup/near_coincident_full_arcs`): one loop, merged as
/// a duplicate whatever the seams, and a valid model with one disk face.
#[test]
fn a_circle_drawn_again_as_a_full_turn_arc_elsewhere_is_one_loop() {
    let mut d = Drawing::new("loops.dxf", LengthUnit::Millimetre);
    let c = p(1400.0, 1400.0);
    d.add_curve(
        Curve::arc(
            c,
            350.0000035,
            357.1875f64.to_radians(),
            std::f64::consts::TAU,
        ),
        Meta::new("ARC", Some("1".into())),
    );
    d.add_curve(
        Curve::arc(c, 350.0, 0.0, std::f64::consts::TAU),
        Meta::new("ARC", Some("2".into())),
    );
    let h = heal(&d, &HealOptions::default()).unwrap();
    assert_eq!(h.model.faces.len(), 1);
    assert_eq!(h.report.counts.merges, 1, "{:?}", h.report.actions);
    let m = &h.model;
    let area = crate::model::loop_area(&m.curves, &m.edges, &m.faces[0].outer).abs();
    let want = std::f64::consts::PI * 350.0 * 350.0;
    assert!((area - want).abs() < 1e-6 * want, "{area} vs {want}");
}

/// Two arcs about one centre, radii 3 and 2.9999997, overlapping over part of their sweep,
/// and a line starting on the larger one (the fuzzing find
/// `fuzz/regressions/heal_soup/near_full_arcs_at_1e-60`, here at scale 1): relaxation
/// refits both arcs to one circle, which leaves the line's start 9.5e-8 inside it — a hair
/// the model's validation cannot tell from a crossing. The start moves onto the circle (a
/// snap onto the curve in the report), the circle is split there, and the model is valid.
#[test]
fn a_free_end_a_hair_inside_a_refitted_arc_becomes_a_t_junction() {
    use std::f64::consts::TAU;
    let mut d = Drawing::new("soup.dxf", LengthUnit::Unitless);
    line(&mut d, p(2., 3.), p(0., 4.));
    line(&mut d, p(0., 0.), p(2., 4.));
    let start = line(&mut d, p(2., 5.), p(5., 0.));
    let sweep = 21.0 / 32.0 * TAU;
    let arc = |r: f64, a0: f64| Curve::arc(p(5., 5.), r, a0, sweep);
    d.add_curve(
        arc(2.9999997, 165.0 / 256.0 * TAU),
        Meta::new("ARC", Some("4".into())),
    );
    d.add_curve(arc(3.0, 0.0), Meta::new("ARC", Some("5".into())));
    line(&mut d, p(1., 2.), p(-1e-5, 7.00001));
    line(&mut d, p(12., 12.), p(0., 0.));
    for region_mode in [RegionMode::All, RegionMode::default()] {
        let opts = HealOptions {
            region_mode,
            ..HealOptions::default()
        };
        let h = heal(&d, &opts).expect("a valid model");
        let label = d.curves[start].meta.label();
        let held = h.report.actions.iter().find(|a| {
            a.kind == ActionKind::Snap && a.cause == Cause::OntoCurve && a.sources.contains(&label)
        });
        let held = held.expect("the line's start snapped onto the circle");
        assert!(held.at.dist(p(2., 5.)) < 1e-9, "{held:?}");
        assert!(held.distance > 1e-8 && held.distance < 1e-6, "{held:?}");
        // the start is a vertex of three edges: the line's and the circle's two pieces
        let v = h
            .model
            .vertices
            .iter()
            .position(|v| v.pos.dist(p(2., 5.)) < 1e-6)
            .expect("a vertex at the line's start");
        let at_v = h
            .model
            .edges
            .iter()
            .filter(|e| e.start.0 as usize == v || e.end.0 as usize == v)
            .count();
        assert_eq!(at_v, 3);
    }
}

/// A hexagon nut drawn with its chamfer circle tangent to the six flats, the corners
/// rounded to six decimals as `qcad_M4_DIN934_t.dxf` has them: four flats pass 7.5e-8
/// outside the circle. Each touches it (a snap onto the circle with that gap in the
/// report), so the ring between hexagon and circle is six corner faces, not two faces
/// joined through channels 1e-8 of the drawing wide.
#[test]
fn lines_grazing_a_circle_within_the_snap_tolerance_touch_it() {
    let mut d = Drawing::new("nut.dxf", LengthUnit::Millimetre);
    let c = [
        p(4.041452, 0.0),
        p(2.020726, 3.5),
        p(-2.020726, 3.5),
        p(-4.041452, 0.0),
        p(-2.020726, -3.5),
        p(2.020726, -3.5),
    ];
    for i in 0..6 {
        line(&mut d, c[i], c[(i + 1) % 6]);
    }
    d.add_curve(
        Curve::arc(p(0., 0.), 3.5, 0.0, std::f64::consts::TAU),
        Meta::new("CIRCLE", Some("7".into())),
    );
    let h = heal(&d, &HealOptions::default()).unwrap();
    let touches: Vec<_> = h
        .report
        .actions
        .iter()
        .filter(|a| a.kind == ActionKind::Snap && a.cause == Cause::Touch)
        .collect();
    assert_eq!(touches.len(), 4, "{:?}", h.report.actions);
    for t in &touches {
        assert!((t.at.norm() - 3.5).abs() < 1e-12, "{t:?}");
        assert!(t.distance > 7e-8 && t.distance < 8e-8, "{t:?}");
    }
    let m = &h.model;
    assert_eq!(m.faces.len(), 7);
    let ring = (3f64.sqrt() / 2.0 * 49.0 - std::f64::consts::PI * 3.5 * 3.5) / 6.0;
    let corners = m
        .faces
        .iter()
        .map(|f| crate::model::loop_area(&m.curves, &m.edges, &f.outer).abs())
        .filter(|a| (a - ring).abs() < 1e-3 * ring)
        .count();
    assert_eq!(corners, 6);
    // a vertex at each of the six points of contact
    for k in 0..6 {
        let a = (30.0 + 60.0 * k as f64).to_radians();
        let q = p(3.5 * a.cos(), 3.5 * a.sin());
        assert!(m.vertices.iter().any(|v| v.pos.dist(q) < 1e-6), "{q:?}");
    }
}

/// A line passing a circle farther than the snap tolerance keeps its gap: a channel that
/// wide is the drawing's.
#[test]
fn a_line_passing_a_circle_beyond_the_snap_tolerance_stays_apart() {
    let mut d = Drawing::new("pass.dxf", LengthUnit::Millimetre);
    d.add_curve(
        Curve::arc(p(0., 0.), 1.0, 0.0, std::f64::consts::TAU),
        Meta::new("CIRCLE", Some("1".into())),
    );
    let h0 = heal(&d, &HealOptions::default()).unwrap();
    let snap = h0.report.tolerance;
    let y = 1.0 + 4.0 * snap.max(1e-4);
    line(&mut d, p(-2., y), p(2., y));
    let h = heal(&d, &HealOptions::default()).unwrap();
    assert!(
        !h.report.actions.iter().any(|a| a.cause == Cause::Touch),
        "{:?}",
        h.report.actions
    );
}

/// Two half-disks whose arcs lie on circles 1.6e-7 apart (centres and radii within the
/// snap tolerance, as a round cap refitted to a snapped end lies beside the next stroke's
/// cap in `fuzz/regressions/svg/stroke_outlines_touching`), overlapping over a quarter
/// turn: the healer takes the arcs for one circle, so it must also cut them as one. Both
/// come out on exactly one circle and the model is valid.
#[test]
fn arcs_on_circles_a_hair_apart_are_put_on_one_circle() {
    use std::f64::consts::PI;
    let mut d = Drawing::new("caps.dxf", LengthUnit::Millimetre);
    d.add_curve(
        Curve::arc(p(0., 0.), 1.0, 0.5 * PI, PI),
        Meta::new("ARC", Some("1".into())),
    );
    line(&mut d, p(0., -1.), p(0., 1.));
    let (c, r) = (p(2.7e-8, 1.6e-7), 1.0 - 2.8e-8);
    let a0 = 0.75 * PI;
    d.add_curve(Curve::arc(c, r, a0, PI), Meta::new("ARC", Some("3".into())));
    let at = |t: f64| p(c.x + r * t.cos(), c.y + r * t.sin());
    line(&mut d, at(a0 + PI), at(a0));
    let h = heal(&d, &HealOptions::default()).expect("a valid model");
    let same: Vec<_> = h
        .report
        .actions
        .iter()
        .filter(|a| a.cause == Cause::SameCircle)
        .collect();
    assert_eq!(same.len(), 1, "{:?}", h.report.actions);
    assert!(
        same[0].distance > 1e-8 && same[0].distance < 1e-6,
        "{same:?}"
    );
    let m = &h.model;
    let circles: Vec<(P2, f64)> = m
        .curves
        .iter()
        .filter_map(|k| match k {
            Curve::Arc(a) => Some((a.center, a.radius)),
            _ => None,
        })
        .collect();
    assert!(!circles.is_empty());
    assert!(
        circles.iter().all(|&k| k == (p(0., 0.), 1.0)),
        "{circles:?}"
    );
}
