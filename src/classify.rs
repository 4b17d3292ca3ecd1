//! Classification and output (DESIGN "Classification and output"): turns the per-leaf
//! triangles into the neutral [`Mesh`], with every node and element tagged with the model
//! entity it lies on.
//!
//! * Nodes are numbered in quadtree (Z) order of first use, so the numbering is canonical
//!   and independent of thread count.
//! * Model vertices are points (dim 0), model edges are chains of line elements (dim 1)
//!   running in the edge's direction, kept faces are surfaces (dim 2). A node is classified
//!   on the lowest-dimensional kept entity it lies on.
//! * Removed faces and (unless asked for) the exterior produce no triangles. A meshed
//!   exterior is one more surface; when the root cell does not touch the model, its four
//!   sides become curves of their own (the air-box boundary) in a physical group
//!   `exterior_boundary`.
//! * Physical groups: a face's `physical` attribute, else its source layer, else
//!   `face<N>`; faces sharing a name share the group. Edges and vertices get groups only
//!   from their `physical` attribute.

use crate::model::{Model, Side};
use crate::quadtree::{Label, NodeKind, Tree, NONE};
use crate::triangulate::{CellMesh, LOCAL};
use qdconvert_exporters::{
    CurveEntity, EntityRef, Mesh, PhysicalGroup, PointEntity, SurfaceEntity,
};
use qdconvert_geom::P2;
use std::collections::BTreeMap;

/// Output options of classification.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ClassifyOptions {
    pub exterior: bool,
    pub partitions: u32,
}

