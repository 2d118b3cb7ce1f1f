//! MCAP files: a streaming record reader over a memory map, the open-time index (from the
//! summary section when it is complete, else from one linear scan), and the chunk segments that
//! [`super::recording::Messages`] merges into log-time order.
//!
//! Records are parsed with the `mcap` crate (`mcap::parse_record`, its record types, its
//! `SummaryReader`). The outer record framing (opcode, length) and the chunk handling are done
//! here rather than by the crate's `LinearReader`/`IndexedReader`, for three reasons: errors must
//! name the byte offset of the record, which the sans-io reader does not expose; a chunk whose
//! CRC does not match must be skipped *before* any of its records is handed out and the read
//! must go on with the next chunk, while the sans-io reader reports the mismatch after the
//! chunk's records and then repeats its error; and a file without a summary still has to be
//! read in log-time order, which the crate's indexed reader cannot do without chunk indexes.
//!
//! A file cut short inside a chunk keeps that chunk's whole records: its header is read, the
//! stored records that remain are stream-decompressed as far as they go (or, uncompressed, taken
//! as they are), and every record that ends inside what they yield is read; the warning names
//! the chunk's offset and what was kept. Such a chunk's CRC, which covers all of it, is not
//! checked. [`RecordStream::verifying`] (`inspect --strict`) makes any cut an error instead.
//!
//! Bounds: a record length is checked against the bytes that remain before anything is sliced
//! or allocated (a length that lies reads as a truncation); the lengths inside a record are
//! checked by [`super::mcap_guard`] before the crate parses it (the crate would reserve a
//! string's claimed length); decompression grows its buffer with the bytes actually produced
//! (see [`super::compression`]). Memory held while reading: the
//! chunks that overlap in time, the chunks decompressed ahead (the prefetch window of
//! [`super::prefetch`], pool threads + 1), and for an unchunked file an index of 16 bytes per
//! message. Messages handed out by `Messages::next_ref` borrow from those chunk buffers (or
//! from the map, for uncompressed chunks); the owned iterator copies each one out.

use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{Cursor, Read, Seek};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

use mcap::records::{ChunkHeader, Record, op};
use mcap::sans_io::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};

use super::compression::{DecompressError, decompress, decompress_prefix};
use super::error::{IngestError, Warning, Warnings};
use super::prefetch::{Prefetch, default_window};
use super::recording::{
    Attachment, Channel, ChannelTally, ChunkSpan, MetadataRecord, Msg, Payload, ReadFilter,
    ReadTally, Schema, Segment, SegmentIter, SharedBuf, map_file, time_ns,
};

/// The 8 bytes that open (and close) every MCAP file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// One record as the streaming reader sees it.
#[derive(Debug)]
pub struct StreamRecord<'r> {
    /// Byte offset of the record: in the file, or inside the decompressed chunk.
    pub offset: u64,
    /// File offset of the chunk the record came from, `None` outside chunks.
    pub chunk_offset: Option<u64>,
    pub record: Record<'r>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Start,
    Data,
    AfterFooter,
    Done,
}

struct OpenChunk<'a> {
    offset: u64,
    content: Cow<'a, [u8]>,
    pos: usize,
    /// Set when the end of the file cuts this chunk: its records end where the content ends.
    cut: Option<CutTally>,
}

/// What is known of a chunk the end of the file cuts, for the warning given once its whole
/// records have been read.
struct CutTally {
    reason: String,
    uncompressed_size: u64,
    messages: u64,
}

/// A chunk record that the end of the file cuts after its header: its compression, claimed
/// uncompressed size, and where in the file its records' bytes that remain lie.
struct CutChunk {
    compression: String,
    uncompressed_size: u64,
    data: std::ops::Range<usize>,
}

/// The chunk record at `pos` of `buf` when the end of the file cuts it after its header (the
/// fixed fields and the compression name); `None` when it is no chunk or its header is cut.
fn cut_chunk(buf: &[u8], pos: usize) -> Option<CutChunk> {
    if *buf.get(pos)? != op::CHUNK {
        return None;
    }
    let body_start = pos.checked_add(9)?;
    let body = buf.get(body_start..)?;
    let u64_at = |at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(
            body.get(at..at.checked_add(8)?)?.try_into().ok()?,
        ))
    };
    let uncompressed_size = u64_at(16)?;
    let name_len = u32::from_le_bytes(body.get(28..32)?.try_into().ok()?) as usize;
    let name_end = 32usize.checked_add(name_len)?;
    let compression = std::str::from_utf8(body.get(32..name_end)?)
        .ok()?
        .to_string();
    let records_length = u64_at(name_end)?;
    let data_start = body_start + name_end + 8;
    let remain = (buf.len() - data_start) as u64;
    (records_length > remain).then_some(CutChunk {
        compression,
        uncompressed_size,
        data: data_start..buf.len(),
    })
}

/// The bytes a cut chunk still yields: its compressed prefix decompressed as far as it goes
/// (see [`decompress_prefix`]); uncompressed records stay in `buf`, capped at the claimed size.
fn cut_chunk_content<'b>(buf: &'b [u8], cut: &CutChunk) -> Option<Cow<'b, [u8]>> {
    let data = &buf[cut.data.clone()];
    if cut.compression.is_empty() {
        let n = usize::try_from(cut.uncompressed_size)
            .unwrap_or(usize::MAX)
            .min(data.len());
        return Some(Cow::Borrowed(&data[..n]));
    }
    decompress_prefix(&cut.compression, data, cut.uncompressed_size)
        .ok()
        .map(Cow::Owned)
}

