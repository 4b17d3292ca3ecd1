//! Classification and output (DESIGN "Classification and output"): turns the partition and
//! the per-leaf triangles into the neutral [`Mesh`], with every node and element tagged with
//! the model entity it lies on.
//!
//! # Numbering (canonical, independent of the thread count)
//!
//! * **Triangles** in quadtree (Z) order of their leaves — the implicit leaves of a
//!   uniform block in Z order too — and within a leaf in the order of its triangulation.
//! * **Nodes** leaf by leaf in the same Z order of the materialised leaves, where each node
//!   belongs to the leaf whose half-open box `[x0, x1) × [y0, y1)` (closed at the root's
//!   east and north sides) holds it, and only nodes used by an element are numbered. A
//!   meshed uniform block numbers the lower-left corners of its implicit leaves in Z order,
//!   then its own border nodes (hanging midpoints on its west and south sides, template
//!   centres, and its east and north corners where it touches the root's east or north
//!   side) in Z order of the implicit leaf holding them. Every other leaf numbers the nodes
//!   it holds in increasing order of their key (lattice point `(i, j)` by `i` then `j`;
//!   then special nodes in creation order; then its template centre).
//!
//! So a node's number is a function of the final tree alone, computed without a global
//! table: the interior of a block by formula, everything else (the seams between blocks
//! and the boundary leaves, which grow with the boundary and not with the area) from one
//! sorted list. Leaves are triangulated and emitted in parallel into disjoint slices of the
//! output.
//!
//! # Classification
//!
//! * Model vertices are points (dim 0), model edges are chains of line elements (dim 1)
//!   running in the edge's direction, kept faces are surfaces (dim 2). A node is classified
//!   on the lowest-dimensional kept entity it lies on; a node on no kept vertex or edge
//!   takes the surface of the first triangle (in output order of the leaves) using it.
//! * Removed faces and (unless asked for) the exterior produce no triangles. A meshed
//!   exterior is one more surface; when the root cell does not touch the model, its four
//!   sides become curves of their own (the air-box boundary) in a physical group
//!   `exterior_boundary`.
//! * Physical groups: a face's `physical` attribute, else its source layer, else
//!   `face<N>`; faces sharing a name share the group. Edges and vertices get groups only
//!   from their `physical` attribute.

use crate::model::{Model, Side};
use crate::quadtree::{
    corner_key, key_kind, special_key, Dir, Key, KeyKind, Label, NodeKind, Tree, NONE,
};
use crate::triangulate::{
    chord_regions, key_pos_in, template, template_count, template_ring, triangulate_leaf, CellMesh,
    TriangulateError,
};
use qdconvert_exporters::{
    CurveEntity, EntityRef, Mesh, PhysicalGroup, PointEntity, SurfaceEntity,
};
use qdconvert_geom::P2;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Output options of classification.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ClassifyOptions {
    pub exterior: bool,
    pub partitions: u32,
}

#[inline]
fn spread(x: u32) -> u64 {
    let mut x = x as u64;
    x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
    x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333_3333_3333;
    x = (x | (x << 1)) & 0x5555_5555_5555_5555;
    x
}

#[inline]
fn compact(x: u64) -> u32 {
    let mut x = x & 0x5555_5555_5555_5555;
    x = (x | (x >> 1)) & 0x3333_3333_3333_3333;
    x = (x | (x >> 2)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x >> 4)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x >> 8)) & 0x0000_ffff_0000_ffff;
    x = (x | (x >> 16)) & 0x0000_0000_ffff_ffff;
    x as u32
}

/// Z-order (Morton) index of `(i, j)`: the bits of `i` at the even positions.
#[inline]
pub(crate) fn morton(i: u32, j: u32) -> u64 {
    spread(i) | (spread(j) << 1)
}

/// Inverse of [`morton`].
#[inline]
pub(crate) fn demorton(k: u64) -> (u32, u32) {
    (compact(k), compact(k >> 1))
}

#[inline]
fn bit(mask: &[u64], k: u32) -> bool {
    mask[(k >> 6) as usize] & (1u64 << (k & 63)) != 0
}

/// Entity tags of the output.
pub(crate) struct Tags {
    pub face_tag: Vec<u32>,
    pub exterior_tag: u32,
    pub edge_tag: Vec<u32>,
    pub vertex_tag: Vec<u32>,
    /// First free curve tag and point tag (for the air box).
    pub next_curve: u32,
    pub next_point: u32,
}

impl Tags {
    pub(crate) fn new(model: &Model, exterior: bool) -> Tags {
        let nfaces = model.faces.len();
        // Surface tags: kept faces in order, then the exterior.
        let mut face_tag = vec![0u32; nfaces];
        let mut next = 1u32;
        for (i, f) in model.faces.iter().enumerate() {
            if !f.attrs.remove {
                face_tag[i] = next;
                next += 1;
            }
        }
        let exterior_tag = if exterior { next } else { 0 };
        let side_kept = |s: Side| match s {
            Side::Face(f) => face_tag[f.0 as usize] != 0,
            Side::Exterior => exterior,
        };
        // Kept edges and vertices.
        let mut edge_tag = vec![0u32; model.edges.len()];
        let mut nt = 1u32;
        for (i, s) in model.sides.iter().enumerate() {
            if side_kept(s[0]) || side_kept(s[1]) {
                edge_tag[i] = nt;
                nt += 1;
            }
        }
        let mut vertex_kept = vec![false; model.vertices.len()];
        for (i, e) in model.edges.iter().enumerate() {
            if edge_tag[i] != 0 {
                vertex_kept[e.start.0 as usize] = true;
                vertex_kept[e.end.0 as usize] = true;
            }
        }
        for (fi, f) in model.faces.iter().enumerate() {
            if face_tag[fi] != 0 {
                for v in &f.embedded_vertices {
                    vertex_kept[v.0 as usize] = true;
                }
            }
        }
        let mut vertex_tag = vec![0u32; model.vertices.len()];
        let mut vt = 1u32;
        for (i, k) in vertex_kept.iter().enumerate() {
            if *k {
                vertex_tag[i] = vt;
                vt += 1;
            }
        }
        Tags {
            face_tag,
            exterior_tag,
            edge_tag,
            vertex_tag,
            next_curve: nt,
            next_point: vt,
        }
    }

    /// Surface tag of a label; 0 when it produces no triangles.
    #[inline]
    pub(crate) fn surface(&self, l: Label) -> u32 {
        match l {
            Label::Face(f) => self.face_tag[f as usize],
            Label::Exterior => self.exterior_tag,
            Label::Unknown => 0,
        }
    }
}

