//! Successive triangulation (thesis §2.1.2): every leaf of the partition is triangulated on
//! its own, from its perimeter nodes, its interior nodes and its chords.
//!
//! * **Empty leaves** — the implicit leaves of uniform blocks, and materialised leaves
//!   without chords or interior nodes whose perimeter holds only corners and hanging side
//!   midpoints — use templates (thesis Fig. 3.1, [`template`]): no midpoint — two triangles
//!   split along the lower-left/upper-right diagonal (Q = 0.8660 each); one midpoint — a fan
//!   from it (one isosceles triangle, Q = 4√3/7 ≈ 0.9897, and two 1:2 right triangles,
//!   Q = 2√3/5 ≈ 0.6928); two or more — a fan from the cell centre (all Q = √3/2 ≈ 0.8660).
//!   Uniform blocks are emitted directly as grids of templates during assembly
//!   (`classify`), without a per-leaf triangulation.
//! * **Boundary leaves without interior nodes**: the chords (which join perimeter nodes and
//!   do not cross, by the partition's guarantee) cut the convex cell into convex regions;
//!   each region gets the Delaunay triangulation of its vertices (every vertex is on the
//!   region's hull; the apex of each triangle is the vertex seeing its base under the
//!   largest angle, decided by the exact in-circle predicate, ties to the first vertex in
//!   counter-clockwise order). A region that merging made concave (a lattice node warped
//!   inward) gets the constrained Delaunay triangulation of the polygon by the same
//!   recursion over the apexes that form a triangle inside it ([`polygon`]). The union is
//!   the constrained Delaunay triangulation of the cell with its chords as constraints. A
//!   cell with `n` perimeter nodes gets `n − 2` triangles.
//! * **Leaves with interior nodes** (a model vertex, or extra curve nodes at the depth
//!   limit) use a constrained Delaunay triangulation (`spade`) of the perimeter nodes,
//!   interior nodes and chords as constraints.
//! * The perimeter is fixed (every point on a side is a node shared with the neighbour, see
//!   `quadtree`), so neighbouring cells conform without Steiner points on their sides
//!   (thesis approach (a), §2.1.2).
//! * **Labels**: each chord gives the model face on its left and right; in the convex
//!   path each region takes the label of the chords bounding it (they must agree); in the
//!   CDT path those seed a flood fill across non-constraint edges. Leaves without chords
//!   take the label the partition gave them.
//!
//! The output of a leaf depends only on the leaf, so the result is identical for any number
//! of threads; nodes are numbered in quadtree order afterwards.

use crate::quadtree::{key_kind, local_key, special_key, Key, KeyKind, Label, Piece, Tree};
use qdconvert_geom::P2;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

mod plain;
mod polygon;
pub mod refine;
use polygon::{convex_delaunay, is_convex, polygon_cdt};
pub use refine::{RefineOptions, RefineReport};

/// The triangles of one materialised leaf.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct CellMesh {
    /// New nodes made in this leaf (a template's centre), unit frame; triangle corners refer
    /// to them by local keys.
    pub extra: Vec<P2>,
    /// Triangles, counter-clockwise, as node keys.
    pub tris: Vec<[Key; 3]>,
    /// Label of each triangle.
    pub labels: Vec<Label>,
}

/// The angle score of the leaf meshes before any split of the refinement (see
/// [`angle_score`]) and the refinement's budget of splits.
type Unrefined = ((usize, f64), usize);

/// What [`triangulate_tree`] made.
pub(crate) enum Triangulated {
    /// The mesh of every leaf in leaf order (`None` for empty leaves), and what the
    /// refinement did.
    Meshes(Vec<Option<CellMesh>>, RefineReport),
    /// The refinement made the mesh worse than the unrefined one, so it is not kept: the
    /// caller builds the tree again (the partition is deterministic: the same tree as before
    /// the refinement's splits) and triangulates it without refinement. Neither that tree
    /// nor its meshes are kept meanwhile: copying them cost a board 6–8 % of its time, and a
    /// rollback is rare (3 of 54 corpus drawings at default options). The report to give.
    RolledBack(RefineReport),
}

/// The angle score ([`angle_score`]) of one leaf mesh, and its triangle count.
fn leaf_score(
    tree: &Tree,
    m: &CellMesh,
    theta: f64,
    kept: &(dyn Fn(Label) -> bool + Sync),
) -> (usize, f64, usize) {
    let (below, min) = angle_score(tree, std::iter::once(m), theta, kept);
    (below, min, m.tris.len())
}

/// Triangles with an angle below `theta` (degrees) and the smallest angle, over the
/// triangles of the given leaf meshes that are `kept` in the output.
fn angle_score<'a>(
    tree: &Tree,
    meshes: impl Iterator<Item = &'a CellMesh>,
    theta: f64,
    kept: &(dyn Fn(Label) -> bool + Sync),
) -> (usize, f64) {
    let mut tally = AngleTally::new(theta);
    for m in meshes {
        for (tr, &l) in m.tris.iter().zip(&m.labels) {
            if kept(l) {
                tally.add(tr.map(|k| key_pos_in(tree, m, k)));
            }
        }
    }
    (tally.below, tally.min)
}

/// The count of triangles with an angle below a bound and the smallest angle, as triangles
/// are added. The angle is measured only where the sine of the smallest angle does not
/// tell ([`refine::smallest_sin2`]): near the bound, or near the smallest angle so far.
/// Every triangle not measured has an angle surely above the bound and above one measured,
/// so the count and the minimum are those of measuring every triangle (trigonometry for
/// every triangle was a sixth of the triangulation of a fine mesh under an area bound).
struct AngleTally {
    /// The bound, degrees, and its sine squared.
    theta: f64,
    sin2_theta: f64,
    /// Triangles below the bound.
    below: usize,
    /// Smallest angle measured, degrees, and the smallest sine squared of one measured.
    min: f64,
    min_sin2: f64,
}

