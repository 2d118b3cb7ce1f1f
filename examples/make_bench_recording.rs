//! Writes the ingest benchmark recordings (issue 3, "Speed"): an RGB-D camera, joint states and
//! TF as a robot cell records them, as two MCAP files with the same messages:
//!
//! - `DIR/bench-zstd.mcap`: zstd chunks;
//! - `DIR/bench-none.mcap`: uncompressed chunks.
//!
//! Topics (ROS 2 Humble types, `ros2msg` schemas with their `====` dependency blocks taken from
//! `schemas/ros/`, CDR little-endian from the synth recorder's encoder, `synth::record::cdr`):
//!
//! | topic | type | rate |
//! |---|---|---|
//! | `/camera/color/image_raw` | `sensor_msgs/msg/Image`, rgb8 640x480 | 30 Hz |
//! | `/camera/aligned_depth_to_color/image_raw` | `sensor_msgs/msg/Image`, 16UC1 640x480 | 30 Hz |
//! | `/joint_states` | `sensor_msgs/msg/JointState`, 7 joints | 500 Hz |
//! | `/tf` | `tf2_msgs/msg/TFMessage`, 8 transforms | 100 Hz |
//!
//! Images are smooth gradients that move from frame to frame plus pseudo-random noise (a fixed
//! seed), so zstd has real work to do and the output is the same on every run. The default
//! length (22 s) gives about 1 GB of message data.
//!
//! `cargo run --release --example make_bench_recording -- DIR [--seconds S] [--chunk-size BYTES]`

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use duplo_batch::msg::CdrEncode;
use duplo_batch::msg::typed::{Header, Image, JointState, TfMessage, TransformStamped};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};

const T0_NS: u64 = 1_765_000_000_000_000_000;
const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
const CAMERA_PERIOD_NS: u64 = 1_000_000_000 / 30;
const JOINT_PERIOD_NS: u64 = 2_000_000;
const TF_EVERY: u64 = 5; // joint-state ticks: 100 Hz
const JOINTS: [&str; 7] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];
const TF_FRAMES: [&str; 9] = [
    "panda_link0",
    "panda_link1",
    "panda_link2",
    "panda_link3",
    "panda_link4",
    "panda_link5",
    "panda_link6",
    "panda_link7",
    "panda_hand",
];

/// `std_msgs/Header` at `t_ns` in `frame`.
fn header(t_ns: u64, frame: &str) -> Header {
    Header {
        // T0_NS + a run's length stays far below i64::MAX.
        stamp_nanos: t_ns as i64,
        frame_id: frame.into(),
        seq: None,
    }
}

/// CDR bytes from the synth recorder's encoder (`synth::record::cdr`).
fn cdr(m: &impl CdrEncode) -> Result<Vec<u8>> {
    Ok(m.to_cdr()?)
}

/// xorshift64*: fast, seeded noise for the images.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

fn image(
    t_ns: u64,
    frame: &str,
    encoding: &str,
    bytes_per_px: u32,
    data: &[u8],
) -> Result<Vec<u8>> {
    cdr(&Image {
        header: header(t_ns, frame),
        height: HEIGHT,
        width: WIDTH,
        encoding: encoding.into(),
        is_bigendian: false,
        step: WIDTH * bytes_per_px,
        data: data.to_vec(),
    })
}

/// rgb8: three gradients drifting with the frame index, plus 3 bits of noise per channel.
fn rgb_pixels(f: u64, noise: &mut Noise, out: &mut Vec<u8>) {
    out.clear();
    let shift = (f * 3) as u32;
    for y in 0..HEIGHT {
        let mut bits = 0u64;
        for x in 0..WIDTH {
            if x % 5 == 0 {
                bits = noise.next();
            }
            let n = (bits >> ((x % 5) * 12)) as u32;
            let r = (x + shift) * 255 / (WIDTH + 255);
            let g = (y * 255 / HEIGHT + shift / 2) % 256;
            let b = ((x + y) / 5 + shift) % 256;
            out.push((r as u8).wrapping_add((n & 7) as u8));
            out.push((g as u8).wrapping_add(((n >> 3) & 7) as u8));
            out.push((b as u8).wrapping_add(((n >> 6) & 7) as u8));
        }
    }
}

