//! `dataset --format coco`: the COCO detection / instance-segmentation layout, written by
//! [`CocoWriter`].
//!
//! ```text
//! OUT/images/<scene:06>_<frame:06>.png       colour frames (scene = input index + 1)
//! OUT/annotations/instances.json             the whole dataset (one run, no --shard)
//! OUT/annotations/instances.shard-I-of-N.json what shard I of N wrote (--shard I/N)
//! ```
//!
//! Shards share one `OUT`: their images never collide (the scene is the recording's index among
//! all inputs) and each writes its own annotation file; ids are unique across shards (below), so
//! the shard files can be merged by concatenating their `images` and `annotations` lists.
//! `instances*.json` is written last, through a temporary name renamed into place: a reader
//! never sees half of it, and it names only images already written.
//!
//! What `instances.json` holds, beside COCO's own keys:
//! - `images`: `id` = scene × 1 000 000 + frame index, `file_name` (under `images/`), `width`,
//!   `height`; extras `run_id`, `recording` (the input's path), `scene`, `frame_index`,
//!   `stamp_ns`, `labels` (`truth` or `perception`) and `cam_K` (row-major, pixels).
//! - `categories`: one per dataset object (brick footprint): `id` = the object's `obj_id` (BOP's
//!   too), `name` = its catalog type, `supercategory` `duplo_brick`, and `colors`, the colours
//!   the catalog makes it in. Colour is an attribute of each annotation, not a category.
//! - `annotations`: `id` = image id × 1000 + the instance's index in the frame (BOP's gt index),
//!   `category_id`, `bbox` [x, y, w, h] and `area` of the VISIBLE mask (COCO's semantics:
//!   `area` is its pixel count), `segmentation` the visible mask as COCO RLE in its compressed
//!   string form (`{"size": [h, w], "counts": "…"}`, what `pycocotools.mask.encode` writes),
//!   `iscrowd` 0 (pycocotools evaluates RLE segmentations with `iscrowd` 0 as ordinary
//!   instances); extras `color` and `attributes.color`, `instance_id` and `name` (truth: the
//!   brick's index in `/gt/bricks` and its name in the spec; perception: the track), `held`,
//!   `bbox_amodal` (the whole silhouette projected without clipping, BOP's `bbox_obj`),
//!   `px_count_all`, `px_count_valid`, `visib_fract`, `label_source`, `track_id`, `quality`
//!   (the label's fit: observations, inlier fraction, spreads, depth agreement; exact for
//!   truth), and the pose `cam_R_m2c` (row-major) / `cam_t_m2c` in MILLIMETRES, as BOP writes
//!   it (the model frame: see [`super::frame`]).
//!
//! Instances with no visible pixel (hidden, or out of view) get no annotation: COCO needs
//! `area` > 0. The RLE comes from the `hotcoco` crate (a port of pycocotools' `maskApi.c`); the
//! PNGs are encoded in parallel over each batch (rayon) and no image is kept past its batch, so
//! memory grows only with the annotation list (JSON the size of the labels).

use std::collections::BTreeSet;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use image::RgbImage;
use image::codecs::png::{CompressionType, FilterType};
use rayon::prelude::*;
use serde::Serialize;

use super::frame::{
    DatasetObject, Instance, LabeledFrame, Mask, RecordingInfo, object_of, objects,
};
use super::{DatasetError, DatasetWriter, WriteSummary, WriterOptions};
use crate::batch::Shard;
use crate::ingest::Recording;
use crate::model::catalog::Catalog;
use crate::output::atomic::Pending;

