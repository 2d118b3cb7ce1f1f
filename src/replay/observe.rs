//! What perception saw over the run, as replay reads it: every accepted detection of the frames
//! replay perceives (`replay.frame_rate_hz` of the camera's frames), reduced to its class, its
//! base pose, tilt, gripper relation and track, with the stamps of the frames perceived. Built
//! by one pass of [`crate::perception::run::perceive`] with the [`Tracker`]; images are not
//! kept, so memory holds one batch of frames plus about 200 bytes per detection.
//!
//! The queries are the evidence replay needs: the bricks resting in an interval (each track's
//! observations fused, as perception fuses a window), and the brick between the fingers.

use std::collections::BTreeMap;

use nalgebra::Isometry3;

use crate::model::Catalog;
use crate::perception::detection::{GripperRelation, yaw_symmetry_order};
use crate::perception::frame::GeometricDetector;
use crate::perception::run::{Context, PerceiveOptions, perceive};
use crate::perception::track::{TrackOptions, Tracker, fuse_poses};
use crate::pipeline::Pipeline;
use crate::progress::Progress;

use super::error::ReplayError;

/// One accepted detection.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub t_ns: i64,
    pub track: Option<u64>,
    pub color: String,
    pub brick_type: String,
    pub region: String,
    pub base_pose: Isometry3<f64>,
    pub tilt_deg: f64,
    pub gripper: GripperRelation,
    pub partial: bool,
    /// Share of the brick's model the view saw.
    pub visible_fraction: f64,
}

/// A view that saw less of a resting brick than this is not fused into its pose: a brick
/// between two others shows only a strip of its sides, which fits the model at two places a
/// stud apart.
const MIN_VISIBLE_FRACTION: f64 = 0.3;

/// A brick as seen over an interval: one track's observations fused.
#[derive(Debug, Clone, PartialEq)]
pub struct SeenBrick {
    pub track: u64,
    pub color: String,
    pub brick_type: String,
    pub region: String,
    pub base_pose: Isometry3<f64>,
    /// Median tilt of the observations (degrees).
    pub tilt_deg: f64,
    pub observations: usize,
    pub last_ns: i64,
}

/// Everything perceived.
#[derive(Debug, Clone, Default)]
pub struct Seen {
    /// Stamps of the frames perceived, in order.
    pub frames: Vec<i64>,
    /// Accepted detections, in frame order.
    pub observations: Vec<Observation>,
    /// Frames perceived / RGB-D pairs of the recording.
    pub pairs: usize,
    pub skipped: u64,
    /// Catalog type of each track (what a partial view of it is).
    types: BTreeMap<u64, String>,
}

/// Every `n`-th frame gives about `rate_hz` frames per second, from the recorded frame stamps.
fn frame_stride(stamps: &[i64], rate_hz: f64) -> u64 {
    if stamps.len() < 2 {
        return 1;
    }
    let span_s = (stamps[stamps.len() - 1] - stamps[0]) as f64 / 1e9;
    let recorded_hz = (stamps.len() - 1) as f64 / span_s.max(1e-9);
    (recorded_hz / rate_hz).round().max(1.0) as u64
}

impl Seen {
    /// Perceives the frames of `ctx` at the pipeline's replay frame rate.
    pub fn perceive(
        ctx: &Context<'_>,
        catalog: &Catalog,
        pipeline: &Pipeline,
        progress: &dyn Progress,
    ) -> Result<Seen, ReplayError> {
        let stamps: Vec<i64> = ctx.rgbd.pairs().iter().map(|p| p.color.stamp_ns).collect();
        let options = PerceiveOptions {
            every: frame_stride(&stamps, pipeline.replay.frame_rate_hz),
            ..PerceiveOptions::default()
        };
        let detector = GeometricDetector::new(catalog, &pipeline.perception);
        let mut tracker =
            Tracker::with_catalog(TrackOptions::from_settings(&pipeline.perception), catalog);
        let mut seen = Seen {
            pairs: stamps.len(),
            ..Seen::default()
        };
        let summary = perceive::<ReplayError>(ctx, &detector, &options, progress, |frame, _| {
            let ids = tracker.update(frame.stamp_ns, &frame.detections, frame.tcp_in_base);
            seen.frames.push(frame.stamp_ns);
            for (d, id) in frame.detections.into_iter().zip(ids) {
                let Some(base_pose) = d.base_pose else {
                    continue;
                };
                let mut brick_type = d.brick_type;
                if let Some(id) = id {
                    if d.partial {
                        if let Some(t) = tracker.brick_type(id) {
                            brick_type = t.to_string();
                        }
                    } else {
                        seen.types.insert(id, brick_type.clone());
                    }
                }
                seen.observations.push(Observation {
                    t_ns: frame.stamp_ns,
                    track: id,
                    color: d.color,
                    brick_type,
                    region: d.region,
                    base_pose,
                    tilt_deg: d.tilt_deg,
                    gripper: d.gripper,
                    partial: d.partial,
                    visible_fraction: d.visible_fraction,
                });
            }
            tracker.drain_closed();
            Ok(())
        })?;
        seen.skipped = summary.skipped;
        Ok(seen)
    }