impl AngleTally {
    /// No triangle yet, bound `theta` degrees.
    fn new(theta: f64) -> AngleTally {
        AngleTally {
            theta,
            sin2_theta: theta.to_radians().sin().powi(2),
            below: 0,
            min: f64::INFINITY,
            min_sin2: f64::INFINITY,
        }
    }

    /// The tally of the triangles of both.
    fn merge(mut self, other: AngleTally) -> AngleTally {
        self.below += other.below;
        self.min = self.min.min(other.min);
        self.min_sin2 = self.min_sin2.min(other.min_sin2);
        self
    }

    /// Adds triangle `ps`.
    fn add(&mut self, ps: [P2; 3]) {
        let s2 = refine::smallest_sin2(ps);
        let near_bound = !(s2 > self.sin2_theta * (1.0 + refine::SIN2_MARGIN));
        // (below a sine of 1e-6 the rounding of a flat triangle's sine is not surely
        // within the margin: every triangle is measured)
        let near_min = !(self.min_sin2 > 1e-12 && s2 > self.min_sin2 * (1.0 + refine::SIN2_MARGIN));
        if near_bound || near_min {
            let ang = crate::quality::min_angle(ps[0], ps[1], ps[2]);
            self.below += (ang < self.theta) as usize;
            if ang < self.min {
                self.min = ang;
            }
            self.min_sin2 = self.min_sin2.min(s2);
        }
    }
}

impl CellMesh {
    /// Renames the local nodes to those of the leaf at position `pos` (the leaf order
    /// changed between rounds of the refinement).
    fn rekey(&mut self, pos: u32) {
        if self.extra.is_empty() {
            return;
        }
        for t in &mut self.tris {
            for k in t.iter_mut() {
                if let KeyKind::Local(_, i) = key_kind(*k) {
                    *k = local_key(pos, i);
                }
            }
        }
    }
}

/// Why a leaf could not be triangulated (a bug; the partition guarantees valid input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TriangulateError {
    /// The CDT rejected the input or lost a constraint.
    #[error("internal error: triangulation of the cell at ({x}, {y}) failed: {what}; please report this with the input")]
    Cell {
        /// Location (unit frame of the root cell).
        x: f64,
        /// Location.
        y: f64,
        /// What failed.
        what: String,
    },
}

fn cell_error(tree: &Tree, c: u32, what: impl Into<String>) -> TriangulateError {
    let p = tree.cell_box(c).center();
    TriangulateError::Cell {
        x: p.x,
        y: p.y,
        what: what.into(),
    }
}

/// The template triangles of an empty cell (thesis Fig. 3.1) over its 8-slot ring of
/// perimeter nodes — corners at the even slots 0 (lower left), 2, 4, 6 counter-clockwise,
/// side midpoints at the odd slots (present where the neighbour is finer) — and its centre
/// (used with two or more midpoints). Calls `emit` for each counter-clockwise triangle and
/// returns whether the centre was used.
#[inline]
pub(crate) fn template<T: Copy>(
    ring: &[Option<T>; 8],
    centre: T,
    mut emit: impl FnMut([T; 3]),
) -> bool {
    let corner = |k: usize| ring[k].expect("template corners are always present");
    let mids = (ring[1].is_some() as u32)
        + (ring[3].is_some() as u32)
        + (ring[5].is_some() as u32)
        + (ring[7].is_some() as u32);
    match mids {
        0 => {
            let (bl, br, tr, tl) = (corner(0), corner(2), corner(4), corner(6));
            emit([bl, br, tr]);
            emit([bl, tr, tl]);
            false
        }
        1 => {
            let s = (0..4)
                .map(|k| 2 * k + 1)
                .find(|&s| ring[s].is_some())
                .unwrap_or(1);
            let m = corner(s);
            // fan from the midpoint over the other ring nodes in order: the four corners
            let order = [1usize, 3, 5, 7].map(|k| corner((s + k) % 8));
            for w in order.windows(2) {
                emit([m, w[0], w[1]]);
            }
            false
        }
        _ => {
            let mut order = [centre; 8];
            let mut len = 0;
            for r in ring.iter().flatten() {
                order[len] = *r;
                len += 1;
            }
            for i in 0..len {
                emit([centre, order[i], order[(i + 1) % len]]);
            }
            true
        }
    }
}

/// Number of template triangles for a cell with `mids` hanging midpoints.
#[inline]
pub(crate) fn template_count(mids: u32) -> u32 {
    match mids {
        0 => 2,
        1 => 3,
        k => 4 + k,
    }
}

/// Most passes of the splits to `l_t` before an area-bounded refinement (each halves the
/// longest segments; the refinement's size floor stops a side at 1/32 of its cell).
const PRESPLIT_PASSES: usize = 8;

