//! The robot's side of a LeRobot episode: the arm's joint positions and the gripper's width
//! over the recording (from `/joint_states`, through [`crate::robot`]'s joint picking by name and
//! gripper model, the same functions `replay`'s signals are built on), sampled at any instant;
//! the gripper command derived from the width's trend; and [`Ticker`], which puts the frames on
//! the episode's time line of whole frames per second.

use crate::ingest::Recording;
use crate::msg::JointState;
use crate::pipeline::Pipeline;
use crate::robot::{GripperModel, RobotModel, joint_values_by_name};
use crate::sync::typed_series;

use super::super::{DatasetError, LabeledFrame, RecordingInfo};

/// The window over which the gripper's trend is read (ns): the width now against the width
/// this long before.
pub const TREND_WINDOW_NS: i64 = 100_000_000;
/// A width change over [`TREND_WINDOW_NS`] larger than this is the gripper moving (m).
pub const TREND_MIN_CHANGE_M: f64 = 0.001;

/// One joint-state sample: arm joints in the robot's order (rad) and the gripper's width (m).
#[derive(Debug, Clone, PartialEq)]
pub struct JointSample {
    pub t_ns: i64,
    pub q: Vec<f64>,
    pub width_m: f64,
    /// The gripper command in force at this sample: 1 closing or closed, 0 opening or open.
    pub command: f64,
}

/// The arm and gripper over a whole recording, in stamp order.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrack {
    pub robot: RobotModel,
    pub joint_names: &'static [&'static str],
    pub gripper: GripperModel,
    pub samples: Vec<JointSample>,
}

/// The robot a recording is of: what the command says, else the recording's `duplo`
/// metadata, else the one whose joints `/joint_states` names.
pub fn robot_of(info: &RecordingInfo, rec: &Recording) -> Option<RobotModel> {
    info.robot
        .as_deref()
        .and_then(RobotModel::from_name)
        .or_else(|| crate::perception::command::recorded_robot(rec))
}

impl JointTrack {
    /// Reads the robot's `/joint_states` (the topic of its shipped pipeline). Samples are
    /// ordered by header stamp (the log time where the stamp is 0) and exact duplicates
    /// dropped, as `replay` reads them; a sample that lacks a joint of the arm or the gripper
    /// is left out. No usable sample is an error naming the file and the topic.
    pub fn read(info: &RecordingInfo, rec: &Recording) -> Result<JointTrack, DatasetError> {
        let guessed = robot_of(info, rec);
        let robots = match guessed {
            Some(r) => vec![r],
            None => vec![RobotModel::Ur5, RobotModel::Panda],
        };
        let mut topic = String::new();
        for robot in robots {
            let pipeline = Pipeline::for_robot(robot);
            topic = pipeline.topics.joint_states.clone();
            let series = typed_series::<JointState>(rec, &topic)?;
            let track = JointTrack::from_series(robot, pipeline.gripper_model(), &series);
            if !track.samples.is_empty() {
                return Ok(track);
            }
        }
        let who = guessed.map_or("the UR5 or the Panda", |r| r.name());
        Err(DatasetError::Options(format!(
            "{}: no sample on {topic} gives every joint of {who} and its gripper: a LeRobot episode needs the robot's state",
            info.path.display()
        )))
    }

    /// From decoded messages (log time, message).
    pub fn from_series(
        robot: RobotModel,
        gripper: GripperModel,
        series: &[(i64, JointState)],
    ) -> JointTrack {
        let arm = robot.robot();
        let joint_names = arm.joint_names();
        let mut samples: Vec<JointSample> = series
            .iter()
            .filter_map(|(log_ns, m)| {
                let t_ns = if m.header.stamp_nanos > 0 {
                    m.header.stamp_nanos
                } else {
                    *log_ns
                };
                let q = joint_values_by_name(arm.name(), joint_names, &m.name, &m.position).ok()?;
                let width_m = gripper
                    .opening_from_joint_state(&m.name, &m.position)
                    .ok()?;
                Some(JointSample {
                    t_ns,
                    q,
                    width_m,
                    command: 0.0,
                })
            })
            .collect();
        samples.sort_by_key(|s| s.t_ns);
        samples.dedup_by_key(|s| s.t_ns);
        set_gripper_commands(&mut samples, gripper.max_opening_m());
        JointTrack {
            robot,
            joint_names,
            gripper,
            samples,
        }
    }

