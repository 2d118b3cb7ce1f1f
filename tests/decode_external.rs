//! Definitions and messages from real recordings in `../shared/external/`: every schema the
//! rosbags-rs all-types bags carry (94 standard types) parses and resolves, and every message
//! that Python `rosbags` decodes from the external recordings decodes to the same values with
//! ours, from the definition the recording carries. The facts the data's SOURCE.md states are
//! checked through the typed decoders. Needs `DUPLO_PYTHON` (see `decode_rosbags.rs`).

mod common;
use common::external;

use std::collections::BTreeMap;

use common::{Case, channel, compare, run_peer};
use duplo_batch::msg::layout::resolve;
use duplo_batch::msg::msgdef::{Flavor, parse_msg};
use duplo_batch::msg::{
    CameraInfo, ChannelSchema, Image, ImageError, JointState, Registry, TfMessage, TypedMessage,
    WireFormat, raw_pixels,
};

const ALL_TYPES: &str = "rosbags-rs-all-types/tests/test_bags";

/// A schema record of an MCAP summary section: (name, encoding, data).
type SchemaRecord = (String, String, Vec<u8>);

fn mcap_str(b: &[u8], at: &mut usize) -> Option<Vec<u8>> {
    let len = u32::from_le_bytes(b.get(*at..*at + 4)?.try_into().ok()?) as usize;
    let s = b.get(*at + 4..*at + 4 + len)?.to_vec();
    *at += 4 + len;
    Some(s)
}

/// The Schema records of an MCAP file's summary section (a test helper, not a reader: the
/// real MCAP reader lives beside this module).
fn mcap_summary_schemas(bytes: &[u8]) -> Option<Vec<SchemaRecord>> {
    let footer = bytes.len().checked_sub(8 + 29)?;
    let summary_start =
        u64::from_le_bytes(bytes.get(footer + 9..footer + 17)?.try_into().ok()?) as usize;
    let mut at = summary_start;
    let mut out = Vec::new();
    while at + 9 <= footer {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes.get(at + 1..at + 9)?.try_into().ok()?) as usize;
        let body = bytes.get(at + 9..at + 9 + len)?;
        if op == 0x03 {
            let mut p = 2;
            let name = String::from_utf8(mcap_str(body, &mut p)?).ok()?;
            let encoding = String::from_utf8(mcap_str(body, &mut p)?).ok()?;
            out.push((name, encoding, mcap_str(body, &mut p)?));
        }
        at += 9 + len;
    }
    Some(out)
}

