//! Image messages to pixel buffers.
//!
//! [`raw_pixels`] reads `sensor_msgs/Image` data in the encodings the pipeline records —
//! `rgb8`, `bgr8` (→ RGB), `rgba8`, `bgra8` (→ RGBA), `mono8`/`8UC1`, `mono16`, `16UC1` (depth,
//! usually millimetres), `32FC1` (depth, metres) — honouring `step` (row padding) and
//! `is_bigendian`. The header's `height × step` is never trusted: data shorter than the rows
//! it claims is an [`ImageError::Undersized`], and nothing is allocated beyond what the data
//! holds. [`compressed_pixels`] decodes `sensor_msgs/CompressedImage`: JPEG and PNG (the
//! `image` crate, PNG and JPEG features only), and image_transport's `compressedDepth`: a
//! 12-byte header (`int32` format, 0 = PNG of inverse depth, 1 = RVL, then two `float32` depth
//! quantisation parameters A, B; little-endian) followed by a 16-bit PNG: for `16UC1` the
//! depth itself, for `32FC1` the quantised inverse depth, `depth = A / (v - B)`, `v = 0`
//! meaning no depth (NaN).

use ::image::{DynamicImage, GrayImage, ImageBuffer, ImageFormat, Luma, RgbImage, RgbaImage};

use super::typed::{CompressedImage, Image, ImageView};

/// A 16-bit single-channel image.
pub type Gray16Image = ImageBuffer<Luma<u16>, Vec<u16>>;
/// A 32-bit float single-channel image.
pub type Gray32FImage = ImageBuffer<Luma<f32>, Vec<f32>>;

/// Decoded pixels.
#[derive(Debug, Clone, PartialEq)]
pub enum Pixels {
    Rgb8(RgbImage),
    Rgba8(RgbaImage),
    Mono8(GrayImage),
    Mono16(Gray16Image),
    /// `16UC1` depth, in the recording's unit (RealSense: millimetres).
    Depth16(Gray16Image),
    /// `32FC1` depth in metres; NaN where there is none.
    Depth32F(Gray32FImage),
}

impl Pixels {
    pub fn width(&self) -> u32 {
        self.dimensions().0
    }

    pub fn height(&self) -> u32 {
        self.dimensions().1
    }

    /// (width, height).
    pub fn dimensions(&self) -> (u32, u32) {
        match self {
            Pixels::Rgb8(i) => i.dimensions(),
            Pixels::Rgba8(i) => i.dimensions(),
            Pixels::Mono8(i) => i.dimensions(),
            Pixels::Mono16(i) | Pixels::Depth16(i) => i.dimensions(),
            Pixels::Depth32F(i) => i.dimensions(),
        }
    }
}

/// Why an image message gave no pixels.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageError {
    #[error("image encoding {encoding:?} is not supported")]
    UnsupportedEncoding { encoding: String },
    #[error("{width}x{height} {encoding} image: step {step} is shorter than a row ({row} bytes)")]
    StepTooSmall {
        width: u32,
        height: u32,
        encoding: String,
        step: u32,
        row: u64,
    },
    #[error("{width}x{height} {encoding} image (step {step}) needs {needed} data bytes, has {len}")]
    Undersized {
        width: u32,
        height: u32,
        encoding: String,
        step: u32,
        needed: u64,
        len: usize,
    },
    #[error("compressed image format {format:?} is not supported (jpeg, png, compressedDepth)")]
    UnsupportedFormat { format: String },
    #[error("compressed image ({format}) does not decode: {message}")]
    Codec { format: String, message: String },
    #[error("compressedDepth image ({format}): {message}")]
    CompressedDepth { format: String, message: String },
}

/// Bytes per pixel of a raw encoding.
fn bytes_per_pixel(encoding: &str) -> Option<u64> {
    Some(match encoding {
        "mono8" | "8UC1" => 1,
        "mono16" | "16UC1" => 2,
        "rgb8" | "bgr8" => 3,
        "rgba8" | "bgra8" | "32FC1" => 4,
        _ => return None,
    })
}

