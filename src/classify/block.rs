//! Uniform blocks in the output: the plan of a meshed block (its implicit grid, hanging
//! midpoints on its border, own border nodes and triangle count) and its emission from
//! templates, by formula and in parallel.

use super::*;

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
    pub(super) fn mids(&self, i: u32, j: u32) -> u32 {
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
    pub(super) fn tri_off(&self, k: u64) -> u64 {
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
pub(super) fn plan_block(tree: &Tree, c: u32) -> BlockPlan {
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
pub(super) struct Links {
    /// Points `(n, j)` for `j = 0..=n` and `(i, n)` for `i = 0..=n`.
    pub(super) east: Vec<u32>,
    pub(super) north: Vec<u32>,
    /// East and north midpoints per border leaf (NONE if absent).
    pub(super) e_mid: Vec<u32>,
    pub(super) n_mid: Vec<u32>,
    /// Model x of the grid lines `i0 + i` and y of `j0 + j`, `i, j = 0..=n`.
    pub(super) xs: Vec<f64>,
    pub(super) ys: Vec<f64>,
}

/// Emits a meshed block: corners (Z order) and own border nodes, then its triangles.
pub(super) fn emit_block(ctx: &Ctx, pos: usize, b: &BlockPlan, links: &Links, out: Out) {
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
pub(super) fn emit_block_range(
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
