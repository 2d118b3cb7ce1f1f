//! Typed fast paths: the messages every stage reads, decoded straight into Rust structs.
//!
//! No value tree and no definition: the field order and types are those of the ROS 2 Humble
//! definitions (CDR) and their ROS 1 counterparts (whose only wire difference among these
//! types is `std_msgs/Header`: `uint32 seq` before a `time stamp`). Each decoder is checked
//! against the dynamic decoder on the same bytes (`tests/decode_rosbags.rs`). Times are
//! converted to `i64` nanoseconds (`stamp_nanos`), as everywhere in duplo-batch.

use super::error::{DecodeError, WireError};
use super::wire::{CdrEncode, CdrWriter, Cursor, WireFormat};

/// A message type with a typed decoder.
pub trait TypedMessage: Sized {
    /// Canonical ROS 2 type name.
    const TYPE_NAME: &'static str;

    /// Reads the message's fields from a cursor.
    #[doc(hidden)]
    fn read(r: &mut Reader<'_, '_>) -> Result<Self, DecodeError>;

    /// Decodes one message (CDR bytes include the 4-byte encapsulation header).
    fn decode(bytes: &[u8], format: WireFormat) -> Result<Self, DecodeError> {
        decode_with(bytes, format, Self::TYPE_NAME, |r| Self::read(r))
    }
}

/// Runs `read` over the whole of `bytes` (encapsulation header, then the fields, then nothing).
fn decode_with<'a, T>(
    bytes: &'a [u8],
    format: WireFormat,
    type_name: &'static str,
    read: impl FnOnce(&mut Reader<'_, 'a>) -> Result<T, DecodeError>,
) -> Result<T, DecodeError> {
    let mut cursor = match format {
        WireFormat::Cdr => Cursor::cdr(bytes, type_name)?,
        WireFormat::Ros1 => Cursor::ros1(bytes),
    };
    let msg = read(&mut Reader {
        c: &mut cursor,
        type_name,
    })?;
    cursor.finish(type_name)?;
    Ok(msg)
}

/// The `std_msgs/Header` a stamped message starts with (Image, CompressedImage, CameraInfo, …),
/// read without touching the fields after it: what pairing by stamp needs, without copying or
/// decompressing pixels.
pub fn leading_header(
    bytes: &[u8],
    format: WireFormat,
    type_name: &'static str,
) -> Result<Header, DecodeError> {
    let mut cursor = match format {
        WireFormat::Cdr => Cursor::cdr(bytes, type_name)?,
        WireFormat::Ros1 => Cursor::ros1(bytes),
    };
    Reader {
        c: &mut cursor,
        type_name,
    }
    .header()
}

/// A cursor that names the type and field of every failure.
#[doc(hidden)]
pub struct Reader<'c, 'a> {
    c: &'c mut Cursor<'a>,
    type_name: &'static str,
}