enum Located {
    Outer {
        offset: u64,
        op: u8,
        start: usize,
        end: usize,
    },
    Inner {
        offset: u64,
        chunk: u64,
        op: u8,
        start: usize,
        end: usize,
    },
}

/// Reads an MCAP file front to back, records of chunks in place of the chunk, as the
/// conformance suite's streaming reader does. Damage ends the stream with a warning
/// (truncation, after the whole records of a chunk it cuts) or skips the chunk with a warning (CRC mismatch, unknown compression, records
/// overrunning the chunk); with `strict`, the chunk damage is an error instead.
pub struct RecordStream<'a> {
    path: &'a Path,
    buf: &'a [u8],
    pos: usize,
    strict: bool,
    /// A file that ends early is an error, not a warning ([`RecordStream::verifying`]).
    whole_file: bool,
    state: State,
    chunk: Option<OpenChunk<'a>>,
    warnings: Warnings,
    compressions: BTreeSet<String>,
    chunks: u64,
}

/// The range of the next record inside `content` from `pos`: `(opcode, body start, body end)`.
fn next_range(content: &[u8], pos: usize) -> Result<Option<(u8, usize, usize)>, String> {
    let avail = content.len().saturating_sub(pos);
    if avail == 0 {
        return Ok(None);
    }
    if avail < 9 {
        return Err(format!("record header cut off ({avail} bytes remain)"));
    }
    let op = content[pos];
    let mut len_bytes = [0u8; 8];
    len_bytes.copy_from_slice(&content[pos + 1..pos + 9]);
    let len = u64::from_le_bytes(len_bytes);
    let remain = (avail - 9) as u64;
    if len > remain {
        return Err(format!(
            "record (opcode {op:#04x}) claims {len} bytes, {remain} remain"
        ));
    }
    let start = pos + 9;
    Ok(Some((op, start, start + len as usize)))
}

/// `mcap::parse_record` with the crate's unchecked cases guarded; errors name the offset.
pub(crate) fn parse_at<'r>(
    path: &Path,
    offset: u64,
    op: u8,
    body: &'r [u8],
) -> Result<Record<'r>, IngestError> {
    super::mcap_guard::check_lengths(op, body).map_err(|reason| {
        IngestError::corrupt(
            path,
            offset,
            format!("bad record (opcode {op:#04x}): {reason}"),
        )
    })?;
    mcap::parse_record(op, body).map_err(|e| {
        IngestError::corrupt(path, offset, format!("bad record (opcode {op:#04x}): {e}"))
    })
}

/// The records of a chunk as bytes: decompressed and CRC-checked.
pub(crate) fn chunk_content<'d>(
    path: &Path,
    offset: u64,
    header: &ChunkHeader,
    data: Cow<'d, [u8]>,
) -> Result<Cow<'d, [u8]>, IngestError> {
    let content = if header.compression.is_empty() {
        data
    } else {
        match decompress(&header.compression, &data, header.uncompressed_size) {
            Ok(v) => Cow::Owned(v),
            Err(DecompressError::Unknown(c)) => {
                return Err(IngestError::UnknownCompression {
                    path: path.to_path_buf(),
                    offset,
                    compression: c,
                });
            }
            Err(DecompressError::Failed(reason)) => {
                return Err(IngestError::corrupt(
                    path,
                    offset,
                    format!(
                        "chunk: {} decompression failed: {reason}",
                        header.compression
                    ),
                ));
            }
        }
    };
    if header.uncompressed_crc != 0 {
        let computed = crc32fast::hash(&content);
        if computed != header.uncompressed_crc {
            return Err(IngestError::BadChunkCrc {
                path: path.to_path_buf(),
                offset,
                saved: header.uncompressed_crc,
                computed,
            });
        }
    }
    Ok(content)
}

impl<'a> RecordStream<'a> {
    /// A stream over the whole file in `buf` (magic included).
    pub fn new(path: &'a Path, buf: &'a [u8], strict: bool) -> Self {
        RecordStream {
            path,
            buf,
            pos: 0,
            strict,
            whole_file: false,
            state: State::Start,
            chunk: None,
            warnings: Warnings::default(),
            compressions: BTreeSet::new(),
            chunks: 0,
        }
    }

    /// This stream, checking that the file is whole: a file that ends early (cut chunk,
    /// missing footer) is an [`IngestError::Truncated`] instead of a warning.
    pub fn verifying(mut self) -> Self {
        self.whole_file = true;
        self
    }

    /// Chunk records met so far (cut and skipped ones included).
    pub fn chunk_count(&self) -> u64 {
        self.chunks
    }

    /// Damage skipped so far.
    pub fn warnings(&self) -> &Warnings {
        &self.warnings
    }

    pub fn into_warnings(self) -> Warnings {
        self.warnings
    }

    /// Chunk compressions met so far (`""` for uncompressed chunks).
    pub fn compressions(&self) -> &BTreeSet<String> {
        &self.compressions
    }

    fn stop_truncated(
        &mut self,
        offset: u64,
        reason: String,
    ) -> Result<Option<Located>, IngestError> {
        self.state = State::Done;
        let e = IngestError::truncated(self.path, offset, reason);
        if self.whole_file {
            return Err(e);
        }
        self.warnings
            .push(Warning::from_error(&e, "the rest of the file is not read"));
        Ok(None)
    }

