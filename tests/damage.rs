//! Damaged recordings, made in the test from good ones: each damage is a one-line warning (or,
//! with `strict`, an error) naming the file and the byte offset, never a panic, and every
//! message before the damage is still read.

mod common;
use common::{N, external, good_mcap, payload};

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;

use duplo_batch::ingest::mcap_reader::RecordStream;
use duplo_batch::ingest::{self, IngestError, OpenOptions, RawMessage, ReadFilter, Recording};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};

fn write_temp(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn read(rec: &Recording) -> (Vec<RawMessage>, Vec<String>, Option<IngestError>) {
    let mut it = rec.messages(&ReadFilter::all());
    let mut out = Vec::new();
    let mut err = None;
    for m in &mut it {
        match m {
            Ok(m) => out.push(m),
            Err(e) => err = Some(e),
        }
    }
    let warnings = it
        .warnings()
        .as_slice()
        .iter()
        .map(|w| w.message.clone())
        .collect();
    (out, warnings, err)
}

fn indexes_of(messages: &[RawMessage]) -> Vec<u64> {
    messages
        .iter()
        .map(|m| ((m.log_time_ns - 1_000) / 10) as u64)
        .collect()
}

fn assert_payloads(messages: &[RawMessage]) {
    for m in messages {
        assert_eq!(m.data, payload(((m.log_time_ns - 1_000) / 10) as u64));
    }
}

/// Messages of chunk `k` as indexes 0..N.
fn in_chunk(chunks: &[mcap::records::ChunkIndex], k: usize) -> std::ops::Range<u64> {
    let c = &chunks[k];
    (c.message_start_time - 1_000) / 10..(c.message_end_time - 1_000) / 10 + 1
}

#[test]
fn truncated_mcap_keeps_every_message_before_the_damage() {
    let (bytes, chunks) = good_mcap(Some(Compression::Zstd));
    assert!(
        chunks.len() >= 4,
        "want several chunks, got {}",
        chunks.len()
    );
    let cut = chunks[3].chunk_start_offset as usize + 30;
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "cut.mcap", &bytes[..cut]);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let remain = cut - chunks[3].chunk_start_offset as usize - 9;
    assert_eq!(
        rec.warnings()
            .as_slice()
            .iter()
            .map(|w| w.message.clone())
            .collect::<Vec<_>>(),
        vec![format!(
            "{}: truncated at byte {}: record (opcode 0x06) claims {} bytes, {remain} remain; the rest of the file is not read",
            path.display(),
            chunks[3].chunk_start_offset,
            chunks[3].chunk_length - 9
        )]
    );
    let want: Vec<u64> = (0..in_chunk(&chunks, 2).end).collect();
    assert_eq!(rec.message_count(), want.len() as u64);
    let (messages, warnings, err) = read(&rec);
    assert!(err.is_none() && warnings.is_empty());
    assert_eq!(indexes_of(&messages), want);
    assert_payloads(&messages);
    assert_eq!(
        rec.attachments().len(),
        0,
        "the attachment was after the damage"
    );
}

#[test]
fn bad_magic_is_one_line() {
    let (mut bytes, _) = good_mcap(None);
    bytes[1] = b'X';
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "bad.mcap", &bytes);
    let err = ingest::open(&path, &OpenOptions::default()).err().unwrap();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: not a recording (no MCAP magic, ROS 1 bag header, sqlite header or rosbag2 metadata)",
            path.display()
        )
    );
    let mut stream = RecordStream::new(&path, &bytes, false);
    let err = stream.next_record().unwrap().err().unwrap();
    assert_eq!(
        err.to_string(),
        format!("{}: at byte 0: not an MCAP file: bad magic", path.display())
    );
    assert!(stream.next_record().is_none());
}

fn flip_in_chunk(bytes: &mut [u8], chunk: &mcap::records::ChunkIndex) {
    let at = (chunk.chunk_start_offset + chunk.chunk_length - 10) as usize;
    bytes[at] ^= 0xFF;
}