/// A meshed uniform block: its implicit grid and its border.
pub(crate) struct BlockPlan {
    /// Implicit leaves per side.
    pub n: u32,
    /// Their depth.
    pub t: u8,
    /// Lower-left implicit leaf, at depth `t`.
    pub i0: u32,
    pub j0: u32,
    /// Per side (W, E, S, N): bit `k` set when the neighbour across border leaf `k` is
    /// finer (a hanging midpoint).
    pub masks: [Vec<u64>; 4],
    pub east_root: bool,
    pub north_root: bool,
    /// Own border nodes (after the `n²` corners), unit frame, in numbering order.
    pub extras: Vec<P2>,
    /// Keys of the own border nodes other than centres → local index.
    pub extras_sorted: Vec<(Key, u32)>,
    /// Local index of the own west and south midpoints per border leaf (NONE if absent).
    pub w_mid: Vec<u32>,
    pub s_mid: Vec<u32>,
    /// Morton index of each border leaf with a midpoint, and the number of template
    /// triangles beyond two in the border leaves before it.
    pub border: Vec<(u64, u64)>,
    /// Local index of the centre of each border leaf that has one, by Morton index.
    pub centres: Vec<(u64, u32)>,
    /// Triangles of the block.
    pub tris: u64,
}

impl BlockPlan {
    /// Midpoints of implicit leaf `(i, j)`: bits W, E, S, N.
    #[inline]
    fn mids(&self, i: u32, j: u32) -> u32 {
        let n = self.n;
        let mut m = 0;
        if i == 0 && bit(&self.masks[0], j) {
            m |= 1;
        }
        if i + 1 == n && bit(&self.masks[1], j) {
            m |= 2;
        }
        if j == 0 && bit(&self.masks[2], i) {
            m |= 4;
        }
        if j + 1 == n && bit(&self.masks[3], i) {
            m |= 8;
        }
        m
    }

    /// Offset of the first triangle of the implicit leaf with Morton index `k`.
    #[inline]
    fn tri_off(&self, k: u64) -> u64 {
        let p = self.border.partition_point(|e| e.0 < k);
        let extra = if p == 0 {
            0
        } else {
            let (m, before) = self.border[p - 1];
            let (i, j) = demorton(m);
            before + (template_count(self.mids(i, j).count_ones()) - 2) as u64
        };
        2 * k + extra
    }
}

/// Plans block `c` (an empty leaf): its side masks, own border nodes and triangle count.
fn plan_block(tree: &Tree, c: u32) -> BlockPlan {
    let md = tree.opts.max_depth;
    let cell = &tree.cells[c as usize];
    let (t, d) = (cell.target, cell.depth);
    let n = 1u32 << (t - d);
    let (i0, j0) = (cell.ix << (t - d), cell.iy << (t - d));
    let words = (n as usize).div_ceil(64);
    let mut masks: [Vec<u64>; 4] = std::array::from_fn(|_| vec![0u64; words]);
    let mut across = Vec::new();
    for (si, dir) in [Dir::W, Dir::E, Dir::S, Dir::N].into_iter().enumerate() {
        across.clear();
        tree.across_leaves(c, dir, &mut across);
        for &x in &across {
            let xc = &tree.cells[x as usize];
            if xc.target <= t {
                continue;
            }
            let (along, base) = match dir {
                Dir::W | Dir::E => (xc.iy, j0),
                Dir::S | Dir::N => (xc.ix, i0),
            };
            let (lo, hi) = if xc.depth <= t {
                let s = t - xc.depth;
                ((along as u64) << s, ((along as u64) + 1) << s)
            } else {
                let s = xc.depth - t;
                let l = (along >> s) as u64;
                (l, l + 1)
            };
            let lo = lo.max(base as u64) - base as u64;
            let hi = hi.min(base as u64 + n as u64) - base as u64;
            for k in lo..hi {
                masks[si][(k >> 6) as usize] |= 1u64 << (k & 63);
            }
        }
    }
    let full = 1u64 << t;
    let east_root = (i0 + n) as u64 == full;
    let north_root = (j0 + n) as u64 == full;
    let mut plan = BlockPlan {
        n,
        t,
        i0,
        j0,
        masks,
        east_root,
        north_root,
        extras: Vec::new(),
        extras_sorted: Vec::new(),
        w_mid: Vec::new(),
        s_mid: Vec::new(),
        border: Vec::new(),
        centres: Vec::new(),
        tris: 2 * (n as u64) * (n as u64),
    };
    // border leaves in Z order
    let mut border: Vec<(u64, u32, u32)> = Vec::new();
    if n == 1 {
        border.push((0, 0, 0));
    } else {
        for i in 0..n {
            border.push((morton(i, 0), i, 0));
            border.push((morton(i, n - 1), i, n - 1));
        }
        for j in 1..n - 1 {
            border.push((morton(0, j), 0, j));
            border.push((morton(n - 1, j), n - 1, j));
        }
    }
    border.sort_unstable();
    let any_mid = plan.masks.iter().any(|m| m.iter().any(|&w| w != 0));
    if any_mid {
        plan.w_mid = vec![NONE; n as usize];
        plan.s_mid = vec![NONE; n as usize];
    }
    let sh = md - t;
    let unit = crate::quadtree::cell_side(md);
    let lattice = |i: u64, j: u64| P2::new(i as f64 * unit, j as f64 * unit);
    let mut extra_tris = 0u64;
    for &(m, i, j) in &border {
        let mids = plan.mids(i, j);
        if mids & 1 != 0 {
            let (li, lj) = (
                ((i0 as u64) << 1) << (sh - 1),
                ((2 * (j0 + j) as u64) + 1) << (sh - 1),
            );
            plan.w_mid[j as usize] = plan.extras.len() as u32;
            plan.extras_sorted
                .push((corner_key(li as u32, lj as u32), plan.extras.len() as u32));
            plan.extras.push(lattice(li, lj));
        }
        if mids & 4 != 0 {
            let (li, lj) = (
                ((2 * (i0 + i) as u64) + 1) << (sh - 1),
                ((j0 as u64) << 1) << (sh - 1),
            );
            plan.s_mid[i as usize] = plan.extras.len() as u32;
            plan.extras_sorted
                .push((corner_key(li as u32, lj as u32), plan.extras.len() as u32));
            plan.extras.push(lattice(li, lj));
        }
        let count = mids.count_ones();
        if count >= 2 {
            let s1 = crate::quadtree::cell_side(t + 1);
            plan.centres.push((m, plan.extras.len() as u32));
            plan.extras.push(P2::new(
                (2 * (i0 + i) + 1) as f64 * s1,
                (2 * (j0 + j) + 1) as f64 * s1,
            ));
        }
        let closure = |ci: u32, cj: u32, plan: &mut BlockPlan| {
            let (li, lj) = (((i0 + ci) as u64) << sh, ((j0 + cj) as u64) << sh);
            plan.extras_sorted
                .push((corner_key(li as u32, lj as u32), plan.extras.len() as u32));
            plan.extras.push(lattice(li, lj));
        };
        if east_root && i + 1 == n {
            closure(n, j, &mut plan);
        }
        if north_root && j + 1 == n {
            closure(i, n, &mut plan);
        }
        if east_root && north_root && i + 1 == n && j + 1 == n {
            closure(n, n, &mut plan);
        }
        if count > 0 {
            plan.border.push((m, extra_tris));
            extra_tris += (template_count(count) - 2) as u64;
        }
    }
    plan.tris += extra_tris;
    plan.extras_sorted.sort_unstable();
    plan
}

