//! The synth recorder against three readers: ours (`duplo_batch::ingest`), Python `mcap` +
//! `mcap-ros2-support`, and Python `rosbags` — each reading only the file (the schemas we
//! embed, not a type store of its own). One recording holds every type the synth writes:
//! rgb8 and 16UC1 images with known pixel patterns, camera info, UR5 + gripper joint states,
//! `/tf` and `/tf_static`, execution events, ground-truth brick states and fault labels, the
//! attachment `target.yaml` and the metadata record `duplo`. Every field must come back as
//! written; the peer script also validates CRCs and the summary section (statistics, chunk,
//! attachment and metadata indexes) against a full pass over the records.
//!
//! The peers come from `tests/requirements.txt` (`DUPLO_PYTHON`, set by `scripts/test`). A
//! missing peer fails these tests; they are never skipped.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
use duplo_batch::msg::typed::{
    CameraInfo, Header, Image, JointState, RegionOfInterest, TfMessage, TransformStamped,
};
use duplo_batch::msg::{
    BrickState, BrickStateArray, ExecutionEvent, FaultLabel, Pose, TypedMessage, WireFormat,
};
use duplo_batch::robot::GripperModel;
use duplo_batch::robot::ur5::UR5_JOINT_NAMES;
use duplo_batch::synth::record::{
    LIBRARY, PipelinedRecorder, RecordError, RecordSummary, Recorder, RecorderOptions,
};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

const T0: i64 = 1_765_000_000_000_000_000;
const W: u32 = 32;
const H: u32 = 24;
const CAMERA_FRAME: &str = "camera_color_optical_frame";
const TARGET_YAML: &[u8] = b"blocks:\n  - {name: b1, type: brick_2x4, color: red, pos: [0.0, 0.0, 0.0], rotation: [0, 0, 0]}\n";

/// One recorded message of any type the synth writes (a test table: size does not matter).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
enum Msg {
    Image(Image),
    CameraInfo(CameraInfo),
    Joints(JointState),
    Tf(TfMessage),
    Event(ExecutionEvent),
    Bricks(BrickStateArray),
    Fault(FaultLabel),
}

#[derive(Debug, Clone, PartialEq)]
struct Entry {
    topic: &'static str,
    log_time_ns: i64,
    msg: Msg,
}

fn rgb_image(t: i64, k: u32) -> Image {
    let mut data = Vec::with_capacity((W * H * 3) as usize);
    for y in 0..H {
        for x in 0..W {
            data.extend([(x * 8) as u8, (y * 10 + k) as u8, ((x + y) * 3) as u8]);
        }
    }
    Image {
        header: Header::new(t, CAMERA_FRAME),
        height: H,
        width: W,
        encoding: "rgb8".into(),
        is_bigendian: false,
        step: W * 3,
        data,
    }
}

fn depth_image(t: i64, k: u32) -> Image {
    let data = (0..W * H)
        .flat_map(|i| ((500 + i + k) as u16).to_le_bytes())
        .collect();
    Image {
        header: Header::new(t, CAMERA_FRAME),
        height: H,
        width: W,
        encoding: "16UC1".into(),
        is_bigendian: false,
        step: W * 2,
        data,
    }
}

