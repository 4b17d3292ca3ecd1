//! Shared test support: hand-built meshes and the reference-tool runner.
//!
//! The runner is the pattern for every crate whose tests check output against real
//! readers: [`python`] finds the interpreter of the reference-tool venv (env
//! `QDCONVERT_PYTHON`, default `$HOME/.cache/qdconvert-venv/bin/python`),
//! [`require_modules`] fails with an exact message when something is missing, and
//! [`run_reference`] runs a script from `tests/reference/`, whose last stdout line is one
//! JSON value. Missing tools make the test fail, never skip.

#![allow(dead_code)]

pub mod meshes;

use std::path::{Path, PathBuf};
use std::process::Command;

/// What to do when a tool is missing.
const SETUP: &str =
    "run scripts/setup-reference-tools.sh (it creates the venv and installs FreeCAD)";

/// The Python interpreter of the reference tools.
pub fn python() -> PathBuf {
    let p = match std::env::var_os("QDCONVERT_PYTHON").filter(|p| !p.is_empty()) {
        Some(p) => PathBuf::from(p),
        None => {
            let home = std::env::var_os("HOME")
                .expect("HOME is not set, so the reference venv cannot be found");
            PathBuf::from(home).join(".cache/qdconvert-venv/bin/python")
        }
    };
    assert!(
        p.exists(),
        "reference Python interpreter {} is missing (set QDCONVERT_PYTHON or {SETUP})",
        p.display()
    );
    p
}

/// Fails unless every module imports in the reference interpreter.
pub fn require_modules(modules: &[&str]) {
    let py = python();
    for m in modules {
        let out = Command::new(&py)
            .arg("-c")
            .arg(format!("import {m}"))
            .output()
            .expect("cannot run the reference Python");
        assert!(
            out.status.success(),
            "Python module `{m}` is missing in {} ({SETUP}): {}",
            py.display(),
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        );
    }
}

/// The directory of the reference scripts.
pub fn reference_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference")
}

/// Runs `tests/reference/<script>` with `args` and parses the JSON on its last stdout line.
pub fn run_reference(script: &str, args: &[&Path]) -> serde_json::Value {
    let mut cmd = Command::new(python());
    cmd.arg(reference_dir().join(script)).args(args);
    run_json(cmd, script)
}

/// Runs a command whose last stdout line is JSON; panics with its output otherwise.
pub fn run_json(mut cmd: Command, what: &str) -> serde_json::Value {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {what}: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout:\n{stdout}\nstderr:\n{stderr}",
        out.status
    );
    let last = stdout
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| {
        panic!("{what} printed no JSON on its last line ({e}):\n{stdout}\n{stderr}")
    })
}

/// The `freecadcmd` executable (env `QDCONVERT_FREECADCMD`, default from `PATH`).
pub fn freecadcmd() -> PathBuf {
    if let Some(p) = std::env::var_os("QDCONVERT_FREECADCMD").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        assert!(
            p.is_file(),
            "QDCONVERT_FREECADCMD names {}, which does not exist ({SETUP})",
            p.display()
        );
        return p;
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        for name in ["freecadcmd", "FreeCADCmd"] {
            let p = dir.join(name);
            if p.is_file() {
                return p;
            }
        }
    }
    panic!("freecadcmd is not on PATH (Debian package `freecad`; {SETUP})");
}

