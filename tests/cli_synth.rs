//! The `synth` and `synth-campaign` commands as the real binary: exit codes and one-line
//! errors for bad faults, infeasible specs and bad initial layouts; a WorkBenchMark initial
//! layout honoured in the recorded truth; a run without rendering (and so without instance
//! images); a run that fails early listing only the faults it injected; a campaign's files
//! and manifest, one row per spec whatever its run does, from any working directory.

mod common;
use common::{run, stderr};

use std::path::Path;
use std::process::{Command, Output};

use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
use duplo_batch::msg::typed::TfMessage;
use duplo_batch::msg::{BrickStateArray, TypedMessage, WireFormat};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

const SMALL: [&str; 9] = [
    "--width",
    "64",
    "--height",
    "48",
    "--rate",
    "2",
    "--no-specular",
    "--no-depth-noise",
    "--quiet",
];

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The rows of a campaign manifest, header first, as fields.
fn manifest(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("campaign.csv")).unwrap();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    reader
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect()
}

const MANIFEST_HEADER: [&str; 11] = [
    "file",
    "tier",
    "spec",
    "robot",
    "profile",
    "seed",
    "status",
    "reason",
    "duration_s",
    "steps",
    "faults",
];

/// A structures folder with `tier1..4/a.yaml`, the given spec in each tier (by repository path).
fn structures_with(root: &Path, specs: [&str; 4]) {
    for (k, spec) in specs.iter().enumerate() {
        let d = root.join(format!("tier{}", k + 1));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR")).join(spec),
            d.join("a.yaml"),
        )
        .unwrap();
    }
}

fn synth(extra: &[&str], out: &Path) -> Output {
    let mut args = vec!["synth"];
    args.extend(SMALL);
    args.extend(extra);
    let out = out.display().to_string();
    args.extend(["-o", &out]);
    run(&args)
}

#[test]
fn bad_faults_are_bad_input_naming_the_fault() {
    let dir = tempfile::tempdir().unwrap();
    for (fault, needle) in [
        ("wobble@1", "unknown mode"),
        ("missed_grasp@99", "beyond the executed plan's 8 steps"),
        ("incomplete_insertion@1:0.05", "outside [0.002, 0.008] m"),
    ] {
        let o = synth(&["--fault", fault], &dir.path().join("x.mcap"));
        assert_eq!(o.status.code(), Some(2), "{fault}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(fault) && err.contains(needle), "{err}");
        assert!(!dir.path().join("x.mcap").exists());
    }
}

#[test]
fn an_infeasible_spec_exits_3_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let o = synth(&["--max-unit", "1"], &dir.path().join("x.mcap"));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no feasible assembly order"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("x.mcap").exists());
}

#[test]
fn a_workbenchmark_initial_layout_is_where_the_bricks_start() {
    let dir = tempfile::tempdir().unwrap();
    let truth = "../shared/external/workbenchmark/ground_truth/tier2/task_001.yaml";
    let out = dir.path().join("wb.mcap");
    let o = synth(&["--spec", truth, "--initial", truth], &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rec = ingest::open(&out, &OpenOptions { strict: true }).unwrap();
    let first = |topic: &str| {
        let filter = ReadFilter {
            topics: vec![topic.into()],
            ..ReadFilter::default()
        };
        rec.messages(&filter).next().unwrap().unwrap().data
    };
    let tf = TfMessage::decode(&first("/tf_static"), WireFormat::Cdr).unwrap();
    let plate = tf
        .transforms
        .iter()
        .find(|t| t.child_frame_id == "assembly_plate")
        .unwrap();
    let [qx, qy, qz, qw] = plate.rotation;
    let base_from_plate = Isometry3::from_parts(
        Translation3::from(plate.translation),
        UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)),
    );
    let bricks = BrickStateArray::decode(&first("/gt/bricks"), WireFormat::Cdr).unwrap();
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(truth)).unwrap();
    let initial = &text[text.find("initial_blocks:").unwrap()..];
    for b in &bricks.bricks {
        assert_eq!(b.attached_to, "pick");
        // The block's `pos` (footprint centre, bottom z) in the plate frame, body centre 9.6 mm up.
        let at = initial.find(&format!("name: {}", b.name)).unwrap();
        let nums: Vec<f64> = initial[at..]
            .lines()
            .skip_while(|l| !l.contains("pos:"))
            .skip(1)
            .take(3)
            .map(|l| l.trim().trim_start_matches("- ").parse().unwrap())
            .collect();
        let want = base_from_plate * Point3::new(nums[0], nums[1], nums[2] + 0.0096);
        let got = Point3::from(b.pose.position);
        assert!((got - want).norm() < 1e-9, "{}: {got} vs {want}", b.name);
    }
    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, "initial_blocks: []\n").unwrap();
    let o = synth(
        &["--spec", truth, "--initial", &bad.display().to_string()],
        &out,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.yaml") && stderr(&o).contains("has no initial pose"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_campaign_writes_one_run_per_spec_and_its_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let structures = dir.path().join("structures");
    structures_with(
        &structures,
        [
            "datasets/structures/tier1/task_001.yaml",
            "datasets/structures/tier2/task_001.yaml",
            "datasets/structures/tier3/task_002.yaml",
            "datasets/structures/tier4/task_001.yaml",
        ],
    );
    let out = dir.path().join("campaign");
    let mut args = vec![
        "synth-campaign",
        "--profile",
        "sim-panda",
        "--per-tier",
        "1",
        "--seed",
        "5",
    ];
    let s = structures.display().to_string();
    let o = out.display().to_string();
    args.extend(["--structures", &s, "-o", &o]);
    args.extend(&SMALL[..8]);
    let res = run(&args);
    assert_eq!(res.status.code(), Some(0), "{}", stderr(&res));
    let rows = manifest(&out);
    assert_eq!(rows[0], MANIFEST_HEADER);
    assert_eq!(rows.len(), 5, "{rows:?}");
    for (k, cols) in rows[1..].iter().enumerate() {
        assert_eq!(cols[0], format!("tier{}/a.mcap", k + 1));
        assert_eq!(
            (cols[3].as_str(), cols[4].as_str(), cols[5].as_str()),
            ("panda", "sim-panda", (5 + k).to_string().as_str())
        );
        let rec = ingest::open(out.join(&cols[0]), &OpenOptions { strict: true }).unwrap();
        let meta = rec.metadata().iter().find(|m| m.name == "duplo").unwrap();
        assert_eq!(meta.entries["tier"], (k + 1).to_string());
        assert_eq!(meta.entries["status"], cols[6]);
        assert_eq!(meta.entries["reason"], cols[7]);
        assert!(["done", "failed"].contains(&cols[6].as_str()), "{cols:?}");
    }
}

