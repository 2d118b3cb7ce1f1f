//! Simulated execution: the pick-and-place state machine run over the executed plan on one
//! clock, producing what a recording carries (joint states with the gripper joint, the TCP
//! pose, `/assembly/event` transitions) and the truth beside it (every brick's pose and
//! attachment at camera rate, the injected faults).
//!
//! Each action runs PERCEIVE, PREGRASP (joint-space move to a hover pose, fingers opening),
//! DESCENDTOGRASP (vertical Cartesian descent), GRASP (fingers close: on the brick they stop at
//! its width minus the compliance, on nothing they close fully), LIFT, PREPLACE (joint-space
//! transport), DESCENDTOPLACE (the press), RELEASE, RETREAT; a grasp that closes on nothing
//! is retried locally (PERCEIVE again, attempt + 1) up to the profile's limit. Free-space
//! phases run at the profile's free speed, contact phases at its contact speed.
//!
//! A released brick snaps onto the studs (its target pose) unless a fault says otherwise; a
//! held brick moves rigidly with the TCP, plus the in-hand motion its fault causes (a pivot,
//! a slide). Faults show only through poses, widths and events, never through a hint.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::model::pose::yaw_pose;
use crate::robot::{GripperModel, LinearMotionConfig, Robot, RobotModel, TimeScaling};
use crate::robot::{gripper::DEFAULT_GRASP_COMPLIANCE_M, joint_motion, linear_motion};

use crate::msg::{ExecutionEvent, FaultLabel};

use super::SynthError;
use super::actions::{Action, Destination};
use super::fault::{Fault, FaultMode};
use super::profile::MotionProfile;
use super::scene::STUD_HEIGHT_M;

/// Robotiq 2F-85 on a UR5: the TCP between the fingertip pads, this far along tool0's z.
pub use crate::robot::gripper::ROBOTIQ_2F85_TCP_OFFSET_M as ROBOTIQ_TCP_OFFSET_M;
/// A slide in the fingers beyond this drops the brick (m).
pub const SLIP_DROP_M: f64 = 0.012;
/// Extra opening on each side before a grasp (m).
pub const PREGRASP_CLEARANCE_M: f64 = 0.01;
/// Halvings of the contact speed tried when a Cartesian move passes too near a singularity.
const SLOWDOWNS: usize = 3;
/// Peak joint speed of the joint-space fallback for a contact move (rad/s).
const CONTACT_JOINT_SPEED_RADPS: f64 = 0.3;
/// How high above the table top the UR5's elbow, wrists and flange stay (m): about a link's
/// radius. (Of the UR5's IK branches, the one that folds the upper arm back over the shoulder
/// would put the elbow under the table.)
pub const LINK_CLEARANCE_M: f64 = 0.05;
/// Time the world is still recorded after DONE or FAILED (s).
pub const TAIL_S: f64 = 0.5;

/// Where a brick is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Attached {
    Pick,
    Gripper,
    Assembly,
    Loose,
}

impl Attached {
    /// The `attached_to` value of `duplo_msgs/BrickState`.
    pub fn name(self) -> &'static str {
        match self {
            Attached::Pick => "pick",
            Attached::Gripper => "gripper",
            Attached::Assembly => "assembly",
            Attached::Loose => "loose",
        }
    }
}

/// A brick's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrickPose {
    pub base_from_body: Isometry3<f64>,
    pub attached: Attached,
}

/// One `/joint_states` sample (arm joints, then the gripper's) with the TCP and tool0 poses.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRow {
    pub t_ns: i64,
    pub position: Vec<f64>,
    pub base_from_tool0: Isometry3<f64>,
    pub base_from_tcp: Isometry3<f64>,
    pub opening_m: f64,
}

/// The world at one camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRow {
    pub t_ns: i64,
    pub bricks: Vec<BrickPose>,
    /// The arm's joint values (rad, the robot's joint order).
    pub arm_q_rad: Vec<f64>,
    pub base_from_tcp: Isometry3<f64>,
    pub opening_m: f64,
    /// Specular glare spots in view (base frame).
    pub glare: Vec<[f64; 3]>,
}

/// How the run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunStatus {
    Done,
    /// Failed, and why (the step and what went wrong).
    Failed(String),
}

impl RunStatus {
    /// `done` or `failed` (the `status` of the `duplo` metadata and of a campaign's manifest).
    pub fn name(&self) -> &'static str {
        match self {
            RunStatus::Done => "done",
            RunStatus::Failed(_) => "failed",
        }
    }

    /// Why the run failed; empty when it is done.
    pub fn reason(&self) -> &str {
        match self {
            RunStatus::Done => "",
            RunStatus::Failed(reason) => reason,
        }
    }
}

impl std::fmt::Display for RunStatus {
    /// `done`, or `failed: <reason>`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Done => f.write_str("done"),
            RunStatus::Failed(reason) => write!(f, "failed: {reason}"),
        }
    }
}

/// Everything the run produced, in time order within each list.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    pub start_ns: i64,
    pub end_ns: i64,
    pub joint_names: Vec<String>,
    pub joints: Vec<JointRow>,
    /// `/assembly/event`, as published.
    pub events: Vec<ExecutionEvent>,
    pub frames: Vec<FrameRow>,
    /// `/gt/fault`, as published.
    pub faults: Vec<FaultLabel>,
    pub status: RunStatus,
    /// First motion command to last release (s).
    pub manipulation_s: f64,
}

/// What a brick is, for the executor (spec order).
#[derive(Debug, Clone, PartialEq)]
pub struct BrickInfo {
    pub name: String,
    pub studs: [u32; 2],
    pub height_m: f64,
}

