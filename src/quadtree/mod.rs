//! Spatial partition: the 2:1-balanced quadtree of thesis §2.1.1 (Algorithms 1–3).
//!
//! ```text
//!   root cell = the square around the model, mapped to the unit frame [0,1]²
//!
//!   child numbering (Z order)      a leaf's perimeter (counter-clockwise)
//!   +-----+-----+                  TL ---- mT ---- TR
//!   |  2  |  3  |                   |               |
//!   | NW  | NE  |                  mL   sectant    mR     m* = hanging corners of
//!   +-----+-----+                   |   points      |          finer neighbours
//!   |  0  |  1  |                   |               |
//!   | SW  | SE  |                  BL ---- mB ---- BR
//!   +-----+-----+
//! ```
//!
//! # Mapping to the thesis
//!
//! * **Algorithm 1 (vertices), §2.1.1.4 (edges), §2.1.1.5 (faces)** — every leaf gets a
//!   required depth: the largest effective MCP (§2.1.1.2 inheritance: an entity takes the
//!   larger MCP of the higher-dimensional entities it bounds) of the vertices, edge pieces
//!   and refinement points it holds (closed containment), and of the face its interior
//!   belongs to. Leaves below it are split until none is. The result is the unique minimal
//!   2:1-balanced tree meeting every MCP, which is what the thesis's vertex-by-vertex
//!   insertion produces.
//! * **Algorithm 2 (subdivide)** — splitting a cell cuts each of its edge pieces with the two
//!   bisectors (first the vertical, then the horizontal), creating each crossing node once;
//!   the node lies exactly on the bisector (its coordinate along the axis is the bisector's,
//!   bit for bit), so both cells that share the bisector use the same point (the thesis's
//!   "sectant"). Nodes are unique by exact coordinates: a crossing that lands on a corner or
//!   a model vertex *is* that node.
//! * **Algorithm 3 (2:1 balance)** — before a cell is split, every edge-adjacent leaf larger
//!   than it is split first (recursively), so adjacent leaves never differ by more than one
//!   level.
//! * **Classification** (§2.1.1.5) — leaves with chords are boundary cells; the interior of
//!   every other leaf is labelled with the face (or the exterior) it lies in by propagating
//!   labels across shared sides from boundary cells, where a point on the shared side is
//!   located among the boundary cell's chords. Interior leaves are then refined to their
//!   face's MCP, and the loop repeats until stable.
//!
//! # Uniform blocks: the implicit part of the tree
//!
//! A leaf without content whose face asks for more depth is not split: it becomes a
//! *uniform block* — it stands for its complete subtree down to `target`, all of whose
//! (implicit) leaves are at that one depth. Balance is kept in terms of the implicit leaves:
//! a block's neighbours are refined until they are at least `target − 1` deep along its
//! sides, and a block is *expanded* (materialised one level: four blocks with the same
//! target) only where a neighbour or a split needs a finer implicit leaf. After the
//! partition, blocks that touch a node other than their implicit corners are expanded until
//! the leaf touching it is materialised, and four sibling blocks with the same label and
//! target merge into their parent, so the blocks are exactly the maximal uniform empty
//! subtrees of the final tree. The final tree — materialised leaves plus the implicit
//! leaves of the blocks — is the same unique minimal balanced tree; only its storage is
//! smaller: materialised cells grow with the boundary, not with the area.
//!
//! # Nodes
//!
//! A node is named by a [`Key`]: a grid point of the `2^max_depth` lattice (every cell
//! corner, never stored), a *special* node (model vertex, crossing, extra curve node; stored,
//! unique by exact coordinates, and the key of the grid point it may sit on), or a node
//! local to one leaf (a template centre). Special nodes on grid lines are registered per
//! line, so the perimeter of a materialised leaf is its corners, the midpoints of sides
//! whose neighbour is finer, and the registered special nodes on its sides, counter-clockwise.
//! Every node of the final tree lies in the half-open box `[x0, x1) × [y0, y1)` of exactly
//! one leaf (closed at the root's east and north sides): its *owner*, found by descending
//! the tree ([`Tree::find_leaf`]).
//!
//! # Extra subdivision (not in the thesis) and its guarantee
//!
//! A leaf is *simple* when: no edge piece starts and ends at the same node or on the same
//! cell side (unless it runs along that side); chords meet only at shared end nodes and
//! pass through no other node of the cell; no node of the cell lies between a curve piece
//! and its chord, and no chord crosses another piece's curve; every curve stays within
//! `chord_tolerance × side` of its chord; and at most one model vertex lies strictly inside.
//! Leaves that are not simple are split, up to `max_depth`. A leaf still not simple at
//! `max_depth` gets extra nodes on its curves (pieces split at interior parameters) until
//! it is, or the partition fails with [`PartitionError::TooFine`] naming the place.
//! Guarantee: after a successful partition, in every leaf the chords and the cell perimeter
//! form a planar straight-line graph whose faces are in one-to-one correspondence with the
//! pieces of model faces inside the cell, each labelled with its model face. Uniform blocks
//! hold no geometry at all: every implicit leaf is empty and lies in the block's face.

