//! What stands above the plates, split into instances: the per-pixel geometry of a frame
//! ([`Cloud`]), each pixel's height above the support plane under it ([`Heights`]), and the
//! connected regions of brick pixels ([`segment`]).
//!
//! Geometry first: a pixel belongs to a brick when it stands at least
//! `perception.brick_min_height_m` above the support plane below it (the highest plate or table
//! plane it is not under), so a green brick on a green plate is found by its height. Colour
//! second: neighbouring brick pixels join one region only when they have the same palette
//! colour (see [`super::color`]) and are within a depth step of each other; so touching bricks
//! of different colours, and a brick in front of the arm, come apart. A region of one colour
//! that holds bricks stacked on each other is split by height ([`split_layers`]): its top face
//! stands at a whole number of layers (plus studs) above the support, and what lies more than a
//! layer below that top is another brick under it, as are the parts above that floor apart from
//! the top brick's face (studs of the brick under it that depth noise reads high).
//!
//! Heights, not surface normals, decide what is a top face: a depth camera's millimetre steps
//! make a normal from neighbouring pixels too noisy at a brick's scale (a 1 mm step over the
//! 3 mm between two pixels at 0.5 m tilts it by 18°).

use nalgebra::Vector3;

use super::color::{ColorClass, NO_COLOR, Palette};
use super::plane::{DepthRange, Plane, SupportPlane};
use crate::model::camera::PinholeCamera;
use crate::msg::image::Pixels;

/// A depth pixel back-projected into the optical frame (m); NaN where there is no reading.
#[derive(Debug, Clone)]
pub struct Cloud {
    pub width: u32,
    pub height: u32,
    pub points: Vec<[f32; 3]>,
}

impl Cloud {
    /// Every pixel of `depth` back-projected through `camera`, readings outside `range` NaN.
    /// `None` when `depth` is no depth image or not the camera's size.
    pub fn from_depth(depth: &Pixels, camera: &PinholeCamera, range: DepthRange) -> Option<Cloud> {
        let (width, height) = depth.dimensions();
        if (width, height) != (camera.width, camera.height) {
            return None;
        }
        let scale_m: f32 = match depth {
            Pixels::Depth16(_) => 1e-3,
            Pixels::Depth32F(_) => 1.0,
            _ => return None,
        };
        let (fx, fy, cx, cy) = (
            camera.fx as f32,
            camera.fy as f32,
            camera.cx as f32,
            camera.cy as f32,
        );
        let (min, max) = (range.min_m as f32, range.max_m as f32);
        let raw = |i: usize| -> f32 {
            match depth {
                Pixels::Depth16(img) => f32::from(img.as_raw()[i]),
                Pixels::Depth32F(img) => img.as_raw()[i],
                _ => f32::NAN,
            }
        };
        let n = width as usize * height as usize;
        let mut points = Vec::with_capacity(n);
        for v in 0..height as usize {
            for u in 0..width as usize {
                let z = raw(v * width as usize + u) * scale_m;
                if z.is_finite() && z > 0.0 && z >= min && z <= max {
                    let x = (u as f32 - cx) * z / fx;
                    let y = (v as f32 - cy) * z / fy;
                    points.push([x, y, z]);
                } else {
                    points.push([f32::NAN; 3]);
                }
            }
        }
        Some(Cloud {
            width,
            height,
            points,
        })
    }

