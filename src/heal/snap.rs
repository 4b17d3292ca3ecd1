//! Vertex stages of healing: intake, end-point clustering, exact end moves, whole-curve
//! duplicates, vertices onto curves (T-junctions), gap joins of free ends, and the
//! relaxation that makes every held vertex lie exactly on its curves.
//!
//! Clustering is a greedy sweep in a fixed priority order (ends shared exactly by more
//! curves first, then by position): a seed takes every unassigned point within the snap
//! tolerance of it, so no point moves farther than the tolerance (no chain drift), and two
//! vertices are always more than the tolerance apart.

use super::curves::{closest_in, is_full_turn, kind_rank, piece_bbox, pieces, samples, tangent};
use super::index::BoxTree;
use super::intersect::{meet, refine_meet, Piece};
use super::report::{ActionKind, Cause};
use super::tolerance::DrawingStats;
use super::work::{Dsu, Role, WCurve, WVertex, Work};
use super::HealOptions;
use importers::Drawing;
use qdconvert_geom::{BBox, Curve, P2};
use qdconvert_importers as importers;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Curves and points accepted from the drawing.
pub(crate) struct Intake {
    /// Curves (not yet with vertices).
    pub curves: Vec<WCurve>,
    /// Drawing curve index to work curve.
    pub entity_curve: Vec<Option<usize>>,
    /// Drawing points accepted, by index.
    pub points: Vec<usize>,
    /// What the tolerance rule needs.
    pub stats: DrawingStats,
}

fn curve_size(c: &Curve, len: f64) -> f64 {
    let (lo, hi) = c.range();
    if is_full_turn(c) || c.eval(lo) == c.eval(hi) {
        len / std::f64::consts::PI
    } else {
        len
    }
}

/// Takes the valid curves and points of the drawing; drops and reports the rest.
pub(crate) fn intake(
    d: &Drawing,
    o: &HealOptions,
    report: &mut super::report::HealReport,
) -> Intake {
    let mut curves = Vec::new();
    let mut entity_curve = vec![None; d.curves.len()];
    let mut region_curve = vec![false; d.curves.len()];
    for r in &d.regions {
        for l in &r.loops {
            for &i in l {
                if let Some(x) = region_curve.get_mut(i) {
                    *x = true;
                }
            }
        }
    }
    let mut bbox = BBox::EMPTY;
    let mut sizes = Vec::new();
    for (i, e) in d.curves.iter().enumerate() {
        let label = e.meta.label();
        let layer = e.meta.layer.as_deref();
        if o.layer_listed(&o.ignore_layers, layer) {
            report.act(
                ActionKind::Drop,
                Cause::IgnoredLayer,
                e.curve.bbox().center(),
                0.0,
                vec![label],
            );
            continue;
        }
        // polylines lose repeated points (zero-length segments)
        let mut curve = e.curve.clone();
        if let Curve::Polyline(pts) = &mut curve {
            let before = pts.len();
            let mut kept: Vec<P2> = Vec::with_capacity(before);
            for &q in pts.iter() {
                if let Some(&l) = kept.last() {
                    if l.dist(q) <= 2f64.powi(-44) * l.x.abs().max(l.y.abs()) || l == q {
                        continue;
                    }
                }
                kept.push(q);
            }
            if kept.len() < before && kept.len() >= 2 {
                report.act(
                    ActionKind::Drop,
                    Cause::ZeroLength,
                    kept[0],
                    0.0,
                    vec![label.clone()],
                );
            }
            if kept.len() >= 2 {
                *pts = kept;
            }
        }
        if let Err(err) = curve.validate() {
            let at = curve.bbox().center();
            let at = if at.is_finite() {
                at
            } else {
                P2::new(0.0, 0.0)
            };
            report.warn(format!("{label}: {err}; dropped"));
            report.act(ActionKind::Drop, Cause::Invalid, at, 0.0, vec![label]);
            continue;
        }
        let cb = curve.bbox();
        let (lo, hi) = curve.range();
        let len = curve.length(lo, hi);
        if !(cb.min.is_finite() && cb.max.is_finite() && len.is_finite()) {
            report.warn(format!("{label}: geometry is not finite; dropped"));
            report.act(
                ActionKind::Drop,
                Cause::Invalid,
                P2::new(0.0, 0.0),
                0.0,
                vec![label],
            );
            continue;
        }
        if !(len > 0.0) {
            report.act(
                ActionKind::Drop,
                Cause::ZeroLength,
                curve.start(),
                0.0,
                vec![label],
            );
            continue;
        }
        let role = if o.faces_layers.is_empty()
            || region_curve[i]
            || o.layer_listed(&o.faces_layers, layer)
            || o.layer_listed(&o.hole_layers, layer)
            || o.layer_listed(&o.remove_layers, layer)
        {
            Role::Boundary
        } else {
            Role::Embedded
        };
        bbox = bbox.union(cb);
        sizes.push(curve_size(&curve, len));
        entity_curve[i] = Some(curves.len());
        curves.push(WCurve {
            curve: curve.clone(),
            entity: Some(i),
            label,
            layer: e.meta.layer.clone(),
            name: e.meta.name.clone(),
            v: [0, 0],
            alive: true,
            dup: None,
            length: len,
            role,
        });
    }
    let mut points = Vec::new();
    for (j, p) in d.points.iter().enumerate() {
        if o.layer_listed(&o.ignore_layers, p.meta.layer.as_deref()) {
            continue;
        }
        if !p.at.is_finite() {
            report.warn(format!("{}: point is not finite; dropped", p.meta.label()));
            report.act(
                ActionKind::Drop,
                Cause::Invalid,
                P2::new(0.0, 0.0),
                0.0,
                vec![p.meta.label()],
            );
            continue;
        }
        bbox.add(p.at);
        points.push(j);
    }
    let (extent, max_coord) = if bbox.is_empty() {
        (0.0, 0.0)
    } else {
        (
            bbox.diagonal(),
            bbox.min
                .x
                .abs()
                .max(bbox.min.y.abs())
                .max(bbox.max.x.abs())
                .max(bbox.max.y.abs()),
        )
    };
    let stats = DrawingStats {
        extent,
        max_coord,
        sizes,
        millimetre: (d.unit == importers::LengthUnit::Millimetre).then(|| o.frame.to_model(1.0)),
        stated: d.tolerance,
    };
    Intake {
        curves,
        entity_curve,
        points,
        stats,
    }
}

