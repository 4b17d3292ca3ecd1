//! Local feature size for the automatic MCP (used when no size option is given).
//!
//! An edge's *gap* is the distance from it to another edge that shares no vertex with it:
//! the width of a thin strip (a stroked frame, a PCB trace, a slot), the distance across a
//! narrow neck, a hole close to an outline. With cells much wider than the gap, the strip
//! is crossed by cell sides at arbitrary places and its triangles are slivers; with cells
//! at most the gap ([`crate::pipeline::AUTO_GAP_CELL`]), a strip is one to two cells
//! across, and the cells' refinement and the repair make its triangles about its width, as
//! a quality mesher does (thesis §2.1.1.2: the MCP is what the user would otherwise set
//! per edge; cells at most half the gap, the first rule, gave every strip two to four
//! cells across and twice the triangles at the same angles). Edges that share a vertex are
//! excluded — they meet, and the distance at the meeting point is no feature. A gap along
//! most of an edge (a strip's side) sizes the whole edge; a gap over a short stretch of it
//! (a pad beside another pad, a circle near an outline at one place) sizes that stretch
//! alone, through refinement points, so one close spot does not refine a whole outline
//! ([`EdgeGap`]).
//!
//! Edges are flattened to chords within 1e-3 of the model's size and searched in a
//! hierarchy of grids (see [`edge_gaps`]); each edge asks only for gaps below `limit`
//! (beyond it the gap asks for no more than the face depth does) and below its own length,
//! so the cost is about linear in the number of chord pieces.
//!
//! An edge's *bend radius* ([`bend_samples`]) is its smallest radius of curvature: the
//! radius of an arc, and for other curves the smallest `ℓ / θ` over the points of its
//! flattening (polylines: their own points), `ℓ` the mean length of the two chords at a
//! point and `θ` the turn between them — for a tessellated circle that is its radius, for a
//! chain of short segments the curve they stand for. Turns above
//! [`crate::heal::chains::CHAIN_TURN_DEG`] are corners, not curvature, and count not. The
//! automatic size gives a curved edge cells no larger than its bend radius times
//! [`CURVE_CELL_TURN`], so a circle gets at least about 16 cells around, whatever its length:
//! an arc through its own MCP, other curves (a polyline, a spline, an ellipse), whose
//! curvature varies, through refinement points where they bend more than their MCP
//! resolves, so one tight bend does not refine a whole coastline.

use crate::model::Model;
use crate::quadtree::FastMap;
use qdconvert_geom::{dist2_to_segment as point_seg2, P2};
use rayon::prelude::*;

/// Squared distance between segments `ab` and `cd` (0 when they cross).
pub(crate) fn seg_seg2(a: P2, b: P2, c: P2, d: P2) -> f64 {
    let cross = |o: P2, p: P2, q: P2| (p - o).cross(q - o);
    let (d1, d2, d3, d4) = (
        cross(a, b, c),
        cross(a, b, d),
        cross(c, d, a),
        cross(c, d, b),
    );
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return 0.0;
    }
    point_seg2(a, c, d)
        .min(point_seg2(b, c, d))
        .min(point_seg2(c, a, b))
        .min(point_seg2(d, a, b))
}

/// Distance between segments `ab` and `cd`.
#[cfg(test)]
fn seg_seg(a: P2, b: P2, c: P2, d: P2) -> f64 {
    seg_seg2(a, b, c, d).sqrt()
}

/// Turn of a curve, in radians, across one automatic cell on it: π/8, so a circle is
/// resolved by at least 16 cells and its chords stay within 2 % of a cell from it.
pub const CURVE_CELL_TURN: f64 = std::f64::consts::PI / 8.0;

