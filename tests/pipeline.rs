//! The pipeline file (`src/pipeline`): the shipped files, their documentation, parse errors,
//! `--set` overrides, the conversion into the sync stage's options, and exit codes.

use std::collections::BTreeSet;
use std::path::Path;

use duplo_batch::error::{EXIT_BAD_INPUT, exit_code, one_line};
use duplo_batch::pipeline::{EMBEDDED, Pipeline};
use duplo_batch::robot::RobotModel;
use duplo_batch::sync::IntrinsicsPolicy;

fn shipped(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("pipelines/{name}.yaml"));
    std::fs::read_to_string(path).expect("shipped pipeline file")
}

/// The dotted keys of a YAML text in block style, with whether the line above each is a
/// comment.
fn yaml_keys(text: &str) -> Vec<(String, bool)> {
    let mut sections: Vec<(usize, String)> = Vec::new();
    let mut keys = Vec::new();
    let mut previous = "";
    for line in text.lines() {
        let trimmed = line.trim_start();
        if !trimmed.is_empty() && !trimmed.starts_with('#') {
            let indent = line.len() - trimmed.len();
            let (key, value) = trimmed.split_once(':').expect("a key: line");
            sections.retain(|(i, _)| *i < indent);
            let dotted = sections
                .iter()
                .map(|(_, k)| k.as_str())
                .chain([key])
                .collect::<Vec<_>>()
                .join(".");
            keys.push((dotted, previous.trim_start().starts_with('#')));
            if value.trim().is_empty() {
                sections.push((indent, key.to_string()));
            }
        }
        previous = line;
    }
    keys
}

/// The dotted leaf and section keys of the Rust struct.
fn struct_keys(value: &serde_json::Value, prefix: &str, out: &mut BTreeSet<String>) {
    if let serde_json::Value::Object(map) = value {
        for (k, v) in map {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            out.insert(key.clone());
            struct_keys(v, &key, out);
        }
    }
}

#[test]
fn shipped_files_parse_and_are_the_robot_defaults() {
    let ur5 = Pipeline::from_yaml(&shipped("ur5-realsense"), "ur5-realsense.yaml").unwrap();
    let panda = Pipeline::from_yaml(&shipped("panda-sim"), "panda-sim.yaml").unwrap();
    assert_eq!(ur5, Pipeline::for_robot(RobotModel::Ur5));
    assert_eq!(panda, Pipeline::for_robot(RobotModel::Panda));
    assert_eq!(ur5.robot_model(), RobotModel::Ur5);
    assert_eq!(panda.robot_model(), RobotModel::Panda);
    assert_eq!(ur5.gripper_model(), RobotModel::Ur5.gripper());
    assert_eq!(panda.gripper_model(), RobotModel::Panda.gripper());
    assert_eq!(ur5, Pipeline::embedded("ur5-realsense").unwrap());
    // The shipped topics and frames are the names synth writes.
    assert_eq!(ur5.topics, Default::default());
    assert_eq!(ur5.frames, Default::default());
    assert_eq!(panda.topics, Default::default());
}

#[test]
fn every_key_is_shipped_with_a_comment_above_it() {
    // The check itself sees a missing comment and nests keys by indentation.
    assert_eq!(
        yaml_keys("# a section\na:\n  b: 1\nc: 2\n"),
        [
            ("a".into(), true),
            ("a.b".into(), false),
            ("c".into(), false)
        ]
    );
    for (name, _) in EMBEDDED {
        let text = shipped(name);
        let keys = yaml_keys(&text);
        let uncommented: Vec<&str> = keys
            .iter()
            .filter(|(_, commented)| !commented)
            .map(|(k, _)| k.as_str())
            .collect();
        assert!(
            uncommented.is_empty(),
            "{name}: no comment above {uncommented:?}"
        );
        let in_file: BTreeSet<String> = keys.into_iter().map(|(k, _)| k).collect();
        let mut in_struct = BTreeSet::new();
        let value = serde_json::to_value(Pipeline::embedded(name).unwrap()).unwrap();
        struct_keys(&value, "", &mut in_struct);
        assert_eq!(in_file, in_struct, "{name}");
        assert!(in_struct.contains("replay.match_yaw_scale_deg"));
    }
}

