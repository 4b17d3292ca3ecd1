//! Exact planar geometry shared by the importers and the meshing engine.
//!
//! The thesis (§1.1) separates a model into geometry G, topology T and attributes A.
//! This crate is G: the curves that CAD files carry — straight lines, circular arcs,
//! elliptic arcs, NURBS and polylines — kept exact (never discretised here), with
//!
//! * evaluation and derivatives at a parameter ([`Curve::eval`], [`Curve::deriv`]);
//! * crossings with axis-aligned lines ([`Curve::axis_crossings`]), the one geometric
//!   query the quadtree partition (§2.1.1, Algorithm 2 step vi) needs: analytic for lines,
//!   arcs and ellipses, Bernstein-form root isolation on the Bézier pieces of a NURBS;
//! * affine transforms ([`Affine2`]) that keep every curve exact (an arc under a
//!   non-uniform scale becomes an elliptic arc, a NURBS transforms its control points);
//! * flattening to a polyline within a tolerance, for drawings and chord checks.
//!
//! Guarantees: endpoints are returned exactly as stored (a line's `start()` is its `a`
//! bit for bit); a crossing reported for a polyline at one of its vertices is that vertex's
//! parameter exactly; every function is deterministic and free of global state.

// `!(a > b)` is used on purpose: it is true for NaN, which must be rejected too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod affine;
mod curve;
mod nurbs;
mod point;
mod roots;

pub use affine::Affine2;
pub use curve::{
    dist2_to_segment, dist_to_segment, Arc, Axis, Curve, EllipticArc, GeomError, Line,
};
pub use nurbs::Nurbs;
pub use point::{BBox, P2};
pub use roots::bracketed_root;
