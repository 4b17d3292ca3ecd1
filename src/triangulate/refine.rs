//! Quality refinement of a leaf: Delaunay refinement (Ruppert 1995, Chew 1993; as in
//! Shewchuk's Triangle) inside one cell of the partition. The thesis's successive
//! triangulation may be a Delaunay refinement (§2.1.2.2); here it is the last step of the
//! quality work (DESIGN "Quality is decided on the partition"): after merging, a leaf whose
//! triangulation still has an angle below the bound is refined locally, and only there.
//!
//! # One round in one leaf
//!
//! The leaf's perimeter, chords and interior nodes are fixed for the round. Repeatedly, the
//! worst triangle inside the leaf with an angle below [`RefineOptions::min_angle`] is taken
//! (smallest angle first, ties by its nodes, so the result is deterministic):
//!
//! * if its smallest angle lies between two constraint segments (chords or cell sides) it
//!   is an *input angle* — a sharp corner of the drawing, or a curve crossing a cell side at
//!   a small angle — and is left as it is (Triangle does the same with small input
//!   angles; counted in [`LeafRefinement::input_angle`]);
//! * if its circumcentre lies in the diametral circle of a constraint segment, or outside
//!   the leaf, the segment must be split first: a chord at its curve's parameter midpoint,
//!   a perimeter edge at its middle. Both are requests ([`Split`]) carried out between
//!   rounds on the whole tree, so that a cell side is split once for both leaves sharing
//!   it, and a chord's new node is an ordinary node on its curve;
//! * otherwise the circumcentre is inserted as a Steiner point (a node local to the leaf).
//!
//! The leaf's mesh and its labels are then read from the refined triangulation itself
//! ([`super::cdt_mesh`]), not from a second one of the same points.
//!
//! # Limits
//!
//! A leaf inserts at most `64 + 8 n` points per round (`n` the nodes it starts with), and
//! never refines a triangle with an edge shorter than [`SIZE_FLOOR`] of the leaf's side nor
//! splits a segment into halves shorter than that, so a round always ends and the
//! refinement cannot run away near small angles between constraints (Ruppert's algorithm
//! is only guaranteed to end where those are at least 60°); what is left is counted.
//!
//! # Plain leaves
//!
//! A leaf with no chord and no interior node, its label kept and its perimeter nodes on its
//! box's sides and on a fine dyadic grid, is refined in its own frame (its lower-left
//! corner the origin), and its outcome is remembered for the next leaf with the same
//! perimeter ([`super::plain`]); every other leaf is refined here, in the unit frame.
//!
//! # Rounds
//!
//! [`crate::triangulate::triangulate_tree`] triangulates every leaf (in parallel), applies
//! all requested splits in a fixed order, and repeats until no leaf asks for one or the
//! round limit is reached; without an area bound, also once a round after the first
//! [`MIN_ROUNDS`] removes less than [`STALL_FRACTION`] of the triangles below the bound
//! (the count is a sum over the leaves, so it does not depend on the threads). Leaves depend only on their own perimeter and content, and the
//! splits are applied sequentially in leaf order, so the result is the same for any number
//! of threads. Guarantee: every triangle the refinement did not leave for one of the
//! counted reasons has all angles at least `min_angle`; the mesh stays conforming (sides
//! are split for both neighbours), and every node on a model curve lies on the curve.

use super::{cdt_mesh, CellMesh, TriangulateError};
use crate::geometry::point_in_polygon;
use crate::quadtree::{local_key, special_key, Key, Slot, Tree};
use crate::quality::min_angle;
use qdconvert_geom::P2;
use serde::{Deserialize, Serialize};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashSet;

/// Smallest edge the refinement makes, as a fraction of the leaf's side: triangles with a
/// shorter edge are not refined and segments are not split below it. This bounds the work
/// near small angles between constraints (two curves meeting, a curve crossing a cell side
/// at a shallow angle), where Delaunay refinement would otherwise split without end.
pub(crate) const SIZE_FLOOR: f64 = 1.0 / 32.0;

/// Fewest rounds of side and chord splits with an area bound: a small bound asks for
/// splits a level finer each round across the whole mesh (the disk at `--max-area 1e-6`
/// needs 19; at 16 it left 1 156 triangles below 28°, 714 after the repair, at 5.71°).
pub const AREA_ROUNDS: u32 = 48;

/// Rounds of splits always run (without an area bound). After them the rounds stop once
/// one removes less than [`STALL_FRACTION`] of the triangles below the bound over the tree:
/// from there on the splits mostly run down to the size floor beside small input angles,
/// making more triangles below the bound than they mend (the 2 000-trace board at 20°:
/// 78 767 below after round 0, 25 048 after round 4, 24 776 after 5, then up to 30 180 after
/// 16), and the local repair ([`crate::repair`]) mends the rest with fewer triangles.
pub const MIN_ROUNDS: u32 = 4;

/// See [`MIN_ROUNDS`]: a round that removes less than this share of the triangles below
/// the bound is the last.
pub const STALL_FRACTION: f64 = 1.0 / 32.0;