#[test]
fn chunk_crc_mismatch_skips_the_chunk_or_fails_when_strict() {
    let (mut bytes, chunks) = good_mcap(None);
    flip_in_chunk(&mut bytes, &chunks[2]);
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "crc.mcap", &bytes);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let (messages, warnings, err) = read(&rec);
    assert!(err.is_none());
    assert_eq!(warnings.len(), 1);
    let prefix = format!(
        "{}: chunk at byte {}: CRC mismatch (stored 0x",
        path.display(),
        chunks[2].chunk_start_offset
    );
    assert!(
        warnings[0].starts_with(&prefix) && warnings[0].ends_with("; chunk skipped"),
        "{}",
        warnings[0]
    );
    let skipped = in_chunk(&chunks, 2);
    let want: Vec<u64> = (0..N).filter(|i| !skipped.contains(i)).collect();
    assert_eq!(indexes_of(&messages), want);
    assert_payloads(&messages);

    let strict = ingest::open(&path, &OpenOptions { strict: true }).unwrap();
    let (messages, _, err) = read(&strict);
    assert!(
        matches!(err, Some(IngestError::BadChunkCrc { offset, .. }) if offset == chunks[2].chunk_start_offset),
        "{err:?}"
    );
    assert_eq!(
        indexes_of(&messages),
        (0..skipped.start).collect::<Vec<_>>()
    );

    // The streaming reader skips it too, and reports it.
    let mut stream = RecordStream::new(&path, &bytes, false);
    let mut n = 0;
    while let Some(r) = stream.next_record() {
        if matches!(r.unwrap().record, mcap::records::Record::Message { .. }) {
            n += 1;
        }
    }
    assert_eq!(n, want.len());
    assert_eq!(stream.warnings().len(), 1);
}

#[test]
fn a_record_length_that_lies_reads_as_truncation_without_allocating() {
    let (mut bytes, chunks) = good_mcap(Some(Compression::Lz4));
    let at = chunks[1].chunk_start_offset as usize + 1;
    bytes[at..at + 8].copy_from_slice(&(u64::MAX - 5).to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "len.mcap", &bytes);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let w = &rec.warnings().as_slice()[0].message;
    assert!(
        w.starts_with(&format!(
            "{}: truncated at byte {}: record (opcode 0x06) claims {} bytes",
            path.display(),
            chunks[1].chunk_start_offset,
            u64::MAX - 5
        )),
        "{w}"
    );
    let (messages, _, err) = read(&rec);
    assert!(err.is_none());
    assert_eq!(
        indexes_of(&messages),
        (0..in_chunk(&chunks, 0).end).collect::<Vec<_>>()
    );
}

#[test]
fn an_uncompressed_size_that_lies_skips_the_chunk() {
    let (mut bytes, chunks) = good_mcap(Some(Compression::Zstd));
    // Chunk body: start u64, end u64, uncompressed_size u64 ...
    let at = chunks[1].chunk_start_offset as usize + 9 + 16;
    bytes[at..at + 8].copy_from_slice(&(1u64 << 60).to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "size.mcap", &bytes);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let (messages, warnings, err) = read(&rec);
    assert!(err.is_none());
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].starts_with(&format!(
            "{}: at byte {}: chunk: zstd decompression failed: decompressed to only ",
            path.display(),
            chunks[1].chunk_start_offset
        )),
        "{}",
        warnings[0]
    );
    assert!(
        warnings[0].ends_with(&format!(
            "bytes, header claims {}; chunk skipped",
            1u64 << 60
        )),
        "{}",
        warnings[0]
    );
    let skipped = in_chunk(&chunks, 1);
    assert_eq!(
        indexes_of(&messages),
        (0..N).filter(|i| !skipped.contains(i)).collect::<Vec<_>>()
    );
}

