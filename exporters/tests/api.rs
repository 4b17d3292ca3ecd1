//! The public API: format table, options, errors, atomic writes, and no panic on any mesh.

mod common;

use std::path::Path;

use qdconvert_exporters::{
    msh, obj, vtu, write, write_measured, Coordinates, Durability, Encoding, EntityRef,
    ExportError, Format, Mesh, WriteOptions, Written,
};

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn extensions_map_to_formats() {
    for (p, f) in [
        ("a.msh", Format::Msh),
        ("a.VTU", Format::Vtu),
        ("dir.x/a.pvtu", Format::Pvtu),
        ("a.Obj", Format::Obj),
        ("a.gltf", Format::Gltf),
        ("a.glb", Format::Glb),
    ] {
        assert_eq!(Format::from_path(p).unwrap(), f, "{p}");
        assert_eq!(Format::from_extension(f.extension()), Some(f));
    }
}

#[test]
fn unknown_extension_lists_the_known_ones() {
    for p in ["mesh.stl", "mesh", "mesh.msh.bak"] {
        let e = Format::from_path(p).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, ExportError::UnknownFormat { .. }), "{p}: {e:?}");
        for f in Format::ALL {
            assert!(text.contains(&format!(".{}", f.extension())), "{p}: {text}");
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let e = write(
        &common::meshes::two_triangles(),
        dir.path().join("m.stl"),
        &WriteOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ExportError::UnknownFormat { .. }));
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn format_option_overrides_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mesh.dat");
    let opts = WriteOptions {
        format: Some(Format::Obj),
        ..WriteOptions::default()
    };
    write(&common::meshes::two_triangles(), &path, &opts).unwrap();
    assert!(std::fs::read_to_string(&path)
        .unwrap()
        .contains("\nf 1 2 4\n"));
}

#[test]
fn options_a_format_cannot_honour_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::meshes::two_triangles();
    for (file, enc) in [
        ("a.obj", Encoding::Binary),
        ("a.gltf", Encoding::Binary),
        ("a.glb", Encoding::Ascii),
    ] {
        let opts = WriteOptions {
            encoding: Some(enc),
            ..WriteOptions::default()
        };
        let e = write(&mesh, dir.path().join(file), &opts).unwrap_err();
        assert!(matches!(e, ExportError::BadOptions(_)), "{file}: {e:?}");
    }
    let opts = WriteOptions {
        coordinates: Coordinates::Plane3d,
        ..WriteOptions::default()
    };
    for f in Format::ALL {
        let e = write(
            &mesh,
            dir.path().join(format!("a.{}", f.extension())),
            &opts,
        )
        .unwrap_err();
        assert!(matches!(e, ExportError::BadOptions(_)), "{f:?}: {e:?}");
    }
    assert!(
        files_in(dir.path()).is_empty(),
        "{:?}",
        files_in(dir.path())
    );
}

/// Every format takes a mesh 1e200 or 1e-200 wide except glTF, whose f32 positions cannot
/// hold it: refused with the reason, and no file left.
#[test]
fn gltf_refuses_widths_f32_cannot_hold() {
    let dir = tempfile::tempdir().unwrap();
    for s in [1e200, 1e-200] {
        let mut mesh = common::meshes::two_triangles();
        for p in &mut mesh.nodes {
            *p = p.map(|x| x * s);
        }
        for f in Format::ALL {
            let path = dir.path().join(format!("w{s:e}.{}", f.extension()));
            let r = write(&mesh, &path, &WriteOptions::default());
            if matches!(f, Format::Gltf | Format::Glb) {
                let e = r.unwrap_err().to_string();
                assert!(
                    e.contains("32-bit floats") && e.contains("wide"),
                    "{f:?}: {e}"
                );
                assert!(!path.exists());
            } else {
                r.unwrap_or_else(|e| panic!("{f:?} at {s:e}: {e}"));
            }
        }
    }
}

