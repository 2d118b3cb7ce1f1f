//! Errors of decoding message bytes.

/// Why a message's bytes could not be decoded. `type_name` is the type whose field failed,
/// `field` the path from the message root (`transforms[2].header.frame_id`), `offset` the byte
/// offset in the message as handed to the decoder (for CDR, counting the 4-byte header).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error(
        "{type_name}: field `{field}` needs {needed} bytes at offset {offset}, but the message ends at {len}"
    )]
    Truncated {
        type_name: String,
        field: String,
        offset: usize,
        needed: usize,
        len: usize,
    },
    #[error(
        "{type_name}: field `{field}` claims length {length} at offset {offset}, more than the {remaining} bytes left"
    )]
    LengthExceedsData {
        type_name: String,
        field: String,
        offset: usize,
        length: u64,
        remaining: usize,
    },
    #[error(
        "{type_name}: field `{field}` has {length} elements at offset {offset}, over its bound of {bound}"
    )]
    BoundExceeded {
        type_name: String,
        field: String,
        offset: usize,
        length: u64,
        bound: usize,
    },
    #[error(
        "{type_name}: a {len}-byte message is shorter than the 4-byte CDR encapsulation header"
    )]
    MissingEncapsulation { type_name: String, len: usize },
    #[error(
        "{type_name}: CDR encapsulation kind {kind:#06x} is not supported (plain CDR, XCDR1, only)"
    )]
    UnsupportedEncapsulation { type_name: String, kind: u16 },
    #[error("{type_name}: {trailing} bytes left over after the message ended at offset {offset}")]
    TrailingBytes {
        type_name: String,
        offset: usize,
        trailing: usize,
    },
}

impl DecodeError {
    /// The offending field's path, where the error has one.
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::Truncated { field, .. }
            | Self::LengthExceedsData { field, .. }
            | Self::BoundExceeded { field, .. } => Some(field),
            _ => None,
        }
    }

    /// Puts `prefix` (`header.`, `points[3].`) in front of the field path.
    pub(crate) fn prefixed(mut self, prefix: &str) -> Self {
        if let Self::Truncated { field, .. }
        | Self::LengthExceedsData { field, .. }
        | Self::BoundExceeded { field, .. } = &mut self
        {
            field.insert_str(0, prefix);
        }
        self
    }
}

/// A wire-level failure before the type and field are known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WireError {
    Truncated {
        offset: usize,
        needed: usize,
        len: usize,
    },
    LengthExceedsData {
        offset: usize,
        length: u64,
        remaining: usize,
    },
    BoundExceeded {
        offset: usize,
        length: u64,
        bound: usize,
    },
}

impl WireError {
    /// Names the type and field it happened in.
    pub(crate) fn at(self, type_name: &str, field: &str) -> DecodeError {
        let (type_name, field) = (type_name.to_owned(), field.to_owned());
        match self {
            Self::Truncated {
                offset,
                needed,
                len,
            } => DecodeError::Truncated {
                type_name,
                field,
                offset,
                needed,
                len,
            },
            Self::LengthExceedsData {
                offset,
                length,
                remaining,
            } => DecodeError::LengthExceedsData {
                type_name,
                field,
                offset,
                length,
                remaining,
            },
            Self::BoundExceeded {
                offset,
                length,
                bound,
            } => DecodeError::BoundExceeded {
                type_name,
                field,
                offset,
                length,
                bound,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_error_reads_as_one_line_with_its_values() {
        let t = || "sensor_msgs/msg/Image".to_owned();
        let cases = [
            (
                WireError::Truncated {
                    offset: 40,
                    needed: 4,
                    len: 42,
                }
                .at(&t(), "step"),
                "sensor_msgs/msg/Image: field `step` needs 4 bytes at offset 40, but the message ends at 42",
            ),
            (
                WireError::LengthExceedsData {
                    offset: 44,
                    length: 921_600,
                    remaining: 30,
                }
                .at(&t(), "data"),
                "sensor_msgs/msg/Image: field `data` claims length 921600 at offset 44, more than the 30 bytes left",
            ),
            (
                WireError::BoundExceeded {
                    offset: 8,
                    length: 5,
                    bound: 4,
                }
                .at(&t(), "encoding"),
                "sensor_msgs/msg/Image: field `encoding` has 5 elements at offset 8, over its bound of 4",
            ),
            (
                DecodeError::MissingEncapsulation {
                    type_name: t(),
                    len: 2,
                },
                "sensor_msgs/msg/Image: a 2-byte message is shorter than the 4-byte CDR encapsulation header",
            ),
            (
                DecodeError::UnsupportedEncapsulation {
                    type_name: t(),
                    kind: 7,
                },
                "sensor_msgs/msg/Image: CDR encapsulation kind 0x0007 is not supported (plain CDR, XCDR1, only)",
            ),
            (
                DecodeError::TrailingBytes {
                    type_name: t(),
                    offset: 10,
                    trailing: 2,
                },
                "sensor_msgs/msg/Image: 2 bytes left over after the message ended at offset 10",
            ),
        ];
        for (err, text) in cases {
            assert_eq!(err.to_string(), text);
        }
        let nested = WireError::Truncated {
            offset: 1,
            needed: 4,
            len: 2,
        }
        .at("std_msgs/msg/Header", "frame_id");
        assert_eq!(nested.prefixed("header.").field(), Some("header.frame_id"));
    }
}
