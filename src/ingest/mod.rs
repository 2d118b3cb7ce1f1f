//! Reading recordings: one API over MCAP files, ROS 2 bags (directories with `metadata.yaml`
//! and `.db3` or `.mcap` files, or a single `.db3`) and ROS 1 bags (format 2.0).
//!
//! This module owns the *container* half of ingest: detecting the format from content
//! ([`detect`]), listing channels with their counts, times and message definitions, reading
//! attachments and metadata records, and iterating raw messages in log-time order over chosen
//! topics and a time range ([`Recording::messages`]). It hands out serialized bytes plus the
//! channel's definition text; decoding them is the job of [`crate::msg`].
//!
//! Streaming: files are memory-mapped; messages are loaded one chunk (or one sqlite page) at a
//! time and merged by [`Messages`], so memory follows the chunk size, not the recording's
//! length. Damage is never a panic: it is an [`IngestError`] naming file and place, or a
//! [`Warning`] when the rest could still be read (a truncated file keeps every complete message
//! before the damage, those inside a chunk that the end of the file cuts included).
//! `OpenOptions::strict` turns skipped chunks into errors; [`Recording::verify`] reads every
//! chunk to check what opening reported (`inspect --strict`).
//!
//! ```no_run
//! use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
//! let rec = ingest::open("run.mcap", &OpenOptions::default())?;
//! for ch in rec.channels() {
//!     println!("{} {} {}", ch.topic, ch.message_type, ch.message_count);
//! }
//! let filter = ReadFilter { topics: vec!["/joint_states".into()], ..ReadFilter::all() };
//! for msg in rec.messages(&filter) {
//!     let msg = msg?;
//!     let _schema = rec.channels()[msg.channel].schema.as_ref();
//! }
//! # Ok::<(), duplo_batch::ingest::IngestError>(())
//! ```

mod compression;
pub mod detect;
pub mod error;
mod mcap_guard;
pub mod mcap_json;
pub mod mcap_reader;
mod prefetch;
pub mod recording;
pub mod report;
pub mod rosbag1;
pub mod rosbag2;

use std::path::{Path, PathBuf};
use std::rc::Rc;

pub use detect::{Detected, detect};
pub use error::{IngestError, Warning, Warnings};
use recording::ReadTally;
pub use recording::{
    Attachment, Channel, Format, MessageRef, Messages, MetadataRecord, RawMessage, ReadFilter,
    Schema,
};

use mcap_reader::McapSource;
use rosbag1::Rosbag1Source;
use rosbag2::{Rosbag2Contents, Rosbag2Source};

/// What [`Recording::verify`] read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Verified {
    /// Chunks decompressed and checked (MCAP, ROS 1).
    pub chunks: u64,
    /// Messages found in them, each counted against the channel's listed count.
    pub messages: u64,
    /// Whether the counts were compared (not for ROS 2 sqlite storage, which has no chunks).
    pub counts_checked: bool,
}

/// How to open a recording.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct OpenOptions {
    /// Damaged chunks (CRC mismatch, unknown compression, records overrunning the chunk) and
    /// malformed records are errors instead of being skipped with a warning. A truncated file
    /// is a warning either way: every whole message before the cut is read, those inside a
    /// chunk that the cut splits included ([`Recording::verify`] makes it an error).
    pub strict: bool,
}

/// Facts about the container, for `inspect`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ContainerInfo {
    /// Bytes on disk (all files of a bag directory).
    pub size_bytes: u64,
    /// The files read, in order.
    pub files: Vec<PathBuf>,
    /// Storage: `mcap`, `sqlite3`, `rosbag1`.
    pub storage: String,
    /// Compressions met: chunk compressions (`""` is none) and, for ROS 2 bags, the file
    /// compression of `metadata.yaml`.
    pub compression: Vec<String>,
    /// Chunks (MCAP, ROS 1); 0 where the format has none.
    pub chunk_count: u64,
    /// Whether channels were listed from an index (MCAP summary, ROS 1 index records) rather
    /// than a full scan.
    pub indexed: bool,
    /// The writer as the file names it (MCAP header library, rosbag2 `ros_distro`), if any.
    pub library: String,
    /// MCAP profile (`ros2`, `ros1`), ROS 2 serialization format; else empty.
    pub profile: String,
}