#[test]
fn a_string_length_that_lies_skips_the_record() {
    // Unchunked: the channel records are outer records.
    let options = WriteOptions::new().use_chunks(false);
    let mut w = options.create(Cursor::new(Vec::new())).unwrap();
    let ch = w.add_channel(0, "/raw", "json", &BTreeMap::new()).unwrap();
    for i in 0..3u64 {
        w.write_to_known_channel(
            &MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: i,
                publish_time: i,
            },
            b"{}",
        )
        .unwrap();
    }
    w.finish().unwrap();
    let mut bytes = w.into_inner().into_inner();
    let topic_at = bytes.windows(4).position(|s| s == b"/raw").unwrap() - 4;
    bytes[topic_at..topic_at + 4].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "str.mcap", &bytes);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let warnings: Vec<&str> = rec
        .warnings()
        .as_slice()
        .iter()
        .map(|w| w.message.as_str())
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    let offset = topic_at - 13;
    assert_eq!(
        warnings[0],
        format!(
            // The channel body: ids (4), topic (4 + 4), encoding "json" (4 + 4), metadata (4):
            // 16 bytes after the topic's length.
            "{}: at byte {offset}: bad record (opcode 0x04): string claims 4294967280 bytes, 16 remain; record skipped",
            path.display()
        )
    );
    // The channel is still known from its copy in the summary section, so nothing is lost.
    assert_eq!(rec.channels().len(), 1);
    assert_eq!(
        rec.messages(&ReadFilter::all())
            .filter(|m| m.is_ok())
            .count(),
        3
    );
    let strict = ingest::open(&path, &OpenOptions { strict: true })
        .err()
        .unwrap();
    assert_eq!(
        strict.to_string(),
        format!(
            "{}: at byte {offset}: bad record (opcode 0x04): string claims 4294967280 bytes, 16 remain",
            path.display()
        )
    );
}

#[test]
fn unknown_compression_skips_the_chunk_or_fails_when_strict() {
    let (mut bytes, chunks) = good_mcap(Some(Compression::Zstd));
    let start = chunks[0].chunk_start_offset as usize;
    let name_at = start
        + bytes[start..]
            .windows(4)
            .position(|s| s == b"zstd")
            .unwrap();
    bytes[name_at..name_at + 4].copy_from_slice(b"zzzz");
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "comp.mcap", &bytes);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let (messages, warnings, err) = read(&rec);
    assert!(err.is_none());
    assert_eq!(
        warnings,
        vec![format!(
            "{}: chunk at byte {start}: unknown compression \"zzzz\"; chunk skipped",
            path.display()
        )]
    );
    assert_eq!(
        indexes_of(&messages),
        (in_chunk(&chunks, 0).end..N).collect::<Vec<_>>()
    );
    let strict = ingest::open(&path, &OpenOptions { strict: true }).unwrap();
    let (_, _, err) = read(&strict);
    assert!(
        matches!(err, Some(IngestError::UnknownCompression { ref compression, .. }) if compression == "zzzz"),
        "{err:?}"
    );
}

/// Random single-byte damage anywhere in a small file never panics (a cheap fuzz pass).
#[test]
fn every_single_byte_damage_is_survived() {
    let (bytes, _) = good_mcap(Some(Compression::Lz4));
    let dir = tempfile::tempdir().unwrap();
    let step = (bytes.len() / 300).max(1);
    for at in (0..bytes.len()).step_by(step) {
        let mut b = bytes.clone();
        b[at] = b[at].wrapping_add(0x5A);
        let path = write_temp(&dir, "fuzz.mcap", &b);
        if let Ok(rec) = ingest::open(&path, &OpenOptions::default()) {
            let _ = rec.messages(&ReadFilter::all()).count();
        }
        let mut stream = RecordStream::new(&path, &b, false);
        while stream.next_record().is_some() {}
        let truncated = write_temp(&dir, "cut.mcap", &bytes[..at]);
        if let Ok(rec) = ingest::open(&truncated, &OpenOptions::default()) {
            assert!(rec.messages(&ReadFilter::all()).all(|m| m.is_ok()));
        }
    }
}

