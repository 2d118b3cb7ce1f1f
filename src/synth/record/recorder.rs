//! [`Recorder`]: CDR messages, attachments and metadata → one MCAP file, written under
//! `<path>.tmp` and renamed to `<path>` by [`Recorder::finish`].
//!
//! Built on the `mcap` crate's writer: zstd chunks, `ros2msg` schemas with dependency blocks
//! ([`crate::msg::schema`]), message encoding `cdr`, one channel per topic registered on its first
//! message, sequence numbers per channel, `publish_time = log_time`, and a summary section
//! with statistics, schema/channel repeats, chunk, attachment and metadata indexes and summary
//! offsets (the crate's defaults, kept explicit below). Nothing reads a clock: attachment
//! `create_time` is its log time and the header's library string is fixed, so the same calls
//! give the same bytes. The crate refuses further writes after an I/O error; so does this.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};

use crate::msg::{CdrEncode, CdrError, ros2msg_schema};
use crate::output::atomic::Pending;

/// The MCAP header's `library`: fixed, so recordings do not depend on who wrote them when.
pub const LIBRARY: &str = concat!("duplo-batch synth ", env!("CARGO_PKG_VERSION"));

/// How a recording is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecorderOptions {
    /// zstd level of the chunks (1..=22; 1 and 3 are measured in `benches/synth_record.rs`).
    pub zstd_level: i32,
    /// Uncompressed bytes after which a chunk is closed.
    pub chunk_size_bytes: u64,
    /// MCAP header profile (`ros2`).
    pub profile: String,
    /// zstd worker threads per chunk (0: compress on the writing thread). Part of the output's
    /// identity: zstd's multi-threaded frames differ from single-threaded ones, so it is fixed
    /// here rather than taken from the machine.
    pub compression_threads: u32,
    /// Channel metadata by topic, written when the topic's channel is registered (the ROS 2
    /// profile's `offered_qos_profiles`, for instance).
    pub channel_metadata: BTreeMap<String, BTreeMap<String, String>>,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            zstd_level: 1,
            chunk_size_bytes: 4 << 20,
            profile: "ros2".into(),
            compression_threads: 0,
            channel_metadata: BTreeMap::new(),
        }
    }
}

/// Why a recording could not be written. Every variant names the file (the final path; the
/// bytes go to `<path>.tmp` until [`Recorder::finish`]).
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: MCAP writer: {source}", path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{}: topic {topic}: {source}", path.display())]
    Encode {
        path: PathBuf,
        topic: String,
        #[source]
        source: CdrError,
    },
    #[error("{}: topic {topic}: no shipped definition for message type {type_name}", path.display())]
    UnknownType {
        path: PathBuf,
        topic: String,
        type_name: String,
    },
    #[error(
        "{}: topic {topic} was registered as {registered}, cannot also carry {requested}",
        path.display()
    )]
    TopicTypeMismatch {
        path: PathBuf,
        topic: String,
        registered: String,
        requested: String,
    },
    #[error("{}: {what} has log time {log_time_ns} ns, before the Unix epoch", path.display())]
    NegativeTime {
        path: PathBuf,
        what: String,
        log_time_ns: i64,
    },
    #[error("{}: zstd level {level} is outside 1..=22", path.display())]
    BadLevel { path: PathBuf, level: i32 },
    #[error("{}: the writer thread stopped without a result (it panicked)", path.display())]
    WriterThread { path: PathBuf },
    #[error("{}: dropped before finish, nothing written", path.display())]
    Abandoned { path: PathBuf },
}

/// What [`Recorder::finish`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordSummary {
    /// The final path.
    pub path: PathBuf,
    /// File size.
    pub bytes: u64,
    /// Messages per topic, sorted by topic.
    pub messages: BTreeMap<String, u64>,
}

/// One registered topic.
#[derive(Debug)]
struct TopicState {
    channel_id: u16,
    type_name: String,
    next_sequence: u32,
    count: u64,
}

/// Writes one MCAP recording. See the module documentation.
pub struct Recorder {
    path: PathBuf,
    /// `None` once finished (or after `finish` failed).
    writer: Option<McapWriter>,
    /// `<path>.tmp`, removed if the recorder is dropped unfinished. Declared after `writer`,
    /// so the writer is closed first.
    pending: Option<Pending>,
    schemas: BTreeMap<String, u16>,
    topics: BTreeMap<String, TopicState>,
    channel_metadata: BTreeMap<String, BTreeMap<String, String>>,
}