/// Ways to break a valid mesh, each caught before anything is written.
fn broken() -> Vec<(&'static str, Mesh)> {
    let good = common::meshes::square_with_hole;
    let mut list = Vec::new();
    let mut m = good();
    m.triangles[3][1] = m.nodes.len() as u32;
    list.push(("node index out of range", m));
    let mut m = good();
    m.surfaces.push(m.surfaces[0].clone());
    list.push(("surface tag twice", m));
    let mut m = good();
    m.curves[0].tag = 0;
    list.push(("tag 0", m));
    let mut m = good();
    m.nodes[5][0] = f64::NAN;
    list.push(("NaN node", m));
    let mut m = good();
    m.surfaces[0].physicals.push(0);
    list.push(("physical tag 0", m));
    let mut m = good();
    m.node_entity[2] = EntityRef { dim: 3, tag: 1 };
    list.push(("classified on dimension 3", m));
    let mut m = good();
    m.triangle_quality.pop();
    list.push(("missing quality", m));
    let mut m = good();
    m.triangle_partition[0] = 5;
    list.push(("partition out of range", m));
    let mut m = good();
    m.triangles[0].swap(0, 1);
    list.push(("clockwise triangle", m));
    let mut m = good();
    m.physical_groups[0].name = "a\nb".into();
    list.push(("line break in a name", m));
    // unknown entities, by a small tag and by one too large for a table of tags
    let mut m = good();
    m.triangle_surface[1] = 99;
    list.push(("triangle on an unknown surface", m));
    let mut m = good();
    m.line_curve[0] = 4_000_000_000;
    list.push(("line on a huge unknown curve tag", m));
    let mut m = good();
    let tag = m.curves[0].tag;
    m.node_entity[0] = EntityRef {
        dim: 1,
        tag: tag + 1000,
    };
    list.push(("node on an unknown curve", m));
    list
}

#[test]
fn inconsistent_meshes_are_refused_and_leave_files_alone() {
    let dir = tempfile::tempdir().unwrap();
    for f in Format::ALL {
        let path = dir.path().join(format!("out.{}", f.extension()));
        std::fs::write(&path, b"previous content").unwrap();
    }
    let before = files_in(dir.path());
    for (what, mesh) in broken() {
        for f in Format::ALL {
            let path = dir.path().join(format!("out.{}", f.extension()));
            let e = write(&mesh, &path, &WriteOptions::default()).unwrap_err();
            assert!(
                matches!(e, ExportError::InvalidMesh(_)),
                "{what}, {f:?}: {e:?}"
            );
            assert!(e.to_string().contains("please report"), "{e}");
            assert_eq!(
                std::fs::read(&path).unwrap(),
                b"previous content",
                "{what}, {f:?}"
            );
        }
    }
    assert_eq!(
        files_in(dir.path()),
        before,
        "temporary files were left behind"
    );
}

#[test]
fn io_errors_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing-dir").join("out.msh");
    let e = write(
        &common::meshes::two_triangles(),
        &path,
        &WriteOptions::default(),
    )
    .unwrap_err();
    match &e {
        ExportError::Io { path: Some(p), .. } => assert_eq!(p, &path),
        other => panic!("expected an I/O error, got {other:?}"),
    }
    assert!(e.to_string().contains("missing-dir"), "{e}");
}

#[test]
fn rewriting_replaces_the_whole_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.obj");
    std::fs::write(&path, vec![b'x'; 1 << 20]).unwrap();
    let files = write(
        &common::meshes::two_triangles(),
        &path,
        &WriteOptions::default(),
    )
    .unwrap();
    assert_eq!(files, vec![path.clone()]);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.starts_with("# qdconvert mesh: 4 vertices, 2 triangles"),
        "{text}"
    );
    assert!(!text.contains('x'));
    assert_eq!(files_in(dir.path()), vec!["out.obj".to_string()]);
}

#[test]
fn multi_file_outputs_list_the_main_file_last() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::meshes::partitioned();
    let files = write(&mesh, dir.path().join("p.pvtu"), &WriteOptions::default()).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["p_0.vtu", "p_1.vtu", "p_2.vtu", "p_3.vtu", "p.pvtu"]
    );
    let text = std::fs::read_to_string(dir.path().join("p.pvtu")).unwrap();
    for n in &names[..4] {
        assert!(text.contains(&format!("Source=\"{n}\"")), "{text}");
    }
}

#[test]
fn stream_writers_match_file_writers() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::meshes::two_faces();
    type StreamWriter =
        fn(&Mesh, &mut dyn std::io::Write, &WriteOptions) -> Result<(), ExportError>;
    let cases: [(&str, StreamWriter); 3] = [
        ("a.msh", msh::write_to),
        ("a.vtu", vtu::write_to),
        ("a.obj", obj::write_to),
    ];
    for (file, to) in cases {
        let opts = WriteOptions::default();
        let path = dir.path().join(file);
        write(&mesh, &path, &opts).unwrap();
        let mut buf = Vec::new();
        to(&mesh, &mut buf, &opts).unwrap();
        assert_eq!(buf, std::fs::read(&path).unwrap(), "{file}");
    }
}

#[test]
fn empty_mesh_writes_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = Mesh {
        num_partitions: 1,
        ..Mesh::default()
    };
    for v in common::variants() {
        let files = common::write_variant(&mesh, dir.path(), "empty", &v);
        assert!(!files.is_empty(), "{}", v.suffix);
    }
}

/// A small deterministic generator for the fuzz-style test below.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

