//! Curve queries and edits the healing builder needs beyond `qdconvert-geom`, all on the
//! exact curves: closest points on a parameter interval, tangents and signed curvature at an
//! end (for sorting edges around a vertex), moving a curve's end points exactly (a line or
//! polyline gets new end points, an arc is re-made through its new ends and its own
//! midpoint, an ellipse or unclamped spline moves by the similarity that carries its old
//! ends to the new ones), Green's-theorem areas and winding angles of parameter intervals,
//! and the split of a curve into small pieces for the spatial index.

use crate::predicates::orient;
use qdconvert_geom::{Affine2, Arc, BBox, Curve, Nurbs, P2};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// True when an arc or elliptic sweep is a full turn.
pub(crate) fn is_full_sweep(sweep: f64) -> bool {
    sweep.abs() >= TAU * (1.0 - 1e-12)
}

/// True when the curve is a full circle or full ellipse (its own seam is its only end).
pub(crate) fn is_full_turn(c: &Curve) -> bool {
    match c {
        Curve::Arc(a) => is_full_sweep(a.sweep),
        Curve::Elliptic(e) => is_full_sweep(e.sweep),
        _ => false,
    }
}

/// Distance from `p` to segment `ab`, and the segment parameter of the closest point.
pub(crate) fn seg_closest(p: P2, a: P2, b: P2) -> (f64, f64) {
    let ab = b - a;
    let l2 = ab.dot(ab);
    if !(l2 > 0.0) {
        return (0.0, p.dist(a));
    }
    let s = ((p - a).dot(ab) / l2).clamp(0.0, 1.0);
    let q = if s == 0.0 {
        a
    } else if s == 1.0 {
        b
    } else {
        a.lerp(b, s)
    };
    (s, q.dist(p))
}

/// All parameters in `[lo, hi]` (with slack) at which the arc reaches angle `theta`.
pub(crate) fn arc_params(
    start: f64,
    sweep: f64,
    theta: f64,
    lo: f64,
    hi: f64,
    slack: f64,
) -> Vec<f64> {
    let mut out = Vec::new();
    if sweep == 0.0 || !theta.is_finite() {
        return out;
    }
    let period = TAU / sweep.abs();
    let base = (theta - start) / sweep;
    let mut k = ((lo - slack - base) / period).ceil();
    for _ in 0..4 {
        let t = base + k * period;
        if !(t.is_finite() && t <= hi + slack) {
            break;
        }
        out.push(t.clamp(lo, hi));
        k += 1.0;
    }
    out
}

/// Straight pieces: the segment of a line or polyline that holds `[t0, t1]`, as exact points.
pub(crate) fn straight_ends(c: &Curve, t0: f64, t1: f64) -> Option<(P2, P2)> {
    match c {
        Curve::Line(_) => Some((c.eval(t0), c.eval(t1))),
        Curve::Polyline(p) => {
            let i = t0.floor();
            if t1 - i <= 1.0 + 1e-12 && i >= 0.0 && (i as usize) < p.len() {
                Some((c.eval(t0), c.eval(t1)))
            } else {
                None
            }
        }
        _ => None,
    }
}

/// Closest point of the curve's interval `[t0, t1]` to `p`: its parameter and distance.
pub(crate) fn closest_in(c: &Curve, t0: f64, t1: f64, p: P2) -> (f64, f64) {
    match c {
        Curve::Line(l) => {
            let (s, d) = seg_closest(p, c.eval(t0), c.eval(t1));
            let _ = l;
            (t0 + s * (t1 - t0), d)
        }
        Curve::Polyline(pts) => {
            let mut best = (t0, p.dist(c.eval(t0)));
            let last = pts.len().saturating_sub(1);
            let mut i = t0.max(0.0).floor() as usize;
            while i < last && (i as f64) < t1 {
                let a = (i as f64).max(t0);
                let b = ((i + 1) as f64).min(t1);
                let (s, d) = seg_closest(p, c.eval(a), c.eval(b));
                if d < best.1 {
                    best = (a + s * (b - a), d);
                }
                i += 1;
            }
            best
        }
        Curve::Arc(a) => {
            let mut best = (t0, p.dist(c.eval(t0)));
            let d1 = p.dist(c.eval(t1));
            if d1 < best.1 {
                best = (t1, d1);
            }
            let v = p - a.center;
            if v.norm() > 0.0 {
                let th = v.y.atan2(v.x);
                for t in arc_params(a.start, a.sweep, th, t0, t1, 0.0) {
                    let d = p.dist(c.eval(t));
                    if d < best.1 {
                        best = (t, d);
                    }
                }
            }
            best
        }
        _ => closest_generic(c, t0, t1, p),
    }
}

