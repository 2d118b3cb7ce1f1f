//! One RGB-D frame to detections: the [`Detector`] trait, and the classical detector that
//! implements it ([`GeometricDetector`]): planes, brick pixels, regions, oriented boxes against
//! the catalog, a pose from the top face and the box refined by ICP, and the gripper relation.
//!
//! The detector sits behind a trait so that a learned one (masks from a network, the same pose
//! stage after it) can be added without touching tracking, queries or the writers.

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::color::{CLIPPED, ColorClass, Palette, srgb8_to_linear};
use super::detection::{Detection, FitQuality, GripperRelation, yaw_symmetry_order};
use super::icp::{IcpOptions, refine};
use super::levels::{LevelOptions, fit_levels};
use super::model::BrickModel;
use super::plane::{DepthRange, PlaneOptions, fit_planes, support_planes};
use super::segment::{
    Cloud, Heights, Region, SegmentOptions, classify_brick_pixels, pixel_bbox, segment,
    split_layers, without_streaks,
};
use super::shape::{OrientedBox, canonical_types, fit_type, min_area_rect};
use super::white_balance::{self, ColorSample, WhiteBalance};
use crate::model::camera::PinholeCamera;
use crate::model::catalog::{BrickType, Catalog};
use crate::msg::image::Pixels;
use crate::pipeline::PerceptionSettings;
use crate::robot::gripper::GripperDims;
use crate::synth::scene::STUD_HEIGHT_M;

/// Distance (m) from the TCP within which a brick is the one between the fingers.
pub const HELD_RADIUS_M: f64 = 0.03;
/// Radius (m) of the sphere around the TCP and the flange whose image stands for the gripper's
/// silhouette when deciding whether it hides part of a brick.
pub const GRIPPER_RADIUS_M: f64 = 0.07;
/// Lowest top a brick region may have above its support, in layers (a brick is one layer
/// tall; a tilted one's low edge and depth noise take some of it).
pub const MIN_TOP_LAYERS: f64 = 0.75;
/// Highest a support plane may stand above or below the largest, in brick layers.
pub const SUPPORT_MAX_LAYERS: f64 = 0.8;
/// Share of a region's outline with something nearer (or the image border)
/// beside it above which its footprint may be cut.
pub const TRUNCATED_OUTLINE: f64 = 0.12;
/// [`TRUNCATED_OUTLINE`] for a region beside the gripper, whose fingers and pads hide it at
/// depths close to its own.
pub const TRUNCATED_OUTLINE_NEAR_GRIPPER: f64 = 0.02;
/// Largest tilt (deg) of a brick not in the gripper: one resting on a stud edge of another is
/// tipped by under 15°; more is a face fitted wrongly.
pub const MAX_RESTING_TILT_DEG: f64 = 20.0;
/// Height step (m) beyond a region's outline that marks a brick standing on it.
pub const COVER_STEP_M: f32 = 0.003;
/// How far (m, at the region's depth) beyond a region's outline [`occluded_outline_fraction`]
/// looks for a brick standing on it: that brick's side face, foreshortened, rises across
/// several pixels (8 at 640x480 and 0.7 m, 4 at 320x240).
const COVER_SEARCH_M: f64 = 0.009;
/// Points of a region used by ICP at most (every k-th, in pixel order).
const MAX_ICP_POINTS: usize = 600;

/// What one frame gives a detector.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    pub stamp_ns: i64,
    pub frame_index: u64,
    pub color: &'a Pixels,
    pub depth: &'a Pixels,
    pub camera: &'a PinholeCamera,
    /// The camera's pose in the base frame at the frame stamp, when TF has it.
    pub base_from_camera: Option<Isometry3<f64>>,
    /// The TCP and the flange in the camera frame at the frame stamp, when TF has them.
    pub tcp_in_camera: Option<Isometry3<f64>>,
    pub flange_in_camera: Option<Isometry3<f64>>,
    /// The gripper's body sizes (in the TCP frame), to tell its palm from a brick.
    pub gripper: Option<GripperDims>,
    /// Plate frames (name, pose in base) that name a detection's region.
    pub plates: &'a [(String, Isometry3<f64>)],
    /// A point on each plate in the base frame (see [`super::run::plate_anchors`]).
    pub plate_anchors: &'a [(String, Vector3<f64>)],
}

/// Why a region was not reported as a brick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// Too few points facing up to fit a top face.
    NoTopFace,
    /// Its footprint fits no catalog type (the arm, a highlight, two bricks merged).
    NoCatalogType,
    /// The type it fits does not come in its colour.
    ColorNotInType,
    /// ICP left too few points on the model.
    PoorFit,
    /// Not in the gripper, yet tipped further than a brick resting on studs can be (a plate's
    /// edge, a side face fitted as a top).
    Implausible,
    /// Its top stands lower than a brick's (the side of a plate, a cable): no brick is under
    /// [`MIN_TOP_LAYERS`] of a layer tall.
    TooLow,
    /// It lies inside the gripper's palm and flange (a white hand's top face looks like a
    /// white brick's): it is the robot.
    OnGripper,
    /// At its fitted pose the camera sees through more of the model than it sees of it: the
    /// depth puts free space where the brick would be (blurred edges between two bricks read
    /// as a third colour, a shadow), so no brick is there.
    SeenThrough,
}

/// A region set aside: why, and where (for the tables and the debug overlays).
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    pub why: Rejection,
    /// Its palette colour's name.
    pub color: String,
    pub pixels: u32,
    /// Pixel box `[u0, v0, u1, v1]`, inclusive.
    pub bbox: [u32; 4],
}

/// One frame's detections and what was set aside.
#[derive(Debug, Clone, Default)]
pub struct FrameDetections {
    pub detections: Vec<Detection>,
    pub rejected: Vec<Rejected>,
    /// Support planes found (table and plate tops).
    pub support_planes: usize,
}

/// Why a frame could not be processed at all.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FrameError {
    #[error(
        "depth image {width}x{height} ({encoding}) is not a depth image of the camera's {camera_width}x{camera_height}"
    )]
    Depth {
        width: u32,
        height: u32,
        encoding: &'static str,
        camera_width: u32,
        camera_height: u32,
    },
    #[error(
        "colour image is {width}x{height}, the depth image {depth_width}x{depth_height}; perception needs depth aligned to colour"
    )]
    NotAligned {
        width: u32,
        height: u32,
        depth_width: u32,
        depth_height: u32,
    },
    #[error("colour image has no rgb8/bgr8/rgba8 pixels")]
    NotColor,
}

