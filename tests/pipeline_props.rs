//! The whole pipeline on random segment soups (issue "robustness"): self-intersecting,
//! overlapping, coincident and near-coincident segments on a coarse lattice, at scales from
//! 1e-30 to 1e30, with random MCPs, merge tolerances and region modes. Every case either
//! meshes into a mesh the invariant checker accepts, or fails with an error that names the
//! drawing; none panics, and the same case gives the same mesh twice.

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use qdconvert::heal::RegionMode;
use qdconvert::model::Mcp;
use qdconvert::pipeline::{self, ConvertOptions, Sizing};
use qdconvert::quadtree::MergeOptions;
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit, Meta};

/// One random case.
#[derive(Clone, Debug)]
struct Case {
    /// Segments as lattice points (0..8 each coordinate), with a jitter in lattice units.
    segs: Vec<([i8; 4], [f64; 4])>,
    /// Circles: centre on the lattice, radius in quarter units.
    circles: Vec<(i8, i8, u8)>,
    /// Scale exponent of the whole drawing.
    exp: i32,
    /// Face MCP, `None` for the automatic sizes.
    mcp: Option<u8>,
    /// Merge tolerance, 0 for no merging.
    merge: f64,
    /// Every bounded face a face of its own.
    all_regions: bool,
}

fn jitter() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => Just(0.0),
        2 => -1e-9f64..1e-9,
        1 => -1e-4f64..1e-4,
    ]
}

fn case() -> impl Strategy<Value = Case> {
    let seg = (
        prop::array::uniform4(0i8..8),
        prop::array::uniform4(jitter()),
    );
    (
        prop::collection::vec(seg, 3..24),
        prop::collection::vec((1i8..7, 1i8..7, 1u8..12), 0..3),
        -30i32..30,
        prop_oneof![Just(None), (0u8..6).prop_map(Some)],
        prop_oneof![Just(0.0), Just(0.1), Just(0.3)],
        any::<bool>(),
    )
        .prop_map(|(segs, circles, exp, mcp, merge, all_regions)| Case {
            segs,
            circles,
            exp,
            mcp,
            merge,
            all_regions,
        })
}

fn drawing(c: &Case) -> Drawing {
    let s = 10f64.powi(c.exp);
    let mut d = Drawing::new("soup.dxf", LengthUnit::Unitless);
    let add = |d: &mut Drawing, kind: &str, curve: Curve| {
        let m = Meta::new(kind, Some(format!("{:X}", d.curves.len() + 1)));
        d.add_curve(curve, m);
    };
    for (p, j) in &c.segs {
        let a = P2::new((p[0] as f64 + j[0]) * s, (p[1] as f64 + j[1]) * s);
        let b = P2::new((p[2] as f64 + j[2]) * s, (p[3] as f64 + j[3]) * s);
        if a != b {
            add(&mut d, "LINE", Curve::line(a, b));
        }
    }
    for &(x, y, r) in &c.circles {
        let centre = P2::new(x as f64 * s, y as f64 * s);
        add(&mut d, "CIRCLE", Curve::circle(centre, r as f64 * 0.25 * s));
    }
    d
}

fn options(c: &Case, max_elements: usize) -> ConvertOptions {
    let mut o = ConvertOptions::default();
    match c.mcp {
        Some(m) => o.mesh.partition.default_face_mcp = Some(Mcp::Depth(m)),
        None => o.sizing = Sizing::Auto,
    }
    o.mesh.partition.merge = if c.merge == 0.0 {
        MergeOptions::off()
    } else {
        MergeOptions {
            tolerance: c.merge,
            ..MergeOptions::default()
        }
    };
    if c.all_regions {
        o.heal.region_mode = RegionMode::All;
    }
    o.mesh.check = true;
    o.mesh.max_elements = Some(max_elements);
    o
}

/// The mesh of a case, or its error message.
fn run(c: &Case) -> Result<(usize, usize, Vec<u64>), String> {
    run_within(c, 2_000_000)
}

