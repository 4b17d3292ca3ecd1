//! Planes in 3D, their 2D frames, and the exact projection of OCCT curves into a frame.
//!
//! A [`Frame`] maps the 3D point `p` to `((p - o)·u, (p - o)·v)`. The frame of a plane is
//! chosen canonically, from the plane alone: the normal's largest component is made
//! positive, `u` is the world X axis projected into the plane (world Y when the plane is
//! nearly perpendicular to X), `v = n × u`, and the origin is the world origin projected
//! onto the plane. A plane `z = c` therefore keeps world X and Y as 2D coordinates.
//!
//! Projection keeps curves exact: a line stays a line, a circle parallel to the plane an
//! arc (a tilted one an elliptic arc), an ellipse an elliptic arc, and a B-spline a
//! B-spline with projected poles (an affine map, so rational ones stay exact too).

use super::ffi::{CurveInfo, CurveKind, V3};
use qdconvert_geom::{Curve, EllipticArc, Nurbs, P2};
use std::f64::consts::TAU;

/// 3-vector helpers on `[f64; 3]`.
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// `a / |a|`, or `None` for a zero or non-finite vector.
pub(crate) fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(a);
    (n > 0.0 && n.is_finite()).then(|| scale(a, 1.0 / n))
}
pub(crate) fn arr(v: V3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// A plane with its 2D frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Frame {
    /// Origin of the 2D coordinates (the world origin projected onto the plane).
    pub o: [f64; 3],
    /// 2D x axis.
    pub u: [f64; 3],
    /// 2D y axis.
    pub v: [f64; 3],
    /// Unit normal, largest component positive.
    pub n: [f64; 3],
}

impl Frame {
    /// The canonical frame of the plane through `point` with normal `normal`; `None` when
    /// the normal is zero or not finite.
    pub fn of_plane(point: [f64; 3], normal: [f64; 3]) -> Option<Frame> {
        let mut n = unit(normal)?;
        if !point.iter().all(|c| c.is_finite()) {
            return None;
        }
        let big = (0..3)
            .max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs()))
            .unwrap_or(2);
        if n[big] < 0.0 {
            n = scale(n, -1.0);
        }
        let axis = if n[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let u = unit(sub(axis, scale(n, dot(axis, n))))?;
        let v = cross(n, u);
        let o = scale(n, dot(point, n));
        Some(Frame { o, u, v, n })
    }

    /// The 2D coordinates of a 3D point.
    pub fn point(&self, p: [f64; 3]) -> P2 {
        let d = sub(p, self.o);
        P2::new(dot(d, self.u), dot(d, self.v))
    }
    /// The 2D image of a 3D direction.
    pub fn vector(&self, d: [f64; 3]) -> P2 {
        P2::new(dot(d, self.u), dot(d, self.v))
    }
    /// Signed distance of a point from the plane.
    pub fn offset(&self, p: [f64; 3]) -> f64 {
        dot(sub(p, self.o), self.n)
    }
    /// Whether the plane through `point` with normal `normal` is this one, within `tol`
    /// along the normal over a model of size `size`.
    pub fn same_plane(&self, point: [f64; 3], normal: [f64; 3], tol: f64, size: f64) -> bool {
        let Some(n) = unit(normal) else {
            return false;
        };
        let angle_tol = (tol / size.max(tol)).max(1e-12);
        norm(cross(n, self.n)) <= angle_tol && self.offset(point).abs() <= tol
    }
}

/// A curve projected into a frame, with how far its defining points lie off the plane.
pub(crate) struct Projected {
    /// The exact 2D curve.
    pub curve: Curve,
    /// Largest distance of the curve's defining points (end points, centre and axes, poles)
    /// from the plane.
    pub off_plane: f64,
}

