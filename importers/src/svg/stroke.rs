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
//! The loops are meant to be filled with the nonzero rule. At joins between straight
//! segments the small loop kurbo leaves on the inner side is cut off and collinear
//! pieces are merged, so a polygonal trace with miter or bevel joins has a simple
//! outline. Loops may still self-intersect at inner joins next to curves, at round joins
//! whose inner offsets do not cross, and where an offset curve folds (curvature above
//! `2 / width`); the loops of one element overlap where its subpaths or dashes cross.

use super::path::{bezier, Seg};
use super::style::{LineCap, LineJoin};
use super::{SvgShape, SvgStroke};
use qdconvert_geom::{Affine2, Curve, P2};

/// Relative offset-curve tolerance, as a fraction of the stroke width.
const TOLERANCE: f64 = 1e-4;
/// A subpath end within this fraction of the width from its start is snapped to it.
const SNAP: f64 = 1e-9;

/// Most dashes one stroke may make.
pub(crate) const MAX_DASHES: usize = 200_000;

/// Why a stroke has no outline.
pub(crate) enum StrokeError {
    /// The stroke asks for what cannot be made (non-finite parameters, too many dashes).
    Invalid(String),
    /// The stroker failed (a bug).
    Internal(String),
}

/// The outline loops of a shape's stroke, in drawing coordinates.
pub(crate) fn outline(
    shape: &SvgShape,
    st: &SvgStroke,
    max_dashes: usize,
) -> Result<Vec<Vec<Curve>>, StrokeError> {
    if let Some(loops) = capsules(shape, st) {
        return Ok(loops);
    }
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
    let mut style = kurbo::Stroke::new(width)
        .with_join(join)
        .with_miter_limit(st.miter_limit)
        .with_caps(cap(st.cap));
    if let Some((pattern, offset)) = &st.dashes {
        // every period makes a dash or more: bounded before kurbo makes them (the control
        // polygon is at least as long as the path)
        let period: f64 = pattern.iter().map(|d| d * s).sum();
        let length: f64 = bp
            .segments()
            .map(|sg| match sg {
                kurbo::PathSeg::Line(l) => l.p0.distance(l.p1),
                kurbo::PathSeg::Quad(q) => q.p0.distance(q.p1) + q.p1.distance(q.p2),
                kurbo::PathSeg::Cubic(c) => {
                    c.p0.distance(c.p1) + c.p1.distance(c.p2) + c.p2.distance(c.p3)
                }
            })
            .sum();
        let dashes = length / period * pattern.len() as f64;
        if dashes.is_nan() || dashes > max_dashes as f64 {
            return Err(StrokeError::Invalid(format!(
                "its dash pattern (period {:.3e}) makes about {dashes:.3e} dashes on a path \
                 {:.3e} long, more than the limit of {max_dashes} (--limit dashes=N raises it)",
                period / s,
                length / s
            )));
        }
        style = style.with_dashes(*offset * s, pattern.iter().map(|d| d * s));
    }
    if !style.is_finite() {
        return Err(StrokeError::Invalid(format!(
            "stroke parameters are not finite: width {}",
            st.width
        )));
    }
    let tol = width * TOLERANCE;
    let expanded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        kurbo::stroke(bp.iter(), &style, &kurbo::StrokeOpts::default(), tol)
    }))
    .map_err(|_| StrokeError::Internal("stroke expansion failed".to_string()))?;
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
                loops.push(
                    (0..4)
                        .map(|i| Curve::line(corners[i], corners[(i + 1) % 4]))
                        .collect(),
                );
            }
        }
    }
    Ok(loops)
}

