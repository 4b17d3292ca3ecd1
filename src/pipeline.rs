//! The whole conversion of one file: import → heal → attributes → mesh → write, with the
//! time of every phase and the statistics the command reports (`--stats`).
//!
//! This is the library API behind the `qdconvert` command; a Rust user can call
//! [`convert`] directly. Nothing here prints or exits.

use crate::attrs::AttrsFile;
use crate::engine::{mesh_model, EngineError, MeshOptions, MeshStats};
use crate::frame::Frame;
use crate::heal::{heal, HealError, HealOptions, HealReport};
use crate::model::{Mcp, Model, RefinePoint};
use crate::quality::QualityStats;
use qdconvert_exporters::{ExportError, Mesh, WriteOptions, Written};
use qdconvert_geom::Curve;
use qdconvert_geom::P2;
use qdconvert_importers::{Drawing, ImportError, ImportOptions, LengthUnit};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How the mesh size was chosen.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Sizing {
    /// From the options as given (MCPs, attribute file).
    #[default]
    Explicit,
    /// No size was given: faces get depth [`AUTO_FACE_DEPTH`] and every edge a depth from
    /// its length and its gap to the nearest edge it does not meet ([`crate::sizing`]):
    /// cells no wider than [`AUTO_GAP_CELL`] times the gap and [`AUTO_LENGTH_CELL`] times
    /// the length, at most [`AUTO_MAX_DEPTH`], so the smallest
    /// features (short edges, thin strips, narrow necks) are resolved and large faces stay
    /// coarse inside; a curved edge gets cells no larger than its bend radius times
    /// [`crate::sizing::CURVE_CELL_TURN`], and the vertices where fields are singular two
    /// levels more ([`AUTO_SINGULAR_GRADE`]).
    Auto,
}

/// Face depth of the automatic size.
pub const AUTO_FACE_DEPTH: u8 = 4;
/// Deepest edge depth the automatic size asks for.
pub const AUTO_MAX_DEPTH: u8 = 12;
/// Widest automatic cell on an edge, as a fraction of its gap ([`crate::sizing`]): cells
/// no wider than the gap, so a strip (a trace, a slot, a stroked outline) is one to two
/// cells across and its triangles are about its width, as a quality mesher makes them.
/// At 0.5 (two to four cells across) the corpus drawings had 2.15 times the triangles at
/// the same quality (`benches/README.md`, "Automatic sizes: cells as wide as the gap").
pub const AUTO_GAP_CELL: f64 = 1.0;
/// Widest automatic cell on an edge, as a fraction of its length: a short edge gets at
/// least two cells along it.
pub const AUTO_LENGTH_CELL: f64 = 0.5;

/// Everything a conversion needs.
#[derive(Clone, Debug, Default)]
pub struct ConvertOptions {
    /// Reader options.
    pub import: ImportOptions,
    /// Healing options.
    pub heal: HealOptions,
    /// Engine options.
    pub mesh: MeshOptions,
    /// Writer options.
    pub write: WriteOptions,
    /// How the size was chosen.
    pub sizing: Sizing,
    /// Per-entity attributes.
    pub attrs: Option<AttrsFile>,
    /// Units of the written coordinates ([`OutputUnits`]).
    pub units: OutputUnits,
    /// Close cracks between faces narrower than the merge distance of their cells into
    /// shared edges ([`crate::quadtree::cracks`], thesis §3.7) by healing again with a
    /// larger snap tolerance. Off by default: two conductors a hair apart stay apart.
    pub close_cracks: bool,
    /// STEP/IGES read in a worker process: its time limit (`None`: 600 s) and its
    /// address-space limit in bytes (`None`: none).
    pub occt_limits: (Option<std::time::Duration>, Option<u64>),
}

/// What the written coordinates are in. The engine meshes in the drawing's own units (mm
/// when the file states a unit, else as they are); a solver may want metres (Elmer, a
/// Palace run with `L0 = 1`), so the output can be converted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum OutputUnits {
    /// As meshed: mm when the file states its unit, else the file's numbers.
    #[default]
    AsDrawn,
    /// Converted to this unit; the file must state its unit.
    Unit(Unit),
    /// Multiplied by this factor; the output is then unitless.
    Scale(f64),
}

/// A length unit for the output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Micrometre.
    Um,
    /// Millimetre.
    Mm,
    /// Centimetre.
    Cm,
    /// Metre.
    M,
    /// Inch.
    In,
}

