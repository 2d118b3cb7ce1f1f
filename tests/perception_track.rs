//! `duplo_batch::perception::{track, query, frozen}` through the public API, on scripted
//! detections: identities kept through a close crossing, a brick carried by a moving TCP (held,
//! and moving with it without the held flag), fused poses of noisy observations against the
//! truth, yaw jumps by a type's symmetry, track timeouts and fusion windows, and the `--frozen`
//! schedule answering queries with the picked bricks left out.
//!
//! Noise is Gaussian from seeded ChaCha8 generators: "2 mm / 2°" is a root mean square position
//! error of 2 mm (2/√3 mm per axis) and a root mean square rotation angle of 2° (a rotation
//! vector with 2/√3° per axis), as a single-frame error median is stated in issue 9.

use duplo_batch::model::Catalog;
use duplo_batch::model::pose::{tool_down_pose, yaw_pose};
use duplo_batch::perception::detection::{Detection, FitQuality, GripperRelation, symmetric_angle};
use duplo_batch::perception::{
    FrozenOptions, FrozenScene, FusedPose, Query, TrackOptions, TrackState, Tracker,
};
use duplo_batch::pipeline::Pipeline;
use duplo_batch::robot::RobotModel;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// 15 Hz, the synth camera's rate.
const PERIOD_NS: i64 = 66_666_667;
/// Body-centre height of a brick seated on the table (half of 19.2 mm).
const SEATED_Z_M: f64 = 0.0096;

/// The camera above the cell looking down.
fn base_from_camera() -> Isometry3<f64> {
    tool_down_pose([0.4, 0.0, 0.9], 0.3)
}

fn detection(
    color: &str,
    brick_type: &str,
    brick_in_base: Isometry3<f64>,
    gripper: GripperRelation,
    stamp_ns: i64,
) -> Detection {
    Detection {
        stamp_ns,
        frame_index: u64::try_from(stamp_ns / PERIOD_NS).unwrap_or(0),
        index: 0,
        color: color.to_string(),
        brick_type: brick_type.to_string(),
        color_delta_e: 3.0,
        color_linear: [0.0; 3],
        box_size_m: [0.064, 0.032],
        score: 0.9,
        camera_pose: base_from_camera().inverse() * brick_in_base,
        base_pose: Some(brick_in_base),
        tilt_deg: 0.0,
        bottom_height_m: 0.0,
        fit: FitQuality {
            inlier_fraction: 0.9,
            rmse_m: 0.001,
            iterations: 5,
        },
        visible_fraction: 0.8,
        pixels: 900,
        bbox: [10, 10, 40, 30],
        gripper,
        partial: false,
        region: "pick_plate".to_string(),
    }
}

fn resting(color: &str, brick_type: &str, pose: Isometry3<f64>, stamp_ns: i64) -> Detection {
    detection(color, brick_type, pose, GripperRelation::Free, stamp_ns)
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `pose` with Gaussian errors of `position_rms_m` and `angle_rms_deg` (root mean square).
fn noisy(
    pose: &Isometry3<f64>,
    position_rms_m: f64,
    angle_rms_deg: f64,
    rng: &mut ChaCha8Rng,
) -> Isometry3<f64> {
    let per_axis = 1.0 / 3f64.sqrt();
    let dt = Vector3::from_fn(|_, _| gaussian(rng) * position_rms_m * per_axis);
    let dr = Vector3::from_fn(|_, _| gaussian(rng) * angle_rms_deg.to_radians() * per_axis);
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + dt),
        UnitQuaternion::from_scaled_axis(dr) * pose.rotation,
    )
}

fn single_window(tracker: Tracker) -> FusedPose {
    let mut windows = tracker.finish();
    assert_eq!(windows.len(), 1, "{windows:?}");
    windows.remove(0)
}

