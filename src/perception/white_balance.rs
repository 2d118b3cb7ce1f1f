//! The colour of a recording's light, from the bricks it shows.
//!
//! A camera's white balance (or a light that is warmer or cooler than the one the palette was
//! measured under) multiplies each linear channel by its own gain; on a dark face that can
//! carry a colour past its nearest neighbour (a blue side in shade reads black under a warm
//! light). The bricks themselves are the reference: every brick found in the first frames has
//! a known palette colour, and each is seen as `s · g ⊙ c` (its brightness `s`, the light's
//! gains `g`, its palette colour `c`). The gains that fit all of them at once are the light's
//! colour, found by alternating least squares (each brick's `s` with `g` fixed, then `g` with
//! every `s` fixed), with `g` normalised to a geometric mean of 1 (brightness is each brick's
//! own) and drawn towards 1 by a prior worth [`PRIOR_BRICKS`] bricks, so that a channel no
//! brick shows (a scene of red bricks says nothing about blue) stays where it was. Bricks that
//! still fit badly after a first pass (a brick named by the wrong colour) are left out and the
//! fit repeated. The palette is then moved under that light ([`Palette::under_light`]).
//!
//! Hand-written: a von Kries diagonal fitted to known reflectances is a few lines; colour
//! constancy crates estimate the light from image statistics (grey world, grey edge), which a
//! scene of saturated plastic on coloured plates would mislead.

use super::color::{CLIPPED, ColorClass, Palette, delta_e, linear_to_lab};

/// Darker samples (relative luminance, linear; about sRGB 48 grey) are no evidence of the
/// light: a black brick's colour is mostly its gloss and the sensor's noise, and a black that
/// reads bluish would pull the light towards blue.
pub const MIN_LUMINANCE: f64 = 0.03;
/// How many bricks' worth of evidence the prior gains of 1 carry.
pub const PRIOR_BRICKS: f64 = 0.1;
/// Fewest bricks, of at least [`MIN_COLORS`] palette colours, that give an estimate: three
/// colours, because two (a yellow whose red channel clips and a blue that has none) can leave a
/// channel to the normalisation alone.
pub const MIN_BRICKS: usize = 3;
pub const MIN_COLORS: usize = 3;
/// A palette colour measures the ratio of two channels' gains when each holds at least this
/// share of its linear sum (yellow red to green, blue green to blue; a red holds 1 % green and
/// says nothing about green). The gains are estimated only where such pairs link all three
/// channels: a scene of red, green and blue bricks leaves the red gain to the normalisation
/// alone, and its fit wanders (0.89 / 1.11 / 1.01 under a neutral light).
pub const PAIR_SHARE: f64 = 0.15;
/// Gains are limited to this factor either way of 1 (a light further off than that is no
/// white-balance error but a different scene).
pub const MAX_GAIN: f64 = 1.6;
/// A brick whose colour still differs from its fitted prediction by more than this (ΔE) after
/// the first pass is left out of the second.
pub const OUTLIER_DELTA_E: f64 = 15.0;
/// The alternation stops once no gain moves by more than [`CONVERGED`] (it converges
/// linearly, slowly where brightness and light trade off).
const MAX_ITERATIONS: usize = 500;
const CONVERGED: f64 = 1e-6;
/// Gains within this of 1 on every channel leave the palette as it is.
pub const NEGLIGIBLE: f64 = 0.02;

/// One brick's evidence: its palette colour and its mean linear RGB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColorSample {
    pub class: ColorClass,
    pub linear: [f64; 3],
}

impl ColorSample {
    /// Bright enough to say something about the light (see [`MIN_LUMINANCE`]).
    pub fn is_evidence(&self) -> bool {
        let y = 0.2126 * self.linear[0] + 0.7152 * self.linear[1] + 0.0722 * self.linear[2];
        y >= MIN_LUMINANCE && self.linear.iter().all(|v| v.is_finite() && *v >= 0.0)
    }
}

/// The light's gains per linear channel and what they were fitted on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WhiteBalance {
    pub gains: [f64; 3],
    /// Bricks that the fit kept.
    pub bricks: usize,
    /// Distinct palette colours among them.
    pub colors: usize,
}

impl WhiteBalance {
    /// Whether the gains differ from 1 enough to move the palette.
    pub fn matters(&self) -> bool {
        self.gains.iter().any(|g| (g - 1.0).abs() > NEGLIGIBLE)
    }
}