mod cell;
mod coincident;
pub mod cracks;
mod frame;
pub mod grading;
mod inherit;
mod key;
mod label;
pub mod merge;
mod partition;
mod registry;
mod simple;
mod split;
mod splits;

pub(crate) use cell::*;
pub use frame::Frame;
pub(crate) use frame::*;
use inherit::Effective;
pub(crate) use key::*;
pub use merge::{MergeMode, MergeOptions, MergeReport};
pub(crate) use registry::Slot;

use crate::model::{Mcp, Model};
use qdconvert_geom::{BBox, Curve, P2};

/// Options of the partition. Defaults in brackets.
#[derive(Clone, Debug, PartialEq)]
pub struct PartitionOptions {
    /// Deepest level any cell may reach [24]. At most 29.
    pub max_depth: u8,
    /// A curve may stray this far from its chord, as a fraction of the cell side, before the
    /// cell is split [0.25].
    pub chord_tolerance: f64,
    /// Space added around the model on each side of the root cell, as a fraction of the
    /// model's larger extent [0].
    pub margin: f64,
    /// MCP of every face that has none of its own [depth 0].
    pub default_face_mcp: Option<Mcp>,
    /// MCP of every edge that has none of its own [none].
    pub default_edge_mcp: Option<Mcp>,
    /// MCP of every vertex that has none of its own [none].
    pub default_vertex_mcp: Option<Mcp>,
    /// MCP of the exterior region, when it is meshed [depth 0].
    pub exterior_mcp: Option<Mcp>,
    /// Node merging on the finished partition (thesis §2.1.3, [`merge`]) [warp, m_t 0.3].
    pub merge: MergeOptions,
    /// Most cells (leaves and inner cells) the partition may make before it fails with
    /// [`PartitionError::TooManyCells`] [none; the engine sets four per triangle of its
    /// element budget], so that geometry needing refinement far beyond the budget (two
    /// curves a hair apart over a long run) fails in bounded time and memory instead of
    /// building the whole tree first.
    pub max_cells: Option<usize>,
    /// Largest side of a cell in a meshed region (every face, and the exterior when it is
    /// meshed), model units [none]: a floor under every face's MCP, set by the engine from
    /// an area bound of the refinement.
    pub max_cell: Option<f64>,
    /// The refinement bounds triangle areas (`--max-area`, `--rel-area`) [false; set by the
    /// engine]: warp merges then keep every chord off the cell sides (see [`merge`]), so that
    /// the refinement can split any chord to the bound's length.
    pub area_bounded: bool,
    /// Size grading [none]: with `Some(g)` (`g > 1`) a cell's side grows away from finer
    /// cells by at most a factor `g` per cell ([`grading`]); without it only the 2:1
    /// balance holds (a factor 2 from one cell to the next).
    pub grading: Option<f64>,
}

impl Default for PartitionOptions {
    fn default() -> Self {
        PartitionOptions {
            max_depth: 24,
            chord_tolerance: 0.25,
            margin: 0.0,
            default_face_mcp: None,
            default_edge_mcp: None,
            default_vertex_mcp: None,
            exterior_mcp: None,
            merge: MergeOptions::default(),
            max_cells: None,
            max_cell: None,
            area_bounded: false,
            grading: None,
        }
    }
}

