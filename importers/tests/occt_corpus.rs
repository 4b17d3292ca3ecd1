//! Every STEP and IGES file of the corpus, read in the worker process: each gives a drawing
//! or an error that names the file and says what is wrong; none takes the test process
//! down. The known bad files give their specific errors; every drawing is well formed
//! (valid curves, regions indexing existing curves, a plane, closed loops).

#![cfg(feature = "occt")]

mod occt_support;

use occt_support::*;
use qdconvert_importers::{occt, ImportError, ImportOptions, OcctRun, PlaneChoice};
use std::time::Duration;

/// What the corpus files give with the default options: `Ok(regions)` or `Err(part of
/// the message)`.
const EXPECTED: &[(&str, Result<usize, &str>)] = &[
    ("iges/gmsh_cube1000.igs", Ok(1)),
    ("iges/occt_Disc.igs", Ok(0)),
    ("iges/occt_OCC26138_Torus.igs", Err("no planar face")),
    ("iges/occt_OCC8842_cylinder_CATIA.igs", Ok(1)),
    (
        "iges/occt_bad_header.igs",
        Err("IGES global section: no valid unit"),
    ),
    ("iges/occt_bug24012_line.igs", Ok(0)),
    ("step/freecad_gasket1_flat_ring.p21.step", Ok(1)),
    ("step/gmsh_part.step", Ok(1)),
    ("step/gmsh_sewfaces.step", Ok(2)),
    ("step/gmsh_t20_data.step", Ok(1)),
    (
        "step/gmsh_torus_step_header_data.stp",
        Err("no planar face"),
    ),
    ("step/gmsh_wrenchnut.stp", Ok(2)),
    ("step/occt_bug24746_ENI.stp", Ok(1)),
    ("step/occt_bug25169_box-openshell.stp", Ok(1)),
    (
        "step/occt_bug28414_bug_toroidal_surface.stp",
        Err("no planar face"),
    ),
    ("step/occt_bug30149_comb_bug.step", Ok(1)),
    (
        "step/occt_bug33638_tessellated_cube.stp",
        Err("only tessellated geometry"),
    ),
    ("step/occt_bug3883_xr2-ct-214_l-bracket.stp", Ok(1)),
    ("step/occt_occ23010.step", Ok(1)),
    ("step/occt_trj10_ap209-eb.stp", Ok(1)),
    ("step/occt_trj2_as1-ac-214.stp", Ok(3)),
    ("step/occt_trj7_c2-ec-214.stp", Ok(1)),
    ("step/occt_trj7_c2-tc-203.stp", Ok(1)),
    ("step/occt_trj7_c2-ug-214.stp", Ok(1)),
    ("step/occt_trj9_c2-pe-214.stp", Ok(1)),
    ("step/occt_trj9_c2-sy-214.stp", Ok(1)),
];

#[test]
fn every_corpus_file_reads_or_fails_clearly() {
    let files = corpus_files();
    assert_eq!(files.len(), EXPECTED.len(), "the corpus changed: {files:?}");
    for path in files {
        let name = format!(
            "{}/{}",
            path.parent()
                .unwrap()
                .file_name()
                .unwrap()
                .to_str()
                .unwrap(),
            path.file_name().unwrap().to_str().unwrap()
        );
        let want = EXPECTED
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{name} is not in EXPECTED"))
            .1;
        let got = qdconvert_importers::read(&path, &isolated());
        match (got, want) {
            (Ok(d), Ok(regions)) => {
                assert_eq!(d.regions.len(), regions, "{name}: regions");
                check_drawing(&name, &d);
            }
            (Err(e), Err(part)) => {
                assert!(
                    names_file(&e, &path),
                    "{name}: error does not name the file: {e}"
                );
                assert!(e.to_string().contains(part), "{name}: {e}");
                assert!(matches!(e, ImportError::Invalid { .. }), "{name}: {e:?}");
            }
            (Ok(d), Err(part)) => panic!(
                "{name}: read ({} regions) where an error with \"{part}\" was expected",
                d.regions.len()
            ),
            (Err(e), Ok(_)) => panic!("{name}: {e}"),
        }
    }
}

