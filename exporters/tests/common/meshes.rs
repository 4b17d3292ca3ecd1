//! Small meshes built by hand on a structured grid, with exact classification.
//!
//! A grid of `nx` × `ny` square cells of side `h`, each cut into two counter-clockwise
//! triangles along its rising diagonal:
//!
//! ```text
//!   (i,j+1) +-----+ (i+1,j+1)
//!           |   / |
//!           | /   |
//!     (i,j) +-----+ (i+1,j)
//! ```
//!
//! Model curves are runs of grid nodes (outer boundary split at the corners, an optional
//! vertical face split, an optional hole, an optional embedded segment); points are their
//! ends. Every node is classified on its lowest-dimensional entity and every surface's
//! signed boundary is derived from which side of each curve its triangles are.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use qdconvert_exporters::{
    CurveEntity, EntityRef, Mesh, PhysicalGroup, Plane, PointEntity, SurfaceEntity,
};

/// What to build.
pub struct Grid {
    pub nx: u32,
    pub ny: u32,
    pub h: f64,
    pub origin: [f64; 2],
    /// Removed cells `[i0, i1) × [j0, j1)`, strictly inside the grid.
    pub hole: Option<[u32; 4]>,
    /// Cells with `i < k` are surface 1, the others surface 2, sharing the curve `x = k`.
    pub split: Option<u32>,
    /// Embedded segment on grid line `j` from `i0` to `i1`: `(j, i0, i1)`.
    pub embedded: Option<(u32, u32, u32)>,
    /// Partition of cell `(i, j)`.
    pub partition: fn(u32, u32) -> u32,
    pub num_partitions: u32,
}

impl Default for Grid {
    fn default() -> Self {
        Grid {
            nx: 1,
            ny: 1,
            h: 1.0,
            origin: [0.0, 0.0],
            hole: None,
            split: None,
            embedded: None,
            partition: |_, _| 0,
            num_partitions: 1,
        }
    }
}

fn quality(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
    let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    4.0 * 3f64.sqrt() * area / (d(a, b) + d(b, c) + d(c, a))
}