/// Why a partition failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PartitionError {
    /// Geometry finer than the deepest allowed cell could not be separated.
    #[error(
        "geometry near ({x}, {y}) is too fine to separate at the maximum depth {depth} \
         (cell side {side:e}): {what}; heal the model or raise the maximum depth"
    )]
    TooFine {
        /// Location, model units.
        x: f64,
        /// Location, model units.
        y: f64,
        /// The depth reached.
        depth: u8,
        /// Cell side, model units.
        side: f64,
        /// What could not be resolved.
        what: String,
    },
    /// The partition reached its cell budget ([`PartitionOptions::max_cells`]).
    #[error(
        "the partition needs more than {limit} cells (still refining near ({x}, {y}) at depth \
         {depth}, cell side {side:e}): the mesh would exceed the element budget; raise \
         --max-elements, or lower --max-depth or the sizes asked for"
    )]
    TooManyCells {
        /// The budget.
        limit: usize,
        /// Where the refinement was going on, model units.
        x: f64,
        /// Where the refinement was going on, model units.
        y: f64,
        /// Depth of the cell being split.
        depth: u8,
        /// Its side, model units.
        side: f64,
    },
    /// Labels from different chords disagree inside one cell (a bug; please report it).
    #[error("internal error: inconsistent face labels in the cell at ({x}, {y}); please report this with the input")]
    Inconsistent {
        /// Location.
        x: f64,
        /// Location.
        y: f64,
    },
    /// A chord-free leaf could not be located in any face or the exterior (a bug; please
    /// report it).
    #[error(
        "internal error: the cell at ({x}, {y}) could not be located among the model's \
         curves, so it is neither inside nor outside a face; please report this with the input"
    )]
    Unlabelled {
        /// Location, model units.
        x: f64,
        /// Location, model units.
        y: f64,
    },
    /// Invalid options.
    #[error("invalid partition option: {0}")]
    Options(String),
}

/// The key of position `p` in the table of special nodes: the bits of its coordinates,
/// -0.0 taken as +0.0 (`-0.0 + 0.0` is `+0.0`: one bit pattern per coordinate, so lookups
/// by bits agree).
fn node_bits(p: P2) -> (u64, u64) {
    ((p.x + 0.0).to_bits(), (p.y + 0.0).to_bits())
}

/// The partitioned model: the tree, its special nodes and the per-leaf geometry.
#[derive(Clone)]
pub struct Tree {
    pub(crate) frame: Frame,
    pub(crate) cells: Vec<Cell>,
    /// Special nodes (model vertices, crossings, extra curve nodes), unit frame.
    pub(crate) nodes: Vec<P2>,
    pub(crate) kinds: Vec<NodeKind>,
    node_index: FastMap<(u64, u64), u32>,
    /// Model curves in the unit frame.
    pub(crate) curves: Vec<Curve>,
    /// Per curve: its box ([`Curve::bbox`], kept: splitting asks for it at every cut).
    pub(crate) curve_boxes: Vec<BBox>,
    /// Per edge: curve index.
    pub(crate) edge_curve: Vec<u32>,
    /// Per edge: left and right labels.
    pub(crate) edge_sides: Vec<[Label; 2]>,
    /// Labels of pieces stacked on one segment with pieces of other edges, keyed by (low
    /// node, high node, edge), for the direction low → high ([`coincident`]).
    coincident: FastMap<(u32, u32, u32), [Label; 2]>,
    /// Per edge, vertex, face: effective MCP depth.
    edge_mcp: Vec<u8>,
    vertex_mcp: Vec<u8>,
    face_mcp: Vec<u8>,
    /// Per face: its largest triangle area (`max_area` attribute) in the unit frame,
    /// infinite where it has none.
    pub(crate) face_area: Vec<f64>,
    /// Whether any entry of `face_area` is finite (read per leaf and per merge).
    any_face_area: bool,
    exterior_mcp: u8,
    refine_mcp: Vec<u8>,
    refine_at: Vec<P2>,
    /// Model vertex → special node.
    pub(crate) vertex_node: Vec<u32>,
    pub(crate) opts: PartitionOptions,
    /// Special nodes on grid lines: (axis, coordinate bits) → sorted (position along, node).
    lines: FastMap<(u8, u64), Vec<(f64, u32)>>,
    /// Leaves created since they were last checked against their required depth.
    dirty: Vec<u32>,
    /// With a size grading: per cell, whether it exists only because of the grading (a
    /// child of a split the grading made); such cells set no bound for others
    /// ([`grading`]). Empty without a grading.
    graded: Vec<bool>,
    /// The grading is splitting now (its splits' children are graded).
    grading_now: bool,
    /// Leaves in Z order (after the partition).
    pub(crate) leaf_order: Vec<u32>,
    /// Per edge and per vertex: effective merge tolerance m_t (0: never merged).
    edge_mt: Vec<f64>,
    /// Per edge: the fewest pieces it may keep when short pieces collapse (3 for a closed
    /// edge, 2 for a curved one, 1 for a straight segment), so no loop degenerates.
    edge_min_pieces: Vec<u32>,
    vertex_mt: Vec<f64>,
    /// Lattice nodes merged with a special node on the finished partition (see [`merge`]):
    /// lattice key → special node; and the reverse.
    pub(crate) merged: FastMap<Key, u32>,
    pub(crate) merge_target: FastMap<u32, Key>,
    /// Crossings collapsed into the next node of their edge (warp mode), and the nodes
    /// that took their place on a grid line (with how many places).
    pub(crate) collapsed: FastMap<u32, u32>,
    pub(crate) slot_nodes: FastMap<u32, u32>,
    /// Perimeter edges and chords the refinement split, by their end keys (the smaller
    /// first), and the node that split them ([`splits`]): a chord that became the side
    /// between two leaves is read on a different grid line by each, so a second request
    /// for it must find the first one's node.
    split_at: FastMap<(Key, Key), u32>,
    /// Which leaves pass the check of a split, as far as known ([`splits::ValidityCache`]).
    split_check: splits::ValidityCache,
    /// What merging did.
    pub(crate) merge_report: MergeReport,
    /// Wall time merging took, seconds.
    pub(crate) merge_seconds: f64,
}

