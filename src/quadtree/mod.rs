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

mod label;
mod simple;
mod split;

use crate::model::{Mcp, Model, Side};
use qdconvert_geom::{Affine2, BBox, Curve, P2};
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Sentinel for "no cell".
pub(crate) const NONE: u32 = u32::MAX;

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
    /// Labels from different chords disagree inside one cell (a bug; please report it).
    #[error("internal error: inconsistent face labels in the cell at ({x}, {y}); please report this with the input")]
    Inconsistent {
        /// Location.
        x: f64,
        /// Location.
        y: f64,
    },
    /// Invalid options.
    #[error("invalid partition option: {0}")]
    Options(String),
}

/// What a special node is, in order of priority (a node that is several things is the
/// first). Grid points that are no special node are quadtree corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum NodeKind {
    /// A model vertex.
    Vertex(u32),
    /// A point on a model edge at parameter `t` (a crossing or an extra curve node).
    OnEdge(u32, f64),
}

/// A node name (see the module doc): a grid point `(i, j)` of the `2^max_depth` lattice, a
/// special node (index into [`Tree::nodes`]), or a node local to one leaf.
pub(crate) type Key = u64;

const TAG_SHIFT: u32 = 62;
const TAG_SPECIAL: u64 = 1 << TAG_SHIFT;
const TAG_LOCAL: u64 = 2 << TAG_SHIFT;
const PAYLOAD: u64 = (1 << TAG_SHIFT) - 1;

/// Key of the lattice point `(i, j)` (both at most `2^29`).
#[inline]
pub(crate) fn corner_key(i: u32, j: u32) -> Key {
    ((i as u64) << 31) | j as u64
}

/// Key of special node `n`.
#[inline]
pub(crate) fn special_key(n: u32) -> Key {
    TAG_SPECIAL | n as u64
}

/// Key of the `k`-th local node (`k < 16`) of the leaf at position `leaf` in the leaf order.
#[inline]
pub(crate) fn local_key(leaf: u32, k: u32) -> Key {
    TAG_LOCAL | ((leaf as u64) << 4) | k as u64
}

/// What a key names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum KeyKind {
    /// Lattice point `(i, j)`.
    Corner(u32, u32),
    /// Special node index.
    Special(u32),
    /// Local node `k` of the leaf at position `leaf`.
    Local(u32, u32),
}

/// Decodes a key.
#[inline]
pub(crate) fn key_kind(k: Key) -> KeyKind {
    match k >> TAG_SHIFT {
        0 => KeyKind::Corner((k >> 31) as u32, (k & ((1 << 31) - 1)) as u32),
        1 => KeyKind::Special((k & PAYLOAD) as u32),
        _ => KeyKind::Local(((k & PAYLOAD) >> 4) as u32, (k & 15) as u32),
    }
}

/// A piece of a model edge inside one cell: the parameter interval `[ta, tb]` of edge
/// `edge`, from node `a` to node `b` (special node indices).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Piece {
    pub edge: u32,
    pub ta: f64,
    pub tb: f64,
    pub a: u32,
    pub b: u32,
    /// Bit 0: the piece lies on the vertical line through its ends (both ends and its
    /// middle share x); bit 1: on the horizontal line (they share y).
    pub line: u8,
}

/// What a leaf holds.
#[derive(Clone, Debug, Default)]
pub(crate) struct Content {
    pub pieces: Vec<Piece>,
    /// Model vertices in the closed cell.
    pub vertices: Vec<u32>,
    /// Refinement points in the closed cell.
    pub refine: Vec<u32>,
}

impl Content {
    fn is_empty(&self) -> bool {
        self.pieces.is_empty() && self.vertices.is_empty() && self.refine.is_empty()
    }
}

/// The label of a leaf's interior (for leaves without chords).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Label {
    Unknown,
    Exterior,
    Face(u32),
}

