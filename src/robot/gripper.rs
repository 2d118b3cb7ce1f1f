//! Gripper models: opening width ↔ the ROS joint positions a `/joint_states` message carries,
//! and where the fingers stop when they close.
//!
//! - **Robotiq 2F-85**: 0–0.085 m between the fingertip pads; one ROS joint `finger_joint`
//!   (`robotiq_description`), 0 rad fully open to 0.8 rad fully closed. The real linkage is a
//!   four-bar, not linear; this crate uses the linear map
//!   `finger_joint_rad = 0.8 · (1 − opening_m / 0.085)`, and its inverse, both here and in
//!   every recording it writes, so replay recovers the opening exactly.
//! - **Franka Hand**: 0–0.08 m; two prismatic joints `panda_finger_joint1/2`, each 0–0.04 m,
//!   each carrying half the opening (the real hand moves them together).
//!
//! Closing on an object of width w stops at `w − compliance` (the pads squeeze a little;
//! [`DEFAULT_GRASP_COMPLIANCE_M`] by default); closing on nothing closes fully (0 m).

use super::trajectory::MAX_SAMPLES_PER_SEGMENT;
use super::{RobotError, joint_values_by_name};

/// Robotiq 2F-85 stroke (m).
pub const ROBOTIQ_2F85_MAX_OPENING_M: f64 = 0.085;
/// `finger_joint` at full closure (rad).
pub const ROBOTIQ_2F85_FINGER_JOINT_CLOSED_RAD: f64 = 0.8;
/// Franka Hand stroke (m).
pub const PANDA_HAND_MAX_OPENING_M: f64 = 0.08;
/// How far the pads squeeze into a grasped object (m).
pub const DEFAULT_GRASP_COMPLIANCE_M: f64 = 0.0005;

/// Tolerance on joint values read back from a recording (rounding in the writer).
const JOINT_READ_SLACK: f64 = 1e-9;

/// The grippers of the reference setups.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GripperModel {
    /// Robotiq 2F-85 on the UR5.
    Robotiq2F85,
    /// Franka Hand on the Panda.
    PandaHand,
}

