//! Steps and phases of a run: the state machine's transitions, read from `/assembly/event` when
//! it was recorded, else inferred from the robot's own signals (hand-written: no crate segments
//! a pick-and-place trajectory).
//!
//! Inference reads the arm's motions and the fingers' motions from [`Signals`]. A motion starts
//! at the last still sample before the arm moves and ends at the sample where it stops (a
//! minimum-jerk move starts and ends at rest, so consecutive moves are split where the arm is
//! still, or where its speed dips to under a hundredth of the move's peak). A *descent* is a
//! motion that lowers the TCP by more than 10 mm while moving it less than 5 mm sideways; any
//! other motion is a lift or a transport. Every attempt of a step then reads:
//!
//! ```text
//! still (PERCEIVE) · motions up to a descent (PREGRASP) · the descent (DESCENDTOGRASP)
//!   · fingers close (GRASP) ─┬─ closed on nothing: fingers reopen (GRASP retry) → next attempt
//!                            └─ on a brick: motion (LIFT) · [fingers narrow] · motion (PREPLACE)
//!                               · descent (DESCENDTOPLACE) · fingers open (RELEASE) · motion (RETREAT)
//! ```
//!
//! After the last step, a motion not followed by a descent is the way home (DONE at its end).
//! A step that stands still for `replay.timeout_idle_s` without moving on has timed out; a
//! recording that ends inside a step leaves it cut (a warning). Without events, the first
//! step's PERCEIVE cannot be told from PLAN (the robot is still through both): it is placed at
//! the first motion, and planning time, which counts both, is unaffected.

use crate::msg::ExecutionEvent;
use crate::pipeline::ReplaySettings;

use super::signals::{Sample, Signals};

/// A descent lowers the TCP by more than this (m) …
const DESCENT_MIN_DROP_M: f64 = 0.010;
/// … while moving it sideways by less than this (m).
const DESCENT_MAX_SIDEWAYS_M: f64 = 0.005;
/// A run of motion is widened over ramps whose joint change is above this fraction of the
/// still threshold.
const RAMP_FRACTION: f64 = 1e-3;
/// A motion is split where its joint speed dips under this fraction of its peak.
const SPLIT_FRACTION: f64 = 0.01;

/// A state of the execution state machine (`duplo_msgs/ExecutionEvent`'s `STATE_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum State {
    Plan,
    Perceive,
    Pregrasp,
    DescendToGrasp,
    Grasp,
    Lift,
    Preplace,
    DescendToPlace,
    Release,
    Retreat,
    Done,
    Failed,
}

impl State {
    pub const ALL: [State; 12] = [
        State::Plan,
        State::Perceive,
        State::Pregrasp,
        State::DescendToGrasp,
        State::Grasp,
        State::Lift,
        State::Preplace,
        State::DescendToPlace,
        State::Release,
        State::Retreat,
        State::Done,
        State::Failed,
    ];

    /// The name the events use (`PREGRASP`, …).
    pub fn name(self) -> &'static str {
        ExecutionEvent::STATES[self as usize]
    }

    pub fn from_name(name: &str) -> Option<State> {
        State::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Whether the robot moves in this state (PLAN and PERCEIVE are planning time).
    pub fn is_motion(self) -> bool {
        !matches!(
            self,
            State::Plan | State::Perceive | State::Done | State::Failed
        )
    }
}

/// How a state ended (`ok`, `retry`, `failed`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Ok,
    Retry,
    Failed,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Ok => "ok",
            Outcome::Retry => "retry",
            Outcome::Failed => "failed",
        }
    }

    fn from_name(name: &str) -> Outcome {
        match name {
            "retry" => Outcome::Retry,
            "failed" => Outcome::Failed,
            _ => Outcome::Ok,
        }
    }
}

/// One transition: at `t_ns`, `step`'s `attempt` entered `state`.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub t_ns: i64,
    pub step: usize,
    pub attempt: u32,
    pub state: State,
    pub result: Outcome,
    /// The brick the event names (empty when inferred).
    pub brick: String,
    pub detail: String,
}

