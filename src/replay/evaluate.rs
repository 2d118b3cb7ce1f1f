//! `replay --evaluate`: how good is replay on a synth recording? The truth is the recording's
//! `/gt/*` and the state machine's `/assembly/event` (read here only, never by replay itself):
//!
//! - **labels**: each step's truth is the fault `/gt/fault` names for it, as the label it maps
//!   to ([`Label::of_fault_mode`]). Two faults show later than the step they are drawn at, and
//!   are scored where they first show: `accumulated_offset` at the first assembly placement from
//!   its step on (staging moves carry no offset), and `press_topple` only where `/gt/bricks`
//!   shows a brick knocked off (a press with nothing to knock over has no consequence). A step
//!   with no fault of its own that leaves a brick in the assembly area off the main structure
//!   by `/gt/bricks` (a placement an earlier offset carried off the lattice) has the truth
//!   `stability_violation`, by the same test the truth's violation rate uses. Every step is
//!   scored by its primary label against its truth: per-mode precision, recall and F1, a
//!   confusion matrix, and the share of clean steps labelled;
//! - **metrics**: success, execution accuracy and the stability violation rate of the final
//!   `/gt/bricks` state, scored by the same functions as replay's ([`super::metrics`]); planning
//!   and manipulation times of the recorded events ([`Timeline::from_events`]).

use std::collections::BTreeMap;

use nalgebra::Isometry3;
use serde::Serialize;

use crate::ingest::Recording;
use crate::model::pose::from_position_xyzw;
use crate::model::{Catalog, TargetSpec};
use crate::msg::{BrickStateArray, FaultLabel};
use crate::pipeline::Pipeline;
use crate::sync::typed_series;

use super::error::ReplayError;
use super::labels::Label;
use super::metrics::structural;
use super::phases::{State, Timeline};
use super::realized::{self, Brick};
use super::run::{Replay, recorded_events};

/// One step: its truth and what replay said.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepScore {
    pub step: usize,
    /// The label the truth expects (`None`: a clean step).
    pub truth: Option<&'static str>,
    /// Replay's primary label.
    pub predicted: Option<&'static str>,
    /// Every label replay gave the step.
    pub all: Vec<&'static str>,
}

/// A metric: replay's value against the truth's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricScore {
    pub name: &'static str,
    pub replay: f64,
    pub truth: f64,
}

/// The evaluation of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub steps: Vec<StepScore>,
    pub metrics: Vec<MetricScore>,
    /// Knocked-off bricks: truth count and replay's stability_violation rows.
    pub knocked_truth: usize,
    pub knocked_replay: usize,
}

/// Per-mode counts over any number of scored steps.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ModeCounts {
    pub tp: u32,
    pub fp: u32,
    pub fn_: u32,
}

impl ModeCounts {
    pub fn precision(&self) -> f64 {
        ratio(self.tp, self.tp + self.fp)
    }
    pub fn recall(&self) -> f64 {
        ratio(self.tp, self.tp + self.fn_)
    }
    pub fn f1(&self) -> f64 {
        let (p, r) = (self.precision(), self.recall());
        if p + r == 0.0 {
            0.0
        } else {
            2.0 * p * r / (p + r)
        }
    }
}

fn ratio(a: u32, b: u32) -> f64 {
    if b == 0 { 1.0 } else { a as f64 / b as f64 }
}

/// Scores over many steps: per mode, the confusion matrix, clean steps labelled.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Scores {
    pub modes: BTreeMap<&'static str, ModeCounts>,
    /// (truth, predicted) → count; "none" for no label.
    pub confusion: BTreeMap<String, u32>,
    pub clean_steps: u32,
    pub clean_steps_labelled: u32,
}

impl Scores {
    pub fn add(&mut self, steps: &[StepScore]) {
        for s in steps {
            let key = format!(
                "{} -> {}",
                s.truth.unwrap_or("none"),
                s.predicted.unwrap_or("none")
            );
            *self.confusion.entry(key).or_default() += 1;
            if s.truth.is_none() {
                self.clean_steps += 1;
                self.clean_steps_labelled += u32::from(s.predicted.is_some());
            }
            if s.truth == s.predicted {
                if let Some(t) = s.truth {
                    self.modes.entry(t).or_default().tp += 1;
                }
                continue;
            }
            if let Some(t) = s.truth {
                self.modes.entry(t).or_default().fn_ += 1;
            }
            if let Some(p) = s.predicted {
                self.modes.entry(p).or_default().fp += 1;
            }
        }
    }

