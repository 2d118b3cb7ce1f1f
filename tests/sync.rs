//! `duplo_batch::sync` through its public API: TF lookups against an independent reference
//! (numpy + scipy's `Slerp` and `Rotation`, `tests/peers/tf_scipy.py`), against real
//! recordings (evo's Nav2 TurtleBot MCAP, whose `/odom` repeats the `/tf` odom -> base_link
//! pose; evo's `tf_example` as ROS 1 `.bag` and ROS 2 `.db3`), and on our fixtures (the synth TF
//! tree, the exact error messages, RGB-D pairing and intrinsics).

mod common;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter, Recording};
use duplo_batch::msg::{
    CameraInfo, ChannelSchema, Pixels, Registry, TfMessage, TransformStamped, TypedMessage, Value,
    WireFormat,
};
use duplo_batch::sync::{
    ImageKind, RgbdIndex, RgbdOptions, SyncError, TfBuffer, TfError, TfKind, TfOptions,
};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value as J, json};

const TOLERANCE: f64 = 1e-9;

fn open(path: &std::path::Path) -> Recording {
    ingest::open(path, &OpenOptions { strict: true })
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/fixtures")
        .join(name)
}

fn evo(name: &str) -> std::path::PathBuf {
    common::external("evo-tf-bags/test/data").join(name)
}

fn isometry(translation: [f64; 3], xyzw: [f64; 4]) -> Isometry3<f64> {
    let [x, y, z, w] = xyzw;
    Isometry3::from_parts(
        Translation3::from(Vector3::from(translation)),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// Largest translation difference (m) and quaternion component difference (sign-aligned).
fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let dt = (a.translation.vector - b.translation.vector).norm();
    let (qa, qb) = (a.rotation.coords, b.rotation.coords);
    let dq = (qa - qb).amax().min((qa + qb).amax());
    (dt, dq)
}

fn assert_close(a: &Isometry3<f64>, b: &Isometry3<f64>, tolerance: f64, what: &str) {
    let (dt, dq) = pose_error(a, b);
    assert!(
        dt <= tolerance && dq <= tolerance,
        "{what}: translation off by {dt:e} m, quaternion by {dq:e}\n ours {a}\n want {b}"
    );
}

// ---- against numpy + scipy ----

/// One edge of the random tree: samples relative to `BASE_NS`.
struct RandomEdge {
    name: &'static str,
    parent: &'static str,
    child: &'static str,
    kind: TfKind,
    stamps: Vec<i64>,
    poses: Vec<Isometry3<f64>>,
}

const BASE_NS: i64 = 1_767_225_600_000_000_000;

fn random_rotation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    UnitQuaternion::from_scaled_axis(axis.normalize() * rng.random_range(0.0..3.1))
}

fn random_edge(
    rng: &mut ChaCha8Rng,
    name: &'static str,
    parent: &'static str,
    child: &'static str,
    kind: TfKind,
) -> RandomEdge {
    let n = if kind == TfKind::Static { 1 } else { 40 };
    let mut stamps = Vec::with_capacity(n);
    let mut poses = Vec::with_capacity(n);
    let mut t = rng.random_range(0..50_000_000);
    let mut rotation = random_rotation(rng);
    for _ in 0..n {
        stamps.push(t);
        t += rng.random_range(1_000..100_000_000);
        // Steps of up to ~2.5 rad between samples; the stored sign is random, so the shortest
        // path must be found whatever the sign.
        rotation = random_rotation(rng).powf(0.8) * rotation;
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let stored = UnitQuaternion::new_unchecked(rotation.into_inner() * sign);
        let translation = Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
        );
        poses.push(Isometry3::from_parts(translation.into(), stored));
    }
    RandomEdge {
        name,
        parent,
        child,
        kind,
        stamps,
        poses,
    }
}

