//! Kinematics of `duplo_batch::robot` through its public API: FK/IK round trips over many
//! random configurations, published reference poses, unreachable poses, and the continuity of
//! a Cartesian descent over the Duplo plate.

use std::f64::consts::{FRAC_PI_2, PI};

use duplo_batch::robot::panda::{self, PANDA_JOINT_LIMITS_RAD, PANDA_READY_RAD};
use duplo_batch::robot::trajectory::{JointTrajectory, linear_motion};
use duplo_batch::robot::ur5::{self, Ur5Joints};
use duplo_batch::robot::{
    LinearMotionConfig, Panda, Robot, RobotError, RobotModel, Ur5, pose_distance, wrap_to_pi,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const UR5_TOLERANCE: f64 = 1e-9;
const PANDA_TOLERANCE: f64 = 1e-6;

fn random_ur5_q(rng: &mut ChaCha8Rng) -> Ur5Joints {
    std::array::from_fn(|_| rng.random_range(-PI..PI))
}

/// A configuration inside the Panda's limits, 0.05 rad clear of each.
fn random_panda_q(rng: &mut ChaCha8Rng) -> [f64; 7] {
    std::array::from_fn(|i| {
        let l = PANDA_JOINT_LIMITS_RAD[i];
        rng.random_range(l.lower + 0.05..l.upper - 0.05)
    })
}

fn max_joint_difference_wrapped(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| wrap_to_pi(x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn ur5_every_analytic_solution_reaches_the_pose_and_includes_the_generator() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0005);
    let mut worst_position_m: f64 = 0.0;
    let mut worst_rotation_rad: f64 = 0.0;
    let mut solution_count = 0;
    let configurations = 5000;
    for _ in 0..configurations {
        let q = random_ur5_q(&mut rng);
        let pose = ur5::fk_base_from_tool0(&q);
        let solutions = ur5::ik_all(&pose);
        assert!(
            (1..=8).contains(&solutions.len()),
            "{q:?}: {} solutions",
            solutions.len()
        );
        for s in &solutions {
            let (dp, dr) = pose_distance(&ur5::fk_base_from_tool0(s), &pose);
            worst_position_m = worst_position_m.max(dp);
            worst_rotation_rad = worst_rotation_rad.max(dr);
        }
        solution_count += solutions.len();
        // Completeness: the configuration that made the pose is one of the solutions (away
        // from the wrist singularity, where θ6 is free).
        if q[4].sin().abs() > 1e-6 {
            let closest = solutions
                .iter()
                .map(|s| max_joint_difference_wrapped(s, &q))
                .fold(f64::INFINITY, f64::min);
            assert!(
                closest < 1e-6,
                "{q:?} not among its solutions ({closest:e})"
            );
        }
    }
    eprintln!(
        "ur5: {configurations} poses, {solution_count} solutions, worst {worst_position_m:e} m, \
         {worst_rotation_rad:e} rad"
    );
    assert!(worst_position_m < UR5_TOLERANCE && worst_rotation_rad < UR5_TOLERANCE);
}

#[test]
fn ur5_nearest_solution_from_the_generator_is_the_generator() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..1000 {
        let q = random_ur5_q(&mut rng);
        if q[4].sin().abs() < 1e-6 {
            continue;
        }
        let solution = ur5::ik_nearest(&ur5::fk_base_from_tool0(&q), &q).unwrap();
        let diff = solution
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-6, "{q:?} → {solution:?}");
    }
}

#[test]
fn ur5_zero_configuration_matches_published_dh_numbers() {
    // UR's DH table (CB3 UR5): with every joint at 0 the arm lies along −x of base, so tool0 is
    // at (a2 + a3, −(d4 + d6), d1 − d5) = (−0.81725, −0.19145, −0.005491) m with R = Rx(90°).
    // (Robotics Toolbox's DH UR5, whose table rounds d1, a3, d4, prints
    // (−0.81725, −0.19145, −0.005191) at qz: the same layout.)
    let pose = RobotModel::Ur5.robot().fk(&[0.0; 6]).unwrap();
    let expected = Isometry3::from_parts(
        Translation3::new(-0.81725, -0.19145, -0.005491),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
    );
    let (dp, dr) = pose_distance(&pose, &expected);
    assert!(dp < 1e-12 && dr < 1e-12, "{dp:e} m, {dr:e} rad");
}

