//! Vertex merging (`MeshOptions::merge`, thesis §2.1.3): on corpus drawings and the
//! thesis's disk, the merged mesh still passes the invariant checker (conforming, areas
//! equal to the chord polygons, every curve a chain, faces connected with their holes),
//! its minimum and mean quality do not drop, the boundary only loses nodes (crossings
//! merged into their neighbours on the same curve) and model vertices stay, and the result
//! is the same for any thread count.

mod common;

use qdconvert::check::sanity_check;
use qdconvert::model::ModelBuilder;
use qdconvert::pipeline::{self, ConvertOptions};
use qdconvert::MeshOptions;
use qdconvert_geom::P2;
use std::path::Path;

fn q_stats(q: &[f64]) -> (f64, f64) {
    let min = q.iter().copied().fold(f64::INFINITY, f64::min);
    (min, q.iter().sum::<f64>() / q.len() as f64)
}

#[test]
fn merged_corpus_meshes_stay_valid_and_get_better() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus");
    let mut merged_any = false;
    for rel in [
        "dxf/ezdxf_4_world.dxf",
        "dxf/qcad_flange.dxf",
        "dxf/spotistation_edge-cuts.dxf",
        "svg/resvg_rect_rounded-rect.svg",
        "svg/ezdxf_gear.svg",
        "dxf/fabconvert_test2-F_Cu.dxf",
    ] {
        // the clean-up is for meshes with slivers: without the local repair, which would
        // leave it nothing to do
        let mut opts = ConvertOptions::default();
        opts.mesh.refine.repair = false;
        let (d, t) = pipeline::import(&root.join(rel), &opts).unwrap();
        let p = pipeline::prepare(d, &opts, t).unwrap();
        let plain = pipeline::mesh_and_write(&p, None, &opts).unwrap().mesh;
        opts.mesh.cleanup = Some(0.3);
        let merged = pipeline::mesh_and_write(&p, None, &opts).unwrap().mesh;
        sanity_check(&p.model, &merged).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let (a, b) = (
            q_stats(&plain.triangle_quality),
            q_stats(&merged.triangle_quality),
        );
        assert!(b.0 >= a.0, "{rel}: min Q {} -> {}", a.0, b.0);
        assert!(b.1 >= a.1, "{rel}: mean Q {} -> {}", a.1, b.1);
        // the boundary only loses nodes: every line element node of the merged mesh is a
        // boundary node of the plain one, and the model vertices stay
        let boundary = |m: &qdconvert_exporters::Mesh| -> std::collections::BTreeSet<[u64; 2]> {
            m.lines
                .iter()
                .flatten()
                .map(|&n| m.nodes[n as usize].map(f64::to_bits))
                .collect()
        };
        let (bp, bm) = (boundary(&plain), boundary(&merged));
        assert!(
            bm.is_subset(&bp),
            "{rel}: a boundary node moved off the plain boundary"
        );
        let points = |m: &qdconvert_exporters::Mesh| -> Vec<[f64; 2]> {
            m.points.iter().map(|p| m.nodes[p.node as usize]).collect()
        };
        assert_eq!(
            points(&plain),
            points(&merged),
            "{rel}: a model vertex moved"
        );
        merged_any |= merged.triangles.len() < plain.triangles.len();
    }
    assert!(merged_any, "no merge happened anywhere");
}

#[test]
fn merging_is_deterministic_across_thread_counts() {
    let mut b = ModelBuilder::new();
    let (outer, _) = b.polygon(&[
        P2::new(0.0, 0.0),
        P2::new(1.0, 0.0),
        P2::new(1.0, 1.0),
        P2::new(0.0, 1.0),
    ]);
    let disk = b.circle(P2::new(0.5, 0.5), 0.3);
    b.face(outer, vec![disk.clone()]);
    b.face(disk, vec![]);
    let model = b.build().unwrap();
    let mut o = MeshOptions {
        cleanup: Some(0.3),
        ..MeshOptions::default()
    };
    o.partition.default_face_mcp = Some(qdconvert::model::Mcp::Depth(7));
    let run = |threads: usize| common::mesh_with_threads(&model, &o, threads).mesh;
    let one = run(1);
    sanity_check(&model, &one).unwrap();
    for t in [2, 8] {
        let m = run(t);
        assert_eq!(m.nodes, one.nodes, "{t} threads");
        assert_eq!(m.triangles, one.triangles, "{t} threads");
    }
}
