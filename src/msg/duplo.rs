//! Typed decoders for this project's own messages (`schemas/ros/duplo_msgs/msg/`):
//! [`ExecutionEvent`] (`/assembly/event`) and the ground truth `duplo-batch synth` writes —
//! [`BrickStateArray`] of [`BrickState`] (`/gt/bricks`) and [`FaultLabel`] (`/gt/faults`).
//!
//! Like [`super::typed`], no value tree and no definition: the field order is that of the
//! `.msg` files, checked against the dynamic decoder on the same bytes (tests below). These are
//! ROS 2 types, so the bytes are CDR; a ROS 1 cursor is accepted the way `typed` accepts it
//! (no alignment, unsigned seconds, `seq` in the header) for symmetry only.
//!
//! Fields are read through `typed::Reader`, as the standard types are.

use super::error::DecodeError;
use super::typed::{Header, Reader, TypedMessage};
use super::wire::{CdrEncode, CdrWriter};

/// `geometry_msgs/Pose`: metres and a unit quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Metres.
    pub position: [f64; 3],
    /// Quaternion x, y, z, w.
    pub orientation: [f64; 4],
}

/// `duplo_msgs/ExecutionEvent`: one transition of the execution state machine.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExecutionEvent {
    pub stamp_nanos: i64,
    pub step: u32,
    pub brick: String,
    /// One of the `STATE_*` constants ([`ExecutionEvent::STATES`]).
    pub state: String,
    pub attempt: u32,
    /// `ok`, `retry` or `failed`.
    pub result: String,
    pub detail: String,
}

impl ExecutionEvent {
    /// The values of the definition's `STATE_*` constants, in cycle order.
    pub const STATES: [&'static str; 12] = [
        "PLAN",
        "PERCEIVE",
        "PREGRASP",
        "DESCENDTOGRASP",
        "GRASP",
        "LIFT",
        "PREPLACE",
        "DESCENDTOPLACE",
        "RELEASE",
        "RETREAT",
        "DONE",
        "FAILED",
    ];
}

/// `duplo_msgs/BrickState`: one brick's ground-truth body-centre pose.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BrickState {
    /// Name in the target spec.
    pub name: String,
    /// Catalog type, e.g. `brick_2x4`.
    pub brick_type: String,
    pub color: String,
    /// Body centre in the header's frame (`base`).
    pub pose: Pose,
    /// One of [`BrickState::ATTACHED_PICK`] and its siblings.
    pub attached_to: String,
}

impl BrickState {
    pub const ATTACHED_PICK: &'static str = "pick";
    pub const ATTACHED_GRIPPER: &'static str = "gripper";
    pub const ATTACHED_ASSEMBLY: &'static str = "assembly";
    pub const ATTACHED_LOOSE: &'static str = "loose";
}

/// `duplo_msgs/BrickStateArray`: every brick at one instant (`header.frame_id` = `base`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BrickStateArray {
    pub header: Header,
    pub bricks: Vec<BrickState>,
}

/// `duplo_msgs/FaultLabel`: one injected fault.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaultLabel {
    pub stamp_nanos: i64,
    pub step: u32,
    pub brick: String,
    pub mode: String,
    /// In the mode's SI unit (metres, radians).
    pub magnitude: f64,
    pub detail: String,
}

macro_rules! typed_message {
    ($ty:ty, $name:literal, $read:path) => {
        impl TypedMessage for $ty {
            const TYPE_NAME: &'static str = $name;

            fn read(r: &mut Reader<'_, '_>) -> Result<Self, DecodeError> {
                $read(r)
            }
        }
    };
}

typed_message!(
    ExecutionEvent,
    "duplo_msgs/msg/ExecutionEvent",
    read_execution_event
);
typed_message!(BrickState, "duplo_msgs/msg/BrickState", read_brick_state);
typed_message!(
    BrickStateArray,
    "duplo_msgs/msg/BrickStateArray",
    read_brick_state_array
);
typed_message!(FaultLabel, "duplo_msgs/msg/FaultLabel", read_fault_label);

fn read_execution_event(r: &mut Reader<'_, '_>) -> Result<ExecutionEvent, DecodeError> {
    Ok(ExecutionEvent {
        stamp_nanos: r.stamp("stamp")?,
        step: r.u32("step")?,
        brick: r.string("brick")?,
        state: r.string("state")?,
        attempt: r.u32("attempt")?,
        result: r.string("result")?,
        detail: r.string("detail")?,
    })
}