impl<'a> Reader<'_, 'a> {
    pub(super) fn ctx<T>(&self, r: Result<T, WireError>, field: &str) -> Result<T, DecodeError> {
        r.map_err(|e| e.at(self.type_name, field))
    }

    pub(super) fn f64(&mut self, field: &str) -> Result<f64, DecodeError> {
        let r = self.c.f64();
        self.ctx(r, field)
    }

    /// A sequence length, checked against the bytes left at `min_elem` bytes per element.
    pub(super) fn seq_len(&mut self, min_elem: usize, field: &str) -> Result<usize, DecodeError> {
        let r = self.c.seq_len(min_elem, None);
        self.ctx(r, field)
    }

    pub(super) fn u32(&mut self, field: &str) -> Result<u32, DecodeError> {
        let r = self.c.u32();
        self.ctx(r, field)
    }

    pub(super) fn i32(&mut self, field: &str) -> Result<i32, DecodeError> {
        let r = self.c.i32();
        self.ctx(r, field)
    }

    pub(super) fn u8(&mut self, field: &str) -> Result<u8, DecodeError> {
        let r = self.c.u8();
        self.ctx(r, field)
    }

    pub(super) fn string(&mut self, field: &str) -> Result<String, DecodeError> {
        let r = self.c.string(None, false);
        self.ctx(r, field)
    }

    pub(super) fn bytes(&mut self, field: &str) -> Result<Vec<u8>, DecodeError> {
        self.bytes_ref(field).map(<[u8]>::to_vec)
    }

    /// A `uint8[]`, borrowed from the message bytes.
    pub(super) fn bytes_ref(&mut self, field: &str) -> Result<&'a [u8], DecodeError> {
        let r = self.c.seq_len(1, None).and_then(|n| self.c.take(n));
        self.ctx(r, field)
    }

    pub(super) fn f64_seq(&mut self, field: &str) -> Result<Vec<f64>, DecodeError> {
        let n = {
            let r = self.c.seq_len(8, None);
            self.ctx(r, field)?
        };
        // `n` is bounded by the bytes left (seq_len checked n * 8 against them).
        let mut out = vec![0.0; n];
        let r = self.c.f64s_into(&mut out);
        self.ctx(r, field)?;
        Ok(out)
    }

    pub(super) fn f64_array<const N: usize>(
        &mut self,
        field: &str,
    ) -> Result<[f64; N], DecodeError> {
        let mut out = [0.0; N];
        let r = self.c.f64s_into(&mut out);
        self.ctx(r, field)?;
        Ok(out)
    }

    pub(super) fn string_seq(&mut self, field: &str) -> Result<Vec<String>, DecodeError> {
        let n = {
            let r = self.c.seq_len(4, None);
            self.ctx(r, field)?
        };
        (0..n).map(|_| self.string(field)).collect()
    }

    /// `std_msgs/Header` in this wire's flavor.
    pub(super) fn header(&mut self) -> Result<Header, DecodeError> {
        let seq = match self.c.format() {
            WireFormat::Ros1 => Some(self.u32("header.seq")?),
            WireFormat::Cdr => None,
        };
        let stamp_nanos = self.stamp("header.stamp")?;
        let frame_id = self.string("header.frame_id")?;
        Ok(Header {
            stamp_nanos,
            frame_id,
            seq,
        })
    }

    /// ROS 2 `builtin_interfaces/Time` (int32 sec, uint32 nanosec) or ROS 1 `time` (two u32).
    pub(super) fn stamp(&mut self, field: &str) -> Result<i64, DecodeError> {
        let sec = match self.c.format() {
            WireFormat::Cdr => i64::from(self.i32(field)?),
            WireFormat::Ros1 => i64::from(self.u32(field)?),
        };
        let nsec = i64::from(self.u32(field)?);
        Ok(sec * 1_000_000_000 + nsec)
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// Nanoseconds since the Unix epoch.
    pub stamp_nanos: i64,
    pub frame_id: String,
    /// ROS 1 only.
    pub seq: Option<u32>,
}

impl Header {
    /// A ROS 2 header: a stamp in ns since the Unix epoch and a frame.
    pub fn new(stamp_nanos: i64, frame_id: &str) -> Header {
        Header {
            stamp_nanos,
            frame_id: frame_id.to_string(),
            seq: None,
        }
    }
}

/// `sensor_msgs/Image`: raw pixels, rows `step` bytes apart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: bool,
    pub step: u32,
    pub data: Vec<u8>,
}

impl TypedMessage for Image {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/Image";

    fn read(r: &mut Reader<'_, '_>) -> Result<Self, DecodeError> {
        read_image_view(r).map(ImageView::into_image)
    }
}

/// The fields of `sensor_msgs/Image`, the pixels borrowed (one reader for [`Image`] and
/// [`ImageView`]).
fn read_image_view<'a>(r: &mut Reader<'_, 'a>) -> Result<ImageView<'a>, DecodeError> {
    Ok(ImageView {
        header: r.header()?,
        height: r.u32("height")?,
        width: r.u32("width")?,
        encoding: r.string("encoding")?,
        is_bigendian: r.u8("is_bigendian")? != 0,
        step: r.u32("step")?,
        data: r.bytes_ref("data")?,
    })
}

impl Image {
    /// This image as an [`ImageView`] (no copy).
    pub fn view(&self) -> ImageView<'_> {
        ImageView {
            header: self.header.clone(),
            height: self.height,
            width: self.width,
            encoding: self.encoding.clone(),
            is_bigendian: self.is_bigendian,
            step: self.step,
            data: &self.data,
        }
    }
}

/// `sensor_msgs/Image` with its pixel bytes borrowed from the serialized message: the fields
/// of [`Image`], decoded without copying `data` (a 640x480 rgb8 frame is 900 KiB). With
/// [`crate::ingest::Messages::next_ref`], the pixels are read straight out of the decompressed
/// chunk or the file's memory map.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImageView<'a> {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: bool,
    pub step: u32,
    /// Rows `step` bytes apart, borrowed.
    pub data: &'a [u8],
}