/// Options of the quality refinement. Defaults in brackets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineOptions {
    /// Triangles with an angle below this (degrees) are refined; 0 turns the refinement
    /// off [20]. Above about 30° the refinement may not end before its limits.
    pub min_angle: f64,
    /// Most rounds of side and chord splits [16; with an area bound at least
    /// [`AREA_ROUNDS`]]; without an area bound they stop earlier when they stall (see
    /// [`MIN_ROUNDS`]).
    pub max_rounds: u32,
    /// After the mesh is assembled, remesh small patches across cell sides around the
    /// triangles still below the bound ([`crate::repair`]) [on].
    pub repair: bool,
    /// Largest triangle area, model units squared (`--max-area`) [none]: larger triangles
    /// are refined like those below the angle bound, and the partition's cells in meshed
    /// regions are kept no wider than [`AREA_CELLS`] equilateral sides of this area (eq. 2.2,
    /// `l_t = √(4/√3 · A_max)`), so that the bound can be met inside every cell.
    pub max_area: Option<f64>,
    /// Largest triangle area as a fraction of its cell's area (`--rel-area`; thesis Fig. 3.25
    /// uses 0.1) [none].
    pub rel_area: Option<f64>,
}

/// Cells in meshed regions are at most this many sides `l_t` of the equilateral triangle of
/// area `max_area` wide: the refinement's size floor ([`SIZE_FLOOR`], 1/32 of the cell) then
/// stays below the triangles the bound asks for, and a cell's Steiner points stay within its
/// point limit.
pub const AREA_CELLS: f64 = 8.0;

/// `l_t` of eq. 2.2: the side of the equilateral triangle of area `a`.
pub fn equilateral_side(a: f64) -> f64 {
    (4.0 / 3f64.sqrt() * a).sqrt()
}

/// The area bound of a triangle by the cell it lies in (see [`RefineOptions::max_area`] and
/// [`RefineOptions::rel_area`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AreaBound {
    /// Absolute bound.
    pub max: Option<f64>,
    /// Bound relative to the cell's area.
    pub rel: Option<f64>,
    /// Side of the root cell.
    pub root: f64,
}

impl AreaBound {
    /// The bound of `opts` in model units, for a root cell of side `root` (where the mesh
    /// is repaired).
    pub fn model(opts: &RefineOptions, root: f64) -> AreaBound {
        AreaBound {
            max: opts.max_area,
            rel: opts.rel_area,
            root,
        }
    }

    /// The bound of `opts` in the unit frame of `tree`'s root cell (where leaves are
    /// triangulated).
    pub fn unit(opts: &RefineOptions, tree: &Tree) -> AreaBound {
        let s = tree.frame.side;
        AreaBound {
            max: opts.max_area.map(|a| a / s / s),
            rel: opts.rel_area,
            root: 1.0,
        }
    }

    /// True when there is a bound.
    pub fn active(&self) -> bool {
        self.max.is_some() || self.rel.is_some()
    }

    /// The largest area in a cell of side `side` (infinite without a bound).
    pub fn for_side(&self, side: f64) -> f64 {
        let a = self.max.unwrap_or(f64::INFINITY);
        self.rel.map_or(a, |r| a.min(r * side * side))
    }

    /// The largest area in leaf `c` of `tree` (this bound in the unit frame): its side's,
    /// or the faces' own bound there where that is smaller ([`Tree::leaf_face_area`]).
    pub fn for_leaf(&self, tree: &Tree, c: u32) -> f64 {
        self.for_side(tree.cell_box(c).size().x)
            .min(tree.leaf_face_area(c))
    }

    /// The largest area in a cell at `depth`.
    pub fn at_depth(&self, depth: u8) -> f64 {
        self.for_side(self.root / f64::from(1u32 << depth.min(30)))
    }
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            min_angle: 20.0,
            max_rounds: 16,
            repair: true,
            max_area: None,
            rel_area: None,
        }
    }
}

impl RefineOptions {
    /// No refinement.
    pub fn off() -> Self {
        RefineOptions {
            min_angle: 0.0,
            max_rounds: 0,
            repair: false,
            max_area: None,
            rel_area: None,
        }
    }

    /// True when the leaves are refined at all (by angle or by area).
    pub fn active(&self) -> bool {
        self.min_angle > 0.0 || self.max_area.is_some() || self.rel_area.is_some()
    }

    /// Checks the bounds: an angle in `[0, 40]` degrees, a positive finite area, a relative
    /// area in `(0, 1]`.
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..=40.0).contains(&self.min_angle) {
            return Err(format!(
                "minimum angle {}° is outside [0, 40]",
                self.min_angle
            ));
        }
        if let Some(a) = self.max_area {
            if !(a > 0.0 && a.is_finite()) {
                return Err(format!("maximum area {a} is not a positive finite area"));
            }
        }
        if let Some(r) = self.rel_area {
            if !(r > 0.0 && r <= 1.0) {
                return Err(format!("relative area {r} is outside (0, 1]"));
            }
        }
        Ok(())
    }
}

