//! Path geometry in user space: path data (every command, absolute and relative), the
//! basic shapes as paths (SVG 2 §10 "Basic Shapes"), and their exact images as
//! [`Curve`]s under an affine map.
//!
//! Lines stay lines, quadratic and cubic Béziers become clamped NURBS of degree 2 and 3
//! (a Bézier is a NURBS with one span), elliptical arcs become [`EllipticArc`]s through the
//! endpoint-to-centre conversion of SVG 1.1 Appendix F.6.5, with radii that are too small
//! scaled up as F.6.6 says, and circles become circular arcs. No geometry is approximated
//! here: the only approximation is [`Subpath::to_kurbo`], used for stroke expansion.

use qdconvert_geom::{Affine2, Curve, EllipticArc, Nurbs, P2};
use std::f64::consts::{PI, TAU};
use svgtypes::{PathParser, PathSegment};

/// One segment, from the end of the previous one (or the subpath start).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Seg {
    /// Straight segment to the point.
    Line(P2),
    /// Quadratic Bézier: control point, end point.
    Quad(P2, P2),
    /// Cubic Bézier: two control points, end point.
    Cubic(P2, P2, P2),
    /// Elliptic arc ending at `to` (the exact end point the file gave); `circle` marks the
    /// full circles of `<circle>`, which become circular arcs.
    Arc {
        arc: EllipticArc,
        to: P2,
        circle: bool,
    },
}

impl Seg {
    /// The segment's end point.
    pub(crate) fn end(&self) -> P2 {
        match *self {
            Seg::Line(p) | Seg::Quad(_, p) | Seg::Cubic(_, _, p) => p,
            Seg::Arc { to, .. } => to,
        }
    }

    /// True when the segment, starting at `from`, is a single point.
    fn is_degenerate(&self, from: P2) -> bool {
        match *self {
            Seg::Line(p) => p == from,
            Seg::Quad(a, p) => a == from && p == from,
            Seg::Cubic(a, b, p) => a == from && b == from && p == from,
            Seg::Arc { .. } => false,
        }
    }
}

/// A subpath: a start point and the segments after it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Subpath {
    /// Start point.
    pub start: P2,
    /// Segments in order.
    pub segs: Vec<Seg>,
    /// Ended with `Z` (or is a closed basic shape).
    pub closed: bool,
}

impl Subpath {
    fn new(start: P2) -> Subpath {
        Subpath {
            start,
            segs: Vec::new(),
            closed: false,
        }
    }

    /// The end point of the last segment.
    pub(crate) fn end(&self) -> P2 {
        self.segs.last().map_or(self.start, Seg::end)
    }

    /// True when every segment is a single point (a stroke of it is a dot with round or
    /// square caps).
    pub(crate) fn is_zero_length(&self) -> bool {
        let mut from = self.start;
        for s in &self.segs {
            if !s.is_degenerate(from) {
                return false;
            }
            from = s.end();
        }
        true
    }

    /// False for a subpath that cannot enclose area when filled: straight segments whose
    /// points all lie on one line (to a relative `1e-12`), such as a lone segment.
    pub(crate) fn encloses_area(&self) -> bool {
        if self.segs.iter().any(|s| !matches!(s, Seg::Line(_))) {
            return true;
        }
        let a = self.start;
        let pts = || self.segs.iter().map(Seg::end);
        let Some(b) = pts().max_by(|p, q| p.dist(a).total_cmp(&q.dist(a))) else {
            return false;
        };
        let ab = b - a;
        let l2 = ab.dot(ab);
        l2 > 0.0 && pts().any(|p| ab.cross(p - a).abs() > 1e-12 * l2)
    }

