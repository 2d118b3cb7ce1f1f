//! Shared by the CDR and ROS 1 targets: decode arbitrary bytes as each of a set of types,
//! with the dynamic decoder and, for the pipeline's types, the typed decoder and the pixel
//! conversion.

use duplo_batch::msg::{
    CameraInfo, ChannelSchema, CompressedImage, Image, JointState, Registry, TfMessage,
    TypedMessage, WireFormat, compressed_pixels, raw_pixels,
};

/// Definitions with every wire feature: bounds, fixed arrays, nested sequences, strings.
const EXTRA_ROS2: &str = "int8 a\nuint64 b\nfloat32[3] c\nstring<=4 d\nint16[<=3] e\n\
    string<=2[<=2] f\ngeometry_msgs/Point[] g\nstd_msgs/Empty h\nbool[2] i\nwstring w\nbyte[] j\n";
const EXTRA_ROS1: &str = "Header header\ntime t\nduration d\nbyte b\nchar c\nuint8[] raw\nstring[] s\n\
    float64[4] f\nPoint[] p\n====\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\
    ====\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";

pub fn decode_all(data: &[u8], format: WireFormat) {
    let Some((&selector, bytes)) = data.split_first() else {
        return;
    };
    let Ok(registry) = Registry::shared() else {
        return;
    };
    let (encoding, schema_encoding, extra) = match format {
        WireFormat::Cdr => ("cdr", "ros2msg", EXTRA_ROS2),
        WireFormat::Ros1 => ("ros1", "ros1msg", EXTRA_ROS1),
    };
    let types = [
        ("fuzz/msg/Extra", extra),
        ("sensor_msgs/msg/Image", ""),
        ("sensor_msgs/msg/CompressedImage", ""),
        ("sensor_msgs/msg/CameraInfo", ""),
        ("sensor_msgs/msg/JointState", ""),
        ("tf2_msgs/msg/TFMessage", ""),
        ("duplo_msgs/msg/ExecutionEvent", ""),
    ];
    let (type_name, schema) = types[usize::from(selector) % types.len()];
    let ch = ChannelSchema {
        type_name,
        message_encoding: encoding,
        schema_encoding: if schema.is_empty() {
            ""
        } else {
            schema_encoding
        },
        schema: schema.as_bytes(),
    };
    if let Ok(decoder) = registry.decoder_for(&ch) {
        let _ = decoder.decode(bytes);
    }
    match selector % 7 {
        1 => {
            if let Ok(img) = Image::decode(bytes, format) {
                let _ = raw_pixels(&img);
            }
        }
        2 => {
            if let Ok(img) = CompressedImage::decode(bytes, format) {
                let _ = compressed_pixels(&img);
            }
        }
        3 => drop(CameraInfo::decode(bytes, format)),
        4 => drop(JointState::decode(bytes, format)),
        5 => drop(TfMessage::decode(bytes, format)),
        _ => {}
    }
}