/// A split a leaf asks for, carried out between rounds (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Split {
    /// The perimeter edge `edge`, cut into `parts` equal pieces (a power of two: 2 for a
    /// split at its middle, more for the splits to `l_t` made at once before the
    /// refinement).
    Side { edge: SideEdge, parts: u32 },
    /// The chord of edge `edge` from special node `a` to `b` in leaf `leaf` (cell index).
    Chord {
        leaf: u32,
        edge: u32,
        a: u32,
        b: u32,
    },
}

/// A perimeter edge on a grid line, as a split names it: between two consecutive perimeter
/// nodes `ends` at `pos` of leaf `leaf` (the leaf that asks; from it the leaves at the new
/// nodes are sought), on the grid line `axis = line`, from place `along[0]` to `along[1]`
/// on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SideEdge {
    /// The leaf that asks (cell index).
    pub leaf: u32,
    /// The grid line: 0 for `x = line`, 1 for `y = line`.
    pub axis: u8,
    /// Its coordinate.
    pub line: f64,
    /// The ends' places along it.
    pub along: [f64; 2],
    /// The ends.
    pub ends: [Key; 2],
    /// Their positions.
    pub pos: [P2; 2],
}

impl SideEdge {
    /// The edge of leaf `leaf` from perimeter slot `s` to the next one, `t`.
    pub fn of(leaf: u32, s: &Slot, t: &Slot) -> SideEdge {
        SideEdge {
            leaf,
            axis: s.axis,
            line: s.line,
            along: [s.along, s.next_along],
            ends: [s.key, t.key],
            pos: [s.pos, t.pos],
        }
    }

    /// The places along the line it spans, smaller first.
    pub fn span(&self) -> (f64, f64) {
        (
            self.along[0].min(self.along[1]),
            self.along[0].max(self.along[1]),
        )
    }
}

/// What the refinement did in one leaf.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LeafRefinement {
    /// Steiner points inserted.
    pub steiner: u32,
    /// Bad triangles left at an input angle.
    pub input_angle: u32,
    /// Bad triangles left waiting for a split.
    pub waiting: u32,
    /// True when the leaf reached its point limit.
    pub capped: bool,
    /// Bad triangles left at the size floor.
    pub small: u32,
    /// Kept triangles of the leaf's outcome with an angle below the bound
    /// ([`crate::triangulate::triangulate_tree`] stops the rounds when their sum over the
    /// tree stops falling).
    pub below: u32,
}

/// What the refinement did over the whole tree.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefineReport {
    /// The angle bound, degrees (0: off).
    pub min_angle: f64,
    /// Rounds run.
    pub rounds: u32,
    /// Leaves refined.
    pub leaves: usize,
    /// Steiner points inside leaves.
    pub steiner: usize,
    /// Cell sides split (for both leaves sharing them).
    pub side_splits: usize,
    /// Chords split at their curve's midpoint.
    pub chord_splits: usize,
    /// Triangles below the bound left at input angles (sharp corners, curves crossing a
    /// cell side at a small angle).
    pub left_input_angle: usize,
    /// Triangles below the bound left because the round or point limit was reached.
    pub left_at_limit: usize,
    /// True when the refined mesh was worse (more triangles below the bound, or a smallest
    /// angle less than half as large) than the unrefined one, which was kept instead (never
    /// with an area bound, which the unrefined mesh would break).
    pub rolled_back: bool,
    /// The absolute area bound, model units squared (`null`: none).
    #[serde(default)]
    pub max_area: Option<f64>,
    /// The relative area bound (`null`: none).
    #[serde(default)]
    pub rel_area: Option<f64>,
    /// Triangles left above their area bound (by the leaves' point or size limits).
    #[serde(default)]
    pub left_above_area: usize,
}

/// Refines the triangulation `base` of leaf `c` (at position `pos`): returns the refined
/// mesh and the splits it asks for (module doc).
pub(crate) fn refine_leaf(
    tree: &Tree,
    pos: u32,
    c: u32,
    base: CellMesh,
    opts: &RefineOptions,
    kept: &(dyn Fn(crate::quadtree::Label) -> bool + Sync),
) -> Result<(CellMesh, Vec<Split>, LeafRefinement), TriangulateError> {
    let theta = opts.min_angle;
    let mut stats = LeafRefinement::default();
    if !opts.active() && !tree.has_face_area() {
        return Ok((base, Vec::new(), stats));
    }
    // the leaf's points are in the root's unit frame
    let amax = AreaBound::unit(opts, tree).for_leaf(tree, c);
    let origin = P2::new(0.0, 0.0);
    let (bad, below) = to_refine(tree, &base, origin, theta, amax, kept);
    stats.below = below;
    if !bad {
        return Ok((base, Vec::new(), stats));
    }
    let mut slots: Vec<Slot> = Vec::with_capacity(16);
    tree.perimeter_slots(c, &mut slots);
    let chords = tree.chords(c);
    let interior = tree.interior_nodes(c);
    let label = tree.cells[c as usize].label;
    let leaf = Leaf {
        tree,
        c,
        origin,
        slots: &slots,
        chords: &chords,
        interior: &interior,
        label,
        theta,
        amax,
    };
    let (mesh, splits, mut st) = leaf.refine(&base, pos, kept)?;
    st.below = stats.below;
    let Some(mesh) = mesh else {
        return Ok((base, splits, st));
    };
    st.below = super::angle_score(tree, std::iter::once(&mesh), theta, kept).0 as u32;
    Ok((mesh, splits, st))
}

