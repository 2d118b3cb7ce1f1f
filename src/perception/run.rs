//! Perception over a whole recording: RGB-D pairs from [`crate::sync`], the camera's and the
//! gripper's poses from TF at each frame's stamp, a [`Detector`] on each selected frame, in
//! parallel batches (rayon) handed on in frame order, so memory holds one batch of frames
//! whatever the recording's length.
//!
//! A frame that cannot be processed (no intrinsics, a depth image of the wrong size) is skipped
//! and counted, with the first such error kept for the summary: the other frames are not lost.

use std::path::PathBuf;

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::detection::Detection;
use super::frame::{Adapted, Detector, FrameError, FrameInput, Rejected};
use super::white_balance::WhiteBalance;
use crate::ingest::Recording;
use crate::model::camera::PinholeCamera;
use crate::pipeline::Pipeline;
use crate::progress::Progress;
use crate::sync::{RgbdFrame, RgbdIndex, RgbdPair, SyncError, TfBuffer};

/// Which frames [`perceive`] looks at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PerceiveOptions {
    /// Every `every`-th RGB-D pair (1: all).
    pub every: u64,
    /// First colour stamp taken (ns), inclusive.
    pub start_ns: Option<i64>,
    /// Last colour stamp taken (ns), inclusive.
    pub end_ns: Option<i64>,
    /// Frames decoded and detected together (a batch's pixels are held at once).
    pub batch: usize,
    /// A perturbation applied to each frame before detection (evaluation only).
    pub perturb: Option<super::perturb::Perturbation>,
}

impl Default for PerceiveOptions {
    fn default() -> Self {
        PerceiveOptions {
            every: 1,
            start_ns: None,
            end_ns: None,
            batch: 16,
            perturb: None,
        }
    }
}

impl PerceiveOptions {
    fn keeps(&self, index: usize, pair: &RgbdPair) -> bool {
        let t = pair.color.stamp_ns;
        (index as u64).is_multiple_of(self.every.max(1))
            && self.start_ns.is_none_or(|s| t >= s)
            && self.end_ns.is_none_or(|e| t <= e)
    }
}

/// One perceived frame, as handed to the caller in frame order.
#[derive(Debug, Clone)]
pub struct PerceivedFrame {
    pub frame_index: u64,
    pub stamp_ns: i64,
    pub camera: PinholeCamera,
    pub base_from_camera: Option<Isometry3<f64>>,
    pub tcp_in_base: Option<Isometry3<f64>>,
    pub detections: Vec<Detection>,
    pub rejected: Vec<Rejected>,
}

/// What [`perceive`] saw.
#[derive(Debug, Default)]
pub struct PerceiveSummary {
    /// RGB-D pairs in the recording.
    pub pairs: usize,
    /// Frames perceived.
    pub frames: u64,
    pub detections: u64,
    /// Regions set aside (not a catalog type, no top face, …).
    pub rejected: u64,
    /// Frames skipped for an error, and the first such error.
    pub skipped: u64,
    pub first_skip: Option<PerceptionError>,
    /// Frames without the camera's pose in the base frame (detections have no base pose).
    pub without_base_pose: u64,
    /// The light the detector was adapted to from the first frames, where it was.
    pub white_balance: Option<WhiteBalance>,
}

/// The detector adapts to a recording ([`Detector::adapted`]) from this many of its first
/// batch's frames, this many frames apart (the arm in different places).
pub const ADAPT_FRAMES: usize = 3;
pub const ADAPT_FRAME_STEP: usize = 5;

/// Why perception of a recording stopped, or a frame was skipped.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    #[error(transparent)]
    Sync(#[from] SyncError),
    #[error("{}: frame {frame_index} (stamp {stamp_ns} ns): {error}", path.display())]
    Frame {
        path: PathBuf,
        frame_index: u64,
        stamp_ns: i64,
        error: FrameError,
    },
    #[error("{}: the recording has no RGB-D pairs on {color} and {depth}", path.display())]
    NoFrames {
        path: PathBuf,
        color: String,
        depth: String,
    },
}

impl PerceptionError {
    /// Whether the recording (or the pipeline's topic names), not the machine, is at fault.
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

/// The static and dynamic context of a recording's frames.
pub struct Context<'a> {
    pub rec: &'a Recording,
    pub pipeline: &'a Pipeline,
    pub tf: TfBuffer,
    pub rgbd: RgbdIndex,
    plates: Vec<(String, Isometry3<f64>)>,
    anchors: Vec<(String, nalgebra::Vector3<f64>)>,
}