/// Projects an OCCT curve exactly into `frame`. A degenerated edge, or a curve that
/// projects to a point or a segment traced back and forth, is an error with the reason.
pub(crate) fn project(ci: &CurveInfo, frame: &Frame) -> Result<Projected, String> {
    let (first, last) = (ci.first, ci.last);
    let curve_and_off = match ci.kind {
        CurveKind::Line => {
            let (p0, p1) = (arr(ci.p0), arr(ci.p1));
            let (a, b) = (frame.point(p0), frame.point(p1));
            if a == b {
                return Err("the line is perpendicular to the plane (projects to a point)".into());
            }
            let off = frame.offset(p0).abs().max(frame.offset(p1).abs());
            (Curve::line(a, b), off)
        }
        CurveKind::Circle | CurveKind::Ellipse => {
            let sweep = last - first;
            if sweep.is_nan() || sweep <= 0.0 {
                return Err(format!("empty parameter range [{first}, {last}]"));
            }
            if sweep > TAU * (1.0 + 1e-9) {
                return Err(format!("the arc sweeps {sweep} rad, more than one turn"));
            }
            let sweep = sweep.min(TAU);
            let (xd, yd) = (arr(ci.xdir), arr(ci.ydir));
            let c = frame.point(arr(ci.center));
            let (x2, y2) = (frame.vector(xd), frame.vector(yd));
            let tilt = dot(xd, frame.n).abs().max(dot(yd, frame.n).abs());
            let off = frame.offset(arr(ci.center)).abs() + ci.r1.max(ci.r2) * tilt;
            let s = x2.cross(y2);
            if s.abs() < 1e-12 {
                return Err(
                    "the curve's plane is perpendicular to the plane (projects to a segment)"
                        .into(),
                );
            }
            let circular = ci.kind == CurveKind::Circle && tilt <= 1e-12;
            let curve = if circular {
                let a0 = x2.y.atan2(x2.x);
                let sign = s.signum();
                Curve::arc(c, ci.r1, a0 + sign * first, sign * sweep)
            } else {
                Curve::Elliptic(EllipticArc {
                    center: c,
                    u: x2 * ci.r1,
                    v: y2 * ci.r2,
                    start: first,
                    sweep,
                })
            };
            (curve, off)
        }
        CurveKind::BSpline => {
            let poles: Vec<[f64; 3]> = ci
                .poles
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect();
            let off = poles
                .iter()
                .map(|p| frame.offset(*p).abs())
                .fold(0.0, f64::max);
            let n = Nurbs {
                degree: ci.degree as usize,
                knots: ci.knots.clone(),
                ctrl: poles.iter().map(|p| frame.point(*p)).collect(),
                weights: (!ci.weights.is_empty()).then(|| ci.weights.clone()),
            };
            (Curve::Nurbs(n), off)
        }
        CurveKind::Degenerate => return Err("degenerated edge (a point)".into()),
        _ => return Err("unknown curve kind".into()),
    };
    let (curve, off_plane) = curve_and_off;
    curve.validate().map_err(|e| e.to_string())?;
    if matches!(curve, Curve::Nurbs(_)) && curve.bbox().diagonal() == 0.0 {
        return Err("the B-spline projects to a point".into());
    }
    Ok(Projected { curve, off_plane })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(kind: CurveKind) -> CurveInfo {
        CurveInfo {
            kind,
            first: 0.0,
            last: 0.0,
            p0: V3::default(),
            p1: V3::default(),
            center: V3::default(),
            xdir: V3::default(),
            ydir: V3::default(),
            r1: 0.0,
            r2: 0.0,
            degree: 0,
            poles: Vec::new(),
            weights: Vec::new(),
            knots: Vec::new(),
            tolerance: 0.0,
            converted_from: String::new(),
            approx_error: 0.0,
            meta: Default::default(),
        }
    }
    fn v(x: f64, y: f64, z: f64) -> V3 {
        V3 { x, y, z }
    }

    #[test]
    fn canonical_frames() {
        let f = Frame::of_plane([3.0, 4.0, 5.0], [0.0, 0.0, -2.0]).unwrap();
        assert_eq!(f.n, [0.0, 0.0, 1.0]);
        assert_eq!(f.u, [1.0, 0.0, 0.0]);
        assert_eq!(f.v, [0.0, 1.0, 0.0]);
        assert_eq!(f.o, [0.0, 0.0, 5.0]);
        assert_eq!(f.point([3.0, 4.0, 5.0]), P2::new(3.0, 4.0));
        // The XZ plane: u = X, v = n × u = -Z.
        let f = Frame::of_plane([0.0, 2.0, 0.0], [0.0, -1.0, 0.0]).unwrap();
        assert_eq!(f.n, [0.0, 1.0, 0.0]);
        assert_eq!(f.v, [0.0, 0.0, -1.0]);
        // The YZ plane: u = Y.
        let f = Frame::of_plane([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]).unwrap();
        assert_eq!(f.u, [0.0, 1.0, 0.0]);
        assert_eq!(f.v, [0.0, 0.0, 1.0]);
        assert!(Frame::of_plane([0.0; 3], [0.0; 3]).is_none());
        assert!(Frame::of_plane([f64::NAN, 0.0, 0.0], [0.0, 0.0, 1.0]).is_none());
    }

    #[test]
    fn circles_keep_their_sense() {
        let f = Frame::of_plane([0.0; 3], [0.0, 0.0, 1.0]).unwrap();
        let mut c = info(CurveKind::Circle);
        c.center = v(1.0, 2.0, 0.0);
        c.r1 = 2.0;
        c.r2 = 2.0;
        c.first = 0.5;
        c.last = 2.0;
        // Counter-clockwise seen from +Z.
        c.xdir = v(1.0, 0.0, 0.0);
        c.ydir = v(0.0, 1.0, 0.0);
        let ccw = project(&c, &f).unwrap().curve;
        // Clockwise: axis -Z, y = -Y.
        c.ydir = v(0.0, -1.0, 0.0);
        let cw = project(&c, &f).unwrap().curve;
        for (curve, sign) in [(ccw, 1.0), (cw, -1.0)] {
            for t in [0.5, 1.0, 2.0] {
                let p = curve.eval((t - 0.5) / 1.5);
                let want = P2::new(1.0 + 2.0 * f64::cos(t), 2.0 + sign * 2.0 * f64::sin(t));
                assert!(p.dist(want) < 1e-12, "{p:?} vs {want:?}");
            }
            assert!(matches!(curve, Curve::Arc(_)));
        }
    }

    #[test]
    fn tilted_circle_becomes_elliptic_and_perpendicular_line_is_refused() {
        let f = Frame::of_plane([0.0; 3], [0.0, 0.0, 1.0]).unwrap();
        let mut c = info(CurveKind::Circle);
        c.r1 = 1.0;
        c.r2 = 1.0;
        c.last = TAU;
        let s = std::f64::consts::FRAC_1_SQRT_2;
        c.xdir = v(1.0, 0.0, 0.0);
        c.ydir = v(0.0, s, s);
        let p = project(&c, &f).unwrap();
        assert!(matches!(p.curve, Curve::Elliptic(_)));
        assert!((p.off_plane - s).abs() < 1e-12);
        let mut l = info(CurveKind::Line);
        l.p0 = v(1.0, 1.0, 0.0);
        l.p1 = v(1.0, 1.0, 3.0);
        assert!(project(&l, &f).is_err());
        assert!(project(&info(CurveKind::Degenerate), &f).is_err());
    }

    #[test]
    fn bspline_poles_are_projected() {
        let f = Frame::of_plane([0.0, 0.0, 7.0], [0.0, 0.0, 1.0]).unwrap();
        let mut b = info(CurveKind::BSpline);
        b.degree = 2;
        b.poles = vec![0.0, 0.0, 7.0, 1.0, 1.0, 7.0, 2.0, 0.0, 7.0];
        b.knots = vec![0.0, 0.0, 0.0, 3.0, 3.0, 3.0];
        b.weights = vec![1.0, 0.5, 1.0];
        b.first = 0.0;
        b.last = 3.0;
        let p = project(&b, &f).unwrap();
        assert_eq!(p.off_plane, 0.0);
        let Curve::Nurbs(n) = &p.curve else {
            panic!("not a NURBS")
        };
        assert_eq!(n.ctrl[1], P2::new(1.0, 1.0));
        assert_eq!(n.weights.as_deref(), Some(&[1.0, 0.5, 1.0][..]));
        assert_eq!(p.curve.range(), (0.0, 3.0));
    }
}
