//! Execution profiles: how fast the simulated robot moves in each phase (`sim`, or the slower,
//! safety-limited `real`), how long planning and perception take, how often it retries; and the
//! campaign profiles (`real-ur5`, `sim-panda`) that add a robot and fault rates.
//!
//! The figures follow the reference setups: a UR5 under a collaborative safety configuration
//! (free-space TCP speed 0.25 m/s, contact 1–2 cm/s, ~1.5 s per perception) and the simulated
//! Panda of the reference system (twice as fast, perception ~0.4 s).

use crate::robot::RobotModel;

use super::SynthError;
use super::fault::{FaultMode, FaultRate};

/// Speeds and durations of one execution profile.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionProfile {
    /// `sim` or `real`.
    pub name: &'static str,
    /// Peak TCP speed in free space (PREGRASP, PREPLACE) (m/s).
    pub free_speed_mps: f64,
    /// Peak joint speed in free space (rad/s).
    pub free_joint_speed_radps: f64,
    /// Peak TCP speed near contact (descents, lifts, retreat) (m/s).
    pub contact_speed_mps: f64,
    /// Finger speed (m/s, change of opening).
    pub gripper_speed_mps: f64,
    /// Planning time: fixed part plus per brick (s).
    pub plan_base_s: f64,
    pub plan_per_brick_s: f64,
    /// Perception before each step (s).
    pub perceive_s: f64,
    /// Settle time after GRASP and RELEASE (s).
    pub settle_s: f64,
    /// Height of the hover poses above grasp and place (m).
    pub hover_m: f64,
    /// Local retries after a failed grasp before the step fails.
    pub max_retries: u32,
}

impl MotionProfile {
    pub fn sim() -> MotionProfile {
        MotionProfile {
            name: "sim",
            free_speed_mps: 0.5,
            free_joint_speed_radps: 1.5,
            contact_speed_mps: 0.12,
            gripper_speed_mps: 0.15,
            plan_base_s: 0.4,
            plan_per_brick_s: 0.05,
            perceive_s: 0.4,
            settle_s: 0.1,
            hover_m: 0.06,
            max_retries: 3,
        }
    }

    pub fn real() -> MotionProfile {
        MotionProfile {
            name: "real",
            free_speed_mps: 0.25,
            free_joint_speed_radps: 0.8,
            contact_speed_mps: 0.04,
            gripper_speed_mps: 0.06,
            plan_base_s: 1.5,
            plan_per_brick_s: 0.2,
            perceive_s: 1.5,
            settle_s: 0.3,
            hover_m: 0.06,
            max_retries: 2,
        }
    }

    pub fn from_name(name: &str) -> Result<MotionProfile, SynthError> {
        match name {
            "sim" => Ok(MotionProfile::sim()),
            "real" => Ok(MotionProfile::real()),
            other => Err(SynthError::Config(format!(
                "unknown profile {other:?} (sim or real)"
            ))),
        }
    }
}

/// A campaign profile: robot, motion profile and the fault rates of its setup.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignProfile {
    pub name: &'static str,
    pub robot: RobotModel,
    pub motion: MotionProfile,
    pub rates: Vec<FaultRate>,
}

fn rate(mode: FaultMode, per_step: f64, magnitude: (f64, f64)) -> FaultRate {
    FaultRate {
        mode,
        per_step,
        magnitude,
    }
}

impl CampaignProfile {
    /// The real UR5 + RealSense + Robotiq setup: the reference error analysis's four modes are
    /// common (about one step in four has a fault).
    pub fn real_ur5() -> CampaignProfile {
        CampaignProfile {
            name: "real-ur5",
            robot: RobotModel::Ur5,
            motion: MotionProfile::real(),
            rates: vec![
                rate(FaultMode::SmallPartTilt, 0.05, (4.0, 12.0)),
                rate(FaultMode::OffCenterClosure, 0.05, (0.003, 0.009)),
                rate(FaultMode::HighGraspPoint, 0.04, (0.004, 0.009)),
                rate(FaultMode::AccumulatedOffset, 0.03, (0.001, 0.002)),
                rate(FaultMode::GraspSlip, 0.02, (0.003, 0.012)),
                rate(FaultMode::MissedGrasp, 0.03, (1.0, 2.0)),
                rate(FaultMode::IncompleteInsertion, 0.03, (0.002, 0.008)),
                rate(FaultMode::PressTopple, 0.01, (1.0, 2.0)),
                rate(FaultMode::PhantomDetection, 0.01, (1.0, 1.0)),
            ],
        }
    }

    /// The simulated Panda of the reference system: clean physics, rare faults.
    pub fn sim_panda() -> CampaignProfile {
        CampaignProfile {
            name: "sim-panda",
            robot: RobotModel::Panda,
            motion: MotionProfile::sim(),
            rates: vec![
                rate(FaultMode::SmallPartTilt, 0.02, (3.0, 8.0)),
                rate(FaultMode::OffCenterClosure, 0.01, (0.002, 0.006)),
                rate(FaultMode::HighGraspPoint, 0.01, (0.003, 0.006)),
                rate(FaultMode::AccumulatedOffset, 0.01, (0.001, 0.0015)),
                rate(FaultMode::MissedGrasp, 0.01, (1.0, 1.0)),
                rate(FaultMode::IncompleteInsertion, 0.01, (0.002, 0.005)),
            ],
        }
    }

    pub fn from_name(name: &str) -> Result<CampaignProfile, SynthError> {
        match name {
            "real-ur5" => Ok(CampaignProfile::real_ur5()),
            "sim-panda" => Ok(CampaignProfile::sim_panda()),
            other => Err(SynthError::Config(format!(
                "unknown campaign profile {other:?} (real-ur5 or sim-panda)"
            ))),
        }
    }
}