    /// The exact images of the segments under `m`, without degenerate ones; with `close`,
    /// a straight closing segment is added when the subpath does not end at its start.
    /// Consecutive curves share their end points bit for bit, except where an elliptic
    /// arc's end is computed from its angles.
    pub(crate) fn curves(&self, m: &Affine2, close: bool) -> Vec<Curve> {
        let mut out = Vec::with_capacity(self.segs.len() + 1);
        let mut from = self.start;
        let mut from_m = m.apply(from);
        for s in &self.segs {
            if s.is_degenerate(from) {
                continue;
            }
            let to_m = m.apply(s.end());
            out.push(match *s {
                Seg::Line(_) => Curve::line(from_m, to_m),
                Seg::Quad(a, _) => bezier(vec![from_m, m.apply(a), to_m]),
                Seg::Cubic(a, b, _) => bezier(vec![from_m, m.apply(a), m.apply(b), to_m]),
                Seg::Arc { arc, circle, .. } => {
                    let c = if circle {
                        let sweep = if arc.u.cross(arc.v) >= 0.0 { TAU } else { -TAU };
                        Curve::arc(arc.center, arc.u.norm(), arc.u.y.atan2(arc.u.x), sweep)
                    } else {
                        Curve::Elliptic(arc)
                    };
                    c.transform(m)
                }
            });
            from = s.end();
            from_m = to_m;
        }
        if close && !out.is_empty() && from != self.start {
            out.push(Curve::line(from_m, m.apply(self.start)));
        }
        out
    }

    /// The subpath as kurbo path elements, elliptic arcs approximated by cubics to a
    /// relative accuracy of about 1e-7 of their radii (arcs of at most π/8 each).
    pub(crate) fn to_kurbo(&self, out: &mut kurbo::BezPath) {
        let k = |p: P2| kurbo::Point::new(p.x, p.y);
        out.move_to(k(self.start));
        for s in &self.segs {
            match *s {
                Seg::Line(p) => out.line_to(k(p)),
                Seg::Quad(a, p) => out.quad_to(k(a), k(p)),
                Seg::Cubic(a, b, p) => out.curve_to(k(a), k(b), k(p)),
                Seg::Arc { arc, to, .. } => {
                    let n = (arc.sweep.abs() / (PI / 8.0)).ceil().max(1.0) as usize;
                    let d = arc.sweep / n as f64;
                    let h = 4.0 / 3.0 * (d / 4.0).tan();
                    let at = |phi: f64| arc.center + arc.u * phi.cos() + arc.v * phi.sin();
                    let tangent = |phi: f64| arc.v * phi.cos() - arc.u * phi.sin();
                    for i in 0..n {
                        let a0 = arc.start + d * i as f64;
                        let a1 = a0 + d;
                        let p0 = at(a0);
                        let p3 = if i + 1 == n { to } else { at(a1) };
                        out.curve_to(k(p0 + tangent(a0) * h), k(p3 - tangent(a1) * h), k(p3));
                    }
                }
            }
        }
        if self.closed {
            out.close_path();
        }
    }
}

/// A Bézier curve of degree `ctrl.len() - 1` as a clamped NURBS on `[0, 1]`.
pub(crate) fn bezier(ctrl: Vec<P2>) -> Curve {
    let p = ctrl.len() - 1;
    let mut knots = vec![0.0; p + 1];
    knots.extend(std::iter::repeat_n(1.0, p + 1));
    Curve::Nurbs(Nurbs {
        degree: p,
        knots,
        ctrl,
        weights: None,
    })
}

/// Why path data could not be read: the byte offset into the attribute and what was
/// found there.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PathDataError {
    pub byte: usize,
    pub what: String,
}

/// Parses SVG path data into subpaths. Subpaths that are a lone `M` are dropped; an arc
/// whose end points coincide is omitted and one with a zero radius is a line (F.6.2).
#[cfg(test)]
pub(crate) fn parse_path_data(d: &str) -> Result<Vec<Subpath>, PathDataError> {
    match parse_path_prefix(d) {
        (out, None) => Ok(out),
        (_, Some(e)) => Err(e),
    }
}

