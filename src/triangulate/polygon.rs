//! Delaunay triangulations of the small polygons a leaf's chords cut it into (thesis
//! §2.1.2.1: each region of a boundary cell is triangulated on its own).
//!
//! * [`convex_delaunay`]: a convex region (the usual case) by the recursive choice of the
//!   apex that sees the base under the largest angle.
//! * [`polygon_cdt`]: a region that merging made concave (a warped lattice node pulled a
//!   corner inward): the same recursion, with the apex taken among the vertices that form
//!   a triangle inside the polygon (both new sides are diagonals). That apex is the one of
//!   the constrained Delaunay triangulation of the polygon (Lee and Lin 1986; Chew 1989):
//!   the vertex seeing the base under the largest angle among those visible from it forms a
//!   valid triangle, so the largest angle among valid apexes is that vertex. The result is
//!   the constrained Delaunay triangulation a general solver gives the cell with its sides
//!   as constraints, without building one. The diagonal test (`O(n)`) is asked only of
//!   the best apex not yet refused, so a sub-polygon costs `O(n)` in-circle tests and one
//!   diagonal test in the usual case, `O(n³)` at worst for `n` vertices: for the few
//!   vertices a cell side holds.
//!
//! Both use exact predicates; ties between cocircular apexes go to the first vertex in
//! counter-clockwise order, so the result depends only on the polygon.

use crate::predicates::{incircle, orient, segments_conflict};
use qdconvert_geom::P2;

/// Most vertices [`polygon_cdt`] takes (beyond, the caller uses a general triangulator).
pub(crate) const MAX_POLYGON: usize = 48;

/// True when the polygon `poly` (indices into `pts`, counter-clockwise) turns left or goes
/// straight at every vertex (exact). Cells around a merged lattice node may be concave.
pub(crate) fn is_convex(poly: &[u32], pts: &[P2]) -> bool {
    let m = poly.len();
    (0..m).all(|k| {
        let (a, b, c) = (
            pts[poly[k] as usize],
            pts[poly[(k + 1) % m] as usize],
            pts[poly[(k + 2) % m] as usize],
        );
        orient(a, b, c) >= 0.0
    })
}

/// Delaunay triangulation of a convex polygon whose vertices (counter-clockwise, consecutive
/// ones possibly collinear) are `poly` (indices into `pts`); appends counter-clockwise
/// triangles of indices to `out`. Returns false (and leaves `out` as it was) for a
/// degenerate polygon.
pub(crate) fn convex_delaunay(poly: &[u32], pts: &[P2], out: &mut Vec<[u32; 3]>) -> bool {
    // in a convex polygon every vertex left of a base forms a triangle inside it
    apex_recursion(poly, pts, out, |_, _| true)
}

/// Constrained Delaunay triangulation of a simple polygon (`poly`: indices into `pts`,
/// counter-clockwise, consecutive vertices possibly collinear; the caller checks that it
/// is simple): appends `poly.len() − 2` counter-clockwise triangles of indices to `out`
/// and returns true, or leaves `out` as it was and returns false (a degenerate polygon, or
/// more than [`MAX_POLYGON`] vertices).
pub(crate) fn polygon_cdt(poly: &[u32], pts: &[P2], out: &mut Vec<[u32; 3]>) -> bool {
    if !(3..=MAX_POLYGON).contains(&poly.len()) {
        return false;
    }
    // the apex must make both new sides diagonals of the sub-polygon
    apex_recursion(poly, pts, out, |sub, k| {
        let last = sub.len() - 1;
        (k == 1 || diagonal(sub, pts, 0, k)) && (k + 1 == last || diagonal(sub, pts, k, last))
    })
}

