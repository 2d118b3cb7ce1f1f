//! A recording's frames with their labels, in batches in frame order.
//!
//! Frames are the RGB-D pairs of [`crate::sync::RgbdIndex`] that `--every`, `--start` and
//! `--end` select; each carries its intrinsics (the colour `CameraInfo`) and the colour
//! camera's pose in the robot base (TF at the colour stamp). A frame without a camera pose,
//! with an undecodable image or with depth not registered to colour is skipped and counted, the
//! first reason kept; the others are not lost.
//!
//! Labels come from one of two places ([`LabelSource`]):
//! - **truth** (synth recordings): `/gt/bricks` at the frame's stamp gives every brick's pose,
//!   `/gt/instances` (a `mono16` image per frame, the visible brick of every pixel) its exact
//!   visible mask; the amodal mask is the model's silhouette at the true pose. `/gt/instances`
//!   is read alongside the images in a second pass over its topic, decoded only for the frames
//!   taken, so memory follows a batch, not the recording.
//! - **perception** (any recording): `perceive`'s detector and tracker run over the frames the
//!   dataset takes, each track's poses fused over its windows ([`FusedPose`]); a frame's labels
//!   are the windows that span its stamp (a carried brick follows the gripper: its TCP pose at
//!   the stamp times the fused in-hand pose), rendered from the brick models, the visible part
//!   where the measured depth agrees with the model and no other brick's model is nearer.
//!   Each label keeps its track's fit ([`super::frame::LabelQuality`]).

use std::collections::BTreeMap;

use image::RgbImage;
use nalgebra::Isometry3;
use rayon::prelude::*;

use super::error::DatasetError;
use super::frame::{Instance, LabelQuality, LabelSource, LabeledFrame, RecordingInfo, object_of};
use super::render::{
    Silhouette, instance_windows, nearest_model_depth, silhouette, valid_depth_pixels,
    visible_from_depth, visible_from_instances,
};
use crate::ingest::{ReadFilter, Recording};
use crate::model::Catalog;
use crate::model::camera::PinholeCamera;
use crate::model::names::topics;
use crate::model::pose::{from_position_xyzw, rot_z};
use crate::msg::duplo::{BrickState, BrickStateArray};
use crate::msg::image::{Gray16Image, Pixels, raw_pixels_view};
use crate::msg::typed::ImageView;
use crate::perception::frame::GeometricDetector;
use crate::perception::run::{Context, PerceiveOptions, perceive};
use crate::perception::track::{FusedPose, TrackOptions, TrackState, Tracker};
use crate::pipeline::Pipeline;
use crate::progress::Progress;
use crate::sync::{RgbdFrame, RgbdPair, SyncError};

/// Largest gap between a frame's colour stamp and the truth's stamp taken for it (ns).
const TRUTH_STAMP_TOLERANCE_NS: i64 = 1_000_000;

/// How far ahead in log time the instance stream is read for a frame's image (ns): the
/// simulator logs it with the frame; a recorder may lag.
const INSTANCE_LOOKAHEAD_NS: i64 = 2_000_000_000;

/// Which frames, which labels.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceOptions {
    pub labels: LabelSource,
    /// Whether to label at all (LeRobot needs only images and state).
    pub with_labels: bool,
    /// Every `every`-th RGB-D pair (1: all).
    pub every: u64,
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
    /// Frames decoded and labelled together (their pixels are held at once).
    pub batch: usize,
}

impl Default for SourceOptions {
    fn default() -> Self {
        SourceOptions {
            labels: LabelSource::Truth,
            with_labels: true,
            every: 1,
            start_ns: None,
            end_ns: None,
            batch: 16,
        }
    }
}

impl SourceOptions {
    fn frame_options(&self) -> PerceiveOptions {
        PerceiveOptions {
            every: self.every,
            start_ns: self.start_ns,
            end_ns: self.end_ns,
            batch: self.batch,
            perturb: None,
        }
    }

    fn keeps(&self, index: usize, pair: &RgbdPair) -> bool {
        let t = pair.color.stamp_ns;
        (index as u64).is_multiple_of(self.every.max(1))
            && self.start_ns.is_none_or(|s| t >= s)
            && self.end_ns.is_none_or(|e| t <= e)
    }
}