    /// Mean F1 over the modes the truth has.
    pub fn macro_f1(&self) -> f64 {
        let with_truth: Vec<&ModeCounts> =
            self.modes.values().filter(|m| m.tp + m.fn_ > 0).collect();
        if with_truth.is_empty() {
            return 1.0;
        }
        with_truth.iter().map(|m| m.f1()).sum::<f64>() / with_truth.len() as f64
    }
}

/// The recording's truth, read once.
struct Truth {
    faults: Vec<FaultLabel>,
    states: Vec<(i64, BrickStateArray)>,
    timeline: Timeline,
}

fn read_truth(rec: &Recording, pipeline: &Pipeline, end_ns: i64) -> Result<Truth, ReplayError> {
    let states = typed_series::<BrickStateArray>(rec, "/gt/bricks")?;
    let events = recorded_events(rec, pipeline)?;
    if states.is_empty() || events.is_empty() {
        return Err(ReplayError::NoTruth {
            path: rec.path().to_path_buf(),
        });
    }
    let faults = typed_series::<FaultLabel>(rec, "/gt/fault")?
        .into_iter()
        .map(|(_, f)| f)
        .collect();
    Ok(Truth {
        faults,
        states,
        timeline: Timeline::from_events(&events, end_ns),
    })
}

impl Truth {
    /// The truth state at or just before `t_ns`.
    fn state_at(&self, t_ns: i64) -> Option<&BrickStateArray> {
        let i = self.states.partition_point(|(t, _)| *t <= t_ns);
        self.states.get(i.saturating_sub(1)).map(|(_, s)| s)
    }

    /// Names of the bricks attached to the assembly at `t_ns`.
    fn on_assembly(&self, t_ns: i64) -> Vec<String> {
        self.state_at(t_ns).map_or_else(Vec::new, |s| {
            s.bricks
                .iter()
                .filter(|b| b.attached_to == "assembly")
                .map(|b| b.name.clone())
                .collect()
        })
    }

    fn step_window(&self, step: usize) -> Option<(i64, i64)> {
        let of_step: Vec<i64> = self
            .timeline
            .transitions
            .iter()
            .filter(|t| t.step == step && t.state != State::Plan)
            .map(|t| t.t_ns)
            .collect();
        let start = *of_step.first()?;
        let end = self
            .timeline
            .transitions
            .iter()
            .find(|t| {
                t.t_ns > start && (t.step > step || matches!(t.state, State::Done | State::Failed))
            })
            .map_or(self.timeline.end_ns, |t| t.t_ns);
        Some((start, end))
    }

    /// Whether `step` placed its brick on the assembly (not a staging move).
    fn is_assembly_step(&self, step: usize) -> bool {
        let brick = self.timeline.brick(step);
        self.step_window(step)
            .is_some_and(|(_, end)| self.on_assembly(end).iter().any(|b| b == brick))
    }

    /// Bricks on the assembly before `step` that are loose after it.
    fn knocked(&self, step: usize) -> Vec<String> {
        let Some((start, end)) = self.step_window(step) else {
            return Vec::new();
        };
        let before = self.on_assembly(start);
        self.state_at(end).map_or_else(Vec::new, |s| {
            s.bricks
                .iter()
                .filter(|b| b.attached_to == "loose" && before.contains(&b.name))
                .map(|b| b.name.clone())
                .collect()
        })
    }

    /// The bricks in the assembly area off the main structure at `t_ns` (plate frame, by
    /// [`realized::main_structure`], the test replay's own `stability_violation` rows and the
    /// stability violation rate use).
    fn off_structure(&self, t_ns: i64, scene: &Scene<'_>) -> Vec<String> {
        let bricks: Vec<Brick> = self
            .state_at(t_ns)
            .map_or_else(Vec::new, |s| in_plate_frame(s, &scene.plate_from_base))
            .into_iter()
            .filter(|b| realized::in_assembly_area(b, scene.spec))
            .collect();
        let main = realized::main_structure(&bricks, scene.spec, scene.catalog);
        bricks
            .into_iter()
            .zip(main)
            .filter(|(_, on)| !on)
            .map(|(b, _)| b.name)
            .collect()
    }

