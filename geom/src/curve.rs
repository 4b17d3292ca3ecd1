//! The curve kinds and their queries.

use crate::nurbs::Nurbs;
use crate::roots::bernstein_roots;
use crate::{Affine2, BBox, P2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Invalid geometry, with the offending value in the message.
#[derive(Debug, Clone, PartialEq)]
pub enum GeomError {
    /// A curve whose definition is inconsistent (a NaN, a zero radius, a bad knot vector).
    InvalidCurve(String),
}

impl std::fmt::Display for GeomError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GeomError::InvalidCurve(m) => write!(f, "invalid curve: {m}"),
        }
    }
}
impl std::error::Error for GeomError {}

/// Which coordinate an axis-aligned line fixes: `Axis::X` is the line `x = c`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Axis {
    /// The vertical line `x = c`.
    X,
    /// The horizontal line `y = c`.
    Y,
}

impl Axis {
    /// 0 for X, 1 for Y.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
        }
    }
    /// The other axis.
    pub fn other(self) -> Axis {
        match self {
            Axis::X => Axis::Y,
            Axis::Y => Axis::X,
        }
    }
}

/// A straight segment from `a` (t = 0) to `b` (t = 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Line {
    /// Start point.
    pub a: P2,
    /// End point.
    pub b: P2,
}

/// A circular arc: `center + radius (cos θ, sin θ)` with `θ = start + t sweep`, t ∈ [0, 1].
/// A positive sweep runs counter-clockwise; `|sweep| = 2π` is a full circle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arc {
    /// Centre.
    pub center: P2,
    /// Radius (> 0).
    pub radius: f64,
    /// Start angle, radians.
    pub start: f64,
    /// Signed sweep, radians, 0 < |sweep| ≤ 2π.
    pub sweep: f64,
}

/// An elliptic arc `center + u cos φ + v sin φ`, `φ = start + t sweep`, t ∈ [0, 1], where
/// `u` and `v` are conjugate semi-diameters (perpendicular for the principal axes, but any
/// affine image of an ellipse keeps this form with the same angles).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EllipticArc {
    /// Centre.
    pub center: P2,
    /// First conjugate semi-diameter (the major axis for a DXF ellipse).
    pub u: P2,
    /// Second conjugate semi-diameter.
    pub v: P2,
    /// Start eccentric angle, radians.
    pub start: f64,
    /// Signed sweep, radians, 0 < |sweep| ≤ 2π.
    pub sweep: f64,
}

/// An exact planar curve. Parameters: `[0, 1]` for lines and arcs, the knot domain for a
/// NURBS, `[0, n-1]` for a polyline of `n` points (vertex `i` at `t = i`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Curve {
    /// Straight segment.
    Line(Line),
    /// Circular arc or full circle.
    Arc(Arc),
    /// Elliptic arc or full ellipse.
    Elliptic(EllipticArc),
    /// NURBS / B-spline.
    Nurbs(Nurbs),
    /// Chain of straight segments (a discretised curve, kept as one edge).
    Polyline(Vec<P2>),
}

impl Curve {
    /// A straight segment.
    pub fn line(a: P2, b: P2) -> Curve {
        Curve::Line(Line { a, b })
    }
    /// A circular arc from angle `start` sweeping `sweep` radians.
    pub fn arc(center: P2, radius: f64, start: f64, sweep: f64) -> Curve {
        Curve::Arc(Arc {
            center,
            radius,
            start,
            sweep,
        })
    }
    /// A full counter-clockwise circle starting at angle 0.
    pub fn circle(center: P2, radius: f64) -> Curve {
        Curve::arc(center, radius, 0.0, TAU)
    }