/// The rows of `img`, each exactly `width × bpp` bytes, after checking `step` and the data size.
fn rows<'a>(img: &ImageView<'a>) -> Result<impl Iterator<Item = &'a [u8]> + use<'a>, ImageError> {
    let bpp = bytes_per_pixel(&img.encoding).ok_or_else(|| ImageError::UnsupportedEncoding {
        encoding: img.encoding.clone(),
    })?;
    let row = u64::from(img.width) * bpp;
    let step = u64::from(img.step);
    if step < row {
        return Err(ImageError::StepTooSmall {
            width: img.width,
            height: img.height,
            encoding: img.encoding.clone(),
            step: img.step,
            row,
        });
    }
    let needed = match img.height {
        0 => 0,
        h => step.saturating_mul(u64::from(h - 1)).saturating_add(row),
    };
    if needed > img.data.len() as u64 {
        return Err(ImageError::Undersized {
            width: img.width,
            height: img.height,
            encoding: img.encoding.clone(),
            step: img.step,
            needed,
            len: img.data.len(),
        });
    }
    // Both fit in usize: they are bounded by the data length.
    let (row, step) = (row as usize, (step as usize).max(1));
    let data: &'a [u8] = img.data;
    Ok(data
        .chunks(step)
        .take(img.height as usize)
        .map(move |r| &r[..row]))
}

/// Pixels of a raw `sensor_msgs/Image`.
pub fn raw_pixels(img: &Image) -> Result<Pixels, ImageError> {
    raw_pixels_view(&img.view())
}

/// Pixels of a raw `sensor_msgs/Image` whose bytes are borrowed ([`ImageView`]): the one copy
/// is into the pixel buffer.
pub fn raw_pixels_view(img: &ImageView<'_>) -> Result<Pixels, ImageError> {
    let (w, h) = (img.width, img.height);
    let big = img.is_bigendian;
    let rows = rows(img)?;
    let bad_size = || ImageError::Undersized {
        width: w,
        height: h,
        encoding: img.encoding.clone(),
        step: img.step,
        needed: 0,
        len: img.data.len(),
    };
    Ok(match img.encoding.as_str() {
        "rgb8" => Pixels::Rgb8(
            RgbImage::from_raw(w, h, concat_rows(rows, img.data.len())).ok_or_else(bad_size)?,
        ),
        "bgr8" => Pixels::Rgb8(RgbImage::from_raw(w, h, swap_rb(rows, 3)).ok_or_else(bad_size)?),
        "rgba8" => Pixels::Rgba8(
            RgbaImage::from_raw(w, h, concat_rows(rows, img.data.len())).ok_or_else(bad_size)?,
        ),
        "bgra8" => Pixels::Rgba8(RgbaImage::from_raw(w, h, swap_rb(rows, 4)).ok_or_else(bad_size)?),
        "mono8" | "8UC1" => Pixels::Mono8(
            GrayImage::from_raw(w, h, concat_rows(rows, img.data.len())).ok_or_else(bad_size)?,
        ),
        "mono16" => Pixels::Mono16(
            Gray16Image::from_raw(w, h, words16(rows, big, img.data.len())).ok_or_else(bad_size)?,
        ),
        "16UC1" => Pixels::Depth16(
            Gray16Image::from_raw(w, h, words16(rows, big, img.data.len())).ok_or_else(bad_size)?,
        ),
        "32FC1" => Pixels::Depth32F(
            Gray32FImage::from_raw(w, h, floats32(rows, big, img.data.len()))
                .ok_or_else(bad_size)?,
        ),
        other => {
            return Err(ImageError::UnsupportedEncoding {
                encoding: other.to_owned(),
            });
        }
    })
}

fn swap_rb<'a>(rows: impl Iterator<Item = &'a [u8]>, channels: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for row in rows {
        for px in row.chunks_exact(channels) {
            out.extend([px[2], px[1], px[0]]);
            out.extend(&px[3..]);
        }
    }
    out
}

/// The rows' bytes one after another, a copy per row; `data_len` (the message's bytes, which
/// bound the pixels) sizes the buffer, never a header's claim.
fn concat_rows<'a>(rows: impl Iterator<Item = &'a [u8]>, data_len: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(data_len);
    for r in rows {
        out.extend_from_slice(r);
    }
    out
}

fn words16<'a>(rows: impl Iterator<Item = &'a [u8]>, big: bool, data_len: usize) -> Vec<u16> {
    let mut out = Vec::with_capacity(data_len / 2);
    for r in rows {
        let words = r.chunks_exact(2).map(|b| [b[0], b[1]]);
        if big {
            out.extend(words.map(u16::from_be_bytes));
        } else {
            out.extend(words.map(u16::from_le_bytes));
        }
    }
    out
}

