//! The `synth` and `synth-campaign` commands as the real binary: exit codes and one-line
//! errors for bad faults, infeasible specs and bad initial layouts; a WorkBenchMark initial
//! layout honoured in the recorded truth; a campaign's files and manifest.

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

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn synth(extra: &[&str], out: &Path) -> Output {
    let mut args = vec!["synth"];
    args.extend(SMALL);
    args.extend(extra);
    let out = out.display().to_string();
    args.extend(["-o", &out]);
    run(&args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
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
    for tier in 1..=4 {
        let d = structures.join(format!("tier{tier}"));
        std::fs::create_dir_all(&d).unwrap();
        let spec = if tier == 3 {
            "datasets/structures/tier3/task_002.yaml".to_string()
        } else {
            format!("datasets/structures/tier{tier}/task_001.yaml")
        };
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR")).join(spec),
            d.join("a.yaml"),
        )
        .unwrap();
    }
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
    let csv = std::fs::read_to_string(out.join("campaign.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "file,tier,spec,robot,profile,seed,status,duration_s,steps,faults"
    );
    assert_eq!(rows.len(), 5, "{csv}");
    for (k, row) in rows[1..].iter().enumerate() {
        let cols: Vec<&str> = row.split(',').collect();
        assert_eq!(cols[0], format!("tier{}/a.mcap", k + 1));
        assert_eq!(
            (cols[3], cols[4], cols[5]),
            ("panda", "sim-panda", (5 + k).to_string().as_str())
        );
        let rec = ingest::open(out.join(cols[0]), &OpenOptions { strict: true }).unwrap();
        let meta = rec.metadata().iter().find(|m| m.name == "duplo").unwrap();
        assert_eq!(meta.entries["tier"], (k + 1).to_string());
        assert_eq!(meta.entries["status"], cols[6]);
    }
}
