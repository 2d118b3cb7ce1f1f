//! `duplo_batch::perception::plane` through its public API: synthetic point sets with a known
//! plane (noise, outliers, two parallel planes), determinism, degenerate input, and the first
//! frame of every fixture against the planes the recording's own `/tf_static` puts there (the
//! table, base z = 0, and each plate's top face, plate z = 0).

use std::path::{Path, PathBuf};

mod common;

use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::names::frames;
use duplo_batch::perception::{
    DepthRange, Plane, PlaneOptions, depth_points, fit_planes, support_planes,
};
use duplo_batch::pipeline::Pipeline;
use duplo_batch::sync::{RgbdIndex, RgbdOptions, TfBuffer, TfOptions};
use duplo_batch::synth::scene::PLATE_THICKNESS_M;
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn options(inlier_m: f64) -> PlaneOptions {
    PlaneOptions {
        inlier_m,
        iterations: 200,
        min_inliers: 50,
        max_planes: 4,
        seed: 1,
    }
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `count` points on `normal · x + offset = 0` (a 0.4 m square about the foot of the camera's
/// perpendicular) with Gaussian noise `sigma_m` along the normal.
fn noisy_plane(
    normal: Vector3<f64>,
    offset: f64,
    count: usize,
    sigma_m: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<[f64; 3]> {
    let n = normal.normalize();
    let foot = -offset * n;
    let e1 = n.cross(&Vector3::x()).normalize();
    let e2 = n.cross(&e1);
    (0..count)
        .map(|_| {
            let (a, b) = (rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2));
            let p = foot + a * e1 + b * e2 + gaussian(rng) * sigma_m * n;
            [p.x, p.y, p.z]
        })
        .collect()
}

/// Uniform outliers in the box the planes lie in.
fn outliers(count: usize, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    (0..count)
        .map(|_| {
            [
                rng.random_range(-0.3..0.3),
                rng.random_range(-0.3..0.3),
                rng.random_range(0.5..1.1),
            ]
        })
        .collect()
}

/// The truth plane (normal towards the camera, offset) of `z = 0` in `frame`, in the optical
/// frame.
fn truth_plane(optical_from_frame: &Isometry3<f64>) -> (Vector3<f64>, f64) {
    let mut n = optical_from_frame.rotation * Vector3::z();
    let p = (optical_from_frame * Point3::origin()).coords;
    if n.dot(&p) > 0.0 {
        n = -n;
    }
    (n, -n.dot(&p))
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn a_noisy_plane_with_40_percent_outliers_is_found_within_half_a_degree_and_a_millimetre() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let normal = Vector3::new(0.1, -0.6, -0.8).normalize();
    let offset = 0.75;
    let mut points = noisy_plane(normal, offset, 3000, 0.001, &mut rng);
    points.extend(outliers(2000, &mut rng));
    let planes = fit_planes(&points, &options(0.003)).unwrap();
    let p = &planes[0];
    let angle = angle_deg(&p.normal, &normal);
    assert!(angle <= 0.5, "normal off by {angle}°: {:?}", p.normal);
    assert!(
        (p.offset_m - offset).abs() <= 0.001,
        "offset {} m, want {offset}",
        p.offset_m
    );
    // 3000 on the plane (99.7 % within 3 sigma) and a few outliers in the 6 mm slab.
    assert!(
        (2900..3200).contains(&p.inliers.len()),
        "{}",
        p.inliers.len()
    );
    assert!(p.rmse_m < 0.0015, "rmse {}", p.rmse_m);
}

#[test]
fn two_parallel_planes_10_mm_apart_are_both_found_and_both_support() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let normal = Vector3::new(0.0, -0.5, -0.866).normalize();
    let mut points = noisy_plane(normal, 0.80, 3000, 0.001, &mut rng);
    points.extend(noisy_plane(normal, 0.79, 1500, 0.001, &mut rng));
    points.extend(outliers(1000, &mut rng));
    let planes = fit_planes(&points, &options(0.003)).unwrap();
    assert!(planes.len() >= 2, "{planes:?}");
    let offsets: Vec<f64> = planes[..2].iter().map(|p| p.offset_m).collect();
    assert!((offsets[0] - 0.80).abs() < 0.001, "{offsets:?}");
    assert!((offsets[1] - 0.79).abs() < 0.001, "{offsets:?}");
    let support = support_planes(&planes);
    let upper = support
        .iter()
        .find(|s| s.index == 1)
        .expect("plane 1 supports");
    assert!(
        (upper.height_m - 0.010).abs() < 0.001,
        "height {} m",
        upper.height_m
    );
    assert!(support.iter().any(|s| s.index == 0 && s.height_m == 0.0));
}

#[test]
fn the_same_seed_gives_the_same_planes() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut points = noisy_plane(Vector3::new(0.0, 0.0, -1.0), 0.9, 2000, 0.002, &mut rng);
    points.extend(outliers(1500, &mut rng));
    let a = fit_planes(&points, &options(0.004)).unwrap();
    let b = fit_planes(&points, &options(0.004)).unwrap();
    assert!(!a.is_empty());
    assert_eq!(a, b);
}

