//! The topological model D = {G, T, A} (thesis §1.1): geometry, topology and attributes.
//!
//! * **G** — exact curves from `qdconvert-geom`, shared by reference: an [`Edge`] is a
//!   parameter interval `[t0, t1]` of one curve in [`Model::curves`], so splitting an
//!   edge never rewrites its curve.
//! * **T** — vertices, edges and faces. A face has one outer loop, any number of hole
//!   loops, and embedded (dangling or isolated) edges and vertices inside it; an edge may be
//!   shared by two faces (non-manifold models, thesis §1.5).
//! * **A** — per-entity [`Attrs`]: mesh control parameter (MCP, §2.1.1.2, as a depth or as a
//!   length converted by eq. 2.1), merge tolerance (§2.1.3, in [0, 0.5)), physical name, and
//!   a remove flag (holes and mounting holes, §3.5); plus refinement requests at points.
//!
//! [`ModelBuilder::build`] validates everything the engine relies on and returns typed
//! errors: non-finite coordinates, invalid curves, edges whose curve does not reach their
//! end vertices, zero-length edges, loops that do not close, and edges that cross away from
//! a shared vertex. After a successful build every outer loop runs counter-clockwise and
//! every hole clockwise, so a face always lies on the left of its oriented loop edges.

use qdconvert_geom::{BBox, Curve, P2};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Index of a vertex in [`Model::vertices`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct VertexId(pub u32);
/// Index of an edge in [`Model::edges`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EdgeId(pub u32);
/// Index of a face in [`Model::faces`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct FaceId(pub u32);
/// Index of a curve in [`Model::curves`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct CurveId(pub u32);

/// A mesh control parameter (thesis §2.1.1.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Mcp {
    /// A quadtree depth: cells touching the entity are at least this deep.
    Depth(u8),
    /// A length: cells touching the entity are at most this wide; converted with eq. 2.1,
    /// `MCP = ⌈log2(L_r / L_mcp)⌉`, where `L_r` is the root cell side.
    Length(f64),
}

impl Mcp {
    /// The depth this MCP asks for in a root cell of side `root_side` (eq. 2.1), clamped to
    /// `[0, max_depth]`.
    pub fn depth(self, root_side: f64, max_depth: u8) -> u8 {
        match self {
            Mcp::Depth(d) => d.min(max_depth),
            Mcp::Length(l) => {
                if !(l > 0.0) || !l.is_finite() {
                    return 0;
                }
                let d = (root_side / l).log2().ceil();
                if d <= 0.0 {
                    0
                } else if d >= max_depth as f64 {
                    max_depth
                } else {
                    d as u8
                }
            }
        }
    }
}

/// Attributes of one topological entity.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Attrs {
    /// Mesh control parameter; `None` is 0 (thesis default), before inheritance.
    pub mcp: Option<Mcp>,
    /// Merge tolerance m_t in [0, 0.5) (§2.1.3); `None` uses the run's global value.
    pub merge_tol: Option<f64>,
    /// Physical group name.
    pub physical: Option<String>,
    /// Faces only: produce no triangles for this face (a hole that is part of the model).
    pub remove: bool,
    /// Faces only: the largest triangle area in this face, model units squared (the
    /// per-face `--max-area`; the smaller of the two applies).
    #[serde(default)]
    pub max_area: Option<f64>,
}

/// Where an entity came from, for selectors and reports.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Origin {
    /// Source layer.
    pub layer: Option<String>,
    /// Source name.
    pub name: Option<String>,
    /// Source entity labels (`LINE #1F`), several when healing merged entities.
    pub sources: Vec<String>,
}

/// A model vertex.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vertex {
    /// Position, model units.
    pub pos: P2,
    /// Attributes.
    pub attrs: Attrs,
    /// Source context.
    pub origin: Origin,
}

/// A model edge: the part `[t0, t1]` (`t0 < t1`) of a curve, running from `start` (at `t0`)
/// to `end` (at `t1`). `start == end` for a closed curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// The underlying curve.
    pub curve: CurveId,
    /// Start parameter.
    pub t0: f64,
    /// End parameter.
    pub t1: f64,
    /// Vertex at `t0`.
    pub start: VertexId,
    /// Vertex at `t1`.
    pub end: VertexId,
    /// Attributes.
    pub attrs: Attrs,
    /// Source context.
    pub origin: Origin,
}

/// An oriented edge use in a loop: the edge run forward (`t0 → t1`) or backward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Use {
    /// The edge.
    pub edge: EdgeId,
    /// True when the loop runs the edge from `start` to `end`.
    pub forward: bool,
}

/// A closed chain of edge uses.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Loop {
    /// Edge uses in order; the end vertex of each is the start vertex of the next.
    pub uses: Vec<Use>,
}

/// A model face.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Face {
    /// Outer boundary, counter-clockwise after validation.
    pub outer: Loop,
    /// Holes, clockwise after validation.
    pub holes: Vec<Loop>,
    /// Edges inside the face that bound nothing (dangling or embedded curves).
    pub embedded_edges: Vec<EdgeId>,
    /// Isolated vertices inside the face.
    pub embedded_vertices: Vec<VertexId>,
    /// Attributes.
    pub attrs: Attrs,
    /// Source context.
    pub origin: Origin,
}

