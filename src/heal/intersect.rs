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
/// the farthest a crossing of nearly parallel curves may lie from an end contact and still
/// be that contact; `touch` the widest gap at which a circle and a line or circle that pass
/// each other without meeting touch (at their closest points: a fillet drawn tangent to a
/// circle, a few 1e-9 off after rounding, which no partition could separate), and the
/// distance under which two circles (centres and radii) are taken as the same circle, met
/// only at end contacts. Circles farther apart are crossed like any two circles, however
/// close: two arcs on circles 6e-5 apart cross, and a crossing left unfound is an
/// arrangement whose edges cross away from any vertex.
pub(crate) fn meet(a: Piece, b: Piece, exact: f64, coincide: f64, touch: f64) -> Vec<(f64, f64)> {
    let touch = touch.max(exact);
    let mut f = Found {
        a,
        b,
        pts: Vec::new(),
        contacts: 0,
        exact,
        cap: coincide,
        touch,
    };
    // end contacts first: they carry exact end parameters
    for (t, p) in [(a.t0, a.curve.eval(a.t0)), (a.t1, a.curve.eval(a.t1))] {
        let (u, d) = closest_in(b.curve, b.t0, b.t1, p);
        if d <= exact {
            f.add(t, u, p, exact);
        }
    }
    for (u, q) in [(b.t0, b.curve.eval(b.t0)), (b.t1, b.curve.eval(b.t1))] {
        let (t, d) = closest_in(a.curve, a.t0, a.t1, q);
        if d <= exact {
            f.add(t, u, q, exact);
        }
    }
    f.contacts = f.pts.len();
    let sa = straight_ends(a.curve, a.t0, a.t1);
    let sb = straight_ends(b.curve, b.t0, b.t1);
    match (sa, sb, a.curve, b.curve) {
        (Some((p0, p1)), Some((q0, q1)), _, _) => {
            if let Some((u, v)) = seg_cross(p0, p1, q0, q1, exact) {
                let t = a.t0 + u * (a.t1 - a.t0);
                let s = b.t0 + v * (b.t1 - b.t0);
                f.add_crossing(t, s, p0.lerp(p1, u));
            }
        }
        (Some((p0, p1)), None, _, Curve::Arc(arc)) => {
            for (u, th) in seg_circle(p0, p1, arc.center, arc.radius, exact, touch) {
                let slack = slack_angle(exact, arc.radius);
                for s in arc_params(arc.start, arc.sweep, th, b.t0, b.t1, slack) {
                    f.add_refined(a.t0 + u * (a.t1 - a.t0), s);
                }
            }
        }
        (None, Some((q0, q1)), Curve::Arc(arc), _) => {
            for (v, th) in seg_circle(q0, q1, arc.center, arc.radius, exact, touch) {
                let slack = slack_angle(exact, arc.radius);
                for s in arc_params(arc.start, arc.sweep, th, a.t0, a.t1, slack) {
                    f.add_refined(s, b.t0 + v * (b.t1 - b.t0));
                }
            }
        }
        (None, None, Curve::Arc(x), Curve::Arc(y)) => {
            let d = x.center.dist(y.center);
            if !(d <= touch && (x.radius - y.radius).abs() <= touch) {
                let (sx, sy) = (slack_angle(exact, x.radius), slack_angle(exact, y.radius));
                for (tx, ty) in circle_circle(x.center, x.radius, y.center, y.radius, exact, touch)
                {
                    for s in arc_params(x.start, x.sweep, tx, a.t0, a.t1, sx) {
                        for u in arc_params(y.start, y.sweep, ty, b.t0, b.t1, sy) {
                            f.add_refined(s, u);
                        }
                    }
                }
            }
        }
        _ => {
            if let Some(ia) = Implicit::of(a) {
                for (s, u) in ia.roots_along(b, exact) {
                    f.add_crossing(s, u, b.curve.eval(u));
                }
            } else if let Some(ib) = Implicit::of(b) {
                for (u, s) in ib.roots_along(a, exact) {
                    f.add_crossing(s, u, a.curve.eval(s));
                }
            } else {
                for (s, u) in generic(a, b, exact) {
                    f.add_crossing(s, u, a.curve.eval(s));
                }
            }
        }
    }
    f.pts.into_iter().map(|(s, t, _)| (s, t)).collect()
}

fn slack_angle(exact: f64, r: f64) -> f64 {
    (exact / r.max(f64::MIN_POSITIVE)).min(1e-6)
}

