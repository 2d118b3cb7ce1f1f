//! Colour names from pixels: which palette colour of the catalog a pixel, or a region, is.
//!
//! A camera's pixel is the brick's colour times the light that reaches it: shading (a face
//! turned from the light is darker), exposure and the light's colour (white balance) all scale
//! it, and a bright face clips at the sensor's full scale. So a pixel is compared with what each
//! palette colour would look like under the brightness that fits it best: in linear RGB, the
//! scale `s` that brings the palette colour nearest to the pixel (least squares over the
//! channels that are not clipped, at least what brings the clipped ones to full scale, limited
//! to [`MIN_SCALE`]..[`MAX_SCALE`] so that white and black, which differ only in brightness,
//! stay apart), the scaled colour clipped at full scale
//! as the camera would (an over-exposed yellow reads (255, 255, 30), not a brighter yellow).
//! The difference is CIE76 ΔE*ab in CIELAB (D65) between the pixel and that prediction. A
//! white-balance shift of ±10 % per channel moves a palette colour by under 10 ΔE; the closest
//! pair of the catalog's palette (yellow and orange) is 38 apart.
//!
//! Per-pixel naming goes through a lookup table on sRGB quantised to 5 bits per channel
//! (32 768 cells, built once per palette), so a frame costs one table read per pixel.
//!
//! Hand-written: sRGB→CIELAB is a few lines of the standard formulas (IEC 61966-2-1, CIE 15);
//! colour crates (`palette`) would add a dependency for them alone.

use std::collections::BTreeMap;

/// Smallest brightness scale applied to a pixel before comparing it with a palette colour.
pub const MIN_SCALE: f64 = 0.45;
/// Largest brightness scale: a face in shadow (a brick's side at a grazing light) is about
/// half as bright as its lit top; black bricks are about a sixth as bright as white ones, so
/// no scale in this range makes one the other.
pub const MAX_SCALE: f64 = 2.2;

/// Bits per channel of the lookup table.
const LUT_BITS: u32 = 5;
const LUT_SIDE: usize = 1 << LUT_BITS;

/// A pixel's colour class: an index into [`Palette::names`], or none.
pub type ColorClass = u8;
/// No palette colour within reach.
pub const NO_COLOR: ColorClass = u8::MAX;

/// The catalog's palette, ready to name pixels.
#[derive(Debug, Clone)]
pub struct Palette {
    names: Vec<String>,
    linear: Vec<[f64; 3]>,
    lab: Vec<[f64; 3]>,
    max_delta_e: f64,
    /// Class per quantised sRGB cell, and its ΔE (rounded to u8).
    lut: Vec<(ColorClass, u8)>,
}

impl Palette {
    /// The palette of `colors` (name → nominal sRGB); a pixel is named by a colour when its
    /// scaled ΔE is at most `max_delta_e` (`perception.color_max_delta_e`).
    pub fn new(colors: &BTreeMap<String, [u8; 3]>, max_delta_e: f64) -> Palette {
        let names: Vec<String> = colors.keys().cloned().collect();
        let linear: Vec<[f64; 3]> = colors.values().map(|c| srgb8_to_linear(*c)).collect();
        let lab = linear.iter().map(|c| linear_to_lab(*c)).collect();
        let mut palette = Palette {
            names,
            linear,
            lab,
            max_delta_e,
            lut: Vec::new(),
        };
        palette.lut = palette.build_lut();
        palette
    }

    /// The palette as a camera sees it under a light of another colour: every colour's
    /// linear RGB times `gains` per channel (a von Kries diagonal, [`super::white_balance`]),
    /// with its own lookup table.
    pub fn under_light(&self, gains: [f64; 3]) -> Palette {
        let linear: Vec<[f64; 3]> = self
            .linear
            .iter()
            .map(|c| [c[0] * gains[0], c[1] * gains[1], c[2] * gains[2]])
            .collect();
        let mut palette = Palette {
            names: self.names.clone(),
            lab: linear.iter().map(|c| linear_to_lab(*c)).collect(),
            linear,
            max_delta_e: self.max_delta_e,
            lut: Vec::new(),
        };
        palette.lut = palette.build_lut();
        palette
    }