/// Parses SVG path data as SVG renderers do (SVG 1.1 F.2, SVG 2 §9.5.4 "Error handling in
/// path data"): the subpaths up to the last correct command, and the first error when
/// there is one. Data that does not start with a move-to gives no subpaths.
pub(crate) fn parse_path_prefix(d: &str) -> (Vec<Subpath>, Option<PathDataError>) {
    let mut error = None;
    let mut out: Vec<Subpath> = Vec::new();
    let mut cur_sp: Option<Subpath> = None;
    let mut cur = P2::new(0.0, 0.0);
    let mut start = cur;
    // reflected control points for S and T
    let mut last_cubic: Option<P2> = None;
    let mut last_quad: Option<P2> = None;
    for seg in PathParser::from(d) {
        let seg = match seg {
            Ok(seg) => seg,
            Err(e) => {
                error = Some(path_error(d, &e));
                break;
            }
        };
        let abs = seg.is_abs();
        let rel = |x: f64, y: f64, cur: P2| {
            if abs {
                P2::new(x, y)
            } else {
                P2::new(cur.x + x, cur.y + y)
            }
        };
        if let PathSegment::MoveTo { x, y, .. } = seg {
            if let Some(sp) = cur_sp.take() {
                push_subpath(&mut out, sp);
            }
            cur = rel(x, y, cur);
            start = cur;
            cur_sp = Some(Subpath::new(cur));
            last_cubic = None;
            last_quad = None;
            continue;
        }
        // a drawing command right after Z starts a new subpath at the same start point
        let sp = match &mut cur_sp {
            Some(sp) if !sp.closed => sp,
            _ => {
                if let Some(sp) = cur_sp.take() {
                    push_subpath(&mut out, sp);
                }
                cur_sp.insert(Subpath::new(start))
            }
        };
        let (mut next_cubic, mut next_quad) = (None, None);
        match seg {
            PathSegment::MoveTo { .. } => {}
            PathSegment::LineTo { x, y, .. } => {
                cur = rel(x, y, cur);
                sp.segs.push(Seg::Line(cur));
            }
            PathSegment::HorizontalLineTo { x, .. } => {
                cur = P2::new(if abs { x } else { cur.x + x }, cur.y);
                sp.segs.push(Seg::Line(cur));
            }
            PathSegment::VerticalLineTo { y, .. } => {
                cur = P2::new(cur.x, if abs { y } else { cur.y + y });
                sp.segs.push(Seg::Line(cur));
            }
            PathSegment::CurveTo {
                x1,
                y1,
                x2,
                y2,
                x,
                y,
                ..
            } => {
                let a = rel(x1, y1, cur);
                let b = rel(x2, y2, cur);
                let p = rel(x, y, cur);
                sp.segs.push(Seg::Cubic(a, b, p));
                next_cubic = Some(b);
                cur = p;
            }
            PathSegment::SmoothCurveTo { x2, y2, x, y, .. } => {
                let a = last_cubic.map_or(cur, |c| cur * 2.0 - c);
                let b = rel(x2, y2, cur);
                let p = rel(x, y, cur);
                sp.segs.push(Seg::Cubic(a, b, p));
                next_cubic = Some(b);
                cur = p;
            }
            PathSegment::Quadratic { x1, y1, x, y, .. } => {
                let a = rel(x1, y1, cur);
                let p = rel(x, y, cur);
                sp.segs.push(Seg::Quad(a, p));
                next_quad = Some(a);
                cur = p;
            }
            PathSegment::SmoothQuadratic { x, y, .. } => {
                let a = last_quad.map_or(cur, |c| cur * 2.0 - c);
                let p = rel(x, y, cur);
                sp.segs.push(Seg::Quad(a, p));
                next_quad = Some(a);
                cur = p;
            }
            PathSegment::EllipticalArc {
                rx,
                ry,
                x_axis_rotation,
                large_arc,
                sweep,
                x,
                y,
                ..
            } => {
                let p = rel(x, y, cur);
                if let Some(s) = arc_segment(cur, rx, ry, x_axis_rotation, large_arc, sweep, p) {
                    sp.segs.push(s);
                }
                cur = p;
            }
            PathSegment::ClosePath { .. } => {
                sp.closed = true;
                cur = start;
            }
        }
        last_cubic = next_cubic;
        last_quad = next_quad;
    }
    if let Some(sp) = cur_sp.take() {
        push_subpath(&mut out, sp);
    }
    (out, error)
}