/// Settings of one execution.
#[derive(Debug, Clone)]
pub struct ExecSettings<'a> {
    pub robot: RobotModel,
    pub profile: &'a MotionProfile,
    pub camera_rate_hz: f64,
    pub time_limit_s: f64,
    pub start_ns: i64,
    pub faults: &'a [Fault],
    pub seed: u64,
    pub base_from_assembly_plate: Isometry3<f64>,
    pub pitch_m: f64,
}

/// The TCP offset of the robot's reference gripper, `tool0_from_tcp`.
pub fn tool0_from_tcp(robot: RobotModel) -> Isometry3<f64> {
    robot.gripper().flange_from_tcp()
}

/// The arm whose `fk` reaches the gripper TCP.
fn arm_with_tcp(robot: RobotModel) -> Box<dyn Robot + Send + Sync> {
    match robot {
        RobotModel::Ur5 => {
            Box::new(crate::robot::Ur5::with_tcp(tool0_from_tcp(robot)).above(LINK_CLEARANCE_M))
        }
        // More iterations than the default: the transport goals start far from the seed.
        RobotModel::Panda => Box::new(crate::robot::Panda {
            ik_config: crate::robot::PandaIkConfig {
                max_iterations: 1000,
                ..crate::robot::PandaIkConfig::default()
            },
            ..crate::robot::Panda::default()
        }),
    }
}

/// Control flow out of a phase: the run ends early, or cannot be made.
enum Stop {
    Timeout,
    Failed(String),
    Error(SynthError),
}

type Flow<T> = Result<T, Stop>;

/// A brick in the fingers: the carried bricks' poses relative to the TCP, and the in-hand
/// motion a fault adds (applied at the TCP: `tcp * extra * tcp_from_body`).
struct Held {
    bricks: Vec<usize>,
    tcp_from_body: Vec<Isometry3<f64>>,
    extra: Isometry3<f64>,
}

/// The in-hand motion of a fault at phase progress `s` (LIFT: 0..0.5, PREPLACE: 0.5..1).
#[derive(Clone, Copy)]
enum InHand {
    None,
    Tilt {
        axis: Vector3<f64>,
        angle_rad: f64,
        grows: bool,
    },
    Slide {
        metres: f64,
    },
}

impl InHand {
    fn at(self, s: f64) -> Isometry3<f64> {
        match self {
            InHand::None => Isometry3::identity(),
            InHand::Tilt {
                axis,
                angle_rad,
                grows,
            } => {
                let k = if grows { s.clamp(0.0, 1.0) } else { 1.0 };
                let axis = nalgebra::Unit::new_normalize(axis);
                Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&axis, angle_rad * k),
                )
            }
            InHand::Slide { metres } => {
                Isometry3::translation(0.0, 0.0, metres * s.clamp(0.0, 1.0))
            }
        }
    }
}

struct Exec<'a> {
    arm: Box<dyn Robot + Send + Sync>,
    gripper: GripperModel,
    tool0_from_tcp: Isometry3<f64>,
    settings: &'a ExecSettings<'a>,
    bricks: &'a [BrickInfo],
    dt_ns: i64,
    t_ns: i64,
    q: Vec<f64>,
    tcp: Isometry3<f64>,
    opening_m: f64,
    world: Vec<BrickPose>,
    held: Option<Held>,
    in_hand: InHand,
    glare: Vec<[f64; 3]>,
    next_frame_ns: i64,
    frame_period_ns: f64,
    frame_index: i64,
    limit_ns: i64,
    rng: ChaCha8Rng,
    cumulative_offset: Vector3<f64>,
    offset_direction: Vector3<f64>,
    offset_step_m: Option<f64>,
    first_motion_ns: Option<i64>,
    last_release_ns: i64,
    out: Timeline,
    // Current step, brick and motion goal, for events and errors.
    goal: Isometry3<f64>,
    step: usize,
    current_brick: usize,
    phase: &'static str,
}

fn secs_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

/// TCP pose for a grasp at `point` closing along the horizontal `closing`, approach straight
/// down; of the two finger orders, the one nearer `near`'s orientation.
fn grasp_tcp(point: Point3<f64>, closing: Vector3<f64>, near: &Isometry3<f64>) -> Isometry3<f64> {
    let mut y = Vector3::new(closing.x, closing.y, 0.0);
    if y.norm() < 1e-9 {
        y = Vector3::y();
    }
    let y = y.normalize();
    let z = -Vector3::z();
    let candidates = [y, -y].map(|y| {
        let x = y.cross(&z);
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Isometry3::from_parts(
            Translation3::from(point.coords),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    });
    let angle = |c: &Isometry3<f64>| c.rotation.angle_to(&near.rotation);
    if angle(&candidates[0]) <= angle(&candidates[1]) {
        candidates[0]
    } else {
        candidates[1]
    }
}

fn lifted(pose: &Isometry3<f64>, dz: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(
            pose.translation.x,
            pose.translation.y,
            pose.translation.z + dz,
        ),
        pose.rotation,
    )
}

/// A brick resting tilted by `angle_rad` about the horizontal `axis` through its body centre,
/// raised so its lowest edge stays where its bottom was; `half_extent_m` is its half size
/// across the axis.
fn tilted_rest(
    pose: &Isometry3<f64>,
    axis: Vector3<f64>,
    angle_rad: f64,
    half_extent_m: f64,
    height_m: f64,
) -> Isometry3<f64> {
    let raise =
        half_extent_m * angle_rad.abs().sin() + height_m / 2.0 * angle_rad.cos() - height_m / 2.0;
    let rot = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle_rad);
    Isometry3::from_parts(
        Translation3::new(
            pose.translation.x,
            pose.translation.y,
            pose.translation.z + raise,
        ),
        rot * pose.rotation,
    )
}

