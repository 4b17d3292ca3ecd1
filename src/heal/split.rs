//! Edge stages of healing: curves split at every crossing, touch and T-junction into
//! parameter intervals of the same curve (never re-fitted; only a straight line grazing a
//! circle within the snap tolerance is first bent onto it, so that the two touch), duplicate
//! pieces merged into one edge, short overshoots beyond a crossing trimmed.

use super::curves::{closest_in, kind_rank, piece_bbox, pieces};
use super::index::BoxTree;
use super::intersect::{meet, Piece};
use super::report::{ActionKind, Cause};
use super::snap::{deviation, same_direction};
use super::work::{Role, WVertex, Work};
use qdconvert_geom::{BBox, Curve, P2};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};

/// A model edge in the making: `[t0, t1]` of a work curve between two vertices.
#[derive(Clone, Debug)]
pub(crate) struct WEdge {
    /// Work curve.
    pub curve: usize,
    /// Start parameter.
    pub t0: f64,
    /// End parameter.
    pub t1: f64,
    /// Start and end vertex.
    pub v: [usize; 2],
    /// Work curves running along this edge, and whether each runs the edge's way.
    pub members: Vec<(usize, bool)>,
    /// Face role (boundary if any member bounds faces).
    pub role: Role,
    /// False once dropped.
    pub alive: bool,
}

/// The edges, and each curve's edges in its own parameter order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Edges {
    /// Edges.
    pub edges: Vec<WEdge>,
    /// For each work curve: `(edge, same direction as the curve)` from its start to its end.
    pub of_curve: Vec<Vec<(usize, bool)>>,
}

/// Merges vertices closer than the floating-point resolution (two holds that landed on the
/// same point).
pub(crate) fn merge_coincident_vertices(w: &mut Work) {
    let exact = w.tol.exact;
    let alive: Vec<usize> = (0..w.verts.len()).filter(|&v| w.verts[v].alive).collect();
    let tree = BoxTree::new(
        alive
            .iter()
            .map(|&v| {
                (
                    BBox {
                        min: w.verts[v].pos,
                        max: w.verts[v].pos,
                    },
                    v as u32,
                )
            })
            .collect(),
    );
    let mut into: Vec<usize> = (0..w.verts.len()).collect();
    let mut hits = Vec::new();
    let mut any = false;
    for &v in &alive {
        if into[v] != v {
            continue;
        }
        let p = w.verts[v].pos;
        tree.query(BBox { min: p, max: p }.inflate(exact), &mut hits);
        for &h in &hits {
            let u = h as usize;
            if u > v && into[u] == u && w.verts[u].pos.dist(p) <= exact {
                into[u] = v;
                any = true;
            }
        }
    }
    if !any {
        return;
    }
    for (u, &v) in into.iter().enumerate().take(w.verts.len()) {
        if v != u {
            let pts = std::mem::take(&mut w.verts[u].points);
            w.verts[v].points.extend(pts);
            if w.verts[v].hosts.is_empty() {
                w.verts[v].hosts = std::mem::take(&mut w.verts[u].hosts);
            }
            w.verts[u].alive = false;
        }
    }
    for ci in 0..w.curves.len() {
        let c = &mut w.curves[ci];
        c.v = [into[c.v[0]], into[c.v[1]]];
    }
    w.rebuild_incidence();
}

/// Splits every live curve at its crossings, touches and holds, merges duplicate pieces and
/// trims overshoots.
/// Most crossings, touches and holds healing cuts curves at; beyond this the drawing is
/// refused (a grid of 3 000 × 3 000 crossing lines has 9 million).
pub const MAX_CROSSINGS: usize = 5_000_000;
/// Most pairs of curve pieces whose boxes overlap that healing intersects.
pub const MAX_PAIR_TESTS: usize = 200_000_000;

/// Why [`split`] refused a drawing: which budget, at what count.
pub(crate) struct TooMany(pub String);

/// An interior crossing found by [`split`]: (curve, parameter, other curve, its parameter,
/// position, a spline standing still between the two parameters).
type Inner = (usize, f64, usize, f64, P2, bool);

/// Curve pieces whose meetings [`split`] computes in parallel at a time.
const MEET_CHUNK: usize = 4096;

