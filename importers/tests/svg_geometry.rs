//! SVG geometry on small hand-written files: transforms against hand-computed
//! coordinates, `<use>` and symbols, units and the y flip, stroke outlines, styles and
//! the report.

mod svg_support;

use qdconvert_geom::{Curve, P2};
use qdconvert_importers::svg::parse_svg_scene;
use qdconvert_importers::{Drawing, FillRule, ImportOptions, StrokeMode};
use std::f64::consts::PI;
use std::path::Path;
use svg_support::*;

/// A document `w` mm × `h` mm whose viewBox makes one user unit one millimetre.
fn doc_mm(w: f64, h: f64, body: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="{w}mm" height="{h}mm" viewBox="0 0 {w} {h}">{body}</svg>"#
    )
}

fn near(a: P2, b: P2, tol: f64) -> bool {
    a.dist(b) <= tol
}

/// Every distinct end point of a region's loops.
fn vertices(d: &Drawing, r: usize) -> Vec<P2> {
    let mut v = Vec::new();
    for l in region_loops(d, r) {
        for c in l {
            v.push(c.start());
        }
    }
    v
}

fn has_vertex(v: &[P2], p: P2, tol: f64) -> bool {
    v.iter().any(|q| near(*q, p, tol))
}

#[test]
fn nested_transforms_match_hand_computation() {
    let text = doc_mm(
        100.0,
        100.0,
        r#"<g transform="translate(10 20) rotate(30 5 5)">
             <g transform="scale(2 3) skewX(20) matrix(1 0.5 -0.25 1 3 4)">
               <path id="p" d="M 1 2 L 7 -3 M 0 0 A 10 10 0 0 1 20 0" fill="none" stroke="black"/>
             </g>
           </g>"#,
    );
    // the same chain written out by hand: innermost first
    let f = |p: P2| {
        let (x, y) = (p.x, p.y);
        // matrix(a b c d e f): x' = a x + c y + e, y' = b x + d y + f
        let (x, y) = (x - 0.25 * y + 3.0, 0.5 * x + y + 4.0);
        let t = 20f64.to_radians().tan();
        let (x, y) = (x + t * y, y);
        let (x, y) = (2.0 * x, 3.0 * y);
        let (s, c) = 30f64.to_radians().sin_cos();
        let (x, y) = (x - 5.0, y - 5.0);
        let (x, y) = (c * x - s * y + 5.0, s * x + c * y + 5.0);
        let (x, y) = (x + 10.0, y + 20.0);
        // 1 user unit = 1 mm, y flipped in the 100 mm high viewport
        P2::new(x, 100.0 - y)
    };
    let d = parse(&text, StrokeMode::Centerline);
    assert_eq!(d.curves.len(), 2);
    let line = &d.curves[0].curve;
    assert!(
        near(line.start(), f(P2::new(1.0, 2.0)), 1e-12),
        "{:?} vs {:?}",
        line.start(),
        f(P2::new(1.0, 2.0))
    );
    assert!(near(line.end(), f(P2::new(7.0, -3.0)), 1e-12));
    // the half circle from (0,0) to (20,0) about (10,0), angles π → 2π, maps point by
    // point: an exact elliptic arc under a shear
    let arc = &d.curves[1].curve;
    assert!(matches!(arc, Curve::Elliptic(_)));
    for i in 0..=32 {
        let t = i as f64 / 32.0;
        let th = PI + PI * t;
        let user = P2::new(10.0 + 10.0 * th.cos(), 10.0 * th.sin());
        assert!(near(arc.eval(t), f(user), 1e-12), "t={t}");
    }
}

#[test]
fn rotations_by_right_angles_are_exact() {
    let text = doc_mm(
        100.0,
        100.0,
        r#"<path d="M 10 0 L 20 0" transform="rotate(90) rotate(-180 50 50)" stroke="red"/>"#,
    );
    let d = parse(&text, StrokeMode::Centerline);
    // first rotate(-180 about (50, 50)): (x, y) -> (100 - x, 100 - y), then rotate(90):
    // (x, y) -> (-y, x); then the flip y -> 100 - y. Bit-exact, no cos(π/2) residue.
    let c = &d.curves[0].curve;
    assert_eq!(c.start(), P2::new(-100.0, 100.0 - 90.0));
    assert_eq!(c.end(), P2::new(-100.0, 100.0 - 80.0));
    // a transform on the root element acts inside its viewBox mapping
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" viewBox="0 0 100 100" transform="translate(5 0)"><path d="M 10 0 L 20 0" stroke="red"/></svg>"#;
    let d = parse(text, StrokeMode::Centerline);
    assert_eq!(d.curves[0].curve.start(), P2::new(15.0, 100.0));
}

