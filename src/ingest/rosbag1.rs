//! ROS 1 bags, format 2.0: the record parser, the open-time index (from the index section's
//! connection and chunk-info records plus the index-data records after each chunk, else from a
//! linear scan), and the chunk segments merged into log-time order.
//!
//! Written by hand over a memory map rather than with the `rosbag` crate (0.6.3): that crate
//! has no fallback for a bag without index records (a bag whose recording was cut off), its
//! chunk reader sizes buffers from header fields, and its errors do not carry the byte offset
//! that our one-line errors must name. The format is small: records are `header_len u32,
//! header (fields "name=value" each prefixed by a u32 length), data_len u32, data`; chunks are
//! uncompressed, bz2 or lz4 (frame format) and are decompressed through
//! [`super::compression`], which never allocates more than the data yields. Every length is
//! checked against the bytes that remain before it is used. A bag cut short inside a chunk
//! keeps the chunk's whole records: its data is decompressed as far as it goes (or read as it
//! is, uncompressed) and every record ending inside that is read, with one warning.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use super::compression::{DecompressError, decompress, decompress_prefix};
use super::error::{IngestError, Warning, Warnings};
use super::recording::{
    Channel, ChannelTally, ChunkSpan, RawMessage, ReadFilter, ReadTally, Schema, Segment,
    SegmentIter, map_file,
};

/// The first line of every ROS 1 bag of format 2.0.
pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// A record as located in a buffer: header fields and data.
struct RawRecord<'b> {
    op: u8,
    fields: BTreeMap<&'b [u8], &'b [u8]>,
    data: &'b [u8],
    end: usize,
}

fn read_u32(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

fn le_u32(v: &[u8]) -> Option<u32> {
    (v.len() == 4).then(|| u32::from_le_bytes([v[0], v[1], v[2], v[3]]))
}

fn le_u64(v: &[u8]) -> Option<u64> {
    let a: [u8; 8] = v.try_into().ok()?;
    Some(u64::from_le_bytes(a))
}

/// ROS time (`sec u32, nsec u32`) as ns.
fn ros_time(v: &[u8]) -> Option<i64> {
    if v.len() != 8 {
        return None;
    }
    let sec = i64::from(le_u32(&v[..4])?);
    let nsec = i64::from(le_u32(&v[4..])?);
    Some(sec * 1_000_000_000 + nsec)
}

/// Parses `name=value` fields, each prefixed by its u32 length.
fn parse_fields(h: &[u8]) -> Result<BTreeMap<&[u8], &[u8]>, String> {
    let mut out = BTreeMap::new();
    let mut pos = 0;
    while pos < h.len() {
        let len = read_u32(h, pos).ok_or("header field length cut off")? as usize;
        let start = pos + 4;
        let field = h.get(start..start.saturating_add(len)).ok_or_else(|| {
            format!(
                "header field claims {len} bytes, {} remain",
                h.len() - start
            )
        })?;
        let eq = field
            .iter()
            .position(|&b| b == b'=')
            .ok_or("header field without '='")?;
        out.insert(&field[..eq], &field[eq + 1..]);
        pos = start + len;
    }
    Ok(out)
}

/// The record at `pos` in `b`; `Ok(None)` at the end of the buffer.
fn record_at(b: &[u8], pos: usize) -> Result<Option<RawRecord<'_>>, String> {
    if pos >= b.len() {
        return Ok(None);
    }
    let remain = b.len() - pos;
    let header_len = read_u32(b, pos)
        .ok_or_else(|| format!("record header length cut off ({remain} bytes remain)"))?
        as usize;
    let h_start = pos + 4;
    let header = b
        .get(h_start..h_start.saturating_add(header_len))
        .ok_or_else(|| {
            format!(
                "record header claims {header_len} bytes, {} remain",
                remain - 4
            )
        })?;
    let d_len_at = h_start + header_len;
    let data_len = read_u32(b, d_len_at).ok_or("record data length cut off")? as usize;
    let d_start = d_len_at + 4;
    let data = b
        .get(d_start..d_start.saturating_add(data_len))
        .ok_or_else(|| {
            format!(
                "record data claims {data_len} bytes, {} remain",
                b.len() - d_start
            )
        })?;
    let fields = parse_fields(header)?;
    let op = match fields.get(&b"op"[..]) {
        Some(v) if v.len() == 1 => v[0],
        _ => return Err("record without op field".into()),
    };
    Ok(Some(RawRecord {
        op,
        fields,
        data,
        end: d_start + data_len,
    }))
}

