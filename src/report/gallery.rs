//! The failure gallery: one failure case (a row of replay's `failures` table) drawn as an image
//! in the manner of the reference work's Figure 5.3, read back from its recording.
//!
//! [`render_case`] opens the recording, chooses the pipeline as `replay` does
//! ([`choose_pipeline`]), takes the RGB-D frame nearest the case's evidence time, perceives that
//! one frame ([`perceive`]) and picks the detection of the case's brick (its colour and
//! footprint) nearest the gripper for a grasp label, else nearest its target. The image is a
//! crop of the colour frame around the brick (or, when perception did not see it, around its
//! target), scaled up, with the perceived pose's axes (x red, y green, z blue), the target's box
//! (yellow, dashed; the spec's pose in the assembly plate's frame, into the camera by TF) and a
//! band beneath stating the label and the measured value against its threshold. Overlays are
//! drawn with plotters in the shipped font; the PNG is encoded with `image`.

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Vector3};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::ingest::{IngestError, OpenOptions, Recording};
use crate::model::Catalog;
use crate::model::camera::PinholeCamera;
use crate::perception::command::choose_pipeline;
use crate::perception::debug::to_rgb;
use crate::perception::detection::{Detection, GripperRelation};
use crate::perception::frame::GeometricDetector;
use crate::perception::run::{Context, PerceiveOptions, PerceivedFrame, PerceptionError, perceive};
use crate::pipeline::{Pipeline, PipelineError};
use crate::progress::NoProgress;
use crate::replay::evidence::{GRASP_RADIUS_M, PLACE_RADIUS_M};
use crate::replay::realized::targets;
use crate::replay::run::recorded_spec;
use crate::replay::{Label, ReplayError};

/// The crop of the colour frame around the brick (px, before scaling).
pub const CROP_PX: [u32; 2] = [240, 180];
/// Each cropped pixel becomes a `SCALE` x `SCALE` block.
pub const SCALE: u32 = 2;
/// Height of the text band under the crop (px).
pub const BAND_PX: u32 = 44;
/// The nearest colour frame must lie within this of the evidence time (ns).
pub const MAX_FRAME_GAP_NS: i64 = 1_000_000_000;
/// A grasp label's brick is looked for this long before and after the evidence time (ns) …
pub const GRASP_WINDOW_NS: i64 = 1_000_000_000;
/// … any other label's this long after it (ns): the arm moves clear of the released brick.
pub const AFTER_WINDOW_NS: i64 = 5_000_000_000;
/// Length of the drawn pose axes (m).
const AXIS_M: f64 = 0.04;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");
const FONT_FAMILY: &str = "sans-serif";
const X_AXIS: RGBColor = RGBColor(255, 0, 0);
const Y_AXIS: RGBColor = RGBColor(0, 255, 0);
const Z_AXIS: RGBColor = RGBColor(0, 0, 255);
const TARGET: RGBColor = RGBColor(255, 255, 0);
const BAND: RGBColor = RGBColor(24, 24, 24);

/// One failure case: a row of the `failures` table and the recording it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct GalleryCase {
    pub recording: PathBuf,
    pub run_id: String,
    pub step: u32,
    pub brick: String,
    pub label: String,
    pub value: Option<f64>,
    pub threshold: Option<f64>,
    pub unit: String,
    pub evidence_time_ns: i64,
}

/// A rendered case.
#[derive(Debug, Clone, PartialEq)]
pub struct GalleryImage {
    pub png: Vec<u8>,
    pub width: u32,
    pub height: u32,
    pub caption: String,
}

/// The case an error is about, as its messages name it.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRef {
    pub step: u32,
    pub brick: String,
    pub evidence_time_ns: i64,
}

impl std::fmt::Display for CaseRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "step {}, brick {}, evidence time {} ns",
            self.step, self.brick, self.evidence_time_ns
        )
    }
}