    /// Opens the chunk at `self.pos` that the end of the file cuts, so that its whole records
    /// are read; `false` when there is none (or nothing of it can be read).
    fn open_cut_chunk(&mut self, reason: &str) -> bool {
        if self.whole_file {
            return false;
        }
        let Some(cut) = cut_chunk(self.buf, self.pos) else {
            return false;
        };
        self.chunks += 1;
        self.compressions.insert(cut.compression.clone());
        let buf: &'a [u8] = self.buf;
        let Some(content) = cut_chunk_content(buf, &cut) else {
            return false;
        };
        self.chunk = Some(OpenChunk {
            offset: self.pos as u64,
            content,
            pos: 0,
            cut: Some(CutTally {
                reason: reason.to_string(),
                uncompressed_size: cut.uncompressed_size,
                messages: 0,
            }),
        });
        self.pos = self.buf.len();
        true
    }

    /// The warning for the cut chunk whose records were all read; the stream ends.
    fn close_cut_chunk(&mut self, offset: u64, kept: usize, tally: CutTally) {
        self.state = State::Done;
        let e = IngestError::truncated(self.path, offset, tally.reason);
        self.warnings.push(Warning::cut_chunk(
            &e,
            tally.messages,
            kept,
            tally.uncompressed_size,
        ));
    }

    fn outer(&mut self) -> Result<Option<Located>, IngestError> {
        if self.pos == self.buf.len() {
            let pos = self.pos as u64;
            return self.stop_truncated(pos, "file ends without footer and end magic".into());
        }
        match next_range(self.buf, self.pos) {
            Ok(Some((op, start, end))) => {
                let offset = self.pos as u64;
                self.pos = end;
                Ok(Some(Located::Outer {
                    offset,
                    op,
                    start,
                    end,
                }))
            }
            Ok(None) => Ok(None),
            Err(reason) => {
                if self.open_cut_chunk(&reason) {
                    return Ok(None);
                }
                let pos = self.pos as u64;
                self.stop_truncated(pos, reason)
            }
        }
    }

    fn open_chunk(&mut self, offset: u64, start: usize, end: usize) -> Result<(), IngestError> {
        let buf: &'a [u8] = self.buf;
        let (header, data) = match parse_at(self.path, offset, op::CHUNK, &buf[start..end]) {
            Ok(Record::Chunk { header, data }) => (header, data),
            Ok(_) => return Ok(()),
            Err(e) => return self.warnings.skip_or_fail(self.strict, e, "chunk skipped"),
        };
        self.compressions.insert(header.compression.clone());
        match chunk_content(self.path, offset, &header, data) {
            Ok(content) => {
                self.chunk = Some(OpenChunk {
                    offset,
                    content,
                    pos: 0,
                    cut: None,
                });
                Ok(())
            }
            Err(e) => self.warnings.skip_or_fail(self.strict, e, "chunk skipped"),
        }
    }

    fn inner(&mut self) -> Result<Option<Located>, IngestError> {
        let Some(chunk) = self.chunk.as_mut() else {
            return Ok(None);
        };
        let next = next_range(&chunk.content, chunk.pos);
        if !matches!(next, Ok(Some(_)))
            && let Some(tally) = chunk.cut.take()
        {
            // A cut chunk ends where its last whole record ends.
            let (offset, kept) = (chunk.offset, chunk.pos);
            self.chunk = None;
            self.close_cut_chunk(offset, kept, tally);
            return Ok(None);
        }
        match next {
            Ok(Some((op, start, end))) => {
                let offset = chunk.pos as u64;
                chunk.pos = end;
                if let Some(tally) = chunk.cut.as_mut()
                    && op == op::MESSAGE
                {
                    tally.messages += 1;
                }
                Ok(Some(Located::Inner {
                    offset,
                    chunk: chunk.offset,
                    op,
                    start,
                    end,
                }))
            }
            Ok(None) => {
                self.chunk = None;
                Ok(None)
            }
            Err(reason) => {
                let e = IngestError::corrupt(
                    self.path,
                    chunk.offset,
                    format!("inside chunk at byte {}: {reason}", chunk.pos),
                );
                self.chunk = None;
                self.warnings
                    .skip_or_fail(self.strict, e, "rest of the chunk skipped")?;
                Ok(None)
            }
        }
    }

    fn step(&mut self) -> Result<Option<Located>, IngestError> {
        loop {
            match self.state {
                State::Done => return Ok(None),
                State::Start => {
                    if self.buf.len() < MAGIC.len() || &self.buf[..MAGIC.len()] != MAGIC {
                        self.state = State::Done;
                        return Err(IngestError::corrupt(
                            self.path,
                            0,
                            "not an MCAP file: bad magic",
                        ));
                    }
                    self.pos = MAGIC.len();
                    self.state = State::Data;
                }
                State::AfterFooter => {
                    self.state = State::Done;
                    if &self.buf[self.pos..] != MAGIC {
                        let pos = self.pos as u64;
                        return self.stop_truncated(
                            pos,
                            "footer not followed by exactly the end magic".into(),
                        );
                    }
                    return Ok(None);
                }
                State::Data => {
                    if self.chunk.is_some() {
                        if let Some(l) = self.inner()? {
                            return Ok(Some(l));
                        }
                        continue;
                    }
                    let Some(l) = self.outer()? else {
                        if self.chunk.is_some() {
                            continue; // a chunk cut by the end of the file
                        }
                        return Ok(None);
                    };
                    match l {
                        Located::Outer {
                            offset,
                            op: op::CHUNK,
                            start,
                            end,
                        } => {
                            self.chunks += 1;
                            self.open_chunk(offset, start, end)?
                        }
                        Located::Outer { op: op::FOOTER, .. } => {
                            self.state = State::AfterFooter;
                            return Ok(Some(l));
                        }
                        _ => return Ok(Some(l)),
                    }
                }
            }
        }
    }

