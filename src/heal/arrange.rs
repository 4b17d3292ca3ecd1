//! The planar arrangement of the healed edges: a half-edge structure whose face cycles are
//! the bounded faces, each connected component's outer boundary, and the containment of
//! components in faces.
//!
//! ```text
//!        h = 2e: start -> end      h = 2e + 1: end -> start      twin(h) = h ^ 1
//!
//!            \   o3                  next(h) for h arriving at v is the outgoing
//!             \ /                    half-edge just clockwise of twin(h) around v,
//!       o2 ----v---- o0              so every cycle keeps its face on the left:
//!               \                    counter-clockwise cycles bound faces, each
//!                o1                  component has one clockwise outer cycle.
//! ```
//!
//! Outgoing half-edges are sorted around each vertex by tangent angle. Directions closer
//! than 1e-9 rad are ordered exactly: two straight pieces by the orientation predicate on
//! their far points, curved ones by signed curvature (tangent arcs sharing a vertex), and
//! failing that by the orientation of points a little along each. A component's place is the
//! smallest face (by area) of another component whose cycle winds around one of its vertices.

use super::curves::{area2, curvature, sweep_angle, tangent};
use super::index::BoxTree;
use super::work::Dsu;
use crate::predicates::orient;
use qdconvert_geom::{BBox, Curve, P2};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// An edge of the arrangement: `[t0, t1]` of a curve between two vertices.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AEdge<'a> {
    /// The curve.
    pub curve: &'a Curve,
    /// Start parameter.
    pub t0: f64,
    /// End parameter.
    pub t1: f64,
    /// Start vertex.
    pub v0: usize,
    /// End vertex.
    pub v1: usize,
}

/// A face cycle.
#[derive(Clone, Debug)]
pub(crate) struct Cycle {
    /// Half-edges in order.
    pub hes: Vec<usize>,
    /// Signed area (positive counter-clockwise).
    pub area: f64,
    /// Bounding box.
    pub bbox: BBox,
    /// Component.
    pub comp: usize,
    /// True for a bounded face; false for a component's outer cycle.
    pub is_face: bool,
}

/// A connected component.
#[derive(Clone, Debug)]
pub(crate) struct Component {
    /// Its outer cycle.
    pub outer: usize,
    /// The face cycle (of another component) it lies in, `None` for the unbounded face.
    pub parent: Option<usize>,
    /// A vertex of it.
    pub vertex: usize,
}

/// The arrangement.
#[derive(Clone, Debug)]
pub(crate) struct Arrangement {
    /// Cycle of each half-edge.
    pub cycle_of: Vec<usize>,
    /// Cycles.
    pub cycles: Vec<Cycle>,
    /// Components.
    pub comps: Vec<Component>,
    /// Tree over face cycle boxes.
    faces_tree: BoxTree,
    /// Origin for areas.
    origin: P2,
}

/// Start vertex of half-edge `h`.
pub(crate) fn he_origin(edges: &[AEdge], h: usize) -> usize {
    let e = &edges[h / 2];
    if h % 2 == 0 {
        e.v0
    } else {
        e.v1
    }
}

/// What sorts one outgoing half-edge around its vertex.
struct Out {
    h: usize,
    ang: f64,
    straight: Option<P2>,
    kappa: f64,
    probe: P2,
}

