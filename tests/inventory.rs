//! Inventory of every recording-like file in the external fixture sets: each one is either
//! checked against rosbags (listed in its set's SUMMARY.rosbags.json, see
//! external_recordings.rs), or an edge case with its own assertion here, or broken — and every
//! broken one fails with exactly the one-line error listed below (as arrow-rs's bad_data.rs
//! does for Parquet). A new fixture that is in none of these lists fails the first test.

mod common;
use common::external;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
use serde_json::Value;

const SETS: [&str; 8] = [
    "rosbag2-test-bags",
    "rosbags-rs-all-types",
    "rosbagjs-fixtures",
    "rosbag2-bag-v2-ros1-bags",
    "webviz-fixtures",
    "evo-tf-bags",
    "fiducials-camera-bags",
    "robot-calibration-bags",
];

/// Broken fixtures and the exact error (after the path) each must give.
const BROKEN: [(&str, &str); 2] = [
    (
        "rosbagjs-fixtures/fixtures/empty-file.bag",
        "empty file, not a recording",
    ),
    (
        "rosbagjs-fixtures/fixtures/asci-file.txt",
        "not a recording (no MCAP magic, ROS 1 bag header, sqlite header or rosbag2 metadata)",
    ),
];

/// Readable fixtures that rosbags refuses, each asserted in its own test below.
const EDGE_CASES: [&str; 1] =
    ["webviz-fixtures/packages/webviz-core/public/fixtures/bag-with-empty-message-definition.bag"];

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// Files that are recordings or claim to be (sidecars, definitions and docs left out).
fn candidates(set: &str) -> Vec<String> {
    let root = external(set);
    let mut files = Vec::new();
    walk(&root, &mut files);
    let mut out: Vec<String> = files
        .into_iter()
        .filter(|p| !p.components().any(|c| c.as_os_str() == "_msgdefs"))
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            !(name.ends_with("-wal")
                || name.ends_with("-shm")
                || [
                    "SOURCE.md",
                    "LICENSE",
                    "SUMMARY.rosbags.json",
                    "metadata.yaml",
                ]
                .contains(&name.as_ref()))
        })
        .map(|p| format!("{set}/{}", p.strip_prefix(&root).unwrap().display()))
        .collect();
    out.sort();
    out
}

fn summarized(set: &str) -> BTreeSet<String> {
    let text = std::fs::read_to_string(external(&format!("{set}/SUMMARY.rosbags.json"))).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    v["bags"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| format!("{set}/{}", b["path"].as_str().unwrap()))
        .collect()
}

#[test]
fn every_fixture_file_is_accounted_for() {
    let mut unaccounted = Vec::new();
    let mut total = 0;
    for set in SETS {
        let listed = summarized(set);
        for f in candidates(set) {
            total += 1;
            let in_dir_listed = listed.iter().any(|l| f.starts_with(&format!("{l}/")));
            let known = listed.contains(&f)
                || in_dir_listed
                || BROKEN.iter().any(|(b, _)| *b == f)
                || EDGE_CASES.contains(&f.as_str());
            if !known {
                unaccounted.push(f);
            }
        }
    }
    println!("{total} fixture files, all accounted for");
    assert!(
        unaccounted.is_empty(),
        "fixtures without a test: {unaccounted:?}"
    );
}

#[test]
fn every_broken_fixture_fails_with_its_exact_message() {
    for (rel, message) in BROKEN {
        let path = external(rel);
        assert!(path.exists(), "{rel} listed as broken but missing");
        let err = ingest::open(&path, &OpenOptions::default())
            .err()
            .unwrap_or_else(|| panic!("{rel} opened"));
        assert_eq!(
            err.to_string(),
            format!("{}: {message}", path.display()),
            "{rel}"
        );
    }
}

/// webviz: a connection with an empty message_definition is listed, without schema, with its
/// md5sum, and its messages are handed out as stored.
#[test]
fn an_empty_message_definition_is_listed_without_schema() {
    let rec = ingest::open(external(EDGE_CASES[0]), &OpenOptions { strict: true }).unwrap();
    assert!(rec.warnings().is_empty());
    let status = rec
        .channels()
        .iter()
        .find(|c| c.message_type == "led_array_msgs/Status")
        .expect("the connection is listed");
    assert!(status.schema.is_none());
    assert_eq!(
        status.metadata.get("md5sum").map(String::as_str),
        Some("53a14e6cadee4d14930b099922d25397")
    );
    assert!(status.message_count > 0);
    let filter = ReadFilter {
        topics: vec![status.topic.clone()],
        ..ReadFilter::all()
    };
    // The messages are stored with 0 bytes, as the empty definition says they would be.
    let lens: Vec<usize> = rec
        .messages(&filter)
        .map(|m| m.unwrap().data.len())
        .collect();
    assert_eq!(lens, vec![0; status.message_count as usize]);
    assert_eq!(rec.message_count(), 14);
}

/// Every rosbag2 bag directory opens and holds exactly the messages of its files.
#[test]
fn every_bag_directory_is_the_sum_of_its_files() {
    let mut dirs = 0;
    for set in SETS {
        let listed = summarized(set);
        let mut files = Vec::new();
        walk(&external(set), &mut files);
        for meta in files
            .iter()
            .filter(|p| p.file_name().unwrap() == "metadata.yaml")
        {
            let dir = meta.parent().unwrap();
            let rec = ingest::open(dir, &OpenOptions::default()).unwrap_or_else(|e| panic!("{e}"));
            let mut sum = 0;
            for f in &rec.info().files {
                let one = ingest::open(f, &OpenOptions::default()).unwrap();
                sum += one.message_count();
            }
            assert_eq!(rec.message_count(), sum, "{}", dir.display());
            assert!(!listed.is_empty());
            dirs += 1;
        }
    }
    assert_eq!(dirs, 24);
}
