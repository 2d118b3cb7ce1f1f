//! Cartesian straight-line motions: TCP poses interpolated between waypoints (position lerp,
//! orientation slerp), timed by a speed limit, sampled at the arm's joint-state rate, and turned
//! into joint trajectories by IK seeded from the previous sample.
//!
//! A motion fails cleanly — never a partial trajectory — when IK fails at a sample or a joint
//! moves more between two samples than `max_joint_speed_radps / rate_hz` (a branch flip or a
//! singularity crossing).
//!
//! Also here: [`joint_motion`] (joint-space moves for free-space transport), and
//! [`JointTrajectory::extend`] to chain phases with different speeds on one clock.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::{Robot, RobotError, pose_distance, pose_is_finite};

/// Most samples one segment may have (over 2 h at 125 Hz): a bound on what a tiny speed limit
/// would make this allocate.
pub const MAX_SAMPLES_PER_SEGMENT: usize = 1_000_000;

/// How the path parameter runs from 0 to 1 over a segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeScaling {
    /// Constant speed: the peak speed is the limit over the whole segment.
    Constant,
    /// Minimum jerk `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`: starts and stops at rest; the peak speed,
    /// 1.875 × the mean, is the limit.
    #[default]
    MinimumJerk,
}

impl TimeScaling {
    /// Path parameter at normalised time `tau` in [0, 1].
    pub fn path_parameter(self, tau: f64) -> f64 {
        let tau = tau.clamp(0.0, 1.0);
        match self {
            TimeScaling::Constant => tau,
            TimeScaling::MinimumJerk => tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
        }
    }

    /// Peak of ds/dτ.
    fn peak_rate(self) -> f64 {
        match self {
            TimeScaling::Constant => 1.0,
            TimeScaling::MinimumJerk => 1.875,
        }
    }
}

/// Limits of a linear motion. `Default`: 0.25 m/s, 1 rad/s, π rad/s per joint, minimum jerk.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearMotionConfig {
    /// Peak TCP speed (m/s).
    pub max_speed_mps: f64,
    /// Peak TCP angular speed (rad/s).
    pub max_angular_speed_radps: f64,
    /// A joint moving faster than this between two samples fails the motion (rad/s).
    pub max_joint_speed_radps: f64,
    pub time_scaling: TimeScaling,
}

impl Default for LinearMotionConfig {
    fn default() -> Self {
        LinearMotionConfig {
            max_speed_mps: 0.25,
            max_angular_speed_radps: 1.0,
            max_joint_speed_radps: std::f64::consts::PI,
            time_scaling: TimeScaling::MinimumJerk,
        }
    }
}

impl LinearMotionConfig {
    fn validate(&self) -> Result<(), RobotError> {
        for (name, value) in [
            ("max_speed_mps", self.max_speed_mps),
            ("max_angular_speed_radps", self.max_angular_speed_radps),
            ("max_joint_speed_radps", self.max_joint_speed_radps),
        ] {
            if !value.is_finite() || value <= 0.0 {
                return Err(RobotError::InvalidMotionParameter { name, value });
            }
        }
        Ok(())
    }
}

/// One joint-state sample.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSample {
    /// Time since the start of the trajectory (ns).
    pub time_from_start_nanos: i64,
    /// Joint values (rad), in the order of [`JointTrajectory::joint_names`].
    pub q_rad: Vec<f64>,
    /// The commanded TCP pose this sample reaches.
    pub base_from_tcp: Isometry3<f64>,
}

/// Joint states at a fixed rate, first sample at time 0.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    pub joint_names: &'static [&'static str],
    pub rate_hz: f64,
    pub samples: Vec<JointSample>,
}

impl JointTrajectory {
    /// Duration from the first to the last sample (s).
    pub fn duration_s(&self) -> f64 {
        self.samples
            .last()
            .map_or(0.0, |s| s.time_from_start_nanos as f64 * 1e-9)
    }

    /// The final joint values, if any sample exists.
    pub fn last_q_rad(&self) -> Option<&[f64]> {
        self.samples.last().map(|s| s.q_rad.as_slice())
    }

