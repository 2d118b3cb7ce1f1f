//! Kinematics cost: UR5 FK and analytic IK (all solutions, nearest), Panda FK and numeric IK from
//! a nearby seed, and a 5 cm Cartesian descent at each arm's joint-state rate
//! (`cargo bench --bench robot`).

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use duplo_batch::robot::panda::PANDA_READY_RAD;
use duplo_batch::robot::ur5;
use duplo_batch::robot::{LinearMotionConfig, Panda, Robot, Ur5, linear_motion};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn down_at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
    )
}

fn kinematics(c: &mut Criterion) {
    let q_ur5 = [0.3, -1.1, 2.0, -1.9, -1.2, 0.4];
    let pose_ur5 = ur5::fk_base_from_tool0(&q_ur5);
    c.bench_function("ur5/fk", |b| {
        b.iter(|| ur5::fk_base_from_tool0(black_box(&q_ur5)))
    });
    c.bench_function("ur5/ik_all", |b| {
        b.iter(|| ur5::ik_all(black_box(&pose_ur5)))
    });
    c.bench_function("ur5/ik_nearest", |b| {
        b.iter(|| ur5::ik_nearest(black_box(&pose_ur5), &q_ur5))
    });

    let panda = Panda::default();
    let q_panda = [0.2, 0.1, -0.3, -1.9, 0.2, 2.1, 0.6];
    let pose_panda = panda.base_from_tcp(&q_panda);
    let seed = q_panda.map(|v| v + 0.01);
    c.bench_function("panda/fk", |b| {
        b.iter(|| panda.base_from_tcp(black_box(&q_panda)))
    });
    c.bench_function("panda/ik_seed_0.01rad", |b| {
        b.iter(|| panda.ik_from_seed(black_box(&pose_panda), &seed).unwrap())
    });

    let config = LinearMotionConfig {
        max_speed_mps: 0.05,
        ..LinearMotionConfig::default()
    };
    let robots: [(&str, Box<dyn Robot>, Vec<f64>); 2] = [
        (
            "ur5",
            Box::new(Ur5::default()),
            vec![0.0, -1.57, 1.57, -1.57, -1.57, 0.0],
        ),
        (
            "panda",
            Box::new(Panda::default()),
            PANDA_READY_RAD.to_vec(),
        ),
    ];
    for (name, robot, seed) in robots {
        let q_start = robot.ik(&down_at(0.4, 0.0, 0.15), &seed).unwrap();
        let goal = down_at(0.4, 0.0, 0.1);
        c.bench_function(&format!("{name}/descent_5cm"), |b| {
            b.iter(|| linear_motion(robot.as_ref(), black_box(&q_start), &goal, &config).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(1));
    targets = kinematics
}
criterion_main!(benches);
