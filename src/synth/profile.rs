//! Execution profiles: how fast the simulated robot moves in each phase (`sim`, or the slower,
//! safety-limited `real`), how long planning and perception take, how often it retries; and the
//! campaign profiles (`real-ur5`, `sim-panda`) that add a robot and fault rates.
//!
//! The figures follow the reference setups: a UR5 under a collaborative safety configuration
//! (free-space TCP speed 0.25 m/s, contact moves 4 cm/s, ~1.5 s per perception) and the
//! simulated Panda of the reference system (twice as fast, perception ~0.4 s). The `real-ur5`
//! campaign uses [`MotionProfile::real_campaign`], calibrated against the reference's
//! real-robot runtimes.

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
    /// Perception before each step (s): a fixed part …
    pub perceive_s: f64,
    /// … plus this much per brick of the workspace (each brick's 6D pose is registered on its
    /// own, s).
    pub perceive_per_brick_s: f64,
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
            perceive_per_brick_s: 0.0,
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
            perceive_per_brick_s: 0.0,
            settle_s: 0.3,
            hover_m: 0.06,
            max_retries: 2,
        }
    }

    /// The `real` profile as calibrated for the `real-ur5` campaign against the reference's
    /// real-robot table (mean full-pipeline runtime 55.77 s on tier 1, 183.33 s on tier 3;
    /// `reports/reproduction.md`). Only the contact speed and the perception differ from
    /// [`MotionProfile::real`] (which the fixture recordings keep):
    /// - free-space TCP 0.25 m/s and joints 0.8 rad/s: the UR5's collaborative (reduced-mode)
    ///   limits, as in `real`;
    /// - contact moves 5 cm/s: the 6 cm hover-to-contact descents, lifts and retreats of a
    ///   position-controlled arm with the fingers' compliance taking up the press (ISO/TS 15066
    ///   allows far more for a quasi-static 19 mm press);
    /// - perception 1.0 s (capture, segmentation) plus 1.6 s per brick of the workspace: the CAD
    ///   registration of each brick's 6D pose runs per instance on the CPU, so a 7-brick scene
    ///   takes 12 s to perceive and a 2-brick one 4 s; this is what makes the runtime grow faster
    ///   than the number of steps, as the reference's tier 3 (4–7 bricks) does against tier 1;
    /// - planning 1.5 s plus 0.2 s per brick, settle 0.3 s, hover 6 cm, 2 retries: as `real`.
    ///
    /// Over 30 campaigns of tiers 1–3 (seeds 0, 30, …, 870) the mean runtimes are 57.0, 87.9
    /// and 178.7 s (ranges 54.6–59.8, 82.2–94.1, 174.6–185.6). The reference's tier 2
    /// (167.98 s for 3 bricks, three times its 2-brick tier 1 and within 10 % of its 4–7-brick
    /// tier 3) is out of reach of any time model that adds up per step: with no negative fixed
    /// part, one more step than tier 1 adds at most half of tier 1's time.
    pub fn real_campaign() -> MotionProfile {
        MotionProfile {
            contact_speed_mps: 0.05,
            perceive_s: 1.0,
            perceive_per_brick_s: 1.6,
            ..MotionProfile::real()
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
    /// The real UR5 + RealSense + Robotiq setup, calibrated against the reference's real-robot
    /// table (`scripts/reproduce`, `reports/reproduction.md`): 9/10, 9/10 and 7/10 trials
    /// succeeded on tiers 1–3, the failures those of its error analysis.
    ///
    /// Per-step rates and magnitudes. The reference names four observed failure causes
    /// without counts; they are read as equally common (about a quarter of the failed runs
    /// each), every other mode as rare and mostly recovered. A fault's magnitude decides
    /// whether the run fails (a brick off its target by more than 6 mm, or 4 mm high); the
    /// ranges straddle that line, so about half of the four modes' faults fail a run and the
    /// rest stay visible, labelled, but within tolerance:
    /// - small-part tilt 4.5 %, 6–20°: a brick turning in the fingers; above about 14° a
    ///   2x2 rests on its studs' edge more than 4 mm high;
    /// - off-centre closure 4.5 %, 4–10 mm: the fingers close beside the centre, the brick
    ///   shifts by half of it and tilts 3–8°;
    /// - high grasp point 4 %, 4–10 mm above the centre: the brick pivots 5–12° as it is
    ///   lifted;
    /// - inaccurate stack 3.5 % (once per run), 1.5–2.5 mm per later placement: a
    ///   calibration drift that grows past 6 mm after three or four placements, so it fails
    ///   the larger structures of tier 3;
    /// - grasp slip 1 % (3–10 mm, below the 12 mm drop), missed grasp 2 % (one closure on
    ///   nothing, then a retry), incomplete insertion 1 % (2–3.5 mm, within the 4 mm test),
    ///   press topple 0.2 %, phantom detection 0.5 % (a glare grasped at, then a retry).
    ///
    /// Over 30 campaigns (seeds 0, 30, …, 870; the truth's final state scored by replay's
    /// success) the trials succeeded average 8.9, 8.5 and 6.8 of 10 on tiers 1–3 (ranges 6–10,
    /// 6–10, 4–9; within one trial of the reference in 26, 25 and 25 campaigns, on all three
    /// tiers at once in 17), and the failed runs' faults are small-part tilt 25 %, off-centre
    /// closure 25 %, inaccurate stack 23 %, high grasp point 21 %, the rest 6 %. The default
    /// seed 0 gives 10, 8 and 7.
    pub fn real_ur5() -> CampaignProfile {
        CampaignProfile {
            name: "real-ur5",
            robot: RobotModel::Ur5,
            motion: MotionProfile::real_campaign(),
            rates: vec![
                rate(FaultMode::SmallPartTilt, 0.045, (6.0, 20.0)),
                rate(FaultMode::OffCenterClosure, 0.045, (0.004, 0.010)),
                rate(FaultMode::HighGraspPoint, 0.04, (0.004, 0.010)),
                rate(FaultMode::AccumulatedOffset, 0.035, (0.0015, 0.0025)),
                rate(FaultMode::GraspSlip, 0.01, (0.003, 0.010)),
                rate(FaultMode::MissedGrasp, 0.02, (1.0, 1.0)),
                rate(FaultMode::IncompleteInsertion, 0.01, (0.002, 0.0035)),
                rate(FaultMode::PressTopple, 0.002, (1.0, 1.0)),
                rate(FaultMode::PhantomDetection, 0.005, (1.0, 1.0)),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_campaign_profile_changes_only_contact_speed_and_perception_of_real() {
        let real = MotionProfile::real();
        let campaign = MotionProfile::real_campaign();
        assert_eq!(
            real.perceive_per_brick_s, 0.0,
            "real keeps the fixtures' timing"
        );
        assert!(campaign.perceive_per_brick_s > 0.0);
        assert_ne!(campaign.contact_speed_mps, real.contact_speed_mps);
        assert_eq!(
            MotionProfile {
                contact_speed_mps: real.contact_speed_mps,
                perceive_s: real.perceive_s,
                perceive_per_brick_s: 0.0,
                ..campaign
            },
            real
        );
        assert_eq!(
            CampaignProfile::real_ur5().motion,
            MotionProfile::real_campaign()
        );
    }

    #[test]
    fn the_four_reference_modes_are_the_common_ones_of_real_ur5() {
        let rates = CampaignProfile::real_ur5().rates;
        let four = [
            FaultMode::SmallPartTilt,
            FaultMode::OffCenterClosure,
            FaultMode::HighGraspPoint,
            FaultMode::AccumulatedOffset,
        ];
        let least_common_of_four = rates
            .iter()
            .filter(|r| four.contains(&r.mode))
            .map(|r| r.per_step)
            .fold(f64::INFINITY, f64::min);
        for r in rates.iter().filter(|r| !four.contains(&r.mode)) {
            assert!(r.per_step < least_common_of_four / 1.5, "{}", r.mode);
        }
        for r in &rates {
            let (lo, hi) = r.mode.magnitude_range();
            assert!(lo <= r.magnitude.0 && r.magnitude.1 <= hi, "{}", r.mode);
        }
    }
}
