//! Bricks over time: the [`Tracker`] follows each brick across frames, says whether it is
//! resting, carried or placed, and fuses its poses over windows into [`FusedPose`]s.
//!
//! This module owns association, the per-observation [`TrackState`], the fusion windows and the
//! [`Pick`]s (where a track was when it became carried), all on [`Detection`] values; it does no
//! file I/O and reads no clock.
//!
//! **Association.** Only detections with a (rigid) base pose are tracked. A detection may join
//! a live track of the same colour and the same type name (perception names one type per
//! footprint, so the names are canonical) whose last position in the base frame is within
//! [`TrackOptions::gate_m`]. A detection held by the gripper ([`GripperRelation::Held`]), or one
//! considered for a track that is being carried, is also compared in the TCP frame when the
//! frame's TCP pose is given: a carried brick keeps its place relative to the TCP however far the
//! arm moved it between frames. Without a TCP pose, a held detection joins the carried track of
//! its class whatever the distance (one brick is carried at a time). Each frame's pairs are the
//! optimal one-to-one assignment (Hungarian method: the most pairs, then the least summed
//! distance), so two bricks of one class passing each other keep their tracks where a greedy
//! nearest-first choice could swap or drop one. An unmatched detection starts a track; a track
//! not seen for longer than [`TrackOptions::timeout_ns`] ends.
//!
//! **State.** Each observation of a track is [`TrackState::Carried`] when the detection is held,
//! or when the brick moved with the TCP: between the track's anchor observation and this one the
//! TCP moved enough that a brick standing still would have moved at least
//! [`TrackOptions::carry_motion_m`] relative to it, and the brick's displacement in the TCP frame
//! is smaller than its displacement in the base frame (of the two hypotheses, standing still or
//! moving with the TCP, the nearer). While the TCP has not moved that far the previous state is
//! kept; without a TCP pose a brick that is not held is not carried. An observation that is not
//! carried is [`TrackState::Resting`], or [`TrackState::Placed`] once the track has been carried.
//!
//! **Fusion.** A track's observations are fused over windows: a window starts at a track's first
//! observation, when the state changes, and when an observation comes
//! [`TrackOptions::fusion_window_ns`] or more after the window's first. The fused translation is
//! the component-wise median; the fused rotation the normalised sum of the quaternions after each
//! is turned to its symmetric twin (the type's yaw symmetry, [`yaw_symmetry_order`]) closest to the
//! window's first and sign-aligned with it. Every rotation is also aligned to the track's previous
//! one when observed, so that the windows of one track pick the same twin. A closed window is kept
//! only until drained ([`Tracker::drain_closed`]): memory stays flat in the recording's length.
//! A carried brick moves during its window, so its fused base pose is only a summary; its pose
//! relative to the TCP ([`FusedPose::brick_in_tcp`]) is what stays constant.
//!
//! Stamps are expected in non-decreasing order (frames of one recording).

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::detection::{Detection, GripperRelation, closest_symmetric, median, yaw_symmetry_order};
use crate::model::Catalog;
use crate::model::assignment::assign;
use crate::model::pose::pose_is_rigid;
use crate::pipeline::PerceptionSettings;

/// What a track's brick is doing at one observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TrackState {
    /// Still and not held, never carried so far.
    Resting,
    /// Held by the gripper, or moving with the TCP.
    Carried,
    /// Resting after having been carried.
    Placed,
}

impl TrackState {
    /// The name written in the tables.
    pub fn as_str(self) -> &'static str {
        match self {
            TrackState::Resting => "resting",
            TrackState::Carried => "carried",
            TrackState::Placed => "placed",
        }
    }
}

