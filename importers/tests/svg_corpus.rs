//! The SVG corpus (`shared/corpus/svg`): every file reads or fails with a clear error in
//! every stroke mode, and the facts MANIFEST.md states about the files hold.

mod svg_support;

use qdconvert_geom::{Curve, P2};
use qdconvert_importers::svg::{read_svg_scene, LineCap, LineJoin, SvgScene};
use qdconvert_importers::{Drawing, FillRule, LengthUnit, StrokeMode};
use std::path::PathBuf;
use svg_support::*;

/// The corpus file with malformed path data (sweep flag `7` in `path#path2`).
const BAD_FILE: &str = "resvg_path_out-of-range-sweep-flag-value.svg";

fn file(name: &str) -> PathBuf {
    corpus().join("svg").join(name)
}

fn read(name: &str, mode: StrokeMode) -> Drawing {
    qdconvert_importers::read(&file(name), &opts(mode)).unwrap_or_else(|e| panic!("{e}"))
}

fn scene(name: &str) -> SvgScene {
    read_svg_scene(&file(name), &opts(StrokeMode::Outline)).unwrap_or_else(|e| panic!("{e}"))
}

/// The resvg test files: viewBox 0 0 200 200 and no size, so 1 user unit is 1 px at 96 dpi.
const PX: f64 = 25.4 / 96.0;

/// An SVG point of a 200 × 200 resvg file in drawing millimetres (y flipped).
fn mm(x: f64, y: f64) -> P2 {
    P2::new(x * PX, 200.0 * PX - y * PX)
}

fn near(a: P2, b: P2, tol: f64) -> bool {
    a.dist(b) <= tol
}

