//! The bridge to the C++ side (`importers/cpp/occt_bridge.{hxx,cxx}`).
//!
//! The bridge is deliberately coarse: C++ reads, heals and explores the model and hands
//! back plain data (faces with their wires as edge indices, one edge's exact curve at a
//! time, the edges of a plane section). Every function that can throw is declared with a
//! `Result`: the C++ side's `rust::behavior::trycatch` turns `Standard_Failure` (OCCT's
//! exceptions, including the ones `OSD::SetSignal` makes from access violations),
//! `std::exception` and anything else into an `Err` carrying the exception's type and
//! message. Nothing here aborts on bad input; what OCCT cannot survive (a crash the signal
//! handler cannot turn into an exception) is isolated by [`super::read_isolated`].

#[cxx::bridge(namespace = "qdc")]
pub(crate) mod bridge {
    /// A 3D point or direction.
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    struct V3 {
        x: f64,
        y: f64,
        z: f64,
    }

    /// What to read and how to heal it.
    #[derive(Debug)]
    struct ReadParams {
        /// The file (UTF-8 path).
        path: String,
        /// IGES (true) or STEP (false).
        iges: bool,
        /// Sewing and fixing tolerance in millimetres; used when `has_heal_tol`.
        heal_tol: f64,
        /// Whether `heal_tol` overrides the file's own tolerance.
        has_heal_tol: bool,
    }

    /// Source context of a face or an edge.
    #[derive(Clone, Debug, Default)]
    struct MetaInfo {
        /// Source entity kind (`ADVANCED_FACE`, `IGES 144`), empty when unknown.
        kind: String,
        /// Source entity label (`#123`, `D45`), empty when unknown.
        source_id: String,
        /// XCAF name, empty when none.
        name: String,
        /// First XCAF layer, empty when none.
        layer: String,
        /// Number of XCAF layers (a warning names faces on more than one).
        layer_count: u32,
        /// Whether `color` is set.
        has_color: bool,
        /// sRGB colour.
        color: [u8; 3],
    }

    /// One edge of a wire, in wire order.
    #[derive(Clone, Copy, Debug)]
    struct LoopEdge {
        /// Index of the edge (into the model's edge map, 0-based).
        edge: u32,
        /// Whether the wire runs the edge against its curve.
        reversed: bool,
    }

    /// One wire of a face.
    #[derive(Clone, Debug)]
    struct LoopInfo {
        /// Edges in wire order, degenerated edges and seams left out.
        edges: Vec<LoopEdge>,
        /// Whether this is the face's outer wire.
        outer: bool,
        /// Degenerated edges left out.
        degenerated: u32,
        /// Seam edges (the same edge twice in one wire) left out.
        seams: u32,
        /// Whether `BRepTools_WireExplorer` could not order the wire (stored order kept).
        unordered: bool,
    }

    /// One face of the healed model.
    #[derive(Clone, Debug)]
    struct FaceInfo {
        /// Surface kind (`plane`, `B-spline surface`, `cylinder`...).
        surface: String,
        /// Whether the surface is a plane or flat within `tolerance`.
        planar: bool,
        /// Whether it is flat without being a plane (a flat B-spline surface).
        flat_by_fit: bool,
        /// A point of the face's plane (when planar).
        origin: V3,
        /// The plane's unit normal (when planar; sign not significant).
        normal: V3,
        /// Area, square millimetres.
        area: f64,
        /// Centre of area.
        centroid: V3,
        /// Largest tolerance of the face and its edges and vertices.
        tolerance: f64,
        /// Wires, the outer one first.
        loops: Vec<LoopInfo>,
        /// Source context.
        meta: MetaInfo,
        /// Empty, or why the face could not be explored (it is then skipped).
        error: String,
    }

    /// An edge that bounds no face (wireframe geometry).
    #[derive(Clone, Debug)]
    struct FreeEdge {
        /// Index of the edge.
        edge: u32,
        /// Source context.
        meta: MetaInfo,
    }

    /// A count of one kind of repair.
    #[derive(Clone, Debug)]
    struct FixCount {
        /// What was done (OCCT's message text, or the sewing step).
        what: String,
        /// How many times.
        count: u32,
    }

