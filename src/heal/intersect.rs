//! Intersections of curve pieces, on the exact curves.
//!
//! * straight–straight (lines, polyline segments): exact orientation predicates decide
//!   whether segments cross, touch or are collinear; the crossing parameter is the ratio of
//!   the two exact orientations;
//! * straight–arc and arc–arc: closed forms (line–circle, circle–circle), with tangency
//!   decided within the exact radius and coincident circles reported by their end contacts;
//! * anything else (elliptic arcs, splines, mixed): both pieces are flattened, close pairs of
//!   chords give starting points, and Newton's method on `A(s) − B(t) = 0` refines them on the
//!   exact curves.
//!
//! Every end point of one piece that lies on the other (within `exact`) is reported as a
//! contact at that end's exact parameter. Results are parameter pairs in each curve's own
//! parameter; positions within `exact` of each other are reported once.

use super::curves::{arc_params, closest_in, piece_bbox, seg_closest, straight_ends};
use crate::predicates::orient;
use qdconvert_geom::{Curve, P2};

/// A parameter interval of one curve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Piece<'a> {
    /// The curve.
    pub curve: &'a Curve,
    /// Start parameter.
    pub t0: f64,
    /// End parameter.
    pub t1: f64,
}

/// All meeting points of two pieces: `(s, t)` with `a.curve(s) ≈ b.curve(t)`, including
/// touching end points. `exact` is the distance under which two points are one; `coincide`
/// the distance under which two circles are taken as the same circle.
pub(crate) fn meet(a: Piece, b: Piece, exact: f64, coincide: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64, P2)> = Vec::new();
    // end contacts first: they carry exact end parameters
    for (t, p) in [(a.t0, a.curve.eval(a.t0)), (a.t1, a.curve.eval(a.t1))] {
        let (u, d) = closest_in(b.curve, b.t0, b.t1, p);
        if d <= exact {
            push(&mut out, t, u, p, exact);
        }
    }
    for (u, q) in [(b.t0, b.curve.eval(b.t0)), (b.t1, b.curve.eval(b.t1))] {
        let (t, d) = closest_in(a.curve, a.t0, a.t1, q);
        if d <= exact {
            push(&mut out, t, u, q, exact);
        }
    }
    let sa = straight_ends(a.curve, a.t0, a.t1);
    let sb = straight_ends(b.curve, b.t0, b.t1);
    match (sa, sb, a.curve, b.curve) {
        (Some((p0, p1)), Some((q0, q1)), _, _) => {
            if let Some((u, v)) = seg_cross(p0, p1, q0, q1, exact) {
                let t = a.t0 + u * (a.t1 - a.t0);
                let s = b.t0 + v * (b.t1 - b.t0);
                let r = spread(a, b, t, s, exact, coincide);
                push(&mut out, t, s, p0.lerp(p1, u), r);
            }
        }
        (Some((p0, p1)), None, _, Curve::Arc(arc)) => {
            for (u, th) in seg_circle(p0, p1, arc.center, arc.radius, exact) {
                for s in arc_params(
                    arc.start,
                    arc.sweep,
                    th,
                    b.t0,
                    b.t1,
                    slack_angle(exact, arc.radius),
                ) {
                    push_refined(&mut out, a, b, a.t0 + u * (a.t1 - a.t0), s, exact, coincide);
                }
            }
        }
        (None, Some((q0, q1)), Curve::Arc(arc), _) => {
            for (v, th) in seg_circle(q0, q1, arc.center, arc.radius, exact) {
                for s in arc_params(
                    arc.start,
                    arc.sweep,
                    th,
                    a.t0,
                    a.t1,
                    slack_angle(exact, arc.radius),
                ) {
                    push_refined(&mut out, a, b, s, b.t0 + v * (b.t1 - b.t0), exact, coincide);
                }
            }
        }
        (None, None, Curve::Arc(x), Curve::Arc(y)) => {
            let d = x.center.dist(y.center);
            if !(d <= coincide && (x.radius - y.radius).abs() <= coincide) {
                for (tx, ty) in circle_circle(x.center, x.radius, y.center, y.radius, exact) {
                    for s in arc_params(
                        x.start,
                        x.sweep,
                        tx,
                        a.t0,
                        a.t1,
                        slack_angle(exact, x.radius),
                    ) {
                        for u in arc_params(
                            y.start,
                            y.sweep,
                            ty,
                            b.t0,
                            b.t1,
                            slack_angle(exact, y.radius),
                        ) {
                            push_refined(&mut out, a, b, s, u, exact, coincide);
                        }
                    }
                }
            }
        }
        _ => {
            for (s, u) in generic(a, b, exact) {
                let r = spread(a, b, s, u, exact, coincide);
                push(&mut out, s, u, a.curve.eval(s), r);
            }
        }
    }
    out.into_iter().map(|(s, t, _)| (s, t)).collect()
}

