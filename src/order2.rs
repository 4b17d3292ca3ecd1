//! Second-order elements (`--order 2`): 6-node triangles and 3-node lines whose mid-edge
//! nodes on model curves lie on the exact curves.
//!
//! The thesis meshes with straight elements; a solver of second order (Palace, MFEM, Elmer
//! with quadratic elements) converges at its full rate only when curved boundaries are
//! curved in the mesh too. The linear mesh is elevated after it is final (merged, refined,
//! checked), so every guarantee of the linear mesh holds for its corners:
//!
//! * the mid node of a line element of a model edge is the curve's point at the parameter
//!   midpoint of the element's ends (the ends' parameters are those of the edge's vertices
//!   at the chain's ends and the curve's closest points in between, kept in order), so it
//!   lies on the exact curve; the air box's sides are straight;
//! * every other triangle side gets its midpoint;
//! * a triangle whose curved sides would fold it (the Jacobian of the quadratic map not
//!   positive at a node or the centroid) has those sides straightened — their mid nodes go
//!   back to the chord's midpoint, for every element sharing them — and is counted in
//!   [`Order2Report::straightened`].
//!
//! Mid nodes are numbered after the corner nodes: first those of the line elements in line
//! order, then those of the other sides in triangle order; each is classified on the curve
//! of its line element, else on the surface of the first triangle using it. The result is a
//! function of the linear mesh alone, so it is the same for any number of threads.

use crate::classify::Tags;
use crate::model::Model;
use qdconvert_exporters::{EntityRef, Mesh};
use qdconvert_geom::P2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// What the elevation to second order did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Order2Report {
    /// Line elements whose mid node was put on a curve off the chord's midpoint.
    pub curved: usize,
    /// Curved sides put back straight because an element would have folded.
    pub straightened: usize,
}

