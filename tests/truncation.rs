//! Recordings cut inside a chunk (issue 8): every message whose record lies wholly inside the
//! part of the cut chunk that still decompresses is read back, with one warning naming the file,
//! the chunk's offset and what was kept.
//!
//! What is expected is worked out here, not by the reader: the test walks the uncut chunk's
//! records itself (their end offsets and messages), and asks a peer (Python's zstandard,
//! lz4.frame and bz2 streaming decompressors, `tests/peers/prefix_yield.py`) how many bytes of
//! the chunk the cut prefix of its compressed data yields; an uncompressed chunk yields what the
//! file still holds. The messages read must be exactly those whose records end within that.

mod common;
use common::external;

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Write};
use std::path::Path;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter, Recording};
use mcap::{Compression, WriteOptions};

const NAV2: &str = "evo-tf-bags/test/data/nav2_turtlebot.mcap";
const EXAMPLE_BAG: &str = "rosbagjs-fixtures/fixtures/example.bag";

/// One message as the chunk stores it: channel (MCAP channel id, ROS 1 connection), log time,
/// bytes.
type Stored = (u32, i64, Vec<u8>);

/// A recording of one chunk, taken apart by the test.
struct OneChunk {
    bytes: Vec<u8>,
    /// File offset of the chunk record.
    chunk_at: usize,
    /// File offset of the chunk's stored (compressed) records.
    data_at: usize,
    /// The stored records' length.
    data_len: usize,
    /// `""` (MCAP) or `none` (ROS 1) for uncompressed chunks.
    compression: String,
    /// The uncompressed size the chunk header claims.
    size: u64,
    /// The chunk's records: where each ends in the uncompressed records, and its message.
    records: Vec<(usize, Option<Stored>)>,
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

fn decompress_all(compression: &str, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    match compression {
        "" | "none" => out.extend_from_slice(data),
        "zstd" => out = zstd::decode_all(data).unwrap(),
        "lz4" => {
            lz4_flex::frame::FrameDecoder::new(data)
                .read_to_end(&mut out)
                .unwrap();
        }
        "bz2" => {
            bzip2::read::BzDecoder::new(data)
                .read_to_end(&mut out)
                .unwrap();
        }
        other => panic!("compression {other}"),
    }
    out
}

/// An MCAP file's only chunk and its records, walked by hand.
fn mcap_chunk(bytes: Vec<u8>) -> OneChunk {
    let mut pos = 8;
    let (chunk_at, len) = loop {
        let len = u64_at(&bytes, pos + 1) as usize;
        if bytes[pos] == 0x06 {
            break (pos, len);
        }
        pos += 9 + len;
    };
    let body = chunk_at + 9;
    let size = u64_at(&bytes, body + 16);
    let name_len = u32_at(&bytes, body + 28) as usize;
    let compression = String::from_utf8(bytes[body + 32..body + 32 + name_len].to_vec()).unwrap();
    let data_len = u64_at(&bytes, body + 32 + name_len) as usize;
    let data_at = body + 32 + name_len + 8;
    assert_eq!(data_at + data_len, chunk_at + 9 + len);
    let content = decompress_all(&compression, &bytes[data_at..data_at + data_len]);
    let mut records = Vec::new();
    let mut at = 0;
    while at < content.len() {
        let (op, len) = (content[at], u64_at(&content, at + 1) as usize);
        let body = &content[at + 9..at + 9 + len];
        let message = (op == 0x05).then(|| {
            let channel = u32::from(u16::from_le_bytes([body[0], body[1]]));
            (channel, u64_at(body, 6) as i64, body[22..].to_vec())
        });
        at += 9 + len;
        records.push((at, message));
    }
    OneChunk {
        bytes,
        chunk_at,
        data_at,
        data_len,
        compression,
        size,
        records,
    }
}

/// `nav2_turtlebot.mcap` (one zstd chunk, 8197 messages) written again in one chunk with
/// `compression` by the `mcap` crate.
fn nav2_as(compression: Option<Compression>) -> Vec<u8> {
    let bytes = std::fs::read(external(NAV2)).unwrap();
    let options = WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(1 << 40))
        .profile("ros2");
    let mut w = options.create(Cursor::new(Vec::new())).unwrap();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        w.write(&m.unwrap()).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// `name=value` header field of a ROS 1 record.
fn ros1_field(name: &str, value: &[u8]) -> Vec<u8> {
    let mut f = ((name.len() + 1 + value.len()) as u32)
        .to_le_bytes()
        .to_vec();
    f.extend_from_slice(name.as_bytes());
    f.push(b'=');
    f.extend_from_slice(value);
    f
}

/// The header fields of the ROS 1 record at `at`: `(fields, data start, data length)`.
fn ros1_record(b: &[u8], at: usize) -> (BTreeMap<Vec<u8>, Vec<u8>>, usize, usize) {
    let header_len = u32_at(b, at) as usize;
    let mut fields = BTreeMap::new();
    let mut p = at + 4;
    while p < at + 4 + header_len {
        let len = u32_at(b, p) as usize;
        let field = &b[p + 4..p + 4 + len];
        let eq = field.iter().position(|&c| c == b'=').unwrap();
        fields.insert(field[..eq].to_vec(), field[eq + 1..].to_vec());
        p += 4 + len;
    }
    let data_len = u32_at(b, p) as usize;
    (fields, p + 4, data_len)
}

/// The bag header of `example.bag` is 4104 bytes; its one chunk record follows.
const EXAMPLE_CHUNK_AT: usize = 4117;

/// A ROS 1 bag's only chunk (at [`EXAMPLE_CHUNK_AT`]) and its records, walked by hand.
fn ros1_chunk(bytes: Vec<u8>) -> OneChunk {
    let (fields, data_at, data_len) = ros1_record(&bytes, EXAMPLE_CHUNK_AT);
    assert_eq!(fields[&b"op"[..]], [0x05]);
    let compression = String::from_utf8(fields[&b"compression"[..]].clone()).unwrap();
    let size = u64::from(u32_at(&fields[&b"size"[..]], 0));
    let content = decompress_all(&compression, &bytes[data_at..data_at + data_len]);
    let mut records = Vec::new();
    let mut at = 0;
    while at < content.len() {
        let (fields, start, len) = ros1_record(&content, at);
        let message = (fields[&b"op"[..]] == [0x02]).then(|| {
            let time = &fields[&b"time"[..]];
            let t = i64::from(u32_at(time, 0)) * 1_000_000_000 + i64::from(u32_at(time, 4));
            let conn = u32_at(&fields[&b"conn"[..]], 0);
            (conn, t, content[start..start + len].to_vec())
        });
        at = start + len;
        records.push((at, message));
    }
    OneChunk {
        bytes,
        chunk_at: EXAMPLE_CHUNK_AT,
        data_at,
        data_len,
        compression,
        size,
        records,
    }
}

/// `example.bag` with its chunk's records stored with `compression` (`none`, `bz2` at block
/// size 100 kB, `lz4` frames of 64 KiB blocks), no index: the bag header's `index_pos` is 0, so it is scanned.
fn example_bag_as(compression: &str) -> Vec<u8> {
    let mut bytes = std::fs::read(external(EXAMPLE_BAG)).unwrap();
    let at = bytes.windows(10).position(|s| s == b"index_pos=").unwrap() + 10;
    bytes[at..at + 8].copy_from_slice(&0u64.to_le_bytes());
    let (_, data_at, data_len) = ros1_record(&bytes, EXAMPLE_CHUNK_AT);
    let plain = bytes[data_at..data_at + data_len].to_vec();
    let stored = match compression {
        "none" => plain.clone(),
        "bz2" => {
            let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::new(1));
            e.write_all(&plain).unwrap();
            e.finish().unwrap()
        }
        "lz4" => {
            use lz4_flex::frame::{BlockSize, FrameEncoder, FrameInfo};
            let info = FrameInfo::new().block_size(BlockSize::Max64KB);
            let mut e = FrameEncoder::with_frame_info(info, Vec::new());
            e.write_all(&plain).unwrap();
            e.finish().unwrap()
        }
        other => panic!("compression {other}"),
    };
    let header = [
        ros1_field("op", &[0x05]),
        ros1_field("compression", compression.as_bytes()),
        ros1_field("size", &(plain.len() as u32).to_le_bytes()),
    ]
    .concat();
    let mut out = bytes[..EXAMPLE_CHUNK_AT].to_vec();
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&header);
    out.extend_from_slice(&(stored.len() as u32).to_le_bytes());
    out.extend_from_slice(&stored);
    out
}

