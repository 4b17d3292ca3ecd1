//! The heal report: every action the healing builder took on a drawing — what, where, how
//! far, and which source entities were involved — plus counts and warnings.
//!
//! The report is data (serde JSON through [`HealReport::to_json`]), never a log line: a
//! caller can show the one-line [`HealReport::summary`], write the JSON next to the mesh,
//! or assert on single actions in tests.

use qdconvert_geom::P2;
use serde::Serialize;

/// The kind of a healing action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionKind {
    /// Curve ends (or a vertex and a curve) within a tolerance became one vertex.
    Snap,
    /// A snap or a new edge that closed a loop.
    Closure,
    /// A curve was split at a vertex in its interior.
    Split,
    /// Duplicate or overlapping edges became one edge.
    Merge,
    /// Geometry was removed.
    Drop,
    /// Edges of a smooth chain became one polyline edge ([`super::chains`]).
    Join,
}

/// Why an action was taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Cause {
    /// Curve end points within the snap tolerance of each other.
    Endpoints,
    /// An isolated point within the snap tolerance of a curve end.
    Point,
    /// A vertex within the snap tolerance of a curve's interior moved onto the curve.
    OntoCurve,
    /// A free curve end joined a vertex or a curve across a gap within the gap tolerance.
    Gap,
    /// A gap closed with a new straight edge, because the curve ends could not move that far.
    Bridge,
    /// Two curves cross.
    Crossing,
    /// A curve end (or vertex) lies on another curve's interior: a T-junction.
    Junction,
    /// Two curves touch tangentially.
    Touch,
    /// Arcs of circles whose centres and radii differ by less than the snap tolerance were
    /// put on one circle (a round cap refitted to a snapped end beside the cap it repeats).
    SameCircle,
    /// A spline stands still over a knot span (repeated control points at a corner).
    Standstill,
    /// Two edges run along each other between the same vertices.
    Duplicate,
    /// The curve's definition is invalid (non-finite values, zero radius, bad knots).
    Invalid,
    /// A curve or edge without length.
    ZeroLength,
    /// A curve shorter than the snap tolerance whose ends became one vertex.
    Collapsed,
    /// A dangling piece beyond a crossing, shorter than the gap tolerance.
    Overshoot,
    /// An edge or open chain that bounds no material face and lies in none.
    OutsideFaces,
    /// An isolated point outside every material face.
    IsolatedPoint,
    /// The curve is on an ignored layer.
    IgnoredLayer,
    /// A region loop that does not close after healing.
    OpenRegionLoop,
    /// A loop that encloses no area.
    DegenerateLoop,
    /// Straight segments meeting at vertices where the chain hardly turns: a curve drawn
    /// as a chain of short segments.
    SmoothChain,
    /// An edge with the same paint (layer and colour) on both sides: inside the union of
    /// overlapping shapes, such as a trace and its pad.
    Union,
}

/// One healing action.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HealAction {
    /// What was done.
    pub kind: ActionKind,
    /// Why.
    pub cause: Cause,
    /// Where (drawing units).
    pub at: P2,
    /// How far, drawing units: the largest distance a point moved (snap), the gap that was
    /// closed (closure), the largest distance between merged edges (merge), the length of
    /// what was removed (drop); 0 for splits.
    pub distance: f64,
    /// Source entity labels (`LINE #1F`, `HATCH #114A`), sorted, without repeats.
    pub sources: Vec<String>,
}

/// Counts of the input, the actions and the output.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct HealCounts {
    /// Curves in the drawing.
    pub curves_in: usize,
    /// Isolated points in the drawing.
    pub points_in: usize,
    /// Regions in the drawing.
    pub regions_in: usize,
    /// Snap actions.
    pub snaps: usize,
    /// Closure actions.
    pub closures: usize,
    /// Split actions.
    pub splits: usize,
    /// Merge actions.
    pub merges: usize,
    /// Drop actions.
    pub drops: usize,
    /// Join actions: smooth chains that became one edge.
    pub joins: usize,
    /// Model vertices.
    pub vertices: usize,
    /// Model edges.
    pub edges: usize,
    /// Model faces.
    pub faces: usize,
    /// Hole loops over all faces.
    pub holes: usize,
    /// Embedded edges over all faces.
    pub embedded_edges: usize,
    /// Embedded vertices over all faces.
    pub embedded_vertices: usize,
    /// Faces marked for removal.
    pub removed_faces: usize,
}