    /// Frames perceived in `[from, to]`.
    pub fn frames_between(&self, from_ns: i64, to_ns: i64) -> usize {
        let a = self.frames.partition_point(|&t| t < from_ns);
        let b = self.frames.partition_point(|&t| t <= to_ns);
        b.saturating_sub(a)
    }

    fn observations_between(&self, from_ns: i64, to_ns: i64) -> &[Observation] {
        let a = self.observations.partition_point(|o| o.t_ns < from_ns);
        let b = self.observations.partition_point(|o| o.t_ns <= to_ns);
        &self.observations[a..b.max(a)]
    }

    /// The bricks resting (not held, whole views) in `[from, to]`, one per track, fused;
    /// `min_share` of the interval's frames must have seen a track for it to count.
    pub fn resting_between(
        &self,
        from_ns: i64,
        to_ns: i64,
        catalog: &Catalog,
        min_share: f64,
    ) -> Vec<SeenBrick> {
        let frames = self.frames_between(from_ns, to_ns).max(1);
        let mut by_track: BTreeMap<u64, Vec<&Observation>> = BTreeMap::new();
        for o in self.observations_between(from_ns, to_ns) {
            if let (Some(id), false, false, true) = (
                o.track,
                o.partial,
                o.gripper == GripperRelation::Held,
                o.visible_fraction >= MIN_VISIBLE_FRACTION,
            ) {
                by_track.entry(id).or_default().push(o);
            }
        }
        by_track
            .into_iter()
            .filter(|(_, obs)| obs.len() as f64 >= min_share * frames as f64)
            .filter_map(|(track, obs)| self.fuse(track, &obs, catalog))
            .collect()
    }

    /// The brick between the fingers in `[from, to]`: the held observations' most frequent
    /// track, its observations in time order.
    pub fn held_between(&self, from_ns: i64, to_ns: i64) -> Vec<&Observation> {
        let held: Vec<&Observation> = self
            .observations_between(from_ns, to_ns)
            .iter()
            .filter(|o| o.gripper == GripperRelation::Held)
            .collect();
        let mut counts: BTreeMap<Option<u64>, usize> = BTreeMap::new();
        for o in &held {
            *counts.entry(o.track).or_default() += 1;
        }
        let Some(best) = counts
            .iter()
            .max_by_key(|(_, n)| **n)
            .map(|(track, _)| *track)
        else {
            return Vec::new();
        };
        held.into_iter().filter(|o| o.track == best).collect()
    }

    /// The type a track was seen as whole.
    pub fn track_type(&self, track: u64) -> Option<&str> {
        self.types.get(&track).map(String::as_str)
    }

    fn fuse(&self, track: u64, obs: &[&Observation], catalog: &Catalog) -> Option<SeenBrick> {
        let first = obs.first()?;
        let order = catalog
            .get(&first.brick_type)
            .map_or(1, |t| yaw_symmetry_order(t.studs));
        let fused = fuse_poses(obs.iter().map(|o| &o.base_pose), order)?;
        let mut regions: BTreeMap<&str, usize> = BTreeMap::new();
        for o in obs {
            *regions.entry(o.region.as_str()).or_default() += 1;
        }
        let region = regions
            .iter()
            .max_by_key(|(_, n)| **n)
            .map_or("", |(r, _)| *r);
        let tilt = crate::perception::detection::median(obs.iter().map(|o| o.tilt_deg).collect())
            .unwrap_or(0.0);
        Some(SeenBrick {
            track,
            color: first.color.clone(),
            brick_type: first.brick_type.clone(),
            region: region.to_string(),
            base_pose: fused.pose,
            tilt_deg: tilt,
            observations: obs.len(),
            last_ns: obs.last().map_or(0, |o| o.t_ns),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stride_gives_the_asked_rate() {
        let at_15hz: Vec<i64> = (0..151).map(|i| i * 66_666_667).collect();
        assert_eq!(frame_stride(&at_15hz, 5.0), 3);
        assert_eq!(frame_stride(&at_15hz, 30.0), 1);
        assert_eq!(frame_stride(&[0], 5.0), 1);
    }
}
