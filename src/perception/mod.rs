//! Offline perception from recorded RGB-D (issue 9): what stands on the plates, found from depth
//! first and named by colour second.
//!
//! This module owns the per-frame geometry stages. So far that is the first one, [`plane`]:
//! depth pixels back-projected into the camera's optical frame ([`depth_points`]), the plate and
//! table planes fitted to them by sequential RANSAC with a least-squares refinement
//! ([`fit_planes`]), and the planes the bricks stand on ([`support_planes`]). Bricks are what
//! stands above those planes; segmentation, colour and poses are the next stages.
//!
//! Over time, [`track`] follows each brick's [`Detection`](detection::Detection)s across frames
//! (resting, carried or placed) and fuses its poses over windows; [`query`] selects bricks by
//! colour, type and region (`--query`); [`frozen`] keeps one observation of the pick area to
//! answer later queries with the picked bricks left out (`--frozen`).
//!
//! It reads frames through [`crate::sync`] (pairs of decoded pixels, a [`PinholeCamera`] per
//! frame) and its tolerances from [`crate::pipeline`] (`perception.*`); it does no file I/O.
//! Points and planes are in the camera's optical frame (x right, y down, z forward), metres.
//!
//! [`PinholeCamera`]: crate::model::camera::PinholeCamera

pub mod detection;
pub mod frozen;
pub mod plane;
pub mod query;
pub mod track;

pub use frozen::{FrozenBrick, FrozenOptions, FrozenScene};
pub use plane::{
    DepthRange, Plane, PlaneError, PlaneOptions, SupportPlane, depth_points, fit_planes,
    support_planes,
};
pub use query::{Query, QueryError, Region, TypeFilter};
pub use track::{FusedPose, Pick, TrackOptions, TrackState, Tracker};
