//! Stroke outlines: the region a stroke paints, as closed loops of exact curves.
//!
//! The stroke is expanded in the shape's user space (where `stroke-width` is measured),
//! by `kurbo::stroke`, and the resulting Béziers are mapped through the shape's transform
//! into NURBS, so a non-uniform scale distorts the stroke as SVG paints it. Accuracy: for
//! straight segments with butt or square caps and miter or bevel joins the outline is
//! exact up to rounding; offset curves are within `1e-4 × width` of the true offset;
//! round caps and joins come from kurbo's cubic approximation of the unit circle to
//! `1e-3`, i.e. within `5e-4 × width`. Subpaths of zero length are painted as dots with
//! round (an exact circle) or square caps, as SVG 1.1 Appendix F.4 asks; kurbo alone
//! would drop them.
//!
//! The loops are meant to be filled with the nonzero rule. They may self-intersect
//! (at the inner side of every join, and where an offset curve folds at curvature above
//! `2 / width`), and the loops of one element overlap each other where its subpaths or
//! dashes cross.

use super::path::bezier;
use super::style::{LineCap, LineJoin};
use super::{SvgShape, SvgStroke};
use qdconvert_geom::{Affine2, Curve, P2};

/// Relative offset-curve tolerance, as a fraction of the stroke width.
const TOLERANCE: f64 = 1e-4;
/// A subpath end within this fraction of the width from its start is snapped to it.
const SNAP: f64 = 1e-9;

/// The outline loops of a shape's stroke, in drawing coordinates.
pub(crate) fn outline(shape: &SvgShape, st: &SvgStroke) -> Result<Vec<Vec<Curve>>, String> {
    // Stroke at a scale where the width is about 1: kurbo squares lengths and would
    // underflow or overflow on widths far from it. A power of two keeps the scaling exact.
    let e = st.width.log2().floor().clamp(-1000.0, 1000.0) as i32;
    let s = 2f64.powi(-e);
    let width = st.width * s;
    let mut bp = kurbo::BezPath::new();
    for sp in &shape.user {
        sp.to_kurbo(&mut bp);
    }
    bp.apply_affine(kurbo::Affine::scale(s));
    let back = shape.ctm.then_after(&Affine2::scale(1.0 / s, 1.0 / s));
    let cap = |c: LineCap| match c {
        LineCap::Butt => kurbo::Cap::Butt,
        LineCap::Round => kurbo::Cap::Round,
        LineCap::Square => kurbo::Cap::Square,
    };
    let join = match st.join {
        LineJoin::Miter => kurbo::Join::Miter,
        LineJoin::Round => kurbo::Join::Round,
        LineJoin::Bevel => kurbo::Join::Bevel,
    };
    let mut style = kurbo::Stroke::new(width).with_join(join).with_miter_limit(st.miter_limit).with_caps(cap(st.cap));
    if let Some((pattern, offset)) = &st.dashes {
        style = style.with_dashes(*offset * s, pattern.iter().map(|d| d * s));
    }
    if !style.is_finite() {
        return Err(format!("stroke parameters are not finite: width {}", st.width));
    }
    let tol = width * TOLERANCE;
    let expanded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        kurbo::stroke(bp.iter(), &style, &kurbo::StrokeOpts::default(), tol)
    }))
    .map_err(|_| "stroke expansion failed".to_string())?;
    let mut loops = convert(&expanded, &back, width);
    // zero-length subpaths: dots
    for sp in shape.user.iter().filter(|sp| sp.is_zero_length()) {
        let c = sp.start;
        let h = 0.5 * st.width;
        match st.cap {
            LineCap::Butt => {}
            LineCap::Round => loops.push(vec![Curve::circle(c, h).transform(&shape.ctm)]),
            LineCap::Square => {
                let corners = [
                    P2::new(c.x - h, c.y - h),
                    P2::new(c.x + h, c.y - h),
                    P2::new(c.x + h, c.y + h),
                    P2::new(c.x - h, c.y + h),
                ]
                .map(|p| shape.ctm.apply(p));
                loops.push((0..4).map(|i| Curve::line(corners[i], corners[(i + 1) % 4])).collect());
            }
        }
    }
    Ok(loops)
}

