//! Dataset writing cost at 640x480 (`cargo bench --bench dataset_write`), on frames rendered by
//! synth (the example scene: a UR5 over two plates, 10 of its bricks labelled, their visible
//! masks from the instance image, their amodal masks the visible mask's box):
//! - `dataset_write/bop_64`: 64 frames through `BopWriter` in batches of 16 (begin, frames,
//!   end: the RGB, depth and 20 mask PNGs a frame, the scene's JSON and its rename), the
//!   issue's "200 frames per second at 640x480 on 2 cores"; then prints the CPU time a frame
//!   costs over five more such runs and the rate that gives on 2 idle cores (2 / CPU time),
//!   the number that holds while other work shares the machine;
//! - `dataset_write/png/KIND_FILTER`: one PNG of each kind (colour, depth, mask) under each filter at
//!   `CompressionType::Fast`, what picked the writer's settings.

use std::hint::black_box;
use std::io::Cursor;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::dataset::bop::BopWriter;
use duplo_batch::dataset::frame::objects;
use duplo_batch::dataset::{
    DatasetWriter, Instance, LabelQuality, LabelSource, LabeledFrame, Mask, RecordingInfo,
    WriterOptions,
};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::msg::image::Gray16Image;
use duplo_batch::synth::camera::CameraModel;
use duplo_batch::synth::render::{RenderConfig, Renderer};
use duplo_batch::synth::scene::{FrameScene, Workspace};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageBuffer, PixelWithColorType, RgbImage};

const INSTANCES: usize = 10;
const FRAMES: usize = 64;
const BATCH: usize = 16;

/// The visible pixels of instance `k` of `ids` (a `width`-wide image) as a mask over their box.
fn visible_mask(ids: &[u16], k: u16, size: [u32; 2]) -> Option<Mask> {
    let w = size[0];
    let pixels: Vec<(u32, u32)> = ids
        .iter()
        .enumerate()
        .filter(|(_, id)| **id == k)
        .map(|(i, _)| (i as u32 % w, i as u32 / w))
        .collect();
    let (x0, y0) = pixels
        .iter()
        .fold((u32::MAX, u32::MAX), |(a, b), p| (a.min(p.0), b.min(p.1)));
    let (x1, y1) = pixels
        .iter()
        .fold((0, 0), |(a, b), p| (a.max(p.0), b.max(p.1)));
    let mut m = Mask::blank(size, [x0, y0, x1 - x0 + 1, y1 - y0 + 1])?;
    for (x, y) in pixels {
        m.set(x, y);
    }
    Some(m)
}

/// A rendered 640x480 frame with the first [`INSTANCES`] visible bricks labelled.
fn labeled_frame() -> LabeledFrame {
    let ws = Workspace::example();
    let eye = CameraModel::look_at([0.95, 0.0, 0.75], [0.45, 0.0, 0.0]);
    let cam = CameraModel::d435(640, 480, 30.0, eye).expect("valid camera");
    let scene = FrameScene::example(&ws, 100);
    let renderer = Renderer::new(&ws, &cam, &RenderConfig::default()).expect("renders");
    let f = renderer.render(&scene, 7).expect("renders");
    let size = [f.width, f.height];
    let object = objects(Catalog::embedded())
        .into_iter()
        .next()
        .expect("a type");
    let optical_from_base = cam.base_from_optical.inverse();
    let instances: Vec<Instance> = (1..=scene.bricks.len() as u16)
        .filter_map(|k| {
            let mask_visib = visible_mask(&f.instance, k, size)?;
            let mut mask = Mask::blank(size, mask_visib.window)?;
            mask.bits.fill(1);
            let base_from_model = scene.bricks[k as usize - 1].base_from_body;
            let [x, y, w, h] = mask.window;
            Some(Instance {
                instance_id: u64::from(k),
                name: format!("brick-{k}"),
                object: object.clone(),
                color: "red".into(),
                camera_from_model: optical_from_base * base_from_model,
                base_from_model,
                held: false,
                bbox_obj: [x, y, w, h].map(|v| v as i32),
                px_count_valid: mask.area(),
                mask,
                mask_visib,
                quality: LabelQuality::truth(),
            })
        })
        .take(INSTANCES)
        .collect();
    assert_eq!(
        instances.len(),
        INSTANCES,
        "the example scene shows enough bricks"
    );
    LabeledFrame {
        recording: 0,
        frame_index: 0,
        stamp_ns: 0,
        camera: cam.intrinsics,
        base_from_camera: cam.base_from_optical,
        color: RgbImage::from_raw(f.width, f.height, f.rgb).expect("rgb8"),
        depth_mm: Gray16Image::from_raw(f.width, f.height, f.depth_mm).expect("mono16"),
        instances,
    }
}