/// The tracker's tolerances. [`Default`] is the shipped pipeline files' values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOptions {
    /// Largest distance (m) between a track's last position and a detection that still joins
    /// it (in the base frame, or in the TCP frame for a held or carried brick).
    pub gate_m: f64,
    /// A track not seen for longer than this (ns) ends; a detection after that starts a new one.
    pub timeout_ns: i64,
    /// Longest span (ns) of a fusion window, from its first observation.
    pub fusion_window_ns: i64,
    /// How far (m) the TCP's motion must have moved a brick standing still, relative to the
    /// TCP, before the brick's own motion decides whether it moves with the TCP.
    pub carry_motion_m: f64,
}

impl Default for TrackOptions {
    fn default() -> Self {
        TrackOptions {
            gate_m: 0.025,
            timeout_ns: 1_000_000_000,
            fusion_window_ns: 2_000_000_000,
            carry_motion_m: 0.02,
        }
    }
}

impl TrackOptions {
    /// The options a pipeline file's `perception` section gives (`track_gate_m`,
    /// `track_timeout_s`, `fusion_window_s`, `track_carry_motion_m`).
    pub fn from_settings(settings: &PerceptionSettings) -> TrackOptions {
        TrackOptions {
            gate_m: settings.track_gate_m,
            timeout_ns: seconds_to_ns(settings.track_timeout_s),
            fusion_window_ns: seconds_to_ns(settings.fusion_window_s),
            carry_motion_m: settings.track_carry_motion_m,
        }
    }
}

/// Seconds as integer nanoseconds (saturating for values no pipeline file passes validation
/// with).
fn seconds_to_ns(seconds: f64) -> i64 {
    (seconds * 1e9).round() as i64
}

/// Where a track was when it became carried, i.e. the place it was picked from: its last
/// observation before a grasp (held), the observation the carried test compared against when it
/// was found moving with the TCP, or its first position when it was carried from its first
/// sighting.
#[derive(Debug, Clone, PartialEq)]
pub struct Pick {
    pub track_id: u64,
    pub color: String,
    pub brick_type: String,
    /// Stamp (ns) of the first carried observation.
    pub stamp_ns: i64,
    /// Where the brick was picked from, in the base frame (m).
    pub position_in_base: Vector3<f64>,
}

/// One track's observations over one window, fused.
#[derive(Debug, Clone, PartialEq)]
pub struct FusedPose {
    pub track_id: u64,
    /// Palette colour name.
    pub color: String,
    /// Catalog type name (canonical per footprint, as in [`Detection::brick_type`]).
    pub brick_type: String,
    /// The region most of the window's observations stood in (ties: the first by name).
    pub region: String,
    /// The state of every observation of the window.
    pub state: TrackState,
    /// Stamp (ns) of the window's first observation.
    pub window_start_ns: i64,
    /// Stamp (ns) of the window's last observation.
    pub window_end_ns: i64,
    /// Observations fused.
    pub observations: u32,
    /// Fused body-centre pose in the base frame.
    pub base_pose: Isometry3<f64>,
    /// Fused body-centre pose in the camera's optical frame (fused the same way).
    pub camera_pose: Isometry3<f64>,
    /// Fused pose relative to the TCP, over the observations whose frame had a TCP pose; `None`
    /// when none had. Constant while the brick is carried without slip.
    pub brick_in_tcp: Option<Isometry3<f64>>,
    /// Root mean square distance (m) of the base translations from the fused one.
    pub translation_spread_m: f64,
    /// Root mean square angle (degrees) of the symmetry-aligned base rotations from the fused
    /// one.
    pub rotation_spread_deg: f64,
    /// Mean ICP inlier fraction of the observations.
    pub mean_inlier_fraction: f64,
    /// Mean visible fraction of the observations.
    pub mean_visible_fraction: f64,
}

/// One detection as a track keeps it, its rotations already aligned to the track's.
#[derive(Debug, Clone)]
struct Observation {
    stamp_ns: i64,
    base_pose: Isometry3<f64>,
    camera_pose: Isometry3<f64>,
    brick_in_tcp: Option<Isometry3<f64>>,
    inlier_fraction: f64,
    visible_fraction: f64,
}