/// Global ids of a block's border nodes, once every leaf has its place in the output.
struct Links {
    /// Points `(n, j)` for `j = 0..=n` and `(i, n)` for `i = 0..=n`.
    east: Vec<u32>,
    north: Vec<u32>,
    /// East and north midpoints per border leaf (NONE if absent).
    e_mid: Vec<u32>,
    n_mid: Vec<u32>,
    /// Model x of the grid lines `i0 + i` and y of `j0 + j`, `i, j = 0..=n`.
    xs: Vec<f64>,
    ys: Vec<f64>,
}

/// A node used by elements but not numbered by a meshed block (see the module doc).
#[derive(Clone, Copy, Debug)]
struct Seam {
    key: Key,
    /// Position of the owner leaf in the leaf order.
    owner: u32,
    /// Order of first use: (leaf position << 32 | triangle), MAX for lines and points.
    rank: u64,
    /// Surface of the first triangle using it (0 for lines and points).
    surface: u32,
}

/// Per materialised leaf: its place in the output.
#[derive(Clone, Copy, Debug, Default)]
struct LeafPlan {
    /// Surface of the leaf's label (empty leaves).
    surface: u32,
    /// Nodes numbered by the block (corners and own border nodes).
    block_nodes: u32,
    /// Range of its seam nodes in the owner-sorted seam list.
    seam_start: u32,
    seam_end: u32,
    /// Output triangles.
    tris: u64,
    node_base: u32,
    tri_base: u64,
}

/// Everything emission reads.
struct Ctx<'a> {
    tree: &'a Tree,
    tags: &'a Tags,
    leaves: &'a [u32],
    leaf_pos: Vec<u32>,
    plans: Vec<LeafPlan>,
    blocks: Vec<Option<BlockPlan>>,
    links: Vec<Option<Links>>,
    meshes: Vec<Option<CellMesh>>,
    /// Seam nodes sorted by owner then key; and (key, id) sorted by key.
    seams: Vec<Seam>,
    seam_ids: Vec<(Key, u32)>,
    total_tris: u64,
    parts: u32,
}

impl Ctx<'_> {
    /// The leaf position owning a tree key.
    #[inline]
    fn owner(&self, k: Key) -> u32 {
        match key_kind(k) {
            KeyKind::Local(leaf, _) => leaf,
            _ => self.leaf_pos[self.tree.find_leaf(self.tree.key_pos(k)) as usize],
        }
    }

    /// True when the leaf at `pos` is a meshed block.
    #[inline]
    fn kept_block(&self, pos: u32) -> bool {
        self.blocks[pos as usize].is_some()
    }

    /// The output id of a node, if it is numbered.
    fn node_id(&self, k: Key) -> Option<u32> {
        if let KeyKind::Corner(i, j) = key_kind(k) {
            let pos = self.owner(k);
            if let Some(b) = &self.blocks[pos as usize] {
                let base = self.plans[pos as usize].node_base;
                let sh = self.tree.opts.max_depth - b.t;
                let low = (1u32 << sh) - 1;
                if i & low == 0 && j & low == 0 {
                    let (ii, jj) = ((i >> sh).wrapping_sub(b.i0), (j >> sh).wrapping_sub(b.j0));
                    if ii < b.n && jj < b.n {
                        return Some(base + morton(ii, jj) as u32);
                    }
                }
                let nn = b.n * b.n;
                return b
                    .extras_sorted
                    .binary_search_by_key(&k, |e| e.0)
                    .ok()
                    .map(|x| base + nn + b.extras_sorted[x].1);
            }
        }
        self.seam_ids
            .binary_search_by_key(&k, |e| e.0)
            .ok()
            .map(|x| self.seam_ids[x].1)
    }

    /// Subdomain of a leaf whose first triangle has index `start` (contiguous groups of
    /// about equal triangle count, boundaries on cell sides).
    #[inline]
    fn part_of(&self, start: u64) -> u32 {
        if self.parts <= 1 || self.total_tris == 0 {
            return 0;
        }
        let p = ((start as u128 * self.parts as u128) / self.total_tris as u128) as u32;
        p.min(self.parts - 1)
    }

    /// Model coordinates of a unit-frame point.
    #[inline]
    fn model(&self, p: P2) -> [f64; 2] {
        let q = self.tree.frame.to_model(p);
        [q.x, q.y]
    }

    /// The entity of a numbered node that no vertex or edge claims.
    fn entity_of(&self, k: Key, surface: u32) -> EntityRef {
        if let KeyKind::Special(n) = key_kind(k) {
            match self.tree.kinds[n as usize] {
                NodeKind::Vertex(v) if self.tags.vertex_tag[v as usize] != 0 => {
                    return EntityRef {
                        dim: 0,
                        tag: self.tags.vertex_tag[v as usize],
                    };
                }
                NodeKind::OnEdge(e, _) if self.tags.edge_tag[e as usize] != 0 => {
                    return EntityRef {
                        dim: 1,
                        tag: self.tags.edge_tag[e as usize],
                    };
                }
                _ => {}
            }
        }
        EntityRef {
            dim: 2,
            tag: surface,
        }
    }

    /// Unit position of a key.
    fn key_pos(&self, k: Key) -> P2 {
        match key_kind(k) {
            KeyKind::Local(leaf, i) => self.meshes[leaf as usize]
                .as_ref()
                .map(|m| m.extra[i as usize])
                .unwrap_or(P2::new(f64::NAN, f64::NAN)),
            _ => self.tree.key_pos(k),
        }
    }
}

/// Output slices of a run of leaves.
struct Out<'a> {
    nodes: &'a mut [[f64; 2]],
    entity: &'a mut [EntityRef],
    tris: &'a mut [[u32; 3]],
    surf: &'a mut [u32],
    qual: &'a mut [f64],
    depth: &'a mut [u8],
    part: &'a mut [u32],
}

