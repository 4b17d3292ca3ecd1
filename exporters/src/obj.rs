//! Wavefront `.obj` output.
//!
//! Vertices (`v x y z`, 2D as `z = 0` or mapped through [`Mesh::plane`]) in node order,
//! then the triangles (`f a b c`, 1-based, counter-clockwise in the model plane) in one
//! object (`o`) per physical group of surfaces, in tag order, and within it one group
//! (`g surface_<tag>`) per model surface, in tag order. A surface in several physical
//! groups is written once, in the object of its smallest group tag; surfaces in no group
//! go last, in the object `no_physical_group`. Object names are the group names with
//! whitespace replaced by `_` (OBJ names end at whitespace). Line elements are not written.

use std::io::Write;
use std::path::Path;

use crate::atomic::FileSet;
use crate::error::ExportError;
use crate::index::MeshIndex;
use crate::mesh::{EntityRef, Mesh};
use crate::out::Out;
use crate::{Format, WriteOptions, Written};

#[cfg(doc)]
use crate::mesh::Plane;

/// Writes `mesh` as a Wavefront `.obj` file. Returns the file written and the time spent
/// syncing.
pub fn write(mesh: &Mesh, path: &Path, opts: &WriteOptions) -> Result<Written, ExportError> {
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    opts.encoding_for(Format::Obj)?;
    let mut files = FileSet::new(opts.durability);
    files.write_file(path, |w| write_indexed(&index, w))?;
    files.commit()
}

/// Writes `mesh` in `.obj` form to a stream. Same content as [`write()`].
pub fn write_to(mesh: &Mesh, w: &mut dyn Write, opts: &WriteOptions) -> Result<(), ExportError> {
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    opts.encoding_for(Format::Obj)?;
    write_indexed(&index, w)
}

/// Replaces whitespace so that a name stays one OBJ token.
pub(crate) fn token(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect()
}

/// The surfaces of each object: (object name, surface ranks), objects in output order.
pub(crate) fn objects(index: &MeshIndex) -> Vec<(String, Option<u32>, Vec<usize>)> {
    let mut by_group: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
    let mut none = Vec::new();
    for r in 0..index.surfaces.len() {
        match index.first_physical(EntityRef {
            dim: 2,
            tag: index.surfaces.tags[r],
        }) {
            Some(g) => by_group.entry(g).or_default().push(r),
            None => none.push(r),
        }
    }
    let mut list: Vec<(String, Option<u32>, Vec<usize>)> = by_group
        .into_iter()
        .map(|(g, s)| {
            let name = index
                .names
                .get(&(2, g))
                .map_or_else(|| format!("physical_{g}"), |n| n.to_string());
            (name, Some(g), s)
        })
        .collect();
    if !none.is_empty() {
        list.push(("no_physical_group".to_string(), None, none));
    }
    list
}

fn write_indexed(index: &MeshIndex, w: &mut dyn Write) -> Result<(), ExportError> {
    let m = index.mesh;
    let tris = index.triangles_by_surface()?;
    let mut out = Out::new(w);
    (|| -> std::io::Result<()> {
        out.s("# qdconvert mesh: ")?;
        out.int(m.nodes.len())?;
        out.s(" vertices, ")?;
        out.int(m.triangles.len())?;
        out.s(" triangles")?;
        if !m.unit.is_empty() {
            out.s(", unit ")?;
            out.s(&token(&m.unit))?;
        }
        out.byte(b'\n')?;
        // (records formatted in parallel, written in order)
        out.par_records(m.nodes.len(), |out, v| {
            out.s("v")?;
            for x in index.xyz(v) {
                out.byte(b' ')?;
                out.float(x)?;
            }
            out.byte(b'\n')
        })?;
        for (name, _, surfaces) in objects(index) {
            out.s("o ")?;
            out.s(&token(&name))?;
            out.byte(b'\n')?;
            for r in surfaces {
                out.s("g surface_")?;
                out.int(index.surfaces.tags[r])?;
                out.byte(b'\n')?;
                let group = tris.group(r);
                out.par_records(group.len(), |out, k| {
                    out.s("f")?;
                    for v in m.triangles[group[k] as usize] {
                        out.byte(b' ')?;
                        out.int(u64::from(v) + 1)?;
                    }
                    out.byte(b'\n')
                })?;
            }
        }
        Ok(())
    })()
    .map_err(ExportError::stream)?;
    out.finish().map_err(ExportError::stream)
}
