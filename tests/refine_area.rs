//! Area bounds of the Delaunay refinement per cell (thesis §2.1.2.2, eq. 2.2; issue
//! "Delaunay refinement per cell"): with `max_area` every triangle of the mesh is at most
//! that large, with `rel_area` at most that share of its cell; the mesh stays valid and
//! conforming (the invariant checker), the refinement reports nothing left above its bound,
//! and the output is the same for any thread count.

mod common;
use qdconvert::check::sanity_check;
use qdconvert::model::{Loop, Mcp, Model, ModelBuilder, Use};
use qdconvert::triangulate::RefineOptions;
use qdconvert::{mesh_model, MeshOptions, Meshed};
use qdconvert_geom::P2;

/// A 4 × 4 plate with a 5 × 5 grid of round holes.
fn plate() -> Model {
    common::holes_plate(4.0, 5, 0.8, 0.2, 0.02)
}

fn opts(depth: u8, max_area: Option<f64>, rel_area: Option<f64>) -> MeshOptions {
    let mut o = MeshOptions::default();
    o.partition.default_face_mcp = Some(Mcp::Depth(depth));
    o.refine = RefineOptions {
        max_area,
        rel_area,
        ..RefineOptions::default()
    };
    o
}

fn run(m: &Model, o: &MeshOptions) -> Meshed {
    let r = mesh_model(m, o).unwrap();
    sanity_check(m, &r.mesh).unwrap_or_else(|e| panic!("{e}"));
    r
}

#[test]
fn every_triangle_is_within_the_absolute_bound() {
    for (name, m, bounds) in [
        ("disk", common::disk_in_box(None), [1e-2, 1e-3, 1e-4]),
        ("plate", plate(), [1e-1, 1e-2, 1e-3]),
    ] {
        let plain = run(&m, &opts(2, None, None));
        for a in bounds {
            let r = run(&m, &opts(2, Some(a), None));
            let big = common::largest_triangle(&r.mesh);
            assert!(
                big <= a * (1.0 + 1e-9),
                "{name}, bound {a}: a triangle of {big}"
            );
            assert_eq!(r.stats.refine.left_above_area, 0, "{name}, bound {a}");
            assert_eq!(r.stats.refine.max_area, Some(a));
            // the bound is what sizes the mesh: about the area over the bound, at least
            let total: f64 = common::triangle_areas(&r.mesh).iter().sum();
            assert!(
                r.mesh.triangles.len() as f64 >= total / a,
                "{name}, bound {a}: {} triangles",
                r.mesh.triangles.len()
            );
            assert!(r.mesh.triangles.len() > plain.mesh.triangles.len());
        }
    }
}

/// `rel_area` 0.1 (Fig. 3.25): every triangle at most a tenth of its cell.
#[test]
fn every_triangle_is_within_its_share_of_its_cell() {
    for (name, m, depth) in [
        ("disk", common::disk_in_box(None), 4),
        ("plate", plate(), 4),
    ] {
        let r = run(&m, &opts(depth, None, Some(0.1)));
        // the root cell is the model's bounding square (no margin)
        let b = m.bbox();
        let root = b.size().x.max(b.size().y);
        for (i, a) in common::triangle_areas(&r.mesh).into_iter().enumerate() {
            let side = root / f64::from(1u32 << r.mesh.triangle_depth[i]);
            assert!(
                a <= 0.1 * side * side * (1.0 + 1e-9),
                "{name}: triangle {i} of {a} in a cell of side {side}"
            );
        }
        assert_eq!(r.stats.refine.left_above_area, 0, "{name}");
    }
}

#[test]
fn area_bounded_mesh_is_identical_for_any_thread_count() {
    let m = plate();
    let o = opts(3, Some(2e-4), None);
    let run_with = |threads: usize| common::mesh_with_threads(&m, &o, threads);
    let one = run_with(1);
    assert!(
        one.mesh.triangles.len() > 50_000,
        "big enough to split the work: {}",
        one.mesh.triangles.len()
    );
    for t in [2, 8] {
        let r = run_with(t);
        assert_eq!(r.mesh.nodes, one.mesh.nodes, "{t} threads: nodes");
        assert_eq!(r.mesh.triangles, one.mesh.triangles, "{t} threads");
    }
}

