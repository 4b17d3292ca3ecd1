//! Times every writer on a large structured mesh.
//!
//! ```text
//! cargo run --release -p qdconvert-exporters --example write_speed -- [TRIANGLES] [DIR] [PARTITIONS]
//! ```
//!
//! Builds an `n` × `n` grid of squares, two triangles each (default 10 million triangles),
//! in two surfaces and four partitions (or 1, as `benches/write.py` asks, to compare with
//! meshio, which writes no partitions), writes it in every format into `DIR` (default: a
//! temporary directory) and prints the time and size of each file; the files are removed
//! after they are measured.

use std::time::Instant;

use qdconvert_exporters::{
    write, CurveEntity, Encoding, EntityRef, Mesh, MshVersion, PhysicalGroup, PointEntity,
    SurfaceEntity, WriteOptions,
};

/// A grid mesh of about `triangles` triangles: boundary curves on the four sides, the left
/// and right halves as surfaces 1 and 2 (without a model curve between them: the split is
/// only in the classification, enough for timing), four partitions by quadrant.
fn grid(triangles: usize, partitions: u32) -> Mesh {
    let n = ((triangles as f64 / 2.0).sqrt().ceil() as u32).max(1);
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut m = Mesh {
        num_partitions: partitions,
        unit: "mm".into(),
        ..Mesh::default()
    };
    for j in 0..=n {
        for i in 0..=n {
            m.nodes.push([i as f64 * 1e-3, j as f64 * 1e-3]);
            let on_side = i == 0 || j == 0 || i == n || j == n;
            let corner = (i == 0 || i == n) && (j == 0 || j == n);
            let side = if j == 0 {
                1
            } else if i == n {
                2
            } else if j == n {
                3
            } else {
                4
            };
            let corner_tag = match (i == 0, j == 0) {
                (true, true) => 1,
                (false, true) => 2,
                (false, false) => 3,
                (true, false) => 4,
            };
            m.node_entity.push(if corner {
                EntityRef {
                    dim: 0,
                    tag: corner_tag,
                }
            } else if on_side {
                EntityRef { dim: 1, tag: side }
            } else {
                EntityRef {
                    dim: 2,
                    tag: 1 + u32::from(i >= n / 2),
                }
            });
        }
    }
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            for t in [[a, b, c], [a, c, d]] {
                m.triangles.push(t);
                m.triangle_surface.push(1 + u32::from(i >= n / 2));
                m.triangle_quality.push(0.866);
                m.triangle_depth.push(12);
                m.triangle_partition.push(if partitions == 4 {
                    u32::from(i >= n / 2) + 2 * u32::from(j >= n / 2)
                } else {
                    0
                });
            }
        }
    }
    for k in 0..n {
        for (c, l) in [
            (1, [id(k, 0), id(k + 1, 0)]),
            (2, [id(n, k), id(n, k + 1)]),
            (3, [id(n - k, n), id(n - k - 1, n)]),
            (4, [id(0, n - k), id(0, n - k - 1)]),
        ] {
            m.lines.push(l);
            m.line_curve.push(c);
        }
    }
    for (t, v) in [(1, id(0, 0)), (2, id(n, 0)), (3, id(n, n)), (4, id(0, n))] {
        m.points.push(PointEntity {
            tag: t,
            node: v,
            physicals: vec![],
        });
    }
    for c in 1..=4 {
        m.curves.push(CurveEntity {
            tag: c,
            start: c,
            end: c % 4 + 1,
            physicals: vec![10],
        });
    }
    m.surfaces.push(SurfaceEntity {
        tag: 1,
        boundary: vec![1, 3, 4],
        physicals: vec![1],
    });
    m.surfaces.push(SurfaceEntity {
        tag: 2,
        boundary: vec![1, 2, 3],
        physicals: vec![2],
    });
    m.physical_groups = vec![
        PhysicalGroup {
            dim: 2,
            tag: 1,
            name: "left".into(),
        },
        PhysicalGroup {
            dim: 2,
            tag: 2,
            name: "right".into(),
        },
        PhysicalGroup {
            dim: 1,
            tag: 10,
            name: "boundary".into(),
        },
    ];
    m
}

fn main() {
    let mut args = std::env::args().skip(1);
    let triangles: usize = args.next().map_or(10_000_000, |a| {
        a.parse().expect("TRIANGLES must be a number")
    });
    let keep = args.next();
    let partitions: u32 = args.next().map_or(4, |a| {
        let p = a.parse().expect("PARTITIONS must be 1 or 4");
        assert!(p == 1 || p == 4, "PARTITIONS must be 1 or 4");
        p
    });
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = keep.map_or_else(|| tmp.path().to_path_buf(), std::path::PathBuf::from);
    let t0 = Instant::now();
    let mesh = grid(triangles, partitions);
    println!(
        "mesh: {} nodes, {} triangles, {} lines, built in {:.2?}",
        mesh.nodes.len(),
        mesh.triangles.len(),
        mesh.lines.len(),
        t0.elapsed()
    );
    let o = WriteOptions::default;
    let runs: Vec<(&str, WriteOptions)> = vec![
        ("mesh.msh", o()),
        (
            "mesh.bin.msh",
            WriteOptions {
                encoding: Some(Encoding::Binary),
                ..o()
            },
        ),
        (
            "mesh.v22.msh",
            WriteOptions {
                msh_version: MshVersion::V2_2,
                ..o()
            },
        ),
        ("mesh.vtu", o()),
        (
            "mesh.ascii.vtu",
            WriteOptions {
                encoding: Some(Encoding::Ascii),
                ..o()
            },
        ),
        ("mesh.pvtu", o()),
        ("mesh.obj", o()),
        ("mesh.glb", o()),
        ("mesh.gltf", o()),
    ];
    for (name, opts) in runs {
        let t = Instant::now();
        let files = write(&mesh, dir.join(name), &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        let bytes: u64 = files
            .iter()
            .map(|f| std::fs::metadata(f).map_or(0, |m| m.len()))
            .sum();
        println!(
            "{name:>16}: {:>8.2?}  {:>8.1} MB in {} file(s)",
            t.elapsed(),
            bytes as f64 / 1e6,
            files.len()
        );
        for f in files {
            let _ = std::fs::remove_file(f);
        }
    }
}