/// The stroke of straight segments with round caps and round joins (how KiCad, Gerber
/// viewers and most PCB tools draw tracks) as exact geometry: the region such a stroke
/// paints is the union of one capsule per segment (a rectangle of the stroke's width with a
/// half disk at each end: the round joins and caps are exactly those disks), each written
/// as two lines and two circular arcs, mapped by the shape's transform (arcs become
/// elliptic arcs under a non-uniform scale). The caps of consecutive segments are then
/// arcs of one circle, which healing meets exactly; kurbo's cubic approximations of the
/// same circles would cross each other at grazing angles. `None` when the stroke is of
/// another kind (curved segments, other caps or joins, dashes): kurbo strokes those.
fn capsules(shape: &SvgShape, st: &SvgStroke) -> Option<Vec<Vec<Curve>>> {
    if st.dashes.is_some() || st.cap != LineCap::Round || st.width.is_nan() || st.width <= 0.0 {
        return None;
    }
    let straight = shape
        .user
        .iter()
        .all(|sp| sp.segs.iter().all(|sg| matches!(sg, Seg::Line(_))));
    if !straight {
        return None;
    }
    // each subpath's distinct points, closed ones back to their start
    let polylines: Vec<Vec<P2>> = shape
        .user
        .iter()
        .map(|sp| {
            let mut pts = vec![sp.start];
            for sg in &sp.segs {
                let p = sg.end();
                if p != *pts.last().unwrap() {
                    pts.push(p);
                }
            }
            if sp.closed && pts.len() > 1 && pts[0] != *pts.last().unwrap() {
                pts.push(pts[0]);
            }
            pts
        })
        .collect();
    // joins matter only where two segments of non-zero length meet
    if st.join != LineJoin::Round && polylines.iter().any(|pts| pts.len() > 2) {
        return None;
    }
    let h = 0.5 * st.width;
    let mut loops = Vec::new();
    for pts in polylines {
        if pts.len() == 1 {
            // a dot: the round cap's disk
            loops.push(vec![Curve::circle(pts[0], h).transform(&shape.ctm)]);
            continue;
        }
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let d = b - a;
            if !d.norm().is_finite() {
                return None;
            }
            // the right side's direction angle: the cap at b sweeps +π from it
            let th = d.y.atan2(d.x) - std::f64::consts::FRAC_PI_2;
            let cap_b = Curve::arc(b, h, th, std::f64::consts::PI);
            let cap_a = Curve::arc(a, h, th + std::f64::consts::PI, std::f64::consts::PI);
            // the sides join the caps' exact end points
            let (b0, b1) = (cap_b.start(), cap_b.end());
            let (a0, a1) = (cap_a.start(), cap_a.end());
            loops.push(
                [Curve::line(a1, b0), cap_b, Curve::line(b1, a0), cap_a]
                    .iter()
                    .map(|c| c.transform(&shape.ctm))
                    .collect(),
            );
        }
    }
    Some(loops)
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
        trim_inner_joins(pieces, width);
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

/// Cuts the small loops kurbo leaves on the inner side of joins between straight
/// segments: where the straight piece before a join and the straight piece after it
/// cross, with at most two short straight pieces (the bevel chord, or the detour to the
/// corner of a miter) between them, the loop goes straight to the crossing. The cut-off
/// part lies inside both segments' bands, so the painted (nonzero) region is unchanged;
/// the outline loses a self-intersection per inner join.
fn trim_inner_joins(pieces: &mut Vec<Piece>, width: f64) {
    let cross = |a: kurbo::Point, b: kurbo::Point, c: kurbo::Point, d: kurbo::Point| {
        let (r, q) = (b - a, d - c);
        let den = r.cross(q);
        if den == 0.0 {
            return None;
        }
        let s = (c - a).cross(q) / den;
        let t = (c - a).cross(r) / den;
        (s > 0.0 && s < 1.0 && t > 0.0 && t < 1.0).then(|| a + r * s)
    };
    let mut i = 0;
    while pieces.len() > 3 && i < pieces.len() {
        let n = pieces.len();
        let mut cut = None;
        if pieces[i].len() == 2 {
            let mut detour = 0.0;
            for gap in 1..=2 {
                let mid = &pieces[(i + gap) % n];
                if mid.len() != 2 {
                    break;
                }
                detour += mid[0].distance(mid[1]);
                if detour > 2.0 * width {
                    break;
                }
                let j = (i + gap + 1) % n;
                if j == i || pieces[j].len() != 2 {
                    continue;
                }
                let (p, q) = (&pieces[i], &pieces[j]);
                if let Some(x) = cross(p[0], p[1], q[0], q[1]) {
                    cut = Some((gap, j, x));
                    break;
                }
            }
        }
        match cut {
            Some((gap, j, x)) if n - gap >= 3 => {
                pieces[i][1] = x;
                pieces[j][0] = x;
                for _ in 0..gap {
                    let k = (i + 1) % pieces.len();
                    pieces.remove(k);
                    if k < i {
                        i -= 1;
                    }
                }
            }
            _ => i += 1,
        }
    }
}

