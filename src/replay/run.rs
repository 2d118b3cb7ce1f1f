//! One recording replayed end to end: the target spec, the robot's signals, the steps and
//! phases, perception's view of the bricks, every step's evidence, the labels and the metrics.
//! Reads only what a robot records (images, depth, camera info, TF, joint states, the optional
//! `/assembly/event`, the `target.yaml` attachment, the `robot` of the `duplo` metadata); never
//! `/gt/*` nor the generator's verdicts.

use nalgebra::Isometry3;

use crate::ingest::Recording;
use crate::model::{Catalog, TargetSpec};
use crate::msg::ExecutionEvent;
use crate::perception::run::{Context, PerceptionError};
use crate::pipeline::Pipeline;
use crate::progress::Progress;
use crate::sync::{Series, typed_series};

use super::error::{ReplayError, Warning};
use super::evidence::{Measure, StepEvidence};
use super::labels::{Failure, label_steps};
use super::metrics::{Metrics, Structural, structural};
use super::observe::Seen;
use super::phases::{Source, State, Timeline};
use super::realized::Brick;
use super::signals::{SignalReader, Signals};

/// What replay was asked for besides the recording.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// The target spec, instead of the recording's `target.yaml` attachment.
    pub spec: Option<TargetSpec>,
    /// Infer the phases from the robot's signals even where `/assembly/event` was recorded.
    pub ignore_events: bool,
}

/// A replayed run.
#[derive(Debug, Clone)]
pub struct Replay {
    pub spec: TargetSpec,
    /// The planner's assembly order (brick names, one per assembly step).
    pub planned_order: Vec<String>,
    /// The order the assembly placements were executed in (their matched targets).
    pub executed_order: Vec<String>,
    pub timeline: Timeline,
    pub steps: Vec<StepEvidence>,
    pub failures: Vec<Failure>,
    pub structural: Structural,
    pub metrics: Metrics,
    pub base_from_plate: Isometry3<f64>,
    /// Frames perceived and RGB-D pairs recorded.
    pub frames_perceived: usize,
    pub frames_recorded: usize,
    pub tf_max_error_m: Option<f64>,
    pub warnings: Vec<Warning>,
}

/// The recording's `target.yaml` attachment, parsed.
pub fn recorded_spec(rec: &Recording, catalog: &Catalog) -> Result<TargetSpec, ReplayError> {
    let attachment = rec
        .attachments()
        .iter()
        .find(|a| a.name == "target.yaml")
        .ok_or_else(|| ReplayError::NoSpec {
            path: rec.path().to_path_buf(),
        })?;
    let text = String::from_utf8_lossy(&attachment.data);
    TargetSpec::from_yaml(&text, catalog).map_err(|error| ReplayError::Spec {
        path: rec.path().to_path_buf(),
        error,
    })
}

/// The recorded `/assembly/event` transitions (empty when the topic is absent).
pub fn recorded_events(
    rec: &Recording,
    pipeline: &Pipeline,
) -> Result<Vec<ExecutionEvent>, ReplayError> {
    Ok(typed_series::<ExecutionEvent>(rec, &pipeline.topics.event)?
        .into_iter()
        .map(|(_, e)| e)
        .collect())
}

/// The small streams replay reads whole, taken in one pass over the recording.
struct Streams {
    tf: crate::sync::TfBuffer,
    joints: SignalReader,
    events: Vec<(i64, ExecutionEvent)>,
}

/// `/tf` and `/tf_static`, `/joint_states` and `/assembly/event` (the pipeline's topics) in one
/// pass: each pass over a recording decompresses every chunk that holds any of its topics.
fn read_streams(rec: &Recording, pipeline: &Pipeline) -> Result<Streams, ReplayError> {
    let mut joint_states =
        Series::<crate::msg::JointState>::new(rec, &pipeline.topics.joint_states)?;
    let mut joints = SignalReader::new(pipeline);
    let mut events = Series::<ExecutionEvent>::new(rec, &pipeline.topics.event)?;
    let also = [
        pipeline.topics.joint_states.clone(),
        pipeline.topics.event.clone(),
    ];
    let tf = crate::sync::TfBuffer::from_recording_and(
        rec,
        pipeline.tf_options(),
        &also,
        |channel, t, data| {
            joint_states.take_with(rec, channel, t, data, |t, m| joints.push(t, &m))?;
            events.take(rec, channel, t, data)
        },
    )?;
    Ok(Streams {
        tf,
        joints,
        events: events.finish(),
    })
}

