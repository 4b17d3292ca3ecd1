//! Non-uniform rational B-splines: validation, de Boor evaluation, derivatives and the
//! decomposition into rational Bézier pieces (Boehm knot insertion) on which axis-line
//! crossings are computed exactly up to root isolation (see `roots`).

use crate::{GeomError, P2};
use serde::{Deserialize, Serialize};

/// A (possibly rational) B-spline curve of any degree. The parameter domain is
/// `[knots[degree], knots[ctrl.len()]]`; clamped and unclamped (periodic, once unwrapped)
/// knot vectors are both accepted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nurbs {
    /// Polynomial degree (≥ 1).
    pub degree: usize,
    /// Non-decreasing knot vector of length `ctrl.len() + degree + 1`.
    pub knots: Vec<f64>,
    /// Control points.
    pub ctrl: Vec<P2>,
    /// Positive weights, one per control point; `None` for a non-rational spline.
    pub weights: Option<Vec<f64>>,
}

/// A rational Bézier piece in homogeneous coordinates `(w x, w y, w)` over `[t0, t1]`.
#[derive(Clone, Debug)]
pub(crate) struct BezierPiece {
    pub t0: f64,
    pub t1: f64,
    pub h: Vec<[f64; 3]>,
}

impl Nurbs {
    /// Checks degree, knot vector, control points and weights, with a message naming the
    /// offending value.
    pub fn validate(&self) -> Result<(), GeomError> {
        let p = self.degree;
        let n = self.ctrl.len();
        let bad = |m: String| Err(GeomError::InvalidCurve(m));
        if p == 0 {
            return bad("NURBS degree 0".into());
        }
        if n < p + 1 {
            return bad(format!(
                "NURBS of degree {p} needs at least {} control points, has {n}",
                p + 1
            ));
        }
        if self.knots.len() != n + p + 1 {
            return bad(format!(
                "NURBS with {n} control points and degree {p} needs {} knots, has {}",
                n + p + 1,
                self.knots.len()
            ));
        }
        if self.knots.iter().any(|k| !k.is_finite()) {
            return bad("NURBS knot is not finite".into());
        }
        if let Some(i) = self.knots.windows(2).position(|w| w[1] < w[0]) {
            return bad(format!(
                "NURBS knots decrease at index {}: {} > {}",
                i,
                self.knots[i],
                self.knots[i + 1]
            ));
        }
        if let Some(i) = self.ctrl.iter().position(|c| !c.is_finite()) {
            return bad(format!(
                "NURBS control point {i} is not finite: {:?}",
                self.ctrl[i]
            ));
        }
        if let Some(w) = &self.weights {
            if w.len() != n {
                return bad(format!(
                    "NURBS has {n} control points but {} weights",
                    w.len()
                ));
            }
            if let Some(i) = w.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
                return bad(format!("NURBS weight {i} is not positive: {}", w[i]));
            }
        }
        let (a, b) = self.domain();
        if !(b > a) {
            return bad(format!("NURBS parameter domain [{a}, {b}] is empty"));
        }
        Ok(())
    }

    /// The parameter domain `[knots[p], knots[n]]`.
    pub fn domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.ctrl.len()])
    }

    fn weight(&self, i: usize) -> f64 {
        self.weights.as_ref().map_or(1.0, |w| w[i])
    }

    fn homogeneous(&self) -> Vec<[f64; 3]> {
        (0..self.ctrl.len())
            .map(|i| {
                let w = self.weight(i);
                [self.ctrl[i].x * w, self.ctrl[i].y * w, w]
            })
            .collect()
    }

    /// Index `k` of the knot span `[knots[k], knots[k+1])` holding `t`, within the domain.
    fn span(&self, t: f64) -> usize {
        let p = self.degree;
        let n = self.ctrl.len();
        if t >= self.knots[n] {
            // last non-empty span
            let mut k = n - 1;
            while k > p && self.knots[k] >= self.knots[n] {
                k -= 1;
            }
            return k;
        }
        if t <= self.knots[p] {
            let mut k = p;
            while k + 1 < n && self.knots[k + 1] <= self.knots[p] {
                k += 1;
            }
            return k;
        }
        // binary search in [p, n-1]
        let (mut lo, mut hi) = (p, n);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.knots[mid] <= t {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Homogeneous control point `i`: `(w x, w y, w)`.
    fn homog(&self, i: usize) -> [f64; 3] {
        let w = self.weight(i);
        [self.ctrl[i].x * w, self.ctrl[i].y * w, w]
    }

    /// De Boor's triangle in place on the `p + 1` control points `d` of span `k` (`d[j]` is
    /// control point `j + k - p` of a spline of degree `p` on `knots`); returns the point at
    /// `t`.
    fn deboor(p: usize, knots: &[f64], d: &mut [[f64; 3]], k: usize, t: f64) -> [f64; 3] {
        for r in 1..=p {
            for j in (r..=p).rev() {
                let i = j + k - p;
                let den = knots[i + p + 1 - r] - knots[i];
                let a = if den == 0.0 {
                    0.0
                } else {
                    (t - knots[i]) / den
                };
                let prev = d[j - 1];
                for (c, v) in d[j].iter_mut().enumerate() {
                    *v = (1.0 - a) * prev[c] + a * *v;
                }
            }
        }
        d[p]
    }

    /// Runs `f` on a scratch buffer of `len` homogeneous points: on the stack for the
    /// degrees CAD files use, so that evaluation does not allocate.
    fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [[f64; 3]]) -> R) -> R {
        const STACK: usize = 16;
        if len <= STACK {
            let mut buf = [[0.0; 3]; STACK];
            f(&mut buf[..len])
        } else {
            f(&mut vec![[0.0; 3]; len])
        }
    }

    /// Homogeneous point at `t` in span `k` (local: the `p + 1` control points of the span).
    fn homog_at(&self, k: usize, t: f64) -> [f64; 3] {
        let p = self.degree;
        Self::with_scratch(p + 1, |d| {
            for (j, dj) in d.iter_mut().enumerate() {
                *dj = self.homog(j + k - p);
            }
            Self::deboor(p, &self.knots, d, k, t)
        })
    }

    /// Point at parameter `t` (clamped to the domain). Costs O(degree²), whatever the
    /// number of control points, and does not allocate below degree 16.
    pub fn eval(&self, t: f64) -> P2 {
        let (a, b) = self.domain();
        let t = t.clamp(a, b);
        let k = self.span(t);
        let r = self.homog_at(k, t);
        P2::new(r[0] / r[2], r[1] / r[2])
    }

    /// First derivative at `t` (local and allocation-free as [`Nurbs::eval`]).
    pub fn deriv(&self, t: f64) -> P2 {
        let (a, b) = self.domain();
        let t = t.clamp(a, b);
        let p = self.degree;
        let k = self.span(t);
        let c = self.homog_at(k, t);
        // Derivative of the homogeneous curve: a spline of degree p-1 on knots[1..len-1]
        // whose control points q[i] = p (h[i+1] - h[i]) / (knots[i+p+1] - knots[i+1]); span
        // k of the curve is span k-1 there, with control points q[k-p..k].
        let dc = Self::with_scratch(p, |d| {
            for (j, dj) in d.iter_mut().enumerate() {
                let i = j + k - p;
                let den = self.knots[i + p + 1] - self.knots[i + 1];
                let s = if den == 0.0 { 0.0 } else { p as f64 / den };
                let (h0, h1) = (self.homog(i), self.homog(i + 1));
                *dj = [
                    (h1[0] - h0[0]) * s,
                    (h1[1] - h0[1]) * s,
                    (h1[2] - h0[2]) * s,
                ];
            }
            if p == 1 {
                d[0]
            } else {
                Self::deboor(p - 1, &self.knots[1..self.knots.len() - 1], d, k - 1, t)
            }
        });
        let w = c[2];
        P2::new(
            (dc[0] * w - c[0] * dc[2]) / (w * w),
            (dc[1] * w - c[1] * dc[2]) / (w * w),
        )
    }

    /// Rational Bézier pieces covering the domain, in parameter order.
    pub(crate) fn bezier_pieces(&self) -> Vec<BezierPiece> {
        let p = self.degree;
        let mut knots = self.knots.clone();
        let mut h = self.homogeneous();
        let (a, b) = self.domain();
        // Distinct knot values in [a, b], each raised to multiplicity >= p.
        let mut values: Vec<f64> = knots
            .iter()
            .copied()
            .filter(|&k| k >= a && k <= b)
            .collect();
        values.dedup();
        for u in values {
            let mult = knots.iter().filter(|&&k| k == u).count();
            for _ in mult..p {
                insert_knot(p, &mut knots, &mut h, u);
            }
        }
        let n = h.len();
        let mut out = Vec::new();
        for k in p..n {
            if knots[k] < knots[k + 1] && knots[k] >= a && knots[k + 1] <= b {
                out.push(BezierPiece {
                    t0: knots[k],
                    t1: knots[k + 1],
                    h: h[k - p..=k].to_vec(),
                });
            }
        }
        out
    }

    /// Applies a point map to the control points (exact for affine maps).
    pub fn map_points(&self, f: impl Fn(P2) -> P2) -> Nurbs {
        Nurbs {
            ctrl: self.ctrl.iter().map(|&c| f(c)).collect(),
            ..self.clone()
        }
    }
}

