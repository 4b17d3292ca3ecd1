//! The topology of a partitioned mesh, as Gmsh's `$PartitionedEntities` describe it.
//!
//! Every model entity is split into pieces, one per set of partitions it is shared by, and
//! the partition interfaces become entities of their own, so that every node lies on
//! exactly one (piece) entity and Gmsh can rebuild each part. For partition tags `P`
//! (the mesh's 0-based [`Mesh::triangle_partition`](crate::Mesh) + 1):
//!
//! - A triangle of surface `s` in partition `p` lies on the piece `(surface s, {p})`.
//! - A line of curve `c` lies on `(curve c, L)`, `L` the partitions of the triangles on
//!   either side of it (one partition, or two when the curve runs along an interface).
//! - A model vertex becomes `(point t, S)`, `S` the partitions of the triangles around it.
//! - Inside a surface, an edge between triangles of different partitions is an interface
//!   edge; the interface edges of surface `s` between partitions `{a, b}` form the
//!   interface curve `(surface s, {a, b})` (a curve piece whose parent is a surface, as in
//!   Gmsh). Interfaces are quadtree cell sides, so these curves are straight chains.
//! - A node is classified on the piece of its model entity and the partitions `S` around
//!   it: a surface piece when `S` has one partition; an interface curve when it is inside a
//!   surface with two partitions around it and two interface edges through it; a curve
//!   piece when it is on a curve whose two lines through it both have partitions `S`;
//!   otherwise it is a partition point of its own (where interfaces meet each other or a
//!   model curve), with its model entity as parent.
//!
//! Nodes and elements not touching any triangle are put in partition 1. Piece tags follow
//! the largest model tag of their dimension, ordered by (parent, partition set), so the
//! result is a function of the mesh alone. No ghost entities are written.

use std::collections::BTreeMap;

use crate::error::ExportError;
use crate::index::MeshIndex;
use crate::mesh::EntityRef;

/// One piece entity of a partitioned mesh.
pub(crate) struct PartEntity {
    /// Dimension (0, 1, 2).
    pub(crate) dim: u8,
    /// Tag, after the model tags of this dimension.
    pub(crate) tag: u32,
    /// The model entity it is a piece of or lies in.
    pub(crate) parent: EntityRef,
    /// Partition tags (1-based), increasing.
    pub(crate) partitions: Vec<u32>,
    /// Physical tags, inherited from the parent when it has the same dimension.
    pub(crate) physicals: Vec<u32>,
    /// Signed bounding entities (points of a curve, curves of a surface), by tag.
    pub(crate) boundary: Vec<i64>,
    /// Bounding box `[min x, y, z, max x, y, z]`.
    pub(crate) bbox: [f64; 6],
}

/// Piece entities and the classification of every node and element on them.
pub(crate) struct PartitionTopology {
    /// Number of partitions.
    pub(crate) num_partitions: u32,
    /// Point pieces, curve pieces, surface pieces (each in tag order).
    pub(crate) entities: [Vec<PartEntity>; 3],
    /// Piece each node lies on.
    pub(crate) node_entity: Vec<EntityRef>,
    /// Point piece of each model vertex's point element, by index in `Mesh::points`.
    pub(crate) point_entity: Vec<u32>,
    /// Curve piece of each line element.
    pub(crate) line_entity: Vec<u32>,
    /// Surface piece of each triangle.
    pub(crate) triangle_entity: Vec<u32>,
}

/// Interned partition sets. A singleton `{p}` has id `p`; larger sets get ids from 2^32
/// on, in the order first seen (deterministic for a given mesh). Nothing is allocated per
/// partition, so the number of partitions may be anything.
struct Sets {
    multi: Vec<Vec<u32>>,
    ids: BTreeMap<Vec<u32>, u64>,
}

const MULTI: u64 = 1 << 32;

