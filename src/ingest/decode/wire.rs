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

use super::error::{DecodeError, WireError};
use super::msgdef::Primitive;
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

    pub(crate) fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.take(1)?[0])
    }

    /// `n` consecutive `float64`s (the first one aligned), read in one go; `None`, without
    /// moving, when they do not all fit in what is left (element-wise reads then name the
    /// place).
    pub(crate) fn f64s(&mut self, n: usize) -> Option<Vec<f64>> {
        if n == 0 {
            return Some(Vec::new());
        }
        let pad = match self.format {
            WireFormat::Ros1 => 0,
            WireFormat::Cdr => (8 - (self.pos - self.origin) % 8) % 8,
        };
        let start = self.pos.checked_add(pad)?;
        let end = start.checked_add(n.checked_mul(8)?)?;
        let bytes = self.buf.get(start..end)?;
        self.pos = end;
        let big_endian = self.big_endian;
        Some(
            bytes
                .chunks_exact(8)
                .map(|b| {
                    let b: [u8; 8] = b.try_into().expect("chunks of 8");
                    if big_endian {
                        f64::from_be_bytes(b)
                    } else {
                        f64::from_le_bytes(b)
                    }
                })
                .collect(),
        )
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
    fn f64s_read_what_element_wise_reads_read_or_nothing() {
        // A u32, padding to 8 (counted after the encapsulation header), two float64.
        let mut bytes = vec![0, 1, 0, 0, 9, 9, 9, 9, 0, 0, 0, 0];
        bytes.extend(1.5f64.to_le_bytes());
        bytes.extend((-2.0f64).to_le_bytes());
        let mut c = Cursor::cdr(&bytes, "t").expect("header");
        c.u32().expect("u32");
        let mut d = c.clone();
        assert_eq!(c.f64s(2), Some(vec![1.5, -2.0]));
        assert_eq!((d.f64(), d.f64()), (Ok(1.5), Ok(-2.0)));
        assert_eq!(c.offset(), d.offset());
        let mut c = Cursor::cdr(&bytes[..bytes.len() - 1], "t").expect("header");
        c.u32().expect("u32");
        let at = c.offset();
        assert_eq!(c.f64s(2), None);
        assert_eq!(c.offset(), at);
        let mut be = vec![0, 0, 0, 0];
        be.extend(0.25f64.to_be_bytes());
        let mut c = Cursor::cdr(&be, "t").expect("header");
        assert_eq!(c.f64s(1), Some(vec![0.25]));
        let mut ros1 = vec![9, 9, 9, 9];
        ros1.extend(1.5f64.to_le_bytes());
        ros1.extend((-2.0f64).to_le_bytes());
        let mut c = Cursor::ros1(&ros1);
        c.u32().expect("u32");
        assert_eq!(c.f64s(2), Some(vec![1.5, -2.0]));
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
