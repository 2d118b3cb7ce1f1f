//! Perception against the truth of a synth recording (`/gt/bricks`): detection precision and
//! recall, pose errors, tilt and seat-gap detection, BOP-style ADD-S recall. `perceive` itself
//! never reads `/gt/*`; this module is the only reader, for evaluation.
//!
//! Per frame, the true bricks are taken at the frame's stamp, their types made canonical like
//! perception's (`brick_2x4` is reported as `brick_4x2`, its pose turned a quarter), and their
//! visible fraction measured the way perception measures its own: the share of the model's
//! camera-facing points, at the true pose, that the depth image shows within 6 mm (so a brick
//! behind the arm, or under another, is partly visible). A detection matches the nearest unmatched
//! true brick of its colour and type within [`MATCH_RADIUS_M`]. Precision counts every
//! detection (an unmatched one is a phantom or a wrong class); recall counts the true bricks at
//! least [`RECALL_MIN_VISIBLE`] visible, as the issue defines it.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::detection::{Detection, symmetric_angle, yaw_symmetry_order};
use super::model::BrickModel;
use super::run::PerceivedFrame;
use super::segment::Cloud;
use super::shape::canonical_of;
use crate::model::catalog::Catalog;
use crate::model::pose::{from_position_xyzw, rot_z};
use crate::msg::duplo::BrickStateArray;

/// Farthest (m) a detection may be from a true brick of its class and still be it.
pub const MATCH_RADIUS_M: f64 = 0.02;
/// Farthest (m) a partial view (between the fingers) may be from the true brick's centre: the
/// part seen is up to half a 4-stud brick off it.
pub const PARTIAL_MATCH_RADIUS_M: f64 = 0.035;
/// Visible fraction from which a true brick counts for recall.
pub const RECALL_MIN_VISIBLE: f64 = 0.7;
/// Visible fraction under which a true brick cannot be matched at all (so a detection of it is
/// a phantom).
pub const MATCH_MIN_VISIBLE: f64 = 0.05;
/// A true tilt of at least this (deg) must be detected ...
pub const TILT_TRUE_DEG: f64 = 3.0;
/// ... by a measured tilt of at least this (deg).
pub const TILT_DETECTED_DEG: f64 = 1.5;
/// A true seat gap of at least this (m) must be detected ...
pub const GAP_TRUE_M: f64 = 0.002;
/// ... by a measured gap of at least this (m).
pub const GAP_DETECTED_M: f64 = 0.001;

/// One true brick at a frame, in perception's terms.
#[derive(Debug, Clone)]
pub struct TrueBrick {
    pub name: String,
    pub color: String,
    pub brick_type: String,
    pub base_pose: Isometry3<f64>,
    pub camera_pose: Isometry3<f64>,
    pub visible_fraction: f64,
    pub tilt_deg: f64,
    /// Height of its bottom above the nearest whole layer over the plate top (m).
    pub seat_gap_m: f64,
    pub held: bool,
    /// Pressed into (or resting on) the assembly.
    pub on_assembly: bool,
    /// The plate it stands on by the truth's own account (`attached_to`): `assembly_plate`
    /// for the assembly, `pick_plate` for the pick area, empty otherwise.
    pub region: &'static str,
}

/// A matched pair's errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseError {
    pub translation_m: f64,
    pub rotation_deg: f64,
    /// ADD-S (m): mean distance from each model point at the estimate to the nearest model
    /// point at the truth.
    pub adds_m: f64,
    pub diameter_m: f64,
}

/// Counts and errors over frames.
#[derive(Debug, Clone, Default)]
pub struct Evaluation {
    pub frames: u64,
    pub detections: u64,
    pub matched_detections: u64,
    /// Matched detections that were partial views (colour right, type from tracks).
    pub partial_matched: u64,
    /// Matched detections of bricks on a plate, and those whose region names that plate.
    pub regions_known: u64,
    pub regions_right: u64,
    pub true_visible: u64,
    pub true_visible_found: u64,
    pub errors: Vec<PoseError>,
    pub tilted: u64,
    pub tilted_found: u64,
    pub gapped: u64,
    pub gapped_found: u64,
    /// Detections matching no true brick, by (colour, type).
    pub phantoms: HashMap<(String, String), u64>,
    /// Fused track windows (not carried) matched to the truth at their middle, and the errors
    /// of their fused base poses (translation m, rotation deg).
    pub track_errors: Vec<(f64, f64)>,
    /// Fused windows (not carried) that matched no true brick.
    pub tracks_unmatched: u64,
}

