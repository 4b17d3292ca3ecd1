//! The extra subdivision rule (module doc of [`super`]): when is a leaf *simple*, and what
//! happens to leaves that are still not simple at the depth limit.

use super::{Piece, Tree};
use crate::quadtree::PartitionError;
use qdconvert_geom::{BBox, Curve, P2};

/// Reasons a leaf is not simple, each with the indices (into the leaf's pieces) to blame.
pub(crate) type Reasons = Vec<(String, Vec<usize>)>;

impl Tree {
    /// True when leaf `c` is simple.
    pub(crate) fn is_simple(&self, c: u32) -> bool {
        self.check_simple(c, None)
    }

    /// Reasons the leaf is not simple (empty when it is), each with the pieces to blame.
    pub(crate) fn simple(&self, c: u32) -> Reasons {
        let mut why = Vec::new();
        self.check_simple(c, Some(&mut why));
        why
    }

    /// Checks the simplicity rule; with `why`, collects every reason, without it stops at
    /// the first one.
    fn check_simple(&self, c: u32, mut why: Option<&mut Reasons>) -> bool {
        let Some(ct) = &self.cells[c as usize].content else {
            return true;
        };
        let bb = self.cell_box(c);
        let side = bb.size().x;
        let mut ok = true;
        macro_rules! fail {
            ($msg:expr, $blame:expr) => {{
                ok = false;
                match why.as_deref_mut() {
                    Some(w) => w.push(($msg, $blame)),
                    None => return false,
                }
            }};
        }
        let strictly_inside =
            |p: P2| p.x > bb.min.x && p.x < bb.max.x && p.y > bb.min.y && p.y < bb.max.y;
        let inner_vertices = ct
            .vertices
            .iter()
            .filter(|&&v| strictly_inside(self.nodes[self.vertex_node[v as usize] as usize]))
            .count();
        if inner_vertices > 1 {
            fail!(
                format!("{inner_vertices} model vertices in one cell"),
                Vec::new()
            );
        }
        let pieces: Vec<(usize, Piece)> = ct
            .pieces
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, p)| self.on_side(p, &bb).is_none())
            .collect();
        if pieces.is_empty() {
            return ok;
        }
        let pos = |n: u32| self.nodes[n as usize];
        let side_of = |p: P2| -> [bool; 4] {
            [
                p.x == bb.min.x,
                p.x == bb.max.x,
                p.y == bb.min.y,
                p.y == bb.max.y,
            ]
        };
        // all nodes of the cell: chord ends and vertices
        let mut cell_nodes: Vec<u32> = pieces.iter().flat_map(|(_, p)| [p.a, p.b]).collect();
        cell_nodes.extend(ct.vertices.iter().map(|&v| self.vertex_node[v as usize]));
        cell_nodes.sort_unstable();
        cell_nodes.dedup();
        for &(i, p) in &pieces {
            let (a, b) = (pos(p.a), pos(p.b));
            if p.a == p.b {
                fail!("a curve starts and ends at the same node".into(), vec![i]);
                continue;
            }
            let (sa, sb) = (side_of(a), side_of(b));
            if (0..4).any(|k| sa[k] && sb[k]) {
                fail!(
                    "a curve enters and leaves through the same side".into(),
                    vec![i]
                );
                continue;
            }
            if cell_nodes.len() > 2 {
                for &n in &cell_nodes {
                    if n != p.a && n != p.b && super::on_segment(a, b, pos(n)) {
                        fail!("a chord passes through another node".into(), vec![i]);
                    }
                }
            }
        }
        for (k, &(i, p)) in pieces.iter().enumerate() {
            for &(j, q) in &pieces[k + 1..] {
                if crate::predicates::segments_conflict(pos(p.a), pos(p.b), pos(q.a), pos(q.b)) {
                    fail!("two chords cross".into(), vec![i, j]);
                }
            }
        }
        if !ok {
            return false;
        }
        // fidelity: the lens between each curve and its chord
        let alone = pieces.len() == 1 && cell_nodes.len() == 2;
        for &(i, p) in &pieces {
            let curve = &self.curves[self.edge_curve[p.edge as usize] as usize];
            if matches!(curve, Curve::Line(_)) {
                continue;
            }
            let (a, b) = (pos(p.a), pos(p.b));
            if alone {
                // a single chord and no other node: only the deviation matters
                if let Some(dev) = arc_deviation(curve, &p) {
                    if dev > self.opts.chord_tolerance * side {
                        fail!(
                            format!("a curve strays {:.3} cell sides from its chord", dev / side),
                            vec![i]
                        );
                    }
                    continue;
                }
            }
            let mut poly: Vec<P2> = curve
                .flatten(p.ta, p.tb, side * 0.02)
                .into_iter()
                .map(|(_, q)| q)
                .collect();
            let n = poly.len();
            poly[0] = a;
            poly[n - 1] = b;
            let dev = poly
                .iter()
                .map(|&q| crate::geometry::dist_to_segment(q, a, b))
                .fold(0.0, f64::max);
            if dev > self.opts.chord_tolerance * side {
                fail!(
                    format!("a curve strays {:.3} cell sides from its chord", dev / side),
                    vec![i]
                );
                continue;
            }
            for &m in &cell_nodes {
                if m != p.a && m != p.b && crate::geometry::point_in_polygon(pos(m), &poly) {
                    fail!("a node lies between a curve and its chord".into(), vec![i]);
                }
            }
            for &(j, q) in &pieces {
                if j == i {
                    continue;
                }
                let (qa, qb) = (pos(q.a), pos(q.b));
                for w in poly.windows(2) {
                    if crate::predicates::segments_conflict(w[0], w[1], qa, qb) {
                        fail!("a chord crosses another curve".into(), vec![i, j]);
                        break;
                    }
                }
            }
        }
        ok
    }

    /// At the depth limit, splits offending pieces at interior parameters until every leaf
    /// is simple. Leaves above the limit are simple already (each was checked when it was
    /// made, and a leaf's content changes only when it is split).
    pub(crate) fn fix_at_depth_limit(&mut self) -> Result<(), PartitionError> {
        let md = self.opts.max_depth;
        for c in self.leaves() {
            let cell = &self.cells[c as usize];
            if cell.depth < md || cell.content.is_none() {
                continue;
            }
            for round in 0..12 {
                let why = self.simple(c);
                let blamed: Vec<usize> = {
                    let mut b: Vec<usize> =
                        why.iter().flat_map(|(_, v)| v.iter().copied()).collect();
                    b.sort_unstable();
                    b.dedup();
                    b
                };
                if why.is_empty()
                    || (blamed.is_empty() && why.iter().all(|(w, _)| w.contains("model vertices")))
                {
                    break;
                }
                if round == 11 || blamed.is_empty() {
                    return Err(self.too_fine(c, &why[0].0));
                }
                let bb = self.cell_box(c);
                let mut ct = self.cells[c as usize]
                    .content
                    .take()
                    .expect("non-simple leaf has content");
                let mut new_pieces = Vec::with_capacity(ct.pieces.len() + blamed.len());
                let mut failed = None;
                for (i, p) in ct.pieces.iter().enumerate() {
                    if blamed.binary_search(&i).is_err() {
                        new_pieces.push(*p);
                        continue;
                    }
                    match self.curve_node(p, &bb) {
                        Some((t, n)) => {
                            new_pieces.push(self.make_piece(p.edge, p.ta, t, p.a, n));
                            new_pieces.push(self.make_piece(p.edge, t, p.tb, n, p.b));
                        }
                        None => {
                            failed = Some(i);
                            new_pieces.push(*p);
                        }
                    }
                }
                ct.pieces = new_pieces;
                self.cells[c as usize].content = Some(ct);
                if failed.is_some() {
                    return Err(self.too_fine(c, &why[0].0));
                }
            }
        }
        Ok(())
    }

    /// A new node on a piece's curve strictly inside the box, near the middle of the piece.
    fn curve_node(&mut self, p: &Piece, bb: &BBox) -> Option<(f64, u32)> {
        let curve = &self.curves[self.edge_curve[p.edge as usize] as usize];
        for f in [0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8] {
            let t = p.ta + f * (p.tb - p.ta);
            if !(t > p.ta && t < p.tb) {
                continue;
            }
            let q = curve.eval(t);
            if q.x > bb.min.x && q.x < bb.max.x && q.y > bb.min.y && q.y < bb.max.y {
                let n = self.node(q, super::NodeKind::OnEdge(p.edge, t));
                return Some((t, n));
            }
        }
        None
    }

    pub(crate) fn too_fine(&self, c: u32, what: &str) -> PartitionError {
        let bb = self.cell_box(c);
        let m = self.frame.to_model(bb.center());
        PartitionError::TooFine {
            x: m.x,
            y: m.y,
            depth: self.cells[c as usize].depth,
            side: bb.size().x * self.frame.side,
            what: what.to_string(),
        }
    }
}

/// The largest distance between a circular arc piece and its chord, exactly (the sagitta),
/// when the piece turns by at most a half circle; `None` for other curves.
fn arc_deviation(curve: &Curve, p: &Piece) -> Option<f64> {
    let Curve::Arc(a) = curve else {
        return None;
    };
    let turn = ((p.tb - p.ta) * a.sweep).abs();
    if turn > std::f64::consts::PI {
        return None;
    }
    Some(a.radius * (1.0 - (0.5 * turn).cos()))
}
