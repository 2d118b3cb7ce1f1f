//! `duplo-batch perceive`: one recording to `detections.parquet`, `poses.parquet` and
//! `tracks.parquet` (see [`super::tables`]), with optional debug overlays, a `--query`
//! selection and the `--frozen` pick-area answer. `main.rs` only parses and prints.
//!
//! The pipeline is the `--pipeline` file, else the shipped one of the robot the recording's
//! `duplo` metadata names (`robot=ur5` → `pipelines/ur5-realsense.yaml`, `robot=panda` →
//! `pipelines/panda-sim.yaml`), else the UR5 one; `--set KEY=VALUE` overrides any key.

use std::path::{Path, PathBuf};

use super::detection::Detection;
use super::frame::{GeometricDetector, Rejected};
use super::frozen::{FrozenOptions, FrozenScene};
use super::query::{Query, QueryError};
use super::run::{Context, PerceiveOptions, PerceiveSummary, PerceptionError, perceive};
use super::tables::{PerceptionTables, TableRows};
use super::track::{FusedPose, TrackOptions, Tracker};
use crate::ingest::Recording;
use crate::model::catalog::Catalog;
use crate::output::OutputError;
use crate::pipeline::{Pipeline, PipelineError};
use crate::progress::Progress;
use crate::robot::RobotModel;
use crate::sync::SyncError;

/// What `perceive` was asked for besides the recording.
#[derive(Debug, Clone, Default)]
pub struct PerceiveJob {
    pub output: PathBuf,
    pub frames: PerceiveOptions,
    pub query: Option<String>,
    /// Answer the query from the first observation of the pick area, picked bricks left out.
    pub frozen: bool,
    pub debug_images: Option<PathBuf>,
    /// Score every frame against the recording's `/gt/bricks` (synth recordings only).
    pub evaluate: bool,
}

/// What a `perceive` run did.
#[derive(Debug)]
pub struct PerceiveOutcome {
    pub run_id: String,
    pub pipeline: String,
    pub summary: PerceiveSummary,
    pub rows: TableRows,
    pub tracks: usize,
    /// Detections the query selected (all when there is no query).
    pub selected: u64,
    /// The `--frozen` answer: bricks of the first observation the query selects and that were
    /// not picked later (colour, type, region, track).
    pub frozen_answer: Vec<(String, String, String, Option<u64>)>,
    pub debug_images: u64,
    pub evaluation: Option<super::evaluate::EvaluationSummary>,
}

