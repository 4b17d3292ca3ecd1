//! acadrust document → [`Drawing`]: model-space walk, INSERT expansion, OCS → WCS, exact
//! curves, hatch and solid regions, and the read/skipped report.
//!
//! Coordinates: ARC, CIRCLE, LWPOLYLINE, 2D POLYLINE, HATCH, SOLID, TRACE and INSERT are
//! stored in their object coordinate system and go through the arbitrary axis algorithm
//! ([`super::ocs`]); LINE, POINT, ELLIPSE, SPLINE and 3D POLYLINE are stored in world
//! coordinates (their normal only orients thickness, which a 2D drawing ignores). Every
//! entity's placement is composed with the chain of INSERTs above it and the unit scale,
//! and it is read only when its plane ends up parallel to the world XY plane (OCS entities)
//! or its points share one Z (world-coordinate entities); otherwise it is 3D and skipped.

use super::ocs::{constant_z, Affine3, PLANAR_TOL, V3};
use super::spline;
use crate::{Drawing, FillRule, ImportError, Meta, PointEntity, Region};
use acadrust::entities::{
    BoundaryEdge, BoundaryPath, EntityCommon, Hatch, HatchStyleType, Insert, LwPolyline,
    Polyline2D, Solid, Spline,
};
use acadrust::{CadDocument, Color, Entity as _, EntityType, Vector3};
use qdconvert_geom::{Affine2, Curve, EllipticArc, P2};
use std::collections::BTreeMap;
use std::f64::consts::TAU;
use std::path::Path;

/// INSERTs nested deeper than this are not expanded (reported as skipped).
pub const MAX_INSERT_DEPTH: usize = 32;
/// Entities visited, counting every copy made by INSERT expansion (a copy of an empty
/// block counts one); beyond this the read fails rather than exhaust time or memory on a
/// block bomb.
pub const MAX_VISITED: usize = 20_000_000;
/// Curves the drawing may receive (every segment of an exploded polyline counts, and
/// every copy INSERT expansion makes); beyond this the read fails.
pub const MAX_CURVES: usize = 10_000_000;

/// Where the document came from; DWG and DXF store hatch arc angles differently once
/// acadrust has read them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Source {
    /// DXF, ASCII or binary.
    Dxf,
    /// DWG.
    Dwg,
}

/// Why an entity was not turned into geometry.
enum Skip {
    /// Text, dimensions and other annotation.
    Annotation,
    /// Lies outside a plane parallel to XY, or is a 3D-only kind.
    ThreeD,
    /// A kind without planar geometry this reader handles (infinite lines, images…).
    Unsupported,
    /// Hidden (DXF group 60).
    Invisible,
    /// Broken data, with the reason.
    Invalid(String),
}

type Step = Result<(), Skip>;

/// The placement and inherited properties of the block being walked.
#[derive(Clone)]
struct Scope {
    /// Block coordinates → world (drawing units, unit scale included).
    xf: Affine3,
    /// Layer given to entities on layer "0" (the INSERT's), inside a block.
    layer: Option<String>,
    /// Colour given to BYBLOCK entities (the INSERT's, resolved).
    color: Option<[u8; 3]>,
    /// The innermost block's name.
    block: Option<String>,
    /// Handles of the INSERTs above, `A/B/` (prefixed to source ids).
    prefix: String,
    /// Names of the blocks being expanded, outermost first (cycle check).
    stack: Vec<String>,
}

/// The converter's state.
pub(crate) struct Converter<'a> {
    doc: &'a CadDocument,
    path: &'a Path,
    source: Source,
    /// The drawing being built.
    pub drawing: Drawing,
    limits: crate::Limits,
    visited: usize,
    /// Entities one copy of each block makes when expanded ([`Converter::expansion`]).
    expansions: BTreeMap<String, usize>,
    /// Distinct Z values of read entities (first few).
    elevations: Vec<f64>,
    /// Entities skipped as 3D and as unsupported, kind → count.
    skipped_3d: BTreeMap<String, usize>,
    skipped_other: BTreeMap<String, usize>,
    invisible: usize,
    /// Per-entity problems (also in the warnings).
    invalid: Vec<String>,
    widths_ignored: usize,
    zero_segments: usize,
}

/// A planar point.
fn p2(v: V3) -> P2 {
    P2::new(v[0], v[1])
}

fn v3(v: &Vector3) -> V3 {
    [v.x, v.y, v.z]
}

/// Normalises a counter-clockwise sweep from `start` to `end` into `(0, 2π]` (equal angles
/// make a full turn, as CAD programs draw them).
fn ccw_sweep(start: f64, end: f64) -> f64 {
    let s = (end - start).rem_euclid(TAU);
    if s == 0.0 || !s.is_finite() {
        TAU
    } else {
        s
    }
}

/// The DXF name of an entity, as ezdxf's `dxftype()` spells it.
pub(crate) fn kind_name(e: &EntityType) -> String {
    match e {
        EntityType::Solid(s) if s.is_trace => "TRACE".into(),
        EntityType::Hatch(h) if h.is_mpolygon => "MPOLYGON".into(),
        EntityType::Dimension(d) => {
            let t = d.entity_type();
            if t.starts_with("DIMENSION_") {
                "DIMENSION".into()
            } else {
                t.into()
            }
        }
        EntityType::Extended(x) => x.class_name().to_string(),
        EntityType::Unknown(u) if !u.dxf_name.is_empty() => u.dxf_name.clone(),
        EntityType::Face3D(_) => "3DFACE".into(),
        EntityType::Solid3D(_) => "3DSOLID".into(),
        other => other.as_entity().entity_type().to_string(),
    }
}

