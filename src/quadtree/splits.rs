//! Splits that the quality refinement of the leaves asks for between its rounds
//! ([`crate::triangulate::refine`]): a cell side split once for both leaves sharing it, by
//! a node in the per-grid-line registry (on the model edge when the side is one, else a
//! free node); a chord split at its curve's parameter midpoint by a node on the curve.

use super::*;
use crate::triangulate::refine::Split;

impl Tree {
    /// Carries out `splits` in order; returns the numbers of side and chord splits made,
    /// and the leaves they changed. Splits that no longer apply (a side already split, a
    /// piece gone) are skipped.
    pub(crate) fn apply_splits(&mut self, splits: &[Split]) -> (usize, usize, Vec<u32>) {
        let (mut sides, mut chords) = (0, 0);
        let mut dirty = Vec::new();
        // at most a node each: the tables grow once, not by doubling through the splits
        // (an area bound's first splits make some 100 000 nodes on a fine mesh)
        self.node_index.reserve(splits.len());
        self.nodes.reserve(splits.len());
        self.kinds.reserve(splits.len());
        self.split_at.reserve(splits.len());
        for s in splits {
            match *s {
                Split::Side {
                    leaf,
                    axis,
                    line,
                    along,
                    ends,
                    pos,
                } => {
                    if self.split_side(leaf, axis, line, along, ends, pos, &mut dirty) {
                        sides += 1;
                    }
                }
                Split::Chord { leaf, edge, a, b } => {
                    if self.split_chord(leaf, edge, a, b) {
                        chords += 1;
                        dirty.push(leaf);
                    }
                }
            }
        }
        dirty.sort_unstable();
        dirty.dedup();
        (sides, chords, dirty)
    }

    /// With an area bound, every empty leaf and uniform block of a region that is meshed
    /// (`kept`) becomes an ordinary leaf to be triangulated and refined: a cell's template
    /// triangles (half a cell each) are far above the bound in cells as wide as the area
    /// bound lets them be (`AREA_CELLS` sides `l_t`). Blocks are expanded to their implicit
    /// leaves; the final tree does not change.
    pub(crate) fn materialise_meshed_blocks(
        &mut self,
        kept: &(dyn Fn(crate::quadtree::Label) -> bool + Sync),
    ) {
        let mut stack = self.leaves();
        while let Some(c) = stack.pop() {
            let cell = &self.cells[c as usize];
            if cell.is_leaf() && cell.empty && kept(cell.label) {
                self.open_leaf(c, &mut stack);
            }
        }
    }

