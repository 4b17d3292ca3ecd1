//! The healing builder: a [`Drawing`] (exact curves as a CAD file has them, gaps, overlaps
//! and all) becomes a valid [`Model`], with a [`HealReport`] of everything it changed.
//!
//! Implements DESIGN.md, "Healing", and the thesis's robustness requirement (§1.3, §3.7: two
//! squares meant to touch must come out as two faces sharing an edge) on the model of
//! §1.1/§1.5 (faces with holes, embedded edges and vertices, shared edges).
//!
//! # Stages
//!
//! 1. **Intake** — invalid curves, zero-length curves and ignored layers are dropped and
//!    reported.
//! 2. **Tolerances** — snap, gap and floating-point tolerances from the drawing's extent,
//!    units, smallest feature and stated tolerance ([`tolerance`] documents the rule), unless
//!    [`HealOptions`] gives them.
//! 3. **Vertices** ([`snap`]) — curve ends within the snap tolerance become one vertex
//!    (greedy seeds in a fixed order: no point moves farther than the tolerance); every curve's
//!    ends are then moved exactly onto its vertices (lines and polylines get new end points,
//!    arcs are re-made through their new ends and midpoint, other kinds move by a
//!    similarity). Curves between the same vertices that run together merge; a vertex within
//!    the tolerance of another curve's interior is held on it (a T-junction); a free end
//!    joins the nearest vertex or curve within the gap tolerance, or gets a straight bridge
//!    edge when its curve is too short to move that far. A relaxation then settles every held
//!    vertex exactly on its curve(s).
//! 4. **Edges** ([`split`]) — curves are cut at every crossing, touch and held vertex into
//!    parameter intervals of the same curve (analytic for lines and arcs, Newton on the exact
//!    curves otherwise); pieces that duplicate each other merge into one edge; overshoots
//!    shorter than the gap tolerance are trimmed.
//! 5. **Faces** ([`arrange`], [`faces`]) — a half-edge arrangement of the edges, sorted
//!    around each vertex by tangent and curvature; its bounded face cycles, each component
//!    placed in the smallest face around it; material faces chosen by the drawing's regions
//!    (winding numbers by fill rule), by nesting ([`RegionMode::EvenOdd`]) or all of them
//!    ([`RegionMode::All`]), with hole and remove layers; dangling chains become embedded
//!    edges of the face they lie in, isolated points embedded vertices.
//! 6. **Chains** ([`chains`]) — a run of short straight segments meeting where it hardly
//!    turns (a tessellated arc, gear flanks as LINEs) becomes one polyline edge, so that the
//!    mesh follows its shape and not its segment lengths (off with
//!    [`HealOptions::join_chains`]).
//!
//! # Guarantees
//!
//! * The result passes [`ModelBuilder::build`](crate::model::ModelBuilder::build): every edge
//!   is a parameter interval of an exact curve whose ends meet its vertices, no two edges cross
//!   away from a shared vertex, loops close. Where the drawing defeats this (curves running
//!   along each other within the tolerance but never meeting exactly, far below the model's
//!   resolution), [`heal`] returns [`HealError::Invalid`] naming the offending edges rather
//!   than a broken model.
//! * No point moves farther than the snap tolerance, except a free end joined across a gap
//!   (at most the gap tolerance) and a vertex following the curves it is held on while their
//!   own ends settle (at most twice the gap tolerance); every move is in the report.
//! * Deterministic: the same drawing and options give the same model and report, bit for
//!   bit (no hash-map iteration, all ties broken by index).
//! * Nothing panics on any drawing: an internal failure is returned as
//!   [`HealError::Internal`].

mod arrange;
pub mod chains;
pub(crate) mod curves;
mod faces;
pub(crate) mod index;
pub(crate) mod intersect;
pub mod report;
mod snap;
mod split;
pub mod tolerance;
mod work;

pub use report::{ActionKind, Cause, HealAction, HealCounts, HealReport};

use crate::model::{Model, ModelError};
use qdconvert_importers::Drawing;
use work::Work;

/// Which bounded arrangement faces become model faces when the drawing's regions do not
/// decide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RegionMode {
    /// Regions of the drawing decide when it has any (and [`HealOptions::use_regions`]);
    /// otherwise faces at odd nesting depth of closed loops are material: a plate is, its
    /// holes are not, an island in a hole is.
    #[default]
    EvenOdd,
    /// Every bounded face is a model face of its own (multi-material models: a disk inside a
    /// box gives two faces sharing the circle).
    All,
}