/// The open fusion window of a track.
#[derive(Debug, Clone)]
struct Window {
    state: TrackState,
    observations: Vec<Observation>,
    regions: BTreeMap<String, u32>,
}

impl Window {
    fn new(state: TrackState) -> Window {
        Window {
            state,
            observations: Vec::new(),
            regions: BTreeMap::new(),
        }
    }

    fn start_ns(&self) -> Option<i64> {
        self.observations.first().map(|o| o.stamp_ns)
    }
}

/// The observation the carried test compares against: where the brick and the TCP were.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    position_in_base: Vector3<f64>,
    tcp_in_base: Option<Isometry3<f64>>,
}

#[derive(Debug, Clone)]
struct Track {
    id: u64,
    color: String,
    brick_type: String,
    yaw_order: u32,
    state: TrackState,
    was_carried: bool,
    last_seen_ns: i64,
    /// Last base pose, rotation aligned.
    last_base: Isometry3<f64>,
    last_camera_rotation: UnitQuaternion<f64>,
    last_in_tcp_rotation: Option<UnitQuaternion<f64>>,
    last_tcp: Option<Isometry3<f64>>,
    anchor: Anchor,
    window: Window,
}

/// Follows bricks across frames; see the module documentation for the rules.
#[derive(Debug, Clone)]
pub struct Tracker {
    options: TrackOptions,
    yaw_orders: BTreeMap<String, u32>,
    tracks: Vec<Track>,
    next_id: u64,
    closed: Vec<FusedPose>,
    picks: Vec<Pick>,
}

impl Tracker {
    /// A tracker for the types of the embedded catalog.
    pub fn new(options: TrackOptions) -> Tracker {
        Tracker::with_catalog(options, Catalog::embedded())
    }

    /// A tracker for the types of `catalog` (their yaw symmetry orders). A type the catalog
    /// does not know is fused without symmetry.
    pub fn with_catalog(options: TrackOptions, catalog: &Catalog) -> Tracker {
        let yaw_orders = catalog
            .types()
            .map(|t| (t.name.clone(), yaw_symmetry_order(t.studs)))
            .collect();
        Tracker {
            options,
            yaw_orders,
            tracks: Vec::new(),
            next_id: 1,
            closed: Vec::new(),
            picks: Vec::new(),
        }
    }

    /// Take one frame's detections (stamp `stamp_ns`, the TCP's pose in the base frame when
    /// known) and return each detection's track id, in the detections' order; `None` for a
    /// detection without a rigid base pose (not tracked). Track ids start at 1.
    pub fn update(
        &mut self,
        stamp_ns: i64,
        detections: &[Detection],
        tcp_in_base: Option<Isometry3<f64>>,
    ) -> Vec<Option<u64>> {
        self.end_stale_tracks(stamp_ns);
        let tcp = tcp_in_base.filter(pose_is_rigid);
        let tracked: Vec<usize> = detections
            .iter()
            .enumerate()
            .filter(|(_, d)| {
                d.base_pose.as_ref().is_some_and(pose_is_rigid) && pose_is_rigid(&d.camera_pose)
            })
            .map(|(i, _)| i)
            .collect();
        let costs: Vec<Vec<Option<f64>>> = tracked
            .iter()
            .map(|&i| {
                self.tracks
                    .iter()
                    .map(|t| self.association_cost(&detections[i], t, tcp.as_ref()))
                    .collect()
            })
            .collect();
        let assignment = assign(&costs, self.tracks.len());
        let mut ids = vec![None; detections.len()];
        for (&i, track) in tracked.iter().zip(assignment) {
            let index = match (track, detections[i].base_pose) {
                (Some(t), _) => t,
                // A partial view that joins no track starts none: it has no type to give one.
                (None, _) if detections[i].partial => continue,
                (None, Some(base)) => self.start_track(&detections[i], base, stamp_ns),
                // Not reached: only detections with a base pose are in `tracked`.
                (None, None) => continue,
            };
            ids[i] = Some(self.tracks[index].id);
            if detections[i].partial && detections[i].gripper != GripperRelation::Held {
                // Partly hidden (by the arm, another brick): seen, but its pose is the part's,
                // not the brick's.
                self.tracks[index].last_seen_ns = stamp_ns;
                continue;
            }
            self.observe(index, &detections[i], stamp_ns, tcp.as_ref());
        }
        ids
    }

