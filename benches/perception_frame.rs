//! Full per-frame perception at 640x480 (issue 9, "Speed"): `GeometricDetector::detect` on
//! frames of a synth recording made once at the start into a temporary directory (the tier-4
//! spec `datasets/structures/tier4/task_002.yaml`, 10 bricks, UR5, seed 1, 2 Hz, default noise
//! and highlights), with the camera's and the gripper's poses from TF as `perception::run`
//! gives them (`cargo bench --bench perception_frame`):
//! - `perception_frame/detect_one_thread`: the [`FRAMES`] frames, one after another on this
//!   thread (throughput: frames per second);
//! - `perception_frame/detect_rayon_2`: the same frames on a 2-thread rayon pool, one frame per
//!   task (what `perceive` does with a batch).
//!
//! Before them it prints, once, the mean detections per frame and where a frame's time goes:
//! each stage of `detect` timed by calling its public function in `detect`'s order (back-
//! projection, planes, heights, colour classes, regions, layer split), then the instances
//! (footprint box, catalog checks, ICP, visible fraction: `detect` minus the stages before),
//! and of that the ICP alone (`frame::register` on the frame's ICP cases).

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::camera::PinholeCamera;
use duplo_batch::model::{Catalog, TargetSpec};
use duplo_batch::perception::color::Palette;
use duplo_batch::perception::frame::{
    Detector, FrameInput, GeometricDetector, SUPPORT_MAX_LAYERS, register,
};
use duplo_batch::perception::segment::{
    Cloud, Heights, classify_brick_pixels, segment, split_layers,
};
use duplo_batch::perception::support_planes;
use duplo_batch::pipeline::Pipeline;
use duplo_batch::sync::RgbdFrame;
use duplo_batch::synth::recording::{NoProgress, synthesize};
use duplo_batch::synth::run::RunConfig;
use duplo_batch::synth::scene::STUD_HEIGHT_M;
use nalgebra::Isometry3;
use rayon::prelude::*;

const SPEC: &str = "datasets/structures/tier4/task_002.yaml";
const PIPELINE: &str = "ur5-realsense";
/// Frames benchmarked, spread evenly over the recording.
const FRAMES: usize = 16;

/// One decoded frame and what `perception::run` would hand the detector with it.
struct Frame {
    index: u64,
    stamp_ns: i64,
    pixels: RgbdFrame,
    camera: PinholeCamera,
    base_from_camera: Option<Isometry3<f64>>,
    tcp_in_camera: Option<Isometry3<f64>>,
    flange_in_camera: Option<Isometry3<f64>>,
}

impl Frame {
    fn input<'a>(&'a self, plates: &'a [(String, Isometry3<f64>)]) -> FrameInput<'a> {
        FrameInput {
            stamp_ns: self.stamp_ns,
            frame_index: self.index,
            color: &self.pixels.color,
            depth: &self.pixels.depth,
            camera: &self.camera,
            base_from_camera: self.base_from_camera,
            tcp_in_camera: self.tcp_in_camera,
            flange_in_camera: self.flange_in_camera,
            gripper: Some(duplo_batch::robot::gripper::GripperModel::Robotiq2F85.dims()),
            plates,
            plate_anchors: &[],
        }
    }
}

/// Writes the synth recording of [`SPEC`] at 640x480 and 2 Hz to `path`.
fn make_recording(path: &Path) {
    let catalog = Catalog::embedded();
    let text = std::fs::read_to_string(SPEC).expect("the tier-4 spec (run from the repository)");
    let spec = TargetSpec::from_yaml(&text, catalog).expect("a valid spec");
    let mut config = RunConfig::new(spec, text, "task_002".into());
    config.tier = Some(4);
    config.seed = 1;
    config.camera.rate_hz = 2.0;
    synthesize(&config, catalog, path, &NoProgress).expect("synth writes the recording");
}

/// [`FRAMES`] frames spread over the recording at `path`, and the plates from TF.
fn load_frames(path: &Path, pipeline: &Pipeline) -> (Vec<Frame>, Vec<(String, Isometry3<f64>)>) {
    let rec = ingest::open(path, &OpenOptions::default()).expect("opens");
    let ctx = duplo_batch::perception::run::Context::new(&rec, pipeline).expect("RGB-D and TF");
    let pairs = ctx.rgbd.pairs();
    let step = (pairs.len() / FRAMES).max(1);
    let base = &pipeline.frames.base;
    let flange_from_tcp = pipeline.gripper_model().flange_from_tcp();
    let frames = pairs
        .iter()
        .enumerate()
        .step_by(step)
        .take(FRAMES)
        .map(|(i, pair)| {
            let stamp_ns = pair.color.stamp_ns;
            let lookup = |frame: &str| ctx.tf.lookup(base, frame, stamp_ns).ok();
            let base_from_camera = lookup(&pair.color.frame_id);
            let flange = lookup(&pipeline.frames.tool0);
            let in_camera = |p: Option<Isometry3<f64>>| Some(base_from_camera?.inverse() * p?);
            Frame {
                index: i as u64,
                stamp_ns,
                pixels: ctx.rgbd.decode_pair(&rec, pair).expect("decodes"),
                camera: ctx
                    .rgbd
                    .intrinsics(&rec, &pair.color)
                    .expect("intrinsics")
                    .camera,
                base_from_camera,
                tcp_in_camera: in_camera(flange.map(|f| f * flange_from_tcp)),
                flange_in_camera: in_camera(flange),
            }
        })
        .collect();
    (frames, ctx.plates().to_vec())
}