impl Grid {
    /// Builds the mesh.
    pub fn build(&self) -> Mesh {
        let (nx, ny) = (self.nx, self.ny);
        let in_hole_cell = |i: u32, j: u32| {
            self.hole
                .is_some_and(|[i0, i1, j0, j1]| i >= i0 && i < i1 && j >= j0 && j < j1)
        };
        let in_hole_node = |i: u32, j: u32| {
            self.hole
                .is_some_and(|[i0, i1, j0, j1]| i > i0 && i < i1 && j > j0 && j < j1)
        };
        let mut id: HashMap<(u32, u32), u32> = HashMap::new();
        let mut m = Mesh {
            num_partitions: self.num_partitions,
            unit: "mm".into(),
            ..Mesh::default()
        };
        for j in 0..=ny {
            for i in 0..=nx {
                if !in_hole_node(i, j) {
                    id.insert((i, j), m.nodes.len() as u32);
                    m.nodes.push([
                        self.origin[0] + self.h * i as f64,
                        self.origin[1] + self.h * j as f64,
                    ]);
                }
            }
        }
        let surface_of = |i: u32| match self.split {
            Some(k) if i >= k => 2,
            _ => 1,
        };
        let mut cell_of_node_surface: HashMap<u32, u32> = HashMap::new();
        for j in 0..ny {
            for i in 0..nx {
                if in_hole_cell(i, j) {
                    continue;
                }
                let (a, b, c, d) = (
                    id[&(i, j)],
                    id[&(i + 1, j)],
                    id[&(i + 1, j + 1)],
                    id[&(i, j + 1)],
                );
                let s = surface_of(i);
                for t in [[a, b, c], [a, c, d]] {
                    let p = t.map(|v| m.nodes[v as usize]);
                    m.triangles.push(t);
                    m.triangle_surface.push(s);
                    m.triangle_quality.push(quality(p[0], p[1], p[2]));
                    m.triangle_depth.push(((i + j) % 4) as u8);
                    m.triangle_partition.push((self.partition)(i, j));
                    for v in t {
                        cell_of_node_surface.entry(v).or_insert(s);
                    }
                }
            }
        }

        // Curves as runs of grid nodes, in tag order.
        let mut runs: Vec<Vec<(u32, u32)>> = Vec::new();
        let run = |a: (u32, u32), b: (u32, u32)| -> Vec<(u32, u32)> {
            let n = a.0.abs_diff(b.0).max(a.1.abs_diff(b.1));
            (0..=n)
                .map(|s| {
                    let t = |p: u32, q: u32| {
                        if q >= p {
                            p + s * (q - p) / n
                        } else {
                            p - s * (p - q) / n
                        }
                    };
                    (t(a.0, b.0), t(a.1, b.1))
                })
                .collect()
        };
        match self.split {
            Some(k) => {
                runs.push(run((0, 0), (k, 0)));
                runs.push(run((k, 0), (nx, 0)));
                runs.push(run((nx, 0), (nx, ny)));
                runs.push(run((nx, ny), (k, ny)));
                runs.push(run((k, ny), (0, ny)));
                runs.push(run((0, ny), (0, 0)));
                runs.push(run((k, 0), (k, ny)));
            }
            None => {
                runs.push(run((0, 0), (nx, 0)));
                runs.push(run((nx, 0), (nx, ny)));
                runs.push(run((nx, ny), (0, ny)));
                runs.push(run((0, ny), (0, 0)));
            }
        }
        if let Some([i0, i1, j0, j1]) = self.hole {
            runs.push(run((i0, j0), (i0, j1)));
            runs.push(run((i0, j1), (i1, j1)));
            runs.push(run((i1, j1), (i1, j0)));
            runs.push(run((i1, j0), (i0, j0)));
        }
        if let Some((j, i0, i1)) = self.embedded {
            runs.push(run((i0, j), (i1, j)));
        }

        // Points at run ends, tags in first-seen order.
        let mut point_tag: BTreeMap<u32, u32> = BTreeMap::new();
        let mut point_order: Vec<u32> = Vec::new();
        for r in &runs {
            for end in [r[0], r[r.len() - 1]] {
                let v = id[&end];
                if let std::collections::btree_map::Entry::Vacant(e) = point_tag.entry(v) {
                    e.insert(point_order.len() as u32 + 1);
                    point_order.push(v);
                }
            }
        }
        for (k, &v) in point_order.iter().enumerate() {
            m.points.push(PointEntity {
                tag: k as u32 + 1,
                node: v,
                physicals: vec![],
            });
        }
        let mut curve_of_node: HashMap<u32, u32> = HashMap::new();
        for (c, r) in runs.iter().enumerate() {
            let tag = c as u32 + 1;
            let vs: Vec<u32> = r.iter().map(|p| id[p]).collect();
            for w in vs.windows(2) {
                m.lines.push([w[0], w[1]]);
                m.line_curve.push(tag);
            }
            for &v in &vs[1..vs.len() - 1] {
                curve_of_node.insert(v, tag);
            }
            m.curves.push(CurveEntity {
                tag,
                start: point_tag[&vs[0]],
                end: point_tag[&vs[vs.len() - 1]],
                physicals: vec![],
            });
        }
        for v in 0..m.nodes.len() as u32 {
            let e = if let Some(&t) = point_tag.get(&v) {
                EntityRef { dim: 0, tag: t }
            } else if let Some(&c) = curve_of_node.get(&v) {
                EntityRef { dim: 1, tag: c }
            } else {
                EntityRef {
                    dim: 2,
                    tag: cell_of_node_surface.get(&v).copied().unwrap_or(1),
                }
            };
            m.node_entity.push(e);
        }

        // Surface boundaries from the side each curve's first line has each surface on.
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for (t, tri) in m.triangles.iter().enumerate() {
            for k in 0..3 {
                directed.insert((tri[k], tri[(k + 1) % 3]), m.triangle_surface[t]);
            }
        }
        let surfaces: BTreeSet<u32> = m.triangle_surface.iter().copied().collect();
        for s in surfaces {
            let mut boundary = Vec::new();
            for (c, r) in runs.iter().enumerate() {
                let (a, b) = (id[&r[0]], id[&r[1]]);
                let left = directed.get(&(a, b)).copied();
                let right = directed.get(&(b, a)).copied();
                if left == right {
                    continue; // embedded in one surface
                }
                if left == Some(s) {
                    boundary.push(c as i64 + 1);
                } else if right == Some(s) {
                    boundary.push(-(c as i64 + 1));
                }
            }
            m.surfaces.push(SurfaceEntity {
                tag: s,
                boundary,
                physicals: vec![],
            });
        }
        m
    }
}

/// Adds a physical group over the given entities.
pub fn group(m: &mut Mesh, dim: u8, tag: u32, name: &str, entities: &[u32]) {
    m.physical_groups.push(PhysicalGroup {
        dim,
        tag,
        name: name.into(),
    });
    for &e in entities {
        let list = match dim {
            0 => {
                &mut m
                    .points
                    .iter_mut()
                    .find(|p| p.tag == e)
                    .expect("point")
                    .physicals
            }
            1 => {
                &mut m
                    .curves
                    .iter_mut()
                    .find(|c| c.tag == e)
                    .expect("curve")
                    .physicals
            }
            _ => {
                &mut m
                    .surfaces
                    .iter_mut()
                    .find(|s| s.tag == e)
                    .expect("surface")
                    .physicals
            }
        };
        list.push(tag);
    }
}

