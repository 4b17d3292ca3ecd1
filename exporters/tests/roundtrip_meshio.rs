//! meshio reads our `.msh`, `.vtu` and `.obj` files back with the same points, cells
//! (compared by the coordinates of their nodes, in file order) and tags.
//!
//! Scope, from meshio 5.3.5's own limits: it cannot read a partitioned MSH 4.1 file (not
//! even Gmsh's), nor a 4.1 file in which some element blocks have physical tags and others
//! none, which only a save-all file (`msh_save_all`) of a mesh with some groups is; such
//! files are read here as MSH 2.2 only. Every default file is read.

mod common;

use qdconvert_exporters::Mesh;
use serde_json::Value;

/// One expected cell: meshio type, node coordinates, and the tags meshio reports for it.
#[derive(Debug, PartialEq)]
struct Cell {
    kind: &'static str,
    nodes: Vec<[f64; 3]>,
    tags: Vec<(String, Option<f64>)>,
}

fn phys_first(mesh: &Mesh, dim: u8, tag: u32) -> Option<u32> {
    common::physicals(mesh, dim, tag).first().copied()
}

/// The cells of a `.msh` in file order (see the `msh` module docs).
fn msh_cells(mesh: &Mesh, suffix: &str) -> Vec<Cell> {
    let v22 = suffix.contains("v22");
    let physical_only = !suffix.contains("saveall") && !mesh.physical_groups.is_empty();
    let xyz = |v: u32| common::xyz(mesh, suffix, v as usize);
    let mut out = Vec::new();
    let mut push = |kind, nodes: Vec<[f64; 3]>, dim: u8, tag: u32| {
        let phys = common::physicals(mesh, dim, tag);
        let copies: Vec<Option<u32>> = if phys.is_empty() {
            if physical_only {
                vec![]
            } else if v22 {
                vec![Some(0)]
            } else {
                vec![None]
            }
        } else if v22 {
            phys.iter().map(|&p| Some(p)).collect()
        } else {
            vec![phys_first(mesh, dim, tag)]
        };
        for p in copies {
            let mut tags = vec![("gmsh:geometrical".to_string(), Some(f64::from(tag)))];
            if let Some(p) = p {
                tags.push(("gmsh:physical".to_string(), Some(f64::from(p))));
            }
            out.push(Cell {
                kind,
                nodes: nodes.clone(),
                tags,
            });
        }
    };
    let mut points: Vec<_> = mesh.points.iter().collect();
    points.sort_by_key(|p| p.tag);
    for p in points {
        push("vertex", vec![xyz(p.node)], 0, p.tag);
    }
    let mut curves: Vec<u32> = mesh.curves.iter().map(|c| c.tag).collect();
    curves.sort_unstable();
    for c in curves {
        for (i, l) in mesh.lines.iter().enumerate() {
            if mesh.line_curve[i] == c {
                push("line", l.iter().map(|&v| xyz(v)).collect(), 1, c);
            }
        }
    }
    let mut surfaces: Vec<u32> = mesh.surfaces.iter().map(|s| s.tag).collect();
    surfaces.sort_unstable();
    for s in surfaces {
        for (i, t) in mesh.triangles.iter().enumerate() {
            if mesh.triangle_surface[i] == s {
                push("triangle", t.iter().map(|&v| xyz(v)).collect(), 2, s);
            }
        }
    }
    out
}

/// The cells of a `.vtu`: triangles, then lines if written, with all cell arrays.
fn vtu_cells(mesh: &Mesh, suffix: &str) -> Vec<Cell> {
    let xyz = |v: u32| common::xyz(mesh, suffix, v as usize);
    let mut out = Vec::new();
    for (i, t) in mesh.triangles.iter().enumerate() {
        let s = mesh.triangle_surface[i];
        out.push(Cell {
            kind: "triangle",
            nodes: t.iter().map(|&v| xyz(v)).collect(),
            tags: vec![
                ("entity_dim".into(), Some(2.0)),
                ("entity_tag".into(), Some(f64::from(s))),
                (
                    "partition".into(),
                    Some(f64::from(mesh.triangle_partition[i])),
                ),
                (
                    "physical".into(),
                    Some(f64::from(phys_first(mesh, 2, s).unwrap_or(0))),
                ),
                (
                    "quadtree_depth".into(),
                    Some(f64::from(mesh.triangle_depth[i])),
                ),
                ("quality".into(), Some(mesh.triangle_quality[i])),
            ],
        });
    }
    if suffix.contains("lines") {
        for (i, l) in mesh.lines.iter().enumerate() {
            let c = mesh.line_curve[i];
            // Partition of a line: smallest among the triangles touching its nodes.
            let part = mesh
                .triangles
                .iter()
                .enumerate()
                .filter(|(_, t)| t.iter().any(|v| l.contains(v)))
                .map(|(k, _)| mesh.triangle_partition[k])
                .min()
                .unwrap_or(0);
            out.push(Cell {
                kind: "line",
                nodes: l.iter().map(|&v| xyz(v)).collect(),
                tags: vec![
                    ("entity_dim".into(), Some(1.0)),
                    ("entity_tag".into(), Some(f64::from(c))),
                    ("partition".into(), Some(f64::from(part))),
                    (
                        "physical".into(),
                        Some(f64::from(phys_first(mesh, 1, c).unwrap_or(0))),
                    ),
                    ("quadtree_depth".into(), Some(0.0)),
                    ("quality".into(), None),
                ],
            });
        }
    }
    out
}

