//! What a mesh can be trusted for: the quality certificate of its leaves (thesis §2.1.4,
//! Condition 2.1.1 and eq. 2.4) and its geometric error against the exact curves (§3.4,
//! eq. 3.2 and Table 3.1, generalised from the circle to any model).
//!
//! # Certificate
//!
//! A leaf with geometry is *certified* when it meets Condition 2.1.1, extended as
//! measurement requires: at most two boundary nodes (crossings, model vertices, nodes a
//! lattice node merged with) on its perimeter and at most one on each side, none inside
//! it, no hanging midpoint on a side holding a boundary node (a one-chord leaf with a
//! hanging midpoint falls to Q = 0.054 at m_t = 0.1, below the bound), and no boundary
//! node on a side closer than `d_m` to the side's ends (a corner merges once; a second
//! crossing near it stays, which Fig. 2.21 does not cover). With the thesis's
//! snap merging, no triangle of a certified leaf is below
//! `q_t = m_t(1 − m_t)√3 / (2m_t² − m_t + 1)` (eq. 2.4); with warp merging and the quality
//! refinement the figures are measured, not proven. Either way the certificate reports
//! the certified share of leaves, q_t, the smallest Q in certified and in other leaves, and
//! the worst places, so a user sees where the mesh is weakest.
//!
//! # Geometric error
//!
//! For every piece of a model edge in a leaf, the region between its chord (the mesh's
//! line element) and the exact curve over the piece's parameter interval, sampled at
//! [`SAMPLES`] points: its area, summed over the model and divided by the meshed area (the
//! thesis's eq. 3.2 is this for a circle), and the largest distance from a curve sample to
//! its chord (the one-sided Hausdorff distance from the model's edges to the mesh's).

use crate::quadtree::{key_kind, KeyKind, NodeKind, Tree};
use crate::triangulate::CellMesh;
use qdconvert_geom::P2;
use serde::{Deserialize, Serialize};

/// Curve samples per piece for the geometric error.
pub const SAMPLES: usize = 16;

/// A weak place of the mesh.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WeakPlace {
    /// Model coordinates of the leaf's centre.
    pub x: f64,
    /// Model coordinates.
    pub y: f64,
    /// Smallest Q in the leaf.
    pub q_min: f64,
    /// Why the leaf is not certified (empty when it is, but below q_t).
    pub why: String,
}

/// The quality certificate (module doc).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// Merge tolerance the bound is for (0 without merging).
    pub m_t: f64,
    /// The bound q_t of eq. 2.4 for m_t (0 without merging).
    pub q_t: f64,
    /// Leaves with geometry (boundary nodes or chords).
    pub leaves: usize,
    /// Of those, the ones meeting the (extended) Condition 2.1.1.
    pub certified: usize,
    /// Smallest Q of the triangles in certified leaves (1 when there are none).
    pub q_min_certified: f64,
    /// Smallest Q of the triangles in the other leaves with geometry (1 when none).
    pub q_min_other: f64,
    /// The worst leaves (smallest Q first), at most 5.
    pub worst: Vec<WeakPlace>,
}

/// Geometric error of the mesh boundary against the exact curves (module doc).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GeometricError {
    /// Area between the line elements and the curves, model units².
    pub area: f64,
    /// That over the meshed area.
    pub relative_area: f64,
    /// Largest distance from the curves to their line elements, model units.
    pub hausdorff: f64,
    /// That over the model's larger extent.
    pub relative_hausdorff: f64,
}