    fn parse(&self, l: Located) -> Result<StreamRecord<'_>, IngestError> {
        match l {
            Located::Outer {
                offset,
                op,
                start,
                end,
            } => Ok(StreamRecord {
                offset,
                chunk_offset: None,
                record: parse_at(self.path, offset, op, &self.buf[start..end])?,
            }),
            Located::Inner {
                offset,
                chunk,
                op,
                start,
                end,
            } => {
                let Some(open) = self.chunk.as_ref() else {
                    return Err(IngestError::corrupt(self.path, chunk, "chunk vanished"));
                };
                let record = parse_at(self.path, chunk, op, &open.content[start..end])?;
                Ok(StreamRecord {
                    offset,
                    chunk_offset: Some(chunk),
                    record,
                })
            }
        }
    }

    /// The next record, borrowing from the stream (no copy of decompressed data).
    pub fn next_record(&mut self) -> Option<Result<StreamRecord<'_>, IngestError>> {
        match self.step() {
            Ok(Some(l)) => Some(self.parse(l)),
            Ok(None) => None,
            Err(e) => {
                self.state = State::Done;
                Some(Err(e))
            }
        }
    }
}

impl<'a> Iterator for RecordStream<'a> {
    type Item = Result<StreamRecord<'a>, IngestError>;

    /// Like [`RecordStream::next_record`], with records from compressed chunks copied out.
    fn next(&mut self) -> Option<Self::Item> {
        let item = self.next_record()?;
        Some(item.map(|r| StreamRecord {
            offset: r.offset,
            chunk_offset: r.chunk_offset,
            record: r.record.into_owned(),
        }))
    }
}

/// A message outside any chunk.
#[derive(Debug, Clone, Copy)]
struct LooseMessage {
    log_time_ns: i64,
    offset: u64,
}

/// What an MCAP file holds, gathered at open.
#[derive(Debug, Default)]
pub(crate) struct McapContents {
    pub channels: Vec<Channel>,
    pub attachments: Vec<Attachment>,
    pub metadata: Vec<MetadataRecord>,
    pub compressions: BTreeSet<String>,
    pub chunk_count: u64,
    pub indexed: bool,
    pub library: String,
    pub profile: String,
    pub warnings: Warnings,
}

/// An open MCAP file: the map, the chunks and the channel ids.
pub(crate) struct McapSource {
    path: PathBuf,
    /// Shared with the decompression jobs on the rayon pool and with the messages lent out.
    map: Arc<memmap2::Mmap>,
    strict: bool,
    chunks: Vec<ChunkSpan>,
    loose: Vec<LooseMessage>,
    /// MCAP channel id → index in the recording's channel list.
    pub channel_index: BTreeMap<u16, usize>,
    pub summary: Option<mcap::Summary>,
}

fn channel_from(index: usize, c: &mcap::records::Channel, schema: Option<&Schema>) -> Channel {
    Channel {
        index,
        source_id: u32::from(c.id),
        topic: c.topic.clone(),
        message_type: schema.map(|s| s.name.clone()).unwrap_or_default(),
        message_encoding: c.message_encoding.clone(),
        schema: schema.cloned(),
        metadata: c.metadata.clone(),
        message_count: 0,
        first_log_time_ns: None,
        last_log_time_ns: None,
    }
}

fn schema_from(header: &mcap::records::SchemaHeader, data: &[u8]) -> Schema {
    Schema {
        id: header.id,
        name: header.name.clone(),
        encoding: header.encoding.clone(),
        data: data.to_vec(),
    }
}

/// Channel and schema records gathered by id, in any order, then resolved.
#[derive(Default)]
struct Defs {
    schemas: BTreeMap<u16, Schema>,
    channels: BTreeMap<u16, mcap::records::Channel>,
    stats: BTreeMap<u16, ChannelTally>,
}

impl Defs {
    fn count(&mut self, channel_id: u16, t: i64) {
        ChannelTally::add(&mut self.stats, channel_id, t);
    }

    fn resolve(self, path: &Path, warnings: &mut Warnings) -> (Vec<Channel>, BTreeMap<u16, usize>) {
        let mut out = Vec::new();
        let mut index = BTreeMap::new();
        for (id, c) in &self.channels {
            let schema = self.schemas.get(&c.schema_id);
            if c.schema_id != 0 && schema.is_none() {
                warnings.push(super::error::Warning {
                    message: format!(
                        "{}: channel {id} ({}) names schema {} that is not in the file",
                        path.display(),
                        c.topic,
                        c.schema_id
                    ),
                });
            }
            let mut ch = channel_from(out.len(), c, schema);
            if let Some(tally) = self.stats.get(id) {
                tally.apply_to(&mut ch);
            }
            index.insert(*id, out.len());
            out.push(ch);
        }
        for id in self
            .stats
            .keys()
            .filter(|id| !self.channels.contains_key(id))
        {
            warnings.push(super::error::Warning {
                message: format!(
                    "{}: messages on channel {id}, which is never defined; they are skipped",
                    path.display()
                ),
            });
        }
        (out, index)
    }
}