/// What a recording gave.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SourceSummary {
    /// RGB-D pairs of the recording.
    pub pairs: usize,
    pub frames: u64,
    pub instances: u64,
    /// Frames selected but not usable, and the first reason.
    pub skipped: u64,
    pub first_skip: Option<String>,
    /// Perception: tracks whose fused windows labelled the frames.
    pub tracks: u64,
}

/// The recording's identity and task as the writers want it.
pub fn recording_info(
    rec: &Recording,
    index: usize,
    labels: LabelSource,
) -> Result<RecordingInfo, DatasetError> {
    let meta = |key| Some(crate::replay::command::metadata(rec, key)).filter(|v| !v.is_empty());
    Ok(RecordingInfo {
        index,
        path: rec.path().to_path_buf(),
        run_id: crate::output::run_id::run_id(rec)?,
        robot: meta("robot"),
        tier: meta("tier"),
        task: task_text(rec),
        labels,
    })
}

/// The task in words, from the `target.yaml` attachment: "assemble <spec>: N Duplo bricks
/// (colour type, …) on the assembly plate"; without a spec, a generic sentence.
pub fn task_text(rec: &Recording) -> String {
    let catalog = Catalog::embedded();
    let spec = rec
        .attachments()
        .iter()
        .find(|a| a.name == "target.yaml")
        .and_then(|a| std::str::from_utf8(&a.data).ok())
        .and_then(|text| crate::model::TargetSpec::from_yaml(text, catalog).ok());
    let name = crate::replay::command::metadata(rec, "spec");
    match spec {
        Some(spec) if !spec.bricks.is_empty() => {
            let parts: Vec<String> = spec
                .bricks
                .iter()
                .map(|b| format!("{} {}x{}", b.color, b.studs[0], b.studs[1]))
                .collect();
            let what = if name.is_empty() {
                String::new()
            } else {
                format!(" {name}")
            };
            format!(
                "assemble the Duplo structure{what} on the assembly plate: {} bricks ({})",
                spec.bricks.len(),
                parts.join(", ")
            )
        }
        _ => "assemble the Duplo structure on the assembly plate".to_string(),
    }
}

/// The labels of one recording, read before its frames.
enum Labels {
    None,
    Truth(Vec<(i64, BrickStateArray)>),
    Perception(Vec<FusedPose>),
}

