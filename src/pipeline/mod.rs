//! The pipeline file: one setup's topics, frames, robot, gripper, time-alignment tolerances,
//! perception tolerances and replay thresholds, read by perception (issue 9) and replay
//! (issue 10). This module owns the [`Pipeline`] type, the two shipped files
//! (`pipelines/ur5-realsense.yaml`, `pipelines/panda-sim.yaml`, embedded in the binary), their
//! validation and `--set KEY=VALUE` overrides. Each key's meaning is documented on its field
//! here and, with the reason for its value, in a comment above it in the shipped files.
//!
//! `perceive` and `replay` read one (`--pipeline FILE`, `--set`); [`Pipeline::for_robot`] is the
//! default they fall back on, by the robot the recording's metadata names.
//!
//! A file is read with [`crate::model::yaml::parse_yaml`] (located errors, unknown keys named
//! with the closest known one); every struct denies unknown fields. `topics` and `frames` may
//! be left out (the [`crate::model::names`] defaults); every tolerance and threshold must be
//! written out. The conversions into the sync stage's options are
//! [`Pipeline::rgbd_options`] and [`Pipeline::tf_options`].
//!
//! ```
//! use duplo_batch::pipeline::Pipeline;
//! use duplo_batch::robot::RobotModel;
//!
//! let mut p = Pipeline::for_robot(RobotModel::Ur5);
//! p.apply_set("sync.rgbd_tolerance_ns=5000000").unwrap();
//! assert_eq!(p.rgbd_options().tolerance_ns, 5_000_000);
//! ```

pub mod error;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::model::names::{frames, topics};
use crate::model::yaml::parse_yaml;
use crate::robot::{GripperModel, RobotModel};
use crate::sync::{IntrinsicsPolicy, RgbdOptions, TfOptions};

pub use error::PipelineError;

/// The one schema version this build reads.
pub const SCHEMA_VERSION: u32 = 1;

/// The shipped pipeline files, by name (the file name without `.yaml`).
pub const EMBEDDED: [(&str, &str); 2] = [
    (
        "ur5-realsense",
        include_str!("../../pipelines/ur5-realsense.yaml"),
    ),
    ("panda-sim", include_str!("../../pipelines/panda-sim.yaml")),
];

/// One setup, as a pipeline file describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pipeline {
    /// The file format's version; this build reads [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The arm whose joint states and kinematics the recording holds.
    pub robot: RobotName,
    /// The gripper on its flange (TCP offset, sizes, joint mapping).
    pub gripper: GripperName,
    /// Where each stream was recorded.
    #[serde(default)]
    pub topics: Topics,
    /// The TF frame names poses are looked up between.
    #[serde(default)]
    pub frames: Frames,
    /// Time alignment of the streams.
    pub sync: SyncSettings,
    /// Perception's tolerances.
    pub perception: PerceptionSettings,
    /// Replay's thresholds.
    pub replay: ReplaySettings,
}

/// The arms a pipeline file names (`ur5`, `panda`), i.e. [`RobotModel`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotName {
    Ur5,
    Panda,
}

/// The grippers a pipeline file names (`robotiq_2f85`, `panda_hand`), i.e. [`GripperModel`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperName {
    #[serde(rename = "robotiq_2f85")]
    Robotiq2F85,
    PandaHand,
}

/// Recorded topics; the defaults are [`crate::model::names::topics`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Topics {
    /// Colour images (`sensor_msgs/Image` or `CompressedImage`).
    pub color: String,
    /// The colour camera's `CameraInfo`.
    pub color_info: String,
    /// Depth aligned to colour (16UC1 mm, 32FC1 m or compressedDepth).
    pub depth: String,
    /// The aligned depth's `CameraInfo`.
    pub depth_info: String,
    /// The arm's and the gripper's `sensor_msgs/JointState`.
    pub joint_states: String,
    /// Dynamic transforms.
    pub tf: String,
    /// Static transforms (camera and plates).
    pub tf_static: String,
    /// The state machine's `duplo_msgs/ExecutionEvent` (optional in a recording).
    pub event: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            color: topics::COLOR.into(),
            color_info: topics::COLOR_INFO.into(),
            depth: topics::DEPTH.into(),
            depth_info: topics::DEPTH_INFO.into(),
            joint_states: topics::JOINT_STATES.into(),
            tf: topics::TF.into(),
            tf_static: topics::TF_STATIC.into(),
            event: topics::EVENT.into(),
        }
    }
}

