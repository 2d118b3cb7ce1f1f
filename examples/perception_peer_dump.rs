//! Dumps what the detector's ICP was given and gave, on frames of a synth recording, for the
//! Open3D side-by-side (`benches/perception_open3d.sh`, issue 9 "Side by side with a peer").
//!
//! For each detection that matches a true brick (as `perception::evaluate` matches: the nearest
//! unmatched true brick of its colour and type, at least 5 % visible, within 20 mm), one case:
//! the region's points ICP registered (camera frame), the pose it started from, our result
//! ([`register`], before the yaw fold), our ICP time (the median of 7 sequential runs on this
//! thread, after perception is done, so nothing else runs beside it) and the true pose; plus
//! each type's model points and normals and its yaw symmetry. Poses are 4x4 row-major
//! camera-from-model matrices.
//!
//! `cargo run --release --example perception_peer_dump -- LOG [--pipeline NAME] [--frames N] -o OUT.json`

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::model::names::topics;
use duplo_batch::msg::duplo::BrickStateArray;
use duplo_batch::perception::DepthRange;
use duplo_batch::perception::detection::{symmetric_angle, yaw_symmetry_order};
use duplo_batch::perception::evaluate::{
    Evaluator, MATCH_MIN_VISIBLE, MATCH_RADIUS_M, TrueBrick, median,
};
use duplo_batch::perception::frame::{
    Detector, FrameDetections, FrameError, FrameInput, GeometricDetector, IcpCase, register,
};
use duplo_batch::perception::run::{Context, PerceiveOptions, perceive};
use duplo_batch::perception::segment::Cloud;
use duplo_batch::pipeline::Pipeline;
use nalgebra::{Isometry3, Vector3};
use serde_json::{Value, json};

/// Sequential runs of our ICP per case; the median is reported.
const TIMING_RUNS: usize = 7;

/// The geometric detector, keeping each frame's ICP cases by frame index.
struct Traced<'a> {
    inner: &'a GeometricDetector,
    cases: Mutex<BTreeMap<u64, Vec<IcpCase>>>,
}

impl Detector for Traced<'_> {
    fn detect(&self, frame: &FrameInput<'_>) -> Result<FrameDetections, FrameError> {
        let (found, cases) = self.inner.detect_with_icp_cases(frame)?;
        if let Ok(mut all) = self.cases.lock() {
            all.insert(frame.frame_index, cases);
        }
        Ok(found)
    }
}

struct Args {
    log: PathBuf,
    pipeline: String,
    frames: usize,
    output: PathBuf,
}

fn args() -> Result<Args> {
    let mut it = std::env::args().skip(1);
    let (mut log, mut output) = (None, None);
    let (mut pipeline, mut frames) = ("ur5-realsense".to_string(), 30usize);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--pipeline" => pipeline = it.next().context("--pipeline needs a name")?,
            "--frames" => {
                frames = it
                    .next()
                    .context("--frames needs a count")?
                    .parse()
                    .context("--frames: not a count")?
            }
            "-o" => output = Some(PathBuf::from(it.next().context("-o needs a file")?)),
            _ if log.is_none() => log = Some(PathBuf::from(a)),
            _ => bail!("unexpected argument {a:?}"),
        }
    }
    Ok(Args {
        log: log.context(
            "usage: perception_peer_dump LOG [--pipeline NAME] [--frames N] -o OUT.json",
        )?,
        pipeline,
        frames: frames.max(1),
        output: output.context("-o OUT.json is required")?,
    })
}

fn matrix(pose: &Isometry3<f64>) -> Value {
    let m = pose.to_homogeneous();
    json!(
        (0..4)
            .map(|r| (0..4).map(|c| m[(r, c)]).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    )
}

fn points(v: &[Vector3<f64>]) -> Value {
    json!(v.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>())
}

/// The true brick each detection matches, as `perception::evaluate` matches them.
fn match_truth<'t>(
    detections: &[duplo_batch::perception::detection::Detection],
    truth: &'t [TrueBrick],
) -> Vec<Option<&'t TrueBrick>> {
    let mut taken = vec![false; truth.len()];
    detections
        .iter()
        .map(|d| {
            let best = truth
                .iter()
                .enumerate()
                .filter(|(k, t)| {
                    !taken[*k]
                        && t.visible_fraction >= MATCH_MIN_VISIBLE
                        && t.color == d.color
                        && t.brick_type == d.brick_type
                })
                .map(|(k, t)| {
                    let dist = (d.camera_pose.translation.vector
                        - t.camera_pose.translation.vector)
                        .norm();
                    (k, dist)
                })
                .filter(|(_, dist)| *dist <= MATCH_RADIUS_M)
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            taken[best.0] = true;
            Some(&truth[best.0])
        })
        .collect()
}