/// The chunk record at `pos` of `b` when the end of the file cuts its data (its header and
/// data length are whole): the record with the data that remains.
fn cut_chunk_at(b: &[u8], pos: usize) -> Option<RawRecord<'_>> {
    let header_len = read_u32(b, pos)? as usize;
    let h_start = pos.checked_add(4)?;
    let header = b.get(h_start..h_start.checked_add(header_len)?)?;
    let d_len_at = h_start + header_len;
    let data_len = read_u32(b, d_len_at)? as usize;
    let data = b.get(d_len_at + 4..)?;
    let fields = parse_fields(header).ok()?;
    let is_chunk = fields.get(&b"op"[..]).is_some_and(|v| v == &[OP_CHUNK]);
    (is_chunk && data.len() < data_len).then_some(RawRecord {
        op: OP_CHUNK,
        fields,
        data,
        end: b.len(),
    })
}

impl RawRecord<'_> {
    fn u32_field(&self, name: &str) -> Result<u32, String> {
        self.fields
            .get(name.as_bytes())
            .and_then(|v| le_u32(v))
            .ok_or_else(|| format!("record (op {:#04x}) without a 4-byte {name} field", self.op))
    }

    fn u64_field(&self, name: &str) -> Result<u64, String> {
        self.fields
            .get(name.as_bytes())
            .and_then(|v| le_u64(v))
            .ok_or_else(|| {
                format!(
                    "record (op {:#04x}) without an 8-byte {name} field",
                    self.op
                )
            })
    }

    fn time_field(&self, name: &str) -> Result<i64, String> {
        self.fields
            .get(name.as_bytes())
            .and_then(|v| ros_time(v))
            .ok_or_else(|| format!("record (op {:#04x}) without an 8-byte {name} time", self.op))
    }

    fn str_field(&self, name: &str) -> Option<String> {
        self.fields
            .get(name.as_bytes())
            .map(|v| String::from_utf8_lossy(v).into_owned())
    }
}

/// A connection record turned into a channel (index set later).
fn connection_channel(r: &RawRecord<'_>) -> Result<(u32, Channel), String> {
    let conn = r.u32_field("conn")?;
    let inner = parse_fields(r.data)?;
    let get = |k: &str| {
        inner
            .get(k.as_bytes())
            .map(|v| String::from_utf8_lossy(v).into_owned())
    };
    let topic = get("topic")
        .or_else(|| r.str_field("topic"))
        .unwrap_or_default();
    let message_type = get("type").unwrap_or_default();
    let definition = inner
        .get(&b"message_definition"[..])
        .copied()
        .unwrap_or_default();
    let mut metadata = BTreeMap::new();
    for key in ["md5sum", "callerid", "latching"] {
        if let Some(v) = get(key) {
            metadata.insert(key.to_string(), v);
        }
    }
    let schema = (!definition.is_empty()).then(|| Schema {
        id: 0,
        name: message_type.clone(),
        encoding: "ros1msg".into(),
        data: definition.to_vec(),
    });
    let channel = Channel {
        index: 0,
        source_id: conn,
        topic,
        message_type,
        message_encoding: "ros1".into(),
        schema,
        metadata,
        message_count: 0,
        first_log_time_ns: None,
        last_log_time_ns: None,
    };
    Ok((conn, channel))
}

/// What a ROS 1 bag holds, gathered at open.
pub(crate) struct Rosbag1Contents {
    pub channels: Vec<Channel>,
    pub compressions: Vec<String>,
    pub chunk_count: u64,
    pub indexed: bool,
    pub warnings: Warnings,
}