fn assert_all_resolve(schemas: &[(String, String, Vec<u8>)]) -> usize {
    let registry = Registry::shared().expect("shipped");
    let mut failures = Vec::new();
    for (name, encoding, data) in schemas {
        let ch = ChannelSchema {
            type_name: name,
            message_encoding: "cdr",
            schema_encoding: encoding,
            schema: data,
        };
        if let Err(e) = registry.decoder_for(&ch) {
            failures.push(format!("{name}: {e}"));
        }
        // And from the recording's text alone: no shipped type may fill a gap.
        let text = std::str::from_utf8(data).expect("utf-8");
        let own = parse_msg(text, name, Flavor::Ros2).and_then(|dict| resolve(&dict, name));
        if let Err(e) = own {
            failures.push(format!("{name} (own text only): {e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    schemas
        .iter()
        .map(|(n, _, _)| n)
        .collect::<std::collections::BTreeSet<_>>()
        .len()
}

#[test]
fn all_94_mcap_schemas_parse_and_resolve() {
    let bytes = std::fs::read(external(&format!(
        "{ALL_TYPES}/test_bag_mcap/test_bag_mcap.mcap"
    )))
    .expect("fixture");
    let schemas = mcap_summary_schemas(&bytes).expect("summary section");
    assert!(schemas.iter().all(|(_, e, _)| e == "ros2msg"));
    assert_eq!(assert_all_resolve(&schemas), 94);
}

#[test]
fn all_94_db3_definitions_parse_and_resolve() {
    let db3 = external(&format!(
        "{ALL_TYPES}/test_bag_sqlite3/test_bag_sqlite3.db3"
    ));
    let rows = run_peer(
        "sqlite_definitions.py",
        &[db3.to_str().expect("utf-8 path")],
    )
    .expect("peer");
    let schemas: Vec<_> = rows
        .iter()
        .map(|r| {
            (
                r.type_name.clone(),
                r.schema_encoding.clone(),
                r.schema.as_bytes().to_vec(),
            )
        })
        .collect();
    assert_eq!(assert_all_resolve(&schemas), 94);
}

/// Recordings and how many messages rosbags reads from each (at most 30 per connection).
const RECORDINGS: &[(&str, usize)] = &[
    ("rosbags-rs-all-types/tests/test_bags/test_bag_mcap", 188),
    ("rosbags-rs-all-types/tests/test_bags/test_bag_sqlite3", 188),
    ("evo-tf-bags/test/data/tf_example.bag", 31),
    ("evo-tf-bags/test/data/tf_example", 31),
    ("evo-tf-bags/test/data/nav2_turtlebot.mcap", 91),
    ("rosbag2-test-bags/rosbag2_tests/resources/mcap/cdr_test", 7),
    (
        "rosbag2-test-bags/rosbag2_tests/resources/sqlite3/cdr_test",
        7,
    ),
    (
        "fiducials-camera-bags/fiducial_slam/test/aruco_images.bag",
        16,
    ),
    (
        "fiducials-camera-bags/aruco_detect/test/aruco_marker.bag",
        2,
    ),
    ("robot-calibration-bags/launch/calibration_poses.bag", 30),
    (
        "rosbag2-bag-v2-ros1-bags/rosbag2_bag_v2_plugins/resources/test_bag.bag",
        5,
    ),
];

fn dump() -> &'static [Case] {
    static CASES: std::sync::OnceLock<Vec<Case>> = std::sync::OnceLock::new();
    CASES.get_or_init(|| {
        let paths: Vec<String> = RECORDINGS
            .iter()
            .map(|(p, _)| external(p).display().to_string())
            .collect();
        let args: Vec<&str> = paths.iter().map(String::as_str).collect();
        run_peer("rosbags_dump.py", &args).unwrap_or_else(|e| panic!("rosbags peer: {e:#}"))
    })
}

#[test]
fn external_messages_decode_like_rosbags() {
    let registry = Registry::shared().expect("shipped");
    let mut per_path: BTreeMap<String, usize> = BTreeMap::new();
    let mut failures = Vec::new();
    for case in dump() {
        let theirs = case
            .value
            .as_ref()
            .unwrap_or_else(|| panic!("rosbags failed on {}: {:?}", case.label(), case.error));
        let ours = registry
            .decoder_for(&channel(case))
            .map_err(|e| e.to_string())
            .and_then(|d| d.decode(&case.bytes()).map_err(|e| e.to_string()));
        match ours {
            Ok(v) => {
                let mut errs = Vec::new();
                compare(&v, theirs, "", &mut errs);
                failures.extend(
                    errs.into_iter()
                        .map(|e| format!("{} {}: {e}", case.path, case.topic)),
                );
            }
            Err(e) => failures.push(format!("{} {}: {e}", case.path, case.topic)),
        }
        *per_path.entry(case.path.clone()).or_default() += 1;
    }
    assert!(
        failures.is_empty(),
        "{} differ:\n{}",
        failures.len(),
        failures[..failures.len().min(15)].join("\n")
    );
    for (rel, want) in RECORDINGS {
        let got = per_path
            .get(&external(rel).display().to_string())
            .copied()
            .unwrap_or(0);
        assert_eq!(got, *want, "{rel}");
    }
}

fn first(type_name: &str, path_part: &str) -> &'static Case {
    dump()
        .iter()
        .find(|c| c.type_name == type_name && c.path.contains(path_part))
        .unwrap_or_else(|| panic!("no {type_name} in {path_part}"))
}

fn wire(case: &Case) -> WireFormat {
    if case.format == "ros1" {
        WireFormat::Ros1
    } else {
        WireFormat::Cdr
    }
}

fn typed<T: TypedMessage>(case: &Case) -> T {
    T::decode(&case.bytes(), wire(case)).unwrap_or_else(|e| panic!("{}: {e}", case.label()))
}

#[test]
fn rosbags_rs_facts_hold_in_both_storages() {
    for storage in ["test_bag_mcap", "test_bag_sqlite3"] {
        let js: JointState = typed(first("sensor_msgs/msg/JointState", storage));
        assert_eq!(js.name, ["joint1", "joint2", "joint3"]);
        assert_eq!(js.position, [0.1, 0.2, 0.3]);
        assert_eq!(js.velocity, [0.01, 0.02, 0.03]);
        assert_eq!(js.effort, [1.0, 2.0, 3.0]);
        let ci: CameraInfo = typed(first("sensor_msgs/msg/CameraInfo", storage));
        assert_eq!(
            (ci.width, ci.height, ci.distortion_model.as_str()),
            (640, 480, "plumb_bob")
        );
        assert_eq!(ci.d, [0.1, -0.2, 0.001, 0.002, 0.0]);
        assert_eq!(ci.k, [525.0, 0.0, 320.0, 0.0, 525.0, 240.0, 0.0, 0.0, 1.0]);
        let tf: TfMessage = typed(first("tf2_msgs/msg/TFMessage", storage));
        assert_eq!(tf.transforms.len(), 1);
        let t = &tf.transforms[0];
        assert_eq!(
            (t.header.frame_id.as_str(), t.child_frame_id.as_str()),
            ("test_frame", "child_frame")
        );
        assert_eq!(
            (t.translation, t.rotation),
            ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 1.0])
        );
    }
}

