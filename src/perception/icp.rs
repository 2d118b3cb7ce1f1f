//! Point-to-plane ICP of a region's points against a brick model.
//!
//! Each iteration takes the scene points into the model frame under the current pose, pairs
//! each with its nearest model point ([`BrickModel::nearest`]), keeps the pairs closer than the
//! inlier distance, and solves the linearised point-to-plane problem (Chen and Medioni, 1991;
//! the formulation of Low, 2004): minimise `Σ ((p + ω × p + τ − q) · n)²` over a small rotation
//! `ω` and translation `τ`, a 6x6 normal-equation solve (nalgebra's Cholesky) with a little
//! damping so that a direction the points do not constrain stays put. It stops when the fit has
//! settled (the same inliers, their RMSE changed by under 1 %: Open3D's relative fitness and
//! RMSE test, looser than its 1e-6), when the update is under 10 µm and 0.01°, or after
//! `max_iterations`. Stopping once settled, not at the fixed point, keeps a weakly constrained
//! direction (a brick's slide along its top face, where few side points hold it) near the start
//! pose's estimate, which is better there than where the correspondences drift to: on the
//! Open3D bench's cases (`benches/perception_open3d.sh`) it cuts the median error from 0.38 to
//! 0.26 mm and the iterations from 11.7 to 6.8. Hand-written: the whole of it is the 6x6
//! solve, and the nearest-point table replaces the k-d tree a general ICP would query.

use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};

use super::detection::FitQuality;
use super::model::BrickModel;

/// How [`refine`] iterates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpOptions {
    /// Largest point-to-model distance (m) of a pair used in the solve.
    pub inlier_m: f64,
    pub max_iterations: u32,
    /// Stop once an iteration keeps the same inliers and their RMSE changes by less than this
    /// fraction of it; 0 runs to the update-size test.
    pub settled_rmse_change: f64,
}

/// [`IcpOptions::settled_rmse_change`]'s default.
pub const SETTLED_RMSE_CHANGE: f64 = 0.01;

impl Default for IcpOptions {
    fn default() -> Self {
        IcpOptions {
            inlier_m: 0.004,
            max_iterations: 20,
            settled_rmse_change: SETTLED_RMSE_CHANGE,
        }
    }
}

/// The normal equations of one iteration: the upper triangle of `JᵀJ` (row by row), `-Jᵀr`,
/// the inlier count and their sum of squared residuals.
#[derive(Default)]
struct Normal {
    upper: [f64; 21],
    rhs: [f64; 6],
    used: usize,
    sum_sq: f64,
}

impl Normal {
    fn add(&mut self, j: &[f64; 6], r: f64) {
        let mut t = 0;
        for a in 0..6 {
            for b in a..6 {
                self.upper[t] += j[a] * j[b];
                t += 1;
            }
            self.rhs[a] -= j[a] * r;
        }
        self.used += 1;
        self.sum_sq += r * r;
    }

    /// The damped solve for `[ω, τ]`, `None` where the system is singular.
    fn solve(&self) -> Option<Vector6<f64>> {
        let mut ata = Matrix6::<f64>::zeros();
        let mut t = 0;
        for a in 0..6 {
            for b in a..6 {
                ata[(a, b)] = self.upper[t];
                ata[(b, a)] = self.upper[t];
                t += 1;
            }
        }
        let damping = 1e-6 * ata.trace().max(1e-12);
        for k in 0..6 {
            ata[(k, k)] += damping;
        }
        Some(
            ata.cholesky()?
                .solve(&Vector6::from_column_slice(&self.rhs)),
        )
    }
}

/// The normal equations of `scene` against `model` with the scene taken into the model frame
/// by `model_from_camera`.
fn normal_equations(
    model: &BrickModel,
    scene: &[Vector3<f64>],
    model_from_camera: &Isometry3<f64>,
    inlier_m: f64,
) -> Normal {
    let rotation = model_from_camera.rotation.to_rotation_matrix().into_inner();
    let shift = model_from_camera.translation.vector;
    let inlier_sq = inlier_m * inlier_m;
    let mut normal = Normal::default();
    for s in scene {
        let p = rotation * s + shift;
        let Some(k) = model.nearest(&p) else { continue };
        let (q, n) = (&model.points[k], &model.normals[k]);
        let d = p - q;
        if d.norm_squared() > inlier_sq {
            continue;
        }
        let c = p.cross(n);
        normal.add(&[c.x, c.y, c.z, n.x, n.y, n.z], d.dot(n));
    }
    normal
}

/// `camera_from_model` refined so that `scene` (camera frame) lies on `model`, with the fit's
/// quality at the result.
pub fn refine(
    model: &BrickModel,
    scene: &[Vector3<f64>],
    camera_from_model: Isometry3<f64>,
    options: &IcpOptions,
) -> (Isometry3<f64>, FitQuality) {
    let mut pose = camera_from_model;
    let mut iterations = 0;
    let mut previous: Option<(usize, f64)> = None;
    for _ in 0..options.max_iterations {
        iterations += 1;
        let model_from_camera = pose.inverse();
        let normal = normal_equations(model, scene, &model_from_camera, options.inlier_m);
        if normal.used < 6 {
            break;
        }
        let rmse = (normal.sum_sq / normal.used as f64).sqrt();
        if previous.is_some_and(|(used, last)| {
            used == normal.used && (last - rmse).abs() < options.settled_rmse_change * rmse
        }) {
            break;
        }
        previous = Some((normal.used, rmse));
        let Some(delta) = normal.solve() else { break };
        let omega = Vector3::new(delta[0], delta[1], delta[2]);
        let tau = Vector3::new(delta[3], delta[4], delta[5]);
        // The update moves scene points in the model frame: model_from_camera ← D · model_from_camera.
        let d = Isometry3::from_parts(
            Translation3::from(tau),
            UnitQuaternion::from_scaled_axis(omega),
        );
        pose = (d * model_from_camera).inverse();
        if tau.norm() < 1e-5 && omega.norm() < 0.01_f64.to_radians() {
            break;
        }
    }
    let quality = fit_quality(model, scene, &pose, options.inlier_m, iterations);
    (pose, quality)
}