enum Source {
    Mcap(Vec<McapSource>),
    Rosbag2(Rosbag2Source),
    Rosbag1(Rosbag1Source),
}

/// An open recording: its channels, attachments and metadata, ready to read messages.
pub struct Recording {
    path: PathBuf,
    format: Format,
    info: ContainerInfo,
    channels: Vec<Channel>,
    attachments: Vec<Attachment>,
    metadata: Vec<MetadataRecord>,
    warnings: Warnings,
    source: Source,
}

/// Opens the recording at `path`, whatever its format (detected from content).
pub fn open(path: impl AsRef<Path>, options: &OpenOptions) -> Result<Recording, IngestError> {
    let path = path.as_ref();
    match detect(path)? {
        Detected::Mcap => open_mcap(path, options),
        Detected::Rosbag2Dir(dir) => {
            let (source, contents) = Rosbag2Source::open_dir(&dir, options.strict)?;
            Ok(rosbag2_recording(path, source, contents))
        }
        Detected::Rosbag2Db3 => {
            let (source, contents) = Rosbag2Source::open_db3_file(path)?;
            Ok(rosbag2_recording(path, source, contents))
        }
        Detected::Rosbag1 => open_rosbag1(path, options),
    }
}

fn open_mcap(path: &Path, options: &OpenOptions) -> Result<Recording, IngestError> {
    let (source, contents) = McapSource::open(path, options.strict)?;
    let size_bytes = std::fs::metadata(path)
        .map_err(|e| IngestError::io(path, e))?
        .len();
    let info = ContainerInfo {
        size_bytes,
        files: vec![path.to_path_buf()],
        storage: "mcap".into(),
        compression: contents.compressions.into_iter().collect(),
        chunk_count: contents.chunk_count,
        indexed: contents.indexed,
        library: contents.library,
        profile: contents.profile,
    };
    Ok(Recording {
        path: path.to_path_buf(),
        format: Format::Mcap,
        info,
        channels: contents.channels,
        attachments: contents.attachments,
        metadata: contents.metadata,
        warnings: contents.warnings,
        source: Source::Mcap(vec![source]),
    })
}

fn open_rosbag1(path: &Path, options: &OpenOptions) -> Result<Recording, IngestError> {
    let (source, contents) = Rosbag1Source::open(path, options.strict)?;
    let info = ContainerInfo {
        size_bytes: size_of(&[path.to_path_buf()]),
        files: vec![path.to_path_buf()],
        storage: "rosbag1".into(),
        compression: contents
            .compressions
            .into_iter()
            .map(|c| if c == "none" { String::new() } else { c })
            .collect(),
        chunk_count: contents.chunk_count,
        indexed: contents.indexed,
        library: String::new(),
        profile: String::new(),
    };
    Ok(Recording {
        path: path.to_path_buf(),
        format: Format::Rosbag1,
        info,
        channels: contents.channels,
        attachments: Vec::new(),
        metadata: Vec::new(),
        warnings: contents.warnings,
        source: Source::Rosbag1(source),
    })
}

fn size_of(files: &[PathBuf]) -> u64 {
    files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum()
}

fn rosbag2_recording(path: &Path, source: Rosbag2Source, contents: Rosbag2Contents) -> Recording {
    let info = ContainerInfo {
        size_bytes: size_of(&contents.files),
        files: contents.files,
        storage: contents.storage,
        compression: contents.compression,
        chunk_count: contents.chunk_count,
        indexed: false,
        library: contents.distro,
        profile: contents.serialization,
    };
    Recording {
        path: path.to_path_buf(),
        format: Format::Rosbag2,
        info,
        channels: contents.channels,
        attachments: contents.mcap_attachments,
        metadata: contents.mcap_metadata,
        warnings: contents.warnings,
        source: Source::Rosbag2(source),
    }
}

