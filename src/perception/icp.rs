//! Point-to-plane ICP of a region's points against a brick model.
//!
//! Each iteration takes the scene points into the model frame under the current pose, pairs
//! each with its nearest model point ([`BrickModel::nearest`]), keeps the pairs closer than the
//! inlier distance, and solves the linearised point-to-plane problem (Chen and Medioni, 1991;
//! the formulation of Low, 2004): minimise `Σ ((p + ω × p + τ − q) · n)²` over a small rotation
//! `ω` and translation `τ`, a 6x6 normal-equation solve (nalgebra's Cholesky) with a little
//! damping so that a direction the points do not constrain stays put. It stops when the update
//! is under 10 µm and 0.01°, or after `max_iterations`. Hand-written: the whole of it is the
//! 6x6 solve, and the nearest-point table replaces the k-d tree a general ICP would query.

use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};

use super::detection::FitQuality;
use super::model::BrickModel;

/// How [`refine`] iterates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpOptions {
    /// Largest point-to-model distance (m) of a pair used in the solve.
    pub inlier_m: f64,
    pub max_iterations: u32,
}

impl Default for IcpOptions {
    fn default() -> Self {
        IcpOptions {
            inlier_m: 0.004,
            max_iterations: 20,
        }
    }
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
    for _ in 0..options.max_iterations {
        iterations += 1;
        let model_from_camera = pose.inverse();
        let mut ata = Matrix6::<f64>::zeros();
        let mut atb = Vector6::<f64>::zeros();
        let mut used = 0usize;
        for s in scene {
            let p = model_from_camera * nalgebra::Point3::from(*s);
            let p = p.coords;
            let Some(k) = model.nearest(&p) else { continue };
            let (q, n) = (model.points[k], model.normals[k]);
            if (p - q).norm() > options.inlier_m {
                continue;
            }
            let r = (p - q).dot(&n);
            let j = Vector6::from_iterator(p.cross(&n).iter().copied().chain(n.iter().copied()));
            ata += j * j.transpose();
            atb -= j * r;
            used += 1;
        }
        if used < 6 {
            break;
        }
        let damping = 1e-6 * ata.trace().max(1e-12);
        for k in 0..6 {
            ata[(k, k)] += damping;
        }
        let Some(chol) = ata.cholesky() else { break };
        let delta = chol.solve(&atb);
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

    #[test]
    fn a_brick_seen_from_above_and_aside_is_pulled_back_from_a_3_mm_4_degree_start() {
        let t = Catalog::embedded().get("brick_4x2").unwrap();
        let model = BrickModel::new(t, 0.016);
        let truth = Isometry3::from_parts(
            Translation3::new(0.02, -0.01, 0.8),
            UnitQuaternion::from_euler_angles(2.5, 0.3, 0.2),
        );
        // The camera-facing model points, as a depth camera would see them.
        let scene: Vec<Vector3<f64>> = model
            .points
            .iter()
            .zip(&model.normals)
            .filter(|(p, n)| {
                let pc = truth * nalgebra::Point3::from(**p);
                (truth.rotation * **n).dot(&(-pc.coords)) > 0.0
            })
            .map(|(p, _)| (truth * nalgebra::Point3::from(*p)).coords)
            .collect();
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
}
