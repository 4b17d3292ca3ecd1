//! From the healed 3D model to the 2D [`Drawing`]: plane choice, face selection, regions
//! from face wires, exact curves (shared between faces), the import report.

use super::ffi::{self, FaceInfo, MetaInfo, Model, ModelInfo, V3};
use super::frame::{arr, project, Frame};
use crate::{
    Drawing, FillRule, ImportError, ImportOptions, LengthUnit, Meta, Plane3, PlaneChoice, Region,
};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Curves whose defining points lie farther than this many healing tolerances off the
/// plane are named in a warning (they are projected all the same).
const OFF_PLANE_WARN: f64 = 10.0;

/// A group of planar faces on one plane.
struct Group {
    frame: Frame,
    faces: Vec<usize>,
    area: f64,
}

/// What the chosen plane takes from the model.
enum Target {
    /// Faces on one plane (auto, or chosen by index or name).
    Faces { frame: Frame, faces: Vec<usize> },
    /// A cutting plane: section edges, faces lying in it, free edges lying in it.
    Section { frame: Frame, faces: Vec<usize> },
    /// A wireframe model: its free edges, on their plane.
    Wire { frame: Frame },
}

/// Builds the drawing of a model read from `path`.
pub(crate) fn to_drawing(
    path: &Path,
    model: &mut cxx::UniquePtr<Model>,
    opts: &ImportOptions,
) -> Result<Drawing, ImportError> {
    let invalid = |m: String| ImportError::invalid(path, None, m);
    let info = ffi::model_info(model.pin_mut())
        .map_err(|e| invalid(format!("exploring the model: {e}")))?;
    let unit = if info.unit.is_empty() {
        LengthUnit::Unitless
    } else {
        LengthUnit::Millimetre
    };
    let mut d = Drawing::new(path, unit);
    if info.file_tolerance > 0.0 {
        d.tolerance = Some(info.file_tolerance);
    }
    let tol = info.heal_tolerance;
    let size = info.diagonal.max(tol);
    report_model(&mut d, &info, opts);

    let (target, note) = choose(path, model, &info, opts, tol, size)?;
    if let Some(note) = note {
        d.report.warn(note);
    }
    let mut conv = Converter {
        path,
        model,
        tol,
        curve_of_edge: HashMap::new(),
        off_plane: Vec::new(),
        kinds: BTreeMap::new(),
    };
    let (frame, faces, section) = match target {
        Target::Faces { frame, faces } => (frame, faces, false),
        Target::Section { frame, faces } => (frame, faces, true),
        Target::Wire { frame } => (frame, Vec::new(), false),
    };
    d.plane = Some(Plane3 {
        origin: frame.o,
        u: frame.u,
        v: frame.v,
    });

    let chosen: std::collections::HashSet<usize> = faces.iter().copied().collect();
    for (i, f) in info.faces.iter().enumerate() {
        if chosen.contains(&i) {
            continue;
        }
        let why = if !f.error.is_empty() {
            "unreadable"
        } else if f.planar {
            "planar, other plane"
        } else {
            f.surface.as_str()
        };
        d.report.count_skipped(&format!("face ({why})"));
    }
    for &i in &faces {
        conv.add_face(&mut d, &frame, i, &info.faces[i]);
    }
    if section {
        let mut warnings = Vec::new();
        let edges = ffi::section(
            conv.model.pin_mut(),
            V3 {
                x: frame.o[0],
                y: frame.o[1],
                z: frame.o[2],
            },
            V3 {
                x: frame.n[0],
                y: frame.n[1],
                z: frame.n[2],
            },
            &mut warnings,
        )
        .map_err(|e| invalid(format!("cutting the model with the plane: {e}")))?;
        d.report.warnings.extend(warnings);
        for e in edges {
            let meta = MetaInfo {
                kind: "plane section".into(),
                ..Default::default()
            };
            if conv.add_loose_edge(&mut d, &frame, e, &meta, false) {
                d.report.count_read("section edge");
            }
        }
    }
    let mut free_off_plane = 0usize;
    for fe in &info.free_edges {
        if conv.add_loose_edge(&mut d, &frame, fe.edge, &fe.meta, true) {
            d.report.count_read("free edge");
        } else {
            free_off_plane += 1;
        }
    }
    if free_off_plane > 0 {
        *d.report
            .skipped
            .entry("free edge (off the plane or unreadable)".into())
            .or_default() += free_off_plane;
    }
    for (kind, n) in &conv.kinds {
        *d.report.read.entry(format!("curve ({kind})")).or_default() += n;
    }
    if !conv.off_plane.is_empty() {
        let worst = conv.off_plane.iter().map(|x| x.1).fold(0.0, f64::max);
        d.report.warn(format!(
            "{} curve(s) lie up to {worst:.3e} mm off the plane and were projected onto it \
             (first: curve {})",
            conv.off_plane.len(),
            conv.off_plane[0].0
        ));
    }
    if d.curves.is_empty() {
        return Err(invalid(match opts.plane {
            PlaneChoice::Auto if opts.faces.is_empty() => {
                "no curve could be read on the chosen plane".to_string()
            }
            _ => "the chosen plane meets no face, section or curve of the model".to_string(),
        }));
    }
    Ok(d)
}

