//! Masks from models: the amodal silhouette of a brick model at a pose (drawn by synth's own
//! tessellation and z-buffer rasteriser, [`crate::synth::render`], into a window the size of
//! the brick's projection, so a frame's bricks cost what their pixels cost), and the visible
//! part of each brick — from the simulator's instance image where there is truth
//! ([`visible_from_instances`]), from the measured depth where there is none
//! ([`visible_from_depth`]).

use nalgebra::{Isometry3, Point3, Vector3};

use super::frame::{DatasetObject, Mask};
use crate::model::camera::PinholeCamera;
use crate::msg::image::Gray16Image;
use crate::synth::render::mesh::{MeshSink, Triangle};
use crate::synth::render::raster::{Framebuffer, NEAR_M, View, draw_triangles};
use crate::synth::scene::{BrickView, STUD_HEIGHT_M};

/// The colour the silhouette is drawn with (never seen: only coverage and depth are kept).
const SILHOUETTE_RGB: [u8; 3] = [255, 255, 255];

/// A measured depth within this of the model's surface agrees with it (m): a RealSense D435's
/// depth error at 0.5–1 m is a few millimetres, a stud is 4.6 mm high.
pub const DEPTH_AGREEMENT_M: f32 = 0.008;

/// A brick's silhouette in one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Silhouette {
    /// The pixels the model covers, clipped to the image.
    pub mask: Mask,
    /// The model's optical z (m) over the mask's window, row-major; infinite where uncovered.
    pub depth_m: Vec<f32>,
    /// The projection's box without clipping (x, y, w, h; BOP's `bbox_obj`).
    pub bbox_obj: [i32; 4],
}

/// The triangles of `object`'s model (body box and studs, as synth renders a brick) in the
/// camera's optical frame.
pub fn model_triangles(
    object: &DatasetObject,
    camera_from_model: &Isometry3<f64>,
) -> Vec<Triangle> {
    let brick = BrickView {
        studs: object.studs,
        stud_pitch_m: object.size_m[0] / f64::from(object.studs[0].max(1)),
        height_m: object.size_m[2],
        rgb: SILHOUETTE_RGB,
        base_from_body: Isometry3::identity(),
    };
    let mut out = Vec::new();
    MeshSink {
        out: &mut out,
        optical_from_base: *camera_from_model,
        instance: 1,
    }
    .push_brick(&brick);
    out
}

/// The corners of the model's bounding box (studs included), model frame.
fn model_corners(object: &DatasetObject) -> [Point3<f64>; 8] {
    let h = [
        object.size_m[0] / 2.0,
        object.size_m[1] / 2.0,
        object.size_m[2] / 2.0,
    ];
    let top = h[2] + STUD_HEIGHT_M;
    let mut out = [Point3::origin(); 8];
    for (i, c) in out.iter_mut().enumerate() {
        let x = if i & 1 == 0 { -h[0] } else { h[0] };
        let y = if i & 2 == 0 { -h[1] } else { h[1] };
        let z = if i & 4 == 0 { -h[2] } else { top };
        *c = Point3::new(x, y, z);
    }
    out
}