/// With an area bound, splits the perimeter edges and chords of the leaves longer than
/// `l_t` (eq. 2.2, [`refine::long_segments`]), for both neighbours, in leaf order, pass after
/// pass until none is left (at most [`PRESPLIT_PASSES`]); a side edge is cut into up to
/// `max_parts` equal pieces at once, the same nodes as halving it pass after pass. Returns
/// the side and chord splits made.
fn presplit(
    tree: &mut Tree,
    opts: &RefineOptions,
    kept: &(dyn Fn(Label) -> bool + Sync),
    max_parts: u32,
) -> (usize, usize) {
    use rayon::prelude::*;
    let mut made = (0, 0);
    let bound = refine::AreaBound::unit(opts, tree);
    // one bound for every leaf (absolute, no face's own): see below
    let one_bound = opts.rel_area.is_none() && !tree.has_face_area();
    // the leaves to look at: all of them first, then those the last pass changed, made,
    // or had ask (a leaf that asked for nothing and was not changed asks for nothing)
    let mut scan: Vec<u32> = tree.leaves();
    for _ in 0..PRESPLIT_PASSES {
        // found in parallel, listed in leaf order
        let t: &Tree = tree;
        let splits: Vec<refine::Split> = scan
            .par_iter()
            .map(|&c| {
                let mut out = Vec::new();
                // under one bound for every leaf, a leaf of a region that is not
                // meshed asks for nothing: its sides beside meshed leaves are split for
                // those (the same edges, the same `l_t`), and asking for its others
                // would carry the splits into the unmeshed region a ring of cells a
                // pass (a split beside it makes it a leaf that is not empty); a bound
                // relative to the cell or a face's own can be tighter in it than in its
                // meshed neighbour, which would then not ask for its side's splits
                let cell = &t.cells[c as usize];
                let asks = !one_bound || cell.content.is_some() || kept(cell.label);
                if !cell.empty && asks {
                    refine::long_segments(t, c, &bound, max_parts, &mut out);
                }
                out
            })
            .collect::<Vec<_>>()
            .concat();
        if splits.is_empty() {
            break;
        }
        let cells_before = tree.cells.len() as u32;
        let (sides, chords, dirty) = tree.apply_splits(&splits);
        made.0 += sides;
        made.1 += chords;
        if sides + chords == 0 {
            break;
        }
        let t: &Tree = tree;
        scan = dirty;
        scan.extend(splits.iter().map(|s| match *s {
            refine::Split::Side { edge, .. } => edge.leaf,
            refine::Split::Chord { leaf, .. } => leaf,
        }));
        scan.extend(cells_before..t.cells.len() as u32);
        scan.retain(|&c| t.cells[c as usize].is_leaf());
        scan.sort_unstable_by_key(|&c| (zorder(t, c), c));
        scan.dedup();
    }
    tree.leaf_order = tree.leaves();
    made
}

