//! Lookup tables shared by the writers, built once per write after validating the mesh.
//!
//! [`MeshIndex::new`] runs [`Mesh::validate`] and the few checks writers rely on beyond it
//! (entity tags unique and ≥ 1, finite 3D coordinates), so that every writer can index the
//! mesh without panicking. Tables are ordered by tag, never by hash order, so every
//! writer's output is a function of the mesh alone.

use std::collections::BTreeMap;

use crate::error::ExportError;
use crate::mesh::{EntityRef, Mesh, MeshError, Plane};
use crate::Coordinates;

/// Tags of one entity dimension, in increasing order, with their position in the mesh's
/// own vector.
pub(crate) struct TagMap {
    /// Tags, increasing.
    pub(crate) tags: Vec<u32>,
    /// `index[r]`: position in the mesh vector of the entity of rank `r`.
    pub(crate) index: Vec<usize>,
    /// Dense `tag -> rank + 1` table (0: absent) when the tags are not too sparse.
    dense: Option<Vec<u32>>,
}

impl TagMap {
    fn new(what: &str, tags: impl Iterator<Item = u32>) -> Result<Self, MeshError> {
        let mut pairs: Vec<(u32, usize)> = tags.enumerate().map(|(i, t)| (t, i)).collect();
        pairs.sort_unstable();
        for w in pairs.windows(2) {
            if w[0].0 == w[1].0 {
                return Err(MeshError(format!("{what} tag {} is used twice", w[0].0)));
            }
        }
        if let Some(&(0, _)) = pairs.first() {
            return Err(MeshError(format!(
                "{what} tag 0 is not allowed (tags start at 1)"
            )));
        }
        let tags: Vec<u32> = pairs.iter().map(|p| p.0).collect();
        let index = pairs.iter().map(|p| p.1).collect();
        let max = tags.last().copied().unwrap_or(0) as usize;
        let dense = (max <= 4 * tags.len() + 1024).then(|| {
            let mut d = vec![0u32; max + 1];
            for (r, &t) in tags.iter().enumerate() {
                d[t as usize] = r as u32 + 1;
            }
            d
        });
        Ok(TagMap { tags, index, dense })
    }

    /// Rank (position in increasing tag order) of `tag`.
    #[inline]
    pub(crate) fn rank(&self, tag: u32) -> Option<usize> {
        match &self.dense {
            Some(d) => match d.get(tag as usize) {
                Some(&r) if r > 0 => Some(r as usize - 1),
                _ => None,
            },
            None => self.tags.binary_search(&tag).ok(),
        }
    }

    /// Number of entities.
    pub(crate) fn len(&self) -> usize {
        self.tags.len()
    }
}

/// Items grouped by a dense key, stable within each group.
pub(crate) struct Groups {
    /// Item indices, group after group.
    pub(crate) order: Vec<u32>,
    /// Group `g` is `order[starts[g]..starts[g + 1]]`.
    pub(crate) starts: Vec<usize>,
}

impl Groups {
    /// Counting sort of `n` items by `key(i) < groups`.
    pub(crate) fn new(n: usize, groups: usize, key: impl Fn(usize) -> usize) -> Groups {
        let mut starts = vec![0usize; groups + 1];
        for i in 0..n {
            starts[key(i) + 1] += 1;
        }
        for g in 0..groups {
            starts[g + 1] += starts[g];
        }
        let mut next = starts.clone();
        let mut order = vec![0u32; n];
        for i in 0..n {
            let k = key(i);
            order[next[k]] = i as u32;
            next[k] += 1;
        }
        Groups { order, starts }
    }

    /// The items of group `g`.
    #[inline]
    pub(crate) fn group(&self, g: usize) -> &[u32] {
        &self.order[self.starts[g]..self.starts[g + 1]]
    }

    /// Number of groups.
    pub(crate) fn len(&self) -> usize {
        self.starts.len() - 1
    }
}