impl<'a> Context<'a> {
    /// Reads TF and pairs the RGB-D frames of `rec` under `pipeline`.
    pub fn new(rec: &'a Recording, pipeline: &'a Pipeline) -> Result<Context<'a>, PerceptionError> {
        let tf = TfBuffer::from_recording(rec, pipeline.tf_options())?;
        Context::with_tf(rec, pipeline, tf)
    }

    /// Pairs the RGB-D frames of `rec` under `pipeline`, with TF already read.
    pub fn with_tf(
        rec: &'a Recording,
        pipeline: &'a Pipeline,
        tf: TfBuffer,
    ) -> Result<Context<'a>, PerceptionError> {
        let rgbd = RgbdIndex::build(rec, &pipeline.rgbd_options())?;
        if rgbd.pairs().is_empty() {
            return Err(PerceptionError::NoFrames {
                path: rec.path().to_path_buf(),
                color: pipeline.topics.color.clone(),
                depth: pipeline.topics.depth.clone(),
            });
        }
        let f = &pipeline.frames;
        let plates: Vec<(String, Isometry3<f64>)> = [&f.assembly_plate, &f.pick_plate]
            .into_iter()
            .filter_map(|name| {
                let t = rec.start_ns().unwrap_or(0);
                tf.lookup(&f.base, name, t).ok().map(|p| (name.clone(), p))
            })
            .collect();
        let anchors = plate_anchors(rec, &plates, &f.assembly_plate);
        Ok(Context {
            rec,
            pipeline,
            tf,
            rgbd,
            plates,
            anchors,
        })
    }

    /// A point in the base frame known to lie on each plate (see [`plate_anchors`]).
    pub fn anchors(&self) -> &[(String, nalgebra::Vector3<f64>)] {
        &self.anchors
    }

    /// The plates found on TF (name, pose in base).
    pub fn plates(&self) -> &[(String, Isometry3<f64>)] {
        &self.plates
    }
}

/// The part of a [`Context`] the parallel detection reads (a [`Recording`] is not `Sync`).
struct Shared<'c> {
    path: &'c std::path::Path,
    pipeline: &'c Pipeline,
    tf: &'c TfBuffer,
    plates: &'c [(String, Isometry3<f64>)],
    anchors: &'c [(String, nalgebra::Vector3<f64>)],
}

impl Shared<'_> {
    fn base_from(&self, frame: &str, stamp_ns: i64) -> Option<Isometry3<f64>> {
        self.tf
            .lookup(&self.pipeline.frames.base, frame, stamp_ns)
            .ok()
    }

    fn tcp_from_flange(&self, flange_in_base: Option<Isometry3<f64>>) -> Option<Isometry3<f64>> {
        flange_in_base.map(|f| f * self.pipeline.gripper_model().flange_from_tcp())
    }

    /// What a detector is given of frame `index`.
    fn input<'f>(
        &'f self,
        index: u64,
        pair: &RgbdPair,
        pixels: &'f RgbdFrame,
        camera: &'f PinholeCamera,
    ) -> FrameInput<'f> {
        let stamp_ns = pair.color.stamp_ns;
        let base_from_camera = self.base_from(&pair.color.frame_id, stamp_ns);
        let flange_in_base = self.base_from(&self.pipeline.frames.tool0, stamp_ns);
        let tcp_in_base = self.tcp_from_flange(flange_in_base);
        let in_camera = |p: Option<Isometry3<f64>>| match (base_from_camera, p) {
            (Some(b), Some(p)) => Some(b.inverse() * p),
            _ => None,
        };
        FrameInput {
            stamp_ns,
            frame_index: index,
            color: &pixels.color,
            depth: &pixels.depth,
            camera,
            base_from_camera,
            tcp_in_camera: in_camera(tcp_in_base),
            flange_in_camera: in_camera(flange_in_base),
            gripper: Some(self.pipeline.gripper_model().dims()),
            plates: self.plates,
            plate_anchors: self.anchors,
        }
    }

    fn detect_one(
        &self,
        detector: &dyn Detector,
        index: u64,
        pair: &RgbdPair,
        pixels: &RgbdFrame,
        camera: PinholeCamera,
    ) -> Result<PerceivedFrame, PerceptionError> {
        let stamp_ns = pair.color.stamp_ns;
        let input = self.input(index, pair, pixels, &camera);
        let base_from_camera = input.base_from_camera;
        let tcp_in_base =
            self.tcp_from_flange(self.base_from(&self.pipeline.frames.tool0, stamp_ns));
        let found = detector
            .detect(&input)
            .map_err(|error| PerceptionError::Frame {
                path: self.path.to_path_buf(),
                frame_index: index,
                stamp_ns,
                error,
            })?;
        Ok(PerceivedFrame {
            frame_index: index,
            stamp_ns,
            camera,
            base_from_camera,
            tcp_in_base,
            detections: found.detections,
            rejected: found.rejected,
        })
    }
}