/// [`run`] with an element budget: a case whose mesh would be larger is refused (cleanly,
/// while the partition is built), which bounds the time a random case can take.
fn run_within(c: &Case, max_elements: usize) -> Result<(usize, usize, Vec<u64>), String> {
    let o = options(c, max_elements);
    let p = pipeline::prepare(drawing(c), &o, 0.0).map_err(|e| e.to_string())?;
    let m = pipeline::mesh_and_write(&p, None, &o).map_err(|e| e.to_string())?;
    let bits = m
        .mesh
        .nodes
        .iter()
        .take(64)
        .flat_map(|n| [n[0].to_bits(), n[1].to_bits()])
        .collect();
    Ok((m.mesh.triangles.len(), m.mesh.nodes.len(), bits))
}

/// Asserts that the soup of lattice segments `segs` (no jitter but `jitter` on segment
/// `k`), with `circles`, at scale 10^`exp`, face MCP `mcp` and merge tolerance `merge`,
/// meshes.
fn assert_meshes(
    segs: &[[i8; 4]],
    jitter: Option<(usize, [f64; 4])>,
    circles: &[(i8, i8, u8)],
    (exp, mcp, merge): (i32, Option<u8>, f64),
) {
    let mut segs: Vec<([i8; 4], [f64; 4])> = segs.iter().map(|&p| (p, [0.0; 4])).collect();
    if let Some((k, j)) = jitter {
        segs[k].1 = j;
    }
    let c = Case {
        segs,
        circles: circles.to_vec(),
        exp,
        mcp,
        merge,
        all_regions: false,
    };
    let r = run(&c);
    assert!(r.is_ok(), "{r:?}");
}

/// A case at automatic sizes, without merging, with the default region mode.
fn auto_case(segs: Vec<([i8; 4], [f64; 4])>, circles: Vec<(i8, i8, u8)>, exp: i32) -> Case {
    Case {
        segs,
        circles,
        exp,
        mcp: None,
        merge: 0.0,
        all_regions: false,
    }
}

/// Found by the property test below: a soup of six lines and a circle through their
/// crossings whose automatic mesh had a triangle with two corners at one point (the
/// invariant checker refused it: an internal error) at scales 1e-12 to 1e-1. It meshes
/// now, with the local repair and without it.
#[test]
fn regression_soup_with_a_zero_area_triangle() {
    assert_meshes(
        &[
            [2, 3, 6, 4],
            [0, 0, 2, 4],
            [2, 5, 5, 0],
            [7, 1, 1, 2],
            [2, 3, 0, 0],
            [4, 0, 2, 7],
        ],
        Some((4, [0.0, -7.048729908947347e-10, 0.0, 0.0])),
        &[(2, 3, 5)],
        (-8, None, 0.0),
    );
}

/// Found by the property test: lines of a lattice scaled by 1e-5 crossed a grid line within
/// an ulp of a lattice corner, and the crossing and the corner became one point in model
/// units (a triangle without area); crossings within the lattice snap are the corner now.
#[test]
fn regression_crossing_an_ulp_from_a_corner() {
    assert_meshes(
        &[
            [2, 3, 3, 4],
            [2, 0, 0, 0],
            [2, 5, 4, 0],
            [6, 1, 1, 5],
            [4, 0, 2, 7],
        ],
        None,
        &[],
        (-5, None, 0.0),
    );
}

/// Found by the property test: four lattice lines, warp merging at m_t 0.1. A vertex a
/// hair beside the root's bisector, along which a model edge runs, was made a node of that
/// side, so the side bent away from the edge and the thin face between lost its triangles
/// (a line element without triangles). A side that carries an edge no longer bends.
#[test]
fn regression_four_lines_warp_merge() {
    assert_meshes(
        &[[5, 0, 4, 7], [1, 6, 7, 0], [5, 7, 1, 5], [4, 0, 4, 7]],
        None,
        &[],
        (0, Some(0), 0.1),
    );
}

