//! The healing builder on small drawings built in code: each case is a defect CAD files
//! have (gaps, overlaps, T-junctions, crossings, near-closed loops, stray curves) or a face
//! rule (nesting, regions by fill rule, layers), with the model and report it must give.

use qdconvert::heal::{heal, ActionKind, Cause, HealError, HealOptions, Healed, RegionMode};
use qdconvert::model::{Model, Side};
use qdconvert_geom::{Affine2, Curve, P2};
use qdconvert_importers::{Drawing, FillRule, LengthUnit, Meta, PointEntity, Region};
use std::f64::consts::{PI, TAU};

fn p(x: f64, y: f64) -> P2 {
    P2::new(x, y)
}

fn meta(kind: &str, d: &Drawing, layer: Option<&str>) -> Meta {
    let mut m = Meta::new(kind, Some(format!("{:X}", d.curves.len() + 1)));
    m.layer = layer.map(str::to_string);
    m
}

fn line(d: &mut Drawing, a: P2, b: P2) -> usize {
    let m = meta("LINE", d, None);
    d.add_curve(Curve::line(a, b), m)
}

fn line_on(d: &mut Drawing, a: P2, b: P2, layer: &str) -> usize {
    let m = meta("LINE", d, Some(layer));
    d.add_curve(Curve::line(a, b), m)
}

/// A closed polygon of separate LINE entities.
fn polygon(d: &mut Drawing, pts: &[P2]) -> Vec<usize> {
    (0..pts.len())
        .map(|i| line(d, pts[i], pts[(i + 1) % pts.len()]))
        .collect()
}

fn rect(d: &mut Drawing, x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<usize> {
    polygon(d, &[p(x0, y0), p(x1, y0), p(x1, y1), p(x0, y1)])
}

fn circle(d: &mut Drawing, c: P2, r: f64) -> usize {
    let m = meta("CIRCLE", d, None);
    d.add_curve(Curve::circle(c, r), m)
}

fn circle_on(d: &mut Drawing, c: P2, r: f64, layer: &str) -> usize {
    let m = meta("CIRCLE", d, Some(layer));
    d.add_curve(Curve::circle(c, r), m)
}

fn drawing() -> Drawing {
    Drawing::new("case.dxf", LengthUnit::Millimetre)
}

fn healed(d: &Drawing) -> Healed {
    healed_with(d, &HealOptions::default())
}

fn healed_with(d: &Drawing, o: &HealOptions) -> Healed {
    match heal(d, o) {
        Ok(h) => h,
        Err(e) => panic!("heal failed: {e}"),
    }
}

/// Edges with a face on both sides.
fn shared_edges(m: &Model) -> usize {
    m.sides
        .iter()
        .filter(|s| matches!(s, [Side::Face(a), Side::Face(b)] if a != b))
        .count()
}

fn holes(m: &Model) -> Vec<usize> {
    m.faces.iter().map(|f| f.holes.len()).collect()
}

fn count(h: &Healed, kind: ActionKind, cause: Cause) -> usize {
    h.report
        .actions
        .iter()
        .filter(|a| a.kind == kind && a.cause == cause)
        .count()
}

#[test]
fn two_squares_with_a_gap_share_an_edge() {
    // thesis §1.3, Fig. 1.5 and §3.7, Fig. 3.21: two squares meant to touch; the CAD tool
    // left the right square 1e-7 off (tolerance here 1e-6 of the 2.2 extent)
    let g = 1e-7;
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 1.0, 1.0);
    rect(&mut d, 1.0 + g, 0.0, 2.0 + g, 1.0);
    let h = healed(&d);
    let m = &h.model;
    assert_eq!(m.faces.len(), 2, "{}", h.report.summary());
    assert_eq!(m.edges.len(), 7);
    assert_eq!(m.vertices.len(), 6);
    assert_eq!(shared_edges(m), 1);
    // the second corner snap closes the loop the first one started
    assert_eq!(count(&h, ActionKind::Snap, Cause::Endpoints), 1);
    assert_eq!(count(&h, ActionKind::Closure, Cause::Endpoints), 1);
    assert_eq!(count(&h, ActionKind::Merge, Cause::Duplicate), 1);
    assert!(h
        .report
        .actions
        .iter()
        .filter(|a| a.kind == ActionKind::Snap)
        .all(|a| (a.distance - g).abs() < 1e-12));
}