/// Closest point by flattening, then Newton on `(C(t) - p) · C'(t) = 0`.
fn closest_generic(c: &Curve, t0: f64, t1: f64, p: P2) -> (f64, f64) {
    let bb = piece_bbox(c, t0, t1);
    let tol = (bb.diagonal() * 1e-3).max(f64::MIN_POSITIVE);
    let pts = c.flatten(t0, t1, tol);
    let mut best = (t0, p.dist(c.eval(t0)));
    for w in pts.windows(2) {
        let (ta, a) = w[0];
        let (tb, b) = w[1];
        let (s, d) = seg_closest(p, a, b);
        if d < best.1 {
            best = (ta + s * (tb - ta), d);
        }
    }
    let mut t = best.0;
    let h = ((t1 - t0) * 1e-7).max(1e-14);
    for _ in 0..30 {
        let q = c.eval(t);
        let d1 = c.deriv(t);
        let d2 = (c.deriv((t + h).min(t1)) - c.deriv((t - h).max(t0)))
            * (1.0 / (((t + h).min(t1) - (t - h).max(t0)).max(1e-300)));
        let f = (q - p).dot(d1);
        let fp = d1.dot(d1) + (q - p).dot(d2);
        if !(fp > 0.0) || !fp.is_finite() {
            break;
        }
        let nt = (t - f / fp).clamp(t0, t1);
        let done = (nt - t).abs() <= 1e-15 * (t1 - t0).abs().max(1e-300);
        t = nt;
        if done {
            break;
        }
    }
    let d = c.eval(t).dist(p);
    if d < best.1 {
        (t, d)
    } else {
        best
    }
}

/// Unit tangent of the curve at parameter `t`, pointing the way the curve leaves `t`
/// going forward (`forward`) or backward; `None` when the curve has no direction there.
pub(crate) fn tangent(c: &Curve, t: f64, forward: bool) -> Option<P2> {
    let (lo, hi) = c.range();
    let sgn = if forward { 1.0 } else { -1.0 };
    let d = match c {
        Curve::Line(l) => l.b - l.a,
        Curve::Polyline(p) => {
            let n = p.len();
            if n < 2 {
                return None;
            }
            // first segment with length on the requested side
            if forward {
                let mut i = (t.max(0.0).floor() as usize).min(n - 2);
                loop {
                    let d = p[i + 1] - p[i];
                    if d.norm() > 0.0 || i + 2 >= n {
                        break d;
                    }
                    i += 1;
                }
            } else {
                let mut i = (t.ceil().max(1.0) as usize).min(n - 1);
                loop {
                    let d = p[i] - p[i - 1];
                    if d.norm() > 0.0 || i <= 1 {
                        break d;
                    }
                    i -= 1;
                }
            }
        }
        Curve::Arc(_) | Curve::Elliptic(_) => c.deriv(t),
        Curve::Nurbs(_) => {
            let h = (hi - lo) * 1e-9;
            let tt = if forward {
                (t + h).min(hi)
            } else {
                (t - h).max(lo)
            };
            let d = c.deriv(tt);
            if d.norm() > 0.0 && d.is_finite() {
                d
            } else {
                let far = if forward {
                    (t + (hi - lo) * 1e-4).min(hi)
                } else {
                    (t - (hi - lo) * 1e-4).max(lo)
                };
                (c.eval(far) - c.eval(t)) * sgn
            }
        }
    };
    let d = d * sgn;
    let n = d.norm();
    if n > 0.0 && n.is_finite() {
        Some(d * (1.0 / n))
    } else {
        None
    }
}

