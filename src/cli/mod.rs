//! Command-line front end: parse, validate, orchestrate, print.

mod args;
mod inspect;

use anyhow::{Context, Result};
use args::{
    Cli, Command, ConvertArgs, CoordsArg, MergeModeArg, ModelArgs, MshVersionArg, RegionsArg,
    StrokesArg, UnitArg, WriteArgs,
};
use clap::{CommandFactory, Parser};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use qdconvert::engine::MeshOptions;
use qdconvert::heal::{HealOptions, RegionMode};
use qdconvert::model::Mcp;
use qdconvert::pipeline::{self, ConvertOptions, OutputUnits, Sizing, Unit};
use qdconvert::quadtree::{MergeMode, MergeOptions};
use qdconvert_exporters::{
    Coordinates, Durability, Encoding, GltfBuffer, MshVersion, WriteOptions,
};
use qdconvert_importers::{ImportOptions, PlaneChoice, StrokeMode};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

/// Runs the hidden worker mode used to isolate the Open CASCADE import in a child process;
/// `None` when the arguments do not ask for it.
pub fn worker(args: &[std::ffi::OsString]) -> Option<ExitCode> {
    if args.get(1).and_then(|a| a.to_str()) != Some(OCCT_WORKER) {
        return None;
    }
    #[cfg(feature = "occt")]
    {
        let rest: Vec<String> = args[2..]
            .iter()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        let code = qdconvert_importers::occt::worker_main(&rest);
        Some(ExitCode::from(code.clamp(0, 255) as u8))
    }
    #[cfg(not(feature = "occt"))]
    {
        eprintln!("qdconvert: this build has no STEP/IGES support (feature `occt`)");
        Some(ExitCode::from(1))
    }
}

/// First argument of the Open CASCADE worker mode.
pub const OCCT_WORKER: &str = "__occt-worker";

/// Parses and runs; returns the exit code.
pub fn run(args: Vec<std::ffi::OsString>) -> ExitCode {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Some(Command::Completions { shell }) => {
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "qdconvert",
                &mut std::io::stdout(),
            );
            Ok(true)
        }
        Some(Command::Man { dir }) => write_man(&dir).map(|_| true),
        Some(Command::Inspect(a)) => inspect::run(&a).map(|_| true),
        None => convert_all(&cli.convert),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            let usage = e.downcast_ref::<UsageError>().is_some();
            eprintln!("qdconvert: {}", chain(&e));
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}

/// An error and its causes, each cause once: a cause whose text the message already holds
/// is not repeated.
pub(crate) fn chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if !out.contains(&s) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&s);
        }
    }
    out
}

/// An error in how the command was called (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct UsageError(String);

fn usage(msg: impl Into<String>) -> anyhow::Error {
    UsageError(msg.into()).into()
}

fn write_man(dir: &Path) -> Result<()> {
    let man = clap_mangen::Man::new(Cli::command());
    let mut buf = Vec::new();
    man.render(&mut buf)?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("qdconvert.1");
    std::fs::write(&path, buf).with_context(|| format!("writing {}", path.display()))?;
    println!("{}", path.display());
    Ok(())
}