fn write_options(opts: &RecorderOptions, path: &Path) -> Result<WriteOptions, RecordError> {
    let level = u32::try_from(opts.zstd_level)
        .ok()
        .filter(|l| (1..=22).contains(l))
        .ok_or_else(|| RecordError::BadLevel {
            path: path.to_path_buf(),
            level: opts.zstd_level,
        })?;
    Ok(WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .compression_level(level)
        .compression_threads(opts.compression_threads)
        .chunk_size(Some(opts.chunk_size_bytes))
        .profile(opts.profile.clone())
        .library(LIBRARY)
        .emit_statistics(true)
        .emit_summary_offsets(true)
        .emit_message_indexes(true)
        .emit_chunk_indexes(true)
        .emit_attachment_indexes(true)
        .emit_metadata_indexes(true)
        .repeat_channels(true)
        .repeat_schemas(true))
}

fn log_time(path: &Path, what: &str, log_time_ns: i64) -> Result<u64, RecordError> {
    u64::try_from(log_time_ns).map_err(|_| RecordError::NegativeTime {
        path: path.to_path_buf(),
        what: what.to_owned(),
        log_time_ns,
    })
}

type McapWriter = Writer<BufWriter<File>>;

fn mcap_error(path: &Path, source: mcap::McapError) -> RecordError {
    RecordError::Mcap {
        path: path.to_path_buf(),
        source,
    }
}

/// The open writer, or the crate's "write after failure" once it is gone.
fn writer_of<'w>(
    writer: &'w mut Option<McapWriter>,
    path: &Path,
) -> Result<&'w mut McapWriter, RecordError> {
    writer
        .as_mut()
        .ok_or_else(|| mcap_error(path, mcap::McapError::AttemptedWriteAfterFailure))
}

