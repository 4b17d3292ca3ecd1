//! Cutting an edge piece with a bisector (thesis Algorithm 2, step vi).
//!
//! A piece `[ta, tb]` from node `a` to node `b` is cut by the line `axis = c`. Each end
//! node's side of the line is decided exactly from its stored coordinate (−1, 0 on the
//! line, +1). Crossings come from the curve's analytic or isolated roots; roots within a
//! relative 1e-12 of the parameter span of an end node that lies exactly on the line are
//! that node (no duplicate crossing at a shared vertex), and so is a root beside such an end
//! when the curve between them stays within the lattice snap of the line: a curve tangent
//! to the line at its end (a circle touching a line, a rounded corner meeting a grid line)
//! has a double root there, which rounding turns into the end and a second root a hair
//! away; as a crossing it would make a sub-piece that lies along the line on one side only,
//! overlapping the edge that runs along it. Every new crossing node gets the
//! bisector's coordinate bit for bit, so it lies exactly on the shared cell side; its other
//! coordinate is put on a grid line within the lattice snap, except onto a side of the cell
//! that an end of the piece lies on when the piece does not run along that side (the
//! sub-piece to that end would run along a side the cell across does not know of). If two
//! consecutive nodes lie strictly on opposite sides with no root between them (a root lost
//! to rounding), the crossing is recovered by bisection. Each resulting sub-piece is
//! tagged with its side; a sub-piece with both ends on the line whose curve stays within the
//! lattice snap of it runs along the line and belongs to both sides.

use super::{NodeKind, Piece, Tree};
use crate::quadtree::PartitionError;
use qdconvert_geom::{Axis, BBox, P2};

/// The point moved into the closed box: a crossing of a piece of this cell lies on the
/// bisector inside the cell, whatever rounding the curve evaluation did.
fn clamp_to(p: P2, b: &BBox) -> P2 {
    P2::new(p.x.clamp(b.min.x, b.max.x), p.y.clamp(b.min.y, b.max.y))
}

/// The neighbouring float of a finite `v` towards +∞ (`dir` 1) or −∞ (−1).
fn next_float(v: f64, dir: i8) -> f64 {
    if v == 0.0 {
        return f64::from_bits(1) * f64::from(dir);
    }
    let b = v.to_bits();
    // away from zero: one more unit in the magnitude; towards zero: one fewer
    let away = (v > 0.0) == (dir > 0);
    f64::from_bits(if away { b + 1 } else { b - 1 })
}

fn side(v: f64, c: f64) -> i8 {
    if v < c {
        -1
    } else if v > c {
        1
    } else {
        0
    }
}

