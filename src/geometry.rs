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
}
