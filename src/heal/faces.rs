//! Face stages of healing: which arrangement faces are material, and the model itself.
//!
//! Material is decided per bounded arrangement face from values carried across edges, never
//! by guessing at points: starting from the unbounded face (every value zero), crossing an
//! edge adds the signed number of times each region's loops run along it (so a face's value
//! for a region is that region's winding number at the face), and flips the parity of the
//! hole and remove layers whose curves lie on it. A component sitting inside a face starts
//! from that face's values. Then
//!
//! * remove layers: a face inside an odd number of their loops is a face with
//!   `Attrs::remove` set (a drill hole that is part of the model);
//! * hole layers: a face inside an odd number of their loops is not material;
//! * otherwise, with regions in the drawing (and [`HealOptions::use_regions`]): material when
//!   inside a region by that region's fill rule (winding odd, or non-zero); without: by
//!   [`RegionMode`] — `EvenOdd` takes faces at odd nesting depth of components (a plate,
//!   not its holes, an island in a hole), `All` takes every bounded face.

use super::arrange::{split_walk, AEdge, Arrangement};
use super::report::{ActionKind, Cause, HealReport};
use super::split::{Edges, WEdge};
use super::work::{Role, WCurve, WVertex, Work};
use super::{HealError, HealOptions, RegionMode};
use crate::model::{EdgeId, FaceId, Loop, Model, ModelBuilder, Origin, Use, VertexId};
use qdconvert_importers::{Drawing, FillRule};
use std::collections::{BTreeMap, BTreeSet, VecDeque};

/// Values carried across edges for one face.
#[derive(Clone, Debug, Default, PartialEq)]
struct FaceVal {
    /// Winding number of each region (non-zero entries only).
    wind: BTreeMap<usize, i64>,
    /// Parity of hole-layer loops around the face.
    hole: bool,
    /// Parity of remove-layer loops around the face.
    remove: bool,
}

/// What crossing an edge from its left to its right changes.
#[derive(Clone, Debug, Default)]
struct EdgeDelta {
    /// Signed multiplicity of each region's loops along the edge (forward direction).
    mult: BTreeMap<usize, i64>,
    /// On a hole layer.
    hole: bool,
    /// On a remove layer.
    remove: bool,
}

/// Whether an arrangement face is material.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mat {
    No,
    Yes,
    Removed,
}

/// The arrangement of some boundary edges and what each of its faces is.
struct Classified<'a> {
    /// The arrangement edges, one per boundary edge given.
    aedges: Vec<AEdge<'a>>,
    /// The arrangement.
    arr: Arrangement,
    /// Material of each cycle.
    mat: Vec<Mat>,
    /// The regions each cycle lies inside (by their fill rules).
    region_of: Vec<Vec<usize>>,
}

impl Classified<'_> {
    /// The face cycle on half-edge `h`'s left, `None` for the unbounded face.
    fn left(&self, h: usize) -> Option<usize> {
        self.arr.face_of(h)
    }
}

/// The arrangement edge of each work edge in `bidx`.
fn arrangement_edges<'a>(curves: &'a [WCurve], ed: &Edges, bidx: &[usize]) -> Vec<AEdge<'a>> {
    bidx.iter()
        .map(|&i| {
            let e = &ed.edges[i];
            AEdge {
                curve: &curves[e.curve].curve,
                t0: e.t0,
                t1: e.t1,
                v0: e.v[0],
                v1: e.v[1],
            }
        })
        .collect()
}

