//! Universal Robots UR5 (CB3 series): forward kinematics `base_from_tool0` and the closed-form
//! inverse kinematics.
//!
//! Model: the **CB3 UR5**, standard (distal) DH parameters as published by Universal Robots
//! ("DH parameters for calculations of kinematics and dynamics", UR support article):
//!
//! | joint | a (m)    | d (m)    | α (rad) |
//! |-------|----------|----------|---------|
//! | 1     | 0        | 0.089159 | π/2     |
//! | 2     | -0.425   | 0        | 0       |
//! | 3     | -0.39225 | 0        | 0       |
//! | 4     | 0        | 0.10915  | π/2     |
//! | 5     | 0        | 0.09465  | -π/2    |
//! | 6     | 0        | 0.0823   | 0       |
//!
//! (The e-series UR5e differs: d1 = 0.1625, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997,
//! d6 = 0.0996.) DH frame 0 is the controller's (and `ur_description`'s) `base` frame, DH frame 6
//! is `tool0` (the flange); joint values are the controller's, so `q = 0` is the arm stretched
//! out horizontally along −x of `base`.
//!
//! Inverse kinematics follows the decomposition of K. P. Hawkins, "Analytic Inverse Kinematics
//! for the Universal Robots UR-5/UR-10 Arms" (2013): θ1 from the wrist position (2 branches),
//! θ5 from the tool0 height in frame 1 (2), θ6 from the orientation, θ2, θ3 (2), θ4 from the
//! planar three-link arm. θ5 is taken by `atan2` of its sine (from the orientation) and cosine
//! (from the position), which keeps it accurate near the wrist singularity. At the wrist
//! singularity (sin θ5 = 0) θ6 and θ2+θ3+θ4 are coupled: every solution of the family reaches
//! the pose, and the solver takes θ6 from a hint (0, or the seed's θ6 in [`ik_nearest`]).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Isometry3;

use super::dh::{DhRow, standard_dh};
use super::{
    JointLimit, Robot, RobotError, axis_distance_m, check_joints, pose_distance, pose_is_finite,
    wrap_to_pi,
};

pub const UR5_D1_M: f64 = 0.089159;
pub const UR5_A2_M: f64 = -0.425;
pub const UR5_A3_M: f64 = -0.39225;
pub const UR5_D4_M: f64 = 0.10915;
pub const UR5_D5_M: f64 = 0.09465;
pub const UR5_D6_M: f64 = 0.0823;

/// The UR5 joint-state rate (Hz): the CB3 controller's 125 Hz real-time loop.
pub const UR5_JOINT_STATE_RATE_HZ: f64 = 125.0;

/// The UR5's published reach (m): 850 mm from the base axis (CB3 technical specifications).
pub const UR5_REACH_M: f64 = 0.85;

/// Standard ROS joint names (`ur_description`).
pub const UR5_JOINT_NAMES: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

/// ±360° on every joint (UR5 CB3 user manual, technical specifications) but the elbow, ±180°
/// as `ur_description` limits it (`config/ur5/joint_limits.yaml` of
/// UniversalRobots/Universal_Robots_ROS2_Description): past ±π the forearm would have to pass through the upper arm
/// (the shoulder lift joint is in the way), so the elbow never changes branch by folding.
pub const UR5_JOINT_LIMITS_RAD: [JointLimit; 6] = [
    JointLimit::new(-TAU, TAU),
    JointLimit::new(-TAU, TAU),
    JointLimit::new(-PI, PI),
    JointLimit::new(-TAU, TAU),
    JointLimit::new(-TAU, TAU),
    JointLimit::new(-TAU, TAU),
];

/// Elbow up, wrist down: tool0 at (−0.4869, −0.10915, 0.431859) m in `base`,
/// pointing down (in `ur_description`'s `base_link`, turned by π about z, that is +x).
pub const UR5_HOME_RAD: [f64; 6] = [0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0];

