//! Simulated runs with ground truth (`duplo-batch synth`): target spec → plan → simulated
//! execution with injected faults → rendered RGB-D and robot state → an MCAP recording with
//! the truth on `/gt/*` topics. Everything that makes a recording of an assembly run that
//! never happened on a robot lives here.
//!
//! - [`layout`]: plates, loose bricks, staging area; [`actions`]: the executed plan;
//! - [`execute`]: the state machine, motion and fault consequences on one clock;
//! - [`fault`]: fault modes, `MODE@STEP[:MAG]`, drawn faults; [`profile`]: speeds and rates;
//! - [`scene`]: the world as the camera sees it — the static [`scene::Workspace`] (table, two
//!   baseplates) and, per frame, a [`scene::FrameScene`] (bricks, the arm at its joint values,
//!   the gripper, glare spots);
//! - [`camera`]: the fixed RealSense-D435-like camera (the shared
//!   [`crate::model::camera::PinholeCamera`] with a rate and a pose), movable for perturbation
//!   tests;
//! - [`render`]: a CPU z-buffer rasteriser producing aligned colour (rgb8) and depth (16UC1 mm)
//!   with a D435-like depth noise model, and the exact visible instance id of every pixel;
//! - [`record`]: the CDR encoder and the MCAP recorder; [`recording`]: a run's topics;
//! - [`run`]: one run from its inputs; [`campaign`]: many, over the tier structures that
//!   [`tier_specs`] embeds.

pub mod actions;
pub mod camera;
pub mod campaign;
pub mod error;
pub mod execute;
pub mod fault;
pub mod layout;
pub mod profile;
pub mod record;
pub mod recording;
pub mod render;
pub mod run;
pub mod scene;
pub mod tier_specs;

pub use error::SynthError;