/// An open ROS 1 bag.
pub(crate) struct Rosbag1Source {
    path: PathBuf,
    map: memmap2::Mmap,
    strict: bool,
    chunks: Vec<ChunkSpan>,
    /// Connection id → recording channel index.
    conn_index: BTreeMap<u32, usize>,
}

/// Connections and per-connection counts, then resolved into channels.
#[derive(Default)]
struct Conns {
    channels: BTreeMap<u32, Channel>,
    stats: BTreeMap<u32, ChannelTally>,
}

impl Conns {
    fn count(&mut self, conn: u32, t: i64) {
        ChannelTally::add(&mut self.stats, conn, t);
    }

    fn resolve(self, path: &Path, warnings: &mut Warnings) -> (Vec<Channel>, BTreeMap<u32, usize>) {
        let mut out = Vec::new();
        let mut index = BTreeMap::new();
        for (conn, mut ch) in self.channels {
            ch.index = out.len();
            if let Some(tally) = self.stats.get(&conn) {
                tally.apply_to(&mut ch);
            }
            index.insert(conn, out.len());
            out.push(ch);
        }
        for conn in self.stats.keys().filter(|c| !index.contains_key(c)) {
            warnings.push(Warning {
                message: format!(
                    "{}: messages on connection {conn}, which is never defined; they are skipped",
                    path.display()
                ),
            });
        }
        (out, index)
    }
}

/// The decompressed records of the chunk whose record is `r` (at `offset`).
fn chunk_records<'b>(
    path: &Path,
    offset: u64,
    r: &RawRecord<'b>,
) -> Result<Cow<'b, [u8]>, IngestError> {
    let compression = r.str_field("compression").unwrap_or_default();
    let size = r
        .u32_field("size")
        .map_err(|e| IngestError::corrupt(path, offset, e))?;
    if compression == "none" {
        return Ok(Cow::Borrowed(r.data));
    }
    decompress(&compression, r.data, u64::from(size))
        .map(Cow::Owned)
        .map_err(|e| match e {
            DecompressError::Unknown(c) => IngestError::UnknownCompression {
                path: path.to_path_buf(),
                offset,
                compression: c,
            },
            DecompressError::Failed(reason) => IngestError::corrupt(
                path,
                offset,
                format!("chunk: {compression} decompression failed: {reason}"),
            ),
        })
}

/// The records a chunk cut by the end of the file still yields (`r` from [`cut_chunk_at`]):
/// its data decompressed as far as it goes, at most the size it claims; `None` when its
/// compression is unknown or it claims no size.
fn cut_chunk_records<'b>(r: &RawRecord<'b>) -> Option<(Cow<'b, [u8]>, u32)> {
    let compression = r.str_field("compression").unwrap_or_default();
    let size = r.u32_field("size").ok()?;
    if compression == "none" {
        let n = (size as usize).min(r.data.len());
        return Some((Cow::Borrowed(&r.data[..n]), size));
    }
    decompress_prefix(&compression, r.data, u64::from(size))
        .ok()
        .map(|v| (Cow::Owned(v), size))
}

/// The bag header: where the index section starts (0 when the bag was not closed).
fn bag_header(path: &Path, b: &[u8]) -> Result<(u64, usize), IngestError> {
    let pos = MAGIC.len();
    let r = match record_at(b, pos) {
        Ok(Some(r)) if r.op == OP_BAG_HEADER => r,
        Ok(Some(r)) => {
            return Err(IngestError::corrupt(
                path,
                pos as u64,
                format!("expected the bag header record, found op {:#04x}", r.op),
            ));
        }
        Ok(None) => {
            return Err(IngestError::truncated(
                path,
                pos as u64,
                "no bag header record",
            ));
        }
        Err(e) => {
            return Err(IngestError::truncated(
                path,
                pos as u64,
                format!("bag header: {e}"),
            ));
        }
    };
    let index_pos = r
        .u64_field("index_pos")
        .map_err(|e| IngestError::corrupt(path, pos as u64, e))?;
    Ok((index_pos, r.end))
}

