//! Area bounds on every corpus drawing that meshes (issue "Delaunay refinement per cell":
//! angle and area bounds on every corpus drawing that meshes): each DXF, DWG and SVG of the
//! corpus that meshes at its automatic sizes is meshed again with `--max-area` a 4 000th of
//! the square on its larger extent; every triangle is within the bound and the mesh passes the
//! invariant checker. (Angles: `benches/quality.py` measures them beside Triangle; with an
//! area bound, drawings with tangent curves — `qcad_M4_DIN934_t`, `ezdxf_AC1003_LINE_Example`
//! — keep smaller angles at their cusps than without, as any finer mesh of a cusp does.)

mod common;
use qdconvert::check::sanity_check;
use qdconvert::pipeline::{self, ConvertOptions, Sizing};

#[test]
fn every_corpus_drawing_meets_an_area_bound() {
    let files = common::corpus_files(&["dxf", "dwg", "svg"], None);
    let (mut meshed, mut triangles) = (0, 0);
    for f in &files {
        let plain = ConvertOptions {
            sizing: Sizing::Auto,
            ..Default::default()
        };
        // the drawings that do not mesh at their automatic sizes are tested elsewhere
        // (`corpus_mesh.rs`: they fail cleanly)
        let Ok((d, t)) = pipeline::import(f, &plain) else {
            continue;
        };
        let Ok(p) = pipeline::prepare(d, &plain, t) else {
            continue;
        };
        if pipeline::mesh_and_write(&p, None, &plain).is_err() {
            continue;
        }
        let s = p.model.bbox().size();
        let a = s.x.max(s.y).powi(2) / 4000.0;
        let mut o = plain.clone();
        o.mesh.refine.max_area = Some(a);
        let r = pipeline::mesh_and_write(&p, None, &o)
            .unwrap_or_else(|e| panic!("{}: --max-area {a}: {e}", f.display()));
        sanity_check(&p.model, &r.mesh).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let big = common::largest_triangle(&r.mesh);
        assert!(
            big <= a * (1.0 + 1e-9),
            "{}: largest triangle {big} > {a}",
            f.display()
        );
        assert_eq!(r.stats.refine.left_above_area, 0, "{}", f.display());
        meshed += 1;
        triangles += r.mesh.triangles.len();
    }
    eprintln!("{meshed} drawings, {triangles} triangles");
    // 57 drawings meshed at their automatic sizes on 2026-12-24
    assert!(meshed >= 55, "only {meshed} drawings meshed");
}