#[test]
fn an_infeasible_spec_is_a_campaign_row_and_the_other_runs_go_on() {
    let dir = tempfile::tempdir().unwrap();
    let structures = dir.path().join("structures");
    structures_with(
        &structures,
        [
            "datasets/structures/tier1/task_001.yaml",
            "../shared/external/workbenchmark/benchmark_tasks/tier4/task_008.yaml",
            "datasets/structures/tier3/task_001.yaml",
            "datasets/structures/tier4/task_001.yaml",
        ],
    );
    std::fs::write(structures.join("tier4/b.yaml"), "blocks: [oops\n").unwrap();
    let out = dir.path().join("campaign");
    let (s, o) = (structures.display().to_string(), out.display().to_string());
    let res = run(&[
        "synth-campaign",
        "--profile",
        "real-ur5",
        "--per-tier",
        "2",
        "--no-render",
        "--quiet",
        "--time-limit",
        "150",
        "--structures",
        &s,
        "-o",
        &o,
    ]);
    // An unreadable spec is bad input: exit 2, after every run has its row.
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    assert_eq!(
        stderr(&res),
        format!(
            "error: 1 of 5 runs could not be made (status error in {})\n",
            out.join("campaign.csv").display()
        )
    );
    let rows = manifest(&out);
    assert_eq!(rows[0], MANIFEST_HEADER);
    // The profile draws faults: a recorded run is done or failed.
    let kind = |status: &str| match status {
        "done" | "failed" => "recorded".to_string(),
        other => other.to_string(),
    };
    let status: Vec<(String, String)> = rows[1..]
        .iter()
        .map(|r| (r[2].clone(), kind(&r[6])))
        .collect();
    let want = [
        ("a", "recorded"),
        ("a", "infeasible"),
        ("a", "recorded"),
        ("a", "recorded"),
        ("b", "error"),
    ]
    .map(|(a, b)| (a.to_string(), b.to_string()));
    assert_eq!(status, want);
    let infeasible = &rows[2];
    assert_eq!(infeasible[0], "", "no recording for an infeasible spec");
    assert_eq!(
        infeasible[7],
        "brick \"4x2_brick_10\": press point (-0.048, 0.212) is outside the hull of the \
         footprints that carry it"
    );
    assert!(!out.join("tier2/a.mcap").exists());
    let error = &rows[5];
    assert_eq!(error[0], "");
    assert!(
        error[7].starts_with(&format!("{}: ", structures.join("tier4/b.yaml").display())),
        "{error:?}"
    );
    for row in [&rows[1], &rows[3], &rows[4]] {
        assert!(out.join(&row[0]).exists(), "{row:?}");
        assert_eq!(row[7].is_empty(), row[6] == "done", "{row:?}");
    }
}