    /// The type of live track `track_id` (what a partial view of it is).
    pub fn brick_type(&self, track_id: u64) -> Option<&str> {
        self.tracks
            .iter()
            .find(|t| t.id == track_id)
            .map(|t| t.brick_type.as_str())
    }

    /// The state of live track `track_id` at its last observation.
    pub fn state(&self, track_id: u64) -> Option<TrackState> {
        self.tracks
            .iter()
            .find(|t| t.id == track_id)
            .map(|t| t.state)
    }

    /// How many tracks are live (seen within the timeout).
    pub fn live_tracks(&self) -> usize {
        self.tracks.len()
    }

    /// Every pick so far, in the order they happened (one per pick, so a few per recording).
    pub fn picks(&self) -> &[Pick] {
        &self.picks
    }

    /// The windows closed since the last drain, by track id and then start.
    pub fn drain_closed(&mut self) -> Vec<FusedPose> {
        let mut closed = std::mem::take(&mut self.closed);
        sort_fused(&mut closed);
        closed
    }

    /// The open windows of the live tracks, fused as they stand (left open), by track id: what
    /// the tracker knows now, e.g. at the end of a first observation ([`crate::perception::FrozenScene`]).
    pub fn fused_open(&self) -> Vec<FusedPose> {
        let mut open: Vec<FusedPose> = self
            .tracks
            .iter()
            .filter_map(|t| fuse_window(t, &t.window))
            .collect();
        sort_fused(&mut open);
        open
    }

    /// Close every window and return all fused windows not drained before, by track id and then
    /// start.
    pub fn finish(mut self) -> Vec<FusedPose> {
        for track in std::mem::take(&mut self.tracks) {
            self.close_window(&track);
        }
        self.drain_closed()
    }

    /// End the tracks not seen for longer than the timeout, closing their windows.
    fn end_stale_tracks(&mut self, stamp_ns: i64) {
        let timeout_ns = self.options.timeout_ns;
        let (stale, live): (Vec<Track>, Vec<Track>) = std::mem::take(&mut self.tracks)
            .into_iter()
            .partition(|t| stamp_ns.saturating_sub(t.last_seen_ns) > timeout_ns);
        self.tracks = live;
        for track in &stale {
            self.close_window(track);
        }
    }

    /// The distance that pairs `detection` with `track`, `None` when they may not pair.
    fn association_cost(
        &self,
        detection: &Detection,
        track: &Track,
        tcp_in_base: Option<&Isometry3<f64>>,
    ) -> Option<f64> {
        // A partial view has no type of its own: its colour decides.
        let same_type = detection.partial || detection.brick_type == track.brick_type;
        if detection.color != track.color || !same_type {
            return None;
        }
        let position = detection.base_pose?.translation.vector;
        let gate = self.options.gate_m;
        let base_m = (position - track.last_base.translation.vector).norm();
        let mut best = (base_m <= gate).then_some(base_m);
        let held = detection.gripper == GripperRelation::Held;
        let carried = track.state == TrackState::Carried;
        if held || carried {
            match (tcp_in_base, track.last_tcp.as_ref()) {
                (Some(now), Some(before)) => {
                    let in_tcp_now = now.inverse_transform_point(&Point3::from(position));
                    let in_tcp_before = before
                        .inverse_transform_point(&Point3::from(track.last_base.translation.vector));
                    let tcp_m = (in_tcp_now - in_tcp_before).norm();
                    if tcp_m <= gate {
                        best = Some(best.map_or(tcp_m, |b| b.min(tcp_m)));
                    }
                }
                // No TCP to compare in: the held brick is the carried one, wherever it went.
                _ if held && carried => best = Some(best.map_or(base_m, |b| b.min(base_m))),
                _ => {}
            }
        }
        best
    }