impl Tree {
    /// Partitions a model (thesis §2.1.1). `exterior` tells whether the exterior will be
    /// meshed (then its MCP applies).
    pub fn build(
        model: &Model,
        opts: &PartitionOptions,
        exterior: bool,
    ) -> Result<Tree, PartitionError> {
        if opts.max_depth > 29 {
            return Err(PartitionError::Options(format!(
                "max_depth {} is more than 29",
                opts.max_depth
            )));
        }
        if !(opts.chord_tolerance > 0.0) {
            return Err(PartitionError::Options(format!(
                "chord_tolerance {} is not positive",
                opts.chord_tolerance
            )));
        }
        if !(opts.margin >= 0.0 && opts.margin.is_finite()) {
            return Err(PartitionError::Options(format!(
                "margin {} is not a finite non-negative number",
                opts.margin
            )));
        }
        opts.merge.validate().map_err(PartitionError::Options)?;
        if let Some(g) = opts.grading {
            grading::validate(g).map_err(PartitionError::Options)?;
        }
        let mut t = Tree::new(model, opts, exterior);
        t.partition()?;
        t.finish_lines();
        t.finish_blocks();
        let t_merge = std::time::Instant::now();
        t.merge_nodes();
        t.merge_seconds = t_merge.elapsed().as_secs_f64();
        t.resolve_coincident();
        t.leaf_order = t.leaves();
        Ok(t)
    }

    fn new(model: &Model, opts: &PartitionOptions, exterior: bool) -> Tree {
        let bb = model.bbox();
        let frame = root_frame(&bb, opts.margin);
        let to_unit = frame.to_unit();
        let curves: Vec<Curve> = model.curves.iter().map(|c| c.transform(&to_unit)).collect();
        let md = opts.max_depth;
        let Effective {
            face: face_mcp,
            edge: edge_mcp,
            vertex: vertex_mcp,
            exterior: exterior_mcp,
        } = Effective::of(model, opts, frame.side, exterior);
        let (edge_mt, vertex_mt) = inherit::merge_tolerances(model, &opts.merge);
        let mut t = Tree {
            frame,
            cells: Vec::new(),
            nodes: Vec::new(),
            kinds: Vec::new(),
            node_index: FastMap::default(),
            curve_boxes: curves.iter().map(|c| c.bbox()).collect(),
            curves,
            edge_curve: model.edges.iter().map(|e| e.curve.0).collect(),
            edge_sides: model
                .sides
                .iter()
                .map(|s| [Label::from(s[0]), Label::from(s[1])])
                .collect(),
            coincident: FastMap::default(),
            edge_mcp,
            vertex_mcp,
            face_mcp,
            face_area: model
                .faces
                .iter()
                .map(|f| {
                    f.attrs
                        .max_area
                        .map_or(f64::INFINITY, |a| a / frame.side / frame.side)
                })
                .collect(),
            any_face_area: model.faces.iter().any(|f| f.attrs.max_area.is_some()),
            exterior_mcp,
            refine_mcp: model
                .refine_points
                .iter()
                .map(|r| r.mcp.depth(frame.side, md))
                .collect(),
            refine_at: model
                .refine_points
                .iter()
                .map(|r| clamp_unit(to_unit.apply(r.at)))
                .collect(),
            vertex_node: Vec::new(),
            opts: opts.clone(),
            lines: FastMap::default(),
            dirty: Vec::new(),
            graded: Vec::new(),
            grading_now: false,
            leaf_order: Vec::new(),
            edge_mt,
            edge_min_pieces: model
                .edges
                .iter()
                .map(|e| {
                    if e.start == e.end {
                        3
                    } else if matches!(model.curves[e.curve.0 as usize], Curve::Line(_)) {
                        1
                    } else {
                        2
                    }
                })
                .collect(),
            vertex_mt,
            merged: FastMap::default(),
            merge_target: FastMap::default(),
            collapsed: FastMap::default(),
            slot_nodes: FastMap::default(),
            split_at: FastMap::default(),
            split_check: splits::ValidityCache::default(),
            merge_report: MergeReport::default(),
            merge_seconds: 0.0,
        };
        for (i, v) in model.vertices.iter().enumerate() {
            let p = snap_to_lattice(clamp_unit(to_unit.apply(v.pos)), md);
            let n = t.node(p, NodeKind::Vertex(i as u32));
            t.vertex_node.push(n);
        }
        let mut content = Content::default();
        for (i, e) in model.edges.iter().enumerate() {
            let (a, b) = (
                t.vertex_node[e.start.0 as usize],
                t.vertex_node[e.end.0 as usize],
            );
            let (ta, tb) = t.own_straight_curve(i, e, &model.curves[e.curve.0 as usize], a, b);
            let p = t.make_piece(i as u32, ta, tb, a, b);
            content.pieces.push(p);
        }
        content.vertices = (0..model.vertices.len() as u32).collect();
        content.refine = (0..model.refine_points.len() as u32).collect();
        t.cells.push(Cell {
            ix: 0,
            iy: 0,
            parent: NONE,
            children: NONE,
            depth: 0,
            target: 0,
            empty: false,
            label: Label::Unknown,
            content: if content.is_empty() {
                None
            } else {
                Some(Box::new(content))
            },
        });
        t
    }

