//! A finite-element solver on qdconvert meshes read through meshio: scikit-fem (PyPI,
//! installed into the reference venv) solves -Δu = 4 on the unit disk drawn as one DXF
//! circle, u = 0 on the circle (exact u = 1 - r²), at three MCPs and both element orders.
//! Requirement (issue "solver-ready output"): the L2 error falls at the expected rate as
//! the cells halve — about h² with linear triangles (at least 1.7 per halving, in log2) and
//! about h³ with `--order 2`, whose curved boundary elements follow the circle (at least
//! 2.8) — and the second-order error is far below the first-order one on the same mesh.

mod common;

use assert_cmd::Command;
use serde_json::Value;
use std::path::{Path, PathBuf};

const DISK_DXF: &str =
    "0\nSECTION\n2\nENTITIES\n0\nCIRCLE\n8\nDISK\n10\n0.0\n20\n0.0\n40\n1.0\n0\nENDSEC\n0\nEOF\n";

/// Runs `tests/reference/<script>` on `files` with the reference Python; its JSON list.
fn run_reference(script: &str, files: &[PathBuf]) -> Vec<Value> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(script);
    let r = std::process::Command::new(common::python())
        .arg(&script)
        .args(files)
        .output()
        .expect("run the reference Python");
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "scikit-fem failed: {stdout}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let line = stdout
        .lines()
        .find(|l| l.starts_with('['))
        .unwrap_or_else(|| panic!("no result in {stdout}"));
    serde_json::from_str(line).unwrap()
}

#[test]
fn poisson_error_falls_at_the_order_of_the_elements() {
    let dir = tempfile::tempdir().unwrap();
    let dxf = dir.path().join("disk.dxf");
    std::fs::write(&dxf, DISK_DXF).unwrap();
    let mut files = Vec::new();
    for order in [1, 2] {
        for depth in [3, 4, 5] {
            let out = dir.path().join(format!("d{depth}_o{order}.msh"));
            Command::cargo_bin("qdconvert")
                .unwrap()
                .arg(&dxf)
                .args([
                    "--mcp",
                    &depth.to_string(),
                    "--order",
                    &order.to_string(),
                    "-q",
                ])
                .arg("-o")
                .arg(&out)
                .assert()
                .success();
            files.push(out);
        }
    }
    let got = run_reference("skfem_poisson.py", &files);
    let l2: Vec<f64> = got.iter().map(|v| v["l2"].as_f64().unwrap()).collect();
    let quadratic: Vec<bool> = got
        .iter()
        .map(|v| v["quadratic"].as_bool().unwrap())
        .collect();
    eprintln!(
        "L2 errors, order 1: {:?}, order 2: {:?}",
        &l2[..3],
        &l2[3..]
    );
    assert_eq!(quadratic, [false, false, false, true, true, true]);
    for (order, errs, min_rate) in [(1, &l2[..3], 1.7), (2, &l2[3..], 2.8)] {
        for w in errs.windows(2) {
            let rate = (w[0] / w[1]).log2();
            assert!(
                rate >= min_rate,
                "order {order}: L2 error {} -> {}, rate {rate:.2} below {min_rate}",
                w[0],
                w[1]
            );
        }
    }
    for k in 0..3 {
        assert!(
            l2[3 + k] < 0.05 * l2[k],
            "second order is not far better: {l2:?}"
        );
    }
}

const L_DXF: &str = "0\nSECTION\n2\nENTITIES\n\
0\nLINE\n8\nL\n10\n-1\n20\n-1\n11\n1\n21\n-1\n\
0\nLINE\n8\nL\n10\n1\n20\n-1\n11\n1\n21\n0\n\
0\nLINE\n8\nL\n10\n1\n20\n0\n11\n0\n21\n0\n\
0\nLINE\n8\nL\n10\n0\n20\n0\n11\n0\n21\n1\n\
0\nLINE\n8\nL\n10\n0\n20\n1\n11\n-1\n21\n1\n\
0\nLINE\n8\nL\n10\n-1\n20\n1\n11\n-1\n21\n-1\n\
0\nENDSEC\n0\nEOF\n";

/// The automatic sizes grade toward the re-entrant corner of an L-shaped domain, where the
/// solution of Laplace's equation is singular (u = r^(2/3) sin(2θ/3)). Requirement (issue
/// "solver-ready output"): at about the triangle count of the uniform depth-4 mesh (at most
/// 20 % more), the graded mesh's H1 error is at most 0.75 of the uniform one's, and below
/// that of the uniform depth-5 mesh, which has four times the triangles.
#[test]
fn automatic_grading_toward_a_reentrant_corner_lowers_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let dxf = dir.path().join("l.dxf");
    std::fs::write(&dxf, L_DXF).unwrap();
    let mut files = Vec::new();
    for (name, args) in [
        ("auto.msh", &[][..]),
        ("u4.msh", &["--mcp", "4"][..]),
        ("u5.msh", &["--mcp", "5"][..]),
    ] {
        let out = dir.path().join(name);
        Command::cargo_bin("qdconvert")
            .unwrap()
            .arg(&dxf)
            .args(args)
            .args(["-q", "-o"])
            .arg(&out)
            .assert()
            .success();
        files.push(out);
    }
    let got = run_reference("skfem_lshape.py", &files);
    let n: Vec<f64> = got
        .iter()
        .map(|v| v["elements"].as_f64().unwrap())
        .collect();
    let e: Vec<f64> = got.iter().map(|v| v["h1"].as_f64().unwrap()).collect();
    eprintln!(
        "graded {} triangles H1 {}; uniform 4: {} / {}; uniform 5: {} / {}",
        n[0], e[0], n[1], e[1], n[2], e[2]
    );
    assert!(
        n[0] <= 1.2 * n[1],
        "graded mesh has {} triangles, uniform {}",
        n[0],
        n[1]
    );
    assert!(
        e[0] <= 0.75 * e[1],
        "graded H1 error {} vs uniform {}",
        e[0],
        e[1]
    );
    assert!(
        e[0] < e[2],
        "graded H1 error {} vs uniform depth 5 {}",
        e[0],
        e[2]
    );
}