fn read_brick_state(r: &mut Reader<'_, '_>) -> Result<BrickState, DecodeError> {
    Ok(BrickState {
        name: r.string("name")?,
        brick_type: r.string("type")?,
        color: r.string("color")?,
        pose: Pose {
            position: r.f64_array("pose.position")?,
            orientation: r.f64_array("pose.orientation")?,
        },
        attached_to: r.string("attached_to")?,
    })
}

fn read_brick_state_array(r: &mut Reader<'_, '_>) -> Result<BrickStateArray, DecodeError> {
    // Four strings (>= 4 bytes each) + 7 float64.
    const MIN_BRICK: usize = 4 * 4 + 56;
    let header = r.header()?;
    let n = r.seq_len(MIN_BRICK, "bricks")?;
    let mut bricks = Vec::with_capacity(n);
    for i in 0..n {
        let b = read_brick_state(r).map_err(|e| e.prefixed(&format!("bricks[{i}].")))?;
        bricks.push(b);
    }
    Ok(BrickStateArray { header, bricks })
}

fn read_fault_label(r: &mut Reader<'_, '_>) -> Result<FaultLabel, DecodeError> {
    Ok(FaultLabel {
        stamp_nanos: r.stamp("stamp")?,
        step: r.u32("step")?,
        brick: r.string("brick")?,
        mode: r.string("mode")?,
        magnitude: r.f64("magnitude")?,
        detail: r.string("detail")?,
    })
}

// ---- writing: the same field order, as CDR ----

impl CdrEncode for ExecutionEvent {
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
    //! Each typed decoder against the dynamic decoder on the same hand-built bytes.

    use super::super::registry::{ChannelSchema, Registry};
    use super::super::value::Value;
    use super::super::wire::WireFormat;
    use super::*;

    /// Little-endian CDR, enough for the tests (the real writer is `synth::record::cdr`,
    /// which sits outside `ingest` and is round-tripped against these decoders there).
    struct Le(Vec<u8>);

    impl Le {
        fn new() -> Self {
            Le(vec![0, 1, 0, 0])
        }
        fn align(&mut self, n: usize) {
            while !(self.0.len() - 4).is_multiple_of(n) {
                self.0.push(0);
            }
        }
        fn u32(&mut self, v: u32) -> &mut Self {
            self.align(4);
            self.0.extend(v.to_le_bytes());
            self
        }
        fn i32(&mut self, v: i32) -> &mut Self {
            self.align(4);
            self.0.extend(v.to_le_bytes());
            self
        }
        fn f64(&mut self, v: f64) -> &mut Self {
            self.align(8);
            self.0.extend(v.to_le_bytes());
            self
        }
        fn s(&mut self, s: &str) -> &mut Self {
            self.u32(s.len() as u32 + 1);
            self.0.extend(s.as_bytes());
            self.0.push(0);
            self
        }
        fn brick(&mut self, name: &str, z: f64) -> &mut Self {
            self.s(name).s("brick_2x4").s("red");
            for v in [
                0.1,
                -0.2,
                z,
                0.0,
                0.0,
                0.38268343236508984,
                0.9238795325112867,
            ] {
                self.f64(v);
            }
            self.s("assembly")
        }
    }

    fn dynamic(type_name: &str, bytes: &[u8]) -> Value {
        let registry = Registry::shared().expect("shipped definitions");
        let ch = ChannelSchema {
            type_name,
            message_encoding: "cdr",
            schema_encoding: "",
            schema: b"",
        };
        registry
            .decoder_for(&ch)
            .expect("shipped type")
            .decode(bytes)
            .expect("dynamic decodes")
    }

