//! `export`: real recordings from `../shared/external/` to Parquet, read back with arrow-rs.
//!
//! Row counts must equal the channel counts, `log_time` the recorded log times, and the values
//! every message the data collector decoded with Python `rosbags` (each folder's
//! `SUMMARY.rosbags.json`): nested messages as structs, arrays as lists, byte arrays as binary.
//! The CLI part runs the real binary. The peer test has pyarrow read our files and compare them
//! field by field with what `rosbags` decodes (`tests/peers/pyarrow_export.py`, `DUPLO_PYTHON`
//! from `scripts/test`): without the peer it fails, it does not skip. Memory: a recording of
//! many images is written in batches no larger than the limits asked for.

mod common;
use common::{external, hex, run};

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use anyhow::{Context, Result};
use arrow::array::{Array, ArrayRef, AsArray, RecordBatch};
use arrow::datatypes::{DataType, TimeUnit};
use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
use duplo_batch::output::{BatchLimits, ExportOptions, ExportReport, export};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde_json::Value as J;
use sha2::{Digest, Sha256};

/// A Parquet table read back whole.
struct Table {
    batch: RecordBatch,
    kv: HashMap<String, String>,
    row_groups: usize,
}

impl Table {
    fn read(path: &Path) -> Result<Table> {
        let file = File::open(path).with_context(|| path.display().to_string())?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file)?;
        let kv = builder
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .into_iter()
            .flatten()
            .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
            .collect();
        let row_groups = builder.metadata().num_row_groups();
        let schema = builder.schema().clone();
        let batches = builder.build()?.collect::<Result<Vec<_>, _>>()?;
        let batch = arrow::compute::concat_batches(&schema, &batches)?;
        Ok(Table {
            batch,
            kv,
            row_groups,
        })
    }

    fn column(&self, name: &str) -> &ArrayRef {
        self.batch
            .column_by_name(name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }

    fn names(&self) -> Vec<String> {
        let schema = self.batch.schema();
        schema.fields().iter().map(|f| f.name().clone()).collect()
    }

    fn log_times(&self) -> Vec<i64> {
        times(self.column("log_time"))
    }
}

fn times(a: &ArrayRef) -> Vec<i64> {
    a.as_primitive::<arrow::datatypes::TimestampNanosecondType>()
        .values()
        .to_vec()
}

/// Exports with the library and returns the report.
fn export_to(log: &Path, dir: &Path, options: &ExportOptions) -> ExportReport {
    let rec = ingest::open(log, &OpenOptions::default()).expect("opens");
    export(&rec, dir, options).unwrap_or_else(|e| panic!("{}: {e}", log.display()))
}

/// Log times of every message per topic, as ingest reads them.
fn log_times_by_topic(log: &Path) -> BTreeMap<String, Vec<i64>> {
    let rec = ingest::open(log, &OpenOptions::default()).expect("opens");
    let mut out: BTreeMap<String, Vec<i64>> = BTreeMap::new();
    for m in rec.messages(&ReadFilter::all()) {
        let m = m.expect("reads");
        let topic = rec.channels()[m.channel].topic.clone();
        out.entry(topic).or_default().push(m.log_time_ns);
    }
    out
}

/// Differences between the cell `row` of `array` and rosbags' JSON (`SUMMARY.rosbags.json`:
/// byte arrays over 64 bytes there are `{"_bytes_len", "_sha256"}`).
fn compare(array: &dyn Array, row: usize, theirs: &J, path: &str, errs: &mut Vec<String>) {
    let mut fail = |what: String| errs.push(format!("{path}: {what}, rosbags {theirs:.100}"));
    match array.data_type() {
        DataType::Struct(fields) => {
            let s = array.as_struct();
            let Some(obj) = theirs.as_object() else {
                return fail("a struct".into());
            };
            let ours: Vec<&str> = fields.iter().map(|f| f.name().as_str()).collect();
            let mut theirs_names: Vec<&str> = obj.keys().map(String::as_str).collect();
            let mut sorted = ours.clone();
            sorted.sort_unstable();
            theirs_names.sort_unstable();
            if sorted != theirs_names {
                return fail(format!("fields {ours:?}"));
            }
            for (i, name) in ours.iter().enumerate() {
                compare(
                    s.column(i).as_ref(),
                    row,
                    &obj[*name],
                    &format!("{path}.{name}"),
                    errs,
                );
            }
        }
        DataType::List(_) | DataType::FixedSizeList(..) => {
            let items = match array.data_type() {
                DataType::List(_) => array.as_list::<i32>().value(row),
                _ => array.as_fixed_size_list().value(row),
            };
            let Some(t) = theirs.as_array().filter(|t| t.len() == items.len()) else {
                return fail(format!("{} items", items.len()));
            };
            for (i, t) in t.iter().enumerate() {
                compare(items.as_ref(), i, t, &format!("{path}[{i}]"), errs);
            }
        }
        DataType::Binary => {
            let ours = array.as_binary::<i32>().value(row);
            let same = match theirs {
                J::Array(t) => t
                    .iter()
                    .map(J::as_u64)
                    .eq(ours.iter().map(|b| Some(u64::from(*b)))),
                J::Object(o) => {
                    o["_bytes_len"].as_u64() == Some(ours.len() as u64)
                        && o["_sha256"].as_str() == Some(&hex(&Sha256::digest(ours)))
                }
                _ => false,
            };
            if !same {
                fail(format!("{} bytes", ours.len()));
            }
        }
        DataType::Utf8 => {
            let ours = array.as_string::<i32>().value(row);
            if theirs.as_str() != Some(ours) {
                fail(format!("{ours:?}"));
            }
        }
        DataType::Boolean => {
            let ours = array.as_boolean().value(row);
            if theirs.as_bool() != Some(ours) {
                fail(format!("{ours}"));
            }
        }
        DataType::Float32 | DataType::Float64 => {
            let ours =
                arrow::compute::cast(&array.slice(row, 1), &DataType::Float64).expect("cast");
            let ours = ours
                .as_primitive::<arrow::datatypes::Float64Type>()
                .value(0);
            let close = theirs
                .as_f64()
                .is_some_and(|t| t == ours || (t - ours).abs() <= ours.abs() * 1e-15);
            if !close {
                fail(format!("{ours}"));
            }
        }
        _ => {
            let ours = arrow::compute::cast(&array.slice(row, 1), &DataType::Int64).expect("cast");
            let ours = ours.as_primitive::<arrow::datatypes::Int64Type>().value(0);
            if theirs.as_i64() != Some(ours) {
                fail(format!("{ours}"));
            }
        }
    }
}

