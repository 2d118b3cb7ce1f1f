//! Which definition decodes a channel: its own schema, else the shipped standard types.
//!
//! [`Registry::decoder_for`] takes what a container reader knows about a channel
//! ([`ChannelSchema`]: type name, message encoding, schema encoding, schema bytes), parses the
//! schema, fills dependencies the schema lacks from the definitions shipped in
//! `schemas/ros/` (embedded in the binary), resolves the type and returns a [`Decoder`].
//! Shipped definitions are ROS 2 ones, so they fill in for CDR channels only: a ROS 1 channel
//! always carries its own definition (its connection record), and one without is an error.

use std::sync::OnceLock;

use super::dynamic::Decoder;
use super::layout::resolve;
use super::msgdef::{DefinitionError, Flavor, TypeDict, canonical_name, parse_idl, parse_msg};
use super::wire::WireFormat;

use super::shipped::SHIPPED;

/// What a container reader hands over about one channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSchema<'a> {
    /// Message type as recorded (`sensor_msgs/msg/Image`, `sensor_msgs/Image`).
    pub type_name: &'a str,
    /// `cdr` or `ros1`.
    pub message_encoding: &'a str,
    /// `ros2msg`, `ros2idl`, `ros1msg`, or empty / `none` / `unknown` when there is none.
    pub schema_encoding: &'a str,
    /// The definition text (may be empty).
    pub schema: &'a [u8],
}

/// The shipped standard definitions and the logic that picks a channel's definition.
#[derive(Debug, Clone)]
pub struct Registry {
    shipped: TypeDict,
}

impl Registry {
    /// Parses the definitions embedded from `schemas/ros/`.
    pub fn new() -> Result<Self, DefinitionError> {
        let mut shipped = TypeDict::default();
        for (name, text) in SHIPPED {
            shipped.fill_from(&parse_msg(text, name, Flavor::Ros2)?);
        }
        Ok(Self { shipped })
    }

    /// A process-wide registry, parsed once.
    pub fn shared() -> Result<&'static Registry, DefinitionError> {
        static SHARED: OnceLock<Result<Registry, DefinitionError>> = OnceLock::new();
        SHARED
            .get_or_init(Registry::new)
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Adds (or replaces) fallback definitions from ROS 2 `.msg` text, e.g. the `.msg` files
    /// a user keeps for custom types that old `.db3` recordings do not carry. The caller reads
    /// the files; `type_name` names the text's first block (`pkg/msg/Type`).
    pub fn add_definition(&mut self, type_name: &str, text: &str) -> Result<(), DefinitionError> {
        let dict = parse_msg(text, type_name, Flavor::Ros2)?;
        for def in dict.iter() {
            self.shipped.insert(def.clone());
        }
        Ok(())
    }

    /// The fallback definitions: shipped, plus any [`Registry::add_definition`] added.
    pub fn shipped(&self) -> &TypeDict {
        &self.shipped
    }

    /// The wire format a message encoding names.
    pub fn wire_format(ch: &ChannelSchema<'_>) -> Result<WireFormat, DefinitionError> {
        match ch.message_encoding {
            "cdr" => Ok(WireFormat::Cdr),
            "ros1" => Ok(WireFormat::Ros1),
            other => Err(DefinitionError::UnsupportedMessageEncoding {
                type_name: ch.type_name.to_owned(),
                encoding: other.to_owned(),
            }),
        }
    }

    /// The type dictionary that decodes `ch`: its schema, completed from the shipped types
    /// for CDR channels.
    pub fn dictionary_for(&self, ch: &ChannelSchema<'_>) -> Result<TypeDict, DefinitionError> {
        let format = Self::wire_format(ch)?;
        let root = canonical_name(ch.type_name, "");
        let text = std::str::from_utf8(ch.schema).map_err(|_| DefinitionError::NotUtf8 {
            type_name: root.clone(),
        })?;
        let has_text = !text.trim().is_empty();
        let mut dict = match ch.schema_encoding {
            "" | "none" | "unknown" => TypeDict::default(),
            // An empty text is a message without fields, unless the shipped types know better.
            _ if !has_text && format == WireFormat::Cdr && self.shipped.get(&root).is_some() => {
                TypeDict::default()
            }
            "ros2msg" => parse_msg(text, &root, Flavor::Ros2)?,
            "ros1msg" => parse_msg(text, &root, Flavor::Ros1)?,
            "ros2idl" => parse_idl(text, &root)?,
            other => {
                return Err(DefinitionError::UnsupportedSchemaEncoding {
                    type_name: root,
                    encoding: other.to_owned(),
                });
            }
        };
        if format == WireFormat::Cdr {
            dict.fill_from(&self.shipped);
        }
        if dict.get(&root).is_none() {
            return Err(DefinitionError::NoDefinition { type_name: root });
        }
        Ok(dict)
    }

    /// A decoder for the messages of `ch`.
    pub fn decoder_for(&self, ch: &ChannelSchema<'_>) -> Result<Decoder, DefinitionError> {
        let dict = self.dictionary_for(ch)?;
        let layout = resolve(&dict, ch.type_name)?;
        Ok(Decoder::new(layout, Self::wire_format(ch)?))
    }
}

#[cfg(test)]
mod tests {
    use super::super::value::Value;
    use super::*;

