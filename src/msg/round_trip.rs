//! Every [`CdrEncode`](super::wire::CdrEncode) against its decoder: the bytes of hand-built
//! messages, and arbitrary messages written and read back.

use super::duplo::{BrickState, BrickStateArray, ExecutionEvent, FaultLabel, Pose};
use super::typed::{
    CameraInfo, Header, Image, JointState, RegionOfInterest, TfMessage, TransformStamped,
};
use super::wire::{CdrEncode, CdrWriter, ENCAPSULATION_LE};
use crate::msg::{TypedMessage, WireFormat};
use proptest::prelude::*;

fn round_trip<M: CdrEncode + TypedMessage + PartialEq + std::fmt::Debug>(m: &M) -> M {
    let bytes = m.to_cdr().expect("encodes");
    assert_eq!(bytes[..4], ENCAPSULATION_LE);
    M::decode(&bytes, WireFormat::Cdr).expect("decodes")
}

fn header(stamp_nanos: i64, frame: &str) -> Header {
    Header {
        stamp_nanos,
        frame_id: frame.into(),
        seq: None,
    }
}

#[test]
fn joint_state_bytes_are_the_hand_written_layout() {
    // The same message as `typed::tests::cdr_joint_state`, built byte by byte there.
    let js = JointState {
        header: header(7_000_000_005, "b"),
        name: vec!["j1".into()],
        position: vec![0.5],
        ..JointState::default()
    };
    let mut want = vec![0, 1, 0, 0];
    want.extend(7i32.to_le_bytes());
    want.extend(5u32.to_le_bytes());
    want.extend(2u32.to_le_bytes());
    want.extend(b"b\0\0\0");
    want.extend(1u32.to_le_bytes());
    want.extend(3u32.to_le_bytes());
    want.extend(b"j1\0\0");
    want.extend(1u32.to_le_bytes());
    want.extend(0.5f64.to_le_bytes());
    want.extend(0u32.to_le_bytes());
    want.extend(0u32.to_le_bytes());
    assert_eq!(js.to_cdr().expect("encodes"), want);
}