/// Builds the mesh from the triangulated leaves (given in Z order).
pub(crate) fn assemble(
    model: &Model,
    tree: &Tree,
    cells: &[(u32, CellMesh)],
    opts: &ClassifyOptions,
) -> Mesh {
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
    let exterior_tag = if opts.exterior { next } else { 0 };
    let surface_of = |l: Label| -> u32 {
        match l {
            Label::Face(f) => face_tag[f as usize],
            Label::Exterior => exterior_tag,
            Label::Unknown => 0,
        }
    };
    let side_kept = |s: Side| match s {
        Side::Face(f) => face_tag[f.0 as usize] != 0,
        Side::Exterior => opts.exterior,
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

    let frame = tree.frame();
    let mut mesh = Mesh {
        num_partitions: 1,
        unit: String::new(),
        ..Default::default()
    };
    let mut out_id = vec![NONE; tree.nodes.len()];
    let mut node_surface: Vec<u32> = Vec::new();
    let mut node_tree: Vec<u32> = Vec::new(); // tree node of each output node, NONE for local
    let mut leaf_tris: Vec<usize> = Vec::with_capacity(cells.len());
    for (c, cm) in cells {
        let depth = tree.cells[*c as usize].depth;
        let before = mesh.triangles.len();
        let mut local_id = vec![NONE; cm.extra.len()];
        for (t, &l) in cm.tris.iter().zip(&cm.labels) {
            let s = surface_of(l);
            if s == 0 {
                continue;
            }
            let mut tri = [0u32; 3];
            for (k, &v) in t.iter().enumerate() {
                let slot = if v & LOCAL != 0 {
                    &mut local_id[(v & !LOCAL) as usize]
                } else {
                    &mut out_id[v as usize]
                };
                if *slot == NONE {
                    *slot = mesh.nodes.len() as u32;
                    let p = if v & LOCAL != 0 {
                        cm.extra[(v & !LOCAL) as usize]
                    } else {
                        tree.nodes[v as usize]
                    };
                    let q = frame.to_model(p);
                    mesh.nodes.push([q.x, q.y]);
                    node_surface.push(s);
                    node_tree.push(if v & LOCAL != 0 { NONE } else { v });
                }
                tri[k] = *slot;
            }
            mesh.triangles.push(tri);
            mesh.triangle_surface.push(s);
            mesh.triangle_depth.push(depth);
        }
        leaf_tris.push(mesh.triangles.len() - before);
    }
    // Line elements: the chain of nodes along each kept edge, in parameter order.
    let mut anchors: Vec<(u32, f64, u32)> = Vec::new();
    for (c, _) in cells {
        if let Some(ct) = &tree.cells[*c as usize].content {
            for p in &ct.pieces {
                if edge_tag[p.edge as usize] != 0 {
                    anchors.push((p.edge, p.ta, p.a));
                    anchors.push((p.edge, p.tb, p.b));
                }
            }
        }
    }
    anchors.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)));
    anchors.dedup_by(|x, y| x.0 == y.0 && x.2 == y.2 && x.1 == y.1);
    let mut ensure =
        |n: u32, mesh: &mut Mesh, node_surface: &mut Vec<u32>, node_tree: &mut Vec<u32>| -> u32 {
            if out_id[n as usize] == NONE {
                out_id[n as usize] = mesh.nodes.len() as u32;
                let q = frame.to_model(tree.nodes[n as usize]);
                mesh.nodes.push([q.x, q.y]);
                node_surface.push(0);
                node_tree.push(n);
            }
            out_id[n as usize]
        };
    let mut i = 0;
    while i < anchors.len() {
        let e = anchors[i].0;
        let mut j = i;
        while j < anchors.len() && anchors[j].0 == e {
            j += 1;
        }
        let chain = &anchors[i..j];
        for w in chain.windows(2) {
            if w[0].2 != w[1].2 {
                let a = ensure(w[0].2, &mut mesh, &mut node_surface, &mut node_tree);
                let b = ensure(w[1].2, &mut mesh, &mut node_surface, &mut node_tree);
                mesh.lines.push([a, b]);
                mesh.line_curve.push(edge_tag[e as usize]);
            }
        }
        i = j;
    }
    // Model vertices as point entities (embedded vertices may be used by no element yet).
    for (v, &tag) in vertex_tag.iter().enumerate() {
        if tag != 0 {
            let n = ensure(
                tree.vertex_node[v],
                &mut mesh,
                &mut node_surface,
                &mut node_tree,
            );
            mesh.points.push(PointEntity {
                tag,
                node: n,
                physicals: Vec::new(),
            });
        }
    }
    // Classification of nodes.
    mesh.node_entity = node_tree
        .iter()
        .zip(&node_surface)
        .map(|(&tn, &s)| {
            let kind = if tn == NONE {
                NodeKind::Corner
            } else {
                tree.kinds[tn as usize]
            };
            match kind {
                NodeKind::Vertex(v) if vertex_tag[v as usize] != 0 => EntityRef {
                    dim: 0,
                    tag: vertex_tag[v as usize],
                },
                NodeKind::OnEdge(e, _) if edge_tag[e as usize] != 0 => EntityRef {
                    dim: 1,
                    tag: edge_tag[e as usize],
                },
                _ => EntityRef { dim: 2, tag: s },
            }
        })
        .collect();
    // A node with surface 0 was added for a line or point only; it is on its edge/vertex.
    // (Any remaining dim-2 tag 0 would be a bug caught by Mesh::validate.)

    // Entities.
    let mut phys: BTreeMap<(u8, String), u32> = BTreeMap::new();
    let phys_tag = |dim: u8, name: &str, phys: &mut BTreeMap<(u8, String), u32>| -> u32 {
        let n = phys.len() as u32 + 1;
        let key = (dim, name.to_string());
        *phys.entry(key).or_insert(n)
    };
    for (i, v) in model.vertices.iter().enumerate() {
        if let (Some(name), true) = (&v.attrs.physical, vertex_tag[i] != 0) {
            let t = phys_tag(0, name, &mut phys);
            if let Some(p) = mesh.points.iter_mut().find(|p| p.tag == vertex_tag[i]) {
                p.physicals.push(t);
            }
        }
    }
    for (i, e) in model.edges.iter().enumerate() {
        if edge_tag[i] == 0 {
            continue;
        }
        let mut physicals = Vec::new();
        if let Some(name) = &e.attrs.physical {
            physicals.push(phys_tag(1, name, &mut phys));
        }
        mesh.curves.push(CurveEntity {
            tag: edge_tag[i],
            start: vertex_tag[e.start.0 as usize],
            end: vertex_tag[e.end.0 as usize],
            physicals,
        });
    }
    for (i, f) in model.faces.iter().enumerate() {
        if face_tag[i] == 0 {
            continue;
        }
        let name = f
            .attrs
            .physical
            .clone()
            .or_else(|| f.origin.layer.clone())
            .unwrap_or_else(|| format!("face{}", face_tag[i]));
        let t = phys_tag(2, &name, &mut phys);
        let mut boundary = Vec::new();
        for lp in std::iter::once(&f.outer).chain(f.holes.iter()) {
            for u in &lp.uses {
                let tag = edge_tag[u.edge.0 as usize] as i64;
                boundary.push(if u.forward { tag } else { -tag });
            }
        }
        mesh.surfaces.push(SurfaceEntity {
            tag: face_tag[i],
            boundary,
            physicals: vec![t],
        });
    }
    if opts.exterior {
        let t = phys_tag(2, "exterior", &mut phys);
        let mut boundary = Vec::new();
        for (i, s) in model.sides.iter().enumerate() {
            if edge_tag[i] != 0 {
                if s[0] == Side::Exterior {
                    boundary.push(edge_tag[i] as i64);
                }
                if s[1] == Side::Exterior {
                    boundary.push(-(edge_tag[i] as i64));
                }
            }
        }
        add_air_box(tree, &mut mesh, &out_id, &mut boundary, &mut phys, vt, nt);
        mesh.surfaces.push(SurfaceEntity {
            tag: exterior_tag,
            boundary,
            physicals: vec![t],
        });
    }
    let mut groups: Vec<PhysicalGroup> = phys
        .into_iter()
        .map(|((dim, name), tag)| PhysicalGroup { dim, tag, name })
        .collect();
    groups.sort_by_key(|g| (g.dim, g.tag));
    mesh.physical_groups = groups;

    // Per-triangle fields.
    mesh.triangle_quality = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] =
                t.map(|v| P2::new(mesh.nodes[v as usize][0], mesh.nodes[v as usize][1]));
            crate::quality::quality(a, b, c)
        })
        .collect();
    let parts = opts.partitions.max(1);
    mesh.num_partitions = parts;
    mesh.triangle_partition = partition_by_leaves(&leaf_tris, parts);
    mesh
}