/// What lies on one side of an edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Side {
    /// Outside every face.
    Exterior,
    /// Inside a face.
    Face(FaceId),
}

/// A request to refine around a point in space (not a model vertex).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefinePoint {
    /// Where.
    pub at: P2,
    /// How fine.
    pub mcp: Mcp,
}

/// A validated model. Build one with [`ModelBuilder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Curves the edges run along.
    pub curves: Vec<Curve>,
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Edges.
    pub edges: Vec<Edge>,
    /// Faces.
    pub faces: Vec<Face>,
    /// Refinement requests at points in space.
    pub refine_points: Vec<RefinePoint>,
    /// For each edge: what lies on its left and on its right (in its parameter direction).
    pub sides: Vec<[Side; 2]>,
}

/// Why a model is not valid. Every variant names the entity and the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A coordinate or parameter is NaN or infinite.
    #[error("{what} is not finite: {value}")]
    NonFinite {
        /// The entity.
        what: String,
        /// The value.
        value: String,
    },
    /// A curve's own definition is inconsistent.
    #[error("curve {curve}: {message}")]
    InvalidCurve {
        /// Curve index.
        curve: u32,
        /// What is wrong.
        message: String,
    },
    /// An id refers to nothing.
    #[error("{what} refers to {target}, which does not exist")]
    UnknownId {
        /// The referring entity.
        what: String,
        /// The missing target.
        target: String,
    },
    /// An edge whose curve does not start or end at its vertices.
    #[error("edge {edge}: curve {end} point {curve_point} is {distance:e} from vertex {vertex} at {vertex_pos}")]
    EndpointMismatch {
        /// Edge index.
        edge: u32,
        /// "start" or "end".
        end: &'static str,
        /// The curve's point.
        curve_point: P2,
        /// The vertex.
        vertex: u32,
        /// The vertex position.
        vertex_pos: P2,
        /// Their distance.
        distance: f64,
    },
    /// An edge of (practically) zero length.
    #[error("edge {edge} has zero length ({length:e}) between {a} and {b}")]
    ZeroLength {
        /// Edge index.
        edge: u32,
        /// Its length.
        length: f64,
        /// Start.
        a: P2,
        /// End.
        b: P2,
    },
    /// A bad parameter interval.
    #[error("edge {edge}: parameter interval [{t0}, {t1}] is not inside the curve's range [{lo}, {hi}] or is empty")]
    BadInterval {
        /// Edge index.
        edge: u32,
        /// Start parameter.
        t0: f64,
        /// End parameter.
        t1: f64,
        /// Curve range start.
        lo: f64,
        /// Curve range end.
        hi: f64,
    },
    /// A loop whose consecutive edges do not share vertices, or that does not close.
    #[error("face {face}: loop {lp} is open: edge {edge} ends at vertex {at}, the next use starts at vertex {next}")]
    OpenLoop {
        /// Face index.
        face: u32,
        /// Loop index (0 outer, 1.. holes).
        lp: usize,
        /// The edge whose end does not match.
        edge: u32,
        /// Its end vertex.
        at: u32,
        /// The next use's start vertex.
        next: u32,
    },
    /// A loop without area.
    #[error("face {face}: loop {lp} encloses no area")]
    DegenerateLoop {
        /// Face index.
        face: u32,
        /// Loop index.
        lp: usize,
    },
    /// Two edges cross or touch away from a shared vertex.
    #[error("edges {a} and {b} cross or touch near {at}, not at a shared vertex")]
    Crossing {
        /// First edge.
        a: u32,
        /// Second edge.
        b: u32,
        /// Approximate location.
        at: P2,
    },
    /// An edge bounds the same side of more than one face, i.e. faces overlap.
    #[error("edge {edge} has face {f1} and face {f2} on the same side: the faces overlap")]
    Overlap {
        /// The edge.
        edge: u32,
        /// One face.
        f1: u32,
        /// The other.
        f2: u32,
    },
    /// A merge tolerance outside [0, 0.5).
    #[error("{what}: merge tolerance {value} is outside [0, 0.5)")]
    MergeTolerance {
        /// The entity.
        what: String,
        /// The value.
        value: f64,
    },
    /// A model with no edges and no vertices.
    #[error("the model is empty")]
    Empty,
}

/// How close an edge's curve end must come to its vertex, and how long an edge must be, as a
/// fraction of the model's size: the resolution at which [`ModelBuilder::build`] tells
/// points apart (healing's point resolution and shortest piece derive from it).
pub(crate) const ENDPOINT_TOL: f64 = 1e-9;

