//! Mesh control parameters with inheritance (thesis §2.1.1.2): an entity takes the larger
//! MCP of the higher-dimensional entities it bounds — an edge the larger of its own and its
//! two sides' faces', a vertex the largest of its own, its edges' and (when embedded) its
//! face's. The result is a depth per entity; `None` MCPs are depth 0, the thesis default.
//!
//! Merge tolerances (thesis §2.1.3, per entity as Fig. 3.20 needs) are inherited the other
//! way round, towards the smaller value, so that an entity asked not to move keeps its
//! neighbourhood: an edge takes its own `merge_tol`, else the smaller of its faces' own,
//! else the run's; a vertex its own, else the smallest of its edges' (or, embedded, its
//! face's), else the run's.

use super::{MergeMode, MergeOptions, PartitionOptions};
use crate::model::{Mcp, Model, Side};

/// Effective MCP depths of a model's entities.
pub(crate) struct Effective {
    /// Per face.
    pub face: Vec<u8>,
    /// Per edge: own, or the larger of its faces'.
    pub edge: Vec<u8>,
    /// Per vertex: own, its edges', its face's (embedded vertices).
    pub vertex: Vec<u8>,
    /// Of the exterior region, when it is meshed (else 0).
    pub exterior: u8,
}

impl Effective {
    /// The effective depths for a root cell of side `root_side` (model units).
    pub(crate) fn of(
        model: &Model,
        opts: &PartitionOptions,
        root_side: f64,
        exterior: bool,
    ) -> Effective {
        let md = opts.max_depth;
        let d = |m: Option<Mcp>| m.map_or(0, |m| m.depth(root_side, md));
        // the floor of the largest cell, when one is set
        let floor = d(opts.max_cell.map(Mcp::Length));
        // a face's own largest triangle area keeps its cells no wider than the refinement's
        // cell width for that area (as `--max-area` does for every face)
        let area_floor = |a: Option<f64>| {
            d(a.map(|a| {
                Mcp::Length(
                    crate::triangulate::refine::AREA_CELLS
                        * crate::triangulate::refine::equilateral_side(a),
                )
            }))
        };
        let face: Vec<u8> = model
            .faces
            .iter()
            .map(|f| {
                d(f.attrs.mcp.or(opts.default_face_mcp))
                    .max(floor)
                    .max(area_floor(f.attrs.max_area))
            })
            .collect();
        let side_mcp = |s: Side| match s {
            Side::Face(f) => face[f.0 as usize],
            Side::Exterior => 0,
        };
        let edge: Vec<u8> = model
            .edges
            .iter()
            .zip(&model.sides)
            .map(|(e, s)| {
                d(e.attrs.mcp.or(opts.default_edge_mcp))
                    .max(side_mcp(s[0]))
                    .max(side_mcp(s[1]))
            })
            .collect();
        let mut vertex: Vec<u8> = model
            .vertices
            .iter()
            .map(|v| d(v.attrs.mcp.or(opts.default_vertex_mcp)))
            .collect();
        for (i, e) in model.edges.iter().enumerate() {
            for v in [e.start, e.end] {
                let m = &mut vertex[v.0 as usize];
                *m = (*m).max(edge[i]);
            }
        }
        for (fi, f) in model.faces.iter().enumerate() {
            for v in &f.embedded_vertices {
                let m = &mut vertex[v.0 as usize];
                *m = (*m).max(face[fi]);
            }
        }
        let exterior = if exterior {
            d(opts.exterior_mcp).max(floor)
        } else {
            0
        };
        Effective {
            face,
            edge,
            vertex,
            exterior,
        }
    }
}

/// Effective merge tolerances per edge and per vertex (module doc); all 0 when merging is
/// off.
pub(crate) fn merge_tolerances(model: &Model, opts: &MergeOptions) -> (Vec<f64>, Vec<f64>) {
    if opts.mode == MergeMode::Off {
        return (
            vec![0.0; model.edges.len()],
            vec![0.0; model.vertices.len()],
        );
    }
    let global = opts.tolerance;
    let face_own = |s: Side| match s {
        Side::Face(f) => model.faces[f.0 as usize].attrs.merge_tol,
        Side::Exterior => None,
    };
    let edge: Vec<f64> = model
        .edges
        .iter()
        .zip(&model.sides)
        .map(|(e, s)| {
            e.attrs
                .merge_tol
                .unwrap_or_else(|| match (face_own(s[0]), face_own(s[1])) {
                    (Some(a), Some(b)) => a.min(b),
                    (Some(a), None) | (None, Some(a)) => a,
                    (None, None) => global,
                })
        })
        .collect();
    let mut from_edges: Vec<Option<f64>> = vec![None; model.vertices.len()];
    for (i, e) in model.edges.iter().enumerate() {
        for v in [e.start, e.end] {
            let m = &mut from_edges[v.0 as usize];
            *m = Some(m.map_or(edge[i], |x| x.min(edge[i])));
        }
    }
    for f in &model.faces {
        if let Some(t) = f.attrs.merge_tol {
            for v in &f.embedded_vertices {
                let m = &mut from_edges[v.0 as usize];
                *m = Some(m.map_or(t, |x| x.min(t)));
            }
        }
    }
    let vertex = model
        .vertices
        .iter()
        .zip(from_edges)
        .map(|(v, e)| v.attrs.merge_tol.or(e).unwrap_or(global))
        .collect();
    (edge, vertex)
}
