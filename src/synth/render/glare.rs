//! Glare spots: bright, nearly white blobs composited over the colour image.
//!
//! This module owns the compositing of [`Glare`]: a disc of the glare's radius around its
//! point, seen in perspective as a circle of `radius_m · fx / z` pixels, full strength over its
//! inner [`GLARE_CORE`] and fading smoothly to nothing at its rim. A pixel whose surface lies
//! clearly in front of the glare point (something occludes it) keeps its colour. The depth
//! stays that of the surface underneath: the blob looks like a white brick to a colour
//! detector, and the depth has nothing there — that is what the `phantom_detection` fault needs.

use super::raster::Framebuffer;
use crate::synth::camera::CameraModel;
use crate::synth::scene::Glare;

/// Colour of the glare's core.
pub const GLARE_RGB: [f32; 3] = [252.0, 252.0, 246.0];
/// Fraction of the radius at full strength.
pub const GLARE_CORE: f32 = 0.6;
/// How far in front of the glare point a surface may be and still show the glare (m).
pub const GLARE_OCCLUSION_SLACK_M: f32 = 0.01;

/// Composites every glare spot into `fb.rgb`.
pub fn composite_glare(fb: &mut Framebuffer, cam: &CameraModel, glare: &[Glare]) {
    for spot in glare {
        composite_one(fb, cam, spot);
    }
}

fn composite_one(fb: &mut Framebuffer, cam: &CameraModel, spot: &Glare) {
    let Some((uv, z)) = cam.project(spot.base_point_m) else {
        return;
    };
    let radius_px = (spot.radius_m * cam.intrinsics.fx / z) as f32;
    let (u, v) = (uv[0] as f32, uv[1] as f32);
    if !(radius_px.is_finite() && u.is_finite() && v.is_finite()) || radius_px <= 0.0 {
        return;
    }
    let off_screen = u + radius_px < 0.0
        || v + radius_px < 0.0
        || u - radius_px > fb.width as f32
        || v - radius_px > fb.height as f32;
    if off_screen {
        return;
    }
    let clamp = |c: f32, len: usize| c.max(0.0).min(len as f32 - 1.0) as usize;
    let (x0, x1) = (
        clamp((u - radius_px).ceil(), fb.width),
        clamp((u + radius_px).floor(), fb.width),
    );
    let (y0, y1) = (
        clamp((v - radius_px).ceil(), fb.height),
        clamp((v + radius_px).floor(), fb.height),
    );
    let z_visible = z as f32 - GLARE_OCCLUSION_SLACK_M;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let i = y * fb.width + x;
            let d = ((x as f32 - u).hypot(y as f32 - v)) / radius_px;
            if d >= 1.0 || fb.depth_m[i] < z_visible {
                continue;
            }
            let alpha = glare_alpha(d);
            for (c, g) in fb.rgb[3 * i..3 * i + 3].iter_mut().zip(GLARE_RGB) {
                *c = (f32::from(*c) * (1.0 - alpha) + g * alpha).round() as u8;
            }
        }
    }
}

/// Strength at relative distance `d` (0 = centre, 1 = rim): 1 in the core, smoothstep to 0.
fn glare_alpha(d: f32) -> f32 {
    if d <= GLARE_CORE {
        return 1.0;
    }
    let t = ((1.0 - d) / (1.0 - GLARE_CORE)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_is_full_in_the_core_and_zero_at_the_rim() {
        assert_eq!(glare_alpha(0.0), 1.0);
        assert_eq!(glare_alpha(GLARE_CORE), 1.0);
        assert!(glare_alpha(0.8) > 0.0 && glare_alpha(0.8) < 1.0);
        assert_eq!(glare_alpha(1.0), 0.0);
    }
}