fn encode<P>(image: &ImageBuffer<P, Vec<P::Subpixel>>, filter: FilterType) -> usize
where
    P: PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mut out = Cursor::new(Vec::new());
    image
        .write_with_encoder(PngEncoder::new_with_quality(
            &mut out,
            CompressionType::Fast,
            filter,
        ))
        .expect("encodes");
    out.into_inner().len()
}

/// This process's user + system CPU time (s), from /proc/self/stat (Linux; `None` elsewhere).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command: state is the 3rd, utime the 14th, stime the 15th.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split(' ').collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0) // USER_HZ: 100 on Linux
}

fn dataset_write(c: &mut Criterion) {
    let frame = labeled_frame();
    let mut group = c.benchmark_group("dataset_write");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));

    let dir = tempfile::tempdir().expect("tempdir");
    let catalog = Catalog::embedded();
    let rec = duplo_batch::ingest::open(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/datasets/fixtures/tier1-ur5-clean.mcap"
        ),
        &Default::default(),
    )
    .expect("fixture opens");
    let info = RecordingInfo {
        index: 0,
        path: "bench.mcap".into(),
        run_id: "bench".into(),
        robot: None,
        tier: None,
        task: String::new(),
        labels: LabelSource::Truth,
    };
    let batches: Vec<Vec<LabeledFrame>> = (0..FRAMES / BATCH)
        .map(|b| {
            (0..BATCH)
                .map(|i| LabeledFrame {
                    frame_index: (b * BATCH + i) as u64,
                    ..frame.clone()
                })
                .collect()
        })
        .collect();
    group.throughput(Throughput::Elements(FRAMES as u64));
    let write = |batches: Vec<Vec<LabeledFrame>>| {
        let mut w =
            BopWriter::create(dir.path(), catalog, &WriterOptions::default()).expect("creates");
        w.begin(&info, &rec).expect("begins");
        for batch in batches {
            w.frames(&info, batch).expect("writes");
        }
        w.end(&info).expect("ends");
        Box::new(w).finish().expect("finishes")
    };
    group.bench_function("bop_64", |b| {
        b.iter_batched(
            || batches.clone(),
            write,
            criterion::BatchSize::PerIteration,
        )
    });
    // The CPU time a frame costs (all threads), what bounds the rate on an idle machine
    // whatever else runs on this one.
    let runs = 5;
    let (cpu0, wall0) = (cpu_seconds(), std::time::Instant::now());
    for _ in 0..runs {
        write(batches.clone());
    }
    let frames = (runs * FRAMES) as f64;
    if let Some(cpu) = cpu_seconds().zip(cpu0).map(|(b, a)| b - a) {
        println!(
            "bop: {:.2} ms CPU a frame ({:.0} frames/s of wall clock here): {:.0} frames/s on 2 idle cores",
            1e3 * cpu / frames,
            frames / wall0.elapsed().as_secs_f64(),
            2.0 * frames / cpu
        );
    }

    group.finish();

    let mut group = c.benchmark_group("dataset_write/png");
    group.measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements(1));
    let mask = frame.instances[0].mask_visib.to_image();
    for (name, filter) in [
        ("none", FilterType::NoFilter),
        ("sub", FilterType::Sub),
        ("up", FilterType::Up),
        ("paeth", FilterType::Paeth),
        ("adaptive", FilterType::Adaptive),
    ] {
        println!(
            "png {name}: colour {} B, depth {} B, mask {} B",
            encode(&frame.color, filter),
            encode(&frame.depth_mm, filter),
            encode(&mask, filter)
        );
        group.bench_function(format!("color_{name}"), |b| {
            b.iter(|| encode(black_box(&frame.color), filter))
        });
        group.bench_function(format!("depth_{name}"), |b| {
            b.iter(|| encode(black_box(&frame.depth_mm), filter))
        });
        group.bench_function(format!("mask_{name}"), |b| {
            b.iter(|| encode(black_box(&mask), filter))
        });
    }
    group.finish();
}

criterion_group!(benches, dataset_write);
criterion_main!(benches);
