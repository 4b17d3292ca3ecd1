//! Reproductions of the thesis's chapter 3 figures, and the engine's global properties:
//! determinism across thread counts, transform invariance, every 2:1 template.

mod common;
use qdconvert::check::sanity_check;
use qdconvert::model::{Loop, Use};
use qdconvert::model::{Mcp, Model, ModelBuilder};
use qdconvert::quadtree::{MergeMode, MergeOptions};
use qdconvert::triangulate::RefineOptions;
use qdconvert::{mesh_model, MeshOptions, Meshed};
use qdconvert_geom::{Affine2, Curve, P2};

fn square_loop(b: &mut ModelBuilder, x0: f64, y0: f64, s: f64) -> qdconvert::model::Loop {
    b.polygon(&[
        P2::new(x0, y0),
        P2::new(x0 + s, y0),
        P2::new(x0 + s, y0 + s),
        P2::new(x0, y0 + s),
    ])
    .0
}

/// The disk inside a box (thesis Fig. 3.5): both regions are faces.
fn disk_in_box() -> Model {
    let mut b = ModelBuilder::new();
    let outer = square_loop(&mut b, 0.0, 0.0, 1.0);
    let disk = b.circle(P2::new(0.5, 0.5), 0.3);
    b.face(outer, vec![disk.clone()]);
    b.face(disk, vec![]);
    b.build().unwrap()
}

/// Every face at `depth`, with the plain method of the thesis's figures: no merging, no
/// quality refinement.
fn uniform(depth: u8) -> MeshOptions {
    let mut o = MeshOptions::default();
    o.partition.default_face_mcp = Some(Mcp::Depth(depth));
    o.partition.merge = MergeOptions::off();
    o.refine = RefineOptions::off();
    o
}

fn run(m: &Model, o: &MeshOptions) -> Meshed {
    let r = mesh_model(m, o).unwrap();
    sanity_check(m, &r.mesh).unwrap_or_else(|e| panic!("{e}"));
    r
}

fn share_near(r: &Meshed, q: f64) -> f64 {
    let n = r
        .mesh
        .triangle_quality
        .iter()
        .filter(|&&x| (x - q).abs() < 5e-4)
        .count();
    n as f64 / r.mesh.triangles.len() as f64
}

#[test]
fn disk_in_box_uniform_levels() {
    let m = disk_in_box();
    let counts: Vec<usize> = (3..=6)
        .map(|d| run(&m, &uniform(d)).mesh.triangles.len())
        .collect();
    eprintln!("disk in box, levels 3..6: {counts:?} (thesis: 152 at 3, 2152 at 5)");
    for w in counts.windows(2) {
        let ratio = w[1] as f64 / w[0] as f64;
        assert!(
            (3.4..=4.6).contains(&ratio),
            "growth per level {ratio} from {counts:?}"
        );
    }
    for d in [3u8, 5] {
        let r = run(&m, &uniform(d));
        let common: f64 = [0.8660, 0.6928, 0.9897]
            .iter()
            .map(|&q| share_near(&r, q))
            .sum();
        let right = share_near(&r, 0.8660);
        eprintln!(
            "level {d}: {} triangles, common qualities {common:.3}, 0.866 share {right:.3}",
            r.mesh.triangles.len()
        );
        assert!(right > 0.5, "the 45-45-90 triangles dominate");
        assert!(common > if d == 3 { 0.5 } else { 0.8 });
    }
    // the 0.866 share grows with the level (thesis §3.2)
    assert!(share_near(&run(&m, &uniform(5)), 0.866) > share_near(&run(&m, &uniform(3)), 0.866));
}

#[test]
fn disk_area_converges() {
    let m = disk_in_box();
    let exact = std::f64::consts::PI * 0.09;
    let mut last = f64::INFINITY;
    for d in 3..=7u8 {
        let r = run(&m, &uniform(d));
        let area: f64 = sanity_check(&m, &r.mesh).unwrap().surface_area[&2];
        let err = (exact - area).abs() / exact;
        assert!(
            err < last,
            "level {d}: error {err} did not decrease from {last}"
        );
        last = err;
    }
    assert!(last < 2e-3, "{last}");
}