impl<'a> Out<'a> {
    fn split_at(self, nodes: usize, tris: usize) -> (Out<'a>, Out<'a>) {
        let (n0, n1) = self.nodes.split_at_mut(nodes);
        let (e0, e1) = self.entity.split_at_mut(nodes);
        let (t0, t1) = self.tris.split_at_mut(tris);
        let (s0, s1) = self.surf.split_at_mut(tris);
        let (q0, q1) = self.qual.split_at_mut(tris);
        let (d0, d1) = self.depth.split_at_mut(tris);
        let (p0, p1) = self.part.split_at_mut(tris);
        (
            Out {
                nodes: n0,
                entity: e0,
                tris: t0,
                surf: s0,
                qual: q0,
                depth: d0,
                part: p0,
            },
            Out {
                nodes: n1,
                entity: e1,
                tris: t1,
                surf: s1,
                qual: q1,
                depth: d1,
                part: p1,
            },
        )
    }

    #[inline]
    fn tri(&mut self, at: usize, t: [u32; 3], p: [[f64; 2]; 3], s: u32, depth: u8, part: u32) {
        let pt = |q: [f64; 2]| P2::new(q[0], q[1]);
        self.tris[at] = t;
        self.surf[at] = s;
        self.qual[at] = crate::quality::quality(pt(p[0]), pt(p[1]), pt(p[2]));
        self.depth[at] = depth;
        self.part[at] = part;
    }
}

/// Triangles emitted per parallel task, about.
const GRAIN: u64 = 1 << 14;

/// Emits leaves `lo..hi` (positions) into `out`, which starts at leaf `lo`'s first node and
/// triangle; in parallel, split where the triangle count halves.
fn emit_leaves(ctx: &Ctx, lo: usize, hi: usize, out: Out) {
    let (t0, t1) = (
        ctx.plans[lo].tri_base,
        if hi < ctx.plans.len() {
            ctx.plans[hi].tri_base
        } else {
            ctx.total_tris
        },
    );
    if hi - lo > 1 && t1 - t0 > GRAIN {
        let half = t0 + (t1 - t0) / 2;
        let mut m = lo + ctx.plans[lo..hi].partition_point(|p| p.tri_base <= half);
        m = m.clamp(lo + 1, hi - 1);
        let nodes = (ctx.plans[m].node_base - ctx.plans[lo].node_base) as usize;
        let tris = (ctx.plans[m].tri_base - t0) as usize;
        let (a, b) = out.split_at(nodes, tris);
        rayon::join(|| emit_leaves(ctx, lo, m, a), || emit_leaves(ctx, m, hi, b));
        return;
    }
    let mut out = out;
    for pos in lo..hi {
        let plan = ctx.plans[pos];
        let nodes = plan.block_nodes as usize + (plan.seam_end - plan.seam_start) as usize;
        let (here, rest) = out.split_at(nodes, plan.tris as usize);
        out = rest;
        emit_leaf(ctx, pos, here);
    }
}

/// Emits one materialised leaf: its nodes and triangles.
fn emit_leaf(ctx: &Ctx, pos: usize, out: Out) {
    let plan = ctx.plans[pos];
    let (blocknodes, seam_out) = out.split_at(plan.block_nodes as usize, 0);
    // seam nodes held by this leaf
    for (r, s) in ctx.seams[plan.seam_start as usize..plan.seam_end as usize]
        .iter()
        .enumerate()
    {
        seam_out.nodes[r] = ctx.model(ctx.key_pos(s.key));
        seam_out.entity[r] = ctx.entity_of(s.key, s.surface);
    }
    if let Some(b) = &ctx.blocks[pos] {
        // the seam part is empty for a block; its triangles are in `seam_out`
        let links = ctx.links[pos].as_ref().expect("a meshed block has links");
        let out = Out {
            nodes: blocknodes.nodes,
            entity: blocknodes.entity,
            tris: seam_out.tris,
            surf: seam_out.surf,
            qual: seam_out.qual,
            depth: seam_out.depth,
            part: seam_out.part,
        };
        emit_block(ctx, pos, b, links, out);
    } else if let Some(cm) = &ctx.meshes[pos] {
        let mut out = seam_out;
        let depth = ctx.tree.cells[ctx.leaves[pos] as usize].depth;
        let part = ctx.part_of(plan.tri_base);
        let mut at = 0;
        for (t, &l) in cm.tris.iter().zip(&cm.labels) {
            let s = ctx.tags.surface(l);
            if s == 0 {
                continue;
            }
            let ids = t.map(|k| ctx.node_id(k).expect("every used node is numbered"));
            let p = t.map(|k| ctx.model(key_pos_in(ctx.tree, cm, k)));
            out.tri(at, ids, p, s, depth, part);
            at += 1;
        }
    }
}

/// Emits a meshed block: corners (Z order) and own border nodes, then its triangles.
fn emit_block(ctx: &Ctx, pos: usize, b: &BlockPlan, links: &Links, out: Out) {
    let nn = (b.n as u64) * (b.n as u64);
    let plan = ctx.plans[pos];
    let (corners, extras) = out.split_at(nn as usize, b.tris as usize);
    let ent = EntityRef {
        dim: 2,
        tag: plan.surface,
    };
    for (k, p) in b.extras.iter().enumerate() {
        extras.nodes[k] = ctx.model(*p);
        extras.entity[k] = ent;
    }
    emit_block_range(ctx, pos, b, links, 0, nn, corners);
}