/// Meeting points found so far for one pair of pieces.
struct Found<'a> {
    a: Piece<'a>,
    b: Piece<'a>,
    /// `(s, t, point)`, end contacts first.
    pts: Vec<(f64, f64, P2)>,
    /// How many of `pts` are end contacts.
    contacts: usize,
    exact: f64,
    cap: f64,
    /// Widest gap of a touch (see [`meet`]).
    touch: f64,
}

impl Found<'_> {
    /// Adds a point unless one is already within `near` of it.
    fn add(&mut self, s: f64, t: f64, p: P2, near: f64) {
        if !(s.is_finite() && t.is_finite() && p.is_finite()) {
            return;
        }
        if self.pts.iter().any(|q| q.2.dist(p) <= near) {
            return;
        }
        self.pts.push((s, t, p));
    }

    /// Adds an interior crossing unless an end contact lies within its spread (the
    /// floating-point resolution over the sine of the crossing angle, at most `cap`): two
    /// nearly parallel curves next to an end that lies on the other curve meet there, and
    /// their computed crossing is that same meeting, misplaced along the stretch.
    fn add_crossing(&mut self, s: f64, t: f64, p: P2) {
        let (da, db) = (self.a.curve.deriv(s), self.b.curve.deriv(t));
        let (na, nb) = (da.norm(), db.norm());
        let spread = if na > 0.0 && nb > 0.0 {
            let sin = (da.cross(db) / (na * nb)).abs();
            (self.exact / sin.max(1e-300)).min(self.cap).max(self.exact)
        } else {
            self.cap.max(self.exact)
        };
        if self.pts[..self.contacts]
            .iter()
            .any(|q| q.2.dist(p) <= spread)
        {
            return;
        }
        self.add(s, t, p, self.exact);
    }

    /// Adds a closed-form solution after three Newton steps on the exact curves (keeps the
    /// unrefined pair when Newton does not improve it), if both curves reach it.
    fn add_refined(&mut self, s: f64, t: f64) {
        let (a, b) = (self.a, self.b);
        let (s, t) = match newton(a, b, s, t, 3) {
            Some((s2, t2, r2)) if r2 <= a.curve.eval(s).dist(b.curve.eval(t)) => (s2, t2),
            _ => (s, t),
        };
        let (pa, pb) = (a.curve.eval(s), b.curve.eval(t));
        if pa.dist(pb) <= (self.exact.max(1e-300) * 4.0).max(self.touch) {
            self.add_crossing(s, t, pa);
        }
    }
}

/// A piece with an implicit equation: a straight segment, a circular or an elliptic arc.
/// Its meetings with any other curve are the zeros of the equation along that curve,
/// bracketed on samples and refined by the Illinois method (regula falsi), plus tangent
/// touches where the equation's magnitude has a minimum below the resolution.
#[derive(Clone, Copy, Debug)]
enum Implicit {
    /// Signed distance to the line through `p` with unit direction `d`, and the segment.
    Line {
        p: P2,
        d: P2,
        len: f64,
        t0: f64,
        t1: f64,
    },
    /// Signed distance to a circle; the arc's angles.
    Circle {
        c: P2,
        r: f64,
        start: f64,
        sweep: f64,
        t0: f64,
        t1: f64,
    },
    /// `|M⁻¹ (q − c)| − 1` for the ellipse `c + M (cos φ, sin φ)`, times the smaller
    /// semi-axis (so about a distance); the arc's angles.
    Ellipse {
        c: P2,
        inv: [f64; 4],
        scale: f64,
        start: f64,
        sweep: f64,
        t0: f64,
        t1: f64,
    },
}

impl Implicit {
    fn of(p: Piece) -> Option<Implicit> {
        if let Some((a, b)) = straight_ends(p.curve, p.t0, p.t1) {
            let len = a.dist(b);
            if !(len > 0.0) {
                return None;
            }
            return Some(Implicit::Line {
                p: a,
                d: (b - a) * (1.0 / len),
                len,
                t0: p.t0,
                t1: p.t1,
            });
        }
        match p.curve {
            Curve::Arc(x) => Some(Implicit::Circle {
                c: x.center,
                r: x.radius,
                start: x.start,
                sweep: x.sweep,
                t0: p.t0,
                t1: p.t1,
            }),
            Curve::Elliptic(e) => {
                let det = e.u.cross(e.v);
                if det == 0.0 {
                    return None;
                }
                let inv = [e.v.y / det, -e.v.x / det, -e.u.y / det, e.u.x / det];
                let scale = e.u.norm().min(e.v.norm());
                Some(Implicit::Ellipse {
                    c: e.center,
                    inv,
                    scale,
                    start: e.start,
                    sweep: e.sweep,
                    t0: p.t0,
                    t1: p.t1,
                })
            }
            _ => None,
        }
    }

