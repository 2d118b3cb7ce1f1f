//! What every dataset format is written from: [`LabeledFrame`] (one RGB-D frame of a recording
//! with its camera, its pose and the labelled bricks in view) and [`Instance`] (one brick: its
//! object, its pose in the camera, its amodal and visible [`Mask`]s, BOP's pixel counts and how
//! far the label can be trusted, [`LabelQuality`]); and [`DatasetObject`], the catalog's brick
//! shapes as the dataset's objects (one object per footprint: `brick_2x4` and `brick_4x2` are
//! the same part turned a quarter about z).
//!
//! A model's frame is the brick's body frame: origin at the centre of the body box (studs not
//! counted), x along the first stud count, z up through the studs; units in a [`LabeledFrame`]
//! are SI (metres), the writers convert to what their format wants (BOP: millimetres).

use image::RgbImage;
use nalgebra::Isometry3;

use crate::model::camera::PinholeCamera;
use crate::model::catalog::Catalog;
use crate::msg::image::Gray16Image;
use crate::perception::shape::{canonical_of, canonical_types};

/// A catalog shape as a dataset object.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetObject {
    /// 1-based, in the order of [`objects`] (BOP's `obj_id`, COCO's `category_id`).
    pub obj_id: u32,
    /// The catalog type that names the shape (e.g. `brick_4x2`).
    pub type_name: String,
    pub studs: [u32; 2],
    /// Body box without studs (m): x, y, z.
    pub size_m: [f64; 3],
    /// Order of the shape's discrete rotational symmetry about z (4 for a square footprint,
    /// 2 otherwise).
    pub z_symmetry: u32,
}

/// Every shape of `catalog`, one per footprint, in a fixed order (perception's canonical types).
pub fn objects(catalog: &Catalog) -> Vec<DatasetObject> {
    canonical_types(catalog)
        .into_iter()
        .enumerate()
        .map(|(i, t)| DatasetObject {
            obj_id: i as u32 + 1,
            type_name: t.name.clone(),
            studs: t.studs,
            size_m: [
                f64::from(t.studs[0]) * catalog.stud_pitch_m,
                f64::from(t.studs[1]) * catalog.stud_pitch_m,
                t.height_m,
            ],
            z_symmetry: if t.studs[0] == t.studs[1] { 4 } else { 2 },
        })
        .collect()
}

/// The object of catalog type `type_name` and whether the type is that object turned a quarter
/// about z (`brick_2x4` is `brick_4x2` turned); `None` for a type the catalog lacks.
pub fn object_of(catalog: &Catalog, type_name: &str) -> Option<(DatasetObject, bool)> {
    let (canonical, turned) = canonical_of(catalog, type_name)?;
    let object = objects(catalog)
        .into_iter()
        .find(|o| o.type_name == canonical.name)?;
    Some((object, turned))
}

/// Where a label comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelSource {
    /// The simulator's truth (`/gt/bricks`, `/gt/instances`): exact.
    Truth,
    /// `perceive`'s fused tracks, rendered from the brick models: estimates.
    Perception,
}

impl LabelSource {
    pub fn as_str(self) -> &'static str {
        match self {
            LabelSource::Truth => "truth",
            LabelSource::Perception => "perception",
        }
    }
}

/// How far one label can be trusted: exact for truth; for perception, the fused track's fit.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelQuality {
    pub source: LabelSource,
    /// Perception: the track whose fused pose this is.
    pub track_id: Option<u64>,
    /// Perception: detections fused into the pose.
    pub observations: u32,
    /// Perception: mean ICP inlier fraction of the fused detections (1 for truth).
    pub inlier_fraction: f64,
    /// Perception: RMS spread of the fused translations (m; 0 for truth).
    pub translation_spread_m: f64,
    /// Perception: RMS spread of the fused rotations (degrees; 0 for truth).
    pub rotation_spread_deg: f64,
    /// Perception: share of the rendered silhouette whose measured depth agrees with the
    /// model's (what says the pose fits this frame; 1 for truth).
    pub depth_agreement: f64,
}

impl LabelQuality {
    /// The quality of a truth label.
    pub fn truth() -> LabelQuality {
        LabelQuality {
            source: LabelSource::Truth,
            track_id: None,
            observations: 0,
            inlier_fraction: 1.0,
            translation_spread_m: 0.0,
            rotation_spread_deg: 0.0,
            depth_agreement: 1.0,
        }
    }
}

/// A binary mask of an image, kept as its bounding window: `window` = (x, y, w, h) in pixels of
/// the `image_size` image, `bits` row-major over the window (1 set, 0 not).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Mask {
    pub image_size: [u32; 2],
    pub window: [u32; 4],
    pub bits: Vec<u8>,
}

impl Mask {
    /// An empty mask of an image of `image_size`.
    pub fn empty(image_size: [u32; 2]) -> Mask {
        Mask {
            image_size,
            window: [0, 0, 0, 0],
            bits: Vec::new(),
        }
    }