/// The square with MCP on its vertices, its edges or its face (thesis Fig. 3.8), inside a
/// larger root cell whose exterior is meshed too.
#[test]
fn square_vmcp_emcp_fmcp_ordering() {
    let build = |which: usize| {
        let mut b = ModelBuilder::new();
        let (lp, vs) = b.polygon(&[
            P2::new(0., 0.),
            P2::new(1., 0.),
            P2::new(1., 1.),
            P2::new(0., 1.),
        ]);
        let edges: Vec<_> = lp.uses.iter().map(|u| u.edge).collect();
        let f = b.face(lp, vec![]);
        match which {
            0 => vs
                .iter()
                .for_each(|&v| b.vertex_attrs(v).mcp = Some(Mcp::Depth(5))),
            1 => edges
                .iter()
                .for_each(|&e| b.edge_attrs(e).mcp = Some(Mcp::Depth(5))),
            _ => b.face_attrs(f).mcp = Some(Mcp::Depth(5)),
        }
        b.build().unwrap()
    };
    let mut o = MeshOptions {
        exterior: true,
        ..MeshOptions::default()
    };
    o.partition.margin = 0.25;
    let counts: Vec<usize> = (0..3)
        .map(|w| run(&build(w), &o).mesh.triangles.len())
        .collect();
    eprintln!("square vMCP/eMCP/fMCP: {counts:?} (thesis: 312 < 944 < 1584)");
    assert!(counts[0] < counts[1] && counts[1] < counts[2], "{counts:?}");
}

#[test]
fn identical_for_any_thread_count() {
    let m = disk_in_box();
    let o = uniform(6);
    let meshes: Vec<_> = [1usize, 2, 8]
        .iter()
        .map(|&n| common::mesh_with_threads(&m, &o, n).mesh)
        .collect();
    assert_eq!(meshes[0], meshes[1]);
    assert_eq!(meshes[0], meshes[2]);
    // and across runs
    assert_eq!(meshes[0], mesh_model(&m, &o).unwrap().mesh);
}

