//! Checks on an MCAP record body before it is handed to `mcap::parse_record`.
//!
//! The `mcap` crate parses strings with `binrw`, which reserves the claimed string length
//! before reading (`Vec::reserve_exact(len)` for a `u32` length): a string length that lies
//! asks for up to 4 GiB (found by `fuzz/`'s `open_recording` target). And it slices an
//! attachment body at `len - 4` without checking. So every length-prefixed string (also inside
//! string maps) and the attachment's fixed parts are checked against the bytes that remain,
//! following each record's layout in the MCAP specification.

use mcap::records::op;

/// One field of a record layout, as far as lengths go.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed-size bytes.
    Fixed(usize),
    /// `u32` length + UTF-8 bytes.
    Str,
    /// `u32` byte length + (string, string) pairs.
    StrMap,
    /// `u32` byte length + entries of this many bytes (parsed one by one, so bounded by the
    /// body; the crate reads whole entries while fewer than `byte length` bytes are read, so
    /// a length that is not a multiple of the entry size moves the next field).
    IntMap(usize),
}

use Field::{Fixed, IntMap, Str, StrMap};

/// The string-bearing prefix of each record type (what follows is checked by the crate).
fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        op::HEADER => &[Str, Str],
        op::SCHEMA => &[Fixed(2), Str, Str],
        op::CHANNEL => &[Fixed(4), Str, Str, StrMap],
        op::CHUNK => &[Fixed(28), Str],
        op::CHUNK_INDEX => &[Fixed(32), IntMap(10), Fixed(8), Str],
        op::ATTACHMENT => &[Fixed(16), Str, Str, Fixed(12)],
        op::ATTACHMENT_INDEX => &[Fixed(40), Str, Str],
        op::METADATA => &[Str, StrMap],
        op::METADATA_INDEX => &[Fixed(16), Str],
        _ => &[],
    }
}

fn u32_at(body: &[u8], at: usize) -> Option<usize> {
    let b = body.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
}

/// Skips a length-prefixed run at `at`; errors when it claims more than remains.
fn skip_len(body: &[u8], at: usize, what: &str) -> Result<usize, String> {
    let len = u32_at(body, at).ok_or_else(|| format!("{what} length cut off"))?;
    let remain = body.len() - at - 4;
    if len > remain {
        return Err(format!("{what} claims {len} bytes, {remain} remain"));
    }
    Ok(at + 4 + len)
}

/// Like the crate, reads (key, value) pairs while fewer than the map's byte length are read:
/// the next field starts where the last pair ends, which may be past the stated length.
fn skip_str_map(body: &[u8], at: usize) -> Result<usize, String> {
    let end = skip_len(body, at, "map")?;
    let mut p = at + 4;
    while p < end {
        p = skip_len(body, p, "map key")?;
        p = skip_len(body, p, "map value")?;
    }
    Ok(p)
}

fn skip_int_map(body: &[u8], at: usize, entry: usize) -> Result<usize, String> {
    let end = skip_len(body, at, "map")?;
    let byte_len = end - at - 4;
    let p = at + 4 + byte_len.div_ceil(entry) * entry;
    if p > body.len() {
        return Err("map entries run past the record".into());
    }
    Ok(p)
}

/// Whether the lengths in a record body are all within it.
pub(crate) fn check_lengths(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut at = 0usize;
    for field in layout(opcode) {
        at = match *field {
            Fixed(n) if at + n <= body.len() => at + n,
            Fixed(_) => return Err("record shorter than its fixed fields".into()),
            Str => skip_len(body, at, "string")?,
            StrMap => skip_str_map(body, at)?,
            IntMap(entry) => skip_int_map(body, at, entry)?,
        };
    }
    // For an attachment, the last Fixed(12) is its data length (8) and CRC (4): the crate
    // slices `len - 4` once it has read them.
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &[u8]) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s);
        v
    }

    #[test]
    fn a_good_header_passes_and_a_lying_string_does_not() {
        let good = [string(b"ros2"), string(b"lib")].concat();
        assert_eq!(check_lengths(op::HEADER, &good), Ok(()));
        let mut bad = good.clone();
        bad[..4].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        assert_eq!(
            check_lengths(op::HEADER, &bad),
            Err(format!(
                "string claims {} bytes, {} remain",
                0xFFFF_FFF0u32,
                good.len() - 4
            ))
        );
    }

    #[test]
    fn strings_inside_a_map_are_checked() {
        let mut map = [string(b"k"), string(b"v")].concat();
        map[5..9].copy_from_slice(&1000u32.to_le_bytes());
        let body = [
            string(b"name"),
            (map.len() as u32).to_le_bytes().to_vec(),
            map,
        ]
        .concat();
        assert_eq!(
            check_lengths(op::METADATA, &body),
            Err("map value claims 1000 bytes, 1 remain".into())
        );
    }

    #[test]
    fn an_int_map_of_odd_length_moves_the_next_string_as_the_crate_reads_it() {
        // Chunk index: 32 fixed bytes, a map claiming 5 bytes (the crate reads one 10-byte
        // entry), 8 fixed bytes, then the compression string.
        let mut body = vec![0u8; 32];
        body.extend_from_slice(&5u32.to_le_bytes());
        body.extend_from_slice(&[0u8; 10]);
        body.extend_from_slice(&[0u8; 8]);
        body.extend_from_slice(&0xFFFF_0000u32.to_le_bytes());
        assert!(
            check_lengths(op::CHUNK_INDEX, &body)
                .unwrap_err()
                .starts_with("string claims 4294901760 bytes")
        );
    }

    #[test]
    fn an_attachment_needs_room_for_its_length_and_crc() {
        let body = [vec![0u8; 16], string(b"a"), string(b"b"), vec![0u8; 11]].concat();
        assert_eq!(
            check_lengths(op::ATTACHMENT, &body),
            Err("record shorter than its fixed fields".into())
        );
    }
}