    /// Arm joints and gripper width at `t_ns`, linearly interpolated between the samples
    /// around it (the first or last sample outside the track).
    pub fn state_at(&self, t_ns: i64) -> Vec<f64> {
        let s = &self.samples;
        let b = s.partition_point(|x| x.t_ns <= t_ns);
        let pick = |x: &JointSample| x.q.iter().copied().chain([x.width_m]).collect();
        if b == 0 {
            return s.first().map(pick).unwrap_or_default();
        }
        if b == s.len() {
            return pick(&s[b - 1]);
        }
        let (lo, hi) = (&s[b - 1], &s[b]);
        let f = (t_ns - lo.t_ns) as f64 / (hi.t_ns - lo.t_ns) as f64;
        let l: Vec<f64> = pick(lo);
        let h: Vec<f64> = pick(hi);
        l.iter().zip(&h).map(|(a, b)| a + (b - a) * f).collect()
    }

    /// The gripper command in force at `t_ns` (that of the last sample at or before it).
    pub fn command_at(&self, t_ns: i64) -> f64 {
        let b = self.samples.partition_point(|x| x.t_ns <= t_ns);
        self.samples
            .get(b.saturating_sub(1))
            .map_or(0.0, |s| s.command)
    }
}

/// The gripper command of every sample from the width's trend: the width now against the
/// width [`TREND_WINDOW_NS`] before; falling by more than [`TREND_MIN_CHANGE_M`] is closing
/// (1), rising by more is opening (0), anything else keeps the command of the sample before
/// (closed stays closed, open stays open). Before the first movement the gripper holds the
/// state that movement leaves (open before a first closing, closed before a first opening);
/// a gripper that never moves is open when at least half open.
pub fn set_gripper_commands(samples: &mut [JointSample], max_opening_m: f64) {
    let mut trend: Vec<Option<f64>> = Vec::with_capacity(samples.len());
    let mut j = 0usize;
    for i in 0..samples.len() {
        while samples[j].t_ns < samples[i].t_ns - TREND_WINDOW_NS {
            j += 1;
        }
        let change = samples[i].width_m - samples[j].width_m;
        trend.push(if change < -TREND_MIN_CHANGE_M {
            Some(1.0)
        } else if change > TREND_MIN_CHANGE_M {
            Some(0.0)
        } else {
            None
        });
    }
    let first_move = trend.iter().flatten().next().copied();
    let mut command = match (first_move, samples.first()) {
        (Some(c), _) => 1.0 - c,
        (None, Some(s)) if s.width_m >= max_opening_m / 2.0 => 0.0,
        (None, Some(_)) => 1.0,
        (None, None) => return,
    };
    for (s, t) in samples.iter_mut().zip(trend) {
        if let Some(c) = t {
            command = c;
        }
        s.command = command;
    }
}

/// Which frame fills a tick: one the ticker kept from an earlier batch, or one of the batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pick {
    Previous,
    Batch(usize),
}

/// The episode's time line: tick k at `t0 + k / fps` (t0 the first frame's stamp) takes the
/// frame nearest to it (the earlier on a tie); the last tick is the one nearest to the last
/// frame. With frames at the rate of `fps` every frame is one tick; with a higher `fps` a
/// frame fills several ticks, with a lower one frames are left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Ticker {
    pub fps: u32,
    pub t0_ns: Option<i64>,
    /// The next tick to fill.
    pub next: u64,
    /// Stamp of the last frame seen.
    pub last_ns: Option<i64>,
}