fn camera_info(t: i64) -> CameraInfo {
    CameraInfo {
        header: Header::new(t, CAMERA_FRAME),
        height: H,
        width: W,
        distortion_model: "plumb_bob".into(),
        d: vec![0.01, -0.02, 0.0, 0.0, 0.003],
        k: [30.5, 0.0, 16.0, 0.0, 30.5, 12.0, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            30.5, 0.0, 16.0, 0.0, 0.0, 30.5, 12.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest {
            x_offset: 1,
            y_offset: 2,
            height: 20,
            width: 30,
            do_rectify: true,
        },
    }
}

fn joints(t: i64, k: u32) -> JointState {
    let s = f64::from(k) * 0.01;
    JointState {
        header: Header::new(t, ""),
        name: UR5_JOINT_NAMES
            .iter()
            .chain(GripperModel::Robotiq2F85.joint_names())
            .map(|j| (*j).to_owned())
            .collect(),
        position: (0..7).map(|j| (s + f64::from(j)).sin() * 0.5).collect(),
        velocity: (0..7).map(|j| (s + f64::from(j)).cos() * 0.1).collect(),
        effort: Vec::new(),
    }
}

fn transform(t: i64, parent: &str, child: &str, z: f64, qz: f64) -> TransformStamped {
    let qw = (1.0 - qz * qz).sqrt();
    TransformStamped {
        header: Header::new(t, parent),
        child_frame_id: child.into(),
        translation: [0.1, -0.25, z],
        rotation: [0.0, 0.0, qz, qw],
    }
}

fn brick(name: &str, z: f64, attached_to: &str) -> BrickState {
    BrickState {
        name: name.into(),
        brick_type: "brick_2x4".into(),
        color: "red".into(),
        pose: Pose {
            position: [0.4, 0.05, z],
            orientation: [0.0, 0.0, 0.38268343236508984, 0.9238795325112867],
        },
        attached_to: attached_to.into(),
    }
}

/// The recording, in log-time order (all times distinct so every reader agrees on order).
fn entries() -> Vec<Entry> {
    let mut out = vec![Entry {
        topic: "/tf_static",
        log_time_ns: T0,
        msg: Msg::Tf(TfMessage {
            transforms: vec![
                transform(T0, "base", "assembly_plate", 0.0, 0.0),
                transform(
                    T0,
                    "base",
                    CAMERA_FRAME,
                    0.8,
                    std::f64::consts::FRAC_1_SQRT_2,
                ),
            ],
        }),
    }];
    out.push(Entry {
        topic: "/assembly/event",
        log_time_ns: T0 + 1,
        msg: Msg::Event(ExecutionEvent {
            stamp_nanos: T0 + 1,
            step: 0,
            brick: String::new(),
            state: "PLAN".into(),
            attempt: 1,
            result: "ok".into(),
            detail: "7 bricks, 1 unit".into(),
        }),
    });
    for k in 0..3u32 {
        let t = T0 + 1_000_000 + i64::from(k) * 33_333_333;
        out.push(Entry {
            topic: "/camera/color/image_raw",
            log_time_ns: t,
            msg: Msg::Image(rgb_image(t, k)),
        });
        out.push(Entry {
            topic: "/camera/aligned_depth_to_color/image_raw",
            log_time_ns: t + 1,
            msg: Msg::Image(depth_image(t, k)),
        });
        out.push(Entry {
            topic: "/camera/color/camera_info",
            log_time_ns: t + 2,
            msg: Msg::CameraInfo(camera_info(t)),
        });
        for j in 0..4u32 {
            let tj = t + 3 + i64::from(j) * 8_000_000;
            out.push(Entry {
                topic: "/joint_states",
                log_time_ns: tj,
                msg: Msg::Joints(joints(tj, k * 4 + j)),
            });
        }
        let tt = t + 4;
        out.push(Entry {
            topic: "/tf",
            log_time_ns: tt,
            msg: Msg::Tf(TfMessage {
                transforms: vec![transform(tt, "base", "tool0", 0.3, 0.1 * f64::from(k))],
            }),
        });
    }
    let tg = T0 + 200_000_000;
    out.push(Entry {
        topic: "/gt/bricks",
        log_time_ns: tg,
        msg: Msg::Bricks(BrickStateArray {
            header: Header::new(tg, "base"),
            bricks: vec![
                brick("b1", 0.0096, BrickState::ATTACHED_ASSEMBLY),
                brick("b2", 0.12, BrickState::ATTACHED_GRIPPER),
                brick("b3", 0.0096, BrickState::ATTACHED_PICK),
            ],
        }),
    });
    out.push(Entry {
        topic: "/gt/faults",
        log_time_ns: tg + 1,
        msg: Msg::Fault(FaultLabel {
            stamp_nanos: tg + 1,
            step: 1,
            brick: "b2".into(),
            mode: "off_center_closure".into(),
            magnitude: 0.004,
            detail: "grasp offset along x".into(),
        }),
    });
    out.push(Entry {
        topic: "/assembly/event",
        log_time_ns: tg + 2,
        msg: Msg::Event(ExecutionEvent {
            stamp_nanos: tg + 2,
            step: 1,
            brick: "b2".into(),
            state: "GRASP".into(),
            attempt: 2,
            result: "retry".into(),
            detail: "slipped".into(),
        }),
    });
    out.sort_by_key(|e| e.log_time_ns);
    out
}

fn duplo_metadata() -> BTreeMap<String, String> {
    BTreeMap::from([
        ("robot".into(), "ur5".into()),
        ("seed".into(), "7".into()),
        ("tier".into(), "1".into()),
        ("pipeline".into(), "ur5-realsense".into()),
    ])
}

/// The calls, on a plain or a pipelined recorder.
trait Sink {
    fn put(&mut self, e: &Entry) -> Result<(), RecordError>;
    fn extras(&mut self) -> Result<(), RecordError>;
}

macro_rules! impl_sink {
    ($t:ty) => {
        impl Sink for $t {
            fn put(&mut self, e: &Entry) -> Result<(), RecordError> {
                let (topic, t) = (e.topic, e.log_time_ns);
                match &e.msg {
                    Msg::Image(m) => self.write(topic, t, m),
                    Msg::CameraInfo(m) => self.write(topic, t, m),
                    Msg::Joints(m) => self.write(topic, t, m),
                    Msg::Tf(m) => self.write(topic, t, m),
                    Msg::Event(m) => self.write(topic, t, m),
                    Msg::Bricks(m) => self.write(topic, t, m),
                    Msg::Fault(m) => self.write(topic, t, m),
                }
            }
            fn extras(&mut self) -> Result<(), RecordError> {
                self.attachment("target.yaml", "application/yaml", T0, TARGET_YAML)?;
                self.metadata("duplo", &duplo_metadata())
            }
        }
    };
}
impl_sink!(Recorder);
impl_sink!(PipelinedRecorder);

fn fill(sink: &mut impl Sink) {
    sink.extras().expect("extras");
    for e in entries() {
        sink.put(&e).expect("write");
    }
}

fn options() -> RecorderOptions {
    // Small chunks, so the file has several and the chunk indexes are exercised.
    RecorderOptions {
        chunk_size_bytes: 4096,
        ..RecorderOptions::default()
    }
}

fn record(path: &Path) -> RecordSummary {
    let mut rec = Recorder::create(path, &options()).expect("create");
    fill(&mut rec);
    rec.finish().expect("finish")
}

fn record_pipelined(path: &Path) -> RecordSummary {
    let rec = Recorder::create(path, &options()).expect("create");
    let mut rec = PipelinedRecorder::spawn(rec, 3).expect("spawn");
    fill(&mut rec);
    rec.finish().expect("finish")
}

fn type_name(msg: &Msg) -> &'static str {
    match msg {
        Msg::Image(_) => Image::TYPE_NAME,
        Msg::CameraInfo(_) => CameraInfo::TYPE_NAME,
        Msg::Joints(_) => JointState::TYPE_NAME,
        Msg::Tf(_) => TfMessage::TYPE_NAME,
        Msg::Event(_) => ExecutionEvent::TYPE_NAME,
        Msg::Bricks(_) => BrickStateArray::TYPE_NAME,
        Msg::Fault(_) => FaultLabel::TYPE_NAME,
    }
}

