//! Replay: a recorded assembly run against its plan — steps and phases, the realized structure
//! after each step, the run's metrics and per-step failure labels with their evidence.
//!
//! It composes [`crate::ingest`] (the recording), [`crate::sync`] (TF, RGB-D pairs),
//! [`crate::perception`] (every brick's pose, tracks), [`crate::robot`] (the TCP by kinematics,
//! the gripper's opening) and [`crate::plan`] (the planner's re-check of each executed step).
//!
//! | module | owns |
//! |---|---|
//! | [`signals`] | joint states → TCP, opening, arm motion per sample; the check against `/tf` |
//! | [`phases`] | the state machine's transitions: from `/assembly/event`, or inferred |
//! | [`observe`] | one perception pass: detections reduced to what replay reads, with tracks |
//! | [`realized`] | realized bricks in the plate frame: geometry, lattice, matching, connections |
//! | [`evidence`] | each step's grasp, carry, placement and press evidence |
//! | [`labels`] | failure-mode labels with evidence, primary by cause order |
//! | [`metrics`] | the run's metrics (reference and benchmark definitions) |
//! | [`run`] | one recording replayed end to end ([`run::replay`]) |
//! | [`tables`] | `runs`, `steps`, `phases`, `bricks`, `failures` Parquet tables |
//! | [`command`] | `duplo-batch replay`: pipeline choice, tables, summary |
//! | [`evaluate`] | `--evaluate`: replay against the recording's `/gt/*` |
//! | [`error`] | [`ReplayError`] and warnings |

pub mod command;
pub mod error;
pub mod evaluate;
pub mod evidence;
pub mod labels;
pub mod metrics;
pub mod observe;
pub mod phases;
pub mod realized;
pub mod run;
pub mod signals;
pub mod tables;

pub use error::ReplayError;
pub use labels::Label;
pub use run::{Replay, ReplayOptions, replay};