/// Emits the implicit leaves with Morton indices `k0..k1` (an aligned square) of a block.
fn emit_block_range(
    ctx: &Ctx,
    pos: usize,
    b: &BlockPlan,
    links: &Links,
    k0: u64,
    k1: u64,
    out: Out,
) {
    if k1 - k0 > GRAIN {
        let q = (k1 - k0) / 4;
        let (o0, rest) = out.split_at(q as usize, (b.tri_off(k0 + q) - b.tri_off(k0)) as usize);
        let (o1, rest) = rest.split_at(
            q as usize,
            (b.tri_off(k0 + 2 * q) - b.tri_off(k0 + q)) as usize,
        );
        let (o2, o3) = rest.split_at(
            q as usize,
            (b.tri_off(k0 + 3 * q) - b.tri_off(k0 + 2 * q)) as usize,
        );
        rayon::join(
            || {
                rayon::join(
                    || emit_block_range(ctx, pos, b, links, k0, k0 + q, o0),
                    || emit_block_range(ctx, pos, b, links, k0 + q, k0 + 2 * q, o1),
                )
            },
            || {
                rayon::join(
                    || emit_block_range(ctx, pos, b, links, k0 + 2 * q, k0 + 3 * q, o2),
                    || emit_block_range(ctx, pos, b, links, k0 + 3 * q, k1, o3),
                )
            },
        );
        return;
    }
    let mut out = out;
    let plan = ctx.plans[pos];
    let base = plan.node_base;
    let n = b.n;
    let s = plan.surface;
    let ent = EntityRef { dim: 2, tag: s };
    let (xs, ys) = (&links.xs, &links.ys);
    for k in k0..k1 {
        let (i, j) = demorton(k);
        let o = (k - k0) as usize;
        out.nodes[o] = [xs[i as usize], ys[j as usize]];
        out.entity[o] = ent;
    }
    let corner = |i: u32, j: u32| -> u32 {
        if i < n && j < n {
            base + morton(i, j) as u32
        } else if i == n {
            links.east[j as usize]
        } else {
            links.north[i as usize]
        }
    };
    let grid = |gi: u64, gj: u64, res: u8| -> [f64; 2] {
        let h = crate::quadtree::cell_side(res);
        ctx.model(P2::new(gi as f64 * h, gj as f64 * h))
    };
    let first = b.tri_off(k0);
    let mut at = 0usize;
    let tbase = plan.tri_base + first;
    let t = b.t;
    let extras_base = base + n * n;
    for k in k0..k1 {
        let (i, j) = demorton(k);
        let part = ctx.part_of(tbase + at as u64);
        let border = i == 0 || j == 0 || i + 1 == n || j + 1 == n;
        let mids = if border { b.mids(i, j) } else { 0 };
        let (x0, x1, y0, y1) = (
            xs[i as usize],
            xs[i as usize + 1],
            ys[j as usize],
            ys[j as usize + 1],
        );
        let bl = base + k as u32;
        if mids == 0 && i + 1 < n && j + 1 < n {
            // interior: all four corners are the block's own
            let br = base + morton(i + 1, j) as u32;
            let tr = base + morton(i + 1, j + 1) as u32;
            let tl = base + morton(i, j + 1) as u32;
            out.tri(at, [bl, br, tr], [[x0, y0], [x1, y0], [x1, y1]], s, t, part);
            out.tri(
                at + 1,
                [bl, tr, tl],
                [[x0, y0], [x1, y1], [x0, y1]],
                s,
                t,
                part,
            );
            at += 2;
            continue;
        }
        let (gi, gj) = ((b.i0 + i) as u64, (b.j0 + j) as u64);
        let mut ring: [Option<(u32, [f64; 2])>; 8] = [None; 8];
        ring[0] = Some((bl, [x0, y0]));
        ring[2] = Some((corner(i + 1, j), [x1, y0]));
        ring[4] = Some((corner(i + 1, j + 1), [x1, y1]));
        ring[6] = Some((corner(i, j + 1), [x0, y1]));
        if mids != 0 {
            if mids & 4 != 0 {
                ring[1] = Some((
                    extras_base + b.s_mid[i as usize],
                    grid(2 * gi + 1, 2 * gj, t + 1),
                ));
            }
            if mids & 2 != 0 {
                ring[3] = Some((links.e_mid[j as usize], grid(2 * gi + 2, 2 * gj + 1, t + 1)));
            }
            if mids & 8 != 0 {
                ring[5] = Some((links.n_mid[i as usize], grid(2 * gi + 1, 2 * gj + 2, t + 1)));
            }
            if mids & 1 != 0 {
                ring[7] = Some((
                    extras_base + b.w_mid[j as usize],
                    grid(2 * gi, 2 * gj + 1, t + 1),
                ));
            }
        }
        let centre = if mids.count_ones() >= 2 {
            let c = b
                .centres
                .binary_search_by_key(&k, |e| e.0)
                .map(|x| extras_base + b.centres[x].1)
                .unwrap_or(NONE);
            (c, grid(2 * gi + 1, 2 * gj + 1, t + 1))
        } else {
            (NONE, [0.0, 0.0])
        };
        template(&ring, centre, |tri| {
            out.tri(at, tri.map(|v| v.0), tri.map(|v| v.1), s, t, part);
            at += 1;
        });
    }
}

/// The leaves after triangulation: boundary leaves triangulated, meshed blocks planned.
pub(crate) struct Prepared {
    tags: Tags,
    blocks: Vec<Option<BlockPlan>>,
    meshes: Vec<Option<CellMesh>>,
    surfaces: Vec<u32>,
}

/// Triangulates the materialised leaves that are not empty and plans the meshed uniform
/// blocks (thesis §2.1.2), in parallel.
pub(crate) fn prepare(
    model: &Model,
    tree: &Tree,
    opts: &ClassifyOptions,
) -> Result<Prepared, TriangulateError> {
    let tags = Tags::new(model, opts.exterior);
    let work: Vec<(Option<BlockPlan>, Option<CellMesh>, u32)> = tree
        .leaf_order
        .par_iter()
        .enumerate()
        .map(|(p, &c)| {
            let cell = &tree.cells[c as usize];
            if cell.empty {
                let s = tags.surface(cell.label);
                Ok((
                    if s != 0 {
                        Some(plan_block(tree, c))
                    } else {
                        None
                    },
                    None,
                    s,
                ))
            } else {
                triangulate_leaf(tree, p as u32, c).map(|m| (None, Some(m), 0))
            }
        })
        .collect::<Result<_, _>>()?;
    let mut blocks = Vec::with_capacity(work.len());
    let mut meshes = Vec::with_capacity(work.len());
    let mut surfaces = Vec::with_capacity(work.len());
    for (b, m, s) in work {
        blocks.push(b);
        meshes.push(m);
        surfaces.push(s);
    }
    Ok(Prepared {
        tags,
        blocks,
        meshes,
        surfaces,
    })
}

