//! The byte cursor both wire formats share: CDR (XCDR1) and ROS 1 serialization.
//!
//! | | CDR | ROS 1 |
//! |---|---|---|
//! | header | 4 bytes: `00 00` big-, `00 01` little-endian, 2 option bytes | none |
//! | byte order | as the header says | little-endian |
//! | alignment | each primitive to its size (`time` to 4), relative to the end of the header | none |
//! | string | `u32` length counting a NUL terminator, bytes, NUL | `u32` length, bytes |
//! | sequence | `u32` count, elements | `u32` count, elements |
//! | `wstring` | `u32` count of UTF-16 units, 2 bytes each | — |
//! | empty struct | one dummy `uint8` (rosidl's `structure_needs_at_least_one_member`) | nothing |
//!
//! A string bound (`string<=N`) counts bytes without the terminator, as the rmw serialisers
//! check it; a sequence bound counts elements. Every read checks the bytes left first, and a count read from the data is checked against
//! what the rest of the message can hold before anything is allocated for it.

//!
//! The writer beside the reader: [`CdrWriter`] writes XCDR1 little-endian by the same rules
//! (the 4-byte header `00 01 00 00`, alignment from its end, strings with their NUL), and
//! [`CdrEncode`] is implemented next to each typed decoder (`typed`, `duplo`), so a message
//! type's field order is written down once per direction, in one file. Every encoder is
//! round-tripped through the decoders (`round_trip` tests) and, for whole recordings, through
//! rosbags and mcap-ros2-support (`tests/synth_record_interop.rs`).
//!
//! Why the writer is hand-written (nothing below was built here; from the crates' docs): no
//! maintained Rust crate writes ROS 2 CDR for *dynamic* schemas without a DDS stack. `re_cdr`
//! 0.1 decodes only and ignores the encapsulation header; its later releases add a writer but
//! need rustc >= 1.96. `cdr` 0.2 and `cdr-encoding` 0.10 (RustDDS) are serde-based writers for
//! *static* types: they would need a mirror struct per type plus a check of ROS 2's string and
//! bool conventions. `ros2_message` is little-endian-only and untested; `ros2-interfaces-*`,
//! `r2r` and `rclrs` pull a DDS stack or a ROS 2 install.

use super::duplo::Pose;
use super::error::{DecodeError, WireError};
use super::msgdef::Primitive;
use super::typed::{Header, TypedMessage};
use super::value::Value;

/// Which serialization a cursor reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireFormat {
    Cdr,
    Ros1,
}

/// A position in one message's bytes.
#[derive(Debug, Clone)]
pub(crate) struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
    /// Where alignment counts from (4 for CDR: after the encapsulation header).
    origin: usize,
    big_endian: bool,
    format: WireFormat,
}

macro_rules! read_num {
    ($($name:ident: $t:ty),* $(,)?) => {$(
        pub(crate) fn $name(&mut self) -> Result<$t, WireError> {
            let b = self.fixed::<{ std::mem::size_of::<$t>() }>()?;
            Ok(if self.big_endian { <$t>::from_be_bytes(b) } else { <$t>::from_le_bytes(b) })
        }
    )*};
}

impl<'a> Cursor<'a> {
    /// A cursor after the CDR encapsulation header of `bytes`.
    pub(crate) fn cdr(bytes: &'a [u8], type_name: &str) -> Result<Self, DecodeError> {
        let Some(header) = bytes.get(..4) else {
            return Err(DecodeError::MissingEncapsulation {
                type_name: type_name.to_owned(),
                len: bytes.len(),
            });
        };
        let kind = u16::from_be_bytes([header[0], header[1]]);
        let big_endian = match kind {
            0x0000 => true,
            0x0001 => false,
            _ => {
                return Err(DecodeError::UnsupportedEncapsulation {
                    type_name: type_name.to_owned(),
                    kind,
                });
            }
        };
        Ok(Self {
            buf: bytes,
            pos: 4,
            origin: 4,
            big_endian,
            format: WireFormat::Cdr,
        })
    }

    /// A cursor at the start of a ROS 1 message.
    pub(crate) fn ros1(bytes: &'a [u8]) -> Self {
        Self {
            buf: bytes,
            pos: 0,
            origin: 0,
            big_endian: false,
            format: WireFormat::Ros1,
        }
    }

    pub(crate) fn format(&self) -> WireFormat {
        self.format
    }

    pub(crate) fn offset(&self) -> usize {
        self.pos
    }

