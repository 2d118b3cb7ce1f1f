//! `duplo-batch replay` end to end on the fixture recordings: the five tables against their
//! schema files (read back by pyarrow), phases inferred without `/assembly/event` against the
//! recorded events, a copy without `/gt/*`, events or the generator's verdicts (written by the
//! `mcap` package) replayed, the same recording as a ROS 1 and a ROS 2 bag (written by rosbags'
//! converter) replayed to the same result, the fixtures' injected faults against replay's labels,
//! and the exact message of each broken input.

mod common;

use std::collections::BTreeMap;

use common::{peer_json, run, stderr, stdout, strip_recording};
use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::perception::command::choose_pipeline;
use duplo_batch::replay::phases::{State, Timeline};
use duplo_batch::replay::run::recorded_events;
use duplo_batch::replay::signals::Signals;
use serde_json::Value;

const FIXTURES: [&str; 4] = [
    "tier1-ur5-clean",
    "tier2-panda-missed-grasp",
    "tier3-panda-offcenter-offset",
    "tier3-ur5-tilt-insertion",
];

fn fixture(name: &str) -> String {
    format!(
        "{}/datasets/fixtures/{name}.mcap",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn tables(dir: &std::path::Path) -> BTreeMap<String, Value> {
    peer_json(
        "pyarrow",
        "peers/replay_tables.py",
        &[dir.to_str().unwrap()],
    )
}

/// A copy of `name` without the topics under `drop` (and the generator's verdicts), written by
/// the `mcap` package.
fn stripped(name: &str, dir: &std::path::Path, drop: &[&str]) -> String {
    let out = dir.join(format!("{name}-stripped.mcap"));
    strip_recording(&fixture(name), &out, drop);
    out.display().to_string()
}

fn replay_json(log: &str, out: &std::path::Path, extra: &[&str]) -> Value {
    let mut args = vec!["replay", log, "-o", out.to_str().unwrap(), "--json", "-q"];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

#[test]
fn replay_writes_the_five_tables_as_their_schema_files_say_with_the_run_id_on_every_row() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = run(&[
        "replay",
        &fixture("tier3-panda-offcenter-offset"),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("6 steps, phases from events"), "{text}");
    assert!(
        text.contains("off_center_closure, small_part_tilt"),
        "{text}"
    );
    assert!(
        text.contains("success yes · execution accuracy 0.33"),
        "{text}"
    );
    let run_id = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("run "))
        .and_then(|l| l.split(' ').next())
        .unwrap()
        .to_string();
    let t = tables(&out);
    assert!(
        !out.join("evaluation.parquet").exists(),
        "written only with --evaluate"
    );
    for (name, _, _) in duplo_batch::replay::tables::COLUMNS {
        if name == "evaluation" {
            continue;
        }
        let schema: Value = serde_json::from_str(
            &std::fs::read_to_string(format!(
                "{}/schemas/replay/{name}.json",
                env!("CARGO_MANIFEST_DIR")
            ))
            .unwrap(),
        )
        .unwrap();
        let (got, want) = common::table_and_schema_columns(&t[name], &schema);
        assert_eq!(got, want, "{name}");
        let ids = t[name]["run_ids"].as_array().unwrap();
        assert_eq!(ids.len(), 1, "{name}");
        assert!(ids[0].as_str().unwrap().starts_with(&run_id), "{name}");
        assert_eq!(t[name]["meta"]["duplo.schema_version"], "1", "{name}");
        assert!(!out.join(format!("{name}.parquet.tmp")).exists());
    }
    assert_eq!(t["runs"]["rows"], 1);
    assert_eq!(t["steps"]["rows"], 6);
    assert_eq!(t["bricks"]["rows"], 5);
    assert_eq!(t["runs"]["row"]["phase_source"], "events");
    assert_eq!(t["runs"]["row"]["robot"], "panda");
    assert_eq!(t["runs"]["row"]["tier"], "3");
    assert_eq!(t["steps"]["outcomes"][0][2], "off_center_closure");
    assert_eq!(
        t["steps"]["outcomes"][0][3],
        "off_center_closure,small_part_tilt"
    );
}

#[test]
fn inferred_phases_are_within_100_ms_of_the_recorded_events_on_every_fixture() {
    for name in FIXTURES {
        let rec = ingest::open(fixture(name), &OpenOptions::default()).unwrap();
        let (pipeline, _) = choose_pipeline(&rec, None, &[]).unwrap();
        let signals = Signals::read(&rec, &pipeline, &mut Vec::new()).unwrap();
        let events = recorded_events(&rec, &pipeline).unwrap();
        let truth = Timeline::from_events(&events, signals.end_ns());
        let inferred = Timeline::infer(&signals, &pipeline.replay);
        let key =
            |t: &duplo_batch::replay::phases::Transition| (t.step, t.attempt, t.state, t.result);
        let want: Vec<_> = truth.transitions.iter().map(key).collect();
        let got: Vec<_> = inferred.transitions.iter().map(key).collect();
        assert_eq!(got, want, "{name}");
        for (a, b) in truth.transitions.iter().zip(&inferred.transitions) {
            // The first PERCEIVE is the one transition the robot's motion cannot show: it
            // stands still through PLAN and PERCEIVE.
            if a.step == 0 && a.attempt == 1 && a.state == State::Perceive {
                continue;
            }
            let dt_ms = (b.t_ns - a.t_ns).abs() as f64 / 1e6;
            assert!(dt_ms <= 100.0, "{name}: {:?} off by {dt_ms} ms", key(a));
        }
        for (what, x, y) in [
            ("planning", inferred.planning_s(), truth.planning_s()),
            (
                "manipulation",
                inferred.manipulation_s(),
                truth.manipulation_s(),
            ),
        ] {
            assert!(((x - y) / y).abs() < 0.01, "{name}: {what} {x} s vs {y} s");
        }
    }
}

#[test]
fn a_recording_without_truth_events_or_verdicts_replays_to_the_same_labels() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["tier2-panda-missed-grasp", "tier3-panda-offcenter-offset"] {
        let robot_only = stripped(name, dir.path(), &["/gt/", "/assembly/event"]);
        let with = replay_json(&fixture(name), &dir.path().join("a"), &[]);
        let without = replay_json(&robot_only, &dir.path().join("b"), &[]);
        assert_eq!(with["phase_source"], "events");
        assert_eq!(without["phase_source"], "inferred");
        let labels = |v: &Value| -> Vec<(u64, Value)> {
            v["steps"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| (s["step"].as_u64().unwrap(), s["labels"].clone()))
                .collect()
        };
        assert_eq!(labels(&with), labels(&without), "{name}");
        for k in [
            "success",
            "execution_accuracy",
            "stability_violation_rate",
            "completion",
        ] {
            assert_eq!(with[k], without[k], "{name}: {k}");
        }
        let warned = without["warnings"].as_array().unwrap();
        assert!(
            warned.iter().any(|w| w
                .as_str()
                .unwrap()
                .contains("/assembly/event is not recorded")),
            "{warned:?}"
        );
        // Evaluation needs the truth, and says so.
        let o = run(&[
            "replay",
            &robot_only,
            "-o",
            dir.path().join("c").to_str().unwrap(),
            "--evaluate",
            "-q",
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(
                "--evaluate needs /gt/bricks and /assembly/event, which the recording lacks"
            ),
            "{}",
            stderr(&o)
        );
    }
}

/// The fixtures' injected faults (datasets/fixtures/fixtures.txt) as replay's evaluation scores
/// them: every label replay gives is the truth's, and it finds four of the five faults (the one
/// missed: the tilted blue 2x2 on the blue 4x2 of tier3-ur5-tilt-insertion, which perception
/// does not split from the brick under it).
#[test]
fn the_fixtures_faults_are_labelled_and_nothing_else_is() {
    let dir = tempfile::tempdir().unwrap();
    let (mut found, mut faults) = (0, 0);
    for name in FIXTURES {
        let v = replay_json(&fixture(name), &dir.path().join(name), &["--evaluate"]);
        let e = &v["evaluation"];
        // evaluation.parquet holds the same step scores as the JSON.
        let written = &tables(&dir.path().join(name))["evaluation"]["steps"];
        let scored: Vec<Value> = e["steps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                let label = |v: &Value| v.as_str().unwrap_or("").to_string();
                serde_json::json!([s["step"], label(&s["truth"]), label(&s["predicted"])])
            })
            .collect();
        assert_eq!(written, &Value::Array(scored), "{name}");
        for s in e["steps"].as_array().unwrap() {
            let (truth, predicted) = (&s["truth"], &s["predicted"]);
            if !predicted.is_null() {
                assert_eq!(predicted, truth, "{name}: step {}", s["step"]);
            }
            if !truth.is_null() {
                faults += 1;
                found += usize::from(predicted == truth);
            }
        }
        for m in e["metrics"].as_array().unwrap() {
            let (r, t) = (m["replay"].as_f64().unwrap(), m["truth"].as_f64().unwrap());
            match m["name"].as_str().unwrap() {
                "planning_time_s" | "manipulation_time_s" => {
                    assert!(((r - t) / t).abs() < 0.01, "{name}: {m}")
                }
                "success" | "stability_violation_rate" => assert_eq!(r, t, "{name}: {m}"),
                _ => {}
            }
        }
    }
    assert_eq!(faults, 5);
    assert!(found >= 4, "{found} of {faults} faults labelled");
    let v = replay_json(&fixture("tier3-panda-offcenter-offset"), dir.path(), &[]);
    let first = &v["steps"][0]["labels"];
    assert_eq!(
        first,
        &serde_json::json!(["off_center_closure", "small_part_tilt"])
    );
}

#[test]
fn bad_input_is_one_line_naming_what_is_wrong_and_what_can_still_be_done_is() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let no_joints = stripped("tier1-ur5-clean", dir.path(), &["/joint_states"]);
    let o = run(&["replay", &no_joints, "-o", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim_end(),
        format!(
            "error: {no_joints}: topic /joint_states is missing or empty; it is needed for the TCP, the gripper opening and every step's phases"
        )
    );
    let no_spec = dir.path().join("no-spec.mcap");
    strip_recording(&fixture("tier1-ur5-clean"), &no_spec, &["@target.yaml"]);
    let o = run(&[
        "replay",
        no_spec.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o).trim_end(),
        format!(
            "error: {}: no target spec: the recording has no target.yaml attachment; give one with --spec",
            no_spec.display()
        )
    );
    let spec = format!(
        "{}/datasets/structures/tier1/task_001.yaml",
        env!("CARGO_MANIFEST_DIR")
    );
    let o = run(&[
        "replay",
        no_spec.to_str().unwrap(),
        "--spec",
        &spec,
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[
        "replay",
        &fixture("tier1-ur5-clean"),
        "--spec",
        "nope.yaml",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).starts_with("error: nope.yaml: cannot read:"),
        "{}",
        stderr(&o)
    );
    // A recording cut in the middle of a step: what was recorded is replayed, the step is cut.
    let bytes = std::fs::read(fixture("tier1-ur5-clean")).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 4]).unwrap();
    let o = run(&[
        "replay",
        cut.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("the recording ends inside the step"), "{err}");
    assert!(stdout(&o).contains(" cut "), "{}", stdout(&o));
    let t = tables(&out);
    let outcomes = t["steps"]["outcomes"].as_array().unwrap();
    assert_eq!(outcomes.last().unwrap()[1], "cut", "{outcomes:?}");
}

#[test]
fn duplicated_and_reordered_joint_states_are_warned_about_and_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let name = "tier2-panda-missed-grasp";
    let damaged = dir.path().join("disorder.mcap");
    let done: BTreeMap<String, u64> = peer_json(
        "mcap",
        "peers/mcap_disorder.py",
        &[
            fixture(name).as_str(),
            damaged.to_str().unwrap(),
            "/joint_states",
        ],
    );
    assert!(
        done["duplicated"] > 100 && done["swapped"] > 100,
        "{done:?}"
    );
    let clean = replay_json(&fixture(name), &dir.path().join("a"), &["--ignore-events"]);
    let v = replay_json(
        damaged.to_str().unwrap(),
        &dir.path().join("b"),
        &["--ignore-events"],
    );
    let warned: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        warned.iter().any(|w| w.ends_with(&format!(
            "/joint_states: {} duplicated sample(s) dropped",
            done["duplicated"]
        ))),
        "{warned:?}"
    );
    assert!(
        warned
            .iter()
            .any(|w| w.contains("stamped earlier than the one logged before them")),
        "{warned:?}"
    );
    for k in [
        "steps",
        "success",
        "execution_accuracy",
        "planning_time_s",
        "manipulation_time_s",
    ] {
        assert_eq!(v[k], clean[k], "{k}");
    }
}