/// The validated options of a run, from the model arguments.
pub(crate) fn options(m: &ModelArgs, w: Option<&WriteArgs>) -> Result<ConvertOptions> {
    let mut mesh = MeshOptions::default();
    let p = &mut mesh.partition;
    if let Some(d) = m.max_depth {
        if d > 29 {
            return Err(usage(format!("--max-depth {d}: at most 29")));
        }
        p.max_depth = d;
    }
    if let Some(t) = m.occt_timeout {
        if !(t > 0.0 && t.is_finite() && t < 1e9) {
            return Err(usage(format!(
                "--occt-timeout {t}: not a positive number of seconds"
            )));
        }
    }
    if m.occt_memory == Some(0) {
        return Err(usage("--occt-memory 0: at least 1 MiB"));
    }
    if m.max_elements == Some(0) {
        return Err(usage("--max-elements 0: at least 1"));
    }
    mesh.max_elements = m.max_elements;
    let p = &mut mesh.partition;
    if let Some(s) = m.mcp_size {
        if !(s > 0.0 && s.is_finite()) {
            return Err(usage(format!("--mcp-size {s}: not a positive length")));
        }
        p.default_face_mcp = Some(Mcp::Length(s));
    }
    if let Some(d) = m.mcp.or(m.fmcp) {
        p.default_face_mcp = Some(Mcp::Depth(d));
    }
    p.default_edge_mcp = m.emcp.map(Mcp::Depth);
    p.default_vertex_mcp = m.vmcp.map(Mcp::Depth);
    if let Some(margin) = m.exterior {
        if !(margin >= 0.0 && margin.is_finite()) {
            return Err(usage(format!(
                "--exterior {margin}: the margin must be a non-negative fraction"
            )));
        }
        mesh.exterior = true;
        p.margin = margin;
        p.exterior_mcp = m.exterior_mcp.map(Mcp::Depth);
    }
    if m.partitions == 0 {
        return Err(usage("--partitions 0: at least 1"));
    }
    mesh.partitions = m.partitions;
    if let Some(t) = m.merge {
        if !(0.0..0.5).contains(&t) {
            return Err(usage(format!(
                "--merge {t}: the merge tolerance must lie in [0, 0.5)"
            )));
        }
        p.merge.tolerance = t;
    }
    p.merge.mode = match m.merge_mode {
        MergeModeArg::Warp => MergeMode::Warp,
        MergeModeArg::Snap => MergeMode::Snap,
    };
    if m.no_merge {
        p.merge = MergeOptions::off();
    }
    if let Some(g) = m.grading {
        qdconvert::quadtree::grading::validate(g).map_err(|e| usage(format!("--grading: {e}")))?;
        p.grading = Some(g);
    }
    if let Some(q) = m.cleanup {
        if !(q > 0.0 && q < 1.0) {
            return Err(usage(format!(
                "--cleanup {q}: the quality cut-off must lie in (0, 1)"
            )));
        }
        mesh.cleanup = Some(q);
    }
    mesh.check = m.check;
    mesh.second_order = m.order == 2;
    if let Some(a) = m.min_angle {
        mesh.refine.min_angle = a;
        if a == 0.0 {
            // no angle bound and no repair toward one (an area bound still refines)
            mesh.refine.repair = false;
        }
        mesh.refine
            .validate()
            .map_err(|e| usage(format!("--min-angle {a}: {e}")))?;
    }
    if m.refine && m.min_angle.is_none() {
        mesh.refine.min_angle = REFINE_MIN_ANGLE;
    }
    mesh.refine.max_area = m.max_area;
    mesh.refine.rel_area = m.rel_area;
    mesh.refine
        .validate()
        .map_err(|e| usage(format!("--max-area/--rel-area: {e}")))?;
    if m.no_repair {
        mesh.refine.repair = false;
    }
    let attrs = match &m.attrs {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            Some(
                qdconvert::attrs::AttrsFile::parse(&text, &path.display().to_string())
                    .map_err(|e| usage(e.to_string()))?,
            )
        }
        None => None,
    };
    let any_size = m.mcp.is_some()
        || m.mcp_size.is_some()
        || m.fmcp.is_some()
        || m.emcp.is_some()
        || m.vmcp.is_some()
        || attrs.as_ref().is_some_and(|a| {
            a.entity
                .iter()
                .any(|r| r.mcp.is_some() || r.mcp_size.is_some())
        });
    let sizing = if any_size {
        Sizing::Explicit
    } else {
        Sizing::Auto
    };
    let mut import = ImportOptions {
        strokes: match m.strokes {
            StrokesArg::Outline => StrokeMode::Outline,
            StrokesArg::Centerline => StrokeMode::Centerline,
            StrokesArg::Ignore => StrokeMode::Ignore,
        },
        dpi: if m.dpi > 0.0 && m.dpi.is_finite() {
            m.dpi
        } else {
            return Err(usage(format!("--dpi {}: not a positive number", m.dpi)));
        },
        plane: parse_plane(&m.plane)?,
        faces: m.faces.clone(),
        heal_tol: m.heal_tol,
        ..ImportOptions::default()
    };
    if let Some(t) = m.heal_tol {
        if !(t >= 0.0 && t.is_finite()) {
            return Err(usage(format!("--heal-tol {t}: not a non-negative length")));
        }
    }
    let mut heal = HealOptions::default();
    for l in &m.limits {
        let (name, value) = l
            .split_once('=')
            .ok_or_else(|| usage(format!("--limit {l}: expected NAME=N")))?;
        let n: usize = value
            .trim()
            .replace('_', "")
            .parse()
            .ok()
            .filter(|&n: &usize| n > 0)
            .ok_or_else(|| {
                usage(format!(
                    "--limit {l}: {value} is not a positive whole number"
                ))
            })?;
        match name.trim() {
            "insert-entities" => import.limits.insert_entities = n,
            "curves" => import.limits.curves = n,
            "svg-entity-bytes" => import.limits.svg_entity_bytes = n,
            "dashes" => import.limits.dashes = n,
            "file-bytes" => import.max_file_size = n as u64,
            "crossings" => heal.max_crossings = n,
            "pair-tests" => heal.max_pair_tests = n,
            other => {
                return Err(usage(format!(
                    "--limit {l}: no budget named '{other}' (insert-entities, curves, svg-entity-bytes, dashes, file-bytes, crossings, pair-tests)"
                )))
            }
        }
    }
    let heal = HealOptions {
        tolerance: m.heal_tol,
        region_mode: match m.regions {
            RegionsArg::Evenodd => RegionMode::EvenOdd,
            RegionsArg::All => RegionMode::All,
        },
        hole_layers: m.hole_layers.clone(),
        remove_layers: m.remove_layers.clone(),
        ignore_layers: m.ignore_layers.clone(),
        join_chains: !m.keep_vertices,
        ..heal
    };
    let mut write = WriteOptions::default();
    let mut units = OutputUnits::AsDrawn;
    if let Some(w) = w {
        if let Some(f) = w.scale {
            units = OutputUnits::Scale(f);
        }
        if let Some(u) = w.unit {
            units = OutputUnits::Unit(match u {
                UnitArg::Um => Unit::Um,
                UnitArg::Mm => Unit::Mm,
                UnitArg::Cm => Unit::Cm,
                UnitArg::M => Unit::M,
                UnitArg::In => Unit::In,
            });
        }
        write.encoding = if w.binary {
            Some(Encoding::Binary)
        } else if w.ascii {
            Some(Encoding::Ascii)
        } else {
            None
        };
        write.msh_version = match w.msh_version {
            MshVersionArg::V41 => MshVersion::V4_1,
            MshVersionArg::V22 => MshVersion::V2_2,
        };
        write.coordinates = match w.coords {
            CoordsArg::D2 => Coordinates::Plane2d,
            CoordsArg::D3 => Coordinates::Plane3d,
        };
        write.vtk_lines = w.vtk_lines;
        write.msh_save_all = w.save_all;
        write.gltf_buffer = if w.gltf_sidecar {
            GltfBuffer::Sidecar
        } else {
            GltfBuffer::Embedded
        };
        if w.no_sync {
            write.durability = Durability::Renamed;
        }
    }
    Ok(ConvertOptions {
        import,
        heal,
        mesh,
        write,
        sizing,
        attrs,
        units,
        close_cracks: m.close_cracks,
        occt_limits: (
            m.occt_timeout.map(std::time::Duration::from_secs_f64),
            m.occt_memory.map(|mib| mib.saturating_mul(1 << 20)),
        ),
    })
}