    fn registry() -> &'static Registry {
        Registry::shared().expect("shipped definitions parse")
    }

    fn channel<'a>(
        ty: &'a str,
        enc: &'a str,
        schema_enc: &'a str,
        schema: &'a str,
    ) -> ChannelSchema<'a> {
        ChannelSchema {
            type_name: ty,
            message_encoding: enc,
            schema_encoding: schema_enc,
            schema: schema.as_bytes(),
        }
    }

    #[test]
    fn every_shipped_file_is_embedded_and_resolves() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas/ros");
        let mut on_disk = Vec::new();
        for pkg in std::fs::read_dir(&dir).expect("schemas/ros") {
            let msg_dir = pkg.expect("entry").path().join("msg");
            for file in std::fs::read_dir(&msg_dir).into_iter().flatten() {
                let path = file.expect("entry").path();
                let rel = path.strip_prefix(&dir).expect("inside").with_extension("");
                on_disk.push(rel.to_string_lossy().replace('\\', "/"));
            }
        }
        on_disk.sort();
        let embedded: Vec<String> = SHIPPED.iter().map(|(n, _)| (*n).to_owned()).collect();
        assert_eq!(on_disk, embedded);
        for name in &embedded {
            resolve(registry().shipped(), name).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn execution_event_has_its_fields_and_states() {
        let def = registry()
            .shipped()
            .get("duplo_msgs/msg/ExecutionEvent")
            .expect("shipped");
        let names: Vec<&str> = def.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "stamp", "step", "brick", "state", "attempt", "result", "detail"
            ]
        );
        for state in ["PLAN", "PERCEIVE", "PREGRASP", "RETREAT", "DONE", "FAILED"] {
            assert!(def.constant(&format!("STATE_{state}")).is_some(), "{state}");
        }
    }

    #[test]
    fn channels_without_a_schema_fall_back_to_shipped_types() {
        let d = registry()
            .decoder_for(&channel("std_msgs/String", "cdr", "", ""))
            .expect("decoder");
        let v = d
            .decode(&[0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0])
            .expect("decodes");
        assert_eq!(v.path("data").and_then(Value::as_str), Some("hi"));
    }

    #[test]
    fn a_channel_schema_wins_and_missing_dependencies_are_filled() {
        let ch = channel(
            "p/msg/T",
            "cdr",
            "ros2msg",
            "std_msgs/Header header\nint8 extra\n",
        );
        let d = registry().decoder_for(&ch).expect("decoder");
        let mut bytes = vec![0, 1, 0, 0];
        bytes.extend(5i32.to_le_bytes());
        bytes.extend(6u32.to_le_bytes());
        bytes.extend(2u32.to_le_bytes());
        bytes.extend(b"f\0");
        bytes.push(0xfe);
        let v = d.decode(&bytes).expect("decodes");
        assert_eq!(v.path("header.stamp.nanosec"), Some(&Value::U32(6)));
        assert_eq!(v.path("extra"), Some(&Value::I8(-2)));
    }

    #[test]
    fn ros1_channels_never_borrow_ros2_definitions() {
        let err = registry()
            .decoder_for(&channel("std_msgs/Header", "ros1", "", ""))
            .expect_err("none");
        assert!(matches!(err, DefinitionError::NoDefinition { .. }));
        let err = registry()
            .decoder_for(&channel("p/T", "ros1", "ros1msg", "std_msgs/Header h\n"))
            .expect_err("header not in schema");
        assert!(matches!(err, DefinitionError::UnknownType { .. }));
    }

    #[test]
    fn added_definitions_serve_channels_without_a_schema() {
        let mut r = Registry::new().expect("shipped");
        let ch = channel("my_pkg/Custom", "cdr", "", "");
        assert!(matches!(
            r.decoder_for(&ch),
            Err(DefinitionError::NoDefinition { .. })
        ));
        r.add_definition("my_pkg/msg/Custom", "std_msgs/Header header\nint16 x\n")
            .expect("parses");
        let d = r.decoder_for(&ch).expect("decoder");
        // stamp 1 s 2 ns, frame_id "" (length 1: the NUL), one byte of padding, x.
        let mut bytes = vec![0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0, 0, 0];
        bytes.extend((-5i16).to_le_bytes());
        assert_eq!(
            d.decode(&bytes).expect("decodes").path("x"),
            Some(&Value::I16(-5))
        );
        let bad = r.add_definition("my_pkg/msg/Bad", "int32 a\nint32 a\n");
        assert!(matches!(bad, Err(DefinitionError::Syntax { line: 2, .. })));
    }

    #[test]
    fn unknown_encodings_and_types_are_errors() {
        let r = registry();
        assert!(matches!(
            r.decoder_for(&channel("std_msgs/String", "json", "", "")),
            Err(DefinitionError::UnsupportedMessageEncoding { .. })
        ));
        assert!(matches!(
            r.decoder_for(&channel("std_msgs/String", "cdr", "jsonschema", "{}")),
            Err(DefinitionError::UnsupportedSchemaEncoding { .. })
        ));
        assert!(matches!(
            r.decoder_for(&channel("nope/msg/X", "cdr", "", "")),
            Err(DefinitionError::NoDefinition { .. })
        ));
        let bad = ChannelSchema {
            schema: &[0xff, 0xfe],
            ..channel("p/T", "cdr", "ros2msg", "")
        };
        assert!(matches!(
            r.decoder_for(&bad),
            Err(DefinitionError::NotUtf8 { .. })
        ));
    }
}