/// Triangulates every materialised leaf that is not empty (empty leaves and uniform blocks
/// are meshed from templates during classification), in parallel, with the quality
/// refinement of [`refine`] in rounds: the sides and chords the leaves ask to split are
/// split on the tree between rounds, and the leaves are triangulated again. `None` for
/// empty leaves. Leaves are independent within a round and splits are applied in leaf
/// order, so the result does not depend on the number of threads. With an area bound, the
/// empty leaves and blocks of meshed regions are made ordinary leaves first (their
/// templates would break the bound), and the sides and chords longer than `l_t` (eq. 2.2)
/// are split before the rounds ([`refine::long_segments`]). Without an area bound, a
/// refined mesh worse than the unrefined one is not kept ([`Triangulated::RolledBack`]).
pub(crate) fn triangulate_tree(
    tree: &mut Tree,
    opts: &RefineOptions,
    kept: &(dyn Fn(Label) -> bool + Sync),
) -> Result<Triangulated, TriangulateError> {
    use rayon::prelude::*;
    let mut report = RefineReport {
        min_angle: opts.min_angle,
        max_area: opts.max_area,
        rel_area: opts.rel_area,
        ..RefineReport::default()
    };
    let area_bounded = opts.max_area.is_some() || opts.rel_area.is_some() || tree.has_face_area();
    // an area bound asks for splits across the whole mesh, each round a level finer
    let max_rounds = if area_bounded {
        opts.max_rounds.max(refine::AREA_ROUNDS)
    } else {
        opts.max_rounds
    };
    if area_bounded {
        // empty cells are meshed and refined too (their templates would break the bound)
        tree.materialise_meshed_blocks(kept);
        // sides and chords split to l_t first (eq. 2.2), for both neighbours, in leaf order
        let (sides, chords) = presplit(tree, opts, kept, refine::MAX_PARTS);
        report.side_splits += sides;
        report.chord_splits += chords;
    }
    type Outcome = (CellMesh, Vec<refine::Split>, refine::LeafRefinement);
    // the latest outcome of every leaf, by cell, with the leaf position its local nodes are
    // named after; a round triangulates only the leaves the last splits changed or made,
    // so its cost follows the splits, not the tree
    let mut by_cell: Vec<Option<(u32, Outcome)>> = Vec::new();
    // the leaves whose outcome asks for splits (a split refused stays asked for)
    let mut asking: Vec<u32> = Vec::new();
    let mut todo: Vec<(u32, u32)> = tree
        .leaf_order
        .iter()
        .enumerate()
        .map(|(p, &c)| (p as u32, c))
        .collect();
    let mut round = 0u32;
    // kept triangles below the bound over the leaves after the last round
    let mut below_before = u64::MAX;
    // the score of the triangulation before any split, to compare the refined one with
    let mut first: Option<Unrefined> = None;
    // the round-0 leaves' unrefined scores and triangle counts, summed
    let mut unrefined = (0usize, f64::INFINITY, 0usize);
    loop {
        let t: &Tree = tree;
        // (with an area bound the unrefined mesh is never fallen back to: it breaks the
        // bound; without refinement there is nothing to fall back from)
        let keep_base = round == 0 && !area_bounded && opts.active();
        type Fresh = Option<(Option<(usize, f64, usize)>, Outcome)>;
        // (collected by place, then the first error in leaf order is the one reported:
        // a parallel collect into a `Result` would gather pieces and report any error)
        let fresh: Vec<Result<Fresh, TriangulateError>> = todo
            .par_iter()
            .map(|&(p, c)| {
                if t.cells[c as usize].empty {
                    return Ok(None);
                }
                let theta = opts.min_angle;
                if let Some(r) = plain::triangulate_and_refine(t, p, c, opts, kept, keep_base) {
                    return r
                        .map(|(copy, r)| Some((copy.map(|m| leaf_score(t, &m, theta, kept)), r)));
                }
                let base = triangulate_leaf(t, p, c)?;
                let score = keep_base.then(|| leaf_score(t, &base, theta, kept));
                refine::refine_leaf(t, p, c, base, opts, kept).map(|r| Some((score, r)))
            })
            .collect();
        if let Some(k) = fresh.iter().position(Result::is_err) {
            return Err(fresh
                .into_iter()
                .nth(k)
                .and_then(Result::err)
                .expect("the error found"));
        }
        by_cell.resize_with(t.cells.len(), || None);
        // (every entry is `Ok` here)
        for (&(p, c), f) in todo.iter().zip(fresh.into_iter().flatten()) {
            let outcome = f.map(|(score, r)| {
                if let Some((below, min, tris)) = score {
                    unrefined.0 += below;
                    unrefined.1 = unrefined.1.min(min);
                    unrefined.2 += tris;
                }
                r
            });
            if outcome.as_ref().is_some_and(|r| !r.1.is_empty()) {
                asking.push(c);
            }
            by_cell[c as usize] = outcome.map(|r| (p, r));
        }
        // the splits in leaf order (the Z order of the leaves' lower-left corners)
        asking.retain(|&c| {
            t.cells[c as usize].is_leaf()
                && by_cell[c as usize]
                    .as_ref()
                    .is_some_and(|r| !r.1 .1.is_empty())
        });
        asking.sort_unstable_by_key(|&c| (zorder(t, c), c));
        asking.dedup();
        let splits: Vec<refine::Split> = asking
            .iter()
            .flat_map(|&c| {
                let r = by_cell[c as usize]
                    .as_ref()
                    .expect("an asking leaf has an outcome");
                r.1 .1.iter().copied()
            })
            .collect();
        // without an area bound, the rounds stop once they stall (`refine::MIN_ROUNDS`)
        let stalled = !area_bounded && {
            let below: u64 = by_cell
                .iter()
                .enumerate()
                .filter(|(c, _)| t.cells[*c].is_leaf())
                .filter_map(|(_, r)| r.as_ref())
                .map(|r| u64::from(r.1 .2.below))
                .sum();
            let prev = std::mem::replace(&mut below_before, below);
            round >= refine::MIN_ROUNDS
                && (prev.saturating_sub(below) as f64) < refine::STALL_FRACTION * prev as f64
        };
        if splits.is_empty() || round >= max_rounds || stalled {
            report.rounds = round;
            if round > 0 {
                tree.leaf_order = tree.leaves();
            }
            let t: &Tree = tree;
            let results: Vec<Option<Outcome>> = t
                .leaf_order
                .iter()
                .enumerate()
                .map(|(p, &c)| {
                    by_cell[c as usize].take().map(|(keyed, mut r)| {
                        if keyed != p as u32 {
                            r.0.rekey(p as u32);
                        }
                        r
                    })
                })
                .collect();
            // the angle score and, with an area bound, the kept triangles above it, in one
            // pass (in parallel: sums and a minimum, the same for any number of threads)
            let bound = area_bounded.then(|| refine::AreaBound::unit(opts, t));
            let (tally, above) = results
                .par_iter()
                .zip(t.leaf_order.par_iter())
                .fold(
                    || (AngleTally::new(opts.min_angle), 0usize),
                    |(mut tally, mut above), (r, &c)| {
                        let Some((m, _, _)) = r else {
                            return (tally, above);
                        };
                        let a = bound.map_or(f64::INFINITY, |b| b.for_side(t.cell_box(c).size().x));
                        for (tr, &l) in m.tris.iter().zip(&m.labels) {
                            if !kept(l) {
                                continue;
                            }
                            let ps = tr.map(|k| key_pos_in(t, m, k));
                            tally.add(ps);
                            if bound.is_some() {
                                let a = a.min(t.face_max_area(l));
                                let area = crate::geometry::tri_area(ps[0], ps[1], ps[2]).abs();
                                above += (area > a) as usize;
                            }
                        }
                        (tally, above)
                    },
                )
                .reduce(
                    || (AngleTally::new(opts.min_angle), 0),
                    |(a, x), (b, y)| (a.merge(b), x + y),
                );
            let score = (tally.below, tally.min);
            crate::engine::free_later(std::mem::take(&mut by_cell));
            if let Some((base_score, _)) = first {
                // refinement must not make the mesh worse: with more triangles below the
                // bound, or a smallest angle less than half the unrefined one, the leaves
                // are left as merging made them (not with an area bound: the unrefined
                // leaves would break it)
                if !area_bounded && (score.0 > base_score.0 || score.1 < 0.5 * base_score.1) {
                    crate::engine::free_later(results);
                    return Ok(Triangulated::RolledBack(RefineReport {
                        min_angle: opts.min_angle,
                        rounds: round,
                        rolled_back: true,
                        left_at_limit: base_score.0,
                        ..RefineReport::default()
                    }));
                }
            }
            for (_, _, st) in results.iter().flatten() {
                report.leaves += (st.steiner > 0) as usize;
                report.steiner += st.steiner as usize;
                report.left_input_angle += st.input_angle as usize;
            }
            report.left_at_limit = score.0.saturating_sub(report.left_input_angle);
            report.left_above_area = above;
            return Ok(Triangulated::Meshes(
                results.into_iter().map(|r| r.map(|x| x.0)).collect(),
                report,
            ));
        }
        if first.is_none() && !area_bounded {
            // the round-0 triangulation without refinement, for the comparison at the end
            // (four splits a triangle: `triangle_double_hex.poly` at 28° needs some 900
            // splits for its 730 unrefined triangles; at one a triangle it stopped after
            // 816 with 75 triangles below the bound, and the repair left one of 27.3°)
            let budget = 64 + 4 * unrefined.2;
            first = Some(((unrefined.0, unrefined.1), budget));
        }
        let cells_before = tree.cells.len();
        let (sides, chords, dirty) = tree.apply_splits(&splits);
        report.side_splits += sides;
        report.chord_splits += chords;
        // the splits may be at most four a triangle of the unrefined mesh: past that the
        // refinement is running away near a small angle, and stops
        // (with an area bound the splits are what the bound asks for; the size floor bounds
        // them)
        let budget = if area_bounded {
            usize::MAX
        } else {
            first.as_ref().map_or(usize::MAX, |f| f.1)
        };
        let over_budget = report.side_splits + report.chord_splits > budget;
        // next round: the leaves the splits changed and the ones materialised for them
        // (named after their cell until the final leaf order is known)
        let t: &Tree = tree;
        todo = dirty
            .into_iter()
            .chain(cells_before as u32..t.cells.len() as u32)
            .filter(|&c| t.cells[c as usize].is_leaf())
            .map(|c| (c, c))
            .collect();
        todo.sort_unstable_by_key(|&(_, c)| c);
        todo.dedup();
        round += 1;
        if sides + chords == 0 || over_budget {
            // nothing could be split: the next round would be this one again
            round = max_rounds;
        }
    }
}

