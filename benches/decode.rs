//! Decoding speed of the message types the pipeline reads most: typed fast path vs the
//! definition-driven value tree, on CDR bytes built here (7-joint JointState, 640x480 rgb8
//! Image, a 10-transform TFMessage).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::ingest::decode::{
    ChannelSchema, Image, JointState, Registry, TfMessage, TypedMessage, WireFormat,
};

/// A little-endian CDR writer, enough for these three types.
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Self {
        Cdr(vec![0, 1, 0, 0])
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend(v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.align(8);
        self.0.extend(v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend(s.as_bytes());
        self.0.push(0);
    }
    fn header(&mut self, frame: &str) {
        self.u32(1_700_000_000);
        self.u32(123_456_789);
        self.string(frame);
    }
}

fn joint_state() -> Vec<u8> {
    let mut w = Cdr::new();
    w.header("base");
    w.u32(7);
    for i in 0..7 {
        w.string(&format!("panda_joint{i}"));
    }
    for _ in 0..3 {
        w.u32(7);
        for i in 0..7 {
            w.f64(f64::from(i) * 0.1);
        }
    }
    w.0
}

fn image() -> Vec<u8> {
    let mut w = Cdr::new();
    w.header("camera_color_optical_frame");
    w.u32(480);
    w.u32(640);
    w.string("rgb8");
    w.0.push(0);
    w.u32(1920);
    w.u32(640 * 480 * 3);
    w.0.extend((0..640 * 480 * 3).map(|i| i as u8));
    w.0
}

fn tf() -> Vec<u8> {
    let mut w = Cdr::new();
    w.u32(10);
    for i in 0..10 {
        w.header("base");
        w.string(&format!("link{i}"));
        for v in [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0] {
            w.f64(v);
        }
    }
    w.0
}

fn bench(c: &mut Criterion) {
    let registry = Registry::shared().expect("shipped definitions");
    let cases: [(&str, Vec<u8>); 3] = [
        ("sensor_msgs/msg/JointState", joint_state()),
        ("sensor_msgs/msg/Image", image()),
        ("tf2_msgs/msg/TFMessage", tf()),
    ];
    for (type_name, bytes) in &cases {
        let decoder = registry
            .decoder_for(&ChannelSchema {
                type_name,
                message_encoding: "cdr",
                schema_encoding: "",
                schema: b"",
            })
            .expect("decoder");
        let mut group = c.benchmark_group(*type_name);
        group.throughput(Throughput::Elements(1));
        group.bench_function("dynamic", |b| {
            b.iter(|| decoder.decode(bytes).expect("decodes"))
        });
        group.bench_function("typed", |b| {
            b.iter(|| match *type_name {
                "sensor_msgs/msg/JointState" => {
                    JointState::decode(bytes, WireFormat::Cdr).map(|m| m.position.len())
                }
                "sensor_msgs/msg/Image" => {
                    Image::decode(bytes, WireFormat::Cdr).map(|m| m.data.len())
                }
                _ => TfMessage::decode(bytes, WireFormat::Cdr).map(|m| m.transforms.len()),
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