/// What a clustered point is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Item {
    /// An end of a curve.
    End(usize, usize),
    /// An isolated drawing point.
    Point(usize),
}

/// Merges curve ends and points within the snap tolerance into vertices (see the module
/// documentation), records snaps and closures, and sets every curve's end vertices.
pub(crate) fn cluster(w: &mut Work, d: &Drawing, points: &[usize]) {
    let mut items: Vec<(P2, Item)> = Vec::new();
    for (i, c) in w.curves.iter().enumerate() {
        let (lo, hi) = c.curve.range();
        items.push((c.curve.eval(lo), Item::End(i, 0)));
        items.push((c.curve.eval(hi), Item::End(i, 1)));
    }
    for &j in points {
        items.push((d.points[j].at, Item::Point(j)));
    }
    let n = items.len();
    // exact multiplicities
    let mut by_pos: Vec<usize> = (0..n).collect();
    // (parallel sorts: both orders are total, ties broken by index)
    by_pos.par_sort_unstable_by(|&a, &b| {
        items[a]
            .0
            .x
            .total_cmp(&items[b].0.x)
            .then(items[a].0.y.total_cmp(&items[b].0.y))
            .then(a.cmp(&b))
    });
    let mut mult = vec![1usize; n];
    let mut group = vec![0usize; n];
    let mut k = 0;
    while k < n {
        let mut e = k + 1;
        while e < n && items[by_pos[e]].0 == items[by_pos[k]].0 {
            e += 1;
        }
        for &i in &by_pos[k..e] {
            mult[i] = e - k;
            group[i] = by_pos[k];
        }
        k = e;
    }
    let mut order: Vec<usize> = (0..n).collect();
    let class = |it: &Item| match it {
        Item::End(..) => 0u8,
        Item::Point(_) => 1,
    };
    order.par_sort_unstable_by(|&a, &b| {
        class(&items[a].1)
            .cmp(&class(&items[b].1))
            .then(mult[b].cmp(&mult[a]))
            .then(items[a].0.x.total_cmp(&items[b].0.x))
            .then(items[a].0.y.total_cmp(&items[b].0.y))
            .then(a.cmp(&b))
    });
    let tree = BoxTree::new(
        items
            .iter()
            .enumerate()
            .map(|(i, it)| {
                (
                    BBox {
                        min: it.0,
                        max: it.0,
                    },
                    i as u32,
                )
            })
            .collect(),
    );
    // loop detection: curves join their two ends, equal positions are one point
    let mut dsu = Dsu::new(n);
    for i in 0..w.curves.len() {
        dsu.union(2 * i, 2 * i + 1);
    }
    for (i, &g) in group.iter().enumerate().take(n) {
        dsu.union(i, g);
    }
    let snap = w.tol.snap;
    let mut cl = vec![usize::MAX; n];
    let mut verts: Vec<WVertex> = Vec::new();
    let mut hits = Vec::new();
    let mut worst_feature: Option<(f64, String)> = None;
    for &s in &order {
        if cl[s] != usize::MAX {
            continue;
        }
        let id = verts.len();
        let seed = items[s].0;
        verts.push(WVertex::new(seed));
        tree.query(
            BBox {
                min: seed,
                max: seed,
            }
            .inflate(snap),
            &mut hits,
        );
        let mut moved: Vec<usize> = Vec::new();
        let mut members = Vec::new();
        for &h in &hits {
            let h = h as usize;
            if cl[h] == usize::MAX && items[h].0.dist(seed) <= snap {
                cl[h] = id;
                members.push(h);
                if items[h].0 != seed {
                    moved.push(h);
                }
            }
        }
        if moved.is_empty() {
            continue;
        }
        let dist = moved
            .iter()
            .map(|&m| items[m].0.dist(seed))
            .fold(0.0, f64::max);
        let mut groups: Vec<usize> = members.iter().map(|&m| group[m]).collect();
        groups.sort_unstable();
        groups.dedup();
        let mut roots: Vec<usize> = groups.iter().map(|&g| dsu.find(g)).collect();
        roots.sort_unstable();
        roots.dedup();
        let closes = roots.len() < groups.len();
        for g in &groups {
            dsu.union(groups[0], *g);
        }
        let mut sources = Vec::new();
        let mut only_points = true;
        for &m in &members {
            match items[m].1 {
                Item::End(c, _) => {
                    only_points = false;
                    sources.push(w.curves[c].label.clone());
                    let len = w.curves[c].length;
                    if snap > len && worst_feature.as_ref().is_none_or(|(l, _)| len < *l) {
                        worst_feature = Some((len, w.curves[c].label.clone()));
                    }
                }
                Item::Point(j) => sources.push(d.points[j].meta.label()),
            }
        }
        let (kind, cause) = if closes {
            (ActionKind::Closure, Cause::Endpoints)
        } else if only_points || moved.iter().all(|&m| matches!(items[m].1, Item::Point(_))) {
            (ActionKind::Snap, Cause::Point)
        } else {
            (ActionKind::Snap, Cause::Endpoints)
        };
        w.report.act(kind, cause, seed, dist, sources);
    }
    for (i, it) in items.iter().enumerate() {
        match it.1 {
            Item::End(c, e) => w.curves[c].v[e] = cl[i],
            Item::Point(j) => verts[cl[i]].points.push(j),
        }
    }
    w.verts = verts;
    if let Some((len, label)) = worst_feature {
        w.report.warn(format!(
            "snap tolerance {snap:e} exceeds the smallest feature it touches: {label} of length {len:e}; such geometry collapses"
        ));
    }
}