#[test]
fn ros1_bag_without_index_is_scanned_to_the_same_messages() {
    let src = external("rosbagjs-fixtures/fixtures/example-bz2.bag");
    let mut bytes = std::fs::read(&src).unwrap();
    let at = bytes.windows(10).position(|s| s == b"index_pos=").unwrap() + 10;
    bytes[at..at + 8].copy_from_slice(&0u64.to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "noindex.bag", &bytes);
    let scanned = ingest::open(&path, &OpenOptions::default()).unwrap();
    let indexed = ingest::open(&src, &OpenOptions::default()).unwrap();
    assert!(indexed.info().indexed && !scanned.info().indexed);
    assert!(scanned.warnings().is_empty());
    assert_eq!(scanned.channels(), indexed.channels());
    let all = |r: &Recording| {
        r.messages(&ReadFilter::all())
            .map(|m| m.unwrap())
            .collect::<Vec<_>>()
    };
    assert_eq!(all(&scanned), all(&indexed));
}

#[test]
fn truncated_ros1_bag_keeps_the_chunks_before_the_damage() {
    let src = external("rosbagjs-fixtures/fixtures/example-unsorted-chunks.bag");
    let bytes = std::fs::read(&src).unwrap();
    let full = ingest::open(&src, &OpenOptions::default()).unwrap();
    let chunk_at = ros1_records(&bytes, 0x05);
    assert_eq!(chunk_at.len(), 3, "three chunk records");
    let cut = chunk_at[2] + 40;
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "cut.bag", &bytes[..cut]);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let warnings: Vec<&str> = rec
        .warnings()
        .as_slice()
        .iter()
        .map(|w| w.message.as_str())
        .collect();
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(
        warnings[0].starts_with(&format!("{}: index section at byte ", path.display()))
            && warnings[0].ends_with(&format!("unusable (it starts past the end of the file, which has {cut} bytes); the bag is scanned")),
        "{}",
        warnings[0]
    );
    assert!(
        warnings[1].starts_with(&format!(
            "{}: truncated at byte {}: record ",
            path.display(),
            chunk_at[2]
        )),
        "{}",
        warnings[1]
    );
    assert_eq!(rec.message_count(), 2);
    let got: Vec<_> = rec
        .messages(&ReadFilter::all())
        .map(|m| m.unwrap())
        .collect();
    let want: Vec<_> = full
        .messages(&ReadFilter::all())
        .map(|m| m.unwrap())
        .filter(|m| got.iter().any(|g| g.log_time_ns == m.log_time_ns))
        .collect();
    assert_eq!(got, want);
}

#[test]
fn ros1_length_fields_that_lie_do_not_panic() {
    let src = external("rosbagjs-fixtures/fixtures/example-lz4.bag");
    let bytes = std::fs::read(&src).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let step = (bytes.len() / 200).max(1);
    for at in (13..bytes.len()).step_by(step) {
        let mut b = bytes.clone();
        let end = (at + 4).min(b.len());
        for x in &mut b[at..end] {
            *x = 0xFF;
        }
        let path = write_temp(&dir, "lie.bag", &b);
        if let Ok(rec) = ingest::open(&path, &OpenOptions::default()) {
            let _ = rec.messages(&ReadFilter::all()).count();
        }
    }
}

/// Offsets of the top-level ROS 1 records with opcode `op` (a test-side walker).
fn ros1_records(b: &[u8], op: u8) -> Vec<usize> {
    let u32_at = |at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    let mut out = Vec::new();
    let mut pos = 13;
    while pos + 4 <= b.len() {
        let h = u32_at(pos);
        let header = &b[pos + 4..pos + 4 + h];
        let d = u32_at(pos + 4 + h);
        if header.windows(4).any(|w| w == [b'o', b'p', b'=', op]) {
            out.push(pos);
        }
        pos += 8 + h + d;
    }
    out
}