#[test]
fn units_and_the_y_flip() {
    let pt = |text: &str, o: &ImportOptions| {
        let s = parse_svg_scene(text, Path::new("u.svg"), o).unwrap();
        s.shapes[0].subpaths[0].curves[0].clone()
    };
    let o = ImportOptions::default();
    // 4in x 2in over a 400 x 200 viewBox: 0.254 mm per unit; (0,0) is the top left
    let t = r#"<svg xmlns="http://www.w3.org/2000/svg" width="4in" height="2in" viewBox="0 0 400 200"><line x1="0" y1="0" x2="400" y2="200" stroke="k"/></svg>"#
        .replace("\"k\"", "\"black\"");
    let c = pt(&t, &o);
    assert!(
        near(c.start(), P2::new(0.0, 50.8), 1e-12) && near(c.end(), P2::new(101.6, 0.0), 1e-12),
        "{c:?}"
    );
    // meet: a 100 x 50 viewBox in a 100mm square is centred vertically
    let t = r#"<svg xmlns="http://www.w3.org/2000/svg" width="10cm" height="100mm" viewBox="0 0 100 50"><line x1="0" y1="0" x2="100" y2="50" stroke="black"/></svg>"#;
    let c = pt(t, &o);
    assert!(
        near(c.start(), P2::new(0.0, 75.0), 1e-12) && near(c.end(), P2::new(100.0, 25.0), 1e-12),
        "{c:?}"
    );
    // no viewBox: user units are px at the dpi (72 here); 72pt = 1in
    let o72 = ImportOptions {
        dpi: 72.0,
        ..ImportOptions::default()
    };
    let t = r#"<svg xmlns="http://www.w3.org/2000/svg" width="72pt" height="144pt"><line x1="0" y1="0" x2="72" y2="72" stroke="black"/></svg>"#;
    let c = pt(t, &o72);
    assert!(
        near(c.start(), P2::new(0.0, 50.8), 1e-12) && near(c.end(), P2::new(25.4, 25.4), 1e-12),
        "{c:?}"
    );
    // mm inside user space are CSS lengths at the same dpi: 10mm stays 10mm when a user
    // unit is a px at that dpi
    let t = r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100"><line x1="0" y1="100" x2="10mm" y2="100" stroke="black"/></svg>"#;
    for dpi in [72.0, 96.0, 300.0] {
        let o = ImportOptions {
            dpi,
            ..ImportOptions::default()
        };
        let c = pt(t, &o);
        assert!(close(c.end().x - c.start().x, 10.0, 1e-12), "{dpi}: {c:?}");
    }
    // percentages of the viewport
    let t = doc_mm(
        200.0,
        100.0,
        r#"<rect width="50%" height="25%" fill="black"/>"#,
    );
    let d = parse(&t, StrokeMode::Outline);
    let b = sampled_bbox(d.curves.iter().map(|e| &e.curve));
    assert!(
        near(b.min, P2::new(0.0, 75.0), 1e-12) && near(b.max, P2::new(100.0, 100.0), 1e-12),
        "{b:?}"
    );
    // the report says when the size is not physical
    let d = parse(
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><rect width="1" height="1"/></svg>"#,
        StrokeMode::Outline,
    );
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("no physical size")),
        "{:?}",
        d.report.warnings
    );
}

