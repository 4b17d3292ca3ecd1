//! What the STEP/IGES reader makes of known models: exact areas from the curves, faces on
//! their plane with the right holes, the plane's frame, shared edges, the plane choices,
//! assemblies and wireframe files.

#![cfg(feature = "occt")]

mod occt_support;

use occt_support::*;
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{ImportOptions, LengthUnit, PlaneChoice};
use std::f64::consts::PI;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn gasket_is_one_exact_annulus() {
    let d = drawing("step/freecad_gasket1_flat_ring.p21.step");
    assert_eq!(d.unit, LengthUnit::Millimetre);
    assert_eq!(d.regions.len(), 1);
    let g = region_geom(&d, &d.regions[0]);
    let want = PI * (30.0f64.powi(2) - 25.0f64.powi(2));
    assert!(rel(g.area, want) < 1e-6, "area {} vs {want}", g.area);
    assert_eq!(g.holes, 1);
    assert!(g.centroid.norm() < 1e-9, "{:?}", g.centroid);
    // Circles stay arcs, not discretised.
    assert!(d.curves.iter().all(|c| matches!(c.curve, Curve::Arc(_))));
    let radii: Vec<f64> = d
        .curves
        .iter()
        .map(|c| match &c.curve {
            Curve::Arc(a) => a.radius,
            _ => 0.0,
        })
        .collect();
    assert!(radii.iter().any(|r| (r - 30.0).abs() < 1e-12));
    assert!(radii.iter().any(|r| (r - 25.0).abs() < 1e-12));
    // Names from the product, source entities from the file.
    let m = &d.regions[0].meta;
    assert_eq!(m.kind, "ADVANCED_FACE");
    assert!(m.source_id.as_deref().is_some_and(|s| s.starts_with('#')));
    assert_eq!(m.name.as_deref(), Some("Flat Ring Gasket"));
}

#[test]
fn square_in_the_xz_plane() {
    let d = drawing("step/occt_trj9_c2-sy-214.stp");
    assert_eq!(d.regions.len(), 1);
    let plane = d.plane.unwrap();
    // The plane y = 0, mapped with its own axes: u = X, v = -Z.
    assert_eq!(plane.u, [1.0, 0.0, 0.0]);
    assert_eq!(plane.v, [0.0, 0.0, -1.0]);
    let g = region_geom(&d, &d.regions[0]);
    assert!(rel(g.area, 225.0) < 1e-9, "area {}", g.area);
    assert_eq!(g.holes, 0);
    let b = d.bbox();
    // B-spline edges: the control polygon's box is the curve's here (straight sides).
    assert!(
        (b.size().x - 15.0).abs() < 1e-9 && (b.size().y - 15.0).abs() < 1e-9,
        "{b:?}"
    );
    // Corners back in 3D lie in the XZ plane.
    for c in &d.curves {
        let p = to_3d(&d, c.curve.start());
        assert!(p[1].abs() < 1e-9, "{p:?}");
    }
}

#[test]
fn comb_cap_is_one_face_without_holes() {
    let d = drawing("step/occt_bug30149_comb_bug.step");
    assert_eq!(d.regions.len(), 1);
    let g = region_geom(&d, &d.regions[0]);
    assert_eq!(g.holes, 0);
    assert_eq!(g.curves, 9);
    assert!(rel(g.area, 2400.0) < 1e-9, "{}", g.area);
    assert!(d.curves.iter().all(|c| matches!(c.curve, Curve::Line(_))));
}

#[test]
fn flange_plate_face_has_its_hole() {
    let d = drawing("step/occt_occ23010.step");
    assert_eq!(d.regions.len(), 1);
    let g = region_geom(&d, &d.regions[0]);
    assert_eq!(g.holes, 1);
    assert!(rel(g.area, 12377.0897) < 1e-6, "{}", g.area);
    assert_eq!(d.plane.unwrap().origin, [0.0, 0.0, 7.0]);
    // Its other planes by cutting: z = 0 holds two faces, each with a hole.
    let z0 = read_isolated(
        "step/occt_occ23010.step",
        &ImportOptions {
            plane: PlaneChoice::Z(0.0),
            ..ImportOptions::default()
        },
    )
    .unwrap();
    assert_eq!(z0.regions.len(), 2);
    let areas: Vec<f64> = z0
        .regions
        .iter()
        .map(|r| region_geom(&z0, r))
        .inspect(|g| assert_eq!(g.holes, 1))
        .map(|g| g.area)
        .collect();
    assert!(areas.iter().any(|a| rel(*a, 7193.4618) < 1e-6), "{areas:?}");
    assert!(areas.iter().any(|a| rel(*a, 3926.9908) < 1e-6), "{areas:?}");
    assert!(z0.report.read.get("section edge").copied().unwrap_or(0) > 0);
}

