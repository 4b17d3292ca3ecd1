//! Small planar helpers shared by the engine modules (distances, point in polygon,
//! polygon areas). Orientation decisions go through [`crate::predicates`].

use qdconvert_geom::P2;

/// Distance from `p` to the closed segment `ab`.
pub fn dist_to_segment(p: P2, a: P2, b: P2) -> f64 {
    let ab = b - a;
    let l2 = ab.dot(ab);
    if l2 == 0.0 {
        return p.dist(a);
    }
    let s = ((p - a).dot(ab) / l2).clamp(0.0, 1.0);
    (a + ab * s).dist(p)
}

/// True when `p` is strictly inside the closed polygon `poly` by the non-zero winding rule
/// (points on the boundary count as outside). Exact for the orientation tests.
pub fn point_in_polygon(p: P2, poly: &[P2]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let mut wn = 0i32;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let o = crate::predicates::orient(a, b, p);
        if o == 0.0
            && p.x >= a.x.min(b.x)
            && p.x <= a.x.max(b.x)
            && p.y >= a.y.min(b.y)
            && p.y <= a.y.max(b.y)
        {
            return false;
        }
        if a.y <= p.y {
            if b.y > p.y && o > 0.0 {
                wn += 1;
            }
        } else if b.y <= p.y && o < 0.0 {
            wn -= 1;
        }
    }
    wn != 0
}

/// Signed area of triangle `abc` (positive counter-clockwise).
pub fn tri_area(a: P2, b: P2, c: P2) -> f64 {
    0.5 * (b - a).cross(c - a)
}

/// True when the closed polygon `poly` (at least three vertices, consecutive vertices
/// distinct) is simple and counter-clockwise: no two of its sides meet except consecutive
/// sides at their shared vertex, no side folds back onto the previous one, and its area is
/// positive. Exact (every decision is an orientation sign). The sides are swept in `x`, so
/// only pairs whose boxes meet are tested: a cell's perimeter split many times along its
/// sides (area refinement) is tested in `O(n log n)` plus its close pairs, not `O(n²)`.
pub fn is_simple_ccw(poly: &[P2]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    for i in 0..n {
        let (a, b, c) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
        if a == b {
            return false;
        }
        // a fold: b→c runs back along a→b
        if crate::predicates::orient(a, b, c) == 0.0 && (b - a).dot(c - b) < 0.0 {
            return false;
        }
    }
    let side = |i: usize| (poly[i], poly[(i + 1) % n]);
    // sides by the low end of their x range; a side meets only those starting before its
    // high end
    let mut order: Vec<(f64, f64, usize)> = (0..n)
        .map(|i| {
            let (a, b) = side(i);
            (a.x.min(b.x), a.x.max(b.x), i)
        })
        .collect();
    order.sort_unstable_by(|p, q| p.0.total_cmp(&q.0).then(p.2.cmp(&q.2)));
    for (k, &(_, hi, i)) in order.iter().enumerate() {
        let (a, b) = side(i);
        let (lo_y, hi_y) = (a.y.min(b.y), a.y.max(b.y));
        for &(lo, _, j) in &order[k + 1..] {
            if lo > hi {
                break;
            }
            let (c, d) = side(j);
            if c.y.max(d.y) < lo_y || c.y.min(d.y) > hi_y {
                continue;
            }
            if (i + 1) % n == j || (j + 1) % n == i {
                continue; // consecutive
            }
            if crate::predicates::segments_conflict(a, b, c, d)
                || a == c
                || a == d
                || b == c
                || b == d
            {
                return false;
            }
        }
    }
    polygon_area2(poly) > 0.0
}