impl Sets {
    fn new() -> Self {
        Sets {
            multi: Vec::new(),
            ids: BTreeMap::new(),
        }
    }
    fn intern(&mut self, v: Vec<u32>) -> u64 {
        if v.len() == 1 {
            return u64::from(v[0]);
        }
        if let Some(&id) = self.ids.get(&v) {
            return id;
        }
        let id = MULTI + self.multi.len() as u64;
        self.ids.insert(v.clone(), id);
        self.multi.push(v);
        id
    }
    #[inline]
    fn single(p: u32) -> u64 {
        u64::from(p)
    }
    fn len(&self, id: u64) -> usize {
        if id < MULTI {
            1
        } else {
            self.multi.get((id - MULTI) as usize).map_or(0, Vec::len)
        }
    }
    fn to_vec(&self, id: u64) -> Vec<u32> {
        if id < MULTI {
            vec![id as u32]
        } else {
            self.multi
                .get((id - MULTI) as usize)
                .cloned()
                .unwrap_or_default()
        }
    }
}

/// Key of a piece: parent entity, partition set id, and the node for partition points.
type Key = (EntityRef, u64, Option<u32>);

#[derive(Default)]
struct KeySet {
    keys: BTreeMap<Key, usize>,
}

impl KeySet {
    fn add(&mut self, k: Key) {
        let n = self.keys.len();
        self.keys.entry(k).or_insert(n);
    }
}

