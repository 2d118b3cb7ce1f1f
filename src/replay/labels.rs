//! Failure-mode labels per step, each with its evidence: the measured value and the threshold
//! (`replay.*` in the pipeline file) it crossed. Several labels may apply to one step; the
//! primary one is the first in [`CAUSE_ORDER`], causes before their consequences: an attempt
//! aimed at no brick or closing beside one comes before anything about the brick held, a grasp
//! off the centre or too high before the tilt it causes, a tilt before the dz it raises, a
//! press that knocked bricks off before the stability violations it leaves. Where the evidence
//! is missing (no perceived brick, no frames), the label is `unknown`, never a guess.

use crate::model::{Catalog, TargetSpec};
use crate::pipeline::ReplaySettings;
use crate::plan::{PlanConfig, check_placement};

use super::evidence::StepEvidence;
use super::phases::StepEnd;

/// A failure mode, as written in the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Label {
    SmallPartTilt,
    OffCenterClosure,
    InaccurateStack,
    HighGraspPoint,
    GraspSlip,
    MissedGrasp,
    IncompleteInsertion,
    PressInstability,
    StabilityViolation,
    PerceptionError,
    InfeasibleStep,
    Timeout,
    Unknown,
}

/// The primary label of a step is the first of its labels in this order.
pub const CAUSE_ORDER: [Label; 13] = [
    Label::PerceptionError,
    Label::MissedGrasp,
    Label::OffCenterClosure,
    Label::HighGraspPoint,
    Label::GraspSlip,
    Label::InfeasibleStep,
    Label::SmallPartTilt,
    Label::IncompleteInsertion,
    Label::InaccurateStack,
    Label::PressInstability,
    Label::StabilityViolation,
    Label::Timeout,
    Label::Unknown,
];

impl Label {
    pub const ALL: [Label; 13] = CAUSE_ORDER;

    pub fn name(self) -> &'static str {
        match self {
            Label::SmallPartTilt => "small_part_tilt",
            Label::OffCenterClosure => "off_center_closure",
            Label::InaccurateStack => "inaccurate_stack",
            Label::HighGraspPoint => "high_grasp_point",
            Label::GraspSlip => "grasp_slip",
            Label::MissedGrasp => "missed_grasp",
            Label::IncompleteInsertion => "incomplete_insertion",
            Label::PressInstability => "press_instability",
            Label::StabilityViolation => "stability_violation",
            Label::PerceptionError => "perception_error",
            Label::InfeasibleStep => "infeasible_step",
            Label::Timeout => "timeout",
            Label::Unknown => "unknown",
        }
    }

    pub fn from_name(name: &str) -> Option<Label> {
        Label::ALL.into_iter().find(|l| l.name() == name)
    }

    /// The label a synth fault mode is scored against (`accumulated_offset` →
    /// `inaccurate_stack`, `press_topple` → `press_instability`, `phantom_detection` →
    /// `perception_error`, the others by name).
    pub fn of_fault_mode(mode: &str) -> Option<Label> {
        match mode {
            "accumulated_offset" => Some(Label::InaccurateStack),
            "press_topple" => Some(Label::PressInstability),
            "phantom_detection" => Some(Label::PerceptionError),
            other => Label::from_name(other),
        }
    }

    fn rank(self) -> usize {
        CAUSE_ORDER
            .iter()
            .position(|&l| l == self)
            .unwrap_or(CAUSE_ORDER.len())
    }
}

/// One label of one step (or of one brick a step affected), with its evidence.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub step: usize,
    pub brick: String,
    pub label: Label,
    pub primary: bool,
    /// The measured value, in `unit`.
    pub value: Option<f64>,
    /// The threshold it crossed, in `unit`.
    pub threshold: Option<f64>,
    pub unit: &'static str,
    /// When the evidence was measured (ns).
    pub t_ns: i64,
    /// The evidence in words.
    pub evidence: String,
}

fn failure(
    s: &StepEvidence,
    label: Label,
    value: Option<f64>,
    threshold: Option<f64>,
    unit: &'static str,
    t_ns: i64,
    evidence: String,
) -> Failure {
    Failure {
        step: s.step,
        brick: s.brick.clone(),
        label,
        primary: false,
        value,
        threshold,
        unit,
        t_ns,
        evidence,
    }
}

const MM: f64 = 1e3;