/// Signed curvature (positive turning left) of the curve at `t`, for travel forward or
/// backward.
pub(crate) fn curvature(c: &Curve, t: f64, forward: bool) -> f64 {
    let sgn = if forward { 1.0 } else { -1.0 };
    let k = match c {
        Curve::Line(_) | Curve::Polyline(_) => 0.0,
        Curve::Arc(a) => a.sweep.signum() / a.radius,
        Curve::Elliptic(e) => {
            let ph = e.start + t * e.sweep;
            let d1 = (e.v * ph.cos() - e.u * ph.sin()) * e.sweep;
            let d2 = (e.u * ph.cos() + e.v * ph.sin()) * (-e.sweep * e.sweep);
            let n = d1.norm();
            if n > 0.0 {
                d1.cross(d2) / (n * n * n)
            } else {
                0.0
            }
        }
        Curve::Nurbs(_) => {
            let (lo, hi) = c.range();
            let h = (hi - lo) * 1e-6;
            let (ta, tb) = if forward {
                (t, (t + 2.0 * h).min(hi))
            } else {
                ((t - 2.0 * h).max(lo), t)
            };
            let tm = 0.5 * (ta + tb);
            let d1 = c.deriv(tm);
            let d2 = (c.deriv(tb) - c.deriv(ta)) * (1.0 / (tb - ta).max(1e-300));
            let n = d1.norm();
            if n > 0.0 && d2.is_finite() {
                d1.cross(d2) / (n * n * n)
            } else {
                0.0
            }
        }
    };
    // reversing the parameter flips the sign of x'y'' - y'x''
    if k.is_finite() {
        k * sgn
    } else {
        0.0
    }
}

/// A box holding the curve's interval `[t0, t1]`: exact for lines, polyline pieces and
/// arcs; for other kinds the box of a fine flattening grown by its tolerance.
pub(crate) fn piece_bbox(c: &Curve, t0: f64, t1: f64) -> BBox {
    match c {
        Curve::Line(_) => BBox::of_points([c.eval(t0), c.eval(t1)]),
        Curve::Polyline(p) => {
            let mut b = BBox::of_points([c.eval(t0), c.eval(t1)]);
            let mut i = t0.max(0.0).floor() as usize + 1;
            while (i as f64) < t1 && i < p.len() {
                b.add(p[i]);
                i += 1;
            }
            b
        }
        Curve::Arc(a) => {
            let mut b = BBox::of_points([c.eval(t0), c.eval(t1)]);
            for k in 0..4 {
                let th = k as f64 * FRAC_PI_2;
                for t in arc_params(a.start, a.sweep, th, t0, t1, 0.0) {
                    b.add(c.eval(t));
                }
            }
            b
        }
        _ => {
            let whole = c.bbox();
            let tol = (whole.diagonal() * 1e-4).max(f64::MIN_POSITIVE);
            let b = BBox::of_points(c.flatten(t0, t1, tol).into_iter().map(|(_, p)| p));
            b.inflate(2.0 * tol)
        }
    }
}

/// Parameter intervals that cut the curve into pieces small enough for the spatial index:
/// one per line, one per polyline segment, quarter turns of arcs and ellipses, knot spans of
/// a spline (halved).
pub(crate) fn pieces(c: &Curve) -> Vec<(f64, f64)> {
    let (lo, hi) = c.range();
    let even = |n: usize| -> Vec<(f64, f64)> {
        let n = n.max(1);
        (0..n)
            .map(|i| {
                let a = if i == 0 {
                    lo
                } else {
                    lo + (hi - lo) * i as f64 / n as f64
                };
                let b = if i + 1 == n {
                    hi
                } else {
                    lo + (hi - lo) * (i + 1) as f64 / n as f64
                };
                (a, b)
            })
            .collect()
    };
    match c {
        Curve::Line(_) => vec![(lo, hi)],
        Curve::Polyline(p) => (0..p.len().saturating_sub(1))
            .map(|i| (i as f64, (i + 1) as f64))
            .collect(),
        Curve::Arc(a) => even((a.sweep.abs() / FRAC_PI_2).ceil() as usize),
        Curve::Elliptic(e) => even((e.sweep.abs() / FRAC_PI_2).ceil() as usize),
        Curve::Nurbs(n) => {
            let mut ks: Vec<f64> = vec![lo];
            for &k in &n.knots {
                if k > lo && k < hi && ks.last() != Some(&k) {
                    ks.push(k);
                }
            }
            ks.push(hi);
            let mut out = Vec::new();
            for w in ks.windows(2) {
                let m = 0.5 * (w[0] + w[1]);
                out.push((w[0], m));
                out.push((m, w[1]));
            }
            out
        }
    }
}