#[test]
fn without_the_camera_replay_still_gives_steps_phases_and_times_and_says_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let name = "tier2-panda-missed-grasp";
    let no_camera = stripped(name, dir.path(), &["/camera/"]);
    let v = replay_json(&no_camera, &dir.path().join("a"), &[]);
    let with = replay_json(&fixture(name), &dir.path().join("b"), &[]);
    let warned = v["warnings"].as_array().unwrap();
    assert!(
        warned.iter().any(|w| w.as_str().unwrap().contains(
            "the recording has no RGB-D pairs on /camera/color/image_raw and /camera/aligned_depth_to_color/image_raw; perception is needed for every brick's pose"
        )),
        "{warned:?}"
    );
    for k in ["planning_time_s", "manipulation_time_s"] {
        assert_eq!(v[k], with[k], "{k}");
    }
    let outcomes = |x: &Value| -> Vec<Value> {
        x["steps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["outcome"].clone())
            .collect()
    };
    assert_eq!(outcomes(&v), outcomes(&with));
    // The empty closure is still seen, but without a view of the bricks its cause is unknown.
    assert_eq!(v["steps"][1]["labels"], serde_json::json!(["unknown"]));
    assert_eq!(v["success"], false);
}

#[test]
fn the_same_run_as_a_ros1_bag_and_a_ros2_bag_written_by_rosbags_replays_to_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let name = "tier3-ur5-tilt-insertion";
    let bags: BTreeMap<String, Value> = peer_json(
        "rosbags, mcap",
        "peers/mcap_to_bags.py",
        &[fixture(name).as_str(), dir.path().to_str().unwrap()],
    );
    // A bag has no attachments and no metadata: the spec and the robot's pipeline are given.
    let spec = dir.path().join("target.yaml");
    let pipeline = format!(
        "{}/pipelines/ur5-realsense.yaml",
        env!("CARGO_MANIFEST_DIR")
    );
    let given = [
        "--spec",
        spec.to_str().unwrap(),
        "--pipeline",
        pipeline.as_str(),
    ];
    let mcap = replay_json(&fixture(name), &dir.path().join("mcap"), &given);
    assert_eq!(
        mcap["steps"][3]["labels"],
        serde_json::json!(["incomplete_insertion"])
    );
    let without_source = |mut v: Value| {
        let o = v.as_object_mut().unwrap();
        // The run id hashes the file; the tier is read from the MCAP's metadata.
        o.remove("run_id");
        o.remove("tier");
        v
    };
    let mcap_tables = tables(&dir.path().join("mcap"));
    for (bag, what) in &bags {
        assert_eq!(what["messages"], 12277, "{bag}: {what}");
        let path = what["path"].as_str().unwrap();
        let out = dir.path().join(format!("out-{bag}"));
        let got = replay_json(path, &out, &given);
        assert_eq!(
            without_source(got),
            without_source(mcap.clone()),
            "{bag} replays differently"
        );
        let t = tables(&out);
        for (table, key) in [("steps", "outcomes"), ("failures", "labels")] {
            assert_eq!(t[table][key], mcap_tables[table][key], "{bag}: {table}");
        }
    }
}
