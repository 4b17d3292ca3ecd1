//! DXF (ASCII and binary, R12 to 2018, with or without a HEADER section) and DWG (R11/R12
//! to 2018) → [`Drawing`], through `acadrust` 0.6.8.
//!
//! # What is read
//!
//! The model space, with every INSERT expanded recursively (nested blocks, mirroring,
//! non-uniform scale, MINSERT row/column arrays; at most [`MAX_INSERT_DEPTH`] levels, a
//! block that contains itself is reported and not expanded):
//!
//! | entity | becomes |
//! |---|---|
//! | LINE | [`Curve::Line`](qdconvert_geom::Curve::Line) |
//! | ARC, CIRCLE | [`Curve::Arc`](qdconvert_geom::Curve::Arc); an elliptic arc under a non-uniform block scale |
//! | ELLIPSE (full or arc) | [`Curve::Elliptic`](qdconvert_geom::Curve::Elliptic) |
//! | LWPOLYLINE, 2D POLYLINE | one curve per segment: a line, or the exact arc of its bulge; the closed flag adds the closing segment |
//! | 3D POLYLINE at one Z | one line per segment |
//! | SPLINE | [`Curve::Nurbs`](qdconvert_geom::Curve::Nurbs): rational, periodic and closed as stored; fit points only are interpolated by a cubic (method in `spline`) |
//! | HATCH | its boundary paths (polyline and edge paths: lines, arcs, elliptic arcs, splines) as curves, and a [`Region`](crate::Region) with one loop per path, even-odd |
//! | SOLID, TRACE | the 3- or 4-sided outline as lines and a one-loop region |
//! | POINT | a [`PointEntity`](crate::PointEntity) |
//!
//! Closed polylines and circles are plain curves, not regions: a region means the file says
//! "this area is filled". Every entity gets [`Meta`](crate::Meta): `kind` (the DXF entity
//! name), `source_id` (its handle in hex, prefixed by the handles of the INSERTs it was
//! expanded from, `2A/1F`; for R12 files without handles, the handle the parser assigned),
//! `layer` (block members on layer 0 take the INSERT's layer), `name` (the innermost block)
//! and `color` (resolved through BYLAYER and BYBLOCK).
//!
//! OCS entities are placed through the arbitrary axis algorithm; an entity whose plane is not
//! parallel to XY after all transforms, or whose points do not share one Z, is 3D and
//! skipped. Entities at different (constant) elevations are projected onto XY, with a
//! warning. `$INSUNITS` gives the unit: coordinates are converted to millimetres
//! ([`LengthUnit::Millimetre`]); 0 or no `$INSUNITS` keeps them
//! ([`LengthUnit::Unitless`]).
//!
//! # What is skipped
//!
//! Annotation (TEXT, MTEXT, DIMENSION, LEADER, MULTILEADER, TOLERANCE, ATTDEF, ATTRIB, SHAPE,
//! ACAD_TABLE, VIEWPORT), 3D-only kinds (3DFACE, 3DSOLID, MESH, BODY, SURFACE, polyface and
//! polygon meshes, HELIX, LIGHT), and kinds without planar geometry here (RAY, XLINE, MLINE,
//! IMAGE, WIPEOUT, REGION, proxies…). Each is counted by kind in `report.skipped`, every
//! entity turned into geometry in `report.read` (INSERT included, once per INSERT; its block
//! members once per copy), so read + skipped equals the model-space entities with every
//! INSERT exploded. Invisible entities and broken ones (a radius ≤ 0, bad knots, a missing
//! block) are skipped too, each broken one with a warning naming it (`CIRCLE #2E: radius
//! -1 is not positive; skipped`). Paper space is not read.
//!
//! # Robustness
//!
//! The parser runs in failsafe mode on a worker thread of its own (large stack), inside
//! `catch_unwind`, with panics kept off stderr; a panic becomes [`ImportError::Invalid`] naming
//! the file. The input is capped at [`ImportOptions::max_file_size`](crate::ImportOptions)
//! before it is read, DXF files are pre-scanned for declared counts the parser would
//! allocate from unchecked (module `guard`), DWG reads get a decompression budget. A result
//! without decodable records, a non-empty ENTITIES section whose model space comes back
//! empty (an R14 model space block named `*U…` is recovered when it can be identified), and
//! a drawing without any 2D geometry are errors. Data after `0/EOF` is ignored; the parser's
//! recovered errors become warnings. Clockwise HATCH arc edges of a DWG are read with the
//! angles as stored (360° minus each, as in DXF), or as true angles where only that reading
//! joins the neighbouring edges: DWG writers disagree. acadrust prints timing lines to stderr only when the
//! `PERF` environment variable is set; this reader does not change the environment.
//! [`read_dxf_keep_empty`] and [`read_dwg_keep_empty`] return an empty drawing (with its
//! report) where [`read_dxf`] and [`read_dwg`] refuse a file without 2D geometry.
//!
//! # What the healing builder gets
//!
//! * Curves exactly as stored: no snapping, no merging. Joins are as exact as the file
//!   (a bulge arc's end is computed from its centre, so it meets the next vertex to within
//!   rounding, not bit for bit); near-miss joins stay near misses.
//! * Duplicates: a HATCH (or SOLID) brings its own copy of its boundary, next to the LINEs,
//!   ARCs or polylines it was often made from; the same block inserted twice at one place
//!   gives two copies. Zero-length segments are dropped, zero-length LINEs refused.
//! * Regions are loops of curve indices in path order, each loop closing within the file's
//!   precision (a warning names a hatch path whose ends are more than 1e-6 of its size
//!   apart). Hatch styles "outer" and "ignore" keep all loops even-odd, with a warning.
//! * Polyline widths (traces) are not outlined: the centre line is read, with a warning.