    /// The whole model after reading and healing.
    #[derive(Clone, Debug)]
    struct ModelInfo {
        /// Faces, in exploration order (the face index of `ImportOptions::faces`).
        faces: Vec<FaceInfo>,
        /// Edges that bound no face.
        free_edges: Vec<FreeEdge>,
        /// Notes from reading and healing.
        warnings: Vec<String>,
        /// Repairs made by sewing and ShapeFix.
        fixes: Vec<FixCount>,
        /// The file's stated tolerance (STEP uncertainty, IGES resolution) in mm, or < 0.
        file_tolerance: f64,
        /// The tolerance used for sewing and fixing, mm.
        heal_tolerance: f64,
        /// Length unit names the file states (empty when none).
        unit: String,
        /// Diagonal of the model's bounding box, mm (0 when empty).
        diagonal: f64,
        /// Root shapes transferred.
        roots: u32,
        /// Solids, shells, faces and edges in the healed model.
        solids: u32,
        /// Shells.
        shells: u32,
        /// Number of distinct edges.
        edges: u32,
    }

    /// Kind of an exact curve.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    #[repr(u8)]
    enum CurveKind {
        /// A degenerated edge (a point): no curve.
        Degenerate,
        /// Straight segment from `p0` to `p1`.
        Line,
        /// `center + r1 (cos t xdir + sin t ydir)`, t in [first, last].
        Circle,
        /// `center + r1 cos t xdir + r2 sin t ydir`, t in [first, last].
        Ellipse,
        /// Non-periodic B-spline trimmed to the edge: `degree`, `poles`, `weights`, `knots`.
        BSpline,
    }

    /// The exact 3D curve of one edge, placed (its location applied).
    #[derive(Clone, Debug)]
    struct CurveInfo {
        /// Kind.
        kind: CurveKind,
        /// Parameter range of the edge.
        first: f64,
        /// End of the parameter range.
        last: f64,
        /// Point at `first`.
        p0: V3,
        /// Point at `last`.
        p1: V3,
        /// Circle/ellipse centre.
        center: V3,
        /// Circle/ellipse x axis (major axis).
        xdir: V3,
        /// Circle/ellipse y axis.
        ydir: V3,
        /// Radius or major radius.
        r1: f64,
        /// Minor radius.
        r2: f64,
        /// B-spline degree.
        degree: u32,
        /// B-spline poles, x y z flattened.
        poles: Vec<f64>,
        /// B-spline weights (empty when not rational).
        weights: Vec<f64>,
        /// B-spline flat knot vector (`poles + degree + 1` values).
        knots: Vec<f64>,
        /// Edge tolerance.
        tolerance: f64,
        /// Non-empty when OCCT converted the curve: the original kind.
        converted_from: String,
        /// When converted by approximation, its error bound; 0 for an exact conversion.
        approx_error: f64,
        /// Source context of the edge.
        meta: MetaInfo,
    }

    /// A plane found through a set of edges.
    #[derive(Clone, Copy, Debug)]
    struct PlaneFit {
        /// Whether one plane holds all the edges within the tolerance.
        found: bool,
        /// A point of it.
        origin: V3,
        /// Its unit normal.
        normal: V3,
    }

    unsafe extern "C++" {
        include!("qdconvert-importers/cpp/occt_bridge.hxx");

        /// A read and healed model (OCCT shapes and the edge index map).
        type Model;

        /// Once per process: OCCT signal handlers for access violations (SIGSEGV, SIGBUS,
        /// SIGILL, SIGFPE, SIGSYS; SIGINT, SIGHUP and SIGQUIT keep their handlers), and
        /// OCCT's console printers removed. With `quiet_stdout`, C++ `std::cout` goes to
        /// standard error (the worker keeps standard output for its answer).
        fn init_occt(quiet_stdout: bool);

        /// Reads and heals a STEP or IGES file.
        fn read_model(params: &ReadParams) -> Result<UniquePtr<Model>>;

        /// Faces, free edges, tolerances and the repair counts (the faces' edges are added
        /// to the model's edge map).
        fn model_info(model: Pin<&mut Model>) -> Result<ModelInfo>;

        /// The exact curve of edge `edge` (an edge with curves on surfaces only gets its 3D
        /// curve built).
        fn edge_curve(model: Pin<&mut Model>, edge: u32) -> Result<CurveInfo>;

        /// Cuts the model's faces, shells and solids with a plane; returns the indices of
        /// the section edges (new ones are added to the model's edge map) and appends any
        /// warnings of the boolean operation to `warnings`.
        fn section(
            model: Pin<&mut Model>,
            origin: V3,
            normal: V3,
            warnings: &mut Vec<String>,
        ) -> Result<Vec<u32>>;

        /// The plane through the given edges, within `tol`.
        fn fit_plane(model: &Model, edges: &[u32], tol: f64) -> Result<PlaneFit>;
    }
}

pub(crate) use bridge::*;