/// A validated mesh with its lookup tables.
pub(crate) struct MeshIndex<'m> {
    /// The mesh.
    pub(crate) mesh: &'m Mesh,
    /// Model vertices by tag.
    pub(crate) points: TagMap,
    /// Model curves by tag.
    pub(crate) curves: TagMap,
    /// Model surfaces by tag.
    pub(crate) surfaces: TagMap,
    /// Physical group names by (dim, tag).
    pub(crate) names: BTreeMap<(u8, u32), &'m str>,
    /// The plane to map 2D coordinates through, when 3D output was asked for.
    plane: Option<Plane>,
}

impl<'m> MeshIndex<'m> {
    /// Validates `mesh` and builds the tables for output in `coords`.
    pub(crate) fn new(mesh: &'m Mesh, coords: Coordinates) -> Result<Self, ExportError> {
        mesh.validate()?;
        let points = TagMap::new("point", mesh.points.iter().map(|p| p.tag))?;
        let curves = TagMap::new("curve", mesh.curves.iter().map(|c| c.tag))?;
        let surfaces = TagMap::new("surface", mesh.surfaces.iter().map(|s| s.tag))?;
        let mut names = BTreeMap::new();
        for g in &mesh.physical_groups {
            if g.dim > 2 {
                return Err(
                    MeshError(format!("physical group {} has dimension {}", g.tag, g.dim)).into(),
                );
            }
            if g.tag == 0 {
                return Err(MeshError(format!("physical group {:?} has tag 0", g.name)).into());
            }
            if g.name.contains(['\n', '\r']) {
                return Err(MeshError(format!(
                    "physical group {} has a line break in its name",
                    g.tag
                ))
                .into());
            }
            names.insert((g.dim, g.tag), g.name.as_str());
        }
        for (dim, tags) in [
            (
                0u8,
                mesh.points.iter().map(|p| &p.physicals).collect::<Vec<_>>(),
            ),
            (1, mesh.curves.iter().map(|c| &c.physicals).collect()),
            (2, mesh.surfaces.iter().map(|s| &s.physicals).collect()),
        ] {
            for phys in tags {
                if let Some(t) = phys.iter().find(|&&t| t == 0 || t > i32::MAX as u32) {
                    return Err(MeshError(format!(
                        "dimension {dim} entity in physical group {t}, outside 1..=2^31-1"
                    ))
                    .into());
                }
            }
        }
        for t in [points.tags.last(), curves.tags.last(), surfaces.tags.last()]
            .into_iter()
            .flatten()
        {
            if *t > i32::MAX as u32 {
                return Err(MeshError(format!(
                    "entity tag {t} does not fit the 32-bit signed tags of the output formats"
                ))
                .into());
            }
        }
        if mesh.num_partitions > i32::MAX as u32 {
            return Err(MeshError(format!(
                "{} partitions do not fit the 32-bit signed partition tags of the output formats",
                mesh.num_partitions
            ))
            .into());
        }
        let plane = match coords {
            Coordinates::Plane2d => None,
            Coordinates::Plane3d => {
                let p = mesh.plane.ok_or_else(|| {
                    ExportError::BadOptions(
                        "3D coordinates were asked for, but the mesh has no 3D plane (its model was 2D)".into(),
                    )
                })?;
                if !p
                    .origin
                    .iter()
                    .chain(&p.u)
                    .chain(&p.v)
                    .all(|x| x.is_finite())
                {
                    return Err(MeshError(format!("the mesh plane is not finite: {p:?}")).into());
                }
                if let Some(i) = mesh
                    .nodes
                    .iter()
                    .position(|&n| !p.to_3d(n).iter().all(|x| x.is_finite()))
                {
                    return Err(MeshError(format!("node {i} overflows when mapped to 3D")).into());
                }
                Some(p)
            }
        };
        Ok(MeshIndex {
            mesh,
            points,
            curves,
            surfaces,
            names,
            plane,
        })
    }

    /// Output coordinates of node `i`: `(x, y, 0)` or mapped through the plane.
    #[inline]
    pub(crate) fn xyz(&self, i: usize) -> [f64; 3] {
        let p = self.mesh.nodes[i];
        match &self.plane {
            None => [p[0], p[1], 0.0],
            Some(pl) => pl.to_3d(p),
        }
    }