/// A per-frame brick detector.
pub trait Detector: Sync {
    fn detect(&self, frame: &FrameInput<'_>) -> Result<FrameDetections, FrameError>;

    /// This detector adapted to a recording from its first frames (the colour of its light,
    /// [`super::white_balance`]), or `None` to keep it as it is.
    fn adapted(&self, _first: &[FrameInput<'_>]) -> Option<Adapted> {
        None
    }
}

/// A detector adapted to a recording, and the light it was adapted to.
pub struct Adapted {
    pub detector: Box<dyn Detector>,
    pub white_balance: WhiteBalance,
}

/// The classical detector (see the module doc and [`super`]).
#[derive(Debug, Clone)]
pub struct GeometricDetector {
    settings: PerceptionSettings,
    palette: Palette,
    pitch_m: f64,
    layer_m: f64,
    types: Vec<BrickType>,
    models: Vec<BrickModel>,
    colors: Vec<String>,
}

impl GeometricDetector {
    pub fn new(catalog: &Catalog, settings: &PerceptionSettings) -> GeometricDetector {
        let types: Vec<BrickType> = canonical_types(catalog).into_iter().cloned().collect();
        let models = types
            .iter()
            .map(|t| BrickModel::new(t, catalog.stud_pitch_m))
            .collect();
        let palette = Palette::new(&catalog.palette, settings.color_max_delta_e);
        GeometricDetector {
            settings: settings.clone(),
            colors: palette.names().to_vec(),
            palette,
            pitch_m: catalog.stud_pitch_m,
            layer_m: catalog.layer_height_m,
            types,
            models,
        }
    }

    /// The depth range of [`Cloud::from_depth`] (public for the stage timings of
    /// `benches/perception_frame.rs`, like the two below).
    pub fn depth_range(&self) -> DepthRange {
        DepthRange {
            min_m: self.settings.depth_min_m,
            max_m: self.settings.depth_max_m,
        }
    }

    /// The RANSAC options of the support planes.
    pub fn plane_options(&self) -> PlaneOptions {
        PlaneOptions {
            inlier_m: self.settings.plane_inlier_m,
            iterations: self.settings.plane_ransac_iterations,
            min_inliers: 200,
            max_planes: 3,
            seed: 0x5eed,
        }
    }

    /// The planes bricks may stand on: parallel levels from patch normals
    /// ([`super::levels`]), or sequential RANSAC where the patches agree on no up direction.
    pub fn support_candidates(&self, cloud: &Cloud, stride: u32) -> Vec<super::plane::Plane> {
        let options = self.plane_options();
        let (grid, width) = cloud.strided_grid(stride);
        let levels = fit_levels(
            &grid,
            width,
            &LevelOptions {
                inlier_m: options.inlier_m,
                min_inliers: options.min_inliers,
            },
        );
        if !levels.is_empty() {
            return levels;
        }
        fit_planes(&cloud.strided(stride), &options).unwrap_or_default()
    }

    /// The region options at `camera`'s resolution.
    pub fn segment_options(&self, camera: &PinholeCamera) -> SegmentOptions {
        // The smallest type's top at 1 m covers this many pixels; a third of it at the
        // farthest depth is the smallest region kept.
        let smallest = self
            .types
            .iter()
            .map(|t| f64::from(t.studs[0] * t.studs[1]))
            .fold(f64::INFINITY, f64::min)
            * self.pitch_m
            * self.pitch_m;
        let px_at_max = smallest * camera.fx * camera.fy / self.settings.depth_max_m.powi(2);
        SegmentOptions {
            min_height_m: self.settings.brick_min_height_m,
            max_height_m: 8.0 * self.layer_m,
            layer_m: self.layer_m,
            depth_step_m: 4.0 / camera.fx.max(1.0) + 0.006,
            min_pixels: (px_at_max / 3.0).max(6.0) as usize,
        }
    }
}

impl Detector for GeometricDetector {
    /// Fitted to the bricks its first frames show whole and free of the gripper.
    fn adapted(&self, first: &[FrameInput<'_>]) -> Option<Adapted> {
        let samples: Vec<ColorSample> = first
            .iter()
            .filter_map(|f| self.detect(f).ok())
            .flat_map(|found| found.detections)
            .filter(|d| !d.partial && d.gripper == GripperRelation::Free)
            .filter_map(|d| {
                let class = self.colors.iter().position(|c| *c == d.color)?;
                Some(ColorSample {
                    class: class as ColorClass,
                    linear: d.color_linear,
                })
            })
            .collect();
        let white_balance = white_balance::estimate(&samples, &self.palette)?;
        if !white_balance.matters() {
            return None;
        }
        let palette = self.palette.under_light(white_balance.gains);
        white_balance::keeps_names(&samples, &self.palette, &palette).then(|| Adapted {
            detector: Box::new(GeometricDetector {
                palette,
                ..self.clone()
            }),
            white_balance,
        })
    }

    fn detect(&self, frame: &FrameInput<'_>) -> Result<FrameDetections, FrameError> {
        self.detect_traced(frame, None)
    }
}

/// What ICP was given and gave for one detection (see
/// [`GeometricDetector::detect_with_icp_cases`]), for comparing it with another registration.
#[derive(Debug, Clone)]
pub struct IcpCase {
    /// Index of the type's model in [`GeometricDetector::models`].
    pub model: usize,
    /// The region's points ICP registered (camera frame, m).
    pub scene: Vec<Vector3<f64>>,
    /// The pose from the top face and the box that ICP started from (camera from model).
    pub start: Isometry3<f64>,
    /// [`register`]'s result from `start`, before the yaw fold.
    pub pose: Isometry3<f64>,
}

impl GeometricDetector {
    /// The models of the catalog's canonical types, as ICP uses them.
    pub fn models(&self) -> &[BrickModel] {
        &self.models
    }

    /// [`Detector::detect`], with each detection's [`IcpCase`] (one per detection, in order):
    /// for a side-by-side comparison with another ICP (`benches/perception_open3d.sh`).
    pub fn detect_with_icp_cases(
        &self,
        frame: &FrameInput<'_>,
    ) -> Result<(FrameDetections, Vec<IcpCase>), FrameError> {
        let mut cases = Vec::new();
        let found = self.detect_traced(frame, Some(&mut cases))?;
        Ok((found, cases))
    }

    fn detect_traced(
        &self,
        frame: &FrameInput<'_>,
        mut trace: Option<&mut Vec<IcpCase>>,
    ) -> Result<FrameDetections, FrameError> {
        let cam = frame.camera;
        let cloud = Cloud::from_depth(frame.depth, cam, self.depth_range()).ok_or_else(|| {
            let (width, height) = frame.depth.dimensions();
            FrameError::Depth {
                width,
                height,
                encoding: super::plane::encoding_name(frame.depth),
                camera_width: cam.width,
                camera_height: cam.height,
            }
        })?;
        if frame.color.dimensions() != frame.depth.dimensions() {
            let (width, height) = frame.color.dimensions();
            let (depth_width, depth_height) = frame.depth.dimensions();
            return Err(FrameError::NotAligned {
                width,
                height,
                depth_width,
                depth_height,
            });
        }
        let stride = (cam.width / 160).max(1);
        let planes = self.support_candidates(&cloud, stride);
        // Plates are thinner than a brick layer: a parallel plane a layer or more above the
        // largest is the tops of bricks standing on it, not something they stand on.
        let support: Vec<_> = support_planes(&planes)
            .into_iter()
            .filter(|s| s.height_m.abs() < SUPPORT_MAX_LAYERS * self.layer_m)
            .collect();
        let mut out = FrameDetections {
            support_planes: support.len(),
            ..FrameDetections::default()
        };
        let Some(heights) = Heights::new(&cloud, &planes, &support, self.settings.plane_inlier_m)
        else {
            return Ok(out);
        };
        let options = self.segment_options(cam);
        let classes = classify_brick_pixels(frame.color, &heights, &self.palette, &options)
            .ok_or(FrameError::NotColor)?;
        let regions: Vec<Region> = segment(&cloud, &heights, &classes, &options)
            .into_iter()
            .flat_map(|r| split_layers(r, &cloud, &heights, &options, STUD_HEIGHT_M))
            .collect();
        // Which region owns each pixel, for the outline tests.
        let mut owner = vec![u32::MAX; cloud.points.len()];
        for (k, region) in regions.iter().enumerate() {
            for &i in &region.pixels {
                owner[i as usize] = k as u32;
            }
        }
        for (k, region) in regions.iter().enumerate() {
            let owned = Owned {
                owner: &owner,
                id: k as u32,
            };
            match self.instance(frame, &cloud, &heights, region, owned, trace.as_deref_mut()) {
                Ok(mut d) => {
                    d.index = out.detections.len() as u32;
                    out.detections.push(d);
                }
                Err(why) => out.rejected.push(Rejected {
                    why,
                    color: self.colors[usize::from(region.class)].clone(),
                    pixels: region.pixels.len() as u32,
                    bbox: pixel_bbox(&region.pixels, cloud.width),
                }),
            }
        }
        if let Some(base_from_camera) = frame.base_from_camera {
            let plates = plate_extents(
                &cloud,
                &heights,
                &base_from_camera,
                frame.plates,
                frame.plate_anchors,
                self.settings.plane_inlier_m,
            );
            for d in &mut out.detections {
                if let Some(base) = d.base_pose {
                    d.region = region_of(&plates, &base);
                }
            }
        }
        Ok(out)
    }
}

impl GeometricDetector {
    /// A region to a detection, or why it is none.
    fn instance(
        &self,
        frame: &FrameInput<'_>,
        cloud: &Cloud,
        heights: &Heights,
        region: &Region,
        owned: Owned<'_>,
        trace: Option<&mut Vec<IcpCase>>,
    ) -> Result<Detection, Rejection> {
        let pts: Vec<Vector3<f64>> = region
            .pixels
            .iter()
            .filter_map(|&i| cloud.point(i as usize))
            .collect();
        let top: Vec<Vector3<f64>> = region
            .pixels
            .iter()
            .zip(&region.top)
            .filter(|(_, t)| **t)
            .filter_map(|(&i, _)| cloud.point(i as usize))
            .collect();
        if top.len() < 8 {
            return Err(Rejection::NoTopFace);
        }
        if inside_gripper_body(frame, &pts) {
            return Err(Rejection::OnGripper);
        }
        let mut hs: Vec<f32> = region
            .pixels
            .iter()
            .map(|&i| heights.h[i as usize])
            .collect();
        hs.sort_by(f32::total_cmp);
        let h95 = f64::from(hs[(hs.len() * 95 / 100).min(hs.len() - 1)]);
        if h95 < MIN_TOP_LAYERS * self.layer_m {
            return Err(Rejection::TooLow);
        }
        let normal = fit_normal(&top, &heights.up);
        let (e1, e2) = plane_basis(&normal);
        // The box of the region without its streaks (mixed pixels along a neighbour's edge
        // would stretch it past every type), or of all of it where that leaves too little.
        let core = without_streaks(&region.pixels, cloud.width as usize);
        let boxed = if core.len() >= 8 {
            &core
        } else {
            &region.pixels
        };
        let flat: Vec<[f64; 2]> = boxed
            .iter()
            .filter_map(|&i| cloud.point(i as usize))
            .map(|p| [p.dot(&e1), p.dot(&e2)])
            .collect();
        let obb = min_area_rect(&flat).ok_or(Rejection::NoCatalogType)?;
        let type_refs: Vec<&BrickType> = self.types.iter().collect();
        let fit = fit_type(
            obb.size,
            &type_refs,
            self.pitch_m,
            self.settings.box_size_tolerance_m,
        )
        .ok_or(Rejection::NoCatalogType)?;
        // Between the fingers: the fingers hide part of it at its own depth.
        let top_centre = top.iter().sum::<Vector3<f64>>() / top.len() as f64;
        let between_fingers = frame.tcp_in_camera.is_some_and(|tcp| {
            (tcp.translation.vector - top_centre).norm() <= HELD_RADIUS_M + self.layer_m / 2.0
        });
        // Beside the gripper, less of its outline need be hidden to doubt it.
        let near_gripper = gripper_relation(
            frame,
            &Isometry3::translation(0.0, 0.0, -1.0),
            region,
            cloud.width,
        ) != GripperRelation::Free;
        // Above this brick's studs: nominally a whole layer plus studs, but a brick resting on
        // the studs of its support (not pressed down) reads a stud higher, so its own top
        // counts.
        let nominal = f64::from(region.layer + 1) * self.layer_m + STUD_HEIGHT_M;
        let cover_above = nominal.max(h95) as f32 + COVER_STEP_M;
        let reach_px = (COVER_SEARCH_M * frame.camera.fx / top_centre.z.max(0.1)).round();
        let outline = outline_flags(
            region,
            owned,
            cloud,
            heights,
            cover_above,
            reach_px.clamp(2.0, 16.0) as i64,
        );
        let hidden = occluded_outline_fraction(&outline);
        let truncated = between_fingers
            || hidden > TRUNCATED_OUTLINE
            || (near_gripper && hidden > TRUNCATED_OUTLINE_NEAR_GRIPPER);
        let largest = self
            .types
            .iter()
            .map(|t| t.studs[0] * t.studs[1])
            .max()
            .unwrap_or(0);
        // Between the fingers the fingers cut it anywhere; elsewhere a larger type must fit
        // through the sides that are hidden.
        let larger = if between_fingers {
            fit.brick_type.studs[0] * fit.brick_type.studs[1] < largest
        } else {
            larger_type_could_fit(
                obb.size,
                fit.brick_type,
                &self.types,
                self.pitch_m,
                self.settings.box_size_tolerance_m,
                hidden_by_side(&outline, cloud, &obb, &e1, &e2),
            )
        };
        // Partly hidden (by the gripper, the arm, a brick on it or beside it, the image
        // border) so that a larger type would fit what is hidden: a partial view, of its
        // colour, the hidden part keeping its type (its track names it).
        let partial = truncated && larger;
        let color = self.colors[usize::from(region.class)].clone();
        if !fit.brick_type.allows_color(&color) {
            return Err(Rejection::ColorNotInType);
        }
        let ti = self
            .types
            .iter()
            .position(|t| t.name == fit.brick_type.name)
            .unwrap_or(0);
        let model = &self.models[ti];
        let start = initial_pose(&top, &normal, &e1, &e2, &obb, model);
        let step = pts.len().div_ceil(MAX_ICP_POINTS).max(1);
        let scene: Vec<Vector3<f64>> = pts.iter().step_by(step).copied().collect();
        let (pose, quality) = register(model, &scene, start);
        if quality.inlier_fraction < 0.5 {
            return Err(Rejection::PoorFit);
        }
        let order = yaw_symmetry_order(model.studs);
        let camera_pose = fold_yaw(&pose, frame.base_from_camera.as_ref(), order);
        let agreement = depth_agreement(model, &camera_pose, frame.camera, cloud);
        if agreement.seen_through > agreement.visible {
            return Err(Rejection::SeenThrough);
        }
        let mut d = self.detection(
            frame,
            cloud,
            heights,
            region,
            fit.error_m,
            &obb,
            color,
            model,
            camera_pose,
            quality,
            agreement.visible,
        );
        if d.tilt_deg > MAX_RESTING_TILT_DEG && d.gripper != GripperRelation::Held {
            return Err(Rejection::Implausible);
        }
        if partial {
            d.partial = true;
            d.brick_type.clear();
        }
        // Only a kept detection's case, so that the cases stay one per detection, in order.
        if let Some(cases) = trace {
            cases.push(IcpCase {
                model: ti,
                scene,
                start,
                pose,
            });
        }
        Ok(d)
    }

    #[allow(clippy::too_many_arguments)]
    fn detection(
        &self,
        frame: &FrameInput<'_>,
        cloud: &Cloud,
        heights: &Heights,
        region: &Region,
        box_error_m: f64,
        obb: &OrientedBox,
        color: String,
        model: &BrickModel,
        camera_pose: Isometry3<f64>,
        fit: FitQuality,
        visible_fraction: f64,
    ) -> Detection {
        let z_axis = camera_pose.rotation * Vector3::z();
        let tilt_deg = z_axis.dot(&heights.up).clamp(-1.0, 1.0).acos().to_degrees();
        let centre = camera_pose.translation.vector;
        let level = heights.levels[usize::from(region.support)];
        let bottom_height_m =
            heights.up.dot(&centre) + heights.offset_m - level - model.size_m[2] / 2.0;
        let (color_linear, delta_e) = self.region_color(frame.color, region);
        let color_score = (1.0 - delta_e / self.settings.color_max_delta_e).clamp(0.0, 1.0);
        let geometry_score =
            (1.0 - box_error_m / self.settings.box_size_tolerance_m).clamp(0.0, 1.0);
        let base_pose = frame.base_from_camera.map(|b| b * camera_pose);
        Detection {
            stamp_ns: frame.stamp_ns,
            frame_index: frame.frame_index,
            index: 0,
            color,
            brick_type: model.type_name.clone(),
            color_delta_e: delta_e,
            color_linear,
            box_size_m: obb.size,
            score: (color_score + geometry_score + fit.inlier_fraction) / 3.0,
            camera_pose,
            base_pose,
            tilt_deg,
            bottom_height_m,
            fit,
            visible_fraction,
            pixels: region.pixels.len() as u32,
            bbox: pixel_bbox(&region.pixels, cloud.width),
            gripper: gripper_relation(frame, &camera_pose, region, cloud.width),
            partial: false,
            // Named after the frame's plates are found ([`region_of`]); empty without a base pose.
            region: String::new(),
        }
    }

    /// The region's mean linear colour over its pixels that no channel clips (black where
    /// every pixel clips: no evidence of the light), and the ΔE of its mean over all its
    /// pixels against its palette colour.
    fn region_color(&self, color: &Pixels, region: &Region) -> ([f64; 3], f64) {
        let mut all = ([0.0; 3], 0.0);
        let mut unclipped = ([0.0; 3], 0.0);
        for &i in &region.pixels {
            if let Some(rgb) = rgb_at(color, i as usize) {
                let l = srgb8_to_linear(rgb);
                add_color(&mut all, l);
                if l.iter().all(|&v| v < CLIPPED) {
                    add_color(&mut unclipped, l);
                }
            }
        }
        let mean = |(sum, n): ([f64; 3], f64)| (n > 0.0).then(|| sum.map(|s| s / n));
        let Some(mean_all) = mean(all) else {
            return ([0.0; 3], f64::INFINITY);
        };
        (
            mean(unclipped).unwrap_or([0.0; 3]),
            self.palette.delta_e_to(mean_all, region.class),
        )
    }
}

fn add_color(acc: &mut ([f64; 3], f64), linear: [f64; 3]) {
    for (sum, v) in acc.0.iter_mut().zip(linear) {
        *sum += v;
    }
    acc.1 += 1.0;
}

fn rgb_at(color: &Pixels, i: usize) -> Option<[u8; 3]> {
    match color {
        Pixels::Rgb8(img) => img
            .as_raw()
            .get(3 * i..3 * i + 3)
            .map(|s| [s[0], s[1], s[2]]),
        Pixels::Rgba8(img) => img
            .as_raw()
            .get(4 * i..4 * i + 3)
            .map(|s| [s[0], s[1], s[2]]),
        _ => None,
    }
}

/// The detector's ICP: [`refine`] from `start` with 8 mm inliers (at most 10 iterations),
/// then from there with the defaults (4 mm, 20).
pub fn register(
    model: &BrickModel,
    scene: &[Vector3<f64>],
    start: Isometry3<f64>,
) -> (Isometry3<f64>, FitQuality) {
    let coarse = refine(
        model,
        scene,
        start,
        &IcpOptions {
            inlier_m: 0.008,
            max_iterations: 10,
            ..IcpOptions::default()
        },
    )
    .0;
    refine(model, scene, coarse, &IcpOptions::default())
}

/// Unit normal of the plane of `points` ([`super::levels::image_plane_fit`]), turned to
/// `up`'s side; `up` where none fits.
fn fit_normal(points: &[Vector3<f64>], up: &Vector3<f64>) -> Vector3<f64> {
    match super::levels::image_plane_fit(points) {
        Some((n, _)) if n.dot(up) < 0.0 => -n,
        Some((n, _)) => n,
        None => *up,
    }
}

/// Two unit vectors completing `n` to a right-handed basis.
fn plane_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    (e1, e2)
}

/// The pose from the top face and the footprint box: z along the face normal, x along the
/// type's first stud count, the centre half a body below the face under the box centre.
fn initial_pose(
    top: &[Vector3<f64>],
    normal: &Vector3<f64>,
    e1: &Vector3<f64>,
    e2: &Vector3<f64>,
    obb: &OrientedBox,
    model: &BrickModel,
) -> Isometry3<f64> {
    // The face itself, not the stud tops: a low quantile of the top points' heights.
    let mut levels: Vec<f64> = top.iter().map(|p| p.dot(normal)).collect();
    levels.sort_by(f64::total_cmp);
    let face = levels[levels.len() * 3 / 10];
    let long = e1 * obb.axis[0] + e2 * obb.axis[1];
    let x = if model.size_m[0] >= model.size_m[1] {
        long
    } else {
        normal.cross(&long)
    };
    let y = normal.cross(&x);
    let rot = Rotation3::from_basis_unchecked(&[x, y, *normal]);
    let centre = e1 * obb.centre[0] + e2 * obb.centre[1] + normal * (face - model.size_m[2] / 2.0);
    Isometry3::from_parts(
        Translation3::from(centre),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// The twin of `camera_from_model` under the yaw symmetry whose x axis points most along the
/// base x axis (the camera's x without a base frame), so that one brick always gets one yaw.
fn fold_yaw(
    camera_from_model: &Isometry3<f64>,
    base_from_camera: Option<&Isometry3<f64>>,
    order: u32,
) -> Isometry3<f64> {
    let reference = match base_from_camera {
        Some(b) => b.rotation.inverse() * Vector3::x(),
        None => Vector3::x(),
    };
    let step = std::f64::consts::TAU / f64::from(order.max(1));
    let best = (0..order.max(1))
        .map(|k| {
            camera_from_model.rotation
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), step * f64::from(k))
        })
        .max_by(|a, b| {
            (a * Vector3::x())
                .dot(&reference)
                .total_cmp(&(b * Vector3::x()).dot(&reference))
        })
        .unwrap_or(camera_from_model.rotation);
    Isometry3::from_parts(camera_from_model.translation, best)
}

/// How a recorded depth image agrees with a brick model at a pose, over the model's
/// camera-facing points that land in the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DepthAgreement {
    /// Fraction of the facing points whose pixel shows them (depth within
    /// [`SEEN_DEPTH_M`]).
    pub visible: f64,
    /// Fraction of the facing points whose pixel shows a surface more than
    /// [`SEEN_THROUGH_DEPTH_M`] behind them: the camera looked through where the model says
    /// a brick is. Something in front (the gripper, another brick) never counts here.
    pub seen_through: f64,
}

/// Depth within which a model point counts as seen (a D435's noise at a metre, with room for
/// the pose's own error).
const SEEN_DEPTH_M: f64 = 0.006;
/// Depth behind a model point beyond which the camera saw through it: half a layer, well
/// outside the noise and the pose error, so that only free space counts.
const SEEN_THROUGH_DEPTH_M: f64 = 0.010;

/// The depth image against the model at `camera_from_model` (see [`DepthAgreement`]).
pub(crate) fn depth_agreement(
    model: &BrickModel,
    camera_from_model: &Isometry3<f64>,
    camera: &PinholeCamera,
    cloud: &Cloud,
) -> DepthAgreement {
    let (mut facing, mut seen, mut through) = (0usize, 0usize, 0usize);
    for (p, n) in model.points.iter().zip(&model.normals).step_by(3) {
        let pc = camera_from_model * Point3::from(*p);
        if (camera_from_model.rotation * n).dot(&(-pc.coords)) <= 0.0 {
            continue;
        }
        facing += 1;
        let Some(uv) = camera.project(pc.coords.into()) else {
            continue;
        };
        let Some([u, v]) = camera.pixel_at(uv) else {
            continue;
        };
        let i = v as usize * cloud.width as usize + u as usize;
        let Some(obs) = cloud.point(i) else {
            continue;
        };
        let behind = obs.z - pc.z;
        if behind.abs() < SEEN_DEPTH_M {
            seen += 1;
        } else if behind > SEEN_THROUGH_DEPTH_M {
            through += 1;
        }
    }
    let share = |k: usize| {
        if facing == 0 {
            0.0
        } else {
            k as f64 / facing as f64
        }
    };
    DepthAgreement {
        visible: share(seen),
        seen_through: share(through),
    }
}

/// Held when the brick's centre is within [`HELD_RADIUS_M`] of the TCP; occluded when its
/// pixels come within the image of a [`GRIPPER_RADIUS_M`] sphere around the TCP or the flange.
/// Margin (m) around the gripper's palm and flange within which a region's centre is the
/// gripper: a pixel's depth error and the palm's rounded edges.
pub const GRIPPER_BODY_MARGIN_M: f64 = 0.01;

/// Whether the centroid of `pts` (camera frame) lies in the gripper's palm or flange, the box
/// from the palm's bottom to the flange face around the tool axis, grown by
/// [`GRIPPER_BODY_MARGIN_M`]. A brick between the fingers is below the palm, and is not.
fn inside_gripper_body(frame: &FrameInput<'_>, pts: &[Vector3<f64>]) -> bool {
    let (Some(tcp), Some(dims)) = (frame.tcp_in_camera, frame.gripper) else {
        return false;
    };
    if pts.is_empty() {
        return false;
    }
    let c = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    let p = tcp.inverse_transform_point(&Point3::from(c));
    let m = GRIPPER_BODY_MARGIN_M;
    let half = [
        dims.palm_size_m[0].max(2.0 * dims.flange_radius_m) / 2.0 + m,
        dims.palm_size_m[1].max(2.0 * dims.flange_radius_m) / 2.0 + m,
    ];
    p.x.abs() <= half[0]
        && p.y.abs() <= half[1]
        && p.z <= dims.palm_bottom_z_m + m
        && p.z >= dims.flange_z_m - m
}

fn gripper_relation(
    frame: &FrameInput<'_>,
    camera_pose: &Isometry3<f64>,
    region: &Region,
    width: u32,
) -> GripperRelation {
    let Some(tcp) = frame.tcp_in_camera else {
        return GripperRelation::Free;
    };
    if (tcp.translation.vector - camera_pose.translation.vector).norm() <= HELD_RADIUS_M {
        return GripperRelation::Held;
    }
    let cam = frame.camera;
    let spheres = [Some(tcp), frame.flange_in_camera];
    let bbox = pixel_bbox(&region.pixels, width);
    for s in spheres.into_iter().flatten() {
        let c = s.translation.vector;
        if c.z <= 0.0 {
            continue;
        }
        let Some(uv) = cam.project([c.x, c.y, c.z]) else {
            continue;
        };
        let r_px = GRIPPER_RADIUS_M * cam.fx / c.z;
        let nearest_u = uv[0].clamp(f64::from(bbox[0]), f64::from(bbox[2]));
        let nearest_v = uv[1].clamp(f64::from(bbox[1]), f64::from(bbox[3]));
        if (uv[0] - nearest_u).hypot(uv[1] - nearest_v) <= r_px {
            return GripperRelation::Occluded;
        }
    }
    GripperRelation::Free
}

/// The frame's pixel-to-region map and the region at hand: membership in O(1).
#[derive(Debug, Clone, Copy)]
struct Owned<'a> {
    owner: &'a [u32],
    id: u32,
}

