//! Real roots of polynomials in Bernstein form on [0, 1], by de Casteljau subdivision.
//!
//! The variation-diminishing property bounds the number of roots in an interval by the
//! number of sign changes of the Bernstein coefficients; an interval whose coefficients
//! change sign once holds exactly one simple root, which is then found by a safeguarded
//! regula falsi (Illinois) on the polynomial itself. Intervals with several sign changes are
//! halved until they separate or become narrower than the resolution, where one root is
//! reported (a multiple or clustered root, e.g. a tangency).

/// Evaluates a Bernstein polynomial at `t` by de Casteljau.
pub(crate) fn bernstein_eval(c: &[f64], t: f64) -> f64 {
    let mut b: Vec<f64> = c.to_vec();
    let n = b.len();
    for r in 1..n {
        for i in 0..n - r {
            b[i] = (1.0 - t) * b[i] + t * b[i + 1];
        }
    }
    b[0]
}

/// Splits a Bernstein polynomial at 1/2 into its left and right halves.
fn split_half(c: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = c.len();
    let mut work = c.to_vec();
    let mut left = Vec::with_capacity(n);
    let mut right = vec![0.0; n];
    left.push(work[0]);
    right[n - 1] = work[n - 1];
    for r in 1..n {
        for i in 0..n - r {
            work[i] = 0.5 * (work[i] + work[i + 1]);
        }
        left.push(work[0]);
        right[n - 1 - r] = work[n - 1 - r];
    }
    (left, right)
}

fn sign_changes(c: &[f64]) -> usize {
    let mut changes = 0;
    let mut last = 0.0f64;
    for &v in c {
        if v != 0.0 {
            if last != 0.0 && (v > 0.0) != (last > 0.0) {
                changes += 1;
            }
            last = v;
        }
    }
    changes
}

/// Roots of the Bernstein polynomial `c` in the open interval (0, 1), sorted, mapped to
/// `[t0, t1]`. Exact zeros at the interval ends are not reported (the caller knows its ends).
pub(crate) fn bernstein_roots(c: &[f64], t0: f64, t1: f64, out: &mut Vec<f64>) {
    let mut found = Vec::new();
    isolate(c, 0.0, 1.0, 0, &mut found);
    found.sort_by(|a, b| a.total_cmp(b));
    let mut last = f64::NEG_INFINITY;
    for s in found {
        if s <= 0.0 || s >= 1.0 {
            continue;
        }
        if s - last > 1e-13 {
            out.push(t0 + s * (t1 - t0));
            last = s;
        }
    }
}

fn isolate(c: &[f64], a: f64, b: f64, depth: u32, out: &mut Vec<f64>) {
    let changes = sign_changes(c);
    if changes == 0 {
        // A zero coefficient inside with no sign change: only possible root is a touch
        // at an interior zero, which we do not report (no crossing).
        return;
    }
    let n = c.len();
    if changes == 1 && c[0] != 0.0 && c[n - 1] != 0.0 && (c[0] > 0.0) != (c[n - 1] > 0.0) {
        out.push(a + (b - a) * illinois(c));
        return;
    }
    if depth >= 52 || b - a < 1e-15 {
        out.push(0.5 * (a + b));
        return;
    }
    let (l, r) = split_half(c);
    let m = 0.5 * (a + b);
    if l[n - 1] == 0.0 {
        out.push(m);
    }
    isolate(&l, a, m, depth + 1, out);
    isolate(&r, m, b, depth + 1, out);
}

/// The single root in (0, 1) of a Bernstein polynomial whose end values have opposite
/// signs, by the Illinois variant of regula falsi.
fn illinois(c: &[f64]) -> f64 {
    let (fa, fb) = (c[0], c[c.len() - 1]);
    bracketed_root(&|s| bernstein_eval(c, s), 0.0, 1.0, fa, fb)
}

/// The root of `g` in `[a, b]`, where `fa = g(a)` and `fb = g(b)` have opposite signs, by
/// the Illinois variant of regula falsi (superlinear, never leaves the bracket): at most 200
/// steps, stopping when `g` is zero or the bracket is at the floating-point resolution.
pub fn bracketed_root(
    g: &dyn Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
) -> f64 {
    let mut side = 0i8;
    for _ in 0..200 {
        let s = (a * fb - b * fa) / (fb - fa);
        let s = if s.is_finite() && s > a.min(b) && s < a.max(b) {
            s
        } else {
            0.5 * (a + b)
        };
        let fs = g(s);
        if fs == 0.0 || (b - a).abs() <= 1e-16 * a.abs().max(b.abs()).max(1.0) {
            return s;
        }
        if (fs > 0.0) == (fb > 0.0) {
            b = s;
            fb = fs;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = s;
            fa = fs;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bernstein coefficients of (t - r1)(t - r2) on [0, 1].
    fn quad(r1: f64, r2: f64) -> Vec<f64> {
        // t^2 - (r1+r2) t + r1 r2 ; power basis a0 + a1 t + a2 t^2
        let (a0, a1, a2) = (r1 * r2, -(r1 + r2), 1.0);
        vec![a0, a0 + a1 / 2.0, a0 + a1 + a2]
    }

    #[test]
    fn finds_separated_roots() {
        let mut out = Vec::new();
        bernstein_roots(&quad(0.25, 0.75), 0.0, 1.0, &mut out);
        assert_eq!(out.len(), 2);
        assert!((out[0] - 0.25).abs() < 1e-12 && (out[1] - 0.75).abs() < 1e-12);
    }

    #[test]
    fn close_roots_and_mapping() {
        let mut out = Vec::new();
        bernstein_roots(&quad(0.5, 0.5 + 1e-6), 2.0, 4.0, &mut out);
        assert_eq!(out.len(), 2, "{out:?}");
        assert!((out[0] - 3.0).abs() < 1e-9);
    }

    #[test]
    fn no_roots() {
        let mut out = Vec::new();
        bernstein_roots(&[1.0, 0.5, 2.0], 0.0, 1.0, &mut out);
        assert!(out.is_empty());
    }
}