/// Points of edge `e` of `model` with the local radius of curvature there (module
/// documentation): the points of its flattening within `1e-4 × size` (the model's size)
/// where it turns, corners left out; nothing for a line.
pub fn bend_samples(model: &Model, e: usize, size: f64) -> Vec<(P2, f64)> {
    let corner = crate::heal::chains::CHAIN_TURN_DEG.to_radians();
    let ed = &model.edges[e];
    let c = &model.curves[ed.curve.0 as usize];
    if let qdconvert_geom::Curve::Line(_) = c {
        return Vec::new();
    }
    let pts = c.flatten(ed.t0, ed.t1, size * 1e-4);
    let mut out = Vec::new();
    for w in pts.windows(3) {
        let (a, b, d) = (w[0].1, w[1].1, w[2].1);
        let (u, v) = (b - a, d - b);
        let (lu, lv) = (u.norm(), v.norm());
        let turn = u.cross(v).atan2(u.dot(v)).abs();
        if lu == 0.0 || lv == 0.0 || turn <= 1e-12 || turn > corner {
            continue;
        }
        out.push((b, 0.5 * (lu + lv) / turn));
    }
    out
}

/// Finest grid cell, as a fraction of the model's size.
const FINE: f64 = 1.0 / 1024.0;
/// Pieces at most in one level, beyond which the gaps are not computed (a hostile or huge
/// drawing keeps the length rule alone).
const MAX_PIECES: usize = 4_000_000;

/// Share of an edge's length that must lie within the gap for the gap to size the whole
/// edge (a strip); below it the close stretches are [`EdgeGap::local`].
pub const STRIP_SHARE: f64 = 0.5;

/// Close stretches one edge may report; past them the edge is sized as a strip by its
/// smallest gap (a hostile drawing keeps the old rule).
const MAX_LOCAL: usize = 4096;

/// How close an edge comes to the edges it shares no vertex with (module doc).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EdgeGap {
    /// The gap along most of the edge ([`STRIP_SHARE`] of its length or more lies within
    /// it): a strip's width, the distance across a slot. The whole edge is sized by it.
    pub strip: Option<f64>,
    /// Stretches `(t0, t1, gap)` (parameters of the edge's curve) where the edge comes
    /// closer than that over less of its length (a pad beside another pad, a hole near an
    /// outline at one place), and where a strip narrows to under half its width: sized
    /// there alone (refinement points).
    pub local: Vec<(f64, f64, f64)>,
}

