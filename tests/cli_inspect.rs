//! `duplo-batch inspect` run as the real binary on recordings from `../shared/external/`.

mod common;
use common::{N, external, good_mcap, stderr};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn inspect(args: &[&str], log: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
        .arg("inspect")
        .args(args)
        .arg(log)
        .output()
        .expect("binary runs")
}

fn inspect_json(log: &Path) -> Value {
    let out = inspect(&["--json"], log);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

fn topic<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["topic"] == name)
        .unwrap_or_else(|| panic!("no topic {name}"))
}

#[test]
fn json_of_an_mcap_bag_gives_the_upstream_facts() {
    // rosbag2's cdr_test: 7 messages, start 1586406456763032325, duration 151137181 ns.
    let r = inspect_json(&external(
        "rosbag2-test-bags/rosbag2_tests/resources/mcap/cdr_test/cdr_test_0.mcap",
    ));
    assert_eq!(r["format"], "mcap");
    assert_eq!(r["messages"], 7);
    assert_eq!(r["start_ns"], 1_586_406_456_763_032_325i64);
    assert_eq!(r["end_ns"], 1_586_406_456_914_169_506i64);
    assert_eq!(r["duration_ns"], 151_137_181);
    let t = topic(&r, "/test_topic");
    assert_eq!(
        (
            t["type"].as_str(),
            t["encoding"].as_str(),
            t["count"].as_u64()
        ),
        (Some("test_msgs/msg/BasicTypes"), Some("cdr"), Some(3))
    );
    assert_eq!(topic(&r, "/array_topic")["count"], 4);
    assert_eq!(r["compression"], serde_json::json!(["none"]));
}

#[test]
fn json_of_a_zstd_mcap_lists_compression_and_every_topic() {
    let r = inspect_json(&external("evo-tf-bags/test/data/nav2_turtlebot.mcap"));
    assert_eq!(r["messages"], 8197);
    assert_eq!(r["compression"], serde_json::json!(["zstd"]));
    let sum: u64 = r["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["count"].as_u64().unwrap())
        .sum();
    assert_eq!(sum, 8197);
}

#[test]
fn text_report_names_format_topics_and_counts() {
    let out = inspect(
        &[],
        &external("rosbag2-test-bags/rosbag2_tests/resources/mcap/cdr_test/cdr_test_0.mcap"),
    );
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Format:       mcap"), "{text}");
    assert!(text.contains("Messages:     7"), "{text}");
    assert!(
        text.contains("Start:        2020-04-09 04:27:36.763032325 UTC"),
        "{text}"
    );
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("/array_topic"))
        .expect("topic line");
    assert!(
        line.contains("test_msgs/msg/Arrays") && line.contains("4 msgs"),
        "{line}"
    );
}

