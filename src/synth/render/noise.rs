//! Depth noise of a RealSense-D435-like stereo camera, applied to the clean z-buffer.
//!
//! This module owns [`DepthNoise`] and the conversion of clean optical z (m) to 16UC1
//! millimetres. With noise on, per pixel:
//! - nothing drawn (background) → 0;
//! - out of range (`min_range_m`..`max_range_m`) → 0;
//! - surface steep to the ray (incidence beyond `max_incidence_rad`) → 0;
//! - the far side of a depth discontinuity larger than `edge_jump_m`, within `edge_band_px`
//!   pixels of the nearer surface (the stereo shadow: the nearer object keeps its outline) → 0.
//!   A slanted plane changes depth from pixel to pixel too (by about z · tan θ / f per pixel at
//!   incidence θ), so that much per pixel of band is allowed on top of `edge_jump_m`;
//! - a random dropout with probability `dropout_rate` → 0;
//! - otherwise z + N(0, σ²) with σ = `sigma_per_m2` · z² (the stereo error grows with the
//!   square of the distance), quantised to 1 mm.
//!
//! The Gaussian is approximated by an Irwin–Hall sum of three uniforms (bounded at ±3σ, its
//! variance exact): one `u64` from the frame's ChaCha8 stream per drawn pixel pays for the
//! dropout and the noise, which keeps the pass at a few nanoseconds a pixel. With noise off,
//! depth is the clean z rounded to 1 mm and only the background is 0.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::RenderError;
use super::raster::Framebuffer;

/// Most pixels an edge band may span.
pub const MAX_EDGE_BAND_PX: u32 = 8;

/// D435-like depth noise model.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthNoise {
    pub enabled: bool,
    /// a in σ_z = a · z² (1/m; z in m).
    pub sigma_per_m2: f64,
    /// Largest angle between the surface normal and the viewing ray that still gives depth.
    pub max_incidence_rad: f64,
    /// A neighbour nearer by more than this (m) makes a pixel the far side of an edge.
    pub edge_jump_m: f64,
    /// How far (px) the invalid band reaches from the nearer surface.
    pub edge_band_px: u32,
    /// Probability that a valid pixel reads 0 anyway.
    pub dropout_rate: f64,
    /// Nearest measurable depth (m).
    pub min_range_m: f64,
    /// Farthest measurable depth (m).
    pub max_range_m: f64,
}

impl Default for DepthNoise {
    /// On, with σ = 0.0015 · z² (about 1 mm at 0.8 m), 78° incidence, a 1 px band at jumps over
    /// 10 mm, 0.2 % dropout, a 0.1–10 m range.
    fn default() -> Self {
        DepthNoise {
            enabled: true,
            sigma_per_m2: 0.0015,
            max_incidence_rad: 78f64.to_radians(),
            edge_jump_m: 0.01,
            edge_band_px: 1,
            dropout_rate: 0.002,
            min_range_m: 0.1,
            max_range_m: 10.0,
        }
    }
}

impl DepthNoise {
    /// No noise: clean z rounded to 1 mm.
    pub fn off() -> Self {
        DepthNoise {
            enabled: false,
            ..DepthNoise::default()
        }
    }

    /// Checks every parameter is finite and in its range.
    pub fn validate(&self) -> Result<(), RenderError> {
        let checks = [
            ("sigma_per_m2", self.sigma_per_m2, 0.0, 1.0),
            (
                "max_incidence_rad",
                self.max_incidence_rad,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ),
            ("edge_jump_m", self.edge_jump_m, 0.0, 100.0),
            ("dropout_rate", self.dropout_rate, 0.0, 1.0),
            ("min_range_m", self.min_range_m, 0.0, 65.535),
            ("max_range_m", self.max_range_m, 0.0, 65.535),
            (
                "edge_band_px",
                f64::from(self.edge_band_px),
                0.0,
                f64::from(MAX_EDGE_BAND_PX),
            ),
        ];
        for (name, value, lo, hi) in checks {
            if !(value.is_finite() && (lo..=hi).contains(&value)) {
                return Err(RenderError::InvalidConfig { name, value });
            }
        }
        Ok(())
    }
}

/// Depth in mm (0 = invalid) from the clean buffer, drawing noise from `rng`; `focal_px` is
/// the camera's focal length (for the slope allowance of the edge test).
pub fn depth_to_mm(
    fb: &Framebuffer,
    noise: &DepthNoise,
    focal_px: f32,
    rng: &mut ChaCha8Rng,
) -> Vec<u16> {
    if !noise.enabled {
        return fb.depth_m.iter().map(|&z| clean_mm(z)).collect();
    }
    let near_min = neighbourhood_min(&fb.depth_m, fb.width, fb.height, noise.edge_band_px);
    let params = PixelNoise::new(noise, focal_px);
    fb.depth_m
        .iter()
        .zip(&fb.cos_incidence)
        .zip(&near_min)
        .map(|((&z, &cos), &z_min)| {
            if !z.is_finite() {
                return 0;
            }
            params.noisy_mm(z, cos, z_min, rng.next_u64())
        })
        .collect()
}

/// Millimetres rounded to nearest (0 outside 1..=65535 mm). `x + 0.5` truncated rounds a
/// positive value without a call to libm's `round` (no SSE4.1 in the baseline target).
fn clean_mm(z_m: f32) -> u16 {
    let mm = f64::from(z_m) * 1000.0;
    if mm.is_finite() && (0.5..65535.5).contains(&mm) {
        (mm + 0.5) as u16
    } else {
        0
    }
}

/// The noise parameters in the form the per-pixel test wants them.
struct PixelNoise {
    a: f32,
    min_cos: f32,
    jump: f32,
    /// band (px) / focal length (px): the slope allowance per unit of z · tan θ.
    band_over_focal: f32,
    dropout_threshold: u64,
    min_z: f32,
    max_z: f32,
}

