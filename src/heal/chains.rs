//! Smooth chains: a curve drawn as many short straight segments (involute gear flanks as
//! 0.03 mm LINEs, a tessellated arc, a flattened spline, a polygonised copper pour) becomes
//! one polyline edge, so that the mesh is sized by the curve's shape and not by its segment
//! lengths.
//!
//! The thesis refines every cell holding a model vertex until it holds one (§2.1.1.3,
//! Algorithm 1 and the simplicity rule): on a chain of 0.03 mm segments that is a cell of
//! 0.03 mm along the whole curve, whatever its curvature. The vertices *inside* a smooth
//! chain carry no information a solver needs — they are where the exporting program chose
//! to put its chords — so they become the interior points of a [`Curve::Polyline`], where
//! the partition treats them as it treats any curve: crossings with the cell sides are mesh
//! nodes, and a cell is split while the polyline strays more than the chord tolerance from
//! its chord. The automatic size then comes from the chain's length, gaps and curvature
//! ([`crate::sizing`]).
//!
//! # Rule
//!
//! A vertex is *soft* when exactly two distinct edges meet there, both straight (lines or
//! polylines), both with the same layer, name and attributes, the vertex has no source
//! entity of its own (no drawn POINT) and no attributes, and the chain turns there by at
//! most [`CHAIN_TURN_DEG`]. A maximal run of edges joined at soft vertices with at least
//! [`CHAIN_MIN_EDGES`] edges becomes one edge: a single kink between two long lines is a
//! drawn corner and stays. A chain that closes on itself (a tessellated circle) keeps one
//! vertex: the one where it turns most (the lowest index among equals).
//!
//! # Guarantees
//!
//! * The joined edge runs through exactly the points of its constituents: no point moves.
//! * Faces, loops, holes, embedded edges and every other vertex are kept; the model is
//!   validated again ([`crate::model::ModelBuilder::build`]).
//! * Each joined chain is one [`ActionKind::Join`] action in the heal report, with the
//!   sources of all its segments.
//! * Deterministic: chains are found and numbered in edge order.

use super::report::{ActionKind, Cause, HealReport};
use crate::model::{EdgeId, Loop, Model, ModelBuilder, ModelError, Use, VertexId};
use qdconvert_geom::{Curve, P2};
use std::collections::BTreeMap;

/// Largest turn, in degrees, at a vertex inside a smooth chain. A 16-gon (22.5°) is a
/// tessellated circle; a 12-gon (30°) and a chamfer (45°) are drawn shapes.
pub const CHAIN_TURN_DEG: f64 = 25.0;

/// Fewest edges a smooth chain must have to be joined.
pub const CHAIN_MIN_EDGES: usize = 4;

/// The points of edge `e` from its start vertex to its end vertex.
fn edge_points(m: &Model, e: usize) -> Vec<P2> {
    let ed = &m.edges[e];
    let mut pts = vec![m.vertices[ed.start.0 as usize].pos];
    if let Curve::Polyline(p) = &m.curves[ed.curve.0 as usize] {
        let mut k = ed.t0.floor() as usize + 1;
        while (k as f64) < ed.t1 && k < p.len() {
            pts.push(p[k]);
            k += 1;
        }
    }
    pts.push(m.vertices[ed.end.0 as usize].pos);
    pts
}

/// Direction leaving vertex `at_end ? end : start` along edge `e` (its first or last
/// segment), not normalised.
fn leaving(pts: &[P2], at_end: bool) -> P2 {
    let n = pts.len();
    if at_end {
        pts[n - 2] - pts[n - 1]
    } else {
        pts[1] - pts[0]
    }
}

/// Turn in radians between arriving along `-a` and leaving along `b` (both directions
/// leave the vertex): 0 for a straight pass.
fn turn(a: P2, b: P2) -> f64 {
    let arrive = P2::new(-a.x, -a.y);
    arrive.cross(b).atan2(arrive.dot(b)).abs()
}

/// One joined chain: its edges in order, each with whether it runs along the chain.
struct Chain {
    edges: Vec<(usize, bool)>,
    start: VertexId,
    end: VertexId,
}