impl<'a> Exec<'a> {
    fn motion_error(&self, cause: crate::robot::RobotError) -> Stop {
        let brick = self
            .bricks
            .get(self.current_brick)
            .map(|b| b.name.clone())
            .unwrap_or_default();
        let g = self.goal.translation.vector;
        Stop::Error(SynthError::Motion {
            step: self.step,
            brick,
            phase: self.phase,
            goal_m: [g.x, g.y, g.z],
            cause: Box::new(cause),
        })
    }

    /// Appends one joint-state sample at the next tick and, when a camera frame is due, a
    /// snapshot of the world.
    fn tick(&mut self) -> Flow<()> {
        self.t_ns += self.dt_ns;
        if self.t_ns > self.limit_ns {
            return Err(Stop::Timeout);
        }
        if let Some(held) = &self.held {
            let base_from_tcp_eff = self.tcp * held.extra;
            for (&b, rel) in held.bricks.iter().zip(&held.tcp_from_body) {
                self.world[b].base_from_body = base_from_tcp_eff * rel;
            }
        }
        self.record_sample()
    }

    fn record_sample(&mut self) -> Flow<()> {
        let mut position = self.q.clone();
        position.extend(
            self.gripper
                .joint_positions(self.opening_m)
                .map_err(|e| self.motion_error(e))?,
        );
        self.out.joints.push(JointRow {
            t_ns: self.t_ns,
            position,
            base_from_tool0: self.tcp * self.tool0_from_tcp.inverse(),
            base_from_tcp: self.tcp,
            opening_m: self.opening_m,
        });
        while self.next_frame_ns <= self.t_ns {
            self.out.frames.push(FrameRow {
                t_ns: self.next_frame_ns,
                bricks: self.world.clone(),
                arm_q_rad: self.q.clone(),
                base_from_tcp: self.tcp,
                opening_m: self.opening_m,
                glare: self.glare.clone(),
            });
            self.frame_index += 1;
            self.next_frame_ns =
                self.out.start_ns + (self.frame_index as f64 * self.frame_period_ns).round() as i64;
        }
        Ok(())
    }

    fn event(
        &mut self,
        step: usize,
        state: &'static str,
        attempt: u32,
        result: &'static str,
        detail: String,
    ) {
        let brick = if matches!(state, "PLAN" | "DONE" | "FAILED") {
            String::new()
        } else {
            self.bricks
                .get(self.current_brick)
                .map(|b| b.name.clone())
                .unwrap_or_default()
        };
        self.phase = state;
        self.out.events.push(ExecutionEvent {
            stamp_nanos: self.t_ns,
            step: step as u32,
            brick,
            state: state.to_string(),
            attempt,
            result: result.to_string(),
            detail,
        });
    }

    /// Holds still for `seconds`, fingers moving linearly to `opening_to`.
    fn wait(&mut self, seconds: f64, opening_to: Option<f64>) -> Flow<()> {
        let n = (seconds * self.arm.joint_state_rate_hz()).ceil().max(1.0) as usize;
        let from = self.opening_m;
        for k in 1..=n {
            if let Some(to) = opening_to {
                self.opening_m = from + (to - from) * k as f64 / n as f64;
            }
            self.tick()?;
        }
        Ok(())
    }

    /// Moves the fingers to `to` at the profile's gripper speed.
    fn gripper_to(&mut self, to: f64) -> Flow<()> {
        let seconds = (to - self.opening_m).abs() / self.settings.profile.gripper_speed_mps;
        self.wait(seconds.max(1.0 / self.arm.joint_state_rate_hz()), Some(to))
    }

    fn config(&self, free: bool) -> LinearMotionConfig {
        let p = self.settings.profile;
        LinearMotionConfig {
            max_speed_mps: if free {
                p.free_speed_mps
            } else {
                p.contact_speed_mps
            },
            max_angular_speed_radps: if free { 1.5 } else { 0.5 },
            max_joint_speed_radps: if free { p.free_joint_speed_radps } else { PI },
            time_scaling: TimeScaling::MinimumJerk,
        }
    }

    /// Plays a trajectory's samples (the first is the current state), the fingers going to
    /// `opening_to`, the in-hand motion following `progress` (from, to).
    fn play(
        &mut self,
        samples: Vec<crate::robot::JointSample>,
        opening_to: Option<f64>,
        progress: (f64, f64),
    ) -> Flow<()> {
        if self.first_motion_ns.is_none() {
            self.first_motion_ns = Some(self.t_ns);
        }
        let n = samples.len().saturating_sub(1).max(1);
        let from = self.opening_m;
        for (k, s) in samples.into_iter().enumerate().skip(1) {
            let f = k as f64 / n as f64;
            self.q = s.q_rad;
            self.tcp = s.base_from_tcp;
            if let Some(to) = opening_to {
                self.opening_m = from + (to - from) * f;
            }
            let pr = progress.0 + (progress.1 - progress.0) * f;
            if let Some(held) = &mut self.held {
                held.extra = self.in_hand.at(pr);
            }
            self.tick()?;
            self.check_slip_drop(pr);
        }
        Ok(())
    }

    /// A vertical or straight Cartesian move at contact speed.
    fn linear(
        &mut self,
        goal: Isometry3<f64>,
        opening_to: Option<f64>,
        progress: (f64, f64),
    ) -> Flow<()> {
        // Near a singularity a joint would jump between samples: slow down, as a controller
        // does, up to [`SLOWDOWNS`] times.
        self.goal = goal;
        let mut config = self.config(false);
        let mut traj = linear_motion(self.arm.as_ref(), &self.q, &goal, &config);
        for _ in 0..SLOWDOWNS {
            if traj.is_ok() {
                break;
            }
            config.max_speed_mps /= 2.0;
            config.max_angular_speed_radps /= 2.0;
            traj = linear_motion(self.arm.as_ref(), &self.q, &goal, &config);
        }
        // Still no straight line (a redundant arm's numeric IK can swing through its null
        // space): a slow joint-space move between the two ends, a few millimetres off the line.
        let traj = match traj {
            Ok(t) => t,
            Err(e) => self
                .slow_joint_move(&goal)
                .map_err(|_| self.motion_error(e))?,
        };
        self.play(traj.samples, opening_to, progress)
    }