    /// Appends `next` (a later phase, perhaps at another speed) after the last sample: `next`
    /// must be at the same rate and start where this one ends (its first sample is dropped).
    pub fn extend(&mut self, next: JointTrajectory) -> Result<(), RobotError> {
        if next.rate_hz != self.rate_hz {
            return Err(RobotError::InvalidMotionParameter {
                name: "rate_hz",
                value: next.rate_hz,
            });
        }
        let (Some(last), Some(first)) = (self.samples.last(), next.samples.first()) else {
            self.samples.extend(next.samples);
            return Ok(());
        };
        let gap_rad = last
            .q_rad
            .iter()
            .zip(&first.q_rad)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if last.q_rad.len() != first.q_rad.len() || gap_rad.is_nan() || gap_rad > SEAM_TOLERANCE_RAD
        {
            return Err(RobotError::TrajectorySeam { gap_rad });
        }
        let offset_index = self.samples.len() - 1;
        for (k, mut sample) in next.samples.into_iter().enumerate().skip(1) {
            sample.time_from_start_nanos = sample_time_nanos(offset_index + k, self.rate_hz);
            self.samples.push(sample);
        }
        Ok(())
    }

    /// Joint velocities (rad/s) per sample by finite differences: central inside, one-sided
    /// at the ends (all zero for a single sample).
    pub fn velocities_radps(&self) -> Vec<Vec<f64>> {
        let n = self.samples.len();
        (0..n)
            .map(|k| {
                let (before, after) = (k.saturating_sub(1), (k + 1).min(n - 1));
                let span_s = (after - before) as f64 / self.rate_hz;
                let (a, b) = (&self.samples[before].q_rad, &self.samples[after].q_rad);
                a.iter()
                    .zip(b)
                    .map(|(x, y)| if span_s > 0.0 { (y - x) / span_s } else { 0.0 })
                    .collect()
            })
            .collect()
    }
}

/// Largest joint difference between the end of one trajectory and the start of the next that
/// [`JointTrajectory::extend`] accepts (rad).
const SEAM_TOLERANCE_RAD: f64 = 1e-9;

/// The pose a fraction `s` in [0, 1] of the way from `start` to `goal`: position lerp,
/// orientation along the shortest rotation (slerp; a half turn goes about the axis of the
/// relative rotation's vector part, so this never fails).
pub fn interpolate_pose(start: &Isometry3<f64>, goal: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let s = s.clamp(0.0, 1.0);
    let position = start.translation.vector.lerp(&goal.translation.vector, s);
    let start_from_goal = start.rotation.inverse() * goal.rotation;
    let rotation =
        start.rotation * UnitQuaternion::from_scaled_axis(start_from_goal.scaled_axis() * s);
    Isometry3::from_parts(Translation3::from(position), rotation)
}

/// Shortest duration (s) of the segment that keeps the TCP within both speed limits.
pub fn segment_duration_s(
    start: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    config: &LinearMotionConfig,
) -> f64 {
    let (distance_m, angle_rad) = pose_distance(start, goal);
    let peak = config.time_scaling.peak_rate();
    (peak * distance_m / config.max_speed_mps)
        .max(peak * angle_rad / config.max_angular_speed_radps)
}

/// Nanoseconds of sample `index` at `rate_hz`.
fn sample_time_nanos(index: usize, rate_hz: f64) -> i64 {
    (index as f64 * 1e9 / rate_hz).round() as i64
}

/// The poses of one segment at `rate_hz`, both ends included (only the start for a segment of
/// zero length). The duration is rounded up to whole samples, so the limits hold.
pub fn sample_segment_poses(
    start: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    config: &LinearMotionConfig,
    rate_hz: f64,
) -> Result<Vec<Isometry3<f64>>, RobotError> {
    config.validate()?;
    if !rate_hz.is_finite() || rate_hz <= 0.0 {
        return Err(RobotError::InvalidMotionParameter {
            name: "rate_hz",
            value: rate_hz,
        });
    }
    if !pose_is_finite(start) || !pose_is_finite(goal) {
        return Err(RobotError::NonFinitePose);
    }
    let steps_f64 = (segment_duration_s(start, goal, config) * rate_hz).ceil();
    if steps_f64 > MAX_SAMPLES_PER_SEGMENT as f64 {
        return Err(RobotError::TooManySamples {
            samples: steps_f64,
            max_samples: MAX_SAMPLES_PER_SEGMENT,
        });
    }
    let steps = steps_f64 as usize;
    Ok((0..=steps)
        .map(|k| {
            let tau = if steps == 0 {
                0.0
            } else {
                k as f64 / steps as f64
            };
            interpolate_pose(start, goal, config.time_scaling.path_parameter(tau))
        })
        .collect())
}

/// The first joint whose step exceeds `max_step_rad`, with its step.
fn largest_jump(previous: &[f64], next: &[f64], max_step_rad: f64) -> Option<(usize, f64)> {
    previous
        .iter()
        .zip(next)
        .map(|(a, b)| (b - a).abs())
        .enumerate()
        .find(|(_, step)| *step > max_step_rad || !step.is_finite())
}