fn decode_like(want: &Msg, bytes: &[u8]) -> Msg {
    let f = WireFormat::Cdr;
    let r = match want {
        Msg::Image(_) => Image::decode(bytes, f).map(Msg::Image),
        Msg::CameraInfo(_) => CameraInfo::decode(bytes, f).map(Msg::CameraInfo),
        Msg::Joints(_) => JointState::decode(bytes, f).map(Msg::Joints),
        Msg::Tf(_) => TfMessage::decode(bytes, f).map(Msg::Tf),
        Msg::Event(_) => ExecutionEvent::decode(bytes, f).map(Msg::Event),
        Msg::Bricks(_) => BrickStateArray::decode(bytes, f).map(Msg::Bricks),
        Msg::Fault(_) => FaultLabel::decode(bytes, f).map(Msg::Fault),
    };
    r.unwrap_or_else(|e| panic!("{}: {e}", type_name(want)))
}

#[test]
fn our_reader_reads_back_every_value_attachment_and_metadata() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("run.mcap");
    let summary = record(&path);
    let rec = ingest::open(&path, &OpenOptions { strict: true }).expect("opens");
    assert!(rec.warnings().is_empty(), "{:?}", rec.warnings().as_slice());
    assert_eq!(rec.info().library, LIBRARY);
    assert_eq!(rec.info().profile, "ros2");
    assert!(rec.info().indexed, "summary present");
    assert!(rec.info().chunk_count > 1, "{}", rec.info().chunk_count);
    assert_eq!(rec.info().compression, ["zstd"]);
    let want = entries();
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for e in &want {
        *counts.entry(e.topic.into()).or_default() += 1;
    }
    assert_eq!(summary.messages, counts);
    for c in rec.channels() {
        let schema = c.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "ros2msg", "{}", c.topic);
        assert_eq!(schema.name, c.message_type);
        assert_eq!(c.message_encoding, "cdr");
        assert_eq!(Some(&c.message_count), counts.get(&c.topic), "{}", c.topic);
    }
    let mut sequences: BTreeMap<String, u32> = BTreeMap::new();
    let got: Vec<_> = rec
        .messages(&ReadFilter::all())
        .map(|m| m.expect("message"))
        .collect();
    assert_eq!(got.len(), want.len());
    for (m, e) in got.iter().zip(&want) {
        let ch = &rec.channels()[m.channel];
        assert_eq!((ch.topic.as_str(), m.log_time_ns), (e.topic, e.log_time_ns));
        assert_eq!(ch.message_type, type_name(&e.msg));
        assert_eq!(m.publish_time_ns, m.log_time_ns);
        let seq = sequences.entry(ch.topic.clone()).or_default();
        assert_eq!(m.sequence, *seq, "{}", ch.topic);
        *seq += 1;
        assert_eq!(decode_like(&e.msg, &m.data), e.msg, "{}", e.topic);
    }
    let [att] = rec.attachments() else {
        panic!("one attachment")
    };
    assert_eq!(
        (
            att.name.as_str(),
            att.media_type.as_str(),
            att.data.as_slice()
        ),
        ("target.yaml", "application/yaml", TARGET_YAML)
    );
    assert_eq!((att.log_time_ns, att.create_time_ns), (T0, T0));
    let [meta] = rec.metadata() else {
        panic!("one metadata record")
    };
    assert_eq!(
        (meta.name.as_str(), &meta.entries),
        ("duplo", &duplo_metadata())
    );
}