/// Bytes of the uncompressed records that the first `prefix` bytes of the chunk's stored data
/// yield, per cut: the stored bytes themselves when uncompressed, else the peer's count.
fn yields(chunk: &OneChunk, prefixes: &[usize]) -> Vec<usize> {
    if matches!(chunk.compression.as_str(), "" | "none") {
        return prefixes
            .iter()
            .map(|&p| p.min(chunk.size as usize))
            .collect();
    }
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::write(
        &data,
        &chunk.bytes[chunk.data_at..chunk.data_at + chunk.data_len],
    )
    .unwrap();
    let mut args = vec![chunk.compression.clone(), data.display().to_string()];
    args.extend(prefixes.iter().map(|p| p.to_string()));
    common::peer_json("zstandard, lz4.frame, bz2", "peers/prefix_yield.py", &args)
}

/// What a cut at file byte `cut` must keep: the end of the last whole record inside the
/// `yielded` bytes, and the messages of the records ending there or before.
fn expected(chunk: &OneChunk, yielded: usize) -> (usize, Vec<Stored>) {
    let whole = chunk.records.iter().take_while(|(end, _)| *end <= yielded);
    let kept = whole.clone().last().map_or(0, |(end, _)| *end);
    let mut messages: Vec<Stored> = whole.filter_map(|(_, m)| m.clone()).collect();
    messages.sort();
    (kept, messages)
}

