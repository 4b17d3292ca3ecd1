//! Property tests of the healing builder: random layouts of axis-aligned rectangles and
//! circles (plates, plates with holes, islands in holes, rectangles touching along an edge),
//! drawn as separate LINE entities whose end points are scattered below the snap tolerance,
//! must heal into a valid model with the expected faces, holes and shared edges, whatever
//! the scatter, and the same model on every run.

use proptest::prelude::*;
use qdconvert::heal::{heal, HealOptions};
use qdconvert::model::Side;
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit, Meta};

const TOL: f64 = 1e-3;
const CELL: f64 = 10.0;

/// What one grid cell holds.
#[derive(Clone, Debug)]
enum Shape {
    Empty,
    Rect { m: [f64; 4] },
    Circle { r: f64 },
    RectHole { m: [f64; 4], r: f64 },
    RectHoleIsland { m: [f64; 4], r: f64, s: f64 },
    Touching { m: [f64; 4], split: f64 },
    TwoHoles { m: [f64; 4], r: f64 },
}

fn shape() -> impl Strategy<Value = Shape> {
    let margins = || prop::array::uniform4(0.3f64..1.5);
    prop_oneof![
        Just(Shape::Empty),
        margins().prop_map(|m| Shape::Rect { m }),
        (1.0f64..4.5).prop_map(|r| Shape::Circle { r }),
        (margins(), 0.5f64..2.5).prop_map(|(m, r)| Shape::RectHole { m, r }),
        (margins(), 1.5f64..2.8, 0.3f64..0.9).prop_map(|(m, r, s)| Shape::RectHoleIsland {
            m,
            r,
            s
        }),
        (margins(), 0.3f64..0.7).prop_map(|(m, split)| Shape::Touching { m, split }),
        (margins(), 0.4f64..1.0).prop_map(|(m, r)| Shape::TwoHoles { m, r }),
    ]
}

/// A drawing under construction with a source of end point scatter.
struct Builder {
    d: Drawing,
    jitter: Vec<(f64, f64)>,
    k: usize,
}

impl Builder {
    fn next(&mut self) -> P2 {
        let (a, r) = self.jitter[self.k % self.jitter.len()];
        self.k += 1;
        P2::new(a.cos() * r, a.sin() * r)
    }
    fn line(&mut self, a: P2, b: P2) {
        let (ja, jb) = (self.next(), self.next());
        let id = self.d.curves.len();
        self.d.add_curve(
            Curve::line(a + ja, b + jb),
            Meta::new("LINE", Some(format!("{id:X}"))),
        );
    }
    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        let c = [
            P2::new(x0, y0),
            P2::new(x1, y0),
            P2::new(x1, y1),
            P2::new(x0, y1),
        ];
        for i in 0..4 {
            self.line(c[i], c[(i + 1) % 4]);
        }
    }
    fn circle(&mut self, c: P2, r: f64) {
        let j = self.next();
        let id = self.d.curves.len();
        self.d.add_curve(
            Curve::arc(c + j, r, j.x * 1e3, std::f64::consts::TAU),
            Meta::new("CIRCLE", Some(format!("{id:X}"))),
        );
    }
}

/// Draws the layout; returns the expected hole count of every face (sorted) and the
/// number of shared edges.
fn draw(shapes: &[Shape], cols: usize, b: &mut Builder) -> (Vec<usize>, usize) {
    let mut faces = Vec::new();
    let mut shared = 0;
    for (i, s) in shapes.iter().enumerate() {
        let (x, y) = ((i % cols) as f64 * CELL, (i / cols) as f64 * CELL);
        let c = P2::new(x + CELL / 2.0, y + CELL / 2.0);
        let bx = |m: &[f64; 4]| (x + m[0], y + m[1], x + CELL - m[2], y + CELL - m[3]);
        match s {
            Shape::Empty => {}
            Shape::Rect { m } => {
                let (x0, y0, x1, y1) = bx(m);
                b.rect(x0, y0, x1, y1);
                faces.push(0);
            }
            Shape::Circle { r } => {
                b.circle(c, *r);
                faces.push(0);
            }
            Shape::RectHole { m, r } => {
                let (x0, y0, x1, y1) = bx(m);
                b.rect(x0, y0, x1, y1);
                b.circle(c, *r);
                faces.push(1);
            }
            Shape::RectHoleIsland { m, r, s } => {
                let (x0, y0, x1, y1) = bx(m);
                b.rect(x0, y0, x1, y1);
                b.circle(c, *r);
                b.rect(c.x - s, c.y - s, c.x + s, c.y + s);
                faces.push(1);
                faces.push(0);
            }
            Shape::Touching { m, split } => {
                let (x0, y0, x1, y1) = bx(m);
                let xs = x0 + (x1 - x0) * split;
                b.rect(x0, y0, xs, y1);
                b.rect(xs, y0, x1, y1);
                faces.push(0);
                faces.push(0);
                shared += 1;
            }
            Shape::TwoHoles { m, r } => {
                let (x0, y0, x1, y1) = bx(m);
                b.rect(x0, y0, x1, y1);
                b.circle(P2::new(c.x - 1.8, c.y), *r);
                b.circle(P2::new(c.x + 1.8, c.y), *r);
                faces.push(2);
            }
        }
    }
    faces.sort();
    (faces, shared)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn scattered_layouts_heal(
        shapes in prop::collection::vec(shape(), 1..10),
        jitter in prop::collection::vec((0.0f64..std::f64::consts::TAU, 0.0f64..0.45 * TOL), 1..64),
    ) {
        let cols = 3;
        let mut b = Builder { d: Drawing::new("props.dxf", LengthUnit::Millimetre), jitter, k: 0 };
        let (want, shared) = draw(&shapes, cols, &mut b);
        let opts = HealOptions { tolerance: Some(TOL), ..HealOptions::default() };
        if want.is_empty() {
            prop_assert!(heal(&b.d, &opts).is_err());
            return Ok(());
        }
        let h = match heal(&b.d, &opts) {
            Ok(h) => h,
            Err(e) => return Err(TestCaseError::fail(format!("{e}"))),
        };
        let mut got: Vec<usize> = h.model.faces.iter().map(|f| f.holes.len()).collect();
        got.sort();
        prop_assert_eq!(&got, &want, "{}", h.report.summary());
        let s = h.model.sides.iter().filter(|s| matches!(s, [Side::Face(a), Side::Face(c)] if a != c)).count();
        prop_assert_eq!(s, shared);
        prop_assert!(h.model.faces.iter().all(|f| f.embedded_edges.is_empty()));
        let again = heal(&b.d, &opts).unwrap();
        prop_assert_eq!(&again, &h);
    }
}
