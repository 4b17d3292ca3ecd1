//! Element quality (thesis §3, eq. 3.1) and its statistics.
//!
//! `Q(T) = 4√3 A / (h1² + h2² + h3²)`: 1 for an equilateral triangle, 0 for a degenerate
//! one. The common triangles of the quadtree templates have Q = √3/2 ≈ 0.8660 (right
//! isosceles), 2√3/5 ≈ 0.6928 (1:2 right) and 4√3/7 ≈ 0.9897 (isosceles, base = height).

use qdconvert_exporters::Mesh;
use qdconvert_geom::P2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Quality of a triangle (eq. 3.1); signed like its area.
pub fn quality(a: P2, b: P2, c: P2) -> f64 {
    // scaled to unit size first: the products of coordinates beyond 1e154 would overflow
    let k = unit_scale(b - a, c - a);
    let (ab, bc, ac) = ((b - a) * k, (c - b) * k, (c - a) * k);
    let area = 0.5 * ab.cross(ac);
    let h = ab.dot(ab) + bc.dot(bc) + ac.dot(ac);
    if h == 0.0 {
        return 0.0;
    }
    4.0 * 3f64.sqrt() * area / h
}

/// Smallest interior angle of a triangle, degrees.
///
/// The smallest angle is opposite the shortest side, so only the angles whose opposite
/// side is within a millionth (in squared length) of the shortest are evaluated: one
/// `atan2` for most triangles instead of three. The angles left out are larger than the
/// shortest side's by far more than rounding can reorder (below [`SURE_ORDER_DEG`] all
/// three are evaluated), so the result is the minimum of all three as evaluated, bit for
/// bit ([`min_angle_of_all`]; a unit test compares them).
pub fn min_angle(a: P2, b: P2, c: P2) -> f64 {
    let k = unit_scale(b - a, c - a);
    let (ab, bc, ca) = ((b - a) * k, (c - b) * k, (a - c) * k);
    // squared lengths of the sides opposite a, b and c
    let near = near_shortest([bc.dot(bc), ca.dot(ca), ab.dot(ab)]);
    let corners = [(a, b, c), (b, c, a), (c, a, b)];
    let out = (0..3)
        .filter(|&i| near[i])
        .map(|i| angle_at(k, corners[i].0, corners[i].1, corners[i].2))
        .fold(f64::INFINITY, f64::min);
    if out >= SURE_ORDER_DEG && out.is_finite() {
        out
    } else {
        // an angle of rounding's size (a flat triangle, whose small angles are noise),
        // or lengths that are not numbers: every angle, as they come
        min_angle_of_all(a, b, c)
    }
}

/// The angle at `p` of triangle `p, q, r`, degrees, with the sides scaled by `k` (a power
/// of two, [`unit_scale`]).
fn angle_at(k: f64, p: P2, q: P2, r: P2) -> f64 {
    let (u, v) = ((q - p) * k, (r - p) * k);
    u.cross(v).abs().atan2(u.dot(v)).to_degrees()
}

/// [`min_angle`] with all three angles evaluated.
fn min_angle_of_all(a: P2, b: P2, c: P2) -> f64 {
    let k = unit_scale(b - a, c - a);
    angle_at(k, a, b, c)
        .min(angle_at(k, b, c, a))
        .min(angle_at(k, c, a, b))
}

/// Which corners of a triangle may have its smallest angle as measured, from the squared
/// lengths of the sides opposite them: those within a millionth of the shortest (the
/// smallest angle is opposite the shortest side, and rounding cannot reorder angles whose
/// sides differ by more, above [`SURE_ORDER_DEG`]).
pub(crate) fn near_shortest(opposite: [f64; 3]) -> [bool; 3] {
    let near = opposite[0].min(opposite[1]).min(opposite[2]) * (1.0 + 1e-6);
    opposite.map(|l| l <= near)
}

/// Below this angle (degrees), [`min_angle`] evaluates all three angles: the angles of a
/// nearly flat triangle are rounding noise, not ordered by their opposite sides. Above it,
/// sides a millionth apart give angles some 1e-10 rad apart, far beyond rounding.
pub(crate) const SURE_ORDER_DEG: f64 = 0.01;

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