/// Calls `sink` with the recording's selected frames, labelled, a batch at a time in frame
/// order.
pub fn for_each_batch(
    rec: &Recording,
    info: &RecordingInfo,
    pipeline: &Pipeline,
    catalog: &Catalog,
    options: &SourceOptions,
    progress: &dyn Progress,
    mut sink: impl FnMut(Vec<LabeledFrame>) -> Result<(), DatasetError>,
) -> Result<SourceSummary, DatasetError> {
    let ctx = Context::new(rec, pipeline).map_err(|e| match e {
        crate::perception::run::PerceptionError::NoFrames { path, color, depth } => {
            DatasetError::NoFrames { path, color, depth }
        }
        other => DatasetError::Perception(other),
    })?;
    let labels = match (options.with_labels, options.labels) {
        (false, _) => Labels::None,
        (true, LabelSource::Truth) => Labels::Truth(truth_series(rec)?),
        (true, LabelSource::Perception) => Labels::Perception(perceived_tracks(
            &ctx, catalog, pipeline, options, progress,
        )?),
    };
    let mut instances = match labels {
        Labels::Truth(_) => Some(InstanceStream::new(rec)?),
        _ => None,
    };
    let pairs = ctx.rgbd.pairs();
    let selected = pairs
        .iter()
        .enumerate()
        .filter(|(i, p)| options.keeps(*i, p))
        .count();
    let mut summary = SourceSummary {
        pairs: pairs.len(),
        tracks: match &labels {
            Labels::Perception(w) => w
                .iter()
                .map(|f| f.track_id)
                .collect::<std::collections::BTreeSet<_>>()
                .len() as u64,
            _ => 0,
        },
        ..SourceSummary::default()
    };
    if let Some(stream) = instances.as_mut() {
        stream.want(
            pairs
                .iter()
                .enumerate()
                .filter(|(i, p)| options.keeps(*i, p))
                .map(|(_, p)| p.color.stamp_ns),
        );
    }
    progress.start(selected as u64, "frames");
    let labeler = Labeler {
        path: rec.path(),
        pipeline,
        tf: &ctx.tf,
        info,
        catalog,
        labels: &labels,
    };
    let mut batch: Vec<RawFrame> = Vec::with_capacity(options.batch.max(1));
    let mut flush = |batch: &mut Vec<RawFrame>, summary: &mut SourceSummary| {
        let results: Vec<Result<LabeledFrame, String>> =
            batch.par_drain(..).map(|raw| labeler.label(raw)).collect();
        let mut frames = Vec::with_capacity(results.len());
        for r in results {
            match r {
                Ok(f) => {
                    summary.frames += 1;
                    summary.instances += f.instances.len() as u64;
                    frames.push(f);
                }
                Err(reason) => {
                    summary.skipped += 1;
                    summary.first_skip.get_or_insert(reason);
                }
            }
        }
        progress.advance(frames.len() as u64);
        if frames.is_empty() {
            return Ok(());
        }
        sink(frames)
    };
    ctx.rgbd.decode_pairs_where(
        rec,
        |i, p| options.keeps(i, p),
        |i, pair, pixels| -> Result<(), DatasetError> {
            let camera = ctx.rgbd.intrinsics(rec, &pair.color).map(|k| k.camera);
            let truth_instances = match instances.as_mut() {
                Some(stream) => {
                    let limit = pair.color.log_time_ns.max(pair.depth.log_time_ns);
                    stream.take(
                        pair.color.stamp_ns,
                        limit.saturating_add(INSTANCE_LOOKAHEAD_NS),
                    )?
                }
                None => None,
            };
            batch.push(RawFrame {
                index: i as u64,
                pair: pair.clone(),
                pixels,
                camera,
                truth_instances,
            });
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

/// `/gt/bricks` by header stamp; the error when the recording has none.
fn truth_series(rec: &Recording) -> Result<Vec<(i64, BrickStateArray)>, DatasetError> {
    let mut truth: Vec<(i64, BrickStateArray)> =
        crate::sync::typed_series::<BrickStateArray>(rec, topics::GT_BRICKS)?
            .into_iter()
            .map(|(_, m)| (m.header.stamp_nanos, m))
            .collect();
    if truth.is_empty()
        || !rec
            .channels()
            .iter()
            .any(|c| c.topic == topics::GT_INSTANCES)
    {
        let topic = if truth.is_empty() {
            topics::GT_BRICKS
        } else {
            topics::GT_INSTANCES
        };
        return Err(DatasetError::NoTruth {
            path: rec.path().to_path_buf(),
            topic: topic.to_string(),
        });
    }
    truth.sort_by_key(|(t, _)| *t);
    Ok(truth)
}

/// One pass of perception with the tracker over the frames the dataset takes: every track's
/// fused windows.
fn perceived_tracks(
    ctx: &Context<'_>,
    catalog: &Catalog,
    pipeline: &Pipeline,
    options: &SourceOptions,
    progress: &dyn Progress,
) -> Result<Vec<FusedPose>, DatasetError> {
    let detector = GeometricDetector::new(catalog, &pipeline.perception);
    let mut tracker =
        Tracker::with_catalog(TrackOptions::from_settings(&pipeline.perception), catalog);
    let mut windows = Vec::new();
    perceive::<DatasetError>(
        ctx,
        &detector,
        &options.frame_options(),
        progress,
        |frame, _| {
            tracker.update(frame.stamp_ns, &frame.detections, frame.tcp_in_base);
            windows.extend(tracker.drain_closed());
            Ok(())
        },
    )?;
    windows.extend(tracker.finish());
    windows.sort_by_key(|w| (w.track_id, w.window_start_ns));
    Ok(windows)
}

/// A frame as read, before labelling.
struct RawFrame {
    index: u64,
    pair: RgbdPair,
    pixels: RgbdFrame,
    camera: Result<PinholeCamera, SyncError>,
    truth_instances: Option<Gray16Image>,
}

/// What labelling a frame reads (shared by the parallel workers).
struct Labeler<'a> {
    path: &'a std::path::Path,
    pipeline: &'a Pipeline,
    tf: &'a crate::sync::TfBuffer,
    info: &'a RecordingInfo,
    catalog: &'a Catalog,
    labels: &'a Labels,
}

impl Labeler<'_> {
    fn label(&self, raw: RawFrame) -> Result<LabeledFrame, String> {
        let path = self.path.display().to_string();
        let stamp_ns = raw.pair.color.stamp_ns;
        let at = |what: String| format!("{path}: frame at {stamp_ns} ns: {what}");
        let camera = raw.camera.map_err(|e| e.to_string())?;
        let frames = &self.pipeline.frames;
        let base_from_camera = self
            .tf
            .lookup(&frames.base, &raw.pair.color.frame_id, stamp_ns)
            .map_err(|e| at(format!("no camera pose: {e}")))?;
        let color = into_rgb(raw.pixels.color)
            .ok_or_else(|| at("the colour image is not a colour encoding".into()))?;
        let depth_mm = into_depth_mm(raw.pixels.depth)
            .ok_or_else(|| at("the depth image is not 16UC1 or 32FC1".into()))?;
        if depth_mm.dimensions() != color.dimensions() {
            let e = DatasetError::DepthNotAligned {
                path: self.path.to_path_buf(),
                stamp_ns,
                color_w: color.width(),
                color_h: color.height(),
                depth_w: depth_mm.width(),
                depth_h: depth_mm.height(),
            };
            return Err(e.to_string());
        }
        if (camera.width, camera.height) != color.dimensions() {
            return Err(at(format!(
                "CameraInfo says {}x{}, the image is {}x{}",
                camera.width,
                camera.height,
                color.width(),
                color.height()
            )));
        }
        let camera_from_base = base_from_camera.inverse();
        let instances = match self.labels {
            Labels::None => Vec::new(),
            Labels::Truth(series) => {
                let state = truth_at(series, stamp_ns)
                    .ok_or_else(|| at(format!("no {} at this stamp", topics::GT_BRICKS)))?;
                let ids = raw
                    .truth_instances
                    .as_ref()
                    .ok_or_else(|| at(format!("no {} at this stamp", topics::GT_INSTANCES)))?;
                if ids.dimensions() != color.dimensions() {
                    return Err(at(format!(
                        "{} is {}x{}, the colour image {}x{}",
                        topics::GT_INSTANCES,
                        ids.width(),
                        ids.height(),
                        color.width(),
                        color.height()
                    )));
                }
                self.truth_instances(state, ids, &camera, &camera_from_base, &depth_mm)
            }
            Labels::Perception(windows) => {
                let tcp_in_base = self.tcp_in_base(stamp_ns);
                self.perceived_instances(
                    windows,
                    stamp_ns,
                    tcp_in_base,
                    &camera,
                    &camera_from_base,
                    &depth_mm,
                )
            }
        };
        Ok(LabeledFrame {
            recording: self.info.index,
            frame_index: raw.index,
            stamp_ns,
            camera,
            base_from_camera,
            color,
            depth_mm,
            instances,
        })
    }

    fn tcp_in_base(&self, stamp_ns: i64) -> Option<Isometry3<f64>> {
        let p = self.pipeline;
        self.tf
            .lookup(&p.frames.base, &p.frames.tool0, stamp_ns)
            .ok()
            .map(|f| f * p.gripper_model().flange_from_tcp())
    }

    fn truth_instances(
        &self,
        state: &BrickStateArray,
        ids: &Gray16Image,
        camera: &PinholeCamera,
        camera_from_base: &Isometry3<f64>,
        depth_mm: &Gray16Image,
    ) -> Vec<Instance> {
        let windows = instance_windows(ids, state.bricks.len().min(usize::from(u16::MAX)));
        let mut out = Vec::new();
        for (k, b) in state.bricks.iter().enumerate().take(windows.len()) {
            let Some((object, turned)) = object_of(self.catalog, &b.brick_type) else {
                continue;
            };
            let Some(pose) = from_position_xyzw(b.pose.position, b.pose.orientation) else {
                continue;
            };
            let base_from_model = if turned {
                pose * rot_z(std::f64::consts::FRAC_PI_2)
            } else {
                pose
            };
            let camera_from_model = camera_from_base * base_from_model;
            let s = silhouette(&object, &camera_from_model, camera);
            let (mask, mask_visib) =
                visible_from_instances(s.as_ref(), ids, (k + 1) as u16, windows[k]);
            if mask.area() == 0 {
                continue;
            }
            let bbox_obj = s.as_ref().map_or_else(|| bbox_i32(&mask), |s| s.bbox_obj);
            out.push(Instance {
                instance_id: k as u64 + 1,
                name: b.name.clone(),
                object,
                color: b.color.clone(),
                camera_from_model,
                base_from_model,
                held: b.attached_to == BrickState::ATTACHED_GRIPPER,
                px_count_valid: valid_depth_pixels(&mask, depth_mm),
                mask,
                mask_visib,
                bbox_obj,
                quality: LabelQuality::truth(),
            });
        }
        out
    }

    fn perceived_instances(
        &self,
        windows: &[FusedPose],
        stamp_ns: i64,
        tcp_in_base: Option<Isometry3<f64>>,
        camera: &PinholeCamera,
        camera_from_base: &Isometry3<f64>,
        depth_mm: &Gray16Image,
    ) -> Vec<Instance> {
        let mut candidates: Vec<(
            &FusedPose,
            Isometry3<f64>,
            super::frame::DatasetObject,
            Silhouette,
        )> = Vec::new();
        for w in windows_at(windows, stamp_ns) {
            let Some((object, turned)) = object_of(self.catalog, &w.brick_type) else {
                continue;
            };
            let base_pose = match (w.state, w.brick_in_tcp, tcp_in_base) {
                (TrackState::Carried, Some(in_tcp), Some(tcp)) => tcp * in_tcp,
                _ => w.base_pose,
            };
            let base_from_model = if turned {
                base_pose * rot_z(std::f64::consts::FRAC_PI_2)
            } else {
                base_pose
            };
            let camera_from_model = camera_from_base * base_from_model;
            if let Some(s) = silhouette(&object, &camera_from_model, camera) {
                candidates.push((w, base_from_model, object, s));
            }
        }
        let all: Vec<&Silhouette> = candidates.iter().map(|c| &c.3).collect();
        let nearest = nearest_model_depth(&all, [camera.width, camera.height]);
        candidates
            .into_iter()
            .map(|(w, base_from_model, object, s)| {
                let seen = visible_from_depth(&s, depth_mm, &nearest);
                Instance {
                    instance_id: w.track_id,
                    name: format!("track-{}", w.track_id),
                    object,
                    color: w.color.clone(),
                    camera_from_model: camera_from_base * base_from_model,
                    base_from_model,
                    held: w.state == TrackState::Carried,
                    px_count_valid: seen.valid,
                    bbox_obj: s.bbox_obj,
                    mask_visib: seen.visible,
                    mask: s.mask,
                    quality: LabelQuality {
                        source: LabelSource::Perception,
                        track_id: Some(w.track_id),
                        observations: w.observations,
                        inlier_fraction: w.mean_inlier_fraction,
                        translation_spread_m: w.translation_spread_m,
                        rotation_spread_deg: w.rotation_spread_deg,
                        depth_agreement: seen.agreement,
                    },
                }
            })
            .collect()
    }
}

/// Each track's window that spans `stamp_ns` (the first, where windows touch).
fn windows_at(windows: &[FusedPose], stamp_ns: i64) -> Vec<&FusedPose> {
    let mut by_track: BTreeMap<u64, &FusedPose> = BTreeMap::new();
    for w in windows {
        if w.window_start_ns <= stamp_ns && stamp_ns <= w.window_end_ns {
            by_track.entry(w.track_id).or_insert(w);
        }
    }
    by_track.into_values().collect()
}

fn bbox_i32(mask: &super::frame::Mask) -> [i32; 4] {
    mask.bbox().map_or([0, 0, 0, 0], |b| b.map(|v| v as i32))
}

/// The truth nearest `stamp_ns` within [`TRUTH_STAMP_TOLERANCE_NS`].
fn truth_at(series: &[(i64, BrickStateArray)], stamp_ns: i64) -> Option<&BrickStateArray> {
    let i = series.partition_point(|(t, _)| *t < stamp_ns - TRUTH_STAMP_TOLERANCE_NS);
    let (t, state) = series.get(i)?;
    ((*t - stamp_ns).abs() <= TRUTH_STAMP_TOLERANCE_NS).then_some(state)
}

/// Colour pixels as RGB (grey replicated); `None` for a depth or 16-bit image.
fn into_rgb(color: Pixels) -> Option<RgbImage> {
    match color {
        Pixels::Rgb8(img) => Some(img),
        Pixels::Rgba8(img) => Some(RgbImage::from_fn(img.width(), img.height(), |x, y| {
            let p = img.get_pixel(x, y).0;
            image::Rgb([p[0], p[1], p[2]])
        })),
        Pixels::Mono8(img) => Some(RgbImage::from_fn(img.width(), img.height(), |x, y| {
            let v = img.get_pixel(x, y).0[0];
            image::Rgb([v, v, v])
        })),
        _ => None,
    }
}

/// Depth in millimetres (16UC1 is taken as millimetres, as RealSense and the ROS depth
/// conventions have it; 32FC1 metres are rounded to millimetres, NaN and out-of-range to 0).
fn into_depth_mm(depth: Pixels) -> Option<Gray16Image> {
    match depth {
        Pixels::Depth16(img) | Pixels::Mono16(img) => Some(img),
        Pixels::Depth32F(img) => Some(Gray16Image::from_fn(img.width(), img.height(), |x, y| {
            let m = img.get_pixel(x, y).0[0];
            let mm = (f64::from(m) * 1000.0).round();
            image::Luma([if mm.is_finite() && mm > 0.0 && mm < 65535.0 {
                mm as u16
            } else {
                0
            }])
        })),
        _ => None,
    }
}

/// `/gt/instances` read alongside the image topics: images of the stamps wanted, decoded when
/// reached, held until their frame takes them.
struct InstanceStream<'r> {
    rec: &'r Recording,
    messages: crate::ingest::Messages<'r>,
    wanted: std::collections::HashSet<i64>,
    pending: BTreeMap<i64, Gray16Image>,
    last_log_ns: i64,
    exhausted: bool,
}

