//! The unit frame of the root cell: the map from model coordinates, cell sides by depth,
//! and the lattice snap of model vertices.

use qdconvert_geom::{Affine2, BBox, P2};

/// The unit frame: model point `p` maps to `(p - origin) / side`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Lower-left corner of the root cell, model units.
    pub origin: P2,
    /// Side of the root cell, model units.
    pub side: f64,
}

impl Frame {
    /// Model → unit frame.
    pub fn to_unit(&self) -> Affine2 {
        let s = 1.0 / self.side;
        Affine2::scale(s, s).then_after(&Affine2::translate(-self.origin.x, -self.origin.y))
    }
    /// Unit frame → model coordinates.
    #[inline]
    pub fn to_model(&self, p: P2) -> P2 {
        P2::new(
            self.origin.x + p.x * self.side,
            self.origin.y + p.y * self.side,
        )
    }
}

/// Side of a cell at `depth` in the unit frame.
#[inline]
pub(crate) fn cell_side(depth: u8) -> f64 {
    1.0 / (1u64 << depth) as f64
}

pub(crate) fn clamp_unit(p: P2) -> P2 {
    P2::new(p.x.clamp(0.0, 1.0), p.y.clamp(0.0, 1.0))
}

/// How far (unit frame) a model vertex may lie from a lattice line and be put on it:
/// 2^-40, 9.1e-13 of the root side — rounding in the source file and in the mapping (in
/// `step/gmsh_t20_data.step` a vertex at x = -5.9e-14 meant as 0 sits 8e-14 of the root
/// side beside the root's bisector, whose centre is 2.4e-12 off 0 because Open CASCADE's
/// box is not quite symmetric), far below any tolerance a drawing means.
pub(crate) const LATTICE_SNAP: f64 = 1.0 / (1u64 << 40) as f64;

/// A unit-frame position with each coordinate that lies within [`LATTICE_SNAP`] of a grid
/// line of the `2^max_depth` lattice put exactly on it. Otherwise a vertex a hair beside a
/// bisector makes a curve ending there cross the bisector just before its end: a crossing
/// node a hair from the vertex, and a sliver (or, an ulp away, a pair no depth separates).
/// On the line, the vertex is the crossing (ends on a cell side are compared exactly, and
/// roots within [`LATTICE_SNAP`] of such an end are that end).
pub(crate) fn snap_to_lattice(p: P2, max_depth: u8) -> P2 {
    let n = (1u64 << max_depth) as f64;
    let snap = |x: f64| {
        let g = (x * n).round() / n;
        if (x - g).abs() <= LATTICE_SNAP {
            g
        } else {
            x
        }
    };
    P2::new(snap(p.x), snap(p.y))
}

/// True when `p` lies on the closed segment `ab` (exactly).
pub(crate) fn on_segment(a: P2, b: P2, p: P2) -> bool {
    crate::predicates::orient(a, b, p) == 0.0
        && p.x >= a.x.min(b.x)
        && p.x <= a.x.max(b.x)
        && p.y >= a.y.min(b.y)
        && p.y <= a.y.max(b.y)
}

/// The root cell: a square centred on the model's box, its side the larger extent plus
/// the margin on each side.
pub(crate) fn root_frame(bb: &BBox, margin: f64) -> Frame {
    let size = bb.size();
    let mut side = size.x.max(size.y);
    if !(side > 0.0) {
        side = bb.min.x.abs().max(bb.min.y.abs()).max(1.0);
    }
    side *= 1.0 + 2.0 * margin;
    let c = bb.center();
    Frame {
        origin: P2::new(c.x - 0.5 * side, c.y - 0.5 * side),
        side,
    }
}