impl PixelNoise {
    fn new(noise: &DepthNoise, focal_px: f32) -> Self {
        PixelNoise {
            band_over_focal: noise.edge_band_px as f32 / focal_px.max(1.0),
            a: noise.sigma_per_m2 as f32,
            min_cos: noise.max_incidence_rad.cos() as f32,
            jump: noise.edge_jump_m as f32,
            dropout_threshold: (noise.dropout_rate * 65536.0).round() as u64,
            min_z: noise.min_range_m as f32,
            max_z: noise.max_range_m as f32,
        }
    }

    fn noisy_mm(&self, z: f32, cos_incidence: f32, z_min_near: f32, random: u64) -> u16 {
        let invalid = z < self.min_z
            || z > self.max_z
            || cos_incidence < self.min_cos
            || (random & 0xffff) < self.dropout_threshold;
        if invalid || self.is_far_side_of_edge(z, cos_incidence, z_min_near) {
            return 0;
        }
        let sigma = self.a * z * z;
        clean_mm(z + sigma * irwin_hall_3(random >> 16))
    }
}

impl PixelNoise {
    /// A neighbour nearer than this pixel's own plane can explain (`cos_incidence` >= the
    /// steepness limit here, so tan θ is bounded).
    fn is_far_side_of_edge(&self, z: f32, cos_incidence: f32, z_min_near: f32) -> bool {
        let cos = cos_incidence.clamp(1e-3, 1.0);
        let tan = (1.0 - cos * cos).sqrt() / cos;
        z_min_near < z - self.jump - z * tan * self.band_over_focal
    }
}

/// A standard-normal-like draw from 48 random bits: (u1 + u2 + u3 − 1.5) · 2.
fn irwin_hall_3(bits: u64) -> f32 {
    let u = |k: u32| ((bits >> (16 * k)) & 0xffff) as f32 + 0.5;
    ((u(0) + u(1) + u(2)) / 65536.0 - 1.5) * 2.0
}

/// Minimum depth over the (2r+1)² neighbourhood of each pixel (separable: rows, then columns).
fn neighbourhood_min(depth: &[f32], width: usize, height: usize, radius: u32) -> Vec<f32> {
    let r = radius as usize;
    if r == 0 {
        return depth.to_vec();
    }
    let mut rows = vec![f32::INFINITY; depth.len()];
    for (src, dst) in depth.chunks_exact(width).zip(rows.chunks_exact_mut(width)) {
        for (x, out) in dst.iter_mut().enumerate() {
            let lo = x.saturating_sub(r);
            let hi = (x + r).min(width - 1);
            *out = src[lo..=hi].iter().copied().fold(f32::INFINITY, f32::min);
        }
    }
    let mut out = vec![f32::INFINITY; depth.len()];
    for y in 0..height {
        let lo = y.saturating_sub(r);
        let hi = (y + r).min(height - 1);
        let dst = &mut out[y * width..(y + 1) * width];
        for yy in lo..=hi {
            let src = &rows[yy * width..(yy + 1) * width];
            for (o, &s) in dst.iter_mut().zip(src) {
                *o = o.min(s);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn irwin_hall_has_unit_variance_and_zero_mean() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        let draws: Vec<f64> = (0..n)
            .map(|_| f64::from(irwin_hall_3(rng.next_u64())))
            .collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }

    #[test]
    fn edge_band_invalidates_the_far_side_only() {
        let (w, h) = (8, 3);
        let mut fb = Framebuffer::new(w, h, [0; 3]);
        for (i, d) in fb.depth_m.iter_mut().enumerate() {
            *d = if i % w < 4 { 0.5 } else { 0.8 };
        }
        fb.cos_incidence.fill(1.0);
        let noise = DepthNoise {
            dropout_rate: 0.0,
            sigma_per_m2: 0.0,
            ..DepthNoise::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mm = depth_to_mm(&fb, &noise, 500.0, &mut rng);
        assert_eq!(&mm[..w], &[500, 500, 500, 500, 0, 800, 800, 800]);
    }

    #[test]
    fn steep_surfaces_and_out_of_range_read_zero() {
        let params = PixelNoise::new(&DepthNoise::default(), 500.0);
        assert_eq!(params.noisy_mm(0.8, 0.1, 0.8, u64::MAX), 0);
        assert_eq!(params.noisy_mm(0.05, 1.0, 0.05, u64::MAX), 0);
        assert_ne!(params.noisy_mm(0.8, 1.0, 0.8, u64::MAX), 0);
    }

    #[test]
    fn a_slanted_plane_is_not_an_edge_but_a_step_is() {
        let params = PixelNoise::new(&DepthNoise::default(), 300.0);
        // At 60° incidence and 1 m the plane changes 5.8 mm a pixel; a 19 mm step does not.
        let cos60 = 0.5;
        assert!(!params.is_far_side_of_edge(1.0, cos60, 1.0 - 0.012));
        assert!(params.is_far_side_of_edge(1.0, cos60, 1.0 - 0.019));
        assert!(params.is_far_side_of_edge(1.0, 1.0, 1.0 - 0.011));
    }

    #[test]
    fn bad_parameters_are_errors() {
        for noise in [
            DepthNoise {
                dropout_rate: 2.0,
                ..DepthNoise::default()
            },
            DepthNoise {
                sigma_per_m2: f64::NAN,
                ..DepthNoise::default()
            },
            DepthNoise {
                edge_band_px: 100,
                ..DepthNoise::default()
            },
        ] {
            assert!(matches!(
                noise.validate(),
                Err(RenderError::InvalidConfig { .. })
            ));
        }
    }
}
