//! Local feature size for the automatic MCP (used when no size option is given).
//!
//! An edge's *gap* is the smallest distance from it to another edge that shares no vertex
//! with it: the width of a thin strip (a stroked frame, a PCB trace, a slot), the distance
//! across a narrow neck, a hole close to an outline. With cells wider than the gap, the
//! strip is crossed by cell sides at arbitrary places and its triangles are slivers; with
//! cells at most half the gap, each side of the strip gets its own cells (thesis §2.1.1.2:
//! the MCP is what the user would otherwise set per edge). Edges that share a vertex are
//! excluded — they meet, and the distance at the meeting point is no feature.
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

/// For every edge of `model`, the smallest distance below `limit` (and below the edge's
/// own length, beyond which its length asks for more) to an edge that shares no vertex
/// with it, or `None` when there is none that close.
///
/// Search by levels of cell side `c = FINE × size × 4^L`: at each level the chords are cut
/// into pieces at most `c` long and bucketed by midpoint in a grid of cell `c`; a piece of
/// an edge not yet resolved looks at the 5 × 5 cells around its own, which hold every
/// piece within `c` of it. An edge is resolved at the first level where it finds a gap of
/// at most `c` (the minimum is then exact, up to the flattening), or when `c` passes what it
/// asks for. Crowded places resolve at fine levels, empty ones at coarse levels with few
/// pieces, so the cost is about linear in the number of pieces.
pub fn edge_gaps(model: &Model, limit: f64) -> Vec<Option<f64>> {
    let mut gaps = vec![None; model.edges.len()];
    let bb = model.bbox();
    let size = bb.size().x.max(bb.size().y);
    if !(limit > 0.0 && size > 0.0 && size.is_finite()) {
        return gaps;
    }
    let mut chords: Vec<(u32, P2, P2)> = Vec::new();
    let mut want = Vec::with_capacity(model.edges.len());
    for (i, e) in model.edges.iter().enumerate() {
        let c = &model.curves[e.curve.0 as usize];
        let pts = c.flatten(e.t0, e.t1, size * 1e-3);
        // the chords' length stands for the edge's: it only caps the search
        let len: f64 = pts.windows(2).map(|w| w[0].1.dist(w[1].1)).sum();
        want.push(limit.min(len));
        chords.extend(pts.windows(2).map(|w| (i as u32, w[0].1, w[1].1)));
    }
    let meets = |x: u32, y: u32| {
        let (p, q) = (&model.edges[x as usize], &model.edges[y as usize]);
        x == y || p.start == q.start || p.start == q.end || p.end == q.start || p.end == q.end
    };
    let mut open: Vec<bool> = vec![true; model.edges.len()];
    let mut c = size * FINE;
    while open.iter().any(|&o| o) {
        let mut pieces: Vec<(u32, P2, P2)> = Vec::new();
        for &(e, a, b) in &chords {
            let n = (a.dist(b) / c).ceil().max(1.0);
            if !(n.is_finite() && pieces.len() + (n as usize) <= MAX_PIECES) {
                return gaps;
            }
            let n = n as usize;
            for k in 0..n {
                let (s, t) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                pieces.push((e, a.lerp(b, s), a.lerp(b, t)));
            }
        }
        let mut grid: FastMap<(i64, i64), Vec<u32>> = FastMap::default();
        for (k, &(_, a, b)) in pieces.iter().enumerate() {
            grid.entry(cell_of(a.lerp(b, 0.5), bb.min, c))
                .or_default()
                .push(k as u32);
        }
        let mut best = vec![f64::INFINITY; model.edges.len()];
        for &(e, a, b) in &pieces {
            if !open[e as usize] {
                continue;
            }
            let (gx, gy) = cell_of(a.lerp(b, 0.5), bb.min, c);
            let mut m2 = best[e as usize] * best[e as usize];
            for x in gx - 2..=gx + 2 {
                for y in gy - 2..=gy + 2 {
                    for &k in grid.get(&(x, y)).map_or(&[][..], |v| v.as_slice()) {
                        let (f, p, q) = pieces[k as usize];
                        if !meets(e, f) {
                            m2 = m2.min(seg_seg2(a, b, p, q));
                        }
                    }
                }
            }
            best[e as usize] = m2.sqrt();
        }
        for e in 0..model.edges.len() {
            if !open[e] {
                continue;
            }
            if best[e] <= c {
                if best[e] < want[e] {
                    gaps[e] = Some(best[e]);
                }
                open[e] = false;
            } else if c >= want[e] {
                open[e] = false;
            }
        }
        c *= 4.0;
    }
    gaps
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
        let gaps = edge_gaps(&m, 1.0);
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
                // the strip's long sides: cells of at most half its width, 10 / 2^7 < 0.1
                assert_eq!(d, 7, "long side");
            } else if len > 1.0 {
                // the square's sides: their length asks for less than the faces' depth 4
                assert_eq!(d, 4, "square side");
            }
        }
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