    fn slow_joint_move(
        &self,
        goal: &Isometry3<f64>,
    ) -> Result<crate::robot::JointTrajectory, crate::robot::RobotError> {
        let q_goal = self.ik_far(goal)?;
        let config = LinearMotionConfig {
            max_joint_speed_radps: CONTACT_JOINT_SPEED_RADPS,
            ..self.config(false)
        };
        joint_motion(self.arm.as_ref(), &self.q, &q_goal, &config)
    }

    /// IK for a goal far from the current pose: directly, else along the straight line to it
    /// (each solve seeded by the previous one; a numeric solver converges from a near seed),
    /// else from the home configuration.
    fn ik_far(&self, goal: &Isometry3<f64>) -> Result<Vec<f64>, crate::robot::RobotError> {
        let direct = self.arm.ik(goal, &self.q);
        if direct.is_ok() {
            return direct;
        }
        const STEPS: usize = 12;
        let mut seed = self.q.clone();
        let mut chained = Ok(seed.clone());
        for k in 1..=STEPS {
            let pose = crate::robot::trajectory::interpolate_pose(
                &self.tcp,
                goal,
                k as f64 / STEPS as f64,
            );
            chained = self.arm.ik(&pose, &seed);
            match &chained {
                Ok(q) => seed = q.clone(),
                Err(_) => break,
            }
        }
        if chained.is_ok() {
            return chained;
        }
        // From home turned towards the goal (the first joint of both arms turns about base z),
        // then from home itself.
        // then with the last joint turned either way (a numeric solver stalls at its limits).
        let mut towards = self.arm.home_rad().to_vec();
        towards[0] = goal.translation.y.atan2(goal.translation.x);
        let last = towards.len() - 1;
        let mut seeds = vec![towards.clone(), self.arm.home_rad().to_vec()];
        for turn in [-1.2, 1.2] {
            let mut seed = towards.clone();
            seed[last] += turn;
            seeds.push(seed);
        }
        seeds
            .iter()
            .find_map(|seed| self.arm.ik(goal, seed).ok())
            .map_or(direct, Ok)
    }

    /// A free-space joint move to the configuration reaching `goal`.
    fn joint_to(
        &mut self,
        goal: Isometry3<f64>,
        opening_to: Option<f64>,
        progress: (f64, f64),
    ) -> Flow<()> {
        self.goal = goal;
        let q_goal = self.ik_far(&goal).map_err(|e| self.motion_error(e))?;
        let traj = joint_motion(self.arm.as_ref(), &self.q, &q_goal, &self.config(true))
            .map_err(|e| self.motion_error(e))?;
        self.play(traj.samples, opening_to, progress)
    }

    /// The slide of `grasp_slip` reaching [`SLIP_DROP_M`]: the brick falls onto what is below
    /// and the fingers close on nothing (the FSM notices at the end of the phase).
    fn check_slip_drop(&mut self, progress: f64) {
        let InHand::Slide { metres } = self.in_hand else {
            return;
        };
        if metres * progress.clamp(0.0, 1.0) < SLIP_DROP_M {
            return;
        }
        let Some(held) = self.held.take() else {
            return;
        };
        for &b in &held.bricks {
            let pose = self.world[b].base_from_body;
            let yaw = pose.rotation.euler_angles().2;
            self.lay_loose(b, pose.translation.x, pose.translation.y, yaw);
        }
        self.in_hand = InHand::None;
        self.opening_m = 0.0;
    }

    /// Brick `b` comes to rest flat and loose at (x, y) in `base`, on the stud tops at the
    /// plates' height, turned `yaw` about z.
    fn lay_loose(&mut self, b: usize, x: f64, y: f64, yaw: f64) {
        let z = self.settings.base_from_assembly_plate.translation.z
            + STUD_HEIGHT_M
            + self.bricks[b].height_m / 2.0;
        self.world[b] = BrickPose {
            base_from_body: yaw_pose([x, y, z], yaw),
            attached: Attached::Loose,
        };
    }

    fn faults_at(&self, step: usize) -> Vec<Fault> {
        self.settings
            .faults
            .iter()
            .filter(|f| f.step == step)
            .copied()
            .collect()
    }
}

/// The fault of `mode` among `faults`, if any.
fn find(faults: &[Fault], mode: FaultMode) -> Option<Fault> {
    faults.iter().find(|f| f.mode == mode).copied()
}

/// Off-centre closure tilts the brick by this much per metre of offset (deg/m).
const OFF_CENTER_TILT_DEG_PER_M: f64 = 800.0;
/// A grasp above the centre lets the brick pivot by this much per metre (deg/m).
const HIGH_GRASP_PIVOT_DEG_PER_M: f64 = 1200.0;
/// A slide in the fingers narrows the grasp by this fraction of its length.
const SLIP_WIDTH_CHANGE: f64 = 0.15;

/// Extent of a brick along a horizontal direction of its body frame.
fn extent_along(info: &BrickInfo, pitch_m: f64, dir_body: &Vector3<f64>) -> f64 {
    dir_body.x.abs() * info.studs[0] as f64 * pitch_m
        + dir_body.y.abs() * info.studs[1] as f64 * pitch_m
}

fn horizontal(v: Vector3<f64>) -> Vector3<f64> {
    let h = Vector3::new(v.x, v.y, 0.0);
    if h.norm() < 1e-9 {
        Vector3::x()
    } else {
        h.normalize()
    }
}

