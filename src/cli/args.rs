//! Argument definitions. The help text, shell completions and the man page are generated
//! from these same definitions.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  qdconvert board.step --mcp 7 -o board.vtu
      mesh the board face of a STEP file at quadtree depth 7, write VTK
  qdconvert part.dxf -o part.msh
      automatic size: every edge resolved from its length and its gap to its neighbours, Gmsh 4.1 output
  qdconvert antenna.dxf --regions all --exterior 0.5 --fmcp 6 -o antenna.msh
      every closed region its own face, plus the air box around it
  qdconvert drawings/ --recursive --out-dir meshes --format vtu -j 2
      batch: every supported file below drawings/, converted in parallel
  qdconvert board.dxf --attrs sizes.toml --stats stats.json --report board.html -o board.msh
      per-entity sizes from a file, statistics as JSON, pictures as HTML
  qdconvert inspect board.step
      what the file holds, what healing would do, and the predicted mesh size";

/// `--version`'s long form: the version, and which Open CASCADE reads STEP and IGES.
fn long_version() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        #[cfg(feature = "occt")]
        let occt = format!(
            "STEP and IGES: Open CASCADE {} ({})",
            qdconvert_importers::occt::VERSION,
            qdconvert_importers::occt::ORIGIN
        );
        #[cfg(not(feature = "occt"))]
        let occt = "STEP and IGES: not built in (built without the `occt` feature)".to_string();
        format!("{}\n{occt}", env!("CARGO_PKG_VERSION"))
    })
}

#[derive(Parser, Debug)]
#[command(
    name = "qdconvert",
    version,
    long_version = long_version(),
    about = "Turn CAD files (STEP, IGES, DXF, DWG, SVG) into finite-element meshes (Gmsh .msh, VTK .vtu, .obj, glTF)",
    long_about = "Turn CAD files into finite-element meshes with the combined quadtree/Delaunay method: \
a 2:1-balanced quadtree refined to each entity's mesh control parameter (MCP, a depth), every cell \
triangulated on its own, every node and element classified on the model entity it lies on.\n\n\
Inputs: .step/.stp/.p21, .iges/.igs, .dxf, .dwg, .svg. Outputs (from the extension): .msh, .vtu, .pvtu, \
.obj, .gltf, .glb.\n\nSVG strokes become the area they paint by default (--strokes outline): a KiCad \
trace is copper.",
    after_help = EXAMPLES,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub convert: ConvertArgs,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Show what a file holds, what healing would do, and the predicted mesh size.
    Inspect(Box<InspectArgs>),
    /// Print a shell completion script.
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Write the man page (qdconvert.1) into a directory.
    Man {
        /// Directory to write into.
        #[arg(default_value = ".")]
        dir: PathBuf,
    },
}

