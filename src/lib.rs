//! qdconvert: CAD files to finite-element meshes by the combined quadtree/Delaunay method.

pub mod model;
pub mod predicates;