/// Whether every record of the summary section passes [`super::mcap_guard`], so the
/// crate's summary reader never sees a lying string length.
fn summary_lengths_ok(buf: &[u8]) -> bool {
    const FOOTER_RECORD: usize = 1 + 8 + 20;
    let Some(footer_at) = buf.len().checked_sub(MAGIC.len() + FOOTER_RECORD) else {
        return false;
    };
    if buf[footer_at] != op::FOOTER {
        return false;
    }
    let mut start = [0u8; 8];
    start.copy_from_slice(&buf[footer_at + 9..footer_at + 17]);
    let Ok(mut pos) = usize::try_from(u64::from_le_bytes(start)) else {
        return false;
    };
    if pos == 0 {
        return true;
    }
    while pos < footer_at {
        match next_range(&buf[..footer_at], pos) {
            Ok(Some((opcode, body_start, end))) => {
                if super::mcap_guard::check_lengths(opcode, &buf[body_start..end]).is_err() {
                    return false;
                }
                pos = end;
            }
            _ => return false,
        }
    }
    pos == footer_at
}

fn read_summary(buf: &[u8]) -> Result<Option<mcap::Summary>, mcap::McapError> {
    if buf.len() < 2 * MAGIC.len() || &buf[buf.len() - MAGIC.len()..] != MAGIC {
        return Ok(None);
    }
    if !summary_lengths_ok(buf) {
        return Ok(None);
    }
    let options = SummaryReaderOptions::default()
        .with_file_size(buf.len() as u64)
        .with_record_length_limit(buf.len());
    let mut reader = SummaryReader::new_with_options(options);
    let mut cursor = Cursor::new(buf);
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::SeekRequest(pos) => {
                let at = cursor.seek(pos)?;
                reader.notify_seeked(at);
            }
            SummaryReadEvent::ReadRequest(n) => {
                let read = cursor.read(reader.insert(n))?;
                reader.notify_read(read);
            }
        }
    }
    Ok(reader.finish())
}

/// The record at `offset` with opcode `want`, bounds-checked.
fn record_at<'b>(
    path: &Path,
    buf: &'b [u8],
    offset: u64,
    want: u8,
) -> Result<Record<'b>, IngestError> {
    let pos = usize::try_from(offset).unwrap_or(usize::MAX);
    if pos >= buf.len() {
        return Err(IngestError::corrupt(
            path,
            offset,
            "index points past the end of the file",
        ));
    }
    match next_range(buf, pos) {
        Ok(Some((op, start, end))) if op == want => parse_at(path, offset, op, &buf[start..end]),
        Ok(Some((op, _, _))) => Err(IngestError::corrupt(
            path,
            offset,
            format!("index expects opcode {want:#04x}, found {op:#04x}"),
        )),
        Ok(None) => Err(IngestError::corrupt(
            path,
            offset,
            "index points past the end of the file",
        )),
        Err(reason) => Err(IngestError::corrupt(path, offset, reason)),
    }
}

/// Offsets of the outer records of the data section, found by jumping over record lengths
/// (nothing is decompressed): what the summary's indexes must account for.
#[derive(Default)]
struct Census {
    loose_messages: u64,
    chunks: BTreeSet<u64>,
    attachments: Vec<u64>,
    metadata: Vec<u64>,
}

fn census(buf: &[u8]) -> Result<Census, String> {
    let mut c = Census::default();
    let mut pos = MAGIC.len();
    while let Some((op, _, end)) = next_range(buf, pos)? {
        match op {
            op::MESSAGE => c.loose_messages += 1,
            op::CHUNK => {
                c.chunks.insert(pos as u64);
            }
            op::ATTACHMENT => c.attachments.push(pos as u64),
            op::METADATA => c.metadata.push(pos as u64),
            op::DATA_END | op::FOOTER => return Ok(c),
            _ => {}
        }
        pos = end;
    }
    Err("data section without data end record".into())
}

/// Builds the contents from the summary when its indexes account for every message, chunk,
/// attachment and metadata record; `Err` means "not usable, scan instead".
fn from_summary(path: &Path, buf: &[u8], summary: &mcap::Summary) -> Result<Opened, String> {
    let census = census(buf)?;
    let indexed: BTreeSet<u64> = summary
        .chunk_indexes
        .iter()
        .map(|ci| ci.chunk_start_offset)
        .collect();
    if census.loose_messages != 0 || indexed != census.chunks {
        return Err("chunk indexes do not cover every message".into());
    }
    let mut defs = Defs::default();
    for (id, s) in &summary.schemas {
        defs.schemas.insert(
            *id,
            Schema {
                id: *id,
                name: s.name.clone(),
                encoding: s.encoding.clone(),
                data: s.data.to_vec(),
            },
        );
    }
    for (id, c) in &summary.channels {
        let ch = mcap::records::Channel {
            id: *id,
            schema_id: c.schema.as_ref().map_or(0, |s| s.id),
            topic: c.topic.clone(),
            message_encoding: c.message_encoding.clone(),
            metadata: c.metadata.clone(),
        };
        defs.channels.insert(*id, ch);
    }
    let mut total = 0u64;
    let mut chunks = Vec::new();
    let mut contents = McapContents::default();
    for ci in &summary.chunk_indexes {
        if ci.message_index_offsets.is_empty() && ci.message_index_length != 0 {
            return Err("chunk index without message index offsets".into());
        }
        if ci.message_index_offsets.is_empty() && ci.uncompressed_size != 0 {
            return Err("chunk without message indexes".into());
        }
        for (&channel_id, &offset) in &ci.message_index_offsets {
            if !defs.channels.contains_key(&channel_id) {
                return Err(format!("channel {channel_id} not in summary"));
            }
            let Record::MessageIndex(mi) =
                record_at(path, buf, offset, op::MESSAGE_INDEX).map_err(|e| e.to_string())?
            else {
                return Err("bad message index".into());
            };
            for entry in &mi.records {
                defs.count(channel_id, time_ns(entry.log_time));
                total += 1;
            }
        }
        contents.compressions.insert(ci.compression.clone());
        chunks.push(ChunkSpan {
            offset: ci.chunk_start_offset,
            start_ns: time_ns(ci.message_start_time),
            end_ns: time_ns(ci.message_end_time),
            channels: ci
                .message_index_offsets
                .keys()
                .map(|&id| u32::from(id))
                .collect(),
        });
    }
    if let Some(stats) = &summary.stats
        && total != stats.message_count
    {
        {
            return Err(format!(
                "message indexes list {total} messages, statistics {}",
                stats.message_count
            ));
        }
    }
    for &offset in &census.attachments {
        if let Record::Attachment { header, data, .. } =
            record_at(path, buf, offset, op::ATTACHMENT).map_err(|e| e.to_string())?
        {
            contents.attachments.push(attachment(&header, &data));
        }
    }
    for &offset in &census.metadata {
        if let Record::Metadata(m) =
            record_at(path, buf, offset, op::METADATA).map_err(|e| e.to_string())?
        {
            contents.metadata.push(MetadataRecord {
                name: m.name,
                entries: m.metadata,
            });
        }
    }
    if let Ok(Record::Header(h)) = record_at(path, buf, MAGIC.len() as u64, op::HEADER) {
        contents.library = h.library;
        contents.profile = h.profile;
    }
    contents.chunk_count = chunks.len() as u64;
    contents.indexed = true;
    let (channels, channel_index) = defs.resolve(path, &mut contents.warnings);
    contents.channels = channels;
    Ok(Opened {
        contents,
        chunks,
        loose: Vec::new(),
        channel_index,
    })
}