    pub(crate) fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// ROS 1 messages have no padding: bytes after the last field mean the definition does
    /// not describe the data. CDR may pad, so nothing is checked there.
    pub(crate) fn finish(&self, type_name: &str) -> Result<(), DecodeError> {
        if self.format == WireFormat::Ros1 && self.remaining() > 0 {
            return Err(DecodeError::TrailingBytes {
                type_name: type_name.to_owned(),
                offset: self.pos,
                trailing: self.remaining(),
            });
        }
        Ok(())
    }

    fn truncated(&self, needed: usize) -> WireError {
        WireError::Truncated {
            offset: self.pos,
            needed,
            len: self.buf.len(),
        }
    }

    /// Skips CDR padding up to a multiple of `n` (a no-op for ROS 1).
    pub(crate) fn align(&mut self, n: usize) -> Result<(), WireError> {
        if self.format == WireFormat::Ros1 || n <= 1 {
            return Ok(());
        }
        let pad = (n - (self.pos - self.origin) % n) % n;
        if pad > self.remaining() {
            return Err(self.truncated(pad));
        }
        self.pos += pad;
        Ok(())
    }

    /// The next `n` bytes, unaligned.
    pub(crate) fn take(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        if n > self.remaining() {
            return Err(self.truncated(n));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn fixed<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        self.align(N)?;
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    read_num!(u16: u16, i16: i16, u32: u32, i32: i32, u64: u64, i64: i64, f32: f32, f64: f64);

    /// Fills `out` with consecutive `float64`s: one alignment, one bounds check.
    pub(crate) fn f64s_into(&mut self, out: &mut [f64]) -> Result<(), WireError> {
        if out.is_empty() {
            return Ok(());
        }
        self.align(8)?;
        let len = out.len().saturating_mul(8);
        let big = self.big_endian;
        for (v, b) in out.iter_mut().zip(self.take(len)?.chunks_exact(8)) {
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            *v = if big {
                f64::from_be_bytes(a)
            } else {
                f64::from_le_bytes(a)
            };
        }
        Ok(())
    }

    pub(crate) fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.take(1)?[0])
    }

    /// One primitive value.
    pub(crate) fn prim(&mut self, p: Primitive) -> Result<Value, WireError> {
        Ok(match p {
            Primitive::Bool => Value::Bool(self.u8()? != 0),
            Primitive::Int8 => Value::I8(self.u8()? as i8),
            Primitive::UInt8 => Value::U8(self.u8()?),
            Primitive::Int16 => Value::I16(self.i16()?),
            Primitive::UInt16 => Value::U16(self.u16()?),
            Primitive::Int32 => Value::I32(self.i32()?),
            Primitive::UInt32 => Value::U32(self.u32()?),
            Primitive::Int64 => Value::I64(self.i64()?),
            Primitive::UInt64 => Value::U64(self.u64()?),
            Primitive::Float32 => Value::F32(self.f32()?),
            Primitive::Float64 => Value::F64(self.f64()?),
            Primitive::Time => Value::Time {
                sec: self.u32()?,
                nsec: self.u32()?,
            },
            Primitive::Duration => Value::Duration {
                sec: self.i32()?,
                nsec: self.i32()?,
            },
        })
    }

    /// Checks that `count` elements of at least `min_size` bytes fit in what is left.
    pub(crate) fn check_count(
        &self,
        count: u64,
        min_size: usize,
        at: usize,
    ) -> Result<usize, WireError> {
        let need = count.saturating_mul(min_size.max(1) as u64);
        match usize::try_from(count) {
            Ok(n) if need <= self.remaining() as u64 => Ok(n),
            _ => Err(WireError::LengthExceedsData {
                offset: at,
                length: count,
                remaining: self.remaining(),
            }),
        }
    }

    /// A sequence length prefix, checked against `bound` and the bytes left.
    pub(crate) fn seq_len(
        &mut self,
        min_size: usize,
        bound: Option<usize>,
    ) -> Result<usize, WireError> {
        self.align(4)?;
        let at = self.pos;
        let count = self.u32()?;
        if let Some(bound) = bound
            && count as usize > bound
        {
            return Err(WireError::BoundExceeded {
                offset: at,
                length: count.into(),
                bound,
            });
        }
        self.check_count(count.into(), min_size, at)
    }