#[test]
fn two_squares_one_vertex_off_share_an_edge() {
    // Fig. 1.5: only the bottom-right vertex of the left square misses the bottom-left vertex
    // of the right square, and the touching edges are not quite collinear
    let mut d = drawing();
    polygon(
        &mut d,
        &[p(0., 0.), p(1.0 + 3e-7, -2e-7), p(1., 1.), p(0., 1.)],
    );
    rect(&mut d, 1.0, 0.0, 2.0, 1.0);
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 2, "{}", h.report.summary());
    assert_eq!(h.model.edges.len(), 7);
    assert_eq!(shared_edges(&h.model), 1);
}

#[test]
fn squares_touching_along_part_of_an_edge() {
    // the right square is shorter and offset: its left edge lies on part of the left
    // square's right edge, with a 1e-7 gap (T-junctions at both of its corners)
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 1.0, 2.0);
    rect(&mut d, 1.0 + 1e-7, 0.5, 2.0, 1.5);
    let h = healed(&d);
    let m = &h.model;
    assert_eq!(m.faces.len(), 2, "{}", h.report.summary());
    assert_eq!(shared_edges(m), 1);
    // left square's right side split in three, the middle piece shared
    assert_eq!(m.edges.len(), 4 + 2 + 3);
    assert!(
        count(&h, ActionKind::Snap, Cause::OntoCurve)
            + count(&h, ActionKind::Closure, Cause::OntoCurve)
            >= 2
    );
}

#[test]
fn plate_with_round_holes() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 10.0, 4.0);
    for i in 0..4 {
        circle(&mut d, p(1.5 + 2.3 * i as f64, 2.0), 0.5 + 0.1 * i as f64);
    }
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 1);
    assert_eq!(holes(&h.model), vec![4]);
    assert_eq!(h.report.counts.holes, 4);
}

#[test]
fn island_in_a_hole_is_material() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 10.0, 10.0);
    circle(&mut d, p(5.0, 5.0), 3.0);
    rect(&mut d, 4.0, 4.0, 6.0, 6.0);
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 2);
    let mut hs = holes(&h.model);
    hs.sort();
    assert_eq!(hs, vec![0, 1]);
    assert_eq!(shared_edges(&h.model), 0);
}

#[test]
fn all_regions_disk_in_a_box() {
    // thesis §3, Fig. 3.5: a disk inside a box, both meshed
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 4.0, 4.0);
    circle(&mut d, p(2.0, 2.0), 1.0);
    let o = HealOptions {
        region_mode: RegionMode::All,
        ..HealOptions::default()
    };
    let h = healed_with(&d, &o);
    assert_eq!(h.model.faces.len(), 2);
    assert_eq!(shared_edges(&h.model), 1, "the circle is shared");
    let mut hs = holes(&h.model);
    hs.sort();
    assert_eq!(hs, vec![0, 1]);
    // the default mode makes the disk a hole
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 1);
    assert_eq!(holes(&h.model), vec![1]);
}

#[test]
fn duplicate_and_overlapping_lines_become_one_edge() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 2.0, 1.0);
    line(&mut d, p(0., 0.), p(2., 0.)); // the bottom again
    line(&mut d, p(2., 0.), p(0., 0.)); // and reversed
    line(&mut d, p(0.5, 0.), p(1.5, 0.)); // a piece of it
    line(&mut d, p(1.0, 1.0), p(2.5, 1.0)); // overlapping the top, sticking out
    let h = healed(&d);
    let m = &h.model;
    assert_eq!(m.faces.len(), 1);
    // bottom: 0-0.5-1.5-2, top: 0-1-2, sides: 2; the stub beyond x = 2 is outside the face
    assert_eq!(m.edges.len(), 3 + 2 + 2, "{}", h.report.summary());
    assert!(count(&h, ActionKind::Merge, Cause::Duplicate) >= 4);
    assert_eq!(count(&h, ActionKind::Drop, Cause::OutsideFaces), 1);
}

