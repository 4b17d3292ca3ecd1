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
/// positive. Exact (every decision is an orientation sign).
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
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue; // consecutive through vertex 0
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
