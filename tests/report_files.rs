//! Report files (`qdconvert::report`): SVG that parses and says what it shows, PNG that
//! decodes with the mesh in it, self-contained HTML, identical bytes on every run, and the
//! errors.

use std::path::{Path, PathBuf};

use qdconvert::report::{render, write_report, ReportError, ReportFormat, ReportInput, WIDTH};
use qdconvert_exporters::{
    CurveEntity, EntityRef, Mesh, PhysicalGroup, PointEntity, SurfaceEntity,
};

/// Q of thesis eq. 3.1.
fn quality(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
    let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    4.0 * 3f64.sqrt() * area / (d(a, b) + d(b, c) + d(c, a))
}

/// A grid of `nx` × `ny` cells of side `h`, two counter-clockwise triangles per cell:
///
/// ```text
///   (i,j+1) +-----+ (i+1,j+1)
///           |   / |
///           | /   |
///     (i,j) +-----+ (i+1,j)
/// ```
///
/// Cell column `i` is on surface `1 + i * surfaces / nx`. The outer boundary is four
/// curves of line elements. Interior nodes move by up to `jitter · h` (deterministic), so
/// qualities vary.
fn grid(nx: u32, ny: u32, h: f64, surfaces: u32, jitter: f64) -> Mesh {
    let mut m = Mesh {
        num_partitions: 1,
        unit: "mm".into(),
        ..Mesh::default()
    };
    let id = |i: u32, j: u32| j * (nx + 1) + i;
    for j in 0..=ny {
        for i in 0..=nx {
            let inner = i > 0 && i < nx && j > 0 && j < ny;
            let wobble = |s: u32| {
                let v = (i.wrapping_mul(7919) ^ j.wrapping_mul(104_729) ^ s)
                    .wrapping_mul(2_654_435_761);
                (f64::from(v % 1000) / 1000.0 - 0.5) * jitter * h
            };
            let (dx, dy) = if inner {
                (wobble(1), wobble(2))
            } else {
                (0.0, 0.0)
            };
            m.nodes.push([h * f64::from(i) + dx, h * f64::from(j) + dy]);
            m.node_entity.push(EntityRef { dim: 2, tag: 1 });
        }
    }
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            let s = 1 + i * surfaces / nx;
            for t in [[a, b, c], [a, c, d]] {
                let p = t.map(|v| m.nodes[v as usize]);
                m.triangles.push(t);
                m.triangle_surface.push(s);
                m.triangle_quality.push(quality(p[0], p[1], p[2]));
                m.triangle_depth.push(0);
                m.triangle_partition.push(0);
            }
        }
    }
    let corners = [id(0, 0), id(nx, 0), id(nx, ny), id(0, ny)];
    for (k, &v) in corners.iter().enumerate() {
        m.points.push(PointEntity {
            tag: k as u32 + 1,
            node: v,
            physicals: vec![],
        });
    }
    let sides: [Vec<u32>; 4] = [
        (0..=nx).map(|i| id(i, 0)).collect(),
        (0..=ny).map(|j| id(nx, j)).collect(),
        (0..=nx).rev().map(|i| id(i, ny)).collect(),
        (0..=ny).rev().map(|j| id(0, j)).collect(),
    ];
    for (k, side) in sides.iter().enumerate() {
        let tag = k as u32 + 1;
        for w in side.windows(2) {
            m.lines.push([w[0], w[1]]);
            m.line_curve.push(tag);
        }
        m.curves.push(CurveEntity {
            tag,
            start: tag,
            end: tag % 4 + 1,
            physicals: vec![],
        });
    }
    for s in 1..=surfaces {
        m.surfaces.push(SurfaceEntity {
            tag: s,
            boundary: vec![],
            physicals: vec![],
        });
    }
    m
}

/// Puts surface `s` in a new physical group named `name`.
fn name_surface(m: &mut Mesh, s: u32, group: u32, name: &str) {
    m.physical_groups.push(PhysicalGroup {
        dim: 2,
        tag: group,
        name: name.into(),
    });
    if let Some(surf) = m.surfaces.iter_mut().find(|x| x.tag == s) {
        surf.physicals.push(group);
    }
}

/// Two named faces side by side, 12 × 6 cells, qualities varied.
fn board() -> Mesh {
    let mut m = grid(12, 6, 0.5, 2, 0.35);
    name_surface(&mut m, 1, 10, "copper plate");
    name_surface(&mut m, 2, 11, "air & <box>");
    m.validate().expect("test mesh is valid");
    m
}

fn table() -> Vec<(String, String)> {
    vec![
        ("triangles".into(), "144".into()),
        ("Q min / mean".into(), "0.4121 / 0.8023".into()),
        ("min angle".into(), "21.7°".into()),
        (
            "phase times".into(),
            "import 3 ms, heal <1 ms, triangulate 2 ms".into(),
        ),
        ("heal: snapped endpoints".into(), "2".into()),
    ]
}