impl From<Side> for Label {
    fn from(s: Side) -> Label {
        match s {
            Side::Exterior => Label::Exterior,
            Side::Face(f) => Label::Face(f.0),
        }
    }
}

/// A materialised cell of the tree.
#[derive(Clone, Debug)]
pub(crate) struct Cell {
    pub ix: u32,
    pub iy: u32,
    pub parent: u32,
    /// First of four consecutive children, or NONE for a leaf.
    pub children: u32,
    pub depth: u8,
    /// For a leaf: the depth of its leaves — its own depth for an ordinary leaf, deeper for
    /// a uniform block standing for its complete subtree.
    pub target: u8,
    /// After the partition: the leaf is empty (no content, touches no special node), so it
    /// and every implicit leaf of its block are meshed from templates.
    pub empty: bool,
    pub label: Label,
    pub content: Option<Box<Content>>,
}

impl Cell {
    pub fn is_leaf(&self) -> bool {
        self.children == NONE
    }
}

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

/// Side directions: west, east, south, north.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dir {
    W = 0,
    E = 1,
    S = 2,
    N = 3,
}

pub(crate) const DIRS: [Dir; 4] = [Dir::W, Dir::E, Dir::S, Dir::N];

/// A small multiplicative hasher for the node and line tables (keys are exact float bits).
#[derive(Default, Clone, Copy)]
pub(crate) struct FastHasher(u64);

impl Hasher for FastHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    #[inline]
    fn write_u8(&mut self, x: u8) {
        self.write_u64(x as u64);
    }
    #[inline]
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(26) ^ x).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;

