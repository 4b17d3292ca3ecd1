//! MSH 4.1 sections (see the module documentation of `msh`).

use rayon::prelude::*;
use std::collections::BTreeSet;
use std::io;

use super::partition::{PartEntity, PartitionTopology};
use crate::error::ExportError;
use crate::index::{Groups, MeshIndex};
use crate::mesh::EntityRef;
use crate::out::Out;

/// ASCII or binary encoding of MSH 4.1 values: in ASCII, values on a line are separated by
/// single spaces; in binary, `size_t` is 8 bytes, `int` 4, `double` 8, all little-endian.
struct Enc<'a, 'w> {
    out: &'a mut Out<'w>,
    binary: bool,
    fresh: bool,
}

impl Enc<'_, '_> {
    #[inline]
    fn sep(&mut self) -> io::Result<()> {
        if !self.fresh {
            self.out.byte(b' ')?;
        }
        self.fresh = false;
        Ok(())
    }
    #[inline]
    fn size(&mut self, v: usize) -> io::Result<()> {
        if self.binary {
            self.out.u64_le(v as u64)
        } else {
            self.sep()?;
            self.out.int(v)
        }
    }
    /// An `int`; callers pass values validated to fit 32 bits.
    #[inline]
    fn int(&mut self, v: i64) -> io::Result<()> {
        if self.binary {
            self.out.i32_le(v as i32)
        } else {
            self.sep()?;
            self.out.int(v)
        }
    }
    #[inline]
    fn dbl(&mut self, v: f64) -> io::Result<()> {
        if self.binary {
            self.out.f64_le(v)
        } else {
            self.sep()?;
            self.out.float(v)
        }
    }
    #[inline]
    fn nl(&mut self) -> io::Result<()> {
        if !self.binary {
            self.out.byte(b'\n')?;
        }
        self.fresh = true;
        Ok(())
    }
    /// A section keyword line, always text; binary data before it ends with a newline.
    fn keyword(&mut self, k: &str) -> io::Result<()> {
        if self.binary && k.starts_with("$End") {
            self.out.byte(b'\n')?;
        }
        self.out.s(k)?;
        self.out.byte(b'\n')?;
        self.fresh = true;
        Ok(())
    }
    fn physicals(&mut self, p: &[u32]) -> io::Result<()> {
        self.size(p.len())?;
        for &t in p {
            self.int(i64::from(t))?;
        }
        Ok(())
    }
    fn bbox(&mut self, b: &[f64; 6]) -> io::Result<()> {
        for &x in b {
            self.dbl(x)?;
        }
        Ok(())
    }
}

/// Writes records `0..n` with `f`. ASCII records are formatted in parallel
/// ([`Out::par_records`]; every record starts after a newline, so each starts fresh).
/// Binary records are written in one loop (they are copies of the arrays: buffers made
/// them no faster).
fn par_records<F>(e: &mut Enc, n: usize, f: F) -> io::Result<()>
where
    F: Fn(&mut Enc, usize) -> io::Result<()> + Sync,
{
    if e.binary {
        for i in 0..n {
            f(e, i)?;
        }
        return Ok(());
    }
    e.out.par_records(n, |out, i| {
        f(
            &mut Enc {
                out,
                binary: false,
                fresh: true,
            },
            i,
        )
    })
}

/// Where nodes and elements go: entity blocks in file order.
struct Layout {
    /// Entity of each node group.
    node_entities: Vec<EntityRef>,
    nodes: Groups,
    /// (point tag, index in `Mesh::points`) for each point element, by tag.
    points: Vec<(u32, u32)>,
    line_entities: Vec<u32>,
    lines: Groups,
    triangle_entities: Vec<u32>,
    triangles: Groups,
    /// Entities whose elements are written; `None`: all.
    written: Option<BTreeSet<(u8, u32)>>,
}

impl Layout {
    #[inline]
    fn writes(&self, dim: u8, tag: u32) -> bool {
        self.written
            .as_ref()
            .is_none_or(|w| w.contains(&(dim, tag)))
    }
}

impl Layout {
    fn model(index: &MeshIndex, physical_only: bool) -> Result<Self, ExportError> {
        let node_entities = (0..index.num_entities())
            .map(|r| index.entity_at(r))
            .collect();
        let points = (0..index.points.len())
            .map(|r| (index.points.tags[r], index.points.index[r] as u32))
            .collect();
        Ok(Layout {
            node_entities,
            nodes: index.nodes_by_entity()?,
            points,
            line_entities: index.curves.tags.clone(),
            lines: index.lines_by_curve()?,
            triangle_entities: index.surfaces.tags.clone(),
            triangles: index.triangles_by_surface()?,
            written: physical_only.then(|| {
                (0..index.num_entities())
                    .map(|r| index.entity_at(r))
                    .filter(|&e| !index.physicals(e).is_empty())
                    .map(|e| (e.dim, e.tag))
                    .collect()
            }),
        })
    }