    /// The point of pixel `i` if it has a reading.
    #[inline]
    pub fn point(&self, i: usize) -> Option<Vector3<f64>> {
        let p = self.points[i];
        p[2].is_finite()
            .then(|| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
    }

    /// Every `stride`-th point of every `stride`-th row, NaN where no reading, row-major, and
    /// the grid's width (for [`super::levels::fit_levels`]).
    pub fn strided_grid(&self, stride: u32) -> (Vec<[f64; 3]>, usize) {
        let stride = stride.max(1) as usize;
        let width = (self.width as usize).div_ceil(stride);
        let mut out = Vec::with_capacity(width * (self.height as usize).div_ceil(stride));
        for v in (0..self.height as usize).step_by(stride) {
            for u in (0..self.width as usize).step_by(stride) {
                let p = self.points[v * self.width as usize + u];
                out.push(p.map(f64::from));
            }
        }
        (out, width)
    }

    /// Every `stride`-th valid point of every `stride`-th row (for plane fitting).
    pub fn strided(&self, stride: u32) -> Vec<[f64; 3]> {
        let stride = stride.max(1) as usize;
        let mut out = Vec::new();
        for v in (0..self.height as usize).step_by(stride) {
            for u in (0..self.width as usize).step_by(stride) {
                if let Some(p) = self.point(v * self.width as usize + u) {
                    out.push([p.x, p.y, p.z]);
                }
            }
        }
        out
    }
}

/// Each pixel's height above the support plane under it.
#[derive(Debug, Clone)]
pub struct Heights {
    /// Up: the largest support plane's normal (towards the camera), optical frame.
    pub up: Vector3<f64>,
    /// Offset of the largest support plane (`up · x + offset = 0`).
    pub offset_m: f64,
    /// Heights (m) of the support planes above the largest, ascending.
    pub levels: Vec<f64>,
    /// Height (m) above the support plane under each pixel; NaN without a reading.
    pub h: Vec<f32>,
    /// Index into `levels` of the plane under each pixel (meaningless where `h` is NaN).
    pub support: Vec<u8>,
}

impl Heights {
    /// Heights of `cloud`'s points over `support` planes of `planes`; `inlier_m` is how far
    /// under a plane a point may be and still stand on it. `None` without a support plane.
    pub fn new(
        cloud: &Cloud,
        planes: &[Plane],
        support: &[SupportPlane],
        inlier_m: f64,
    ) -> Option<Heights> {
        let largest = support.iter().find(|s| s.height_m == 0.0)?;
        let base = &planes[largest.index];
        let up = base.normal;
        let levels: Vec<f64> = support.iter().map(|s| s.height_m).collect();
        let mut h = Vec::with_capacity(cloud.points.len());
        let mut under = Vec::with_capacity(cloud.points.len());
        for p in &cloud.points {
            if !p[2].is_finite() {
                h.push(f32::NAN);
                under.push(0);
                continue;
            }
            let above = up.x * f64::from(p[0])
                + up.y * f64::from(p[1])
                + up.z * f64::from(p[2])
                + base.offset_m;
            let k = levels
                .iter()
                .rposition(|&level| above >= level - inlier_m)
                .unwrap_or(0);
            h.push((above - levels[k]) as f32);
            under.push(k.min(u8::MAX as usize) as u8);
        }
        Some(Heights {
            up,
            offset_m: base.offset_m,
            levels,
            h,
            support: under,
        })
    }
}

/// How [`segment`] splits brick pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentOptions {
    /// Lowest height of a brick pixel (`perception.brick_min_height_m`).
    pub min_height_m: f64,
    /// Highest height of a brick pixel: above it is the arm (eight layers).
    pub max_height_m: f64,
    /// The catalog's layer height.
    pub layer_m: f64,
    /// Largest 3D distance (m) between neighbouring pixels of one region, at one metre; it
    /// grows with depth like a pixel's footprint.
    pub depth_step_m: f64,
    /// Fewest pixels of a region.
    pub min_pixels: usize,
}

/// A connected region of brick pixels of one colour and layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub class: ColorClass,
    /// Layer index (0: standing on the support plane).
    pub layer: u32,
    /// Pixel indices (row-major), ascending.
    pub pixels: Vec<u32>,
    /// Which pixels face up (top faces), parallel to `pixels`.
    pub top: Vec<bool>,
    /// The support level under the region (index into [`Heights::levels`]).
    pub support: u8,
}

/// Colour class of every pixel that stands within the brick height band, [`NO_COLOR`]
/// elsewhere.
pub fn classify_brick_pixels(
    color: &Pixels,
    heights: &Heights,
    palette: &Palette,
    options: &SegmentOptions,
) -> Option<Vec<ColorClass>> {
    let rgb = |i: usize| -> Option<[u8; 3]> {
        match color {
            Pixels::Rgb8(img) => {
                let raw = img.as_raw();
                Some([raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]])
            }
            Pixels::Rgba8(img) => {
                let raw = img.as_raw();
                Some([raw[4 * i], raw[4 * i + 1], raw[4 * i + 2]])
            }
            _ => None,
        }
    };
    rgb(0)?;
    let (lo, hi) = (options.min_height_m as f32, options.max_height_m as f32);
    Some(
        heights
            .h
            .iter()
            .enumerate()
            .map(|(i, &h)| {
                if h >= lo && h <= hi {
                    rgb(i).map_or(NO_COLOR, |c| palette.classify_pixel(c))
                } else {
                    NO_COLOR
                }
            })
            .collect(),
    )
}