#[test]
fn panda_ready_pose_matches_published_numbers() {
    // Franka's DH table at the franka_ros "ready" pose (0, −π/4, 0, −3π/4, 0, π/2, π/4): flange
    // at (0.306891, 0, 0.590282) m pointing down (the commonly quoted (0.307, 0, 0.590));
    // Franka Hand TCP 0.1034 m further along the flange z: (0.306891, 0, 0.486882) m, with
    // R = diag(1, −1, −1).
    let flange = panda::fk_base_from_flange(&PANDA_READY_RAD);
    assert!(
        (flange.translation.vector - Vector3::new(0.306_890_566_593, 0.0, 0.590_282_052_303))
            .norm()
            < 1e-11
    );
    let tcp = RobotModel::Panda.robot().fk(&PANDA_READY_RAD).unwrap();
    let expected = Isometry3::from_parts(
        Translation3::new(0.306_890_566_593, 0.0, 0.486_882_052_303),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
    );
    let (dp, dr) = pose_distance(&tcp, &expected);
    assert!(dp < 1e-11 && dr < 1e-11, "{dp:e} m, {dr:e} rad");
}

#[test]
fn panda_numeric_ik_round_trips_from_nearby_seeds() {
    let robot = Panda::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0007);
    let mut worst_position_m: f64 = 0.0;
    let mut worst_rotation_rad: f64 = 0.0;
    let configurations = 1000;
    for _ in 0..configurations {
        let q = random_panda_q(&mut rng);
        let target = robot.base_from_tcp(&q);
        // A seed 0.1 rad off per joint, as a previous trajectory sample would be at most.
        let seed: [f64; 7] = std::array::from_fn(|i| q[i] + rng.random_range(-0.1..0.1));
        let solution = robot
            .ik_from_seed(&target, &seed)
            .unwrap_or_else(|e| panic!("{q:?} from {seed:?}: {e}"));
        for (v, limit) in solution.iter().zip(&PANDA_JOINT_LIMITS_RAD) {
            assert!(limit.contains(*v), "{solution:?} outside the limits");
        }
        let (dp, dr) = pose_distance(&robot.base_from_tcp(&solution), &target);
        worst_position_m = worst_position_m.max(dp);
        worst_rotation_rad = worst_rotation_rad.max(dr);
    }
    eprintln!(
        "panda: {configurations} poses, worst {worst_position_m:e} m, {worst_rotation_rad:e} rad"
    );
    assert!(worst_position_m < PANDA_TOLERANCE && worst_rotation_rad < PANDA_TOLERANCE);
}

#[test]
fn panda_ik_from_ready_reaches_poses_over_the_plate() {
    // Seeded from "ready" only (no nearby seed), tool pointing down over the workspace.
    let robot = Panda::default();
    for (x, y, z) in [
        (0.4, 0.0, 0.1),
        (0.5, 0.2, 0.15),
        (0.35, -0.25, 0.05),
        (0.6, 0.0, 0.3),
    ] {
        let target = Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
        );
        let q = robot.ik(&target, &PANDA_READY_RAD).unwrap();
        let (dp, dr) = pose_distance(&robot.fk(&q).unwrap(), &target);
        assert!(
            dp < PANDA_TOLERANCE && dr < PANDA_TOLERANCE,
            "({x}, {y}, {z})"
        );
    }
}

