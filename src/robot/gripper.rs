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
//!
//! This module also owns where each gripper's TCP sits on the flange
//! ([`GripperModel::flange_from_tcp`]: the 2F-85's [`ROBOTIQ_2F85_TCP_OFFSET_M`] along the flange
//! z, the hand's [`super::panda::flange_from_hand_tcp`]) and the body sizes of each gripper
//! ([`GripperDims`], [`GripperModel::dims`]) that a renderer draws.

use nalgebra::Isometry3;

use super::trajectory::MAX_SAMPLES_PER_SEGMENT;
use super::{RobotError, joint_values_by_name, panda};

/// Robotiq 2F-85 stroke (m).
pub const ROBOTIQ_2F85_MAX_OPENING_M: f64 = 0.085;
/// `finger_joint` at full closure (rad).
pub const ROBOTIQ_2F85_FINGER_JOINT_CLOSED_RAD: f64 = 0.8;
/// Franka Hand stroke (m).
pub const PANDA_HAND_MAX_OPENING_M: f64 = 0.08;
/// How far the pads squeeze into a grasped object (m).
pub const DEFAULT_GRASP_COMPLIANCE_M: f64 = 0.0005;

/// Robotiq 2F-85 on a UR5: the TCP between the fingertip pads, this far along tool0's z (m).
pub const ROBOTIQ_2F85_TCP_OFFSET_M: f64 = 0.15;
/// Half the distance between the 2F-85's two finger-linkage pivots on the palm (m).
pub const ROBOTIQ_2F85_PIVOT_HALF_SPAN_M: f64 = 0.03;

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

/// Gripper body sizes (m) in the TCP frame (z the approach direction, y the closing axis, the
/// origin between the fingertip pads, halfway up the pads), and the colours the camera sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperDims {
    /// Finger (pad) width along TCP x.
    pub finger_width_m: f64,
    /// Finger thickness along TCP y (outwards from the pad face).
    pub finger_thickness_m: f64,
    /// Fingertip: TCP z of the finger's lower end (the pad reaches this far past the TCP).
    pub finger_tip_z_m: f64,
    /// TCP z of the pad's upper end; above it a linkage (the 2F-85) or the finger's body (the
    /// hand) runs up to the palm.
    pub pad_top_z_m: f64,
    /// Where the finger linkage meets the palm: its half span along TCP y, `None` for fingers
    /// that slide straight (the hand's prismatic fingers hang straight above their pads).
    pub linkage_pivot_half_span_m: Option<f64>,
    /// TCP z where the fingers meet the palm (negative: above the TCP).
    pub palm_bottom_z_m: f64,
    /// TCP z of the palm's top, where the flange starts.
    pub palm_top_z_m: f64,
    pub palm_size_m: [f64; 2],
    pub flange_radius_m: f64,
    /// TCP z of the flange face (robot side): minus the TCP offset.
    pub flange_z_m: f64,
    pub finger_rgb: [u8; 3],
    pub palm_rgb: [u8; 3],
    pub flange_rgb: [u8; 3],
}

impl GripperModel {
    /// `flange_from_tcp` (`tool0_from_tcp` on the UR5) of this gripper mounted on its arm.
    pub fn flange_from_tcp(self) -> Isometry3<f64> {
        match self {
            GripperModel::Robotiq2F85 => {
                Isometry3::translation(0.0, 0.0, ROBOTIQ_2F85_TCP_OFFSET_M)
            }
            GripperModel::PandaHand => panda::flange_from_hand_tcp(),
        }
    }

    /// Body sizes after the data sheets (rounded): pads 40 mm long centred on the TCP; the
    /// 2F-85's TCP [`ROBOTIQ_2F85_TCP_OFFSET_M`] from the flange, the hand's
    /// [`panda::PANDA_HAND_TCP_D_M`].
    pub fn dims(self) -> GripperDims {
        match self {
            GripperModel::Robotiq2F85 => GripperDims {
                finger_width_m: 0.022,
                finger_thickness_m: 0.008,
                finger_tip_z_m: 0.02,
                pad_top_z_m: -0.02,
                linkage_pivot_half_span_m: Some(ROBOTIQ_2F85_PIVOT_HALF_SPAN_M),
                palm_bottom_z_m: -0.06,
                palm_top_z_m: -0.14,
                palm_size_m: [0.075, 0.13],
                flange_radius_m: 0.0375,
                flange_z_m: -ROBOTIQ_2F85_TCP_OFFSET_M,
                finger_rgb: [30, 30, 34],
                palm_rgb: [55, 55, 60],
                flange_rgb: [150, 150, 155],
            },
            GripperModel::PandaHand => GripperDims {
                finger_width_m: 0.02,
                finger_thickness_m: 0.008,
                finger_tip_z_m: 0.02,
                pad_top_z_m: -0.02,
                linkage_pivot_half_span_m: None,
                palm_bottom_z_m: -0.045,
                palm_top_z_m: -0.0934,
                palm_size_m: [0.06, 0.2],
                flange_radius_m: 0.0315,
                flange_z_m: -panda::PANDA_HAND_TCP_D_M,
                finger_rgb: [70, 70, 75],
                palm_rgb: [228, 228, 224],
                flange_rgb: [150, 150, 155],
            },
        }
    }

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
    fn the_flange_sits_at_the_tcp_offset_above_the_tcp() {
        for g in [GripperModel::Robotiq2F85, GripperModel::PandaHand] {
            let d = g.dims();
            let offset = g.flange_from_tcp().translation.vector.norm();
            assert!((offset + d.flange_z_m).abs() < 1e-15, "{g:?}");
            assert!(d.palm_top_z_m < d.palm_bottom_z_m && d.palm_bottom_z_m < d.pad_top_z_m);
            assert!(d.pad_top_z_m < 0.0 && d.finger_tip_z_m > 0.0);
        }
        assert_eq!(
            GripperModel::Robotiq2F85.flange_from_tcp(),
            Isometry3::translation(0.0, 0.0, 0.15)
        );
    }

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