/// Numbers and emits everything (the template triangles of uniform blocks included),
/// classifies it, and builds the mesh, in parallel.
pub(crate) fn assemble(
    model: &Model,
    tree: &Tree,
    prepared: Prepared,
    opts: &ClassifyOptions,
) -> Mesh {
    let Prepared {
        tags,
        blocks,
        meshes,
        surfaces,
    } = prepared;
    let leaves = &tree.leaf_order;
    let mut leaf_pos = vec![NONE; tree.cells.len()];
    for (p, &c) in leaves.iter().enumerate() {
        leaf_pos[c as usize] = p as u32;
    }
    let mut plans = vec![LeafPlan::default(); leaves.len()];
    for (p, &s) in surfaces.iter().enumerate() {
        plans[p].surface = s;
    }
    let mut ctx = Ctx {
        tree,
        tags: &tags,
        leaves,
        leaf_pos,
        plans,
        blocks,
        links: Vec::new(),
        meshes,
        seams: Vec::new(),
        seam_ids: Vec::new(),
        total_tris: 0,
        parts: opts.partitions.max(1),
    };
    // 2. seam nodes: used by an element, not numbered by a meshed block
    let md = tree.opts.max_depth;
    let uses: Vec<Vec<Seam>> = (0..leaves.len())
        .into_par_iter()
        .map(|p| {
            let mut v = Vec::new();
            if let Some(cm) = &ctx.meshes[p] {
                for (ti, (t, &l)) in cm.tris.iter().zip(&cm.labels).enumerate() {
                    let s = tags.surface(l);
                    if s == 0 {
                        continue;
                    }
                    for &k in t {
                        let owner = ctx.owner(k);
                        if !ctx.kept_block(owner) {
                            v.push(Seam {
                                key: k,
                                owner,
                                rank: ((p as u64) << 32) | ti as u64,
                                surface: s,
                            });
                        }
                    }
                }
                // line elements and points
                let c = leaves[p];
                if let Some(ct) = &tree.cells[c as usize].content {
                    let push = |n: u32, v: &mut Vec<Seam>| {
                        let k = special_key(n);
                        v.push(Seam {
                            key: k,
                            owner: ctx.owner(k),
                            rank: u64::MAX,
                            surface: 0,
                        });
                    };
                    for pc in &ct.pieces {
                        if tags.edge_tag[pc.edge as usize] != 0 {
                            push(pc.a, &mut v);
                            push(pc.b, &mut v);
                        }
                    }
                }
            } else if let Some(b) = &ctx.blocks[p] {
                let sh = md - b.t;
                let s = ctx.plans[p].surface;
                let check = |li: u64, lj: u64, v: &mut Vec<Seam>| {
                    let k = corner_key(li as u32, lj as u32);
                    let owner = ctx.owner(k);
                    if !ctx.kept_block(owner) {
                        v.push(Seam {
                            key: k,
                            owner,
                            rank: (p as u64) << 32,
                            surface: s,
                        });
                    }
                };
                let (n, i0, j0) = (b.n as u64, b.i0 as u64, b.j0 as u64);
                if !b.east_root {
                    for j in 0..=n {
                        check((i0 + n) << sh, (j0 + j) << sh, &mut v);
                    }
                    for j in 0..n {
                        if bit(&b.masks[1], j as u32) {
                            check(
                                (2 * (i0 + n)) << (sh - 1),
                                (2 * (j0 + j) + 1) << (sh - 1),
                                &mut v,
                            );
                        }
                    }
                }
                if !b.north_root {
                    let last = if b.east_root { n } else { n - 1 };
                    for i in 0..=last {
                        check((i0 + i) << sh, (j0 + n) << sh, &mut v);
                    }
                    for i in 0..n {
                        if bit(&b.masks[3], i as u32) {
                            check(
                                (2 * (i0 + i) + 1) << (sh - 1),
                                (2 * (j0 + n)) << (sh - 1),
                                &mut v,
                            );
                        }
                    }
                }
            }
            v
        })
        .collect();
    let mut seams: Vec<Seam> = uses.into_iter().flatten().collect();
    for (v, &tag) in tags.vertex_tag.iter().enumerate() {
        if tag != 0 {
            let k = special_key(tree.vertex_node[v]);
            seams.push(Seam {
                key: k,
                owner: ctx.owner(k),
                rank: u64::MAX,
                surface: 0,
            });
        }
    }
    seams.par_sort_unstable_by_key(|s| (s.key, s.rank));
    seams.dedup_by_key(|s| s.key);
    seams.par_sort_unstable_by_key(|s| (s.owner, s.key));
    // 3. counts and places
    {
        let mut si = 0usize;
        let (mut nb, mut tb) = (0u64, 0u64);
        for p in 0..leaves.len() {
            let start = si;
            while si < seams.len() && seams[si].owner as usize == p {
                si += 1;
            }
            let plan = &mut ctx.plans[p];
            plan.seam_start = start as u32;
            plan.seam_end = si as u32;
            if let Some(b) = &ctx.blocks[p] {
                plan.block_nodes = (b.n as u64 * b.n as u64 + b.extras.len() as u64) as u32;
                plan.tris = b.tris;
            } else if let Some(cm) = &ctx.meshes[p] {
                plan.tris = cm.labels.iter().filter(|&&l| tags.surface(l) != 0).count() as u64;
            }
            plan.node_base = nb as u32;
            plan.tri_base = tb;
            nb += plan.block_nodes as u64 + (si - start) as u64;
            tb += plan.tris;
        }
        assert!(nb < u32::MAX as u64, "more than 2^32 nodes");
        ctx.total_tris = tb;
    }
    let mut seam_ids: Vec<(Key, u32)> = Vec::with_capacity(seams.len());
    for (i, s) in seams.iter().enumerate() {
        let plan = &ctx.plans[s.owner as usize];
        let id = plan.node_base + plan.block_nodes + (i as u32 - plan.seam_start);
        seam_ids.push((s.key, id));
    }
    seam_ids.par_sort_unstable_by_key(|e| e.0);
    ctx.seams = seams;
    ctx.seam_ids = seam_ids;
    // 4. links of the blocks
    let links: Vec<Option<Links>> = (0..leaves.len())
        .into_par_iter()
        .map(|p| {
            let b = ctx.blocks[p].as_ref()?;
            let sh = md - b.t;
            let (n, i0, j0) = (b.n as u64, b.i0 as u64, b.j0 as u64);
            let id = |li: u64, lj: u64| {
                ctx.node_id(corner_key(li as u32, lj as u32))
                    .expect("a block's neighbour nodes are numbered")
            };
            let east = (0..=n)
                .map(|j| id((i0 + n) << sh, (j0 + j) << sh))
                .collect();
            let north = (0..=n)
                .map(|i| id((i0 + i) << sh, (j0 + n) << sh))
                .collect();
            let mids = |m: &[u64], f: &dyn Fn(u64) -> (u64, u64)| -> Vec<u32> {
                if m.iter().all(|&w| w == 0) {
                    return Vec::new();
                }
                (0..n)
                    .map(|k| {
                        if bit(m, k as u32) {
                            let (a, c) = f(k);
                            id(a, c)
                        } else {
                            NONE
                        }
                    })
                    .collect()
            };
            let e_mid = mids(&b.masks[1], &|j| {
                ((2 * (i0 + n)) << (sh - 1), (2 * (j0 + j) + 1) << (sh - 1))
            });
            let n_mid = mids(&b.masks[3], &|i| {
                ((2 * (i0 + i) + 1) << (sh - 1), (2 * (j0 + n)) << (sh - 1))
            });
            let h = crate::quadtree::cell_side(b.t);
            let xs = (0..=n)
                .map(|i| ctx.model(P2::new((i0 + i) as f64 * h, 0.0))[0])
                .collect();
            let ys = (0..=n)
                .map(|j| ctx.model(P2::new(0.0, (j0 + j) as f64 * h))[1])
                .collect();
            Some(Links {
                east,
                north,
                e_mid,
                n_mid,
                xs,
                ys,
            })
        })
        .collect();
    ctx.links = links;
    // 5. emission
    let num_nodes = ctx.plans.last().map_or(0, |p| {
        p.node_base as usize + p.block_nodes as usize + (p.seam_end - p.seam_start) as usize
    });
    let nt = ctx.total_tris as usize;
    let mut mesh = Mesh {
        num_partitions: ctx.parts,
        unit: String::new(),
        ..Default::default()
    };
    mesh.nodes = vec![[0.0; 2]; num_nodes];
    mesh.node_entity = vec![EntityRef { dim: 2, tag: 0 }; num_nodes];
    mesh.triangles = vec![[0; 3]; nt];
    mesh.triangle_surface = vec![0; nt];
    mesh.triangle_quality = vec![0.0; nt];
    mesh.triangle_depth = vec![0; nt];
    mesh.triangle_partition = vec![0; nt];
    if !leaves.is_empty() {
        let out = Out {
            nodes: &mut mesh.nodes,
            entity: &mut mesh.node_entity,
            tris: &mut mesh.triangles,
            surf: &mut mesh.triangle_surface,
            qual: &mut mesh.triangle_quality,
            depth: &mut mesh.triangle_depth,
            part: &mut mesh.triangle_partition,
        };
        emit_leaves(&ctx, 0, leaves.len(), out);
    }
    // 6. line elements: the chain of nodes along each kept edge, in parameter order
    let mut anchors: Vec<(u32, f64, u32)> = Vec::new();
    for (p, &c) in leaves.iter().enumerate() {
        if ctx.meshes[p].is_none() {
            continue;
        }
        if let Some(ct) = &tree.cells[c as usize].content {
            for pc in &ct.pieces {
                if tags.edge_tag[pc.edge as usize] != 0 {
                    anchors.push((pc.edge, pc.ta, pc.a));
                    anchors.push((pc.edge, pc.tb, pc.b));
                }
            }
        }
    }
    anchors.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)));
    anchors.dedup_by(|x, y| x.0 == y.0 && x.2 == y.2 && x.1 == y.1);
    let id_of = |n: u32| {
        ctx.node_id(special_key(n))
            .expect("every node of a kept edge is numbered")
    };
    let mut i = 0;
    while i < anchors.len() {
        let e = anchors[i].0;
        let mut j = i;
        while j < anchors.len() && anchors[j].0 == e {
            j += 1;
        }
        for w in anchors[i..j].windows(2) {
            if w[0].2 != w[1].2 {
                mesh.lines.push([id_of(w[0].2), id_of(w[1].2)]);
                mesh.line_curve.push(tags.edge_tag[e as usize]);
            }
        }
        i = j;
    }
    // 7. model vertices as point entities (embedded vertices may be used by no element)
    for (v, &tag) in tags.vertex_tag.iter().enumerate() {
        if tag != 0 {
            mesh.points.push(PointEntity {
                tag,
                node: id_of(tree.vertex_node[v]),
                physicals: Vec::new(),
            });
        }
    }
    // 8. entities and physical groups
    entities(model, &tags, &mut mesh, opts.exterior, &|()| {
        air_box_chains(&ctx)
    });
    mesh
}

