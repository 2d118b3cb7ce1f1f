//! `duplo-batch dataset`: training data from recordings, in the BOP, COCO and LeRobot v3.0
//! formats.
//!
//! - [`frame`]: what every format is written from: labelled frames, instances, masks, the
//!   catalog's shapes as objects;
//! - [`source`]: a recording's frames with their labels, from the simulator's truth
//!   (`/gt/bricks`, `/gt/instances`) or from perception's fused tracks (estimates, each with its
//!   fit quality), in batches in frame order;
//! - [`render`]: the amodal silhouette of a brick model at a pose (synth's rasteriser), and the
//!   visible part of each from the truth's instance image or from the measured depth;
//! - [`bop`], [`coco`], [`lerobot`]: the three writers, each a [`DatasetWriter`];
//! - [`command`]: the command: inputs as `batch` takes them, shards, the writer, progress.

pub mod bop;
pub mod coco;
pub mod command;
pub mod error;
pub mod frame;
pub mod lerobot;
pub mod png;
pub mod render;
pub mod source;

pub use error::DatasetError;
pub use frame::{Instance, LabelQuality, LabelSource, LabeledFrame, Mask, RecordingInfo};

use crate::ingest::Recording;

/// What a writer wrote, for the command's summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WriteSummary {
    pub recordings: u64,
    pub frames: u64,
    pub instances: u64,
    /// Files written (images, masks, tables, metadata).
    pub files: u64,
    /// Where it all went.
    pub output: std::path::PathBuf,
}

/// One dataset format. The command calls [`DatasetWriter::begin`] once per recording, then
/// [`DatasetWriter::frames`] with its frames in order, a batch at a time (encode a batch in
/// parallel, e.g. with rayon), then [`DatasetWriter::end`]; [`DatasetWriter::finish`] after
/// the last recording writes what spans recordings and moves the result into place.
pub trait DatasetWriter {
    /// A recording starts; `rec` is open for what the format needs besides frames (LeRobot:
    /// joint states).
    fn begin(&mut self, info: &RecordingInfo, rec: &Recording) -> Result<(), DatasetError>;
    /// The next frames of the current recording, in frame order.
    fn frames(
        &mut self,
        info: &RecordingInfo,
        frames: Vec<LabeledFrame>,
    ) -> Result<(), DatasetError>;
    /// The current recording has no more frames.
    fn end(&mut self, info: &RecordingInfo) -> Result<(), DatasetError>;
    /// Writes what spans recordings.
    fn finish(self: Box<Self>) -> Result<WriteSummary, DatasetError>;
}

/// What the command tells every writer.
#[derive(Debug, Clone, PartialEq)]
pub struct WriterOptions {
    /// The shard this run writes (the whole dataset by default): writers whose files span
    /// recordings name them by shard so that shards never write the same file.
    pub shard: crate::batch::Shard,
    /// LeRobot: also store the depth image per frame (`observation.images.depth`).
    pub depth: bool,
    /// LeRobot: MP4 videos under `videos/` instead of images in the data files.
    pub video: bool,
    /// LeRobot: frames per second of the episode's time line (`None`: the camera's rate).
    pub fps: Option<f64>,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            shard: crate::batch::Shard::ALL,
            depth: false,
            video: false,
            fps: None,
        }
    }
}