/// Builds the arrangement of the boundary edges `bidx` and decides, face by face, what is
/// material (the module documentation gives the rule).
#[allow(clippy::too_many_arguments)] // the work's parts, split for the borrows, and the inputs
fn classify<'a>(
    curves: &'a [WCurve],
    verts: &[WVertex],
    report: &mut HealReport,
    d: &Drawing,
    o: &HealOptions,
    ed: &Edges,
    entity_curve: &[Option<usize>],
    bidx: &[usize],
) -> Classified<'a> {
    let file = d.source.display().to_string();
    let mut arr_of = vec![usize::MAX; ed.edges.len()];
    for (k, &i) in bidx.iter().enumerate() {
        arr_of[i] = k;
    }
    // per-edge deltas
    let mut delta: Vec<EdgeDelta> = vec![EdgeDelta::default(); bidx.len()];
    for (k, &i) in bidx.iter().enumerate() {
        for &(m, _) in &ed.edges[i].members {
            let layer = curves[m].layer.as_deref();
            if o.layer_listed(&o.hole_layers, layer) {
                delta[k].hole = true;
            }
            if o.layer_listed(&o.remove_layers, layer) {
                delta[k].remove = true;
            }
        }
    }
    let use_regions = o.use_regions && !d.regions.is_empty() && o.region_mode != RegionMode::All;
    if use_regions {
        for (ri, r) in d.regions.iter().enumerate() {
            for (li, lp) in r.loops.iter().enumerate() {
                match region_loop(curves, verts, ed, entity_curve, lp) {
                    Ok(seq) => {
                        for (e, fwd) in seq {
                            let k = arr_of[e];
                            if k != usize::MAX {
                                *delta[k].mult.entry(ri).or_default() += if fwd { 1 } else { -1 };
                            }
                        }
                    }
                    Err(at) => {
                        let label = r.meta.label();
                        report.warn(format!("{file}: region {label} loop {li} does not close after healing; the loop is ignored"));
                        report.act(
                            ActionKind::Drop,
                            Cause::OpenRegionLoop,
                            at,
                            0.0,
                            vec![label],
                        );
                    }
                }
            }
        }
        for dl in &mut delta {
            dl.mult.retain(|_, v| *v != 0);
        }
    }
    let aedges = arrangement_edges(curves, ed, bidx);
    let pos: Vec<_> = verts.iter().map(|v| v.pos).collect();
    let arr = Arrangement::new(&aedges, &pos);

    // propagate values, components outside-in
    let ncyc = arr.cycles.len();
    let mut val: Vec<Option<FaceVal>> = vec![None; ncyc];
    let mut depth_of_comp: Vec<Option<usize>> = vec![None; arr.comps.len()];
    for k in 0..arr.comps.len() {
        comp_depth(&arr, k, &mut depth_of_comp);
    }
    let mut order: Vec<usize> = (0..arr.comps.len()).collect();
    order.sort_by_key(|&k| (depth_of_comp[k].unwrap_or(0), k));
    let unbounded = FaceVal::default();
    for &k in &order {
        let outer = arr.comps[k].outer;
        let mut queue: VecDeque<usize> = VecDeque::new();
        queue.extend(arr.cycles[outer].hes.iter().copied());
        while let Some(h) = queue.pop_front() {
            let here = match arr.face_of(h) {
                Some(f) => match &val[f] {
                    Some(v) => v.clone(),
                    None => continue,
                },
                None => unbounded.clone(),
            };
            let Some(g) = arr.face_of(h ^ 1) else {
                continue;
            };
            if val[g].is_some() || arr.cycles[g].comp != k {
                continue;
            }
            let dl = &delta[h / 2];
            let mut v = here;
            for (&r, &m) in &dl.mult {
                let x = v.wind.entry(r).or_default();
                *x += if h % 2 == 0 { -m } else { m };
            }
            v.wind.retain(|_, x| *x != 0);
            v.hole ^= dl.hole;
            v.remove ^= dl.remove;
            val[g] = Some(v);
            queue.extend(arr.cycles[g].hes.iter().copied());
        }
    }

    // the values must agree across every edge; where they do not, the arrangement is not
    // planar there (curves meeting at grazing angles whose crossings were not all found)
    // and a face's material may be wrong: said in the report with the first place
    let value = |f: Option<usize>| f.and_then(|f| val[f].clone()).unwrap_or_default();
    let mut disagree: Vec<usize> = Vec::new();
    for (k, dl) in delta.iter().enumerate() {
        let mut v = value(arr.face_of(2 * k));
        for (&r, &m) in &dl.mult {
            *v.wind.entry(r).or_default() -= m;
        }
        v.wind.retain(|_, x| *x != 0);
        v.hole ^= dl.hole;
        v.remove ^= dl.remove;
        if v != value(arr.face_of(2 * k + 1)) {
            disagree.push(k);
        }
    }
    if let Some(&k) = disagree.first() {
        let e = &aedges[k];
        let at = e.curve.eval(0.5 * (e.t0 + e.t1));
        report.warn(format!(
            "{file}: the regions' winding numbers disagree across {} edge(s), first near ({:.9}, {:.9}): curves meet there at grazing angles closer than healing resolves, and a small face there may be given the wrong material",
            disagree.len(),
            at.x,
            at.y
        ));
    }

    // material faces
    let mut mat = vec![Mat::No; ncyc];
    let mut region_of: Vec<Vec<usize>> = vec![Vec::new(); ncyc];
    for f in 0..ncyc {
        if !arr.cycles[f].is_face {
            continue;
        }
        let v = val[f].clone().unwrap_or_default();
        let inside: Vec<usize> = v
            .wind
            .iter()
            .filter(|(&r, &x)| match d.regions[r].fill_rule {
                FillRule::EvenOdd => x % 2 != 0,
                FillRule::NonZero => x != 0,
            })
            .map(|(&r, _)| r)
            .collect();
        let base = if o.region_mode == RegionMode::All {
            true
        } else if use_regions {
            !inside.is_empty()
        } else {
            depth_of_comp[arr.cycles[f].comp].unwrap_or(1) % 2 == 1
        };
        region_of[f] = inside;
        mat[f] = if v.remove {
            Mat::Removed
        } else if !v.hole && base {
            Mat::Yes
        } else {
            Mat::No
        };
    }
    Classified {
        aedges,
        arr,
        mat,
        region_of,
    }
}

