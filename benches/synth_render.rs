//! Synth rendering cost at 640x480 on a realistic scene (two plates with 400 studs, 16 bricks,
//! a UR5 arm with a Robotiq 2F-85), with specular and the default depth noise (`cargo bench --bench
//! synth_render`):
//! - `synth_render/static_cache`: `Renderer::new`, drawing the workspace once;
//! - `synth_render/frame`: one frame over the cached static scene (what a recording pays per
//!   frame);
//! - `synth_render/frame_without_arm`: the same frame with the gripper but not the arm's links
//!   (the difference is what drawing the arm costs);
//! - `synth_render/render_frame`: the one-shot `render_frame` (static scene included);
//! - `synth_render/batch_30`: 30 frames through `render_frames` (rayon, all cores).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::synth::camera::CameraModel;
use duplo_batch::synth::render::{RenderConfig, Renderer, render_frame, render_frames};
use duplo_batch::synth::scene::{FrameScene, Workspace};

fn setup() -> (Workspace, CameraModel, RenderConfig) {
    let ws = Workspace::example();
    let eye = CameraModel::look_at([0.95, 0.0, 0.75], [0.45, 0.0, 0.0]);
    let cam = CameraModel::d435(640, 480, 30.0, eye).expect("valid camera");
    (ws, cam, RenderConfig::default())
}

fn synth_render(c: &mut Criterion) {
    let (ws, cam, cfg) = setup();
    let scene = FrameScene::example(&ws, 100);
    let mut group = c.benchmark_group("synth_render");
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("static_cache", |b| {
        b.iter(|| Renderer::new(black_box(&ws), &cam, &cfg).expect("renders"))
    });
    let renderer = Renderer::new(&ws, &cam, &cfg).expect("renders");
    group.throughput(Throughput::Elements(1));
    group.bench_function("frame", |b| {
        b.iter(|| renderer.render(black_box(&scene), 7).expect("renders"))
    });
    let without_arm = FrameScene {
        arm: None,
        ..scene.clone()
    };
    group.bench_function("frame_without_arm", |b| {
        b.iter(|| {
            renderer
                .render(black_box(&without_arm), 7)
                .expect("renders")
        })
    });
    group.bench_function("render_frame", |b| {
        b.iter(|| render_frame(&ws, &cam, black_box(&scene), &cfg, 7).expect("renders"))
    });
    let scenes: Vec<FrameScene> = (0..30).map(|k| FrameScene::example(&ws, 10 * k)).collect();
    group.throughput(Throughput::Elements(30));
    group.sample_size(10);
    group.bench_function("batch_30", |b| {
        b.iter(|| render_frames(&ws, &cam, black_box(&scenes), &cfg, 0).expect("renders"))
    });
    group.finish();
}

criterion_group!(benches, synth_render);
criterion_main!(benches);
