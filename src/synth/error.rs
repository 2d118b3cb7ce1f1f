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
    Infeasible { status: String, reason: String },
    /// A motion the arm cannot make.
    #[error("step {step} (brick {brick:?}), {phase}: {source}")]
    Motion {
        step: usize,
        brick: String,
        phase: &'static str,
        #[source]
        source: RobotError,
    },
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
}