/// Whether the leaf mesh `base` has a kept triangle to refine, and how many are below the
/// angle bound, its points taken relative to `origin`.
pub(crate) fn to_refine(
    tree: &Tree,
    base: &CellMesh,
    origin: P2,
    theta: f64,
    amax: f64,
    kept: &(dyn Fn(crate::quadtree::Label) -> bool + Sync),
) -> (bool, u32) {
    let sin2_theta = theta.to_radians().sin().powi(2);
    let (mut bad, mut below) = (false, 0);
    for (t, &l) in base.tris.iter().zip(&base.labels) {
        if !kept(l) {
            continue;
        }
        let ps = t.map(|k| super::key_pos_in(tree, base, k) - origin);
        // an angle below the bound, or an area above it
        let low = !surely_not_below(ps, sin2_theta) && min_angle(ps[0], ps[1], ps[2]) < theta;
        bad |= low || crate::geometry::tri_area(ps[0], ps[1], ps[2]).abs() > amax;
        below += low as u32;
    }
    (bad, below)
}

/// A leaf to refine and what it holds, its points taken relative to `origin`: the origin
/// of the unit frame, or the lower-left corner of a leaf without chords and interior nodes
/// ([`super::plain`]; chords and interior nodes are read from the tree in the unit frame,
/// so no other leaf may take another origin).
pub(crate) struct Leaf<'a> {
    /// The tree.
    pub tree: &'a Tree,
    /// The leaf's cell.
    pub c: u32,
    /// The origin its points are taken relative to.
    pub origin: P2,
    /// Its perimeter.
    pub slots: &'a [Slot],
    /// Its chords.
    pub chords: &'a [crate::quadtree::Piece],
    /// Its interior nodes.
    pub interior: &'a [u32],
    /// Its label.
    pub label: crate::quadtree::Label,
    /// The angle bound, degrees.
    pub theta: f64,
    /// Its area bound, unit frame.
    pub amax: f64,
}