/// The labels of every step (see the module doc); `spec`, its plan's `units` (grasped brick
/// and every brick of its subassembly, spec indices) and the executed order give the planner's
/// re-check of each step.
pub fn label_steps(
    steps: &[StepEvidence],
    spec: &TargetSpec,
    catalog: &Catalog,
    units: &[(usize, Vec<usize>)],
    settings: &ReplaySettings,
) -> Vec<Failure> {
    let mut out = Vec::new();
    let stack_starts = inaccurate_stack_starts(steps, settings);
    let mut placed_targets: Vec<usize> = Vec::new();
    // The planner's re-check needs every earlier placement's target: once one is unknown (its
    // brick unseen), what stood there is not known, and the check is not made.
    let mut order_known = true;
    for s in steps {
        let mut labels = Vec::new();
        grasp_labels(s, settings, catalog, &mut labels);
        if order_known && let Some(f) = infeasible(s, spec, units, &placed_targets) {
            labels.push(f);
        }
        carry_labels(s, settings, &mut labels);
        place_labels(s, settings, &mut labels);
        if stack_starts.contains(&s.step)
            && let Some(e) = s.place.as_ref().and_then(|p| p.error.as_ref())
        {
            labels.push(failure(
                s,
                Label::InaccurateStack,
                Some(e.xy_m * MM),
                Some(settings.stack_offset_m * MM),
                "mm",
                s.place.as_ref().map_or(s.end_ns, |p| p.t_ns),
                format!(
                    "placed {:.2} mm off its target, and the placements after it drift the same way",
                    e.xy_m * MM
                ),
            ));
        }
        press_labels(s, settings, &mut labels);
        if s.end == StepEnd::TimedOut {
            labels.push(failure(
                s,
                Label::Timeout,
                Some(s.idle_s),
                Some(settings.timeout_idle_s),
                "s",
                s.end_ns,
                format!(
                    "the robot stood still for {:.1} s without moving on",
                    s.idle_s
                ),
            ));
        }
        let step_labels = labels.iter().filter(|f| f.brick == s.brick).count();
        if step_labels == 0 && s.end != StepEnd::Completed {
            labels.push(failure(
                s,
                Label::Unknown,
                None,
                None,
                "",
                s.end_ns,
                format!(
                    "the step ended {} and no recorded evidence says why",
                    s.end.name()
                ),
            ));
        }
        mark_primary(&mut labels, &s.brick);
        out.extend(labels);
        match s.place.as_ref() {
            Some(p) if p.in_assembly => match p.target {
                Some(t) => placed_targets.extend(unit_of(t, units)),
                None => order_known = false,
            },
            _ => {}
        }
    }
    out
}

/// The step's own label that comes first in [`CAUSE_ORDER`] is primary.
fn mark_primary(labels: &mut [Failure], brick: &str) {
    let best = labels
        .iter()
        .enumerate()
        .filter(|(_, f)| f.brick == brick)
        .min_by_key(|(_, f)| f.label.rank())
        .map(|(i, _)| i)
        .or_else(|| {
            labels
                .iter()
                .enumerate()
                .min_by_key(|(_, f)| f.label.rank())
                .map(|(i, _)| i)
        });
    if let Some(i) = best {
        labels[i].primary = true;
    }
}

/// How far beyond the reach of the brick the step finally grasped a failed closure was: its
/// distance from that brick's centre less the brick's half diagonal (m). A miss aimed at the
/// brick closes within a few centimetres of it; a closure on something else is farther.
fn reach_beyond(
    g: &super::evidence::Grasp,
    brick: &super::observe::SeenBrick,
    catalog: &Catalog,
) -> f64 {
    let d = (g.tcp.translation.vector - brick.base_pose.translation.vector)
        .xy()
        .norm();
    let half_diagonal = catalog.get(&brick.brick_type).map_or(0.0, |t| {
        (t.studs[0] as f64).hypot(t.studs[1] as f64) * catalog.stud_pitch_m / 2.0
    });
    (d - half_diagonal).max(0.0)
}

