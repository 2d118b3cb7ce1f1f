//! Message definitions as one neutral type dictionary.
//!
//! Three text formats end up here: `ros2msg` and `ros1msg` (the `.msg` language, with the
//! `====` / `MSG: pkg/Type` separated dependency blocks that MCAP schemas and ROS 1 connection
//! records carry; see [`parse_msg`]) and the `ros2idl` subset that rosbag2 writes (see
//! [`parse_idl`]). Each yields a [`TypeDict`]: type name → [`MsgDef`] (fields with their
//! [`FieldType`] and default, constants). Names are canonical `pkg/msg/Type` whatever the
//! source spelled (`pkg/Type`, `Type` inside package `pkg`, `Header`, `pkg::msg::Type`).
//!
//! Nothing here reads files or decodes bytes; [`crate::msg::layout`] resolves a
//! dictionary into the plan the decoders walk.

mod idl;
mod msg;

use std::collections::BTreeMap;

pub use idl::parse_idl;
pub use msg::parse_msg;

/// Which `.msg` dialect a text is written in: it decides `byte`, `time`, `duration` and
/// default values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flavor {
    /// ROS 1: `byte` is int8, `time` / `duration` are builtins, no default values.
    Ros1,
    /// ROS 2: `byte` is an octet (uint8), `wstring`, bounded strings and arrays, defaults.
    Ros2,
}

/// A fixed-size wire type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    Bool,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Float32,
    Float64,
    /// ROS 1 `time`: `uint32 secs`, `uint32 nsecs`.
    Time,
    /// ROS 1 `duration`: `int32 secs`, `int32 nsecs`.
    Duration,
}

impl Primitive {
    /// Bytes on the wire (both CDR and ROS 1).
    pub fn size(self) -> usize {
        match self {
            Self::Bool | Self::Int8 | Self::UInt8 => 1,
            Self::Int16 | Self::UInt16 => 2,
            Self::Int32 | Self::UInt32 | Self::Float32 => 4,
            Self::Int64 | Self::UInt64 | Self::Float64 | Self::Time | Self::Duration => 8,
        }
    }

    /// CDR alignment: the size, except `time`/`duration`, which are two 4-byte integers.
    pub fn cdr_alignment(self) -> usize {
        match self {
            Self::Time | Self::Duration => 4,
            other => other.size(),
        }
    }

    /// Inclusive range of an integer type, `None` for the others.
    fn int_range(self) -> Option<(i128, i128)> {
        Some(match self {
            Self::Int8 => (i8::MIN.into(), i8::MAX.into()),
            Self::UInt8 => (0, u8::MAX.into()),
            Self::Int16 => (i16::MIN.into(), i16::MAX.into()),
            Self::UInt16 => (0, u16::MAX.into()),
            Self::Int32 => (i32::MIN.into(), i32::MAX.into()),
            Self::UInt32 => (0, u32::MAX.into()),
            Self::Int64 => (i64::MIN.into(), i64::MAX.into()),
            Self::UInt64 => (0, u64::MAX.into()),
            _ => return None,
        })
    }
}

/// The element type of a field, before any array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BaseType {
    Primitive(Primitive),
    /// `string` or `string<=N` (N characters, without the terminator).
    String {
        bound: Option<usize>,
    },
    /// `wstring` or `wstring<=N`.
    WString {
        bound: Option<usize>,
    },
    /// Another message, canonical `pkg/msg/Type`.
    Named(String),
}

/// How many elements a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    /// `T[N]`: exactly N, no length on the wire.
    Fixed(usize),
    /// `T[<=N]` / `sequence<T, N>`: a length prefix of at most N.
    Bounded(usize),
    /// `T[]` / `sequence<T>`: a length prefix.
    Unbounded,
}

/// A field's full type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldType {
    pub base: BaseType,
    pub array: Option<ArrayKind>,
}

/// A constant or default value as written in the definition.
#[derive(Debug, Clone, PartialEq)]
pub enum Literal {
    Bool(bool),
    Int(i128),
    Float(f64),
    String(String),
    Array(Vec<Literal>),
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub ty: FieldType,
    /// ROS 2 default value (`int32 x 5`, `@default (value=5)`).
    pub default: Option<Literal>,
}

/// A named constant of a message (`uint8 FOO=1`); never on the wire.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub ty: BaseType,
    pub value: Literal,
}

/// One message type.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MsgDef {
    /// Canonical `pkg/msg/Type`.
    pub name: String,
    pub fields: Vec<Field>,
    pub constants: Vec<Constant>,
}

impl MsgDef {
    /// The constant called `name`.
    pub fn constant(&self, name: &str) -> Option<&Constant> {
        self.constants.iter().find(|c| c.name == name)
    }
}

/// Type name → definition, the neutral form every text format parses into.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TypeDict {
    types: BTreeMap<String, MsgDef>,
}

impl TypeDict {
    /// The definition of `name` (any spelling [`canonical_name`] understands).
    pub fn get(&self, name: &str) -> Option<&MsgDef> {
        self.types.get(&canonical_name(name, ""))
    }

