//! The committed fixture recordings (`datasets/fixtures/`, listed in `fixtures.txt`):
//! - each is exactly what `duplo-batch synth` writes today from its listed arguments (synth is
//!   deterministic, so an unchanged generator rewrites the same bytes);
//! - each reads back through our reader with the topics, rates, attachment, metadata and
//!   ground truth its faults imply;
//! - Python `rosbags` and `mcap` + `mcap-ros2-support` read one of them to the same values as
//!   ours, and the `mcap` package's pass over every record agrees with its summary.
//!
//! The peers come from `tests/requirements.txt` (`DUPLO_PYTHON`, set by `scripts/test`); a
//! missing peer fails, never skips.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter, Recording};
use duplo_batch::msg::typed::{Image, JointState, TfMessage};
use duplo_batch::msg::{
    BrickStateArray, ExecutionEvent, FaultLabel, Registry, TypedMessage, WireFormat,
};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use common::{channel, compare, run_peer};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `(name, arguments)` of every fixture in `fixtures.txt`.
fn fixtures() -> Vec<(String, Vec<String>)> {
    let text = std::fs::read_to_string(root().join("datasets/fixtures/fixtures.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut words = l.split_whitespace().map(str::to_string);
            let name = words.next().unwrap();
            (name, words.collect())
        })
        .collect()
}

fn fixture_path(name: &str) -> PathBuf {
    root().join(format!("datasets/fixtures/{name}.mcap"))
}

/// The arguments `scripts/make-fixtures` adds to every line.
const COMMON_ARGS: [&str; 8] = [
    "--width",
    "320",
    "--height",
    "240",
    "--rate",
    "5",
    "--zstd-level",
    "6",
];

#[test]
fn the_make_fixtures_script_adds_the_arguments_this_test_uses() {
    let script = std::fs::read_to_string(root().join("scripts/make-fixtures")).unwrap();
    assert!(
        script.contains(&COMMON_ARGS.join(" ")),
        "scripts/make-fixtures and this test disagree"
    );
}

#[test]
fn every_fixture_is_what_synth_writes_today() {
    let dir = tempfile::tempdir().unwrap();
    let list = fixtures();
    assert!(list.len() >= 4);
    for (name, args) in &list {
        let out = dir.path().join(format!("{name}.mcap"));
        let status = Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
            .current_dir(root())
            .arg("synth")
            .arg("--quiet")
            .args(args)
            .args(COMMON_ARGS)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        let want = std::fs::read(fixture_path(name)).unwrap();
        let got = std::fs::read(&out).unwrap();
        assert!(
            got == want,
            "{name}: regenerated {} bytes differ from the committed {} bytes: run scripts/make-fixtures",
            got.len(),
            want.len()
        );
    }
}

fn open(name: &str) -> Recording {
    let rec = ingest::open(fixture_path(name), &OpenOptions { strict: true }).unwrap();
    assert!(
        rec.warnings().is_empty(),
        "{name}: {:?}",
        rec.warnings().as_slice()
    );
    rec
}

/// Every message of `topic`, decoded with the typed fast path.
fn read<T: TypedMessage>(rec: &Recording, topic: &str) -> Vec<(i64, T)> {
    let filter = ReadFilter {
        topics: vec![topic.to_string()],
        ..ReadFilter::default()
    };
    rec.messages(&filter)
        .map(|m| {
            let m = m.unwrap();
            (m.log_time_ns, T::decode(&m.data, WireFormat::Cdr).unwrap())
        })
        .collect()
}

fn counts(rec: &Recording) -> BTreeMap<String, u64> {
    rec.channels()
        .iter()
        .map(|c| (c.topic.clone(), c.message_count))
        .collect()
}

fn tilt_deg(q: [f64; 4]) -> f64 {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    (q * Vector3::z()).angle(&Vector3::z()).to_degrees()
}

