//! Mesh reports: pictures of a [`Mesh`] that people would rather look at than read
//! (the `--report FILE.svg|png|html` of the command).
//!
//! A report shows, like the figures of thesis chapter 3:
//!
//! 1. the mesh with its triangles filled by physical group (a surface's first physical
//!    group; a surface without one is its own legend entry), thin triangle edges and the
//!    model curves (line elements) in bold on top, with a legend of the group names;
//! 2. the same mesh coloured by the quality Q of thesis eq. 3.1, in 20 classes of 0.05
//!    (viridis, with a colour bar);
//! 3. the histogram of Q: 20 bins of width 0.05 over [0, 1], with the quadtree template
//!    qualities 0.6928, 0.8660 and 0.9897 (thesis Fig. 3.2) marked;
//! 4. the statistics table handed in by the caller ([`ReportInput::table`]).
//!
//! The mesh is fitted to two 560 × 560 pixel views, aspect ratio kept, y up.
//!
//! # Formats
//!
//! Chosen by the file extension (case-insensitive; see [`ReportFormat`]):
//! - `.svg`: written by hand. One `<path>` per colour (the outline of the union of its
//!   triangles, see `paths`), coordinates as integers in tenths of a pixel.
//! - `.png`: that SVG rendered in-process by resvg at one pixel per SVG pixel
//!   (1200 pixels wide), text in the built-in DejaVu Sans.
//! - `.html`: one self-contained page: the pictures as inline SVG, the table as HTML; no
//!   script, no external resource.
//!
//! # Guarantees
//!
//! - **Deterministic**: the same input gives the same bytes, on every run and machine.
//! - **Bounded size**: above 20 000 triangles the triangle edges are left out; a view
//!   whose fill outlines would exceed 1 MB of path data is drawn as an embedded
//!   560 × 560 raster instead (in the quality view each pixel shows the worst Q touching
//!   it). Either is said in the picture. So the SVG of any mesh stays near or below
//!   2.5 MB plus its model curves (whose path is rounded to the view grid, so it grows
//!   with their drawn length, not their element count). Measured (tests `report_large`,
//!   `report_huge`, debug build): a regular grid of 10^6 triangles gives a 7 kB SVG,
//!   the same grid with moved nodes (every neighbour a different Q class) 0.3 MB, each
//!   in 0.7 s; 10^7 triangles take 5 s and 0.2 MB, with a working memory of about
//!   half the mesh's own size.
//! - **Atomic**: the file is written to a temporary file in its directory, synced and
//!   renamed over the destination; on failure the destination is left as it was.
//! - **No panics**: a mesh whose vectors disagree in length, whose elements name missing
//!   nodes or whose used nodes are not finite is a [`ReportError::InconsistentMesh`];
//!   anything else is drawn. Bad triangles are what a report is for: inverted and
//!   degenerate triangles are drawn as they are, a NaN quality counts as Q = 0.
//! - **Empty meshes are drawn, not refused**: a mesh without triangles gives a report that
//!   says "no triangles" in both views and the histogram, still with its model curves
//!   and the table, because a run that removed every face is exactly when one wants to
//!   see the numbers.

mod colour;
mod html;
mod paths;
mod png;
mod scene;
mod svg;

use std::path::{Path, PathBuf};

use qdconvert_exporters::Mesh;

pub use svg::{EDGE_LIMIT, VIEW_PATH_BUDGET, VIEW_PX, WIDTH};

/// What a report shows.
#[derive(Clone, Debug)]
pub struct ReportInput<'a> {
    /// The mesh to draw.
    pub mesh: &'a Mesh,
    /// Title at the top (e.g. the input file name).
    pub title: String,
    /// Statistics rows, `(quantity, value)`, shown in this order as given.
    pub table: Vec<(String, String)>,
}

/// A report file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ReportFormat {
    /// Scalable vector graphics.
    Svg,
    /// Portable network graphics, rendered from the SVG.
    Png,
    /// A self-contained HTML page with inline SVG.
    Html,
}

