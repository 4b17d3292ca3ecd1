//! Mesh writers for qdconvert.
//!
//! Each format is one module with a `write` function that works only from the neutral
//! [`Mesh`] (the engine produces it; nothing here knows about meshing).
//! [`Format::from_path`] maps file extensions to formats, and [`write()`] dispatches on it:
//!
//! | extension | module | content |
//! |---|---|---|
//! | `.msh` | [`msh`] | Gmsh 4.1 (default) or 2.2, ASCII (default) or binary; `$PartitionedEntities` for a partitioned mesh |
//! | `.vtu` | [`vtu`] | VTK XML UnstructuredGrid, appended raw binary (default) or ASCII |
//! | `.pvtu` | [`vtu`] | VTK XML parallel grid: one `.vtu` piece per partition beside it |
//! | `.obj` | [`obj`] | Wavefront OBJ: an object per physical group, a group per model surface |
//! | `.gltf`, `.glb` | [`gltf`] | glTF 2.0: a primitive per physical group, each with its own material |
//!
//! Guarantees, for every format:
//! - **Validation first.** The mesh is checked ([`Mesh::validate`] and tag uniqueness)
//!   before anything is written; an inconsistent mesh is an [`ExportError::InvalidMesh`],
//!   never a panic or a partial file.
//! - **Atomic.** Files are written to a temporary file in the destination directory,
//!   synced and renamed into place (multi-file outputs: each file so, the main file last).
//! - **Deterministic.** The bytes depend only on the mesh and the options: no time stamps,
//!   no hash order, floats in shortest round-trip form.
//! - **Fast.** Output is buffered and the write loops do not allocate per element; the
//!   extra memory is a few integer arrays of the size of the mesh (about 2 s per format
//!   for 10 million triangles, see `examples/write_speed.rs`).
//!
//! Refusing to overwrite one of the program's inputs is the caller's job.

#![warn(missing_docs)]

mod atomic;
mod base64;
mod error;
pub mod gltf;
mod index;
mod mesh;
pub mod msh;
pub mod obj;
mod out;
pub mod vtu;

use std::path::{Path, PathBuf};

pub use atomic::write_atomic;
pub use error::ExportError;
pub use mesh::{
    CurveEntity, EntityRef, Mesh, MeshError, PhysicalGroup, Plane, PointEntity, SurfaceEntity,
};

/// An output file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// Gmsh `.msh` (version and encoding from [`WriteOptions`]).
    Msh,
    /// VTK XML unstructured grid `.vtu`.
    Vtu,
    /// VTK XML parallel unstructured grid `.pvtu`, with one `.vtu` piece per partition.
    Pvtu,
    /// Wavefront `.obj`.
    Obj,
    /// glTF 2.0 JSON `.gltf` (buffer embedded or beside it, see [`GltfBuffer`]).
    Gltf,
    /// glTF 2.0 binary `.glb`.
    Glb,
}

impl Format {
    /// Every format, in the order their extensions are listed in messages.
    pub const ALL: [Format; 6] = [
        Format::Msh,
        Format::Vtu,
        Format::Pvtu,
        Format::Obj,
        Format::Gltf,
        Format::Glb,
    ];

    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Msh => "msh",
            Format::Vtu => "vtu",
            Format::Pvtu => "pvtu",
            Format::Obj => "obj",
            Format::Gltf => "gltf",
            Format::Glb => "glb",
        }
    }

    /// The format of an extension (without the dot, any case).
    pub fn from_extension(ext: &str) -> Option<Format> {
        Format::ALL
            .into_iter()
            .find(|f| f.extension().eq_ignore_ascii_case(ext))
    }

    /// The format of a path, by its extension.
    ///
    /// ```
    /// use qdconvert_exporters::Format;
    /// assert_eq!(Format::from_path("board.MSH").unwrap(), Format::Msh);
    /// assert!(Format::from_path("board.stl").is_err());
    /// ```
    pub fn from_path(path: impl AsRef<Path>) -> Result<Format, ExportError> {
        let path = path.as_ref();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        Format::from_extension(ext).ok_or_else(|| ExportError::UnknownFormat {
            path: path.to_path_buf(),
            ext: ext.to_string(),
            known: Format::known_extensions(),
        })
    }

    /// `".msh, .vtu, ..."`: the extensions this crate writes.
    pub fn known_extensions() -> String {
        Format::ALL
            .iter()
            .map(|f| format!(".{}", f.extension()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// ASCII or binary output.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Encoding {
    /// Text.
    Ascii,
    /// Binary (`.msh`: Gmsh binary, little-endian; `.vtu`: appended raw data).
    Binary,
}

/// Gmsh file format version.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MshVersion {
    /// 4.1: entities, nodes in entity blocks, partitioned entities (default).
    #[default]
    V4_1,
    /// 2.2, for older solvers: one physical and one elementary tag per element.
    V2_2,
}

/// Which coordinates to write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Coordinates {
    /// The model's 2D plane, written as `(x, y, 0)` (default).
    #[default]
    Plane2d,
    /// Mapped to 3D through [`Mesh::plane`] (models from STEP/IGES); an error when the mesh
    /// has no plane.
    Plane3d,
}

/// Where a `.gltf` file keeps its binary buffer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum GltfBuffer {
    /// Inside the JSON as a base64 `data:` URI: one self-contained file (default).
    #[default]
    Embedded,
    /// In a `.bin` file beside the `.gltf` (same stem), referred to by a relative URI.
    Sidecar,
}

