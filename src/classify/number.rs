//! Numbering (see the module doc, "Numbering"): the seam nodes, the place of every leaf in
//! the output, and the links of the meshed blocks to their neighbours.

use super::*;

/// The seam nodes (see the module doc): every node used by an element or a line element
/// that no meshed block numbers, once, sorted by owner leaf then key; each with the surface
/// of the first triangle using it.
///
/// A leaf's own nodes (local keys: a template's centre, Steiner points) are used by that
/// leaf alone and owned by it, so they are set aside per leaf, already in key order, and
/// only the shared nodes go through the sorts over all leaves; each leaf's own nodes are
/// then put in place in their owner's range, where their keys (all under one tag and leaf
/// position) make one run. Under an area bound most nodes are Steiner points: 399 249 of
/// the 579 232 nodes of the disk at `--max-area 1e-6`.
///
/// Also returns the corners of each leaf mesh with their owners, for the emission.
pub(super) fn collect_seams(ctx: &Ctx) -> (Vec<Seam>, Vec<Option<Corners>>) {
    let tree = ctx.tree;
    let tags = ctx.tags;
    let leaves = ctx.leaves;
    let md = tree.opts.max_depth;
    // per leaf: its own nodes in key order, and the other nodes it uses
    type Uses = (Vec<Seam>, Vec<Seam>, Option<Corners>);
    let uses: Vec<Uses> = (0..leaves.len())
        .into_par_iter()
        .map(|p| {
            let mut own = Vec::new();
            let mut v = Vec::new();
            let mut listed = None;
            if let Some(cm) = &ctx.meshes[p] {
                // each corner key once, at its first triangle (a key's owner depends on the
                // key alone, so it is sought once per key, not once per corner)
                let mut corners = Corners::of(cm, tags, p as u32);
                let mut owners = Vec::with_capacity(corners.others.len());
                own.reserve(corners.used_locals() as usize);
                let pieces = tree.cells[leaves[p] as usize]
                    .content
                    .as_ref()
                    .map_or(0, |ct| ct.pieces.len());
                v.reserve(corners.others.len() + 2 * pieces);
                for (k, ti, s) in corners.iter() {
                    let local = matches!(key_kind(k), KeyKind::Local(..));
                    let owner = ctx.owner_near(k, leaves[p]);
                    if !local {
                        owners.push(owner);
                    }
                    if !ctx.kept_block(owner) {
                        let seam = Seam {
                            key: k,
                            owner,
                            rank: ((p as u64) << 32) | ti as u64,
                            surface: s,
                        };
                        if local {
                            own.push(seam);
                        } else {
                            v.push(seam);
                        }
                    }
                }
                corners.owners = owners;
                listed = Some(corners);
                // line elements and points
                let c = leaves[p];
                if let Some(ct) = &tree.cells[c as usize].content {
                    let push = |n: u32, v: &mut Vec<Seam>| {
                        let k = special_key(n);
                        v.push(Seam {
                            key: k,
                            owner: ctx.owner_near(k, c),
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
                    let owner = ctx.owner_near(k, leaves[p]);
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
            // a leaf's triangles share their corners: its first use of each key is the
            // only one that can be the first over all leaves
            v.sort_unstable_by_key(|s| (s.key, s.rank));
            v.dedup_by_key(|s| s.key);
            (own, v, listed)
        })
        .collect();
    let mut seams: Vec<Seam> = Vec::with_capacity(uses.iter().map(|u| u.1.len()).sum());
    for u in &uses {
        seams.extend_from_slice(&u.1);
    }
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
    let (own, corners): (Vec<Vec<Seam>>, Vec<Option<Corners>>) =
        uses.into_iter().map(|u| (u.0, u.2)).unzip();
    (with_own_nodes(seams, own), corners)
}

/// The shared seam nodes `shared` (sorted by owner, then key) with every leaf's own nodes
/// `own` (by leaf position, each in key order, owned by that leaf) put in place: the same
/// list as sorting them all together, in one pass.
fn with_own_nodes(shared: Vec<Seam>, own: Vec<Vec<Seam>>) -> Vec<Seam> {
    let total = shared.len() + own.iter().map(Vec::len).sum::<usize>();
    if total == shared.len() {
        return shared;
    }
    let mut out: Vec<Seam> = Vec::with_capacity(total);
    let mut i = 0usize;
    for (p, mine) in own.iter().enumerate() {
        let Some(first) = mine.first() else {
            continue;
        };
        debug_assert!(mine.iter().all(|s| s.owner as usize == p));
        debug_assert!(mine.windows(2).all(|w| w[0].key < w[1].key));
        // the shared nodes of earlier owners, and this owner's with smaller keys
        let at = i + shared[i..].partition_point(|s| (s.owner, s.key) < (p as u32, first.key));
        out.extend_from_slice(&shared[i..at]);
        debug_assert!(shared[at..]
            .first()
            .is_none_or(|s| (s.owner as usize, s.key) > (p, mine[mine.len() - 1].key)));
        out.extend_from_slice(mine);
        i = at;
    }
    out.extend_from_slice(&shared[i..]);
    out
}

/// Gives every leaf its place in the output: the ranges of its seam nodes, its node and
/// triangle bases (a seam node's id is then its place in its owner's range, see
/// [`Ctx::node_id`]).
pub(super) fn place_leaves(ctx: &mut Ctx, seams: Vec<Seam>) {
    let leaves = ctx.leaves;
    let tags = ctx.tags;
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
    ctx.seams = seams;
}

/// The global ids of every meshed block's border nodes and its grid lines in model
/// coordinates.
pub(super) fn block_links(ctx: &Ctx) -> Vec<Option<Links>> {
    let tree = ctx.tree;
    let leaves = ctx.leaves;
    let md = tree.opts.max_depth;
    (0..leaves.len())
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
        .collect()
}
