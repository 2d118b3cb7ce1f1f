//! Chunk decompression shared by the MCAP and ROS 1 readers, bounded by what the data yields.
//!
//! The uncompressed size in a chunk header is untrusted: the output buffer grows only with
//! bytes the decompressor really produces (at most the claimed size plus one, to detect a
//! lie), never pre-allocated to the claimed size.
//!
//! A chunk cut off by the end of the file ([`decompress_prefix`]) is stream-decompressed as far
//! as its bytes go: every block the decompressor completes before the input runs out is kept
//! (zstd and lz4 in blocks of at most 128 KiB and 4 MiB, bz2 in blocks of 100–900 kB), again at
//! most the claimed size.

use std::io::Read;

/// Why a chunk could not be decompressed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum DecompressError {
    Unknown(String),
    Failed(String),
}

/// First allocation: the claimed size, but never more than a small multiple of the input.
fn initial_capacity(input_len: usize, claimed: u64) -> usize {
    let bound = input_len.saturating_mul(4).max(4096);
    usize::try_from(claimed).unwrap_or(usize::MAX).min(bound)
}

fn read_bounded(
    mut reader: impl Read,
    input_len: usize,
    claimed: u64,
) -> Result<Vec<u8>, DecompressError> {
    let mut out = Vec::with_capacity(initial_capacity(input_len, claimed));
    let limit = claimed.saturating_add(1);
    (&mut reader)
        .take(limit)
        .read_to_end(&mut out)
        .map_err(|e| DecompressError::Failed(e.to_string()))?;
    if out.len() as u64 != claimed {
        let more = if out.len() as u64 > claimed {
            "more than"
        } else {
            "only"
        };
        return Err(DecompressError::Failed(format!(
            "decompressed to {more} {} bytes, header claims {claimed}",
            if out.len() as u64 > claimed {
                claimed
            } else {
                out.len() as u64
            }
        )));
    }
    Ok(out)
}

/// zstd in one call, straight into a buffer of exactly the claimed size, when that size is what
/// the streaming path would allocate up front anyway ([`initial_capacity`]): no copy out of the
/// stream's window, no zeroing of the buffer. `None` when the claimed size is larger than that
/// or the frames do not decode to exactly `claimed` bytes; the bounded streaming path then runs
/// and words the error.
fn zstd_one_shot(data: &[u8], claimed: u64) -> Option<Vec<u8>> {
    let capacity = initial_capacity(data.len(), claimed);
    if capacity as u64 != claimed {
        return None;
    }
    let mut out = Vec::with_capacity(capacity);
    let mut decompressor = zstd::bulk::Decompressor::new().ok()?;
    match decompressor.decompress_to_buffer(data, &mut out) {
        Ok(n) if n as u64 == claimed => Some(out),
        _ => None,
    }
}

/// Decompresses `data` written with `compression` (`zstd`, `lz4` frame, `bz2`) to exactly
/// `claimed` bytes.
pub(crate) fn decompress(
    compression: &str,
    data: &[u8],
    claimed: u64,
) -> Result<Vec<u8>, DecompressError> {
    match compression {
        "zstd" => {
            if let Some(out) = zstd_one_shot(data, claimed) {
                return Ok(out);
            }
            let decoder = zstd::stream::read::Decoder::with_buffer(data)
                .map_err(|e| DecompressError::Failed(e.to_string()))?;
            read_bounded(decoder, data.len(), claimed)
        }
        "lz4" => read_bounded(
            lz4_flex::frame::FrameDecoder::new(data),
            data.len(),
            claimed,
        ),
        "bz2" => read_bounded(bzip2::read::BzDecoder::new(data), data.len(), claimed),
        other => Err(DecompressError::Unknown(other.to_string())),
    }
}

/// What a cut chunk's compressed prefix `data` yields: every byte the `compression`
/// decompressor produces before its input runs out (or it meets damage), at most `claimed`.
/// Uncompressed data (`""`, `none`) is its own prefix, capped at `claimed`.
pub(crate) fn decompress_prefix(
    compression: &str,
    data: &[u8],
    claimed: u64,
) -> Result<Vec<u8>, DecompressError> {
    match compression {
        "" | "none" => {
            let n = usize::try_from(claimed)
                .unwrap_or(usize::MAX)
                .min(data.len());
            Ok(data[..n].to_vec())
        }
        "zstd" => match zstd::stream::read::Decoder::with_buffer(data) {
            Ok(decoder) => Ok(read_until_stuck(decoder, data.len(), claimed)),
            Err(e) => Err(DecompressError::Failed(e.to_string())),
        },
        "lz4" => Ok(read_until_stuck(
            lz4_flex::frame::FrameDecoder::new(data),
            data.len(),
            claimed,
        )),
        "bz2" => Ok(read_until_stuck(
            bzip2::read::BzDecoder::new(data),
            data.len(),
            claimed,
        )),
        other => Err(DecompressError::Unknown(other.to_string())),
    }
}

