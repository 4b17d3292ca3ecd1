//! Topology check: each face is one connected piece with the model's number of holes.

use super::{CheckReport, DirectedSides};
use crate::model::Model;
use qdconvert_exporters::Mesh;
use std::collections::{HashMap, HashSet};

/// Each kept face of the model is meshed as one connected piece (triangles joined across
/// shared sides) whose Euler characteristic gives the face's number of holes (a loop that
/// passes a vertex twice counts as one more). Records the holes in `report`.
pub fn check_topology(
    model: &Model,
    mesh: &Mesh,
    directed: &DirectedSides,
    report: &mut CheckReport,
) -> Result<(), String> {
    let face_tags: HashMap<u32, usize> = {
        let mut m = HashMap::new();
        let mut next = 1u32;
        for (i, f) in model.faces.iter().enumerate() {
            if !f.attrs.remove {
                m.insert(next, i);
                next += 1;
            }
        }
        m
    };
    let mut tris_of: HashMap<u32, Vec<usize>> = HashMap::new();
    for (i, &s) in mesh.triangle_surface.iter().enumerate() {
        tris_of.entry(s).or_default().push(i);
    }
    // in tag order, so the first error named is the same on every run
    let mut in_order: Vec<(u32, usize)> = face_tags.iter().map(|(&t, &f)| (t, f)).collect();
    in_order.sort_unstable();
    for (tag, fi) in in_order {
        let Some(ts) = tris_of.get(&tag) else {
            return Err(format!("face {fi} (surface {tag}) has no triangles"));
        };
        // union-find over shared sides
        let idx: HashMap<usize, usize> = ts.iter().enumerate().map(|(k, &t)| (t, k)).collect();
        let mut parent: Vec<usize> = (0..ts.len()).collect();
        fn find(p: &mut [usize], x: usize) -> usize {
            let mut r = x;
            while p[r] != r {
                r = p[r];
            }
            let mut y = x;
            while p[y] != r {
                let n = p[y];
                p[y] = r;
                y = n;
            }
            r
        }
        let mut verts = HashSet::new();
        let mut sides = HashSet::new();
        for (k, &t) in ts.iter().enumerate() {
            let tri = mesh.triangles[t];
            for j in 0..3 {
                let (a, b) = (tri[j], tri[(j + 1) % 3]);
                verts.insert(a);
                sides.insert((a.min(b), a.max(b)));
                if let Some(&o) = directed.get(&(b, a)) {
                    if let Some(&ko) = idx.get(&o) {
                        let (ra, rb) = (find(&mut parent, k), find(&mut parent, ko));
                        parent[ra] = rb;
                    }
                }
            }
        }
        let roots: HashSet<usize> = (0..ts.len()).map(|k| find(&mut parent, k)).collect();
        if roots.len() != 1 {
            return Err(format!(
                "face {fi} (surface {tag}) is meshed in {} disconnected pieces",
                roots.len()
            ));
        }
        let chi = verts.len() as i64 - sides.len() as i64 + ts.len() as i64;
        let holes = 1 - chi;
        // A loop that passes a vertex twice (a pinched outline, a hole touching the outer
        // loop) joins two boundary stretches in one mesh node: each extra visit lowers the
        // Euler characteristic by one, as a hole does.
        let face = &model.faces[fi];
        let mut visits: HashMap<u32, i64> = HashMap::new();
        for lp in std::iter::once(&face.outer).chain(&face.holes) {
            for u in &lp.uses {
                let e = &model.edges[u.edge.0 as usize];
                let v = if u.forward { e.start } else { e.end };
                *visits.entry(v.0).or_default() += 1;
            }
        }
        let pinches: i64 = visits.values().map(|&n| n - 1).sum();
        let want = face.holes.len() as i64 + pinches;
        if holes != want {
            return Err(format!(
                "face {fi} (surface {tag}) has {holes} holes in the mesh, {want} in the model"
            ));
        }
        report.holes.insert(tag, holes as usize);
    }
    Ok(())
}