fn attachment(header: &mcap::records::AttachmentHeader, data: &[u8]) -> Attachment {
    Attachment {
        name: header.name.clone(),
        media_type: header.media_type.clone(),
        log_time_ns: time_ns(header.log_time),
        create_time_ns: time_ns(header.create_time),
        data: data.to_vec(),
    }
}

/// What opening learns: the contents, the chunks to load and the channel ids.
struct Opened {
    contents: McapContents,
    chunks: Vec<ChunkSpan>,
    loose: Vec<LooseMessage>,
    channel_index: BTreeMap<u16, usize>,
}

/// The scan state: what one pass over every record learns.
#[derive(Default)]
struct Scan {
    defs: Defs,
    contents: McapContents,
    chunks: BTreeMap<u64, ChunkSpan>,
    loose: Vec<LooseMessage>,
}

impl Scan {
    fn take(&mut self, r: StreamRecord<'_>) {
        match r.record {
            Record::Header(h) => {
                self.contents.library = h.library;
                self.contents.profile = h.profile;
            }
            Record::Schema { header, data } if header.id != 0 => {
                self.defs
                    .schemas
                    .entry(header.id)
                    .or_insert_with(|| schema_from(&header, &data));
            }
            Record::Channel(c) => {
                self.defs.channels.entry(c.id).or_insert(c);
            }
            Record::Message { header, .. } => {
                let t = time_ns(header.log_time);
                self.defs.count(header.channel_id, t);
                match r.chunk_offset {
                    Some(chunk) => self
                        .chunks
                        .entry(chunk)
                        .or_insert_with(|| ChunkSpan::new(chunk, t))
                        .add(u32::from(header.channel_id), t),
                    None => self.loose.push(LooseMessage {
                        log_time_ns: t,
                        offset: r.offset,
                    }),
                }
            }
            Record::Attachment { header, data, .. } => {
                self.contents.attachments.push(attachment(&header, &data))
            }
            Record::Metadata(m) => self.contents.metadata.push(MetadataRecord {
                name: m.name,
                entries: m.metadata,
            }),
            _ => {}
        }
    }
}

fn scan(path: &Path, buf: &[u8], strict: bool) -> Result<Opened, IngestError> {
    let mut stream = RecordStream::new(path, buf, strict);
    let mut scan = Scan::default();
    let mut record_errors = Warnings::default();
    while let Some(item) = stream.next_record() {
        match item {
            Ok(r) => scan.take(r),
            Err(e) if scan_fatal(&e) => return Err(e),
            Err(e) => record_errors.skip_or_fail(strict, e, "record skipped")?,
        }
    }
    let mut contents = scan.contents;
    contents.compressions = stream.compressions().clone();
    contents.warnings.extend(stream.into_warnings());
    contents.warnings.extend(record_errors);
    let (channels, index) = scan.defs.resolve(path, &mut contents.warnings);
    contents.channels = channels;
    contents.chunk_count = scan.chunks.len() as u64;
    let chunks = scan.chunks.into_values().collect();
    let mut loose = scan.loose;
    loose.sort_by_key(|m| (m.log_time_ns, m.offset));
    Ok(Opened {
        contents,
        chunks,
        loose,
        channel_index: index,
    })
}

/// Only bad magic ends a scan before it started; other record errors are skipped.
fn scan_fatal(e: &IngestError) -> bool {
    matches!(e, IngestError::Corrupt { offset: 0, .. })
}