fn out_info(edges: &[AEdge], pos: &[P2], h: usize) -> Out {
    let e = &edges[h / 2];
    let fwd = h % 2 == 0;
    let (t, other) = if fwd { (e.t0, e.t1) } else { (e.t1, e.t0) };
    let here = pos[if fwd { e.v0 } else { e.v1 }];
    let dir = tangent(e.curve, t, fwd).unwrap_or_else(|| {
        let q = e.curve.eval(0.5 * (e.t0 + e.t1)) - here;
        let n = q.norm();
        if n > 0.0 {
            q * (1.0 / n)
        } else {
            P2::new(1.0, 0.0)
        }
    });
    let straight = match e.curve {
        Curve::Line(_) => Some(pos[if fwd { e.v1 } else { e.v0 }]),
        Curve::Polyline(p) => {
            // the far end of the first segment
            let n = p.len();
            if fwd {
                let i = (t.floor() as usize + 1).min(n - 1);
                let far = if (i as f64) < other {
                    p[i]
                } else {
                    e.curve.eval(other)
                };
                Some(if (i as f64) >= other { pos[e.v1] } else { far })
            } else {
                let i = (t.ceil() as usize).saturating_sub(1);
                let far = if (i as f64) > other {
                    p[i]
                } else {
                    e.curve.eval(other)
                };
                Some(if (i as f64) <= other { pos[e.v0] } else { far })
            }
        }
        _ => None,
    };
    let probe = e.curve.eval(t + (other - t) * 1e-3);
    Out {
        h,
        ang: dir.y.atan2(dir.x),
        straight,
        kappa: curvature(e.curve, t, fwd),
        probe,
    }
}

/// True when `b` comes counter-clockwise after `a`, for half-edges leaving `v` in
/// (numerically) the same direction.
fn ccw_after(v: P2, a: &Out, b: &Out) -> bool {
    if let (Some(pa), Some(pb)) = (a.straight, b.straight) {
        let o = orient(v, pa, pb);
        if o != 0.0 {
            return o > 0.0;
        }
        return a.h < b.h;
    }
    let tol = 1e-9 * (a.kappa.abs() + b.kappa.abs());
    if (a.kappa - b.kappa).abs() > tol {
        return b.kappa > a.kappa;
    }
    let o = orient(v, a.probe, b.probe);
    if o != 0.0 {
        return o > 0.0;
    }
    a.h < b.h
}

/// Outgoing half-edges of one vertex in counter-clockwise order.
fn sort_around(v: P2, mut outs: Vec<Out>) -> Vec<usize> {
    const TIE: f64 = 1e-9;
    outs.sort_by(|a, b| a.ang.total_cmp(&b.ang).then(a.h.cmp(&b.h)));
    let n = outs.len();
    if n <= 1 {
        return outs.into_iter().map(|o| o.h).collect();
    }
    // start after the widest angular gap, so no run of ties wraps around
    let mut widest = (0usize, -1.0f64);
    for i in 0..n {
        let next = if i + 1 < n {
            outs[i + 1].ang
        } else {
            outs[0].ang + TAU
        };
        let g = next - outs[i].ang;
        if g > widest.1 {
            widest = (i, g);
        }
    }
    outs.rotate_left((widest.0 + 1) % n);
    // unwrap angles so they increase along the rotated order
    let mut angs: Vec<f64> = outs.iter().map(|o| o.ang).collect();
    for i in 1..n {
        while angs[i] < angs[i - 1] {
            angs[i] += TAU;
        }
    }
    // exact order inside runs of ties (insertion sort: never relies on a total order)
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && angs[j] - angs[j - 1] <= TIE {
            j += 1;
        }
        if j - i > 1 {
            for k in i + 1..j {
                let mut m = k;
                while m > i && ccw_after(v, &outs[m], &outs[m - 1]) {
                    outs.swap(m, m - 1);
                    m -= 1;
                }
            }
        }
        i = j;
    }
    outs.into_iter().map(|o| o.h).collect()
}

/// Winding number of a cycle around `p`.
pub(crate) fn winding(edges: &[AEdge], hes: &[usize], p: P2) -> i64 {
    let mut s = 0.0;
    for &h in hes {
        let e = &edges[h / 2];
        s += if h % 2 == 0 {
            sweep_angle(e.curve, e.t0, e.t1, p)
        } else {
            -sweep_angle(e.curve, e.t0, e.t1, p)
        };
    }
    (s / TAU).round() as i64
}