    fn partitioned(index: &MeshIndex, topo: &PartitionTopology, physical_only: bool) -> Self {
        let m = index.mesh;
        let [pts, crv, srf] = &topo.entities;
        let node_entities: Vec<EntityRef> = pts
            .iter()
            .chain(crv)
            .chain(srf)
            .map(|e| EntityRef {
                dim: e.dim,
                tag: e.tag,
            })
            .collect();
        // Piece tags are consecutive from the first of each dimension.
        let first = |list: &[PartEntity]| list.first().map_or(0, |e| e.tag);
        let (p0, c0, s0) = (first(pts), first(crv), first(srf));
        let (np, nc) = (pts.len(), crv.len());
        let nodes = Groups::new(m.nodes.len(), node_entities.len(), |v| {
            let e = topo.node_entity[v];
            match e.dim {
                0 => (e.tag - p0) as usize,
                1 => np + (e.tag - c0) as usize,
                _ => np + nc + (e.tag - s0) as usize,
            }
        });
        let mut points: Vec<(u32, u32)> = topo
            .point_entity
            .iter()
            .enumerate()
            .map(|(i, &t)| (t, i as u32))
            .collect();
        points.sort_unstable();
        Layout {
            node_entities,
            nodes,
            points,
            line_entities: crv.iter().map(|e| e.tag).collect(),
            lines: Groups::new(m.lines.len(), nc, |i| (topo.line_entity[i] - c0) as usize),
            triangle_entities: srf.iter().map(|e| e.tag).collect(),
            triangles: Groups::new(m.triangles.len(), srf.len(), |t| {
                (topo.triangle_entity[t] - s0) as usize
            }),
            written: physical_only.then(|| {
                pts.iter()
                    .chain(crv)
                    .chain(srf)
                    .filter(|e| !e.physicals.is_empty())
                    .map(|e| (e.dim, e.tag))
                    .collect()
            }),
        }
    }
}

/// Writes a complete MSH 4.1 file.
pub(super) fn write(
    index: &MeshIndex,
    binary: bool,
    physical_only: bool,
    out: &mut Out,
) -> Result<(), ExportError> {
    let io = ExportError::stream;
    super::header(index, "4.1", binary, out).map_err(io)?;
    let mut e = Enc {
        out,
        binary,
        fresh: true,
    };
    entities(index, &mut e).map_err(io)?;
    let layout = if index.mesh.num_partitions > 1 {
        let topo = PartitionTopology::new(index)?;
        partitioned_entities(&topo, &mut e).map_err(io)?;
        Layout::partitioned(index, &topo, physical_only)
    } else {
        Layout::model(index, physical_only)?
    };
    nodes(index, &layout, &mut e).map_err(io)?;
    elements(index, &layout, &mut e).map_err(io)?;
    Ok(())
}

/// Bounding boxes of the model curves and surfaces (by rank), from their elements' nodes.
fn model_boxes(index: &MeshIndex) -> (Vec<[f64; 6]>, Vec<[f64; 6]>) {
    let m = index.mesh;
    let empty = [
        f64::INFINITY,
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let grow = |b: &mut [f64; 6], p: [f64; 3]| {
        for k in 0..3 {
            b[k] = b[k].min(p[k]);
            b[k + 3] = b[k + 3].max(p[k]);
        }
    };
    let union = |b: &mut [f64; 6], o: &[f64; 6]| {
        for k in 0..3 {
            b[k] = b[k].min(o[k]);
            b[k + 3] = b[k + 3].max(o[k + 3]);
        }
    };
    let point_xyz = |tag: u32| {
        index
            .points
            .rank(tag)
            .map(|r| index.xyz(m.points[index.points.index[r]].node as usize))
    };
    let mut curves = vec![empty; index.curves.len()];
    for (r, b) in curves.iter_mut().enumerate() {
        let c = &m.curves[index.curves.index[r]];
        for t in [c.start, c.end] {
            if let Some(p) = point_xyz(t) {
                grow(b, p);
            }
        }
    }
    for (i, l) in m.lines.iter().enumerate() {
        if let Some(r) = index.curves.rank(m.line_curve[i]) {
            for &v in l {
                grow(&mut curves[r], index.xyz(v as usize));
            }
        }
    }
    // the triangles' boxes by chunks in parallel, then joined (minima and maxima are exact,
    // so the boxes are those of one loop)
    let mut surfaces = (0..m.triangles.len())
        .into_par_iter()
        .with_min_len(1 << 15)
        .fold(
            || vec![empty; index.surfaces.len()],
            |mut boxes, t| {
                if let Some(r) = index.surfaces.rank(m.triangle_surface[t]) {
                    for &v in &m.triangles[t] {
                        grow(&mut boxes[r], index.xyz(v as usize));
                    }
                }
                boxes
            },
        )
        .reduce(
            || vec![empty; index.surfaces.len()],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(&b) {
                    union(x, y);
                }
                a
            },
        );
    for (r, b) in surfaces.iter_mut().enumerate() {
        for &c in &m.surfaces[index.surfaces.index[r]].boundary {
            if let Some(cr) = index.curves.rank(c.unsigned_abs() as u32) {
                union(b, &curves[cr]);
            }
        }
    }
    for b in curves.iter_mut().chain(surfaces.iter_mut()) {
        if b[0] > b[3] {
            *b = [0.0; 6];
        }
    }
    (curves, surfaces)
}