#[test]
fn a_campaign_of_the_shipped_structures_runs_from_any_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("campaign");
    let o = out.display().to_string();
    let res = run_in(
        dir.path(),
        &[
            "synth-campaign",
            "--profile",
            "sim-panda",
            "--per-tier",
            "1",
            "--no-render",
            "--quiet",
            "-o",
            &o,
        ],
    );
    assert_eq!(res.status.code(), Some(0), "{}", stderr(&res));
    let rows = manifest(&out);
    assert_eq!(rows.len(), 5);
    for (k, row) in rows[1..].iter().enumerate() {
        assert_eq!(row[0], format!("tier{}/task_001.mcap", k + 1));
        assert_eq!(row[2], "task_001");
        assert!(out.join(&row[0]).exists());
    }
}

#[test]
fn a_campaign_runs_only_the_tiers_asked_for_and_refuses_a_tier_beyond_4() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("campaign");
    let o = out.display().to_string();
    let args = |tiers: &'static str| {
        [
            "synth-campaign",
            "--profile",
            "sim-panda",
            "--per-tier",
            "1",
            "--tiers",
            tiers,
            "--no-render",
            "--quiet",
            "-o",
        ]
    };
    let mut good = args("4,2").to_vec();
    good.push(&o);
    let res = run(&good);
    assert_eq!(res.status.code(), Some(0), "{}", stderr(&res));
    let files: Vec<String> = manifest(&out)[1..].iter().map(|r| r[0].clone()).collect();
    assert_eq!(files, ["tier2/task_001.mcap", "tier4/task_001.mcap"]);
    assert!(!out.join("tier1").exists() && !out.join("tier3").exists());
    let bad_out = dir.path().join("bad").display().to_string();
    let mut bad = args("1-5").to_vec();
    bad.push(&bad_out);
    let res = run(&bad);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res)
            .contains("invalid value '1-5' for '--tiers <LIST>': \"5\" is not a tier (1 to 4)"),
        "{}",
        stderr(&res)
    );
    assert!(!dir.path().join("bad").exists());
}

#[test]
fn a_missing_structures_folder_is_exit_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope");
    let out = dir.path().join("campaign");
    let (m, o) = (missing.display().to_string(), out.display().to_string());
    let res = run(&[
        "synth-campaign",
        "--profile",
        "sim-panda",
        "--structures",
        &m,
        "-o",
        &o,
    ]);
    assert_eq!(res.status.code(), Some(2));
    assert_eq!(stderr(&res), format!("error: {m}: no such folder\n"));
    assert!(!out.exists());
    // A tier folder missing from an existing one is named too.
    std::fs::create_dir_all(missing.join("tier1")).unwrap();
    let res = run(&[
        "synth-campaign",
        "--profile",
        "sim-panda",
        "--structures",
        &m,
        "-o",
        &o,
    ]);
    assert_eq!(res.status.code(), Some(2));
    assert_eq!(
        stderr(&res),
        format!(
            "error: {}: no such folder\n",
            missing.join("tier2").display()
        )
    );
}

#[test]
fn no_render_records_motion_and_truth_without_images() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plain.mcap");
    let o = synth(&["--no-render"], &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rec = ingest::open(&out, &OpenOptions { strict: true }).unwrap();
    let topics: Vec<String> = rec.channels().iter().map(|c| c.topic.clone()).collect();
    for t in [
        "/joint_states",
        "/tf",
        "/tf_static",
        "/assembly/event",
        "/gt/bricks",
    ] {
        assert!(topics.iter().any(|x| x == t), "{t} missing: {topics:?}");
    }
    assert!(
        !topics
            .iter()
            .any(|t| t.starts_with("/camera") || t == "/gt/instances"),
        "{topics:?}"
    );
    let meta = rec.metadata().iter().find(|m| m.name == "duplo").unwrap();
    assert_eq!(meta.entries["camera"], "none");
    assert!(
        String::from_utf8_lossy(&o.stdout).contains(" 0 frames, "),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn a_run_that_fails_early_lists_only_the_faults_it_injected() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("early.mcap");
    // Five misses at step 1 fail the run there: the topple planned at step 6 never happens.
    let o = synth(
        &[
            "--no-render",
            "--fault",
            "missed_grasp@1:5",
            "--fault",
            "press_topple@6",
        ],
        &out,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let summary = stdout.lines().next().unwrap();
    assert!(summary.starts_with("failed: step 1: "), "{summary}");
    assert!(
        summary.contains(" faults [missed_grasp@1:5], "),
        "{summary}"
    );
    let rec = ingest::open(&out, &OpenOptions { strict: true }).unwrap();
    let meta = rec.metadata().iter().find(|m| m.name == "duplo").unwrap();
    assert_eq!(meta.entries["faults"], "missed_grasp@1:5");
    assert_eq!(meta.entries["status"], "failed");
    assert_eq!(
        meta.entries["reason"],
        "step 1: closed on nothing: width 0.0 mm after 4 attempts"
    );
}
