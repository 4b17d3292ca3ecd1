//! The meshing pipeline on a validated [`Model`]: partition (§2.1.1), successive
//! triangulation (§2.1.2), classification — with per-phase wall times as in thesis
//! Table 3.2.
//!
//! Quality improvement by vertex merging (§2.1.3) and Delaunay refinement per cell
//! (§2.1.2.2) slot in between triangulation and classification; their options will join
//! [`MeshOptions`].

use crate::classify::{assemble, ClassifyOptions};
use crate::model::Model;
use crate::quadtree::{PartitionError, PartitionOptions, Tree};
use crate::quality::QualityStats;
use crate::triangulate::{triangulate, TriangulateError};
use qdconvert_exporters::Mesh;
use qdconvert_geom::P2;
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
}

/// Wall time of each phase, seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Spatial partition.
    pub partition: f64,
    /// Successive triangulation.
    pub triangulate: f64,
    /// Quality improvement (vertex merging); 0 until merging is enabled.
    pub merge: f64,
    /// Classification and assembly of the output mesh.
    pub classify: f64,
}

/// What a run produced besides the mesh.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshStats {
    /// Leaves of the quadtree.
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
    let cells = triangulate(&tree)?;
    let t2 = Instant::now();
    let mesh = assemble(
        model,
        &tree,
        &cells,
        &ClassifyOptions {
            exterior: opts.exterior,
            partitions: opts.partitions.max(1),
        },
    );
    let t3 = Instant::now();
    let quality = QualityStats::of(mesh.triangles.iter().map(|t| {
        let p = |i: u32| P2::new(mesh.nodes[i as usize][0], mesh.nodes[i as usize][1]);
        (p(t[0]), p(t[1]), p(t[2]))
    }));
    let stats = MeshStats {
        leaves: cells.len(),
        max_depth: cells
            .iter()
            .map(|(c, _)| tree.cells[*c as usize].depth)
            .max()
            .unwrap_or(0),
        nodes: mesh.nodes.len(),
        triangles: mesh.triangles.len(),
        lines: mesh.lines.len(),
        quality,
        timings: Timings {
            partition: (t1 - t0).as_secs_f64(),
            triangulate: (t2 - t1).as_secs_f64(),
            merge: 0.0,
            classify: (t3 - t2).as_secs_f64(),
        },
    };
    Ok(Meshed { mesh, stats })
}