    /// A string (`wide`: a CDR `wstring`), checked against its bound.
    pub(crate) fn string(&mut self, bound: Option<usize>, wide: bool) -> Result<String, WireError> {
        self.align(4)?;
        let at = self.pos;
        let len = self.u32()?;
        let unit = if wide { 2 } else { 1 };
        let n = self.check_count(len.into(), unit, at)?;
        let terminated = self.format == WireFormat::Cdr && n > 0;
        let chars = if terminated { n - 1 } else { n };
        if let Some(bound) = bound
            && chars > bound
        {
            return Err(WireError::BoundExceeded {
                offset: at,
                length: chars as u64,
                bound,
            });
        }
        if wide {
            return self.wide_string(n);
        }
        let bytes = self.take(n)?;
        let text = bytes.strip_suffix(&[0]).unwrap_or(bytes);
        Ok(match std::str::from_utf8(text) {
            Ok(s) => s.to_owned(),
            Err(_) => String::from_utf8_lossy(text).into_owned(),
        })
    }

    fn wide_string(&mut self, units: usize) -> Result<String, WireError> {
        let mut out = Vec::with_capacity(units);
        for _ in 0..units {
            out.push(self.u16()?);
        }
        if out.last() == Some(&0) {
            out.pop();
        }
        Ok(String::from_utf16_lossy(&out))
    }

    /// What an empty struct occupies: CDR's dummy byte (tolerated when missing at the very
    /// end of a message), nothing in ROS 1.
    pub(crate) fn empty_struct(&mut self) {
        if self.format == WireFormat::Cdr && self.remaining() > 0 {
            self.pos += 1;
        }
    }
}

// ---- the writer ----

/// Why a value cannot be written as CDR (lengths are `u32` on the wire).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    #[error("{type_name}: field `{field}` has {len} elements, more than CDR's u32 length holds")]
    TooLong {
        type_name: &'static str,
        field: &'static str,
        len: usize,
    },
}

/// A growing little-endian CDR message, header included.
///
/// Writes never fail; a string or sequence too long for its `u32` length is remembered and
/// reported once by [`CdrWriter::finish`], so encoders stay straight-line code.
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
    type_name: &'static str,
    error: Option<CdrError>,
}

/// Bytes of the encapsulation header; alignment counts from its end.
pub(crate) const HEADER_LEN: usize = 4;
/// CDR little-endian (`CDR_LE`), no options.
pub(crate) const ENCAPSULATION_LE: [u8; HEADER_LEN] = [0x00, 0x01, 0x00, 0x00];

impl CdrWriter {
    /// An empty message of `type_name` with room for `capacity` body bytes.
    pub fn with_capacity(type_name: &'static str, capacity: usize) -> Self {
        let mut buf = Vec::with_capacity(capacity + HEADER_LEN);
        buf.extend_from_slice(&ENCAPSULATION_LE);
        Self {
            buf,
            type_name,
            error: None,
        }
    }

