//! Emission of the numbered mesh: the context every leaf reads (owners, node ids, entity of
//! a node), the output slices and the parallel walk over the leaves.

use super::*;

/// A node used by elements but not numbered by a meshed block (see the module doc).
#[derive(Clone, Copy, Debug)]
pub(super) struct Seam {
    pub(super) key: Key,
    /// Position of the owner leaf in the leaf order.
    pub(super) owner: u32,
    /// Order of first use: (leaf position << 32 | triangle), MAX for lines and points.
    pub(super) rank: u64,
    /// Surface of the first triangle using it (0 for lines and points).
    pub(super) surface: u32,
}

/// The corners of a leaf mesh's triangles that have a surface, each once, with the first
/// such triangle using it and that triangle's surface: the leaf's own nodes (local keys) by
/// their index, the others sorted by key. Found in one pass and a sort of the perimeter
/// nodes only (a refined leaf's corners are mostly its own Steiner points).
pub(super) struct Corners {
    /// Per local node index: (first triangle, surface), `u32::MAX` as the triangle when no
    /// such triangle uses it.
    pub(super) locals: Vec<(u32, u32)>,
    /// The other keys, sorted, with (first triangle, surface).
    pub(super) others: Vec<(Key, u32, u32)>,
    /// The position of the leaf owning each of `others` (filled in when the seam nodes
    /// are collected, [`super::number::collect_seams`], and read when the leaf is emitted).
    pub(super) owners: Vec<u32>,
    /// The leaf's position (its local keys name it).
    pos: u32,
}

impl Corners {
    /// The corners of `cm`'s triangles whose label has a surface in `tags` (`cm` is the
    /// mesh of the leaf at position `pos`, whose local keys name it).
    pub(super) fn of(cm: &CellMesh, tags: &Tags, pos: u32) -> Corners {
        thread_local! {
            // the corners of one leaf before their sort, reused from leaf to leaf: the
            // corners are kept until the leaf is emitted, so only the distinct ones take
            // memory of their own (growing a list per leaf took fresh memory from the
            // system for every refined leaf)
            static SCRATCH: std::cell::RefCell<Vec<(Key, u32, u32)>> =
                const { std::cell::RefCell::new(Vec::new()) };
        }
        SCRATCH.with(|scratch| {
            let mut scratch = scratch.borrow_mut();
            scratch.clear();
            Corners::of_into(cm, tags, pos, &mut scratch)
        })
    }

    /// [`Corners::of`], the corners gathered in `others` first.
    fn of_into(cm: &CellMesh, tags: &Tags, pos: u32, others: &mut Vec<(Key, u32, u32)>) -> Corners {
        let mut locals = vec![(u32::MAX, 0u32); cm.extra.len()];
        for (ti, (t, &l)) in cm.tris.iter().zip(&cm.labels).enumerate() {
            let s = tags.surface(l);
            if s == 0 {
                continue;
            }
            for &k in t {
                match key_kind(k) {
                    KeyKind::Local(leaf, i) => {
                        debug_assert_eq!(leaf, pos, "a local key of another leaf");
                        let u = &mut locals[i as usize];
                        if u.0 == u32::MAX {
                            *u = (ti as u32, s);
                        }
                    }
                    _ => others.push((k, ti as u32, s)),
                }
            }
        }
        others.sort_unstable_by_key(|u| (u.0, u.1));
        others.dedup_by_key(|u| u.0);
        Corners {
            locals,
            others: others.as_slice().to_vec(),
            owners: Vec::new(),
            pos,
        }
    }

    /// How many of the leaf's own nodes a triangle uses.
    pub(super) fn used_locals(&self) -> u32 {
        self.locals.iter().filter(|u| u.0 != u32::MAX).count() as u32
    }

    /// Each corner once as (key, first triangle, surface): the local nodes in index order,
    /// then the others by key.
    pub(super) fn iter(&self) -> impl Iterator<Item = (Key, u32, u32)> + '_ {
        let pos = self.pos;
        self.locals
            .iter()
            .enumerate()
            .filter(|(_, u)| u.0 != u32::MAX)
            .map(move |(i, u)| (local_key(pos, i as u32), u.0, u.1))
            .chain(self.others.iter().copied())
    }
}

