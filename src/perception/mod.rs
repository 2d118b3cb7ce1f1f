//! Offline perception from recorded RGB-D (issue 9): what stands on the plates, found from depth
//! first and named by colour second.
//!
//! Per frame ([`frame`], behind the [`Detector`](frame::Detector) trait so that a learned
//! detector can replace the classical one): depth pixels back-projected ([`segment::Cloud`]),
//! the plate and table tops as parallel levels along the up direction small patches agree on
//! ([`levels`]; sequential RANSAC, [`plane`], where they agree on none), each pixel's height
//! above the plane under it, brick pixels (high enough) named by palette colour ([`color`];
//! the palette as the recording's light shows it, fitted to its first frames' bricks,
//! [`white_balance`]), connected regions of one colour split into stacked bricks by height
//! ([`segment`]), each region's footprint box fitted to the catalog's types ([`shape`]), a pose
//! from its top face and box refined by point-to-plane ICP against the type's model
//! ([`model`], [`icp`]), and its relation to the gripper. [`run`] does that over a
//! recording's RGB-D pairs (and adapts the detector to the recording first); [`debug`] draws
//! overlays; [`evaluate`] scores it against synth's ground truth (the only reader of `/gt/*`
//! here).
//!
//! Over time, [`track`] follows each brick's [`Detection`](detection::Detection)s across frames
//! (resting, carried or placed) and fuses its poses over windows; [`query`] selects bricks by
//! colour, type and region (`--query`); [`frozen`] keeps one observation of the pick area to
//! answer later queries with the picked bricks left out (`--frozen`).
//!
//! It reads frames through [`crate::sync`] (pairs of decoded pixels, a [`PinholeCamera`] per
//! frame) and its tolerances from [`crate::pipeline`] (`perception.*`); the only file it
//! writes is a debug overlay the caller asks for.
//! Points and planes are in the camera's optical frame (x right, y down, z forward), metres.
//!
//! [`PinholeCamera`]: crate::model::camera::PinholeCamera

pub mod color;
pub mod command;
pub mod debug;
pub mod detection;
pub mod evaluate;
pub mod frame;
pub mod frozen;
pub mod icp;
pub mod levels;
pub mod model;
pub mod perturb;
pub mod plane;
pub mod query;
pub mod run;
pub mod segment;
pub mod shape;
pub mod tables;
pub mod track;
pub mod white_balance;

pub use frozen::{FrozenBrick, FrozenOptions, FrozenScene};
pub use plane::{
    DepthRange, Plane, PlaneError, PlaneOptions, SupportPlane, depth_points, fit_planes,
    support_planes,
};
pub use query::{Query, QueryError, Region, TypeFilter};
pub use track::{FusedPose, Pick, TrackOptions, TrackState, Tracker};