#[test]
fn degenerate_points_give_no_plane_and_no_panic() {
    let o = PlaneOptions {
        min_inliers: 3,
        ..options(0.003)
    };
    assert_eq!(fit_planes(&[], &o).unwrap(), Vec::<Plane>::new());
    assert!(
        fit_planes(&[[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]], &o)
            .unwrap()
            .is_empty()
    );
    let collinear: Vec<[f64; 3]> = (0..100).map(|i| [f64::from(i) * 0.01, 0.0, 1.0]).collect();
    assert!(fit_planes(&collinear, &o).unwrap().is_empty());
    let same: Vec<[f64; 3]> = vec![[0.1, 0.2, 1.0]; 100];
    assert!(fit_planes(&same, &o).unwrap().is_empty());
    let nan: Vec<[f64; 3]> = vec![[f64::NAN, 0.0, 1.0]; 100];
    assert!(fit_planes(&nan, &o).unwrap().is_empty());
    // NaN among good points is skipped, not propagated.
    let mut mixed: Vec<[f64; 3]> = (0..100)
        .map(|i| [f64::from(i % 10) * 0.01, f64::from(i / 10) * 0.01, 1.0])
        .collect();
    mixed.push([f64::NAN, f64::INFINITY, 1.0]);
    let planes = fit_planes(&mixed, &o).unwrap();
    assert_eq!(planes[0].inliers.len(), 100);
    assert!(planes[0].offset_m.is_finite());
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/fixtures")
        .join(name)
}

/// What the first frame of a fixture gave.
struct FirstFrame {
    /// The truth plane nearest the largest found plane: "table", "assembly_plate", "pick_plate".
    largest_is: &'static str,
    inlier_fraction: f64,
    angle_deg: f64,
    offset_error_m: f64,
    /// Heights (m) of the support planes above the largest.
    support_heights_m: Vec<f64>,
}

/// Fits the first frame of `name` with the shipped pipeline's depth range and iterations and
/// compares the largest found plane with the truth planes from `/tf_static`.
fn first_frame(name: &str, inlier_m: f64) -> FirstFrame {
    first_frame_with(name, inlier_m, |_| {})
}

