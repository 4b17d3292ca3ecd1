//! Exact placement on small hand-made DXF files whose results are worked out by hand:
//! extrusion (0, 0, -1) (the arbitrary axis algorithm mirrors x), block base points,
//! rotation with non-uniform scale (a circle becomes an elliptic arc), mirrored inserts
//! (arcs reverse), fit-point splines under a non-uniform scale, units.

mod dxf_support;

use dxf_support::*;
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit};
use std::path::PathBuf;

fn ascii(pairs: &[(i32, &str)]) -> String {
    pairs
        .iter()
        .map(|(c, v)| format!("{c:>3}\n{v}\n"))
        .collect()
}

fn write(name: &str, units: &str, blocks: &[(i32, &str)], entities: &[(i32, &str)]) -> Drawing {
    let mut p = vec![
        (0, "SECTION"),
        (2, "HEADER"),
        (9, "$ACADVER"),
        (1, "AC1009"),
        (9, "$INSUNITS"),
        (70, units),
    ];
    p.extend([(0, "ENDSEC"), (0, "SECTION"), (2, "BLOCKS")]);
    p.extend_from_slice(blocks);
    p.extend([(0, "ENDSEC"), (0, "SECTION"), (2, "ENTITIES")]);
    p.extend_from_slice(entities);
    p.extend([(0, "ENDSEC"), (0, "EOF")]);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("dxf_geometry");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, ascii(&p)).unwrap();
    read(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn near(a: P2, b: (f64, f64)) -> bool {
    a.dist(P2::new(b.0, b.1)) < 1e-12
}

fn by_id<'a>(d: &'a Drawing, id: &str) -> Vec<&'a Curve> {
    d.curves
        .iter()
        .filter(|e| e.meta.source_id.as_deref() == Some(id))
        .map(|e| &e.curve)
        .collect()
}

#[test]
fn minus_z_extrusion_mirrors_x_and_reverses_arcs() {
    let e = [
        // ARC centre (1, 0) r 1 from 0° to 90°, normal -Z.
        (0, "ARC"),
        (5, "A1"),
        (8, "0"),
        (10, "1"),
        (20, "0"),
        (30, "0"),
        (40, "1"),
        (50, "0"),
        (51, "90"),
        (210, "0"),
        (220, "0"),
        (230, "-1"),
        // CIRCLE at OCS elevation 5, normal -Z: world Z -5.
        (0, "CIRCLE"),
        (5, "C1"),
        (8, "0"),
        (10, "3"),
        (20, "4"),
        (30, "5"),
        (40, "2"),
        (210, "0"),
        (220, "0"),
        (230, "-1"),
        // LWPOLYLINE (0,0) bulge 1 -> (2,0), normal -Z.
        (0, "LWPOLYLINE"),
        (5, "B1"),
        (8, "0"),
        (90, "2"),
        (70, "0"),
        (10, "0"),
        (20, "0"),
        (42, "1"),
        (10, "2"),
        (20, "0"),
        (210, "0"),
        (220, "0"),
        (230, "-1"),
    ];
    let d = write("minus_z.dxf", "4", &[], &e);
    assert_eq!(d.unit, LengthUnit::Millimetre);
    let arc = by_id(&d, "A1")[0];
    // OCS (2, 0) -> WCS (-2, 0); OCS (1, 1) -> WCS (-1, 1); clockwise in the world.
    assert!(
        near(arc.start(), (-2.0, 0.0)) && near(arc.end(), (-1.0, 1.0)),
        "{arc:?}"
    );
    assert!(matches!(arc, Curve::Arc(a) if a.sweep < 0.0 && near(a.center, (-1.0, 0.0))));
    let circle = by_id(&d, "C1")[0];
    assert!(matches!(circle, Curve::Arc(a) if near(a.center, (-3.0, 4.0)) && a.radius == 2.0));
    let seg = by_id(&d, "B1")[0];
    assert!(near(seg.start(), (0.0, 0.0)) && near(seg.end(), (-2.0, 0.0)));
    // Counter-clockwise in the OCS passes OCS (1, -1), world (-1, -1).
    assert!(
        seg.eval(0.5).dist(P2::new(-1.0, -1.0)) < 1e-12,
        "{:?}",
        seg.eval(0.5)
    );
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("different elevations")),
        "{:?}",
        d.report.warnings
    );
}

fn block_c() -> Vec<(i32, &'static str)> {
    vec![
        (0, "BLOCK"),
        (8, "0"),
        (2, "C"),
        (70, "0"),
        (10, "1"),
        (20, "1"),
        (30, "0"),
        (3, "C"),
        // Circle and quarter arc around the base point (1, 1).
        (0, "CIRCLE"),
        (5, "10"),
        (8, "0"),
        (62, "0"),
        (10, "1"),
        (20, "1"),
        (30, "0"),
        (40, "1"),
        (0, "ARC"),
        (5, "11"),
        (8, "0"),
        (10, "1"),
        (20, "1"),
        (30, "0"),
        (40, "1"),
        (50, "0"),
        (51, "90"),
        // A fit-point spline (no control points), in block coordinates relative to the base.
        (0, "SPLINE"),
        (5, "12"),
        (8, "0"),
        (100, "AcDbSpline"),
        (70, "8"),
        (71, "3"),
        (72, "0"),
        (73, "0"),
        (74, "4"),
        (11, "1"),
        (21, "1"),
        (31, "0"),
        (11, "2"),
        (21, "2"),
        (31, "0"),
        (11, "3"),
        (21, "1"),
        (31, "0"),
        (11, "4"),
        (21, "2"),
        (31, "0"),
        (0, "ENDBLK"),
        (8, "0"),
    ]
}

