//! SPLINE (and HATCH spline edge) data to an exact [`Nurbs`].
//!
//! * Control-point splines are taken as stored: degree, knots, control points and weights
//!   (rational when the weights are not all 1). Three knot layouts are accepted: the
//!   standard `n + p + 1` knots (clamped, or unclamped as AutoCAD writes periodic splines,
//!   whose control points already repeat); the compact periodic layout of `n + 1` knots
//!   that some writers (Open CASCADE, hence CadQuery) use for a periodic spline, which is
//!   unwrapped by repeating the first `p` control points and extending the knots by their
//!   period; and no knots at all, which gets a clamped uniform knot vector.
//! * Fit-point-only splines are interpolated the way AutoCAD and BricsCAD do it (Piegl &
//!   Tiller, *The NURBS Book*, §9.2.1–9.2.2): a cubic B-spline through the fit points with
//!   chord-length parameters `t_i` normalised to `[0, 1]`, the "natural" clamped knot
//!   vector `0,0,0,0, t_1 … t_{n-1}, 1,1,1,1` and `n + 3` control points. The two extra
//!   equations are, at each end, the stated end tangent (a first derivative whose length
//!   is the total chord length) or, when the file states none for that end, a zero second
//!   derivative. A closed fit-point spline repeats its first point at the end and, without
//!   stated tangents, uses the chord `Q_1 - Q_{n-1}` across the seam as both end tangents,
//!   so the curve closes with a continuous tangent. The banded system is solved by Gaussian
//!   elimination with partial pivoting, in O(n). Checked against the control points that
//!   the writing programs stored next to the fit points of four corpus splines (open and
//!   closed; both, one or no end tangent): the curves agree to 1e-13 of their size.

use qdconvert_geom::{Nurbs, P2};

/// Why spline data could not become a curve.
pub(crate) type SplineResult = Result<Nurbs, String>;

/// A NURBS from control-point data: `degree`, `knots`, planar control points, optional
/// weights (empty = non-rational), and the periodic flag.
pub(crate) fn from_control_points(
    degree: i32,
    knots: &[f64],
    ctrl: &[P2],
    weights: &[f64],
    periodic: bool,
) -> SplineResult {
    if !(1..=25).contains(&degree) {
        return Err(format!("degree {degree} is outside 1..=25"));
    }
    let p = degree as usize;
    let n = ctrl.len();
    if n < 2 {
        return Err(format!("{n} control points"));
    }
    let weights: Option<Vec<f64>> = if weights.is_empty() || weights.iter().all(|&w| w == 1.0) {
        None
    } else if weights.len() == n {
        Some(weights.to_vec())
    } else {
        return Err(format!("{n} control points but {} weights", weights.len()));
    };
    let curve = if knots.len() == n + p + 1 {
        Nurbs {
            degree: p,
            knots: knots.to_vec(),
            ctrl: ctrl.to_vec(),
            weights,
        }
    } else if periodic && knots.len() == n + 1 && n >= p {
        unwrap_periodic(p, knots, ctrl, weights.as_deref())
    } else if knots.is_empty() {
        if n < p + 1 {
            return Err(format!("{n} control points for degree {p}"));
        }
        let spans = n - p;
        let mut k = vec![0.0; p + 1];
        k.extend((1..spans).map(|i| i as f64 / spans as f64));
        k.extend(std::iter::repeat_n(1.0, p + 1));
        Nurbs {
            degree: p,
            knots: k,
            ctrl: ctrl.to_vec(),
            weights,
        }
    } else {
        return Err(format!(
            "{} knots for {n} control points of degree {p} (needs {})",
            knots.len(),
            n + p + 1
        ));
    };
    curve.validate().map_err(|e| e.to_string())?;
    Ok(curve)
}