/// The certificate of the leaves of `tree` triangulated as `meshes` (by leaf position),
/// over the triangles that are `kept` in the output.
pub(crate) fn certificate(
    tree: &Tree,
    meshes: &[Option<CellMesh>],
    m_t: f64,
    kept: &(dyn Fn(crate::quadtree::Label) -> bool + Sync),
) -> Certificate {
    let q_t = if m_t > 0.0 {
        crate::quality::merge_cutoff(m_t)
    } else {
        0.0
    };
    let mut cert = Certificate {
        m_t,
        q_t,
        q_min_certified: 1.0,
        q_min_other: 1.0,
        ..Certificate::default()
    };
    use rayon::prelude::*;
    // each leaf with geometry on its own (in parallel), then summed in leaf order
    let per_leaf: Vec<Option<(Why, f64, P2)>> = meshes
        .par_iter()
        .enumerate()
        .map_init(Vec::new, |perim, (p, m)| {
            let m = m.as_ref()?;
            leaf_certificate(tree, tree.leaf_order[p], m, m_t, kept, perim)
        })
        .collect();
    // (q, x, y, why) of the leaves not certified or below q_t
    let mut places: Vec<(f64, f64, f64, Why)> = Vec::new();
    for (why, q, centre) in per_leaf.into_iter().flatten() {
        cert.leaves += 1;
        if why == Why::Certified {
            cert.certified += 1;
            cert.q_min_certified = cert.q_min_certified.min(q);
        } else {
            cert.q_min_other = cert.q_min_other.min(q);
        }
        if why != Why::Certified || q < q_t {
            let at = tree.frame.to_model(centre);
            places.push((q, at.x, at.y, why));
        }
    }
    places.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    places.truncate(5);
    cert.worst = places
        .into_iter()
        .map(|(q_min, x, y, why)| WeakPlace {
            x,
            y,
            q_min,
            why: why.to_string(),
        })
        .collect();
    cert
}

/// Why a leaf is not certified (module doc, "Certificate").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Why {
    /// It is.
    Certified,
    /// More than two boundary nodes on the perimeter (their number).
    Many(usize),
    /// Two boundary nodes on one side.
    TwoOnOneSide,
    /// A model vertex inside.
    VertexInside,
    /// A hanging midpoint on a side of a leaf with a boundary node.
    HangingMidpoint,
    /// A boundary node within the merge distance of a corner.
    NearCorner,
}

impl std::fmt::Display for Why {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Why::Certified => Ok(()),
            Why::Many(n) => write!(f, "{n} boundary nodes on the perimeter"),
            Why::TwoOnOneSide => f.write_str("two boundary nodes on one side"),
            Why::VertexInside => f.write_str("a model vertex inside"),
            Why::HangingMidpoint => f.write_str("a hanging midpoint"),
            Why::NearCorner => f.write_str("a boundary node within the merge distance of a corner"),
        }
    }
}

/// The certificate of leaf `c` triangulated as `m`: why it is not certified (or that it
/// is), its smallest Q over the kept triangles and its centre (unit frame); `None` for a
/// leaf without geometry or without kept triangles. `perim` is scratch space.
fn leaf_certificate(
    tree: &Tree,
    c: u32,
    m: &CellMesh,
    m_t: f64,
    kept: &(dyn Fn(crate::quadtree::Label) -> bool + Sync),
    perim: &mut Vec<crate::quadtree::Slot>,
) -> Option<(Why, f64, P2)> {
    perim.clear();
    tree.perimeter_slots(c, perim);
    let perim = &*perim;
    let boundary: Vec<usize> = (0..perim.len())
        .filter(|&i| matches!(key_kind(perim[i].key), KeyKind::Special(n) if !matches!(tree.kinds[n as usize], NodeKind::Side)))
        .collect();
    let interior = tree.interior_nodes(c);
    if boundary.is_empty() && interior.is_empty() && tree.chords(c).is_empty() {
        return None;
    }
    if !m.labels.iter().any(|&l| kept(l)) {
        return None;
    }
    let bb = tree.cell_box(c);
    // boundary nodes per side: the grid line of the side each one is on (or starts)
    let mut per_side: Vec<((u8, u64), usize)> = Vec::new();
    for &i in &boundary {
        let side = (perim[i].axis, perim[i].line.to_bits());
        match per_side.iter_mut().find(|e| e.0 == side) {
            Some(e) => e.1 += 1,
            None => per_side.push((side, 1)),
        }
    }
    let mids = perim
        .iter()
        .filter(|s| matches!(key_kind(s.key), KeyKind::Corner(..)) && !is_corner(&bb, s.pos))
        .count();
    // a boundary node on a side (not at a corner) closer than d_m to the side's ends:
    // its merge did not happen (the corner took another node), so Fig. 2.21's cases do
    // not cover the leaf
    let side = bb.size().x;
    let near_corner = m_t > 0.0
        && boundary.iter().any(|&i| {
            let s = &perim[i];
            let (lo, hi) = if s.axis == 0 {
                (bb.min.y, bb.max.y)
            } else {
                (bb.min.x, bb.max.x)
            };
            !is_corner(&bb, s.pos) && (s.along - lo).min(hi - s.along) < m_t * side
        });
    let why = if boundary.len() > 2 {
        Why::Many(boundary.len())
    } else if per_side.iter().any(|e| e.1 > 1) {
        Why::TwoOnOneSide
    } else if !interior.is_empty() {
        Why::VertexInside
    } else if mids > 0 && !boundary.is_empty() {
        Why::HangingMidpoint
    } else if near_corner {
        Why::NearCorner
    } else {
        Why::Certified
    };
    let q = m
        .tris
        .iter()
        .zip(&m.labels)
        .filter(|(_, &l)| kept(l))
        .map(|(t, _)| {
            let [a, b, cc] = t.map(|k| crate::triangulate::key_pos_in(tree, m, k));
            crate::quality::quality(a, b, cc)
        })
        .fold(1.0f64, f64::min);
    Some((why, q, bb.center()))
}

