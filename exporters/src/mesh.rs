//! The neutral mesh every writer works from.
//!
//! The engine produces a [`Mesh`]; writers only read it. Every node and element carries the
//! model entity it is classified on (thesis §1.1: each mesh entity is linked to one model
//! entity), so writers can reproduce the model topology (Gmsh `$Entities`), physical groups
//! and per-element fields without knowing anything of meshing.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A model entity: dimension (0 vertex, 1 curve, 2 surface) and its tag, 1-based within its
/// dimension (Gmsh convention).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EntityRef {
    /// 0, 1 or 2.
    pub dim: u8,
    /// Tag, ≥ 1.
    pub tag: u32,
}

/// A model vertex of the output topology.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointEntity {
    /// Tag (≥ 1).
    pub tag: u32,
    /// Index of its node in [`Mesh::nodes`].
    pub node: u32,
    /// Physical group tags (dimension 0) it belongs to.
    pub physicals: Vec<u32>,
}

/// A model curve (edge) of the output topology.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurveEntity {
    /// Tag (≥ 1).
    pub tag: u32,
    /// Tags of the bounding points: start and end (equal for a closed curve).
    pub start: u32,
    /// End point tag.
    pub end: u32,
    /// Physical group tags (dimension 1).
    pub physicals: Vec<u32>,
}

/// A model surface (face, or the exterior region when it is meshed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceEntity {
    /// Tag (≥ 1).
    pub tag: u32,
    /// Bounding curves, signed: positive when the curve runs with the surface's boundary
    /// orientation (surface on its left), negative otherwise. Outer loop first, then holes.
    pub boundary: Vec<i64>,
    /// Physical group tags (dimension 2).
    pub physicals: Vec<u32>,
}

/// A named physical group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicalGroup {
    /// Dimension of its entities.
    pub dim: u8,
    /// Tag, ≥ 1, unique within the dimension.
    pub tag: u32,
    /// Name (non-empty, no double quotes).
    pub name: String,
}

/// The 3D plane the 2D mesh lies in: node `(x, y)` is at `origin + x u + y v`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Origin.
    pub origin: [f64; 3],
    /// Unit x direction.
    pub u: [f64; 3],
    /// Unit y direction.
    pub v: [f64; 3],
}

impl Plane {
    /// 3D coordinates of a 2D point.
    pub fn to_3d(&self, p: [f64; 2]) -> [f64; 3] {
        [
            self.origin[0] + p[0] * self.u[0] + p[1] * self.v[0],
            self.origin[1] + p[0] * self.u[1] + p[1] * self.v[1],
            self.origin[2] + p[0] * self.u[2] + p[1] * self.v[2],
        ]
    }
}

/// A triangle mesh of a planar model, classified on the model's topology: linear, or of
/// second order when [`Mesh::triangle_mid`] and [`Mesh::line_mid`] give the mid-edge nodes.
///
/// Invariants (checked by [`Mesh::validate`]): every per-node vector has `nodes.len()`
/// entries and every per-element vector the length of its element list; node indices are
/// in range; every referenced entity tag exists; triangles are counter-clockwise.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    /// Node coordinates in the model plane, model units.
    pub nodes: Vec<[f64; 2]>,
    /// The entity each node is classified on (its lowest-dimensional one).
    pub node_entity: Vec<EntityRef>,
    /// Triangles, counter-clockwise, as node indices.
    pub triangles: Vec<[u32; 3]>,
    /// Surface tag of each triangle.
    pub triangle_surface: Vec<u32>,
    /// Line elements along model curves, oriented with the curve.
    pub lines: Vec<[u32; 2]>,
    /// Curve tag of each line element.
    pub line_curve: Vec<u32>,
    /// Model vertices (point elements), in tag order.
    pub points: Vec<PointEntity>,
    /// Model curves.
    pub curves: Vec<CurveEntity>,
    /// Model surfaces.
    pub surfaces: Vec<SurfaceEntity>,
    /// Physical groups.
    pub physical_groups: Vec<PhysicalGroup>,
    /// Per-triangle quality Q = 4√3 A / (h1² + h2² + h3²) (thesis eq. 3.1).
    pub triangle_quality: Vec<f64>,
    /// Per-triangle depth of the quadtree cell it was made in.
    pub triangle_depth: Vec<u8>,
    /// Per-triangle subdomain: the partition it belongs to (0-based), or, when the mesh is
    /// not partitioned, 0 for all.
    pub triangle_partition: Vec<u32>,
    /// Number of partitions (1 when not partitioned). Partition interfaces are quadtree cell
    /// sides, hence straight (thesis §1.5).
    pub num_partitions: u32,
    /// The 3D plane of the model, when it came from a 3D file.
    pub plane: Option<Plane>,
    /// Unit of the coordinates (`"mm"` or `""` when unknown).
    pub unit: String,
    /// Second order: the mid-edge node of each triangle side (entry `k` on the side from
    /// corner `k` to corner `k + 1`), one entry per triangle; empty for a linear mesh.
    pub triangle_mid: Vec<[u32; 3]>,
    /// Second order: the mid node of each line element; empty for a linear mesh.
    pub line_mid: Vec<u32>,
}

