//! `duplo-batch replay`: one recording replayed ([`super::run::replay`]), its five tables
//! written ([`super::tables`]), the summary for the screen (a short table of steps, outcomes and
//! labels, then the run's metrics) or as JSON, and with `--evaluate` the scores against the
//! recording's truth ([`super::evaluate`]). `main.rs` only parses and prints.
//!
//! The pipeline is chosen as `perceive` chooses it
//! ([`crate::perception::command::choose_pipeline`]): `--pipeline`, else the shipped one of the
//! robot the recording's `duplo` metadata names.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Serialize;

use crate::ingest::Recording;
use crate::model::Catalog;
use crate::pipeline::Pipeline;
use crate::progress::Progress;

use super::error::ReplayError;
use super::evaluate::{Evaluation, evaluate};
use super::run::{Replay, ReplayOptions, replay};
use super::tables::{Layout, Rows, RunFacts, write, write_evaluation};

/// What `replay` was asked for besides the recording.
#[derive(Debug, Clone, Default)]
pub struct ReplayJob {
    pub output: PathBuf,
    /// How the tables are laid out in `output` (flat files, or a batch's partitions).
    pub layout: Layout,
    pub options: ReplayOptions,
    pub evaluate: bool,
}

/// A replayed, written run.
#[derive(Debug, Clone)]
pub struct ReplayOutcome {
    pub run_id: String,
    pub pipeline: String,
    pub robot: String,
    pub tier: String,
    pub replay: Replay,
    pub rows: Rows,
    pub evaluation: Option<Evaluation>,
}

/// The `duplo` metadata value of `key` (empty when absent).
pub fn metadata(rec: &Recording, key: &str) -> String {
    rec.metadata()
        .iter()
        .filter(|m| m.name == "duplo")
        .find_map(|m| m.entries.get(key).cloned())
        .unwrap_or_default()
}

/// Replays `rec`, writes the tables into `job.output`, evaluates when asked.
pub fn run_replay(
    rec: &Recording,
    catalog: &Catalog,
    pipeline: &Pipeline,
    pipeline_name: &str,
    job: &ReplayJob,
    progress: &dyn Progress,
) -> Result<ReplayOutcome, ReplayError> {
    let run_id = crate::output::run_id::run_id(rec)?;
    let replayed = replay(rec, catalog, pipeline, &job.options, progress)?;
    let evaluation = if job.evaluate {
        Some(evaluate(rec, catalog, pipeline, &replayed)?)
    } else {
        None
    };
    let robot = pipeline.robot_model().name().to_string();
    let tier = metadata(rec, "tier");
    let recording = rec.path().display().to_string();
    let facts = RunFacts {
        run_id: &run_id,
        recording: &recording,
        robot: &robot,
        tier: &tier,
        pipeline: pipeline_name,
    };
    let rows = write(&job.output, job.layout, &facts, &replayed)?;
    if let Some(e) = &evaluation {
        write_evaluation(&job.output, job.layout, &facts, e)?;
    }
    Ok(ReplayOutcome {
        run_id,
        pipeline: pipeline_name.to_string(),
        robot,
        tier,
        replay: replayed,
        rows,
        evaluation,
    })
}

/// The machine-readable summary (`--json`).
#[derive(Debug, Serialize)]
pub struct Summary<'a> {
    pub run_id: &'a str,
    pub robot: &'a str,
    pub tier: &'a str,
    pub pipeline: &'a str,
    pub phase_source: &'static str,
    /// The run's metrics, at the top level of the JSON.
    #[serde(flatten)]
    pub metrics: &'a super::metrics::Metrics,
    pub steps: Vec<StepSummary>,
    pub warnings: Vec<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluation: Option<&'a Evaluation>,
}

/// One step of the summary.
#[derive(Debug, Serialize)]
pub struct StepSummary {
    pub step: usize,
    pub brick: String,
    pub outcome: &'static str,
    pub attempts: u32,
    pub labels: Vec<&'static str>,
}

impl ReplayOutcome {
    pub fn summary(&self) -> Summary<'_> {
        let r = &self.replay;
        Summary {
            run_id: &self.run_id,
            robot: &self.robot,
            tier: &self.tier,
            pipeline: &self.pipeline,
            phase_source: r.timeline.source.name(),
            metrics: &r.metrics,
            steps: r
                .steps
                .iter()
                .map(|s| StepSummary {
                    step: s.step,
                    brick: s.brick.clone(),
                    outcome: s.end.name(),
                    attempts: s.attempts,
                    labels: r
                        .step_labels(s.step)
                        .into_iter()
                        .map(|l| l.name())
                        .collect(),
                })
                .collect(),
            warnings: r.warnings.iter().map(|w| w.message.as_str()).collect(),
            evaluation: self.evaluation.as_ref(),
        }
    }

    /// The summary for the screen: the steps, then the metrics.
    pub fn to_text(&self) -> String {
        let r = &self.replay;
        let m = &r.metrics;
        let mut out = String::new();
        let tier = if self.tier.is_empty() {
            String::new()
        } else {
            format!(", tier {}", self.tier)
        };
        let _ = writeln!(
            out,
            "run {} ({}{tier}): {} steps, phases from {}, {} of {} frames perceived",
            &self.run_id[..self.run_id.len().min(12)],
            self.robot,
            r.steps.len(),
            r.timeline.source.name(),
            r.frames_perceived,
            r.frames_recorded
        );
        let _ = writeln!(
            out,
            "{:>4}  {:<16} {:<13} {:>3}  {:>6} {:>6} {:>6}  labels (primary first)",
            "step", "brick", "outcome", "try", "xy mm", "dz mm", "tilt°"
        );
        for s in &r.steps {
            let place = s.place.as_ref();
            let e = place.and_then(|p| p.error.as_ref());
            let num =
                |v: Option<f64>, k: f64| v.map_or("-".to_string(), |v| format!("{:.1}", v * k));
            let labels: Vec<&str> = r.step_labels(s.step).iter().map(|l| l.name()).collect();
            let _ = writeln!(
                out,
                "{:>4}  {:<16} {:<13} {:>3}  {:>6} {:>6} {:>6}  {}",
                s.step,
                s.brick,
                s.end.name(),
                s.attempts,
                num(e.map(|e| e.xy_m), 1e3),
                num(e.map(|e| e.dz_m), 1e3),
                num(place.and_then(|p| p.tilt_deg), 1.0),
                if labels.is_empty() {
                    "-".to_string()
                } else {
                    labels.join(", ")
                }
            );
        }
        let yes = |b: bool| if b { "yes" } else { "no" };
        let _ = writeln!(
            out,
            "success {} · execution accuracy {:.2} ({}/{} connections) · planning {:.1} s · manipulation {:.1} s · stability violations {:.2} ({}/{} bricks)",
            yes(m.success),
            m.execution_accuracy,
            m.accurate_connections,
            m.connections,
            m.planning_time_s,
            m.manipulation_time_s,
            m.stability_violation_rate,
            m.bricks_off_structure,
            m.bricks_in_area
        );
        let _ = writeln!(
            out,
            "benchmark: completion {:.2} ({}/{} bricks placed), success {}; order {} the plan",
            m.completion,
            r.structural.bricks.iter().filter(|b| b.placed).count(),
            r.structural.bricks.len(),
            yes(m.benchmark_success),
            if r.order_matches_plan() {
                "matches"
            } else {
                "differs from"
            }
        );
        out
    }
}