/// The light that fits `samples` of `palette`'s colours best, or `None` when they are too few
/// or of too few colours to tell.
pub fn estimate(samples: &[ColorSample], palette: &Palette) -> Option<WhiteBalance> {
    // (class, observed, palette colour) of every sample that is evidence.
    let known: Vec<(ColorClass, [f64; 3], [f64; 3])> = samples
        .iter()
        .filter(|s| s.is_evidence())
        .filter_map(|s| Some((s.class, s.linear, palette.linear(s.class)?)))
        .collect();
    let first = fit(known
        .iter()
        .map(|(_, o, c)| (*o, *c))
        .collect::<Vec<_>>()
        .as_slice())?;
    let kept: Vec<(ColorClass, [f64; 3], [f64; 3])> = known
        .into_iter()
        .filter(|(_, o, c)| residual(o, c, &first) <= OUTLIER_DELTA_E)
        .collect();
    if !channels_linked(kept.iter().map(|(_, _, c)| c)) {
        return None;
    }
    let pairs: Vec<([f64; 3], [f64; 3])> = kept.iter().map(|(_, o, c)| (*o, *c)).collect();
    let gains = fit(&pairs)?;
    let classes: std::collections::BTreeSet<ColorClass> =
        kept.iter().map(|(class, _, _)| *class).collect();
    (kept.len() >= MIN_BRICKS && classes.len() >= MIN_COLORS).then_some(WhiteBalance {
        gains,
        bricks: kept.len(),
        colors: classes.len(),
    })
}

/// Whether the channel pairs that `colors` measure (see [`PAIR_SHARE`]) link all three
/// channels.
fn channels_linked<'a>(colors: impl Iterator<Item = &'a [f64; 3]>) -> bool {
    let mut linked = [[false; 3]; 3];
    for c in colors {
        let sum: f64 = c.iter().sum();
        if sum <= 0.0 {
            continue;
        }
        for (j, k) in [(0, 1), (1, 2), (0, 2)] {
            if c[j] / sum >= PAIR_SHARE && c[k] / sum >= PAIR_SHARE {
                linked[j][k] = true;
            }
        }
    }
    let pairs = [linked[0][1], linked[1][2], linked[0][2]];
    pairs.iter().filter(|&&p| p).count() >= 2
}

/// Whether palette `after` (under the estimated light) names every sample that `before` named
/// by its class the same: a light that renames the bricks it was fitted to is a wrong one.
pub fn keeps_names(samples: &[ColorSample], before: &Palette, after: &Palette) -> bool {
    samples
        .iter()
        .filter(|s| before.nearest(s.linear).0 == s.class)
        .filter(|s| s.is_evidence())
        .all(|s| after.nearest(s.linear).0 == s.class)
}

/// The gains fitted to (observed, palette) pairs by alternating least squares (module doc).
fn fit(pairs: &[([f64; 3], [f64; 3])]) -> Option<[f64; 3]> {
    if pairs.len() < MIN_BRICKS {
        return None;
    }
    let mut g = [1.0; 3];
    for _ in 0..MAX_ITERATIONS {
        let before = g;
        let scales: Vec<f64> = pairs.iter().map(|(o, c)| brightness(o, c, &g)).collect();
        // The prior's weight in each channel: PRIOR_BRICKS times a typical brick's.
        let typical: f64 = pairs
            .iter()
            .zip(&scales)
            .map(|((_, c), s)| (0..3).map(|k| (s * c[k]).powi(2)).sum::<f64>() / 3.0)
            .sum::<f64>()
            / pairs.len() as f64;
        let prior = PRIOR_BRICKS * typical;
        for k in 0..3 {
            let (mut num, mut den) = (prior, prior);
            for ((o, c), s) in pairs.iter().zip(&scales) {
                if o[k] < CLIPPED {
                    num += s * c[k] * o[k];
                    den += (s * c[k]).powi(2);
                }
            }
            g[k] = if den > 0.0 { num / den } else { 1.0 };
        }
        let mean = (g[0] * g[1] * g[2]).cbrt();
        if !(mean.is_finite() && mean > 0.0) {
            return None;
        }
        g = g.map(|v| (v / mean).clamp(1.0 / MAX_GAIN, MAX_GAIN));
        if (0..3).all(|k| (g[k] - before[k]).abs() < CONVERGED) {
            break;
        }
    }
    Some(g)
}

/// The brightness `s` that brings `g ⊙ c` nearest to `o` over `o`'s unclipped channels.
fn brightness(o: &[f64; 3], c: &[f64; 3], g: &[f64; 3]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for k in (0..3).filter(|&k| o[k] < CLIPPED) {
        num += g[k] * c[k] * o[k];
        den += (g[k] * c[k]).powi(2);
    }
    if den > 0.0 { num / den } else { 1.0 }
}

