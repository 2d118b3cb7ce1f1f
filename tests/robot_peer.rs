//! `duplo_batch::robot` against a peer: Robotics Toolbox for Python 1.5.0, its robots built from
//! the same published DH tables. The toolbox is too heavy for every CI run (~500 MB), so its
//! answers are committed in `tests/data/robot_rtb_peer.json`; `scripts/robot_peer_rtb.py` says
//! how to regenerate them.

use duplo_batch::robot::panda::{self, PANDA_JOINT_LIMITS_RAD, PandaJoints};
use duplo_batch::robot::ur5::{self, Ur5Joints};
use duplo_batch::robot::{Panda, pose_distance, wrap_to_pi};
use nalgebra::{Isometry3, Matrix4, Rotation3};
use serde::Deserialize;

const PEER_JSON: &str = include_str!("data/robot_rtb_peer.json");

#[derive(Deserialize)]
struct PeerFile {
    roboticstoolbox_version: String,
    ur5: Vec<Ur5Record>,
    panda: Vec<PandaRecord>,
}

#[derive(Deserialize)]
struct Ur5Record {
    q_rad: Ur5Joints,
    base_from_tool0: [[f64; 4]; 4],
}

#[derive(Deserialize)]
struct PandaRecord {
    q_rad: PandaJoints,
    base_from_flange: [[f64; 4]; 4],
    base_from_tcp: [[f64; 4]; 4],
    jacobian_tcp_in_base: [[f64; 7]; 6],
}

fn peer() -> PeerFile {
    serde_json::from_str(PEER_JSON).expect("peer file parses")
}

fn to_matrix(rows: &[[f64; 4]; 4]) -> Matrix4<f64> {
    Matrix4::from_fn(|r, c| rows[r][c])
}

fn to_isometry(rows: &[[f64; 4]; 4]) -> Isometry3<f64> {
    let m = to_matrix(rows);
    let rotation = Rotation3::from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned());
    Isometry3::from_parts(
        nalgebra::Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rotation.into(),
    )
}

fn max_abs_difference(a: &Isometry3<f64>, rows: &[[f64; 4]; 4]) -> f64 {
    (a.to_homogeneous() - to_matrix(rows)).amax()
}

#[test]
fn peer_file_is_the_documented_version_and_size() {
    let peer = peer();
    assert_eq!(peer.roboticstoolbox_version, "1.5.0");
    assert_eq!(peer.ur5.len(), 41);
    assert_eq!(peer.panda.len(), 42);
}

#[test]
fn ur5_fk_matches_the_toolbox() {
    let worst = peer()
        .ur5
        .iter()
        .map(|r| max_abs_difference(&ur5::fk_base_from_tool0(&r.q_rad), &r.base_from_tool0))
        .fold(0.0, f64::max);
    eprintln!("ur5 fk vs toolbox: worst element difference {worst:e}");
    assert!(worst < 1e-12);
}

#[test]
fn ur5_ik_solutions_reach_the_toolbox_pose() {
    for record in peer().ur5 {
        let target = to_isometry(&record.base_from_tool0);
        let solutions = ur5::ik_all(&target);
        assert!(!solutions.is_empty());
        for s in &solutions {
            let (dp, dr) = pose_distance(&ur5::fk_base_from_tool0(s), &target);
            assert!(
                dp < 1e-9 && dr < 1e-9,
                "{:?}: {dp:e} m {dr:e} rad",
                record.q_rad
            );
        }
        if record.q_rad[4].sin().abs() > 1e-6 {
            let found = solutions.iter().any(|s| {
                s.iter()
                    .zip(&record.q_rad)
                    .all(|(a, b)| wrap_to_pi(a - b).abs() < 1e-6)
            });
            assert!(found, "{:?} not among the solutions", record.q_rad);
        }
    }
}

#[test]
fn panda_fk_and_jacobian_match_the_toolbox() {
    let robot = Panda::default();
    let mut worst_pose: f64 = 0.0;
    let mut worst_jacobian: f64 = 0.0;
    for record in peer().panda {
        let q = record.q_rad;
        worst_pose = worst_pose
            .max(max_abs_difference(
                &panda::fk_base_from_flange(&q),
                &record.base_from_flange,
            ))
            .max(max_abs_difference(
                &robot.base_from_tcp(&q),
                &record.base_from_tcp,
            ));
        let jac = panda::jacobian(&q, &robot.flange_from_tcp);
        for (r, row) in record.jacobian_tcp_in_base.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                worst_jacobian = worst_jacobian.max((jac[(r, c)] - value).abs());
            }
        }
    }
    eprintln!("panda vs toolbox: worst pose element {worst_pose:e}, Jacobian {worst_jacobian:e}");
    assert!(worst_pose < 1e-12 && worst_jacobian < 1e-12);
}

#[test]
fn panda_ik_reaches_the_toolbox_pose_from_a_nearby_seed() {
    let robot = Panda::default();
    for record in peer().panda {
        let target = to_isometry(&record.base_from_tcp);
        let seed = record.q_rad.map(|v| v + 0.05);
        let within_limits = record
            .q_rad
            .iter()
            .zip(&PANDA_JOINT_LIMITS_RAD)
            .all(|(v, limit)| limit.contains(*v));
        if !within_limits {
            // q = 0 (straight up) needs joint 4 at 0, outside [-3.0718, -0.0698]: at full
            // stretch no configuration within the limits reaches it.
            assert!(robot.ik_from_seed(&target, &seed).is_err());
            continue;
        }
        let q = robot
            .ik_from_seed(&target, &seed)
            .unwrap_or_else(|e| panic!("{:?}: {e}", record.q_rad));
        let (dp, dr) = pose_distance(&robot.base_from_tcp(&q), &target);
        assert!(
            dp < 1e-6 && dr < 1e-6,
            "{:?}: {dp:e} m {dr:e} rad",
            record.q_rad
        );
    }
}
