//! Board benchmark (a bench binary, not a timed test): generated printed-circuit boards
//! (`tests/common/board.rs`: traces as KiCad writes them to SVG, one stroked path per track
//! segment with round caps, pads and vias as circles, a pour with antipads, an outline of
//! stroked segments) are read, healed and meshed at automatic sizes in this process, phase
//! by phase. Prints the times, the healed face count against the copper regions the
//! generator drew, time per `n log2 n` over traces (flat when the pipeline is O(n log n)),
//! the triangle count and the peak resident memory per trace.
//!
//!     cargo bench --no-default-features --bench boards -- [--traces 500,5000] [--no-mesh]
//!
//! `--write DIR` also leaves each board's SVG and DXF in DIR (for Gmsh or other tools).

#[path = "../tests/common/board.rs"]
mod board;

use qdconvert::pipeline::{mesh_and_write, peak_memory, prepare, ConvertOptions, Sizing};
use qdconvert_importers::{read, ImportOptions};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let sizes: Vec<usize> = value("--traces")
        .map(|s| {
            s.split(',')
                .map(|x| x.parse().expect("trace count"))
                .collect()
        })
        .unwrap_or(vec![500, 5_000]);
    let mesh = !args.iter().any(|a| a == "--no-mesh");
    let keep = value("--write").map(std::path::PathBuf::from);
    let dir = tempfile::tempdir().expect("temp dir");
    println!(
        "{:>7} {:>8} {:>7} {:>7} {:>8} {:>8} {:>8} {:>8} {:>10} {:>12} {:>10}",
        "traces",
        "segments",
        "faces",
        "regions",
        "import s",
        "heal s",
        "mesh s",
        "total s",
        "triangles",
        "ns/(nlog2n)",
        "peak B/tr"
    );
    for n in sizes {
        let b = board::Board::generate(n, 1);
        let path = dir.path().join(format!("board{n}.svg"));
        std::fs::write(&path, b.svg()).expect("write SVG");
        if let Some(k) = &keep {
            std::fs::create_dir_all(k).expect("--write directory");
            std::fs::write(k.join(format!("board{n}.svg")), b.svg()).expect("write SVG");
            std::fs::write(k.join(format!("board{n}.dxf")), b.dxf()).expect("write DXF");
        }
        let base = peak_memory();
        // the sizes the command line chooses when none is given
        let opts = ConvertOptions {
            sizing: Sizing::Auto,
            ..ConvertOptions::default()
        };
        let t0 = Instant::now();
        let d = read(&path, &ImportOptions::default()).expect("import");
        let t1 = Instant::now();
        let p = match prepare(d, &opts, (t1 - t0).as_secs_f64()) {
            Ok(p) => p,
            Err(e) => {
                println!("{n:>7} heal failed: {e}");
                continue;
            }
        };
        let t2 = Instant::now();
        let triangles = if mesh {
            match mesh_and_write(&p, None, &opts) {
                Ok(c) => c.stats.triangles,
                Err(e) => {
                    println!("{n:>7} mesh failed: {e}");
                    continue;
                }
            }
        } else {
            0
        };
        let t3 = Instant::now();
        let total = (t3 - t0).as_secs_f64();
        let nf = n as f64;
        println!(
            "{:>7} {:>8} {:>7} {:>7} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>10} {:>12.1} {:>10}",
            n,
            b.segments(),
            p.model.faces.len(),
            b.copper_regions() + 1,
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64(),
            total,
            triangles,
            total * 1e9 / (nf * nf.log2().max(1.0)),
            peak_memory().saturating_sub(base) / n as u64
        );
    }
}