fn peer_edges(edges: &[RandomEdge]) -> J {
    let map: serde_json::Map<String, J> = edges
        .iter()
        .map(|e| {
            let translations: Vec<[f64; 3]> = e
                .poses
                .iter()
                .map(|p| p.translation.vector.into())
                .collect();
            let quaternions: Vec<[f64; 4]> = e
                .poses
                .iter()
                .map(|p| [p.rotation.i, p.rotation.j, p.rotation.k, p.rotation.w])
                .collect();
            let entry = json!({
                "static": e.kind == TfKind::Static,
                "times": e.stamps,
                "translations": translations,
                "quaternions": quaternions,
            });
            (e.name.to_string(), entry)
        })
        .collect();
    J::Object(map)
}

/// A lookup's target, source, and the edges whose product (each inverted or not) it is.
type Lookup = (&'static str, &'static str, &'static [(&'static str, bool)]);

#[test]
fn interpolated_and_chained_lookups_agree_with_scipy_slerp_at_random_times() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7f_5e7a);
    // world -> a -> b, world -> c => d (static).
    let edges = [
        random_edge(&mut rng, "wa", "world", "a", TfKind::Dynamic),
        random_edge(&mut rng, "ab", "a", "b", TfKind::Dynamic),
        random_edge(&mut rng, "wc", "world", "c", TfKind::Dynamic),
        random_edge(&mut rng, "cd", "c", "d", TfKind::Static),
    ];
    let mut tf = TfBuffer::new(TfOptions::default());
    for e in &edges {
        for (stamp, pose) in e.stamps.iter().zip(&e.poses) {
            tf.insert(
                &TransformStamped::from_pose(BASE_NS + stamp, e.parent, e.child, pose),
                e.kind,
            )
            .unwrap();
        }
    }
    let dynamic = || edges.iter().filter(|e| e.kind == TfKind::Dynamic);
    let from = dynamic().map(|e| e.stamps[0]).max().unwrap();
    let to = dynamic().map(|e| *e.stamps.last().unwrap()).min().unwrap();
    // (target, source, the product that is target_from_source: edge, inverted).
    let lookups: [Lookup; 6] = [
        ("world", "a", &[("wa", false)]),
        ("a", "world", &[("wa", true)]),
        ("world", "b", &[("wa", false), ("ab", false)]),
        ("b", "world", &[("ab", true), ("wa", true)]),
        (
            "d",
            "b",
            &[("cd", true), ("wc", true), ("wa", false), ("ab", false)],
        ),
        (
            "b",
            "d",
            &[("ab", true), ("wa", true), ("wc", false), ("cd", false)],
        ),
    ];
    let mut times: Vec<i64> = (0..200).map(|_| rng.random_range(from..=to)).collect();
    // Exact sample stamps of the first edge, inside the common range.
    times.extend(edges[0].stamps.iter().filter(|&&s| s >= from && s <= to));
    let mut queries = Vec::new();
    let mut ours = Vec::new();
    for &t in &times {
        for (target, source, chain) in &lookups {
            queries.push(json!({"time": t, "chain": chain}));
            ours.push((
                *target,
                *source,
                t,
                tf.lookup(target, source, BASE_NS + t).unwrap(),
            ));
        }
    }
    let request = json!({"edges": peer_edges(&edges), "queries": queries});
    let reply = run_scipy_peer(&request);
    let results = reply["results"].as_array().unwrap();
    assert_eq!(results.len(), ours.len());
    let mut worst = (0.0f64, 0.0f64);
    for ((target, source, t, got), want) in ours.iter().zip(results) {
        let v = |key: &str| -> Vec<f64> {
            want[key]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (p, q) = (v("translation"), v("quaternion"));
        let want = isometry([p[0], p[1], p[2]], [q[0], q[1], q[2], q[3]]);
        let (dt, dq) = pose_error(got, &want);
        worst = (worst.0.max(dt), worst.1.max(dq));
        assert_close(
            got,
            &want,
            TOLERANCE,
            &format!("{target} <- {source} at {t}"),
        );
    }
    println!(
        "{} lookups against scipy {}: max translation error {:e} m, max quaternion component error {:e}",
        ours.len(),
        reply["scipy"],
        worst.0,
        worst.1
    );
}

/// Runs `tests/peers/tf_scipy.py` on `request` (written to a file it is handed).
fn run_scipy_peer(request: &J) -> J {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("request.json");
    std::fs::write(&path, serde_json::to_vec(request).unwrap()).unwrap();
    common::peer_json("numpy, scipy", "peers/tf_scipy.py", &[&path])
}