/// The place of leaf `c` in the leaf order: the Z-order index of its lower-left corner on
/// the finest lattice ([`Tree::leaves`] lists leaves in this order).
fn zorder(tree: &Tree, c: u32) -> u64 {
    let cell = &tree.cells[c as usize];
    let sh = tree.opts.max_depth - cell.depth;
    crate::classify::zorder::morton(cell.ix << sh, cell.iy << sh)
}

/// The smallest quality Q (thesis eq. 3.1) of the triangles leaf `c` would get now, or
/// `None` when it cannot be triangulated; used to accept or refuse a merge on the partition.
pub(crate) fn leaf_min_quality(tree: &Tree, c: u32) -> Option<f64> {
    let mut perim: Vec<(Key, P2)> = Vec::with_capacity(12);
    tree.perimeter(c, &mut perim);
    let chords = tree.chords(c);
    let interior = tree.interior_nodes(c);
    parts_min_quality(tree, c, &perim, &chords, &interior)
}

/// [`leaf_min_quality`] of leaf `c` from its perimeter, chords and interior nodes as read
/// from the tree.
pub(crate) fn parts_min_quality(
    tree: &Tree,
    c: u32,
    perim: &[(Key, P2)],
    chords: &[Piece],
    interior: &[u32],
) -> Option<f64> {
    let m = triangulate_parts(tree, 0, c, perim, chords, interior).ok()?;
    let mut q = f64::INFINITY;
    for t in &m.tris {
        let [a, b, cc] = t.map(|k| key_pos_in(tree, &m, k));
        q = q.min(crate::quality::quality(a, b, cc));
    }
    Some(q)
}

/// Triangulates materialised leaf `c` (at position `pos` in the leaf order, which names
/// its local nodes).
pub(crate) fn triangulate_leaf(
    tree: &Tree,
    pos: u32,
    c: u32,
) -> Result<CellMesh, TriangulateError> {
    let mut perim: Vec<(Key, P2)> = Vec::with_capacity(12);
    tree.perimeter(c, &mut perim);
    let chords = tree.chords(c);
    let interior = tree.interior_nodes(c);
    triangulate_parts(tree, pos, c, &perim, &chords, &interior)
}

/// [`triangulate_leaf`] from the leaf's perimeter, chords and interior nodes as read from
/// the tree.
fn triangulate_parts(
    tree: &Tree,
    pos: u32,
    c: u32,
    perim: &[(Key, P2)],
    chords: &[Piece],
    interior: &[u32],
) -> Result<CellMesh, TriangulateError> {
    let label = tree.cells[c as usize].label;
    if chords.is_empty() && interior.is_empty() {
        if let Some(m) = template_leaf(tree, pos, c, perim, label) {
            return Ok(m);
        }
    }
    if interior.is_empty() {
        if let Some(m) = convex_regions(tree, c, perim, chords, label)? {
            return Ok(m);
        }
    }
    cdt_leaf(tree, pos, c, perim, interior, chords, label, &[])
}

/// The 8-slot template ring of a leaf (see [`template`]) when its perimeter holds its four
/// corners and side midpoints only; `None` for any other perimeter.
pub(crate) fn template_ring(tree: &Tree, c: u32, perim: &[(Key, P2)]) -> Option<[Option<Key>; 8]> {
    let bb = tree.cell_box(c);
    let center = bb.center();
    let mut ring: [Option<Key>; 8] = [None; 8];
    for &(k, p) in perim {
        let slot = match (p.x, p.y) {
            (x, y) if x == bb.min.x && y == bb.min.y => 0,
            (x, y) if x == center.x && y == bb.min.y => 1,
            (x, y) if x == bb.max.x && y == bb.min.y => 2,
            (x, y) if x == bb.max.x && y == center.y => 3,
            (x, y) if x == bb.max.x && y == bb.max.y => 4,
            (x, y) if x == center.x && y == bb.max.y => 5,
            (x, y) if x == bb.min.x && y == bb.max.y => 6,
            (x, y) if x == bb.min.x && y == center.y => 7,
            _ => return None,
        };
        ring[slot] = Some(k);
    }
    if [0, 2, 4, 6].iter().any(|&k| ring[k].is_none()) {
        return None;
    }
    Some(ring)
}

/// Template triangulation of a leaf whose perimeter holds corners and side midpoints only;
/// `None` for any other perimeter.
fn template_leaf(
    tree: &Tree,
    pos: u32,
    c: u32,
    perim: &[(Key, P2)],
    label: Label,
) -> Option<CellMesh> {
    let ring = template_ring(tree, c, perim)?;
    let mut tris = Vec::with_capacity(8);
    let used = template(&ring, local_key(pos, 0), |t| tris.push(t));
    let labels = vec![label; tris.len()];
    Some(CellMesh {
        extra: if used {
            vec![tree.cell_box(c).center()]
        } else {
            Vec::new()
        },
        tris,
        labels,
    })
}

