//! Atomic file output.
//!
//! Every file is first written to a temporary file in its destination directory (so the
//! final rename stays within one file system), flushed, `fsync`ed, and only then renamed
//! over the destination; the directory is synced afterwards. A failure at any point removes
//! the temporary files, so a destination is either left as it was or holds the complete new
//! file — never a partial one. For multi-file outputs (`.pvtu` pieces, a glTF sidecar
//! buffer) each file is atomic on its own and the main file is renamed last, so a reader
//! never sees the main file refer to a missing or partial piece.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::ExportError;

/// Size of the write buffer of each output file.
const BUFFER_BYTES: usize = 1 << 20;

/// Temporary files older than this, left by a run that was killed while writing, are
/// removed when the same output is written again.
const STALE_SECS: u64 = 60;

/// Removes `dir/<prefix>*.tmp` files not modified for [`STALE_SECS`]: the temporary files
/// of a run killed while writing this output (a run writing it now keeps its file fresh).
fn remove_stale(dir: &Path, prefix: &std::ffi::OsStr) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let prefix = prefix.to_string_lossy();
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with(&*prefix) && name.ends_with(".tmp")) {
            continue;
        }
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age.as_secs() >= STALE_SECS);
        if old {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Writes `bytes` to `path` atomically (module documentation): a small file such as the
/// statistics or the heal report.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let mut set = FileSet::new();
    set.write_file(path, |w| {
        w.write_all(bytes).map_err(|e| ExportError::Io {
            path: None,
            source: e,
        })
    })?;
    set.commit().map(|_| ())
}

/// A set of files written together and committed (renamed into place) in creation order.
pub(crate) struct FileSet {
    pending: Vec<(PathBuf, tempfile::NamedTempFile)>,
}

impl FileSet {
    /// An empty set.
    pub(crate) fn new() -> Self {
        FileSet {
            pending: Vec::new(),
        }
    }

    /// Writes one file of the set through `fill`, which gets a buffered writer.
    pub(crate) fn write_file(
        &mut self,
        path: &Path,
        fill: impl FnOnce(&mut dyn Write) -> Result<(), ExportError>,
    ) -> Result<(), ExportError> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path.file_name().ok_or_else(|| {
            ExportError::BadOptions(format!("output path {path:?} has no file name"))
        })?;
        let mut prefix = std::ffi::OsString::from(".");
        prefix.push(name);
        prefix.push(".");
        remove_stale(&dir, &prefix);
        let mut b = tempfile::Builder::new();
        b.prefix(&prefix).suffix(".tmp");
        // created like any new file, so the umask applies (tempfile's default is 0600)
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            b.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let mut tmp = b.tempfile_in(&dir).map_err(|e| ExportError::io(path, e))?;
        {
            let mut w = BufWriter::with_capacity(BUFFER_BYTES, tmp.as_file_mut());
            fill(&mut w).map_err(|e| match e {
                ExportError::Io { path: None, source } => ExportError::io(path, source),
                e => e,
            })?;
            w.flush().map_err(|e| ExportError::io(path, e))?;
        }
        tmp.as_file()
            .sync_all()
            .map_err(|e| ExportError::io(path, e))?;
        self.pending.push((path.to_path_buf(), tmp));
        Ok(())
    }

    /// Renames every file into place, in the order written, and syncs the directories.
    /// Returns the paths written.
    pub(crate) fn commit(self) -> Result<Vec<PathBuf>, ExportError> {
        let mut done = Vec::with_capacity(self.pending.len());
        let mut dirs: Vec<PathBuf> = Vec::new();
        for (path, tmp) in self.pending {
            tmp.persist(&path)
                .map_err(|e| ExportError::io(&path, e.error))?;
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            if !dirs.contains(&dir) {
                dirs.push(dir);
            }
            done.push(path);
        }
        for dir in dirs {
            // Make the renames durable. Not every platform can open a directory for syncing;
            // the files themselves are already synced, so a failure to open is not an error.
            if let Ok(d) = File::open(&dir) {
                d.sync_all().map_err(|e| ExportError::io(&dir, e))?;
            }
        }
        Ok(done)
    }
}