/// Boehm's algorithm: inserts knot `u` once.
fn insert_knot(p: usize, knots: &mut Vec<f64>, h: &mut Vec<[f64; 3]>, u: f64) {
    let n = h.len();
    // span k with knots[k] <= u < knots[k+1], k in [p, n-1]; for u at the domain end use
    // the last span with knots[k] < u.
    let mut k = p;
    for i in p..n {
        if knots[i] <= u && u < knots[i + 1] {
            k = i;
            break;
        }
        if knots[i] < u {
            k = i;
        }
    }
    let mut newh = Vec::with_capacity(n + 1);
    for i in 0..=n {
        if i + p <= k {
            newh.push(h[i]);
        } else if i > k {
            newh.push(h[i - 1]);
        } else {
            let den = knots[i + p] - knots[i];
            let a = if den == 0.0 {
                0.0
            } else {
                (u - knots[i]) / den
            };
            let mut q = [0.0; 3];
            for c in 0..3 {
                q[c] = (1.0 - a) * h[i - 1][c] + a * h[i][c];
            }
            newh.push(q);
        }
    }
    knots.insert(k + 1, u);
    *h = newh;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quarter_circle() -> Nurbs {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        Nurbs {
            degree: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            ctrl: vec![P2::new(1.0, 0.0), P2::new(1.0, 1.0), P2::new(0.0, 1.0)],
            weights: Some(vec![1.0, w, 1.0]),
        }
    }

    #[test]
    fn rational_quarter_circle_is_exact() {
        let c = quarter_circle();
        c.validate().unwrap();
        for i in 0..=20 {
            let p = c.eval(i as f64 / 20.0);
            assert!((p.norm() - 1.0).abs() < 1e-14, "{p:?}");
        }
        let d = c.deriv(0.5);
        let p = c.eval(0.5);
        assert!(d.dot(p).abs() < 1e-12, "tangent is perpendicular to radius");
    }

    #[test]
    fn bezier_pieces_reproduce_curve() {
        let c = Nurbs {
            degree: 3,
            knots: vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.6, 1.0, 1.0, 1.0, 1.0],
            ctrl: (0..6)
                .map(|i| P2::new(i as f64, ((i * 7) % 5) as f64))
                .collect(),
            weights: Some(vec![1.0, 2.0, 0.5, 1.0, 1.5, 1.0]),
        };
        c.validate().unwrap();
        let pieces = c.bezier_pieces();
        assert_eq!(pieces.len(), 3);
        for pc in &pieces {
            for j in 0..=4 {
                let s = j as f64 / 4.0;
                let t = pc.t0 + s * (pc.t1 - pc.t0);
                let x: Vec<f64> = pc.h.iter().map(|h| h[0]).collect();
                let y: Vec<f64> = pc.h.iter().map(|h| h[1]).collect();
                let w: Vec<f64> = pc.h.iter().map(|h| h[2]).collect();
                let ww = crate::roots::bernstein_eval(&w, s);
                let q = P2::new(
                    crate::roots::bernstein_eval(&x, s) / ww,
                    crate::roots::bernstein_eval(&y, s) / ww,
                );
                assert!(q.dist(c.eval(t)) < 1e-12, "{q:?} vs {:?}", c.eval(t));
            }
        }
    }

    #[test]
    fn unclamped_uniform_spline() {
        let c = Nurbs {
            degree: 2,
            knots: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            ctrl: vec![
                P2::new(0.0, 0.0),
                P2::new(1.0, 2.0),
                P2::new(2.0, 0.0),
                P2::new(3.0, 2.0),
            ],
            weights: None,
        };
        c.validate().unwrap();
        assert_eq!(c.domain(), (2.0, 4.0));
        let pieces = c.bezier_pieces();
        assert_eq!(pieces.len(), 2);
        // uniform quadratic B-spline starts at the midpoint of the first control leg
        assert!(c.eval(2.0).dist(P2::new(0.5, 1.0)) < 1e-14);
        let first = pieces[0].h[0];
        assert!((first[0] / first[2] - 0.5).abs() < 1e-14);
    }
}