impl Leaf<'_> {
    /// The refinement of the leaf's mesh `base` (module doc), the leaf at position `pos`
    /// (which names its Steiner points): the refined mesh, its Steiner points relative to
    /// the origin, or `None` when `base` stands, and the splits asked for (their `pos`
    /// relative to the origin, their keys and grid places those of the tree).
    #[allow(clippy::type_complexity)]
    pub(crate) fn refine(
        &self,
        base: &CellMesh,
        pos: u32,
        kept: &(dyn Fn(crate::quadtree::Label) -> bool + Sync),
    ) -> Result<(Option<CellMesh>, Vec<Split>, LeafRefinement), TriangulateError> {
        let Leaf {
            tree,
            c,
            origin,
            slots,
            chords,
            interior,
            label,
            theta,
            amax,
        } = *self;
        debug_assert!(
            origin == P2::new(0.0, 0.0) || (chords.is_empty() && interior.is_empty()),
            "only a leaf without chords and interior nodes is refined in its own frame"
        );
        let mut stats = LeafRefinement::default();
        let sin2_theta = theta.to_radians().sin().powi(2);
        // the region (label) of a point of the leaf, from the unrefined triangulation
        let base_tris: Vec<([P2; 3], crate::quadtree::Label)> = base
            .tris
            .iter()
            .zip(&base.labels)
            .map(|(t, &l)| (t.map(|k| super::key_pos_in(tree, base, k) - origin), l))
            .collect();
        // (a point the scan asks about is inside the leaf's polygon, which the unrefined
        // triangles cover: where all of them are kept, so is it)
        let all_kept = base.labels.iter().all(|&l| kept(l));
        let kept_at = |p: P2| {
            all_kept
                || base_tris.iter().any(|(t, l)| {
                    kept(*l)
                        && crate::predicates::orient(t[0], t[1], p) >= 0.0
                        && crate::predicates::orient(t[1], t[2], p) >= 0.0
                        && crate::predicates::orient(t[2], t[0], p) >= 0.0
                })
        };
        let perim: Vec<(Key, P2)> = slots.iter().map(|s| (s.key, s.pos - origin)).collect();
        let poly: Vec<P2> = perim.iter().map(|e| e.1).collect();
        // the same polygon without the nodes strictly inside its straight runs, for the point
        // tests (the same answers in fewer steps: a refined cell's sides hold many nodes)
        let outline = crate::geometry::without_straight_vertices(&poly);
        let outline: &[P2] = outline.as_deref().unwrap_or(&poly);
        let m = perim.len();
        // the points: perimeter, interior nodes (then Steiner points)
        let mut pts: Vec<P2> = poly.clone();
        pts.extend(interior.iter().map(|&n| tree.nodes[n as usize] - origin));
        let index = |n: u32| {
            let k = special_key(n);
            perim
                .iter()
                .position(|e| e.0 == k)
                .or_else(|| interior.iter().position(|&x| x == n).map(|i| m + i))
        };
        // constraint segments: perimeter edges, then the chords that are not one of them (a
        // chord that became the side between two leaves is split as that side, for both)
        let mut segs: Vec<[usize; 2]> = (0..m).map(|i| [i, (i + 1) % m]).collect();
        let mut seg_chord: Vec<usize> = Vec::new();
        // each chord's ends as point indices (for the mesh at the end)
        let mut chord_ends: Vec<[usize; 2]> = Vec::with_capacity(chords.len());
        for (ci, ch) in chords.iter().enumerate() {
            let (Some(a), Some(b)) = (index(ch.a), index(ch.b)) else {
                return Ok((None, Vec::new(), stats));
            };
            chord_ends.push([a, b]);
            if !super::perimeter_edge(m, a, b) {
                segs.push([a, b]);
                seg_chord.push(ci);
            }
        }
        let mut constraint: HashSet<(usize, usize)> = HashSet::new();
        for s in &segs {
            constraint.insert((s[0].min(s[1]), s[0].max(s[1])));
        }
        let vertices: Vec<Point2<f64>> = pts.iter().map(|p| Point2::new(p.x, p.y)).collect();
        let edges: Vec<[usize; 2]> = segs
            .iter()
            .filter(|s| s[0] != s[1])
            .copied()
            .collect::<HashSet<_>>()
            .into_iter()
            .collect::<Vec<_>>();
        let mut edges = edges;
        edges.sort_unstable();
        let mut conflict = false;
        let Ok(mut cdt) = ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(
            vertices,
            edges,
            |_| conflict = true,
        ) else {
            return Ok((None, Vec::new(), stats));
        };
        if conflict || cdt.num_vertices() != pts.len() {
            return Ok((None, Vec::new(), stats));
        }
        let cap = 64 + 8 * pts.len();
        let floor = tree.cell_box(c).size().x * SIZE_FLOOR;
        let mut steiner: Vec<P2> = Vec::new();
        let mut splits: Vec<Split> = Vec::new();
        let mut skip: HashSet<[usize; 3]> = HashSet::new();
        'rounds: loop {
            // every bad triangle inside the leaf that is not set aside, worst first; each is
            // handled if it is still a triangle when its turn comes, then the leaf is scanned
            // again
            let mut bad: Vec<Bad> = Vec::new();
            for f in cdt.inner_faces() {
                let vs = f.vertices();
                let idx = vs.map(|v| v.fix().index());
                let ps = vs.map(|v| {
                    let p = v.position();
                    P2::new(p.x, p.y)
                });
                let big = crate::geometry::tri_area(ps[0], ps[1], ps[2]).abs() > amax;
                if !big && surely_not_below(ps, sin2_theta) {
                    continue;
                }
                let ang = min_angle(ps[0], ps[1], ps[2]);
                if !(ang < theta || big) {
                    continue;
                }
                let mut key = idx;
                key.sort_unstable();
                if skip.contains(&key) {
                    continue;
                }
                let centroid = P2::new(
                    (ps[0].x + ps[1].x + ps[2].x) / 3.0,
                    (ps[0].y + ps[1].y + ps[2].y) / 3.0,
                );
                if point_in_polygon(centroid, outline) && kept_at(centroid) {
                    // angles first (smallest first), then areas (largest first)
                    let order = if ang < theta {
                        ang
                    } else {
                        theta
                            + 1.0
                                / (1.0
                                    + crate::geometry::tri_area(ps[0], ps[1], ps[2]).abs() / amax)
                    };
                    bad.push((order, key, idx, ps, ang));
                }
            }
            if bad.is_empty() {
                break;
            }
            bad.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            let mut inserted = false;
            'batch: for (_, key, idx, ps, ang) in bad {
                if steiner.len() >= cap {
                    stats.capped = true;
                    break 'rounds;
                }
                if !is_face(&cdt, idx) {
                    continue 'batch;
                }
                // the corner with the smallest angle, and whether both its sides are constraints
                // (spade numbers the bulk-loaded points in input order, inserted ones after them)
                let (apex, others) = smallest_corner(ps);
                let (ia, ib, ic) = (idx[apex], idx[others.0], idx[others.1]);
                let is_c = |u: usize, v: usize| constraint.contains(&(u.min(v), u.max(v)));
                // (the angle the scan measured: the triangle is the same)
                let sharp = ang < theta;
                let big = crate::geometry::tri_area(ps[0], ps[1], ps[2]).abs() > amax;
                if sharp && !big && is_c(ia, ib) && is_c(ia, ic) {
                    skip.insert(key);
                    stats.input_angle += 1;
                    continue 'batch;
                }
                let Some(cc) = circumcentre(ps) else {
                    skip.insert(key);
                    continue 'batch;
                };
                let mut wanted: Vec<usize> = segs
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| {
                        let (u, w) = (pts[s[0]], pts[s[1]]);
                        s[0] != s[1] && (cc - u).dot(cc - w) < 0.0
                    })
                    .map(|(i, _)| i)
                    .collect();
                if wanted.is_empty() && !point_in_polygon(cc, outline) {
                    // outside without encroaching: the perimeter edge between the triangle and cc
                    let from = P2::new(
                        (ps[0].x + ps[1].x + ps[2].x) / 3.0,
                        (ps[0].y + ps[1].y + ps[2].y) / 3.0,
                    );
                    if let Some(i) = (0..m).find(|&i| {
                        let (u, w) = (poly[i], poly[(i + 1) % m]);
                        crate::predicates::segments_conflict(from, cc, u, w)
                    }) {
                        wanted.push(i);
                    }
                }
                // a triangle above the area bound whose circumcentre cannot go in (it encroaches
                // a segment or lies outside the leaf) gets its centroid: always inside it and the
                // leaf, so the bound is met within the round, without waiting for splits (the
                // sides and chords were split to l_t before, so this is rare)
                let cc = if big && !wanted.is_empty() {
                    wanted.clear();
                    P2::new(
                        (ps[0].x + ps[1].x + ps[2].x) / 3.0,
                        (ps[0].y + ps[1].y + ps[2].y) / 3.0,
                    )
                } else {
                    cc
                };
                if wanted
                    .iter()
                    .any(|&i| pts[segs[i][0]].dist(pts[segs[i][1]]) < 2.0 * floor)
                {
                    // a split would go below the floor
                    skip.insert(key);
                    stats.small += 1;
                    continue 'batch;
                }
                if !wanted.is_empty() {
                    for i in wanted {
                        let split = if i < m {
                            let j = (i + 1) % m;
                            let s = &slots[i];
                            Split::Side {
                                // (the positions relative to the origin)
                                edge: SideEdge {
                                    pos: [poly[i], poly[j]],
                                    ..SideEdge::of(c, s, &slots[j])
                                },
                                parts: 2,
                            }
                        } else {
                            let ch = &chords[seg_chord[i - m]];
                            Split::Chord {
                                leaf: c,
                                edge: ch.edge,
                                a: ch.a,
                                b: ch.b,
                            }
                        };
                        if !splits.contains(&split) {
                            splits.push(split);
                        }
                    }
                    skip.insert(key);
                    stats.waiting += 1;
                    continue 'batch;
                }
                let before = cdt.num_vertices();
                if cdt.insert(Point2::new(cc.x, cc.y)).is_err() || cdt.num_vertices() == before {
                    skip.insert(key);
                    continue 'batch;
                }
                steiner.push(cc);
                inserted = true;
            }
            if !inserted {
                break;
            }
        }
        stats.steiner = steiner.len() as u32;
        if steiner.is_empty() {
            return Ok((None, splits, stats));
        }
        // the mesh of the refined triangulation, its Steiner points named after the leaf at
        // `pos` (spade numbers the vertices in the order they went in: the perimeter, the
        // interior nodes, then the Steiner points, only those it took)
        debug_assert_eq!(cdt.num_vertices(), pts.len() + steiner.len());
        let keys: Vec<Key> = perim
            .iter()
            .map(|e| e.0)
            .chain(interior.iter().map(|&n| special_key(n)))
            .chain((0..steiner.len() as u32).map(|k| local_key(pos, k)))
            .collect();
        let mesh = cdt_mesh(
            tree,
            c,
            &cdt,
            &keys,
            &perim,
            chords,
            &chord_ends,
            label,
            &steiner,
        )?;
        Ok((Some(mesh), splits, stats))
    }
}