fn slack_angle(exact: f64, r: f64) -> f64 {
    (exact / r.max(f64::MIN_POSITIVE)).min(1e-6)
}

/// How far a crossing found at `(s, t)` may lie from the true meeting point: the
/// floating-point resolution over the sine of the crossing angle (two nearly parallel curves
/// meet anywhere along a stretch), at most `cap`.
fn spread(a: Piece, b: Piece, s: f64, t: f64, exact: f64, cap: f64) -> f64 {
    let (da, db) = (a.curve.deriv(s), b.curve.deriv(t));
    let (na, nb) = (da.norm(), db.norm());
    if !(na > 0.0 && nb > 0.0) {
        return cap.max(exact);
    }
    let sin = (da.cross(db) / (na * nb)).abs();
    (exact / sin.max(1e-300)).min(cap).max(exact)
}

fn push(out: &mut Vec<(f64, f64, P2)>, s: f64, t: f64, p: P2, exact: f64) {
    if !(s.is_finite() && t.is_finite() && p.is_finite()) {
        return;
    }
    if out.iter().any(|q| q.2.dist(p) <= exact) {
        return;
    }
    out.push((s, t, p));
}

/// Pushes a closed-form solution after two Newton steps on the exact curves (keeps the
/// unrefined pair when Newton does not improve it).
fn push_refined(
    out: &mut Vec<(f64, f64, P2)>,
    a: Piece,
    b: Piece,
    s: f64,
    t: f64,
    exact: f64,
    cap: f64,
) {
    let (s, t) = match newton(a, b, s, t, 3) {
        Some((s2, t2, r2)) if r2 <= a.curve.eval(s).dist(b.curve.eval(t)) => (s2, t2),
        _ => (s, t),
    };
    let (pa, pb) = (a.curve.eval(s), b.curve.eval(t));
    if pa.dist(pb) <= exact.max(1e-300) * 4.0 {
        let r = spread(a, b, s, t, exact, cap);
        push(out, s, t, pa, r);
    }
}

/// Proper crossing or collinear contact of segments `ab` and `cd` away from their end
/// contacts (which the caller finds): parameters along each. Exact orientations decide.
fn seg_cross(a: P2, b: P2, c: P2, d: P2, exact: f64) -> Option<(f64, f64)> {
    let o1 = orient(a, b, c);
    let o2 = orient(a, b, d);
    let o3 = orient(c, d, a);
    let o4 = orient(c, d, b);
    if o1 == 0.0 || o2 == 0.0 || o3 == 0.0 || o4 == 0.0 {
        return None; // an end on the other segment's line: an end contact, or none
    }
    if (o1 > 0.0) == (o2 > 0.0) || (o3 > 0.0) == (o4 > 0.0) {
        return None;
    }
    // nearly collinear overlaps are end contacts too
    let (lab, lcd) = (a.dist(b), c.dist(d));
    if (o1.abs() / lab <= exact && o2.abs() / lab <= exact)
        || (o3.abs() / lcd <= exact && o4.abs() / lcd <= exact)
    {
        return None;
    }
    let u = o3 / (o3 - o4);
    let v = o1 / (o1 - o2);
    Some((u.clamp(0.0, 1.0), v.clamp(0.0, 1.0)))
}

/// Where segment `p0 p1` meets the circle: `(segment parameter, angle)`; a tangent within
/// `exact` gives one point.
fn seg_circle(p0: P2, p1: P2, center: P2, r: f64, exact: f64) -> Vec<(f64, f64)> {
    let d = p1 - p0;
    let l2 = d.dot(d);
    if !(l2 > 0.0) {
        return Vec::new();
    }
    let len = l2.sqrt();
    let uf = (center - p0).dot(d) / l2;
    let foot = p0 + d * uf;
    let h = foot.dist(center);
    let mut us = Vec::new();
    if h > r + exact {
        return Vec::new();
    } else if (h - r).abs() <= exact {
        us.push(uf);
    } else {
        let w = ((r - h) * (r + h)).max(0.0).sqrt() / len;
        us.push(uf - w);
        us.push(uf + w);
    }
    let slack = exact / len;
    us.into_iter()
        .filter(|u| *u >= -slack && *u <= 1.0 + slack)
        .map(|u| {
            let u = u.clamp(0.0, 1.0);
            let q = p0 + d * u;
            (u, (q.y - center.y).atan2(q.x - center.x))
        })
        .collect()
}