pub(crate) fn split(
    w: &mut Work,
    max_crossings: usize,
    max_pair_tests: usize,
) -> Result<Edges, TooMany> {
    let exact = w.tol.exact;
    let snap = w.tol.snap;
    // curves passing within half the model's endpoint tolerance touch: a vertex between
    // them is within the tolerance of both
    let touch = 0.5 * SHORT * w.tol.extent;
    one_circle_for_coincident_arcs(w);
    // pieces of live curves
    let (mut ps, mut boxes, mut tree) = piece_index(w);
    if hold_ends_a_hair_off(w, &ps, &tree) {
        (ps, boxes, tree) = piece_index(w);
    }
    if bend_lines_onto_grazed_circles(w, &ps, &tree) {
        (ps, boxes, tree) = piece_index(w);
    }
    // events: (curve, t, vertex)
    let mut events: Vec<(usize, f64, usize)> = Vec::new();
    // crossings in the interior of both curves, positioned, to be given vertices
    let mut inner: Vec<Inner> = Vec::new();
    let mut hits = Vec::new();
    let mut tests = 0usize;
    // a piece's meetings with the pieces after it: (pair tests, events, interior crossings)
    type Met = (usize, Vec<(usize, f64, usize)>, Vec<Inner>);
    let meetings = |pi: usize, hits: &mut Vec<u32>| -> Met {
        let (ci, a0, a1) = ps[pi];
        let (mut ev, mut inn) = (Vec::new(), Vec::new());
        tree.query(boxes[pi].0, hits);
        for &h in hits.iter() {
            let pj = h as usize;
            if pj <= pi {
                continue;
            }
            let (cj, b0, b1) = ps[pj];
            let (ca, cb) = (&w.curves[ci].curve, &w.curves[cj].curve);
            if ci == cj && matches!(ca, Curve::Line(_) | Curve::Arc(_) | Curve::Elliptic(_)) {
                continue;
            }
            let (alo, ahi) = ca.range();
            let (blo, bhi) = cb.range();
            for (s, t) in meet(
                Piece {
                    curve: ca,
                    t0: a0,
                    t1: a1,
                },
                Piece {
                    curve: cb,
                    t0: b0,
                    t1: b1,
                },
                exact,
                snap,
                touch,
            ) {
                if ci == cj {
                    let span = (ahi - alo).abs();
                    if (s - t).abs() <= 1e-12 * span {
                        continue;
                    }
                    let closed = w.curves[ci].v[0] == w.curves[ci].v[1];
                    let ends = |x: f64| x == alo || x == ahi;
                    if closed && ends(s) && ends(t) {
                        continue;
                    }
                }
                let s_end = if s == alo {
                    Some(0)
                } else if s == ahi {
                    Some(1)
                } else {
                    None
                };
                let t_end = if t == blo {
                    Some(0)
                } else if t == bhi {
                    Some(1)
                } else {
                    None
                };
                match (s_end, t_end) {
                    (Some(_), Some(_)) => {}
                    (Some(e), None) => ev.push((cj, t, w.curves[ci].v[e])),
                    (None, Some(e)) => ev.push((ci, s, w.curves[cj].v[e])),
                    (None, None) => inn.push((ci, s, cj, t, ca.eval(s), false)),
                }
            }
        }
        (hits.len(), ev, inn)
    };
    // pieces in chunks, each chunk's pairs intersected in parallel and taken in piece
    // order, the budgets checked piece by piece as they come (a chunk bounds the work done
    // past a budget)
    for start in (0..ps.len()).step_by(MEET_CHUNK) {
        let met: Vec<Met> = (start..ps.len().min(start + MEET_CHUNK))
            .into_par_iter()
            .map_init(Vec::new, |hits, pi| meetings(pi, hits))
            .collect();
        for (n, ev, inn) in met {
            tests += n;
            if tests > max_pair_tests {
                return Err(TooMany(format!(
                    "more than {max_pair_tests} pairs of overlapping curve pieces to intersect \
                     (--limit pair-tests=N raises it)"
                )));
            }
            if inner.len() + events.len() > max_crossings {
                return Err(TooMany(format!(
                    "more than {max_crossings} crossings and junctions of curves (--limit \
                     crossings=N raises it)"
                )));
            }
            events.extend(ev);
            inner.extend(inn);
        }
    }
    // a spline that stands still over a knot span (repeated control points at a corner)
    // is cut at both ends of the standstill, which then falls away as a zero-length piece
    for &(ci, a0, a1) in &ps {
        let c = &w.curves[ci].curve;
        if let Curve::Nurbs(_) = c {
            let p0 = c.eval(a0);
            let still = [0.25, 0.5, 0.75, 1.0]
                .iter()
                .all(|f| c.eval(a0 + (a1 - a0) * f).dist(p0) <= exact);
            if still {
                inner.push((ci, a0, ci, a1, p0, true));
            }
        }
    }
    // held vertices split their curves
    for (v, x) in w.verts.iter().enumerate() {
        if x.alive {
            for &(c, t) in &x.hosts {
                if w.curves[c].live() {
                    events.push((c, t, v));
                }
            }
        }
    }
    // a curve's free end within the model's point resolution of another curve's interior is
    // a T-junction there, as an interior crossing that close to it would be: holding such an
    // end on the curve is left to this search when the two curves crossed there, and the
    // relaxation may since have moved them a hair apart (a line whose start was snapped
    // onto a third curve, 2e-12 from the end it crossed before)
    let point = w.tol.point;
    let cut_at: BTreeSet<(usize, usize)> = events.iter().map(|&(c, _, v)| (c, v)).collect();
    let mut near_ends: Vec<(usize, f64, usize)> = Vec::new();
    for (v, x) in w.verts.iter().enumerate() {
        // free ends only: where several curves meet, moving one more through the vertex
        // can make it cross their pieces beside it (stroke outlines meeting at a join)
        if !x.alive || w.inc[v].len() != 1 {
            continue;
        }
        tree.query(
            BBox {
                min: x.pos,
                max: x.pos,
            }
            .inflate(point),
            &mut hits,
        );
        let mut best: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
        for &h in &hits {
            let (cj, b0, b1) = ps[h as usize];
            let c = &w.curves[cj];
            if c.v[0] == v || c.v[1] == v || x.hosts.iter().any(|&(hc, _)| hc == cj) {
                continue;
            }
            let (t, d) = closest_in(&c.curve, b0, b1, x.pos);
            if d <= point && best.get(&cj).is_none_or(|b| d < b.1) {
                best.insert(cj, (t, d));
            }
        }
        for (cj, (t, _)) in best {
            let (lo, hi) = w.curves[cj].curve.range();
            let interior = t > lo && t < hi && {
                let q = w.curves[cj].curve.eval(t);
                let c = &w.curves[cj];
                q.dist(w.verts[c.v[0]].pos) > point && q.dist(w.verts[c.v[1]].pos) > point
            };
            if interior && !cut_at.contains(&(cj, v)) {
                near_ends.push((cj, t, v));
            }
        }
    }
    events.extend(near_ends);
    // vertices for interior crossings: an existing vertex within `same` (the model's point
    // resolution), or a new one
    let same = w.tol.point;
    let vtree = w.vertex_tree();
    let cell = 4.0 * same;
    let key = |p: P2| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    let mut created: BTreeSet<usize> = BTreeSet::new();
    let mut split_sources: BTreeMap<usize, BTreeSet<usize>> = BTreeMap::new();
    let mut still_at: BTreeSet<usize> = BTreeSet::new();
    let mut crossing_at: BTreeSet<usize> = BTreeSet::new();
    for (ci, s, cj, t, p, still) in inner {
        let mut best: Option<(f64, usize)> = None;
        vtree.query(BBox { min: p, max: p }.inflate(same), &mut hits);
        for &h in &hits {
            let d = w.verts[h as usize].pos.dist(p);
            if d <= same && best.is_none_or(|b| d < b.0) {
                best = Some((d, h as usize));
            }
        }
        if best.is_none() {
            let (kx, ky) = key(p);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    if let Some(list) = grid.get(&(kx + dx, ky + dy)) {
                        for &u in list {
                            let d = w.verts[u].pos.dist(p);
                            if d <= same && best.is_none_or(|b| d < b.0) {
                                best = Some((d, u));
                            }
                        }
                    }
                }
            }
        }
        let v = match best {
            Some((_, v)) => v,
            None => {
                let v = w.verts.len();
                w.verts.push(WVertex::new(p));
                w.inc.push(Vec::new());
                grid.entry(key(p)).or_default().push(v);
                created.insert(v);
                v
            }
        };
        if still {
            still_at.insert(v);
        } else {
            crossing_at.insert(v);
        }
        events.push((ci, s, v));
        events.push((cj, t, v));
    }
    for &(c, _, v) in &events {
        split_sources.entry(v).or_default().insert(c);
    }
    // assemble each curve's pieces
    let mut raw: Vec<(usize, f64, f64, usize, usize)> = Vec::new();
    let mut per_curve: Vec<Vec<(f64, usize)>> = vec![Vec::new(); w.curves.len()];
    for (c, t, v) in events {
        per_curve[c].push((t, v));
    }
    let mut split_vertices: BTreeSet<usize> = BTreeSet::new();
    for (ci, list) in per_curve.iter_mut().enumerate() {
        let c = &w.curves[ci];
        if !c.live() {
            continue;
        }
        let (lo, hi) = c.curve.range();
        list.push((lo, c.v[0]));
        list.push((hi, c.v[1]));
        list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // runs of one vertex along a negligible stretch (a standstill, a crossing found twice)
        // become one stop: the piece before ends where the run starts, the piece after
        // starts where it ends
        let mut kept: Vec<(f64, f64, usize)> = Vec::new();
        for &(t, v) in list.iter() {
            if !(t >= lo && t <= hi) {
                continue;
            }
            if let Some(last) = kept.last_mut() {
                let (lin, lout, lv) = *last;
                if lv == v && (t == lout || c.curve.length(lout, t) <= 4.0 * snap) {
                    last.1 = t;
                    continue;
                }
                if t <= lout || t <= lin {
                    continue;
                }
            }
            kept.push((t, t, v));
        }
        let n = kept.len();
        if n < 2 || kept[0].0 != lo || kept[n - 1].1 != hi {
            let label = c.label.clone();
            w.report.warn(format!(
                "{label}: its split points could not be ordered; the curve is left out"
            ));
            continue;
        }
        for k in &kept[1..n - 1] {
            split_vertices.insert(k.2);
        }
        for wdw in kept.windows(2) {
            if wdw[1].0 > wdw[0].1 {
                raw.push((ci, wdw[0].1, wdw[1].0, wdw[0].2, wdw[1].2));
            }
        }
    }
    for v in split_vertices {
        let mut src: Vec<String> = split_sources
            .get(&v)
            .map(|s| s.iter().map(|&c| w.curves[c].label.clone()).collect())
            .unwrap_or_default();
        src.extend(w.labels_at(v));
        let cause = if created.contains(&v) && crossing_at.contains(&v) {
            Cause::Crossing
        } else if still_at.contains(&v) && !crossing_at.contains(&v) {
            Cause::Standstill
        } else {
            Cause::Junction
        };
        w.report
            .act(ActionKind::Split, cause, w.verts[v].pos, 0.0, src);
    }
    let raw = collapse_short(w, raw);
    Ok(dedupe(w, raw))
}