#[test]
fn the_undersized_image_decodes_but_gives_no_pixels() {
    for storage in ["test_bag_mcap", "test_bag_sqlite3"] {
        let img: Image = typed(first("sensor_msgs/msg/Image", storage));
        assert_eq!(
            (img.width, img.height, img.step, img.data.len()),
            (640, 480, 1920, 30)
        );
        let err = raw_pixels(&img).expect_err("30 bytes cannot hold 480 rows");
        assert!(
            matches!(
                err,
                ImageError::Undersized {
                    needed: 921_600,
                    len: 30,
                    ..
                }
            ),
            "{err}"
        );
    }
}

#[test]
fn real_camera_jpegs_decode_to_their_camera_info_size() {
    use duplo_batch::msg::{CompressedImage, Pixels, compressed_pixels};
    for (bag, size) in [
        ("aruco_images.bag", (1280, 960)),
        ("aruco_marker.bag", (1280, 720)),
    ] {
        let info: CameraInfo = typed(first("sensor_msgs/msg/CameraInfo", bag));
        assert_eq!((info.width, info.height), size, "{bag} camera info");
        let msg: CompressedImage = typed(first("sensor_msgs/msg/CompressedImage", bag));
        assert_eq!(msg.format, "jpg");
        let pixels = compressed_pixels(&msg).unwrap_or_else(|e| panic!("{bag}: {e}"));
        assert!(matches!(pixels, Pixels::Rgb8(_)), "{bag}: colour JPEG");
        assert_eq!(pixels.dimensions(), size, "{bag} image");
    }
    let info: CameraInfo = typed(first("sensor_msgs/msg/CameraInfo", "aruco_images.bag"));
    let [fx, _, cx, _, fy, cy, ..] = info.k;
    assert!(
        (fx - 1014.343).abs() < 1e-3 && (fy - 1011.694).abs() < 1e-3,
        "{:?}",
        info.k
    );
    assert!(
        (cx - 637.246).abs() < 1e-3 && (cy - 469.566).abs() < 1e-3,
        "{:?}",
        info.k
    );
}