/// Found by the property test: three lines at 1e18 with jitters of 1e-10, `--mcp 3`, no
/// merging: a cell side bordered one triangle only ("hanging node or gap"); the same at 1e5
/// and 1e-10, not at 1 (rounding). A block of exterior leaves was labelled as the face: the
/// point located on a shared side lay within rounding of the line of the chord the ray was
/// aimed at, the ray's target (rounded off that line) was taken to lie on it, and the ray
/// passed the chord's end on the wrong side. The aimed-at chord is now tested exactly like
/// the others.
#[test]
fn regression_three_lines_gap_at_1e18() {
    let z = 0.0;
    let c = Case {
        segs: vec![
            ([1, 3, 5, 0], [z; 4]),
            ([4, 3, 3, 0], [z, z, 2.833688245888635e-10, z]),
            (
                [1, 0, 7, 6],
                [6.809743814278476e-10, z, 6.255227132251281e-10, z],
            ),
        ],
        circles: vec![],
        exp: 18,
        mcp: Some(3),
        merge: 0.0,
        all_regions: false,
    };
    let r = run(&c);
    assert!(r.is_ok(), "{r:?}");
}

/// Found by fuzzing (`fuzz/regressions/pipeline/line_tangent_to_circle`): a line along
/// y = 0 tangent to the circle of radius 30 about (20, 30), with three more lines, at every
/// MCP and the CLI's defaults: "conflicting face labels". The circle, ending at the tangent
/// vertex on the grid line y = 0, had a second root there 4.5e-7 away (the double root
/// split by rounding); the arc between the two lay along the line on one side only, over
/// the line's own piece. A root beside an end on the line with the curve between within the
/// lattice snap of the line is now that end.
#[test]
fn regression_line_tangent_to_circle() {
    let segs = [[0, 0, 4, 0], [7, 1, 0, 0], [2, 3, 0, 0], [4, 0, 2, 7]];
    for mcp in [None, Some(3), Some(4), Some(6)] {
        for merge in [0.0, 0.2] {
            assert_meshes(&segs, None, &[(2, 3, 12)], (1, mcp, merge));
        }
    }
}

/// Found by the property test twice: six lines (three jittered by up to 1e-9, one by
/// 7.3e-5), automatic size, no merging: a cell side on the grid line x = 2 bordered one
/// triangle only ("hanging node or gap"), the leaves below the corner (2, 2) labelled as the
/// face. The face's corner poked 2e-10 into a cell below it, bounded there by a chord of
/// 1.2e-6 of the cell's side and one of 8.7e-7; the shorter one was left out of the
/// location of the neighbour below, and the ray aimed at the other found the face. Tiny
/// chords are no longer aimed at but still stop a ray. (The first variant, with the fourth
/// line ending at (2, 2), had stopped failing after an untraced change; the second, ending at
/// (2, 3), still failed.)
#[test]
fn regression_face_tip_a_hair_into_a_cell() {
    let z = 0.0;
    for end in [2, 3] {
        let segs = vec![
            ([0, 4, 4, 0], [z, 7.145998698160831e-10, z, z]),
            ([0, 2, 4, 2], [z, z, z, -9.75825365937898e-10]),
            ([2, 1, 0, 3], [z, z, 7.295361935878968e-5, z]),
            ([7, 0, 2, end], [z; 4]),
            ([2, 0, 0, 4], [z, z, 2.877281540075133e-10, z]),
            ([1, 3, 0, 5], [z; 4]),
        ];
        let r = run(&auto_case(segs, vec![], 0));
        assert!(r.is_ok(), "fourth line to (2, {end}): {r:?}");
    }
}

/// Found by the property test: a line along y = 4 tangent to the circle of radius 2 about
/// (3, 6), with another line, at 1e14, automatic size: "conflicting face labels". The
/// healer's tangent vertex lies 5.6e-11 (of the root side) beside the tangent point, which is
/// a grid point; the circle crosses the grid line there within rounding of the line, so the
/// circle's and the line's pieces from the vertex to that grid point joined the same two
/// nodes, and each said a different label lay on the cell's side. Such a stack of pieces is
/// now read as one segment (`src/quadtree/coincident.rs`).
#[test]
fn regression_tangent_vertex_beside_a_grid_point() {
    let segs = vec![
        ([1, 0, 4, 5], [0.0; 4]),
        ([1, 4, 7, 4], [0.0, 0.0, 8.951671675791238e-10, 0.0]),
    ];
    let r = run(&auto_case(segs, vec![(3, 6, 8)], 14));
    assert!(r.is_ok(), "{r:?}");
}

