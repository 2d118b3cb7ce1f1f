//! The format-neutral vocabulary of a recording (channels, schemas, attachments, metadata, raw
//! messages, read filters) and the log-time merge that every format's reader feeds.
//!
//! Each format reader cuts its recording into *segments*: runs of messages that it can load one
//! at a time and whose messages are in log-time order once loaded (an MCAP or ROS 1 chunk,
//! sorted; a sqlite file, queried `ORDER BY timestamp`). A segment knows a lower bound of its
//! log times before it is loaded. [`Messages`] loads a segment only when the earliest message
//! not yet handed out could come from it, so at any time only the segments that overlap in time
//! are in memory: memory follows the chunk size and the overlap, not the recording's length.
//! Ties in log time keep file order (segment order, then order inside the segment), which is
//! the "stable sort by log time" of the MCAP indexed reader.

use std::cmp::{Ordering, Reverse};
use std::collections::{BTreeMap, BinaryHeap, VecDeque};
use std::sync::Arc;

use super::error::{IngestError, Warnings};

/// The container format of a recording, detected from its content.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Format {
    /// An MCAP file.
    Mcap,
    /// A ROS 2 bag: a directory with `metadata.yaml`, or a single `.db3` sqlite file.
    Rosbag2,
    /// A ROS 1 bag, format 2.0.
    Rosbag1,
}

impl Format {
    /// The name used in `inspect --json`: `mcap`, `rosbag2`, `rosbag1`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Mcap => "mcap",
            Format::Rosbag2 => "rosbag2",
            Format::Rosbag1 => "rosbag1",
        }
    }
}

/// The message definition a channel carries (MCAP schema, ROS 1 connection definition, ROS 2
/// `message_definitions` row).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// The id in the file (MCAP schema id; 0 where the format has none).
    pub id: u16,
    /// The type it defines, e.g. `sensor_msgs/msg/Image`.
    pub name: String,
    /// `ros2msg`, `ros2idl`, `ros1msg`, or what the file says.
    pub encoding: String,
    /// The definition text, as stored.
    pub data: Vec<u8>,
}

/// One stream of messages of one type: an MCAP channel, a ROS 1 connection, a ROS 2 topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Index of this channel in [`crate::ingest::Recording::channels`]; [`RawMessage::channel`]
    /// refers to it.
    pub index: usize,
    /// The id the file gives it (MCAP channel id, ROS 1 connection id, rosbag2 topic id).
    pub source_id: u32,
    pub topic: String,
    /// The message type, e.g. `sensor_msgs/msg/Image` (ROS 1: `sensor_msgs/Image`).
    pub message_type: String,
    /// How messages are serialized: `cdr`, `ros1`, or what the file says.
    pub message_encoding: String,
    /// The definition, or `None` where the file carries none (older rosbag2 `.db3`).
    pub schema: Option<Schema>,
    /// Format-specific facts: MCAP channel metadata, ROS 1 `md5sum`/`callerid`/`latching`,
    /// rosbag2 `offered_qos_profiles`.
    pub metadata: BTreeMap<String, String>,
    pub message_count: u64,
    /// Log time of the first and last message, `None` without messages.
    pub first_log_time_ns: Option<i64>,
    pub last_log_time_ns: Option<i64>,
}

/// Map a recording file read-only. The one `unsafe` of the container readers.
pub(crate) fn map_file(
    path: &std::path::Path,
) -> Result<memmap2::Mmap, crate::ingest::IngestError> {
    use crate::ingest::IngestError;
    let file = std::fs::File::open(path).map_err(|e| IngestError::io(path, e))?;
    // SAFETY: the map is read-only and every access is bounds-checked, so a file changed
    // underneath while mapped reads as damage, not as undefined reads past the map.
    unsafe { memmap2::Mmap::map(&file) }.map_err(|e| IngestError::io(path, e))
}

/// Messages seen on one channel while scanning a file: how many, and the first and last log
/// time. Every container reader keeps one per channel and applies it to the channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ChannelTally {
    count: u64,
    first_ns: i64,
    last_ns: i64,
}