/// Where the transitions came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    Events,
    Inferred,
}

impl Source {
    pub fn name(self) -> &'static str {
        match self {
            Source::Events => "events",
            Source::Inferred => "inferred",
        }
    }
}

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepEnd {
    /// Placed and released, the gripper retreated.
    Completed,
    /// Every attempt closed on nothing.
    GraspFailed,
    /// The brick left the fingers while carried.
    ObjectLost,
    /// The robot stood still until the time limit.
    TimedOut,
    /// The recording ends inside the step.
    Cut,
}

impl StepEnd {
    pub fn name(self) -> &'static str {
        match self {
            StepEnd::Completed => "completed",
            StepEnd::GraspFailed => "grasp_failed",
            StepEnd::ObjectLost => "object_lost",
            StepEnd::TimedOut => "timed_out",
            StepEnd::Cut => "cut",
        }
    }
}

/// A phase: a transition and the time until the next one.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    pub step: usize,
    pub attempt: u32,
    pub state: State,
    pub result: Outcome,
    pub start_ns: i64,
    pub end_ns: i64,
}

impl Phase {
    pub fn seconds(&self) -> f64 {
        (self.end_ns - self.start_ns) as f64 / 1e9
    }
}

/// The steps and phases of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    pub source: Source,
    /// In time order.
    pub transitions: Vec<Transition>,
    /// End of the recording's joint states (the last phase ends here).
    pub end_ns: i64,
}

impl Timeline {
    /// From recorded events (time order by stamp).
    pub fn from_events(events: &[ExecutionEvent], end_ns: i64) -> Timeline {
        let mut transitions: Vec<Transition> = events
            .iter()
            .filter_map(|e| {
                Some(Transition {
                    t_ns: e.stamp_nanos,
                    step: e.step as usize,
                    attempt: e.attempt.max(1),
                    state: State::from_name(&e.state)?,
                    result: Outcome::from_name(&e.result),
                    brick: e.brick.clone(),
                    detail: e.detail.clone(),
                })
            })
            .collect();
        transitions.sort_by_key(|t| t.t_ns);
        let end_ns = end_ns.max(transitions.last().map_or(end_ns, |t| t.t_ns));
        Timeline {
            source: Source::Events,
            transitions,
            end_ns,
        }
    }

    /// Inferred from the arm's and the fingers' motions (see the module doc).
    pub fn infer(signals: &Signals, settings: &ReplaySettings) -> Timeline {
        Inference::new(signals, settings).run()
    }

    /// Every phase, each ending where the next transition starts.
    pub fn phases(&self) -> Vec<Phase> {
        (0..self.transitions.len())
            .filter_map(|i| self.phase_from(i))
            .collect()
    }

    /// The phase that transition `i` starts (none for DONE and FAILED).
    fn phase_from(&self, i: usize) -> Option<Phase> {
        let t = self.transitions.get(i)?;
        if matches!(t.state, State::Done | State::Failed) {
            return None;
        }
        Some(Phase {
            step: t.step,
            attempt: t.attempt,
            state: t.state,
            result: self.result_of(i),
            start_ns: t.t_ns,
            end_ns: self.transitions.get(i + 1).map_or(self.end_ns, |n| n.t_ns),
        })
    }

    /// A phase's outcome: a transition of the same state, step and attempt that follows it
    /// directly with `retry` or `failed` (GRASP then GRASP retry) carries it.
    fn result_of(&self, i: usize) -> Outcome {
        let t = &self.transitions[i];
        match self.transitions.get(i + 1) {
            Some(n)
                if n.state == t.state
                    && n.step == t.step
                    && n.attempt == t.attempt
                    && n.result != Outcome::Ok =>
            {
                n.result
            }
            _ => t.result,
        }
    }

    /// Indices of the steps that have a transition.
    pub fn steps(&self) -> Vec<usize> {
        let mut steps: Vec<usize> = self
            .transitions
            .iter()
            .filter(|t| !matches!(t.state, State::Plan | State::Done | State::Failed))
            .map(|t| t.step)
            .collect();
        steps.dedup();
        steps.sort_unstable();
        steps.dedup();
        steps
    }