/// A point on each plate, in the base frame: for the assembly plate the centre of the target
/// spec's footprints (the `target.yaml` attachment, in that plate's frame), for the others (and
/// without a spec) the plate frame's origin. A plate frame's origin need not lie on its plate
/// (synth's assembly frame is the spec's, whose origin may be off the plate).
pub fn plate_anchors(
    rec: &Recording,
    plates: &[(String, Isometry3<f64>)],
    assembly: &str,
) -> Vec<(String, nalgebra::Vector3<f64>)> {
    let catalog = crate::model::Catalog::embedded();
    let spec = rec
        .attachments()
        .iter()
        .find(|a| a.name == "target.yaml")
        .and_then(|a| std::str::from_utf8(&a.data).ok())
        .and_then(|text| crate::model::TargetSpec::from_yaml(text, catalog).ok());
    plates
        .iter()
        .map(|(name, base_from_plate)| {
            let local = match (&spec, name == assembly) {
                (Some(spec), true) if !spec.bricks.is_empty() => {
                    let n = spec.bricks.len() as f64;
                    let (mut x, mut y) = (0.0, 0.0);
                    for b in &spec.bricks {
                        let c = b.footprint.centre_doubled();
                        x += spec.lattice_origin_m[0] + c[0] as f64 * 0.5 * spec.stud_pitch_m;
                        y += spec.lattice_origin_m[1] + c[1] as f64 * 0.5 * spec.stud_pitch_m;
                    }
                    nalgebra::Point3::new(x / n, y / n, 0.0)
                }
                _ => nalgebra::Point3::origin(),
            };
            (name.clone(), (base_from_plate * local).coords)
        })
        .collect()
}

/// Runs `detector` on the frames `options` selects and hands each perceived frame, with its
/// pixels, to `sink` in frame order.
pub fn perceive<E: From<PerceptionError> + From<SyncError>>(
    ctx: &Context<'_>,
    detector: &dyn Detector,
    options: &PerceiveOptions,
    progress: &dyn Progress,
    mut sink: impl FnMut(PerceivedFrame, &RgbdFrame) -> Result<(), E>,
) -> Result<PerceiveSummary, E> {
    let pairs = ctx.rgbd.pairs();
    let selected = pairs
        .iter()
        .enumerate()
        .filter(|(i, p)| options.keeps(*i, p))
        .count();
    progress.start(selected as u64, "frames");
    let mut summary = PerceiveSummary {
        pairs: pairs.len(),
        ..PerceiveSummary::default()
    };
    let shared = Shared {
        path: ctx.rec.path(),
        pipeline: ctx.pipeline,
        tf: &ctx.tf,
        plates: &ctx.plates,
        anchors: &ctx.anchors,
    };
    let mut batch: Vec<(u64, RgbdPair, RgbdFrame)> = Vec::with_capacity(options.batch.max(1));
    let mut adapted: Option<Adapted> = None;
    let mut first_batch = true;
    let mut flush = |batch: &mut Vec<(u64, RgbdPair, RgbdFrame)>,
                     summary: &mut PerceiveSummary|
     -> Result<(), E> {
        let cameras: Vec<Result<PinholeCamera, PerceptionError>> = batch
            .iter()
            .map(|(_, pair, _)| Ok(ctx.rgbd.intrinsics(ctx.rec, &pair.color)?.camera))
            .collect();
        let perturbed: Vec<Option<RgbdFrame>> = batch
            .par_iter()
            .map(|(i, _, px)| options.perturb.map(|p| p.apply(px, *i)))
            .collect();
        if std::mem::take(&mut first_batch) {
            let first: Vec<FrameInput<'_>> = batch
                .iter()
                .zip(&cameras)
                .zip(&perturbed)
                .step_by(ADAPT_FRAME_STEP)
                .take(ADAPT_FRAMES)
                .filter_map(|(((i, pair, px), camera), perturbed)| {
                    let pixels = perturbed.as_ref().unwrap_or(px);
                    Some(shared.input(*i, pair, pixels, camera.as_ref().ok()?))
                })
                .collect();
            adapted = detector.adapted(&first);
            summary.white_balance = adapted.as_ref().map(|a| a.white_balance);
        }
        let active: &dyn Detector = adapted.as_ref().map_or(detector, |a| a.detector.as_ref());
        let results: Vec<Result<PerceivedFrame, PerceptionError>> = batch
            .par_iter()
            .zip(cameras)
            .zip(&perturbed)
            .map(|(((i, pair, px), camera), perturbed)| {
                shared.detect_one(active, *i, pair, perturbed.as_ref().unwrap_or(px), camera?)
            })
            .collect();
        for ((_, _, px), result) in batch.iter().zip(results) {
            match result {
                Ok(frame) => {
                    summary.frames += 1;
                    summary.detections += frame.detections.len() as u64;
                    summary.rejected += frame.rejected.len() as u64;
                    summary.without_base_pose += u64::from(frame.base_from_camera.is_none());
                    sink(frame, px)?;
                }
                Err(e) => {
                    summary.skipped += 1;
                    summary.first_skip.get_or_insert(e);
                }
            }
            progress.advance(1);
        }
        batch.clear();
        Ok(())
    };
    ctx.rgbd.decode_pairs_where(
        ctx.rec,
        |i, p| options.keeps(i, p),
        |i, pair, px| -> Result<(), E> {
            batch.push((i as u64, pair.clone(), px));
            if batch.len() >= options.batch.max(1) {
                flush(&mut batch, &mut summary)?;
            }
            Ok(())
        },
    )?;
    flush(&mut batch, &mut summary)?;
    progress.finish();
    Ok(summary)
}
