//! Object coordinate systems and 3D placements.
//!
//! DXF stores planar entities (ARC, CIRCLE, LWPOLYLINE, 2D POLYLINE, HATCH, SOLID, TRACE,
//! INSERT) in their object coordinate system (OCS), fixed by the extrusion normal through
//! the *arbitrary axis algorithm* of the DXF reference: with `N` the unit normal, the OCS x
//! axis is `Wy × N` when `|Nx| < 1/64` and `|Ny| < 1/64`, else `Wz × N`, and the y axis is
//! `N × Ax`. Block placements (INSERT) compose on top of that. [`Affine3`] carries such a
//! placement from an entity's own coordinates to world coordinates; [`Affine3::plane_map`]
//! reduces it to the exact 2D map of the entity's plane when that plane is parallel to the
//! world XY plane, and reports it as 3D otherwise.

use qdconvert_geom::Affine2;

/// A 3D vector or point.
pub(crate) type V3 = [f64; 3];

/// Relative tolerance for "parallel to the XY plane" and "constant Z": a plane vector may
/// lean out of the plane by this fraction of its length, and the Z values of a curve's
/// points may differ by this fraction of the largest coordinate involved.
pub(crate) const PLANAR_TOL: f64 = 1e-9;

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn unit(a: V3) -> Option<V3> {
    let n = norm(a);
    if n > 0.0 && n.is_finite() {
        Some([a[0] / n, a[1] / n, a[2] / n])
    } else {
        None
    }
}

/// An affine map of 3D space: `p ↦ L p + t`, the linear part `L` stored by columns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Affine3 {
    /// Columns of the linear part: the images of the unit x, y and z vectors.
    pub cols: [V3; 3],
    /// Translation: the image of the origin.
    pub t: V3,
}

impl Affine3 {
    /// The identity.
    pub const IDENTITY: Affine3 = Affine3 {
        cols: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    /// Uniform scaling about the origin (unit conversion).
    pub fn scale(s: f64) -> Affine3 {
        Affine3 {
            cols: [[s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]],
            t: [0.0; 3],
        }
    }

    /// Scaling by `(sx, sy, sz)` about the origin.
    pub fn scale3(sx: f64, sy: f64, sz: f64) -> Affine3 {
        Affine3 {
            cols: [[sx, 0.0, 0.0], [0.0, sy, 0.0], [0.0, 0.0, sz]],
            t: [0.0; 3],
        }
    }

    /// Translation by `v`.
    pub fn translate(v: V3) -> Affine3 {
        Affine3 {
            t: v,
            ..Affine3::IDENTITY
        }
    }

    /// Rotation about the z axis by `angle` radians.
    pub fn rotate_z(angle: f64) -> Affine3 {
        let (s, c) = angle.sin_cos();
        Affine3 {
            cols: [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]],
            t: [0.0; 3],
        }
    }

    /// The OCS → WCS rotation of an extrusion normal (arbitrary axis algorithm). `None` for
    /// a zero or non-finite normal.
    pub fn ocs(normal: V3) -> Option<Affine3> {
        let n = unit(normal)?;
        // The exact ±Z normals give the exact axes (x, y) and (-x, y).
        if n[0] == 0.0 && n[1] == 0.0 {
            let s = n[2].signum();
            return Some(Affine3 {
                cols: [[s, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, s]],
                t: [0.0; 3],
            });
        }
        const LIMIT: f64 = 1.0 / 64.0;
        let ax = if n[0].abs() < LIMIT && n[1].abs() < LIMIT {
            cross([0.0, 1.0, 0.0], n)
        } else {
            cross([0.0, 0.0, 1.0], n)
        };
        let ax = unit(ax)?;
        let ay = unit(cross(n, ax))?;
        Some(Affine3 {
            cols: [ax, ay, n],
            t: [0.0; 3],
        })
    }

    /// Image of a point.
    pub fn apply(&self, p: V3) -> V3 {
        let v = self.apply_vec(p);
        [v[0] + self.t[0], v[1] + self.t[1], v[2] + self.t[2]]
    }

    /// Image of a vector (the linear part only).
    pub fn apply_vec(&self, v: V3) -> V3 {
        let [a, b, c] = self.cols;
        [
            a[0] * v[0] + b[0] * v[1] + c[0] * v[2],
            a[1] * v[0] + b[1] * v[1] + c[1] * v[2],
            a[2] * v[0] + b[2] * v[1] + c[2] * v[2],
        ]
    }

    /// `self ∘ inner`: first `inner`, then `self`.
    pub fn after(&self, inner: &Affine3) -> Affine3 {
        Affine3 {
            cols: [
                self.apply_vec(inner.cols[0]),
                self.apply_vec(inner.cols[1]),
                self.apply_vec(inner.cols[2]),
            ],
            t: self.apply(inner.t),
        }
    }

