//! Automatic sizes follow the shape, not the drawing's segment lengths: a curve drawn as a
//! chain of short LINEs (involute gear flanks, a tessellated circle) becomes one polyline
//! edge in healing (`heal::chains`), and the automatic size comes from its length, gaps and
//! curvature (`sizing`), so the mesh does not grow with the number of segments.

use qdconvert::check::sanity_check;
use qdconvert::heal::ActionKind;
use qdconvert::pipeline::{self, ConvertOptions, Sizing};
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit, Meta};
use std::f64::consts::{PI, TAU};

fn add(d: &mut Drawing, kind: &str, c: Curve) {
    let m = Meta::new(kind, Some(format!("{:X}", d.curves.len() + 1)));
    d.add_curve(c, m);
}

/// A spur gear as a CAD program exports it: z teeth of module 4 mm and pressure angle 20°,
/// each flank a radial LINE from the root circle to the base circle and `n` LINEs along the
/// involute to the tip, a tip ARC and a root ARC per tooth, and a bore CIRCLE.
fn gear(n: usize) -> Drawing {
    let (z, m, alpha) = (16usize, 4.0f64, 20f64.to_radians());
    let rp = z as f64 * m / 2.0;
    let (rb, ra, rf) = (rp * alpha.cos(), rp + m, rp - 1.25 * m);
    let inv = |r: f64| {
        let a = (rb / r).acos();
        a.tan() - a
    };
    let half = PI / (2.0 * z as f64) + inv(rp);
    let pol = |r: f64, th: f64| P2::new(r * th.cos(), r * th.sin());
    let mut d = Drawing::new("gear.dxf", LengthUnit::Millimetre);
    for k in 0..z {
        let c = TAU * k as f64 / z as f64;
        for s in [-1.0, 1.0] {
            let mut pts = vec![pol(rf, c + s * half)];
            for i in 0..=n {
                let r = rb + (ra - rb) * i as f64 / n as f64;
                pts.push(pol(r, c + s * (half - inv(r))));
            }
            for w in pts.windows(2) {
                add(&mut d, "LINE", Curve::line(w[0], w[1]));
            }
        }
        let tip = half - inv(ra);
        add(
            &mut d,
            "ARC",
            Curve::arc(P2::new(0.0, 0.0), ra, c - tip, 2.0 * tip),
        );
        add(
            &mut d,
            "ARC",
            Curve::arc(P2::new(0.0, 0.0), rf, c + half, TAU / z as f64 - 2.0 * half),
        );
    }
    add(&mut d, "CIRCLE", Curve::circle(P2::new(0.0, 0.0), 8.0));
    d
}

/// Meshes with the automatic sizes (no size option, as the CLI does).
fn mesh(d: Drawing, join: bool) -> (pipeline::Prepared, qdconvert::pipeline::Converted) {
    let mut opts = ConvertOptions {
        sizing: Sizing::Auto,
        ..Default::default()
    };
    opts.heal.join_chains = join;
    let p = pipeline::prepare(d, &opts, 0.0).unwrap();
    let c = pipeline::mesh_and_write(&p, None, &opts).unwrap();
    sanity_check(&p.model, &c.mesh).unwrap();
    (p, c)
}

#[test]
fn gear_flanks_of_many_lines_mesh_like_few() {
    let (p10, c10) = mesh(gear(10), true);
    let (p100, c100) = mesh(gear(100), true);
    for (p, n) in [(&p10, 10), (&p100, 100)] {
        // one edge per flank: 32 chains of n + 1 LINEs
        assert_eq!(
            p.heal_report.of_kind(ActionKind::Join).count(),
            32,
            "n = {n}"
        );
        assert_eq!(p.model.edges.len(), 32 + 32 + 1, "n = {n}");
    }
    let (t10, t100) = (c10.stats.triangles, c100.stats.triangles);
    eprintln!(
        "gear: {t10} triangles (min angle {:.2}) with 10 LINEs per flank, {t100} ({:.2}) with 100",
        c10.stats.quality.min_angle_deg, c100.stats.quality.min_angle_deg
    );
    // ten times the segments, about the same mesh (the finer flattening sees a little more
    // curvature near the base circle)
    assert!(
        t100 as f64 <= 1.25 * t10 as f64,
        "{t10} -> {t100} triangles"
    );
    // and the quality target holds on both
    for c in [&c10, &c100] {
        let q = &c.stats.quality;
        assert!(q.min_angle_deg >= 15.0, "min angle {}", q.min_angle_deg);
        // the bore is a circle: resolved by its curvature, 16 cells around at least
        assert!(
            c.stats.geometric_error.relative_hausdorff < 3e-3,
            "{:?}",
            c.stats.geometric_error
        );
    }
    // the same drawing with every vertex kept: a cell per 0.06 mm segment along each flank
    let (_, kept) = mesh(gear(100), false);
    eprintln!(
        "gear, every vertex kept: {} triangles",
        kept.stats.triangles
    );
    assert!(
        kept.stats.triangles > 10 * t100,
        "{} triangles with every vertex kept, {t100} joined",
        kept.stats.triangles
    );
}

#[test]
fn a_tessellated_hole_meshes_like_the_circle() {
    let square = |d: &mut Drawing| {
        let c = [(-3.0, -3.0), (3.0, -3.0), (3.0, 3.0), (-3.0, 3.0)].map(|(x, y)| P2::new(x, y));
        for i in 0..4 {
            add(d, "LINE", Curve::line(c[i], c[(i + 1) % 4]));
        }
    };
    let mut exact = Drawing::new("hole.dxf", LengthUnit::Millimetre);
    square(&mut exact);
    add(&mut exact, "CIRCLE", Curve::circle(P2::new(0.0, 0.0), 1.0));
    let mut faceted = Drawing::new("hole.dxf", LengthUnit::Millimetre);
    square(&mut faceted);
    let pts: Vec<P2> = (0..360)
        .map(|k| {
            let a = TAU * k as f64 / 360.0;
            P2::new(a.cos(), a.sin())
        })
        .collect();
    for i in 0..360 {
        add(
            &mut faceted,
            "LINE",
            Curve::line(pts[i], pts[(i + 1) % 360]),
        );
    }
    let (pe, ce) = mesh(exact, true);
    let (pf, cf) = mesh(faceted, true);
    // the 360 LINEs are one closed polyline edge with one vertex
    assert_eq!(pf.model.edges.len(), pe.model.edges.len());
    let (te, tf) = (ce.stats.triangles as f64, cf.stats.triangles as f64);
    eprintln!(
        "hole: circle {te} triangles (min angle {:.2}), 360 LINEs {tf} ({:.2})",
        ce.stats.quality.min_angle_deg, cf.stats.quality.min_angle_deg
    );
    assert!(
        (tf - te).abs() <= 0.2 * te,
        "circle {te} triangles, 360-gon {tf}"
    );
    assert!(cf.stats.quality.min_angle_deg >= 20.0 - 1e-9);
}
