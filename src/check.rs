//! One invariant checker for meshes (STYLE practice 5), used by unit, property and
//! end-to-end tests alike.
//!
//! [`sanity_check`] verifies, for a [`Mesh`] made from a [`Model`]:
//! * the mesh's own consistency ([`Mesh::validate`]), positive (counter-clockwise) areas;
//! * no two nodes at the same coordinates;
//! * conformity: every directed triangle side is used once, every interior side by exactly
//!   two triangles in opposite directions, and a side used once lies on a model curve (a
//!   line element) or on the boundary of the meshed box — so there are no hanging nodes;
//! * every line element is a side of a triangle, and the line elements of each curve form
//!   one chain from its start vertex to its end vertex;
//! * each surface's triangle area equals the area of the polygon of its boundary chords
//!   (relative 1e-9);
//! * each face's triangles form one connected piece whose Euler characteristic gives the
//!   face's number of holes.

use crate::model::Model;
use qdconvert_exporters::Mesh;
use std::collections::{BTreeMap, HashMap, HashSet};

/// Figures gathered while checking.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CheckReport {
    /// Area of each surface, by tag.
    pub surface_area: HashMap<u32, f64>,
    /// Holes found in each face surface, by tag.
    pub holes: HashMap<u32, usize>,
}

/// Checks every invariant listed in the module documentation; the error names the first
/// violation found.
pub fn sanity_check(model: &Model, mesh: &Mesh) -> Result<CheckReport, String> {
    mesh.validate().map_err(|e| e.to_string())?;
    let mut seen = HashSet::with_capacity(mesh.nodes.len());
    for (i, p) in mesh.nodes.iter().enumerate() {
        if !seen.insert((p[0].to_bits(), p[1].to_bits())) {
            return Err(format!("node {i} at {p:?} duplicates another node"));
        }
    }
    // directed sides
    let mut directed: HashMap<(u32, u32), usize> = HashMap::with_capacity(mesh.triangles.len() * 3);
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
    for &(a, b) in directed.keys() {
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
    // chains per curve
    let mut by_curve: HashMap<u32, Vec<[u32; 2]>> = HashMap::new();
    for (l, &c) in mesh.lines.iter().zip(&mesh.line_curve) {
        by_curve.entry(c).or_default().push(*l);
    }
    let point_node: HashMap<u32, u32> = mesh.points.iter().map(|p| (p.tag, p.node)).collect();
    for c in &mesh.curves {
        let Some(ls) = by_curve.get(&c.tag) else {
            return Err(format!("curve {} has no line elements", c.tag));
        };
        if ls[0][0] != point_node[&c.start] || ls[ls.len() - 1][1] != point_node[&c.end] {
            return Err(format!(
                "curve {}'s line chain does not run from its start to its end point",
                c.tag
            ));
        }
        for w in ls.windows(2) {
            if w[0][1] != w[1][0] {
                return Err(format!(
                    "curve {}'s line elements are not a chain at {:?} {:?}",
                    c.tag, w[0], w[1]
                ));
            }
        }
    }
    // areas
    // Both sums carry rounding of about one unit per term of their magnitude; the sums of
    // magnitudes bound it (a sliver far from the origin has terms far larger than its area).
    let mut report = CheckReport::default();
    let mut magnitude: BTreeMap<u32, f64> = BTreeMap::new();
    for (t, &s) in mesh.triangles.iter().zip(&mesh.triangle_surface) {
        let [a, b, c] = t.map(|v| mesh.nodes[v as usize]);
        let (x, y) = ((b[0] - a[0]) * (c[1] - a[1]), (b[1] - a[1]) * (c[0] - a[0]));
        *report.surface_area.entry(s).or_default() += 0.5 * (x - y);
        *magnitude.entry(s).or_default() += 0.5 * (x.abs() + y.abs());
    }
    for s in &mesh.surfaces {
        let mut poly_area = 0.0;
        let mut poly_magnitude = 0.0;
        // a node of the surface's own boundary as the origin keeps the terms small
        let o = s
            .boundary
            .first()
            .and_then(|b| by_curve.get(&(b.unsigned_abs() as u32)))
            .and_then(|ls| ls.first())
            .map_or(mesh.nodes[0], |l| mesh.nodes[l[0] as usize]);
        for &b in &s.boundary {
            let ls = &by_curve[&(b.unsigned_abs() as u32)];
            for l in ls {
                let (p, q) = if b > 0 { (l[0], l[1]) } else { (l[1], l[0]) };
                let (p, q) = (mesh.nodes[p as usize], mesh.nodes[q as usize]);
                let (x, y) = ((p[0] - o[0]) * (q[1] - o[1]), (p[1] - o[1]) * (q[0] - o[0]));
                poly_area += 0.5 * (x - y);
                poly_magnitude += 0.5 * (x.abs() + y.abs());
            }
        }
        let area = report.surface_area.get(&s.tag).copied().unwrap_or(0.0);
        let rounding =
            8.0 * f64::EPSILON * (poly_magnitude + magnitude.get(&s.tag).copied().unwrap_or(0.0));
        let kept_faces = model.faces.iter().filter(|f| !f.attrs.remove).count() as u32;
        let has_box = mesh
            .physical_groups
            .iter()
            .any(|g| g.dim == 1 && g.name == "exterior_boundary");
        let is_exterior_without_box = s.tag > kept_faces && !has_box;
        if !is_exterior_without_box
            && (area - poly_area).abs() > 1e-9 * area.abs().max(poly_area.abs()) + rounding
        {
            return Err(format!(
                "surface {}: triangle area {area} differs from its chord polygon area {poly_area}",
                s.tag
            ));
        }
    }
    // topology of each face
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
    for (&tag, &fi) in &face_tags {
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
    Ok(report)
}