impl Unit {
    /// Millimetres per unit.
    pub fn mm(self) -> f64 {
        match self {
            Unit::Um => 1e-3,
            Unit::Mm => 1.0,
            Unit::Cm => 10.0,
            Unit::M => 1000.0,
            Unit::In => 25.4,
        }
    }

    /// The unit's symbol, as written into the output.
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Um => "um",
            Unit::Mm => "mm",
            Unit::Cm => "cm",
            Unit::M => "m",
            Unit::In => "in",
        }
    }
}

/// Wall time of each phase, seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTimes {
    /// Reading the file.
    pub import: f64,
    /// Healing into a model.
    pub heal: f64,
    /// Spatial partition, its node merging left out.
    pub partition: f64,
    /// Node merging on the partition.
    pub merge: f64,
    /// Successive triangulation.
    pub triangulate: f64,
    /// Local repair of the triangles left below the angle bound.
    pub repair: f64,
    /// Clean-up by edge collapse (`--cleanup`; 0 when off) and the mesh checks.
    pub cleanup: f64,
    /// Classification into the output mesh.
    pub classify: f64,
    /// Statistics of the mesh (quality, geometric error, per surface) and its scaling to
    /// the output's units.
    pub statistics: f64,
    /// Writing the output, its syncing left out.
    pub write: f64,
    /// Syncing the output files and their directories to the disk (0 with `--no-sync`).
    pub sync: f64,
    /// All of it.
    pub total: f64,
}

/// Counts of one surface.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SurfaceStats {
    /// Surface tag in the output.
    pub tag: u32,
    /// Its physical group names.
    pub physical: Vec<String>,
    /// Nodes used by its triangles.
    pub nodes: usize,
    /// Triangles.
    pub triangles: usize,
    /// Line elements on its boundary curves.
    pub lines: usize,
    /// Area in the output's units squared (`null` in JSON when it is beyond the
    /// floating-point range, as for a drawing 1e200 or 1e-200 wide: see [`crate::frame`]).
    pub area: f64,
}

/// Statistics of a conversion (`--stats FILE.json`; keys are documented in the README).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Stats {
    /// The input file.
    pub input: String,
    /// The files written.
    pub outputs: Vec<String>,
    /// Unit of the coordinates (`mm` or empty).
    pub unit: String,
    /// How the size was chosen, in words.
    pub sizing: String,
    /// Totals.
    pub nodes: usize,
    /// Triangles.
    pub triangles: usize,
    /// Line elements.
    pub lines: usize,
    /// Leaves of the quadtree.
    pub leaves: usize,
    /// Deepest leaf.
    pub max_depth: u8,
    /// Per surface.
    pub surfaces: Vec<SurfaceStats>,
    /// Quality of all triangles.
    pub quality: QualityStats,
    /// What node merging on the partition did.
    pub merge: crate::quadtree::MergeReport,
    /// What the quality refinement of the leaves did.
    pub refine: crate::triangulate::RefineReport,
    /// What the local repair of the finished mesh did.
    pub repair: crate::repair::RepairReport,
    /// The quality certificate of the leaves.
    pub certificate: crate::certify::Certificate,
    /// Area and distance between the mesh boundary and the exact curves.
    pub geometric_error: crate::certify::GeometricError,
    /// Second-order elevation (`--order 2`): curved and straightened sides.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_order: Option<crate::order2::Order2Report>,
    /// Healing counts.
    pub heal: serde_json::Value,
    /// Entities read and skipped by the importer, and its warnings.
    pub import: serde_json::Value,
    /// Warnings from the attribute file.
    pub attr_warnings: Vec<String>,
    /// Phase times.
    pub times: PhaseTimes,
    /// Peak resident memory of the process so far, bytes (Linux; 0 elsewhere).
    pub peak_memory: u64,
}