mod convert;
mod guard;
mod ocs;
mod spline;
mod units;

pub use convert::{MAX_CURVES, MAX_INSERT_DEPTH, MAX_VISITED};

use crate::{Drawing, ImportError, ImportOptions, LengthUnit};
use acadrust::io::read::ReadOutcome;
use acadrust::{
    CadDocument, DwgReadOptions, DwgReader, DxfReader, DxfReaderConfiguration, EntityType,
};
use convert::{Converter, Source};
use std::collections::HashSet;
use std::io::{Cursor, Read};
use std::path::{Path, PathBuf};

/// Stack of the worker thread that runs the parser and the conversion.
const WORKER_STACK: usize = 64 << 20;

/// What to do with a file that parses but holds no 2D geometry.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Empty {
    /// An error naming the file and what was skipped.
    Refuse,
    /// An empty drawing with its report.
    Keep,
}

/// Reads a DXF file (ASCII or binary) into a [`Drawing`]; see the module docs for what is
/// read, skipped and refused. A file without any 2D geometry is an error.
pub fn read_dxf(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    dxf_impl(path, opts, Empty::Refuse)
}

/// Like [`read_dxf`], but a file that parses and holds no 2D geometry (only text, only 3D
/// entities) gives an empty drawing whose report lists what was skipped.
pub fn read_dxf_keep_empty(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    dxf_impl(path, opts, Empty::Keep)
}

/// Reads a DWG file (R11/R12 to 2018) into a [`Drawing`]; see the module docs. A file
/// without any 2D geometry is an error.
pub fn read_dwg(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    dwg_impl(path, opts, Empty::Refuse)
}

/// Like [`read_dwg`], but a drawing without 2D geometry is returned empty, with its report.
pub fn read_dwg_keep_empty(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    dwg_impl(path, opts, Empty::Keep)
}

/// Parses the bytes of a DXF file (ASCII or binary) into a [`Drawing`], as [`read_dxf`] reads
/// a file; `source` names the file in errors and in [`Drawing::source`].
pub fn parse_dxf(
    data: Vec<u8>,
    source: &Path,
    opts: &ImportOptions,
) -> Result<Drawing, ImportError> {
    if data.len() as u64 > opts.max_file_size {
        return Err(ImportError::invalid(
            source,
            None,
            format!(
                "file is {} bytes, more than the limit of {} bytes (--limit file-bytes=N raises it)",
                data.len(),
                opts.max_file_size
            ),
        ));
    }
    parse_impl(data, source, opts, Empty::Refuse)
}