impl ChannelTally {
    /// Count one message at `log_time_ns` under `key`.
    pub(crate) fn add<K: Ord>(tallies: &mut BTreeMap<K, ChannelTally>, key: K, log_time_ns: i64) {
        let t = tallies.entry(key).or_insert(ChannelTally {
            count: 0,
            first_ns: log_time_ns,
            last_ns: log_time_ns,
        });
        t.count += 1;
        t.first_ns = t.first_ns.min(log_time_ns);
        t.last_ns = t.last_ns.max(log_time_ns);
    }

    /// Set the channel's count and time range from this tally.
    pub(crate) fn apply_to(&self, channel: &mut Channel) {
        channel.message_count = self.count;
        channel.first_log_time_ns = Some(self.first_ns);
        channel.last_log_time_ns = Some(self.last_ns);
    }
}

/// What reading a whole file found ([`crate::ingest::Recording::verify`]): its chunks and the
/// messages per recording channel.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub(crate) struct ReadTally {
    pub chunks: u64,
    /// Recording channel index → messages found.
    pub messages: BTreeMap<usize, u64>,
}

impl ReadTally {
    pub(crate) fn add(&mut self, other: ReadTally) {
        self.chunks += other.chunks;
        for (channel, n) in other.messages {
            *self.messages.entry(channel).or_default() += n;
        }
    }
}

/// A file stored inside a recording (MCAP attachment).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attachment {
    pub name: String,
    pub media_type: String,
    pub log_time_ns: i64,
    pub create_time_ns: i64,
    pub data: Vec<u8>,
}

/// A named map of strings stored inside a recording (MCAP metadata record).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    pub name: String,
    pub entries: BTreeMap<String, String>,
}

/// One message as stored: the bytes are not decoded here.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// Index into [`crate::ingest::Recording::channels`].
    pub channel: usize,
    /// When it was recorded, ns since the Unix epoch.
    pub log_time_ns: i64,
    /// When it was published (the log time where the format has no other).
    pub publish_time_ns: i64,
    /// MCAP sequence number (0 elsewhere).
    pub sequence: u32,
    /// The serialized message.
    pub data: Vec<u8>,
}

impl RawMessage {
    /// This message as a [`MessageRef`] borrowing its bytes.
    pub fn as_ref(&self) -> MessageRef<'_> {
        MessageRef {
            channel: self.channel,
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            sequence: self.sequence,
            data: &self.data,
        }
    }
}

/// One message as stored, its bytes borrowed from the reader: a slice of the decompressed
/// chunk or of the file's memory map (no copy). [`Messages::next_ref`] hands these out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageRef<'a> {
    /// Index into [`crate::ingest::Recording::channels`].
    pub channel: usize,
    /// When it was recorded, ns since the Unix epoch.
    pub log_time_ns: i64,
    /// When it was published (the log time where the format has no other).
    pub publish_time_ns: i64,
    /// MCAP sequence number (0 elsewhere).
    pub sequence: u32,
    /// The serialized message.
    pub data: &'a [u8],
}

impl MessageRef<'_> {
    /// An owned copy.
    pub fn to_raw(&self) -> RawMessage {
        RawMessage {
            channel: self.channel,
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            sequence: self.sequence,
            data: self.data.to_vec(),
        }
    }
}

/// Bytes that the messages of one loaded chunk share: the decompressed chunk, or the file map.
pub(crate) type SharedBuf = Arc<dyn AsRef<[u8]> + Send + Sync>;

/// A message's bytes inside the reader: its own buffer, or a range of a shared one.
pub(crate) enum Payload {
    Owned(Vec<u8>),
    Shared {
        buf: SharedBuf,
        start: usize,
        end: usize,
    },
}

impl Payload {
    fn bytes(&self) -> &[u8] {
        match self {
            Payload::Owned(v) => v,
            Payload::Shared { buf, start, end } => &(**buf).as_ref()[*start..*end],
        }
    }

    fn into_vec(self) -> Vec<u8> {
        match self {
            Payload::Owned(v) => v,
            shared => shared.bytes().to_vec(),
        }
    }
}

