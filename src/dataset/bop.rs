//! The BOP writer (`--format bop`): the BOP-scenewise layout of
//! `../shared/external/bop-toolkit/docs/bop_datasets_format.md`, readable by the BOP toolkit's
//! `bop_toolkit_lib.inout`.
//!
//! ```text
//! OUT/
//! ├─ camera.json                    the first frame's intrinsics, depth_scale
//! ├─ models/
//! │  ├─ models_info.json            diameter, extents, symmetries_discrete (mm)
//! │  └─ obj_OBJID.ply               each catalog shape with its studs (mm, binary PLY)
//! └─ SPLIT/SCENEID/                 a recording: SCENEID = its input index + 1
//!    ├─ rgb/IMID.png, depth/IMID.png               IMID = the frame's index in the recording
//!    ├─ mask/IMID_GTID.png, mask_visib/IMID_GTID.png   GTID = the instance's index in the frame
//!    ├─ scene_camera.json, scene_gt.json, scene_gt_info.json
//!    └─ scene_gt_quality.json       ours, not BOP's: where each label comes from and its fit
//! ```
//!
//! - SPLIT is `train` for the simulator's truth and `train_perception` for perception's
//!   estimates (BOP's `train[_TYPE]` form), so that estimated labels never mix unseen with
//!   exact ones.
//! - IMID keeps the recording's numbering under `--every`/`--start`; scene ids are global
//!   input indices, so shards of one dataset write disjoint scenes into one OUT.
//! - Units: millimetres for models and translations; depth PNGs hold the recording's
//!   millimetres (`depth_scale` 1.0). The world of `cam_R_w2c`/`cam_t_w2c` is the robot base.
//! - Models are the synthesiser's own tessellation (box, 12-sided studs, flat normals), in the
//!   brick's body frame: origin at the centre of the body box without studs, so BOP's "origin
//!   at the bounding-box centre" is off by half a stud height along z (`min_z` says where).
//!   The z-symmetries are about that axis either way. No vertex colours: one shape comes in
//!   every colour.
//! - A scene is written into `OUT/.staging/bop-SPLIT-SCENEID/` and renamed into place at the
//!   recording's end, its JSON files last: a reader never sees a scene without its
//!   annotations, a failed recording leaves nothing, and a rerun replaces a scene whole. Files
//!   every shard writes (models, `camera.json`) go through a temporary name of this process.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use image::codecs::png::FilterType;
use image::{ImageBuffer, PixelWithColorType};
use nalgebra::{Isometry3, Matrix3, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use super::frame::{DatasetObject, objects};
use super::render::model_triangles;
use super::{
    DatasetError, DatasetWriter, Instance, LabelSource, LabeledFrame, RecordingInfo, WriteSummary,
    WriterOptions,
};
use crate::ingest::Recording;
use crate::model::camera::PinholeCamera;
use crate::model::catalog::Catalog;
use crate::synth::render::mesh::Triangle;

/// The split of truth labels.
pub const TRUTH_SPLIT: &str = "train";
/// The split of perception's estimated labels.
pub const PERCEPTION_SPLIT: &str = "train_perception";
/// Depth PNG value × this = millimetres.
pub const DEPTH_SCALE: f64 = 1.0;
/// PNG settings, measured by `benches/dataset_write.rs` (`dataset_write/png`, 640x480, one
/// core, load 2): fdeflate's fast mode; colour `Up` (0.25 ms, 57 KB; adaptive 0.70 ms, 36 KB),
/// depth `Up` (1.5 ms, 217 KB; adaptive 1.7 ms, 208 KB; none 0.7 ms, 583 KB), masks unfiltered
/// (mostly zero rows: 61 µs, 2.6 KB, the smallest; the filters 45–125 µs, 2.8–2.9 KB).
const COLOR_FILTER: FilterType = FilterType::Up;
const DEPTH_FILTER: FilterType = FilterType::Up;
const MASK_FILTER: FilterType = FilterType::NoFilter;

/// The split a recording's labels go to.
pub fn split_of(labels: LabelSource) -> &'static str {
    match labels {
        LabelSource::Truth => TRUTH_SPLIT,
        LabelSource::Perception => PERCEPTION_SPLIT,
    }
}

/// Writes a BOP dataset under one folder.
pub struct BopWriter {
    out: PathBuf,
    camera_written: bool,
    scene: Option<Scene>,
    summary: WriteSummary,
}

impl BopWriter {
    /// Starts a BOP dataset in `out`, writing the catalog's models at once.
    pub fn create(
        out: &Path,
        catalog: &Catalog,
        _options: &WriterOptions,
    ) -> Result<Self, DatasetError> {
        let models = out.join("models");
        std::fs::create_dir_all(&models)
            .map_err(|e| DatasetError::io(&models, "cannot create the folder", e))?;
        let mut infos = BTreeMap::new();
        for object in objects(catalog) {
            let model = brick_model(&object);
            let path = models.join(format!("obj_{:06}.ply", object.obj_id));
            write_shared(&path, &ply_bytes(&model, &object.type_name))?;
            infos.insert(object.obj_id, model_info(&model, object.z_symmetry));
        }
        let info_path = models.join("models_info.json");
        let text = bop_json(&infos).map_err(|e| json_error(&info_path, e))?;
        write_shared(&info_path, text.as_bytes())?;
        Ok(BopWriter {
            out: out.to_path_buf(),
            camera_written: false,
            scene: None,
            summary: WriteSummary {
                files: infos.len() as u64 + 1,
                output: out.to_path_buf(),
                ..WriteSummary::default()
            },
        })
    }

