//! `dataset --format coco` write speed at 640x480 on synth-rendered frames (the example scene:
//! two plates, 16 bricks, a UR5; sensor noise on), each brick in view labelled from the
//! rendered instance image (`cargo bench --bench dataset_coco`):
//! - `dataset_coco/png/<compression>_<filter>`: one colour frame to PNG on one core, for the
//!   settings the writer could use (it uses [`coco::PNG_COMPRESSION`] / [`coco::PNG_FILTER`]);
//! - `dataset_coco/png_noisy/<compression>_<filter>`: the same frame with camera-like noise
//!   (±4 per channel, a fixed pseudo-random sequence), which real colour frames have;
//! - `dataset_coco/rle_frame`: the COCO RLE strings of one frame's visible masks;
//! - `dataset_coco/write_32`: [`CocoWriter`] given a batch of 32 frames, then `finish`
//!   (instances.json), PNGs written to a temporary folder: frames/s on all cores.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::dataset::coco::{self, CocoWriter};
use duplo_batch::dataset::frame::{Instance, LabelQuality, Mask, object_of};
use duplo_batch::dataset::{
    DatasetWriter, LabelSource, LabeledFrame, RecordingInfo, WriterOptions,
};
use duplo_batch::model::camera::PinholeCamera;
use duplo_batch::model::catalog::Catalog;
use duplo_batch::synth::camera::CameraModel;
use duplo_batch::synth::render::{RenderConfig, RgbdFrame, render_frames};
use duplo_batch::synth::scene::{FrameScene, Workspace};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder, RgbImage};
use nalgebra::Isometry3;

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
const BATCH: usize = 32;

/// The visible mask of instance `id` in a rendered instance image.
fn mask_of(instance: &[u16], id: u16) -> Option<Mask> {
    let (mut lo, mut hi) = ([u32::MAX; 2], [0u32; 2]);
    for (i, _) in instance.iter().enumerate().filter(|(_, v)| **v == id) {
        let (x, y) = (i as u32 % WIDTH, i as u32 / WIDTH);
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    }
    if lo[0] == u32::MAX {
        return None;
    }
    let window = [lo[0], lo[1], hi[0] - lo[0] + 1, hi[1] - lo[1] + 1];
    let mut m = Mask::blank([WIDTH, HEIGHT], window)?;
    for y in lo[1]..=hi[1] {
        for x in lo[0]..=hi[0] {
            if instance[(y * WIDTH + x) as usize] == id {
                m.set(x, y);
            }
        }
    }
    Some(m)
}

/// A rendered frame as the dataset source would label it from the truth.
fn labeled(frame: RgbdFrame, frame_index: u64, catalog: &Catalog) -> LabeledFrame {
    let (object, _) = object_of(catalog, "brick_4x2").expect("the catalog has brick_4x2");
    let mut ids: Vec<u16> = frame.instance.iter().copied().filter(|&v| v != 0).collect();
    ids.sort_unstable();
    ids.dedup();
    let instances = ids
        .iter()
        .filter_map(|&id| {
            let mask = mask_of(&frame.instance, id)?;
            let [x, y, w, h] = mask.window;
            Some(Instance {
                instance_id: u64::from(id),
                name: format!("b{id}"),
                object: object.clone(),
                color: "red".to_string(),
                camera_from_model: Isometry3::translation(0.0, 0.0, 0.8),
                base_from_model: Isometry3::identity(),
                held: false,
                mask_visib: mask.clone(),
                px_count_valid: mask.area(),
                bbox_obj: [x as i32, y as i32, w as i32, h as i32],
                mask,
                quality: LabelQuality::truth(),
            })
        })
        .collect();
    LabeledFrame {
        recording: 0,
        frame_index,
        stamp_ns: frame_index as i64 * 33_333_333,
        camera: PinholeCamera::new(WIDTH, HEIGHT, [615.0, 615.0], [320.0, 240.0])
            .expect("valid camera"),
        base_from_camera: Isometry3::identity(),
        color: RgbImage::from_raw(WIDTH, HEIGHT, frame.rgb).expect("rgb8 of the frame's size"),
        depth_mm: image::ImageBuffer::from_raw(WIDTH, HEIGHT, frame.depth_mm)
            .expect("depth of the frame's size"),
        instances,
    }
}

