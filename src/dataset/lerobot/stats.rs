//! The statistics LeRobot keeps per feature (`meta/stats.json` for the dataset, the
//! `stats/<feature>/<stat>` columns of `meta/episodes/` per episode): `min`, `max`, `mean`, `std`
//! (population), `count` and the quantiles `q01`, `q10`, `q50`, `q90`, `q99`, per dimension
//! for vectors and scalars, per channel for images.
//!
//! Vectors and scalars follow LeRobot's `compute_episode_stats`: exact min, max, mean and std
//! over the episode's frames, quantiles from its 5000-bin histogram between min and max with
//! linear interpolation inside a bin (with fewer than two frames every quantile is the mean).
//! Images are counted over every pixel of every frame of the episode (LeRobot samples up to 100
//! frames and downsamples them; this writer has all of them at hand), from one histogram per
//! channel, so their quantiles are exact (the smallest value whose cumulative share reaches q);
//! colour is scaled to [0, 1] (÷255), depth stays in millimetres (LeRobot's depth maps keep
//! their unit); `count` is the number of frames, as LeRobot counts images. The dataset's
//! statistics aggregate the episodes' as LeRobot's `aggregate_stats` does: min of mins, max of
//! maxes, count-weighted mean, pooled variance, and for quantiles the smallest of the
//! episodes' at or below q50 and the largest above.

/// The quantiles LeRobot keeps, with their names.
pub const QUANTILES: [(f64, &str); 5] = [
    (0.01, "q01"),
    (0.10, "q10"),
    (0.50, "q50"),
    (0.90, "q90"),
    (0.99, "q99"),
];

/// Bins of LeRobot's quantile histogram.
const QUANTILE_BINS: usize = 5000;

/// One feature's statistics, one value per dimension (or channel).
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    pub count: u64,
    /// In the order of [`QUANTILES`], each one value per dimension.
    pub quantiles: [Vec<f64>; 5],
}

impl Stats {
    /// The statistics of `rows` (one vector per frame, all of one length) as LeRobot computes
    /// them for a vector feature; `None` with no rows.
    pub fn of_rows(rows: &[Vec<f64>]) -> Option<Stats> {
        let dims = rows.first()?.len();
        let columns: Vec<Vec<f64>> = (0..dims)
            .map(|d| rows.iter().map(|r| r[d]).collect())
            .collect();
        let per: Vec<ColumnStats> = columns.iter().map(|c| column_stats(c)).collect();
        Some(Stats {
            min: per.iter().map(|c| c.min).collect(),
            max: per.iter().map(|c| c.max).collect(),
            mean: per.iter().map(|c| c.mean).collect(),
            std: per.iter().map(|c| c.std).collect(),
            count: rows.len() as u64,
            quantiles: std::array::from_fn(|i| per.iter().map(|c| c.quantiles[i]).collect()),
        })
    }

    /// Statistics of the episodes `parts` together (see the module doc); `None` with none.
    pub fn aggregate(parts: &[&Stats]) -> Option<Stats> {
        let first = parts.first()?;
        let dims = first.mean.len();
        let total: u64 = parts.iter().map(|p| p.count).sum();
        let n = total.max(1) as f64;
        let fold = |f: fn(&Stats) -> &Vec<f64>, pick: fn(f64, f64) -> f64| -> Vec<f64> {
            (0..dims)
                .map(|d| {
                    parts
                        .iter()
                        .map(|p| f(p)[d])
                        .reduce(pick)
                        .unwrap_or(f64::NAN)
                })
                .collect()
        };
        let mean: Vec<f64> = (0..dims)
            .map(|d| {
                parts
                    .iter()
                    .map(|p| p.mean[d] * p.count as f64)
                    .sum::<f64>()
                    / n
            })
            .collect();
        let std = (0..dims)
            .map(|d| {
                let var = parts
                    .iter()
                    .map(|p| (p.std[d].powi(2) + (p.mean[d] - mean[d]).powi(2)) * p.count as f64)
                    .sum::<f64>()
                    / n;
                var.sqrt()
            })
            .collect();
        let quantiles = std::array::from_fn(|i| {
            let lower = QUANTILES[i].0 <= 0.5;
            (0..dims)
                .map(|d| {
                    let values = parts.iter().map(|p| p.quantiles[i][d]);
                    if lower {
                        values.fold(f64::INFINITY, f64::min)
                    } else {
                        values.fold(f64::NEG_INFINITY, f64::max)
                    }
                })
                .collect()
        });
        Some(Stats {
            min: fold(|s| &s.min, f64::min),
            max: fold(|s| &s.max, f64::max),
            mean,
            std,
            count: total,
            quantiles,
        })
    }
}

struct ColumnStats {
    min: f64,
    max: f64,
    mean: f64,
    std: f64,
    quantiles: [f64; 5],
}