/// The regions of brick pixels (see the module doc), each at least `min_pixels` large, before
/// [`split_layers`].
pub fn segment(
    cloud: &Cloud,
    heights: &Heights,
    classes: &[ColorClass],
    options: &SegmentOptions,
) -> Vec<Region> {
    let (w, hgt) = (cloud.width as usize, cloud.height as usize);
    let joins = |a: usize, b: usize| -> bool {
        if classes[a] == NO_COLOR || classes[a] != classes[b] {
            return false;
        }
        let (pa, pb) = (cloud.points[a], cloud.points[b]);
        let step = options.depth_step_m as f32 * pa[2].max(0.1);
        let d2 = (pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2) + (pa[2] - pb[2]).powi(2);
        d2 <= step * step
    };
    let mut regions = Vec::new();
    for pixels in components(w, hgt, |i| classes[i] != NO_COLOR, joins) {
        let first = pixels[0] as usize;
        regions.push(Region {
            class: classes[first],
            layer: 0,
            top: Vec::new(),
            support: heights.support[first],
            pixels,
        });
    }
    regions.retain(|r| r.pixels.len() >= options.min_pixels);
    regions
}

/// Connected components (4-neighbour) of the pixels `member` selects, neighbours joined when
/// `joins(a, b)`; each component's pixel indices ascending.
pub fn components(
    width: usize,
    height: usize,
    member: impl Fn(usize) -> bool,
    joins: impl Fn(usize, usize) -> bool,
) -> Vec<Vec<u32>> {
    let mut label = vec![false; width * height];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..width * height {
        if label[seed] || !member(seed) {
            continue;
        }
        let mut pixels = Vec::new();
        label[seed] = true;
        stack.push(seed);
        while let Some(i) = stack.pop() {
            pixels.push(i as u32);
            let (u, v) = (i % width, i / width);
            let mut visit = |j: usize| {
                if !label[j] && member(j) && joins(i, j) {
                    label[j] = true;
                    stack.push(j);
                }
            };
            if u > 0 {
                visit(i - 1);
            }
            if u + 1 < width {
                visit(i + 1);
            }
            if v > 0 {
                visit(i - width);
            }
            if v + 1 < height {
                visit(i + width);
            }
        }
        pixels.sort_unstable();
        out.push(pixels);
    }
    out
}

/// Pixels in a streak: at least this many pixels under 3 px across, joined.
pub const STREAK_MIN_PIXELS: usize = 8;

/// The set `pixels` (ascending indices, rows of `width`) without its streaks: the parts under
/// 3 px across that no 3x3 square inside the set covers (what a morphological opening drops)
/// and that join into at least [`STREAK_MIN_PIXELS`] pixels, as mixed pixels along a
/// neighbour's edge do. The few pixels of a jagged edge or a corner stay, so the set keeps its
/// size. Ascending.
pub fn without_streaks(pixels: &[u32], width: usize) -> Vec<u32> {
    let core = opened(pixels, width);
    if core.len() == pixels.len() {
        return core;
    }
    let thin: Vec<u32> = pixels
        .iter()
        .copied()
        .filter(|i| core.binary_search(i).is_err())
        .collect();
    let mut kept = core;
    for part in components_within(width, &thin) {
        if part.len() < STREAK_MIN_PIXELS {
            kept.extend(part);
        }
    }
    kept.sort_unstable();
    kept
}

/// The bounding box of a pixel set (ascending indices, rows of `width`) as a grid of its own:
/// the set's work in [`opened`] and [`components_within`] is in its box, not the image's.
struct PixelBox {
    width: usize,
    u0: usize,
    v0: usize,
    w: usize,
    h: usize,
}

impl PixelBox {
    /// The box of `pixels`, `None` for none.
    fn of(pixels: &[u32], width: usize) -> Option<PixelBox> {
        let (&first, &last) = (pixels.first()?, pixels.last()?);
        let v0 = first as usize / width;
        let (u0, u1) = pixels.iter().fold((usize::MAX, 0), |(lo, hi), &i| {
            let u = i as usize % width;
            (lo.min(u), hi.max(u))
        });
        Some(PixelBox {
            width,
            u0,
            v0,
            w: u1 - u0 + 1,
            h: last as usize / width - v0 + 1,
        })
    }