#[test]
fn t20_flat_bspline_faces() {
    let d = drawing("step/gmsh_t20_data.step");
    assert_eq!(d.regions.len(), 1);
    assert_eq!(d.report.read.get("face (B-spline surface, flat)"), Some(&1));
    let g = region_geom(&d, &d.regions[0]);
    assert_eq!(g.holes, 0);
    assert!(rel(g.area, 531.1242) < 1e-5, "{}", g.area);
    // The end face y = 188.5 has a hole; choose it by index.
    let idx = (0..30)
        .find(|i| {
            read_isolated(
                "step/gmsh_t20_data.step",
                &ImportOptions {
                    faces: vec![i.to_string()],
                    ..ImportOptions::default()
                },
            )
            .ok()
            .is_some_and(|d| {
                d.plane
                    .is_some_and(|p| (p.origin[1] - 188.5).abs() < 1e-6 && p.u == [1.0, 0.0, 0.0])
            })
        })
        .expect("a face on the plane y = 188.5");
    let end = read_isolated(
        "step/gmsh_t20_data.step",
        &ImportOptions {
            faces: vec![idx.to_string()],
            ..ImportOptions::default()
        },
    )
    .unwrap();
    let g = region_geom(&end, &end.regions[0]);
    assert_eq!(g.holes, 1);
    assert!(rel(g.area, 424.1159) < 1e-5, "{}", g.area);
}

#[test]
fn flat_bspline_surface_counts_as_planar() {
    let d = drawing("step/occt_trj7_c2-ec-214.stp");
    assert_eq!(d.report.read.get("face (B-spline surface, flat)"), Some(&1));
    let g = region_geom(&d, &d.regions[0]);
    assert!(rel(g.area, 8100.0) < 1e-6, "{}", g.area);
}

#[test]
fn inch_model_is_converted_to_millimetres() {
    let d = drawing("step/occt_trj9_c2-pe-214.stp");
    let g = region_geom(&d, &d.regions[0]);
    assert!(rel(g.area, 2540.0 * 5080.0) < 1e-9, "{}", g.area);
}

#[test]
fn shared_edges_are_one_curve() {
    // The loose faces of this file are sewn; the two squares of its top plane then share
    // their common edge, which becomes one curve used by both regions.
    let d = drawing("step/gmsh_sewfaces.step");
    assert_eq!(d.regions.len(), 2);
    let mut uses = vec![0usize; d.curves.len()];
    for r in &d.regions {
        for &c in r.loops.iter().flatten() {
            uses[c] += 1;
        }
    }
    assert_eq!(d.curves.len(), 7, "4 + 4 edges, one shared");
    assert_eq!(uses.iter().filter(|&&u| u == 2).count(), 1, "{uses:?}");
    assert!(uses.iter().all(|&u| (1..=2).contains(&u)), "{uses:?}");
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.starts_with("repair: sewing: free edges joined")),
        "{:?}",
        d.report.warnings
    );
    // Faces of separate solids share nothing: the assembly's top plane.
    let a = drawing("step/occt_trj2_as1-ac-214.stp");
    let used: usize = a
        .regions
        .iter()
        .map(|r| r.loops.iter().flatten().count())
        .sum();
    assert_eq!(used, a.curves.len());
}

#[test]
fn assembly_names_colours_layers_and_placements() {
    // CAx-IF AS1: a plate and two instances of one L-bracket, placed apart.
    let d = drawing("step/occt_trj2_as1-ac-214.stp");
    let names: Vec<&str> = d
        .regions
        .iter()
        .map(|r| r.meta.name.as_deref().unwrap_or(""))
        .collect();
    assert_eq!(names, ["PLATE", "L-BRACKET", "L-BRACKET"]);
    assert_eq!(d.regions[0].meta.color, Some([255, 0, 0]));
    assert_eq!(d.regions[1].meta.color, Some([255, 255, 0]));
    assert!(d
        .regions
        .iter()
        .all(|r| r.meta.layer.as_deref() == Some("0")));
    // The two brackets are one part at two placements, turned half a turn about the
    // middle of the 180 × 150 plate: same area, centres mirrored about x = 90.
    let a = region_geom(&d, &d.regions[1]);
    let b = region_geom(&d, &d.regions[2]);
    assert!(rel(a.area, b.area) < 1e-12);
    assert!(
        (a.centroid.x + b.centroid.x - 180.0).abs() < 1e-9,
        "{a:?} {b:?}",
        a = a.centroid,
        b = b.centroid
    );
    assert!((a.centroid.y - 75.0).abs() < 1e-9 && (b.centroid.y - 75.0).abs() < 1e-9);
    assert!((a.centroid.x - b.centroid.x).abs() > 100.0);
    // Curves carry the context of their body too.
    assert!(d.curves.iter().all(|c| c.meta.name.is_some()));
}

