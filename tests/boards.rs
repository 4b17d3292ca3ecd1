//! Generated printed-circuit boards (`tests/common/board.rs`) through the SVG reader and the
//! healer: the copper a board paints must come out as the regions the generator drew, one
//! face per trace with its pads and vias, the pour with a hole per antipad, a face per via
//! pad in an antipad and the outline's frame, and the healed model must be valid (no
//! user-facing error about edge numbers). A board meshed at automatic sizes must meet the
//! quality target.

mod common;

use common::board::Board;
use qdconvert::heal::{heal, Cause, HealOptions, Healed};
use qdconvert::model::{FaceId, Model, Side};
use qdconvert_importers::{read, ImportOptions};

/// Writes the board's SVG into `dir` and heals it with the default options.
fn heal_svg(b: &Board, dir: &std::path::Path, name: &str) -> Healed {
    let path = dir.join(format!("{name}.svg"));
    std::fs::write(&path, b.svg()).expect("write SVG");
    let d = read(&path, &ImportOptions::default()).expect("read the board's SVG");
    heal(&d, &HealOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Area of every face from its sides (edges with the face on one side only).
fn face_areas(m: &Model) -> Vec<f64> {
    let mut a = vec![0.0; m.faces.len()];
    for (e, s) in m.sides.iter().enumerate() {
        if s[0] == s[1] {
            continue;
        }
        let edge = &m.edges[e];
        let c = &m.curves[edge.curve.0 as usize];
        let pts = c.flatten(edge.t0, edge.t1, 1e-6);
        let w: f64 = pts.windows(2).map(|p| 0.5 * p[0].1.cross(p[1].1)).sum();
        if let Side::Face(FaceId(f)) = s[0] {
            a[f as usize] += w;
        }
        if let Side::Face(FaceId(f)) = s[1] {
            a[f as usize] -= w;
        }
    }
    a
}

/// The faces a board must heal into: its copper regions and the outline's frame.
fn check_regions(b: &Board, h: &Healed, name: &str) {
    assert!(
        h.report.warnings.is_empty(),
        "{name}: {:?}",
        h.report.warnings
    );
    let faces = h.model.faces.len();
    assert_eq!(
        faces,
        b.copper_regions() + 1,
        "{name}: {} traces, {} antipads: {faces} faces, want one per trace, the pour, one \
         per antipad's via pad and the frame",
        b.traces.len(),
        b.antipads.len()
    );
    let holes: usize = h.model.faces.iter().map(|f| f.holes.len()).sum();
    assert_eq!(
        holes,
        b.antipads.len() + 1,
        "{name}: a hole per antipad and the frame's inside"
    );
    for (f, a) in face_areas(&h.model).iter().enumerate() {
        assert!(*a > 0.0, "{name}: face {f} has no area");
    }
}

#[test]
fn small_boards_heal_into_their_copper_regions() {
    let dir = tempfile::tempdir().expect("temp dir");
    for n in 1..=12 {
        for seed in 0..4 {
            let b = Board::generate(n, seed);
            let name = format!("board n{n} seed {seed}");
            let h = heal_svg(&b, dir.path(), &format!("n{n}s{seed}"));
            check_regions(&b, &h, &name);
            // the edges inside the union (a trace's capsules overlapping, pads on the
            // trace) are dropped and reported
            assert!(
                h.report.actions.iter().any(|a| a.cause == Cause::Union),
                "{name}: no union reported"
            );
        }
    }
}

#[test]
fn boards_of_hundreds_of_traces_heal_into_their_copper_regions() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (n, seed) in [(100, 0), (200, 1), (300, 0), (400, 1)] {
        let b = Board::generate(n, seed);
        let name = format!("board n{n} seed {seed}");
        let h = heal_svg(&b, dir.path(), &format!("n{n}s{seed}"));
        check_regions(&b, &h, &name);
    }
}

/// The same boards as DXF: wide LWPOLYLINE traces, donut pads and a hatched pour heal into
/// the same copper regions (the outline's LINEs bound nothing: no frame).
#[test]
fn dxf_boards_heal_into_their_copper_regions() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (n, seed) in [(1, 0), (3, 1), (7, 2), (12, 3), (60, 0), (200, 1), (450, 1)] {
        let b = Board::generate(n, seed);
        let name = format!("DXF board n{n} seed {seed}");
        let path = dir.path().join(format!("n{n}s{seed}.dxf"));
        std::fs::write(&path, b.dxf()).expect("write DXF");
        let d = read(&path, &ImportOptions::default()).expect("read the board's DXF");
        let h = heal(&d, &HealOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            h.model.faces.len(),
            b.copper_regions(),
            "{name}: one face per trace, the pour and a via pad per antipad"
        );
        let holes: usize = h.model.faces.iter().map(|f| f.holes.len()).sum();
        assert_eq!(holes, b.antipads.len(), "{name}: a hole per antipad");
        for (f, a) in face_areas(&h.model).iter().enumerate() {
            assert!(*a > 0.0, "{name}: face {f} has no area");
        }
    }
}