/// The figures of an [`Evaluation`], as `perceive --evaluate` prints them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EvaluationSummary {
    pub frames: u64,
    pub detections: u64,
    pub precision: f64,
    pub recall: f64,
    pub true_visible: u64,
    pub median_translation_mm: f64,
    pub median_rotation_deg: f64,
    pub adds_recall: f64,
    pub tilted: u64,
    pub tilt_recall: f64,
    pub gapped: u64,
    pub gap_recall: f64,
    pub phantoms: u64,
    pub partial_matched: u64,
    /// Share of matched detections on a plate whose region names the right plate.
    pub region_accuracy: f64,
    /// Fused track windows (resting or placed) scored, their median errors, and windows that
    /// matched no true brick.
    pub track_windows: u64,
    pub track_median_translation_mm: f64,
    pub track_median_rotation_deg: f64,
    pub tracks_unmatched: u64,
}

impl Evaluation {
    /// The figures.
    pub fn summary(&self) -> EvaluationSummary {
        let (t, r) = self.median_errors();
        EvaluationSummary {
            frames: self.frames,
            detections: self.detections,
            precision: self.precision(),
            recall: self.recall(),
            true_visible: self.true_visible,
            median_translation_mm: t * 1e3,
            median_rotation_deg: r,
            adds_recall: self.adds_recall(),
            tilted: self.tilted,
            tilt_recall: self.tilt_recall(),
            gapped: self.gapped,
            gap_recall: self.gap_recall(),
            phantoms: self.phantoms.values().sum(),
            partial_matched: self.partial_matched,
            region_accuracy: ratio(self.regions_right, self.regions_known),
            track_windows: self.track_errors.len() as u64,
            track_median_translation_mm: median(self.track_errors.iter().map(|e| e.0).collect())
                * 1e3,
            track_median_rotation_deg: median(self.track_errors.iter().map(|e| e.1).collect()),
            tracks_unmatched: self.tracks_unmatched,
        }
    }

    pub fn precision(&self) -> f64 {
        ratio(self.matched_detections, self.detections)
    }

    pub fn recall(&self) -> f64 {
        ratio(self.true_visible_found, self.true_visible)
    }

    pub fn tilt_recall(&self) -> f64 {
        ratio(self.tilted_found, self.tilted)
    }

    pub fn gap_recall(&self) -> f64 {
        ratio(self.gapped_found, self.gapped)
    }

    /// Median translation (m) and rotation (deg) error of matched detections.
    pub fn median_errors(&self) -> (f64, f64) {
        let t: Vec<f64> = self.errors.iter().map(|e| e.translation_m).collect();
        let r: Vec<f64> = self.errors.iter().map(|e| e.rotation_deg).collect();
        (median(t), median(r))
    }

    /// Fraction of matched detections with ADD-S under 10 % of the diameter.
    pub fn adds_recall(&self) -> f64 {
        let ok = self
            .errors
            .iter()
            .filter(|e| e.adds_m < 0.1 * e.diameter_m)
            .count();
        ratio(ok as u64, self.errors.len() as u64)
    }

    /// Adds another evaluation's counts.
    pub fn merge(&mut self, other: Evaluation) {
        self.frames += other.frames;
        self.detections += other.detections;
        self.matched_detections += other.matched_detections;
        self.partial_matched += other.partial_matched;
        self.regions_known += other.regions_known;
        self.regions_right += other.regions_right;
        self.true_visible += other.true_visible;
        self.true_visible_found += other.true_visible_found;
        self.errors.extend(other.errors);
        self.tilted += other.tilted;
        self.tilted_found += other.tilted_found;
        self.gapped += other.gapped;
        self.gapped_found += other.gapped_found;
        for (k, v) in other.phantoms {
            *self.phantoms.entry(k).or_default() += v;
        }
        self.track_errors.extend(other.track_errors);
        self.tracks_unmatched += other.tracks_unmatched;
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

/// The median of `v` (NaN when empty), for the figures.
pub fn median(v: Vec<f64>) -> f64 {
    super::detection::median(v).unwrap_or(f64::NAN)
}

/// Evaluates perception against truth, frame by frame.
pub struct Evaluator<'a> {
    catalog: &'a Catalog,
    models: HashMap<String, BrickModel>,
    truth: Vec<(i64, BrickStateArray)>,
    plate_top_z_m: f64,
    pub total: Evaluation,
}

impl<'a> Evaluator<'a> {
    /// `truth`: the recording's `/gt/bricks` (header stamp order); `plate_top_z_m`: the
    /// assembly plate's top in base.
    pub fn new(catalog: &'a Catalog, truth: Vec<BrickStateArray>, plate_top_z_m: f64) -> Self {
        let mut truth: Vec<(i64, BrickStateArray)> = truth
            .into_iter()
            .map(|t| (t.header.stamp_nanos, t))
            .collect();
        truth.sort_by_key(|(t, _)| *t);
        Evaluator {
            catalog,
            models: HashMap::new(),
            truth,
            plate_top_z_m,
            total: Evaluation::default(),
        }
    }