impl ReportFormat {
    /// Every format, in the order the error message lists them.
    pub const ALL: [ReportFormat; 3] = [ReportFormat::Svg, ReportFormat::Png, ReportFormat::Html];

    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ReportFormat::Svg => "svg",
            ReportFormat::Png => "png",
            ReportFormat::Html => "html",
        }
    }

    /// The format of an extension (without the dot, any case).
    pub fn from_extension(ext: &str) -> Option<ReportFormat> {
        ReportFormat::ALL
            .into_iter()
            .find(|f| f.extension().eq_ignore_ascii_case(ext))
    }

    /// The format of a path, from its extension.
    ///
    /// ```
    /// use qdconvert::report::{ReportError, ReportFormat};
    /// assert_eq!(ReportFormat::from_path("a/mesh.PNG".as_ref()).unwrap(), ReportFormat::Png);
    /// let e = ReportFormat::from_path("mesh.pdf".as_ref()).unwrap_err();
    /// assert!(matches!(e, ReportError::UnknownFormat { .. }));
    /// assert!(e.to_string().contains(".svg, .png, .html"));
    /// ```
    pub fn from_path(path: &Path) -> Result<ReportFormat, ReportError> {
        let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
        ext.as_deref()
            .and_then(ReportFormat::from_extension)
            .ok_or_else(|| ReportError::UnknownFormat {
                path: path.to_path_buf(),
                extension: ext.unwrap_or_default(),
            })
    }

    /// The known extensions, as the error message lists them: `.svg, .png, .html`.
    pub fn known_extensions() -> String {
        ReportFormat::ALL
            .iter()
            .map(|f| format!(".{}", f.extension()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The path's extension names no report format.
    ///
    /// ```
    /// use qdconvert::report::{write_report, ReportError, ReportInput};
    /// let mesh = qdconvert_exporters::Mesh::default();
    /// let input = ReportInput { mesh: &mesh, title: "t".into(), table: vec![] };
    /// let e = write_report(&input, "report.jpg".as_ref()).unwrap_err();
    /// assert!(matches!(e, ReportError::UnknownFormat { ref extension, .. } if extension == "jpg"));
    /// ```
    #[error(
        "cannot write report {}: unknown extension {}; known extensions: {}",
        path.display(),
        if extension.is_empty() { "(none)".to_string() } else { format!("\".{extension}\"") },
        ReportFormat::known_extensions()
    )]
    UnknownFormat {
        /// The path asked for.
        path: PathBuf,
        /// Its extension without the dot (empty when it has none).
        extension: String,
    },
    /// Reading or writing a file failed.
    ///
    /// ```
    /// use qdconvert::report::{write_report, ReportError, ReportInput};
    /// let mesh = qdconvert_exporters::Mesh::default();
    /// let input = ReportInput { mesh: &mesh, title: "t".into(), table: vec![] };
    /// let e = write_report(&input, "/nonexistent/dir/report.svg".as_ref()).unwrap_err();
    /// assert!(matches!(e, ReportError::Io { .. }));
    /// assert!(e.to_string().contains("/nonexistent/dir/report.svg"));
    /// ```
    #[error("cannot write report {}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The mesh breaks an invariant the drawing relies on (a bug in its producer).
    ///
    /// ```
    /// use qdconvert::report::{render, ReportError, ReportFormat, ReportInput};
    /// let mut mesh = qdconvert_exporters::Mesh::default();
    /// mesh.triangles.push([0, 1, 2]); // no nodes, no per-triangle data
    /// let input = ReportInput { mesh: &mesh, title: "t".into(), table: vec![] };
    /// let e = render(&input, ReportFormat::Svg).unwrap_err();
    /// assert!(matches!(e, ReportError::InconsistentMesh(_)));
    /// ```
    #[error("cannot draw the mesh: {0}")]
    InconsistentMesh(String),
    /// The PNG renderer failed on the report's own SVG (a bug: please report it).
    #[error("internal error while rendering the report (please report): {0}")]
    Render(String),
}

/// The report in the given format, as bytes.
pub fn render(input: &ReportInput<'_>, format: ReportFormat) -> Result<Vec<u8>, ReportError> {
    match format {
        ReportFormat::Svg => svg::document(input, true).map(String::into_bytes),
        ReportFormat::Html => html::document(input).map(String::into_bytes),
        ReportFormat::Png => png::render(&svg::document(input, true)?),
    }
}

/// Writes the report to `path`, in the format its extension names; returns the files
/// written (the one file, for every format so far).
///
/// The format is checked before anything is drawn, and the file is replaced atomically.
pub fn write_report(input: &ReportInput<'_>, path: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let format = ReportFormat::from_path(path)?;
    let bytes = render(input, format)?;
    write_atomic(path, &bytes)?;
    Ok(vec![path.to_path_buf()])
}

/// Writes `bytes` to `path` with the exporters' atomic writer (a temporary file beside it,
/// synced and renamed over it; new files get the umask's permissions, a replaced file keeps
/// its own).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    qdconvert_exporters::write_atomic(path, bytes).map_err(|e| ReportError::Io {
        path: path.to_path_buf(),
        source: match e {
            qdconvert_exporters::ExportError::Io { source, .. } => source,
            other => std::io::Error::other(other.to_string()),
        },
    })
}