/// The pieces of the live curves (curve, parameter interval), their boxes (inflated by the
/// exact tolerance, tagged with their index) and a box tree over them.
#[allow(clippy::type_complexity)]
fn piece_index(w: &Work) -> (Vec<(usize, f64, f64)>, Vec<(BBox, u32)>, BoxTree) {
    let mut ps: Vec<(usize, f64, f64)> = Vec::new();
    let mut boxes = Vec::new();
    for (i, c) in w.curves.iter().enumerate() {
        if !c.live() {
            continue;
        }
        for (a, b) in pieces(&c.curve) {
            boxes.push((
                piece_bbox(&c.curve, a, b).inflate(w.tol.exact),
                ps.len() as u32,
            ));
            ps.push((i, a, b));
        }
    }
    let tree = BoxTree::new(boxes.clone());
    (ps, boxes, tree)
}

/// Free curve ends a hair from another curve's interior — farther than the point
/// resolution, which the crossing search and the T-junction search after it use, but
/// closer than the model's validation can separate curves ([`crate::model::CHECK_FLATTEN`]
/// of the extent) — move onto that curve, and their own curve's end with them, so the
/// search finds the T-junction there. Holding ends on curves (`snap::hold_on_curves`) leaves
/// an end that lies on a curve to the search; relaxation can move the curve a hair from it
/// afterwards (two arcs a few 1e-7 apart refitted to one circle), and the validation would
/// then find the curve's chords crossing the end's curve beside the end. Each move is
/// reported as a snap onto the curve. Returns whether anything moved.
fn hold_ends_a_hair_off(w: &mut Work, ps: &[(usize, f64, f64)], tree: &BoxTree) -> bool {
    let point = w.tol.point;
    let near = (crate::model::CHECK_FLATTEN * w.tol.extent)
        .max(point)
        .min(0.5 * w.tol.snap);
    if near <= point {
        return false;
    }
    let mut hits = Vec::new();
    let mut moves: Vec<(usize, usize, P2, f64, usize)> = Vec::new(); // (vertex, own curve, to, distance, host)
    for (v, x) in w.verts.iter().enumerate() {
        if !x.alive || w.inc[v].len() != 1 || !x.hosts.is_empty() {
            continue;
        }
        let own = w.inc[v][0].0;
        tree.query(
            BBox {
                min: x.pos,
                max: x.pos,
            }
            .inflate(near),
            &mut hits,
        );
        let mut best: Option<(f64, usize, f64)> = None; // (distance, curve, parameter)
        for &h in &hits {
            let (cj, b0, b1) = ps[h as usize];
            let c = &w.curves[cj];
            if cj == own || c.v[0] == v || c.v[1] == v {
                continue;
            }
            let (t, d) = closest_in(&c.curve, b0, b1, x.pos);
            if d > point && d <= near && best.is_none_or(|b| (d, cj) < (b.0, b.1)) {
                best = Some((d, cj, t));
            }
        }
        let Some((d, cj, t)) = best else {
            continue;
        };
        let c = &w.curves[cj];
        let (lo, hi) = c.curve.range();
        let q = c.curve.eval(t);
        // in the interior, clear of the curve's own ends (those are vertex merges)
        if t > lo
            && t < hi
            && q.dist(w.verts[c.v[0]].pos) > near
            && q.dist(w.verts[c.v[1]].pos) > near
        {
            moves.push((v, own, q, d, cj));
        }
    }
    for &(v, own, q, d, host) in &moves {
        let from = w.verts[v].pos;
        w.verts[v].pos = q;
        w.fit_ends(own);
        let src = vec![w.curves[own].label.clone(), w.curves[host].label.clone()];
        w.report
            .act(ActionKind::Snap, Cause::OntoCurve, from, d, src);
    }
    !moves.is_empty()
}