    fn model(&mut self, type_name: &str) -> Option<&BrickModel> {
        if !self.models.contains_key(type_name) {
            let t = self.catalog.get(type_name)?;
            self.models.insert(
                type_name.to_string(),
                BrickModel::new(t, self.catalog.stud_pitch_m),
            );
        }
        self.models.get(type_name)
    }

    /// The truth at `stamp_ns` (within 1 ms), in perception's terms.
    pub fn truth_at(&mut self, frame: &PerceivedFrame, cloud: &Cloud) -> Option<Vec<TrueBrick>> {
        let base_from_camera = frame.base_from_camera?;
        let i = self
            .truth
            .partition_point(|(t, _)| *t < frame.stamp_ns - 1_000_000);
        let (t, state) = self.truth.get(i)?;
        if (*t - frame.stamp_ns).abs() > 1_000_000 {
            return None;
        }
        let state = state.clone();
        let camera_from_base = base_from_camera.inverse();
        let layer = self.catalog.layer_height_m;
        let plate_top = self.plate_top_z_m;
        let mut out = Vec::new();
        for b in &state.bricks {
            let Some((canonical, turned)) = canonical_of(self.catalog, &b.brick_type) else {
                continue;
            };
            let Some(pose) = from_position_xyzw(b.pose.position, b.pose.orientation) else {
                continue;
            };
            let base_pose = if turned {
                pose * rot_z(std::f64::consts::FRAC_PI_2)
            } else {
                pose
            };
            let camera_pose = camera_from_base * base_pose;
            let name = canonical.name.clone();
            let height = canonical.height_m;
            let model = self.model(&name)?;
            let visible =
                super::frame::depth_agreement(model, &camera_pose, &frame.camera, cloud).visible;
            let z = base_pose.rotation * Vector3::z();
            let tilt_deg = z.z.clamp(-1.0, 1.0).acos().to_degrees();
            let bottom = base_pose.translation.vector.z - height / 2.0 - plate_top;
            let seat_gap_m = bottom - layer * (bottom / layer).round();
            out.push(TrueBrick {
                name: b.name.clone(),
                color: b.color.clone(),
                brick_type: name,
                base_pose,
                camera_pose,
                visible_fraction: visible,
                tilt_deg,
                seat_gap_m,
                held: b.attached_to == crate::msg::duplo::BrickState::ATTACHED_GRIPPER,
                on_assembly: b.attached_to == crate::msg::duplo::BrickState::ATTACHED_ASSEMBLY,
                region: match b.attached_to.as_str() {
                    crate::msg::duplo::BrickState::ATTACHED_ASSEMBLY => "assembly_plate",
                    crate::msg::duplo::BrickState::ATTACHED_PICK => "pick_plate",
                    _ => "",
                },
            });
        }
        Some(out)
    }