#[test]
fn rotated_non_uniform_insert_makes_elliptic_arcs() {
    let e = [
        (0, "INSERT"),
        (5, "20"),
        (8, "walls"),
        (62, "1"),
        (2, "C"),
        (10, "10"),
        (20, "0"),
        (30, "0"),
        (41, "2"),
        (42, "1"),
        (50, "90"),
    ];
    let d = write("scaled_insert.dxf", "4", &block_c(), &e);
    let circle = by_id(&d, "20/10")[0];
    let Curve::Elliptic(el) = circle else {
        panic!("{circle:?}")
    };
    // u = R90 S (1, 0) = (0, 2), v = R90 S (0, 1) = (-1, 0), centred on the insertion point.
    assert!(
        near(el.center, (10.0, 0.0)) && near(el.u, (0.0, 2.0)) && near(el.v, (-1.0, 0.0)),
        "{el:?}"
    );
    let b = circle.bbox();
    assert!(
        (b.min.x - 9.0).abs() < 1e-12 && (b.max.y - 2.0).abs() < 1e-12,
        "{b:?}"
    );
    let arc = by_id(&d, "20/11")[0];
    assert!(matches!(arc, Curve::Elliptic(_)));
    assert!(
        near(arc.start(), (10.0, 2.0)) && near(arc.end(), (9.0, 0.0)),
        "{:?} {:?}",
        arc.start(),
        arc.end()
    );
    // Block members on layer 0 take the INSERT's layer; BYBLOCK colour takes its colour.
    let meta = &d
        .curves
        .iter()
        .find(|e| e.meta.source_id.as_deref() == Some("20/10"))
        .unwrap()
        .meta;
    assert_eq!(meta.layer.as_deref(), Some("walls"));
    assert_eq!(meta.color, Some([255, 0, 0]));
    assert_eq!(meta.name.as_deref(), Some("C"));
    assert_eq!(meta.kind, "CIRCLE");
    // The fit-point spline goes through the placed fit points: block (x, y) relative to
    // the base (1, 1), scaled (2, 1), rotated 90°, moved to (10, 0).
    let s = by_id(&d, "20/12")[0];
    let place = |x: f64, y: f64| {
        let (bx, by) = (2.0 * (x - 1.0), y - 1.0);
        P2::new(10.0 - by, bx)
    };
    let fit = [
        place(1.0, 1.0),
        place(2.0, 2.0),
        place(3.0, 1.0),
        place(4.0, 2.0),
    ];
    assert!(s.start().dist(fit[0]) < 1e-12 && s.end().dist(fit[3]) < 1e-12);
    for f in &fit {
        assert!(
            s.closest(*f).1 < 1e-9,
            "fit point {f:?} is {} away",
            s.closest(*f).1
        );
    }
}

#[test]
fn mirrored_insert_reverses_arcs_and_keeps_circles() {
    let e = [
        (0, "INSERT"),
        (5, "30"),
        (8, "0"),
        (2, "C"),
        (10, "0"),
        (20, "10"),
        (30, "0"),
        (41, "-1"),
        (42, "1"),
    ];
    let d = write("mirrored_insert.dxf", "1", &block_c(), &e);
    // $INSUNITS 1: inches; everything scaled by 25.4.
    let s = 25.4;
    let circle = by_id(&d, "30/10")[0];
    assert!(
        matches!(circle, Curve::Arc(a) if near(a.center, (0.0, 10.0 * s)) && (a.radius - s).abs() < 1e-12),
        "{circle:?}"
    );
    let arc = by_id(&d, "30/11")[0];
    let Curve::Arc(a) = arc else {
        panic!("{arc:?}")
    };
    assert!(a.sweep < 0.0, "a mirror reverses the arc");
    assert!(
        near(arc.start(), (-s, 10.0 * s)) && near(arc.end(), (0.0, 11.0 * s)),
        "{:?} {:?}",
        arc.start(),
        arc.end()
    );
}

#[test]
fn nested_blocks_compose() {
    // Block D holds C inserted at (5, 0) rotated 90°; model space inserts D at (100, 0) scaled 2.
    let mut blocks = block_c();
    blocks.extend([
        (0, "BLOCK"),
        (8, "0"),
        (2, "D"),
        (70, "0"),
        (10, "0"),
        (20, "0"),
        (30, "0"),
        (3, "D"),
        (0, "INSERT"),
        (5, "40"),
        (8, "0"),
        (2, "C"),
        (10, "5"),
        (20, "0"),
        (30, "0"),
        (50, "90"),
        (0, "ENDBLK"),
        (8, "0"),
    ]);
    let e = [
        (0, "INSERT"),
        (5, "50"),
        (8, "0"),
        (2, "D"),
        (10, "100"),
        (20, "0"),
        (30, "0"),
        (41, "2"),
        (42, "2"),
    ];
    let d = write("nested.dxf", "0", &blocks, &e);
    assert_eq!(d.unit, LengthUnit::Unitless);
    let circle = by_id(&d, "50/40/10")[0];
    assert!(
        matches!(circle, Curve::Arc(a) if near(a.center, (110.0, 0.0)) && (a.radius - 2.0).abs() < 1e-12),
        "{circle:?}"
    );
    let arc = by_id(&d, "50/40/11")[0];
    // Block C's arc from (1, 0) to (0, 1) about its base, rotated 90°: (0, 1) to (-1, 0);
    // then at (5, 0) and scaled 2 about (100, 0).
    assert!(
        near(arc.start(), (110.0, 2.0)) && near(arc.end(), (108.0, 0.0)),
        "{:?} {:?}",
        arc.start(),
        arc.end()
    );
    assert_eq!(d.report.read.get("INSERT"), Some(&2));
    assert_eq!(d.report.read.get("CIRCLE"), Some(&1));
}