/// Found by the property test: six lines and a circle at unit scale, MCP 0, no merging: a
/// line element that is no side of a triangle (the line along y = 3 passed the end (4, 3)
/// of another line without a node there), and before the partition's grid-line rule, a
/// partition that refined along that line until the memory ran out. The end was 1.1e-10
/// from the line, which crossed its line there, so healing left it to the crossing search;
/// the line's start was then snapped onto a third line, which moved it 2e-12 past the end,
/// and the search found no crossing. A curve end within the model's point resolution of
/// another curve's interior is now a junction there.
#[test]
fn regression_end_a_hair_beside_a_line_after_a_snap() {
    let z = 0.0;
    let mut c = auto_case(
        vec![
            ([2, 4, 0, 1], [z, -1.447065273195259e-10, z, z]),
            (
                [1, 3, 5, 3],
                [5.250692730735145e-10, -4.3868575514399283e-10, z, z],
            ),
            ([4, 3, 0, 0], [z; 4]),
            ([6, 0, 0, 0], [z; 4]),
            ([0, 2, 2, 4], [z; 4]),
            ([6, 6, 2, 1], [z; 4]),
        ],
        vec![(2, 3, 9)],
        0,
    );
    c.mcp = Some(0);
    let r = run(&c);
    assert!(r.is_ok(), "{r:?}");
}

/// Found by the property test: five lines and a circle at 1e1, automatic size: a line element
/// that is no side of a triangle. The circle ends at the vertex it shares with a line, 1.8e-9
/// beside the circle's own end point, which lies exactly on a grid line the vertex does not;
/// the crossing recovered by bisection converged onto the end parameter, and the edge's line
/// elements (in parameter order) put the vertex before the crossing. The recovered crossing
/// is now strictly inside the piece.
#[test]
fn regression_crossing_recovered_at_an_end_parameter() {
    let z = 0.0;
    let c = auto_case(
        vec![
            ([0, 0, 4, 2], [-2.942477493037966e-10, z, z, z]),
            ([4, 2, 0, 1], [z; 4]),
            ([7, 6, 0, 0], [z, -6.577764390103287e-10, z, z]),
            ([1, 0, 0, 1], [z, -7.162514029752149e-10, z, z]),
            ([7, 6, 0, 6], [z; 4]),
        ],
        vec![(2, 6, 8)],
        1,
    );
    let r = run(&c);
    assert!(r.is_ok(), "{r:?}");
}

/// Found by the property test: five lines and a circle at unit scale, MCP 0, no merging: a
/// line element (2.3125, 4) → (2, 4) along the line y = 4 + 3.4e-11 (x - 1)/5 that is no
/// side of a triangle; the triangles have the lattice node (2.078125, 4) between its ends.
/// The root's bisector y = 0.5 (model y = 4) cut the line's piece from 1.8e-12 above it to
/// the vertex (2, 4), which the lattice snap had put on it; the piece went to the upper half
/// only. The bisector x = 0.375 then cut it 8e-13 above the grid point (0.375, 0.5) and the
/// crossing was snapped onto that point, so the sub-piece from it to the vertex ran along
/// y = 0.5, held by the cell above alone, past the hanging node of the finer cell below. A
/// crossing is no longer snapped onto a side of its cell that an end of its piece lies on,
/// unless the piece runs along that side.
#[test]
fn regression_line_along_a_grid_line_past_a_lattice_node() {
    let z = 0.0;
    let mut c = auto_case(
        vec![
            ([3, 1, 1, 7], [z; 4]),
            ([1, 2, 6, 7], [z, 5.500136778965922e-5, z, z]),
            ([0, 1, 7, 3], [z; 4]),
            ([3, 3, 0, 4], [z; 4]),
            ([6, 4, 1, 4], [z, 3.3786228792926037e-11, z, z]),
        ],
        vec![(2, 4, 10)],
        0,
    );
    c.mcp = Some(0);
    let r = run(&c);
    assert!(r.is_ok(), "{r:?}");
}

