//! Engine benchmark (a bench binary, not a timed test): meshes the thesis's disk in a box
//! at uniform levels and a 21×21 plate with a 20×20 grid of round holes (r = 0.3), and
//! prints triangles per second, quality and phase times.
//!
//!     cargo bench --bench engine -- [--cases disk5,disk9,holes7] [--threads N] [--poly DIR]
//!
//! `--poly DIR` also writes each case's boundary chords as a Triangle `.poly` file and a
//! JSON line with our figures, for `benches/peers.py` (Triangle and Gmsh side by side).
//! `--memory CASE` runs one case and prints its peak resident memory (run it in a fresh
//! process per case).

use qdconvert::model::{Mcp, Model, ModelBuilder};
use qdconvert::{mesh_model, MeshOptions};
use qdconvert_geom::P2;
use std::io::Write;
use std::time::Instant;

fn disk_in_box() -> Model {
    let mut b = ModelBuilder::new();
    let (outer, _) = b.polygon(&[
        P2::new(0., 0.),
        P2::new(1., 0.),
        P2::new(1., 1.),
        P2::new(0., 1.),
    ]);
    let disk = b.circle(P2::new(0.5, 0.5), 0.3);
    b.face(outer, vec![disk.clone()]);
    b.face(disk, vec![]);
    b.build().unwrap()
}

fn holes_plate() -> Model {
    let mut b = ModelBuilder::new();
    let (outer, _) = b.polygon(&[
        P2::new(0., 0.),
        P2::new(21., 0.),
        P2::new(21., 21.),
        P2::new(0., 21.),
    ]);
    let mut holes = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            holes.push(b.circle(P2::new(1.0 + i as f64 + 0.5, 1.0 + j as f64 + 0.5), 0.3));
        }
    }
    b.face(outer, holes);
    b.build().unwrap()
}

fn case(name: &str) -> Option<(Model, MeshOptions)> {
    let (kind, level) = name.split_at(name.find(|c: char| c.is_ascii_digit())?);
    let level: u8 = level.parse().ok()?;
    let model = match kind {
        "disk" => disk_in_box(),
        "holes" => holes_plate(),
        _ => return None,
    };
    let mut o = MeshOptions::default();
    o.partition.default_face_mcp = Some(Mcp::Depth(level));
    Some((model, o))
}

fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(|l| l.split_whitespace().nth(1).unwrap_or("0").to_string())
        })
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn write_poly(dir: &str, name: &str, mesh: &qdconvert_exporters::Mesh) -> std::io::Result<()> {
    // vertices of the line elements, segments, and one hole point per removed region is
    // not needed: every region of these models is meshed.
    let mut used: Vec<u32> = mesh.lines.iter().flat_map(|l| [l[0], l[1]]).collect();
    used.sort_unstable();
    used.dedup();
    let idx = |n: u32| used.binary_search(&n).unwrap() + 1;
    let mut f = std::io::BufWriter::new(std::fs::File::create(format!("{dir}/{name}.poly"))?);
    writeln!(f, "{} 2 0 0", used.len())?;
    for (i, &n) in used.iter().enumerate() {
        let p = mesh.nodes[n as usize];
        writeln!(f, "{} {:.17} {:.17}", i + 1, p[0], p[1])?;
    }
    writeln!(f, "{} 0", mesh.lines.len())?;
    for (i, l) in mesh.lines.iter().enumerate() {
        writeln!(f, "{} {} {}", i + 1, idx(l[0]), idx(l[1]))?;
    }
    writeln!(f, "0")?;
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    if let Some(name) = get("--memory") {
        let (m, o) = case(&name).expect("unknown case");
        let before = peak_rss_kib();
        let r = mesh_model(&m, &o).unwrap();
        let peak = peak_rss_kib();
        println!(
            "{{\"case\":\"{name}\",\"triangles\":{},\"peak_kib\":{peak},\"baseline_kib\":{before},\"bytes_per_triangle\":{:.1}}}",
            r.mesh.triangles.len(),
            (peak - before) as f64 * 1024.0 / r.mesh.triangles.len() as f64
        );
        return;
    }
    let cases = get("--cases").unwrap_or_else(|| {
        "disk5,disk6,disk7,disk8,disk9,disk10,disk11,holes5,holes6,holes7,holes8,holes9".into()
    });
    let threads: Vec<usize> = get("--threads")
        .map(|t| t.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![1, 2]);
    let poly = get("--poly");
    println!(
        "{:<8} {:>7} {:>10} {:>8} {:>8} {:>8} {:>8} {:>12} {:>7} {:>7} {:>8} {:>8} {:>8}",
        "case",
        "threads",
        "triangles",
        "part s",
        "tri s",
        "class s",
        "total s",
        "tri/s",
        "Q min",
        "Q mean",
        "repair s",
        "clean s",
        "stats s"
    );
    for name in cases.split(',') {
        let Some((m, o)) = case(name) else {
            eprintln!("unknown case {name}");
            continue;
        };
        for &t in &threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            let t0 = Instant::now();
            let r = pool.install(|| mesh_model(&m, &o)).unwrap();
            let total = t0.elapsed().as_secs_f64();
            let s = &r.stats;
            println!(
                "{:<8} {:>7} {:>10} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>12.0} {:>7.4} {:>7.4} {:>8.3} {:>8.3} {:>8.3}",
                name,
                t,
                s.triangles,
                s.timings.partition,
                s.timings.triangulate,
                s.timings.classify,
                total,
                s.triangles as f64 / total,
                s.quality.q_min,
                s.quality.q_mean,
                s.timings.repair,
                s.timings.cleanup,
                s.timings.statistics
            );
            if let Some(dir) = &poly {
                if t == threads[0] {
                    write_poly(dir, name, &r.mesh).unwrap();
                    let area: f64 = r
                        .mesh
                        .triangles
                        .iter()
                        .map(|tr| {
                            let [a, b, c] = tr.map(|v| r.mesh.nodes[v as usize]);
                            0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
                        })
                        .sum();
                    let mut f = std::fs::OpenOptions::new()
                        .create(true)
                        .append(true)
                        .open(format!("{dir}/ours.jsonl"))
                        .unwrap();
                    writeln!(
                        f,
                        "{{\"case\":\"{name}\",\"threads\":{t},\"triangles\":{},\"seconds\":{total},\"q_min\":{},\"q_mean\":{},\"area\":{area}}}",
                        s.triangles, s.quality.q_min, s.quality.q_mean
                    )
                    .unwrap();
                }
            }
        }
    }
}
