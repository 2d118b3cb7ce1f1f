//! The reference system's asynchronous schedule (`--frozen`): one observation of the pick area
//! serves every later query, with the bricks already picked left out.
//!
//! The reference system looks at the pick area once, keeps what it saw, and answers each later
//! "which red 2x4 next?" from that memory while the arm works, instead of perceiving before
//! every step. A [`FrozenScene`] is that memory: the bricks of the first observation, from the
//! fused tracks of its window ([`FrozenScene::from_fused`]) or from one frame's detections
//! ([`FrozenScene::from_detections`]). [`FrozenScene::answer`] returns the bricks a [`Query`]
//! selects that are not picked yet, where a brick counts as picked once a track at its position
//! has become carried after the observation (the tracker's [`Pick`]s): the same track, or one
//! whose pick position is within [`FrozenOptions::gate_m`] of the brick horizontally and within
//! [`FrozenOptions::vertical_gate_m`] vertically. The vertical gate is half a layer, so picking
//! the top brick of a stack does not mark the one below it as picked.
//!
//! This module owns the scene and the picked test; it does no I/O.

use nalgebra::Isometry3;

use super::detection::Detection;
use super::query::Query;
use super::track::{FusedPose, Pick, TrackState};
use crate::model::Catalog;
use crate::pipeline::PerceptionSettings;

/// How near a pick must be to a remembered brick to count as its pick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrozenOptions {
    /// Largest horizontal (base x, y) distance (m) between a brick and a pick position.
    pub gate_m: f64,
    /// Largest vertical (base z) distance (m) between a brick and a pick position.
    pub vertical_gate_m: f64,
}

impl Default for FrozenOptions {
    /// The shipped pipelines' track gate (25 mm) and half the embedded catalog's layer.
    fn default() -> Self {
        FrozenOptions {
            gate_m: 0.025,
            vertical_gate_m: 0.5 * 0.0192,
        }
    }
}

impl FrozenOptions {
    /// The tracker's gate (`perception.track_gate_m`) and half the catalog's layer height.
    pub fn from_settings(settings: &PerceptionSettings, catalog: &Catalog) -> FrozenOptions {
        FrozenOptions {
            gate_m: settings.track_gate_m,
            vertical_gate_m: 0.5 * catalog.layer_height_m,
        }
    }
}

/// One brick as the observation saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrozenBrick {
    /// Its track, when the scene was built from tracks.
    pub track_id: Option<u64>,
    pub color: String,
    pub brick_type: String,
    pub region: String,
    /// Body-centre pose in the base frame.
    pub base_pose: Isometry3<f64>,
    /// When it was observed (ns): the fused window's start, or the detection's stamp.
    pub observed_ns: i64,
}

/// The bricks of one observation; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct FrozenScene {
    bricks: Vec<FrozenBrick>,
    options: FrozenOptions,
}

