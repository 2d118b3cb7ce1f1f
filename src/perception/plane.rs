//! Planes from depth: the table and the plates the bricks stand on.
//!
//! This module owns three steps and their error, [`PlaneError`]:
//! - [`depth_points`]: valid depth pixels (`16UC1` millimetres, `32FC1` metres; 0 and NaN are no
//!   reading; readings outside a [`DepthRange`] are dropped) back-projected into the optical
//!   frame through a [`PinholeCamera`], every `stride`-th pixel of every `stride`-th row.
//! - [`fit_planes`]: sequential RANSAC. Each round draws up to `iterations` three-point samples
//!   (a ChaCha8 generator seeded with [`PlaneOptions::seed`], so a fit is reproducible; fewer
//!   once the best inlier fraction makes a better sample unlikely, Open3D's early stop), scores
//!   each on a random subset of at most 4096 of the points, keeps the plane with the most points
//!   within `inlier_m`, takes its inliers among all points, refines it by least squares on its inliers
//!   (the eigenvector of the inliers' covariance with the smallest eigenvalue, nalgebra's
//!   symmetric eigen-decomposition), takes the inliers again under the refined plane, refines
//!   once more, and removes them before the next round.
//! - [`support_planes`]: the largest plane and the planes parallel to it (within
//!   [`PARALLEL_MAX_DEG`]), each with its height above the largest along its normal.
//!
//! Hand-written: no small crate does robust plane segmentation on nalgebra. The reference
//! algorithm is Open3D's `PointCloud::segment_plane` (RANSAC on three-point samples, inliers by
//! point-to-plane distance); the least-squares refinement on the inliers is the step PCL's
//! `SACSegmentation` calls `optimizeModelCoefficients`.
//!
//! A plane is `normal · x + offset_m = 0` with a unit normal oriented towards the camera (the
//! optical origin): `normal · (−x) > 0` for its points, so `offset_m` is the camera's distance
//! from the plane and a point's signed distance `normal · x + offset_m` is positive on the
//! camera's side (above a table seen from above).
//!
//! `inlier_m` must stay under half the smallest height step between planes to be told apart
//! (the plates' top stands [`PLATE_THICKNESS_M`] above the table): a plane half-way between two
//! others holds the points of both.
//!
//! [`PLATE_THICKNESS_M`]: crate::synth::scene::PLATE_THICKNESS_M

use nalgebra::{Matrix3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::model::camera::PinholeCamera;
use crate::msg::image::Pixels;

/// Largest angle (degrees) between a plane's normal and the largest plane's that still makes it
/// a support plane ([`support_planes`]).
pub const PARALLEL_MAX_DEG: f64 = 5.0;

/// Three-point samples drawn in a row that may repeat an index before a round gives up on
/// drawing three distinct points (only reachable with fewer than three points left).
const MAX_SAMPLE_DRAWS: u32 = 16;

/// Squared norm under which a sample's normal (cross product) counts as collinear points (m⁴).
const COLLINEAR_NORM_SQ: f64 = 1e-18;

/// Why planes could not be fitted. Degenerate points are not an error: they give no plane.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlaneError {
    #[error("depth image in {encoding} is not depth (expected 16UC1 millimetres or 32FC1 metres)")]
    NotDepth { encoding: &'static str },
    #[error(
        "depth image is {width}x{height} px but its camera is {camera_width}x{camera_height} px"
    )]
    SizeMismatch {
        width: u32,
        height: u32,
        camera_width: u32,
        camera_height: u32,
    },
    #[error("plane option {name} = {value} is out of range ({expected})")]
    BadOption {
        name: &'static str,
        value: String,
        expected: &'static str,
    },
}

/// The depths (m, optical z) kept by [`depth_points`]: `min_m ..= max_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRange {
    pub min_m: f64,
    pub max_m: f64,
}

impl DepthRange {
    fn validate(&self) -> Result<(), PlaneError> {
        let ok = self.min_m.is_finite() && self.max_m.is_finite() && self.min_m < self.max_m;
        if !ok {
            return Err(PlaneError::BadOption {
                name: "depth range",
                value: format!("{}..={} m", self.min_m, self.max_m),
                expected: "finite, min below max",
            });
        }
        Ok(())
    }

    fn keeps(&self, z_m: f64) -> bool {
        z_m > 0.0 && z_m >= self.min_m && z_m <= self.max_m
    }
}