impl<'a> Converter<'a> {
    /// A converter writing into `drawing`.
    pub(crate) fn new(
        doc: &'a CadDocument,
        path: &'a Path,
        source: Source,
        drawing: Drawing,
        limits: crate::Limits,
    ) -> Converter<'a> {
        Converter {
            doc,
            path,
            source,
            drawing,
            limits,
            visited: 0,
            expansions: BTreeMap::new(),
            elevations: Vec::new(),
            skipped_3d: BTreeMap::new(),
            skipped_other: BTreeMap::new(),
            invisible: 0,
            invalid: Vec::new(),
            widths_ignored: 0,
            zero_segments: 0,
        }
    }

    /// Converts the given model-space entities, `scale` millimetres (or 1) per drawing unit.
    pub(crate) fn run(&mut self, entities: &[&EntityType], scale: f64) -> Result<(), ImportError> {
        let top = Scope {
            xf: Affine3::scale(scale),
            layer: None,
            color: None,
            block: None,
            prefix: String::new(),
            stack: Vec::new(),
        };
        for e in entities {
            self.entity(e, &top)?;
        }
        self.summarise();
        Ok(())
    }

    /// Problems found in individual entities, for an error message.
    pub(crate) fn invalid(&self) -> &[String] {
        &self.invalid
    }

    /// Entities skipped as 3D, by kind (`"30 POLYLINE, 1 3DFACE"`), empty when none.
    pub(crate) fn skipped_3d(&self) -> String {
        self.skipped_3d
            .iter()
            .map(|(k, n)| format!("{n} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn summarise(&mut self) {
        let list = |m: &BTreeMap<String, usize>| {
            m.iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if !self.skipped_3d.is_empty() {
            let msg = format!(
                "skipped as 3D (plane not parallel to XY, varying Z, or a 3D-only kind): {}",
                list(&self.skipped_3d)
            );
            self.drawing.report.warn(msg);
        }
        if !self.skipped_other.is_empty() {
            let msg = format!(
                "skipped, no planar geometry read for these kinds: {}",
                list(&self.skipped_other)
            );
            self.drawing.report.warn(msg);
        }
        if self.invisible > 0 {
            let msg = format!("skipped {} invisible entities", self.invisible);
            self.drawing.report.warn(msg);
        }
        if self.widths_ignored > 0 {
            let msg = format!(
                "{} polylines have a width; only their centre lines were read",
                self.widths_ignored
            );
            self.drawing.report.warn(msg);
        }
        if self.zero_segments > 0 {
            let msg = format!(
                "dropped {} zero-length polyline segments",
                self.zero_segments
            );
            self.drawing.report.warn(msg);
        }
        if self.elevations.len() > 1 {
            let lo = self
                .elevations
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min);
            let hi = self
                .elevations
                .iter()
                .cloned()
                .fold(f64::NEG_INFINITY, f64::max);
            let n = if self.elevations.len() >= 16 {
                "16 or more".to_string()
            } else {
                self.elevations.len().to_string()
            };
            let msg = format!("entities lie at {n} different elevations (Z from {lo} to {hi}); all were projected onto the XY plane");
            self.drawing.report.warn(msg);
        }
    }

    fn note_z(&mut self, z: f64) {
        let tol = 1e-9 * z.abs().max(1.0);
        if self.elevations.len() < 16 && !self.elevations.iter().any(|e| (e - z).abs() <= tol) {
            self.elevations.push(z);
        }
    }

    fn rgb(&self, c: &Color, layer: &str, sc: &Scope) -> Option<[u8; 3]> {
        match c {
            Color::ByLayer => self
                .doc
                .layers
                .get(layer)
                .and_then(|l| l.color.rgb())
                .map(|(r, g, b)| [r, g, b]),
            Color::ByBlock => sc.color,
            other => other.rgb().map(|(r, g, b)| [r, g, b]),
        }
    }

    fn meta(&self, kind: &str, c: &EntityCommon, sc: &Scope) -> Meta {
        let own = if c.layer.is_empty() {
            "0"
        } else {
            c.layer.as_str()
        };
        let layer = match (&sc.layer, own) {
            (Some(l), "0") => l.clone(),
            _ => own.to_string(),
        };
        let color = self.rgb(&c.color, &layer, sc);
        let source_id =
            (!c.handle.is_null()).then(|| format!("{}{:X}", sc.prefix, c.handle.value()));
        Meta {
            kind: kind.to_string(),
            source_id,
            layer: Some(layer),
            name: sc.block.clone(),
            color,
        }
    }

    fn entity(&mut self, e: &EntityType, sc: &Scope) -> Result<(), ImportError> {
        if matches!(
            e,
            EntityType::Block(_) | EntityType::BlockEnd(_) | EntityType::Seqend(_)
        ) {
            return Ok(());
        }
        self.visited += 1;
        let max_visited = self.limits.insert_entities;
        if self.visited > max_visited {
            return Err(ImportError::invalid(
                self.path,
                None,
                format!("INSERT expansion makes more than {max_visited} entities; refusing to read further (--limit insert-entities=N raises it)"),
            ));
        }
        let kind = kind_name(e);
        let meta = self.meta(&kind, e.common(), sc);
        let step = if e.common().invisible {
            Err(Skip::Invisible)
        } else {
            self.dispatch(e, sc, &meta)?
        };
        let max_curves = self.limits.curves;
        if self.drawing.curves.len() > max_curves {
            return Err(ImportError::invalid(
                self.path,
                Some(meta.label()),
                format!(
                    "the drawing makes more than {max_curves} curves (exploded polylines and \
                     INSERT copies counted); refusing to read further (--limit curves=N \
                     raises it)"
                ),
            ));
        }
        match step {
            Ok(()) => self.drawing.report.count_read(&kind),
            Err(skip) => {
                self.drawing.report.count_skipped(&kind);
                match skip {
                    Skip::Annotation => {}
                    Skip::Invisible => self.invisible += 1,
                    Skip::ThreeD => *self.skipped_3d.entry(kind.clone()).or_default() += 1,
                    Skip::Unsupported => *self.skipped_other.entry(kind.clone()).or_default() += 1,
                    Skip::Invalid(why) => {
                        let msg = format!("{}: {why}; skipped", meta.label());
                        if self.invalid.len() < 1000 {
                            self.invalid.push(msg.clone());
                            self.drawing.report.warn(msg);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn dispatch(&mut self, e: &EntityType, sc: &Scope, meta: &Meta) -> Result<Step, ImportError> {
        use EntityType as E;
        Ok(match e {
            E::Line(l) => self.line(v3(&l.start), v3(&l.end), sc, meta),
            E::Point(p) => {
                let q = sc.xf.apply(v3(&p.location));
                if !q.iter().all(|v| v.is_finite()) {
                    Err(Skip::Invalid(format!("position {q:?} is not finite")))
                } else {
                    self.note_z(q[2]);
                    self.drawing.points.push(PointEntity {
                        at: p2(q),
                        meta: meta.clone(),
                    });
                    Ok(())
                }
            }
            E::Circle(c) => self.arc(sc, meta, v3(&c.normal), v3(&c.center), c.radius, 0.0, TAU),
            E::Arc(a) => {
                let sweep = ccw_sweep(a.start_angle, a.end_angle);
                self.arc(
                    sc,
                    meta,
                    v3(&a.normal),
                    v3(&a.center),
                    a.radius,
                    a.start_angle,
                    sweep,
                )
            }
            E::Ellipse(el) => self.ellipse(sc, meta, el),
            E::LwPolyline(pl) => self.lwpolyline(sc, meta, pl),
            E::Polyline2D(pl) => self.polyline2d(sc, meta, pl),
            E::Polyline(pl) => {
                let spline_fit = pl.flags.is_spline_fit();
                let pts: Vec<V3> = pl
                    .vertices
                    .iter()
                    .filter(|v| !(spline_fit && v.flags.bits() & 16 != 0))
                    .map(|v| v3(&v.location))
                    .collect();
                self.polyline3d(sc, meta, &pts, pl.flags.is_closed())
            }
            E::Polyline3D(pl) => {
                let pts: Vec<V3> = pl
                    .vertices
                    .iter()
                    .filter(|v| !(pl.flags.spline_fit && v.flags & 16 != 0))
                    .map(|v| v3(&v.position))
                    .collect();
                self.polyline3d(sc, meta, &pts, pl.flags.closed)
            }
            E::Spline(s) => self.spline(sc, meta, s),
            E::Hatch(h) => self.hatch(sc, meta, h),
            E::Solid(s) => self.solid(sc, meta, s),
            E::Insert(ins) => return self.insert(sc, ins),
            E::Text(_)
            | E::MText(_)
            | E::Dimension(_)
            | E::Leader(_)
            | E::MultiLeader(_)
            | E::Tolerance(_)
            | E::AttributeDefinition(_)
            | E::AttributeEntity(_)
            | E::Shape(_)
            | E::Table(_)
            | E::Viewport(_) => Err(Skip::Annotation),
            E::Face3D(_)
            | E::Mesh(_)
            | E::Solid3D(_)
            | E::Body(_)
            | E::Surface(_)
            | E::PolyfaceMesh(_)
            | E::PolygonMesh(_)
            | E::Helix(_)
            | E::Light(_) => Err(Skip::ThreeD),
            _ => Err(Skip::Unsupported),
        })
    }

    /// Validates and adds a curve, returning its index.
    fn push(&mut self, curve: Curve, meta: &Meta) -> Result<usize, Skip> {
        curve.validate().map_err(|e| Skip::Invalid(e.to_string()))?;
        Ok(self.drawing.add_curve(curve, meta.clone()))
    }

    /// The 2D map of an OCS entity's plane, or why it has none.
    fn plane(&self, sc: &Scope, normal: V3, elevation: f64) -> Result<(Affine2, f64), Skip> {
        let ocs = Affine3::ocs(normal).ok_or_else(|| {
            Skip::Invalid(format!("extrusion normal {normal:?} is not a direction"))
        })?;
        if !elevation.is_finite() {
            return Err(Skip::Invalid(format!(
                "elevation {elevation} is not finite"
            )));
        }
        sc.xf.after(&ocs).plane_map(elevation).ok_or(Skip::ThreeD)
    }

    fn line(&mut self, a: V3, b: V3, sc: &Scope, meta: &Meta) -> Step {
        let (a, b) = (sc.xf.apply(a), sc.xf.apply(b));
        if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
            return Err(Skip::Invalid(format!(
                "end point {a:?} or {b:?} is not finite"
            )));
        }
        let z = constant_z(&[a, b]).ok_or(Skip::ThreeD)?;
        if p2(a) == p2(b) {
            return Err(Skip::Invalid("start and end point coincide".into()));
        }
        self.push(Curve::line(p2(a), p2(b)), meta)?;
        self.note_z(z);
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn arc(
        &mut self,
        sc: &Scope,
        meta: &Meta,
        normal: V3,
        center: V3,
        radius: f64,
        start: f64,
        sweep: f64,
    ) -> Step {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(Skip::Invalid(format!("radius {radius} is not positive")));
        }
        if !(start.is_finite() && center.iter().all(|v| v.is_finite())) {
            return Err(Skip::Invalid("centre or angle is not finite".into()));
        }
        let (m, z) = self.plane(sc, normal, center[2])?;
        let c = Curve::arc(P2::new(center[0], center[1]), radius, start, sweep).transform(&m);
        self.push(c, meta)?;
        self.note_z(z);
        Ok(())
    }

    fn ellipse(&mut self, sc: &Scope, meta: &Meta, el: &acadrust::Ellipse) -> Step {
        let ratio = el.minor_axis_ratio;
        if !(ratio > 0.0 && ratio.is_finite()) {
            return Err(Skip::Invalid(format!("axis ratio {ratio} is not positive")));
        }
        let n = v3(&el.normal);
        let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if !(nn > 0.0 && nn.is_finite()) {
            return Err(Skip::Invalid(format!(
                "extrusion normal {n:?} is not a direction"
            )));
        }
        let n = [n[0] / nn, n[1] / nn, n[2] / nn];
        let u = v3(&el.major_axis);
        let v = [
            (n[1] * u[2] - n[2] * u[1]) * ratio,
            (n[2] * u[0] - n[0] * u[2]) * ratio,
            (n[0] * u[1] - n[1] * u[0]) * ratio,
        ];
        let c = sc.xf.apply(v3(&el.center));
        let (u, v) = (sc.xf.apply_vec(u), sc.xf.apply_vec(v));
        let len = |a: V3| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if !(len(u) > 0.0 && len(v) > 0.0) {
            return Err(Skip::Invalid("major axis has zero length".into()));
        }
        if u[2].abs() > PLANAR_TOL * len(u) || v[2].abs() > PLANAR_TOL * len(v) {
            return Err(Skip::ThreeD);
        }
        let (s, e) = (el.start_parameter, el.end_parameter);
        if !(s.is_finite() && e.is_finite()) {
            return Err(Skip::Invalid("start or end parameter is not finite".into()));
        }
        let curve = Curve::Elliptic(EllipticArc {
            center: p2(c),
            u: p2(u),
            v: p2(v),
            start: s,
            sweep: ccw_sweep(s, e),
        });
        self.push(curve, meta)?;
        self.note_z(c[2]);
        Ok(())
    }

    /// Adds the segments of a bulged polyline (in plane coordinates, mapped by `m`).
    fn bulge_path(&mut self, m: &Affine2, pts: &[(P2, f64)], closed: bool, meta: &Meta) -> Step {
        let mut dropped = 0;
        let curves = bulge_segments(pts, closed, &mut dropped);
        if curves.is_empty() {
            return Err(Skip::Invalid(format!(
                "{} vertices make no segment of non-zero length",
                pts.len()
            )));
        }
        let curves: Vec<Curve> = curves.iter().map(|c| c.transform(m)).collect();
        for c in &curves {
            c.validate().map_err(|e| Skip::Invalid(e.to_string()))?;
        }
        self.zero_segments += dropped;
        for c in curves {
            self.drawing.add_curve(c, meta.clone());
        }
        Ok(())
    }

    fn lwpolyline(&mut self, sc: &Scope, meta: &Meta, pl: &LwPolyline) -> Step {
        let (m, z) = self.plane(sc, v3(&pl.normal), pl.elevation)?;
        let pts: Vec<(P2, f64)> = pl
            .vertices
            .iter()
            .map(|v| (P2::new(v.location.x, v.location.y), v.bulge))
            .collect();
        let w = pl.constant_width;
        let tapered = pl.vertices.iter().any(|v| {
            (v.start_width != 0.0 && v.start_width != w) || (v.end_width != 0.0 && v.end_width != w)
        });
        if w > 0.0 && w.is_finite() && !tapered {
            let mut dropped = 0;
            if let Some(loops) = wide_loops(&pts, pl.is_closed, w, &mut dropped) {
                self.zero_segments += dropped;
                return self.wide_region(&m, loops, meta, z);
            }
        }
        self.bulge_path(&m, &pts, pl.is_closed, meta)?;
        if w != 0.0 || tapered {
            self.widths_ignored += 1;
        }
        self.note_z(z);
        Ok(())
    }

    /// Adds the area a wide polyline paints (loops in plane coordinates, mapped by `m`) as
    /// a non-zero region; the loops overlap at joins and healing unites them.
    fn wide_region(&mut self, m: &Affine2, loops: Vec<Vec<Curve>>, meta: &Meta, z: f64) -> Step {
        let mut ids = Vec::with_capacity(loops.len());
        for lp in loops {
            let mut one = Vec::with_capacity(lp.len());
            for c in lp {
                one.push(self.push(c.transform(m), meta)?);
            }
            ids.push(one);
        }
        self.drawing.regions.push(Region {
            loops: ids,
            fill_rule: FillRule::NonZero,
            meta: meta.clone(),
        });
        self.note_z(z);
        Ok(())
    }

    fn polyline2d(&mut self, sc: &Scope, meta: &Meta, pl: &Polyline2D) -> Step {
        let bits = pl.flags.bits();
        if bits & (16 | 64) != 0 {
            return Err(Skip::ThreeD);
        }
        let spline_fit = pl.flags.is_spline_fit();
        let verts: Vec<_> = pl
            .vertices
            .iter()
            .filter(|v| !(spline_fit && v.flags.bits() & 16 != 0))
            .collect();
        if pl.flags.is_3d() {
            let pts: Vec<V3> = verts.iter().map(|v| v3(&v.location)).collect();
            return self.polyline3d(sc, meta, &pts, pl.is_closed());
        }
        let (m, z) = self.plane(sc, v3(&pl.normal), pl.elevation)?;
        let pts: Vec<(P2, f64)> = verts
            .iter()
            .map(|v| (P2::new(v.location.x, v.location.y), v.bulge))
            .collect();
        self.bulge_path(&m, &pts, pl.is_closed(), meta)?;
        if pl.start_width != 0.0
            || pl.end_width != 0.0
            || verts
                .iter()
                .any(|v| v.start_width != 0.0 || v.end_width != 0.0)
        {
            self.widths_ignored += 1;
        }
        self.note_z(z);
        Ok(())
    }

    fn polyline3d(&mut self, sc: &Scope, meta: &Meta, pts: &[V3], closed: bool) -> Step {
        let w: Vec<V3> = pts.iter().map(|&p| sc.xf.apply(p)).collect();
        if !w.iter().flatten().all(|v| v.is_finite()) {
            return Err(Skip::Invalid("a vertex is not finite".into()));
        }
        let z = constant_z(&w).ok_or(Skip::ThreeD)?;
        let flat: Vec<(P2, f64)> = w.iter().map(|&p| (p2(p), 0.0)).collect();
        self.bulge_path(&Affine2::IDENTITY, &flat, closed, meta)?;
        self.note_z(z);
        Ok(())
    }

    fn spline(&mut self, sc: &Scope, meta: &Meta, s: &Spline) -> Step {
        let (nurbs, z) = if !s.control_points.is_empty() {
            let w: Vec<V3> = s
                .control_points
                .iter()
                .map(|p| sc.xf.apply(v3(p)))
                .collect();
            if !w.iter().flatten().all(|v| v.is_finite()) {
                return Err(Skip::Invalid("a control point is not finite".into()));
            }
            let z = constant_z(&w).ok_or(Skip::ThreeD)?;
            let ctrl: Vec<P2> = w.iter().map(|&p| p2(p)).collect();
            (
                spline::from_control_points(
                    s.degree,
                    &s.knots,
                    &ctrl,
                    &s.weights,
                    s.flags.periodic,
                )
                .map_err(Skip::Invalid)?,
                z,
            )
        } else if !s.fit_points.is_empty() {
            // Interpolate in the spline's own coordinates, then place the control points.
            let own: Vec<V3> = s.fit_points.iter().map(v3).collect();
            let z0 = constant_z(&own).ok_or(Skip::ThreeD)?;
            let fit: Vec<P2> = own.iter().map(|&p| p2(p)).collect();
            let t = (v3(&s.begin_tangent), v3(&s.end_tangent));
            let flat = |v: V3| v[2].abs() <= PLANAR_TOL * (v[0].hypot(v[1]));
            let given = |v: V3| v.iter().any(|c| *c != 0.0);
            let mut tangents = (None, None);
            for (v, slot) in [(t.0, &mut tangents.0), (t.1, &mut tangents.1)] {
                if given(v) {
                    if !flat(v) {
                        return Err(Skip::ThreeD);
                    }
                    *slot = Some(p2(v));
                }
            }
            let local =
                spline::from_fit_points(&fit, tangents, s.flags.closed).map_err(Skip::Invalid)?;
            let w: Vec<V3> = local
                .ctrl
                .iter()
                .map(|c| sc.xf.apply([c.x, c.y, z0]))
                .collect();
            let z = constant_z(&w).ok_or(Skip::ThreeD)?;
            (
                qdconvert_geom::Nurbs {
                    ctrl: w.iter().map(|&p| p2(p)).collect(),
                    ..local
                },
                z,
            )
        } else {
            return Err(Skip::Invalid("no control points and no fit points".into()));
        };
        self.push(Curve::Nurbs(nurbs), meta)?;
        self.note_z(z);
        Ok(())
    }

    fn solid(&mut self, sc: &Scope, meta: &Meta, s: &Solid) -> Step {
        let c = [
            v3(&s.first_corner),
            v3(&s.second_corner),
            v3(&s.third_corner),
            v3(&s.fourth_corner),
        ];
        if !c.iter().flatten().all(|v| v.is_finite()) {
            return Err(Skip::Invalid("a corner is not finite".into()));
        }
        let elev = constant_z(&c).ok_or(Skip::ThreeD)?;
        let (m, z) = self.plane(sc, v3(&s.normal), elev)?;
        // Corner order of a SOLID outline: 1, 2, 4, 3.
        let mut ring: Vec<P2> = Vec::with_capacity(4);
        for i in [0, 1, 3, 2] {
            let p = p2(c[i]);
            if ring.last() != Some(&p) {
                ring.push(p);
            }
        }
        while ring.len() > 1 && ring.first() == ring.last() {
            ring.pop();
        }
        let area2: f64 = (0..ring.len())
            .map(|i| ring[i].cross(ring[(i + 1) % ring.len()]))
            .sum();
        if ring.len() < 3 || area2 == 0.0 {
            return Err(Skip::Invalid("corners enclose no area".into()));
        }
        let mut lp = Vec::with_capacity(ring.len());
        for i in 0..ring.len() {
            let seg = Curve::line(m.apply(ring[i]), m.apply(ring[(i + 1) % ring.len()]));
            lp.push(self.push(seg, meta)?);
        }
        self.drawing.regions.push(Region {
            loops: vec![lp],
            fill_rule: FillRule::EvenOdd,
            meta: meta.clone(),
        });
        self.note_z(z);
        Ok(())
    }

    fn hatch(&mut self, sc: &Scope, meta: &Meta, h: &Hatch) -> Step {
        let (m, z) = self.plane(sc, v3(&h.normal), h.elevation)?;
        // Build every path first so that a broken edge leaves no partial curves behind.
        let mut paths: Vec<Vec<Curve>> = Vec::with_capacity(h.paths.len());
        for (i, path) in h.paths.iter().enumerate() {
            let curves = hatch_path(path, self.source, &mut self.zero_segments)
                .map_err(|e| Skip::Invalid(format!("boundary path {i}: {e}")))?;
            for c in &curves {
                c.validate()
                    .map_err(|e| Skip::Invalid(format!("boundary path {i}: {e}")))?;
            }
            if curves.is_empty() {
                self.drawing.report.warn(format!(
                    "{}: boundary path {i} has no edges; ignored",
                    meta.label()
                ));
                continue;
            }
            paths.push(curves.iter().map(|c| c.transform(&m)).collect());
        }
        if paths.is_empty() {
            return Err(Skip::Invalid("no boundary path with edges".into()));
        }
        let mut loops = Vec::with_capacity(paths.len());
        for (i, curves) in paths.into_iter().enumerate() {
            if let Some(gap) = loop_gap(&curves) {
                let ext = curves
                    .iter()
                    .fold(qdconvert_geom::BBox::EMPTY, |b, c| b.union(c.bbox()))
                    .diagonal();
                if gap > 1e-6 * ext {
                    self.drawing.report.warn(format!(
                        "{}: boundary path {i} does not close (largest gap {gap:.3e})",
                        meta.label()
                    ));
                }
            }
            let mut ids = Vec::with_capacity(curves.len());
            for c in curves {
                ids.push(self.push(c, meta)?);
            }
            loops.push(ids);
        }
        if h.style != HatchStyleType::Normal && loops.len() > 1 {
            let msg = format!(
                "{}: hatch style {:?} fills only part of the nested loops; all {} loops were kept with the even-odd rule",
                meta.label(),
                h.style,
                loops.len()
            );
            self.drawing.report.warn(msg);
        }
        self.drawing.regions.push(Region {
            loops,
            fill_rule: FillRule::EvenOdd,
            meta: meta.clone(),
        });
        self.note_z(z);
        Ok(())
    }

    /// Entities one copy of block `name` makes when fully expanded (its members, and for
    /// each member INSERT its copies times its block's expansion plus one), memoised by
    /// block; saturating, cycles and nesting past [`MAX_INSERT_DEPTH`] count nothing more
    /// (they are skipped when expanded).
    fn expansion(&mut self, name: &str, depth: usize) -> usize {
        if let Some(&n) = self.expansions.get(name) {
            return n;
        }
        if depth >= MAX_INSERT_DEPTH {
            return 0;
        }
        // provisional value: a block reached again while being counted contains itself
        self.expansions.insert(name.to_string(), 0);
        let Some(br) = self.doc.block_records.get(name) else {
            return 0;
        };
        let members: Vec<(usize, Option<String>)> = br
            .entity_handles
            .iter()
            .filter_map(|h| self.doc.get_entity(*h))
            .map(|e| match e {
                EntityType::Insert(i) => (
                    (i.row_count.max(1) as usize).saturating_mul(i.column_count.max(1) as usize),
                    Some(i.block_name.clone()),
                ),
                _ => (1, None),
            })
            .collect();
        let mut n = 0usize;
        for (copies, child) in members {
            let per = match child {
                Some(c) => self.expansion(&c, depth + 1).saturating_add(1),
                None => 1,
            };
            n = n.saturating_add(copies.saturating_mul(per));
        }
        self.expansions.insert(name.to_string(), n);
        n
    }

    fn insert(&mut self, sc: &Scope, ins: &Insert) -> Result<Step, ImportError> {
        let name = &ins.block_name;
        let (rows, cols) = (
            ins.row_count.max(1) as usize,
            ins.column_count.max(1) as usize,
        );
        // the whole expansion, nested INSERTs and copies of empty blocks counted, refused
        // before one copy is made
        let whole = rows
            .saturating_mul(cols)
            .saturating_mul(self.expansion(name, sc.stack.len()).saturating_add(1));
        let max_visited = self.limits.insert_entities;
        if self.visited.saturating_add(whole) > max_visited {
            return Err(ImportError::invalid(
                self.path,
                Some(format!("INSERT #{:X}", ins.common.handle.value())),
                format!("block '{name}' expands into {whole} entities with its nested INSERTs, which exceed the limit of {max_visited} entities (--limit insert-entities=N raises it)"),
            ));
        }
        let Some(br) = self.doc.block_records.get(name) else {
            return Ok(Err(Skip::Invalid(format!("block '{name}' is not defined"))));
        };
        if br.flags.is_xref
            || br.flags.is_xref_overlay
            || br.flags.is_external
            || !br.xref_path.is_empty()
        {
            self.drawing.report.warn(format!(
                "INSERT of block '{name}': external reference '{}' is not loaded",
                br.xref_path
            ));
            return Ok(Err(Skip::Unsupported));
        }
        if sc.stack.iter().any(|b| b.eq_ignore_ascii_case(name)) {
            return Ok(Err(Skip::Invalid(format!(
                "block '{name}' contains itself ({} → {name})",
                sc.stack.join(" → ")
            ))));
        }
        if sc.stack.len() >= MAX_INSERT_DEPTH {
            return Ok(Err(Skip::Invalid(format!(
                "blocks nested deeper than {MAX_INSERT_DEPTH} levels"
            ))));
        }
        let (sx, sy, sz) = (ins.x_scale(), ins.y_scale(), ins.z_scale());
        if ![
            sx,
            sy,
            sz,
            ins.rotation,
            ins.column_spacing,
            ins.row_spacing,
        ]
        .iter()
        .all(|v| v.is_finite())
        {
            return Ok(Err(Skip::Invalid(
                "scale, rotation or spacing is not finite".into(),
            )));
        }
        if sx.abs() < 1e-12 || sy.abs() < 1e-12 {
            return Ok(Err(Skip::Invalid(format!(
                "scale ({sx}, {sy}) collapses the block"
            ))));
        }
        let Some(ocs) = Affine3::ocs(v3(&ins.normal)) else {
            return Ok(Err(Skip::Invalid(format!(
                "extrusion normal {:?} is not a direction",
                ins.normal
            ))));
        };
        let base = self
            .doc
            .get_entity(br.block_entity_handle)
            .and_then(|e| match e {
                EntityType::Block(b) => Some(v3(&b.base_point)),
                _ => None,
            })
            .unwrap_or(v3(&br.base_point));
        let members: Vec<&EntityType> = br
            .entity_handles
            .iter()
            .filter_map(|h| self.doc.get_entity(*h))
            .collect();
        // The INSERT's own layer and colour, inherited by layer-0 and BYBLOCK members.
        let own_meta = self.meta("INSERT", &ins.common, sc);
        let mut stack = sc.stack.clone();
        stack.push(name.clone());
        let prefix = format!("{}{:X}/", sc.prefix, ins.common.handle.value());
        let (sin, cos) = ins.rotation.sin_cos();
        for r in 0..rows {
            for c in 0..cols {
                let (dx, dy) = (c as f64 * ins.column_spacing, r as f64 * ins.row_spacing);
                let at = v3(&ins.insert_point);
                let at = [
                    at[0] + dx * cos - dy * sin,
                    at[1] + dx * sin + dy * cos,
                    at[2],
                ];
                let local = Affine3::translate(at)
                    .after(&Affine3::rotate_z(ins.rotation))
                    .after(&Affine3::scale3(sx, sy, sz))
                    .after(&Affine3::translate([-base[0], -base[1], -base[2]]));
                let child = Scope {
                    xf: sc.xf.after(&ocs).after(&local),
                    layer: own_meta.layer.clone(),
                    color: own_meta.color,
                    block: Some(name.clone()),
                    prefix: prefix.clone(),
                    stack: stack.clone(),
                };
                self.visited += 1;
                for e in &members {
                    self.entity(e, &child)?;
                }
            }
        }
        for _ in &ins.attributes {
            self.drawing.report.count_skipped("ATTRIB");
        }
        Ok(Ok(()))
    }
}

/// Lines and exact arcs of a polyline with bulges; zero-length segments are dropped (and
/// counted in `dropped`).
fn bulge_segments(pts: &[(P2, f64)], closed: bool, dropped: &mut usize) -> Vec<Curve> {
    let n = pts.len();
    let segs = if closed { n } else { n.saturating_sub(1) };
    let mut out = Vec::with_capacity(segs);
    for i in 0..segs {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        if a.0 == b.0 {
            // A closing segment of a polyline whose last vertex repeats its first is no
            // segment at all; other zero-length ones are reported.
            if !(closed && i + 1 == n) {
                *dropped += 1;
            }
            continue;
        }
        out.push(bulge_segment(a.0, b.0, a.1));
    }
    out
}

/// The area a polyline of constant width `w` paints, as AutoCAD draws it: each segment a
/// band of width `w` with square (butt) ends — a rectangle for a straight segment, an
/// annular sector between radii `R ± w/2` for an arc — and at each vertex where two
/// segments meet (and at the closing vertex of a closed polyline) the wedge between their
/// outer sides, mitered up to twice the width from the vertex and bevelled beyond. An arc
/// exactly as wide as its diameter is a sector (two such halves are AutoCAD's filled
/// DONUT, how PCB exports write round pads). Exact lines and arcs; the loops overlap and are
/// meant for the non-zero rule. `None` where an arc is tighter than half the width (its
/// inner side would turn inside out) or no segment has length. Every loop runs
/// counter-clockwise, so that overlaps add up under the non-zero rule. Zero-length segments
/// are left out and counted in `dropped`, as [`bulge_segments`] does.
pub(crate) fn wide_loops(
    pts: &[(P2, f64)],
    closed: bool,
    w: f64,
    dropped: &mut usize,
) -> Option<Vec<Vec<Curve>>> {
    let segs = bulge_segments(pts, closed, dropped);
    if segs.is_empty() {
        return None;
    }
    let h = 0.5 * w;
    let mut loops = Vec::with_capacity(2 * segs.len());
    // each segment's band, and the unit tangent at its start and end
    let mut ends: Vec<(P2, P2, P2, P2)> = Vec::with_capacity(segs.len());
    for c in &segs {
        match c {
            Curve::Line(l) => {
                let d = l.b - l.a;
                let t = d * (1.0 / d.norm());
                let n = t.perp() * h;
                let q = [l.a - n, l.b - n, l.b + n, l.a + n];
                loops.push((0..4).map(|i| Curve::line(q[i], q[(i + 1) % 4])).collect());
                ends.push((l.a, t, l.b, t));
            }
            Curve::Arc(a) => {
                // a donut's width and vertices are rounded apart when written: an inner
                // radius within 1 % of the half width either way is none
                let inner_r = a.radius - h;
                if inner_r.is_nan() || inner_r < -0.01 * h {
                    return None;
                }
                let (s, e) = (c.start(), c.end());
                // every loop counter-clockwise, so that overlapping loops of one polyline add
                // up under the non-zero rule instead of cancelling
                let (a0, sw) = if a.sweep < 0.0 {
                    (a.start + a.sweep, -a.sweep)
                } else {
                    (a.start, a.sweep)
                };
                let outer = Curve::arc(a.center, a.radius + h, a0, sw);
                if inner_r <= 0.01 * h {
                    // as wide as its diameter (AutoCAD's DONUT with no hole): a sector
                    let (o0, o1) = (outer.start(), outer.end());
                    loops.push(vec![
                        Curve::line(a.center, o0),
                        outer,
                        Curve::line(o1, a.center),
                    ]);
                } else {
                    let inner = Curve::arc(a.center, inner_r, a0 + sw, -sw);
                    let (o0, o1, i0, i1) = (outer.start(), outer.end(), inner.start(), inner.end());
                    loops.push(vec![Curve::line(i1, o0), outer, Curve::line(o1, i0), inner]);
                }
                let tan = |t: f64| {
                    let d = c.deriv(t);
                    d * (1.0 / d.norm())
                };
                ends.push((s, tan(0.0), e, tan(1.0)));
            }
            _ => return None,
        }
    }
    let n = ends.len();
    let joins = if closed { n } else { n.saturating_sub(1) };
    for i in 0..joins {
        let (_, _, p, t1) = ends[i];
        let (q, t2, _, _) = ends[(i + 1) % n];
        if p.dist(q) > 1e-12 * (1.0 + p.norm()) {
            continue;
        }
        let turn = t1.cross(t2);
        if turn.abs() < 1e-12 {
            continue;
        }
        // the outer side is right of a left turn
        let side = if turn > 0.0 { -1.0 } else { 1.0 };
        let (a, b) = (p + t1.perp() * (side * h), p + t2.perp() * (side * h));
        // the miter point: where the two outer sides' lines meet
        let cos = t1.dot(t2).clamp(-1.0, 1.0);
        let half = (0.5 * (1.0 + cos)).sqrt(); // cos of half the turn
        let mut ring = vec![p, a];
        if half > 0.25 {
            let bis = (a - p) + (b - p);
            let len = bis.norm();
            if len > 0.0 {
                ring.push(p + bis * (h / half / len));
            }
        }
        ring.push(b);
        let area2: f64 = (0..ring.len())
            .map(|k| ring[k].cross(ring[(k + 1) % ring.len()]))
            .sum();
        if area2 < 0.0 {
            ring.reverse();
        }
        loops.push(
            (0..ring.len())
                .map(|k| Curve::line(ring[k], ring[(k + 1) % ring.len()]))
                .collect(),
        );
    }
    Some(loops)
}

/// The segment from `a` to `b` with bulge `bulge` (tan of a quarter of the included angle,
/// positive counter-clockwise): a line for a zero bulge, else the exact arc.
pub(crate) fn bulge_segment(a: P2, b: P2, bulge: f64) -> Curve {
    if bulge == 0.0 || !bulge.is_finite() || bulge.abs() < 1e-12 {
        return Curve::line(a, b);
    }
    let d = b - a;
    let center = a.mid(b) + d.perp() * ((1.0 - bulge * bulge) / (4.0 * bulge));
    let radius = d.norm() * (1.0 + bulge * bulge) / (4.0 * bulge.abs());
    let r0 = a - center;
    let start = r0.y.atan2(r0.x);
    let sweep = 4.0 * bulge.atan();
    Curve::arc(center, radius, start, sweep)
}

/// The curves of one hatch boundary path, in the hatch's plane coordinates.
fn hatch_path(
    path: &BoundaryPath,
    source: Source,
    dropped: &mut usize,
) -> Result<Vec<Curve>, String> {
    // Each edge with its readings: one, or for the clockwise arcs of a DWG two (see below),
    // the first preferred.
    let mut out: Vec<Vec<Curve>> = Vec::new();
    for edge in &path.edges {
        match edge {
            BoundaryEdge::Polyline(pl) => {
                let pts: Vec<(P2, f64)> = pl
                    .vertices
                    .iter()
                    .map(|v| (P2::new(v.x, v.y), v.z))
                    .collect();
                // A boundary is a loop: close it whatever its flag says.
                let closed = pl.is_closed || pts.first().map(|p| p.0) != pts.last().map(|p| p.0);
                out.extend(
                    bulge_segments(&pts, closed, dropped)
                        .into_iter()
                        .map(|c| vec![c]),
                );
            }
            BoundaryEdge::Line(l) => {
                let (a, b) = (P2::new(l.start.x, l.start.y), P2::new(l.end.x, l.end.y));
                if a == b {
                    *dropped += 1;
                } else {
                    out.push(vec![Curve::line(a, b)]);
                }
            }
            BoundaryEdge::CircularArc(a) => {
                // A clockwise edge stores 360° minus each angle. acadrust undoes that for
                // DXF and passes DWG values through. LibreDWG writes DWG values to DXF
                // unchanged (DWG holds the stored values), acadrust's DWG writer writes the
                // true angles; no corpus DWG has a hatch. So a clockwise DWG arc has two
                // readings, and the one that joins its neighbours wins.
                let center = P2::new(a.center.x, a.center.y);
                let arc = |s: f64, e: f64| {
                    let sweep = if a.counter_clockwise {
                        ccw_sweep(s, e)
                    } else {
                        -ccw_sweep(e, s)
                    };
                    Curve::arc(center, a.radius, s, sweep)
                };
                let (s, e) = (a.start_angle, a.end_angle);
                if !a.counter_clockwise && source == Source::Dwg {
                    out.push(vec![arc(TAU - s, TAU - e), arc(s, e)]);
                } else {
                    out.push(vec![arc(s, e)]);
                }
            }
            BoundaryEdge::EllipticArc(el) => {
                let u = P2::new(el.major_axis_endpoint.x, el.major_axis_endpoint.y);
                let v = u.perp() * el.minor_axis_ratio;
                let center = P2::new(el.center.x, el.center.y);
                let ell = |s: f64, e: f64| {
                    let sweep = if el.counter_clockwise {
                        ccw_sweep(s, e)
                    } else {
                        -ccw_sweep(e, s)
                    };
                    Curve::Elliptic(EllipticArc {
                        center,
                        u,
                        v,
                        start: s,
                        sweep,
                    })
                };
                let (s, e) = (el.start_angle, el.end_angle);
                if el.counter_clockwise {
                    out.push(vec![ell(s, e)]);
                } else if source == Source::Dwg {
                    // Clockwise: the stored (mirrored) parameters, as in DXF, or true ones.
                    out.push(vec![ell(-s, -e), ell(s, e)]);
                } else {
                    out.push(vec![ell(-s, -e)]);
                }
            }
            BoundaryEdge::Spline(sp) => {
                let nurbs = if !sp.control_points.is_empty() {
                    let ctrl: Vec<P2> = sp
                        .control_points
                        .iter()
                        .map(|c| P2::new(c.x, c.y))
                        .collect();
                    let weights: Vec<f64> = if sp.rational {
                        sp.control_points.iter().map(|c| c.z).collect()
                    } else {
                        Vec::new()
                    };
                    spline::from_control_points(sp.degree, &sp.knots, &ctrl, &weights, sp.periodic)?
                } else {
                    let fit: Vec<P2> = sp.fit_points.iter().map(|f| P2::new(f.x, f.y)).collect();
                    let (t0, t1) = (
                        P2::new(sp.start_tangent.x, sp.start_tangent.y),
                        P2::new(sp.end_tangent.x, sp.end_tangent.y),
                    );
                    let given = |t: P2| (t.norm() > 0.0).then_some(t);
                    spline::from_fit_points(&fit, (given(t0), given(t1)), false)?
                };
                out.push(vec![Curve::Nurbs(nurbs)]);
            }
        }
    }
    Ok(choose_readings(out))
}

/// Picks one reading per edge: the first, unless another joins the neighbouring edges (at
/// least) ten times better.
fn choose_readings(edges: Vec<Vec<Curve>>) -> Vec<Curve> {
    let n = edges.len();
    let end_gap = |a: &Curve, b: &Curve| {
        let (a0, a1, b0, b1) = (a.start(), a.end(), b.start(), b.end());
        a1.dist(b0)
            .min(a1.dist(b1))
            .min(a0.dist(b0))
            .min(a0.dist(b1))
    };
    let mut picked: Vec<usize> = vec![0; n];
    for i in 0..n {
        if edges[i].len() < 2 {
            continue;
        }
        let (prev, next) = (
            &edges[(i + n - 1) % n][picked[(i + n - 1) % n]],
            &edges[(i + 1) % n][0],
        );
        let cost = |c: &Curve| end_gap(prev, c) + end_gap(c, next);
        let first = cost(&edges[i][0]);
        if let Some((k, best)) = edges[i]
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, c)| (k, cost(c)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        {
            if best * 10.0 < first {
                picked[i] = k;
            }
        }
    }
    edges
        .into_iter()
        .zip(picked)
        .map(|(mut options, k)| options.swap_remove(k))
        .collect()
}

/// The largest distance between the end of one curve and the start of the next around a
/// loop (either orientation of each curve accepted); `None` for an empty loop.
fn loop_gap(curves: &[Curve]) -> Option<f64> {
    let n = curves.len();
    if n == 0 {
        return None;
    }
    let ends: Vec<(P2, P2)> = curves.iter().map(|c| (c.start(), c.end())).collect();
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let (a0, a1) = ends[i];
        let (b0, b1) = ends[(i + 1) % n];
        let d = a1
            .dist(b0)
            .min(a1.dist(b1))
            .min(a0.dist(b0))
            .min(a0.dist(b1));
        worst = worst.max(d);
    }
    Some(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bulge_arcs_are_exact() {
        // A half circle counter-clockwise from (1, 0) to (-1, 0): bulge 1.
        let c = bulge_segment(P2::new(1.0, 0.0), P2::new(-1.0, 0.0), 1.0);
        match c {
            Curve::Arc(a) => {
                assert!(a.center.dist(P2::new(0.0, 0.0)) < 1e-15);
                assert!((a.radius - 1.0).abs() < 1e-15);
                assert!((a.sweep - std::f64::consts::PI).abs() < 1e-15);
            }
            other => panic!("{other:?}"),
        }
        // Passing through (0, 1) means the arc bulges to the left of the chord.
        let mid = c.eval(0.5);
        assert!(mid.dist(P2::new(0.0, 1.0)) < 1e-12);
        // A negative bulge runs clockwise; its ends are the vertices.
        let cw = bulge_segment(P2::new(0.0, 0.0), P2::new(2.0, 0.0), -0.5);
        assert!(
            cw.start().dist(P2::new(0.0, 0.0)) < 1e-12 && cw.end().dist(P2::new(2.0, 0.0)) < 1e-12
        );
        assert!(
            cw.eval(0.5).y > 0.0,
            "clockwise from left to right bulges up"
        );
    }

    #[test]
    fn closed_polylines_and_zero_segments() {
        let pts = [
            (P2::new(0.0, 0.0), 0.0),
            (P2::new(1.0, 0.0), 0.0),
            (P2::new(1.0, 0.0), 0.0),
            (P2::new(1.0, 1.0), 0.0),
        ];
        let mut dropped = 0;
        assert_eq!(bulge_segments(&pts, true, &mut dropped).len(), 3);
        assert_eq!(dropped, 1);
        assert_eq!(bulge_segments(&pts, false, &mut dropped).len(), 2);
        // A repeated closing vertex is not a dropped segment.
        let ring = [
            (P2::new(0.0, 0.0), 0.0),
            (P2::new(1.0, 0.0), 0.0),
            (P2::new(0.0, 1.0), 0.0),
            (P2::new(0.0, 0.0), 0.0),
        ];
        let mut d2 = 0;
        assert_eq!(bulge_segments(&ring, true, &mut d2).len(), 3);
        assert_eq!(d2, 0);
    }

    #[test]
    fn sweeps() {
        assert_eq!(ccw_sweep(0.0, TAU), TAU);
        assert_eq!(ccw_sweep(1.0, 1.0), TAU);
        assert!((ccw_sweep(3.0 * TAU / 4.0, TAU / 4.0) - TAU / 2.0).abs() < 1e-15);
    }
}