/// Angles (on each circle) where two circles meet; a tangency within `exact` gives one.
fn circle_circle(c1: P2, r1: f64, c2: P2, r2: f64, exact: f64) -> Vec<(f64, f64)> {
    let dv = c2 - c1;
    let d = dv.norm();
    if !(d > 0.0) || d > r1 + r2 + exact || d < (r1 - r2).abs() - exact {
        return Vec::new();
    }
    let e = dv * (1.0 / d);
    let a = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
    let h2 = r1 * r1 - a * a;
    let base = c1 + e * a;
    let delta = (d - (r1 + r2)).abs().min((d - (r1 - r2).abs()).abs());
    let pts = if delta <= exact {
        vec![base]
    } else if h2 <= 0.0 {
        return Vec::new();
    } else {
        let h = h2.sqrt();
        vec![base + e.perp() * h, base - e.perp() * h]
    };
    pts.into_iter()
        .map(|p| {
            (
                (p.y - c1.y).atan2(p.x - c1.x),
                (p.y - c2.y).atan2(p.x - c2.x),
            )
        })
        .collect()
}

/// Refines a meeting point of two pieces from `(s, t)` by Newton's method: the pair and
/// its residual distance, or `None` where the curves are tangent.
pub(crate) fn refine_meet(
    a: Piece,
    b: Piece,
    s: f64,
    t: f64,
    iters: usize,
) -> Option<(f64, f64, f64)> {
    newton(a, b, s, t, iters)
}

/// Newton's method on `A(s) = B(t)` from `(s, t)`, kept inside the pieces: the refined pair
/// and its residual distance, or `None` when the Jacobian is singular.
fn newton(a: Piece, b: Piece, mut s: f64, mut t: f64, iters: usize) -> Option<(f64, f64, f64)> {
    let mut r = a.curve.eval(s).dist(b.curve.eval(t));
    for _ in 0..iters {
        let f = a.curve.eval(s) - b.curve.eval(t);
        let da = a.curve.deriv(s);
        let db = b.curve.deriv(t);
        // f + da ds - db dt = 0
        let det = da.cross(-db);
        let scale = da.norm() * db.norm();
        if !(det.abs() > 1e-14 * scale) || !det.is_finite() {
            return None;
        }
        let ds = (-f).cross(-db) / det;
        let dt = da.cross(-f) / det;
        let ns = (s + ds).clamp(a.t0.min(a.t1), a.t0.max(a.t1));
        let nt = (t + dt).clamp(b.t0.min(b.t1), b.t0.max(b.t1));
        let nr = a.curve.eval(ns).dist(b.curve.eval(nt));
        if !(nr.is_finite()) {
            return None;
        }
        s = ns;
        t = nt;
        r = nr;
        if r == 0.0 {
            break;
        }
    }
    Some((s, t, r))
}

/// Generic pieces: flatten both, start Newton from close chord pairs.
fn generic(a: Piece, b: Piece, exact: f64) -> Vec<(f64, f64)> {
    let ba = piece_bbox(a.curve, a.t0, a.t1);
    let bb = piece_bbox(b.curve, b.t0, b.t1);
    let ta = (ba.diagonal() * 1e-3).max(exact);
    let tb = (bb.diagonal() * 1e-3).max(exact);
    let fa = a.curve.flatten(a.t0, a.t1, ta);
    let fb = b.curve.flatten(b.t0, b.t1, tb);
    let reach = 2.0 * (ta + tb);
    let mut out: Vec<(f64, f64, P2)> = Vec::new();
    let mut tried = 0usize;
    'outer: for wa in fa.windows(2) {
        let (sa0, pa0) = wa[0];
        let (sa1, pa1) = wa[1];
        let boxa = qdconvert_geom::BBox::of_points([pa0, pa1]).inflate(reach);
        for wb in fb.windows(2) {
            let (sb0, pb0) = wb[0];
            let (sb1, pb1) = wb[1];
            if !boxa.overlaps(&qdconvert_geom::BBox::of_points([pb0, pb1])) {
                continue;
            }
            let (u, v, d) = seg_seg_closest(pa0, pa1, pb0, pb1);
            if d > reach {
                continue;
            }
            tried += 1;
            if tried > 256 {
                break 'outer;
            }
            let s0 = sa0 + u * (sa1 - sa0);
            let t0 = sb0 + v * (sb1 - sb0);
            if let Some((s, t, r)) = newton(a, b, s0, t0, 40) {
                if r <= exact {
                    push(&mut out, s, t, a.curve.eval(s), exact);
                }
            }
        }
    }
    out.into_iter().map(|(s, t, _)| (s, t)).collect()
}