    /// A mask over `window` of an `image_size` image, nothing set; `None` when the window
    /// leaves the image.
    pub fn blank(image_size: [u32; 2], window: [u32; 4]) -> Option<Mask> {
        let [x, y, w, h] = window;
        if x.checked_add(w)? > image_size[0] || y.checked_add(h)? > image_size[1] {
            return None;
        }
        Some(Mask {
            image_size,
            window,
            bits: vec![0; w as usize * h as usize],
        })
    }

    /// Whether pixel (x, y) of the image is set.
    pub fn get(&self, x: u32, y: u32) -> bool {
        let [x0, y0, w, h] = self.window;
        if x < x0 || y < y0 || x >= x0 + w || y >= y0 + h {
            return false;
        }
        self.bits[((y - y0) * w + (x - x0)) as usize] != 0
    }

    /// Sets pixel (x, y) of the image (ignored outside the window).
    pub fn set(&mut self, x: u32, y: u32) {
        let [x0, y0, w, h] = self.window;
        if x >= x0 && y >= y0 && x < x0 + w && y < y0 + h {
            self.bits[((y - y0) * w + (x - x0)) as usize] = 1;
        }
    }

    /// Pixels set.
    pub fn area(&self) -> u64 {
        self.bits.iter().filter(|&&b| b != 0).count() as u64
    }

    /// The tight box (x, y, w, h) of the set pixels; `None` when none is set.
    pub fn bbox(&self) -> Option<[u32; 4]> {
        let [x0, y0, w, _] = self.window;
        let (mut lo, mut hi) = ([u32::MAX; 2], [0u32; 2]);
        for (i, _) in self.bits.iter().enumerate().filter(|(_, b)| **b != 0) {
            let (x, y) = (x0 + i as u32 % w, y0 + i as u32 / w);
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        }
        (lo[0] != u32::MAX).then(|| [lo[0], lo[1], hi[0] - lo[0] + 1, hi[1] - lo[1] + 1])
    }

    /// The whole image, 255 where set and 0 elsewhere (what BOP's mask PNGs hold).
    pub fn to_image(&self) -> image::GrayImage {
        let [iw, ih] = self.image_size;
        let mut img = image::GrayImage::new(iw, ih);
        let [x0, y0, w, h] = self.window;
        for y in 0..h {
            for x in 0..w {
                if self.bits[(y * w + x) as usize] != 0 {
                    img.put_pixel(x0 + x, y0 + y, image::Luma([255]));
                }
            }
        }
        img
    }
}

/// One labelled brick in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// Truth: k for the k-th brick of `/gt/bricks` (1-based, the id `/gt/instances` paints);
    /// perception: the track id.
    pub instance_id: u64,
    /// Truth: the brick's name in the target spec; perception: `track-N`.
    pub name: String,
    pub object: DatasetObject,
    pub color: String,
    /// The model's pose in the camera's optical frame (model frame: see the module doc).
    pub camera_from_model: Isometry3<f64>,
    pub base_from_model: Isometry3<f64>,
    /// Held by the gripper at the frame's stamp.
    pub held: bool,
    /// The whole silhouette (rendered from the model at its pose), clipped to the image.
    pub mask: Mask,
    /// The pixels where the brick is what the camera sees.
    pub mask_visib: Mask,
    /// The silhouette projected without clipping to the image: (x, y, w, h), BOP's `bbox_obj`.
    pub bbox_obj: [i32; 4],
    /// Silhouette pixels inside the image with a depth measurement (BOP's `px_count_valid`).
    pub px_count_valid: u64,
    pub quality: LabelQuality,
}

impl Instance {
    /// BOP's `px_count_all`: silhouette pixels inside the image.
    pub fn px_count_all(&self) -> u64 {
        self.mask.area()
    }

    /// BOP's `px_count_visib`.
    pub fn px_count_visib(&self) -> u64 {
        self.mask_visib.area()
    }

    /// BOP's `visib_fract`: visible / all silhouette pixels (0 with no silhouette in view).
    pub fn visib_fract(&self) -> f64 {
        let all = self.px_count_all();
        if all == 0 {
            0.0
        } else {
            self.px_count_visib() as f64 / all as f64
        }
    }
}

/// One RGB-D frame with its labels.
#[derive(Debug, Clone, PartialEq)]
pub struct LabeledFrame {
    /// Index of the recording among the dataset's inputs (0-based; the BOP scene id less 1,
    /// the LeRobot episode index).
    pub recording: usize,
    /// Index of the RGB-D pair in the recording (0-based, all pairs counted).
    pub frame_index: u64,
    /// Colour stamp (ns).
    pub stamp_ns: i64,
    pub camera: PinholeCamera,
    /// The colour camera's optical frame in the robot base.
    pub base_from_camera: Isometry3<f64>,
    pub color: RgbImage,
    /// Depth registered to the colour image, millimetres, 0 where none.
    pub depth_mm: Gray16Image,
    pub instances: Vec<Instance>,
}

/// What the writers need to know of one recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingInfo {
    /// Index among the dataset's inputs (0-based).
    pub index: usize,
    pub path: std::path::PathBuf,
    pub run_id: String,
    pub robot: Option<String>,
    pub tier: Option<String>,
    /// The task in words, from the target spec (LeRobot's task text).
    pub task: String,
    pub labels: LabelSource,
}