    /// Start a track for `detection`, at `base`, seen at `stamp_ns`; its index in `self.tracks`.
    fn start_track(&mut self, detection: &Detection, base: Isometry3<f64>, stamp_ns: i64) -> usize {
        let yaw_order = self
            .yaw_orders
            .get(&detection.brick_type)
            .copied()
            .unwrap_or(1);
        let state = if detection.gripper == GripperRelation::Held {
            TrackState::Carried
        } else {
            TrackState::Resting
        };
        self.tracks.push(Track {
            id: self.next_id,
            color: detection.color.clone(),
            brick_type: detection.brick_type.clone(),
            yaw_order,
            state,
            was_carried: false,
            last_seen_ns: stamp_ns,
            last_base: base,
            last_camera_rotation: detection.camera_pose.rotation,
            last_in_tcp_rotation: None,
            last_tcp: None,
            anchor: Anchor {
                position_in_base: base.translation.vector,
                tcp_in_base: None,
            },
            window: Window::new(state),
        });
        self.next_id += 1;
        self.tracks.len() - 1
    }

    /// Add `detection` to track `index`: its state, its window, its pick if it became carried.
    fn observe(
        &mut self,
        index: usize,
        detection: &Detection,
        stamp_ns: i64,
        tcp_in_base: Option<&Isometry3<f64>>,
    ) {
        let Some(base_pose) = detection.base_pose else {
            return;
        };
        let carry_motion_m = self.options.carry_motion_m;
        let window_ns = self.options.fusion_window_ns;
        let track = &mut self.tracks[index];
        // Only a track started for this detection has no observation yet.
        let first = track.window.observations.is_empty();
        let order = track.yaw_order;
        let base = Isometry3::from_parts(
            base_pose.translation,
            closest_symmetric(&base_pose.rotation, &track.last_base.rotation, order),
        );
        let camera = Isometry3::from_parts(
            detection.camera_pose.translation,
            closest_symmetric(
                &detection.camera_pose.rotation,
                &track.last_camera_rotation,
                order,
            ),
        );
        let brick_in_tcp = tcp_in_base.map(|tcp| {
            let relative = tcp.inverse() * base;
            let rotation = match track.last_in_tcp_rotation {
                Some(reference) => closest_symmetric(&relative.rotation, &reference, order),
                None => relative.rotation,
            };
            Isometry3::from_parts(relative.translation, rotation)
        });
        // Where a pick happened: the last observation before a grasp, or the observation the
        // carried test compared with (the brick still at rest) when it moved with the TCP.
        let picked_from = if first {
            base.translation.vector
        } else if detection.gripper == GripperRelation::Held {
            track.last_base.translation.vector
        } else {
            track.anchor.position_in_base
        };
        let state = classify(track, detection, &base, tcp_in_base, carry_motion_m);
        if state == TrackState::Carried && (first || track.state != TrackState::Carried) {
            self.picks.push(Pick {
                track_id: track.id,
                color: track.color.clone(),
                brick_type: track.brick_type.clone(),
                stamp_ns,
                position_in_base: picked_from,
            });
        }
        let window_over = track
            .window
            .start_ns()
            .is_some_and(|start| stamp_ns.saturating_sub(start) >= window_ns);
        if track.window.state != state || window_over {
            let closed = std::mem::replace(&mut track.window, Window::new(state));
            if let Some(fused) = fuse_window(track, &closed) {
                self.closed.push(fused);
            }
        }
        let track = &mut self.tracks[index];
        track.window.observations.push(Observation {
            stamp_ns,
            base_pose: base,
            camera_pose: camera,
            brick_in_tcp,
            inlier_fraction: detection.fit.inlier_fraction,
            visible_fraction: detection.visible_fraction,
        });
        *track
            .window
            .regions
            .entry(detection.region.clone())
            .or_default() += 1;
        track.state = state;
        track.was_carried |= state == TrackState::Carried;
        track.last_seen_ns = stamp_ns;
        track.last_base = base;
        track.last_camera_rotation = camera.rotation;
        track.last_in_tcp_rotation = brick_in_tcp.map(|p| p.rotation);
        track.last_tcp = tcp_in_base.copied();
    }