// ---- real recordings ----

/// (stamp, odom_from_base_link) of every `/odom` message, decoded by the dynamic decoder.
fn odometry(rec: &Recording) -> Vec<(i64, Isometry3<f64>)> {
    let ch = rec.channels_on("/odom").next().expect("an /odom channel");
    let schema = ch.schema.as_ref().unwrap();
    let decoder = Registry::shared()
        .unwrap()
        .decoder_for(&ChannelSchema {
            type_name: &ch.message_type,
            message_encoding: &ch.message_encoding,
            schema_encoding: &schema.encoding,
            schema: &schema.data,
        })
        .unwrap();
    let filter = ReadFilter {
        topics: vec!["/odom".into()],
        ..ReadFilter::all()
    };
    rec.messages(&filter)
        .map(|m| {
            let v = decoder.decode(&m.unwrap().data).unwrap();
            let f = |path: &str| v.path(path).and_then(Value::as_f64).unwrap();
            let i = |path: &str| v.path(path).and_then(Value::as_i64).unwrap();
            assert_eq!(
                v.path("header.frame_id").and_then(Value::as_str),
                Some("odom")
            );
            assert_eq!(
                v.path("child_frame_id").and_then(Value::as_str),
                Some("base_link")
            );
            let stamp = i("header.stamp.sec") * 1_000_000_000 + i("header.stamp.nanosec");
            let p = "pose.pose.position";
            let q = "pose.pose.orientation";
            let pose = isometry(
                [
                    f(&format!("{p}.x")),
                    f(&format!("{p}.y")),
                    f(&format!("{p}.z")),
                ],
                [
                    f(&format!("{q}.x")),
                    f(&format!("{q}.y")),
                    f(&format!("{q}.z")),
                    f(&format!("{q}.w")),
                ],
            );
            (stamp, pose)
        })
        .collect()
}

#[test]
fn tf_lookups_at_each_odometry_stamp_agree_with_the_odometry_pose() {
    let rec = open(&evo("nav2_turtlebot.mcap"));
    let tf = TfBuffer::from_recording(&rec, TfOptions::default()).unwrap();
    let report = tf.report();
    assert_eq!((report.rejected, report.undecodable), (0, 0));
    assert!(report.two_parents.is_empty(), "{:?}", report.two_parents);
    let odom = odometry(&rec);
    assert_eq!(odom.len(), 2639);
    let mut worst = (0.0f64, 0.0f64);
    for (stamp, odom_from_base_link) in &odom {
        let got = tf.lookup("odom", "base_link", *stamp).unwrap();
        let (dt, dq) = pose_error(&got, odom_from_base_link);
        worst = (worst.0.max(dt), worst.1.max(dq));
    }
    println!(
        "nav2_turtlebot: {} /odom poses vs TF odom <- base_link: max translation error {:e} m, max quaternion component error {:e}",
        odom.len(),
        worst.0,
        worst.1
    );
    assert!(worst.0 <= TOLERANCE && worst.1 <= TOLERANCE, "{worst:?}");
}