#[test]
fn images_and_camera_info_round_trip() {
    let img = Image {
        header: header(1_700_000_000_123_456_789, "camera_color_optical_frame"),
        height: 2,
        width: 3,
        encoding: "16UC1".into(),
        is_bigendian: false,
        step: 6,
        data: (0..12).collect(),
    };
    assert_eq!(round_trip(&img), img);
    let info = CameraInfo {
        header: header(5, "camera_color_optical_frame"),
        height: 480,
        width: 640,
        distortion_model: "plumb_bob".into(),
        d: vec![0.1, -0.2, 0.0, 0.0, 0.01],
        k: [615.0, 0.0, 320.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            615.0, 0.0, 320.0, 0.0, 0.0, 615.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 1,
        binning_y: 2,
        roi: RegionOfInterest {
            x_offset: 1,
            y_offset: 2,
            height: 3,
            width: 4,
            do_rectify: true,
        },
    };
    assert_eq!(round_trip(&info), info);
}

#[test]
fn duplo_messages_round_trip() {
    let brick = BrickState {
        name: "b1".into(),
        brick_type: "brick_2x4".into(),
        color: "red".into(),
        pose: Pose {
            position: [0.1, 0.2, 0.0096],
            orientation: [0.0, 0.0, 0.0, 1.0],
        },
        attached_to: BrickState::ATTACHED_ASSEMBLY.into(),
    };
    assert_eq!(round_trip(&brick), brick);
    let array = BrickStateArray {
        header: header(3, "base"),
        bricks: vec![brick.clone(), BrickState::default(), brick],
    };
    assert_eq!(round_trip(&array), array);
    let fault = FaultLabel {
        stamp_nanos: 11,
        step: 2,
        brick: "b2".into(),
        mode: "small_part_tilt".into(),
        magnitude: 0.05,
        detail: "tilt about x".into(),
    };
    assert_eq!(round_trip(&fault), fault);
}

#[test]
fn stamps_floor_to_seconds_and_saturate() {
    let mut w = CdrWriter::with_capacity("t", 16);
    w.stamp(-1);
    let b = w.finish().expect("fits");
    assert_eq!(b[4..8], (-1i32).to_le_bytes());
    assert_eq!(b[8..12], 999_999_999u32.to_le_bytes());
    let mut w = CdrWriter::with_capacity("t", 16);
    w.stamp(i64::MAX);
    let b = w.finish().expect("fits");
    assert_eq!(b[4..8], i32::MAX.to_le_bytes());
}

fn any_string() -> impl Strategy<Value = String> {
    "[a-zA-Z0-9_/ ]{0,12}"
}

/// Nanoseconds whose seconds fit ROS 2's `int32`.
fn any_stamp() -> impl Strategy<Value = i64> {
    (i64::from(i32::MIN) * 1_000_000_000)..(i64::from(i32::MAX) * 1_000_000_000)
}

fn any_header() -> impl Strategy<Value = Header> {
    (any_stamp(), any_string()).prop_map(|(t, f)| header(t, &f))
}

fn any_transform() -> impl Strategy<Value = TransformStamped> {
    (
        any_header(),
        any_string(),
        prop::array::uniform3(any::<f64>()),
        prop::array::uniform4(any::<f64>()),
    )
        .prop_map(
            |(header, child_frame_id, translation, rotation)| TransformStamped {
                header,
                child_frame_id,
                translation,
                rotation,
            },
        )
}

/// Compares bit patterns so NaNs round-trip too.
fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

proptest! {
    #[test]
    fn arbitrary_joint_states_round_trip(
        header in any_header(),
        name in prop::collection::vec(any_string(), 0..8),
        position in prop::collection::vec(any::<f64>(), 0..8),
        velocity in prop::collection::vec(any::<f64>(), 0..8),
        effort in prop::collection::vec(any::<f64>(), 0..8),
    ) {
        let js = JointState { header, name, position, velocity, effort };
        let back = JointState::decode(&js.to_cdr().expect("encodes"), WireFormat::Cdr)
            .expect("decodes");
        prop_assert_eq!(&back.header, &js.header);
        prop_assert_eq!(&back.name, &js.name);
        prop_assert_eq!(bits(&back.position), bits(&js.position));
        prop_assert_eq!(bits(&back.velocity), bits(&js.velocity));
        prop_assert_eq!(bits(&back.effort), bits(&js.effort));
    }

    #[test]
    fn arbitrary_tf_messages_round_trip(
        transforms in prop::collection::vec(any_transform(), 0..6),
    ) {
        let tf = TfMessage { transforms };
        let back = TfMessage::decode(&tf.to_cdr().expect("encodes"), WireFormat::Cdr)
            .expect("decodes");
        prop_assert_eq!(back.transforms.len(), tf.transforms.len());
        for (a, b) in back.transforms.iter().zip(&tf.transforms) {
            prop_assert_eq!(&a.header, &b.header);
            prop_assert_eq!(&a.child_frame_id, &b.child_frame_id);
            prop_assert_eq!(bits(&a.translation), bits(&b.translation));
            prop_assert_eq!(bits(&a.rotation), bits(&b.rotation));
        }
    }

    #[test]
    fn arbitrary_execution_events_round_trip(
        stamp_nanos in any_stamp(),
        step in any::<u32>(),
        attempt in any::<u32>(),
        brick in any_string(),
        state in prop::sample::select(ExecutionEvent::STATES.to_vec()),
        result in prop::sample::select(vec!["ok", "retry", "failed"]),
        detail in ".{0,40}",
    ) {
        let ev = ExecutionEvent {
            stamp_nanos, step, brick, state: state.into(), attempt,
            result: result.into(), detail,
        };
        let back = ExecutionEvent::decode(&ev.to_cdr().expect("encodes"), WireFormat::Cdr)
            .expect("decodes");
        prop_assert_eq!(back, ev);
    }
}
