//! The definition-driven decoder: bytes + [`StructLayout`] → [`Value`] tree.
//!
//! One walker serves CDR and ROS 1; the `wire` module's cursor hides the differences.

use std::sync::Arc;

use super::error::DecodeError;
use super::layout::{Elem, FieldLayout, StructLayout};
use super::msgdef::{ArrayKind, Primitive};
use super::value::{Struct, Value};
use super::wire::{Cursor, WireFormat};

/// Decodes the messages of one channel into value trees.
#[derive(Debug, Clone)]
pub struct Decoder {
    layout: Arc<StructLayout>,
    format: WireFormat,
}

impl Decoder {
    /// A decoder for messages of `layout` serialized as `format`.
    pub fn new(layout: Arc<StructLayout>, format: WireFormat) -> Self {
        Self { layout, format }
    }

    /// The resolved type it decodes.
    pub fn layout(&self) -> &Arc<StructLayout> {
        &self.layout
    }

    /// Canonical `pkg/msg/Type` of the messages.
    pub fn type_name(&self) -> &str {
        &self.layout.type_name
    }

    pub fn format(&self) -> WireFormat {
        self.format
    }

    /// Decodes one message (for CDR, including its 4-byte encapsulation header) into a
    /// [`Value::Struct`]. Never panics; a short or inconsistent message is an error naming the
    /// field and offset.
    pub fn decode(&self, bytes: &[u8]) -> Result<Value, DecodeError> {
        let mut cursor = match self.format {
            WireFormat::Cdr => Cursor::cdr(bytes, &self.layout.type_name)?,
            WireFormat::Ros1 => Cursor::ros1(bytes),
        };
        let value = decode_struct(&mut cursor, &self.layout)?;
        cursor.finish(&self.layout.type_name)?;
        Ok(Value::Struct(value))
    }
}

pub(crate) fn decode_struct(
    c: &mut Cursor<'_>,
    layout: &StructLayout,
) -> Result<Struct, DecodeError> {
    if layout.fields.is_empty() {
        c.empty_struct();
    }
    let mut fields = Vec::with_capacity(layout.fields.len());
    for field in &layout.fields {
        let value = decode_field(c, layout, field)?;
        fields.push((Arc::clone(&field.name), value));
    }
    Ok(Struct {
        type_name: Arc::clone(&layout.type_name),
        fields,
    })
}

fn decode_field(
    c: &mut Cursor<'_>,
    owner: &StructLayout,
    field: &FieldLayout,
) -> Result<Value, DecodeError> {
    let Some(kind) = field.array else {
        return decode_elem(c, owner, field, None);
    };
    let at = c.offset();
    let min = field.elem.min_size();
    let count = match kind {
        ArrayKind::Fixed(n) => c.check_count(n as u64, min, at),
        ArrayKind::Bounded(bound) => c.seq_len(min, Some(bound)),
        ArrayKind::Unbounded => c.seq_len(min, None),
    }
    .map_err(|e| e.at(&owner.type_name, &field.name))?;
    if field.elem == Elem::Prim(Primitive::UInt8) {
        let bytes = c
            .take(count)
            .map_err(|e| e.at(&owner.type_name, &field.name))?;
        return Ok(Value::Bytes(bytes.to_vec()));
    }
    let mut items = Vec::with_capacity(count);
    for index in 0..count {
        items.push(decode_elem(c, owner, field, Some(index))?);
    }
    Ok(Value::Array(items))
}

fn decode_elem(
    c: &mut Cursor<'_>,
    owner: &StructLayout,
    field: &FieldLayout,
    index: Option<usize>,
) -> Result<Value, DecodeError> {
    let name = || match index {
        Some(i) => format!("{}[{i}]", field.name),
        None => field.name.to_string(),
    };
    match &field.elem {
        Elem::Prim(p) => c.prim(*p).map_err(|e| e.at(&owner.type_name, &name())),
        Elem::String { bound, wide } => c
            .string(*bound, *wide)
            .map(Value::String)
            .map_err(|e| e.at(&owner.type_name, &name())),
        Elem::Struct(inner) => decode_struct(c, inner)
            .map(Value::Struct)
            .map_err(|e| e.prefixed(&format!("{}.", name()))),
    }
}