/// Why a case could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum GalleryError {
    #[error("{error} (gallery case: {case})")]
    Open {
        case: CaseRef,
        error: Box<IngestError>,
    },
    #[error("{}: gallery case ({case}): {error}", path.display())]
    Pipeline {
        path: PathBuf,
        case: CaseRef,
        error: Box<PipelineError>,
    },
    #[error("{error} (gallery case: {case})")]
    Spec {
        case: CaseRef,
        error: Box<ReplayError>,
    },
    #[error("{error} (gallery case: {case})")]
    Perception {
        case: CaseRef,
        error: Box<PerceptionError>,
    },
    #[error("{}: gallery case ({case}): the brick is not in the target spec", path.display())]
    UnknownBrick { path: PathBuf, case: CaseRef },
    #[error(
        "{}: gallery case ({case}): no colour frame within {} s of it (frames from {first_ns} to {last_ns} ns)",
        path.display(), MAX_FRAME_GAP_NS / 1_000_000_000
    )]
    OutsideRecording {
        path: PathBuf,
        case: CaseRef,
        first_ns: i64,
        last_ns: i64,
    },
    #[error("{}: gallery case ({case}): the colour frame at {frame_ns} ns is not an RGB image", path.display())]
    NotColour {
        path: PathBuf,
        case: CaseRef,
        frame_ns: i64,
    },
    #[error("{}: gallery case ({case}): cannot draw the overlay: {reason}", path.display())]
    Draw {
        path: PathBuf,
        case: CaseRef,
        reason: String,
    },
    #[error("{}: gallery case ({case}): cannot encode the PNG: {error}", path.display())]
    Encode {
        path: PathBuf,
        case: CaseRef,
        error: Box<image::ImageError>,
    },
}

impl GalleryCase {
    fn case_ref(&self) -> CaseRef {
        CaseRef {
            step: self.step,
            brick: self.brick.clone(),
            evidence_time_ns: self.evidence_time_ns,
        }
    }

    /// Whether the label is about the grasp (the brick is at the gripper, not at its target).
    fn at_gripper(&self) -> bool {
        matches!(
            Label::from_name(&self.label),
            Some(
                Label::MissedGrasp
                    | Label::OffCenterClosure
                    | Label::HighGraspPoint
                    | Label::GraspSlip
                    | Label::PerceptionError
            )
        )
    }

    /// `small_part_tilt  tilt 7.9° > 2.5°`: the label and the value against its threshold.
    fn measurement(&self) -> String {
        let unit = match self.unit.as_str() {
            "deg" => "°".to_string(),
            "" => String::new(),
            u => format!(" {u}"),
        };
        let quantity = quantity(&self.label).map_or(String::new(), |q| format!("{q} "));
        match (self.value, self.threshold) {
            (Some(v), Some(t)) => {
                let sign = if v > t {
                    ">"
                } else if v < t {
                    "<"
                } else {
                    "="
                };
                format!("{}  {quantity}{v:.1}{unit} {sign} {t:.1}{unit}", self.label)
            }
            (Some(v), None) => format!("{}  {quantity}{v:.1}{unit}", self.label),
            _ => self.label.clone(),
        }
    }
}

/// What a label's value measures.
fn quantity(label: &str) -> Option<&'static str> {
    Some(match Label::from_name(label)? {
        Label::SmallPartTilt => "tilt",
        Label::IncompleteInsertion => "seat gap",
        Label::OffCenterClosure => "offset",
        Label::HighGraspPoint => "grasp height",
        Label::InaccurateStack => "offset",
        Label::GraspSlip => "slip",
        Label::MissedGrasp => "closed to",
        Label::PerceptionError => "clearance",
        Label::PressInstability => "knocked",
        Label::Timeout => "idle",
        _ => return None,
    })
}

/// What is drawn: poses in the camera's optical frame, and the brick's box size.
struct Overlay {
    camera: PinholeCamera,
    perceived: Option<Isometry3<f64>>,
    target: Option<Isometry3<f64>>,
    gripper: Option<Isometry3<f64>>,
    box_m: Option<[f64; 3]>,
}