/// The boundary-leaf path without interior nodes: the regions cut by the chords, each
/// triangulated by [`convex_delaunay`] or, where merging made it concave, by
/// [`polygon_cdt`]. `None` when the chords do not fit that picture (then the CDT path
/// decides).
fn convex_regions(
    tree: &Tree,
    c: u32,
    perim: &[(Key, P2)],
    chords: &[Piece],
    label: Label,
) -> Result<Option<CellMesh>, TriangulateError> {
    let Some(regions) = chord_regions(tree, c, perim, chords, label)? else {
        return Ok(None);
    };
    let pts: Vec<P2> = perim.iter().map(|e| e.1).collect();
    let m = perim.len();
    let mut tris = Vec::with_capacity(m);
    let mut labels = Vec::with_capacity(m);
    let mut local = Vec::with_capacity(m);
    let mut ring = Vec::new();
    for (reg, l) in &regions {
        local.clear();
        let done = if is_convex(reg, &pts) {
            convex_delaunay(reg, &pts, &mut local)
        } else {
            // a region merging made concave: its constrained Delaunay triangulation
            // directly, when it is a simple polygon (else the general path says why not)
            ring.clear();
            ring.extend(reg.iter().map(|&i| pts[i as usize]));
            crate::geometry::is_simple_ccw(&ring) && polygon_cdt(reg, &pts, &mut local)
        };
        if !done {
            return Ok(None);
        }
        for t in &local {
            tris.push(t.map(|i| perim[i as usize].0));
            labels.push(*l);
        }
    }
    Ok(Some(CellMesh {
        extra: Vec::new(),
        tris,
        labels,
    }))
}

/// Convex regions of a leaf: perimeter indices counter-clockwise, and the region's label.
pub(crate) type ChordRegions = Vec<(Vec<u32>, Label)>;

/// The convex regions the chords cut a leaf into (each as perimeter indices,
/// counter-clockwise) with the label of each, read from the chords bounding it. `None`
/// when a chord does not join two perimeter nodes of one region across it.
pub(crate) fn chord_regions(
    tree: &Tree,
    c: u32,
    perim: &[(Key, P2)],
    chords: &[Piece],
    label: Label,
) -> Result<Option<ChordRegions>, TriangulateError> {
    let m = perim.len();
    let index = |n: u32| {
        let k = special_key(n);
        perim.iter().position(|e| e.0 == k)
    };
    // chords as ring index pairs (from, to) in the piece's direction
    let mut ends = Vec::with_capacity(chords.len());
    for ch in chords {
        let (Some(a), Some(b)) = (index(ch.a), index(ch.b)) else {
            return Ok(None);
        };
        if a == b {
            return Ok(None);
        }
        ends.push((a as u32, b as u32));
    }
    // split the ring into regions
    let mut regions: Vec<Vec<u32>> = vec![(0..m as u32).collect()];
    for &(a, b) in &ends {
        let Some((r, pa, pb)) = regions.iter().enumerate().find_map(|(r, reg)| {
            let pa = reg.iter().position(|&v| v == a)?;
            let pb = reg.iter().position(|&v| v == b)?;
            Some((r, pa.min(pb), pa.max(pb)))
        }) else {
            return Ok(None);
        };
        let reg = &regions[r];
        if pb - pa < 2 || (pa == 0 && pb == reg.len() - 1) {
            return Ok(None); // the chord is a side of the region
        }
        let r1: Vec<u32> = reg[pa..=pb].to_vec();
        let mut r2: Vec<u32> = reg[pb..].to_vec();
        r2.extend_from_slice(&reg[..=pa]);
        regions[r] = r1;
        regions.push(r2);
    }
    let mut out = Vec::with_capacity(regions.len());
    for reg in regions {
        let l = if chords.is_empty() {
            label
        } else {
            let mut found = None;
            for k in 0..reg.len() {
                let (u, v) = (reg[k], reg[(k + 1) % reg.len()]);
                for (ch, &(a, b)) in chords.iter().zip(&ends) {
                    let side = if (u, v) == (a, b) {
                        0
                    } else if (u, v) == (b, a) {
                        1
                    } else {
                        continue;
                    };
                    let l = tree.sides(ch)[side];
                    match found {
                        None => found = Some(l),
                        Some(f) if f != l => {
                            return Err(cell_error(tree, c, "conflicting face labels"));
                        }
                        _ => {}
                    }
                }
            }
            match found {
                Some(l) => l,
                None => return Ok(None),
            }
        };
        out.push((reg, l));
    }
    Ok(Some(out))
}