/// Per materialised leaf: its place in the output.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct LeafPlan {
    /// Surface of the leaf's label (empty leaves).
    pub(super) surface: u32,
    /// Nodes numbered by the block (corners and own border nodes).
    pub(super) block_nodes: u32,
    /// Range of its seam nodes in the owner-sorted seam list.
    pub(super) seam_start: u32,
    pub(super) seam_end: u32,
    /// Output triangles.
    pub(super) tris: u64,
    pub(super) node_base: u32,
    pub(super) tri_base: u64,
}

/// Everything emission reads.
pub(super) struct Ctx<'a> {
    pub(super) tree: &'a Tree,
    pub(super) tags: &'a Tags,
    pub(super) leaves: &'a [u32],
    pub(super) leaf_pos: Vec<u32>,
    pub(super) plans: Vec<LeafPlan>,
    pub(super) blocks: Vec<Option<BlockPlan>>,
    pub(super) links: Vec<Option<Links>>,
    pub(super) meshes: Vec<Option<CellMesh>>,
    /// The corners of each leaf mesh (`None` without one), with their owners.
    pub(super) corners: Vec<Option<Corners>>,
    /// Seam nodes sorted by owner then key (a leaf's seam node has the id of its place in
    /// the leaf's range, after the leaf's block nodes).
    pub(super) seams: Vec<Seam>,
    pub(super) total_tris: u64,
    pub(super) parts: u32,
}

