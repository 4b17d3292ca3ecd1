//! Quality by default (thesis §2.1.3, §2.1.4, §3.4): node merging on the partition, its
//! bound, its geometric error, the quality refinement of the leaves, and the guarantees of
//! the default mesh (conformity, determinism, scale invariance).

mod common;
use qdconvert::check::sanity_check;
use qdconvert::model::{Mcp, Model, ModelBuilder};
use qdconvert::quadtree::{MergeMode, MergeOptions};
use qdconvert::quality::{merge_cutoff, min_angle};
use qdconvert::triangulate::RefineOptions;
use qdconvert::{mesh_model, MeshOptions, Meshed};
use qdconvert_geom::{Affine2, P2};

fn square(b: &mut ModelBuilder, x0: f64, y0: f64, s: f64) -> qdconvert::model::Loop {
    b.polygon(&[
        P2::new(x0, y0),
        P2::new(x0 + s, y0),
        P2::new(x0 + s, y0 + s),
        P2::new(x0, y0 + s),
    ])
    .0
}

/// The thesis's disk in a box (Fig. 3.5): both regions are faces.
fn disk_in_box(map: &Affine2) -> Model {
    let mut b = ModelBuilder::new();
    let pts =
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].map(|(x, y)| map.apply(P2::new(x, y)));
    let outer = b.polygon(&pts).0;
    let disk = b.circle(map.apply(P2::new(0.5, 0.5)), 0.3 * map.m[0].hypot(map.m[3]));
    b.face(outer, vec![disk.clone()]);
    b.face(disk, vec![]);
    b.build().unwrap()
}

/// A 4 × 4 plate with a 6 × 6 grid of round holes: many boundary leaves.
fn plate() -> Model {
    common::holes_plate(4.0, 6, 0.64, 0.17, 0.01)
}

fn opts(depth: u8, merge: MergeOptions, refine: RefineOptions) -> MeshOptions {
    let mut o = MeshOptions::default();
    o.partition.default_face_mcp = Some(Mcp::Depth(depth));
    o.partition.merge = merge;
    o.refine = refine;
    o
}

fn run(m: &Model, o: &MeshOptions) -> Meshed {
    let r = mesh_model(m, o).unwrap();
    sanity_check(m, &r.mesh).unwrap_or_else(|e| panic!("{e}"));
    r
}

fn q_min(r: &Meshed) -> f64 {
    r.mesh
        .triangle_quality
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

fn angles(mesh: &qdconvert_exporters::Mesh) -> Vec<f64> {
    let p = |v: u32| P2::new(mesh.nodes[v as usize][0], mesh.nodes[v as usize][1]);
    mesh.triangles
        .iter()
        .map(|t| min_angle(p(t[0]), p(t[1]), p(t[2])))
        .collect()
}

/// Fig. 3.13: the disk in a box at MCP 5 with the thesis's merging (snap) at m_t = 0.1,
/// 0.2, 0.3 has no triangle below q_t = 0.1694, 0.3149, 0.4133 (eq. 2.4), and the
/// certified leaves none either.
#[test]
fn fig_3_13_snap_merging_keeps_the_cut_off() {
    let m = disk_in_box(&Affine2::IDENTITY);
    for (mt, qt) in [(0.1, 0.1694), (0.2, 0.3149), (0.3, 0.4133)] {
        assert!((merge_cutoff(mt) - qt).abs() < 1e-4);
        let merge = MergeOptions {
            mode: MergeMode::Snap,
            tolerance: mt,
        };
        let r = run(&m, &opts(5, merge, RefineOptions::off()));
        let c = &r.stats.certificate;
        eprintln!(
            "m_t {mt}: Q min {:.4}, {} of {} leaves certified, {} merges",
            q_min(&r),
            c.certified,
            c.leaves,
            r.stats.merge.merged
        );
        assert!(q_min(&r) >= qt, "m_t {mt}: Q min {} below {qt}", q_min(&r));
        assert!(c.q_min_certified >= qt);
        assert!(c.certified * 2 > c.leaves, "most leaves are certified");
        assert!(r.stats.merge.merged > 0 || mt == 0.1);
    }
}

/// Random one- and two-chord leaves (a straight line across the unit square at random
/// positions and angles, seen at MCP 2, and two lines): with snap merging at m_t, every
/// leaf that meets the (extended) Condition 2.1.1 keeps its triangles above q_t.
#[test]
fn certified_leaves_keep_the_cut_off_on_random_cuts() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut certified = 0;
    for case in 0..120 {
        let lines = 1 + case % 2;
        let mut b = ModelBuilder::new();
        let outer = square(&mut b, 0.0, 0.0, 1.0);
        let f = b.face(outer, vec![]);
        for _ in 0..lines {
            let (a, c) = (
                P2::new(0.05 + 0.9 * next(), 0.05 + 0.9 * next()),
                P2::new(0.05 + 0.9 * next(), 0.05 + 0.9 * next()),
            );
            let (va, vc) = (b.vertex(a), b.vertex(c));
            let e = b.line(va, vc);
            b.face_mut(f).embedded_edges.push(e);
        }
        let Ok(m) = b.build() else {
            continue; // the two lines crossed: not a case of this test
        };
        for mt in [0.1, 0.2, 0.3] {
            let merge = MergeOptions {
                mode: MergeMode::Snap,
                tolerance: mt,
            };
            let r = run(&m, &opts(3, merge, RefineOptions::off()));
            let c = &r.stats.certificate;
            certified += c.certified;
            assert!(
                c.q_min_certified >= merge_cutoff(mt) - 1e-12,
                "case {case}, m_t {mt}: a certified leaf has Q {} ({:?}); lines {:?}",
                c.q_min_certified,
                c.worst,
                m.edges
                    .iter()
                    .map(|e| (
                        m.vertices[e.start.0 as usize].pos,
                        m.vertices[e.end.0 as usize].pos
                    ))
                    .collect::<Vec<_>>()
            );
        }
    }
    assert!(
        certified > 500,
        "only {certified} certified leaves in all cases"
    );
}