/// Curves along the root cell's sides when the model does not touch them.
fn add_air_box(
    tree: &Tree,
    mesh: &mut Mesh,
    out_id: &[u32],
    boundary: &mut Vec<i64>,
    phys: &mut BTreeMap<(u8, String), u32>,
    first_vertex_tag: u32,
    first_curve_tag: u32,
) {
    // the four sides as (axis, value, reversed) in counter-clockwise order
    let sides = [
        (1u8, 0.0f64, false),
        (0u8, 1.0f64, false),
        (1u8, 1.0f64, true),
        (0u8, 0.0f64, true),
    ];
    let mut chains: Vec<Vec<u32>> = Vec::new();
    for (axis, v, rev) in sides {
        let mut pts: Vec<(f64, u32)> = tree
            .nodes
            .iter()
            .enumerate()
            .filter(|(i, p)| out_id[*i] != NONE && p.coord(axis as usize) == v)
            .map(|(i, p)| (p.coord(1 - axis as usize), i as u32))
            .collect();
        if pts
            .iter()
            .any(|(_, n)| !matches!(tree.kinds[*n as usize], NodeKind::Corner))
        {
            return; // the model touches the root cell: no separate air-box curves
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if rev {
            pts.reverse();
        }
        chains.push(pts.into_iter().map(|(_, n)| out_id[n as usize]).collect());
    }
    let n = phys.len() as u32 + 1;
    let group = *phys
        .entry((1, "exterior_boundary".to_string()))
        .or_insert(n);
    let corner_tags: Vec<u32> = (0..4).map(|k| first_vertex_tag + k).collect();
    for (k, chain) in chains.iter().enumerate() {
        mesh.points.push(PointEntity {
            tag: corner_tags[k],
            node: chain[0],
            physicals: Vec::new(),
        });
    }
    for (k, chain) in chains.iter().enumerate() {
        let tag = first_curve_tag + k as u32;
        mesh.curves.push(CurveEntity {
            tag,
            start: corner_tags[k],
            end: corner_tags[(k + 1) % 4],
            physicals: vec![group],
        });
        boundary.insert(k, tag as i64);
        for w in chain.windows(2) {
            mesh.lines.push([w[0], w[1]]);
            mesh.line_curve.push(tag);
        }
        for (j, &nd) in chain[..chain.len() - 1].iter().enumerate() {
            mesh.node_entity[nd as usize] = if j == 0 {
                EntityRef {
                    dim: 0,
                    tag: corner_tags[k],
                }
            } else {
                EntityRef { dim: 1, tag }
            };
        }
    }
}

/// Assigns leaves, in Z order, to `parts` contiguous groups of about equal triangle count;
/// returns the partition of every triangle. Group boundaries are cell sides.
fn partition_by_leaves(leaf_tris: &[usize], parts: u32) -> Vec<u32> {
    let total: usize = leaf_tris.iter().sum();
    let mut out = Vec::with_capacity(total);
    let mut acc = 0usize;
    for &n in leaf_tris {
        let p = if total == 0 {
            0
        } else {
            ((acc as u128 * parts as u128) / total as u128) as u32
        };
        out.extend(std::iter::repeat_n(p.min(parts - 1), n));
        acc += n;
    }
    out
}