/// Builds a [`Model`] entity by entity; [`ModelBuilder::build`] validates it.
#[derive(Clone, Debug, Default)]
pub struct ModelBuilder {
    curves: Vec<Curve>,
    vertices: Vec<Vertex>,
    edges: Vec<Edge>,
    faces: Vec<Face>,
    refine_points: Vec<RefinePoint>,
    /// Relative tolerance for an edge's curve end to reach its vertex.
    endpoint_tol: f64,
    /// Skip the search for edges crossing away from a shared vertex.
    skip_crossings: bool,
    /// Smallest size the tolerances are relative to (see
    /// [`ModelBuilder::tolerance_scale`]); 0 for the model's own.
    scale_floor: f64,
}

impl ModelBuilder {
    /// An empty builder. Curve ends must reach their vertices within 1e-9 of the model size.
    pub fn new() -> Self {
        ModelBuilder {
            endpoint_tol: ENDPOINT_TOL,
            ..Default::default()
        }
    }
    /// Sets the relative tolerance (of the model's bounding-box diagonal) within which an
    /// edge's curve must reach its end vertices.
    pub fn endpoint_tolerance(mut self, rel: f64) -> Self {
        self.endpoint_tol = rel;
        self
    }
    /// Makes the tolerances relative to at least `size` (instead of the model's own
    /// bounding-box diagonal alone): for a caller whose geometry was made at that size's
    /// resolution, such as healing, which snaps and splits relative to the drawing's extent
    /// and may then drop parts of the drawing, leaving a smaller model.
    pub(crate) fn tolerance_scale(mut self, size: f64) -> Self {
        self.scale_floor = if size.is_finite() { size.max(0.0) } else { 0.0 };
        self
    }
    /// Adds a vertex.
    pub fn vertex(&mut self, pos: P2) -> VertexId {
        self.vertices.push(Vertex {
            pos,
            attrs: Attrs::default(),
            origin: Origin::default(),
        });
        VertexId(self.vertices.len() as u32 - 1)
    }
    /// Adds a curve to be shared by edges.
    pub fn curve(&mut self, c: Curve) -> CurveId {
        self.curves.push(c);
        CurveId(self.curves.len() as u32 - 1)
    }
    /// Adds an edge along the whole of `curve` from `start` to `end`.
    pub fn edge(&mut self, curve: Curve, start: VertexId, end: VertexId) -> EdgeId {
        let (t0, t1) = curve.range();
        let c = self.curve(curve);
        self.edge_on(c, t0, t1, start, end)
    }
    /// Adds an edge along `[t0, t1]` of an existing curve.
    pub fn edge_on(
        &mut self,
        curve: CurveId,
        t0: f64,
        t1: f64,
        start: VertexId,
        end: VertexId,
    ) -> EdgeId {
        self.edges.push(Edge {
            curve,
            t0,
            t1,
            start,
            end,
            attrs: Attrs::default(),
            origin: Origin::default(),
        });
        EdgeId(self.edges.len() as u32 - 1)
    }
    /// Adds a straight edge between two vertices.
    pub fn line(&mut self, a: VertexId, b: VertexId) -> EdgeId {
        let (pa, pb) = (
            self.vertices[a.0 as usize].pos,
            self.vertices[b.0 as usize].pos,
        );
        self.edge(Curve::line(pa, pb), a, b)
    }
    /// Adds a closed polygon of straight edges through `pts`; returns its loop (in the
    /// given order) and its vertices.
    pub fn polygon(&mut self, pts: &[P2]) -> (Loop, Vec<VertexId>) {
        let vs: Vec<VertexId> = pts.iter().map(|&p| self.vertex(p)).collect();
        let mut uses = Vec::new();
        for i in 0..vs.len() {
            let e = self.line(vs[i], vs[(i + 1) % vs.len()]);
            uses.push(Use {
                edge: e,
                forward: true,
            });
        }
        (Loop { uses }, vs)
    }
    /// Adds a full circle as one closed edge with one vertex at angle 0; returns its loop.
    pub fn circle(&mut self, center: P2, radius: f64) -> Loop {
        let v = self.vertex(center + P2::new(radius, 0.0));
        let e = self.edge(Curve::circle(center, radius), v, v);
        Loop {
            uses: vec![Use {
                edge: e,
                forward: true,
            }],
        }
    }
    /// Adds a face; loops may run either way (the build orients them).
    pub fn face(&mut self, outer: Loop, holes: Vec<Loop>) -> FaceId {
        self.faces.push(Face {
            outer,
            holes,
            embedded_edges: Vec::new(),
            embedded_vertices: Vec::new(),
            attrs: Attrs::default(),
            origin: Origin::default(),
        });
        FaceId(self.faces.len() as u32 - 1)
    }
    /// Mutable access to a face (embedded entities, attributes).
    pub fn face_mut(&mut self, f: FaceId) -> &mut Face {
        &mut self.faces[f.0 as usize]
    }
    /// Mutable access to an edge's attributes.
    pub fn edge_attrs(&mut self, e: EdgeId) -> &mut Attrs {
        &mut self.edges[e.0 as usize].attrs
    }
    /// Mutable access to an edge's origin.
    pub fn edge_origin(&mut self, e: EdgeId) -> &mut Origin {
        &mut self.edges[e.0 as usize].origin
    }
    /// Mutable access to a vertex's attributes.
    pub fn vertex_attrs(&mut self, v: VertexId) -> &mut Attrs {
        &mut self.vertices[v.0 as usize].attrs
    }
    /// Mutable access to a vertex's origin.
    pub fn vertex_origin(&mut self, v: VertexId) -> &mut Origin {
        &mut self.vertices[v.0 as usize].origin
    }
    /// Mutable access to a face's attributes.
    pub fn face_attrs(&mut self, f: FaceId) -> &mut Attrs {
        &mut self.faces[f.0 as usize].attrs
    }
    /// Asks for refinement around a point.
    pub fn refine_at(&mut self, at: P2, mcp: Mcp) {
        self.refine_points.push(RefinePoint { at, mcp });
    }
    /// Skips the search for crossing edges in [`ModelBuilder::build`] (every other check
    /// runs): for a caller rebuilding a model validated before from the same points, such as
    /// healing's chain joining, whose joined edges run through exactly the points of the
    /// edges they replace.
    pub(crate) fn without_crossing_check(mut self) -> Self {
        self.skip_crossings = true;
        self
    }