/// Joins the smooth chains of `model` (module documentation), recording each in `report`.
/// Returns the model unchanged when there is nothing to join. The rebuilt model's
/// tolerances are relative to at least `scale` (healing's extent; 0 for the model's own).
pub(crate) fn join_smooth_chains(
    model: Model,
    report: &mut HealReport,
    scale: f64,
) -> Result<Model, ModelError> {
    let nv = model.vertices.len();
    let ne = model.edges.len();
    let pts: Vec<Vec<P2>> = (0..ne)
        .map(|e| {
            if matches!(
                model.curves[model.edges[e].curve.0 as usize],
                Curve::Line(_) | Curve::Polyline(_)
            ) {
                edge_points(&model, e)
            } else {
                Vec::new()
            }
        })
        .collect();
    // incidence: (edge, at its end)
    let mut inc: Vec<Vec<(usize, bool)>> = vec![Vec::new(); nv];
    for (i, e) in model.edges.iter().enumerate() {
        inc[e.start.0 as usize].push((i, false));
        inc[e.end.0 as usize].push((i, true));
    }
    let max_turn = CHAIN_TURN_DEG.to_radians();
    let mut turn_at = vec![f64::INFINITY; nv];
    let soft: Vec<bool> = (0..nv)
        .map(|v| {
            let [(a, ea), (b, eb)] = match inc[v].as_slice() {
                [x, y] => [*x, *y],
                _ => return false,
            };
            let vert = &model.vertices[v];
            if a == b
                || pts[a].is_empty()
                || pts[b].is_empty()
                || !vert.origin.sources.is_empty()
                || vert.attrs != Default::default()
            {
                return false;
            }
            let (x, y) = (&model.edges[a], &model.edges[b]);
            if x.attrs != y.attrs
                || x.origin.layer != y.origin.layer
                || x.origin.name != y.origin.name
            {
                return false;
            }
            let t = turn(leaving(&pts[a], ea), leaving(&pts[b], eb));
            turn_at[v] = t;
            t <= max_turn
        })
        .collect();
    // walk the chains in edge order
    let mut seen = vec![false; ne];
    let mut chains: Vec<Chain> = Vec::new();
    // the vertex at the far end of `e` when entered at its end (`at_end`) or start
    let other = |e: usize, at_end: bool| -> usize {
        let ed = &model.edges[e];
        if at_end {
            ed.start.0 as usize
        } else {
            ed.end.0 as usize
        }
    };
    for e0 in 0..ne {
        if seen[e0] || pts[e0].is_empty() {
            continue;
        }
        seen[e0] = true;
        // forward from e0's end
        let mut fwd: Vec<(usize, bool)> = vec![(e0, true)];
        let mut closed = false;
        let mut v = model.edges[e0].end.0 as usize;
        while soft[v] {
            let next = inc[v]
                .iter()
                .copied()
                .find(|&(e, _)| e != fwd.last().unwrap().0);
            let Some((e, at_end)) = next else { break };
            if e == e0 {
                closed = true;
                break;
            }
            if seen[e] {
                break;
            }
            seen[e] = true;
            // entering e at its end means running it backward
            fwd.push((e, !at_end));
            v = other(e, at_end);
        }
        let mut back: Vec<(usize, bool)> = Vec::new();
        if !closed {
            let mut v = model.edges[e0].start.0 as usize;
            let mut last = e0;
            while soft[v] {
                let next = inc[v].iter().copied().find(|&(e, _)| e != last);
                let Some((e, at_end)) = next else { break };
                if seen[e] {
                    break;
                }
                seen[e] = true;
                // walking backward: entering e at its start means it runs against the walk
                back.push((e, at_end));
                last = e;
                v = other(e, at_end);
            }
        }
        back.reverse();
        back.extend(fwd);
        let mut edges = back;
        if edges.len() < CHAIN_MIN_EDGES {
            continue;
        }
        let vert_of = |(e, along): (usize, bool), end: bool| -> VertexId {
            let ed = &model.edges[e];
            if along == end {
                ed.end
            } else {
                ed.start
            }
        };
        if closed {
            // keep the vertex where the cycle turns most
            let k = (0..edges.len())
                .max_by(|&i, &j| {
                    let (vi, vj) = (vert_of(edges[i], false), vert_of(edges[j], false));
                    turn_at[vi.0 as usize]
                        .total_cmp(&turn_at[vj.0 as usize])
                        .then(vj.0.cmp(&vi.0))
                })
                .unwrap_or(0);
            edges.rotate_left(k);
        }
        let start = vert_of(edges[0], false);
        let end = vert_of(*edges.last().unwrap(), true);
        chains.push(Chain { edges, start, end });
    }
    if chains.is_empty() {
        return Ok(model);
    }
    rebuild(model, &pts, &chains, report, scale)
}