impl<'a> ImageView<'a> {
    /// Decodes one `sensor_msgs/Image` (checked exactly as [`Image::decode`]), borrowing the
    /// pixel bytes from `bytes`.
    pub fn decode(bytes: &'a [u8], format: WireFormat) -> Result<Self, DecodeError> {
        decode_with(bytes, format, Image::TYPE_NAME, read_image_view)
    }

    /// An owned [`Image`] (copies the pixels).
    pub fn to_image(&self) -> Image {
        self.clone().into_image()
    }

    /// An owned [`Image`], keeping the header and encoding (copies only the pixels).
    pub fn into_image(self) -> Image {
        Image {
            header: self.header,
            height: self.height,
            width: self.width,
            encoding: self.encoding,
            is_bigendian: self.is_bigendian,
            step: self.step,
            data: self.data.to_vec(),
        }
    }
}

/// `sensor_msgs/CompressedImage`: `format` is e.g. `jpeg`, `png`, `16UC1; compressedDepth png`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

impl TypedMessage for CompressedImage {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/CompressedImage";

    fn read(r: &mut Reader<'_, '_>) -> Result<Self, DecodeError> {
        Ok(Self {
            header: r.header()?,
            format: r.string("format")?,
            data: r.bytes("data")?,
        })
    }
}

/// `sensor_msgs/RegionOfInterest`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RegionOfInterest {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

/// `sensor_msgs/CameraInfo` (ROS 1 spells `d k r p` as `D K R P`; same wire layout).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    /// Row-major 3x3 intrinsics.
    pub k: [f64; 9],
    pub r: [f64; 9],
    /// Row-major 3x4 projection.
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterest,
}

impl TypedMessage for CameraInfo {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/CameraInfo";

    fn read(r: &mut Reader<'_, '_>) -> Result<Self, DecodeError> {
        Ok(Self {
            header: r.header()?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            distortion_model: r.string("distortion_model")?,
            d: r.f64_seq("d")?,
            k: r.f64_array("k")?,
            r: r.f64_array("r")?,
            p: r.f64_array("p")?,
            binning_x: r.u32("binning_x")?,
            binning_y: r.u32("binning_y")?,
            roi: RegionOfInterest {
                x_offset: r.u32("roi.x_offset")?,
                y_offset: r.u32("roi.y_offset")?,
                height: r.u32("roi.height")?,
                width: r.u32("roi.width")?,
                do_rectify: r.u8("roi.do_rectify")? != 0,
            },
        })
    }
}

/// `sensor_msgs/JointState`: radians (or metres), rad/s, N·m; arrays may be empty.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

impl TypedMessage for JointState {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/JointState";

    fn read(r: &mut Reader<'_, '_>) -> Result<Self, DecodeError> {
        Ok(Self {
            header: r.header()?,
            name: r.string_seq("name")?,
            position: r.f64_seq("position")?,
            velocity: r.f64_seq("velocity")?,
            effort: r.f64_seq("effort")?,
        })
    }
}

/// `geometry_msgs/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    /// Metres.
    pub translation: [f64; 3],
    /// Quaternion x, y, z, w.
    pub rotation: [f64; 4],
}

impl TransformStamped {
    /// The transform `parent_from_child` stamped `stamp_nanos` (tf2's parent `header.frame_id`,
    /// `child_frame_id`).
    pub fn from_pose(
        stamp_nanos: i64,
        parent: &str,
        child: &str,
        parent_from_child: &nalgebra::Isometry3<f64>,
    ) -> TransformStamped {
        let q = parent_from_child.rotation;
        TransformStamped {
            header: Header::new(stamp_nanos, parent),
            child_frame_id: child.to_string(),
            translation: parent_from_child.translation.vector.into(),
            rotation: [q.i, q.j, q.k, q.w],
        }
    }
}

/// `tf2_msgs/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

impl TypedMessage for TfMessage {
    const TYPE_NAME: &'static str = "tf2_msgs/msg/TFMessage";

    fn read(r: &mut Reader<'_, '_>) -> Result<Self, DecodeError> {
        // Header (>= 12 bytes) + child_frame_id (4) + 7 float64.
        const MIN_TRANSFORM: usize = 12 + 4 + 56;
        let n = {
            let res = r.c.seq_len(MIN_TRANSFORM, None);
            r.ctx(res, "transforms")?
        };
        let mut transforms = Vec::with_capacity(n);
        for i in 0..n {
            let t = read_transform(r).map_err(|e| e.prefixed(&format!("transforms[{i}].")))?;
            transforms.push(t);
        }
        Ok(Self { transforms })
    }
}

