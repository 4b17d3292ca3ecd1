//! A real electromagnetics solver on a default output: AWS Palace (`palace-solver` from
//! PyPI, installed into the reference venv by `scripts/setup-reference-tools.sh`) solves the
//! 2D boundary-mode problem of a coaxial cross-section that qdconvert meshes from a DXF
//! drawing (circle r = 1 on layer INNER, r = 2.3 on layer OUTER, dielectric εr = 2).
//!
//! The mesh is written with no option but `--msh-version 2.2` (MFEM, and so Palace, reads
//! only Gmsh 2.2). Palace's boundary conditions name the curve groups qdconvert made from
//! the layers. Exact answers: Z0 = (η0 / 2π) ln(b / a) / √εr and n_eff = √εr.
//! Requirements (issue "solver-ready output"): Z0 within 1e-3 with first-order elements and
//! within 1e-4 with `--order 2` (curved 6-node triangles, Palace's order 2), n_eff within
//! 1e-6, and no warning in Palace's log. (The eigensolver's target is set off
//! the exact n_eff: shift-and-invert at an exact eigenvalue is singular.)

mod common;

use assert_cmd::Command;
use std::collections::BTreeMap;
use std::path::Path;

const COAX_DXF: &str = "0\nSECTION\n2\nENTITIES\n\
0\nCIRCLE\n8\nINNER\n10\n0.0\n20\n0.0\n30\n0.0\n40\n1.0\n\
0\nCIRCLE\n8\nOUTER\n10\n0.0\n20\n0.0\n30\n0.0\n40\n2.3\n\
0\nENDSEC\n0\nEOF\n";

/// `$PhysicalNames` of a Gmsh 2.2 ASCII file: (dim, name) -> tag.
fn physical_names(msh: &Path) -> BTreeMap<(u8, String), u32> {
    let text = std::fs::read_to_string(msh).unwrap();
    let mut lines = text.lines().skip_while(|l| *l != "$PhysicalNames").skip(1);
    let n: usize = lines
        .next()
        .expect("a $PhysicalNames section")
        .parse()
        .unwrap();
    lines
        .take(n)
        .map(|l| {
            let mut f = l.splitn(3, ' ');
            let dim = f.next().unwrap().parse().unwrap();
            let tag = f.next().unwrap().parse().unwrap();
            let name = f.next().unwrap().trim_matches('"').to_string();
            ((dim, name), tag)
        })
        .collect()
}

/// The first data row of a Palace CSV file, by column name.
fn csv_row(path: &Path) -> BTreeMap<String, f64> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("Palace wrote no {}: {e}", path.display()));
    let mut rows = text.lines().filter(|l| !l.trim().is_empty());
    let head: Vec<String> = rows
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let vals: Vec<f64> = rows
        .next()
        .expect("a data row")
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    head.into_iter().zip(vals).collect()
}

fn column(row: &BTreeMap<String, f64>, prefix: &str) -> f64 {
    *row.iter()
        .find(|(k, _)| k.starts_with(prefix))
        .unwrap_or_else(|| panic!("no column {prefix} in {row:?}"))
        .1
}

#[test]
fn palace_solves_the_coax_cross_section_of_a_default_mesh() {
    let err = coax_z0_error(1);
    assert!(err < 1e-3, "Z0 is {err} off with first-order elements");
}

#[test]
fn palace_solves_the_coax_cross_section_of_a_second_order_mesh() {
    let err = coax_z0_error(2);
    assert!(err < 1e-4, "Z0 is {err} off with second-order elements");
}

/// Meshes the coax at element order `order`, solves it with Palace at that order, checks
/// n_eff and the log, and returns the relative error of Z0.
fn coax_z0_error(order: u8) -> f64 {
    let palace = common::palace();
    let dir = tempfile::tempdir().unwrap();
    let dxf = dir.path().join("coax.dxf");
    std::fs::write(&dxf, COAX_DXF).unwrap();
    let msh = dir.path().join("coax.msh");
    Command::cargo_bin("qdconvert")
        .unwrap()
        .arg(&dxf)
        .args(["--mcp-size", "0.1", "--msh-version", "2.2", "-q", "--order"])
        .arg(order.to_string())
        .arg("-o")
        .arg(&msh)
        .assert()
        .success();
    let names = physical_names(&msh);
    let tag = |dim: u8, name: &str| {
        *names
            .get(&(dim, name.to_string()))
            .unwrap_or_else(|| panic!("no group ({dim}, {name}) in {names:?}"))
    };
    let (inner, outer, dielectric) = (tag(1, "INNER"), tag(1, "OUTER"), tag(2, "OUTER"));
    let eps = 2.0f64;
    let config = serde_json::json!({
        "Problem": {"Type": "BoundaryMode", "Verbose": 2, "Output": "postpro"},
        "Model": {"Mesh": msh, "L0": 1.0e-3},
        "Domains": {"Materials": [{"Attributes": [dielectric], "Permittivity": eps, "Permeability": 1.0}]},
        "Boundaries": {
            "PEC": {"Attributes": [inner, outer]},
            "Postprocessing": {"Impedance": [{"Index": 1, "VoltagePath": [[1.0, 0.0], [2.3, 0.0]]}]}
        },
        "Solver": {
            "Order": order,
            "BoundaryMode": {"Freq": 1.0, "N": 1, "Save": 0, "Target": 0.9 * eps.sqrt(), "Tol": 1e-9},
            "Linear": {"Tol": 1e-10}
        }
    });
    let cfg = dir.path().join("coax.json");
    std::fs::write(&cfg, serde_json::to_string_pretty(&config).unwrap()).unwrap();
    let out = std::process::Command::new(&palace)
        .arg("-serial")
        .arg(&cfg)
        .current_dir(dir.path())
        .env("OMP_NUM_THREADS", "1")
        .output()
        .expect("run palace");
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "Palace failed:\n{log}");
    assert!(
        !log.to_lowercase().contains("warning"),
        "Palace warned:\n{log}"
    );
    let post = dir.path().join("postpro");
    let z = column(&csv_row(&post.join("mode-Z.csv")), "Z_PV");
    let n_eff = column(&csv_row(&post.join("mode-kn.csv")), "Re{n_eff}");
    let eta0 = 4e-7 * std::f64::consts::PI * 299_792_458.0;
    let z_exact = eta0 / (2.0 * std::f64::consts::PI) * (2.3f64).ln() / eps.sqrt();
    eprintln!("order {order}: Z0 {z} (exact {z_exact}), n_eff {n_eff}");
    assert!((n_eff - eps.sqrt()).abs() < 1e-6, "n_eff {n_eff}");
    ((z - z_exact) / z_exact).abs()
}
