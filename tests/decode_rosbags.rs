//! Ground truth from outside: Python `rosbags` serialises messages of every standard type
//! (CDR little- and big-endian, ROS 1) with pseudo-random values, and our definition-driven
//! decoder must read the same values back, field by field, from the definition text rosbags
//! writes for each type — `.msg` text, and `ros2idl` text in rosbag2's layout generated the
//! way `rosidl_adapter` writes it (checked against rosbags' own IDL parser by the peer
//! script). `DUPLO_PYTHON` (set by `scripts/test`) must name a Python with
//! `rosbags` installed: without it these tests fail, they do not skip.

mod common;

use std::sync::OnceLock;

use common::{Case, channel, compare, run_peer};
use duplo_batch::msg::{ChannelSchema, Registry};

fn cases() -> &'static [Case] {
    static CASES: OnceLock<Vec<Case>> = OnceLock::new();
    CASES.get_or_init(|| {
        run_peer("rosbags_serialize.py", &[]).unwrap_or_else(|e| panic!("rosbags peer: {e:#}"))
    })
}

fn idl_cases() -> &'static [Case] {
    static CASES: OnceLock<Vec<Case>> = OnceLock::new();
    CASES.get_or_init(|| {
        run_peer("rosbags_idl.py", &[]).unwrap_or_else(|e| panic!("rosbags IDL peer: {e:#}"))
    })
}

/// Decodes every case through `schema_of` and returns (decoded count, failures).
fn check_all<'a>(
    select: impl Fn(&Case) -> bool,
    schema_of: impl Fn(&'a Case) -> Option<ChannelSchema<'a>>,
) -> (usize, Vec<String>) {
    let registry = Registry::shared().expect("shipped definitions parse");
    let mut failures = Vec::new();
    let mut checked = 0;
    for case in cases().iter().chain(idl_cases()).filter(|c| select(c)) {
        let Some(ch) = schema_of(case) else { continue };
        let decoded = registry
            .decoder_for(&ch)
            .map_err(|e| e.to_string())
            .and_then(|d| d.decode(&case.bytes()).map_err(|e| e.to_string()));
        match decoded {
            Ok(value) => {
                let mut errs = Vec::new();
                let theirs = case
                    .value
                    .as_ref()
                    .expect("rosbags wrote it, so it has a value");
                compare(&value, theirs, "", &mut errs);
                failures.extend(errs.into_iter().map(|e| format!("{}: {e}", case.label())));
            }
            Err(e) => failures.push(format!("{}: {e}", case.label())),
        }
        checked += 1;
    }
    (checked, failures)
}

