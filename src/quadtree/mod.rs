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
//! pieces of model faces inside the cell, each labelled with its model face.

mod split;

use crate::model::{Mcp, Model, Side};
use qdconvert_geom::{Affine2, BBox, Curve, P2};
use std::collections::HashMap;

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

/// What a node is, in order of priority (a node that is several things is the first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum NodeKind {
    /// A model vertex.
    Vertex(u32),
    /// A point on a model edge at parameter `t` (a crossing or an extra curve node).
    OnEdge(u32, f64),
    /// A quadtree corner.
    Corner,
}

/// A piece of a model edge inside one cell: the parameter interval `[ta, tb]` of edge
/// `edge`, from node `a` to node `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Piece {
    pub edge: u32,
    pub ta: f64,
    pub tb: f64,
    pub a: u32,
    pub b: u32,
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

/// A cell of the tree.
#[derive(Clone, Debug)]
pub(crate) struct Cell {
    pub depth: u8,
    pub ix: u32,
    pub iy: u32,
    pub parent: u32,
    /// First of four consecutive children, or NONE for a leaf.
    pub children: u32,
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

/// The partitioned model: the tree, its nodes and the per-leaf geometry.
pub struct Tree {
    pub(crate) frame: Frame,
    pub(crate) cells: Vec<Cell>,
    pub(crate) nodes: Vec<P2>,
    pub(crate) kinds: Vec<NodeKind>,
    node_index: HashMap<(u64, u64), u32>,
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
    /// Model vertex → node.
    pub(crate) vertex_node: Vec<u32>,
    pub(crate) opts: PartitionOptions,
    /// Points on grid lines: (axis, coordinate bits) → sorted (position along, node).
    lines: HashMap<(u8, u64), Vec<(f64, u32)>>,
    /// Leaves created since they were last checked against their required depth.
    dirty: Vec<u32>,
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
            node_index: HashMap::new(),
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
            lines: HashMap::new(),
            dirty: Vec::new(),
        };
        // Root corners, then model vertices.
        for (x, y) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            t.node(P2::new(x, y), NodeKind::Corner);
        }
        for (i, v) in model.vertices.iter().enumerate() {
            let p = clamp_unit(to_unit.apply(v.pos));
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
            content.pieces.push(Piece {
                edge: i as u32,
                ta,
                tb,
                a,
                b,
            });
        }
        content.vertices = (0..model.vertices.len() as u32).collect();
        content.refine = (0..model.refine_points.len() as u32).collect();
        t.cells.push(Cell {
            depth: 0,
            ix: 0,
            iy: 0,
            parent: NONE,
            children: NONE,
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

    /// The node at exactly `p`, created with `kind` if new; an existing node is upgraded to
    /// `kind` when that has priority.
    pub(crate) fn node(&mut self, p: P2, kind: NodeKind) -> u32 {
        // -0.0 + 0.0 is +0.0: one bit pattern per coordinate, so lookups by bits agree
        let p = P2::new(p.x + 0.0, p.y + 0.0);
        let key = (p.x.to_bits(), p.y.to_bits());
        if let Some(&n) = self.node_index.get(&key) {
            let k = &mut self.kinds[n as usize];
            let upgrade = matches!(
                (&*k, kind),
                (NodeKind::Corner, NodeKind::OnEdge(..))
                    | (NodeKind::Corner, NodeKind::Vertex(_))
                    | (NodeKind::OnEdge(..), NodeKind::Vertex(_))
            );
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

    /// Box of a cell in the unit frame.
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

    /// The leaves adjacent to leaf `c` across side `dir` (one or two under 2:1 balance).
    pub(crate) fn leaf_neighbors(&self, c: u32, dir: Dir) -> Vec<u32> {
        let Some(n) = self.neighbor_ge(c, dir) else {
            return Vec::new();
        };
        let nc = &self.cells[n as usize];
        if nc.is_leaf() {
            return vec![n];
        }
        let ch = nc.children;
        // children of n touching the shared side
        let pair = match dir {
            Dir::W => [1, 3],
            Dir::E => [0, 2],
            Dir::S => [2, 3],
            Dir::N => [0, 1],
        };
        pair.iter().map(|&k| ch + k).collect()
    }

    /// Splits leaf `c` into four, splitting larger neighbours first (Algorithm 3) and
    /// distributing its content (Algorithm 2). Returns the first child.
    pub(crate) fn split(&mut self, c: u32) -> Result<u32, PartitionError> {
        debug_assert!(self.cells[c as usize].is_leaf());
        let depth = self.cells[c as usize].depth;
        for dir in DIRS {
            if let Some(n) = self.neighbor_ge(c, dir) {
                if self.cells[n as usize].depth < depth && self.cells[n as usize].is_leaf() {
                    self.split(n)?;
                }
            }
        }
        let bb = self.cell_box(c);
        let (cx, cy) = (0.5 * (bb.min.x + bb.max.x), 0.5 * (bb.min.y + bb.max.y));
        // corners of the children
        for (x, y) in [
            (cx, cy),
            (cx, bb.min.y),
            (cx, bb.max.y),
            (bb.min.x, cy),
            (bb.max.x, cy),
        ] {
            self.node(P2::new(x, y), NodeKind::Corner);
        }
        let inherit = self.chords(c).is_empty();
        let content = self.cells[c as usize].content.take();
        let label = if inherit {
            self.cells[c as usize].label
        } else {
            Label::Unknown
        };
        let first = self.cells.len() as u32;
        let cell = self.cells[c as usize].clone();
        for k in 0..4u32 {
            let (dx, dy) = (k & 1, k >> 1);
            self.cells.push(Cell {
                depth: depth + 1,
                ix: cell.ix * 2 + dx,
                iy: cell.iy * 2 + dy,
                parent: c,
                children: NONE,
                label,
                content: None,
            });
        }
        self.cells[c as usize].children = first;
        self.dirty.extend(first..first + 4);
        if let Some(content) = content {
            let mut kids: [Content; 4] = Default::default();
            for &v in &content.vertices {
                let p = self.nodes[self.vertex_node[v as usize] as usize];
                for (k, kid) in kids.iter_mut().enumerate() {
                    if self.cell_box(first + k as u32).contains(p) {
                        kid.vertices.push(v);
                    }
                }
            }
            for &r in &content.refine {
                let p = self.refine_at[r as usize];
                for (k, kid) in kids.iter_mut().enumerate() {
                    if self.cell_box(first + k as u32).contains(p) {
                        kid.refine.push(r);
                    }
                }
            }
            for piece in &content.pieces {
                // vertical bisector, then horizontal
                for (h, side_x) in self.split_piece(piece, qdconvert_geom::Axis::X, cx, &bb)? {
                    for (q, side_y) in self.split_piece(&h, qdconvert_geom::Axis::Y, cy, &bb)? {
                        for k in 0..4usize {
                            let (dx, dy) = ((k & 1) as i8, (k >> 1) as i8);
                            let okx = side_x == 0 || (side_x < 0) == (dx == 0);
                            let oky = side_y == 0 || (side_y < 0) == (dy == 0);
                            if okx && oky {
                                kids[k].pieces.push(q);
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

    /// The whole partition: MCP and simplicity refinement, labels, face refinement, until
    /// stable; then extra curve nodes where the depth limit was reached.
    fn partition(&mut self) -> Result<(), PartitionError> {
        self.dirty = self.leaves();
        self.dirty.reverse();
        loop {
            // 1. refine every new leaf to its required depth and until simple
            while let Some(c) = self.dirty.pop() {
                if !self.cells[c as usize].is_leaf() {
                    continue; // its children were queued when it was split
                }
                let depth = self.cells[c as usize].depth;
                if depth < self.required_depth(c)
                    || (depth < self.opts.max_depth && !self.simple(c).is_empty())
                {
                    self.split(c)?;
                }
            }
            // 2. labels of chord-free leaves
            self.label_leaves()?;
            // 3. face (and exterior) refinement of labelled leaves; children inherit labels
            for c in self.leaves() {
                let mut stack = vec![c];
                while let Some(c) = stack.pop() {
                    if self.cells[c as usize].is_leaf()
                        && self.cells[c as usize].depth < self.required_depth(c)
                    {
                        let ch = self.split(c)?;
                        stack.extend(ch..ch + 4);
                    }
                }
            }
            if self.dirty.is_empty() {
                break;
            }
        }
        self.fix_at_depth_limit()
    }

    /// Chord end nodes, as positions, of the pieces of a leaf that are not on its boundary.
    pub(crate) fn chords(&self, c: u32) -> Vec<Piece> {
        let bb = self.cell_box(c);
        match &self.cells[c as usize].content {
            None => Vec::new(),
            Some(ct) => ct
                .pieces
                .iter()
                .filter(|p| self.on_side(p, &bb).is_none())
                .copied()
                .collect(),
        }
    }

    /// When a piece runs along a side of the box: that side.
    pub(crate) fn on_side(&self, p: &Piece, bb: &BBox) -> Option<Dir> {
        let (a, b) = (self.nodes[p.a as usize], self.nodes[p.b as usize]);
        let m = self.curves[self.edge_curve[p.edge as usize] as usize].eval(0.5 * (p.ta + p.tb));
        let on = |v: f64, a: f64, b: f64, m: f64| a == v && b == v && m == v;
        if on(bb.min.x, a.x, b.x, m.x) {
            Some(Dir::W)
        } else if on(bb.max.x, a.x, b.x, m.x) {
            Some(Dir::E)
        } else if on(bb.min.y, a.y, b.y, m.y) {
            Some(Dir::S)
        } else if on(bb.max.y, a.y, b.y, m.y) {
            Some(Dir::N)
        } else {
            None
        }
    }

    /// Reasons the leaf is not simple (empty when it is), each with the pieces to blame.
    pub(crate) fn simple(&self, c: u32) -> Vec<(String, Vec<usize>)> {
        let Some(ct) = &self.cells[c as usize].content else {
            return Vec::new();
        };
        let bb = self.cell_box(c);
        let side = bb.size().x;
        let mut why = Vec::new();
        let inner_vertices = ct
            .vertices
            .iter()
            .filter(|&&v| {
                let p = self.nodes[self.vertex_node[v as usize] as usize];
                p.x > bb.min.x && p.x < bb.max.x && p.y > bb.min.y && p.y < bb.max.y
            })
            .count();
        if inner_vertices > 1 {
            why.push((
                format!("{inner_vertices} model vertices in one cell"),
                Vec::new(),
            ));
        }
        let pieces: Vec<(usize, Piece)> = ct
            .pieces
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, p)| self.on_side(p, &bb).is_none())
            .collect();
        let pos = |n: u32| self.nodes[n as usize];
        let side_of = |p: P2| -> [bool; 4] {
            [
                p.x == bb.min.x,
                p.x == bb.max.x,
                p.y == bb.min.y,
                p.y == bb.max.y,
            ]
        };
        // all nodes of the cell: chord ends and interior vertices
        let mut cell_nodes: Vec<u32> = pieces.iter().flat_map(|(_, p)| [p.a, p.b]).collect();
        cell_nodes.extend(ct.vertices.iter().map(|&v| self.vertex_node[v as usize]));
        cell_nodes.sort_unstable();
        cell_nodes.dedup();
        for &(i, p) in &pieces {
            let (a, b) = (pos(p.a), pos(p.b));
            if p.a == p.b {
                why.push(("a curve starts and ends at the same node".into(), vec![i]));
                continue;
            }
            let (sa, sb) = (side_of(a), side_of(b));
            if (0..4).any(|k| sa[k] && sb[k]) {
                why.push((
                    "a curve enters and leaves through the same side".into(),
                    vec![i],
                ));
                continue;
            }
            for &n in &cell_nodes {
                if n != p.a && n != p.b && on_segment(a, b, pos(n)) {
                    why.push(("a chord passes through another node".into(), vec![i]));
                }
            }
        }
        for (k, &(i, p)) in pieces.iter().enumerate() {
            for &(j, q) in &pieces[k + 1..] {
                if crate::predicates::segments_conflict(pos(p.a), pos(p.b), pos(q.a), pos(q.b)) {
                    why.push(("two chords cross".into(), vec![i, j]));
                }
            }
        }
        if !why.is_empty() {
            return why;
        }
        // fidelity: the lens between each curve and its chord
        for &(i, p) in &pieces {
            let curve = &self.curves[self.edge_curve[p.edge as usize] as usize];
            if matches!(curve, Curve::Line(_)) {
                continue;
            }
            let (a, b) = (pos(p.a), pos(p.b));
            let mut poly: Vec<P2> = curve
                .flatten(p.ta, p.tb, side * 0.02)
                .into_iter()
                .map(|(_, q)| q)
                .collect();
            let n = poly.len();
            poly[0] = a;
            poly[n - 1] = b;
            let dev = poly
                .iter()
                .map(|&q| crate::geometry::dist_to_segment(q, a, b))
                .fold(0.0, f64::max);
            if dev > self.opts.chord_tolerance * side {
                why.push((
                    format!("a curve strays {:.3} cell sides from its chord", dev / side),
                    vec![i],
                ));
                continue;
            }
            for &m in &cell_nodes {
                if m != p.a && m != p.b && crate::geometry::point_in_polygon(pos(m), &poly) {
                    why.push(("a node lies between a curve and its chord".into(), vec![i]));
                }
            }
            for &(j, q) in &pieces {
                if j == i {
                    continue;
                }
                let (qa, qb) = (pos(q.a), pos(q.b));
                for w in poly.windows(2) {
                    if crate::predicates::segments_conflict(w[0], w[1], qa, qb) {
                        why.push(("a chord crosses another curve".into(), vec![i, j]));
                        break;
                    }
                }
            }
        }
        why
    }

    /// At the depth limit, splits offending pieces at interior parameters until every leaf
    /// is simple.
    fn fix_at_depth_limit(&mut self) -> Result<(), PartitionError> {
        for c in self.leaves() {
            for round in 0..12 {
                let why = self.simple(c);
                let blamed: Vec<usize> = {
                    let mut b: Vec<usize> =
                        why.iter().flat_map(|(_, v)| v.iter().copied()).collect();
                    b.sort_unstable();
                    b.dedup();
                    b
                };
                if why.is_empty()
                    || (blamed.is_empty() && why.iter().all(|(w, _)| w.contains("model vertices")))
                {
                    break;
                }
                if round == 11 || blamed.is_empty() {
                    return Err(self.too_fine(c, &why[0].0));
                }
                let bb = self.cell_box(c);
                let mut ct = self.cells[c as usize]
                    .content
                    .take()
                    .expect("non-simple leaf has content");
                let mut new_pieces = Vec::with_capacity(ct.pieces.len() + blamed.len());
                let mut failed = None;
                for (i, p) in ct.pieces.iter().enumerate() {
                    if blamed.binary_search(&i).is_err() {
                        new_pieces.push(*p);
                        continue;
                    }
                    match self.curve_node(p, &bb) {
                        Some((t, n)) => {
                            new_pieces.push(Piece { tb: t, b: n, ..*p });
                            new_pieces.push(Piece { ta: t, a: n, ..*p });
                        }
                        None => {
                            failed = Some(i);
                            new_pieces.push(*p);
                        }
                    }
                }
                ct.pieces = new_pieces;
                self.cells[c as usize].content = Some(ct);
                if failed.is_some() {
                    return Err(self.too_fine(c, &why[0].0));
                }
            }
        }
        Ok(())
    }

    /// A new node on a piece's curve strictly inside the box, near the middle of the piece.
    fn curve_node(&mut self, p: &Piece, bb: &BBox) -> Option<(f64, u32)> {
        let curve = &self.curves[self.edge_curve[p.edge as usize] as usize];
        for f in [0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8] {
            let t = p.ta + f * (p.tb - p.ta);
            if !(t > p.ta && t < p.tb) {
                continue;
            }
            let q = curve.eval(t);
            if q.x > bb.min.x && q.x < bb.max.x && q.y > bb.min.y && q.y < bb.max.y {
                let n = self.node(q, NodeKind::OnEdge(p.edge, t));
                return Some((t, n));
            }
        }
        None
    }

    fn too_fine(&self, c: u32, what: &str) -> PartitionError {
        let bb = self.cell_box(c);
        let m = self.frame.to_model(bb.center());
        PartitionError::TooFine {
            x: m.x,
            y: m.y,
            depth: self.cells[c as usize].depth,
            side: bb.size().x * self.frame.side,
            what: what.to_string(),
        }
    }

    /// Labels every leaf without chords (§2.1.1.5 sweep), by propagation across shared
    /// sides from leaves whose label is known.
    fn label_leaves(&mut self) -> Result<(), PartitionError> {
        let leaves = self.leaves();
        let mut queue = std::collections::VecDeque::new();
        for &c in &leaves {
            if !self.chords(c).is_empty() {
                continue;
            }
            if self.cells[c as usize].label != Label::Unknown {
                queue.push_back(c);
                continue;
            }
            // on-side pieces tell the interior label directly
            if let Some(l) = self.label_from_on_side(c)? {
                self.cells[c as usize].label = l;
                queue.push_back(c);
            }
        }
        // seeds from leaves with chords: their unlabeled chord-free neighbours
        for &c in &leaves {
            if self.chords(c).is_empty() {
                continue;
            }
            for dir in DIRS {
                for n in self.leaf_neighbors(c, dir) {
                    if self.cells[n as usize].label == Label::Unknown && self.chords(n).is_empty() {
                        if let Some(l) = self.label_across(c, n, dir) {
                            self.cells[n as usize].label = l;
                            queue.push_back(n);
                        }
                    }
                }
            }
        }
        while let Some(c) = queue.pop_front() {
            for dir in DIRS {
                for n in self.leaf_neighbors(c, dir) {
                    if self.cells[n as usize].label != Label::Unknown || !self.chords(n).is_empty()
                    {
                        continue;
                    }
                    let l = self
                        .label_across(c, n, dir)
                        .unwrap_or(self.cells[c as usize].label);
                    self.cells[n as usize].label = l;
                    queue.push_back(n);
                }
            }
        }
        // components touching nothing (a model without edges)
        for &c in &leaves {
            if self.cells[c as usize].label == Label::Unknown && self.chords(c).is_empty() {
                self.cells[c as usize].label = Label::Exterior;
            }
        }
        Ok(())
    }

    /// The interior label of a chord-free leaf from the on-side pieces it holds.
    fn label_from_on_side(&self, c: u32) -> Result<Option<Label>, PartitionError> {
        let Some(ct) = &self.cells[c as usize].content else {
            return Ok(None);
        };
        let bb = self.cell_box(c);
        let center = bb.center();
        let mut found = None;
        for p in &ct.pieces {
            if self.on_side(p, &bb).is_some() {
                let l = self.interior_side_label(p, center);
                match found {
                    None => found = Some(l),
                    Some(f) if f != l => {
                        let m = self.frame.to_model(center);
                        return Err(PartitionError::Inconsistent { x: m.x, y: m.y });
                    }
                    _ => {}
                }
            }
        }
        Ok(found)
    }

    /// The label on the side of piece `p` where point `q` lies.
    pub(crate) fn interior_side_label(&self, p: &Piece, q: P2) -> Label {
        let (a, b) = (self.nodes[p.a as usize], self.nodes[p.b as usize]);
        let s = &self.edge_sides[p.edge as usize];
        if crate::predicates::orient(a, b, q) > 0.0 {
            s[0]
        } else {
            s[1]
        }
    }

    /// The label that chord-free leaf `n` gets from its neighbour `c` (across `dir` of `c`):
    /// located at a point of the shared side away from every node on it.
    fn label_across(&self, c: u32, n: u32, dir: Dir) -> Option<Label> {
        let (bc, bn) = (self.cell_box(c), self.cell_box(n));
        // shared segment
        let (axis, v, lo, hi) = match dir {
            Dir::W => (
                0u8,
                bc.min.x,
                bc.min.y.max(bn.min.y),
                bc.max.y.min(bn.max.y),
            ),
            Dir::E => (
                0u8,
                bc.max.x,
                bc.min.y.max(bn.min.y),
                bc.max.y.min(bn.max.y),
            ),
            Dir::S => (
                1u8,
                bc.min.y,
                bc.min.x.max(bn.min.x),
                bc.max.x.min(bn.max.x),
            ),
            Dir::N => (
                1u8,
                bc.max.y,
                bc.min.x.max(bn.min.x),
                bc.max.x.min(bn.max.x),
            ),
        };
        // widest gap between nodes on the shared segment (from the cells' pieces)
        let mut stops = vec![lo, hi];
        for cell in [c, n] {
            if let Some(ct) = &self.cells[cell as usize].content {
                for p in &ct.pieces {
                    for node in [p.a, p.b] {
                        let q = self.nodes[node as usize];
                        let (on, along) = if axis == 0 { (q.x, q.y) } else { (q.y, q.x) };
                        if on == v && along > lo && along < hi {
                            stops.push(along);
                        }
                    }
                }
                for &vx in &ct.vertices {
                    let q = self.nodes[self.vertex_node[vx as usize] as usize];
                    let (on, along) = if axis == 0 { (q.x, q.y) } else { (q.y, q.x) };
                    if on == v && along > lo && along < hi {
                        stops.push(along);
                    }
                }
            }
        }
        stops.sort_by(|a, b| a.total_cmp(b));
        let (mut best, mut gap) = (0.5 * (lo + hi), -1.0);
        for w in stops.windows(2) {
            if w[1] - w[0] > gap {
                gap = w[1] - w[0];
                best = 0.5 * (w[0] + w[1]);
            }
        }
        let p = if axis == 0 {
            P2::new(v, best)
        } else {
            P2::new(best, v)
        };
        // an edge lying along the shared side at p separates the two leaves
        for cell in [c, n] {
            if let Some(ct) = &self.cells[cell as usize].content {
                let bb = self.cell_box(cell);
                for pc in &ct.pieces {
                    if self.on_side(pc, &bb).is_some() {
                        let (a, b) = (self.nodes[pc.a as usize], self.nodes[pc.b as usize]);
                        if on_segment(a, b, p) {
                            return Some(self.interior_side_label(pc, bn.center()));
                        }
                    }
                }
            }
        }
        let chords = self.chords(c);
        if chords.is_empty() {
            let l = self.cells[c as usize].label;
            return if l == Label::Unknown { None } else { Some(l) };
        }
        self.locate(&chords, p)
    }

    /// The label of the region, among the given chords, that holds point `p` (a ray from
    /// `p` to a point on a chord; the first chord crossed tells the side).
    pub(crate) fn locate(&self, chords: &[Piece], p: P2) -> Option<Label> {
        let pos = |n: u32| self.nodes[n as usize];
        let mut order: Vec<usize> = (0..chords.len()).collect();
        let mid = |c: &Piece| pos(c.a).mid(pos(c.b));
        order.sort_by(|&i, &j| {
            mid(&chords[i])
                .dist(p)
                .total_cmp(&mid(&chords[j]).dist(p))
                .then(i.cmp(&j))
        });
        for f in [0.5, 0.3, 0.7, 0.1, 0.9] {
            'target: for &i in &order {
                let target = pos(chords[i].a).lerp(pos(chords[i].b), f);
                let mut best: Option<(f64, usize)> = None;
                for (j, ch) in chords.iter().enumerate() {
                    let (a, b) = (pos(ch.a), pos(ch.b));
                    let o1 = crate::predicates::orient(a, b, p);
                    if o1 == 0.0 {
                        continue 'target; // p on the chord's line: try another ray
                    }
                    if j == i {
                        let s = 1.0;
                        if best.is_none_or(|(d, _)| s < d) {
                            best = Some((s, j));
                        }
                        continue;
                    }
                    let o2 = crate::predicates::orient(a, b, target);
                    let o3 = crate::predicates::orient(p, target, a);
                    let o4 = crate::predicates::orient(p, target, b);
                    if o3 == 0.0 || o4 == 0.0 {
                        if (o1 > 0.0) != (o2 > 0.0) || o2 == 0.0 {
                            continue 'target; // the ray passes through a chord end
                        }
                        continue;
                    }
                    if (o1 > 0.0) != (o2 > 0.0) && o2 != 0.0 && (o3 > 0.0) != (o4 > 0.0) {
                        // crossing at fraction s along p → target
                        let s = o1 / (o1 - o2);
                        if best.is_none_or(|(d, _)| s < d) {
                            best = Some((s, j));
                        }
                    }
                }
                if let Some((_, j)) = best {
                    return Some(self.interior_side_label(&chords[j], p));
                }
            }
        }
        None
    }

    /// Registers every node lying on a dyadic grid line, for perimeter queries.
    fn finish_lines(&mut self) {
        let scale = (1u64 << self.opts.max_depth.max(1)) as f64;
        let dyadic = |v: f64| (0.0..=1.0).contains(&v) && (v * scale).fract() == 0.0;
        let mut lines: HashMap<(u8, u64), Vec<(f64, u32)>> = HashMap::new();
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

    /// Nodes on the perimeter of a leaf, counter-clockwise from its lower-left corner.
    pub(crate) fn perimeter(&self, c: u32) -> Vec<u32> {
        let bb = self.cell_box(c);
        let mut out = Vec::with_capacity(8);
        let mut push_range = |axis: u8, v: f64, lo: f64, hi: f64, rev: bool| {
            let Some(line) = self.lines.get(&(axis, v.to_bits())) else {
                return;
            };
            let start = line.partition_point(|e| e.0 < lo);
            let end = line.partition_point(|e| e.0 <= hi);
            let slice = &line[start..end];
            // each side from its first corner up to (excluding) the next side's corner
            if rev {
                for e in slice.iter().rev() {
                    if e.0 > lo {
                        out.push(e.1);
                    }
                }
            } else {
                for e in slice {
                    if e.0 < hi {
                        out.push(e.1);
                    }
                }
            }
        };
        push_range(1, bb.min.y, bb.min.x, bb.max.x, false); // south, west → east
        push_range(0, bb.max.x, bb.min.y, bb.max.y, false); // east, south → north
        push_range(1, bb.max.y, bb.min.x, bb.max.x, true); // north, east → west
        push_range(0, bb.min.x, bb.min.y, bb.max.y, true); // west, north → south
        out
    }

    /// Model vertices strictly inside a leaf, and extra curve nodes strictly inside.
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

    /// Number of leaves.
    pub fn num_leaves(&self) -> usize {
        self.cells.iter().filter(|c| c.is_leaf()).count()
    }

    /// The unit frame of the root cell.
    pub fn frame(&self) -> Frame {
        self.frame
    }
}

/// Side of a cell at `depth` in the unit frame.
pub(crate) fn cell_side(depth: u8) -> f64 {
    1.0 / (1u64 << depth) as f64
}

fn clamp_unit(p: P2) -> P2 {
    P2::new(p.x.clamp(0.0, 1.0), p.y.clamp(0.0, 1.0))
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