/// Checks every message that `SUMMARY.rosbags.json` decoded for the bag at `bag_path` (as the
/// summary names it) against the exported tables in `dir`; returns how many were checked.
fn check_summary(folder: &str, bag_path: &str, dir: &Path) -> usize {
    let text = std::fs::read_to_string(external(folder).join("SUMMARY.rosbags.json")).unwrap();
    let summary: J = serde_json::from_str(&text).unwrap();
    let bag = summary["bags"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["path"] == bag_path)
        .unwrap_or_else(|| panic!("{bag_path} not in the summary"));
    let mut checked = 0;
    let mut errs = Vec::new();
    for (topic, msgs) in bag["decoded"].as_object().unwrap() {
        let table = Table::read(&dir.join(duplo_batch::output::file_name(topic))).unwrap();
        let times = table.log_times();
        let fields: Vec<String> = table.names().split_off(3);
        for m in msgs.as_array().unwrap() {
            let t = m["log_time_ns"].as_i64().unwrap();
            let Some(row) = times.iter().position(|&x| x == t) else {
                errs.push(format!("{topic}: no row at log time {t}"));
                continue;
            };
            let msg = m["msg"].as_object().unwrap();
            let mut theirs: Vec<&str> = msg.keys().map(String::as_str).collect();
            let mut ours: Vec<&str> = fields.iter().map(String::as_str).collect();
            theirs.sort_unstable();
            ours.sort_unstable();
            assert_eq!(ours, theirs, "{topic}: columns");
            for name in &fields {
                let path = format!("{topic}@{t}.{name}");
                compare(
                    table.column(name).as_ref(),
                    row,
                    &msg[name],
                    &path,
                    &mut errs,
                );
            }
            checked += 1;
        }
    }
    assert!(
        errs.is_empty(),
        "{bag_path}: {} differences:\n{}",
        errs.len(),
        errs[..errs.len().min(15)].join("\n")
    );
    checked
}

/// Every table's rows and log times equal the messages ingest reads, topic by topic.
fn check_counts_and_times(log: &Path, report: &ExportReport) {
    let expected = log_times_by_topic(log);
    assert_eq!(report.topics.len(), expected.len(), "{}", log.display());
    for t in &report.topics {
        let file = t
            .file
            .as_ref()
            .unwrap_or_else(|| panic!("{}: skipped: {:?}", t.topic, t.skipped));
        let table = Table::read(file).unwrap();
        assert_eq!(table.log_times(), expected[&t.topic], "{}", t.topic);
        assert_eq!(t.rows as usize, expected[&t.topic].len());
        assert_eq!(t.failed, 0, "{}", t.topic);
    }
}