/// Draws `case` (see the module doc). `pipeline` is replay's `--pipeline` file, if it had one.
pub fn render_case(
    case: &GalleryCase,
    catalog: &Catalog,
    pipeline: Option<&Path>,
) -> Result<GalleryImage, GalleryError> {
    let at = case.case_ref();
    let rec = crate::ingest::open(&case.recording, &OpenOptions::default()).map_err(|error| {
        GalleryError::Open {
            case: at.clone(),
            error: Box::new(error),
        }
    })?;
    let (pipeline, _) =
        choose_pipeline(&rec, pipeline, &[]).map_err(|error| GalleryError::Pipeline {
            path: case.recording.clone(),
            case: at.clone(),
            error: Box::new(error),
        })?;
    let spec = recorded_spec(&rec, catalog).map_err(|error| GalleryError::Spec {
        case: at.clone(),
        error: Box::new(error),
    })?;
    let target_in_plate = targets(&spec)
        .into_iter()
        .find(|t| t.name == case.brick)
        .ok_or_else(|| GalleryError::UnknownBrick {
            path: case.recording.clone(),
            case: at.clone(),
        })?;
    let perception = |error| GalleryError::Perception {
        case: at.clone(),
        error: Box::new(error),
    };
    let ctx = Context::new(&rec, &pipeline).map_err(perception)?;
    let scan = Scan {
        case,
        catalog,
        target_in_base: assembly_plate(&ctx, &pipeline) * target_in_plate.pose,
        color: &target_in_plate.color,
        brick_type: &target_in_plate.brick_type,
        box_m: box_size(catalog, &target_in_plate.brick_type),
    };
    let (sight, view) = scan.best_view(&ctx, &pipeline).map_err(|e| match e {
        Nearest::Outside { first_ns, last_ns } => GalleryError::OutsideRecording {
            path: case.recording.clone(),
            case: at.clone(),
            first_ns,
            last_ns,
        },
        Nearest::Perception(error) => perception(error),
    })?;
    let Some(color) = view.color else {
        return Err(GalleryError::NotColour {
            path: case.recording.clone(),
            case: at,
            frame_ns: view.stamp_ns,
        });
    };
    let caption = caption(case, &rec, view.stamp_ns, sight);
    draw(case, &color, &view.overlay).map(|(png, width, height)| GalleryImage {
        png,
        width,
        height,
        caption,
    })
}

/// How well a frame shows the case's brick (better first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Sight {
    /// A whole view, clear of the gripper (for a grasp label: any view at the gripper).
    Clear,
    /// A partial view, or one the gripper hides in part.
    Partly,
    /// Not perceived.
    Not,
}

/// A frame a case may be drawn from.
struct View {
    stamp_ns: i64,
    overlay: Overlay,
    color: Option<RgbImage>,
}

/// Why no frame was perceived.
enum Nearest {
    Outside { first_ns: i64, last_ns: i64 },
    Perception(PerceptionError),
}

/// Ends the scan of the window early: a clear view at or after the evidence time was found.
enum Stop {
    Found,
    Perception(PerceptionError),
}

impl From<PerceptionError> for Stop {
    fn from(e: PerceptionError) -> Self {
        Stop::Perception(e)
    }
}

impl From<crate::sync::SyncError> for Stop {
    fn from(e: crate::sync::SyncError) -> Self {
        Stop::Perception(e.into())
    }
}

/// What a case's brick is looked for as.
struct Scan<'a> {
    case: &'a GalleryCase,
    catalog: &'a Catalog,
    target_in_base: Isometry3<f64>,
    color: &'a str,
    brick_type: &'a str,
    box_m: Option<[f64; 3]>,
}