    /// Straight edges (lines and polylines) get a unit-frame curve of their own that runs
    /// exactly through their end nodes, so that an edge along a grid line lies on it bit for
    /// bit (a transformed shared curve can miss its clamped end vertices by an ulp). Returns
    /// the edge's parameter interval on the curve it uses.
    fn own_straight_curve(
        &mut self,
        i: usize,
        e: &crate::model::Edge,
        c: &Curve,
        a: u32,
        b: u32,
    ) -> (f64, f64) {
        let (pa, pb) = (self.nodes[a as usize], self.nodes[b as usize]);
        let own = match c {
            Curve::Line(_) => Curve::line(pa, pb),
            Curve::Polyline(p) => {
                let to_unit = self.frame.to_unit();
                let mut pts = vec![pa];
                let mut k = e.t0.floor() as usize + 1;
                while (k as f64) < e.t1 && k < p.len() {
                    pts.push(clamp_unit(to_unit.apply(p[k])));
                    k += 1;
                }
                pts.push(pb);
                Curve::Polyline(pts)
            }
            _ => return (e.t0, e.t1),
        };
        let range = own.range();
        self.curve_boxes.push(own.bbox());
        self.curves.push(own);
        self.edge_curve[i] = self.curves.len() as u32 - 1;
        range
    }

    /// The special node at exactly `p`, created with `kind` if new; an existing node is
    /// upgraded to `kind` when that has priority.
    pub(crate) fn node(&mut self, p: P2, kind: NodeKind) -> u32 {
        let key = node_bits(p);
        let p = P2::new(p.x + 0.0, p.y + 0.0);
        if let Some(&n) = self.node_index.get(&key) {
            let k = &mut self.kinds[n as usize];
            let upgrade = matches!((&*k, kind), (NodeKind::OnEdge(..), NodeKind::Vertex(_)));
            if upgrade {
                *k = kind;
            }
            return n;
        }
        let n = self.nodes.len() as u32;
        self.nodes.push(p);
        self.kinds.push(kind);
        self.node_index.insert(key, n);
        n
    }

    /// The special node at `p`, if there is one.
    pub(crate) fn node_at(&self, p: P2) -> Option<u32> {
        self.node_index.get(&node_bits(p)).copied()
    }