/// The report lines that describe the model and its healing.
fn report_model(d: &mut Drawing, info: &ModelInfo, opts: &ImportOptions) {
    let r = &mut d.report;
    if info.unit.is_empty() {
        r.warn("the file states no length unit: coordinates are kept as they are");
    } else {
        r.warn(format!(
            "length unit in the file: {}; coordinates converted to millimetres",
            info.unit
        ));
    }
    let source = if opts.heal_tol.is_some() {
        "given"
    } else if info.file_tolerance > 0.0 {
        "the file's own"
    } else {
        "1e-7 of the model size; the file states none"
    };
    r.warn(format!(
        "healing tolerance {:.3e} mm ({source}); model: {} root(s), {} solid(s), {} shell(s), \
         {} face(s), {} free edge(s)",
        info.heal_tolerance,
        info.roots,
        info.solids,
        info.shells,
        info.faces.len(),
        info.free_edges.len()
    ));
    for w in &info.warnings {
        r.warn(w.clone());
    }
    for f in &info.fixes {
        r.warn(format!("repair: {}: {}", f.what, f.count));
    }
    for (i, f) in info.faces.iter().enumerate() {
        if !f.error.is_empty() {
            r.warn(format!("face {i}: could not be explored: {}", f.error));
        }
    }
}

/// Groups the planar faces by plane, in face order.
fn groups(info: &ModelInfo, tol: f64, size: f64) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    for (i, f) in info.faces.iter().enumerate() {
        if !f.planar || !f.error.is_empty() {
            continue;
        }
        let ftol = tol.max(f.tolerance);
        let (c, n) = (arr(f.centroid), arr(f.normal));
        if let Some(g) = out
            .iter_mut()
            .find(|g| g.frame.same_plane(c, n, ftol, size))
        {
            g.faces.push(i);
            g.area += f.area;
            continue;
        }
        if let Some(frame) = Frame::of_plane(c, n) {
            out.push(Group {
                frame,
                faces: vec![i],
                area: f.area,
            });
        }
    }
    out
}

fn describe(frame: &Frame) -> String {
    // `+ 0.0` prints -0 as 0.
    let p = [frame.o[0] + 0.0, frame.o[1] + 0.0, frame.o[2] + 0.0];
    format!(
        "the plane through ({:.6}, {:.6}, {:.6}) with normal ({:.6}, {:.6}, {:.6})",
        p[0], p[1], p[2], frame.n[0], frame.n[1], frame.n[2]
    )
}