/// Median seconds of [`register`] on `case` over [`TIMING_RUNS`] runs, and whether each run
/// gave the pose the detector got.
fn time_ours(det: &GeometricDetector, case: &IcpCase) -> (f64, bool) {
    let model = &det.models()[case.model];
    let mut times = Vec::with_capacity(TIMING_RUNS);
    let mut same = true;
    for _ in 0..TIMING_RUNS {
        let t0 = Instant::now();
        let (pose, _) = register(model, std::hint::black_box(&case.scene), case.start);
        times.push(t0.elapsed().as_secs_f64());
        same &= pose == case.pose;
    }
    (median(times), same)
}

fn main() -> Result<()> {
    let args = args()?;
    let rec = ingest::open(&args.log, &OpenOptions::default())?;
    let pipeline = Pipeline::embedded(&args.pipeline)?;
    let catalog = Catalog::embedded();
    let det = GeometricDetector::new(catalog, &pipeline.perception);
    let truth: Vec<BrickStateArray> =
        duplo_batch::sync::typed_series::<BrickStateArray>(&rec, topics::GT_BRICKS)?
            .into_iter()
            .map(|(_, m)| m)
            .collect();
    if truth.is_empty() {
        bail!(
            "{}: no {} (not a synth recording)",
            args.log.display(),
            topics::GT_BRICKS
        );
    }
    let ctx = Context::new(&rec, &pipeline)?;
    let plate_top = ctx
        .plates()
        .iter()
        .find(|(n, _)| *n == pipeline.frames.assembly_plate)
        .map_or(0.0, |(_, p)| p.translation.vector.z);
    let mut evaluator = Evaluator::new(catalog, truth, plate_top);
    let range = DepthRange {
        min_m: pipeline.perception.depth_min_m,
        max_m: pipeline.perception.depth_max_m,
    };
    let every = (ctx.rgbd.pairs().len() / args.frames).max(1) as u64;
    let options = PerceiveOptions {
        every,
        ..PerceiveOptions::default()
    };
    let traced = Traced {
        inner: &det,
        cases: Mutex::new(BTreeMap::new()),
    };
    let mut kept: Vec<(u64, IcpCase, Isometry3<f64>, String, String)> = Vec::new();
    let mut frames = 0usize;
    let (mut detections, mut unmatched) = (0usize, 0usize);
    perceive::<anyhow::Error>(
        &ctx,
        &traced,
        &options,
        &duplo_batch::progress::NoProgress,
        |frame, pixels| {
            if frames >= args.frames {
                return Ok(());
            }
            frames += 1;
            let cases = traced
                .cases
                .lock()
                .ok()
                .and_then(|mut all| all.remove(&frame.frame_index))
                .unwrap_or_default();
            let Some(cloud) = Cloud::from_depth(&pixels.depth, &frame.camera, range) else {
                return Ok(());
            };
            let Some(truth) = evaluator.truth_at(&frame, &cloud) else {
                return Ok(());
            };
            detections += frame.detections.len();
            let matched = match_truth(&frame.detections, &truth);
            for ((d, case), t) in frame.detections.iter().zip(cases).zip(matched) {
                match t {
                    Some(t) => kept.push((
                        frame.frame_index,
                        case,
                        t.camera_pose,
                        d.color.clone(),
                        d.brick_type.clone(),
                    )),
                    None => unmatched += 1,
                }
            }
            Ok(())
        },
    )?;
    let mut out_cases = Vec::with_capacity(kept.len());
    let mut all_same = true;
    for (frame_index, case, truth, color, brick_type) in &kept {
        let (ours_s, same) = time_ours(&det, case);
        all_same &= same;
        let order = yaw_symmetry_order(det.models()[case.model].studs);
        let err_t = (case.pose.translation.vector - truth.translation.vector).norm();
        let err_r = symmetric_angle(&case.pose.rotation, &truth.rotation, order).to_degrees();
        out_cases.push(json!({
            "frame": frame_index,
            "color": color,
            "type": brick_type,
            "model": case.model,
            "scene": points(&case.scene),
            "start": matrix(&case.start),
            "ours": matrix(&case.pose),
            "ours_icp_s": ours_s,
            "ours_error_m": err_t,
            "ours_error_deg": err_r,
            "truth": matrix(truth),
        }));
    }
    if !all_same {
        bail!("register() did not repeat the detector's pose on some case");
    }
    let models: Vec<Value> = det
        .models()
        .iter()
        .map(|m| {
            json!({
                "type": m.type_name,
                "symmetry": yaw_symmetry_order(m.studs),
                "points": points(&m.points),
                "normals": points(&m.normals),
            })
        })
        .collect();
    let doc = json!({
        "recording": args.log.display().to_string(),
        "pipeline": args.pipeline,
        "frames": frames,
        "detections": detections,
        "unmatched": unmatched,
        "icp": {"stages": [
            {"max_correspondence_m": 0.008, "max_iterations": 10},
            {"max_correspondence_m": 0.004, "max_iterations": 20}
        ]},
        "models": models,
        "cases": out_cases,
    });
    let text = serde_json::to_string(&doc)?;
    std::fs::write(&args.output, text)
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    println!(
        "{} frames, {} detections, {} cases matched to truth ({} unmatched) -> {}",
        frames,
        detections,
        kept.len(),
        unmatched,
        args.output.display()
    );
    Ok(())
}