    /// A piece of edge `edge` over `[ta, tb]` from special node `a` to `b`, with its
    /// on-a-grid-line flags: both ends on the line and the curve between within the
    /// lattice snap of it (a curve drawn along a grid line evaluates a few ulps beside it;
    /// taken as crossing the cell, such a piece would enter and leave through one side and
    /// refine the cell to the depth limit).
    pub(crate) fn make_piece(&self, edge: u32, ta: f64, tb: f64, a: u32, b: u32) -> Piece {
        let (pa, pb) = (self.nodes[a as usize], self.nodes[b as usize]);
        let mut line = 0u8;
        let curve = self.edge_curve[edge as usize] as usize;
        if pa.x == pb.x && self.hugs_line(curve, 0, pa.x, ta, tb) {
            line |= 1;
        }
        if pa.y == pb.y && self.hugs_line(curve, 1, pa.y, ta, tb) {
            line |= 2;
        }
        Piece {
            edge,
            ta,
            tb,
            a,
            b,
            line,
        }
    }

    /// Box of a cell in the unit frame.
    #[inline]
    pub(crate) fn cell_box(&self, c: u32) -> BBox {
        let cell = &self.cells[c as usize];
        let s = cell_side(cell.depth);
        let x0 = cell.ix as f64 * s;
        let y0 = cell.iy as f64 * s;
        BBox {
            min: P2::new(x0, y0),
            max: P2::new(x0 + s, y0 + s),
        }
    }

    /// Position of a tree key (corner or special node), unit frame.
    #[inline]
    pub(crate) fn key_pos(&self, k: Key) -> P2 {
        match key_kind(k) {
            KeyKind::Corner(i, j) => {
                let u = cell_side(self.opts.max_depth);
                P2::new(i as f64 * u, j as f64 * u)
            }
            KeyKind::Special(n) => self.nodes[n as usize],
            KeyKind::Local(..) => P2::new(f64::NAN, f64::NAN),
        }
    }

    /// The leaf or same-depth cell adjacent to `c` across side `dir`, if any.
    pub(crate) fn neighbor_ge(&self, c: u32, dir: Dir) -> Option<u32> {
        let cell = &self.cells[c as usize];
        if cell.parent == NONE {
            return None;
        }
        let (dx, dy) = (cell.ix & 1, cell.iy & 1);
        let p = cell.parent;
        let sib = |dx: u32, dy: u32| self.cells[p as usize].children + dx + 2 * dy;
        let (inside, mirror) = match dir {
            Dir::W => (dx == 1, (1 - dx, dy)),
            Dir::E => (dx == 0, (1 - dx, dy)),
            Dir::S => (dy == 1, (dx, 1 - dy)),
            Dir::N => (dy == 0, (dx, 1 - dy)),
        };
        if inside {
            return Some(sib(mirror.0, mirror.1));
        }
        let n = self.neighbor_ge(p, dir)?;
        let nc = &self.cells[n as usize];
        if nc.is_leaf() {
            Some(n)
        } else {
            Some(nc.children + mirror.0 + 2 * mirror.1)
        }
    }

    /// The materialised leaves across side `dir` of cell `c` that share a piece of that
    /// side with it, in order along the side (appended to `out`).
    pub(crate) fn across_leaves(&self, c: u32, dir: Dir, out: &mut Vec<u32>) {
        let Some(n) = self.neighbor_ge(c, dir) else {
            return;
        };
        // children of a cell touching side `dir` of `c`, in order along the side
        let pair = match dir {
            Dir::W => [1, 3],
            Dir::E => [0, 2],
            Dir::S => [2, 3],
            Dir::N => [0, 1],
        };
        let mut stack = [0u32; 64];
        let mut top = 1;
        stack[0] = n;
        while top > 0 {
            top -= 1;
            let x = stack[top];
            let cx = &self.cells[x as usize];
            if cx.is_leaf() {
                out.push(x);
            } else {
                stack[top] = cx.children + pair[1];
                stack[top + 1] = cx.children + pair[0];
                top += 2;
            }
        }
    }

    /// True when the leaves across side `dir` of leaf `c` are finer than `c` (so the side
    /// has a hanging midpoint).
    pub(crate) fn finer_across(&self, c: u32, dir: Dir) -> bool {
        let Some(n) = self.neighbor_ge(c, dir) else {
            return false;
        };
        let nc = &self.cells[n as usize];
        !nc.is_leaf() || nc.target > self.cells[c as usize].target
    }

    /// True when some face has its own largest triangle area.
    pub(crate) fn has_face_area(&self) -> bool {
        self.any_face_area
    }

    /// The largest triangle area (unit frame) of the region `l` (infinite for the
    /// exterior and for faces without their own).
    pub(crate) fn face_max_area(&self, l: Label) -> f64 {
        match l {
            Label::Face(f) => self
                .face_area
                .get(f as usize)
                .copied()
                .unwrap_or(f64::INFINITY),
            _ => f64::INFINITY,
        }
    }