/// Options of the healing builder. Lengths are in drawing units (millimetres when the
/// drawing's unit is known). Layer names compare ASCII case-insensitively.
#[derive(Clone, Debug, PartialEq)]
pub struct HealOptions {
    /// Snap tolerance; `None` (default) derives it from the drawing (see [`tolerance`]).
    pub tolerance: Option<f64>,
    /// Gap tolerance for free curve ends; `None` (default) derives it (see [`tolerance`]).
    /// Raised to the snap tolerance when smaller.
    pub gap: Option<f64>,
    /// Which faces are material without regions. Default [`RegionMode::EvenOdd`].
    pub region_mode: RegionMode,
    /// Let the drawing's regions (hatches, filled paths, B-rep faces) decide material faces.
    /// Default true.
    pub use_regions: bool,
    /// Layers whose curves bound faces; curves on other layers become embedded edges of the
    /// face they lie in. Empty (default): every layer bounds faces.
    pub faces_layers: Vec<String>,
    /// Layers whose closed loops cut holes: faces inside them are not material. Default none.
    pub hole_layers: Vec<String>,
    /// Layers whose closed loops make faces marked for removal (`Attrs::remove`, e.g. a
    /// DRILL layer). Default none.
    pub remove_layers: Vec<String>,
    /// Layers left out entirely. Default none.
    pub ignore_layers: Vec<String>,
    /// Join smooth chains of short straight segments into one polyline edge each
    /// ([`chains`]). Default true.
    pub join_chains: bool,
    /// Overlapping regions with the same paint (layer and colour) become one face: the
    /// edges between them are dropped, so that a board's traces, pads and pours drawn as
    /// separate shapes give the copper area they paint. Off: every arrangement face inside
    /// a region is a face of its own. Default true.
    pub union_regions: bool,
    /// Most crossings, touches and holds curves are cut at (`--limit crossings=N`).
    /// Default 5 000 000.
    pub max_crossings: usize,
    /// Most pairs of curve pieces with overlapping boxes intersected (`--limit
    /// pair-tests=N`). Default 200 000 000.
    pub max_pair_tests: usize,
    /// The units of the drawing handed to healing ([`crate::frame`]): the drawing as read
    /// times `2^frame.exp`. Absolute lengths of the tolerance rule (the millimetre floor)
    /// are scaled alike. Default: the drawing's own units.
    pub frame: crate::frame::Frame,
}

impl Default for HealOptions {
    fn default() -> Self {
        HealOptions {
            tolerance: None,
            gap: None,
            region_mode: RegionMode::EvenOdd,
            use_regions: true,
            faces_layers: Vec::new(),
            hole_layers: Vec::new(),
            remove_layers: Vec::new(),
            ignore_layers: Vec::new(),
            join_chains: true,
            union_regions: true,
            max_crossings: split::MAX_CROSSINGS,
            max_pair_tests: split::MAX_PAIR_TESTS,
            frame: crate::frame::Frame::IDENTITY,
        }
    }
}

impl HealOptions {
    /// True when `layer` is one of `list` (ASCII case-insensitive); a curve without a layer
    /// matches the name `0` (the DXF default layer).
    pub fn layer_listed(&self, list: &[String], layer: Option<&str>) -> bool {
        let l = layer.unwrap_or("0");
        list.iter().any(|x| x.eq_ignore_ascii_case(l))
    }
}

/// A healed drawing.
#[derive(Clone, Debug, PartialEq)]
pub struct Healed {
    /// The valid model.
    pub model: Model,
    /// What healing did.
    pub report: HealReport,
}

/// Why a drawing could not be healed into a model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HealError {
    /// An option has an unusable value.
    #[error("option {option} = {value}: {reason}")]
    BadOption {
        /// The option.
        option: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A region refers to a curve the drawing does not have.
    #[error("{file}: region {region} loop {lp} refers to curve {curve}, but the drawing has {count} curves")]
    BadRegion {
        /// The drawing's file.
        file: String,
        /// The region's label.
        region: String,
        /// Loop index.
        lp: usize,
        /// The missing curve index.
        curve: usize,
        /// Number of curves.
        count: usize,
    },
    /// Nothing usable is left.
    #[error("{file}: nothing to build a model from: {reason}")]
    Empty {
        /// The drawing's file.
        file: String,
        /// Why.
        reason: String,
    },
    /// The healed model failed validation: geometry that healing could not resolve.
    #[error("{file}: the healed geometry is not a valid model: {source}")]
    Invalid {
        /// The drawing's file.
        file: String,
        /// The validation error, naming the edges.
        source: ModelError,
    },
    /// The drawing's coordinates are outside what the mesher computes with exactly.
    #[error("{file}: {what}; outside what qdconvert meshes, rescale the drawing")]
    OutOfRange {
        /// The drawing's file.
        file: String,
        /// The coordinates found, in words.
        what: String,
    },
    /// The drawing is beyond what healing takes on (a budget of [`split`]).
    #[error("{file}: {what}: refused as too large to heal")]
    TooLarge {
        /// The drawing's file.
        file: String,
        /// Which budget, in words.
        what: String,
    },
    /// A failure inside the healing builder; please report it with the input file.
    #[error("{file}: internal error in the healing builder ({message}); please report this with the input file")]
    Internal {
        /// The drawing's file.
        file: String,
        /// What failed.
        message: String,
    },
}