    /// Position of a vertex added so far.
    pub fn vertex_pos(&self, v: VertexId) -> P2 {
        self.vertices[v.0 as usize].pos
    }

    /// Validates and returns the model (see the module documentation for what is checked).
    pub fn build(self) -> Result<Model, ModelError> {
        let ModelBuilder {
            curves,
            vertices,
            edges,
            mut faces,
            refine_points,
            endpoint_tol,
            skip_crossings,
            scale_floor,
        } = self;
        if vertices.is_empty() && edges.is_empty() {
            return Err(ModelError::Empty);
        }
        for (i, v) in vertices.iter().enumerate() {
            if !v.pos.is_finite() {
                return Err(ModelError::NonFinite {
                    what: format!("vertex {i}"),
                    value: format!("{:?}", v.pos),
                });
            }
        }
        for (i, c) in curves.iter().enumerate() {
            c.validate().map_err(|e| ModelError::InvalidCurve {
                curve: i as u32,
                message: e.to_string(),
            })?;
        }
        let mut bbox = BBox::of_points(vertices.iter().map(|v| v.pos));
        for e in &edges {
            if let Some(c) = curves.get(e.curve.0 as usize) {
                bbox = bbox.union(c.bbox());
            }
        }
        let scale = bbox.diagonal().max(scale_floor).max(f64::MIN_POSITIVE);
        let tol = endpoint_tol * scale;
        for (i, e) in edges.iter().enumerate() {
            let what = format!("edge {i}");
            let c = curves
                .get(e.curve.0 as usize)
                .ok_or_else(|| ModelError::UnknownId {
                    what: what.clone(),
                    target: format!("curve {}", e.curve.0),
                })?;
            for v in [e.start, e.end] {
                if v.0 as usize >= vertices.len() {
                    return Err(ModelError::UnknownId {
                        what: what.clone(),
                        target: format!("vertex {}", v.0),
                    });
                }
            }
            let (lo, hi) = c.range();
            if !(e.t0.is_finite() && e.t1.is_finite()) {
                return Err(ModelError::NonFinite {
                    what,
                    value: format!("[{}, {}]", e.t0, e.t1),
                });
            }
            if !(e.t0 < e.t1) || e.t0 < lo || e.t1 > hi {
                return Err(ModelError::BadInterval {
                    edge: i as u32,
                    t0: e.t0,
                    t1: e.t1,
                    lo,
                    hi,
                });
            }
            for (end, t, v) in [("start", e.t0, e.start), ("end", e.t1, e.end)] {
                let p = c.eval(t);
                let vp = vertices[v.0 as usize].pos;
                let d = p.dist(vp);
                if !(d <= tol) {
                    return Err(ModelError::EndpointMismatch {
                        edge: i as u32,
                        end,
                        curve_point: p,
                        vertex: v.0,
                        vertex_pos: vp,
                        distance: d,
                    });
                }
            }
            let len = c.length(e.t0, e.t1);
            if !(len > tol.max(1e-12 * scale)) {
                return Err(ModelError::ZeroLength {
                    edge: i as u32,
                    length: len,
                    a: c.eval(e.t0),
                    b: c.eval(e.t1),
                });
            }
            if let Some(m) = e.attrs.merge_tol {
                if !(0.0..0.5).contains(&m) {
                    return Err(ModelError::MergeTolerance {
                        what: format!("edge {i}"),
                        value: m,
                    });
                }
            }
        }
        // Loops: closed chains; orient outer CCW and holes CW.
        let mut sides = vec![[None::<FaceId>, None::<FaceId>]; edges.len()];
        for (fi, f) in faces.iter_mut().enumerate() {
            if let Some(m) = f.attrs.merge_tol {
                if !(0.0..0.5).contains(&m) {
                    return Err(ModelError::MergeTolerance {
                        what: format!("face {fi}"),
                        value: m,
                    });
                }
            }
            let nloops = 1 + f.holes.len();
            for li in 0..nloops {
                let lp = if li == 0 {
                    &mut f.outer
                } else {
                    &mut f.holes[li - 1]
                };
                for u in &lp.uses {
                    if u.edge.0 as usize >= edges.len() {
                        return Err(ModelError::UnknownId {
                            what: format!("face {fi} loop {li}"),
                            target: format!("edge {}", u.edge.0),
                        });
                    }
                }
                if lp.uses.is_empty() {
                    return Err(ModelError::DegenerateLoop {
                        face: fi as u32,
                        lp: li,
                    });
                }
                for k in 0..lp.uses.len() {
                    let u = lp.uses[k];
                    let n = lp.uses[(k + 1) % lp.uses.len()];
                    let (_, ue) = use_ends(&edges[u.edge.0 as usize], u.forward);
                    let (ns, _) = use_ends(&edges[n.edge.0 as usize], n.forward);
                    if ue != ns {
                        return Err(ModelError::OpenLoop {
                            face: fi as u32,
                            lp: li,
                            edge: u.edge.0,
                            at: ue.0,
                            next: ns.0,
                        });
                    }
                }
                let area = loop_area(&curves, &edges, lp);
                if !(area.abs() > 0.0) {
                    return Err(ModelError::DegenerateLoop {
                        face: fi as u32,
                        lp: li,
                    });
                }
                let want_ccw = li == 0;
                if (area > 0.0) != want_ccw {
                    lp.uses.reverse();
                    for u in &mut lp.uses {
                        u.forward = !u.forward;
                    }
                }
                for u in &lp.uses {
                    let slot = if u.forward { 0 } else { 1 };
                    let s = &mut sides[u.edge.0 as usize][slot];
                    match s {
                        Some(other) if other.0 as usize != fi => {
                            return Err(ModelError::Overlap {
                                edge: u.edge.0,
                                f1: other.0,
                                f2: fi as u32,
                            });
                        }
                        _ => *s = Some(FaceId(fi as u32)),
                    }
                }
            }
            for &e in &f.embedded_edges {
                if e.0 as usize >= edges.len() {
                    return Err(ModelError::UnknownId {
                        what: format!("face {fi}"),
                        target: format!("edge {}", e.0),
                    });
                }
                sides[e.0 as usize] = [Some(FaceId(fi as u32)); 2];
            }
            for &v in &f.embedded_vertices {
                if v.0 as usize >= vertices.len() {
                    return Err(ModelError::UnknownId {
                        what: format!("face {fi}"),
                        target: format!("vertex {}", v.0),
                    });
                }
            }
        }
        for (i, v) in vertices.iter().enumerate() {
            if let Some(m) = v.attrs.merge_tol {
                if !(0.0..0.5).contains(&m) {
                    return Err(ModelError::MergeTolerance {
                        what: format!("vertex {i}"),
                        value: m,
                    });
                }
            }
        }
        for r in &refine_points {
            if !r.at.is_finite() {
                return Err(ModelError::NonFinite {
                    what: "refinement point".into(),
                    value: format!("{:?}", r.at),
                });
            }
        }
        if skip_crossings {
            // the caller vouches for planarity (see `without_crossing_check`)
        } else if let Some((a, b, at)) = find_crossing(&curves, &edges, &vertices, scale) {
            return Err(ModelError::Crossing { a: a.0, b: b.0, at });
        }
        let sides = sides
            .into_iter()
            .map(|[l, r]| {
                [
                    l.map_or(Side::Exterior, Side::Face),
                    r.map_or(Side::Exterior, Side::Face),
                ]
            })
            .collect();
        Ok(Model {
            curves,
            vertices,
            edges,
            faces,
            refine_points,
            sides,
        })
    }
}