/// Keeps a subpath unless it is a lone move-to (nothing to fill or stroke). A lone
/// `M x y Z` is kept: round and square caps paint it as a dot.
fn push_subpath(out: &mut Vec<Subpath>, sp: Subpath) {
    if !sp.segs.is_empty() || sp.closed {
        out.push(sp);
    }
}

/// A readable message for a path parse error, with the byte offset into the data.
fn path_error(d: &str, e: &svgtypes::Error) -> PathDataError {
    // svgtypes reports 1-based character positions
    let byte_at = |pos: usize| {
        d.char_indices()
            .nth(pos.saturating_sub(1))
            .map_or(d.len(), |(i, _)| i)
    };
    let (byte, what) = match e {
        svgtypes::Error::UnexpectedEndOfStream => (
            d.len(),
            "the data ends in the middle of a command".to_string(),
        ),
        svgtypes::Error::UnexpectedData(p) => (byte_at(*p), "unexpected character".to_string()),
        svgtypes::Error::InvalidNumber(p) => {
            (byte_at(*p), "invalid or non-finite number".to_string())
        }
        svgtypes::Error::InvalidChar(_, p) => (byte_at(*p), "unexpected character".to_string()),
        svgtypes::Error::InvalidString(_, p) => (byte_at(*p), "unexpected text".to_string()),
        svgtypes::Error::InvalidValue | svgtypes::Error::InvalidIdent => {
            (0, "invalid value".to_string())
        }
    };
    let found = d[byte.min(d.len())..]
        .chars()
        .next()
        .map(|c| format!(" {c:?}"))
        .unwrap_or_default();
    let what = if found.is_empty() {
        what
    } else {
        format!("{what}{found}")
    };
    PathDataError { byte, what }
}

/// sin and cos of an angle in degrees, exact at multiples of 90°.
pub(crate) fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0);
    if r == 0.0 {
        (0.0, 1.0)
    } else if r == 90.0 {
        (1.0, 0.0)
    } else if r == 180.0 {
        (0.0, -1.0)
    } else if r == 270.0 {
        (-1.0, 0.0)
    } else {
        r.to_radians().sin_cos()
    }
}

/// tan of an angle in degrees, exact at multiples of 45°.
pub(crate) fn tan_deg(deg: f64) -> f64 {
    let r = deg.rem_euclid(180.0);
    if r == 0.0 {
        0.0
    } else if r == 45.0 {
        1.0
    } else if r == 135.0 {
        -1.0
    } else {
        r.to_radians().tan()
    }
}