/// Found by the property test once circles came back into it: eight lattice lines (four
/// jittered by up to 1e-9, one by 7.5e-5) and two circles at 1e-1, automatic size, no
/// merging: a cell side bordered one triangle only ("hanging node or gap"). Two jittered
/// lines crossed twice a hair apart on a cell side, and the leaf below was labelled by its
/// side of the 1e-10 long chord between the two crossings, whose direction is noise: one
/// region's leaves got two labels. Such chords no longer locate a neighbour's label.
#[test]
fn regression_lines_and_circles_gap() {
    let z = 0.0;
    let c = Case {
        segs: vec![
            ([4, 0, 6, 3], [z; 4]),
            ([1, 6, 0, 0], [z, -7.680928329673983e-10, z, z]),
            ([6, 1, 1, 0], [z; 4]),
            ([7, 3, 1, 0], [z; 4]),
            ([2, 0, 7, 0], [z, z, 8.302628941380101e-10, z]),
            (
                [0, 1, 2, 7],
                [7.44515650293143e-10, z, -5.054234085651784e-10, z],
            ),
            ([0, 2, 0, 1], [z, z, 7.512795178285368e-5, z]),
            ([0, 3, 0, 2], [z; 4]),
        ],
        circles: vec![(4, 1, 8), (1, 3, 2)],
        exp: -1,
        mcp: None,
        merge: 0.0,
        all_regions: false,
    };
    let r = run(&c);
    assert!(r.is_ok(), "{r:?}");
}

/// The property: a soup meshes or fails with a clean error naming the file, never a panic or
/// an internal error, and the same way twice.
fn check_soup(c: &Case, max_elements: usize) -> Result<(), TestCaseError> {
    let first = std::panic::catch_unwind(|| run_within(c, max_elements));
    prop_assert!(first.is_ok(), "panic on {c:?}");
    let first = first.unwrap();
    if let Err(e) = &first {
        prop_assert!(
            e.contains("soup.dxf"),
            "error without the file: {e} ({c:?})"
        );
        prop_assert!(!e.contains("internal error"), "internal error: {e} ({c:?})");
    }
    // deterministic
    let again = run_within(c, max_elements);
    prop_assert_eq!(first, again);
    Ok(())
}

proptest! {
    // a fixed seed: the suite draws the same 2 000 soups on every run (the large-budget
    // variant below draws new ones each time, to find more)
    #![proptest_config(ProptestConfig {
        cases: 2000,
        rng_seed: RngSeed::Fixed(0x005e_ed50_u64),
        ..ProptestConfig::default()
    })]

    /// The requirement: 2 000 random soups (self-intersecting, near-degenerate with jitters
    /// of 1e-9 and 1e-4, coincident points, scales 1e-30 to 1e29, random MCPs, merge
    /// tolerances and region modes) with an element budget of 20 000, so that every case is
    /// bounded (larger meshes are refused while the partition is built, which is a clean
    /// error); about 4 minutes in release. Each failure it finds becomes a named regression
    /// test above.
    #[test]
    fn segment_soups_mesh_or_fail_cleanly(c in case()) {
        check_soup(&c, 20_000)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    /// The same with room for meshes of up to 2 million elements, where deep automatic
    /// refinement of near-degenerate soups is meshed instead of refused (about 15 minutes
    /// in release): `cargo test --release --test pipeline_props -- --ignored`.
    #[test]
    #[ignore = "slow: the large-budget variant of segment_soups_mesh_or_fail_cleanly"]
    fn segment_soups_mesh_or_fail_cleanly_large_budget(c in case()) {
        check_soup(&c, 2_000_000)?;
    }
}
