//! Franka Emika Panda: forward kinematics to the flange and to the Franka Hand TCP, the
//! geometric Jacobian, and a damped-least-squares numeric inverse kinematics.
//!
//! Model: Franka's documented modified (Craig) DH parameters (Franka Control Interface
//! documentation, "Robot and interface specifications", Denavit–Hartenberg parameters), each
//! row `Rx(α_{i-1}) · Tx(a_{i-1}) · Rz(θ_i) · Tz(d_i)`:
//!
//! | joint  | a (m)   | d (m) | α (rad) |
//! |--------|---------|-------|---------|
//! | 1      | 0       | 0.333 | 0       |
//! | 2      | 0       | 0     | −π/2    |
//! | 3      | 0       | 0.316 | π/2     |
//! | 4      | 0.0825  | 0     | π/2     |
//! | 5      | −0.0825 | 0.384 | −π/2    |
//! | 6      | 0       | 0     | π/2     |
//! | 7      | 0.088   | 0     | π/2     |
//! | flange | 0       | 0.107 | 0       |
//!
//! The Franka Hand's TCP (libfranka's default `F_T_EE` for the hand) is `Rz(−π/4) · Tz(0.1034)`
//! from the flange: the point between the fingertips. The flange (`panda_link8`) plays the role
//! of `tool0`.
//!
//! The IK is Levenberg–Marquardt on the 6-D pose error (position, rotation vector) with the
//! geometric Jacobian: `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`, the damping λ shrinking after a step that
//! lowers the error and growing after one that does not, joints pinned on a limit dropped from
//! the step (their columns zeroed) and the rest clamped into the limits, at most
//! `max_iterations` Jacobians. `Robot::fk` does not check limits (a recording may carry values a
//! hair outside them); the IK never returns a value outside them. From a seed near the answer (the previous sample
//! of a trajectory) it takes the minimum-norm path and so stays on the seed's branch of the
//! redundant arm.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

use nalgebra::{Isometry3, Matrix6, SMatrix, Translation3, UnitQuaternion, Vector3, Vector6};

use super::dh::{DhRow, modified_dh};
use super::{
    JointLimit, Robot, RobotError, axis_distance_m, check_joints, pose_distance, pose_error_twist,
    pose_is_finite,
};

/// Flange distance from frame 7 (m).
pub const PANDA_FLANGE_D_M: f64 = 0.107;
/// Franka Hand TCP distance from the flange along its z (m).
pub const PANDA_HAND_TCP_D_M: f64 = 0.1034;
/// The Panda joint-state rate (Hz) of the recordings (`franka_state_controller` in simulation).
pub const PANDA_JOINT_STATE_RATE_HZ: f64 = 250.0;

/// The Panda's published maximum reach (m): 855 mm (Franka Emika Panda datasheet).
pub const PANDA_REACH_M: f64 = 0.855;

/// Standard ROS joint names (`franka_description`).
pub const PANDA_JOINT_NAMES: [&str; 7] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];

/// Joint position limits (rad), Franka's "limits for Panda" table.
pub const PANDA_JOINT_LIMITS_RAD: [JointLimit; 7] = [
    JointLimit::new(-2.8973, 2.8973),
    JointLimit::new(-1.7628, 1.7628),
    JointLimit::new(-2.8973, 2.8973),
    JointLimit::new(-3.0718, -0.0698),
    JointLimit::new(-2.8973, 2.8973),
    JointLimit::new(-0.0175, 3.7525),
    JointLimit::new(-2.8973, 2.8973),
];

/// The "ready" configuration of `franka_ros` / MoveIt (`move_to_start`).
pub const PANDA_READY_RAD: [f64; 7] = [
    0.0,
    -FRAC_PI_4,
    0.0,
    -3.0 * FRAC_PI_4,
    0.0,
    FRAC_PI_2,
    FRAC_PI_4,
];