    /// `camera.json` from the first frame written.
    fn write_camera(&mut self, camera: &PinholeCamera) -> Result<(), DatasetError> {
        let path = self.out.join("camera.json");
        let text = serde_json::to_string_pretty(&CameraJson::of(camera))
            .map_err(|e| json_error(&path, e))?;
        write_shared(&path, text.as_bytes())?;
        self.camera_written = true;
        self.summary.files += 1;
        Ok(())
    }
}

impl DatasetWriter for BopWriter {
    fn begin(&mut self, info: &RecordingInfo, _rec: &Recording) -> Result<(), DatasetError> {
        self.scene = Some(Scene::start(&self.out, info)?);
        Ok(())
    }

    fn frames(
        &mut self,
        info: &RecordingInfo,
        frames: Vec<LabeledFrame>,
    ) -> Result<(), DatasetError> {
        if self.scene.is_none() {
            return Err(not_begun(info));
        }
        if !self.camera_written
            && let Some(first) = frames.first()
        {
            self.write_camera(&first.camera)?;
        }
        let scene = self.scene.as_mut().ok_or_else(|| not_begun(info))?;
        let records = frames
            .par_iter()
            .map(|f| write_frame(&scene.staging, f))
            .collect::<Result<Vec<_>, _>>()
            .inspect_err(|_| scene.failed = true)?;
        for r in records {
            scene.written.frames += 1;
            scene.written.instances += r.gt.len() as u64;
            scene.written.files += r.files;
            scene.camera.insert(r.im_id, r.camera);
            scene.gt.insert(r.im_id, r.gt);
            scene.gt_info.insert(r.im_id, r.gt_info);
            scene.quality.insert(r.im_id, r.quality);
        }
        Ok(())
    }

    /// Moves the scene into place; a scene whose frames failed to write is dropped instead
    /// (its staging removed; the error was the frames'). A recording whose source failed
    /// keeps the frames it gave, a valid scene of fewer images.
    fn end(&mut self, info: &RecordingInfo) -> Result<(), DatasetError> {
        let scene = self.scene.take().ok_or_else(|| not_begun(info))?;
        if scene.failed {
            return Ok(());
        }
        let written = scene.commit()?;
        self.summary.recordings += 1;
        self.summary.frames += written.frames;
        self.summary.instances += written.instances;
        self.summary.files += written.files;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<WriteSummary, DatasetError> {
        // Best effort: other writers' or shards' staging may still be there.
        let _ = std::fs::remove_dir(self.out.join(".staging"));
        Ok(self.summary)
    }
}

fn not_begun(info: &RecordingInfo) -> DatasetError {
    DatasetError::Options(format!(
        "{}: BOP writer: frames of a recording that was not begun",
        info.path.display()
    ))
}

fn json_error(path: &Path, source: serde_json::Error) -> DatasetError {
    DatasetError::Json {
        path: path.to_path_buf(),
        source,
    }
}

// ---------------------------------------------------------------------------------------------
// Scenes

/// The scene of the recording being written: its staging folder and its annotations so far.
struct Scene {
    staging: PathBuf,
    dir: PathBuf,
    camera: BTreeMap<u64, SceneCamera>,
    gt: BTreeMap<u64, Vec<GtPose>>,
    gt_info: BTreeMap<u64, Vec<GtInfo>>,
    quality: BTreeMap<u64, Vec<GtQuality>>,
    /// Frames, instances and files in the staging folder.
    written: WriteSummary,
    /// A batch of frames failed to write.
    failed: bool,
    committed: bool,
}

/// The image folders of a scene.
const SCENE_FOLDERS: [&str; 4] = ["rgb", "depth", "mask", "mask_visib"];

impl Scene {
    /// A fresh staging folder for `info`'s scene (what a failed earlier run left is removed).
    fn start(out: &Path, info: &RecordingInfo) -> Result<Scene, DatasetError> {
        let split = split_of(info.labels);
        let scene_id = info.index as u64 + 1;
        let staging = out
            .join(".staging")
            .join(format!("bop-{split}-{scene_id:06}"));
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .map_err(|e| DatasetError::io(&staging, "cannot remove the stale staging", e))?;
        }
        for folder in SCENE_FOLDERS {
            let path = staging.join(folder);
            std::fs::create_dir_all(&path)
                .map_err(|e| DatasetError::io(&path, "cannot create the folder", e))?;
        }
        Ok(Scene {
            staging,
            dir: out.join(split).join(format!("{scene_id:06}")),
            camera: BTreeMap::new(),
            gt: BTreeMap::new(),
            gt_info: BTreeMap::new(),
            quality: BTreeMap::new(),
            written: WriteSummary::default(),
            failed: false,
            committed: false,
        })
    }

    /// Writes the scene's JSON files and moves the scene into place (replacing an older one);
    /// returns what the scene holds.
    fn commit(mut self) -> Result<WriteSummary, DatasetError> {
        self.write_json("scene_camera.json", &self.camera)?;
        self.write_json("scene_gt.json", &self.gt)?;
        self.write_json("scene_gt_info.json", &self.gt_info)?;
        self.write_json("scene_gt_quality.json", &self.quality)?;
        let parent = self.dir.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent)
            .map_err(|e| DatasetError::io(parent, "cannot create the folder", e))?;
        let old = self
            .staging
            .with_extension(format!("old-{}", std::process::id()));
        let replacing = self.dir.exists();
        if replacing {
            std::fs::rename(&self.dir, &old)
                .map_err(|e| DatasetError::io(&self.dir, "cannot move the older scene aside", e))?;
        }
        std::fs::rename(&self.staging, &self.dir)
            .map_err(|e| DatasetError::io(&self.dir, "cannot move the scene into place", e))?;
        self.committed = true;
        if replacing {
            std::fs::remove_dir_all(&old)
                .map_err(|e| DatasetError::io(&old, "cannot remove the older scene", e))?;
        }
        self.written.files += 4;
        Ok(std::mem::take(&mut self.written))
    }

    fn write_json<T: Serialize>(
        &self,
        name: &str,
        map: &BTreeMap<u64, T>,
    ) -> Result<(), DatasetError> {
        let path = self.staging.join(name);
        let text = bop_json(map).map_err(|e| json_error(&path, e))?;
        std::fs::write(&path, text).map_err(|e| DatasetError::io(&path, "cannot write", e))
    }
}