/// Moves every curve's ends exactly onto its vertices; curves whose two ends became one
/// vertex and that enclose nothing (lines, or shorter than four snap tolerances) are dropped.
pub(crate) fn fit_all_ends(w: &mut Work) {
    let snap = w.tol.snap;
    for ci in 0..w.curves.len() {
        if !w.curves[ci].alive {
            continue;
        }
        let c = &w.curves[ci];
        if c.v[0] == c.v[1] {
            let (lo, hi) = c.curve.range();
            let len = c.curve.length(lo, hi);
            if matches!(c.curve, Curve::Line(_)) || len <= 4.0 * snap {
                let at = w.verts[c.v[0]].pos;
                let label = c.label.clone();
                w.curves[ci].alive = false;
                w.report
                    .act(ActionKind::Drop, Cause::Collapsed, at, len, vec![label]);
                continue;
            }
        }
        w.fit_ends(ci);
    }
    w.rebuild_incidence();
}

/// Sample distance from curve `a` to curve `b` (largest of the closest distances of a few
/// points of each to the other), for duplicate tests.
pub(crate) fn deviation(a: &Curve, ar: (f64, f64), b: &Curve, br: (f64, f64)) -> f64 {
    let mut d: f64 = 0.0;
    for p in samples(a, ar.0, ar.1, 5) {
        d = d.max(closest_in(b, br.0, br.1, p).1);
    }
    for p in samples(b, br.0, br.1, 5) {
        d = d.max(closest_in(a, ar.0, ar.1, p).1);
    }
    d
}

/// Whether two closed or open curves with the same end vertices run the same way.
pub(crate) fn same_direction(a: &Curve, ar: (f64, f64), b: &Curve, br: (f64, f64)) -> bool {
    // compare where a point a quarter along `a` lands on `b` with a point three quarters along
    let q1 = a.eval(ar.0 + 0.25 * (ar.1 - ar.0));
    let q3 = a.eval(ar.0 + 0.75 * (ar.1 - ar.0));
    let t1 = closest_in(b, br.0, br.1, q1).0;
    let t3 = closest_in(b, br.0, br.1, q3).0;
    t1 <= t3
}