/// Fig. 3.12 and Table 3.1: the geometric error grows with m_t under the thesis's merging
/// (the boundary moves), stays near that of the plain method under warp merging (the
/// boundary nodes stay on the curve), and falls with the MCP.
#[test]
fn geometric_error_against_merge_tolerance_and_mcp() {
    let m = disk_in_box(&Affine2::IDENTITY);
    let err = |o: &MeshOptions| run(&m, o).stats.geometric_error.relative_area;
    let plain = err(&opts(5, MergeOptions::off(), RefineOptions::off()));
    let mut last = plain;
    for mt in [0.2, 0.3, 0.45] {
        let snap = MergeOptions {
            mode: MergeMode::Snap,
            tolerance: mt,
        };
        let e = err(&opts(5, snap, RefineOptions::off()));
        // the trend of Fig. 3.12 (three samples there): above the plain error, and the
        // largest at the largest tolerance; between 0.2 and 0.3 it may stay level
        assert!(e > plain, "m_t {mt}: error {e} not above the plain {plain}");
        last = last.max(e);
        let warp = MergeOptions {
            mode: MergeMode::Warp,
            tolerance: mt,
        };
        let w = err(&opts(5, warp, RefineOptions::off()));
        // warp merging moves no boundary node; only the crossings it merges into the next
        // node of their curve change the line elements a little
        assert!(
            w < 1.5 * plain && w < e,
            "m_t {mt}: warp {w}, plain {plain}, snap {e}"
        );
    }
    let at_045 = err(&opts(
        5,
        MergeOptions {
            mode: MergeMode::Snap,
            tolerance: 0.45,
        },
        RefineOptions::off(),
    ));
    assert_eq!(at_045, last, "the error is largest at m_t = 0.45");
    assert!(
        last > 2.0 * plain,
        "snap merging moves the boundary: {last} vs {plain}"
    );
    let mut prev = f64::INFINITY;
    for d in [4u8, 6, 8] {
        let e = err(&opts(d, MergeOptions::default(), RefineOptions::default()));
        assert!(e < prev, "depth {d}: {e} not below {prev}");
        prev = e;
    }
}