impl GripperModel {
    pub fn name(self) -> &'static str {
        match self {
            GripperModel::Robotiq2F85 => "robotiq_2f85",
            GripperModel::PandaHand => "panda_hand",
        }
    }

    /// Largest opening (m).
    pub fn max_opening_m(self) -> f64 {
        match self {
            GripperModel::Robotiq2F85 => ROBOTIQ_2F85_MAX_OPENING_M,
            GripperModel::PandaHand => PANDA_HAND_MAX_OPENING_M,
        }
    }

    /// ROS joint names in `/joint_states`.
    pub fn joint_names(self) -> &'static [&'static str] {
        match self {
            GripperModel::Robotiq2F85 => &["finger_joint"],
            GripperModel::PandaHand => &["panda_finger_joint1", "panda_finger_joint2"],
        }
    }

    fn check_opening(self, opening_m: f64) -> Result<(), RobotError> {
        if opening_m.is_finite() && (0.0..=self.max_opening_m()).contains(&opening_m) {
            Ok(())
        } else {
            Err(RobotError::OpeningOutOfRange {
                gripper: self.name(),
                opening_m,
                max_opening_m: self.max_opening_m(),
            })
        }
    }

    /// Joint positions (rad for the 2F-85, m for the hand) at `opening_m`.
    pub fn joint_positions(self, opening_m: f64) -> Result<Vec<f64>, RobotError> {
        self.check_opening(opening_m)?;
        Ok(match self {
            GripperModel::Robotiq2F85 => vec![
                ROBOTIQ_2F85_FINGER_JOINT_CLOSED_RAD
                    * (1.0 - opening_m / ROBOTIQ_2F85_MAX_OPENING_M),
            ],
            GripperModel::PandaHand => vec![opening_m / 2.0, opening_m / 2.0],
        })
    }

    /// The joint range of each joint, as `(lower, upper)`.
    fn joint_range(self) -> (f64, f64) {
        match self {
            GripperModel::Robotiq2F85 => (0.0, ROBOTIQ_2F85_FINGER_JOINT_CLOSED_RAD),
            GripperModel::PandaHand => (0.0, PANDA_HAND_MAX_OPENING_M / 2.0),
        }
    }

    fn check_joint_values(self, positions: &[f64]) -> Result<(), RobotError> {
        let names = self.joint_names();
        if positions.len() != names.len() {
            return Err(RobotError::JointCount {
                robot: self.name(),
                expected: names.len(),
                got: positions.len(),
            });
        }
        let (lower, upper) = self.joint_range();
        for (&value, &joint) in positions.iter().zip(names) {
            let inside = value >= lower - JOINT_READ_SLACK && value <= upper + JOINT_READ_SLACK;
            if !value.is_finite() || !inside {
                return Err(RobotError::GripperJointOutOfRange {
                    gripper: self.name(),
                    joint,
                    value,
                    lower,
                    upper,
                });
            }
        }
        Ok(())
    }

    /// Opening (m) from the joint positions of a `/joint_states` message, in the order of
    /// [`GripperModel::joint_names`]. The hand's opening is the sum of its two fingers.
    pub fn opening_from_joint_positions(self, positions: &[f64]) -> Result<f64, RobotError> {
        self.check_joint_values(positions)?;
        let opening_m = match self {
            GripperModel::Robotiq2F85 => {
                ROBOTIQ_2F85_MAX_OPENING_M
                    * (1.0 - positions[0] / ROBOTIQ_2F85_FINGER_JOINT_CLOSED_RAD)
            }
            GripperModel::PandaHand => positions[0] + positions[1],
        };
        Ok(opening_m.clamp(0.0, self.max_opening_m()))
    }

    /// Opening (m) from a whole `/joint_states` message, its joints picked by name.
    pub fn opening_from_joint_state<S: AsRef<str>>(
        self,
        names: &[S],
        positions: &[f64],
    ) -> Result<f64, RobotError> {
        let values = joint_values_by_name(self.name(), self.joint_names(), names, positions)?;
        self.opening_from_joint_positions(&values)
    }

    /// Where the fingers stop when closing: on an object of width `object_width_m`, at the
    /// width minus `compliance_m` (never below 0); on nothing (`None`), fully closed.
    /// An object wider than the stroke cannot be grasped.
    pub fn closed_opening_m(
        self,
        object_width_m: Option<f64>,
        compliance_m: f64,
    ) -> Result<f64, RobotError> {
        if !compliance_m.is_finite() || compliance_m < 0.0 {
            return Err(RobotError::InvalidMotionParameter {
                name: "compliance_m",
                value: compliance_m,
            });
        }
        let Some(width_m) = object_width_m else {
            return Ok(0.0);
        };
        if !width_m.is_finite() || width_m < 0.0 || width_m > self.max_opening_m() {
            return Err(RobotError::ObjectTooWide {
                gripper: self.name(),
                width_m,
                max_opening_m: self.max_opening_m(),
            });
        }
        Ok((width_m - compliance_m).max(0.0))
    }

    /// Openings sampled at `rate_hz` while the fingers move from `from_m` to `to_m` at
    /// `speed_mps`, both ends included (at least the two ends).
    pub fn opening_profile_m(
        self,
        from_m: f64,
        to_m: f64,
        speed_mps: f64,
        rate_hz: f64,
    ) -> Result<Vec<f64>, RobotError> {
        self.check_opening(from_m)?;
        self.check_opening(to_m)?;
        for (name, value) in [("speed_mps", speed_mps), ("rate_hz", rate_hz)] {
            if !value.is_finite() || value <= 0.0 {
                return Err(RobotError::InvalidMotionParameter { name, value });
            }
        }
        let duration_s = (to_m - from_m).abs() / speed_mps;
        let steps_f64 = (duration_s * rate_hz).ceil().max(1.0);
        if steps_f64 > MAX_SAMPLES_PER_SEGMENT as f64 {
            return Err(RobotError::TooManySamples {
                samples: steps_f64,
                max_samples: MAX_SAMPLES_PER_SEGMENT,
            });
        }
        let steps = steps_f64 as usize;
        Ok((0..=steps)
            .map(|k| from_m + (to_m - from_m) * (k as f64 / steps as f64))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robotiq_mapping_is_linear_and_inverts() {
        let g = GripperModel::Robotiq2F85;
        assert_eq!(g.joint_positions(0.085).unwrap(), vec![0.0]);
        assert!((g.joint_positions(0.0).unwrap()[0] - 0.8).abs() < 1e-15);
        assert!((g.joint_positions(0.0425).unwrap()[0] - 0.4).abs() < 1e-15);
        for opening in [0.0, 0.01, 0.0318, 0.064, 0.085] {
            let q = g.joint_positions(opening).unwrap();
            assert!((g.opening_from_joint_positions(&q).unwrap() - opening).abs() < 1e-15);
        }
    }

    #[test]
    fn panda_hand_splits_opening_between_fingers() {
        let g = GripperModel::PandaHand;
        assert_eq!(g.joint_positions(0.08).unwrap(), vec![0.04, 0.04]);
        assert_eq!(
            g.opening_from_joint_positions(&[0.01, 0.015]).unwrap(),
            0.025
        );
        assert!(g.joint_positions(0.081).is_err());
        assert!(g.opening_from_joint_positions(&[0.05, 0.0]).is_err());
        assert!(g.opening_from_joint_positions(&[0.01]).is_err());
    }

    #[test]
    fn opening_is_read_from_a_full_joint_state() {
        let names = ["panda_joint1", "panda_finger_joint2", "panda_finger_joint1"];
        let opening = GripperModel::PandaHand
            .opening_from_joint_state(&names, &[0.3, 0.012, 0.01])
            .unwrap();
        assert!((opening - 0.022).abs() < 1e-15);
        assert!(matches!(
            GripperModel::Robotiq2F85.opening_from_joint_state(&names, &[0.3, 0.012, 0.01]),
            Err(RobotError::MissingJoint {
                joint: "finger_joint",
                ..
            })
        ));
    }

    #[test]
    fn closing_stops_at_object_or_closes_fully() {
        let g = GripperModel::Robotiq2F85;
        // A Duplo 2x2 brick is 0.0318 m wide.
        let on_brick = g.closed_opening_m(Some(0.0318), 0.0005).unwrap();
        assert!((on_brick - 0.0313).abs() < 1e-15);
        assert_eq!(g.closed_opening_m(None, 0.0005).unwrap(), 0.0);
        assert_eq!(g.closed_opening_m(Some(0.0002), 0.0005).unwrap(), 0.0);
        assert!(matches!(
            GripperModel::PandaHand.closed_opening_m(Some(0.0635), 0.0005),
            Ok(w) if (w - 0.063).abs() < 1e-15
        ));
        assert!(
            GripperModel::PandaHand
                .closed_opening_m(Some(0.09), 0.0005)
                .is_err()
        );
        assert!(g.closed_opening_m(Some(f64::NAN), 0.0005).is_err());
        assert!(g.closed_opening_m(Some(0.03), -1.0).is_err());
    }

    #[test]
    fn bad_values_are_errors_not_panics() {
        for g in [GripperModel::Robotiq2F85, GripperModel::PandaHand] {
            assert!(g.joint_positions(f64::NAN).is_err());
            assert!(g.joint_positions(-0.001).is_err());
            let nans = vec![f64::NAN; g.joint_names().len()];
            assert!(g.opening_from_joint_positions(&nans).is_err());
        }
    }

    #[test]
    fn opening_profile_respects_speed() {
        let g = GripperModel::Robotiq2F85;
        let profile = g.opening_profile_m(0.085, 0.0313, 0.05, 125.0).unwrap();
        assert_eq!(profile.first(), Some(&0.085));
        assert!((profile.last().unwrap() - 0.0313).abs() < 1e-15);
        for pair in profile.windows(2) {
            assert!((pair[1] - pair[0]).abs() <= 0.05 / 125.0 + 1e-15);
        }
        assert!(g.opening_profile_m(0.085, 0.0, 0.0, 125.0).is_err());
        assert!(matches!(
            g.opening_profile_m(0.085, 0.0, 1e-300, 125.0),
            Err(RobotError::TooManySamples { .. })
        ));
    }
}
