//! Property tests: random polygons with holes and random MCPs always give a mesh that
//! passes the invariant checker.

use proptest::prelude::*;
use qdconvert::check::sanity_check;
use qdconvert::model::{Mcp, ModelBuilder};
use qdconvert::{mesh_model, MeshOptions};
use qdconvert_geom::P2;
use std::f64::consts::TAU;

#[derive(Debug, Clone)]
struct Case {
    radii: Vec<f64>,
    jitter: Vec<f64>,
    holes: Vec<(bool, f64, u8)>,
    face_mcp: u8,
    edge_mcp: Vec<u8>,
    offset: (f64, f64),
    scale: f64,
    exterior: bool,
}

fn case() -> impl Strategy<Value = Case> {
    (6usize..14, 0usize..4).prop_flat_map(|(n, h)| {
        (
            prop::collection::vec(0.6f64..1.0, n),
            prop::collection::vec(-0.3f64..0.3, n),
            prop::collection::vec((any::<bool>(), 0.03f64..0.09, 3u8..6), h),
            0u8..5,
            prop::collection::vec(0u8..7, n),
            (-100.0f64..100.0, -100.0f64..100.0),
            prop::sample::select(vec![1e-3, 1.0, 37.0, 1e4]),
            any::<bool>(),
        )
            .prop_map(
                |(radii, jitter, holes, face_mcp, edge_mcp, offset, scale, exterior)| Case {
                    radii,
                    jitter,
                    holes,
                    face_mcp,
                    edge_mcp,
                    offset,
                    scale,
                    exterior,
                },
            )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_polygons_with_holes(c in case()) {
        let n = c.radii.len();
        let map = |p: P2| P2::new(c.offset.0 + c.scale * p.x, c.offset.1 + c.scale * p.y);
        let mut b = ModelBuilder::new();
        let pts: Vec<P2> = (0..n)
            .map(|i| {
                let a = (i as f64 + 0.5 + c.jitter[i]) * TAU / n as f64;
                map(P2::new(c.radii[i] * a.cos(), c.radii[i] * a.sin()))
            })
            .collect();
        let (outer, _) = b.polygon(&pts);
        for (k, u) in outer.uses.iter().enumerate() {
            if c.edge_mcp[k] > 0 {
                b.edge_attrs(u.edge).mcp = Some(Mcp::Depth(c.edge_mcp[k]));
            }
        }
        let mut holes = Vec::new();
        let m = c.holes.len().max(1) as f64;
        for (k, &(round, r, sides)) in c.holes.iter().enumerate() {
            let a = k as f64 * TAU / m;
            let center = P2::new(0.3 * a.cos(), 0.3 * a.sin());
            if round {
                holes.push(b.circle(map(center), r * c.scale));
            } else {
                let poly: Vec<P2> = (0..sides)
                    .map(|j| {
                        let t = j as f64 * TAU / sides as f64 + 0.1;
                        map(center + P2::new(r * t.cos(), r * t.sin()))
                    })
                    .collect();
                holes.push(b.polygon(&poly).0);
            }
        }
        let f = b.face(outer, holes);
        b.face_attrs(f).mcp = Some(Mcp::Depth(c.face_mcp));
        let model = b.build().unwrap();
        let mut o = MeshOptions { exterior: c.exterior, ..MeshOptions::default() };
        o.partition.margin = if c.exterior { 0.1 } else { 0.0 };
        let r = mesh_model(&model, &o).unwrap();
        let rep = sanity_check(&model, &r.mesh).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(rep.holes[&1], c.holes.len());
    }
}