/// A [`Mesh`] that breaks its own invariants (a bug in the producer).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("inconsistent mesh: {0}")]
pub struct MeshError(pub String);

/// Twice the signed area of `abc` in units of the power of two nearest above its largest
/// coordinate difference: the sign of the true area for coordinates of any magnitude (a
/// triangle 1e200 or 1e-200 wide, whose area itself over- or underflows).
fn scaled_area2(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1], c[0] - a[0], c[1] - a[1]];
    let m = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let d = if m > 0.0 && m.is_finite() {
        // the scale is a power of two, so dividing by it is exact
        let e = ((m.to_bits() >> 52) & 0x7ff) as i32 - 1023;
        let s = 2f64.powi(-e.clamp(-1000, 1000));
        d.map(|x| x * s)
    } else {
        d
    };
    d[0] * d[3] - d[1] * d[2]
}

impl Mesh {
    /// Checks the invariants listed on [`Mesh`].
    pub fn validate(&self) -> Result<(), MeshError> {
        let n = self.nodes.len();
        let e = |m: String| Err(MeshError(m));
        if self.node_entity.len() != n {
            return e(format!(
                "{} nodes but {} node classifications",
                n,
                self.node_entity.len()
            ));
        }
        let nt = self.triangles.len();
        for (name, len) in [
            ("triangle_surface", self.triangle_surface.len()),
            ("triangle_quality", self.triangle_quality.len()),
            ("triangle_depth", self.triangle_depth.len()),
            ("triangle_partition", self.triangle_partition.len()),
        ] {
            if len != nt {
                return e(format!("{nt} triangles but {len} entries in {name}"));
            }
        }
        if self.line_curve.len() != self.lines.len() {
            return e(format!(
                "{} lines but {} line_curve entries",
                self.lines.len(),
                self.line_curve.len()
            ));
        }
        if self.num_partitions == 0 {
            return e("num_partitions is 0".into());
        }
        if self.is_quadratic() || !self.line_mid.is_empty() {
            if self.triangle_mid.len() != nt || self.line_mid.len() != self.lines.len() {
                return e(format!(
                    "second order: {} triangle and {} line mid-node entries for {nt} triangles and {} lines",
                    self.triangle_mid.len(),
                    self.line_mid.len(),
                    self.lines.len()
                ));
            }
            if let Some(i) = self
                .triangle_mid
                .iter()
                .flatten()
                .chain(&self.line_mid)
                .position(|&v| v as usize >= n)
            {
                return e(format!("mid-edge node entry {i} is out of range"));
            }
        }
        if let Some(i) = self
            .nodes
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return e(format!("node {i} is not finite: {:?}", self.nodes[i]));
        }
        let surf = TagSet::new(self.surfaces.iter().map(|s| s.tag));
        let curv = TagSet::new(self.curves.iter().map(|c| c.tag));
        let pts = TagSet::new(self.points.iter().map(|p| p.tag));
        // what is wrong with triangle i, if anything (the first fault found in order)
        let triangle_fault = |i: usize| -> Option<String> {
            let t = &self.triangles[i];
            if t.iter().any(|&v| v as usize >= n) {
                return Some(format!("triangle {i} has a node out of range: {t:?}"));
            }
            if !surf.contains(&self.triangle_surface[i]) {
                return Some(format!(
                    "triangle {i} on unknown surface {}",
                    self.triangle_surface[i]
                ));
            }
            if self.triangle_partition[i] >= self.num_partitions {
                return Some(format!(
                    "triangle {i} in partition {} of {}",
                    self.triangle_partition[i], self.num_partitions
                ));
            }
            let [a, b, c] = t.map(|v| self.nodes[v as usize]);
            let area2 = scaled_area2(a, b, c);
            // Written so that a NaN area fails too.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(area2 > 0.0) {
                return Some(format!(
                    "triangle {i} {t:?} at {a:?}, {b:?}, {c:?} is not counter-clockwise (2A = {area2})"
                ));
            }
            None
        };
        // searched in parallel; the error names the first faulty triangle, as one loop would
        if let Some(i) = (0..nt)
            .into_par_iter()
            .with_min_len(1 << 14)
            .find_first(|&i| triangle_fault(i).is_some())
        {
            return e(triangle_fault(i).expect("a faulty triangle"));
        }
        for (i, l) in self.lines.iter().enumerate() {
            if l.iter().any(|&v| v as usize >= n) {
                return e(format!("line {i} has a node out of range: {l:?}"));
            }
            if !curv.contains(&self.line_curve[i]) {
                return e(format!("line {i} on unknown curve {}", self.line_curve[i]));
            }
        }
        for p in &self.points {
            if p.node as usize >= n {
                return e(format!("point {} has node {} out of range", p.tag, p.node));
            }
        }
        for c in &self.curves {
            if !pts.contains(&c.start) || !pts.contains(&c.end) {
                return e(format!(
                    "curve {} bounded by unknown points {} / {}",
                    c.tag, c.start, c.end
                ));
            }
        }
        for s in &self.surfaces {
            if let Some(b) = s
                .boundary
                .iter()
                .find(|b| !curv.contains(&(b.unsigned_abs() as u32)))
            {
                return e(format!("surface {} bounded by unknown curve {b}", s.tag));
            }
        }
        for (i, r) in self.node_entity.iter().enumerate() {
            let ok = match r.dim {
                0 => pts.contains(&r.tag),
                1 => curv.contains(&r.tag),
                2 => surf.contains(&r.tag),
                _ => false,
            };
            if !ok {
                return e(format!("node {i} classified on unknown entity {r:?}"));
            }
        }
        let mut seen = std::collections::HashSet::new();
        for g in &self.physical_groups {
            if g.name.is_empty() || g.name.contains('"') {
                return e(format!(
                    "physical group {} has an unusable name {:?}",
                    g.tag, g.name
                ));
            }
            if !seen.insert((g.dim, g.tag)) {
                return e(format!(
                    "physical group dim {} tag {} defined twice",
                    g.dim, g.tag
                ));
            }
        }
        Ok(())
    }

    /// True for a second-order mesh (6-node triangles, 3-node lines).
    pub fn is_quadratic(&self) -> bool {
        !self.triangle_mid.is_empty()
    }

    /// Bounding box of the nodes, `[min, max]`.
    pub fn bbox(&self) -> [[f64; 2]; 2] {
        let mut b = [[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]];
        for p in &self.nodes {
            for k in 0..2 {
                b[0][k] = b[0][k].min(p[k]);
                b[1][k] = b[1][k].max(p[k]);
            }
        }
        b
    }
}

