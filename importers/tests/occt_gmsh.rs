//! Side by side with Gmsh's OCC import (`tests/reference/occt_gmsh_faces.py`, run with the
//! reference interpreter: `$QDCONVERT_PYTHON`, default `$HOME/.cache/qdconvert-venv/bin/python`,
//! set up by `scripts/setup-reference-tools.sh`; a missing interpreter or Gmsh fails the
//! test). For every region this reader makes, Gmsh's face with the same centre of area
//! has the same area within 0.1 %, the same number of distinct boundary curves and the
//! same number of curve loops (outer + holes). Figures are printed (`--nocapture`).

#![cfg(feature = "occt")]

mod occt_support;

use occt_support::*;
use qdconvert_importers::{Drawing, ImportOptions};
use std::path::PathBuf;
use std::process::Command;

fn python() -> PathBuf {
    let py = std::env::var_os("QDCONVERT_PYTHON")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let home = std::env::var_os("HOME").expect("HOME is not set");
            PathBuf::from(home).join(".cache/qdconvert-venv/bin/python")
        });
    assert!(
        py.exists(),
        "reference Python interpreter {} is missing: run scripts/setup-reference-tools.sh (or set QDCONVERT_PYTHON)",
        py.display()
    );
    let ok = Command::new(&py)
        .args(["-c", "import gmsh"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        ok,
        "gmsh is not installed for {}: run scripts/setup-reference-tools.sh",
        py.display()
    );
    py
}

struct GmshFace {
    kind: String,
    area: f64,
    center: [f64; 3],
    curves: usize,
    loops: usize,
}

fn gmsh_faces(name: &str) -> (Vec<GmshFace>, usize) {
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference/occt_gmsh_faces.py");
    let out = Command::new(python())
        .arg(&script)
        .arg(corpus(name))
        .output()
        .expect("running the Gmsh reference script");
    assert!(
        out.status.success(),
        "{name}: Gmsh script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .expect("JSON");
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    let faces = v["surfaces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| GmshFace {
            kind: s["type"].as_str().unwrap().to_string(),
            area: s["area"].as_f64().unwrap(),
            center: [
                s["center"][0].as_f64().unwrap(),
                s["center"][1].as_f64().unwrap(),
                s["center"][2].as_f64().unwrap(),
            ],
            curves: s["curves"].as_u64().unwrap() as usize,
            loops: s["loops"].as_u64().unwrap() as usize,
        })
        .collect();
    (faces, v["curves"].as_u64().unwrap() as usize)
}

fn compare(name: &str, d: &Drawing) -> usize {
    let (faces, _) = gmsh_faces(name);
    let size = d.bbox().diagonal();
    for (ri, r) in d.regions.iter().enumerate() {
        let g = region_geom(d, r);
        let c = to_3d(d, g.centroid);
        let dist = |f: &GmshFace| {
            ((f.center[0] - c[0]).powi(2)
                + (f.center[1] - c[1]).powi(2)
                + (f.center[2] - c[2]).powi(2))
            .sqrt()
        };
        let best = faces
            .iter()
            .filter(|f| (f.area - g.area).abs() <= 1e-3 * f.area)
            .min_by(|a, b| dist(a).total_cmp(&dist(b)))
            .unwrap_or_else(|| {
                panic!(
                    "{name}: region {ri} (area {}, centre {c:?}): no Gmsh face of that area",
                    g.area
                )
            });
        let rel = (g.area - best.area).abs() / best.area;
        eprintln!(
            "{name}: region {ri}: area {:.6} vs Gmsh {:.6} ({} face), rel. diff {:.2e}; curves {} vs {}; loops {} vs {}; centre offset {:.2e}",
            g.area,
            best.area,
            best.kind,
            rel,
            g.curves,
            best.curves,
            g.holes + 1,
            best.loops,
            dist(best)
        );
        assert!(
            dist(best) <= 1e-4 * size,
            "{name}: region {ri}: centre {c:?} vs {:?}",
            best.center
        );
        assert!(
            rel <= 1e-3,
            "{name}: region {ri}: area {} vs {}",
            g.area,
            best.area
        );
        assert_eq!(
            g.curves, best.curves,
            "{name}: region {ri}: boundary curves"
        );
        assert_eq!(g.holes + 1, best.loops, "{name}: region {ri}: loops");
    }
    d.regions.len()
}

#[test]
fn faces_match_gmsh() {
    let mut total = 0;
    for name in [
        "step/freecad_gasket1_flat_ring.p21.step",
        "step/occt_trj9_c2-sy-214.stp",
        "step/occt_bug30149_comb_bug.step",
        "step/occt_occ23010.step",
        "step/gmsh_t20_data.step",
        "step/occt_trj7_c2-ec-214.stp",
        "step/occt_trj7_c2-tc-203.stp",
        "step/occt_trj2_as1-ac-214.stp",
        "step/occt_bug3883_xr2-ct-214_l-bracket.stp",
        "step/gmsh_part.step",
        "step/gmsh_wrenchnut.stp",
        "step/occt_bug24746_ENI.stp",
        "iges/occt_OCC8842_cylinder_CATIA.igs",
        "iges/gmsh_cube1000.igs",
    ] {
        total += compare(name, &drawing(name));
    }
    assert!(total >= 14, "{total} regions compared");
}

#[test]
fn every_planar_face_of_a_part_matches_gmsh() {
    // Each planar face of the flange plate chosen by index, holes and all.
    let name = "step/occt_occ23010.step";
    let mut compared = 0;
    for i in 0..12 {
        let opts = ImportOptions {
            faces: vec![i.to_string()],
            ..ImportOptions::default()
        };
        if let Ok(d) = read_isolated(name, &opts) {
            compared += compare(name, &d);
        }
    }
    assert_eq!(compared, 4, "the four planar faces");
}

#[test]
fn wireframe_curve_count_matches_gmsh() {
    let name = "iges/occt_Disc.igs";
    let (faces, curves) = gmsh_faces(name);
    assert!(faces.is_empty());
    let d = drawing(name);
    eprintln!("{name}: {} curves vs Gmsh {curves}", d.curves.len());
    assert_eq!(d.curves.len(), curves);
}