#[test]
fn chained_lookups_go_through_the_static_edge_and_the_map_correction() {
    let rec = open(&evo("nav2_turtlebot.mcap"));
    let tf = TfBuffer::from_recording(&rec, TfOptions::default()).unwrap();
    let (map_first, map_last) = tf.edge_range("map", "odom").unwrap();
    let odom = odometry(&rec);
    let base_link_from_footprint = tf.lookup("base_link", "base_footprint", 0).unwrap();
    let mut checked = 0;
    for (stamp, odom_from_base_link) in &odom {
        if *stamp < map_first || *stamp > map_last {
            assert!(matches!(
                tf.lookup("map", "base_footprint", *stamp),
                Err(TfError::BeforeFirst { .. } | TfError::AfterLast { .. })
            ));
            continue;
        }
        let map_from_odom = tf.lookup("map", "odom", *stamp).unwrap();
        let want = map_from_odom * odom_from_base_link * base_link_from_footprint;
        let got = tf.lookup("map", "base_footprint", *stamp).unwrap();
        assert_close(
            &got,
            &want,
            TOLERANCE,
            &format!("map <- base_footprint at {stamp}"),
        );
        // And the other way round, through the same edges inverted.
        let back = tf.lookup("base_footprint", "map", *stamp).unwrap();
        assert_close(&back, &want.inverse(), TOLERANCE, "base_footprint <- map");
        checked += 1;
    }
    assert!(checked > 2000, "{checked} stamps inside map -> odom");
    // A camera on the robot: several static edges above base_link, then the dynamic ones.
    let cam = tf
        .lookup("map", "oakd_rgb_camera_optical_frame", map_first)
        .unwrap();
    let base = tf.lookup("map", "base_link", map_first).unwrap();
    let mount = tf
        .lookup("base_link", "oakd_rgb_camera_optical_frame", 0)
        .unwrap();
    assert_close(&cam, &(base * mount), TOLERANCE, "map <- camera");
}

#[test]
fn the_ros1_bag_and_the_ros2_db3_of_tf_example_give_identical_lookups() {
    let ros1 = open(&evo("tf_example.bag"));
    let ros2 = open(&evo("tf_example"));
    let a = TfBuffer::from_recording(&ros1, TfOptions::default()).unwrap();
    let b = TfBuffer::from_recording(&ros2, TfOptions::default()).unwrap();
    assert_eq!(a.report().transforms, 518);
    assert_eq!(a.report().transforms, b.report().transforms);
    assert_eq!(
        a.frames().collect::<Vec<_>>(),
        b.frames().collect::<Vec<_>>()
    );
    let (first, last) = a.edge_range("odom", "base_footprint").unwrap();
    assert_eq!(b.edge_range("odom", "base_footprint"), Some((first, last)));
    // The first /tf sample as rosbags decodes it (SUMMARY.rosbags.json), through the identity
    // static base_footprint -> base_link.
    assert_eq!(first, 1_714_741_164_177_519_307);
    let want = isometry(
        [1.1603796887148006, -2.942426888388735, 0.0],
        [0.0, 0.0, 0.6808039454578293, 0.7324656905610344],
    );
    assert_close(
        &a.lookup("odom", "base_link", first).unwrap(),
        &want,
        1e-15,
        "first",
    );
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for i in 0..1000 {
        let t = if i == 0 {
            last
        } else {
            rng.random_range(first..=last)
        };
        for (target, source) in [("odom", "base_link"), ("base_link", "odom")] {
            assert_eq!(
                a.lookup(target, source, t).unwrap(),
                b.lookup(target, source, t).unwrap(),
                "{target} <- {source} at {t}"
            );
        }
    }
}

// ---- our fixtures ----

const FIXTURES: [&str; 4] = [
    "tier1-ur5-clean.mcap",
    "tier2-panda-missed-grasp.mcap",
    "tier3-panda-offcenter-offset.mcap",
    "tier3-ur5-tilt-insertion.mcap",
];

/// Every TFMessage on `topic`, typed.
fn tf_messages(rec: &Recording, topic: &str) -> Vec<TfMessage> {
    let filter = ReadFilter {
        topics: vec![topic.into()],
        ..ReadFilter::all()
    };
    rec.messages(&filter)
        .map(|m| TfMessage::decode(&m.unwrap().data, WireFormat::Cdr).unwrap())
        .collect()
}

fn pose_of(t: &TransformStamped) -> Isometry3<f64> {
    isometry(t.translation, t.rotation)
}

