//! Cracks below the merge distance (thesis §3.7, Fig. 3.21, and future work 3): two faces
//! drawn to touch but left a hair apart — two squares with a 1e-3 gap — are two faces
//! sharing an edge once the partition's merging sees them, since every node within
//! `d_m = m_t × side` (eq. 2.3) of another goes to it. Merging node by node cannot give the
//! faces a shared *edge* (the crack's two sides stay two curves with an empty strip between
//! them), so the decision is taken on the model: [`crack_width`] finds the pairs of
//! boundary edges of *different* faces, each with the exterior on one side, closer than the
//! merge distance of both their cells, and the pipeline heals the drawing again with the
//! snap tolerance raised to the widest of them, so that their vertices snap and the two
//! edges merge into one shared edge (reported by healing as snaps and merges, and as a
//! warning naming the width).
//!
//! The closing is refused (and said so) when the tolerance it needs is larger than the
//! merge distance of the deepest edge in the model: there a finer cell asks for detail the
//! raised tolerance would erase. A thin strip of material (a trace narrower than d_m) is
//! never closed: its two sides bound the same face.

use super::frame::root_frame;
use super::inherit::{merge_tolerances, Effective};
use super::PartitionOptions;
use crate::heal::index::BoxTree;
use crate::model::{Model, Side};
use crate::sizing::seg_seg2;
use qdconvert_geom::{BBox, P2};
use std::collections::BTreeMap;

/// What [`crack_width`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cracks {
    /// Pairs of edges closer than their merge distance.
    pub pairs: usize,
    /// The widest of those gaps, model units.
    pub width: f64,
    /// The smallest merge distance `m_t × side` over the model's edges: the largest snap
    /// tolerance that erases nothing a cell resolves.
    pub limit: f64,
    /// False when the search stopped at its budget of [`MAX_PIECES`] pieces or
    /// [`MAX_PAIR_TESTS`] pairs: there may be more cracks.
    pub complete: bool,
}

/// Most pairs of pieces the search compares.
pub const MAX_PAIR_TESTS: usize = 50_000_000;

/// Most pieces the boundary is cut into for the search (about 40 bytes each).
pub const MAX_PIECES: usize = 5_000_000;