impl Scan<'_> {
    /// Where the brick is looked for, from the evidence time (ns): about the closure for a grasp
    /// label; otherwise after it, as the arm moves clear of the released brick.
    fn window_ns(&self) -> (i64, i64) {
        if self.case.at_gripper() {
            (-GRASP_WINDOW_NS, GRASP_WINDOW_NS)
        } else {
            (0, AFTER_WINDOW_NS)
        }
    }

    /// The frame of the window that shows the brick best, nearest the evidence time among
    /// equals; the frame nearest the evidence time when none shows it.
    fn best_view(&self, ctx: &Context<'_>, pipeline: &Pipeline) -> Result<(Sight, View), Nearest> {
        let t = self.case.evidence_time_ns;
        let stamps: Vec<i64> = ctx.rgbd.pairs().iter().map(|p| p.color.stamp_ns).collect();
        let nearest = stamps.iter().map(|s| s.abs_diff(t)).min();
        if nearest.is_none_or(|d| d > MAX_FRAME_GAP_NS.unsigned_abs()) {
            return Err(Nearest::Outside {
                first_ns: stamps.iter().copied().min().unwrap_or(0),
                last_ns: stamps.iter().copied().max().unwrap_or(0),
            });
        }
        let (before, after) = self.window_ns();
        let options = PerceiveOptions {
            start_ns: Some(t.saturating_add(before)),
            end_ns: Some(t.saturating_add(after)),
            batch: 4,
            ..PerceiveOptions::default()
        };
        let detector = GeometricDetector::new(self.catalog, &pipeline.perception);
        let mut best: Option<((Sight, u64), View)> = None;
        let scanned = perceive::<Stop>(ctx, &detector, &options, &NoProgress, |frame, pixels| {
            let (sight, overlay) = self.overlay(&frame);
            let rank = (sight, frame.stamp_ns.abs_diff(t));
            if best.as_ref().is_none_or(|(r, _)| rank < *r) {
                let view = View {
                    stamp_ns: frame.stamp_ns,
                    overlay,
                    color: to_rgb(&pixels.color),
                };
                best = Some((rank, view));
            }
            if sight == Sight::Clear && frame.stamp_ns >= t {
                return Err(Stop::Found);
            }
            Ok(())
        });
        let first_skip = match scanned {
            Ok(summary) => summary.first_skip,
            Err(Stop::Found) => None,
            Err(Stop::Perception(e)) => return Err(Nearest::Perception(e)),
        };
        match (best, first_skip) {
            (Some(((sight, _), view)), _) => Ok((sight, view)),
            (None, Some(error)) => Err(Nearest::Perception(error)),
            (None, None) => Err(Nearest::Outside {
                first_ns: t.saturating_add(before),
                last_ns: t.saturating_add(after),
            }),
        }
    }

    /// What `frame` shows of the brick, and the overlay to draw on it.
    fn overlay(&self, frame: &PerceivedFrame) -> (Sight, Overlay) {
        let camera_from_base = frame.base_from_camera.map(|b| b.inverse());
        let target = camera_from_base.map(|c| c * self.target_in_base);
        let gripper = camera_from_base.zip(frame.tcp_in_base).map(|(c, t)| c * t);
        let at_gripper = self.case.at_gripper();
        let (reference, radius_m) = if at_gripper {
            (gripper, GRASP_RADIUS_M)
        } else {
            (target, PLACE_RADIUS_M)
        };
        let brick = chosen_detection(
            &frame.detections,
            self.catalog,
            self.color,
            self.brick_type,
            reference.map(|r| (r, radius_m)),
        );
        let sight = match brick {
            None => Sight::Not,
            Some(d) if at_gripper || (!d.partial && d.gripper == GripperRelation::Free) => {
                Sight::Clear
            }
            Some(_) => Sight::Partly,
        };
        let overlay = Overlay {
            camera: frame.camera,
            perceived: brick.map(|d| d.camera_pose),
            target,
            gripper,
            box_m: self.box_m,
        };
        (sight, overlay)
    }
}

/// `base_from_assembly_plate` from the plates TF gave, else identity (replay's choice).
fn assembly_plate(ctx: &Context<'_>, pipeline: &Pipeline) -> Isometry3<f64> {
    ctx.plates()
        .iter()
        .find(|(name, _)| *name == pipeline.frames.assembly_plate)
        .map_or_else(Isometry3::identity, |(_, p)| *p)
}

/// The studs of a type, long side first (perception names one footprint either way).
fn footprint_class(catalog: &Catalog, type_name: &str) -> Option<[u32; 2]> {
    let [a, b] = catalog.get(type_name)?.studs;
    Some([a.max(b), a.min(b)])
}

/// The case's brick among `detections`: its colour and footprint (a partial view, whose type
/// is unknown, by colour alone) nearest `reference` (camera frame) and within its radius (m);
/// without a reference, the best scored.
fn chosen_detection<'d>(
    detections: &'d [Detection],
    catalog: &Catalog,
    color: &str,
    type_name: &str,
    reference: Option<(Isometry3<f64>, f64)>,
) -> Option<&'d Detection> {
    let class = footprint_class(catalog, type_name);
    let candidates = detections.iter().filter(|d| {
        d.color == color && (d.partial || footprint_class(catalog, &d.brick_type) == class)
    });
    match reference {
        Some((r, radius_m)) => {
            let distance =
                |d: &Detection| (d.camera_pose.translation.vector - r.translation.vector).norm();
            candidates
                .filter(|d| distance(d) <= radius_m)
                .min_by(|a, b| distance(a).total_cmp(&distance(b)))
        }
        None => candidates.max_by(|a, b| a.score.total_cmp(&b.score)),
    }
}

