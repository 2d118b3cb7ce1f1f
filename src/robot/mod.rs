//! Robot models: kinematics of the two arms of the reference setups and their grippers.
//!
//! This module owns
//! - [`ur5`]: the UR5 (CB3) forward kinematics `base_from_tool0` from the official DH table and
//!   the closed-form inverse kinematics with all (up to 8) solutions;
//! - [`panda`]: the Franka Emika Panda forward kinematics (Franka's modified DH table, flange,
//!   Franka Hand TCP between the fingertips), its geometric Jacobian and a damped-least-squares
//!   numeric inverse kinematics seeded from the previous configuration;
//! - [`Robot`]: the small trait both implement (ROS joint names, joint limits, joint-state
//!   rate, `fk`, `ik`), and [`RobotModel`], the enum a pipeline file names;
//! - [`gripper`]: the Robotiq 2F-85 and the Panda hand (opening ↔ ROS joint positions,
//!   closing on an object or on nothing, TCP offsets, body sizes);
//! - [`body`]: each arm's links as simple solids (cylinders, capsules, boxes) on its
//!   forward-kinematics link frames, for drawing the arm;
//! - [`trajectory`]: Cartesian straight-line motions between TCP poses, sampled at the
//!   joint-state rate and turned into joint trajectories by IK; joint-space moves; phases
//!   chained on one clock.
//!
//! Replay uses `fk` (joint states → TCP pose, gripper joint → width); synth uses `ik` and
//! [`trajectory`]. Everything here is pure math: no I/O, no clock.
//!
//! Units are SI (metres, radians, seconds); poses are `Isometry3<f64>` named
//! `frame_from_frame` (`base_from_tool0` maps tool0 coordinates into the base frame). Bad input
//! (wrong joint count, NaN, unreachable pose) gives a [`RobotError`], never a panic or NaN.
//!
//! ```
//! use duplo_batch::robot::{Robot, RobotModel};
//!
//! let ur5 = RobotModel::Ur5.robot();
//! let q_rad = [0.1, -1.2, 1.4, -1.7, -1.57, 0.3];
//! let base_from_tcp = ur5.fk(&q_rad).unwrap();
//! let q_back = ur5.ik(&base_from_tcp, &q_rad).unwrap();
//! assert!(q_back.iter().zip(&q_rad).all(|(a, b)| (a - b).abs() < 1e-9));
//! ```

pub mod body;
pub mod gripper;
pub mod panda;
pub mod trajectory;
pub mod ur5;

mod dh;

use nalgebra::{Isometry3, Vector6};
use thiserror::Error;

pub use crate::model::pose::{pose_distance, pose_is_finite};
pub use gripper::GripperModel;
pub use panda::{Panda, PandaIkConfig};
pub use trajectory::{
    JointSample, JointTrajectory, LinearMotionConfig, TimeScaling, cartesian_path, joint_motion,
    linear_motion,
};
pub use ur5::Ur5;

/// Errors of the robot stage.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotError {
    #[error("{robot}: expected {expected} joint values, got {got}")]
    JointCount {
        robot: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{robot}: joint {joint} is not finite ({value})")]
    NonFiniteJoint {
        robot: &'static str,
        joint: &'static str,
        value: f64,
    },
    #[error("{robot}: joint {joint} = {value_rad} rad is outside [{lower_rad}, {upper_rad}]")]
    JointOutOfLimits {
        robot: &'static str,
        joint: &'static str,
        value_rad: f64,
        lower_rad: f64,
        upper_rad: f64,
    },
    #[error("{robot}: joint {joint} missing from the joint state")]
    MissingJoint {
        robot: &'static str,
        joint: &'static str,
    },
    #[error("joint state has {names} names but {positions} positions")]
    JointStateLength { names: usize, positions: usize },
    #[error("pose is not finite")]
    NonFinitePose,
    /// No joint configuration reaches the pose (out of reach, or singular); `distance_m` is the
    /// pose's distance from the base z axis, `reach_m` the arm's [`Robot::reach_m`].
    #[error(
        "{robot}: no inverse-kinematics solution {distance_m:.3} m from the base axis \
         (reach {reach_m:.3} m)"
    )]
    Unreachable {
        robot: &'static str,
        distance_m: f64,
        reach_m: f64,
    },
    #[error(
        "{robot}: inverse kinematics did not converge in {iterations} iterations \
         (residual {position_error_m:.3e} m, {orientation_error_rad:.3e} rad) \
         {distance_m:.3} m from the base axis (reach {reach_m:.3} m)"
    )]
    IkNotConverged {
        robot: &'static str,
        iterations: usize,
        position_error_m: f64,
        orientation_error_rad: f64,
        distance_m: f64,
        reach_m: f64,
    },
    #[error("{gripper}: opening {opening_m} m outside [0, {max_opening_m}] m")]
    OpeningOutOfRange {
        gripper: &'static str,
        opening_m: f64,
        max_opening_m: f64,
    },
    #[error("{gripper}: joint {joint} = {value} outside [{lower}, {upper}]")]
    GripperJointOutOfRange {
        gripper: &'static str,
        joint: &'static str,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error("{gripper}: object width {width_m} m does not fit the {max_opening_m} m opening")]
    ObjectTooWide {
        gripper: &'static str,
        width_m: f64,
        max_opening_m: f64,
    },
    #[error("motion needs {samples} samples in one segment, more than {max_samples}")]
    TooManySamples { samples: f64, max_samples: usize },
    #[error("next trajectory starts {gap_rad} rad away from where this one ends")]
    TrajectorySeam { gap_rad: f64 },
    #[error("invalid motion parameter {name} = {value}")]
    InvalidMotionParameter { name: &'static str, value: f64 },
    /// IK failed at one sample of a Cartesian path. The cause is part of the message (not a
    /// `source`), so that a printed error chain says it once.
    #[error("trajectory sample {sample} (t = {time_s:.4} s): {cause}")]
    TrajectoryIk {
        sample: usize,
        time_s: f64,
        cause: Box<RobotError>,
    },
    #[error(
        "trajectory sample {sample} (t = {time_s:.4} s): joint {joint} jumps {step_rad:.4} rad \
         (limit {max_step_rad:.4} rad)"
    )]
    JointJump {
        sample: usize,
        time_s: f64,
        joint: &'static str,
        step_rad: f64,
        max_step_rad: f64,
    },
}

