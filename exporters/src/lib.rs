//! Mesh writers. Each format is one module with a `write` function working only from the
//! neutral [`Mesh`]; [`Format::from_path`] maps file extensions to formats.

mod mesh;

pub use mesh::{CurveEntity, EntityRef, Mesh, MeshError, PhysicalGroup, Plane, PointEntity, SurfaceEntity};