/// How durable the files [`write()`] leaves are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Durability {
    /// Each file is `fsync`ed before it is renamed into place, and its directory after
    /// (default): once `write` returns, the files survive a crash of the system or a power
    /// loss.
    #[default]
    Synced,
    /// Renamed into place without syncing: a reader never sees a partial file and a crash
    /// of the process loses nothing, but a crash of the system may lose the new files (the
    /// old ones then stay as they were). For batches of many small files, where syncing
    /// can take longer than meshing.
    Renamed,
}

/// What [`write_measured`] wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Written {
    /// The files written, the main file last (as [`write()`] returns them).
    pub files: Vec<PathBuf>,
    /// Wall time spent syncing files and directories, seconds (0 with
    /// [`Durability::Renamed`]).
    pub sync_seconds: f64,
}

/// Options of [`write()`]. `WriteOptions::default()` gives each format's usual form.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Output format; `None` (default): from the path's extension.
    pub format: Option<Format>,
    /// ASCII or binary; `None` (default): the format's usual one — ASCII for `.msh` (as
    /// Gmsh), appended raw binary for `.vtu`/`.pvtu`. `.obj` and `.gltf` are text only and
    /// `.glb` is binary only: asking otherwise is [`ExportError::BadOptions`].
    pub encoding: Option<Encoding>,
    /// Gmsh version for `.msh`; default 4.1.
    pub msh_version: MshVersion,
    /// `.msh`: write every element, also those of entities in no physical group (Gmsh's
    /// `Mesh.SaveAll = 1`; 2.2 gives them physical tag 0). Default `false`, Gmsh's own
    /// default: when the mesh has physical groups, only the elements of entities in one are
    /// written (so every element has a positive physical tag, as MFEM and Palace require,
    /// and every 4.1 element block has one, as meshio requires); a mesh without groups has
    /// all its elements written.
    pub msh_save_all: bool,
    /// 2D (default) or 3D coordinates.
    pub coordinates: Coordinates,
    /// `.vtu`/`.pvtu`: also write the line elements along model curves as `VTK_LINE` cells
    /// after the triangles. Default `false`: triangles only, which is what visualisation and
    /// most solvers reading VTK expect; the classification of boundary nodes is in the
    /// point data either way.
    pub vtk_lines: bool,
    /// `.gltf`: where the binary buffer goes; default embedded.
    pub gltf_buffer: GltfBuffer,
    /// Whether the files are synced to the disk before and after they are renamed into
    /// place; default synced.
    pub durability: Durability,
}

impl WriteOptions {
    /// The encoding to use for `format`, or the reason the asked one does not apply.
    pub(crate) fn encoding_for(&self, format: Format) -> Result<Encoding, ExportError> {
        let (default, allowed): (Encoding, &[Encoding]) = match format {
            Format::Msh => (Encoding::Ascii, &[Encoding::Ascii, Encoding::Binary]),
            Format::Vtu | Format::Pvtu => (Encoding::Binary, &[Encoding::Ascii, Encoding::Binary]),
            Format::Obj | Format::Gltf => (Encoding::Ascii, &[Encoding::Ascii]),
            Format::Glb => (Encoding::Binary, &[Encoding::Binary]),
        };
        match self.encoding {
            None => Ok(default),
            Some(e) if allowed.contains(&e) => Ok(e),
            Some(e) => Err(ExportError::BadOptions(format!(
                "{e:?} encoding is not available for .{}{}",
                format.extension(),
                match format {
                    Format::Gltf => " (use .glb for binary glTF)",
                    Format::Glb => " (use .gltf for JSON glTF)",
                    _ => "",
                }
            ))),
        }
    }
}

/// Writes `mesh` to `path` in the format of `opts.format`, or of the path's extension.
///
/// Returns the files written, the main file last (a `.pvtu` also writes its pieces, a
/// `.gltf` with [`GltfBuffer::Sidecar`] its `.bin`). Existing files are replaced atomically.
///
/// ```
/// use qdconvert_exporters::{write, Mesh, WriteOptions};
/// let mesh = Mesh { num_partitions: 1, ..Mesh::default() };
/// let path = std::env::temp_dir().join("qdconvert-doc-empty.msh");
/// let files = write(&mesh, &path, &WriteOptions::default()).unwrap();
/// assert_eq!(files, vec![path]);
/// ```
pub fn write(
    mesh: &Mesh,
    path: impl AsRef<Path>,
    opts: &WriteOptions,
) -> Result<Vec<PathBuf>, ExportError> {
    write_measured(mesh, path, opts).map(|w| w.files)
}

/// [`write()`], also telling how long syncing the files took.
pub fn write_measured(
    mesh: &Mesh,
    path: impl AsRef<Path>,
    opts: &WriteOptions,
) -> Result<Written, ExportError> {
    let path = path.as_ref();
    let format = match opts.format {
        Some(f) => f,
        None => Format::from_path(path)?,
    };
    match format {
        Format::Msh => msh::write(mesh, path, opts),
        Format::Vtu => vtu::write(mesh, path, opts),
        Format::Pvtu => vtu::write_parallel(mesh, path, opts),
        Format::Obj => obj::write(mesh, path, opts),
        Format::Gltf | Format::Glb => gltf::write(mesh, path, format, opts),
    }
}