/// The folder of the colour frames, under `OUT`.
pub const IMAGES_DIR: &str = "images";
/// The folder of the annotation files, under `OUT`.
pub const ANNOTATIONS_DIR: &str = "annotations";
/// Every category's `supercategory`.
pub const SUPERCATEGORY: &str = "duplo_brick";
/// Image ids leave this many per scene (frame indices must stay below it).
pub const FRAMES_PER_SCENE: u64 = 1_000_000;
/// Annotation ids leave this many per image (instances per frame must stay below it).
pub const INSTANCES_PER_IMAGE: u64 = 1_000;
/// PNG settings of the colour frames, measured by benches/dataset_coco.rs on a synth 640x480
/// frame (one core): fast deflate with the Paeth filter, 1.4k frames/s and 41 KB, against
/// 0.9k/s and 38 KB with the adaptive filter and 1.6k/s but 62 KB with Up (the fastest); with
/// camera-like noise all three are about 530 KB, Paeth 0.53k/s, Up 0.55k/s, adaptive 0.36k/s.
pub const PNG_COMPRESSION: CompressionType = super::png::COMPRESSION;
pub const PNG_FILTER: FilterType = FilterType::Paeth;

/// The annotation file's name for `shard`: `instances.json` for the whole dataset,
/// `instances.shard-I-of-N.json` for one shard of it.
pub fn annotations_file_name(shard: Shard) -> String {
    if shard == Shard::ALL {
        "instances.json".to_string()
    } else {
        format!("instances.shard-{}-of-{}.json", shard.index, shard.count)
    }
}

/// `<scene:06>_<frame_index:06>.png`.
pub fn image_file_name(scene: u64, frame_index: u64) -> String {
    format!("{scene:06}_{frame_index:06}.png")
}

/// The image id of a frame; `None` past [`FRAMES_PER_SCENE`] frames or where it overflows.
pub fn image_id(scene: u64, frame_index: u64) -> Option<u64> {
    if frame_index >= FRAMES_PER_SCENE {
        return None;
    }
    scene
        .checked_mul(FRAMES_PER_SCENE)?
        .checked_add(frame_index)
}

/// The annotation id of the `gt_index`-th instance of an image; `None` past
/// [`INSTANCES_PER_IMAGE`] instances or where it overflows.
pub fn annotation_id(image_id: u64, gt_index: usize) -> Option<u64> {
    let gt_index = u64::try_from(gt_index).ok()?;
    if gt_index >= INSTANCES_PER_IMAGE {
        return None;
    }
    image_id
        .checked_mul(INSTANCES_PER_IMAGE)?
        .checked_add(gt_index)
}

/// A COCO RLE segmentation in its compressed form, as pycocotools writes it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CocoRle {
    /// [height, width].
    pub size: [u32; 2],
    /// The run lengths (column-major, background first) in maskApi.c's LEB128-like string.
    pub counts: String,
}

/// `mask` over the whole `[width, height]` image, column-major (pixel (x, y) at `x * h + y`),
/// 1 where set: what COCO's RLE runs over. Pixels of the mask outside the image are dropped.
pub fn column_major(mask: &Mask, [width, height]: [u32; 2]) -> Vec<u8> {
    let (iw, ih) = (width as usize, height as usize);
    let mut out = vec![0u8; iw * ih];
    let [x0, y0, w, h] = mask.window.map(|v| v as usize);
    for (row, y) in (y0..y0.saturating_add(h))
        .take_while(|&y| y < ih)
        .enumerate()
    {
        let Some(bits) = mask.bits.get(row * w..(row + 1) * w) else {
            break;
        };
        for (x, _) in (x0..x0.saturating_add(w))
            .zip(bits)
            .take_while(|(x, _)| *x < iw)
            .filter(|(_, b)| **b != 0)
        {
            out[x * ih + y] = 1;
        }
    }
    out
}

/// COCO's run lengths of `mask` over the whole `size` ([width, height]) image.
pub fn rle_of(mask: &Mask, size: [u32; 2]) -> Result<hotcoco::types::Rle, hotcoco::error::Error> {
    hotcoco::mask::encode(&column_major(mask, size), size[1], size[0])
}

/// The compressed COCO RLE of `mask` over the whole `size` ([width, height]) image.
pub fn coco_rle(mask: &Mask, size: [u32; 2]) -> Result<CocoRle, hotcoco::error::Error> {
    let rle = rle_of(mask, size)?;
    Ok(CocoRle {
        size: [rle.h, rle.w],
        counts: hotcoco::mask::rle_to_string(&rle),
    })
}