/// A wide DXF polyline paints what AutoCAD draws: an L of width w with butt ends and a
/// mitered corner covers w (L1 + L2) measured along its centre line, and a donut of width
/// r on a circle of radius r/2 is the disk of radius r.
#[test]
fn a_wide_dxf_polyline_covers_its_exact_area() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("wide.dxf");
    std::fs::write(
        &path,
        "0\nSECTION\n2\nENTITIES\n\
         0\nLWPOLYLINE\n8\nCU\n90\n3\n70\n0\n43\n0.4\n10\n0\n20\n0\n10\n5\n20\n0\n10\n5\n20\n3\n\
         0\nLWPOLYLINE\n8\nCU\n90\n2\n70\n1\n43\n1\n10\n9.5\n20\n9\n42\n1\n10\n10.5\n20\n9\n42\n1\n\
         0\nENDSEC\n0\nEOF\n",
    )
    .expect("write");
    let d = read(&path, &ImportOptions::default()).expect("read");
    let h = heal(&d, &HealOptions::default()).expect("heal");
    assert_eq!(h.model.faces.len(), 2, "the L and the disk");
    let mut a = face_areas(&h.model);
    a.sort_by(f64::total_cmp);
    let pi = std::f64::consts::PI;
    let (l, disk) = (0.4 * 8.0, pi);
    // the lines exact; the disk's area measured on a flattening within 1e-6
    assert!(
        (a[0] - disk).abs() < 1e-5 * disk && (a[1] - l).abs() < 1e-9 * l,
        "{a:?}"
    );
}

/// A trace's copper area is what its stroke paints: a straight two-segment trace of width
/// w and length L with round caps covers w L + π w²/4, and its end pad (a larger disk at
/// one end) adds the disk less the half cap under it.
#[test]
fn a_straight_trace_covers_its_exact_area() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("trace.svg");
    std::fs::write(
        &path,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm" viewBox="0 0 10 10">
<g style="fill:none; stroke:#C83434; stroke-width:0.2; stroke-linecap:round; stroke-linejoin:round;">
<path d="M1,5 L3,5"/>
<path d="M3,5 L6,5"/>
</g>
<circle cx="1" cy="5" r="0.4" style="fill:#C83434; stroke:none"/>
</svg>"#,
    )
    .expect("write");
    let d = read(&path, &ImportOptions::default()).expect("read");
    let h = heal(&d, &HealOptions::default()).expect("heal");
    assert_eq!(h.model.faces.len(), 1, "one copper region");
    let (w, l, r) = (0.2f64, 5.0f64, 0.4f64);
    let pi = std::f64::consts::PI;
    // body and both caps, plus the pad less the half cap and body inside it
    let body = w * l + pi * w * w / 4.0;
    let pad_extra = pi * r * r - pi * w * w / 8.0 - pad_overlap_with_body(w, r);
    let want = body + pad_extra;
    let got = face_areas(&h.model)[0];
    assert!(
        (got - want).abs() < 1e-6 * want,
        "area {got}, want {want} (exact lines and arcs)"
    );
    // exact geometry: every edge is a line or a circular arc
    for e in &h.model.edges {
        let c = &h.model.curves[e.curve.0 as usize];
        assert!(matches!(c.kind(), "line" | "arc"), "edge on a {}", c.kind());
    }
}

/// Area of the part of a band of width `w`, centred on a line through a disk's centre and
/// running from the centre one way, inside the disk of radius `r > w/2`:
/// `∫ sqrt(r² - y²) dy` over `|y| < w/2`.
fn pad_overlap_with_body(w: f64, r: f64) -> f64 {
    let h = w / 2.0;
    h * (r * r - h * h).sqrt() + r * r * (h / r).asin()
}

/// Where healing cannot make the arrangement consistent, it says so: on a board whose
/// traces zigzag in segments shorter than their width (seed 3 of the 150-trace board), the
/// heal report names the place where the regions' winding numbers disagree (near (7.3803,
/// 10.2500)). When that spot is healed, this test needs another board that still warns.
#[test]
fn a_board_healed_with_a_stray_face_says_where() {
    let dir = tempfile::tempdir().expect("temp dir");
    let b = Board::generate_with(150, 3, true);
    let h = heal_svg(&b, dir.path(), "n150s3");
    assert!(
        h.report
            .warnings
            .iter()
            .any(|w| w.contains("winding numbers disagree")),
        "{:?}",
        h.report.warnings
    );
}

/// A board whose traces zigzag in diagonal segments exactly as long as they are wide: the
/// round caps of two such segments about one centre end up on circles 6e-5 apart after the
/// ends are snapped, and must still be cut where they cross (left uncut, the regions'
/// winding numbers disagreed there and a pad fragment came out as a face of its own).
#[test]
fn regression_board_450_seed_1() {
    let dir = tempfile::tempdir().expect("temp dir");
    let b = Board::generate_with(450, 1, true);
    let h = heal_svg(&b, dir.path(), "n450s1");
    check_regions(&b, &h, "board n450 seed 1, back-to-back jogs");
}