/// The model with every chain as one polyline edge.
fn rebuild(
    model: Model,
    pts: &[Vec<P2>],
    chains: &[Chain],
    report: &mut HealReport,
    scale: f64,
) -> Result<Model, ModelError> {
    let ne = model.edges.len();
    // chain of each edge and whether it runs along it
    let mut in_chain: Vec<Option<(usize, bool)>> = vec![None; ne];
    let mut removed = vec![false; model.vertices.len()];
    for (ci, ch) in chains.iter().enumerate() {
        for (k, &(e, along)) in ch.edges.iter().enumerate() {
            in_chain[e] = Some((ci, along));
            if k > 0 {
                let ed = &model.edges[e];
                removed[if along { ed.start } else { ed.end }.0 as usize] = true;
            }
        }
    }
    // the joined edges run through exactly the points of the edges they replace: planar
    let mut b = ModelBuilder::new()
        .without_crossing_check()
        .tolerance_scale(scale);
    let mut vid: Vec<Option<VertexId>> = vec![None; model.vertices.len()];
    for (i, v) in model.vertices.iter().enumerate() {
        if removed[i] {
            continue;
        }
        let id = b.vertex(v.pos);
        *b.vertex_attrs(id) = v.attrs.clone();
        *b.vertex_origin(id) = v.origin.clone();
        vid[i] = Some(id);
    }
    let vmap = |v: VertexId| vid[v.0 as usize].expect("kept vertex");
    let mut curve_map: BTreeMap<u32, crate::model::CurveId> = BTreeMap::new();
    // new edge of each old edge (chains: of their first edge in edge order)
    let mut eid: Vec<Option<EdgeId>> = vec![None; ne];
    let mut chain_eid: Vec<Option<EdgeId>> = vec![None; chains.len()];
    for i in 0..ne {
        match in_chain[i] {
            None => {
                let ed = &model.edges[i];
                let c = *curve_map
                    .entry(ed.curve.0)
                    .or_insert_with(|| b.curve(model.curves[ed.curve.0 as usize].clone()));
                let id = b.edge_on(c, ed.t0, ed.t1, vmap(ed.start), vmap(ed.end));
                *b.edge_attrs(id) = ed.attrs.clone();
                *b.edge_origin(id) = ed.origin.clone();
                eid[i] = Some(id);
            }
            Some((ci, _)) if chain_eid[ci].is_none() => {
                let ch = &chains[ci];
                let mut poly: Vec<P2> = Vec::new();
                let mut sources: Vec<String> = Vec::new();
                for &(e, along) in &ch.edges {
                    let mut p = pts[e].clone();
                    if !along {
                        p.reverse();
                    }
                    let skip = usize::from(!poly.is_empty());
                    poly.extend(p.into_iter().skip(skip));
                    sources.extend(model.edges[e].origin.sources.iter().cloned());
                }
                sources.sort();
                sources.dedup();
                let first = &model.edges[ch.edges[0].0];
                let mid = model.vertices[{
                    let (e, along) = ch.edges[ch.edges.len() / 2];
                    let ed = &model.edges[e];
                    if along {
                        ed.start
                    } else {
                        ed.end
                    }
                }
                .0 as usize]
                    .pos;
                report.act(
                    ActionKind::Join,
                    Cause::SmoothChain,
                    mid,
                    0.0,
                    sources.clone(),
                );
                let id = b.edge(Curve::Polyline(poly), vmap(ch.start), vmap(ch.end));
                *b.edge_attrs(id) = first.attrs.clone();
                *b.edge_origin(id) = crate::model::Origin {
                    layer: first.origin.layer.clone(),
                    name: first.origin.name.clone(),
                    sources,
                };
                chain_eid[ci] = Some(id);
            }
            Some(_) => {}
        }
    }
    // an old use as a new one
    let map_use = |u: &Use| -> Use {
        let i = u.edge.0 as usize;
        match in_chain[i] {
            None => Use {
                edge: eid[i].expect("edge kept"),
                forward: u.forward,
            },
            Some((ci, along)) => Use {
                edge: chain_eid[ci].expect("chain built"),
                forward: u.forward == along,
            },
        }
    };
    let map_loop = |lp: &Loop| -> Loop {
        let mut uses: Vec<Use> = lp.uses.iter().map(map_use).collect();
        // start where a new use begins, so that no chain is cut by the loop's start
        let n = uses.len();
        if let Some(k) = (0..n).find(|&k| uses[k] != uses[(k + n - 1) % n]) {
            uses.rotate_left(k);
        }
        uses.dedup();
        Loop { uses }
    };
    for f in &model.faces {
        let id = b.face(map_loop(&f.outer), f.holes.iter().map(map_loop).collect());
        let mut emb: Vec<EdgeId> = f
            .embedded_edges
            .iter()
            .map(|e| {
                map_use(&Use {
                    edge: *e,
                    forward: true,
                })
                .edge
            })
            .collect();
        emb.sort();
        emb.dedup();
        let face = b.face_mut(id);
        face.embedded_edges = emb;
        face.embedded_vertices = f.embedded_vertices.iter().map(|&v| vmap(v)).collect();
        face.attrs = f.attrs.clone();
        face.origin = f.origin.clone();
    }
    for r in &model.refine_points {
        b.refine_at(r.at, r.mcp);
    }
    b.build()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Side;

    /// A square whose top side is a chain of `n` segments bowing up by `bow`.
    fn bowed_square(n: usize, bow: f64) -> Model {
        let mut b = ModelBuilder::new();
        let mut pts = vec![P2::new(0.0, 0.0), P2::new(1.0, 0.0)];
        for k in 0..=n {
            let x = 1.0 - k as f64 / n as f64;
            pts.push(P2::new(x, 1.0 + bow * (std::f64::consts::PI * x).sin()));
        }
        pts.dedup();
        let (lp, _) = b.polygon(&pts);
        b.face(lp, vec![]);
        b.build().unwrap()
    }

    #[test]
    fn a_smooth_side_becomes_one_polyline_edge() {
        let m = bowed_square(12, 0.1);
        assert_eq!(m.edges.len(), 15);
        let mut r = HealReport::default();
        let j = join_smooth_chains(m.clone(), &mut r, 0.0).unwrap();
        // three straight sides and the bowed one; the square's corners stay
        assert_eq!(j.edges.len(), 4);
        assert_eq!(j.vertices.len(), 4);
        assert_eq!(r.of_kind(ActionKind::Join).count(), 1);
        let pl = j
            .curves
            .iter()
            .find_map(|c| match c {
                Curve::Polyline(p) => Some(p.clone()),
                _ => None,
            })
            .expect("a polyline");
        // every point of the old side, none moved
        assert_eq!(pl.len(), 13);
        for v in &m.vertices {
            assert!(pl.contains(&v.pos) || j.vertices.iter().any(|w| w.pos == v.pos));
        }
        let area = |m: &Model| crate::model::loop_area(&m.curves, &m.edges, &m.faces[0].outer);
        assert_eq!(area(&m), area(&j));
        assert_eq!(
            j.sides[2],
            [Side::Face(crate::model::FaceId(0)), Side::Exterior]
        );
    }

    #[test]
    fn corners_short_runs_and_different_layers_stay() {
        // sharp bow: turns of about 40 degrees are corners
        let m = bowed_square(4, 1.5);
        let mut r = HealReport::default();
        let j = join_smooth_chains(m.clone(), &mut r, 0.0).unwrap();
        assert_eq!(j.edges.len(), m.edges.len());
        // three segments are fewer than CHAIN_MIN_EDGES
        let m = bowed_square(3, 0.05);
        let j = join_smooth_chains(m.clone(), &mut r, 0.0).unwrap();
        assert_eq!(j.edges.len(), m.edges.len());
        // a layer change splits the chain
        let mut m = bowed_square(12, 0.1);
        for e in 2..8 {
            m.edges[e].origin.layer = Some("A".into());
        }
        let j = join_smooth_chains(m, &mut r, 0.0).unwrap();
        assert_eq!(j.edges.len(), 5, "6 + 6 segments on two layers");
    }

    #[test]
    fn a_tessellated_circle_keeps_one_vertex() {
        let mut b = ModelBuilder::new();
        let pts: Vec<P2> = (0..24)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 24.0;
                P2::new(a.cos(), a.sin())
            })
            .collect();
        let (outer, _) = b.polygon(&[
            P2::new(-2.0, -2.0),
            P2::new(2.0, -2.0),
            P2::new(2.0, 2.0),
            P2::new(-2.0, 2.0),
        ]);
        let (hole, _) = b.polygon(&pts);
        b.face(outer, vec![hole]);
        let m = b.build().unwrap();
        let mut r = HealReport::default();
        let j = join_smooth_chains(m.clone(), &mut r, 0.0).unwrap();
        assert_eq!(j.faces[0].holes[0].uses.len(), 1);
        let e = &j.edges[j.faces[0].holes[0].uses[0].edge.0 as usize];
        assert_eq!(e.start, e.end);
        assert_eq!(j.vertices.len(), 5);
        let area = |m: &Model| crate::model::loop_area(&m.curves, &m.edges, &m.faces[0].holes[0]);
        assert!((area(&m) - area(&j)).abs() < 1e-12);
    }
}