/// 16UC1 depth in millimetres: a tilted plane (0.6–1.4 m) with a bump that moves, plus ±4 mm
/// of noise.
fn depth_pixels(f: u64, noise: &mut Noise, out: &mut Vec<u8>) {
    out.clear();
    let cx = (f * 4 % u64::from(WIDTH)) as i64;
    for y in 0..i64::from(HEIGHT) {
        let mut bits = 0u64;
        for x in 0..i64::from(WIDTH) {
            if x % 8 == 0 {
                bits = noise.next();
            }
            let n = ((bits >> ((x % 8) * 8)) & 7) as i64 - 4;
            let plane = 600 + x * 800 / i64::from(WIDTH) + y / 4;
            let d2 = (x - cx).pow(2) + (y - 240).pow(2);
            let bump = if d2 < 80 * 80 { (6400 - d2) / 40 } else { 0 };
            let mm = (plane - bump + n).clamp(0, 65535) as u16;
            out.extend(mm.to_le_bytes());
        }
    }
}

fn joint_state(t_ns: u64, k: u64) -> Result<Vec<u8>> {
    let s = k as f64 * 0.002;
    let mut position = [0.0; 7];
    let mut velocity = [0.0; 7];
    let mut effort = [0.0; 7];
    for j in 0..7 {
        let w = 0.3 + 0.1 * j as f64;
        position[j] = 0.5 * (w * s + j as f64).sin();
        velocity[j] = 0.5 * w * (w * s + j as f64).cos();
        effort[j] = 2.0 * (j as f64 + 1.0) * (0.7 * s).cos();
    }
    cdr(&JointState {
        header: header(t_ns, ""),
        name: JOINTS.iter().map(|j| (*j).to_owned()).collect(),
        position: position.to_vec(),
        velocity: velocity.to_vec(),
        effort: effort.to_vec(),
    })
}

fn tf_message(t_ns: u64, k: u64) -> Result<Vec<u8>> {
    let s = k as f64 * 0.002;
    let transforms = TF_FRAMES
        .windows(2)
        .enumerate()
        .map(|(i, pair)| {
            let a = 0.5 * (0.3 * s + i as f64).sin();
            TransformStamped {
                header: header(t_ns, pair[0]),
                child_frame_id: pair[1].into(),
                translation: [0.0, 0.0, 0.1 + 0.05 * i as f64],
                rotation: [0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos()],
            }
        })
        .collect();
    cdr(&TfMessage { transforms })
}

/// A `ros2msg` schema: the type's text, then each dependency after a `====` line and
/// `MSG: pkg/msg/Type`, as rosbag2 and the MCAP ros2 profile store them.
fn schema(root: &str, deps: &[&str]) -> Result<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas/ros");
    let read = |name: &str| -> Result<String> {
        let rel = format!("{name}.msg");
        std::fs::read_to_string(dir.join(&rel)).with_context(|| format!("schemas/ros/{rel}"))
    };
    let mut text = read(root)?;
    for dep in deps {
        text.push_str(&"=".repeat(80));
        text.push_str(&format!("\nMSG: {dep}\n"));
        text.push_str(&read(dep)?);
    }
    Ok(text.into_bytes())
}

struct Out {
    path: PathBuf,
    writer: Writer<BufWriter<File>>,
    channels: [u16; 4],
}

