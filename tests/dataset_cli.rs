//! `duplo-batch dataset` as a command: every bad input's exact message, the other inputs
//! written; options that do not go together refused before anything is written; shards that
//! together write the whole dataset.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dataset(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
        .arg("dataset")
        .args(args)
        .arg("--quiet")
        .output()
        .unwrap()
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/fixtures")
        .join(format!("{name}.mcap"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn bad_inputs_are_named_and_the_good_one_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let garbage = tmp.path().join("garbage.mcap");
    std::fs::write(&garbage, b"garbage").unwrap();
    let missing = tmp.path().join("nope.mcap");
    let glob = format!("{}/*.bag", tmp.path().display());
    let bag = common::external("rosbag2-test-bags/rosbag2_tests/resources/sqlite3/cdr_test");
    let good = fixture("tier1-ur5-clean");
    let out = tmp.path().join("out");
    let o = dataset(&[
        good.to_str().unwrap(),
        garbage.to_str().unwrap(),
        bag.to_str().unwrap(),
        missing.to_str().unwrap(),
        &glob,
        "--format",
        "coco",
        "--every",
        "40",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    let (g, b, m) = (garbage.display(), bag.display(), missing.display());
    assert_eq!(
        stdout.lines().skip(1).collect::<Vec<_>>(),
        [
            format!(
                "failed: {g}: not a recording (no MCAP magic, ROS 1 bag header, sqlite header or rosbag2 metadata)"
            ),
            format!(
                "failed: {b}: no ground truth on /gt/bricks (a recording from a real robot): use --labels perception"
            ),
            format!("failed: {m}: no such file or folder"),
            format!("failed: {glob}: the glob matches no recording"),
        ],
        "{stdout}"
    );
    assert!(
        stdout.starts_with("dataset coco (truth labels): 1 recordings, 4 frames, "),
        "{stdout}"
    );
    // The real bag asked for perception labels: it has no camera.
    let o = dataset(&[
        bag.to_str().unwrap(),
        "--format",
        "coco",
        "--labels",
        "perception",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        text(&o.stdout).lines().nth(1).unwrap_or_default(),
        format!(
            "failed: {b}: no RGB-D frames on /camera/color/image_raw and /camera/aligned_depth_to_color/image_raw"
        )
    );
}

#[test]
fn options_that_do_not_go_together_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let good = fixture("tier1-ur5-clean");
    let out = tmp.path().join("out");
    let run = |extra: &[&str]| {
        let mut args = vec![good.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = dataset(&args);
        (o.status.code(), text(&o.stderr))
    };
    let (code, err) = run(&["--format", "bop", "--start", "10", "--end", "5"]);
    assert_eq!(code, Some(2));
    assert_eq!(
        err.trim(),
        "error: --start 10 is after --end 5: no frame is taken"
    );
    let (code, err) = run(&["--format", "bop", "--video"]);
    assert_eq!(code, Some(2));
    assert_eq!(
        err.trim(),
        "error: --video and --depth are LeRobot options; --format bop always writes depth (BOP) or none (COCO)"
    );
    let (code, err) = run(&["--format", "coco", "--fps", "10"]);
    assert_eq!(code, Some(2));
    assert_eq!(
        err.trim(),
        "error: --fps is a LeRobot option (BOP and COCO take the recorded frames; use --every)"
    );
    let (code, err) = run(&["--format", "lerobot", "--fps", "0"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("0 is outside 0.1 to 1000"), "{err}");
    let (code, err) = run(&["--format", "bop", "--shard", "3/2"]);
    assert_eq!(code, Some(2));
    assert_eq!(
        err.trim(),
        "error: --shard \"3/2\": I must be between 1 and N"
    );
    assert!(!out.exists(), "nothing is written for refused options");
}

/// Every file under `dir` with its BLAKE3.
fn files(dir: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.insert(
                    rel,
                    blake3::hash(&std::fs::read(&p).unwrap())
                        .to_hex()
                        .to_string(),
                );
            }
        }
    }
    out
}

/// BOP shards into one folder write exactly the files of the whole dataset, byte for byte. The
/// shard count is the smallest that splits the fixtures between at least two shards (the share
/// is by run id, so which count does depends on the fixtures' content).
#[test]
fn bop_shards_together_write_the_whole_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let inputs: Vec<PathBuf> = [
        "tier1-ur5-clean",
        "tier2-panda-missed-grasp",
        "tier3-ur5-tilt-insertion",
        "tier3-panda-offcenter-offset",
    ]
    .iter()
    .map(|n| fixture(n))
    .collect();
    let write = |out: &Path, shard: Option<String>| {
        let mut args: Vec<&str> = inputs.iter().map(|p| p.to_str().unwrap()).collect();
        args.extend([
            "--format",
            "bop",
            "--every",
            "50",
            "-o",
            out.to_str().unwrap(),
        ]);
        if let Some(s) = &shard {
            args.extend(["--shard", s]);
        }
        let o = dataset(&args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let stdout = text(&o.stdout);
        stdout
            .split(": ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|n| n.parse::<usize>().ok())
            .unwrap()
    };
    let whole = tmp.path().join("whole");
    assert_eq!(write(&whole, None), 4);
    for n in 2..=6 {
        let shared = tmp.path().join(format!("shards-{n}"));
        let taken: Vec<usize> = (1..=n)
            .map(|i| write(&shared, Some(format!("{i}/{n}"))))
            .collect();
        assert_eq!(taken.iter().sum::<usize>(), 4, "{n} shards: {taken:?}");
        if taken.iter().filter(|&&t| t > 0).count() < 2 {
            continue;
        }
        assert_eq!(files(&whole), files(&shared), "{n} shards: {taken:?}");
        return;
    }
    panic!("no shard count from 2 to 6 splits the four fixtures");
}