fn read_transform(r: &mut Reader<'_, '_>) -> Result<TransformStamped, DecodeError> {
    Ok(TransformStamped {
        header: r.header()?,
        child_frame_id: r.string("child_frame_id")?,
        translation: r.f64_array("transform.translation")?,
        rotation: r.f64_array("transform.rotation")?,
    })
}

// ---- writing: the same field order, as CDR ----

impl CdrEncode for Image {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn cdr_joint_state() -> Vec<u8> {
        let mut b = vec![0, 1, 0, 0];
        b.extend(7i32.to_le_bytes());
        b.extend(5u32.to_le_bytes());
        b.extend(2u32.to_le_bytes());
        b.extend(b"b\0");
        b.extend([0, 0]);
        b.extend(1u32.to_le_bytes());
        b.extend(3u32.to_le_bytes());
        b.extend(b"j1\0");
        b.push(0);
        b.extend(1u32.to_le_bytes());
        b.extend(0.5f64.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b
    }

    #[test]
    fn joint_state_decodes_from_cdr() {
        let js = JointState::decode(&cdr_joint_state(), WireFormat::Cdr).expect("decodes");
        assert_eq!(js.header.stamp_nanos, 7_000_000_005);
        assert_eq!(js.header.frame_id, "b");
        assert_eq!(js.name, ["j1"]);
        assert_eq!(js.position, [0.5]);
        assert!(js.velocity.is_empty() && js.effort.is_empty());
    }

    #[test]
    fn truncated_typed_messages_name_the_field() {
        let bytes = cdr_joint_state();
        let err =
            JointState::decode(&bytes[..bytes.len() - 2], WireFormat::Cdr).expect_err("short");
        assert_eq!(err.field(), Some("effort"));
        for end in 0..bytes.len() {
            assert!(
                JointState::decode(&bytes[..end], WireFormat::Cdr).is_err(),
                "{end}"
            );
        }
    }

    #[test]
    fn an_image_view_decodes_like_the_image_and_borrows_the_pixels() {
        let mut b = vec![0, 1, 0, 0];
        b.extend(7i32.to_le_bytes());
        b.extend(5u32.to_le_bytes());
        b.extend(2u32.to_le_bytes());
        b.extend(b"c\0");
        b.extend([0, 0]);
        b.extend(1u32.to_le_bytes()); // height
        b.extend(2u32.to_le_bytes()); // width
        b.extend(6u32.to_le_bytes());
        b.extend(b"mono8\0");
        b.push(0); // is_bigendian
        b.push(0); // padding
        b.extend(2u32.to_le_bytes()); // step
        b.extend(2u32.to_le_bytes());
        b.extend([9, 8]);
        let img = Image::decode(&b, WireFormat::Cdr).expect("image");
        let view = ImageView::decode(&b, WireFormat::Cdr).expect("view");
        assert_eq!(view.to_image(), img);
        assert_eq!(img.view(), view);
        assert_eq!(view.data, [9, 8]);
        assert!(std::ptr::eq(view.data.as_ptr(), &b[b.len() - 2]));
        for end in 0..b.len() {
            assert_eq!(
                ImageView::decode(&b[..end], WireFormat::Cdr).map(|v| v.to_image()),
                Image::decode(&b[..end], WireFormat::Cdr),
                "{end}"
            );
        }
    }

    #[test]
    fn tf_counts_that_cannot_fit_are_rejected() {
        let bytes = [0, 1, 0, 0, 0xff, 0xff, 0, 0, 1, 2, 3];
        let err = TfMessage::decode(&bytes, WireFormat::Cdr).expect_err("lying count");
        assert!(
            matches!(err, DecodeError::LengthExceedsData { length: 0xffff, .. }),
            "{err}"
        );
    }

    #[test]
    fn ros1_headers_carry_seq_and_unsigned_seconds() {
        let mut b = Vec::new();
        b.extend(9u32.to_le_bytes());
        b.extend(3_000_000_000u32.to_le_bytes());
        b.extend(1u32.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend(4u32.to_le_bytes());
        b.extend(b"png!");
        b.extend(0u32.to_le_bytes());
        let img = CompressedImage::decode(&b, WireFormat::Ros1).expect("decodes");
        assert_eq!(img.header.seq, Some(9));
        assert_eq!(img.header.stamp_nanos, 3_000_000_000 * 1_000_000_000 + 1);
        assert_eq!(img.format, "png!");
        b.push(1);
        assert!(matches!(
            CompressedImage::decode(&b, WireFormat::Ros1),
            Err(DecodeError::TrailingBytes { .. })
        ));
    }
}
