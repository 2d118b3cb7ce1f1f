//! RGB-D rendering of synth scenes: colour (rgb8), depth aligned to colour (16UC1 mm) and the
//! exact visible instance id of every pixel (the truth of `/gt/instances`).
//!
//! This module owns the renderer: [`render_frame`], [`render_frames`] and the [`Renderer`]
//! behind them, [`RenderConfig`], [`RgbdFrame`] and [`RenderError`]. It is a small hand-written
//! CPU z-buffer rasteriser: no Rust crate does a small, dependency-light CPU z-buffer well
//! (the software renderers found are either GPU APIs behind a software fallback or toy
//! line-drawers), and what is needed is narrow — boxes, cylinders and capsules at one fixed
//! camera, a few ms a frame.
//!
//! - [`mesh`]: scene → triangles in the optical frame (boxes; studs as 12-sided cylinders; the
//!   arm's links from [`crate::robot::body`] at forward kinematics and the gripper's flange as
//!   smooth cylinders and capsules);
//! - [`raster`]: near-plane clipping, edge-function rasterisation, z-buffer, Lambert +
//!   ambient (per face on flat faces, per pixel from interpolated normals on curved ones),
//!   Blinn-Phong highlights on plastic when [`RenderConfig::specular`] is on, and the instance
//!   id of the nearest surface per pixel;
//! - [`glare`]: bright blobs composited over the colour, the depth and instance ids left as the
//!   surface's;
//! - [`noise`]: the D435-like depth noise ([`DepthNoise`]) and the conversion to millimetres.
//!
//! **Static cache.** The camera is fixed, so [`Renderer::new`] rasterises the workspace (table,
//! plates and their hundreds of studs) once; each frame starts from a copy of those buffers and
//! draws only the bricks, the arm and the gripper over it. That is exact: a z-buffer's result does not
//! depend on the order in which opaque triangles are drawn (up to ties on shared edges).
//!
//! **Background.** Beyond the table the image shows [`BACKGROUND_RGB`] (a dim grey floor) with
//! depth 0: too far and too dark for the stereo matcher, as on the real camera.
//!
//! **Instances**: [`RgbdFrame::instance`] holds, per pixel, k where the k-th brick of
//! [`FrameScene::bricks`] (1-based) is the nearest surface, 0 where the table, a plate, the arm,
//! the gripper or nothing is; it is exact (no noise, no depth holes), so a brick's visible mask
//! is its pixels with id k.
//!
//! **Depth** is optical z (what a RealSense reports), not ray length. **Colour** gets no noise
//! (it stays compressible). **Determinism**: the noise of a frame comes from
//! `(config.seed, frame_index)` only, through a ChaCha8 stream seeded from both, so a frame is
//! the same bytes whether rendered alone, in a batch, or on another thread.
//!
//! ```
//! use duplo_batch::synth::camera::CameraModel;
//! use duplo_batch::synth::render::{render_frame, RenderConfig};
//! use duplo_batch::synth::scene::{FrameScene, Workspace};
//!
//! let ws = Workspace::example();
//! let eye = CameraModel::look_at([0.95, 0.0, 0.75], [0.45, 0.0, 0.0]);
//! let cam = CameraModel::d435(320, 240, 30.0, eye).unwrap();
//! let scene = FrameScene::example(&ws, 0);
//! let frame = render_frame(&ws, &cam, &scene, &RenderConfig::default(), 0).unwrap();
//! assert_eq!(frame.rgb.len(), 3 * 320 * 240);
//! assert!(frame.depth_mm.iter().any(|&d| d > 0));
//! // The example's bricks show with their ids 1..=n; the table and plates are 0.
//! assert!(frame.instance.iter().any(|&k| k == 1));
//! assert!(frame.instance.iter().all(|&k| usize::from(k) <= scene.bricks.len()));
//! ```

pub mod glare;
pub mod mesh;
pub mod noise;
pub mod raster;

