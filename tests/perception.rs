//! `duplo-batch perceive` end to end on the fixture recordings: the three tables against their
//! schema files (read back by pyarrow), exact messages for bad input, and accuracy against the
//! recordings' ground truth. ADD-S is checked against the BOP toolkit's own `pose_error.adi`.

mod common;

use std::collections::BTreeMap;

use common::{peer_json, run, stderr, stdout, strip_recording};
use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::model::pose::rot_z;
use duplo_batch::perception::evaluate::{adds, adds_points, evaluate_recording};
use duplo_batch::perception::frame::GeometricDetector;
use duplo_batch::perception::model::BrickModel;
use duplo_batch::perception::run::PerceiveOptions;
use duplo_batch::pipeline::Pipeline;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde_json::Value;

fn fixture(name: &str) -> String {
    format!(
        "{}/datasets/fixtures/{name}.mcap",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn perceive_writes_the_three_tables_as_their_schema_files_say_with_the_run_id_on_every_row() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let dbg = dir.path().join("dbg");
    let o = run(&[
        "perceive",
        &fixture("tier3-panda-offcenter-offset"),
        "-o",
        out.to_str().unwrap(),
        "--every",
        "4",
        "--debug-images",
        dbg.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("pipeline pipelines/panda-sim.yaml (embedded)"),
        "{text}"
    );
    assert!(text.contains("61 of 242 RGB-D frames perceived"), "{text}");
    let run_id = text
        .lines()
        .find_map(|l| l.strip_prefix("run "))
        .and_then(|l| l.split(':').next())
        .unwrap()
        .to_string();
    let tables: BTreeMap<String, Value> = peer_json(
        "pyarrow",
        "peers/perception_tables.py",
        &[out.to_str().unwrap()],
    );
    for (name, schema_text) in duplo_batch::perception::tables::SCHEMA_FILES {
        let schema: Value = serde_json::from_str(schema_text).unwrap();
        let t = &tables[name];
        let (got, want) = common::table_and_schema_columns(t, &schema);
        assert_eq!(got, want, "{name}");
        assert_eq!(t["run_ids"], serde_json::json!([run_id]), "{name}");
        assert_eq!(
            t["meta"]["duplo.schema_version"], schema["schema_version"],
            "{name}"
        );
        assert!(t["rows"].as_u64().unwrap() > 0, "{name}");
    }
    let time = &tables["poses"]["columns"][1];
    assert_eq!(time[1], "timestamp[ns, tz=UTC]");
    assert_eq!(tables["detections"]["accepted"], tables["poses"]["rows"]);
    assert!(tables["poses"]["max_quat_norm_error"].as_f64().unwrap() < 1e-9);
    let images = std::fs::read_dir(&dbg).unwrap().count();
    assert_eq!(images, 61);
    assert!(!out.join("poses.parquet.tmp").exists());
}

#[test]
fn a_query_keeps_only_its_bricks_and_frozen_answers_from_the_first_observation() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("q");
    let o = run(&[
        "perceive",
        &fixture("tier1-ur5-clean"),
        "-o",
        out.to_str().unwrap(),
        "--query",
        "yellow 2x2 on pick_plate",
        "--frozen",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(text.matches("frozen: ").count(), 1, "{text}");
    assert!(
        text.contains("frozen: yellow brick_2x2 on pick_plate"),
        "{text}"
    );
    let tables: BTreeMap<String, Value> = peer_json(
        "pyarrow",
        "peers/perception_tables.py",
        &[out.to_str().unwrap()],
    );
    assert_eq!(
        tables["detections"]["verdicts"],
        serde_json::json!(["accepted"])
    );
}

#[test]
fn bad_input_is_one_line_naming_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = run(&[
        "perceive",
        &fixture("tier1-ur5-clean"),
        "-o",
        out.to_str().unwrap(),
        "--query",
        "rde 2x4",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("\"rde\"") && err.contains("did you mean \"red\""),
        "{err}"
    );
    let o = run(&[
        "perceive",
        &fixture("tier1-ur5-clean"),
        "-o",
        out.to_str().unwrap(),
        "--evaluate",
        "--perturb",
        "fog",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown perturbation \"fog\" (known: brightness+30,"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "perceive",
        &fixture("tier1-ur5-clean"),
        "-o",
        out.to_str().unwrap(),
        "--set",
        "topics.color=/nope",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("tier1-ur5-clean.mcap") && err.contains("/nope"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn add_s_is_the_bop_toolkits_adi() {
    let cat = Catalog::embedded();
    let model = BrickModel::new(cat.get("brick_4x2").unwrap(), cat.stud_pitch_m);
    let truth = Isometry3::from_parts(
        Translation3::new(0.01, -0.02, 0.6),
        UnitQuaternion::from_euler_angles(2.8, 0.2, 0.4),
    );
    let estimates = [
        Isometry3::translation(0.002, 0.0, 0.0) * truth,
        truth * Isometry3::from_parts(Translation3::identity(), rot_z(std::f64::consts::PI)),
        truth
            * Isometry3::from_parts(
                Translation3::new(0.0, 0.001, 0.0),
                UnitQuaternion::from_euler_angles(0.05, 0.0, 0.1),
            ),
    ];
    let pts: Vec<[f64; 3]> = adds_points(&model)
        .iter()
        .map(|p| [p.x * 1e3, p.y * 1e3, p.z * 1e3])
        .collect();
    let rt = |p: &Isometry3<f64>| {
        let r = p.rotation.to_rotation_matrix();
        let m = r.matrix();
        let rows: Vec<Vec<f64>> = (0..3)
            .map(|i| (0..3).map(|j| m[(i, j)]).collect())
            .collect();
        (
            rows,
            p.translation
                .vector
                .iter()
                .map(|v| v * 1e3)
                .collect::<Vec<f64>>(),
        )
    };
    let (rg, tg) = rt(&truth);
    let cases: Vec<Value> = estimates
        .iter()
        .map(|e| {
            let (re, te) = rt(e);
            serde_json::json!({"points": pts, "R_est": re, "t_est": te, "R_gt": rg, "t_gt": tg})
        })
        .collect();
    let input = serde_json::to_string(&cases).unwrap();
    let py = common::python("numpy, scipy");
    let mut child = std::process::Command::new(py)
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/peers/bop_adi.py"
        ))
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let theirs: Vec<f64> = serde_json::from_slice(&out.stdout).unwrap();
    for (e, t) in estimates.iter().zip(&theirs) {
        let ours = adds(&model, e, &truth) * 1e3;
        assert!((ours - t).abs() < 1e-6, "ours {ours} mm, BOP {t} mm");
    }
    // A half turn of a 2-fold symmetric brick is almost no error to ADD-S: what is left is the
    // spacing of the points it is computed on, far under 10 % of the 75 mm diameter.
    assert!(theirs[1] < 1.5 && theirs[1] < theirs[0], "{theirs:?}");
}

/// What perception reaches on the fixtures today (320x240, 5 Hz): the floors below are the
/// figures measured when this test was written, so a change that loses accuracy fails; the
/// issue's own targets (0.98, 1 mm fused) are reported in reports/perception.md.
#[test]
fn perception_on_the_fixtures_holds_its_measured_accuracy() {
    for (name, pipe, precision, recall) in [
        ("tier1-ur5-clean", "ur5-realsense", 0.98, 0.95),
        ("tier2-panda-missed-grasp", "panda-sim", 0.95, 0.91),
        ("tier3-ur5-tilt-insertion", "ur5-realsense", 0.94, 0.77),
        ("tier3-panda-offcenter-offset", "panda-sim", 0.97, 0.94),
    ] {
        let rec = ingest::open(fixture(name), &OpenOptions::default()).unwrap();
        let pipeline = Pipeline::embedded(pipe).unwrap();
        let det = GeometricDetector::new(Catalog::embedded(), &pipeline.perception);
        let e = evaluate_recording(&rec, &pipeline, &det, &PerceiveOptions::default()).unwrap();
        let (t, r) = e.median_errors();
        assert!(
            e.precision() >= precision,
            "{name}: precision {}",
            e.precision()
        );
        assert!(e.recall() >= recall, "{name}: recall {}", e.recall());
        assert!(t <= 0.002 && r <= 2.0, "{name}: median {t} m {r} deg");
        assert!(
            e.adds_recall() >= 0.98,
            "{name}: ADD-S recall {}",
            e.adds_recall()
        );
    }
}

#[test]
fn evaluate_prints_the_figures_and_fused_tracks_are_within_a_millimetre_and_a_degree() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&[
        "perceive",
        &fixture("tier3-panda-offcenter-offset"),
        "-o",
        dir.path().to_str().unwrap(),
        "--evaluate",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("evaluation "))
        .unwrap();
    let e: Value = serde_json::from_str(line).unwrap();
    assert!(e["track_windows"].as_u64().unwrap() > 20, "{e}");
    assert!(
        e["track_median_translation_mm"].as_f64().unwrap() <= 1.0,
        "{e}"
    );
    assert!(
        e["track_median_rotation_deg"].as_f64().unwrap() <= 1.0,
        "{e}"
    );
    assert!(e["precision"].as_f64().unwrap() >= 0.97, "{e}");
    assert!(e["tilt_recall"].as_f64().unwrap() >= 0.95, "{e}");
    // The same run with a perturbation still holds: JPEG at quality 80.
    let o = run(&[
        "perceive",
        &fixture("tier3-panda-offcenter-offset"),
        "-o",
        dir.path().to_str().unwrap(),
        "--evaluate",
        "--perturb",
        "jpeg80",
        "--quiet",
    ]);
    let text = stdout(&o);
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("evaluation "))
        .unwrap();
    let j: Value = serde_json::from_str(line).unwrap();
    assert!(j["precision"].as_f64().unwrap() >= 0.95, "{j}");
    assert!(j["recall"].as_f64().unwrap() >= 0.9, "{j}");
}

/// The first line `perceive` prints for the light, as its three gains.
fn white_balance_gains(text: &str) -> Option<Vec<f64>> {
    let gains = text
        .lines()
        .find_map(|l| l.strip_prefix("white balance: channel gains "))?;
    Some(
        gains
            .split_whitespace()
            .take(3)
            .map(|g| g.trim_end_matches(',').parse().unwrap())
            .collect(),
    )
}

/// A warmer light (the `white-balance` perturbation: sRGB gains 1.12, 1.0, 0.88, about 1.3,
/// 1.0, 0.75 in linear light) is found from the bricks of the first frames, and perception
/// holds under it; a scene whose bricks do not measure the light (red, green and blue only)
/// is left with the palette as it is.
#[test]
fn a_warm_white_balance_is_found_from_the_bricks_and_perception_holds_under_it() {
    let dir = tempfile::tempdir().unwrap();
    let perceive = |name: &str, perturb: &[&str]| {
        let path = fixture(name);
        let mut args = vec!["perceive", "-o", dir.path().to_str().unwrap(), "--evaluate"];
        args.extend_from_slice(perturb);
        args.push(&path);
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let text = perceive("tier2-panda-missed-grasp", &["--perturb", "white-balance"]);
    let gains = white_balance_gains(&text).unwrap_or_else(|| panic!("no light in {text}"));
    assert!(gains[0] > 1.2 && gains[2] < 0.8, "{gains:?}");
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("evaluation "))
        .unwrap();
    let e: Value = serde_json::from_str(line).unwrap();
    assert!(e["recall"].as_f64().unwrap() >= 0.98, "{e}");
    assert!(e["precision"].as_f64().unwrap() >= 0.99, "{e}");
    let text = perceive("tier3-panda-offcenter-offset", &[]);
    assert_eq!(white_balance_gains(&text), None, "{text}");
}

/// What `perceive` writes for a recording, without the run id (a stripped copy is another file).
fn tables_without_run_id(dir: &std::path::Path) -> BTreeMap<String, Value> {
    let mut t: BTreeMap<String, Value> = peer_json(
        "pyarrow",
        "peers/perception_tables.py",
        &[dir.to_str().unwrap()],
    );
    for v in t.values_mut() {
        v.as_object_mut().unwrap().remove("run_ids");
        v["meta"].as_object_mut().unwrap().remove("duplo.run_id");
    }
    t
}

#[test]
fn a_recording_without_ground_truth_or_events_perceives_the_same_bricks() {
    let dir = tempfile::tempdir().unwrap();
    let stripped = dir.path().join("robot.mcap");
    let kept = strip_recording(
        &fixture("tier3-ur5-tilt-insertion"),
        &stripped,
        &["/gt/", "/assembly/event"],
    );
    assert!(
        kept.keys()
            .all(|t| !t.starts_with("/gt/") && t != "/assembly/event"),
        "{kept:?}"
    );
    assert!(
        kept.contains_key("/camera/color/image_raw") && kept.contains_key("/tf"),
        "{kept:?}"
    );
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for (log, out) in [
        (fixture("tier3-ur5-tilt-insertion"), &a),
        (stripped.display().to_string(), &b),
    ] {
        let o = run(&["perceive", &log, "-o", out.to_str().unwrap(), "--quiet"]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stdout(&o).contains("219 of 219 RGB-D frames perceived"),
            "{}",
            stdout(&o)
        );
    }
    assert_eq!(tables_without_run_id(&a), tables_without_run_id(&b));
    // Evaluation needs the truth, and says so.
    let o = run(&[
        "perceive",
        stripped.to_str().unwrap(),
        "-o",
        b.to_str().unwrap(),
        "--evaluate",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no ground truth on /gt/bricks"),
        "{}",
        stderr(&o)
    );
}
