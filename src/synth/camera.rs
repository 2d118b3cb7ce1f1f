//! The synth camera: a fixed pinhole camera like the colour stream of a RealSense D435, with
//! depth aligned to it.
//!
//! This module owns [`CameraModel`]: the shared [`PinholeCamera`] (size and intrinsics, and the
//! `CameraInfo` written from them) plus what only a synthetic camera has, its frame rate and
//! its fixed `base_from_optical`; [`CameraModel::d435`] to make one, [`CameraModel::look_at`]
//! to aim it and [`CameraModel::moved`] to perturb its placement (shift, then pitch, in its own
//! frame). It depends on no renderer: bad values are a [`CameraError`].

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::model::camera::{CameraError, PinholeCamera};
use crate::model::pose::{pose_is_rigid, rot_x};

/// Focal length of the D435 colour stream at 640x480 (px).
pub const D435_FX_AT_640_PX: f64 = 615.0;

/// A fixed pinhole camera with its rate and pose; optical frame x right, y down, z forward (ROS
/// `camera_color_optical_frame`).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    pub intrinsics: PinholeCamera,
    pub rate_hz: f64,
    pub base_from_optical: Isometry3<f64>,
}

impl CameraModel {
    /// D435-like colour intrinsics scaled to width x height (square pixels, fx = fy =
    /// 615 · width / 640; principal point at the image centre: at 640x480 fx = fy = 615,
    /// cx = 320, cy = 240).
    pub fn d435(
        width: u32,
        height: u32,
        rate_hz: f64,
        base_from_optical: Isometry3<f64>,
    ) -> Result<Self, CameraError> {
        let f = D435_FX_AT_640_PX * f64::from(width) / 640.0;
        let cam = CameraModel {
            intrinsics: PinholeCamera {
                width,
                height,
                fx: f,
                fy: f,
                cx: 0.5 * f64::from(width),
                cy: 0.5 * f64::from(height),
            },
            rate_hz,
            base_from_optical,
        };
        cam.validate()?;
        Ok(cam)
    }

    /// `base_from_optical` of a camera at `eye_m` looking at `target_m` (base frame, z up):
    /// optical z towards the target, image up (−y) as close to base +z as the view allows, so
    /// image x (right) lies horizontal. Looking straight down (or up), image up is base +x.
    /// Equal points look straight down; non-finite input gives a non-finite pose, which
    /// [`CameraModel::validate`] rejects.
    pub fn look_at(eye_m: [f64; 3], target_m: [f64; 3]) -> Isometry3<f64> {
        let eye = Vector3::from(eye_m);
        let forward = Vector3::from(target_m) - eye;
        let z = forward
            .try_normalize(1e-12)
            .unwrap_or_else(|| -Vector3::z());
        let up = if z.cross(&Vector3::z()).norm() > 1e-6 {
            Vector3::z()
        } else {
            Vector3::x()
        };
        // x right = forward × up; y down = z × x.
        let x = z.cross(&up).try_normalize(1e-12).unwrap_or_else(Vector3::y);
        let y = z.cross(&x);
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Isometry3::from_parts(
            Translation3::from(eye),
            UnitQuaternion::from_rotation_matrix(&rotation),
        )
    }

    /// The same camera moved by `shift_m` along its own optical axes (x right, y down, z
    /// forward), then pitched by `tilt_rad` about its own (moved) x axis: `base_from_optical ·
    /// T(shift) · Rx(tilt)`. A positive tilt turns the view up (optical z towards image −y).
    /// Zero shift and tilt give the camera unchanged.
    pub fn moved(&self, shift_m: [f64; 3], tilt_rad: f64) -> CameraModel {
        let [x, y, z] = shift_m;
        let shift = Isometry3::translation(x, y, z);
        let tilt = Isometry3::from_parts(Translation3::identity(), rot_x(tilt_rad));
        CameraModel {
            base_from_optical: self.base_from_optical * shift * tilt,
            ..self.clone()
        }
    }

    /// Pixel coordinates (u, v) and optical z (m) of a base-frame point; `None` behind the
    /// camera (z <= 0).
    pub fn project(&self, point_in_base: [f64; 3]) -> Option<([f64; 2], f64)> {
        let p = self
            .base_from_optical
            .inverse_transform_point(&Point3::from(point_in_base));
        let uv = self.intrinsics.project([p.x, p.y, p.z])?;
        Some((uv, p.z))
    }

