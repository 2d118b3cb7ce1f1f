//! The robot's own signals over a run: the TCP pose by forward kinematics from `/joint_states`
//! (through [`crate::robot`], with the pipeline's gripper TCP offset), the gripper opening from
//! its joint, and how far the arm moved since the previous sample — what step and phase
//! inference, grasp evidence and the times read. Checked against `/tf` where it is recorded.
//!
//! Samples are ordered by header stamp (the log time where the stamp is 0); exact duplicates
//! are dropped, and a backwards stamp, a gap in the stream or a sample that does not give every
//! joint is a warning, never an error.

use nalgebra::Isometry3;

use crate::ingest::Recording;
use crate::msg::JointState;
use crate::pipeline::Pipeline;
use crate::robot::{GripperModel, Robot, RobotModel, joint_values_by_name};
use crate::sync::{TfBuffer, typed_series};

use super::error::{ReplayError, Warning};

/// A gap between joint-state samples longer than this is reported (ns).
const GAP_NS: i64 = 1_000_000_000;
/// Samples checked against `/tf` (every n-th).
const TF_CHECK_EVERY: usize = 25;

/// One joint-state sample, reduced to what replay reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t_ns: i64,
    /// TCP (between the fingertips) in the base frame.
    pub tcp: Isometry3<f64>,
    /// Distance between the fingers (m).
    pub opening_m: f64,
    /// Largest change of any arm joint since the previous sample (rad); 0 for the first.
    pub joint_step_rad: f64,
}

/// The robot's signals over the run, in time order.
#[derive(Debug, Clone, Default)]
pub struct Signals {
    pub samples: Vec<Sample>,
    /// Largest distance between the TCP by kinematics and by `/tf` (m), where `/tf` has tool0.
    pub tf_max_error_m: Option<f64>,
}

/// The arm of `robot` whose `fk` reaches the TCP of `gripper`.
pub fn arm_to_gripper_tcp(
    robot: RobotModel,
    gripper: GripperModel,
) -> Box<dyn Robot + Send + Sync> {
    match robot {
        RobotModel::Ur5 => Box::new(crate::robot::Ur5::with_tcp(gripper.flange_from_tcp())),
        // The Panda's kinematics already end at the Franka Hand's TCP.
        RobotModel::Panda => RobotModel::Panda.robot(),
    }
}

impl Signals {
    /// Reads `/joint_states` (the pipeline's topic) of `rec`; a missing topic is an error naming
    /// the topic and what needs it. Warnings go to `warnings`.
    pub fn read(
        rec: &Recording,
        pipeline: &Pipeline,
        warnings: &mut Vec<Warning>,
    ) -> Result<Signals, ReplayError> {
        let series = typed_series::<JointState>(rec, &pipeline.topics.joint_states)?;
        Signals::from_series(rec, pipeline, &series, warnings)
    }

    /// From the decoded `/joint_states` messages (log time, message) of `rec`.
    pub fn from_series(
        rec: &Recording,
        pipeline: &Pipeline,
        series: &[(i64, JointState)],
        warnings: &mut Vec<Warning>,
    ) -> Result<Signals, ReplayError> {
        let mut reader = SignalReader::new(pipeline);
        for (t, m) in series {
            reader.push(*t, m);
        }
        reader.finish(rec, pipeline, warnings)
    }
}

/// One joint-state message reduced to what replay keeps of it.
struct Row {
    t_ns: i64,
    q: Vec<f64>,
    opening_m: f64,
}

/// Joint states reduced as they are read (stamp, arm joints, opening: a few dozen bytes a
/// sample, not the message with its names), then ordered and turned into [`Signals`].
pub struct SignalReader {
    arm: Box<dyn Robot + Send + Sync>,
    gripper: GripperModel,
    rows: Vec<Row>,
    unreadable: usize,
    backwards: usize,
    last_stamp: Option<i64>,
}

impl SignalReader {
    pub fn new(pipeline: &Pipeline) -> SignalReader {
        SignalReader {
            arm: arm_to_gripper_tcp(pipeline.robot_model(), pipeline.gripper_model()),
            gripper: pipeline.gripper_model(),
            rows: Vec::new(),
            unreadable: 0,
            backwards: 0,
            last_stamp: None,
        }
    }

    /// One message, logged at `log_time_ns` (its header stamp is used where set).
    pub fn push(&mut self, log_time_ns: i64, m: &JointState) {
        let t_ns = if m.header.stamp_nanos > 0 {
            m.header.stamp_nanos
        } else {
            log_time_ns
        };
        if self.last_stamp.is_some_and(|last| t_ns < last) {
            self.backwards += 1;
        }
        self.last_stamp = Some(t_ns);
        let arm = &self.arm;
        let q = joint_values_by_name(arm.name(), arm.joint_names(), &m.name, &m.position);
        let opening = self.gripper.opening_from_joint_state(&m.name, &m.position);
        match (q, opening) {
            (Ok(q), Ok(opening_m)) => self.rows.push(Row { t_ns, q, opening_m }),
            _ => self.unreadable += 1,
        }
    }

