//! PNG encoding for every dataset writer: fdeflate's fast mode (what the writers' frame rate
//! needs: the default level is about 7x slower on a 640x480 frame for 2x smaller files), with the
//! filter each writer measured best for its images (see the writers' constants).

use std::io::Cursor;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageBuffer, PixelWithColorType};

/// The deflate level of every PNG a dataset writes.
pub const COMPRESSION: CompressionType = CompressionType::Fast;

/// `image` as PNG bytes with `filter`.
pub fn encode<P>(
    image: &ImageBuffer<P, Vec<P::Subpixel>>,
    filter: FilterType,
) -> Result<Vec<u8>, image::ImageError>
where
    P: PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mut out = Cursor::new(Vec::with_capacity(image.as_raw().len() / 2));
    image.write_with_encoder(PngEncoder::new_with_quality(&mut out, COMPRESSION, filter))?;
    Ok(out.into_inner())
}