#[derive(Debug, Serialize)]
struct Info {
    description: String,
    version: &'static str,
    year: i64,
    date_created: String,
    contributor: &'static str,
    /// `I/N`, or `1/1` for the whole dataset.
    shard: String,
}

#[derive(Debug, Serialize)]
struct License {
    id: u32,
    name: String,
    url: String,
}

#[derive(Debug, Serialize)]
struct Category {
    id: u32,
    name: String,
    supercategory: &'static str,
    colors: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Image {
    id: u64,
    file_name: String,
    width: u32,
    height: u32,
    run_id: String,
    recording: String,
    scene: u64,
    frame_index: u64,
    stamp_ns: i64,
    labels: &'static str,
    #[serde(rename = "cam_K")]
    cam_k: [f64; 9],
}

#[derive(Debug, Serialize)]
struct Attributes {
    color: String,
}

#[derive(Debug, Serialize)]
struct Quality {
    observations: u32,
    inlier_fraction: f64,
    translation_spread_m: f64,
    rotation_spread_deg: f64,
    depth_agreement: f64,
}

#[derive(Debug, Serialize)]
struct Annotation {
    id: u64,
    image_id: u64,
    category_id: u32,
    segmentation: CocoRle,
    area: u64,
    bbox: [f64; 4],
    iscrowd: u8,
    color: String,
    attributes: Attributes,
    instance_id: u64,
    name: String,
    held: bool,
    bbox_amodal: [f64; 4],
    px_count_all: u64,
    px_count_valid: u64,
    visib_fract: f64,
    label_source: &'static str,
    track_id: Option<u64>,
    quality: Quality,
    #[serde(rename = "cam_R_m2c")]
    cam_r_m2c: [f64; 9],
    /// Millimetres.
    #[serde(rename = "cam_t_m2c")]
    cam_t_m2c_mm: [f64; 3],
}

#[derive(Debug, Serialize)]
struct Dataset<'a> {
    info: &'a Info,
    licenses: &'a [License],
    images: &'a [Image],
    annotations: &'a [Annotation],
    categories: &'a [Category],
}

/// One frame's entries, made in parallel with the others of its batch.
struct FrameEntries {
    image: Image,
    annotations: Vec<Annotation>,
}

/// Writes a COCO dataset (see the module doc).
pub struct CocoWriter {
    out: PathBuf,
    images_dir: PathBuf,
    annotations_path: PathBuf,
    info: Info,
    categories: Vec<Category>,
    images: Vec<Image>,
    annotations: Vec<Annotation>,
    recordings: u64,
    /// Instances without a visible pixel, left out.
    invisible: u64,
}

impl CocoWriter {
    /// Creates `out/images` and `out/annotations`; nothing else is written before
    /// [`DatasetWriter::finish`] but the images.
    pub fn create(
        out: &Path,
        catalog: &Catalog,
        options: &WriterOptions,
    ) -> Result<Self, DatasetError> {
        let images_dir = out.join(IMAGES_DIR);
        let annotations_dir = out.join(ANNOTATIONS_DIR);
        for dir in [&images_dir, &annotations_dir] {
            std::fs::create_dir_all(dir)
                .map_err(|e| DatasetError::io(dir, "cannot create the folder", e))?;
        }
        let (year, date) = today();
        Ok(CocoWriter {
            out: out.to_path_buf(),
            images_dir,
            annotations_path: annotations_dir.join(annotations_file_name(options.shard)),
            info: Info {
                description: "LEGO Duplo bricks in recorded robotic-assembly runs \
                              (duplo-batch dataset --format coco)"
                    .to_string(),
                version: env!("CARGO_PKG_VERSION"),
                year,
                date_created: date,
                contributor: "duplo-batch",
                shard: options.shard.to_string(),
            },
            categories: categories(catalog),
            images: Vec::new(),
            annotations: Vec::new(),
            recordings: 0,
            invisible: 0,
        })
    }

    /// Instances left out so far for having no visible pixel.
    pub fn invisible_instances(&self) -> u64 {
        self.invisible
    }
}

