//! The batch's own errors: a bad `--shard`, an output folder it cannot use. A recording that
//! cannot be replayed is not one of them: it becomes an `error` row of the manifest
//! ([`super::run::RunError`]) and the batch goes on.

use std::path::PathBuf;

/// Why a batch could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error("--shard {given:?}: {reason}")]
    Shard { given: String, reason: &'static str },
    #[error("{}: {what}: {source}", path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        source: std::io::Error,
    },
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    #[error("cannot start {jobs} worker threads: {reason}")]
    Threads { jobs: usize, reason: String },
}

impl BatchError {
    pub fn io(path: impl Into<PathBuf>, what: &'static str, source: std::io::Error) -> BatchError {
        BatchError::Io {
            path: path.into(),
            what,
            source,
        }
    }
}