/// A plate seen in the frame: its TF frame and the extent of its top's pixels in that frame.
#[derive(Debug, Clone)]
struct PlateExtent {
    name: String,
    plate_from_base: Isometry3<f64>,
    /// x min, y min, x max, y max in the plate frame (m).
    extent: [f64; 4],
}

/// How far (m) outside a plate's seen extent its anchor may be and the plate still be that
/// anchor's (an origin at the plate's corner lies on its edge).
const PLATE_ORIGIN_MARGIN_M: f64 = 0.02;
/// How far (m) outside the seen part of a plate its anchor may be when no seen part holds it:
/// the rest of the plate lies out of view, and a Duplo base plate is 38 cm across.
const PLATE_REACH_M: f64 = 0.4;
/// How far (m) outside a plate's seen extent a brick may stand and still be on it (its
/// footprint's edge hides the plate under it).
const ON_PLATE_MARGIN_M: f64 = 0.02;

/// The plates of the frame: connected pixels on a support plane above the lowest (a plate
/// top). Each is named by the plate whose anchor (a point known to be on it) lies within its
/// extent, measured in that plate's frame, the assembly plate's first; a plate whose anchor no
/// seen part holds (out of view) by the nearest part left within [`PLATE_REACH_M`]; one name
/// per plate.
fn plate_extents(
    cloud: &Cloud,
    heights: &Heights,
    base_from_camera: &Isometry3<f64>,
    plates: &[(String, Isometry3<f64>)],
    anchors: &[(String, Vector3<f64>)],
    inlier_m: f64,
) -> Vec<PlateExtent> {
    let lowest = heights.levels.first().copied().unwrap_or(0.0);
    let on_plate = |i: usize| {
        let k = usize::from(heights.support[i]);
        heights.levels.get(k).is_some_and(|l| l - lowest > 0.003)
            && heights.h[i].is_finite()
            && f64::from(heights.h[i]).abs() <= inlier_m
    };
    // On every other pixel of every other row: a plate is hundreds of pixels across.
    let (w, h) = (cloud.width as usize, cloud.height as usize);
    let (gw, gh) = (w.div_ceil(2), h.div_ceil(2));
    let full = |g: usize| (g / gw) * 2 * w + (g % gw) * 2;
    let min_pixels = (gw * gh) / 400;
    let comps: Vec<Vec<Vector3<f64>>> =
        super::segment::components(gw, gh, |g| on_plate(full(g)), |_, _| true)
            .into_iter()
            .filter(|c| c.len() >= min_pixels)
            .map(|comp| {
                comp.iter()
                    .step_by(2)
                    .filter_map(|&g| cloud.point(full(g as usize)))
                    .map(|p| (base_from_camera * Point3::from(p)).coords)
                    .collect()
            })
            .collect();
    // Each plate's seen extent in its own frame, and how far its anchor lies outside it.
    let fits: Vec<Vec<([f64; 4], f64)>> = plates
        .iter()
        .map(|(name, base_from_plate)| {
            let anchor = anchors.iter().find(|(n, _)| n == name).map(|(_, a)| *a);
            let plate_from_base = base_from_plate.inverse();
            comps
                .iter()
                .map(|pts| {
                    let local: Vec<Vector3<f64>> = pts
                        .iter()
                        .map(|p| (plate_from_base * Point3::from(*p)).coords)
                        .collect();
                    let e = extent_of(&local);
                    let gap = anchor.map_or(f64::INFINITY, |a| {
                        let a = plate_from_base * Point3::from(a);
                        let dx = (e[0] - a.x).max(a.x - e[2]).max(0.0);
                        let dy = (e[1] - a.y).max(a.y - e[3]).max(0.0);
                        dx.hypot(dy)
                    });
                    (e, gap)
                })
                .collect()
        })
        .collect();
    // First the plates whose anchor lies on a seen part; then a plate whose anchor is out of
    // view (a camera that sees only part of it) takes the nearest part left, within a plate.
    let mut taken = vec![false; comps.len()];
    let mut chosen: Vec<Option<usize>> = vec![None; plates.len()];
    for reach in [PLATE_ORIGIN_MARGIN_M, PLATE_REACH_M] {
        for (i, fit) in fits.iter().enumerate() {
            if chosen[i].is_some() {
                continue;
            }
            let best = (0..comps.len())
                .filter(|&k| !taken[k] && fit[k].1 <= reach)
                .min_by(|&a, &b| fit[a].1.total_cmp(&fit[b].1));
            if let Some(k) = best {
                taken[k] = true;
                chosen[i] = Some(k);
            }
        }
    }
    plates
        .iter()
        .zip(&fits)
        .zip(chosen)
        .filter_map(|(((name, base_from_plate), fit), k)| {
            Some(PlateExtent {
                name: name.clone(),
                plate_from_base: base_from_plate.inverse(),
                extent: fit[k?].0,
            })
        })
        .collect()
}

