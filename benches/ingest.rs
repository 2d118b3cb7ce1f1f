//! Small-message throughput (issue 3, "Speed": at least 2 million joint states decoded per
//! second on one core). Criterion runs on one thread; throughput is in messages (elements)/s.
//!
//! - `joint_states/typed` and `joint_states/dynamic`: decode 1000 distinct, realistic 7-joint
//!   `sensor_msgs/msg/JointState` CDR messages (as a Franka Panda driver publishes them: empty
//!   frame id, `panda_joint1..7`, position, velocity and effort) from memory.
//! - `joint_states/mcap_zstd_read_typed`: the same through the container as well: open an MCAP
//!   file of 10 000 such messages in zstd chunks with `ingest::open`, read every message in
//!   log-time order and decode it with the typed path.
//! - `joint_states/mcap_zstd_read_typed_borrowed`: the same, read with `Messages::next_ref`
//!   (bytes borrowed from the decompressed chunk, no copy).
//!
//! The container cases decompress chunks on the rayon pool. For the one-core figure, pin the
//! whole process to one core with one pool thread:
//! `RAYON_NUM_THREADS=1 taskset -c 0 cargo bench --bench ingest`.

use std::collections::BTreeMap;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
use duplo_batch::msg::{ChannelSchema, JointState, Registry, TypedMessage, WireFormat};

const JOINTS: usize = 7;

/// Little-endian CDR (XCDR1) for one JointState.
fn joint_state(k: u64) -> Vec<u8> {
    fn align(b: &mut Vec<u8>, n: usize) {
        while !(b.len() - 4).is_multiple_of(n) {
            b.push(0);
        }
    }
    fn u32(b: &mut Vec<u8>, v: u32) {
        align(b, 4);
        b.extend(v.to_le_bytes());
    }
    fn string(b: &mut Vec<u8>, s: &str) {
        u32(b, s.len() as u32 + 1);
        b.extend(s.as_bytes());
        b.push(0);
    }
    let t_ns = 1_765_000_000_000_000_000u64 + k * 2_000_000;
    let s = k as f64 * 0.002;
    let mut b = vec![0, 1, 0, 0];
    u32(&mut b, (t_ns / 1_000_000_000) as u32);
    u32(&mut b, (t_ns % 1_000_000_000) as u32);
    string(&mut b, "");
    u32(&mut b, JOINTS as u32);
    for j in 1..=JOINTS {
        string(&mut b, &format!("panda_joint{j}"));
    }
    for field in 0..3 {
        u32(&mut b, JOINTS as u32);
        for j in 0..JOINTS {
            let w = 0.3 + 0.1 * j as f64;
            let v = match field {
                0 => 0.5 * (w * s + j as f64).sin(),
                1 => 0.5 * w * (w * s + j as f64).cos(),
                _ => 2.0 * (j as f64 + 1.0) * (0.7 * s).cos(),
            };
            align(&mut b, 8);
            b.extend(v.to_le_bytes());
        }
    }
    b
}

const SCHEMA: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\
================================================================================\nMSG: std_msgs/Header\n\
builtin_interfaces/Time stamp\nstring frame_id\n\
================================================================================\nMSG: builtin_interfaces/Time\n\
int32 sec\nuint32 nanosec\n";

fn write_mcap(path: &std::path::Path, n: u64) {
    let file = std::fs::File::create(path).expect("temp file");
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("ros2")
        .create(std::io::BufWriter::new(file))
        .expect("writer");
    let schema = w
        .add_schema("sensor_msgs/msg/JointState", "ros2msg", SCHEMA.as_bytes())
        .expect("schema");
    let ch = w
        .add_channel(schema, "/joint_states", "cdr", &BTreeMap::new())
        .expect("channel");
    for k in 0..n {
        let t = 1_765_000_000_000_000_000u64 + k * 2_000_000;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: k as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &joint_state(k))
            .expect("write");
    }
    w.finish().expect("finish");
}

fn bench(c: &mut Criterion) {
    let messages: Vec<Vec<u8>> = (0..1000).map(joint_state).collect();
    let decoder = Registry::shared()
        .expect("shipped definitions")
        .decoder_for(&ChannelSchema {
            type_name: "sensor_msgs/msg/JointState",
            message_encoding: "cdr",
            schema_encoding: "ros2msg",
            schema: SCHEMA.as_bytes(),
        })
        .expect("decoder");

    let mut group = c.benchmark_group("joint_states");
    group.throughput(Throughput::Elements(messages.len() as u64));
    group.bench_function("typed", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for m in &messages {
                let js = JointState::decode(black_box(m), WireFormat::Cdr).expect("decodes");
                sum += js.position[6] + js.name.len() as f64;
            }
            sum
        })
    });
    group.bench_function("dynamic", |b| {
        b.iter(|| {
            for m in &messages {
                black_box(decoder.decode(black_box(m)).expect("decodes"));
            }
        })
    });

    let n = 10_000;
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("joint_states.mcap");
    write_mcap(&path, n);
    group.throughput(Throughput::Elements(n));
    group.bench_function("mcap_zstd_read_typed", |b| {
        b.iter(|| {
            let rec = ingest::open(&path, &OpenOptions::default()).expect("opens");
            let mut count = 0u64;
            for m in rec.messages(&ReadFilter::all()) {
                let m = m.expect("reads");
                let js = JointState::decode(&m.data, WireFormat::Cdr).expect("decodes");
                count += black_box(js).name.len() as u64;
            }
            assert_eq!(count, n * JOINTS as u64);
        })
    });
    group.bench_function("mcap_zstd_read_typed_borrowed", |b| {
        b.iter(|| {
            let rec = ingest::open(&path, &OpenOptions::default()).expect("opens");
            let mut count = 0u64;
            let mut messages = rec.messages(&ReadFilter::all());
            while let Some(m) = messages.next_ref() {
                let m = m.expect("reads");
                let js = JointState::decode(m.data, WireFormat::Cdr).expect("decodes");
                count += black_box(js).name.len() as u64;
            }
            assert_eq!(count, n * JOINTS as u64);
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
