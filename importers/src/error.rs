//! Import errors: bad input (with the file and, where known, the entity), I/O, and internal
//! failures that ask to be reported.

use std::path::PathBuf;

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The extension names no known format.
    #[error("{}: unknown input format; known extensions: {known}", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// The known extensions, comma separated.
        known: String,
    },
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file's content is malformed or unusable.
    #[error("{}: {}{message}", path.display(), entity.as_ref().map(|e| format!("{e}: ")).unwrap_or_default())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The offending entity, when one is to blame (`LINE #1F`, `path#outline`).
        entity: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The format is known but this build cannot read it (e.g. STEP without the `occt`
    /// feature).
    #[error("{}: {message}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A reader failed in a way that is a bug; please report it with the file.
    #[error("{}: internal error in the {reader} reader (please report this with the file): {message}", path.display())]
    Internal {
        /// The file.
        path: PathBuf,
        /// Which reader.
        reader: &'static str,
        /// What happened.
        message: String,
    },
}

impl ImportError {
    /// Malformed content, with an optional entity.
    pub fn invalid(
        path: impl Into<PathBuf>,
        entity: Option<String>,
        message: impl Into<String>,
    ) -> ImportError {
        ImportError::Invalid {
            path: path.into(),
            entity,
            message: message.into(),
        }
    }
}