/// TF frame names; the defaults are [`crate::model::names::frames`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Frames {
    /// The robot base (z up, table top at z = 0): the frame poses are reported in.
    pub base: String,
    /// The flange; the TCP is `tool0 · flange_from_tcp` of the gripper.
    pub tool0: String,
    /// The colour camera's optical frame (x right, y down, z forward).
    pub camera: String,
    /// The plate the target spec's coordinates are given in.
    pub assembly_plate: String,
    /// The plate loose bricks are picked from.
    pub pick_plate: String,
}

impl Default for Frames {
    fn default() -> Self {
        Frames {
            base: frames::BASE.into(),
            tool0: frames::TOOL0.into(),
            camera: frames::CAMERA.into(),
            assembly_plate: frames::ASSEMBLY_PLATE.into(),
            pick_plate: frames::PICK_PLATE.into(),
        }
    }
}

/// Time alignment: what [`RgbdOptions`] and [`TfOptions`] take besides the topics.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SyncSettings {
    /// [`RgbdOptions::tolerance_ns`]: the largest colour-depth stamp difference of a pair.
    pub rgbd_tolerance_ns: i64,
    /// [`TfOptions::extrapolation_ns`]: how far past a dynamic edge's end samples a lookup
    /// still takes the end sample (0: exact hits only).
    pub tf_extrapolation_ns: i64,
    /// [`RgbdOptions::intrinsics`]: which CameraInfo gives a frame its intrinsics.
    pub intrinsics: IntrinsicsName,
}

/// [`IntrinsicsPolicy`] as a pipeline file writes it (`nearest`, `latest_before`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntrinsicsName {
    Nearest,
    LatestBefore,
}

/// Perception's tolerances (issue 9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionSettings {
    /// Nearest depth (m) taken from a depth image; nearer readings are ignored.
    pub depth_min_m: f64,
    /// Farthest depth (m) taken from a depth image; farther readings are ignored.
    pub depth_max_m: f64,
    /// Largest distance (m) of a point from a plate plane that still counts as on it (RANSAC
    /// inlier threshold).
    pub plane_inlier_m: f64,
    /// RANSAC iterations per plane fit.
    pub plane_ransac_iterations: u32,
    /// Height (m) above a plate plane from which a point belongs to a brick.
    pub brick_min_height_m: f64,
    /// Largest CIE76 colour difference (ΔE*ab, CIELAB) between a region's colour, after
    /// perception's shading and white-balance correction, and a palette colour that still
    /// names the region by that colour.
    pub color_max_delta_e: f64,
    /// Largest difference (m) between a top face's oriented box side and a catalog type's side
    /// that still lets the face be that type.
    pub box_size_tolerance_m: f64,
    /// Length (s) of the window over which a track's poses are fused.
    pub fusion_window_s: f64,
    /// Largest distance (m) between a track's last position and a detection of the same colour
    /// and type that still joins the track (base frame; TCP frame for a held or carried brick).
    pub track_gate_m: f64,
    /// A track not seen for longer than this (s) ends.
    pub track_timeout_s: f64,
    /// How far (m) the TCP's motion must have moved a still brick relative to the TCP before
    /// the brick's own motion decides whether it moves with the TCP (carried) or stands still.
    pub track_carry_motion_m: f64,
}

