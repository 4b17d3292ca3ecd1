//! The meshing pipeline on a validated [`Model`]: partition (§2.1.1), successive
//! triangulation (§2.1.2), classification — with per-phase wall times as in thesis
//! Table 3.2 — and [`predict`], which runs the partition only and tells the size of the
//! mesh it would give.
//!
//! Quality improvement by vertex merging (§2.1.3) and Delaunay refinement per cell
//! (§2.1.2.2) slot in between triangulation and classification; their options will join
//! [`MeshOptions`].
//!
//! The partition is sequential and its cost grows with the boundary (uniform regions are
//! implicit blocks, see [`crate::quadtree`]); triangulation, numbering, emission of the
//! output and the quality statistics run in parallel (rayon) and grow with the area.

use crate::classify::{assemble, prepare, ClassifyOptions};
use crate::model::Model;
use crate::quadtree::{PartitionError, PartitionOptions, Tree};
use crate::quality::QualityStats;
use crate::triangulate::TriangulateError;
use qdconvert_exporters::Mesh;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Options of a meshing run. Defaults in brackets.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MeshOptions {
    /// Partition options (MCP defaults, depth limit, margin).
    pub partition: PartitionOptions,
    /// Mesh the exterior of the faces inside the root cell as its own region [false].
    pub exterior: bool,
    /// Number of subdomains to group the triangles into (quadtree order) [1].
    pub partitions: u32,
    /// Vertex merging (thesis §2.1.3, [`crate::merge`]) with this quality cut-off q_t in
    /// (0, 1) [off].
    pub merge: Option<f64>,
}

/// Wall time of each phase, seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Spatial partition.
    pub partition: f64,
    /// Successive triangulation of the boundary leaves (the uniform blocks' templates are
    /// emitted during classification).
    pub triangulate: f64,
    /// Quality improvement (vertex merging, [`MeshOptions::merge`]); 0 when off.
    pub merge: f64,
    /// Numbering, emission of every triangle, classification and assembly of the output
    /// mesh.
    pub classify: f64,
}

/// What a run produced besides the mesh.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshStats {
    /// Leaves of the quadtree (the implicit leaves of uniform blocks included).
    pub leaves: usize,
    /// Deepest leaf.
    pub max_depth: u8,
    /// Nodes, triangles and line elements in the output.
    pub nodes: usize,
    /// Triangles.
    pub triangles: usize,
    /// Line elements.
    pub lines: usize,
    /// Quality of all triangles.
    pub quality: QualityStats,
    /// Phase times.
    pub timings: Timings,
}

/// A meshed model.
#[derive(Clone, Debug)]
pub struct Meshed {
    /// The mesh.
    pub mesh: Mesh,
    /// Its statistics.
    pub stats: MeshStats,
}

/// Why meshing failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The partition could not resolve the geometry or the options are invalid.
    #[error(transparent)]
    Partition(#[from] PartitionError),
    /// A cell could not be triangulated (a bug).
    #[error(transparent)]
    Triangulate(#[from] TriangulateError),
}

/// Meshes a model.
pub fn mesh_model(model: &Model, opts: &MeshOptions) -> Result<Meshed, EngineError> {
    let t0 = Instant::now();
    let tree = Tree::build(model, &opts.partition, opts.exterior)?;
    let t1 = Instant::now();
    let copts = ClassifyOptions {
        exterior: opts.exterior,
        partitions: opts.partitions.max(1),
    };
    let prepared = prepare(model, &tree, &copts)?;
    let t2 = Instant::now();
    let mut mesh = assemble(model, &tree, prepared, &copts);
    let t3 = Instant::now();
    if let Some(q_t) = opts.merge {
        crate::merge::merge_vertices(&mut mesh, q_t);
    }
    let t4 = Instant::now();
    let quality = QualityStats::of_mesh(&mesh);
    let stats = MeshStats {
        leaves: tree.num_leaves(),
        max_depth: tree.depth(),
        nodes: mesh.nodes.len(),
        triangles: mesh.triangles.len(),
        lines: mesh.lines.len(),
        quality,
        timings: Timings {
            partition: (t1 - t0).as_secs_f64(),
            triangulate: (t2 - t1).as_secs_f64(),
            merge: (t4 - t3).as_secs_f64(),
            classify: (t3 - t2).as_secs_f64(),
        },
    };
    Ok(Meshed { mesh, stats })
}

/// The size of the mesh [`mesh_model`] would make, from the partition alone.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Triangles: exact for uniform blocks and for boundary leaves without interior nodes
    /// (a convex region with `r` nodes gets `r − 2` triangles, and the chords tell which
    /// regions are kept); for leaves with interior nodes the `n + 2k − 2` triangles of the
    /// leaf (`n` perimeter, `k` interior nodes) times the kept share of sample points.
    pub triangles: usize,
    /// Nodes: exact for uniform blocks, the nodes each boundary leaf holds (its half-open
    /// box) where it has kept triangles.
    pub nodes: usize,
    /// Line elements: the chords and on-side pieces of kept model edges.
    pub lines: usize,
    /// Heap bytes of the output [`Mesh`]'s node, triangle and line arrays (24 per node, 29
    /// per triangle, 12 per line element).
    pub output_bytes: usize,
    /// Leaves of the quadtree (the implicit leaves of uniform blocks included).
    pub leaves: usize,
    /// Deepest leaf.
    pub max_depth: u8,
    /// Wall time of the partition and the count, seconds.
    pub seconds: f64,
}

/// Predicts the size of the mesh of `model` by running the partition only (thesis §2.1.1).
pub fn predict(model: &Model, opts: &MeshOptions) -> Result<Prediction, EngineError> {
    let t0 = Instant::now();
    let tree = Tree::build(model, &opts.partition, opts.exterior)?;
    let (triangles, nodes, lines) = crate::classify::predict_counts(model, &tree, opts.exterior);
    Ok(Prediction {
        triangles,
        nodes,
        lines,
        output_bytes: 24 * nodes + 29 * triangles + 12 * lines,
        leaves: tree.num_leaves(),
        max_depth: tree.depth(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
