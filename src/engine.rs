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
use crate::triangulate::{TriangulateError, Triangulated};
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
    /// Clean-up by edge collapse on the finished mesh ([`crate::cleanup`]) of triangles
    /// with quality below this cut-off in (0, 1) [off]. Node merging itself is decided on
    /// the partition ([`PartitionOptions::merge`](crate::quadtree::PartitionOptions)).
    pub cleanup: Option<f64>,
    /// Quality refinement of the leaves after merging ([`crate::triangulate::refine`])
    /// [triangles below 20° refined].
    pub refine: crate::triangulate::RefineOptions,
    /// Run the invariant checker ([`crate::check::sanity_check`]) on the result and fail
    /// with its finding [off; always on in debug builds].
    pub check: bool,
    /// Second-order elements, mid-edge nodes on the exact curves ([`crate::order2`])
    /// [off: linear].
    pub second_order: bool,
    /// Largest number of triangles a run may make; the partition's prediction is checked
    /// against it before any triangle is allocated [`None`: [`default_max_elements`]].
    pub max_elements: Option<usize>,
}

/// Bytes of memory a triangle of the mesh costs at the peak of a run, with its share of
/// nodes, line elements, the per-leaf triangulations and the writer's buffers (measured:
/// 46 bytes per triangle for the mesh alone at 8.4 M triangles; the rest is margin).
pub const BYTES_PER_TRIANGLE: usize = 160;

/// The default of [`MeshOptions::max_elements`]: the memory available now (Linux
/// `MemAvailable`, else 16 GiB assumed) over [`BYTES_PER_TRIANGLE`], and never more than
/// 2³¹ (node and element numbers are 32-bit in the mesh arrays).
pub fn default_max_elements() -> usize {
    let avail = proc_kib("/proc/meminfo", "MemAvailable:")
        .map_or(16usize << 30, |kb| (kb as usize).saturating_mul(1024));
    (avail / BYTES_PER_TRIANGLE).min(1usize << 31)
}

/// The value in kiB of the line starting with `key` in a Linux `/proc` file (`None` where
/// there is none).
pub(crate) fn proc_kib(path: &str, key: &str) -> Option<u64> {
    std::fs::read_to_string(path).ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<u64>().ok())
    })
}

/// Wall time of each phase, seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Spatial partition, its node merging left out.
    pub partition: f64,
    /// Node merging on the finished partition ([`crate::quadtree::merge`]).
    #[serde(default)]
    pub merge: f64,
    /// Successive triangulation of the boundary leaves with their quality refinement (the
    /// uniform blocks' templates are emitted during classification).
    pub triangulate: f64,
    /// Local repair of the triangles left below the angle bound ([`crate::repair`]).
    #[serde(default)]
    pub repair: f64,
    /// Clean-up by edge collapse ([`MeshOptions::cleanup`]) and the checks; 0 when off.
    pub cleanup: f64,
    /// Numbering, emission of every triangle, classification and assembly of the output
    /// mesh.
    pub classify: f64,
    /// Quality statistics and the geometric error of the finished mesh.
    #[serde(default)]
    pub statistics: f64,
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
    /// What node merging on the partition did.
    pub merge: crate::quadtree::MergeReport,
    /// What the quality refinement of the leaves did.
    pub refine: crate::triangulate::RefineReport,
    /// What the local repair of the finished mesh did.
    #[serde(default)]
    pub repair: crate::repair::RepairReport,
    /// The quality certificate of the leaves (Condition 2.1.1, q_t of eq. 2.4).
    pub certificate: crate::certify::Certificate,
    /// Area and distance between the mesh boundary and the exact curves (eq. 3.2).
    pub geometric_error: crate::certify::GeometricError,
    /// What the elevation to second order did, when asked for.
    pub second_order: Option<crate::order2::Order2Report>,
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
    /// Invalid options.
    #[error("invalid mesh option: {0}")]
    Options(String),
    /// The predicted mesh is larger than the budget.
    #[error("the mesh would have about {triangles} triangles ({nodes} nodes, depth {depth}), more than the limit of {limit} (--max-elements; by default the memory available over 160 bytes): ask for a coarser mesh (a smaller --mcp, a larger --mcp-size) or raise --max-elements")]
    TooLarge {
        /// Predicted triangles.
        triangles: usize,
        /// Predicted nodes.
        nodes: usize,
        /// Deepest leaf of the partition.
        depth: u8,
        /// The budget.
        limit: usize,
    },
    /// The mesh fails the invariant checker (a bug; please report it with the input).
    #[error("internal error: the mesh fails the invariant checker: {0}; please report this with the input")]
    Check(String),
}