/// How [`fit_planes`] searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneOptions {
    /// Largest point-to-plane distance (m) of an inlier (`perception.plane_inlier_m`).
    pub inlier_m: f64,
    /// Three-point samples per plane (`perception.plane_ransac_iterations`).
    pub iterations: u32,
    /// Fewest inliers of a plane; a round finding fewer ends the fit (at least 3).
    pub min_inliers: usize,
    /// Most planes returned.
    pub max_planes: usize,
    /// Seed of the sampling generator: the same seed and points give the same planes.
    pub seed: u64,
}

impl PlaneOptions {
    fn validate(&self) -> Result<(), PlaneError> {
        let bad = |name, value: String, expected| {
            Err(PlaneError::BadOption {
                name,
                value,
                expected,
            })
        };
        if !(self.inlier_m.is_finite() && self.inlier_m > 0.0) {
            return bad("inlier_m", self.inlier_m.to_string(), "finite, above 0 m");
        }
        if self.iterations == 0 {
            return bad("iterations", "0".into(), "at least 1");
        }
        if self.min_inliers < 3 {
            return bad("min_inliers", self.min_inliers.to_string(), "at least 3");
        }
        Ok(())
    }
}

/// A fitted plane, `normal · x + offset_m = 0` in the optical frame (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    /// Unit normal, towards the camera.
    pub normal: Vector3<f64>,
    /// The camera's distance from the plane (m).
    pub offset_m: f64,
    /// The inliers' centroid (m).
    pub centroid: Vector3<f64>,
    /// Indices of the inliers into the points given to [`fit_planes`], ascending.
    pub inliers: Vec<usize>,
    /// Root mean square point-to-plane distance of the inliers (m).
    pub rmse_m: f64,
}

impl Plane {
    /// Signed distance (m) of `point` from the plane, positive on the camera's side.
    pub fn distance_m(&self, point: &[f64; 3]) -> f64 {
        self.normal.dot(&Vector3::from(*point)) + self.offset_m
    }

    /// Angle (degrees) between this plane's normal and `other`'s.
    pub fn angle_deg(&self, other: &Plane) -> f64 {
        self.normal
            .dot(&other.normal)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }
}

/// A plane bricks may stand on: its index in the planes given to [`support_planes`] and its
/// height (m) above the largest plane along that plane's normal (0 for the largest itself).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportPlane {
    pub index: usize,
    pub height_m: f64,
}

/// Points (optical frame, m) of the valid depth pixels of `depth`, every `stride`-th column of
/// every `stride`-th row, in row-major order. The image must have the camera's size.
pub fn depth_points(
    depth: &Pixels,
    camera: &PinholeCamera,
    range: DepthRange,
    stride: u32,
) -> Result<Vec<[f64; 3]>, PlaneError> {
    range.validate()?;
    if stride == 0 {
        return Err(PlaneError::BadOption {
            name: "stride",
            value: "0".into(),
            expected: "at least 1 px",
        });
    }
    let (width, height) = depth.dimensions();
    if (width, height) != (camera.width, camera.height) {
        return Err(PlaneError::SizeMismatch {
            width,
            height,
            camera_width: camera.width,
            camera_height: camera.height,
        });
    }
    let depth_m = |u: u32, v: u32| -> Option<f64> {
        match depth {
            Pixels::Depth16(img) => Some(f64::from(img.get_pixel(u, v).0[0]) * 1e-3),
            Pixels::Depth32F(img) => Some(f64::from(img.get_pixel(u, v).0[0])),
            _ => None,
        }
    };
    if depth_m(0, 0).is_none() {
        return Err(PlaneError::NotDepth {
            encoding: encoding_name(depth),
        });
    }
    // Bounded by the decoded image's own size (width x height pixels already held).
    let capacity = (width.div_ceil(stride) as usize) * (height.div_ceil(stride) as usize);
    let mut points = Vec::with_capacity(capacity);
    for v in (0..height).step_by(stride as usize) {
        for u in (0..width).step_by(stride as usize) {
            let Some(z) = depth_m(u, v).filter(|z| range.keeps(*z)) else {
                continue;
            };
            points.push(camera.back_project([f64::from(u), f64::from(v)], z));
        }
    }
    Ok(points)
}

/// The ROS encoding name of decoded pixels.
pub(crate) fn encoding_name(pixels: &Pixels) -> &'static str {
    match pixels {
        Pixels::Rgb8(_) => "rgb8",
        Pixels::Rgba8(_) => "rgba8",
        Pixels::Mono8(_) => "mono8",
        Pixels::Mono16(_) => "mono16",
        Pixels::Depth16(_) => "16UC1",
        Pixels::Depth32F(_) => "32FC1",
    }
}