#[test]
fn fixtures_carry_every_topic_at_its_rate_with_attachment_and_metadata() {
    for (name, args) in fixtures() {
        let rec = open(&name);
        let c = counts(&rec);
        let frames = c["/camera/color/image_raw"];
        for topic in [
            "/camera/aligned_depth_to_color/image_raw",
            "/camera/color/camera_info",
            "/camera/aligned_depth_to_color/camera_info",
            "/gt/bricks",
            "/gt/instances",
        ] {
            assert_eq!(c[topic], frames, "{name} {topic}");
        }
        assert_eq!(c["/tf_static"], 1);
        assert_eq!(c["/tf"], c["/joint_states"]);
        let robot = if args.iter().any(|a| a == "panda") {
            "panda"
        } else {
            "ur5"
        };
        let rate = if robot == "panda" { 250.0 } else { 125.0 };
        let start = rec
            .channels()
            .iter()
            .filter_map(|c| c.first_log_time_ns)
            .min()
            .unwrap();
        let end = rec
            .channels()
            .iter()
            .filter_map(|c| c.last_log_time_ns)
            .max()
            .unwrap();
        let duration_s = (end - start) as f64 / 1e9;
        assert!(
            (c["/joint_states"] as f64 / duration_s - rate).abs() < 1.0,
            "{name}"
        );
        assert!((frames as f64 / duration_s - 5.0).abs() < 0.1, "{name}");
        // Images: 320x240 rgb8 and 16UC1 millimetres of a table 0.4-1.5 m away.
        let (_, img) = &read::<Image>(&rec, "/camera/color/image_raw")[0];
        assert_eq!(
            (img.width, img.height, img.encoding.as_str(), img.data.len()),
            (320, 240, "rgb8", 320 * 240 * 3)
        );
        let (_, depth) = &read::<Image>(&rec, "/camera/aligned_depth_to_color/image_raw")[0];
        assert_eq!((depth.encoding.as_str(), depth.step), ("16UC1", 640));
        // Instance ids: mono16 beside the colour image, 0 or a brick of /gt/bricks.
        let (_, ids) = &read::<Image>(&rec, "/gt/instances")[0];
        assert_eq!(
            (ids.encoding.as_str(), ids.step, &ids.header),
            ("mono16", 640, &img.header)
        );
        let (_, bricks) = &read::<BrickStateArray>(&rec, "/gt/bricks")[0];
        let max_id = ids
            .data
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .max();
        assert_eq!(max_id, u16::try_from(bricks.bricks.len()).ok(), "{name}");
        let mm: Vec<u16> = depth
            .data
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect();
        let valid: Vec<u16> = mm.iter().copied().filter(|&d| d > 0).collect();
        assert!(
            valid.len() > mm.len() * 9 / 10,
            "{name}: {} valid",
            valid.len()
        );
        assert!(valid.iter().all(|&d| (300..1500).contains(&d)), "{name}");
        // Joint states: the arm's joints and the gripper's, in the standard names.
        let (_, js) = &read::<JointState>(&rec, "/joint_states")[0];
        assert_eq!(js.name.len(), if robot == "panda" { 9 } else { 7 });
        let (_, tf) = &read::<TfMessage>(&rec, "/tf_static")[0];
        let children: Vec<_> = tf
            .transforms
            .iter()
            .map(|t| t.child_frame_id.as_str())
            .collect();
        assert_eq!(
            children,
            ["camera_color_optical_frame", "assembly_plate", "pick_plate"]
        );
        // /tf_static is latched (transient local) for `ros2 bag play`; the rest volatile.
        for ch in rec.channels() {
            let qos = &ch.metadata["offered_qos_profiles"];
            let latched = ch.topic == "/tf_static";
            assert_eq!(
                qos.contains("durability: 1\n"),
                latched,
                "{name} {}: {qos}",
                ch.topic
            );
            assert_eq!(
                qos.contains("durability: 2\n"),
                !latched,
                "{name} {}: {qos}",
                ch.topic
            );
        }
        // The attachment is the spec as given; the metadata says how the run was made.
        let spec_arg = args
            .iter()
            .position(|a| a == "--spec")
            .map(|i| &args[i + 1])
            .unwrap();
        let spec = std::fs::read(root().join(spec_arg)).unwrap();
        let [att] = rec.attachments() else {
            panic!("{name}: one attachment")
        };
        assert_eq!((att.name.as_str(), &att.data), ("target.yaml", &spec));
        let meta = rec.metadata().iter().find(|m| m.name == "duplo").unwrap();
        assert_eq!(meta.entries["robot"], robot);
        assert_eq!(meta.entries["profile"], "sim");
        assert_eq!(meta.entries["status"], "done");
        let seed = args
            .iter()
            .position(|a| a == "--seed")
            .map(|i| args[i + 1].clone())
            .unwrap();
        assert_eq!(meta.entries["seed"], seed);
        // Events: PLAN first, DONE last; one fault label per injected fault.
        let events = read::<ExecutionEvent>(&rec, "/assembly/event");
        assert_eq!(events.first().unwrap().1.state, "PLAN");
        assert_eq!(events.last().unwrap().1.state, "DONE");
        let faults = read::<FaultLabel>(&rec, "/gt/fault");
        assert_eq!(
            faults.len(),
            args.iter().filter(|a| *a == "--fault").count(),
            "{name}"
        );
    }
}

/// The truth at the end of a run: (name, attached_to, tilt in degrees, z).
fn final_state(rec: &Recording) -> Vec<(String, String, f64, f64)> {
    let all = read::<BrickStateArray>(rec, "/gt/bricks");
    let (_, last) = all.last().unwrap();
    last.bricks
        .iter()
        .map(|b| {
            (
                b.name.clone(),
                b.attached_to.clone(),
                tilt_deg(b.pose.orientation),
                b.pose.position[2],
            )
        })
        .collect()
}