    /// The linear RGB of colour `class` (`None` for [`NO_COLOR`]).
    pub fn linear(&self, class: ColorClass) -> Option<[f64; 3]> {
        self.linear.get(usize::from(class)).copied()
    }

    /// Colour names, in class order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The name of `class`, or `None` for [`NO_COLOR`].
    pub fn name(&self, class: ColorClass) -> Option<&str> {
        self.names.get(usize::from(class)).map(String::as_str)
    }

    /// The class of an sRGB pixel through the lookup table.
    #[inline]
    pub fn classify_pixel(&self, rgb: [u8; 3]) -> ColorClass {
        let shift = 8 - LUT_BITS;
        let i = (usize::from(rgb[0] >> shift) * LUT_SIDE + usize::from(rgb[1] >> shift)) * LUT_SIDE
            + usize::from(rgb[2] >> shift);
        self.lut[i].0
    }

    /// The nearest palette colour of a linear-RGB colour and its scaled ΔE, exactly (no table).
    pub fn nearest(&self, linear: [f64; 3]) -> (ColorClass, f64) {
        let mut best = (NO_COLOR, f64::INFINITY);
        for (k, p) in self.linear.iter().enumerate() {
            let e = delta_e(lab_of(linear), linear_to_lab(scaled_towards(linear, *p)));
            if e < best.1 {
                best = (k as ColorClass, e);
            }
        }
        best
    }

    /// The scaled ΔE of a linear-RGB colour against palette colour `class` (infinite for
    /// [`NO_COLOR`]).
    pub fn delta_e_to(&self, linear: [f64; 3], class: ColorClass) -> f64 {
        let k = usize::from(class);
        match (self.linear.get(k), self.lab.get(k)) {
            (Some(p), Some(_)) => {
                delta_e(lab_of(linear), linear_to_lab(scaled_towards(linear, *p)))
            }
            _ => f64::INFINITY,
        }
    }

    /// The nearest palette colour, if within `max_delta_e`.
    pub fn name_of(&self, linear: [f64; 3]) -> Option<(ColorClass, f64)> {
        let (class, e) = self.nearest(linear);
        (e <= self.max_delta_e).then_some((class, e))
    }

    fn build_lut(&self) -> Vec<(ColorClass, u8)> {
        let half = 1u32 << (7 - LUT_BITS);
        let mut lut = Vec::with_capacity(LUT_SIDE * LUT_SIDE * LUT_SIDE);
        for r in 0..LUT_SIDE as u32 {
            for g in 0..LUT_SIDE as u32 {
                for b in 0..LUT_SIDE as u32 {
                    let centre = |c: u32| ((c << (8 - LUT_BITS)) + half) as u8;
                    let linear = srgb8_to_linear([centre(r), centre(g), centre(b)]);
                    let (class, e) = self.nearest(linear);
                    let class = if e <= self.max_delta_e {
                        class
                    } else {
                        NO_COLOR
                    };
                    lut.push((class, e.min(255.0) as u8));
                }
            }
        }
        lut
    }
}

/// A linear channel at or above this counts as clipped (sRGB 247 and up: the top cell of the
/// 5-bit lookup table, 248-255, and JPEG ringing near full scale).
pub const CLIPPED: f64 = 0.93;

/// What palette colour `target` looks like at the brightness that fits pixel `c` best (see the
/// module doc): `s · target` clipped at 1, `s` fitted on `c`'s unclipped channels and large
/// enough to clip the channels `c` clips.
fn scaled_towards(c: [f64; 3], target: [f64; 3]) -> [f64; 3] {
    let unclipped: Vec<usize> = (0..3).filter(|&k| c[k] < CLIPPED).collect();
    let channels: Vec<usize> = if unclipped.is_empty() {
        vec![0, 1, 2]
    } else {
        unclipped
    };
    let tt: f64 = channels.iter().map(|&k| target[k] * target[k]).sum();
    if tt <= 0.0 {
        return target;
    }
    let ct: f64 = channels.iter().map(|&k| c[k] * target[k]).sum();
    // A clipped channel says only that the light reached full scale there: the brightness must
    // be at least what brings `target`'s channel to it. (Fitted on a small unclipped channel
    // alone, the blue of a yellow whose red and green clip, the scale would follow that
    // channel's last digit.)
    let reaches_clip = (0..3)
        .filter(|&k| c[k] >= CLIPPED && !channels.contains(&k))
        .map(|k| CLIPPED / target[k].max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max);
    let s = (ct / tt)
        .max(reaches_clip)
        .clamp(1.0 / MAX_SCALE, 1.0 / MIN_SCALE);
    target.map(|t| (t * s).min(1.0))
}