fn position_error_m(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

#[test]
fn the_pipelines_give_the_tracker_its_gate_timeout_and_window() {
    let options = TrackOptions::from_settings(&Pipeline::for_robot(RobotModel::Ur5).perception);
    assert_eq!(options, TrackOptions::default());
    assert_eq!(options.gate_m, 0.025);
    assert_eq!(options.timeout_ns, 1_000_000_000);
    assert_eq!(options.fusion_window_ns, 2_000_000_000);
    let panda = Pipeline::for_robot(RobotModel::Panda);
    assert_eq!(TrackOptions::from_settings(&panda.perception), options);
    assert_eq!(
        FrozenOptions::from_settings(&panda.perception, Catalog::embedded()),
        FrozenOptions::default()
    );
}

/// Track two red 2x4 whose true positions at frame `k` are `paths(k)`, with 2 mm / 2° noise,
/// the detector's order swapped every other frame; assert each keeps one id throughout.
fn assert_ids_kept(paths: impl Fn(i64) -> ([f64; 3], [f64; 3]), frames: i64) {
    for seed in 0..20 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut tracker = Tracker::new(TrackOptions::default());
        let mut ids = None;
        for k in 0..frames {
            let stamp = k * PERIOD_NS;
            let (a, b) = paths(k);
            let (a, b) = (yaw_pose(a, 0.0), yaw_pose(b, 0.0));
            let mut frame = vec![
                resting("red", "brick_4x2", noisy(&a, 0.002, 2.0, &mut rng), stamp),
                resting("red", "brick_4x2", noisy(&b, 0.002, 2.0, &mut rng), stamp),
            ];
            let swapped = k % 2 == 1;
            if swapped {
                frame.reverse();
            }
            let got = tracker.update(stamp, &frame, None);
            let now = if swapped {
                (got[1].unwrap(), got[0].unwrap())
            } else {
                (got[0].unwrap(), got[1].unwrap())
            };
            assert_ne!(now.0, now.1);
            assert_eq!(*ids.get_or_insert(now), now, "seed {seed} frame {k}");
        }
        assert_eq!(tracker.live_tracks(), 2, "seed {seed}");
    }
}

#[test]
fn two_bricks_of_one_class_crossing_30_mm_apart_keep_their_ids() {
    // Passing each other on parallel lines 30 mm apart, 10 mm a frame each (0.15 m/s).
    assert_ids_kept(
        |k| {
            let x = -0.15 + 0.01 * k as f64;
            ([0.4 + x, 0.015, SEATED_Z_M], [0.4 - x, -0.015, SEATED_Z_M])
        },
        31,
    );
    // Crossing at right angles, 10 mm a frame each, 30 mm apart at the closest: B crosses A's
    // line 42 mm ahead of A. B's track's last position is then as near as 23 mm to
    // A's next detection, within the 25 mm gate, so a pairing by gate alone is ambiguous: the
    // frame's one-to-one pairing by distance keeps them apart.
    let offset = 0.03 * std::f64::consts::SQRT_2;
    assert_ids_kept(
        |k| {
            let s = -0.15 + 0.01 * k as f64;
            ([0.4 + s, 0.0, SEATED_Z_M], [0.4, s + offset, SEATED_Z_M])
        },
        31,
    );
}

/// The scripted pick and place of `scenario`: a brick resting at `from`, the TCP coming down to
/// it, grasping, lifting slowly (contact speed, 8 mm a frame), carrying fast (40 mm a frame,
/// over the gate), lowering onto `to`, releasing and retreating upwards. Returns each frame's
/// stamp, TCP pose and brick pose.
fn pick_and_place(from: [f64; 3], to: [f64; 3]) -> Vec<(i64, Isometry3<f64>, Isometry3<f64>)> {
    let grip = Vector3::new(0.0, 0.0, 0.01);
    let tcp_at = |p: Vector3<f64>| tool_down_pose([p.x, p.y, p.z], 0.0);
    let (from, to) = (Vector3::from(from), Vector3::from(to));
    let mut frames = Vec::new();
    let mut push = |tcp: Isometry3<f64>, brick: Isometry3<f64>| {
        let stamp = frames.len() as i64 * PERIOD_NS;
        frames.push((stamp, tcp, brick));
    };
    let brick_at = |p: Vector3<f64>| yaw_pose([p.x, p.y, p.z], 0.2);
    // Descend onto the resting brick: 10 frames from 100 mm above.
    for k in 0..10 {
        let tcp = tcp_at(from + grip + Vector3::new(0.0, 0.0, 0.1 - 0.01 * k as f64));
        push(tcp, brick_at(from));
    }
    // Grasp: 3 frames still.
    let grasp = tcp_at(from + grip);
    let brick_in_tcp = grasp.inverse() * brick_at(from);
    for _ in 0..3 {
        push(grasp, brick_at(from));
    }
    // Lift 80 mm slowly, carry fast to above `to`, lower onto it.
    let lifted = from + grip + Vector3::new(0.0, 0.0, 0.08);
    let above = to + grip + Vector3::new(0.0, 0.0, 0.08);
    let mut path: Vec<Vector3<f64>> = (1..=10)
        .map(|k| from + grip + Vector3::new(0.0, 0.0, 0.008 * k as f64))
        .collect();
    let steps = ((above - lifted).norm() / 0.04).ceil() as usize;
    path.extend((1..=steps).map(|k| lifted + (above - lifted) * (k as f64 / steps as f64)));
    path.extend((1..=10).map(|k| above - Vector3::new(0.0, 0.0, 0.008 * k as f64)));
    for p in path {
        let tcp = tcp_at(p);
        push(tcp, tcp * brick_in_tcp);
    }
    // Release (3 frames still), retreat 100 mm up.
    let release = tcp_at(to + grip);
    let placed = release * brick_in_tcp;
    for _ in 0..3 {
        push(release, placed);
    }
    for k in 1..=10 {
        push(
            tcp_at(to + grip + Vector3::new(0.0, 0.0, 0.01 * k as f64)),
            placed,
        );
    }
    frames
}