/// `∫ (P - o) × dP` over `[t0, t1]`: twice the signed area swept from `o`.
pub(crate) fn area2(c: &Curve, t0: f64, t1: f64, o: P2) -> f64 {
    match c {
        Curve::Line(_) => (c.eval(t0) - o).cross(c.eval(t1) - o),
        Curve::Polyline(p) => {
            let mut pts = vec![c.eval(t0)];
            let mut i = t0.max(0.0).floor() as usize + 1;
            while (i as f64) < t1 && i < p.len() {
                pts.push(p[i]);
                i += 1;
            }
            pts.push(c.eval(t1));
            pts.windows(2).map(|w| (w[0] - o).cross(w[1] - o)).sum()
        }
        Curve::Arc(a) => {
            let (ta, tb) = (a.start + t0 * a.sweep, a.start + t1 * a.sweep);
            let cc = a.center - o;
            let r = a.radius;
            r * cc.x * (tb.sin() - ta.sin()) - r * cc.y * (tb.cos() - ta.cos()) + r * r * (tb - ta)
        }
        Curve::Elliptic(e) => {
            let (fa, fb) = (e.start + t0 * e.sweep, e.start + t1 * e.sweep);
            let cc = e.center - o;
            cc.cross(e.u) * (fb.cos() - fa.cos())
                + cc.cross(e.v) * (fb.sin() - fa.sin())
                + e.u.cross(e.v) * (fb - fa)
        }
        Curve::Nurbs(n) => {
            // Gauss–Legendre on knot spans, each cut in four
            const X: [f64; 5] = [
                0.0,
                -0.538_469_310_105_683_1,
                0.538_469_310_105_683_1,
                -0.906_179_845_938_664,
                0.906_179_845_938_664,
            ];
            const W: [f64; 5] = [
                0.568_888_888_888_888_9,
                0.478_628_670_499_366_5,
                0.478_628_670_499_366_5,
                0.236_926_885_056_189_1,
                0.236_926_885_056_189_1,
            ];
            let mut ks = vec![t0];
            for &k in &n.knots {
                if k > t0 && k < t1 && ks.last() != Some(&k) {
                    ks.push(k);
                }
            }
            ks.push(t1);
            let mut sum = 0.0;
            for w in ks.windows(2) {
                for j in 0..4 {
                    let a = w[0] + (w[1] - w[0]) * j as f64 / 4.0;
                    let b = w[0] + (w[1] - w[0]) * (j + 1) as f64 / 4.0;
                    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
                    for q in 0..5 {
                        let t = m + h * X[q];
                        sum += W[q] * h * (c.eval(t) - o).cross(c.deriv(t));
                    }
                }
            }
            sum
        }
    }
}

/// Signed angle from `a - p` to `b - p`, in (-π, π].
fn angle_at(p: P2, a: P2, b: P2) -> f64 {
    let (u, v) = (a - p, b - p);
    u.cross(v).atan2(u.dot(v))
}