impl McapSource {
    /// Reads every record of the file, as `mcap doctor` does: each chunk decompressed and
    /// CRC-checked, each record parsed, the messages counted per channel. Any damage, a file
    /// that ends early included, is the error.
    pub(crate) fn read_all(&self) -> Result<ReadTally, IngestError> {
        let mut stream = RecordStream::new(&self.path, &self.map, true).verifying();
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        while let Some(item) = stream.next_record() {
            if let Record::Message { header, .. } = item?.record {
                *counts.entry(header.channel_id).or_default() += 1;
            }
        }
        let mut tally = ReadTally {
            chunks: stream.chunk_count(),
            ..ReadTally::default()
        };
        for (id, n) in counts {
            if let Some(&channel) = self.channel_index.get(&id) {
                *tally.messages.entry(channel).or_default() += n;
            }
        }
        Ok(tally)
    }

    /// Maps `path` and learns its channels, from the summary when it is complete, else by one
    /// linear scan (which also covers files without summary and truncated files).
    pub(crate) fn open(
        path: &Path,
        strict: bool,
    ) -> Result<(McapSource, McapContents), IngestError> {
        let map = map_file(path)?;
        let buf: &[u8] = &map;
        if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
            return Err(IngestError::corrupt(path, 0, "not an MCAP file: bad magic"));
        }
        let mut early = Warnings::default();
        let summary = match read_summary(buf) {
            Ok(s) => s,
            // A summary with channels but not their schemas is valid MCAP the crate's summary
            // reader refuses: the scan reads it without complaint.
            Err(mcap::McapError::UnknownSchema(..)) => None,
            Err(e) => {
                early.push(super::error::Warning {
                    message: format!(
                        "{}: summary section unreadable ({e}); the file is read linearly",
                        path.display()
                    ),
                });
                None
            }
        };
        let indexed = summary
            .as_ref()
            .and_then(|s| from_summary(path, buf, s).ok());
        let Opened {
            mut contents,
            chunks,
            loose,
            channel_index,
        } = match indexed {
            Some(opened) => opened,
            None => scan(path, buf, strict)?,
        };
        early.extend(std::mem::take(&mut contents.warnings));
        contents.warnings = early;
        let source = McapSource {
            path: path.to_path_buf(),
            map: Arc::new(map),
            strict,
            chunks,
            loose,
            channel_index,
            summary,
        };
        Ok((source, contents))
    }

    /// The segments to merge for `filter`; `selected[i]` says whether channel `i` is read.
    ///
    /// The chunks are decompressed and CRC-checked ahead on the rayon pool, in the order the
    /// merge loads them (by start time, then offset), a bounded window at a time
    /// ([`super::prefetch`]); their messages are still handed out in log-time order, with the
    /// same warnings and errors, at the same points, as a one-thread read.
    pub(crate) fn segments<'a>(
        &'a self,
        selected: &Rc<[bool]>,
        filter: &ReadFilter,
    ) -> Vec<Segment<'a>> {
        let mut out: Vec<Segment<'a>> = Vec::new();
        let is_selected = |id: u32| {
            u16::try_from(id)
                .ok()
                .and_then(|id| self.channel_index.get(&id))
                .is_some_and(|&i| selected.get(i).copied().unwrap_or(false))
        };
        let mut wanted: Vec<&ChunkSpan> = self
            .chunks
            .iter()
            .filter(|c| c.wanted(filter, is_selected))
            .collect();
        wanted.sort_by_key(|c| (c.start_ns, c.offset));
        let plan = wanted.iter().map(|c| c.offset).collect();
        let (path, map) = (self.path.clone(), Arc::clone(&self.map));
        let prefetch = Rc::new(Prefetch::new(
            move |offset| prepare_chunk(&path, &map, offset),
            plan,
            default_window(),
        ));
        for chunk in wanted {
            let offset = chunk.offset;
            let filter = filter.clone();
            let selected = Rc::clone(selected);
            let prefetch = Rc::clone(&prefetch);
            out.push(Segment {
                start_ns: chunk.start_ns,
                order: offset,
                load: Box::new(move |w| {
                    let prepared = prefetch.take(offset);
                    self.load_chunk(offset, prepared, &selected, &filter, w)
                }),
            });
        }
        if let Some(first) = self.loose.first() {
            let filter = filter.clone();
            let selected = Rc::clone(selected);
            out.push(Segment {
                start_ns: first.log_time_ns,
                order: first.offset,
                load: Box::new(move |_| Ok(self.loose_iter(selected, filter))),
            });
        }
        out
    }

    fn message(
        &self,
        header: &mcap::records::MessageHeader,
        data: Payload,
        selected: &[bool],
        filter: &ReadFilter,
    ) -> Option<Msg> {
        let channel = *self.channel_index.get(&header.channel_id)?;
        let t = time_ns(header.log_time);
        if !selected.get(channel).copied().unwrap_or(false) || !filter.contains_time(t) {
            return None;
        }
        Some(Msg {
            channel,
            log_time_ns: t,
            publish_time_ns: time_ns(header.publish_time),
            sequence: header.sequence,
            data,
        })
    }

    /// The messages of the chunk at `offset`, from what [`prepare_chunk`] made of it.
    fn load_chunk<'a>(
        &'a self,
        offset: u64,
        prepared: Result<Option<ChunkBytes>, IngestError>,
        selected: &[bool],
        filter: &ReadFilter,
        warnings: &mut Warnings,
    ) -> Result<SegmentIter<'a>, IngestError> {
        let path = self.path.as_path();
        let empty = || Ok(Box::new(std::iter::empty()) as SegmentIter<'a>);
        let chunk = match prepared {
            Ok(Some(c)) => c,
            Ok(None) => return empty(),
            Err(e) => {
                warnings.skip_or_fail(self.strict, e, "chunk skipped")?;
                return empty();
            }
        };
        let content = chunk.bytes();
        let mut messages = Vec::new();
        let mut pos = 0;
        loop {
            match next_range(content, pos) {
                Ok(Some((op, start, end))) => {
                    pos = end;
                    if op != op::MESSAGE {
                        continue;
                    }
                    match parse_at(path, offset, op, &content[start..end]) {
                        Ok(Record::Message { header, data }) => {
                            let payload = chunk.payload(content, data);
                            messages.extend(self.message(&header, payload, selected, filter))
                        }
                        Ok(_) => {}
                        Err(e) => warnings.skip_or_fail(self.strict, e, "message skipped")?,
                    }
                }
                Ok(None) => break,
                // The record the end of the file cuts; the open-time scan warned about it.
                Err(_) if chunk.cut => break,
                Err(reason) => {
                    let e = IngestError::corrupt(
                        path,
                        offset,
                        format!("inside chunk at byte {pos}: {reason}"),
                    );
                    warnings.skip_or_fail(self.strict, e, "rest of the chunk skipped")?;
                    break;
                }
            }
        }
        messages.sort_by_key(|m| m.log_time_ns);
        Ok(Box::new(messages.into_iter().map(Ok)))
    }

    fn loose_iter<'a>(&'a self, selected: Rc<[bool]>, filter: ReadFilter) -> SegmentIter<'a> {
        let path = self.path.as_path();
        Box::new(
            self.loose
                .iter()
                .filter(move |m| filter.contains_time(m.log_time_ns))
                .filter_map(
                    move |m| match record_at(path, &self.map, m.offset, op::MESSAGE) {
                        Ok(Record::Message { header, data }) => {
                            let whole = ChunkBytes::whole_map(&self.map);
                            let payload = whole.payload(whole.bytes(), data);
                            self.message(&header, payload, &selected, &ReadFilter::all())
                                .map(Ok)
                        }
                        Ok(_) => None,
                        Err(e) => Some(Err(e)),
                    },
                ),
        )
    }
}

