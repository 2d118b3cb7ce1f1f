//! Errors of the synth stage.

use std::path::PathBuf;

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
    /// A motion the arm cannot make.
    #[error("step {step} (brick {brick:?}), {phase}, TCP goal ({:.3}, {:.3}, {:.3}) m in base: {source}", goal_m[0], goal_m[1], goal_m[2])]
    Motion {
        step: usize,
        brick: String,
        phase: &'static str,
        goal_m: [f64; 3],
        #[source]
        source: Box<RobotError>,
    },
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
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
            SynthError::Fault { .. } | SynthError::Initial { .. } | SynthError::Config(_)
        )
    }
}
