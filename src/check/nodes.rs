//! Node check: the mesh's own consistency and no duplicate nodes.

use qdconvert_exporters::Mesh;
use std::collections::HashSet;

/// [`Mesh::validate`] (indices, tags, positive areas) and no two nodes at the same
/// coordinates.
pub fn check_nodes(mesh: &Mesh) -> Result<(), String> {
    mesh.validate().map_err(|e| e.to_string())?;
    let mut seen = HashSet::with_capacity(mesh.nodes.len());
    for (i, p) in mesh.nodes.iter().enumerate() {
        if !seen.insert((p[0].to_bits(), p[1].to_bits())) {
            return Err(format!("node {i} at {p:?} duplicates another node"));
        }
    }
    Ok(())
}