/// Every message read, as stored, sorted; and the read's own warnings.
fn read_back(rec: &Recording) -> (Vec<Stored>, Vec<String>) {
    let mut it = rec.messages(&ReadFilter::all());
    let mut out: Vec<Stored> = (&mut it)
        .map(|m| {
            let m = m.unwrap();
            (rec.channels()[m.channel].source_id, m.log_time_ns, m.data)
        })
        .collect();
    out.sort();
    let warnings = it
        .warnings()
        .as_slice()
        .iter()
        .map(|w| w.to_string())
        .collect();
    (out, warnings)
}

fn warnings_of(rec: &Recording) -> Vec<String> {
    rec.warnings()
        .as_slice()
        .iter()
        .map(|w| w.to_string())
        .collect()
}

/// Cuts `chunk`'s file at each of `cuts` (file offsets inside the chunk's stored data) and
/// checks the messages and the warning of each; returns the messages kept per cut.
fn check_cuts(
    chunk: &OneChunk,
    cuts: &[usize],
    warning_of: impl Fn(&Path, usize, usize, u64) -> String,
) -> Vec<usize> {
    let prefixes: Vec<usize> = cuts.iter().map(|c| c - chunk.data_at).collect();
    let dir = tempfile::tempdir().unwrap();
    let mut kept_per_cut = Vec::new();
    for (&cut, yielded) in cuts.iter().zip(yields(chunk, &prefixes)) {
        let path = dir.path().join(format!("cut-{cut}"));
        std::fs::write(&path, &chunk.bytes[..cut]).unwrap();
        let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
        let (kept, want) = expected(chunk, yielded);
        let label = format!("{} cut at {cut}", chunk.compression);
        assert_eq!(rec.message_count(), want.len() as u64, "{label}");
        let (got, read_warnings) = read_back(&rec);
        assert!(
            got == want,
            "{label}: {} messages read, {} expected",
            got.len(),
            want.len()
        );
        assert_eq!(
            read_warnings,
            Vec::<String>::new(),
            "{label}: the open warned once"
        );
        let warnings = warnings_of(&rec);
        assert_eq!(
            warnings.last(),
            Some(&warning_of(&path, cut, kept, want.len() as u64)),
            "{label}"
        );
        kept_per_cut.push(want.len());
    }
    kept_per_cut
}

/// The MCAP warning for a chunk cut at `cut`.
fn mcap_warning(chunk: &OneChunk) -> impl Fn(&Path, usize, usize, u64) -> String + '_ {
    move |path, cut, kept, messages| {
        let claimed = chunk.data_at + chunk.data_len - chunk.chunk_at - 9;
        format!(
            "{}: truncated at byte {}: record (opcode 0x06) claims {claimed} bytes, {} remain; kept the {messages} messages wholly inside the first {kept} of its {} uncompressed bytes",
            path.display(),
            chunk.chunk_at,
            cut - chunk.chunk_at - 9,
            chunk.size
        )
    }
}

/// The ROS 1 warning for a chunk cut at `cut`.
fn ros1_warning(chunk: &OneChunk) -> impl Fn(&Path, usize, usize, u64) -> String + '_ {
    move |path, cut, kept, messages| {
        format!(
            "{}: truncated at byte {}: record data claims {} bytes, {} remain; kept the {messages} messages wholly inside the first {kept} of its {} uncompressed bytes",
            path.display(),
            chunk.chunk_at,
            chunk.data_len,
            cut - chunk.data_at,
            chunk.size
        )
    }
}

/// Cut points through the chunk's stored data: just after its header, and at 10 %, 25 %,
/// 50 %, 75 %, 99 % of it.
fn cuts_through(chunk: &OneChunk) -> Vec<usize> {
    let mut cuts = vec![chunk.data_at + 1];
    cuts.extend([10, 25, 50, 75, 99].map(|pct| chunk.data_at + chunk.data_len * pct / 100));
    cuts
}

