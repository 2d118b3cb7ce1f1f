//! The dataset stage's errors. A recording that cannot be turned into frames is named with its
//! file; a file the dataset cannot write is named with its path and what was being done.

use std::path::PathBuf;

/// Why a dataset (or one recording of it) could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error(transparent)]
    Ingest(#[from] crate::ingest::IngestError),
    #[error(transparent)]
    Sync(#[from] crate::sync::SyncError),
    #[error(transparent)]
    Perception(#[from] crate::perception::run::PerceptionError),
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    #[error(transparent)]
    Batch(#[from] crate::batch::BatchError),
    /// `--labels truth` on a recording without the simulator's truth.
    #[error(
        "{}: no ground truth on {topic} (a recording from a real robot): use --labels perception",
        path.display()
    )]
    NoTruth { path: PathBuf, topic: String },
    /// The colour and depth topics gave no pair.
    #[error("{}: no RGB-D frames on {color} and {depth}", path.display())]
    NoFrames {
        path: PathBuf,
        color: String,
        depth: String,
    },
    /// A frame whose depth is not registered to its colour image.
    #[error(
        "{}: frame at {stamp_ns} ns: depth is {depth_w}x{depth_h}, colour {color_w}x{color_h}: \
         datasets need depth aligned to colour (e.g. /camera/aligned_depth_to_color)",
        path.display()
    )]
    DepthNotAligned {
        path: PathBuf,
        stamp_ns: i64,
        color_w: u32,
        color_h: u32,
        depth_w: u32,
        depth_h: u32,
    },
    #[error("{}: {what}: {source}", path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        source: std::io::Error,
    },
    #[error("{}: encoding the image: {source}", path.display())]
    Encode {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("{}: writing JSON: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{}: writing Parquet: {source}", path.display())]
    Parquet {
        path: PathBuf,
        source: parquet::errors::ParquetError,
    },
    #[error("{}: building the table: {source}", path.display())]
    Arrow {
        path: PathBuf,
        source: arrow::error::ArrowError,
    },
    /// An option out of its range, or options that do not go together.
    #[error("{0}")]
    Options(String),
}

impl DatasetError {
    /// Whether the input (a recording, an option, a pipeline) is at fault, not the machine.
    pub fn is_bad_input(&self) -> bool {
        match self {
            DatasetError::Output(e) => e.is_bad_input(),
            DatasetError::Io { .. }
            | DatasetError::Encode { .. }
            | DatasetError::Json { .. }
            | DatasetError::Parquet { .. }
            | DatasetError::Arrow { .. } => false,
            DatasetError::Batch(crate::batch::BatchError::Shard { .. }) => true,
            DatasetError::Batch(_) => false,
            _ => true,
        }
    }

    pub fn io(
        path: impl Into<PathBuf>,
        what: &'static str,
        source: std::io::Error,
    ) -> DatasetError {
        DatasetError::Io {
            path: path.into(),
            what,
            source,
        }
    }
}