// ---- expected values as the Python readers print them ----

fn blob(b: &[u8]) -> Value {
    let hex: String = Sha256::digest(b)
        .iter()
        .map(|x| format!("{x:02x}"))
        .collect();
    json!({"len": b.len(), "sha256": hex})
}

fn stamp(nanos: i64) -> Value {
    json!({"sec": nanos.div_euclid(1_000_000_000), "nanosec": nanos.rem_euclid(1_000_000_000)})
}

fn header_json(h: &Header) -> Value {
    json!({"stamp": stamp(h.stamp_nanos), "frame_id": h.frame_id})
}

fn xyz(v: &[f64; 3]) -> Value {
    json!({"x": v[0], "y": v[1], "z": v[2]})
}

fn xyzw(v: &[f64; 4]) -> Value {
    json!({"x": v[0], "y": v[1], "z": v[2], "w": v[3]})
}

fn expected(msg: &Msg) -> Value {
    match msg {
        Msg::Image(m) => json!({
            "header": header_json(&m.header), "height": m.height, "width": m.width,
            "encoding": m.encoding, "is_bigendian": u8::from(m.is_bigendian), "step": m.step,
            "data": blob(&m.data),
        }),
        Msg::CameraInfo(m) => json!({
            "header": header_json(&m.header), "height": m.height, "width": m.width,
            "distortion_model": m.distortion_model, "d": m.d, "k": m.k, "r": m.r, "p": m.p,
            "binning_x": m.binning_x, "binning_y": m.binning_y,
            "roi": {"x_offset": m.roi.x_offset, "y_offset": m.roi.y_offset,
                    "height": m.roi.height, "width": m.roi.width,
                    "do_rectify": m.roi.do_rectify},
        }),
        Msg::Joints(m) => json!({
            "header": header_json(&m.header), "name": m.name, "position": m.position,
            "velocity": m.velocity, "effort": m.effort,
        }),
        Msg::Tf(m) => json!({
            "transforms": m.transforms.iter().map(|t| json!({
                "header": header_json(&t.header), "child_frame_id": t.child_frame_id,
                "transform": {"translation": xyz(&t.translation), "rotation": xyzw(&t.rotation)},
            })).collect::<Vec<_>>(),
        }),
        Msg::Event(m) => json!({
            "stamp": stamp(m.stamp_nanos), "step": m.step, "brick": m.brick, "state": m.state,
            "attempt": m.attempt, "result": m.result, "detail": m.detail,
        }),
        Msg::Bricks(m) => json!({
            "header": header_json(&m.header),
            "bricks": m.bricks.iter().map(|b| json!({
                "name": b.name, "type": b.brick_type, "color": b.color,
                "pose": {"position": xyz(&b.pose.position),
                         "orientation": xyzw(&b.pose.orientation)},
                "attached_to": b.attached_to,
            })).collect::<Vec<_>>(),
        }),
        Msg::Fault(m) => json!({
            "stamp": stamp(m.stamp_nanos), "step": m.step, "brick": m.brick, "mode": m.mode,
            "magnitude": m.magnitude, "detail": m.detail,
        }),
    }
}

