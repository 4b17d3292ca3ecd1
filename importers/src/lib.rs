//! File readers: each turns one CAD file into a [`Drawing`].
//!
//! One module per format, a table from file extension to format ([`Format::from_path`]),
//! and one error type that names the file, the entity and what is wrong. Importers know
//! file formats and nothing of meshing.

mod drawing;
pub mod dxf;
mod error;
#[cfg(feature = "occt")]
pub mod occt;
pub mod svg;

pub use drawing::{
    Drawing, Entity, FillRule, ImportReport, LengthUnit, Meta, Plane3, PointEntity, Region,
};
pub use error::ImportError;

use std::path::Path;

/// How SVG strokes become geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum StrokeMode {
    /// A stroked path becomes the region its stroke paints (width, caps, joins): a KiCad
    /// trace becomes copper area.
    #[default]
    Outline,
    /// A stroked path keeps only its centre curve, as an (embedded) edge.
    Centerline,
    /// Strokes are ignored; only fills make geometry.
    Ignore,
}

/// Which plane of a 3D (STEP/IGES) model to mesh.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum PlaneChoice {
    /// The plane of the largest planar face area (the board or plate face).
    #[default]
    Auto,
    /// Cut the solids with the plane `z = value`.
    Z(f64),
    /// Cut the solids with the plane through `origin` with normal `normal`.
    Plane {
        /// A point of the plane.
        origin: [f64; 3],
        /// Its normal.
        normal: [f64; 3],
    },
}

/// Options shared by the readers. Defaults are those of the `qdconvert` command.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// SVG: what strokes become. Default: [`StrokeMode::Outline`].
    pub strokes: StrokeMode,
    /// SVG: pixels per inch for `px` and unitless lengths. Default 96 (CSS).
    pub dpi: f64,
    /// STEP/IGES: the plane to mesh. Default [`PlaneChoice::Auto`].
    pub plane: PlaneChoice,
    /// STEP/IGES: faces to keep, by index (0-based, file order) or name; empty keeps the
    /// faces of the chosen plane.
    pub faces: Vec<String>,
    /// STEP/IGES: sewing/fixing tolerance in model units; `None` uses the file's own.
    pub heal_tol: Option<f64>,
    /// Largest input accepted, bytes. Default 1 GiB.
    pub max_file_size: u64,
    /// STEP/IGES: where Open CASCADE runs. Default [`OcctRun::Unset`]: [`read`] refuses
    /// STEP and IGES until a caller chooses.
    pub occt: OcctRun,
    /// Budgets on what a file produces. Default [`Limits::default`].
    pub limits: Limits,
}

/// Budgets on what a file produces, so a small hostile file cannot make a reader run
/// without bound. Each refusal names its budget and the `--limit` that raises it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// DXF/DWG: entities visited in INSERT expansion, every copy counted
    /// (`--limit insert-entities=N`). Default [`dxf::MAX_VISITED`].
    pub insert_entities: usize,
    /// DXF/DWG: curves the drawing makes (`--limit curves=N`). Default [`dxf::MAX_CURVES`].
    pub curves: usize,
    /// SVG: bytes internal XML entities may expand into (`--limit svg-entity-bytes=N`).
    /// Default 16 MiB.
    pub svg_entity_bytes: usize,
    /// SVG: dashes one stroke's dash pattern may make (`--limit dashes=N`). Default 200 000.
    pub dashes: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            insert_entities: dxf::MAX_VISITED,
            curves: dxf::MAX_CURVES,
            svg_entity_bytes: svg::tree::MAX_ENTITY_BYTES,
            dashes: svg::stroke::MAX_DASHES,
        }
    }
}

/// Where [`read`] runs Open CASCADE for a STEP or IGES file (feature `occt`).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum OcctRun {
    /// Not chosen: [`read`] refuses STEP and IGES files with [`ImportError::Unsupported`],
    /// naming the two choices.
    #[default]
    Unset,
    /// In a child process, `program args… FILE OPTIONS_JSON`, so that a crash inside
    /// Open CASCADE becomes an error for that one file (`occt::read_isolated`). The
    /// `qdconvert` command runs itself this way.
    Worker {
        /// The worker executable.
        program: std::path::PathBuf,
        /// Arguments before the file (e.g. a hidden subcommand).
        args: Vec<std::ffi::OsString>,
        /// Longest a read may take before the worker is stopped.
        timeout: std::time::Duration,
    },
    /// In this process (`occt::read_in_process`): no process start-up, but a crash inside
    /// Open CASCADE ends the process.
    InProcess,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            strokes: StrokeMode::default(),
            dpi: 96.0,
            plane: PlaneChoice::default(),
            faces: Vec::new(),
            heal_tol: None,
            max_file_size: 1 << 30,
            occt: OcctRun::Unset,
            limits: Limits::default(),
        }
    }
}

/// Refuses what no reader should open: a path that is not a regular file, or one larger
/// than [`ImportOptions::max_file_size`].
pub(crate) fn check_file(path: &Path, opts: &ImportOptions) -> Result<(), ImportError> {
    let meta = std::fs::metadata(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if !meta.is_file() {
        return Err(ImportError::invalid(path, None, "not a regular file"));
    }
    if meta.len() > opts.max_file_size {
        return Err(ImportError::invalid(
            path,
            None,
            format!(
                "file is {} bytes, more than the limit of {} bytes (--limit file-bytes=N raises it)",
                meta.len(),
                opts.max_file_size
            ),
        ));
    }
    Ok(())
}

/// Reads the file at `path` with the reader its extension names.
pub fn read(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    let format = Format::from_path(path)?;
    check_file(path, opts)?;
    match format {
        Format::Dxf => dxf::read_dxf(path, opts),
        Format::Dwg => dxf::read_dwg(path, opts),
        Format::Svg => svg::read_svg(path, opts),
        #[cfg(feature = "occt")]
        Format::Step | Format::Iges => occt::read(path, opts),
        #[cfg(not(feature = "occt"))]
        Format::Step | Format::Iges => Err(ImportError::Unsupported {
            path: path.to_path_buf(),
            message: format!("no {format:?} reader in this build (feature `occt` is off)"),
        }),
    }
}

/// Input formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// AutoCAD DXF, ASCII or binary (`.dxf`).
    Dxf,
    /// AutoCAD DWG R11–2018 (`.dwg`).
    Dwg,
    /// SVG 1.1 (`.svg`).
    Svg,
    /// STEP AP203/AP214/AP242 (`.step`, `.stp`, `.p21`).
    Step,
    /// IGES (`.iges`, `.igs`).
    Iges,
}

/// Extensions and their formats.
pub const FORMATS: &[(&str, Format)] = &[
    ("dxf", Format::Dxf),
    ("dwg", Format::Dwg),
    ("svg", Format::Svg),
    ("step", Format::Step),
    ("stp", Format::Step),
    ("p21", Format::Step),
    ("iges", Format::Iges),
    ("igs", Format::Iges),
];

impl Format {
    /// The format of a path from its extension (case-insensitive); the error lists the
    /// known extensions.
    pub fn from_path(path: &Path) -> Result<Format, ImportError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext
            .as_deref()
            .and_then(|e| FORMATS.iter().find(|(x, _)| *x == e))
        {
            Some((_, f)) => Ok(*f),
            None => Err(ImportError::UnknownFormat {
                path: path.to_path_buf(),
                known: FORMATS
                    .iter()
                    .map(|(e, _)| format!(".{e}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }
}