/// One category per dataset object, with the colours of every catalog type of its footprint.
fn categories(catalog: &Catalog) -> Vec<Category> {
    objects(catalog)
        .into_iter()
        .map(|o: DatasetObject| {
            let colors: BTreeSet<&String> = catalog
                .types()
                .filter(|t| object_of(catalog, &t.name).is_some_and(|(obj, _)| obj == o))
                .flat_map(|t| &t.colors)
                .collect();
            Category {
                id: o.obj_id,
                name: o.type_name.clone(),
                supercategory: SUPERCATEGORY,
                colors: colors.into_iter().cloned().collect(),
            }
        })
        .collect()
}

/// The UTC year and `YYYY-MM-DD` of now.
fn today() -> (i64, String) {
    let now_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0);
    let stamp = crate::ingest::report::stamp(now_ns);
    let date = stamp.split(' ').next().unwrap_or_default().to_string();
    let year = date.get(..4).and_then(|y| y.parse().ok()).unwrap_or(1970);
    (year, date)
}

/// Writes `image` as a PNG at `path` (through its temporary name).
pub fn write_png(path: &Path, image: &RgbImage) -> Result<(), DatasetError> {
    let bytes = super::png::encode(image, PNG_FILTER).map_err(|source| DatasetError::Encode {
        path: path.to_path_buf(),
        source,
    })?;
    let (pending, mut file) = Pending::create(path)
        .map_err(|e| DatasetError::io(crate::output::atomic::tmp_path(path), "cannot create", e))?;
    file.write_all(&bytes)
        .map_err(|e| DatasetError::io(pending.tmp(), "cannot write", e))?;
    drop(file);
    pending
        .commit()
        .map_err(|e| DatasetError::io(path, "cannot rename the finished image to", e))
}

/// An error of the id scheme or the RLE, named with the frame.
fn frame_error(info: &RecordingInfo, frame: &LabeledFrame, what: String) -> DatasetError {
    DatasetError::Options(format!(
        "{}: frame {}: {what}",
        info.path.display(),
        frame.frame_index
    ))
}

/// Writes `frame`'s PNG and makes its image and annotation entries.
fn frame_entries(
    images_dir: &Path,
    info: &RecordingInfo,
    frame: &LabeledFrame,
) -> Result<FrameEntries, DatasetError> {
    let scene = info.index as u64 + 1;
    let id = image_id(scene, frame.frame_index).ok_or_else(|| {
        frame_error(
            info,
            frame,
            format!("COCO image ids hold frame indices below {FRAMES_PER_SCENE}"),
        )
    })?;
    let file_name = image_file_name(scene, frame.frame_index);
    write_png(&images_dir.join(&file_name), &frame.color)?;
    let size = [frame.color.width(), frame.color.height()];
    let mut annotations = Vec::with_capacity(frame.instances.len());
    for (gt_index, instance) in frame.instances.iter().enumerate() {
        if let Some(a) = annotation(info, frame, id, gt_index, instance, size)? {
            annotations.push(a);
        }
    }
    let c = &frame.camera;
    Ok(FrameEntries {
        image: Image {
            id,
            file_name,
            width: size[0],
            height: size[1],
            run_id: info.run_id.clone(),
            recording: info.path.display().to_string(),
            scene,
            frame_index: frame.frame_index,
            stamp_ns: frame.stamp_ns,
            labels: info.labels.as_str(),
            cam_k: [c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0],
        },
        annotations,
    })
}