/// For every edge of `model`, how close it comes (below `limit`, and below the edge's own
/// length, beyond which its length asks for more) to the edges that share no vertex with
/// it: along most of it ([`EdgeGap::strip`]) and at stretches ([`EdgeGap::local`]).
///
/// Search by levels of cell side `c = FINE × size × 4^L`: at each level the chords are cut
/// into pieces at most `c` long and bucketed by midpoint in a grid of cell `c`; a piece of
/// an edge not yet resolved looks at the 5 × 5 cells around its own, which hold every
/// piece within `c` of it, so its distance is exact when it is at most `c`. At the first
/// level where an edge has pieces within `c`: when they make up [`STRIP_SHARE`] of its
/// length or more, the edge is a strip — its gap is the length-weighted median of their
/// distances, the pieces under half of it are local stretches — and it is resolved; else
/// its close pieces are local stretches, the places within `c` of them are left out of the
/// coarser levels, and the rest of the edge goes on (a second stretch, or a strip, further
/// out). An edge is resolved, too, when `c` passes what it asks for. Crowded places resolve
/// at fine levels, empty ones at coarse levels with few pieces, so the cost is about linear
/// in the number of pieces.
pub fn edge_gaps(model: &Model, limit: f64) -> Vec<EdgeGap> {
    let mut gaps = vec![EdgeGap::default(); model.edges.len()];
    let bb = model.bbox();
    let size = bb.size().x.max(bb.size().y);
    if !(limit > 0.0 && size > 0.0 && size.is_finite()) {
        return gaps;
    }
    // (edge, chord ends, their curve parameters)
    let mut chords: Vec<(u32, P2, P2, f64, f64)> = Vec::new();
    let mut want = Vec::with_capacity(model.edges.len());
    for (i, e) in model.edges.iter().enumerate() {
        let c = &model.curves[e.curve.0 as usize];
        let pts = c.flatten(e.t0, e.t1, size * 1e-3);
        // the chords' length stands for the edge's: it only caps the search
        let len: f64 = pts.windows(2).map(|w| w[0].1.dist(w[1].1)).sum();
        want.push(limit.min(len));
        chords.extend(
            pts.windows(2)
                .map(|w| (i as u32, w[0].1, w[1].1, w[0].0, w[1].0)),
        );
    }
    let meets = |x: u32, y: u32| {
        let (p, q) = (&model.edges[x as usize], &model.edges[y as usize]);
        x == y || p.start == q.start || p.start == q.end || p.end == q.start || p.end == q.end
    };
    let mut open: Vec<bool> = vec![true; model.edges.len()];
    // places already sized as local stretches: (edge, point, radius); the radius is the
    // level's cell, so at any coarser level a piece a place concerns has its midpoint in
    // the place's cell or one of the eight around it
    let mut masked: Vec<(u32, P2, f64)> = Vec::new();
    let mut c = size * FINE;
    while open.iter().any(|&o| o) {
        let mut pieces: Vec<(u32, P2, P2)> = Vec::new();
        // the curve parameters of each piece's ends (linear along its chord)
        let mut params: Vec<(f64, f64)> = Vec::new();
        for &(e, a, b, ta, tb) in &chords {
            let n = (a.dist(b) / c).ceil().max(1.0);
            if !(n.is_finite() && pieces.len() + (n as usize) <= MAX_PIECES) {
                return gaps;
            }
            let n = n as usize;
            for k in 0..n {
                let (s, t) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                pieces.push((e, a.lerp(b, s), a.lerp(b, t)));
                params.push((ta + (tb - ta) * s, ta + (tb - ta) * t));
            }
        }
        let grid = PieceGrid::new(&pieces, bb.min, bb.max, c);
        // the distance of every piece of an open edge outside its masked places (within
        // `c`: exact; beyond: more than `c`)
        let mut mask_grid: FastMap<(u32, i64, i64), Vec<u32>> = FastMap::default();
        for (k, &(e, m, _)) in masked.iter().enumerate() {
            let (gx, gy) = cell_of(m, bb.min, c);
            mask_grid.entry((e, gx, gy)).or_default().push(k as u32);
        }
        let is_masked = |e: u32, a: P2, b: P2| {
            let (gx, gy) = cell_of(a.lerp(b, 0.5), bb.min, c);
            (gx - 1..=gx + 1).any(|x| {
                (gy - 1..=gy + 1).any(|y| {
                    mask_grid.get(&(e, x, y)).is_some_and(|v| {
                        v.iter().any(|&k| {
                            let (_, m, r) = masked[k as usize];
                            point_seg2(m, a, b) <= r * r
                        })
                    })
                })
            })
        };
        // (pieces searched in parallel: a minimum does not depend on the order)
        let found: Vec<Option<f64>> = pieces
            .par_iter()
            .map(|&(e, a, b)| {
                if !open[e as usize] || is_masked(e, a, b) {
                    return None;
                }
                let (gx, gy) = cell_of(a.lerp(b, 0.5), bb.min, c);
                let mut m2 = f64::INFINITY;
                for y in gy - 2..=gy + 2 {
                    for &k in grid.row(y, gx - 2, gx + 2) {
                        let (f, p, q) = pieces[k as usize];
                        if !meets(e, f) {
                            m2 = m2.min(seg_seg2(a, b, p, q));
                        }
                    }
                }
                Some(m2.sqrt())
            })
            .collect();
        let searched: Vec<bool> = found.iter().map(|d| d.is_some()).collect();
        let dist: Vec<f64> = found.iter().map(|d| d.unwrap_or(f64::INFINITY)).collect();
        drop(found);
        let mut best = vec![f64::INFINITY; model.edges.len()];
        for (&(e, _, _), &d) in pieces.iter().zip(&dist) {
            best[e as usize] = best[e as usize].min(d);
        }
        // per open edge with pieces within `c`: its pieces' (distance, length), in order
        let mut of_edge: FastMap<u32, Vec<usize>> = FastMap::default();
        for (pk, &(e, _, _)) in pieces.iter().enumerate() {
            if open[e as usize] && best[e as usize] <= c {
                of_edge.entry(e).or_default().push(pk);
            }
        }
        let mut resolved: Vec<u32> = of_edge.keys().copied().collect();
        resolved.sort_unstable();
        for e in resolved {
            let ks = &of_edge[&e];
            let ei = e as usize;
            let len_of = |k: usize| pieces[k].1.dist(pieces[k].2);
            let counted: Vec<usize> = ks.iter().copied().filter(|&k| searched[k]).collect();
            let total: f64 = counted.iter().map(|&k| len_of(k)).sum();
            let mut close: Vec<usize> = counted.iter().copied().filter(|&k| dist[k] <= c).collect();
            let close_len: f64 = close.iter().map(|&k| len_of(k)).sum();
            let strip =
                close_len >= STRIP_SHARE * total || gaps[ei].local.len() + close.len() > MAX_LOCAL;
            if strip {
                // the length-weighted median distance of the close pieces
                close.sort_by(|&x, &y| dist[x].total_cmp(&dist[y]).then(x.cmp(&y)));
                let mut acc = 0.0;
                let mut g = dist[close[0]];
                for &k in &close {
                    acc += len_of(k);
                    g = dist[k];
                    if acc >= 0.5 * close_len {
                        break;
                    }
                }
                if gaps[ei].local.len() + close.len() > MAX_LOCAL {
                    g = best[ei];
                }
                if g < want[ei] {
                    gaps[ei].strip = Some(g);
                    for &k in &close {
                        if dist[k] < 0.5 * g && gaps[ei].local.len() < MAX_LOCAL {
                            gaps[ei].local.push((params[k].0, params[k].1, dist[k]));
                        }
                    }
                }
                open[ei] = false;
            } else {
                close.sort_unstable();
                for &k in &close {
                    if dist[k] < want[ei] {
                        gaps[ei].local.push((params[k].0, params[k].1, dist[k]));
                    }
                    masked.push((e, pieces[k].1.lerp(pieces[k].2, 0.5), c));
                }
            }
        }
        for e in 0..model.edges.len() {
            if open[e] && c >= want[e] {
                open[e] = false;
            }
        }
        c *= 4.0;
    }
    gaps
}