    /// The finished message, or the first length that did not fit.
    pub fn finish(self) -> Result<Vec<u8>, CdrError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.buf),
        }
    }

    fn align(&mut self, n: usize) {
        let pad = (n - (self.buf.len() - HEADER_LEN) % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Fixed-size `float64[N]`: no length on the wire.
    pub fn f64_array(&mut self, v: &[f64]) {
        if v.is_empty() {
            return;
        }
        self.align(8);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// A sequence or string length; `field` names it if it does not fit in `u32`.
    pub fn len(&mut self, len: usize, field: &'static str) {
        let n = match u32::try_from(len) {
            Ok(n) => n,
            Err(_) => {
                self.fail(field, len);
                u32::MAX
            }
        };
        self.u32(n);
    }

    fn fail(&mut self, field: &'static str, len: usize) {
        if self.error.is_none() {
            self.error = Some(CdrError::TooLong {
                type_name: self.type_name,
                field,
                len,
            });
        }
    }

    /// `string`: length counting the NUL, bytes, NUL.
    pub fn string(&mut self, s: &str, field: &'static str) {
        self.len(s.len() + 1, field);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// `uint8[]`: count, bytes.
    pub fn bytes(&mut self, b: &[u8], field: &'static str) {
        self.len(b.len(), field);
        self.buf.extend_from_slice(b);
    }

    /// `float64[]`: count, values.
    pub fn f64_seq(&mut self, v: &[f64], field: &'static str) {
        self.len(v.len(), field);
        self.f64_array(v);
    }

    /// `string[]`: count, strings.
    pub fn string_seq(&mut self, v: &[String], field: &'static str) {
        self.len(v.len(), field);
        for s in v {
            self.string(s, field);
        }
    }

    /// `builtin_interfaces/Time` from nanoseconds (`sec` floors, `nanosec` in 0..1e9).
    pub fn stamp(&mut self, nanos: i64) {
        let sec = nanos.div_euclid(1_000_000_000);
        // In range by construction: rem_euclid is in 0..1e9.
        let nanosec = nanos.rem_euclid(1_000_000_000) as u32;
        // Times past 2038 (or before 1901) do not fit ROS 2's int32 seconds: saturate.
        let sec = i32::try_from(sec).unwrap_or(if sec < 0 { i32::MIN } else { i32::MAX });
        self.i32(sec);
        self.u32(nanosec);
    }

    /// ROS 2 `std_msgs/Header` (`seq`, a ROS 1 field, is not written).
    pub fn header(&mut self, h: &Header) {
        self.stamp(h.stamp_nanos);
        self.string(&h.frame_id, "header.frame_id");
    }

    /// `geometry_msgs/Pose`.
    pub fn pose(&mut self, p: &Pose) {
        self.f64_array(&p.position);
        self.f64_array(&p.orientation);
    }
}

/// A message type this writer can encode as ROS 2 CDR.
/// Its type name is the decoder's ([`TypedMessage::TYPE_NAME`]): one name per type.
pub trait CdrEncode: TypedMessage {
    /// Writes the fields in definition order.
    fn encode_fields(&self, w: &mut CdrWriter);

    /// Body bytes to reserve up front (a hint; images use their pixel count).
    fn size_hint(&self) -> usize {
        256
    }

    /// The whole message, encapsulation header included.
    fn to_cdr(&self) -> Result<Vec<u8>, CdrError> {
        let mut w = CdrWriter::with_capacity(Self::TYPE_NAME, self.size_hint());
        self.encode_fields(&mut w);
        w.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_header_selects_byte_order_and_alignment_starts_after_it() {
        let le = [
            0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f,
        ];
        let mut c = Cursor::cdr(&le, "t").expect("header");
        assert_eq!(c.u8(), Ok(7));
        assert_eq!(c.f64(), Ok(1.0));
        let be = [0, 0, 0, 0, 0, 0, 1, 2];
        let mut c = Cursor::cdr(&be, "t").expect("header");
        assert_eq!(c.u32(), Ok(0x0102));
    }

    #[test]
    fn unsupported_or_missing_headers_are_errors() {
        assert!(matches!(
            Cursor::cdr(&[0, 7, 0, 0], "t"),
            Err(DecodeError::UnsupportedEncapsulation { kind: 7, .. })
        ));
        assert!(matches!(
            Cursor::cdr(&[0, 1], "t"),
            Err(DecodeError::MissingEncapsulation { len: 2, .. })
        ));
    }

    #[test]
    fn ros1_reads_unaligned_little_endian() {
        let bytes = [9, 1, 0, 0, 0, 2, 0, 0, 0];
        let mut c = Cursor::ros1(&bytes);
        assert_eq!(c.u8(), Ok(9));
        assert_eq!(c.prim(Primitive::Time), Ok(Value::Time { sec: 1, nsec: 2 }));
        assert!(c.finish("t").is_ok());
    }

    #[test]
    fn lying_lengths_are_rejected_before_allocation() {
        let bytes = [0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff, 1, 2];
        let mut c = Cursor::cdr(&bytes, "t").expect("header");
        assert_eq!(
            c.seq_len(8, None),
            Err(WireError::LengthExceedsData {
                offset: 4,
                length: 0xffff_ffff,
                remaining: 2
            })
        );
        let mut c = Cursor::cdr(&bytes, "t").expect("header");
        assert!(matches!(
            c.string(None, false),
            Err(WireError::LengthExceedsData { .. })
        ));
    }

    #[test]
    fn strings_drop_the_cdr_terminator_and_respect_bounds() {
        let bytes = [0, 1, 0, 0, 4, 0, 0, 0, b'a', b'b', b'c', 0];
        let mut c = Cursor::cdr(&bytes, "t").expect("header");
        assert_eq!(c.string(None, false).as_deref(), Ok("abc"));
        let mut c = Cursor::cdr(&bytes, "t").expect("header");
        assert!(matches!(
            c.string(Some(2), false),
            Err(WireError::BoundExceeded {
                length: 3,
                bound: 2,
                ..
            })
        ));
        let ros1 = [3, 0, 0, 0, b'a', b'b', b'c'];
        assert_eq!(
            Cursor::ros1(&ros1).string(Some(3), false).as_deref(),
            Ok("abc")
        );
    }

    #[test]
    fn truncation_reports_offset_and_need() {
        let mut c = Cursor::ros1(&[1, 2]);
        assert_eq!(
            c.u32(),
            Err(WireError::Truncated {
                offset: 0,
                needed: 4,
                len: 2
            })
        );
    }
}
