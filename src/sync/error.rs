//! The sync stage's error type: reading the recording, decoding a message, a message of the
//! wrong type, a missing camera model, and the TF buffer's own [`TfError`].

use std::path::PathBuf;

use crate::ingest::{Channel, IngestError, Recording};
use crate::msg::{ChannelSchema, DecodeError, DefinitionError, ImageError, Registry, WireFormat};

use super::tf::TfError;

/// Why sync could not align a recording.
#[derive(Debug, thiserror::Error)]
pub enum SyncError {
    /// The recording could not be read (the message names the file and place).
    #[error(transparent)]
    Ingest(#[from] IngestError),
    /// A message that does not decode as its type.
    #[error("{}: {topic} at log time {log_time_ns} ns: {error}", path.display())]
    Decode {
        path: PathBuf,
        topic: String,
        log_time_ns: i64,
        error: Box<DecodeError>,
    },
    /// A channel whose message encoding we cannot read.
    #[error("{}: {topic}: {error}", path.display())]
    Definition {
        path: PathBuf,
        topic: String,
        error: DefinitionError,
    },
    /// A topic that holds another type than the one sync reads there.
    #[error("{}: {topic} holds {found}, not {expected}", path.display())]
    WrongType {
        path: PathBuf,
        topic: String,
        found: String,
        expected: &'static str,
    },
    /// Image bytes that do not make pixels.
    #[error("{}: {topic} at log time {log_time_ns} ns: {error}", path.display())]
    Image {
        path: PathBuf,
        topic: String,
        log_time_ns: i64,
        error: Box<ImageError>,
    },
    /// A message the pairing listed and that a later read did not find again.
    #[error("{}: {topic}: no message at log time {log_time_ns} ns (rank {rank})", path.display())]
    MessageGone {
        path: PathBuf,
        topic: String,
        log_time_ns: i64,
        rank: u32,
    },
    /// A frame that names a channel the recording does not have (a [`super::FrameMeta`] from
    /// another recording).
    #[error("{}: no channel {channel} (the recording has {channels})", path.display())]
    NoChannel {
        path: PathBuf,
        channel: usize,
        channels: usize,
    },
    /// No CameraInfo for an image's frame.
    #[error("{}: {topic}: no CameraInfo for frame \"{frame_id}\"{when}", path.display())]
    NoCameraInfo {
        path: PathBuf,
        topic: String,
        frame_id: String,
        /// Empty, or ` at or before {stamp} ns` for the latest-before policy.
        when: String,
    },
    /// A CameraInfo whose intrinsics cannot project (what [`crate::model::camera`] rejects).
    #[error("{}: {topic}: CameraInfo at stamp {stamp_ns} ns has unusable intrinsics: {error}", path.display())]
    BadIntrinsics {
        path: PathBuf,
        topic: String,
        stamp_ns: i64,
        error: Box<crate::model::camera::CameraError>,
    },
    /// A transform lookup failed.
    #[error(transparent)]
    Tf(#[from] TfError),
}

/// The wire format of a channel's messages.
pub(crate) fn wire_format(rec: &Recording, ch: &Channel) -> Result<WireFormat, SyncError> {
    let (schema_encoding, schema): (&str, &[u8]) = match &ch.schema {
        Some(s) => (&s.encoding, &s.data),
        None => ("", b""),
    };
    let cs = ChannelSchema {
        type_name: &ch.message_type,
        message_encoding: &ch.message_encoding,
        schema_encoding,
        schema,
    };
    Registry::wire_format(&cs).map_err(|error| SyncError::Definition {
        path: rec.path().to_path_buf(),
        topic: ch.topic.clone(),
        error,
    })
}

/// Whether a recorded type name (`pkg/msg/Type` or ROS 1 `pkg/Type`) is `canonical`
/// (`pkg/msg/Type`).
pub(crate) fn is_type(recorded: &str, canonical: &str) -> bool {
    recorded == canonical || recorded == canonical.replacen("/msg/", "/", 1)
}