#[test]
fn a_file_that_is_no_recording_exits_2_with_one_line() {
    let log = external("rosbagjs-fixtures/fixtures/asci-file.txt");
    let out = inspect(&["--json"], &log);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err,
        format!(
            "error: {}: not a recording (no MCAP magic, ROS 1 bag header, sqlite header or rosbag2 metadata)\n",
            log.display()
        )
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn an_empty_file_and_a_missing_file_exit_2() {
    let empty = external("rosbagjs-fixtures/fixtures/empty-file.bag");
    let out = inspect(&[], &empty);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        String::from_utf8(out.stderr).unwrap(),
        format!("error: {}: empty file, not a recording\n", empty.display())
    );
    let out = inspect(&[], Path::new("/nonexistent/run.mcap"));
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn json_of_a_ros2_db3_bag_directory() {
    let r = inspect_json(&external(
        "rosbag2-test-bags/rosbag2_py/test/resources/sqlite3/talker",
    ));
    assert_eq!(r["format"], "rosbag2");
    assert_eq!(r["storage"], "sqlite3");
    assert_eq!(r["messages"], 20);
    assert_eq!(topic(&r, "/topic")["type"], "std_msgs/msg/String");
    assert_eq!(topic(&r, "/topic")["count"], 10);
    assert_eq!(topic(&r, "/parameter_events")["count"], 0);
}

#[test]
fn json_of_a_ros1_bag_with_lz4_chunks() {
    let r = inspect_json(&external("rosbagjs-fixtures/fixtures/example-lz4.bag"));
    assert_eq!(r["format"], "rosbag1");
    assert_eq!(r["messages"], 8647);
    assert_eq!(r["start_ns"], 1_396_293_887_844_783_943i64);
    assert_eq!(r["end_ns"], 1_396_293_909_544_870_199i64);
    assert_eq!(r["compression"], serde_json::json!(["lz4"]));
    let tf = topic(&r, "/tf");
    assert_eq!(
        (
            tf["type"].as_str(),
            tf["encoding"].as_str(),
            tf["count"].as_u64()
        ),
        (Some("tf/tfMessage"), Some("ros1"), Some(2688))
    );
}

// ---- `inspect --strict` reads every chunk ----

/// Where the records of the chunk record at `chunk` start (the compression name is `name`).
fn records_at(chunk: u64, name: &str) -> usize {
    chunk as usize + 9 + 8 + 8 + 8 + 4 + 4 + name.len() + 8
}

fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn strict_finds_a_chunk_whose_crc_does_not_match() {
    let (mut bytes, chunks) = good_mcap(None);
    let c = &chunks[2];
    let end = (c.chunk_start_offset + c.chunk_length) as usize;
    bytes[end - 10] ^= 0xff;
    let records = &bytes[records_at(c.chunk_start_offset, "")..end];
    let computed = crc32fast::hash(records);
    let at = c.chunk_start_offset as usize + 9 + 24;
    let stored = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let dir = tempfile::tempdir().unwrap();
    let log = write(&dir, "flipped.mcap", &bytes);
    // The summary is whole, so the report is made without reading the chunk.
    let out = inspect(&[], &log);
    assert_eq!((out.status.code(), stderr(&out)), (Some(0), String::new()));
    let out = inspect(&["--strict"], &log);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: chunk at byte {}: CRC mismatch (stored {stored:#010x}, computed {computed:#010x})\n",
            log.display(),
            c.chunk_start_offset
        )
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn strict_finds_a_chunk_that_does_not_decompress_to_its_size() {
    let (mut bytes, chunks) = good_mcap(Some(mcap::Compression::Zstd));
    let c = &chunks[1];
    let at = c.chunk_start_offset as usize + 9 + 16;
    let size = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
    bytes[at..at + 8].copy_from_slice(&(size + 7).to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let log = write(&dir, "size.mcap", &bytes);
    assert_eq!(inspect(&[], &log).status.code(), Some(0));
    let out = inspect(&["--strict", "--json"], &log);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: at byte {}: chunk: zstd decompression failed: decompressed to only {size} bytes, header claims {}\n",
            log.display(),
            c.chunk_start_offset,
            size + 7
        )
    );
}

#[test]
fn strict_finds_counts_that_differ_from_the_index() {
    // The first message of the first chunk moved from /a to /b; its CRC is dropped (0: none).
    let (mut bytes, chunks) = good_mcap(None);
    let c = &chunks[0];
    let crc_at = c.chunk_start_offset as usize + 9 + 24;
    bytes[crc_at..crc_at + 4].copy_from_slice(&0u32.to_le_bytes());
    let mut at = records_at(c.chunk_start_offset, "");
    while bytes[at] != 0x05 {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    let channel = u16::from_le_bytes([bytes[at + 9], bytes[at + 10]]);
    bytes[at + 9..at + 11].copy_from_slice(&(channel + 1).to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let log = write(&dir, "moved.mcap", &bytes);
    assert_eq!(inspect(&[], &log).status.code(), Some(0));
    let out = inspect(&["--strict"], &log);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: topic /a: the index lists {} messages, the chunks hold {}\n",
            log.display(),
            N / 2,
            N / 2 - 1
        )
    );
}

#[test]
fn strict_refuses_a_truncated_file_that_plain_inspect_reports_with_a_warning() {
    let bytes = std::fs::read(external("evo-tf-bags/test/data/nav2_turtlebot.mcap")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let log = write(&dir, "half.mcap", &bytes[..bytes.len() / 2]);
    let out = inspect(&[], &log);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        stderr(&out).starts_with(&format!(
            "warning: {}: truncated at byte 58: record (opcode 0x06) claims 362450 bytes, 252630 remain; kept the ",
            log.display()
        )),
        "{}",
        stderr(&out)
    );
    let out = inspect(&["--strict"], &log);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: truncated at byte 58: record (opcode 0x06) claims 362450 bytes, 252630 remain\n",
            log.display()
        )
    );
    let bag = std::fs::read(external("rosbagjs-fixtures/fixtures/example-lz4.bag")).unwrap();
    let log = write(&dir, "head.bag", &bag[..200_000]);
    let out = inspect(&["--strict"], &log);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "error: {}: truncated at byte 4117: record data claims 216940 bytes, 195835 remain\n",
            log.display()
        )
    );
}

#[test]
fn strict_passes_whole_recordings_of_every_format() {
    for rel in [
        "evo-tf-bags/test/data/nav2_turtlebot.mcap",
        "rosbagjs-fixtures/fixtures/example-lz4.bag",
        "rosbagjs-fixtures/fixtures/example-bz2.bag",
        "rosbag2-test-bags/rosbag2_py/test/resources/sqlite3/talker",
    ] {
        let out = inspect(&["--strict"], &external(rel));
        assert_eq!(
            (out.status.code(), stderr(&out)),
            (Some(0), String::new()),
            "{rel}"
        );
    }
}