/// Pieces bucketed by the grid cell of their midpoints, cells of side `c` over the model's
/// box, stored row by row (compressed rows: one contiguous run of pieces for a run of cells
/// in a row).
struct PieceGrid {
    /// Cells across and up.
    nx: i64,
    ny: i64,
    /// Start of each cell's pieces in `items`, row-major, one past the end last.
    start: Vec<u32>,
    /// Piece indices, by cell.
    items: Vec<u32>,
}

impl PieceGrid {
    fn new(pieces: &[(u32, P2, P2)], min: P2, max: P2, c: f64) -> PieceGrid {
        let (cx, cy) = cell_of(max, min, c);
        let (nx, ny) = (cx.max(0) + 1, cy.max(0) + 1);
        let index = |p: P2| {
            let (gx, gy) = cell_of(p, min, c);
            (gy.clamp(0, ny - 1) * nx + gx.clamp(0, nx - 1)) as usize
        };
        let mut start = vec![0u32; (nx * ny) as usize + 1];
        let cells: Vec<usize> = pieces
            .iter()
            .map(|&(_, a, b)| index(a.lerp(b, 0.5)))
            .collect();
        for &k in &cells {
            start[k + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; pieces.len()];
        for (i, &k) in cells.iter().enumerate() {
            items[fill[k] as usize] = i as u32;
            fill[k] += 1;
        }
        PieceGrid {
            nx,
            ny,
            start,
            items,
        }
    }

    /// The pieces of cells `x0..=x1` of row `y` (clipped to the grid).
    fn row(&self, y: i64, x0: i64, x1: i64) -> &[u32] {
        let (x0, x1) = (x0.max(0), x1.min(self.nx - 1));
        if y < 0 || y >= self.ny || x0 > x1 {
            return &[];
        }
        let s = self.start[(y * self.nx + x0) as usize] as usize;
        let e = self.start[(y * self.nx + x1 + 1) as usize] as usize;
        &self.items[s..e]
    }
}

/// The grid cell of `p` for cells of side `c` from `origin`.
fn cell_of(p: P2, origin: P2, c: f64) -> (i64, i64) {
    (
        ((p.x - origin.x) / c).floor() as i64,
        ((p.y - origin.y) / c).floor() as i64,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelBuilder;

    #[test]
    fn piece_grid_rows_hold_the_pieces_whose_midpoints_are_in_their_cells() {
        let (min, max, c) = (P2::new(-1.0, 2.0), P2::new(9.0, 7.0), 0.7);
        let mut pieces = Vec::new();
        let mut rnd = crate::testutil::uniform(7);
        for i in 0..500u32 {
            // midpoints in the box, as the chords of the model's curves have them
            let m = P2::new(min.x + rnd() * 10.0, min.y + rnd() * 5.0);
            let d = P2::new(rnd() * 0.5 - 0.25, rnd() * 0.5 - 0.25);
            pieces.push((i, m - d, m + d));
        }
        let grid = PieceGrid::new(&pieces, min, max, c);
        for y in -2..10 {
            for (x0, x1) in [(-3, 1), (0, 4), (5, 20), (3, 2), (14, 16)] {
                let mut got: Vec<u32> = grid.row(y, x0, x1).to_vec();
                got.sort_unstable();
                let want: Vec<u32> = (0..pieces.len() as u32)
                    .filter(|&k| {
                        let (_, a, b) = pieces[k as usize];
                        let (gx, gy) = cell_of(a.lerp(b, 0.5), min, c);
                        gy == y && gx >= x0 && gx <= x1
                    })
                    .collect();
                assert_eq!(got, want, "row {y}, cells {x0}..={x1}");
            }
        }
        // a midpoint a rounding outside the box counts in the border cell
        let stray = vec![(0, P2::new(min.x - 1e-12, 3.0), P2::new(min.x - 1e-12, 3.0))];
        let grid = PieceGrid::new(&stray, min, max, c);
        assert_eq!(grid.row(1, 0, 0), &[0]);
        assert!(grid.row(1, -1, -1).is_empty());
    }

    /// A 10 × 0.2 strip, and a 4 × 4 square well away from it.
    fn strip_and_square() -> Model {
        let mut b = ModelBuilder::new();
        for (x0, y0, w, h) in [(0.0, 0.0, 10.0, 0.2), (0.0, 6.0, 4.0, 4.0)] {
            let (outer, _) = b.polygon(&[
                P2::new(x0, y0),
                P2::new(x0 + w, y0),
                P2::new(x0 + w, y0 + h),
                P2::new(x0, y0 + h),
            ]);
            b.face(outer, vec![]);
        }
        b.build().unwrap()
    }

    #[test]
    fn a_thin_strip_has_its_width_as_gap_and_a_square_none() {
        let m = strip_and_square();
        let gaps: Vec<Option<f64>> = edge_gaps(&m, 1.0).into_iter().map(|g| g.strip).collect();
        let long: Vec<Option<f64>> = m
            .edges
            .iter()
            .zip(&gaps)
            .filter(|(e, _)| {
                let c = &m.curves[e.curve.0 as usize];
                c.length(e.t0, e.t1) > 5.0
            })
            .map(|(_, g)| *g)
            .collect();
        assert_eq!(long.len(), 2);
        for g in long {
            assert!((g.unwrap() - 0.2).abs() < 1e-12, "{g:?}");
        }
        // the short ends of the strip meet both long sides; the square is far from all
        let square_gaps = gaps.iter().filter(|g| g.is_none()).count();
        assert!(square_gaps >= 4, "{gaps:?}");
    }

    #[test]
    fn automatic_sizes_resolve_the_strip_and_leave_the_square_coarse() {
        let mut m = strip_and_square();
        crate::pipeline::apply_auto_sizes(&mut m);
        for e in &m.edges {
            let len = m.curves[e.curve.0 as usize].length(e.t0, e.t1);
            let Some(crate::model::Mcp::Depth(d)) = e.attrs.mcp else {
                panic!("no depth");
            };
            if len > 5.0 {
                // the strip's long sides: cells of at most its width, 10 / 2^6 < 0.2 <
                // 10 / 2^5 (one to two cells across)
                assert_eq!(d, 6, "long side");
            } else if len > 1.0 {
                // the square's sides: their length asks for less than the faces' depth 4
                assert_eq!(d, 4, "square side");
            }
        }
    }

    /// A 10 × 10 square with a hole of radius 1 whose centre is 1.05 from the bottom side:
    /// a neck 0.05 wide at one place.
    fn hole_near_a_side() -> Model {
        let mut b = ModelBuilder::new();
        let (outer, _) = b.polygon(&[
            P2::new(0.0, 0.0),
            P2::new(10.0, 0.0),
            P2::new(10.0, 10.0),
            P2::new(0.0, 10.0),
        ]);
        let hole = b.circle(P2::new(5.0, 1.05), 1.0);
        b.face(outer, vec![hole]);
        b.build().unwrap()
    }

    #[test]
    fn a_neck_is_a_local_gap_not_a_strip() {
        let m = hole_near_a_side();
        let gaps = edge_gaps(&m, 2.5);
        let circle = m
            .edges
            .iter()
            .position(|e| matches!(m.curves[e.curve.0 as usize], qdconvert_geom::Curve::Arc(_)))
            .unwrap();
        let bottom = m
            .edges
            .iter()
            .position(|e| {
                let c = &m.curves[e.curve.0 as usize];
                let (a, b) = (c.eval(e.t0), c.eval(e.t1));
                a.y == 0.0 && b.y == 0.0
            })
            .unwrap();
        for e in [circle, bottom] {
            let g = &gaps[e];
            // the edge as a whole is not sized by the neck (further out, the circle and
            // the side are about 2 apart: a strip that wide asks for less than the faces)
            assert!(g.strip.is_none_or(|s| s > 1.0), "edge {e}: {g:?}");
            assert!(!g.local.is_empty(), "edge {e}: {g:?}");
            let nearest = g.local.iter().map(|l| l.2).fold(f64::INFINITY, f64::min);
            assert!((nearest - 0.05).abs() < 1e-3, "edge {e}: {g:?}");
            // the stretches lie at the neck, below the hole's centre, on the curve
            let curve = &m.curves[m.edges[e].curve.0 as usize];
            for &(t0, t1, _) in &g.local {
                for p in [curve.eval(t0), curve.eval(t1)] {
                    assert!((p.x - 5.0).abs() < 1.0 && p.y < 0.7, "{g:?}");
                }
            }
        }
        // the other sides are far from everything
        for (e, g) in gaps.iter().enumerate() {
            if e != circle && e != bottom {
                assert_eq!(g, &EdgeGap::default(), "edge {e}");
            }
        }
    }

    #[test]
    fn automatic_sizes_refine_a_neck_locally() {
        let mut m = hole_near_a_side();
        crate::pipeline::apply_auto_sizes(&mut m);
        let root = crate::pipeline::root_side(&m);
        // the neck asks for cells of at most its width, at points along both sides of it;
        // the circle's own depth stays the one its curvature asks for
        let deep: Vec<&crate::model::RefinePoint> = m
            .refine_points
            .iter()
            .filter(|r| {
                matches!(r.mcp, crate::model::Mcp::Depth(d) if root / f64::from(1u32 << d) <= 0.05)
            })
            .collect();
        assert!(!deep.is_empty());
        assert!(
            deep.iter()
                .all(|r| (r.at.x - 5.0).abs() < 1.0 && r.at.y < 0.5),
            "{deep:?}"
        );
        let e = m
            .edges
            .iter()
            .find(|e| matches!(m.curves[e.curve.0 as usize], qdconvert_geom::Curve::Arc(_)))
            .unwrap();
        let Some(crate::model::Mcp::Depth(d)) = e.attrs.mcp else {
            panic!("no depth");
        };
        let arc_depth =
            crate::model::Mcp::Length(CURVE_CELL_TURN).depth(root, crate::pipeline::AUTO_MAX_DEPTH);
        assert_eq!(d, arc_depth.max(crate::pipeline::AUTO_FACE_DEPTH));
    }

    #[test]
    fn segment_distance() {
        let d = seg_seg(
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(0.5, 0.3),
            P2::new(0.5, 2.0),
        );
        assert!((d - 0.3).abs() < 1e-15);
        let x = seg_seg(
            P2::new(0.0, 0.0),
            P2::new(1.0, 1.0),
            P2::new(0.0, 1.0),
            P2::new(1.0, 0.0),
        );
        assert_eq!(x, 0.0);
    }
}
