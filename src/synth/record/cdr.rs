//! A hand-written XCDR1 little-endian writer and [`CdrEncode`] for the messages a synthetic
//! run records.
//!
//! The layout is the one `ingest::decode` reads (see its `wire` module): a 4-byte
//! encapsulation header `00 01 00 00`, each primitive aligned to its size relative to the end
//! of that header, strings as a `u32` length that counts a NUL terminator then the bytes and
//! the NUL, sequences as a `u32` count then the elements. Field orders are those of the ROS 2
//! Humble definitions in `schemas/ros/`; every encoder is round-tripped through our typed
//! decoders (tests below) and, for whole recordings, through rosbags and mcap-ros2-support
//! (`tests/synth_record_interop.rs`).
//!
//! Why hand-written (nothing below was built here; from `../shared/DEPENDENCIES.md` and the
//! crates' docs on docs.rs): no maintained Rust crate writes ROS 2 CDR for *dynamic* schemas
//! without a DDS stack. `re_cdr` 0.1 (the version DEPENDENCIES.md pins with `re_ros_msg`
//! =0.36.3) decodes and does not handle the encapsulation header; its later releases add a
//! writer but sit with `re_ros_msg` releases that need rustc >= 1.96. `cdr` 0.2 and
//! `cdr-encoding` 0.10 (RustDDS) are serde-based OMG CDR writers for *static* types: they
//! would need serde derives on `ingest::decode::typed`'s structs (not ours to change) or a
//! mirror struct per type, plus a check of ROS 2's string/bool conventions. `ros2_message` is
//! little-endian-only and untested; `ros2-interfaces-*`, `r2r` and `rclrs` pull a DDS stack
//! or a ROS 2 install. The writer below is ~100 lines and every type is round-trip tested.

use crate::ingest::decode::typed::{
    CameraInfo, Header, Image, JointState, TfMessage, TransformStamped,
};
use crate::ingest::decode::{BrickState, BrickStateArray, ExecutionEvent, FaultLabel, Pose};

/// Why a value cannot be written as CDR (lengths are `u32` on the wire).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    #[error("{type_name}: field `{field}` has {len} elements, more than CDR's u32 length holds")]
    TooLong {
        type_name: &'static str,
        field: &'static str,
        len: usize,
    },
}

/// A growing little-endian CDR message, header included.
///
/// Writes never fail; a string or sequence too long for its `u32` length is remembered and
/// reported once by [`CdrWriter::finish`], so encoders stay straight-line code.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
    type_name: &'static str,
    error: Option<CdrError>,
}

/// Bytes of the encapsulation header; alignment counts from its end.
const HEADER_LEN: usize = 4;
/// CDR little-endian (`CDR_LE`), no options.
const ENCAPSULATION_LE: [u8; HEADER_LEN] = [0x00, 0x01, 0x00, 0x00];

impl CdrWriter {
    /// An empty message of `type_name` with room for `capacity` body bytes.
    pub fn with_capacity(type_name: &'static str, capacity: usize) -> Self {
        let mut buf = Vec::with_capacity(capacity + HEADER_LEN);
        buf.extend_from_slice(&ENCAPSULATION_LE);
        Self {
            buf,
            type_name,
            error: None,
        }
    }