/// True when the smallest angle of triangle `ps` is surely not below the bound whose sine
/// squared is `sin2_theta` (an angle below 90°): the sine of the smallest angle, between
/// the two longer sides, is above the bound's by a margin far wider than the rounding of
/// either computation, so [`min_angle`] would not find it below either. False when it
/// cannot tell (then [`min_angle`] decides): the scan of a leaf's triangles takes no
/// trigonometry for the triangles that are fine.
fn surely_not_below(ps: [P2; 3], sin2_theta: f64) -> bool {
    smallest_sin2(ps) > sin2_theta * (1.0 + SIN2_MARGIN)
}

/// The relative margin by which the sines squared of two smallest angles
/// ([`smallest_sin2`]) must differ for their order to be that of the angles as
/// [`min_angle`] measures them: far wider than the rounding of either computation.
pub(crate) const SIN2_MARGIN: f64 = 1e-6;

/// The sine squared of the smallest angle of triangle `ps`, between its two longer sides:
/// it grows with the angle (the smallest angle is at most 60°), and takes no trigonometry.
/// Not a number for a triangle with a side of length zero.
pub(crate) fn smallest_sin2(ps: [P2; 3]) -> f64 {
    let e = [ps[1] - ps[0], ps[2] - ps[1], ps[0] - ps[2]];
    let l = e.map(|v| v.dot(v));
    // the shortest side is opposite the smallest angle
    let k = if l[0] <= l[1] && l[0] <= l[2] {
        0
    } else if l[1] <= l[2] {
        1
    } else {
        2
    };
    let cross = e[0].cross(e[1]);
    let (l1, l2) = (l[(k + 1) % 3], l[(k + 2) % 3]);
    cross * cross / (l1 * l2)
}

