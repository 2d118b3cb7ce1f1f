//! Sync cost: a TF lookup chained through static and dynamic edges (interpolated, in a buffer of
//! 3 000 tool samples like a 24 s fixture at 125 Hz), building that buffer, and pairing 10 000
//! colour frames with their depth frames by stamp (`cargo bench --bench sync`).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use duplo_batch::msg::TransformStamped;
use duplo_batch::sync::{FrameMeta, ImageKind, TfBuffer, TfKind, TfOptions, pair_by_stamp};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

const SAMPLES: i64 = 3_000;
const PERIOD_NS: i64 = 8_000_000;

fn transforms() -> Vec<(TransformStamped, TfKind)> {
    let camera = Isometry3::from_parts(
        Translation3::new(0.5, 0.0, 0.8),
        UnitQuaternion::from_euler_angles(3.0, 0.1, 1.5),
    );
    let plate = Isometry3::translation(0.4, 0.1, 0.0);
    let mut all = vec![
        (
            TransformStamped::from_pose(0, "base", "camera", &camera),
            TfKind::Static,
        ),
        (
            TransformStamped::from_pose(0, "base", "assembly_plate", &plate),
            TfKind::Static,
        ),
    ];
    for i in 0..SAMPLES {
        let s = i as f64 * 0.001;
        let tool = Isometry3::from_parts(
            Translation3::new(0.3 + s, 0.1, 0.4),
            UnitQuaternion::from_euler_angles(s, 2.0 * s, 0.5),
        );
        all.push((
            TransformStamped::from_pose(i * PERIOD_NS, "base", "tool0", &tool),
            TfKind::Dynamic,
        ));
    }
    all
}

fn build(all: &[(TransformStamped, TfKind)]) -> TfBuffer {
    let mut tf = TfBuffer::new(TfOptions::default());
    for (t, kind) in all {
        tf.insert(t, *kind).expect("valid");
    }
    tf
}

fn frames(n: i64, offset_ns: i64) -> Vec<FrameMeta> {
    (0..n)
        .map(|i| FrameMeta {
            channel: 0,
            log_time_ns: i * 33_333_333,
            rank: 0,
            stamp_ns: i * 33_333_333 + offset_ns * (i % 3),
            frame_id: "camera".into(),
            kind: ImageKind::Raw,
        })
        .collect()
}

fn sync(c: &mut Criterion) {
    let all = transforms();
    let tf = build(&all);
    let mid = (SAMPLES / 2) * PERIOD_NS + PERIOD_NS / 3;
    c.bench_function("tf/lookup_camera_from_tool0_interpolated", |b| {
        b.iter(|| tf.lookup(black_box("camera"), black_box("tool0"), black_box(mid)))
    });
    c.bench_function("tf/lookup_camera_from_assembly_plate_static", |b| {
        b.iter(|| {
            tf.lookup(
                black_box("camera"),
                black_box("assembly_plate"),
                black_box(mid),
            )
        })
    });
    c.bench_function("tf/build_3000_samples", |b| {
        b.iter(|| build(black_box(&all)))
    });
    let color = frames(10_000, 0);
    let depth = frames(10_000, 2_000_000);
    c.bench_function("rgbd/pair_10000_frames", |b| {
        b.iter(|| pair_by_stamp(black_box(&color), black_box(&depth), 10_000_000))
    });
}

criterion_group!(benches, sync);
criterion_main!(benches);