    /// Scores one frame's detections against its truth; `None` without truth at its stamp or
    /// a camera pose.
    pub fn frame(&mut self, frame: &PerceivedFrame, cloud: &Cloud) -> Option<Evaluation> {
        let truth = self.truth_at(frame, cloud)?;
        let mut e = Evaluation {
            frames: 1,
            detections: frame.detections.len() as u64,
            ..Evaluation::default()
        };
        let mut taken = vec![false; truth.len()];
        let mut found = vec![false; truth.len()];
        for d in &frame.detections {
            let best = truth
                .iter()
                .enumerate()
                .filter(|(k, t)| {
                    !taken[*k]
                        && t.visible_fraction >= MATCH_MIN_VISIBLE
                        && t.color == d.color
                        && (d.partial || t.brick_type == d.brick_type)
                })
                .map(|(k, t)| (k, distance(&d.camera_pose, &t.camera_pose)))
                .filter(|(_, dist)| {
                    *dist
                        <= if d.partial {
                            PARTIAL_MATCH_RADIUS_M
                        } else {
                            MATCH_RADIUS_M
                        }
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let Some((k, _)) = best else {
                *e.phantoms
                    .entry((d.color.clone(), d.brick_type.clone()))
                    .or_default() += 1;
                continue;
            };
            taken[k] = true;
            found[k] = true;
            e.matched_detections += 1;
            let t = &truth[k];
            if d.partial {
                // The pose of the part seen: its centre is not the brick's, so no pose error
                // or region; its top face tilts and sits as the brick's does.
                e.partial_matched += 1;
            } else {
                if let Some(err) = self.pose_error(d, t) {
                    e.errors.push(err);
                }
                if !t.region.is_empty() {
                    e.regions_known += 1;
                    e.regions_right += u64::from(d.region == t.region);
                }
            }
            if t.tilt_deg >= TILT_TRUE_DEG {
                e.tilted += 1;
                e.tilted_found += u64::from(d.tilt_deg >= TILT_DETECTED_DEG);
            }
            if t.seat_gap_m >= GAP_TRUE_M && t.on_assembly {
                e.gapped += 1;
                let measured = d.bottom_height_m
                    - self.catalog.layer_height_m
                        * (d.bottom_height_m / self.catalog.layer_height_m).round();
                e.gapped_found += u64::from(measured >= GAP_DETECTED_M);
            }
        }
        for (k, t) in truth.iter().enumerate() {
            if t.visible_fraction >= RECALL_MIN_VISIBLE {
                e.true_visible += 1;
                e.true_visible_found += u64::from(found[k]);
                if !found[k] && t.tilt_deg >= TILT_TRUE_DEG {
                    e.tilted += 1;
                }
            }
        }
        self.total.merge(e.clone());
        Some(e)
    }

    /// Scores fused track windows against the truth at each window's middle: the nearest true
    /// brick of the window's colour and type within [`MATCH_RADIUS_M`] in the base frame.
    /// Carried windows are left out (a carried brick moves during its window).
    pub fn track_windows(&mut self, windows: &[super::track::FusedPose]) {
        for w in windows {
            if w.state == super::track::TrackState::Carried {
                continue;
            }
            let mid = w.window_start_ns + (w.window_end_ns - w.window_start_ns) / 2;
            let i = self
                .truth
                .partition_point(|(t, _)| *t < mid)
                .min(self.truth.len().saturating_sub(1));
            let Some((_, state)) = self.truth.get(i) else {
                return;
            };
            let mut best: Option<(f64, f64)> = None;
            for b in &state.bricks {
                let Some((canonical, turned)) = canonical_of(self.catalog, &b.brick_type) else {
                    continue;
                };
                if b.color != w.color || canonical.name != w.brick_type {
                    continue;
                }
                let Some(pose) = from_position_xyzw(b.pose.position, b.pose.orientation) else {
                    continue;
                };
                let pose = if turned {
                    pose * rot_z(std::f64::consts::FRAC_PI_2)
                } else {
                    pose
                };
                let dt = distance(&w.base_pose, &pose);
                let order = yaw_symmetry_order(canonical.studs);
                let dr = symmetric_angle(&w.base_pose.rotation, &pose.rotation, order).to_degrees();
                if dt <= MATCH_RADIUS_M && best.is_none_or(|(t, _)| dt < t) {
                    best = Some((dt, dr));
                }
            }
            match best {
                Some(e) => {
                    self.total.track_errors.push(e);
                }
                None => self.total.tracks_unmatched += 1,
            }
        }
    }

    fn pose_error(&mut self, d: &Detection, t: &TrueBrick) -> Option<PoseError> {
        let model = self.model(&d.brick_type)?;
        let order = yaw_symmetry_order(model.studs);
        let rotation_deg =
            symmetric_angle(&d.camera_pose.rotation, &t.camera_pose.rotation, order).to_degrees();
        Some(PoseError {
            translation_m: distance(&d.camera_pose, &t.camera_pose),
            rotation_deg,
            adds_m: adds(model, &d.camera_pose, &t.camera_pose),
            diameter_m: diameter(model),
        })
    }
}

fn distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

/// ADD-S as BOP's `pose_error.adi` computes it: the mean over the model points at `truth` of
/// the distance to the nearest model point at `estimate`, on every 4th model point (the points
/// [`adds_points`] gives).
pub fn adds(model: &BrickModel, estimate: &Isometry3<f64>, truth: &Isometry3<f64>) -> f64 {
    let pts = adds_points(model);
    let at = |pose: &Isometry3<f64>| -> Vec<Vector3<f64>> {
        pts.iter()
            .map(|p| (pose * Point3::from(*p)).coords)
            .collect()
    };
    let (e, t) = (at(estimate), at(truth));
    let sum: f64 = t
        .iter()
        .map(|q| {
            e.iter()
                .map(|p| (p - q).norm_squared())
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum();
    sum / t.len().max(1) as f64
}

/// The model points ADD-S is computed on.
pub fn adds_points(model: &BrickModel) -> Vec<Vector3<f64>> {
    model.points.iter().step_by(4).copied().collect()
}

/// Largest distance between two model points (m).
pub fn diameter(model: &BrickModel) -> f64 {
    let [x, y, z] = model.size_m;
    let stud = crate::synth::scene::STUD_HEIGHT_M;
    (x * x + y * y + (z + stud).powi(2)).sqrt()
}

/// A rotation's angle from upright (deg).
pub fn tilt_of(rotation: &UnitQuaternion<f64>) -> f64 {
    (rotation * Vector3::z())
        .z
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Why a recording could not be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum EvaluateError {
    #[error(transparent)]
    Perception(#[from] super::run::PerceptionError),
    #[error(transparent)]
    Sync(#[from] crate::sync::SyncError),
    #[error("{}: no ground truth on {topic} (only synth recordings can be evaluated)", path.display())]
    NoTruth {
        path: std::path::PathBuf,
        topic: String,
    },
}

impl<'a> Evaluator<'a> {
    /// The evaluator of a recording: its `/gt/bricks`, and the assembly plate's top from the
    /// plates `perceive` found on TF.
    pub fn for_recording(
        rec: &crate::ingest::Recording,
        catalog: &'a Catalog,
        pipeline: &crate::pipeline::Pipeline,
        plates: &[(String, Isometry3<f64>)],
    ) -> Result<Evaluator<'a>, EvaluateError> {
        use crate::model::names::topics;
        let truth: Vec<BrickStateArray> =
            crate::sync::typed_series::<BrickStateArray>(rec, topics::GT_BRICKS)?
                .into_iter()
                .map(|(_, m)| m)
                .collect();
        if truth.is_empty() {
            return Err(EvaluateError::NoTruth {
                path: rec.path().to_path_buf(),
                topic: topics::GT_BRICKS.into(),
            });
        }
        let plate_top = plates
            .iter()
            .find(|(n, _)| *n == pipeline.frames.assembly_plate)
            .map_or(0.0, |(_, p)| p.translation.vector.z);
        Ok(Evaluator::new(catalog, truth, plate_top))
    }
}

/// Perceives `rec` with `detector` and scores every frame against its `/gt/bricks`.
pub fn evaluate_recording(
    rec: &crate::ingest::Recording,
    pipeline: &crate::pipeline::Pipeline,
    detector: &dyn super::frame::Detector,
    options: &super::run::PerceiveOptions,
) -> Result<Evaluation, EvaluateError> {
    let ctx = super::run::Context::new(rec, pipeline)?;
    let mut evaluator = Evaluator::for_recording(rec, Catalog::embedded(), pipeline, ctx.plates())?;
    let range = super::plane::DepthRange {
        min_m: pipeline.perception.depth_min_m,
        max_m: pipeline.perception.depth_max_m,
    };
    super::run::perceive::<EvaluateError>(
        &ctx,
        detector,
        options,
        &crate::progress::NoProgress,
        |frame, pixels| {
            if let Some(cloud) = Cloud::from_depth(&pixels.depth, &frame.camera, range) {
                evaluator.frame(&frame, &cloud);
            }
            Ok(())
        },
    )?;
    Ok(evaluator.total)
}