/// The states in order of appearance, each once.
fn state_sequence(states: &[TrackState]) -> Vec<TrackState> {
    let mut sequence: Vec<TrackState> = Vec::new();
    for &s in states {
        if sequence.last() != Some(&s) {
            sequence.push(s);
        }
    }
    sequence
}

#[test]
fn a_held_brick_carried_by_the_moving_tcp_is_one_track_carried_then_placed() {
    let (from, to) = ([0.3, -0.2, SEATED_Z_M], [0.5, 0.2, SEATED_Z_M]);
    let frames = pick_and_place(from, to);
    let mut tracker = Tracker::new(TrackOptions::default());
    let mut ids = Vec::new();
    let mut states = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (k, (stamp, tcp, brick)) in frames.iter().enumerate() {
        // Held from the grasp (frame 10) to the end of the release (frame 10 + 3 + path + 3).
        let held = (10..frames.len() - 10).contains(&k);
        let gripper = if held {
            GripperRelation::Held
        } else {
            GripperRelation::Occluded
        };
        let d = detection(
            "red",
            "brick_4x2",
            noisy(brick, 0.001, 1.0, &mut rng),
            gripper,
            *stamp,
        );
        let got = tracker.update(*stamp, &[d], Some(*tcp));
        ids.push(got[0].unwrap());
        states.push(tracker.state(got[0].unwrap()).unwrap());
        if held {
            assert_eq!(states[k], TrackState::Carried, "frame {k}");
        }
    }
    assert!(ids.iter().all(|&id| id == ids[0]), "one track: {ids:?}");
    assert_eq!(
        state_sequence(&states),
        [TrackState::Resting, TrackState::Carried, TrackState::Placed]
    );
    assert_eq!(states.last(), Some(&TrackState::Placed));
    // Picked from where it rested.
    let picks = tracker.picks();
    assert_eq!(picks.len(), 1);
    assert!((picks[0].position_in_base - Vector3::from(from)).norm() < 0.003);
    assert_eq!(picks[0].stamp_ns, 10 * PERIOD_NS);
    let windows = tracker.finish();
    let placed: Vec<&FusedPose> = windows
        .iter()
        .filter(|w| w.state == TrackState::Placed)
        .collect();
    assert!(!placed.is_empty());
    assert!(position_error_m(&placed[0].base_pose, &yaw_pose(to, 0.2)) < 0.002);
    // While carried the brick kept its pose relative to the TCP.
    let carried = windows
        .iter()
        .find(|w| w.state == TrackState::Carried)
        .unwrap();
    let in_tcp = carried.brick_in_tcp.unwrap();
    assert!(in_tcp.translation.vector.norm() < 0.013, "{in_tcp:?}");
}