/// Heals `drawing` into a valid model (see the module documentation).
pub fn heal(drawing: &Drawing, opts: &HealOptions) -> Result<Healed, HealError> {
    let file = drawing.source.display().to_string();
    for r in &drawing.regions {
        for (li, lp) in r.loops.iter().enumerate() {
            if let Some(&bad) = lp.iter().find(|&&i| i >= drawing.curves.len()) {
                return Err(HealError::BadRegion {
                    file,
                    region: r.meta.label(),
                    lp: li,
                    curve: bad,
                    count: drawing.curves.len(),
                });
            }
        }
    }
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(drawing, opts))) {
        Ok(r) => r,
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown failure".to_string());
            Err(HealError::Internal { file, message })
        }
    }
}

fn run(drawing: &Drawing, opts: &HealOptions) -> Result<Healed, HealError> {
    let file = drawing.source.display().to_string();
    let mut report = HealReport {
        source: file.clone(),
        ..Default::default()
    };
    report.counts.curves_in = drawing.curves.len();
    report.counts.points_in = drawing.points.len();
    report.counts.regions_in = drawing.regions.len();
    let intake = snap::intake(drawing, opts, &mut report);
    if intake.curves.is_empty() && intake.points.is_empty() {
        return Err(HealError::Empty {
            file,
            reason: "the drawing has no valid curve or point".into(),
        });
    }
    let st = &intake.stats;
    if st.max_coord > tolerance::MAX_COORD || (st.extent > 0.0 && st.extent < tolerance::MIN_EXTENT)
    {
        return Err(HealError::OutOfRange {
            file,
            what: format!(
                "coordinates up to {:.3e} over an extent of {:.3e}: healing computes exactly \
                 with coordinates up to {:e} and extents down to {:e} (the conversion \
                 rescales any drawing into that range whose extent is at least {:e} of its \
                 largest coordinate)",
                st.max_coord,
                st.extent,
                tolerance::MAX_COORD,
                tolerance::MIN_EXTENT,
                tolerance::MIN_EXTENT
            ),
        });
    }
    let tol = tolerance::derive(&intake.stats, opts.tolerance, opts.gap)?;
    report.tolerance = tol.snap;
    report.gap_tolerance = tol.gap;
    report.tolerance_rule = tol.rule.clone();
    report.smallest_feature = tol.smallest_feature;
    let mut w = Work {
        tol,
        curves: intake.curves,
        verts: Vec::new(),
        inc: Vec::new(),
        report,
        pending: Vec::new(),
    };
    snap::cluster(&mut w, drawing, &intake.points);
    snap::fit_all_ends(&mut w);
    snap::merge_duplicate_curves(&mut w);
    let idx = snap::PieceIndex::new(&w);
    snap::hold_on_curves(&mut w, &idx);
    snap::join_gaps(&mut w, &idx);
    drop(idx);
    snap::relax(&mut w);
    split::merge_coincident_vertices(&mut w);
    let edges = split::split(&mut w, opts.max_crossings, opts.max_pair_tests).map_err(
        |split::TooMany(what)| HealError::TooLarge {
            file: file.clone(),
            what,
        },
    )?;
    let mut model = faces::build_model(&mut w, drawing, opts, &edges, &intake.entity_curve)?;
    if opts.join_chains {
        model =
            chains::join_smooth_chains(model, &mut w.report, w.tol.extent).map_err(|source| {
                HealError::Invalid {
                    file: file.clone(),
                    source,
                }
            })?;
        w.report.counts.vertices = model.vertices.len();
        w.report.counts.edges = model.edges.len();
        w.report.counts.embedded_edges = model.faces.iter().map(|f| f.embedded_edges.len()).sum();
    }
    w.report.count_actions();
    Ok(Healed {
        model,
        report: w.report,
    })
}

#[cfg(test)]
mod tests;