const UR5_DH: [DhRow; 6] = [
    DhRow::new(0.0, UR5_D1_M, FRAC_PI_2),
    DhRow::new(UR5_A2_M, 0.0, 0.0),
    DhRow::new(UR5_A3_M, 0.0, 0.0),
    DhRow::new(0.0, UR5_D4_M, FRAC_PI_2),
    DhRow::new(0.0, UR5_D5_M, -FRAC_PI_2),
    DhRow::new(0.0, UR5_D6_M, 0.0),
];

/// Residual above which a candidate solution is discarded (m and rad); a correct branch is
/// ~1e-15 off, a wrong one centimetres.
const SOLUTION_CHECK_TOLERANCE: f64 = 1e-7;
/// |sin θ5| below this is the wrist singularity.
const WRIST_SINGULAR_SIN: f64 = 1e-12;
/// How far outside [-1, 1] a cosine may fall by rounding and still count as on the boundary.
const COSINE_SLACK: f64 = 1e-12;
/// Solutions closer than this in every wrapped joint are the same solution.
const DUPLICATE_TOLERANCE_RAD: f64 = 1e-9;

/// A UR5 joint configuration (rad), in the order of [`UR5_JOINT_NAMES`].
pub type Ur5Joints = [f64; 6];

/// `prev_from_next` of link `i` (0-based) at angle `theta_rad`.
fn link_transform(i: usize, theta_rad: f64) -> Isometry3<f64> {
    standard_dh(&UR5_DH[i], theta_rad)
}

/// Forward kinematics: `base_from_tool0` at `q_rad`.
pub fn fk_base_from_tool0(q_rad: &Ur5Joints) -> Isometry3<f64> {
    (0..6).fold(Isometry3::identity(), |acc, i| {
        acc * link_transform(i, q_rad[i])
    })
}

/// The poses of DH frames 0..=6 in `base` (frame 0 is `base`, frame 6 is `tool0`).
pub fn fk_base_from_frames(q_rad: &Ur5Joints) -> [Isometry3<f64>; 7] {
    let mut frames = [Isometry3::identity(); 7];
    for i in 0..6 {
        frames[i + 1] = frames[i] * link_transform(i, q_rad[i]);
    }
    frames
}

/// acos that tolerates rounding just outside [-1, 1] and refuses anything further.
fn checked_acos(cosine: f64) -> Option<f64> {
    if !cosine.is_finite() || cosine.abs() > 1.0 + COSINE_SLACK {
        return None;
    }
    Some(cosine.clamp(-1.0, 1.0).acos())
}

/// The two θ1 branches: the wrist centre (frame 5 origin) must lie at distance d4 from the
/// plane through the base z axis that contains the arm.
fn shoulder_pan_candidates(base_from_tool0: &Isometry3<f64>) -> Option<[f64; 2]> {
    let z6 = base_from_tool0.rotation * nalgebra::Vector3::z();
    let p05 = base_from_tool0.translation.vector - UR5_D6_M * z6;
    let radius_m = p05.x.hypot(p05.y);
    if radius_m < UR5_D4_M * (1.0 - COSINE_SLACK) {
        return None;
    }
    let psi = p05.y.atan2(p05.x);
    let phi = checked_acos(UR5_D4_M / radius_m)?;
    Some([psi + phi + FRAC_PI_2, psi - phi + FRAC_PI_2])
}