/// What one action's grasp aims at on one attempt.
struct Aim {
    point: Point3<f64>,
    closing: Vector3<f64>,
    /// Width between the fingers' contact faces, or `None` when they close on nothing.
    object_width_m: Option<f64>,
}

impl<'a> Exec<'a> {
    fn label(&mut self, step: usize, brick: usize, fault: &Fault, detail: String) {
        self.out.faults.push(FaultLabel {
            stamp_nanos: self.t_ns,
            step: step as u32,
            brick: self.bricks[brick].name.clone(),
            mode: fault.mode.name().to_string(),
            magnitude: fault.magnitude,
            detail,
        });
    }

    fn fault_detail(fault: &Fault) -> String {
        let m = fault.magnitude;
        match fault.mode {
            FaultMode::OffCenterClosure => {
                format!("grasp {:.1} mm off centre along the closing axis", m * 1e3)
            }
            FaultMode::HighGraspPoint => {
                format!("fingers close {:.1} mm above the brick's centre", m * 1e3)
            }
            FaultMode::SmallPartTilt => format!("brick tilted {m:.1} deg"),
            FaultMode::AccumulatedOffset => format!(
                "placement off by {:.2} mm per step from here to the end",
                m * 1e3
            ),
            FaultMode::GraspSlip => format!("brick slides {:.1} mm in the fingers", m * 1e3),
            FaultMode::MissedGrasp => format!("{} grasp(s) close on nothing", fault.count()),
            FaultMode::IncompleteInsertion => format!("brick rests {:.1} mm above seated", m * 1e3),
            FaultMode::PressTopple => format!(
                "the press knocks {} brick(s) off the structure",
                fault.count()
            ),
            FaultMode::PhantomDetection => format!(
                "{} specular highlight(s) taken for a white brick",
                fault.count()
            ),
            FaultMode::Timeout => "perception stalls until the time limit".to_string(),
        }
    }

    /// A free spot on the pick plate near `pose` where a glare can pass for a brick.
    fn glare_spot(&self, pose: &Isometry3<f64>, height_m: f64) -> [f64; 3] {
        let bottom = pose.translation.z - height_m / 2.0;
        let c = pose.translation.vector;
        let free = |p: &Vector3<f64>| {
            self.world
                .iter()
                .all(|b| (b.base_from_body.translation.vector - p).xy().norm() > 0.05)
        };
        for k in 0..16 {
            let a = k as f64 * PI / 8.0;
            for r in [0.06, 0.09, 0.12] {
                let p = Vector3::new(c.x + r * a.cos(), c.y + r * a.sin(), bottom);
                if free(&p) {
                    return [p.x, p.y, p.z];
                }
            }
        }
        [c.x + 0.06, c.y, bottom]
    }

    /// Where attempt `attempt` aims: at a glare, beside the brick (a miss), or at the brick
    /// with the fault's offset.
    fn aim(&self, action: &Action, faults: &[Fault], phantom: bool, miss: bool) -> Aim {
        let pose = self.world[action.grasped].base_from_body;
        let info = &self.bricks[action.grasped];
        let closing = horizontal(pose.rotation * action.closing_in_body);
        let nominal = pose * Point3::from(action.grasp_in_body);
        if phantom {
            let g = self
                .glare
                .first()
                .copied()
                .unwrap_or([nominal.x, nominal.y, nominal.z]);
            return Aim {
                point: Point3::new(g[0], g[1], g[2] + info.height_m / 2.0),
                closing: Vector3::x(),
                object_width_m: None,
            };
        }
        if miss {
            let perp = Vector3::z().cross(&closing);
            let perp_body = pose.rotation.inverse() * perp;
            let shift = extent_along(info, self.settings.pitch_m, &perp_body) / 2.0 + 0.02;
            return Aim {
                point: nominal + perp * shift,
                closing,
                object_width_m: None,
            };
        }
        let mut point = nominal;
        if let Some(f) = find(faults, FaultMode::OffCenterClosure) {
            point += closing * f.magnitude;
        }
        if let Some(f) = find(faults, FaultMode::HighGraspPoint) {
            point.z += f.magnitude;
        }
        Aim {
            point,
            closing,
            object_width_m: Some(action.width_m),
        }
    }

    /// Of the two finger orders (the TCP turned by π about its approach axis), the one that
    /// keeps the wrist nearest its home orientation both at the grasp and at the place: the
    /// arm's last joint has limits (the Panda's ±2.9 rad), so the choice is made at the pick.
    fn choose_grasp(&self, aim: &Aim, action: &Action) -> Isometry3<f64> {
        let home = self.arm.fk(self.arm.home_rad()).unwrap_or(self.tcp);
        let first = grasp_tcp(aim.point, aim.closing, &home);
        let flipped = first * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
        let pose = self.world[action.grasped].base_from_body;
        let cost = |tcp: &Isometry3<f64>| {
            let place = action.targets[0] * (pose.inverse() * tcp);
            tcp.rotation
                .angle_to(&home.rotation)
                .max(place.rotation.angle_to(&home.rotation))
        };
        if cost(&first) <= cost(&flipped) {
            first
        } else {
            flipped
        }
    }

    /// The in-hand motion of the step's fault, in the TCP frame.
    fn in_hand_motion(faults: &[Fault]) -> InHand {
        if let Some(f) = find(faults, FaultMode::OffCenterClosure) {
            return InHand::Tilt {
                axis: Vector3::x(),
                angle_rad: (f.magnitude * OFF_CENTER_TILT_DEG_PER_M).to_radians(),
                grows: true,
            };
        }
        if let Some(f) = find(faults, FaultMode::HighGraspPoint) {
            return InHand::Tilt {
                axis: Vector3::y(),
                angle_rad: (f.magnitude * HIGH_GRASP_PIVOT_DEG_PER_M).to_radians(),
                grows: true,
            };
        }
        if let Some(f) = find(faults, FaultMode::SmallPartTilt) {
            return InHand::Tilt {
                axis: Vector3::x(),
                angle_rad: f.magnitude.to_radians(),
                grows: false,
            };
        }
        if let Some(f) = find(faults, FaultMode::GraspSlip) {
            return InHand::Slide {
                metres: f.magnitude,
            };
        }
        InHand::None
    }