/// Boards whose zigzags would close a pocket of bare board inside a V between an end pad
/// and a via (n50 seed 3: a 5.6 × 16 µm pocket of 3.7e-5 mm², which the healer rightly
/// kept as a hole) leave that via out, so each trace is one region without holes.
#[test]
fn back_to_back_jog_boards_have_no_pockets() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (n, seed) in [(50, 3), (450, 2)] {
        let b = Board::generate_with(n, seed, true);
        let name = format!("board n{n} seed {seed}, back-to-back jogs");
        let h = heal_svg(&b, dir.path(), &format!("n{n}s{seed}"));
        check_regions(&b, &h, &name);
    }
}

/// The SVG of the `traces`-trace board of seed 1, written into `dir`, and the options of
/// the default command (automatic sizes).
fn board_at_auto_sizes(
    traces: usize,
    dir: &std::path::Path,
) -> (std::path::PathBuf, qdconvert::pipeline::ConvertOptions) {
    use qdconvert::pipeline::{ConvertOptions, Sizing};
    let path = dir.join("b.svg");
    std::fs::write(&path, Board::generate(traces, 1).svg()).expect("write SVG");
    let opts = ConvertOptions {
        sizing: Sizing::Auto,
        ..ConvertOptions::default()
    };
    (path, opts)
}

/// Healing and the automatic sizes run their searches in parallel (the crossing search by
/// chunks of pieces, the arrangement's vertex rings and loop terms, the validation's
/// crossing search, the gap search): a 400-trace board, which has several chunks of
/// pieces, gives the same model, sizes and heal report with one thread and with two.
#[test]
fn a_board_heals_and_sizes_the_same_for_any_thread_count() {
    use qdconvert::pipeline::prepare;
    let dir = tempfile::tempdir().expect("temp dir");
    let (path, opts) = board_at_auto_sizes(400, dir.path());
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        pool.install(|| {
            let d = read(&path, &ImportOptions::default()).expect("read the board's SVG");
            let p = prepare(d, &opts, 0.0).expect("heal the board");
            (p.model, p.heal_report)
        })
    };
    let (m1, r1) = run(1);
    let (m2, r2) = run(2);
    assert!(m1.edges.len() > 5_000, "{} edges", m1.edges.len());
    assert!(
        m1 == m2,
        "the healed and sized model differs between one and two threads"
    );
    assert!(
        r1 == r2,
        "the heal report differs between one and two threads"
    );
}

/// A 200-trace board meshed at automatic sizes (the default command) meets the quality
/// target (issue "solver-grade quality by default"): no angle below 15° and at most 1 % of
/// the triangles below 20°. Before the local repair tried again the seeds another patch had
/// hemmed in, and took patches that lift their smallest angle out of the band below 15°
/// whatever their count, this board kept a 10.6° triangle. The cells' refinement stops when
/// its rounds stall ([`qdconvert::triangulate::refine::MIN_ROUNDS`]): here after 5 of its 16
/// rounds (it ran all 16 before, ending with 3 081 triangles below 20° for the repair instead
/// of 2 744).
#[test]
fn a_board_meshes_at_automatic_sizes_above_15_degrees() {
    use qdconvert::pipeline::{mesh_and_write, prepare};
    use qdconvert::quality::min_angle;
    use qdconvert_geom::P2;
    let dir = tempfile::tempdir().expect("temp dir");
    let (path, opts) = board_at_auto_sizes(200, dir.path());
    let d = read(&path, &ImportOptions::default()).expect("read the board's SVG");
    let p = prepare(d, &opts, 0.0).expect("heal the board");
    let out = mesh_and_write(&p, None, &opts).expect("mesh the board");
    let rounds = out.stats.refine.rounds;
    assert!(
        (qdconvert::triangulate::refine::MIN_ROUNDS..opts.mesh.refine.max_rounds).contains(&rounds),
        "{rounds} rounds of refinement"
    );
    let m = &out.mesh;
    assert!(
        m.triangles.len() > 50_000,
        "{} triangles",
        m.triangles.len()
    );
    let at = |v: u32| P2::new(m.nodes[v as usize][0], m.nodes[v as usize][1]);
    let mut worst = (f64::INFINITY, P2::new(0.0, 0.0));
    let mut below20 = 0usize;
    for t in &m.triangles {
        let [a, b, c] = t.map(at);
        let ang = min_angle(a, b, c);
        if ang < 20.0 {
            below20 += 1;
        }
        if ang < worst.0 {
            worst = (ang, (a + b + c) * (1.0 / 3.0));
        }
    }
    assert!(
        worst.0 >= 15.0,
        "smallest angle {:.2}° at ({:.4}, {:.4})",
        worst.0,
        worst.1.x,
        worst.1.y
    );
    assert!(
        below20 * 100 <= m.triangles.len(),
        "{below20} of {} triangles below 20°",
        m.triangles.len()
    );
}