/// As [`first_frame`], after `perturb` has changed the depth image.
fn first_frame_with(
    name: &str,
    inlier_m: f64,
    perturb: impl FnOnce(&mut image::ImageBuffer<image::Luma<u16>, Vec<u16>>),
) -> FirstFrame {
    let rec = ingest::open(fixture(name), &OpenOptions { strict: true }).unwrap();
    let pipeline = Pipeline::embedded("ur5-realsense").unwrap();
    let p = &pipeline.perception;
    let index = RgbdIndex::build(&rec, &RgbdOptions::default()).unwrap();
    let pair = &index.pairs()[0];
    let mut frame = index.decode_pair(&rec, pair).unwrap();
    let duplo_batch::msg::Pixels::Depth16(depth) = &mut frame.depth else {
        panic!("{name}: the fixture's depth is 16UC1");
    };
    perturb(depth);
    let camera = index.intrinsics(&rec, &pair.depth).unwrap().camera;
    let range = DepthRange {
        min_m: p.depth_min_m,
        max_m: p.depth_max_m,
    };
    let points = depth_points(&frame.depth, &camera, range, 1).unwrap();
    let o = PlaneOptions {
        inlier_m,
        iterations: p.plane_ransac_iterations,
        min_inliers: 500,
        max_planes: 4,
        seed: 0,
    };
    let planes = fit_planes(&points, &o).unwrap();
    let largest = &planes[0];
    let tf = TfBuffer::from_recording(&rec, TfOptions::default()).unwrap();
    let t = pair.depth.stamp_ns;
    let mut best = ("", f64::INFINITY, f64::INFINITY);
    for (label, truth) in [
        ("table", frames::BASE),
        ("assembly_plate", frames::ASSEMBLY_PLATE),
        ("pick_plate", frames::PICK_PLATE),
    ] {
        let optical_from_truth = tf.lookup(frames::CAMERA, truth, t).unwrap();
        let (n, d) = truth_plane(&optical_from_truth);
        let (angle, dist) = (angle_deg(&largest.normal, &n), (largest.offset_m - d).abs());
        if dist < best.2 {
            best = (label, angle, dist);
        }
    }
    FirstFrame {
        largest_is: best.0,
        inlier_fraction: largest.inliers.len() as f64 / points.len() as f64,
        angle_deg: best.1,
        offset_error_m: best.2,
        support_heights_m: support_planes(&planes).iter().map(|s| s.height_m).collect(),
    }
}