/// Every curve valid, every loop of existing curves and closed within the tolerance of the
/// model, a plane with unit axes, a report naming the plane.
fn check_drawing(name: &str, d: &qdconvert_importers::Drawing) {
    assert!(!d.curves.is_empty(), "{name}: no curves");
    for (i, c) in d.curves.iter().enumerate() {
        c.curve
            .validate()
            .unwrap_or_else(|e| panic!("{name}: curve {i}: {e}"));
    }
    let plane = d.plane.unwrap_or_else(|| panic!("{name}: no plane"));
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    assert!((dot(plane.u, plane.u) - 1.0).abs() < 1e-12, "{name}");
    assert!((dot(plane.v, plane.v) - 1.0).abs() < 1e-12, "{name}");
    assert!(dot(plane.u, plane.v).abs() < 1e-12, "{name}");
    assert!(
        d.report.warnings.iter().any(|w| w.starts_with("plane (")),
        "{name}: the report does not say which plane: {:?}",
        d.report.warnings
    );
    let size = d.bbox().diagonal();
    for (ri, r) in d.regions.iter().enumerate() {
        for l in &r.loops {
            assert!(!l.is_empty(), "{name}: region {ri}: empty loop");
            for &c in l {
                assert!(
                    c < d.curves.len(),
                    "{name}: region {ri}: curve {c} out of range"
                );
            }
        }
        let g = region_geom(d, r);
        assert!(
            g.gap <= 1e-6 * size + d.tolerance.unwrap_or(0.0) * 10.0,
            "{name}: region {ri}: a loop has a gap of {} (size {size})",
            g.gap
        );
        assert!(g.area > 0.0, "{name}: region {ri}: area {}", g.area);
    }
}

#[test]
fn the_crashing_file_is_refused_in_process_too() {
    // OCCT 7.8.1 segfaults transferring this tessellated-only file; the reader refuses it
    // before the transfer, so even the in-process read survives.
    let path = corpus("step/occt_bug33638_tessellated_cube.stp");
    let e = occt::read_in_process(&path, &ImportOptions::default()).unwrap_err();
    assert!(names_file(&e, &path), "{e}");
    assert!(e.to_string().contains("no B-rep"), "{e}");
}

#[test]
fn in_process_and_isolated_reads_agree() {
    for name in [
        "step/freecad_gasket1_flat_ring.p21.step",
        "step/occt_trj2_as1-ac-214.stp",
        "iges/occt_Disc.igs",
    ] {
        let path = corpus(name);
        let a = occt::read_in_process(&path, &ImportOptions::default()).unwrap();
        let b = read_isolated(name, &ImportOptions::default()).unwrap();
        assert_eq!(a, b, "{name}");
    }
}

#[test]
fn unset_run_mode_is_refused_with_the_choices() {
    let path = corpus("step/occt_trj7_c2-ug-214.stp");
    let e = qdconvert_importers::read(&path, &ImportOptions::default()).unwrap_err();
    assert!(matches!(e, ImportError::Unsupported { .. }), "{e:?}");
    assert!(e.to_string().contains("OcctRun::Worker"), "{e}");
    let d = qdconvert_importers::read(
        &path,
        &ImportOptions {
            occt: OcctRun::InProcess,
            ..ImportOptions::default()
        },
    )
    .unwrap();
    assert_eq!(d.regions.len(), 1);
}