/// The partitioned model: the tree, its special nodes and the per-leaf geometry.
pub struct Tree {
    pub(crate) frame: Frame,
    pub(crate) cells: Vec<Cell>,
    /// Special nodes (model vertices, crossings, extra curve nodes), unit frame.
    pub(crate) nodes: Vec<P2>,
    pub(crate) kinds: Vec<NodeKind>,
    node_index: FastMap<(u64, u64), u32>,
    /// Model curves in the unit frame.
    pub(crate) curves: Vec<Curve>,
    /// Per edge: curve index.
    pub(crate) edge_curve: Vec<u32>,
    /// Per edge: left and right labels.
    pub(crate) edge_sides: Vec<[Label; 2]>,
    /// Per edge, vertex, face: effective MCP depth.
    edge_mcp: Vec<u8>,
    vertex_mcp: Vec<u8>,
    face_mcp: Vec<u8>,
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
    /// Leaves in Z order (after the partition).
    pub(crate) leaf_order: Vec<u32>,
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
        let mut t = Tree::new(model, opts, exterior);
        t.partition()?;
        t.finish_lines();
        t.finish_blocks();
        t.leaf_order = t.leaves();
        Ok(t)
    }

    fn new(model: &Model, opts: &PartitionOptions, exterior: bool) -> Tree {
        let bb = model.bbox();
        let frame = root_frame(&bb, opts.margin);
        let to_unit = frame.to_unit();
        let curves: Vec<Curve> = model.curves.iter().map(|c| c.transform(&to_unit)).collect();
        let md = opts.max_depth;
        let d = |m: Option<Mcp>| m.map_or(0, |m| m.depth(frame.side, md));
        // Effective MCPs with inheritance (§2.1.1.2).
        let face_mcp: Vec<u8> = model
            .faces
            .iter()
            .map(|f| d(f.attrs.mcp.or(opts.default_face_mcp)))
            .collect();
        let side_mcp = |s: Side| match s {
            Side::Face(f) => face_mcp[f.0 as usize],
            Side::Exterior => 0,
        };
        let edge_mcp: Vec<u8> = model
            .edges
            .iter()
            .zip(&model.sides)
            .map(|(e, s)| {
                d(e.attrs.mcp.or(opts.default_edge_mcp))
                    .max(side_mcp(s[0]))
                    .max(side_mcp(s[1]))
            })
            .collect();
        let mut vertex_mcp: Vec<u8> = model
            .vertices
            .iter()
            .map(|v| d(v.attrs.mcp.or(opts.default_vertex_mcp)))
            .collect();
        for (i, e) in model.edges.iter().enumerate() {
            for v in [e.start, e.end] {
                let m = &mut vertex_mcp[v.0 as usize];
                *m = (*m).max(edge_mcp[i]);
            }
        }
        for (fi, f) in model.faces.iter().enumerate() {
            for v in &f.embedded_vertices {
                let m = &mut vertex_mcp[v.0 as usize];
                *m = (*m).max(face_mcp[fi]);
            }
        }
        let exterior_mcp = if exterior { d(opts.exterior_mcp) } else { 0 };
        let mut t = Tree {
            frame,
            cells: Vec::new(),
            nodes: Vec::new(),
            kinds: Vec::new(),
            node_index: FastMap::default(),
            curves,
            edge_curve: model.edges.iter().map(|e| e.curve.0).collect(),
            edge_sides: model
                .sides
                .iter()
                .map(|s| [Label::from(s[0]), Label::from(s[1])])
                .collect(),
            edge_mcp,
            vertex_mcp,
            face_mcp,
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
            leaf_order: Vec::new(),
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
        self.curves.push(own);
        self.edge_curve[i] = self.curves.len() as u32 - 1;
        range
    }

    /// The special node at exactly `p`, created with `kind` if new; an existing node is
    /// upgraded to `kind` when that has priority.
    pub(crate) fn node(&mut self, p: P2, kind: NodeKind) -> u32 {
        // -0.0 + 0.0 is +0.0: one bit pattern per coordinate, so lookups by bits agree
        let p = P2::new(p.x + 0.0, p.y + 0.0);
        let key = (p.x.to_bits(), p.y.to_bits());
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

    /// A piece of edge `edge` over `[ta, tb]` from special node `a` to `b`, with its
    /// on-a-grid-line flags.
    pub(crate) fn make_piece(&self, edge: u32, ta: f64, tb: f64, a: u32, b: u32) -> Piece {
        let (pa, pb) = (self.nodes[a as usize], self.nodes[b as usize]);
        let mut line = 0u8;
        if pa.x == pb.x || pa.y == pb.y {
            let m = self.curves[self.edge_curve[edge as usize] as usize].eval(0.5 * (ta + tb));
            if pa.x == pb.x && m.x == pa.x {
                line |= 1;
            }
            if pa.y == pb.y && m.y == pa.y {
                line |= 2;
            }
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

    /// Splits leaf `c` into four, splitting coarser neighbouring leaves first (Algorithm
    /// 3; a uniform block whose implicit leaves are too coarse is expanded towards `c`) and
    /// distributing its content (Algorithm 2). Returns the first child.
    pub(crate) fn split(&mut self, c: u32) -> Result<u32, PartitionError> {
        debug_assert!(self.cells[c as usize].is_leaf());
        let depth = self.cells[c as usize].depth;
        for dir in DIRS {
            while let Some(n) = self.neighbor_ge(c, dir) {
                let nc = &self.cells[n as usize];
                if !nc.is_leaf() || nc.target >= depth {
                    break;
                }
                if nc.target > nc.depth {
                    self.expand(n);
                } else {
                    self.split(n)?;
                    break;
                }
            }
        }
        let bb = self.cell_box(c);
        let (cx, cy) = (0.5 * (bb.min.x + bb.max.x), 0.5 * (bb.min.y + bb.max.y));
        let inherit = !self.has_chords(c);
        let content = self.cells[c as usize].content.take();
        let label = if inherit {
            self.cells[c as usize].label
        } else {
            Label::Unknown
        };
        let first = self.cells.len() as u32;
        let (pix, piy) = (self.cells[c as usize].ix, self.cells[c as usize].iy);
        for k in 0..4u32 {
            let (dx, dy) = (k & 1, k >> 1);
            self.cells.push(Cell {
                ix: pix * 2 + dx,
                iy: piy * 2 + dy,
                parent: c,
                children: NONE,
                depth: depth + 1,
                target: depth + 1,
                empty: false,
                label,
                content: None,
            });
        }
        self.cells[c as usize].children = first;
        self.dirty.extend(first..first + 4);
        if let Some(content) = content {
            let mut kids: [Content; 4] = Default::default();
            let inside = |p: P2, k: usize| {
                let (dx, dy) = (k & 1, k >> 1);
                let okx = if dx == 0 { p.x <= cx } else { p.x >= cx };
                let oky = if dy == 0 { p.y <= cy } else { p.y >= cy };
                okx && oky && bb.contains(p)
            };
            for &v in &content.vertices {
                let p = self.nodes[self.vertex_node[v as usize] as usize];
                for (k, kid) in kids.iter_mut().enumerate() {
                    if inside(p, k) {
                        kid.vertices.push(v);
                    }
                }
            }
            for &r in &content.refine {
                let p = self.refine_at[r as usize];
                for (k, kid) in kids.iter_mut().enumerate() {
                    if inside(p, k) {
                        kid.refine.push(r);
                    }
                }
            }
            for piece in &content.pieces {
                // vertical bisector, then horizontal
                for (h, side_x) in self.split_piece(piece, qdconvert_geom::Axis::X, cx, &bb)? {
                    for (q, side_y) in self.split_piece(&h, qdconvert_geom::Axis::Y, cy, &bb)? {
                        for (k, kid) in kids.iter_mut().enumerate() {
                            let (dx, dy) = ((k & 1) as i8, (k >> 1) as i8);
                            let okx = side_x == 0 || (side_x < 0) == (dx == 0);
                            let oky = side_y == 0 || (side_y < 0) == (dy == 0);
                            if okx && oky {
                                kid.pieces.push(q);
                            }
                        }
                    }
                }
            }
            for (k, kid) in kids.into_iter().enumerate() {
                if !kid.is_empty() {
                    self.cells[first as usize + k].content = Some(Box::new(kid));
                }
            }
        }
        Ok(first)
    }

    /// Materialises one level of uniform block `b`: four blocks (or ordinary leaves) with
    /// the same target and label. The final tree does not change.
    fn expand(&mut self, b: u32) {
        let cell = &self.cells[b as usize];
        debug_assert!(cell.is_leaf() && cell.content.is_none() && cell.target > cell.depth);
        let (ix, iy, depth, target, label, empty) = (
            cell.ix,
            cell.iy,
            cell.depth,
            cell.target,
            cell.label,
            cell.empty,
        );
        let first = self.cells.len() as u32;
        for k in 0..4u32 {
            self.cells.push(Cell {
                ix: ix * 2 + (k & 1),
                iy: iy * 2 + (k >> 1),
                parent: b,
                children: NONE,
                depth: depth + 1,
                target,
                empty,
                label,
                content: None,
            });
        }
        self.cells[b as usize].children = first;
    }

    /// Leaves in Z order.
    pub(crate) fn leaves(&self) -> Vec<u32> {
        let mut out = Vec::new();
        let mut stack = vec![0u32];
        while let Some(c) = stack.pop() {
            let cell = &self.cells[c as usize];
            if cell.is_leaf() {
                out.push(c);
            } else {
                for k in (0..4).rev() {
                    stack.push(cell.children + k);
                }
            }
        }
        out
    }

    /// Depth a leaf must reach because of the vertices, edges and refinement points it
    /// holds, and the face its interior belongs to.
    fn required_depth(&self, c: u32) -> u8 {
        let cell = &self.cells[c as usize];
        let mut d = match cell.label {
            Label::Face(f) => self.face_mcp[f as usize],
            Label::Exterior => self.exterior_mcp,
            Label::Unknown => 0,
        };
        if let Some(ct) = &cell.content {
            for p in &ct.pieces {
                d = d.max(self.edge_mcp[p.edge as usize]);
            }
            for &v in &ct.vertices {
                d = d.max(self.vertex_mcp[v as usize]);
            }
            for &r in &ct.refine {
                d = d.max(self.refine_mcp[r as usize]);
            }
        }
        d.min(self.opts.max_depth)
    }

    /// The whole partition: MCP and simplicity refinement, labels, face refinement (as
    /// uniform blocks where the leaf is empty), until stable; then extra curve nodes where
    /// the depth limit was reached.
    fn partition(&mut self) -> Result<(), PartitionError> {
        self.dirty = vec![0];
        loop {
            // 1. refine every new leaf to its required depth and until simple
            while let Some(c) = self.dirty.pop() {
                let cell = &self.cells[c as usize];
                if !cell.is_leaf() || cell.target > cell.depth {
                    continue; // split meanwhile (its children are queued), or a block
                }
                let depth = cell.depth;
                let has_content = cell.content.is_some();
                if depth < self.required_depth(c)
                    || (has_content && depth < self.opts.max_depth && !self.is_simple(c))
                {
                    self.split(c)?;
                }
            }
            // 2. labels of chord-free leaves
            self.label_leaves()?;
            // 3. face (and exterior) refinement of labelled leaves: empty leaves become
            //    uniform blocks, the others are split (their children inherit the label)
            let mut blocks = Vec::new();
            for c in self.leaves() {
                let mut stack = vec![c];
                while let Some(c) = stack.pop() {
                    let cell = &self.cells[c as usize];
                    if !cell.is_leaf() {
                        continue;
                    }
                    let req = self.required_depth(c);
                    if cell.target >= req {
                        continue;
                    }
                    if cell.content.is_none() && cell.label != Label::Unknown {
                        self.cells[c as usize].target = req;
                        blocks.push((c, req));
                    } else {
                        let ch = self.split(c)?;
                        stack.extend(ch..ch + 4);
                    }
                }
            }
            // 4. balance around the new blocks
            let mut scratch = Vec::new();
            for (b, target) in blocks {
                self.balance_block(b, target, &mut scratch)?;
            }
            if self.dirty.is_empty() {
                break;
            }
        }
        self.fix_at_depth_limit()
    }

    /// Refines the leaves across the sides of the region of block `b` (which may have been
    /// expanded meanwhile) until they are at least `target − 1` deep, as splitting the
    /// region down to its target would.
    fn balance_block(
        &mut self,
        b: u32,
        target: u8,
        scratch: &mut Vec<u32>,
    ) -> Result<(), PartitionError> {
        let need = target.saturating_sub(1);
        for dir in DIRS {
            let Some(n) = self.neighbor_ge(b, dir) else {
                continue;
            };
            let pair = match dir {
                Dir::W => [1, 3],
                Dir::E => [0, 2],
                Dir::S => [2, 3],
                Dir::N => [0, 1],
            };
            scratch.clear();
            scratch.push(n);
            while let Some(x) = scratch.pop() {
                let cx = &self.cells[x as usize];
                if !cx.is_leaf() {
                    if cx.depth < self.cells[b as usize].depth {
                        // a larger cell was split: only its children along b's side matter
                        let bb = self.cell_box(b);
                        for k in pair {
                            let y = cx.children + k;
                            let yb = self.cell_box(y);
                            let overlap = match dir {
                                Dir::W | Dir::E => yb.min.y < bb.max.y && yb.max.y > bb.min.y,
                                Dir::S | Dir::N => yb.min.x < bb.max.x && yb.max.x > bb.min.x,
                            };
                            if overlap {
                                scratch.push(y);
                            }
                        }
                    } else {
                        scratch.push(cx.children + pair[0]);
                        scratch.push(cx.children + pair[1]);
                    }
                    continue;
                }
                if cx.target >= need {
                    continue;
                }
                if cx.target > cx.depth {
                    self.expand(x);
                } else {
                    self.split(x)?;
                }
                scratch.push(x);
            }
        }
        Ok(())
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

    /// Registers every special node lying on a dyadic grid line, for perimeter queries.
    fn finish_lines(&mut self) {
        let scale = (1u64 << self.opts.max_depth.max(1)) as f64;
        let dyadic = |v: f64| (0.0..=1.0).contains(&v) && (v * scale).fract() == 0.0;
        let mut lines: FastMap<(u8, u64), Vec<(f64, u32)>> = FastMap::default();
        for (i, p) in self.nodes.iter().enumerate() {
            if dyadic(p.x) {
                lines
                    .entry((0, p.x.to_bits()))
                    .or_default()
                    .push((p.y, i as u32));
            }
            if dyadic(p.y) {
                lines
                    .entry((1, p.y.to_bits()))
                    .or_default()
                    .push((p.x, i as u32));
            }
        }
        for v in lines.values_mut() {
            v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        self.lines = lines;
    }

    /// Special nodes on the grid line `axis = v` (0: x = v, 1: y = v) with position along
    /// it in `[lo, hi]`.
    pub(crate) fn specials_on(&self, axis: u8, v: f64, lo: f64, hi: f64) -> &[(f64, u32)] {
        let Some(line) = self.lines.get(&(axis, v.to_bits())) else {
            return &[];
        };
        let start = line.partition_point(|e| e.0 < lo);
        let end = line.partition_point(|e| e.0 <= hi);
        &line[start..end]
    }

    /// True when a special node lies on the closed boundary of cell `c`.
    fn touches_special(&self, c: u32) -> bool {
        let bb = self.cell_box(c);
        !self.specials_on(1, bb.min.y, bb.min.x, bb.max.x).is_empty()
            || !self.specials_on(1, bb.max.y, bb.min.x, bb.max.x).is_empty()
            || !self.specials_on(0, bb.min.x, bb.min.y, bb.max.y).is_empty()
            || !self.specials_on(0, bb.max.x, bb.min.y, bb.max.y).is_empty()
    }

    /// Marks the empty leaves: blocks touching a special node are expanded until the leaf
    /// touching it is an ordinary leaf (which is then not empty); then sibling blocks with
    /// the same label and target merge into their parent, bottom-up.
    fn finish_blocks(&mut self) {
        let mut stack: Vec<u32> = self
            .leaves()
            .into_iter()
            .filter(|&c| self.cells[c as usize].content.is_none())
            .collect();
        while let Some(c) = stack.pop() {
            if self.touches_special(c) {
                let cell = &self.cells[c as usize];
                if cell.target > cell.depth {
                    self.expand(c);
                    let ch = self.cells[c as usize].children;
                    stack.extend(ch..ch + 4);
                } else {
                    self.cells[c as usize].empty = false;
                }
            } else {
                self.cells[c as usize].empty = true;
            }
        }
        // Children always come after their parent: a reverse sweep is bottom-up.
        for p in (0..self.cells.len()).rev() {
            let ch = self.cells[p].children;
            if ch == NONE {
                continue;
            }
            let first = &self.cells[ch as usize];
            let (label, target) = (first.label, first.target);
            let mergeable = (ch..ch + 4).all(|k| {
                let c = &self.cells[k as usize];
                c.is_leaf() && c.empty && c.label == label && c.target == target
            });
            if mergeable {
                let cell = &mut self.cells[p];
                cell.children = NONE;
                cell.target = target;
                cell.label = label;
                cell.empty = true;
                cell.content = None;
            }
        }
    }

    /// Nodes on the perimeter of a materialised leaf, counter-clockwise from its lower-left
    /// corner, as keys with their positions (appended to `out`).
    pub(crate) fn perimeter(&self, c: u32, out: &mut Vec<(Key, P2)>) {
        let cell = &self.cells[c as usize];
        let md = self.opts.max_depth;
        let sh = md - cell.depth;
        let (i0, j0) = (cell.ix << sh, cell.iy << sh);
        let w = 1u32 << sh;
        let bb = self.cell_box(c);
        let (xm, ym) = (0.5 * (bb.min.x + bb.max.x), 0.5 * (bb.min.y + bb.max.y));
        // (axis of the side line, its coordinate, from, to, grid start, grid mid, dir)
        let sides = [
            (
                1u8,
                bb.min.y,
                bb.min.x,
                bb.max.x,
                (i0, j0),
                (i0 + w / 2, j0),
                Dir::S,
            ),
            (
                0u8,
                bb.max.x,
                bb.min.y,
                bb.max.y,
                (i0 + w, j0),
                (i0 + w, j0 + w / 2),
                Dir::E,
            ),
            (
                1u8,
                bb.max.y,
                bb.max.x,
                bb.min.x,
                (i0 + w, j0 + w),
                (i0 + w / 2, j0 + w),
                Dir::N,
            ),
            (
                0u8,
                bb.min.x,
                bb.max.y,
                bb.min.y,
                (i0, j0 + w),
                (i0, j0 + w / 2),
                Dir::W,
            ),
        ];
        for (axis, v, from, to, start, mid, dir) in sides {
            let (lo, hi) = if from < to { (from, to) } else { (to, from) };
            let line = self.specials_on(axis, v, lo, hi);
            let at = |along: f64| {
                if axis == 0 {
                    P2::new(v, along)
                } else {
                    P2::new(along, v)
                }
            };
            let mid_along = if axis == 0 { ym } else { xm };
            let has_mid = w > 1 && self.finer_across(c, dir);
            let mut mid_done = !has_mid;
            let emit_mid = |out: &mut Vec<(Key, P2)>| {
                out.push((corner_key(mid.0, mid.1), at(mid_along)));
            };
            // the start corner, then the nodes strictly inside the side, in walking order
            let start_special = if from < to {
                line.first().filter(|e| e.0 == from)
            } else {
                line.last().filter(|e| e.0 == from)
            };
            match start_special {
                Some(&(_, n)) => out.push((special_key(n), self.nodes[n as usize])),
                None => out.push((corner_key(start.0, start.1), at(from))),
            }
            let inner = |e: &&(f64, u32)| e.0 > lo && e.0 < hi;
            if from < to {
                for e in line.iter().filter(inner) {
                    if !mid_done && e.0 >= mid_along {
                        if e.0 > mid_along {
                            emit_mid(out);
                        }
                        mid_done = true;
                    }
                    out.push((special_key(e.1), self.nodes[e.1 as usize]));
                }
            } else {
                for e in line.iter().rev().filter(inner) {
                    if !mid_done && e.0 <= mid_along {
                        if e.0 < mid_along {
                            emit_mid(out);
                        }
                        mid_done = true;
                    }
                    out.push((special_key(e.1), self.nodes[e.1 as usize]));
                }
            }
            if !mid_done {
                emit_mid(out);
            }
        }
    }

    /// Model vertices strictly inside a leaf, and extra curve nodes strictly inside, as
    /// special node indices.
    pub(crate) fn interior_nodes(&self, c: u32) -> Vec<u32> {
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

/// Side of a cell at `depth` in the unit frame.
#[inline]
pub(crate) fn cell_side(depth: u8) -> f64 {
    1.0 / (1u64 << depth) as f64
}

fn clamp_unit(p: P2) -> P2 {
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
fn snap_to_lattice(p: P2, max_depth: u8) -> P2 {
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
fn root_frame(bb: &BBox, margin: f64) -> Frame {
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