/// rosbag2 .db3 files that store no definitions: only the registry's fallback can decode
/// them. The shipped standard types plus the test_msgs `.msg` files from `_msgdefs/` (added
/// with `Registry::add_definition`, as a user would for custom types) must decode every
/// message as rosbags does with the same `.msg` files; types neither ships (rcl_interfaces)
/// must be a `NoDefinition` error.
#[test]
fn db3_files_without_definitions_decode_through_the_fallback() {
    use duplo_batch::msg::DefinitionError;
    let bags = external("rosbag2-test-bags");
    let msgdefs = bags.join("_msgdefs");
    let mut registry = Registry::new().expect("shipped");
    for entry in std::fs::read_dir(msgdefs.join("test_msgs/msg")).expect("_msgdefs") {
        let path = entry.expect("entry").path();
        let stem = path.file_stem().and_then(|s| s.to_str()).expect("name");
        let text = std::fs::read_to_string(&path).expect("utf-8 .msg");
        registry
            .add_definition(&format!("test_msgs/msg/{stem}"), &text)
            .unwrap_or_else(|e| panic!("{stem}: {e}"));
    }
    let files = [
        "rosbag2_py/test/resources/sqlite3/wbag/wbag_0.db3",
        "rosbag2_py/test/resources/sqlite3/talker/talker.db3",
        "rosbag2_py/test/resources/sqlite3/reindex_test_bags/multiple_files/multiple_files_0.db3",
        "rosbag2_transport/test/resources/sqlite3/rewriter_a/rewriter_a_0.db3",
        "rosbag2_transport/test/resources/sqlite3/rewriter_b/rewriter_b_0.db3",
        "rosbag2_transport/test/resources/sqlite3/test_bag_for_seek/test_bag_for_seek_0.db3",
    ];
    let paths: Vec<String> = files
        .iter()
        .map(|f| bags.join(f).display().to_string())
        .collect();
    let mut args = vec![msgdefs.to_str().expect("utf-8")];
    args.extend(paths.iter().map(String::as_str));
    let cases = run_peer("sqlite_messages.py", &args).expect("peer");
    let (mut matched, mut missing, mut failures) =
        (BTreeMap::<String, usize>::new(), 0, Vec::new());
    for case in &cases {
        assert!(
            case.schema.is_empty(),
            "{} carries a definition",
            case.label()
        );
        let decoder = match registry.decoder_for(&channel(case)) {
            Ok(d) => d,
            Err(DefinitionError::NoDefinition { type_name }) => {
                assert!(
                    type_name.starts_with("rcl_interfaces/"),
                    "{type_name} should be known"
                );
                missing += 1;
                continue;
            }
            Err(e) => panic!("{}: {e}", case.label()),
        };
        let theirs = case
            .value
            .as_ref()
            .unwrap_or_else(|| panic!("rosbags: {:?}", case.error));
        match decoder.decode(&case.bytes()) {
            Ok(v) => {
                let mut errs = Vec::new();
                compare(&v, theirs, "", &mut errs);
                failures.extend(errs.into_iter().map(|e| format!("{}: {e}", case.label())));
            }
            Err(e) => failures.push(format!("{}: {e}", case.label())),
        }
        *matched.entry(case.type_name.clone()).or_default() += 1;
    }
    assert!(
        failures.is_empty(),
        "{}",
        failures[..failures.len().min(10)].join("\n")
    );
    for ty in [
        "std_msgs/msg/String",
        "test_msgs/msg/BasicTypes",
        "test_msgs/msg/Empty",
        "test_msgs/msg/Strings",
        "test_msgs/BasicTypes",
    ] {
        assert!(
            matched.get(ty).copied().unwrap_or(0) > 0,
            "no {ty} decoded: {matched:?}"
        );
    }
    assert!(
        missing > 0,
        "talker.db3's rcl_interfaces/msg/Log should be unknown"
    );
}
