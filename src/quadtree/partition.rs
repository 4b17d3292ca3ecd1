//! The partition itself (thesis Algorithms 1-3): splitting with 2:1 balance, required
//! depths, the refinement loop, and uniform blocks (see the module doc of
//! [`crate::quadtree`]).

use super::*;

impl Tree {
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
        if let Some(limit) = self.opts.max_cells {
            if self.cells.len() + 4 > limit {
                let m = self.frame.to_model(bb.center());
                return Err(PartitionError::TooManyCells {
                    limit,
                    x: m.x,
                    y: m.y,
                    depth,
                    side: bb.size().x * self.frame.side,
                });
            }
        }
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
        if self.opts.grading.is_some() {
            self.graded.resize(first as usize + 4, self.grading_now);
        }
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
    pub(super) fn expand(&mut self, b: u32) {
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
        if self.opts.grading.is_some() {
            // the same implicit leaves: graded as the block was
            let g = self.graded.get(b as usize).copied().unwrap_or(false);
            self.graded.resize(first as usize + 4, g);
        }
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
    pub(super) fn required_depth(&self, c: u32) -> u8 {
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
    /// uniform blocks where the leaf is empty), size grading when asked for, until stable;
    /// then extra curve nodes where the depth limit was reached.
    pub(super) fn partition(&mut self) -> Result<(), PartitionError> {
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
            // 5. size grading: splits of too-wide leaves queue their children
            if let Some(g) = self.opts.grading {
                self.grade(g)?;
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
    pub(super) fn balance_block(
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

    /// True when a special node lies on the closed boundary of cell `c`.
    pub(super) fn touches_special(&self, c: u32) -> bool {
        let bb = self.cell_box(c);
        !self.specials_on(1, bb.min.y, bb.min.x, bb.max.x).is_empty()
            || !self.specials_on(1, bb.max.y, bb.min.x, bb.max.x).is_empty()
            || !self.specials_on(0, bb.min.x, bb.min.y, bb.max.y).is_empty()
            || !self.specials_on(0, bb.max.x, bb.min.y, bb.max.y).is_empty()
    }

    /// Makes leaf `c` an ordinary leaf that is triangulated: a uniform block is expanded
    /// one level (its four children go on `stack`, to be opened in turn), an empty leaf is
    /// marked not empty.
    pub(super) fn open_leaf(&mut self, c: u32, stack: &mut Vec<u32>) {
        let cell = &self.cells[c as usize];
        if cell.target > cell.depth {
            self.expand(c);
            let ch = self.cells[c as usize].children;
            stack.extend(ch..ch + 4);
        } else {
            self.cells[c as usize].empty = false;
        }
    }

    /// Marks the empty leaves: blocks touching a special node are expanded until the leaf
    /// touching it is an ordinary leaf (which is then not empty); then sibling blocks with
    /// the same label and target merge into their parent, bottom-up.
    pub(super) fn finish_blocks(&mut self) {
        use rayon::prelude::*;
        let first: Vec<u32> = self
            .leaves()
            .into_iter()
            .filter(|&c| self.cells[c as usize].content.is_none())
            .collect();
        // whether each of these leaves touches a special node, found in parallel: the
        // registry is complete and opening a leaf moves no other leaf's box
        let touch: Vec<bool> = first.par_iter().map(|&c| self.touches_special(c)).collect();
        // (leaf, whether it touches a special node when that is known)
        let mut stack: Vec<(u32, Option<bool>)> = first
            .into_iter()
            .zip(touch)
            .map(|(c, t)| (c, Some(t)))
            .collect();
        let mut opened = Vec::new();
        while let Some((c, touch)) = stack.pop() {
            if touch.unwrap_or_else(|| self.touches_special(c)) {
                opened.clear();
                self.open_leaf(c, &mut opened);
                stack.extend(opened.iter().map(|&k| (k, None)));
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
}