impl Arrangement {
    /// Builds the arrangement of `edges` over vertex positions `pos`.
    pub(crate) fn new(edges: &[AEdge], pos: &[P2]) -> Arrangement {
        let nh = 2 * edges.len();
        let mut outgoing: Vec<Vec<usize>> = vec![Vec::new(); pos.len()];
        for (i, e) in edges.iter().enumerate() {
            outgoing[e.v0].push(2 * i);
            outgoing[e.v1].push(2 * i + 1);
        }
        // each vertex's ring of outgoing half-edges, vertices in parallel
        let rings: Vec<Vec<usize>> = outgoing
            .into_par_iter()
            .enumerate()
            .map(|(v, outs)| {
                if outs.is_empty() {
                    return outs;
                }
                let infos = outs.iter().map(|&h| out_info(edges, pos, h)).collect();
                sort_around(pos[v], infos)
            })
            .collect();
        let mut rot_pos = vec![0usize; nh];
        for ring in &rings {
            for (k, &h) in ring.iter().enumerate() {
                rot_pos[h] = k;
            }
        }
        let next: Vec<usize> = (0..nh)
            .map(|h| {
                let twin = h ^ 1;
                let v = he_origin(edges, twin);
                let ring = &rings[v];
                let k = rot_pos[twin];
                ring[(k + ring.len() - 1) % ring.len()]
            })
            .collect();
        let origin = BBox::of_points(pos.iter().copied()).center();
        let origin = if origin.is_finite() {
            origin
        } else {
            P2::new(0.0, 0.0)
        };
        // each edge's area term and box, in parallel (the cycles below add them up in
        // their own order)
        let terms: Vec<(f64, BBox)> = edges
            .par_iter()
            .map(|e| {
                (
                    area2(e.curve, e.t0, e.t1, origin),
                    super::curves::piece_bbox(e.curve, e.t0, e.t1),
                )
            })
            .collect();
        // cycles
        let mut cycle_of = vec![usize::MAX; nh];
        let mut cycles: Vec<Cycle> = Vec::new();
        for start in 0..nh {
            if cycle_of[start] != usize::MAX {
                continue;
            }
            let id = cycles.len();
            let mut hes = Vec::new();
            let mut h = start;
            let mut area = 0.0;
            let mut bbox = BBox::EMPTY;
            while cycle_of[h] == usize::MAX {
                cycle_of[h] = id;
                hes.push(h);
                let (a, b) = terms[h / 2];
                area += if h % 2 == 0 { a } else { -a };
                bbox = bbox.union(b);
                h = next[h];
            }
            cycles.push(Cycle {
                hes,
                area: 0.5 * area,
                bbox,
                comp: 0,
                is_face: false,
            });
        }
        // components
        let mut dsu = Dsu::new(pos.len());
        for e in edges {
            dsu.union(e.v0, e.v1);
        }
        let mut comp_of_root: std::collections::BTreeMap<usize, usize> = Default::default();
        let mut comps: Vec<Component> = Vec::new();
        let mut comp_cycles: Vec<Vec<usize>> = Vec::new();
        for (ci, c) in cycles.iter_mut().enumerate() {
            let v = he_origin(edges, c.hes[0]);
            let r = dsu.find(v);
            let k = *comp_of_root.entry(r).or_insert_with(|| {
                comps.push(Component {
                    outer: ci,
                    parent: None,
                    vertex: r,
                });
                comp_cycles.push(Vec::new());
                comps.len() - 1
            });
            c.comp = k;
            comp_cycles[k].push(ci);
        }
        for (k, list) in comp_cycles.iter().enumerate() {
            let mut outer = list[0];
            for &ci in list {
                if cycles[ci].area < cycles[outer].area {
                    outer = ci;
                }
            }
            comps[k].outer = outer;
            for &ci in list {
                cycles[ci].is_face = ci != outer && cycles[ci].area > 0.0;
            }
        }
        let faces_tree = BoxTree::new(
            cycles
                .iter()
                .enumerate()
                .filter(|(_, c)| c.is_face)
                .map(|(i, c)| (c.bbox, i as u32))
                .collect(),
        );
        let mut arr = Arrangement {
            cycle_of,
            cycles,
            comps,
            faces_tree,
            origin,
        };
        for k in 0..arr.comps.len() {
            let p = pos[arr.comps[k].vertex];
            arr.comps[k].parent = arr.locate_excluding(edges, p, Some(k));
        }
        arr
    }