impl Tree {
    /// Cuts `p` with the line `axis = c`; returns the sub-pieces in parameter order with
    /// their side of the line (−1, 0 along the line, +1).
    pub(crate) fn split_piece(
        &mut self,
        p: &Piece,
        axis: Axis,
        c: f64,
        cell: &BBox,
    ) -> Result<Vec<(Piece, i8)>, PartitionError> {
        let k = axis.index();
        let curve_idx = self.edge_curve[p.edge as usize] as usize;
        let (pa, pb) = (self.nodes[p.a as usize], self.nodes[p.b as usize]);
        let (sa, sb) = (side(pa.coord(k), c), side(pb.coord(k), c));
        let span = p.tb - p.ta;
        let eps = span.abs() * 1e-12;
        // Quick reject: the whole piece on one side when its curve's box is.
        let roots: Vec<f64> = {
            let bb = &self.curve_boxes[curve_idx];
            let (lo, hi) = (bb.min.coord(k), bb.max.coord(k));
            if (lo > c || hi < c) && sa != 0 && sb != 0 {
                Vec::new()
            } else {
                self.curves[curve_idx].axis_crossings(axis, c, p.ta, p.tb)
            }
        };
        let mut stops: Vec<(f64, u32, i8)> = Vec::with_capacity(roots.len() + 2);
        stops.push((p.ta, p.a, sa));
        for t in roots {
            if (sa == 0 && t - p.ta <= eps) || (sb == 0 && p.tb - t <= eps) {
                continue;
            }
            let at = self.curves[curve_idx].eval(t);
            // a vertex put on the line by the lattice snap: a root that close is its end
            let snap = super::LATTICE_SNAP;
            if (sa == 0 && at.dist(pa) <= snap) || (sb == 0 && at.dist(pb) <= snap) {
                continue;
            }
            // a curve tangent to the line at an end on it: rounding turns the double root
            // into the end and a second root a hair away, with the curve between them
            // within the snap of the line; that second root is the end too
            if (sa == 0 && self.hugs_line(curve_idx, k, c, p.ta, t))
                || (sb == 0 && self.hugs_line(curve_idx, k, c, t, p.tb))
            {
                continue;
            }
            // a crossing within the lattice snap of a grid point is that grid point: a
            // hair beside a corner it would make a triangle without area in model units
            let mut q = clamp_to(
                super::snap_to_lattice(at.with_coord(k, c), self.opts.max_depth),
                cell,
            );
            // ...but not onto a side of this cell that an end of the piece lies on, unless
            // the piece runs along that side: the sub-piece to that end would then run
            // along the side, held by this cell only, past the nodes the cell across has
            // on it
            let o = 1 - k;
            let along = p.line & (1 << o) != 0; // bit 1: along x = const, bit 2: y = const
            if q.coord(o) != at.coord(o) && !along {
                let v = q.coord(o);
                let on_side = v == cell.min.coord(o) || v == cell.max.coord(o);
                if on_side && (pa.coord(o) == v || pb.coord(o) == v) {
                    q = clamp_to(q.with_coord(o, at.coord(o)), cell);
                }
            }
            let n = self.node(q, NodeKind::OnEdge(p.edge, t));
            if n == p.a || n == p.b || stops.last().is_some_and(|s| s.1 == n) {
                continue;
            }
            stops.push((t, n, 0));
        }
        stops.push((p.tb, p.b, sb));
        // Recover crossings lost between nodes strictly on opposite sides.
        let mut i = 0;
        while i + 1 < stops.len() {
            let (t1, _, s1) = stops[i];
            let (t2, _, s2) = stops[i + 1];
            if s1 * s2 == -1 {
                // strictly between the two: where the curve's own end lies on the line but
                // its end node (a vertex a hair off the curve) does not, the bisection
                // converges onto the end parameter, and a crossing there would share it
                // with the end (line elements follow edges in parameter order)
                let t = self.bisect(curve_idx, k, c, t1, t2, s1);
                let (lo, hi) = (next_float(t1, 1), next_float(t2, -1));
                let t = if lo <= hi { t.clamp(lo, hi) } else { t };
                let q = clamp_to(self.curves[curve_idx].eval(t).with_coord(k, c), cell);
                let n = self.node(q, NodeKind::OnEdge(p.edge, t));
                stops.insert(i + 1, (t, n, 0));
            }
            i += 1;
        }
        let mut out = Vec::with_capacity(stops.len() - 1);
        for w in stops.windows(2) {
            let ((t1, n1, s1), (t2, n2, s2)) = (w[0], w[1]);
            if n1 == n2 && stops.len() > 2 {
                continue; // degenerate sub-piece between two roots that became one node
            }
            let s = if s1 != 0 {
                s1
            } else if s2 != 0 {
                s2
            } else if self.hugs_line(curve_idx, k, c, t1, t2) {
                0
            } else {
                let m: P2 = self.curves[curve_idx].eval(0.5 * (t1 + t2));
                side(m.coord(k), c)
            };
            out.push((self.make_piece(p.edge, t1, t2, n1, n2), s));
        }
        Ok(out)
    }

    /// Whether the curve between `t1` and `t2` stays within [`super::LATTICE_SNAP`] of
    /// the line `coordinate k = c` (sampled at the quarter points): a root there is the
    /// rounding of a tangency, not a crossing.
    pub(crate) fn hugs_line(&self, curve: usize, k: usize, c: f64, t1: f64, t2: f64) -> bool {
        let cv = &self.curves[curve];
        [0.25, 0.5, 0.75].iter().all(|&f| {
            let m = cv.eval(t1 + f * (t2 - t1));
            (m.coord(k) - c).abs() <= super::LATTICE_SNAP
        })
    }

    /// A parameter in `(t1, t2)` where the curve's coordinate `k` reaches `c`, given that
    /// it is on side `s1` at `t1` and on the other side at `t2`.
    fn bisect(&self, curve: usize, k: usize, c: f64, mut t1: f64, mut t2: f64, s1: i8) -> f64 {
        let cv = &self.curves[curve];
        for _ in 0..100 {
            let m = 0.5 * (t1 + t2);
            if m <= t1 || m >= t2 {
                break;
            }
            let s = side(cv.eval(m).coord(k), c);
            if s == 0 {
                return m;
            }
            if s == s1 {
                t1 = m;
            } else {
                t2 = m;
            }
        }
        0.5 * (t1 + t2)
    }
}

#[cfg(test)]
mod tests {
    use super::next_float;

    #[test]
    fn next_float_steps_one_unit_either_way() {
        for v in [1.0, -1.0, 0.75, -3.5e-12, std::f64::consts::TAU] {
            let (up, down) = (next_float(v, 1), next_float(v, -1));
            assert!(up > v && down < v, "{v}");
            assert_eq!(next_float(up, -1), v);
            assert_eq!(next_float(down, 1), v);
        }
        assert!(next_float(0.0, 1) > 0.0 && next_float(0.0, -1) < 0.0);
    }
}