/// Arcs whose circles are one circle for the healer — centres and radii within the snap
/// tolerance — are put on exactly one circle: the circle of the first of them
/// in the drawing's order. Their end vertices move onto it (radially, by at most that
/// distance; the other curves ending there follow), so the search finds where each arc's
/// ends lie on the other, cuts them there, and the overlapping pieces become one edge.
/// Left on two circles a few 1e-7 apart (a round cap refitted through an end that was
/// snapped, beside the cap of the next stroke about the same centre), they were cut at no
/// common vertex and their pieces crossed where the model is validated. An arc with an end
/// held on another curve keeps its circle (the vertex cannot leave its host), and an arc
/// refitted as it follows another arc's moved end may leave the circle it shared; [`meet`]
/// crosses arcs whose circles are not one within the touch distance. Each arc whose
/// ends moved farther than the floating-point resolution is reported as a snap, with that
/// distance (circles apart only by rounding are made one without a word).
fn one_circle_for_coincident_arcs(w: &mut Work) {
    use std::f64::consts::TAU;
    let tol = w.tol.snap;
    let exact = w.tol.exact;
    let arcs: Vec<usize> = (0..w.curves.len())
        .filter(|&i| w.curves[i].live() && matches!(w.curves[i].curve, Curve::Arc(_)))
        .collect();
    if arcs.len() < 2 {
        return;
    }
    let circle = |w: &Work, i: usize| match &w.curves[i].curve {
        Curve::Arc(a) => (a.center, a.radius),
        _ => unreachable!("only arcs are listed"),
    };
    // arcs by the grid cell of their centre, cells the tolerance wide
    let cell = |p: P2| ((p.x / tol).floor() as i64, (p.y / tol).floor() as i64);
    let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    for &i in &arcs {
        grid.entry(cell(circle(w, i).0)).or_default().push(i);
    }
    let mut settled: BTreeSet<usize> = BTreeSet::new();
    for &i in &arcs {
        if settled.contains(&i) {
            continue;
        }
        settled.insert(i);
        let (c0, r0) = circle(w, i);
        let (kx, ky) = cell(c0);
        let mut group: Vec<usize> = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(kx + dx, ky + dy)).into_iter().flatten() {
                    if settled.contains(&j) {
                        continue;
                    }
                    let (c, r) = circle(w, j);
                    if c.dist(c0) <= tol && (r - r0).abs() <= tol && (c != c0 || r != r0) {
                        group.push(j);
                    }
                }
            }
        }
        group.sort_unstable();
        for j in group {
            let Curve::Arc(a) = w.curves[j].curve.clone() else {
                continue;
            };
            let [v0, v1] = w.curves[j].v;
            let onto = |p: P2| {
                let d = p - c0;
                let n = d.norm();
                (n > 0.0).then(|| c0 + d * (r0 / n))
            };
            let (Some(q0), Some(q1)) = (onto(w.verts[v0].pos), onto(w.verts[v1].pos)) else {
                continue;
            };
            let moves = |w: &Work, v: usize, q: P2| w.verts[v].pos.dist(q) > exact;
            if (moves(w, v0, q0) && !w.verts[v0].hosts.is_empty())
                || (moves(w, v1, q1) && !w.verts[v1].hosts.is_empty())
            {
                continue;
            }
            let start = (q0.y - c0.y).atan2(q0.x - c0.x);
            let sweep = if v0 == v1 {
                TAU * a.sweep.signum()
            } else {
                let end = (q1.y - c0.y).atan2(q1.x - c0.x);
                let mut d = (end - start).rem_euclid(TAU);
                if a.sweep < 0.0 {
                    d -= TAU;
                }
                d
            };
            if !((sweep - a.sweep).abs() <= 1e-3 * TAU) || sweep == 0.0 {
                continue;
            }
            settled.insert(j);
            let moved = w.verts[v0].pos.dist(q0).max(w.verts[v1].pos.dist(q1));
            for (v, q) in [(v0, q0), (v1, q1)] {
                if moves(w, v, q) {
                    w.verts[v].pos = q;
                }
            }
            w.curves[j].curve = Curve::Arc(qdconvert_geom::Arc {
                center: c0,
                radius: r0,
                start,
                sweep,
            });
            // the other curves at the moved ends follow them
            for v in [v0, v1] {
                let others: Vec<usize> = w.inc[v]
                    .iter()
                    .map(|&(c, _)| c)
                    .filter(|&c| c != j && w.curves[c].alive)
                    .collect();
                for c in others {
                    w.fit_ends(c);
                }
            }
            if moved > exact {
                let src = vec![w.curves[j].label.clone(), w.curves[i].label.clone()];
                let at = w.curves[j].curve.eval(0.5);
                w.report
                    .act(ActionKind::Snap, Cause::SameCircle, at, moved, src);
            }
        }
    }
}