#[test]
fn t_junction_splits() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 2.0, 1.0);
    // from the middle of the bottom to the middle of the top, ending 1e-8 short
    line(&mut d, p(1.0, 0.0), p(1.0, 1.0 - 1e-8));
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 2, "{}", h.report.summary());
    assert_eq!(h.model.edges.len(), 7);
    assert_eq!(shared_edges(&h.model), 1);
    assert_eq!(count(&h, ActionKind::Split, Cause::Junction), 2);
}

#[test]
fn crossing_lines_split_into_four() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 4.0, 4.0);
    line(&mut d, p(1.0, 1.0), p(3.0, 3.0));
    line(&mut d, p(1.0, 3.0), p(3.0, 1.0));
    let h = healed(&d);
    let m = &h.model;
    assert_eq!(m.faces.len(), 1);
    assert_eq!(m.faces[0].embedded_edges.len(), 4);
    assert_eq!(m.edges.len(), 8);
    assert_eq!(count(&h, ActionKind::Split, Cause::Crossing), 1);
    let x = m
        .vertices
        .iter()
        .filter(|v| v.pos.dist(p(2.0, 2.0)) < 1e-12)
        .count();
    assert_eq!(x, 1);
    // diagonals corner to corner cut the square into four faces
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 4.0, 4.0);
    line(&mut d, p(0.0, 0.0), p(4.0, 4.0));
    line(&mut d, p(0.0, 4.0), p(4.0, 0.0));
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 4);
    assert_eq!(shared_edges(&h.model), 4);
}

#[test]
fn near_closed_loop_is_closed_by_snapping() {
    let mut d = drawing();
    let s = 10.0;
    let gap = 1e-7 * s;
    polygon(&mut d, &[p(0., 0.), p(s, 0.), p(s, s), p(0., s)]);
    // open the loop: move the start of the first line
    d.curves[0].curve = Curve::line(p(gap, 0.0), p(s, 0.0));
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 1);
    assert_eq!(h.model.edges.len(), 4, "snapped, no tiny closing edge");
    let closures: Vec<_> = h.report.of_kind(ActionKind::Closure).collect();
    assert_eq!(closures.len(), 1);
    assert!((closures[0].distance - gap).abs() < 1e-15);
    // a near-closed arc becomes a circle
    let mut d = drawing();
    let m = meta("ARC", &d, None);
    d.add_curve(Curve::arc(p(0., 0.), 1.0, 0.3, TAU - 1e-7), m);
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 1);
    assert_eq!(h.model.edges.len(), 1);
    assert_eq!(h.report.of_kind(ActionKind::Closure).count(), 1);
}

#[test]
fn wide_gap_between_short_curves_is_bridged() {
    // a square whose corner at the origin is two short stubs that stop 0.14 apart: neither
    // stub can stretch that far (a quarter of its length), so a straight edge closes the gap
    let mut d = drawing();
    line(&mut d, p(0.3, 0.0), p(10., 0.));
    line(&mut d, p(10., 0.), p(10., 10.));
    line(&mut d, p(10., 10.), p(0., 10.));
    line(&mut d, p(0., 10.), p(0., 0.3));
    line(&mut d, p(0., 0.3), p(0., 0.1));
    line(&mut d, p(0.1, 0.0), p(0.3, 0.0));
    let o = HealOptions {
        gap: Some(0.2),
        ..HealOptions::default()
    };
    let h = healed_with(&d, &o);
    assert_eq!(h.model.faces.len(), 1, "{}", h.report.summary());
    assert_eq!(
        count(&h, ActionKind::Closure, Cause::Bridge),
        1,
        "{}",
        h.report.to_json().unwrap()
    );
    assert_eq!(h.model.edges.len(), 7);
    let bridge = h
        .model
        .edges
        .iter()
        .find(|e| e.origin.sources.iter().any(|s| s.starts_with("BRIDGE")))
        .unwrap();
    assert_eq!(bridge.origin.sources.len(), 1);
    // a long curve absorbs the same gap: its end moves, no new edge
    let mut d = drawing();
    line(&mut d, p(0.1, 0.0), p(10., 0.));
    line(&mut d, p(10., 0.), p(10., 10.));
    line(&mut d, p(10., 10.), p(0., 10.));
    line(&mut d, p(0., 10.), p(0., 0.1));
    let h = healed_with(&d, &o);
    assert_eq!(h.model.edges.len(), 4);
    assert_eq!(count(&h, ActionKind::Closure, Cause::Gap), 1);
}