#[test]
fn fixture_tf_trees_give_every_tool_sample_and_the_static_camera_and_plates() {
    for name in FIXTURES {
        let rec = open(&fixture(name));
        let tf = TfBuffer::from_recording(&rec, TfOptions::default()).unwrap();
        let report = tf.report();
        assert_eq!(
            (report.rejected, report.undecodable, report.repeated_stamps),
            (0, 0, 0)
        );
        assert!(report.two_parents.is_empty(), "{name}");
        assert_eq!(
            tf.frames().collect::<Vec<_>>(),
            [
                "assembly_plate",
                "base",
                "camera_color_optical_frame",
                "pick_plate",
                "tool0"
            ],
            "{name}"
        );
        let dynamic = tf_messages(&rec, "/tf");
        let statics = &tf_messages(&rec, "/tf_static")[0].transforms;
        let stamps: Vec<i64> = dynamic
            .iter()
            .map(|m| m.transforms[0].header.stamp_nanos)
            .collect();
        assert_eq!(
            tf.edge_range("base", "tool0"),
            Some((stamps[0], *stamps.last().unwrap())),
            "{name}"
        );
        for m in &dynamic {
            let t = &m.transforms[0];
            assert_eq!(
                (t.header.frame_id.as_str(), t.child_frame_id.as_str()),
                ("base", "tool0")
            );
            let got = tf.lookup("base", "tool0", t.header.stamp_nanos).unwrap();
            assert_close(&got, &pose_of(t), 1e-15, name);
        }
        // Statics hold at any time, before the first /tf sample included.
        let base_from =
            |child: &str| pose_of(statics.iter().find(|t| t.child_frame_id == child).unwrap());
        let camera_from_plate =
            base_from("camera_color_optical_frame").inverse() * base_from("assembly_plate");
        for t in [stamps[0] - 1_000_000_000, stamps[0], i64::MAX] {
            let got = tf
                .lookup("camera_color_optical_frame", "assembly_plate", t)
                .unwrap();
            assert_close(&got, &camera_from_plate, 1e-12, name);
        }
        // Camera <- tool0 between two samples: the interpolated tool pose seen from the camera.
        let mid = (stamps[10] + stamps[11]) / 2;
        let got = tf
            .lookup("camera_color_optical_frame", "tool0", mid)
            .unwrap();
        let want = base_from("camera_color_optical_frame").inverse()
            * tf.lookup("base", "tool0", mid).unwrap();
        assert_close(&got, &want, 1e-12, name);
    }
}

#[test]
fn fixture_lookups_fail_with_exact_messages() {
    let rec = open(&fixture("tier1-ur5-clean.mcap"));
    let mut tf = TfBuffer::from_recording(&rec, TfOptions::default()).unwrap();
    let (first, last) = tf.edge_range("base", "tool0").unwrap();
    assert_eq!(
        (first, last),
        (1_767_225_600_000_000_000, 1_767_225_624_768_000_000)
    );
    let err = |r: Result<Isometry3<f64>, TfError>| r.unwrap_err().to_string();
    assert_eq!(
        err(tf.lookup("base", "gripper", first)),
        "unknown frame \"gripper\" (known frames: assembly_plate, base, camera_color_optical_frame, pick_plate, tool0)"
    );
    assert_eq!(
        err(tf.lookup("camera_color_optical_frame", "tool0", first - 1)),
        "transform base -> tool0: time 1767225599999999999 ns is 1 ns before its first sample (samples from 1767225600000000000 to 1767225624768000000 ns)"
    );
    assert_eq!(
        err(tf.lookup("tool0", "base", last + 8_000_000)),
        "transform base -> tool0: time 1767225624776000000 ns is 8000000 ns after its last sample (samples from 1767225600000000000 to 1767225624768000000 ns)"
    );
    // A second tree, map -> odom, that nothing joins to base.
    tf.insert(
        &TransformStamped::from_pose(first, "map", "odom", &Isometry3::identity()),
        TfKind::Static,
    )
    .unwrap();
    assert_eq!(
        err(tf.lookup("tool0", "odom", first)),
        "frames \"tool0\" (tree root \"base\") and \"odom\" (tree root \"map\") are not connected"
    );
    // With a tolerance, the end sample is held that far and no further.
    let tolerant = TfBuffer::from_recording(
        &rec,
        TfOptions {
            extrapolation_ns: 8_000_000,
            ..TfOptions::default()
        },
    )
    .unwrap();
    assert_eq!(
        tolerant.lookup("base", "tool0", last + 8_000_000).unwrap(),
        tolerant.lookup("base", "tool0", last).unwrap()
    );
    assert!(tolerant.lookup("base", "tool0", last + 8_000_001).is_err());
}