    /// Where the grasped brick comes to rest at its target `t` under the step's faults.
    fn resting_pose(
        &self,
        action: &Action,
        faults: &[Fault],
        t: &Isometry3<f64>,
    ) -> Isometry3<f64> {
        let info = &self.bricks[action.grasped];
        let p = self.settings.pitch_m;
        let closing = horizontal(t.rotation * action.closing_in_body);
        let perp = Vector3::z().cross(&closing);
        let across =
            |dir: &Vector3<f64>| extent_along(info, p, &(t.rotation.inverse() * dir)) / 2.0;
        let mut pose = *t;
        if action.destination == Destination::Assembly {
            pose = Isometry3::from_parts(
                Translation3::from(pose.translation.vector + self.cumulative_offset),
                pose.rotation,
            );
        }
        if let Some(f) = find(faults, FaultMode::OffCenterClosure) {
            pose = Isometry3::from_parts(
                Translation3::from(pose.translation.vector + closing * f.magnitude / 2.0),
                pose.rotation,
            );
            let angle = (f.magnitude * OFF_CENTER_TILT_DEG_PER_M).to_radians();
            pose = tilted_rest(&pose, perp, angle, across(&closing), info.height_m);
        }
        if let Some(f) = find(faults, FaultMode::HighGraspPoint) {
            let angle = (f.magnitude * HIGH_GRASP_PIVOT_DEG_PER_M).to_radians();
            pose = tilted_rest(&pose, closing, angle, across(&perp), info.height_m);
        }
        if let Some(f) = find(faults, FaultMode::SmallPartTilt) {
            pose = tilted_rest(
                &pose,
                perp,
                f.magnitude.to_radians(),
                across(&closing),
                info.height_m,
            );
        }
        if let Some(f) = find(faults, FaultMode::IncompleteInsertion) {
            pose = lifted(&pose, f.magnitude);
        }
        pose
    }

    /// The press knocks up to `count` of the placed bricks (latest first, never one that
    /// carries another, nor one under the bricks being pressed, `keep`: the press holds it
    /// down) off the structure: they land flat beside it.
    fn topple(&mut self, count: usize, placed: &[usize], keep: &[usize]) -> usize {
        let assembly: Vec<usize> = placed
            .iter()
            .copied()
            .filter(|&b| self.world[b].attached == Attached::Assembly && !keep.contains(&b))
            .collect();
        if assembly.is_empty() {
            return 0;
        }
        let centre = assembly.iter().fold(Vector3::zeros(), |acc, &b| {
            acc + self.world[b].base_from_body.translation.vector
        }) / assembly.len() as f64;
        let mut knocked = 0;
        for &b in assembly.iter().rev() {
            if knocked == count {
                break;
            }
            let pos = self.world[b].base_from_body.translation.vector;
            let covered = assembly.iter().chain(keep).any(|&o| {
                let q = self.world[o].base_from_body.translation.vector;
                o != b
                    && (self.world[o].attached == Attached::Assembly || keep.contains(&o))
                    && q.z > pos.z + 0.01
                    && (q - pos).xy().norm() < 0.05
            });
            if covered {
                continue;
            }
            let dir_angle = self.rng.random_range(-PI..PI);
            let r = 0.08 + self.rng.random_range(0.0..0.04);
            let yaw = self.rng.random_range(-PI..PI);
            let (x, y) = (
                centre.x + r * dir_angle.cos(),
                centre.y + r * dir_angle.sin(),
            );
            self.lay_loose(b, x, y, yaw);
            knocked += 1;
        }
        knocked
    }

    fn max_opening(&self) -> f64 {
        self.gripper.max_opening_m()
    }

