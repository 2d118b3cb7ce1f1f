//! Replay's errors and warnings. An error stops the run (the recording cannot be replayed at
//! all: no joint states, no target spec); everything else — a missing optional topic, a clock
//! jump, a step cut by the end of the recording, bricks never seen — is a [`Warning`] that names
//! the file and the place, and the affected rows are marked.

use std::path::PathBuf;

pub use crate::ingest::Warning;

/// Why a recording could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Sync(#[from] crate::sync::SyncError),
    #[error(transparent)]
    Perception(#[from] crate::perception::run::PerceptionError),
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    #[error(transparent)]
    Input(#[from] crate::error::InputError),
    #[error("{}: topic {topic} is missing or empty; it is needed for {needed_for}", path.display())]
    MissingTopic {
        path: PathBuf,
        topic: String,
        needed_for: &'static str,
    },
    #[error("{}: no target spec: the recording has no target.yaml attachment; give one with --spec", path.display())]
    NoSpec { path: PathBuf },
    #[error("{}: attachment target.yaml: {error}", path.display())]
    Spec {
        path: PathBuf,
        error: crate::model::SpecError,
    },
    #[error("{}: --evaluate needs /gt/bricks and /assembly/event, which the recording lacks (not a synth recording?)", path.display())]
    NoTruth { path: PathBuf },
}

impl ReplayError {
    /// Whether the input (recording, spec, pipeline), not the machine, is at fault.
    pub fn is_bad_input(&self) -> bool {
        match self {
            ReplayError::Output(e) => e.is_bad_input(),
            _ => true,
        }
    }
}