fn parse_plane(s: &str) -> Result<PlaneChoice> {
    let s = s.trim();
    if s.eq_ignore_ascii_case("auto") {
        return Ok(PlaneChoice::Auto);
    }
    if let Some(v) = s.strip_prefix("z=").or_else(|| s.strip_prefix("Z=")) {
        let z: f64 = v
            .parse()
            .map_err(|_| usage(format!("--plane {s}: z=VALUE needs a number")))?;
        return Ok(PlaneChoice::Z(z));
    }
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            usage(format!(
                "--plane {s}: expected auto, z=VALUE or X,Y,Z,NX,NY,NZ"
            ))
        })?;
    if v.len() != 6 || v.iter().any(|x| !x.is_finite()) || v[3..].iter().all(|x| *x == 0.0) {
        return Err(usage(format!(
            "--plane {s}: expected auto, z=VALUE or X,Y,Z,NX,NY,NZ with a non-zero normal"
        )));
    }
    Ok(PlaneChoice::Plane {
        origin: [v[0], v[1], v[2]],
        normal: [v[3], v[4], v[5]],
    })
}

/// Known input extensions (lower case).
fn is_input(p: &Path) -> bool {
    qdconvert_importers::Format::from_path(p).is_ok()
}

/// The inputs, each with the path its output takes under `--out-dir`: a file found in a
/// directory argument keeps its place below that directory (`in/a/b.dxf` → `a/b`), a file
/// argument its name.
fn collect_inputs(a: &ConvertArgs) -> Result<Vec<(PathBuf, PathBuf)>> {
    let mut out = Vec::new();
    // directories walked, by their canonical path: a link cycle is walked once
    let mut walked: std::collections::HashSet<PathBuf> = std::collections::HashSet::new();
    for i in &a.inputs {
        if i.is_dir() {
            let mut stack = vec![i.clone()];
            while let Some(d) = stack.pop() {
                if !walked.insert(std::fs::canonicalize(&d).unwrap_or_else(|_| d.clone())) {
                    continue;
                }
                let mut entries: Vec<PathBuf> = Vec::new();
                for e in std::fs::read_dir(&d)
                    .with_context(|| format!("reading directory {}", d.display()))?
                {
                    match e {
                        Ok(e) => entries.push(e.path()),
                        Err(err) => {
                            eprintln!(
                                "warning: {}: an entry could not be read: {err}",
                                d.display()
                            )
                        }
                    }
                }
                entries.sort();
                for p in entries {
                    let link = std::fs::symlink_metadata(&p)
                        .map(|m| m.file_type().is_symlink())
                        .unwrap_or(false);
                    if link && !a.follow_symlinks {
                        if p.is_dir() || is_input(&p) {
                            eprintln!(
                                "warning: {}: a symbolic link, skipped (--follow-symlinks follows it)",
                                p.display()
                            );
                        }
                        continue;
                    }
                    if p.is_dir() {
                        if a.recursive {
                            stack.push(p);
                        }
                    } else if is_input(&p) {
                        let rel = p.strip_prefix(i).unwrap_or(&p).with_extension("");
                        out.push((p, rel));
                    }
                }
            }
        } else {
            let rel = PathBuf::from(i.file_stem().unwrap_or_else(|| "out".as_ref()));
            out.push((i.clone(), rel));
        }
    }
    if out.is_empty() {
        return Err(usage("no input files found"));
    }
    out.sort();
    Ok(out)
}