#[test]
fn use_symbol_and_defs() {
    let text = doc_mm(
        200.0,
        100.0,
        r##"<defs>
             <rect id="r" width="10" height="5"/>
             <g id="pair"><use href="#r"/><use xlink:href="#r" x="20"/></g>
             <symbol id="s" viewBox="0 0 10 10"><circle id="c" cx="5" cy="5" r="5"/></symbol>
             <linearGradient id="grad"/>
           </defs>
           <use href="#pair" x="100" y="50"/>
           <use href="#s" width="20" height="20"/>
           <rect width="1" height="1" fill="url(#grad)"/>
           <g display="none"><rect width="3" height="3"/></g>
           <rect width="3" height="3" style="display:none"/>"##,
    );
    let d = parse(&text, StrokeMode::Outline);
    let rects: Vec<usize> = (0..d.regions.len())
        .filter(|&r| d.regions[r].meta.kind == "rect")
        .collect();
    assert_eq!(
        rects.len(),
        3,
        "two instances of #r and the gradient-filled one"
    );
    let mins: Vec<P2> = rects[..2]
        .iter()
        .map(|&r| sampled_bbox(region_loops(&d, r)[0].iter().copied()).min)
        .collect();
    // rect (0,0)-(10,5) placed at (100,50) and (120,50), y flipped: its bottom edge at 45
    assert!(
        near(mins[0], P2::new(100.0, 45.0), 1e-12) && near(mins[1], P2::new(120.0, 45.0), 1e-12),
        "{mins:?}"
    );
    assert_eq!(d.regions[rects[0]].meta.layer.as_deref(), Some("pair"));
    let circle = d.regions.iter().find(|r| r.meta.kind == "circle").unwrap();
    let Curve::Arc(a) = &d.curves[circle.loops[0][0]].curve else {
        panic!()
    };
    // the 10-unit symbol drawn into 20 x 20: radius 10 about (10, 10)
    assert!(
        close(a.radius, 10.0, 1e-14) && near(a.center, P2::new(10.0, 90.0), 1e-12),
        "{a:?}"
    );
    assert_eq!(d.report.read.get("use"), Some(&4));
    assert_eq!(d.report.read.get("rect"), Some(&3));
    assert_eq!(d.report.read.get("symbol"), Some(&1), "its one instance");
    assert_eq!(d.report.skipped.get("linearGradient"), Some(&1));
    assert_eq!(
        d.report.skipped.get("g"),
        Some(&1),
        "the display=none group"
    );
    assert_eq!(
        d.report.skipped.get("rect"),
        Some(&1),
        "the display:none rect"
    );
    assert_eq!(d.regions.len(), 4);
}

#[test]
fn filled_paths_close_implicitly_and_keep_their_rule() {
    let text = doc_mm(
        100.0,
        100.0,
        r#"<style>.board { fill-rule: evenodd } #hole { fill: #00ff00 }</style>
           <g id="Edge.Cuts"><path class="board" d="M 0 0 L 10 0 L 10 10 M 2 2 L 4 2 L 4 4 Z"/></g>
           <path id="hole" d="M 50 50 h 10 v 10" fill="red"/>"#,
    );
    let d = parse(&text, StrokeMode::Outline);
    assert_eq!(d.regions.len(), 2);
    let r = &d.regions[0];
    assert_eq!(r.fill_rule, FillRule::EvenOdd);
    assert_eq!(
        (
            r.meta.name.as_deref(),
            r.meta.layer.as_deref(),
            r.meta.source_id.as_deref()
        ),
        (Some("board"), Some("Edge.Cuts"), None)
    );
    let l = region_loops(&d, 0);
    assert_eq!(l.len(), 2);
    assert_eq!(l[0].len(), 3, "two segments and the implicit close");
    assert!(near(l[0][2].end(), P2::new(0.0, 100.0), 0.0));
    assert_eq!(d.regions[1].fill_rule, FillRule::NonZero);
    assert_eq!(
        d.regions[1].meta.color,
        Some([0, 255, 0]),
        "the id rule beats the attribute"
    );
}

/// The butt-capped outline of a straight 100 mm line of width 4 is a 100 × 4 rectangle.
#[test]
fn butt_stroke_of_a_line_is_a_rectangle() {
    let text = doc_mm(
        200.0,
        100.0,
        r#"<line id="t" x1="10" y1="10" x2="110" y2="10" stroke="black" stroke-width="4"/>"#,
    );
    let d = parse(&text, StrokeMode::Outline);
    assert_eq!(d.regions.len(), 1);
    let r = &d.regions[0];
    assert_eq!(
        (r.meta.kind.as_str(), r.fill_rule),
        ("line stroke", FillRule::NonZero)
    );
    let l = region_loops(&d, 0);
    assert_eq!(l.len(), 1);
    assert_eq!(l[0].len(), 4);
    assert!(l[0].iter().all(|c| matches!(c, Curve::Line(_))));
    assert_closed_loop(&l[0], 0.0);
    let v = vertices(&d, 0);
    for p in [
        P2::new(10.0, 88.0),
        P2::new(110.0, 88.0),
        P2::new(110.0, 92.0),
        P2::new(10.0, 92.0),
    ] {
        assert!(has_vertex(&v, p, 1e-12), "{p:?} not in {v:?}");
    }
    // square caps add half the width at each end
    let text = text.replace(
        "stroke-width=\"4\"",
        "stroke-width=\"4\" stroke-linecap=\"square\"",
    );
    let d = parse(&text, StrokeMode::Outline);
    let b = sampled_bbox(d.curves.iter().map(|e| &e.curve));
    assert!(
        near(b.min, P2::new(8.0, 88.0), 1e-12) && near(b.max, P2::new(112.0, 92.0), 1e-12),
        "{b:?}"
    );
}

