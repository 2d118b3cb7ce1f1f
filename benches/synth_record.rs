//! Write speed of the synth recorder (`synth::record`) on realistic synthetic frames, at zstd
//! levels 1 and 3, plain (`Recorder`, compression on the calling thread) and pipelined
//! (`PipelinedRecorder`: CDR encoded on the calling thread, compression and I/O on a writer
//! thread behind a bounded queue).
//!
//! One iteration writes 1 s of a run: 15 frames of 640x480 rgb8 (flat-coloured bricks and
//! table with shading gradients) and 16UC1 depth (planes in mm with per-pixel ±2 mm noise),
//! plus 125 joint states — the rates of the synth's 60 s run (900 frames, ~7500 joint states,
//! ≈1.4 GB raw) divided by 60. Throughput is raw CDR bytes per second; the compressed size of
//! one iteration is printed once per level.
//!
//! `cargo bench --bench synth_record`

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::msg::CdrEncode;
use duplo_batch::msg::typed::{Header, Image, JointState};
use duplo_batch::robot::GripperModel;
use duplo_batch::robot::ur5::UR5_JOINT_NAMES;
use duplo_batch::synth::record::{PipelinedRecorder, Recorder, RecorderOptions};

const W: usize = 640;
const H: usize = 480;
const FRAMES: usize = 15;
const JOINTS_PER_FRAME: usize = 8; // 125 Hz against 15 fps: 8 joint states per frame (120 / s)
const T0: i64 = 1_765_000_000_000_000_000;
const FRAME_NS: i64 = 66_666_667;

/// xorshift64*: seeded noise.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

/// Bricks as (x0, y0, x1, y1, rgb, height mm) rectangles, moving with the frame.
fn bricks(f: usize) -> Vec<(usize, usize, usize, usize, [u8; 3], i32)> {
    let colours = [
        [200, 30, 30],
        [30, 90, 200],
        [240, 200, 20],
        [40, 160, 60],
        [250, 250, 250],
    ];
    (0..12)
        .map(|i| {
            let x0 = (60 + i * 47 + f * 3 * (i % 3)) % (W - 100);
            let y0 = 80 + (i * 71) % 300;
            (
                x0,
                y0,
                x0 + 64 + 16 * (i % 2),
                y0 + 32,
                colours[i % 5],
                19 * (1 + i as i32 % 3),
            )
        })
        .collect()
}

fn rgb_frame(f: usize) -> Vec<u8> {
    let mut out = vec![0u8; W * H * 3];
    let bs = bricks(f);
    for y in 0..H {
        for x in 0..W {
            // Table: a warm grey lit from the top left.
            let shade = 1.0 - 0.35 * (x + y) as f32 / (W + H) as f32;
            let mut c = [170.0 * shade, 150.0 * shade, 120.0 * shade];
            for &(x0, y0, x1, y1, rgb, _) in &bs {
                if (x0..x1).contains(&x) && (y0..y1).contains(&y) {
                    // A brick face with a gentle gradient towards its lower edge.
                    let s = 1.0 - 0.25 * (y - y0) as f32 / (y1 - y0) as f32;
                    c = rgb.map(|v| f32::from(v) * s * shade);
                }
            }
            let px = &mut out[(y * W + x) * 3..][..3];
            for (o, v) in px.iter_mut().zip(c) {
                *o = v as u8;
            }
        }
    }
    out
}

fn depth_frame(f: usize, noise: &mut Noise) -> Vec<u8> {
    let mut out = Vec::with_capacity(W * H * 2);
    let bs = bricks(f);
    for y in 0..H {
        let mut bits = 0u64;
        for x in 0..W {
            if x % 16 == 0 {
                bits = noise.next();
            }
            let n =
                ((bits >> ((x % 16) * 4)) & 3) as i32 - 2 + i32::from(bits & 1 == 1 && x % 5 == 0);
            let mut mm = 900 + (y as i32) / 3; // a tilted table plane
            for &(x0, y0, x1, y1, _, h) in &bs {
                if (x0..x1).contains(&x) && (y0..y1).contains(&y) {
                    mm -= h;
                }
            }
            out.extend(((mm + n.clamp(-2, 2)) as u16).to_le_bytes());
        }
    }
    out
}

fn image(t: i64, encoding: &str, bpp: u32, data: Vec<u8>) -> Image {
    Image {
        header: Header {
            stamp_nanos: t,
            frame_id: "camera_color_optical_frame".into(),
            seq: None,
        },
        height: H as u32,
        width: W as u32,
        encoding: encoding.into(),
        is_bigendian: false,
        step: W as u32 * bpp,
        data,
    }
}