fn extent_of(points: &[Vector3<f64>]) -> [f64; 4] {
    let mut e = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in points {
        e[0] = e[0].min(p.x);
        e[1] = e[1].min(p.y);
        e[2] = e[2].max(p.x);
        e[3] = e[3].max(p.y);
    }
    e
}

/// The seen plate a brick stands on (its centre within the plate's extent), or `table`.
fn region_of(plates: &[PlateExtent], base_pose: &Isometry3<f64>) -> String {
    let p = base_pose.translation.vector;
    plates
        .iter()
        .find(|pl| {
            let q = pl.plate_from_base * Point3::from(p);
            q.x >= pl.extent[0] - ON_PLATE_MARGIN_M
                && q.y >= pl.extent[1] - ON_PLATE_MARGIN_M
                && q.x <= pl.extent[2] + ON_PLATE_MARGIN_M
                && q.y <= pl.extent[3] + ON_PLATE_MARGIN_M
        })
        .map_or_else(|| "table".to_string(), |pl| pl.name.clone())
}

/// The share of `region`'s outline pixels with a neighbour outside the region that is nearer
/// the camera by more than 15 mm, or lies off the image, or two to four pixels out stands more
/// than [`COVER_STEP_M`] above the region's stud tops (a brick on top of it covers part of it). A neighbour without depth does not
/// count: depth cameras lose pixels along every edge (the D435's invalid band, synth's
/// grazing-angle dropout).
fn occluded_outline_fraction(outline: &[(u32, bool)]) -> f64 {
    if outline.is_empty() {
        0.0
    } else {
        outline.iter().filter(|(_, hidden)| *hidden).count() as f64 / outline.len() as f64
    }
}

