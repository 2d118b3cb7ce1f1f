//! Simulated runs: `synth` owns everything that makes a recording of an assembly run that never
//! happened on a robot — the scene, the camera, the renderer and its depth noise (and, added by
//! their owners, the motion, the faults and the MCAP recorder).
//!
//! - [`scene`]: the world as the camera sees it — the static [`scene::Workspace`] (table, two
//!   baseplates) and, per frame, a [`scene::FrameScene`] (bricks, gripper, glare spots);
//! - [`camera`]: the fixed RealSense-D435-like pinhole camera and its `CameraInfo` matrices;
//! - [`render`]: a CPU z-buffer rasteriser producing aligned colour (rgb8) and depth (16UC1 mm)
//!   with a D435-like depth noise model.

pub mod camera;
pub mod render;
pub mod scene;