/// Cells the partition may make per triangle of the element budget: a leaf kept in the
/// mesh gives at least two triangles and inner cells are a third of the leaves, so four
/// leaves the exterior room to grade away from the model's finest places.
const CELLS_PER_ELEMENT: usize = 4;

/// The element budget of a run: [`MeshOptions::max_elements`], else
/// [`default_max_elements`], and never more than 2³¹.
fn element_limit(opts: &MeshOptions) -> usize {
    opts.max_elements
        .unwrap_or_else(default_max_elements)
        .min(1usize << 31)
}

/// The partition options with the cell budget derived from the element budget `limit`
/// (unless set already), so that a model needing a partition far beyond it fails while the
/// tree is built rather than after; with an area bound, cells in meshed regions no wider
/// than [`AREA_CELLS`](crate::triangulate::refine::AREA_CELLS) sides `l_t` (eq. 2.2).
fn budgeted(opts: &MeshOptions, limit: usize) -> PartitionOptions {
    let mut p = opts.partition.clone();
    p.area_bounded |= opts.refine.max_area.is_some() || opts.refine.rel_area.is_some();
    if let Some(a) = opts.refine.max_area {
        let w = crate::triangulate::refine::AREA_CELLS
            * crate::triangulate::refine::equilateral_side(a);
        p.max_cell = Some(p.max_cell.map_or(w, |x| x.min(w)));
    }
    if p.max_cells.is_none() {
        p.max_cells = Some(limit.saturating_mul(CELLS_PER_ELEMENT).max(1024));
    }
    p
}

/// Refuses a partition whose predicted mesh exceeds the element budget `limit`.
fn check_budget(
    model: &Model,
    tree: &Tree,
    opts: &MeshOptions,
    limit: usize,
) -> Result<(), EngineError> {
    // second order adds a node per edge: about 1.5 per triangle
    let with_order2 = |triangles: usize, nodes: usize| {
        if opts.second_order {
            nodes.saturating_add(triangles.saturating_mul(3) / 2)
        } else {
            nodes
        }
    };
    // the prediction reads every leaf's perimeter: not needed far below the budget
    let (tu, nu) = crate::classify::upper_counts(tree);
    let (tu, nu) = (
        usize::try_from(tu).unwrap_or(usize::MAX),
        usize::try_from(nu).unwrap_or(usize::MAX),
    );
    if tu <= limit && with_order2(tu, nu) <= limit {
        return Ok(());
    }
    let (triangles, nodes, _) = crate::classify::predict_counts(model, tree, opts.exterior);
    let nodes = with_order2(triangles, nodes);
    if triangles > limit || nodes > limit {
        return Err(EngineError::TooLarge {
            triangles,
            nodes,
            depth: tree.depth(),
            limit,
        });
    }
    Ok(())
}