#[test]
fn joint_states_keep_every_message_with_its_log_time_and_values() {
    let log = external("robot-calibration-bags/launch/calibration_poses.bag");
    let dir = tempfile::tempdir().unwrap();
    let report = export_to(&log, dir.path(), &ExportOptions::default());
    check_counts_and_times(&log, &report);
    let table = Table::read(&dir.path().join("calibration_joint_states.parquet")).unwrap();
    assert_eq!(table.batch.num_rows(), 61);
    assert_eq!(
        table.names(),
        [
            "log_time",
            "publish_time",
            "run_id",
            "header",
            "name",
            "position",
            "velocity",
            "effort"
        ]
    );
    let times = table.log_times();
    assert_eq!(
        (times[0], times[60]),
        (1399949525104834079, 1399950142449507951)
    );
    let header = table.column("header").as_struct();
    let stamp = header.column_by_name("stamp").unwrap().as_struct();
    let sec = stamp.column_by_name("sec").unwrap();
    assert_eq!(sec.data_type(), &DataType::UInt32, "ROS 1 time: uint32 sec");
    let names = table.column("name").as_list::<i32>().value(0);
    assert_eq!(names.len(), 15);
    assert_eq!(names.as_string::<i32>().value(0), "base_l_wheel_joint");
    assert_eq!(names.as_string::<i32>().value(14), "right_gripper_joint");
    assert_eq!(
        check_summary(
            "robot-calibration-bags",
            "launch/calibration_poses.bag",
            dir.path()
        ),
        61
    );
    assert_eq!(table.kv["duplo.ros_type"], "sensor_msgs/JointState");
    assert_eq!(table.kv["duplo.ros_definition_encoding"], "ros1msg");
    assert!(table.kv["duplo.ros_definition"].contains("float64[] position"));
}

#[test]
fn timestamps_are_nanosecond_utc_and_every_row_carries_the_blake3_run_id() {
    let log = external("robot-calibration-bags/launch/calibration_poses.bag");
    let dir = tempfile::tempdir().unwrap();
    let report = export_to(&log, dir.path(), &ExportOptions::default());
    let want = blake3::hash(&std::fs::read(&log).unwrap())
        .to_hex()
        .to_string();
    assert_eq!(report.run_id, want);
    let table = Table::read(&dir.path().join("calibration_joint_states.parquet")).unwrap();
    let ts = DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into()));
    assert_eq!(table.column("log_time").data_type(), &ts);
    assert_eq!(table.column("publish_time").data_type(), &ts);
    let ids = table.column("run_id").as_string::<i32>();
    assert!(ids.iter().all(|id| id == Some(want.as_str())));
    assert_eq!(table.kv["duplo.run_id"], want);
    assert_eq!(table.kv["duplo.schema_version"], "1");
    assert_eq!(table.kv["duplo.topic"], "calibration_joint_states");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".parquet"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn ros2_all_types_bags_export_every_topic_with_known_values() {
    for (name, bag) in [
        ("test_bag_mcap", "tests/test_bags/test_bag_mcap"),
        ("test_bag_sqlite3", "tests/test_bags/test_bag_sqlite3"),
    ] {
        let log = external("rosbags-rs-all-types").join(bag);
        let dir = tempfile::tempdir().unwrap();
        let report = export_to(&log, dir.path(), &ExportOptions::default());
        assert_eq!(report.topics.len(), 94, "{name}");
        check_counts_and_times(&log, &report);
        assert!(
            check_summary("rosbags-rs-all-types", bag, dir.path()) >= 16,
            "{name}"
        );

        // The undersized Image: 30 data bytes beside width, height and encoding.
        let image = Table::read(&dir.path().join("test.sensor_msgs.image.parquet")).unwrap();
        assert_eq!(image.column("data").data_type(), &DataType::Binary);
        assert_eq!(image.column("data").as_binary::<i32>().value(0).len(), 30);
        assert_eq!(
            image
                .column("width")
                .as_primitive::<arrow::datatypes::UInt32Type>()
                .value(0),
            640
        );
        assert_eq!(
            image
                .column("height")
                .as_primitive::<arrow::datatypes::UInt32Type>()
                .value(0),
            480
        );
        assert_eq!(image.column("encoding").as_string::<i32>().value(0), "rgb8");

        // CameraInfo: fixed arrays as FixedSizeList, `d` as a list.
        let info = Table::read(&dir.path().join("test.sensor_msgs.camera_info.parquet")).unwrap();
        assert!(matches!(
            info.column("k").data_type(),
            DataType::FixedSizeList(_, 9)
        ));
        assert!(matches!(info.column("d").data_type(), DataType::List(_)));
        let k = info.column("k").as_fixed_size_list().value(0);
        let k = k
            .as_primitive::<arrow::datatypes::Float64Type>()
            .values()
            .to_vec();
        assert_eq!(k, [525.0, 0.0, 320.0, 0.0, 525.0, 240.0, 0.0, 0.0, 1.0]);

        // TFMessage: a list of structs.
        let tf = Table::read(&dir.path().join("test.tf2_msgs.tf_message.parquet")).unwrap();
        let transforms = tf.column("transforms").as_list::<i32>().value(0);
        let transforms = transforms.as_struct();
        assert_eq!(transforms.len(), 1);
        let child = transforms.column_by_name("child_frame_id").unwrap();
        assert_eq!(child.as_string::<i32>().value(0), "child_frame");
        let translation = transforms
            .column_by_name("transform")
            .unwrap()
            .as_struct()
            .column_by_name("translation")
            .unwrap()
            .as_struct();
        let xyz: Vec<f64> = ["x", "y", "z"]
            .iter()
            .map(|c| {
                translation
                    .column_by_name(c)
                    .unwrap()
                    .as_primitive::<arrow::datatypes::Float64Type>()
                    .value(0)
            })
            .collect();
        assert_eq!(xyz, [1.0, 2.0, 3.0]);
    }
}

