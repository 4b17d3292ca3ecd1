//! Damaged and hostile DXF/DWG input: truncated and byte-flipped copies of corpus files
//! (deterministic seed), random bytes behind a DWG version, a HATCH declaring 10⁹ edges,
//! block bombs and self-referencing blocks. Every case gives an error naming the file or a
//! valid drawing; none panics, and none allocates much: this test binary's allocator refuses
//! any single request over 1 GiB (which aborts the run) and the peak of live memory is
//! checked after each case.

mod dxf_support;

use dxf_support::*;
use qdconvert_importers::{Drawing, ImportError, ImportOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts live bytes and refuses huge single allocations.
struct Capped;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
const MAX_REQUEST: usize = 1 << 30;
const MAX_PEAK: usize = 1 << 30;

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_REQUEST {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static GLOBAL: Capped = Capped;

/// A small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("dxf_robustness");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Writes `bytes` to a scratch file and reads it; checks the outcome is a clean error or a
/// valid drawing, and that the read stayed within the memory budget.
fn check(name: &str, bytes: &[u8]) -> Result<Drawing, ImportError> {
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
    let r = read(&path);
    let peak = PEAK.load(Ordering::Relaxed);
    assert!(peak < MAX_PEAK, "{name}: peak memory {peak} bytes");
    match &r {
        Ok(d) => {
            assert!(
                !(d.curves.is_empty() && d.points.is_empty() && d.regions.is_empty()),
                "{name}: empty Ok"
            );
            for e in &d.curves {
                e.curve
                    .validate()
                    .unwrap_or_else(|err| panic!("{name}: {}: {err}", e.meta.label()));
            }
            for r in &d.regions {
                assert!(r.loops.iter().flatten().all(|&i| i < d.curves.len()));
            }
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(name),
                "{name}: error does not name the file: {msg}"
            );
        }
    }
    r
}

const SAMPLES: &[(&str, &str)] = &[
    ("dxf", "spotistation_edge-cuts.dxf"),
    ("dxf", "ezdxf_hatches_2.dxf"),
    ("dxf", "qcad_entities.dxf"),
    ("dxf", "ezdxf_bin_dxf_r12.dxf"),
    ("dxf", "cq_rational_spline.dxf"),
    ("dwg", "libredwg_sample_2018.dwg"),
    ("dwg", "libredwg_sample_2000.dwg"),
    ("dwg", "libredwg_r11_entities-2d.dwg"),
    ("dwg", "libredwg_2007_Polyline.dwg"),
    ("dwg", "libredwg_r14_v.dwg"),
];

#[test]
fn truncated_copies() {
    let mut rng = Rng(0x5eed_0001);
    let (mut ok, mut refused) = (0, 0);
    for (sub, name) in SAMPLES {
        let data = std::fs::read(corpus(sub).join(name)).unwrap();
        let mut cuts: Vec<usize> = [0, 1, 6, 22, 100]
            .into_iter()
            .chain([1, 10, 33, 50, 77, 90, 99].map(|p| data.len() * p / 100))
            .collect();
        cuts.extend((0..6).map(|_| rng.below(data.len())));
        for cut in cuts {
            let n = format!("trunc_{cut}_{name}");
            match check(&n, &data[..cut.min(data.len())]) {
                Ok(_) => ok += 1,
                Err(_) => refused += 1,
            }
        }
    }
    println!("truncated copies: {ok} read (partial drawings), {refused} refused");
    assert!(refused > 0);
}

#[test]
fn byte_flipped_copies() {
    let mut rng = Rng(0x5eed_0002);
    let (mut ok, mut refused) = (0, 0);
    for (sub, name) in SAMPLES {
        let data = std::fs::read(corpus(sub).join(name)).unwrap();
        for round in 0..24 {
            let mut d = data.clone();
            let flips = [1, 4, 16, 64, 256, 2048][round % 6];
            for _ in 0..flips {
                let i = rng.below(d.len());
                d[i] ^= 1 << rng.below(8);
            }
            let n = format!("flip_{round}_{name}");
            match check(&n, &d) {
                Ok(_) => ok += 1,
                Err(_) => refused += 1,
            }
        }
    }
    println!("byte-flipped copies: {ok} read, {refused} refused");
}

#[test]
fn random_bytes_behind_a_dwg_version_are_an_error() {
    let mut rng = Rng(0x5eed_0003);
    for version in [
        "AC1015", "AC1018", "AC1021", "AC1024", "AC1032", "AC1009", "AC1014",
    ] {
        for len in [10, 200, 4096, 65536] {
            let mut d = version.as_bytes().to_vec();
            d.extend((0..len).map(|_| rng.next() as u8));
            let n = format!("random_{version}_{len}.dwg");
            let r = check(&n, &d);
            assert!(r.is_err(), "{n}: random bytes read as a drawing");
        }
    }
    // Not a DWG at all.
    assert!(check("not_a_drawing.dwg", b"hello world, this is text").is_err());
    assert!(check("empty.dwg", b"").is_err());
    assert!(check("empty.dxf", b"").is_err());
    let noise: Vec<u8> = (0..5000).map(|_| rng.next() as u8).collect();
    let e = check("binary_noise.dxf", &noise).unwrap_err();
    assert!(e.to_string().contains("binary_noise.dxf"));
}

fn ascii(pairs: &[(i32, &str)]) -> Vec<u8> {
    pairs
        .iter()
        .flat_map(|(c, v)| format!("{c:>3}\n{v}\n").into_bytes())
        .collect()
}

#[test]
fn hatch_declaring_a_billion_edges_is_refused_cheaply() {
    let head = [
        (0, "SECTION"),
        (2, "ENTITIES"),
        (0, "HATCH"),
        (5, "1F"),
        (100, "AcDbHatch"),
        (91, "1"),
    ];
    // A polyline path declaring 10^9 vertices (the parser would reserve 24 GB).
    let mut p = head.to_vec();
    p.extend([
        (92, "2"),
        (72, "0"),
        (73, "1"),
        (93, "1000000000"),
        (0, "ENDSEC"),
        (0, "EOF"),
    ]);
    let data = ascii(&p);
    assert!(data.len() < 200, "{} bytes", data.len());
    let e = check("hatch_1e9_vertices.dxf", &data)
        .unwrap_err()
        .to_string();
    assert!(e.contains("HATCH #1F") && e.contains("1000000000"), "{e}");
    // An edge path declaring 10^9 edges, spline edges declaring 10^9 knots or points, seeds.
    let cases: [(&str, Vec<(i32, &str)>); 5] = [
        (
            "hatch_1e9_edges.dxf",
            vec![
                (92, "1"),
                (93, "1000000000"),
                (72, "1"),
                (10, "0"),
                (20, "0"),
                (11, "1"),
                (21, "0"),
            ],
        ),
        (
            "hatch_1e9_knots.dxf",
            vec![
                (92, "1"),
                (93, "1"),
                (72, "4"),
                (94, "3"),
                (73, "0"),
                (74, "0"),
                (95, "1000000000"),
            ],
        ),
        (
            "hatch_1e9_ctrl.dxf",
            vec![
                (92, "1"),
                (93, "1"),
                (72, "4"),
                (94, "3"),
                (73, "0"),
                (74, "0"),
                (95, "8"),
                (96, "1000000000"),
            ],
        ),
        (
            "hatch_1e9_seeds.dxf",
            vec![(92, "1"), (93, "0"), (98, "1000000000")],
        ),
        (
            "hatch_negative.dxf",
            vec![(92, "2"), (72, "0"), (73, "1"), (93, "-7")],
        ),
    ];
    for (n, tail) in cases {
        let mut p = head.to_vec();
        p.extend(tail);
        p.extend([(0, "ENDSEC"), (0, "EOF")]);
        let e = check(n, &ascii(&p)).unwrap_err().to_string();
        assert!(
            e.contains("HATCH #1F") && e.contains("declares a count"),
            "{n}: {e}"
        );
    }
    // The same in binary DXF.
    let mut b = b"AutoCAD Binary DXF\r\n\x1a\x00".to_vec();
    let mut put = |code: i16, v: &[u8]| {
        b.extend_from_slice(&code.to_le_bytes());
        b.extend_from_slice(v);
    };
    put(0, b"SECTION\0");
    put(2, b"ENTITIES\0");
    put(0, b"HATCH\0");
    put(5, b"1F\0");
    put(91, &1i32.to_le_bytes());
    put(92, &2i32.to_le_bytes());
    put(72, &0i16.to_le_bytes());
    put(73, &1i16.to_le_bytes());
    put(93, &1_000_000_000i32.to_le_bytes());
    put(0, b"ENDSEC\0");
    put(0, b"EOF\0");
    let e = check("hatch_1e9_binary.dxf", &b).unwrap_err().to_string();
    assert!(e.contains("HATCH #1F"), "{e}");
}

/// An R12 drawing with one block `B` holding `member`, then `insert` and a LINE in the
/// model space.
fn with_block(member: &[(i32, &str)], insert: &[(i32, &str)]) -> Vec<u8> {
    let mut p = vec![
        (0, "SECTION"),
        (2, "HEADER"),
        (9, "$ACADVER"),
        (1, "AC1009"),
        (0, "ENDSEC"),
        (0, "SECTION"),
        (2, "BLOCKS"),
        (0, "BLOCK"),
        (8, "0"),
        (2, "B"),
        (70, "0"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
        (3, "B"),
    ];
    p.extend_from_slice(member);
    p.extend([
        (0, "ENDBLK"),
        (8, "0"),
        (0, "ENDSEC"),
        (0, "SECTION"),
        (2, "ENTITIES"),
    ]);
    p.extend_from_slice(insert);
    p.extend([
        (0, "LINE"),
        (8, "0"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
        (11, "1"),
        (21, "0"),
        (31, "0"),
    ]);
    p.extend([(0, "ENDSEC"), (0, "EOF")]);
    ascii(&p)
}

/// A MINSERT of block `B`, `n` x `n` copies spaced 1.
fn minsert(n: &'static str) -> [(i32, &'static str); 10] {
    [
        (0, "INSERT"),
        (8, "0"),
        (2, "B"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
        (70, n),
        (71, n),
        (44, "1"),
        (45, "1"),
    ]
}

#[test]
fn block_bombs_and_cycles() {
    let line = [
        (0, "LINE"),
        (8, "0"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
        (11, "1"),
        (21, "1"),
        (31, "0"),
    ];
    let t = std::time::Instant::now();
    let e = check("minsert_bomb.dxf", &with_block(&line, &minsert("30000")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("exceed the limit"), "{e}");
    assert!(
        t.elapsed().as_secs() < 10,
        "the bomb was expanded before being refused"
    );
    // A block that inserts itself: reported, the rest of the drawing read.
    let selfref = [
        (0, "INSERT"),
        (8, "0"),
        (2, "B"),
        (10, "1"),
        (20, "0"),
        (30, "0"),
    ];
    let insert = [
        (0, "INSERT"),
        (8, "0"),
        (2, "B"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
    ];
    let mut member = line.to_vec();
    member.extend(selfref);
    let d = check("self_insert.dxf", &with_block(&member, &insert)).unwrap();
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("contains itself")),
        "{:?}",
        d.report.warnings
    );
    assert_eq!(count_kind(&d, "LINE"), 2);
    // A small array: 3 columns x 2 rows, spaced 10 and 5, rotated by 90°.
    let array = [
        (0, "INSERT"),
        (8, "0"),
        (2, "B"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
        (50, "90"),
        (70, "3"),
        (71, "2"),
        (44, "10"),
        (45, "5"),
    ];
    let d = check("minsert_3x2.dxf", &with_block(&line, &array)).unwrap();
    assert_eq!(count_kind(&d, "LINE"), 1 + 6);
    let starts: Vec<_> = d
        .curves
        .iter()
        .filter(|e| e.meta.name.is_some())
        .map(|e| e.curve.start())
        .collect();
    // Columns along the rotated x axis (+y), rows along the rotated y axis (-x).
    for (x, y) in [
        (0.0, 0.0),
        (0.0, 10.0),
        (0.0, 20.0),
        (-5.0, 0.0),
        (-5.0, 10.0),
        (-5.0, 20.0),
    ] {
        let hit = starts
            .iter()
            .any(|p| (p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9);
        assert!(hit, "no copy at ({x}, {y}): {starts:?}");
    }
    // An INSERT of a block that does not exist.
    let missing = [
        (0, "INSERT"),
        (8, "0"),
        (2, "NOPE"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
    ];
    let d = check("missing_block.dxf", &with_block(&line, &missing)).unwrap();
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("block 'NOPE' is not defined")),
        "{:?}",
        d.report.warnings
    );
}

#[test]
fn expansion_budgets_count_output_not_records() {
    // an empty block MINSERTed 32767 x 32767 times: a billion copies of nothing
    let t = std::time::Instant::now();
    let e = check("minsert_empty.dxf", &with_block(&[], &minsert("32767")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("exceed the limit"), "{e}");
    assert!(t.elapsed().as_secs() < 5, "{:?}", t.elapsed());
    // blocks that each insert the next twice, 30 levels: 2^30 lines
    let mut p = vec![
        (0, "SECTION".to_string()),
        (2, "HEADER".into()),
        (9, "$ACADVER".into()),
        (1, "AC1009".into()),
        (0, "ENDSEC".into()),
        (0, "SECTION".into()),
        (2, "BLOCKS".into()),
    ];
    for k in 0..=30 {
        p.extend([
            (0, "BLOCK".to_string()),
            (8, "0".into()),
            (2, format!("B{k}")),
            (70, "0".into()),
            (10, "0".into()),
            (20, "0".into()),
            (30, "0".into()),
            (3, format!("B{k}")),
        ]);
        if k == 0 {
            p.extend([
                (0, "LINE".to_string()),
                (8, "0".into()),
                (10, "0".into()),
                (20, "0".into()),
                (30, "0".into()),
                (11, "1".into()),
                (21, "0".into()),
                (31, "0".into()),
            ]);
        } else {
            for x in ["0", "0.5"] {
                p.extend([
                    (0, "INSERT".to_string()),
                    (8, "0".into()),
                    (2, format!("B{}", k - 1)),
                    (10, x.into()),
                    (20, x.into()),
                    (30, "0".into()),
                ]);
            }
        }
        p.extend([(0, "ENDBLK".to_string()), (8, "0".into())]);
    }
    p.extend([
        (0, "ENDSEC".to_string()),
        (0, "SECTION".into()),
        (2, "ENTITIES".into()),
        (0, "INSERT".into()),
        (8, "0".into()),
        (2, "B30".into()),
        (10, "0".into()),
        (20, "0".into()),
        (30, "0".into()),
        (0, "ENDSEC".into()),
        (0, "EOF".into()),
    ]);
    let pairs: Vec<(i32, &str)> = p.iter().map(|(c, v)| (*c, v.as_str())).collect();
    let t = std::time::Instant::now();
    let e = check("insert_doubling.dxf", &ascii(&pairs))
        .unwrap_err()
        .to_string();
    assert!(e.contains("expands into") && e.contains("B30"), "{e}");
    assert!(t.elapsed().as_secs() < 5, "{:?}", t.elapsed());
}

#[test]
fn oversized_input_is_refused_before_reading() {
    let path = scratch("big.dxf");
    std::fs::write(&path, vec![b'0'; 4096]).unwrap();
    let opts = ImportOptions {
        max_file_size: 1000,
        ..ImportOptions::default()
    };
    let e = qdconvert_importers::dxf::read_dxf(&path, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than the limit of 1000 bytes"), "{e}");
    let dwg = path.with_extension("dwg");
    std::fs::write(&dwg, vec![b'A'; 4096]).unwrap();
    let e = qdconvert_importers::dxf::read_dwg(&dwg, &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("big.dwg") && e.contains("limit"), "{e}");
}

#[test]
fn entities_section_owned_by_an_anonymous_block_is_not_an_empty_drawing() {
    // The entities of the ENTITIES section name a block record `*U1` as their owner (as
    // some R14 writers leave them): read as model space with a warning, or refused, never
    // returned as an empty drawing.
    let p = [
        (0, "SECTION"),
        (2, "HEADER"),
        (9, "$ACADVER"),
        (1, "AC1014"),
        (0, "ENDSEC"),
        (0, "SECTION"),
        (2, "TABLES"),
        (0, "TABLE"),
        (2, "BLOCK_RECORD"),
        (5, "1"),
        (70, "1"),
        (0, "BLOCK_RECORD"),
        (5, "1F"),
        (100, "AcDbSymbolTableRecord"),
        (100, "AcDbBlockTableRecord"),
        (2, "*U1"),
        (0, "ENDTAB"),
        (0, "ENDSEC"),
        (0, "SECTION"),
        (2, "ENTITIES"),
        (0, "LINE"),
        (5, "30"),
        (330, "1F"),
        (100, "AcDbEntity"),
        (8, "0"),
        (100, "AcDbLine"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
        (11, "3"),
        (21, "4"),
        (31, "0"),
        (0, "ENDSEC"),
        (0, "EOF"),
    ];
    match check("u_model_space.dxf", &ascii(&p)) {
        Ok(d) => {
            assert_eq!(d.curves.len(), 1);
            println!("u_model_space.dxf: {:?}", d.report.warnings);
        }
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("model space came back empty"), "{m}");
        }
    }
    // A plain R12 drawing with entities only.
    let plain = [
        (0, "SECTION"),
        (2, "ENTITIES"),
        (0, "CIRCLE"),
        (8, "0"),
        (10, "1"),
        (20, "1"),
        (30, "0"),
        (40, "2"),
    ];
    let mut p = plain.to_vec();
    p.extend([(0, "ENDSEC"), (0, "EOF")]);
    let d = check("plain_r12.dxf", &ascii(&p)).unwrap();
    assert_eq!(d.curves.len(), 1);
    assert!(Path::new(&d.source).ends_with("plain_r12.dxf"));
}