/// The tags of one kind of entity, for the per-element lookups of [`Mesh::validate`]: a
/// table indexed by tag when the tags are small (as writers number them, 1..n), else a hash
/// set (a lookup per triangle and per node, millions on a large mesh).
enum TagSet {
    /// `table[tag]` tells whether `tag` is there.
    Table(Vec<bool>),
    /// Any tags.
    Set(std::collections::HashSet<u32>),
}

impl TagSet {
    fn new(tags: impl Iterator<Item = u32> + Clone) -> TagSet {
        let (count, max) = tags
            .clone()
            .fold((0usize, 0u32), |(n, m), t| (n + 1, m.max(t)));
        if (max as usize) <= 4 * count + 1024 {
            let mut table = vec![false; max as usize + 1];
            for t in tags {
                table[t as usize] = true;
            }
            TagSet::Table(table)
        } else {
            TagSet::Set(tags.collect())
        }
    }

    #[inline]
    fn contains(&self, tag: &u32) -> bool {
        match self {
            TagSet::Table(t) => t.get(*tag as usize).copied().unwrap_or(false),
            TagSet::Set(s) => s.contains(tag),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{scaled_area2, TagSet};

    /// Both forms of the tag set answer as a hash set of the same tags does: small tags (a
    /// table), and a few huge ones (a set), for tags in, between and beyond them.
    #[test]
    fn tag_sets_answer_as_a_hash_set() {
        for tags in [vec![1u32, 2, 3, 7, 40], vec![5, 4_000_000_000, 17], vec![]] {
            let set: std::collections::HashSet<u32> = tags.iter().copied().collect();
            let t = TagSet::new(tags.iter().copied());
            let big = tags.iter().any(|&x| x > 10_000);
            assert_eq!(matches!(t, TagSet::Set(_)), big, "{tags:?}");
            for q in [
                0u32,
                1,
                2,
                3,
                4,
                6,
                7,
                8,
                17,
                40,
                41,
                2000,
                4_000_000_000,
                u32::MAX,
            ] {
                assert_eq!(t.contains(&q), set.contains(&q), "{tags:?}: {q}");
            }
        }
    }

    #[test]
    fn orientation_at_any_magnitude() {
        for s in [1.0, 1e-200, 1e200, 1e-300, 1e300] {
            let (a, b, c) = ([0.0, 0.0], [s, 0.0], [s, s]);
            assert!(scaled_area2(a, b, c) > 0.0, "scale {s}");
            assert!(scaled_area2(a, c, b) < 0.0, "scale {s}");
            assert_eq!(scaled_area2(a, b, [2.0 * s, 0.0]), 0.0, "scale {s}");
        }
    }
}