    /// Dense index of an entity over points, then curves, then surfaces, each by tag.
    /// Valid for every entity a validated mesh refers to.
    #[inline]
    pub(crate) fn entity_rank(&self, e: EntityRef) -> Option<usize> {
        match e.dim {
            0 => self.points.rank(e.tag),
            1 => self.curves.rank(e.tag).map(|r| r + self.points.len()),
            2 => self
                .surfaces
                .rank(e.tag)
                .map(|r| r + self.points.len() + self.curves.len()),
            _ => None,
        }
    }

    /// Number of entities of all dimensions.
    pub(crate) fn num_entities(&self) -> usize {
        self.points.len() + self.curves.len() + self.surfaces.len()
    }

    /// The entity of dense index `r` (inverse of [`MeshIndex::entity_rank`]).
    pub(crate) fn entity_at(&self, r: usize) -> EntityRef {
        let (np, nc) = (self.points.len(), self.curves.len());
        if r < np {
            EntityRef {
                dim: 0,
                tag: self.points.tags[r],
            }
        } else if r < np + nc {
            EntityRef {
                dim: 1,
                tag: self.curves.tags[r - np],
            }
        } else {
            EntityRef {
                dim: 2,
                tag: self.surfaces.tags[r - np - nc],
            }
        }
    }

    /// Physical tags of an entity, increasing and without repeats.
    pub(crate) fn physicals(&self, e: EntityRef) -> Vec<u32> {
        let list: &[u32] = match e.dim {
            0 => self
                .points
                .rank(e.tag)
                .map_or(&[], |r| &self.mesh.points[self.points.index[r]].physicals),
            1 => self
                .curves
                .rank(e.tag)
                .map_or(&[], |r| &self.mesh.curves[self.curves.index[r]].physicals),
            2 => self.surfaces.rank(e.tag).map_or(&[], |r| {
                &self.mesh.surfaces[self.surfaces.index[r]].physicals
            }),
            _ => &[],
        };
        let mut v = list.to_vec();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The smallest physical tag of an entity, the one single-tag formats use.
    pub(crate) fn first_physical(&self, e: EntityRef) -> Option<u32> {
        self.physicals(e).first().copied()
    }

    /// Nodes grouped by the entity they are classified on (groups in [`entity_rank`] order).
    ///
    /// [`entity_rank`]: MeshIndex::entity_rank
    pub(crate) fn nodes_by_entity(&self) -> Result<Groups, ExportError> {
        let ranks: Vec<u32> = self
            .mesh
            .node_entity
            .iter()
            .map(|&e| self.entity_rank(e).map(|r| r as u32))
            .collect::<Option<_>>()
            .ok_or_else(|| {
                ExportError::Internal(
                    "a node is classified on an unknown entity after validation".into(),
                )
            })?;
        Ok(Groups::new(ranks.len(), self.num_entities(), |i| {
            ranks[i] as usize
        }))
    }

    /// Triangles grouped by surface (groups in tag order).
    pub(crate) fn triangles_by_surface(&self) -> Result<Groups, ExportError> {
        let ranks = ranks_of(&self.surfaces, &self.mesh.triangle_surface, "triangle")?;
        Ok(Groups::new(ranks.len(), self.surfaces.len(), |i| {
            ranks[i] as usize
        }))
    }

    /// Line elements grouped by curve (groups in tag order).
    pub(crate) fn lines_by_curve(&self) -> Result<Groups, ExportError> {
        let ranks = ranks_of(&self.curves, &self.mesh.line_curve, "line")?;
        Ok(Groups::new(ranks.len(), self.curves.len(), |i| {
            ranks[i] as usize
        }))
    }
}

fn ranks_of(map: &TagMap, tags: &[u32], what: &str) -> Result<Vec<u32>, ExportError> {
    tags.iter()
        .map(|&t| map.rank(t).map(|r| r as u32))
        .collect::<Option<_>>()
        .ok_or_else(|| {
            ExportError::Internal(format!("a {what} is on an unknown entity after validation"))
        })
}
