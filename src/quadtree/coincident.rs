//! Pieces of different edges that join the same two nodes in one leaf (a digon of no area).
//!
//! Two curves within rounding of each other over a stretch — a circle tangent to a line
//! that runs along a grid line, next to the tangent vertex — can cross a bisector at the
//! same floating-point position, so their pieces between that crossing and the vertex join
//! the same two nodes. The sliver between them (the region the model has there, some 1e-20
//! wide) has no area in the partition; the two pieces are one segment with a label on each
//! side. Read one by one, their sides contradict each other (each says a different label
//! lies on the cell's side of the segment); read as a stack from left to right, the right
//! label of each is the left label of the next (the sliver's), and the segment has the
//! first piece's left label and the last piece's right label.
//!
//! [`Tree::resolve_coincident`] finds such stacks in every leaf and records the segment's
//! labels for each of its pieces; [`Tree::sides`] is how every label lookup reads a piece's
//! sides. A stack that cannot be ordered, or orders two ways with different results, is left
//! as it is: the triangulation then reports the contradiction instead of guessing.

use super::{Label, Piece, Tree};

/// Most pieces in one stack that are ordered by trying every order (more are left as they
/// are: a contradiction is then reported, never guessed).
const MAX_STACK: usize = 4;

impl Tree {
    /// The left and right labels of piece `p` (left of its direction `a → b` first): its
    /// edge's, unless the piece is one of a stack of pieces joining the same two nodes, whose
    /// segment's labels it then has (module doc).
    #[inline]
    pub(crate) fn sides(&self, p: &Piece) -> [Label; 2] {
        if !self.coincident.is_empty() {
            let key = (p.a.min(p.b), p.a.max(p.b), p.edge);
            if let Some(&s) = self.coincident.get(&key) {
                // stored for the direction low node → high node
                return if p.a < p.b { s } else { [s[1], s[0]] };
            }
        }
        self.edge_sides[p.edge as usize]
    }

    /// Finds the stacks of pieces of different edges joining the same two nodes in every
    /// leaf and records their segments' labels (module doc).
    pub(crate) fn resolve_coincident(&mut self) {
        self.coincident.clear();
        let mut found = Vec::new();
        let mut keyed: Vec<(u32, u32, usize)> = Vec::new();
        for c in self.leaves() {
            let Some(ct) = &self.cells[c as usize].content else {
                continue;
            };
            if ct.pieces.len() < 2 {
                continue;
            }
            keyed.clear();
            keyed.extend(
                ct.pieces
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (p.a.min(p.b), p.a.max(p.b), i)),
            );
            keyed.sort_unstable();
            let mut i = 0;
            while i < keyed.len() {
                let mut j = i + 1;
                while j < keyed.len() && keyed[j].0 == keyed[i].0 && keyed[j].1 == keyed[i].1 {
                    j += 1;
                }
                if j - i >= 2 && j - i <= MAX_STACK {
                    let stack: Vec<Piece> = keyed[i..j].iter().map(|k| ct.pieces[k.2]).collect();
                    if let Some(s) = self.stack_sides(&stack) {
                        for p in &stack {
                            found.push(((p.a.min(p.b), p.a.max(p.b), p.edge), s));
                        }
                    }
                }
                i = j;
            }
        }
        self.coincident.extend(found);
    }

    /// The labels (low node → high node) of the segment a stack of pieces makes, when the
    /// stack orders one way only (or every order gives the same labels).
    fn stack_sides(&self, stack: &[Piece]) -> Option<[Label; 2]> {
        // each piece's own sides for the direction low → high
        let own: Vec<[Label; 2]> = stack
            .iter()
            .map(|p| {
                let s = self.edge_sides[p.edge as usize];
                if p.a < p.b {
                    s
                } else {
                    [s[1], s[0]]
                }
            })
            .collect();
        if own.windows(2).all(|w| w[0] == w[1]) {
            return None; // the same edge twice or sides that agree: nothing to resolve
        }
        let mut order: Vec<usize> = (0..own.len()).collect();
        let mut result: Option<[Label; 2]> = None;
        let mut ok = false;
        permute(&mut order, 0, &mut |o| {
            if o.windows(2).all(|w| own[w[0]][1] == own[w[1]][0]) {
                let s = [own[o[0]][0], own[o[o.len() - 1]][1]];
                match result {
                    None => {
                        result = Some(s);
                        ok = true;
                    }
                    Some(r) if r != s => ok = false,
                    _ => {}
                }
            }
        });
        if ok {
            result
        } else {
            None
        }
    }
}

/// Calls `f` with every permutation of `v[k..]` (after the fixed prefix `v[..k]`).
fn permute(v: &mut Vec<usize>, k: usize, f: &mut impl FnMut(&[usize])) {
    if k == v.len() {
        f(v);
        return;
    }
    for i in k..v.len() {
        v.swap(k, i);
        permute(v, k + 1, f);
        v.swap(k, i);
    }
}

#[cfg(test)]
mod tests {
    use super::permute;

    #[test]
    fn permute_visits_every_order_once() {
        let mut v = vec![0, 1, 2];
        let mut seen = Vec::new();
        permute(&mut v, 0, &mut |o| seen.push(o.to_vec()));
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), 6);
    }
}