/// The general path: a constrained Delaunay triangulation of the perimeter, the interior
/// nodes and the chords, with the perimeter's sides as constraints too (the cells around a
/// merged lattice node may be concave: the triangles of their convex hull outside the
/// perimeter are dropped), labelled by a flood fill from the chords.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cdt_leaf(
    tree: &Tree,
    pos: u32,
    c: u32,
    perim: &[(Key, P2)],
    interior: &[u32],
    chords: &[Piece],
    label: Label,
    steiner: &[P2],
) -> Result<CellMesh, TriangulateError> {
    let mut pts: Vec<(Key, P2)> = perim.to_vec();
    pts.extend(
        interior
            .iter()
            .map(|&n| (special_key(n), tree.nodes[n as usize])),
    );
    pts.extend(
        steiner
            .iter()
            .enumerate()
            .map(|(k, &p)| (local_key(pos, k as u32), p)),
    );
    let index = |n: u32| {
        let k = special_key(n);
        pts.iter().position(|e| e.0 == k)
    };
    let m = perim.len();
    let is_side = |a: usize, b: usize| perimeter_edge(m, a, b);
    let mut constraints: Vec<[usize; 2]> = (0..m).map(|i| [i, (i + 1) % m]).collect();
    let mut edges = Vec::with_capacity(chords.len());
    for ch in chords {
        let (Some(a), Some(b)) = (index(ch.a), index(ch.b)) else {
            return Err(cell_error(
                tree,
                c,
                "a chord ends at a node that is not in the cell",
            ));
        };
        edges.push([a, b]);
        if !is_side(a, b) {
            constraints.push([a, b]);
        }
    }
    let vertices: Vec<Point2<f64>> = pts.iter().map(|e| Point2::new(e.1.x, e.1.y)).collect();
    let mut conflict = false;
    let cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(
        vertices,
        constraints,
        |_| conflict = true,
    )
    .map_err(|e| cell_error(tree, c, format!("{e:?}")))?;
    if conflict || cdt.num_vertices() != pts.len() {
        return Err(cell_error(tree, c, "chords conflict or nodes coincide"));
    }
    let keys: Vec<Key> = pts.iter().map(|e| e.0).collect();
    cdt_mesh(tree, c, &cdt, &keys, perim, chords, &edges, label, steiner)
}

/// The mesh of leaf `c` from `cdt`, a constrained Delaunay triangulation of its perimeter
/// `perim` (its first vertices, in order), its interior nodes and its Steiner points
/// `steiner` (vertex `i` named `keys[i]`), with the perimeter's edges and the chords not on
/// it as constraints; `edges` are the ends of each chord of `chords` as vertex indices. The
/// triangles outside the perimeter are dropped, and the others take the label of the
/// region they lie in: `label` without chords, else the sides of the chords (and of the
/// pieces along the perimeter) spread across the edges that are not constraints.
#[allow(clippy::too_many_arguments)]
pub(crate) fn cdt_mesh(
    tree: &Tree,
    c: u32,
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    keys: &[Key],
    perim: &[(Key, P2)],
    chords: &[Piece],
    edges: &[[usize; 2]],
    label: Label,
    steiner: &[P2],
) -> Result<CellMesh, TriangulateError> {
    let m = perim.len();
    let is_side = |a: usize, b: usize| perimeter_edge(m, a, b);
    let handles: Vec<_> = cdt.vertices().map(|v| v.fix()).collect();
    let nf = cdt.all_faces().len();
    let mut face_tri = vec![usize::MAX; nf];
    let mut tris = Vec::with_capacity(cdt.num_inner_faces());
    for f in cdt.inner_faces() {
        face_tri[f.fix().index()] = tris.len();
        let vs = f.vertices();
        tris.push(vs.map(|v| keys[v.fix().index()]));
    }
    let faces: Vec<_> = cdt.inner_faces().collect();
    let edge_ends = |e: &spade::handles::DirectedEdgeHandle<'_, _, _, _, _>| {
        (e.from().fix().index(), e.to().fix().index())
    };
    // Triangles outside the perimeter: reached from the hull without crossing a side.
    let mut outside = vec![false; tris.len()];
    let mut stack = Vec::new();
    for (t, f) in faces.iter().enumerate() {
        for e in f.adjacent_edges() {
            let (a, b) = edge_ends(&e);
            if e.rev().face().is_outer() && !is_side(a, b) && !outside[t] {
                outside[t] = true;
                stack.push(t);
            }
        }
    }
    while let Some(t) = stack.pop() {
        for e in faces[t].adjacent_edges() {
            let (a, b) = edge_ends(&e);
            if is_side(a, b) {
                continue;
            }
            if let Some(f) = e.rev().face().as_inner() {
                let u = face_tri[f.fix().index()];
                if !outside[u] {
                    outside[u] = true;
                    stack.push(u);
                }
            }
        }
    }
    let mut labels = vec![Label::Unknown; tris.len()];
    if chords.is_empty() {
        labels.fill(label);
        return Ok(keep_inside(tris, labels, &outside, steiner));
    }
    // Seeds from chords and from pieces running along the perimeter.
    let mut seeds: Vec<(usize, Label)> = Vec::new();
    let seed_edge =
        |a: usize, b: usize, left: Label, right: Label, seeds: &mut Vec<(usize, Label)>| -> bool {
            match cdt.get_edge_from_neighbors(handles[a], handles[b]) {
                Some(e) => {
                    if let Some(f) = e.face().as_inner() {
                        seeds.push((face_tri[f.fix().index()], left));
                    }
                    if let Some(f) = e.rev().face().as_inner() {
                        seeds.push((face_tri[f.fix().index()], right));
                    }
                    true
                }
                None => false,
            }
        };
    for (ch, &[a, b]) in chords.iter().zip(edges) {
        let s = tree.sides(ch);
        if !seed_edge(a, b, s[0], s[1], &mut seeds) {
            return Err(cell_error(
                tree,
                c,
                "a chord is missing from the triangulation",
            ));
        }
    }
    let bb = tree.cell_box(c);
    if let Some(ct) = &tree.cells[c as usize].content {
        for pc in ct.pieces.iter().filter(|p| tree.on_side(p, &bb).is_some()) {
            let (a, b) = (tree.nodes[pc.a as usize], tree.nodes[pc.b as usize]);
            let inside = tree.interior_side_label(pc, bb.center());
            for i in 0..perim.len() {
                let j = (i + 1) % perim.len();
                let m = perim[i].1.mid(perim[j].1);
                if crate::quadtree::on_segment(a, b, m) {
                    seed_edge(i, j, inside, inside, &mut seeds);
                }
            }
        }
    }
    // Flood fill across non-constraint edges, inside the perimeter.
    let mut stack = Vec::new();
    for (t, l) in seeds {
        if outside[t] {
            continue;
        }
        if labels[t] == Label::Unknown {
            labels[t] = l;
            stack.push(t);
        } else if labels[t] != l {
            return Err(cell_error(tree, c, "conflicting face labels"));
        }
    }
    while let Some(t) = stack.pop() {
        for e in faces[t].adjacent_edges() {
            if e.is_constraint_edge() {
                continue;
            }
            if let Some(f) = e.rev().face().as_inner() {
                let u = face_tri[f.fix().index()];
                if outside[u] {
                    continue;
                }
                if labels[u] == Label::Unknown {
                    labels[u] = labels[t];
                    stack.push(u);
                } else if labels[u] != labels[t] {
                    return Err(cell_error(tree, c, "conflicting face labels"));
                }
            }
        }
    }
    if labels
        .iter()
        .zip(&outside)
        .any(|(&l, &o)| !o && l == Label::Unknown)
    {
        return Err(cell_error(tree, c, "a region of the cell touches no chord"));
    }
    Ok(keep_inside(tris, labels, &outside, steiner))
}