#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The file to inspect.
    pub input: PathBuf,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// Input files or directories.
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output file (one input); the format follows its extension.
    #[arg(short, long, value_name = "OUTPUT", conflicts_with = "out_dir")]
    pub output: Option<PathBuf>,
    /// Output directory (any number of inputs): DIR/<input stem>.<format>.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Output format with --out-dir: msh, vtu, pvtu, obj, gltf or glb [default: msh].
    #[arg(long, value_name = "EXT", requires = "out_dir")]
    pub format: Option<String>,
    /// Descend into directories given as inputs.
    #[arg(short, long)]
    pub recursive: bool,
    /// Follow symbolic links met while walking input directories (by default they are
    /// skipped and named on stderr).
    #[arg(long)]
    pub follow_symlinks: bool,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub write: WriteArgs,
    /// Write statistics as JSON (keys in the README).
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// Write the heal report as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub heal_report: Option<PathBuf>,
    /// Draw the mesh (by physical group and by quality), the quality histogram and the
    /// statistics: .svg, .png or .html.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Threads [default: all cores].
    #[arg(short = 'j', long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bars and no summary lines; errors are still printed.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Options that decide the model and its mesh (shared by conversion and inspect).
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// MCP of every face as a quadtree depth (edges and vertices inherit it).
    #[arg(long, value_name = "N", help_heading = "Mesh size")]
    pub mcp: Option<u8>,
    /// MCP of every face as a cell size in model units (eq. 2.1).
    #[arg(
        long,
        value_name = "LENGTH",
        conflicts_with = "mcp",
        help_heading = "Mesh size"
    )]
    pub mcp_size: Option<f64>,
    /// MCP of every vertex (depth).
    #[arg(long, value_name = "N", help_heading = "Mesh size")]
    pub vmcp: Option<u8>,
    /// MCP of every edge (depth).
    #[arg(long, value_name = "N", help_heading = "Mesh size")]
    pub emcp: Option<u8>,
    /// MCP of every face (depth); same as --mcp.
    #[arg(long, value_name = "N", conflicts_with_all = ["mcp", "mcp_size"], help_heading = "Mesh size")]
    pub fmcp: Option<u8>,
    /// Deepest quadtree level [default: 24].
    #[arg(long, value_name = "N", help_heading = "Mesh size")]
    pub max_depth: Option<u8>,
    /// Refuse a mesh predicted to have more than N triangles (or nodes), before it is made
    /// [default: the memory available / 160 bytes].
    #[arg(long, value_name = "N", help_heading = "Mesh size")]
    pub max_elements: Option<usize>,
    /// Per-entity attributes (MCP, merge tolerance, physical name, remove) from a TOML file.
    #[arg(long, value_name = "FILE.toml", help_heading = "Mesh size")]
    pub attrs: Option<PathBuf>,
    /// Also mesh the air around the model, as its own region; MARGIN is the space added on
    /// each side as a fraction of the model's size [default when given: 0.25].
    #[arg(long, value_name = "MARGIN", num_args = 0..=1, default_missing_value = "0.25", help_heading = "Regions")]
    pub exterior: Option<f64>,
    /// Merge tolerance m_t in [0, 0.5) (thesis §2.1.3, eq. 2.3): nodes closer than m_t
    /// cell sides merge on the partition, before triangulation. With the default
    /// --merge-mode warp a cell corner moves onto a nearby curve crossing or model vertex
    /// and the boundary stays on the curves [default: 0.3; per entity: merge_tol in
    /// --attrs].
    #[arg(long, value_name = "M_T", help_heading = "Quality")]
    pub merge: Option<f64>,
    /// The plain method: no merging (the thesis's figures without merges).
    #[arg(long, conflicts_with = "merge", help_heading = "Quality")]
    pub no_merge: bool,
    /// How nodes merge: warp (cell corners move onto the boundary nodes; the boundary stays
    /// exact) or snap (the thesis's Fig. 2.18: crossings and model vertices move onto cell
    /// corners; the boundary moves by up to m_t cell sides).
    #[arg(long, value_enum, default_value_t = MergeModeArg::Warp, help_heading = "Quality")]
    pub merge_mode: MergeModeArg,
    /// Refine the leaves whose triangles have an angle below DEG degrees, by Delaunay
    /// refinement inside the cell (Steiner points; cell sides and chords split for both
    /// neighbours); angles at sharp corners of the drawing stay; 0 turns it off [default:
    /// 20].
    #[arg(long, value_name = "DEG", help_heading = "Quality")]
    pub min_angle: Option<f64>,
    /// Delaunay refinement with Triangle-like bounds: --min-angle 28 unless given (cells
    /// refined as quality meshers do; thesis §2.1.2.2).
    #[arg(long, help_heading = "Quality")]
    pub refine: bool,
    /// Largest triangle area, in the drawing's units squared: larger triangles are refined,
    /// and cells are kept no wider than 8 sides of the equilateral triangle of this area
    /// (eq. 2.2), so the bound holds everywhere.
    #[arg(long, value_name = "A", help_heading = "Quality")]
    pub max_area: Option<f64>,
    /// Largest triangle area as a fraction of its cell's area (thesis Fig. 3.25: 0.1).
    #[arg(long, value_name = "R", help_heading = "Quality")]
    pub rel_area: Option<f64>,
    /// Size grading G > 1: cells grow away from finer cells by at most a factor G per
    /// cell (1.2: slowly; from about 1.7 on no more than the quadtree's 2:1 balance gives).
    /// More cells and triangles, no abrupt size jumps next to small features.
    #[arg(long, value_name = "G", help_heading = "Quality")]
    pub grading: Option<f64>,
    /// Keep every cell's own triangles: no local remeshing across cell sides of the
    /// triangles still below --min-angle after the cells' refinement.
    #[arg(long, help_heading = "Quality")]
    pub no_repair: bool,
    /// After meshing, collapse edges of triangles whose quality Q is below Q_T (a clean-up
    /// on the finished mesh; model vertices never move) [default when given: 0.3].
    #[arg(long, value_name = "Q_T", num_args = 0..=1, default_missing_value = "0.3", help_heading = "Quality")]
    pub cleanup: Option<f64>,
    /// Element order: 1 (linear) or 2 (6-node triangles and 3-node lines, mid-edge nodes
    /// on the exact curves; .obj and glTF stay linear).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2), help_heading = "Quality")]
    pub order: u8,
    /// Check the mesh with the invariant checker before writing it (conformity, curve
    /// chains, areas, face topology); a failure is an internal error.
    #[arg(long, help_heading = "Quality")]
    pub check: bool,
    /// MCP of the exterior region (depth) with --exterior.
    #[arg(
        long,
        value_name = "N",
        requires = "exterior",
        help_heading = "Regions"
    )]
    pub exterior_mcp: Option<u8>,
    /// Which closed regions are faces: evenodd (a plate's holes are holes) or all (every
    /// region its own face, for multi-material models).
    #[arg(long, value_enum, default_value_t = RegionsArg::Evenodd, help_heading = "Regions")]
    pub regions: RegionsArg,
    /// STEP/IGES: the plane to mesh: auto (the largest planar faces), z=VALUE, or
    /// X,Y,Z,NX,NY,NZ (a point and a normal; solids are cut by it).
    #[arg(
        long,
        value_name = "PLANE",
        default_value = "auto",
        help_heading = "Input"
    )]
    pub plane: String,
    /// STEP/IGES: faces to keep, by index or name, comma separated.
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        help_heading = "Input"
    )]
    pub faces: Vec<String>,
    /// Healing tolerance in model units [default: derived from the drawing].
    #[arg(long, value_name = "T", help_heading = "Input")]
    pub heal_tol: Option<f64>,
    /// SVG: what strokes become.
    #[arg(long, value_enum, default_value_t = StrokesArg::Outline, help_heading = "Input")]
    pub strokes: StrokesArg,
    /// SVG: pixels per inch for px and unitless lengths.
    #[arg(
        long,
        value_name = "DPI",
        default_value_t = 96.0,
        help_heading = "Input"
    )]
    pub dpi: f64,
    /// Layers whose closed loops cut holes (comma separated).
    #[arg(
        long,
        value_name = "LAYERS",
        value_delimiter = ',',
        help_heading = "Input"
    )]
    pub hole_layers: Vec<String>,
    /// Layers whose closed loops are faces marked for removal, e.g. DRILL (comma separated).
    #[arg(
        long,
        value_name = "LAYERS",
        value_delimiter = ',',
        help_heading = "Input"
    )]
    pub remove_layers: Vec<String>,
    /// Layers left out entirely (comma separated).
    #[arg(
        long,
        value_name = "LAYERS",
        value_delimiter = ',',
        help_heading = "Input"
    )]
    pub ignore_layers: Vec<String>,
    /// STEP/IGES: stop the Open CASCADE worker reading a file after this many seconds
    /// [default: 600].
    #[arg(long, value_name = "SECONDS", help_heading = "Input")]
    pub occt_timeout: Option<f64>,
    /// STEP/IGES: limit the Open CASCADE worker's address space to this many MiB (a read
    /// that needs more fails for that file only) [default: no limit].
    #[arg(long, value_name = "MIB", help_heading = "Input")]
    pub occt_memory: Option<u64>,
    /// Raise (or lower) a budget on what a file produces: NAME=N with NAME one of
    /// insert-entities, curves, svg-entity-bytes, dashes, crossings, pair-tests, file-bytes
    /// (defaults in the README's Limits); repeatable.
    #[arg(long = "limit", value_name = "NAME=N", help_heading = "Input")]
    pub limits: Vec<String>,
    /// Close cracks between faces narrower than the merge distance of their cells (two
    /// squares drawn a hair apart become faces sharing an edge, thesis 3.7) by healing again
    /// with the snap tolerance raised to the crack's width.
    #[arg(long, help_heading = "Input")]
    pub close_cracks: bool,
    /// Keep every vertex of chains of short straight segments (by default a run of at least
    /// 4 segments turning at most 25 degrees at each vertex becomes one polyline edge, so
    /// the mesh follows the curve's shape, not its segment lengths).
    #[arg(long, help_heading = "Input")]
    pub keep_vertices: bool,
    /// Split the mesh into N subdomains along quadtree cell sides (flat interfaces).
    #[arg(long, value_name = "N", default_value_t = 1, help_heading = "Output")]
    pub partitions: u32,
}

