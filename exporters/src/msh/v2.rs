//! MSH 2.2 sections (see the module documentation of `msh`).

use std::io;

use crate::error::ExportError;
use crate::index::MeshIndex;
use crate::mesh::EntityRef;
use crate::out::Out;

/// One element record before encoding.
struct Record {
    kind: i32,
    entity: EntityRef,
    partition: u32,
    /// Node indices, the first `len` of them used (corners, then mid-edge nodes).
    nodes: [u32; 6],
    len: usize,
}

/// The node list of an element: its corners, then (second order) its mid-edge nodes.
fn node_list(corners: &[u32], mids: &[u32]) -> ([u32; 6], usize) {
    let mut a = [0u32; 6];
    a[..corners.len()].copy_from_slice(corners);
    a[corners.len()..corners.len() + mids.len()].copy_from_slice(mids);
    (a, corners.len() + mids.len())
}

/// Writes a complete MSH 2.2 file.
pub(super) fn write(
    index: &MeshIndex,
    binary: bool,
    physical_only: bool,
    out: &mut Out,
) -> Result<(), ExportError> {
    let io = ExportError::stream;
    let m = index.mesh;
    if m.nodes.len() > i32::MAX as usize {
        return Err(ExportError::BadOptions(format!(
            "{} nodes do not fit MSH 2.2's 32-bit node tags",
            m.nodes.len()
        )));
    }
    super::header(index, "2.2", binary, out).map_err(io)?;

    out.s("$Nodes\n").map_err(io)?;
    out.int(m.nodes.len()).map_err(io)?;
    out.byte(b'\n').map_err(io)?;
    if binary {
        for v in 0..m.nodes.len() {
            out.i32_le(v as i32 + 1).map_err(io)?;
            for x in index.xyz(v) {
                out.f64_le(x).map_err(io)?;
            }
        }
    } else {
        // (records formatted in parallel, written in order)
        out.par_records(m.nodes.len(), |out, v| {
            out.int(v + 1)?;
            for x in index.xyz(v) {
                out.byte(b' ')?;
                out.float(x)?;
            }
            out.byte(b'\n')
        })
        .map_err(io)?;
    }
    if binary {
        out.byte(b'\n').map_err(io)?;
    }
    out.s("$EndNodes\n").map_err(io)?;

    // Partition of each element: triangles their own; lines and points the smallest
    // partition among the triangles touching their nodes (1 when none).
    let partitioned = m.num_partitions > 1;
    let node_partition: Vec<u32> = if partitioned {
        let mut np = vec![u32::MAX; m.nodes.len()];
        for (t, tri) in m.triangles.iter().enumerate() {
            for &v in tri {
                np[v as usize] = np[v as usize].min(m.triangle_partition[t] + 1);
            }
        }
        np.iter()
            .map(|&p| if p == u32::MAX { 1 } else { p })
            .collect()
    } else {
        Vec::new()
    };
    let part_of_line = |l: &[u32; 2]| -> u32 {
        if partitioned {
            node_partition[l[0] as usize].min(node_partition[l[1] as usize])
        } else {
            0
        }
    };
    let ntags: i32 = if partitioned { 4 } else { 2 };
    let quadratic = m.is_quadratic();

    let lines = index.lines_by_curve()?;
    let tris = index.triangles_by_surface()?;
    let mut count = 0usize;
    let copies = |e: EntityRef| match index.physicals(e).len() {
        0 if physical_only => 0,
        n => n.max(1),
    };
    for r in 0..index.points.len() {
        count += copies(EntityRef {
            dim: 0,
            tag: index.points.tags[r],
        });
    }
    for r in 0..index.curves.len() {
        count += copies(EntityRef {
            dim: 1,
            tag: index.curves.tags[r],
        }) * lines.group(r).len();
    }
    for r in 0..index.surfaces.len() {
        count += copies(EntityRef {
            dim: 2,
            tag: index.surfaces.tags[r],
        }) * tris.group(r).len();
    }
    if count > i32::MAX as usize {
        return Err(ExportError::BadOptions(format!(
            "{count} elements do not fit MSH 2.2's 32-bit element tags"
        )));
    }

    out.s("$Elements\n").map_err(io)?;
    out.int(count).map_err(io)?;
    out.byte(b'\n').map_err(io)?;
    let mut tag = 0i32;
    // one entity's records, each once per physical group (record `k` of `n` from `rec`)
    let mut block = |out: &mut Out,
                     rec: &(dyn Fn(usize) -> Record + Sync),
                     n: usize,
                     kind: i32,
                     e: EntityRef|
     -> io::Result<()> {
        let phys = index.physicals(e);
        let phys: Vec<u32> = match phys.is_empty() {
            true if physical_only => return Ok(()),
            true => vec![0],
            false => phys,
        };
        let np = phys.len();
        if binary {
            if n > 0 {
                out.i32_le(kind)?;
                out.i32_le((n * np) as i32)?;
                out.i32_le(ntags)?;
            }
            for k in 0..n {
                let rec = rec(k);
                for &ph in &phys {
                    tag += 1;
                    out.i32_le(tag)?;
                    out.i32_le(ph as i32)?;
                    out.i32_le(rec.entity.tag as i32)?;
                    if partitioned {
                        out.i32_le(1)?;
                        out.i32_le(rec.partition as i32)?;
                    }
                    for &v in &rec.nodes[..rec.len] {
                        out.i32_le(v as i32 + 1)?;
                    }
                }
            }
            return Ok(());
        }
        // (records formatted in parallel, written in order)
        let base = tag;
        out.par_records(n * np, |out, k| {
            let rec = rec(k / np);
            let ph = phys[k % np];
            out.int(base + k as i32 + 1)?;
            out.byte(b' ')?;
            out.int(rec.kind)?;
            out.byte(b' ')?;
            out.int(ntags)?;
            out.byte(b' ')?;
            out.int(ph)?;
            out.byte(b' ')?;
            out.int(rec.entity.tag)?;
            if partitioned {
                out.s(" 1 ")?;
                out.int(rec.partition)?;
            }
            for &v in &rec.nodes[..rec.len] {
                out.byte(b' ')?;
                out.int(v + 1)?;
            }
            out.byte(b'\n')
        })?;
        tag += (n * np) as i32;
        Ok(())
    };
    for r in 0..index.points.len() {
        let p = &m.points[index.points.index[r]];
        let e = EntityRef { dim: 0, tag: p.tag };
        let partition = if partitioned {
            node_partition[p.node as usize]
        } else {
            0
        };
        let (nodes, len) = node_list(&[p.node], &[]);
        let rec = |_: usize| Record {
            kind: 15,
            entity: e,
            partition,
            nodes,
            len,
        };
        block(out, &rec, 1, 15, e).map_err(io)?;
    }
    for r in 0..index.curves.len() {
        let e = EntityRef {
            dim: 1,
            tag: index.curves.tags[r],
        };
        let g = lines.group(r);
        let line_kind = if quadratic { 8 } else { 1 };
        let rec = |i: usize| {
            let k = g[i];
            let l = &m.lines[k as usize];
            let mid = if quadratic {
                std::slice::from_ref(&m.line_mid[k as usize])
            } else {
                &[]
            };
            let (nodes, len) = node_list(l, mid);
            Record {
                kind: line_kind,
                entity: e,
                partition: part_of_line(l),
                nodes,
                len,
            }
        };
        block(out, &rec, g.len(), line_kind, e).map_err(io)?;
    }
    for r in 0..index.surfaces.len() {
        let e = EntityRef {
            dim: 2,
            tag: index.surfaces.tags[r],
        };
        let g = tris.group(r);
        let tri_kind = if quadratic { 9 } else { 2 };
        let rec = |i: usize| {
            let t = g[i];
            let mid: &[u32] = if quadratic {
                &m.triangle_mid[t as usize]
            } else {
                &[]
            };
            let (nodes, len) = node_list(&m.triangles[t as usize], mid);
            Record {
                kind: tri_kind,
                entity: e,
                partition: if partitioned {
                    m.triangle_partition[t as usize] + 1
                } else {
                    0
                },
                nodes,
                len,
            }
        };
        block(out, &rec, g.len(), tri_kind, e).map_err(io)?;
    }
    if binary {
        out.byte(b'\n').map_err(io)?;
    }
    out.s("$EndElements\n").map_err(io)?;
    Ok(())
}