/// Field-by-field comparison; numbers as f64 (JSON float text may differ by an ulp), a
/// `bool` field may come back as 0/1.
fn diff(got: &Value, want: &Value, path: &str, out: &mut Vec<String>) {
    match (got, want) {
        (Value::Object(g), Value::Object(w)) => {
            let gk: Vec<_> = g.keys().collect();
            let wk: Vec<_> = w.keys().collect();
            if gk != wk {
                out.push(format!("{path}: fields {gk:?}, want {wk:?}"));
            }
            for (k, wv) in w {
                if let Some(gv) = g.get(k) {
                    diff(gv, wv, &format!("{path}.{k}"), out);
                }
            }
        }
        (Value::Array(g), Value::Array(w)) => {
            if g.len() != w.len() {
                out.push(format!("{path}: {} elements, want {}", g.len(), w.len()));
            }
            for (i, (gv, wv)) in g.iter().zip(w).enumerate() {
                diff(gv, wv, &format!("{path}[{i}]"), out);
            }
        }
        (Value::Number(g), Value::Number(w)) => {
            let (g, w) = (
                g.as_f64().unwrap_or(f64::NAN),
                w.as_f64().unwrap_or(f64::NAN),
            );
            if (g - w).abs() > 1e-12 * w.abs().max(1.0) {
                out.push(format!("{path}: {g}, want {w}"));
            }
        }
        (Value::Number(g), Value::Bool(w)) if g.as_u64() == Some(u64::from(*w)) => {}
        _ if got == want => {}
        _ => out.push(format!("{path}: {got}, want {want}")),
    }
}