/// The records of a chunk, decompressed and CRC-checked: a range of a buffer that the chunk's
/// messages share (the decompressed chunk, or the file map for an uncompressed chunk).
pub(crate) struct ChunkBytes {
    buf: SharedBuf,
    start: usize,
    end: usize,
    /// The end of the file cuts the chunk: the bytes end inside a record, which is not read.
    cut: bool,
}

impl ChunkBytes {
    fn whole_map(map: &Arc<memmap2::Mmap>) -> Self {
        ChunkBytes {
            start: 0,
            end: map.len(),
            buf: Arc::clone(map) as SharedBuf,
            cut: false,
        }
    }

    fn bytes(&self) -> &[u8] {
        &(*self.buf).as_ref()[self.start..self.end]
    }

    /// The payload for `data`, a slice that parsing `content` (= [`ChunkBytes::bytes`]) gave:
    /// a range of the shared buffer, no copy.
    fn payload(&self, content: &[u8], data: Cow<'_, [u8]>) -> Payload {
        match data {
            Cow::Borrowed(d) => {
                let at = (d.as_ptr() as usize).wrapping_sub(content.as_ptr() as usize);
                match at.checked_add(d.len()) {
                    Some(end) if end <= content.len() => Payload::Shared {
                        buf: Arc::clone(&self.buf),
                        start: self.start + at,
                        end: self.start + end,
                    },
                    _ => Payload::Owned(d.to_vec()),
                }
            }
            Cow::Owned(v) => Payload::Owned(v),
        }
    }
}

/// Reads the chunk record at `offset` of `map`, decompresses and CRC-checks its records: the
/// work a decompression job does on the rayon pool. `Ok(None)`: the record there is no chunk.
fn prepare_chunk(
    path: &Path,
    map: &Arc<memmap2::Mmap>,
    offset: u64,
) -> Result<Option<ChunkBytes>, IngestError> {
    let buf: &[u8] = map;
    let record = match record_at(path, buf, offset, op::CHUNK) {
        Ok(record) => record,
        Err(e) => return cut_chunk_bytes(map, offset).map(Some).ok_or(e),
    };
    let Record::Chunk { header, data } = record else {
        return Ok(None);
    };
    Ok(Some(chunk_bytes(
        map,
        chunk_content(path, offset, &header, data)?,
    )))
}

/// The whole records of the chunk at `offset` that the end of the file cuts (the open-time
/// scan warned about it); `None` when the record there is not such a chunk.
fn cut_chunk_bytes(map: &Arc<memmap2::Mmap>, offset: u64) -> Option<ChunkBytes> {
    let cut = cut_chunk(map, usize::try_from(offset).ok()?)?;
    let mut bytes = chunk_bytes(map, cut_chunk_content(map, &cut)?);
    bytes.cut = true;
    Some(bytes)
}

/// `content` as chunk bytes: a range of the map when it borrows from it, else its own buffer.
fn chunk_bytes(map: &Arc<memmap2::Mmap>, content: Cow<'_, [u8]>) -> ChunkBytes {
    match content {
        Cow::Borrowed(b) => {
            let whole = ChunkBytes::whole_map(map);
            match whole.payload(map, Cow::Borrowed(b)) {
                Payload::Shared { buf, start, end } => ChunkBytes {
                    buf,
                    start,
                    end,
                    cut: false,
                },
                Payload::Owned(v) => owned_chunk(v),
            }
        }
        Cow::Owned(v) => owned_chunk(v),
    }
}

fn owned_chunk(v: Vec<u8>) -> ChunkBytes {
    ChunkBytes {
        start: 0,
        end: v.len(),
        buf: Arc::new(v) as SharedBuf,
        cut: false,
    }
}
