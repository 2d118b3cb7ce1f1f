//! The report stage's error type: every variant names the file (a part of the batch, or a file
//! the report writes) so that `main.rs` prints it as one line.

use std::path::PathBuf;

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A table folder of the batch that is missing (not a batch OUT, or an unfinished one).
    #[error("{}: no such folder (not a batch output?)", path.display())]
    NoTable { path: PathBuf },
    /// A folder or file that the file system refused to read.
    #[error("{}: cannot read: {error}", path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A part that is not readable Parquet.
    #[error("{}: not a readable Parquet part: {error}", path.display())]
    Parquet {
        path: PathBuf,
        error: parquet::errors::ParquetError,
    },
    /// A part whose record batches do not decode.
    #[error("{}: cannot decode: {error}", path.display())]
    Arrow {
        path: PathBuf,
        error: arrow::error::ArrowError,
    },
    /// A part without a column the report needs, or with it in another type.
    #[error("{}: column {column}: {problem}", path.display())]
    Column {
        path: PathBuf,
        column: &'static str,
        problem: String,
    },
    /// A run the manifest says is done whose part of a table is missing.
    #[error("{}: missing (the manifest says run {run_id} is ok)", path.display())]
    MissingPart { path: PathBuf, run_id: String },
    /// A batch whose manifest names no finished run.
    #[error("{}: no run with status ok in the manifest", path.display())]
    NoRuns { path: PathBuf },
    /// A file of the report that could not be written.
    #[error("{}: cannot write: {error}", path.display())]
    Write {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A figure that plotters could not draw.
    #[error("{}: cannot draw: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    /// A figure that could not be encoded as PNG.
    #[error("{}: cannot encode PNG: {error}", path.display())]
    Png {
        path: PathBuf,
        error: image::ImageError,
    },
}

impl ReportError {
    /// Bad input: the batch named on the command line is missing, unreadable or malformed.
    pub fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            ReportError::Write { .. } | ReportError::Draw { .. } | ReportError::Png { .. }
        )
    }

    pub(crate) fn write(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        ReportError::Write {
            path: path.into(),
            error,
        }
    }
}