/// The recursion both triangulations share: the sub-polygon `poly[lo..=hi]`, closed by its
/// base `poly[hi] → poly[lo]`, gets the triangle on its base whose apex sees the base under
/// the largest angle (exact in-circle test, ties to the first vertex counter-clockwise)
/// among the vertices left of the base that `valid(sub, k)` accepts (`k`: the apex's place
/// in `sub`; asked only of the best vertex not yet refused, so a costly test runs about
/// once a triangle), and the two sub-polygons beside the triangle go on. On a sub-polygon
/// without such an apex, `out` is left as it was and the result is false.
fn apex_recursion(
    poly: &[u32],
    pts: &[P2],
    out: &mut Vec<[u32; 3]>,
    valid: impl Fn(&[u32], usize) -> bool,
) -> bool {
    let start = out.len();
    let mut stack: Vec<(usize, usize)> = vec![(0, poly.len().saturating_sub(1))];
    let mut left_out: Vec<bool> = Vec::new();
    while let Some((lo, hi)) = stack.pop() {
        if hi < lo + 2 {
            continue;
        }
        let sub = &poly[lo..=hi];
        let (a, b) = (pts[poly[hi] as usize], pts[poly[lo] as usize]);
        // the first vertex seeing the base under the largest angle among those left of it,
        // then tested with `valid`; one that fails is left out and the search repeated. The
        // angles are a total preorder (exact in-circle test), so the first valid vertex met
        // this way is the first valid vertex of the largest angle: the apex of testing
        // every vertex's validity, for one test in the usual case (`left_out` is sized at
        // the first refusal: a convex polygon has none)
        left_out.clear();
        let k = loop {
            let mut best: Option<usize> = None;
            for k in 1..sub.len() - 1 {
                let v = pts[sub[k] as usize];
                if left_out.get(k) == Some(&true) || orient(a, b, v) <= 0.0 {
                    continue;
                }
                match best {
                    None => best = Some(k),
                    Some(bk) => {
                        if incircle(a, b, pts[sub[bk] as usize], v) > 0.0 {
                            best = Some(k);
                        }
                    }
                }
            }
            let Some(k) = best else {
                out.truncate(start);
                return false;
            };
            if valid(sub, k) {
                break k;
            }
            left_out.resize(sub.len(), false);
            left_out[k] = true;
        };
        out.push([poly[hi], poly[lo], sub[k]]);
        stack.push((lo + k, hi));
        stack.push((lo, lo + k));
    }
    true
}

/// True when the segment between vertices `i` and `j` of the simple counter-clockwise
/// polygon `q` runs inside it: it leaves both ends into the interior and meets no side
/// but at its own ends.
fn diagonal(q: &[u32], pts: &[P2], i: usize, j: usize) -> bool {
    let (x, y) = (pts[q[i] as usize], pts[q[j] as usize]);
    if x == y || !in_cone(q, pts, i, y) || !in_cone(q, pts, j, x) {
        return false;
    }
    let m = q.len();
    (0..m).all(|e| {
        let (u, w) = (pts[q[e] as usize], pts[q[(e + 1) % m] as usize]);
        !segments_conflict(x, y, u, w)
    })
}

