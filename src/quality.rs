//! Element quality (thesis §3, eq. 3.1) and its statistics.
//!
//! `Q(T) = 4√3 A / (h1² + h2² + h3²)`: 1 for an equilateral triangle, 0 for a degenerate
//! one. The common triangles of the quadtree templates have Q = √3/2 ≈ 0.8660 (right
//! isosceles), 2√3/5 ≈ 0.6928 (1:2 right) and 4√3/7 ≈ 0.9897 (isosceles, base = height).

use qdconvert_geom::P2;
use serde::{Deserialize, Serialize};

/// Quality of a triangle (eq. 3.1); signed like its area.
pub fn quality(a: P2, b: P2, c: P2) -> f64 {
    let area = 0.5 * (b - a).cross(c - a);
    let h = (b - a).dot(b - a) + (c - b).dot(c - b) + (a - c).dot(a - c);
    if h == 0.0 {
        return 0.0;
    }
    4.0 * 3f64.sqrt() * area / h
}

/// Smallest interior angle of a triangle, degrees.
pub fn min_angle(a: P2, b: P2, c: P2) -> f64 {
    let ang = |p: P2, q: P2, r: P2| {
        let (u, v) = (q - p, r - p);
        u.cross(v).abs().atan2(u.dot(v)).to_degrees()
    };
    ang(a, b, c).min(ang(b, c, a)).min(ang(c, a, b))
}

/// Summary of the quality of a set of triangles.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QualityStats {
    /// Number of triangles.
    pub count: usize,
    /// Smallest Q.
    pub q_min: f64,
    /// Mean Q.
    pub q_mean: f64,
    /// Smallest angle, degrees.
    pub min_angle_deg: f64,
    /// Counts of Q in 20 bins of width 0.05 over [0, 1] (the thesis's histograms).
    pub histogram: Vec<usize>,
}

impl QualityStats {
    /// Statistics of the given triangles.
    pub fn of<I: IntoIterator<Item = (P2, P2, P2)>>(tris: I) -> QualityStats {
        let mut s = QualityStats {
            q_min: f64::INFINITY,
            min_angle_deg: f64::INFINITY,
            histogram: vec![0; 20],
            ..Default::default()
        };
        let mut sum = 0.0;
        for (a, b, c) in tris {
            let q = quality(a, b, c);
            s.count += 1;
            sum += q;
            s.q_min = s.q_min.min(q);
            s.min_angle_deg = s.min_angle_deg.min(min_angle(a, b, c));
            let bin = ((q * 20.0).floor().max(0.0) as usize).min(19);
            s.histogram[bin] += 1;
        }
        if s.count == 0 {
            s.q_min = 0.0;
            s.min_angle_deg = 0.0;
        } else {
            s.q_mean = sum / s.count as f64;
        }
        s
    }
}

/// The quality cut-off q_t guaranteed by merge tolerance m_t under Condition 2.1.1 (eq. 2.4).
pub fn merge_cutoff(mt: f64) -> f64 {
    mt * (1.0 - mt) * 3f64.sqrt() / (2.0 * mt * mt - mt + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn common_triangles() {
        let p = P2::new;
        let r = |x: f64| (x * 1e4).round() / 1e4;
        assert_eq!(r(quality(p(0., 0.), p(1., 0.), p(0., 1.))), 0.8660);
        assert_eq!(r(quality(p(0., 0.), p(1., 0.), p(0., 0.5))), 0.6928);
        assert_eq!(r(quality(p(0., 0.), p(1., 0.), p(0.5, 1.))), 0.9897);
        assert!((quality(p(0., 0.), p(1., 0.), p(0.5, 3f64.sqrt() / 2.)) - 1.0).abs() < 1e-12);
        assert!((min_angle(p(0., 0.), p(1., 0.), p(0., 1.)) - 45.0).abs() < 1e-9);
    }

    #[test]
    fn cutoffs_from_the_thesis() {
        let r = |x: f64| (x * 1e4).round() / 1e4;
        assert_eq!(r(merge_cutoff(0.1)), 0.1694);
        assert_eq!(r(merge_cutoff(0.2)), 0.3149);
        assert_eq!(r(merge_cutoff(0.3)), 0.4133);
    }
}