#[test]
fn ros1_and_ros2_copies_of_one_tf_recording_export_the_same_values() {
    let ros1 = external("evo-tf-bags/test/data/tf_example.bag");
    let ros2 = external("evo-tf-bags/test/data/tf_example");
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let r1 = export_to(&ros1, d1.path(), &ExportOptions::default());
    let r2 = export_to(&ros2, d2.path(), &ExportOptions::default());
    check_counts_and_times(&ros1, &r1);
    check_counts_and_times(&ros2, &r2);
    for file in ["tf.parquet", "tf_static.parquet"] {
        let (a, b) = (
            Table::read(&d1.path().join(file)).unwrap(),
            Table::read(&d2.path().join(file)).unwrap(),
        );
        assert_eq!(a.log_times(), b.log_times(), "{file}");
        // ROS 1 headers carry `seq`; the child frames and translations must agree.
        let frames = |t: &Table| -> Vec<String> {
            let list = t.column("transforms").as_list::<i32>();
            let items = list.values().as_struct();
            let child = items
                .column_by_name("child_frame_id")
                .unwrap()
                .as_string::<i32>();
            child
                .iter()
                .map(|s| s.unwrap_or_default().to_owned())
                .collect()
        };
        assert_eq!(frames(&a), frames(&b), "{file}");
    }
    let tf_static = Table::read(&d1.path().join("tf_static.parquet")).unwrap();
    let first = tf_static.column("transforms").as_list::<i32>().value(0);
    let header = first
        .as_struct()
        .column_by_name("header")
        .unwrap()
        .as_struct();
    let frame = header
        .column_by_name("frame_id")
        .unwrap()
        .as_string::<i32>();
    let child = first.as_struct().column_by_name("child_frame_id").unwrap();
    assert_eq!(
        (frame.value(0), child.as_string::<i32>().value(0)),
        ("base_footprint", "base_link")
    );
    assert_eq!(
        check_summary("evo-tf-bags", "test/data/tf_example.bag", d1.path()),
        6
    );
    assert_eq!(
        check_summary("evo-tf-bags", "test/data/tf_example", d2.path()),
        6
    );
}

#[test]
fn the_nav2_mcap_exports_odometry_with_covariance_and_every_tf() {
    let log = external("evo-tf-bags/test/data/nav2_turtlebot.mcap");
    let dir = tempfile::tempdir().unwrap();
    let report = export_to(&log, dir.path(), &ExportOptions::default());
    check_counts_and_times(&log, &report);
    let rows: BTreeMap<&str, u64> = report.topics.iter().map(|t| (&*t.topic, t.rows)).collect();
    assert_eq!(
        rows,
        BTreeMap::from([
            ("/amcl_pose", 135),
            ("/odom", 2639),
            ("/tf", 5422),
            ("/tf_static", 1)
        ])
    );
    let odom = Table::read(&dir.path().join("odom.parquet")).unwrap();
    let pose = odom.column("pose").as_struct();
    assert!(matches!(
        pose.column_by_name("covariance").unwrap().data_type(),
        DataType::FixedSizeList(_, 36)
    ));
    assert!(check_summary("evo-tf-bags", "test/data/nav2_turtlebot.mcap", dir.path()) >= 4);
}

#[test]
fn topics_and_an_inclusive_time_range_select_the_rows() {
    let log = external("evo-tf-bags/test/data/tf_example.bag");
    let all = log_times_by_topic(&log)["/tf"].clone();
    let (start, end) = (all[100], all[199]);
    let dir = tempfile::tempdir().unwrap();
    let options = ExportOptions {
        topics: vec!["/tf".into()],
        start_ns: Some(start),
        end_ns: Some(end),
        ..ExportOptions::default()
    };
    let report = export_to(&log, dir.path(), &options);
    assert_eq!(report.topics.len(), 1);
    let table = Table::read(&dir.path().join("tf.parquet")).unwrap();
    let want: Vec<i64> = all
        .iter()
        .copied()
        .filter(|t| (start..=end).contains(t))
        .collect();
    assert_eq!(table.log_times(), want);
    assert!(want.len() >= 100);
    assert!(!dir.path().join("tf_static.parquet").exists());
}

// ---- memory: batches and row groups stay within their limits ----

const W: u32 = 160;
const H: u32 = 120;