#[cfg(test)]
mod tests {
    use super::super::layout::resolve;
    use super::super::msgdef::{Flavor, parse_msg};
    use super::*;

    fn decoder(text: &str, flavor: Flavor, format: WireFormat) -> Decoder {
        let dict = parse_msg(text, "p/msg/T", flavor).expect("parses");
        Decoder::new(resolve(&dict, "p/msg/T").expect("resolves"), format)
    }

    const NESTED: &str =
        "uint8 a\nfloat64 b\nInner[] items\nstring s\n===\nMSG: p/Inner\nint16 x\nstring name\n";

    /// A little-endian CDR encoding of NESTED with two items.
    fn nested_le() -> Vec<u8> {
        let mut b = vec![0, 1, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0];
        b.extend(2.5f64.to_le_bytes());
        b.extend(2u32.to_le_bytes());
        b.extend((-3i16).to_le_bytes());
        b.extend([0, 0]);
        b.extend(3u32.to_le_bytes());
        b.extend(b"ab\0");
        b.push(0);
        b.extend(7i16.to_le_bytes());
        b.extend([0, 0]);
        b.extend(1u32.to_le_bytes());
        b.push(0);
        b.extend([0, 0, 0]);
        b.extend(3u32.to_le_bytes());
        b.extend(b"hi\0");
        b
    }

    #[test]
    fn decodes_nested_cdr_with_alignment() {
        let d = decoder(NESTED, Flavor::Ros2, WireFormat::Cdr);
        let v = d.decode(&nested_le()).expect("decodes");
        assert_eq!(v.path("a"), Some(&Value::U8(5)));
        assert_eq!(v.path("b"), Some(&Value::F64(2.5)));
        assert_eq!(v.path("items.0.x"), Some(&Value::I16(-3)));
        assert_eq!(v.path("items.0.name").and_then(Value::as_str), Some("ab"));
        assert_eq!(v.path("items.1.x"), Some(&Value::I16(7)));
        assert_eq!(v.path("items.1.name").and_then(Value::as_str), Some(""));
        assert_eq!(v.path("s").and_then(Value::as_str), Some("hi"));
    }

    #[test]
    fn decodes_big_endian_cdr() {
        let d = decoder("uint16 a\nuint32[] b\n", Flavor::Ros2, WireFormat::Cdr);
        let bytes = [0, 0, 0, 0, 1, 2, 0, 0, 0, 0, 0, 1, 0, 0, 1, 0];
        let v = d.decode(&bytes).expect("decodes");
        assert_eq!(v.path("a"), Some(&Value::U16(0x0102)));
        assert_eq!(v.path("b"), Some(&Value::Array(vec![Value::U32(256)])));
    }

    #[test]
    fn decodes_ros1_time_duration_and_bytes() {
        let d = decoder(
            "time t\nduration d\nuint8[] data\nint8[2] f\n",
            Flavor::Ros1,
            WireFormat::Ros1,
        );
        let mut b = Vec::new();
        b.extend(1u32.to_le_bytes());
        b.extend(2u32.to_le_bytes());
        b.extend((-1i32).to_le_bytes());
        b.extend(5i32.to_le_bytes());
        b.extend(2u32.to_le_bytes());
        b.extend([9, 8, 0xff, 1]);
        let v = d.decode(&b).expect("decodes");
        assert_eq!(v.path("t"), Some(&Value::Time { sec: 1, nsec: 2 }));
        assert_eq!(v.path("d"), Some(&Value::Duration { sec: -1, nsec: 5 }));
        assert_eq!(
            v.path("data").and_then(Value::as_bytes),
            Some(&[9u8, 8][..])
        );
        assert_eq!(
            v.path("f"),
            Some(&Value::Array(vec![Value::I8(-1), Value::I8(1)]))
        );
        b.push(0);
        assert!(matches!(
            d.decode(&b),
            Err(DecodeError::TrailingBytes { trailing: 1, .. })
        ));
    }