/// The annotation of `instance`, the `gt_index`-th of its frame; `None` when none of it is
/// visible.
fn annotation(
    info: &RecordingInfo,
    frame: &LabeledFrame,
    image_id: u64,
    gt_index: usize,
    instance: &Instance,
    size: [u32; 2],
) -> Result<Option<Annotation>, DatasetError> {
    let Some([x, y, w, h]) = instance.mask_visib.bbox() else {
        return Ok(None);
    };
    let id = annotation_id(image_id, gt_index).ok_or_else(|| {
        frame_error(
            info,
            frame,
            format!("COCO annotation ids hold fewer than {INSTANCES_PER_IMAGE} instances a frame"),
        )
    })?;
    let segmentation = coco_rle(&instance.mask_visib, size)
        .map_err(|e| frame_error(info, frame, format!("COCO RLE of the visible mask: {e}")))?;
    let rotation = instance.camera_from_model.rotation.to_rotation_matrix();
    let r = rotation.matrix();
    let t = instance.camera_from_model.translation.vector * 1000.0;
    let [bx, by, bw, bh] = instance.bbox_obj;
    let q = &instance.quality;
    Ok(Some(Annotation {
        id,
        image_id,
        category_id: instance.object.obj_id,
        segmentation,
        area: instance.mask_visib.area(),
        bbox: [x, y, w, h].map(f64::from),
        iscrowd: 0,
        color: instance.color.clone(),
        attributes: Attributes {
            color: instance.color.clone(),
        },
        instance_id: instance.instance_id,
        name: instance.name.clone(),
        held: instance.held,
        bbox_amodal: [bx, by, bw, bh].map(f64::from),
        px_count_all: instance.px_count_all(),
        px_count_valid: instance.px_count_valid,
        visib_fract: instance.visib_fract(),
        label_source: q.source.as_str(),
        track_id: q.track_id,
        quality: Quality {
            observations: q.observations,
            inlier_fraction: q.inlier_fraction,
            translation_spread_m: q.translation_spread_m,
            rotation_spread_deg: q.rotation_spread_deg,
            depth_agreement: q.depth_agreement,
        },
        cam_r_m2c: [
            r[(0, 0)],
            r[(0, 1)],
            r[(0, 2)],
            r[(1, 0)],
            r[(1, 1)],
            r[(1, 2)],
            r[(2, 0)],
            r[(2, 1)],
            r[(2, 2)],
        ],
        cam_t_m2c_mm: [t.x, t.y, t.z],
    }))
}

impl DatasetWriter for CocoWriter {
    fn begin(&mut self, _info: &RecordingInfo, _rec: &Recording) -> Result<(), DatasetError> {
        Ok(())
    }

    fn frames(
        &mut self,
        info: &RecordingInfo,
        frames: Vec<LabeledFrame>,
    ) -> Result<(), DatasetError> {
        let images_dir = &self.images_dir;
        let entries = frames
            .par_iter()
            .map(|frame| frame_entries(images_dir, info, frame))
            .collect::<Result<Vec<_>, _>>()?;
        for (e, frame) in entries.into_iter().zip(&frames) {
            self.invisible += (frame.instances.len() - e.annotations.len()) as u64;
            self.images.push(e.image);
            self.annotations.extend(e.annotations);
        }
        Ok(())
    }