/// The angle the vector from `p` to the curve turns through as the curve runs from `t0`
/// to `t1` (winding-number contributions; `p` must not lie on the curve).
pub(crate) fn sweep_angle(c: &Curve, t0: f64, t1: f64, p: P2) -> f64 {
    match c {
        Curve::Line(_) => angle_at(p, c.eval(t0), c.eval(t1)),
        Curve::Polyline(pts) => {
            let (a, b) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
            let mut v = vec![c.eval(a)];
            let mut i = a.max(0.0).floor() as usize + 1;
            while (i as f64) < b && i < pts.len() {
                v.push(pts[i]);
                i += 1;
            }
            v.push(c.eval(b));
            let s: f64 = v.windows(2).map(|w| angle_at(p, w[0], w[1])).sum();
            if t0 <= t1 {
                s
            } else {
                -s
            }
        }
        _ => {
            // quarter turns at most, then adaptive chords that stay clear of p
            let n = match c {
                Curve::Arc(a) => ((a.sweep.abs() * (t1 - t0).abs()) / (PI / 4.0))
                    .ceil()
                    .max(1.0) as usize,
                Curve::Elliptic(e) => ((e.sweep.abs() * (t1 - t0).abs()) / (PI / 4.0))
                    .ceil()
                    .max(1.0) as usize,
                _ => 8,
            };
            let mut s = 0.0;
            for i in 0..n {
                let a = if i == 0 {
                    t0
                } else {
                    t0 + (t1 - t0) * i as f64 / n as f64
                };
                let b = if i + 1 == n {
                    t1
                } else {
                    t0 + (t1 - t0) * (i + 1) as f64 / n as f64
                };
                s += sweep_rec(c, a, c.eval(a), b, c.eval(b), p, 0);
            }
            s
        }
    }
}

fn sweep_rec(c: &Curve, a: f64, pa: P2, b: f64, pb: P2, p: P2, depth: u32) -> f64 {
    let m = 0.5 * (a + b);
    let pm = c.eval(m);
    let q1 = c.eval(0.5 * (a + m));
    let q3 = c.eval(0.5 * (m + b));
    let dev = seg_closest(pm, pa, pb)
        .1
        .max(seg_closest(q1, pa, pb).1)
        .max(seg_closest(q3, pa, pb).1);
    let clear = seg_closest(p, pa, pb).1;
    if depth >= 48 || dev * 4.0 < clear {
        return angle_at(p, pa, pb);
    }
    sweep_rec(c, a, pa, m, pm, p, depth + 1) + sweep_rec(c, m, pm, b, pb, p, depth + 1)
}

/// A rank for choosing which of two coincident curves to keep: simpler exact kinds first.
pub(crate) fn kind_rank(c: &Curve) -> u8 {
    match c {
        Curve::Line(_) => 0,
        Curve::Arc(_) => 1,
        Curve::Elliptic(_) => 2,
        Curve::Nurbs(_) => 3,
        Curve::Polyline(_) => 4,
    }
}

/// The similarity `z ↦ a z + b` (complex numbers) carrying `s` to `ns` and `e` to `ne`.
fn similarity(s: P2, e: P2, ns: P2, ne: P2) -> Option<Affine2> {
    let d = e - s;
    let nd = ne - ns;
    let l2 = d.dot(d);
    if !(l2 > 0.0) {
        return None;
    }
    // a = nd / d
    let ar = (nd.x * d.x + nd.y * d.y) / l2;
    let ai = (nd.y * d.x - nd.x * d.y) / l2;
    let bx = ns.x - (ar * s.x - ai * s.y);
    let by = ns.y - (ai * s.x + ar * s.y);
    let m = Affine2 {
        m: [ar, -ai, bx, ai, ar, by],
    };
    if m.m.iter().all(|v| v.is_finite()) {
        Some(m)
    } else {
        None
    }
}

