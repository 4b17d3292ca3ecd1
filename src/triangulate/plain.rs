//! Triangulation and refinement of plain leaves, remembered: a leaf with no chord and no
//! interior node (a cell inside one region) is triangulated ([`super::triangulate_leaf`],
//! in the unit frame, by exact comparisons and predicates only, then taken relative to its
//! lower-left corner) and refined ([`super::refine`]) in its own frame, that corner the
//! origin, and the outcome is kept for the next leaf whose perimeter is the same (thesis
//! §2.1.2.2: the Delaunay refinement of the cells).
//!
//! Under an area bound most leaves are such cells, and most of them are alike: equal
//! sides, split at the same places (the sides are halved to the bound's length, and a
//! split asked for by a leaf is made for both leaves sharing the side). What happens to a
//! plain leaf depends only on the positions of its perimeter nodes relative to its corner,
//! its side, the angle bound and its area bound: those, as exact bits, are the key (its
//! label is not: every triangle takes the leaf's own). Only leaves whose perimeter nodes
//! lie on the sides of their box and on a fine dyadic grid ([`DYADIC_BITS`]: grid lines and
//! halvings, not nodes moved onto a curve by merging) take this path: their relative
//! positions and every difference of them are exact, so two leaves with the same key
//! compute on the same numbers, and their polygon is their box (convex), whose unrefined
//! triangulation (a template or the convex polygon's) takes exact comparisons and
//! predicates only.
//!
//! Guarantee: the outcome of a plain leaf (its unrefined mesh, its refined one, the sides
//! it asks to be split) is a function of its key alone, computed in the leaf's frame,
//! whether it was remembered or not, so the mesh is the same for any number of threads
//! and any order of the leaves (each thread keeps its own memory, of at most
//! [`REMEMBERED`] words). Points are moved back to the unit frame by adding the corner;
//! the triangles' topology is that of the leaf's frame. Debug builds check every
//! remembered outcome against a fresh one.

use super::refine::{to_refine, AreaBound, Leaf, LeafRefinement, RefineOptions, SideEdge, Split};
use super::{CellMesh, TriangulateError};
use crate::quadtree::{local_key, FastMap, Label, Slot, Tree};
use crate::quality::min_angle;
use qdconvert_geom::P2;
use std::cell::RefCell;
use std::rc::Rc;

/// What each thread remembers, in words (a key's words, and a point or a triangle of its
/// meshes, one each; at most 16 bytes a word): past this it forgets everything and starts
/// again.
pub const REMEMBERED: usize = 1 << 20;

/// The outcome of refining a plain leaf, in its own frame.
#[derive(PartialEq)]
struct Outcome {
    /// The unrefined mesh: its own points (a template's centre) relative to the corner, and
    /// triangles by point (perimeter nodes, then its own points).
    base: (Vec<P2>, Vec<[u32; 3]>),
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

/// Triangulates and refines leaf `c` at position `pos` when it is plain (no chords, no
/// interior nodes, its label kept, its perimeter on its box's sides and the grid,
/// refinement on): its unrefined mesh (when `keep_base`), and its mesh, splits and what the
/// refinement did, as [`super::refine::refine_leaf`] gives them from
/// [`super::triangulate_leaf`]'s mesh but for the rounding of the leaf's frame; `None` for
/// any other leaf (module doc).
#[allow(clippy::type_complexity)]
pub(crate) fn triangulate_and_refine(
    tree: &Tree,
    pos: u32,
    c: u32,
    opts: &RefineOptions,
    kept: &(dyn Fn(Label) -> bool + Sync),
    keep_base: bool,
) -> Option<Result<(Option<CellMesh>, (CellMesh, Vec<Split>, LeafRefinement)), TriangulateError>> {
    if !opts.active() && !tree.has_face_area() {
        return None;
    }
    let label = tree.cells[c as usize].label;
    if !kept(label) || !tree.chords(c).is_empty() || !tree.interior_nodes(c).is_empty() {
        return None;
    }
    let theta = opts.min_angle;
    let amax = AreaBound::unit(opts, tree).for_leaf(tree, c);
    let mut slots: Vec<Slot> = Vec::with_capacity(16);
    tree.perimeter_slots(c, &mut slots);
    let bb = tree.cell_box(c);
    // on the grid and on the box's sides: the polygon is the box, and its unrefined
    // triangulation (a template or the convex polygon's, by exact comparisons and
    // predicates) is the same in any frame
    let on_side = |p: P2| p.x == bb.min.x || p.x == bb.max.x || p.y == bb.min.y || p.y == bb.max.y;
    if !slots.iter().all(|s| dyadic(s.pos) && on_side(s.pos)) {
        return None;
    }
    let origin = bb.min;
    let mut key: Vec<u64> = Vec::with_capacity(4 + 2 * slots.len());
    key.extend([
        theta.to_bits(),
        amax.to_bits(),
        bb.size().x.to_bits(),
        slots.len() as u64,
    ]);
    for s in &slots {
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
        slots: &slots,
        chords: &[],
        interior: &[],
        label,
        theta,
        amax,
    };
    let fresh = || -> Result<Outcome, TriangulateError> {
        let base = super::triangulate_leaf(tree, pos, c)?;
        outcome_of(&leaf, &base, pos, kept)
    };
    // with debug assertions, every remembered outcome is checked against a fresh one
    #[cfg(debug_assertions)]
    if let Some(o) = &known {
        match fresh() {
            Ok(f) => debug_assert!(
                f.base == o.base && f.mesh == o.mesh && f.splits == o.splits && f.stats == o.stats,
                "plain leaf {c}: the remembered outcome is not the leaf's"
            ),
            Err(e) => return Some(Err(e)),
        }
    }
    let outcome = match known {
        Some(o) => o,
        None => {
            let o = match fresh() {
                Ok(o) => Rc::new(o),
                Err(e) => return Some(Err(e)),
            };
            let words = key.len()
                + o.base.0.len()
                + o.base.1.len()
                + o.mesh.as_ref().map_or(0, |m| m.0.len() + m.1.len());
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
                edge: SideEdge::of(c, s, &slots[j]),
                parts: 2,
            }
        })
        .collect();
    // a mesh by point index, its extra points relative to the corner, named for this leaf
    let named = |(extra, tris): &(Vec<P2>, Vec<[u32; 3]>)| CellMesh {
        extra: extra.iter().map(|&q| q + origin).collect(),
        tris: tris
            .iter()
            .map(|t| {
                t.map(|i| {
                    if (i as usize) < n {
                        slots[i as usize].key
                    } else {
                        local_key(pos, i - n as u32)
                    }
                })
            })
            .collect(),
        labels: vec![label; tris.len()],
    };
    let base = keep_base.then(|| named(&outcome.base));
    let mesh = named(outcome.mesh.as_ref().unwrap_or(&outcome.base));
    Some(Ok((base, (mesh, splits, outcome.stats))))
}