#[test]
fn dangling_line_inside_is_embedded_outside_is_dropped() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 4.0, 4.0);
    line(&mut d, p(1.0, 1.0), p(3.0, 2.0)); // free inside
    line(&mut d, p(4.0, 2.0), p(3.0, 3.0)); // attached to the right side, pointing in
    line(&mut d, p(6.0, 0.0), p(7.0, 1.0)); // outside
    let mut pt = Meta::new("POINT", Some("P1".into()));
    pt.layer = Some("marks".into());
    d.points.push(PointEntity {
        at: p(2.0, 3.0),
        meta: pt,
    });
    d.points.push(PointEntity {
        at: p(9.0, 9.0),
        meta: Meta::new("POINT", Some("P2".into())),
    });
    let h = healed(&d);
    let m = &h.model;
    assert_eq!(m.faces.len(), 1);
    assert_eq!(m.faces[0].embedded_edges.len(), 2);
    assert_eq!(m.faces[0].holes.len(), 0);
    assert_eq!(m.faces[0].embedded_vertices.len(), 1);
    let v = m.faces[0].embedded_vertices[0];
    assert_eq!(
        m.vertices[v.0 as usize].origin.layer.as_deref(),
        Some("marks")
    );
    let dropped: Vec<_> = h.report.with_cause(Cause::OutsideFaces).collect();
    assert_eq!(dropped.len(), 1);
    assert_eq!(dropped[0].sources, vec!["LINE #7".to_string()]);
    assert_eq!(h.report.with_cause(Cause::IsolatedPoint).count(), 1);
}

#[test]
fn hatch_on_top_of_lines_gives_one_face() {
    let mut d = drawing();
    let pts = [p(0., 0.), p(3., 0.), p(3., 2.), p(0., 2.)];
    polygon(&mut d, &pts);
    let mut lp = Vec::new();
    for i in 0..4 {
        let mut m = Meta::new("HATCH", Some("1A".into()));
        m.layer = Some("hatch".into());
        // the hatch boundary runs the other way and is off by float noise
        let (a, b) = (pts[(i + 1) % 4], pts[i]);
        lp.push(d.add_curve(Curve::line(a + p(1e-13, 0.0), b), m));
    }
    let mut rm = Meta::new("HATCH", Some("1A".into()));
    rm.layer = Some("hatch".into());
    d.regions.push(Region {
        loops: vec![lp],
        fill_rule: FillRule::EvenOdd,
        meta: rm,
    });
    let h = healed(&d);
    let m = &h.model;
    assert_eq!(m.faces.len(), 1);
    assert_eq!(m.edges.len(), 4, "no duplicate edges");
    assert_eq!(m.faces[0].origin.layer.as_deref(), Some("hatch"));
    assert_eq!(m.faces[0].origin.sources, vec!["HATCH #1A".to_string()]);
    for e in &m.edges {
        assert_eq!(e.origin.sources.len(), 2, "{:?}", e.origin);
    }
}

fn star(d: &mut Drawing, rule: FillRule) {
    let pts: Vec<P2> = (0..5)
        .map(|i| {
            let a = PI / 2.0 + i as f64 * 4.0 * PI / 5.0;
            p(a.cos() * 10.0, a.sin() * 10.0)
        })
        .collect();
    let lp = polygon(d, &pts);
    d.regions.push(Region {
        loops: vec![lp],
        fill_rule: rule,
        meta: Meta::new("path", Some("star".into())),
    });
}