impl Drop for Scene {
    /// A scene that was not committed leaves nothing behind (best effort).
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// A JSON object keyed by id, one entry a line, as the BOP toolkit's `save_json` writes it.
fn bop_json<K: std::fmt::Display, T: Serialize>(
    map: &BTreeMap<K, T>,
) -> Result<String, serde_json::Error> {
    let mut out = String::from("{\n");
    for (i, (k, v)) in map.iter().enumerate() {
        let sep = if i + 1 == map.len() { "" } else { "," };
        out.push_str(&format!("  \"{k}\": {}{sep}\n", serde_json::to_string(v)?));
    }
    out.push('}');
    Ok(out)
}

/// `camera.json`.
#[derive(Debug, Serialize)]
struct CameraJson {
    cx: f64,
    cy: f64,
    depth_scale: f64,
    fx: f64,
    fy: f64,
    height: u32,
    width: u32,
}

impl CameraJson {
    fn of(c: &PinholeCamera) -> CameraJson {
        CameraJson {
            cx: c.cx,
            cy: c.cy,
            depth_scale: DEPTH_SCALE,
            fx: c.fx,
            fy: c.fy,
            height: c.height,
            width: c.width,
        }
    }
}

/// One image's entry of `scene_camera.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct SceneCamera {
    #[serde(rename = "cam_K")]
    cam_k: [f64; 9],
    depth_scale: f64,
    #[serde(rename = "cam_R_w2c")]
    cam_r_w2c: [f64; 9],
    cam_t_w2c: [f64; 3],
}

/// One instance's entry of `scene_gt.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct GtPose {
    #[serde(rename = "cam_R_m2c")]
    cam_r_m2c: [f64; 9],
    cam_t_m2c: [f64; 3],
    obj_id: u32,
}

/// One instance's entry of `scene_gt_info.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct GtInfo {
    bbox_obj: [i32; 4],
    bbox_visib: [i64; 4],
    px_count_all: u64,
    px_count_valid: u64,
    px_count_visib: u64,
    visib_fract: f64,
}

/// One instance's entry of `scene_gt_quality.json` (ours).
#[derive(Debug, Clone, PartialEq, Serialize)]
struct GtQuality {
    label_source: &'static str,
    track_id: Option<u64>,
    observations: u32,
    inlier_fraction: f64,
    translation_spread_m: f64,
    rotation_spread_deg: f64,
    depth_agreement: f64,
    color: String,
    name: String,
    instance_id: u64,
    held: bool,
}

/// What one frame adds to its scene's annotations.
struct FrameRecords {
    im_id: u64,
    camera: SceneCamera,
    gt: Vec<GtPose>,
    gt_info: Vec<GtInfo>,
    quality: Vec<GtQuality>,
    files: u64,
}

/// Row-major rotation and translation in millimetres.
fn pose_mm(pose: &Isometry3<f64>) -> ([f64; 9], [f64; 3]) {
    let r: Matrix3<f64> = pose.rotation.to_rotation_matrix().into_inner();
    let rows = std::array::from_fn(|i| r[(i / 3, i % 3)]);
    let t = pose.translation.vector * 1000.0;
    (rows, [t.x, t.y, t.z])
}

fn scene_camera(frame: &LabeledFrame) -> SceneCamera {
    let c = &frame.camera;
    let (cam_r_w2c, cam_t_w2c) = pose_mm(&frame.base_from_camera.inverse());
    SceneCamera {
        cam_k: [c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0],
        depth_scale: DEPTH_SCALE,
        cam_r_w2c,
        cam_t_w2c,
    }
}

fn gt_pose(instance: &Instance) -> GtPose {
    let (cam_r_m2c, cam_t_m2c) = pose_mm(&instance.camera_from_model);
    GtPose {
        cam_r_m2c,
        cam_t_m2c,
        obj_id: instance.object.obj_id,
    }
}

fn gt_info(instance: &Instance) -> GtInfo {
    let bbox_visib = instance
        .mask_visib
        .bbox()
        .map_or([-1; 4], |b| b.map(i64::from));
    GtInfo {
        bbox_obj: instance.bbox_obj,
        bbox_visib,
        px_count_all: instance.px_count_all(),
        px_count_valid: instance.px_count_valid,
        px_count_visib: instance.px_count_visib(),
        visib_fract: instance.visib_fract(),
    }
}

fn gt_quality(instance: &Instance) -> GtQuality {
    let q = &instance.quality;
    GtQuality {
        label_source: q.source.as_str(),
        track_id: q.track_id,
        observations: q.observations,
        inlier_fraction: q.inlier_fraction,
        translation_spread_m: q.translation_spread_m,
        rotation_spread_deg: q.rotation_spread_deg,
        depth_agreement: q.depth_agreement,
        color: instance.color.clone(),
        name: instance.name.clone(),
        instance_id: instance.instance_id,
        held: instance.held,
    }
}