/// A message as segments yield it: a [`RawMessage`] whose bytes may be shared.
pub(crate) struct Msg {
    pub channel: usize,
    pub log_time_ns: i64,
    pub publish_time_ns: i64,
    pub sequence: u32,
    pub data: Payload,
}

impl Msg {
    fn as_ref(&self) -> MessageRef<'_> {
        MessageRef {
            channel: self.channel,
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            sequence: self.sequence,
            data: self.data.bytes(),
        }
    }

    fn into_raw(self) -> RawMessage {
        RawMessage {
            channel: self.channel,
            log_time_ns: self.log_time_ns,
            publish_time_ns: self.publish_time_ns,
            sequence: self.sequence,
            data: self.data.into_vec(),
        }
    }
}

impl From<RawMessage> for Msg {
    fn from(m: RawMessage) -> Self {
        Msg {
            channel: m.channel,
            log_time_ns: m.log_time_ns,
            publish_time_ns: m.publish_time_ns,
            sequence: m.sequence,
            data: Payload::Owned(m.data),
        }
    }
}

/// Which messages to read: topics and a half-open log-time range `[start_ns, end_ns)`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadFilter {
    /// Only these topics; empty means all.
    pub topics: Vec<String>,
    /// First log time included.
    pub start_ns: Option<i64>,
    /// First log time excluded.
    pub end_ns: Option<i64>,
}

impl ReadFilter {
    /// Everything.
    pub fn all() -> Self {
        Self::default()
    }

    /// Whether `log_time_ns` is inside the range.
    pub fn contains_time(&self, log_time_ns: i64) -> bool {
        self.start_ns.is_none_or(|s| log_time_ns >= s)
            && self.end_ns.is_none_or(|e| log_time_ns < e)
    }

    /// Whether `[first_ns, last_ns]` (inclusive) can hold a message inside the range.
    pub fn overlaps(&self, first_ns: i64, last_ns: i64) -> bool {
        self.start_ns.is_none_or(|s| last_ns >= s) && self.end_ns.is_none_or(|e| first_ns < e)
    }

    /// The channel indexes selected among `channels` (all when no topic is named).
    pub(crate) fn selected(&self, channels: &[Channel]) -> Vec<bool> {
        channels
            .iter()
            .map(|c| self.topics.is_empty() || self.topics.contains(&c.topic))
            .collect()
    }
}

/// Where a chunk is, the log-time range of its messages and the channels (file ids) it holds:
/// enough to skip chunks that a filter cannot select, without reading them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ChunkSpan {
    pub offset: u64,
    pub start_ns: i64,
    pub end_ns: i64,
    pub channels: std::collections::BTreeSet<u32>,
}

impl ChunkSpan {
    pub(crate) fn new(offset: u64, t: i64) -> Self {
        ChunkSpan {
            offset,
            start_ns: t,
            end_ns: t,
            channels: Default::default(),
        }
    }

    /// Notes a message of channel `id` at `t`.
    pub(crate) fn add(&mut self, id: u32, t: i64) {
        self.start_ns = self.start_ns.min(t);
        self.end_ns = self.end_ns.max(t);
        self.channels.insert(id);
    }

    /// Whether `filter` can select a message of this chunk; `selected(id)` tells whether the
    /// channel with file id `id` is read.
    pub(crate) fn wanted(&self, filter: &ReadFilter, selected: impl Fn(u32) -> bool) -> bool {
        filter.overlaps(self.start_ns, self.end_ns) && self.channels.iter().any(|&id| selected(id))
    }
}

/// What a loaded segment yields: messages in log-time order.
pub(crate) type SegmentIter<'a> = Box<dyn Iterator<Item = Result<Msg, IngestError>> + 'a>;

/// Loads a segment; recoverable damage goes into the warnings, strict failures are errors.
pub(crate) type SegmentLoader<'a> =
    Box<dyn FnOnce(&mut Warnings) -> Result<SegmentIter<'a>, IngestError> + 'a>;

/// A run of messages that can be loaded on its own.
pub(crate) struct Segment<'a> {
    /// No message of the segment is earlier than this.
    pub start_ns: i64,
    /// File order (byte offset, or file index): breaks ties in log time.
    pub order: u64,
    pub load: SegmentLoader<'a>,
}