use nalgebra::{Isometry3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

pub use noise::DepthNoise;

use crate::model::camera::CameraError;
use crate::robot::RobotError;
use crate::synth::camera::CameraModel;
use crate::synth::scene::{FrameScene, Workspace};
use mesh::Triangle;
use raster::{Framebuffer, LIGHT_IN_BASE, View};

/// Colour beyond the table (depth 0 there).
pub const BACKGROUND_RGB: [u8; 3] = [48, 48, 52];

/// How to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderConfig {
    /// Blinn-Phong highlights on plastic (bricks, plates, the gripper's palm).
    pub specular: bool,
    pub depth_noise: DepthNoise,
    /// Seed of the depth noise (with the frame index).
    pub seed: u64,
}

impl Default for RenderConfig {
    /// Specular on, default D435-like noise, seed 0.
    fn default() -> Self {
        RenderConfig {
            specular: true,
            depth_noise: DepthNoise::default(),
            seed: 0,
        }
    }
}

/// One rendered frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbdFrame {
    pub width: u32,
    pub height: u32,
    /// rgb8, row-major, 3 · width · height bytes.
    pub rgb: Vec<u8>,
    /// 16UC1 millimetres of optical z, aligned to colour, 0 = invalid.
    pub depth_mm: Vec<u16>,
    /// Visible instance per pixel: k for the k-th brick of the scene (1-based), 0 for none.
    pub instance: Vec<u16>,
}