/// What a region paints: its layer and colour. Overlapping shapes that paint the same are
/// one area (the copper of a board: traces, pads and pours drawn as separate shapes).
fn paint<'a>(d: &'a Drawing, regions: &[usize]) -> Vec<(Option<&'a str>, Option<[u8; 3]>)> {
    let mut k: Vec<_> = regions
        .iter()
        .map(|&r| (d.regions[r].meta.layer.as_deref(), d.regions[r].meta.color))
        .collect();
    k.sort();
    k.dedup();
    k
}

/// Builds the model from the healed edges.
pub(crate) fn build_model(
    w: &mut Work,
    d: &Drawing,
    o: &HealOptions,
    ed: &Edges,
    entity_curve: &[Option<usize>],
) -> Result<Model, HealError> {
    let file = d.source.display().to_string();
    let pos: Vec<_> = w.verts.iter().map(|v| v.pos).collect();
    // the arrangement of the boundary edges
    let mut bidx: Vec<usize> = (0..ed.edges.len())
        .filter(|&i| ed.edges[i].alive && ed.edges[i].role == Role::Boundary)
        .collect();
    let mut cl = classify(
        &w.curves,
        &w.verts,
        &mut w.report,
        d,
        o,
        ed,
        entity_curve,
        &bidx,
    );
    // the union of what the drawing's regions paint: an edge with the same paint on both
    // sides (two overlapping traces, a pad on a trace) bounds nothing; it is dropped and
    // the arrangement built again without it
    let use_regions = o.use_regions && !d.regions.is_empty() && o.region_mode != RegionMode::All;
    if use_regions && o.union_regions {
        let paints: Vec<_> = cl.region_of.iter().map(|r| paint(d, r)).collect();
        let inner: Vec<usize> = (0..bidx.len())
            .filter(|&k| match (cl.left(2 * k), cl.left(2 * k + 1)) {
                (Some(a), Some(b)) => {
                    cl.mat[a] != Mat::No && cl.mat[a] == cl.mat[b] && paints[a] == paints[b]
                }
                _ => false,
            })
            .collect();
        if !inner.is_empty() {
            let mut keep = vec![true; bidx.len()];
            for &k in &inner {
                keep[k] = false;
                let e = &ed.edges[bidx[k]];
                let c = &w.curves[e.curve].curve;
                let (at, len) = (c.eval(0.5 * (e.t0 + e.t1)), c.length(e.t0, e.t1));
                let src = e
                    .members
                    .iter()
                    .map(|&(m, _)| w.curves[m].label.clone())
                    .collect();
                w.report.act(ActionKind::Drop, Cause::Union, at, len, src);
            }
            // old half-edge numbers of the kept edges' half-edges, in the new numbering
            let old_h: Vec<usize> = (0..bidx.len())
                .filter(|&k| keep[k])
                .flat_map(|k| [2 * k, 2 * k + 1])
                .collect();
            bidx = (0..bidx.len())
                .filter(|&k| keep[k])
                .map(|k| bidx[k])
                .collect();
            let aedges = arrangement_edges(&w.curves, ed, &bidx);
            let arr = Arrangement::new(&aedges, &pos);
            // a face of the new arrangement is a union of old faces of one paint: any of
            // its half-edges had one of them on its left
            let ncyc = arr.cycles.len();
            let mut mat = vec![Mat::No; ncyc];
            let mut region_of = vec![Vec::new(); ncyc];
            for f in 0..ncyc {
                if arr.cycles[f].is_face {
                    if let Some(of) = cl.left(old_h[arr.cycles[f].hes[0]]) {
                        mat[f] = cl.mat[of];
                        region_of[f] = cl.region_of[of].clone();
                    }
                }
            }
            cl = Classified {
                aedges,
                arr,
                mat,
                region_of,
            };
        }
    }
    let Classified {
        aedges,
        arr,
        mut mat,
        region_of,
    } = cl;
    let ncyc = arr.cycles.len();

    // loops and embedded edges of each material face
    struct FaceOut {
        cycle: usize,
        outer: Vec<usize>,
        holes: Vec<Vec<usize>>,
        embedded: BTreeSet<usize>,
        points: BTreeSet<usize>,
    }
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); ncyc];
    for (k, c) in arr.comps.iter().enumerate() {
        if let Some(p) = c.parent {
            children[p].push(k);
        }
    }
    let mut outs: Vec<FaceOut> = Vec::new();
    let mut face_index = vec![usize::MAX; ncyc];
    for f in 0..ncyc {
        if mat[f] == Mat::No {
            continue;
        }
        let (loops, spurs) = split_walk(&arr.cycles[f].hes);
        let mut embedded: BTreeSet<usize> = spurs.into_iter().collect();
        let mut outer: Option<(f64, Vec<usize>)> = None;
        let mut holes = Vec::new();
        for lp in loops {
            let a = arr.walk_area(&aedges, &lp);
            if outer.as_ref().is_none_or(|(b, _)| a > *b) {
                if let Some((b, old)) = outer.replace((a, lp)) {
                    holes.push((b, old));
                }
            } else {
                holes.push((a, lp));
            }
        }
        let Some((oa, outer)) = outer.filter(|(a, _)| *a > 0.0) else {
            let at = pos[aedges[arr.cycles[f].hes[0] / 2].v0];
            w.report
                .act(ActionKind::Drop, Cause::DegenerateLoop, at, 0.0, Vec::new());
            mat[f] = Mat::No;
            continue;
        };
        let _ = oa;
        let mut hole_walks = Vec::new();
        for (a, lp) in holes {
            if a < 0.0 {
                hole_walks.push(lp);
            } else {
                embedded.extend(lp.iter().map(|h| h / 2));
            }
        }
        for &k in &children[f] {
            let (loops, spurs) = split_walk(&arr.cycles[arr.comps[k].outer].hes);
            embedded.extend(spurs);
            for lp in loops {
                if arr.walk_area(&aedges, &lp) < 0.0 {
                    hole_walks.push(lp);
                } else {
                    embedded.extend(lp.iter().map(|h| h / 2));
                }
            }
        }
        face_index[f] = outs.len();
        outs.push(FaceOut {
            cycle: f,
            outer,
            holes: hole_walks,
            embedded,
            points: BTreeSet::new(),
        });
    }

    // edges and points that are not part of the arrangement
    let mut extra_embedded: Vec<(usize, usize)> = Vec::new(); // (face out index, wedge)
    let mut deg = vec![0usize; w.verts.len()];
    for e in ed.edges.iter().filter(|e| e.alive) {
        deg[e.v[0]] += 1;
        deg[e.v[1]] += 1;
    }
    for (i, e) in ed.edges.iter().enumerate() {
        if !e.alive || e.role != Role::Embedded {
            continue;
        }
        let c = &w.curves[e.curve].curve;
        let mid = c.eval(0.5 * (e.t0 + e.t1));
        match arr
            .locate(&aedges, mid)
            .map(|f| face_index[f])
            .filter(|&x| x != usize::MAX)
        {
            Some(fo) => extra_embedded.push((fo, i)),
            None => drop_outside(&mut w.report, &w.curves, e),
        }
    }
    for (v, x) in w.verts.iter().enumerate() {
        if !x.alive || x.points.is_empty() || deg[v] > 0 {
            continue;
        }
        match arr
            .locate(&aedges, x.pos)
            .map(|f| face_index[f])
            .filter(|&f| f != usize::MAX)
        {
            Some(fo) => {
                outs[fo].points.insert(v);
            }
            None => {
                let src = x.points.iter().map(|&j| d.points[j].meta.label()).collect();
                w.report
                    .act(ActionKind::Drop, Cause::IsolatedPoint, x.pos, 0.0, src);
            }
        }
    }

    // which boundary edges are used
    let mut used_arr = vec![false; aedges.len()];
    for fo in &outs {
        for h in fo.outer.iter().chain(fo.holes.iter().flatten()) {
            used_arr[h / 2] = true;
        }
        for &e in &fo.embedded {
            used_arr[e] = true;
        }
    }
    for (k, &i) in bidx.iter().enumerate() {
        if !used_arr[k] {
            drop_outside(&mut w.report, &w.curves, &ed.edges[i]);
        }
    }
    let mut used_edges: BTreeSet<usize> = BTreeSet::new();
    for (k, &i) in bidx.iter().enumerate() {
        if used_arr[k] {
            used_edges.insert(i);
        }
    }
    for &(_, i) in &extra_embedded {
        used_edges.insert(i);
    }
    let mut used_verts: BTreeSet<usize> = BTreeSet::new();
    let mut used_curves: BTreeSet<usize> = BTreeSet::new();
    for &i in &used_edges {
        used_verts.insert(ed.edges[i].v[0]);
        used_verts.insert(ed.edges[i].v[1]);
        used_curves.insert(ed.edges[i].curve);
    }
    for fo in &outs {
        used_verts.extend(fo.points.iter().copied());
    }
    if used_edges.is_empty() && used_verts.is_empty() {
        // say what is left: open chains are the usual cause (an outline with a gap)
        let alive = ed.edges.iter().filter(|e| e.alive).count();
        let free = deg.iter().filter(|&&n| n == 1).count();
        let reason = if free > 0 {
            format!(
                "no edge bounds or lies in a material face: the {alive} edges leave {free} free \
                 ends, so they close no region; close the outline in the drawing or raise the \
                 healing tolerance (--heal-tol) above the gaps"
            )
        } else {
            "no edge bounds or lies in a material face".to_string()
        };
        return Err(HealError::Empty { file, reason });
    }

    // the model
    let mut b = ModelBuilder::new();
    let mut curve_id = BTreeMap::new();
    for &c in &used_curves {
        curve_id.insert(c, b.curve(w.curves[c].curve.clone()));
    }
    let mut vert_id = BTreeMap::new();
    for &v in &used_verts {
        let id = b.vertex(w.verts[v].pos);
        if !w.verts[v].points.is_empty() {
            let pts = &w.verts[v].points;
            let first = &d.points[pts[0]].meta;
            let mut sources: Vec<String> = pts.iter().map(|&j| d.points[j].meta.label()).collect();
            sources.sort();
            sources.dedup();
            *b.vertex_origin(id) = Origin {
                layer: first.layer.clone(),
                name: first.name.clone(),
                sources,
            };
        }
        vert_id.insert(v, id);
    }
    let mut edge_id: BTreeMap<usize, EdgeId> = BTreeMap::new();
    for &i in &used_edges {
        let e = &ed.edges[i];
        let id = b.edge_on(
            curve_id[&e.curve],
            e.t0,
            e.t1,
            vert_id[&e.v[0]],
            vert_id[&e.v[1]],
        );
        let c = &w.curves[e.curve];
        let mut sources: Vec<String> = e
            .members
            .iter()
            .map(|&(m, _)| w.curves[m].label.clone())
            .collect();
        sources.sort();
        sources.dedup();
        *b.edge_origin(id) = Origin {
            layer: c.layer.clone(),
            name: c.name.clone(),
            sources,
        };
        edge_id.insert(i, id);
    }
    let to_loop = |walk: &[usize]| Loop {
        uses: walk
            .iter()
            .map(|&h| Use {
                edge: edge_id[&bidx[h / 2]],
                forward: h % 2 == 0,
            })
            .collect(),
    };
    let mut holes_total = 0;
    let mut removed = 0;
    let mut embedded_edges = 0;
    let mut embedded_vertices = 0;
    let mut face_ids: Vec<FaceId> = Vec::new();
    for (fo_i, fo) in outs.iter().enumerate() {
        let outer = to_loop(&fo.outer);
        let holes: Vec<Loop> = fo.holes.iter().map(|h| to_loop(h)).collect();
        holes_total += holes.len();
        let id = b.face(outer, holes);
        let mut emb: Vec<EdgeId> = fo.embedded.iter().map(|&k| edge_id[&bidx[k]]).collect();
        emb.extend(
            extra_embedded
                .iter()
                .filter(|x| x.0 == fo_i)
                .map(|x| edge_id[&x.1]),
        );
        emb.sort();
        emb.dedup();
        embedded_edges += emb.len();
        embedded_vertices += fo.points.len();
        let origin = face_origin(w, d, ed, &bidx, fo.cycle, &fo.outer, &region_of[fo.cycle]);
        let face = b.face_mut(id);
        face.embedded_edges = emb;
        face.embedded_vertices = fo
            .points
            .iter()
            .map(|v| vert_id[v])
            .collect::<Vec<VertexId>>();
        face.origin = origin;
        if mat[fo.cycle] == Mat::Removed {
            face.attrs.remove = true;
            removed += 1;
        }
        face_ids.push(id);
    }
    // tolerances of the drawing's extent, the healer's own resolution, even when parts
    // of the drawing were dropped
    let model = b
        .tolerance_scale(w.tol.extent)
        .build()
        .map_err(|source| HealError::Invalid {
            file: file.clone(),
            source,
        })?;
    let c = &mut w.report.counts;
    c.vertices = model.vertices.len();
    c.edges = model.edges.len();
    c.faces = model.faces.len();
    c.holes = holes_total;
    c.removed_faces = removed;
    c.embedded_edges = embedded_edges;
    c.embedded_vertices = embedded_vertices;
    Ok(model)
}

