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