#[test]
fn bad_bounds_are_refused() {
    let m = common::disk_in_box(None);
    for (a, r) in [
        (Some(-1.0), None),
        (Some(f64::NAN), None),
        (None, Some(0.0)),
        (None, Some(1.5)),
    ] {
        let e = mesh_model(&m, &opts(2, a, r)).unwrap_err().to_string();
        assert!(e.contains("area"), "{e}");
    }
}

/// A face's own `max_area` (the attribute file's per-face bound) bounds its triangles and
/// only its: the disk at 1e-3, the box around it as the plain mesh has it (but for the
/// grading from the disk's cells out); with a global bound as well, the smaller applies.
#[test]
fn a_faces_own_bound_holds_in_that_face_only() {
    let m = common::disk_in_box(Some(1e-3));
    let p = |r: &Meshed, v: u32| P2::new(r.mesh.nodes[v as usize][0], r.mesh.nodes[v as usize][1]);
    let in_disk = |r: &Meshed, t: &[u32; 3]| {
        let c = (p(r, t[0]) + p(r, t[1]) + p(r, t[2])) * (1.0 / 3.0);
        c.dist(P2::new(0.5, 0.5)) < 0.3
    };
    for (global, disk_bound) in [(None, 1e-3), (Some(5e-3), 1e-3), (Some(4e-4), 4e-4)] {
        let r = run(&m, &opts(2, global, None));
        let a = common::triangle_areas(&r.mesh);
        let (mut disk_max, mut box_max) = (0.0f64, 0.0f64);
        for (t, &ar) in r.mesh.triangles.iter().zip(&a) {
            if in_disk(&r, t) {
                disk_max = disk_max.max(ar);
            } else {
                box_max = box_max.max(ar);
            }
        }
        assert!(
            disk_max <= disk_bound * (1.0 + 1e-9),
            "global {global:?}: a disk triangle of {disk_max}"
        );
        assert_eq!(r.stats.refine.left_above_area, 0, "global {global:?}");
        match global {
            None => assert!(
                box_max > 4.0 * disk_bound,
                "the box is refined too: {box_max}"
            ),
            Some(g) => assert!(box_max <= g * (1.0 + 1e-9), "global {g}: {box_max}"),
        }
    }
}

/// With an area bound, warp merging keeps chords off the cell sides, so every curve element
/// can be split to the bound's length: on the disk at 1e-5 (28°), eight elements 4.6 times
/// that length used to stay, with triangles of 3.0° beside them; every angle is now at least
/// the bound (the disk in a box has no input angle below it).
#[test]
fn area_bounded_merging_leaves_every_chord_splittable() {
    let m = common::disk_in_box(None);
    let mut o = opts(2, Some(1e-5), None);
    o.refine.min_angle = 28.0;
    let r = run(&m, &o);
    let q = &r.stats.quality;
    assert!(
        q.min_angle_deg >= 28.0,
        "smallest angle {}",
        q.min_angle_deg
    );
    assert!(r.stats.merge.refused > 0, "{:?}", r.stats.merge);
    assert_eq!(r.stats.refine.left_above_area, 0);
}