impl Recorder {
    /// Starts `<path>.tmp` (replacing any leftover one); `path` itself appears at `finish`.
    pub fn create(path: &Path, opts: &RecorderOptions) -> Result<Recorder, RecordError> {
        let options = write_options(opts, path)?;
        let (pending, file) = Pending::create(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let writer = options
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|source| RecordError::Mcap {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Recorder {
            path: path.to_path_buf(),
            writer: Some(writer),
            pending: Some(pending),
            schemas: BTreeMap::new(),
            topics: BTreeMap::new(),
            channel_metadata: opts.channel_metadata.clone(),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Encodes `msg` and writes it on `topic` (registered as `M::TYPE_NAME` on first use).
    pub fn write<M: CdrEncode>(
        &mut self,
        topic: &str,
        log_time_ns: i64,
        msg: &M,
    ) -> Result<(), RecordError> {
        let data = msg.to_cdr().map_err(|source| RecordError::Encode {
            path: self.path.clone(),
            topic: topic.to_owned(),
            source,
        })?;
        self.write_cdr(topic, M::TYPE_NAME, log_time_ns, &data)
    }

    /// Writes an already-encoded CDR message (encapsulation header included) of `type_name`.
    pub fn write_cdr(
        &mut self,
        topic: &str,
        type_name: &str,
        log_time_ns: i64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let time = log_time(&self.path, topic, log_time_ns)?;
        let channel_id = self.channel_for(topic, type_name)?;
        let Some(state) = self.topics.get_mut(topic) else {
            // channel_for registered it; unreachable, but never a panic.
            return Err(self.unknown(topic, type_name));
        };
        let header = MessageHeader {
            channel_id,
            sequence: state.next_sequence,
            log_time: time,
            publish_time: time,
        };
        state.next_sequence = state.next_sequence.wrapping_add(1);
        state.count += 1;
        writer_of(&mut self.writer, &self.path)?
            .write_to_known_channel(&header, data)
            .map_err(|source| mcap_error(&self.path, source))
    }

    /// Writes an attachment (e.g. `target.yaml`); its create time is its log time.
    pub fn attachment(
        &mut self,
        name: &str,
        media_type: &str,
        log_time_ns: i64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let time = log_time(&self.path, &format!("attachment {name}"), log_time_ns)?;
        let attachment = Attachment {
            log_time: time,
            create_time: time,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: Cow::Borrowed(data),
        };
        writer_of(&mut self.writer, &self.path)?
            .attach(&attachment)
            .map_err(|source| mcap_error(&self.path, source))
    }

    /// Writes a metadata record (e.g. `duplo`: robot, tier, pipeline, seed).
    pub fn metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        let record = Metadata {
            name: name.to_owned(),
            metadata: entries.clone(),
        };
        writer_of(&mut self.writer, &self.path)?
            .write_metadata(&record)
            .map_err(|source| mcap_error(&self.path, source))
    }

    /// Writes the summary section and footer, flushes, and renames `<path>.tmp` to `path`.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        let path = self.path.clone();
        let mcap_err = |source| RecordError::Mcap {
            path: path.clone(),
            source,
        };
        let io_err = |source| RecordError::Io {
            path: path.clone(),
            source,
        };
        let Some(mut writer) = self.writer.take() else {
            return Err(mcap_err(mcap::McapError::AttemptedWriteAfterFailure));
        };
        writer.finish().map_err(mcap_err)?;
        let mut buffered = writer.into_inner();
        buffered.flush().map_err(io_err)?;
        let file = buffered.into_inner().map_err(|e| io_err(e.into_error()))?;
        file.sync_all().map_err(io_err)?;
        drop(file);
        if let Some(pending) = self.pending.take() {
            pending.commit().map_err(io_err)?;
        }
        let bytes = std::fs::metadata(&self.path).map_err(io_err)?.len();
        let messages = std::mem::take(&mut self.topics)
            .into_iter()
            .map(|(topic, s)| (topic, s.count))
            .collect();
        Ok(RecordSummary {
            path: self.path.clone(),
            bytes,
            messages,
        })
    }

    fn unknown(&self, topic: &str, type_name: &str) -> RecordError {
        RecordError::UnknownType {
            path: self.path.clone(),
            topic: topic.to_owned(),
            type_name: type_name.to_owned(),
        }
    }

    /// The channel of `topic`, registering it (and its type's schema) on first use.
    fn channel_for(&mut self, topic: &str, type_name: &str) -> Result<u16, RecordError> {
        if let Some(state) = self.topics.get(topic) {
            if state.type_name != type_name {
                return Err(RecordError::TopicTypeMismatch {
                    path: self.path.clone(),
                    topic: topic.to_owned(),
                    registered: state.type_name.clone(),
                    requested: type_name.to_owned(),
                });
            }
            return Ok(state.channel_id);
        }
        let schema_id = self.schema_for(topic, type_name)?;
        let metadata = self
            .channel_metadata
            .get(topic)
            .cloned()
            .unwrap_or_default();
        let channel_id = writer_of(&mut self.writer, &self.path)?
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(|source| mcap_error(&self.path, source))?;
        self.topics.insert(
            topic.to_owned(),
            TopicState {
                channel_id,
                type_name: type_name.to_owned(),
                next_sequence: 0,
                count: 0,
            },
        );
        Ok(channel_id)
    }

    fn schema_for(&mut self, topic: &str, type_name: &str) -> Result<u16, RecordError> {
        if let Some(&id) = self.schemas.get(type_name) {
            return Ok(id);
        }
        let text = ros2msg_schema(type_name).ok_or_else(|| self.unknown(topic, type_name))?;
        let id = writer_of(&mut self.writer, &self.path)?
            .add_schema(type_name, "ros2msg", text.as_bytes())
            .map_err(|source| mcap_error(&self.path, source))?;
        self.schemas.insert(type_name.to_owned(), id);
        Ok(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::{self, OpenOptions, ReadFilter};
    use crate::msg::typed::{Header, JointState};
    use crate::msg::{ExecutionEvent, TypedMessage, WireFormat};
    use crate::output::atomic::tmp_path;
    use crate::synth::record::PipelinedRecorder;

    fn joint_state(t: i64) -> JointState {
        JointState {
            header: Header {
                stamp_nanos: t,
                frame_id: String::new(),
                seq: None,
            },
            name: vec!["elbow_joint".into()],
            position: vec![t as f64 * 1e-9],
            ..JointState::default()
        }
    }

    fn event(t: i64) -> ExecutionEvent {
        ExecutionEvent {
            stamp_nanos: t,
            state: "GRASP".into(),
            attempt: 1,
            result: "ok".into(),
            ..ExecutionEvent::default()
        }
    }

    /// The same calls, on either recorder.
    fn record_plain(path: &Path) -> RecordSummary {
        let mut rec = Recorder::create(path, &RecorderOptions::default()).expect("create");
        for k in 0..50 {
            rec.write("/joint_states", 1_000 + k, &joint_state(1_000 + k))
                .expect("write");
        }
        rec.attachment("target.yaml", "application/yaml", 5, b"blocks: []\n")
            .expect("attach");
        rec.write("/assembly/event", 2_000, &event(2_000))
            .expect("write");
        rec.metadata("duplo", &BTreeMap::from([("seed".into(), "7".into())]))
            .expect("metadata");
        rec.finish().expect("finish")
    }

    fn record_pipelined(path: &Path) -> RecordSummary {
        let rec = Recorder::create(path, &RecorderOptions::default()).expect("create");
        let mut rec = PipelinedRecorder::spawn(rec, 4).expect("spawn");
        for k in 0..50 {
            rec.write("/joint_states", 1_000 + k, &joint_state(1_000 + k))
                .expect("write");
        }
        rec.attachment("target.yaml", "application/yaml", 5, b"blocks: []\n")
            .expect("attach");
        rec.write("/assembly/event", 2_000, &event(2_000))
            .expect("write");
        rec.metadata("duplo", &BTreeMap::from([("seed".into(), "7".into())]))
            .expect("metadata");
        rec.finish().expect("finish")
    }

    #[test]
    fn plain_and_pipelined_recordings_are_byte_identical_and_renamed() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b, c) = (
            dir.path().join("a.mcap"),
            dir.path().join("b.mcap"),
            dir.path().join("c.mcap"),
        );
        let summary = record_plain(&a);
        record_plain(&b);
        record_pipelined(&c);
        assert!(!tmp_path(&a).exists());
        assert_eq!(summary.messages["/joint_states"], 50);
        assert_eq!(summary.messages["/assembly/event"], 1);
        let bytes = std::fs::read(&a).expect("read");
        assert_eq!(summary.bytes, bytes.len() as u64);
        assert_eq!(bytes, std::fs::read(&b).expect("read"));
        assert_eq!(bytes, std::fs::read(&c).expect("read"));
    }

    #[test]
    fn our_reader_sees_channels_sequences_and_values() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.mcap");
        record_plain(&path);
        let rec = ingest::open(&path, &OpenOptions { strict: true }).expect("opens");
        assert!(rec.warnings().is_empty());
        assert_eq!(rec.info().library, LIBRARY);
        assert_eq!(rec.info().profile, "ros2");
        assert!(rec.info().indexed);
        let mut n = 0;
        for msg in rec.messages(&ReadFilter {
            topics: vec!["/joint_states".into()],
            ..ReadFilter::all()
        }) {
            let msg = msg.expect("message");
            assert_eq!(msg.sequence, n);
            assert_eq!(msg.publish_time_ns, msg.log_time_ns);
            let js = JointState::decode(&msg.data, WireFormat::Cdr).expect("decodes");
            assert_eq!(js, joint_state(1_000 + i64::from(n)));
            n += 1;
        }
        assert_eq!(n, 50);
    }

    #[test]
    fn a_dropped_recorder_leaves_no_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.mcap");
        let mut rec = Recorder::create(&path, &RecorderOptions::default()).expect("create");
        rec.write("/joint_states", 1, &joint_state(1))
            .expect("write");
        assert!(tmp_path(&path).exists());
        drop(rec);
        assert!(!tmp_path(&path).exists() && !path.exists());
        let rec = Recorder::create(&path, &RecorderOptions::default()).expect("create");
        let mut rec = PipelinedRecorder::spawn(rec, 2).expect("spawn");
        rec.write("/joint_states", 1, &joint_state(1))
            .expect("write");
        drop(rec);
        assert!(!tmp_path(&path).exists() && !path.exists());
    }