#[test]
fn unreachable_and_non_finite_poses_are_rejected() {
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    let far = Isometry3::from_parts(Translation3::new(1.4, 0.3, 0.2), down);
    let ur5 = Ur5::default();
    assert!(ur5::ik_all(&far).is_empty());
    let err = ur5.ik(&far, &[0.0; 6]).unwrap_err();
    assert_eq!(
        err,
        RobotError::Unreachable {
            robot: "ur5",
            distance_m: 1.4f64.hypot(0.3),
            reach_m: 0.85
        }
    );
    assert_eq!(
        err.to_string(),
        "ur5: no inverse-kinematics solution 1.432 m from the base axis (reach 0.850 m)"
    );
    let panda = Panda::default();
    assert!(matches!(
        panda.ik(&far, &PANDA_READY_RAD),
        Err(RobotError::IkNotConverged { .. })
    ));
    let mut nan_rotation = far;
    nan_rotation.rotation =
        UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
    assert_eq!(
        ur5.ik(&nan_rotation, &[0.0; 6]),
        Err(RobotError::NonFinitePose)
    );
    assert_eq!(
        panda.ik(&nan_rotation, &PANDA_READY_RAD),
        Err(RobotError::NonFinitePose)
    );
    assert!(matches!(
        panda.fk(&[0.0; 6]),
        Err(RobotError::JointCount {
            expected: 7,
            got: 6,
            ..
        })
    ));
}

/// The joint trajectory of a straight vertical 5 cm descent onto (0.4, 0, 0.1) m, tool down.
fn descent(robot: &dyn Robot, seed: &[f64]) -> (JointTrajectory, Isometry3<f64>, Isometry3<f64>) {
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    let above = Isometry3::from_parts(Translation3::new(0.4, 0.0, 0.15), down);
    let at_plate = Isometry3::from_parts(Translation3::new(0.4, 0.0, 0.1), down);
    let q_start = robot.ik(&above, seed).unwrap();
    let config = LinearMotionConfig {
        max_speed_mps: 0.05,
        ..LinearMotionConfig::default()
    };
    let trajectory = linear_motion(robot, &q_start, &at_plate, &config).unwrap();
    (trajectory, above, at_plate)
}

fn check_descent(robot: &dyn Robot, seed: &[f64], pose_tolerance: f64) -> f64 {
    let (trajectory, above, at_plate) = descent(robot, seed);
    let rate_hz = robot.joint_state_rate_hz();
    let max_step_rad = LinearMotionConfig::default().max_joint_speed_radps / rate_hz;
    let samples = &trajectory.samples;
    // 1.875 × 0.05 m / 0.05 m/s = 1.875 s of motion.
    assert_eq!(samples.len(), (1.875 * rate_hz).ceil() as usize + 1);
    let period_nanos = (1e9 / rate_hz).round() as i64;
    let mut largest_step_rad: f64 = 0.0;
    for (k, pair) in samples.windows(2).enumerate() {
        assert_eq!(
            pair[1].time_from_start_nanos - pair[0].time_from_start_nanos,
            period_nanos
        );
        for (a, b) in pair[0].q_rad.iter().zip(&pair[1].q_rad) {
            largest_step_rad = largest_step_rad.max((b - a).abs());
        }
        let p0 = pair[0].base_from_tcp.translation.vector;
        let p1 = pair[1].base_from_tcp.translation.vector;
        assert!(p1.z <= p0.z + 1e-15, "sample {k} moves up");
        assert!(
            (p1 - p0).norm() <= 0.05 / rate_hz + 1e-12,
            "sample {k} too fast"
        );
    }
    assert!(
        largest_step_rad <= max_step_rad,
        "{largest_step_rad} rad step"
    );
    for sample in samples {
        let reached = robot.fk(&sample.q_rad).unwrap();
        let (dp, dr) = pose_distance(&reached, &sample.base_from_tcp);
        assert!(
            dp < pose_tolerance && dr < pose_tolerance,
            "{dp:e} m, {dr:e} rad"
        );
        let p = reached.translation.vector;
        assert!((p.x - 0.4).abs() < pose_tolerance && p.y.abs() < pose_tolerance);
    }
    let (dp, _) = pose_distance(&samples[0].base_from_tcp, &above);
    assert!(dp < pose_tolerance);
    let (dp, dr) = pose_distance(&samples.last().unwrap().base_from_tcp, &at_plate);
    assert!(dp < 1e-12 && dr < 1e-12);
    largest_step_rad
}