#[test]
fn corrupted_meshes_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let base = common::meshes::cases();
    let variants = common::variants();
    let mut errors = 0;
    for round in 0..300 {
        let mut m = base[rng.below(base.len())].1.clone();
        for _ in 0..1 + rng.below(3) {
            let big = [0u32, 1, 2, 7, 1000, u32::MAX][rng.below(6)];
            match rng.below(12) {
                0 if !m.triangles.is_empty() => {
                    let t = rng.below(m.triangles.len());
                    m.triangles[t][rng.below(3)] = big;
                }
                1 if !m.lines.is_empty() => {
                    let l = rng.below(m.lines.len());
                    m.lines[l][rng.below(2)] = big;
                }
                2 if !m.node_entity.is_empty() => {
                    let n = rng.below(m.node_entity.len());
                    m.node_entity[n] = EntityRef {
                        dim: rng.below(4) as u8,
                        tag: big,
                    };
                }
                3 if !m.triangle_surface.is_empty() => {
                    let t = rng.below(m.triangle_surface.len());
                    m.triangle_surface[t] = big;
                }
                4 if !m.curves.is_empty() => {
                    let c = rng.below(m.curves.len());
                    m.curves[c].tag = big;
                }
                5 if !m.surfaces.is_empty() => {
                    let s = rng.below(m.surfaces.len());
                    m.surfaces[s]
                        .boundary
                        .push(i64::from(big) * if rng.below(2) == 0 { 1 } else { -1 });
                }
                6 => m.num_partitions = big,
                7 if !m.points.is_empty() => {
                    let p = rng.below(m.points.len());
                    m.points[p].node = big;
                }
                8 if !m.surfaces.is_empty() => {
                    let s = rng.below(m.surfaces.len());
                    m.surfaces[s].physicals.push(big);
                }
                9 if !m.triangle_partition.is_empty() => {
                    let t = rng.below(m.triangle_partition.len());
                    m.triangle_partition[t] = big % 5;
                    m.num_partitions = m.num_partitions.max(1 + big % 5);
                }
                10 => {
                    m.plane = Some(qdconvert_exporters::Plane {
                        origin: [f64::MAX, 0.0, 0.0],
                        u: [1e308, 0.0, 0.0],
                        v: [0.0, 1.0, 0.0],
                    })
                }
                _ => {
                    let k = rng.below(m.nodes.len().max(1));
                    if let Some(n) = m.nodes.get_mut(k) {
                        n[rng.below(2)] =
                            [f64::INFINITY, -0.0, 1e300, f64::MIN_POSITIVE][rng.below(4)];
                    }
                }
            }
        }
        let v = &variants[round % variants.len()];
        let mut opts = v.opts.clone();
        if rng.below(4) == 0 {
            opts.coordinates = Coordinates::Plane3d;
        }
        let path = dir.path().join(format!("fuzz{}", v.suffix));
        match write(&m, &path, &opts) {
            Ok(files) => assert!(files.iter().all(|f| f.exists())),
            Err(ExportError::InvalidMesh(_) | ExportError::BadOptions(_)) => errors += 1,
            Err(e) => panic!("round {round}: unexpected error kind {e:?}"),
        }
    }
    assert!(
        errors > 100,
        "most corruptions should be caught, only {errors} were"
    );
}

#[test]
fn renamed_files_are_the_synced_files_without_the_syncing() {
    // the same bytes either way; syncing is timed, and left out when only renamed
    let dir = tempfile::tempdir().unwrap();
    let mesh = common::meshes::two_triangles();
    for f in Format::ALL {
        let name = |d: &str| dir.path().join(format!("{d}.{}", f.extension()));
        let synced = write_measured(&mesh, name("synced"), &WriteOptions::default()).unwrap();
        let opts = WriteOptions {
            durability: Durability::Renamed,
            ..WriteOptions::default()
        };
        let renamed = write_measured(&mesh, name("renamed"), &opts).unwrap();
        assert!(synced.sync_seconds > 0.0, "{f:?}: {synced:?}");
        assert_eq!(renamed.sync_seconds, 0.0, "{f:?}");
        assert_eq!(synced.files.len(), renamed.files.len(), "{f:?}");
        assert_eq!(synced.files.last(), Some(&name("synced")), "{f:?}");
        assert_eq!(renamed.files.last(), Some(&name("renamed")), "{f:?}");
        let main = |w: &Written| std::fs::read(w.files.last().unwrap()).unwrap();
        if f != Format::Pvtu {
            // (a .pvtu names its pieces after its own stem)
            assert_eq!(main(&synced), main(&renamed), "{f:?}");
        }
    }
    let left: Vec<_> = files_in(dir.path())
        .into_iter()
        .filter(|p| p.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}