fn assert_clean(what: &str, checked: usize, failures: &[String], at_least: usize) {
    assert!(
        failures.is_empty(),
        "{what}: {} of {checked} differ:\n{}",
        failures.len(),
        failures
            .iter()
            .take(15)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(checked >= at_least, "{what}: only {checked} cases checked");
}

fn from_msg(c: &Case) -> bool {
    c.schema_encoding != "ros2idl"
}

#[test]
fn cdr_little_endian_values_match_rosbags() {
    let (n, f) = check_all(
        |c| from_msg(c) && c.format == "cdr" && !c.big_endian,
        |c| Some(channel(c)),
    );
    assert_clean("CDR LE", n, &f, 100);
}

#[test]
fn cdr_big_endian_values_match_rosbags() {
    let (n, f) = check_all(
        |c| from_msg(c) && c.format == "cdr" && c.big_endian,
        |c| Some(channel(c)),
    );
    assert_clean("CDR BE", n, &f, 100);
}

#[test]
fn ros2idl_schemas_decode_what_rosbags_writes() {
    let (n, f) = check_all(|c| c.schema_encoding == "ros2idl", |c| Some(channel(c)));
    // Every standard type, little- and big-endian.
    assert_clean("ros2idl", n, &f, 200);
}

#[test]
fn ros2idl_constants_arrive_in_the_dictionary() {
    let case = idl_cases()
        .iter()
        .find(|c| c.type_name == "sensor_msgs/msg/NavSatStatus")
        .expect("NavSatStatus");
    let dict = Registry::shared()
        .expect("shipped")
        .dictionary_for(&channel(case))
        .expect("parses");
    let def = dict.get("sensor_msgs/msg/NavSatStatus").expect("defined");
    assert_eq!(def.constants.len(), 8);
    let no_fix = def.constant("STATUS_NO_FIX").map(|c| c.value.clone());
    assert_eq!(no_fix, Some(duplo_batch::msg::msgdef::Literal::Int(-1)));
}

#[test]
fn ros1_values_match_rosbags() {
    let (n, f) = check_all(|c| c.format == "ros1", |c| Some(channel(c)));
    assert_clean("ROS 1", n, &f, 100);
}

#[test]
fn shipped_definitions_decode_what_rosbags_writes() {
    let registry = Registry::shared().expect("shipped");
    let (n, f) = check_all(
        |c| from_msg(c) && c.format == "cdr" && registry.shipped().get(&c.type_name).is_some(),
        |c| {
            Some(ChannelSchema {
                schema_encoding: "",
                schema: b"",
                ..channel(c)
            })
        },
    );
    // std_msgs, geometry_msgs, sensor_msgs, tf2_msgs and builtin_interfaces, both byte orders.
    assert_clean("shipped definitions", n, &f, 150);
}

#[test]
fn the_peer_covers_the_types_the_pipeline_reads() {
    for ty in [
        "sensor_msgs/msg/Image",
        "sensor_msgs/msg/CompressedImage",
        "sensor_msgs/msg/CameraInfo",
        "sensor_msgs/msg/JointState",
        "tf2_msgs/msg/TFMessage",
        "duplo_test/msg/Extra",
    ] {
        for (format, big) in [("cdr", false), ("cdr", true), ("ros1", false)] {
            assert!(
                cases()
                    .iter()
                    .any(|c| c.type_name == ty && c.format == format && c.big_endian == big),
                "{ty} {format} big_endian={big} missing"
            );
        }
    }
}

#[test]
fn every_truncated_sensor_message_is_an_error() {
    let registry = Registry::shared().expect("shipped");
    let mut checked = 0;
    for case in cases()
        .iter()
        .filter(|c| c.type_name.starts_with("sensor_msgs/"))
    {
        let decoder = registry.decoder_for(&channel(case)).expect("decoder");
        let bytes = case.bytes();
        for end in 0..bytes.len() {
            assert!(
                decoder.decode(&bytes[..end]).is_err(),
                "{} cut at {end}",
                case.label()
            );
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked}");
}

mod typed_vs_dynamic {
    //! Each typed fast path must agree with the dynamic decoder on rosbags' bytes.

    use duplo_batch::msg::{
        CameraInfo, CompressedImage, Header, Image, JointState, TfMessage, TypedMessage, Value,
        WireFormat,
    };

    use super::{Case, cases, channel};

    fn dynamic(case: &Case) -> Value {
        let registry = duplo_batch::msg::Registry::shared().expect("shipped");
        let decoder = registry.decoder_for(&channel(case)).expect("decoder");
        decoder.decode(&case.bytes()).expect("dynamic decodes")
    }

    fn typed<T: TypedMessage>(case: &Case) -> T {
        let format = if case.format == "ros1" {
            WireFormat::Ros1
        } else {
            WireFormat::Cdr
        };
        T::decode(&case.bytes(), format).unwrap_or_else(|e| panic!("{}: {e}", case.type_name))
    }

    fn of_type(ty: &str) -> Vec<&'static Case> {
        let found: Vec<_> = cases().iter().filter(|c| c.type_name == ty).collect();
        assert_eq!(found.len(), 3, "{ty}: CDR LE, CDR BE and ROS 1 expected");
        found
    }

    fn get<'a>(v: &'a Value, path: &str) -> &'a Value {
        v.path(path).unwrap_or_else(|| panic!("no {path}"))
    }

    fn f64s(v: &Value) -> Vec<f64> {
        v.as_array()
            .expect("array")
            .iter()
            .filter_map(Value::as_f64)
            .collect()
    }

    fn int(v: &Value, path: &str) -> i64 {
        get(v, path)
            .as_i64()
            .unwrap_or_else(|| panic!("{path} not an integer"))
    }

    fn check_header(h: &Header, v: &Value) {
        let stamp = get(v, "stamp");
        let nanos = match stamp {
            Value::Time { sec, nsec } => i64::from(*sec) * 1_000_000_000 + i64::from(*nsec),
            s => int(s, "sec") * 1_000_000_000 + int(s, "nanosec"),
        };
        assert_eq!(h.stamp_nanos, nanos);
        assert_eq!(h.frame_id, get(v, "frame_id").as_str().expect("str"));
        assert_eq!(h.seq.map(i64::from), v.path("seq").and_then(Value::as_i64));
    }

    #[test]
    fn image() {
        for case in of_type("sensor_msgs/msg/Image") {
            let (t, v) = (typed::<Image>(case), dynamic(case));
            check_header(&t.header, get(&v, "header"));
            assert_eq!(i64::from(t.height), int(&v, "height"));
            assert_eq!(i64::from(t.width), int(&v, "width"));
            assert_eq!(t.encoding, get(&v, "encoding").as_str().expect("str"));
            assert_eq!(i64::from(t.is_bigendian), int(&v, "is_bigendian").min(1));
            assert_eq!(i64::from(t.step), int(&v, "step"));
            assert_eq!(t.data, get(&v, "data").as_bytes().expect("bytes"));
        }
    }

    #[test]
    fn compressed_image() {
        for case in of_type("sensor_msgs/msg/CompressedImage") {
            let (t, v) = (typed::<CompressedImage>(case), dynamic(case));
            check_header(&t.header, get(&v, "header"));
            assert_eq!(t.format, get(&v, "format").as_str().expect("str"));
            assert_eq!(t.data, get(&v, "data").as_bytes().expect("bytes"));
        }
    }

    #[test]
    fn camera_info() {
        for case in of_type("sensor_msgs/msg/CameraInfo") {
            let (t, v) = (typed::<CameraInfo>(case), dynamic(case));
            let ros1 = case.format == "ros1";
            let name = |n: &str| if ros1 { n.to_uppercase() } else { n.to_owned() };
            check_header(&t.header, get(&v, "header"));
            assert_eq!(i64::from(t.height), int(&v, "height"));
            assert_eq!(i64::from(t.width), int(&v, "width"));
            assert_eq!(
                t.distortion_model,
                get(&v, "distortion_model").as_str().expect("str")
            );
            assert_eq!(t.d, f64s(get(&v, &name("d"))));
            assert_eq!(t.k.to_vec(), f64s(get(&v, &name("k"))));
            assert_eq!(t.r.to_vec(), f64s(get(&v, &name("r"))));
            assert_eq!(t.p.to_vec(), f64s(get(&v, &name("p"))));
            assert_eq!(i64::from(t.binning_x), int(&v, "binning_x"));
            assert_eq!(i64::from(t.binning_y), int(&v, "binning_y"));
            assert_eq!(i64::from(t.roi.x_offset), int(&v, "roi.x_offset"));
            assert_eq!(i64::from(t.roi.y_offset), int(&v, "roi.y_offset"));
            assert_eq!(i64::from(t.roi.height), int(&v, "roi.height"));
            assert_eq!(i64::from(t.roi.width), int(&v, "roi.width"));
            assert_eq!(Some(t.roi.do_rectify), get(&v, "roi.do_rectify").as_bool());
        }
    }

    #[test]
    fn joint_state() {
        for case in of_type("sensor_msgs/msg/JointState") {
            let (t, v) = (typed::<JointState>(case), dynamic(case));
            check_header(&t.header, get(&v, "header"));
            let names: Vec<&str> = get(&v, "name")
                .as_array()
                .expect("names")
                .iter()
                .filter_map(Value::as_str)
                .collect();
            assert_eq!(t.name, names);
            assert_eq!(t.position, f64s(get(&v, "position")));
            assert_eq!(t.velocity, f64s(get(&v, "velocity")));
            assert_eq!(t.effort, f64s(get(&v, "effort")));
        }
    }

    #[test]
    fn tf_message() {
        let mut transforms = 0;
        for case in of_type("tf2_msgs/msg/TFMessage") {
            let (t, v) = (typed::<TfMessage>(case), dynamic(case));
            let items = get(&v, "transforms").as_array().expect("transforms");
            assert_eq!(t.transforms.len(), items.len());
            for (tt, item) in t.transforms.iter().zip(items) {
                check_header(&tt.header, get(item, "header"));
                assert_eq!(
                    tt.child_frame_id,
                    get(item, "child_frame_id").as_str().expect("str")
                );
                let tr = get(item, "transform.translation");
                let ro = get(item, "transform.rotation");
                let xyz = ["x", "y", "z"].map(|k| get(tr, k).as_f64().expect("f64"));
                let xyzw = ["x", "y", "z", "w"].map(|k| get(ro, k).as_f64().expect("f64"));
                assert_eq!(tt.translation, xyz);
                assert_eq!(tt.rotation, xyzw);
                transforms += 1;
            }
        }
        assert!(transforms > 0, "the peer wrote no transforms");
    }
}