/// Chooses the plane and the faces on it; with the report line that says which.
fn choose(
    path: &Path,
    model: &Model,
    info: &ModelInfo,
    opts: &ImportOptions,
    tol: f64,
    size: f64,
) -> Result<(Target, Option<String>), ImportError> {
    let invalid = |m: String| ImportError::invalid(path, None, m);
    let groups = groups(info, tol, size);
    let given = match opts.plane {
        PlaneChoice::Auto => None,
        PlaneChoice::Z(z) => {
            if !z.is_finite() {
                return Err(invalid(format!("the plane z = {z} is not finite")));
            }
            Frame::of_plane([0.0, 0.0, z], [0.0, 0.0, 1.0])
        }
        PlaneChoice::Plane { origin, normal } => {
            Some(Frame::of_plane(origin, normal).ok_or_else(|| {
                invalid(format!(
                    "the plane through {origin:?} with normal {normal:?} is not a plane (zero or \
                     non-finite normal)"
                ))
            })?)
        }
    };

    if !opts.faces.is_empty() {
        let faces = select_faces(path, info, &opts.faces)?;
        for &i in &faces {
            let f = &info.faces[i];
            if !f.error.is_empty() {
                return Err(invalid(format!("face {i} cannot be read: {}", f.error)));
            }
            if !f.planar {
                return Err(invalid(format!(
                    "face {i}{} lies on a {} and is not planar; only planar faces can be chosen",
                    name_note(&f.meta),
                    f.surface
                )));
            }
        }
        let first = &info.faces[faces[0]];
        let frame = match given {
            Some(f) => f,
            None => Frame::of_plane(arr(first.centroid), arr(first.normal))
                .ok_or_else(|| invalid(format!("face {} has no usable plane", faces[0])))?,
        };
        for &i in &faces {
            let f = &info.faces[i];
            if !frame.same_plane(arr(f.centroid), arr(f.normal), tol.max(f.tolerance), size) {
                return Err(invalid(format!(
                    "face {i}{} does not lie in {} (the plane of the chosen faces)",
                    name_note(&f.meta),
                    describe(&frame)
                )));
            }
        }
        let note = format!(
            "plane (faces chosen): {}, {} face(s)",
            describe(&frame),
            faces.len()
        );
        return Ok((Target::Faces { frame, faces }, Some(note)));
    }

    if let Some(frame) = given {
        let faces = groups
            .iter()
            .find(|g| g.frame.same_plane(frame.o, frame.n, tol, size))
            .map(|g| g.faces.clone())
            .unwrap_or_default();
        let note = format!(
            "plane (given): {}, cutting the model; {} face(s) lie in it",
            describe(&frame),
            faces.len()
        );
        return Ok((Target::Section { frame, faces }, Some(note)));
    }

    let best = groups
        .iter()
        .enumerate()
        .fold(None::<usize>, |best, (i, g)| match best {
            Some(b) if groups[b].area >= g.area * (1.0 - 1e-9) => Some(b),
            _ => Some(i),
        });
    if let Some(best) = best {
        let g = &groups[best];
        return Ok((
            Target::Faces {
                frame: g.frame,
                faces: g.faces.clone(),
            },
            Some(auto_note(&groups, best)),
        ));
    }

    if info.faces.is_empty() && !info.free_edges.is_empty() {
        let edges: Vec<u32> = info.free_edges.iter().map(|e| e.edge).collect();
        let fit = ffi::fit_plane(model, &edges, tol)
            .map_err(|e| invalid(format!("looking for the plane of the curves: {e}")))?;
        let frame = if fit.found {
            Frame::of_plane(arr(fit.origin), arr(fit.normal))
        } else {
            None
        };
        let frame = frame.ok_or_else(|| {
            invalid(format!(
                "the model is {} curve(s) and no faces, and the curves do not lie in one plane \
                 (within {tol:.3e} mm); choose one with `--plane z=VALUE` or \
                 `--plane X,Y,Z,NX,NY,NZ` (library: PlaneChoice::Z, PlaneChoice::Plane)",
                edges.len()
            ))
        })?;
        let note = format!(
            "plane (auto): {}, the plane of the curves",
            describe(&frame)
        );
        return Ok((Target::Wire { frame }, Some(note)));
    }
    if info.faces.is_empty() {
        return Err(invalid("the model has no faces and no curves".into()));
    }
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    for f in &info.faces {
        *kinds.entry(f.surface.as_str()).or_default() += 1;
    }
    let kinds = kinds
        .iter()
        .map(|(k, n)| format!("{k}: {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    Err(invalid(format!(
        "no planar face among the model's {} face(s) ({kinds}); choose a cutting plane with \
         `--plane z=VALUE` or `--plane X,Y,Z,NX,NY,NZ` (library: PlaneChoice::Z, \
         PlaneChoice::Plane)",
        info.faces.len()
    )))
}