/// Meshes a model.
pub fn mesh_model(model: &Model, opts: &MeshOptions) -> Result<Meshed, EngineError> {
    let t0 = Instant::now();
    opts.refine.validate().map_err(EngineError::Options)?;
    let limit = element_limit(opts);
    let mut tree = Tree::build(model, &budgeted(opts, limit), opts.exterior)?;
    check_budget(model, &tree, opts, limit)?;
    let t1 = Instant::now();
    // (a rollback below builds the tree again: its time counts as triangulation's)
    let merge_seconds = tree.merge_seconds;
    let copts = ClassifyOptions {
        exterior: opts.exterior,
        partitions: opts.partitions.max(1),
    };
    let tags = crate::classify::Tags::new(model, opts.exterior);
    let kept = |l: crate::quadtree::Label| tags.surface(l) != 0;
    let (meshes, refine) =
        match crate::triangulate::triangulate_tree(&mut tree, &opts.refine, &kept)? {
            Triangulated::Meshes(meshes, report) => (meshes, report),
            Triangulated::RolledBack(report) => {
                // the tree again, as it was before the refinement's splits, triangulated
                // without refinement
                free_later(std::mem::replace(
                    &mut tree,
                    Tree::build(model, &budgeted(opts, limit), opts.exterior)?,
                ));
                let unrefined = crate::triangulate::RefineOptions {
                    min_angle: 0.0,
                    max_area: None,
                    rel_area: None,
                    ..opts.refine
                };
                match crate::triangulate::triangulate_tree(&mut tree, &unrefined, &kept)? {
                    Triangulated::Meshes(meshes, _) => (meshes, report),
                    Triangulated::RolledBack(_) => {
                        unreachable!("a triangulation without refinement has nothing to roll back")
                    }
                }
            }
        };
    let m_t = match opts.partition.merge.mode {
        crate::quadtree::MergeMode::Off => 0.0,
        _ => opts.partition.merge.tolerance,
    };
    let certificate = crate::certify::certificate(&tree, &meshes, m_t, &kept);
    let prepared = prepare(model, &tree, meshes, &copts);
    let t2 = Instant::now();
    let mut mesh = assemble(model, &tree, prepared, &copts);
    let t_rep = Instant::now();
    let repair = if opts.refine.repair {
        let area = crate::triangulate::refine::AreaBound::model(&opts.refine, tree.frame.side);
        crate::repair::repair(model, &tags, &mut mesh, opts.refine.min_angle, area)
    } else {
        crate::repair::RepairReport::default()
    };
    let t3 = Instant::now();
    if let Some(q_t) = opts.cleanup {
        crate::cleanup::collapse_slivers(&mut mesh, q_t);
    }
    if opts.check || cfg!(debug_assertions) {
        crate::check::sanity_check(model, &mesh).map_err(EngineError::Check)?;
    } else {
        crate::check::quick_check(&mesh).map_err(EngineError::Check)?;
    }
    let second_order = if opts.second_order {
        let r = crate::order2::elevate(model, &mut mesh, opts.exterior);
        if opts.check || cfg!(debug_assertions) {
            mesh.validate()
                .map_err(|e| EngineError::Check(e.to_string()))?;
        }
        Some(r)
    } else {
        None
    };
    let t4 = Instant::now();
    let quality = QualityStats::of_mesh(&mesh);
    // summed by chunks of a fixed size in parallel, the chunks in order: the same sum for
    // any number of threads
    let meshed_area: f64 = {
        use rayon::prelude::*;
        let parts: Vec<f64> = mesh
            .triangles
            .par_chunks(1 << 16)
            .map(|ts| {
                ts.iter()
                    .map(|t| {
                        let [a, b, c] = t
                            .map(|v| P2::new(mesh.nodes[v as usize][0], mesh.nodes[v as usize][1]));
                        crate::geometry::tri_area(a, b, c)
                    })
                    .sum::<f64>()
            })
            .collect();
        parts.iter().sum()
    };
    let geometric_error = crate::certify::geometric_error(&tree, meshed_area);
    let t5 = Instant::now();
    let stats = MeshStats {
        leaves: tree.num_leaves(),
        max_depth: tree.depth(),
        nodes: mesh.nodes.len(),
        triangles: mesh.triangles.len(),
        lines: mesh.lines.len(),
        quality,
        merge: tree.merge_report.clone(),
        refine,
        repair,
        certificate,
        geometric_error,
        second_order,
        timings: Timings {
            partition: (t1 - t0).as_secs_f64() - merge_seconds,
            merge: merge_seconds,
            triangulate: (t2 - t1).as_secs_f64(),
            repair: (t3 - t_rep).as_secs_f64(),
            cleanup: (t4 - t3).as_secs_f64(),
            classify: (t_rep - t2).as_secs_f64(),
            statistics: (t5 - t4).as_secs_f64(),
        },
    };
    free_later(tree);
    Ok(Meshed { mesh, stats })
}

/// Drops `x` on a thread of its own, so that the caller goes on at once: freeing the
/// millions of small allocations of a big board's tree and leaf meshes takes a good part of
/// a second, which no later step waits for (nothing reads `x` again, so the result cannot
/// depend on when the drop runs). Where no thread can be started, the refused closure, and
/// `x` with it, is dropped here.
pub(crate) fn free_later<T: Send + 'static>(x: T) {
    let _ = std::thread::Builder::new()
        .name("qdconvert-free".into())
        .spawn(move || drop(x));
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

/// Predicts the size of the mesh of `model` by running the partition only (thesis §2.1.1),
/// without merging: merging moves nodes but keeps the leaves, and it removes about as many
/// triangles as refinement and the repair later add. Measured (2026-12-23, with the
/// automatic sizes of then) on the 54 corpus drawings that mesh and two generated boards
/// (200 and 500 traces), against the default mesh: median
/// error 3 % (43 of 56 within 10 %; the worst, −47 %, on a small drawing that refinement
/// splits a lot), where the partition with merging was off by a median 6 % (38 within
/// 10 %) and took 3.2× as long over them all (4.3 s against 1.3 s on the 500-trace
/// board). Refinement is not modelled: on a coarse mesh it can double the count (a drawing
/// at depth 5: 1 400 triangles, 714 predicted). The merge options are still validated.
pub fn predict(model: &Model, opts: &MeshOptions) -> Result<Prediction, EngineError> {
    let t0 = Instant::now();
    opts.partition
        .merge
        .validate()
        .map_err(|e| EngineError::Partition(PartitionError::Options(e)))?;
    let mut plain = budgeted(opts, element_limit(opts));
    plain.merge = crate::quadtree::MergeOptions::off();
    let tree = Tree::build(model, &plain, opts.exterior)?;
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