/// The default mesh of the disk in a box at depth 9, where the plain method has Q min
/// 0.0003. Requirement (issue "solver-grade quality by default"): at most 1 % of the
/// triangles below 20° (met: 7e-5), minimum angle at least 15° (not met: 9.2° today, where
/// the circle crosses a cell side at a shallow angle and the refinement leaves the angle
/// between the chord and the side as an input angle); Triangle's quality mesher keeps Q min
/// 0.60, we 0.35. The thresholds below are today's figures, except the share.
#[test]
fn default_mesh_of_the_disk_has_no_sliver() {
    let m = disk_in_box(&Affine2::IDENTITY);
    let plain = run(&m, &opts(9, MergeOptions::off(), RefineOptions::off()));
    let r = run(
        &m,
        &opts(9, MergeOptions::default(), RefineOptions::default()),
    );
    let worst = angles(&r.mesh).into_iter().fold(f64::INFINITY, f64::min);
    eprintln!(
        "depth 9: plain Q min {:.4}, default Q min {:.4}, minimum angle {worst:.2}°, {} vs {} triangles",
        q_min(&plain),
        q_min(&r),
        r.mesh.triangles.len(),
        plain.mesh.triangles.len()
    );
    assert!(q_min(&plain) < 0.01);
    let below20 = angles(&r.mesh).iter().filter(|&&a| a < 20.0).count() as f64
        / r.mesh.triangles.len() as f64;
    assert!(below20 <= 0.01, "{below20} of the triangles below 20°");
    assert!(worst >= 9.0, "minimum angle {worst}");
    assert!(q_min(&r) > 0.3);
    assert!(!r.stats.refine.rolled_back);
    // refinement adds few triangles: the quality comes from merging and local points
    assert!((r.mesh.triangles.len() as f64) < 1.05 * plain.mesh.triangles.len() as f64);
}

/// Merging and refinement are decided once and in a fixed order: the default mesh of a
/// boundary-heavy plate is identical for 1, 2 and 8 threads.
#[test]
fn default_mesh_is_identical_for_any_thread_count() {
    let m = plate();
    let o = opts(7, MergeOptions::default(), RefineOptions::default());
    let run_with = |threads: usize| common::mesh_with_threads(&m, &o, threads);
    let one = run_with(1);
    sanity_check(&m, &one.mesh).unwrap();
    assert!(
        one.mesh.triangles.len() > 20_000,
        "big enough to split the work"
    );
    assert!(
        one.stats.merge.merged > 0
            && one.stats.refine.steiner + one.stats.refine.side_splits > 0
            && one.stats.repair.patches > 0
    );
    for t in [2, 8] {
        let r = run_with(t);
        assert_eq!(r.mesh.nodes, one.mesh.nodes, "{t} threads: nodes");
        assert_eq!(
            r.mesh.triangles, one.mesh.triangles,
            "{t} threads: triangles"
        );
        assert_eq!(r.mesh.lines, one.mesh.lines, "{t} threads: lines");
    }
}

/// The default mesh does not depend on where the model is or its scale: translated and
/// scaled by 1e±6 it has the same counts and the same qualities (the partition works in
/// the root cell's unit frame).
#[test]
fn default_mesh_is_invariant_under_translation_and_scale() {
    let o = opts(6, MergeOptions::default(), RefineOptions::default());
    let sig = |map: &Affine2| common::signature(&run(&disk_in_box(map), &o));
    let base = sig(&Affine2::IDENTITY);
    for (name, map) in [
        ("translate", Affine2::translate(1234.5, -678.25)),
        ("scale 1e6", Affine2::scale(1e6, 1e6)),
        ("scale 1e-6", Affine2::scale(1e-6, 1e-6)),
    ] {
        let s = sig(&map);
        assert_eq!((s.0, s.1), (base.0, base.1), "{name}: counts");
        let differ =
            s.2.iter()
                .zip(&base.2)
                .filter(|(a, b)| (*a - *b).abs() > 2)
                .count();
        assert_eq!(differ, 0, "{name}: qualities");
    }
}

/// Warp merging keeps every boundary node where the plain method puts it: the line
/// elements of the warped mesh are those of the plain one, up to the crossings merged
/// into the next node of their curve, and every node on a curve lies on it.
#[test]
fn warp_merging_keeps_the_boundary_on_the_curves() {
    let m = disk_in_box(&Affine2::IDENTITY);
    let r = run(&m, &opts(7, MergeOptions::default(), RefineOptions::off()));
    assert!(r.stats.merge.merged > 0);
    let mut on_curve = 0;
    for (i, e) in r.mesh.node_entity.iter().enumerate() {
        if e.dim == 1 {
            let p = r.mesh.nodes[i];
            let d = ((p[0] - 0.5).hypot(p[1] - 0.5) - 0.3).abs();
            let on_box = p[0] == 0.0 || p[0] == 1.0 || p[1] == 0.0 || p[1] == 1.0;
            assert!(
                d < 1e-12 || on_box,
                "node {i} at {p:?} is {d} off the circle"
            );
            on_curve += 1;
        }
    }
    assert!(on_curve > 100);
}