fn grasp_labels(s: &StepEvidence, r: &ReplaySettings, catalog: &Catalog, out: &mut Vec<Failure>) {
    let grasped = s
        .grasps
        .iter()
        .rev()
        .find(|g| !g.empty)
        .and_then(|g| g.brick.as_ref());
    for g in s.grasps.iter().filter(|g| g.empty) {
        let clearance = match grasped {
            Some(b) => Some(reach_beyond(g, b, catalog)),
            None => g.clearance_m,
        };
        let label = match clearance {
            None => {
                out.push(failure(
                    s,
                    Label::Unknown,
                    Some(g.closed_m * MM),
                    Some(r.empty_grasp_m * MM),
                    "mm",
                    g.t_ns,
                    format!(
                        "attempt {} closed on nothing (to {:.1} mm), and no brick was perceived to tell a miss from a perception error",
                        g.attempt,
                        g.closed_m * MM
                    ),
                ));
                continue;
            }
            Some(c) if c > r.phantom_clearance_m => (Label::PerceptionError, c),
            Some(c) => (Label::MissedGrasp, c),
        };
        if out.iter().any(|f| f.label == label.0) {
            continue;
        }
        let (what, value, threshold) = match label.0 {
            Label::PerceptionError => (
                format!(
                    "attempt {} closed on nothing (to {:.1} mm) {:.1} mm from the nearest perceived brick: it was aimed at no brick",
                    g.attempt,
                    g.closed_m * MM,
                    label.1 * MM
                ),
                label.1 * MM,
                r.phantom_clearance_m * MM,
            ),
            _ => (
                format!(
                    "attempt {} closed on nothing (to {:.1} mm, under {:.1} mm) {:.1} mm beside a perceived brick",
                    g.attempt,
                    g.closed_m * MM,
                    r.empty_grasp_m * MM,
                    label.1 * MM
                ),
                g.closed_m * MM,
                r.empty_grasp_m * MM,
            ),
        };
        out.push(failure(
            s,
            label.0,
            Some(value),
            Some(threshold),
            "mm",
            g.t_ns,
            what,
        ));
    }
    let Some(g) = s.grasps.iter().rev().find(|g| !g.empty) else {
        return;
    };
    if let Some(o) = g.offset_m.filter(|o| o.abs() > r.grasp_offset_m) {
        out.push(failure(
            s,
            Label::OffCenterClosure,
            Some(o.abs() * MM),
            Some(r.grasp_offset_m * MM),
            "mm",
            g.t_ns,
            format!(
                "the fingers closed {:.1} mm off the brick's perceived centre along the closing axis",
                o.abs() * MM
            ),
        ));
    }
    if let Some(h) = g.height_m.filter(|h| *h > r.grasp_height_m) {
        out.push(failure(
            s,
            Label::HighGraspPoint,
            Some(h * MM),
            Some(r.grasp_height_m * MM),
            "mm",
            g.t_ns,
            format!(
                "the fingers closed {:.1} mm above the brick's perceived body centre",
                h * MM
            ),
        ));
    }
}

fn carry_labels(s: &StepEvidence, r: &ReplaySettings, out: &mut Vec<Failure>) {
    let Some(c) = &s.carry else {
        return;
    };
    let t = s.grasps.last().map_or(s.start_ns, |g| g.t_ns);
    if c.lost {
        out.push(failure(
            s,
            Label::GraspSlip,
            Some(c.narrowing_m * MM),
            Some(r.empty_grasp_m * MM),
            "mm",
            t,
            "the fingers closed on nothing while carrying: the brick slid out".to_string(),
        ));
    } else if c.narrowing_m > r.slip_width_m {
        out.push(failure(
            s,
            Label::GraspSlip,
            Some(c.narrowing_m * MM),
            Some(r.slip_width_m * MM),
            "mm",
            t,
            format!(
                "the fingers narrowed {:.2} mm while carrying: the brick slid between the pads",
                c.narrowing_m * MM
            ),
        ));
    } else if let Some(d) = c.drift_m.filter(|d| *d > r.slip_xy_m) {
        out.push(failure(
            s,
            Label::GraspSlip,
            Some(d * MM),
            Some(r.slip_xy_m * MM),
            "mm",
            t,
            format!(
                "the held brick moved {:.1} mm relative to the TCP while carried ({} views)",
                d * MM,
                c.held_views
            ),
        ));
    }
}

fn place_labels(s: &StepEvidence, r: &ReplaySettings, out: &mut Vec<Failure>) {
    let Some(p) = &s.place else {
        return;
    };
    if s.end != StepEnd::Completed {
        return;
    }
    // No view of the released brick: nothing to say about its placement (the steps table
    // shows it without tilt or seat gap; a step that did complete is not a failure for lack
    // of a view).
    let Some(tilt) = p.tilt_deg else {
        return;
    };
    if tilt > r.tilt_deg {
        out.push(failure(
            s,
            Label::SmallPartTilt,
            Some(tilt),
            Some(r.tilt_deg),
            "deg",
            p.t_ns,
            format!("the brick rests tilted {tilt:.1} deg where it was released"),
        ));
    } else if let Some(gap) = p.seat_gap_m.filter(|g| *g > r.seat_gap_m) {
        out.push(failure(
            s,
            Label::IncompleteInsertion,
            Some(gap * MM),
            Some(r.seat_gap_m * MM),
            "mm",
            p.t_ns,
            format!(
                "the brick's lowest corner rests {:.1} mm above its seat: not pressed down",
                gap * MM
            ),
        ));
    }
}