#[test]
fn the_benchmark_thresholds_are_the_reference_values() {
    for robot in [RobotModel::Ur5, RobotModel::Panda] {
        let r = Pipeline::for_robot(robot).replay;
        assert_eq!(
            (r.placed_xy_m, r.placed_dz_m, r.placed_yaw_deg),
            (0.006, 0.004, 8.0)
        );
        assert_eq!((r.slip_xy_m, r.slip_yaw_deg), (0.002, 3.0));
        assert_eq!(
            (
                r.match_xy_scale_m,
                r.match_dz_scale_m,
                r.match_yaw_scale_deg
            ),
            (0.006, 0.004, 8.0)
        );
    }
}

#[test]
fn an_unknown_key_is_named_with_the_closest_known_one() {
    let text = shipped("ur5-realsense").replace("  plane_inlier_m:", "  plane_inliers_m:");
    let e = Pipeline::from_yaml(&text, "my.yaml").unwrap_err();
    let line = one_line(&e);
    assert!(
        line.starts_with("my.yaml: line "),
        "the file and the line are named: {line}"
    );
    assert!(
        line.ends_with(r#": unknown field "plane_inliers_m" (did you mean "plane_inlier_m"?)"#),
        "{line}"
    );
}

#[test]
fn a_wrong_type_names_the_field() {
    let text =
        shipped("panda-sim").replace("rgbd_tolerance_ns: 10000000", "rgbd_tolerance_ns: soon");
    let line = one_line(&Pipeline::from_yaml(&text, "p.yaml").unwrap_err());
    assert!(line.starts_with("p.yaml: line "), "{line}");
    assert!(line.contains("field rgbd_tolerance_ns: "), "{line}");
}

#[test]
fn a_bad_value_is_one_line_naming_the_file_the_key_and_the_value() {
    let text = shipped("ur5-realsense").replace("placed_dz_m: 0.004", "placed_dz_m: -0.004");
    let e = Pipeline::from_yaml(&text, "bad.yaml").unwrap_err();
    assert_eq!(
        one_line(&e),
        "bad.yaml: replay.placed_dz_m = -0.004: must be positive and finite"
    );
    assert_eq!(exit_code(&e), EXIT_BAD_INPUT);
    let text = shipped("ur5-realsense").replace("schema_version: 1", "schema_version: 2");
    assert_eq!(
        one_line(&Pipeline::from_yaml(&text, "v2.yaml").unwrap_err()),
        "v2.yaml: schema_version = 2: this build reads schema_version 1"
    );
    let text = shipped("ur5-realsense").replace("depth_max_m: 1.5", "depth_max_m: 0.1");
    assert_eq!(
        one_line(&Pipeline::from_yaml(&text, "d.yaml").unwrap_err()),
        "d.yaml: perception.depth_max_m = 0.1: must be above perception.depth_min_m"
    );
}

#[test]
fn topics_and_frames_may_be_left_out() {
    let text: String = shipped("ur5-realsense");
    let without: String = text
        .split("\n\n")
        .filter(|block| !block.contains("\ntopics:") && !block.contains("\nframes:"))
        .collect::<Vec<_>>()
        .join("\n\n");
    assert!(!without.contains("color_info"));
    let p = Pipeline::from_yaml(&without, "short.yaml").unwrap();
    assert_eq!(p, Pipeline::for_robot(RobotModel::Ur5));
}

#[test]
fn set_changes_exactly_that_value() {
    let base = Pipeline::for_robot(RobotModel::Ur5);
    let mut p = base.clone();
    p.apply_set("sync.rgbd_tolerance_ns=5000000").unwrap();
    assert_eq!(p.sync.rgbd_tolerance_ns, 5_000_000);
    let mut expected = base.clone();
    expected.sync.rgbd_tolerance_ns = 5_000_000;
    assert_eq!(p, expected);

    p.apply_set("topics.color=/cam/rgb").unwrap();
    p.apply_set("sync.intrinsics=latest_before").unwrap();
    p.apply_set("perception.fusion_window_s=1.5").unwrap();
    p.apply_set("robot=panda").unwrap();
    expected.topics.color = "/cam/rgb".into();
    expected.sync.intrinsics = duplo_batch::pipeline::IntrinsicsName::LatestBefore;
    expected.perception.fusion_window_s = 1.5;
    expected.robot = duplo_batch::pipeline::RobotName::Panda;
    assert_eq!(p, expected);
}

#[test]
fn a_bad_set_errors_exactly_and_leaves_the_pipeline_unchanged() {
    let base = Pipeline::for_robot(RobotModel::Panda);
    let mut p = base.clone();
    let cases = [
        (
            "sync.rgbd_tolerance=5",
            r#"--set sync.rgbd_tolerance=5: unknown field "rgbd_tolerance" (did you mean "rgbd_tolerance_ns"?)"#,
        ),
        (
            "syn.rgbd_tolerance_ns=5",
            r#"--set syn.rgbd_tolerance_ns=5: unknown field "syn" (did you mean "sync"?)"#,
        ),
        (
            "sync.rgbd_tolerance_ns",
            "--set sync.rgbd_tolerance_ns: expected KEY=VALUE",
        ),
        (
            "sync.rgbd_tolerance_ns=",
            "--set sync.rgbd_tolerance_ns=: expected KEY=VALUE",
        ),
        (
            "sync.rgbd_tolerance_ns=soon",
            "--set sync.rgbd_tolerance_ns=soon: invalid i64",
        ),
        (
            "topics.color=[1, 2]",
            "--set topics.color=[1, 2]: expected string scalar",
        ),
        (
            "sync.rgbd_tolerance_ns.x=1",
            r#"--set sync.rgbd_tolerance_ns.x=1: "sync.rgbd_tolerance_ns" is a value, not a section"#,
        ),
        (
            "replay.slip_xy_m=0",
            "--set replay.slip_xy_m=0: replay.slip_xy_m = 0: must be positive and finite",
        ),
        (
            "robot=kuka",
            "--set robot=kuka: unknown variant `kuka`, expected one of ur5, panda",
        ),
    ];
    for (arg, message) in cases {
        let e = p.apply_set(arg).unwrap_err();
        assert_eq!(one_line(&e), message, "{arg}");
        assert_eq!(exit_code(&e), EXIT_BAD_INPUT, "{arg}");
        assert_eq!(p, base, "{arg} left the pipeline unchanged");
    }
}

#[test]
fn the_sync_options_carry_the_values() {
    let mut p = Pipeline::for_robot(RobotModel::Ur5);
    p.apply_set("topics.depth=/d").unwrap();
    p.apply_set("topics.tf_static=/ts").unwrap();
    p.apply_set("sync.intrinsics=latest_before").unwrap();
    let rgbd = p.rgbd_options();
    assert_eq!(rgbd.tolerance_ns, 10_000_000);
    assert_eq!(rgbd.intrinsics, IntrinsicsPolicy::LatestBefore);
    assert_eq!(rgbd.depth_topic, "/d");
    assert_eq!(rgbd.color_topic, p.topics.color);
    assert_eq!(rgbd.color_info_topic, p.topics.color_info);
    assert_eq!(rgbd.depth_info_topic, p.topics.depth_info);
    let tf = p.tf_options();
    assert_eq!(tf.extrapolation_ns, 8_000_000);
    assert_eq!(tf.tf_topic, "/tf");
    assert_eq!(tf.tf_static_topic, "/ts");
    assert_eq!(
        Pipeline::for_robot(RobotModel::Panda)
            .tf_options()
            .extrapolation_ns,
        4_000_000
    );
}

#[test]
fn a_missing_file_is_bad_input_named_once() {
    let e = Pipeline::load(Path::new("/nonexistent/pipe.yaml")).unwrap_err();
    assert_eq!(exit_code(&e), EXIT_BAD_INPUT);
    let line = one_line(&e);
    assert!(
        line.starts_with("/nonexistent/pipe.yaml: cannot read: "),
        "{line}"
    );
    assert_eq!(line.matches("pipe.yaml").count(), 1, "{line}");
}

#[test]
fn a_file_on_disk_loads_and_an_unknown_embedded_name_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.yaml");
    std::fs::write(&path, shipped("panda-sim")).unwrap();
    assert_eq!(
        Pipeline::load(&path).unwrap(),
        Pipeline::for_robot(RobotModel::Panda)
    );
    let e = Pipeline::embedded("kuka").unwrap_err();
    assert_eq!(
        one_line(&e),
        r#"no shipped pipeline "kuka" (shipped: "ur5-realsense", "panda-sim")"#
    );
    assert_eq!(exit_code(&e), EXIT_BAD_INPUT);
}