/// Triangles, nodes and line elements predicted from the partition alone (see
/// [`crate::engine::Prediction`] for what is exact and what is estimated).
pub(crate) fn predict_counts(model: &Model, tree: &Tree, exterior: bool) -> (usize, usize, usize) {
    let tags = Tags::new(model, exterior);
    let per_leaf: Vec<(u64, u64)> = tree
        .leaf_order
        .par_iter()
        .map(|&c| {
            let cell = &tree.cells[c as usize];
            if cell.empty {
                if tags.surface(cell.label) == 0 {
                    return (0, 0);
                }
                let b = plan_block(tree, c);
                return (b.tris, (b.n as u64).pow(2) + b.extras.len() as u64);
            }
            let mut perim = Vec::new();
            tree.perimeter(c, &mut perim);
            let chords = tree.chords(c);
            let interior = tree.interior_nodes(c);
            let bb = tree.cell_box(c);
            let held = perim
                .iter()
                .filter(|(_, p)| {
                    (p.x < bb.max.x || bb.max.x == 1.0) && (p.y < bb.max.y || bb.max.y == 1.0)
                })
                .count() as u64
                + interior.len() as u64;
            let n = perim.len() as u64;
            if chords.is_empty() && interior.is_empty() {
                if tags.surface(cell.label) == 0 {
                    return (0, 0);
                }
                return match template_ring(tree, c, &perim) {
                    Some(_) if n >= 6 => (template_count((n - 4) as u32) as u64, held + 1),
                    Some(_) => (template_count((n - 4) as u32) as u64, held),
                    None => (n - 2, held),
                };
            }
            if interior.is_empty() {
                if let Ok(Some(regions)) = chord_regions(tree, c, &perim, &chords, cell.label) {
                    let kept: u64 = regions
                        .iter()
                        .filter(|(_, l)| tags.surface(*l) != 0)
                        .map(|(r, _)| r.len() as u64 - 2)
                        .sum();
                    return (kept, if kept > 0 { held } else { 0 });
                }
            }
            // sample the cell: the kept share of a 4×4 grid of points
            let total = n + 2 * interior.len() as u64 - 2;
            let mut kept = 0u64;
            for a in 0..4 {
                for b in 0..4 {
                    let q = P2::new(
                        bb.min.x + (a as f64 + 0.5) * 0.25 * (bb.max.x - bb.min.x),
                        bb.min.y + (b as f64 + 0.5) * 0.25 * (bb.max.y - bb.min.y),
                    );
                    let l = if chords.is_empty() {
                        Some(cell.label)
                    } else {
                        tree.locate(&chords, q)
                    };
                    if l.is_some_and(|l| tags.surface(l) != 0) {
                        kept += 1;
                    }
                }
            }
            ((total * kept + 8) / 16, if kept > 0 { held } else { 0 })
        })
        .collect();
    let triangles: u64 = per_leaf.iter().map(|e| e.0).sum();
    let nodes: u64 = per_leaf.iter().map(|e| e.1).sum();
    // line elements: as in `assemble`
    let mut anchors: Vec<(u32, f64, u32)> = Vec::new();
    for &c in &tree.leaf_order {
        if let Some(ct) = &tree.cells[c as usize].content {
            for pc in &ct.pieces {
                if tags.edge_tag[pc.edge as usize] != 0 {
                    anchors.push((pc.edge, pc.ta, pc.a));
                    anchors.push((pc.edge, pc.tb, pc.b));
                }
            }
        }
    }
    anchors.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)));
    anchors.dedup_by(|x, y| x.0 == y.0 && x.2 == y.2 && x.1 == y.1);
    let lines = anchors
        .windows(2)
        .filter(|w| w[0].0 == w[1].0 && w[0].2 != w[1].2)
        .count();
    (triangles as usize, nodes as usize, lines)
}

