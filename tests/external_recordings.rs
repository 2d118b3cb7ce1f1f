//! Every recording of the external fixture sets (`../shared/external/*/`) opens through
//! `ingest::open` and agrees with what the Python `rosbags` package read from it
//! (`SUMMARY.rosbags.json`: message count, start and exclusive end time, connections with topic,
//! type and count, and for some topics the first messages' log time, raw length and raw sha256)
//! and with the facts the SOURCE.md files give.

mod common;
use common::{external, hex};

use std::collections::BTreeMap;

use duplo_batch::ingest::{self, Format, OpenOptions, ReadFilter, Recording};
use serde_json::Value;
use sha2::{Digest, Sha256};

/// rosbags writes ROS 1 types ROS 2 style (`pkg/msg/Type`).
fn ros2_style(t: &str) -> String {
    match t.split_once('/') {
        Some((pkg, name)) if !name.contains('/') => format!("{pkg}/msg/{name}"),
        _ => t.to_string(),
    }
}

type Conn = (String, String, u64);

fn connections_of(rec: &Recording) -> Vec<Conn> {
    let ros1 = rec.format() == Format::Rosbag1;
    let mut v: Vec<Conn> = rec
        .channels()
        .iter()
        .map(|c| {
            let t = if ros1 {
                ros2_style(&c.message_type)
            } else {
                c.message_type.clone()
            };
            (c.topic.clone(), t, c.message_count)
        })
        .collect();
    v.sort();
    v
}