#[test]
fn a_topic_of_another_type_is_refused() {
    let rec = open(&fixture("tier1-ur5-clean.mcap"));
    let err = TfBuffer::from_recording(
        &rec,
        TfOptions {
            tf_topic: "/joint_states".into(),
            ..TfOptions::default()
        },
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: /joint_states holds sensor_msgs/msg/JointState, not tf2_msgs/msg/TFMessage",
            rec.path().display()
        )
    );
}

/// The CameraInfos on `topic`, typed.
fn camera_infos(rec: &Recording, topic: &str) -> Vec<CameraInfo> {
    let filter = ReadFilter {
        topics: vec![topic.into()],
        ..ReadFilter::all()
    };
    rec.messages(&filter)
        .map(|m| CameraInfo::decode(&m.unwrap().data, WireFormat::Cdr).unwrap())
        .collect()
}

#[test]
fn fixture_colour_frames_each_pair_with_their_depth_and_carry_the_camera_info_intrinsics() {
    for name in FIXTURES {
        let rec = open(&fixture(name));
        let options = RgbdOptions {
            tolerance_ns: 0,
            ..RgbdOptions::default()
        };
        let index = RgbdIndex::build(&rec, &options).unwrap();
        let colour_count = rec
            .channels_on(&options.color_topic)
            .map(|c| c.message_count)
            .sum::<u64>() as usize;
        let report = index.report();
        assert!(colour_count > 0, "{name}");
        assert_eq!(index.pairs().len(), colour_count, "{name}");
        assert_eq!(
            (
                report.unpaired_color,
                report.unpaired_depth,
                report.max_gap_ns
            ),
            (0, 0, 0),
            "{name}"
        );
        let infos = camera_infos(&rec, &options.color_info_topic);
        assert_eq!(report.camera_infos, 2 * infos.len(), "{name}");
        assert_eq!(report.distinct_camera_infos, 2, "{name}: one per topic");
        for (pair, info) in index.pairs().iter().zip(&infos) {
            assert_eq!(pair.color.kind, ImageKind::Raw);
            assert_eq!(&*pair.color.frame_id, "camera_color_optical_frame");
            assert_eq!(pair.color.stamp_ns, info.header.stamp_nanos);
            let k = index.intrinsics(&rec, &pair.color).unwrap();
            assert_eq!(
                (
                    k.camera.fx,
                    k.camera.fy,
                    k.camera.cx,
                    k.camera.cy,
                    k.camera.width,
                    k.camera.height,
                    k.stamp_ns
                ),
                (
                    info.k[0],
                    info.k[4],
                    info.k[2],
                    info.k[5],
                    info.width,
                    info.height,
                    info.header.stamp_nanos
                ),
                "{name}"
            );
            assert_eq!(
                index.intrinsics(&rec, &pair.depth).unwrap().camera.fx,
                info.k[0]
            );
        }
    }
}

#[test]
fn fixture_pairs_decode_alone_and_in_one_pass_to_the_same_pixels() {
    let rec = open(&fixture("tier1-ur5-clean.mcap"));
    let index = RgbdIndex::build(&rec, &RgbdOptions::default()).unwrap();
    let first = index.decode_pair(&rec, &index.pairs()[0]).unwrap();
    assert!(matches!(first.color, Pixels::Rgb8(_)));
    assert!(matches!(first.depth, Pixels::Depth16(_)));
    assert_eq!(first.color.dimensions(), (320, 240));
    assert_eq!(first.depth.dimensions(), (320, 240));
    let mut seen = Vec::new();
    index
        .decode_pairs::<SyncError>(&rec, |pair, frame| {
            if seen.is_empty() {
                assert_eq!(frame, first);
            }
            assert_eq!(frame.color_stamp_ns, pair.color.stamp_ns);
            seen.push(pair.color.stamp_ns);
            Ok(())
        })
        .unwrap();
    let want: Vec<i64> = index.pairs().iter().map(|p| p.color.stamp_ns).collect();
    assert_eq!(seen, want);
    let last = index.pairs().last().unwrap();
    let alone = index.decode_pair(&rec, last).unwrap();
    assert_eq!(alone.color_stamp_ns, *want.last().unwrap());
}