/// `region`'s outline pixels, each with whether it is hidden (see
/// [`occluded_outline_fraction`]).
fn outline_flags(
    region: &Region,
    owned: Owned<'_>,
    cloud: &Cloud,
    heights: &Heights,
    cover_above: f32,
    reach_px: i64,
) -> Vec<(u32, bool)> {
    let (w, h) = (cloud.width as i64, cloud.height as i64);
    let inside = |j: u32| owned.owner[j as usize] == owned.id;
    let mut outline = Vec::new();
    for &i in &region.pixels {
        let (u, v) = (i64::from(i) % w, i64::from(i) / w);
        let z = cloud.points[i as usize][2];
        let mut edge = false;
        let mut hidden = false;
        for (du, dv) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
            let (nu, nv) = (u + du, v + dv);
            if nu < 0 || nv < 0 || nu >= w || nv >= h {
                edge = true;
                hidden = true;
                continue;
            }
            let j = (nv * w + nu) as u32;
            if inside(j) {
                continue;
            }
            edge = true;
            let zn = cloud.points[j as usize][2];
            if zn.is_finite() && zn < z - NEARER_M {
                hidden = true;
            }
            if !zn.is_finite() && nearer_beyond_shadow(cloud, (u, v), (du, dv), z, reach_px) {
                hidden = true;
            }
            // A brick standing on this one: a few pixels out, the surface is above its studs.
            for step in 2..=reach_px {
                let (fu, fv) = (u + step * du, v + step * dv);
                if fu < 0 || fv < 0 || fu >= w || fv >= h {
                    break;
                }
                let k = (fv * w + fu) as u32;
                let hk = heights.h[k as usize];
                if !inside(k) && hk.is_finite() && hk > cover_above {
                    hidden = true;
                }
            }
        }
        if edge {
            outline.push((i, hidden));
        }
    }
    outline
}