/// Mean seconds per frame of each stage of `detect` over `frames`, printed as a table.
fn print_stage_profile(
    det: &GeometricDetector,
    palette: &Palette,
    inlier_m: f64,
    layer_m: f64,
    frames: &[Frame],
    plates: &[(String, Isometry3<f64>)],
) {
    const ROUNDS: usize = 5;
    let names = [
        "Cloud::from_depth",
        "support_candidates (levels) + support_planes",
        "Heights::new",
        "classify_brick_pixels",
        "segment",
        "split_layers",
        "instances (detect minus the above)",
        "  of which ICP (register)",
        "detect (whole)",
    ];
    let mut sums = [0.0f64; 9];
    let mut detections = 0usize;
    for _ in 0..ROUNDS {
        for f in frames {
            let cam = &f.camera;
            let mut t = Instant::now();
            let mut lap = |k: usize, t: &mut Instant| {
                sums[k] += t.elapsed().as_secs_f64();
                *t = Instant::now();
            };
            let cloud = Cloud::from_depth(&f.pixels.depth, cam, det.depth_range()).expect("depth");
            lap(0, &mut t);
            let planes = det.support_candidates(&cloud, (cam.width / 160).max(1));
            let support: Vec<_> = support_planes(&planes)
                .into_iter()
                .filter(|s| s.height_m.abs() < SUPPORT_MAX_LAYERS * layer_m)
                .collect();
            lap(1, &mut t);
            let heights = Heights::new(&cloud, &planes, &support, inlier_m).expect("a plane");
            lap(2, &mut t);
            let options = det.segment_options(cam);
            let classes = classify_brick_pixels(&f.pixels.color, &heights, palette, &options)
                .expect("colour");
            lap(3, &mut t);
            let regions = segment(&cloud, &heights, &classes, &options);
            lap(4, &mut t);
            let split: Vec<_> = regions
                .into_iter()
                .flat_map(|r| split_layers(r, &cloud, &heights, &options, STUD_HEIGHT_M))
                .collect();
            lap(5, &mut t);
            black_box(split);
            let input = f.input(plates);
            let t0 = Instant::now();
            let found = det.detect(&input).expect("detects");
            sums[8] += t0.elapsed().as_secs_f64();
            detections += found.detections.len();
            let (_, cases) = det.detect_with_icp_cases(&input).expect("detects");
            let t0 = Instant::now();
            for c in &cases {
                black_box(register(&det.models()[c.model], &c.scene, c.start));
            }
            sums[7] += t0.elapsed().as_secs_f64();
        }
    }
    let n = (ROUNDS * frames.len()) as f64;
    sums[6] = sums[8] - sums[..6].iter().sum::<f64>();
    println!(
        "perception_frame: {} frames, {:.1} detections per frame; mean ms per frame:",
        frames.len(),
        detections as f64 / n
    );
    for (name, s) in names.iter().zip(sums) {
        println!("  {name:<40} {:8.3}", s / n * 1e3);
    }
}

fn perception_frame(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = dir.path().join("perception-bench.mcap");
    make_recording(&path);
    let pipeline = Pipeline::embedded(PIPELINE).expect("shipped");
    let (frames, plates) = load_frames(&path, &pipeline);
    let catalog = Catalog::embedded();
    let det = GeometricDetector::new(catalog, &pipeline.perception);
    let p = &pipeline.perception;
    let palette = Palette::new(&catalog.palette, p.color_max_delta_e);
    print_stage_profile(
        &det,
        &palette,
        p.plane_inlier_m,
        catalog.layer_height_m,
        &frames,
        &plates,
    );
    let inputs: Vec<FrameInput<'_>> = frames.iter().map(|f| f.input(&plates)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a 2-thread pool");

    let mut group = c.benchmark_group("perception_frame");
    group.measurement_time(Duration::from_secs(8));
    group.sample_size(20);
    group.throughput(Throughput::Elements(inputs.len() as u64));
    group.bench_function("detect_one_thread", |b| {
        b.iter(|| {
            for input in &inputs {
                black_box(det.detect(black_box(input)).expect("detects"));
            }
        })
    });
    group.bench_function("detect_rayon_2", |b| {
        b.iter(|| {
            pool.install(|| {
                inputs.par_iter().for_each(|input| {
                    black_box(det.detect(black_box(input)).expect("detects"));
                })
            })
        })
    });
    group.finish();
}

criterion_group!(benches, perception_frame);
criterion_main!(benches);