/// The cracks of `model` under the partition options `opts` (module documentation) no
/// wider than `max_width`, or `None` when a complete search found none.
///
/// The boundary edges are flattened and cut into pieces at most `reach` long (the largest
/// merge distance, or `max_width` when smaller; at least 1/1024 of the root side, at most
/// 2048 pieces per flattened segment), indexed in a box tree; a piece is compared with the
/// earlier pieces whose boxes come within its edge's merge distance of its own. The search
/// stops (and says so: [`Cracks::complete`]) at [`MAX_PIECES`] pieces or
/// [`MAX_PAIR_TESTS`] comparisons.
pub fn crack_width(
    model: &Model,
    opts: &PartitionOptions,
    exterior: bool,
    max_width: f64,
) -> Option<Cracks> {
    let frame = root_frame(&model.bbox(), opts.margin);
    let eff = Effective::of(model, opts, frame.side, exterior);
    let (mt, _) = merge_tolerances(model, &opts.merge);
    let dm: Vec<f64> = (0..model.edges.len())
        .map(|e| mt[e] * frame.side / f64::from(1u32 << eff.edge[e].min(30)))
        .collect();
    let limit = dm.iter().copied().fold(f64::INFINITY, f64::min);
    // boundary edges between one face and the exterior
    let face_of = |e: usize| match model.sides[e] {
        [Side::Face(f), Side::Exterior] | [Side::Exterior, Side::Face(f)] => Some(f),
        _ => None,
    };
    let reach = dm
        .iter()
        .enumerate()
        .filter(|&(e, _)| face_of(e).is_some())
        .map(|(_, &d)| d)
        .fold(0.0f64, f64::max)
        .min(max_width);
    if !(reach > 0.0 && reach.is_finite()) {
        return None;
    }
    let tol = frame.side * 1e-4;
    // pieces no longer than the reach, or than 1/1024 of the root where the reach is
    // smaller: a drawing with one stray point far away (a spike a million times its
    // features) must not be cut into a billion pieces
    let piece_len = reach.max(frame.side / 1024.0);
    let mut pieces: Vec<(u32, P2, P2)> = Vec::new();
    let mut complete = true;
    'edges: for (e, ed) in model.edges.iter().enumerate() {
        if face_of(e).is_none() || dm[e] <= 0.0 {
            continue;
        }
        let pts = model.curves[ed.curve.0 as usize].flatten(ed.t0, ed.t1, tol);
        for w in pts.windows(2) {
            let (a, b) = (w[0].1, w[1].1);
            let n = (a.dist(b) / piece_len).ceil().clamp(1.0, 2048.0) as usize;
            for k in 0..n {
                let (s, t) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                pieces.push((e as u32, a.lerp(b, s), a.lerp(b, t)));
            }
            if pieces.len() > MAX_PIECES {
                complete = false;
                break 'edges;
            }
        }
    }
    // each piece against the earlier pieces whose boxes come within its edge's merge
    // distance of its own
    let index = BoxTree::new(
        pieces
            .iter()
            .enumerate()
            .map(|(i, &(_, a, b))| (BBox::of_points([a, b]), i as u32))
            .collect(),
    );
    let mut best: BTreeMap<(u32, u32), f64> = BTreeMap::new();
    let mut tests = 0usize;
    let mut near = Vec::new();
    'pieces: for (i, &(e, a, b)) in pieces.iter().enumerate() {
        let (ve, fe) = (&model.edges[e as usize], face_of(e as usize));
        let me = dm[e as usize].min(max_width);
        index.query(BBox::of_points([a, b]).inflate(me), &mut near);
        for &j in near.iter().take_while(|&&j| (j as usize) < i) {
            tests += 1;
            let (f, c, d) = pieces[j as usize];
            let vf = &model.edges[f as usize];
            if f == e
                || face_of(f as usize) == fe
                || ve.start == vf.start
                || ve.start == vf.end
                || ve.end == vf.start
                || ve.end == vf.end
            {
                continue;
            }
            let d2 = seg_seg2(a, b, c, d);
            let m = me.min(dm[f as usize]);
            if d2 <= m * m {
                let k = (e.min(f), e.max(f));
                let g = d2.sqrt();
                best.entry(k).and_modify(|x| *x = x.min(g)).or_insert(g);
            }
        }
        if tests > MAX_PAIR_TESTS {
            complete = false;
            break 'pieces;
        }
    }
    if best.is_empty() && complete {
        return None;
    }
    Some(Cracks {
        pairs: best.len(),
        width: best.values().copied().fold(0.0, f64::max),
        limit,
        complete,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelBuilder;

    fn opts(depth: u8) -> PartitionOptions {
        PartitionOptions {
            default_face_mcp: Some(crate::model::Mcp::Depth(depth)),
            ..Default::default()
        }
    }

    #[test]
    fn two_faces_a_hair_apart_are_a_crack_a_slot_in_one_face_is_not() {
        let mut b = ModelBuilder::new();
        let sq = |b: &mut ModelBuilder, x: f64| {
            b.polygon(&[
                P2::new(x, 0.0),
                P2::new(x + 1.0, 0.0),
                P2::new(x + 1.0, 1.0),
                P2::new(x, 1.0),
            ])
            .0
        };
        let l = sq(&mut b, 0.0);
        b.face(l, vec![]);
        let r = sq(&mut b, 1.001);
        b.face(r, vec![]);
        let m = b.build().unwrap();
        let c = crack_width(&m, &opts(4), false, f64::INFINITY).expect("a crack");
        assert!((c.width - 1e-3).abs() < 1e-12, "{c:?}");
        // finer cells: the crack is wider than their merge distance
        assert_eq!(crack_width(&m, &opts(10), false, f64::INFINITY), None);

        // a U of one face whose arms are 1e-3 apart: a slot, not a crack
        let mut b = ModelBuilder::new();
        let (u, _) = b.polygon(&[
            P2::new(0.0, 0.0),
            P2::new(2.001, 0.0),
            P2::new(2.001, 1.0),
            P2::new(1.001, 1.0),
            P2::new(1.001, 0.5),
            P2::new(1.0, 0.5),
            P2::new(1.0, 1.0),
            P2::new(0.0, 1.0),
        ]);
        b.face(u, vec![]);
        let m = b.build().unwrap();
        assert_eq!(crack_width(&m, &opts(4), false, f64::INFINITY), None);
    }
}