/// Straight lines that pass a circle or arc outside it, closer than the snap tolerance,
/// touch it: each such line becomes a polyline bent onto the circle at the closest point
/// (so the search finds the touch there as a meeting of the two curves, and cuts both).
/// Two curves that close are one point for the healer, as two vertices that close are; left
/// apart they bound a channel a few 1e-8 of the drawing wide that no partition resolves (a
/// nut drawn with its chamfer circle tangent to the flats, the flats' ends rounded to six
/// decimals: 7.5e-8 outside the circle over 4 mm). A line that crosses the circle instead
/// leaves a lens, whose two sides become one edge when their pieces are deduplicated.
/// Lines pass the circle farther than the tolerance from their own ends and from the
/// arc's (those are vertex snaps). Each bend is reported as a snap where the curves touch,
/// with the gap. Returns whether any line was bent.
fn bend_lines_onto_grazed_circles(w: &mut Work, ps: &[(usize, f64, f64)], tree: &BoxTree) -> bool {
    let reach = w.tol.snap;
    let exact = w.tol.exact;
    // a line's bend: (line parameter, point on the circle, gap, arc)
    type Bend = (f64, P2, f64, usize);
    let mut bends: Vec<(usize, Vec<Bend>)> = Vec::new();
    let mut hits = Vec::new();
    for (ci, c) in w.curves.iter().enumerate() {
        let Curve::Line(l) = &c.curve else { continue };
        if !c.live() {
            continue;
        }
        let (a, b) = (l.a, l.b);
        let d = b - a;
        let l2 = d.dot(d);
        if !(l2 > 0.0) {
            continue;
        }
        let len = l2.sqrt();
        tree.query(BBox::of_points([a, b]).inflate(reach), &mut hits);
        hits.sort_unstable();
        let mut found: Vec<Bend> = Vec::new();
        for &h in &hits {
            let (cj, b0, b1) = ps[h as usize];
            if cj == ci || found.iter().any(|f| f.3 == cj) {
                continue;
            }
            let arc_curve = &w.curves[cj].curve;
            let Curve::Arc(arc) = arc_curve else { continue };
            let u = (arc.center - a).dot(d) / l2;
            let foot = a + d * u;
            let h = foot.dist(arc.center);
            let gap = h - arc.radius;
            if !(gap > exact && gap <= reach) {
                continue;
            }
            // clear of the line's ends
            if u * len <= reach || (1.0 - u) * len <= reach {
                continue;
            }
            let q = arc.center + (foot - arc.center) * (arc.radius / h);
            let (t, dq) = closest_in(arc_curve, b0, b1, q);
            let (lo, hi) = arc_curve.range();
            let wc = &w.curves[cj];
            if dq > 4.0 * exact
                || t <= lo
                || t >= hi
                || q.dist(w.verts[wc.v[0]].pos) <= reach
                || q.dist(w.verts[wc.v[1]].pos) <= reach
            {
                continue;
            }
            found.push((u, q, gap, cj));
        }
        if found.is_empty() {
            continue;
        }
        found.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.3.cmp(&y.3)));
        // bends closer together than the tolerance are one (the nearer circle)
        let mut kept: Vec<Bend> = Vec::new();
        for f in found {
            match kept.last_mut() {
                Some(k) if (f.0 - k.0) * len <= reach => {
                    if f.2 < k.2 {
                        *k = f;
                    }
                }
                _ => kept.push(f),
            }
        }
        bends.push((ci, kept));
    }
    for (ci, kept) in &bends {
        let Curve::Line(l) = w.curves[*ci].curve.clone() else {
            continue;
        };
        let mut pts = vec![l.a];
        pts.extend(kept.iter().map(|k| k.1));
        pts.push(l.b);
        // parameters of the bends on the line, to move the vertices held on it
        let mut at = vec![0.0];
        at.extend(kept.iter().map(|k| k.0));
        at.push(1.0);
        for x in w.verts.iter_mut() {
            for host in x.hosts.iter_mut().filter(|host| host.0 == *ci) {
                let u = host.1;
                let k = at.partition_point(|&s| s <= u).clamp(1, at.len() - 1) - 1;
                host.1 = k as f64 + ((u - at[k]) / (at[k + 1] - at[k])).clamp(0.0, 1.0);
            }
        }
        w.curves[*ci].curve = Curve::Polyline(pts);
        for &(_, q, gap, cj) in kept {
            let src = vec![w.curves[*ci].label.clone(), w.curves[cj].label.clone()];
            w.report.act(ActionKind::Snap, Cause::Touch, q, gap, src);
        }
    }
    !bends.is_empty()
}