    /// One pick-and-place cycle with its local retries.
    fn run_action(&mut self, k: usize, action: &Action, placed: &mut Vec<usize>) -> Flow<()> {
        self.step = k;
        self.current_brick = action.grasped;
        let faults = self.faults_at(k);
        let p = self.settings.profile.clone();
        for f in &faults {
            self.label(k, action.grasped, f, Self::fault_detail(f));
        }
        if let Some(f) = find(&faults, FaultMode::AccumulatedOffset) {
            self.offset_step_m = Some(f.magnitude);
        }
        if let (Destination::Assembly, Some(m)) = (action.destination, self.offset_step_m) {
            self.cumulative_offset += self.offset_direction * m;
        }
        if find(&faults, FaultMode::Timeout).is_some() {
            self.event(k, "PERCEIVE", 1, "ok", "waiting for detections".into());
            loop {
                self.tick()?;
            }
        }
        let mut misses = find(&faults, FaultMode::MissedGrasp).map_or(0, |f| f.count());
        let mut phantoms = find(&faults, FaultMode::PhantomDetection).map_or(0, |f| f.count());
        if phantoms > 0 {
            let pose = self.world[action.grasped].base_from_body;
            self.glare = vec![self.glare_spot(&pose, self.bricks[action.grasped].height_m)];
        }
        let mut attempt = 1u32;
        let nominal_tcp = loop {
            self.event(k, "PERCEIVE", attempt, "ok", String::new());
            self.wait(
                p.perceive_s + p.perceive_per_brick_s * self.bricks.len() as f64,
                None,
            )?;
            let aim = self.aim(action, &faults, phantoms > 0, phantoms == 0 && misses > 0);
            let grasp = self.choose_grasp(&aim, action);
            let hover = lifted(&grasp, p.hover_m);
            let pre_open = (action.width_m + 2.0 * PREGRASP_CLEARANCE_M).min(self.max_opening());
            self.event(k, "PREGRASP", attempt, "ok", String::new());
            if self.tcp.translation.z < hover.translation.z - 0.02 {
                let up = lifted(&self.tcp, p.hover_m);
                self.linear(up, None, (0.0, 0.0))?;
            }
            self.joint_to(hover, Some(pre_open), (0.0, 0.0))?;
            self.event(k, "DESCENDTOGRASP", attempt, "ok", String::new());
            self.linear(grasp, None, (0.0, 0.0))?;
            self.event(k, "GRASP", attempt, "ok", String::new());
            let closed = self
                .gripper
                .closed_opening_m(aim.object_width_m, DEFAULT_GRASP_COMPLIANCE_M)
                .map_err(|e| self.motion_error(e))?;
            self.gripper_to(closed)?;
            self.wait(p.settle_s, None)?;
            if aim.object_width_m.is_some() {
                let pose = self.world[action.grasped].base_from_body;
                let nominal_point = pose * Point3::from(action.grasp_in_body);
                break grasp_tcp(nominal_point, aim.closing, &grasp);
            }
            let detail = format!("closed on nothing: width {:.1} mm", self.opening_m * 1e3);
            if attempt > p.max_retries {
                self.event(k, "GRASP", attempt, "failed", detail.clone());
                return Err(Stop::Failed(format!(
                    "step {k}: {detail} after {attempt} attempts"
                )));
            }
            self.event(k, "GRASP", attempt, "retry", detail);
            self.gripper_to(pre_open)?;
            if phantoms > 0 {
                phantoms -= 1;
                if phantoms == 0 {
                    self.glare.clear();
                }
            } else {
                misses = misses.saturating_sub(1);
            }
            attempt += 1;
        };
        self.carry_and_place(k, action, &faults, nominal_tcp, attempt, placed)
    }

    /// LIFT … RETREAT of a grasped action.
    fn carry_and_place(
        &mut self,
        k: usize,
        action: &Action,
        faults: &[Fault],
        nominal_tcp: Isometry3<f64>,
        attempt: u32,
        placed: &mut Vec<usize>,
    ) -> Flow<()> {
        let p = self.settings.profile.clone();
        let grasped_pose = self.world[action.grasped].base_from_body;
        let body_from_tcp = grasped_pose.inverse() * nominal_tcp;
        let tcp_inv = self.tcp.inverse();
        self.held = Some(Held {
            bricks: action.carried.clone(),
            tcp_from_body: action
                .carried
                .iter()
                .map(|&b| tcp_inv * self.world[b].base_from_body)
                .collect(),
            extra: Isometry3::identity(),
        });
        for &b in &action.carried {
            self.world[b].attached = Attached::Gripper;
        }
        self.in_hand = Self::in_hand_motion(faults);
        self.event(k, "LIFT", attempt, "ok", String::new());
        let up = lifted(&self.tcp, p.hover_m);
        self.linear(up, None, (0.0, 0.5))?;
        if let InHand::Slide { metres } = self.in_hand {
            let narrower = (self.opening_m - SLIP_WIDTH_CHANGE * metres.min(SLIP_DROP_M)).max(0.0);
            self.gripper_to(narrower)?;
        }
        self.event(k, "PREPLACE", attempt, "ok", String::new());
        let place_tcp = action.targets[0] * body_from_tcp;
        let place_tcp = Isometry3::from_parts(
            Translation3::from(place_tcp.translation.vector + self.cumulative_offset),
            place_tcp.rotation,
        );
        self.joint_to(lifted(&place_tcp, p.hover_m), None, (0.5, 1.0))?;
        if self.held.is_none() {
            let detail = format!("object lost: width {:.1} mm", self.opening_m * 1e3);
            self.event(k, "PREPLACE", attempt, "failed", detail.clone());
            return Err(Stop::Failed(format!("step {k}: {detail}")));
        }
        self.event(k, "DESCENDTOPLACE", attempt, "ok", String::new());
        self.linear(place_tcp, None, (1.0, 1.0))?;
        if let Some(f) = find(faults, FaultMode::PressTopple) {
            self.topple(f.count(), placed, &action.carried);
        }
        self.event(k, "RELEASE", attempt, "ok", String::new());
        self.release(action, faults, placed);
        let open = (action.width_m + 2.0 * PREGRASP_CLEARANCE_M).min(self.max_opening());
        self.gripper_to(open)?;
        self.wait(p.settle_s, None)?;
        self.last_release_ns = self.t_ns;
        self.event(k, "RETREAT", attempt, "ok", String::new());
        self.linear(lifted(&place_tcp, p.hover_m), None, (1.0, 1.0))
    }

    /// The fingers let go: the carried bricks come to rest (snapped, or as the fault says).
    fn release(&mut self, action: &Action, faults: &[Fault], placed: &mut Vec<usize>) {
        self.held = None;
        self.in_hand = InHand::None;
        let rest = self.resting_pose(action, faults, &action.targets[0]);
        let delta = rest * action.targets[0].inverse();
        let attached = match action.destination {
            Destination::Assembly => Attached::Assembly,
            Destination::Staging => Attached::Pick,
        };
        for (&b, t) in action.carried.iter().zip(&action.targets) {
            self.world[b] = BrickPose {
                base_from_body: delta * t,
                attached,
            };
            if !placed.contains(&b) && attached == Attached::Assembly {
                placed.push(b);
            }
        }
    }
}