    /// Splits the perimeter edge of [`Split::Side`] (asked for by leaf `leaf`, from which
    /// the leaves at the new node are sought) at its middle, for both leaves sharing it;
    /// false when it no longer applies or would make a leaf invalid.
    #[allow(clippy::too_many_arguments)] // the fields of a `Split::Side`
    fn split_side(
        &mut self,
        leaf: u32,
        axis: u8,
        line: f64,
        along: [f64; 2],
        ends: [Key; 2],
        pos: [P2; 2],
        dirty: &mut Vec<u32>,
    ) -> bool {
        let (lo, hi) = (along[0].min(along[1]), along[0].max(along[1]));
        let am = 0.5 * (lo + hi);
        if !(am > lo && am < hi) {
            return false;
        }
        if let Some(reg) = self.lines.get(&(axis, line.to_bits())) {
            let k = reg.partition_point(|e| e.0 <= lo);
            if reg.get(k).is_some_and(|e| e.0 < hi) {
                return false; // split already (the other leaf asked too)
            }
        }
        let on_line = if axis == 0 {
            P2::new(line, am)
        } else {
            P2::new(am, line)
        };
        let h = 0.5 * cell_side(self.opts.max_depth);
        let cells_before = self.cells.len();
        for (dx, dy) in [(-h, 0.0), (h, 0.0), (0.0, -h), (0.0, h)] {
            let q = P2::new(on_line.x + dx, on_line.y + dy);
            if q.x > 0.0 && q.x < 1.0 && q.y > 0.0 && q.y < 1.0 {
                self.materialise_near(leaf, q);
            }
        }
        // a block expanded: the leaves beside it may have new hanging midpoints
        let mut expanded: Vec<u32> = (cells_before..self.cells.len())
            .map(|k| self.cells[k].parent)
            .collect();
        expanded.dedup();
        let mut beside = Vec::new();
        for b in expanded {
            for dir in DIRS {
                beside.clear();
                self.across_leaves(b, dir, &mut beside);
                for &l in &beside {
                    self.split_check.forget(l);
                }
            }
        }
        let leaves = self.leaves_touching_near(leaf, on_line);
        // a model edge along the perimeter edge: the new node is on it
        let specials = ends.map(|k| match key_kind(k) {
            KeyKind::Special(n) => Some(n),
            _ => None,
        });
        let mut piece = None;
        if let [Some(a), Some(b)] = specials {
            'find: for &l in &leaves {
                let bb = self.cell_box(l);
                if let Some(ct) = &self.cells[l as usize].content {
                    for pc in &ct.pieces {
                        if (pc.a, pc.b) == (a, b) || (pc.a, pc.b) == (b, a) {
                            piece = Some((*pc, self.on_side(pc, &bb).is_some()));
                            break 'find;
                        }
                    }
                }
            }
        }
        // the contents change only where the edge is a piece of a model edge (split below)
        let saved: Vec<(u32, Option<Box<Content>>)> = if piece.is_some() {
            leaves
                .iter()
                .map(|&l| (l, self.cells[l as usize].content.clone()))
                .collect()
        } else {
            Vec::new()
        };
        let pair = (ends[0].min(ends[1]), ends[0].max(ends[1]));
        let nodes_before = self.nodes.len();
        let n = match (piece, self.split_at.get(&pair).copied()) {
            // split already, for the leaf that reads this edge on another grid line: its
            // node (a second one, at the midpoint, would lie on the edge only to rounding)
            (None, Some(known)) => known,
            (Some((pc, along_side)), _) => {
                // the perimeter edge is a piece of a model edge (along the side, or a chord
                // that became the side between two leaves): the node is on its curve
                let tm = 0.5 * (pc.ta + pc.tb);
                let mut p = self.curves[self.edge_curve[pc.edge as usize] as usize].eval(tm);
                if along_side {
                    if axis == 0 {
                        p.x = line;
                    } else {
                        p.y = line;
                    }
                }
                let n = self.node(p, NodeKind::OnEdge(pc.edge, tm));
                for &l in &leaves {
                    self.split_piece_at(l, &pc, tm, n);
                }
                n
            }
            (None, None) => self.node(pos[0].mid(pos[1]), NodeKind::Side),
        };
        // a fresh node exactly on the perimeter edge between its ends, in the two leaves
        // that share it, their contents unchanged: each leaf's polygon is the same point
        // set with one more vertex on a straight side, so the leaves are valid after the
        // split exactly when they were before ([`ValidityCache`]). The ends are next to
        // each other on both perimeters: no registered node lies between them (above),
        // no corner of either leaf does (both leaves' sides span the edge), and no side
        // midpoint either: a leaf's perimeter holds its side's midpoint only when the
        // leaves across are finer, and the one leaf across spans the edge, so where the
        // edge holds the midpoint that leaf is not finer (a block beside the leaf
        // expanded since the split was asked for puts two leaves across instead, and
        // three leaves or a leaf not spanning the edge at the new node)
        let ends_adjacent = |l: u32| {
            let bb = self.cell_box(l);
            let (on, s0, s1) = if axis == 0 {
                (bb.min.x == line || bb.max.x == line, bb.min.y, bb.max.y)
            } else {
                (bb.min.y == line || bb.max.y == line, bb.min.x, bb.max.x)
            };
            on && s0 <= lo && hi <= s1
        };
        let straight = piece.is_none()
            && n as usize >= nodes_before
            && leaves.len() == 2
            && leaves.iter().all(|&l| ends_adjacent(l))
            && {
                let p = self.nodes[n as usize];
                crate::predicates::orient(pos[0], pos[1], p) == 0.0
                    && (p - pos[0]).dot(pos[1] - p) > 0.0
            };
        let known_valid = straight && leaves.iter().all(|&l| self.valid_before_split(l));
        let reg = self.lines.entry((axis, line.to_bits())).or_default();
        let k = reg.partition_point(|e| e.0 < am);
        reg.insert(k, (am, n));
        let valid = if straight {
            debug_assert_eq!(
                known_valid,
                leaves.iter().all(|&l| self.split_valid(l)),
                "a straight split changed the leaves' validity"
            );
            known_valid
        } else {
            leaves.iter().all(|&l| self.split_valid(l))
        };
        if !valid {
            if let Some(reg) = self.lines.get_mut(&(axis, line.to_bits())) {
                reg.retain(|e| e.1 != n);
            }
            for (l, content) in saved {
                self.cells[l as usize].content = content;
            }
            return false;
        }
        for l in leaves {
            self.cells[l as usize].empty = false;
            self.split_check.set(l, true);
            dirty.push(l);
        }
        self.split_at.insert(pair, n);
        true
    }

    /// Whether leaf `c` passes the check of a split ([`Tree::split_valid`]) as it is now,
    /// from the cache when it holds the answer.
    fn valid_before_split(&mut self, c: u32) -> bool {
        if let Some(v) = self.split_check.get(c) {
            return v;
        }
        let v = self.split_valid(c);
        self.split_check.set(c, v);
        v
    }

    fn split_chord(&mut self, leaf: u32, edge: u32, a: u32, b: u32) -> bool {
        let Some(ct) = &self.cells[leaf as usize].content else {
            return false;
        };
        let Some(pc) = ct
            .pieces
            .iter()
            .find(|pc| pc.edge == edge && pc.a == a && pc.b == b)
            .copied()
        else {
            return false;
        };
        let tm = 0.5 * (pc.ta + pc.tb);
        if !(tm != pc.ta && tm != pc.tb) {
            return false;
        }
        let p = self.curves[self.edge_curve[edge as usize] as usize].eval(tm);
        let bb = self.cell_box(leaf);
        if !(p.x > bb.min.x && p.x < bb.max.x && p.y > bb.min.y && p.y < bb.max.y) {
            return false;
        }
        let n = self.node(p, NodeKind::OnEdge(edge, tm));
        if n == a || n == b {
            return false;
        }
        let saved = self.cells[leaf as usize].content.clone();
        self.split_piece_at(leaf, &pc, tm, n);
        if !self.split_valid(leaf) {
            self.cells[leaf as usize].content = saved;
            return false;
        }
        self.split_check.set(leaf, true);
        let (ka, kb) = (special_key(a), special_key(b));
        self.split_at.insert((ka.min(kb), ka.max(kb)), n);
        true
    }

    /// Replaces piece `pc` in leaf `l` by its two halves at parameter `tm`, node `n`.
    fn split_piece_at(&mut self, l: u32, pc: &Piece, tm: f64, n: u32) {
        let first = self.make_piece(pc.edge, pc.ta, tm, pc.a, n);
        let second = self.make_piece(pc.edge, tm, pc.tb, n, pc.b);
        if let Some(ct) = &mut self.cells[l as usize].content {
            if let Some(k) = ct.pieces.iter().position(|x| x == pc) {
                ct.pieces[k] = first;
                ct.pieces.insert(k + 1, second);
            }
        }
    }
}