#[test]
fn a_brick_moving_with_the_tcp_is_carried_without_the_held_flag_and_its_neighbour_rests() {
    let (from, to) = ([0.3, -0.2, SEATED_Z_M], [0.5, 0.2, SEATED_Z_M]);
    let neighbour = yaw_pose([0.35, -0.2, SEATED_Z_M], 0.0);
    let frames = pick_and_place(from, to);
    let mut tracker = Tracker::new(TrackOptions::default());
    let mut states = Vec::new();
    let mut ids = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (stamp, tcp, brick) in &frames {
        // The detector never says held: the brick is only partly hidden by the gripper.
        let carried = detection(
            "red",
            "brick_4x2",
            noisy(brick, 0.002, 2.0, &mut rng),
            GripperRelation::Occluded,
            *stamp,
        );
        let still = resting(
            "blue",
            "brick_2x2",
            noisy(&neighbour, 0.002, 2.0, &mut rng),
            *stamp,
        );
        let got = tracker.update(*stamp, &[carried, still], Some(*tcp));
        let (a, b) = (got[0].unwrap(), got[1].unwrap());
        ids.push((a, b));
        states.push((tracker.state(a).unwrap(), tracker.state(b).unwrap()));
    }
    assert!(ids.iter().all(|&i| i == ids[0]), "two tracks: {ids:?}");
    let carried: Vec<TrackState> = states.iter().map(|s| s.0).collect();
    assert_eq!(
        state_sequence(&carried),
        [TrackState::Resting, TrackState::Carried, TrackState::Placed]
    );
    // Decided once the TCP has moved 20 mm: within the slow lift (frames 13..23).
    let first_carried = carried
        .iter()
        .position(|&s| s == TrackState::Carried)
        .unwrap();
    assert!((13..=17).contains(&first_carried), "{first_carried}");
    assert!(states.iter().all(|s| s.1 == TrackState::Resting));
    assert_eq!(tracker.picks().len(), 1);
    assert_eq!(tracker.picks()[0].track_id, ids[0].0);
    // Picked from where it rested, not from where it was first seen moving.
    let picked_from = tracker.picks()[0].position_in_base;
    assert!(
        (picked_from - Vector3::from(from)).norm() < 0.005,
        "{picked_from:?}"
    );
}

#[test]
fn a_held_brick_joins_the_carried_track_however_far_it_moved_without_a_tcp_pose() {
    let mut tracker = Tracker::new(TrackOptions::default());
    let mut ids = Vec::new();
    for k in 0..10 {
        // 100 mm a frame, four gates.
        let pose = yaw_pose([0.1 * k as f64, 0.0, 0.2], 0.0);
        let d = detection(
            "green",
            "brick_2x2",
            pose,
            GripperRelation::Held,
            k * PERIOD_NS,
        );
        ids.push(tracker.update(k * PERIOD_NS, &[d], None)[0].unwrap());
    }
    assert!(ids.iter().all(|&id| id == ids[0]), "{ids:?}");
    // Not held, the same jump starts a track.
    let mut tracker = Tracker::new(TrackOptions::default());
    let a = tracker.update(
        0,
        &[resting(
            "green",
            "brick_2x2",
            yaw_pose([0.0, 0.0, 0.2], 0.0),
            0,
        )],
        None,
    );
    let b = tracker.update(
        PERIOD_NS,
        &[resting(
            "green",
            "brick_2x2",
            yaw_pose([0.1, 0.0, 0.2], 0.0),
            PERIOD_NS,
        )],
        None,
    );
    assert_ne!(a, b);
}

#[test]
fn thirty_noisy_observations_fuse_within_1_mm_and_1_degree() {
    let truth = Isometry3::from_parts(
        Translation3::new(0.31, -0.12, SEATED_Z_M),
        UnitQuaternion::from_euler_angles(0.01, -0.02, 0.4),
    );
    for seed in 0..20 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let mut tracker = Tracker::new(TrackOptions::default());
        for k in 0..30 {
            let stamp = k * PERIOD_NS;
            let d = resting(
                "yellow",
                "brick_4x2",
                noisy(&truth, 0.002, 2.0, &mut rng),
                stamp,
            );
            tracker.update(stamp, &[d], None);
        }
        let fused = single_window(tracker);
        assert_eq!(fused.observations, 30);
        assert_eq!(fused.state, TrackState::Resting);
        assert_eq!(
            (fused.window_start_ns, fused.window_end_ns),
            (0, 29 * PERIOD_NS)
        );
        let position_m = position_error_m(&fused.base_pose, &truth);
        let angle_deg = symmetric_angle(&fused.base_pose.rotation, &truth.rotation, 2).to_degrees();
        assert!(position_m < 0.001, "seed {seed}: {position_m} m");
        assert!(angle_deg < 1.0, "seed {seed}: {angle_deg} deg");
        // The camera-frame pose is fused the same way.
        let camera_truth = base_from_camera().inverse() * truth;
        assert!(position_error_m(&fused.camera_pose, &camera_truth) < 0.001);
        // The spreads are the noise's.
        assert!(
            (0.0013..0.0028).contains(&fused.translation_spread_m),
            "seed {seed}: {}",
            fused.translation_spread_m
        );
        assert!(
            (1.3..2.8).contains(&fused.rotation_spread_deg),
            "seed {seed}: {}",
            fused.rotation_spread_deg
        );
        assert!((fused.mean_inlier_fraction - 0.9).abs() < 1e-12);
        assert!((fused.mean_visible_fraction - 0.8).abs() < 1e-12);
        assert_eq!(fused.region, "pick_plate");
    }
}