    /// The equation at `q` (about a signed distance).
    fn value(&self, q: P2) -> f64 {
        match *self {
            Implicit::Line { p, d, .. } => d.cross(q - p),
            Implicit::Circle { c, r, .. } => q.dist(c) - r,
            Implicit::Ellipse { c, inv, scale, .. } => {
                let w = q - c;
                let x = inv[0] * w.x + inv[1] * w.y;
                let y = inv[2] * w.x + inv[3] * w.y;
                (x.hypot(y) - 1.0) * scale
            }
        }
    }

    /// The parameters of this piece at (or nearest) point `q`, if `q` lies on the piece.
    fn params_at(&self, q: P2, exact: f64) -> Vec<f64> {
        match *self {
            Implicit::Line { p, d, len, t0, t1 } => {
                let u = d.dot(q - p) / len;
                let slack = exact / len;
                if u >= -slack && u <= 1.0 + slack {
                    vec![t0 + u.clamp(0.0, 1.0) * (t1 - t0)]
                } else {
                    Vec::new()
                }
            }
            Implicit::Circle {
                c,
                r,
                start,
                sweep,
                t0,
                t1,
            } => {
                let th = (q.y - c.y).atan2(q.x - c.x);
                arc_params(start, sweep, th, t0, t1, slack_angle(exact, r))
            }
            Implicit::Ellipse {
                c,
                inv,
                scale,
                start,
                sweep,
                t0,
                t1,
            } => {
                let w = q - c;
                let x = inv[0] * w.x + inv[1] * w.y;
                let y = inv[2] * w.x + inv[3] * w.y;
                arc_params(start, sweep, y.atan2(x), t0, t1, slack_angle(exact, scale))
            }
        }
    }

    /// Meetings with piece `o`: `(parameter on this piece, parameter on o)`.
    fn roots_along(&self, o: Piece, exact: f64) -> Vec<(f64, f64)> {
        let g = |t: f64| self.value(o.curve.eval(t));
        // samples: the flattening's parameters, at least 64 even steps
        let bb = piece_bbox(o.curve, o.t0, o.t1);
        let tol = (bb.diagonal() * 1e-3).max(exact);
        let mut ts: Vec<f64> = o
            .curve
            .flatten(o.t0, o.t1, tol)
            .into_iter()
            .map(|(t, _)| t)
            .collect();
        for i in 0..=64 {
            ts.push(o.t0 + (o.t1 - o.t0) * i as f64 / 64.0);
        }
        ts.sort_by(|a, b| a.total_cmp(b));
        ts.dedup();
        let vals: Vec<f64> = ts.iter().map(|&t| g(t)).collect();
        let mut roots: Vec<f64> = Vec::new();
        for i in 0..ts.len().saturating_sub(1) {
            let (a, b) = (ts[i], ts[i + 1]);
            let (fa, fb) = (vals[i], vals[i + 1]);
            if fa == 0.0 {
                roots.push(a);
            } else if (fa > 0.0) != (fb > 0.0) && fb != 0.0 {
                roots.push(qdconvert_geom::bracketed_root(&g, a, b, fa, fb));
            } else if i + 2 < ts.len() && fb != 0.0 && (fb > 0.0) == (vals[i + 2] > 0.0) {
                // a dip toward zero without a sign change at the samples: the curve may
                // touch, or cross twice between them
                let fc = vals[i + 2];
                if fb.abs() < fa.abs() && fb.abs() <= fc.abs() {
                    let sg = fb.signum();
                    let c = ts[i + 2];
                    let tm = golden_min(&|t: f64| sg * g(t), a, c);
                    let fm = g(tm);
                    if fm.abs() <= exact {
                        roots.push(tm);
                    } else if (fm > 0.0) != (sg > 0.0) {
                        roots.push(qdconvert_geom::bracketed_root(&g, a, tm, fa, fm));
                        roots.push(qdconvert_geom::bracketed_root(&g, tm, c, fm, fc));
                    }
                }
            }
        }
        if vals.last() == Some(&0.0) {
            roots.push(*ts.last().unwrap_or(&o.t1));
        }
        let mut out = Vec::new();
        for t in roots {
            let q = o.curve.eval(t);
            for s in self.params_at(q, exact) {
                out.push((s, t));
            }
        }
        out
    }
}