/// Pieces shorter than the model's endpoint tolerance ([`SHORT`] of the extent) have no
/// length the model accepts: their two vertices become one (the older, so a drawing's own
/// vertex wins over a crossing found a hair from it) when that moves no vertex farther than
/// the tolerance, and the piece is dropped. Such pieces come from crossings found a few
/// 1e-9 from a vertex or from each other (stroke outlines crossing at one place).
fn collapse_short(
    w: &mut Work,
    raw: Vec<(usize, f64, f64, usize, usize)>,
) -> Vec<(usize, f64, f64, usize, usize)> {
    let min_len = SHORT * w.tol.extent;
    // pieces no longer than the tolerance (ends that close first: the cheap test)
    let short: Vec<bool> = raw
        .iter()
        .map(|&(ci, t0, t1, v0, v1)| {
            w.verts[v0].pos.dist(w.verts[v1].pos) <= min_len
                && w.curves[ci].curve.length(t0, t1) <= min_len
        })
        .collect();
    let mut dsu = super::work::Dsu::new(w.verts.len());
    let mut merged = false;
    for (k, &(_, _, _, v0, v1)) in raw.iter().enumerate() {
        if v0 == v1 || !short[k] {
            continue;
        }
        let (ra, rb) = (dsu.find(v0), dsu.find(v1));
        if ra != rb && w.verts[ra].pos.dist(w.verts[rb].pos) <= min_len {
            dsu.union(ra, rb);
            merged = true;
        }
    }
    if !merged {
        return raw;
    }
    for v in 0..w.verts.len() {
        let r = dsu.find(v);
        if r != v && w.verts[v].alive {
            let (pv, pr) = (w.verts[v].pos, w.verts[r].pos);
            let pts = std::mem::take(&mut w.verts[v].points);
            w.verts[r].points.extend(pts);
            w.verts[v].alive = false;
            let mut src = w.labels_at(v);
            src.extend(w.labels_at(r));
            w.report
                .act(ActionKind::Merge, Cause::ZeroLength, pr, pv.dist(pr), src);
        }
    }
    raw.into_iter()
        .zip(short)
        .filter_map(|((ci, t0, t1, v0, v1), short)| {
            let (a, b) = (dsu.find(v0), dsu.find(v1));
            // a piece whose ends became one vertex goes when it is short; its ends may have
            // been farther apart than the tolerance (merged through a third vertex)
            let gone = a == b && (short || w.curves[ci].curve.length(t0, t1) <= min_len);
            (!gone).then_some((ci, t0, t1, a, b))
        })
        .collect()
}