#[test]
fn round_caps_of_straight_strokes_are_exact_arcs() {
    let text = doc_mm(
        200.0,
        100.0,
        r#"<line x1="10" y1="10" x2="110" y2="10" stroke="black" stroke-width="4" stroke-linecap="round"/>"#,
    );
    let d = parse(&text, StrokeMode::Outline);
    let l = region_loops(&d, 0);
    assert_eq!(l.len(), 1);
    assert_closed_loop(&l[0], 0.0);
    // a straight stroke with round caps is an exact capsule: two lines and two half
    // circles of radius 2 about the ends
    let caps: Vec<&&Curve> = l[0]
        .iter()
        .filter(|c| !matches!(c, Curve::Line(_)))
        .collect();
    assert_eq!(caps.len(), 2, "{l:?}");
    let ends = [P2::new(10.0, 90.0), P2::new(110.0, 90.0)];
    for c in caps {
        let Curve::Arc(a) = c else {
            panic!("a round cap of a straight stroke is an arc: {c:?}")
        };
        assert!((a.radius - 2.0).abs() < 1e-12, "{a:?}");
        assert!(
            (a.sweep.abs() - std::f64::consts::PI).abs() < 1e-12,
            "{a:?}"
        );
        assert!(ends.iter().any(|e| e.dist(a.center) < 1e-12), "{a:?}");
    }
    let b = sampled_bbox(d.curves.iter().map(|e| &e.curve));
    assert!(
        near(b.min, P2::new(8.0, 88.0), 2e-3) && near(b.max, P2::new(112.0, 92.0), 2e-3),
        "{b:?}"
    );
    // a zero-length subpath with round caps is a dot: an exact circle
    let text = doc_mm(
        100.0,
        100.0,
        r#"<path d="M 50 40 L 50 40" stroke="black" stroke-width="6" stroke-linecap="round"/>"#,
    );
    let d = parse(&text, StrokeMode::Outline);
    assert_eq!(d.regions.len(), 1);
    let Curve::Arc(a) = &d.curves[d.regions[0].loops[0][0]].curve else {
        panic!("{:?}", d.curves)
    };
    assert!(close(a.radius, 3.0, 1e-15) && near(a.center, P2::new(50.0, 60.0), 1e-12));
}

#[test]
fn joins_miter_and_bevel() {
    let body = |join: &str| {
        doc_mm(
            100.0,
            100.0,
            &format!(
                r#"<polyline points="0,10 50,10 50,60" fill="none" stroke="black" stroke-width="10" stroke-linejoin="{join}"/>"#
            ),
        )
    };
    // the outer corner of the turn is (55, 5) in user space, (55, 95) in the drawing
    let corner = P2::new(55.0, 95.0);
    let d = parse(&body("miter"), StrokeMode::Outline);
    assert!(
        has_vertex(&vertices(&d, 0), corner, 1e-12),
        "{:?}",
        vertices(&d, 0)
    );
    let b = sampled_bbox(d.curves.iter().map(|e| &e.curve));
    assert!(near(b.max, corner, 1e-12), "{b:?}");
    // a simple L-shaped hexagon: the inner corner (45, 15) is a vertex, no detour to the
    // path's corner remains
    let l = region_loops(&d, 0);
    assert_eq!((l.len(), l[0].len()), (1, 6), "{l:?}");
    assert!(has_vertex(&vertices(&d, 0), P2::new(45.0, 85.0), 1e-12));
    assert!(!has_vertex(&vertices(&d, 0), P2::new(50.0, 90.0), 1e-9));
    let d = parse(&body("bevel"), StrokeMode::Outline);
    assert!(!has_vertex(&vertices(&d, 0), corner, 1e-6));
    assert_eq!(region_loops(&d, 0)[0].len(), 7);
    assert!(
        has_vertex(&vertices(&d, 0), P2::new(50.0, 95.0), 1e-12)
            && has_vertex(&vertices(&d, 0), P2::new(55.0, 90.0), 1e-12)
    );
    // a miter limit of 1 turns the miter into a bevel
    let d = parse(&body("miter\" stroke-miterlimit=\"1"), StrokeMode::Outline);
    assert!(!has_vertex(&vertices(&d, 0), corner, 1e-6));
    // a round join is the arc of radius 5 about the corner (50, 90): the outline reaches
    // 5 (not the miter's 5√2) along the corner's diagonal
    let d = parse(&body("round"), StrokeMode::Outline);
    let c = P2::new(50.0, 90.0);
    let diag = P2::new(1.0, 1.0) * std::f64::consts::FRAC_1_SQRT_2;
    let reach = samples_all(&d)
        .iter()
        .map(|p| (*p - c).dot(diag))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((reach - 5.0).abs() < 5e-3, "{reach}");
    assert!(
        has_vertex(&vertices(&d, 0), P2::new(45.0, 85.0), 1e-12),
        "inner corner trimmed"
    );
}