fn joints(t: i64, k: usize) -> JointState {
    let s = k as f64 * 0.008;
    JointState {
        header: Header {
            stamp_nanos: t,
            frame_id: String::new(),
            seq: None,
        },
        name: UR5_JOINT_NAMES
            .iter()
            .chain(GripperModel::Robotiq2F85.joint_names())
            .map(|j| (*j).to_owned())
            .collect(),
        position: (0..7).map(|j| (s + f64::from(j)).sin()).collect(),
        velocity: (0..7).map(|j| (s + f64::from(j)).cos()).collect(),
        effort: Vec::new(),
    }
}

/// One second of messages, in log-time order.
struct Second {
    rgb: Vec<Image>,
    depth: Vec<Image>,
    joints: Vec<JointState>,
    raw_bytes: u64,
}

fn second() -> Second {
    let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
    let times: Vec<i64> = (0..FRAMES).map(|f| T0 + f as i64 * FRAME_NS).collect();
    let rgb: Vec<Image> = (0..FRAMES)
        .map(|f| image(times[f], "rgb8", 3, rgb_frame(f)))
        .collect();
    let depth: Vec<Image> = (0..FRAMES)
        .map(|f| image(times[f], "16UC1", 2, depth_frame(f, &mut noise)))
        .collect();
    let joints: Vec<JointState> = (0..FRAMES * JOINTS_PER_FRAME)
        .map(|k| joints(T0 + k as i64 * FRAME_NS / JOINTS_PER_FRAME as i64, k))
        .collect();
    let images = rgb.iter().chain(&depth).map(CdrEncode::to_cdr);
    let raw_bytes = images
        .chain(joints.iter().map(CdrEncode::to_cdr))
        .map(|b| b.map(|b| b.len() as u64).unwrap_or(0))
        .sum();
    Second {
        rgb,
        depth,
        joints,
        raw_bytes,
    }
}

fn options(level: i32) -> RecorderOptions {
    RecorderOptions {
        zstd_level: level,
        ..RecorderOptions::default()
    }
}

fn write_plain(path: &Path, level: i32, s: &Second) -> u64 {
    let mut rec = Recorder::create(path, &options(level)).expect("create");
    for f in 0..FRAMES {
        let t = s.rgb[f].header.stamp_nanos;
        rec.write("/camera/color/image_raw", t, &s.rgb[f])
            .expect("rgb");
        rec.write("/camera/aligned_depth_to_color/image_raw", t, &s.depth[f])
            .expect("depth");
        for j in &s.joints[f * JOINTS_PER_FRAME..(f + 1) * JOINTS_PER_FRAME] {
            rec.write("/joint_states", j.header.stamp_nanos, j)
                .expect("joints");
        }
    }
    rec.finish().expect("finish").bytes
}

fn write_pipelined(path: &Path, level: i32, s: &Second) -> u64 {
    let rec = Recorder::create(path, &options(level)).expect("create");
    let mut rec = PipelinedRecorder::spawn(rec, 8).expect("spawn");
    for f in 0..FRAMES {
        let t = s.rgb[f].header.stamp_nanos;
        rec.write("/camera/color/image_raw", t, &s.rgb[f])
            .expect("rgb");
        rec.write("/camera/aligned_depth_to_color/image_raw", t, &s.depth[f])
            .expect("depth");
        for j in &s.joints[f * JOINTS_PER_FRAME..(f + 1) * JOINTS_PER_FRAME] {
            rec.write("/joint_states", j.header.stamp_nanos, j)
                .expect("joints");
        }
    }
    rec.finish().expect("finish").bytes
}

fn bench(c: &mut Criterion) {
    let s = second();
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bench.mcap");
    let mut group = c.benchmark_group("synth_record");
    group.throughput(Throughput::Bytes(s.raw_bytes));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("encode_cdr_only", |b| {
        b.iter(|| {
            let mut n = 0;
            for img in s.rgb.iter().chain(&s.depth) {
                n += img.to_cdr().map(|v| v.len()).unwrap_or(0);
            }
            for j in &s.joints {
                n += j.to_cdr().map(|v| v.len()).unwrap_or(0);
            }
            black_box(n)
        })
    });
    for level in [1, 3] {
        let size = write_plain(&path, level, &s);
        eprintln!(
            "zstd level {level}: {} raw bytes -> {size} bytes on disk (ratio {:.2})",
            s.raw_bytes,
            s.raw_bytes as f64 / size as f64
        );
        group.bench_function(format!("plain_zstd{level}"), |b| {
            b.iter(|| black_box(write_plain(&path, level, &s)))
        });
        group.bench_function(format!("pipelined_zstd{level}"), |b| {
            b.iter(|| black_box(write_pipelined(&path, level, &s)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
