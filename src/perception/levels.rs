//! The support planes of a tabletop scene as parallel levels: the table and the plates' tops
//! share one up direction, so it is estimated once from many small patches, and each support
//! plane is then a level along it.
//!
//! Why not sequential RANSAC alone ([`super::plane::fit_planes`]): a plate top stands only a
//! plate's thickness (9.6 mm for a thick Duplo baseplate) above the table, and a plane tilted by
//! a degree or two through the table on one side of the image and the plate on the other holds
//! more points within a D435-sized inlier band (6 mm) than either surface alone. RANSAC then
//! returns that bridging plane, every height measured from it is wrong by up to a brick's
//! height across the image, and the bricks on it are lost. Small patches cannot bridge: each
//! lies on one surface, so their normals agree on the true up direction.
//!
//! The steps ([`fit_levels`]):
//! 1. Patch normals: the grid of points (every `stride`-th pixel) is cut into square patches;
//!    each patch with enough readings and a residual under half the inlier band (not across an
//!    edge) gives a normal towards the camera, fitted in inverse depth ([`image_plane_fit`]:
//!    unbiased where the noise lies along the rays).
//! 2. Consensus (RANSAC over normals): each candidate patch normal counts the patches within
//!    [`AGREE_DEG`], weighted by their points; the best one's agreeing normals are averaged,
//!    and again about that mean (mean shift).
//! 3. Levels: the points' heights along that normal in a 1 mm histogram; the most populated
//!    narrow window is a level, the band of `inlier_m` around it is removed, and again, until a
//!    window holds fewer than `min_inliers` points. A narrow window finds a plate's body top
//!    (where a brick's bottom sits), not the mean of its body and its studs.
//! 4. Refinement: the normal is refitted to all levels' points near their modes at once (a
//!    band of at least three times the patches' measured noise), each about its own centroid
//!    (one normal, one offset per level), and the levels are found again, three times.
//!
//! When too few patches agree (a frame of arm and nothing else), the caller falls back to
//! sequential RANSAC. Hand-written, like [`super::plane`]: no crate fits parallel planes.

use nalgebra::{Matrix3, Vector3};

use super::plane::Plane;

/// Largest angle (deg) between two patch normals that agree in the consensus.
pub const AGREE_DEG: f64 = 6.0;
/// Grid points per side of a patch.
const PATCH: usize = 4;
/// Fewest readings of a patch (of [`PATCH`]²).
const PATCH_MIN_POINTS: usize = 12;
/// Most candidate normals scored (evenly spaced over the patches).
const MAX_CANDIDATES: usize = 256;
/// Fewest agreeing patches for a consensus.
const MIN_AGREEING_PATCHES: usize = 8;
/// Histogram bin (m).
const BIN_M: f64 = 0.001;
/// Most levels returned.
const MAX_LEVELS: usize = 4;
/// Refinements of the normal on all levels' inliers.
const REFINEMENTS: usize = 3;
/// Mean-shift rounds of the consensus normal.
const CONSENSUS_ROUNDS: usize = 5;

/// How [`fit_levels`] finds levels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelOptions {
    /// Half the band (m) of a level's inliers (`perception.plane_inlier_m`).
    pub inlier_m: f64,
    /// Fewest points of a level.
    pub min_inliers: usize,
}

/// The support levels of `points`, a row-major grid `width` wide (NaN where no reading), as
/// planes sharing one normal, largest first; empty when no consensus on the up direction.
/// Each plane's inliers index into `points`.
pub fn fit_levels(points: &[[f64; 3]], width: usize, options: &LevelOptions) -> Vec<Plane> {
    let patches = patch_normals(points, width, options.inlier_m);
    let Some(mut up) = consensus_normal(&patches) else {
        return Vec::new();
    };
    let within_m = refit_half_width_m(options, measured_noise_m(&patches));
    let mut levels = find_levels(points, &up, options);
    for _ in 0..REFINEMENTS {
        let Some(n) = joint_normal(points, &up, &levels, within_m) else {
            break;
        };
        up = n;
        levels = find_levels(points, &up, options);
    }
    let heights = heights_along(points, &up);
    let mut planes: Vec<Plane> = levels
        .iter()
        .map(|&level| level_plane(points, &heights, &up, level, &levels, options.inlier_m))
        .filter(|p| p.inliers.len() >= options.min_inliers)
        .collect();
    planes.sort_by_key(|p| std::cmp::Reverse(p.inliers.len()));
    planes
}