/// Closest points of two segments: parameters along each and their distance.
fn seg_seg_closest(a: P2, b: P2, c: P2, d: P2) -> (f64, f64, f64) {
    let mut best = (0.0, 0.0, f64::INFINITY);
    for (p, on_first) in [(a, false), (b, false), (c, true), (d, true)] {
        if on_first {
            let (u, dist) = seg_closest(p, a, b);
            let v = if p == c { 0.0 } else { 1.0 };
            if dist < best.2 {
                best = (u, v, dist);
            }
        } else {
            let (v, dist) = seg_closest(p, c, d);
            let u = if p == a { 0.0 } else { 1.0 };
            if dist < best.2 {
                best = (u, v, dist);
            }
        }
    }
    // a proper crossing has distance zero inside both
    let o1 = orient(a, b, c);
    let o2 = orient(a, b, d);
    let o3 = orient(c, d, a);
    let o4 = orient(c, d, b);
    if (o1 > 0.0) != (o2 > 0.0)
        && (o3 > 0.0) != (o4 > 0.0)
        && o1 != 0.0
        && o2 != 0.0
        && o3 != 0.0
        && o4 != 0.0
    {
        best = (o3 / (o3 - o4), o1 / (o1 - o2), 0.0);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use qdconvert_geom::{EllipticArc, Nurbs};
    use std::f64::consts::{PI, TAU};

    fn p(x: f64, y: f64) -> P2 {
        P2::new(x, y)
    }
    fn whole(c: &Curve) -> Piece<'_> {
        let (t0, t1) = c.range();
        Piece { curve: c, t0, t1 }
    }
    fn check(a: &Curve, b: &Curve, n: usize) -> Vec<(f64, f64)> {
        let r = meet(whole(a), whole(b), 1e-12, 1e-12);
        assert_eq!(r.len(), n, "{a:?} x {b:?}: {r:?}");
        for &(s, t) in &r {
            assert!(
                a.eval(s).dist(b.eval(t)) < 1e-12,
                "{:?} {:?}",
                a.eval(s),
                b.eval(t)
            );
        }
        r
    }

    #[test]
    fn lines() {
        let r = check(
            &Curve::line(p(0., 0.), p(2., 2.)),
            &Curve::line(p(0., 2.), p(2., 0.)),
            1,
        );
        assert_eq!(r[0], (0.5, 0.5));
        // T-junction: exact end parameter on the stem
        let r = check(
            &Curve::line(p(0., 0.), p(2., 0.)),
            &Curve::line(p(1., 0.), p(1., 1.)),
            1,
        );
        assert_eq!(r[0], (0.5, 0.0));
        // collinear overlap: the two inner ends
        check(
            &Curve::line(p(0., 0.), p(2., 0.)),
            &Curve::line(p(1., 0.), p(3., 0.)),
            2,
        );
        // parallel apart, and apart in line
        check(
            &Curve::line(p(0., 0.), p(2., 0.)),
            &Curve::line(p(0., 1.), p(2., 1.)),
            0,
        );
        check(
            &Curve::line(p(0., 0.), p(1., 0.)),
            &Curve::line(p(2., 0.), p(3., 0.)),
            0,
        );
    }

    #[test]
    fn line_arc_and_arcs() {
        let c = Curve::circle(p(0., 0.), 1.0);
        check(&Curve::line(p(-2., 0.5), p(2., 0.5)), &c, 2);
        // tangent line touches once
        check(&Curve::line(p(-2., 1.0), p(2., 1.0)), &c, 1);
        // a half arc meets the line once
        let h = Curve::arc(p(0., 0.), 1.0, 0.0, PI);
        check(&Curve::line(p(-2., 0.5), p(0., 0.5)), &h, 1);
        // two circles: two points; tangent circles: one; the same circle: end contacts only
        check(&c, &Curve::circle(p(1.0, 0.0), 1.0), 2);
        check(&c, &Curve::circle(p(2.0, 0.0), 1.0), 1);
        check(&c, &Curve::circle(p(0.5, 0.0), 0.5), 1);
        let q1 = Curve::arc(p(0., 0.), 1.0, 0.0, PI);
        let q2 = Curve::arc(p(0., 0.), 1.0, PI / 2.0, PI);
        check(&q1, &q2, 2);
    }

    #[test]
    fn generic_curves() {
        let e = Curve::Elliptic(EllipticArc {
            center: p(0., 0.),
            u: p(2., 0.),
            v: p(0., 1.),
            start: 0.0,
            sweep: TAU,
        });
        check(&e, &Curve::line(p(0., -2.), p(0., 2.)), 2);
        check(&e, &Curve::circle(p(0., 0.), 1.5), 4);
        let n = Curve::Nurbs(Nurbs {
            degree: 2,
            knots: vec![0., 0., 0., 1., 1., 1.],
            ctrl: vec![p(0., 0.), p(1., 2.), p(2., 0.)],
            weights: None,
        });
        check(&n, &Curve::line(p(0., 0.5), p(2., 0.5)), 2);
        // the spline leaves the ellipse at its top and comes back, and ends on it
        check(&n, &e, 3);
    }
}