/// Marks curves that run along another curve between the same vertices (within the snap
/// tolerance) as its duplicates: the drawing's LINE under a hatch boundary, a CIRCLE drawn
/// twice. Closed curves are compared whatever their seam vertices: a circle drawn again as
/// a full-turn arc that starts elsewhere is the same loop.
pub(crate) fn merge_duplicate_curves(w: &mut Work) {
    merge_duplicates_between_same_vertices(w);
    merge_duplicate_loops(w);
}

/// Closed curves (seam at one vertex) that run along another closed curve within the snap
/// tolerance, with their seams anywhere: candidates are the pairs whose boxes agree within
/// the tolerance (a sweep over the boxes sorted by their left side).
fn merge_duplicate_loops(w: &mut Work) {
    let snap = w.tol.snap;
    let mut loops: Vec<(qdconvert_geom::BBox, usize)> = w
        .curves
        .iter()
        .enumerate()
        .filter(|(_, c)| c.live() && c.v[0] == c.v[1])
        .map(|(i, c)| (c.curve.bbox(), i))
        .collect();
    if loops.len() < 2 {
        return;
    }
    // the curve kept of a pair is the one the vertex groups would keep
    loops.sort_by(|a, b| {
        a.0.min
            .x
            .total_cmp(&b.0.min.x)
            .then(rank_key(w, a.1).cmp(&rank_key(w, b.1)))
    });
    for ai in 0..loops.len() {
        for bi in ai + 1..loops.len() {
            let (ba, a) = loops[ai];
            let (bb, b) = loops[bi];
            if bb.min.x - ba.min.x > snap {
                break;
            }
            if !w.curves[a].live() || !w.curves[b].live() {
                continue;
            }
            let close = (ba.max.x - bb.max.x).abs() <= snap
                && (ba.min.y - bb.min.y).abs() <= snap
                && (ba.max.y - bb.max.y).abs() <= snap;
            if !close {
                continue;
            }
            let (k, i) = if rank_key(w, a) <= rank_key(w, b) {
                (a, b)
            } else {
                (b, a)
            };
            let (ck, ci) = (&w.curves[k], &w.curves[i]);
            let d = deviation(&ck.curve, ck.curve.range(), &ci.curve, ci.curve.range());
            if d > w.tol.coincident(ck.length.min(ci.length)) {
                continue;
            }
            let same = same_direction(&ci.curve, ci.curve.range(), &ck.curve, ck.curve.range());
            mark_duplicate(w, i, k, same, d);
        }
    }
}

/// Marks curve `i` as a duplicate of `k` (running the same way when `same`, `d` apart):
/// `k` takes over its boundary role, and the merge is reported.
fn mark_duplicate(w: &mut Work, i: usize, k: usize, same: bool, d: f64) {
    w.curves[i].dup = Some((k, same));
    if w.curves[i].role == Role::Boundary {
        w.curves[k].role = Role::Boundary;
    }
    let c = &w.curves[i].curve;
    let (lo, hi) = c.range();
    let at = c.eval(0.5 * (lo + hi));
    let src = vec![w.curves[k].label.clone(), w.curves[i].label.clone()];
    w.report
        .act(ActionKind::Merge, Cause::Duplicate, at, d, src);
}

/// Which of two duplicates is kept: the simpler kind, then the earlier entity and curve.
fn rank_key(w: &Work, i: usize) -> (u8, usize, usize) {
    let c = &w.curves[i];
    (kind_rank(&c.curve), c.entity.unwrap_or(usize::MAX), i)
}

/// Duplicates among curves with the same end vertices.
fn merge_duplicates_between_same_vertices(w: &mut Work) {
    let mut groups: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (i, c) in w.curves.iter().enumerate() {
        if c.live() {
            groups
                .entry((c.v[0].min(c.v[1]), c.v[0].max(c.v[1])))
                .or_default()
                .push(i);
        }
    }
    for (_, mut g) in groups {
        if g.len() < 2 {
            continue;
        }
        g.sort_by_key(|&i| rank_key(w, i));
        let mut kept: Vec<usize> = Vec::new();
        for &i in &g {
            let mut hit = None;
            for &k in &kept {
                let (a, b) = (&w.curves[k], &w.curves[i]);
                let d = deviation(&a.curve, a.curve.range(), &b.curve, b.curve.range());
                if d <= w.tol.coincident(a.length.min(b.length)) {
                    let same = if a.v[0] != a.v[1] {
                        a.v[0] == b.v[0]
                    } else {
                        same_direction(&b.curve, b.curve.range(), &a.curve, a.curve.range())
                    };
                    hit = Some((k, same, d));
                    break;
                }
            }
            match hit {
                Some((k, same, d)) => {
                    mark_duplicate(w, i, k, same, d);
                }
                None => kept.push(i),
            }
        }
    }
}