/// Two triangles in the unit square; no physical groups.
pub fn two_triangles() -> Mesh {
    Grid::default().build()
}

/// A 3 × 3 square with a 1 × 1 hole and an embedded edge below it; groups on the face,
/// the hole's curves and one end of the embedded edge.
pub fn square_with_hole() -> Mesh {
    let mut m = Grid {
        nx: 6,
        ny: 6,
        h: 0.5,
        hole: Some([2, 4, 2, 4]),
        embedded: Some((1, 1, 4)),
        ..Grid::default()
    }
    .build();
    group(&mut m, 2, 1, "copper plate", &[1]);
    group(&mut m, 1, 10, "hole_wall", &[5, 6, 7, 8]);
    let probe = m.curves[8].start;
    group(&mut m, 0, 20, "probe", &[probe]);
    m
}

/// Two faces sharing an edge, with physical names; the board group holds both faces.
pub fn two_faces() -> Mesh {
    let mut m = Grid {
        nx: 4,
        ny: 2,
        split: Some(2),
        ..Grid::default()
    }
    .build();
    group(&mut m, 2, 1, "left", &[1]);
    group(&mut m, 2, 2, "right", &[2]);
    group(&mut m, 2, 3, "board", &[1, 2]);
    group(&mut m, 1, 4, "interface", &[7]);
    group(&mut m, 1, 5, "outer", &[1, 2, 3, 4, 5, 6]);
    m.plane = Some(Plane {
        origin: [10.0, 20.0, 5.0],
        u: [1.0, 0.0, 0.0],
        v: [0.0, 0.6, 0.8],
    });
    m
}

/// Two faces in four partitions: vertical interfaces inside each face, a horizontal one in
/// the left face, and one running along the shared edge; three partitions meet at (3, 2).
pub fn partitioned() -> Mesh {
    let mut m = Grid {
        nx: 8,
        ny: 4,
        h: 0.25,
        origin: [-1.0, 2.0],
        split: Some(4),
        partition: |i, j| {
            if j >= 2 && i < 4 {
                3
            } else if i < 3 {
                0
            } else if i < 6 {
                1
            } else {
                2
            }
        },
        num_partitions: 4,
        ..Grid::default()
    }
    .build();
    group(&mut m, 2, 1, "left", &[1]);
    group(&mut m, 2, 2, "right", &[2]);
    group(&mut m, 1, 3, "interface", &[7]);
    group(&mut m, 1, 4, "outer", &[1, 2, 3, 4, 5, 6]);
    group(&mut m, 0, 5, "corner", &[1]);
    m
}

/// The square with a hole, in two partitions split at x = 1.5: the interface is cut in two
/// by the hole and crosses the embedded edge.
pub fn partitioned_hole() -> Mesh {
    let mut m = Grid {
        nx: 6,
        ny: 6,
        h: 0.5,
        hole: Some([2, 4, 2, 4]),
        embedded: Some((1, 1, 4)),
        partition: |i, _| u32::from(i >= 3),
        num_partitions: 2,
        ..Grid::default()
    }
    .build();
    group(&mut m, 2, 1, "plate", &[1]);
    group(&mut m, 1, 2, "embedded", &[9]);
    m
}

/// Two faces with a scattered three-way partition: partitions touching only at a corner,
/// interface points everywhere, pieces of one partition in several parts.
pub fn partitioned_scattered() -> Mesh {
    let mut m = Grid {
        nx: 6,
        ny: 5,
        split: Some(3),
        partition: |i, j| (i.wrapping_mul(7919) ^ j.wrapping_mul(104_729) ^ (i * j)) % 3,
        num_partitions: 3,
        ..Grid::default()
    }
    .build();
    group(&mut m, 2, 1, "left", &[1]);
    group(&mut m, 2, 2, "right", &[2]);
    group(&mut m, 1, 3, "shared", &[7]);
    m
}

/// All named cases.
pub fn cases() -> Vec<(&'static str, Mesh)> {
    vec![
        ("two_triangles", two_triangles()),
        ("square_with_hole", square_with_hole()),
        ("two_faces", two_faces()),
        ("partitioned", partitioned()),
        ("partitioned_hole", partitioned_hole()),
        ("partitioned_scattered", partitioned_scattered()),
    ]
}