/// Whether the first depth reading past a band without depth, walking from `(u, v)` along
/// `(du, dv)`, is nearer than `z` by more than [`NEARER_M`]: a stereo camera loses depth in the
/// band beside a nearer edge that one of its two views cannot see (the band's width is the
/// baseline times the inverse-depth step: 19 px for a hand 14 cm above a brick at 640x480 and
/// 0.55 m), so the edge of a region against such a band may be the edge of what hides it.
/// Looks up to [`SHADOW_REACH`] times `reach_px` far.
fn nearer_beyond_shadow(
    cloud: &Cloud,
    (u, v): (i64, i64),
    (du, dv): (i64, i64),
    z: f32,
    reach_px: i64,
) -> bool {
    let (w, h) = (i64::from(cloud.width), i64::from(cloud.height));
    for step in 1..=SHADOW_REACH * reach_px {
        let (fu, fv) = (u + step * du, v + step * dv);
        if fu < 0 || fv < 0 || fu >= w || fv >= h {
            return false;
        }
        let zk = cloud.points[(fv * w + fu) as usize][2];
        if zk.is_finite() {
            return zk < z - NEARER_M;
        }
    }
    false
}

/// How much nearer (m) a neighbour must be to hide a region's edge.
const NEARER_M: f32 = 0.015;
/// How far past a band without depth [`nearer_beyond_shadow`] looks, in multiples of the
/// cover search's reach (10 px at 640x480 and 0.55 m: 30 px, the band of a step of 0.2 m).
const SHADOW_REACH: i64 = 3;