/// Writes a frame's images and masks into the scene folder `dir` (its masks in parallel) and
/// returns its annotations.
fn write_frame(dir: &Path, frame: &LabeledFrame) -> Result<FrameRecords, DatasetError> {
    let im_id = frame.frame_index;
    let (images, masks) = rayon::join(
        || -> Result<(), DatasetError> {
            write_png(
                &dir.join(format!("rgb/{im_id:06}.png")),
                &frame.color,
                COLOR_FILTER,
            )?;
            write_png(
                &dir.join(format!("depth/{im_id:06}.png")),
                &frame.depth_mm,
                DEPTH_FILTER,
            )
        },
        || {
            frame
                .instances
                .par_iter()
                .enumerate()
                .try_for_each(|(gt_id, inst)| {
                    let name = format!("{im_id:06}_{gt_id:06}.png");
                    write_png(
                        &dir.join("mask").join(&name),
                        &inst.mask.to_image(),
                        MASK_FILTER,
                    )?;
                    write_png(
                        &dir.join("mask_visib").join(&name),
                        &inst.mask_visib.to_image(),
                        MASK_FILTER,
                    )
                })
        },
    );
    images?;
    masks?;
    Ok(FrameRecords {
        im_id,
        camera: scene_camera(frame),
        gt: frame.instances.iter().map(gt_pose).collect(),
        gt_info: frame.instances.iter().map(gt_info).collect(),
        quality: frame.instances.iter().map(gt_quality).collect(),
        files: 2 + 2 * frame.instances.len() as u64,
    })
}

/// Encodes `image` as PNG and writes it to `path`.
fn write_png<P>(
    path: &Path,
    image: &ImageBuffer<P, Vec<P::Subpixel>>,
    filter: FilterType,
) -> Result<(), DatasetError>
where
    P: PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let bytes = super::png::encode(image, filter).map_err(|source| DatasetError::Encode {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::write(path, bytes).map_err(|e| DatasetError::io(path, "cannot write", e))
}

/// Writes a file that every shard writes the same (models, `camera.json`) through a temporary
/// name of this process, so that concurrent shards never write into each other's file.
fn write_shared(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", std::process::id()));
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| DatasetError::io(&tmp, "cannot write", e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        DatasetError::io(path, "cannot rename the finished file to", e)
    })
}

// ---------------------------------------------------------------------------------------------
// Models

/// One vertex of a model: position and unit normal, millimetres in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelVertex {
    pub position_mm: [f32; 3],
    pub normal: [f32; 3],
}

/// A triangle mesh, vertices shared where position and normal coincide, faces counter-clockwise
/// seen from outside.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Model {
    pub vertices: Vec<ModelVertex>,
    pub faces: Vec<[u32; 3]>,
}

/// The brick of `object` as synth renders it (body box and studs), in its body frame: the
/// triangles the masks are drawn from ([`super::render::model_triangles`]).
pub fn brick_model(object: &DatasetObject) -> Model {
    model_of(&model_triangles(object, &Isometry3::identity()))
}

/// Metres to millimetres, on a 0.1 µm grid (what f32 metres carry anyway): 16 mm, not
/// 16.0000004.
fn to_mm(m: f32) -> f32 {
    ((f64::from(m) * 1e7).round() / 1e4) as f32
}

/// A model coordinate (mm) back on its 0.1 µm grid in f64: -9.6, not -9.600000381469727.
fn grid_mm(mm: f32) -> f64 {
    (f64::from(mm) * 1e4).round() / 1e4
}

/// Indexed mesh of `triangles` (metres) in millimetres.
fn model_of(triangles: &[Triangle]) -> Model {
    let mut model = Model::default();
    let mut index: HashMap<[u32; 6], u32> = HashMap::new();
    for t in triangles {
        let normals = t.vertex_normals.unwrap_or([t.normal; 3]);
        let mut corners = [0usize, 1, 2];
        let turn = (t.p[1] - t.p[0]).cross(&(t.p[2] - t.p[0]));
        if turn.dot(&t.normal) < 0.0 {
            corners.swap(1, 2);
        }
        let face = corners.map(|c| {
            let v = ModelVertex {
                position_mm: [t.p[c].x, t.p[c].y, t.p[c].z].map(to_mm),
                normal: [normals[c].x, normals[c].y, normals[c].z],
            };
            let key = [v.position_mm, v.normal].concat();
            let key: [u32; 6] = std::array::from_fn(|i| key[i].to_bits());
            *index.entry(key).or_insert_with(|| {
                model.vertices.push(v);
                model.vertices.len() as u32 - 1
            })
        });
        model.faces.push(face);
    }
    model
}