fn samples_all(d: &Drawing) -> Vec<P2> {
    d.curves
        .iter()
        .flat_map(|e| samples(&e.curve, 64))
        .collect()
}

#[test]
fn strokes_follow_the_user_space_transform_and_dashes() {
    // a horizontal line of width 2 under scale(1 3): the band is 6 high
    let text = doc_mm(
        100.0,
        100.0,
        r#"<g transform="scale(1 3)"><line x1="10" y1="10" x2="60" y2="10" stroke="black" stroke-width="2"/></g>"#,
    );
    let d = parse(&text, StrokeMode::Outline);
    let b = sampled_bbox(d.curves.iter().map(|e| &e.curve));
    assert!(
        close(b.size().y, 6.0, 1e-12) && close(b.size().x, 50.0, 1e-12),
        "{b:?}"
    );
    // dashes 10 on, 10 off over 100: five dashes, five loops
    let text = doc_mm(
        200.0,
        100.0,
        r#"<line x1="0" y1="10" x2="100" y2="10" stroke="black" stroke-width="2" stroke-dasharray="10 10"/>"#,
    );
    let d = parse(&text, StrokeMode::Outline);
    assert_eq!(d.regions.len(), 1);
    assert_eq!(d.regions[0].loops.len(), 5);
}

#[test]
fn stroke_modes() {
    let text = doc_mm(
        100.0,
        100.0,
        r#"<path id="trace" d="M 0 0 L 10 0 L 10 10" fill="none" stroke="black" stroke-width="1"/>
           <rect id="pad" x="20" y="20" width="5" height="5" fill="red" stroke="blue"/>"#,
    );
    let o = parse(&text, StrokeMode::Outline);
    let kinds: Vec<&str> = o.regions.iter().map(|r| r.meta.kind.as_str()).collect();
    assert_eq!(
        kinds,
        ["path stroke", "rect", "rect stroke"],
        "fill and stroke both"
    );
    assert_eq!(o.regions[2].meta.color, Some([0, 0, 255]));
    let c = parse(&text, StrokeMode::Centerline);
    assert_eq!(c.regions.len(), 1, "only the pad's fill");
    assert_eq!(
        c.curves.len(),
        2 + 4,
        "the trace's two centre lines and the pad's boundary, once"
    );
    let free: Vec<&str> = c.curves[..2]
        .iter()
        .map(|e| e.meta.source_id.as_deref().unwrap())
        .collect();
    assert_eq!(free, ["trace", "trace"]);
    // a filled and stroked path whose first subpath is a lone segment: that segment is
    // no part of the fill, so it stays as a centre line
    let mixed = doc_mm(
        100.0,
        100.0,
        r#"<path d="M 0 0 L 10 0 M 0 5 L 10 5 L 10 10 Z" fill="red" stroke="black"/>"#,
    );
    let m = parse(&mixed, StrokeMode::Centerline);
    assert_eq!(m.regions.len(), 1);
    assert_eq!(m.regions[0].loops, vec![vec![0, 1, 2]]);
    assert_eq!(m.curves.len(), 4);
    assert_eq!(
        m.curves[3].curve,
        Curve::line(P2::new(0.0, 100.0), P2::new(10.0, 100.0))
    );
    let i = parse(&text, StrokeMode::Ignore);
    assert_eq!(i.regions.len(), 1);
    assert_eq!(i.report.skipped.get("path"), Some(&1));
    assert!(i
        .report
        .warnings
        .iter()
        .any(|w| w.contains("strokes ignored")));
}