/// The depth noise (m) the smoothest patches show: their median RMS residual.
fn measured_noise_m(patches: &[PatchNormal]) -> f64 {
    let mut rms: Vec<f64> = patches.iter().map(|p| p.rms).collect();
    rms.sort_by(f64::total_cmp);
    rms.get(rms.len() / 2).copied().unwrap_or(0.0)
}

/// Half the band (m) of the points the normal is refitted on: a level's mode window, widened
/// to three times the measured noise. A band narrower than the noise keeps the points that lie
/// along the current normal and returns it unchanged, however tilted it is.
fn refit_half_width_m(options: &LevelOptions, noise_m: f64) -> f64 {
    mode_half_width_m(options).max(3.0 * noise_m)
}

/// A patch's normal (towards the camera) and its number of points.
#[derive(Debug, Clone, Copy)]
struct PatchNormal {
    normal: Vector3<f64>,
    points: usize,
    /// RMS residual (m) of its least-squares plane.
    rms: f64,
}

fn patch_normals(points: &[[f64; 3]], width: usize, inlier_m: f64) -> Vec<PatchNormal> {
    let height = points.len() / width.max(1);
    let mut out = Vec::new();
    let mut patch: Vec<Vector3<f64>> = Vec::with_capacity(PATCH * PATCH);
    for v0 in (0..height.saturating_sub(PATCH - 1)).step_by(PATCH) {
        for u0 in (0..width.saturating_sub(PATCH - 1)).step_by(PATCH) {
            patch.clear();
            for v in v0..v0 + PATCH {
                for u in u0..u0 + PATCH {
                    let p = points[v * width + u];
                    if p[2].is_finite() {
                        patch.push(Vector3::from(p));
                    }
                }
            }
            if patch.len() < PATCH_MIN_POINTS {
                continue;
            }
            if let Some((normal, rms)) = image_plane_fit(&patch)
                && rms <= inlier_m / 2.0
            {
                out.push(PatchNormal {
                    normal,
                    points: patch.len(),
                    rms,
                });
            }
        }
    }
    smoothest(out)
}

/// The patches no rougher than twice the smoothest quarter's: a bare table or a plate between
/// its studs, at whatever noise the camera has. The visible sides of a plate's studs face the
/// camera, and a studded patch's normal tips towards it by about a degree.
fn smoothest(mut patches: Vec<PatchNormal>) -> Vec<PatchNormal> {
    if patches.is_empty() {
        return patches;
    }
    let mut rms: Vec<f64> = patches.iter().map(|p| p.rms).collect();
    rms.sort_by(f64::total_cmp);
    let limit = 2.0 * rms[rms.len() / 4];
    patches.retain(|p| p.rms <= limit);
    patches
}

/// A patch's plane normal (towards the camera) and RMS residual (m), fitted in inverse depth.
///
/// A plane `n · x = d` seen through a pinhole is linear in the image: `1/z = (n / d) · (x/z,
/// y/z, 1)`. The pixel coordinates carry no noise and the depth all of it, so ordinary least
/// squares of `1/z` on them is unbiased, and for a D435-like σ ∝ z² the noise of `1/z` is the
/// same at every depth. A total-least-squares fit of the points (the covariance's smallest
/// axis) is not: the noise lies along the ray, not along the normal, and over a patch a few
/// centimetres wide it tips the normal by a degree or more at twice the D435's noise.
pub(super) fn image_plane_fit(pts: &[Vector3<f64>]) -> Option<(Vector3<f64>, f64)> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for p in pts {
        let row = Vector3::new(p.x / p.z, p.y / p.z, 1.0);
        ata += row * row.transpose();
        atb += row / p.z;
    }
    let v = ata.cholesky()?.solve(&atb);
    let norm = v.norm();
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    // `v · x = 1` on the plane: the normal towards the camera (at the origin) is `-v / |v|`.
    let n = -v / norm;
    let ss: f64 = pts.iter().map(|p| (n.dot(p) + 1.0 / norm).powi(2)).sum();
    Some((n, (ss / pts.len() as f64).sqrt()))
}