    /// Bricks that `step` leaves in the assembly area off the main structure and that were
    /// not so before it: a placement that did not connect, or a brick it pushed off.
    fn stranded(&self, step: usize, scene: &Scene<'_>) -> Vec<String> {
        let Some((start, end)) = self.step_window(step) else {
            return Vec::new();
        };
        let before = self.off_structure(start, scene);
        self.off_structure(end, scene)
            .into_iter()
            .filter(|b| !before.contains(b))
            .collect()
    }

    /// The expected label of every step.
    fn labels(&self, steps: &[usize], scene: &Scene<'_>) -> BTreeMap<usize, Label> {
        let mut out = BTreeMap::new();
        for f in &self.faults {
            let step = f.step as usize;
            let Some(label) = Label::of_fault_mode(&f.mode) else {
                continue;
            };
            match label {
                Label::InaccurateStack => {
                    if let Some(&s) = steps
                        .iter()
                        .find(|&&s| s >= step && self.is_assembly_step(s))
                    {
                        out.entry(s).or_insert(label);
                    }
                }
                Label::PressInstability => {
                    if !self.knocked(step).is_empty() {
                        out.insert(step, label);
                    }
                }
                _ => {
                    out.insert(step, label);
                }
            }
        }
        // A step with no fault of its own that leaves a brick off the structure (a placement
        // drifted off the lattice by an earlier offset, a brick pushed off) is a stability
        // violation by the truth's own bricks, as the truth's violation rate counts it.
        for &s in steps {
            if !out.contains_key(&s) && !self.stranded(s, scene).is_empty() {
                out.insert(s, Label::StabilityViolation);
            }
        }
        out
    }

    /// The final state's bricks in the plate frame.
    fn final_bricks(&self, replay: &Replay) -> Vec<Brick> {
        self.states.last().map_or_else(Vec::new, |(_, s)| {
            in_plate_frame(s, &replay.base_from_plate.inverse())
        })
    }
}

/// What the truth's bricks are judged in: the plate frame and the target.
struct Scene<'a> {
    plate_from_base: Isometry3<f64>,
    spec: &'a TargetSpec,
    catalog: &'a Catalog,
}

/// A truth state's bricks in the plate frame.
fn in_plate_frame(state: &BrickStateArray, plate_from_base: &Isometry3<f64>) -> Vec<Brick> {
    state
        .bricks
        .iter()
        .filter_map(|b| {
            let pose = from_position_xyzw(b.pose.position, b.pose.orientation)?;
            Some(Brick {
                name: b.name.clone(),
                color: b.color.clone(),
                brick_type: b.brick_type.clone(),
                pose: plate_from_base * pose,
            })
        })
        .collect()
}

/// Scores `replay` against the truth of `rec`.
pub fn evaluate(
    rec: &Recording,
    catalog: &Catalog,
    pipeline: &Pipeline,
    replay: &Replay,
) -> Result<Evaluation, ReplayError> {
    let truth = read_truth(rec, pipeline, replay.timeline.end_ns)?;
    let mut steps: Vec<usize> = truth.timeline.steps();
    for s in replay.timeline.steps() {
        if !steps.contains(&s) {
            steps.push(s);
        }
    }
    steps.sort_unstable();
    let scene = Scene {
        plate_from_base: replay.base_from_plate.inverse(),
        spec: &replay.spec,
        catalog,
    };
    let expected = truth.labels(&steps, &scene);
    let scores = steps
        .iter()
        .map(|&s| StepScore {
            step: s,
            truth: expected.get(&s).map(|l| l.name()),
            predicted: replay.primary_label(s).map(Label::name),
            all: replay.step_labels(s).into_iter().map(Label::name).collect(),
        })
        .collect();
    let true_final = structural(
        &truth.final_bricks(replay),
        &replay.spec,
        catalog,
        &pipeline.replay,
    );
    let m = &replay.metrics;
    let b = |x: bool| if x { 1.0 } else { 0.0 };
    let metrics = vec![
        MetricScore {
            name: "success",
            replay: b(m.success),
            truth: b(true_final.success),
        },
        MetricScore {
            name: "execution_accuracy",
            replay: m.execution_accuracy,
            truth: true_final.execution_accuracy,
        },
        MetricScore {
            name: "stability_violation_rate",
            replay: m.stability_violation_rate,
            truth: true_final.stability_violation_rate,
        },
        MetricScore {
            name: "completion",
            replay: m.completion,
            truth: true_final.completion,
        },
        MetricScore {
            name: "planning_time_s",
            replay: m.planning_time_s,
            truth: truth.timeline.planning_s(),
        },
        MetricScore {
            name: "manipulation_time_s",
            replay: m.manipulation_time_s,
            truth: truth.timeline.manipulation_s(),
        },
    ];
    let knocked_truth = steps.iter().map(|&s| truth.knocked(s).len()).sum();
    let knocked_replay = replay
        .failures
        .iter()
        .filter(|f| f.label == Label::StabilityViolation)
        .count();
    Ok(Evaluation {
        steps: scores,
        metrics,
        knocked_truth,
        knocked_replay,
    })
}

