//! VTK's XML readers (`vtkXMLUnstructuredGridReader`, `vtkXMLPUnstructuredGridReader`)
//! open every `.vtu` and `.pvtu` variant with our points, cells, cell types and arrays.

mod common;

use qdconvert_exporters::Mesh;
use serde_json::Value;

/// Expected cell arrays in cell order: (name, VTK type, values).
fn cell_arrays(mesh: &Mesh, cells: &[Cell]) -> Vec<(&'static str, &'static str, Vec<Option<f64>>)> {
    let phys = |dim: u8, tag: u32| {
        f64::from(
            common::physicals(mesh, dim, tag)
                .first()
                .copied()
                .unwrap_or(0),
        )
    };
    let line_part = |l: usize| {
        let nodes = mesh.lines[l];
        mesh.triangles
            .iter()
            .enumerate()
            .filter(|(_, t)| t.iter().any(|v| nodes.contains(v)))
            .map(|(k, _)| mesh.triangle_partition[k])
            .min()
            .unwrap_or(0)
    };
    let col = |f: &dyn Fn(&Cell) -> Option<f64>| cells.iter().map(f).collect::<Vec<_>>();
    vec![
        (
            "entity_dim",
            "unsigned char",
            col(&|c| Some(if c.line { 1.0 } else { 2.0 })),
        ),
        (
            "entity_tag",
            "int",
            col(&|c| {
                Some(f64::from(if c.line {
                    mesh.line_curve[c.index]
                } else {
                    mesh.triangle_surface[c.index]
                }))
            }),
        ),
        (
            "physical",
            "int",
            col(&|c| {
                Some(if c.line {
                    phys(1, mesh.line_curve[c.index])
                } else {
                    phys(2, mesh.triangle_surface[c.index])
                })
            }),
        ),
        (
            "quality",
            "double",
            col(&|c| {
                if c.line {
                    None
                } else {
                    Some(mesh.triangle_quality[c.index])
                }
            }),
        ),
        (
            "quadtree_depth",
            "unsigned char",
            col(&|c| {
                Some(if c.line {
                    0.0
                } else {
                    f64::from(mesh.triangle_depth[c.index])
                })
            }),
        ),
        (
            "partition",
            "int",
            col(&|c| {
                Some(f64::from(if c.line {
                    line_part(c.index)
                } else {
                    mesh.triangle_partition[c.index]
                }))
            }),
        ),
    ]
}

/// A cell of the mesh: a triangle or a line, by index.
struct Cell {
    line: bool,
    index: usize,
}

fn nodes_of(mesh: &Mesh, c: &Cell) -> Vec<u32> {
    if c.line {
        mesh.lines[c.index].to_vec()
    } else {
        mesh.triangles[c.index].to_vec()
    }
}

fn array<'a>(r: &'a Value, group: &str, name: &str, what: &str) -> &'a Value {
    r[group]
        .get(name)
        .unwrap_or_else(|| panic!("{what}: VTK read no {group} array {name}"))
}

fn values(a: &Value) -> Vec<Option<f64>> {
    a["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(Value::as_f64)
        .collect()
}

fn check(name: &str, mesh: &Mesh, suffix: &str, r: &Value) {
    let what = format!("{name}{suffix}");
    let lines = suffix.contains("lines") || suffix.contains("ascii.pvtu");
    let parallel = suffix.ends_with(".pvtu");
    // Cells in file order: triangles then lines (per piece, in partition order, for .pvtu).
    let mut cells = Vec::new();
    let parts = if parallel { mesh.num_partitions } else { 1 };
    let line_part = |l: usize| {
        let nodes = mesh.lines[l];
        mesh.triangles
            .iter()
            .enumerate()
            .filter(|(_, t)| t.iter().any(|v| nodes.contains(v)))
            .map(|(k, _)| mesh.triangle_partition[k])
            .min()
            .unwrap_or(0)
    };
    for p in 0..parts {
        for t in 0..mesh.triangles.len() {
            if !parallel || mesh.triangle_partition[t] == p {
                cells.push(Cell {
                    line: false,
                    index: t,
                });
            }
        }
        if lines {
            for l in 0..mesh.lines.len() {
                if !parallel || line_part(l) == p {
                    cells.push(Cell {
                        line: true,
                        index: l,
                    });
                }
            }
        }
    }
    let points: Vec<[f64; 3]> = r["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let p = p.as_array().unwrap();
            [
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            ]
        })
        .collect();
    // Global node of each point read: itself, or global_node_id in pieces.
    let global: Vec<usize> = if parallel {
        let ids = values(array(r, "point_data", "global_node_id", &what));
        ids.iter().map(|v| v.unwrap() as usize).collect()
    } else {
        (0..points.len()).collect()
    };
    if !parallel {
        assert_eq!(points.len(), mesh.nodes.len(), "{what}: points");
    }
    for (k, p) in points.iter().enumerate() {
        assert_eq!(
            *p,
            common::xyz(mesh, suffix, global[k]),
            "{what}: point {k}"
        );
    }
    let conn = r["cells"].as_array().unwrap();
    assert_eq!(conn.len(), cells.len(), "{what}: cells");
    for (k, (c, want)) in conn.iter().zip(&cells).enumerate() {
        let got: Vec<u32> = c
            .as_array()
            .unwrap()
            .iter()
            .map(|v| global[v.as_u64().unwrap() as usize] as u32)
            .collect();
        assert_eq!(got, nodes_of(mesh, want), "{what}: cell {k}");
    }
    let tris = cells.iter().filter(|c| !c.line).count();
    assert_eq!(
        r["cell_types"]["5"].as_u64().unwrap_or(0) as usize,
        tris,
        "{what}: VTK_TRIANGLE cells"
    );
    assert_eq!(
        r["cell_types"]["3"].as_u64().unwrap_or(0) as usize,
        cells.len() - tris,
        "{what}: VTK_LINE cells"
    );
    for (aname, kind, want) in cell_arrays(mesh, &cells) {
        let a = array(r, "cell_data", aname, &what);
        assert_eq!(a["type"].as_str(), Some(kind), "{what}: type of {aname}");
        assert_eq!(values(a), want, "{what}: values of {aname}");
    }
    let dims: Vec<Option<f64>> = global
        .iter()
        .map(|&g| Some(f64::from(mesh.node_entity[g].dim)))
        .collect();
    assert_eq!(
        values(array(r, "point_data", "classification_dim", &what)),
        dims,
        "{what}: classification_dim"
    );
    let tags: Vec<Option<f64>> = global
        .iter()
        .map(|&g| Some(f64::from(mesh.node_entity[g].tag)))
        .collect();
    assert_eq!(
        values(array(r, "point_data", "classification_tag", &what)),
        tags,
        "{what}: classification_tag"
    );
}

#[test]
fn vtk_reads_every_vtu_and_pvtu_variant() {
    common::require_modules(&["vtk", "numpy"]);
    let dir = tempfile::tempdir().unwrap();
    let written = common::write_all(dir.path(), |s| s.ends_with(".vtu") || s.ends_with(".pvtu"));
    let files: Vec<&std::path::Path> = written.iter().map(|w| w.3.as_path()).collect();
    let reports = common::run_reference_many("vtk_read.py", &files);
    for ((name, mesh, suffix, _), r) in written.iter().zip(&reports) {
        check(name, mesh, suffix, r);
    }
    assert!(
        written.len() >= 25,
        "expected every case in every VTK variant, got {}",
        written.len()
    );
}