fn expected_connections(bag: &Value) -> Vec<Conn> {
    let mut v: Vec<Conn> = bag["connections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["topic"].as_str().unwrap().to_string(),
                c["msgtype"].as_str().unwrap().to_string(),
                c["msgcount"].as_u64().unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Reads every message: counts per channel must equal the listing, times must not go back.
/// Per topic, the first messages as (log time, raw length, raw sha256).
type FirstMessages = BTreeMap<String, Vec<(i64, usize, String)>>;

fn read_all(rec: &Recording) -> Result<FirstMessages, String> {
    let mut per_channel = vec![0u64; rec.channels().len()];
    let mut first = FirstMessages::new();
    let mut last = i64::MIN;
    let mut messages = rec.messages(&ReadFilter::all());
    for m in &mut messages {
        let m = m.map_err(|e| e.to_string())?;
        if m.log_time_ns < last {
            return Err(format!(
                "log time went back from {last} to {}",
                m.log_time_ns
            ));
        }
        last = m.log_time_ns;
        per_channel[m.channel] += 1;
        let topic = rec.channels()[m.channel].topic.clone();
        let list = first.entry(topic).or_default();
        if list.len() < 64 {
            list.push((m.log_time_ns, m.data.len(), hex(&Sha256::digest(&m.data))));
        }
    }
    if !messages.warnings().is_empty() {
        return Err(format!(
            "warnings while reading: {:?}",
            messages.warnings().as_slice()
        ));
    }
    for (c, n) in rec.channels().iter().zip(&per_channel) {
        if c.message_count != *n {
            return Err(format!(
                "{}: listed {} messages, read {n}",
                c.topic, c.message_count
            ));
        }
    }
    Ok(first)
}

fn check_bag(set: &str, bag: &Value) -> Result<Format, String> {
    let rel = bag["path"].as_str().unwrap();
    let path = external(&format!("{set}/{rel}"));
    let rec = ingest::open(&path, &OpenOptions { strict: true }).map_err(|e| e.to_string())?;
    if !rec.warnings().is_empty() {
        return Err(format!("warnings: {:?}", rec.warnings().as_slice()));
    }
    if rec.message_count() != bag["message_count"].as_u64().unwrap() {
        return Err(format!(
            "message count {} != {}",
            rec.message_count(),
            bag["message_count"]
        ));
    }
    let start = known_start(rel).or(bag["start_time_ns"].as_i64());
    let end = bag["end_time_ns"].as_i64();
    if rec.start_ns() != start || rec.end_ns().map(|e| e + 1) != end {
        return Err(format!(
            "times {:?}..{:?} != {start:?}..{end:?} (exclusive)",
            rec.start_ns(),
            rec.end_ns()
        ));
    }
    let (got, want) = (connections_of(&rec), expected_connections(bag));
    if got != want {
        return Err(format!("connections differ:\n got {got:?}\nwant {want:?}"));
    }
    let first = read_all(&rec)?;
    if let Some(decoded) = bag["decoded"].as_object() {
        for (topic, msgs) in decoded {
            let ours = first.get(topic).cloned().unwrap_or_default();
            for (i, m) in msgs.as_array().unwrap().iter().enumerate() {
                let want = (
                    m["log_time_ns"].as_i64().unwrap(),
                    m["raw_len"].as_u64().unwrap() as usize,
                    m["raw_sha256"].as_str().unwrap().to_string(),
                );
                if ours.get(i) != Some(&want) {
                    return Err(format!(
                        "{topic} message {i}: ours {:?}, rosbags {want:?}",
                        ours.get(i)
                    ));
                }
            }
        }
    }
    Ok(rec.format())
}

/// Where we and rosbags disagree, and why we are right. rosbag2's rewriter_a MCAP holds a
/// message at log time 0 (as does its `.db3` twin, where rosbags agrees), but its Statistics
/// record says 1000000 (its writer took 0 for "unset"); rosbags reports the statistics.
fn known_start(rel: &str) -> Option<i64> {
    rel.ends_with("mcap/convert_a/rewriter_a_0.mcap")
        .then_some(0)
        .or(rel
            .ends_with("mcap/rewriter_a/rewriter_a_0.mcap")
            .then_some(0))
}

#[test]
fn rewriter_a_statistics_start_is_stale() {
    let rec = ingest::open(
        external(
            "rosbag2-test-bags/rosbag2_transport/test/resources/mcap/rewriter_a/rewriter_a_0.mcap",
        ),
        &OpenOptions::default(),
    )
    .unwrap();
    let stats = rec.mcap_summary().and_then(|s| s.stats.clone()).unwrap();
    assert_eq!(stats.message_start_time, 1_000_000);
    let first = rec.messages(&ReadFilter::all()).next().unwrap().unwrap();
    assert_eq!(first.log_time_ns, 0);
    assert_eq!(rec.start_ns(), Some(0));
}

/// Checks every bag of a set's SUMMARY.rosbags.json; returns how many of each format.
fn check_set(set: &str) -> BTreeMap<&'static str, usize> {
    let text = std::fs::read_to_string(external(&format!("{set}/SUMMARY.rosbags.json"))).unwrap();
    let summary: Value = serde_json::from_str(&text).unwrap();
    let bags = summary["bags"].as_array().unwrap();
    let mut failures = Vec::new();
    let mut formats = BTreeMap::new();
    for bag in bags {
        match check_bag(set, bag) {
            Ok(f) => *formats.entry(f.name()).or_default() += 1,
            Err(e) => failures.push(format!("{set}/{}: {e}", bag["path"].as_str().unwrap())),
        }
    }
    println!(
        "{set}: {}/{} recordings agree with rosbags ({formats:?})",
        bags.len() - failures.len(),
        bags.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    formats
}

#[test]
fn rosbag2_test_bags_agree_with_rosbags() {
    let f = check_set("rosbag2-test-bags");
    assert_eq!((f.get("mcap"), f.get("rosbag2")), (Some(&20), Some(&19)));
}

#[test]
fn rosbags_rs_all_types_agree_with_rosbags() {
    let f = check_set("rosbags-rs-all-types");
    assert_eq!(f.get("rosbag2"), Some(&2));
}

#[test]
fn evo_tf_bags_agree_with_rosbags() {
    check_set("evo-tf-bags");
}

#[test]
fn rosbagjs_fixtures_agree_with_rosbags() {
    let f = check_set("rosbagjs-fixtures");
    assert_eq!(f.get("rosbag1"), Some(&5));
}

#[test]
fn rosbag2_bag_v2_ros1_bags_agree_with_rosbags() {
    check_set("rosbag2-bag-v2-ros1-bags");
}

#[test]
fn webviz_fixtures_agree_with_rosbags() {
    check_set("webviz-fixtures");
}

#[test]
fn fiducials_camera_bags_agree_with_rosbags() {
    check_set("fiducials-camera-bags");
}

#[test]
fn robot_calibration_bags_agree_with_rosbags() {
    check_set("robot-calibration-bags");
}

/// SOURCE.md facts: cdr_test in both storages, 7 messages with upstream's start and duration;
/// the older db3 layout carries no definitions, the new one and MCAP do.
#[test]
fn rosbag2_source_facts_hold() {
    for storage in ["sqlite3", "mcap"] {
        let rec = ingest::open(
            external(&format!(
                "rosbag2-test-bags/rosbag2_tests/resources/{storage}/cdr_test"
            )),
            &OpenOptions::default(),
        )
        .unwrap();
        assert_eq!(rec.format(), Format::Rosbag2);
        assert_eq!(rec.info().storage, storage);
        assert_eq!(rec.message_count(), 7);
        assert_eq!(rec.start_ns(), Some(1_586_406_456_763_032_325));
        assert_eq!(rec.end_ns(), Some(1_586_406_456_763_032_325 + 151_137_181));
        let basic = rec.channels_on("/test_topic").next().unwrap();
        assert_eq!(
            (basic.message_type.as_str(), basic.message_count),
            ("test_msgs/msg/BasicTypes", 3)
        );
        let schema = basic.schema.as_ref().expect("cdr_test carries definitions");
        assert_eq!(schema.encoding, "ros2msg");
        assert!(String::from_utf8_lossy(&schema.data).contains("int32 int32_value"));
    }
    let old = ingest::open(external("rosbag2-test-bags/rosbag2_transport/test/resources/sqlite3/rewriter_a/rewriter_a_0.db3"), &OpenOptions::default()).unwrap();
    assert!(
        old.channels().iter().all(|c| c.schema.is_none()),
        "old layout: no schema"
    );
    let wrong = ingest::open(
        external("rosbag2-test-bags/rosbag2_tests/resources/sqlite3/wrong_rmw_test"),
        &OpenOptions::default(),
    )
    .unwrap();
    assert!(
        wrong
            .channels()
            .iter()
            .all(|c| c.message_encoding == "wrong_format")
    );
    // A metadata.yaml path stands for its bag directory.
    let via_yaml = ingest::open(
        external("rosbag2-test-bags/rosbag2_tests/resources/sqlite3/cdr_test/metadata.yaml"),
        &OpenOptions::default(),
    )
    .unwrap();
    assert_eq!(
        (via_yaml.format(), via_yaml.message_count()),
        (Format::Rosbag2, 7)
    );
    // test_bag_for_seek's MCAP names its type without /msg/.
    let seek = ingest::open(
        external("rosbag2-test-bags/rosbag2_transport/test/resources/mcap/test_bag_for_seek"),
        &OpenOptions::default(),
    )
    .unwrap();
    assert_eq!(seek.channels()[0].message_type, "test_msgs/BasicTypes");
}

/// A multi-file bag directory is the union of its files, merged in log-time order.
#[test]
fn a_split_bag_reads_as_one() {
    for storage in ["sqlite3", "mcap"] {
        let dir = external(&format!(
            "rosbag2-test-bags/rosbag2_py/test/resources/{storage}/wbag"
        ));
        let rec = ingest::open(&dir, &OpenOptions::default()).unwrap();
        assert_eq!(rec.info().files.len(), 5);
        assert_eq!(rec.message_count(), 1246 + 1240 + 1240 + 1240 + 1108);
        assert_eq!(rec.channels().len(), 8);
        let times: Vec<i64> = rec
            .messages(&ReadFilter::all())
            .map(|m| m.unwrap().log_time_ns)
            .collect();
        assert_eq!(times.len(), 6074);
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
        let one = ReadFilter {
            topics: vec!["AAA".into()],
            start_ns: Some(1500),
            end_ns: Some(2500),
        };
        let got: Vec<_> = rec.messages(&one).map(|m| m.unwrap()).collect();
        assert!(!got.is_empty());
        assert!(
            got.iter().all(|m| rec.channels()[m.channel].topic == "AAA"
                && (1500..2500).contains(&m.log_time_ns))
        );
    }
}

/// The known edge case of rosbags-rs: the Image claims 640x480 rgb8 but carries 30 bytes; the
/// container hands out exactly the bytes stored.
#[test]
fn the_undersized_image_is_handed_out_as_stored() {
    let rec = ingest::open(
        external("rosbags-rs-all-types/tests/test_bags/test_bag_mcap"),
        &OpenOptions::default(),
    )
    .unwrap();
    let filter = ReadFilter {
        topics: vec!["/test/sensor_msgs/image".into()],
        ..ReadFilter::all()
    };
    let msgs: Vec<_> = rec.messages(&filter).map(|m| m.unwrap()).collect();
    assert_eq!(msgs.len(), 2);
    assert!(
        msgs.iter().all(|m| m.data.len() < 200),
        "{:?}",
        msgs.iter().map(|m| m.data.len()).collect::<Vec<_>>()
    );
}

type Fingerprint = Vec<(i64, String, String)>;

/// Every message as (log time, topic, sha256 of the raw bytes), sorted.
fn fingerprint(rec: &Recording) -> Fingerprint {
    let mut v: Fingerprint = rec
        .messages(&ReadFilter::all())
        .map(|m| m.unwrap())
        .map(|m| {
            (
                m.log_time_ns,
                rec.channels()[m.channel].topic.clone(),
                hex(&Sha256::digest(&m.data)),
            )
        })
        .collect();
    v.sort();
    v
}

/// SOURCE.md facts of rosbag.js: the same 8647 messages uncompressed, bz2 and lz4, with 12 and
/// 9 connections; the unsorted-chunk bag comes out in time order; no-messages has none.
#[test]
fn rosbagjs_source_facts_hold() {
    let open = |name: &str| {
        ingest::open(
            external(&format!("rosbagjs-fixtures/fixtures/{name}")),
            &OpenOptions::default(),
        )
        .unwrap()
    };
    let plain = open("example.bag");
    assert_eq!(
        (
            plain.format(),
            plain.channels().len(),
            plain.message_count()
        ),
        (Format::Rosbag1, 12, 8647)
    );
    assert_eq!(plain.start_ns(), Some(1_396_293_887_844_783_943));
    assert_eq!(plain.end_ns(), Some(1_396_293_909_544_870_199));
    let reference = fingerprint(&plain);
    for (name, compression) in [("example-bz2.bag", "bz2"), ("example-lz4.bag", "lz4")] {
        let rec = open(name);
        assert_eq!(rec.channels().len(), 9, "{name}");
        assert_eq!(rec.info().compression, vec![compression.to_string()]);
        assert_eq!(
            fingerprint(&rec),
            reference,
            "{name}: same messages, same bytes"
        );
    }
    let tf = plain.channels_on("/tf").next().unwrap();
    assert_eq!(
        (tf.message_type.as_str(), tf.message_encoding.as_str()),
        ("tf/tfMessage", "ros1")
    );
    let schema = tf.schema.as_ref().unwrap();
    assert_eq!(schema.encoding, "ros1msg");
    assert!(
        String::from_utf8_lossy(&schema.data)
            .contains("geometry_msgs/TransformStamped[] transforms")
    );
    assert_eq!(
        tf.metadata.get("md5sum").map(String::as_str),
        Some("94810edda583a504dfda3829e70d7eec")
    );

    let unsorted = open("example-unsorted-chunks.bag");
    let times: Vec<i64> = unsorted
        .messages(&ReadFilter::all())
        .map(|m| m.unwrap().log_time_ns)
        .collect();
    assert_eq!(times.len(), 3);
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
    assert_eq!((times[0], times[2]), (1_000_000_000, 3_000_000_000));
    assert_eq!(open("no-messages.bag").message_count(), 0);
}

/// The same TF recording in ROS 1 and ROS 2 (evo): 518 messages on /tf and /tf_static.
#[test]
fn evo_tf_is_the_same_in_ros1_and_ros2() {
    let ros1 = ingest::open(
        external("evo-tf-bags/test/data/tf_example.bag"),
        &OpenOptions::default(),
    )
    .unwrap();
    let ros2 = ingest::open(
        external("evo-tf-bags/test/data/tf_example"),
        &OpenOptions::default(),
    )
    .unwrap();
    let counts = |r: &Recording| -> BTreeMap<String, u64> {
        r.channels()
            .iter()
            .map(|c| (c.topic.clone(), c.message_count))
            .collect()
    };
    assert_eq!(counts(&ros1), counts(&ros2));
    assert_eq!(
        (ros1.start_ns(), ros1.end_ns()),
        (ros2.start_ns(), ros2.end_ns())
    );
    assert_eq!(ros1.message_count(), 518);
}
