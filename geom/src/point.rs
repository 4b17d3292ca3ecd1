//! Points, vectors and bounding boxes.

use serde::{Deserialize, Serialize};
use std::ops::{Add, Mul, Neg, Sub};

/// A point (or vector) in the plane, in model units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct P2 {
    /// Abscissa.
    pub x: f64,
    /// Ordinate.
    pub y: f64,
}

/// `(x, y)`, each number in its shortest round-trip form: how messages name a place.
impl std::fmt::Display for P2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

impl P2 {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64) -> Self {
        P2 { x, y }
    }
    /// Dot product.
    pub fn dot(self, o: P2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z-component of the cross product `self × o`.
    pub fn cross(self, o: P2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Euclidean length.
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }
    /// Distance to another point.
    pub fn dist(self, o: P2) -> f64 {
        (self - o).norm()
    }
    /// The vector turned a quarter turn counter-clockwise.
    pub fn perp(self) -> P2 {
        P2::new(-self.y, self.x)
    }
    /// Linear interpolation `self + t (o - self)`.
    pub fn lerp(self, o: P2, t: f64) -> P2 {
        P2::new(self.x + t * (o.x - self.x), self.y + t * (o.y - self.y))
    }
    /// Midpoint of two points.
    pub fn mid(self, o: P2) -> P2 {
        P2::new(0.5 * (self.x + o.x), 0.5 * (self.y + o.y))
    }
    /// True when both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    /// Coordinate along an axis: 0 is x, 1 is y.
    pub fn coord(self, axis: usize) -> f64 {
        if axis == 0 {
            self.x
        } else {
            self.y
        }
    }
    /// Copy with one coordinate replaced.
    pub fn with_coord(self, axis: usize, v: f64) -> P2 {
        if axis == 0 {
            P2::new(v, self.y)
        } else {
            P2::new(self.x, v)
        }
    }
}

impl Add for P2 {
    type Output = P2;
    fn add(self, o: P2) -> P2 {
        P2::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for P2 {
    type Output = P2;
    fn sub(self, o: P2) -> P2 {
        P2::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for P2 {
    type Output = P2;
    fn mul(self, s: f64) -> P2 {
        P2::new(self.x * s, self.y * s)
    }
}
impl Neg for P2 {
    type Output = P2;
    fn neg(self) -> P2 {
        P2::new(-self.x, -self.y)
    }
}

/// An axis-aligned bounding box. `BBox::EMPTY` contains nothing and is the identity of
/// [`BBox::union`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BBox {
    /// Lower-left corner.
    pub min: P2,
    /// Upper-right corner.
    pub max: P2,
}

impl BBox {
    /// The empty box.
    pub const EMPTY: BBox = BBox {
        min: P2::new(f64::INFINITY, f64::INFINITY),
        max: P2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    };
    /// The smallest box holding the given points.
    pub fn of_points<I: IntoIterator<Item = P2>>(pts: I) -> BBox {
        let mut b = BBox::EMPTY;
        for p in pts {
            b.add(p);
        }
        b
    }
    /// Grows the box to hold `p`.
    pub fn add(&mut self, p: P2) {
        self.min.x = self.min.x.min(p.x);
        self.min.y = self.min.y.min(p.y);
        self.max.x = self.max.x.max(p.x);
        self.max.y = self.max.y.max(p.y);
    }
    /// The union of two boxes.
    pub fn union(self, o: BBox) -> BBox {
        BBox {
            min: P2::new(self.min.x.min(o.min.x), self.min.y.min(o.min.y)),
            max: P2::new(self.max.x.max(o.max.x), self.max.y.max(o.max.y)),
        }
    }
    /// True when the box holds no point.
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y)
    }
    /// Width and height.
    pub fn size(&self) -> P2 {
        self.max - self.min
    }
    /// Centre point.
    pub fn center(&self) -> P2 {
        self.min.mid(self.max)
    }
    /// Closed containment test.
    pub fn contains(&self, p: P2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }
    /// True when the closed boxes share at least one point.
    pub fn overlaps(&self, o: &BBox) -> bool {
        self.min.x <= o.max.x
            && o.min.x <= self.max.x
            && self.min.y <= o.max.y
            && o.min.y <= self.max.y
    }
    /// The box grown by `d` on every side.
    pub fn inflate(&self, d: f64) -> BBox {
        BBox {
            min: self.min - P2::new(d, d),
            max: self.max + P2::new(d, d),
        }
    }
    /// Length of the diagonal (0 for an empty box).
    pub fn diagonal(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.size().norm()
        }
    }
}