#[test]
fn self_overlapping_star_by_fill_rule() {
    let mut d = drawing();
    star(&mut d, FillRule::EvenOdd);
    let h = healed(&d);
    assert_eq!(
        h.model.faces.len(),
        5,
        "even-odd: the five points, not the pentagon"
    );
    assert_eq!(shared_edges(&h.model), 0);
    assert_eq!(count(&h, ActionKind::Split, Cause::Crossing), 5);
    let mut d = drawing();
    star(&mut d, FillRule::NonZero);
    let h = healed(&d);
    assert_eq!(
        h.model.faces.len(),
        1,
        "non-zero: the star it paints, one area"
    );
    assert_eq!(shared_edges(&h.model), 0);
    assert_eq!(
        count(&h, ActionKind::Drop, Cause::Union),
        5,
        "the pentagon's sides"
    );
    assert!(h.model.faces[0].holes.is_empty());
    // without the union, every arrangement face inside the region is a face
    let o = HealOptions {
        union_regions: false,
        ..HealOptions::default()
    };
    let h = healed_with(&d, &o);
    assert_eq!(h.model.faces.len(), 6, "non-zero: points and pentagon");
    assert_eq!(shared_edges(&h.model), 5);
    assert!(h
        .model
        .faces
        .iter()
        .all(|f| f.origin.name.is_none() && f.origin.sources == vec!["path #star".to_string()]));
}

#[test]
fn region_with_hole_loop_and_frame() {
    // a square region with a square hole loop (even-odd), and a stroke frame with two loops
    // (non-zero, opposite directions)
    let mut d = drawing();
    let outer = rect(&mut d, 0.0, 0.0, 10.0, 10.0);
    let inner = rect(&mut d, 3.0, 3.0, 7.0, 7.0);
    d.regions.push(Region {
        loops: vec![outer, inner],
        fill_rule: FillRule::EvenOdd,
        meta: Meta::new("path", Some("a".into())),
    });
    let fo = rect(&mut d, 20.0, 0.0, 30.0, 10.0);
    let mut fi = rect(&mut d, 21.0, 1.0, 29.0, 9.0);
    fi.reverse();
    d.regions.push(Region {
        loops: vec![fo, fi],
        fill_rule: FillRule::NonZero,
        meta: Meta::new("rect stroke", Some("frame".into())),
    });
    let h = healed(&d);
    assert_eq!(h.model.faces.len(), 2, "{}", h.report.summary());
    assert_eq!(holes(&h.model), vec![1, 1]);
}

#[test]
fn layers_cut_holes_and_mark_removed_faces() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 10.0, 10.0);
    circle_on(&mut d, p(3.0, 3.0), 1.0, "DRILL");
    circle_on(&mut d, p(7.0, 7.0), 1.0, "cut");
    line_on(&mut d, p(5.0, 1.0), p(5.0, 9.0), "notes");
    let o = HealOptions {
        region_mode: RegionMode::All,
        remove_layers: vec!["drill".into()],
        hole_layers: vec!["CUT".into()],
        faces_layers: vec!["0".into()],
        ..HealOptions::default()
    };
    let h = healed_with(&d, &o);
    let m = &h.model;
    // the plate (two holes), the drill disk (removed); the cut disk is a hole; the notes line
    // is an embedded edge of the plate, not a divider
    assert_eq!(m.faces.len(), 2, "{}", h.report.summary());
    let removed: Vec<_> = m.faces.iter().filter(|f| f.attrs.remove).collect();
    assert_eq!(removed.len(), 1);
    assert_eq!(removed[0].origin.layer.as_deref(), Some("DRILL"));
    let plate = m.faces.iter().find(|f| !f.attrs.remove).unwrap();
    assert_eq!(plate.holes.len(), 2);
    assert_eq!(plate.embedded_edges.len(), 1);
    assert_eq!(h.report.counts.removed_faces, 1);
    // ignoring a layer leaves it out
    let o = HealOptions {
        ignore_layers: vec!["DRILL".into(), "cut".into(), "notes".into()],
        ..HealOptions::default()
    };
    let h = healed_with(&d, &o);
    assert_eq!(h.model.faces.len(), 1);
    assert_eq!(holes(&h.model), vec![0]);
    assert_eq!(h.report.with_cause(Cause::IgnoredLayer).count(), 3);
}