/// Replays `rec` (see the module doc).
pub fn replay(
    rec: &Recording,
    catalog: &Catalog,
    pipeline: &Pipeline,
    options: &ReplayOptions,
    progress: &dyn Progress,
) -> Result<Replay, ReplayError> {
    let mut warnings: Vec<Warning> = rec.warnings().as_slice().to_vec();
    let spec = match &options.spec {
        Some(s) => s.clone(),
        None => recorded_spec(rec, catalog)?,
    };
    let streams = read_streams(rec, pipeline)?;
    let ctx = match Context::with_tf(rec, pipeline, streams.tf) {
        Ok(ctx) => Some(ctx),
        Err(e @ PerceptionError::NoFrames { .. }) => {
            warnings.push(Warning {
                message: format!(
                    "{e}; perception is needed for every brick's pose: grasp, placement and structure evidence is missing"
                ),
            });
            None
        }
        Err(e) => return Err(e.into()),
    };
    let mut signals = streams.joints.finish(rec, pipeline, &mut warnings)?;
    if let Some(ctx) = &ctx {
        signals.check_against(&ctx.tf, pipeline);
    }
    let events: Vec<ExecutionEvent> = if options.ignore_events {
        Vec::new()
    } else {
        streams.events.into_iter().map(|(_, e)| e).collect()
    };
    let timeline = if events.is_empty() {
        if !options.ignore_events {
            warnings.push(Warning::new(
                rec.path(),
                format!(
                    "{} is not recorded: steps and phases inferred from the gripper and the TCP",
                    pipeline.topics.event
                ),
            ));
        }
        Timeline::infer(&signals, &pipeline.replay)
    } else {
        Timeline::from_events(&events, signals.end_ns())
    };
    let seen = match &ctx {
        Some(ctx) => Seen::perceive(ctx, catalog, pipeline, progress)?,
        None => Seen::default(),
    };
    let base_from_plate = plate_pose(ctx.as_ref(), pipeline, rec, &mut warnings);
    let measure = Measure {
        signals: &signals,
        timeline: &timeline,
        seen: &seen,
        spec: &spec,
        catalog,
        settings: &pipeline.replay,
        base_from_plate,
    };
    let (steps, assembly) = measure.steps();
    note_cut_steps(rec, &steps, &mut warnings);
    let plan = crate::plan::plan(&spec, &crate::plan::PlanConfig::default());
    let units = planned_units(&spec, &plan);
    let failures = label_steps(&steps, &spec, catalog, &units, &pipeline.replay);
    let order = executed_order(&steps, &spec);
    let final_bricks = final_bricks(&measure, assembly, &timeline, &signals);
    let structural = structural(&final_bricks, &spec, catalog, &pipeline.replay);
    note_missing_bricks(rec, &structural, &mut warnings);
    let slip = largest_slip(&steps);
    let metrics = Metrics::new(
        &structural,
        timeline.planning_s(),
        timeline.manipulation_s(),
        slip,
        &pipeline.replay,
    );
    Ok(Replay {
        planned_order: plan.steps.iter().map(|s| s.brick.clone()).collect(),
        executed_order: order,
        spec,
        timeline,
        steps,
        failures,
        structural,
        metrics,
        base_from_plate,
        frames_perceived: seen.frames.len(),
        frames_recorded: seen.pairs,
        tf_max_error_m: signals.tf_max_error_m,
        warnings,
    })
}

/// `base_from_assembly_plate`: from the plates perception found in TF, else identity (with a
/// warning).
fn plate_pose(
    ctx: Option<&Context<'_>>,
    pipeline: &Pipeline,
    rec: &Recording,
    warnings: &mut Vec<Warning>,
) -> Isometry3<f64> {
    let frame = &pipeline.frames.assembly_plate;
    let found = ctx.and_then(|c| {
        c.plates()
            .iter()
            .find(|(name, _)| name == frame)
            .map(|(_, p)| *p)
    });
    found.unwrap_or_else(|| {
        warnings.push(Warning::new(
            rec.path(),
            format!(
                "no transform from {} to {frame} in /tf_static: the target is taken as given in the base frame",
                pipeline.frames.base
            ),
        ));
        Isometry3::identity()
    })
}