/// The start and end vertex of an edge use.
fn use_ends(e: &Edge, forward: bool) -> (VertexId, VertexId) {
    if forward {
        (e.start, e.end)
    } else {
        (e.end, e.start)
    }
}

/// Signed area of a loop, exact for lines, polylines, arcs and elliptic arcs and by
/// Gauss–Legendre quadrature on splines (positive counter-clockwise).
pub(crate) fn loop_area(curves: &[Curve], edges: &[Edge], lp: &Loop) -> f64 {
    let Some(first) = lp.uses.first() else {
        return 0.0;
    };
    // areas about a point of the loop, for conditioning far from the origin
    let e0 = &edges[first.edge.0 as usize];
    let o = curves[e0.curve.0 as usize].eval(e0.t0);
    let mut a = 0.0;
    for u in &lp.uses {
        let e = &edges[u.edge.0 as usize];
        let x = crate::heal::curves::area2(&curves[e.curve.0 as usize], e.t0, e.t1, o);
        a += if u.forward { x } else { -x };
    }
    0.5 * a
}

/// Signed area of a closed polygon (shoelace), positive counter-clockwise.
pub fn polygon_area(pts: &[P2]) -> f64 {
    let n = pts.len();
    if n < 3 {
        return 0.0;
    }
    let o = pts[0];
    let mut a = 0.0;
    for i in 1..n - 1 {
        a += (pts[i] - o).cross(pts[i + 1] - o);
    }
    0.5 * a
}