#[test]
fn tangent_arcs_and_tangent_circles() {
    // a slot: two half circles and two lines, with a circle inside tangent to both lines
    let mut d = drawing();
    line(&mut d, p(0., 0.), p(4., 0.));
    line(&mut d, p(4., 2.), p(0., 2.));
    let m = meta("ARC", &d, None);
    d.add_curve(Curve::arc(p(4., 1.), 1.0, -PI / 2.0, PI), m);
    let m = meta("ARC", &d, None);
    d.add_curve(Curve::arc(p(0., 1.), 1.0, PI / 2.0, PI), m);
    circle(&mut d, p(2.0, 1.0), 1.0);
    // and a small circle inside the big one, internally tangent at its left
    circle(&mut d, p(1.5, 1.0), 0.5);
    let o = HealOptions {
        region_mode: RegionMode::All,
        ..HealOptions::default()
    };
    let h = healed_with(&d, &o);
    // the circle touching both lines cuts the slot in a left and a right part; the small
    // circle touches the circle from inside
    assert_eq!(h.model.faces.len(), 4, "{}", h.report.summary());
    // shared: the big circle's four arcs (cut at its two tangent points, the inner touch and
    // its own seam) and the small circle's two (its seam and the touch)
    assert_eq!(shared_edges(&h.model), 6);
    assert!(
        count(&h, ActionKind::Split, Cause::Crossing)
            + count(&h, ActionKind::Split, Cause::Junction)
            >= 3
    );
}

#[test]
fn splines_and_ellipses_split_exactly() {
    use qdconvert_geom::{EllipticArc, Nurbs};
    let mut d = drawing();
    rect(&mut d, -3.0, -2.0, 3.0, 2.0);
    let m = meta("ELLIPSE", &d, None);
    d.add_curve(
        Curve::Elliptic(EllipticArc {
            center: p(0., 0.),
            u: p(2., 0.),
            v: p(0., 1.),
            start: 0.0,
            sweep: TAU,
        }),
        m,
    );
    let m = meta("SPLINE", &d, None);
    d.add_curve(
        Curve::Nurbs(Nurbs {
            degree: 2,
            knots: vec![0., 0., 0., 1., 1., 1.],
            ctrl: vec![p(-3., 0.), p(0., 1.), p(3., 0.)],
            weights: None,
        }),
        m,
    );
    let o = HealOptions {
        region_mode: RegionMode::All,
        ..HealOptions::default()
    };
    let h = healed_with(&d, &o);
    // the spline from the left side to the right side crosses the ellipse twice: the
    // ellipse and the rest of the rectangle are cut in two each
    assert_eq!(h.model.faces.len(), 4, "{}", h.report.summary());
    assert!(h.model.faces.iter().all(|f| f.holes.is_empty()));
    assert_eq!(count(&h, ActionKind::Split, Cause::Crossing), 2);
    for (i, e) in h.model.edges.iter().enumerate() {
        let c = h.model.edge_curve(qdconvert::model::EdgeId(i as u32));
        assert!(c.eval(e.t0).dist(h.model.vertices[e.start.0 as usize].pos) < 1e-12);
        assert!(c.eval(e.t1).dist(h.model.vertices[e.end.0 as usize].pos) < 1e-12);
    }
}