    /// True when every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.cols
            .iter()
            .flatten()
            .chain(self.t.iter())
            .all(|v| v.is_finite())
    }

    /// The 2D map of the plane `z = elevation` of this placement's source coordinates, when
    /// that plane lies parallel to the world XY plane: `(x, y) ↦` the world XY of
    /// `self(x, y, elevation)`, together with the world Z of the plane. `None` when the plane
    /// is tilted (a 3D entity) or degenerate.
    pub fn plane_map(&self, elevation: f64) -> Option<(Affine2, f64)> {
        let [ex, ey, _] = self.cols;
        let o = self.apply([0.0, 0.0, elevation]);
        let (lx, ly) = (norm(ex), norm(ey));
        if !(lx > 0.0 && ly > 0.0 && self.is_finite() && o.iter().all(|v| v.is_finite())) {
            return None;
        }
        if ex[2].abs() > PLANAR_TOL * lx || ey[2].abs() > PLANAR_TOL * ly {
            return None;
        }
        let m = Affine2 {
            m: [ex[0], ey[0], o[0], ex[1], ey[1], o[1]],
        };
        let det = m.det();
        if det.is_nan() || det.abs() <= PLANAR_TOL * lx * ly {
            return None;
        }
        Some((m, o[2]))
    }
}

/// Whether the Z values of `pts` agree within [`PLANAR_TOL`] of the largest coordinate
/// magnitude and the XY extent; returns the common Z (their mean) when they do.
pub(crate) fn constant_z(pts: &[V3]) -> Option<f64> {
    let first = pts.first()?;
    let (mut zmin, mut zmax) = (first[2], first[2]);
    let mut scale: f64 = 0.0;
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (first[0], first[0], first[1], first[1]);
    let mut sum = 0.0;
    for p in pts {
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        zmin = zmin.min(p[2]);
        zmax = zmax.max(p[2]);
        xmin = xmin.min(p[0]);
        xmax = xmax.max(p[0]);
        ymin = ymin.min(p[1]);
        ymax = ymax.max(p[1]);
        scale = scale.max(p[0].abs()).max(p[1].abs()).max(p[2].abs());
        sum += p[2];
    }
    scale = scale.max(xmax - xmin).max(ymax - ymin);
    if zmax - zmin <= PLANAR_TOL * scale {
        Some(sum / pts.len() as f64)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: V3, b: V3) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12)
    }

    #[test]
    fn arbitrary_axis_of_z_and_minus_z() {
        let up = Affine3::ocs([0.0, 0.0, 1.0]).unwrap();
        assert_eq!(up, Affine3::IDENTITY);
        let down = Affine3::ocs([0.0, 0.0, -2.0]).unwrap();
        // Wy × (-Z) = (-1, 0, 0); (-Z) × (-1, 0, 0) = (0, 1, 0): a mirror in x.
        assert!(close(down.cols[0], [-1.0, 0.0, 0.0]));
        assert!(close(down.cols[1], [0.0, 1.0, 0.0]));
        let (m, z) = down.plane_map(3.0).unwrap();
        assert_eq!(m.m, [-1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        assert_eq!(z, -3.0);
        assert!(m.det() < 0.0);
    }

    #[test]
    fn tilted_normal_is_3d() {
        let x = Affine3::ocs([1.0, 0.0, 0.0]).unwrap();
        // Wz × X = Y; X × Y = Z: the OCS plane is the world YZ plane.
        assert!(close(x.cols[0], [0.0, 1.0, 0.0]));
        assert!(close(x.cols[1], [0.0, 0.0, 1.0]));
        assert!(x.plane_map(0.0).is_none());
        assert!(Affine3::ocs([0.0, 0.0, 0.0]).is_none());
        // A normal within the 1/64 cone uses Wy × N and stays orthonormal.
        let n = Affine3::ocs([0.01, 0.0, 1.0]).unwrap();
        let d = |a: V3, b: V3| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        assert!(d(n.cols[0], n.cols[1]).abs() < 1e-15 && (norm(n.cols[0]) - 1.0).abs() < 1e-15);
        assert!(n.plane_map(0.0).is_none());
    }

    #[test]
    fn composition_and_constant_z() {
        let a = Affine3::translate([1.0, 2.0, 3.0])
            .after(&Affine3::rotate_z(std::f64::consts::FRAC_PI_2));
        assert!(close(a.apply([1.0, 0.0, 0.0]), [1.0, 3.0, 3.0]));
        assert_eq!(constant_z(&[[0.0, 0.0, 5.0], [10.0, 0.0, 5.0]]), Some(5.0));
        assert_eq!(constant_z(&[[0.0, 0.0, 0.0], [10.0, 0.0, 1e-3]]), None);
    }
}