/// A plate with an off-centre hole, a triangular hole and an embedded slot, under an
/// affine map (curves are transformed exactly).
fn plate(map: &Affine2) -> Model {
    let mut b = ModelBuilder::new();
    let pts: Vec<P2> = [(0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (0.0, 2.0)]
        .iter()
        .map(|&(x, y)| map.apply(P2::new(x, y)))
        .collect();
    let (outer, _) = b.polygon(&pts);
    let circle = Curve::circle(P2::new(0.9, 1.1), 0.45).transform(map);
    let v = b.vertex(circle.start());
    let e = b.edge(circle, v, v);
    let hole = Loop {
        uses: vec![Use {
            edge: e,
            forward: true,
        }],
    };
    let (tri, _) =
        b.polygon(&[P2::new(2.0, 0.5), P2::new(2.6, 0.6), P2::new(2.2, 1.4)].map(|p| map.apply(p)));
    let f = b.face(outer, vec![hole, tri]);
    let a = b.vertex(map.apply(P2::new(1.7, 0.3)));
    let c = b.vertex(map.apply(P2::new(1.75, 1.7)));
    let e = b.line(a, c);
    b.face_mut(f).embedded_edges.push(e);
    b.build().unwrap()
}

#[test]
fn transform_invariance() {
    let o = uniform(5);
    let id = Affine2::IDENTITY;
    let base = run(&plate(&id), &o);
    let sig = common::signature(&base);
    let area0: f64 = sanity_check(&plate(&id), &base.mesh).unwrap().surface_area[&1];
    let cases = [
        ("translate", Affine2::translate(1234.5, -678.25), 1.0),
        (
            "rotate 90",
            Affine2 {
                m: [0.0, -1.0, 0.0, 1.0, 0.0, 0.0],
            },
            1.0,
        ),
        ("scale 1e6", Affine2::scale(1e6, 1e6), 1e6),
        ("scale 1e-6", Affine2::scale(1e-6, 1e-6), 1e-6),
    ];
    for (name, map, s) in cases {
        let m = plate(&map);
        let r = run(&m, &o);
        let sg = common::signature(&r);
        assert_eq!((sg.0, sg.1), (sig.0, sig.1), "{name}: node/triangle counts");
        let diff =
            sg.2.iter()
                .zip(&sig.2)
                .filter(|(a, b)| (*a - *b).abs() > 2)
                .count();
        eprintln!("{name}: {diff} of {} sorted qualities differ", sg.2.len());
        // nodes are the same set, mapped
        let inv = map.inverse().unwrap();
        let key = |p: P2| ((p.x * 1e7).round() as i64, (p.y * 1e7).round() as i64);
        let mut a: Vec<_> = base
            .mesh
            .nodes
            .iter()
            .map(|p| key(P2::new(p[0], p[1])))
            .collect();
        let mut b: Vec<_> = r
            .mesh
            .nodes
            .iter()
            .map(|p| key(inv.apply(P2::new(p[0], p[1]))))
            .collect();
        a.sort_unstable();
        b.sort_unstable();
        let moved = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert_eq!(moved, 0, "{name}: {moved} nodes are not the mapped nodes");
        // the quality multiset is the same (a rotated template's diagonal differs, its
        // triangles do not)
        assert_eq!(diff, 0, "{name}: qualities differ");
        let area: f64 = sanity_check(&m, &r.mesh).unwrap().surface_area[&1];
        assert!(
            (area / (s * s) - area0).abs() < 1e-9 * area0,
            "{name}: area {area} vs {area0}"
        );
    }
}

/// Every 2:1 configuration of an empty cell: the neighbours on a chosen subset of its four
/// sides are one level finer.
#[test]
fn every_balanced_template() {
    for mask in 0u32..16 {
        let mut b = ModelBuilder::new();
        let lp = square_loop(&mut b, 0.0, 0.0, 1.0);
        b.face(lp, vec![]);
        // centre cell (1,1) of the 4x4 grid; neighbours W, E, S, N
        let nbr = [
            (0.125, 0.375),
            (0.625, 0.375),
            (0.375, 0.125),
            (0.375, 0.625),
        ];
        for (k, &(x, y)) in nbr.iter().enumerate() {
            if mask & (1 << k) != 0 {
                b.refine_at(P2::new(x, y), Mcp::Depth(3));
            }
        }
        let m = b.build().unwrap();
        let r = run(&m, &uniform(2));
        // triangles inside the centre cell [0.25, 0.5]^2
        let inside: Vec<f64> = r
            .mesh
            .triangles
            .iter()
            .zip(&r.mesh.triangle_quality)
            .filter(|(t, _)| {
                let c = t.iter().fold([0.0, 0.0], |acc, &v| {
                    [
                        acc[0] + r.mesh.nodes[v as usize][0] / 3.0,
                        acc[1] + r.mesh.nodes[v as usize][1] / 3.0,
                    ]
                });
                c[0] > 0.25 && c[0] < 0.5 && c[1] > 0.25 && c[1] < 0.5
            })
            .map(|(_, &q)| q)
            .collect();
        let k = mask.count_ones() as usize;
        let expect = match k {
            0 => 2,
            1 => 3,
            _ => 4 + k,
        };
        assert_eq!(inside.len(), expect, "mask {mask:04b}");
        let allowed = [0.8660, 0.6928, 0.9897];
        for q in inside {
            assert!(
                allowed.iter().any(|&a| (q - a).abs() < 1e-4),
                "mask {mask:04b}: quality {q}"
            );
        }
    }
}

#[test]
fn removed_face_and_exterior() {
    let mut b = ModelBuilder::new();
    let outer = square_loop(&mut b, 0.0, 0.0, 2.0);
    let hole = b.circle(P2::new(1.0, 1.0), 0.5);
    b.face(outer, vec![hole.clone()]);
    let f = b.face(hole, vec![]);
    b.face_attrs(f).remove = true;
    let m = b.build().unwrap();
    let r = run(&m, &uniform(4));
    assert_eq!(r.mesh.surfaces.len(), 1);
    let mut o = uniform(4);
    o.exterior = true;
    o.partition.margin = 0.2;
    let r = run(&m, &o);
    assert_eq!(r.mesh.surfaces.len(), 2, "plate and air");
    assert!(r
        .mesh
        .physical_groups
        .iter()
        .any(|g| g.name == "exterior_boundary"));
    assert!(r.mesh.physical_groups.iter().any(|g| g.name == "exterior"));
}

/// The exponential flare piece of a Vivaldi antenna (thesis Fig. 3.17), in the bounding box
/// 113.74 × 113.74 of the thesis's flare: a straight top side, an exponential taper drawn as
/// a polyline of 96 points (the thesis's discretised flare) from the full height at the left
/// down to a tip 0.2 thick at the right, and the two straight ends. Returns the model and
/// the taper's edge; `emcp` is the MCP of the taper and the top side, the face gets 2.
fn vivaldi_flare(emcp: u8) -> (Model, qdconvert::model::EdgeId) {
    let (l, h, tip): (f64, f64, f64) = (113.74, 113.74, 0.2);
    let rate = (h / tip).ln() / l;
    let taper: Vec<P2> = (0..96)
        .map(|k| {
            let x = l * k as f64 / 95.0;
            P2::new(x, h - h * (-rate * x).exp())
        })
        .collect();
    let mut b = ModelBuilder::new();
    let v0 = b.vertex(taper[0]);
    let v1 = b.vertex(*taper.last().unwrap());
    let v2 = b.vertex(P2::new(l, h));
    let v3 = b.vertex(P2::new(0.0, h));
    let curve = b.edge(Curve::Polyline(taper), v0, v1);
    let tip_side = b.line(v1, v2);
    let top = b.line(v2, v3);
    let left = b.line(v3, v0);
    for e in [curve, top] {
        b.edge_attrs(e).mcp = Some(Mcp::Depth(emcp));
    }
    let outer = Loop {
        uses: [curve, tip_side, top, left]
            .into_iter()
            .map(|edge| Use {
                edge,
                forward: true,
            })
            .collect(),
    };
    // the air around, left out of the mesh, so that the flare's sides are not the root's
    let air = square_loop(&mut b, -8.0, -8.0, l + 16.0);
    let a = b.face(air, vec![outer.clone()]);
    b.face_attrs(a).remove = true;
    let f = b.face(outer, vec![]);
    b.face_attrs(f).mcp = Some(Mcp::Depth(2));
    (b.build().unwrap(), curve)
}

/// The flare's area: the polygon of the taper's points and the two top corners.
fn flare_area(m: &Model) -> f64 {
    let Curve::Polyline(pts) = m.edge_curve(qdconvert::model::EdgeId(0)) else {
        panic!("the taper is edge 0")
    };
    let mut poly = pts.clone();
    poly.push(P2::new(113.74, 113.74));
    poly.push(P2::new(0.0, 113.74));
    qdconvert::model::polygon_area(&poly).abs()
}

/// The share of triangles whose Q is below `q` (from the statistics' histogram of 20 bins).
fn share_below(r: &Meshed, q: f64) -> f64 {
    let h = &r.stats.quality.histogram;
    let bins = (q / 0.05).round() as usize;
    h[..bins].iter().sum::<usize>() as f64 / h.iter().sum::<usize>() as f64
}

/// Thesis §3.9, Fig. 3.24 / 3.25 in spirit: the Vivaldi flare refined by area — every
/// triangle at most 1 (`--max-area 1`, drawing units squared) or at most a tenth of its cell
/// (`--rel-area 0.1`) — has a quality histogram right of the unrefined mesh's: a smaller
/// share of triangles below Q 0.1, 0.5 and 0.6, a higher mean and smallest Q, and every
/// triangle within its bound. (Not below 0.8: the unrefined cells' right isosceles triangles
/// have Q 0.87, the refined Delaunay triangles spread over 0.6–1.) The straight sides are
/// split to `l_t` like the curves: while they were not, the flare's left side kept pieces a
/// whole cell side long (8.1 against `l_t` = 1.52 at `--max-area 1`), centroids went in
/// beside them, and 30–46 triangles ended below Q 0.05 (the smallest 0.006), against 11
/// without refinement.
#[test]
fn vivaldi_flare_refined_by_area_shifts_the_histogram_right() {
    let (m, _) = vivaldi_flare(6);
    let plain = MeshOptions {
        refine: RefineOptions::off(),
        ..Default::default()
    };
    let unrefined = run(&m, &plain);
    for (max_area, rel_area) in [(Some(1.0), None), (None, Some(0.1))] {
        let mut o = MeshOptions::default();
        o.refine.max_area = max_area;
        o.refine.rel_area = rel_area;
        let r = run(&m, &o);
        assert_eq!(
            r.stats.refine.left_above_area, 0,
            "{max_area:?} {rel_area:?}"
        );
        if let Some(a) = max_area {
            let big = common::largest_triangle(&r.mesh);
            assert!(big <= a * (1.0 + 1e-9), "largest triangle {big}");
        }
        assert!(r.mesh.triangles.len() > unrefined.mesh.triangles.len());
        for q in [0.1, 0.5, 0.6] {
            let (before, after) = (share_below(&unrefined, q), share_below(&r, q));
            assert!(
                after < before,
                "{max_area:?} {rel_area:?}: below Q {q} {after:.4} after, {before:.4} before"
            );
        }
        assert!(
            r.stats.quality.q_min > unrefined.stats.quality.q_min,
            "{max_area:?} {rel_area:?}: smallest Q {} against {}",
            r.stats.quality.q_min,
            unrefined.stats.quality.q_min
        );
        assert!(
            r.stats.quality.q_mean > unrefined.stats.quality.q_mean,
            "{max_area:?} {rel_area:?}: mean Q {} against {}",
            r.stats.quality.q_mean,
            unrefined.stats.quality.q_mean
        );
    }
}

/// Thesis §3.5, Fig. 3.18: merging at m_t = 0.2 made the flare two shapes where its tip is
/// thinner than the cells (eMCP 4: the sampled points on both sides of the tip merged to the
/// same lattice nodes), and a finer eMCP (6) recovered it. Here a lattice node takes at most
/// one boundary node and every merge keeps the cells around it valid, so the tip cannot be
/// pinched: the flare is one piece with the model's area at both eMCPs, in the thesis's snap
/// mode as in the warp mode (the full checker, topology included, passes). With the taper's
/// own merge tolerance at 0 (Fig. 3.20 (b): conductor edges do not merge) its nodes stay on
/// the taper even in snap mode.
#[test]
fn vivaldi_flare_stays_one_piece_when_merged() {
    for mode in [MergeMode::Snap, MergeMode::Warp] {
        for emcp in [4, 6] {
            let (m, _) = vivaldi_flare(emcp);
            let mut o = MeshOptions::default();
            o.partition.merge = MergeOptions {
                mode,
                tolerance: 0.2,
            };
            o.check = true;
            let r = run(&m, &o);
            let area = flare_area(&m);
            let meshed: f64 = r
                .mesh
                .triangles
                .iter()
                .map(|t| {
                    let p = t
                        .map(|v| P2::new(r.mesh.nodes[v as usize][0], r.mesh.nodes[v as usize][1]));
                    qdconvert::geometry::tri_area(p[0], p[1], p[2])
                })
                .sum();
            assert!(
                (meshed - area).abs() < 0.01 * area,
                "{mode:?} eMCP {emcp}: meshed {meshed} vs the flare's {area}"
            );
            assert!(
                r.stats.merge.merged > 0,
                "{mode:?} eMCP {emcp}: {:?}",
                r.stats.merge
            );
        }
    }
    // the taper's merge tolerance 0: every node on it stays on the curve in snap mode,
    // where with 0.2 some moved onto lattice nodes
    let snap = |m: &Model| {
        let mut o = MeshOptions::default();
        o.partition.merge = MergeOptions {
            mode: MergeMode::Snap,
            tolerance: 0.2,
        };
        run(m, &o)
    };
    let (mut m, curve) = vivaldi_flare(4);
    assert!(
        off_taper(&m, &snap(&m)) > 0,
        "snap merging moved no taper node"
    );
    m.edges[curve.0 as usize].attrs.merge_tol = Some(0.0);
    assert_eq!(off_taper(&m, &snap(&m)), 0);
}

/// Nodes of the taper's line elements (curve tags follow the edges' order: the taper, edge
/// 0, is curve 1) farther than 1e-9 of the flare's size from it.
fn off_taper(m: &Model, r: &Meshed) -> usize {
    let c = m.edge_curve(qdconvert::model::EdgeId(0));
    let nodes: std::collections::BTreeSet<u32> = r
        .mesh
        .lines
        .iter()
        .zip(&r.mesh.line_curve)
        .filter(|(_, &t)| t == 1)
        .flat_map(|(l, _)| [l[0], l[1]])
        .collect();
    assert!(!nodes.is_empty(), "no line elements on the taper");
    nodes
        .into_iter()
        .filter(|&n| {
            let p = P2::new(r.mesh.nodes[n as usize][0], r.mesh.nodes[n as usize][1]);
            c.closest(p).1 > 1e-9 * 113.74
        })
        .count()
}