impl Recording {
    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn format(&self) -> Format {
        self.format
    }

    pub fn info(&self) -> &ContainerInfo {
        &self.info
    }

    /// Channels in a stable order (by id in the file); `RawMessage::channel` indexes this.
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// The channels on `topic` (a ROS 1 bag may have several connections per topic).
    pub fn channels_on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a Channel> + 'a {
        self.channels.iter().filter(move |c| c.topic == topic)
    }

    pub fn attachments(&self) -> &[Attachment] {
        &self.attachments
    }

    pub fn metadata(&self) -> &[MetadataRecord] {
        &self.metadata
    }

    /// Damage skipped while opening (reads add theirs to [`Messages::warnings`]).
    pub fn warnings(&self) -> &Warnings {
        &self.warnings
    }

    /// Total messages over all channels.
    pub fn message_count(&self) -> u64 {
        self.channels.iter().map(|c| c.message_count).sum()
    }

    /// Log time of the first message.
    pub fn start_ns(&self) -> Option<i64> {
        self.channels
            .iter()
            .filter_map(|c| c.first_log_time_ns)
            .min()
    }

    /// Log time of the last message (inclusive).
    pub fn end_ns(&self) -> Option<i64> {
        self.channels
            .iter()
            .filter_map(|c| c.last_log_time_ns)
            .max()
    }

    /// The messages selected by `filter`, in log-time order (ties in file order).
    pub fn messages(&self, filter: &ReadFilter) -> Messages<'_> {
        let selected: Rc<[bool]> = filter.selected(&self.channels).into();
        let segments = match &self.source {
            Source::Mcap(files) => files
                .iter()
                .flat_map(|f| f.segments(&selected, filter))
                .collect(),
            Source::Rosbag2(bag) => bag.segments(&selected, filter),
            Source::Rosbag1(bag) => bag.segments(&selected, filter),
        };
        Messages::new(segments)
    }

    /// Reads the whole recording to check what opening reported, as `mcap doctor` does: every
    /// chunk is decompressed and CRC-checked, every record parsed, and the messages found on
    /// each channel must be the count the index (or the scan) listed. Any damage is the error,
    /// a file cut short included: this is `inspect --strict`.
    pub fn verify(&self) -> Result<Verified, IngestError> {
        let (tally, counts_checked) = match &self.source {
            Source::Mcap(files) => (read_all(files)?, true),
            Source::Rosbag1(bag) => (bag.read_all()?, true),
            Source::Rosbag2(bag) => {
                let (files, has_db3) = bag.mcap_files();
                (read_all(files)?, !has_db3)
            }
        };
        if counts_checked {
            self.check_counts(&tally)?;
        }
        Ok(Verified {
            chunks: tally.chunks,
            messages: tally.messages.values().sum(),
            counts_checked,
        })
    }

    fn check_counts(&self, tally: &ReadTally) -> Result<(), IngestError> {
        for ch in &self.channels {
            let found = tally.messages.get(&ch.index).copied().unwrap_or(0);
            if found != ch.message_count {
                return Err(IngestError::CountMismatch {
                    path: self.path.clone(),
                    topic: ch.topic.clone(),
                    listed: ch.message_count,
                    found,
                });
            }
        }
        Ok(())
    }

    /// The MCAP summary section as the `mcap` crate reads it (single MCAP files only).
    pub fn mcap_summary(&self) -> Option<&mcap::Summary> {
        match &self.source {
            Source::Mcap(files) if files.len() == 1 => files[0].summary.as_ref(),
            _ => None,
        }
    }
}

/// [`McapSource::read_all`] over several files, added up.
fn read_all(files: &[McapSource]) -> Result<ReadTally, IngestError> {
    let mut tally = ReadTally::default();
    for f in files {
        tally.add(f.read_all()?);
    }
    Ok(tally)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A batch opens recordings on worker threads: an open recording must move between them.
    #[test]
    fn a_recording_can_move_to_another_thread() {
        fn is_send<T: Send>() {}
        is_send::<Recording>();
        is_send::<IngestError>();
    }
}
