//! Interop with the Python peers: `rosbags` writes ROS 2 bags (`.db3`, `.db3` zstd per file and
//! per message, `.mcap` storage) and a ROS 1 bag (lz4 chunks), `mcap` writes a plain MCAP with an
//! attachment and a metadata record — joint states, rgb8 and 16UC1 images, camera info and TF —
//! and ours lists the same channels and counts and hands out the very same raw bytes, in order.
//!
//! The peers come from `tests/requirements.txt`, installed into `.venv` by `scripts/test`, which
//! exports `DUPLO_PYTHON`. A missing peer fails this test; it is never skipped.

mod common;
use common::hex;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use duplo_batch::ingest::{self, Format, OpenOptions, ReadFilter};
use serde_json::Value;
use sha2::{Digest, Sha256};

fn write_with_peers(dir: &Path) -> Value {
    common::peer_json("rosbags, mcap", "interop/write_recordings.py", &[dir])
}

#[test]
fn recordings_written_by_rosbags_and_mcap_read_to_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_with_peers(dir.path());
    let expect_format = [
        ("rosbag2_db3", Format::Rosbag2, "sqlite3"),
        ("rosbag2_mcap", Format::Rosbag2, "mcap"),
        ("rosbag2_zstd_file", Format::Rosbag2, "sqlite3"),
        ("rosbag2_zstd_message", Format::Rosbag2, "sqlite3"),
        ("rosbag1", Format::Rosbag1, "rosbag1"),
        ("mcap", Format::Mcap, "mcap"),
    ];
    let mut checked = 0;
    for (key, format, storage) in expect_format {
        let entry = &manifest[key];
        let path = PathBuf::from(entry["path"].as_str().unwrap());
        let rec = ingest::open(&path, &OpenOptions { strict: true })
            .unwrap_or_else(|e| panic!("{key}: {e}"));
        assert!(
            rec.warnings().is_empty(),
            "{key}: {:?}",
            rec.warnings().as_slice()
        );
        assert_eq!(
            (rec.format(), rec.info().storage.as_str()),
            (format, storage),
            "{key}"
        );
        let want: Vec<(String, i64, usize, String)> = entry["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| {
                (
                    m["topic"].as_str().unwrap().to_string(),
                    m["log_time_ns"].as_i64().unwrap(),
                    m["len"].as_u64().unwrap() as usize,
                    m["sha256"].as_str().unwrap().to_string(),
                )
            })
            .collect();
        let got: Vec<(String, i64, usize, String)> = rec
            .messages(&ReadFilter::all())
            .map(|m| m.unwrap())
            .map(|m| {
                (
                    rec.channels()[m.channel].topic.clone(),
                    m.log_time_ns,
                    m.data.len(),
                    hex(&Sha256::digest(&m.data)),
                )
            })
            .collect();
        assert_eq!(got, want, "{key}: messages");
        let mut counts: BTreeMap<String, u64> = BTreeMap::new();
        for (t, ..) in &want {
            *counts.entry(t.clone()).or_default() += 1;
        }
        let ours: BTreeMap<String, u64> = rec
            .channels()
            .iter()
            .map(|c| (c.topic.clone(), c.message_count))
            .collect();
        assert_eq!(ours, counts, "{key}: counts");
        for c in rec.channels() {
            let schema = c
                .schema
                .as_ref()
                .unwrap_or_else(|| panic!("{key} {}: no definition", c.topic));
            let (enc, ty) = if format == Format::Rosbag1 {
                ("ros1msg", c.message_type.clone())
            } else {
                ("ros2msg", c.message_type.clone())
            };
            assert_eq!(
                (schema.encoding.as_str(), schema.name.as_str()),
                (enc, ty.as_str()),
                "{key} {}",
                c.topic
            );
            assert_eq!(
                c.message_encoding,
                if format == Format::Rosbag1 {
                    "ros1"
                } else {
                    "cdr"
                }
            );
        }
        let js = rec.channels_on("/joint_states").next().unwrap();
        let want_type = if format == Format::Rosbag1 {
            "sensor_msgs/JointState"
        } else {
            "sensor_msgs/msg/JointState"
        };
        assert_eq!(js.message_type, want_type, "{key}");
        checked += 1;
    }
    let plain = ingest::open(
        manifest["mcap"]["path"].as_str().unwrap(),
        &OpenOptions::default(),
    )
    .unwrap();
    assert_eq!(plain.attachments().len(), 1);
    assert_eq!(
        (
            plain.attachments()[0].name.as_str(),
            plain.attachments()[0].data.as_slice()
        ),
        ("target.yaml", &b"blocks: []\n"[..])
    );
    assert_eq!(plain.metadata().len(), 1);
    assert_eq!(plain.metadata()[0].name, "duplo");
    assert_eq!(
        plain.metadata()[0].entries.get("robot").map(String::as_str),
        Some("ur5")
    );
    assert_eq!(
        (plain.info().library.as_str(), plain.info().profile.as_str()),
        ("python-mcap", "ros2")
    );
    assert_eq!(checked, 6);
}

/// `inspect --json` agrees with what the peer wrote (real binary).
#[test]
fn inspect_json_of_a_rosbags_ros1_bag() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_with_peers(dir.path());
    let path = manifest["rosbag1"]["path"].as_str().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
        .args(["inspect", "--json", path])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    let n = manifest["rosbag1"]["messages"].as_array().unwrap().len() as u64;
    assert_eq!(
        (r["format"].as_str(), r["messages"].as_u64()),
        (Some("rosbag1"), Some(n))
    );
    assert_eq!(r["compression"], serde_json::json!(["lz4"]));
}