/// Share of a side's outline that must be hidden for the brick to go on under what hides it.
pub const SIDE_HIDDEN: f64 = 0.3;

/// Hidden share of the outline along each side of `obb` (in the top plane's basis `e1`, `e2`):
/// the two ends of the long axis, then of the short axis. An outline pixel belongs to the side
/// it is nearest, relative to the box's half sizes; pixels without depth are left out.
fn hidden_by_side(
    outline: &[(u32, bool)],
    cloud: &Cloud,
    obb: &OrientedBox,
    e1: &Vector3<f64>,
    e2: &Vector3<f64>,
) -> [f64; 4] {
    let (ax, ay) = (obb.axis[0], obb.axis[1]);
    let half = [obb.size[0].max(1e-6) / 2.0, obb.size[1].max(1e-6) / 2.0];
    let mut counts = [(0usize, 0usize); 4];
    for &(i, hidden) in outline {
        let Some(p) = cloud.point(i as usize) else {
            continue;
        };
        let (x, y) = (p.dot(e1) - obb.centre[0], p.dot(e2) - obb.centre[1]);
        let (a, b) = ((x * ax + y * ay) / half[0], (-x * ay + y * ax) / half[1]);
        let side = if a.abs() >= b.abs() {
            usize::from(a < 0.0)
        } else {
            2 + usize::from(b < 0.0)
        };
        counts[side].0 += 1;
        counts[side].1 += usize::from(hidden);
    }
    counts.map(|(n, h)| if n == 0 { 0.0 } else { h as f64 / n as f64 })
}