/// One dimension, as LeRobot's `get_feature_stats` computes it.
fn column_stats(values: &[f64]) -> ColumnStats {
    let n = values.len() as f64;
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mean = values.iter().sum::<f64>() / n;
    let mean_sq = values.iter().map(|v| v * v).sum::<f64>() / n;
    let std = (mean_sq - mean * mean).max(0.0).sqrt();
    let quantiles = if values.len() < 2 {
        [mean; 5]
    } else {
        histogram_quantiles(values, min, max)
    };
    ColumnStats {
        min,
        max,
        mean,
        std,
        quantiles,
    }
}

/// LeRobot's `RunningQuantileStats` quantiles of one batch: a histogram of
/// [`QUANTILE_BINS`] bins from `min - 1e-10` to `max + 1e-10`, and for each q the bin where the
/// cumulative count reaches `q · n`, interpolated linearly inside it.
fn histogram_quantiles(values: &[f64], min: f64, max: f64) -> [f64; 5] {
    let lo = min - 1e-10;
    let hi = max + 1e-10;
    let width = (hi - lo) / QUANTILE_BINS as f64;
    let edge = |i: usize| lo + (hi - lo) * i as f64 / QUANTILE_BINS as f64;
    let mut hist = vec![0u64; QUANTILE_BINS];
    for &v in values {
        let bin = (((v - lo) / width).floor() as usize).min(QUANTILE_BINS - 1);
        hist[bin] += 1;
    }
    let mut cumsum = hist;
    for i in 1..cumsum.len() {
        cumsum[i] += cumsum[i - 1];
    }
    let n = values.len() as f64;
    QUANTILES.map(|(q, _)| {
        let target = q * n;
        let idx = cumsum.partition_point(|&c| (c as f64) < target);
        if idx == 0 {
            return edge(0);
        }
        if idx >= cumsum.len() {
            return edge(QUANTILE_BINS);
        }
        let before = cumsum[idx - 1] as f64;
        let in_bin = cumsum[idx] as f64 - before;
        if in_bin == 0.0 {
            return edge(idx);
        }
        edge(idx) + (target - before) / in_bin * (edge(idx + 1) - edge(idx))
    })
}

/// Per-channel histograms of an image feature's pixel values over an episode.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelHistograms {
    /// One histogram per channel, indexed by the raw value (256 for colour, 65536 for depth).
    pub bins: Vec<Vec<u64>>,
    pub frames: u64,
    /// What a raw value is divided by in the statistics (255 for colour, 1 for depth).
    pub scale: f64,
}

impl ChannelHistograms {
    pub fn new(channels: usize, levels: usize, scale: f64) -> ChannelHistograms {
        ChannelHistograms {
            bins: vec![vec![0; levels]; channels],
            frames: 0,
            scale,
        }
    }

    /// Counts one frame's interleaved samples (`channels` per pixel).
    pub fn add_frame<T: Copy + Into<usize>>(&mut self, samples: &[T]) {
        let channels = self.bins.len();
        for px in samples.chunks_exact(channels) {
            for (c, &v) in px.iter().enumerate() {
                let v: usize = v.into();
                if let Some(slot) = self.bins[c].get_mut(v) {
                    *slot += 1;
                }
            }
        }
        self.frames += 1;
    }

    /// Adds another episode part's counts (same channels and levels).
    pub fn merge(&mut self, other: &ChannelHistograms) {
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self.frames += other.frames;
    }

    /// The statistics (see the module doc); `None` before any frame.
    pub fn stats(&self) -> Option<Stats> {
        if self.frames == 0 {
            return None;
        }
        let per: Vec<ColumnStats> = self
            .bins
            .iter()
            .map(|h| histogram_column(h, self.scale))
            .collect();
        Some(Stats {
            min: per.iter().map(|c| c.min).collect(),
            max: per.iter().map(|c| c.max).collect(),
            mean: per.iter().map(|c| c.mean).collect(),
            std: per.iter().map(|c| c.std).collect(),
            count: self.frames,
            quantiles: std::array::from_fn(|i| per.iter().map(|c| c.quantiles[i]).collect()),
        })
    }
}