    fn close_window(&mut self, track: &Track) {
        if let Some(fused) = fuse_window(track, &track.window) {
            self.closed.push(fused);
        }
    }
}

/// The state of `track`'s observation at `base` (see the module documentation), moving the
/// track's anchor where the observation decided it.
fn classify(
    track: &mut Track,
    detection: &Detection,
    base: &Isometry3<f64>,
    tcp_in_base: Option<&Isometry3<f64>>,
    carry_motion_m: f64,
) -> TrackState {
    let here = Anchor {
        position_in_base: base.translation.vector,
        tcp_in_base: tcp_in_base.copied(),
    };
    let resting = if track.was_carried {
        TrackState::Placed
    } else {
        TrackState::Resting
    };
    if detection.gripper == GripperRelation::Held {
        track.anchor = here;
        return TrackState::Carried;
    }
    let (Some(now), Some(then)) = (tcp_in_base, track.anchor.tcp_in_base) else {
        track.anchor = here;
        return if tcp_in_base.is_some() {
            // The anchor had no TCP: no baseline yet.
            track.state
        } else {
            resting
        };
    };
    let anchor = Point3::from(track.anchor.position_in_base);
    let position = Point3::from(base.translation.vector);
    let still_in_tcp_now = now.inverse_transform_point(&anchor);
    let anchor_in_tcp = then.inverse_transform_point(&anchor);
    if (still_in_tcp_now - anchor_in_tcp).norm() < carry_motion_m {
        return track.state;
    }
    track.anchor = here;
    let moved_in_base = (position - anchor).norm();
    let moved_in_tcp = (now.inverse_transform_point(&position) - anchor_in_tcp).norm();
    if moved_in_tcp < moved_in_base {
        TrackState::Carried
    } else {
        resting
    }
}

fn sort_fused(fused: &mut [FusedPose]) {
    fused.sort_by_key(|f| (f.track_id, f.window_start_ns));
}

/// The fused pose of `window`'s observations of `track`; `None` for an empty window.
fn fuse_window(track: &Track, window: &Window) -> Option<FusedPose> {
    let observations = &window.observations;
    let first = observations.first()?;
    let last = observations.last()?;
    let order = track.yaw_order;
    let base = fuse_poses(observations.iter().map(|o| &o.base_pose), order)?;
    let camera = fuse_poses(observations.iter().map(|o| &o.camera_pose), order)?;
    let in_tcp = fuse_poses(
        observations.iter().filter_map(|o| o.brick_in_tcp.as_ref()),
        order,
    );
    let count = observations.len() as f64;
    let region = window
        .regions
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map(|(r, _)| r.clone())
        .unwrap_or_default();
    Some(FusedPose {
        track_id: track.id,
        color: track.color.clone(),
        brick_type: track.brick_type.clone(),
        region,
        state: window.state,
        window_start_ns: first.stamp_ns,
        window_end_ns: last.stamp_ns,
        observations: u32::try_from(observations.len()).unwrap_or(u32::MAX),
        base_pose: base.pose,
        camera_pose: camera.pose,
        brick_in_tcp: in_tcp.map(|f| f.pose),
        translation_spread_m: base.translation_rms_m,
        rotation_spread_deg: base.rotation_rms_deg,
        mean_inlier_fraction: observations.iter().map(|o| o.inlier_fraction).sum::<f64>() / count,
        mean_visible_fraction: observations.iter().map(|o| o.visible_fraction).sum::<f64>() / count,
    })
}