/// Twice the signed area of a polygon (positive counter-clockwise).
pub fn polygon_area2(poly: &[P2]) -> f64 {
    let n = poly.len();
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        s += (a.x - poly[0].x) * (b.y - poly[0].y) - (b.x - poly[0].x) * (a.y - poly[0].y);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pip() {
        let sq = [
            P2::new(0., 0.),
            P2::new(1., 0.),
            P2::new(1., 1.),
            P2::new(0., 1.),
        ];
        assert!(point_in_polygon(P2::new(0.5, 0.5), &sq));
        assert!(!point_in_polygon(P2::new(1.5, 0.5), &sq));
        assert!(
            !point_in_polygon(P2::new(1.0, 0.5), &sq),
            "boundary is outside"
        );
        let mut cw = sq;
        cw.reverse();
        assert!(point_in_polygon(P2::new(0.5, 0.5), &cw));
        assert!(
            (dist_to_segment(P2::new(0.5, 1.0), P2::new(0., 0.), P2::new(1., 0.)) - 1.0).abs()
                < 1e-15
        );
    }

    /// [`is_simple_ccw`] testing every pair of sides (its definition).
    fn simple_ccw_all_pairs(poly: &[P2]) -> bool {
        let n = poly.len();
        if n < 3 {
            return false;
        }
        for i in 0..n {
            let (a, b, c) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
            if a == b || (crate::predicates::orient(a, b, c) == 0.0 && (b - a).dot(c - b) < 0.0) {
                return false;
            }
        }
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            for j in i + 2..n {
                if i == 0 && j == n - 1 {
                    continue;
                }
                let (c, d) = (poly[j], poly[(j + 1) % n]);
                if crate::predicates::segments_conflict(a, b, c, d)
                    || a == c
                    || a == d
                    || b == c
                    || b == d
                {
                    return false;
                }
            }
        }
        polygon_area2(poly) > 0.0
    }

    #[test]
    fn the_sweep_decides_as_every_pair() {
        // polygons on a small grid (collinear sides, shared points, touching sides, folds)
        // and cell perimeters split along their sides with a corner moved
        let mut u = crate::testutil::uniform(11);
        let mut simple = 0;
        for round in 0..20_000 {
            let n = 3 + (u() * 9.0) as usize;
            let poly: Vec<P2> = if round % 2 == 0 {
                (0..n)
                    .map(|_| P2::new((u() * 4.0).floor(), (u() * 4.0).floor()))
                    .collect()
            } else {
                let k = 1 + (u() * 6.0) as usize;
                let mut v = Vec::new();
                for s in 0..4 {
                    for t in 0..k {
                        let f = t as f64 / k as f64;
                        v.push(match s {
                            0 => P2::new(f, 0.0),
                            1 => P2::new(1.0, f),
                            2 => P2::new(1.0 - f, 1.0),
                            _ => P2::new(0.0, 1.0 - f),
                        });
                    }
                }
                let i = (u() * v.len() as f64) as usize;
                v[i] = P2::new(u() * 1.2 - 0.1, u() * 1.2 - 0.1);
                v
            };
            let want = simple_ccw_all_pairs(&poly);
            assert_eq!(is_simple_ccw(&poly), want, "{poly:?}");
            simple += usize::from(want);
        }
        assert!(simple > 2000, "{simple} simple polygons");
    }

    #[test]
    fn simple_polygons() {
        let sq = [
            P2::new(0., 0.),
            P2::new(1., 0.),
            P2::new(1., 1.),
            P2::new(0., 1.),
        ];
        assert!(is_simple_ccw(&sq));
        let mut cw = sq;
        cw.reverse();
        assert!(!is_simple_ccw(&cw), "clockwise");
        // a bow tie
        let bow = [sq[0], sq[2], sq[1], sq[3]];
        assert!(!is_simple_ccw(&bow));
        // a reflex vertex is fine, a fold back along a side is not
        let dart = [sq[0], P2::new(1., 0.), P2::new(0.3, 0.3), P2::new(0., 1.)];
        assert!(is_simple_ccw(&dart));
        let fold = [sq[0], P2::new(1., 0.), P2::new(0.5, 0.), P2::new(0.5, 1.)];
        assert!(!is_simple_ccw(&fold));
        // a vertex touching a non-adjacent side
        let touch = [
            P2::new(0., 0.),
            P2::new(2., 0.),
            P2::new(2., 2.),
            P2::new(1., 0.),
            P2::new(0., 2.),
        ];
        assert!(!is_simple_ccw(&touch));
    }
}
