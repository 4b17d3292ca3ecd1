//! A report of ten million triangles: bounded file size and memory (its own process, so
//! the peak memory read from `/proc/self/status` is this mesh's).

use std::time::Instant;

use qdconvert::report::{render, ReportFormat, ReportInput, VIEW_PATH_BUDGET};
use qdconvert_exporters::{EntityRef, Mesh, SurfaceEntity};

/// `nx` × `ny` unit cells, two triangles each, all on surface 1, interior nodes moved by up
/// to ±¼ cell (deterministic), so the qualities vary from triangle to triangle.
fn grid(nx: u32, ny: u32) -> Mesh {
    let id = |i: u32, j: u32| j * (nx + 1) + i;
    let nn = ((nx + 1) * (ny + 1)) as usize;
    let nt = (2 * nx * ny) as usize;
    let mut m = Mesh {
        num_partitions: 1,
        nodes: Vec::with_capacity(nn),
        node_entity: vec![EntityRef { dim: 2, tag: 1 }; nn],
        triangles: Vec::with_capacity(nt),
        triangle_surface: vec![1; nt],
        triangle_quality: Vec::with_capacity(nt),
        triangle_depth: vec![0; nt],
        triangle_partition: vec![0; nt],
        surfaces: vec![SurfaceEntity {
            tag: 1,
            boundary: vec![],
            physicals: vec![],
        }],
        ..Mesh::default()
    };
    for j in 0..=ny {
        for i in 0..=nx {
            let inner = i > 0 && i < nx && j > 0 && j < ny;
            let w = |s: u32| {
                let v = (i.wrapping_mul(7919) ^ j.wrapping_mul(104_729) ^ s)
                    .wrapping_mul(2_654_435_761);
                (f64::from(v % 1000) / 1000.0 - 0.5) * 0.5
            };
            let (dx, dy) = if inner { (w(1), w(2)) } else { (0.0, 0.0) };
            m.nodes.push([f64::from(i) + dx, f64::from(j) + dy]);
        }
    }
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            for t in [[a, b, c], [a, c, d]] {
                let [p, q, r] = t.map(|v| m.nodes[v as usize]);
                let area = 0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]));
                let d2 = |u: [f64; 2], v: [f64; 2]| (u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2);
                m.triangles.push(t);
                m.triangle_quality
                    .push(4.0 * 3f64.sqrt() * area / (d2(p, q) + d2(q, r) + d2(r, p)));
            }
        }
    }
    m
}

fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[test]
fn ten_million_triangles() {
    let t = Instant::now();
    let m = grid(3163, 1581);
    assert!(m.triangles.len() >= 10_000_000);
    let built = t.elapsed();
    let mesh_rss = peak_rss();
    let input = ReportInput {
        mesh: &m,
        title: "ten million".into(),
        table: vec![],
    };
    let t = Instant::now();
    let svg = render(&input, ReportFormat::Svg).expect("svg");
    let svg_time = t.elapsed();
    let t = Instant::now();
    let png = render(&input, ReportFormat::Png).expect("png");
    let png_time = t.elapsed();
    eprintln!(
        "{} triangles (built in {built:.2?}): SVG {} bytes in {svg_time:.2?}, PNG {} bytes in {png_time:.2?}",
        m.triangles.len(),
        svg.len(),
        png.len()
    );
    assert!(
        svg.len() < 2 * VIEW_PATH_BUDGET + 600_000,
        "SVG of {} bytes",
        svg.len()
    );
    let text = String::from_utf8(svg).expect("utf8");
    roxmltree::Document::parse(&text).expect("well-formed");
    assert!(text.contains("Triangle edges omitted: 10 001 406 triangles"));
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
    if let (Some(mesh), Some(peak)) = (mesh_rss, peak_rss()) {
        eprintln!(
            "peak resident memory: {} MiB, of which the mesh {} MiB",
            peak >> 20,
            mesh >> 20
        );
        // The report's own working memory stays well below the mesh's size.
        assert!(
            peak - mesh < mesh,
            "report used {} MiB",
            (peak - mesh) >> 20
        );
    }
}