/// The unclamped form of a periodic spline given by `n` distinct control points and the
/// `n + 1` knots of one period.
fn unwrap_periodic(p: usize, knots: &[f64], ctrl: &[P2], weights: Option<&[f64]>) -> Nurbs {
    let n = ctrl.len();
    let period = knots[n] - knots[0];
    // Periodic extension of the knot sequence: k(i) for any integer i.
    let k = |i: isize| -> f64 {
        let n = n as isize;
        let q = i.div_euclid(n);
        let r = i.rem_euclid(n) as usize;
        knots[r] + q as f64 * period
    };
    let ext: Vec<f64> = (0..(n + 2 * p + 1) as isize)
        .map(|i| k(i - p as isize))
        .collect();
    let mut c = ctrl.to_vec();
    c.extend_from_slice(&ctrl[..p]);
    let w = weights.map(|w| {
        let mut v = w.to_vec();
        v.extend_from_slice(&w[..p]);
        v
    });
    Nurbs {
        degree: p,
        knots: ext,
        ctrl: c,
        weights: w,
    }
}

/// Start and end tangent directions of a fit-point spline, each when the file states it.
pub(crate) type EndTangents = (Option<P2>, Option<P2>);

/// A cubic interpolating the fit points `q` (see the module docs). `tangents` are the
/// stated start and end tangent directions (either may be missing: that end gets a zero
/// second derivative); `closed` closes the curve.
pub(crate) fn from_fit_points(q: &[P2], tangents: EndTangents, closed: bool) -> SplineResult {
    let mut pts: Vec<P2> = Vec::with_capacity(q.len() + 1);
    for &p in q {
        if !p.is_finite() {
            return Err(format!("fit point {p:?} is not finite"));
        }
        // Coincident consecutive fit points make the chord parameters degenerate.
        if pts.last() != Some(&p) {
            pts.push(p);
        }
    }
    if closed && pts.len() > 2 && pts.first() != pts.last() {
        pts.push(pts[0]);
    }
    if pts.len() < 2 {
        return Err(format!("{} distinct fit points", pts.len()));
    }
    if pts.len() == 2 && tangents.0.is_none() && tangents.1.is_none() {
        // A straight cubic: control points at thirds.
        let (a, b) = (pts[0], pts[1]);
        return Ok(Nurbs {
            degree: 3,
            knots: vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
            ctrl: vec![a, a.lerp(b, 1.0 / 3.0), a.lerp(b, 2.0 / 3.0), b],
            weights: None,
        });
    }
    let n = pts.len() - 1;
    let chords: Vec<f64> = pts.windows(2).map(|w| w[0].dist(w[1])).collect();
    let total: f64 = chords.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return Err("fit points span no length".into());
    }
    let mut t = Vec::with_capacity(n + 1);
    let mut acc = 0.0;
    t.push(0.0);
    for c in &chords[..n - 1] {
        acc += c;
        t.push(acc / total);
    }
    t.push(1.0);
    let mut knots = vec![0.0; 4];
    knots.extend_from_slice(&t[1..n]);
    knots.extend([1.0; 4]);
    let m = n + 3; // control points
    let unit = |v: P2| (v.norm() > 0.0 && v.is_finite()).then(|| v * (1.0 / v.norm()));
    let mut tangents = (tangents.0.and_then(unit), tangents.1.and_then(unit));
    if tangents == (None, None) && closed && pts.first() == pts.last() && n >= 2 {
        let seam = unit(pts[1] - pts[n - 1]);
        tangents = (seam, seam);
    }
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::with_capacity(m);
    let mut rhs: Vec<P2> = Vec::with_capacity(m);
    let p = 3;
    for (i, &ti) in t.iter().enumerate() {
        let (span, basis) = basis_funs(&knots, m, p, ti);
        rows.push((span - p, basis.to_vec()));
        rhs.push(pts[i]);
        if i == 0 {
            let (u1, u2) = (knots[p + 1], knots[p + 2]);
            match tangents.0 {
                Some(d0) => {
                    rows.push((0, vec![-1.0, 1.0]));
                    rhs.push(d0 * (total * u1 / p as f64));
                }
                None => {
                    let f = (p * (p - 1)) as f64 / u1;
                    rows.push((0, vec![f / u1, -f * (u1 + u2) / (u1 * u2), f / u2]));
                    rhs.push(P2::new(0.0, 0.0));
                }
            }
        }
        if i + 1 == n {
            let last = knots.len() - 1;
            let (a1, a2) = (knots[last - p - 1], knots[last - p - 2]);
            match tangents.1 {
                Some(d1) => {
                    rows.push((m - 2, vec![-1.0, 1.0]));
                    rhs.push(d1 * (total * (1.0 - a1) / p as f64));
                }
                None => {
                    let f = (p * (p - 1)) as f64 / (1.0 - a1);
                    rows.push((
                        m - 3,
                        vec![
                            f / (1.0 - a2),
                            -f * (2.0 - a1 - a2) / ((1.0 - a1) * (1.0 - a2)),
                            f / (1.0 - a1),
                        ],
                    ));
                    rhs.push(P2::new(0.0, 0.0));
                }
            }
        }
    }
    debug_assert_eq!(rows.len(), m);
    let ctrl = solve_banded(&rows, &rhs)
        .ok_or_else(|| "fit-point interpolation system is singular".to_string())?;
    let curve = Nurbs {
        degree: 3,
        knots,
        ctrl,
        weights: None,
    };
    curve.validate().map_err(|e| e.to_string())?;
    Ok(curve)
}