#[test]
fn a_cut_zstd_mcap_chunk_keeps_its_whole_messages() {
    let chunk = mcap_chunk(std::fs::read(external(NAV2)).unwrap());
    let messages = chunk.records.iter().filter(|(_, m)| m.is_some()).count();
    assert_eq!((chunk.compression.as_str(), messages), ("zstd", 8197));
    let kept = check_cuts(&chunk, &cuts_through(&chunk), mcap_warning(&chunk));
    assert_eq!(kept, [0, 692, 1789, 3982, 5808, 7991]);
}

#[test]
fn a_cut_lz4_mcap_chunk_keeps_its_whole_messages() {
    let chunk = mcap_chunk(nav2_as(Some(Compression::Lz4)));
    assert_eq!(chunk.compression, "lz4");
    let kept = check_cuts(&chunk, &cuts_through(&chunk), mcap_warning(&chunk));
    assert_eq!(kept, [0, 874, 1973, 3982, 5991, 7991]);
}

#[test]
fn a_cut_uncompressed_mcap_chunk_keeps_its_whole_messages() {
    let chunk = mcap_chunk(nav2_as(None));
    assert_eq!(chunk.compression, "");
    let kept = check_cuts(&chunk, &cuts_through(&chunk), mcap_warning(&chunk));
    assert_eq!(kept, [0, 786, 2024, 4085, 6145, 8114]);
}

#[test]
fn half_of_the_one_chunk_nav2_mcap_keeps_its_first_messages() {
    // The case: a 50 % cut returned none of the 8197 messages.
    let bytes = std::fs::read(external(NAV2)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.mcap");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    assert_eq!(rec.message_count(), 5441);
    assert_eq!(
        warnings_of(&rec),
        [format!(
            "{}: truncated at byte 58: record (opcode 0x06) claims 362450 bytes, 252630 remain; kept the 5441 messages wholly inside the first 1965663 of its 2956827 uncompressed bytes",
            path.display()
        )]
    );
    assert_eq!(read_back(&rec).0.len(), 5441);
}

#[test]
fn a_cut_ros1_chunk_keeps_its_whole_messages_uncompressed_bz2_and_lz4() {
    for (compression, want) in [
        ("none", [0, 727, 2045, 4241, 6438, 8559]),
        ("bz2", [0, 0, 1206, 3845, 5139, 7701]),
        ("lz4", [0, 616, 1388, 3696, 6005, 8325]),
    ] {
        let chunk = ros1_chunk(example_bag_as(compression));
        assert_eq!(chunk.compression, compression);
        let kept = check_cuts(&chunk, &cuts_through(&chunk), ros1_warning(&chunk));
        assert_eq!(kept, want, "{compression}");
    }
}

#[test]
fn the_first_300000_bytes_of_example_bag_keep_their_messages() {
    // The case: `head -c 300000 example.bag` returned no message.
    let src = external(EXAMPLE_BAG);
    let bytes = std::fs::read(&src).unwrap();
    let chunk = ros1_chunk(bytes.clone());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("head.bag");
    std::fs::write(&path, &bytes[..300_000]).unwrap();
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let (kept, want) = expected(&chunk, 300_000 - chunk.data_at);
    assert_eq!(rec.message_count(), 3324);
    assert_eq!(want.len(), 3324);
    let (got, _) = read_back(&rec);
    assert!(got == want);
    let index_pos = {
        let at = bytes.windows(10).position(|s| s == b"index_pos=").unwrap() + 10;
        u64_at(&bytes, at)
    };
    assert_eq!(
        warnings_of(&rec),
        [
            format!(
                "{}: index section at byte {index_pos} unusable (it starts past the end of the file, which has 300000 bytes); the bag is scanned",
                path.display()
            ),
            ros1_warning(&chunk)(&path, 300_000, kept, want.len() as u64),
        ]
    );
    // The messages kept are the uncut bag's first ones, as it reads them.
    let full = ingest::open(&src, &OpenOptions::default()).unwrap();
    let first: Vec<_> = full
        .messages(&ReadFilter::all())
        .take(got.len())
        .map(|m| m.unwrap())
        .collect();
    let read: Vec<_> = rec
        .messages(&ReadFilter::all())
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(read, first);
}

#[test]
fn strict_opening_keeps_the_cut_chunk_too_and_verify_refuses_the_file() {
    let bytes = std::fs::read(external(NAV2)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.mcap");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let lenient = ingest::open(&path, &OpenOptions::default()).unwrap();
    let strict = ingest::open(&path, &OpenOptions { strict: true }).unwrap();
    assert_eq!(strict.message_count(), lenient.message_count());
    assert_eq!(
        strict.verify().unwrap_err().to_string(),
        format!(
            "{}: truncated at byte 58: record (opcode 0x06) claims 362450 bytes, 252630 remain",
            path.display()
        )
    );
}