/// True when the direction from vertex `i` of the counter-clockwise polygon `q` to `p` lies
/// strictly inside the polygon's angle at that vertex (O'Rourke's `InCone`, exact).
fn in_cone(q: &[u32], pts: &[P2], i: usize, p: P2) -> bool {
    let m = q.len();
    let a = pts[q[i] as usize];
    let prev = pts[q[(i + m - 1) % m] as usize];
    let next = pts[q[(i + 1) % m] as usize];
    if orient(a, next, prev) >= 0.0 {
        // convex or straight: strictly left of both sides
        orient(a, p, prev) > 0.0 && orient(p, a, next) > 0.0
    } else {
        // reflex: anywhere but the outside wedge
        !(orient(a, p, next) >= 0.0 && orient(p, a, prev) >= 0.0)
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use proptest::prelude::*;
    use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

    /// Signed area of triangle `t` (indices into `pts`).
    pub(in crate::triangulate) fn area(t: [u32; 3], pts: &[P2]) -> f64 {
        let [a, b, c] = t.map(|i| pts[i as usize]);
        0.5 * (b - a).cross(c - a)
    }

    #[test]
    fn convex_polygon_with_collinear_sides() {
        // a square with extra nodes on its sides: n nodes, n − 2 triangles, all positive,
        // areas summing to the square's
        let pts = vec![
            P2::new(0.0, 0.0),
            P2::new(0.3, 0.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, 0.5),
            P2::new(1.0, 0.75),
            P2::new(1.0, 1.0),
            P2::new(0.0, 1.0),
            P2::new(0.0, 0.2),
        ];
        let poly: Vec<u32> = (0..pts.len() as u32).collect();
        let mut out = Vec::new();
        assert!(convex_delaunay(&poly, &pts, &mut out));
        assert_eq!(out.len(), pts.len() - 2);
        let total: f64 = out.iter().map(|&t| area(t, &pts)).sum();
        assert!(out.iter().all(|&t| area(t, &pts) > 0.0));
        assert!((total - 1.0).abs() < 1e-15);
        // Delaunay: no vertex strictly inside any triangle's circumcircle
        for t in &out {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            for p in &pts {
                assert!(incircle(a, b, c, *p) <= 0.0);
            }
        }
        // the polygon path agrees on a convex polygon
        let mut out2 = Vec::new();
        assert!(polygon_cdt(&poly, &pts, &mut out2));
        assert_eq!(sorted(&out), sorted(&out2));
    }

    #[test]
    fn degenerate_polygon_is_refused() {
        let pts = vec![P2::new(0.0, 0.0), P2::new(0.5, 0.0), P2::new(1.0, 0.0)];
        let mut out = Vec::new();
        assert!(!convex_delaunay(&[0, 1, 2], &pts, &mut out));
        assert!(!polygon_cdt(&[0, 1, 2], &pts, &mut out));
        assert!(out.is_empty());
    }

    /// Each triangle as its sorted vertex indices, the list sorted.
    fn sorted(tris: &[[u32; 3]]) -> Vec<[u32; 3]> {
        let mut v: Vec<[u32; 3]> = tris
            .iter()
            .map(|t| {
                let mut t = *t;
                t.sort_unstable();
                t
            })
            .collect();
        v.sort_unstable();
        v
    }

    /// The constrained Delaunay triangulation of the polygon by `spade`, its sides as
    /// constraints, the triangles outside dropped (those with a vertex triple in clockwise
    /// polygon order are outside a simple polygon).
    fn spade_cdt(pts: &[P2]) -> Vec<[u32; 3]> {
        let n = pts.len();
        let vs: Vec<Point2<f64>> = pts.iter().map(|p| Point2::new(p.x, p.y)).collect();
        let cons: Vec<[usize; 2]> = (0..n).map(|i| [i, (i + 1) % n]).collect();
        let cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::bulk_load_cdt(vs, cons)
            .expect("a simple polygon");
        let mut out = Vec::new();
        for f in cdt.inner_faces() {
            let [a, b, c] = f.vertices().map(|v| v.fix().index() as u32);
            // inside: the centroid is inside the polygon
            let g = P2::new(
                (pts[a as usize].x + pts[b as usize].x + pts[c as usize].x) / 3.0,
                (pts[a as usize].y + pts[b as usize].y + pts[c as usize].y) / 3.0,
            );
            if crate::geometry::point_in_polygon(g, pts) {
                out.push([a, b, c]);
            }
        }
        out
    }

    /// A star-shaped polygon: `n` vertices at increasing angles, radii from `r`.
    fn star(r: &[f64]) -> Vec<P2> {
        let n = r.len();
        (0..n)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n as f64;
                P2::new(r[k] * t.cos(), r[k] * t.sin())
            })
            .collect()
    }

    #[test]
    fn a_concave_cell_matches_the_general_triangulation() {
        // a unit cell whose upper-right corner a merge pulled inward, with nodes on sides
        let pts = vec![
            P2::new(0.0, 0.0),
            P2::new(0.5, 0.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, 0.6),
            P2::new(0.7, 0.7),
            P2::new(0.6, 1.0),
            P2::new(0.0, 1.0),
            P2::new(0.0, 0.5),
        ];
        assert!(!is_convex(&(0..8).collect::<Vec<u32>>(), &pts));
        let poly: Vec<u32> = (0..pts.len() as u32).collect();
        let mut out = Vec::new();
        assert!(polygon_cdt(&poly, &pts, &mut out));
        assert_eq!(out.len(), 6);
        assert!(out.iter().all(|&t| area(t, &pts) > 0.0));
        assert_eq!(sorted(&out), sorted(&spade_cdt(&pts)));
    }

    proptest! {
        /// Random star-shaped polygons (concave, often with reflex vertices): `n − 2`
        /// counter-clockwise triangles covering the polygon's area, the same triangles as
        /// the general constrained Delaunay triangulation.
        #[test]
        fn star_polygons_match_the_general_triangulation(
            r in proptest::collection::vec(0.2f64..1.0, 4..20),
        ) {
            let pts = star(&r);
            prop_assume!(crate::geometry::is_simple_ccw(&pts));
            let poly: Vec<u32> = (0..pts.len() as u32).collect();
            let mut out = Vec::new();
            prop_assert!(polygon_cdt(&poly, &pts, &mut out));
            prop_assert_eq!(out.len(), pts.len() - 2);
            prop_assert!(out.iter().all(|&t| area(t, &pts) > 0.0));
            let total: f64 = out.iter().map(|&t| area(t, &pts)).sum();
            let want = 0.5 * crate::geometry::polygon_area2(&pts);
            prop_assert!((total - want).abs() <= 1e-12 * want.abs().max(1.0));
            prop_assert_eq!(sorted(&out), sorted(&spade_cdt(&pts)));
        }
    }
}
