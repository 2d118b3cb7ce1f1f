//! Typed decoders for this project's own messages (`schemas/ros/duplo_msgs/msg/`):
//! [`ExecutionEvent`] (`/assembly/event`) and the ground truth `duplo-batch synth` writes —
//! [`BrickStateArray`] of [`BrickState`] (`/gt/bricks`) and [`FaultLabel`] (`/gt/faults`).
//!
//! Like [`super::typed`], no value tree and no definition: the field order is that of the
//! `.msg` files, checked against the dynamic decoder on the same bytes (tests below). These are
//! ROS 2 types, so the bytes are CDR; a ROS 1 cursor is accepted the way `typed` accepts it
//! (no alignment, unsigned seconds, `seq` in the header) for symmetry only.
//!
//! `typed::Reader`'s field helpers are private to `typed.rs`, so this file reads through its
//! own small [`Fields`] cursor wrapper and overrides [`TypedMessage::decode`]; `read` (only
//! called by the default `decode`) is never used for these types.

use super::error::{DecodeError, WireError};
use super::typed::{Header, Reader, TypedMessage};
use super::wire::{Cursor, WireFormat};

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

/// A cursor that names the type and field of every failure (this file's twin of
/// `typed::Reader`, whose helpers are private to `typed.rs`).
struct Fields<'c, 'a> {
    c: &'c mut Cursor<'a>,
    type_name: &'static str,
}

impl Fields<'_, '_> {
    fn ctx<T>(&self, r: Result<T, WireError>, field: &str) -> Result<T, DecodeError> {
        r.map_err(|e| e.at(self.type_name, field))
    }

    fn u32(&mut self, field: &str) -> Result<u32, DecodeError> {
        let r = self.c.u32();
        self.ctx(r, field)
    }

    fn i32(&mut self, field: &str) -> Result<i32, DecodeError> {
        let r = self.c.i32();
        self.ctx(r, field)
    }

    fn f64(&mut self, field: &str) -> Result<f64, DecodeError> {
        let r = self.c.f64();
        self.ctx(r, field)
    }

    fn f64_array<const N: usize>(&mut self, field: &str) -> Result<[f64; N], DecodeError> {
        let mut out = [0.0; N];
        let r = self.c.f64s_into(&mut out);
        self.ctx(r, field)?;
        Ok(out)
    }

    fn string(&mut self, field: &str) -> Result<String, DecodeError> {
        let r = self.c.string(None, false);
        self.ctx(r, field)
    }

    /// A sequence length, checked against the bytes left at `min_elem` bytes per element.
    fn seq_len(&mut self, min_elem: usize, field: &str) -> Result<usize, DecodeError> {
        let r = self.c.seq_len(min_elem, None);
        self.ctx(r, field)
    }

    /// `builtin_interfaces/Time` (CDR) or `time` (ROS 1) as nanoseconds.
    fn stamp(&mut self, field: &str) -> Result<i64, DecodeError> {
        let sec = match self.c.format() {
            WireFormat::Cdr => i64::from(self.i32(field)?),
            WireFormat::Ros1 => i64::from(self.u32(field)?),
        };
        let nsec = i64::from(self.u32(field)?);
        Ok(sec * 1_000_000_000 + nsec)
    }

    fn header(&mut self) -> Result<Header, DecodeError> {
        let seq = match self.c.format() {
            WireFormat::Ros1 => Some(self.u32("header.seq")?),
            WireFormat::Cdr => None,
        };
        Ok(Header {
            stamp_nanos: self.stamp("header.stamp")?,
            frame_id: self.string("header.frame_id")?,
            seq,
        })
    }
}

/// Runs `read` over `bytes` in `format`, as `TypedMessage::decode` does for `typed`.
fn decode_with<T>(
    bytes: &[u8],
    format: WireFormat,
    type_name: &'static str,
    read: impl FnOnce(&mut Fields<'_, '_>) -> Result<T, DecodeError>,
) -> Result<T, DecodeError> {
    let mut cursor = match format {
        WireFormat::Cdr => Cursor::cdr(bytes, type_name)?,
        WireFormat::Ros1 => Cursor::ros1(bytes),
    };
    let msg = read(&mut Fields {
        c: &mut cursor,
        type_name,
    })?;
    cursor.finish(type_name)?;
    Ok(msg)
}

/// `read` is only reached through the default `decode`, which these types override.
fn not_through_reader(type_name: &str) -> DecodeError {
    DecodeError::MissingEncapsulation {
        type_name: type_name.to_owned(),
        len: 0,
    }
}

macro_rules! typed_via_fields {
    ($ty:ty, $name:literal, $read:path) => {
        impl TypedMessage for $ty {
            const TYPE_NAME: &'static str = $name;

            fn read(_: &mut Reader<'_, '_>) -> Result<Self, DecodeError> {
                Err(not_through_reader(Self::TYPE_NAME))
            }

            fn decode(bytes: &[u8], format: WireFormat) -> Result<Self, DecodeError> {
                decode_with(bytes, format, Self::TYPE_NAME, $read)
            }
        }
    };
}

typed_via_fields!(
    ExecutionEvent,
    "duplo_msgs/msg/ExecutionEvent",
    read_execution_event
);
typed_via_fields!(
    BrickState,
    "duplo_msgs/msg/BrickState",
    read_brick_state_root
);
typed_via_fields!(
    BrickStateArray,
    "duplo_msgs/msg/BrickStateArray",
    read_brick_state_array
);
typed_via_fields!(FaultLabel, "duplo_msgs/msg/FaultLabel", read_fault_label);

fn read_execution_event(r: &mut Fields<'_, '_>) -> Result<ExecutionEvent, DecodeError> {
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

fn read_brick_state_root(r: &mut Fields<'_, '_>) -> Result<BrickState, DecodeError> {
    read_brick_state(r)
}

fn read_brick_state(r: &mut Fields<'_, '_>) -> Result<BrickState, DecodeError> {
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

fn read_brick_state_array(r: &mut Fields<'_, '_>) -> Result<BrickStateArray, DecodeError> {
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

fn read_fault_label(r: &mut Fields<'_, '_>) -> Result<FaultLabel, DecodeError> {
    Ok(FaultLabel {
        stamp_nanos: r.stamp("stamp")?,
        step: r.u32("step")?,
        brick: r.string("brick")?,
        mode: r.string("mode")?,
        magnitude: r.f64("magnitude")?,
        detail: r.string("detail")?,
    })
}

#[cfg(test)]
mod tests {
    //! Each typed decoder against the dynamic decoder on the same hand-built bytes.

    use super::super::registry::{ChannelSchema, Registry};
    use super::super::value::Value;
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