/// A straight-line TCP path from `fk(q_start)` through each waypoint in turn, as a joint
/// trajectory at the robot's joint-state rate. The first sample is `q_start` at time 0.
pub fn cartesian_path(
    robot: &dyn Robot,
    q_start_rad: &[f64],
    waypoints: &[Isometry3<f64>],
    config: &LinearMotionConfig,
) -> Result<JointTrajectory, RobotError> {
    config.validate()?;
    let rate_hz = robot.joint_state_rate_hz();
    let max_step_rad = config.max_joint_speed_radps / rate_hz;
    let mut current_pose = robot.fk(q_start_rad)?;
    let mut samples = vec![JointSample {
        time_from_start_nanos: 0,
        q_rad: q_start_rad.to_vec(),
        base_from_tcp: current_pose,
    }];
    for goal in waypoints {
        let poses = sample_segment_poses(&current_pose, goal, config, rate_hz)?;
        for pose in poses.into_iter().skip(1) {
            let index = samples.len();
            let time_s = index as f64 / rate_hz;
            let previous = &samples[index - 1].q_rad;
            let q = robot
                .ik(&pose, previous)
                .map_err(|cause| RobotError::TrajectoryIk {
                    sample: index,
                    time_s,
                    cause: Box::new(cause),
                })?;
            if let Some((joint, step_rad)) = largest_jump(previous, &q, max_step_rad) {
                return Err(RobotError::JointJump {
                    sample: index,
                    time_s,
                    joint: robot.joint_names()[joint],
                    step_rad,
                    max_step_rad,
                });
            }
            samples.push(JointSample {
                time_from_start_nanos: sample_time_nanos(index, rate_hz),
                q_rad: q,
                base_from_tcp: pose,
            });
        }
        current_pose = *goal;
    }
    Ok(JointTrajectory {
        joint_names: robot.joint_names(),
        rate_hz,
        samples,
    })
}

/// A joint-space motion from `q_start_rad` to `q_goal_rad` (free-space transport): every joint
/// interpolated with the same time scaling, timed so the fastest joint peaks at
/// `config.max_joint_speed_radps`. Samples carry `fk` of their joint values.
pub fn joint_motion(
    robot: &dyn Robot,
    q_start_rad: &[f64],
    q_goal_rad: &[f64],
    config: &LinearMotionConfig,
) -> Result<JointTrajectory, RobotError> {
    config.validate()?;
    robot.fk(q_goal_rad)?;
    for (&value_rad, (&joint, limit)) in q_goal_rad
        .iter()
        .zip(robot.joint_names().iter().zip(robot.joint_limits_rad()))
    {
        if !limit.contains(value_rad) {
            return Err(RobotError::JointOutOfLimits {
                robot: robot.name(),
                joint,
                value_rad,
                lower_rad: limit.lower,
                upper_rad: limit.upper,
            });
        }
    }
    robot.fk(q_start_rad)?;
    let rate_hz = robot.joint_state_rate_hz();
    let largest_rad = q_start_rad
        .iter()
        .zip(q_goal_rad)
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, f64::max);
    let duration_s = config.time_scaling.peak_rate() * largest_rad / config.max_joint_speed_radps;
    let steps_f64 = (duration_s * rate_hz).ceil();
    if steps_f64 > MAX_SAMPLES_PER_SEGMENT as f64 {
        return Err(RobotError::TooManySamples {
            samples: steps_f64,
            max_samples: MAX_SAMPLES_PER_SEGMENT,
        });
    }
    let steps = steps_f64 as usize;
    let samples = (0..=steps)
        .map(|k| {
            let tau = if steps == 0 {
                1.0
            } else {
                k as f64 / steps as f64
            };
            let s = config.time_scaling.path_parameter(tau);
            let q: Vec<f64> = q_start_rad
                .iter()
                .zip(q_goal_rad)
                .map(|(a, b)| if s >= 1.0 { *b } else { a + (b - a) * s })
                .collect();
            let base_from_tcp = robot.fk(&q)?;
            Ok(JointSample {
                time_from_start_nanos: sample_time_nanos(k, rate_hz),
                q_rad: q,
                base_from_tcp,
            })
        })
        .collect::<Result<Vec<_>, RobotError>>()?;
    Ok(JointTrajectory {
        joint_names: robot.joint_names(),
        rate_hz,
        samples,
    })
}

