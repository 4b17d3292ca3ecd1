//! Our mesh of a STEP face against FreeCAD's own area of that face (FreeCAD from Debian,
//! `freecadcmd`, installed by `scripts/setup-reference-tools.sh`): the mesh of
//! `step/freecad_gasket1_flat_ring.p21.step` (an annulus, R = 30, r = 25) has FreeCAD's face
//! area within the chord error, and the error shrinks as the MCP grows.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

fn freecadcmd() -> PathBuf {
    if let Some(p) = std::env::var_os("QDCONVERT_FREECADCMD").filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    for dir in std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default()) {
        for name in ["freecadcmd", "FreeCADCmd"] {
            let p = dir.join(name);
            if p.is_file() {
                return p;
            }
        }
    }
    panic!("freecadcmd not found: run scripts/setup-reference-tools.sh (Debian package freecad)");
}

/// FreeCAD's areas of the planar faces of `step`, largest first.
fn freecad_planar_areas(step: &Path) -> Vec<f64> {
    let dir = tempfile::tempdir().unwrap();
    let result = dir.path().join("r.json");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/freecad_face_area.py");
    let out = std::process::Command::new(freecadcmd())
        .arg(&script)
        .env("QDC_INPUT", step)
        .env("QDC_OUTPUT", &result)
        .env("HOME", dir.path())
        .output()
        .expect("run freecadcmd");
    let text = std::fs::read_to_string(&result).unwrap_or_else(|_| {
        panic!(
            "FreeCAD wrote no result ({}):\n{}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["planar"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_f64().unwrap())
        .collect()
}

/// Area of our mesh of `step` at depth `mcp`, from `--stats`.
fn our_area(step: &Path, mcp: u32) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let stats = dir.path().join("s.json");
    Command::cargo_bin("qdconvert")
        .unwrap()
        .arg(step)
        .args(["--mcp", &mcp.to_string(), "-q", "-o"])
        .arg(dir.path().join("g.vtu"))
        .arg("--stats")
        .arg(&stats)
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    let surfaces = v["surfaces"].as_array().unwrap();
    assert_eq!(surfaces.len(), 1, "one annular face expected: {v}");
    surfaces[0]["area"].as_f64().unwrap()
}

#[test]
fn gasket_mesh_has_freecads_face_area() {
    let step = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/corpus/step/freecad_gasket1_flat_ring.p21.step");
    assert!(step.exists(), "corpus file {} missing", step.display());
    let planar = freecad_planar_areas(&step);
    assert_eq!(planar.len(), 2, "two flat sides of the ring: {planar:?}");
    let fc = planar[0];
    let exact = std::f64::consts::PI * (30.0f64.powi(2) - 25.0f64.powi(2));
    assert!(
        (fc - exact).abs() < 1e-6 * exact,
        "FreeCAD {fc}, π(R²−r²) {exact}"
    );
    let mut last = f64::INFINITY;
    for mcp in [5, 7, 9] {
        let ours = our_area(&step, mcp);
        let rel = (ours - fc).abs() / fc;
        // Chords inside one cell are at most its diagonal c = √2 h (h = 60 / 2^mcp): a
        // chord c of a circle of radius ρ cuts off a segment of area ≈ c³ / (12ρ), so each
        // circle's polygon misses at most 2πρ · c² / (12ρ) = π c² / 6 of area, whatever ρ.
        let h = 60.0 / f64::from(1u32 << mcp);
        let bound = 2.0 * std::f64::consts::PI * (2.0 * h * h) / 6.0 / fc;
        assert!(
            rel <= bound,
            "mcp {mcp}: ours {ours}, FreeCAD {fc}, rel {rel:e} > {bound:e}"
        );
        last = rel;
    }
    assert!(last < 1e-4, "finest error {last:e}");
}
