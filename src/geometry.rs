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
/// positive. Exact (every decision is an orientation sign). From six sides on they are
/// swept in `x`, so only pairs whose boxes meet are tested: a cell's perimeter split many
/// times along its sides (area refinement) is tested in `O(n log n)` plus its close pairs,
/// not `O(n²)`.
///
/// Sides are tested for meeting on the polygon without its straight vertices
/// ([`without_straight_vertices`]): the runs of collinear sides along a cell side split
/// many times are one side each there, and the sides meet there exactly when they meet
/// here (a straight run is the same point set, and two sides of one run that are not
/// consecutive never meet).
pub fn is_simple_ccw(poly: &[P2]) -> bool {
    // (the sweep's sorting costs more than it saves below six sides: 168 against 73 ns at
    // four, 370 against 652 ns at eight, 4.2 against 54 µs at 64)
    let meet = |poly: &[P2]| {
        if poly.len() < 6 {
            sides_meet_all_pairs(poly)
        } else {
            sides_meet_swept(poly)
        }
    };
    if poly.len() < 3 || folds_or_repeats(poly) {
        return false;
    }
    let meets = match without_straight_vertices(poly) {
        Some(fewer) if fewer.len() >= 3 => meet(&fewer),
        _ => meet(poly),
    };
    !meets && polygon_area2(poly) > 0.0
}

/// The closed polygon without its straight vertices, those lying strictly between their
/// two neighbours on the segment joining them (exact orientation); `None` when it has
/// none. The polygon is the same point set, traversed the same way, so a point is inside
/// it by [`point_in_polygon`] exactly when it is inside the original.
pub fn without_straight_vertices(poly: &[P2]) -> Option<Vec<P2>> {
    let n = poly.len();
    let straight = |i: usize| {
        let (a, b, c) = (poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]);
        // strictly between: the two differences point the same way (their signs are exact)
        (b - a).dot(c - b) > 0.0 && crate::predicates::orient(a, b, c) == 0.0
    };
    if n < 4 {
        return None;
    }
    // gathered once the first straight vertex is met, each vertex tested once
    let mut fewer: Option<Vec<P2>> = None;
    for i in 0..n {
        match (&mut fewer, straight(i)) {
            (None, true) => fewer = Some(poly[..i].to_vec()),
            (Some(f), false) => f.push(poly[i]),
            _ => {}
        }
    }
    fewer
}

/// True when a vertex of the closed polygon repeats the one before it, or a side runs
/// back along the one before it.
fn folds_or_repeats(poly: &[P2]) -> bool {
    let n = poly.len();
    (0..n).any(|i| {
        let (a, b, c) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
        // a fold: b→c runs back along a→b
        a == b || (crate::predicates::orient(a, b, c) == 0.0 && (b - a).dot(c - b) < 0.0)
    })
}

/// True when sides `ab` and `cd` (not consecutive in their polygon) cross, touch or share
/// an end.
fn sides_meet(a: P2, b: P2, c: P2, d: P2) -> bool {
    crate::predicates::segments_conflict(a, b, c, d) || a == c || a == d || b == c || b == d
}

/// True when two sides of the closed polygon that are not consecutive meet
/// ([`sides_meet`]), every pair tested.
fn sides_meet_all_pairs(poly: &[P2]) -> bool {
    let n = poly.len();
    (0..n).any(|i| {
        (i + 2..n).any(|j| {
            let consecutive = i == 0 && j == n - 1; // through vertex 0
            !consecutive && sides_meet(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n])
        })
    })
}

/// [`sides_meet_all_pairs`], found by sweeping the sides in `x`: only the pairs whose boxes meet
/// are tested.
fn sides_meet_swept(poly: &[P2]) -> bool {
    let n = poly.len();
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
            let apart = c.y.max(d.y) < lo_y || c.y.min(d.y) > hi_y;
            let consecutive = (i + 1) % n == j || (j + 1) % n == i;
            if !apart && !consecutive && sides_meet(a, b, c, d) {
                return true;
            }
        }
    }
    false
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

    #[test]
    fn the_sweep_decides_as_every_pair() {
        // polygons on a small grid (collinear sides, shared points, touching sides, folds)
        // and cell perimeters split along their sides with a corner moved
        let mut u = crate::testutil::uniform(11);
        let mut simple = 0;
        for round in 0..60_000 {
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
                // one or two vertices moved anywhere, or onto another vertex or side
                for _ in 0..1 + (round / 2) % 2 {
                    let i = (u() * v.len() as f64) as usize;
                    v[i] = match (u() * 3.0) as usize {
                        0 => P2::new(u() * 1.2 - 0.1, u() * 1.2 - 0.1),
                        1 => v[(u() * v.len() as f64) as usize],
                        _ => P2::new((u() * 3.0).floor() * 0.5, u()),
                    };
                }
                v
            };
            if let Some(fewer) = without_straight_vertices(&poly) {
                for _ in 0..8 {
                    let p = P2::new(
                        (u() * 8.0).floor() / 4.0 - 0.25,
                        (u() * 8.0).floor() / 4.0 - 0.25,
                    );
                    assert_eq!(
                        point_in_polygon(p, &fewer),
                        point_in_polygon(p, &poly),
                        "{p:?} in {poly:?}"
                    );
                }
            }
            assert_eq!(
                sides_meet_swept(&poly),
                sides_meet_all_pairs(&poly),
                "{poly:?}"
            );
            let want = !folds_or_repeats(&poly)
                && !sides_meet_all_pairs(&poly)
                && polygon_area2(&poly) > 0.0;
            assert_eq!(is_simple_ccw(&poly), want, "{poly:?}");
            simple += usize::from(want);
        }
        assert!(simple > 6000, "{simple} simple polygons");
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
