//! qdconvert: CAD files to finite-element meshes by the combined quadtree/Delaunay method
//! (thesis "A combined quadtree/Delaunay method for 2D mesh generation"; see
//! ARCHITECTURE.md for the module graph).
//!
//! Library use: build a [`model::Model`] (by hand with [`model::ModelBuilder`], or from a
//! CAD file through the importers and the healing builder), then [`engine::mesh_model`],
//! then write the [`qdconvert_exporters::Mesh`] with the exporters crate.

// `!(x > 0.0)` is used on purpose throughout: it rejects NaN together with the values
// the comparison excludes, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod attrs;
pub mod certify;
pub mod check;
mod classify;
pub mod cleanup;
pub mod engine;
pub mod frame;
pub mod geometry;
pub mod heal;
pub mod model;
pub mod order2;
pub mod pipeline;
pub mod predicates;
pub mod quadtree;
pub mod quality;
pub mod repair;
pub mod report;
pub mod sizing;
pub mod triangulate;

pub use engine::{mesh_model, EngineError, MeshOptions, MeshStats, Meshed};

/// Helpers shared by the unit tests.
#[cfg(test)]
pub(crate) mod testutil {
    /// The square `[x0, x0 + s]²` as a loop of four lines, and its corner vertices
    /// counter-clockwise from `(x0, x0)`.
    pub(crate) fn square(
        b: &mut crate::model::ModelBuilder,
        x0: f64,
        s: f64,
    ) -> (crate::model::Loop, Vec<crate::model::VertexId>) {
        use qdconvert_geom::P2;
        let x1 = x0 + s;
        b.polygon(&[
            P2::new(x0, x0),
            P2::new(x1, x0),
            P2::new(x1, x1),
            P2::new(x0, x1),
        ])
    }

    /// A deterministic stream of numbers in [0, 1) from `seed` (a 64-bit linear
    /// congruential generator: the same scatter on every run and platform).
    pub(crate) fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}