/// The model as a binary little-endian PLY (vertex x, y, z, nx, ny, nz as float; faces as
/// uchar-counted int lists), what `bop_toolkit_lib.inout.load_ply` reads.
pub fn ply_bytes(model: &Model, name: &str) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\n\
         comment duplo-batch: {name}, millimetres, brick body frame (z up through the studs)\n\
         element vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        model.vertices.len(),
        model.faces.len()
    );
    let mut out = header.into_bytes();
    out.reserve(model.vertices.len() * 24 + model.faces.len() * 13);
    for v in &model.vertices {
        for c in v.position_mm.iter().chain(&v.normal) {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in &model.faces {
        out.push(3);
        for &i in f {
            out.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    out
}

/// One model's entry of `models_info.json` (mm).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelInfo {
    pub diameter: f64,
    pub min_x: f64,
    pub min_y: f64,
    pub min_z: f64,
    pub size_x: f64,
    pub size_y: f64,
    pub size_z: f64,
    pub symmetries_discrete: Vec<[f64; 16]>,
}

/// Extents, diameter and the discrete symmetries of a model with `z_symmetry`-fold symmetry
/// about its z axis.
pub fn model_info(model: &Model, z_symmetry: u32) -> ModelInfo {
    let points: Vec<Vector3<f64>> = model
        .vertices
        .iter()
        .map(|v| Vector3::from(v.position_mm.map(grid_mm)))
        .collect();
    let (lo, hi) = points.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let (lo, hi) = if points.is_empty() {
        (Vector3::zeros(), Vector3::zeros())
    } else {
        (lo, hi)
    };
    ModelInfo {
        diameter: diameter(&points),
        min_x: lo.x,
        min_y: lo.y,
        min_z: lo.z,
        size_x: hi.x - lo.x,
        size_y: hi.y - lo.y,
        size_z: hi.z - lo.z,
        symmetries_discrete: z_symmetries(z_symmetry),
    }
}

/// The largest distance between two of `points` (0 for fewer than two). Exact: pairs are
/// visited farthest from the centroid first and cut off once their radii cannot beat the best.
fn diameter(points: &[Vector3<f64>]) -> f64 {
    if points.len() < 2 {
        return 0.0;
    }
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let mut by_radius: Vec<(f64, &Vector3<f64>)> =
        points.iter().map(|p| ((p - centroid).norm(), p)).collect();
    by_radius.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best = 0.0f64;
    for (i, (ri, pi)) in by_radius.iter().enumerate() {
        if 2.0 * ri <= best {
            break;
        }
        for (rj, pj) in &by_radius[i + 1..] {
            if ri + rj <= best {
                break;
            }
            best = best.max((*pi - *pj).norm());
        }
    }
    best
}

/// BOP's `symmetries_discrete` for an `order`-fold symmetry about z through the origin: the
/// rotations by k · 360° / order, k = 1 … order − 1, as row-major 4x4 matrices (the toolkit adds
/// the identity itself). Orders other than 2 and 4 give none.
pub fn z_symmetries(order: u32) -> Vec<[f64; 16]> {
    // cos and sin of 0, 90, 180, 270 degrees, exactly.
    const QUARTERS: [(f64, f64); 4] = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)];
    let step = match order {
        2 => 2,
        4 => 1,
        _ => return Vec::new(),
    };
    (1..order as usize)
        .map(|k| {
            let (c, s) = QUARTERS[k * step];
            [
                c, -s, 0.0, 0.0, //
                s, c, 0.0, 0.0, //
                0.0, 0.0, 1.0, 0.0, //
                0.0, 0.0, 0.0, 1.0,
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Translation3, UnitQuaternion};
    use serde_json::Value;

    use super::*;
    use crate::dataset::{LabelQuality, Mask};
    use crate::msg::image::Gray16Image;

    fn catalog() -> &'static Catalog {
        Catalog::embedded()
    }

    fn object(name: &str) -> DatasetObject {
        objects(catalog())
            .into_iter()
            .find(|o| o.type_name == name)
            .expect("catalog has the type")
    }

    fn model(name: &str) -> Model {
        brick_model(&object(name))
    }

    /// Takes `n` bytes off the front of `body`.
    fn take<'a>(body: &mut &'a [u8], n: usize) -> &'a [u8] {
        let (head, rest) = body.split_at(n);
        *body = rest;
        head
    }

    fn le4(b: &[u8]) -> [u8; 4] {
        b.try_into().expect("4 bytes")
    }

    /// The PLY read the way the BOP toolkit's `load_ply` reads it: the header's properties in
    /// order, then little-endian records; `None` for bytes left over.
    fn parse_ply(bytes: &[u8]) -> Option<Model> {
        let end = b"end_header\n";
        let at = bytes.windows(end.len()).position(|w| w == end)? + end.len();
        let header = std::str::from_utf8(&bytes[..at]).ok()?;
        let count = |element: &str| -> Option<usize> {
            header
                .lines()
                .find_map(|l| l.strip_prefix(&format!("element {element} ")))?
                .parse()
                .ok()
        };
        let props: Vec<&str> = header
            .lines()
            .filter(|l| l.starts_with("property float "))
            .filter_map(|l| l.rsplit(' ').next())
            .collect();
        assert_eq!(props, ["x", "y", "z", "nx", "ny", "nz"]);
        assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"));
        assert!(header.contains("property list uchar int vertex_indices\n"));
        let mut body = &bytes[at..];
        let mut model = Model::default();
        for _ in 0..count("vertex")? {
            let v: Vec<f32> = take(&mut body, 24)
                .chunks(4)
                .map(|c| f32::from_le_bytes(le4(c)))
                .collect();
            model.vertices.push(ModelVertex {
                position_mm: [v[0], v[1], v[2]],
                normal: [v[3], v[4], v[5]],
            });
        }
        for _ in 0..count("face")? {
            assert_eq!(take(&mut body, 1), [3], "triangles only");
            let i: Vec<u32> = take(&mut body, 12)
                .chunks(4)
                .map(|c| i32::from_le_bytes(le4(c)) as u32)
                .collect();
            model.faces.push([i[0], i[1], i[2]]);
        }
        body.is_empty().then_some(model)
    }

    #[test]
    fn ply_bytes_parse_back_to_the_model() {
        for o in objects(catalog()) {
            let m = brick_model(&o);
            let back = parse_ply(&ply_bytes(&m, &o.type_name)).expect("whole PLY");
            assert_eq!(back, m, "{}", o.type_name);
            assert!(
                m.faces
                    .iter()
                    .flatten()
                    .all(|&i| (i as usize) < m.vertices.len())
            );
        }
    }

    #[test]
    fn the_model_is_synths_brick_in_millimetres_in_the_body_frame() {
        let m = model("brick_4x2");
        // Body box: 6 faces x 2 triangles; each of 8 studs: 12 side quads and a 10-triangle top.
        assert_eq!(m.faces.len(), 12 + 8 * (2 * 12 + 10));
        // Shared where position and normal coincide: 24 box corners, 12 x 4 side and 12 top
        // vertices a stud.
        assert_eq!(m.vertices.len(), 24 + 8 * (12 * 4 + 12));
        let info = model_info(&m, 2);
        assert_eq!([info.min_x, info.min_y, info.min_z], [-32.0, -16.0, -9.6]);
        assert_eq!(info.size_x, 64.0);
        assert_eq!(info.size_y, 32.0);
        assert_eq!(info.size_z, 23.7);
    }

    #[test]
    fn faces_turn_counter_clockwise_about_their_vertex_normals() {
        for o in objects(catalog()) {
            let m = brick_model(&o);
            let p = |i: u32| Vector3::from(m.vertices[i as usize].position_mm.map(f64::from));
            for f in &m.faces {
                let turn = (p(f[1]) - p(f[0])).cross(&(p(f[2]) - p(f[0])));
                let n = Vector3::from(m.vertices[f[0] as usize].normal.map(f64::from));
                assert!(turn.dot(&n) > 0.0, "{} face {f:?}", o.type_name);
            }
        }
    }

    fn brute_diameter(points: &[Vector3<f64>]) -> f64 {
        let mut best = 0.0f64;
        for a in points {
            for b in points {
                best = best.max((a - b).norm());
            }
        }
        best
    }

    #[test]
    fn diameter_is_the_largest_vertex_distance() {
        for o in objects(catalog()) {
            let m = brick_model(&o);
            let points: Vec<Vector3<f64>> = m
                .vertices
                .iter()
                .map(|v| Vector3::from(v.position_mm.map(grid_mm)))
                .collect();
            let d = model_info(&m, o.z_symmetry).diameter;
            assert_eq!(d, brute_diameter(&points), "{}", o.type_name);
            assert!(d > 64.0_f64.hypot(32.0) || o.type_name != "brick_4x2");
        }
        assert_eq!(diameter(&[]), 0.0);
        assert_eq!(diameter(&[Vector3::new(1.0, 2.0, 3.0)]), 0.0);
    }

    #[test]
    fn symmetries_are_rotations_mapping_the_model_onto_itself() {
        for o in objects(catalog()) {
            let m = brick_model(&o);
            let syms = model_info(&m, o.z_symmetry).symmetries_discrete;
            assert_eq!(syms.len(), o.z_symmetry as usize - 1, "{}", o.type_name);
            let vertex = |v: &ModelVertex| {
                (
                    Vector3::from(v.position_mm.map(f64::from)),
                    Vector3::from(v.normal.map(f64::from)),
                )
            };
            for s in &syms {
                let r = Matrix3::from_fn(|i, j| s[4 * i + j]);
                assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-12);
                assert!((r.determinant() - 1.0).abs() < 1e-12);
                assert_eq!([s[3], s[7], s[11]], [0.0; 3], "no translation");
                assert_eq!(&s[12..], &[0.0, 0.0, 0.0, 1.0]);
                assert!(r != Matrix3::identity(), "the toolkit adds the identity");
                for v in &m.vertices {
                    let (p, n) = vertex(v);
                    let (rp, rn) = (r * p, r * n);
                    let hit = m
                        .vertices
                        .iter()
                        .map(vertex)
                        .any(|(q, nq)| (q - rp).norm() < 1e-3 && (nq - rn).norm() < 1e-5);
                    assert!(hit, "{}: {p:?} turned to {rp:?} is no vertex", o.type_name);
                }
            }
        }
    }

    #[test]
    fn z_symmetries_are_quarter_turns_for_a_square_and_a_half_turn_otherwise() {
        assert_eq!(object("brick_2x2").z_symmetry, 4);
        let four = z_symmetries(4);
        assert_eq!(four.len(), 3);
        assert_eq!(&four[0][..8], &[0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let two = z_symmetries(2);
        assert_eq!(two.len(), 1);
        assert_eq!(two[0], four[1]);
        assert_eq!(&two[0][..2], &[-1.0, 0.0]);
        assert!(z_symmetries(3).is_empty());
        // A 2x4 brick turned a quarter is not itself.
        let m = model("brick_4x2");
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        let p = Vector3::from(m.vertices[0].position_mm.map(f64::from));
        let moved = r * p;
        assert!(
            m.vertices
                .iter()
                .all(|v| { (Vector3::from(v.position_mm.map(f64::from)) - moved).norm() > 1e-3 })
        );
    }

    #[test]
    fn bop_json_writes_an_entry_a_line_in_key_order() {
        let mut map = BTreeMap::new();
        map.insert(10u64, vec![1]);
        map.insert(2u64, vec![]);
        let text = bop_json(&map).expect("serialises");
        assert_eq!(text, "{\n  \"2\": [],\n  \"10\": [1]\n}");
        let empty: BTreeMap<u64, u8> = BTreeMap::new();
        assert_eq!(bop_json(&empty).expect("serialises"), "{\n}");
        let v: Value = serde_json::from_str(&text).expect("valid JSON");
        assert_eq!(v["10"][0], 1);
    }

    // --- the writer, on hand-built frames -------------------------------------------------

    const W: u32 = 8;
    const H: u32 = 6;

    fn camera() -> PinholeCamera {
        PinholeCamera {
            width: W,
            height: H,
            fx: 10.0,
            fy: 11.0,
            cx: 4.0,
            cy: 3.0,
        }
    }

    fn mask(window: [u32; 4], pixels: &[(u32, u32)]) -> Mask {
        let mut m = Mask::blank([W, H], window).expect("window inside");
        for &(x, y) in pixels {
            m.set(x, y);
        }
        m
    }

    fn instance(id: u64, name: &str) -> Instance {
        let all = [(1, 1), (2, 1), (1, 2), (2, 2)];
        Instance {
            instance_id: id,
            name: format!("b{id}"),
            object: object(name),
            color: "red".into(),
            camera_from_model: Isometry3::from_parts(
                Translation3::new(0.01, -0.02, 0.5),
                UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            ),
            base_from_model: Isometry3::identity(),
            held: id == 2,
            mask: mask([1, 1, 2, 2], &all),
            mask_visib: mask([1, 1, 2, 2], &all[..3]),
            bbox_obj: [1, 1, 2, 2],
            px_count_valid: 3,
            quality: LabelQuality::truth(),
        }
    }

    fn frame(frame_index: u64, instances: Vec<Instance>) -> LabeledFrame {
        LabeledFrame {
            recording: 0,
            frame_index,
            stamp_ns: 1_000 * frame_index as i64,
            camera: camera(),
            base_from_camera: Isometry3::from_parts(
                Translation3::new(1.0, 0.0, 0.75),
                UnitQuaternion::from_euler_angles(2.5, 0.0, 1.5),
            ),
            color: image::RgbImage::from_fn(W, H, |x, y| image::Rgb([x as u8, y as u8, 7])),
            depth_mm: Gray16Image::from_fn(W, H, |x, y| {
                image::Luma([1000 + 300 * x as u16 + y as u16])
            }),
            instances,
        }
    }

    fn info(index: usize, labels: LabelSource) -> RecordingInfo {
        RecordingInfo {
            index,
            path: PathBuf::from("run.mcap"),
            run_id: "run".into(),
            robot: None,
            tier: None,
            task: "stack".into(),
            labels,
        }
    }

    fn recording() -> Recording {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/fixtures/tier1-ur5-clean.mcap");
        crate::ingest::open(path, &Default::default()).expect("fixture opens")
    }

    fn read_json(path: &Path) -> Value {
        serde_json::from_slice(&std::fs::read(path).expect("file exists")).expect("valid JSON")
    }

    /// Writes one recording (`index`) of two frames, the second with two instances.
    fn write_scene(out: &Path, index: usize, labels: LabelSource) -> WriteSummary {
        let mut w = BopWriter::create(out, catalog(), &WriterOptions::default()).expect("creates");
        let rec = recording();
        let i = info(index, labels);
        w.begin(&i, &rec).expect("begins");
        w.frames(&i, vec![frame(0, vec![instance(1, "brick_2x2")])])
            .expect("writes");
        w.frames(
            &i,
            vec![frame(
                10,
                vec![instance(1, "brick_2x2"), instance(2, "brick_4x2")],
            )],
        )
        .expect("writes");
        w.end(&i).expect("ends");
        Box::new(w).finish().expect("finishes")
    }

    #[test]
    fn a_scene_has_bops_files_and_json_shapes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path();
        let summary = write_scene(out, 4, LabelSource::Truth);
        assert_eq!(
            (summary.recordings, summary.frames, summary.instances),
            (1, 2, 3)
        );
        // 4 models + models_info + camera + 2 x (rgb, depth) + 3 x 2 masks + 4 JSON.
        assert_eq!(summary.files, 4 + 1 + 1 + 4 + 6 + 4);
        let scene = out.join("train/000005");
        for f in [
            "rgb/000000.png",
            "rgb/000010.png",
            "depth/000010.png",
            "mask/000010_000001.png",
            "mask_visib/000010_000001.png",
        ] {
            assert!(scene.join(f).is_file(), "{f}");
        }
        assert!(!out.join(".staging").exists(), "staging is gone");

        let cam = read_json(&out.join("camera.json"));
        assert_eq!(cam["width"], W);
        assert_eq!(cam["height"], H);
        assert_eq!(cam["fy"], 11.0);
        assert_eq!(cam["depth_scale"], 1.0);

        let sc = read_json(&scene.join("scene_camera.json"));
        let keys: Vec<&String> = sc.as_object().expect("object").keys().collect();
        assert_eq!(keys, ["0", "10"]);
        assert_eq!(
            sc["10"]["cam_K"],
            serde_json::json!([10.0, 0.0, 4.0, 0.0, 11.0, 3.0, 0.0, 0.0, 1.0])
        );
        let f = frame(10, vec![]);
        let (r, t) = pose_mm(&f.base_from_camera.inverse());
        assert_eq!(sc["10"]["cam_R_w2c"], serde_json::json!(r));
        assert_eq!(sc["10"]["cam_t_w2c"], serde_json::json!(t));
        // The world's origin (the robot base) seen from the camera, in mm.
        let origin = f.base_from_camera.inverse() * nalgebra::Point3::origin();
        assert!((t[2] - 1000.0 * origin.z).abs() < 1e-9);

        let gt = read_json(&scene.join("scene_gt.json"));
        assert_eq!(gt["10"].as_array().expect("list").len(), 2);
        assert_eq!(gt["10"][1]["obj_id"], object("brick_4x2").obj_id);
        assert_eq!(
            gt["10"][0]["cam_t_m2c"],
            serde_json::json!([10.0, -20.0, 500.0])
        );
        assert_eq!(gt["10"][0]["cam_R_m2c"].as_array().expect("list").len(), 9);

        let gi = read_json(&scene.join("scene_gt_info.json"));
        let e = &gi["10"][1];
        assert_eq!(e["bbox_obj"], serde_json::json!([1, 1, 2, 2]));
        assert_eq!(e["bbox_visib"], serde_json::json!([1, 1, 2, 2]));
        assert_eq!(
            [
                &e["px_count_all"],
                &e["px_count_valid"],
                &e["px_count_visib"]
            ],
            [4, 3, 3]
        );
        assert_eq!(e["visib_fract"], 0.75);

        let q = read_json(&scene.join("scene_gt_quality.json"));
        assert_eq!(q["10"][1]["label_source"], "truth");
        assert_eq!(q["10"][1]["name"], "b2");
        assert_eq!(q["10"][1]["color"], "red");
        assert_eq!(q["10"][1]["held"], true);
        assert_eq!(q["10"][1]["track_id"], Value::Null);

        let info = read_json(&out.join("models/models_info.json"));
        let n = objects(catalog()).len();
        assert_eq!(info.as_object().expect("object").len(), n);
        let first = &info["1"];
        for k in [
            "diameter", "min_x", "min_y", "min_z", "size_x", "size_y", "size_z",
        ] {
            assert!(first[k].is_f64(), "{k}");
        }
        assert_eq!(
            first["symmetries_discrete"][0]
                .as_array()
                .expect("4x4")
                .len(),
            16
        );
        for o in objects(catalog()) {
            let ply = std::fs::read(out.join(format!("models/obj_{:06}.ply", o.obj_id)))
                .expect("model written");
            assert!(parse_ply(&ply).is_some());
        }
    }

    #[test]
    fn pngs_decode_to_the_frames_pixels_and_full_image_masks() {
        let dir = tempfile::tempdir().expect("tempdir");
        write_scene(dir.path(), 0, LabelSource::Truth);
        let scene = dir.path().join("train/000001");
        let f = frame(10, vec![instance(1, "brick_2x2"), instance(2, "brick_4x2")]);
        let rgb = image::open(scene.join("rgb/000010.png")).expect("decodes");
        assert_eq!(rgb.as_rgb8(), Some(&f.color));
        let depth = image::open(scene.join("depth/000010.png")).expect("decodes");
        assert_eq!(depth.as_luma16(), Some(&f.depth_mm));
        for (gt_id, inst) in f.instances.iter().enumerate() {
            for (folder, m) in [("mask", &inst.mask), ("mask_visib", &inst.mask_visib)] {
                let path = scene.join(format!("{folder}/000010_{gt_id:06}.png"));
                let img = image::open(&path).expect("decodes");
                assert_eq!(img.as_luma8(), Some(&m.to_image()), "{}", path.display());
            }
        }
        let visib = image::open(scene.join("mask_visib/000010_000000.png")).expect("decodes");
        let set = visib
            .as_luma8()
            .expect("8 bit")
            .pixels()
            .filter(|p| p.0 == [255])
            .count();
        assert_eq!(set, 3);
    }

    #[test]
    fn perception_labels_go_to_their_own_split() {
        let dir = tempfile::tempdir().expect("tempdir");
        write_scene(dir.path(), 1, LabelSource::Perception);
        assert!(
            dir.path()
                .join("train_perception/000002/scene_gt.json")
                .is_file()
        );
        assert!(!dir.path().join("train").exists());
    }

    #[test]
    fn a_rerun_replaces_the_scene_whole() {
        let dir = tempfile::tempdir().expect("tempdir");
        write_scene(dir.path(), 0, LabelSource::Truth);
        let scene = dir.path().join("train/000001");
        std::fs::write(scene.join("rgb/000099.png"), b"stale").expect("writes");
        write_scene(dir.path(), 0, LabelSource::Truth);
        assert!(!scene.join("rgb/000099.png").exists());
        assert!(scene.join("rgb/000010.png").is_file());
        assert!(!dir.path().join(".staging").exists());
    }

    #[test]
    fn a_recording_that_does_not_end_leaves_no_scene() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path();
        let mut w = BopWriter::create(out, catalog(), &WriterOptions::default()).expect("creates");
        let i = info(0, LabelSource::Truth);
        w.begin(&i, &recording()).expect("begins");
        w.frames(&i, vec![frame(0, vec![instance(1, "brick_2x2")])])
            .expect("writes");
        assert!(
            out.join(".staging/bop-train-000001/rgb/000000.png")
                .is_file()
        );
        drop(w);
        assert!(!out.join(".staging/bop-train-000001").exists());
        assert!(!out.join("train").exists());
    }

    #[test]
    fn a_recording_whose_frames_failed_to_write_leaves_no_scene() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path();
        let mut w = BopWriter::create(out, catalog(), &WriterOptions::default()).expect("creates");
        let i = info(0, LabelSource::Truth);
        w.begin(&i, &recording()).expect("begins");
        w.frames(&i, vec![frame(0, vec![instance(1, "brick_2x2")])])
            .expect("writes");
        // The scene's mask folder taken away: the next frame's masks cannot be written.
        let masks = out.join(".staging/bop-train-000001/mask");
        std::fs::remove_dir_all(&masks).expect("removes");
        let err = w
            .frames(&i, vec![frame(10, vec![instance(1, "brick_2x2")])])
            .expect_err("no mask folder");
        assert!(
            err.to_string().starts_with(&format!(
                "{}: cannot write: ",
                masks.join("000010_000000.png").display()
            )),
            "{err}"
        );
        w.end(&i).expect("ends without a scene");
        assert!(!out.join(".staging/bop-train-000001").exists());
        assert!(!out.join("train/000001").exists());
        let summary = Box::new(w).finish().expect("finishes");
        assert_eq!((summary.recordings, summary.frames), (0, 0));
    }

    #[test]
    fn frames_before_begin_are_an_error_naming_the_recording() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut w =
            BopWriter::create(dir.path(), catalog(), &WriterOptions::default()).expect("creates");
        let err = w
            .frames(&info(0, LabelSource::Truth), vec![frame(0, vec![])])
            .expect_err("not begun");
        assert_eq!(
            err.to_string(),
            "run.mcap: BOP writer: frames of a recording that was not begun"
        );
    }

    #[test]
    fn an_unwritable_output_is_an_io_error_naming_the_folder() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("file");
        std::fs::write(&file, b"x").expect("writes");
        let err = BopWriter::create(&file, catalog(), &WriterOptions::default())
            .err()
            .expect("cannot create under a file");
        let msg = err.to_string();
        assert!(
            msg.starts_with(&format!(
                "{}: cannot create the folder: ",
                file.join("models").display()
            )),
            "{msg}"
        );
    }
}