    /// The grid cell of image pixel `i`.
    fn cell(&self, i: u32) -> usize {
        (i as usize / self.width - self.v0) * self.w + (i as usize % self.width - self.u0)
    }

    /// The image pixel of grid cell `c`.
    fn pixel(&self, c: usize) -> u32 {
        ((c / self.w + self.v0) * self.width + c % self.w + self.u0) as u32
    }

    /// Per cell, whether it holds one of `pixels`.
    fn mask(&self, pixels: &[u32]) -> Vec<bool> {
        let mut inside = vec![false; self.w * self.h];
        for &i in pixels {
            inside[self.cell(i)] = true;
        }
        inside
    }
}

/// Pixel bounding box `[u_min, v_min, u_max, v_max]` (inclusive) of `pixels` (ascending
/// indices, rows of `width`); `[MAX, MAX, 0, 0]` for none.
pub fn pixel_bbox(pixels: &[u32], width: u32) -> [u32; 4] {
    PixelBox::of(pixels, width as usize).map_or([u32::MAX, u32::MAX, 0, 0], |b| {
        let (u0, v0) = (b.u0 as u32, b.v0 as u32);
        [u0, v0, u0 + b.w as u32 - 1, v0 + b.h as u32 - 1]
    })
}

/// The pixels of the set `pixels` (ascending indices, rows of `width`) that some 3x3 square
/// wholly inside the set covers (a morphological opening). Ascending.
fn opened(pixels: &[u32], width: usize) -> Vec<u32> {
    let Some(b) = PixelBox::of(pixels, width) else {
        return Vec::new();
    };
    let (w, h) = (b.w, b.h);
    let inside = b.mask(pixels);
    let square_at = |u: usize, v: usize| {
        u >= 1
            && v >= 1
            && u + 1 < w
            && v + 1 < h
            && (v - 1..=v + 1).all(|y| (u - 1..=u + 1).all(|x| inside[y * w + x]))
    };
    let centre: Vec<bool> = (0..w * h).map(|c| square_at(c % w, c / w)).collect();
    pixels
        .iter()
        .copied()
        .filter(|&i| {
            let c = b.cell(i);
            let (u, v) = (c % w, c / w);
            (v.saturating_sub(1)..=(v + 1).min(h - 1))
                .any(|y| (u.saturating_sub(1)..=(u + 1).min(w - 1)).any(|x| centre[y * w + x]))
        })
        .collect()
}

/// The connected components (4-neighbour) of the pixel set `pixels` (ascending indices, rows of
/// `width`), each ascending, in the order of their first pixels; the work is in the set's
/// bounding box, not the image's.
pub fn components_within(width: usize, pixels: &[u32]) -> Vec<Vec<u32>> {
    let Some(b) = PixelBox::of(pixels, width) else {
        return Vec::new();
    };
    let (w, h) = (b.w, b.h);
    // Per cell: still to visit (a pixel of the set not yet in a component).
    let mut open = b.mask(pixels);
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for &seed in pixels {
        if !open[b.cell(seed)] {
            continue;
        }
        open[b.cell(seed)] = false;
        let mut comp = vec![seed];
        stack.push(b.cell(seed));
        while let Some(c) = stack.pop() {
            let (x, y) = (c % w, c / w);
            let neighbours = [
                (x > 0).then(|| c - 1),
                (x + 1 < w).then(|| c + 1),
                (y > 0).then(|| c - w),
                (y + 1 < h).then(|| c + w),
            ];
            for n in neighbours.into_iter().flatten() {
                if open[n] {
                    open[n] = false;
                    comp.push(b.pixel(n));
                    stack.push(n);
                }
            }
        }
        comp.sort_unstable();
        out.push(comp);
    }
    out
}

/// How far (m) below a top face's nominal height its pixels may lie (a tilted brick's low
/// edge), and how far above (studs and a seat gap).
const TOP_BELOW_M: f64 = 0.005;
const TOP_ABOVE_M: f64 = 0.012;