/// How far (relative to the model's size) the validation's flattened edges may stray from
/// their curves: [`find_crossing`] cannot separate curves closer than this.
pub(crate) const CHECK_FLATTEN: f64 = 1e-6;

/// Finds a pair of edges whose flattened polylines cross or touch away from a vertex they
/// share. Flattening is fine ([`CHECK_FLATTEN`] of the model size) so near-tangent curves that do not
/// meet may be reported; that is deliberate: the engine could not separate them either.
/// Chords of two edges that share a vertex and cross are checked on the exact curves:
/// curves tangent at the vertex (chords of the outer one dip under the inner one there at
/// any flattening) pass when they meet nowhere else.
fn find_crossing(
    curves: &[Curve],
    edges: &[Edge],
    vertices: &[Vertex],
    scale: f64,
) -> Option<(EdgeId, EdgeId, P2)> {
    struct Seg {
        edge: u32,
        idx: u32,
        last: u32,
        a: P2,
        b: P2,
    }
    // the edges flattened in parallel, their chords in edge order
    let flat: Vec<Vec<P2>> = edges
        .par_iter()
        .map(|e| {
            let c = &curves[e.curve.0 as usize];
            let mut pts: Vec<P2> = c
                .flatten(e.t0, e.t1, scale * CHECK_FLATTEN)
                .into_iter()
                .map(|(_, p)| p)
                .collect();
            let n = pts.len();
            pts[0] = vertices[e.start.0 as usize].pos;
            pts[n - 1] = vertices[e.end.0 as usize].pos;
            pts
        })
        .collect();
    let mut segs: Vec<Seg> = Vec::with_capacity(flat.iter().map(|p| p.len() - 1).sum());
    for (i, pts) in flat.iter().enumerate() {
        let n = pts.len();
        for k in 0..n - 1 {
            segs.push(Seg {
                edge: i as u32,
                idx: k as u32,
                last: (n - 2) as u32,
                a: pts[k],
                b: pts[k + 1],
            });
        }
    }
    drop(flat);
    if segs.is_empty() {
        return None;
    }
    // Uniform grid over the bounding box, about one segment per cell.
    let bb = BBox::of_points(segs.iter().flat_map(|s| [s.a, s.b]));
    let side = bb.size().x.max(bb.size().y).max(f64::MIN_POSITIVE);
    let g = ((segs.len() as f64).sqrt().ceil() as usize).clamp(1, 2048);
    let cell = side / g as f64;
    let idx = |v: f64, o: f64| (((v - o) / cell).floor().max(0.0) as usize).min(g - 1);
    // (cell, segment) for every cell a segment's box covers, sorted: the cells' lists in
    // one array, in a fixed order
    let mut cells: Vec<(u64, u32)> = Vec::with_capacity(segs.len() * 2);
    for (si, s) in segs.iter().enumerate() {
        let (x0, x1) = (
            idx(s.a.x.min(s.b.x), bb.min.x),
            idx(s.a.x.max(s.b.x), bb.min.x),
        );
        let (y0, y1) = (
            idx(s.a.y.min(s.b.y), bb.min.y),
            idx(s.a.y.max(s.b.y), bb.min.y),
        );
        for gx in x0..=x1 {
            for gy in y0..=y1 {
                cells.push((((gx as u64) << 32) | gy as u64, si as u32));
            }
        }
    }
    cells.par_sort_unstable();
    // the cells' groups tested in parallel; the first crossing in cell order is reported,
    // whatever the number of threads
    let groups: Vec<&[(u64, u32)]> = cells.chunk_by(|x, y| x.0 == y.0).collect();
    groups.par_iter().find_map_first(|group| {
        for (i, &(_, s1)) in group.iter().enumerate() {
            for &(_, s2) in &group[i + 1..] {
                let (p, q) = (&segs[s1 as usize], &segs[s2 as usize]);
                if p.edge == q.edge && (p.idx as i64 - q.idx as i64).abs() <= 1 {
                    continue;
                }
                if p.edge == q.edge
                    && ((p.idx == 0 && q.idx == q.last) || (q.idx == 0 && p.idx == p.last))
                {
                    let e = &edges[p.edge as usize];
                    if e.start == e.end {
                        continue; // closed edge: first and last segments meet at its vertex
                    }
                }
                if let Some(at) = segments_meet(p.a, p.b, q.a, q.b) {
                    // allowed: meeting exactly at a shared end point of both segments
                    let shared = [p.a, p.b]
                        .iter()
                        .any(|x| (*x == q.a || *x == q.b) && *x == at);
                    if shared {
                        continue;
                    }
                    // chords of two curves that leave a shared vertex tangentially (a
                    // circle touching another from inside) cross beside it however fine
                    // the flattening: the exact curves decide
                    let (ep, eq) = (&edges[p.edge as usize], &edges[q.edge as usize]);
                    let shared: Vec<P2> = [ep.start, ep.end]
                        .into_iter()
                        .filter(|v| *v == eq.start || *v == eq.end)
                        .map(|v| vertices[v.0 as usize].pos)
                        .collect();
                    if p.edge != q.edge
                        && !shared.is_empty()
                        && !meet_away(curves, ep, eq, &shared, scale)
                    {
                        continue;
                    }
                    let (ea, eb) = (p.edge.min(q.edge), p.edge.max(q.edge));
                    return Some((EdgeId(ea), EdgeId(eb), at));
                }
            }
        }
        None
    })
}