fn press_labels(s: &StepEvidence, r: &ReplaySettings, out: &mut Vec<Failure>) {
    let t = s.place.as_ref().map_or(s.end_ns, |p| p.t_ns);
    if !s.knocked.is_empty() {
        out.push(failure(
            s,
            Label::PressInstability,
            Some(s.knocked.len() as f64),
            // The count of bricks moved, against none allowed (the distance that counts as
            // moved, `replay.knocked_m`, is in the evidence text).
            Some(0.0),
            "bricks",
            t,
            format!(
                "the press moved {} brick(s) of the structure by more than {:.0} mm: {}",
                s.knocked.len(),
                r.knocked_m * MM,
                s.knocked.join(", ")
            ),
        ));
    }
    for name in &s.new_loose {
        let mut f = failure(
            s,
            Label::StabilityViolation,
            None,
            None,
            "",
            t,
            format!("{name} lies in the assembly area off the main structure after this step"),
        );
        f.brick = name.clone();
        out.push(f);
    }
}

/// The bricks a placement of `target` puts down: its planned subassembly, or itself.
fn unit_of(target: usize, units: &[(usize, Vec<usize>)]) -> Vec<usize> {
    units
        .iter()
        .find(|(g, _)| *g == target)
        .map_or_else(|| vec![target], |(_, members)| members.clone())
}

/// The planner's re-check of a placement onto what earlier steps placed.
fn infeasible(
    s: &StepEvidence,
    spec: &TargetSpec,
    units: &[(usize, Vec<usize>)],
    placed: &[usize],
) -> Option<Failure> {
    let t = s.place.as_ref()?.target?;
    let mut present = placed.to_vec();
    present.extend(unit_of(t, units));
    let rejection = check_placement(spec, &PlanConfig::default(), &present, t)?;
    let names: Vec<&str> = rejection
        .blocked_by
        .iter()
        .filter_map(|&b| spec.bricks.get(b).map(|x| x.name.as_str()))
        .collect();
    Some(failure(
        s,
        Label::InfeasibleStep,
        None,
        None,
        "",
        s.place.as_ref().map_or(s.end_ns, |p| p.t_ns),
        format!(
            "the planner would refuse this step (rule {} {}){}",
            rejection.rule.number(),
            rejection.rule.name(),
            if names.is_empty() {
                String::new()
            } else {
                format!(": blocked by {}", names.join(", "))
            }
        ),
    ))
}

/// The step where an accumulating offset starts, if the assembly placements drift: the last
/// placement is more than `stack_offset_m` off its target, and along that direction the
/// placements before it grow by a steady step (the median of their increments, at least
/// `stack_offset_m / 2`); the drift starts at the first placement off by half a step or more
/// from which the offsets never fall back by more than half a step (or, when that placement is
/// already several steps into the drift, at the earliest of the assembly placements just before
/// it that no view measured). Placements grasped off centre are left out (their own offset is
/// the closure's, not the stack's).
fn inaccurate_stack_starts(steps: &[StepEvidence], r: &ReplaySettings) -> Vec<usize> {
    let placed: Vec<(usize, [f64; 2])> = steps
        .iter()
        .filter_map(|s| {
            let p = s.place.as_ref().filter(|p| p.in_assembly)?;
            let e = p.error.as_ref()?;
            let off_centre = s
                .grasps
                .iter()
                .rev()
                .find(|g| !g.empty)
                .and_then(|g| g.offset_m)
                .is_some_and(|o| o.abs() > r.grasp_offset_m);
            (!off_centre).then_some((s.step, e.offset_m))
        })
        .collect();
    let Some(&(_, last)) = placed.last() else {
        return Vec::new();
    };
    let norm = last[0].hypot(last[1]);
    if norm <= r.stack_offset_m {
        return Vec::new();
    }
    let along: Vec<f64> = placed
        .iter()
        .map(|(_, o)| (o[0] * last[0] + o[1] * last[1]) / norm)
        .collect();
    let increments: Vec<f64> = along
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > r.stack_offset_m / 4.0)
        .collect();
    let step = crate::perception::detection::median(increments)
        .unwrap_or(norm)
        .max(r.stack_offset_m / 2.0);
    let Some(i) = (0..along.len()).find(|&i| {
        along[i] >= step / 2.0 && along[i..].windows(2).all(|w| w[1] >= w[0] - step / 2.0)
    }) else {
        return Vec::new();
    };
    // Already k steps of drift at the first placement seen drifting: it started up to k - 1
    // assembly placements earlier, at those no view measured.
    let k = (along[i] / step).round().max(1.0) as usize;
    let unmeasured: Vec<usize> = steps
        .iter()
        .filter(|s| s.step < placed[i].0 && s.place.as_ref().is_some_and(|p| p.in_assembly))
        .rev()
        .take_while(|s| s.place.as_ref().is_some_and(|p| p.error.is_none()))
        .map(|s| s.step)
        .take(k - 1)
        .collect();
    vec![unmeasured.last().copied().unwrap_or(placed[i].0)]
}