impl Ctx<'_> {
    /// The leaf position owning a tree key.
    #[inline]
    pub(super) fn owner(&self, k: Key) -> u32 {
        self.owner_near(k, 0)
    }

    /// [`Ctx::owner`] of a key, searched from cell `near` ([`Tree::find_leaf_near`]; a
    /// leaf's own cell for the keys of its triangles, which are on or beside its box).
    #[inline]
    pub(super) fn owner_near(&self, k: Key, near: u32) -> u32 {
        match key_kind(k) {
            KeyKind::Local(leaf, _) => leaf,
            _ => self.leaf_pos[self.tree.find_leaf_near(near, self.tree.key_pos(k)) as usize],
        }
    }

    /// True when the leaf at `pos` is a meshed block.
    #[inline]
    pub(super) fn kept_block(&self, pos: u32) -> bool {
        self.blocks[pos as usize].is_some()
    }

    /// The output id of a node, if it is numbered.
    pub(super) fn node_id(&self, k: Key) -> Option<u32> {
        self.node_id_near(k, 0)
    }

    /// [`Ctx::node_id`], with the key's owner searched from cell `near` (see
    /// [`Ctx::owner_near`]).
    pub(super) fn node_id_near(&self, k: Key, near: u32) -> Option<u32> {
        self.node_id_owned(k, self.owner_near(k, near))
    }

    /// [`Ctx::node_id`] of a key owned by the leaf at position `pos`.
    pub(super) fn node_id_owned(&self, k: Key, pos: u32) -> Option<u32> {
        if let KeyKind::Corner(i, j) = key_kind(k) {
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
        let plan = &self.plans[pos as usize];
        self.seams[plan.seam_start as usize..plan.seam_end as usize]
            .binary_search_by_key(&k, |s| s.key)
            .ok()
            .map(|x| plan.node_base + plan.block_nodes + x as u32)
    }

    /// Subdomain of a leaf whose first triangle has index `start` (contiguous groups of
    /// about equal triangle count, boundaries on cell sides).
    #[inline]
    pub(super) fn part_of(&self, start: u64) -> u32 {
        if self.parts <= 1 || self.total_tris == 0 {
            return 0;
        }
        let p = ((start as u128 * self.parts as u128) / self.total_tris as u128) as u32;
        p.min(self.parts - 1)
    }

    /// Model coordinates of a unit-frame point.
    #[inline]
    pub(super) fn model(&self, p: P2) -> [f64; 2] {
        let q = self.tree.frame.to_model(p);
        [q.x, q.y]
    }

    /// The entity of a numbered node that no vertex or edge claims.
    pub(super) fn entity_of(&self, k: Key, surface: u32) -> EntityRef {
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
    pub(super) fn key_pos(&self, k: Key) -> P2 {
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
pub(super) struct Out<'a> {
    pub(super) nodes: &'a mut [[f64; 2]],
    pub(super) entity: &'a mut [EntityRef],
    pub(super) tris: &'a mut [[u32; 3]],
    pub(super) surf: &'a mut [u32],
    pub(super) qual: &'a mut [f64],
    pub(super) depth: &'a mut [u8],
    pub(super) part: &'a mut [u32],
}

impl<'a> Out<'a> {
    pub(super) fn split_at(self, nodes: usize, tris: usize) -> (Out<'a>, Out<'a>) {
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
    pub(super) fn tri(
        &mut self,
        at: usize,
        t: [u32; 3],
        p: [[f64; 2]; 3],
        s: u32,
        depth: u8,
        part: u32,
    ) {
        let pt = |q: [f64; 2]| P2::new(q[0], q[1]);
        self.tris[at] = t;
        self.surf[at] = s;
        self.qual[at] = crate::quality::quality(pt(p[0]), pt(p[1]), pt(p[2]));
        self.depth[at] = depth;
        self.part[at] = part;
    }
}

/// Triangles emitted per parallel task, about.
pub(super) const GRAIN: u64 = 1 << 14;

/// Emits leaves `lo..hi` (positions) into `out`, which starts at leaf `lo`'s first node and
/// triangle; in parallel, split where the triangle count halves.
pub(super) fn emit_leaves(ctx: &Ctx, lo: usize, hi: usize, out: Out) {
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
pub(super) fn emit_leaf(ctx: &Ctx, pos: usize, out: Out) {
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
        // the id and model position of each distinct corner, found once (a leaf's
        // triangles share their corners), then read per corner from these short tables
        let corners = ctx.corners[pos]
            .as_ref()
            .expect("a leaf mesh's corners are listed");
        let find = |(k, owner): (Key, u32)| {
            let id = ctx
                .node_id_owned(k, owner)
                .expect("every used node is numbered");
            (id, ctx.model(key_pos_in(ctx.tree, cm, k)))
        };
        // the leaf owns its own nodes, which sort last in its seam range (local keys are the
        // largest), in index order: their ids follow without a search
        let mut next = plan.node_base + plan.block_nodes + (plan.seam_end - plan.seam_start)
            - corners.used_locals();
        let locals: Vec<(u32, [f64; 2])> = corners
            .locals
            .iter()
            .enumerate()
            .map(|(i, u)| {
                if u.0 == u32::MAX {
                    return (NONE, [0.0; 2]);
                }
                let id = next;
                next += 1;
                debug_assert_eq!(
                    Some(id),
                    ctx.node_id_near(local_key(pos as u32, i as u32), ctx.leaves[pos]),
                    "a leaf's own nodes end its seam range"
                );
                (id, ctx.model(cm.extra[i]))
            })
            .collect();
        debug_assert_eq!(corners.owners.len(), corners.others.len());
        let others: Vec<(u32, [f64; 2])> = corners
            .others
            .iter()
            .zip(&corners.owners)
            .map(|(u, &owner)| find((u.0, owner)))
            .collect();
        let corner = |k: Key| match key_kind(k) {
            KeyKind::Local(_, i) => locals[i as usize],
            _ => {
                others[corners
                    .others
                    .binary_search_by_key(&k, |u| u.0)
                    .expect("a listed corner")]
            }
        };
        let mut at = 0;
        for (t, &l) in cm.tris.iter().zip(&cm.labels) {
            let s = ctx.tags.surface(l);
            if s == 0 {
                continue;
            }
            let c = t.map(corner);
            out.tri(at, c.map(|x| x.0), c.map(|x| x.1), s, depth, part);
            at += 1;
        }
    }
}
