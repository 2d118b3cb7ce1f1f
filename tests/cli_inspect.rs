//! `duplo-batch inspect` run as the real binary on recordings from `../shared/external/`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn external(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/external")
        .join(rel)
}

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
