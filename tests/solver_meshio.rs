//! Default outputs go straight into meshio (the reader most solver pipelines — dolfinx,
//! scikit-fem, PETSc scripts — go through): a drawing with a named plate (layer PLATE), a
//! hole (layer HOLE) and an embedded strip (layer STRIP) is converted with no option to
//! every mesh format, and meshio reads each with every element block tagged, the curve
//! groups named after the layers, and triangles and lines in the counts qdconvert reports,
//! at element order 1 and 2 (meshio's `triangle6` and `line3`).

mod common;

use assert_cmd::Command;
use serde_json::Value;

const PLATE_DXF: &str = "0\nSECTION\n2\nENTITIES\n\
0\nLINE\n8\nPLATE\n10\n0\n20\n0\n11\n4\n21\n0\n\
0\nLINE\n8\nPLATE\n10\n4\n20\n0\n11\n4\n21\n3\n\
0\nLINE\n8\nPLATE\n10\n4\n20\n3\n11\n0\n21\n3\n\
0\nLINE\n8\nPLATE\n10\n0\n20\n3\n11\n0\n21\n0\n\
0\nCIRCLE\n8\nHOLE\n10\n1.2\n20\n1.5\n40\n0.5\n\
0\nLINE\n8\nSTRIP\n10\n2.5\n20\n1.0\n11\n3.5\n21\n2.0\n\
0\nENDSEC\n0\nEOF\n";

const READ: &str = r#"
import json, sys, meshio
m = meshio.read(sys.argv[1])
out = {"cells": {}, "tagged_blocks": 0, "blocks": len(m.cells), "names": {}}
for c in m.cells:
    out["cells"][c.type] = out["cells"].get(c.type, 0) + len(c.data)
for key in ("gmsh:physical", "physical"):
    if key in m.cell_data:
        out["tagged_blocks"] = sum(1 for d in m.cell_data[key] if len(d) and min(d) > 0)
out["names"] = {k: [int(x) for x in v] for k, v in m.field_data.items()}
print(json.dumps(out))
"#;

#[test]
fn meshio_reads_every_default_output_with_its_groups() {
    let py = common::python();
    let dir = tempfile::tempdir().unwrap();
    let dxf = dir.path().join("plate.dxf");
    std::fs::write(&dxf, PLATE_DXF).unwrap();
    for (name, extra) in [
        ("plate.msh", &[][..]),
        ("plate_bin.msh", &["--binary"][..]),
        ("plate22.msh", &["--msh-version", "2.2"][..]),
        ("plate22_bin.msh", &["--msh-version", "2.2", "--binary"][..]),
        ("plate.vtu", &[][..]),
        ("plate_o2.msh", &["--order", "2"][..]),
        (
            "plate22_o2.msh",
            &["--order", "2", "--msh-version", "2.2"][..],
        ),
        ("plate_o2.vtu", &["--order", "2"][..]),
    ] {
        let quadratic = name.contains("o2");
        let (tri, line) = if quadratic {
            ("triangle6", "line3")
        } else {
            ("triangle", "line")
        };
        let out = dir.path().join(name);
        let stats = dir.path().join(format!("{name}.json"));
        Command::cargo_bin("qdconvert")
            .unwrap()
            .arg(&dxf)
            .args(["--mcp", "5", "-q"])
            .args(extra)
            .arg("-o")
            .arg(&out)
            .arg("--stats")
            .arg(&stats)
            .assert()
            .success();
        let st: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let r = std::process::Command::new(&py)
            .arg("-c")
            .arg(READ)
            .arg(&out)
            .output()
            .expect("run the reference Python");
        assert!(
            r.status.success(),
            "meshio cannot read {name}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let text = String::from_utf8_lossy(&r.stdout);
        let got: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
        assert_eq!(
            got["cells"][tri], st["triangles"],
            "{name}: triangles {got}"
        );
        assert_eq!(
            got["tagged_blocks"], got["blocks"],
            "{name}: every element block has a positive physical tag: {got}"
        );
        if name.ends_with(".msh") {
            assert_eq!(got["cells"][line], st["lines"], "{name}: lines {got}");
            for layer in ["HOLE", "STRIP"] {
                let g = &got["names"][layer];
                assert_eq!(g[1], 1, "{name}: {layer} is a curve group: {got}");
            }
            assert!(
                got["cells"].get("vertex").is_none(),
                "{name}: points in no group are not written: {got}"
            );
        }
    }
}

/// The plate drawn 1e200 and 1e-200 times larger: meshed in a power-of-two multiple of its
/// units (`qdconvert::frame`) and written back in its own, so meshio reads the unit plate's
/// triangle count with coordinates at the drawing's scale, in `.msh` and `.vtu`.
#[test]
fn meshio_reads_a_drawing_at_1e200_and_1e_minus_200_in_its_own_units() {
    const POINTS: &str = r#"
import json, sys, meshio
m = meshio.read(sys.argv[1])
tri = sum(len(c.data) for c in m.cells if c.type == "triangle")
print(json.dumps({"triangles": tri, "xmax": float(m.points[:, 0].max()), "ymax": float(m.points[:, 1].max())}))
"#;
    let py = common::python();
    let dir = tempfile::tempdir().unwrap();
    let scaled = |s: f64| {
        // every number of the plate (coordinates and the radius) times s; DXF is pairs of
        // a group code line and a value line
        let lines: Vec<&str> = PLATE_DXF.lines().collect();
        let mut out = String::new();
        for pair in lines.chunks(2) {
            let value = match (pair[0].trim(), pair.get(1)) {
                ("10" | "20" | "11" | "21" | "40", Some(v)) => {
                    format!("{:e}", v.trim().parse::<f64>().unwrap() * s)
                }
                (_, v) => v.unwrap_or(&"").to_string(),
            };
            out.push_str(&format!("{}\n{value}\n", pair[0]));
        }
        out
    };
    let mut unit_triangles = None;
    for s in [1.0, 1e200, 1e-200] {
        for ext in ["msh", "vtu"] {
            let dxf = dir.path().join(format!("plate_{s:e}.dxf"));
            std::fs::write(&dxf, scaled(s)).unwrap();
            let out = dir.path().join(format!("plate_{s:e}.{ext}"));
            Command::cargo_bin("qdconvert")
                .unwrap()
                .arg(&dxf)
                .args(["--mcp", "5", "-q", "-o"])
                .arg(&out)
                .assert()
                .success();
            let r = std::process::Command::new(&py)
                .arg("-c")
                .arg(POINTS)
                .arg(&out)
                .output()
                .expect("run the reference Python");
            assert!(
                r.status.success(),
                "meshio cannot read {}: {}",
                out.display(),
                String::from_utf8_lossy(&r.stderr)
            );
            let text = String::from_utf8_lossy(&r.stdout);
            let got: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
            let tri = got["triangles"].as_u64().unwrap();
            assert!(tri > 100, "{got}");
            assert_eq!(
                *unit_triangles.get_or_insert(tri),
                tri,
                "scale {s:e}, .{ext}"
            );
            for (k, want) in [("xmax", 4.0 * s), ("ymax", 3.0 * s)] {
                let v = got[k].as_f64().unwrap();
                assert!(
                    (v / want - 1.0).abs() < 1e-12,
                    "scale {s:e}, .{ext}: {k} {v}"
                );
            }
        }
    }
}