/// Most pieces [`long_segments`] cuts a perimeter edge into at once before the refinement
/// (as many as eight passes of halvings make).
pub(crate) const MAX_PARTS: u32 = 256;

/// With an area bound, the perimeter edges and chords (straight or curved) of leaf `c`
/// longer than the side `l_t` of the equilateral triangle of the leaf's largest area (eq.
/// 2.2), as splits: the refinement's Steiner points then fall inside the leaf instead of
/// encroaching its segments round after round. A side is split for both leaves that share
/// it, into as many equal pieces (a power of two, at most `max_parts`) as bring them to
/// `l_t`; a chord at its middle (its halves are asked for again in the next pass); a chord
/// that is a side of the leaf's polygon only as that side.
pub(crate) fn long_segments(
    tree: &Tree,
    c: u32,
    bound: &AreaBound,
    max_parts: u32,
    out: &mut Vec<Split>,
) {
    let lt = equilateral_side(bound.for_leaf(tree, c));
    if !lt.is_finite() {
        return;
    }
    let mut slots: Vec<Slot> = Vec::with_capacity(16);
    tree.perimeter_slots(c, &mut slots);
    let m = slots.len();
    for i in 0..m {
        let (s, t) = (&slots[i], &slots[(i + 1) % m]);
        let len = s.pos.dist(t.pos);
        if len > lt {
            // as many halvings as bring the pieces to `l_t`, at once
            let mut parts = 2u32;
            while len / f64::from(parts) > lt && parts < max_parts {
                parts *= 2;
            }
            out.push(Split::Side {
                edge: SideEdge::of(c, s, t),
                parts,
            });
        }
    }
    let on_perimeter = |a: Key, b: Key| {
        (0..m).any(|i| {
            let (s, t) = (slots[i].key, slots[(i + 1) % m].key);
            (s, t) == (a, b) || (s, t) == (b, a)
        })
    };
    for ch in tree.chords(c) {
        // a chord that became the side between two leaves is split as that side (above),
        // for both: split as a chord, in this leaf only, the perimeter would keep the
        // whole edge beside its pieces (a flat triangle between them)
        if on_perimeter(special_key(ch.a), special_key(ch.b)) {
            continue;
        }
        if tree.nodes[ch.a as usize].dist(tree.nodes[ch.b as usize]) > lt {
            out.push(Split::Chord {
                leaf: c,
                edge: ch.edge,
                a: ch.a,
                b: ch.b,
            });
        }
    }
}

/// A triangle below the bound: its smallest angle, its point indices sorted and in face
/// order, and its corners.
type Bad = (f64, [usize; 3], [usize; 3], [P2; 3], f64);

/// True when the points with indices `idx` still form a triangle of `cdt`.
pub(crate) fn is_face(
    cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    idx: [usize; 3],
) -> bool {
    use spade::handles::FixedVertexHandle;
    let h = idx.map(FixedVertexHandle::from_index);
    let Some(e) = cdt.get_edge_from_neighbors(h[0], h[1]) else {
        return false;
    };
    [e, e.rev()].iter().any(|e| {
        e.face()
            .as_inner()
            .is_some_and(|f| f.vertices().iter().any(|v| v.fix() == h[2]))
    })
}

/// The corner of triangle `ps` with the smallest angle (the first of equal ones), and the
/// other two.
///
/// As in [`crate::quality::min_angle`], only the corners whose opposite side is within a
/// millionth (in squared length) of the shortest are measured
/// ([`crate::quality::near_shortest`]), every corner when the smallest angle measured is
/// below [`crate::quality::SURE_ORDER_DEG`]: the others cannot be the smallest as measured,
/// so the corner is the one measuring all three gives ([`smallest_corner_of_all`]; a unit
/// test compares them).
pub(crate) fn smallest_corner(ps: [P2; 3]) -> (usize, (usize, usize)) {
    let ang = |k: usize| corner_angle(ps, k);
    // squared length of the side opposite each corner
    let opp = |k: usize| {
        let d = ps[(k + 2) % 3] - ps[(k + 1) % 3];
        d.dot(d)
    };
    let near = crate::quality::near_shortest([opp(0), opp(1), opp(2)]);
    let mut best: Option<(usize, f64)> = None;
    for k in (0..3).filter(|&k| near[k]) {
        let a = ang(k);
        if best.is_none_or(|(_, b)| a.total_cmp(&b).is_lt()) {
            best = Some((k, a));
        }
    }
    let k = match best {
        Some((k, a)) if a >= crate::quality::SURE_ORDER_DEG.to_radians() && a.is_finite() => k,
        _ => return smallest_corner_of_all(ps),
    };
    (k, ((k + 1) % 3, (k + 2) % 3))
}

/// The angle of triangle `ps` at corner `k`, radians.
fn corner_angle(ps: [P2; 3], k: usize) -> f64 {
    let (p, q, r) = (ps[k], ps[(k + 1) % 3], ps[(k + 2) % 3]);
    let (u, v) = (q - p, r - p);
    u.cross(v).abs().atan2(u.dot(v))
}