/// Finest grid the positions of a plain leaf's perimeter must lie on: multiples of
/// `2^-DYADIC_BITS` in the unit square (the tree is at most 29 levels deep, and sides are
/// split down to 1/32 of a leaf).
const DYADIC_BITS: i32 = 48;

/// True when both coordinates of `p` are multiples of `2^-DYADIC_BITS` within `[-1, 1]`:
/// then every difference of two such points, and every point less another, is exact, so
/// the leaf's triangulation and refinement see the same numbers in its frame as any other
/// leaf with the same key (a node moved onto a curve by merging is not on that grid; its
/// leaf is refined as every other leaf, in the unit frame).
fn dyadic(p: P2) -> bool {
    let scale = 2f64.powi(DYADIC_BITS);
    [p.x, p.y]
        .iter()
        .all(|v| v.abs() <= 1.0 && (v * scale).fract() == 0.0)
}

/// The outcome of plain leaf `leaf` (its origin its corner) from its unrefined mesh
/// `base`, all in the leaf's frame.
fn outcome_of(
    leaf: &Leaf<'_>,
    base: &CellMesh,
    pos: u32,
    kept: &(dyn Fn(Label) -> bool + Sync),
) -> Result<Outcome, TriangulateError> {
    let n = leaf.slots.len();
    // a mesh of the leaf by point index (perimeter nodes, then its own points), its own
    // points less `shift`
    let by_index =
        |m: &CellMesh, shift: P2| -> Result<(Vec<P2>, Vec<[u32; 3]>), TriangulateError> {
            let index = |k: crate::quadtree::Key| match crate::quadtree::key_kind(k) {
                crate::quadtree::KeyKind::Local(p, i) if p == pos => Some(n as u32 + i),
                crate::quadtree::KeyKind::Local(..) => None,
                _ => (0..n).find(|&i| leaf.slots[i].key == k).map(|i| i as u32),
            };
            let tris = m
                .tris
                .iter()
                .map(|t| Some([index(t[0])?, index(t[1])?, index(t[2])?]))
                .collect::<Option<Vec<_>>>()
                .filter(|_| m.labels.iter().all(|&l| l == leaf.label))
                .ok_or_else(|| {
                    super::cell_error(
                        leaf.tree,
                        leaf.c,
                        "a triangulation of a plain cell is not of its nodes and region",
                    )
                })?;
            Ok((m.extra.iter().map(|&p| p - shift).collect(), tris))
        };
    // the unrefined mesh is in the unit frame, the refined one in the leaf's
    let base_mesh = by_index(base, leaf.origin)?;
    let (bad, below) = to_refine(leaf.tree, base, leaf.origin, leaf.theta, leaf.amax, kept);
    if !bad {
        return Ok(Outcome {
            base: base_mesh,
            mesh: None,
            splits: Vec::new(),
            stats: LeafRefinement {
                below,
                ..LeafRefinement::default()
            },
        });
    }
    let (refined, splits, mut stats) = leaf.refine(base, pos, kept)?;
    stats.below = below;
    let splits = splits
        .iter()
        .map(|s| match s {
            Split::Side { edge, .. } => (0..n)
                .find(|&i| {
                    leaf.slots[i].key == edge.ends[0] && leaf.slots[(i + 1) % n].key == edge.ends[1]
                })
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
    let mesh = match refined {
        Some(r) => {
            let (steiner, tris) = by_index(&r, P2::new(0.0, 0.0))?;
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
                .filter(|t| {
                    let [a, b, c] = t.map(at);
                    min_angle(a, b, c) < leaf.theta
                })
                .count() as u32;
            Some((steiner, tris))
        }
        None => None,
    };
    Ok(Outcome {
        base: base_mesh,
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

    /// Grid lines and their halvings are on the grid; a node moved onto a curve is not.
    #[test]
    fn only_grid_positions_are_dyadic() {
        assert!(dyadic(P2::new(0.0, 1.0)));
        assert!(dyadic(P2::new(0.263671875, 0.353515625)));
        assert!(dyadic(P2::new(2f64.powi(-48), 0.5)));
        assert!(!dyadic(P2::new(2f64.powi(-49), 0.5)));
        assert!(!dyadic(P2::new(0.35302734375, 0.3535972802865077)));
        assert!(!dyadic(P2::new(1.5, 0.5)));
        assert!(!dyadic(P2::new(f64::NAN, 0.5)));
    }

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