/// A chord too short for any split may still be laid along a cell side by a warp merge
/// when areas are bounded: a line passing 3e-10 from a lattice corner (the unit square cut
/// by the line from (0, 0.2) to (1, 0.8 + 6e-10), past (0.5, 0.5 + 3e-10)) used to keep
/// that corner beside its crossing, and a 0.0° triangle there, once the merge was refused.
/// Without the local repair (which would hide it), every angle is now at least 20° — the
/// refinement's default bound; the cut makes input angles of 59° and 121° only.
#[test]
fn a_line_a_hair_from_a_cell_corner_leaves_no_sliver_with_an_area_bound() {
    let mut b = ModelBuilder::new();
    let v = [
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 0.8 + 6e-10),
        (1.0, 1.0),
        (0.0, 1.0),
        (0.0, 0.2),
    ]
    .map(|(x, y)| b.vertex(P2::new(x, y)));
    let e: Vec<_> = (0..6).map(|i| b.line(v[i], v[(i + 1) % 6])).collect();
    let cut = b.line(v[5], v[2]);
    let uses = |l: &[(qdconvert::model::EdgeId, bool)]| Loop {
        uses: l
            .iter()
            .map(|&(edge, forward)| Use { edge, forward })
            .collect(),
    };
    let below = uses(&[(e[0], true), (e[1], true), (cut, false), (e[5], true)]);
    let above = uses(&[(cut, true), (e[2], true), (e[3], true), (e[4], true)]);
    b.face(below, vec![]);
    b.face(above, vec![]);
    let m = b.build().unwrap();
    for (max_area, rel_area) in [(None, Some(0.1)), (Some(1e-3), None)] {
        let mut o = opts(3, max_area, rel_area);
        o.refine.repair = false;
        let r = run(&m, &o);
        let q = &r.stats.quality;
        assert!(
            q.min_angle_deg >= 20.0,
            "{max_area:?} {rel_area:?}: smallest angle {}",
            q.min_angle_deg
        );
    }
}

/// The unit square with a hole of radius 0.3 (the drawing `benches/refine.py` meshes beside
/// Triangle), read from DXF at its automatic sizes: with `--min-angle 28` and an area bound
/// every angle is at least 28° (the drawing has no input angle below it) and every triangle
/// within the bound. At 1e-4 the local repair once took a patch that lifted its smallest
/// angle from below 21° (0.75 of the bound) to 26.4° but left more triangles below 28°, and
/// stopped there; waiting for a round with the most tries, it is mended. At 2e-6 a
/// patch's remeshing, which drops the patch's free nodes, made triangles above the area
/// bound, and every patch around a 20.3° triangle was refused for it; patches now refine
/// triangles above the bound too.
#[test]
fn the_disk_drawing_keeps_the_angle_bound_under_area_bounds() {
    use qdconvert::pipeline::{self, ConvertOptions, Sizing};
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("disk.dxf");
    let mut dxf = String::from("0\nSECTION\n2\nENTITIES\n");
    let c = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    for i in 0..4 {
        let (a, b) = (c[i], c[(i + 1) % 4]);
        dxf += &format!(
            "0\nLINE\n8\n0\n10\n{:?}\n20\n{:?}\n11\n{:?}\n21\n{:?}\n",
            a.0, a.1, b.0, b.1
        );
    }
    dxf += "0\nCIRCLE\n8\n0\n10\n0.5\n20\n0.5\n40\n0.3\n0\nENDSEC\n0\nEOF\n";
    std::fs::write(&path, dxf).unwrap();
    for a in [1e-3, 1e-4, 1e-5, 2e-6] {
        let mut o = ConvertOptions {
            sizing: Sizing::Auto,
            ..Default::default()
        };
        o.mesh.refine.max_area = Some(a);
        o.mesh.refine.min_angle = 28.0;
        let (d, t) = pipeline::import(&path, &o).unwrap();
        let p = pipeline::prepare(d, &o, t).unwrap();
        let r = pipeline::mesh_and_write(&p, None, &o).unwrap();
        sanity_check(&p.model, &r.mesh).unwrap_or_else(|e| panic!("{a}: {e}"));
        let q = &r.stats.quality;
        assert!(
            q.min_angle_deg >= 28.0,
            "bound {a}: smallest angle {}",
            q.min_angle_deg
        );
        let big = common::largest_triangle(&r.mesh);
        assert!(big <= a * (1.0 + 1e-9), "bound {a}: a triangle of {big}");
    }
}
