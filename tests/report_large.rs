//! Reports of large meshes: bounded file size, time and memory.
//!
//! A million triangles on a 1000 × 500 grid, once regular (every triangle has
//! Q = √3/2, so the quality view is one region) and once with its interior nodes moved
//! (qualities differ from neighbour to neighbour: the worst case for outlines, which makes
//! the quality view fall back to a raster). The peak memory is read from
//! `/proc/self/status` (Linux), so this file holds one test that runs both one after the
//! other (ten million triangles are in `report_huge.rs`, a process of their own).

use std::time::Instant;

use qdconvert::report::{render, ReportFormat, ReportInput, VIEW_PATH_BUDGET, WIDTH};
use qdconvert_exporters::{
    CurveEntity, EntityRef, Mesh, PhysicalGroup, PointEntity, SurfaceEntity,
};

/// Largest SVG accepted for any mesh: two views at their budget plus the rest.
const SVG_LIMIT: usize = 2 * VIEW_PATH_BUDGET + 600_000;

/// `nx` × `ny` unit cells, two triangles each, left and right half on surfaces 1 and 2
/// (named), the outer boundary as line elements; interior nodes moved by up to
/// `jitter` / 2 in x and y (deterministic).
fn grid(nx: u32, ny: u32, jitter: f64) -> Mesh {
    let mut m = Mesh {
        num_partitions: 1,
        ..Mesh::default()
    };
    let id = |i: u32, j: u32| j * (nx + 1) + i;
    m.nodes.reserve(((nx + 1) * (ny + 1)) as usize);
    for j in 0..=ny {
        for i in 0..=nx {
            let inner = i > 0 && i < nx && j > 0 && j < ny;
            let w = |s: u32| {
                let v = (i.wrapping_mul(7919) ^ j.wrapping_mul(104_729) ^ s)
                    .wrapping_mul(2_654_435_761);
                (f64::from(v % 1000) / 1000.0 - 0.5) * jitter
            };
            let (dx, dy) = if inner { (w(1), w(2)) } else { (0.0, 0.0) };
            m.nodes.push([f64::from(i) + dx, f64::from(j) + dy]);
            m.node_entity.push(EntityRef { dim: 2, tag: 1 });
        }
    }
    let q = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
        let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
        4.0 * 3f64.sqrt() * area / (d(a, b) + d(b, c) + d(c, a))
    };
    let nt = (2 * nx * ny) as usize;
    m.triangles.reserve(nt);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            for t in [[a, b, c], [a, c, d]] {
                let p = t.map(|v| m.nodes[v as usize]);
                m.triangles.push(t);
                m.triangle_surface.push(if i < nx / 2 { 1 } else { 2 });
                m.triangle_quality.push(q(p[0], p[1], p[2]));
            }
        }
    }
    m.triangle_depth = vec![0; nt];
    m.triangle_partition = vec![0; nt];
    let corners = [id(0, 0), id(nx, 0), id(nx, ny), id(0, ny)];
    let ring: Vec<u32> = (0..nx)
        .map(|i| id(i, 0))
        .chain((0..ny).map(|j| id(nx, j)))
        .chain((1..=nx).rev().map(|i| id(i, ny)))
        .chain((1..=ny).rev().map(|j| id(0, j)))
        .collect();
    for k in 0..ring.len() {
        m.lines.push([ring[k], ring[(k + 1) % ring.len()]]);
        m.line_curve.push(1);
    }
    m.points.push(PointEntity {
        tag: 1,
        node: corners[0],
        physicals: vec![],
    });
    m.curves.push(CurveEntity {
        tag: 1,
        start: 1,
        end: 1,
        physicals: vec![],
    });
    for (s, name) in [(1, "substrate"), (2, "air box")] {
        m.surfaces.push(SurfaceEntity {
            tag: s,
            boundary: vec![],
            physicals: vec![s],
        });
        m.physical_groups.push(PhysicalGroup {
            dim: 2,
            tag: s,
            name: name.into(),
        });
    }
    m
}

/// Peak resident memory of this process so far, bytes (Linux; `None` elsewhere).
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn png_size(bytes: &[u8]) -> (u32, u32) {
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let reader = dec.read_info().expect("PNG header");
    let info = reader.info();
    (info.width, info.height)
}

/// Renders SVG and PNG of `mesh`, checks the sizes, and returns the SVG.
fn check(label: &str, mesh: &Mesh) -> String {
    let input = ReportInput {
        mesh,
        title: label.into(),
        table: vec![("triangles".into(), mesh.triangles.len().to_string())],
    };
    let t = Instant::now();
    let svg = render(&input, ReportFormat::Svg).expect("svg");
    let svg_time = t.elapsed();
    let t = Instant::now();
    let png = render(&input, ReportFormat::Png).expect("png");
    let png_time = t.elapsed();
    let (w, _) = png_size(&png);
    assert_eq!(w, WIDTH);
    eprintln!(
        "{label}: {} triangles, SVG {} bytes in {:.2?}, PNG {} bytes in {:.2?} (SVG + render)",
        mesh.triangles.len(),
        svg.len(),
        svg_time,
        png.len(),
        png_time
    );
    assert!(
        svg.len() < SVG_LIMIT,
        "{label}: SVG of {} bytes, over {SVG_LIMIT}",
        svg.len()
    );
    let text = String::from_utf8(svg).expect("utf8");
    roxmltree::Document::parse(&text).expect("well-formed");
    text
}

#[test]
fn a_million_triangles_give_a_small_svg_in_bounded_memory() {
    let before = peak_rss();
    let regular = grid(1000, 500, 0.0);
    assert_eq!(regular.triangles.len(), 1_000_000);
    let svg = check("regular", &regular);
    // One region per colour: tiny, no raster, edges left out and said so.
    assert!(
        svg.len() < 100_000,
        "regular grid SVG is {} bytes",
        svg.len()
    );
    assert!(!svg.contains("<image"));
    assert!(svg.contains("Triangle edges omitted: 1 000 000 triangles"));
    drop(regular);

    let jittered = grid(1000, 500, 0.5);
    jittered.validate().expect("valid mesh");
    let svg = check("jittered", &jittered);
    assert!(
        svg.contains("<image"),
        "the quality view should be a raster"
    );
    assert!(svg.contains("Quality view drawn as a 560 × 560 raster"));
    // The group view is still vector: two regions and the outline.
    assert!(svg.contains("substrate (500 000)") && svg.contains("air box (500 000)"));
    drop(jittered);

    if let (Some(b), Some(a)) = (before, peak_rss()) {
        eprintln!(
            "peak resident memory: {} MiB (before the meshes: {} MiB)",
            a >> 20,
            b >> 20
        );
        assert!(a < 1 << 30, "peak memory {} MiB", a >> 20);
    }
}
