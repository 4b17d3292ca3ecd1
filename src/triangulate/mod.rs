//! Successive triangulation (thesis §2.1.2): every leaf of the partition is triangulated on
//! its own, in parallel, from its perimeter nodes, its interior nodes and its chords.
//!
//! * **Empty leaves** (no chords, no interior node) whose perimeter holds only corners and
//!   hanging side midpoints use templates (thesis Fig. 3.1): no midpoint — two triangles
//!   split along the lower-left/upper-right diagonal (Q = 0.8660 each); one midpoint — a fan
//!   from it (one isosceles triangle, Q = 4√3/7 ≈ 0.9897, and two 1:2 right triangles,
//!   Q = 2√3/5 ≈ 0.6928); two or more — a fan from the cell centre (all Q = √3/2 ≈ 0.8660).
//! * **Other leaves** use a constrained Delaunay triangulation (`spade`) of the perimeter
//!   nodes, interior nodes and chords as constraints. The perimeter is fixed (every point on
//!   a side is a node shared with the neighbour, see `quadtree`), so neighbouring cells
//!   conform without Steiner points on their sides (thesis approach (a), §2.1.2).
//! * **Labels**: each chord gives the model face on its left and right; those seed a flood
//!   fill across non-constraint edges inside the cell. Leaves without chords take the label
//!   the partition gave them.
//!
//! The output of a leaf depends only on the leaf, so the result is identical for any number
//! of threads; the caller numbers nodes in quadtree order afterwards.

use crate::quadtree::{Label, Tree};
use qdconvert_geom::P2;
use rayon::prelude::*;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// Marks a triangle corner that refers to one of the leaf's own new nodes
/// ([`CellMesh::extra`]) rather than a node of the tree.
pub(crate) const LOCAL: u32 = 1 << 31;

/// The triangles of one leaf.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct CellMesh {
    /// New nodes made in this leaf (a template's centre), unit frame.
    pub extra: Vec<P2>,
    /// Triangles, counter-clockwise: tree node ids, or `LOCAL | i` for `extra[i]`.
    pub tris: Vec<[u32; 3]>,
    /// Label of each triangle.
    pub labels: Vec<Label>,
}

/// Why a leaf could not be triangulated (a bug; the partition guarantees valid input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TriangulateError {
    /// The CDT rejected the input or lost a constraint.
    #[error("internal error: triangulation of the cell at ({x}, {y}) failed: {what}; please report this with the input")]
    Cell {
        /// Location (unit frame of the root cell).
        x: f64,
        /// Location.
        y: f64,
        /// What failed.
        what: String,
    },
}

/// Triangulates every leaf (in parallel) and returns the leaves in Z order with their
/// triangles.
pub(crate) fn triangulate(tree: &Tree) -> Result<Vec<(u32, CellMesh)>, TriangulateError> {
    let leaves = tree.leaves();
    leaves
        .par_iter()
        .map(|&c| triangulate_leaf(tree, c).map(|m| (c, m)))
        .collect()
}

fn cell_error(tree: &Tree, c: u32, what: impl Into<String>) -> TriangulateError {
    let p = tree.cell_box(c).center();
    TriangulateError::Cell {
        x: p.x,
        y: p.y,
        what: what.into(),
    }
}