struct Job {
    input: PathBuf,
    output: Option<PathBuf>,
}

fn plan(a: &ConvertArgs, inputs: Vec<(PathBuf, PathBuf)>) -> Result<Vec<Job>> {
    let several = inputs.len() > 1 || a.inputs.iter().any(|i| i.is_dir());
    if several && a.output.is_some() {
        return Err(usage(
            "-o names one output file: with several inputs use --out-dir DIR --format EXT",
        ));
    }
    if several && (a.stats.is_some() || a.report.is_some() || a.heal_report.is_some()) {
        return Err(usage("--stats, --report and --heal-report take one input"));
    }
    if a.output.is_none() && a.out_dir.is_none() && a.stats.is_none() && a.report.is_none() {
        return Err(usage(
            "no output: give -o FILE or --out-dir DIR (or --stats / --report)",
        ));
    }
    let ext = a
        .format
        .clone()
        .unwrap_or_else(|| "msh".into())
        .trim_start_matches('.')
        .to_ascii_lowercase();
    if a.out_dir.is_some() {
        qdconvert_exporters::Format::from_path(Path::new(&format!("x.{ext}")))
            .map_err(|e| usage(e.to_string()))?;
    }
    if let Some(o) = &a.output {
        qdconvert_exporters::Format::from_path(o).map_err(|e| usage(e.to_string()))?;
    }
    // inputs that differ only in their extension (a DWG and its DXF twin) keep it in the
    // output name: `part.dwg.msh`, `part.dxf.msh`
    let mut per_base: std::collections::HashMap<&Path, usize> = std::collections::HashMap::new();
    for (_, rel) in &inputs {
        *per_base.entry(rel.as_path()).or_default() += 1;
    }
    let names: Vec<PathBuf> = inputs
        .iter()
        .map(|(input, rel)| {
            let mut name = rel.as_os_str().to_owned();
            if per_base[rel.as_path()] > 1 {
                if let Some(e) = input.extension() {
                    name.push(".");
                    name.push(e);
                }
            }
            name.push(".");
            name.push(&ext);
            PathBuf::from(name)
        })
        .collect();
    let mut jobs = Vec::new();
    let mut seen_outputs = std::collections::HashSet::new();
    for ((input, _), name) in inputs.into_iter().zip(names) {
        let output = match (&a.output, &a.out_dir) {
            (Some(o), _) => Some(o.clone()),
            (None, Some(d)) => Some(d.join(name)),
            (None, None) => None,
        };
        if let Some(o) = &output {
            if !seen_outputs.insert(o.clone()) {
                return Err(usage(format!(
                    "two inputs would both be written to {}",
                    o.display()
                )));
            }
        }
        jobs.push(Job { input, output });
    }
    // Never overwrite an input or the attribute file, and never write one file twice.
    let mut inputs: Vec<PathBuf> = jobs
        .iter()
        .filter_map(|j| std::fs::canonicalize(&j.input).ok())
        .collect();
    inputs.extend(
        a.model
            .attrs
            .iter()
            .filter_map(|p| std::fs::canonicalize(p).ok()),
    );
    let mut outs: Vec<&Path> = jobs.iter().filter_map(|j| j.output.as_deref()).collect();
    outs.extend(
        [
            a.stats.as_deref(),
            a.report.as_deref(),
            a.heal_report.as_deref(),
        ]
        .into_iter()
        .flatten(),
    );
    let mut targets = std::collections::HashSet::new();
    for o in &outs {
        let abs = std::path::absolute(o).unwrap_or_else(|_| o.to_path_buf());
        if !targets.insert(abs) {
            return Err(usage(format!(
                "{} is named as two outputs of this run",
                o.display()
            )));
        }
    }
    for o in outs {
        if let Ok(c) = std::fs::canonicalize(o) {
            if inputs.contains(&c) {
                return Err(usage(format!(
                    "{} is an input (or the attribute file); refusing to overwrite it",
                    o.display()
                )));
            }
        }
    }
    Ok(jobs)
}

