//! Conformity check: no hanging nodes, no gaps, every line element on a triangle side.

use super::DirectedSides;
use qdconvert_exporters::Mesh;
use std::collections::{HashMap, HashSet};

/// Every directed side used once; a side bordering one triangle lies on a line element or
/// along the mesh's bounding box; every line element is a triangle side. Returns the
/// directed sides for the later checks.
pub fn check_conformity(mesh: &Mesh) -> Result<DirectedSides, String> {
    let mut directed: DirectedSides = HashMap::with_capacity(mesh.triangles.len() * 3);
    for (ti, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if directed.insert((a, b), ti).is_some() {
                return Err(format!(
                    "side {a}->{b} is used twice in the same direction (triangle {ti})"
                ));
            }
        }
    }
    let line_set: HashSet<(u32, u32)> = mesh
        .lines
        .iter()
        .map(|l| (l[0].min(l[1]), l[0].max(l[1])))
        .collect();
    let bb = mesh.bbox();
    let on_box =
        |p: [f64; 2]| p[0] == bb[0][0] || p[0] == bb[1][0] || p[1] == bb[0][1] || p[1] == bb[1][1];
    // the first offending side in triangle order, so the message is the same on every run
    let open = mesh
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])));
    for (a, b) in open {
        if !directed.contains_key(&(b, a)) {
            let key = (a.min(b), a.max(b));
            let (pa, pb) = (mesh.nodes[a as usize], mesh.nodes[b as usize]);
            let along_box = (pa[0] == pb[0] && (pa[0] == bb[0][0] || pa[0] == bb[1][0]))
                || (pa[1] == pb[1] && (pa[1] == bb[0][1] || pa[1] == bb[1][1]));
            if !(line_set.contains(&key) || along_box && on_box(pa) && on_box(pb)) {
                return Err(format!(
                    "side {a}->{b} ({pa:?} -> {pb:?}) borders one triangle but is neither a model curve nor the box: hanging node or gap"
                ));
            }
        }
    }
    for l in &mesh.lines {
        if !directed.contains_key(&(l[0], l[1])) && !directed.contains_key(&(l[1], l[0])) {
            return Err(format!(
                "line element {:?} is not a side of any triangle",
                l
            ));
        }
    }
    Ok(directed)
}