/// Replay's thresholds (issue 10): the reference benchmark's per-brick test and its matching
/// cost, the frame rate replay perceives at, the still-arm test of phase inference, and every
/// failure label's threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplaySettings {
    /// A brick is placed when its horizontal position error is at most this (m).
    pub placed_xy_m: f64,
    /// … and its vertical position error at most this in magnitude (m) …
    pub placed_dz_m: f64,
    /// … and its yaw error (modulo the type's symmetry) at most this (degrees).
    pub placed_yaw_deg: f64,
    /// Success also needs the carried brick's translation relative to the TCP to drift at most
    /// this much (m) while carried.
    pub slip_xy_m: f64,
    /// … and its rotation relative to the TCP at most this much (degrees).
    pub slip_yaw_deg: f64,
    /// Matching cost scale of the horizontal error (m): cost = xy / this + |dz| / … + yaw / ….
    pub match_xy_scale_m: f64,
    /// Matching cost scale of the vertical error (m).
    pub match_dz_scale_m: f64,
    /// Matching cost scale of the yaw error (degrees).
    pub match_yaw_scale_deg: f64,
    /// Camera frames per second replay perceives (Hz); the others are skipped.
    pub frame_rate_hz: f64,
    /// Largest change of any arm joint between two joint-state samples that still counts as standing still (rad).
    pub still_joint_rad: f64,
    /// Largest change of the opening between two samples that still counts as a still gripper (m).
    pub still_gripper_m: f64,
    /// A closure that ends narrower than this closed on nothing (m).
    pub empty_grasp_m: f64,
    /// A grasp whose TCP is farther than this from the brick's centre along the closing axis is an off-centre closure (m).
    pub grasp_offset_m: f64,
    /// A grasp whose TCP is higher than this above the brick's body centre is a high grasp point (m).
    pub grasp_height_m: f64,
    /// A placed or carried brick tilted more than this (degrees) is tilted.
    pub tilt_deg: f64,
    /// A placed brick whose lowest bottom corner is higher than this above its seat is incompletely inserted (m).
    pub seat_gap_m: f64,
    /// The last assembly placement off its target by more than this horizontally, the ones before it drifting the same way, is an inaccurate stack (m).
    pub stack_offset_m: f64,
    /// A narrowing of the fingers by more than this while carrying is a slip (m).
    pub slip_width_m: f64,
    /// A failed closure farther than this beyond the reach of the brick finally grasped (else from every perceived brick's outline) aimed at no brick (perception error) rather than beside it (missed grasp) (m).
    pub phantom_clearance_m: f64,
    /// A brick of the structure that moved more than this during a press was knocked off (m).
    pub knocked_m: f64,
    /// A step that stands still this long without finishing has timed out (s).
    pub timeout_idle_s: f64,
    /// A connection is accurate when the two bricks' relative position differs from the target's by at most this horizontally (m).
    pub connection_xy_m: f64,
    /// … and at most this vertically (m).
    pub connection_dz_m: f64,
    /// … and turned or tilted by at most this relative to it (degrees).
    pub connection_deg: f64,
}

impl ReplaySettings {
    /// The cost of pairing a realized brick with a target brick: xy / xy scale + |dz| / dz
    /// scale + yaw / yaw scale (the reference benchmark's assignment cost).
    pub fn match_cost(&self, xy_m: f64, dz_m: f64, yaw_deg: f64) -> f64 {
        xy_m / self.match_xy_scale_m
            + dz_m.abs() / self.match_dz_scale_m
            + yaw_deg.abs() / self.match_yaw_scale_deg
    }

    /// The reference benchmark's per-brick test (without the slip condition).
    pub fn is_placed(&self, xy_m: f64, dz_m: f64, yaw_deg: f64) -> bool {
        xy_m <= self.placed_xy_m
            && dz_m.abs() <= self.placed_dz_m
            && yaw_deg.abs() <= self.placed_yaw_deg
    }
}

impl From<RobotName> for RobotModel {
    fn from(r: RobotName) -> Self {
        match r {
            RobotName::Ur5 => RobotModel::Ur5,
            RobotName::Panda => RobotModel::Panda,
        }
    }
}

impl From<GripperName> for GripperModel {
    fn from(g: GripperName) -> Self {
        match g {
            GripperName::Robotiq2F85 => GripperModel::Robotiq2F85,
            GripperName::PandaHand => GripperModel::PandaHand,
        }
    }
}

impl From<IntrinsicsName> for IntrinsicsPolicy {
    fn from(i: IntrinsicsName) -> Self {
        match i {
            IntrinsicsName::Nearest => IntrinsicsPolicy::Nearest,
            IntrinsicsName::LatestBefore => IntrinsicsPolicy::LatestBefore,
        }
    }
}