/// The planar arm (joints 2, 3) reaching the frame-4 origin `(x, y)` in frame 1: the two
/// elbow branches `(θ2, θ3)`.
fn planar_arm_solutions(x_m: f64, y_m: f64) -> Option<[(f64, f64); 2]> {
    let a2 = UR5_A2_M;
    let a3 = UR5_A3_M;
    let cos3 = (x_m * x_m + y_m * y_m - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
    let theta3 = checked_acos(cos3)?;
    let branch = |t3: f64| {
        let t2 = y_m.atan2(x_m) - (a3 * t3.sin()).atan2(a2 + a3 * t3.cos());
        (t2, t3)
    };
    Some([branch(theta3), branch(-theta3)])
}

/// Solutions of one (θ1, θ5-sign) branch: up to two (elbow up / down).
fn solutions_for_branch(
    base_from_tool0: &Isometry3<f64>,
    theta1: f64,
    wrist_sign: f64,
    theta6_hint_rad: f64,
) -> Vec<Ur5Joints> {
    let frame1_from_tool0 = link_transform(0, theta1).inverse() * base_from_tool0;
    let r16 = frame1_from_tool0.rotation.to_rotation_matrix();
    let r16 = r16.matrix();
    let cos5 = (frame1_from_tool0.translation.z - UR5_D4_M) / UR5_D6_M;
    if !cos5.is_finite() || cos5.abs() > 1.0 + COSINE_SLACK {
        return Vec::new();
    }
    let sin5_abs = r16[(2, 0)].hypot(r16[(2, 1)]);
    let sin5 = wrist_sign * sin5_abs;
    let theta5 = sin5.atan2(cos5.clamp(-1.0, 1.0));
    let theta6 = if sin5_abs < WRIST_SINGULAR_SIN {
        theta6_hint_rad
    } else {
        (-wrist_sign * r16[(2, 1)]).atan2(wrist_sign * r16[(2, 0)])
    };
    let frame1_from_frame4 = frame1_from_tool0
        * link_transform(5, theta6).inverse()
        * link_transform(4, theta5).inverse();
    let r14 = frame1_from_frame4.rotation.to_rotation_matrix();
    let theta234 = r14.matrix()[(1, 0)].atan2(r14.matrix()[(0, 0)]);
    let p14 = frame1_from_frame4.translation.vector;
    let Some(arms) = planar_arm_solutions(p14.x, p14.y) else {
        return Vec::new();
    };
    arms.iter()
        .map(|&(theta2, theta3)| {
            let theta4 = theta234 - theta2 - theta3;
            [theta1, theta2, theta3, theta4, theta5, theta6].map(wrap_to_pi)
        })
        .collect()
}

fn reaches(q: &Ur5Joints, base_from_tool0: &Isometry3<f64>) -> bool {
    if !q.iter().all(|v| v.is_finite()) {
        return false;
    }
    let (dp, dr) = pose_distance(&fk_base_from_tool0(q), base_from_tool0);
    dp < SOLUTION_CHECK_TOLERANCE && dr < SOLUTION_CHECK_TOLERANCE
}

fn is_duplicate(found: &[Ur5Joints], q: &Ur5Joints) -> bool {
    found.iter().any(|other| {
        other
            .iter()
            .zip(q)
            .all(|(a, b)| wrap_to_pi(a - b).abs() < DUPLICATE_TOLERANCE_RAD)
    })
}

/// All analytic solutions (at most 8, angles wrapped to [-π, π)) reaching `base_from_tool0`,
/// each checked by forward kinematics. At the wrist singularity θ6 is `theta6_hint_rad`.
/// Empty for an unreachable or non-finite pose.
pub fn ik_all_with_hint(base_from_tool0: &Isometry3<f64>, theta6_hint_rad: f64) -> Vec<Ur5Joints> {
    if !pose_is_finite(base_from_tool0) || !theta6_hint_rad.is_finite() {
        return Vec::new();
    }
    let Some(theta1s) = shoulder_pan_candidates(base_from_tool0) else {
        return Vec::new();
    };
    let mut solutions: Vec<Ur5Joints> = Vec::with_capacity(8);
    for theta1 in theta1s {
        for wrist_sign in [1.0, -1.0] {
            for q in solutions_for_branch(base_from_tool0, theta1, wrist_sign, theta6_hint_rad) {
                if reaches(&q, base_from_tool0) && !is_duplicate(&solutions, &q) {
                    solutions.push(q);
                }
            }
        }
    }
    solutions
}

/// All analytic solutions, θ6 = 0 at the wrist singularity. See [`ik_all_with_hint`].
pub fn ik_all(base_from_tool0: &Isometry3<f64>) -> Vec<Ur5Joints> {
    ik_all_with_hint(base_from_tool0, 0.0)
}

/// The value `angle_rad + 2πk` within `limit` nearest to `seed_rad`, if any.
fn nearest_equivalent(angle_rad: f64, seed_rad: f64, limit: &JointLimit) -> Option<f64> {
    let base = seed_rad + wrap_to_pi(angle_rad - seed_rad);
    [base, base - TAU, base + TAU]
        .into_iter()
        .filter(|v| limit.contains(*v))
        .min_by(|a, b| (a - seed_rad).abs().total_cmp(&(b - seed_rad).abs()))
}

/// Moves each joint of `q_rad` by multiples of 2π to the value nearest `seed_rad` within the
/// joint limits; `None` if some joint has no such value.
pub fn unwrap_toward(q_rad: &Ur5Joints, seed_rad: &Ur5Joints) -> Option<Ur5Joints> {
    let mut out = [0.0; 6];
    for i in 0..6 {
        out[i] = nearest_equivalent(q_rad[i], seed_rad[i], &UR5_JOINT_LIMITS_RAD[i])?;
    }
    Some(out)
}

/// Squared joint-space distance (rad²).
fn joint_distance_sq(a: &Ur5Joints, b: &Ur5Joints) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Of `solutions`, the one nearest `seed_rad` once each joint is unwrapped toward the seed.
pub fn nearest_solution(solutions: &[Ur5Joints], seed_rad: &Ur5Joints) -> Option<Ur5Joints> {
    solutions
        .iter()
        .filter_map(|q| unwrap_toward(q, seed_rad))
        .min_by(|a, b| joint_distance_sq(a, seed_rad).total_cmp(&joint_distance_sq(b, seed_rad)))
}

/// The analytic solution nearest `seed_rad` (wrapping angles: each joint is the 2π-equivalent
/// nearest the seed within ±2π). `None` when the pose is unreachable or anything is non-finite.
pub fn ik_nearest(base_from_tool0: &Isometry3<f64>, seed_rad: &Ur5Joints) -> Option<Ur5Joints> {
    if !seed_rad.iter().all(|v| v.is_finite()) {
        return None;
    }
    let solutions = ik_all_with_hint(base_from_tool0, wrap_to_pi(seed_rad[5]));
    nearest_solution(&solutions, seed_rad)
}

/// Lowest height (m, `base` z) of the elbow, the wrists and tool0 in `joints`.
pub fn lowest_link_z_m(q_rad: &Ur5Joints) -> f64 {
    fk_base_from_frames(q_rad)[2..]
        .iter()
        .map(|f| f.translation.z)
        .fold(f64::INFINITY, f64::min)
}

/// The UR5 with an optional fixed tool offset `tool0_from_tcp` (identity by default: the TCP is
/// `tool0`) and an optional floor for its links.
#[derive(Debug, Clone, PartialEq)]
pub struct Ur5 {
    pub tool0_from_tcp: Isometry3<f64>,
    /// Where set, IK only takes solutions whose elbow, wrists and tool0 stay at or above this
    /// height in `base` (the table the base stands on, plus the links' clearance): of a pose's
    /// up to 8 solutions, those reaching down past the shoulder (the elbow under the table)
    /// are dropped, however near the seed.
    pub min_link_z_m: Option<f64>,
}

impl Default for Ur5 {
    fn default() -> Self {
        Ur5 {
            tool0_from_tcp: Isometry3::identity(),
            min_link_z_m: None,
        }
    }
}

impl Ur5 {
    /// The UR5 with a tool whose TCP is `tool0_from_tcp`.
    pub fn with_tcp(tool0_from_tcp: Isometry3<f64>) -> Self {
        Ur5 {
            tool0_from_tcp,
            ..Ur5::default()
        }
    }

    /// The same arm, its links kept at or above `min_link_z_m` (see [`Ur5::min_link_z_m`]).
    pub fn above(self, min_link_z_m: f64) -> Self {
        Ur5 {
            min_link_z_m: Some(min_link_z_m),
            ..self
        }
    }

    /// The solutions of `ik_all_with_hint` this arm may take.
    fn allowed_solutions(
        &self,
        base_from_tool0: &Isometry3<f64>,
        theta6_hint_rad: f64,
    ) -> Vec<Ur5Joints> {
        let mut solutions = ik_all_with_hint(base_from_tool0, theta6_hint_rad);
        if let Some(floor) = self.min_link_z_m {
            solutions.retain(|q| lowest_link_z_m(q) >= floor);
        }
        solutions
    }

    fn joints_array(q_rad: &[f64]) -> Result<Ur5Joints, RobotError> {
        check_joints("ur5", &UR5_JOINT_NAMES, q_rad)?;
        let mut q = [0.0; 6];
        q.copy_from_slice(q_rad);
        Ok(q)
    }
}

impl Robot for Ur5 {
    fn name(&self) -> &'static str {
        "ur5"
    }

    fn joint_names(&self) -> &'static [&'static str] {
        &UR5_JOINT_NAMES
    }

    fn joint_limits_rad(&self) -> &'static [JointLimit] {
        &UR5_JOINT_LIMITS_RAD
    }

    fn home_rad(&self) -> &'static [f64] {
        &UR5_HOME_RAD
    }

    fn joint_state_rate_hz(&self) -> f64 {
        UR5_JOINT_STATE_RATE_HZ
    }

    fn reach_m(&self) -> f64 {
        UR5_REACH_M
    }

    fn fk(&self, q_rad: &[f64]) -> Result<Isometry3<f64>, RobotError> {
        let q = Self::joints_array(q_rad)?;
        Ok(fk_base_from_tool0(&q) * self.tool0_from_tcp)
    }

    fn ik(&self, base_from_tcp: &Isometry3<f64>, seed_rad: &[f64]) -> Result<Vec<f64>, RobotError> {
        let seed = Self::joints_array(seed_rad)?;
        if !pose_is_finite(base_from_tcp) {
            return Err(RobotError::NonFinitePose);
        }
        let base_from_tool0 = base_from_tcp * self.tool0_from_tcp.inverse();
        let solutions = self.allowed_solutions(&base_from_tool0, wrap_to_pi(seed[5]));
        nearest_solution(&solutions, &seed)
            .map(|q| q.to_vec())
            .ok_or(RobotError::Unreachable {
                robot: "ur5",
                distance_m: axis_distance_m(base_from_tcp),
                reach_m: UR5_REACH_M,
            })
    }
}