/// Sides of a type's box (m): studs times the pitch, and its height.
fn box_size(catalog: &Catalog, type_name: &str) -> Option<[f64; 3]> {
    let t = catalog.get(type_name)?;
    Some([
        f64::from(t.studs[0]) * catalog.stud_pitch_m,
        f64::from(t.studs[1]) * catalog.stud_pitch_m,
        t.height_m,
    ])
}

/// The caption: run, step, brick, the measurement, the frame's time and what is drawn.
fn caption(case: &GalleryCase, rec: &Recording, frame_ns: i64, sight: Sight) -> String {
    let run: String = case.run_id.chars().take(12).collect();
    let t_s = (frame_ns - rec.start_ns().unwrap_or(frame_ns)) as f64 / 1e9;
    let after_s = (frame_ns - case.evidence_time_ns) as f64 / 1e9;
    let view = match sight {
        Sight::Clear => "perceived pose: axes x red, y green, z blue; target: yellow box",
        Sight::Partly => {
            "perceived pose (a partial view): axes x red, y green, z blue; target: yellow box"
        }
        Sight::Not => "the brick was not perceived near it: the crop shows its target (yellow box)",
    };
    format!(
        "run {run} step {} ({}): {} — frame at {t_s:.2} s ({after_s:+.2} s from the evidence); {view}",
        case.step,
        case.brick,
        case.measurement()
    )
}

/// A point of `pose`'s body frame in pixels, `None` behind the camera.
fn project(camera: &PinholeCamera, pose: &Isometry3<f64>, p: Vector3<f64>) -> Option<[f64; 2]> {
    let q = pose * Point3::from(p);
    camera.project([q.x, q.y, q.z])
}

/// The crop's top-left corner: `CROP_PX` centred on `centre`, clamped to the image.
fn crop_origin(image: [u32; 2], crop: [u32; 2], centre: [f64; 2]) -> [u32; 2] {
    let axis = |k: usize| {
        let max = f64::from(image[k] - crop[k]);
        (centre[k] - f64::from(crop[k]) / 2.0)
            .round()
            .clamp(0.0, max) as u32
    };
    [axis(0), axis(1)]
}

/// The crop, scaled, with the overlay and the band; PNG bytes and size.
fn draw(
    case: &GalleryCase,
    color: &RgbImage,
    overlay: &Overlay,
) -> Result<(Vec<u8>, u32, u32), GalleryError> {
    let (mut img, origin) = scaled_crop(color, overlay);
    let lines = segments(overlay, origin, img.dimensions());
    let band = [
        case.measurement(),
        format!(
            "step {} · {} · {}",
            case.step,
            case.brick,
            if overlay.perceived.is_some() {
                "perceived"
            } else {
                "not perceived"
            }
        ),
    ];
    paint(&mut img, &lines, &band).map_err(|reason| GalleryError::Draw {
        path: case.recording.clone(),
        case: case.case_ref(),
        reason,
    })?;
    let (width, height) = img.dimensions();
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|error| GalleryError::Encode {
            path: case.recording.clone(),
            case: case.case_ref(),
            error: Box::new(error),
        })?;
    Ok((png, width, height))
}

/// The crop of `color` around the brick (else its target, the gripper, the image's centre),
/// each pixel a `SCALE` x `SCALE` block, with the empty band beneath; and the crop's origin
/// (px of `color`).
fn scaled_crop(color: &RgbImage, overlay: &Overlay) -> (RgbImage, [u32; 2]) {
    let (cw, ch) = color.dimensions();
    let centre = [overlay.perceived, overlay.target, overlay.gripper]
        .into_iter()
        .flatten()
        .find_map(|p| project(&overlay.camera, &p, Vector3::zeros()))
        .unwrap_or([f64::from(cw) / 2.0, f64::from(ch) / 2.0]);
    let crop = [CROP_PX[0].min(cw), CROP_PX[1].min(ch)];
    let origin = crop_origin([cw, ch], crop, centre);
    let (w, h) = (crop[0] * SCALE, crop[1] * SCALE);
    let mut img = RgbImage::from_pixel(w, h + BAND_PX, Rgb([BAND.0, BAND.1, BAND.2]));
    for y in 0..h {
        for x in 0..w {
            let p = color.get_pixel(origin[0] + x / SCALE, origin[1] + y / SCALE);
            img.put_pixel(x, y, *p);
        }
    }
    (img, origin)
}