/// The pieces of the live curves, and a tree over their boxes.
pub(crate) struct PieceIndex {
    /// `(curve, t0, t1)`.
    pub pieces: Vec<(usize, f64, f64)>,
    /// Tree over the pieces' boxes; ids index `pieces`.
    pub tree: BoxTree,
}

impl PieceIndex {
    /// Indexes the live curves of `w`.
    pub fn new(w: &Work) -> PieceIndex {
        let mut ps = Vec::new();
        let mut boxes = Vec::new();
        for (i, c) in w.curves.iter().enumerate() {
            if !c.live() {
                continue;
            }
            for (a, b) in pieces(&c.curve) {
                boxes.push((piece_bbox(&c.curve, a, b), ps.len() as u32));
                ps.push((i, a, b));
            }
        }
        PieceIndex {
            pieces: ps,
            tree: BoxTree::new(boxes),
        }
    }

    /// For each live curve with a piece within `r` of `p`: `(curve, t, distance)` of its
    /// closest point among those pieces, sorted by curve.
    pub fn near(&self, w: &Work, p: P2, r: f64, hits: &mut Vec<u32>) -> Vec<(usize, f64, f64)> {
        self.tree.query(BBox { min: p, max: p }.inflate(r), hits);
        let mut best: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
        for &h in hits.iter() {
            let (ci, a, b) = self.pieces[h as usize];
            let c = &w.curves[ci];
            if !c.live() {
                continue;
            }
            let (t, d) = closest_in(&c.curve, a, b, p);
            let e = best.entry(ci).or_insert((t, f64::INFINITY));
            if d < e.1 {
                *e = (t, d);
            }
        }
        best.into_iter().map(|(c, (t, d))| (c, t, d)).collect()
    }

    /// Pieces of curve `ci` whose boxes come within `r` of `p`.
    pub fn pieces_near(&self, ci: usize, p: P2, r: f64, hits: &mut Vec<u32>) -> Vec<(f64, f64)> {
        self.tree.query(BBox { min: p, max: p }.inflate(r), hits);
        hits.iter()
            .map(|&h| self.pieces[h as usize])
            .filter(|x| x.0 == ci)
            .map(|x| (x.1, x.2))
            .collect()
    }
}

/// True when the point of curve `ci` at `t` may hold vertex `v`: inside the curve, away from
/// its ends, and, when `v` is itself an end of the curve, far along the curve from that end.
fn may_host(w: &Work, v: usize, ci: usize, t: f64, away: f64) -> bool {
    let c = &w.curves[ci];
    let (lo, hi) = c.curve.range();
    if !(t > lo && t < hi) {
        return false;
    }
    let q = c.curve.eval(t);
    for e in 0..2 {
        if q.dist(w.verts[c.v[e]].pos) <= away {
            return false;
        }
        if c.v[e] == v {
            let te = if e == 0 { lo } else { hi };
            if c.curve.length(te.min(t), te.max(t)) <= 4.0 * away.max(w.tol.snap) {
                return false;
            }
        }
    }
    true
}

/// The meeting point of curves `a` and `b` nearest `p` within `r`, as parameters.
fn meeting_near(
    w: &Work,
    idx: &PieceIndex,
    a: usize,
    b: usize,
    p: P2,
    r: f64,
    hits: &mut Vec<u32>,
) -> Option<(f64, f64, P2)> {
    let pa = idx.pieces_near(a, p, r, hits);
    let pb = idx.pieces_near(b, p, r, hits);
    let (ca, cb) = (&w.curves[a].curve, &w.curves[b].curve);
    let mut best: Option<(f64, f64, P2)> = None;
    for &(a0, a1) in &pa {
        for &(b0, b1) in &pb {
            let hits2 = meet(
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
                w.tol.exact,
                w.tol.exact,
                w.tol.exact,
            );
            for (s, t) in hits2 {
                let q = ca.eval(s);
                if q.dist(p) <= r && best.is_none_or(|bq| q.dist(p) < bq.2.dist(p)) {
                    best = Some((s, t, q));
                }
            }
        }
    }
    best
}

/// Connectivity of vertices through live curves and holds, for loop detection.
fn connectivity(w: &Work) -> Dsu {
    let mut dsu = Dsu::new(w.verts.len());
    for c in &w.curves {
        if c.alive {
            dsu.union(c.v[0], c.v[1]);
        }
    }
    for (v, x) in w.verts.iter().enumerate() {
        for &(ci, _) in &x.hosts {
            dsu.union(v, w.curves[ci].v[0]);
        }
    }
    dsu
}