/// Why a conversion failed, by phase.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    /// Reading the input.
    #[error(transparent)]
    Import(#[from] ImportError),
    /// Healing it into a model.
    #[error(transparent)]
    Heal(#[from] HealError),
    /// Meshing.
    #[error("{file}: {source}")]
    Engine {
        /// The input.
        file: String,
        /// The engine's error.
        source: EngineError,
    },
    /// Writing.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// An error whose places and lengths are in the model's units, not the drawing's
    /// ([`crate::frame`]), and says so.
    #[error("{source}{note}")]
    InFrame {
        /// The error.
        source: Box<ConvertError>,
        /// The note naming the units.
        note: String,
    },
    /// The output unit asked for cannot be reached from the input.
    #[error("{file}: {what}")]
    Units {
        /// The input.
        file: String,
        /// What is wrong.
        what: String,
    },
}

impl ConvertError {
    /// The error itself, without the note on the units its places are in
    /// ([`ConvertError::InFrame`]): what to match on.
    pub fn root(&self) -> &ConvertError {
        match self {
            ConvertError::InFrame { source, .. } => source.root(),
            e => e,
        }
    }
}

/// Multiplies every coordinate of `mesh` by `f` (nodes, and the origin of the plane the
/// 3D coordinates are mapped through); connectivity, tags and qualities stay.
fn scale_mesh(mesh: &mut Mesh, f: f64) {
    for p in &mut mesh.nodes {
        p[0] *= f;
        p[1] *= f;
    }
    if let Some(pl) = &mut mesh.plane {
        pl.origin = pl.origin.map(|x| x * f);
    }
}

/// The result of [`convert`].
#[derive(Debug)]
pub struct Converted {
    /// The mesh.
    pub mesh: Mesh,
    /// Its statistics.
    pub stats: Stats,
    /// The heal report.
    pub heal_report: HealReport,
}

/// A model read and healed, before meshing (what `qdconvert inspect` looks at).
#[derive(Debug)]
pub struct Prepared {
    /// The drawing as read.
    pub drawing: Drawing,
    /// The healed model with attributes applied.
    pub model: Model,
    /// What healing did.
    pub heal_report: HealReport,
    /// Attribute-file warnings.
    pub attr_warnings: Vec<String>,
    /// Seconds spent importing and healing.
    pub times: (f64, f64),
    /// The units `model` is in: the drawing's, or a power-of-two multiple of them for a
    /// drawing outside the normal coordinate range ([`crate::frame`]).
    pub frame: Frame,
}

/// Heals an already read drawing and applies the options' attributes and automatic sizes.
///
/// A drawing outside the normal coordinate range is healed in a power-of-two multiple of
/// its units ([`Prepared::frame`], [`crate::frame`]); the heal report is in the drawing's
/// own units.
pub fn prepare(
    drawing: Drawing,
    opts: &ConvertOptions,
    import_secs: f64,
) -> Result<Prepared, ConvertError> {
    let t0 = Instant::now();
    let frame = Frame::for_drawing(&drawing)?;
    let in_frame = |e: ConvertError| frame.wrap(e);
    let md = frame.drawing(&drawing);
    let heal_opts = frame.heal_options(&opts.heal);
    let attrs = opts.attrs.as_ref().map(|a| frame.attrs(a));
    let mesh_opts = frame.mesh_options(&opts.mesh);
    let (mut model, mut report, mut attr_warnings) =
        heal_and_size(&md, attrs.as_ref(), &opts.sizing, &heal_opts).map_err(in_frame)?;
    // cracks narrower than the merge distance: closed into shared edges on request (thesis
    // §3.7), else named when they are narrower than the healing gap tolerance too (which
    // also bounds the search)
    let widest = if opts.close_cracks {
        f64::INFINITY
    } else {
        report.gap_tolerance
    };
    if let Some(c) = crate::quadtree::cracks::crack_width(
        &model,
        &mesh_opts.partition,
        opts.mesh.exterior,
        widest,
    ) {
        let need = c.width * (1.0 + 1e-6) + f64::EPSILON * model.bbox().diagonal();
        let partial = if c.complete {
            ""
        } else {
            " (the search for cracks stopped at its budget: there may be more)"
        };
        // lengths in the messages in the drawing's units
        let du = |x: f64| frame.to_drawing(x);
        if c.pairs == 0 {
            report.warnings.push(
                "the search for cracks between faces stopped at its budget before finding one: \
                 there may be some"
                    .to_string(),
            );
        } else if opts.close_cracks && need <= c.limit {
            let reheal = HealOptions {
                tolerance: Some(report.tolerance.max(need)),
                gap: Some(report.gap_tolerance.max(need)),
                ..heal_opts.clone()
            };
            let before = report.tolerance;
            (model, report, attr_warnings) =
                heal_and_size(&md, attrs.as_ref(), &opts.sizing, &reheal).map_err(in_frame)?;
            report.warnings.push(format!(
                "closed {} crack(s) up to {:.3e} wide between faces, closer than the merge \
                 distance (m_t x cell side) of their edges (thesis 3.7): snap tolerance raised \
                 from {:.3e} to {:.3e}{partial}",
                c.pairs,
                du(c.width),
                du(before),
                du(need)
            ));
        } else if opts.close_cracks {
            report.warnings.push(format!(
                "kept {} crack(s) up to {:.3e} wide between faces: closing them needs a snap \
                 tolerance above the merge distance of the finest edge ({:.3e}){partial}",
                c.pairs,
                du(c.width),
                du(c.limit)
            ));
        } else {
            report.warnings.push(format!(
                "{} pair(s) of edges of different faces are only {:.3e} apart, closer than the \
                 merge distance of their cells: a crack the mesh keeps (--close-cracks makes \
                 the faces share an edge there, thesis 3.7){partial}",
                c.pairs,
                du(c.width)
            ));
        }
    }
    drop(md);
    frame.heal_report_to_drawing(&mut report);
    let heal_secs = t0.elapsed().as_secs_f64();
    Ok(Prepared {
        drawing,
        model,
        heal_report: report,
        attr_warnings,
        times: (import_secs, heal_secs),
        frame,
    })
}

/// Heals `drawing` (in model units) with `heal_opts`, then applies the attribute file and
/// the automatic sizes.
fn heal_and_size(
    drawing: &Drawing,
    attrs: Option<&AttrsFile>,
    sizing: &Sizing,
    heal_opts: &HealOptions,
) -> Result<(Model, HealReport, Vec<String>), ConvertError> {
    let healed = heal(drawing, heal_opts)?;
    let mut model = healed.model;
    let attr_warnings = match attrs {
        Some(a) => a.apply(&mut model),
        None => Vec::new(),
    };
    if *sizing == Sizing::Auto {
        apply_auto_sizes(&mut model);
    }
    Ok((model, healed.report, attr_warnings))
}

/// Reads a file with the reader its extension names (in process).
pub fn import(path: &Path, opts: &ConvertOptions) -> Result<(Drawing, f64), ConvertError> {
    let t0 = Instant::now();
    let d = qdconvert_importers::read(path, &opts.import)?;
    Ok((d, t0.elapsed().as_secs_f64()))
}

/// Meshes a prepared model and writes it to `output` (when given).
pub fn mesh_and_write(
    p: &Prepared,
    output: Option<&Path>,
    opts: &ConvertOptions,
) -> Result<Converted, ConvertError> {
    let t_start = Instant::now();
    let file = p.drawing.source.display().to_string();
    let frame = p.frame;
    let meshed = mesh_model(&p.model, &frame.mesh_options(&opts.mesh)).map_err(|source| {
        frame.wrap(ConvertError::Engine {
            file: file.clone(),
            source,
        })
    })?;
    let t_stats = Instant::now();
    let mut mesh = meshed.mesh;
    let mut surfaces = surface_stats(&mesh);
    if !frame.is_identity() {
        // Exact: a power of two (before the plane is set, which is in drawing units).
        scale_mesh(&mut mesh, frame.to_drawing(1.0));
    }
    mesh.unit = match p.drawing.unit {
        LengthUnit::Millimetre => "mm".into(),
        LengthUnit::Unitless => String::new(),
    };
    mesh.plane = p.drawing.plane.map(|pl| qdconvert_exporters::Plane {
        origin: pl.origin,
        u: pl.u,
        v: pl.v,
    });
    let factor = match opts.units {
        OutputUnits::AsDrawn => None,
        OutputUnits::Scale(f) => {
            mesh.unit = String::new();
            Some(f)
        }
        OutputUnits::Unit(u) => match p.drawing.unit {
            LengthUnit::Millimetre => {
                mesh.unit = u.symbol().to_string();
                Some(1.0 / u.mm())
            }
            LengthUnit::Unitless => {
                return Err(ConvertError::Units {
                    file,
                    what: format!(
                        "the file states no length unit, so its coordinates cannot be \
                         converted to {}; give the factor with --scale instead",
                        u.symbol()
                    ),
                })
            }
        },
    };
    if let Some(f) = factor.filter(|&f| f != 1.0) {
        scale_mesh(&mut mesh, f);
    }
    let f = factor.unwrap_or(1.0);
    for s in &mut surfaces {
        s.area = frame.area_to_drawing(s.area) * f * f;
    }
    let t_write = Instant::now();
    let statistics = (t_write - t_stats).as_secs_f64();
    let written = match output {
        Some(o) => qdconvert_exporters::write_measured(&mesh, o, &opts.write)?,
        None => Written::default(),
    };
    let sync = written.sync_seconds;
    let outputs: Vec<PathBuf> = written.files;
    let write = t_write.elapsed().as_secs_f64() - sync;
    let ms: &MeshStats = &meshed.stats;
    let times = PhaseTimes {
        import: p.times.0,
        heal: p.times.1,
        partition: ms.timings.partition,
        merge: ms.timings.merge,
        triangulate: ms.timings.triangulate,
        repair: ms.timings.repair,
        cleanup: ms.timings.cleanup,
        classify: ms.timings.classify,
        statistics: ms.timings.statistics + statistics,
        write,
        sync,
        total: p.times.0 + p.times.1 + t_start.elapsed().as_secs_f64(),
    };
    let stats = Stats {
        input: file,
        outputs: outputs.iter().map(|o| o.display().to_string()).collect(),
        unit: mesh.unit.clone(),
        sizing: sizing_words(opts, &p.model),
        nodes: ms.nodes,
        triangles: ms.triangles,
        lines: ms.lines,
        leaves: ms.leaves,
        max_depth: ms.max_depth,
        surfaces,
        quality: ms.quality.clone(),
        merge: ms.merge.clone(),
        refine: crate::triangulate::RefineReport {
            max_area: ms.refine.max_area.map(|a| frame.area_to_drawing(a)),
            ..ms.refine.clone()
        },
        repair: frame.repair_to_drawing(&ms.repair),
        certificate: frame.certificate_to_drawing(&ms.certificate),
        geometric_error: frame.geometric_error_to_drawing(&ms.geometric_error),
        second_order: ms.second_order.clone(),
        heal: serde_json::to_value(&p.heal_report.counts).unwrap_or_default(),
        import: serde_json::to_value(&p.drawing.report).unwrap_or_default(),
        attr_warnings: p.attr_warnings.clone(),
        times,
        peak_memory: peak_memory(),
    };
    Ok(Converted {
        mesh,
        stats,
        heal_report: p.heal_report.clone(),
    })
}

/// Reads, heals, meshes and writes one file.
pub fn convert(
    input: &Path,
    output: Option<&Path>,
    opts: &ConvertOptions,
) -> Result<Converted, ConvertError> {
    let (d, t) = import(input, opts)?;
    let p = prepare(d, opts, t)?;
    mesh_and_write(&p, output, opts)
}

/// Most refinement points the automatic sizes put along close stretches of edges
/// ([`crate::sizing::EdgeGap::local`]); beyond, an edge with more takes their depth itself.
const MAX_GAP_POINTS: usize = 1 << 22;

/// Sets the automatic sizes (see [`Sizing::Auto`]) on entities that have no MCP.
pub fn apply_auto_sizes(model: &mut Model) {
    for f in &mut model.faces {
        if f.attrs.mcp.is_none() {
            f.attrs.mcp = Some(Mcp::Depth(AUTO_FACE_DEPTH));
        }
    }
    let root = root_side(model);
    // gaps wider than this ask for no finer cells than the faces get anyway
    let limit = root / f64::from(1u32 << (AUTO_FACE_DEPTH - 1));
    let gaps = crate::sizing::edge_gaps(model, limit);
    let turn = crate::sizing::CURVE_CELL_TURN;
    let mut bend_points = Vec::new();
    let mut gap_points = Vec::new();
    for (i, gap) in gaps.into_iter().enumerate() {
        let e = &model.edges[i];
        if e.attrs.mcp.is_some() {
            continue;
        }
        let len = model.curves[e.curve.0 as usize].length(e.t0, e.t1);
        let cell = gap.strip.map_or(AUTO_LENGTH_CELL * len, |g| {
            (AUTO_GAP_CELL * g).min(AUTO_LENGTH_CELL * len)
        });
        let mut d = Mcp::Length(cell)
            .depth(root, AUTO_MAX_DEPTH)
            .max(AUTO_FACE_DEPTH);
        // where the edge comes closer to another than its depth resolves over a short
        // stretch: refinement points on the curve along the stretch, half a cell of the
        // depth it asks for apart
        let curve = &model.curves[e.curve.0 as usize];
        for &(t0, t1, g) in &gap.local {
            let dg = Mcp::Length(AUTO_GAP_CELL * g).depth(root, AUTO_MAX_DEPTH);
            if dg <= d {
                continue;
            }
            let cell = root / f64::from(1u32 << dg);
            let along = curve.eval(t0).dist(curve.eval(t1));
            let n = (along / (0.5 * cell)).ceil().clamp(1.0, 64.0) as usize;
            if gap_points.len() + n > MAX_GAP_POINTS {
                // past the cap the edge takes the depth itself (the rule before stretches)
                d = d.max(dg);
                continue;
            }
            for k in 0..=n {
                gap_points.push(RefinePoint {
                    at: curve.eval(t0 + (t1 - t0) * k as f64 / n as f64),
                    mcp: Mcp::Depth(dg),
                });
            }
        }
        if let Curve::Arc(a) = &model.curves[e.curve.0 as usize] {
            d = d.max(Mcp::Length(a.radius * turn).depth(root, AUTO_MAX_DEPTH));
        } else {
            // where the curve bends more than its depth resolves, a refinement point; one
            // per cell of the depth it asks for
            let mut last: Option<(P2, u8)> = None;
            for (p, r) in crate::sizing::bend_samples(model, i, root) {
                let dr = Mcp::Length(r * turn).depth(root, AUTO_MAX_DEPTH);
                if dr <= d {
                    continue;
                }
                let cell = root / f64::from(1u32 << dr);
                if let Some((q, dq)) = last {
                    if dq >= dr && q.dist(p) < 0.5 * cell {
                        continue;
                    }
                }
                last = Some((p, dr));
                bend_points.push(RefinePoint {
                    at: p,
                    mcp: Mcp::Depth(dr),
                });
            }
        }
        model.edges[i].attrs.mcp = Some(Mcp::Depth(d));
    }
    model.refine_points.extend(bend_points);
    model.refine_points.extend(gap_points);
    grade_singular_vertices(model);
}

/// Levels finer than their edges that the automatic sizes give the vertices where a field
/// is singular; the 2:1 balance of the partition grades the cells back out from them.
pub const AUTO_SINGULAR_GRADE: u8 = 2;

/// Automatic sizes, last step: the vertices where solutions of elliptic problems (and
/// electromagnetic fields) are singular — re-entrant corners of kept faces (an interior
/// angle α of at least 225°, where the singularity r^(π/α) is strong) and the free ends of
/// curves (the ends of an embedded strip conductor) — get [`AUTO_SINGULAR_GRADE`] levels more
/// than the deepest edge at them, unless they have an MCP of their own.
fn grade_singular_vertices(model: &mut Model) {
    let mut singular = vec![false; model.vertices.len()];
    let mut degree = vec![0u32; model.vertices.len()];
    for e in &model.edges {
        degree[e.start.0 as usize] += 1;
        degree[e.end.0 as usize] += 1;
    }
    for (v, &d) in degree.iter().enumerate() {
        singular[v] |= d == 1;
    }
    // tangent leaving the use's start, and arriving at its end, in the loop's direction
    let tangents = |u: &crate::model::Use| {
        let e = &model.edges[u.edge.0 as usize];
        let c = &model.curves[e.curve.0 as usize];
        let (d0, d1) = (c.deriv(e.t0), c.deriv(e.t1));
        if u.forward {
            (d0, d1, e.end)
        } else {
            (P2::new(-d1.x, -d1.y), P2::new(-d0.x, -d0.y), e.start)
        }
    };
    for f in model.faces.iter().filter(|f| !f.attrs.remove) {
        for lp in std::iter::once(&f.outer).chain(&f.holes) {
            let n = lp.uses.len();
            for k in 0..n {
                let (_, arrive, v) = tangents(&lp.uses[k]);
                let (leave, _, _) = tangents(&lp.uses[(k + 1) % n]);
                // the face is on the left of its loops: a right turn is a re-entrant corner
                let turn = arrive.cross(leave).atan2(arrive.dot(leave));
                if turn < -(45f64).to_radians() {
                    singular[v.0 as usize] = true;
                }
            }
        }
    }
    let mut edge_depth = vec![0u8; model.vertices.len()];
    for e in &model.edges {
        if let Some(Mcp::Depth(d)) = e.attrs.mcp {
            for v in [e.start, e.end] {
                edge_depth[v.0 as usize] = edge_depth[v.0 as usize].max(d);
            }
        }
    }
    for (i, v) in model.vertices.iter_mut().enumerate() {
        if singular[i] && v.attrs.mcp.is_none() {
            let d = (edge_depth[i].max(AUTO_FACE_DEPTH) + AUTO_SINGULAR_GRADE).min(AUTO_MAX_DEPTH);
            v.attrs.mcp = Some(Mcp::Depth(d));
        }
    }
}

/// Side of the square the automatic sizes measure cells against: the larger extent of the
/// model's box.
pub(crate) fn root_side(model: &Model) -> f64 {
    let s = model.bbox().size();
    s.x.max(s.y).max(f64::MIN_POSITIVE)
}

fn sizing_words(opts: &ConvertOptions, model: &Model) -> String {
    match opts.sizing {
        Sizing::Explicit => "as given".into(),
        Sizing::Auto => {
            let (lo, hi) =
                model
                    .edges
                    .iter()
                    .fold((u8::MAX, 0u8), |(lo, hi), e| match e.attrs.mcp {
                        Some(Mcp::Depth(d)) => (lo.min(d), hi.max(d)),
                        _ => (lo, hi),
                    });
            if hi == 0 {
                format!("automatic: faces depth {AUTO_FACE_DEPTH}")
            } else {
                format!("automatic: faces depth {AUTO_FACE_DEPTH}, edges depth {lo}-{hi} from their lengths, gaps and curvature, {} refinement points", model.refine_points.len())
            }
        }
    }
}

fn surface_stats(mesh: &Mesh) -> Vec<SurfaceStats> {
    let group_name: std::collections::HashMap<u32, &str> = mesh
        .physical_groups
        .iter()
        .filter(|g| g.dim == 2)
        .map(|g| (g.tag, g.name.as_str()))
        .collect();
    let mut out: Vec<SurfaceStats> = mesh
        .surfaces
        .iter()
        .map(|s| SurfaceStats {
            tag: s.tag,
            physical: s
                .physicals
                .iter()
                .filter_map(|t| group_name.get(t).map(|n| n.to_string()))
                .collect(),
            ..Default::default()
        })
        .collect();
    // line elements per curve, counted once
    let mut lines_of: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    for &c in &mesh.line_curve {
        *lines_of.entry(c).or_default() += 1;
    }
    // surface tag -> its place in `out`: a binary search of the sorted tags (surfaces are
    // far fewer than triangles, thousands on a large board; a SipHash lookup per triangle
    // cost more than the counting)
    let mut by_tag: Vec<(u32, usize)> = out.iter().enumerate().map(|(i, s)| (s.tag, i)).collect();
    by_tag.sort_unstable();
    let pos = |tag: u32| -> Option<usize> {
        by_tag
            .binary_search_by_key(&tag, |e| e.0)
            .ok()
            .map(|k| by_tag[k].1)
    };
    // nodes per surface: each node counts for the first surface whose triangle uses it;
    // the few used by several surfaces (on the curves between them) are counted from
    // their (surface, node) pairs
    const NONE: u32 = u32::MAX;
    const MANY: u32 = u32::MAX - 1;
    // in parallel by chunks of a fixed size, the chunks' sums added in order (the same
    // figures for any number of threads); a node's owner (none, one surface, or many) does
    // not depend on the order its triangles are seen in
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicU32, Ordering::Relaxed};
    const CHUNK: usize = 1 << 16;
    let owner: Vec<AtomicU32> = (0..mesh.nodes.len())
        .map(|_| AtomicU32::new(NONE))
        .collect();
    let parts: Vec<Vec<(usize, f64)>> = mesh
        .triangles
        .par_chunks(CHUNK)
        .zip(mesh.triangle_surface.par_chunks(CHUNK))
        .map(|(ts, ss)| {
            let mut part = vec![(0usize, 0.0f64); out.len()];
            for (t, &s) in ts.iter().zip(ss) {
                let Some(i) = pos(s) else { continue };
                part[i].0 += 1;
                let [a, b, c] =
                    t.map(|v| P2::new(mesh.nodes[v as usize][0], mesh.nodes[v as usize][1]));
                part[i].1 += 0.5 * (b - a).cross(c - a);
                for &v in t {
                    let o = &owner[v as usize];
                    let now = o.load(Relaxed);
                    if now == i as u32 || now == MANY {
                        continue;
                    }
                    if now != NONE
                        || o.compare_exchange(NONE, i as u32, Relaxed, Relaxed)
                            .is_err_and(|x| x != i as u32)
                    {
                        o.store(MANY, Relaxed);
                    }
                }
            }
            part
        })
        .collect();
    for part in parts {
        for (s, (n, a)) in out.iter_mut().zip(part) {
            s.triangles += n;
            s.area += a;
        }
    }
    let owner: Vec<u32> = owner.into_iter().map(AtomicU32::into_inner).collect();
    let mut node_counts = vec![0usize; out.len()];
    for &o in &owner {
        if o < MANY {
            node_counts[o as usize] += 1;
        }
    }
    let mut shared: Vec<(u32, u32)> = mesh
        .triangles
        .par_chunks(CHUNK)
        .zip(mesh.triangle_surface.par_chunks(CHUNK))
        .flat_map_iter(|(ts, ss)| {
            ts.iter()
                .zip(ss)
                .filter_map(|(t, &s)| pos(s).map(|i| (t, i as u32)))
                .flat_map(|(t, i)| {
                    t.iter()
                        .filter(|&&v| owner[v as usize] == MANY)
                        .map(move |&v| (i, v))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    shared.par_sort_unstable();
    shared.dedup();
    for &(i, _) in &shared {
        node_counts[i as usize] += 1;
    }
    for (i, s) in out.iter_mut().enumerate() {
        s.nodes = node_counts[i];
        let curves: std::collections::BTreeSet<u32> = mesh.surfaces[i]
            .boundary
            .iter()
            .map(|b| b.unsigned_abs() as u32)
            .collect();
        s.lines = curves
            .iter()
            .map(|c| lines_of.get(c).copied().unwrap_or(0))
            .sum();
    }
    out
}

/// Peak resident memory of this process, bytes (`VmHWM` on Linux; 0 elsewhere).
pub fn peak_memory() -> u64 {
    crate::engine::proc_kib("/proc/self/status", "VmHWM:").map_or(0, |kib| kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelBuilder;

    /// Two surfaces sharing the nodes of the line between them, with tags that are not
    /// their places: each counts its own nodes, the shared ones once for each surface.
    #[test]
    fn surface_stats_count_shared_nodes_for_each_surface() {
        use qdconvert_exporters::SurfaceEntity;
        let surface = |tag: u32| SurfaceEntity {
            tag,
            boundary: Vec::new(),
            physicals: Vec::new(),
        };
        // a unit square of two triangles (surface 7) beside another (surface 3), sharing
        // the side x = 1; node 1 also appears twice in surface 7
        let mesh = Mesh {
            nodes: vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 1.0],
                [0.0, 1.0],
                [2.0, 0.0],
                [2.0, 1.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]],
            triangle_surface: vec![7, 7, 3, 3],
            surfaces: vec![surface(7), surface(3)],
            ..Mesh::default()
        };
        let s = surface_stats(&mesh);
        assert_eq!((s[0].tag, s[0].triangles, s[0].nodes), (7, 2, 4));
        assert_eq!((s[1].tag, s[1].triangles, s[1].nodes), (3, 2, 4));
        assert!((s[0].area - 1.0).abs() < 1e-12 && (s[1].area - 1.0).abs() < 1e-12);
    }

    #[test]
    fn automatic_sizes_grade_toward_the_reentrant_corner_only() {
        let mut b = ModelBuilder::new();
        let pts = [
            (-1.0, -1.0),
            (1.0, -1.0),
            (1.0, 0.0),
            (0.0, 0.0),
            (0.0, 1.0),
            (-1.0, 1.0),
        ]
        .map(|(x, y)| P2::new(x, y));
        let (outer, vs) = b.polygon(&pts);
        b.face(outer, vec![]);
        let mut model = b.build().unwrap();
        apply_auto_sizes(&mut model);
        let depth = |v: crate::model::VertexId| match model.vertices[v.0 as usize].attrs.mcp {
            Some(Mcp::Depth(d)) => Some(d),
            _ => None,
        };
        // the corner at the origin (index 3) is re-entrant; the convex ones get nothing
        let edge = model.edges.iter().filter_map(|e| match e.attrs.mcp {
            Some(Mcp::Depth(d)) => Some(d),
            _ => None,
        });
        let deepest = edge.max().unwrap();
        assert_eq!(depth(vs[3]), Some(deepest + AUTO_SINGULAR_GRADE));
        for k in [0, 1, 2, 4, 5] {
            assert_eq!(depth(vs[k]), None, "convex corner {k}");
        }
    }
}