/// Elevates the linear `mesh` of `model` to second order in place (module doc).
pub(crate) fn elevate(model: &Model, mesh: &mut Mesh, exterior: bool) -> Order2Report {
    let tags = Tags::new(model, exterior);
    let edge_of = tags.edge_of_tag();
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut report = Order2Report::default();
    let mut mid: HashMap<(u32, u32), u32> =
        HashMap::with_capacity(mesh.triangles.len() * 3 / 2 + mesh.lines.len());
    // the chord midpoint of each curved side, to straighten it
    let mut chord_mid: HashMap<u32, [f64; 2]> = HashMap::new();
    let node = |mesh: &Mesh, v: u32| P2::new(mesh.nodes[v as usize][0], mesh.nodes[v as usize][1]);

    // 1. line elements: chains per curve, in mesh order
    let mut by_curve: Vec<(u32, Vec<usize>)> = Vec::new();
    let mut slot: HashMap<u32, usize> = HashMap::new();
    for (i, &c) in mesh.line_curve.iter().enumerate() {
        let k = *slot.entry(c).or_insert_with(|| {
            by_curve.push((c, Vec::new()));
            by_curve.len() - 1
        });
        by_curve[k].1.push(i);
    }
    let mut line_mid = vec![0u32; mesh.lines.len()];
    for (c, lines) in &by_curve {
        let edge = edge_of.get(c).map(|&e| &model.edges[e]);
        let mut t_prev = edge.map_or(0.0, |e| e.t0);
        for (k, &l) in lines.iter().enumerate() {
            let [a, b] = mesh.lines[l];
            let (pa, pb) = (node(mesh, a), node(mesh, b));
            let chord = pa.mid(pb);
            let p = match edge {
                Some(e) => {
                    let curve = &model.curves[e.curve.0 as usize];
                    let tb = if k + 1 == lines.len() {
                        e.t1
                    } else {
                        curve.closest(pb).0.clamp(t_prev, e.t1)
                    };
                    let p = curve.eval(0.5 * (t_prev + tb));
                    t_prev = tb;
                    p
                }
                None => chord,
            };
            let id = mesh.nodes.len() as u32;
            mesh.nodes.push([p.x, p.y]);
            mesh.node_entity.push(EntityRef { dim: 1, tag: *c });
            // a straight edge's parameter midpoint differs from the chord's by rounding only
            if p.dist(chord) > 1e-9 * pa.dist(pb) {
                report.curved += 1;
                chord_mid.insert(id, [chord.x, chord.y]);
            }
            mid.insert(key(a, b), id);
            line_mid[l] = id;
        }
    }

    // 2. every other side: its midpoint, on the first triangle's surface
    let mut triangle_mid = Vec::with_capacity(mesh.triangles.len());
    for t in 0..mesh.triangles.len() {
        let tri = mesh.triangles[t];
        let mut m = [0u32; 3];
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            m[k] = *mid.entry(key(a, b)).or_insert_with(|| {
                let p = node(mesh, a).mid(node(mesh, b));
                let id = mesh.nodes.len() as u32;
                mesh.nodes.push([p.x, p.y]);
                mesh.node_entity.push(EntityRef {
                    dim: 2,
                    tag: mesh.triangle_surface[t],
                });
                id
            });
        }
        triangle_mid.push(m);
    }

    // 3. no folded element: straighten the curved sides of those that would fold
    loop {
        let mut changed = false;
        for (t, &mids) in triangle_mid.iter().enumerate() {
            let tri = mesh.triangles[t];
            if !mids.iter().any(|v| chord_mid.contains_key(v)) {
                continue;
            }
            let corners = tri.map(|v| node(mesh, v));
            let m = mids.map(|v| node(mesh, v));
            if !folds(corners, m) {
                continue;
            }
            for v in mids {
                if let Some(p) = chord_mid.remove(&v) {
                    mesh.nodes[v as usize] = p;
                    report.straightened += 1;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    mesh.line_mid = line_mid;
    mesh.triangle_mid = triangle_mid;
    report
}

/// True when the quadratic triangle with corners `c` and mid-edge nodes `m` (sides 0-1,
/// 1-2, 2-0) has a Jacobian that is not positive at one of its six nodes or its centroid.
fn folds(c: [P2; 3], m: [P2; 3]) -> bool {
    let area2 = (c[1] - c[0]).cross(c[2] - c[0]);
    // barycentric (l1, l2, l3) of the sample points: nodes, then the centroid
    let samples = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.5, 0.5, 0.0],
        [0.0, 0.5, 0.5],
        [0.5, 0.0, 0.5],
        [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
    ];
    let x = [c[0], c[1], c[2], m[0], m[1], m[2]];
    samples.iter().any(|&[l1, l2, l3]| {
        // derivatives of the six shape functions by xi (l2) and eta (l3), l1 = 1 - xi - eta
        let dxi = [
            -(4.0 * l1 - 1.0),
            4.0 * l2 - 1.0,
            0.0,
            4.0 * (l1 - l2),
            4.0 * l3,
            -4.0 * l3,
        ];
        let deta = [
            -(4.0 * l1 - 1.0),
            0.0,
            4.0 * l3 - 1.0,
            -4.0 * l2,
            4.0 * l2,
            4.0 * (l1 - l3),
        ];
        let (mut gx, mut gy) = (P2::new(0.0, 0.0), P2::new(0.0, 0.0));
        for i in 0..6 {
            gx = gx + x[i] * dxi[i];
            gy = gy + x[i] * deta[i];
        }
        !(gx.cross(gy) > 1e-9 * area2)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Mcp, ModelBuilder};
    use crate::{mesh_model, MeshOptions};

    #[test]
    fn mid_nodes_of_a_circle_lie_on_it_and_no_element_folds() {
        let mut b = ModelBuilder::new();
        let pts = [(0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (0.0, 3.0)].map(|(x, y)| P2::new(x, y));
        let outer = b.polygon(&pts).0;
        let hole = b.circle(P2::new(1.4, 1.6), 0.9);
        let f = b.face(outer, vec![hole]);
        b.face_attrs(f).mcp = Some(Mcp::Depth(4));
        let model = b.build().unwrap();
        let o = MeshOptions {
            second_order: true,
            ..MeshOptions::default()
        };
        let r = mesh_model(&model, &o).unwrap();
        let m = &r.mesh;
        m.validate().unwrap();
        let rep = r.stats.second_order.clone().unwrap();
        assert!(rep.curved > 0);
        let mut on_circle = 0;
        for (l, &v) in m.line_mid.iter().enumerate() {
            let p = m.nodes[v as usize];
            let [a, b] = m.lines[l].map(|u| m.nodes[u as usize]);
            let r_of = |q: [f64; 2]| (q[0] - 1.4).hypot(q[1] - 1.6);
            if (r_of(a) - 0.9).abs() < 1e-9 && (r_of(b) - 0.9).abs() < 1e-9 {
                assert!(
                    (r_of(p) - 0.9).abs() < 1e-12,
                    "mid node {p:?} off the circle"
                );
                on_circle += 1;
            } else {
                // the square's sides: the chord's midpoint
                assert!((p[0] - 0.5 * (a[0] + b[0])).abs() < 1e-12);
                assert!((p[1] - 0.5 * (a[1] + b[1])).abs() < 1e-12);
            }
        }
        assert!(on_circle > 16);
        for (t, tri) in m.triangles.iter().enumerate() {
            let c = tri.map(|v| P2::new(m.nodes[v as usize][0], m.nodes[v as usize][1]));
            let mid =
                m.triangle_mid[t].map(|v| P2::new(m.nodes[v as usize][0], m.nodes[v as usize][1]));
            assert!(!folds(c, mid), "triangle {t} folds");
        }
    }

    #[test]
    fn a_straight_triangle_does_not_fold_and_a_bent_one_does() {
        let c = [P2::new(0.0, 0.0), P2::new(1.0, 0.0), P2::new(0.0, 1.0)];
        let straight = [P2::new(0.5, 0.0), P2::new(0.5, 0.5), P2::new(0.0, 0.5)];
        assert!(!folds(c, straight));
        // a slightly curved side is fine, one bent past the opposite corner is not
        let mut m = straight;
        m[0] = P2::new(0.5, -0.1);
        assert!(!folds(c, m));
        m[0] = P2::new(0.5, 0.8);
        assert!(folds(c, m));
    }
}