#[test]
fn skipped_content_is_counted() {
    let text = r##"<svg xmlns="http://www.w3.org/2000/svg" xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd" width="10mm" height="10mm" viewBox="0 0 10 10">
        <sodipodi:namedview/>
        <title>t</title>
        <text x="1" y="1">label</text>
        <image href="x.png" width="1" height="1"/>
        <foreignObject width="1" height="1"/>
        <defs><clipPath id="c"><rect width="1" height="1"/></clipPath><marker id="m"/></defs>
        <path d="M 1 1 L 5 5" stroke="black" clip-path="url(#c)" marker-end="url(#m)"/>
        <use href="other.svg#x"/>
        <use href="#missing"/>
    </svg>"##;
    let d = parse(text, StrokeMode::Outline);
    for k in [
        "sodipodi:namedview",
        "title",
        "text",
        "image",
        "foreignObject",
        "clipPath",
        "marker",
        "use",
    ] {
        assert!(
            d.report.skipped.contains_key(k),
            "{k} not counted: {:?}",
            d.report.skipped
        );
    }
    assert_eq!(d.report.skipped.get("use"), Some(&2));
    assert_eq!(d.report.read.get("path"), Some(&1));
    let w = d.report.warnings.join("\n");
    for k in [
        "clip-path not applied",
        "markers not drawn",
        "<text> not converted",
        "<image> not converted",
        "missing element #missing",
    ] {
        assert!(w.contains(k), "no warning {k:?} in\n{w}");
    }
}

#[test]
fn inkscape_layers_name_the_layer() {
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" width="10mm" height="10mm" viewBox="0 0 10 10">
        <g id="layer1" inkscape:groupmode="layer" inkscape:label="Copper"><g id="grp"><rect id="r1" width="1" height="1"/></g><rect class=" pad " width="2" height="2"/></g>
    </svg>"#;
    let d = parse(text, StrokeMode::Outline);
    let m: Vec<(Option<&str>, Option<&str>)> = d
        .regions
        .iter()
        .map(|r| (r.meta.layer.as_deref(), r.meta.name.as_deref()))
        .collect();
    assert_eq!(
        m,
        [(Some("grp"), Some("r1")), (Some("Copper"), Some("pad"))]
    );
}

/// KiCad's SVG plotter marks outlines and traces with `fill-opacity:0.0` on a group and
/// filled shapes with `fill-opacity:1.0`.
#[test]
fn kicad_style_opacity_decides_what_is_filled() {
    let text = r#"<svg xmlns="http://www.w3.org/2000/svg" width="20mm" height="10mm" viewBox="0 0 20000 10000">
        <g style="fill:#C83434; fill-opacity:0.0; stroke:#C83434; stroke-width:250; stroke-opacity:1; stroke-linecap:round; stroke-linejoin:round;">
          <path d="M 1000 1000 L 5000 1000 L 5000 4000"/>
        </g>
        <g style="fill:#C83434; fill-opacity:1.0; stroke:#C83434; stroke-width:0; stroke-opacity:1;">
          <rect x="8000" y="1000" width="2000" height="1500"/>
        </g>
        <g opacity="0"><rect width="5" height="5"/></g>
        <rect width="5" height="5" fill="transparent" stroke="none"/>
    </svg>"#;
    let d = parse(text, StrokeMode::Outline);
    let kinds: Vec<&str> = d.regions.iter().map(|r| r.meta.kind.as_str()).collect();
    assert_eq!(kinds, ["path stroke", "rect"]);
    // the trace: a 0.25 mm wide L with round caps and join
    let b = sampled_bbox(region_loops(&d, 0).iter().flatten().copied());
    assert!(
        near(b.min, P2::new(0.875, 5.875), 1e-5) && near(b.max, P2::new(5.125, 9.125), 1e-5),
        "{b:?}"
    );
    assert_eq!(d.report.skipped.get("g"), Some(&1), "the opacity 0 group");
    assert_eq!(
        d.report.skipped.get("rect"),
        Some(&1),
        "the transparent rect"
    );
}