    /// Short name of the kind, for reports.
    pub fn kind(&self) -> &'static str {
        match self {
            Curve::Line(_) => "line",
            Curve::Arc(_) => "arc",
            Curve::Elliptic(_) => "elliptic arc",
            Curve::Nurbs(_) => "nurbs",
            Curve::Polyline(_) => "polyline",
        }
    }

    /// Checks finiteness and the kind's own constraints.
    pub fn validate(&self) -> Result<(), GeomError> {
        let bad = |m: String| Err(GeomError::InvalidCurve(m));
        match self {
            Curve::Line(l) => {
                if !(l.a.is_finite() && l.b.is_finite()) {
                    return bad(format!(
                        "line with a non-finite end point {:?} -> {:?}",
                        l.a, l.b
                    ));
                }
            }
            Curve::Arc(a) => {
                if !(a.center.is_finite()
                    && a.start.is_finite()
                    && a.sweep.is_finite()
                    && a.radius.is_finite())
                {
                    return bad(format!("arc with a non-finite value: {a:?}"));
                }
                if a.radius <= 0.0 {
                    return bad(format!("arc radius {} is not positive", a.radius));
                }
                if a.sweep == 0.0 || a.sweep.abs() > TAU * (1.0 + 1e-12) {
                    return bad(format!("arc sweep {} is outside (0, 2π]", a.sweep));
                }
            }
            Curve::Elliptic(e) => {
                if !(e.center.is_finite()
                    && e.u.is_finite()
                    && e.v.is_finite()
                    && e.start.is_finite()
                    && e.sweep.is_finite())
                {
                    return bad(format!("elliptic arc with a non-finite value: {e:?}"));
                }
                if e.u.cross(e.v) == 0.0 {
                    return bad(format!(
                        "elliptic arc with collinear axes {:?}, {:?}",
                        e.u, e.v
                    ));
                }
                if e.sweep == 0.0 || e.sweep.abs() > TAU * (1.0 + 1e-12) {
                    return bad(format!("elliptic arc sweep {} is outside (0, 2π]", e.sweep));
                }
            }
            Curve::Nurbs(n) => n.validate()?,
            Curve::Polyline(p) => {
                if p.len() < 2 {
                    return bad(format!("polyline with {} points", p.len()));
                }
                if let Some(i) = p.iter().position(|q| !q.is_finite()) {
                    return bad(format!("polyline point {i} is not finite: {:?}", p[i]));
                }
            }
        }
        Ok(())
    }

    /// Parameter range `(t0, t1)`, `t0 < t1`.
    pub fn range(&self) -> (f64, f64) {
        match self {
            Curve::Line(_) | Curve::Arc(_) | Curve::Elliptic(_) => (0.0, 1.0),
            Curve::Nurbs(n) => n.domain(),
            Curve::Polyline(p) => (0.0, (p.len() - 1) as f64),
        }
    }

    /// Point at parameter `t`.
    pub fn eval(&self, t: f64) -> P2 {
        match self {
            Curve::Line(l) => {
                if t == 0.0 {
                    l.a
                } else if t == 1.0 {
                    l.b
                } else {
                    l.a.lerp(l.b, t)
                }
            }
            Curve::Arc(a) => {
                let th = a.start + t * a.sweep;
                a.center + P2::new(th.cos(), th.sin()) * a.radius
            }
            Curve::Elliptic(e) => {
                let ph = e.start + t * e.sweep;
                e.center + e.u * ph.cos() + e.v * ph.sin()
            }
            Curve::Nurbs(n) => n.eval(t),
            Curve::Polyline(p) => {
                let last = p.len() - 1;
                let t = t.clamp(0.0, last as f64);
                let i = (t.floor() as usize).min(last);
                let f = t - i as f64;
                if f == 0.0 || i == last {
                    p[i]
                } else {
                    p[i].lerp(p[i + 1], f)
                }
            }
        }
    }

    /// Derivative `dP/dt` at `t` (for a polyline, of the segment holding `t`).
    pub fn deriv(&self, t: f64) -> P2 {
        match self {
            Curve::Line(l) => l.b - l.a,
            Curve::Arc(a) => {
                let th = a.start + t * a.sweep;
                P2::new(-th.sin(), th.cos()) * (a.radius * a.sweep)
            }
            Curve::Elliptic(e) => {
                let ph = e.start + t * e.sweep;
                (e.v * ph.cos() - e.u * ph.sin()) * e.sweep
            }
            Curve::Nurbs(n) => n.deriv(t),
            Curve::Polyline(p) => {
                let last = p.len() - 1;
                let i = (t.clamp(0.0, last as f64).floor() as usize).min(last - 1);
                p[i + 1] - p[i]
            }
        }
    }

    /// Start point (exact for lines and polylines).
    pub fn start(&self) -> P2 {
        self.eval(self.range().0)
    }
    /// End point (exact for lines and polylines).
    pub fn end(&self) -> P2 {
        self.eval(self.range().1)
    }

    /// A box holding the whole curve (tight for lines, arcs and polylines; the control
    /// polygon's box for a NURBS).
    pub fn bbox(&self) -> BBox {
        match self {
            Curve::Line(l) => BBox::of_points([l.a, l.b]),
            Curve::Polyline(p) => BBox::of_points(p.iter().copied()),
            Curve::Nurbs(n) => BBox::of_points(n.ctrl.iter().copied()),
            Curve::Arc(_) | Curve::Elliptic(_) => {
                let mut b = BBox::of_points([self.start(), self.end()]);
                for axis in [Axis::X, Axis::Y] {
                    for t in self.extrema(axis) {
                        b.add(self.eval(t));
                    }
                }
                b
            }
        }
    }

    /// Parameters in (0, 1) where an arc or elliptic arc reaches an extreme coordinate
    /// along `axis`.
    fn extrema(&self, axis: Axis) -> Vec<f64> {
        let (a, b, start, sweep) = match self {
            Curve::Arc(a) => {
                let (ux, vx) = if axis == Axis::X {
                    (a.radius, 0.0)
                } else {
                    (0.0, a.radius)
                };
                (ux, vx, a.start, a.sweep)
            }
            Curve::Elliptic(e) => (
                e.u.coord(axis.index()),
                e.v.coord(axis.index()),
                e.start,
                e.sweep,
            ),
            _ => return Vec::new(),
        };
        // coordinate = a cos φ + b sin φ, extreme where -a sin φ + b cos φ = 0
        let base = b.atan2(a);
        angle_solutions(&[base, base + PI], start, sweep, 0.0, 1.0)
    }

    /// Parameters in the open interval `(t_lo, t_hi)` where the curve meets the line
    /// `axis = c`, sorted increasing. Transversal crossings and tangent touches of lines,
    /// arcs and ellipses are found analytically; NURBS roots are isolated on their Bézier
    /// pieces. A polyline vertex on the line is reported at its exact integer parameter; a
    /// segment lying on the line reports only its end vertices.
    pub fn axis_crossings(&self, axis: Axis, c: f64, t_lo: f64, t_hi: f64) -> Vec<f64> {
        let k = axis.index();
        let mut out = Vec::new();
        match self {
            Curve::Line(l) => {
                if let Some(t) = segment_crossing(l.a.coord(k), l.b.coord(k), c) {
                    if t > t_lo && t < t_hi {
                        out.push(t);
                    }
                }
            }
            Curve::Polyline(p) => {
                let first = (t_lo.max(0.0).floor() as usize).min(p.len() - 2);
                let last = (t_hi.ceil().max(1.0) as usize).min(p.len() - 1);
                for i in first..last {
                    let (a, b) = (p[i].coord(k), p[i + 1].coord(k));
                    if a == c {
                        push_if_inside(&mut out, i as f64, t_lo, t_hi);
                    }
                    if a != c && b != c {
                        if let Some(s) = segment_crossing(a, b, c) {
                            push_if_inside(&mut out, i as f64 + s, t_lo, t_hi);
                        }
                    }
                }
                if p[last].coord(k) == c {
                    push_if_inside(&mut out, last as f64, t_lo, t_hi);
                }
                out.dedup();
            }
            Curve::Arc(a) => {
                let kk = snap_unit((c - a.center.coord(k)) / a.radius);
                if kk.abs() <= 1.0 {
                    let base = if axis == Axis::X {
                        kk.acos()
                    } else {
                        kk.asin()
                    };
                    let sols: Vec<f64> = if kk.abs() == 1.0 {
                        vec![base]
                    } else if axis == Axis::X {
                        vec![base, -base]
                    } else {
                        vec![base, PI - base]
                    };
                    out = angle_solutions(&sols, a.start, a.sweep, t_lo, t_hi);
                }
            }
            Curve::Elliptic(e) => {
                // u_k cos φ + v_k sin φ = c - center_k  ⇔  R cos(φ - α) = d
                let (uk, vk) = (e.u.coord(k), e.v.coord(k));
                let r = uk.hypot(vk);
                if r > 0.0 {
                    let kk = snap_unit((c - e.center.coord(k)) / r);
                    if kk.abs() <= 1.0 {
                        let alpha = vk.atan2(uk);
                        let g = kk.acos();
                        let sols = if kk.abs() == 1.0 {
                            vec![alpha + g]
                        } else {
                            vec![alpha + g, alpha - g]
                        };
                        out = angle_solutions(&sols, e.start, e.sweep, t_lo, t_hi);
                    }
                }
            }
            Curve::Nurbs(n) => {
                for pc in n.bezier_pieces() {
                    if pc.t1 <= t_lo || pc.t0 >= t_hi {
                        continue;
                    }
                    let coef: Vec<f64> = pc.h.iter().map(|h| h[k] - c * h[2]).collect();
                    let mut r = Vec::new();
                    bernstein_roots(&coef, pc.t0, pc.t1, &mut r);
                    // a root exactly at a piece junction shows as a zero end coefficient
                    if coef[coef.len() - 1] == 0.0 && pc.t1 < n.domain().1 {
                        r.push(pc.t1);
                    }
                    for t in r {
                        push_if_inside(&mut out, t, t_lo, t_hi);
                    }
                }
                out.sort_by(|a, b| a.total_cmp(b));
                out.dedup();
            }
        }
        out
    }

    /// The curve scaled by `s > 0` about the origin: every point and length times `s`, the
    /// angles and parameters untouched. For a power of two (the frame change of a drawing
    /// whose coordinates lie outside the normal range) this is exact to the bit and undone
    /// exactly by `1/s`, where [`Curve::transform`] would recompute an arc's start angle.
    pub fn scaled(&self, s: f64) -> Curve {
        let p = |q: P2| P2::new(q.x * s, q.y * s);
        match self {
            Curve::Line(l) => Curve::line(p(l.a), p(l.b)),
            Curve::Polyline(v) => Curve::Polyline(v.iter().map(|&q| p(q)).collect()),
            Curve::Nurbs(n) => Curve::Nurbs(n.map_points(p)),
            Curve::Arc(a) => Curve::Arc(Arc {
                center: p(a.center),
                radius: a.radius * s,
                ..*a
            }),
            Curve::Elliptic(e) => Curve::Elliptic(EllipticArc {
                center: p(e.center),
                u: p(e.u),
                v: p(e.v),
                ..*e
            }),
        }
    }

    /// Image of the curve under an affine map, exact for every kind: an arc under a
    /// non-similarity becomes an elliptic arc, and a mirror reverses an arc's sweep.
    pub fn transform(&self, m: &Affine2) -> Curve {
        match self {
            Curve::Line(l) => Curve::line(m.apply(l.a), m.apply(l.b)),
            Curve::Polyline(p) => Curve::Polyline(p.iter().map(|&q| m.apply(q)).collect()),
            Curve::Nurbs(n) => Curve::Nurbs(n.map_points(|q| m.apply(q))),
            Curve::Arc(a) => {
                if let Some(s) = m.similarity_scale() {
                    let c = m.apply(a.center);
                    let d0 = m.apply_vec(P2::new(a.start.cos(), a.start.sin()));
                    let start = d0.y.atan2(d0.x);
                    let sweep = if m.det() < 0.0 { -a.sweep } else { a.sweep };
                    Curve::arc(c, a.radius * s, start, sweep)
                } else {
                    Curve::Elliptic(EllipticArc {
                        center: m.apply(a.center),
                        u: m.apply_vec(P2::new(a.radius, 0.0)),
                        v: m.apply_vec(P2::new(0.0, a.radius)),
                        start: a.start,
                        sweep: a.sweep,
                    })
                }
            }
            Curve::Elliptic(e) => Curve::Elliptic(EllipticArc {
                center: m.apply(e.center),
                u: m.apply_vec(e.u),
                v: m.apply_vec(e.v),
                start: e.start,
                sweep: e.sweep,
            }),
        }
    }

    /// Points `(t, P(t))` along `[t0, t1]` such that the chord between consecutive points
    /// stays within `tol` of the curve (estimated at chord midpoints), including both ends.
    ///
    /// `tol` is floored at 1e-12 of the curve's bounding-box diagonal plus eight units of
    /// rounding of its largest coordinate (below that, rounding in the evaluation is larger
    /// than the deviation measured, and a curve shrunk to a point far from the origin would
    /// bisect forever), and bisection stops at the parameter's floating-point resolution, so
    /// the number of points stays bounded for any `tol`.
    pub fn flatten(&self, t0: f64, t1: f64, tol: f64) -> Vec<(f64, P2)> {
        let floor = match self {
            Curve::Line(_) | Curve::Polyline(_) => f64::MIN_POSITIVE,
            _ => {
                let b = self.bbox();
                let mag = [b.min.x, b.min.y, b.max.x, b.max.y]
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                b.diagonal() * 1e-12 + mag * 8.0 * f64::EPSILON
            }
        };
        let tol = if tol > floor {
            tol
        } else {
            floor.max(f64::MIN_POSITIVE)
        };
        match self {
            Curve::Line(_) => vec![(t0, self.eval(t0)), (t1, self.eval(t1))],
            Curve::Polyline(p) => {
                let mut out = vec![(t0, self.eval(t0))];
                let first = t0.floor() as usize + 1;
                let mut i = first;
                while (i as f64) < t1 && i < p.len() {
                    out.push((i as f64, p[i]));
                    i += 1;
                }
                out.push((t1, self.eval(t1)));
                out
            }
            _ => {
                // seed with the NURBS knots / a few uniform steps, then bisect where needed
                let mut seeds = vec![t0];
                if let Curve::Nurbs(n) = self {
                    for &k in &n.knots {
                        if k > t0 && k < t1 && seeds.last() != Some(&k) {
                            seeds.push(k);
                        }
                    }
                }
                seeds.push(t1);
                let mut out = vec![(t0, self.eval(t0))];
                for w in seeds.windows(2) {
                    let n0 = 4;
                    for j in 0..n0 {
                        let a = w[0] + (w[1] - w[0]) * j as f64 / n0 as f64;
                        let b = if j + 1 == n0 {
                            w[1]
                        } else {
                            w[0] + (w[1] - w[0]) * (j + 1) as f64 / n0 as f64
                        };
                        self.flatten_rec(a, self.eval(a), b, self.eval(b), tol, 0, &mut out);
                    }
                }
                out
            }
        }
    }

    #[allow(clippy::too_many_arguments)] // a recursion over one interval and its end points
    fn flatten_rec(
        &self,
        a: f64,
        pa: P2,
        b: f64,
        pb: P2,
        tol: f64,
        depth: u32,
        out: &mut Vec<(f64, P2)>,
    ) {
        let m = 0.5 * (a + b);
        let pm = self.eval(m);
        let q1 = self.eval(0.5 * (a + m));
        let q3 = self.eval(0.5 * (m + b));
        let dev = dist_to_segment(pm, pa, pb)
            .max(dist_to_segment(q1, pa, pb))
            .max(dist_to_segment(q3, pa, pb));
        let resolution = 1e-13 * (1.0 + a.abs().max(b.abs()));
        if dev > tol && depth < 40 && b - a > resolution {
            self.flatten_rec(a, pa, m, pm, tol, depth + 1, out);
            self.flatten_rec(m, pm, b, pb, tol, depth + 1, out);
        } else {
            out.push((b, pb));
        }
    }

    /// Arc length of `[t0, t1]`, to a relative accuracy of about 1e-9.
    pub fn length(&self, t0: f64, t1: f64) -> f64 {
        match self {
            Curve::Line(l) => l.a.dist(l.b) * (t1 - t0).abs(),
            Curve::Arc(a) => a.radius * a.sweep.abs() * (t1 - t0).abs(),
            Curve::Polyline(_) => {
                let pts = self.flatten(t0.min(t1), t0.max(t1), 0.0);
                pts.windows(2).map(|w| w[0].1.dist(w[1].1)).sum()
            }
            _ => {
                // The speed |P'(t)| is smooth inside a knot span: integrate it span by span
                // with adaptive Gauss-Legendre quadrature (no flattening, no allocation
                // beyond the span list).
                let (lo, hi) = (t0.min(t1), t0.max(t1));
                let mut total = 0.0;
                let mut a = lo;
                if let Curve::Nurbs(n) = self {
                    for &k in &n.knots {
                        if k > a && k < hi {
                            total += self.speed_integral(a, k, &mut 4096);
                            a = k;
                        }
                    }
                }
                total + self.speed_integral(a, hi, &mut 4096)
            }
        }
    }

    /// The integral of the speed |P'(t)| over `[a, b]` by 8-point Gauss-Legendre, halved
    /// until the halves agree with the whole to 1e-11 relative, or the interval cannot be
    /// halved, or `budget` halvings are spent (a non-finite speed stops at once).
    fn speed_integral(&self, a: f64, b: f64, budget: &mut u32) -> f64 {
        let whole = self.gauss8(a, b);
        let m = 0.5 * (a + b);
        let halves = self.gauss8(a, m) + self.gauss8(m, b);
        if (whole - halves).abs() <= 1e-11 * halves.abs()
            || !halves.is_finite()
            || *budget == 0
            || !(m > a && m < b)
        {
            halves
        } else {
            *budget -= 1;
            self.speed_integral(a, m, budget) + self.speed_integral(m, b, budget)
        }
    }

    /// 8-point Gauss-Legendre quadrature of the speed over `[a, b]`.
    fn gauss8(&self, a: f64, b: f64) -> f64 {
        const X: [f64; 4] = [
            0.183_434_642_495_649_8,
            0.525_532_409_916_329,
            0.796_666_477_413_626_7,
            0.960_289_856_497_536_3,
        ];
        const W: [f64; 4] = [
            0.362_683_783_378_362,
            0.313_706_645_877_887_3,
            0.222_381_034_453_374_5,
            0.101_228_536_290_376_3,
        ];
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        let mut sum = 0.0;
        for i in 0..4 {
            sum += W[i] * (self.deriv(c - h * X[i]).norm() + self.deriv(c + h * X[i]).norm());
        }
        sum * h
    }

    /// The parameter of the point of the curve closest to `p`, and the distance.
    pub fn closest(&self, p: P2) -> (f64, f64) {
        let (t0, t1) = self.range();
        let scale = self.bbox().diagonal().max(f64::MIN_POSITIVE);
        let pts = self.flatten(t0, t1, scale * 1e-3);
        let mut best = (t0, f64::INFINITY);
        for w in pts.windows(2) {
            let (ta, a) = w[0];
            let (tb, b) = w[1];
            let ab = b - a;
            let l2 = ab.dot(ab);
            let s = if l2 > 0.0 {
                ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (a + ab * s).dist(p);
            if d < best.1 {
                best = (ta + s * (tb - ta), d);
            }
        }
        // Newton on f(t) = (P(t) - p) · P'(t), kept inside the range.
        let mut t = best.0;
        if !matches!(self, Curve::Line(_) | Curve::Polyline(_)) {
            for _ in 0..20 {
                let q = self.eval(t);
                let d1 = self.deriv(t);
                let h = ((t1 - t0) * 1e-7).max(1e-12);
                let d2 =
                    (self.deriv((t + h).min(t1)) - self.deriv((t - h).max(t0))) * (1.0 / (2.0 * h));
                let f = (q - p).dot(d1);
                let fp = d1.dot(d1) + (q - p).dot(d2);
                if fp <= 0.0 || !fp.is_finite() {
                    break;
                }
                let nt = (t - f / fp).clamp(t0, t1);
                if (nt - t).abs() < 1e-15 * (t1 - t0) {
                    t = nt;
                    break;
                }
                t = nt;
            }
        }
        let d = self.eval(t).dist(p);
        if d <= best.1 {
            (t, d)
        } else {
            best
        }
    }
}