/// The answers of [`Tree::split_valid`] for the leaves as they are, kept while the
/// refinement splits: most splits put a fresh node on a straight perimeter edge, which
/// leaves the two leaves beside it as valid as they were, so their check is not run
/// again. An accepted split records its leaves as valid; a refused one restores them, so
/// their entries stand; an expanded block makes the leaves beside it unknown (their
/// perimeters may have gained a hanging midpoint). In builds with debug assertions, every
/// answer taken from here is checked against the full check.
#[derive(Clone, Debug, Default)]
pub(crate) struct ValidityCache {
    /// Per cell: unknown, valid or not.
    valid: Vec<Option<bool>>,
}

impl ValidityCache {
    /// The answer for cell `c`, if known.
    fn get(&self, c: u32) -> Option<bool> {
        self.valid.get(c as usize).copied().flatten()
    }

    /// Makes the answer for cell `c` unknown.
    fn forget(&mut self, c: u32) {
        if let Some(v) = self.valid.get_mut(c as usize) {
            *v = None;
        }
    }

    /// Records the answer for cell `c`.
    fn set(&mut self, c: u32, v: bool) {
        let c = c as usize;
        if self.valid.len() <= c {
            self.valid.resize(c + 1, None);
        }
        self.valid[c] = Some(v);
    }
}