/// The triangles (and labels) not marked outside.
fn keep_inside(
    tris: Vec<[Key; 3]>,
    labels: Vec<Label>,
    outside: &[bool],
    steiner: &[P2],
) -> CellMesh {
    let (tris, labels) = tris
        .into_iter()
        .zip(labels)
        .zip(outside)
        .filter(|(_, &o)| !o)
        .map(|(tl, _)| tl)
        .unzip();
    CellMesh {
        extra: steiner.to_vec(),
        tris,
        labels,
    }
}

/// Whether points `a` and `b` of a leaf whose first `m` points are its perimeter, in order,
/// are the ends of one of its perimeter edges.
pub(crate) fn perimeter_edge(m: usize, a: usize, b: usize) -> bool {
    a < m && b < m && ((a + 1) % m == b || (b + 1) % m == a)
}

/// Position (unit frame) of a key used by leaf mesh `cm`.
#[inline]
pub(crate) fn key_pos_in(tree: &Tree, cm: &CellMesh, k: Key) -> P2 {
    match key_kind(k) {
        KeyKind::Local(_, i) => cm.extra[i as usize],
        _ => tree.key_pos(k),
    }
}

#[cfg(test)]
mod tests {
    use super::polygon::tests::area;
    use super::*;

    /// Side edges cut into many pieces at once give the tree that halving them pass after
    /// pass gives: the same splits, leaves and perimeter nodes, at the same places (a disk
    /// in a square, both meshed, under an area bound that cuts the cell sides into eight:
    /// sides with curve crossings at their ends, chords split on the curve, leaves of four
    /// sizes).
    #[test]
    fn sides_cut_at_once_are_those_halved_pass_after_pass() {
        use crate::model::{Mcp, ModelBuilder};
        use crate::quadtree::PartitionOptions;
        let mut b = ModelBuilder::new();
        let (outer, vs) = crate::testutil::square(&mut b, 0.0, 1.0);
        let disk = b.circle(P2::new(0.45, 0.55), 0.27);
        b.face(outer, vec![disk.clone()]);
        b.face(disk, vec![]);
        b.vertex_attrs(vs[0]).mcp = Some(Mcp::Depth(6));
        let m = b.build().unwrap();
        let popts = PartitionOptions {
            default_face_mcp: Some(Mcp::Depth(3)),
            default_edge_mcp: Some(Mcp::Depth(5)),
            ..Default::default()
        };
        let mut at_once = Tree::build(&m, &popts, false).unwrap();
        let kept = |_: Label| true;
        at_once.materialise_meshed_blocks(&kept);
        let mut halved = at_once.clone();
        let ropts = RefineOptions {
            max_area: Some(1e-5),
            ..RefineOptions::default()
        };
        let made = presplit(&mut at_once, &ropts, &kept, refine::MAX_PARTS);
        let made_halving = presplit(&mut halved, &ropts, &kept, 2);
        assert!(made.0 > 2000 && made.1 > 50, "{made:?} splits");
        assert_eq!(made, made_halving);
        let leaves = at_once.leaves();
        assert_eq!(leaves, halved.leaves());
        let perimeter = |t: &Tree, c: u32| {
            let mut s = Vec::new();
            t.perimeter_slots(c, &mut s);
            s.iter().map(|s| (s.pos, s.along)).collect::<Vec<_>>()
        };
        for c in leaves {
            assert_eq!(perimeter(&at_once, c), perimeter(&halved, c), "leaf {c}");
        }
    }

    #[test]
    fn templates_cover_the_cell() {
        // every mask of midpoints on the unit cell: counts and total area
        let pos = [
            P2::new(0.0, 0.0),
            P2::new(0.5, 0.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, 0.5),
            P2::new(1.0, 1.0),
            P2::new(0.5, 1.0),
            P2::new(0.0, 1.0),
            P2::new(0.0, 0.5),
            P2::new(0.5, 0.5),
        ];
        for mask in 0u32..16 {
            let mut ring: [Option<u32>; 8] = [None; 8];
            for k in 0..4 {
                ring[2 * k] = Some(2 * k as u32);
                if mask & (1 << k) != 0 {
                    ring[2 * k + 1] = Some(2 * k as u32 + 1);
                }
            }
            let mut tris = Vec::new();
            template(&ring, 8, |t| tris.push(t));
            assert_eq!(tris.len() as u32, template_count(mask.count_ones()));
            let total: f64 = tris.iter().map(|&t| area(t, &pos)).sum();
            assert!(tris.iter().all(|&t| area(t, &pos) > 0.0), "mask {mask}");
            assert!((total - 1.0).abs() < 1e-15, "mask {mask}");
        }
    }
}