#[test]
fn the_median_translation_ignores_a_few_outliers_the_mean_would_not() {
    let truth = yaw_pose([0.2, 0.1, SEATED_Z_M], 0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut tracker = Tracker::new(TrackOptions::default());
    let mut xs = Vec::new();
    for k in 0..30 {
        let mut pose = noisy(&truth, 0.001, 1.0, &mut rng);
        // Four observations 20 mm off (a mask that took in a neighbour), within the gate.
        if k % 7 == 3 {
            pose.translation.vector.x += 0.02;
        }
        xs.push(pose.translation.vector.x);
        tracker.update(
            k * PERIOD_NS,
            &[resting("red", "brick_2x2", pose, k * PERIOD_NS)],
            None,
        );
    }
    let mean_x = xs.iter().sum::<f64>() / xs.len() as f64;
    assert!(
        mean_x - truth.translation.vector.x > 0.0025,
        "the mean is pulled"
    );
    assert!(position_error_m(&single_window(tracker).base_pose, &truth) < 0.001);
}

/// Fuse 30 observations of `brick_type` at yaw 0.3 rad whose yaw jumps by multiples of `step`.
fn fuse_with_yaw_jumps(brick_type: &str, step_rad: f64, seed: u64) -> FusedPose {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tracker = Tracker::new(TrackOptions::default());
    for k in 0..30 {
        let jump = f64::from(rng.random_range(0..4u32)) * step_rad;
        let pose = noisy(
            &yaw_pose([0.2, 0.1, SEATED_Z_M], 0.3 + jump),
            0.001,
            1.0,
            &mut rng,
        );
        tracker.update(
            k * PERIOD_NS,
            &[resting("blue", brick_type, pose, k * PERIOD_NS)],
            None,
        );
    }
    single_window(tracker)
}

#[test]
fn yaw_jumps_by_the_types_symmetry_fuse_to_one_orientation() {
    use std::f64::consts::{FRAC_PI_2, PI};
    let truth = yaw_pose([0.2, 0.1, SEATED_Z_M], 0.3).rotation;
    // A 2x2 seen at yaw 0.3 rad plus quarter turns.
    let square = fuse_with_yaw_jumps("brick_2x2", FRAC_PI_2, 1);
    assert!(symmetric_angle(&square.base_pose.rotation, &truth, 4).to_degrees() < 1.0);
    assert!(
        square.rotation_spread_deg < 2.0,
        "{}",
        square.rotation_spread_deg
    );
    // A 2x4 plus half turns.
    let oblong = fuse_with_yaw_jumps("brick_4x2", PI, 2);
    assert!(symmetric_angle(&oblong.base_pose.rotation, &truth, 2).to_degrees() < 1.0);
    assert!(
        oblong.rotation_spread_deg < 2.0,
        "{}",
        oblong.rotation_spread_deg
    );
    // Quarter turns are no symmetry of a 2x4: they are not folded away.
    let unfolded = fuse_with_yaw_jumps("brick_4x2", FRAC_PI_2, 1);
    assert!(
        unfolded.rotation_spread_deg > 30.0,
        "{}",
        unfolded.rotation_spread_deg
    );
}

#[test]
fn a_brick_gone_longer_than_the_timeout_ends_its_track_and_a_shorter_gap_does_not() {
    let pose = yaw_pose([0.2, 0.1, SEATED_Z_M], 0.0);
    let seen = |tracker: &mut Tracker, stamp: i64| {
        tracker.update(stamp, &[resting("white", "brick_2x3", pose, stamp)], None)[0].unwrap()
    };
    let mut tracker = Tracker::new(TrackOptions::default());
    let first = seen(&mut tracker, 0);
    assert_eq!(seen(&mut tracker, PERIOD_NS), first);
    // 0.9 s unseen (frames without it): the same track.
    for k in 2..15 {
        tracker.update(k * PERIOD_NS, &[], None);
    }
    assert_eq!(seen(&mut tracker, 15 * PERIOD_NS), first);
    assert!(tracker.drain_closed().is_empty());
    // 1.2 s unseen: the track ends at the first frame after the timeout, its window drained.
    let last_seen = 15 * PERIOD_NS;
    tracker.update(last_seen + 1_000_000_000, &[], None);
    assert_eq!(
        tracker.live_tracks(),
        1,
        "1 s exactly is not longer than the timeout"
    );
    tracker.update(last_seen + 1_100_000_000, &[], None);
    assert_eq!(tracker.live_tracks(), 0);
    assert_eq!(tracker.state(first), None);
    let ended = tracker.drain_closed();
    assert_eq!(ended.len(), 1);
    assert_eq!((ended[0].track_id, ended[0].observations), (first, 3));
    assert_eq!(ended[0].window_end_ns, last_seen);
    let again = seen(&mut tracker, last_seen + 1_200_000_000);
    assert_ne!(again, first);
    // With a longer timeout the same gap keeps the track.
    let mut patient = Tracker::new(TrackOptions {
        timeout_ns: 2_000_000_000,
        ..TrackOptions::default()
    });
    let id = seen(&mut patient, 0);
    assert_eq!(seen(&mut patient, 1_200_000_000), id);
}

#[test]
fn windows_close_every_fusion_window_and_drain_as_they_close() {
    let pose = yaw_pose([0.2, 0.1, SEATED_Z_M], 0.0);
    let mut tracker = Tracker::new(TrackOptions::default());
    let mut drained = Vec::new();
    // 10 s at 15 Hz.
    for k in 0..150 {
        tracker.update(
            k * PERIOD_NS,
            &[resting("black", "brick_2x2", pose, k * PERIOD_NS)],
            None,
        );
        let closed = tracker.drain_closed();
        // A window closes at the first observation 2 s or more after its start.
        for w in &closed {
            assert!(w.window_end_ns - w.window_start_ns < 2_000_000_000);
            assert_eq!(w.observations, 30, "{w:?}");
        }
        drained.extend(closed);
        // What is still open is one window, fused as it stands.
        let open = tracker.fused_open();
        assert_eq!(open.len(), 1);
        assert!(open[0].observations <= 30);
    }
    assert_eq!(drained.len(), 4);
    let rest = tracker.finish();
    assert_eq!(rest.len(), 1);
    drained.extend(rest);
    let total: u32 = drained.iter().map(|w| w.observations).sum();
    assert_eq!(total, 150);
    for pair in drained.windows(2) {
        assert_eq!(pair[1].window_start_ns, pair[0].window_end_ns + PERIOD_NS);
    }
}

#[test]
fn only_detections_with_a_base_pose_are_tracked_and_classes_never_mix() {
    let pose = yaw_pose([0.2, 0.1, SEATED_Z_M], 0.0);
    let mut no_base = resting("red", "brick_2x2", pose, 0);
    no_base.base_pose = None;
    let mut tracker = Tracker::new(TrackOptions::default());
    let ids = tracker.update(
        0,
        &[
            resting("red", "brick_2x2", pose, 0),
            no_base,
            resting("blue", "brick_2x2", pose, 0),
            resting("red", "brick_4x2", pose, 0),
        ],
        None,
    );
    assert_eq!(ids[1], None);
    let tracked: Vec<u64> = ids.iter().flatten().copied().collect();
    assert_eq!(tracked, [1, 2, 3]);
    // The next frame, each joins its own class's track.
    let again = tracker.update(
        PERIOD_NS,
        &[
            resting("red", "brick_4x2", pose, PERIOD_NS),
            resting("blue", "brick_2x2", pose, PERIOD_NS),
            resting("red", "brick_2x2", pose, PERIOD_NS),
        ],
        None,
    );
    assert_eq!(again, [Some(3), Some(2), Some(1)]);
}

#[test]
fn a_frozen_observation_answers_later_queries_without_the_picked_bricks() {
    let catalog = Catalog::embedded();
    let bricks = [
        ("red", "brick_4x2", [0.30, -0.20, SEATED_Z_M]),
        ("red", "brick_4x2", [0.30, -0.10, SEATED_Z_M]),
        ("red", "brick_4x2", [0.30, 0.00, SEATED_Z_M]),
        ("blue", "brick_2x2", [0.40, -0.10, SEATED_Z_M]),
    ];
    let mut tracker = Tracker::new(TrackOptions::default());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let far_tcp = tool_down_pose([0.0, 0.4, 0.5], 0.0);
    // The first observation: 1 s of the pick area with the arm away.
    let mut stamp = 0;
    for _ in 0..15 {
        let frame: Vec<Detection> = bricks
            .iter()
            .map(|(c, t, p)| resting(c, t, noisy(&yaw_pose(*p, 0.0), 0.002, 2.0, &mut rng), stamp))
            .collect();
        tracker.update(stamp, &frame, Some(far_tcp));
        stamp += PERIOD_NS;
    }
    let mut first = tracker.drain_closed();
    first.extend(tracker.fused_open());
    let scene = FrozenScene::from_fused(&first, FrozenOptions::default());
    assert_eq!(scene.bricks().len(), 4);
    let query = Query::parse("red 2x4 on pick_plate", catalog).unwrap();
    assert_eq!(scene.answer(&query, tracker.picks()).len(), 3);

    // The second red brick is picked and carried away; the others stay.
    let picked = Vector3::from(bricks[1].2);
    for k in 0..20 {
        // Up and away at 10 mm a frame each way.
        let step = 0.01 * k as f64;
        let tcp = tool_down_pose([picked.x, picked.y + step, picked.z + 0.01 + step], 0.0);
        let mut frame: Vec<Detection> = bricks
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 1)
            .map(|(_, (c, t, p))| resting(c, t, yaw_pose(*p, 0.0), stamp))
            .collect();
        let carried = tcp
            * (tool_down_pose([picked.x, picked.y, picked.z + 0.01], 0.0).inverse()
                * yaw_pose(bricks[1].2, 0.0));
        frame.push(detection(
            "red",
            "brick_4x2",
            carried,
            GripperRelation::Held,
            stamp,
        ));
        tracker.update(stamp, &frame, Some(tcp));
        stamp += PERIOD_NS;
    }
    assert_eq!(tracker.picks().len(), 1);
    let left = scene.answer(&query, tracker.picks());
    let positions: Vec<Vector3<f64>> = left
        .iter()
        .map(|b| b.base_pose.translation.vector)
        .collect();
    assert_eq!(positions.len(), 2);
    assert!(positions.iter().all(|p| (p - picked).norm() > 0.05));
    // The blue brick is still there for its own query.
    let blue = Query::parse("blue 2x2", catalog).unwrap();
    assert_eq!(scene.answer(&blue, tracker.picks()).len(), 1);
}