/// `BATCH` consecutive frames of the example run.
fn frames(catalog: &Catalog) -> Vec<LabeledFrame> {
    let ws = Workspace::example();
    let eye = CameraModel::look_at([0.95, 0.0, 0.75], [0.45, 0.0, 0.0]);
    let cam = CameraModel::d435(WIDTH, HEIGHT, 30.0, eye).expect("valid camera");
    let scenes: Vec<FrameScene> = (0..BATCH as u64)
        .map(|k| FrameScene::example(&ws, 3 * k))
        .collect();
    render_frames(&ws, &cam, &scenes, &RenderConfig::default(), 0)
        .expect("renders")
        .into_iter()
        .enumerate()
        .map(|(k, f)| labeled(f, k as u64, catalog))
        .collect()
}

fn info() -> RecordingInfo {
    RecordingInfo {
        index: 0,
        path: "bench.mcap".into(),
        run_id: "bench".to_string(),
        robot: None,
        tier: None,
        task: "stack".to_string(),
        labels: LabelSource::Truth,
    }
}

/// `image` with ±4 added to every channel from a fixed xorshift sequence.
fn noisy(image: &RgbImage) -> RgbImage {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut out = image.clone();
    for v in out.iter_mut() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let delta = (state % 9) as i16 - 4;
        *v = (i16::from(*v) + delta).clamp(0, 255) as u8;
    }
    out
}

fn png_size(image: &RgbImage, compression: CompressionType, filter: FilterType) -> usize {
    let mut out = Vec::with_capacity(1 << 20);
    PngEncoder::new_with_quality(&mut out, compression, filter)
        .write_image(image.as_raw(), WIDTH, HEIGHT, ExtendedColorType::Rgb8)
        .expect("encodes");
    out.len()
}

fn dataset_coco(c: &mut Criterion) {
    let catalog = Catalog::embedded();
    let batch = frames(catalog);
    let instances: usize = batch.iter().map(|f| f.instances.len()).sum();
    eprintln!(
        "dataset_coco: {BATCH} frames of {WIDTH}x{HEIGHT}, {:.1} visible instances a frame",
        instances as f64 / BATCH as f64
    );
    let mut group = c.benchmark_group("dataset_coco");
    group.measurement_time(Duration::from_secs(6));
    group.sample_size(20);
    group.throughput(Throughput::Elements(1));
    let noisy = noisy(&batch[BATCH / 2].color);
    for (kind, image) in [("png", &batch[BATCH / 2].color), ("png_noisy", &noisy)] {
        for (name, compression, filter) in [
            ("fast_adaptive", CompressionType::Fast, FilterType::Adaptive),
            ("fast_sub", CompressionType::Fast, FilterType::Sub),
            ("fast_up", CompressionType::Fast, FilterType::Up),
            ("fast_paeth", CompressionType::Fast, FilterType::Paeth),
            ("fast_none", CompressionType::Fast, FilterType::NoFilter),
            ("level1_up", CompressionType::Level(1), FilterType::Up),
            (
                "default_adaptive",
                CompressionType::Default,
                FilterType::Adaptive,
            ),
            (
                "uncompressed_none",
                CompressionType::Uncompressed,
                FilterType::NoFilter,
            ),
        ] {
            eprintln!(
                "dataset_coco/{kind}/{name}: {} bytes",
                png_size(image, compression, filter)
            );
            group.bench_function(format!("{kind}/{name}"), |b| {
                b.iter(|| png_size(black_box(image), compression, filter))
            });
        }
    }
    let frame = &batch[BATCH / 2];
    group.bench_function("rle_frame", |b| {
        b.iter(|| {
            for inst in &frame.instances {
                black_box(coco::coco_rle(&inst.mask_visib, [WIDTH, HEIGHT]).expect("encodes"));
            }
        })
    });

    let dir = tempfile::tempdir().expect("a temporary folder");
    let info = info();
    group.throughput(Throughput::Elements(BATCH as u64));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(10));
    group.bench_function("write_32", |b| {
        b.iter_batched(
            || batch.clone(),
            |frames| write(dir.path(), catalog, &info, frames),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

/// A whole (one-batch) dataset: what the command does for one recording, but `begin`, which
/// the COCO writer does not use.
fn write(out: &Path, catalog: &Catalog, info: &RecordingInfo, frames: Vec<LabeledFrame>) {
    let mut w = Box::new(
        CocoWriter::create(out, catalog, &WriterOptions::default()).expect("creates the folders"),
    );
    w.frames(info, frames).expect("writes the frames");
    w.end(info).expect("ends the recording");
    black_box(w.finish().expect("writes instances.json"));
}

criterion_group!(benches, dataset_coco);
criterion_main!(benches);
