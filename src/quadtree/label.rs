//! Classification of chord-free leaves (thesis §2.1.1.5): each gets the label of the face
//! (or the exterior) its interior lies in, by propagation across shared sides from the
//! leaves whose label is known, locating a point of the shared side among a boundary
//! cell's chords. A leaf that no located neighbour reaches is an error
//! ([`PartitionError::Unlabelled`]), never a guess. Chords shorter than [`TINY_CHORD`] of
//! their cell's side (between two crossings a hair apart) are not aimed at, their direction
//! being rounding noise, but they stop a ray that crosses them like any other chord.

use super::{on_segment, Dir, Label, Piece, Tree, DIRS};
use crate::quadtree::PartitionError;
use qdconvert_geom::P2;
use rayon::prelude::*;
use std::collections::VecDeque;

/// Chords shorter than this share of their cell's side are not aimed at when a neighbour's
/// label is located among a cell's chords (their direction is rounding noise).
pub(crate) const TINY_CHORD: f64 = 1e-6;

impl Tree {
    /// Labels every leaf without chords (§2.1.1.5 sweep), by propagation across shared
    /// sides from leaves whose label is known.
    pub(crate) fn label_leaves(&mut self) -> Result<(), PartitionError> {
        self.resolve_coincident();
        let leaves = self.leaves();
        // whether each leaf has chords, by cell (labelling changes no chord; the sweep asks
        // it of every neighbour it reaches)
        let mut chordy: Vec<Option<bool>> = vec![None; self.cells.len()];
        let chords_of: Vec<bool> = leaves.par_iter().map(|&c| self.has_chords(c)).collect();
        for (&c, h) in leaves.iter().zip(chords_of) {
            chordy[c as usize] = Some(h);
        }
        let has_chords = |t: &Tree, n: u32| chordy[n as usize].unwrap_or_else(|| t.has_chords(n));
        let mut queue = VecDeque::new();
        for &c in &leaves {
            if has_chords(self, c) {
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
        // seeds from leaves with chords: their unlabeled chord-free neighbours, located in
        // parallel (a location reads the two leaves' geometry and no label the seeds set),
        // then taken in leaf order, the first location of a leaf giving its label, as one
        // by one
        let seeds: Vec<Vec<(u32, Label)>> = {
            let t: &Tree = self;
            leaves
                .par_iter()
                .map_init(Vec::new, |across, &c| {
                    let mut found = Vec::new();
                    if !has_chords(t, c) {
                        return found;
                    }
                    for dir in DIRS {
                        across.clear();
                        t.across_leaves(c, dir, across);
                        for &n in across.iter() {
                            if t.cells[n as usize].label == Label::Unknown && !has_chords(t, n) {
                                if let Some(l) = t.label_across(c, n, dir) {
                                    found.push((n, l));
                                }
                            }
                        }
                    }
                    found
                })
                .collect()
        };
        for (n, l) in seeds.into_iter().flatten() {
            if self.cells[n as usize].label == Label::Unknown {
                self.cells[n as usize].label = l;
                queue.push_back(n);
            }
        }
        let mut across = Vec::new();
        while let Some(c) = queue.pop_front() {
            for dir in DIRS {
                across.clear();
                self.across_leaves(c, dir, &mut across);
                for &n in &across {
                    if self.cells[n as usize].label != Label::Unknown || has_chords(self, n) {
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
        // a component of chord-free leaves touching no chord is the exterior only when the
        // model has no chords at all; otherwise a leaf left unlabelled is one whose location
        // failed, and guessing would drop or add material without a word
        let any_chords = chordy.contains(&Some(true));
        for &c in &leaves {
            if !has_chords(self, c) && self.cells[c as usize].label == Label::Unknown {
                if any_chords {
                    let m = self.frame.to_model(self.cell_box(c).center());
                    return Err(PartitionError::Unlabelled { x: m.x, y: m.y });
                }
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
        let s = self.sides(p);
        if crate::predicates::orient(a, b, q) > 0.0 {
            s[0]
        } else {
            s[1]
        }
    }

    /// The label that chord-free leaf `n` gets from its neighbour `c` (across `dir` of `c`):
    /// located at a point of the shared side away from every node on it.
    fn label_across(&self, c: u32, n: u32, dir: Dir) -> Option<Label> {
        let cc = &self.cells[c as usize];
        if cc.content.is_none() {
            // nothing of the model in `c`: the label carries over as it is
            return if cc.label == Label::Unknown {
                None
            } else {
                Some(cc.label)
            };
        }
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
        // a chord between two nodes a hair apart (two crossings of jittered curves) has no
        // reliable direction: the side of it a point far away lies on is noise, so no ray
        // is aimed at it; it still stops a ray that crosses it (a face's tip poking a hair
        // into the cell is bounded by such chords)
        let side = bc.size().x;
        let chords = self.chords(c);
        let tiny = TINY_CHORD * side;
        if chords.iter().all(|ch| self.chord_len(ch) <= tiny) {
            let l = self.cells[c as usize].label;
            return if l == Label::Unknown { None } else { Some(l) };
        }
        self.locate(&chords, p, tiny)
    }

    fn chord_len(&self, ch: &Piece) -> f64 {
        self.nodes[ch.a as usize].dist(self.nodes[ch.b as usize])
    }

    /// The label of the region, among the given chords, that holds point `p` (a ray from
    /// `p` to a point on a chord no shorter than `min_target`; the first chord crossed, of
    /// any length, tells the side).
    pub(crate) fn locate(&self, chords: &[Piece], p: P2, min_target: f64) -> Option<Label> {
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
                if self.chord_len(&chords[i]) <= min_target {
                    continue;
                }
                let target = pos(chords[i].a).lerp(pos(chords[i].b), f);
                let mut best: Option<(f64, usize)> = None;
                for (j, ch) in chords.iter().enumerate() {
                    let (a, b) = (pos(ch.a), pos(ch.b));
                    let o1 = crate::predicates::orient(a, b, p);
                    if o1 == 0.0 {
                        continue 'target; // p on the chord's line: try another ray
                    }
                    let o2 = crate::predicates::orient(a, b, target);
                    if j == i && o2 == 0.0 {
                        // the ray ends on the chord it aims at
                        if best.is_none_or(|(d, _)| 1.0 < d) {
                            best = Some((1.0, j));
                        }
                        continue;
                    }
                    // otherwise even the aimed-at chord is tested exactly: the target is
                    // rounded off its line, and when `p` lies within rounding of that line
                    // the ray may miss it (or pass a chord end on the other side)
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
}