#[test]
fn ur5_descent_over_the_plate_is_continuous_at_125_hz() {
    let seed = [0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0];
    let step = check_descent(&Ur5::default(), &seed, UR5_TOLERANCE);
    eprintln!("ur5 descent: largest joint step {step:.6} rad per 8 ms sample");
}

#[test]
fn panda_descent_over_the_plate_is_continuous_at_250_hz() {
    let step = check_descent(&Panda::default(), &PANDA_READY_RAD, PANDA_TOLERANCE);
    eprintln!("panda descent: largest joint step {step:.6} rad per 4 ms sample");
}

fn ur5_joints() -> impl Strategy<Value = Ur5Joints> {
    proptest::array::uniform6(-2.0 * PI..2.0 * PI)
}

fn panda_joints_and_offsets() -> impl Strategy<Value = ([f64; 7], [f64; 7])> {
    let joints = PANDA_JOINT_LIMITS_RAD.map(|l| l.lower + 0.05..l.upper - 0.05);
    (joints, proptest::array::uniform7(-0.1..0.1f64))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn ur5_ik_of_fk_has_the_same_pose(q in ur5_joints(), seed in ur5_joints()) {
        let robot = Ur5::default();
        let pose = robot.fk(&q).unwrap();
        let solution = robot.ik(&pose, &seed).unwrap();
        let (dp, dr) = pose_distance(&robot.fk(&solution).unwrap(), &pose);
        prop_assert!(dp < UR5_TOLERANCE && dr < UR5_TOLERANCE, "{dp:e} m, {dr:e} rad");
        for (v, limit) in solution.iter().zip(robot.joint_limits_rad()) {
            prop_assert!(limit.contains(*v));
        }
    }

    #[test]
    fn panda_ik_of_fk_has_the_same_pose((q, offset) in panda_joints_and_offsets()) {
        let robot = Panda::default();
        let pose = robot.fk(&q).unwrap();
        let seed: Vec<f64> = q.iter().zip(&offset).map(|(a, b)| a + b).collect();
        let solution = robot.ik(&pose, &seed).unwrap();
        let (dp, dr) = pose_distance(&robot.fk(&solution).unwrap(), &pose);
        prop_assert!(dp < PANDA_TOLERANCE && dr < PANDA_TOLERANCE, "{dp:e} m, {dr:e} rad");
    }

    #[test]
    fn fk_and_ik_never_panic_or_return_non_finite(
        values in proptest::collection::vec(prop_oneof![
            any::<f64>(),
            -10.0..10.0f64,
            Just(f64::NAN),
            Just(f64::INFINITY),
        ], 0..9),
        position in proptest::array::uniform3(-3.0..3.0f64),
        axis_angle in proptest::array::uniform3(-4.0..4.0f64),
    ) {
        let pose = Isometry3::new(Vector3::from(position), Vector3::from(axis_angle));
        for model in [RobotModel::Ur5, RobotModel::Panda] {
            let robot = model.robot();
            if let Ok(p) = robot.fk(&values) {
                prop_assert!(p.translation.vector.iter().all(|v| v.is_finite()));
            }
            if let Ok(q) = robot.ik(&pose, &values) {
                prop_assert!(q.iter().all(|v| v.is_finite()));
                let (dp, _) = pose_distance(&robot.fk(&q).unwrap(), &pose);
                prop_assert!(dp < PANDA_TOLERANCE);
            }
        }
    }
}