/// One piece of kurbo output in user space: its control polygon, end points included.
type Piece = Vec<kurbo::Point>;

/// Kurbo's fill path as closed loops of curves under `m`.
fn convert(path: &kurbo::BezPath, m: &Affine2, width: f64) -> Vec<Vec<Curve>> {
    let mut loops = Vec::new();
    let mut start = kurbo::Point::ORIGIN;
    let mut cur = start;
    let mut pieces: Vec<Piece> = Vec::new();
    let finish = |pieces: &mut Vec<Piece>, start: kurbo::Point, loops: &mut Vec<Vec<Curve>>| {
        if let Some(last) = pieces.last_mut() {
            let end = *last.last().unwrap_or(&start);
            if end != start {
                if end.distance(start) <= SNAP * width {
                    if let Some(p) = last.last_mut() {
                        *p = start;
                    }
                } else {
                    pieces.push(vec![end, start]);
                }
            }
        }
        merge_collinear(pieces, width);
        let lp = to_curves(pieces, m);
        if lp.len() >= 2 || lp.first().is_some_and(|c| !matches!(c, Curve::Line(_))) {
            loops.push(lp);
        }
        pieces.clear();
    };
    for el in path.elements() {
        match *el {
            kurbo::PathEl::MoveTo(p) => {
                finish(&mut pieces, start, &mut loops);
                start = p;
                cur = p;
            }
            kurbo::PathEl::LineTo(p) => {
                pieces.push(vec![cur, p]);
                cur = p;
            }
            kurbo::PathEl::QuadTo(a, p) => {
                pieces.push(vec![cur, a, p]);
                cur = p;
            }
            kurbo::PathEl::CurveTo(a, b, p) => {
                pieces.push(vec![cur, a, b, p]);
                cur = p;
            }
            kurbo::PathEl::ClosePath => {
                finish(&mut pieces, start, &mut loops);
                cur = start;
            }
        }
    }
    finish(&mut pieces, start, &mut loops);
    loops
}

/// Merges consecutive straight pieces of a closed loop whose shared point lies on the
/// segment joining their outer ends, within `SNAP × width` (kurbo leaves such points
/// after every miter and bevel join).
fn merge_collinear(pieces: &mut Vec<Piece>, width: f64) {
    let tol = SNAP * width;
    let straight_through = |a: kurbo::Point, b: kurbo::Point, c: kurbo::Point| {
        let ac = c - a;
        let l = ac.hypot();
        l > 0.0 && ((b - a).cross(ac)).abs() <= tol * l && (b - a).dot(ac) > 0.0 && (c - b).dot(ac) > 0.0
    };
    let mut k = 0;
    while pieces.len() > 2 && k < pieces.len() {
        let n = pieces.len();
        let next = (k + 1) % n;
        let (p, q) = (&pieces[k], &pieces[next]);
        if p.len() == 2 && q.len() == 2 && straight_through(p[0], p[1], q[1]) {
            let merged = vec![p[0], q[1]];
            pieces[k] = merged;
            pieces.remove(next);
            if next < k {
                k -= 1;
            }
            // re-check the merged piece with its predecessor
            k = k.saturating_sub(1);
        } else {
            k += 1;
        }
    }
}

/// The pieces as curves under `m`, degenerate ones (a single point) dropped. Shared end
/// points map to identical coordinates.
fn to_curves(pieces: &[Piece], m: &Affine2) -> Vec<Curve> {
    pieces
        .iter()
        .filter(|p| p.iter().any(|q| *q != p[0]))
        .map(|p| {
            let pts: Vec<P2> = p.iter().map(|q| m.apply(P2::new(q.x, q.y))).collect();
            if pts.len() == 2 {
                Curve::line(pts[0], pts[1])
            } else {
                bezier(pts)
            }
        })
        .collect()
}
