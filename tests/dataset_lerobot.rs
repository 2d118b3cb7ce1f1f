//! `--format lerobot`: the LeRobot v3.0 writer, through its API on hand-built frames over the
//! fixtures' real joint states, and through the command on the fixtures; every dataset is
//! checked by the pyarrow / pandas / `datasets` / PyAV peer (tests/peers/lerobot_check.py).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use duplo_batch::dataset::lerobot::LeRobotWriter;
use duplo_batch::dataset::{
    DatasetWriter, LabelSource, LabeledFrame, RecordingInfo, WriterOptions,
};
use duplo_batch::ingest::{OpenOptions, open};
use duplo_batch::model::camera::PinholeCamera;
use duplo_batch::model::catalog::Catalog;
use image::RgbImage;
use nalgebra::Isometry3;
use serde_json::Value;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/fixtures")
        .join(name)
}

fn info(index: usize, path: &Path, robot: &str, task: &str) -> RecordingInfo {
    RecordingInfo {
        index,
        path: path.to_path_buf(),
        run_id: format!("run-{index}"),
        robot: Some(robot.to_string()),
        tier: None,
        task: task.to_string(),
        labels: LabelSource::Truth,
    }
}

/// A 16x12 frame `i` of recording `recording`, `dt_ns` after the previous, with depth.
fn frame(recording: usize, i: u64, t0_ns: i64, dt_ns: i64) -> LabeledFrame {
    let (w, h) = (16u32, 12u32);
    let color = RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 15) as u8, (y * 20) as u8, (i * 7 % 256) as u8])
    });
    let depth = duplo_batch::msg::image::Gray16Image::from_fn(w, h, |x, y| {
        image::Luma([if x == 0 {
            0
        } else {
            500 + (x + y) as u16 * 10 + i as u16
        }])
    });
    LabeledFrame {
        recording,
        frame_index: i,
        stamp_ns: t0_ns + i as i64 * dt_ns,
        camera: PinholeCamera {
            width: w,
            height: h,
            fx: 20.0,
            fy: 20.0,
            cx: 8.0,
            cy: 6.0,
        },
        base_from_camera: Isometry3::identity(),
        color,
        depth_mm: depth,
        instances: Vec::new(),
    }
}

fn check_with_peer(root: &Path, args: &[&str]) -> Value {
    let py = common::python("datasets, pyarrow, pandas, numpy, PIL, av");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/peers/lerobot_check.py");
    let out = Command::new(py)
        .arg(script)
        .arg(root)
        .args(args)
        .output()
        .expect("runs the peer");
    assert!(
        out.status.success(),
        "lerobot_check failed: {}{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    serde_json::from_slice(&out.stdout).expect("the peer prints JSON")
}

/// Writes episodes of hand-built frames (5 Hz, `frames` each) over the given fixtures.
fn write_api(
    out: &Path,
    recordings: &[(&str, &str)],
    frames: u64,
    options: &WriterOptions,
) -> duplo_batch::dataset::WriteSummary {
    let mut writer =
        Box::new(LeRobotWriter::create(out, Catalog::embedded(), options).expect("creates"));
    for (i, (name, robot)) in recordings.iter().enumerate() {
        let path = fixture(name);
        let rec = open(&path, &OpenOptions::default()).expect("opens the fixture");
        let t0 = rec.start_ns().expect("start") + 500_000_000;
        let info = info(i, &path, robot, &format!("stack the tower of {name}"));
        writer.begin(&info, &rec).expect("begin");
        let all: Vec<LabeledFrame> = (0..frames).map(|k| frame(i, k, t0, 200_000_000)).collect();
        for batch in all.chunks(3) {
            writer.frames(&info, batch.to_vec()).expect("frames");
        }
        writer.end(&info).expect("end");
    }
    let summary = writer.finish().expect("finishes");
    assert_eq!(summary.frames, frames * recordings.len() as u64);
    summary
}

#[test]
fn api_dataset_of_two_ur5_episodes_passes_the_v3_layout_check() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ds");
    let options = WriterOptions {
        depth: true,
        ..WriterOptions::default()
    };
    let summary = write_api(
        &out,
        &[
            ("tier1-ur5-clean.mcap", "ur5"),
            ("tier3-ur5-tilt-insertion.mcap", "ur5"),
        ],
        12,
        &options,
    );
    assert_eq!(summary.output, out);
    let summary = check_with_peer(&out, &["--expect-episodes", "2", "--expect-depth"]);
    assert_eq!(summary["frames"], 24);
    // 5 Hz frames without --fps: the frames' rate.
    assert_eq!(summary["fps"], 5);
    let info: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta/info.json")).expect("info"))
            .expect("json");
    assert_eq!(info["robot_type"], "ur5");
    assert_eq!(info["features"]["observation.state"]["shape"][0], 7);
    assert_eq!(
        info["features"]["observation.state"]["names"][6],
        "gripper_width"
    );
    assert_eq!(info["features"]["action"]["names"][6], "gripper_command");
    assert_eq!(
        info["features"]["observation.images.depth"]["info"]["depth_unit"],
        "mm"
    );
    assert_eq!(info["total_tasks"], 2);
    assert!(!out.join(".staging").exists(), "the staging folder is gone");
}

