//! Exact geometric predicates. Every orientation and in-circle decision in the engine goes
//! through this module, which wraps Shewchuk's adaptive-precision predicates (`robust`):
//! the sign of each result is exact for all finite inputs (no overflow occurs for
//! coordinates below about 1e150 in magnitude; the engine works in its root cell's unit
//! frame, far inside that range).

use qdconvert_geom::P2;
use robust::Coord;

fn c(p: P2) -> Coord<f64> {
    Coord { x: p.x, y: p.y }
}

/// Twice the signed area of triangle `abc`; its sign is exact: positive when `c` lies to
/// the left of the directed line `ab` (counter-clockwise), zero when collinear.
pub fn orient(a: P2, b: P2, p: P2) -> f64 {
    robust::orient2d(c(a), c(b), c(p))
}

/// Positive when `d` lies inside the circle through counter-clockwise `a, b, c`, zero on it,
/// negative outside; the sign is exact.
pub fn incircle(a: P2, b: P2, p: P2, d: P2) -> f64 {
    robust::incircle(c(a), c(b), c(p), c(d))
}

/// True when closed segments `ab` and `cd` intersect at a point other than a common end
/// point (proper crossing, T-contact, or collinear overlap).
pub fn segments_conflict(a: P2, b: P2, cc: P2, d: P2) -> bool {
    // closed segments whose closed boxes are apart share no point (exact comparisons; most
    // pairs a leaf's checks test are apart, and need no orientation)
    if a.x.max(b.x) < cc.x.min(d.x)
        || cc.x.max(d.x) < a.x.min(b.x)
        || a.y.max(b.y) < cc.y.min(d.y)
        || cc.y.max(d.y) < a.y.min(b.y)
    {
        return false;
    }
    conflict_by_orientation(a, b, cc, d)
}

/// [`segments_conflict`] from the orientations alone.
fn conflict_by_orientation(a: P2, b: P2, cc: P2, d: P2) -> bool {
    let o1 = orient(a, b, cc);
    let o2 = orient(a, b, d);
    let o3 = orient(cc, d, a);
    let o4 = orient(cc, d, b);
    let shares = |p: P2| p == cc || p == d;
    if o1 != 0.0 && o2 != 0.0 && o3 != 0.0 && o4 != 0.0 {
        return (o1 > 0.0) != (o2 > 0.0) && (o3 > 0.0) != (o4 > 0.0);
    }
    let within = |p: P2, q: P2, r: P2| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    if o1 == 0.0 && o2 == 0.0 {
        // collinear: conflict when they overlap in more than a shared end point
        let overlap_pts = [cc, d]
            .iter()
            .filter(|&&p| within(a, b, p) && !(p == a || p == b))
            .count()
            + [a, b]
                .iter()
                .filter(|&&p| within(cc, d, p) && !shares(p))
                .count();
        if overlap_pts > 0 {
            return true;
        }
        // identical segments
        return (a == cc && b == d) || (a == d && b == cc);
    }
    // touching: an end point of one lies on the other, not at a common end point
    (o1 == 0.0 && within(a, b, cc) && !(cc == a || cc == b))
        || (o2 == 0.0 && within(a, b, d) && !(d == a || d == b))
        || (o3 == 0.0 && within(cc, d, a) && !shares(a))
        || (o4 == 0.0 && within(cc, d, b) && !shares(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_collinearity() {
        let a = P2::new(0.1, 0.1);
        let b = P2::new(0.3, 0.3);
        let p = P2::new(0.7, 0.7);
        assert_eq!(orient(a, b, p), 0.0);
        assert!(orient(a, b, P2::new(0.7, 0.7000000000000001)) > 0.0);
    }

    /// The box test only answers what the orientations would: every pair of segments
    /// between points of a 4 × 4 grid (degenerate ones, shared ends, collinear overlaps and
    /// boxes that touch included).
    #[test]
    fn apart_boxes_answer_as_the_orientations() {
        let pts: Vec<P2> = (0..16)
            .map(|k| P2::new(f64::from(k % 4), f64::from(k / 4)))
            .collect();
        let mut apart = 0;
        for &a in &pts {
            for &b in &pts {
                for &cc in &pts {
                    for &d in &pts {
                        let want = conflict_by_orientation(a, b, cc, d);
                        assert_eq!(
                            segments_conflict(a, b, cc, d),
                            want,
                            "{a:?} {b:?} {cc:?} {d:?}"
                        );
                        apart += usize::from(a.x.max(b.x) < cc.x.min(d.x));
                    }
                }
            }
        }
        assert!(apart > 0, "the grid has segments with apart boxes");
    }

    #[test]
    fn conflicts() {
        let p = P2::new;
        assert!(segments_conflict(
            p(0., 0.),
            p(2., 2.),
            p(0., 2.),
            p(2., 0.)
        ));
        assert!(!segments_conflict(
            p(0., 0.),
            p(1., 0.),
            p(1., 0.),
            p(1., 1.)
        ));
        assert!(
            segments_conflict(p(0., 0.), p(2., 0.), p(1., 0.), p(1., 1.)),
            "T contact"
        );
        assert!(
            segments_conflict(p(0., 0.), p(2., 0.), p(1., 0.), p(3., 0.)),
            "overlap"
        );
        assert!(
            !segments_conflict(p(0., 0.), p(1., 0.), p(1., 0.), p(2., 0.)),
            "collinear chain"
        );
        assert!(incircle(p(0., 0.), p(1., 0.), p(0., 1.), p(0.5, 0.5)) > 0.0);
    }
}
