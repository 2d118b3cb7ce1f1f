//! The output stage's error type.

use std::path::PathBuf;

use crate::ingest::IngestError;

/// Why an export could not be written. Every variant names the file (and the topic or the
/// place where there is one) so that `main.rs` prints it as one line.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The recording could not be read (bad input).
    #[error(transparent)]
    Ingest(#[from] IngestError),
    /// `--topic` named a topic that the recording does not hold (bad input).
    #[error("{}: no topic {topic:?} in the recording (it has: {known})", path.display())]
    UnknownTopic {
        path: PathBuf,
        topic: String,
        known: String,
    },
    /// A time range whose start lies after its end (bad input).
    #[error("{}: empty time range: start {start_ns} ns is after end {end_ns} ns", path.display())]
    EmptyRange {
        path: PathBuf,
        start_ns: i64,
        end_ns: i64,
    },
    /// The file system refused (creating the folder, writing, renaming, hashing the log).
    #[error("{}: {what}: {error}", path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        error: std::io::Error,
    },
    /// The Parquet writer failed.
    #[error("{}: writing Parquet: {error}", path.display())]
    Parquet {
        path: PathBuf,
        error: parquet::errors::ParquetError,
    },
    /// An Arrow array could not be assembled (a decoded value that does not fit the schema
    /// derived from the same definition: a bug, reported instead of a panic).
    #[error("{}: topic {topic}: building Arrow arrays: {reason}", path.display())]
    Arrow {
        path: PathBuf,
        topic: String,
        reason: String,
    },
}

impl OutputError {
    /// Whether the error is the input's fault (exit code 2), not the machine's.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            OutputError::Ingest(_)
                | OutputError::UnknownTopic { .. }
                | OutputError::EmptyRange { .. }
        )
    }

    pub(crate) fn io(path: impl Into<PathBuf>, what: &'static str, error: std::io::Error) -> Self {
        OutputError::Io {
            path: path.into(),
            what,
            error,
        }
    }

    pub(crate) fn parquet(path: impl Into<PathBuf>, error: parquet::errors::ParquetError) -> Self {
        OutputError::Parquet {
            path: path.into(),
            error,
        }
    }
}