/// A line of the overlay in the scaled crop's pixels.
struct Segment {
    from: (i32, i32),
    to: (i32, i32),
    color: RGBColor,
    dashed: bool,
}

/// The overlay's lines: the target's box edges (dashed) and the perceived pose's axes, in the
/// pixels of a scaled crop at `origin` of `size`; a line with an end far off the crop (or
/// behind the camera) is left out.
fn segments(overlay: &Overlay, origin: [u32; 2], size: (u32, u32)) -> Vec<Segment> {
    let cam = &overlay.camera;
    let s = f64::from(SCALE);
    let to_px = |uv: [f64; 2]| {
        let x = (uv[0] - f64::from(origin[0]) + 0.5) * s;
        let y = (uv[1] - f64::from(origin[1]) + 0.5) * s;
        let near = x.abs() < 4.0 * f64::from(size.0) && y.abs() < 4.0 * f64::from(size.1);
        near.then_some((x.round() as i32, y.round() as i32))
    };
    let line = |pose: &Isometry3<f64>, a: Vector3<f64>, b: Vector3<f64>, color, dashed| {
        let from = to_px(project(cam, pose, a)?)?;
        let to = to_px(project(cam, pose, b)?)?;
        Some(Segment {
            from,
            to,
            color,
            dashed,
        })
    };
    let mut out = Vec::new();
    if let (Some(t), Some(size_m)) = (overlay.target, overlay.box_m) {
        out.extend(
            box_edges(size_m)
                .into_iter()
                .filter_map(|(a, b)| line(&t, a, b, TARGET, true)),
        );
    }
    if let Some(p) = overlay.perceived {
        for (k, c) in [X_AXIS, Y_AXIS, Z_AXIS].into_iter().enumerate() {
            let mut end = Vector3::zeros();
            end[k] = AXIS_M;
            out.extend(line(&p, Vector3::zeros(), end, c, false));
        }
    }
    out
}

/// Draws `lines` on the crop of `img` and the two lines of `band` in its band (plotters, in
/// the shipped font).
fn paint(img: &mut RgbImage, lines: &[Segment], band: &[String; 2]) -> Result<(), String> {
    let (w, h) = img.dimensions();
    let crop_h = h.saturating_sub(BAND_PX);
    register_font();
    let backend = BitMapBackend::<plotters::backend::RGBPixel>::with_buffer_and_format(img, (w, h))
        .map_err(|e| e.to_string())?;
    let root = backend.into_drawing_area();
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    for l in lines {
        let points = vec![l.from, l.to];
        if l.dashed {
            root.draw(&DashedPathElement::new(
                points,
                6,
                4,
                l.color.stroke_width(2),
            ))
            .map_err(err)?;
        } else {
            root.draw(&PathElement::new(points, l.color.stroke_width(3)))
                .map_err(err)?;
        }
    }
    let area = root.clone().shrink((0, crop_h), (w, BAND_PX));
    area.fill(&BAND).map_err(err)?;
    let big = (FONT_FAMILY, 17).into_font().color(&WHITE);
    let small = (FONT_FAMILY, 13)
        .into_font()
        .color(&RGBColor(200, 200, 200));
    area.draw(&Text::new(band[0].as_str(), (8, 4), big))
        .map_err(err)?;
    area.draw(&Text::new(band[1].as_str(), (8, 25), small))
        .map_err(err)?;
    root.present().map_err(err)
}

/// The twelve edges of a box of `size` centred on its body frame's origin.
fn box_edges(size: [f64; 3]) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let h = Vector3::new(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
    let corner = |i: usize| {
        Vector3::new(
            if i & 1 == 0 { -h.x } else { h.x },
            if i & 2 == 0 { -h.y } else { h.y },
            if i & 4 == 0 { -h.z } else { h.z },
        )
    };
    let mut edges = Vec::with_capacity(12);
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                edges.push((corner(i), corner(i | bit)));
            }
        }
    }
    edges
}

/// Registers the shipped font as plotters' `sans-serif` (once per process).
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is shipped with the crate and parsed by the tests: it cannot be invalid.
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT);
    });
}