const PANDA_DH: [DhRow; 7] = [
    DhRow::new(0.0, 0.333, 0.0),
    DhRow::new(0.0, 0.0, -FRAC_PI_2),
    DhRow::new(0.0, 0.316, FRAC_PI_2),
    DhRow::new(0.0825, 0.0, FRAC_PI_2),
    DhRow::new(-0.0825, 0.384, -FRAC_PI_2),
    DhRow::new(0.0, 0.0, FRAC_PI_2),
    DhRow::new(0.088, 0.0, FRAC_PI_2),
];

/// A Panda joint configuration (rad), in the order of [`PANDA_JOINT_NAMES`].
pub type PandaJoints = [f64; 7];

/// The 6×7 geometric Jacobian (linear rows first), in the base frame.
pub type PandaJacobian = SMatrix<f64, 6, 7>;

/// `flange_from_tcp` of the Franka Hand.
pub fn flange_from_hand_tcp() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, PANDA_HAND_TCP_D_M),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -FRAC_PI_4),
    )
}

/// The poses of the joint frames 1..=7 in `base` (index 0 is frame 1).
pub fn fk_base_from_joint_frames(q_rad: &PandaJoints) -> [Isometry3<f64>; 7] {
    let mut frames = [Isometry3::identity(); 7];
    let mut acc = Isometry3::identity();
    for i in 0..7 {
        acc *= modified_dh(&PANDA_DH[i], q_rad[i]);
        frames[i] = acc;
    }
    frames
}

/// The poses in `base` of every link frame, `panda_link0` to `panda_link8`: index 0 is `base`
/// (link 0), 1..=7 the joint frames, 8 the flange.
pub fn fk_base_from_links(q_rad: &PandaJoints) -> [Isometry3<f64>; 9] {
    let mut links = [Isometry3::identity(); 9];
    links[1..8].copy_from_slice(&fk_base_from_joint_frames(q_rad));
    links[8] = links[7] * Isometry3::translation(0.0, 0.0, PANDA_FLANGE_D_M);
    links
}

/// Forward kinematics to the flange (`panda_link8`).
pub fn fk_base_from_flange(q_rad: &PandaJoints) -> Isometry3<f64> {
    fk_base_from_joint_frames(q_rad)[6] * Isometry3::translation(0.0, 0.0, PANDA_FLANGE_D_M)
}

/// The geometric Jacobian of the point `flange_from_tcp` at `q_rad`: column i is
/// `(z_i × (p_tcp − p_i), z_i)`, with z_i and p_i joint i's axis and origin in `base`.
pub fn jacobian(q_rad: &PandaJoints, flange_from_tcp: &Isometry3<f64>) -> PandaJacobian {
    jacobian_of_frames(&fk_base_from_joint_frames(q_rad), flange_from_tcp)
}

/// `base_from_tcp` from the joint frames of [`fk_base_from_joint_frames`].
fn tcp_of_frames(frames: &[Isometry3<f64>; 7], flange_from_tcp: &Isometry3<f64>) -> Isometry3<f64> {
    frames[6] * Isometry3::translation(0.0, 0.0, PANDA_FLANGE_D_M) * flange_from_tcp
}