fn entities(index: &MeshIndex, e: &mut Enc) -> io::Result<()> {
    let m = index.mesh;
    let (curve_boxes, surface_boxes) = model_boxes(index);
    e.keyword("$Entities")?;
    e.size(index.points.len())?;
    e.size(index.curves.len())?;
    e.size(index.surfaces.len())?;
    e.size(0)?;
    e.nl()?;
    for r in 0..index.points.len() {
        let p = &m.points[index.points.index[r]];
        e.int(i64::from(p.tag))?;
        for x in index.xyz(p.node as usize) {
            e.dbl(x)?;
        }
        e.physicals(&index.physicals(EntityRef { dim: 0, tag: p.tag }))?;
        e.nl()?;
    }
    for (&i, bbox) in index.curves.index.iter().zip(&curve_boxes) {
        let c = &m.curves[i];
        e.int(i64::from(c.tag))?;
        e.bbox(bbox)?;
        e.physicals(&index.physicals(EntityRef { dim: 1, tag: c.tag }))?;
        e.size(2)?;
        e.int(i64::from(c.start))?;
        e.int(-i64::from(c.end))?;
        e.nl()?;
    }
    for (&i, bbox) in index.surfaces.index.iter().zip(&surface_boxes) {
        let s = &m.surfaces[i];
        e.int(i64::from(s.tag))?;
        e.bbox(bbox)?;
        e.physicals(&index.physicals(EntityRef { dim: 2, tag: s.tag }))?;
        e.size(s.boundary.len())?;
        for &b in &s.boundary {
            e.int(b)?;
        }
        e.nl()?;
    }
    e.keyword("$EndEntities")
}

fn partitioned_entities(topo: &PartitionTopology, e: &mut Enc) -> io::Result<()> {
    e.keyword("$PartitionedEntities")?;
    e.size(topo.num_partitions as usize)?;
    e.nl()?;
    e.size(0)?; // ghost entities
    e.nl()?;
    for list in &topo.entities {
        e.size(list.len())?;
    }
    e.size(0)?;
    e.nl()?;
    for list in &topo.entities {
        for p in list {
            e.int(i64::from(p.tag))?;
            e.int(i64::from(p.parent.dim))?;
            e.int(i64::from(p.parent.tag))?;
            e.size(p.partitions.len())?;
            for &q in &p.partitions {
                e.int(i64::from(q))?;
            }
            if p.dim == 0 {
                for x in &p.bbox[..3] {
                    e.dbl(*x)?;
                }
                e.physicals(&p.physicals)?;
            } else {
                e.bbox(&p.bbox)?;
                e.physicals(&p.physicals)?;
                e.size(p.boundary.len())?;
                for &b in &p.boundary {
                    e.int(b)?;
                }
            }
            e.nl()?;
        }
    }
    e.keyword("$EndPartitionedEntities")
}

fn nodes(index: &MeshIndex, layout: &Layout, e: &mut Enc) -> io::Result<()> {
    let n = index.mesh.nodes.len();
    let blocks = (0..layout.nodes.len())
        .filter(|&g| !layout.nodes.group(g).is_empty())
        .count();
    e.keyword("$Nodes")?;
    e.size(blocks)?;
    e.size(n)?;
    e.size(n.min(1))?;
    e.size(n)?;
    e.nl()?;
    for (g, ent) in layout.node_entities.iter().enumerate() {
        let group = layout.nodes.group(g);
        if group.is_empty() {
            continue;
        }
        e.int(i64::from(ent.dim))?;
        e.int(i64::from(ent.tag))?;
        e.int(0)?;
        e.size(group.len())?;
        e.nl()?;
        par_records(e, group.len(), |e, k| {
            e.size(group[k] as usize + 1)?;
            e.nl()
        })?;
        par_records(e, group.len(), |e, k| {
            for x in index.xyz(group[k] as usize) {
                e.dbl(x)?;
            }
            e.nl()
        })?;
    }
    e.keyword("$EndNodes")
}