/// The minimum of a unimodal `h` on `[a, b]`, by golden-section search.
fn golden_min(h: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let r = 0.618_033_988_749_894_9;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (h(c), h(d));
    for _ in 0..80 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = h(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = h(d);
        }
    }
    0.5 * (a + b)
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
/// `exact`, or a line passing outside the circle within `touch` of it, gives one point (the
/// closest).
fn seg_circle(p0: P2, p1: P2, center: P2, r: f64, exact: f64, touch: f64) -> Vec<(f64, f64)> {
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
    if h > r + touch.max(exact) {
        return Vec::new();
    } else if h > r + exact || (h - r).abs() <= exact {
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

/// Angles (on each circle) where two circles meet; a tangency within `exact` gives one, and
/// so do two circles that pass each other within `touch` without meeting (their closest
/// points, on the line of centres).
fn circle_circle(c1: P2, r1: f64, c2: P2, r2: f64, exact: f64, touch: f64) -> Vec<(f64, f64)> {
    let dv = c2 - c1;
    let d = dv.norm();
    if !(d > 0.0) {
        return Vec::new();
    }
    let apart = d - (r1 + r2);
    let nested = (r1 - r2).abs() - d;
    if apart > exact || nested > exact {
        if apart.max(nested) > touch {
            return Vec::new();
        }
        // outside each other: circle 1 towards circle 2 and back; one inside the other:
        // both on the side the inner one is pushed to
        let th = dv.y.atan2(dv.x);
        let back = (-dv.y).atan2(-dv.x);
        return vec![if apart > exact {
            (th, back)
        } else if r1 > r2 {
            (th, th)
        } else {
            (back, back)
        }];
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
            if tried > 4096 {
                break 'outer;
            }
            let s0 = sa0 + u * (sa1 - sa0);
            let t0 = sb0 + v * (sb1 - sb0);
            if let Some((s, t, r)) = newton(a, b, s0, t0, 40) {
                let p = a.curve.eval(s);
                if r <= exact && !out.iter().any(|q| q.2.dist(p) <= exact) {
                    out.push((s, t, p));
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
        let r = meet(whole(a), whole(b), 1e-12, 1e-12, 1e-12);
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

    /// Arcs on circles closer than `coincide` but farther apart than `touch` cross where they
    /// cross: two round caps about one centre, one refitted through a snapped end (6e-5
    /// apart on a board), meet twice, each meeting on both arcs.
    #[test]
    fn arcs_on_circles_within_the_snap_tolerance_cross() {
        let a = Curve::arc(p(0., 0.), 0.145, 0.0, PI);
        let b = Curve::arc(p(0., 6.0966e-5), 0.145 - 4.3103e-5, 0.0, PI);
        let r = meet(whole(&a), whole(&b), 1e-11, 1.2e-4, 5e-8);
        assert_eq!(r.len(), 2, "{r:?}");
        for &(s, t) in &r {
            assert!(a.eval(s).dist(b.eval(t)) <= 1e-10, "{:?}", a.eval(s));
        }
    }

    /// Curves that pass each other within `touch` without meeting touch once, at their
    /// closest points; farther apart they do not meet, and crossing curves still cross twice.
    #[test]
    fn near_misses_within_the_touch_reach_touch() {
        let c = Curve::circle(p(0., 0.), 1.0);
        let near = |a: &Curve, b: &Curve, touch: f64| meet(whole(a), whole(b), 1e-12, 1e-12, touch);
        for (other, at) in [
            // outside, 5e-9 apart
            (Curve::circle(p(2.0 + 5e-9, 0.0), 1.0), p(1.0, 0.0)),
            // inside, 5e-9 from the rim
            (Curve::circle(p(0.5, 0.0), 0.5 - 5e-9), p(1.0, 0.0)),
            // the big one around the small one
            (Curve::circle(p(-0.5, 0.0), 1.5 + 5e-9), p(1.0, 0.0)),
            // a line passing above
            (
                Curve::line(p(-2., 1.0 + 5e-9), p(2., 1.0 + 5e-9)),
                p(0.0, 1.0),
            ),
        ] {
            let r = near(&c, &other, 1e-8);
            assert_eq!(r.len(), 1, "{other:?}: {r:?}");
            let (s, t) = r[0];
            assert!(c.eval(s).dist(at) < 1e-7, "{other:?}: {:?}", c.eval(s));
            assert!(c.eval(s).dist(other.eval(t)) <= 1e-8, "{other:?}");
            assert!(near(&c, &other, 1e-9).is_empty(), "{other:?}");
        }
        assert_eq!(
            near(&c, &Curve::circle(p(2.0 - 5e-9, 0.0), 1.0), 1e-8).len(),
            2
        );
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