impl PartitionTopology {
    /// Builds the pieces of a validated, partitioned mesh.
    pub(crate) fn new(index: &MeshIndex) -> Result<Self, ExportError> {
        let m = index.mesh;
        let nparts = m.num_partitions;
        let n = m.nodes.len();
        let internal = |what: &str| ExportError::Internal(format!("partition topology: {what}"));

        // Partitions around each node: `first` (the only one unless `multi`).
        let mut first = vec![0u32; n];
        let mut multi = vec![false; n];
        for (t, tri) in m.triangles.iter().enumerate() {
            let p = m.triangle_partition[t] + 1;
            for &v in tri {
                let f = &mut first[v as usize];
                if *f == 0 {
                    *f = p;
                } else if *f != p {
                    multi[v as usize] = true;
                }
            }
        }
        for f in first.iter_mut() {
            if *f == 0 {
                *f = 1;
            }
        }
        let mut sets = Sets::new();
        let mut around: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (t, tri) in m.triangles.iter().enumerate() {
            for &v in tri {
                if multi[v as usize] {
                    around
                        .entry(v)
                        .or_default()
                        .push(m.triangle_partition[t] + 1);
                }
            }
        }
        let mut node_set: Vec<u64> = first.iter().map(|&p| Sets::single(p)).collect();
        for (v, mut ps) in around {
            ps.sort_unstable();
            ps.dedup();
            node_set[v as usize] = sets.intern(ps);
        }

        // Edges whose two ends both have several partitions around them: the only edges
        // that can separate partitions. (a, b, partition, surface), a < b.
        let mut edges: Vec<(u32, u32, u32, u32)> = Vec::new();
        for (t, tri) in m.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if multi[a as usize] && multi[b as usize] {
                    edges.push((
                        a.min(b),
                        a.max(b),
                        m.triangle_partition[t] + 1,
                        m.triangle_surface[t],
                    ));
                }
            }
        }
        edges.sort_unstable();
        let edge_range = |a: u32, b: u32| -> &[(u32, u32, u32, u32)] {
            let (a, b) = (a.min(b), a.max(b));
            let lo = edges.partition_point(|e| (e.0, e.1) < (a, b));
            let hi = edges.partition_point(|e| (e.0, e.1) <= (a, b));
            &edges[lo..hi]
        };
        let mut line_edges: Vec<(u32, u32)> = m
            .lines
            .iter()
            .filter(|l| multi[l[0] as usize] && multi[l[1] as usize])
            .map(|l| (l[0].min(l[1]), l[0].max(l[1])))
            .collect();
        line_edges.sort_unstable();

        // Partitions of each line.
        let mut line_set = Vec::with_capacity(m.lines.len());
        for l in &m.lines {
            let (a, b) = (l[0] as usize, l[1] as usize);
            let id = if !multi[a] {
                node_set[a]
            } else if !multi[b] {
                node_set[b]
            } else {
                let mut ps: Vec<u32> = edge_range(l[0], l[1]).iter().map(|e| e.2).collect();
                ps.sort_unstable();
                ps.dedup();
                if ps.is_empty() {
                    Sets::single(1)
                } else {
                    sets.intern(ps)
                }
            };
            line_set.push(id);
        }

        // Interface edges inside surfaces.
        let mut iface: Vec<(u32, u32, EntityRef, u64)> = Vec::new();
        let mut iface_count: BTreeMap<u32, u32> = BTreeMap::new();
        let mut i = 0;
        while i < edges.len() {
            let mut j = i;
            while j < edges.len() && (edges[j].0, edges[j].1) == (edges[i].0, edges[i].1) {
                j += 1;
            }
            let group = &edges[i..j];
            let (a, b) = (edges[i].0, edges[i].1);
            if group.iter().any(|e| e.2 != group[0].2) && line_edges.binary_search(&(a, b)).is_err()
            {
                let mut ps: Vec<u32> = group.iter().map(|e| e.2).collect();
                ps.sort_unstable();
                ps.dedup();
                let s = group.iter().map(|e| e.3).min().unwrap_or(group[0].3);
                iface.push((a, b, EntityRef { dim: 2, tag: s }, sets.intern(ps)));
                *iface_count.entry(a).or_default() += 1;
                *iface_count.entry(b).or_default() += 1;
            }
            i = j;
        }

        // Lines through nodes with several partitions: how many, and whether all have the
        // node's partitions.
        let mut line_stats: BTreeMap<u32, (u32, bool)> = BTreeMap::new();
        for (li, l) in m.lines.iter().enumerate() {
            for &v in l {
                if multi[v as usize] {
                    let e = line_stats.entry(v).or_insert((0, true));
                    e.0 += 1;
                    e.1 &= line_set[li] == node_set[v as usize];
                }
            }
        }

        // Classify nodes and elements by key.
        let mut keys: [KeySet; 3] = Default::default();
        let mut node_key: Vec<(u8, Key)> = Vec::with_capacity(n);
        for v in 0..n {
            let e = m.node_entity[v];
            let sid = node_set[v];
            let point = (0u8, (e, sid, Some(v as u32)));
            let k = match e.dim {
                0 => (0, (e, sid, None)),
                1 => {
                    if !multi[v] {
                        (1, (e, sid, None))
                    } else {
                        match line_stats.get(&(v as u32)) {
                            Some(&(2, true)) => (1, (e, sid, None)),
                            _ => point,
                        }
                    }
                }
                _ => {
                    if !multi[v] {
                        (2, (e, sid, None))
                    } else if sets.len(sid) == 2 && iface_count.get(&(v as u32)) == Some(&2) {
                        (1, (e, sid, None))
                    } else {
                        point
                    }
                }
            };
            keys[k.0 as usize].add(k.1);
            node_key.push(k);
        }
        let point_key: Vec<Key> = m
            .points
            .iter()
            .map(|p| {
                (
                    EntityRef { dim: 0, tag: p.tag },
                    node_set[p.node as usize],
                    None,
                )
            })
            .collect();
        for k in &point_key {
            keys[0].add(*k);
        }
        let line_key: Vec<Key> = m
            .lines
            .iter()
            .enumerate()
            .map(|(i, _)| {
                (
                    EntityRef {
                        dim: 1,
                        tag: m.line_curve[i],
                    },
                    line_set[i],
                    None,
                )
            })
            .collect();
        for k in &line_key {
            keys[1].add(*k);
        }
        for e in &iface {
            keys[1].add((e.2, e.3, None));
        }
        for (t, _) in m.triangles.iter().enumerate() {
            keys[2].add((
                EntityRef {
                    dim: 2,
                    tag: m.triangle_surface[t],
                },
                Sets::single(m.triangle_partition[t] + 1),
                None,
            ));
        }

        // Tags: after the model's, in key order.
        let base = [
            index.points.tags.last().copied().unwrap_or(0),
            index.curves.tags.last().copied().unwrap_or(0),
            index.surfaces.tags.last().copied().unwrap_or(0),
        ];
        let mut tag_of: [BTreeMap<Key, u32>; 3] = Default::default();
        let mut entities: [Vec<PartEntity>; 3] = Default::default();
        for d in 0..3 {
            for (r, k) in keys[d].keys.keys().enumerate() {
                let tag = base[d]
                    .checked_add(r as u32 + 1)
                    .filter(|&t| t <= i32::MAX as u32)
                    .ok_or_else(|| internal("too many partition entities for 32-bit tags"))?;
                tag_of[d].insert(*k, tag);
                let parent = k.0;
                entities[d].push(PartEntity {
                    dim: d as u8,
                    tag,
                    parent,
                    partitions: sets.to_vec(k.1),
                    physicals: if parent.dim as usize == d {
                        index.physicals(parent)
                    } else {
                        Vec::new()
                    },
                    boundary: Vec::new(),
                    bbox: [
                        f64::INFINITY,
                        f64::INFINITY,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::NEG_INFINITY,
                        f64::NEG_INFINITY,
                    ],
                });
            }
        }
        let lookup = |tag_of: &[BTreeMap<Key, u32>; 3], d: usize, k: &Key| {
            tag_of[d]
                .get(k)
                .copied()
                .ok_or_else(|| internal("missing piece"))
        };
        let rank = |d: usize, tag: u32| (tag - base[d] - 1) as usize;

        let mut node_entity = Vec::with_capacity(n);
        for (d, k) in &node_key {
            node_entity.push(EntityRef {
                dim: *d,
                tag: lookup(&tag_of, *d as usize, k)?,
            });
        }
        let point_entity = point_key
            .iter()
            .map(|k| lookup(&tag_of, 0, k))
            .collect::<Result<Vec<_>, _>>()?;
        let line_entity = line_key
            .iter()
            .map(|k| lookup(&tag_of, 1, k))
            .collect::<Result<Vec<_>, _>>()?;
        let mut triangle_entity = Vec::with_capacity(m.triangles.len());
        for t in 0..m.triangles.len() {
            let k = (
                EntityRef {
                    dim: 2,
                    tag: m.triangle_surface[t],
                },
                Sets::single(m.triangle_partition[t] + 1),
                None,
            );
            triangle_entity.push(lookup(&tag_of, 2, &k)?);
        }

        // Bounding boxes.
        let grow = |b: &mut [f64; 6], p: [f64; 3]| {
            for k in 0..3 {
                b[k] = b[k].min(p[k]);
                b[k + 3] = b[k + 3].max(p[k]);
            }
        };
        for (v, e) in node_entity.iter().enumerate() {
            let r = rank(e.dim as usize, e.tag);
            grow(&mut entities[e.dim as usize][r].bbox, index.xyz(v));
        }
        for (i, l) in m.lines.iter().enumerate() {
            let r = rank(1, line_entity[i]);
            for &v in l {
                grow(&mut entities[1][r].bbox, index.xyz(v as usize));
            }
        }
        for (t, tri) in m.triangles.iter().enumerate() {
            let r = rank(2, triangle_entity[t]);
            for &v in tri {
                grow(&mut entities[2][r].bbox, index.xyz(v as usize));
            }
        }
        let iface_tags: Vec<u32> = iface
            .iter()
            .map(|e| lookup(&tag_of, 1, &(e.2, e.3, None)))
            .collect::<Result<_, _>>()?;
        for (e, &tag) in iface.iter().zip(&iface_tags) {
            let r = rank(1, tag);
            grow(&mut entities[1][r].bbox, index.xyz(e.0 as usize));
            grow(&mut entities[1][r].bbox, index.xyz(e.1 as usize));
        }

        // Bounding points of curve pieces.
        let mut curve_bounds: Vec<BTreeMap<u32, i64>> = vec![BTreeMap::new(); entities[1].len()];
        let bound_by = |curve: u32, v: u32, sign: i64, bounds: &mut Vec<BTreeMap<u32, i64>>| {
            let e = node_entity[v as usize];
            if e.dim == 0 {
                bounds[rank(1, curve)]
                    .entry(e.tag)
                    .or_insert(sign * i64::from(e.tag));
            }
        };
        for (i, l) in m.lines.iter().enumerate() {
            bound_by(line_entity[i], l[0], 1, &mut curve_bounds);
            bound_by(line_entity[i], l[1], -1, &mut curve_bounds);
        }
        for (e, &tag) in iface.iter().zip(&iface_tags) {
            bound_by(tag, e.0, 1, &mut curve_bounds);
            bound_by(tag, e.1, -1, &mut curve_bounds);
        }
        for (c, b) in entities[1].iter_mut().zip(curve_bounds) {
            c.boundary = b.into_values().collect();
        }

        // Bounding curves of surface pieces.
        let mut adjacency: BTreeMap<u32, Vec<(u32, i64)>> = BTreeMap::new();
        for s in &m.surfaces {
            for &b in &s.boundary {
                let list = adjacency.entry(b.unsigned_abs() as u32).or_default();
                if !list.iter().any(|x| x.0 == s.tag) {
                    list.push((s.tag, b.signum()));
                }
            }
        }
        let mut surface_bounds: Vec<BTreeMap<u32, i64>> = vec![BTreeMap::new(); entities[2].len()];
        let add_bound =
            |s: u32, p: u32, curve: u32, sign: i64, bounds: &mut Vec<BTreeMap<u32, i64>>| {
                let k = (EntityRef { dim: 2, tag: s }, Sets::single(p), None);
                if let Some(&st) = tag_of[2].get(&k) {
                    bounds[rank(2, st)]
                        .entry(curve)
                        .or_insert(sign * i64::from(curve));
                }
            };
        for c in &entities[1] {
            let ps = &c.partitions;
            if c.parent.dim == 2 {
                for &p in ps {
                    add_bound(c.parent.tag, p, c.tag, 1, &mut surface_bounds);
                }
            } else if ps.len() == 1 {
                for &(s, sign) in adjacency
                    .get(&c.parent.tag)
                    .map_or(&[][..], |v| v.as_slice())
                {
                    add_bound(s, ps[0], c.tag, sign, &mut surface_bounds);
                }
            }
        }
        for (i, l) in m.lines.iter().enumerate() {
            let c = &entities[1][rank(1, line_entity[i])];
            if c.partitions.len() < 2 {
                continue;
            }
            let adj = adjacency
                .get(&m.line_curve[i])
                .map_or(&[][..], |v| v.as_slice());
            for e in edge_range(l[0], l[1]) {
                if let Some(&(s, sign)) = adj.iter().find(|x| x.0 == e.3) {
                    add_bound(s, e.2, c.tag, sign, &mut surface_bounds);
                }
            }
        }
        for (s, b) in entities[2].iter_mut().zip(surface_bounds) {
            s.boundary = b.into_values().collect();
        }
        for list in entities.iter_mut() {
            for e in list.iter_mut() {
                if e.bbox[0] > e.bbox[3] {
                    e.bbox = [0.0; 6];
                }
            }
        }
        Ok(PartitionTopology {
            num_partitions: nparts,
            entities,
            node_entity,
            point_entity,
            line_entity,
            triangle_entity,
        })
    }
}
