//! Size grading of the partition (`--grading G`; issue "Delaunay refinement per cell", not
//! in the thesis): cell sizes grow away from fine cells by at most a factor `G` per cell.
//!
//! The 2:1 balance (Algorithm 3) lets the cell side double from one cell to the next, so a
//! coarse face beside a fine feature gets cells four, eight, sixteen times as wide within
//! as many cells, and the refinement's Delaunay triangles follow them. With a grading `G`
//! (`1 < G`; from about 1.7 on it asks for nothing the balance does not give), every leaf of
//! side `t_j` satisfies, for every leaf `i` (side `t_i`) of the partition without grading —
//! the cells the MCPs, the simplicity of the boundary cells and the 2:1 balance ask for —
//!
//! ```text
//!   t_j ≤ t_i + (G − 1) · (gap(i, j) + (t_i + t_j) / 2)
//! ```
//!
//! where `gap` is the distance between the two cells' boxes: the size field those cells set
//! grows by `G − 1` per unit of distance (centre to centre across a side), so one cell over
//! a size grows by at most about `G` times, and it doubles only some `1 / (G − 1)` cells of
//! the smaller size away. Cells the grading made set no bound themselves: a doubling from
//! one cell to the next is a jump any quadtree has, and bounding by it would ask for one
//! size everywhere. For a uniform block (the implicit part of the tree) `t` is the side of
//! its implicit leaves, and the bound holds at its implicit leaf nearest to `i`.
//!
//! # How
//!
//! Each pass finds, for every materialised leaf, the smallest side allowed at it by a
//! propagation over the leaves' side adjacency (a label-correcting shortest-path search from
//! every bounding leaf at once, each label carrying the box and side of the leaf it came
//! from, so that distances are measured from that leaf, not summed along the path; the
//! nearest bound is found this way where the leaves between pass it on, which the test
//! checks against every pair). A leaf wider than
//! its allowed side is split (with the balance of Algorithm 3, its content distributed as
//! usual), a block is expanded one level, and the children are checked against the same
//! bound at once; passes repeat until no leaf is too wide. Sides only shrink and no leaf
//! goes below the maximum depth, so it ends; the cell budget
//! ([`PartitionOptions::max_cells`]) bounds the work. The partition loop then labels and
//! refines what the splits made, and grades again until nothing changes. The result is
//! the same for any thread count (the whole pass is sequential, in leaf order).

use super::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Checks a grading factor: a finite number greater than 1.
pub fn validate(g: f64) -> Result<(), String> {
    if g > 1.0 && g.is_finite() {
        Ok(())
    } else {
        Err(format!("grading {g} is not a finite number greater than 1"))
    }
}

/// Distance between two boxes (0 when they touch or overlap).
fn gap(a: &BBox, b: &BBox) -> f64 {
    let dx = (a.min.x - b.max.x).max(b.min.x - a.max.x).max(0.0);
    let dy = (a.min.y - b.max.y).max(b.min.y - a.max.y).max(0.0);
    (dx * dx + dy * dy).sqrt()
}

/// A leaf as a source of the bound: its box and its (implicit) leaf side.
#[derive(Clone, Copy)]
struct Source {
    bb: BBox,
    side: f64,
}

impl Source {
    /// The largest side allowed at a cell with box `bb` and leaf side `t` (module doc).
    fn allows(&self, rate: f64, bb: &BBox, t: f64) -> f64 {
        self.side + rate * (gap(&self.bb, bb) + 0.5 * (self.side + t))
    }
}

/// Slack of the comparison: sides are powers of two, bounds sums of them.
const SLACK: f64 = 1e-9;

impl Tree {
    /// Side of the leaves of cell `c` (its implicit leaves when it is a block).
    fn leaf_side(&self, c: u32) -> f64 {
        let cell = &self.cells[c as usize];
        cell_side(cell.target.max(cell.depth))
    }

    /// True when cell `c` exists only because of the grading (module doc).
    fn is_graded(&self, c: u32) -> bool {
        self.graded.get(c as usize).copied().unwrap_or(false)
    }

    /// Grades the partition with factor `g` (module doc). Returns true when it split or
    /// expanded anything.
    pub(super) fn grade(&mut self, g: f64) -> Result<bool, PartitionError> {
        self.grading_now = true;
        let r = self.grade_passes(g - 1.0);
        self.grading_now = false;
        r
    }