/// Why `perceive` failed.
#[derive(Debug, thiserror::Error)]
pub enum PerceiveError {
    #[error(transparent)]
    Perception(#[from] PerceptionError),
    #[error(transparent)]
    Sync(#[from] SyncError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    #[error(transparent)]
    Query(#[from] QueryError),
    #[error(transparent)]
    Evaluate(#[from] super::evaluate::EvaluateError),
    #[error("--frozen needs a --query to answer")]
    FrozenWithoutQuery,
    #[error("{}: cannot write a debug image: {error}", path.display())]
    DebugImage {
        path: PathBuf,
        error: image::ImageError,
    },
    #[error("{}: cannot create the debug image folder: {error}", path.display())]
    DebugDir {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl PerceiveError {
    /// Whether the input (recording, pipeline, query, options) is at fault.
    pub fn is_bad_input(&self) -> bool {
        match self {
            PerceiveError::Perception(_)
            | PerceiveError::Sync(_)
            | PerceiveError::Pipeline(_)
            | PerceiveError::Query(_)
            | PerceiveError::Evaluate(_)
            | PerceiveError::FrozenWithoutQuery => true,
            PerceiveError::Output(e) => e.is_bad_input(),
            _ => false,
        }
    }
}

/// The robot the recording's `duplo` metadata names, if any.
pub fn recorded_robot(rec: &Recording) -> Option<RobotModel> {
    rec.metadata()
        .iter()
        .filter(|m| m.name == "duplo")
        .find_map(|m| m.entries.get("robot"))
        .and_then(|r| match r.as_str() {
            "ur5" => Some(RobotModel::Ur5),
            "panda" => Some(RobotModel::Panda),
            _ => None,
        })
}

/// The pipeline of a run (see the module doc), with `sets` applied.
pub fn choose_pipeline(
    rec: &Recording,
    file: Option<&Path>,
    sets: &[String],
) -> Result<(Pipeline, String), PipelineError> {
    let (mut pipeline, name) = match file {
        Some(path) => (Pipeline::load(path)?, path.display().to_string()),
        None => {
            let robot = recorded_robot(rec).unwrap_or(RobotModel::Ur5);
            let p = Pipeline::for_robot(robot);
            let name = match robot {
                RobotModel::Ur5 => "pipelines/ur5-realsense.yaml (embedded)",
                RobotModel::Panda => "pipelines/panda-sim.yaml (embedded)",
            };
            (p, name.to_string())
        }
    };
    for s in sets {
        pipeline.apply_set(s)?;
    }
    Ok((pipeline, name))
}

/// Runs perception on `rec` and writes the tables (see the module doc).
pub fn run_perceive(
    rec: &Recording,
    catalog: &Catalog,
    pipeline: &Pipeline,
    pipeline_name: &str,
    job: &PerceiveJob,
    progress: &dyn Progress,
) -> Result<PerceiveOutcome, PerceiveError> {
    let query = job
        .query
        .as_deref()
        .map(|q| Query::parse(q, catalog))
        .transpose()?;
    if job.frozen && query.is_none() {
        return Err(PerceiveError::FrozenWithoutQuery);
    }
    if let Some(dir) = &job.debug_images {
        std::fs::create_dir_all(dir).map_err(|error| PerceiveError::DebugDir {
            path: dir.clone(),
            error,
        })?;
    }
    let run_id = crate::output::run_id::run_id(rec)?;
    let ctx = Context::new(rec, pipeline)?;
    let detector = GeometricDetector::new(catalog, &pipeline.perception);
    let mut tables = PerceptionTables::create(&job.output, &run_id)?;
    let mut tracker =
        Tracker::with_catalog(TrackOptions::from_settings(&pipeline.perception), catalog);
    let mut selected = 0u64;
    let mut debug_images = 0u64;
    let mut first_scene: Option<Vec<Detection>> = None;
    let mut drained: Vec<FusedPose> = Vec::new();
    let mut evaluator = if job.evaluate {
        Some(super::evaluate::Evaluator::for_recording(
            rec,
            catalog,
            pipeline,
            ctx.plates(),
        )?)
    } else {
        None
    };
    let range = super::plane::DepthRange {
        min_m: pipeline.perception.depth_min_m,
        max_m: pipeline.perception.depth_max_m,
    };
    let summary =
        perceive::<PerceiveError>(&ctx, &detector, &job.frames, progress, |frame, pixels| {
            if let Some(ev) = evaluator.as_mut()
                && let Some(cloud) =
                    super::segment::Cloud::from_depth(&pixels.depth, &frame.camera, range)
            {
                ev.frame(&frame, &cloud);
            }
            let ids = tracker.update(frame.stamp_ns, &frame.detections, frame.tcp_in_base);
            if job.frozen && first_scene.is_none() && !frame.detections.is_empty() {
                first_scene = Some(frame.detections.clone());
            }
            let rows: Vec<(Detection, Option<u64>)> = frame
                .detections
                .into_iter()
                .zip(ids)
                .filter(|(d, _)| query.as_ref().is_none_or(|q| q.matches(d)))
                .collect();
            selected += rows.len() as u64;
            let rejected: Vec<Rejected> = if query.is_some() {
                Vec::new()
            } else {
                frame.rejected
            };
            tables.frame(frame.stamp_ns, frame.frame_index, &rows, &rejected)?;
            let closed = tracker.drain_closed();
            tables.tracks(&closed)?;
            if let Some(ev) = evaluator.as_mut() {
                ev.track_windows(&closed);
            }
            if job.frozen {
                drained.extend(closed);
            }
            if let Some(dir) = &job.debug_images {
                write_debug_image(
                    dir,
                    frame.frame_index,
                    &frame.camera,
                    &pixels.color,
                    &rows,
                    &rejected,
                    catalog,
                )?;
                debug_images += 1;
            }
            Ok(())
        })?;
    let picks = tracker.picks().to_vec();
    let rest = tracker.finish();
    tables.tracks(&rest)?;
    if let Some(ev) = evaluator.as_mut() {
        ev.track_windows(&rest);
    }
    let frozen_answer = match (&query, job.frozen) {
        (Some(q), true) => {
            let options = FrozenOptions::from_settings(&pipeline.perception, catalog);
            let scene = match &first_scene {
                Some(dets) => FrozenScene::from_detections(dets, options),
                None => FrozenScene::from_fused(drained.iter().chain(&rest), options),
            };
            scene
                .answer(q, &picks)
                .into_iter()
                .map(|b| {
                    (
                        b.color.clone(),
                        b.brick_type.clone(),
                        b.region.clone(),
                        b.track_id,
                    )
                })
                .collect()
        }
        _ => Vec::new(),
    };
    let rows = tables.finish()?;
    Ok(PerceiveOutcome {
        run_id,
        pipeline: pipeline_name.to_string(),
        summary,
        tracks: rows.tracks as usize,
        rows,
        selected,
        frozen_answer,
        debug_images,
        evaluation: evaluator.map(|e| e.total.summary()),
    })
}

fn write_debug_image(
    dir: &Path,
    frame_index: u64,
    camera: &crate::model::camera::PinholeCamera,
    color: &crate::msg::image::Pixels,
    rows: &[(Detection, Option<u64>)],
    rejected: &[Rejected],
    catalog: &Catalog,
) -> Result<(), PerceiveError> {
    let Some(mut img) = super::debug::to_rgb(color) else {
        return Ok(());
    };
    super::debug::draw_rejected(&mut img, rejected);
    super::debug::draw_detections(&mut img, camera, rows, |t| {
        let b = catalog.get(t)?;
        Some([
            f64::from(b.studs[0]) * catalog.stud_pitch_m,
            f64::from(b.studs[1]) * catalog.stud_pitch_m,
            b.height_m,
        ])
    });
    let path = dir.join(format!("frame_{frame_index:06}.png"));
    let tmp = crate::output::atomic::tmp_path(&path);
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .map_err(|error| PerceiveError::DebugImage {
            path: tmp.clone(),
            error,
        })?;
    std::fs::rename(&tmp, &path).map_err(|e| PerceiveError::DebugImage {
        path: path.clone(),
        error: image::ImageError::IoError(e),
    })
}