#[test]
fn worker_crash_and_timeout_become_errors() {
    let path = corpus("step/occt_trj7_c2-ug-214.stp");
    // A worker that dies by a signal.
    let mut crash = std::process::Command::new("sh");
    crash.args(["-c", "kill -SEGV $$", "sh"]);
    let e = occt::read_isolated(&path, &ImportOptions::default(), crash).unwrap_err();
    assert!(names_file(&e, &path), "{e}");
    assert!(e.to_string().contains("SIGSEGV"), "{e}");
    // A worker that hangs.
    let mut hang = std::process::Command::new("sh");
    hang.args(["-c", "sleep 30", "sh"]);
    let start = std::time::Instant::now();
    let e = occt::read_isolated_timeout(
        &path,
        &ImportOptions::default(),
        hang,
        Duration::from_millis(300),
    )
    .unwrap_err();
    assert!(start.elapsed() < Duration::from_secs(10));
    assert!(e.to_string().contains("longer than"), "{e}");
    // A worker that answers nonsense.
    let mut junk = std::process::Command::new("sh");
    junk.args(["-c", "echo hello", "sh"]);
    let e = occt::read_isolated(&path, &ImportOptions::default(), junk).unwrap_err();
    assert!(matches!(e, ImportError::Internal { .. }), "{e:?}");
    // A worker that cannot be started.
    let none = std::process::Command::new("/nonexistent/qdconvert-worker");
    let e = occt::read_isolated(&path, &ImportOptions::default(), none).unwrap_err();
    assert!(e.to_string().contains("cannot be started"), "{e}");
}

#[test]
fn worker_usage_errors() {
    for args in [vec![], vec!["a.step"], vec!["a.step", "{not json"]] {
        let out = worker().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn bad_inputs_are_clear_errors() {
    let missing = corpus("step/no_such_file.step");
    let e = read_isolated("step/no_such_file.step", &ImportOptions::default()).unwrap_err();
    assert!(matches!(e, ImportError::Io { .. }), "{e:?}");
    assert!(names_file(&e, &missing));

    let dir = std::env::temp_dir().join(format!("qdconvert-occt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let garbage = dir.join("garbage.step");
    std::fs::write(&garbage, b"this is not a STEP file\n").unwrap();
    let e = occt::read_isolated(&garbage, &ImportOptions::default(), worker()).unwrap_err();
    assert!(names_file(&e, &garbage), "{e}");
    assert!(matches!(e, ImportError::Invalid { .. }), "{e:?}");
    let empty = dir.join("empty.igs");
    std::fs::write(&empty, b"").unwrap();
    let e = occt::read_isolated(&empty, &ImportOptions::default(), worker()).unwrap_err();
    assert!(names_file(&e, &empty), "{e}");
    let truncated = dir.join("truncated.step");
    let full = std::fs::read(corpus("step/occt_occ23010.step")).unwrap();
    std::fs::write(&truncated, &full[..full.len() / 2]).unwrap();
    match occt::read_isolated(&truncated, &ImportOptions::default(), worker()) {
        Ok(d) => assert!(!d.curves.is_empty()),
        Err(e) => assert!(names_file(&e, &truncated), "{e}"),
    }
    let _ = std::fs::remove_dir_all(&dir);

    let gasket = "step/freecad_gasket1_flat_ring.p21.step";
    for (opts, part) in [
        (
            ImportOptions {
                heal_tol: Some(-1.0),
                ..ImportOptions::default()
            },
            "healing tolerance -1 is not a length",
        ),
        (
            ImportOptions {
                plane: PlaneChoice::Plane {
                    origin: [0.0; 3],
                    normal: [0.0; 3],
                },
                ..ImportOptions::default()
            },
            "not a plane",
        ),
        (
            ImportOptions {
                plane: PlaneChoice::Z(1000.0),
                ..ImportOptions::default()
            },
            "meets no face",
        ),
        (
            ImportOptions {
                faces: vec!["99".into()],
                ..ImportOptions::default()
            },
            "out of range",
        ),
        (
            ImportOptions {
                faces: vec!["no such face".into()],
                ..ImportOptions::default()
            },
            "no face is named",
        ),
        (
            ImportOptions {
                max_file_size: 100,
                ..ImportOptions::default()
            },
            "limit",
        ),
    ] {
        let e = read_isolated(gasket, &opts).unwrap_err();
        assert!(e.to_string().contains(part), "{part}: {e}");
        assert!(names_file(&e, &corpus(gasket)), "{e}");
    }
}