#[test]
fn fixture_truth_shows_each_fault_and_nothing_else() {
    let clean = final_state(&open("tier1-ur5-clean"));
    assert!(
        clean.iter().all(|b| b.1 == "assembly" && b.2 < 1e-6),
        "{clean:?}"
    );

    let rec = open("tier2-panda-missed-grasp");
    let events = read::<ExecutionEvent>(&rec, "/assembly/event");
    let retries: Vec<_> = events.iter().filter(|(_, e)| e.result == "retry").collect();
    assert_eq!(retries.len(), 1);
    assert_eq!(
        (retries[0].1.step, retries[0].1.state.as_str()),
        (1, "GRASP")
    );
    assert!(
        final_state(&rec)
            .iter()
            .all(|b| b.1 == "assembly" && b.2 < 1e-6)
    );

    let rec = open("tier3-ur5-tilt-insertion");
    let faults = read::<FaultLabel>(&rec, "/gt/fault");
    let tilted = &faults
        .iter()
        .find(|(_, f)| f.mode == "small_part_tilt")
        .unwrap()
        .1
        .brick;
    let raised = &faults
        .iter()
        .find(|(_, f)| f.mode == "incomplete_insertion")
        .unwrap()
        .1
        .brick;
    for (name, attached, tilt, _) in final_state(&rec) {
        assert_eq!(attached, "assembly");
        if &name == tilted {
            assert!((tilt - 8.0).abs() < 0.01, "{name}: {tilt}");
        } else {
            assert!(tilt < 1e-6, "{name}: {tilt}");
        }
    }
    // Seated bricks sit at layer centres (table 0, plate 9.6 mm, 19.2 mm layers); the raised
    // one 5 mm above its own.
    let z_raised = final_state(&rec)
        .into_iter()
        .find(|b| &b.0 == raised)
        .unwrap()
        .3;
    let seated = |z: f64| {
        ((z - 0.0096 - 0.0096) / 0.0192 - ((z - 0.0096 - 0.0096) / 0.0192).round()).abs() < 1e-6
    };
    assert!(!seated(z_raised) && seated(z_raised - 0.005), "{z_raised}");
}

#[test]
fn python_rosbags_decodes_a_fixture_like_ours() {
    let path = fixture_path("tier1-ur5-clean");
    let cases = run_peer("rosbags_dump.py", &[&path.display().to_string()])
        .unwrap_or_else(|e| panic!("rosbags peer: {e:#}"));
    let rec = open("tier1-ur5-clean");
    let registry = Registry::shared().unwrap();
    // Our raw bytes per topic, in order: rosbags' cases are the first messages of each topic.
    let mut ours: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    for m in rec.messages(&ReadFilter::all()) {
        let m = m.unwrap();
        let topic = rec.channels()[m.channel].topic.clone();
        let list = ours.entry(topic).or_default();
        if list.len() < 30 {
            list.push(m.data);
        }
    }
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut failures = Vec::new();
    for case in &cases {
        let k = seen.entry(case.topic.clone()).or_default();
        assert_eq!(
            case.bytes(),
            ours[&case.topic][*k],
            "{} #{k}: raw bytes",
            case.topic
        );
        *k += 1;
        let theirs = case
            .value
            .as_ref()
            .unwrap_or_else(|| panic!("rosbags failed on {}: {:?}", case.topic, case.error));
        let value = registry
            .decoder_for(&channel(case))
            .unwrap()
            .decode(&case.bytes())
            .unwrap();
        compare(&value, theirs, &case.topic, &mut failures);
    }
    assert!(
        failures.is_empty(),
        "{} differ:\n{}",
        failures.len(),
        failures[..failures.len().min(10)].join("\n")
    );
    // A clean run has no /gt/fault channel: ten topics.
    assert_eq!(seen.len(), 10, "{seen:?}");
}

#[test]
fn python_mcap_reads_every_record_and_the_summary_agrees() {
    let python = common::python("mcap, mcap_ros2, rosbags, numpy");
    let path = fixture_path("tier2-panda-missed-grasp");
    let out = Command::new(python)
        .arg(root().join("tests/peers/synth_record_read.py"))
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let peer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(peer["validation"]["problems"], serde_json::json!([]));
    let rec = open("tier2-panda-missed-grasp");
    let total: u64 = counts(&rec).values().sum();
    assert_eq!(peer["validation"]["messages"].as_u64(), Some(total));
    for reader in ["mcap_ros2", "rosbags"] {
        let msgs = peer[reader].as_array().unwrap();
        assert_eq!(msgs.len() as u64, total, "{reader}");
        let mut per_topic: BTreeMap<String, u64> = BTreeMap::new();
        for m in msgs {
            *per_topic
                .entry(m["topic"].as_str().unwrap().to_string())
                .or_default() += 1;
        }
        assert_eq!(per_topic, counts(&rec), "{reader}");
    }
    // The two Python readers agree on every decoded event and fault label.
    let pick = |reader: &str, topic: &str| -> Vec<serde_json::Value> {
        peer[reader]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m["topic"] == topic)
            .map(|m| m["value"].clone())
            .collect()
    };
    for topic in ["/assembly/event", "/gt/fault"] {
        assert_eq!(pick("mcap_ros2", topic), pick("rosbags", topic), "{topic}");
    }
    let events = read::<ExecutionEvent>(&rec, "/assembly/event");
    let states: Vec<String> = pick("mcap_ros2", "/assembly/event")
        .iter()
        .map(|v| v["state"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        states,
        events
            .iter()
            .map(|(_, e)| e.state.clone())
            .collect::<Vec<_>>()
    );
}