    /// The finished message, or the first length that did not fit.
    pub fn finish(self) -> Result<Vec<u8>, CdrError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.buf),
        }
    }

    fn align(&mut self, n: usize) {
        let pad = (n - (self.buf.len() - HEADER_LEN) % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Fixed-size `float64[N]`: no length on the wire.
    pub fn f64_array(&mut self, v: &[f64]) {
        if v.is_empty() {
            return;
        }
        self.align(8);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// A sequence or string length; `field` names it if it does not fit in `u32`.
    pub fn len(&mut self, len: usize, field: &'static str) {
        let n = match u32::try_from(len) {
            Ok(n) => n,
            Err(_) => {
                self.fail(field, len);
                u32::MAX
            }
        };
        self.u32(n);
    }

    fn fail(&mut self, field: &'static str, len: usize) {
        if self.error.is_none() {
            self.error = Some(CdrError::TooLong {
                type_name: self.type_name,
                field,
                len,
            });
        }
    }

    /// `string`: length counting the NUL, bytes, NUL.
    pub fn string(&mut self, s: &str, field: &'static str) {
        self.len(s.len() + 1, field);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// `uint8[]`: count, bytes.
    pub fn bytes(&mut self, b: &[u8], field: &'static str) {
        self.len(b.len(), field);
        self.buf.extend_from_slice(b);
    }

    /// `float64[]`: count, values.
    pub fn f64_seq(&mut self, v: &[f64], field: &'static str) {
        self.len(v.len(), field);
        self.f64_array(v);
    }

    /// `string[]`: count, strings.
    pub fn string_seq(&mut self, v: &[String], field: &'static str) {
        self.len(v.len(), field);
        for s in v {
            self.string(s, field);
        }
    }

    /// `builtin_interfaces/Time` from nanoseconds (`sec` floors, `nanosec` in 0..1e9).
    pub fn stamp(&mut self, nanos: i64) {
        let sec = nanos.div_euclid(1_000_000_000);
        // In range by construction: rem_euclid is in 0..1e9.
        let nanosec = nanos.rem_euclid(1_000_000_000) as u32;
        // Times past 2038 (or before 1901) do not fit ROS 2's int32 seconds: saturate.
        let sec = i32::try_from(sec).unwrap_or(if sec < 0 { i32::MIN } else { i32::MAX });
        self.i32(sec);
        self.u32(nanosec);
    }

    /// ROS 2 `std_msgs/Header` (`seq`, a ROS 1 field, is not written).
    pub fn header(&mut self, h: &Header) {
        self.stamp(h.stamp_nanos);
        self.string(&h.frame_id, "header.frame_id");
    }

    /// `geometry_msgs/Pose`.
    pub fn pose(&mut self, p: &Pose) {
        self.f64_array(&p.position);
        self.f64_array(&p.orientation);
    }
}

/// A message type this writer can encode as ROS 2 CDR.
pub trait CdrEncode {
    /// Canonical ROS 2 type name (`sensor_msgs/msg/Image`).
    const TYPE_NAME: &'static str;

    /// Writes the fields in definition order.
    fn encode_fields(&self, w: &mut CdrWriter);

    /// Body bytes to reserve up front (a hint; images use their pixel count).
    fn size_hint(&self) -> usize {
        256
    }

    /// The whole message, encapsulation header included.
    fn to_cdr(&self) -> Result<Vec<u8>, CdrError> {
        let mut w = CdrWriter::with_capacity(Self::TYPE_NAME, self.size_hint());
        self.encode_fields(&mut w);
        w.finish()
    }
}

impl CdrEncode for Image {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/Image";

    fn size_hint(&self) -> usize {
        self.data.len() + 64 + self.header.frame_id.len() + self.encoding.len()
    }

    fn encode_fields(&self, w: &mut CdrWriter) {
        w.header(&self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.encoding, "encoding");
        w.bool(self.is_bigendian);
        w.u32(self.step);
        w.bytes(&self.data, "data");
    }
}

impl CdrEncode for CameraInfo {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/CameraInfo";

    fn size_hint(&self) -> usize {
        400 + 8 * self.d.len()
    }

    fn encode_fields(&self, w: &mut CdrWriter) {
        w.header(&self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.distortion_model, "distortion_model");
        w.f64_seq(&self.d, "d");
        w.f64_array(&self.k);
        w.f64_array(&self.r);
        w.f64_array(&self.p);
        w.u32(self.binning_x);
        w.u32(self.binning_y);
        w.u32(self.roi.x_offset);
        w.u32(self.roi.y_offset);
        w.u32(self.roi.height);
        w.u32(self.roi.width);
        w.bool(self.roi.do_rectify);
    }
}

impl CdrEncode for JointState {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/JointState";

    fn size_hint(&self) -> usize {
        64 + self.name.iter().map(|n| n.len() + 8).sum::<usize>()
            + 8 * (self.position.len() + self.velocity.len() + self.effort.len())
    }

    fn encode_fields(&self, w: &mut CdrWriter) {
        w.header(&self.header);
        w.string_seq(&self.name, "name");
        w.f64_seq(&self.position, "position");
        w.f64_seq(&self.velocity, "velocity");
        w.f64_seq(&self.effort, "effort");
    }
}

impl CdrEncode for TfMessage {
    const TYPE_NAME: &'static str = "tf2_msgs/msg/TFMessage";

    fn size_hint(&self) -> usize {
        8 + self.transforms.len() * 128
    }

    fn encode_fields(&self, w: &mut CdrWriter) {
        w.len(self.transforms.len(), "transforms");
        for t in &self.transforms {
            encode_transform(t, w);
        }
    }
}

fn encode_transform(t: &TransformStamped, w: &mut CdrWriter) {
    w.header(&t.header);
    w.string(&t.child_frame_id, "transforms.child_frame_id");
    w.f64_array(&t.translation);
    w.f64_array(&t.rotation);
}

impl CdrEncode for ExecutionEvent {
    const TYPE_NAME: &'static str = "duplo_msgs/msg/ExecutionEvent";

    fn encode_fields(&self, w: &mut CdrWriter) {
        w.stamp(self.stamp_nanos);
        w.u32(self.step);
        w.string(&self.brick, "brick");
        w.string(&self.state, "state");
        w.u32(self.attempt);
        w.string(&self.result, "result");
        w.string(&self.detail, "detail");
    }
}

impl CdrEncode for BrickState {
    const TYPE_NAME: &'static str = "duplo_msgs/msg/BrickState";

    fn encode_fields(&self, w: &mut CdrWriter) {
        encode_brick(self, w);
    }
}

fn encode_brick(b: &BrickState, w: &mut CdrWriter) {
    w.string(&b.name, "name");
    w.string(&b.brick_type, "type");
    w.string(&b.color, "color");
    w.pose(&b.pose);
    w.string(&b.attached_to, "attached_to");
}

impl CdrEncode for BrickStateArray {
    const TYPE_NAME: &'static str = "duplo_msgs/msg/BrickStateArray";

    fn size_hint(&self) -> usize {
        32 + self.bricks.len() * 128
    }

    fn encode_fields(&self, w: &mut CdrWriter) {
        w.header(&self.header);
        w.len(self.bricks.len(), "bricks");
        for b in &self.bricks {
            encode_brick(b, w);
        }
    }
}

impl CdrEncode for FaultLabel {
    const TYPE_NAME: &'static str = "duplo_msgs/msg/FaultLabel";

    fn encode_fields(&self, w: &mut CdrWriter) {
        w.stamp(self.stamp_nanos);
        w.u32(self.step);
        w.string(&self.brick, "brick");
        w.string(&self.mode, "mode");
        w.f64(self.magnitude);
        w.string(&self.detail, "detail");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::decode::typed::RegionOfInterest;
    use crate::ingest::decode::{TypedMessage, WireFormat};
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
}
