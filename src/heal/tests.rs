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