/// Inlier fraction and point-to-plane RMSE of `scene` against `model` at `pose`.
pub fn fit_quality(
    model: &BrickModel,
    scene: &[Vector3<f64>],
    camera_from_model: &Isometry3<f64>,
    inlier_m: f64,
    iterations: u32,
) -> FitQuality {
    let inv = camera_from_model.inverse();
    let (mut inliers, mut sum_sq) = (0usize, 0.0);
    for s in scene {
        let p = (inv * nalgebra::Point3::from(*s)).coords;
        let Some(k) = model.nearest(&p) else { continue };
        if (p - model.points[k]).norm() <= inlier_m {
            inliers += 1;
            sum_sq += (p - model.points[k]).dot(&model.normals[k]).powi(2);
        }
    }
    FitQuality {
        inlier_fraction: if scene.is_empty() {
            0.0
        } else {
            inliers as f64 / scene.len() as f64
        },
        rmse_m: if inliers == 0 {
            f64::INFINITY
        } else {
            (sum_sq / inliers as f64).sqrt()
        },
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::catalog::Catalog;
    use crate::model::pose::rot_z;

    /// A 4x2's model, a pose of it seen from above and aside, and its camera-facing model
    /// points there, as a depth camera would see them, each moved along the viewing ray by
    /// `noise(k)` (m) for the k-th point.
    fn seen_brick(noise: impl Fn(usize) -> f64) -> (BrickModel, Isometry3<f64>, Vec<Vector3<f64>>) {
        let t = Catalog::embedded().get("brick_4x2").unwrap();
        let model = BrickModel::new(t, 0.016);
        let truth = Isometry3::from_parts(
            Translation3::new(0.02, -0.01, 0.8),
            UnitQuaternion::from_euler_angles(2.5, 0.3, 0.2),
        );
        let scene: Vec<Vector3<f64>> = model
            .points
            .iter()
            .zip(&model.normals)
            .filter(|(p, n)| {
                let pc = truth * nalgebra::Point3::from(**p);
                (truth.rotation * **n).dot(&(-pc.coords)) > 0.0
            })
            .enumerate()
            .map(|(k, (p, _))| {
                let c = (truth * nalgebra::Point3::from(*p)).coords;
                c + c.normalize() * noise(k)
            })
            .collect();
        (model, truth, scene)
    }

    #[test]
    fn a_brick_seen_from_above_and_aside_is_pulled_back_from_a_3_mm_4_degree_start() {
        let (model, truth, scene) = seen_brick(|_| 0.0);
        let start = Isometry3::from_parts(
            Translation3::new(0.002, 0.002, -0.001),
            rot_z(4f64.to_radians()),
        ) * truth;
        let (pose, q) = refine(
            &model,
            &scene,
            start,
            &IcpOptions {
                inlier_m: 0.008,
                max_iterations: 30,
                settled_rmse_change: SETTLED_RMSE_CHANGE,
            },
        );
        let (dt, dr) = crate::model::pose::pose_distance(&pose, &truth);
        assert!(
            dt < 2e-4 && dr.to_degrees() < 0.2,
            "{dt} m {} deg",
            dr.to_degrees()
        );
        assert!(q.inlier_fraction > 0.99 && q.rmse_m < 1e-4, "{q:?}");
    }

    #[test]
    fn a_noisy_fit_stops_once_settled_where_running_on_takes_more_iterations_for_no_gain() {
        // Depth noise of about 0.8 mm (a fixed pseudo-random sequence), a 1 mm and 3 degree start.
        let (model, truth, scene) =
            seen_brick(|k| 0.0008 * (((k * 7919) % 1000) as f64 / 500.0 - 1.0) * 1.7);
        let start = Isometry3::from_parts(
            Translation3::new(0.001, -0.0005, 0.0005),
            rot_z(3f64.to_radians()),
        ) * truth;
        let run = |settled_rmse_change| {
            refine(
                &model,
                &scene,
                start,
                &IcpOptions {
                    inlier_m: 0.004,
                    max_iterations: 40,
                    settled_rmse_change,
                },
            )
        };
        let (settled, q_settled) = run(SETTLED_RMSE_CHANGE);
        let (run_on, q_run_on) = run(0.0);
        let (dt, dr) = crate::model::pose::pose_distance(&settled, &truth);
        assert!(
            dt < 5e-4 && dr.to_degrees() < 0.5,
            "settled at {dt} m {} deg",
            dr.to_degrees()
        );
        assert!(
            q_settled.iterations < q_run_on.iterations,
            "settled after {} iterations, ran on for {}",
            q_settled.iterations,
            q_run_on.iterations
        );
        let (dt_on, _) = crate::model::pose::pose_distance(&run_on, &truth);
        assert!(
            q_settled.rmse_m < q_run_on.rmse_m * 1.05 && dt < dt_on + 2e-4,
            "settled {q_settled:?} at {dt} m; ran on {q_run_on:?} at {dt_on} m"
        );
    }
}
