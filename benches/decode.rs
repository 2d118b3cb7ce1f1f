//! Decoding speed of the message types the pipeline reads most: typed fast path vs the
//! definition-driven value tree, on CDR bytes built here (7-joint JointState, 640x480 rgb8
//! Image, a 10-transform TFMessage), encoded by the synth recorder's CDR writer.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use duplo_batch::msg::CdrEncode;
use duplo_batch::msg::{
    ChannelSchema, Header, Image, JointState, Registry, TfMessage, TransformStamped, TypedMessage,
    WireFormat,
};

const STAMP_NS: i64 = 1_700_000_000_123_456_789;

fn header(frame: &str) -> Header {
    Header {
        stamp_nanos: STAMP_NS,
        frame_id: frame.into(),
        seq: None,
    }
}

/// CDR bytes from the synth recorder's encoder (`synth::record::cdr`).
fn cdr(m: &impl CdrEncode) -> Vec<u8> {
    m.to_cdr().expect("encodes")
}

fn joint_state() -> Vec<u8> {
    let values: Vec<f64> = (0..7).map(|i| f64::from(i) * 0.1).collect();
    cdr(&JointState {
        header: header("base"),
        name: (0..7).map(|i| format!("panda_joint{i}")).collect(),
        position: values.clone(),
        velocity: values.clone(),
        effort: values,
    })
}

fn image() -> Vec<u8> {
    cdr(&Image {
        header: header("camera_color_optical_frame"),
        height: 480,
        width: 640,
        encoding: "rgb8".into(),
        is_bigendian: false,
        step: 1920,
        data: (0..640 * 480 * 3).map(|i| i as u8).collect(),
    })
}

fn tf() -> Vec<u8> {
    cdr(&TfMessage {
        transforms: (0..10)
            .map(|i| TransformStamped {
                header: header("base"),
                child_frame_id: format!("link{i}"),
                translation: [0.1, 0.2, 0.3],
                rotation: [0.0, 0.0, 0.0, 1.0],
            })
            .collect(),
    })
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