impl<'r> InstanceStream<'r> {
    fn new(rec: &'r Recording) -> Result<InstanceStream<'r>, DatasetError> {
        let filter = ReadFilter {
            topics: vec![topics::GT_INSTANCES.to_string()],
            ..ReadFilter::all()
        };
        Ok(InstanceStream {
            rec,
            messages: rec.messages(&filter),
            wanted: Default::default(),
            pending: BTreeMap::new(),
            last_log_ns: i64::MIN,
            exhausted: false,
        })
    }

    fn want(&mut self, stamps: impl Iterator<Item = i64>) {
        self.wanted.extend(stamps);
    }

    /// The instance image of `stamp_ns`, reading on up to log time `until_ns`.
    fn take(&mut self, stamp_ns: i64, until_ns: i64) -> Result<Option<Gray16Image>, DatasetError> {
        while !self.pending.contains_key(&stamp_ns)
            && !self.exhausted
            && self.last_log_ns <= until_ns
        {
            let Some(m) = self.messages.next_ref() else {
                self.exhausted = true;
                break;
            };
            let m = m?;
            self.last_log_ns = m.log_time_ns;
            let ch = &self.rec.channels()[m.channel];
            let format = crate::sync::error::wire_format(self.rec, ch)?;
            let decode_err = |error| SyncError::Decode {
                path: self.rec.path().to_path_buf(),
                topic: ch.topic.clone(),
                log_time_ns: m.log_time_ns,
                error: Box::new(error),
            };
            let view = ImageView::decode(m.data, format).map_err(decode_err)?;
            let stamp = view.header.stamp_nanos;
            if !self.wanted.remove(&stamp) {
                continue;
            }
            let pixels = raw_pixels_view(&view).map_err(|error| SyncError::Image {
                path: self.rec.path().to_path_buf(),
                topic: ch.topic.clone(),
                log_time_ns: m.log_time_ns,
                error: Box::new(error),
            })?;
            if let Pixels::Mono16(img) | Pixels::Depth16(img) = pixels {
                self.pending.insert(stamp, img);
            }
        }
        // Older images than this frame's are of frames that were skipped: drop them.
        let keep = self.pending.split_off(&stamp_ns);
        self.pending = keep;
        Ok(self.pending.remove(&stamp_ns))
    }
}