/// The shortest piece the model takes, relative to the drawing's extent: its endpoint
/// tolerance ([`ModelBuilder`](crate::model::ModelBuilder) checks edge ends and lengths
/// against it, relative to the model's size, which is the drawing's extent unless healing
/// drops a part).
const SHORT: f64 = crate::model::ENDPOINT_TOL;

/// Merges pieces that run between the same vertices within the snap tolerance; builds the
/// edge list and each curve's edge sequence, then trims overshoots.
fn dedupe(w: &mut Work, raw: Vec<(usize, f64, f64, usize, usize)>) -> Edges {
    // the pieces grouped by their pair of end vertices, groups in the order of the pairs,
    // pieces in their own order within a group
    let ends = |i: usize| (raw[i].3.min(raw[i].4), raw[i].3.max(raw[i].4));
    let mut order: Vec<usize> = (0..raw.len()).collect();
    order.sort_by_key(|&i| (ends(i), i));
    // piece -> (edge, same direction as the edge)
    let mut piece_edge: Vec<(usize, bool)> = vec![(usize::MAX, true); raw.len()];
    let mut edges: Vec<WEdge> = Vec::with_capacity(raw.len());
    for g in order.chunk_by_mut(|&a, &b| ends(a) == ends(b)) {
        g.sort_by(|&a, &b| {
            let (ca, cb) = (&w.curves[raw[a].0], &w.curves[raw[b].0]);
            (
                kind_rank(&ca.curve),
                ca.entity.unwrap_or(usize::MAX),
                raw[a].0,
            )
                .cmp(&(
                    kind_rank(&cb.curve),
                    cb.entity.unwrap_or(usize::MAX),
                    raw[b].0,
                ))
                .then(raw[a].1.total_cmp(&raw[b].1))
        });
        let mut kept: Vec<usize> = Vec::new();
        for &i in g.iter() {
            let (ci, t0, t1, v0, v1) = raw[i];
            let mut hit = None;
            if g.len() > 1 {
                for &k in &kept {
                    let (ck, k0, k1, kv0, _) = raw[k];
                    let d = deviation(&w.curves[ck].curve, (k0, k1), &w.curves[ci].curve, (t0, t1));
                    let len = w.curves[ck]
                        .curve
                        .length(k0, k1)
                        .min(w.curves[ci].curve.length(t0, t1));
                    if d <= w.tol.coincident(len) {
                        let same = if v0 != v1 {
                            v0 == kv0
                        } else {
                            same_direction(
                                &w.curves[ci].curve,
                                (t0, t1),
                                &w.curves[ck].curve,
                                (k0, k1),
                            )
                        };
                        hit = Some((k, same, d));
                        break;
                    }
                }
            }
            match hit {
                Some((k, same, d)) => {
                    let (e, kdir) = piece_edge[k];
                    piece_edge[i] = (e, same == kdir);
                    edges[e].members.push((ci, same == kdir));
                    if w.curves[ci].role == Role::Boundary {
                        edges[e].role = Role::Boundary;
                    }
                    let c = &w.curves[ci].curve;
                    let at = c.eval(0.5 * (t0 + t1));
                    let src = vec![w.curves[raw[k].0].label.clone(), w.curves[ci].label.clone()];
                    w.report
                        .act(ActionKind::Merge, Cause::Duplicate, at, d, src);
                }
                None => {
                    piece_edge[i] = (edges.len(), true);
                    edges.push(WEdge {
                        curve: ci,
                        t0,
                        t1,
                        v: [v0, v1],
                        members: vec![(ci, true)],
                        role: w.curves[ci].role,
                        alive: true,
                    });
                    kept.push(i);
                }
            }
        }
    }
    let mut of_curve: Vec<Vec<(usize, bool)>> = vec![Vec::new(); w.curves.len()];
    for (i, r) in raw.iter().enumerate() {
        of_curve[r.0].push(piece_edge[i]);
    }
    // whole-curve duplicates follow the curve they duplicate
    for ci in 0..w.curves.len() {
        if let (true, Some((k, same))) = (w.curves[ci].alive, w.curves[ci].dup) {
            let mut k = k;
            let mut same = same;
            let mut guard = 0;
            while let Some((k2, s2)) = w.curves[k].dup {
                k = k2;
                same = same == s2;
                guard += 1;
                if guard > w.curves.len() {
                    break;
                }
            }
            let mut seq = of_curve[k].clone();
            if !same {
                seq.reverse();
                for x in &mut seq {
                    x.1 = !x.1;
                }
            }
            for &(e, dir) in &seq {
                edges[e].members.push((ci, dir));
                if w.curves[ci].role == Role::Boundary {
                    edges[e].role = Role::Boundary;
                }
            }
            of_curve[ci] = seq;
        }
    }
    let mut out = Edges { edges, of_curve };
    trim_overshoots(w, &mut out);
    out
}