/// The circular arc from `a` through `m` to `b`; `None` when the points are collinear or
/// coincide.
fn arc_through(a: P2, m: P2, b: P2) -> Option<Curve> {
    let o = orient(a, m, b);
    if o == 0.0 {
        return None;
    }
    let (u, v) = (m - a, b - a);
    let d = 2.0 * u.cross(v);
    if d == 0.0 {
        return None;
    }
    let (uu, vv) = (u.dot(u), v.dot(v));
    let cx = (v.y * uu - u.y * vv) / d;
    let cy = (u.x * vv - v.x * uu) / d;
    let center = a + P2::new(cx, cy);
    let radius = (a - center).norm();
    if !(radius > 0.0 && radius.is_finite()) {
        return None;
    }
    let ta = (a.y - center.y).atan2(a.x - center.x);
    let tb = (b.y - center.y).atan2(b.x - center.x);
    let sweep = if o > 0.0 {
        let s = (tb - ta).rem_euclid(TAU);
        if s == 0.0 {
            TAU
        } else {
            s
        }
    } else {
        let s = (ta - tb).rem_euclid(TAU);
        -(if s == 0.0 { TAU } else { s })
    };
    Some(Curve::Arc(Arc {
        center,
        radius,
        start: ta,
        sweep,
    }))
}

/// True when a clamped spline starts (`at_end == false`) or ends at its control point.
fn nurbs_clamped(n: &Nurbs, at_end: bool) -> bool {
    let p = n.degree;
    let k = &n.knots;
    let m = n.ctrl.len();
    if k.len() != m + p + 1 {
        return false;
    }
    if at_end {
        k[m..].iter().all(|&x| x == k[m])
    } else {
        k[..=p].iter().all(|&x| x == k[0])
    }
}

/// How a curve's ends were moved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum EndMove {
    /// Same kind, new end points.
    Exact,
    /// The kind could not carry the move (a near-straight arc): replaced by the
    /// polyline through its new ends and interior points.
    Replaced,
}

/// The curve with its start moved to `ns` and its end to `ne`, staying exact: see the
/// module documentation. Both new ends are reached within `exact`.
pub(crate) fn move_ends(c: &Curve, ns: P2, ne: P2, exact: f64) -> (Curve, EndMove) {
    let (lo, hi) = c.range();
    let (s, e) = (c.eval(lo), c.eval(hi));
    if s == ns && e == ne {
        return (c.clone(), EndMove::Exact);
    }
    let reaches = |k: &Curve| {
        let (a, b) = k.range();
        k.validate().is_ok() && k.eval(a).dist(ns) <= exact && k.eval(b).dist(ne) <= exact
    };
    let closes = ns.dist(ne) <= exact;
    let mut cands: Vec<Curve> = Vec::new();
    match c {
        Curve::Line(_) => cands.push(Curve::line(ns, ne)),
        Curve::Polyline(p) => {
            let mut q = p.clone();
            q[0] = ns;
            let n = q.len();
            q[n - 1] = ne;
            cands.push(Curve::Polyline(q));
        }
        Curve::Arc(a) => {
            let full = is_full_sweep(a.sweep);
            if full || (closes && s.dist(e) <= exact) {
                cands.push(c.transform(&Affine2::translate(ns.x - s.x, ns.y - s.y)));
            }
            let m = c.eval(0.5);
            if closes {
                let center = ns.mid(m);
                let radius = ns.dist(m) * 0.5;
                let start = (ns.y - center.y).atan2(ns.x - center.x);
                cands.push(Curve::Arc(Arc {
                    center,
                    radius,
                    start,
                    sweep: TAU * a.sweep.signum(),
                }));
            } else if let Some(k) = arc_through(ns, m, ne) {
                cands.push(k);
            }
            if let Some(sim) = similarity(s, e, ns, ne) {
                cands.push(c.transform(&sim));
            }
        }
        Curve::Elliptic(el) => {
            if is_full_sweep(el.sweep) || (closes && s.dist(e) <= exact) {
                cands.push(c.transform(&Affine2::translate(ns.x - s.x, ns.y - s.y)));
            } else if closes {
                let mut f = *el;
                f.sweep = TAU * el.sweep.signum();
                let k = Curve::Elliptic(f);
                let st = k.eval(0.0);
                cands.push(k.transform(&Affine2::translate(ns.x - st.x, ns.y - st.y)));
            }
            if let Some(sim) = similarity(s, e, ns, ne) {
                cands.push(c.transform(&sim));
            }
        }
        Curve::Nurbs(n) => {
            if nurbs_clamped(n, false) && nurbs_clamped(n, true) {
                let mut k = n.clone();
                k.ctrl[0] = ns;
                let last = k.ctrl.len() - 1;
                k.ctrl[last] = ne;
                cands.push(Curve::Nurbs(k));
            }
            if s.dist(e) <= exact {
                cands.push(c.transform(&Affine2::translate(ns.x - s.x, ns.y - s.y)));
            }
            if let Some(sim) = similarity(s, e, ns, ne) {
                cands.push(c.transform(&sim));
            }
        }
    }
    for k in cands {
        if reaches(&k) {
            return (k, EndMove::Exact);
        }
    }
    // Last resort: a polyline through the new ends and the curve's interior.
    let tol = (c.bbox().diagonal() * 1e-4).max(exact);
    let mut pts: Vec<P2> = c.flatten(lo, hi, tol).into_iter().map(|(_, p)| p).collect();
    if pts.len() < 2 {
        pts = vec![ns, ne];
    }
    pts[0] = ns;
    let n = pts.len();
    pts[n - 1] = ne;
    (Curve::Polyline(pts), EndMove::Replaced)
}

