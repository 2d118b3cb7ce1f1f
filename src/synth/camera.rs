//! The synth camera: a fixed pinhole camera like the colour stream of a RealSense D435, with
//! depth aligned to it.
//!
//! This module owns [`CameraModel`] (size, intrinsics, rate, `base_from_optical`), its
//! `sensor_msgs/CameraInfo` matrices ([`CameraModel::k`], [`CameraModel::p`]; plumb_bob with
//! zero distortion) and [`CameraModel::look_at`] to aim it. Pixel convention (OpenCV / ROS):
//! integer pixel coordinates are pixel centres, so a point projecting to (u, v) lands in pixel
//! (round(u), round(v)).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::render::RenderError;

/// Largest image side the renderer accepts (px).
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;
/// Focal length of the D435 colour stream at 640x480 (px).
pub const D435_FX_AT_640_PX: f64 = 615.0;

/// Pinhole camera, optical frame x right, y down, z forward (ROS camera_color_optical_frame).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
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
    ) -> Result<Self, RenderError> {
        let f = D435_FX_AT_640_PX * f64::from(width) / 640.0;
        let cam = CameraModel {
            width,
            height,
            fx: f,
            fy: f,
            cx: 0.5 * f64::from(width),
            cy: 0.5 * f64::from(height),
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

    /// K (row-major 3x3) as sensor_msgs/CameraInfo wants it.
    pub fn k(&self) -> [f64; 9] {
        [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]
    }

    /// P (row-major 3x4) as sensor_msgs/CameraInfo wants it (monocular: Tx = Ty = 0).
    pub fn p(&self) -> [f64; 12] {
        [
            self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ]
    }

    /// Distortion coefficients D (plumb_bob, all zero).
    pub fn d(&self) -> [f64; 5] {
        [0.0; 5]
    }

    /// The distortion model name for CameraInfo.
    pub fn distortion_model(&self) -> &'static str {
        "plumb_bob"
    }

    /// Pixel coordinates (u, v) and optical z (m) of a base-frame point; `None` behind the
    /// camera (z <= 0).
    pub fn project(&self, point_in_base: [f64; 3]) -> Option<([f64; 2], f64)> {
        let p = self
            .base_from_optical
            .inverse_transform_point(&Point3::from(point_in_base));
        (p.z > 0.0).then(|| {
            (
                [self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy],
                p.z,
            )
        })
    }

    /// Checks what the renderer relies on: a size of 1..=[`MAX_IMAGE_SIDE_PX`] on both sides,
    /// finite positive focal lengths, a finite principal point and rate, a finite pose.
    pub fn validate(&self) -> Result<(), RenderError> {
        let sides_ok = |s: u32| (1..=MAX_IMAGE_SIDE_PX).contains(&s);
        if !sides_ok(self.width) || !sides_ok(self.height) {
            return Err(RenderError::ImageSize {
                width: self.width,
                height: self.height,
                max_side: MAX_IMAGE_SIDE_PX,
            });
        }
        for (name, value) in [("fx", self.fx), ("fy", self.fy), ("rate_hz", self.rate_hz)] {
            if !value.is_finite() || value <= 0.0 {
                return Err(RenderError::InvalidCamera { name, value });
            }
        }
        for (name, value) in [("cx", self.cx), ("cy", self.cy)] {
            if !value.is_finite() {
                return Err(RenderError::InvalidCamera { name, value });
            }
        }
        check_pose("camera base_from_optical", &self.base_from_optical)
    }
}

/// A pose whose translation and rotation are finite and whose quaternion is (nearly) unit.
pub(crate) fn check_pose(what: &'static str, pose: &Isometry3<f64>) -> Result<(), RenderError> {
    let q = pose.rotation.coords;
    let finite = pose
        .translation
        .vector
        .iter()
        .chain(q.iter())
        .all(|v| v.is_finite());
    if finite && (q.norm() - 1.0).abs() < 1e-6 {
        Ok(())
    } else {
        Err(RenderError::BadPose { what })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d435_at_vga_has_the_reference_intrinsics() {
        let cam = CameraModel::d435(640, 480, 30.0, Isometry3::identity()).unwrap();
        assert_eq!(
            cam.k(),
            [615.0, 0.0, 320.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0]
        );
        assert_eq!(cam.p()[2], 320.0);
        assert_eq!(cam.p()[10], 1.0);
        let hd = CameraModel::d435(1280, 720, 30.0, Isometry3::identity()).unwrap();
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
    fn bad_cameras_are_errors() {
        let id = Isometry3::identity();
        assert!(matches!(
            CameraModel::d435(0, 480, 30.0, id),
            Err(RenderError::ImageSize { .. })
        ));
        assert!(matches!(
            CameraModel::d435(9000, 480, 30.0, id),
            Err(RenderError::ImageSize { .. })
        ));
        assert!(CameraModel::d435(640, 480, f64::NAN, id).is_err());
        let nan_pose = CameraModel::look_at([f64::NAN, 0.0, 1.0], [0.0; 3]);
        assert!(matches!(
            CameraModel::d435(640, 480, 30.0, nan_pose),
            Err(RenderError::BadPose { .. })
        ));
    }
}
