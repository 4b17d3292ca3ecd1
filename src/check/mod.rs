//! One invariant checker for meshes (STYLE practice 5), used by unit, property and
//! end-to-end tests alike, by every debug build and behind `--check` in release.
//!
//! [`sanity_check`] runs the named checks below in order, for a [`Mesh`] made from a
//! [`Model`], and fails with the first violation:
//! * [`check_nodes`]: the mesh's own consistency ([`Mesh::validate`]: indices, tags,
//!   positive counter-clockwise areas) and no two nodes at the same coordinates;
//! * [`check_conformity`]: every directed triangle side is used once, every interior side
//!   by exactly two triangles in opposite directions, and a side used once lies on a model
//!   curve (a line element) or on the boundary of the meshed box — so there are no hanging
//!   nodes — and every line element is a side of a triangle;
//! * [`check_chains`]: the line elements of each curve form one chain from its start
//!   vertex to its end vertex;
//! * [`check_areas`]: each surface's triangle area equals the area of the polygon of its
//!   boundary chords (relative 1e-9, plus the rounding of the sums);
//! * [`check_topology`]: each face of the model is meshed as one connected piece whose
//!   Euler characteristic gives the face's number of holes.
//!
//! [`quick_check`] is the part that costs a few percent of a run, and every release run
//! makes it: no triangle without positive area, every line element a side of a triangle.

mod areas;
mod chains;
mod conformity;
mod nodes;
mod topology;

pub use areas::check_areas;
pub use chains::check_chains;
pub use conformity::check_conformity;
pub use nodes::check_nodes;
pub use topology::check_topology;

use crate::model::Model;
use qdconvert_exporters::Mesh;
use std::collections::HashMap;

/// Figures gathered while checking.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CheckReport {
    /// Area of each surface, by tag.
    pub surface_area: HashMap<u32, f64>,
    /// Holes found in each face surface, by tag.
    pub holes: HashMap<u32, usize>,
}

/// Directed triangle sides: (from node, to node) -> triangle.
pub type DirectedSides = HashMap<(u32, u32), usize>;

/// Line elements of each curve, by curve tag, in mesh order.
pub type CurveLines = HashMap<u32, Vec<[u32; 2]>>;

/// Runs every check listed in the module documentation; the error names the first
/// violation found.
pub fn sanity_check(model: &Model, mesh: &Mesh) -> Result<CheckReport, String> {
    check_nodes(mesh)?;
    let directed = check_conformity(mesh)?;
    let by_curve = check_chains(mesh)?;
    let mut report = CheckReport::default();
    check_areas(model, mesh, &by_curve, &mut report)?;
    check_topology(model, mesh, &directed, &mut report)?;
    Ok(report)
}

/// The cheap checks every run makes (module documentation): each triangle has positive
/// area (counter-clockwise) in the output coordinates, and each line element is a side of a
/// triangle. Linear in the triangles (the areas in parallel; the first failing triangle is
/// named, whatever the threads), with a table of the line elements only: a triangle side
/// is looked up only when both its ends are ends of line elements.
pub fn quick_check(mesh: &Mesh) -> Result<(), String> {
    use rayon::prelude::*;
    let node = |v: u32| mesh.nodes[v as usize];
    let flat =
        mesh.triangles
            .par_iter()
            .enumerate()
            .find_map_first(|(i, t)| {
                let [a, b, c] = t.map(node);
                let a2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                (!(a2 > 0.0)).then(|| {
            format!("triangle {i} {t:?} at {a:?}, {b:?}, {c:?} has no positive area (2A = {a2:e})")
        })
            });
    if let Some(e) = flat {
        return Err(e);
    }
    if mesh.lines.is_empty() {
        return Ok(());
    }
    let key = |a: u32, b: u32| ((a.min(b) as u64) << 32) | a.max(b) as u64;
    let mut on_line = vec![false; mesh.nodes.len()];
    let mut found: crate::quadtree::FastMap<u64, bool> = crate::quadtree::FastMap::default();
    for l in &mesh.lines {
        on_line[l[0] as usize] = true;
        on_line[l[1] as usize] = true;
        found.insert(key(l[0], l[1]), false);
    }
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if on_line[a as usize] && on_line[b as usize] {
                if let Some(f) = found.get_mut(&key(a, b)) {
                    *f = true;
                }
            }
        }
    }
    if let Some(l) = mesh.lines.iter().find(|l| !found[&key(l[0], l[1])]) {
        return Err(format!("line element {l:?} is not a side of any triangle"));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