/// [`smallest_corner`] with every corner measured.
fn smallest_corner_of_all(ps: [P2; 3]) -> (usize, (usize, usize)) {
    let ang = |k: usize| corner_angle(ps, k);
    let k = (0..3)
        .min_by(|&a, &b| ang(a).total_cmp(&ang(b)))
        .unwrap_or(0);
    (k, ((k + 1) % 3, (k + 2) % 3))
}

/// Circumcentre of a triangle, `None` when it is degenerate.
pub(crate) fn circumcentre(ps: [P2; 3]) -> Option<P2> {
    let (a, b, c) = (ps[0], ps[1], ps[2]);
    let (bx, by) = (b.x - a.x, b.y - a.y);
    let (cx, cy) = (c.x - a.x, c.y - a.y);
    let d = 2.0 * (bx * cy - by * cx);
    if d == 0.0 {
        return None;
    }
    let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
    let ux = (cy * b2 - by * c2) / d;
    let uy = (bx * c2 - cx * b2) / d;
    let p = P2::new(a.x + ux, a.y + uy);
    (p.x.is_finite() && p.y.is_finite()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circumcentre_of_a_right_triangle_is_the_hypotenuse_midpoint() {
        let c = circumcentre([P2::new(0.0, 0.0), P2::new(2.0, 0.0), P2::new(0.0, 1.0)]).unwrap();
        assert!((c.x - 1.0).abs() < 1e-15 && (c.y - 0.5).abs() < 1e-15);
        assert!(circumcentre([P2::new(0.0, 0.0), P2::new(1.0, 0.0), P2::new(2.0, 0.0)]).is_none());
    }

    #[test]
    fn a_triangle_surely_not_below_the_bound_is_not_below_it() {
        // never a triangle min_angle puts below the bound; most of the others are told
        let mut u = crate::testutil::uniform(5);
        for theta in [20.0f64, 28.0, 33.8] {
            let s2 = theta.to_radians().sin().powi(2);
            let (mut told, mut fine) = (0, 0);
            for k in 0..100_000 {
                // some triangles a hair off the bound: an isosceles one with its apex angle at it
                let ps = if k % 10 == 0 {
                    let a = (theta + (u() - 0.5) * 1e-9).to_radians();
                    [
                        P2::new(0.0, 0.0),
                        P2::new(1.0, 0.0),
                        P2::new(a.cos(), a.sin()),
                    ]
                } else {
                    let s = 10f64.powf(-9.0 * u());
                    [0, 1, 2].map(|_| P2::new(s * u(), s * u()))
                };
                let below = min_angle(ps[0], ps[1], ps[2]) < theta;
                let sure = surely_not_below(ps, s2);
                assert!(!(sure && below), "{ps:?} at {theta}");
                if k % 10 != 0 && !below {
                    // (the triangles a hair off the bound are left to min_angle)
                    fine += 1;
                    told += usize::from(sure);
                }
            }
            assert!(
                told as f64 > 0.99 * fine as f64,
                "{told} of {fine} at {theta}"
            );
        }
    }

    #[test]
    fn smallest_corner_is_found() {
        let (k, _) = smallest_corner([P2::new(0.0, 0.0), P2::new(10.0, 0.0), P2::new(10.0, 1.0)]);
        assert_eq!(k, 0);
    }

    #[test]
    fn the_smallest_corner_from_the_shortest_side_is_that_of_all_three() {
        // random, isosceles within a hair, equilateral, needle and flat triangles
        let mut u = crate::testutil::uniform(7);
        let p = P2::new;
        let mut tris = vec![
            [p(0., 0.), p(1., 0.), p(0.5, 3f64.sqrt() / 2.)],
            [p(0., 0.), p(1., 0.), p(2., 0.)],
            [p(0., 0.), p(0., 0.), p(1., 1.)],
            [p(0., 0.), p(1., 0.), p(0.5, 1e-9)],
        ];
        for _ in 0..200_000 {
            let (a, b) = (p(u(), u()), p(u(), u()));
            tris.push([a, b, p(u(), u())]);
            let nudge = (u() - 0.5) * 10f64.powi(-(4 + (u() * 12.0) as i32));
            let m = a.mid(b);
            let h = u() * 3.0;
            tris.push([
                a,
                b,
                p(m.x + h * (a.y - b.y) + nudge, m.y + h * (b.x - a.x)),
            ]);
            let t = u();
            tris.push([
                a,
                b,
                p(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y) + nudge),
            ]);
            let w = crate::quality::SURE_ORDER_DEG.to_radians() * (0.5 + u()) * 0.5;
            tris.push([p(0., 0.), p(1., 0.), p(0.5 + nudge, w)]);
        }
        for ps in tris {
            for r in 0..3 {
                let q = [ps[r], ps[(r + 1) % 3], ps[(r + 2) % 3]];
                assert_eq!(smallest_corner(q), smallest_corner_of_all(q), "{q:?}");
            }
        }
    }
}
