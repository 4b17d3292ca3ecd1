//! Classification and output (DESIGN "Classification and output"): turns the partition and
//! the per-leaf triangles into the neutral [`Mesh`], with every node and element tagged with
//! the model entity it lies on.
//!
//! # Numbering (canonical, independent of the thread count)
//!
//! * **Triangles** in quadtree (Z) order of their leaves — the implicit leaves of a
//!   uniform block in Z order too — and within a leaf in the order of its triangulation.
//! * **Nodes** leaf by leaf in the same Z order of the materialised leaves, where each node
//!   belongs to the leaf whose half-open box `[x0, x1) × [y0, y1)` (closed at the root's
//!   east and north sides) holds it, and only nodes used by an element are numbered. A
//!   meshed uniform block numbers the lower-left corners of its implicit leaves in Z order,
//!   then its own border nodes (hanging midpoints on its west and south sides, template
//!   centres, and its east and north corners where it touches the root's east or north
//!   side) in Z order of the implicit leaf holding them. Every other leaf numbers the nodes
//!   it holds in increasing order of their key (lattice point `(i, j)` by `i` then `j`;
//!   then special nodes in creation order; then its template centre).
//!
//! So a node's number is a function of the final tree alone, computed without a global
//! table: the interior of a block by formula, everything else (the seams between blocks
//! and the boundary leaves, which grow with the boundary and not with the area) from one
//! list sorted by owning leaf, where a node's number is its place in its owner's range (the
//! owner of a triangle's corner is found from the triangle's own leaf upwards, a few cells
//! away, not from the root). Leaves are triangulated and emitted in parallel into disjoint
//! slices of the output.
//!
//! # Classification
//!
//! * Model vertices are points (dim 0), model edges are chains of line elements (dim 1)
//!   running in the edge's direction, kept faces are surfaces (dim 2). A node is classified
//!   on the lowest-dimensional kept entity it lies on; a node on no kept vertex or edge
//!   takes the surface of the first triangle (in output order of the leaves) using it.
//! * Removed faces and (unless asked for) the exterior produce no triangles. A meshed
//!   exterior is one more surface; when the root cell does not touch the model, its four
//!   sides become curves of their own (the air-box boundary) in a physical group
//!   `exterior_boundary`.
//! * Physical groups: a face's `physical` attribute, else its source layer, else
//!   `face<N>`; a curve's `physical` attribute, else its source layer, else its source
//!   name, else `curve<N>`; entities sharing a name and dimension share the group.
//!   Vertices get groups only from their `physical` attribute (see `entities`).

mod block;
mod emit;
mod entities;
mod lines;
mod number;
mod predict;
mod tags;
pub(crate) mod zorder;

use block::*;
use emit::*;
use entities::*;
pub(crate) use lines::edge_chains;
use number::*;
pub(crate) use predict::{predict_counts, upper_counts};
pub(crate) use tags::Tags;
use zorder::bit;
pub(crate) use zorder::{demorton, morton};

use crate::model::{Model, Side};
use crate::quadtree::{
    corner_key, key_kind, local_key, special_key, Dir, Key, KeyKind, Label, NodeKind, Tree, NONE,
};
use crate::triangulate::{
    chord_regions, key_pos_in, template, template_count, template_ring, CellMesh,
};
use qdconvert_exporters::{
    CurveEntity, EntityRef, Mesh, PhysicalGroup, PointEntity, SurfaceEntity,
};
use qdconvert_geom::P2;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Output options of classification.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ClassifyOptions {
    pub exterior: bool,
    pub partitions: u32,
}

/// The leaves after triangulation: boundary leaves triangulated, meshed blocks planned.
pub(crate) struct Prepared {
    tags: Tags,
    blocks: Vec<Option<BlockPlan>>,
    meshes: Vec<Option<CellMesh>>,
    surfaces: Vec<u32>,
}