#[test]
fn every_corpus_svg_reads_or_fails_cleanly() {
    let mut failed = Vec::new();
    for p in corpus_svgs() {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        for mode in [
            StrokeMode::Outline,
            StrokeMode::Centerline,
            StrokeMode::Ignore,
        ] {
            let r = std::panic::catch_unwind(|| qdconvert_importers::read(&p, &opts(mode)));
            let r = r.unwrap_or_else(|_| panic!("{name} ({mode:?}) panicked"));
            match r {
                Ok(d) => {
                    assert_eq!(d.unit, LengthUnit::Millimetre, "{name}");
                    if mode == StrokeMode::Ignore && d.curves.is_empty() {
                        // a stroke-only drawing with strokes ignored: empty, and said so
                        assert!(
                            d.report
                                .warnings
                                .iter()
                                .any(|w| w.contains("strokes ignored")),
                            "{name}"
                        );
                        assert!(
                            d.report
                                .warnings
                                .iter()
                                .any(|w| w.contains("drawing is empty")),
                            "{name}"
                        );
                        continue;
                    }
                    assert!(!d.curves.is_empty(), "{name} ({mode:?}) gave no geometry");
                    assert!(
                        d.report.read.contains_key("svg"),
                        "{name}: root not counted"
                    );
                    let diag = d.bbox().diagonal();
                    assert!(diag > 0.0 && diag.is_finite(), "{name}");
                    for e in &d.curves {
                        e.curve
                            .validate()
                            .unwrap_or_else(|err| panic!("{name}: {err}"));
                    }
                    for r in 0..d.regions.len() {
                        for l in region_loops(&d, r) {
                            assert_closed_loop(&l, 1e-12 * diag);
                        }
                    }
                }
                Err(e) => {
                    let msg = e.to_string();
                    assert!(msg.contains(&name), "error does not name the file: {msg}");
                    if mode == StrokeMode::Outline {
                        failed.push((name.clone(), msg));
                    }
                }
            }
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

/// Malformed path data is drawn up to the last correct command, as SVG renderers do
/// (SVG 2 §9.5.4), with a warning naming the element and the byte: `path#path2` keeps only
/// its `M 100 100 h 25`, a fill without area that draws nothing (the file's "should not be
/// rendered"); `path#path1` is the whole shape.
#[test]
fn bad_path_data_is_drawn_up_to_the_error() {
    let d = read(BAD_FILE, StrokeMode::Outline);
    assert!(
        d.report
            .warnings
            .iter()
            .any(|w| w.contains("path#path2: bad path data at byte 27")),
        "{:?}",
        d.report.warnings
    );
    let from = |id: &str| {
        d.curves
            .iter()
            .filter(|e| e.meta.source_id.as_deref() == Some(id))
            .count()
    };
    assert_eq!(
        from("path2"),
        0,
        "the prefix before the error fills no area"
    );
    assert!(from("path1") >= 3, "path1 drawn whole");
}

#[test]
fn evenodd_star_is_one_even_odd_region() {
    let d = read("resvg_fill-rule_evenodd.svg", StrokeMode::Centerline);
    let evenodd: Vec<usize> = (0..d.regions.len())
        .filter(|&r| d.regions[r].fill_rule == FillRule::EvenOdd)
        .collect();
    assert_eq!(evenodd.len(), 1);
    assert_eq!(
        d.regions.len(),
        1,
        "the frame is stroke-only: no region in centre-line mode"
    );
    let r = &d.regions[evenodd[0]];
    assert_eq!(r.meta.source_id.as_deref(), Some("path1"));
    assert_eq!(r.meta.color, Some([0, 128, 0]));
    let loops = region_loops(&d, evenodd[0]);
    assert_eq!(loops.len(), 1);
    // M 100 20 l 50 160 l -130 -100 l 160 0 l -130 100 z
    let star = [
        mm(100.0, 20.0),
        mm(150.0, 180.0),
        mm(20.0, 80.0),
        mm(180.0, 80.0),
        mm(50.0, 180.0),
    ];
    assert_eq!(loops[0].len(), 5);
    for (k, c) in loops[0].iter().enumerate() {
        assert!(matches!(c, Curve::Line(_)), "{c:?}");
        assert!(
            near(c.start(), star[k], 1e-12) && near(c.end(), star[(k + 1) % 5], 1e-12),
            "{k}: {c:?}"
        );
    }
}

#[test]
fn mm_values_are_millimetres() {
    let d = read("resvg_rect_mm-values.svg", StrokeMode::Centerline);
    let r = d
        .regions
        .iter()
        .position(|r| r.meta.source_id.as_deref() == Some("rect1"))
        .expect("rect1 region");
    let loops = region_loops(&d, r);
    assert_eq!(loops.len(), 1);
    let b = sampled_bbox(loops[0].iter().copied());
    let h = 200.0 * PX;
    // x = y = 5mm, width = height = 44mm
    assert!(
        close(b.min.x, 5.0, 1e-12) && close(b.max.x, 49.0, 1e-12),
        "{b:?}"
    );
    assert!(
        close(b.max.y, h - 5.0, 1e-12) && close(b.min.y, h - 49.0, 1e-12),
        "{b:?}"
    );
    assert!(
        close(b.size().x, 44.0, 1e-12) && close(b.size().y, 44.0, 1e-12),
        "{b:?}"
    );
    // rx = 6mm, ry defaults to rx: four exact quarter circles
    let arcs: Vec<_> = loops[0]
        .iter()
        .filter_map(|c| match c {
            Curve::Elliptic(e) => Some(*e),
            _ => None,
        })
        .collect();
    assert_eq!(arcs.len(), 4);
    for e in arcs {
        assert!(
            close(e.u.norm(), 6.0, 1e-12) && close(e.v.norm(), 6.0, 1e-12),
            "{e:?}"
        );
        assert!((e.sweep.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
    assert_eq!(
        loops[0]
            .iter()
            .filter(|c| matches!(c, Curve::Line(_)))
            .count(),
        4
    );
    assert!(
        close(d.bbox().size().x, 200.0 * PX - 2.0 * PX, 1e-12),
        "the frame spans 1..199 px"
    );
}

#[test]
fn gear_has_three_paths_and_seventy_line_segments() {
    let d = read("ezdxf_gear.svg", StrokeMode::Centerline);
    assert_eq!(d.report.read.get("path"), Some(&3));
    assert_eq!(d.report.skipped.get("clipPath"), Some(&1));
    assert!(
        d.report.warnings.iter().any(|w| w.contains("clip-path")),
        "{:?}",
        d.report.warnings
    );
    // 345.6pt square
    let b = d.bbox();
    assert!(
        close(b.size().x, 345.6 / 72.0 * 25.4, 1e-12) && close(b.size().y, 121.92, 1e-12),
        "{b:?}"
    );
    // two filled backgrounds: 3 L + the z closing segment each
    assert_eq!(d.regions.len(), 2);
    for r in 0..2 {
        let l = region_loops(&d, r);
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].len(), 4);
        assert!(l[0].iter().all(|c| matches!(c, Curve::Line(_))));
    }
    // the stroke-only gear: 64 L as centre lines, no region
    let in_regions: usize = d.regions.iter().flat_map(|r| &r.loops).map(Vec::len).sum();
    let centre = d.curves.len() - in_regions;
    assert_eq!(centre, 64);
    assert!(d.curves.iter().all(|e| matches!(e.curve, Curve::Line(_))));
    // 70 L commands + 2 z
    assert_eq!(d.curves.len(), 72);
    // the gear outline is closed by its last L (no z): its centre lines chain end to end
    let gear: Vec<&Curve> = d.curves[in_regions..].iter().map(|e| &e.curve).collect();
    assert_closed_loop(&gear, 0.0);

    // the style sheet's `*` rule gives butt caps; the style attribute's miter beats its
    // round joins
    let s = scene("ezdxf_gear.svg");
    let st = s.shapes[2].stroke.as_ref().expect("gear is stroked");
    assert_eq!((st.cap, st.join), (LineCap::Butt, LineJoin::Miter));
    assert!(close(st.width, 0.708818, 1e-15));
    assert_eq!(s.shapes[2].fill, None);
    let o = read("ezdxf_gear.svg", StrokeMode::Outline);
    assert_eq!(o.regions.len(), 3);
    assert_eq!(o.regions[2].meta.kind, "path stroke");
    assert_eq!(o.regions[2].fill_rule, FillRule::NonZero);
    assert_eq!(o.regions[2].meta.layer.as_deref(), Some("patch_3"));
}

/// `(p - c)` in the ellipse's own axes, scaled by the radii: 1 on the ellipse.
fn ellipse_value(p: P2, c: P2, rx: f64, ry: f64, rot_deg: f64) -> f64 {
    let (s, co) = rot_deg.to_radians().sin_cos();
    let d = p - c;
    let x = co * d.x + s * d.y;
    let y = -s * d.x + co * d.y;
    (x / rx).powi(2) + (y / ry).powi(2)
}

#[test]
fn path_arcs_are_exact_ellipses() {
    // M 30 40 A 40 30 20 1 1 150 100: radii too small for the chord, scaled up (F.6.6)
    let s = scene("resvg_path_M-A-s.svg");
    let shape = &s.shapes[0];
    let Curve::Elliptic(e) = shape.subpaths[0].curves[0] else {
        panic!("{:?}", shape.subpaths[0].curves[0])
    };
    let back = shape.transform().inverse().unwrap();
    let c = back.apply(e.center);
    // in user space: the end points given, and every point on one ellipse of the stated
    // rotation and 4:3 aspect
    let arc = &shape.subpaths[0].curves[0];
    assert!(near(back.apply(arc.start()), P2::new(30.0, 40.0), 1e-12));
    assert!(near(back.apply(arc.end()), P2::new(150.0, 100.0), 1e-12));
    let scale = (ellipse_value(P2::new(30.0, 40.0), c, 40.0, 30.0, 20.0)).sqrt();
    assert!(scale > 1.0, "radii were scaled up");
    // the scaled ellipse passes through the chord's midpoint as its centre
    assert!(near(c, P2::new(90.0, 70.0), 1e-12), "{c:?}");
    for p in samples(arc, 64) {
        let v = ellipse_value(back.apply(p), c, 40.0 * scale, 30.0 * scale, 20.0);
        assert!((v - 1.0).abs() < 1e-12, "{v}");
    }
    // the arc is followed by the smooth cubic `s`, starting where the arc ends
    let cubic = &shape.subpaths[0].curves[1];
    assert!(matches!(cubic, Curve::Nurbs(n) if n.degree == 3));
    assert!(near(cubic.start(), arc.end(), 1e-12));

    // a compact and a spaced spelling of one arc give the same curves bit for bit
    for name in [
        "resvg_path_M-A-trimmed.svg",
        "resvg_path_no-commawsp-between-arc-flags.svg",
    ] {
        let s = scene(name);
        assert_eq!(s.shapes[0].subpaths, s.shapes[1].subpaths, "{name}");
    }
    // a 25-radius three-quarter circle from the arc-flags file lies on its circle
    let s = scene("resvg_path_no-commawsp-between-arc-flags.svg");
    let arc = &s.shapes[1].subpaths[0].curves[1];
    assert!(matches!(arc, Curve::Elliptic(_)));
    for p in samples(arc, 64) {
        let r = p.dist(mm(100.0, 100.0));
        assert!((r - 25.0 * PX).abs() < 1e-12 * 25.0 * PX, "{r}");
    }
}

#[test]
fn close_then_arc_starts_at_the_subpath_start() {
    // M 10 50 L 10 10 L 50 10 z A 5 5 0 0 1 150 150
    let d = read("resvg_path_M-L-Z-A.svg", StrokeMode::Centerline);
    let loops = region_loops(&d, 0);
    assert_eq!(loops.iter().map(Vec::len).collect::<Vec<_>>(), [3, 2]);
    assert!(near(loops[1][0].start(), mm(10.0, 50.0), 1e-12));
    assert!(matches!(loops[1][0], Curve::Elliptic(_)));
    assert!(near(loops[1][0].end(), mm(150.0, 150.0), 1e-12));
    // the implicit close of the open arc subpath
    assert!(matches!(loops[1][1], Curve::Line(_)));
}

#[test]
fn nested_transforms_compose() {
    // rect x=120 y=-80 160x160 under skewY(45) then scale(0.5) covers the path
    // M 60,20 L 140,100 V 180 L 60,100 Z
    let d = read(
        "resvg_transform_nested-transforms-1.svg",
        StrokeMode::Centerline,
    );
    let rect = d
        .regions
        .iter()
        .position(|r| r.meta.source_id.as_deref() == Some("rect1"))
        .unwrap();
    assert_eq!(d.regions[rect].meta.layer.as_deref(), Some("g1"));
    let l = region_loops(&d, rect);
    let expect = [
        mm(60.0, 20.0),
        mm(140.0, 100.0),
        mm(140.0, 180.0),
        mm(60.0, 100.0),
    ];
    assert_eq!(l[0].len(), 4);
    for (k, c) in l[0].iter().enumerate() {
        assert!(
            near(c.start(), expect[k], 1e-12),
            "{k}: {:?} vs {:?}",
            c.start(),
            expect[k]
        );
    }
    let path = d
        .regions
        .iter()
        .position(|r| r.meta.source_id.as_deref() == Some("path1"))
        .unwrap();
    for (a, b) in region_loops(&d, path)[0].iter().zip(&l[0]) {
        assert!(near(a.start(), b.start(), 1e-12));
    }
}

#[test]
fn nested_svg_viewport_maps_its_view_box() {
    // circle r=120 at (100,100) of a 200-unit viewBox drawn into 50 x 50 at (75, 75)
    let d = read(
        "resvg_svg_nested-svg-with-rect-and-viewBox-1.svg",
        StrokeMode::Centerline,
    );
    let r = d
        .regions
        .iter()
        .find(|r| r.meta.source_id.as_deref() == Some("circle1"))
        .unwrap();
    let Curve::Arc(a) = &d.curves[r.loops[0][0]].curve else {
        panic!()
    };
    assert!(close(a.radius, 30.0 * PX, 1e-12));
    assert!(near(a.center, mm(100.0, 100.0), 1e-12));
    assert!(d
        .report
        .warnings
        .iter()
        .any(|w| w.contains("clipping not applied")));
}

#[test]
fn circles_and_ellipses_are_exact() {
    let d = read("resvg_circle_simple-case.svg", StrokeMode::Centerline);
    let r = d.regions.iter().find(|r| r.meta.kind == "circle").unwrap();
    let Curve::Arc(a) = &d.curves[r.loops[0][0]].curve else {
        panic!()
    };
    assert!(close(a.radius, 80.0 * PX, 1e-14) && near(a.center, mm(100.0, 100.0), 1e-13));
    assert!((a.sweep.abs() - std::f64::consts::TAU).abs() < 1e-15);
    let d = read("resvg_ellipse_simple-case.svg", StrokeMode::Centerline);
    let r = d.regions.iter().find(|r| r.meta.kind == "ellipse").unwrap();
    let Curve::Elliptic(e) = &d.curves[r.loops[0][0]].curve else {
        panic!()
    };
    assert!(close(e.u.norm(), 80.0 * PX, 1e-14) && close(e.v.norm(), 60.0 * PX, 1e-14));
    assert!(near(e.center, mm(90.0, 100.0), 1e-13));
    // the resvg reference path approximates the ellipse with cubics: NURBS close to it
    let p = d
        .regions
        .iter()
        .position(|r| r.meta.source_id.as_deref() == Some("path1"))
        .unwrap();
    for c in region_loops(&d, p)[0].iter() {
        assert!(matches!(c, Curve::Nurbs(n) if n.degree == 3));
        for q in samples(c, 16) {
            let v = ellipse_value(q, e.center, 80.0 * PX, 60.0 * PX, 0.0);
            assert!((v - 1.0).abs() < 1e-3, "{v}");
        }
    }
}

#[test]
fn open_and_closed_polylines() {
    let d = read("resvg_polyline_simple-case.svg", StrokeMode::Centerline);
    let pl: Vec<&Curve> = d
        .curves
        .iter()
        .filter(|e| e.meta.kind == "polyline")
        .map(|e| &e.curve)
        .collect();
    assert_eq!(pl.len(), 2, "open: two segments, no closing one");
    assert!(d.regions.is_empty(), "fill none: no region");
    let d = read("resvg_polygon_simple-case.svg", StrokeMode::Centerline);
    let pg: Vec<&Curve> = d
        .curves
        .iter()
        .filter(|e| e.meta.kind == "polygon")
        .map(|e| &e.curve)
        .collect();
    assert_eq!(pg.len(), 3);
    assert_closed_loop(&pg, 0.0);
    // the stroke outline of the triangle: two loops (outside and inside of the band)
    let d = read("resvg_polygon_simple-case.svg", StrokeMode::Outline);
    let r = d
        .regions
        .iter()
        .position(|r| r.meta.kind == "polygon stroke")
        .unwrap();
    assert_eq!(d.regions[r].loops.len(), 2);
}

#[test]
fn lone_moves_and_degenerate_fills_draw_nothing() {
    let d = read("resvg_path_M-M-rel.svg", StrokeMode::Outline);
    assert_eq!(d.report.skipped.get("path"), Some(&1));
    assert!(!d.report.read.contains_key("path"));
    // M 30 40 L 100 150 M 180 30 Z: the fill of a lone segment encloses nothing, the
    // stroke (butt caps) is a rectangle, the lone `M Z` paints nothing
    let d = read("resvg_path_M-L-M-Z.svg", StrokeMode::Outline);
    let kinds: Vec<&str> = d.regions.iter().map(|r| r.meta.kind.as_str()).collect();
    assert_eq!(kinds, ["path stroke", "rect stroke"]);
    let l = region_loops(&d, 0);
    assert_eq!(l.len(), 1);
    assert_eq!(l[0].len(), 4);
    let sides: Vec<f64> = l[0].iter().map(|c| c.start().dist(c.end()) / PX).collect();
    let len = (70.0f64.powi(2) + 110.0f64.powi(2)).sqrt();
    let mut s = sides.clone();
    s.sort_by(f64::total_cmp);
    assert!(
        close(s[0], 5.0, 1e-12) && close(s[1], 5.0, 1e-12),
        "{sides:?}"
    );
    assert!(
        close(s[2], len, 1e-12) && close(s[3], len, 1e-12),
        "{sides:?}"
    );
}

#[test]
fn rounded_rect_has_four_quarter_ellipses() {
    let d = read("resvg_rect_rounded-rect.svg", StrokeMode::Centerline);
    let r = d
        .regions
        .iter()
        .position(|r| r.meta.source_id.as_deref() == Some("rect1"))
        .unwrap();
    let l = region_loops(&d, r);
    let arcs = l[0]
        .iter()
        .filter(|c| matches!(c, Curve::Elliptic(_)))
        .count();
    let lines = l[0].iter().filter(|c| matches!(c, Curve::Line(_))).count();
    assert_eq!((arcs, lines), (4, 4));
    let b = sampled_bbox(l[0].iter().copied());
    assert!(
        near(b.min, mm(20.0, 180.0), 1e-12) && near(b.max, mm(180.0, 20.0), 1e-12),
        "{b:?}"
    );
}