    /// The smallest of the faces' own largest triangle areas over the regions leaf `c`
    /// holds: its label and the faces on both sides of the edges of its pieces (a leaf
    /// across a face boundary takes the finer face's bound on both sides of it).
    pub(crate) fn leaf_face_area(&self, c: u32) -> f64 {
        if !self.has_face_area() {
            return f64::INFINITY;
        }
        let cell = &self.cells[c as usize];
        let mut a = self.face_max_area(cell.label);
        if let Some(ct) = &cell.content {
            for p in &ct.pieces {
                for &s in &self.edge_sides[p.edge as usize] {
                    a = a.min(self.face_max_area(s));
                }
            }
        }
        a
    }

    /// True when the leaf has a piece that does not run along one of its sides.
    pub(crate) fn has_chords(&self, c: u32) -> bool {
        match &self.cells[c as usize].content {
            None => false,
            Some(ct) => {
                if ct.pieces.is_empty() {
                    return false;
                }
                let bb = self.cell_box(c);
                ct.pieces.iter().any(|p| self.on_side(p, &bb).is_none())
            }
        }
    }

    /// The pieces of a leaf that are not on its boundary (its chords).
    pub(crate) fn chords(&self, c: u32) -> Vec<Piece> {
        match &self.cells[c as usize].content {
            None => Vec::new(),
            Some(ct) => {
                let bb = self.cell_box(c);
                ct.pieces
                    .iter()
                    .filter(|p| self.on_side(p, &bb).is_none())
                    .copied()
                    .collect()
            }
        }
    }

    /// When a piece runs along a side of the box: that side.
    #[inline]
    pub(crate) fn on_side(&self, p: &Piece, bb: &BBox) -> Option<Dir> {
        if p.line == 0 {
            return None;
        }
        let a = self.nodes[p.a as usize];
        if p.line & 1 != 0 {
            if a.x == bb.min.x {
                return Some(Dir::W);
            }
            if a.x == bb.max.x {
                return Some(Dir::E);
            }
        }
        if p.line & 2 != 0 {
            if a.y == bb.min.y {
                return Some(Dir::S);
            }
            if a.y == bb.max.y {
                return Some(Dir::N);
            }
        }
        None
    }

    /// Model vertices strictly inside a leaf, and extra curve nodes strictly inside, as
    /// special node indices.
    pub(crate) fn interior_nodes(&self, c: u32) -> Vec<u32> {
        self.interior_nodes_but(c, None)
    }