#[test]
fn the_largest_plane_of_each_fixtures_first_frame_is_the_table_or_a_plate_top_and_the_plates_support()
 {
    // 3 mm: under half the 4.5 mm stud height and the 9.6 mm plate thickness, above the
    // synth depth noise at about 1 m.
    let mut failures = Vec::new();
    for name in [
        "tier1-ur5-clean.mcap",
        "tier2-panda-missed-grasp.mcap",
        "tier3-panda-offcenter-offset.mcap",
        "tier3-ur5-tilt-insertion.mcap",
    ] {
        let f = first_frame(name, 0.003);
        let heights_mm: Vec<String> = f
            .support_heights_m
            .iter()
            .map(|h| format!("{:.1}", h * 1e3))
            .collect();
        println!(
            "{name}: largest plane = {} top, {:.1} % of the points, {:.3}°, {:.2} mm; \
             support heights {} mm",
            f.largest_is,
            f.inlier_fraction * 100.0,
            f.angle_deg,
            f.offset_error_m * 1e3,
            heights_mm.join(", ")
        );
        let plate_top = f
            .support_heights_m
            .iter()
            .any(|h| (h - PLATE_THICKNESS_M).abs() <= 0.001);
        if f.largest_is == "table" && !plate_top {
            failures.push(format!("{name}: no support plane at the plates' top"));
        }
        if f.angle_deg > 1.0 || f.offset_error_m > 0.003 {
            failures.push(format!(
                "{name}: {} {:.3}° {:.2} mm",
                f.largest_is,
                f.angle_deg,
                f.offset_error_m * 1e3
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// A real sensor's depth noise on top of synth's: holes (a third of the pixels read 0, as a
/// structured-light or stereo camera drops pixels at edges and on dark or shiny surfaces) and
/// Gaussian noise growing with the square of the distance, at twice a D435's RMS error
/// (Intel's formula, about 3.6 mm at 1 m; doubled here).
fn real_sensor_depth(depth: &mut image::ImageBuffer<image::Luma<u16>, Vec<u16>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for p in depth.pixels_mut() {
        if p.0[0] == 0 {
            continue;
        }
        if rng.random_range(0.0..1.0) < 1.0 / 3.0 {
            p.0[0] = 0;
            continue;
        }
        let z_m = f64::from(p.0[0]) * 1e-3;
        let noisy = z_m + gaussian(&mut rng) * 2.0 * 0.0036 * z_m * z_m;
        p.0[0] = (noisy * 1e3).round().clamp(1.0, 65535.0) as u16;
    }
}

#[test]
fn the_table_is_still_found_in_depth_with_holes_and_twice_a_d435s_noise() {
    // The shipped pipeline's own 6 mm inlier distance (sized for a real D435).
    let pipeline = Pipeline::embedded("ur5-realsense").unwrap();
    let mut failures = Vec::new();
    for name in [
        "tier1-ur5-clean.mcap",
        "tier2-panda-missed-grasp.mcap",
        "tier3-panda-offcenter-offset.mcap",
        "tier3-ur5-tilt-insertion.mcap",
    ] {
        let f = first_frame_with(name, pipeline.perception.plane_inlier_m, real_sensor_depth);
        println!(
            "{name}, perturbed: largest plane = {} top, {:.1} % of the points, {:.3}°, {:.2} mm",
            f.largest_is,
            f.inlier_fraction * 100.0,
            f.angle_deg,
            f.offset_error_m * 1e3
        );
        if f.largest_is != "table" || f.angle_deg > 1.0 || f.offset_error_m > 0.003 {
            failures.push(format!(
                "{name}: {} {:.3}° {:.2} mm",
                f.largest_is,
                f.angle_deg,
                f.offset_error_m * 1e3
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// The TUM RGB-D depth frame Open3D ships (a real Kinect: value / 5000 = metres) with the
/// PrimeSense intrinsics Open3D reads it with, as optical-frame points.
fn tum_points() -> Vec<[f64; 3]> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/external/open3d-rgbd");
    let raw = image::open(dir.join("RGBD/other_formats/TUM_depth.png"))
        .unwrap()
        .into_luma16();
    let (w, h) = raw.dimensions();
    // TUM's 1/5000 m to the 1/1000 m of 16UC1.
    let mm = image::ImageBuffer::from_fn(w, h, |u, v| {
        image::Luma([(f64::from(raw.get_pixel(u, v).0[0]) / 5.0).round() as u16])
    });
    let camera =
        duplo_batch::model::camera::PinholeCamera::new(w, h, [525.0, 525.0], [319.5, 239.5])
            .unwrap();
    let range = DepthRange {
        min_m: 0.3,
        max_m: 4.0,
    };
    depth_points(&duplo_batch::msg::Pixels::Depth16(mm), &camera, range, 2).unwrap()
}

#[test]
fn a_real_kinect_frame_gives_a_dominant_plane_whose_fit_numpy_reproduces() {
    let points = tum_points();
    let o = PlaneOptions {
        inlier_m: 0.01,
        iterations: 1000,
        min_inliers: 500,
        max_planes: 3,
        seed: 0,
    };
    let planes = fit_planes(&points, &o).unwrap();
    let largest = &planes[0];
    let fraction = largest.inliers.len() as f64 / points.len() as f64;
    println!(
        "TUM frame: {} points, largest plane {:.1} % of them, rmse {:.2} mm, normal {:?}, offset {:.3} m",
        points.len(),
        fraction * 100.0,
        largest.rmse_m * 1e3,
        largest.normal.as_slice(),
        largest.offset_m
    );
    // Measured: 14.1 % of 61 094 points (the floor, seen from 1.75 m), rmse 5.5 mm in the
    // 10 mm band (a Kinect's noise at that range is several mm).
    assert!(fraction > 0.10, "{fraction}");
    assert!(
        largest.normal.y < -0.8,
        "the floor's normal points up, which is -y in the optical frame: {:?}",
        largest.normal
    );
    // The least-squares refit of the same inliers by numpy's SVD (an independent peer).
    let inliers: Vec<[f64; 3]> = largest.inliers.iter().map(|&i| points[i]).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("points.json");
    std::fs::write(&path, serde_json::to_vec(&inliers).unwrap()).unwrap();
    let theirs: serde_json::Value =
        common::peer_json("numpy", "peers/plane_lstsq.py", &[path.as_os_str()]);
    let n: Vec<f64> = serde_json::from_value(theirs["normal"].clone()).unwrap();
    let n = Vector3::new(n[0], n[1], n[2]);
    let offset = theirs["offset"].as_f64().unwrap();
    assert!(angle_deg(&largest.normal, &n) < 0.01, "{n:?}");
    assert!((largest.offset_m - offset).abs() < 1e-4, "{offset}");
}
