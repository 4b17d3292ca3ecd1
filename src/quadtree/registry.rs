//! The per-grid-line registry of special nodes and the perimeter of a leaf read from it:
//! both cells sharing a side see the same points (the thesis's sectants, Alg. 2 step vi).

use super::*;

/// A node of a leaf's perimeter with where it sits in the registry: the perimeter edge from
/// it to the next node lies on the grid line `axis = line` (0: x = line, 1: y = line), and
/// the node's place along that line is `along` (its coordinate along the line, or the
/// lattice node's or crossing's place it took when merging moved it off the line).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Slot {
    /// The node.
    pub key: Key,
    /// Its position (unit frame).
    pub pos: P2,
    /// The grid line of the side that starts here.
    pub axis: u8,
    /// Its coordinate.
    pub line: f64,
    /// Place along it.
    pub along: f64,
    /// Place along it of the next node (the other end of the edge).
    pub next_along: f64,
}

impl Tree {
    /// Registers every special node lying on a dyadic grid line, for perimeter queries.
    pub(super) fn finish_lines(&mut self) {
        let scale = (1u64 << self.opts.max_depth.max(1)) as f64;
        let dyadic = |v: f64| (0.0..=1.0).contains(&v) && (v * scale).fract() == 0.0;
        let mut lines: FastMap<(u8, u64), Vec<(f64, u32)>> = FastMap::default();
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

    /// Special nodes on the grid line `axis = v` (0: x = v, 1: y = v) with position along
    /// it in `[lo, hi]`.
    pub(crate) fn specials_on(&self, axis: u8, v: f64, lo: f64, hi: f64) -> &[(f64, u32)] {
        let Some(line) = self.lines.get(&(axis, v.to_bits())) else {
            return &[];
        };
        let start = line.partition_point(|e| e.0 < lo);
        // a cell side holds few nodes: walk to the end rather than search again
        let end = line[start..]
            .iter()
            .position(|e| e.0 > hi)
            .map_or(line.len(), |k| start + k);
        &line[start..end]
    }

    /// Nodes on the perimeter of a materialised leaf, counter-clockwise from its lower-left
    /// corner, as keys with their positions (appended to `out`).
    pub(crate) fn perimeter(&self, c: u32, out: &mut Vec<(Key, P2)>) {
        self.perimeter_with(c, out, None);
    }

    /// [`Tree::perimeter`] with one more merge (see [`Tree::perimeter_slots_with`]).
    pub(crate) fn perimeter_with(
        &self,
        c: u32,
        out: &mut Vec<(Key, P2)>,
        extra: Option<(Key, u32)>,
    ) {
        let mut slots = Vec::with_capacity(12);
        self.perimeter_slots_with(c, &mut slots, extra);
        out.extend(slots.iter().map(|s| (s.key, s.pos)));
    }

    /// [`Tree::perimeter`] with, for every node, the grid line of the side it starts (the
    /// perimeter edge to the next node lies on that side) and its place along that line.
    pub(crate) fn perimeter_slots(&self, c: u32, out: &mut Vec<Slot>) {
        self.perimeter_slots_with(c, out, None);
    }

    /// [`Tree::perimeter_slots`] as if lattice node `extra.0` were merged with node
    /// `extra.1` too (a merge being judged without being recorded).
    pub(crate) fn perimeter_slots_with(
        &self,
        c: u32,
        out: &mut Vec<Slot>,
        extra: Option<(Key, u32)>,
    ) {
        let first = out.len();
        let cell = &self.cells[c as usize];
        let md = self.opts.max_depth;
        let sh = md - cell.depth;
        let (i0, j0) = (cell.ix << sh, cell.iy << sh);
        let w = 1u32 << sh;
        let bb = self.cell_box(c);
        let (xm, ym) = (0.5 * (bb.min.x + bb.max.x), 0.5 * (bb.min.y + bb.max.y));
        // (axis of the side line, its coordinate, from, to, grid start, grid mid, dir)
        let sides = [
            (
                1u8,
                bb.min.y,
                bb.min.x,
                bb.max.x,
                (i0, j0),
                (i0 + w / 2, j0),
                Dir::S,
            ),
            (
                0u8,
                bb.max.x,
                bb.min.y,
                bb.max.y,
                (i0 + w, j0),
                (i0 + w, j0 + w / 2),
                Dir::E,
            ),
            (
                1u8,
                bb.max.y,
                bb.max.x,
                bb.min.x,
                (i0 + w, j0 + w),
                (i0 + w / 2, j0 + w),
                Dir::N,
            ),
            (
                0u8,
                bb.min.x,
                bb.max.y,
                bb.min.y,
                (i0, j0 + w),
                (i0, j0 + w / 2),
                Dir::W,
            ),
        ];
        for (axis, v, from, to, start, mid, dir) in sides {
            let (lo, hi) = if from < to { (from, to) } else { (to, from) };
            let line = self.specials_on(axis, v, lo, hi);
            let at = |along: f64| {
                if axis == 0 {
                    P2::new(v, along)
                } else {
                    P2::new(along, v)
                }
            };
            let mid_along = if axis == 0 { ym } else { xm };
            let has_mid = w > 1 && self.finer_across(c, dir);
            let mut mid_done = !has_mid;
            let side_start = out.len();
            let slot = |key: Key, pos: P2, along: f64| Slot {
                key,
                pos,
                axis,
                line: v,
                along,
                next_along: along,
            };
            let emit_mid = |out: &mut Vec<Slot>| {
                out.push(slot(corner_key(mid.0, mid.1), at(mid_along), mid_along));
            };
            // the start corner, then the nodes strictly inside the side, in walking order
            let start_special = if from < to {
                line.first().filter(|e| e.0 == from)
            } else {
                line.last().filter(|e| e.0 == from)
            };
            match start_special {
                Some(&(_, n)) => out.push(slot(special_key(n), self.nodes[n as usize], from)),
                None => out.push(slot(corner_key(start.0, start.1), at(from), from)),
            }
            let inner = |e: &&(f64, u32)| e.0 > lo && e.0 < hi;
            if from < to {
                for e in line.iter().filter(inner) {
                    if !mid_done && e.0 >= mid_along {
                        if e.0 > mid_along {
                            emit_mid(out);
                        }
                        mid_done = true;
                    }
                    out.push(slot(special_key(e.1), self.nodes[e.1 as usize], e.0));
                }
            } else {
                for e in line.iter().rev().filter(inner) {
                    if !mid_done && e.0 <= mid_along {
                        if e.0 < mid_along {
                            emit_mid(out);
                        }
                        mid_done = true;
                    }
                    out.push(slot(special_key(e.1), self.nodes[e.1 as usize], e.0));
                }
            }
            if !mid_done {
                emit_mid(out);
            }
            // each edge ends at the next node of the side, the last at the side's end
            for k in side_start..out.len() {
                out[k].next_along = if k + 1 < out.len() {
                    out[k + 1].along
                } else {
                    to
                };
            }
        }
        if !self.merged.is_empty() || extra.is_some() {
            self.apply_merges(first, out, extra);
        }
    }

    /// Replaces the merged lattice nodes in `out[first..]` (one perimeter) by the node they
    /// merged with, and drops the repeats that leaves (the boundary node was next to its
    /// lattice node on a side); `extra` is one more merge (see
    /// [`Tree::perimeter_slots_with`]).
    fn apply_merges(&self, first: usize, out: &mut Vec<Slot>, extra: Option<(Key, u32)>) {
        for e in &mut out[first..] {
            if let KeyKind::Corner(..) = key_kind(e.key) {
                let to = match extra {
                    Some((k, n)) if k == e.key => Some(n),
                    _ => self.merged.get(&e.key).copied(),
                };
                if let Some(n) = to {
                    e.key = special_key(n);
                    e.pos = self.nodes[n as usize];
                }
            }
        }
        // of two equal neighbours keep the later one: a slot describes the edge leaving it
        let mut w = first;
        for r in first..out.len() {
            if w > first && out[w - 1].key == out[r].key {
                out[w - 1] = out[r];
                continue;
            }
            out[w] = out[r];
            w += 1;
        }
        out.truncate(w);
        while out.len() > first + 1 && out[out.len() - 1].key == out[first].key {
            out.pop();
        }
    }
}