/// Nesting depth of component `k` (1 for a component in the unbounded face).
fn comp_depth(arr: &Arrangement, k: usize, memo: &mut [Option<usize>]) -> usize {
    let mut chain = Vec::new();
    let mut cur = k;
    let depth_base;
    loop {
        if let Some(dp) = memo[cur] {
            depth_base = dp;
            break;
        }
        if chain.len() > memo.len() {
            depth_base = 0;
            break;
        }
        chain.push(cur);
        match arr.comps[cur].parent {
            Some(f) => cur = arr.cycles[f].comp,
            None => {
                depth_base = 0;
                break;
            }
        }
    }
    let mut dp = depth_base;
    for &c in chain.iter().rev() {
        dp += 1;
        memo[c] = Some(dp);
    }
    memo[k].unwrap_or(1)
}

/// The edges of a region loop, oriented by chaining its curves end to end: `Err(point)`
/// where it does not close.
fn region_loop(
    curves: &[WCurve],
    verts: &[WVertex],
    ed: &Edges,
    entity_curve: &[Option<usize>],
    lp: &[usize],
) -> Result<Vec<(usize, bool)>, qdconvert_geom::P2> {
    let cs: Vec<usize> = lp
        .iter()
        .filter_map(|&i| entity_curve.get(i).copied().flatten())
        .filter(|&c| curves[c].alive)
        .collect();
    let Some(&first) = cs.first() else {
        return Ok(Vec::new());
    };
    let ends = |c: usize| (curves[c].v[0], curves[c].v[1]);
    let (s0, e0) = ends(first);
    let mut dirs = vec![true; cs.len()];
    let mut cur;
    let start;
    if cs.len() == 1 {
        start = s0;
        cur = e0;
    } else {
        let (s1, e1) = ends(cs[1]);
        if e0 == s1 || e0 == e1 {
            start = s0;
            cur = e0;
        } else if s0 == s1 || s0 == e1 {
            dirs[0] = false;
            start = e0;
            cur = s0;
        } else {
            return Err(verts[e0].pos);
        }
    }
    for (k, &c) in cs.iter().enumerate().skip(1) {
        let (s, e) = ends(c);
        if s == cur {
            cur = e;
        } else if e == cur {
            dirs[k] = false;
            cur = s;
        } else {
            return Err(verts[cur].pos);
        }
    }
    if cur != start {
        return Err(verts[cur].pos);
    }
    let mut seq = Vec::new();
    for (k, &c) in cs.iter().enumerate() {
        let list = &ed.of_curve[c];
        if dirs[k] {
            for &(e, same) in list {
                if ed.edges[e].alive {
                    seq.push((e, same));
                }
            }
        } else {
            for &(e, same) in list.iter().rev() {
                if ed.edges[e].alive {
                    seq.push((e, !same));
                }
            }
        }
    }
    Ok(seq)
}