/// Triangulates one leaf.
pub(crate) fn triangulate_leaf(tree: &Tree, c: u32) -> Result<CellMesh, TriangulateError> {
    let perim = tree.perimeter(c);
    let chords = tree.chords(c);
    let interior = tree.interior_nodes(c);
    let label = tree.cells[c as usize].label;
    if chords.is_empty() && interior.is_empty() {
        if let Some(m) = template(tree, c, &perim, label) {
            return Ok(m);
        }
    }
    let pts: Vec<u32> = perim.iter().chain(interior.iter()).copied().collect();
    let index = |n: u32| pts.iter().position(|&q| q == n);
    let mut edges = Vec::with_capacity(chords.len());
    for ch in &chords {
        let (Some(a), Some(b)) = (index(ch.a), index(ch.b)) else {
            return Err(cell_error(
                tree,
                c,
                "a chord ends at a node that is not in the cell",
            ));
        };
        edges.push([a, b]);
    }
    let vertices: Vec<Point2<f64>> = pts
        .iter()
        .map(|&n| {
            let p = tree.nodes[n as usize];
            Point2::new(p.x, p.y)
        })
        .collect();
    let mut conflict = false;
    let cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(
        vertices,
        edges.clone(),
        |_| conflict = true,
    )
    .map_err(|e| cell_error(tree, c, format!("{e:?}")))?;
    if conflict || cdt.num_vertices() != pts.len() {
        return Err(cell_error(tree, c, "chords conflict or nodes coincide"));
    }
    let handles: Vec<_> = cdt.vertices().map(|v| v.fix()).collect();
    let nf = cdt.all_faces().len();
    let mut face_tri = vec![usize::MAX; nf];
    let mut tris = Vec::with_capacity(cdt.num_inner_faces());
    for f in cdt.inner_faces() {
        face_tri[f.fix().index()] = tris.len();
        let vs = f.vertices();
        tris.push(vs.map(|v| pts[v.fix().index()]));
    }
    let mut labels = vec![Label::Unknown; tris.len()];
    if chords.is_empty() {
        labels.fill(label);
        return Ok(CellMesh {
            extra: Vec::new(),
            tris,
            labels,
        });
    }
    // Seeds from chords and from pieces running along the perimeter.
    let mut seeds: Vec<(usize, Label)> = Vec::new();
    let seed_edge =
        |a: usize, b: usize, left: Label, right: Label, seeds: &mut Vec<(usize, Label)>| -> bool {
            match cdt.get_edge_from_neighbors(handles[a], handles[b]) {
                Some(e) => {
                    if let Some(f) = e.face().as_inner() {
                        seeds.push((face_tri[f.fix().index()], left));
                    }
                    if let Some(f) = e.rev().face().as_inner() {
                        seeds.push((face_tri[f.fix().index()], right));
                    }
                    true
                }
                None => false,
            }
        };
    for (ch, &[a, b]) in chords.iter().zip(&edges) {
        let s = tree.edge_sides[ch.edge as usize];
        if !seed_edge(a, b, s[0], s[1], &mut seeds) {
            return Err(cell_error(
                tree,
                c,
                "a chord is missing from the triangulation",
            ));
        }
    }
    let bb = tree.cell_box(c);
    if let Some(ct) = &tree.cells[c as usize].content {
        for pc in ct.pieces.iter().filter(|p| tree.on_side(p, &bb).is_some()) {
            let (a, b) = (tree.nodes[pc.a as usize], tree.nodes[pc.b as usize]);
            let inside = tree.interior_side_label(pc, bb.center());
            for i in 0..perim.len() {
                let j = (i + 1) % perim.len();
                let m = tree.nodes[perim[i] as usize].mid(tree.nodes[perim[j] as usize]);
                if crate::quadtree::on_segment(a, b, m) {
                    seed_edge(i, j, inside, inside, &mut seeds);
                }
            }
        }
    }
    // Flood fill across non-constraint edges.
    let mut stack = Vec::new();
    for (t, l) in seeds {
        if labels[t] == Label::Unknown {
            labels[t] = l;
            stack.push(t);
        } else if labels[t] != l {
            return Err(cell_error(tree, c, "conflicting face labels"));
        }
    }
    let faces: Vec<_> = cdt.inner_faces().collect();
    while let Some(t) = stack.pop() {
        for e in faces[t].adjacent_edges() {
            if e.is_constraint_edge() {
                continue;
            }
            if let Some(f) = e.rev().face().as_inner() {
                let u = face_tri[f.fix().index()];
                if labels[u] == Label::Unknown {
                    labels[u] = labels[t];
                    stack.push(u);
                } else if labels[u] != labels[t] {
                    return Err(cell_error(tree, c, "conflicting face labels"));
                }
            }
        }
    }
    if labels.contains(&Label::Unknown) {
        return Err(cell_error(tree, c, "a region of the cell touches no chord"));
    }
    Ok(CellMesh {
        extra: Vec::new(),
        tris,
        labels,
    })
}

/// Template triangulation of an empty leaf whose perimeter holds corners and side
/// midpoints only; `None` for any other perimeter.
fn template(tree: &Tree, c: u32, perim: &[u32], label: Label) -> Option<CellMesh> {
    let bb = tree.cell_box(c);
    let center = bb.center();
    // perimeter positions: corners at 0, 2, 4, 6 of an 8-slot ring, midpoints at odd slots
    let mut ring: [Option<u32>; 8] = [None; 8];
    for &n in perim {
        let p = tree.nodes[n as usize];
        let slot = match (p.x, p.y) {
            (x, y) if x == bb.min.x && y == bb.min.y => 0,
            (x, y) if x == center.x && y == bb.min.y => 1,
            (x, y) if x == bb.max.x && y == bb.min.y => 2,
            (x, y) if x == bb.max.x && y == center.y => 3,
            (x, y) if x == bb.max.x && y == bb.max.y => 4,
            (x, y) if x == center.x && y == bb.max.y => 5,
            (x, y) if x == bb.min.x && y == bb.max.y => 6,
            (x, y) if x == bb.min.x && y == center.y => 7,
            _ => return None,
        };
        ring[slot] = Some(n);
    }
    let corners = [ring[0]?, ring[2]?, ring[4]?, ring[6]?];
    let mids: Vec<usize> = (0..4).filter(|&k| ring[2 * k + 1].is_some()).collect();
    let mut tris = Vec::new();
    let mut extra = Vec::new();
    match mids.len() {
        0 => {
            let [bl, br, tr, tl] = corners;
            tris.push([bl, br, tr]);
            tris.push([bl, tr, tl]);
        }
        1 => {
            let s = 2 * mids[0] + 1;
            let m = ring[s]?;
            // fan from the midpoint over the other ring nodes in order
            let order: Vec<u32> = (1..8)
                .map(|k| (s + k) % 8)
                .filter_map(|k| ring[k])
                .collect();
            for w in order.windows(2) {
                tris.push([m, w[0], w[1]]);
            }
        }
        _ => {
            extra.push(center);
            let cn = LOCAL;
            let order: Vec<u32> = (0..8).filter_map(|k| ring[k]).collect();
            for i in 0..order.len() {
                tris.push([cn, order[i], order[(i + 1) % order.len()]]);
            }
        }
    }
    let labels = vec![label; tris.len()];
    Some(CellMesh {
        extra,
        tris,
        labels,
    })
}
