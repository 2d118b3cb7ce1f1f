//! The ingest stage's error type and its warning collector.
//!
//! Every variant names the file and the place (byte offset, record, topic) so that `main.rs`
//! prints it as one line. Warnings are for damage that was skipped while everything readable
//! was kept; the library never prints them, it returns them with the results.

use std::fmt;
use std::path::{Path, PathBuf};

/// Why a recording could not be opened or read.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    /// The file system refused (missing file, permissions, ...).
    #[error("{}: cannot read: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A 0-byte file.
    #[error("{}: empty file, not a recording", path.display())]
    Empty { path: PathBuf },
    /// Content that is none of the supported formats.
    #[error("{}: not a recording ({reason})", path.display())]
    NotRecording { path: PathBuf, reason: String },
    /// A format we recognise, in a version we do not read.
    #[error("{}: unsupported {format} version {version:?}", path.display())]
    UnsupportedVersion {
        path: PathBuf,
        format: &'static str,
        version: String,
    },
    /// A record whose bytes do not make sense.
    #[error("{}: at byte {offset}: {reason}", path.display())]
    Corrupt {
        path: PathBuf,
        offset: u64,
        reason: String,
    },
    /// A chunk whose stored CRC does not match its content (an error only in strict mode).
    #[error("{}: chunk at byte {offset}: CRC mismatch (stored {saved:#010x}, computed {computed:#010x})", path.display())]
    BadChunkCrc {
        path: PathBuf,
        offset: u64,
        saved: u32,
        computed: u32,
    },
    /// A chunk compressed with something we cannot decompress (an error only in strict mode).
    #[error("{}: chunk at byte {offset}: unknown compression {compression:?}", path.display())]
    UnknownCompression {
        path: PathBuf,
        offset: u64,
        compression: String,
    },
    /// The file ended inside a record (an error only in strict mode; else a warning).
    #[error("{}: truncated at byte {offset}: {reason}", path.display())]
    Truncated {
        path: PathBuf,
        offset: u64,
        reason: String,
    },
    /// Reading every chunk found another number of messages on a channel than the index that
    /// the recording was listed from ([`crate::ingest::Recording::verify`]).
    #[error("{}: topic {topic}: the index lists {listed} messages, the chunks hold {found}", path.display())]
    CountMismatch {
        path: PathBuf,
        topic: String,
        listed: u64,
        found: u64,
    },
    /// A ROS 2 bag's sqlite database could not be queried.
    #[error("{}: sqlite: {error}", path.display())]
    Sqlite {
        path: PathBuf,
        error: rusqlite::Error,
    },
    /// A ROS 2 bag's `metadata.yaml` (or a bag directory's layout) is not usable.
    #[error("{}: {reason}", path.display())]
    BadBag { path: PathBuf, reason: String },
    /// A row of a ROS 2 bag's `messages` table that cannot be read.
    #[error("{}: messages row {row}: {reason}", path.display())]
    BadRow {
        path: PathBuf,
        row: i64,
        reason: String,
    },
}

impl IngestError {
    pub(crate) fn io(path: &Path, error: std::io::Error) -> Self {
        IngestError::Io {
            path: path.to_path_buf(),
            error,
        }
    }

    pub(crate) fn corrupt(path: &Path, offset: u64, reason: impl Into<String>) -> Self {
        IngestError::Corrupt {
            path: path.to_path_buf(),
            offset,
            reason: reason.into(),
        }
    }

    pub(crate) fn sqlite(path: &Path, error: rusqlite::Error) -> Self {
        IngestError::Sqlite {
            path: path.to_path_buf(),
            error,
        }
    }

    pub(crate) fn bad_bag(path: &Path, reason: impl Into<String>) -> Self {
        IngestError::BadBag {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    pub(crate) fn truncated(path: &Path, offset: u64, reason: impl Into<String>) -> Self {
        IngestError::Truncated {
            path: path.to_path_buf(),
            offset,
            reason: reason.into(),
        }
    }
}

/// Something skipped while reading: the damage is named, the rest was read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// The message as one line, naming file and place.
    pub message: String,
}

impl Warning {
    /// A warning about `path`: `PATH: message`.
    pub fn new(path: &std::path::Path, message: impl std::fmt::Display) -> Self {
        Warning {
            message: format!("{}: {message}", path.display()),
        }
    }

    /// A warning made from the error that would have been raised in strict mode.
    pub fn from_error(error: &IngestError, what_was_done: &str) -> Self {
        Warning {
            message: format!("{error}; {what_was_done}"),
        }
    }
}

impl Warning {
    /// The warning for a chunk that the end of the file cuts (`error` says where): the
    /// `messages` whose records lie wholly inside the first `kept` bytes of its records were
    /// read, of the `size` its header claims.
    pub(crate) fn cut_chunk(error: &IngestError, messages: u64, kept: usize, size: u64) -> Self {
        Warning::from_error(
            error,
            &format!(
                "kept the {messages} messages wholly inside the first {kept} of its {size} uncompressed bytes"
            ),
        )
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Where non-fatal damage is recorded while reading; returned with the results.
#[derive(Debug, Default, Clone)]
pub struct Warnings {
    items: Vec<Warning>,
}

impl Warnings {
    /// Records `error` as a warning when not `strict`, else returns it as the error.
    pub(crate) fn skip_or_fail(
        &mut self,
        strict: bool,
        error: IngestError,
        what_was_done: &str,
    ) -> Result<(), IngestError> {
        if strict {
            return Err(error);
        }
        self.items.push(Warning::from_error(&error, what_was_done));
        Ok(())
    }

    pub(crate) fn push(&mut self, warning: Warning) {
        self.items.push(warning);
    }

    pub(crate) fn extend(&mut self, other: Warnings) {
        self.items.extend(other.items);
    }

    /// The warnings in the order they were met.
    pub fn as_slice(&self) -> &[Warning] {
        &self.items
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn into_vec(self) -> Vec<Warning> {
        self.items
    }
}