/// The four chains of output nodes along the root's sides (south, east, north, west,
/// counter-clockwise, each from its first corner to the next), or `None` when the model
/// touches the root boundary.
fn air_box_chains(ctx: &Ctx) -> Option<[Vec<u32>; 4]> {
    let tree = ctx.tree;
    let md = tree.opts.max_depth;
    // (axis of the side line, its value)
    let sides = [(1usize, 0.0f64), (0, 1.0), (1, 1.0), (0, 0.0)];
    let mut chains: [Vec<u32>; 4] = Default::default();
    let mut perim = Vec::new();
    for (si, &(axis, v)) in sides.iter().enumerate() {
        let mut pts: Vec<(f64, Key)> = Vec::new();
        for (p, &c) in ctx.leaves.iter().enumerate() {
            let bb = tree.cell_box(c);
            let on = if axis == 0 {
                if v == 0.0 {
                    bb.min.x == 0.0
                } else {
                    bb.max.x == 1.0
                }
            } else if v == 0.0 {
                bb.min.y == 0.0
            } else {
                bb.max.y == 1.0
            };
            if !on {
                continue;
            }
            if let Some(b) = &ctx.blocks[p] {
                let sh = md - b.t;
                for k in 0..=b.n {
                    let (i, j) = match (axis, v == 0.0) {
                        (1, true) => (b.i0 + k, b.j0),
                        (1, false) => (b.i0 + k, b.j0 + b.n),
                        (_, true) => (b.i0, b.j0 + k),
                        (_, false) => (b.i0 + b.n, b.j0 + k),
                    };
                    let key = corner_key(i << sh, j << sh);
                    pts.push((tree.key_pos(key).coord(1 - axis), key));
                }
            } else if ctx.meshes[p].is_some() {
                perim.clear();
                tree.perimeter(c, &mut perim);
                for &(key, q) in &perim {
                    if q.coord(axis) == v {
                        if matches!(key_kind(key), KeyKind::Special(_)) {
                            return None;
                        }
                        pts.push((q.coord(1 - axis), key));
                    }
                }
            }
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        pts.dedup_by_key(|e| e.1);
        if si >= 2 {
            pts.reverse();
        }
        chains[si] = pts.iter().filter_map(|&(_, k)| ctx.node_id(k)).collect();
    }
    Some(chains)
}

/// Curve, surface and point entities and the physical groups.
fn entities(
    model: &Model,
    tags: &Tags,
    mesh: &mut Mesh,
    exterior: bool,
    air_box: &dyn Fn(()) -> Option<[Vec<u32>; 4]>,
) {
    let mut phys: BTreeMap<(u8, String), u32> = BTreeMap::new();
    let phys_tag = |dim: u8, name: &str, phys: &mut BTreeMap<(u8, String), u32>| -> u32 {
        let n = phys.len() as u32 + 1;
        let key = (dim, name.to_string());
        *phys.entry(key).or_insert(n)
    };
    for (i, v) in model.vertices.iter().enumerate() {
        if let (Some(name), true) = (&v.attrs.physical, tags.vertex_tag[i] != 0) {
            let t = phys_tag(0, name, &mut phys);
            if let Some(p) = mesh.points.iter_mut().find(|p| p.tag == tags.vertex_tag[i]) {
                p.physicals.push(t);
            }
        }
    }
    for (i, e) in model.edges.iter().enumerate() {
        if tags.edge_tag[i] == 0 {
            continue;
        }
        let mut physicals = Vec::new();
        if let Some(name) = &e.attrs.physical {
            physicals.push(phys_tag(1, name, &mut phys));
        }
        mesh.curves.push(CurveEntity {
            tag: tags.edge_tag[i],
            start: tags.vertex_tag[e.start.0 as usize],
            end: tags.vertex_tag[e.end.0 as usize],
            physicals,
        });
    }
    for (i, f) in model.faces.iter().enumerate() {
        if tags.face_tag[i] == 0 {
            continue;
        }
        let name = f
            .attrs
            .physical
            .clone()
            .or_else(|| f.origin.layer.clone())
            .unwrap_or_else(|| format!("face{}", tags.face_tag[i]));
        let t = phys_tag(2, &name, &mut phys);
        let mut boundary = Vec::new();
        for lp in std::iter::once(&f.outer).chain(f.holes.iter()) {
            for u in &lp.uses {
                let tag = tags.edge_tag[u.edge.0 as usize] as i64;
                boundary.push(if u.forward { tag } else { -tag });
            }
        }
        mesh.surfaces.push(SurfaceEntity {
            tag: tags.face_tag[i],
            boundary,
            physicals: vec![t],
        });
    }
    if exterior {
        let t = phys_tag(2, "exterior", &mut phys);
        let mut boundary = Vec::new();
        for (i, s) in model.sides.iter().enumerate() {
            if tags.edge_tag[i] != 0 {
                if s[0] == Side::Exterior {
                    boundary.push(tags.edge_tag[i] as i64);
                }
                if s[1] == Side::Exterior {
                    boundary.push(-(tags.edge_tag[i] as i64));
                }
            }
        }
        if let Some(chains) = air_box(()) {
            add_air_box(mesh, &chains, &mut boundary, &mut phys, tags);
        }
        mesh.surfaces.push(SurfaceEntity {
            tag: tags.exterior_tag,
            boundary,
            physicals: vec![t],
        });
    }
    let mut groups: Vec<PhysicalGroup> = phys
        .into_iter()
        .map(|((dim, name), tag)| PhysicalGroup { dim, tag, name })
        .collect();
    groups.sort_by_key(|g| (g.dim, g.tag));
    mesh.physical_groups = groups;
}

/// Curves along the root cell's sides when the model does not touch them.
fn add_air_box(
    mesh: &mut Mesh,
    chains: &[Vec<u32>; 4],
    boundary: &mut Vec<i64>,
    phys: &mut BTreeMap<(u8, String), u32>,
    tags: &Tags,
) {
    let n = phys.len() as u32 + 1;
    let group = *phys
        .entry((1, "exterior_boundary".to_string()))
        .or_insert(n);
    let corner_tags: Vec<u32> = (0..4).map(|k| tags.next_point + k).collect();
    for (k, chain) in chains.iter().enumerate() {
        mesh.points.push(PointEntity {
            tag: corner_tags[k],
            node: chain[0],
            physicals: Vec::new(),
        });
    }
    for (k, chain) in chains.iter().enumerate() {
        let tag = tags.next_curve + k as u32;
        mesh.curves.push(CurveEntity {
            tag,
            start: corner_tags[k],
            end: corner_tags[(k + 1) % 4],
            physicals: vec![group],
        });
        boundary.insert(k, tag as i64);
        for w in chain.windows(2) {
            mesh.lines.push([w[0], w[1]]);
            mesh.line_curve.push(tag);
        }
        for (j, &nd) in chain[..chain.len() - 1].iter().enumerate() {
            mesh.node_entity[nd as usize] = if j == 0 {
                EntityRef {
                    dim: 0,
                    tag: corner_tags[k],
                }
            } else {
                EntityRef { dim: 1, tag }
            };
        }
    }
}