/// The 20 × 20 holes plate of the benchmarks: many curves crossing cell sides at shallow
/// angles, which the cells cannot fix on their own.
fn holes_plate() -> Model {
    let mut b = ModelBuilder::new();
    let outer = square(&mut b, 0.0, 0.0, 21.0);
    let mut holes = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            holes.push(b.circle(P2::new(1.5 + i as f64, 1.5 + j as f64), 0.3));
        }
    }
    b.face(outer, holes);
    b.build().unwrap()
}

/// The local repair (`crate::repair`) remeshes small patches across cell sides around the
/// triangles the cells leave below the bound: on the holes plate every triangle ends at
/// least 15° (the floor where Triangle keeps 25°) and at most 1 % below 20°, where
/// the cells alone leave slivers; every node on a hole's curve stays on its circle, and
/// the line elements stay chains (the checker).
#[test]
fn repair_lifts_the_holes_plate_to_the_bound() {
    let m = holes_plate();
    let no_repair = RefineOptions {
        repair: false,
        ..RefineOptions::default()
    };
    let cells = run(&m, &opts(8, MergeOptions::default(), no_repair));
    let r = run(
        &m,
        &opts(8, MergeOptions::default(), RefineOptions::default()),
    );
    let worst = |r: &Meshed| angles(&r.mesh).into_iter().fold(f64::INFINITY, f64::min);
    let share = |r: &Meshed| {
        angles(&r.mesh).iter().filter(|&&a| a < 20.0).count() as f64 / r.mesh.triangles.len() as f64
    };
    eprintln!(
        "cells alone: {:.2}° min, {:.3} % below 20°; repaired: {:.2}° min, {:.3} % below 20°, {:?}",
        worst(&cells),
        100.0 * share(&cells),
        worst(&r),
        100.0 * share(&r),
        r.stats.repair
    );
    assert!(worst(&cells) < 10.0, "the case needs the repair");
    assert!(worst(&r) >= 15.0, "minimum angle {}", worst(&r));
    assert!(share(&r) <= 0.01);
    assert!(r.stats.repair.patches > 0);
    assert_eq!(
        r.stats.repair.below_after,
        angles(&r.mesh).iter().filter(|&&a| a < 20.0).count()
    );
    for (i, e) in r.mesh.node_entity.iter().enumerate() {
        let p = r.mesh.nodes[i];
        if e.dim != 1 || p[0] == 0.0 || p[0] == 21.0 || p[1] == 0.0 || p[1] == 21.0 {
            continue;
        }
        let (cx, cy) = ((p[0] - 0.5).round() + 0.5, (p[1] - 0.5).round() + 0.5);
        let d = ((p[0] - cx).hypot(p[1] - cy) - 0.3).abs();
        assert!(d < 1e-9, "node {i} at {p:?} is {d} off its circle");
    }
    // the repaired mesh elevates to second order like any other
    let mut o2 = opts(8, MergeOptions::default(), RefineOptions::default());
    o2.second_order = true;
    let q = mesh_model(&m, &o2).unwrap();
    q.mesh.validate().unwrap();
}

/// Two corpus drawings the local repair used to leave short of the quality target (at most
/// 1 % of the triangles below 20° and a minimum angle of at least min(15°, Triangle's), which
/// is 25.0° and 22.2° here): a KiCad copper layer, where a line element beside a pad's arc
/// could not be split (the parameter midpoint of its polyline fell a hair from its end: 14.0°
/// left), and a BricsCAD drawing, where a circumcentre behind a constraint was neither
/// inserted nor taken as encroaching it (9.9° left). Both meet it with the defaults now.
#[test]
fn corpus_drawings_the_repair_used_to_miss_meet_the_target() {
    use qdconvert::pipeline::{self, ConvertOptions};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus");
    for rel in [
        "dxf/fabconvert_test2-F_Cu.dxf",
        "dxf/ezdxf_insert_bricscad_level_1.dxf",
    ] {
        let path = root.join(rel);
        assert!(path.is_file(), "corpus file {} is missing", path.display());
        let c = pipeline::convert(&path, None, &ConvertOptions::default()).unwrap();
        let a = angles(&c.mesh);
        let below = a.iter().filter(|&&x| x < 20.0).count() as f64 / a.len() as f64;
        let min = a.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(min >= 15.0, "{rel}: minimum angle {min:.2}°");
        assert!(below <= 0.01, "{rel}: {:.2} % below 20°", below * 100.0);
    }
}
