//! Interop with Python `mcap` + `mcap-ros2-support` as the *writer*: `mcap_ros2.writer.Writer`
//! encodes messages with its own CDR encoder from ros2msg schema text
//! (`tests/interop/write_mcap_ros2.py`) — raw rgb8 (padded rows) and 16UC1 images, camera info,
//! joint states (one with an empty `effort`) and TF — into zstd, lz4 and uncompressed MCAPs
//! with small chunks. Ours decodes every message with the typed fast paths, through the owned
//! iterator and through the borrowing `next_ref` + `ImageView`, and every field equals what
//! Python wrote: floats bit for bit, pixels byte for byte, times, strings, sequence numbers.
//!
//! The peers come from `tests/requirements.txt` (`scripts/test` installs them into `.venv` and
//! exports `DUPLO_PYTHON`). A missing peer fails this test; it is never skipped.

mod common;

use std::path::Path;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter, Recording};
use duplo_batch::msg::{
    CameraInfo, Header, Image, ImageView, JointState, TfMessage, TypedMessage, WireFormat,
};
use serde_json::Value;

fn write_with_mcap_ros2(path: &Path, compression: &str) -> Value {
    common::peer_json(
        "mcap, mcap_ros2.writer, numpy",
        "interop/write_mcap_ros2.py",
        &[path.as_os_str(), compression.as_ref()],
    )
}

fn u64s(v: &Value) -> Vec<u64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect()
}