    /// Adds or replaces one definition.
    pub fn insert(&mut self, def: MsgDef) {
        self.types.insert(def.name.clone(), def);
    }

    /// Adds every definition of `other` that `self` lacks (`self` wins).
    pub fn fill_from(&mut self, other: &TypeDict) {
        for (name, def) in &other.types {
            self.types
                .entry(name.clone())
                .or_insert_with(|| def.clone());
        }
    }

    pub fn len(&self) -> usize {
        self.types.len()
    }

    pub fn is_empty(&self) -> bool {
        self.types.is_empty()
    }

    /// Definitions in name order.
    pub fn iter(&self) -> impl Iterator<Item = &MsgDef> {
        self.types.values()
    }
}

/// Why a definition could not be parsed or resolved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DefinitionError {
    #[error("definition of {type_name}: line {line}, column {column}: {message}")]
    Syntax {
        type_name: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("type {missing} (used by {used_by}) has no definition")]
    UnknownType { missing: String, used_by: String },
    #[error("type {type_name} contains itself")]
    Recursive { type_name: String },
    #[error("type {type_name} nests more than {max_depth} levels deep")]
    TooDeep { type_name: String, max_depth: usize },
    #[error("no definition for {type_name}: the channel has none and none is shipped")]
    NoDefinition { type_name: String },
    #[error("schema of {type_name} is not UTF-8")]
    NotUtf8 { type_name: String },
    #[error("schema encoding {encoding:?} of {type_name} is not supported")]
    UnsupportedSchemaEncoding { type_name: String, encoding: String },
    #[error("message encoding {encoding:?} of {type_name} is not supported (cdr, ros1)")]
    UnsupportedMessageEncoding { type_name: String, encoding: String },
}

/// Canonical `pkg/msg/Type` of a type reference written inside package `pkg` (empty when
/// unknown): `Header` → `std_msgs/msg/Header`, `Type` → `pkg/msg/Type`, `pkg/Type` →
/// `pkg/msg/Type`, `pkg::msg::Type` → `pkg/msg/Type`; `pkg/srv/Type` stays.
pub fn canonical_name(name: &str, pkg: &str) -> String {
    let name = name.trim().replace("::", "/");
    let parts: Vec<&str> = name.split('/').filter(|p| !p.is_empty()).collect();
    match parts.as_slice() {
        ["Header"] => "std_msgs/msg/Header".to_owned(),
        [ty] if !pkg.is_empty() => format!("{pkg}/msg/{ty}"),
        [p, ty] => format!("{p}/msg/{ty}"),
        _ => parts.join("/"),
    }
}

/// Package of a canonical name (`geometry_msgs/msg/Pose` → `geometry_msgs`).
pub fn package_of(name: &str) -> &str {
    name.split('/').next().unwrap_or("")
}

/// Checks that a literal fits a primitive (integers in range, bools, numbers for floats).
fn check_literal(prim: Primitive, lit: &Literal) -> Result<(), String> {
    match (prim, lit) {
        (Primitive::Bool, Literal::Bool(_)) => Ok(()),
        (Primitive::Float32 | Primitive::Float64, Literal::Float(_) | Literal::Int(_)) => Ok(()),
        (p, Literal::Int(v)) => match p.int_range() {
            Some((lo, hi)) if (lo..=hi).contains(v) => Ok(()),
            Some(_) => Err(format!("value {v} is out of range for {p:?}")),
            None => Err(format!("integer {v} given for {p:?}")),
        },
        (p, other) => Err(format!("{other:?} is not a value of {p:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_names_cover_every_spelling() {
        assert_eq!(
            canonical_name("Header", "sensor_msgs"),
            "std_msgs/msg/Header"
        );
        assert_eq!(
            canonical_name("Point", "geometry_msgs"),
            "geometry_msgs/msg/Point"
        );
        assert_eq!(
            canonical_name("geometry_msgs/Point", "x"),
            "geometry_msgs/msg/Point"
        );
        assert_eq!(
            canonical_name("geometry_msgs/msg/Point", ""),
            "geometry_msgs/msg/Point"
        );
        assert_eq!(
            canonical_name("geometry_msgs::msg::Point", ""),
            "geometry_msgs/msg/Point"
        );
        assert_eq!(
            canonical_name("test_msgs/srv/Foo_Event", ""),
            "test_msgs/srv/Foo_Event"
        );
    }

    #[test]
    fn literals_are_range_checked() {
        assert!(check_literal(Primitive::UInt8, &Literal::Int(255)).is_ok());
        assert!(check_literal(Primitive::UInt8, &Literal::Int(256)).is_err());
        assert!(check_literal(Primitive::Int8, &Literal::Int(-129)).is_err());
        assert!(check_literal(Primitive::Float32, &Literal::Int(3)).is_ok());
        assert!(check_literal(Primitive::Bool, &Literal::Int(3)).is_err());
    }
}