    /// The smallest face cycle winding around `p`, ignoring component `skip`.
    fn locate_excluding(&self, edges: &[AEdge], p: P2, skip: Option<usize>) -> Option<usize> {
        let mut hits = Vec::new();
        self.faces_tree.at(p, &mut hits);
        let mut best: Option<usize> = None;
        for &h in &hits {
            let ci = h as usize;
            let c = &self.cycles[ci];
            if Some(c.comp) == skip {
                continue;
            }
            if best.is_some_and(|b| self.cycles[b].area <= c.area) {
                continue;
            }
            if winding(edges, &c.hes, p) != 0 {
                best = Some(ci);
            }
        }
        best
    }

    /// The face cycle a point (not on any edge) lies in, `None` for the unbounded face.
    pub(crate) fn locate(&self, edges: &[AEdge], p: P2) -> Option<usize> {
        self.locate_excluding(edges, p, None)
    }

    /// The face a half-edge has on its left: its own cycle when that bounds a face, else the
    /// face its component lies in.
    pub(crate) fn face_of(&self, h: usize) -> Option<usize> {
        let c = self.cycle_of[h];
        if self.cycles[c].is_face {
            Some(c)
        } else {
            self.comps[self.cycles[c].comp].parent
        }
    }

    /// Signed area of a sequence of half-edges (a closed walk).
    pub(crate) fn walk_area(&self, edges: &[AEdge], hes: &[usize]) -> f64 {
        let mut a = 0.0;
        for &h in hes {
            let e = &edges[h / 2];
            let x = area2(e.curve, e.t0, e.t1, self.origin);
            a += if h % 2 == 0 { x } else { -x };
        }
        0.5 * a
    }
}