    #[test]
    fn bad_calls_are_typed_errors_naming_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.mcap");
        let bad = RecorderOptions {
            zstd_level: 0,
            ..RecorderOptions::default()
        };
        assert!(matches!(
            Recorder::create(&path, &bad),
            Err(RecordError::BadLevel { level: 0, .. })
        ));
        let mut rec = Recorder::create(&path, &RecorderOptions::default()).expect("create");
        rec.write("/x", 1, &joint_state(1)).expect("write");
        let err = rec.write("/x", 2, &event(2)).expect_err("other type");
        assert!(
            matches!(err, RecordError::TopicTypeMismatch { .. }),
            "{err}"
        );
        assert!(err.to_string().contains("run.mcap"), "{err}");
        let err = rec.write("/y", -1, &event(2)).expect_err("negative");
        assert!(matches!(err, RecordError::NegativeTime { .. }), "{err}");
        let err = rec.write_cdr("/z", "pkg/msg/Nope", 1, &[0, 1, 0, 0]);
        assert!(matches!(err, Err(RecordError::UnknownType { .. })));
        let missing = dir.path().join("no/such/dir/run.mcap");
        assert!(matches!(
            Recorder::create(&missing, &RecorderOptions::default()),
            Err(RecordError::Io { .. })
        ));
        // A failure on the writer thread surfaces on a later call.
        let rec = Recorder::create(&path, &RecorderOptions::default()).expect("create");
        let mut rec = PipelinedRecorder::spawn(rec, 1).expect("spawn");
        rec.write_cdr("/z", "pkg/msg/Nope", 1, vec![0, 1, 0, 0])
            .expect("queued");
        let mut later = Ok(());
        for k in 0..4 {
            later = later.and(rec.write("/j", k, &joint_state(k)));
        }
        let err = later
            .err()
            .unwrap_or_else(|| rec.finish().expect_err("fails"));
        assert!(matches!(err, RecordError::UnknownType { .. }), "{err}");
    }
}