/// Merges consecutive straight pieces of a closed loop whose shared point lies on the
/// segment joining their outer ends, within `SNAP × width` (kurbo leaves such points
/// after every miter and bevel join).
fn merge_collinear(pieces: &mut Vec<Piece>, width: f64) {
    let tol = SNAP * width;
    let straight_through = |a: kurbo::Point, b: kurbo::Point, c: kurbo::Point| {
        let ac = c - a;
        let l = ac.hypot();
        l > 0.0
            && ((b - a).cross(ac)).abs() <= tol * l
            && (b - a).dot(ac) > 0.0
            && (c - b).dot(ac) > 0.0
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::svg::path::parse_path_data;

    /// Nonzero winding number of `p` about closed polygons.
    fn winding(polys: &[Vec<P2>], p: P2) -> i32 {
        let mut w = 0;
        for poly in polys {
            for k in 0..poly.len() {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                let side = (b - a).cross(p - a);
                if a.y <= p.y && b.y > p.y && side > 0.0 {
                    w += 1;
                } else if a.y > p.y && b.y <= p.y && side < 0.0 {
                    w -= 1;
                }
            }
        }
        w
    }

    fn polygons(loops: &[Vec<Curve>]) -> Vec<Vec<P2>> {
        loops
            .iter()
            .map(|l| {
                l.iter()
                    .flat_map(|c| {
                        let (t0, t1) = c.range();
                        let n = if matches!(c, Curve::Line(_)) { 1 } else { 32 };
                        // both ends: the raw output leaves its closing segments implicit
                        (0..=n).map(move |i| c.eval(t0 + (t1 - t0) * i as f64 / n as f64))
                    })
                    .collect()
            })
            .collect()
    }

    /// Kurbo's outline of `d` as loops, with or without the inner-join trimming.
    fn loops(d: &str, width: f64, join: kurbo::Join, trim: bool) -> Vec<Vec<Curve>> {
        let mut bp = kurbo::BezPath::new();
        for sp in parse_path_data(d).unwrap() {
            sp.to_kurbo(&mut bp);
        }
        let style = kurbo::Stroke::new(width)
            .with_join(join)
            .with_caps(kurbo::Cap::Butt);
        let out = kurbo::stroke(
            bp.iter(),
            &style,
            &kurbo::StrokeOpts::default(),
            width * TOLERANCE,
        );
        if trim {
            convert(&out, &Affine2::IDENTITY, width)
        } else {
            // the same conversion without touching the pieces
            let mut v = Vec::new();
            let mut pieces: Vec<Piece> = Vec::new();
            let mut cur = kurbo::Point::ORIGIN;
            for el in out.elements() {
                match *el {
                    kurbo::PathEl::MoveTo(p) => {
                        if !pieces.is_empty() {
                            v.push(to_curves(&pieces, &Affine2::IDENTITY));
                        }
                        pieces.clear();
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
                    kurbo::PathEl::ClosePath => {}
                }
            }
            if !pieces.is_empty() {
                v.push(to_curves(&pieces, &Affine2::IDENTITY));
            }
            v
        }
    }

    /// The shape of path data `d` under `ctm`, stroked round with width `w`.
    fn round_shape(d: &str, w: f64, ctm: Affine2) -> (SvgShape, SvgStroke) {
        let st = SvgStroke {
            width: w,
            cap: LineCap::Round,
            join: LineJoin::Round,
            miter_limit: 4.0,
            dashes: None,
            color: None,
        };
        let shape = SvgShape {
            meta: Default::default(),
            subpaths: Vec::new(),
            fill: None,
            stroke: Some(st.clone()),
            user: parse_path_data(d).unwrap(),
            ctm,
        };
        (shape, st)
    }

    #[test]
    fn round_strokes_of_straight_segments_are_exact_capsules() {
        for d in [
            "M 0 0 L 10 0",
            "M 0 0 L 10 0 L 10 10 L 3 4",
            "M 0 0 L 5 5 L 5 5 L 10 0 Z",
            "M 2 2 L 2 2",
        ] {
            for ctm in [
                Affine2::IDENTITY,
                Affine2::scale(1.0, -1.0).then(&Affine2::translate(3.0, 40.0)),
                Affine2::scale(2.0, 0.5),
            ] {
                let (shape, st) = round_shape(d, 1.5, ctm);
                let exact = capsules(&shape, &st).expect("straight segments, round caps");
                for c in exact.iter().flatten() {
                    assert!(
                        matches!(c, Curve::Line(_) | Curve::Arc(_) | Curve::Elliptic(_)),
                        "{d}: {c:?}"
                    );
                }
                // the region painted is kurbo's: compare winding on a grid
                let mut bp = kurbo::BezPath::new();
                for sp in &shape.user {
                    sp.to_kurbo(&mut bp);
                }
                let style = kurbo::Stroke::new(st.width)
                    .with_join(kurbo::Join::Round)
                    .with_caps(kurbo::Cap::Round);
                let out = kurbo::stroke(bp.iter(), &style, &Default::default(), 1e-6);
                let mut k = convert(&out, &ctm, st.width);
                if d == "M 2 2 L 2 2" {
                    k = vec![vec![Curve::circle(P2::new(2.0, 2.0), 0.75).transform(&ctm)]];
                }
                let (a, b) = (polygons(&exact), polygons(&k));
                let mut inside = 0;
                for i in 0..120 {
                    for j in 0..120 {
                        let p =
                            ctm.apply(P2::new(-2.0 + i as f64 * 0.1161, -2.0 + j as f64 * 0.1173));
                        let (wa, wb) = (winding(&a, p), winding(&b, p));
                        if (wa != 0) != (wb != 0) {
                            // only points within the flattening error of an outline differ
                            let near = [&exact, &k].iter().any(|l| {
                                l.iter()
                                    .flatten()
                                    .any(|c| c.closest(p).1 < 0.03 * ctm.det().abs().sqrt())
                            });
                            assert!(near, "{d} at {p:?}: {wa} vs {wb}");
                        }
                        inside += usize::from(wa != 0);
                    }
                }
                assert!(inside > 0, "{d}");
            }
        }
        // other strokes are left to kurbo
        let (mut shape, mut st) = round_shape("M 0 0 Q 5 5 10 0", 1.0, Affine2::IDENTITY);
        assert!(capsules(&shape, &st).is_none());
        (shape, st) = round_shape("M 0 0 L 5 5 L 10 0", 1.0, Affine2::IDENTITY);
        st.join = LineJoin::Miter;
        assert!(capsules(&shape, &st).is_none());
        st.join = LineJoin::Round;
        st.dashes = Some((vec![1.0, 1.0], 0.0));
        assert!(capsules(&shape, &st).is_none());
    }

    #[test]
    fn trimming_keeps_the_painted_region() {
        let paths = [
            "M 0 0 L 50 0 L 50 50",
            "M 0 0 L 20 1 L 0 2 L 20 3 L 0 4",
            "M 0 0 L 3 0 L 3 3 L 6 3 L 6 0 L 9 0 Z",
            "M 0 0 L 30 0 L 31 0.5 L 0 1",
            "M 0 0 L 10 10 Q 20 0 30 10 L 40 0 L 41 20",
            "M 5 5 L 25 5 L 25 25 L 5 25 Z M 10 10 L 20 10 L 20 20 L 10 20 Z",
        ];
        for d in paths {
            for join in [kurbo::Join::Miter, kurbo::Join::Bevel, kurbo::Join::Round] {
                let a = polygons(&loops(d, 1.5, join, true));
                let b = polygons(&loops(d, 1.5, join, false));

                let mut inside = 0;
                for i in 0..200 {
                    for j in 0..200 {
                        // an irrational-ish grid, off every vertex
                        let p = P2::new(-5.0 + i as f64 * 0.2598076, -5.0 + j as f64 * 0.2828427);
                        let (wa, wb) = (winding(&a, p), winding(&b, p));
                        assert_eq!(wa != 0, wb != 0, "{d} {join:?} at {p:?}: {wa} vs {wb}");
                        inside += usize::from(wa != 0);
                    }
                }
                assert!(inside > 0, "{d}");
            }
        }
    }
}