/// True when the curves of edges `a` and `b` meet (exactly: crossings, touches, end
/// contacts) anywhere farther than the endpoint tolerance from every point of `shared`.
fn meet_away(curves: &[Curve], a: &Edge, b: &Edge, shared: &[P2], scale: f64) -> bool {
    use crate::heal::intersect::{meet, Piece};
    let piece = |e: &Edge| Piece {
        curve: &curves[e.curve.0 as usize],
        t0: e.t0,
        t1: e.t1,
    };
    let (pa, pb) = (piece(a), piece(b));
    let exact = scale * 1e-12;
    meet(pa, pb, exact, exact, 0.0).into_iter().any(|(s, _)| {
        let q = pa.curve.eval(s);
        shared.iter().all(|v| q.dist(*v) > ENDPOINT_TOL * scale)
    })
}

/// If closed segments `ab` and `cd` share a point, one such point (an end point when they
/// meet at one), using exact orientation predicates.
fn segments_meet(a: P2, b: P2, c: P2, d: P2) -> Option<P2> {
    use crate::predicates::orient;
    let o1 = orient(a, b, c);
    let o2 = orient(a, b, d);
    let o3 = orient(c, d, a);
    let o4 = orient(c, d, b);
    let on = |p: P2, q: P2, r: P2| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    if o1 == 0.0 && on(a, b, c) {
        return Some(c);
    }
    if o2 == 0.0 && on(a, b, d) {
        return Some(d);
    }
    if o3 == 0.0 && on(c, d, a) {
        return Some(a);
    }
    if o4 == 0.0 && on(c, d, b) {
        return Some(b);
    }
    if (o1 > 0.0) != (o2 > 0.0)
        && (o3 > 0.0) != (o4 > 0.0)
        && o1 != 0.0
        && o2 != 0.0
        && o3 != 0.0
        && o4 != 0.0
    {
        let t = o3 / (o3 - o4);
        return Some(a.lerp(b, t));
    }
    None
}