/// Everything `reader` yields, at most `claimed` bytes, until it ends or fails: the error of a
/// cut stream is where its prefix ends, not a failure. The buffer grows with what is produced.
fn read_until_stuck(reader: impl Read, input_len: usize, claimed: u64) -> Vec<u8> {
    let mut out = Vec::with_capacity(initial_capacity(input_len, claimed));
    // `read_to_end` keeps the bytes read before an error.
    let _stopped = reader.take(claimed).read_to_end(&mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn zstd_of(bytes: &[u8]) -> Vec<u8> {
        zstd::bulk::compress(bytes, 3).unwrap()
    }

    #[test]
    fn zstd_lz4_bz2_round_trip() {
        let plain: Vec<u8> = (0..10_000u32).map(|i| (i % 251) as u8).collect();
        assert_eq!(
            decompress("zstd", &zstd_of(&plain), plain.len() as u64).unwrap(),
            plain
        );
        let mut lz = lz4_flex::frame::FrameEncoder::new(Vec::new());
        lz.write_all(&plain).unwrap();
        let lz = lz.finish().unwrap();
        assert_eq!(decompress("lz4", &lz, plain.len() as u64).unwrap(), plain);
        let mut bz = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
        bz.write_all(&plain).unwrap();
        let bz = bz.finish().unwrap();
        assert_eq!(decompress("bz2", &bz, plain.len() as u64).unwrap(), plain);
    }

    #[test]
    fn zstd_one_shot_handles_concatenated_frames_and_refuses_wrong_sizes() {
        // Noise barely compresses, so the claimed size is within what the one-shot path takes.
        let mut x = 1u32;
        let mut noise = |n: usize| -> Vec<u8> {
            (0..n)
                .map(|_| {
                    x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    (x >> 24) as u8
                })
                .collect()
        };
        let (a, b) = (noise(5000), noise(3000));
        let mut both = zstd_of(&a);
        both.extend(zstd_of(&b));
        let whole = [a, b].concat();
        let n = whole.len() as u64;
        assert_eq!(zstd_one_shot(&both, n).as_deref(), Some(&whole[..]));
        assert_eq!(decompress("zstd", &both, n).unwrap(), whole);
        assert_eq!(zstd_one_shot(&both, n - 1), None);
        assert_eq!(zstd_one_shot(&both, n + 1), None);
        assert_eq!(zstd_one_shot(&both[..both.len() - 3], n), None);
    }

    #[test]
    fn a_lying_size_is_an_error_not_an_allocation() {
        let plain = vec![7u8; 1000];
        let err = decompress("zstd", &zstd_of(&plain), u64::MAX / 2).unwrap_err();
        assert_eq!(
            err,
            DecompressError::Failed(format!(
                "decompressed to only 1000 bytes, header claims {}",
                u64::MAX / 2
            ))
        );
        let err = decompress("zstd", &zstd_of(&plain), 10).unwrap_err();
        assert_eq!(
            err,
            DecompressError::Failed("decompressed to more than 10 bytes, header claims 10".into())
        );
    }

    /// The plain text of each kind, compressed in several blocks, cut in the middle.
    fn cut_in_half(compression: &str, plain: &[u8]) -> Vec<u8> {
        let whole = match compression {
            // One frame of 128 KiB blocks, as an MCAP writer makes a chunk.
            "zstd" => zstd_of(plain),
            "lz4" => {
                use lz4_flex::frame::{BlockSize, FrameEncoder, FrameInfo};
                let info = FrameInfo::new().block_size(BlockSize::Max64KB);
                let mut lz = FrameEncoder::with_frame_info(info, Vec::new());
                lz.write_all(plain).unwrap();
                lz.finish().unwrap()
            }
            _ => {
                let mut bz = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::new(1));
                bz.write_all(plain).unwrap();
                bz.finish().unwrap()
            }
        };
        whole[..whole.len() / 2].to_vec()
    }

    #[test]
    fn a_cut_stream_yields_the_blocks_before_the_cut_and_never_more_than_claimed() {
        // 1 MB of varied text: zstd blocks of 128 KiB, lz4 of 64 KiB, bz2 of 100 kB.
        let mut x = 7u32;
        let plain: Vec<u8> = (0..1_000_000)
            .map(|_| {
                x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                b"abcdefghij"[(x >> 28) as usize % 10]
            })
            .collect();
        for compression in ["zstd", "lz4", "bz2"] {
            let cut = cut_in_half(compression, &plain);
            let got = decompress_prefix(compression, &cut, plain.len() as u64).unwrap();
            assert!(
                !got.is_empty() && got.len() < plain.len(),
                "{compression}: {} bytes",
                got.len()
            );
            assert_eq!(got[..], plain[..got.len()], "{compression}");
            let capped = decompress_prefix(compression, &cut, 1000).unwrap();
            assert_eq!(capped[..], plain[..1000], "{compression}");
        }
        assert_eq!(decompress_prefix("", b"abcdef", 4).unwrap(), b"abcd");
        assert_eq!(decompress_prefix("none", b"ab", 4).unwrap(), b"ab");
        assert_eq!(
            decompress_prefix("brotli", b"x", 1),
            Err(DecompressError::Unknown("brotli".into()))
        );
    }

    #[test]
    fn unknown_compression_is_named() {
        assert_eq!(
            decompress("brotli", b"x", 1),
            Err(DecompressError::Unknown("brotli".into()))
        );
    }
}