/// Vertices within the snap tolerance of a curve's interior are held on that curve (two
/// curves: at their meeting point); the relaxation then moves them there exactly.
pub(crate) fn hold_on_curves(w: &mut Work, idx: &PieceIndex) {
    let snap = w.tol.snap;
    let exact = w.tol.exact;
    let mut hits = Vec::new();
    let mut dsu = connectivity(w);
    for v in 0..w.verts.len() {
        if !w.verts[v].alive || !w.verts[v].hosts.is_empty() {
            continue;
        }
        let p = w.verts[v].pos;
        let mut cands: Vec<(f64, usize, f64)> = idx
            .near(w, p, snap, &mut hits)
            .into_iter()
            .filter(|&(ci, t, d)| d <= snap && may_host(w, v, ci, t, exact))
            .map(|(ci, t, d)| (d, ci, t))
            .collect();
        // a curve the vertex's own curves meet within reach is no T-junction: the curves
        // cross (or touch) there and splitting cuts them at the true meeting point; holding
        // the vertex as well would put a second junction a hair from it (a trace's corner
        // beside a pad it crosses)
        cands.retain(|&(_, ci, _)| {
            !w.inc[v].iter().any(|&(own, _)| {
                own != ci && meeting_near(w, idx, own, ci, p, 2.0 * snap, &mut hits).is_some()
            })
        });
        if cands.is_empty() {
            continue;
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let (_, c0, t0) = cands[0];
        let mut hosts = vec![(c0, t0)];
        if let Some(&(_, c1, _)) = cands.get(1) {
            if let Some((s, t, _)) = meeting_near(w, idx, c0, c1, p, 2.0 * snap, &mut hits) {
                let crossing = match (
                    tangent(&w.curves[c0].curve, s, true),
                    tangent(&w.curves[c1].curve, t, true),
                ) {
                    (Some(a), Some(b)) => a.cross(b).abs() > 1e-6,
                    _ => false,
                };
                // curves running along each other hold the vertex on the nearer one only
                if crossing && may_host(w, v, c0, s, exact) && may_host(w, v, c1, t, exact) {
                    hosts = vec![(c0, s), (c1, t)];
                }
            }
        }
        let mut sources = w.labels_at(v);
        let mut closes = false;
        for &(ci, _) in &hosts {
            sources.push(w.curves[ci].label.clone());
            let cv = w.curves[ci].v[0];
            if dsu.find(cv) == dsu.find(v) && !w.inc[v].is_empty() {
                closes = true;
            }
            dsu.union(cv, v);
        }
        let kind = if closes {
            ActionKind::Closure
        } else {
            ActionKind::Snap
        };
        w.pending.push((v, kind, Cause::OntoCurve, sources));
        let x = &mut w.verts[v];
        x.hosts = hosts;
        // the curves it is held on may still move by a gap join at their ends
        x.reach = 2.0 * w.tol.gap.max(snap);
    }
}

/// A candidate join of a free end.
#[derive(Clone, Copy, Debug)]
enum Target {
    /// Another vertex.
    Vertex(usize),
    /// A curve's interior at a parameter.
    Curve(usize, f64),
}

/// Joins free curve ends to the nearest vertex or curve within the gap tolerance, nearest
/// gaps first. An end moves when its curve can carry the move (a quarter of its length);
/// otherwise a straight bridge edge closes the gap. Overshoots (a free end just past a curve
/// its own curve crosses) are left for trimming.
pub(crate) fn join_gaps(w: &mut Work, idx: &PieceIndex) {
    let gap = w.tol.gap;
    let snap = w.tol.snap;
    let free: Vec<usize> = (0..w.verts.len()).filter(|&v| is_free(w, v)).collect();
    for &v in &free {
        w.verts[v].free_end = true;
    }
    if !(gap > snap) || free.is_empty() {
        return;
    }
    let vtree = w.vertex_tree();
    let mut hits = Vec::new();
    let mut cands: Vec<(f64, usize, u8, usize, f64)> = Vec::new();
    for &v in &free {
        let p = w.verts[v].pos;
        let (own, _) = w.inc[v][0];
        vtree.query(BBox { min: p, max: p }.inflate(gap), &mut hits);
        for &h in &hits {
            let u = h as usize;
            if u != v && w.verts[u].alive {
                let dd = w.verts[u].pos.dist(p);
                if dd <= gap {
                    cands.push((dd, v, 0, u, 0.0));
                }
            }
        }
        for (ci, t, dd) in idx.near(w, p, gap, &mut hits) {
            if ci == own || dd > gap || !may_host(w, v, ci, t, gap) {
                continue;
            }
            // an overshoot: the free end's own curve crosses this curve close by
            if meeting_near(w, idx, own, ci, p, 2.0 * gap, &mut hits).is_some() {
                continue;
            }
            cands.push((dd, v, 1, ci, t));
        }
    }
    cands.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then(a.1.cmp(&b.1))
            .then(a.2.cmp(&b.2))
            .then(a.3.cmp(&b.3))
    });
    let mut dsu = connectivity(w);
    for (dist, v, kind, target, t) in cands {
        if !is_free(w, v) {
            continue;
        }
        let target = if kind == 0 {
            Target::Vertex(target)
        } else {
            Target::Curve(target, t)
        };
        let (own, end) = w.inc[v][0];
        let allowance = 0.25 * w.curves[own].length;
        let p = w.verts[v].pos;
        let mut sources = vec![w.curves[own].label.clone()];
        match target {
            Target::Vertex(u) => {
                if !w.verts[u].alive || u == v {
                    continue;
                }
                sources.extend(w.labels_at(u));
                let closes = dsu.find(u) == dsu.find(v);
                dsu.union(u, v);
                let q = w.verts[u].pos;
                if dist <= allowance {
                    // merge v into u
                    w.curves[own].v[end] = u;
                    w.inc[u].push((own, end));
                    w.inc[v].clear();
                    let pts = std::mem::take(&mut w.verts[v].points);
                    w.verts[u].points.extend(pts);
                    w.verts[v].alive = false;
                    w.verts[v].free_end = false;
                    let c = &w.curves[own];
                    if c.v[0] == c.v[1]
                        && (matches!(c.curve, Curve::Line(_)) || c.length <= 4.0 * snap)
                    {
                        let label = c.label.clone();
                        let len = c.length;
                        w.curves[own].alive = false;
                        w.inc[u].retain(|&(ci, _)| ci != own);
                        w.report
                            .act(ActionKind::Drop, Cause::Collapsed, q, len, vec![label]);
                        continue;
                    }
                    w.fit_ends(own);
                    if w.verts[u].free_end && !is_free(w, u) {
                        w.verts[u].free_end = false;
                    }
                    let kind = if closes {
                        ActionKind::Closure
                    } else {
                        ActionKind::Snap
                    };
                    w.report.act(kind, Cause::Gap, q, dist, sources);
                } else {
                    bridge(w, v, u, &sources);
                    w.verts[v].free_end = false;
                    if w.verts[u].free_end && !is_free(w, u) {
                        w.verts[u].free_end = false;
                    }
                    let kind = if closes {
                        ActionKind::Closure
                    } else {
                        ActionKind::Snap
                    };
                    w.report.act(kind, Cause::Bridge, p.mid(q), dist, sources);
                }
            }
            Target::Curve(ci, t) => {
                if !w.curves[ci].live() {
                    continue;
                }
                sources.push(w.curves[ci].label.clone());
                let cv = w.curves[ci].v[0];
                let closes = dsu.find(cv) == dsu.find(v);
                dsu.union(cv, v);
                let q = w.curves[ci].curve.eval(t);
                let kind = if closes {
                    ActionKind::Closure
                } else {
                    ActionKind::Snap
                };
                if dist <= allowance {
                    let x = &mut w.verts[v];
                    x.hosts = vec![(ci, t)];
                    x.reach = 2.0 * gap;
                    x.free_end = false;
                    w.pending.push((v, kind, Cause::Gap, sources));
                } else {
                    let u = w.verts.len();
                    let mut nv = WVertex::new(q);
                    nv.hosts = vec![(ci, t)];
                    nv.reach = 2.0 * gap;
                    w.verts.push(nv);
                    w.inc.push(Vec::new());
                    dsu.grow(w.verts.len());
                    dsu.union(u, v);
                    bridge(w, v, u, &sources);
                    w.verts[v].free_end = false;
                    w.report.act(kind, Cause::Bridge, p.mid(q), dist, sources);
                }
            }
        }
    }
}