impl Pipeline {
    /// Parse and validate a pipeline file's text; `origin` (its path, or how it was given)
    /// names it in errors.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Pipeline, PipelineError> {
        let pipeline: Pipeline = parse_yaml(text).map_err(|error| PipelineError::Yaml {
            origin: origin.to_string(),
            error,
        })?;
        pipeline.validate(origin)?;
        Ok(pipeline)
    }

    /// Read, parse and validate the pipeline file at `path`.
    pub fn load(path: &Path) -> Result<Pipeline, PipelineError> {
        let text = crate::error::read_text(path)?;
        Pipeline::from_yaml(&text, &path.display().to_string())
    }

    /// A shipped pipeline by name (`ur5-realsense`, `panda-sim`).
    pub fn embedded(name: &str) -> Result<Pipeline, PipelineError> {
        let (name, text) = EMBEDDED.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            PipelineError::UnknownEmbedded {
                name: name.to_string(),
            }
        })?;
        Pipeline::from_yaml(text, &format!("pipelines/{name}.yaml"))
    }

    /// The shipped pipeline of an arm's reference setup: UR5 → `ur5-realsense`, Panda →
    /// `panda-sim`.
    pub fn for_robot(robot: RobotModel) -> Pipeline {
        let name = match robot {
            RobotModel::Ur5 => "ur5-realsense",
            RobotModel::Panda => "panda-sim",
        };
        // The shipped files are checked by the tests; they parse.
        Pipeline::embedded(name).expect("a shipped pipeline file parses")
    }

    /// The arm.
    pub fn robot_model(&self) -> RobotModel {
        self.robot.into()
    }

    /// The gripper.
    pub fn gripper_model(&self) -> GripperModel {
        self.gripper.into()
    }

    /// RGB-D pairing options: the four camera topics and the `sync` tolerance and policy.
    pub fn rgbd_options(&self) -> RgbdOptions {
        RgbdOptions {
            color_topic: self.topics.color.clone(),
            depth_topic: self.topics.depth.clone(),
            color_info_topic: self.topics.color_info.clone(),
            depth_info_topic: self.topics.depth_info.clone(),
            tolerance_ns: self.sync.rgbd_tolerance_ns,
            intrinsics: self.sync.intrinsics.into(),
        }
    }

    /// TF buffer options: the two TF topics and the extrapolation tolerance.
    pub fn tf_options(&self) -> TfOptions {
        TfOptions {
            extrapolation_ns: self.sync.tf_extrapolation_ns,
            tf_topic: self.topics.tf.clone(),
            tf_static_topic: self.topics.tf_static.clone(),
        }
    }

    /// Apply one `KEY=VALUE` override (`sync.rgbd_tolerance_ns=5000000`): a dotted key, the
    /// value read as a YAML scalar. The result is parsed and validated as a whole file would
    /// be (an unknown key is named with the closest known one); on error `self` is unchanged.
    pub fn apply_set(&mut self, assignment: &str) -> Result<(), PipelineError> {
        let origin = format!("--set {assignment}");
        let bad = |message: String| PipelineError::Set {
            assignment: assignment.to_string(),
            message,
        };
        let (key, value) = assignment
            .split_once('=')
            .filter(|(k, v)| !k.trim().is_empty() && !v.trim().is_empty())
            .ok_or_else(|| bad("expected KEY=VALUE".to_string()))?;
        let value: serde_json::Value =
            parse_yaml(value).map_err(|e| bad(format!("value: {}", e.message)))?;
        let mut tree = serde_json::to_value(&*self).map_err(|e| bad(e.to_string()))?;
        set_dotted(&mut tree, key.trim(), value).map_err(bad)?;
        // JSON is YAML: re-parse the whole tree, so that types and unknown keys are checked
        // exactly as in a file.
        let text = serde_json::to_string_pretty(&tree).map_err(|e| bad(e.to_string()))?;
        let updated: Pipeline = parse_yaml(&text).map_err(|e| bad(e.message))?;
        updated.validate(&origin)?;
        *self = updated;
        Ok(())
    }

    /// Every tolerance positive and finite (the TF extrapolation may be 0), the depth range
    /// ordered, the schema version the one this build reads.
    fn validate(&self, origin: &str) -> Result<(), PipelineError> {
        let invalid = |key: &str, value: String, rule: &'static str| PipelineError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            value,
            rule,
        };
        if self.schema_version != SCHEMA_VERSION {
            return Err(invalid(
                "schema_version",
                self.schema_version.to_string(),
                "this build reads schema_version 1",
            ));
        }
        if self.sync.rgbd_tolerance_ns <= 0 {
            return Err(invalid(
                "sync.rgbd_tolerance_ns",
                self.sync.rgbd_tolerance_ns.to_string(),
                "must be positive",
            ));
        }
        if self.sync.tf_extrapolation_ns < 0 {
            return Err(invalid(
                "sync.tf_extrapolation_ns",
                self.sync.tf_extrapolation_ns.to_string(),
                "must be 0 or positive",
            ));
        }
        if self.perception.plane_ransac_iterations == 0 {
            return Err(invalid(
                "perception.plane_ransac_iterations",
                "0".to_string(),
                "must be positive",
            ));
        }
        for (key, value) in self.positive_reals() {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid(
                    key,
                    value.to_string(),
                    "must be positive and finite",
                ));
            }
        }
        let p = &self.perception;
        if p.depth_min_m >= p.depth_max_m {
            return Err(invalid(
                "perception.depth_max_m",
                p.depth_max_m.to_string(),
                "must be above perception.depth_min_m",
            ));
        }
        Ok(())
    }

    /// The real-valued tolerances and thresholds, by dotted key.
    fn positive_reals(&self) -> [(&'static str, f64); 34] {
        let (p, r) = (&self.perception, &self.replay);
        [
            ("perception.depth_min_m", p.depth_min_m),
            ("perception.depth_max_m", p.depth_max_m),
            ("perception.plane_inlier_m", p.plane_inlier_m),
            ("perception.brick_min_height_m", p.brick_min_height_m),
            ("perception.color_max_delta_e", p.color_max_delta_e),
            ("perception.box_size_tolerance_m", p.box_size_tolerance_m),
            ("perception.fusion_window_s", p.fusion_window_s),
            ("perception.track_gate_m", p.track_gate_m),
            ("perception.track_timeout_s", p.track_timeout_s),
            ("perception.track_carry_motion_m", p.track_carry_motion_m),
            ("replay.placed_xy_m", r.placed_xy_m),
            ("replay.placed_dz_m", r.placed_dz_m),
            ("replay.placed_yaw_deg", r.placed_yaw_deg),
            ("replay.slip_xy_m", r.slip_xy_m),
            ("replay.slip_yaw_deg", r.slip_yaw_deg),
            ("replay.match_xy_scale_m", r.match_xy_scale_m),
            ("replay.match_dz_scale_m", r.match_dz_scale_m),
            ("replay.match_yaw_scale_deg", r.match_yaw_scale_deg),
            ("replay.frame_rate_hz", r.frame_rate_hz),
            ("replay.still_joint_rad", r.still_joint_rad),
            ("replay.still_gripper_m", r.still_gripper_m),
            ("replay.empty_grasp_m", r.empty_grasp_m),
            ("replay.grasp_offset_m", r.grasp_offset_m),
            ("replay.grasp_height_m", r.grasp_height_m),
            ("replay.tilt_deg", r.tilt_deg),
            ("replay.seat_gap_m", r.seat_gap_m),
            ("replay.stack_offset_m", r.stack_offset_m),
            ("replay.slip_width_m", r.slip_width_m),
            ("replay.phantom_clearance_m", r.phantom_clearance_m),
            ("replay.knocked_m", r.knocked_m),
            ("replay.timeout_idle_s", r.timeout_idle_s),
            ("replay.connection_xy_m", r.connection_xy_m),
            ("replay.connection_dz_m", r.connection_dz_m),
            ("replay.connection_deg", r.connection_deg),
        ]
    }
}