#[test]
fn api_with_a_higher_fps_repeats_frames_on_the_time_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ds");
    let options = WriterOptions {
        fps: Some(10.0),
        ..WriterOptions::default()
    };
    let mut writer =
        Box::new(LeRobotWriter::create(&out, Catalog::embedded(), &options).expect("creates"));
    let path = fixture("tier1-ur5-clean.mcap");
    let rec = open(&path, &OpenOptions::default()).expect("opens");
    let t0 = rec.start_ns().expect("start") + 500_000_000;
    let info = info(0, &path, "ur5", "t");
    writer.begin(&info, &rec).expect("begin");
    writer
        .frames(
            &info,
            (0..5).map(|k| frame(0, k, t0, 200_000_000)).collect(),
        )
        .expect("frames");
    writer.end(&info).expect("end");
    let summary = writer.finish().expect("finishes");
    // 0.8 s at 10 fps: ticks 0..=8.
    assert_eq!(summary.frames, 9);
    let peer = check_with_peer(&out, &["--expect-episodes", "1"]);
    assert_eq!(peer["fps"], 10);
}

#[test]
fn a_panda_recording_among_ur5_recordings_is_refused_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ds");
    let mut writer = Box::new(
        LeRobotWriter::create(&out, Catalog::embedded(), &WriterOptions::default())
            .expect("creates"),
    );
    let ur5 = fixture("tier1-ur5-clean.mcap");
    let rec = open(&ur5, &OpenOptions::default()).expect("opens");
    let first = info(0, &ur5, "ur5", "t");
    writer.begin(&first, &rec).expect("begin");
    let t0 = rec.start_ns().expect("start") + 500_000_000;
    writer
        .frames(
            &first,
            (0..3).map(|k| frame(0, k, t0, 200_000_000)).collect(),
        )
        .expect("frames");
    writer.end(&first).expect("end");
    let panda = fixture("tier2-panda-missed-grasp.mcap");
    let rec = open(&panda, &OpenOptions::default()).expect("opens");
    let err = writer
        .begin(&info(1, &panda, "panda", "t"), &rec)
        .expect_err("a second arm");
    let msg = err.to_string();
    assert!(
        msg.contains("tier2-panda-missed-grasp.mcap")
            && msg.contains("panda")
            && msg.contains("7 joints"),
        "{msg}"
    );
    assert!(!msg.contains('\n'), "one line: {msg}");
    drop(writer);
    assert!(
        !out.join(".staging").exists(),
        "an unfinished dataset leaves nothing"
    );
    assert!(!out.join("meta").exists());
}

#[test]
fn a_fractional_fps_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let options = WriterOptions {
        fps: Some(7.5),
        ..WriterOptions::default()
    };
    let Err(err) = LeRobotWriter::create(dir.path(), Catalog::embedded(), &options) else {
        panic!("7.5 fps is accepted");
    };
    assert!(err.to_string().contains("--fps 7.5"), "{err}");
}

#[test]
fn a_root_holding_a_dataset_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir_all(dir.path().join("meta")).expect("mkdir");
    let Err(err) =
        LeRobotWriter::create(dir.path(), Catalog::embedded(), &WriterOptions::default())
    else {
        panic!("an existing dataset is overwritten");
    };
    assert!(err.to_string().contains("already holds a dataset"), "{err}");
}

#[test]
fn shards_write_datasets_of_their_own() {
    let dir = tempfile::tempdir().expect("tempdir");
    let options = WriterOptions {
        shard: duplo_batch::batch::Shard { index: 2, count: 3 },
        ..WriterOptions::default()
    };
    let summary = write_api(dir.path(), &[("tier1-ur5-clean.mcap", "ur5")], 4, &options);
    let root = dir.path().join("shard-2-of-3");
    assert_eq!(summary.output, root);
    assert!(root.join("meta/info.json").is_file());
    check_with_peer(&root, &["--expect-episodes", "1"]);
}

