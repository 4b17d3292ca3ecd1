//! Each named check on a deliberately broken mesh: it must fail, and name what is wrong.

use super::*;
use crate::model::{Mcp, ModelBuilder};
use crate::{mesh_model, MeshOptions};
use qdconvert_geom::P2;

/// A 4 × 3 plate, with or without a round hole, meshed at depth 4.
fn plate(hole: bool) -> (Model, Mesh) {
    let mut b = ModelBuilder::new();
    let pts = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)].map(|(x, y)| P2::new(x, y));
    let outer = b.polygon(&pts).0;
    let holes = if hole {
        vec![b.circle(P2::new(1.5, 1.5), 0.6)]
    } else {
        vec![]
    };
    let f = b.face(outer, holes);
    b.face_attrs(f).mcp = Some(Mcp::Depth(4));
    let model = b.build().unwrap();
    let mesh = mesh_model(&model, &MeshOptions::default()).unwrap().mesh;
    (model, mesh)
}

fn fails(r: Result<impl std::fmt::Debug, String>, what: &str) {
    match r {
        Ok(v) => panic!("the check passed a broken mesh ({what}): {v:?}"),
        Err(e) => assert!(e.contains(what), "error {e:?} does not say {what:?}"),
    }
}

#[test]
fn a_good_mesh_passes_every_check() {
    let (model, mesh) = plate(true);
    let r = sanity_check(&model, &mesh).unwrap();
    assert_eq!(r.holes[&1], 1);
}

#[test]
fn nodes_duplicate_coordinates() {
    let (_, mut mesh) = plate(false);
    // a second node where node 3 is (classified as node 3 is, used by no element)
    mesh.nodes.push(mesh.nodes[3]);
    mesh.node_entity.push(mesh.node_entity[3]);
    fails(check_nodes(&mesh), "duplicates another node");
}

#[test]
fn conformity_sees_a_missing_triangle() {
    let (_, mut mesh) = plate(false);
    // an interior triangle: none of its nodes on the boundary box
    let bb = mesh.bbox();
    let inner = |v: u32| {
        let p = mesh.nodes[v as usize];
        p[0] > bb[0][0] && p[0] < bb[1][0] && p[1] > bb[0][1] && p[1] < bb[1][1]
    };
    let t = (0..mesh.triangles.len())
        .find(|&t| mesh.triangles[t].iter().all(|&v| inner(v)))
        .expect("an interior triangle");
    mesh.triangles.remove(t);
    mesh.triangle_surface.remove(t);
    mesh.triangle_quality.remove(t);
    mesh.triangle_depth.remove(t);
    mesh.triangle_partition.remove(t);
    fails(check_conformity(&mesh), "hanging node or gap");
}

#[test]
fn conformity_sees_a_line_element_on_no_triangle() {
    let (_, mut mesh) = plate(false);
    let (a, b) = (mesh.triangles[0][0], mesh.triangles[0][1]);
    let far = (0..mesh.nodes.len() as u32)
        .find(|&v| {
            !mesh
                .triangles
                .iter()
                .any(|t| t.contains(&a) && t.contains(&v))
        })
        .unwrap();
    assert_ne!(far, b);
    mesh.lines.push([a, far]);
    mesh.line_curve.push(mesh.line_curve[0]);
    fails(check_conformity(&mesh), "not a side of any triangle");
}

#[test]
fn chains_see_a_broken_curve() {
    let (_, mut mesh) = plate(false);
    // swap two line elements of the first curve: the chain no longer runs in order
    let c = mesh.line_curve[0];
    let of_c: Vec<usize> = (0..mesh.lines.len())
        .filter(|&i| mesh.line_curve[i] == c)
        .collect();
    assert!(of_c.len() >= 3, "a curve with several line elements");
    mesh.lines.swap(of_c[0], of_c[1]);
    fails(check_chains(&mesh), "curve");
}

#[test]
fn areas_see_a_triangle_in_the_wrong_surface() {
    let (model, mut mesh) = plate(false);
    let by_curve = check_chains(&mesh).unwrap();
    let mut report = CheckReport::default();
    check_areas(&model, &mesh, &by_curve, &mut report).unwrap();
    // a triangle dropped from the surface: its area is missing
    mesh.triangle_surface[0] = 99;
    let mut report = CheckReport::default();
    fails(
        check_areas(&model, &mesh, &by_curve, &mut report),
        "differs from its chord polygon area",
    );
}

#[test]
fn topology_sees_a_hole_the_model_does_not_have() {
    let (with_hole, _) = plate(true);
    let (_, solid) = plate(false);
    let directed = check_conformity(&solid).unwrap();
    let mut report = CheckReport::default();
    fails(
        check_topology(&with_hole, &solid, &directed, &mut report),
        "holes in the mesh",
    );
}

#[test]
fn topology_sees_a_face_in_two_pieces() {
    let (model, mut mesh) = plate(false);
    // every triangle left of x = 2 moves to another surface tag: the face keeps the rest,
    // still one piece; then a middle band goes too, leaving two pieces
    let cx = |t: &[u32; 3]| t.iter().map(|&v| mesh.nodes[v as usize][0]).sum::<f64>() / 3.0;
    let band: Vec<bool> = mesh
        .triangles
        .iter()
        .map(|t| (cx(t) - 2.0).abs() < 0.3)
        .collect();
    for (i, b) in band.iter().enumerate() {
        if *b {
            mesh.triangle_surface[i] = 99;
        }
    }
    let directed = check_conformity(&mesh).unwrap();
    let mut report = CheckReport::default();
    fails(
        check_topology(&model, &mesh, &directed, &mut report),
        "disconnected pieces",
    );
}

#[test]
fn quick_check_sees_a_flat_triangle_and_a_lost_line_element() {
    let (_, mesh) = plate(true);
    quick_check(&mesh).unwrap();
    // a triangle squashed onto one of its sides
    let mut flat = mesh.clone();
    let t = flat.triangles[0];
    flat.nodes[t[2] as usize] = flat.nodes[t[0] as usize];
    fails(quick_check(&flat), "has no positive area");
    // a line element joining two nodes no triangle joins
    let mut lost = mesh.clone();
    let a = lost.triangles[0][0];
    let far = (0..lost.nodes.len() as u32)
        .find(|&v| {
            !lost
                .triangles
                .iter()
                .any(|t| t.contains(&a) && t.contains(&v))
        })
        .unwrap();
    lost.lines.push([a, far]);
    lost.line_curve.push(lost.line_curve[0]);
    fails(quick_check(&lost), "not a side of any triangle");
}