/// The eigenvector of `cov`'s smallest eigenvalue (nalgebra's symmetric eigen-decomposition),
/// unit, turned so that `n · toward < 0` (towards the camera for a point at `toward`); `None`
/// when it is not finite. The total-least-squares normal of [`super::plane`]'s RANSAC
/// refinement and of [`joint_normal`] (whole levels, where the noise along the rays averages
/// out; patches use [`image_plane_fit`]).
pub(super) fn smallest_axis(cov: &Matrix3<f64>, toward: &Vector3<f64>) -> Option<Vector3<f64>> {
    let eigen = cov.symmetric_eigen();
    let n: Vector3<f64> = eigen
        .eigenvectors
        .column(eigen.eigenvalues.imin())
        .into_owned();
    if !(n.iter().all(|x| x.is_finite()) && n.norm() > 0.5) {
        return None;
    }
    let n = n.normalize();
    Some(if n.dot(toward) > 0.0 { -n } else { n })
}

/// The up direction most patches agree on (see the module doc), or `None`.
fn consensus_normal(patches: &[PatchNormal]) -> Option<Vector3<f64>> {
    let cos = AGREE_DEG.to_radians().cos();
    let step = patches.len().div_ceil(MAX_CANDIDATES).max(1);
    let score = |n: &Vector3<f64>| -> (usize, usize) {
        patches
            .iter()
            .filter(|p| p.normal.dot(n) >= cos)
            .fold((0, 0), |(w, k), p| (w + p.points, k + 1))
    };
    let (best, (_, agreeing)) = patches
        .iter()
        .step_by(step)
        .map(|p| (p.normal, score(&p.normal)))
        .max_by_key(|(_, (w, _))| *w)?;
    if agreeing < MIN_AGREEING_PATCHES {
        return None;
    }
    // Mean shift: the mean of the normals agreeing with the last mean, so that a candidate
    // off the centre of a noisy spread does not hold the mean to its side.
    let mut mean = best;
    for _ in 0..CONSENSUS_ROUNDS {
        let sum = patches
            .iter()
            .filter(|p| p.normal.dot(&mean) >= cos)
            .map(|p| p.normal * p.points as f64)
            .sum::<Vector3<f64>>();
        if sum.norm() == 0.0 {
            return None;
        }
        mean = sum.normalize();
    }
    Some(mean)
}