    /// Checks what the renderer relies on: valid intrinsics (see
    /// [`PinholeCamera::validate`]), a finite positive rate, a finite rigid pose.
    pub fn validate(&self) -> Result<(), CameraError> {
        self.intrinsics.validate()?;
        if !self.rate_hz.is_finite() || self.rate_hz <= 0.0 {
            return Err(CameraError::NotPositive {
                name: "rate_hz",
                value: self.rate_hz,
            });
        }
        if !pose_is_rigid(&self.base_from_optical) {
            return Err(CameraError::BadPose {
                what: "base_from_optical",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d435_at_vga_has_the_reference_intrinsics() {
        let cam = CameraModel::d435(640, 480, 30.0, Isometry3::identity()).unwrap();
        assert_eq!(
            cam.intrinsics.k(),
            [615.0, 0.0, 320.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0]
        );
        let hd = CameraModel::d435(1280, 720, 30.0, Isometry3::identity())
            .unwrap()
            .intrinsics;
        assert_eq!((hd.fx, hd.cx, hd.cy), (1230.0, 640.0, 360.0));
    }

    #[test]
    fn look_at_points_z_at_target_with_image_up_towards_base_z() {
        let pose = CameraModel::look_at([1.0, 0.0, 0.8], [0.4, 0.0, 0.0]);
        let z = pose.rotation * Vector3::z();
        let expected = Vector3::new(-0.6, 0.0, -0.8).normalize();
        assert!((z - expected).norm() < 1e-12);
        let y_down = pose.rotation * Vector3::y();
        assert!(y_down.z < 0.0, "image down must point down in the world");
        let x_right = pose.rotation * Vector3::x();
        assert!(x_right.z.abs() < 1e-12);
        // Straight down and degenerate input stay orthonormal.
        for (eye, target) in [([0.4, 0.0, 1.0], [0.4, 0.0, 0.0]), ([0.0; 3], [0.0; 3])] {
            let r = CameraModel::look_at(eye, target)
                .rotation
                .to_rotation_matrix();
            assert!((r.matrix() * r.matrix().transpose() - Matrix3::identity()).norm() < 1e-9);
        }
    }

    #[test]
    fn project_centre_point_lands_on_principal_point() {
        let pose = CameraModel::look_at([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]);
        let cam = CameraModel::d435(640, 480, 30.0, pose).unwrap();
        let (uv, z) = cam.project([0.0, 0.0, 0.0]).unwrap();
        assert!((uv[0] - 320.0).abs() < 1e-9 && (uv[1] - 240.0).abs() < 1e-9);
        assert!((z - 1.0).abs() < 1e-12);
        assert!(cam.project([0.0, 0.0, 2.0]).is_none());
    }

    #[test]
    fn moved_shifts_in_the_camera_frame_then_pitches_about_its_x() {
        let pose = CameraModel::look_at([1.0, 0.0, 0.8], [0.4, 0.0, 0.0]);
        let cam = CameraModel::d435(640, 480, 30.0, pose).unwrap();
        assert_eq!(cam.moved([0.0; 3], 0.0), cam);
        let tilt = 10f64.to_radians();
        let moved = cam.moved([0.1, -0.02, 0.03], tilt);
        // The optical centre moves along the old camera axes, by the shift's length.
        let (r, t) = (pose.rotation, pose.translation.vector);
        let centre = moved.base_from_optical.translation.vector;
        let want = t + r * Vector3::new(0.1, -0.02, 0.03);
        assert!((centre - want).norm() < 1e-12, "{centre:?} vs {want:?}");
        // The pitch keeps x (right) and turns the view axis by the tilt towards image up.
        let m = moved.base_from_optical.rotation;
        assert!((m * Vector3::x() - r * Vector3::x()).norm() < 1e-12);
        let (z_old, z_new) = (r * Vector3::z(), m * Vector3::z());
        assert!((z_old.angle(&z_new) - tilt).abs() < 1e-12);
        assert!(
            z_new.dot(&(r * -Vector3::y())) > 0.0,
            "positive tilt looks up"
        );
        assert_eq!(moved.intrinsics, cam.intrinsics);
        assert!(moved.validate().is_ok());
        assert!(cam.moved([f64::NAN, 0.0, 0.0], 0.0).validate().is_err());
    }

    #[test]
    fn bad_cameras_are_errors() {
        let id = Isometry3::identity();
        assert!(matches!(
            CameraModel::d435(0, 480, 30.0, id),
            Err(CameraError::ImageSize { .. })
        ));
        assert!(matches!(
            CameraModel::d435(9000, 480, 30.0, id),
            Err(CameraError::ImageSize { .. })
        ));
        assert!(CameraModel::d435(640, 480, f64::NAN, id).is_err());
        let nan_pose = CameraModel::look_at([f64::NAN, 0.0, 1.0], [0.0; 3]);
        assert!(matches!(
            CameraModel::d435(640, 480, 30.0, nan_pose),
            Err(CameraError::BadPose { .. })
        ));
    }
}