fn elements(index: &MeshIndex, layout: &Layout, e: &mut Enc) -> io::Result<()> {
    let m = index.mesh;
    // Point elements: runs of equal entity tag in `layout.points`.
    let mut point_blocks: Vec<(u32, &[(u32, u32)])> = Vec::new();
    let mut i = 0;
    while i < layout.points.len() {
        let mut j = i;
        while j < layout.points.len() && layout.points[j].0 == layout.points[i].0 {
            j += 1;
        }
        if layout.writes(0, layout.points[i].0) {
            point_blocks.push((layout.points[i].0, &layout.points[i..j]));
        }
        i = j;
    }
    let line_blocks: Vec<(u32, &[u32])> = (0..layout.line_entities.len())
        .map(|g| (layout.line_entities[g], layout.lines.group(g)))
        .filter(|&(t, g)| !g.is_empty() && layout.writes(1, t))
        .collect();
    let triangle_blocks: Vec<(u32, &[u32])> = (0..layout.triangle_entities.len())
        .map(|g| (layout.triangle_entities[g], layout.triangles.group(g)))
        .filter(|&(t, g)| !g.is_empty() && layout.writes(2, t))
        .collect();
    let total: usize = point_blocks.iter().map(|b| b.1.len()).sum::<usize>()
        + line_blocks.iter().map(|b| b.1.len()).sum::<usize>()
        + triangle_blocks.iter().map(|b| b.1.len()).sum::<usize>();
    e.keyword("$Elements")?;
    e.size(point_blocks.len() + line_blocks.len() + triangle_blocks.len())?;
    e.size(total)?;
    e.size(total.min(1))?;
    e.size(total)?;
    e.nl()?;
    let mut tag = 0usize;
    for (ent, block) in point_blocks {
        e.int(0)?;
        e.int(i64::from(ent))?;
        e.int(15)?;
        e.size(block.len())?;
        e.nl()?;
        for &(_, p) in block {
            tag += 1;
            e.size(tag)?;
            e.size(m.points[p as usize].node as usize + 1)?;
            e.nl()?;
        }
    }
    let quadratic = m.is_quadratic();
    for (ent, group) in line_blocks {
        e.int(1)?;
        e.int(i64::from(ent))?;
        e.int(if quadratic { 8 } else { 1 })?;
        e.size(group.len())?;
        e.nl()?;
        par_records(e, group.len(), |e, k| {
            let l = group[k] as usize;
            e.size(tag + k + 1)?;
            for v in m.lines[l] {
                e.size(v as usize + 1)?;
            }
            if quadratic {
                e.size(m.line_mid[l] as usize + 1)?;
            }
            e.nl()
        })?;
        tag += group.len();
    }
    for (ent, group) in triangle_blocks {
        e.int(2)?;
        e.int(i64::from(ent))?;
        e.int(if quadratic { 9 } else { 2 })?;
        e.size(group.len())?;
        e.nl()?;
        par_records(e, group.len(), |e, k| {
            let t = group[k] as usize;
            e.size(tag + k + 1)?;
            for v in m.triangles[t] {
                e.size(v as usize + 1)?;
            }
            if quadratic {
                for v in m.triangle_mid[t] {
                    e.size(v as usize + 1)?;
                }
            }
            e.nl()
        })?;
        tag += group.len();
    }
    e.keyword("$EndElements")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records formatted by chunks in parallel come out as one loop writes them, across
    /// several windows of chunks, in ASCII and in binary.
    #[test]
    fn parallel_records_are_the_bytes_of_one_loop() {
        use crate::out::{RECORD_CHUNK, RECORD_WINDOW};
        let n = RECORD_CHUNK * RECORD_WINDOW * 2 + 3 * RECORD_CHUNK + 7;
        let record = |e: &mut Enc, i: usize| -> io::Result<()> {
            e.size(i + 1)?;
            e.int(-(i as i64 % 1000))?;
            e.dbl(i as f64 * 0.1)?;
            e.nl()
        };
        for binary in [false, true] {
            let write = |parallel: bool| {
                let mut buf = Vec::new();
                let mut out = Out::new(&mut buf);
                let mut e = Enc {
                    out: &mut out,
                    binary,
                    fresh: true,
                };
                e.keyword("$Test").unwrap();
                if parallel {
                    par_records(&mut e, n, record).unwrap();
                } else {
                    for i in 0..n {
                        record(&mut e, i).unwrap();
                    }
                }
                e.keyword("$EndTest").unwrap();
                out.finish().unwrap();
                buf
            };
            let (one, par) = (write(false), write(true));
            assert!(one.len() > n * 3, "{} bytes", one.len());
            assert!(one == par, "binary {binary}: the bytes differ");
        }
    }
}