struct Head {
    log_time_ns: i64,
    order: u64,
    seq: u64,
    slot: usize,
    message: Msg,
}

impl Head {
    fn key(&self) -> (i64, u64, u64) {
        (self.log_time_ns, self.order, self.seq)
    }
}

impl PartialEq for Head {
    fn eq(&self, other: &Self) -> bool {
        self.key() == other.key()
    }
}
impl Eq for Head {}
impl PartialOrd for Head {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Head {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key().cmp(&other.key())
    }
}

struct Active<'a> {
    iter: SegmentIter<'a>,
    order: u64,
    seq: u64,
}

/// The messages of a recording in log-time order (ties in file order), as an iterator.
///
/// The iterator hands out owned [`RawMessage`]s (one copy of each message's bytes);
/// [`Messages::next_ref`] is the same sequence as a lending iterator of [`MessageRef`]s that
/// borrow the bytes from the reader (no copy). Both may be mixed on one `Messages`.
///
/// Warnings for skipped damage gather in [`Messages::warnings`]; an error ends the iteration.
pub struct Messages<'a> {
    pending: VecDeque<Segment<'a>>,
    active: Vec<Option<Active<'a>>>,
    heap: BinaryHeap<Reverse<Head>>,
    warnings: Warnings,
    failed: bool,
    /// The message last lent by [`Messages::next_ref`].
    current: Option<Msg>,
}

impl<'a> Messages<'a> {
    pub(crate) fn new(mut segments: Vec<Segment<'a>>) -> Self {
        segments.sort_by_key(|s| (s.start_ns, s.order));
        Messages {
            pending: segments.into(),
            active: Vec::new(),
            heap: BinaryHeap::new(),
            warnings: Warnings::default(),
            failed: false,
            current: None,
        }
    }

    /// The next message, its bytes borrowed from the reader until the next call: a lending
    /// iterator over the same messages, in the same order, as [`Iterator::next`], without
    /// copying them. `while let Some(m) = messages.next_ref() { let m = m?; ... }`
    pub fn next_ref(&mut self) -> Option<Result<MessageRef<'_>, IngestError>> {
        self.current = None;
        if self.failed {
            return None;
        }
        match self.next_inner() {
            Ok(Some(m)) => Some(Ok(self.current.insert(m).as_ref())),
            Ok(None) => None,
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }

    /// Calls `f` with every message in order, borrowed as by [`Messages::next_ref`]; stops at
    /// the first error, of the read or of `f`.
    pub fn try_for_each_ref<E: From<IngestError>>(
        &mut self,
        mut f: impl FnMut(MessageRef<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        while let Some(m) = self.next_ref() {
            f(m?)?;
        }
        Ok(())
    }

    /// Damage skipped so far.
    pub fn warnings(&self) -> &Warnings {
        &self.warnings
    }

    /// Ends the read and hands back the warnings.
    pub fn into_warnings(self) -> Warnings {
        self.warnings
    }

    fn needs_next_segment(&self) -> bool {
        match (self.pending.front(), self.heap.peek()) {
            (None, _) => false,
            (Some(_), None) => true,
            (Some(seg), Some(Reverse(head))) => seg.start_ns <= head.log_time_ns,
        }
    }

    fn load_next_segment(&mut self) -> Result<(), IngestError> {
        let Some(segment) = self.pending.pop_front() else {
            return Ok(());
        };
        let iter = (segment.load)(&mut self.warnings)?;
        let slot = self.active.len();
        self.active.push(Some(Active {
            iter,
            order: segment.order,
            seq: 0,
        }));
        self.advance(slot)
    }

    /// Pulls the next message of the segment in `slot` into the heap.
    fn advance(&mut self, slot: usize) -> Result<(), IngestError> {
        let Some(active) = self.active[slot].as_mut() else {
            return Ok(());
        };
        match active.iter.next() {
            Some(Ok(message)) => {
                active.seq += 1;
                self.heap.push(Reverse(Head {
                    log_time_ns: message.log_time_ns,
                    order: active.order,
                    seq: active.seq,
                    slot,
                    message,
                }));
                Ok(())
            }
            Some(Err(e)) => Err(e),
            None => {
                self.active[slot] = None;
                Ok(())
            }
        }
    }

    fn next_inner(&mut self) -> Result<Option<Msg>, IngestError> {
        while self.needs_next_segment() {
            self.load_next_segment()?;
        }
        let Some(Reverse(head)) = self.heap.pop() else {
            return Ok(None);
        };
        self.advance(head.slot)?;
        Ok(Some(head.message))
    }
}

impl Iterator for Messages<'_> {
    type Item = Result<RawMessage, IngestError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        match self.next_inner() {
            Ok(Some(m)) => Some(Ok(m.into_raw())),
            Ok(None) => None,
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }
}