/// Splits a face walk into its closed sub-walks and its spurs: an edge walked both ways in
/// the same cycle (a dangling edge, or a bridge between an outer boundary and an island)
/// is taken out, and the walk falls apart into the loops on either side of it.
pub(crate) fn split_walk(hes: &[usize]) -> (Vec<Vec<usize>>, Vec<usize>) {
    let mut count: std::collections::BTreeMap<usize, usize> = Default::default();
    for &h in hes {
        *count.entry(h / 2).or_default() += 1;
    }
    let mut stack: Vec<Vec<usize>> = vec![Vec::new()];
    let mut open: Vec<usize> = Vec::new();
    let mut loops = Vec::new();
    let mut spurs = Vec::new();
    for &h in hes {
        let e = h / 2;
        if count.get(&e).copied().unwrap_or(0) >= 2 {
            if open.last() == Some(&e) {
                open.pop();
                let w = stack.pop().unwrap_or_default();
                if !w.is_empty() {
                    loops.push(w);
                }
                spurs.push(e);
            } else {
                open.push(e);
                stack.push(Vec::new());
            }
        } else if let Some(top) = stack.last_mut() {
            top.push(h);
        }
    }
    // unbalanced nesting cannot come from a planar walk; keep what is left as it is
    while stack.len() > 1 {
        let w = stack.pop().unwrap_or_default();
        if let Some(top) = stack.last_mut() {
            top.extend(w);
        }
    }
    for e in open {
        spurs.push(e);
    }
    if let Some(w) = stack.pop() {
        if !w.is_empty() {
            loops.push(w);
        }
    }
    spurs.sort_unstable();
    spurs.dedup();
    (loops, spurs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> P2 {
        P2::new(x, y)
    }

    #[test]
    fn square_with_tail_and_island() {
        // square 0-1-2-3, a dangling edge from vertex 0 inward to 4, an island triangle 5-6-7
        let pos = vec![
            p(0., 0.),
            p(4., 0.),
            p(4., 4.),
            p(0., 4.),
            p(1., 1.),
            p(2., 2.),
            p(3., 2.),
            p(2.5, 3.),
        ];
        let pairs = [
            (0, 1),
            (1, 2),
            (2, 3),
            (3, 0),
            (0, 4),
            (5, 6),
            (6, 7),
            (7, 5),
        ];
        let curves: Vec<Curve> = pairs
            .iter()
            .map(|&(a, b)| Curve::line(pos[a], pos[b]))
            .collect();
        let edges: Vec<AEdge> = pairs
            .iter()
            .zip(&curves)
            .map(|(&(a, b), c)| AEdge {
                curve: c,
                t0: 0.0,
                t1: 1.0,
                v0: a,
                v1: b,
            })
            .collect();
        let arr = Arrangement::new(&edges, &pos);
        let faces: Vec<&Cycle> = arr.cycles.iter().filter(|c| c.is_face).collect();
        assert_eq!(faces.len(), 2);
        assert_eq!(arr.comps.len(), 2);
        let big = arr
            .cycles
            .iter()
            .position(|c| c.is_face && (c.area - 16.0).abs() < 1e-9)
            .unwrap();
        // the island component lies in the square's face
        let island = arr.comps.iter().find(|k| k.vertex >= 5).unwrap();
        assert_eq!(island.parent, Some(big));
        // the square's face walk carries the tail both ways
        let (loops, spurs) = split_walk(&arr.cycles[big].hes);
        assert_eq!(loops.len(), 1);
        assert_eq!(spurs, vec![4]);
        assert!((arr.walk_area(&edges, &loops[0]) - 16.0).abs() < 1e-9);
        assert_eq!(
            arr.locate(&edges, p(2.5, 2.3))
                .map(|c| arr.cycles[c].area.round()),
            Some(1.0)
        );
        assert_eq!(arr.locate(&edges, p(9., 9.)), None);
    }

    #[test]
    fn tangent_arcs_sort_by_curvature() {
        // two arcs leave v = (0,0) upwards, tangent to each other: radius 1 and 2, both
        // bending right (centres on +x); the tighter one is clockwise of the wider one.
        let v = p(0., 0.);
        let small = Curve::arc(p(1., 0.), 1.0, std::f64::consts::PI, -1.0);
        let wide = Curve::arc(p(2., 0.), 2.0, std::f64::consts::PI, -0.5);
        let line = Curve::line(v, p(0., 3.));
        let pos = vec![v, small.end(), wide.end(), p(0., 3.)];
        let edges = vec![
            AEdge {
                curve: &small,
                t0: 0.0,
                t1: 1.0,
                v0: 0,
                v1: 1,
            },
            AEdge {
                curve: &wide,
                t0: 0.0,
                t1: 1.0,
                v0: 0,
                v1: 2,
            },
            AEdge {
                curve: &line,
                t0: 0.0,
                t1: 1.0,
                v0: 0,
                v1: 3,
            },
        ];
        let outs = (0..3).map(|e| out_info(&edges, &pos, 2 * e)).collect();
        let ring = sort_around(v, outs);
        // counter-clockwise: small (bends right most), wide, straight line
        let k = |h| ring.iter().position(|&x| x == h).unwrap();
        assert_eq!(ring.len(), 3);
        let after = |a: usize, b: usize| (k(a) + 1) % 3 == k(b);
        assert!(after(0, 2), "{ring:?}");
        assert!(after(2, 4), "{ring:?}");
    }

    #[test]
    fn walk_with_bridge_falls_apart() {
        // outer 0..3 (edges 0..3), bridge edge 4, inner loop edges 5..7: a walk
        let walk = vec![0, 2, 8, 10, 12, 14, 9, 4, 6];
        let (loops, spurs) = split_walk(&walk);
        assert_eq!(spurs, vec![4]);
        assert_eq!(loops, vec![vec![10, 12, 14], vec![0, 2, 4, 6]]);
    }
}