impl FrozenScene {
    /// The scene of fused windows: for each track its earliest window that is not carried (a
    /// brick in the gripper is not in the pick area), by track id. Pass the windows of the first
    /// observation (those drained so far and [`crate::perception::Tracker::fused_open`]).
    pub fn from_fused<'a>(
        windows: impl IntoIterator<Item = &'a FusedPose>,
        options: FrozenOptions,
    ) -> FrozenScene {
        let mut earliest: std::collections::BTreeMap<u64, &FusedPose> = Default::default();
        for w in windows {
            if w.state == TrackState::Carried {
                continue;
            }
            let slot = earliest.entry(w.track_id).or_insert(w);
            if w.window_start_ns < slot.window_start_ns {
                *slot = w;
            }
        }
        let bricks = earliest
            .into_values()
            .map(|w| FrozenBrick {
                track_id: Some(w.track_id),
                color: w.color.clone(),
                brick_type: w.brick_type.clone(),
                region: w.region.clone(),
                base_pose: w.base_pose,
                observed_ns: w.window_start_ns,
            })
            .collect();
        FrozenScene { bricks, options }
    }

    /// The scene of one frame's detections: those with a base pose that are not held, in
    /// their order.
    pub fn from_detections(detections: &[Detection], options: FrozenOptions) -> FrozenScene {
        let bricks = detections
            .iter()
            .filter(|d| d.gripper != super::detection::GripperRelation::Held)
            .filter_map(|d| {
                Some(FrozenBrick {
                    track_id: None,
                    color: d.color.clone(),
                    brick_type: d.brick_type.clone(),
                    region: d.region.clone(),
                    base_pose: d.base_pose?,
                    observed_ns: d.stamp_ns,
                })
            })
            .collect();
        FrozenScene { bricks, options }
    }

    /// Every remembered brick.
    pub fn bricks(&self) -> &[FrozenBrick] {
        &self.bricks
    }

    /// Whether `brick` has been picked: a pick after its observation, of its track or at its
    /// position (within the gates).
    pub fn is_picked(&self, brick: &FrozenBrick, picks: &[Pick]) -> bool {
        let at = brick.base_pose.translation.vector;
        picks
            .iter()
            .filter(|p| p.stamp_ns >= brick.observed_ns)
            .any(|p| {
                let d = p.position_in_base - at;
                brick.track_id == Some(p.track_id)
                    || (d.xy().norm() <= self.options.gate_m
                        && d.z.abs() <= self.options.vertical_gate_m)
            })
    }

    /// The remembered bricks `query` selects that are not picked, in the scene's order.
    pub fn answer(&self, query: &Query, picks: &[Pick]) -> Vec<&FrozenBrick> {
        self.bricks
            .iter()
            .filter(|b| query.matches_brick(&b.color, &b.brick_type, &b.region))
            .filter(|b| !self.is_picked(b, picks))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pose::yaw_pose;
    use nalgebra::Vector3;

    fn window(track_id: u64, color: &str, at: [f64; 3], start_ns: i64) -> FusedPose {
        FusedPose {
            track_id,
            color: color.to_string(),
            brick_type: "brick_4x2".to_string(),
            region: "pick_plate".to_string(),
            state: TrackState::Resting,
            window_start_ns: start_ns,
            window_end_ns: start_ns + 1_000,
            observations: 10,
            base_pose: yaw_pose(at, 0.0),
            camera_pose: Isometry3::identity(),
            brick_in_tcp: None,
            translation_spread_m: 0.001,
            rotation_spread_deg: 1.0,
            mean_inlier_fraction: 0.9,
            mean_visible_fraction: 0.9,
        }
    }

    fn pick(track_id: u64, at: [f64; 3], stamp_ns: i64) -> Pick {
        Pick {
            track_id,
            color: "red".to_string(),
            brick_type: "brick_4x2".to_string(),
            stamp_ns,
            position_in_base: Vector3::from(at),
        }
    }

    fn query(text: &str) -> Query {
        Query::parse(text, Catalog::embedded()).unwrap()
    }

    fn tracks(bricks: &[&FrozenBrick]) -> Vec<Option<u64>> {
        bricks.iter().map(|b| b.track_id).collect()
    }

    #[test]
    fn a_scene_keeps_each_tracks_first_window_that_is_not_carried() {
        let mut carried = window(1, "red", [0.0, 0.0, 0.1], 0);
        carried.state = TrackState::Carried;
        let windows = [
            window(2, "blue", [0.2, 0.0, 0.01], 5_000),
            window(2, "blue", [0.3, 0.0, 0.01], 1_000),
            carried,
            window(3, "red", [0.1, 0.0, 0.01], 0),
        ];
        let scene = FrozenScene::from_fused(&windows, FrozenOptions::default());
        let ids: Vec<Option<u64>> = scene.bricks().iter().map(|b| b.track_id).collect();
        assert_eq!(ids, [Some(2), Some(3)]);
        assert_eq!(scene.bricks()[0].observed_ns, 1_000);
        assert_eq!(scene.bricks()[0].base_pose.translation.x, 0.3);
    }

    #[test]
    fn answers_leave_out_bricks_picked_by_track_or_position() {
        let windows = [
            window(1, "red", [0.10, 0.0, 0.0096], 0),
            window(2, "red", [0.20, 0.0, 0.0096], 0),
            window(3, "red", [0.30, 0.0, 0.0096], 0),
            window(4, "blue", [0.40, 0.0, 0.0096], 0),
        ];
        let scene = FrozenScene::from_fused(&windows, FrozenOptions::default());
        let q = query("red 2x4 on pick_plate");
        assert_eq!(tracks(&scene.answer(&q, &[])), [Some(1), Some(2), Some(3)]);
        // Track 1 picked by its own track; brick 2 by another track 20 mm away (its track was
        // lost and found again); a pick 30 mm from brick 3 is not brick 3's.
        let picks = [
            pick(1, [0.5, 0.5, 0.5], 10),
            pick(7, [0.22, 0.0, 0.0096], 10),
            pick(8, [0.33, 0.0, 0.0096], 10),
        ];
        assert_eq!(tracks(&scene.answer(&q, &picks)), [Some(3)]);
        assert_eq!(tracks(&scene.answer(&query("blue"), &picks)), [Some(4)]);
        assert!(
            scene
                .answer(&query("red on assembly_plate"), &[])
                .is_empty()
        );
    }

    #[test]
    fn a_pick_before_the_observation_or_from_the_layer_above_is_not_this_bricks() {
        let scene = FrozenScene::from_fused(
            &[window(1, "red", [0.1, 0.0, 0.0096], 1_000)],
            FrozenOptions::default(),
        );
        let q = query("red");
        assert_eq!(
            scene.answer(&q, &[pick(1, [0.1, 0.0, 0.0096], 999)]).len(),
            1
        );
        // The brick stacked on it (one layer, 19.2 mm, up) was picked: not this one.
        assert_eq!(
            scene
                .answer(&q, &[pick(9, [0.1, 0.0, 0.0288], 2_000)])
                .len(),
            1
        );
        assert!(
            scene
                .answer(&q, &[pick(9, [0.1, 0.0, 0.0096], 2_000)])
                .is_empty()
        );
    }

    #[test]
    fn a_scene_from_detections_leaves_out_held_bricks_and_those_without_a_base_pose() {
        use crate::perception::detection::{FitQuality, GripperRelation};
        let detection = |color: &str, base: Option<[f64; 3]>, gripper| Detection {
            stamp_ns: 50,
            frame_index: 0,
            index: 0,
            color: color.to_string(),
            brick_type: "brick_2x2".to_string(),
            color_delta_e: 0.0,
            color_linear: [0.0; 3],
            box_size_m: [0.032, 0.032],
            score: 1.0,
            camera_pose: Isometry3::identity(),
            base_pose: base.map(|p| yaw_pose(p, 0.0)),
            tilt_deg: 0.0,
            bottom_height_m: 0.0,
            fit: FitQuality::default(),
            visible_fraction: 1.0,
            pixels: 100,
            bbox: [0, 0, 1, 1],
            gripper,
            partial: false,
            region: "pick_plate".to_string(),
        };
        let detections = [
            detection("red", Some([0.1, 0.0, 0.01]), GripperRelation::Free),
            detection("blue", None, GripperRelation::Free),
            detection("green", Some([0.2, 0.0, 0.2]), GripperRelation::Held),
            detection("white", Some([0.3, 0.0, 0.01]), GripperRelation::Occluded),
        ];
        let scene = FrozenScene::from_detections(&detections, FrozenOptions::default());
        let colors: Vec<&str> = scene.bricks().iter().map(|b| b.color.as_str()).collect();
        assert_eq!(colors, ["red", "white"]);
        assert_eq!(scene.bricks()[0].observed_ns, 50);
        assert_eq!(scene.bricks()[0].track_id, None);
        let picks = [pick(3, [0.105, 0.0, 0.01], 60)];
        let left = scene.answer(&query("any 2x2"), &picks);
        assert_eq!(left.len(), 1);
        assert_eq!(left[0].color, "white");
    }
}