/// Everything the healing builder did to one drawing.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct HealReport {
    /// The drawing's source file.
    pub source: String,
    /// Snap tolerance used, drawing units.
    pub tolerance: f64,
    /// Gap tolerance used for free curve ends, drawing units.
    pub gap_tolerance: f64,
    /// How the tolerances were chosen, in words.
    pub tolerance_rule: String,
    /// Size of the smallest curve that survived intake (length, or diameter of a closed
    /// curve), drawing units.
    pub smallest_feature: Option<f64>,
    /// Every action, in the order taken.
    pub actions: Vec<HealAction>,
    /// Things a user should look at: tolerance larger than a feature, geometry that could
    /// not be resolved exactly.
    pub warnings: Vec<String>,
    /// Counts.
    pub counts: HealCounts,
}

impl HealReport {
    /// Records an action; `sources` are sorted and deduplicated.
    pub(crate) fn act(
        &mut self,
        kind: ActionKind,
        cause: Cause,
        at: P2,
        distance: f64,
        mut sources: Vec<String>,
    ) {
        sources.sort();
        sources.dedup();
        self.actions.push(HealAction {
            kind,
            cause,
            at,
            distance,
            sources,
        });
    }

    /// Adds a warning.
    pub(crate) fn warn(&mut self, msg: impl Into<String>) {
        self.warnings.push(msg.into());
    }

    /// Recounts the action kinds from [`HealReport::actions`].
    pub(crate) fn count_actions(&mut self) {
        let c = &mut self.counts;
        c.snaps = 0;
        c.closures = 0;
        c.splits = 0;
        c.merges = 0;
        c.drops = 0;
        c.joins = 0;
        for a in &self.actions {
            match a.kind {
                ActionKind::Snap => c.snaps += 1,
                ActionKind::Closure => c.closures += 1,
                ActionKind::Split => c.splits += 1,
                ActionKind::Merge => c.merges += 1,
                ActionKind::Drop => c.drops += 1,
                ActionKind::Join => c.joins += 1,
            }
        }
    }

    /// The actions of one kind.
    pub fn of_kind(&self, kind: ActionKind) -> impl Iterator<Item = &HealAction> {
        self.actions.iter().filter(move |a| a.kind == kind)
    }

    /// The actions with one cause.
    pub fn with_cause(&self, cause: Cause) -> impl Iterator<Item = &HealAction> {
        self.actions.iter().filter(move |a| a.cause == cause)
    }

    /// One line for a terminal: tolerances, action counts, output counts, warnings.
    pub fn summary(&self) -> String {
        let c = &self.counts;
        let name = std::path::Path::new(&self.source)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.source.clone());
        format!(
            "heal {name}: tol {:.3e} (gap {:.3e}); {} snaps, {} closures, {} splits, {} merges, {} drops, {} joins; \
             {} faces ({} holes, {} removed), {} edges ({} embedded), {} vertices ({} embedded); {} warnings",
            self.tolerance,
            self.gap_tolerance,
            c.snaps,
            c.closures,
            c.splits,
            c.merges,
            c.drops,
            c.joins,
            c.faces,
            c.holes,
            c.removed_faces,
            c.edges,
            c.embedded_edges,
            c.vertices,
            c.embedded_vertices,
            self.warnings.len()
        )
    }

    /// The report as pretty-printed JSON.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string_pretty(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_summary_and_json() {
        let mut r = HealReport {
            source: "/tmp/a/plate.dxf".into(),
            tolerance: 1e-4,
            gap_tolerance: 0.1,
            ..Default::default()
        };
        r.act(
            ActionKind::Snap,
            Cause::Endpoints,
            P2::new(1.0, 2.0),
            3e-5,
            vec!["LINE #2".into(), "LINE #1".into(), "LINE #2".into()],
        );
        r.act(
            ActionKind::Drop,
            Cause::ZeroLength,
            P2::new(0.0, 0.0),
            0.0,
            vec![],
        );
        r.count_actions();
        assert_eq!(r.counts.snaps, 1);
        assert_eq!(r.counts.drops, 1);
        assert_eq!(
            r.actions[0].sources,
            vec!["LINE #1".to_string(), "LINE #2".to_string()]
        );
        let s = r.summary();
        assert!(s.starts_with("heal plate.dxf: tol 1.000e-4"), "{s}");
        assert!(s.contains("1 snaps") && s.contains("1 drops"), "{s}");
        let j = r.to_json().unwrap();
        assert!(
            j.contains("\"kind\": \"snap\"") && j.contains("\"cause\": \"zero_length\""),
            "{j}"
        );
        assert_eq!(r.of_kind(ActionKind::Snap).count(), 1);
        assert_eq!(r.with_cause(Cause::ZeroLength).count(), 1);
    }
}