/// Distance from `p` to the segment `ab`.
/// Distance from `p` to the closed segment `ab` (a point when `a == b`).
pub fn dist_to_segment(p: P2, a: P2, b: P2) -> f64 {
    let ab = b - a;
    let l2 = ab.dot(ab);
    if l2 == 0.0 {
        return p.dist(a);
    }
    let s = ((p - a).dot(ab) / l2).clamp(0.0, 1.0);
    (a + ab * s).dist(p)
}

/// Squared distance from `p` to the closed segment `ab` (a point when `a == b`): for
/// comparisons in inner loops, without a square root.
pub fn dist2_to_segment(p: P2, a: P2, b: P2) -> f64 {
    let ab = b - a;
    let l2 = ab.dot(ab);
    let s = if l2 == 0.0 {
        0.0
    } else {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    };
    let q = a + ab * s - p;
    q.dot(q)
}

/// Rounds a cosine a few ulps beyond ±1 (a tangent line computed in floating point) to ±1.
fn snap_unit(k: f64) -> f64 {
    if k.abs() > 1.0 && k.abs() <= 1.0 + 1e-14 {
        k.signum()
    } else {
        k
    }
}

fn push_if_inside(out: &mut Vec<f64>, t: f64, lo: f64, hi: f64) {
    if t > lo && t < hi {
        out.push(t);
    }
}