fn floats32<'a>(rows: impl Iterator<Item = &'a [u8]>, big: bool, data_len: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(data_len / 4);
    for r in rows {
        let words = r.chunks_exact(4).map(|b| [b[0], b[1], b[2], b[3]]);
        if big {
            out.extend(words.map(f32::from_be_bytes));
        } else {
            out.extend(words.map(f32::from_le_bytes));
        }
    }
    out
}

/// Pixels of a `sensor_msgs/CompressedImage`.
pub fn compressed_pixels(msg: &CompressedImage) -> Result<Pixels, ImageError> {
    if msg.format.contains("compressedDepth") {
        return compressed_depth(msg);
    }
    let lower = msg.format.to_ascii_lowercase();
    let format = if lower.contains("png") {
        ImageFormat::Png
    } else if lower.contains("jpeg") || lower.contains("jpg") {
        ImageFormat::Jpeg
    } else {
        sniff(&msg.data).ok_or_else(|| ImageError::UnsupportedFormat {
            format: msg.format.clone(),
        })?
    };
    let decoded = ::image::load_from_memory_with_format(&msg.data, format).map_err(|e| {
        ImageError::Codec {
            format: msg.format.clone(),
            message: e.to_string(),
        }
    })?;
    Ok(from_dynamic(decoded))
}

/// The format of a bare JPEG or PNG stream, from its magic bytes.
fn sniff(data: &[u8]) -> Option<ImageFormat> {
    if data.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(ImageFormat::Png)
    } else if data.starts_with(&[0xff, 0xd8, 0xff]) {
        Some(ImageFormat::Jpeg)
    } else {
        None
    }
}

fn from_dynamic(img: DynamicImage) -> Pixels {
    match img {
        DynamicImage::ImageLuma8(i) => Pixels::Mono8(i),
        DynamicImage::ImageLuma16(i) => Pixels::Mono16(i),
        DynamicImage::ImageRgba8(i) => Pixels::Rgba8(i),
        DynamicImage::ImageRgb8(i) => Pixels::Rgb8(i),
        other => Pixels::Rgb8(other.to_rgb8()),
    }
}

fn depth_error(msg: &CompressedImage, message: impl Into<String>) -> ImageError {
    ImageError::CompressedDepth {
        format: msg.format.clone(),
        message: message.into(),
    }
}