/// A free end: a live vertex with one curve end, not held on a curve, no point, and not
/// the seam of a closed curve.
fn is_free(w: &Work, v: usize) -> bool {
    let x = &w.verts[v];
    if !x.alive || !x.hosts.is_empty() || !x.points.is_empty() {
        return false;
    }
    let inc = &w.inc[v];
    inc.len() == 1 && {
        let c = &w.curves[inc[0].0];
        c.alive && c.v[0] != c.v[1]
    }
}

/// A new straight curve from vertex `a` to vertex `b`.
fn bridge(w: &mut Work, a: usize, b: usize, sources: &[String]) -> usize {
    let (pa, pb) = (w.verts[a].pos, w.verts[b].pos);
    let i = w.curves.len();
    let mut labels = sources.to_vec();
    labels.sort();
    labels.dedup();
    let layer = w.inc[a]
        .first()
        .and_then(|&(c, _)| w.curves[c].layer.clone());
    w.curves.push(WCurve {
        curve: Curve::line(pa, pb),
        entity: None,
        label: format!("BRIDGE ({})", labels.join(", ")),
        layer,
        name: None,
        v: [a, b],
        alive: true,
        dup: None,
        length: pa.dist(pb),
        role: Role::Boundary,
    });
    w.inc[a].push((i, 0));
    w.inc[b].push((i, 1));
    i
}