/// CDR of a `sensor_msgs/msg/Image` rgb8 frame `i`.
fn image_cdr(i: u32) -> Vec<u8> {
    let mut b = vec![0, 1, 0, 0];
    let pad = |b: &mut Vec<u8>, a: usize| {
        while !(b.len() - 4).is_multiple_of(a) {
            b.push(0);
        }
    };
    let string = |b: &mut Vec<u8>, s: &str| {
        pad(b, 4);
        b.extend((s.len() as u32 + 1).to_le_bytes());
        b.extend(s.as_bytes());
        b.push(0);
    };
    b.extend(i.to_le_bytes()); // stamp.sec
    b.extend(0u32.to_le_bytes()); // stamp.nanosec
    string(&mut b, "camera_color_optical_frame");
    pad(&mut b, 4);
    b.extend(H.to_le_bytes());
    b.extend(W.to_le_bytes());
    string(&mut b, "rgb8");
    b.push(0); // is_bigendian
    pad(&mut b, 4);
    b.extend((W * 3).to_le_bytes());
    let data = pixels(i);
    b.extend((data.len() as u32).to_le_bytes());
    b.extend(data);
    b
}

fn pixels(i: u32) -> Vec<u8> {
    (0..W * H * 3)
        .map(|k| (k.wrapping_mul(31) ^ i) as u8)
        .collect()
}

/// An MCAP of `n` Image messages on `/camera/color/image_raw`, 33 ms apart.
fn image_mcap(dir: &Path, n: u32) -> PathBuf {
    let path = dir.join("images.mcap");
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let schema = w
        .add_schema("sensor_msgs/msg/Image", "ros2msg", b"")
        .unwrap();
    let ch = w
        .add_channel(schema, "/camera/color/image_raw", "cdr", &BTreeMap::new())
        .unwrap();
    for i in 0..n {
        let t = 1_700_000_000_000_000_000 + u64::from(i) * 33_000_000;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i,
            log_time: t,
            publish_time: t - 1000,
        };
        w.write_to_known_channel(&header, &image_cdr(i)).unwrap();
    }
    w.finish().unwrap();
    std::fs::write(&path, w.into_inner().into_inner()).unwrap();
    path
}

#[test]
fn many_images_are_written_in_bounded_batches_and_row_groups() {
    let dir = tempfile::tempdir().unwrap();
    let log = image_mcap(dir.path(), 120);
    let out = dir.path().join("out");
    let limits = BatchLimits {
        max_rows: 16,
        row_group_rows: 32,
        ..BatchLimits::default()
    };
    let options = ExportOptions {
        limits,
        ..ExportOptions::default()
    };
    let report = export_to(&log, &out, &options);
    let t = &report.topics[0];
    assert_eq!(t.rows, 120);
    assert_eq!(t.stats.max_batch_rows, 16);
    assert_eq!(t.stats.batches, 8); // 7 full batches and one of 8
    let frame = (W * H * 3) as usize;
    assert!(t.stats.max_batch_bytes < 17 * (frame + 100));
    // The unfinished row group never holds much more than one row group of frames.
    assert!(t.stats.max_buffered_bytes < 3 * 32 * frame, "{:?}", t.stats);
    let table = Table::read(&out.join("camera.color.image_raw.parquet")).unwrap();
    assert_eq!(table.row_groups, 4);
    assert_eq!(t.stats.row_groups, 4);
    let data = table.column("data").as_binary::<i32>();
    assert_eq!(data.value(77), &pixels(77)[..]);
    let publish = times(table.column("publish_time"));
    let log_times = table.log_times();
    assert_eq!(publish[5], log_times[5] - 1000);

    // A byte budget of three frames makes batches of three rows.
    let out2 = dir.path().join("out2");
    let options = ExportOptions {
        limits: BatchLimits {
            max_bytes: 3 * (frame + 100),
            ..BatchLimits::default()
        },
        ..ExportOptions::default()
    };
    let report = export_to(&log, &out2, &options);
    assert_eq!(report.topics[0].stats.max_batch_rows, 3);
    assert_eq!(report.topics[0].stats.batches, 40);
}

// ---- bad channels: skipped or counted, the rest exported ----

/// An MCAP with a good `/good` channel, `/bad_schema` whose definition does not parse, and
/// `/some_short` whose every other message is cut short.
fn mixed_mcap(dir: &Path) -> PathBuf {
    let path = dir.join("mixed.mcap");
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let string = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
        .unwrap();
    let broken = w
        .add_schema("p/msg/Broken", "ros2msg", b"int32 x = \n{{{ oops")
        .unwrap();
    let good = w
        .add_channel(string, "/good", "cdr", &BTreeMap::new())
        .unwrap();
    let bad = w
        .add_channel(broken, "/bad_schema", "cdr", &BTreeMap::new())
        .unwrap();
    let short = w
        .add_channel(string, "/some_short", "cdr", &BTreeMap::new())
        .unwrap();
    let msg = |s: &str| {
        let mut b = vec![0, 1, 0, 0];
        b.extend((s.len() as u32 + 1).to_le_bytes());
        b.extend(s.as_bytes());
        b.push(0);
        b
    };
    for i in 0..10u64 {
        for (k, ch) in [good, bad, short].into_iter().enumerate() {
            let t = 1_000_000 + i * 100 + k as u64;
            let mut data = msg(&format!("hello {i}"));
            if ch == short && i % 2 == 1 {
                data.truncate(7);
            }
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &data).unwrap();
        }
    }
    w.finish().unwrap();
    std::fs::write(&path, w.into_inner().into_inner()).unwrap();
    path
}