fn input(mesh: &Mesh) -> ReportInput<'_> {
    ReportInput {
        mesh,
        title: "board.dxf --mcp 3".into(),
        table: table(),
    }
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("qdc-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// All text content of an SVG document, one entry per `<text>` element.
fn texts(doc: &roxmltree::Document<'_>) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").to_string())
        .collect()
}

#[test]
fn svg_parses_and_shows_legend_histogram_and_table() {
    let m = board();
    let dir = tmpdir("svg");
    let path = dir.join("board.svg");
    let written = write_report(&input(&m), &path).expect("report");
    assert_eq!(written, vec![path.clone()]);
    let svg = std::fs::read_to_string(&path).expect("read back");
    let doc = roxmltree::Document::parse(&svg).expect("SVG is well-formed XML");
    let root = doc.root_element();
    assert!(root.has_tag_name("svg"));
    assert_eq!(root.attribute("width"), Some(WIDTH.to_string().as_str()));
    let t = texts(&doc);
    let has = |s: &str| t.iter().any(|x| x.contains(s));
    // Legend: group names (escaped in the file, plain after parsing) with counts.
    assert!(has("copper plate (72)"), "{t:?}");
    assert!(has("air & <box> (72)"), "{t:?}");
    // Histogram with its template marks, and the table.
    assert!(has("Quality histogram"));
    for q in ["0.6928", "0.8660", "0.9897"] {
        assert!(t.iter().any(|x| x == q), "mark {q} missing");
    }
    for (k, v) in table() {
        // Long values are cut to the column, with an ellipsis.
        let shown = |s: &str| {
            t.iter().any(|x| {
                x == s
                    || x.strip_suffix('…')
                        .is_some_and(|p| p.len() > 10 && s.starts_with(p))
            })
        };
        assert!(shown(&k) && shown(&v), "row {k} missing: {t:?}");
    }
    // One bar per non-empty bin, counts adding up to the triangles, in bin order.
    let bars: Vec<(f64, u64)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("rect"))
        .filter_map(|n| {
            let title = n.children().find(|c| c.has_tag_name("title"))?.text()?;
            let count: String = title
                .split(": ")
                .nth(1)?
                .chars()
                .filter(char::is_ascii_digit)
                .collect();
            Some((n.attribute("x")?.parse().ok()?, count.parse().ok()?))
        })
        .collect();
    assert!(bars.len() >= 3, "{bars:?}");
    assert_eq!(
        bars.iter().map(|b| b.1).sum::<u64>(),
        m.triangles.len() as u64
    );
    assert!(bars.windows(2).all(|w| w[0].0 < w[1].0));
    let mut expect = [0u64; 20];
    for &q in &m.triangle_quality {
        expect[((q * 20.0).floor() as usize).min(19)] += 1;
    }
    let nonzero: Vec<u64> = expect.iter().copied().filter(|&c| c > 0).collect();
    assert_eq!(bars.iter().map(|b| b.1).collect::<Vec<_>>(), nonzero);
    // Compact: one fill path per colour, not one element per triangle.
    let paths = doc.descendants().filter(|n| n.has_tag_name("path")).count();
    assert!(
        paths < 100,
        "{paths} paths for {} triangles",
        m.triangles.len()
    );
    // usvg (the PNG renderer's parser) takes it too.
    resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default()).expect("usvg parses");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Decodes a PNG into (width, height, RGBA bytes).
fn decode(png_bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut dec = png::Decoder::new(std::io::Cursor::new(png_bytes));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    buf.truncate(info.buffer_size());
    assert_eq!(info.color_type, png::ColorType::Rgba);
    (info.width, info.height, buf)
}