/// The layer whose top face stands at `h_m` (studs included) above the support. A brick not
/// pressed down stands up to a stud or so above its seat (an incomplete insertion; a tilted
/// brick's raised edge likewise), never a layer: its face is rounded to a layer after taking a
/// quarter layer off, so that a seat gap of up to three quarters of a layer keeps its layer.
pub fn layer_of_top(h_m: f64, layer_m: f64, stud_m: f64) -> u32 {
    (((h_m - stud_m - layer_m / 4.0) / layer_m).round() - 1.0).max(0.0) as u32
}

/// A region split into bricks stacked on each other (see the module doc): the top brick,
/// with its top-face pixels marked, then the bricks under it, each again connected.
pub fn split_layers(
    region: Region,
    cloud: &Cloud,
    heights: &Heights,
    options: &SegmentOptions,
    stud_m: f64,
) -> Vec<Region> {
    let mut out = Vec::new();
    let mut pending = vec![region];
    while let Some(r) = pending.pop() {
        let mut hs: Vec<f64> = r
            .pixels
            .iter()
            .map(|&i| f64::from(heights.h[i as usize]))
            .collect();
        hs.sort_by(f64::total_cmp);
        let h_top = hs[(hs.len() * 95 / 100).min(hs.len() - 1)];
        let layer = layer_of_top(h_top, options.layer_m, stud_m);
        let face = f64::from(layer + 1) * options.layer_m;
        // The brick below reaches up to its studs; what is higher belongs to this one.
        let floor = f64::from(layer) * options.layer_m + stud_m + 0.001;
        let (mut mine, mut below) = (Vec::new(), Vec::new());
        for &i in &r.pixels {
            let h = f64::from(heights.h[i as usize]);
            if layer > 0 && h < floor {
                below.push(i)
            } else {
                mine.push(i)
            }
        }
        let is_top = |i: u32| {
            let h = f64::from(heights.h[i as usize]);
            h >= face - TOP_BELOW_M && h <= face + TOP_ABOVE_M
        };
        if layer > 0 {
            (mine, below) = strays_below(mine, below, cloud.width as usize, is_top);
        }
        let top = mine.iter().map(|&i| is_top(i)).collect();
        out.push(Region {
            layer,
            top,
            pixels: mine,
            ..r.clone()
        });
        if below.len() >= options.min_pixels {
            for pixels in components_within(cloud.width as usize, &below) {
                if pixels.len() >= options.min_pixels {
                    pending.push(Region {
                        pixels,
                        top: Vec::new(),
                        ..r.clone()
                    });
                }
            }
        }
    }
    out
}

/// `mine` (pixel indices, ascending, in rows of `width`) without its parts that hold no pixel of
/// its top face, those moved to `below`: the studs of the brick underneath that depth noise
/// lifts over the floor, left apart from the brick above by its side's lowest band (below the
/// floor). Kept, they would widen the brick's box past every catalog type.
fn strays_below(
    mine: Vec<u32>,
    mut below: Vec<u32>,
    width: usize,
    is_top: impl Fn(u32) -> bool,
) -> (Vec<u32>, Vec<u32>) {
    let parts = components_within(width, &mine);
    if parts.len() < 2 {
        return (mine, below);
    }
    let mut kept = Vec::with_capacity(mine.len());
    for part in parts {
        if part.iter().any(|&i| is_top(i)) {
            kept.extend(part);
        } else {
            below.extend(part);
        }
    }
    kept.sort_unstable();
    below.sort_unstable();
    (kept, below)
}

#[cfg(test)]
mod tests {
    use super::{layer_of_top, strays_below};

    /// A 5x4 block at columns 1-5, rows 1-4 of 16 px rows, a 1 px streak from its corner along
    /// row 0 to column `streak_end`, and a lone pixel; the block, and the whole set.
    fn block_with_streak(streak_end: u32) -> (Vec<u32>, Vec<u32>) {
        let px = |u: u32, v: u32| v * 16 + u;
        let block: Vec<u32> = (1..5).flat_map(|v| (1..6).map(move |u| px(u, v))).collect();
        let mut set = block.clone();
        set.extend((5..=streak_end).map(|u| px(u, 0)));
        set.push(px(9, 3));
        set.sort_unstable();
        (block, set)
    }

