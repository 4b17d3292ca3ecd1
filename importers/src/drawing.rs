//! The neutral output of every importer: geometry with its source context.
//!
//! A [`Drawing`] holds exact curves (never discretised here), closed regions where the
//! source has them (B-rep faces, hatches, closed polylines, filled SVG paths), isolated
//! points, and metadata (layer, name, colour, source entity id, units). It knows nothing of
//! meshing; the engine's healing builder turns it into a topological model.

use qdconvert_geom::{Curve, P2};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The length unit of a drawing's coordinates after import.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LengthUnit {
    /// The file states its unit and coordinates were converted to millimetres.
    Millimetre,
    /// The file states no unit; coordinates are kept as they are.
    Unitless,
}

/// Where an entity came from and what it is called there.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// Source entity kind as the file names it (`LINE`, `HATCH`, `path`, `ADVANCED_FACE`).
    pub kind: String,
    /// Source identifier (DXF handle, SVG id, STEP entity number), when the file has one.
    pub source_id: Option<String>,
    /// Layer (DXF/DWG layer, SVG group id, STEP/IGES layer).
    pub layer: Option<String>,
    /// Name (SVG id or class, XCAF name, block name).
    pub name: Option<String>,
    /// Display colour, sRGB.
    pub color: Option<[u8; 3]>,
}

impl Meta {
    /// Metadata with only a kind and a source id.
    pub fn new(kind: impl Into<String>, source_id: Option<String>) -> Meta {
        Meta {
            kind: kind.into(),
            source_id,
            ..Meta::default()
        }
    }
    /// `KIND #id` or `KIND`, for messages.
    pub fn label(&self) -> String {
        match &self.source_id {
            Some(id) => format!("{} #{id}", self.kind),
            None => self.kind.clone(),
        }
    }
}

/// One exact curve of the drawing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entity {
    /// The curve, in drawing coordinates (millimetres when the unit is known).
    pub curve: Curve,
    /// Its source context.
    pub meta: Meta,
}

/// An isolated point (DXF POINT, a vertex of a wire-less STEP file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointEntity {
    /// Position.
    pub at: P2,
    /// Source context.
    pub meta: Meta,
}

/// How a region's loops decide what is inside (SVG `fill-rule`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum FillRule {
    /// A point is inside when a ray from it crosses the loops an odd number of times.
    #[default]
    EvenOdd,
    /// A point is inside when the loops wind around it a non-zero number of times.
    NonZero,
}

/// A closed region stated by the source: a B-rep face, a hatch, a closed polyline, a filled
/// path. Each loop lists indices into [`Drawing::curves`] in boundary order; a curve may run
/// either way along its loop (the builder orients it from its end points). Loops should
/// close, within the drawing's tolerance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Boundary loops, the first usually the outer one (not required).
    pub loops: Vec<Vec<usize>>,
    /// Inside test for the loops.
    pub fill_rule: FillRule,
    /// Source context.
    pub meta: Meta,
}

/// A plane in 3D that a 2D drawing lies in: the 3D point of `(x, y)` is
/// `origin + x u + y v` (STEP/IGES input; exporters can write 3D coordinates back).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plane3 {
    /// Origin of the 2D frame.
    pub origin: [f64; 3],
    /// Unit direction of the 2D x axis.
    pub u: [f64; 3],
    /// Unit direction of the 2D y axis.
    pub v: [f64; 3],
}

impl Plane3 {
    /// The plane z = 0 with the usual axes.
    pub const XY: Plane3 = Plane3 {
        origin: [0.0; 3],
        u: [1.0, 0.0, 0.0],
        v: [0.0, 1.0, 0.0],
    };
    /// The 3D point of 2D coordinates `(x, y)`.
    pub fn to_3d(&self, x: f64, y: f64) -> [f64; 3] {
        [
            self.origin[0] + x * self.u[0] + y * self.v[0],
            self.origin[1] + x * self.u[1] + y * self.v[1],
            self.origin[2] + x * self.u[2] + y * self.v[2],
        ]
    }
}

/// What an importer read, skipped and noticed. Nothing is dropped silently: every skipped
/// entity is counted here by kind, every repair or oddity is a warning.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImportReport {
    /// Entities turned into geometry, by source kind.
    pub read: BTreeMap<String, usize>,
    /// Entities not turned into geometry (annotation, 3D-only, unsupported), by kind.
    pub skipped: BTreeMap<String, usize>,
    /// Human-readable notes: repairs, suspicious content, unit assumptions.
    pub warnings: Vec<String>,
}

impl ImportReport {
    /// Counts one entity of `kind` as read.
    pub fn count_read(&mut self, kind: &str) {
        *self.read.entry(kind.to_string()).or_default() += 1;
    }
    /// Counts one entity of `kind` as skipped.
    pub fn count_skipped(&mut self, kind: &str) {
        *self.skipped.entry(kind.to_string()).or_default() += 1;
    }
    /// Adds a warning.
    pub fn warn(&mut self, msg: impl Into<String>) {
        self.warnings.push(msg.into());
    }
}

/// A file's planar geometry, ready for the healing builder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Drawing {
    /// The file it came from.
    pub source: PathBuf,
    /// Unit of the coordinates.
    pub unit: LengthUnit,
    /// Curves.
    pub curves: Vec<Entity>,
    /// Isolated points.
    pub points: Vec<PointEntity>,
    /// Closed regions stated by the source.
    pub regions: Vec<Region>,
    /// The 3D plane the drawing lies in, for STEP/IGES input.
    pub plane: Option<Plane3>,
    /// The source's own geometric tolerance, when it states one (STEP uncertainty, IGES
    /// resolution), in drawing units.
    pub tolerance: Option<f64>,
    /// What was read and skipped.
    pub report: ImportReport,
}

impl Drawing {
    /// An empty drawing of `source`.
    pub fn new(source: impl Into<PathBuf>, unit: LengthUnit) -> Drawing {
        Drawing {
            source: source.into(),
            unit,
            curves: Vec::new(),
            points: Vec::new(),
            regions: Vec::new(),
            plane: None,
            tolerance: None,
            report: ImportReport::default(),
        }
    }
    /// Adds a curve and returns its index.
    pub fn add_curve(&mut self, curve: Curve, meta: Meta) -> usize {
        self.curves.push(Entity { curve, meta });
        self.curves.len() - 1
    }
    /// Bounding box of all curves and points.
    pub fn bbox(&self) -> qdconvert_geom::BBox {
        let mut b = qdconvert_geom::BBox::EMPTY;
        for e in &self.curves {
            b = b.union(e.curve.bbox());
        }
        for p in &self.points {
            b.add(p.at);
        }
        b
    }
}