/// The UR5's q = 0 tool0 pose, derived from the DH table: the arm lies along −x, so
/// tool0 sits at (a2 + a3, −(d4 + d6), d1 − d5) with its axes x = x_base, y = z_base,
/// z = −y_base (a +90° rotation about x).
pub fn zero_pose_tool0_position_m() -> [f64; 3] {
    [
        UR5_A2_M + UR5_A3_M,
        -(UR5_D4_M + UR5_D6_M),
        UR5_D1_M - UR5_D5_M,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use std::f64::consts::PI;

    fn assert_pose_close(a: &Isometry3<f64>, b: &Isometry3<f64>, tol: f64) {
        let (dp, dr) = pose_distance(a, b);
        assert!(dp <= tol && dr <= tol, "pose off by {dp:e} m, {dr:e} rad");
    }

    #[test]
    fn zero_configuration_matches_dh_derivation() {
        // q = 0: (-0.81725, -0.19145, -0.005491) m, R = Rx(+90°). Robotics Toolbox's DH UR5
        // model prints the same layout at qz (with its own rounded table).
        let pose = fk_base_from_tool0(&[0.0; 6]);
        let p = pose.translation.vector;
        assert!((p - Vector3::new(-0.81725, -0.19145, -0.005491)).norm() < 1e-12);
        let expected = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
        assert!(pose.rotation.angle_to(&expected) < 1e-12);
        let [x, y, z] = zero_pose_tool0_position_m();
        assert!((p - Vector3::new(x, y, z)).norm() < 1e-15);
    }

    #[test]
    fn upright_configuration_points_tool_along_base_z() {
        // q = (0, -π/2, 0, -π/2, 0, 0): the arm stands straight up; tool0 is at
        // (0, -(d4 + d6), d1 - a2 - a3 + d5) with its z axis along -y of base.
        let q = [0.0, -FRAC_PI_2, 0.0, -FRAC_PI_2, 0.0, 0.0];
        let p = fk_base_from_tool0(&q).translation.vector;
        let expected = Vector3::new(
            0.0,
            -(UR5_D4_M + UR5_D6_M),
            UR5_D1_M - UR5_A2_M - UR5_A3_M + UR5_D5_M,
        );
        assert!((p - expected).norm() < 1e-12, "{p:?}");
    }

    #[test]
    fn home_configuration_points_down() {
        // Upper arm straight up (a2 along +z), forearm level along −x (a3), wrist 1 turning
        // the wrist down: tool0 at (a3 − d5, −d4, d1 − a2 − d6) = (−0.4869, −0.10915, 0.431859).
        let pose = fk_base_from_tool0(&UR5_HOME_RAD);
        let expected = Vector3::new(
            UR5_A3_M - UR5_D5_M,
            -UR5_D4_M,
            UR5_D1_M - UR5_A2_M - UR5_D6_M,
        );
        assert!(
            (pose.translation.vector - expected).norm() < 1e-12,
            "{pose:?}"
        );
    }

    #[test]
    fn compact_pose_has_eight_solutions_all_reaching_it() {
        let q = [0.3, -1.1, 2.0, -1.9, -1.2, 0.4];
        let pose = fk_base_from_tool0(&q);
        let solutions = ik_all(&pose);
        assert_eq!(solutions.len(), 8);
        for s in &solutions {
            assert_pose_close(&fk_base_from_tool0(s), &pose, 1e-9);
        }
        let nearest = ik_nearest(&pose, &q).unwrap();
        for (a, b) in nearest.iter().zip(&q) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn outstretched_pose_has_only_the_wrist_flips_that_fit() {
        // With the elbow at 1.3 rad and this wrist, flipping the wrist moves the wrist-1 centre
        // out of the planar arm's reach: 4 solutions, the generating one among them.
        let q = [0.3, -1.1, 1.3, -1.9, -1.2, 0.4];
        let pose = fk_base_from_tool0(&q);
        let solutions = ik_all(&pose);
        assert_eq!(solutions.len(), 4);
        assert!(
            solutions
                .iter()
                .any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9))
        );
    }

    #[test]
    fn wrist_singular_pose_uses_hint_for_theta6() {
        let q = [0.2, -1.0, 1.2, -0.7, 0.0, 0.9];
        let pose = fk_base_from_tool0(&q);
        let solution = ik_nearest(&pose, &q).expect("singular pose is reachable");
        assert_pose_close(&fk_base_from_tool0(&solution), &pose, 1e-9);
        assert!((solution[5] - 0.9).abs() < 1e-12);
        assert!(!ik_all(&pose).is_empty());
    }

    #[test]
    fn far_and_axis_poses_are_unreachable() {
        let far = Isometry3::translation(1.5, 0.0, 0.2);
        assert!(ik_all(&far).is_empty());
        // Wrist centre on the base z axis, closer than d4: no θ1 exists.
        let on_axis = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.5 + UR5_D6_M),
            UnitQuaternion::identity(),
        );
        assert!(ik_all(&on_axis).is_empty());
    }

    #[test]
    fn non_finite_input_gives_nothing() {
        let nan_pose = Isometry3::translation(f64::NAN, 0.0, 0.3);
        assert!(ik_all(&nan_pose).is_empty());
        let pose = fk_base_from_tool0(&[0.1; 6]);
        assert!(ik_nearest(&pose, &[f64::NAN; 6]).is_none());
        assert!(ik_all_with_hint(&pose, f64::INFINITY).is_empty());
        let robot = Ur5::default();
        assert!(matches!(
            robot.fk(&[0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0]),
            Err(RobotError::NonFiniteJoint {
                joint: "elbow_joint",
                ..
            })
        ));
        assert!(matches!(
            robot.fk(&[0.0; 5]),
            Err(RobotError::JointCount {
                expected: 6,
                got: 5,
                ..
            })
        ));
    }

    #[test]
    fn nearest_unwraps_across_pi() {
        // A seed just below +π on joint 1: a solution at -π + 0.05 is reported as π + 0.05.
        let q = [PI + 0.05, -1.1, 1.3, -1.9, -1.2, 0.4];
        let pose = fk_base_from_tool0(&q);
        let seed = [PI - 0.01, -1.1, 1.3, -1.9, -1.2, 0.4];
        let solution = ik_nearest(&pose, &seed).unwrap();
        assert!((solution[0] - (PI + 0.05)).abs() < 1e-9, "{solution:?}");
    }

    #[test]
    fn a_link_floor_drops_the_solutions_reaching_under_it() {
        // A tool-down pose low in front of the base, as a grasp on the table: of its solutions,
        // some fold the upper arm back over the shoulder and put the elbow under the table.
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
        let tcp = Isometry3::from_parts(Translation3::new(0.45, 0.1, 0.02), down);
        let arm = Ur5::with_tcp(Isometry3::translation(0.0, 0.0, 0.15));
        let tool0 = tcp * arm.tool0_from_tcp.inverse();
        let under: Vec<Ur5Joints> = ik_all(&tool0)
            .into_iter()
            .filter(|q| lowest_link_z_m(q) < 0.0)
            .collect();
        assert!(!under.is_empty());
        // Seeded right on such a solution, the plain arm takes it; the floored one does not.
        let seed = under[0];
        let plain = arm.ik(&tcp, &seed).unwrap();
        assert!(lowest_link_z_m(&plain.clone().try_into().unwrap()) < 0.0);
        let floored = arm.clone().above(0.05);
        let q: Ur5Joints = floored.ik(&tcp, &seed).unwrap().try_into().unwrap();
        assert!(lowest_link_z_m(&q) >= 0.05, "{q:?}");
        assert_pose_close(&(fk_base_from_tool0(&q) * arm.tool0_from_tcp), &tcp, 1e-9);
        // A floor above everything the pose allows: no solution, with the distance and reach.
        assert_eq!(
            arm.above(1.0).ik(&tcp, &seed).unwrap_err().to_string(),
            "ur5: no inverse-kinematics solution 0.461 m from the base axis (reach 0.850 m)"
        );
    }

    #[test]
    fn the_elbow_stays_within_half_a_turn() {
        // An elbow at −2.9 rad seen from a seed at +3.5: 2π up would be nearer (3.38 rad), but
        // the elbow cannot pass π; another joint still unwraps by 2π towards its seed.
        let q = [0.3, -1.1, -2.9, -1.9, -1.2, -5.0];
        let seed = [0.3, -1.1, 3.5, -1.9, -1.2, 1.2];
        let unwrapped = unwrap_toward(&q, &seed).unwrap();
        assert!((unwrapped[2] + 2.9).abs() < 1e-12, "{unwrapped:?}");
        assert!((unwrapped[5] - (TAU - 5.0)).abs() < 1e-12, "{unwrapped:?}");
    }

    #[test]
    fn tool_offset_is_applied_both_ways() {
        let tool0_from_tcp = Isometry3::translation(0.0, 0.0, 0.15);
        let robot = Ur5::with_tcp(tool0_from_tcp);
        let q = [0.1, -1.3, 1.5, -1.8, -1.57, 0.2];
        let base_from_tcp = robot.fk(&q).unwrap();
        let tool0 = fk_base_from_tool0(&q);
        assert_pose_close(&(tool0 * tool0_from_tcp), &base_from_tcp, 1e-15);
        let back = robot.ik(&base_from_tcp, &q).unwrap();
        assert_pose_close(&robot.fk(&back).unwrap(), &base_from_tcp, 1e-9);
    }
}