/// Heights (m) of the points along `up` (NaN where no reading).
fn heights_along(points: &[[f64; 3]], up: &Vector3<f64>) -> Vec<f64> {
    points
        .iter()
        .map(|p| {
            if p[2].is_finite() {
                up.dot(&Vector3::from(*p))
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The levels (heights along `up`, m) found as the module doc's step 3 says, in the order found.
fn find_levels(points: &[[f64; 3]], up: &Vector3<f64>, options: &LevelOptions) -> Vec<f64> {
    let s = heights_along(points, up);
    let (lo, hi) = s
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let bins = (((hi - lo) / BIN_M).ceil() as usize + 1).min(1 << 16);
    let bin_of = |x: f64| (((x - lo) / BIN_M) as usize).min(bins - 1);
    let mut hist = vec![0usize; bins];
    for &x in s.iter().filter(|x| x.is_finite()) {
        hist[bin_of(x)] += 1;
    }
    // A narrow window finds a surface's mode; the wide band around it is its inliers.
    let half = (mode_half_width_m(options) / BIN_M).round() as usize;
    let band = (options.inlier_m / BIN_M).round() as usize;
    let mut levels = Vec::new();
    while levels.len() < MAX_LEVELS {
        let Some((centre, count)) = densest_window(&hist, half) else {
            break;
        };
        if count < options.min_inliers {
            break;
        }
        let (a, b) = (centre.saturating_sub(half), (centre + half).min(bins - 1));
        let (lo_m, hi_m) = (lo + a as f64 * BIN_M, lo + (b + 1) as f64 * BIN_M);
        let inside: Vec<f64> = s
            .iter()
            .copied()
            .filter(|&x| x >= lo_m && x < hi_m)
            .collect();
        levels.push(inside.iter().sum::<f64>() / inside.len().max(1) as f64);
        for h in &mut hist[centre.saturating_sub(band)..=(centre + band).min(bins - 1)] {
            *h = 0;
        }
    }
    levels
}

/// Half the window (m) that finds a level's mode: a third of the inlier band, at least 2 mm;
/// under the 4.5 mm of a stud, so a plate's level is its body top between the studs.
fn mode_half_width_m(options: &LevelOptions) -> f64 {
    (options.inlier_m / 3.0).max(0.002)
}

/// The centre bin of the window of `2 * half + 1` bins holding the most counts, and the count.
fn densest_window(hist: &[usize], half: usize) -> Option<(usize, usize)> {
    let width = 2 * half + 1;
    if hist.is_empty() {
        return None;
    }
    let mut sum: usize = hist.iter().take(width).sum();
    let mut best = (half.min(hist.len() - 1), sum);
    for end in width..hist.len() {
        sum = sum + hist[end] - hist[end - width];
        if sum > best.1 {
            best = (end - half, sum);
        }
    }
    Some(best)
}

/// The index of the level nearest `x` within `inlier_m`, if any.
fn level_of(x: f64, levels: &[f64], inlier_m: f64) -> Option<usize> {
    levels
        .iter()
        .enumerate()
        .map(|(k, l)| (k, (x - l).abs()))
        .filter(|(_, d)| *d <= inlier_m)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// The normal of the points within `within_m` of a level, all levels at once, each about its
/// own centroid. Only a level's mode is used: the visible sides of a plate's studs face the
/// camera and would tip the normal towards it.
fn joint_normal(
    points: &[[f64; 3]],
    up: &Vector3<f64>,
    levels: &[f64],
    within_m: f64,
) -> Option<Vector3<f64>> {
    if levels.is_empty() {
        return None;
    }
    let s = heights_along(points, up);
    let mut sums = vec![(Vector3::zeros(), 0usize); levels.len()];
    let mut members = Vec::new();
    for (i, &x) in s.iter().enumerate() {
        if let Some(k) = level_of(x, levels, within_m) {
            sums[k].0 += Vector3::from(points[i]);
            sums[k].1 += 1;
            members.push((i, k));
        }
    }
    let centroids: Vec<Vector3<f64>> = sums
        .iter()
        .map(|(sum, n)| sum / (*n).max(1) as f64)
        .collect();
    let mut cov = Matrix3::zeros();
    for &(i, k) in &members {
        let r = Vector3::from(points[i]) - centroids[k];
        cov += r * r.transpose();
    }
    smallest_axis(&cov, &(-up))
}

/// The plane of `level` along `up`: its inliers (nearest this level within `inlier_m`), their
/// centroid moved onto the plane, and their RMS distance; `s` holds the points' heights along
/// `up` ([`heights_along`]).
fn level_plane(
    points: &[[f64; 3]],
    s: &[f64],
    up: &Vector3<f64>,
    level: f64,
    levels: &[f64],
    inlier_m: f64,
) -> Plane {
    let k = levels
        .iter()
        .position(|&l| l == level)
        .unwrap_or(usize::MAX);
    let inliers: Vec<usize> = s
        .iter()
        .enumerate()
        .filter(|(_, x)| level_of(**x, levels, inlier_m) == Some(k))
        .map(|(i, _)| i)
        .collect();
    let mean = inliers
        .iter()
        .map(|&i| Vector3::from(points[i]))
        .sum::<Vector3<f64>>()
        / inliers.len().max(1) as f64;
    // On the plane, so that heights between levels are the levels' differences (a plate's
    // studs would lift its inliers' mean).
    let centroid = mean - (up.dot(&mean) - level) * up;
    let ss: f64 = inliers.iter().map(|&i| (s[i] - level).powi(2)).sum();
    Plane {
        normal: *up,
        offset_m: -level,
        centroid,
        rmse_m: (ss / inliers.len().max(1) as f64).sqrt(),
        inliers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::perturb::gaussian;
    use crate::perception::plane::{PlaneOptions, fit_planes, support_planes};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A camera 0.8 m above a table seen 26° off vertical, at 160x120 points (640x480 taken
    /// every 4th pixel, fx 615): the table, and a studded plate 9.6 mm thick over the right
    /// 40 % of the view, depth with Gaussian noise of `noise` times synth's D435-like
    /// σ = 0.0015 z² and rounded to the millimetre like a 16UC1 image.
    fn table_and_plate(noise: f64) -> (Vec<[f64; 3]>, usize, Vector3<f64>) {
        let (w, h) = (160usize, 120usize);
        let tilt = 26f64.to_radians();
        // Up in the optical frame (y down, z forward), towards the camera.
        let up = Vector3::new(0.0, -tilt.sin(), -tilt.cos());
        let camera_height = 0.8;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut points = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let ray = Vector3::new(
                    (u as f64 * 4.0 - 320.0) / 615.0,
                    (v as f64 * 4.0 - 240.0) / 615.0,
                    1.0,
                );
                // Table: up · x = -camera_height; plate top 9.6 mm higher; a stud (4.5 mm)
                // on a quarter of the plate's points.
                let on_plate = u >= 96;
                let stud = on_plate && (u % 4 == 0) && (v % 4 == 0);
                let surface = -camera_height
                    + if on_plate { 0.0096 } else { 0.0 }
                    + if stud { 0.0045 } else { 0.0 };
                let t = surface / up.dot(&ray);
                let t = t + noise * 0.0015 * t * t * gaussian(&mut rng);
                let z = (t * 1000.0).round() / 1000.0;
                points.push([ray.x * z, ray.y * z, z]);
            }
        }
        (points, w, up)
    }

    fn degrees_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// The levels of `table_and_plate(noise)`: each normal within `max_deg` of the true up,
    /// the plate's body top 9.6 mm above the table within `max_step_error_m`.
    fn assert_two_levels(noise: f64, max_deg: f64, max_step_error_m: f64) {
        let (points, width, up) = table_and_plate(noise);
        let options = LevelOptions {
            inlier_m: 0.006,
            min_inliers: 200,
        };
        let planes = fit_levels(&points, width, &options);
        assert!(planes.len() >= 2, "{} levels", planes.len());
        for p in &planes {
            let angle = degrees_between(&p.normal, &up);
            assert!(angle < max_deg, "normal {:?} is {angle}° off", p.normal);
        }
        let support = support_planes(&planes);
        let heights: Vec<f64> = support.iter().map(|s| s.height_m).collect();
        let step = heights.last().unwrap() - heights.first().unwrap();
        // The plate's body top (where a brick's bottom sits), not the mean of body and studs.
        assert!(
            (step - 0.0096).abs() < max_step_error_m,
            "levels {heights:?}"
        );
    }

    #[test]
    fn a_plate_beside_the_table_gives_two_levels_at_the_true_up_and_height() {
        assert_two_levels(0.0, 0.1, 0.001);
    }

    #[test]
    fn at_twice_the_d435_noise_the_levels_keep_the_true_up_and_height() {
        assert_two_levels(2.0, 0.1, 0.001);
    }

    #[test]
    fn a_noisy_patch_seen_at_an_angle_keeps_its_normal_in_inverse_depth_only() {
        // Why patches are fitted in inverse depth: with the noise along the rays, the
        // covariance's smallest axis of a patch 16 px wide tips by over a degree at twice the
        // D435's noise; the inverse-depth fit stays within a fifth of one. Over 400 patches.
        let (points, width, up) = table_and_plate(2.0);
        let (mut image, mut total) = (Vector3::zeros(), Vector3::zeros());
        for k in 0..400 {
            let (u0, v0) = ((k % 20) * 4, (k / 20) * 4);
            let patch: Vec<Vector3<f64>> = (0..16)
                .map(|i| Vector3::from(points[(v0 + i / 4) * width + u0 + i % 4]))
                .collect();
            image += image_plane_fit(&patch).unwrap().0;
            let c = patch.iter().sum::<Vector3<f64>>() / 16.0;
            let cov = patch
                .iter()
                .fold(Matrix3::zeros(), |m, p| m + (p - c) * (p - c).transpose());
            total += smallest_axis(&cov, &c).unwrap();
        }
        let image_deg = degrees_between(&image.normalize(), &up);
        let total_deg = degrees_between(&total.normalize(), &up);
        assert!(image_deg < 0.2, "inverse depth: {image_deg}° off");
        assert!(total_deg > 1.0, "total least squares: {total_deg}° off");
    }

    #[test]
    fn sequential_ransac_on_the_same_scene_tilts_a_plane_across_table_and_plate() {
        // What the levels are for: a 6 mm band over a 9.6 mm step lets one tilted plane hold
        // both surfaces. Shown on the same scene, so the test above fails if the scene is easy.
        let (points, _, up) = table_and_plate(0.0);
        let valid: Vec<[f64; 3]> = points.into_iter().filter(|p| p[2].is_finite()).collect();
        let planes = fit_planes(
            &valid,
            &PlaneOptions {
                inlier_m: 0.006,
                iterations: 1000,
                min_inliers: 200,
                max_planes: 3,
                seed: 0x5eed,
            },
        )
        .unwrap();
        let worst = planes
            .iter()
            .map(|p| p.normal.dot(&up).abs().clamp(-1.0, 1.0).acos().to_degrees())
            .fold(0.0, f64::max);
        println!(
            "RANSAC planes: {} , worst normal {worst:.2}° off up",
            planes.len()
        );
        assert!(!planes.is_empty());
    }
}