fn run_peer(path: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/synth_record_read.py");
    let out = Command::new(common::python("rosbags, mcap, mcap_ros2, numpy"))
        .arg(script)
        .arg(path)
        .output()
        .expect("runs python");
    assert!(
        out.status.success(),
        "peer script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("peer prints JSON")
}

fn check_reader(name: &str, got: &Value, want: &[Entry], with_sequences: bool) {
    let got = got.as_array().unwrap_or_else(|| panic!("{name}: no list"));
    assert_eq!(got.len(), want.len(), "{name}: message count");
    let mut failures = Vec::new();
    let mut sequences: BTreeMap<&str, u64> = BTreeMap::new();
    for (g, e) in got.iter().zip(want) {
        let at = format!("{name} {} @{}", e.topic, e.log_time_ns);
        assert_eq!(g["topic"], e.topic, "{at}");
        assert_eq!(g["log_time_ns"].as_i64(), Some(e.log_time_ns), "{at}");
        assert_eq!(g["type"], type_name(&e.msg), "{at}");
        if with_sequences {
            let seq = sequences.entry(e.topic).or_default();
            assert_eq!(g["sequence"].as_u64(), Some(*seq), "{at}");
            *seq += 1;
            assert_eq!(g["publish_time_ns"], g["log_time_ns"], "{at}");
            assert_eq!(g["schema_encoding"], "ros2msg", "{at}");
            assert_eq!(g["message_encoding"], "cdr", "{at}");
        }
        diff(&g["value"], &expected(&e.msg), &at, &mut failures);
    }
    assert!(
        failures.is_empty(),
        "{name}: {} differences:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn python_mcap_ros2_and_rosbags_decode_every_field_and_the_summary_validates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("run.mcap");
    record(&path);
    let peer = run_peer(&path);
    let want = entries();
    check_reader("mcap_ros2", &peer["mcap_ros2"], &want, true);
    check_reader("rosbags", &peer["rosbags"], &want, false);
    assert_eq!(
        peer["header"],
        json!({"library": LIBRARY, "profile": "ros2"})
    );
    let mut att = blob(TARGET_YAML);
    if let Some(obj) = att.as_object_mut() {
        obj.insert("name".into(), json!("target.yaml"));
        obj.insert("media_type".into(), json!("application/yaml"));
        obj.insert("log_time".into(), json!(T0));
        obj.insert("create_time".into(), json!(T0));
    }
    assert_eq!(peer["attachments"], json!([att]));
    assert_eq!(
        peer["metadata"],
        json!([{"name": "duplo", "metadata": duplo_metadata()}])
    );
    let validation = &peer["validation"];
    assert_eq!(validation["problems"], json!([]), "{validation}");
    assert_eq!(validation["messages"].as_u64(), Some(want.len() as u64));
    assert!(validation["chunks"].as_u64() > Some(1), "{validation}");
}

#[test]
fn same_calls_give_byte_identical_recordings_plain_or_pipelined() {
    let dir = tempfile::tempdir().expect("tempdir");
    let paths: Vec<PathBuf> = ["a", "b", "c"]
        .iter()
        .map(|n| dir.path().join(format!("{n}.mcap")))
        .collect();
    let a = record(&paths[0]);
    let b = record(&paths[1]);
    let c = record_pipelined(&paths[2]);
    assert_eq!((a.bytes, &a.messages), (b.bytes, &b.messages));
    assert_eq!((a.bytes, &a.messages), (c.bytes, &c.messages));
    let bytes: Vec<Vec<u8>> = paths
        .iter()
        .map(|p| std::fs::read(p).expect("read"))
        .collect();
    assert!(bytes[0] == bytes[1], "two plain recordings differ");
    assert!(bytes[0] == bytes[2], "the pipelined recording differs");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .filter(|n| n.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