struct Outcome {
    input: PathBuf,
    result: Result<pipeline::Stats, String>,
    seconds: f64,
}

fn convert_all(a: &ConvertArgs) -> Result<bool> {
    if let Some(n) = a.threads {
        if n == 0 {
            return Err(usage("-j 0: at least one thread"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .ok();
    }
    let opts = options(&a.model, Some(&a.write))?;
    let inputs = collect_inputs(a)?;
    let jobs = plan(a, inputs)?;
    if let Some(d) = &a.out_dir {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let show = !a.quiet && std::io::stderr().is_terminal();
    let multi = MultiProgress::with_draw_target(if show {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let batch = jobs.len() > 1;
    let overall = if batch {
        let pb = multi.add(ProgressBar::new(jobs.len() as u64));
        pb.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} files {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Some(pb)
    } else {
        None
    };
    let printed = Mutex::new(());
    let outcomes: Vec<Outcome> = jobs
        .par_iter()
        .map(|job| {
            let t0 = Instant::now();
            let spinner = multi.add(ProgressBar::new_spinner());
            spinner.set_style(
                ProgressStyle::with_template("{spinner} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            spinner.enable_steady_tick(std::time::Duration::from_millis(120));
            // a panic on one file (a bug) fails that file, never the batch
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                convert_one(job, a, &opts, &spinner)
            }))
            .unwrap_or_else(|payload| {
                let what = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown failure".into());
                Err(anyhow::anyhow!(
                    "{}: internal error ({what}); please report this with the input file",
                    job.input.display()
                ))
            });
            spinner.finish_and_clear();
            multi.remove(&spinner);
            if let Some(o) = &overall {
                o.inc(1);
            }
            let out = Outcome {
                input: job.input.clone(),
                result: result.map_err(|e| {
                    let mut m = chain(&e);
                    if let Some(o) = job.output.as_deref().filter(|o| o.exists()) {
                        m.push_str(&format!(
                            " ({} is left from an earlier run, not written by this one)",
                            o.display()
                        ));
                    }
                    m
                }),
                seconds: t0.elapsed().as_secs_f64(),
            };
            let _g = printed.lock();
            let line = match &out.result {
                Ok(s) if !a.quiet => Some(summary_line(s)),
                Ok(_) => None,
                Err(e) => Some(format!("error: {e}")),
            };
            if let Some(l) = line {
                multi.suspend(|| eprintln!("{l}"));
            }
            out
        })
        .collect();
    if let Some(o) = overall {
        o.finish_and_clear();
    }
    let failed = outcomes.iter().filter(|o| o.result.is_err()).count();
    if batch && !a.quiet {
        eprintln!(
            "\n{:<40} {:>8} {:>10} {:>8} {:>8}  result",
            "input", "seconds", "triangles", "Q min", "Q mean"
        );
        for o in &outcomes {
            let name = o.input.display().to_string();
            match &o.result {
                Ok(s) => eprintln!(
                    "{:<40} {:>8.2} {:>10} {:>8.4} {:>8.4}  ok",
                    name, o.seconds, s.triangles, s.quality.q_min, s.quality.q_mean
                ),
                Err(_) => eprintln!(
                    "{:<40} {:>8.2} {:>10} {:>8} {:>8}  FAILED",
                    name, o.seconds, "-", "-", "-"
                ),
            }
        }
        eprintln!("{} converted, {} failed", outcomes.len() - failed, failed);
    } else if batch && failed > 0 {
        eprintln!("{failed} of {} files failed", outcomes.len());
    }
    Ok(failed == 0)
}

fn convert_one(
    job: &Job,
    a: &ConvertArgs,
    opts: &ConvertOptions,
    pb: &ProgressBar,
) -> Result<pipeline::Stats> {
    let name = job.input.display().to_string();
    pb.set_message(format!("{name}: reading"));
    let (drawing, t_import) = read_input(&job.input, opts)?;
    pb.set_message(format!("{name}: healing"));
    let prepared = pipeline::prepare(drawing, opts, t_import)?;
    // written before meshing, so that it is there to read when meshing fails
    if let Some(p) = &a.heal_report {
        let json = serde_json::to_vec_pretty(&prepared.heal_report)?;
        write_atomic(p, &json)?;
    }
    pb.set_message(format!("{name}: meshing"));
    if let Some(dir) = job.output.as_deref().and_then(Path::parent) {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    let converted = pipeline::mesh_and_write(&prepared, job.output.as_deref(), opts)?;
    let mut stats = converted.stats;
    if let Some(p) = &a.heal_report {
        stats.outputs.push(p.display().to_string());
    }
    if let Some(p) = &a.report {
        pb.set_message(format!("{name}: drawing the report"));
        let input = qdconvert::report::ReportInput {
            mesh: &converted.mesh,
            title: name.clone(),
            table: stats_table(&stats),
        };
        let files = qdconvert::report::write_report(&input, p)
            .with_context(|| format!("writing the report {}", p.display()))?;
        stats
            .outputs
            .extend(files.iter().map(|f| f.display().to_string()));
    }
    if let Some(p) = &a.stats {
        let json = serde_json::to_vec_pretty(&stats)?;
        write_atomic(p, &json)?;
    }
    Ok(stats)
}

/// Reads a file; STEP and IGES go through a child process so that a crash inside Open
/// CASCADE cannot take the command (or a batch) down.
pub(crate) fn read_input(
    path: &Path,
    opts: &ConvertOptions,
) -> Result<(qdconvert_importers::Drawing, f64)> {
    #[cfg(feature = "occt")]
    {
        use qdconvert_importers::Format;
        if matches!(Format::from_path(path), Ok(Format::Step | Format::Iges)) {
            let t0 = Instant::now();
            let exe = std::env::current_exe()
                .context("locating the qdconvert executable for the STEP/IGES worker")?;
            let mut cmd = std::process::Command::new(exe);
            cmd.arg(OCCT_WORKER);
            let (timeout, memory) = opts.occt_limits;
            let d = qdconvert_importers::occt::read_isolated_limited(
                path,
                &opts.import,
                cmd,
                timeout.unwrap_or(qdconvert_importers::occt::DEFAULT_TIMEOUT),
                memory,
            )?;
            return Ok((d, t0.elapsed().as_secs_f64()));
        }
    }
    Ok(pipeline::import(path, opts)?)
}

/// Writes a small file atomically ([`qdconvert_exporters::write_atomic`]).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    qdconvert_exporters::write_atomic(path, bytes)
        .with_context(|| format!("writing {}", path.display()))
}

/// The angle bound `--refine` sets when `--min-angle` is not given (Triangle's `-q` is 20;
/// 28 is what it reaches on almost every input and still ends).
const REFINE_MIN_ANGLE: f64 = 28.0;

/// A coordinate for a table: six decimals for an ordinary drawing, an exponent for an
/// astronomical or tiny one.
fn coord(x: f64) -> String {
    if x != 0.0 && !(1e-4..1e12).contains(&x.abs()) {
        format!("{x:.6e}")
    } else {
        format!("{x:.6}")
    }
}

fn summary_line(s: &pipeline::Stats) -> String {
    let outs = if s.outputs.is_empty() {
        String::new()
    } else {
        format!(" -> {}", s.outputs.join(", "))
    };
    let heal = s
        .heal
        .as_object()
        .map(|o| {
            let parts: Vec<String> = ["snaps", "splits", "merges", "closures", "drops"]
                .iter()
                .filter_map(|k| {
                    o.get(*k)
                        .and_then(|v| v.as_u64())
                        .filter(|n| *n > 0)
                        .map(|n| format!("{n} {k}"))
                })
                .collect();
            if parts.is_empty() {
                String::new()
            } else {
                format!("; heal: {}", parts.join(", "))
            }
        })
        .unwrap_or_default();
    format!(
        "{}{}: {} nodes, {} triangles, {} lines; Q min {:.4} mean {:.4}, min angle {:.1}°; {:.3} s; size {}{}",
        s.input, outs, s.nodes, s.triangles, s.lines, s.quality.q_min, s.quality.q_mean, s.quality.min_angle_deg, s.times.total, s.sizing, heal
    )
}

fn stats_table(s: &pipeline::Stats) -> Vec<(String, String)> {
    let mut t = vec![
        ("input".to_string(), s.input.clone()),
        ("size".to_string(), s.sizing.clone()),
        ("nodes".to_string(), s.nodes.to_string()),
        ("triangles".to_string(), s.triangles.to_string()),
        ("line elements".to_string(), s.lines.to_string()),
        (
            "quadtree leaves / depth".to_string(),
            format!("{} / {}", s.leaves, s.max_depth),
        ),
        (
            "Q min / mean".to_string(),
            format!("{:.4} / {:.4}", s.quality.q_min, s.quality.q_mean),
        ),
        (
            "min angle".to_string(),
            format!("{:.2}°", s.quality.min_angle_deg),
        ),
    ];
    let c = &s.certificate;
    if c.leaves > 0 {
        t.push((
            "certificate".to_string(),
            format!(
                "{} of {} leaves certified (Condition 2.1.1, m_t {:.2}, q_t {:.4}); Q min {:.4} in them, {:.4} in the others",
                c.certified, c.leaves, c.m_t, c.q_t, c.q_min_certified, c.q_min_other
            ),
        ));
    }
    if !c.worst.is_empty() {
        let places: Vec<String> = c
            .worst
            .iter()
            .take(3)
            .map(|w| {
                format!(
                    "({}, {}) Q {:.4}: {}",
                    coord(w.x),
                    coord(w.y),
                    w.q_min,
                    w.why
                )
            })
            .collect();
        t.push(("weakest places".to_string(), places.join("; ")));
    }
    t.push((
        "merging / refinement".to_string(),
        format!(
            "{} merged, {} refused, {} short pieces collapsed, {} vertices onto sides; {} Steiner points in {} leaves, {} side and {} chord splits, {} rounds{}",
            s.merge.merged,
            s.merge.refused,
            s.merge.collapsed,
            s.merge.onto_sides,
            s.refine.steiner,
            s.refine.leaves,
            s.refine.side_splits,
            s.refine.chord_splits,
            s.refine.rounds,
            if s.refine.rolled_back { ", rolled back" } else { "" }
        ),
    ));
    if s.refine.max_area.is_some() || s.refine.rel_area.is_some() {
        let mut bound = Vec::new();
        if let Some(a) = s.refine.max_area {
            bound.push(format!("area at most {a}"));
        }
        if let Some(r) = s.refine.rel_area {
            bound.push(format!("at most {r} of the cell"));
        }
        t.push((
            "area bound".to_string(),
            format!(
                "{}; {} triangles left above it",
                bound.join(", "),
                s.refine.left_above_area
            ),
        ));
    }
    let r = &s.repair;
    t.push((
        "local repair".to_string(),
        format!(
            "{} → {} triangles below {}°: {} patches remeshed ({} triangles for {}), {} Steiner points, {} curve splits, {} curve nodes dropped, {} refused, {} at input angles",
            r.below_before,
            r.below_after,
            r.min_angle,
            r.patches,
            r.made,
            r.removed,
            r.steiner,
            r.curve_splits,
            r.dropped_curve_nodes,
            r.refused,
            r.input_angle
        ),
    ));
    if !r.worst_left.is_empty() {
        let places: Vec<String> = r
            .worst_left
            .iter()
            .take(3)
            .map(|w| format!("({:.6}, {:.6}) {:.2}°", w[0], w[1], w[2]))
            .collect();
        t.push(("smallest angles left".to_string(), places.join("; ")));
    }
    t.push((
        "geometric error".to_string(),
        format!(
            "area {:.3e} of the meshed area, Hausdorff {:.3e}",
            s.geometric_error.relative_area, s.geometric_error.hausdorff
        ),
    ));
    for sf in &s.surfaces {
        t.push((
            format!("surface {} ({})", sf.tag, sf.physical.join(", ")),
            format!("{} triangles, area {:.6}", sf.triangles, sf.area),
        ));
    }
    let tm = &s.times;
    t.push((
        "times (s)".to_string(),
        format!(
            "import {:.3}, heal {:.3}, partition {:.3}, merge {:.3}, triangulate {:.3}, classify {:.3}, repair {:.3}, clean-up and checks {:.3}, statistics {:.3}, write {:.3}, sync {:.3}",
            tm.import, tm.heal, tm.partition, tm.merge, tm.triangulate, tm.classify, tm.repair, tm.cleanup, tm.statistics, tm.write, tm.sync
        ),
    ));
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_argument() {
        assert_eq!(parse_plane("auto").unwrap(), PlaneChoice::Auto);
        assert_eq!(parse_plane("z=1.5").unwrap(), PlaneChoice::Z(1.5));
        assert!(matches!(
            parse_plane("0,0,1,0,0,1").unwrap(),
            PlaneChoice::Plane { .. }
        ));
        assert!(parse_plane("0,0,1,0,0,0").is_err());
        assert!(parse_plane("x=3").is_err());
    }

    #[test]
    fn definitions_are_consistent() {
        Cli::command().debug_assert();
    }
}
