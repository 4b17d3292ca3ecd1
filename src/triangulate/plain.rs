//! Refinement of plain leaves, remembered: a leaf with no chord and no interior node (a
//! cell inside one region) is refined in its own frame, its lower-left corner the origin,
//! and the outcome is kept for the next leaf whose perimeter is the same (thesis §2.1.2.2:
//! the Delaunay refinement of the cells, [`super::refine`]).
//!
//! Under an area bound most leaves are such cells, and most of them are alike: equal
//! sides, split at the same places (the sides are halved to the bound's length, and a
//! split asked for by a leaf is made for both leaves sharing the side). What the
//! refinement of a plain leaf does depends only on the positions of its perimeter nodes
//! relative to its corner, its side, the angle bound and its area bound: those, as exact
//! bits, are the key. The positions are dyadic (grid lines and halvings), so the relative
//! ones are exact, and two leaves with the same key have the same unrefined triangulation.
//!
//! Guarantee: the outcome of a plain leaf is a function of its key alone, computed in the
//! leaf's frame, whether it was remembered or not, so the mesh is the same for any number
//! of threads and any order of the leaves (each thread keeps its own memory, of at most
//! [`REMEMBERED`] words). The Steiner points are moved back to the unit frame by adding
//! the corner; the triangles' topology is that of the leaf's frame.

use super::refine::{to_refine, Leaf, LeafRefinement, Split};
use super::{CellMesh, TriangulateError};
use crate::quadtree::{local_key, FastMap, Label, Slot, Tree};
use crate::quality::min_angle;
use qdconvert_geom::P2;
use std::cell::RefCell;
use std::rc::Rc;

/// What each thread remembers, in words (a key's, a Steiner point's and a triangle's
/// count one each; some 16 bytes a word): past this it forgets everything and starts
/// again.
pub const REMEMBERED: usize = 1 << 20;

/// The outcome of refining a plain leaf, in its own frame.
struct Outcome {
    /// The refined mesh (`None`: the unrefined one stands): Steiner points relative to the
    /// corner, and triangles by point (perimeter nodes, then Steiner points), every one of
    /// them in the leaf's region (its label is not part of the key).
    mesh: Option<(Vec<P2>, Vec<[u32; 3]>)>,
    /// The perimeter edges (by their first node) asked to be split, in order.
    splits: Vec<u32>,
    /// What the refinement did.
    stats: LeafRefinement,
}

/// In tests, leaves are refined without the memory (the outcome must be the same).
#[cfg(test)]
static FORGET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Outcomes by key, and the words they take.
type Memory = (FastMap<Vec<u64>, Rc<Outcome>>, usize);

thread_local! {
    static MEMORY: RefCell<Memory> = RefCell::new((FastMap::default(), 0));
}

/// Refines plain leaf `c` at position `pos` (no chords, no interior nodes, its label
/// `label` kept), whose unrefined mesh is `base` and perimeter `slots` (module doc).
#[allow(clippy::too_many_arguments)]
pub(crate) fn refine(
    tree: &Tree,
    pos: u32,
    c: u32,
    base: CellMesh,
    theta: f64,
    amax: f64,
    slots: &[Slot],
    label: Label,
    kept: &(dyn Fn(Label) -> bool + Sync),
) -> Result<(CellMesh, Vec<Split>, LeafRefinement), TriangulateError> {
    let bb = tree.cell_box(c);
    let origin = bb.min;
    let mut key: Vec<u64> = Vec::with_capacity(4 + 2 * slots.len());
    key.extend([
        theta.to_bits(),
        amax.to_bits(),
        bb.size().x.to_bits(),
        slots.len() as u64,
    ]);
    for s in slots {
        let q = s.pos - origin;
        key.extend([q.x.to_bits(), q.y.to_bits()]);
    }
    #[cfg(test)]
    if FORGET.load(std::sync::atomic::Ordering::Relaxed) {
        MEMORY.with(|m| *m.borrow_mut() = (FastMap::default(), 0));
    }
    let known = MEMORY.with(|m| m.borrow().0.get(&key).cloned());
    let leaf = Leaf {
        tree,
        c,
        origin,
        slots,
        chords: &[],
        interior: &[],
        label,
        theta,
        amax,
    };
    // with debug assertions, every remembered outcome is checked against a fresh one
    #[cfg(debug_assertions)]
    if let Some(o) = &known {
        let fresh = outcome_of(&leaf, &base, kept)?;
        debug_assert!(
            fresh.mesh == o.mesh && fresh.splits == o.splits && fresh.stats == o.stats,
            "plain leaf {c}: the remembered outcome is not the leaf's"
        );
    }
    let outcome = match known {
        Some(o) => o,
        None => {
            let o = Rc::new(outcome_of(&leaf, &base, kept)?);
            let words = key.len() + o.mesh.as_ref().map_or(0, |m| m.0.len() + m.1.len());
            MEMORY.with(|m| {
                let mut m = m.borrow_mut();
                if m.1 + words > REMEMBERED {
                    *m = (FastMap::default(), 0);
                }
                m.1 += words;
                m.0.insert(key, o.clone());
            });
            o
        }
    };
    let n = slots.len();
    let splits = outcome
        .splits
        .iter()
        .map(|&i| {
            let (i, j) = (i as usize, (i as usize + 1) % n);
            let s = &slots[i];
            Split::Side {
                axis: s.axis,
                line: s.line,
                along: [s.along, s.next_along],
                ends: [s.key, slots[j].key],
                pos: [s.pos, slots[j].pos],
            }
        })
        .collect();
    let Some((steiner, tris)) = &outcome.mesh else {
        return Ok((base, splits, outcome.stats));
    };
    let name = |i: u32| {
        if (i as usize) < n {
            slots[i as usize].key
        } else {
            local_key(pos, i - n as u32)
        }
    };
    let mesh = CellMesh {
        extra: steiner.iter().map(|&q| q + origin).collect(),
        tris: tris.iter().map(|t| t.map(name)).collect(),
        labels: vec![label; tris.len()],
    };
    Ok((mesh, splits, outcome.stats))
}

