//! Size grading (`--grading G`, `PartitionOptions::grading`; issue "Delaunay refinement per
//! cell"): away from fine cells, triangles grow by at most the factor per cell, where the
//! 2:1 balance alone lets them double from one cell to the next.

mod common;
use qdconvert::check::sanity_check;
use qdconvert::model::{Mcp, Model};
use qdconvert::{mesh_model, MeshOptions, Meshed};
use qdconvert_geom::P2;

/// Every edge at depth 8, the faces at depth 2: the 2:1 balance grades from 1/256 to 1/4.
fn opts(grading: Option<f64>) -> MeshOptions {
    let mut o = MeshOptions::default();
    o.partition.default_edge_mcp = Some(Mcp::Depth(8));
    o.partition.default_face_mcp = Some(Mcp::Depth(2));
    o.partition.grading = grading;
    o
}

fn run(m: &Model, o: &MeshOptions) -> Meshed {
    let r = mesh_model(m, o).unwrap();
    sanity_check(m, &r.mesh).unwrap_or_else(|e| panic!("{e}"));
    r
}

/// The largest ratio over the triangles of `√(2 A)` (the side of the cell a right
/// triangle of area `A` halves) to `h0 + (g − 1) d`, the size the grading allows at the
/// triangle's centroid, `d` from the nearest edge (the circle or a side of the box) whose
/// cells have side `h0`.
fn growth(r: &Meshed, g: f64, h0: f64) -> f64 {
    let p = |v: u32| P2::new(r.mesh.nodes[v as usize][0], r.mesh.nodes[v as usize][1]);
    r.mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(p);
            let area = 0.5 * (b - a).cross(c - a).abs();
            let m = P2::new((a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0);
            let circle = (m.dist(P2::new(0.5, 0.5)) - 0.3).abs();
            let sides = m.x.min(1.0 - m.x).min(m.y).min(1.0 - m.y);
            (2.0 * area).sqrt() / (h0 + (g - 1.0) * circle.min(sides))
        })
        .fold(0.0, f64::max)
}

/// With grading `g` (`r = g − 1`), a leaf of side `t` at gap `d` from a cell of side `h0`
/// has `t ≤ (h0 (1 + r/2) + r d) / (1 − r/2)` (the module doc of `quadtree::grading`), a
/// triangle's `√(2 A)` is at most its cell's side, and merging moves a corner by up to
/// `m_t` (0.3) of a side: so every triangle is within `1.3 (1 + r/2) / (1 − r/2)` of the
/// size [`growth`] allows. Without grading the coarse cells come far sooner.
#[test]
fn triangles_grow_away_from_fine_edges_by_at_most_the_grading() {
    let m = common::disk_in_box(None);
    let h0 = 1.0 / 256.0;
    let plain = run(&m, &opts(None));
    let mut last = plain.mesh.triangles.len();
    for g in [1.5, 1.25, 1.1] {
        let r = g - 1.0;
        let bound = 1.3 * (1.0 + 0.5 * r) / (1.0 - 0.5 * r);
        let graded = run(&m, &opts(Some(g)));
        let w = growth(&graded, g, h0);
        assert!(
            w <= bound,
            "grading {g}: a triangle {w} times the allowed size"
        );
        let n = graded.mesh.triangles.len();
        assert!(
            n > last,
            "grading {g}: {n} triangles, {last} at the grading before"
        );
        last = n;
        if g < 1.3 {
            let w0 = growth(&plain, g, h0);
            assert!(w0 > bound, "without grading: {w0} against {bound}");
        }
    }
}

#[test]
fn a_grading_of_one_or_less_is_refused() {
    let m = common::disk_in_box(None);
    for g in [1.0, 0.5, f64::NAN, f64::INFINITY] {
        let e = mesh_model(&m, &opts(Some(g))).expect_err("refused");
        assert!(e.to_string().contains("grading"), "{g}: {e}");
    }
}

#[test]
fn graded_mesh_is_identical_for_any_thread_count() {
    let m = common::disk_in_box(None);
    let mut o = opts(Some(1.2));
    o.partition.default_edge_mcp = Some(Mcp::Depth(10));
    let one = common::mesh_with_threads(&m, &o, 1);
    assert!(
        one.mesh.triangles.len() > 50_000,
        "big enough to split the work: {}",
        one.mesh.triangles.len()
    );
    for t in [2, 8] {
        let r = common::mesh_with_threads(&m, &o, t);
        assert_eq!(r.mesh.nodes, one.mesh.nodes, "{t} threads: nodes");
        assert_eq!(r.mesh.triangles, one.mesh.triangles, "{t} threads");
    }
}