    fn end(&mut self, _info: &RecordingInfo) -> Result<(), DatasetError> {
        self.recordings += 1;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<WriteSummary, DatasetError> {
        let path = &self.annotations_path;
        let dataset = Dataset {
            info: &self.info,
            licenses: &[],
            images: &self.images,
            annotations: &self.annotations,
            categories: &self.categories,
        };
        let tmp = crate::output::atomic::tmp_path(path);
        let (pending, file) =
            Pending::create(path).map_err(|e| DatasetError::io(&tmp, "cannot create", e))?;
        let mut writer = BufWriter::with_capacity(1 << 20, file);
        serde_json::to_writer(&mut writer, &dataset).map_err(|source| DatasetError::Json {
            path: tmp.clone(),
            source,
        })?;
        let file = writer
            .into_inner()
            .map_err(|e| DatasetError::io(&tmp, "cannot write", e.into_error()))?;
        file.sync_all()
            .map_err(|e| DatasetError::io(&tmp, "cannot sync", e))?;
        drop(file);
        pending
            .commit()
            .map_err(|e| DatasetError::io(path, "cannot rename the finished file to", e))?;
        Ok(WriteSummary {
            recordings: self.recordings,
            frames: self.images.len() as u64,
            instances: self.annotations.len() as u64,
            files: self.images.len() as u64 + 1,
            output: self.out.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::frame::LabelQuality;
    use crate::model::camera::PinholeCamera;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    /// A mask of a `size` image with the listed pixels set, over their tight window.
    fn mask_of(size: [u32; 2], pixels: &[(u32, u32)]) -> Mask {
        let x0 = pixels.iter().map(|p| p.0).min().unwrap_or(0);
        let y0 = pixels.iter().map(|p| p.1).min().unwrap_or(0);
        let x1 = pixels.iter().map(|p| p.0 + 1).max().unwrap_or(0);
        let y1 = pixels.iter().map(|p| p.1 + 1).max().unwrap_or(0);
        let mut m = Mask::blank(size, [x0, y0, x1 - x0, y1 - y0]).unwrap();
        for &(x, y) in pixels {
            m.set(x, y);
        }
        m
    }

    fn counts(mask: &Mask, size: [u32; 2]) -> Vec<u32> {
        rle_of(mask, size).unwrap().counts
    }

    #[test]
    fn rle_runs_down_the_columns_background_first() {
        // 3 wide, 2 high: . X .  /  . X X. Column-major: 0 0 | 1 1 | 0 1 → runs 2 2 1 1
        // (row-major would give 1 1 2 2); pycocotools writes "221O" for it.
        let m = mask_of([3, 2], &[(1, 0), (1, 1), (2, 1)]);
        assert_eq!(column_major(&m, [3, 2]), [0, 0, 1, 1, 0, 1]);
        assert_eq!(counts(&m, [3, 2]), [2, 2, 1, 1]);
        assert_eq!(
            coco_rle(&m, [3, 2]).unwrap(),
            CocoRle {
                size: [2, 3],
                counts: "221O".to_string()
            }
        );
    }

    #[test]
    fn rle_of_pycocotools_docstring_examples() {
        // pycocotools/mask.py: M=[0 0 1 1 1 0 1] → counts [2 3 1 1]; M=[1 1 1 1 1 1 0] →
        // [0 6 1]. As 1-wide, 7-high images; the strings are pycocotools.mask.encode's
        // (2.0.11), the first also by hand from maskApi.c's rleToString: 2, 3, 1 are one
        // digit each ('0' + x) and the fourth is stored as 1 - 3 = -2, 5 bits 11110 → 'N'.
        let a = mask_of([1, 7], &[(0, 2), (0, 3), (0, 4), (0, 6)]);
        assert_eq!(counts(&a, [1, 7]), [2, 3, 1, 1]);
        assert_eq!(coco_rle(&a, [1, 7]).unwrap().counts, "231N");
        let b = mask_of([1, 7], &[(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (0, 5)]);
        assert_eq!(counts(&b, [1, 7]), [0, 6, 1]);
        assert_eq!(coco_rle(&b, [1, 7]).unwrap().counts, "061");
    }

    #[test]
    fn rle_of_a_holed_rectangle_matches_pycocotools() {
        // numpy: m = zeros((480, 640)); m[50:80, 100:140] = 1; m[60:65, 110:120] = 0;
        // pycocotools.mask.encode(asfortranarray(m)) (2.0.11) gives this string, area 1150.
        let pixels: Vec<(u32, u32)> = (100..140)
            .flat_map(|x| (50..80).map(move |y| (x, y)))
            .filter(|&(x, y)| !((110..120).contains(&x) && (60..65).contains(&y)))
            .collect();
        let m = mask_of([640, 480], &pixels);
        let rle = coco_rle(&m, [640, 480]).unwrap();
        assert_eq!(rle.size, [480, 640]);
        assert_eq!(
            rle.counts,
            "bm^1n0R>000000000000000000\\OSB5m=KSB5m=KSB5m=KSB5m=KSB5m=KSB5m=KSB5m=KSB5m=KSB5m=\
             KSB5m=?00000000000000000000000000000000000000^ZZ7"
        );
        assert_eq!(m.area(), 1150);
    }

    #[test]
    fn a_mask_window_past_the_image_is_clipped_not_a_panic() {
        let mut m = Mask::blank([6, 4], [4, 2, 2, 2]).unwrap();
        m.bits.fill(1);
        // Now 4 wide and high: past the image's right edge, and more than its 4 bits (row 0
        // takes them all, row 1 has none); only (4, 2) and (5, 2) are in the image.
        m.window = [4, 2, 4, 4];
        let cm = column_major(&m, [6, 4]);
        assert_eq!(cm.iter().filter(|&&b| b != 0).count(), 2);
        assert_eq!((cm[4 * 4 + 2], cm[5 * 4 + 2]), (1, 1));
        // An image smaller than the mask's window.
        assert_eq!(
            column_major(&m, [5, 3]).iter().filter(|&&b| b != 0).count(),
            1
        );
    }

    #[test]
    fn ids_leave_room_per_scene_and_per_image_and_refuse_past_it() {
        assert_eq!(image_id(1, 0), Some(1_000_000));
        assert_eq!(image_id(2, 999_999), Some(2_999_999));
        assert_eq!(image_id(2, 1_000_000), None);
        assert_eq!(image_id(u64::MAX, 1), None);
        assert_eq!(annotation_id(1_000_010, 3), Some(1_000_010_003));
        assert_eq!(annotation_id(1_000_010, 1000), None);
        assert_eq!(image_file_name(3, 42), "000003_000042.png");
        assert_eq!(annotations_file_name(Shard::ALL), "instances.json");
        assert_eq!(
            annotations_file_name(Shard { index: 2, count: 3 }),
            "instances.shard-2-of-3.json"
        );
    }

    fn instance(catalog: &Catalog, id: u64, visible: &[(u32, u32)], size: [u32; 2]) -> Instance {
        let (object, _) = object_of(catalog, "brick_2x4").unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(0.01, -0.02, 0.5),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let mask_visib = if visible.is_empty() {
            Mask::empty(size)
        } else {
            mask_of(size, visible)
        };
        Instance {
            instance_id: id,
            name: format!("b{id}"),
            object,
            color: "red".to_string(),
            camera_from_model: pose,
            base_from_model: pose,
            held: false,
            mask: mask_of(size, &[(0, 0), (1, 0), (2, 1), (3, 3)]),
            mask_visib,
            bbox_obj: [-1, 0, 5, 4],
            px_count_valid: 3,
            quality: LabelQuality::truth(),
        }
    }

    fn frame(catalog: &Catalog, index: u64) -> LabeledFrame {
        let size = [4, 4];
        let mut color = RgbImage::new(4, 4);
        color.put_pixel(1, 2, image::Rgb([10, 20, index as u8]));
        LabeledFrame {
            recording: 1,
            frame_index: index,
            stamp_ns: 1_000 + index as i64,
            camera: PinholeCamera::new(4, 4, [5.0, 6.0], [2.0, 1.5]).unwrap(),
            base_from_camera: Isometry3::identity(),
            color,
            depth_mm: crate::msg::image::Gray16Image::new(4, 4),
            instances: vec![
                instance(catalog, 1, &[], size),
                instance(catalog, 2, &[(0, 0), (1, 0), (2, 1)], size),
            ],
        }
    }

    fn info() -> RecordingInfo {
        RecordingInfo {
            index: 1,
            path: PathBuf::from("datasets/fixtures/tier1-ur5-clean.mcap"),
            run_id: "run-x".to_string(),
            robot: None,
            tier: None,
            task: "stack".to_string(),
            labels: crate::dataset::LabelSource::Truth,
        }
    }

    fn write(out: &Path, options: &WriterOptions) -> (WriteSummary, serde_json::Value) {
        let catalog = Catalog::embedded();
        let rec = crate::ingest::open(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/fixtures/tier1-ur5-clean.mcap"),
            &Default::default(),
        )
        .unwrap();
        let mut w = Box::new(CocoWriter::create(out, catalog, options).unwrap());
        let info = info();
        w.begin(&info, &rec).unwrap();
        w.frames(&info, vec![frame(catalog, 0), frame(catalog, 10)])
            .unwrap();
        w.frames(&info, vec![frame(catalog, 20)]).unwrap();
        w.end(&info).unwrap();
        assert_eq!(w.invisible_instances(), 3);
        let summary = w.finish().unwrap();
        let name = annotations_file_name(options.shard);
        let text = std::fs::read_to_string(out.join(ANNOTATIONS_DIR).join(name)).unwrap();
        (summary, serde_json::from_str(&text).unwrap())
    }

    #[test]
    fn writes_images_and_instances_with_visible_boxes_and_unique_ids() {
        let dir = tempfile::tempdir().unwrap();
        let (summary, json) = write(dir.path(), &WriterOptions::default());
        assert_eq!(
            (
                summary.recordings,
                summary.frames,
                summary.instances,
                summary.files
            ),
            (1, 3, 3, 4)
        );

        let images = json["images"].as_array().unwrap();
        let ids: Vec<u64> = images.iter().map(|i| i["id"].as_u64().unwrap()).collect();
        assert_eq!(ids, [2_000_000, 2_000_010, 2_000_020]);
        assert_eq!(images[1]["file_name"], "000002_000010.png");
        assert_eq!(images[1]["stamp_ns"], 1_010);
        assert_eq!(images[1]["cam_K"][2], 2.0);
        let png = image::open(dir.path().join("images/000002_000010.png"))
            .unwrap()
            .to_rgb8();
        assert_eq!(png, frame(Catalog::embedded(), 10).color);

        // The invisible first instance of each frame is left out; ids keep its gt index.
        let anns = json["annotations"].as_array().unwrap();
        assert_eq!(anns.len(), 3);
        let a = &anns[1];
        assert_eq!(a["id"], 2_000_010_001u64);
        assert_eq!(a["image_id"], 2_000_010);
        assert_eq!(a["bbox"], serde_json::json!([0.0, 0.0, 3.0, 2.0]));
        assert_eq!(a["area"], 3);
        assert_eq!(a["iscrowd"], 0);
        assert_eq!(a["segmentation"]["size"], serde_json::json!([4, 4]));
        // Column-major: col 0 "1000", col 1 "1000", col 2 "0100", col 3 "0000" → runs 0 (no
        // background first), 1, 3, 1, 4, 1, 6.
        let counts = a["segmentation"]["counts"].as_str().unwrap();
        let rle = hotcoco::mask::rle_from_string(counts, 4, 4).unwrap();
        assert_eq!(rle.counts, [0, 1, 3, 1, 4, 1, 6]);
        assert_eq!(a["bbox_amodal"], serde_json::json!([-1.0, 0.0, 5.0, 4.0]));
        assert_eq!(a["attributes"]["color"], "red");
        assert_eq!(a["px_count_all"], 4);
        assert_eq!(a["visib_fract"], 0.75);
        assert_eq!(a["label_source"], "truth");
        assert_eq!(a["cam_t_m2c"], serde_json::json!([10.0, -20.0, 500.0]));
        let r: Vec<f64> = a["cam_R_m2c"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        // A quarter turn about z, row-major: x_cam = -y_model.
        for (got, want) in r.iter().zip([0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{r:?}");
        }

        let cats = json["categories"].as_array().unwrap();
        let cat = cats.iter().find(|c| c["id"] == a["category_id"]).unwrap();
        assert_eq!(cat["name"], "brick_4x2");
        assert_eq!(cat["supercategory"], "duplo_brick");
        assert!(cat["colors"].as_array().unwrap().contains(&"red".into()));
        assert_eq!(json["info"]["version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(json["licenses"], serde_json::json!([]));
        assert!(!dir.path().join("annotations/instances.json.tmp").exists());
    }

    #[test]
    fn a_shard_writes_its_own_annotation_file() {
        let dir = tempfile::tempdir().unwrap();
        let shard = Shard { index: 2, count: 3 };
        let options = WriterOptions {
            shard,
            ..WriterOptions::default()
        };
        let (_, json) = write(dir.path(), &options);
        assert_eq!(json["info"]["shard"], "2/3");
        assert!(!dir.path().join("annotations/instances.json").exists());
    }
}