/// One straight-line motion from `fk(q_start)` to `goal`. See [`cartesian_path`].
pub fn linear_motion(
    robot: &dyn Robot,
    q_start_rad: &[f64],
    goal: &Isometry3<f64>,
    config: &LinearMotionConfig,
) -> Result<JointTrajectory, RobotError> {
    cartesian_path(robot, q_start_rad, std::slice::from_ref(goal), config)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Ur5;
    use nalgebra::Vector3;
    use std::f64::consts::PI;

    fn down_at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
        )
    }

    #[test]
    fn interpolation_hits_ends_and_midpoint() {
        let a = down_at(0.4, 0.0, 0.2);
        let b = Isometry3::from_parts(
            Translation3::new(0.4, 0.2, 0.1),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0),
        );
        let (dp, dr) = pose_distance(&interpolate_pose(&a, &b, 0.0), &a);
        assert!(dp < 1e-15 && dr < 1e-12);
        let (dp, dr) = pose_distance(&interpolate_pose(&a, &b, 1.0), &b);
        assert!(dp < 1e-15 && dr < 1e-12);
        let mid = interpolate_pose(&a, &b, 0.5);
        assert!((mid.translation.vector - Vector3::new(0.4, 0.1, 0.15)).norm() < 1e-15);
        assert!((mid.rotation.angle_to(&a.rotation) - 0.5).abs() < 1e-12);
        let slerp = a.rotation.slerp(&b.rotation, 0.5);
        assert!(mid.rotation.angle_to(&slerp) < 1e-12);
    }

    #[test]
    fn half_turn_interpolates_without_panic() {
        let a = Isometry3::identity();
        let b = Isometry3::rotation(Vector3::new(0.0, 0.0, PI));
        let mid = interpolate_pose(&a, &b, 0.5);
        assert!((mid.rotation.angle() - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn minimum_jerk_starts_and_ends_at_rest() {
        let s = TimeScaling::MinimumJerk;
        assert_eq!(s.path_parameter(0.0), 0.0);
        assert!((s.path_parameter(1.0) - 1.0).abs() < 1e-15);
        assert!((s.path_parameter(0.5) - 0.5).abs() < 1e-15);
        let h = 1e-6;
        assert!(s.path_parameter(h) / h < 1e-9);
        let peak = (s.path_parameter(0.5 + h) - s.path_parameter(0.5 - h)) / (2.0 * h);
        assert!((peak - 1.875).abs() < 1e-6);
    }

    #[test]
    fn sampled_speed_stays_within_limit() {
        let config = LinearMotionConfig {
            max_speed_mps: 0.05,
            ..LinearMotionConfig::default()
        };
        let a = down_at(0.4, 0.0, 0.15);
        let b = down_at(0.4, 0.0, 0.10);
        let poses = sample_segment_poses(&a, &b, &config, 125.0).unwrap();
        // 1.875 · 0.05 m / 0.05 m/s = 1.875 s → 235 steps.
        assert_eq!(poses.len(), 236);
        for pair in poses.windows(2) {
            let (dp, _) = pose_distance(&pair[0], &pair[1]);
            assert!(dp <= 0.05 / 125.0 + 1e-12);
        }
        let same = sample_segment_poses(&a, &a, &config, 125.0).unwrap();
        assert_eq!(same.len(), 1);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let a = down_at(0.4, 0.0, 0.15);
        let bad = LinearMotionConfig {
            max_speed_mps: f64::NAN,
            ..LinearMotionConfig::default()
        };
        assert!(sample_segment_poses(&a, &a, &bad, 125.0).is_err());
        let ok = LinearMotionConfig::default();
        assert!(sample_segment_poses(&a, &a, &ok, 0.0).is_err());
        let crawl = LinearMotionConfig {
            max_speed_mps: 1e-300,
            ..LinearMotionConfig::default()
        };
        let b = down_at(0.4, 0.0, 0.10);
        assert!(matches!(
            sample_segment_poses(&a, &b, &crawl, 125.0),
            Err(RobotError::TooManySamples { .. })
        ));
        let nan_goal = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert_eq!(
            sample_segment_poses(&a, &nan_goal, &ok, 125.0),
            Err(RobotError::NonFinitePose)
        );
    }

    #[test]
    fn phases_chain_on_one_clock_with_velocities() {
        let robot = Ur5::default();
        let q = [0.0, -1.6, 1.6, -1.57, -1.57, 0.0];
        let start = crate::robot::Robot::fk(&robot, &q).unwrap();
        let down = start * Isometry3::translation(0.0, 0.0, 0.05);
        let fast = LinearMotionConfig::default();
        let slow = LinearMotionConfig {
            max_speed_mps: 0.02,
            ..LinearMotionConfig::default()
        };
        let mut trajectory = linear_motion(&robot, &q, &down, &fast).unwrap();
        let first_len = trajectory.samples.len();
        let back = linear_motion(&robot, trajectory.last_q_rad().unwrap(), &start, &slow).unwrap();
        let back_len = back.samples.len();
        trajectory.extend(back).unwrap();
        assert_eq!(trajectory.samples.len(), first_len + back_len - 1);
        for (k, sample) in trajectory.samples.iter().enumerate() {
            assert_eq!(sample.time_from_start_nanos, k as i64 * 8_000_000);
        }
        let velocities = trajectory.velocities_radps();
        assert_eq!(velocities.len(), trajectory.samples.len());
        // Minimum jerk: at rest at both ends and at the turn-around (to the differences'
        // resolution), moving in between.
        let peak = velocities
            .iter()
            .flatten()
            .fold(0.0f64, |m, w| m.max(w.abs()));
        assert!(peak > 0.1, "{peak}");
        for v in [
            &velocities[0],
            &velocities[first_len - 1],
            velocities.last().unwrap(),
        ] {
            assert!(
                v.iter().all(|w| w.abs() < 0.02 * peak),
                "{v:?} against {peak}"
            );
        }
        // A trajectory that does not start where this one ends is refused.
        let elsewhere =
            linear_motion(&robot, &[0.1, -1.6, 1.6, -1.57, -1.57, 0.0], &start, &fast).unwrap();
        assert!(matches!(
            trajectory.extend(elsewhere),
            Err(RobotError::TrajectorySeam { .. })
        ));
    }

    #[test]
    fn joint_motion_respects_joint_speed_and_ends_on_goal() {
        let robot = crate::robot::Panda::default();
        let start = crate::robot::panda::PANDA_READY_RAD;
        let goal = [0.5, -0.2, 0.1, -2.0, 0.1, 1.9, 0.3];
        let config = LinearMotionConfig {
            max_joint_speed_radps: 1.0,
            ..LinearMotionConfig::default()
        };
        let trajectory = joint_motion(&robot, &start, &goal, &config).unwrap();
        let rate_hz = 250.0;
        for pair in trajectory.samples.windows(2) {
            for (a, b) in pair[0].q_rad.iter().zip(&pair[1].q_rad) {
                assert!((b - a).abs() <= 1.0 / rate_hz + 1e-12);
            }
        }
        assert_eq!(trajectory.last_q_rad().unwrap(), goal.as_slice());
        let mut outside = goal;
        outside[3] = 0.0;
        assert!(matches!(
            joint_motion(&robot, &start, &outside, &config),
            Err(RobotError::JointOutOfLimits {
                joint: "panda_joint4",
                ..
            })
        ));
        assert!(joint_motion(&robot, &start, &[0.0; 3], &config).is_err());
    }

    #[test]
    fn unreachable_waypoint_fails_with_sample_index() {
        let robot = Ur5::default();
        let q = [0.0, -1.6, 1.6, -1.57, -1.57, 0.0];
        let far = down_at(1.2, 0.0, 0.1);
        // No joint-speed limit in the way: the motion runs until the arm is out of reach.
        let config = LinearMotionConfig {
            max_joint_speed_radps: 1e3,
            ..LinearMotionConfig::default()
        };
        match linear_motion(&robot, &q, &far, &config) {
            Err(RobotError::TrajectoryIk { sample, cause, .. }) => {
                assert!(sample > 1);
                assert!(
                    matches!(*cause, RobotError::Unreachable { robot: "ur5", .. }),
                    "{cause}"
                );
            }
            other => panic!("expected TrajectoryIk, got {other:?}"),
        }
    }

    #[test]
    fn joint_speed_limit_is_enforced_per_sample() {
        // A joint-speed limit far below what a 5 cm tool-z move needs: the first sample fails.
        let robot = Ur5::default();
        let q = [0.0, -1.6, 1.6, -1.57, -1.57, 0.0];
        let start = crate::robot::Robot::fk(&robot, &q).unwrap();
        let goal = start * Isometry3::translation(0.0, 0.0, 0.05);
        let config = LinearMotionConfig {
            max_joint_speed_radps: 1e-4,
            ..LinearMotionConfig::default()
        };
        assert!(matches!(
            linear_motion(&robot, &q, &goal, &config),
            Err(RobotError::JointJump { sample: 1, .. })
        ));
    }
}
