//! Errors of the synth stage.

use std::path::PathBuf;

use crate::model::SpecError;
use crate::robot::RobotError;

/// Why a run could not be synthesised.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A `--fault` argument that does not parse or is out of range.
    #[error("fault {spec:?}: {message}")]
    Fault { spec: String, message: String },
    /// A bad `--initial` file.
    #[error("{file}: {message}")]
    Initial { file: String, message: String },
    /// A bad setting (profile, camera, time limit, ...).
    #[error("{0}")]
    Config(String),
    /// The planner found no assembly order.
    #[error("the target spec has no feasible assembly order ({status}): {reason}")]
    Infeasible {
        status: crate::plan::Status,
        reason: String,
    },
    /// A motion the arm cannot make. The robot's error (which says how far the pose is from
    /// the base and what the arm reaches) is part of the message, not a `source`, so that a
    /// printed error chain says it once.
    #[error(
        "step {step} (brick {brick:?}), {phase}, TCP goal ({:.3}, {:.3}, {:.3}) m in base: {cause}",
        goal_m[0], goal_m[1], goal_m[2]
    )]
    Motion {
        step: usize,
        brick: String,
        phase: &'static str,
        goal_m: [f64; 3],
        cause: Box<RobotError>,
    },
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    /// A folder that should hold specs does not exist.
    #[error("{}: no such folder", path.display())]
    MissingFolder { path: PathBuf },
    /// Runs of a campaign that could not be made (each has its `error` row in the manifest);
    /// bad input when one of them was an unreadable spec.
    #[error("{errors} of {runs} runs could not be made (status error in {})", manifest.display())]
    CampaignRuns {
        errors: usize,
        runs: usize,
        manifest: PathBuf,
        bad_input: bool,
    },
    /// A spec file that is not a valid target spec (the spec error names the brick and field).
    #[error("{}: {cause}", path.display())]
    Spec { path: PathBuf, cause: SpecError },
    #[error(transparent)]
    Render(#[from] super::render::RenderError),
    #[error(transparent)]
    Record(#[from] super::record::RecordError),
}

impl SynthError {
    /// Whether the error is the user's input (exit code 2), not a failure of the run.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            SynthError::Fault { .. }
                | SynthError::Initial { .. }
                | SynthError::Config(_)
                | SynthError::MissingFolder { .. }
                | SynthError::Spec { .. }
                | SynthError::CampaignRuns {
                    bad_input: true,
                    ..
                }
        )
    }
}