/// The pixel box (x0, y0, x1, y1 inclusive, unclipped) of the model's bounding box corners;
/// `None` when a corner lies behind the near plane (a brick touching the lens is no label).
fn projected_box(
    object: &DatasetObject,
    camera_from_model: &Isometry3<f64>,
    camera: &PinholeCamera,
) -> Option<[i32; 4]> {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for c in model_corners(object) {
        let p: Vector3<f64> = (camera_from_model * c).coords;
        if !p.iter().all(|v| v.is_finite()) || p.z <= f64::from(NEAR_M) {
            return None;
        }
        let u = camera.fx * p.x / p.z + camera.cx;
        let v = camera.fy * p.y / p.z + camera.cy;
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    let clamp = |x: f64| x.clamp(-1e6, 1e6) as i32;
    Some([
        clamp(lo[0].floor()),
        clamp(lo[1].floor()),
        clamp(hi[0].ceil()),
        clamp(hi[1].ceil()),
    ])
}

/// BOP's `bbox_obj` (x, y, w, h, unclipped): the box of the silhouette's pixels, on a side where
/// the image cuts the silhouette the last pixel centre (at integer coordinates, as the
/// rasteriser samples them) within the projection of the mesh's vertices (at most a pixel
/// beyond what a larger image would show). The bounding-box corners would overshoot it by
/// the studs' inset, 4 px at 320x240. `None` for an empty mask.
fn silhouette_box(mask: &Mask, triangles: &[Triangle], camera: &PinholeCamera) -> Option<[i32; 4]> {
    let [mx, my, mw, mh] = mask.bbox()?.map(|v| v as i32);
    let (mut x0, mut y0, mut x1, mut y1) = (mx, my, mx + mw - 1, my + mh - 1);
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in triangles.iter().flat_map(|t| &t.p) {
        let (x, y, z) = (f64::from(p.x), f64::from(p.y), f64::from(p.z));
        let u = camera.fx * x / z + camera.cx;
        let v = camera.fy * y / z + camera.cy;
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    let clamp = |x: f64| x.clamp(-1e6, 1e6) as i32;
    let (w, h) = (camera.width as i32, camera.height as i32);
    if x0 == 0 {
        x0 = x0.min(clamp(lo[0].ceil()));
    }
    if y0 == 0 {
        y0 = y0.min(clamp(lo[1].ceil()));
    }
    if x1 == w - 1 {
        x1 = x1.max(clamp(hi[0].floor()));
    }
    if y1 == h - 1 {
        y1 = y1.max(clamp(hi[1].floor()));
    }
    Some([x0, y0, x1 - x0 + 1, y1 - y0 + 1])
}

/// The silhouette of `object` at `camera_from_model` in `camera`'s image; `None` when it
/// covers no pixel of the image or lies (partly) behind the camera.
pub fn silhouette(
    object: &DatasetObject,
    camera_from_model: &Isometry3<f64>,
    camera: &PinholeCamera,
) -> Option<Silhouette> {
    let [x0, y0, x1, y1] = projected_box(object, camera_from_model, camera)?;
    let (w, h) = (camera.width as i32, camera.height as i32);
    let (cx0, cy0) = (x0.max(0), y0.max(0));
    let (cx1, cy1) = (x1.min(w - 1), y1.min(h - 1));
    if cx0 > cx1 || cy0 > cy1 {
        return None;
    }
    let window = [
        cx0 as u32,
        cy0 as u32,
        (cx1 - cx0 + 1) as u32,
        (cy1 - cy0 + 1) as u32,
    ];
    let mut fb = Framebuffer::new(window[2] as usize, window[3] as usize, [0, 0, 0]);
    let view = View {
        fx: camera.fx as f32,
        fy: camera.fy as f32,
        cx: (camera.cx - f64::from(cx0)) as f32,
        cy: (camera.cy - f64::from(cy0)) as f32,
        light: Vector3::new(0.0, 0.0, -1.0),
        specular: false,
    };
    let triangles = model_triangles(object, camera_from_model);
    draw_triangles(&mut fb, &triangles, &view);
    let mut mask = Mask::blank([camera.width, camera.height], window)?;
    for (bit, id) in mask.bits.iter_mut().zip(&fb.instance) {
        *bit = u8::from(*id != 0);
    }
    let bbox_obj = silhouette_box(&mask, &triangles, camera).unwrap_or([x0, y0, 0, 0]);
    if mask.area() == 0 {
        return None;
    }
    Some(Silhouette {
        mask,
        depth_m: fb.depth_m,
        bbox_obj,
    })
}

/// A window covering both `a` and `b` (each x, y, w, h; an empty one is ignored).
fn union_window(a: [u32; 4], b: [u32; 4]) -> [u32; 4] {
    if a[2] == 0 || a[3] == 0 {
        return b;
    }
    if b[2] == 0 || b[3] == 0 {
        return a;
    }
    let x0 = a[0].min(b[0]);
    let y0 = a[1].min(b[1]);
    let x1 = (a[0] + a[2]).max(b[0] + b[2]);
    let y1 = (a[1] + a[3]).max(b[1] + b[3]);
    [x0, y0, x1 - x0, y1 - y0]
}

/// `mask` re-laid over `window` (which must cover it).
fn widen(mask: &Mask, window: [u32; 4]) -> Mask {
    if mask.window == window {
        return mask.clone();
    }
    let mut out = Mask::blank(mask.image_size, window).unwrap_or_else(|| mask.clone());
    let [x0, y0, w, h] = mask.window;
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            if mask.get(x, y) {
                out.set(x, y);
            }
        }
    }
    out
}