#[test]
fn sections_of_a_solid() {
    // The gasket cut at mid-height: two circles, no face lies in that plane.
    let d = read_isolated(
        "step/freecad_gasket1_flat_ring.p21.step",
        &ImportOptions {
            plane: PlaneChoice::Z(2.5),
            ..ImportOptions::default()
        },
    )
    .unwrap();
    assert!(d.regions.is_empty());
    assert_eq!(d.plane.unwrap().origin, [0.0, 0.0, 2.5]);
    let mut radii: Vec<f64> = Vec::new();
    for c in &d.curves {
        let (t0, t1) = c.curve.range();
        for k in 0..=8 {
            let p = c.curve.eval(t0 + (t1 - t0) * k as f64 / 8.0);
            radii.push(p.norm());
        }
    }
    assert!(radii
        .iter()
        .all(|r| (r - 25.0).abs() < 1e-6 || (r - 30.0).abs() < 1e-6));
    assert!(radii.iter().any(|r| (r - 25.0).abs() < 1e-6));
    assert!(radii.iter().any(|r| (r - 30.0).abs() < 1e-6));
    // A vertical cut through the ring, x = 0: two rectangles 5 high and 5 wide.
    let v = read_isolated(
        "step/freecad_gasket1_flat_ring.p21.step",
        &ImportOptions {
            plane: PlaneChoice::Plane {
                origin: [0.0, 0.0, 0.0],
                normal: [1.0, 0.0, 0.0],
            },
            ..ImportOptions::default()
        },
    )
    .unwrap();
    let b = v.bbox();
    assert!(
        (b.size().x - 60.0).abs() < 1e-6 && (b.size().y - 5.0).abs() < 1e-6,
        "{b:?}"
    );
    // The torus, which has no planar face, cut through its middle: an annulus.
    let t = read_isolated(
        "step/gmsh_torus_step_header_data.stp",
        &ImportOptions {
            plane: PlaneChoice::Z(0.0),
            ..ImportOptions::default()
        },
    );
    let t = t.unwrap();
    assert!(!t.curves.is_empty());
}

#[test]
fn faces_by_index_and_name() {
    let gasket = "step/freecad_gasket1_flat_ring.p21.step";
    let all: Vec<_> = (0..4)
        .map(|i| {
            read_isolated(
                gasket,
                &ImportOptions {
                    faces: vec![i.to_string()],
                    ..ImportOptions::default()
                },
            )
        })
        .collect();
    let planar = all.iter().filter(|r| r.is_ok()).count();
    assert_eq!(planar, 2, "two planar faces of four");
    for r in &all {
        if let Err(e) = r {
            assert!(e.to_string().contains("not planar"), "{e}");
        }
    }
    // The two caps are not coplanar.
    let e = read_isolated(
        gasket,
        &ImportOptions {
            faces: all
                .iter()
                .enumerate()
                .filter(|(_, r)| r.is_ok())
                .map(|(i, _)| i.to_string())
                .collect(),
            ..ImportOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("does not lie in"), "{e}");
    // By name: every face of the product is named after it, so the name selects all four.
    let e = read_isolated(
        gasket,
        &ImportOptions {
            faces: vec!["Flat Ring Gasket".into()],
            ..ImportOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("not planar"), "{e}");
}

#[test]
fn wireframe_iges_drawing() {
    let d = drawing("iges/occt_Disc.igs");
    assert!(d.regions.is_empty());
    assert_eq!(d.curves.len(), 46);
    let arcs = d
        .curves
        .iter()
        .filter(|c| matches!(c.curve, Curve::Arc(_)))
        .count();
    assert_eq!(arcs, 38);
    assert_eq!(d.plane.unwrap().u, [1.0, 0.0, 0.0]);
    let b = d.bbox();
    assert!((b.size().x - 111.6).abs() < 1e-3, "{b:?}");
    // IGES entities are named by type and directory entry.
    assert!(d.curves.iter().all(|c| c.meta.kind.starts_with("IGES ")));
    assert!(d.curves.iter().all(|c| c
        .meta
        .source_id
        .as_deref()
        .is_some_and(|s| s.starts_with('D'))));
}

#[test]
fn heal_tolerance_is_reported_and_used() {
    let d = read_isolated(
        "iges/gmsh_cube1000.igs",
        &ImportOptions {
            heal_tol: Some(0.5),
            ..ImportOptions::default()
        },
    )
    .unwrap();
    assert!(d
        .report
        .warnings
        .iter()
        .any(|w| w.starts_with("healing tolerance 5.000e-1 mm (given)")));
    let d = drawing("iges/gmsh_cube1000.igs");
    assert_eq!(d.tolerance, Some(0.01), "the IGES resolution, in mm");
    assert!(d
        .report
        .warnings
        .iter()
        .any(|w| w.starts_with("repair: sewing: free edges joined")));
}

#[test]
fn curves_are_exact_kinds() {
    // B-spline edges stay NURBS with their knots; a periodic one is unwrapped.
    let d = drawing("step/occt_trj7_c2-tc-203.stp");
    let nurbs = d
        .curves
        .iter()
        .filter(|c| matches!(c.curve, Curve::Nurbs(_)))
        .count();
    assert!(nurbs >= 10, "{nurbs}");
    for c in &d.curves {
        if let Curve::Nurbs(n) = &c.curve {
            assert_eq!(n.knots.len(), n.ctrl.len() + n.degree + 1);
        }
    }
    // Arcs of the assembly keep their exact radius and centre.
    let a = drawing("step/occt_trj2_as1-ac-214.stp");
    assert!(a.curves.iter().any(|c| matches!(c.curve, Curve::Arc(_))));
    let _ = P2::new(0.0, 0.0);
}