#[test]
fn same_result_twice_and_under_transforms() {
    let mut d = Drawing::new("case.dxf", LengthUnit::Unitless);
    rect(&mut d, 0.0, 0.0, 3.0, 2.0);
    rect(&mut d, 3.0 + 1e-7, 0.5, 5.0, 1.5);
    circle(&mut d, p(1.0, 1.0), 0.5);
    line(&mut d, p(0.5, 0.2), p(2.5, 1.8));
    let a = healed(&d);
    let b = healed(&d);
    assert_eq!(a, b, "deterministic");
    let shape = |h: &Healed| {
        let mut hs = holes(&h.model);
        hs.sort();
        (
            h.model.faces.len(),
            h.model.edges.len(),
            h.model.vertices.len(),
            hs,
            shared_edges(&h.model),
        )
    };
    let want = shape(&a);
    for m in [
        Affine2::scale(1e6, 1e6),
        Affine2::scale(1e-6, 1e-6),
        Affine2::translate(1e5, -3e4),
        Affine2::rotate(0.7),
        Affine2::rotate(-2.0).then(&Affine2::translate(17.0, 3.0)),
    ] {
        let mut t = d.clone();
        for e in &mut t.curves {
            e.curve = e.curve.transform(&m);
        }
        let h = healed(&t);
        assert_eq!(shape(&h), want, "{m:?}: {}", h.report.summary());
    }
}

#[test]
fn errors_name_file_and_entity() {
    let d = drawing();
    match heal(&d, &HealOptions::default()) {
        Err(e @ HealError::Empty { .. }) => assert!(e.to_string().starts_with("case.dxf:"), "{e}"),
        other => panic!("{other:?}"),
    }
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 1.0, 1.0);
    d.regions.push(Region {
        loops: vec![vec![0, 1, 9]],
        fill_rule: FillRule::EvenOdd,
        meta: Meta::new("HATCH", Some("7F".into())),
    });
    let e = heal(&d, &HealOptions::default()).unwrap_err();
    assert!(matches!(e, HealError::BadRegion { curve: 9, .. }));
    assert!(e.to_string().contains("HATCH #7F"), "{e}");
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 1.0, 1.0);
    let e = heal(
        &d,
        &HealOptions {
            tolerance: Some(-1.0),
            ..HealOptions::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            HealError::BadOption {
                option: "tolerance",
                ..
            }
        ),
        "{e}"
    );
    // invalid curves are dropped, named in the report
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 1.0, 1.0);
    line(&mut d, p(f64::NAN, 0.0), p(1.0, 1.0));
    let m = meta("ARC", &d, None);
    d.add_curve(Curve::arc(p(0.0, 0.0), 0.0, 0.0, 1.0), m);
    let h = healed(&d);
    assert_eq!(h.report.with_cause(Cause::Invalid).count(), 2);
    assert!(
        h.report.warnings.iter().any(|w| w.contains("LINE #5")),
        "{:?}",
        h.report.warnings
    );
}

#[test]
fn report_is_json_and_summarises() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 1.0, 1.0);
    rect(&mut d, 1.0 + 1e-7, 0.0, 2.0, 1.0);
    let h = healed(&d);
    let j = h.report.to_json().unwrap();
    let v: serde_json::Value = serde_json::from_str(&j).unwrap();
    assert_eq!(v["counts"]["faces"], 2);
    assert!(v["actions"]
        .as_array()
        .unwrap()
        .iter()
        .any(|a| a["kind"] == "snap" && a["sources"].as_array().unwrap().len() >= 2));
    let s = h.report.summary();
    assert!(s.contains("2 faces") && s.contains("case.dxf"), "{s}");
}

#[test]
fn tolerance_larger_than_a_feature_warns() {
    let mut d = drawing();
    rect(&mut d, 0.0, 0.0, 1.0, 1.0);
    line(&mut d, p(0.5, 0.5), p(0.5 + 1e-9, 0.5));
    let h = healed(&d);
    assert!(
        h.report
            .warnings
            .iter()
            .any(|w| w.contains("exceeds the smallest feature")),
        "{:?}",
        h.report.warnings
    );
    assert_eq!(h.report.with_cause(Cause::Collapsed).count(), 1);
}