#[test]
fn panda_ik_converges_where_the_answer_has_joints_on_their_limits() {
    // Regression: with clamping alone, a joint pinned on its limit threw away its share of
    // every step and the solver stalled ~1e-5 rad short (seen on a transport over the plate).
    let robot = Panda::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0x11_4717);
    let mut failures = Vec::new();
    for case in 0..300 {
        let mut q = random_panda_q(&mut rng);
        let pinned = case % 7;
        let limit = PANDA_JOINT_LIMITS_RAD[pinned];
        q[pinned] = if case % 2 == 0 {
            limit.upper
        } else {
            limit.lower
        };
        let target = robot.base_from_tcp(&q);
        let seed: [f64; 7] = std::array::from_fn(|i| q[i] + rng.random_range(-0.1..0.1));
        match robot.ik_from_seed(&target, &seed) {
            Ok(solution) => {
                let (dp, dr) = pose_distance(&robot.base_from_tcp(&solution), &target);
                assert!(dp < PANDA_TOLERANCE && dr < PANDA_TOLERANCE);
            }
            Err(e) => failures.push(format!("{q:?}: {e}")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures: {:?}",
        failures.len(),
        &failures[..failures.len().min(3)]
    );
}

/// A tool-down pose over the workspace with a random yaw, as a transport waypoint.
fn random_tool_down_pose(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let position = Translation3::new(
        rng.random_range(0.3..0.6),
        rng.random_range(-0.3..0.3),
        rng.random_range(0.05..0.3),
    );
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-1.5..1.5));
    Isometry3::from_parts(
        position,
        yaw * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
    )
}

#[test]
fn transports_between_random_tool_down_poses_are_continuous() {
    let robots: [(Box<dyn Robot>, Vec<f64>, f64); 2] = [
        (
            Box::new(Ur5::default()),
            vec![0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0],
            UR5_TOLERANCE,
        ),
        (
            Box::new(Panda::default()),
            PANDA_READY_RAD.to_vec(),
            PANDA_TOLERANCE,
        ),
    ];
    let config = LinearMotionConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0x7a05);
    for (robot, home, tolerance) in robots {
        let max_step_rad = config.max_joint_speed_radps / robot.joint_state_rate_hz();
        for _ in 0..60 {
            let from = random_tool_down_pose(&mut rng);
            let to = random_tool_down_pose(&mut rng);
            let q_start = robot.ik(&from, &home).unwrap();
            let trajectory = linear_motion(robot.as_ref(), &q_start, &to, &config)
                .unwrap_or_else(|e| panic!("{}: {e}", robot.name()));
            for pair in trajectory.samples.windows(2) {
                for (a, b) in pair[0].q_rad.iter().zip(&pair[1].q_rad) {
                    assert!((b - a).abs() <= max_step_rad);
                }
            }
            for sample in &trajectory.samples {
                let (dp, dr) =
                    pose_distance(&robot.fk(&sample.q_rad).unwrap(), &sample.base_from_tcp);
                assert!(dp < tolerance && dr < tolerance);
            }
        }
    }
}

fn motion_limit() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        0.05..2.0f64,
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e-300),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn linear_motions_never_panic(
        speed_mps in motion_limit(),
        angular_radps in motion_limit(),
        joint_radps in motion_limit(),
        goal_position in proptest::array::uniform3(-1.5..1.5f64),
        goal_axis_angle in proptest::array::uniform3(-4.0..4.0f64),
    ) {
        let config = LinearMotionConfig {
            max_speed_mps: speed_mps,
            max_angular_speed_radps: angular_radps,
            max_joint_speed_radps: joint_radps,
            ..LinearMotionConfig::default()
        };
        let goal = Isometry3::new(Vector3::from(goal_position), Vector3::from(goal_axis_angle));
        let ur5_home = [0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0];
        for (robot, home) in [
            (RobotModel::Ur5.robot(), ur5_home.to_vec()),
            (RobotModel::Panda.robot(), PANDA_READY_RAD.to_vec()),
        ] {
            if let Ok(trajectory) = linear_motion(robot.as_ref(), &home, &goal, &config) {
                let last = trajectory.last_q_rad().unwrap();
                prop_assert!(last.iter().all(|v| v.is_finite()));
            }
        }
    }
}
