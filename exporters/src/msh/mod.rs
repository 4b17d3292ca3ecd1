//! Gmsh `.msh` output: format 4.1 (default) and 2.2, ASCII and binary.
//!
//! **4.1** writes `$MeshFormat`, `$PhysicalNames` (when there are groups), `$Entities`
//! (the model's points, curves and surfaces with bounding boxes, physical tags and signed
//! bounding entities from [`Mesh::curves`]/[`Mesh::surfaces`]), `$Nodes` in one block per
//! entity (each node in the block of the entity it is classified on, [`Mesh::node_entity`])
//! and `$Elements` grouped per entity: a point element (type 15) per model vertex, lines
//! (type 1) per curve, triangles (type 2) per surface; a second-order mesh has 3-node lines
//! (type 8) and 6-node triangles (type 9: corners, then the mid-edge nodes of sides 0-1,
//! 1-2, 2-0), in both versions, and is not written partitioned.
//!
//! When [`Mesh::num_partitions`] > 1 the 4.1 file is partitioned the way Gmsh writes a
//! partitioned mesh into one file (`Mesh.PartitionSplitMeshFiles = 0`, topology created):
//! `$PartitionedEntities` lists, for every model entity, one piece per partition set with
//! its parent, plus the partition interfaces (curves and points with a surface or curve as
//! parent) so that every node lies on exactly one entity; nodes and elements refer to
//! these pieces. See [`partition`] for how the pieces are found.
//!
//! **2.2** writes `$MeshFormat`, `$PhysicalNames`, `$Nodes`, `$Elements` with a physical
//! and an elementary tag per element (and, when partitioned, the partition as the
//! `1 partition` tag pair). The format has room for one physical tag per element, so, as
//! Gmsh does, an element whose entity is in several physical groups is written once per
//! group (with consecutive element tags), and with physical tag 0 when it is in none.
//!
//! As Gmsh does by default (`Mesh.SaveAll = 0`), when the mesh has physical groups only the
//! elements of entities in a physical group are written; [`WriteOptions::msh_save_all`]
//! writes every element. All nodes are written either way. Reader notes: MFEM (and so
//! Palace) rejects elements with physical tag 0, which only a save-all 2.2 file has;
//! meshio 5.3.5 cannot read a 4.1 file in which some element blocks have physical tags and
//! others have none (a save-all file of a mesh with some groups), nor any partitioned 4.1
//! file (Gmsh's own included).
//!
//! Numbering, both versions: node tag = index in [`Mesh::nodes`] + 1. Element tags run from
//! 1: point elements (by point tag), then lines (by curve tag, mesh order within a curve),
//! then triangles (by surface tag, mesh order within a surface). Binary files are
//! little-endian, with 8-byte `size_t` as Gmsh writes on 64-bit machines.

pub mod partition;
mod v2;
mod v4;

use std::io::Write;
use std::path::Path;

use crate::atomic::FileSet;
use crate::error::ExportError;
use crate::index::MeshIndex;
use crate::mesh::Mesh;
use crate::out::Out;
use crate::{Encoding, Format, MshVersion, WriteOptions, Written};

/// Writes `mesh` as a Gmsh `.msh` file at `path` (version, encoding and coordinates from
/// `opts`). Returns the file written and the time spent syncing.
pub fn write(mesh: &Mesh, path: &Path, opts: &WriteOptions) -> Result<Written, ExportError> {
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    let encoding = opts.encoding_for(Format::Msh)?;
    let mut files = FileSet::new(opts.durability);
    files.write_file(path, |w| write_indexed(&index, opts, encoding, w))?;
    files.commit()
}

/// Writes `mesh` in `.msh` form to a stream (for in-memory use). Same content as [`write()`].
pub fn write_to(mesh: &Mesh, w: &mut dyn Write, opts: &WriteOptions) -> Result<(), ExportError> {
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    let encoding = opts.encoding_for(Format::Msh)?;
    write_indexed(&index, opts, encoding, w)
}

fn write_indexed(
    index: &MeshIndex,
    opts: &WriteOptions,
    encoding: Encoding,
    w: &mut dyn Write,
) -> Result<(), ExportError> {
    let binary = encoding == Encoding::Binary;
    if index.mesh.is_quadratic() && index.mesh.num_partitions > 1 {
        return Err(ExportError::BadOptions(
            "second-order elements are not written partitioned: write them unpartitioned, or partition a first-order mesh".into(),
        ));
    }
    let physical_only = !opts.msh_save_all && !index.mesh.physical_groups.is_empty();
    let mut out = Out::new(w);
    match opts.msh_version {
        MshVersion::V4_1 => v4::write(index, binary, physical_only, &mut out)?,
        MshVersion::V2_2 => v2::write(index, binary, physical_only, &mut out)?,
    }
    out.finish().map_err(ExportError::stream)
}

/// `$MeshFormat` and `$PhysicalNames`, shared by both versions.
fn header(index: &MeshIndex, version: &str, binary: bool, out: &mut Out) -> std::io::Result<()> {
    out.s("$MeshFormat\n")?;
    out.s(version)?;
    out.s(if binary { " 1 8\n" } else { " 0 8\n" })?;
    if binary {
        out.i32_le(1)?;
        out.byte(b'\n')?;
    }
    out.s("$EndMeshFormat\n")?;
    if !index.names.is_empty() {
        out.s("$PhysicalNames\n")?;
        out.int(index.names.len())?;
        out.byte(b'\n')?;
        for (&(dim, tag), name) in &index.names {
            out.int(dim)?;
            out.byte(b' ')?;
            out.int(tag)?;
            out.s(" \"")?;
            out.s(name)?;
            out.s("\"\n")?;
        }
        out.s("$EndPhysicalNames\n")?;
    }
    Ok(())
}