/// Put `value` at the dotted `key` of `tree`, adding the key if it is not there (the re-parse
/// then names it as unknown, with the closest known key).
fn set_dotted(
    tree: &mut serde_json::Value,
    key: &str,
    value: serde_json::Value,
) -> Result<(), String> {
    let mut node = tree;
    let mut walked = String::new();
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        if part.is_empty() {
            return Err(format!("empty part in key {key:?}"));
        }
        let serde_json::Value::Object(map) = node else {
            return Err(format!("{walked:?} is a value, not a section"));
        };
        if i + 1 == parts.len() {
            map.insert((*part).to_string(), value);
            return Ok(());
        }
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(part);
        node = map
            .entry((*part).to_string())
            .or_insert_with(|| serde_json::Value::Object(Default::default()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_dotted_adds_replaces_and_refuses_descending_into_a_value() {
        let mut tree = serde_json::json!({"a": {"b": 1}});
        set_dotted(&mut tree, "a.b", 2.into()).unwrap();
        set_dotted(&mut tree, "c.d", 3.into()).unwrap();
        assert_eq!(tree, serde_json::json!({"a": {"b": 2}, "c": {"d": 3}}));
        assert_eq!(
            set_dotted(&mut tree, "a.b.x", 4.into()).unwrap_err(),
            r#""a.b" is a value, not a section"#
        );
        assert_eq!(
            set_dotted(&mut tree, "a..b", 4.into()).unwrap_err(),
            r#"empty part in key "a..b""#
        );
    }

    #[test]
    fn match_cost_and_placed_test_use_the_thresholds() {
        let r = Pipeline::for_robot(RobotModel::Ur5).replay;
        assert!((r.match_cost(0.006, -0.004, 8.0) - 3.0).abs() < 1e-12);
        assert!(r.is_placed(0.006, -0.004, 8.0));
        assert!(!r.is_placed(0.0061, 0.0, 0.0));
        assert!(!r.is_placed(0.0, 0.0041, 0.0));
        assert!(!r.is_placed(0.0, 0.0, -8.1));
    }

    #[test]
    fn the_names_map_onto_the_robot_models() {
        assert_eq!(RobotModel::from(RobotName::Panda), RobotModel::Panda);
        assert_eq!(
            GripperModel::from(GripperName::Robotiq2F85).name(),
            "robotiq_2f85"
        );
        let p = Pipeline::for_robot(RobotModel::Panda);
        assert_eq!(p.gripper_model(), RobotModel::Panda.gripper());
    }
}