    fn grade_passes(&mut self, rate: f64) -> Result<bool, PartitionError> {
        let mut changed = false;
        loop {
            let leaves = self.leaves();
            let mut at = vec![u32::MAX; self.cells.len()];
            for (i, &c) in leaves.iter().enumerate() {
                at[c as usize] = i as u32;
            }
            let own: Vec<Source> = leaves
                .iter()
                .map(|&c| Source {
                    bb: self.cell_box(c),
                    side: self.leaf_side(c),
                })
                .collect();
            let source: Vec<bool> = leaves.iter().map(|&c| !self.is_graded(c)).collect();
            // the bound at each leaf and the source leaf it comes from (none yet: NONE)
            let mut bound: Vec<(f64, u32)> = own
                .iter()
                .zip(&source)
                .enumerate()
                .map(|(i, (s, &src))| {
                    if src {
                        (s.side, i as u32)
                    } else {
                        (f64::INFINITY, NONE)
                    }
                })
                .collect();
            // the side adjacency, once (a leaf is taken from the heap more than once)
            let mut adj_start = Vec::with_capacity(leaves.len() + 1);
            let mut adj: Vec<u32> = Vec::with_capacity(4 * leaves.len());
            let mut across = Vec::new();
            for &c in &leaves {
                adj_start.push(adj.len());
                across.clear();
                for dir in DIRS {
                    self.across_leaves(c, dir, &mut across);
                }
                adj.extend(across.iter().map(|&n| at[n as usize]));
            }
            adj_start.push(adj.len());
            // positive floats order as their bits; a source bounds only a coarser
            // neighbour or a graded one (an equal or finer one is its own, tighter bound)
            let mut heap: BinaryHeap<Reverse<(u64, u32)>> = bound
                .iter()
                .enumerate()
                .filter(|&(i, b)| {
                    b.1 != NONE
                        && adj[adj_start[i]..adj_start[i + 1]]
                            .iter()
                            .any(|&j| !source[j as usize] || own[j as usize].side > own[i].side)
                })
                .map(|(i, b)| Reverse((b.0.to_bits(), i as u32)))
                .collect();
            while let Some(Reverse((v, i))) = heap.pop() {
                let i = i as usize;
                if v != bound[i].0.to_bits() {
                    continue; // a stale entry
                }
                let from = bound[i].1;
                let itself = if source[i] { i as u32 } else { NONE };
                for &j in &adj[adj_start[i]..adj_start[i + 1]] {
                    let j = j as usize;
                    let (bb, t) = (own[j].bb, own[j].side);
                    for s in [from, itself] {
                        if s == NONE {
                            continue;
                        }
                        let a = own[s as usize].allows(rate, &bb, t);
                        if a < bound[j].0 {
                            bound[j] = (a, s);
                            heap.push(Reverse((a.to_bits(), j as u32)));
                        }
                    }
                }
            }
            let mut pass_changed = false;
            let mut stack = Vec::new();
            for (j, &c) in leaves.iter().enumerate() {
                let Some(src) = own.get(bound[j].1 as usize).copied() else {
                    continue; // no source reaches it
                };
                stack.push(c);
                while let Some(x) = stack.pop() {
                    let cell = &self.cells[x as usize];
                    if !cell.is_leaf() {
                        continue; // split meanwhile by the balance of another split
                    }
                    let t = self.leaf_side(x);
                    if t <= src.allows(rate, &self.cell_box(x), t) * (1.0 + SLACK) {
                        continue;
                    }
                    if cell.target > cell.depth {
                        self.expand(x);
                    } else if cell.depth < self.opts.max_depth {
                        self.split(x)?;
                    } else {
                        continue;
                    }
                    let ch = self.cells[x as usize].children;
                    stack.extend(ch..ch + 4);
                    pass_changed = true;
                }
            }
            if !pass_changed {
                return Ok(changed);
            }
            changed = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Mcp, ModelBuilder};

    /// The leaves as (box, leaf side), blocks with their implicit side.
    fn leaves(t: &Tree) -> Vec<(BBox, f64)> {
        t.leaves()
            .into_iter()
            .map(|c| (t.cell_box(c), t.leaf_side(c)))
            .collect()
    }

    /// The worst ratio of a leaf's side in `ls` to the bound a leaf of `sources` sets for it.
    fn worst(sources: &[(BBox, f64)], ls: &[(BBox, f64)], g: f64) -> f64 {
        let mut w = 0.0f64;
        for a in sources {
            let s = Source { bb: a.0, side: a.1 };
            for b in ls {
                w = w.max(b.1 / s.allows(g - 1.0, &b.0, b.1));
            }
        }
        w
    }

    #[test]
    fn sizes_grow_by_at_most_the_factor_away_from_a_fine_vertex() {
        // the unit square, one corner vertex at depth 9, the face at depth 1
        let mut b = ModelBuilder::new();
        let (outer, vs) = b.polygon(&[
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, 1.0),
            P2::new(0.0, 1.0),
        ]);
        b.face(outer, vec![]);
        b.vertex_attrs(vs[0]).mcp = Some(Mcp::Depth(9));
        let m = b.build().unwrap();
        let opts = |grading| PartitionOptions {
            default_face_mcp: Some(Mcp::Depth(1)),
            grading,
            ..Default::default()
        };
        let plain = Tree::build(&m, &opts(None), false).unwrap();
        let pl = leaves(&plain);
        // the 2:1 balance alone breaks a grading of 1.3 by far
        assert!(worst(&pl, &pl, 1.3) > 2.0, "{}", worst(&pl, &pl, 1.3));
        let mut before = pl.len();
        for g in [2.0, 1.5, 1.3, 1.1] {
            let t = Tree::build(&m, &opts(Some(g)), false).unwrap();
            let ls = leaves(&t);
            let w = worst(&pl, &ls, g);
            assert!(w <= 1.0 + 1e-9, "grading {g}: a leaf {w} times its bound");
            assert!(ls.len() >= before, "grading {g}: {} leaves", ls.len());
            before = ls.len();
        }
        assert!(
            before > 4 * pl.len(),
            "{before} leaves against {}",
            pl.len()
        );
    }
}