    #[test]
    fn components_join_by_edges_not_corners_and_come_in_the_order_of_their_first_pixel() {
        // 10 px rows: an L (0,0) (0,1) (1,1); (3,0) alone; (2,2) touches the L only at a corner.
        let px = |u: u32, v: u32| v * 10 + u;
        let mut set = vec![px(0, 0), px(0, 1), px(1, 1), px(3, 0), px(2, 2)];
        set.sort_unstable();
        assert_eq!(
            super::components_within(10, &set),
            vec![
                vec![px(0, 0), px(0, 1), px(1, 1)],
                vec![px(3, 0)],
                vec![px(2, 2)]
            ]
        );
        assert!(super::components_within(10, &[]).is_empty());
        assert_eq!(super::pixel_bbox(&set, 10), [0, 0, 3, 2]);
        assert_eq!(super::pixel_bbox(&[], 10), [u32::MAX, u32::MAX, 0, 0]);
    }

    #[test]
    fn an_opening_drops_a_one_pixel_streak_and_keeps_the_block_it_hangs_from() {
        let (block, set) = block_with_streak(11);
        assert_eq!(super::opened(&set, 16), block);
        assert!(super::opened(&[40], 16).is_empty());
    }

    #[test]
    fn a_streak_of_eight_pixels_or_more_goes_and_fewer_stay() {
        // 11 pixels along row 0: a streak; the lone pixel stays.
        let (block, set) = block_with_streak(15);
        let mut expected = [block, vec![3 * 16 + 9]].concat();
        expected.sort_unstable();
        assert_eq!(super::without_streaks(&set, 16), expected);
        // 5 pixels (a jagged edge, a corner): all kept.
        let (_, set) = block_with_streak(9);
        assert_eq!(super::without_streaks(&set, 16), set);
    }

    #[test]
    fn stud_tops_of_the_brick_below_read_over_the_floor_go_back_to_it() {
        // 10 px wide rows: the brick above is columns 0-3 of rows 0-3 with its top face in
        // rows 0-2; a patch apart from it (columns 7-8, rows 5-6) read over the floor holds no
        // top-face pixel; the brick below is row 9.
        let px = |u: u32, v: u32| v * 10 + u;
        let above: Vec<u32> = (0..4).flat_map(|v| (0..4).map(move |u| px(u, v))).collect();
        let patch = vec![px(7, 5), px(8, 5), px(7, 6), px(8, 6)];
        let mut mine = [above.clone(), patch.clone()].concat();
        mine.sort_unstable();
        let below: Vec<u32> = (0..10).map(|u| px(u, 9)).collect();
        let (kept, under) = strays_below(mine, below.clone(), 10, |i| i < px(0, 3));
        assert_eq!(kept, above);
        let mut expected = [patch, below].concat();
        expected.sort_unstable();
        assert_eq!(under, expected);
    }

    #[test]
    fn a_brick_cut_in_two_keeps_both_parts_that_show_its_top() {
        // Columns 0-1 and 4-5 of rows 0-1 (something in front hides columns 2-3), top faces all.
        let mine: Vec<u32> = [0, 1, 4, 5, 10, 11, 14, 15].to_vec();
        let (kept, under) = strays_below(mine.clone(), Vec::new(), 10, |_| true);
        assert_eq!((kept, under), (mine, Vec::new()));
    }

    const LAYER: f64 = 0.0192;
    const STUD: f64 = 0.0045;

    /// The studs' tops of a brick of `layer` standing `gap_m` above its seat.
    fn top(layer: u32, gap_m: f64) -> f64 {
        f64::from(layer + 1) * LAYER + STUD + gap_m
    }

    #[test]
    fn a_seated_brick_keeps_its_layer() {
        for layer in 0..4 {
            assert_eq!(layer_of_top(top(layer, 0.0), LAYER, STUD), layer);
            // Read a few millimetres low (depth noise, a tilted face's low edge).
            assert_eq!(layer_of_top(top(layer, -0.004), LAYER, STUD), layer);
        }
    }

    #[test]
    fn a_brick_not_pressed_down_keeps_its_layer_up_to_three_quarters_of_one() {
        // 7.9 mm: synth's largest incomplete insertion, once taken for the layer above.
        for gap_m in [0.002, 0.0045, 0.0079, 0.012] {
            assert_eq!(layer_of_top(top(0, gap_m), LAYER, STUD), 0, "gap {gap_m}");
            assert_eq!(layer_of_top(top(2, gap_m), LAYER, STUD), 2, "gap {gap_m}");
        }
    }
}