fn bits(xs: &[f64]) -> Vec<u64> {
    xs.iter().map(|x| x.to_bits()).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn check_header(h: &Header, want: &Value, what: &str) {
    let sec = want["sec"].as_i64().unwrap();
    let nanosec = want["nanosec"].as_i64().unwrap();
    assert_eq!(
        h.stamp_nanos,
        sec * 1_000_000_000 + nanosec,
        "{what}: stamp"
    );
    assert_eq!(h.frame_id, want["frame_id"].as_str().unwrap(), "{what}");
    assert_eq!(h.seq, None, "{what}");
}

fn check_image(img: &ImageView<'_>, f: &Value, what: &str) {
    check_header(&img.header, &f["header"], what);
    assert_eq!(
        (
            u64::from(img.height),
            u64::from(img.width),
            img.encoding.as_str(),
            u64::from(img.is_bigendian),
            u64::from(img.step)
        ),
        (
            f["height"].as_u64().unwrap(),
            f["width"].as_u64().unwrap(),
            f["encoding"].as_str().unwrap(),
            f["is_bigendian"].as_u64().unwrap(),
            f["step"].as_u64().unwrap()
        ),
        "{what}"
    );
    let pixels = unhex(f["data_hex"].as_str().unwrap());
    assert_eq!(img.data.len(), pixels.len(), "{what}: pixel bytes");
    assert!(img.data == pixels.as_slice(), "{what}: pixels differ");
}

/// Decodes one message by its topic and compares every field with the manifest.
fn check_message(topic: &str, data: &[u8], f: &Value, what: &str) {
    match topic {
        "/camera/color/image_raw" | "/camera/aligned_depth_to_color/image_raw" => {
            let owned = Image::decode(data, WireFormat::Cdr).unwrap();
            let view = ImageView::decode(data, WireFormat::Cdr).unwrap();
            assert_eq!(owned.view(), view, "{what}");
            check_image(&view, f, what);
        }
        "/camera/color/camera_info" => {
            let m = CameraInfo::decode(data, WireFormat::Cdr).unwrap();
            check_header(&m.header, &f["header"], what);
            assert_eq!(
                (
                    u64::from(m.height),
                    u64::from(m.width),
                    m.distortion_model.as_str()
                ),
                (
                    f["height"].as_u64().unwrap(),
                    f["width"].as_u64().unwrap(),
                    f["distortion_model"].as_str().unwrap()
                ),
                "{what}"
            );
            assert_eq!(bits(&m.d), u64s(&f["d_bits"]), "{what}: d");
            assert_eq!(bits(&m.k), u64s(&f["k_bits"]), "{what}: k");
            assert_eq!(bits(&m.r), u64s(&f["r_bits"]), "{what}: r");
            assert_eq!(bits(&m.p), u64s(&f["p_bits"]), "{what}: p");
            assert_eq!(
                (u64::from(m.binning_x), u64::from(m.binning_y)),
                (
                    f["binning_x"].as_u64().unwrap(),
                    f["binning_y"].as_u64().unwrap()
                ),
                "{what}"
            );
            let roi = &f["roi"];
            assert_eq!(
                (
                    u64::from(m.roi.x_offset),
                    u64::from(m.roi.y_offset),
                    u64::from(m.roi.height),
                    u64::from(m.roi.width),
                    m.roi.do_rectify
                ),
                (
                    roi["x_offset"].as_u64().unwrap(),
                    roi["y_offset"].as_u64().unwrap(),
                    roi["height"].as_u64().unwrap(),
                    roi["width"].as_u64().unwrap(),
                    roi["do_rectify"].as_bool().unwrap()
                ),
                "{what}: roi"
            );
        }
        "/joint_states" => {
            let m = JointState::decode(data, WireFormat::Cdr).unwrap();
            check_header(&m.header, &f["header"], what);
            let names: Vec<&str> = f["name"]
                .as_array()
                .unwrap()
                .iter()
                .map(|n| n.as_str().unwrap())
                .collect();
            assert_eq!(m.name, names, "{what}: name");
            assert_eq!(bits(&m.position), u64s(&f["position_bits"]), "{what}");
            assert_eq!(bits(&m.velocity), u64s(&f["velocity_bits"]), "{what}");
            assert_eq!(bits(&m.effort), u64s(&f["effort_bits"]), "{what}");
        }
        "/tf" => {
            let m = TfMessage::decode(data, WireFormat::Cdr).unwrap();
            let want = f["transforms"].as_array().unwrap();
            assert_eq!(m.transforms.len(), want.len(), "{what}");
            for (i, (t, w)) in m.transforms.iter().zip(want).enumerate() {
                let what = format!("{what} transforms[{i}]");
                check_header(&t.header, &w["header"], &what);
                assert_eq!(t.child_frame_id, w["child_frame_id"].as_str().unwrap());
                assert_eq!(bits(&t.translation), u64s(&w["translation_bits"]), "{what}");
                assert_eq!(bits(&t.rotation), u64s(&w["rotation_bits"]), "{what}");
            }
        }
        other => panic!("{what}: unexpected topic {other}"),
    }
}

fn check_recording(rec: &Recording, manifest: &Value, key: &str) {
    let want = manifest["messages"].as_array().unwrap();
    assert!(
        rec.warnings().is_empty(),
        "{key}: {:?}",
        rec.warnings().as_slice()
    );
    assert_eq!(rec.message_count(), want.len() as u64, "{key}");
    for c in rec.channels() {
        let s = c.schema.as_ref().expect("schema");
        assert_eq!(
            (s.encoding.as_str(), c.message_encoding.as_str()),
            ("ros2msg", "cdr"),
            "{key} {}",
            c.topic
        );
    }
    let header = |m: &Value| {
        (
            m["topic"].as_str().unwrap().to_string(),
            m["log_time_ns"].as_i64().unwrap(),
            m["publish_time_ns"].as_i64().unwrap(),
            m["sequence"].as_u64().unwrap(),
        )
    };
    // The owned iterator.
    let mut n = 0;
    for (i, m) in rec.messages(&ReadFilter::all()).enumerate() {
        let m = m.unwrap_or_else(|e| panic!("{key}: {e}"));
        let w = &want[i];
        let topic = &rec.channels()[m.channel].topic;
        assert_eq!(
            (
                topic.clone(),
                m.log_time_ns,
                m.publish_time_ns,
                u64::from(m.sequence)
            ),
            header(w),
            "{key} #{i}"
        );
        check_message(topic, &m.data, &w["fields"], &format!("{key} #{i} {topic}"));
        n += 1;
    }
    assert_eq!(n, want.len(), "{key}: owned iterator");
    // The lending iterator: the same messages, bytes borrowed.
    let mut messages = rec.messages(&ReadFilter::all());
    let mut i = 0;
    while let Some(m) = messages.next_ref() {
        let m = m.unwrap_or_else(|e| panic!("{key}: {e}"));
        let w = &want[i];
        let topic = &rec.channels()[m.channel].topic;
        assert_eq!(
            (
                topic.clone(),
                m.log_time_ns,
                m.publish_time_ns,
                u64::from(m.sequence)
            ),
            header(w),
            "{key} #{i} (next_ref)"
        );
        check_message(topic, m.data, &w["fields"], &format!("{key} #{i} {topic}"));
        i += 1;
    }
    assert_eq!(i, want.len(), "{key}: next_ref");
    assert!(messages.warnings().is_empty(), "{key}");
}

#[test]
fn mcap_ros2_writer_recordings_decode_to_the_values_python_wrote() {
    let dir = tempfile::tempdir().unwrap();
    for compression in ["zstd", "lz4", "none"] {
        let path = dir.path().join(format!("mcap_ros2_{compression}.mcap"));
        let manifest = write_with_mcap_ros2(&path, compression);
        let rec = ingest::open(&path, &OpenOptions { strict: true })
            .unwrap_or_else(|e| panic!("{compression}: {e}"));
        assert!(
            rec.info().library.contains("mcap-ros2-support"),
            "{}",
            rec.info().library
        );
        assert!(
            rec.info().indexed,
            "{compression}: read through the summary"
        );
        assert!(
            rec.info().chunk_count > 3,
            "{compression}: {} chunks",
            rec.info().chunk_count
        );
        let want_compression = if compression == "none" {
            ""
        } else {
            compression
        };
        assert_eq!(
            rec.info().compression,
            vec![want_compression.to_string()],
            "{compression}"
        );
        let topics: Vec<&str> = rec.channels().iter().map(|c| c.topic.as_str()).collect();
        for t in [
            "/camera/color/image_raw",
            "/camera/aligned_depth_to_color/image_raw",
            "/camera/color/camera_info",
            "/joint_states",
            "/tf",
        ] {
            assert!(topics.contains(&t), "{compression}: {t} missing");
        }
        check_recording(&rec, &manifest, compression);
    }
}