/// Planes of `points` by sequential RANSAC (see the module doc), largest first in the order
/// found. Non-finite points are skipped. Too few points, or points with no three
/// non-collinear, give no plane.
pub fn fit_planes(points: &[[f64; 3]], options: &PlaneOptions) -> Result<Vec<Plane>, PlaneError> {
    options.validate()?;
    let mut remaining: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].iter().all(|c| c.is_finite()))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut planes = Vec::new();
    while planes.len() < options.max_planes && remaining.len() >= options.min_inliers {
        let Some(plane) = fit_one(points, &remaining, options, &mut rng) else {
            break;
        };
        remaining.retain(|i| plane.inliers.binary_search(i).is_err());
        planes.push(plane);
    }
    Ok(planes)
}

/// One RANSAC round on `remaining` with two least-squares refinements and a final fit of the
/// inliers it keeps, or `None` when no candidate reaches `min_inliers`.
fn fit_one(
    points: &[[f64; 3]],
    remaining: &[usize],
    options: &PlaneOptions,
    rng: &mut ChaCha8Rng,
) -> Option<Plane> {
    let (normal, offset) = best_sample(points, remaining, options, rng)?;
    let mut inliers = inliers_of(points, remaining, &normal, offset, options.inlier_m);
    // Two rounds of fit-then-reselect, then the plane is the least-squares fit of exactly the
    // inliers it reports (so normal, offset, centroid and rmse all describe one point set).
    for _ in 0..2 {
        if inliers.len() < options.min_inliers {
            return None;
        }
        let (n, d, _) = least_squares(points, &inliers)?;
        inliers = inliers_of(points, remaining, &n, d, options.inlier_m);
    }
    if inliers.len() < options.min_inliers {
        return None;
    }
    let (normal, offset_m, centroid) = least_squares(points, &inliers)?;
    let rmse_m = rmse(points, &inliers, &normal, offset_m);
    Some(Plane {
        normal,
        offset_m,
        centroid,
        inliers,
        rmse_m,
    })
}

/// The three-point candidate with the most inliers, scored on [`scoring_subset`]: at most
/// `options.iterations` samples, fewer once [`CONFIDENCE`] says a better one is unlikely.
fn best_sample(
    points: &[[f64; 3]],
    remaining: &[usize],
    options: &PlaneOptions,
    rng: &mut ChaCha8Rng,
) -> Option<(Vector3<f64>, f64)> {
    let scored = scoring_subset(remaining, rng);
    let mut best: Option<(usize, Vector3<f64>, f64)> = None;
    let mut needed = options.iterations;
    let mut drawn = 0;
    while drawn < needed {
        drawn += 1;
        let sample = draw_three(&scored, rng)?;
        let Some((n, d)) = plane_through(sample.map(|i| &points[i])) else {
            continue;
        };
        let count = scored
            .iter()
            .filter(|&&i| (n.dot(&Vector3::from(points[i])) + d).abs() <= options.inlier_m)
            .count();
        if best.as_ref().is_none_or(|b| count > b.0) {
            best = Some((count, n, d));
            let fraction = count as f64 / scored.len() as f64;
            needed = needed.min(samples_for_confidence(fraction));
        }
    }
    best.map(|(_, n, d)| (n, d))
}

/// Candidates are scored on at most this many of the remaining points (drawn afresh each
/// round); their inliers are then taken among all of them.
const SCORING_POINTS: usize = 4096;

/// Probability of having drawn at least one all-inlier sample after which the sampling stops
/// (Open3D's `probability`, default 0.99999999; ours a little lower, for speed).
const CONFIDENCE: f64 = 0.9999;

/// Up to [`SCORING_POINTS`] indices drawn from `remaining` (with replacement), or all of them.
fn scoring_subset(remaining: &[usize], rng: &mut ChaCha8Rng) -> Vec<usize> {
    if remaining.len() <= SCORING_POINTS {
        return remaining.to_vec();
    }
    (0..SCORING_POINTS)
        .map(|_| remaining[rng.random_range(0..remaining.len())])
        .collect()
}

