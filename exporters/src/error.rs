//! The error every writer returns.
//!
//! Three kinds of failure are kept apart, as the caller reacts to each differently:
//! the request was wrong ([`ExportError::UnknownFormat`], [`ExportError::BadOptions`]),
//! the file system refused ([`ExportError::Io`]), or the mesh or this crate is at fault
//! ([`ExportError::InvalidMesh`], [`ExportError::Internal`]: a bug to report).

use std::path::PathBuf;

use crate::mesh::MeshError;

/// Why a mesh could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The output path has no extension this crate writes.
    ///
    /// ```
    /// use qdconvert_exporters::{ExportError, Format};
    /// let e = Format::from_path("mesh.stl").unwrap_err();
    /// assert!(matches!(e, ExportError::UnknownFormat { .. }));
    /// assert!(e.to_string().contains(".msh"));
    /// ```
    #[error("cannot tell the output format of {path:?} from its extension {ext:?}; known extensions: {known}")]
    UnknownFormat {
        /// The path given.
        path: PathBuf,
        /// Its extension (empty when it has none).
        ext: String,
        /// The known extensions, comma separated.
        known: String,
    },
    /// The options cannot be satisfied for this format or this mesh.
    ///
    /// ```
    /// use qdconvert_exporters::{write, Coordinates, ExportError, Mesh, WriteOptions};
    /// let mesh = Mesh { num_partitions: 1, ..Mesh::default() };
    /// let dir = std::env::temp_dir();
    /// let opts = WriteOptions { coordinates: Coordinates::Plane3d, ..WriteOptions::default() };
    /// // The mesh has no 3D plane to map its coordinates through.
    /// let e = write(&mesh, dir.join("no-plane.vtu"), &opts).unwrap_err();
    /// assert!(matches!(e, ExportError::BadOptions(_)));
    /// ```
    #[error("bad write options: {0}")]
    BadOptions(String),
    /// The mesh breaks its own invariants: a bug in whatever produced it.
    ///
    /// ```
    /// use qdconvert_exporters::{write, ExportError, Mesh, WriteOptions};
    /// let mesh = Mesh { num_partitions: 0, ..Mesh::default() };
    /// let e = write(&mesh, std::env::temp_dir().join("bad.msh"), &WriteOptions::default());
    /// assert!(matches!(e, Err(ExportError::InvalidMesh(_))));
    /// ```
    #[error("{0} (a bug in the mesh producer, please report it)")]
    InvalidMesh(#[from] MeshError),
    /// Creating, writing, syncing or renaming a file failed.
    #[error("cannot write {}: {source}", path.as_ref().map_or("<stream>".to_string(), |p| p.display().to_string()))]
    Io {
        /// The file being written, when writing to a file.
        path: Option<PathBuf>,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A broken invariant inside this crate (please report it).
    #[error("internal error in the mesh writer (please report it): {0}")]
    Internal(String),
}

impl ExportError {
    /// An I/O error on `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ExportError::Io {
            path: Some(path.into()),
            source,
        }
    }

    /// An I/O error on a caller-supplied stream.
    pub(crate) fn stream(source: std::io::Error) -> Self {
        ExportError::Io { path: None, source }
    }
}