    fn f(v: &Value, path: &str) -> f64 {
        v.path(path).and_then(Value::as_f64).expect(path)
    }
    fn i(v: &Value, path: &str) -> i64 {
        v.path(path).and_then(Value::as_i64).expect(path)
    }
    fn s<'v>(v: &'v Value, path: &str) -> &'v str {
        v.path(path).and_then(Value::as_str).expect(path)
    }
    fn stamp(v: &Value, path: &str) -> i64 {
        i(v, &format!("{path}.sec")) * 1_000_000_000 + i(v, &format!("{path}.nanosec"))
    }

    fn check_brick(v: &Value, b: &BrickState) {
        assert_eq!(s(v, "name"), b.name);
        assert_eq!(s(v, "type"), b.brick_type);
        assert_eq!(s(v, "color"), b.color);
        assert_eq!(s(v, "attached_to"), b.attached_to);
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            assert_eq!(f(v, &format!("pose.position.{axis}")), b.pose.position[k]);
        }
        for (k, axis) in ["x", "y", "z", "w"].iter().enumerate() {
            assert_eq!(
                f(v, &format!("pose.orientation.{axis}")),
                b.pose.orientation[k]
            );
        }
    }

    #[test]
    fn execution_event_matches_the_dynamic_decoder() {
        let mut w = Le::new();
        w.i32(1_700_000_000).u32(42).u32(3).s("b2").s("GRASP");
        w.u32(2).s("retry").s("slipped");
        let typed = ExecutionEvent::decode(&w.0, WireFormat::Cdr).expect("typed");
        let v = dynamic(ExecutionEvent::TYPE_NAME, &w.0);
        assert_eq!(typed.stamp_nanos, stamp(&v, "stamp"));
        assert_eq!(typed.stamp_nanos, 1_700_000_000_000_000_042);
        assert_eq!(i64::from(typed.step), i(&v, "step"));
        assert_eq!(typed.brick, s(&v, "brick"));
        assert_eq!(typed.state, s(&v, "state"));
        assert_eq!(i64::from(typed.attempt), i(&v, "attempt"));
        assert_eq!(typed.result, s(&v, "result"));
        assert_eq!(typed.detail, s(&v, "detail"));
    }

    #[test]
    fn brick_state_array_matches_the_dynamic_decoder() {
        let mut w = Le::new();
        w.i32(5).u32(6).s("base").u32(2);
        w.brick("b1", 0.0096).brick("b2", 0.0288);
        let typed = BrickStateArray::decode(&w.0, WireFormat::Cdr).expect("typed");
        let v = dynamic(BrickStateArray::TYPE_NAME, &w.0);
        assert_eq!(typed.header.stamp_nanos, stamp(&v, "header.stamp"));
        assert_eq!(typed.header.frame_id, s(&v, "header.frame_id"));
        let bricks = v.path("bricks").and_then(Value::as_array).expect("bricks");
        assert_eq!(bricks.len(), 2);
        assert_eq!(typed.bricks.len(), 2);
        for (b, bv) in typed.bricks.iter().zip(bricks) {
            check_brick(bv, b);
        }
        assert_eq!(typed.bricks[1].pose.position[2], 0.0288);
    }

    #[test]
    fn brick_state_alone_matches_the_dynamic_decoder() {
        let mut w = Le::new();
        w.brick("b7", 0.05);
        let typed = BrickState::decode(&w.0, WireFormat::Cdr).expect("typed");
        check_brick(&dynamic(BrickState::TYPE_NAME, &w.0), &typed);
    }

    #[test]
    fn fault_label_matches_the_dynamic_decoder() {
        let mut w = Le::new();
        w.i32(9).u32(10).u32(4).s("b3").s("off_center_closure");
        w.f64(0.004).s("x offset");
        let typed = FaultLabel::decode(&w.0, WireFormat::Cdr).expect("typed");
        let v = dynamic(FaultLabel::TYPE_NAME, &w.0);
        assert_eq!(typed.stamp_nanos, stamp(&v, "stamp"));
        assert_eq!(i64::from(typed.step), i(&v, "step"));
        assert_eq!(typed.brick, s(&v, "brick"));
        assert_eq!(typed.mode, s(&v, "mode"));
        assert_eq!(typed.magnitude, f(&v, "magnitude"));
        assert_eq!(typed.detail, s(&v, "detail"));
    }

    #[test]
    fn truncated_bricks_name_the_element_and_field() {
        let mut w = Le::new();
        w.i32(5).u32(6).s("base").u32(2);
        w.brick("b1", 0.0096).brick("b2", 0.0288);
        let bytes = &w.0;
        let err =
            BrickStateArray::decode(&bytes[..bytes.len() - 3], WireFormat::Cdr).expect_err("short");
        assert_eq!(err.field(), Some("bricks[1].attached_to"));
        for end in 0..bytes.len() {
            assert!(
                BrickStateArray::decode(&bytes[..end], WireFormat::Cdr).is_err(),
                "{end}"
            );
        }
        let lying = [
            0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 9, 9, 9, 9,
        ];
        assert!(matches!(
            BrickStateArray::decode(&lying, WireFormat::Cdr),
            Err(DecodeError::LengthExceedsData { .. })
        ));
    }

    #[test]
    fn execution_event_states_match_the_definition() {
        let registry = Registry::shared().expect("shipped definitions");
        let def = registry
            .shipped()
            .get(ExecutionEvent::TYPE_NAME)
            .expect("shipped");
        for state in ExecutionEvent::STATES {
            assert!(def.constant(&format!("STATE_{state}")).is_some(), "{state}");
        }
        let brick = registry
            .shipped()
            .get(BrickState::TYPE_NAME)
            .expect("shipped");
        for c in ["PICK", "GRIPPER", "ASSEMBLY", "LOOSE"] {
            assert!(brick.constant(&format!("ATTACHED_{c}")).is_some(), "{c}");
        }
    }
}