    /// The signals, in stamp order (see the module doc for what is warned about).
    pub fn finish(
        mut self,
        rec: &Recording,
        pipeline: &Pipeline,
        warnings: &mut Vec<Warning>,
    ) -> Result<Signals, ReplayError> {
        let topic = &pipeline.topics.joint_states;
        if self.rows.is_empty() && self.unreadable == 0 {
            return Err(ReplayError::MissingTopic {
                path: rec.path().to_path_buf(),
                topic: topic.clone(),
                needed_for: "the TCP, the gripper opening and every step's phases",
            });
        }
        if self.backwards > 0 {
            warnings.push(Warning::new(
                rec.path(),
                format!(
                    "{topic}: {} sample(s) stamped earlier than the one logged before them (clock jump or reordering); ordered by stamp",
                    self.backwards
                ),
            ));
        }
        self.rows.sort_by_key(|r| r.t_ns);
        let mut samples: Vec<Sample> = Vec::with_capacity(self.rows.len());
        let mut previous_q: Option<&[f64]> = None;
        let mut duplicates = 0usize;
        let (arm, gripper) = (&self.arm, self.gripper);
        let mut unreadable = self.unreadable;
        for row in &self.rows {
            if samples.last().is_some_and(|s| s.t_ns == row.t_ns) {
                duplicates += 1;
                continue;
            }
            let Ok(tcp) = arm.fk(&row.q) else {
                unreadable += 1;
                continue;
            };
            let joint_step_rad = previous_q.map_or(0.0, |p| {
                p.iter()
                    .zip(&row.q)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            });
            previous_q = Some(&row.q);
            samples.push(Sample {
                t_ns: row.t_ns,
                tcp,
                opening_m: row.opening_m,
                joint_step_rad,
            });
        }
        if duplicates > 0 {
            warnings.push(Warning::new(
                rec.path(),
                format!("{topic}: {duplicates} duplicated sample(s) dropped"),
            ));
        }
        if unreadable > 0 {
            warnings.push(Warning::new(
                rec.path(),
                format!(
                    "{topic}: {unreadable} sample(s) without every joint of the {} and the {} left out",
                    arm.name(),
                    gripper.name()
                ),
            ));
        }
        if samples.is_empty() {
            return Err(ReplayError::MissingTopic {
                path: rec.path().to_path_buf(),
                topic: topic.clone(),
                needed_for: "the TCP and the gripper (no sample names every joint)",
            });
        }
        note_gaps(rec, topic, &samples, warnings);
        Ok(Signals {
            samples,
            tf_max_error_m: None,
        })
    }
}

impl Signals {
    /// Checks the kinematic TCP against `/tf` (tool0 with the gripper's offset), setting
    /// [`Signals::tf_max_error_m`].
    pub fn check_against(&mut self, tf: &TfBuffer, pipeline: &Pipeline) {
        self.tf_max_error_m = tf_error(&self.samples, tf, pipeline);
    }

    /// Index of the last sample at or before `t_ns` (the first when `t_ns` is earlier).
    pub fn index_at(&self, t_ns: i64) -> usize {
        self.samples
            .partition_point(|s| s.t_ns <= t_ns)
            .saturating_sub(1)
    }

    /// The sample at or just before `t_ns`.
    pub fn at(&self, t_ns: i64) -> Option<&Sample> {
        (!self.samples.is_empty()).then(|| &self.samples[self.index_at(t_ns)])
    }

    pub fn start_ns(&self) -> i64 {
        self.samples.first().map_or(0, |s| s.t_ns)
    }

    pub fn end_ns(&self) -> i64 {
        self.samples.last().map_or(0, |s| s.t_ns)
    }

    /// The samples in `[from_ns, to_ns]`.
    pub fn between(&self, from_ns: i64, to_ns: i64) -> &[Sample] {
        let a = self.samples.partition_point(|s| s.t_ns < from_ns);
        let b = self.samples.partition_point(|s| s.t_ns <= to_ns);
        &self.samples[a..b.max(a)]
    }
}

fn note_gaps(rec: &Recording, topic: &str, samples: &[Sample], warnings: &mut Vec<Warning>) {
    if let Some(w) = samples.windows(2).find(|w| w[1].t_ns - w[0].t_ns > GAP_NS) {
        let gaps = samples
            .windows(2)
            .filter(|w| w[1].t_ns - w[0].t_ns > GAP_NS)
            .count();
        warnings.push(Warning::new(
            rec.path(),
            format!(
                "{topic}: {gaps} gap(s) over 1 s, the first {:.3} s long from stamp {} ns; phases across a gap are less exact",
                (w[1].t_ns - w[0].t_ns) as f64 / 1e9,
                w[0].t_ns
            ),
        ));
    }
}

/// Largest distance between the kinematic TCP and the TCP by `/tf` (tool0 with the gripper's
/// offset), over every [`TF_CHECK_EVERY`]-th sample `/tf` answers.
fn tf_error(samples: &[Sample], tf: &TfBuffer, pipeline: &Pipeline) -> Option<f64> {
    let flange_from_tcp = pipeline.gripper_model().flange_from_tcp();
    let f = &pipeline.frames;
    samples
        .iter()
        .step_by(TF_CHECK_EVERY)
        .filter_map(|s| {
            let tool0 = tf.lookup(&f.base, &f.tool0, s.t_ns).ok()?;
            let by_tf = tool0 * flange_from_tcp;
            Some((by_tf.translation.vector - s.tcp.translation.vector).norm())
        })
        .reduce(f64::max)
}