fn stderr_lines(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn cli_skips_an_undecodable_channel_counts_bad_messages_and_exports_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let log = mixed_mcap(dir.path());
    let out_dir = dir.path().join("out");
    let out = run(&[
        "export",
        log.to_str().unwrap(),
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    let err = stderr_lines(&out);
    assert_eq!(out.status.code(), Some(0), "{err:?}");
    assert_eq!(err.len(), 2, "{err:?}");
    assert!(
        err[0].starts_with(&format!("warning: {}: topic /bad_schema: ", log.display()))
            && err[0].contains("first message at log time 1000001 ns")
            && err[0].contains("line 1"),
        "{}",
        err[0]
    );
    assert!(
        err[1].starts_with(&format!(
            "warning: {}: topic /some_short: message at log time 1000102 ns",
            log.display()
        )),
        "{}",
        err[1]
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("/good: 10 rows"), "{stdout}");
    assert!(
        stdout.contains("/some_short: 5 rows, 5 messages not decoded"),
        "{stdout}"
    );
    assert!(stdout.contains("/bad_schema: skipped"), "{stdout}");
    let good = Table::read(&out_dir.join("good.parquet")).unwrap();
    let data = good.column("data").as_string::<i32>();
    assert_eq!(data.value(3), "hello 3");
    let short = Table::read(&out_dir.join("some_short.parquet")).unwrap();
    assert_eq!(short.column("data").as_string::<i32>().value(1), "hello 2");
    let mut files: Vec<String> = std::fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["good.parquet", "some_short.parquet"]);
}

#[test]
fn cli_exports_camera_topics_with_the_documented_file_names() {
    let log = external("fiducials-camera-bags/fiducial_slam/test/aruco_images.bag");
    let dir = tempfile::tempdir().unwrap();
    let out = run(&[
        "export",
        log.to_str().unwrap(),
        "-o",
        dir.path().to_str().unwrap(),
        "--topic",
        "/raspicam_node/camera_info",
        "--topic",
        "/raspicam_node/image/compressed",
    ]);
    assert_eq!(out.status.code(), Some(0), "{:?}", stderr_lines(&out));
    assert!(out.stderr.is_empty(), "{:?}", stderr_lines(&out));
    let info = Table::read(&dir.path().join("raspicam_node.camera_info.parquet")).unwrap();
    assert_eq!(info.batch.num_rows(), 15);
    let image = Table::read(&dir.path().join("raspicam_node.image.compressed.parquet")).unwrap();
    assert_eq!(image.batch.num_rows(), 1);
    let jpeg = image.column("data").as_binary::<i32>().value(0);
    assert_eq!(jpeg.len(), 593883);
    assert_eq!(&jpeg[..2], &[0xff, 0xd8]);
    assert_eq!(
        check_summary(
            "fiducials-camera-bags",
            "fiducial_slam/test/aruco_images.bag",
            dir.path()
        ),
        16
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("/raspicam_node/camera_info: 15 rows -> "),
        "{stdout}"
    );
    assert!(stdout.contains("2 of 2 topics written"), "{stdout}");
}

#[test]
fn cli_bad_input_is_one_error_line_and_exit_2() {
    let log = external("robot-calibration-bags/launch/calibration_poses.bag");
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().to_str().unwrap();
    let cases: [(Vec<&str>, &str); 4] = [
        (
            vec!["export", log.to_str().unwrap(), "-o", o, "--topic", "/nope"],
            "no topic \"/nope\" in the recording (it has: calibration_joint_states)",
        ),
        (
            vec![
                "export",
                log.to_str().unwrap(),
                "-o",
                o,
                "--start",
                "20",
                "--end",
                "10",
            ],
            "empty time range: start 20 ns is after end 10 ns",
        ),
        (
            vec!["export", env!("CARGO_MANIFEST_DIR"), "-o", o],
            "not a recording",
        ),
        (
            vec!["export", "/nonexistent/run.mcap", "-o", o],
            "/nonexistent/run.mcap",
        ),
    ];
    for (args, needle) in cases {
        let out = run(&args);
        let err = stderr_lines(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err:?}");
        assert_eq!(err.len(), 1, "{args:?}: {err:?}");
        assert!(
            err[0].starts_with("error: ") && err[0].contains(needle),
            "{}",
            err[0]
        );
        assert!(!err[0].contains("panicked"));
    }
    // A start as a decimal number of seconds is not accepted: the unit is nanoseconds.
    let out = run(&["export", log.to_str().unwrap(), "-o", o, "--start", "1.5"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written"
    );
}

#[test]
fn cli_a_recording_with_nothing_decodable_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.mcap");
    let mut w = mcap::WriteOptions::new()
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let s = w.add_schema("p/msg/X", "jsonschema", b"{}").unwrap();
    let ch = w.add_channel(s, "/x", "json", &BTreeMap::new()).unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 5,
        publish_time: 5,
    };
    w.write_to_known_channel(&header, b"{}").unwrap();
    w.finish().unwrap();
    std::fs::write(&path, w.into_inner().into_inner()).unwrap();
    let out_dir = dir.path().join("out");
    let out = run(&[
        "export",
        path.to_str().unwrap(),
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    let err = stderr_lines(&out);
    assert_eq!(out.status.code(), Some(2), "{err:?}");
    assert!(
        err[0].starts_with("warning: ")
            && err[0].contains("topic /x")
            && err[0].contains("log time 5 ns"),
        "{err:?}"
    );
    assert!(
        err.last().unwrap().starts_with("error: ")
            && err.last().unwrap().contains("none of its 1 topics"),
        "{err:?}"
    );
}

// ---- the peer: pyarrow reads our files, rosbags decodes the recording ----

fn peer(out_dir: &Path, log: &Path) -> J {
    let python = std::env::var("DUPLO_PYTHON")
        .expect("DUPLO_PYTHON is not set: run scripts/test, or point it at a Python with rosbags and pyarrow");
    let script = format!(
        "{}/tests/peers/pyarrow_export.py",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = Command::new(&python)
        .arg(&script)
        .arg(out_dir)
        .arg(log)
        .output()
        .unwrap_or_else(|e| panic!("running {python} {script}: {e}"));
    assert!(
        out.status.success(),
        "{script} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("peer prints JSON")
}

#[test]
fn pyarrow_reads_our_tables_and_they_equal_what_rosbags_decodes() {
    let cases = [
        ("robot-calibration-bags/launch/calibration_poses.bag", 61),
        (
            "fiducials-camera-bags/fiducial_slam/test/aruco_images.bag",
            16,
        ),
        (
            "fiducials-camera-bags/fiducial_slam/test/aruco_transforms.bag",
            1,
        ),
        ("evo-tf-bags/test/data/tf_example.bag", 518),
        ("evo-tf-bags/test/data/tf_example", 518),
        ("rosbags-rs-all-types/tests/test_bags/test_bag_mcap", 188),
        ("rosbags-rs-all-types/tests/test_bags/test_bag_sqlite3", 188),
    ];
    let mut failures = Vec::new();
    for (rel, rows) in cases {
        let log = external(rel);
        let dir = tempfile::tempdir().unwrap();
        let report = export_to(&log, dir.path(), &ExportOptions::default());
        let summary = peer(dir.path(), &log);
        if summary["rows"] != rows || summary["mismatch_count"] != 0 {
            failures.push(format!("{rel}: {summary}"));
            continue;
        }
        assert_eq!(summary["tables"], report.topics.len(), "{rel}");
        assert_eq!(
            summary["run_ids"],
            serde_json::json!([report.run_id]),
            "{rel}"
        );
        assert!(
            summary["values"].as_u64().unwrap() > rows,
            "{rel}: {summary}"
        );
        assert!(
            summary["schema_version"]
                .as_object()
                .unwrap()
                .values()
                .all(|v| v == "1"),
            "{rel}"
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---- damage: what was readable is kept; strict leaves nothing behind ----

#[test]
fn a_truncated_recording_exports_every_complete_message_and_strict_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let good = image_mcap(dir.path(), 60);
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();

    let out = dir.path().join("out");
    let report = export_to(&cut, &out, &ExportOptions::default());
    assert!(!report.warnings.is_empty(), "the damage is a warning");
    assert!(
        report.warnings.iter().any(|w| w.contains("cut.mcap")),
        "{:?}",
        report.warnings
    );
    let rows = report.topics[0].rows;
    assert!((10..60).contains(&rows), "{rows}");
    let table = Table::read(&out.join("camera.color.image_raw.parquet")).unwrap();
    let data = table.column("data").as_binary::<i32>();
    for i in 0..rows as usize {
        assert_eq!(data.value(i), &pixels(i as u32)[..], "frame {i}");
    }

    // A flipped byte inside a later chunk: a CRC mismatch, an error with `strict`, after the
    // table was started. The half-written file is removed.
    let mut flipped = bytes.clone();
    let at = bytes.len() * 3 / 4;
    flipped[at] ^= 0xff;
    let bad = dir.path().join("flipped.mcap");
    std::fs::write(&bad, &flipped).unwrap();
    let lenient = export_to(&bad, &dir.path().join("lenient"), &ExportOptions::default());
    assert!(
        lenient.warnings.iter().any(|w| w.contains("CRC")),
        "{:?}",
        lenient.warnings
    );
    assert!(lenient.topics[0].rows < 60 && lenient.topics[0].rows > 0);
    let strict_out = dir.path().join("strict");
    let rec = ingest::open(&bad, &OpenOptions { strict: true }).expect("the head is readable");
    let err = export(&rec, &strict_out, &ExportOptions::default()).expect_err("strict");
    assert!(err.is_bad_input(), "{err}");
    assert!(
        err.to_string().contains("flipped.mcap") && err.to_string().contains("CRC"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&strict_out).unwrap().collect();
    assert!(left.is_empty(), "no .parquet and no .tmp left: {left:?}");
}

// ---- no panics: whatever the decoder accepts, the builders take ----

#[test]
fn every_mutation_the_decoder_accepts_fits_the_columns_of_its_type() {
    use duplo_batch::msg::{ChannelSchema, Registry};
    use duplo_batch::output::MessageColumns;
    use duplo_batch::output::schema::message_fields;

    let log = external("rosbags-rs-all-types/tests/test_bags/test_bag_mcap");
    let rec = ingest::open(&log, &OpenOptions::default()).unwrap();
    let registry = Registry::shared().unwrap();
    let (mut accepted, mut rejected) = (0, 0);
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    for m in rec.messages(&ReadFilter::all()) {
        let m = m.unwrap();
        let ch = &rec.channels()[m.channel];
        let schema = ch.schema.as_ref().unwrap();
        let decoder = registry
            .decoder_for(&ChannelSchema {
                type_name: &ch.message_type,
                message_encoding: &ch.message_encoding,
                schema_encoding: &schema.encoding,
                schema: &schema.data,
            })
            .unwrap();
        let mut columns = MessageColumns::new(decoder.layout(), 4);
        for k in 0..40 {
            let mut data = m.data.clone();
            match k % 3 {
                0 => data.truncate(next() as usize % (data.len() + 1)),
                1 => {
                    let at = 4 + next() as usize % (data.len() - 4).max(1);
                    if let Some(b) = data.get_mut(at) {
                        *b = next() as u8;
                    }
                }
                _ => data.extend((0..next() % 9).map(|_| next() as u8)),
            }
            match decoder.decode(&data) {
                Ok(value) => {
                    columns
                        .append(&value)
                        .unwrap_or_else(|e| panic!("{}: {e:?}", ch.topic));
                    accepted += 1;
                }
                Err(_) => rejected += 1,
            }
        }
        let arrays = columns
            .finish()
            .unwrap_or_else(|e| panic!("{}: {e:?}", ch.topic));
        let fields = message_fields(decoder.layout());
        assert_eq!(arrays.len(), fields.len(), "{}", ch.topic);
        for (a, f) in arrays.iter().zip(fields.iter()) {
            assert_eq!(a.data_type(), f.data_type(), "{}.{}", ch.topic, f.name());
        }
    }
    assert!(
        accepted > 500 && rejected > 500,
        "{accepted} accepted, {rejected} rejected"
    );
}

// ---- a time range outside the recording ----

#[test]
fn a_range_outside_the_recording_warns_with_its_range_and_spots_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let log = image_mcap(dir.path(), 60);
    let (first, last) = (1_700_000_000_000_000_000i64, 1_700_000_001_947_000_000i64);
    // Through the library: a start before the first message, an end inside.
    let options = ExportOptions {
        start_ns: Some(first - 5),
        end_ns: Some(last - 1),
        ..ExportOptions::default()
    };
    let report = export_to(&log, &dir.path().join("lib"), &options);
    assert_eq!(
        report.warnings,
        [format!(
            "{}: export start {} ns lies outside the recording, which spans {first} to {last} ns",
            log.display(),
            first - 5
        )]
    );
    assert_eq!(report.topics[0].rows, 59);
    // Through the command line, in seconds: both ends named, with what they would be in ns;
    // stderr is no terminal, so no progress bar is drawn between the warnings.
    let out_dir = dir.path().join("cli");
    let out = run(&[
        "export",
        log.to_str().unwrap(),
        "-o",
        out_dir.to_str().unwrap(),
        "--start",
        "1700000000",
        "--end",
        "1700000002",
    ]);
    assert_eq!(out.status.code(), Some(0), "{:?}", stderr_lines(&out));
    let seconds = |which: &str, s: i64| {
        format!(
            "warning: {}: export {which} {s} ns lies outside the recording, which spans {first} to {last} ns; {s} looks like seconds, not nanoseconds ({s} s is {s}000000000 ns)",
            log.display()
        )
    };
    assert_eq!(
        stderr_lines(&out),
        [
            seconds("start", 1_700_000_000),
            seconds("end", 1_700_000_002)
        ]
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("/camera/color/image_raw: 0 rows"),
        "{stdout}"
    );
}