impl Ticker {
    pub fn new(fps: u32) -> Ticker {
        Ticker {
            fps,
            t0_ns: None,
            next: 0,
            last_ns: None,
        }
    }

    /// Stamp of tick `k` (ns).
    pub fn tick_ns(&self, k: u64) -> i64 {
        let t0 = self.t0_ns.unwrap_or(0);
        t0 + ((k as f64) * 1e9 / f64::from(self.fps)).round() as i64
    }

    /// The ticks the frames of `stamps` (the next frames, in order) fill: (tick, frame).
    pub fn push(&mut self, stamps: &[i64]) -> Vec<(u64, Pick)> {
        let mut out = Vec::new();
        for (i, &s) in stamps.iter().enumerate() {
            if self.t0_ns.is_none() {
                self.t0_ns = Some(s);
            }
            loop {
                let t = self.tick_ns(self.next);
                if t > s {
                    break;
                }
                let previous = match (i, self.last_ns) {
                    (0, Some(p)) => Some((p, Pick::Previous)),
                    (0, None) => None,
                    (_, _) => Some((stamps[i - 1], Pick::Batch(i - 1))),
                };
                let pick = match previous {
                    Some((p, earlier)) if t - p <= s - t => earlier,
                    _ => Pick::Batch(i),
                };
                out.push((self.next, pick));
                self.next += 1;
            }
            self.last_ns = Some(s);
        }
        out
    }

    /// The ticks after the last frame that it is still nearest to, filled by it.
    pub fn finish(&mut self) -> Vec<(u64, Pick)> {
        let (Some(t0), Some(last)) = (self.t0_ns, self.last_ns) else {
            return Vec::new();
        };
        let last_tick = ((last - t0) as f64 * f64::from(self.fps) / 1e9 + 0.5).floor() as u64;
        let mut out = Vec::new();
        while self.next <= last_tick {
            out.push((self.next, Pick::Previous));
            self.next += 1;
        }
        out
    }
}