fn auto_note(groups: &[Group], best: usize) -> String {
    let g = &groups[best];
    let mut s = format!(
        "plane (auto): {}, {} face(s) of total area {:.6} mm², the largest planar area",
        describe(&g.frame),
        g.faces.len(),
        g.area
    );
    let others = groups.len() - 1;
    if others > 0 {
        let next = groups
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != best)
            .map(|(_, g)| g.area)
            .fold(0.0, f64::max);
        s += &format!("; {others} other plane(s), the next largest {next:.6} mm²");
    }
    s
}

fn name_note(m: &MetaInfo) -> String {
    if m.name.is_empty() {
        String::new()
    } else {
        format!(" (\"{}\")", m.name)
    }
}

/// Resolves `--faces` entries: a 0-based index, or a name matching every face of that name.
fn select_faces(
    path: &Path,
    info: &ModelInfo,
    specs: &[String],
) -> Result<Vec<usize>, ImportError> {
    let invalid = |m: String| ImportError::invalid(path, None, m);
    let mut out = Vec::new();
    for spec in specs {
        let spec = spec.trim();
        if spec.is_empty() {
            return Err(invalid("an empty face name was given".into()));
        }
        if let Ok(i) = spec.parse::<usize>() {
            if i >= info.faces.len() {
                return Err(invalid(format!(
                    "face index {i} is out of range: the model has {} face(s), 0 to {}",
                    info.faces.len(),
                    info.faces.len().saturating_sub(1)
                )));
            }
            out.push(i);
            continue;
        }
        let hits: Vec<usize> = info
            .faces
            .iter()
            .enumerate()
            .filter(|(_, f)| f.meta.name == spec)
            .map(|(i, _)| i)
            .collect();
        if hits.is_empty() {
            let mut names: Vec<&str> = info
                .faces
                .iter()
                .map(|f| f.meta.name.as_str())
                .filter(|n| !n.is_empty())
                .collect();
            names.sort_unstable();
            names.dedup();
            let list = if names.is_empty() {
                "the faces have no names".to_string()
            } else {
                let shown: Vec<&str> = names.iter().copied().take(20).collect();
                format!(
                    "face names: {}{}",
                    shown.join(", "),
                    if names.len() > 20 { ", …" } else { "" }
                )
            };
            return Err(invalid(format!(
                "no face is named \"{spec}\" and it is not a face index; {list}"
            )));
        }
        out.extend(hits);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// Turns edges into drawing curves, each edge once.
struct Converter<'a> {
    path: &'a Path,
    model: &'a mut cxx::UniquePtr<Model>,
    tol: f64,
    /// Edge index → curve index (`None`: the edge gives no curve, e.g. degenerated).
    curve_of_edge: HashMap<u32, Result<Option<usize>, String>>,
    /// Curves projected from off the plane: (curve index, distance).
    off_plane: Vec<(usize, f64)>,
    /// Curves by kind (with the OCCT conversion noted).
    kinds: BTreeMap<String, usize>,
}

impl Converter<'_> {
    /// The curve of an edge, converting it on first use. `loose` edges (free, section)
    /// must lie in the plane to be kept; a face's edges are projected onto it.
    fn curve(
        &mut self,
        d: &mut Drawing,
        frame: &Frame,
        edge: u32,
        meta: &MetaInfo,
        loose: bool,
    ) -> Result<Option<usize>, String> {
        if let Some(r) = self.curve_of_edge.get(&edge) {
            return r.clone();
        }
        let r = self.convert(d, frame, edge, meta, loose);
        self.curve_of_edge.insert(edge, r.clone());
        r
    }

    fn convert(
        &mut self,
        d: &mut Drawing,
        frame: &Frame,
        edge: u32,
        meta: &MetaInfo,
        loose: bool,
    ) -> Result<Option<usize>, String> {
        let ci = ffi::edge_curve(self.model.pin_mut(), edge).map_err(|e| e.to_string())?;
        if ci.kind == ffi::CurveKind::Degenerate {
            return Ok(None);
        }
        let p = project(&ci, frame)?;
        let limit = self.tol.max(ci.tolerance);
        if loose && p.off_plane > limit {
            return Ok(None);
        }
        let mut m = to_meta(if ci.meta.kind.is_empty() && ci.meta.name.is_empty() {
            meta
        } else {
            &ci.meta
        });
        if m.kind.is_empty() {
            m.kind = "EDGE".into();
        }
        let mut kind = p.curve.kind().to_string();
        if !ci.converted_from.is_empty() {
            kind += &format!(", converted from {}", ci.converted_from);
            if ci.approx_error > 0.0 {
                d.report.warn(format!(
                    "edge {edge}: a {} approximated by a B-spline within {:.3e} mm",
                    ci.converted_from, ci.approx_error
                ));
            }
        }
        *self.kinds.entry(kind).or_default() += 1;
        let idx = d.add_curve(p.curve, m);
        if p.off_plane > OFF_PLANE_WARN * limit {
            self.off_plane.push((idx, p.off_plane));
        }
        Ok(Some(idx))
    }

    /// Adds a face as a region; a face any of whose edges cannot be converted is skipped
    /// with a warning naming it.
    fn add_face(&mut self, d: &mut Drawing, frame: &Frame, index: usize, f: &FaceInfo) {
        let mut loops = Vec::new();
        let mut seams = 0;
        for (li, l) in f.loops.iter().enumerate() {
            seams += l.seams;
            if l.unordered {
                d.report.warn(format!(
                    "face {index}: wire {li} could not be ordered by the wire explorer; its \
                     stored edge order is kept"
                ));
            }
            let mut curves = Vec::new();
            for le in &l.edges {
                match self.curve(d, frame, le.edge, &f.meta, false) {
                    Ok(Some(c)) => curves.push(c),
                    // A degenerated edge: a point of the loop, no curve.
                    Ok(None) => {}
                    Err(e) => {
                        d.report.warn(format!(
                            "face {index}{}: edge {} cannot be read ({e}); the face is skipped",
                            name_note(&f.meta),
                            le.edge
                        ));
                        d.report.count_skipped("face (unreadable edge)");
                        return;
                    }
                }
            }
            if !curves.is_empty() {
                loops.push(curves);
            }
        }
        if loops.is_empty() {
            d.report.warn(format!(
                "face {index}{}: no boundary curve; the face is skipped",
                name_note(&f.meta)
            ));
            d.report.count_skipped("face (no boundary)");
            return;
        }
        if seams > 0 {
            d.report.warn(format!(
                "face {index}: {seams} seam edge(s) of its flat surface left out of the region"
            ));
        }
        let mut meta = to_meta(&f.meta);
        if meta.kind.is_empty() {
            meta.kind = "FACE".into();
        }
        if f.meta.layer_count > 1 {
            d.report.warn(format!(
                "face {index}: on {} layers; the first, \"{}\", is kept",
                f.meta.layer_count, f.meta.layer
            ));
        }
        d.regions.push(Region {
            loops,
            fill_rule: FillRule::EvenOdd,
            meta,
        });
        let kind = if f.flat_by_fit {
            format!("face ({}, flat)", f.surface)
        } else {
            format!("face ({})", f.surface)
        };
        d.report.count_read(&kind);
    }

    /// Adds a free or section edge that lies in the plane; returns whether it was kept.
    fn add_loose_edge(
        &mut self,
        d: &mut Drawing,
        frame: &Frame,
        edge: u32,
        meta: &MetaInfo,
        warn: bool,
    ) -> bool {
        match self.curve(d, frame, edge, meta, true) {
            Ok(Some(_)) => true,
            Ok(None) => false,
            Err(e) => {
                if warn {
                    d.report.warn(format!(
                        "{}: edge {edge} cannot be read ({e}); skipped",
                        self.path.display()
                    ));
                }
                false
            }
        }
    }
}

fn to_meta(m: &MetaInfo) -> Meta {
    let opt = |s: &str| (!s.is_empty()).then(|| s.to_string());
    Meta {
        kind: m.kind.clone(),
        source_id: opt(&m.source_id),
        layer: opt(&m.layer),
        name: opt(&m.name),
        color: m.has_color.then_some(m.color),
    }
}
