//! Atomic file output.
//!
//! Every file is first written to a temporary file in its destination directory (so the
//! final rename stays within one file system), flushed, `fsync`ed, and only then renamed
//! over the destination; the directory is synced afterwards ([`Durability::Synced`], the
//! default; [`Durability::Renamed`] leaves the syncing out, see there). A failure at any point removes
//! the temporary files, so a destination is either left as it was or holds the complete new
//! file — never a partial one. For multi-file outputs (`.pvtu` pieces, a glTF sidecar
//! buffer) each file is atomic on its own and the main file is renamed last, so a reader
//! never sees the main file refer to a missing or partial piece.
//!
//! New files get 0666 less the umask, a replaced file keeps its permissions. A temporary
//! file a killed process left behind is removed the next time a process writes into its
//! directory (once per directory and process, when it is older than a minute).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::ExportError;
use crate::{Durability, Written};

/// Size of the write buffer of each output file.
const BUFFER_BYTES: usize = 1 << 20;

/// Temporary files older than this, left by a run that was killed while writing, are
/// removed when the next run writes into their directory.
const STALE_SECS: u64 = 60;

/// Removes, once per directory and process, the temporary files of this module's naming
/// (`.<name>.<6 random characters>.tmp`) not modified for [`STALE_SECS`]: those of a run
/// killed while writing (a run writing now keeps its file fresh). Once per directory, so
/// that a batch writing many files into one directory reads it once, not once per file.
fn remove_stale(dir: &Path) {
    type Swept = std::sync::Mutex<std::collections::HashSet<PathBuf>>;
    static SWEPT: std::sync::OnceLock<Swept> = std::sync::OnceLock::new();
    let first = SWEPT
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(dir.to_path_buf());
    if !first {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        let ours = name
            .strip_prefix('.')
            .and_then(|n| n.strip_suffix(".tmp"))
            .and_then(|n| n.rsplit_once('.'))
            .is_some_and(|(base, rand)| {
                !base.is_empty()
                    && rand.len() == 6
                    && rand.bytes().all(|b| b.is_ascii_alphanumeric())
            });
        if !ours {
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
    let mut set = FileSet::new(Durability::Synced);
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
    durability: Durability,
    /// Time spent syncing so far.
    synced: std::time::Duration,
}

impl FileSet {
    /// An empty set whose files are made as durable as `durability` says.
    pub(crate) fn new(durability: Durability) -> Self {
        FileSet {
            pending: Vec::new(),
            durability,
            synced: std::time::Duration::ZERO,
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
        remove_stale(&dir);
        let mut b = tempfile::Builder::new();
        b.prefix(&prefix).suffix(".tmp");
        // created like any new file, so the umask applies (tempfile's default is 0600)
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            b.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let mut tmp = b.tempfile_in(&dir).map_err(|e| ExportError::io(path, e))?;
        // a file replaced keeps its permissions
        if let Ok(meta) = std::fs::metadata(path) {
            tmp.as_file()
                .set_permissions(meta.permissions())
                .map_err(|e| ExportError::io(path, e))?;
        }
        {
            let mut w = BufWriter::with_capacity(BUFFER_BYTES, tmp.as_file_mut());
            fill(&mut w).map_err(|e| match e {
                ExportError::Io { path: None, source } => ExportError::io(path, source),
                e => e,
            })?;
            w.flush().map_err(|e| ExportError::io(path, e))?;
        }
        if self.durability == Durability::Synced {
            let t = std::time::Instant::now();
            tmp.as_file()
                .sync_all()
                .map_err(|e| ExportError::io(path, e))?;
            self.synced += t.elapsed();
        }
        self.pending.push((path.to_path_buf(), tmp));
        Ok(())
    }

    /// Renames every file into place, in the order written, and syncs the directories
    /// ([`Durability::Synced`]). Returns the paths written and the time spent syncing.
    pub(crate) fn commit(mut self) -> Result<Written, ExportError> {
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
        if self.durability == Durability::Synced {
            let t = std::time::Instant::now();
            for dir in dirs {
                // Make the renames durable. Not every platform can open a directory for
                // syncing; the files themselves are already synced, so a failure to open is
                // not an error.
                if let Ok(d) = File::open(&dir) {
                    d.sync_all().map_err(|e| ExportError::io(&dir, e))?;
                }
            }
            self.synced += t.elapsed();
        }
        Ok(Written {
            files: done,
            sync_seconds: self.synced.as_secs_f64(),
        })
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn a_replaced_file_keeps_its_permissions_and_stale_temporaries_go() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("m.vtu");
        // written by an earlier process: this one has not swept the directory yet
        std::fs::write(&out, b"one").unwrap();
        std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o600)).unwrap();
        // a temporary file of a killed run, two minutes old, and a fresh one
        let stale = d.path().join(".m.vtu.Ab12Cd.tmp");
        let fresh = d.path().join(".m.vtu.Xy34Zw.tmp");
        let mine = d.path().join(".notes.tmp");
        for p in [&stale, &fresh, &mine] {
            std::fs::write(p, b"partial").unwrap();
        }
        let old = std::time::SystemTime::now() - std::time::Duration::from_secs(120);
        for p in [&stale, &mine] {
            File::options()
                .write(true)
                .open(p)
                .unwrap()
                .set_modified(old)
                .unwrap();
        }
        write_atomic(&out, b"two").unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"two");
        let mode = std::fs::metadata(&out).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
        assert!(
            !stale.exists(),
            "the killed run's temporary file is removed"
        );
        assert!(fresh.exists(), "a temporary file being written now stays");
        assert!(mine.exists(), "a file of another naming stays");
    }
}