/// Moves every held vertex onto its curve(s) and refits the curves that end there, round
/// after round, until nothing moves by more than a hundredth of the floating-point
/// resolution. Chains of holds (a vertex on a curve whose own end is held on another) settle
/// geometrically. A vertex that would drift beyond its reach is released and reported.
pub(crate) fn relax(w: &mut Work) {
    settle(w);
    // holds are reported where the vertices came to rest
    for (v, kind, cause, sources) in std::mem::take(&mut w.pending) {
        let x = &w.verts[v];
        w.report
            .act(kind, cause, x.pos, x.pos.dist(x.home), sources);
    }
}

fn settle(w: &mut Work) {
    let held: Vec<usize> = (0..w.verts.len())
        .filter(|&v| w.verts[v].alive && !w.verts[v].hosts.is_empty())
        .collect();
    if held.is_empty() {
        return;
    }
    let exact = w.tol.exact;
    for _round in 0..200 {
        let mut worst: f64 = 0.0;
        for &v in &held {
            if w.verts[v].hosts.is_empty() {
                continue;
            }
            let p = w.verts[v].pos;
            let target = match w.verts[v].hosts.as_slice() {
                [(c, t)] => {
                    let c = *c;
                    let cur = &w.curves[c].curve;
                    let (s, _) = closest_near(cur, *t, p);
                    Some((vec![(c, s)], cur.eval(s)))
                }
                [(c1, t1), (c2, t2)] => {
                    let (c1, c2) = (*c1, *c2);
                    let (a, b) = (&w.curves[c1].curve, &w.curves[c2].curve);
                    let (ra, rb) = (a.range(), b.range());
                    refine_meet(
                        Piece {
                            curve: a,
                            t0: ra.0,
                            t1: ra.1,
                        },
                        Piece {
                            curve: b,
                            t0: rb.0,
                            t1: rb.1,
                        },
                        *t1,
                        *t2,
                        40,
                    )
                    .map(|(s, t, _)| (vec![(c1, s), (c2, t)], a.eval(s)))
                }
                _ => None,
            };
            let ok = match &target {
                Some((hs, q)) => {
                    q.dist(w.verts[v].home) <= w.verts[v].reach
                        && hs.iter().all(|&(c, t)| {
                            let (lo, hi) = w.curves[c].curve.range();
                            t > lo && t < hi
                        })
                }
                None => false,
            };
            let Some((hs, q)) = target.filter(|_| ok) else {
                release(w, v);
                continue;
            };
            worst = worst.max(q.dist(p));
            w.verts[v].pos = q;
            w.verts[v].hosts = hs;
            let inc = w.inc[v].clone();
            for (ci, _) in inc {
                if w.curves[ci].alive {
                    w.fit_ends(ci);
                }
            }
        }
        if worst <= exact * 0.01 {
            return;
        }
    }
    // not settled: release what is still off its curves
    for &v in &held {
        let p = w.verts[v].pos;
        let off = w.verts[v]
            .hosts
            .iter()
            .any(|&(c, t)| w.curves[c].curve.eval(t).dist(p) > exact);
        if off {
            release(w, v);
        }
    }
}

/// Stops holding vertex `v` on its curves, with a warning.
fn release(w: &mut Work, v: usize) {
    let labels: Vec<String> = w.verts[v]
        .hosts
        .iter()
        .map(|&(c, _)| w.curves[c].label.clone())
        .collect();
    let p = w.verts[v].pos;
    w.verts[v].hosts.clear();
    w.report.warn(format!(
        "vertex at ({:.9}, {:.9}) could not be placed on {} within its tolerance; left where it is",
        p.x,
        p.y,
        labels.join(" and ")
    ));
}

/// Closest point of curve `c` to `p`, searched near parameter `t` for polylines (their
/// neighbourhood of segments) and over the whole curve otherwise.
fn closest_near(c: &Curve, t: f64, p: P2) -> (f64, f64) {
    let (lo, hi) = c.range();
    if let Curve::Polyline(pts) = c {
        if pts.len() > 32 {
            let mut span = 4.0;
            loop {
                let a = (t.floor() - span).max(lo);
                let b = (t.ceil() + span).min(hi);
                let (s, d) = closest_in(c, a, b, p);
                if (s > a || a == lo) && (s < b || b == hi) {
                    return (s, d);
                }
                span *= 4.0;
            }
        }
    }
    closest_in(c, lo, hi, p)
}
