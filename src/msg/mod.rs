//! ROS messages, both ways: definitions → type dictionary → decoders → values, typed messages
//! with their CDR encoders, pixels, and the schema texts a recording carries.
//!
//! The one neutral vocabulary of messages: ingest decodes with it what the container readers
//! hand out, output lays its tables out from it, synth writes with it. It owns everything
//! between a message's bytes and typed or dynamic data, and does no file I/O (the standard
//! definitions of `schemas/ros/` are embedded with `include_str!`).
//!
//! | module | owns |
//! |---|---|
//! | [`msgdef`] | `ros2msg`, `ros1msg` and `ros2idl` text → [`TypeDict`], errors with line and column |
//! | [`layout`] | a dictionary resolved into the [`StructLayout`] tree the decoders walk |
//! | [`wire`] | the CDR / ROS 1 byte cursor (encapsulation, byte order, alignment, lengths), and beside it [`CdrWriter`] and [`CdrEncode`] |
//! | `dynamic` | [`Decoder`]: bytes → [`Value`] tree, driven by the definition alone |
//! | [`value`] | the [`Value`] tree |
//! | [`registry`] | a channel's schema or the shipped definitions → [`Decoder`] |
//! | [`image`] | raw and compressed (JPEG, PNG, compressedDepth) images → [`Pixels`] |
//! | [`typed`] | Image, CompressedImage, CameraInfo, JointState, TFMessage: each one's decoder and encoder |
//! | [`duplo`] | `duplo_msgs` ExecutionEvent, BrickState(Array), FaultLabel: decoder and encoder |
//! | [`shipped`] | the one table of shipped `.msg` definitions |
//! | [`schema`] | [`ros2msg_schema`]: a type's `.msg` text + `MSG:` dependency blocks, as recordings carry it |
//! | [`error`] | [`DecodeError`] |
//!
//! ```
//! use duplo_batch::msg::{ChannelSchema, Registry};
//! let registry = Registry::shared()?;
//! let channel = ChannelSchema {
//!     type_name: "std_msgs/msg/String",
//!     message_encoding: "cdr",
//!     schema_encoding: "ros2msg",
//!     schema: b"string data\n",
//! };
//! let decoder = registry.decoder_for(&channel)?;
//! let value = decoder.decode(&[0, 1, 0, 0, 3, 0, 0, 0, b'h', b'i', 0])?;
//! assert_eq!(value.path("data").and_then(|v| v.as_str()), Some("hi"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Why not `re_ros_msg` + `re_cdr` (DEPENDENCIES.md): `re_ros_msg` parses `ros2msg` text;
//! `re_cdr` decodes CDR but does not strip the 4-byte encapsulation header (so the byte order
//! it announces is not honoured for us). We need `ros1msg` (`time`, `duration`, `Header`, ROS 1
//! string constants), `ros2idl`, ROS 1 serialization, sequence and string bounds, and one
//! decoder that checks every length against the bytes left and names the field path and
//! offset of a failure — so the parser and decoders are written here (not built against
//! those crates; the comparison is from their documentation and DEPENDENCIES.md).

pub mod duplo;
pub mod dynamic;
pub mod error;
pub mod image;
pub mod layout;
pub mod msgdef;
pub mod registry;
#[cfg(test)]
mod round_trip;
pub mod schema;
pub mod shipped;
pub mod typed;
pub mod value;
pub mod wire;

pub use duplo::{BrickState, BrickStateArray, ExecutionEvent, FaultLabel, Pose};
pub use dynamic::Decoder;
pub use error::DecodeError;
pub use image::{ImageError, Pixels, compressed_pixels, raw_pixels, raw_pixels_view};
pub use layout::{Elem, FieldLayout, StructLayout};
pub use msgdef::{DefinitionError, TypeDict};
pub use registry::{ChannelSchema, Registry};
pub use schema::ros2msg_schema;
pub use typed::{
    CameraInfo, CompressedImage, Header, Image, ImageView, JointState, TfMessage, TransformStamped,
    TypedMessage,
};
pub use value::{Struct, Value};
pub use wire::{CdrEncode, CdrError, CdrWriter, WireFormat};