// ---- The command (`duplo-batch dataset … --format lerobot`). ----

fn run(args: &[&str], path_env: Option<&str>) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_duplo-batch"));
    cmd.args(args);
    if let Some(p) = path_env {
        cmd.env("PATH", p);
    }
    cmd.output().expect("runs duplo-batch")
}

fn fixture_arg(name: &str) -> String {
    fixture(name).display().to_string()
}

#[test]
fn command_writes_two_ur5_recordings_that_pass_the_check() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ds");
    let o = run(
        &[
            "dataset",
            &fixture_arg("tier1-ur5-clean.mcap"),
            &fixture_arg("tier3-ur5-tilt-insertion.mcap"),
            "--format",
            "lerobot",
            "-o",
            &out.display().to_string(),
            "--every",
            "5",
            "--depth",
            "--quiet",
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = check_with_peer(&out, &["--expect-episodes", "2", "--expect-depth"]);
    // 5 Hz frames, every fifth: 1 fps.
    assert_eq!(summary["fps"], 1);
    let tasks: Vec<String> = {
        let info: Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("meta/info.json")).expect("info"),
        )
        .expect("json");
        assert_eq!(info["robot_type"], "ur5");
        vec![info["total_tasks"].to_string()]
    };
    assert_eq!(tasks, ["2"], "one task per fixture's target");
}

#[test]
fn command_refuses_a_panda_among_ur5_recordings_naming_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ds");
    let o = run(
        &[
            "dataset",
            &fixture_arg("tier1-ur5-clean.mcap"),
            &fixture_arg("tier2-panda-missed-grasp.mcap"),
            "--format",
            "lerobot",
            "-o",
            &out.display().to_string(),
            "--every",
            "10",
            "--quiet",
        ],
        None,
    );
    assert!(!o.status.success(), "a refused recording is not a failure");
    let err = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        err.contains("tier2-panda-missed-grasp.mcap") && err.contains("one shape per feature"),
        "{err}"
    );
    // The first recording fixes the arm: the dataset holds the UR5 episode only.
    let summary = check_with_peer(&out, &["--expect-episodes", "1"]);
    assert_eq!(summary["episodes"], 1);
}

#[test]
fn command_video_encodes_mp4s_that_decode_to_every_frame() {
    // Needs ffmpeg on PATH (scripts/test installs it); a missing one fails here, never skips.
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ds");
    let o = run(
        &[
            "dataset",
            &fixture_arg("tier1-ur5-clean.mcap"),
            &fixture_arg("tier3-ur5-tilt-insertion.mcap"),
            "--format",
            "lerobot",
            "-o",
            &out.display().to_string(),
            "--every",
            "5",
            "--video",
            "--quiet",
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        out.join("videos/observation.images.color/chunk-000/file-000.mp4")
            .is_file()
    );
    check_with_peer(&out, &["--expect-episodes", "2", "--expect-video"]);
}

#[test]
fn command_video_without_ffmpeg_says_it_needs_ffmpeg() {
    let dir = tempfile::tempdir().expect("tempdir");
    let empty = dir.path().join("bin");
    std::fs::create_dir_all(&empty).expect("mkdir");
    let o = run(
        &[
            "dataset",
            &fixture_arg("tier1-ur5-clean.mcap"),
            "--format",
            "lerobot",
            "-o",
            &dir.path().join("ds").display().to_string(),
            "--video",
            "--quiet",
        ],
        Some(&empty.display().to_string()),
    );
    assert!(!o.status.success(), "--video without ffmpeg succeeds");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--video needs ffmpeg"), "{err}");
}

#[test]
fn api_video_episodes_decode_back_to_back_from_one_mp4() {
    // Needs ffmpeg on PATH (scripts/test installs it); a missing one fails here, never skips.
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ds");
    let options = WriterOptions {
        video: true,
        depth: true,
        ..WriterOptions::default()
    };
    write_api(
        &out,
        &[
            ("tier1-ur5-clean.mcap", "ur5"),
            ("tier3-ur5-tilt-insertion.mcap", "ur5"),
        ],
        10,
        &options,
    );
    assert!(
        out.join("videos/observation.images.color/chunk-000/file-000.mp4")
            .is_file()
    );
    let peer = check_with_peer(
        &out,
        &["--expect-episodes", "2", "--expect-video", "--expect-depth"],
    );
    assert_eq!(peer["frames"], 20);
}