/// The knot span `k` holding `t` (`knots[k] <= t < knots[k+1]`, the last span for the
/// domain end) and the `p + 1` non-zero basis functions `N_{k-p..=k}` there (Piegl &
/// Tiller, algorithms A2.1 and A2.2).
fn basis_funs(knots: &[f64], n_ctrl: usize, p: usize, t: f64) -> (usize, [f64; 4]) {
    let mut k = p;
    while k + 1 < n_ctrl && knots[k + 1] <= t {
        k += 1;
    }
    let mut n = [0.0f64; 4];
    let mut left = [0.0f64; 4];
    let mut right = [0.0f64; 4];
    n[0] = 1.0;
    for j in 1..=p {
        left[j] = t - knots[k + 1 - j];
        right[j] = knots[k + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let den = right[r + 1] + left[j - r];
            let tmp = if den == 0.0 { 0.0 } else { n[r] / den };
            n[r] = saved + right[r + 1] * tmp;
            saved = left[j - r] * tmp;
        }
        n[j] = saved;
    }
    (k, n)
}

/// Solves the square system whose row `i` has the coefficients `rows[i].1` starting at
/// column `rows[i].0`, by banded Gaussian elimination with partial pivoting. `None` when
/// the matrix is singular.
fn solve_banded(rows: &[(usize, Vec<f64>)], rhs: &[P2]) -> Option<Vec<P2>> {
    let n = rows.len();
    // Lower and upper bandwidth of the matrix as given.
    let (mut kl, mut ku) = (0usize, 0usize);
    for (i, (c0, v)) in rows.iter().enumerate() {
        let c1 = c0 + v.len() - 1;
        if c1 >= n {
            return None;
        }
        kl = kl.max(i.saturating_sub(*c0));
        ku = ku.max(c1.saturating_sub(i));
    }
    // Row-wise storage of columns i-kl ..= i+kl+ku (pivoting widens the upper band by kl).
    let w = 2 * kl + ku + 1;
    let off = kl; // column j of row i is stored at j + off - i
    let mut a = vec![0.0f64; n * w];
    for (i, (c0, v)) in rows.iter().enumerate() {
        for (k, &x) in v.iter().enumerate() {
            a[i * w + c0 + k + off - i] = x;
        }
    }
    let at = |a: &Vec<f64>, i: usize, j: usize| -> f64 {
        if j + off < i || j + off - i >= w {
            0.0
        } else {
            a[i * w + j + off - i]
        }
    };
    let mut b: Vec<P2> = rhs.to_vec();
    let scale = rows
        .iter()
        .flat_map(|r| r.1.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    for col in 0..n {
        let last = (col + kl).min(n - 1);
        let piv =
            (col..=last).max_by(|&x, &y| at(&a, x, col).abs().total_cmp(&at(&a, y, col).abs()))?;
        let pv = at(&a, piv, col);
        if pv.is_nan() || pv.abs() <= 1e-14 * scale {
            return None;
        }
        if piv != col {
            // Swap the relevant columns of the two rows.
            let hi = (col + kl + ku).min(n - 1);
            for j in col..=hi {
                let (x, y) = (at(&a, col, j), at(&a, piv, j));
                set(&mut a, w, off, col, j, y);
                set(&mut a, w, off, piv, j, x);
            }
            b.swap(col, piv);
        }
        let hi = (col + kl + ku).min(n - 1);
        for r in col + 1..=last {
            let f = at(&a, r, col) / pv;
            if f == 0.0 {
                continue;
            }
            for j in col..=hi {
                let v = at(&a, r, j) - f * at(&a, col, j);
                set(&mut a, w, off, r, j, v);
            }
            b[r] = b[r] - b[col] * f;
        }
    }
    let mut x = vec![P2::new(0.0, 0.0); n];
    for i in (0..n).rev() {
        let hi = (i + kl + ku).min(n - 1);
        let mut s = b[i];
        for (j, &xj) in x.iter().enumerate().take(hi + 1).skip(i + 1) {
            s = s - xj * at(&a, i, j);
        }
        x[i] = s * (1.0 / at(&a, i, i));
        if !x[i].is_finite() {
            return None;
        }
    }
    Some(x)
}

fn set(a: &mut [f64], w: usize, off: usize, i: usize, j: usize, v: f64) {
    if j + off >= i && j + off - i < w {
        a[i * w + j + off - i] = v;
    } else {
        debug_assert!(v == 0.0, "fill outside the band");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> P2 {
        P2::new(x, y)
    }

    #[test]
    fn interpolates_fit_points_natural_ends() {
        let q = [
            p(0.0, 0.0),
            p(1.0, 2.0),
            p(3.0, 3.0),
            p(4.0, 0.0),
            p(6.0, -1.0),
        ];
        let c = from_fit_points(&q, (None, None), false).unwrap();
        assert_eq!(c.ctrl.len(), q.len() + 2);
        // Passes through every fit point at its chord parameter.
        let mut acc = 0.0;
        let total: f64 = q.windows(2).map(|w| w[0].dist(w[1])).sum();
        for (i, &qi) in q.iter().enumerate() {
            if i > 0 {
                acc += q[i - 1].dist(qi);
            }
            assert!(c.eval(acc / total).dist(qi) < 1e-9, "fit point {i}");
        }
        // Natural end: second derivative ~ 0 at t = 0 (finite differences of the first).
        let h = 1e-6;
        let second = |t: f64| (c.deriv(t + h) - c.deriv(t)) * (1.0 / h);
        assert!(
            second(0.0).norm() < 1e-3 * second(0.5).norm(),
            "{:?}",
            second(0.0)
        );
    }

    #[test]
    fn end_tangents_are_honoured() {
        let q = [p(0.0, 0.0), p(2.0, 1.0), p(4.0, 0.0)];
        let c = from_fit_points(&q, (Some(p(0.0, 1.0)), Some(p(0.0, -1.0))), false).unwrap();
        let d0 = c.deriv(0.0);
        let d1 = c.deriv(1.0);
        assert!(d0.x.abs() < 1e-9 && d0.y > 0.0, "{d0:?}");
        assert!(d1.x.abs() < 1e-9 && d1.y < 0.0, "{d1:?}");
        assert!(c.eval(1.0).dist(q[2]) < 1e-9);
    }

    #[test]
    fn closed_fit_spline_closes_smoothly() {
        let q = [p(1.0, 0.0), p(0.0, 1.0), p(-1.0, 0.0), p(0.0, -1.0)];
        let c = from_fit_points(&q, (None, None), true).unwrap();
        assert!(c.eval(0.0).dist(c.eval(1.0)) < 1e-12);
        let (a, b) = (c.deriv(0.0), c.deriv(1.0));
        assert!(a.cross(b).abs() < 1e-9 * a.norm() * b.norm() && a.dot(b) > 0.0);
    }

    #[test]
    fn compact_periodic_knots_unwrap() {
        let ctrl = [p(0.0, 0.0), p(10.0, 0.0), p(10.0, 10.0), p(0.0, 10.0)];
        let c = from_control_points(
            3,
            &[0.0, 1.0, 2.0, 3.0, 4.0],
            &ctrl,
            &[1.0, 2.0, 1.0, 1.0],
            true,
        )
        .unwrap();
        assert_eq!(c.ctrl.len(), 7);
        assert_eq!(c.knots.len(), 11);
        let (a, b) = c.domain();
        assert_eq!((a, b), (0.0, 4.0));
        assert!(c.eval(a).dist(c.eval(b)) < 1e-12, "periodic curve closes");
        assert!(from_control_points(3, &[0.0, 1.0], &ctrl, &[], false).is_err());
        assert!(from_control_points(3, &[], &ctrl, &[], false).is_ok());
    }
}

#[cfg(test)]
mod against_cad {
    use super::*;
    use acadrust::{DxfReader, EntityType};

    /// Splines that store both their fit points and the control points their CAD program
    /// computed from them: the interpolation here must give the same curve.
    #[test]
    fn fit_points_reproduce_cad_control_points() {
        let root =
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/corpus/dxf");
        let mut checked = 0;
        for file in [
            "qcad_entities.dxf",
            "qcad_test_spline.dxf",
            "dxfparser_splines.dxf",
        ] {
            let doc = DxfReader::from_file(root.join(file))
                .unwrap()
                .read()
                .unwrap();
            for e in doc.entities() {
                let EntityType::Spline(s) = e else { continue };
                if s.fit_points.len() < 2 || s.control_points.is_empty() {
                    continue;
                }
                let ctrl: Vec<P2> = s.control_points.iter().map(|p| P2::new(p.x, p.y)).collect();
                let cad =
                    from_control_points(s.degree, &s.knots, &ctrl, &s.weights, s.flags.periodic)
                        .unwrap();
                let fit: Vec<P2> = s.fit_points.iter().map(|p| P2::new(p.x, p.y)).collect();
                let given =
                    |v: &acadrust::Vector3| (v.x != 0.0 || v.y != 0.0).then(|| P2::new(v.x, v.y));
                let t = (given(&s.begin_tangent), given(&s.end_tangent));
                let ours = from_fit_points(&fit, t, s.flags.closed).unwrap();
                let c1 = qdconvert_geom::Curve::Nurbs(cad);
                let c2 = qdconvert_geom::Curve::Nurbs(ours);
                let size = c1.bbox().diagonal();
                let (a, b) = c2.range();
                let worst = (0..=50)
                    .map(|i| c1.closest(c2.eval(a + (b - a) * i as f64 / 50.0)).1)
                    .fold(0.0, f64::max);
                assert!(
                    worst < 1e-9 * size,
                    "{file} SPLINE #{:X}: interpolation of {} fit points deviates {worst:e} from the stored control points",
                    s.common.handle.value(),
                    fit.len()
                );
                checked += 1;
            }
        }
        // Open and closed, with both, one or no end tangent.
        assert_eq!(checked, 4);
    }
}