/// The closed interval a joint may take, in radians (metres for a prismatic joint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    pub lower: f64,
    pub upper: f64,
}

impl JointLimit {
    pub const fn new(lower: f64, upper: f64) -> Self {
        JointLimit { lower, upper }
    }

    pub fn contains(&self, value: f64) -> bool {
        value >= self.lower && value <= self.upper
    }

    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.lower, self.upper)
    }
}

/// What replay and synth need from an arm. `q_rad` is in the order of [`Robot::joint_names`].
pub trait Robot {
    /// Short model name (`ur5`, `panda`).
    fn name(&self) -> &'static str;
    /// The standard ROS joint names, in the order of every joint vector.
    fn joint_names(&self) -> &'static [&'static str];
    /// Joint limits in radians, one per joint.
    fn joint_limits_rad(&self) -> &'static [JointLimit];
    /// A standard start configuration: tool pointing down in front of the base, away from
    /// singularities and limits (UR5: [`ur5::UR5_HOME_RAD`]; Panda: "ready").
    fn home_rad(&self) -> &'static [f64];
    /// Rate of the recorded `/joint_states` (Hz).
    fn joint_state_rate_hz(&self) -> f64;
    /// The maker's published reach (m): how far from the base axis the arm gets, stretched out.
    fn reach_m(&self) -> f64;
    /// Forward kinematics: joint values → `base_from_tcp`. The TCP is `tool0` for the UR5 (unless
    /// a tool offset is set) and the point between the Franka Hand's fingertips for the Panda.
    fn fk(&self, q_rad: &[f64]) -> Result<Isometry3<f64>, RobotError>;
    /// Inverse kinematics: the configuration reaching `base_from_tcp` nearest to (or, for a
    /// numeric solver, found from) `seed_rad`. Use `.ok()` where only the `Option` matters.
    fn ik(&self, base_from_tcp: &Isometry3<f64>, seed_rad: &[f64]) -> Result<Vec<f64>, RobotError>;

    /// Number of joints.
    fn dof(&self) -> usize {
        self.joint_names().len()
    }
}

/// The arms a pipeline file may name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotModel {
    Ur5,
    Panda,
}

impl RobotModel {
    /// `ur5` or `panda` (case-insensitive); `None` for anything else.
    pub fn from_name(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "ur5" => Some(RobotModel::Ur5),
            "panda" => Some(RobotModel::Panda),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            RobotModel::Ur5 => "ur5",
            RobotModel::Panda => "panda",
        }
    }

    /// The arm with its default tool (UR5: tool0; Panda: Franka Hand TCP).
    pub fn robot(self) -> Box<dyn Robot + Send + Sync> {
        match self {
            RobotModel::Ur5 => Box::new(Ur5::default()),
            RobotModel::Panda => Box::new(Panda::default()),
        }
    }

    /// The gripper of the reference setup of this arm.
    pub fn gripper(self) -> GripperModel {
        match self {
            RobotModel::Ur5 => GripperModel::Robotiq2F85,
            RobotModel::Panda => GripperModel::PandaHand,
        }
    }
}

/// Picks `joint_names` out of a `/joint_states` message by name, in the given order (ROS does
/// not promise any order, and the message also carries the gripper's joints). `robot` names the
/// model in errors.
pub fn joint_values_by_name<S: AsRef<str>>(
    robot: &'static str,
    joint_names: &'static [&'static str],
    names: &[S],
    positions: &[f64],
) -> Result<Vec<f64>, RobotError> {
    if names.len() != positions.len() {
        return Err(RobotError::JointStateLength {
            names: names.len(),
            positions: positions.len(),
        });
    }
    joint_names
        .iter()
        .map(|&joint| {
            names
                .iter()
                .position(|n| n.as_ref() == joint)
                .map(|i| positions[i])
                .ok_or(RobotError::MissingJoint { robot, joint })
        })
        .collect()
}

