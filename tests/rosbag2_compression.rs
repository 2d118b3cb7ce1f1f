//! ROS 2 bags compressed with zstd, per file and per message, made in the test from rosbag2's
//! cdr_test bag: they read to the same messages as the uncompressed original.

use std::path::{Path, PathBuf};

use duplo_batch::ingest::{self, OpenOptions, RawMessage, ReadFilter};

fn cdr_test() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/external/rosbag2-test-bags/rosbag2_tests/resources/sqlite3/cdr_test")
}

fn messages(path: &Path) -> Vec<(String, RawMessage)> {
    let rec = ingest::open(path, &OpenOptions { strict: true }).unwrap();
    assert!(rec.warnings().is_empty());
    rec.messages(&ReadFilter::all())
        .map(|m| m.unwrap())
        .map(|m| (rec.channels()[m.channel].topic.clone(), m))
        .collect()
}

fn metadata(file: &str, mode: &str) -> String {
    let original = std::fs::read_to_string(cdr_test().join("metadata.yaml")).unwrap();
    original
        .replace("    - cdr_test_0.db3", &format!("    - {file}"))
        .replace("compression_format: \"\"", "compression_format: zstd")
        .replace(
            "compression_mode: \"\"",
            &format!("compression_mode: {mode}"),
        )
}

#[test]
fn a_file_compressed_bag_reads_like_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let db3 = std::fs::read(cdr_test().join("cdr_test_0.db3")).unwrap();
    std::fs::write(
        dir.path().join("cdr_test_0.db3.zstd"),
        zstd::bulk::compress(&db3, 3).unwrap(),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("metadata.yaml"),
        metadata("cdr_test_0.db3.zstd", "FILE"),
    )
    .unwrap();
    let rec = ingest::open(dir.path(), &OpenOptions::default()).unwrap();
    assert_eq!(rec.info().compression, vec!["zstd (file)".to_string()]);
    assert_eq!(
        rec.info().files,
        vec![dir.path().join("cdr_test_0.db3.zstd")]
    );
    let ours = format!("duplo-batch-{}-", std::process::id());
    let temps = || {
        std::fs::read_dir(std::env::temp_dir())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(&ours)
            })
            .count()
    };
    assert_eq!(temps(), 1, "one decompressed copy while open");
    drop(rec);
    assert_eq!(temps(), 0, "the copy is removed with the recording");
    let got = messages(dir.path());
    assert_eq!(got.len(), 7);
    assert_eq!(got, messages(&cdr_test()));
}

#[test]
fn a_message_compressed_bag_reads_like_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let db3 = dir.path().join("cdr_test_0.db3");
    std::fs::copy(cdr_test().join("cdr_test_0.db3"), &db3).unwrap();
    let conn = rusqlite::Connection::open(&db3).unwrap();
    let rows: Vec<(i64, Vec<u8>)> = conn
        .prepare("SELECT id, data FROM messages")
        .unwrap()
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
        .unwrap()
        .map(|r| r.unwrap())
        .collect();
    for (id, data) in rows {
        conn.execute(
            "UPDATE messages SET data = ?1 WHERE id = ?2",
            rusqlite::params![zstd::bulk::compress(&data, 3).unwrap(), id],
        )
        .unwrap();
    }
    drop(conn);
    std::fs::write(
        dir.path().join("metadata.yaml"),
        metadata("cdr_test_0.db3", "MESSAGE"),
    )
    .unwrap();
    let got = messages(dir.path());
    assert_eq!(got.len(), 7);
    assert_eq!(got, messages(&cdr_test()));
    // Opened as a single file (no metadata.yaml), the bytes are the stored, compressed ones.
    let raw = messages(&db3);
    assert_ne!(raw[0].1.data, got[0].1.data);
}

#[test]
fn an_unknown_compression_format_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        cdr_test().join("cdr_test_0.db3"),
        dir.path().join("cdr_test_0.db3"),
    )
    .unwrap();
    let meta = metadata("cdr_test_0.db3", "FILE")
        .replace("compression_format: zstd", "compression_format: lzma");
    std::fs::write(dir.path().join("metadata.yaml"), meta).unwrap();
    let err = ingest::open(dir.path(), &OpenOptions::default())
        .err()
        .unwrap();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: unknown compression_format \"lzma\"",
            dir.path().join("metadata.yaml").display()
        )
    );
}

#[test]
fn a_bag_directory_listing_a_missing_file_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("metadata.yaml"),
        metadata("cdr_test_0.db3", ""),
    )
    .unwrap();
    let err = ingest::open(dir.path(), &OpenOptions::default())
        .err()
        .unwrap();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: lists cdr_test_0.db3, which is not in the bag directory",
            dir.path().join("metadata.yaml").display()
        )
    );
}

/// Rows bigger than a page's byte budget are read one page after the other, none lost or
/// repeated, in (timestamp, id) order — ties in timestamp included.
#[test]
fn big_rows_are_paged_by_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let db3 = dir.path().join("big.db3");
    std::fs::copy(cdr_test().join("cdr_test_0.db3"), &db3).unwrap();
    let conn = rusqlite::Connection::open(&db3).unwrap();
    let row = |i: u8| vec![i; 3 << 20];
    for i in 0..7u8 {
        let t = 1_586_406_457_000_000_000i64 + i64::from(i / 2);
        conn.execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, ?2)",
            rusqlite::params![t, row(i)],
        )
        .unwrap();
    }
    drop(conn);
    let rec = ingest::open(&db3, &OpenOptions::default()).unwrap();
    let topic = rec
        .channels()
        .iter()
        .find(|c| c.source_id == 1)
        .unwrap()
        .topic
        .clone();
    let filter = ReadFilter {
        topics: vec![topic],
        start_ns: Some(1_586_406_457_000_000_000),
        end_ns: None,
    };
    let got: Vec<RawMessage> = rec.messages(&filter).map(|m| m.unwrap()).collect();
    assert_eq!(got.len(), 7);
    for (i, m) in got.iter().enumerate() {
        assert_eq!(m.data, row(i as u8), "row {i}");
    }
}