/// Why a frame could not be rendered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("arm: {0}")]
    Arm(RobotError),
    #[error("{what} is not a finite rigid pose")]
    BadPose { what: &'static str },
    #[error("{what} = {value} out of range (finite, > 0, at most 100 m)")]
    BadSize { what: &'static str, value: f64 },
    #[error("{what} has {studs:?} studs (1..={max} a side)")]
    BadStuds {
        what: &'static str,
        studs: [u32; 2],
        max: u32,
    },
    #[error("gripper opening {opening_m} m out of range (0..={max_opening_m} m)")]
    BadOpening { opening_m: f64, max_opening_m: f64 },
    #[error("{count} bricks in a frame, at most {max} (one 16-bit instance id each)")]
    TooManyBricks { count: usize, max: usize },
    #[error("brick {index}: {source}")]
    Brick {
        index: usize,
        source: Box<RenderError>,
    },
    #[error("render config {name} = {value} out of range")]
    InvalidConfig { name: &'static str, value: f64 },
    #[error("frame index overflows u64 after {first} + {count}")]
    FrameIndexOverflow { first: u64, count: usize },
}

/// A renderer for one workspace and camera, with the static scene already drawn.
/// `Sync`: one renderer serves every thread of a batch.
#[derive(Debug, Clone)]
pub struct Renderer {
    cam: CameraModel,
    cfg: RenderConfig,
    optical_from_base: Isometry3<f64>,
    view: View,
    /// The workspace drawn once; its `instance` is left empty (all 0, see [`Renderer::new`]).
    static_layer: Framebuffer,
}

impl Renderer {
    /// Checks the camera, workspace and config, and rasterises the workspace once.
    pub fn new(ws: &Workspace, cam: &CameraModel, cfg: &RenderConfig) -> Result<Self, RenderError> {
        cam.validate()?;
        cfg.depth_noise.validate()?;
        mesh::check_workspace(ws)?;
        let optical_from_base = cam.base_from_optical.inverse();
        let light = optical_from_base.rotation * Vector3::from(LIGHT_IN_BASE).normalize();
        let k = &cam.intrinsics;
        let view = View {
            fx: k.fx as f32,
            fy: k.fy as f32,
            cx: k.cx as f32,
            cy: k.cy as f32,
            light: light.map(|c| c as f32),
            specular: cfg.specular,
        };
        let (w, h) = (k.width as usize, k.height as usize);
        let mut static_layer = Framebuffer::new(w, h, BACKGROUND_RGB);
        let triangles = mesh::workspace_triangles(ws, optical_from_base);
        raster::draw_triangles(&mut static_layer, &triangles, &view);
        // Nothing static is a brick (`mesh::workspace_triangles`): the cached ids would be all
        // 0, so the cache keeps none and each frame starts from zeros (writing them costs less
        // than copying them).
        static_layer.instance = Vec::new();
        Ok(Renderer {
            cam: cam.clone(),
            cfg: cfg.clone(),
            optical_from_base,
            view,
            static_layer,
        })
    }

    pub fn camera(&self) -> &CameraModel {
        &self.cam
    }

    pub fn config(&self) -> &RenderConfig {
        &self.cfg
    }

    /// Renders one frame over the cached static scene.
    pub fn render(&self, scene: &FrameScene, frame_index: u64) -> Result<RgbdFrame, RenderError> {
        mesh::check_frame_scene(scene)?;
        let mut triangles: Vec<Triangle> = Vec::new();
        mesh::frame_triangles(scene, self.optical_from_base, &mut triangles);
        // Nearest first: what lies behind then fails the z-test before it is shaded. The
        // result is the same in any order (opaque z-buffer); the sort only saves work.
        triangles.sort_by(|a, b| nearest_z(a).total_cmp(&nearest_z(b)));
        let mut fb = self.static_layer.clone();
        fb.instance = vec![mesh::NO_INSTANCE; fb.width * fb.height];
        raster::draw_triangles(&mut fb, &triangles, &self.view);
        glare::composite_glare(&mut fb, &self.cam, &scene.glare);
        let mut rng = frame_rng(self.cfg.seed, frame_index);
        let focal_px = self.view.fx.min(self.view.fy);
        let depth_mm = noise::depth_to_mm(&fb, &self.cfg.depth_noise, focal_px, &mut rng);
        Ok(RgbdFrame {
            width: self.cam.intrinsics.width,
            height: self.cam.intrinsics.height,
            rgb: fb.rgb,
            depth_mm,
            instance: fb.instance,
        })
    }

    /// Renders `scenes` in parallel (rayon), frame indices from `first_frame_index`, in order.
    pub fn render_many(
        &self,
        scenes: &[FrameScene],
        first_frame_index: u64,
    ) -> Result<Vec<RgbdFrame>, RenderError> {
        let overflow = RenderError::FrameIndexOverflow {
            first: first_frame_index,
            count: scenes.len(),
        };
        let count = u64::try_from(scenes.len()).map_err(|_| overflow.clone())?;
        if first_frame_index
            .checked_add(count.saturating_sub(1))
            .is_none()
        {
            return Err(overflow);
        }
        scenes
            .par_iter()
            .enumerate()
            .map(|(k, scene)| self.render(scene, first_frame_index + k as u64))
            .collect()
    }
}

/// The optical z of a triangle's nearest vertex.
fn nearest_z(t: &Triangle) -> f32 {
    t.p[0].z.min(t.p[1].z).min(t.p[2].z)
}

/// The noise stream of one frame: ChaCha8 keyed by the seed and the frame index.
fn frame_rng(seed: u64, frame_index: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&frame_index.to_le_bytes());
    key[16..].copy_from_slice(b"synth/depth/v1\0\0");
    ChaCha8Rng::from_seed(key)
}

/// Renders one frame. Deterministic: the noise comes from (config.seed, frame_index) only.
/// Draws the static workspace too; to render many frames of one run, build a [`Renderer`]
/// once (or call [`render_frames`]).
pub fn render_frame(
    ws: &Workspace,
    cam: &CameraModel,
    scene: &FrameScene,
    cfg: &RenderConfig,
    frame_index: u64,
) -> Result<RgbdFrame, RenderError> {
    Renderer::new(ws, cam, cfg)?.render(scene, frame_index)
}

/// Many frames in parallel with rayon (order preserved), the same result as calling
/// [`render_frame`] per frame with indices `first_frame_index + k`.
pub fn render_frames(
    ws: &Workspace,
    cam: &CameraModel,
    scenes: &[FrameScene],
    cfg: &RenderConfig,
    first_frame_index: u64,
) -> Result<Vec<RgbdFrame>, RenderError> {
    Renderer::new(ws, cam, cfg)?.render_many(scenes, first_frame_index)
}