/// Runs a FreeCAD script from `tests/reference/` headless on `inputs`; the script reads
/// its input paths from env `QDC_INPUTS` (one per line) and writes `{path: report}` as JSON
/// to the file named by env `QDC_OUTPUT`. Returns each input's report. FreeCAD runs with a
/// temporary `HOME`, so it leaves no settings behind.
pub fn run_freecad(script: &str, inputs: &[&Path]) -> Vec<serde_json::Value> {
    let dir = tempfile::tempdir().expect("temp dir");
    let result = dir.path().join("result.json");
    let list: Vec<&str> = inputs
        .iter()
        .map(|p| p.to_str().expect("UTF-8 temp path"))
        .collect();
    let out = Command::new(freecadcmd())
        .arg(reference_dir().join(script))
        .env("QDC_INPUTS", list.join("\n"))
        .env("QDC_OUTPUT", &result)
        .env("HOME", dir.path())
        .output()
        .unwrap_or_else(|e| panic!("cannot run freecadcmd: {e}"));
    let text = std::fs::read_to_string(&result).unwrap_or_else(|_| {
        panic!(
            "FreeCAD script {script} wrote no result ({}):\nstdout:\n{}\nstderr:\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let all: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("FreeCAD script {script} wrote bad JSON ({e}): {text}"));
    list.iter()
        .map(|p| {
            all.get(*p)
                .unwrap_or_else(|| panic!("{script} reported nothing for {p}"))
                .clone()
        })
        .collect()
}

use qdconvert_exporters::{
    Coordinates, Encoding, Format, GltfBuffer, Mesh, MshVersion, WriteOptions,
};

/// One way of writing a mesh: a file name suffix and the options.
pub struct Variant {
    /// `<case><suffix>` is the file name; the suffix ends with the extension.
    pub suffix: &'static str,
    pub opts: WriteOptions,
}

/// Every output variant the tests write.
pub fn variants() -> Vec<Variant> {
    let o = WriteOptions::default;
    let v = |suffix, opts| Variant { suffix, opts };
    vec![
        v(".msh", o()),
        v(
            ".bin.msh",
            WriteOptions {
                encoding: Some(Encoding::Binary),
                ..o()
            },
        ),
        v(
            ".saveall.msh",
            WriteOptions {
                msh_save_all: true,
                ..o()
            },
        ),
        v(
            ".v22saveall.msh",
            WriteOptions {
                msh_version: MshVersion::V2_2,
                msh_save_all: true,
                ..o()
            },
        ),
        v(
            ".v22.msh",
            WriteOptions {
                msh_version: MshVersion::V2_2,
                ..o()
            },
        ),
        v(
            ".v22bin.msh",
            WriteOptions {
                msh_version: MshVersion::V2_2,
                encoding: Some(Encoding::Binary),
                ..o()
            },
        ),
        v(".vtu", o()),
        v(
            ".ascii.vtu",
            WriteOptions {
                encoding: Some(Encoding::Ascii),
                ..o()
            },
        ),
        v(
            ".lines.vtu",
            WriteOptions {
                vtk_lines: true,
                ..o()
            },
        ),
        v(".obj", o()),
        v(".gltf", o()),
        v(".glb", o()),
        v(
            ".sidecar.gltf",
            WriteOptions {
                gltf_buffer: GltfBuffer::Sidecar,
                ..o()
            },
        ),
        v(".pvtu", o()),
        v(
            ".ascii.pvtu",
            WriteOptions {
                encoding: Some(Encoding::Ascii),
                vtk_lines: true,
                ..o()
            },
        ),
    ]
}

/// Variants for meshes with a 3D plane.
pub fn variants_3d() -> Vec<Variant> {
    let o = || WriteOptions {
        coordinates: Coordinates::Plane3d,
        ..WriteOptions::default()
    };
    vec![
        Variant {
            suffix: ".3d.msh",
            opts: o(),
        },
        Variant {
            suffix: ".3d.ascii.vtu",
            opts: WriteOptions {
                encoding: Some(Encoding::Ascii),
                ..o()
            },
        },
        Variant {
            suffix: ".3d.obj",
            opts: o(),
        },
        Variant {
            suffix: ".3d.glb",
            opts: o(),
        },
    ]
}

/// Writes `mesh` as `<dir>/<name><suffix>`; returns every file written.
pub fn write_variant(mesh: &Mesh, dir: &Path, name: &str, v: &Variant) -> Vec<PathBuf> {
    let path = dir.join(format!("{name}{}", v.suffix));
    qdconvert_exporters::write(mesh, &path, &v.opts)
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()))
}

/// The format a variant writes.
pub fn format_of(v: &Variant) -> Format {
    Format::from_path(v.suffix).expect("variant suffix has a known extension")
}

/// Writes every variant of every case whose suffix passes `keep` into `dir`;
/// returns (case name, mesh, variant suffix, main file written).
pub fn write_all(
    dir: &Path,
    keep: impl Fn(&str) -> bool,
) -> Vec<(&'static str, Mesh, &'static str, PathBuf)> {
    let mut list = Vec::new();
    for (name, mesh) in meshes::cases() {
        let mut vs = variants();
        if mesh.plane.is_some() {
            vs.extend(variants_3d());
        }
        for v in vs {
            if keep(v.suffix) {
                let files = write_variant(&mesh, dir, name, &v);
                let main = files.last().expect("a writer returns its files").clone();
                list.push((name, mesh.clone(), v.suffix, main));
            }
        }
    }
    list
}

/// Runs a reference script on many files at once; returns each file's report.
pub fn run_reference_many(script: &str, files: &[&Path]) -> Vec<serde_json::Value> {
    let all = run_reference(script, files);
    files
        .iter()
        .map(|f| {
            all.get(f.to_str().expect("UTF-8 temp path"))
                .unwrap_or_else(|| panic!("{script} reported nothing for {}", f.display()))
                .clone()
        })
        .collect()
}

/// Physical tags of an entity of the mesh, sorted.
pub fn physicals(mesh: &Mesh, dim: u8, tag: u32) -> Vec<u32> {
    let mut v = match dim {
        0 => mesh
            .points
            .iter()
            .find(|p| p.tag == tag)
            .map(|p| p.physicals.clone()),
        1 => mesh
            .curves
            .iter()
            .find(|c| c.tag == tag)
            .map(|c| c.physicals.clone()),
        _ => mesh
            .surfaces
            .iter()
            .find(|s| s.tag == tag)
            .map(|s| s.physicals.clone()),
    }
    .unwrap_or_default();
    v.sort_unstable();
    v.dedup();
    v
}

/// Output coordinates of node `i` for a variant (3D when its suffix says so).
pub fn xyz(mesh: &Mesh, suffix: &str, i: usize) -> [f64; 3] {
    let p = mesh.nodes[i];
    match (suffix.contains(".3d."), mesh.plane) {
        (true, Some(pl)) => pl.to_3d(p),
        _ => [p[0], p[1], 0.0],
    }
}