impl QualityStats {
    /// Statistics of a mesh's triangles, from its per-triangle quality (which must be
    /// [`quality`] of each triangle) and its nodes; in parallel over fixed chunks of
    /// triangles combined in order, so the result is the same for any number of threads.
    /// The smallest angle is evaluated exactly only where a cheap monotone proxy (the
    /// squared sine of the angle opposite the shortest side) reaches a new minimum within a
    /// chunk, so it may differ from the exact minimum in the last bits.
    pub fn of_mesh(mesh: &Mesh) -> QualityStats {
        const CHUNK: usize = 1 << 16;
        #[derive(Clone)]
        struct Part {
            count: usize,
            sum: f64,
            q_min: f64,
            key: f64,
            angle: f64,
            histogram: [usize; 20],
        }
        let nodes = &mesh.nodes;
        let parts: Vec<Part> = mesh
            .triangles
            .par_chunks(CHUNK)
            .zip(mesh.triangle_quality.par_chunks(CHUNK))
            .map(|(tris, qs)| {
                let mut p = Part {
                    count: 0,
                    sum: 0.0,
                    q_min: f64::INFINITY,
                    key: f64::INFINITY,
                    angle: f64::INFINITY,
                    histogram: [0; 20],
                };
                for (t, &q) in tris.iter().zip(qs) {
                    p.count += 1;
                    p.sum += q;
                    p.q_min = p.q_min.min(q);
                    let bin = ((q * 20.0).floor().max(0.0) as usize).min(19);
                    p.histogram[bin] += 1;
                    let [a, b, c] = t.map(|v| P2::new(nodes[v as usize][0], nodes[v as usize][1]));
                    let k = min_angle_key(a, b, c);
                    if k < p.key {
                        p.key = k;
                        p.angle = p.angle.min(min_angle(a, b, c));
                    }
                }
                p
            })
            .collect();
        let mut s = QualityStats {
            q_min: f64::INFINITY,
            min_angle_deg: f64::INFINITY,
            histogram: vec![0; 20],
            ..Default::default()
        };
        let mut sum = 0.0;
        for p in &parts {
            s.count += p.count;
            sum += p.sum;
            s.q_min = s.q_min.min(p.q_min);
            for (h, &x) in s.histogram.iter_mut().zip(&p.histogram) {
                *h += x;
            }
            s.min_angle_deg = s.min_angle_deg.min(p.angle);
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

/// A cheap quantity increasing with a triangle's smallest angle: the squared sine of the
/// angle opposite its shortest side (that angle is at most 60°).
fn min_angle_key(a: P2, b: P2, c: P2) -> f64 {
    let k = unit_scale(b - a, a - c);
    let (ab, bc, ca) = ((b - a) * k, (c - b) * k, (a - c) * k);
    let (lab, lbc, lca) = (ab.dot(ab), bc.dot(bc), ca.dot(ca));
    // the vertex opposite the shortest side, with its two sides
    let (u, w) = if lbc <= lab && lbc <= lca {
        (ab, ca) // at a
    } else if lca <= lab {
        (bc, ab) // at b
    } else {
        (ca, bc) // at c
    };
    let cr = u.cross(w);
    let d = u.dot(u) * w.dot(w);
    if d == 0.0 {
        return 0.0;
    }
    cr * cr / d
}

/// The power of two that brings the largest component of `u` and `w` near 1 when it lies
/// outside [1e-60, 1e60] (1 inside), so that products of the scaled vectors neither
/// overflow nor underflow; exact, only exponents change.
fn unit_scale(u: P2, w: P2) -> f64 {
    let m = u.x.abs().max(u.y.abs()).max(w.x.abs()).max(w.y.abs());
    if !(m > 0.0 && m.is_finite()) || (1e-60..1e60).contains(&m) {
        return 1.0;
    }
    2f64.powi(-(m.log2().round() as i32))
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
    fn the_smallest_angle_from_the_shortest_side_is_that_of_all_three() {
        // random triangles, and near-isosceles, near-equilateral, needle, cap and
        // degenerate ones where the shortest side is a hair from another
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let p = P2::new;
        let mut tris = vec![
            (p(0., 0.), p(0., 0.), p(1., 1.)),
            (p(0., 0.), p(0., 0.), p(0., 0.)),
            (p(0., 0.), p(1., 0.), p(2., 0.)),
            (p(0., 0.), p(1., 0.), p(0.5, 3f64.sqrt() / 2.)),
            (p(0., 0.), p(1e300, 0.), p(0., 1e300)),
            (p(0., 0.), p(f64::NAN, 0.), p(0., 1.)),
        ];
        for _ in 0..200_000 {
            let a = p(next(), next());
            let b = p(next(), next());
            tris.push((a, b, p(next(), next())));
            // c on the bisector of ab (isosceles) nudged by a few ulps to a millionth
            let m = a.mid(b);
            let n = p(a.y - b.y, b.x - a.x);
            let h = next() * 3.0;
            let nudge = (next() - 0.5) * 10f64.powi(-(4 + (next() * 12.0) as i32));
            tris.push((a, b, p(m.x + h * n.x + nudge, m.y + h * n.y)));
            // a needle and a cap
            let t = next();
            tris.push((
                a,
                b,
                p(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y) + nudge),
            ));
            // smallest angles about the threshold, two shortest sides a hair apart
            let w = SURE_ORDER_DEG.to_radians() * (0.5 + next()) * 0.5;
            let l = 1.0 + nudge;
            tris.push((p(0., 0.), p(1., 0.), p(l * (0.5 + nudge), l * w)));
        }
        // the same shapes far from the origin and at very different sizes
        let more: Vec<_> = tris
            .iter()
            .take(60_000)
            .map(|&(a, b, c)| {
                let s = 10f64.powi((next() * 24.0) as i32 - 12);
                let o = p(next() * 1e3, next() * 1e3);
                let f = |q: P2| p(q.x * s + o.x, q.y * s + o.y);
                (f(a), f(b), f(c))
            })
            .collect();
        tris.extend(more);
        for (a, b, c) in tris {
            for (x, y, z) in [(a, b, c), (b, c, a), (c, a, b), (b, a, c)] {
                let (fast, all) = (min_angle(x, y, z), min_angle_of_all(x, y, z));
                assert!(
                    fast.to_bits() == all.to_bits() || (fast.is_nan() && all.is_nan()),
                    "{x:?} {y:?} {z:?}: {fast} against {all}"
                );
            }
        }
    }

    #[test]
    fn mesh_stats_match_the_plain_ones() {
        let nodes = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 3.0]];
        let triangles = vec![[0u32, 1, 2], [1, 3, 2], [2, 3, 4]];
        let p = |i: u32| P2::new(nodes[i as usize][0], nodes[i as usize][1]);
        let mesh = Mesh {
            triangle_quality: triangles
                .iter()
                .map(|t| quality(p(t[0]), p(t[1]), p(t[2])))
                .collect(),
            nodes: nodes.clone(),
            triangles: triangles.clone(),
            ..Default::default()
        };
        let fast = QualityStats::of_mesh(&mesh);
        let plain = QualityStats::of(triangles.iter().map(|t| (p(t[0]), p(t[1]), p(t[2]))));
        assert_eq!(fast.count, plain.count);
        assert_eq!(fast.q_min, plain.q_min);
        assert_eq!(fast.histogram, plain.histogram);
        assert!((fast.q_mean - plain.q_mean).abs() < 1e-15);
        assert_eq!(fast.min_angle_deg, plain.min_angle_deg);
    }

    #[test]
    fn cutoffs_from_the_thesis() {
        let r = |x: f64| (x * 1e4).round() / 1e4;
        assert_eq!(r(merge_cutoff(0.1)), 0.1694);
        assert_eq!(r(merge_cutoff(0.2)), 0.3149);
        assert_eq!(r(merge_cutoff(0.3)), 0.4133);
    }
}