    /// The first phase of `state` of `step` (any attempt when `attempt` is `None`, else the
    /// last attempt's).
    pub fn phase(&self, step: usize, state: State, attempt: Option<u32>) -> Option<Phase> {
        let mut of_step = (0..self.transitions.len()).filter(|&i| {
            let t = &self.transitions[i];
            t.step == step && t.state == state
        });
        let i = match attempt {
            Some(a) => of_step.find(|&i| self.transitions[i].attempt == a),
            None => of_step.next_back(),
        }?;
        self.phase_from(i)
    }

    /// Attempts of `step` (1 when it has none).
    pub fn attempts(&self, step: usize) -> u32 {
        self.transitions
            .iter()
            .filter(|t| t.step == step && t.state != State::Plan)
            .map(|t| t.attempt)
            .max()
            .unwrap_or(1)
    }

    /// The brick an event named for `step` (empty when inferred).
    pub fn brick(&self, step: usize) -> &str {
        self.transitions
            .iter()
            .find(|t| t.step == step && !t.brick.is_empty())
            .map_or("", |t| t.brick.as_str())
    }

    /// How `step` ended.
    pub fn step_end(&self, step: usize, settings: &ReplaySettings) -> StepEnd {
        let of_step: Vec<&Transition> =
            self.transitions.iter().filter(|t| t.step == step).collect();
        let failed = self
            .transitions
            .iter()
            .find(|t| t.state == State::Failed && t.step == step);
        if of_step.iter().any(|t| t.state == State::Retreat) {
            return StepEnd::Completed;
        }
        if let Some(f) = failed {
            if f.detail.contains("timeout") {
                return StepEnd::TimedOut;
            }
            if of_step
                .iter()
                .any(|t| t.state == State::Preplace && t.result == Outcome::Failed)
            {
                return StepEnd::ObjectLost;
            }
            if of_step
                .iter()
                .any(|t| t.state == State::Grasp && t.result == Outcome::Failed)
            {
                return StepEnd::GraspFailed;
            }
        }
        let last = of_step.last().map_or(self.end_ns, |t| t.t_ns);
        if of_step.last().is_some_and(|t| t.state == State::Perceive)
            && (self.end_ns - last) as f64 / 1e9 >= settings.timeout_idle_s
        {
            return StepEnd::TimedOut;
        }
        StepEnd::Cut
    }

    /// Planning time (s): every PLAN and PERCEIVE phase (the robot still while it perceives,
    /// reasons and plans), the first PLAN included.
    pub fn planning_s(&self) -> f64 {
        self.phases()
            .iter()
            .filter(|p| !p.state.is_motion())
            .map(Phase::seconds)
            .sum()
    }

    /// Manipulation time (s): from the first motion command to the end of the last release
    /// (the RETREAT that follows it).
    pub fn manipulation_s(&self) -> f64 {
        let first = self
            .transitions
            .iter()
            .find(|t| t.state.is_motion())
            .map(|t| t.t_ns);
        let last_release = self
            .transitions
            .iter()
            .rev()
            .find(|t| t.state == State::Retreat)
            .map(|t| t.t_ns);
        match (first, last_release) {
            (Some(a), Some(b)) if b > a => (b - a) as f64 / 1e9,
            _ => 0.0,
        }
    }
}

/// A span of samples in which the arm (or the fingers) moves.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Motion {
    start_ns: i64,
    end_ns: i64,
    /// Sample indices: the last still one before, the last moving one.
    from: usize,
    to: usize,
}

/// The arm's motions (see the module doc for where one starts and ends).
fn arm_motions(samples: &[Sample], still: f64) -> Vec<Motion> {
    let moving: Vec<bool> = samples.iter().map(|s| s.joint_step_rad > still).collect();
    let mut runs: Vec<(usize, usize)> = runs_of(&moving)
        .into_iter()
        .map(|(a, b)| extend_ramps(samples, a, b, still * RAMP_FRACTION))
        .collect();
    runs = runs
        .into_iter()
        .flat_map(|(a, b)| split_at_dips(samples, a, b))
        .collect();
    runs.into_iter()
        .map(|(a, b)| motion(samples, a, b))
        .collect()
}