/// The endpoint-to-centre conversion of an SVG elliptical arc (SVG 1.1 F.6.5), with
/// out-of-range radii scaled up (F.6.6). `None` when the end points coincide (the arc is
/// omitted); a line when a radius is zero.
pub(crate) fn arc_segment(
    p1: P2,
    rx: f64,
    ry: f64,
    rot_deg: f64,
    large: bool,
    sweep: bool,
    p2: P2,
) -> Option<Seg> {
    if p1 == p2 {
        return None;
    }
    let (mut rx, mut ry) = (rx.abs(), ry.abs());
    if rx == 0.0 || ry == 0.0 {
        return Some(Seg::Line(p2));
    }
    let (sin, cos) = sin_cos_deg(rot_deg);
    // F.6.5.1: the midpoint-relative end point in the ellipse's axes
    let dx = 0.5 * (p1.x - p2.x);
    let dy = 0.5 * (p1.y - p2.y);
    let x1 = cos * dx + sin * dy;
    let y1 = -sin * dx + cos * dy;
    // F.6.6.2: scale radii up when no ellipse of these radii reaches both points
    let lambda = (x1 / rx).powi(2) + (y1 / ry).powi(2);
    if lambda > 1.0 {
        let s = lambda.sqrt();
        rx *= s;
        ry *= s;
    }
    // F.6.5.2: the centre in the ellipse's axes. The radicand
    // (rx²ry² - rx²y1² - ry²x1²) / (rx²y1² + ry²x1²) is (1 - Λ) / Λ, which neither
    // overflows nor cancels for large radii.
    if lambda < 1e-32 && !large {
        // radii over 1e16 times the chord: the arc is its chord to double precision
        return Some(Seg::Line(p2));
    }
    let mut coef = if lambda >= 1.0 {
        0.0
    } else {
        ((1.0 - lambda) / lambda).sqrt()
    };
    if large == sweep {
        coef = -coef;
    }
    let cx1 = coef * rx * y1 / ry;
    let cy1 = -coef * ry * x1 / rx;
    // F.6.5.3: back to user space
    let center = P2::new(
        cos * cx1 - sin * cy1 + 0.5 * (p1.x + p2.x),
        sin * cx1 + cos * cy1 + 0.5 * (p1.y + p2.y),
    );
    // F.6.5.5-6: start angle and sweep
    let u = P2::new((x1 - cx1) / rx, (y1 - cy1) / ry);
    let v = P2::new((-x1 - cx1) / rx, (-y1 - cy1) / ry);
    let theta1 = u.y.atan2(u.x);
    let mut dtheta = u.cross(v).atan2(u.dot(v));
    if !sweep && dtheta > 0.0 {
        dtheta -= TAU;
    } else if sweep && dtheta < 0.0 {
        dtheta += TAU;
    }
    if dtheta == 0.0 {
        return Some(Seg::Line(p2));
    }
    let arc = EllipticArc {
        center,
        u: P2::new(rx * cos, rx * sin),
        v: P2::new(-ry * sin, ry * cos),
        start: theta1,
        sweep: dtheta,
    };
    Some(Seg::Arc {
        arc,
        to: p2,
        circle: false,
    })
}

/// A rectangle with corner radii (already clamped to half the sides), as one closed
/// subpath starting at the end of the top-left corner (SVG 2 §10.2).
pub(crate) fn rect(x: f64, y: f64, w: f64, h: f64, rx: f64, ry: f64) -> Subpath {
    if rx <= 0.0 || ry <= 0.0 {
        let mut sp = Subpath::new(P2::new(x, y));
        sp.segs
            .extend([P2::new(x + w, y), P2::new(x + w, y + h), P2::new(x, y + h)].map(Seg::Line));
        sp.closed = true;
        return sp;
    }
    // Each corner is a quarter ellipse from `c + u` (angle 0) to `c + v` (angle π/2), so
    // its start point is exact.
    let corner = |c: P2, u: P2, v: P2, to: P2| Seg::Arc {
        arc: EllipticArc {
            center: c,
            u,
            v,
            start: 0.0,
            sweep: PI / 2.0,
        },
        to,
        circle: false,
    };
    let (x0, x1, y0, y1) = (x + rx, x + w - rx, y + ry, y + h - ry);
    let mut sp = Subpath::new(P2::new(x0, y));
    let line = |sp: &mut Subpath, p: P2| {
        if sp.end() != p {
            sp.segs.push(Seg::Line(p));
        }
    };
    line(&mut sp, P2::new(x1, y));
    sp.segs.push(corner(
        P2::new(x1, y0),
        P2::new(0.0, -ry),
        P2::new(rx, 0.0),
        P2::new(x + w, y0),
    ));
    line(&mut sp, P2::new(x + w, y1));
    sp.segs.push(corner(
        P2::new(x1, y1),
        P2::new(rx, 0.0),
        P2::new(0.0, ry),
        P2::new(x1, y + h),
    ));
    line(&mut sp, P2::new(x0, y + h));
    sp.segs.push(corner(
        P2::new(x0, y1),
        P2::new(0.0, ry),
        P2::new(-rx, 0.0),
        P2::new(x, y1),
    ));
    line(&mut sp, P2::new(x, y0));
    sp.segs.push(corner(
        P2::new(x0, y0),
        P2::new(-rx, 0.0),
        P2::new(0.0, -ry),
        P2::new(x0, y),
    ));
    sp.closed = true;
    sp
}