/// `k` points spread over the interior of `[t0, t1]`.
pub(crate) fn samples(c: &Curve, t0: f64, t1: f64, k: usize) -> Vec<P2> {
    (1..=k)
        .map(|i| c.eval(t0 + (t1 - t0) * i as f64 / (k + 1) as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use qdconvert_geom::EllipticArc;

    fn p(x: f64, y: f64) -> P2 {
        P2::new(x, y)
    }

    #[test]
    fn arc_params_wrap() {
        // arc from 350° sweeping +20°: angle 0 is at t = 0.5
        let start = 350f64.to_radians();
        let t = arc_params(start, 20f64.to_radians(), 0.0, 0.0, 1.0, 0.0);
        assert!(t.len() == 1 && (t[0] - 0.5).abs() < 1e-12);
        // clockwise arc from 90° sweeping -180°: angle 0 at t = 0.5
        let t = arc_params(FRAC_PI_2, -PI, 0.0, 0.0, 1.0, 0.0);
        assert!(t.len() == 1 && (t[0] - 0.5).abs() < 1e-12);
        assert!(arc_params(0.0, FRAC_PI_2, PI, 0.0, 1.0, 0.0).is_empty());
        // full circle: the seam is at both ends
        assert_eq!(arc_params(0.0, TAU, 0.0, 0.0, 1.0, 1e-12), vec![0.0, 1.0]);
    }

    #[test]
    fn closest_points() {
        let c = Curve::arc(p(0.0, 0.0), 1.0, 0.0, PI);
        let (t, d) = closest_in(&c, 0.0, 1.0, p(0.0, 2.0));
        assert!((t - 0.5).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
        let (t, d) = closest_in(&c, 0.0, 0.25, p(0.0, 2.0));
        assert!((t - 0.25).abs() < 1e-12 && d > 1.0);
        let pl = Curve::Polyline(vec![p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)]);
        let (t, d) = closest_in(&pl, 0.0, 2.0, p(1.5, 0.5));
        assert!((t - 1.5).abs() < 1e-12 && (d - 0.5).abs() < 1e-12);
        let e = Curve::Elliptic(EllipticArc {
            center: p(0.0, 0.0),
            u: p(2.0, 0.0),
            v: p(0.0, 1.0),
            start: 0.0,
            sweep: TAU,
        });
        let (t, d) = closest_in(&e, 0.0, 1.0, p(0.0, 3.0));
        assert!((t - 0.25).abs() < 1e-9 && (d - 2.0).abs() < 1e-9, "{t} {d}");
    }

    #[test]
    fn tangents_and_curvature() {
        let pl = Curve::Polyline(vec![p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)]);
        assert_eq!(tangent(&pl, 1.0, true), Some(p(0.0, 1.0)));
        assert_eq!(tangent(&pl, 1.0, false), Some(p(-1.0, 0.0)));
        let c = Curve::arc(p(0.0, 0.0), 2.0, 0.0, PI);
        let t = tangent(&c, 0.0, true).unwrap();
        assert!(t.dist(p(0.0, 1.0)) < 1e-12);
        assert!((curvature(&c, 0.0, true) - 0.5).abs() < 1e-12);
        assert!((curvature(&c, 1.0, false) + 0.5).abs() < 1e-12);
        let e = Curve::Elliptic(EllipticArc {
            center: p(0.0, 0.0),
            u: p(1.0, 0.0),
            v: p(0.0, 1.0),
            start: 0.0,
            sweep: TAU,
        });
        assert!((curvature(&e, 0.3, true) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn areas_and_winding() {
        let o = p(0.3, -0.2);
        let c = Curve::circle(p(1.0, 1.0), 2.0);
        assert!((area2(&c, 0.0, 1.0, o) * 0.5 - PI * 4.0).abs() < 1e-12);
        let e = Curve::Elliptic(EllipticArc {
            center: p(1.0, 1.0),
            u: p(2.0, 0.0),
            v: p(0.0, 1.0),
            start: 0.0,
            sweep: TAU,
        });
        assert!((area2(&e, 0.0, 1.0, o) * 0.5 - PI * 2.0).abs() < 1e-12);
        assert!((sweep_angle(&c, 0.0, 1.0, p(1.5, 1.0)) - TAU).abs() < 1e-9);
        assert!(sweep_angle(&c, 0.0, 1.0, p(5.0, 1.0)).abs() < 1e-9);
        // a point very near the circle, inside
        assert!((sweep_angle(&c, 0.0, 1.0, p(2.999_999_9, 1.0)) - TAU).abs() < 1e-6);
    }

    #[test]
    fn end_moves_are_exact() {
        let exact = 1e-12;
        let l = Curve::line(p(0.0, 0.0), p(1.0, 0.0));
        let (k, how) = move_ends(&l, p(0.0, 1e-4), p(1.0, 0.0), exact);
        assert_eq!(how, EndMove::Exact);
        assert_eq!(k.start(), p(0.0, 1e-4));
        // an arc keeps its midpoint and goes through the new ends
        let a = Curve::arc(p(0.0, 0.0), 1.0, 0.0, FRAC_PI_2);
        let (k, how) = move_ends(&a, p(1.0 + 1e-4, 0.0), p(0.0, 1.0 - 1e-4), exact);
        assert_eq!(how, EndMove::Exact);
        assert!(matches!(k, Curve::Arc(_)));
        assert!(closest_in(&k, 0.0, 1.0, a.eval(0.5)).1 < 1e-12);
        // a near-full arc closes into a full circle
        let g = Curve::arc(p(0.0, 0.0), 1.0, 0.0, TAU - 1e-7);
        let (k, _) = move_ends(&g, p(1.0, 0.0), p(1.0, 0.0), exact);
        match k {
            Curve::Arc(a) => assert!(is_full_sweep(a.sweep) && (a.radius - 1.0).abs() < 1e-7),
            _ => panic!("not an arc"),
        }
        // an ellipse moves by a similarity
        let e = Curve::Elliptic(EllipticArc {
            center: p(0.0, 0.0),
            u: p(2.0, 0.0),
            v: p(0.0, 1.0),
            start: 0.0,
            sweep: PI,
        });
        let (k, how) = move_ends(&e, p(2.0, 1e-5), p(-2.0, 0.0), exact);
        assert_eq!(how, EndMove::Exact);
        assert!(matches!(k, Curve::Elliptic(_)));
        // a clamped spline moves its end control points
        let n = Curve::Nurbs(Nurbs {
            degree: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            ctrl: vec![p(0.0, 0.0), p(1.0, 1.0), p(2.0, 0.0)],
            weights: None,
        });
        let (k, how) = move_ends(&n, p(0.0, 1e-3), p(2.0, 0.0), exact);
        assert_eq!(how, EndMove::Exact);
        assert!(k.start().dist(p(0.0, 1e-3)) <= exact);
    }
}
