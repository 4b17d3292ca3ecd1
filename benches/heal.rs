//! Import-and-heal benchmark (a bench binary, not a timed test): a header-less ASCII DXF of
//! `n` LINE segments — separate unit squares on a grid, four segments each, with 1 % of the
//! segment endpoints pulled 0.01 away from their corner (a near miss: above the snap
//! tolerance, below the gap tolerance) — is read by the DXF importer and healed into a
//! model of one face per square. Prints times and time per `n log2 n`, which stays flat
//! when the healer is O(n log n).
//!
//!     cargo bench --bench heal -- [--sizes 10000,30000,100000]

use qdconvert::heal::{heal, HealOptions};
use qdconvert_importers::{read, ImportOptions};
use std::fmt::Write as _;
use std::time::Instant;

/// The DXF text of `n` segments (rounded down to whole squares) and the number of
/// endpoints moved.
fn drawing(n: usize) -> (String, usize, usize) {
    let squares = n / 4;
    let cols = (squares as f64).sqrt().ceil() as usize;
    let mut s = String::with_capacity(n * 80);
    s.push_str("0\nSECTION\n2\nENTITIES\n");
    let mut moved = 0;
    // a fixed linear congruential sequence: the same drawing on every run
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as f64 / (1u64 << 31) as f64
    };
    for k in 0..squares {
        let (x, y) = ((k % cols) as f64 * 1.5, (k / cols) as f64 * 1.5);
        let c = [(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)];
        for i in 0..4 {
            let (mut a, b) = (c[i], c[(i + 1) % 4]);
            if next() < 0.02 {
                // one of this segment's two endpoints: 1 % of all endpoints
                let ang = next() * std::f64::consts::TAU;
                a = (a.0 + 0.01 * ang.cos(), a.1 + 0.01 * ang.sin());
                moved += 1;
            }
            let _ = write!(
                s,
                "0\nLINE\n8\nOUTLINE\n10\n{}\n20\n{}\n11\n{}\n21\n{}\n",
                a.0, a.1, b.0, b.1
            );
        }
    }
    s.push_str("0\nENDSEC\n0\nEOF\n");
    (s, squares, moved)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sizes: Vec<usize> = args
        .iter()
        .position(|a| a == "--sizes")
        .and_then(|i| args.get(i + 1))
        .map(|s| s.split(',').map(|x| x.parse().expect("size")).collect())
        .unwrap_or(vec![10_000, 30_000, 100_000]);
    let dir = tempfile::tempdir().expect("temp dir");
    println!(
        "{:>9} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>14}",
        "segments", "moved", "faces", "closed", "import s", "heal s", "total s", "ns/(n log2 n)"
    );
    for n in sizes {
        let (text, squares, moved) = drawing(n);
        let path = dir.path().join(format!("grid{n}.dxf"));
        std::fs::write(&path, text).expect("write DXF");
        let t0 = Instant::now();
        let d = read(&path, &ImportOptions::default()).expect("import");
        let t1 = Instant::now();
        let h = heal(&d, &HealOptions::default()).expect("heal");
        let t2 = Instant::now();
        let c = &h.report.counts;
        assert_eq!(c.faces, squares, "one face per square");
        let segs = d.curves.len() as f64;
        let total = (t2 - t0).as_secs_f64();
        println!(
            "{:>9} {:>7} {:>8} {:>8} {:>8.3} {:>8.3} {:>8.3} {:>14.1}",
            d.curves.len(),
            moved,
            c.faces,
            c.closures + c.snaps,
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            total,
            total * 1e9 / (segs * segs.log2())
        );
    }
}