#[test]
fn a_missing_camera_info_is_named() {
    let rec = open(&fixture("tier1-ur5-clean.mcap"));
    let index = RgbdIndex::build(
        &rec,
        &RgbdOptions {
            color_info_topic: "/nowhere/camera_info".into(),
            ..RgbdOptions::default()
        },
    )
    .unwrap();
    let err = index.intrinsics(&rec, &index.pairs()[0].color).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: /nowhere/camera_info: no CameraInfo for frame \"camera_color_optical_frame\"",
            rec.path().display()
        )
    );
}

// ---- damaged messages ----

/// An MCAP in a temp dir with colour, depth and TF messages, `(topic, type, log time, bytes)`.
fn small_mcap(dir: &tempfile::TempDir, messages: &[(&str, &str, u64, Vec<u8>)]) -> Recording {
    let path = dir.path().join("small.mcap");
    let file = std::fs::File::create(&path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(std::io::BufWriter::new(file))
        .unwrap();
    let mut channels = std::collections::BTreeMap::new();
    for (i, (topic, type_name, log_time, bytes)) in messages.iter().enumerate() {
        let id = *channels.entry(*topic).or_insert_with(|| {
            let schema = w.add_schema(type_name, "ros2msg", b"").unwrap();
            w.add_channel(schema, topic, "cdr", &Default::default())
                .unwrap()
        });
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: i as u32,
            log_time: *log_time,
            publish_time: *log_time,
        };
        w.write_to_known_channel(&header, bytes).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    open(&path)
}

fn image_bytes(stamp: i64, encoding: &str) -> Vec<u8> {
    use duplo_batch::msg::{CdrEncode, Image};
    let mut img = Image {
        height: 1,
        width: 2,
        encoding: encoding.into(),
        step: if encoding == "rgb8" { 6 } else { 4 },
        ..Image::default()
    };
    img.data = vec![7; img.step as usize];
    img.header.stamp_nanos = stamp;
    img.header.frame_id = "cam".into();
    img.to_cdr().unwrap()
}

#[test]
fn damaged_image_and_tf_messages_are_counted_and_skipped() {
    use duplo_batch::msg::CdrEncode;
    let dir = tempfile::tempdir().unwrap();
    let image = "sensor_msgs/msg/Image";
    let tf_type = "tf2_msgs/msg/TFMessage";
    let good_tf = TfMessage {
        transforms: vec![TransformStamped::from_pose(
            100,
            "base",
            "tool0",
            &Isometry3::identity(),
        )],
    }
    .to_cdr()
    .unwrap();
    let rec = small_mcap(
        &dir,
        &[
            (
                "/camera/color/image_raw",
                image,
                100,
                image_bytes(100, "rgb8"),
            ),
            ("/camera/color/image_raw", image, 200, vec![0, 1, 0, 0, 9]),
            (
                "/camera/aligned_depth_to_color/image_raw",
                image,
                101,
                image_bytes(100, "16UC1"),
            ),
            ("/tf", tf_type, 100, good_tf),
            (
                "/tf",
                tf_type,
                200,
                vec![0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff],
            ),
        ],
    );
    let index = RgbdIndex::build(&rec, &RgbdOptions::default()).unwrap();
    assert_eq!((index.pairs().len(), index.report().undecodable), (1, 1));
    let err = index.first_undecodable().unwrap().to_string();
    assert!(
        err.starts_with(&format!(
            "{}: /camera/color/image_raw at log time 200 ns: sensor_msgs/msg/Image: field `header.stamp`",
            rec.path().display()
        )),
        "{err}"
    );
    let frame = index.decode_pair(&rec, &index.pairs()[0]).unwrap();
    assert_eq!(frame.color.dimensions(), (2, 1));
    let tf = TfBuffer::from_recording(&rec, TfOptions::default()).unwrap();
    assert_eq!((tf.report().messages, tf.report().undecodable), (2, 1));
    assert!(tf.lookup("base", "tool0", 100).is_ok());
}
