//! Plane-stage cost on one 640x480 synth frame (`Workspace::example`, the D435-like camera of
//! `benches/synth_render.rs`, default depth noise), with the shipped pipeline's depth range and
//! RANSAC iterations and a 3 mm inlier distance (`cargo bench --bench perception_plane`):
//! - `perception_plane/depth_points`: back-projecting every pixel;
//! - `perception_plane/fit_planes_stride_1`: four planes from every pixel's point;
//! - `perception_plane/frame_stride_2`: depth points of every second pixel of every second row
//!   and four planes from them (what a frame costs at a quarter of the points).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::msg::image::{Gray16Image, Pixels};
use duplo_batch::perception::{DepthRange, PlaneOptions, depth_points, fit_planes};
use duplo_batch::pipeline::Pipeline;
use duplo_batch::synth::camera::CameraModel;
use duplo_batch::synth::render::{RenderConfig, Renderer};
use duplo_batch::synth::scene::{FrameScene, Workspace};

fn perception_plane(c: &mut Criterion) {
    let ws = Workspace::example();
    let eye = CameraModel::look_at([0.95, 0.0, 0.75], [0.45, 0.0, 0.0]);
    let cam = CameraModel::d435(640, 480, 30.0, eye).expect("valid camera");
    let renderer = Renderer::new(&ws, &cam, &RenderConfig::default()).expect("renders");
    let frame = renderer
        .render(&FrameScene::example(&ws, 100), 7)
        .expect("renders");
    let depth = Gray16Image::from_raw(frame.width, frame.height, frame.depth_mm).expect("sized");
    let depth = Pixels::Depth16(depth);
    let camera = cam.intrinsics;
    let pipeline = Pipeline::embedded("ur5-realsense").expect("shipped");
    let p = &pipeline.perception;
    let range = DepthRange {
        min_m: p.depth_min_m,
        max_m: p.depth_max_m,
    };
    let options = PlaneOptions {
        inlier_m: 0.003,
        iterations: p.plane_ransac_iterations,
        min_inliers: 500,
        max_planes: 4,
        seed: 0,
    };
    let points = depth_points(&depth, &camera, range, 1).expect("depth");

    let mut group = c.benchmark_group("perception_plane");
    group.measurement_time(Duration::from_secs(6));
    group.throughput(Throughput::Elements(1));
    group.bench_function("depth_points", |b| {
        b.iter(|| depth_points(black_box(&depth), &camera, range, 1).expect("depth"))
    });
    group.sample_size(10);
    group.bench_function("fit_planes_stride_1", |b| {
        b.iter(|| fit_planes(black_box(&points), &options).expect("fits"))
    });
    group.bench_function("frame_stride_2", |b| {
        b.iter(|| {
            let pts = depth_points(black_box(&depth), &camera, range, 2).expect("depth");
            fit_planes(&pts, &options).expect("fits")
        })
    });
    group.finish();
}

criterion_group!(benches, perception_plane);
criterion_main!(benches);