fn create(path: PathBuf, compression: Option<Compression>, chunk_size: u64) -> Result<Out> {
    let file = File::create(&path).with_context(|| format!("{}", path.display()))?;
    let mut writer = WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(chunk_size))
        .profile("ros2")
        .library("duplo-batch make_bench_recording")
        .create(BufWriter::with_capacity(1 << 20, file))?;
    let image_schema = schema(
        "sensor_msgs/msg/Image",
        &["std_msgs/msg/Header", "builtin_interfaces/msg/Time"],
    )?;
    let js_schema = schema(
        "sensor_msgs/msg/JointState",
        &["std_msgs/msg/Header", "builtin_interfaces/msg/Time"],
    )?;
    let tf_schema = schema(
        "tf2_msgs/msg/TFMessage",
        &[
            "geometry_msgs/msg/TransformStamped",
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
            "geometry_msgs/msg/Transform",
            "geometry_msgs/msg/Vector3",
            "geometry_msgs/msg/Quaternion",
        ],
    )?;
    let img = writer.add_schema("sensor_msgs/msg/Image", "ros2msg", &image_schema)?;
    let js = writer.add_schema("sensor_msgs/msg/JointState", "ros2msg", &js_schema)?;
    let tf = writer.add_schema("tf2_msgs/msg/TFMessage", "ros2msg", &tf_schema)?;
    let meta = BTreeMap::new();
    let channels = [
        writer.add_channel(img, "/camera/color/image_raw", "cdr", &meta)?,
        writer.add_channel(
            img,
            "/camera/aligned_depth_to_color/image_raw",
            "cdr",
            &meta,
        )?,
        writer.add_channel(js, "/joint_states", "cdr", &meta)?,
        writer.add_channel(tf, "/tf", "cdr", &meta)?,
    ];
    Ok(Out {
        path,
        writer,
        channels,
    })
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let mut dir = None;
    let mut seconds = 22.0f64;
    let mut chunk_size = 4u64 << 20;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seconds" => seconds = args.next().context("--seconds S")?.parse()?,
            "--chunk-size" => chunk_size = args.next().context("--chunk-size BYTES")?.parse()?,
            _ if a.starts_with('-') => bail!("unknown option {a}"),
            _ => dir = Some(PathBuf::from(a)),
        }
    }
    let Some(dir) = dir else {
        bail!("usage: make_bench_recording DIR [--seconds S] [--chunk-size BYTES]");
    };
    std::fs::create_dir_all(&dir)?;
    let mut outs = [
        create(
            dir.join("bench-zstd.mcap"),
            Some(Compression::Zstd),
            chunk_size,
        )?,
        create(dir.join("bench-none.mcap"), None, chunk_size)?,
    ];

    let ticks = (seconds * 1e9) as u64 / JOINT_PERIOD_NS;
    let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
    let (mut rgb, mut depth) = (Vec::new(), Vec::new());
    let mut frame = 0u64;
    let mut seq = [0u32; 4];
    let mut payload = 0u64;
    let mut count = 0u64;
    let mut write = |outs: &mut [Out; 2], ch: usize, t: u64, data: &[u8]| -> Result<()> {
        for out in outs.iter_mut() {
            out.writer.write_to_known_channel(
                &MessageHeader {
                    channel_id: out.channels[ch],
                    sequence: seq[ch],
                    log_time: t,
                    publish_time: t,
                },
                data,
            )?;
        }
        seq[ch] += 1;
        payload += data.len() as u64;
        count += 1;
        Ok(())
    };
    for k in 0..ticks {
        let t = T0_NS + k * JOINT_PERIOD_NS;
        while T0_NS + frame * CAMERA_PERIOD_NS <= t {
            let tc = T0_NS + frame * CAMERA_PERIOD_NS;
            rgb_pixels(frame, &mut noise, &mut rgb);
            depth_pixels(frame, &mut noise, &mut depth);
            let frame_id = "camera_color_optical_frame";
            write(&mut outs, 0, tc, &image(tc, frame_id, "rgb8", 3, &rgb)?)?;
            write(&mut outs, 1, tc, &image(tc, frame_id, "16UC1", 2, &depth)?)?;
            frame += 1;
        }
        write(&mut outs, 2, t, &joint_state(t, k)?)?;
        if k % TF_EVERY == 0 {
            write(&mut outs, 3, t, &tf_message(t, k)?)?;
        }
    }
    for out in &mut outs {
        out.writer.finish()?;
        let size = std::fs::metadata(&out.path)?.len();
        println!("{}: {size} bytes", out.path.display());
    }
    println!(
        "{count} messages ({frame} camera frames, {ticks} joint states, {} tf), {payload} bytes of message data",
        ticks.div_ceil(TF_EVERY)
    );
    Ok(())
}