/// [`jacobian`] from the joint frames already computed for the same configuration.
fn jacobian_of_frames(
    frames: &[Isometry3<f64>; 7],
    flange_from_tcp: &Isometry3<f64>,
) -> PandaJacobian {
    let p_tcp = tcp_of_frames(frames, flange_from_tcp).translation.vector;
    let mut jac = PandaJacobian::zeros();
    for (i, frame) in frames.iter().enumerate() {
        let z = frame.rotation * Vector3::z();
        let linear = z.cross(&(p_tcp - frame.translation.vector));
        jac.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
        jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    jac
}

/// Options of the numeric IK.
#[derive(Debug, Clone, PartialEq)]
pub struct PandaIkConfig {
    /// Jacobian evaluations before giving up.
    pub max_iterations: usize,
    /// Converged when the position error is below this (m)...
    pub position_tolerance_m: f64,
    /// ...and the rotation error below this (rad).
    pub orientation_tolerance_rad: f64,
    /// Initial damping λ (m or rad).
    pub initial_damping: f64,
    /// Largest change of one joint in one step (rad).
    pub max_step_rad: f64,
}

impl Default for PandaIkConfig {
    fn default() -> Self {
        PandaIkConfig {
            max_iterations: 200,
            position_tolerance_m: 1e-10,
            orientation_tolerance_rad: 1e-10,
            initial_damping: 1e-2,
            max_step_rad: 0.5,
        }
    }
}

const MIN_DAMPING: f64 = 1e-9;
const MAX_DAMPING: f64 = 1e3;
/// A joint this close to a limit counts as on it.
const LIMIT_SLACK_RAD: f64 = 1e-12;

/// The Panda with a TCP `flange_from_tcp` (the Franka Hand's by default) and IK options.
#[derive(Debug, Clone, PartialEq)]
pub struct Panda {
    pub flange_from_tcp: Isometry3<f64>,
    pub ik_config: PandaIkConfig,
}

impl Default for Panda {
    fn default() -> Self {
        Panda {
            flange_from_tcp: flange_from_hand_tcp(),
            ik_config: PandaIkConfig::default(),
        }
    }
}

fn clamp_to_limits(q: &PandaJoints) -> PandaJoints {
    let mut out = *q;
    for (v, limit) in out.iter_mut().zip(&PANDA_JOINT_LIMITS_RAD) {
        *v = limit.clamp(*v);
    }
    out
}

/// One damped least-squares step `Jᵀ (J Jᵀ + λ² I)⁻¹ e`, scaled so no joint moves more than
/// `max_step_rad`. `None` if the damped system cannot be solved (it always can for λ > 0
/// unless the input is not finite).
fn damped_step(
    jac: &PandaJacobian,
    error: &Vector6<f64>,
    damping: f64,
    max_step_rad: f64,
) -> Option<PandaJoints> {
    let jjt: Matrix6<f64> = jac * jac.transpose() + Matrix6::identity() * (damping * damping);
    let y = jjt.cholesky()?.solve(error);
    let dq = jac.transpose() * y;
    let largest = dq.amax();
    if !largest.is_finite() {
        return None;
    }
    let scale = if largest > max_step_rad {
        max_step_rad / largest
    } else {
        1.0
    };
    let mut out = [0.0; 7];
    for (o, v) in out.iter_mut().zip(dq.iter()) {
        *o = v * scale;
    }
    Some(out)
}

/// True when joint `i` sits on a limit and `step` would push it further out.
fn pushes_past_limit(q: &PandaJoints, i: usize, step: f64) -> bool {
    let limit = &PANDA_JOINT_LIMITS_RAD[i];
    (q[i] <= limit.lower + LIMIT_SLACK_RAD && step < 0.0)
        || (q[i] >= limit.upper - LIMIT_SLACK_RAD && step > 0.0)
}

/// A damped step in which joints pinned on a limit take no part: their Jacobian columns are
/// dropped and the step re-solved, so the free joints do the pinned ones' share (clamping
/// alone would throw that share away and stall).
fn limited_step(
    q: &PandaJoints,
    frames: &[Isometry3<f64>; 7],
    flange_from_tcp: &Isometry3<f64>,
    error: &Vector6<f64>,
    damping: f64,
    cfg: &PandaIkConfig,
) -> Option<PandaJoints> {
    let mut jac = jacobian_of_frames(frames, flange_from_tcp);
    for _ in 0..=7 {
        let dq = damped_step(&jac, error, damping, cfg.max_step_rad)?;
        let pinned: Vec<usize> = (0..7)
            .filter(|&i| dq[i] != 0.0 && pushes_past_limit(q, i, dq[i]))
            .collect();
        if pinned.is_empty() {
            return Some(dq);
        }
        for i in pinned {
            jac.fixed_view_mut::<6, 1>(0, i).fill(0.0);
        }
    }
    None
}

impl Panda {
    /// `base_from_tcp` at `q_rad` (no checks; see [`Robot::fk`] for the checked form).
    pub fn base_from_tcp(&self, q_rad: &PandaJoints) -> Isometry3<f64> {
        fk_base_from_flange(q_rad) * self.flange_from_tcp
    }

    fn joints_array(q_rad: &[f64]) -> Result<PandaJoints, RobotError> {
        check_joints("panda", &PANDA_JOINT_NAMES, q_rad)?;
        let mut q = [0.0; 7];
        q.copy_from_slice(q_rad);
        Ok(q)
    }

    /// Whether `base_from_tcp` (the TCP at the current configuration) is on `target`.
    fn converged(&self, target: &Isometry3<f64>, base_from_tcp: &Isometry3<f64>) -> bool {
        let (dp, dr) = pose_distance(base_from_tcp, target);
        dp < self.ik_config.position_tolerance_m && dr < self.ik_config.orientation_tolerance_rad
    }

    /// Numeric IK from `seed_rad` (clamped into the limits first). The result is within the
    /// joint limits and reaches `base_from_tcp` within the configured tolerances, or the error
    /// says how far it got.
    pub fn ik_from_seed(
        &self,
        base_from_tcp: &Isometry3<f64>,
        seed_rad: &PandaJoints,
    ) -> Result<PandaJoints, RobotError> {
        if !pose_is_finite(base_from_tcp) {
            return Err(RobotError::NonFinitePose);
        }
        let cfg = &self.ik_config;
        // One forward kinematics per iteration: the accepted trial's joint frames give the next
        // Jacobian and its TCP the convergence test.
        let mut q = clamp_to_limits(seed_rad);
        let mut frames = fk_base_from_joint_frames(&q);
        let mut tcp = tcp_of_frames(&frames, &self.flange_from_tcp);
        let mut error = pose_error_twist(base_from_tcp, &tcp);
        let mut damping = cfg.initial_damping;
        let mut iterations = 0;
        while iterations < cfg.max_iterations {
            if self.converged(base_from_tcp, &tcp) {
                return Ok(q);
            }
            iterations += 1;
            let Some(dq) = limited_step(&q, &frames, &self.flange_from_tcp, &error, damping, cfg)
            else {
                break;
            };
            let mut trial = q;
            for (t, d) in trial.iter_mut().zip(&dq) {
                *t += d;
            }
            let trial = clamp_to_limits(&trial);
            let trial_frames = fk_base_from_joint_frames(&trial);
            let trial_tcp = tcp_of_frames(&trial_frames, &self.flange_from_tcp);
            let trial_error = pose_error_twist(base_from_tcp, &trial_tcp);
            if trial_error.norm() < error.norm() {
                (q, frames, tcp, error) = (trial, trial_frames, trial_tcp, trial_error);
                damping = (damping * 0.3).max(MIN_DAMPING);
            } else {
                damping *= 4.0;
                if damping > MAX_DAMPING {
                    break;
                }
            }
        }
        if self.converged(base_from_tcp, &tcp) {
            return Ok(q);
        }
        let (position_error_m, orientation_error_rad) = pose_distance(&tcp, base_from_tcp);
        Err(RobotError::IkNotConverged {
            robot: "panda",
            iterations,
            position_error_m,
            orientation_error_rad,
            distance_m: axis_distance_m(base_from_tcp),
            reach_m: PANDA_REACH_M,
        })
    }
}

impl Robot for Panda {
    fn name(&self) -> &'static str {
        "panda"
    }

    fn joint_names(&self) -> &'static [&'static str] {
        &PANDA_JOINT_NAMES
    }

    fn joint_limits_rad(&self) -> &'static [JointLimit] {
        &PANDA_JOINT_LIMITS_RAD
    }

    fn home_rad(&self) -> &'static [f64] {
        &PANDA_READY_RAD
    }

    fn joint_state_rate_hz(&self) -> f64 {
        PANDA_JOINT_STATE_RATE_HZ
    }

    fn reach_m(&self) -> f64 {
        PANDA_REACH_M
    }

    fn fk(&self, q_rad: &[f64]) -> Result<Isometry3<f64>, RobotError> {
        let q = Self::joints_array(q_rad)?;
        Ok(self.base_from_tcp(&q))
    }

    fn ik(&self, base_from_tcp: &Isometry3<f64>, seed_rad: &[f64]) -> Result<Vec<f64>, RobotError> {
        let seed = Self::joints_array(seed_rad)?;
        self.ik_from_seed(base_from_tcp, &seed).map(|q| q.to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn ready_pose_matches_hand_derivation() {
        // At "ready" the arm is planar in x–z (q1 = q3 = q5 = 0), the forearm horizontal:
        //   x_flange = 0.384 + 0.088 − (0.316 − 0.0825)·sin 45°       = 0.306891 m
        //   z_flange = 0.333 + (0.316 + 0.0825)·cos 45° + 0.0825 − 0.107 = 0.590282 m
        // the flange z pointing down, x at −45° in the x–y plane (the widely quoted
        // (0.307, 0, 0.590) of the ready pose); the hand TCP 0.1034 m lower, at
        // (0.306891, 0, 0.486882), rotated by −45° back onto diag(1, −1, −1).
        let s = FRAC_PI_4.sin();
        let flange = fk_base_from_flange(&PANDA_READY_RAD);
        let expected_flange = Vector3::new(
            0.384 + 0.088 - (0.316 - 0.0825) * s,
            0.0,
            0.333 + (0.316 + 0.0825) * s + 0.0825 - 0.107,
        );
        assert!((flange.translation.vector - expected_flange).norm() < 1e-12);
        assert!((expected_flange.x - 0.306_890_566_593).abs() < 1e-11);
        assert!((expected_flange.z - 0.590_282_052_303).abs() < 1e-11);
        let tcp = Panda::default().base_from_tcp(&PANDA_READY_RAD);
        let expected_tcp = Vector3::new(0.306_890_566_593, 0.0, 0.486_882_052_303);
        assert!((tcp.translation.vector - expected_tcp).norm() < 1e-11);
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
        assert!(tcp.rotation.angle_to(&down) < 1e-12);
    }

    #[test]
    fn zero_configuration_stacks_links_vertically() {
        // q = 0: flange at (0.088, 0, 0.333 + 0.316 + 0.384 − 0.107) = (0.088, 0, 0.926).
        let p = fk_base_from_flange(&[0.0; 7]).translation.vector;
        assert!(
            (p - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-12,
            "{p:?}"
        );
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let q = [0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.5];
        let panda = Panda::default();
        let jac = jacobian(&q, &panda.flange_from_tcp);
        let h = 1e-6;
        for i in 0..7 {
            let mut qp = q;
            let mut qm = q;
            qp[i] += h;
            qm[i] -= h;
            let tp = panda.base_from_tcp(&qp);
            let tm = panda.base_from_tcp(&qm);
            let dv = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let dw = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for k in 0..3 {
                assert!((jac[(k, i)] - dv[k]).abs() < 1e-7, "linear {k},{i}");
                assert!((jac[(3 + k, i)] - dw[k]).abs() < 1e-7, "angular {k},{i}");
            }
        }
    }

    #[test]
    fn ik_recovers_pose_from_perturbed_seed() {
        let panda = Panda::default();
        let q = [0.2, 0.1, -0.3, -1.9, 0.2, 2.1, 0.6];
        let target = panda.base_from_tcp(&q);
        let seed = q.map(|v| v + 0.15);
        let solution = panda.ik_from_seed(&target, &seed).unwrap();
        let (dp, dr) = pose_distance(&panda.base_from_tcp(&solution), &target);
        assert!(dp < 1e-9 && dr < 1e-9);
        for (v, limit) in solution.iter().zip(&PANDA_JOINT_LIMITS_RAD) {
            assert!(limit.contains(*v));
        }
    }

    #[test]
    fn unreachable_pose_is_a_typed_error() {
        let panda = Panda::default();
        let far = Isometry3::translation(1.5, 0.0, 0.5);
        match panda.ik_from_seed(&far, &PANDA_READY_RAD) {
            Err(RobotError::IkNotConverged {
                position_error_m, ..
            }) => assert!(position_error_m > 0.3),
            other => panic!("expected IkNotConverged, got {other:?}"),
        }
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.5);
        assert_eq!(
            panda.ik_from_seed(&nan, &PANDA_READY_RAD),
            Err(RobotError::NonFinitePose)
        );
        assert!(panda.ik(&far, &[f64::NAN; 7]).is_err());
    }
}