/// The final structure: the assembly area after the last step, with every other brick seen
/// after the last release (or, without one, in the last two seconds) that is not already in
/// it (those outside the area are kept: they are off the structure, the metrics skip them).
fn final_bricks(
    measure: &Measure<'_>,
    mut assembly: Vec<Brick>,
    timeline: &Timeline,
    signals: &Signals,
) -> Vec<Brick> {
    let end = timeline.end_ns.max(signals.end_ns());
    let from = timeline
        .transitions
        .iter()
        .rev()
        .find(|t| t.state == State::Retreat)
        .map_or(end - 2_000_000_000, |t| t.t_ns);
    let knocked_m = measure.settings.knocked_m;
    for (b, _) in measure.realized_between(from, end) {
        let known = assembly.iter().any(|a| {
            a.color == b.color
                && (a.pose.translation.vector - b.pose.translation.vector).norm() <= knocked_m
        });
        if !known {
            assembly.push(b);
        }
    }
    assembly
}

/// The plan's subassemblies: grasped brick and every member (spec indices).
fn planned_units(spec: &TargetSpec, plan: &crate::plan::PlanReport) -> Vec<(usize, Vec<usize>)> {
    let index = |name: &str| spec.bricks.iter().position(|b| b.name == name);
    plan.steps
        .iter()
        .filter_map(|s| {
            let members: Vec<usize> = s
                .subassembly
                .as_ref()?
                .iter()
                .filter_map(|n| index(n))
                .collect();
            Some((index(&s.brick)?, members))
        })
        .collect()
}

/// The targets of the assembly placements, in executed order (a subassembly by its grasped
/// brick, as the plan names its step).
fn executed_order(steps: &[StepEvidence], spec: &TargetSpec) -> Vec<String> {
    steps
        .iter()
        .filter_map(|s| s.place.as_ref().filter(|p| p.in_assembly)?.target)
        .map(|t| spec.bricks[t].name.clone())
        .collect()
}

fn largest_slip(steps: &[StepEvidence]) -> (Option<f64>, Option<f64>) {
    let carries = steps.iter().filter_map(|s| s.carry.as_ref());
    let m = carries.clone().filter_map(|c| c.drift_m).reduce(f64::max);
    let d = carries.filter_map(|c| c.turn_deg).reduce(f64::max);
    (m, d)
}

fn note_cut_steps(rec: &Recording, steps: &[StepEvidence], warnings: &mut Vec<Warning>) {
    for s in steps
        .iter()
        .filter(|s| s.end == super::phases::StepEnd::Cut)
    {
        warnings.push(Warning::new(
            rec.path(),
            format!(
                "step {}: the recording ends inside the step (at {} ns); its rows are marked cut",
                s.step, s.end_ns
            ),
        ));
    }
}

fn note_missing_bricks(rec: &Recording, s: &Structural, warnings: &mut Vec<Warning>) {
    let missing: Vec<&str> = s
        .bricks
        .iter()
        .filter(|b| b.realized.is_none())
        .map(|b| b.name.as_str())
        .collect();
    if !missing.is_empty() {
        warnings.push(Warning::new(
            rec.path(),
            format!(
                "{} target brick(s) never seen in the assembly area at the end: {}",
                missing.len(),
                missing.join(", ")
            ),
        ));
    }
}

impl Replay {
    /// Whether the assembly placements came in the planner's order.
    pub fn order_matches_plan(&self) -> bool {
        self.executed_order == self.planned_order
    }

    /// The labels of `step` (its own and those of the bricks it affected), primary first, then
    /// in cause order, each once.
    pub fn step_labels(&self, step: usize) -> Vec<super::Label> {
        let mut of_step: Vec<&Failure> = self.failures.iter().filter(|f| f.step == step).collect();
        of_step.sort_by_key(|f| {
            (
                !f.primary,
                super::labels::CAUSE_ORDER
                    .iter()
                    .position(|&l| l == f.label),
            )
        });
        let mut out: Vec<super::Label> = Vec::new();
        for f in of_step {
            if !out.contains(&f.label) {
                out.push(f.label);
            }
        }
        out
    }

    /// The primary label of `step`, if any.
    pub fn primary_label(&self, step: usize) -> Option<super::Label> {
        self.failures
            .iter()
            .find(|f| f.step == step && f.primary)
            .map(|f| f.label)
    }

    /// Where the steps and phases came from.
    pub fn source(&self) -> Source {
        self.timeline.source
    }
}
