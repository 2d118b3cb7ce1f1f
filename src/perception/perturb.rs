//! Perturbations of recorded RGB-D frames, for measuring how perception holds up on images it
//! was not made with (`perceive --evaluate --perturb NAME`): brightness ±30 %, a white-balance
//! shift, a 1 px Gaussian blur, JPEG at quality 80, depth noise doubled, 5 % depth holes. Each
//! is seeded by the frame index, so a run is reproducible. (The last perturbation of the issue,
//! a moved and tilted camera, changes the scene's geometry and is made by synth itself.)

use image::{ImageBuffer, Rgb, RgbImage};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::msg::image::Pixels;
use crate::sync::RgbdFrame;

/// One perturbation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Perturbation {
    /// Colour times 1.3.
    Brighter,
    /// Colour times 0.7.
    Darker,
    /// Channel gains 1.12, 1.0, 0.88 (a warmer light).
    WhiteBalance,
    /// Gaussian blur, σ = 1 px.
    Blur,
    /// JPEG at quality 80 and back.
    Jpeg80,
    /// Depth noise doubled: added noise of √3 times the D435-like σ = 0.0015 z² that synth
    /// renders with, so the total is twice it.
    DepthNoise2x,
    /// 5 % of the depth pixels set to no reading.
    DepthHoles5,
}

impl Perturbation {
    pub const ALL: [Perturbation; 7] = [
        Perturbation::Brighter,
        Perturbation::Darker,
        Perturbation::WhiteBalance,
        Perturbation::Blur,
        Perturbation::Jpeg80,
        Perturbation::DepthNoise2x,
        Perturbation::DepthHoles5,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Perturbation::Brighter => "brightness+30",
            Perturbation::Darker => "brightness-30",
            Perturbation::WhiteBalance => "white-balance",
            Perturbation::Blur => "blur1",
            Perturbation::Jpeg80 => "jpeg80",
            Perturbation::DepthNoise2x => "depth-noise-2x",
            Perturbation::DepthHoles5 => "depth-holes-5",
        }
    }

    pub fn from_name(name: &str) -> Option<Perturbation> {
        Perturbation::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The frame with this perturbation applied.
    pub fn apply(self, frame: &RgbdFrame, seed: u64) -> RgbdFrame {
        let mut out = frame.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
        match self {
            Perturbation::Brighter => out.color = gains(&frame.color, [1.3; 3]),
            Perturbation::Darker => out.color = gains(&frame.color, [0.7; 3]),
            Perturbation::WhiteBalance => out.color = gains(&frame.color, [1.12, 1.0, 0.88]),
            Perturbation::Blur => {
                if let Some(img) = rgb(&frame.color) {
                    out.color = Pixels::Rgb8(image::imageops::blur(&img, 1.0));
                }
            }
            Perturbation::Jpeg80 => {
                if let Some(img) = rgb(&frame.color) {
                    let mut bytes = Vec::new();
                    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 80);
                    if img.write_with_encoder(enc).is_ok()
                        && let Ok(back) = image::load_from_memory(&bytes)
                    {
                        out.color = Pixels::Rgb8(back.to_rgb8());
                    }
                }
            }
            Perturbation::DepthNoise2x => {
                map_depth(&mut out.depth, |z| {
                    let sigma = 3f64.sqrt() * 0.0015 * z * z;
                    Some(z + sigma * gaussian(&mut rng))
                });
            }
            Perturbation::DepthHoles5 => {
                map_depth(&mut out.depth, |z| {
                    (rng.random::<f64>() >= 0.05).then_some(z)
                });
            }
        }
        out
    }
}

fn rgb(p: &Pixels) -> Option<RgbImage> {
    super::debug::to_rgb(p)
}

fn gains(p: &Pixels, g: [f64; 3]) -> Pixels {
    let Some(img) = rgb(p) else {
        return p.clone();
    };
    let out: RgbImage = ImageBuffer::from_fn(img.width(), img.height(), |x, y| {
        let c = img.get_pixel(x, y).0;
        Rgb([0, 1, 2].map(|k| (f64::from(c[k]) * g[k]).round().clamp(0.0, 255.0) as u8))
    });
    Pixels::Rgb8(out)
}

/// Applies `f` to every valid depth (m); `None` makes the pixel no reading.
fn map_depth(depth: &mut Pixels, mut f: impl FnMut(f64) -> Option<f64>) {
    match depth {
        Pixels::Depth16(img) => {
            for v in img.iter_mut() {
                if *v > 0 {
                    *v = f(f64::from(*v) * 1e-3).map_or(0, |z| {
                        (z * 1e3).round().clamp(1.0, f64::from(u16::MAX)) as u16
                    });
                }
            }
        }
        Pixels::Depth32F(img) => {
            for v in img.iter_mut() {
                if v.is_finite() && *v > 0.0 {
                    *v = f(f64::from(*v)).map_or(f32::NAN, |z| z as f32);
                }
            }
        }
        _ => {}
    }
}

/// A standard normal sample (Box–Muller).
pub(crate) fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-12);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::image::Gray16Image;

    fn frame() -> RgbdFrame {
        RgbdFrame {
            color: Pixels::Rgb8(RgbImage::from_pixel(20, 10, Rgb([100, 150, 200]))),
            depth: Pixels::Depth16(Gray16Image::from_pixel(20, 10, image::Luma([800]))),
            color_stamp_ns: 0,
            depth_stamp_ns: 0,
        }
    }

    #[test]
    fn each_perturbation_changes_what_it_names_and_only_that() {
        let f = frame();
        for p in Perturbation::ALL {
            let g = p.apply(&f, 7);
            let colour_changed = g.color != f.color;
            let depth_changed = g.depth != f.depth;
            let depth_kind = matches!(p, Perturbation::DepthNoise2x | Perturbation::DepthHoles5);
            // A uniform image does not change under blur.
            if p != Perturbation::Blur {
                assert_eq!(colour_changed, !depth_kind, "{}", p.name());
            }
            assert_eq!(depth_changed, depth_kind, "{}", p.name());
            assert_eq!(Perturbation::from_name(p.name()), Some(p));
            assert_eq!(p.apply(&f, 7), g, "{} is seeded", p.name());
        }
        let Pixels::Rgb8(b) = Perturbation::Brighter.apply(&f, 0).color else {
            panic!()
        };
        assert_eq!(b.get_pixel(0, 0).0, [130, 195, 255]);
        let Pixels::Depth16(h) = Perturbation::DepthHoles5.apply(&f, 0).depth else {
            panic!()
        };
        let holes = h.iter().filter(|v| **v == 0).count();
        assert!((2..=25).contains(&holes), "{holes} of 200");
    }
}