/// One channel's statistics from its histogram of raw values.
fn histogram_column(hist: &[u64], scale: f64) -> ColumnStats {
    let n: u64 = hist.iter().sum();
    let nf = n.max(1) as f64;
    let min = hist.iter().position(|&c| c > 0).unwrap_or(0) as f64 / scale;
    let max = hist.iter().rposition(|&c| c > 0).unwrap_or(0) as f64 / scale;
    let sum: f64 = hist
        .iter()
        .enumerate()
        .map(|(v, &c)| v as f64 / scale * c as f64)
        .sum();
    let sum_sq: f64 = hist
        .iter()
        .enumerate()
        .map(|(v, &c)| (v as f64 / scale).powi(2) * c as f64)
        .sum();
    let mean = sum / nf;
    let std = (sum_sq / nf - mean * mean).max(0.0).sqrt();
    let quantiles = QUANTILES.map(|(q, _)| {
        let target = q * n as f64;
        let mut cum = 0u64;
        for (v, &c) in hist.iter().enumerate() {
            cum += c;
            if c > 0 && cum as f64 >= target {
                return v as f64 / scale;
            }
        }
        max
    });
    ColumnStats {
        min,
        max,
        mean,
        std,
        quantiles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_stats_are_exact_and_quantiles_lie_in_the_range() {
        let rows: Vec<Vec<f64>> = (0..101).map(|i| vec![i as f64, 2.0]).collect();
        let s = Stats::of_rows(&rows).expect("rows");
        assert_eq!(s.min, [0.0, 2.0]);
        assert_eq!(s.max, [100.0, 2.0]);
        assert_eq!(s.mean, [50.0, 2.0]);
        // Population std of 0..=100: sqrt((101² - 1) / 12).
        assert!((s.std[0] - ((101.0f64 * 101.0 - 1.0) / 12.0).sqrt()).abs() < 1e-9);
        assert!(s.std[1].abs() < 1e-12);
        assert_eq!(s.count, 101);
        // The histogram quantile of 0..=100 at q is about q·100 (within a bin).
        for (i, (q, _)) in QUANTILES.iter().enumerate() {
            assert!(
                (s.quantiles[i][0] - q * 101.0).abs() < 1.0,
                "{q}: {:?}",
                s.quantiles[i]
            );
            assert!((s.quantiles[i][1] - 2.0).abs() < 1e-9);
        }
    }

    #[test]
    fn one_frame_has_its_values_as_every_quantile_and_no_spread() {
        let s = Stats::of_rows(&[vec![3.0]]).expect("row");
        assert_eq!(
            (s.min[0], s.max[0], s.mean[0], s.std[0]),
            (3.0, 3.0, 3.0, 0.0)
        );
        assert!(s.quantiles.iter().all(|q| q[0] == 3.0));
        assert!(Stats::of_rows(&[]).is_none());
    }

    #[test]
    fn aggregating_episodes_equals_the_stats_of_all_their_frames() {
        let a: Vec<Vec<f64>> = (0..10).map(|i| vec![i as f64]).collect();
        let b: Vec<Vec<f64>> = (0..30).map(|i| vec![(i * i) as f64 / 7.0]).collect();
        let all: Vec<Vec<f64>> = a.iter().chain(&b).cloned().collect();
        let (sa, sb, sall) = (
            Stats::of_rows(&a).expect("a"),
            Stats::of_rows(&b).expect("b"),
            Stats::of_rows(&all).expect("all"),
        );
        let agg = Stats::aggregate(&[&sa, &sb]).expect("parts");
        assert_eq!(agg.count, 40);
        assert_eq!((agg.min[0], agg.max[0]), (sall.min[0], sall.max[0]));
        assert!((agg.mean[0] - sall.mean[0]).abs() < 1e-9);
        assert!((agg.std[0] - sall.std[0]).abs() < 1e-9);
        assert_eq!(
            agg.quantiles[0][0],
            sa.quantiles[0][0].min(sb.quantiles[0][0])
        );
        assert_eq!(
            agg.quantiles[4][0],
            sa.quantiles[4][0].max(sb.quantiles[4][0])
        );
    }

    #[test]
    fn channel_histograms_give_per_channel_stats_scaled() {
        let mut h = ChannelHistograms::new(3, 256, 255.0);
        // Two 2-pixel frames: red 0 and 255, green always 51, blue 0..3.
        h.add_frame(&[0u8, 51, 0, 255, 51, 1]);
        h.add_frame(&[0u8, 51, 2, 255, 51, 3]);
        let s = h.stats().expect("frames");
        assert_eq!(s.count, 2);
        assert_eq!(s.min, [0.0, 0.2, 0.0]);
        assert_eq!(s.max, [1.0, 0.2, 3.0 / 255.0]);
        assert!((s.mean[0] - 0.5).abs() < 1e-12 && (s.std[0] - 0.5).abs() < 1e-12);
        assert!(s.std[1].abs() < 1e-12);
        // Blue 0,1,2,3: q50 is the smallest value with half the pixels at or below it.
        assert_eq!(s.quantiles[2][2], 1.0 / 255.0);
        assert_eq!(s.quantiles[4][2], 3.0 / 255.0);
        let mut depth = ChannelHistograms::new(1, 65536, 1.0);
        depth.add_frame(&[0u16, 1000, 65535]);
        let d = depth.stats().expect("frame");
        assert_eq!((d.min[0], d.max[0]), (0.0, 65535.0));
    }
}
