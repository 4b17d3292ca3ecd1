//! Engine smoke tests on small models built in code.

use qdconvert::check::sanity_check;
use qdconvert::model::{Mcp, ModelBuilder};
use qdconvert::{mesh_model, MeshOptions};
use qdconvert_geom::P2;

fn opts(face_mcp: u8) -> MeshOptions {
    let mut o = MeshOptions::default();
    o.partition.default_face_mcp = Some(Mcp::Depth(face_mcp));
    o
}

#[test]
fn unit_square_uniform() {
    let mut b = ModelBuilder::new();
    let (lp, _) = b.polygon(&[
        P2::new(0., 0.),
        P2::new(1., 0.),
        P2::new(1., 1.),
        P2::new(0., 1.),
    ]);
    b.face(lp, vec![]);
    let m = b.build().unwrap();
    for d in 0..5u8 {
        let r = mesh_model(&m, &opts(d)).unwrap();
        sanity_check(&m, &r.mesh).unwrap();
        assert_eq!(
            r.mesh.triangles.len(),
            2 * 4usize.pow(d as u32),
            "depth {d}"
        );
    }
}

#[test]
fn disk_in_square() {
    let mut b = ModelBuilder::new();
    let (outer, _) = b.polygon(&[
        P2::new(0., 0.),
        P2::new(1., 0.),
        P2::new(1., 1.),
        P2::new(0., 1.),
    ]);
    let hole = b.circle(P2::new(0.5, 0.5), 0.3);
    b.face(outer, vec![hole.clone()]);
    b.face(hole, vec![]);
    let m = b.build().unwrap();
    for d in [3u8, 5] {
        let r = mesh_model(&m, &opts(d)).unwrap();
        let rep = sanity_check(&m, &r.mesh).unwrap();
        eprintln!(
            "depth {d}: {} triangles, areas {:?}",
            r.mesh.triangles.len(),
            rep.surface_area
        );
    }
}