/// Runs the executed plan from the arm's home configuration. `initial` holds every brick's
/// starting pose (spec order), `bricks` what each is.
pub fn execute(
    actions: &[Action],
    initial: &[Isometry3<f64>],
    bricks: &[BrickInfo],
    settings: &ExecSettings<'_>,
) -> Result<Timeline, SynthError> {
    if !(settings.camera_rate_hz.is_finite()
        && settings.camera_rate_hz > 0.0
        && settings.camera_rate_hz <= 120.0)
    {
        return Err(SynthError::Config(format!(
            "camera rate {} Hz is outside (0, 120]",
            settings.camera_rate_hz
        )));
    }
    if !(settings.time_limit_s.is_finite()
        && settings.time_limit_s > 0.0
        && settings.time_limit_s <= 3600.0)
    {
        return Err(SynthError::Config(format!(
            "time limit {} s is outside (0, 3600]",
            settings.time_limit_s
        )));
    }
    let arm = arm_with_tcp(settings.robot);
    let q = arm.home_rad().to_vec();
    let tcp = arm.fk(&q).map_err(|e| SynthError::Motion {
        step: 0,
        brick: String::new(),
        phase: "home",
        goal_m: [0.0; 3],
        cause: Box::new(e),
    })?;
    let gripper = settings.robot.gripper();
    let rate = arm.joint_state_rate_hz();
    let mut joint_names: Vec<String> = arm.joint_names().iter().map(|s| s.to_string()).collect();
    joint_names.extend(gripper.joint_names().iter().map(|s| s.to_string()));
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed ^ 0x005E_ED0F_FA17);
    let angle = rng.random_range(-PI..PI);
    let mut exec = Exec {
        tool0_from_tcp: tool0_from_tcp(settings.robot),
        arm,
        gripper,
        settings,
        bricks,
        dt_ns: (1e9 / rate).round() as i64,
        t_ns: settings.start_ns,
        q,
        tcp,
        opening_m: gripper.max_opening_m(),
        world: initial
            .iter()
            .map(|&p| BrickPose {
                base_from_body: p,
                attached: Attached::Pick,
            })
            .collect(),
        held: None,
        in_hand: InHand::None,
        glare: Vec::new(),
        next_frame_ns: settings.start_ns,
        frame_period_ns: 1e9 / settings.camera_rate_hz,
        frame_index: 0,
        limit_ns: settings.start_ns + secs_to_ns(settings.time_limit_s),
        rng,
        cumulative_offset: Vector3::zeros(),
        offset_direction: Vector3::new(angle.cos(), angle.sin(), 0.0),
        offset_step_m: None,
        first_motion_ns: None,
        last_release_ns: settings.start_ns,
        out: Timeline {
            start_ns: settings.start_ns,
            end_ns: settings.start_ns,
            joint_names,
            joints: Vec::new(),
            events: Vec::new(),
            frames: Vec::new(),
            faults: Vec::new(),
            status: RunStatus::Done,
            manipulation_s: 0.0,
        },
        goal: tcp,
        step: 0,
        current_brick: 0,
        phase: "PLAN",
    };
    exec.run(actions)?;
    Ok(exec.out)
}

impl<'a> Exec<'a> {
    /// A joint move back to the home configuration itself (not to some other IK branch of its
    /// TCP pose).
    fn go_home(&mut self) -> Flow<()> {
        self.phase = "home";
        let home_q = self.arm.home_rad().to_vec();
        self.goal = self.arm.fk(&home_q).map_err(|e| self.motion_error(e))?;
        let traj = joint_motion(self.arm.as_ref(), &self.q, &home_q, &self.config(true))
            .map_err(|e| self.motion_error(e))?;
        self.play(traj.samples, None, (1.0, 1.0))
    }

    fn run(&mut self, actions: &[Action]) -> Result<(), SynthError> {
        self.record_sample().map_err(stop_to_error)?;
        let p = self.settings.profile.clone();
        self.event(0, "PLAN", 1, "ok", format!("{} steps", actions.len()));
        let plan_s = p.plan_base_s + p.plan_per_brick_s * self.bricks.len() as f64;
        let mut status = self.wait(plan_s, None).map(|_| ());
        let mut placed = Vec::new();
        if status.is_ok() {
            for (k, action) in actions.iter().enumerate() {
                status = self.run_action(k, action, &mut placed);
                if status.is_err() {
                    break;
                }
            }
        }
        // The structure is built: the arm goes home, out of the camera's view of it.
        if status.is_ok() {
            status = self.go_home();
        }
        let last_step = self.step;
        match status {
            Ok(()) => {
                self.event(last_step, "DONE", 1, "ok", String::new());
                self.out.status = RunStatus::Done;
            }
            Err(Stop::Timeout) => {
                let detail = format!(
                    "timeout: time limit {} s reached",
                    self.settings.time_limit_s
                );
                self.event(last_step, "FAILED", 1, "failed", detail.clone());
                self.out.status = RunStatus::Failed(detail);
            }
            Err(Stop::Failed(detail)) => {
                self.event(last_step, "FAILED", 1, "failed", detail.clone());
                self.out.status = RunStatus::Failed(detail);
            }
            Err(Stop::Error(e)) => return Err(e),
        }
        self.limit_ns = i64::MAX;
        self.held = None;
        self.wait(TAIL_S, None).map_err(stop_to_error)?;
        self.out.end_ns = self.t_ns;
        self.out.manipulation_s = self
            .first_motion_ns
            .map_or(0.0, |t0| (self.last_release_ns - t0).max(0) as f64 / 1e9);
        Ok(())
    }
}

fn stop_to_error(stop: Stop) -> SynthError {
    match stop {
        Stop::Error(e) => e,
        Stop::Timeout => SynthError::Config("time limit reached while recording the tail".into()),
        Stop::Failed(d) => SynthError::Config(d),
    }
}