/// The index: connection records and chunk infos after `index_pos`, and the index-data records
/// after each chunk; `Err` means "not usable, scan instead".
fn from_index(b: &[u8], index_pos: u64) -> Result<(Conns, Vec<ChunkSpan>, Vec<String>), String> {
    let mut pos = usize::try_from(index_pos).map_err(|_| "index_pos out of range")?;
    if index_pos == 0 {
        return Err("no index section".into());
    }
    // An index section that starts at the end of the file is empty: a bag without messages.
    if pos > b.len() {
        return Err(format!(
            "it starts past the end of the file, which has {} bytes",
            b.len()
        ));
    }
    let mut conns = Conns::default();
    let mut chunk_pos = Vec::new();
    while let Some(r) = record_at(b, pos)? {
        match r.op {
            OP_CONNECTION => {
                let (conn, ch) = connection_channel(&r)?;
                conns.channels.entry(conn).or_insert(ch);
            }
            OP_CHUNK_INFO => chunk_pos.push((r.u64_field("chunk_pos")?, chunk_info_total(&r)?)),
            _ => {}
        }
        pos = r.end;
    }
    let mut chunks = Vec::new();
    let mut compressions = Vec::new();
    for (cp, listed) in chunk_pos {
        let at = usize::try_from(cp).map_err(|_| "chunk_pos out of range")?;
        let chunk = record_at(b, at)?.ok_or("chunk_pos past the end")?;
        if chunk.op != OP_CHUNK {
            return Err(format!("chunk_pos {cp} is not a chunk"));
        }
        compressions.push(chunk.str_field("compression").unwrap_or_default());
        let mut span: Option<ChunkSpan> = None;
        let mut found = 0u64;
        let mut next = chunk.end;
        while let Some(ix) = record_at(b, next)?.filter(|r| r.op == OP_INDEX) {
            let conn = ix.u32_field("conn")?;
            let count = ix.u32_field("count")? as usize;
            if ix.data.len() != count.saturating_mul(12) {
                return Err("index data length does not match its count".into());
            }
            for e in ix.data.chunks_exact(12) {
                let t = ros_time(&e[..8]).ok_or("bad index time")?;
                span.get_or_insert_with(|| ChunkSpan::new(cp, t))
                    .add(conn, t);
                conns.count(conn, t);
                found += 1;
            }
            next = ix.end;
        }
        if found != listed {
            return Err(format!(
                "chunk at {cp}: chunk info lists {listed} messages, its index records {found}"
            ));
        }
        chunks.extend(span);
    }
    Ok((conns, chunks, compressions))
}

/// The message count a chunk-info record gives: the sum of its `(conn, count)` pairs.
fn chunk_info_total(r: &RawRecord<'_>) -> Result<u64, String> {
    let n = r.u32_field("count")? as usize;
    if r.data.len() != n.saturating_mul(8) {
        return Err("chunk info data length does not match its count".into());
    }
    Ok(r.data
        .chunks_exact(8)
        .map(|p| u64::from(le_u32(&p[4..]).unwrap_or(0)))
        .sum())
}

/// One pass over every record (chunks decompressed): for bags without a usable index.
fn scan(
    path: &Path,
    b: &[u8],
    first: usize,
    strict: bool,
    warnings: &mut Warnings,
) -> Result<(Conns, Vec<ChunkSpan>, Vec<String>), IngestError> {
    let mut conns = Conns::default();
    let mut chunks = Vec::new();
    let mut compressions = Vec::new();
    let mut pos = first;
    loop {
        let r = match record_at(b, pos) {
            Ok(Some(r)) => r,
            Ok(None) => break,
            Err(reason) => {
                let e = IngestError::truncated(path, pos as u64, reason);
                match cut_chunk_at(b, pos) {
                    Some(cut) => {
                        compressions.push(cut.str_field("compression").unwrap_or_default());
                        chunks.extend(scan_cut_chunk(path, pos, &cut, &e, &mut conns, warnings));
                    }
                    None => {
                        warnings.push(Warning::from_error(&e, "the rest of the file is not read"))
                    }
                }
                break;
            }
        };
        match r.op {
            OP_CONNECTION => match connection_channel(&r) {
                Ok((conn, ch)) => {
                    conns.channels.entry(conn).or_insert(ch);
                }
                Err(e) => warnings.skip_or_fail(
                    strict,
                    IngestError::corrupt(path, pos as u64, e),
                    "connection skipped",
                )?,
            },
            OP_CHUNK => {
                compressions.push(r.str_field("compression").unwrap_or_default());
                chunks.extend(scan_chunk(
                    path, pos as u64, &r, &mut conns, strict, warnings,
                )?);
            }
            OP_MESSAGE => warnings.push(Warning {
                message: format!(
                    "{}: at byte {pos}: message record outside a chunk skipped",
                    path.display()
                ),
            }),
            _ => {}
        }
        pos = r.end;
    }
    Ok((conns, chunks, compressions))
}