impl Evaluation {
    /// This run's scores.
    pub fn scores(&self) -> Scores {
        let mut s = Scores::default();
        s.add(&self.steps);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pose::to_position_xyzw;
    use crate::msg::duplo::{BrickState, ExecutionEvent, Pose};
    use nalgebra::Translation3;

    const SPEC: &str = "blocks:\n\
        - {name: a, type: brick_4x2, color: red, pos: [0.0, 0.1, 0.0]}\n\
        - {name: b, type: brick_4x2, color: blue, pos: [0.064, 0.1, 0.0]}\n";

    fn state(t_ns: i64, bricks: &[(&Brick, f64)]) -> (i64, BrickStateArray) {
        let bricks = bricks
            .iter()
            .map(|(b, dx)| {
                let (position, orientation) =
                    to_position_xyzw(&(Translation3::new(*dx, 0.0, 0.0) * b.pose));
                BrickState {
                    name: b.name.clone(),
                    brick_type: b.brick_type.clone(),
                    color: b.color.clone(),
                    pose: Pose {
                        position,
                        orientation,
                    },
                    attached_to: BrickState::ATTACHED_ASSEMBLY.into(),
                }
            })
            .collect();
        (
            t_ns,
            BrickStateArray {
                bricks,
                ..BrickStateArray::default()
            },
        )
    }

    fn event(t_ns: i64, step: u32, state: &str) -> ExecutionEvent {
        ExecutionEvent {
            stamp_nanos: t_ns,
            step,
            state: state.into(),
            attempt: 1,
            result: "ok".into(),
            ..ExecutionEvent::default()
        }
    }

    /// Two clean steps, the second placing `b` `dx_m` off its target.
    fn labels_with_b_off_by(dx_m: f64) -> BTreeMap<usize, Label> {
        let catalog = Catalog::embedded();
        let spec = TargetSpec::from_yaml(SPEC, catalog).unwrap();
        let t = realized::targets(&spec);
        let events = [
            event(10, 0, "PREGRASP"),
            event(20, 1, "PREGRASP"),
            event(30, 1, "DONE"),
        ];
        let truth = Truth {
            faults: Vec::new(),
            states: vec![
                state(0, &[]),
                state(15, &[(&t[0], 0.0)]),
                state(25, &[(&t[0], 0.0), (&t[1], dx_m)]),
            ],
            timeline: Timeline::from_events(&events, 40),
        };
        let scene = Scene {
            plate_from_base: Isometry3::identity(),
            spec: &spec,
            catalog,
        };
        truth.labels(&[0, 1], &scene)
    }

    #[test]
    fn a_clean_step_that_leaves_its_brick_off_the_lattice_is_a_stability_violation() {
        assert!(labels_with_b_off_by(0.0).is_empty());
        assert!(labels_with_b_off_by(0.002).is_empty());
        assert_eq!(
            labels_with_b_off_by(0.007).into_iter().collect::<Vec<_>>(),
            vec![(1, Label::StabilityViolation)]
        );
    }
}