/// Bounding box `[x0, y0, x1, y1]` and count of the pixels of exactly this colour.
fn pixels_of(img: &(u32, u32, Vec<u8>), rgb: [u8; 3]) -> (usize, [u32; 4]) {
    let (w, _, ref px) = *img;
    let mut n = 0;
    let mut b = [u32::MAX, u32::MAX, 0, 0];
    for (k, p) in px.chunks(4).enumerate() {
        if p[..3] == rgb {
            let (x, y) = (k as u32 % w, k as u32 / w);
            n += 1;
            b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    (n, b)
}

#[test]
fn png_decodes_with_the_mesh_in_both_views() {
    let m = board();
    let dir = tmpdir("png");
    let path = dir.join("board.png");
    write_report(&input(&m), &path).expect("report");
    let bytes = std::fs::read(&path).expect("read back");
    let img = decode(&bytes);
    let svg = String::from_utf8(render(&input(&m), ReportFormat::Svg).expect("svg")).expect("utf8");
    let doc = roxmltree::Document::parse(&svg).expect("xml");
    let height: u32 = doc
        .root_element()
        .attribute("height")
        .expect("height")
        .parse()
        .expect("int");
    assert_eq!((img.0, img.1), (WIDTH, height));
    // The first group's colour (#77aadd) fills the left view; the mesh is 2:1, so the
    // region is about 540 × 270 pixels, less its edges.
    let (n, b) = pixels_of(&img, [0x77, 0xaa, 0xdd]);
    assert!(n > 20_000, "{n} pixels of the first group");
    assert!(
        b[2] < 600,
        "first group's colour outside the left view: {b:?}"
    );
    assert!(b[2] - b[0] > 200 && b[3] - b[1] > 200, "{b:?}");
    // The second group's colour (#ee8866) sits to its right, in the same view.
    let (n2, b2) = pixels_of(&img, [0xee, 0x88, 0x66]);
    assert!(n2 > 20_000 && b2[0] > b[0] && b2[2] < 600, "{n2} {b2:?}");
    // The quality view is in the right half: count non-white, non-grey pixels there at
    // the height of the left view's mesh.
    let row = (b[1] + b[3]) / 2;
    let coloured = (620..1180)
        .filter(|&x| {
            let k = 4 * (row * img.0 + x) as usize;
            let p = &img.2[k..k + 3];
            !(p[0] == p[1] && p[1] == p[2])
        })
        .count();
    assert!(
        coloured > 400,
        "only {coloured} coloured pixels across the quality view"
    );
    // Text was drawn (the built-in font): dark pixels in the title row.
    let dark_title = (20..400)
        .flat_map(|x| (15..40).map(move |y| (x, y)))
        .filter(|&(x, y)| img.2[4 * (y * img.0 + x) as usize] < 100)
        .count();
    assert!(
        dark_title > 100,
        "title not drawn ({dark_title} dark pixels)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn html_is_self_contained_with_svg_and_every_row() {
    let m = board();
    let dir = tmpdir("html");
    let path = dir.join("board.html");
    write_report(&input(&m), &path).expect("report");
    let html = std::fs::read_to_string(&path).expect("read back");
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(html.matches("<svg").count(), 1);
    let start = html.find("<svg").expect("inline svg");
    let end = html.find("</svg>").expect("svg end") + "</svg>".len();
    let svg = &html[start..end];
    let doc = roxmltree::Document::parse(svg).expect("inline SVG is well-formed");
    let t = texts(&doc);
    assert!(t.iter().any(|x| x.contains("copper plate")));
    assert!(t.iter().any(|x| x.contains("Quality histogram")));
    // The table is HTML, not SVG text.
    assert!(!t.iter().any(|x| x == "Statistics"));
    for (k, v) in table() {
        let esc = |s: &str| {
            s.replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;")
        };
        let row = format!("<tr><td>{}</td><td>{}</td></tr>", esc(&k), esc(&v));
        assert!(html.contains(&row), "row missing: {row}");
    }
    // Nothing to fetch, nothing to run.
    assert!(!html.contains("<script"));
    assert!(!html.contains("<link"));
    let outside_ns = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    assert!(!outside_ns.contains("http:") && !outside_ns.contains("https:"));
    assert!(!html.contains("src="));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn same_mesh_same_bytes() {
    let m = board();
    let dir = tmpdir("determinism");
    for f in ReportFormat::ALL {
        let a = render(&input(&m), f).expect("first");
        let b = render(&input(&board()), f).expect("second");
        assert!(a == b, "{f:?} differs between runs");
        let path = dir.join(format!("r.{}", f.extension()));
        write_report(&input(&m), &path).expect("write");
        assert!(
            std::fs::read(&path).expect("read") == a,
            "{f:?} file differs"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_extension_lists_the_known_ones() {
    let m = board();
    let dir = tmpdir("ext");
    for name in ["board.jpeg", "board", "board.svg.gz"] {
        let path = dir.join(name);
        let e = write_report(&input(&m), &path).unwrap_err();
        assert!(matches!(e, ReportError::UnknownFormat { .. }), "{e}");
        let msg = e.to_string();
        assert!(msg.contains(".svg, .png, .html"), "{msg}");
        assert!(msg.contains(name), "{msg}");
    }
    assert_eq!(
        std::fs::read_dir(&dir).expect("dir").count(),
        0,
        "something was written"
    );
    // Case does not matter.
    assert_eq!(
        ReportFormat::from_path(Path::new("A.HTML")).expect("html"),
        ReportFormat::Html
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn io_error_names_the_path_and_failures_leave_the_old_file() {
    let m = board();
    let e = write_report(&input(&m), Path::new("/nonexistent-qdc/dir/r.svg")).unwrap_err();
    assert!(matches!(e, ReportError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent-qdc/dir/r.svg"), "{e}");

    let dir = tmpdir("atomic");
    let path = dir.join("r.svg");
    std::fs::write(&path, "old").expect("old file");
    let mut broken = board();
    broken.triangles.push([0, 1, 99_999]);
    broken.triangle_surface.push(1);
    broken.triangle_quality.push(0.5);
    let e = write_report(&input(&broken), &path).unwrap_err();
    assert!(matches!(e, ReportError::InconsistentMesh(_)), "{e}");
    assert!(e.to_string().contains("99999"), "{e}");
    assert_eq!(std::fs::read_to_string(&path).expect("read"), "old");
    // Success replaces it, and no temporary file stays behind.
    write_report(&input(&m), &path).expect("report");
    assert!(std::fs::read_to_string(&path)
        .expect("read")
        .starts_with("<svg"));
    let names: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("r.svg")]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn inconsistent_meshes_are_errors_not_panics() {
    let good = board();
    let mut cases: Vec<(&str, Mesh)> = Vec::new();
    let mut m = good.clone();
    m.triangle_quality.pop();
    cases.push(("triangle_quality", m));
    let mut m = good.clone();
    m.triangle_surface.clear();
    cases.push(("triangle_surface", m));
    let mut m = good.clone();
    m.line_curve.push(1);
    cases.push(("line_curve", m));
    let mut m = good.clone();
    m.lines.push([0, u32::MAX]);
    m.line_curve.push(1);
    cases.push(("4294967295", m));
    let mut m = good.clone();
    m.nodes[0] = [f64::NAN, 0.0];
    cases.push(("non-finite", m));
    for (what, m) in cases {
        for f in ReportFormat::ALL {
            match render(&input(&m), f) {
                Err(ReportError::InconsistentMesh(msg)) => assert!(msg.contains(what), "{msg}"),
                other => panic!("{what}: {other:?}"),
            }
        }
    }
}

#[test]
fn empty_mesh_is_drawn_with_a_notice() {
    let empty = Mesh::default();
    for f in ReportFormat::ALL {
        let bytes = render(&input(&empty), f).expect("an empty mesh still gives a report");
        assert!(!bytes.is_empty());
        if f == ReportFormat::Png {
            let img = decode(&bytes);
            assert_eq!(img.0, WIDTH);
        }
    }
    let svg =
        String::from_utf8(render(&input(&empty), ReportFormat::Svg).expect("svg")).expect("utf8");
    let doc = roxmltree::Document::parse(&svg).expect("xml");
    let t = texts(&doc);
    assert!(
        t.iter().filter(|x| *x == "no triangles").count() >= 3,
        "{t:?}"
    );
    // Curves without triangles are still drawn.
    let mut lines_only = board();
    lines_only.triangles.clear();
    lines_only.triangle_surface.clear();
    lines_only.triangle_quality.clear();
    let svg = String::from_utf8(render(&input(&lines_only), ReportFormat::Svg).expect("svg"))
        .expect("utf8");
    assert!(svg.contains("stroke-width=\"18\""), "model curves missing");
    assert!(svg.contains("no triangles"));
}

#[test]
fn odd_inputs_still_give_valid_documents() {
    // Many surfaces without groups, a name with control characters and markup, a huge
    // coordinate range, an inverted and a degenerate triangle, NaN quality.
    let mut m = grid(30, 3, 1e300, 30, 0.0);
    name_surface(&mut m, 3, 7, "a\u{1}b\u{7}<c>\"d\"\n'e'");
    m.triangles[0].swap(1, 2);
    m.triangle_quality[0] = -0.5;
    m.triangle_quality[1] = f64::NAN;
    let t = m.triangles[2];
    m.triangles[2] = [t[0], t[0], t[1]];
    let title = "title with <markup> & \u{0} zero".to_string();
    let inp = ReportInput {
        mesh: &m,
        title,
        table: vec![("k\u{2}<".into(), "v&\u{3}".into())],
    };
    for f in ReportFormat::ALL {
        let bytes = render(&inp, f).expect("report");
        if f == ReportFormat::Png {
            decode(&bytes);
            continue;
        }
        let s = String::from_utf8(bytes).expect("utf8");
        let start = s.find("<svg").expect("svg");
        let end = s.find("</svg>").expect("end") + 6;
        let doc = roxmltree::Document::parse(&s[start..end]).expect("valid XML");
        let t = texts(&doc);
        assert!(
            t.iter().any(|x| x.contains("more (")),
            "legend overflow line missing: {t:?}"
        );
        assert!(
            t.iter().any(|x| x.contains("surface 1 (no group)")),
            "{t:?}"
        );
    }
}
