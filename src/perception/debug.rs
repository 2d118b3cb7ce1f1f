//! Overlays for a person to look at (`perceive --debug-images`): the colour frame with each
//! detection's mask outline, its model's footprint box and projected pose axes (x red, y
//! green, z blue), and a label with its colour, type and track; and each rejected region's box
//! with its verdict, in red.
//!
//! Labels are drawn with a built-in 5x7 pixel font (digits, letters, a few signs), so no font
//! file or text crate is needed for a debugging aid.

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Vector3};

use super::detection::{Detection, GripperRelation};
use super::frame::Rejected;
use super::tables::verdict_name;
use crate::model::camera::PinholeCamera;
use crate::msg::image::Pixels;

/// The colour frame as an RGB image (a copy), or `None` for a non-colour image.
pub fn to_rgb(color: &Pixels) -> Option<RgbImage> {
    match color {
        Pixels::Rgb8(img) => Some(img.clone()),
        Pixels::Rgba8(img) => Some(RgbImage::from_fn(img.width(), img.height(), |x, y| {
            let p = img.get_pixel(x, y).0;
            Rgb([p[0], p[1], p[2]])
        })),
        _ => None,
    }
}

/// Draws `detections` (with their track ids, `None` for untracked) on `img`.
pub fn draw_detections(
    img: &mut RgbImage,
    camera: &PinholeCamera,
    detections: &[(Detection, Option<u64>)],
    size_of: impl Fn(&str) -> Option<[f64; 3]>,
) {
    for (d, track) in detections {
        let outline = match d.gripper {
            GripperRelation::Free => Rgb([255, 255, 255]),
            GripperRelation::Held => Rgb([255, 0, 255]),
            GripperRelation::Occluded => Rgb([255, 160, 0]),
        };
        let [u0, v0, u1, v1] = d.bbox;
        rect(img, u0, v0, u1, v1, outline);
        if let Some(size) = size_of(&d.brick_type) {
            footprint(img, camera, &d.camera_pose, size, Rgb([255, 255, 0]));
        }
        axes(img, camera, &d.camera_pose, 0.03);
        let label = match track {
            Some(t) => format!("{} {} #{t}", d.color, short_type(&d.brick_type)),
            None => format!("{} {}", d.color, short_type(&d.brick_type)),
        };
        text(img, u0, v0.saturating_sub(9), &label, outline);
    }
}

/// Smallest region (pixels) whose rejection [`draw_rejected`] marks: smaller ones are specks of
/// a side face or the arm, and would hide the picture.
pub const DRAWN_REJECTION_MIN_PIXELS: u32 = 60;

/// Draws each rejected region of at least [`DRAWN_REJECTION_MIN_PIXELS`] as a red box labelled
/// with its verdict and colour.
pub fn draw_rejected(img: &mut RgbImage, rejected: &[Rejected]) {
    let red = Rgb([255, 40, 40]);
    for r in rejected
        .iter()
        .filter(|r| r.pixels >= DRAWN_REJECTION_MIN_PIXELS)
    {
        let [u0, v0, u1, v1] = r.bbox;
        rect(img, u0, v0, u1, v1, red);
        let label = format!("{} {}", verdict_name(r.why).replace('_', " "), r.color);
        text(img, u0, v1.saturating_add(2), &label, red);
    }
}

fn short_type(name: &str) -> &str {
    name.strip_prefix("brick_").unwrap_or(name)
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A line by Bresenham's algorithm, clipped to the image.
pub fn line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], c: Rgb<u8>) {
    if !(a.iter().chain(&b).all(|v| v.is_finite() && v.abs() < 1e5)) {
        return;
    }
    let (mut x0, mut y0) = (a[0].round() as i64, a[1].round() as i64);
    let (x1, y1) = (b[0].round() as i64, b[1].round() as i64);
    let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
    let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
    let mut err = dx + dy;
    loop {
        put(img, x0, y0, c);
        if x0 == x1 && y0 == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x0 += sx;
        }
        if e2 <= dx {
            err += dx;
            y0 += sy;
        }
    }
}

fn rect(img: &mut RgbImage, u0: u32, v0: u32, u1: u32, v1: u32, c: Rgb<u8>) {
    let (a, b) = (
        [f64::from(u0), f64::from(v0)],
        [f64::from(u1), f64::from(v1)],
    );
    line(img, a, [b[0], a[1]], c);
    line(img, [b[0], a[1]], b, c);
    line(img, b, [a[0], b[1]], c);
    line(img, [a[0], b[1]], a, c);
}

fn project(camera: &PinholeCamera, pose: &Isometry3<f64>, p: Vector3<f64>) -> Option<[f64; 2]> {
    let q = pose * Point3::from(p);
    camera.project([q.x, q.y, q.z])
}

/// The model's top outline (its box's top rectangle) at `pose`.
fn footprint(
    img: &mut RgbImage,
    camera: &PinholeCamera,
    pose: &Isometry3<f64>,
    size: [f64; 3],
    c: Rgb<u8>,
) {
    let (hx, hy, hz) = (size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
    let corners = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]];
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        if let (Some(pa), Some(pb)) = (
            project(camera, pose, Vector3::new(a[0], a[1], hz)),
            project(camera, pose, Vector3::new(b[0], b[1], hz)),
        ) {
            line(img, pa, pb, c);
        }
    }
}

/// The pose's axes, `length_m` long: x red, y green, z blue.
pub fn axes(img: &mut RgbImage, camera: &PinholeCamera, pose: &Isometry3<f64>, length_m: f64) {
    let Some(o) = project(camera, pose, Vector3::zeros()) else {
        return;
    };
    let colours = [Rgb([255, 0, 0]), Rgb([0, 255, 0]), Rgb([0, 80, 255])];
    for (k, c) in colours.into_iter().enumerate() {
        let mut v = Vector3::zeros();
        v[k] = length_m;
        if let Some(p) = project(camera, pose, v) {
            line(img, o, p, c);
        }
    }
}

/// `s` in the built-in 5x7 font at (x, y), upper-cased; unknown characters are blanks.
pub fn text(img: &mut RgbImage, x: u32, y: u32, s: &str, c: Rgb<u8>) {
    for (k, ch) in s.chars().enumerate() {
        let rows = glyph(ch.to_ascii_uppercase());
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) != 0 {
                    put(
                        img,
                        i64::from(x) + 6 * k as i64 + col,
                        i64::from(y) + r as i64,
                        c,
                    );
                }
            }
        }
    }
}

/// Rows of a 5x7 glyph, most significant of the low five bits leftmost.
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '#' => [0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 0x1F],
        _ => [0; 7],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_and_lines_mark_pixels_inside_the_image_only() {
        let mut img = RgbImage::new(40, 20);
        text(&mut img, 1, 1, "R2x4#7", Rgb([255, 0, 0]));
        line(&mut img, [-10.0, -10.0], [100.0, 100.0], Rgb([0, 255, 0]));
        let red = img.pixels().filter(|p| p.0 == [255, 0, 0]).count();
        let green = img.pixels().filter(|p| p.0 == [0, 255, 0]).count();
        assert!(red > 30, "{red}");
        assert!((15..=25).contains(&green), "{green}");
    }
}