/// ΔE between `o` and its prediction `s · g ⊙ c` (clipped at full scale).
fn residual(o: &[f64; 3], c: &[f64; 3], g: &[f64; 3]) -> f64 {
    let s = brightness(o, c, g);
    let predicted = [0, 1, 2].map(|k| (s * g[k] * c[k]).min(1.0));
    delta_e(linear_to_lab(*o), linear_to_lab(predicted))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::catalog::Catalog;

    fn palette() -> Palette {
        Palette::new(&Catalog::embedded().palette, 18.0)
    }

    fn class(p: &Palette, name: &str) -> ColorClass {
        p.names().iter().position(|n| n == name).unwrap() as ColorClass
    }

    /// `name` at brightness `s` under `gains`.
    fn seen(p: &Palette, name: &str, s: f64, gains: [f64; 3]) -> ColorSample {
        let c = p.linear(class(p, name)).unwrap();
        ColorSample {
            class: class(p, name),
            linear: [0, 1, 2].map(|k| (s * gains[k] * c[k]).min(1.0)),
        }
    }

    #[test]
    fn a_warm_light_is_found_from_bricks_of_several_colours_at_several_brightnesses() {
        let p = palette();
        let light = [1.25, 1.0, 0.75];
        let samples: Vec<ColorSample> = [
            ("red", 0.9),
            ("blue", 0.6),
            ("yellow", 0.8),
            ("green", 1.1),
            ("white", 0.7),
            ("blue", 1.2),
        ]
        .iter()
        .map(|(n, s)| seen(&p, n, *s, light))
        .collect();
        let wb = estimate(&samples, &p).expect("enough bricks");
        assert!(keeps_names(&samples, &p, &p.under_light(wb.gains)));
        let mean = (light[0] * light[1] * light[2]).cbrt();
        for (gain, l) in wb.gains.iter().zip(light) {
            let want = l / mean;
            assert!((gain - want).abs() < 0.05 * want, "{wb:?} vs {want}");
        }
        assert!(wb.matters());
        assert_eq!((wb.bricks, wb.colors), (6, 5));
    }

    #[test]
    fn a_neutral_light_leaves_the_palette_and_a_misnamed_brick_is_left_out() {
        let p = palette();
        let mut samples: Vec<ColorSample> = ["red", "blue", "yellow", "green", "white"]
            .iter()
            .map(|n| seen(&p, n, 0.8, [1.0; 3]))
            .collect();
        // An orange brick named red.
        let mut wrong = seen(&p, "orange", 0.8, [1.0; 3]);
        wrong.class = class(&p, "red");
        samples.push(wrong);
        let wb = estimate(&samples, &p).expect("enough bricks");
        assert!(!wb.matters(), "{wb:?}");
        assert_eq!(wb.bricks, 5);
    }

    #[test]
    fn red_green_and_blue_bricks_alone_do_not_measure_the_red_gain() {
        let p = palette();
        let warm = [1.2, 1.0, 0.8];
        let primaries: Vec<ColorSample> = ["red", "green", "blue", "red", "blue"]
            .iter()
            .map(|n| seen(&p, n, 0.8, warm))
            .collect();
        assert_eq!(estimate(&primaries, &p), None);
        // A yellow links red to green, and the light is found.
        let mut with_yellow = primaries.clone();
        with_yellow.push(seen(&p, "yellow", 0.7, warm));
        let wb = estimate(&with_yellow, &p).expect("red linked through yellow");
        assert!(
            wb.gains[0] > wb.gains[1] && wb.gains[1] > wb.gains[2],
            "{wb:?}"
        );
    }

    #[test]
    fn a_dark_brick_is_no_evidence_of_the_light() {
        let p = palette();
        let black = ColorSample {
            class: class(&p, "black"),
            linear: [0.0, 0.021, 0.057],
        };
        assert!(!black.is_evidence());
        assert!(seen(&p, "blue", 0.6, [1.0; 3]).is_evidence());
        // Three bright colours and a bluish black: the black does not count.
        let mut samples: Vec<ColorSample> = ["red", "yellow", "white"]
            .iter()
            .map(|n| seen(&p, n, 0.8, [1.0; 3]))
            .collect();
        samples.push(black);
        let wb = estimate(&samples, &p).expect("three colours");
        assert_eq!((wb.bricks, wb.colors), (3, 3));
        assert!(!wb.matters(), "{wb:?}");
    }

    #[test]
    fn too_few_bricks_or_one_colour_give_no_estimate() {
        let p = palette();
        let warm = [1.2, 1.0, 0.8];
        let two: Vec<ColorSample> = ["red", "blue"]
            .iter()
            .map(|n| seen(&p, n, 0.8, warm))
            .collect();
        assert_eq!(estimate(&two, &p), None);
        let two_colours: Vec<ColorSample> = ["yellow", "blue", "yellow", "blue"]
            .iter()
            .map(|n| seen(&p, n, 0.8, warm))
            .collect();
        assert_eq!(estimate(&two_colours, &p), None);
        let reds: Vec<ColorSample> = (0..5).map(|_| seen(&p, "red", 0.8, warm)).collect();
        assert_eq!(estimate(&reds, &p), None);
        assert_eq!(estimate(&[], &p), None);
    }

    #[test]
    fn under_the_estimated_light_a_shaded_blue_is_blue_again() {
        let p = palette();
        let warm = [1.3, 1.0, 0.7];
        let shaded_blue = seen(&p, "blue", 0.25, warm);
        let corrected = p.under_light(warm);
        let (c, _) = corrected.nearest(shaded_blue.linear);
        assert_eq!(corrected.name(c), Some("blue"));
        let (c, _) = p.nearest(shaded_blue.linear);
        assert_ne!(
            p.name(c),
            Some("blue"),
            "the uncorrected palette misnames it"
        );
    }
}