/// Chunks a filter cannot select (other topics, other times) are not even loaded: a CRC
/// mismatch in one of them goes unseen by such a read.
#[test]
fn a_filter_does_not_load_chunks_it_cannot_select() {
    let mut w = WriteOptions::new()
        .compression(None)
        .chunk_size(Some(1024))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let schema = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
        .unwrap();
    let a = w
        .add_channel(schema, "/a", "cdr", &BTreeMap::new())
        .unwrap();
    let b = w
        .add_channel(schema, "/b", "cdr", &BTreeMap::new())
        .unwrap();
    for i in 0..N {
        let channel_id = if i < N / 2 { a } else { b };
        w.write_to_known_channel(
            &MessageHeader {
                channel_id,
                sequence: 0,
                log_time: 1_000 + i * 10,
                publish_time: 0,
            },
            &payload(i),
        )
        .unwrap();
    }
    let chunks = w.finish().unwrap().chunk_indexes.clone();
    let mut bytes = w.into_inner().into_inner();
    let last = chunks.last().unwrap().clone();
    flip_in_chunk(&mut bytes, &last);
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "filter.mcap", &bytes);
    let rec = ingest::open(&path, &OpenOptions { strict: true }).unwrap();
    let only_a = ReadFilter {
        topics: vec!["/a".into()],
        ..ReadFilter::all()
    };
    let got: Vec<_> = rec.messages(&only_a).collect::<Result<_, _>>().unwrap();
    assert_eq!(got.len() as u64, N / 2);
    let early = ReadFilter {
        end_ns: Some(last.message_start_time as i64),
        ..ReadFilter::all()
    };
    assert!(rec.messages(&early).all(|m| m.is_ok()));
    assert!(
        rec.messages(&ReadFilter::all()).any(|m| m.is_err()),
        "the damaged chunk is read when selected"
    );
}

/// A chunk-info record whose count disagrees with the index records makes the index
/// unusable: a warning says so, the bag is scanned, and nothing is lost.
#[test]
fn a_ros1_index_that_disagrees_is_not_trusted() {
    let src = external("rosbagjs-fixtures/fixtures/example-unsorted-chunks.bag");
    let mut bytes = std::fs::read(&src).unwrap();
    let infos = ros1_records(&bytes, 0x06);
    assert_eq!(infos.len(), 3);
    // Chunk info data is (conn u32, count u32) pairs, at the end of the record.
    let header_len = u32::from_le_bytes(bytes[infos[0]..infos[0] + 4].try_into().unwrap()) as usize;
    let count_at = infos[0] + 4 + header_len + 4 + 4;
    bytes[count_at..count_at + 4].copy_from_slice(&7u32.to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "badindex.bag", &bytes);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    assert!(!rec.info().indexed);
    let w = &rec.warnings().as_slice()[0].message;
    assert!(
        w.starts_with(&format!("{}: index section at byte ", path.display()))
            && w.contains("chunk info lists 7 messages, its index records 1"),
        "{w}"
    );
    assert_eq!(rec.message_count(), 3);
}

/// Regression (found by fuzz/open_recording): a string length that lies in the header made
/// the mcap crate reserve the claimed 4 GiB before reading. It is now checked first.
#[test]
fn a_header_string_length_that_lies_is_refused_before_parsing() {
    let (mut bytes, _) = good_mcap(None);
    // Header record at byte 8: opcode, u64 length, then the profile string's u32 length.
    bytes[17..21].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = write_temp(&dir, "header.mcap", &bytes);
    let mut stream = RecordStream::new(&path, &bytes, true);
    let err = stream.next_record().unwrap().err().unwrap();
    assert!(
        err.to_string().starts_with(&format!(
            "{}: at byte 8: bad record (opcode 0x01): string claims 4294967280 bytes, ",
            path.display()
        )),
        "{err}"
    );
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    assert_eq!(rec.message_count(), N, "only the header is lost");
}