/// The outcome of plain leaf `leaf` (its origin its corner) from its unrefined mesh
/// `base`, all in the leaf's frame.
fn outcome_of(
    leaf: &Leaf<'_>,
    base: &CellMesh,
    kept: &(dyn Fn(Label) -> bool + Sync),
) -> Result<Outcome, TriangulateError> {
    let (bad, below) = to_refine(leaf.tree, base, leaf.origin, leaf.theta, leaf.amax, kept);
    if !bad {
        return Ok(Outcome {
            mesh: None,
            splits: Vec::new(),
            stats: LeafRefinement {
                below,
                ..LeafRefinement::default()
            },
        });
    }
    let (refined, splits, mut stats) = leaf.refine(base, kept)?;
    stats.below = below;
    let n = leaf.slots.len();
    let splits = splits
        .iter()
        .map(|s| match s {
            Split::Side { ends, .. } => (0..n)
                .find(|&i| leaf.slots[i].key == ends[0] && leaf.slots[(i + 1) % n].key == ends[1])
                .map(|i| i as u32),
            Split::Chord { .. } => None,
        })
        .collect::<Option<Vec<u32>>>()
        .ok_or_else(|| {
            super::cell_error(
                leaf.tree,
                leaf.c,
                "a split of a plain cell is not one of its sides",
            )
        })?;
    let mesh = refined.map(|r| {
        let (steiner, tris, labels) = r.parts();
        // the triangles below the bound, in the leaf's frame
        let at = |i: u32| {
            let i = i as usize;
            if i < n {
                leaf.slots[i].pos - leaf.origin
            } else {
                steiner[i - n]
            }
        };
        stats.below = tris
            .iter()
            .zip(&labels)
            .filter(|(t, &l)| {
                let [a, b, c] = t.map(at);
                kept(l) && min_angle(a, b, c) < leaf.theta
            })
            .count() as u32;
        (steiner, tris)
    });
    Ok(Outcome {
        mesh,
        splits,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Mcp, ModelBuilder};
    use crate::{mesh_model, MeshOptions};
    use std::sync::atomic::Ordering;

    /// The mesh is the same whether plain leaves are refined from what was remembered or
    /// each on its own: a square with a disk in it, both faces, refined to an area bound
    /// under which hundreds of alike plain leaves of both are refined over several rounds
    /// (a leaf of the disk and one of the square may share a key: their triangles keep
    /// their own surfaces).
    #[test]
    fn remembered_outcomes_are_those_computed_afresh() {
        let mut b = ModelBuilder::new();
        let outer = crate::testutil::square(&mut b, 0.0, 1.0).0;
        let disk = b.circle(P2::new(0.45, 0.55), 0.27);
        b.face(outer, vec![disk.clone()]);
        b.face(disk, vec![]);
        let m = b.build().unwrap();
        let mut o = MeshOptions::default();
        o.partition.default_face_mcp = Some(Mcp::Depth(3));
        o.refine.max_area = Some(2e-5);
        o.refine.min_angle = 28.0;
        let run = || {
            let r = mesh_model(&m, &o).unwrap();
            assert!(r.stats.refine.leaves > 300, "{:?}", r.stats.refine);
            (r.mesh.nodes, r.mesh.triangles, r.mesh.triangle_surface)
        };
        let remembered = run();
        assert_eq!(run(), remembered, "a second run, everything remembered");
        FORGET.store(true, Ordering::Relaxed);
        let afresh = run();
        FORGET.store(false, Ordering::Relaxed);
        assert_eq!(afresh, remembered);
    }
}