/// True when `p` is a corner of the box.
fn is_corner(bb: &qdconvert_geom::BBox, p: P2) -> bool {
    (p.x == bb.min.x || p.x == bb.max.x) && (p.y == bb.min.y || p.y == bb.max.y)
}

/// The geometric error of the pieces of `tree` (module doc); `meshed_area` in model
/// units².
pub(crate) fn geometric_error(tree: &Tree, meshed_area: f64) -> GeometricError {
    use rayon::prelude::*;
    // the distinct pieces (a piece along a side is held by both leaves), in the order of
    // their first appearance in the leaf order, so the sums below add in a fixed order
    let mut all: Vec<((u32, u32, u32), usize, &crate::quadtree::Piece)> = Vec::new();
    for &c in &tree.leaf_order {
        if let Some(ct) = &tree.cells[c as usize].content {
            for pc in &ct.pieces {
                all.push(((pc.edge, pc.a, pc.b), all.len(), pc));
            }
        }
    }
    all.sort_unstable_by_key(|e| (e.0, e.1));
    all.dedup_by_key(|e| e.0);
    all.sort_unstable_by_key(|e| e.1);
    let per_piece: Vec<(f64, f64)> = all
        .par_iter()
        .map(|&(_, _, pc)| {
            let curve = &tree.curves[tree.edge_curve[pc.edge as usize] as usize];
            let (a, b) = (tree.nodes[pc.a as usize], tree.nodes[pc.b as usize]);
            // the polygon chord a → b, then the curve back from tb to ta
            let mut poly = Vec::with_capacity(SAMPLES + 1);
            poly.extend([a, b]);
            let mut haus = 0.0f64;
            for k in (1..SAMPLES).rev() {
                let t = pc.ta + (pc.tb - pc.ta) * k as f64 / SAMPLES as f64;
                let q = curve.eval(t);
                haus = haus.max(crate::geometry::dist_to_segment(q, a, b));
                poly.push(q);
            }
            (crate::geometry::polygon_area2(&poly).abs() * 0.5, haus)
        })
        .collect();
    let (mut area, mut haus) = (0.0f64, 0.0f64);
    for (a, h) in per_piece {
        area += a;
        haus = haus.max(h);
    }
    let s = tree.frame.side;
    let area = area * s * s;
    GeometricError {
        area,
        relative_area: if meshed_area > 0.0 {
            area / meshed_area
        } else {
            0.0
        },
        hausdorff: haus * s,
        relative_hausdorff: haus,
    }
}