/// Learns connections and counts from the whole records of a chunk that the end of the file
/// cuts (`cut` from [`cut_chunk_at`], where reading stopped for `truncated`); warns with what
/// was kept. Its span, if it holds any message.
fn scan_cut_chunk(
    path: &Path,
    pos: usize,
    cut: &RawRecord<'_>,
    truncated: &IngestError,
    conns: &mut Conns,
    warnings: &mut Warnings,
) -> Option<ChunkSpan> {
    let Some((content, size)) = cut_chunk_records(cut) else {
        warnings.push(Warning::from_error(
            truncated,
            "the rest of the file is not read",
        ));
        return None;
    };
    // Damage inside the prefix is warned about here, whatever `strict` says: the file is cut.
    let mut inner = Warnings::default();
    let walked = chunk_census(
        path,
        pos as u64,
        &content,
        Tail::Cut,
        conns,
        false,
        &mut inner,
    );
    let (span, walk) = walked.unwrap_or_default();
    warnings.push(Warning::cut_chunk(
        truncated,
        walk.messages,
        walk.end,
        u64::from(size),
    ));
    warnings.extend(inner);
    span
}

/// Learns connections and counts from one chunk; its span, if it holds any message.
fn scan_chunk(
    path: &Path,
    offset: u64,
    r: &RawRecord<'_>,
    conns: &mut Conns,
    strict: bool,
    warnings: &mut Warnings,
) -> Result<Option<ChunkSpan>, IngestError> {
    let content = match chunk_records(path, offset, r) {
        Ok(c) => c,
        Err(e) => {
            warnings.skip_or_fail(strict, e, "chunk skipped")?;
            return Ok(None);
        }
    };
    let (span, _) = chunk_census(path, offset, &content, Tail::Whole, conns, strict, warnings)?;
    Ok(span)
}

/// Connections and message counts of the records in `content` (a chunk at `offset`): the
/// chunk's span, if it holds any message, and how far the walk went.
fn chunk_census(
    path: &Path,
    offset: u64,
    content: &[u8],
    tail: Tail,
    conns: &mut Conns,
    strict: bool,
    warnings: &mut Warnings,
) -> Result<(Option<ChunkSpan>, Walked), IngestError> {
    let mut span: Option<ChunkSpan> = None;
    let walked = walk_chunk(
        path,
        offset,
        content,
        tail,
        strict,
        warnings,
        |rec| match rec.op {
            OP_CONNECTION => {
                let (conn, ch) = connection_channel(rec)?;
                conns.channels.entry(conn).or_insert(ch);
                Ok(())
            }
            OP_MESSAGE => {
                let t = rec.time_field("time")?;
                let conn = rec.u32_field("conn")?;
                conns.count(conn, t);
                span.get_or_insert_with(|| ChunkSpan::new(offset, t))
                    .add(conn, t);
                Ok(())
            }
            _ => Ok(()),
        },
    )?;
    Ok((span, walked))
}

/// How a chunk's records end: with the content, or cut by the end of the file inside a
/// record that is not read (and not warned about again).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tail {
    Whole,
    Cut,
}

/// How far [`walk_chunk`] went: the end of the last whole record, and the message records met.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Walked {
    end: usize,
    messages: u64,
}

