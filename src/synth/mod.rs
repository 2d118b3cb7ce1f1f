//! Simulated runs with ground truth (`duplo-batch synth`): target spec → plan → simulated
//! execution with injected faults → rendered RGB-D and robot state → an MCAP recording with
//! the truth on `/gt/*` topics.
//!
//! - [`layout`]: plates, loose bricks, staging area; [`actions`]: the executed plan;
//! - [`execute`]: the state machine, motion and fault consequences on one clock;
//! - [`fault`]: fault modes, `MODE@STEP[:MAG]`, drawn faults; [`profile`]: speeds and rates;
//! - [`scene`], [`camera`], [`render`]: what the camera sees; [`record`]: the MCAP writer.

pub mod actions;
pub mod error;
pub mod execute;
pub mod fault;
pub mod layout;
pub mod profile;
pub mod run;
pub mod scene;

pub use error::SynthError;