/// A face's origin: the regions it lies in (the last one names it), or else the layer most
/// of its outer edges come from and the name they share, with all source labels.
fn face_origin(
    w: &Work,
    d: &Drawing,
    ed: &Edges,
    bidx: &[usize],
    _cycle: usize,
    outer: &[usize],
    regions: &[usize],
) -> Origin {
    if let Some(&last) = regions.last() {
        let m = &d.regions[last].meta;
        let mut sources: Vec<String> = regions.iter().map(|&r| d.regions[r].meta.label()).collect();
        sources.sort();
        sources.dedup();
        return Origin {
            layer: m.layer.clone(),
            name: m.name.clone(),
            sources,
        };
    }
    let mut layers: BTreeMap<Option<String>, usize> = BTreeMap::new();
    let mut names: BTreeSet<Option<String>> = BTreeSet::new();
    let mut sources: BTreeSet<String> = BTreeSet::new();
    for &h in outer {
        let e = &ed.edges[bidx[h / 2]];
        let c = &w.curves[e.curve];
        *layers.entry(c.layer.clone()).or_default() += 1;
        names.insert(c.name.clone());
        for &(m, _) in &e.members {
            sources.insert(w.curves[m].label.clone());
        }
    }
    let layer = layers
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .and_then(|(l, _)| l.clone());
    let name = if names.len() == 1 {
        names.into_iter().next().flatten()
    } else {
        None
    };
    Origin {
        layer,
        name,
        sources: sources.into_iter().collect(),
    }
}

/// Reports edge `e` dropped because it bounds and lies in no material face.
fn drop_outside(report: &mut HealReport, curves: &[WCurve], e: &WEdge) {
    let c = &curves[e.curve].curve;
    let (at, len) = (c.eval(0.5 * (e.t0 + e.t1)), c.length(e.t0, e.t1));
    let src = e
        .members
        .iter()
        .map(|&(m, _)| curves[m].label.clone())
        .collect();
    report.act(ActionKind::Drop, Cause::OutsideFaces, at, len, src);
}
