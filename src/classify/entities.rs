//! Curve, surface and point entities, physical groups, and the air box of a meshed
//! exterior.
//!
//! Physical groups, so that a solver can address every region and every boundary: a kept
//! face is in the group of its `physical` attribute, else of its source layer (the region
//! it came from: a hatch, a filled path, a B-rep face, the layer of its outer loop), else
//! `face<N>`; a kept curve likewise from its `physical` attribute, its source layer, its
//! source name, else `curve<N>`; a model vertex only from its `physical` attribute. Entities
//! with the same name and dimension share a group; tags are positive and unique.

use super::*;

/// The four chains of output nodes along the root's sides (south, east, north, west,
/// counter-clockwise, each from its first corner to the next), or `None` when the model
/// touches the root boundary. Points the quality refinement added on a root side (no model
/// entity) are nodes of the box's curves like the lattice corners.
pub(super) fn air_box_chains(ctx: &Ctx) -> Option<[Vec<u32>; 4]> {
    let tree = ctx.tree;
    let md = tree.opts.max_depth;
    // (axis of the side line, its value)
    let sides = [(1usize, 0.0f64), (0, 1.0), (1, 1.0), (0, 0.0)];
    let mut chains: [Vec<u32>; 4] = Default::default();
    let mut perim = Vec::new();
    for (si, &(axis, v)) in sides.iter().enumerate() {
        let mut pts: Vec<(f64, Key)> = Vec::new();
        for (p, &c) in ctx.leaves.iter().enumerate() {
            let bb = tree.cell_box(c);
            let on = if axis == 0 {
                if v == 0.0 {
                    bb.min.x == 0.0
                } else {
                    bb.max.x == 1.0
                }
            } else if v == 0.0 {
                bb.min.y == 0.0
            } else {
                bb.max.y == 1.0
            };
            if !on {
                continue;
            }
            if let Some(b) = &ctx.blocks[p] {
                let sh = md - b.t;
                for k in 0..=b.n {
                    let (i, j) = match (axis, v == 0.0) {
                        (1, true) => (b.i0 + k, b.j0),
                        (1, false) => (b.i0 + k, b.j0 + b.n),
                        (_, true) => (b.i0, b.j0 + k),
                        (_, false) => (b.i0 + b.n, b.j0 + k),
                    };
                    let key = corner_key(i << sh, j << sh);
                    pts.push((tree.key_pos(key).coord(1 - axis), key));
                }
            } else if ctx.meshes[p].is_some() {
                perim.clear();
                tree.perimeter(c, &mut perim);
                for &(key, q) in &perim {
                    if q.coord(axis) == v {
                        // a model node on the root side: the model touches the box;
                        // a point the quality refinement put on it is the box's own
                        if let KeyKind::Special(n) = key_kind(key) {
                            if !matches!(tree.kinds[n as usize], NodeKind::Side) {
                                return None;
                            }
                        }
                        pts.push((q.coord(1 - axis), key));
                    }
                }
            }
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        pts.dedup_by_key(|e| e.1);
        if si >= 2 {
            pts.reverse();
        }
        chains[si] = pts.iter().filter_map(|&(_, k)| ctx.node_id(k)).collect();
    }
    Some(chains)
}

/// Curve, surface and point entities and the physical groups.
pub(super) fn entities(
    model: &Model,
    tags: &Tags,
    mesh: &mut Mesh,
    exterior: bool,
    air_box: &dyn Fn(()) -> Option<[Vec<u32>; 4]>,
) {
    let mut phys: BTreeMap<(u8, String), u32> = BTreeMap::new();
    let phys_tag = |dim: u8, name: &str, phys: &mut BTreeMap<(u8, String), u32>| -> u32 {
        let n = phys.len() as u32 + 1;
        let key = (dim, name.to_string());
        *phys.entry(key).or_insert(n)
    };
    for (i, v) in model.vertices.iter().enumerate() {
        if let (Some(name), true) = (&v.attrs.physical, tags.vertex_tag[i] != 0) {
            let t = phys_tag(0, name, &mut phys);
            if let Some(p) = mesh.points.iter_mut().find(|p| p.tag == tags.vertex_tag[i]) {
                p.physicals.push(t);
            }
        }
    }
    for (i, e) in model.edges.iter().enumerate() {
        if tags.edge_tag[i] == 0 {
            continue;
        }
        // every kept curve is addressable (a boundary condition needs a group): its
        // `physical` attribute, else its source layer, else its source name, else its own
        let name = e
            .attrs
            .physical
            .clone()
            .or_else(|| e.origin.layer.clone())
            .or_else(|| e.origin.name.clone())
            .unwrap_or_else(|| format!("curve{}", tags.edge_tag[i]));
        let physicals = vec![phys_tag(1, &name, &mut phys)];
        mesh.curves.push(CurveEntity {
            tag: tags.edge_tag[i],
            start: tags.vertex_tag[e.start.0 as usize],
            end: tags.vertex_tag[e.end.0 as usize],
            physicals,
        });
    }
    for (i, f) in model.faces.iter().enumerate() {
        if tags.face_tag[i] == 0 {
            continue;
        }
        let name = f
            .attrs
            .physical
            .clone()
            .or_else(|| f.origin.layer.clone())
            .unwrap_or_else(|| format!("face{}", tags.face_tag[i]));
        let t = phys_tag(2, &name, &mut phys);
        let mut boundary = Vec::new();
        for lp in std::iter::once(&f.outer).chain(f.holes.iter()) {
            for u in &lp.uses {
                let tag = tags.edge_tag[u.edge.0 as usize] as i64;
                boundary.push(if u.forward { tag } else { -tag });
            }
        }
        mesh.surfaces.push(SurfaceEntity {
            tag: tags.face_tag[i],
            boundary,
            physicals: vec![t],
        });
    }
    if exterior {
        let t = phys_tag(2, "exterior", &mut phys);
        let mut boundary = Vec::new();
        for (i, s) in model.sides.iter().enumerate() {
            if tags.edge_tag[i] != 0 {
                if s[0] == Side::Exterior {
                    boundary.push(tags.edge_tag[i] as i64);
                }
                if s[1] == Side::Exterior {
                    boundary.push(-(tags.edge_tag[i] as i64));
                }
            }
        }
        if let Some(chains) = air_box(()) {
            add_air_box(mesh, &chains, &mut boundary, &mut phys, tags);
        }
        mesh.surfaces.push(SurfaceEntity {
            tag: tags.exterior_tag,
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
}

/// Curves along the root cell's sides when the model does not touch them.
pub(super) fn add_air_box(
    mesh: &mut Mesh,
    chains: &[Vec<u32>; 4],
    boundary: &mut Vec<i64>,
    phys: &mut BTreeMap<(u8, String), u32>,
    tags: &Tags,
) {
    let n = phys.len() as u32 + 1;
    let group = *phys
        .entry((1, "exterior_boundary".to_string()))
        .or_insert(n);
    let corner_tags: Vec<u32> = (0..4).map(|k| tags.next_point + k).collect();
    for (k, chain) in chains.iter().enumerate() {
        mesh.points.push(PointEntity {
            tag: corner_tags[k],
            node: chain[0],
            physicals: Vec::new(),
        });
    }
    for (k, chain) in chains.iter().enumerate() {
        let tag = tags.next_curve + k as u32;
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