    /// [`Tree::interior_nodes`] as if node `merging` were merged with a lattice node too
    /// (a merge being judged without being recorded).
    pub(crate) fn interior_nodes_but(&self, c: u32, merging: Option<u32>) -> Vec<u32> {
        let bb = self.cell_box(c);
        let inside = |p: P2| p.x > bb.min.x && p.x < bb.max.x && p.y > bb.min.y && p.y < bb.max.y;
        let mut out = Vec::new();
        if let Some(ct) = &self.cells[c as usize].content {
            for &v in &ct.vertices {
                let n = self.vertex_node[v as usize];
                if inside(self.nodes[n as usize]) {
                    out.push(n);
                }
            }
            for p in &ct.pieces {
                for n in [p.a, p.b] {
                    if inside(self.nodes[n as usize]) {
                        out.push(n);
                    }
                }
            }
        }
        if !self.merge_target.is_empty() || !self.slot_nodes.is_empty() || merging.is_some() {
            // a node a lattice node merged with, or that took a crossing's place on a grid
            // line, is on the perimeter
            out.retain(|n| {
                Some(*n) != merging
                    && !self.merge_target.contains_key(n)
                    && !self.slot_nodes.contains_key(n)
            });
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The leaf whose half-open box `[x0, x1) × [y0, y1)` (closed at the root's east and
    /// north sides) holds `p` (unit frame, inside the root cell).
    #[inline]
    pub(crate) fn find_leaf(&self, p: P2) -> u32 {
        self.find_leaf_from(0, p)
    }

    /// [`Tree::find_leaf`] starting from cell `c`, which must hold `p`.
    #[inline]
    pub(crate) fn find_leaf_from(&self, mut c: u32, p: P2) -> u32 {
        loop {
            let cell = &self.cells[c as usize];
            if cell.is_leaf() {
                return c;
            }
            let s = cell_side(cell.depth + 1);
            let cx = (2 * cell.ix + 1) as f64 * s;
            let cy = (2 * cell.iy + 1) as f64 * s;
            c = cell.children + (p.x >= cx) as u32 + 2 * (p.y >= cy) as u32;
        }
    }

    /// [`Tree::find_leaf`] starting from cell `c`, which need not hold `p`: up from `c` to
    /// the first cell on the root's path to `p` (its half-open box holds `p`, closed where
    /// it touches the root's east or north side), then down. The same leaf as from the root
    /// (the path is a function of `p`), in a few steps when `p` is near `c`: the corners of
    /// a leaf's triangles are on or beside its box.
    #[inline]
    pub(crate) fn find_leaf_near(&self, mut c: u32, p: P2) -> u32 {
        loop {
            let cell = &self.cells[c as usize];
            if cell.parent == NONE {
                return self.find_leaf_from(c, p);
            }
            let s = cell_side(cell.depth);
            let (x0, y0) = (cell.ix as f64 * s, cell.iy as f64 * s);
            let (x1, y1) = (x0 + s, y0 + s);
            let in_x = p.x >= x0 && (p.x < x1 || x1 >= 1.0);
            let in_y = p.y >= y0 && (p.y < y1 || y1 >= 1.0);
            if in_x && in_y {
                return self.find_leaf_from(c, p);
            }
            c = cell.parent;
        }
    }

    /// Number of leaves of the final tree (the implicit leaves of uniform blocks included).
    pub fn num_leaves(&self) -> usize {
        self.leaf_order
            .iter()
            .map(|&c| {
                let cell = &self.cells[c as usize];
                1usize << (2 * (cell.target - cell.depth) as u32)
            })
            .sum()
    }

    /// Depth of the deepest leaf of the final tree.
    pub fn depth(&self) -> u8 {
        self.leaf_order
            .iter()
            .map(|&c| self.cells[c as usize].target)
            .max()
            .unwrap_or(0)
    }

    /// Number of materialised cells (internal cells, leaves and uniform blocks).
    pub fn num_cells(&self) -> usize {
        self.cells.len()
    }

    /// The unit frame of the root cell.
    pub fn frame(&self) -> Frame {
        self.frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Mcp, ModelBuilder};

    /// From any leaf, the leaf holding a point is the one found from the root: points on
    /// the grid lines of every depth (leaf corners and sides, the root's own sides
    /// included), inside leaves, and just outside the root.
    #[test]
    fn a_leaf_found_from_a_nearby_cell_is_the_one_found_from_the_root() {
        let mut b = ModelBuilder::new();
        let (outer, vs) = crate::testutil::square(&mut b, 0.0, 1.0);
        let disk = b.circle(P2::new(0.4, 0.55), 0.23);
        b.face(outer, vec![disk.clone()]);
        b.face(disk, vec![]);
        b.vertex_attrs(vs[2]).mcp = Some(Mcp::Depth(9));
        let m = b.build().unwrap();
        let opts = PartitionOptions {
            default_face_mcp: Some(Mcp::Depth(3)),
            default_edge_mcp: Some(Mcp::Depth(7)),
            ..Default::default()
        };
        let t = Tree::build(&m, &opts, false).unwrap();
        let leaves = t.leaves();
        assert!(leaves.len() > 200, "{} leaves", leaves.len());
        let mut next = crate::testutil::uniform(7);
        let mut points = Vec::new();
        for _ in 0..3000 {
            // a dyadic grid point of a random depth, or any point
            let d = (next() * 11.0) as u32;
            let n = f64::from(1u32 << d);
            let (x, y) = (
                (next() * (n + 1.0)).floor() / n,
                (next() * (n + 1.0)).floor() / n,
            );
            points.push(P2::new(x.min(1.0), y.min(1.0)));
            points.push(P2::new(next(), y.min(1.0)));
            points.push(P2::new(next(), next()));
        }
        points.push(P2::new(1.0 + 1e-12, 0.5));
        points.push(P2::new(-1e-12, 1.0 + 1e-12));
        for (i, &p) in points.iter().enumerate() {
            let want = t.find_leaf(p);
            // from the leaf itself, from a leaf nearby in the leaf order, from any leaf
            let k = leaves.iter().position(|&c| c == want).unwrap();
            for from in [
                want,
                leaves[(k + 1).min(leaves.len() - 1)],
                leaves[k.saturating_sub(3)],
                leaves[(i * 7919) % leaves.len()],
            ] {
                assert_eq!(t.find_leaf_near(from, p), want, "{p:?} from {from}");
            }
        }
    }
}