/// Widens a moving run over the ramps at its ends: the samples just before and after it whose
/// joint change is under the still threshold yet above `floor` and shrinks away from the run
/// (a minimum-jerk move's first and last few milliseconds).
fn extend_ramps(samples: &[Sample], mut a: usize, mut b: usize, floor: f64) -> (usize, usize) {
    let step = |i: usize| samples[i].joint_step_rad;
    while a > 1 && step(a - 1) > floor && step(a - 1) <= step(a) {
        a -= 1;
    }
    while b + 1 < samples.len() && step(b + 1) > floor && step(b + 1) <= step(b) {
        b += 1;
    }
    (a, b)
}

/// The fingers' motions.
fn finger_motions(samples: &[Sample], still: f64) -> Vec<Motion> {
    let moving: Vec<bool> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| i > 0 && (s.opening_m - samples[i - 1].opening_m).abs() > still)
        .collect();
    runs_of(&moving)
        .into_iter()
        .map(|(a, b)| motion(samples, a, b))
        .collect()
}

fn motion(samples: &[Sample], a: usize, b: usize) -> Motion {
    let from = a.saturating_sub(1);
    Motion {
        start_ns: samples[from].t_ns,
        end_ns: samples[b].t_ns,
        from,
        to: b,
    }
}

/// Maximal runs of `true` (inclusive index pairs).
fn runs_of(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &f) in flags.iter().enumerate() {
        match (f, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i - 1));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, flags.len() - 1));
    }
    out
}

/// Splits a moving run at an interior local minimum of the joint speed under
/// [`SPLIT_FRACTION`] of the peaks on both sides of it (two moves joined without a still
/// sample: a slow lift straight into a fast transport).
fn split_at_dips(samples: &[Sample], a: usize, b: usize) -> Vec<(usize, usize)> {
    let speed = |i: usize| samples[i].joint_step_rad;
    let mut after_peak = vec![0.0; b - a + 2];
    for i in (a..=b).rev() {
        after_peak[i - a] = speed(i).max(after_peak[i - a + 1]);
    }
    let mut out = Vec::new();
    let mut start = a;
    let mut before_peak = 0.0_f64;
    for i in a + 1..b {
        before_peak = before_peak.max(speed(i - 1));
        let dip = speed(i) <= speed(i - 1) && speed(i) <= speed(i + 1);
        let low = speed(i) < SPLIT_FRACTION * before_peak.min(after_peak[i + 1 - a]);
        if dip && low {
            out.push((start, i));
            start = i + 1;
            before_peak = 0.0;
        }
    }
    out.push((start, b));
    out
}

/// Whether a motion lowers the TCP straight down (a descent).
fn is_descent(samples: &[Sample], m: &Motion) -> bool {
    let a = samples[m.from].tcp.translation.vector;
    let b = samples[m.to].tcp.translation.vector;
    let sideways = (b - a).xy().norm();
    a.z - b.z > DESCENT_MIN_DROP_M && sideways < DESCENT_MAX_SIDEWAYS_M
}

/// The inference's cursor over the motions.
struct Inference<'a> {
    samples: &'a [Sample],
    settings: &'a ReplaySettings,
    arm: Vec<Motion>,
    fingers: Vec<Motion>,
    next_arm: usize,
    out: Vec<Transition>,
    end_ns: i64,
}

