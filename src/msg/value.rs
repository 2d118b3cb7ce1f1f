//! The dynamic value tree that the definition-driven decoders produce.
//!
//! A decoded message is a [`Value::Struct`] whose fields keep the order of the definition.
//! Arrays of `uint8` (ROS 2 `byte`, `char`, `uint8`; ROS 1 `char`, `uint8`) become
//! [`Value::Bytes`] so image payloads stay one buffer; every other array is [`Value::Array`].
//! Field names are shared with the decoder's layout (`Arc<str>`), so decoding a message does
//! not allocate its field names again.

use std::sync::Arc;

/// One decoded value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    I8(i8),
    U8(u8),
    I16(i16),
    U16(u16),
    I32(i32),
    U32(u32),
    I64(i64),
    U64(u64),
    F32(f32),
    F64(f64),
    /// ROS 1 `time`.
    Time {
        sec: u32,
        nsec: u32,
    },
    /// ROS 1 `duration`.
    Duration {
        sec: i32,
        nsec: i32,
    },
    String(String),
    Bytes(Vec<u8>),
    Array(Vec<Value>),
    Struct(Struct),
}

/// A decoded message or nested message.
#[derive(Debug, Clone, PartialEq)]
pub struct Struct {
    /// Canonical `pkg/msg/Type`.
    pub type_name: Arc<str>,
    /// Fields in definition order.
    pub fields: Vec<(Arc<str>, Value)>,
}

impl Struct {
    /// The field called `name`.
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.fields
            .iter()
            .find(|(n, _)| &**n == name)
            .map(|(_, v)| v)
    }
}

impl Value {
    /// Follows a dotted path of field names and array indices: `header.stamp.sec`,
    /// `transforms.0.child_frame_id`.
    pub fn path(&self, path: &str) -> Option<&Value> {
        path.split('.')
            .filter(|p| !p.is_empty())
            .try_fold(self, |v, part| match v {
                Value::Struct(s) => s.get(part),
                Value::Array(items) => part.parse::<usize>().ok().and_then(|i| items.get(i)),
                _ => None,
            })
    }

    pub fn as_struct(&self) -> Option<&Struct> {
        match self {
            Value::Struct(s) => Some(s),
            _ => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    pub fn as_bytes(&self) -> Option<&[u8]> {
        match self {
            Value::Bytes(b) => Some(b),
            _ => None,
        }
    }

    pub fn as_array(&self) -> Option<&[Value]> {
        match self {
            Value::Array(a) => Some(a),
            _ => None,
        }
    }

    /// Any integer that fits an `i64` (not bools, not floats).
    pub fn as_i64(&self) -> Option<i64> {
        Some(match *self {
            Value::I8(v) => v.into(),
            Value::U8(v) => v.into(),
            Value::I16(v) => v.into(),
            Value::U16(v) => v.into(),
            Value::I32(v) => v.into(),
            Value::U32(v) => v.into(),
            Value::I64(v) => v,
            Value::U64(v) => i64::try_from(v).ok()?,
            _ => return None,
        })
    }

    /// Any number as `f64` (integers converted, possibly rounded).
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::F32(v) => Some(v.into()),
            Value::F64(v) => Some(v),
            Value::U64(v) => Some(v as f64),
            _ => self.as_i64().map(|v| v as f64),
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match *self {
            Value::Bool(b) => Some(b),
            _ => None,
        }
    }

    /// A JSON rendering: structs as objects (keys sorted, as `serde_json` keeps them), bytes as number arrays,
    /// `time`/`duration` as `{"sec", "nsec"}`, non-finite floats as strings (`"nan"`, `"inf"`,
    /// `"-inf"`).
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::Value as J;
        match self {
            Value::Bool(b) => J::Bool(*b),
            Value::U64(v) => J::from(*v),
            Value::F32(v) => float_json(f64::from(*v)),
            Value::F64(v) => float_json(*v),
            Value::Time { sec, nsec } => serde_json::json!({ "sec": sec, "nsec": nsec }),
            Value::Duration { sec, nsec } => serde_json::json!({ "sec": sec, "nsec": nsec }),
            Value::String(s) => J::String(s.clone()),
            Value::Bytes(b) => J::Array(b.iter().map(|v| J::from(*v)).collect()),
            Value::Array(a) => J::Array(a.iter().map(Value::to_json).collect()),
            Value::Struct(s) => J::Object(
                s.fields
                    .iter()
                    .map(|(n, v)| (n.to_string(), v.to_json()))
                    .collect(),
            ),
            other => other.as_i64().map_or(J::Null, J::from),
        }
    }
}

fn float_json(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
    } else if v.is_nan() {
        "nan".into()
    } else if v > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Value {
        let inner = Struct {
            type_name: "p/msg/In".into(),
            fields: vec![("sec".into(), Value::I32(-3))],
        };
        Value::Struct(Struct {
            type_name: "p/msg/Out".into(),
            fields: vec![
                ("stamp".into(), Value::Struct(inner)),
                (
                    "items".into(),
                    Value::Array(vec![Value::F64(1.5), Value::F32(f32::NAN)]),
                ),
                ("data".into(), Value::Bytes(vec![1, 2])),
            ],
        })
    }

    #[test]
    fn paths_reach_nested_fields_and_array_items() {
        let v = sample();
        assert_eq!(v.path("stamp.sec").and_then(Value::as_i64), Some(-3));
        assert_eq!(v.path("items.0").and_then(Value::as_f64), Some(1.5));
        assert!(v.path("items.2").is_none());
        assert!(v.path("stamp.nope").is_none());
        assert_eq!(
            v.path("data").and_then(Value::as_bytes),
            Some(&[1u8, 2][..])
        );
    }

    #[test]
    fn json_renders_every_kind_and_marks_non_finite_floats() {
        let j = sample().to_json();
        assert_eq!(
            j.to_string(),
            r#"{"data":[1,2],"items":[1.5,"nan"],"stamp":{"sec":-3}}"#
        );
    }
}