/// Samples needed to draw three inliers at least once with [`CONFIDENCE`] when `fraction` of
/// the points are inliers (saturating at `u32::MAX`).
fn samples_for_confidence(fraction: f64) -> u32 {
    let all_inliers = fraction.clamp(0.0, 1.0).powi(3);
    if all_inliers >= 1.0 {
        return 1;
    }
    let k = (1.0 - CONFIDENCE).ln() / (1.0 - all_inliers).ln();
    if k.is_finite() {
        k.ceil().clamp(1.0, f64::from(u32::MAX)) as u32
    } else {
        u32::MAX
    }
}

/// Three distinct indices from `remaining`, or `None` if there are fewer than three.
fn draw_three(remaining: &[usize], rng: &mut ChaCha8Rng) -> Option<[usize; 3]> {
    if remaining.len() < 3 {
        return None;
    }
    for _ in 0..MAX_SAMPLE_DRAWS {
        let pick = [0; 3].map(|_| rng.random_range(0..remaining.len()));
        if pick[0] != pick[1] && pick[0] != pick[2] && pick[1] != pick[2] {
            return Some(pick.map(|k| remaining[k]));
        }
    }
    None
}

/// The plane through three points (unit normal, offset), `None` if they are collinear.
fn plane_through([a, b, c]: [&[f64; 3]; 3]) -> Option<(Vector3<f64>, f64)> {
    let (a, b, c) = (Vector3::from(*a), Vector3::from(*b), Vector3::from(*c));
    let n = (b - a).cross(&(c - a));
    if n.norm_squared() < COLLINEAR_NORM_SQ {
        return None;
    }
    let n = n.normalize();
    Some((n, -n.dot(&a)))
}

fn inliers_of(
    points: &[[f64; 3]],
    remaining: &[usize],
    normal: &Vector3<f64>,
    offset: f64,
    inlier_m: f64,
) -> Vec<usize> {
    remaining
        .iter()
        .copied()
        .filter(|&i| (normal.dot(&Vector3::from(points[i])) + offset).abs() <= inlier_m)
        .collect()
}

fn centroid_of(points: &[[f64; 3]], indices: &[usize]) -> Vector3<f64> {
    let sum: Vector3<f64> = indices.iter().map(|&i| Vector3::from(points[i])).sum();
    sum / indices.len().max(1) as f64
}

/// Least-squares plane of `indices` (unit normal towards the camera, offset, centroid): the
/// covariance's eigenvector of the smallest eigenvalue. `None` when it is not finite.
fn least_squares(
    points: &[[f64; 3]],
    indices: &[usize],
) -> Option<(Vector3<f64>, f64, Vector3<f64>)> {
    let c = centroid_of(points, indices);
    let mut cov = Matrix3::zeros();
    for &i in indices {
        let r = Vector3::from(points[i]) - c;
        cov += r * r.transpose();
    }
    // Towards the camera: n · (0 − c) > 0.
    let n = super::levels::smallest_axis(&cov, &c)?;
    Some((n, -n.dot(&c), c))
}

fn rmse(points: &[[f64; 3]], indices: &[usize], normal: &Vector3<f64>, offset: f64) -> f64 {
    let sum_sq: f64 = indices
        .iter()
        .map(|&i| (normal.dot(&Vector3::from(points[i])) + offset).powi(2))
        .sum();
    (sum_sq / indices.len().max(1) as f64).sqrt()
}