/// Writer options.
#[derive(Args, Debug, Clone)]
pub struct WriteArgs {
    /// Binary output (.msh; .vtu is binary by default).
    #[arg(long, conflicts_with = "ascii", help_heading = "Output")]
    pub binary: bool,
    /// Text output (.vtu: inline ASCII arrays).
    #[arg(long, help_heading = "Output")]
    pub ascii: bool,
    /// Gmsh file version.
    #[arg(long, value_enum, default_value_t = MshVersionArg::V41, help_heading = "Output")]
    pub msh_version: MshVersionArg,
    /// Coordinates: 2d (the model plane) or 3d (mapped back through the STEP/IGES plane).
    #[arg(long, value_enum, default_value_t = CoordsArg::D2, help_heading = "Output")]
    pub coords: CoordsArg,
    /// .vtu: also write the line elements along model curves.
    #[arg(long, help_heading = "Output")]
    pub vtk_lines: bool,
    /// .msh: write every element, also those in no physical group (Gmsh's Mesh.SaveAll);
    /// by default, as Gmsh, only elements in a physical group are written.
    #[arg(long, help_heading = "Output")]
    pub save_all: bool,
    /// Write coordinates in this unit (the file must state its own; meshing is in mm).
    #[arg(long, value_enum, conflicts_with = "scale", help_heading = "Output")]
    pub unit: Option<UnitArg>,
    /// Multiply the written coordinates by F (a unitless output), e.g. 0.001 for mm -> m.
    #[arg(long, value_name = "F", value_parser = positive_factor, help_heading = "Output")]
    pub scale: Option<f64>,
    /// .gltf: binary buffer in a .bin file beside it instead of embedded.
    #[arg(long, help_heading = "Output")]
    pub gltf_sidecar: bool,
    /// Rename outputs into place without syncing them to the disk first: still never a
    /// partial file, but a system crash may lose the new files (for batches of small files,
    /// where syncing can take longer than meshing).
    #[arg(long, help_heading = "Output")]
    pub no_sync: bool,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MergeModeArg {
    /// Cell corners move onto nearby boundary nodes; the boundary stays exact.
    Warp,
    /// Boundary nodes move onto nearby cell corners (thesis Fig. 2.18).
    Snap,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RegionsArg {
    /// Even-odd nesting of closed loops (or the file's own filled regions).
    Evenodd,
    /// Every bounded region its own face.
    All,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrokesArg {
    /// A stroke becomes the region it paints (width, caps, joins).
    Outline,
    /// A stroke keeps its centre curve, as an edge.
    Centerline,
    /// Strokes are ignored.
    Ignore,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MshVersionArg {
    /// 4.1
    #[value(name = "4.1")]
    V41,
    /// 2.2
    #[value(name = "2.2")]
    V22,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitArg {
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

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum CoordsArg {
    /// The model's plane.
    #[value(name = "2d")]
    D2,
    /// 3D through the source plane.
    #[value(name = "3d")]
    D3,
}

/// A positive finite factor (`--scale`).
fn positive_factor(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 => Ok(f),
        Ok(_) => Err("the factor must be a positive finite number".into()),
        Err(e) => Err(e.to_string()),
    }
}