/// A full ellipse with axes along x and y, starting at `(cx + rx, cy)` (SVG 2 §10.4); a
/// circle when `circle` is set (`rx == ry`).
pub(crate) fn ellipse(cx: f64, cy: f64, rx: f64, ry: f64, circle: bool) -> Subpath {
    let start = P2::new(cx + rx, cy);
    let arc = EllipticArc {
        center: P2::new(cx, cy),
        u: P2::new(rx, 0.0),
        v: P2::new(0.0, ry),
        start: 0.0,
        sweep: TAU,
    };
    Subpath {
        start,
        segs: vec![Seg::Arc {
            arc,
            to: start,
            circle,
        }],
        closed: true,
    }
}

/// A polyline or polygon through the points (at least one).
pub(crate) fn polyline(points: &[P2], closed: bool) -> Subpath {
    let mut sp = Subpath::new(points[0]);
    sp.segs.extend(points[1..].iter().map(|&p| Seg::Line(p)));
    sp.closed = closed;
    sp
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on_ellipse(p: P2, c: P2, rx: f64, ry: f64, rot_deg: f64) -> f64 {
        let (s, co) = sin_cos_deg(rot_deg);
        let d = p - c;
        let x = co * d.x + s * d.y;
        let y = -s * d.x + co * d.y;
        (x / rx).powi(2) + (y / ry).powi(2) - 1.0
    }

    #[test]
    fn every_command_relative_and_absolute() {
        let sps = parse_path_data("M10 10 h10 v10 H0 V0 l5 5 L 7 7 c1 1 2 2 3 3 s 1 1 2 2 S 1 1 2 2 q1 1 2 2 t 1 1 T 4 4 Q 1 1 2 2 C 0 0 1 1 2 2 a 5 5 0 0 1 3 3 A 5 5 0 0 1 1 1 z m 1 1 l 1 0")
            .unwrap();
        assert_eq!(sps.len(), 2);
        assert_eq!(sps[0].segs.len(), 16);
        assert!(sps[0].closed);
        // relative move after Z is relative to the subpath start
        assert_eq!(sps[1].start, P2::new(11.0, 11.0));
        // S reflects the previous C's second control point
        match (&sps[0].segs[7], &sps[0].segs[8]) {
            (Seg::Cubic(_, b, p), Seg::Cubic(a, _, _)) => assert_eq!(*a, *p * 2.0 - *b),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn drawing_after_close_restarts_at_the_subpath_start() {
        let sps = parse_path_data("M 10 50 L 10 10 L 50 10 z A 5 5 0 0 1 150 150").unwrap();
        assert_eq!(sps.len(), 2);
        assert_eq!(sps[1].start, P2::new(10.0, 50.0));
        assert!(matches!(sps[1].segs[0], Seg::Arc { .. }));
    }

    #[test]
    fn arc_centre_and_sweep() {
        // half circle from (0,0) to (20,0); sweep flag 1 runs towards increasing angles,
        // through y = -10 (upwards on screen, where y points down)
        let s = arc_segment(
            P2::new(0.0, 0.0),
            10.0,
            10.0,
            0.0,
            false,
            true,
            P2::new(20.0, 0.0),
        )
        .unwrap();
        let Seg::Arc { arc, .. } = s else { panic!() };
        assert!(arc.center.dist(P2::new(10.0, 0.0)) < 1e-14);
        assert!((arc.sweep - PI).abs() < 1e-14);
        let c = Curve::Elliptic(arc);
        assert!(
            c.eval(0.5).dist(P2::new(10.0, -10.0)) < 1e-13,
            "{:?}",
            c.eval(0.5)
        );
        // rotated ellipse, large arc: ends exact, points on the ellipse
        let (p1, p2) = (P2::new(30.0, 40.0), P2::new(150.0, 100.0));
        let s = arc_segment(p1, 40.0, 30.0, 20.0, true, true, p2).unwrap();
        let Seg::Arc { arc, .. } = s else { panic!() };
        let c = Curve::Elliptic(arc);
        assert!(c.start().dist(p1) < 1e-12 && c.end().dist(p2) < 1e-12);
        // radii were scaled up: every point satisfies the scaled ellipse equation
        let scale = arc.u.norm() / 40.0;
        assert!(scale > 1.0);
        for i in 0..=16 {
            let q = c.eval(i as f64 / 16.0);
            assert!(on_ellipse(q, arc.center, 40.0 * scale, 30.0 * scale, 20.0).abs() < 1e-12);
        }
        assert!(arc_segment(p1, 0.0, 5.0, 0.0, false, false, p2) == Some(Seg::Line(p2)));
        // huge radii: the small arc is its chord, the large one a huge exact ellipse
        assert!(arc_segment(p1, 1e300, 1e300, 0.0, false, false, p2) == Some(Seg::Line(p2)));
        let Some(Seg::Arc { arc, .. }) = arc_segment(p1, 1e12, 1e12, 0.0, true, false, p2) else {
            panic!()
        };
        let c = Curve::Elliptic(arc);
        assert!(
            c.start().dist(p1) < 1e-3 && c.end().dist(p2) < 1e-3,
            "{:?} {:?}",
            c.start(),
            c.end()
        );
        assert!((arc.center.dist(p1) / 1e12 - 1.0).abs() < 1e-12);
        assert!(arc_segment(p1, 5.0, 5.0, 0.0, false, false, p1).is_none());
    }

    #[test]
    fn errors_carry_the_byte_offset() {
        let e = parse_path_data("M 100 100 h 25 a 25 25 0 1 7 -25 -25 z").unwrap_err();
        assert_eq!(e.byte, 27, "{e:?}");
        assert!(e.what.contains("'7'"), "{e:?}");
        let e = parse_path_data("M 1 2 L 3").unwrap_err();
        assert_eq!(e.byte, 9, "{e:?}");
        assert!(parse_path_data("L 1 2").is_err());
        assert!(parse_path_data("M 1 2 L 1e999 0").is_err());
    }

    #[test]
    fn collinear_subpaths_enclose_nothing() {
        let sps = parse_path_data(
            "M 30 40 L 100 150 M 0 0 L 1 1 L 2 2 L 0 0 M 0 0 L 1 1 L 1 0 L 0 1 Z M 0 0 Q 1 1 2 0",
        )
        .unwrap();
        let a: Vec<bool> = sps.iter().map(Subpath::encloses_area).collect();
        assert_eq!(
            a,
            [false, false, true, true],
            "a bow tie has zero signed area but encloses two triangles"
        );
    }

    #[test]
    fn rounded_rect_is_exact() {
        let sp = rect(20.0, 20.0, 160.0, 160.0, 20.0, 10.0);
        let cs = sp.curves(&Affine2::IDENTITY, true);
        assert_eq!(cs.len(), 8);
        for w in cs.windows(2) {
            assert!(w[0].end().dist(w[1].start()) < 1e-13);
        }
        assert!(cs[7].end().dist(cs[0].start()) < 1e-13);
        let b = cs
            .iter()
            .fold(qdconvert_geom::BBox::EMPTY, |b, c| b.union(c.bbox()));
        assert!(
            b.min.dist(P2::new(20.0, 20.0)) < 1e-13 && b.max.dist(P2::new(180.0, 180.0)) < 1e-13
        );
    }
}