/// The planes bricks stand on: the plane with the most inliers, and each plane whose normal is
/// within [`PARALLEL_MAX_DEG`] of it, with its centroid's height above the largest (m, along
/// the largest's normal). Sorted by height; empty for no planes.
pub fn support_planes(planes: &[Plane]) -> Vec<SupportPlane> {
    let Some((largest_index, largest)) = planes
        .iter()
        .enumerate()
        .max_by_key(|(i, p)| (p.inliers.len(), std::cmp::Reverse(*i)))
    else {
        return Vec::new();
    };
    let mut support: Vec<SupportPlane> = planes
        .iter()
        .enumerate()
        .filter(|(_, p)| p.angle_deg(largest) <= PARALLEL_MAX_DEG)
        .map(|(index, p)| SupportPlane {
            index,
            height_m: if index == largest_index {
                0.0
            } else {
                largest.distance_m(&p.centroid.into())
            },
        })
        .collect();
    support.sort_by(|a, b| a.height_m.total_cmp(&b.height_m));
    support
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::image::{Gray16Image, Gray32FImage};

    fn options() -> PlaneOptions {
        PlaneOptions {
            inlier_m: 0.003,
            iterations: 100,
            min_inliers: 10,
            max_planes: 4,
            seed: 7,
        }
    }

    fn camera() -> PinholeCamera {
        PinholeCamera::new(4, 3, [100.0, 100.0], [1.5, 1.0]).unwrap()
    }

    fn range() -> DepthRange {
        DepthRange {
            min_m: 0.2,
            max_m: 1.5,
        }
    }

    #[test]
    fn depth16_millimetres_back_project_and_zero_and_out_of_range_are_dropped() {
        let mut img = Gray16Image::new(4, 3);
        img.put_pixel(0, 0, [1000].into());
        img.put_pixel(3, 2, [500].into());
        img.put_pixel(1, 1, [100].into()); // 0.1 m: nearer than the range
        img.put_pixel(2, 1, [2000].into()); // 2 m: farther
        let pts = depth_points(&Pixels::Depth16(img), &camera(), range(), 1).unwrap();
        assert_eq!(pts.len(), 2);
        assert_eq!(pts[0], [-0.015, -0.01, 1.0]);
        assert_eq!(pts[1], [0.0075, 0.005, 0.5]);
    }

    #[test]
    fn depth32_metres_skip_nan_and_stride_takes_every_other_pixel() {
        let mut img = Gray32FImage::from_pixel(4, 3, [1.0].into());
        img.put_pixel(2, 0, [f32::NAN].into());
        let pts = depth_points(&Pixels::Depth32F(img), &camera(), range(), 2).unwrap();
        // Pixels (0,0), (2,0) NaN, (0,2), (2,2).
        assert_eq!(pts.len(), 3);
        assert!(pts.iter().all(|p| p[2] == 1.0));
    }

    #[test]
    fn colour_pixels_a_size_mismatch_and_stride_zero_are_typed_errors() {
        let rgb = Pixels::Rgb8(::image::RgbImage::new(4, 3));
        assert_eq!(
            depth_points(&rgb, &camera(), range(), 1).unwrap_err(),
            PlaneError::NotDepth { encoding: "rgb8" }
        );
        let small = Pixels::Depth16(Gray16Image::new(2, 2));
        let err = depth_points(&small, &camera(), range(), 1).unwrap_err();
        assert_eq!(
            err.to_string(),
            "depth image is 2x2 px but its camera is 4x3 px"
        );
        let ok = Pixels::Depth16(Gray16Image::new(4, 3));
        assert!(matches!(
            depth_points(&ok, &camera(), range(), 0),
            Err(PlaneError::BadOption { name: "stride", .. })
        ));
    }

    #[test]
    fn the_normal_faces_the_camera_and_the_offset_is_its_distance() {
        // The plane z = 1 seen from the origin: normal (0, 0, -1), offset 1.
        let pts: Vec<[f64; 3]> = (0..100)
            .map(|i| [f64::from(i % 10) * 0.01, f64::from(i / 10) * 0.01, 1.0])
            .collect();
        let planes = fit_planes(&pts, &options()).unwrap();
        assert_eq!(planes.len(), 1);
        let p = &planes[0];
        assert!(
            (p.normal - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9,
            "{p:?}"
        );
        assert!((p.offset_m - 1.0).abs() < 1e-9);
        assert_eq!(p.inliers, (0..100).collect::<Vec<_>>());
        assert!(p.rmse_m < 1e-9);
        assert!(
            p.distance_m(&[0.0, 0.0, 0.5]) > 0.0,
            "the camera's side is positive"
        );
    }

    #[test]
    fn bad_options_are_named() {
        let mut o = options();
        o.inlier_m = f64::NAN;
        let err = fit_planes(&[], &o).unwrap_err();
        assert_eq!(
            err.to_string(),
            "plane option inlier_m = NaN is out of range (finite, above 0 m)"
        );
        let mut o = options();
        o.min_inliers = 2;
        assert!(fit_planes(&[], &o).is_err());
        let mut o = options();
        o.iterations = 0;
        assert!(fit_planes(&[], &o).is_err());
    }

    #[test]
    fn early_stop_needs_few_samples_for_a_dominant_plane_and_all_for_none() {
        assert_eq!(samples_for_confidence(1.0), 1);
        // ln(1e-4) / ln(1 - 0.5^3) = 68.97.
        assert_eq!(samples_for_confidence(0.5), 69);
        assert_eq!(samples_for_confidence(0.0), u32::MAX);
    }

    #[test]
    fn support_planes_of_nothing_is_empty() {
        assert!(support_planes(&[]).is_empty());
    }
}