/// Plans the meshed uniform blocks around the triangulated leaves (thesis §2.1.2), in
/// parallel.
pub(crate) fn prepare(
    model: &Model,
    tree: &Tree,
    meshes: Vec<Option<CellMesh>>,
    opts: &ClassifyOptions,
) -> Prepared {
    let tags = Tags::new(model, opts.exterior);
    let (blocks, surfaces): (Vec<Option<BlockPlan>>, Vec<u32>) = tree
        .leaf_order
        .par_iter()
        .map(|&c| {
            let cell = &tree.cells[c as usize];
            if !cell.empty {
                return (None, 0);
            }
            let s = tags.surface(cell.label);
            ((s != 0).then(|| plan_block(tree, c)), s)
        })
        .unzip();
    Prepared {
        tags,
        blocks,
        meshes,
        surfaces,
    }
}

/// Numbers and emits everything (the template triangles of uniform blocks included),
/// classifies it, and builds the mesh, in parallel.
pub(crate) fn assemble(
    model: &Model,
    tree: &Tree,
    prepared: Prepared,
    opts: &ClassifyOptions,
) -> Mesh {
    let Prepared {
        tags,
        blocks,
        meshes,
        surfaces,
    } = prepared;
    let leaves = &tree.leaf_order;
    let mut leaf_pos = vec![NONE; tree.cells.len()];
    for (p, &c) in leaves.iter().enumerate() {
        leaf_pos[c as usize] = p as u32;
    }
    let mut plans = vec![LeafPlan::default(); leaves.len()];
    for (p, &s) in surfaces.iter().enumerate() {
        plans[p].surface = s;
    }
    let mut ctx = Ctx {
        tree,
        tags: &tags,
        leaves,
        leaf_pos,
        plans,
        blocks,
        links: Vec::new(),
        meshes,
        corners: Vec::new(),
        seams: Vec::new(),
        total_tris: 0,
        parts: opts.partitions.max(1),
    };
    let (seams, corners) = collect_seams(&ctx);
    ctx.corners = corners;
    place_leaves(&mut ctx, seams);
    ctx.links = block_links(&ctx);
    // 5. emission
    let num_nodes = ctx.plans.last().map_or(0, |p| {
        p.node_base as usize + p.block_nodes as usize + (p.seam_end - p.seam_start) as usize
    });
    let nt = ctx.total_tris as usize;
    let mut mesh = Mesh {
        num_partitions: ctx.parts,
        unit: String::new(),
        ..Default::default()
    };
    mesh.nodes = vec![[0.0; 2]; num_nodes];
    mesh.node_entity = vec![EntityRef { dim: 2, tag: 0 }; num_nodes];
    mesh.triangles = vec![[0; 3]; nt];
    mesh.triangle_surface = vec![0; nt];
    mesh.triangle_quality = vec![0.0; nt];
    mesh.triangle_depth = vec![0; nt];
    mesh.triangle_partition = vec![0; nt];
    if !leaves.is_empty() {
        let out = Out {
            nodes: &mut mesh.nodes,
            entity: &mut mesh.node_entity,
            tris: &mut mesh.triangles,
            surf: &mut mesh.triangle_surface,
            qual: &mut mesh.triangle_quality,
            depth: &mut mesh.triangle_depth,
            part: &mut mesh.triangle_partition,
        };
        emit_leaves(&ctx, 0, leaves.len(), out);
    }
    // 6. line elements: the chain of nodes along each kept edge, in parameter order
    let id_of = |n: u32| {
        ctx.node_id(special_key(n))
            .expect("every node of a kept edge is numbered")
    };
    for (e, a, b) in edge_chains(tree, &tags) {
        mesh.lines.push([id_of(a), id_of(b)]);
        mesh.line_curve.push(tags.edge_tag[e as usize]);
    }
    // 7. model vertices as point entities (embedded vertices may be used by no element)
    for (v, &tag) in tags.vertex_tag.iter().enumerate() {
        if tag != 0 {
            mesh.points.push(PointEntity {
                tag,
                node: id_of(tree.vertex_node[v]),
                physicals: Vec::new(),
            });
        }
    }
    // 8. entities and physical groups
    entities(model, &tags, &mut mesh, opts.exterior, &|()| {
        air_box_chains(&ctx)
    });
    let Ctx {
        leaf_pos,
        plans,
        blocks,
        links,
        meshes,
        seams,
        ..
    } = ctx;
    crate::engine::free_later((leaf_pos, plans, blocks, links, meshes, seams));
    mesh
}
