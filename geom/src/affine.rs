//! Planar affine maps `p ↦ A p + t`: block placements, OCS transforms, SVG transforms and
//! the engine's normalisation of a model into its root cell.

use crate::P2;
use serde::{Deserialize, Serialize};

/// An affine map `x' = a x + b y + c`, `y' = d x + e y + f`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Affine2 {
    /// Row-major coefficients `[a, b, c, d, e, f]`.
    pub m: [f64; 6],
}

impl Default for Affine2 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Affine2 {
    /// The identity map.
    pub const IDENTITY: Affine2 = Affine2 {
        m: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    };

    /// Translation by `(tx, ty)`.
    pub fn translate(tx: f64, ty: f64) -> Self {
        Affine2 {
            m: [1.0, 0.0, tx, 0.0, 1.0, ty],
        }
    }
    /// Scaling about the origin.
    pub fn scale(sx: f64, sy: f64) -> Self {
        Affine2 {
            m: [sx, 0.0, 0.0, 0.0, sy, 0.0],
        }
    }
    /// Counter-clockwise rotation about the origin by `angle` radians.
    pub fn rotate(angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        Affine2 {
            m: [c, -s, 0.0, s, c, 0.0],
        }
    }
    /// `self ∘ other`: first `other`, then `self`.
    pub fn then_after(&self, other: &Affine2) -> Affine2 {
        let [a, b, c, d, e, f] = self.m;
        let [a2, b2, c2, d2, e2, f2] = other.m;
        Affine2 {
            m: [
                a * a2 + b * d2,
                a * b2 + b * e2,
                a * c2 + b * f2 + c,
                d * a2 + e * d2,
                d * b2 + e * e2,
                d * c2 + e * f2 + f,
            ],
        }
    }
    /// `other ∘ self`: first `self`, then `other`.
    pub fn then(&self, other: &Affine2) -> Affine2 {
        other.then_after(self)
    }
    /// Image of a point.
    pub fn apply(&self, p: P2) -> P2 {
        let [a, b, c, d, e, f] = self.m;
        P2::new(a * p.x + b * p.y + c, d * p.x + e * p.y + f)
    }
    /// Image of a vector (the linear part only).
    pub fn apply_vec(&self, v: P2) -> P2 {
        let [a, b, _, d, e, _] = self.m;
        P2::new(a * v.x + b * v.y, d * v.x + e * v.y)
    }
    /// Determinant of the linear part (negative for a mirror).
    pub fn det(&self) -> f64 {
        self.m[0] * self.m[4] - self.m[1] * self.m[3]
    }
    /// If the map is a similarity (rotation, uniform scale, optional mirror, translation)
    /// within a relative tolerance, its scale factor.
    pub fn similarity_scale(&self) -> Option<f64> {
        let [a, b, _, d, e, _] = self.m;
        let c1 = a.hypot(d);
        let c2 = b.hypot(e);
        let dot = a * b + d * e;
        let tol = 1e-12 * c1.max(c2);
        if (c1 - c2).abs() <= tol && dot.abs() <= tol * c1.max(c2) && c1 > 0.0 {
            Some(0.5 * (c1 + c2))
        } else {
            None
        }
    }
    /// The inverse map, when the linear part is invertible.
    pub fn inverse(&self) -> Option<Affine2> {
        let det = self.det();
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let [a, b, c, d, e, f] = self.m;
        let ia = e / det;
        let ib = -b / det;
        let id = -d / det;
        let ie = a / det;
        Some(Affine2 {
            m: [ia, ib, -(ia * c + ib * f), id, ie, -(id * c + ie * f)],
        })
    }
    /// True when every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.m.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_and_invert() {
        let t = Affine2::translate(3.0, -2.0)
            .then_after(&Affine2::rotate(0.7))
            .then_after(&Affine2::scale(2.0, 0.5));
        let p = P2::new(1.25, -4.0);
        let q = t.apply(p);
        let back = t.inverse().unwrap().apply(q);
        assert!(back.dist(p) < 1e-12);
        assert!(t.similarity_scale().is_none());
        let s = Affine2::rotate(0.3).then(&Affine2::scale(3.0, 3.0));
        assert!((s.similarity_scale().unwrap() - 3.0).abs() < 1e-12);
        let mirror = Affine2::scale(-1.0, 1.0);
        assert_eq!(mirror.similarity_scale(), Some(1.0));
        assert!(mirror.det() < 0.0);
    }
}