impl Model {
    /// The curve of an edge.
    pub fn edge_curve(&self, e: EdgeId) -> &Curve {
        &self.curves[self.edges[e.0 as usize].curve.0 as usize]
    }
    /// Area of a face: its outer loop's less its holes', exact for lines, polylines, arcs
    /// and elliptic arcs and by Gauss–Legendre quadrature on splines.
    pub fn face_area(&self, f: FaceId) -> f64 {
        let face = &self.faces[f.0 as usize];
        // holes are clockwise: their signed areas are negative
        std::iter::once(&face.outer)
            .chain(&face.holes)
            .map(|lp| loop_area(&self.curves, &self.edges, lp))
            .sum()
    }
    /// Bounding box of all vertices and edges.
    pub fn bbox(&self) -> BBox {
        let mut b = BBox::of_points(self.vertices.iter().map(|v| v.pos));
        for e in &self.edges {
            b = b.union(self.curves[e.curve.0 as usize].bbox());
        }
        b
    }
    /// Edges bounding or embedded in each face, with the faces each edge touches.
    pub fn edge_faces(&self) -> Vec<Vec<FaceId>> {
        let mut out = vec![Vec::new(); self.edges.len()];
        for (i, s) in self.sides.iter().enumerate() {
            for side in s {
                if let Side::Face(f) = side {
                    if !out[i].contains(f) {
                        out[i].push(*f);
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(b: &mut ModelBuilder, x0: f64, y0: f64, s: f64) -> Loop {
        b.polygon(&[
            P2::new(x0, y0),
            P2::new(x0 + s, y0),
            P2::new(x0 + s, y0 + s),
            P2::new(x0, y0 + s),
        ])
        .0
    }

    #[test]
    fn orients_loops_and_sides() {
        let mut b = ModelBuilder::new();
        let outer = square(&mut b, 0.0, 0.0, 4.0);
        // hole given counter-clockwise; build must flip it
        let hole = square(&mut b, 1.0, 1.0, 1.0);
        let f = b.face(outer, vec![hole]);
        let m = b.build().unwrap();
        assert!(loop_area(&m.curves, &m.edges, &m.faces[0].outer) > 0.0);
        assert!(loop_area(&m.curves, &m.edges, &m.faces[0].holes[0]) < 0.0);
        assert!((m.face_area(f) - 15.0).abs() < 1e-12, "{}", m.face_area(f));
        // outer edge 0 runs forward: face on the left, exterior on the right
        assert_eq!(m.sides[0], [Side::Face(f), Side::Exterior]);
        // hole edges were reversed: face on their right
        assert_eq!(m.sides[4], [Side::Exterior, Side::Face(f)]);
    }

    /// An edge ending 1.5e-8 from its vertex in a model 1.4 wide fails the endpoint check
    /// (1e-9 of the size); with the tolerances relative to a size of 100 (healing's extent
    /// before it dropped a far part) it passes.
    #[test]
    fn tolerances_relative_to_a_larger_size() {
        let make = |scale: Option<f64>| {
            let mut b = ModelBuilder::new();
            if let Some(s) = scale {
                b = b.tolerance_scale(s);
            }
            let v: Vec<VertexId> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
                .iter()
                .map(|&(x, y)| b.vertex(P2::new(x, y)))
                .collect();
            let e0 = b.edge(
                Curve::line(P2::new(0.0, 0.0), P2::new(1.0 - 1.5e-8, 0.0)),
                v[0],
                v[1],
            );
            let rest: Vec<EdgeId> = (1..4).map(|i| b.line(v[i], v[(i + 1) % 4])).collect();
            let lp = Loop {
                uses: std::iter::once(e0)
                    .chain(rest)
                    .map(|e| Use {
                        edge: e,
                        forward: true,
                    })
                    .collect(),
            };
            b.face(lp, vec![]);
            b.build()
        };
        assert!(matches!(
            make(None),
            Err(ModelError::EndpointMismatch { .. })
        ));
        assert!(make(Some(100.0)).is_ok());
    }

    #[test]
    fn typed_errors() {
        let mut b = ModelBuilder::new();
        let v0 = b.vertex(P2::new(0.0, 0.0));
        let v1 = b.vertex(P2::new(1.0, 0.0));
        let v2 = b.vertex(P2::new(f64::NAN, 0.0));
        b.line(v0, v1);
        assert!(matches!(
            b.clone().build(),
            Err(ModelError::NonFinite { .. })
        ));
        let _ = v2;

        let mut b = ModelBuilder::new();
        let v0 = b.vertex(P2::new(0.0, 0.0));
        let v1 = b.vertex(P2::new(1.0, 0.0));
        let v2 = b.vertex(P2::new(1.0, 1.0));
        let e0 = b.line(v0, v1);
        let e1 = b.line(v1, v2);
        b.face(
            Loop {
                uses: vec![
                    Use {
                        edge: e0,
                        forward: true,
                    },
                    Use {
                        edge: e1,
                        forward: true,
                    },
                ],
            },
            vec![],
        );
        assert!(matches!(b.build(), Err(ModelError::OpenLoop { .. })));

        let mut b = ModelBuilder::new();
        let v0 = b.vertex(P2::new(0.0, 0.0));
        let v1 = b.vertex(P2::new(0.0, 0.0));
        b.edge(Curve::line(P2::new(0.0, 0.0), P2::new(0.0, 0.0)), v0, v1);
        let v2 = b.vertex(P2::new(3.0, 0.0));
        let _ = v2;
        assert!(matches!(b.build(), Err(ModelError::ZeroLength { .. })));

        // a bow-tie: two loops crossing
        let mut b = ModelBuilder::new();
        let l1 = square(&mut b, 0.0, 0.0, 2.0);
        let l2 = square(&mut b, 1.0, 1.0, 2.0);
        b.face(l1, vec![]);
        b.face(l2, vec![]);
        assert!(matches!(b.build(), Err(ModelError::Crossing { .. })));

        let mut b = ModelBuilder::new();
        let v0 = b.vertex(P2::new(0.0, 0.0));
        let v1 = b.vertex(P2::new(1.0, 0.0));
        b.edge(Curve::line(P2::new(0.0, 0.0), P2::new(1.0, 0.1)), v0, v1);
        assert!(matches!(
            b.build(),
            Err(ModelError::EndpointMismatch { .. })
        ));
    }

    #[test]
    fn shared_edge_two_faces() {
        let mut b = ModelBuilder::new();
        let p = |x, y| P2::new(x, y);
        let vs: Vec<_> = [
            p(0., 0.),
            p(1., 0.),
            p(2., 0.),
            p(2., 1.),
            p(1., 1.),
            p(0., 1.),
        ]
        .iter()
        .map(|&q| b.vertex(q))
        .collect();
        let e: Vec<_> = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 0), (1, 4)]
            .iter()
            .map(|&(i, j)| b.line(vs[i], vs[j]))
            .collect();
        let u = |i: usize, f: bool| Use {
            edge: e[i],
            forward: f,
        };
        b.face(
            Loop {
                uses: vec![u(0, true), u(6, true), u(4, true), u(5, true)],
            },
            vec![],
        );
        b.face(
            Loop {
                uses: vec![u(1, true), u(2, true), u(3, true), u(6, false)],
            },
            vec![],
        );
        let m = b.build().unwrap();
        assert_eq!(m.sides[6], [Side::Face(FaceId(0)), Side::Face(FaceId(1))]);
    }

    #[test]
    fn mcp_length_to_depth() {
        assert_eq!(Mcp::Length(1.0).depth(8.0, 30), 3);
        assert_eq!(Mcp::Length(0.9).depth(8.0, 30), 4);
        assert_eq!(Mcp::Length(100.0).depth(8.0, 30), 0);
        assert_eq!(Mcp::Depth(40).depth(8.0, 30), 30);
    }
}