/// A fused pose with its spread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fused {
    pub pose: Isometry3<f64>,
    /// Root mean square distance (m) of the translations from the fused one.
    pub translation_rms_m: f64,
    /// Root mean square angle (degrees) of the aligned rotations from the fused one.
    pub rotation_rms_deg: f64,
}

/// Fuse poses of one brick: the component-wise median translation and the mean rotation after
/// turning each to its twin under `yaw_order` closest to the first pose's (sign-aligned
/// quaternions, normalised sum). `None` for no poses.
pub fn fuse_poses<'a>(
    poses: impl IntoIterator<Item = &'a Isometry3<f64>>,
    yaw_order: u32,
) -> Option<Fused> {
    let poses: Vec<&Isometry3<f64>> = poses.into_iter().collect();
    let reference = poses.first()?.rotation;
    let translations: Vec<Vector3<f64>> = poses.iter().map(|p| p.translation.vector).collect();
    let median = Vector3::from_fn(|axis, _| {
        median(translations.iter().map(|t| t[axis]).collect()).unwrap_or(0.0)
    });
    let rotations: Vec<UnitQuaternion<f64>> = poses
        .iter()
        .map(|p| closest_symmetric(&p.rotation, &reference, yaw_order))
        .collect();
    let rotation = mean_rotation(&rotations, &reference);
    let count = poses.len() as f64;
    let translation_rms_m = (translations
        .iter()
        .map(|t| (t - median).norm_squared())
        .sum::<f64>()
        / count)
        .sqrt();
    let rotation_rms_deg = (rotations
        .iter()
        .map(|r| r.angle_to(&rotation).powi(2))
        .sum::<f64>()
        / count)
        .sqrt()
        .to_degrees();
    Some(Fused {
        pose: Isometry3::from_parts(Translation3::from(median), rotation),
        translation_rms_m,
        rotation_rms_deg,
    })
}

/// The normalised sum of `rotations`' quaternions, each sign-aligned with `reference`; the
/// reference when they cancel out.
fn mean_rotation(
    rotations: &[UnitQuaternion<f64>],
    reference: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    let sum = rotations
        .iter()
        .map(|r| {
            if r.coords.dot(&reference.coords) < 0.0 {
                -r.coords
            } else {
                r.coords
            }
        })
        .fold(nalgebra::Vector4::zeros(), |acc, q| acc + q);
    if sum.norm() < 1e-9 {
        return *reference;
    }
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(sum))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pose::rot_z;

    #[test]
    fn fused_rotation_folds_symmetric_twins_onto_the_first() {
        let yaw = 0.3;
        let poses: Vec<Isometry3<f64>> = (0..8)
            .map(|k| {
                Isometry3::from_parts(
                    Translation3::new(0.1, 0.2, 0.01),
                    rot_z(yaw + f64::from(k) * std::f64::consts::FRAC_PI_2),
                )
            })
            .collect();
        let fused = fuse_poses(&poses, 4).unwrap();
        assert!(fused.pose.rotation.angle_to(&rot_z(yaw)) < 1e-9);
        assert!(fused.rotation_rms_deg < 1e-6);
        // Without the symmetry the same rotations spread over the circle.
        let unfolded = fuse_poses(&poses, 1).unwrap();
        assert!(unfolded.rotation_rms_deg > 45.0);
        assert!(fuse_poses(&[], 4).is_none());
    }

    #[test]
    fn track_states_have_their_table_names() {
        assert_eq!(TrackState::Resting.as_str(), "resting");
        assert_eq!(TrackState::Carried.as_str(), "carried");
        assert_eq!(TrackState::Placed.as_str(), "placed");
    }
}