fn dxf_impl(path: &Path, opts: &ImportOptions, empty: Empty) -> Result<Drawing, ImportError> {
    let data = read_capped(path, opts.max_file_size)?;
    parse_impl(data, path, opts, empty)
}

fn parse_impl(
    data: Vec<u8>,
    path: &Path,
    opts: &ImportOptions,
    empty: Empty,
) -> Result<Drawing, ImportError> {
    let scan = guard::prescan(path, &data)?;
    if scan.pairs == 0 {
        return Err(ImportError::invalid(
            path,
            None,
            "not a DXF file: no group code / value pair could be read",
        ));
    }
    let owned = path.to_path_buf();
    let limits = opts.limits;
    on_worker(path, move || {
        let config = DxfReaderConfiguration {
            failsafe: true,
            ..Default::default()
        };
        let outcome = guard::guarded(move || {
            DxfReader::from_reader(Cursor::new(data))?
                .with_configuration(config)
                .read_with_stats()
        });
        let outcome = parsed(&owned, "DXF", outcome)?;
        let mut notes = Vec::new();
        if scan.truncated {
            notes.push("the file ends before its 0/EOF marker; read what was there".to_string());
        }
        if scan.trailing_bytes > 0 {
            notes.push(format!(
                "{} bytes after the 0/EOF marker were ignored",
                scan.trailing_bytes
            ));
        }
        if !scan.has_header {
            notes.push("no HEADER section: no $INSUNITS, coordinates kept as they are".to_string());
        }
        finish(
            &owned,
            outcome,
            Source::Dxf,
            Some(scan.model_entities),
            notes,
            empty,
            limits,
        )
    })
}

fn dwg_impl(path: &Path, opts: &ImportOptions, empty: Empty) -> Result<Drawing, ImportError> {
    let data = read_capped(path, opts.max_file_size)?;
    if data.len() < 6 || !data.starts_with(b"AC") || !data[2..6].iter().all(u8::is_ascii_digit) {
        return Err(ImportError::invalid(
            path,
            None,
            "not a DWG file: it does not start with an ACxxxx version",
        ));
    }
    let len = data.len();
    let owned = path.to_path_buf();
    let limits = opts.limits;
    on_worker(path, move || {
        let options = DwgReadOptions {
            failsafe: true,
            // MESH entities are skipped: keep few of their faces.
            max_mesh_faces: Some(1 << 16),
            max_mesh_face_indices: Some(1 << 18),
            // Decompressed sections may not exceed 256 times the file (and 4 GiB).
            max_decompressed_bytes: Some(len.saturating_mul(256).clamp(64 << 20, 4 << 30)),
        };
        let outcome = guard::guarded(move || {
            DwgReader::from_stream_with_options(Cursor::new(data), options).read_with_stats()
        });
        let outcome = parsed(&owned, "DWG", outcome)?;
        finish(
            &owned,
            outcome,
            Source::Dwg,
            None,
            Vec::new(),
            empty,
            limits,
        )
    })
}

/// The file's bytes, refusing files larger than `max` before reading them.
fn read_capped(path: &Path, max: u64) -> Result<Vec<u8>, ImportError> {
    let io = |source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    let too_big = |n: u64| {
        ImportError::invalid(
            path,
            None,
            format!("file is {n} bytes, more than the limit of {max} bytes"),
        )
    };
    if len > max {
        return Err(too_big(len));
    }
    let mut data = Vec::with_capacity(len as usize);
    std::fs::File::open(path)
        .map_err(io)?
        .take(max.saturating_add(1))
        .read_to_end(&mut data)
        .map_err(io)?;
    if data.len() as u64 > max {
        return Err(too_big(data.len() as u64));
    }
    Ok(data)
}