/// The box (x, y, w, h) of the pixels of each id 1..=count in `instances` (zero-sized where an
/// id paints no pixel).
pub fn instance_windows(instances: &Gray16Image, count: usize) -> Vec<[u32; 4]> {
    let mut lo = vec![[u32::MAX; 2]; count];
    let mut hi = vec![[0u32; 2]; count];
    let w = instances.width();
    for (i, &id) in instances.as_raw().iter().enumerate() {
        let k = usize::from(id);
        if k == 0 || k > count {
            continue;
        }
        let (x, y) = (i as u32 % w, i as u32 / w);
        let (l, h) = (&mut lo[k - 1], &mut hi[k - 1]);
        *l = [l[0].min(x), l[1].min(y)];
        *h = [h[0].max(x), h[1].max(y)];
    }
    lo.iter()
        .zip(&hi)
        .map(|(l, h)| {
            if l[0] == u32::MAX {
                [0, 0, 0, 0]
            } else {
                [l[0], l[1], h[0] - l[0] + 1, h[1] - l[1] + 1]
            }
        })
        .collect()
}

/// The truth's masks of instance `id`: the visible pixels are those `/gt/instances` paints
/// with `id` (exact); the amodal mask is the model's silhouette with the visible pixels added
/// (a visible pixel is part of the silhouette whatever a pixel's rounding at the rim says).
/// Both share one window; `visible_window` is the box of the id's pixels.
pub fn visible_from_instances(
    silhouette: Option<&Silhouette>,
    instances: &Gray16Image,
    id: u16,
    visible_window: [u32; 4],
) -> (Mask, Mask) {
    let size = [instances.width(), instances.height()];
    let amodal_window = silhouette.map_or([0, 0, 0, 0], |s| s.mask.window);
    let window = union_window(amodal_window, visible_window);
    let mut amodal = match silhouette {
        Some(s) => widen(&s.mask, window),
        None => Mask::blank(size, window).unwrap_or_else(|| Mask::empty(size)),
    };
    let mut visible = Mask::blank(size, window).unwrap_or_else(|| Mask::empty(size));
    let [x0, y0, w, h] = visible_window;
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            if instances.get_pixel(x, y).0[0] == id {
                visible.set(x, y);
                amodal.set(x, y);
            }
        }
    }
    (amodal, visible)
}

/// The nearest model surface over the whole image of every silhouette (infinite where none).
pub fn nearest_model_depth(silhouettes: &[&Silhouette], size: [u32; 2]) -> Vec<f32> {
    let mut near = vec![f32::INFINITY; size[0] as usize * size[1] as usize];
    for s in silhouettes {
        let [x0, y0, w, _] = s.mask.window;
        for (i, &z) in s.depth_m.iter().enumerate() {
            let (x, y) = (x0 + i as u32 % w, y0 + i as u32 / w);
            let j = (y * size[0] + x) as usize;
            if z < near[j] {
                near[j] = z;
            }
        }
    }
    near
}

/// What the measured depth says of one estimated silhouette.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthVisibility {
    /// Pixels where this model is the nearest estimated surface and the measured depth agrees
    /// with it within [`DEPTH_AGREEMENT_M`].
    pub visible: Mask,
    /// Silhouette pixels with a depth measurement (BOP's `px_count_valid`).
    pub valid: u64,
    /// Of the silhouette pixels where this model is the nearest surface and depth is measured,
    /// the share that agree rather than see through it (the measurement farther than the model:
    /// the pose is wrong there). Pixels where something nearer is measured (the gripper, a
    /// hand) are occlusions and count for neither. 0 when there is no such pixel.
    pub agreement: f64,
}