fn compressed_depth(msg: &CompressedImage) -> Result<Pixels, ImageError> {
    let Some((header, png)) = msg.data.split_at_checked(12) else {
        return Err(depth_error(
            msg,
            format!("{} bytes, shorter than its 12-byte header", msg.data.len()),
        ));
    };
    let word = |i: usize| [header[i], header[i + 1], header[i + 2], header[i + 3]];
    let kind = i32::from_le_bytes(word(0));
    let (quant_a, quant_b) = (f32::from_le_bytes(word(4)), f32::from_le_bytes(word(8)));
    if kind != 0 {
        return Err(depth_error(
            msg,
            format!("compression {kind} (RVL or unknown) is not supported"),
        ));
    }
    let decoded = ::image::load_from_memory_with_format(png, ImageFormat::Png)
        .map_err(|e| depth_error(msg, format!("PNG does not decode: {e}")))?;
    let DynamicImage::ImageLuma16(raw) = decoded else {
        return Err(depth_error(msg, "PNG is not 16-bit grey"));
    };
    let encoding = msg.format.split(';').next().unwrap_or("").trim();
    match encoding {
        "16UC1" | "mono16" => Ok(Pixels::Depth16(raw)),
        "32FC1" => {
            let (w, h) = raw.dimensions();
            let metres = raw
                .into_raw()
                .into_iter()
                .map(|v| {
                    if v == 0 {
                        f32::NAN
                    } else {
                        quant_a / (f32::from(v) - quant_b)
                    }
                })
                .collect();
            Gray32FImage::from_raw(w, h, metres)
                .map(Pixels::Depth32F)
                .ok_or_else(|| depth_error(msg, "size"))
        }
        other => Err(depth_error(
            msg,
            format!("depth encoding {other:?} is not supported"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use ::image::ImageEncoder;
    use ::image::codecs::png::PngEncoder;

    use super::*;

    fn image(encoding: &str, width: u32, height: u32, step: u32, data: Vec<u8>) -> Image {
        Image {
            width,
            height,
            step,
            encoding: encoding.into(),
            data,
            ..Image::default()
        }
    }

    #[test]
    fn bgr_with_row_padding_becomes_rgb() {
        // 2x2, step 8 (2 bytes of padding per row).
        let data = vec![1, 2, 3, 4, 5, 6, 0, 0, 7, 8, 9, 10, 11, 12, 0, 0];
        let Ok(Pixels::Rgb8(px)) = raw_pixels(&image("bgr8", 2, 2, 8, data.clone())) else {
            panic!("rgb");
        };
        assert_eq!(px.into_raw(), [3, 2, 1, 6, 5, 4, 9, 8, 7, 12, 11, 10]);
        let Ok(Pixels::Rgb8(px)) = raw_pixels(&image("rgb8", 2, 2, 8, data)) else {
            panic!("rgb");
        };
        assert_eq!(px.get_pixel(1, 1).0, [10, 11, 12]);
    }

    #[test]
    fn four_channel_and_mono_encodings() {
        let Ok(Pixels::Rgba8(px)) = raw_pixels(&image("bgra8", 1, 1, 4, vec![1, 2, 3, 4])) else {
            panic!("rgba");
        };
        assert_eq!(px.get_pixel(0, 0).0, [3, 2, 1, 4]);
        let Ok(Pixels::Rgba8(px)) = raw_pixels(&image("rgba8", 1, 1, 4, vec![1, 2, 3, 4])) else {
            panic!("rgba");
        };
        assert_eq!(px.get_pixel(0, 0).0, [1, 2, 3, 4]);
        let Ok(Pixels::Mono8(px)) = raw_pixels(&image("mono8", 2, 1, 2, vec![9, 7])) else {
            panic!("mono8");
        };
        assert_eq!(px.into_raw(), [9, 7]);
    }

    #[test]
    fn sixteen_bit_and_float_depth_respect_byte_order() {
        let mut img = image("16UC1", 2, 1, 4, vec![0x01, 0x02, 0x03, 0x04]);
        let Ok(Pixels::Depth16(px)) = raw_pixels(&img) else {
            panic!("depth16")
        };
        assert_eq!(px.into_raw(), [0x0201, 0x0403]);
        img.is_bigendian = true;
        let Ok(Pixels::Depth16(px)) = raw_pixels(&img) else {
            panic!("depth16")
        };
        assert_eq!(px.into_raw(), [0x0102, 0x0304]);
        img.encoding = "mono16".into();
        assert!(matches!(raw_pixels(&img), Ok(Pixels::Mono16(_))));
        let f = image("32FC1", 1, 1, 4, 1.25f32.to_be_bytes().to_vec());
        let Ok(Pixels::Depth32F(px)) = raw_pixels(&Image {
            is_bigendian: true,
            ..f
        }) else {
            panic!("depth32")
        };
        assert_eq!(px.into_raw(), [1.25]);
    }

    #[test]
    fn undersized_or_inconsistent_images_are_errors() {
        // rosbags-rs' fixture: 640x480 rgb8, step 1920, 30 bytes of data.
        let err = raw_pixels(&image("rgb8", 640, 480, 1920, vec![0; 30])).expect_err("undersized");
        assert!(
            matches!(
                err,
                ImageError::Undersized {
                    needed: 921_600,
                    len: 30,
                    ..
                }
            ),
            "{err}"
        );
        let err = raw_pixels(&image("rgb8", 4, 1, 11, vec![0; 12])).expect_err("step");
        assert!(matches!(err, ImageError::StepTooSmall { row: 12, .. }));
        let huge = image("32FC1", u32::MAX, u32::MAX, u32::MAX, vec![0; 8]);
        assert!(matches!(
            raw_pixels(&huge),
            Err(ImageError::StepTooSmall { .. })
        ));
        let huge = image("mono8", u32::MAX, u32::MAX, u32::MAX, vec![0; 8]);
        assert!(matches!(
            raw_pixels(&huge),
            Err(ImageError::Undersized { .. })
        ));
        assert!(matches!(
            raw_pixels(&image("yuv422", 1, 1, 2, vec![0; 2])),
            Err(ImageError::UnsupportedEncoding { .. })
        ));
        // The last row needs no padding.
        assert!(raw_pixels(&image("mono8", 2, 2, 4, vec![0; 6])).is_ok());
    }

    fn png16(width: u32, height: u32, values: &[u16]) -> Vec<u8> {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
        let mut out = Vec::new();
        PngEncoder::new(&mut out)
            .write_image(&bytes, width, height, ::image::ExtendedColorType::L16)
            .expect("encodes");
        out
    }

    fn compressed(format: &str, data: Vec<u8>) -> CompressedImage {
        CompressedImage {
            format: format.into(),
            data,
            ..CompressedImage::default()
        }
    }

    #[test]
    fn png_and_jpeg_decode() {
        let rgb = RgbImage::from_fn(8, 8, |x, y| ::image::Rgb([x as u8 * 30, y as u8 * 30, 128]));
        let mut png = Vec::new();
        rgb.write_to(&mut std::io::Cursor::new(&mut png), ImageFormat::Png)
            .expect("png");
        let Ok(Pixels::Rgb8(back)) =
            compressed_pixels(&compressed("bgr8; png compressed bgr8", png.clone()))
        else {
            panic!("png");
        };
        assert_eq!(back, rgb);
        let mut jpeg = Vec::new();
        rgb.write_to(&mut std::io::Cursor::new(&mut jpeg), ImageFormat::Jpeg)
            .expect("jpeg");
        let Ok(Pixels::Rgb8(back)) = compressed_pixels(&compressed("jpeg", jpeg.clone())) else {
            panic!("jpeg");
        };
        assert_eq!(back.dimensions(), (8, 8));
        let diff = back
            .pixels()
            .zip(rgb.pixels())
            .map(|(a, b)| (i32::from(a.0[2]) - i32::from(b.0[2])).abs());
        assert!(diff.max().unwrap_or(255) < 16);
        assert!(matches!(
            compressed_pixels(&compressed("", jpeg)),
            Ok(Pixels::Rgb8(_))
        ));
        assert!(matches!(
            compressed_pixels(&compressed("png", png[..png.len() / 2].to_vec())),
            Err(ImageError::Codec { .. })
        ));
        assert!(matches!(
            compressed_pixels(&compressed("webp", vec![1, 2, 3])),
            Err(ImageError::UnsupportedFormat { .. })
        ));
    }

    fn depth_header(kind: i32, a: f32, b: f32) -> Vec<u8> {
        [kind.to_le_bytes(), a.to_le_bytes(), b.to_le_bytes()].concat()
    }

    #[test]
    fn compressed_depth_16uc1_and_32fc1() {
        let mut data = depth_header(0, 0.0, 0.0);
        data.extend(png16(2, 1, &[1000, 0]));
        let Ok(Pixels::Depth16(px)) =
            compressed_pixels(&compressed("16UC1; compressedDepth png", data))
        else {
            panic!("depth16");
        };
        assert_eq!(px.into_raw(), [1000, 0]);
        // image_transport's defaults: depth_quantization 100, max_depth 10.
        let (a, b) = (100.0 * (100.0 + 1.0) / 10.0, 100.0);
        let mut data = depth_header(0, a, b);
        let v = (a / 2.0 + b) as u16;
        data.extend(png16(2, 1, &[v, 0]));
        let Ok(Pixels::Depth32F(px)) =
            compressed_pixels(&compressed("32FC1; compressedDepth", data))
        else {
            panic!("depth32");
        };
        let raw = px.into_raw();
        assert!((raw[0] - 2.0).abs() < 1e-3, "{}", raw[0]);
        assert!(raw[1].is_nan());
    }

    #[test]
    fn broken_compressed_depth_is_an_error() {
        let short = compressed("16UC1; compressedDepth", vec![0; 5]);
        assert!(matches!(
            compressed_pixels(&short),
            Err(ImageError::CompressedDepth { .. })
        ));
        let rvl = compressed("16UC1; compressedDepth rvl", depth_header(1, 0.0, 0.0));
        assert!(matches!(
            compressed_pixels(&rvl),
            Err(ImageError::CompressedDepth { .. })
        ));
        let mut not_png = depth_header(0, 0.0, 0.0);
        not_png.extend([1, 2, 3]);
        let err = compressed_pixels(&compressed("16UC1; compressedDepth", not_png));
        assert!(matches!(err, Err(ImageError::CompressedDepth { .. })));
    }
}