/// Calls `each` on every record of a decompressed chunk; damage skips the rest of the chunk
/// (or is an error when `strict`).
fn walk_chunk(
    path: &Path,
    offset: u64,
    content: &[u8],
    tail: Tail,
    strict: bool,
    warnings: &mut Warnings,
    mut each: impl FnMut(&RawRecord<'_>) -> Result<(), String>,
) -> Result<Walked, IngestError> {
    let mut walked = Walked::default();
    loop {
        let pos = walked.end;
        let r = match record_at(content, pos) {
            Ok(Some(r)) => r,
            Ok(None) => return Ok(walked),
            Err(_) if tail == Tail::Cut => return Ok(walked),
            Err(reason) => {
                let e = IngestError::corrupt(
                    path,
                    offset,
                    format!("inside chunk at byte {pos}: {reason}"),
                );
                warnings.skip_or_fail(strict, e, "rest of the chunk skipped")?;
                return Ok(walked);
            }
        };
        walked.messages += u64::from(r.op == OP_MESSAGE);
        if let Err(reason) = each(&r) {
            let e = IngestError::corrupt(
                path,
                offset,
                format!("inside chunk at byte {pos}: {reason}"),
            );
            warnings.skip_or_fail(strict, e, "record skipped")?;
        }
        walked.end = r.end;
    }
}

impl Rosbag1Source {
    /// Maps `path` and learns its connections, from the index section when it is usable.
    pub(crate) fn open(
        path: &Path,
        strict: bool,
    ) -> Result<(Rosbag1Source, Rosbag1Contents), IngestError> {
        let map = map_file(path)?;
        let b: &[u8] = &map;
        if !b.starts_with(MAGIC) {
            return Err(IngestError::corrupt(path, 0, "not a ROS 1 bag: bad magic"));
        }
        let (index_pos, first) = bag_header(path, b)?;
        let mut warnings = Warnings::default();
        let (conns, chunks, compressions, indexed) = match from_index(b, index_pos) {
            Ok((c, ch, comp)) => (c, ch, comp, true),
            Err(reason) => {
                if index_pos != 0 {
                    warnings.push(Warning {
                        message: format!("{}: index section at byte {index_pos} unusable ({reason}); the bag is scanned", path.display()),
                    });
                }
                let (c, ch, comp) = scan(path, b, first, strict, &mut warnings)?;
                (c, ch, comp, false)
            }
        };
        let (channels, conn_index) = conns.resolve(path, &mut warnings);
        let mut compressions = compressions;
        compressions.sort();
        compressions.dedup();
        let contents = Rosbag1Contents {
            channels,
            chunk_count: chunks.len() as u64,
            compressions,
            indexed,
            warnings,
        };
        Ok((
            Rosbag1Source {
                path: path.to_path_buf(),
                map,
                strict,
                chunks,
                conn_index,
            },
            contents,
        ))
    }

    /// Reads every record of the bag: each chunk decompressed, each record inside parsed, the
    /// messages counted per channel. Any damage, a bag that ends early included, is the error.
    pub(crate) fn read_all(&self) -> Result<ReadTally, IngestError> {
        let path = self.path.as_path();
        let b: &[u8] = &self.map;
        let (_, mut pos) = bag_header(path, b)?;
        let mut tally = ReadTally::default();
        let mut no_warnings = Warnings::default();
        while let Some(r) =
            record_at(b, pos).map_err(|reason| IngestError::truncated(path, pos as u64, reason))?
        {
            if r.op == OP_CHUNK {
                tally.chunks += 1;
                let content = chunk_records(path, pos as u64, &r)?;
                walk_chunk(
                    path,
                    pos as u64,
                    &content,
                    Tail::Whole,
                    true,
                    &mut no_warnings,
                    |rec| {
                        if rec.op == OP_MESSAGE {
                            let conn = rec.u32_field("conn")?;
                            rec.time_field("time")?;
                            if let Some(&channel) = self.conn_index.get(&conn) {
                                *tally.messages.entry(channel).or_default() += 1;
                            }
                        }
                        Ok(())
                    },
                )?;
            }
            pos = r.end;
        }
        Ok(tally)
    }

    /// The segments to merge for `filter`.
    pub(crate) fn segments<'a>(
        &'a self,
        selected: &Rc<[bool]>,
        filter: &ReadFilter,
    ) -> Vec<Segment<'a>> {
        let is_selected = |conn: u32| {
            self.conn_index
                .get(&conn)
                .is_some_and(|&i| selected.get(i).copied().unwrap_or(false))
        };
        self.chunks
            .iter()
            .filter(|c| c.wanted(filter, is_selected))
            .map(|c| {
                let (offset, selected, filter) = (c.offset, Rc::clone(selected), filter.clone());
                Segment {
                    start_ns: c.start_ns,
                    order: offset,
                    load: Box::new(move |w| self.load_chunk(offset, &selected, &filter, w)),
                }
            })
            .collect()
    }

    fn load_chunk<'a>(
        &'a self,
        offset: u64,
        selected: &[bool],
        filter: &ReadFilter,
        warnings: &mut Warnings,
    ) -> Result<SegmentIter<'a>, IngestError> {
        let path = self.path.as_path();
        let empty = || Ok(Box::new(std::iter::empty()) as SegmentIter<'a>);
        let pos = usize::try_from(offset).unwrap_or(usize::MAX);
        let (content, tail) = match record_at(&self.map, pos) {
            Ok(Some(r)) if r.op == OP_CHUNK => match chunk_records(path, offset, &r) {
                Ok(c) => (c, Tail::Whole),
                Err(e) => {
                    warnings.skip_or_fail(self.strict, e, "chunk skipped")?;
                    return empty();
                }
            },
            Ok(_) => return empty(),
            Err(e) => match cut_chunk_at(&self.map, pos).and_then(|r| cut_chunk_records(&r)) {
                // The open-time scan warned about the cut.
                Some((c, _)) => (c, Tail::Cut),
                None => {
                    warnings.skip_or_fail(
                        self.strict,
                        IngestError::corrupt(path, offset, e),
                        "chunk skipped",
                    )?;
                    return empty();
                }
            },
        };
        let mut messages = Vec::new();
        walk_chunk(path, offset, &content, tail, self.strict, warnings, |rec| {
            if rec.op != OP_MESSAGE {
                return Ok(());
            }
            let t = rec.time_field("time")?;
            let conn = rec.u32_field("conn")?;
            if let Some(&channel) = self.conn_index.get(&conn)
                && selected.get(channel).copied().unwrap_or(false)
                && filter.contains_time(t)
            {
                messages.push(RawMessage {
                    channel,
                    log_time_ns: t,
                    publish_time_ns: t,
                    sequence: 0,
                    data: rec.data.to_vec(),
                });
            }
            Ok(())
        })?;
        messages.sort_by_key(|m| m.log_time_ns);
        Ok(Box::new(messages.into_iter().map(|m| Ok(m.into()))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, value: &[u8]) -> Vec<u8> {
        let mut f = ((name.len() + 1 + value.len()) as u32)
            .to_le_bytes()
            .to_vec();
        f.extend_from_slice(name.as_bytes());
        f.push(b'=');
        f.extend_from_slice(value);
        f
    }

    #[test]
    fn a_record_is_parsed_and_lying_lengths_are_refused() {
        let header = [
            field("op", &[OP_MESSAGE]),
            field("conn", &7u32.to_le_bytes()),
        ]
        .concat();
        let mut rec = (header.len() as u32).to_le_bytes().to_vec();
        rec.extend_from_slice(&header);
        rec.extend_from_slice(&3u32.to_le_bytes());
        rec.extend_from_slice(b"abc");
        let r = record_at(&rec, 0).unwrap().unwrap();
        assert_eq!(
            (r.op, r.u32_field("conn").unwrap(), r.data, r.end),
            (OP_MESSAGE, 7, &b"abc"[..], rec.len())
        );
        let mut lying = rec.clone();
        let at = 4 + header.len();
        lying[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(
            record_at(&lying, 0).err().unwrap(),
            "record data claims 4294967295 bytes, 3 remain"
        );
        let mut lying = rec.clone();
        lying[..4].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        assert!(
            record_at(&lying, 0)
                .err()
                .unwrap()
                .starts_with("record header claims 4294967280 bytes")
        );
    }
}