/// Runs `job` on a worker thread with a large stack; a panic that escapes it (a bug in
/// this reader) becomes [`ImportError::Internal`].
fn on_worker(
    path: &Path,
    job: impl FnOnce() -> Result<Drawing, ImportError> + Send + 'static,
) -> Result<Drawing, ImportError> {
    let internal = |message: String| ImportError::Internal {
        path: path.to_path_buf(),
        reader: "DXF/DWG",
        message,
    };
    let handle = std::thread::Builder::new()
        .name("qdconvert-dxf".into())
        .stack_size(WORKER_STACK)
        .spawn(move || guard::guarded(job))
        .map_err(|e| internal(format!("cannot start the reader thread: {e}")))?;
    match handle.join() {
        Ok(Ok(result)) => result,
        Ok(Err(panic)) => Err(internal(panic)),
        Err(_) => Err(internal("the reader thread panicked".into())),
    }
}

/// The parser's outcome, or the error naming the file.
fn parsed(
    path: &Path,
    format: &str,
    r: Result<acadrust::Result<ReadOutcome>, String>,
) -> Result<ReadOutcome, ImportError> {
    match r {
        Ok(Ok(outcome)) => Ok(outcome),
        Ok(Err(e)) => Err(ImportError::invalid(
            path,
            None,
            format!("cannot be read as {format}: {e}"),
        )),
        Err(panic) => Err(ImportError::invalid(
            path,
            None,
            format!("malformed {format} data made the parser fail ({panic})"),
        )),
    }
}

/// The model-space entities, recovering a model space block that does not carry its
/// standard name. `expected` is the number of model-space records the file's ENTITIES
/// section holds, when known.
fn model_space<'d>(
    doc: &'d CadDocument,
    expected: Option<usize>,
    notes: &mut Vec<String>,
) -> Result<Vec<&'d EntityType>, String> {
    let standard: Vec<&EntityType> = doc.model_space_entities().collect();
    if !standard.is_empty() {
        return Ok(standard);
    }
    // The block record the header names as model space, whatever it is called.
    let ms = doc.header.model_space_block_handle;
    if !ms.is_null() {
        if let Some(br) = doc
            .block_records
            .iter()
            .find(|b| b.handle == ms && !b.entity_handles.is_empty())
        {
            notes.push(format!(
                "the model space block is named '{}'; read as model space",
                br.name
            ));
            return Ok(br
                .entity_handles
                .iter()
                .filter_map(|h| doc.get_entity(*h))
                .collect());
        }
    }
    // Entities owned by no block record at all.
    let owned: HashSet<_> = doc
        .block_records
        .iter()
        .flat_map(|b| b.entity_handles.iter().copied())
        .collect();
    let orphans: Vec<&EntityType> = doc
        .entities()
        .filter(|e| !owned.contains(&e.common().handle))
        .filter(|e| !matches!(e, EntityType::AttributeEntity(_) | EntityType::Seqend(_)))
        .collect();
    if !orphans.is_empty() {
        notes.push(format!(
            "{} entities belong to no block; read as model space",
            orphans.len()
        ));
        return Ok(orphans);
    }
    // An anonymous block that no INSERT references and that holds entities.
    let referenced: HashSet<String> = doc
        .entities()
        .filter_map(|e| match e {
            EntityType::Insert(i) => Some(i.block_name.to_ascii_uppercase()),
            _ => None,
        })
        .collect();
    let candidates: Vec<_> = doc
        .block_records
        .iter()
        .filter(|b| b.name.starts_with("*U") || b.name.starts_with("*u"))
        .filter(|b| {
            !b.entity_handles.is_empty() && !referenced.contains(&b.name.to_ascii_uppercase())
        })
        .collect();
    if let [only] = candidates.as_slice() {
        if expected.is_none_or(|n| n > 0) {
            notes.push(format!(
                "model space is empty; read the unreferenced block '{}' as model space",
                only.name
            ));
            return Ok(only
                .entity_handles
                .iter()
                .filter_map(|h| doc.get_entity(*h))
                .collect());
        }
    }
    match expected {
        Some(n) if n > 0 => Err(format!(
            "the ENTITIES section holds {n} model-space records but the model space came back empty (its block record may be misnamed); refusing to return an empty drawing"
        )),
        _ => Ok(Vec::new()),
    }
}