/// CIELAB of a linear colour.
fn lab_of(c: [f64; 3]) -> [f64; 3] {
    linear_to_lab(c)
}

/// One 8-bit sRGB channel to linear light (IEC 61966-2-1).
pub fn srgb_to_linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// An 8-bit sRGB colour to linear RGB.
pub fn srgb8_to_linear(rgb: [u8; 3]) -> [f64; 3] {
    rgb.map(srgb_to_linear)
}

/// Linear RGB (sRGB primaries) to CIELAB under D65.
pub fn linear_to_lab(c: [f64; 3]) -> [f64; 3] {
    let x = 0.4124 * c[0] + 0.3576 * c[1] + 0.1805 * c[2];
    let y = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    let z = 0.0193 * c[0] + 0.1192 * c[1] + 0.9505 * c[2];
    let f = |t: f64| {
        if t > 216.0 / 24389.0 {
            t.cbrt()
        } else {
            (24389.0 / 27.0 * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x / 0.95047), f(y), f(z / 1.08883));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// CIE76 colour difference.
pub fn delta_e(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::catalog::Catalog;

    fn palette() -> Palette {
        Palette::new(&Catalog::embedded().palette, 18.0)
    }

    fn name(p: &Palette, rgb: [u8; 3]) -> Option<&str> {
        p.name(p.classify_pixel(rgb))
    }

    #[test]
    fn every_palette_colour_names_itself_darker_brighter_and_white_balanced() {
        let p = palette();
        for (name_expected, rgb) in &Catalog::embedded().palette {
            let lin = srgb8_to_linear(*rgb);
            for gains in [
                [1.0, 1.0, 1.0],
                [0.7, 0.7, 0.7],
                [1.2, 1.2, 1.2],
                [1.1, 1.0, 0.9],
            ] {
                let shifted = [lin[0] * gains[0], lin[1] * gains[1], lin[2] * gains[2]];
                let (class, e) = p.nearest(shifted);
                assert_eq!(p.name(class), Some(name_expected.as_str()), "{gains:?}");
                assert!(e < 18.0, "{name_expected} {gains:?}: {e}");
            }
        }
    }

    #[test]
    fn white_and_black_stay_apart_and_grey_plastic_is_no_brick_colour() {
        let p = palette();
        assert_eq!(name(&p, [240, 240, 235]), Some("white"));
        assert_eq!(name(&p, [27, 42, 52]), Some("black"));
        // The synth renderer's own colours (not the catalog's) still name the right colour.
        assert_eq!(name(&p, [200, 30, 35]), Some("red"));
        assert_eq!(name(&p, [20, 80, 190]), Some("blue"));
        assert_eq!(name(&p, [240, 120, 20]), Some("orange"));
        // Over-exposed: a yellow and an orange face with the red channel clipped.
        assert_eq!(name(&p, [255, 255, 26]), Some("yellow"));
        // Red and green clipped, the blue in the table's cell of 8..15 (yellow 241/193/11
        // exposed 30 % brighter).
        assert_eq!(name(&p, [255, 251, 14]), Some("yellow"));
        assert_eq!(name(&p, [250, 250, 9]), Some("yellow"));
        assert_eq!(name(&p, [255, 156, 26]), Some("orange"));
        // Wood is no palette colour.
        assert_eq!(name(&p, [175, 145, 105]), None);
    }

    #[test]
    fn the_table_agrees_with_the_exact_nearest_colour_on_cell_centres() {
        let p = palette();
        for rgb in [[204, 20, 44], [4, 84, 164], [252, 196, 12], [164, 204, 28]] {
            let exact = p.name_of(srgb8_to_linear(rgb)).map(|(c, _)| c);
            assert_eq!(
                Some(p.classify_pixel(rgb)),
                exact.or(Some(NO_COLOR)),
                "{rgb:?}"
            );
        }
    }
}