impl<'a> Inference<'a> {
    fn new(signals: &'a Signals, settings: &'a ReplaySettings) -> Inference<'a> {
        let samples = signals.samples.as_slice();
        Inference {
            samples,
            settings,
            arm: arm_motions(samples, settings.still_joint_rad),
            fingers: finger_motions(samples, settings.still_gripper_m),
            next_arm: 0,
            out: Vec::new(),
            end_ns: signals.end_ns(),
        }
    }

    fn push(&mut self, t_ns: i64, step: usize, attempt: u32, state: State, result: Outcome) {
        self.out.push(Transition {
            t_ns,
            step,
            attempt,
            state,
            result,
            brick: String::new(),
            detail: String::new(),
        });
    }

    /// The first finger motion that starts in `[from, to)` while the arm is still.
    fn fingers_between(&self, from_ns: i64, to_ns: i64) -> Option<Motion> {
        self.fingers
            .iter()
            .find(|f| f.start_ns >= from_ns && f.start_ns < to_ns)
            .copied()
    }

    fn next_arm_start(&self) -> i64 {
        self.arm
            .get(self.next_arm)
            .map_or(self.end_ns, |m| m.start_ns)
    }

    fn opening_at(&self, t_ns: i64) -> f64 {
        let i = self.samples.partition_point(|s| s.t_ns <= t_ns);
        self.samples[i.saturating_sub(1)].opening_m
    }

    fn run(mut self) -> Timeline {
        let Some(first) = self.samples.first() else {
            return self.finish();
        };
        self.push(first.t_ns, 0, 1, State::Plan, Outcome::Ok);
        let mut idle_since = first.t_ns;
        let mut step = 0usize;
        while let Some(retreat_end) = self.step(step, idle_since) {
            idle_since = retreat_end;
            step += 1;
        }
        self.finish()
    }

    fn finish(self) -> Timeline {
        Timeline {
            source: Source::Inferred,
            transitions: self.out,
            end_ns: self.end_ns,
        }
    }

    /// One step from the still moment `idle_since`; the end of its retreat when it completed,
    /// `None` when the run ends in it (or before it: the way home).
    fn step(&mut self, step: usize, idle_since: i64) -> Option<i64> {
        let mut attempt = 1u32;
        let mut perceive_at = idle_since;
        loop {
            let Some(first) = self.arm.get(self.next_arm).copied() else {
                return self.idle_to_end(step, attempt, perceive_at);
            };
            // PREGRASP: motions up to a descent; none → the way home.
            let Some(descent) =
                (self.next_arm..self.arm.len()).find(|&k| is_descent(self.samples, &self.arm[k]))
            else {
                if step > 0 {
                    let home = self.arm.last().copied().unwrap_or(first);
                    self.next_arm = self.arm.len();
                    self.push(
                        home.end_ns,
                        step.saturating_sub(1),
                        1,
                        State::Done,
                        Outcome::Ok,
                    );
                    return None;
                }
                return self.idle_to_end(step, attempt, perceive_at);
            };
            let perceive = if step == 0 && attempt == 1 {
                first.start_ns
            } else {
                perceive_at
            };
            self.push(perceive, step, attempt, State::Perceive, Outcome::Ok);
            self.push(first.start_ns, step, attempt, State::Pregrasp, Outcome::Ok);
            let d = self.arm[descent];
            self.push(
                d.start_ns,
                step,
                attempt,
                State::DescendToGrasp,
                Outcome::Ok,
            );
            self.push(d.end_ns, step, attempt, State::Grasp, Outcome::Ok);
            self.next_arm = descent + 1;
            let after = self.next_arm_start();
            let Some(close) = self.fingers_between(d.end_ns, after) else {
                self.mark_cut();
                return None;
            };
            if self.opening_at(close.end_ns) < self.settings.empty_grasp_m {
                // Closed on nothing: reopened (a retry) or the step failed.
                match self.fingers_between(close.end_ns, after) {
                    Some(reopen) => {
                        self.push(reopen.start_ns, step, attempt, State::Grasp, Outcome::Retry);
                        perceive_at = reopen.end_ns;
                        attempt += 1;
                        continue;
                    }
                    None => {
                        self.push(close.end_ns, step, attempt, State::Grasp, Outcome::Failed);
                        self.push(close.end_ns, step, attempt, State::Failed, Outcome::Failed);
                        return None;
                    }
                }
            }
            return self.carry(step, attempt);
        }
    }

    /// LIFT … RETREAT of an attempt whose fingers hold a brick.
    fn carry(&mut self, step: usize, attempt: u32) -> Option<i64> {
        let lift = self.arm.get(self.next_arm).copied()?;
        self.push(lift.start_ns, step, attempt, State::Lift, Outcome::Ok);
        self.next_arm += 1;
        let Some(transport) = self.arm.get(self.next_arm).copied() else {
            self.mark_cut();
            return None;
        };
        self.push(
            transport.start_ns,
            step,
            attempt,
            State::Preplace,
            Outcome::Ok,
        );
        self.next_arm += 1;
        let lost = self
            .samples
            .get(transport.from..=transport.to)
            .is_some_and(|s| s.iter().any(|x| x.opening_m < self.settings.empty_grasp_m));
        if lost {
            self.push(
                transport.end_ns,
                step,
                attempt,
                State::Preplace,
                Outcome::Failed,
            );
            self.push(
                transport.end_ns,
                step,
                attempt,
                State::Failed,
                Outcome::Failed,
            );
            return None;
        }
        let Some(descent) = self.arm.get(self.next_arm).copied() else {
            self.mark_cut();
            return None;
        };
        self.push(
            descent.start_ns,
            step,
            attempt,
            State::DescendToPlace,
            Outcome::Ok,
        );
        self.push(descent.end_ns, step, attempt, State::Release, Outcome::Ok);
        self.next_arm += 1;
        let Some(retreat) = self.arm.get(self.next_arm).copied() else {
            self.mark_cut();
            return None;
        };
        self.push(retreat.start_ns, step, attempt, State::Retreat, Outcome::Ok);
        self.next_arm += 1;
        Some(retreat.end_ns)
    }

    /// No motion is left: the run ends still, in PERCEIVE (timed out when long enough).
    fn idle_to_end(&mut self, step: usize, attempt: u32, since: i64) -> Option<i64> {
        self.push(since, step, attempt, State::Perceive, Outcome::Ok);
        let still_s = (self.end_ns - since) as f64 / 1e9;
        if still_s >= self.settings.timeout_idle_s {
            // When the state machine gave up is not recorded: the stamp is the record's end.
            self.out.push(Transition {
                t_ns: self.end_ns,
                step,
                attempt,
                state: State::Failed,
                result: Outcome::Failed,
                brick: String::new(),
                detail: format!("timeout: still for {still_s:.1} s"),
            });
        }
        None
    }

    /// The recording ends inside the step: no motion is left to read.
    fn mark_cut(&mut self) {
        self.next_arm = self.arm.len();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    fn sample(t_ns: i64, z: f64, x: f64, opening_m: f64, step: f64) -> Sample {
        Sample {
            t_ns,
            tcp: Isometry3::translation(x, 0.0, z),
            opening_m,
            joint_step_rad: step,
        }
    }

    #[test]
    fn runs_and_splits_find_two_moves_joined_without_a_still_sample() {
        let speeds = [0.0, 0.1, 1.0, 0.1, 0.001, 0.2, 1.0, 0.2, 0.0];
        let samples: Vec<Sample> = speeds
            .iter()
            .enumerate()
            .map(|(i, &s)| sample(i as i64, 0.0, 0.0, 0.05, s))
            .collect();
        let moves = arm_motions(&samples, 1e-6);
        assert_eq!(moves.len(), 2, "{moves:?}");
        assert_eq!((moves[0].start_ns, moves[0].end_ns), (0, 4));
        assert_eq!((moves[1].start_ns, moves[1].end_ns), (4, 7));
    }

    #[test]
    fn a_descent_is_straight_down() {
        let samples = vec![
            sample(0, 0.10, 0.0, 0.05, 0.0),
            sample(1, 0.05, 0.001, 0.05, 0.1),
        ];
        let m = motion(&samples, 1, 1);
        assert!(is_descent(&samples, &m));
        let sideways = vec![
            sample(0, 0.10, 0.0, 0.05, 0.0),
            sample(1, 0.05, 0.02, 0.05, 0.1),
        ];
        assert!(!is_descent(&sideways, &motion(&sideways, 1, 1)));
    }
}