/// Converts an unsigned file time to the crate's `i64` nanoseconds (saturating).
pub(crate) fn time_ns(t: u64) -> i64 {
    i64::try_from(t).unwrap_or(i64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(channel: usize, t: i64) -> RawMessage {
        RawMessage {
            channel,
            log_time_ns: t,
            publish_time_ns: t,
            sequence: 0,
            data: vec![],
        }
    }

    fn segment(order: u64, times: Vec<i64>) -> Segment<'static> {
        let start = times.iter().copied().min().unwrap_or(0);
        Segment {
            start_ns: start,
            order,
            load: Box::new(move |_| {
                let v: Vec<_> = times
                    .into_iter()
                    .map(|t| Ok(msg(order as usize, t).into()))
                    .collect();
                Ok(Box::new(v.into_iter()) as SegmentIter<'static>)
            }),
        }
    }

    #[test]
    fn overlapping_segments_merge_in_time_then_file_order() {
        let m = Messages::new(vec![
            segment(2, vec![1, 3, 5]),
            segment(1, vec![1, 2, 5, 6]),
        ]);
        let got: Vec<(i64, usize)> = m
            .map(|r| r.unwrap())
            .map(|m| (m.log_time_ns, m.channel))
            .collect();
        assert_eq!(
            got,
            vec![(1, 1), (1, 2), (2, 1), (3, 2), (5, 1), (5, 2), (6, 1)]
        );
    }

    #[test]
    fn a_later_segment_is_loaded_only_when_needed() {
        use std::cell::Cell;
        use std::rc::Rc;
        let loaded = Rc::new(Cell::new(false));
        let flag = loaded.clone();
        let late = Segment {
            start_ns: 100,
            order: 9,
            load: Box::new(move |_| {
                flag.set(true);
                Ok(Box::new(std::iter::once(Ok(msg(9, 100).into()))) as SegmentIter<'static>)
            }),
        };
        let mut m = Messages::new(vec![segment(0, vec![1, 2]), late]);
        assert_eq!(m.next().unwrap().unwrap().log_time_ns, 1);
        assert!(
            !loaded.get(),
            "segment starting at 100 loaded before it was needed"
        );
        assert_eq!(m.next().unwrap().unwrap().log_time_ns, 2);
        assert_eq!(m.next().unwrap().unwrap().log_time_ns, 100);
        assert!(loaded.get());
        assert!(m.next().is_none());
    }

    #[test]
    fn a_chunk_is_wanted_only_for_its_channels_and_times() {
        let mut c = ChunkSpan::new(8, 100);
        c.add(3, 100);
        c.add(3, 200);
        let all = ReadFilter::all();
        assert!(c.wanted(&all, |id| id == 3));
        assert!(!c.wanted(&all, |id| id == 4));
        let late = ReadFilter {
            start_ns: Some(201),
            ..ReadFilter::all()
        };
        assert!(!c.wanted(&late, |_| true));
        let early = ReadFilter {
            end_ns: Some(100),
            ..ReadFilter::all()
        };
        assert!(!c.wanted(&early, |_| true));
    }

    #[test]
    fn filter_range_is_half_open() {
        let f = ReadFilter {
            topics: vec![],
            start_ns: Some(10),
            end_ns: Some(20),
        };
        assert!(f.contains_time(10) && f.contains_time(19));
        assert!(!f.contains_time(9) && !f.contains_time(20));
        assert!(f.overlaps(0, 10) && !f.overlaps(0, 9) && !f.overlaps(20, 30));
    }
}
