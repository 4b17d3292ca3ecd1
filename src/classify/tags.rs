//! Entity tags of the output: kept faces (and the exterior) are surfaces, edges bounding a
//! kept region are curves, their vertices and embedded vertices are points.

use super::*;

/// Entity tags of the output.
pub(crate) struct Tags {
    pub face_tag: Vec<u32>,
    pub exterior_tag: u32,
    pub edge_tag: Vec<u32>,
    pub vertex_tag: Vec<u32>,
    /// First free curve tag and point tag (for the air box).
    pub next_curve: u32,
    pub next_point: u32,
}

impl Tags {
    /// The model edge of each curve tag (the air box's sides have none).
    pub(crate) fn edge_of_tag(&self) -> crate::quadtree::FastMap<u32, usize> {
        self.edge_tag
            .iter()
            .enumerate()
            .filter(|(_, &t)| t != 0)
            .map(|(i, &t)| (t, i))
            .collect()
    }

    pub(crate) fn new(model: &Model, exterior: bool) -> Tags {
        let nfaces = model.faces.len();
        // Surface tags: kept faces in order, then the exterior.
        let mut face_tag = vec![0u32; nfaces];
        let mut next = 1u32;
        for (i, f) in model.faces.iter().enumerate() {
            if !f.attrs.remove {
                face_tag[i] = next;
                next += 1;
            }
        }
        let exterior_tag = if exterior { next } else { 0 };
        let side_kept = |s: Side| match s {
            Side::Face(f) => face_tag[f.0 as usize] != 0,
            Side::Exterior => exterior,
        };
        // Kept edges and vertices.
        let mut edge_tag = vec![0u32; model.edges.len()];
        let mut nt = 1u32;
        for (i, s) in model.sides.iter().enumerate() {
            if side_kept(s[0]) || side_kept(s[1]) {
                edge_tag[i] = nt;
                nt += 1;
            }
        }
        let mut vertex_kept = vec![false; model.vertices.len()];
        for (i, e) in model.edges.iter().enumerate() {
            if edge_tag[i] != 0 {
                vertex_kept[e.start.0 as usize] = true;
                vertex_kept[e.end.0 as usize] = true;
            }
        }
        for (fi, f) in model.faces.iter().enumerate() {
            if face_tag[fi] != 0 {
                for v in &f.embedded_vertices {
                    vertex_kept[v.0 as usize] = true;
                }
            }
        }
        let mut vertex_tag = vec![0u32; model.vertices.len()];
        let mut vt = 1u32;
        for (i, k) in vertex_kept.iter().enumerate() {
            if *k {
                vertex_tag[i] = vt;
                vt += 1;
            }
        }
        Tags {
            face_tag,
            exterior_tag,
            edge_tag,
            vertex_tag,
            next_curve: nt,
            next_point: vt,
        }
    }

    /// Surface tag of a label; 0 when it produces no triangles.
    #[inline]
    pub(crate) fn surface(&self, l: Label) -> u32 {
        match l {
            Label::Face(f) => self.face_tag[f as usize],
            Label::Exterior => self.exterior_tag,
            Label::Unknown => 0,
        }
    }
}