/// The cells of a `.obj`: objects by smallest physical group, surfaces by tag within;
/// meshio numbers the `g` groups from 0.
fn obj_cells(mesh: &Mesh, suffix: &str) -> Vec<Cell> {
    let xyz = |v: u32| common::xyz(mesh, suffix, v as usize);
    let mut surfaces: Vec<(u32, u32)> = mesh
        .surfaces
        .iter()
        .map(|s| (phys_first(mesh, 2, s.tag).unwrap_or(u32::MAX), s.tag))
        .collect();
    surfaces.sort_unstable();
    let mut out = Vec::new();
    for (g, (_, s)) in surfaces.iter().enumerate() {
        for (i, t) in mesh.triangles.iter().enumerate() {
            if mesh.triangle_surface[i] == *s {
                out.push(Cell {
                    kind: "triangle",
                    nodes: t.iter().map(|&v| xyz(v)).collect(),
                    tags: vec![("obj:group_ids".into(), Some(g as f64))],
                });
            }
        }
    }
    out
}

/// meshio's cells, flattened, with the cell data of each.
fn read_cells(r: &Value) -> Vec<Cell> {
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
    let data = r["cell_data"].as_object().unwrap();
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut out = Vec::new();
    for (b, block) in r["cells"].as_array().unwrap().iter().enumerate() {
        let kind: &'static str = match block["type"].as_str().unwrap() {
            "vertex" => "vertex",
            "line" => "line",
            "triangle" => "triangle",
            other => panic!("unexpected cell type {other}"),
        };
        for (i, c) in block["connectivity"].as_array().unwrap().iter().enumerate() {
            let nodes = c
                .as_array()
                .unwrap()
                .iter()
                .map(|v| points[v.as_u64().unwrap() as usize])
                .collect();
            let tags = names
                .iter()
                .map(|n| {
                    let values = data[*n][b].as_array().unwrap();
                    let v = if values.len() == 1 {
                        &values[0]
                    } else {
                        &values[i]
                    };
                    ((*n).clone(), v.as_f64())
                })
                .collect();
            out.push(Cell { kind, nodes, tags });
        }
    }
    out
}

fn sorted_points(r: &Value) -> Vec<[u64; 3]> {
    let mut v: Vec<[u64; 3]> = r["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let p = p.as_array().unwrap();
            [0, 1, 2].map(|k| (p[k].as_f64().unwrap() + 0.0).to_bits())
        })
        .collect();
    v.sort_unstable();
    v
}

fn meshio_reads(suffix: &str) -> bool {
    suffix.ends_with(".vtu") || suffix.ends_with(".obj") || suffix.ends_with(".msh")
}

#[test]
fn meshio_reads_msh_vtu_and_obj() {
    common::require_modules(&["meshio", "numpy"]);
    let dir = tempfile::tempdir().unwrap();
    let written: Vec<_> = common::write_all(dir.path(), meshio_reads)
        .into_iter()
        .filter(|(_, mesh, suffix, _)| {
            if !suffix.ends_with(".msh") || suffix.contains("v22") || !suffix.contains("saveall") {
                return true;
            }
            // 4.1 with every element: only where meshio can read it (see the module docs).
            let none = mesh.physical_groups.is_empty();
            mesh.num_partitions == 1 && none
        })
        .filter(|(_, mesh, suffix, _)| {
            !(mesh.num_partitions > 1 && suffix.ends_with(".msh") && !suffix.contains("v22"))
        })
        .collect();
    let files: Vec<&std::path::Path> = written.iter().map(|w| w.3.as_path()).collect();
    let reports = common::run_reference_many("meshio_read.py", &files);
    for ((name, mesh, suffix, _), r) in written.iter().zip(&reports) {
        let what = format!("{name}{suffix}");
        let mut want_points: Vec<[u64; 3]> = (0..mesh.nodes.len())
            .map(|i| common::xyz(mesh, suffix, i).map(|x| (x + 0.0).to_bits()))
            .collect();
        want_points.sort_unstable();
        assert_eq!(sorted_points(r), want_points, "{what}: points");
        let want = if suffix.ends_with(".msh") {
            msh_cells(mesh, suffix)
        } else if suffix.ends_with(".vtu") {
            vtu_cells(mesh, suffix)
        } else {
            obj_cells(mesh, suffix)
        };
        let got = read_cells(r);
        assert_eq!(got.len(), want.len(), "{what}: number of cells");
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            assert_eq!(g, w, "{what}: cell {k}");
        }
    }
    assert!(
        written.len() >= 30,
        "expected most variants to be read, got {}",
        written.len()
    );
}
