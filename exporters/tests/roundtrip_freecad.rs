//! FreeCAD (`freecadcmd`, Debian package `freecad`) imports our `.obj` through its Mesh
//! module (point and facet counts, area) and our `.vtu` through its FEM module (node and
//! triangle counts).

mod common;

use qdconvert_exporters::Mesh;

fn area(mesh: &Mesh, suffix: &str) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| common::xyz(mesh, suffix, v as usize));
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
        })
        .sum()
}

#[test]
fn freecad_imports_obj_with_mesh_module() {
    let dir = tempfile::tempdir().unwrap();
    let written = common::write_all(dir.path(), |s| s.ends_with(".obj"));
    let files: Vec<&std::path::Path> = written.iter().map(|w| w.3.as_path()).collect();
    let reports = common::run_freecad("freecad_obj.py", &files);
    for ((name, mesh, suffix, _), r) in written.iter().zip(&reports) {
        let what = format!("{name}{suffix}");
        assert_eq!(
            r["points"].as_u64(),
            Some(mesh.nodes.len() as u64),
            "{what}: points"
        );
        assert_eq!(
            r["facets"].as_u64(),
            Some(mesh.triangles.len() as u64),
            "{what}: facets"
        );
        let (got, want) = (r["area"].as_f64().unwrap(), area(mesh, suffix));
        // FreeCAD keeps mesh points in single precision.
        assert!(
            (got - want).abs() <= 1e-6 * want.max(1.0),
            "{what}: area {got}, expected {want}"
        );
    }
    assert!(
        written.len() >= 6,
        "expected every case as .obj, got {}",
        written.len()
    );
}

#[test]
fn freecad_imports_vtu_with_fem_module() {
    let dir = tempfile::tempdir().unwrap();
    let written = common::write_all(dir.path(), |s| s.ends_with(".vtu"));
    let files: Vec<&std::path::Path> = written.iter().map(|w| w.3.as_path()).collect();
    let reports = common::run_freecad("freecad_vtu.py", &files);
    for ((name, mesh, suffix, _), r) in written.iter().zip(&reports) {
        let what = format!("{name}{suffix}");
        assert_eq!(
            r["nodes"].as_u64(),
            Some(mesh.nodes.len() as u64),
            "{what}: nodes"
        );
        assert_eq!(
            r["triangles"].as_u64(),
            Some(mesh.triangles.len() as u64),
            "{what}: triangles"
        );
    }
    assert!(
        written.len() >= 15,
        "expected every case in every .vtu variant, got {}",
        written.len()
    );
}