/// Checks the parser's outcome and converts its model space.
fn finish(
    path: &Path,
    outcome: ReadOutcome,
    source: Source,
    expected: Option<usize>,
    mut notes: Vec<String>,
    empty: Empty,
    limits: crate::Limits,
) -> Result<Drawing, ImportError> {
    let ReadOutcome {
        document: doc,
        stats,
    } = outcome;
    let diag = |n: usize| -> String {
        stats
            .diagnostics
            .iter()
            .take(n)
            .map(|d| format!("{}: {}", d.code, d.message))
            .collect::<Vec<_>>()
            .join("; ")
    };
    if !stats.has_usable_drawing_data() && doc.entities().next().is_none() {
        // An empty ENTITIES section in an otherwise sound file is an empty drawing; a file
        // of which nothing decodes (random bytes behind a DWG version) is not a drawing.
        let sound_but_empty =
            expected == Some(0) && stats.diagnostics.is_empty() && stats.stream_completed;
        if !(sound_but_empty && empty == Empty::Keep) {
            let msg = if sound_but_empty {
                "no 2D geometry: the file holds no entities".to_string()
            } else if stats.diagnostics.is_empty() {
                "no drawing records could be decoded".to_string()
            } else {
                format!(
                    "no drawing records could be decoded ({} reader errors: {})",
                    stats.diagnostics.len(),
                    diag(3)
                )
            };
            return Err(ImportError::invalid(path, None, msg));
        }
    }
    let entities =
        model_space(&doc, expected, &mut notes).map_err(|m| ImportError::invalid(path, None, m))?;
    let (unit, scale) = match units::insunits_to_mm(doc.header.insertion_units) {
        Some((mm, name)) => {
            if mm != 1.0 {
                notes.push(format!(
                    "$INSUNITS = {} ({name}): coordinates scaled by {mm} to millimetres",
                    doc.header.insertion_units
                ));
            }
            (LengthUnit::Millimetre, mm)
        }
        None => {
            if doc.header.insertion_units != 0 {
                notes.push(format!(
                    "$INSUNITS = {} is not a known unit; coordinates kept as they are",
                    doc.header.insertion_units
                ));
            }
            (LengthUnit::Unitless, 1.0)
        }
    };
    if !stats.diagnostics.is_empty() {
        notes.push(format!(
            "the parser recovered from {} errors; the drawing may be incomplete: {}",
            stats.diagnostics.len(),
            diag(5)
        ));
    }
    let paper = doc
        .block_records
        .iter()
        .filter(|b| b.is_paper_space())
        .map(|b| b.entity_handles.len())
        .sum::<usize>();
    if paper > 0 {
        notes.push(format!("{paper} paper-space entities were not read"));
    }
    let mut drawing = Drawing::new(PathBuf::from(path), unit);
    for n in notes {
        drawing.report.warn(n);
    }
    let mut conv = Converter::new(&doc, path, source, drawing, limits);
    conv.run(&entities, scale)?;
    let invalid: Vec<String> = conv.invalid().iter().take(5).cloned().collect();
    let three_d = conv.skipped_3d();
    let drawing = conv.drawing;
    if empty == Empty::Refuse
        && drawing.curves.is_empty()
        && drawing.points.is_empty()
        && drawing.regions.is_empty()
    {
        let list = |m: &std::collections::BTreeMap<String, usize>| {
            m.iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut msg = if drawing.report.skipped.is_empty() {
            "no 2D geometry: the model space is empty".to_string()
        } else {
            format!(
                "no 2D geometry in model space (skipped: {})",
                list(&drawing.report.skipped)
            )
        };
        if !three_d.is_empty() {
            msg.push_str(&format!(
                "; 3D (plane not parallel to XY or varying Z): {three_d}"
            ));
        }
        if !invalid.is_empty() {
            msg.push_str(&format!("; {}", invalid.join("; ")));
        }
        return Err(ImportError::invalid(path, None, msg));
    }
    Ok(drawing)
}