/// Drops dangling edges no longer than the gap tolerance that end in a free curve end and
/// start at a junction of three or more edges: the bits of a line drawn past the line it
/// meets.
fn trim_overshoots(w: &mut Work, e: &mut Edges) {
    let gap = w.tol.gap;
    let mut deg = vec![0usize; w.verts.len()];
    for x in &e.edges {
        if x.alive {
            deg[x.v[0]] += 1;
            deg[x.v[1]] += 1;
        }
    }
    for i in 0..e.edges.len() {
        let x = &e.edges[i];
        if !x.alive || x.v[0] == x.v[1] {
            continue;
        }
        for end in 0..2 {
            let (v, o) = (x.v[end], x.v[1 - end]);
            if deg[v] == 1 && w.verts[v].free_end && deg[o] >= 3 {
                let c = &w.curves[x.curve].curve;
                let len = c.length(x.t0, x.t1);
                if len <= gap {
                    let src: Vec<String> = x
                        .members
                        .iter()
                        .map(|&(m, _)| w.curves[m].label.clone())
                        .collect();
                    let at = w.verts[v].pos;
                    deg[v] -= 1;
                    deg[o] -= 1;
                    e.edges[i].alive = false;
                    w.report
                        .act(ActionKind::Drop, Cause::Overshoot, at, len, src);
                    break;
                }
            }
        }
    }
}
