//! Splits that the quality refinement of the leaves asks for between its rounds
//! ([`crate::triangulate::refine`]): a cell side split once for both leaves sharing it, by
//! a node in the per-grid-line registry (on the model edge when the side is one, else a
//! free node); a chord split at its curve's parameter midpoint by a node on the curve.

use super::*;
use crate::triangulate::refine::{SideEdge, Split};

impl Tree {
    /// Carries out `splits` in order; returns the numbers of side and chord splits made,
    /// and the leaves they changed. Splits that no longer apply (a side already split, a
    /// piece gone) are skipped.
    pub(crate) fn apply_splits(&mut self, splits: &[Split]) -> (usize, usize, Vec<u32>) {
        let (mut sides, mut chords) = (0, 0);
        let mut dirty = Vec::new();
        // the most nodes the splits make: the tables grow once, not by doubling through the
        // splits (an area bound's first splits make some 100 000 nodes on a fine mesh)
        let most: usize = splits
            .iter()
            .map(|s| match s {
                Split::Side { parts, .. } => *parts as usize - 1,
                Split::Chord { .. } => 1,
            })
            .sum();
        self.node_index.reserve(most);
        self.nodes.reserve(most);
        self.kinds.reserve(most);
        self.split_at.reserve(most);
        for s in splits {
            match *s {
                Split::Side { edge: e, parts } => {
                    if parts > 2 {
                        if let Some(k) = self.subdivide_side(&e, parts, &mut dirty) {
                            sides += k;
                            continue;
                        }
                    }
                    if self.split_side(&e, &mut dirty) {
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
    fn split_side(&mut self, e: &SideEdge, dirty: &mut Vec<u32>) -> bool {
        let (leaf, axis, line, ends, pos) = (e.leaf, e.axis, e.line, e.ends, e.pos);
        let (lo, hi) = e.span();
        let am = 0.5 * (lo + hi);
        if !(am > lo && am < hi) {
            return false;
        }
        if self.split_already(e) {
            return false; // (the other leaf asked too)
        }
        let on_line = if axis == 0 {
            P2::new(line, am)
        } else {
            P2::new(am, line)
        };
        self.materialise_at_split(leaf, on_line);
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
        let ends_adjacent = |l: u32| self.spans(l, e);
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

    /// Whether the registry holds a node strictly inside side edge `e` (it was split).
    fn split_already(&self, e: &SideEdge) -> bool {
        let (lo, hi) = e.span();
        self.lines
            .get(&(e.axis, e.line.to_bits()))
            .is_some_and(|reg| {
                let k = reg.partition_point(|x| x.0 <= lo);
                reg.get(k).is_some_and(|x| x.0 < hi)
            })
    }

    /// Whether a side of cell `l` lies on the grid line of side edge `e` and spans it.
    fn spans(&self, l: u32, e: &SideEdge) -> bool {
        let bb = self.cell_box(l);
        let (lo, hi) = e.span();
        let (on, s0, s1) = if e.axis == 0 {
            (bb.min.x == e.line || bb.max.x == e.line, bb.min.y, bb.max.y)
        } else {
            (bb.min.y == e.line || bb.max.y == e.line, bb.min.x, bb.max.x)
        };
        on && s0 <= lo && hi <= s1
    }

    /// Makes the cells around the point `on_line` of a grid line leaves (expanding the
    /// uniform blocks there, searched from leaf `leaf`), so that a node there lies on the
    /// sides of leaves; returns whether a block was expanded. The leaves beside an expanded
    /// block may have new hanging midpoints: their validity is no longer known.
    fn materialise_at_split(&mut self, leaf: u32, on_line: P2) -> bool {
        let h = 0.5 * cell_side(self.opts.max_depth);
        let cells_before = self.cells.len();
        for (dx, dy) in [(-h, 0.0), (h, 0.0), (0.0, -h), (0.0, h)] {
            let q = P2::new(on_line.x + dx, on_line.y + dy);
            if q.x > 0.0 && q.x < 1.0 && q.y > 0.0 && q.y < 1.0 {
                self.materialise_near(leaf, q);
            }
        }
        if self.cells.len() == cells_before {
            return false;
        }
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
        true
    }

    /// Splits the straight perimeter edge of a [`Split::Side`] into `parts` equal pieces
    /// (a power of two) at once, for both leaves sharing it: the nodes that halving it
    /// `log2(parts)` times would make, at the same places (each the midpoint of its two
    /// neighbours, in place along the line and in position), made in order along the
    /// edge. Returns how many, or `None` (nothing changed but the cells around its
    /// midpoint made leaves, as a split there makes them) where a split of the edge is not
    /// the plain case: split already, an end of a model edge at both ends (the edge may be
    /// a piece of it, whose nodes go on its curve), a point not strictly inside the edge,
    /// a node there already, a block around the midpoint expanded, or other than two leaves
    /// spanning the edge beside it; the caller then splits it once
    /// ([`Tree::split_side`]), and the next pass splits its halves.
    fn subdivide_side(&mut self, e: &SideEdge, parts: u32, dirty: &mut Vec<u32>) -> Option<usize> {
        debug_assert!(parts.is_power_of_two() && parts > 2);
        let (leaf, axis, line, along, ends, pos) = (e.leaf, e.axis, e.line, e.along, e.ends, e.pos);
        let (lo, hi) = e.span();
        if self.split_already(e) {
            return None;
        }
        let pair = (ends[0].min(ends[1]), ends[0].max(ends[1]));
        let special = |k: Key| matches!(key_kind(k), KeyKind::Special(_));
        if (special(ends[0]) && special(ends[1])) || self.split_at.contains_key(&pair) {
            return None;
        }
        // the places along the line and positions of the pieces' ends, each the midpoint of
        // the two it halves (in the order the halvings would make them)
        let n = parts as usize;
        let mut at = vec![(along[0], pos[0]); n + 1];
        at[n] = (along[1], pos[1]);
        let mut halves = Vec::with_capacity(n - 1);
        let mut step = n;
        while step > 1 {
            for l in (0..n).step_by(step) {
                let (r, m) = (l + step, l + step / 2);
                let (a, b) = (at[l], at[r]);
                let (s0, s1) = (a.0.min(b.0), a.0.max(b.0));
                at[m] = (0.5 * (s0 + s1), a.1.mid(b.1));
                halves.push((l, m, r));
            }
            step /= 2;
        }
        let h = 0.5 * cell_side(self.opts.max_depth);
        let fits = at.windows(2).all(|w| (w[0].0 - w[1].0).abs() > 2.0 * h)
            && at[1..n].iter().all(|&(am, p)| {
                am > lo
                    && am < hi
                    && crate::predicates::orient(pos[0], pos[1], p) == 0.0
                    && (p - pos[0]).dot(pos[1] - p) > 0.0
                    && self.node_at(p).is_none()
            });
        if !fits {
            return None;
        }
        let mid = if axis == 0 {
            P2::new(line, at[n / 2].0)
        } else {
            P2::new(at[n / 2].0, line)
        };
        if self.materialise_at_split(leaf, mid) {
            return None;
        }
        let leaves = self.leaves_touching_near(leaf, mid);
        // the two leaves beside the edge span it (no registered node, corner or midpoint
        // of either lies inside it, as in a split at its middle, see `split_side`) and are
        // leaves, not blocks: every node of the pieces lies on their sides alone, and the
        // cells around each are those leaves
        let spans = |l: u32| {
            let cell = &self.cells[l as usize];
            self.spans(l, e) && cell.target == cell.depth
        };
        if leaves.len() != 2 || !leaves.iter().all(|&l| spans(l)) {
            return None;
        }
        // nodes on a straight edge between its ends: the leaves are as valid as before
        // (see `split_side`)
        let valid = leaves.iter().all(|&l| self.valid_before_split(l));
        if !valid {
            return None;
        }
        let nodes: Vec<u32> = at[1..n]
            .iter()
            .map(|&(_, p)| self.node(p, NodeKind::Side))
            .collect();
        let key_at = |i: usize| match i {
            0 => ends[0],
            i if i == n => ends[1],
            i => special_key(nodes[i - 1]),
        };
        for &(l, m, r) in &halves {
            let (a, b) = (key_at(l), key_at(r));
            self.split_at.insert((a.min(b), a.max(b)), nodes[m - 1]);
        }
        let mut new: Vec<(f64, u32)> = at[1..n].iter().map(|e| e.0).zip(nodes).collect();
        if along[0] > along[1] {
            new.reverse();
        }
        let reg = self.lines.entry((axis, line.to_bits())).or_default();
        // (no registered node lies strictly between the ends, above)
        let k = reg.partition_point(|e| e.0 < new[0].0);
        reg.splice(k..k, new);
        debug_assert!(
            leaves.iter().all(|&l| self.split_valid(l)),
            "a straight subdivision changed the leaves' validity"
        );
        for l in leaves {
            self.cells[l as usize].empty = false;
            self.split_check.set(l, true);
            dirty.push(l);
        }
        Some(n - 1)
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