/// The visible part of an estimated silhouette from the measured depth (mm, 0 none) and the
/// nearest estimated surface of all bricks of the frame.
pub fn visible_from_depth(
    s: &Silhouette,
    depth_mm: &Gray16Image,
    nearest: &[f32],
) -> DepthVisibility {
    let mut visible = s.mask.clone();
    visible.bits.iter_mut().for_each(|b| *b = 0);
    let [x0, y0, w, _] = s.mask.window;
    let iw = depth_mm.width();
    let (mut valid, mut agree, mut through) = (0u64, 0u64, 0u64);
    for (i, (&covered, &z)) in s.mask.bits.iter().zip(&s.depth_m).enumerate() {
        if covered == 0 {
            continue;
        }
        let (x, y) = (x0 + i as u32 % w, y0 + i as u32 / w);
        let measured_mm = depth_mm.as_raw()[(y * iw + x) as usize];
        if measured_mm == 0 {
            continue;
        }
        valid += 1;
        if z > nearest[(y * iw + x) as usize] + 1e-4 {
            continue;
        }
        let measured = f32::from(measured_mm) * 1e-3;
        if (measured - z).abs() <= DEPTH_AGREEMENT_M {
            agree += 1;
            visible.bits[i] = 1;
        } else if measured > z {
            through += 1;
        }
    }
    DepthVisibility {
        visible,
        valid,
        agreement: if agree + through == 0 {
            0.0
        } else {
            agree as f64 / (agree + through) as f64
        },
    }
}