    #[test]
    fn short_message_names_the_field_path_and_offset() {
        let d = decoder(NESTED, Flavor::Ros2, WireFormat::Cdr);
        let bytes = nested_le();
        let err = d.decode(&bytes[..36]).expect_err("truncated");
        assert_eq!(
            err,
            DecodeError::Truncated {
                type_name: "p/msg/Inner".into(),
                field: "items[1].x".into(),
                offset: 36,
                needed: 2,
                len: 36,
            }
        );
        assert!(err.to_string().contains("items[1].x"), "{err}");
        let short = d.decode(&bytes[..30]).expect_err("count past the end");
        assert_eq!(
            short,
            DecodeError::LengthExceedsData {
                type_name: "p/msg/T".into(),
                field: "items".into(),
                offset: 20,
                length: 2,
                remaining: 6,
            }
        );
    }

    #[test]
    fn every_prefix_of_a_message_fails_cleanly() {
        let d = decoder(NESTED, Flavor::Ros2, WireFormat::Cdr);
        let bytes = nested_le();
        for end in 0..bytes.len() {
            assert!(d.decode(&bytes[..end]).is_err(), "prefix {end} decoded");
        }
    }

    #[test]
    fn bounded_sequences_and_huge_fixed_arrays_are_checked() {
        let d = decoder("int32[<=2] a\n", Flavor::Ros2, WireFormat::Cdr);
        let bytes = [0, 1, 0, 0, 3, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0];
        assert!(matches!(
            d.decode(&bytes),
            Err(DecodeError::BoundExceeded {
                length: 3,
                bound: 2,
                ..
            })
        ));
        let d = decoder("float64[4000000000] a\n", Flavor::Ros2, WireFormat::Cdr);
        assert!(matches!(
            d.decode(&[0, 1, 0, 0, 0]),
            Err(DecodeError::LengthExceedsData { .. })
        ));
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..256)) {
            for (flavor, format) in [(Flavor::Ros2, WireFormat::Cdr), (Flavor::Ros1, WireFormat::Ros1)] {
                let d = decoder(NESTED, flavor, format);
                // An error or a value, never a panic; a value's strings came from the input.
                if let Ok(v) = d.decode(&bytes) {
                    proptest::prop_assert!(v.path("s").is_some());
                }
            }
        }

        #[test]
        fn arbitrary_definitions_never_panic(text in "[ -~\\n\\[\\]<=#/]{0,200}") {
            for flavor in [Flavor::Ros1, Flavor::Ros2] {
                if let Ok(dict) = parse_msg(&text, "p/msg/T", flavor) {
                    let _ = resolve(&dict, "p/msg/T");
                }
            }
            let _ = super::super::msgdef::parse_idl(&text, "p/msg/T");
        }
    }

    #[test]
    fn empty_structs_take_one_cdr_byte_and_no_ros1_bytes() {
        let d = decoder(
            "E e\nuint8 x\n===\nMSG: p/E\n",
            Flavor::Ros2,
            WireFormat::Cdr,
        );
        let v = d.decode(&[0, 1, 0, 0, 0, 42]).expect("decodes");
        assert_eq!(v.path("x"), Some(&Value::U8(42)));
        let d = decoder(
            "E e\nuint8 x\n===\nMSG: p/E\n",
            Flavor::Ros1,
            WireFormat::Ros1,
        );
        assert_eq!(
            d.decode(&[42]).expect("decodes").path("x"),
            Some(&Value::U8(42))
        );
    }
}