/// Parameter in [0, 1] where the segment from coordinate `a` to `b` reaches `c`, if it
/// does; `None` for a segment parallel to (or lying on) the line.
fn segment_crossing(a: f64, b: f64, c: f64) -> Option<f64> {
    if a == b {
        return None;
    }
    if a == c {
        return Some(0.0);
    }
    if b == c {
        return Some(1.0);
    }
    if (a < c) == (b < c) {
        return None;
    }
    let t = (c - a) / (b - a);
    Some(t.clamp(0.0, 1.0))
}

/// Maps angle solutions (mod 2π) onto the normalised parameter of an arc sweeping from
/// `start` by `sweep`, keeping those in the open interval `(lo, hi)`.
fn angle_solutions(sols: &[f64], start: f64, sweep: f64, lo: f64, hi: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for &s in sols {
        // all θ ≡ s (mod 2π) with t = (θ - start)/sweep in (lo, hi)
        let d = (s - start).rem_euclid(TAU); // in [0, 2π)
        let mut cands = [d - TAU, d, d + TAU, d - 2.0 * TAU, d + 2.0 * TAU];
        cands.sort_by(|a, b| a.total_cmp(b));
        for delta in cands {
            let t = delta / sweep;
            if t > lo && t < hi {
                out.push(t);
            }
        }
    }
    out.sort_by(|a, b| a.total_cmp(b));
    out.dedup_by(|a, b| (*a - *b).abs() < 1e-15);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flatten_is_bounded_for_a_curve_shrunk_to_a_point() {
        // a cubic 1e-14 long at x = 150: coordinates carry rounding noise 1e4 times the
        // requested tolerance, which once made the bisection run 2^40 deep
        let p = P2::new(150.0, 100.0);
        let d = P2::new(3e-15, 4e-15);
        let c = Curve::Nurbs(crate::Nurbs {
            degree: 3,
            knots: vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
            ctrl: vec![p, p + d, p - d, p + d * 2.0],
            weights: None,
        });
        let pts = c.flatten(0.0, 1.0, 1e-30);
        assert!(pts.len() < 10_000, "{} points", pts.len());
        assert!(c.length(0.0, 1.0) < 1e-12);
    }

    fn check_crossings(c: &Curve, axis: Axis, v: f64, expect: usize) {
        let (t0, t1) = c.range();
        let ts = c.axis_crossings(axis, v, t0, t1);
        assert_eq!(ts.len(), expect, "{c:?} {axis:?}={v}: {ts:?}");
        for t in ts {
            let p = c.eval(t);
            assert!((p.coord(axis.index()) - v).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn line_crossings_exact_at_ends() {
        let l = Curve::line(P2::new(0.0, 0.0), P2::new(1.0, 0.5));
        check_crossings(&l, Axis::X, 0.25, 1);
        assert!(
            l.axis_crossings(Axis::X, 1.0, 0.0, 1.0).is_empty(),
            "end is not interior"
        );
        check_crossings(&l, Axis::Y, 0.6, 0);
    }

    #[test]
    fn circle_crossings() {
        let c = Curve::circle(P2::new(0.5, 0.5), 0.3);
        check_crossings(&c, Axis::X, 0.5, 2);
        check_crossings(&c, Axis::Y, 0.7, 2);
        check_crossings(&c, Axis::X, 0.81, 0);
        // tangent touch reported once
        let ts = c.axis_crossings(Axis::Y, 0.8, 0.0, 1.0);
        assert_eq!(ts.len(), 1, "{ts:?}");
        // clockwise arc from the top to the bottom through the right
        let a = Curve::arc(P2::new(0.0, 0.0), 1.0, PI / 2.0, -PI);
        check_crossings(&a, Axis::Y, 0.0, 1);
        check_crossings(&a, Axis::X, -0.5, 0);
        check_crossings(&a, Axis::X, 0.5, 2);
    }

    #[test]
    fn ellipse_crossings_and_bbox() {
        let e = Curve::Elliptic(EllipticArc {
            center: P2::new(1.0, 1.0),
            u: P2::new(2.0, 1.0),
            v: P2::new(-0.25, 0.5),
            start: 0.0,
            sweep: TAU,
        });
        check_crossings(&e, Axis::X, 1.0, 2);
        check_crossings(&e, Axis::Y, 1.9, 2);
        let b = e.bbox();
        // extreme x = cx + sqrt(ux^2 + vx^2)
        assert!((b.max.x - (1.0 + (4.0f64 + 0.0625).sqrt())).abs() < 1e-12);
    }

    #[test]
    fn nurbs_crossings() {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let n = Curve::Nurbs(Nurbs {
            degree: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 2.0],
            ctrl: vec![
                P2::new(1.0, 0.0),
                P2::new(1.0, 1.0),
                P2::new(0.0, 1.0),
                P2::new(-1.0, 1.0),
                P2::new(-1.0, 0.0),
            ],
            weights: Some(vec![1.0, w, 1.0, w, 1.0]),
        });
        check_crossings(&n, Axis::Y, 0.5, 2);
        check_crossings(&n, Axis::X, 0.0, 1);
        check_crossings(&n, Axis::X, 0.7, 1);
    }

    #[test]
    fn polyline_vertex_exact() {
        let p = Curve::Polyline(vec![
            P2::new(0.0, 0.0),
            P2::new(0.5, 1.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, 1.0),
        ]);
        let ts = p.axis_crossings(Axis::X, 0.5, 0.0, 3.0);
        assert_eq!(ts, vec![1.0]);
        assert_eq!(p.eval(1.0), P2::new(0.5, 1.0));
        // segment lying on x = 1 reports its end vertices only
        let ts = p.axis_crossings(Axis::X, 1.0, 0.0, 3.0);
        assert_eq!(ts, vec![2.0]);
    }

    #[test]
    fn transform_keeps_arcs_exact() {
        let a = Curve::arc(P2::new(1.0, 2.0), 2.0, 0.3, 1.2);
        let m = Affine2::translate(5.0, -1.0)
            .then_after(&Affine2::rotate(0.4))
            .then_after(&Affine2::scale(-3.0, 3.0));
        let b = a.transform(&m);
        assert!(matches!(b, Curve::Arc(_)));
        for i in 0..=8 {
            let t = i as f64 / 8.0;
            assert!(b.eval(t).dist(m.apply(a.eval(t))) < 1e-12);
        }
        let m2 = Affine2::scale(2.0, 0.5);
        let e = a.transform(&m2);
        assert!(matches!(e, Curve::Elliptic(_)));
        for i in 0..=8 {
            let t = i as f64 / 8.0;
            assert!(e.eval(t).dist(m2.apply(a.eval(t))) < 1e-12);
        }
    }

    #[test]
    fn scaling_by_a_power_of_two_round_trips_to_the_bit() {
        let curves = [
            Curve::line(P2::new(0.1, -0.3), P2::new(7.0, 1e-3)),
            Curve::arc(P2::new(1.0, 2.0), 2.0, 5.9, -3.1),
            Curve::Elliptic(EllipticArc {
                center: P2::new(-1.0, 0.5),
                u: P2::new(3.0, 0.1),
                v: P2::new(-0.2, 1.0),
                start: 6.1,
                sweep: 2.0,
            }),
            Curve::Polyline(vec![
                P2::new(0.0, 0.0),
                P2::new(0.3, 0.7),
                P2::new(1.1, 0.2),
            ]),
        ];
        let s = 2f64.powi(-700);
        for c in &curves {
            let d = c.scaled(s);
            // The same angles, so the same shape at the new scale: the transform through
            // atan2 gives the start angle back only to rounding, or shifted by 2π.
            assert_eq!(d.scaled(1.0 / s), *c);
            for i in 0..=4 {
                let t = c.range().0 + (c.range().1 - c.range().0) * i as f64 / 4.0;
                let (p, q) = (c.eval(t), d.eval(t));
                assert_eq!((q.x / s, q.y / s), (p.x, p.y));
            }
        }
    }

    #[test]
    fn flatten_and_closest() {
        let c = Curve::circle(P2::new(0.0, 0.0), 1.0);
        let pts = c.flatten(0.0, 1.0, 1e-4);
        for w in pts.windows(2) {
            let m = w[0].1.mid(w[1].1);
            assert!(1.0 - m.norm() <= 1.1e-4);
        }
        assert!((c.length(0.0, 1.0) - TAU).abs() < 1e-12);
        let (t, d) = c.closest(P2::new(2.0, 2.0));
        assert!((d - (8.0f64.sqrt() - 1.0)).abs() < 1e-9);
        assert!((t - 0.125).abs() < 1e-9);
    }

    #[test]
    fn lengths_by_quadrature_are_exact_to_rounding() {
        // a rational quadratic quarter circle of radius 3
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let q = Curve::Nurbs(Nurbs {
            degree: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            ctrl: vec![P2::new(3.0, 0.0), P2::new(3.0, 3.0), P2::new(0.0, 3.0)],
            weights: Some(vec![1.0, w, 1.0]),
        });
        let l = q.length(0.0, 1.0);
        assert!((l - 1.5 * std::f64::consts::PI).abs() < 1e-12, "{l}");
        // reversed and partial intervals: the half by symmetry
        assert!((q.length(1.0, 0.0) - l).abs() < 1e-15);
        assert!((q.length(0.0, 0.5) - 0.5 * l).abs() < 1e-12);
        // a spline of several spans against a fine flattening
        let c = Curve::Nurbs(Nurbs {
            degree: 3,
            knots: vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.6, 1.0, 1.0, 1.0, 1.0],
            ctrl: (0..6)
                .map(|i| P2::new(i as f64, ((i * 7) % 5) as f64))
                .collect(),
            weights: None,
        });
        let fine: f64 = c
            .flatten(0.0, 1.0, 1e-10)
            .windows(2)
            .map(|w| w[0].1.dist(w[1].1))
            .sum();
        assert!((c.length(0.0, 1.0) - fine).abs() < 1e-8 * fine);
    }
}