/// Silhouette pixels with a depth measurement.
pub fn valid_depth_pixels(mask: &Mask, depth_mm: &Gray16Image) -> u64 {
    let [x0, y0, w, h] = mask.window;
    let mut n = 0;
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            if mask.get(x, y) && depth_mm.get_pixel(x, y).0[0] != 0 {
                n += 1;
            }
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::frame::objects;
    use crate::model::Catalog;
    use crate::model::pose::rot_x;

    fn camera() -> PinholeCamera {
        PinholeCamera::new(320, 240, [300.0, 300.0], [160.0, 120.0]).unwrap()
    }

    fn brick_2x2() -> DatasetObject {
        objects(Catalog::embedded())
            .into_iter()
            .find(|o| o.studs == [2, 2])
            .unwrap()
    }

    /// A brick seen from straight above (camera z down onto its studs) at 0.5 m.
    fn from_above(x_m: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            nalgebra::Translation3::new(x_m, 0.0, 0.5),
            rot_x(std::f64::consts::PI),
        )
    }

    #[test]
    fn a_brick_from_above_covers_its_footprint() {
        let s = silhouette(&brick_2x2(), &from_above(0.0), &camera()).unwrap();
        // The top of the studs is 0.5 - 9.6 - 4.6 mm away; the body's top face 32 mm square
        // at 0.4904 m covers (300 * 0.032 / 0.4904)^2 ≈ 383 px; the body's bottom edge is
        // hidden behind its top: the silhouette is the top face.
        let side = 300.0 * 0.032 / (0.5 - 0.0096);
        let area = s.mask.area() as f64;
        assert!(
            (area - side * side).abs() < 4.0 * side,
            "area {area} vs {}",
            side * side
        );
        let nearest = s.depth_m.iter().cloned().fold(f32::INFINITY, f32::min);
        assert!(
            (nearest - (0.5 - 0.0096 - 0.0046) as f32).abs() < 1e-4,
            "{nearest}"
        );
        let [x, y, w, h] = s.mask.bbox().unwrap();
        assert!((f64::from(x) + f64::from(w) / 2.0 - 160.0).abs() <= 1.0);
        assert!((f64::from(y) + f64::from(h) / 2.0 - 120.0).abs() <= 1.0);
    }

    #[test]
    fn a_brick_outside_the_image_has_no_silhouette() {
        assert!(silhouette(&brick_2x2(), &from_above(2.0), &camera()).is_none());
        let behind = Isometry3::translation(0.0, 0.0, -0.5);
        assert!(silhouette(&brick_2x2(), &behind, &camera()).is_none());
    }

    #[test]
    fn bbox_obj_is_the_silhouettes_own_box_where_it_is_not_clipped() {
        let turned = from_above(0.01) * Isometry3::rotation(Vector3::new(0.3, -0.2, 0.7));
        for pose in [from_above(0.0), turned] {
            let s = silhouette(&brick_2x2(), &pose, &camera()).unwrap();
            let m = s.mask.bbox().unwrap().map(|v| v as i32);
            assert_eq!(s.bbox_obj, m, "{pose:?}");
        }
    }

    #[test]
    fn a_brick_at_the_border_is_clipped_but_its_box_is_not() {
        let x = 160.0 / 300.0 * 0.49;
        let s = silhouette(&brick_2x2(), &from_above(x), &camera()).unwrap();
        let [bx, _, bw, _] = s.bbox_obj;
        assert!(bx + bw > 320, "{:?}", s.bbox_obj);
        let [mx, _, mw, _] = s.mask.bbox().unwrap();
        assert_eq!(mx + mw, 320);
    }

    #[test]
    fn depth_decides_what_is_visible() {
        let cam = camera();
        let s = silhouette(&brick_2x2(), &from_above(0.0), &cam).unwrap();
        let nearest = nearest_model_depth(&[&s], [320, 240]);
        // Measured depth equal to the model where x < 160, a nearer occluder at x >= 160.
        let depth = Gray16Image::from_fn(320, 240, |x, y| {
            let z = nearest[(y * 320 + x) as usize];
            if !z.is_finite() {
                image::Luma([0])
            } else if x < 160 {
                image::Luma([(z * 1000.0).round() as u16])
            } else {
                image::Luma([300])
            }
        });
        let v = visible_from_depth(&s, &depth, &nearest);
        let all = s.mask.area();
        assert_eq!(v.valid, all);
        let shown = v.visible.area() as f64 / all as f64;
        assert!((shown - 0.5).abs() < 0.06, "{shown}");
        assert_eq!(
            v.agreement, 1.0,
            "occluded pixels do not count against the pose"
        );
        // Seen through: the measurement far behind the model everywhere.
        let far = Gray16Image::from_pixel(320, 240, image::Luma([2000]));
        let v = visible_from_depth(&s, &far, &nearest);
        assert_eq!(v.visible.area(), 0);
        assert_eq!(v.agreement, 0.0);
    }

    #[test]
    fn instance_pixels_are_visible_and_part_of_the_silhouette() {
        let cam = camera();
        let s = silhouette(&brick_2x2(), &from_above(0.0), &cam).unwrap();
        let mut inst = Gray16Image::new(320, 240);
        // Paint the silhouette's left half and one pixel beyond its rim with id 3.
        let [x0, y0, w, h] = s.mask.bbox().unwrap();
        for y in y0..y0 + h {
            for x in x0..x0 + w / 2 {
                if s.mask.get(x, y) {
                    inst.put_pixel(x, y, image::Luma([3]));
                }
            }
        }
        inst.put_pixel(x0 + w, y0, image::Luma([3]));
        let windows = instance_windows(&inst, 3);
        assert_eq!(windows[0], [0, 0, 0, 0]);
        let (amodal, visible) = visible_from_instances(Some(&s), &inst, 3, windows[2]);
        assert_eq!(amodal.window, visible.window);
        assert!(amodal.get(x0 + w, y0), "the rim pixel joins the silhouette");
        assert_eq!(amodal.area(), s.mask.area() + 1);
        let painted = inst.as_raw().iter().filter(|&&v| v == 3).count() as u64;
        assert_eq!(visible.area(), painted);
        for y in 0..240 {
            for x in 0..320 {
                assert!(!visible.get(x, y) || amodal.get(x, y));
            }
        }
    }
}