/// Whole frames per second from the frames' stamps: the median interval, rounded, at least 1;
/// `None` from fewer than two distinct stamps.
pub fn estimate_fps(frames: &[LabeledFrame]) -> Option<u32> {
    let mut gaps: Vec<i64> = frames
        .windows(2)
        .map(|w| w[1].stamp_ns - w[0].stamp_ns)
        .filter(|g| *g > 0)
        .collect();
    if gaps.is_empty() {
        return None;
    }
    gaps.sort_unstable();
    let median = gaps[gaps.len() / 2] as f64;
    Some(((1e9 / median).round() as u32).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_ns: i64, width_m: f64) -> JointSample {
        JointSample {
            t_ns,
            q: vec![t_ns as f64 * 1e-9],
            width_m,
            command: -1.0,
        }
    }

    #[test]
    fn gripper_command_follows_the_width_trend_and_holds_while_still() {
        // 10 ms samples: open (85 mm) 0.3 s, closing to 30 mm over 0.2 s, held 0.3 s,
        // opening to 85 mm over 0.2 s, held.
        let mut s = Vec::new();
        let mut t = 0i64;
        let mut push = |w: f64, s: &mut Vec<JointSample>| {
            s.push(sample(t, w));
            t += 10_000_000;
        };
        for _ in 0..30 {
            push(0.085, &mut s);
        }
        for i in 1..=20 {
            push(0.085 - 0.055 * f64::from(i) / 20.0, &mut s);
        }
        for _ in 0..30 {
            push(0.030, &mut s);
        }
        for i in 1..=20 {
            push(0.030 + 0.055 * f64::from(i) / 20.0, &mut s);
        }
        for _ in 0..30 {
            push(0.085, &mut s);
        }
        set_gripper_commands(&mut s, 0.085);
        let c: Vec<f64> = s.iter().map(|x| x.command).collect();
        assert!(c[..30].iter().all(|&v| v == 0.0), "open before closing");
        assert_eq!(c[31], 1.0, "closing seen on the second closing sample");
        assert!(c[35..80].iter().all(|&v| v == 1.0), "closed while held");
        assert_eq!(c[81], 0.0, "opening");
        assert!(c[85..].iter().all(|&v| v == 0.0), "open after");
    }

    #[test]
    fn a_still_gripper_is_open_when_at_least_half_open() {
        let mut s = vec![sample(0, 0.05), sample(10, 0.05)];
        set_gripper_commands(&mut s, 0.085);
        assert_eq!(s[0].command, 0.0);
        let mut s = vec![sample(0, 0.02), sample(10, 0.02)];
        set_gripper_commands(&mut s, 0.085);
        assert_eq!(s[1].command, 1.0);
        // A first opening means it was closed before.
        let mut s = vec![
            sample(0, 0.02),
            sample(50_000_000, 0.02),
            sample(100_000_000, 0.05),
        ];
        set_gripper_commands(&mut s, 0.085);
        assert_eq!(
            s.iter().map(|x| x.command).collect::<Vec<_>>(),
            [1.0, 1.0, 0.0]
        );
    }

    #[test]
    fn state_is_interpolated_between_samples_and_clamped_outside() {
        let track = JointTrack {
            robot: RobotModel::Ur5,
            joint_names: &[],
            gripper: GripperModel::Robotiq2F85,
            samples: vec![sample(1_000, 0.02), sample(2_000, 0.04)],
        };
        let mid = track.state_at(1_500);
        assert!((mid[0] - 1.5e-6).abs() < 1e-15 && (mid[1] - 0.03).abs() < 1e-12);
        assert_eq!(track.state_at(0)[1], 0.02);
        assert_eq!(track.state_at(9_000)[1], 0.04);
    }

    #[test]
    fn ticker_keeps_the_nearest_frame_of_each_tick() {
        // Frames at 0, 0.21, 0.39, 0.62 s; 5 fps ticks at 0, 0.2, 0.4, 0.6.
        let mut t = Ticker::new(5);
        let a = t.push(&[0, 210_000_000]);
        assert_eq!(a, [(0, Pick::Batch(0)), (1, Pick::Batch(1))]);
        let b = t.push(&[390_000_000, 620_000_000]);
        assert_eq!(b, [(2, Pick::Batch(0)), (3, Pick::Batch(1))]);
        assert!(t.finish().is_empty());
        // 10 fps over frames 0.2 s apart: each frame fills two ticks, across batches.
        let mut t = Ticker::new(10);
        let a = t.push(&[0, 200_000_000]);
        assert_eq!(
            a,
            [
                (0, Pick::Batch(0)),
                (1, Pick::Batch(0)),
                (2, Pick::Batch(1))
            ]
        );
        let b = t.push(&[400_000_000]);
        assert_eq!(b, [(3, Pick::Previous), (4, Pick::Batch(0))]);
        assert!(t.finish().is_empty());
        // 1 fps over 5 Hz frames keeps every fifth.
        let mut t = Ticker::new(1);
        let stamps: Vec<i64> = (0..11).map(|i| i * 200_000_000).collect();
        let picks = t.push(&stamps);
        assert_eq!(
            picks,
            [
                (0, Pick::Batch(0)),
                (1, Pick::Batch(5)),
                (2, Pick::Batch(10))
            ]
        );
    }

    #[test]
    fn ticks_after_the_last_frame_it_is_nearest_to_are_filled_at_the_end() {
        let mut t = Ticker::new(10);
        assert_eq!(t.push(&[0, 260_000_000]).len(), 3);
        // 0.26 s: tick 3 (0.3 s) is nearer the last frame than tick 2 was... and is filled.
        assert_eq!(t.finish(), [(3, Pick::Previous)]);
    }
}