/// Forward kinematics from a `/joint_states` message: `base_from_tcp`.
pub fn fk_from_joint_state<S: AsRef<str>>(
    robot: &dyn Robot,
    names: &[S],
    positions: &[f64],
) -> Result<Isometry3<f64>, RobotError> {
    let q = joint_values_by_name(robot.name(), robot.joint_names(), names, positions)?;
    robot.fk(&q)
}

/// Wraps an angle into `[-π, π)`.
pub fn wrap_to_pi(angle_rad: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (angle_rad + PI).rem_euclid(TAU) - PI
}

/// The 6-D error twist that moves `current` onto `target`, both in the base frame: position
/// difference (m) then rotation vector (rad) of `target · current⁻¹`.
pub(crate) fn pose_error_twist(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Distance of a pose's origin from the base z axis (m).
pub fn axis_distance_m(base_from_pose: &Isometry3<f64>) -> f64 {
    base_from_pose
        .translation
        .x
        .hypot(base_from_pose.translation.y)
}

/// Checks length and finiteness of a joint vector against a robot's joint names.
pub(crate) fn check_joints(
    robot: &'static str,
    joint_names: &'static [&'static str],
    q: &[f64],
) -> Result<(), RobotError> {
    if q.len() != joint_names.len() {
        return Err(RobotError::JointCount {
            robot,
            expected: joint_names.len(),
            got: q.len(),
        });
    }
    match q.iter().zip(joint_names).find(|(v, _)| !v.is_finite()) {
        Some((&value, &joint)) => Err(RobotError::NonFiniteJoint {
            robot,
            joint,
            value,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_to_pi_maps_into_half_open_interval() {
        assert!((wrap_to_pi(3.0 * PI) + PI).abs() < 1e-12);
        assert!((wrap_to_pi(-0.5) + 0.5).abs() < 1e-15);
        assert!((wrap_to_pi(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
        assert!(wrap_to_pi(f64::NAN).is_nan());
    }

    #[test]
    fn check_joints_rejects_count_and_nan() {
        const NAMES: &[&str] = &["a", "b"];
        assert!(check_joints("x", NAMES, &[0.0, 1.0]).is_ok());
        assert!(matches!(
            check_joints("x", NAMES, &[0.0]),
            Err(RobotError::JointCount {
                expected: 2,
                got: 1,
                ..
            })
        ));
        assert!(matches!(
            check_joints("x", NAMES, &[0.0, f64::NAN]),
            Err(RobotError::NonFiniteJoint { joint: "b", .. })
        ));
    }

    #[test]
    fn joint_state_is_read_by_name_in_any_order() {
        let robot = RobotModel::Ur5.robot();
        let q = [0.1, -1.2, 1.4, -1.7, -1.57, 0.3];
        let mut names: Vec<&str> = robot.joint_names().to_vec();
        let mut positions = q.to_vec();
        names.reverse();
        positions.reverse();
        names.push("finger_joint");
        positions.push(0.4);
        let pose = fk_from_joint_state(robot.as_ref(), &names, &positions).unwrap();
        let (dp, dr) = pose_distance(&pose, &robot.fk(&q).unwrap());
        assert!(dp == 0.0 && dr < 1e-15);
        assert_eq!(
            fk_from_joint_state(robot.as_ref(), &names[1..], &positions[1..]),
            Err(RobotError::MissingJoint {
                robot: "ur5",
                joint: "wrist_3_joint"
            })
        );
        assert_eq!(
            fk_from_joint_state(robot.as_ref(), &names, &positions[1..]),
            Err(RobotError::JointStateLength {
                names: 7,
                positions: 6
            })
        );
    }

    #[test]
    fn robot_model_names_round_trip() {
        for model in [RobotModel::Ur5, RobotModel::Panda] {
            assert_eq!(RobotModel::from_name(model.name()), Some(model));
            assert_eq!(model.robot().name(), model.name());
        }
        assert_eq!(RobotModel::from_name("UR5"), Some(RobotModel::Ur5));
        assert_eq!(RobotModel::from_name("kuka"), None);
        assert_eq!(RobotModel::Ur5.robot().joint_state_rate_hz(), 125.0);
        for model in [RobotModel::Ur5, RobotModel::Panda] {
            let robot = model.robot();
            let home = robot.fk(robot.home_rad()).unwrap();
            let z_tool = home.rotation * nalgebra::Vector3::z();
            assert!(z_tool.z < -0.99, "{}: tool not pointing down", robot.name());
            for (v, limit) in robot.home_rad().iter().zip(robot.joint_limits_rad()) {
                assert!(limit.contains(*v));
            }
        }
        assert_eq!(RobotModel::Panda.robot().joint_state_rate_hz(), 250.0);
    }
}