#[test]
fn a_partial_view_beside_the_arm_keeps_its_track_but_not_its_pose() {
    // A red 4x2 seen whole for 10 frames, then for 10 with the arm over one end: the part seen
    // fits a 2x2 whose centre is a stud pitch off the brick's. The partial views join the
    // track (same id, no new track), and its fused pose stays the whole views'.
    let truth = yaw_pose([0.3, -0.1, SEATED_Z_M], 0.2);
    let part = yaw_pose(
        [
            0.3 + 0.016 * 0.2f64.cos(),
            -0.1 + 0.016 * 0.2f64.sin(),
            SEATED_Z_M,
        ],
        0.2,
    );
    let mut tracker = Tracker::new(TrackOptions::default());
    let mut ids = Vec::new();
    for k in 0..20 {
        let stamp = k * PERIOD_NS;
        let d = if k < 10 {
            resting("red", "brick_4x2", truth, stamp)
        } else {
            let mut d = detection("red", "", part, GripperRelation::Occluded, stamp);
            d.partial = true;
            d
        };
        ids.push(tracker.update(stamp, &[d], None)[0]);
    }
    assert!(
        ids.iter().all(|id| id.is_some() && *id == ids[0]),
        "{ids:?}"
    );
    let fused = single_window(tracker);
    assert_eq!(fused.observations, 10);
    assert_eq!(fused.brick_type, "brick_4x2");
    assert!(position_error_m(&fused.base_pose, &truth) < 1e-9);
}