/// Whether a larger catalog type than `fit` could be what is seen: one at least the measured
/// size along both axes, longer only along an axis with a side hidden by [`SIDE_HIDDEN`] or
/// more (a fully seen end bounds the brick there).
fn larger_type_could_fit(
    measured: [f64; 2],
    fit: &BrickType,
    types: &[BrickType],
    pitch_m: f64,
    tolerance_m: f64,
    sides: [f64; 4],
) -> bool {
    let area = |t: &BrickType| t.studs[0] * t.studs[1];
    let open = [
        sides[0] >= SIDE_HIDDEN || sides[1] >= SIDE_HIDDEN,
        sides[2] >= SIDE_HIDDEN || sides[3] >= SIDE_HIDDEN,
    ];
    types.iter().filter(|t| area(t) > area(fit)).any(|t| {
        let f = super::shape::footprint_m(t, pitch_m);
        [[f[0], f[1]], [f[1], f[0]]].iter().any(|d| {
            (0..2).all(|k| {
                d[k] >= measured[k] - tolerance_m && (d[k] <= measured[k] + tolerance_m || open[k])
            })
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn types() -> Vec<BrickType> {
        canonical_types(Catalog::embedded())
            .into_iter()
            .cloned()
            .collect()
    }

    fn two_by_two(types: &[BrickType]) -> &BrickType {
        types.iter().find(|t| t.studs == [2, 2]).unwrap()
    }

    #[test]
    fn a_two_by_two_seen_whole_on_three_sides_could_be_longer_only_through_the_fourth() {
        let types = types();
        let fit = two_by_two(&types);
        let seen = [0.032, 0.032];
        // Every side seen: it is a 2x2.
        assert!(!larger_type_could_fit(
            seen, fit, &types, 0.016, 0.006, [0.0; 4]
        ));
        // One end hidden by the gripper: a 4x2 could go on under it.
        assert!(larger_type_could_fit(
            seen,
            fit,
            &types,
            0.016,
            0.006,
            [0.0, 0.5, 0.0, 0.0]
        ));
        // A little of one end hidden (under SIDE_HIDDEN): still bounded there.
        assert!(!larger_type_could_fit(
            seen,
            fit,
            &types,
            0.016,
            0.006,
            [0.2, 0.0, 0.1, 0.0]
        ));
    }

    /// A flat surface at `depth_m` filling a 640x480 view.
    fn flat_cloud(camera: &PinholeCamera, depth_m: f32) -> Cloud {
        let (fx, fy) = (camera.fx as f32, camera.fy as f32);
        let (cx, cy) = (camera.cx as f32, camera.cy as f32);
        let points = (0..camera.height)
            .flat_map(|v| (0..camera.width).map(move |u| (u, v)))
            .map(|(u, v)| {
                let (x, y) = ((u as f32 + 0.5 - cx) / fx, (v as f32 + 0.5 - cy) / fy);
                [x * depth_m, y * depth_m, depth_m]
            })
            .collect();
        Cloud {
            width: camera.width,
            height: camera.height,
            points,
        }
    }

    #[test]
    fn depth_behind_a_fitted_brick_is_seen_through_and_depth_at_its_top_is_seen() {
        let camera = PinholeCamera::new(640, 480, [600.0, 600.0], [320.0, 240.0]).unwrap();
        let model = BrickModel::new(Catalog::embedded().get("brick_4x2").unwrap(), 0.016);
        // Looking straight down on it, its top 0.6 m away.
        let centre = 0.6 + model.size_m[2] / 2.0;
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, centre),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        let there = depth_agreement(&model, &pose, &camera, &flat_cloud(&camera, 0.6));
        assert!(there.visible > 0.95, "{there:?}");
        assert!(there.seen_through < 0.01, "{there:?}");
        // The table a brick height further: nothing stands where the model says.
        let free = depth_agreement(&model, &pose, &camera, &flat_cloud(&camera, 0.62));
        assert!(free.seen_through > 0.95, "{free:?}");
        assert!(free.visible < 0.01, "{free:?}");
        // Something in front of it hides it; that is no evidence against it.
        let hidden = depth_agreement(&model, &pose, &camera, &flat_cloud(&camera, 0.5));
        assert!(
            hidden.visible < 0.01 && hidden.seen_through < 0.01,
            "{hidden:?}"
        );
    }

    #[test]
    fn an_edge_against_a_band_without_depth_is_hidden_only_by_something_nearer_past_it() {
        let camera = PinholeCamera::new(64, 4, [600.0, 600.0], [32.0, 2.0]).unwrap();
        let row = |beyond: f32, band: usize| {
            let mut cloud = flat_cloud(&camera, 0.54);
            for u in 11..11 + band {
                cloud.points[u][2] = f32::NAN;
            }
            for u in 11 + band..64 {
                cloud.points[u][2] = beyond;
            }
            nearer_beyond_shadow(&cloud, (10, 0), (1, 0), 0.54, 10)
        };
        // A hand 14 cm nearer, past the 19 px its stereo shadow spans.
        assert!(row(0.40, 19));
        // The same surface past a hole: nothing hides the edge.
        assert!(!row(0.54, 19));
        // Past the reach, nothing is claimed.
        assert!(!row(0.40, 31));
    }

    #[test]
    fn the_largest_type_can_never_be_larger() {
        let types = types();
        let largest = types
            .iter()
            .max_by_key(|t| t.studs[0] * t.studs[1])
            .unwrap();
        let f = super::super::shape::footprint_m(largest, 0.016);
        assert!(!larger_type_could_fit(
            f, largest, &types, 0.016, 0.006, [1.0; 4]
        ));
    }
}
