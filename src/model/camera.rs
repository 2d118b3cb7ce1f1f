//! The pinhole camera model every stage shares: perception projects with it, synth renders and
//! records with it, and neither needs the other to do so.
//!
//! This module owns [`PinholeCamera`] (image size and intrinsics, no pose), built from a
//! `sensor_msgs/CameraInfo` ([`PinholeCamera::from_camera_info`]: its `K`, `width` and
//! `height`) or written into one ([`PinholeCamera::camera_info`]: plumb_bob with zero
//! distortion, `P = [K | 0]`), its projection and back-projection, and [`CameraError`].
//!
//! Conventions (OpenCV / ROS): optical frame x right, y down, z forward; integer pixel
//! coordinates are pixel centres, so a point projecting to (u, v) lands in pixel
//! (round(u), round(v)); depth is optical z, not ray length. Lens distortion is not modelled:
//! a `CameraInfo`'s `D` is not read.

use crate::msg::typed::{CameraInfo, Header, RegionOfInterest};

/// Largest image side accepted (px): bounds every buffer sized by a camera.
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;

/// Why a camera model is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("image size {width}x{height} out of range (1..={max_side} px a side)")]
    ImageSize {
        width: u32,
        height: u32,
        max_side: u32,
    },
    #[error("camera {name} = {value} is not a finite positive value")]
    NotPositive { name: &'static str, value: f64 },
    #[error("camera {name} = {value} is not finite")]
    NotFinite { name: &'static str, value: f64 },
    #[error("camera K = {k:?} is not a pinhole matrix (expected [fx 0 cx; 0 fy cy; 0 0 1])")]
    NotPinhole { k: [f64; 9] },
    #[error("camera {what} is not a finite rigid pose")]
    BadPose { what: &'static str },
}

/// A pinhole camera: `width` x `height` pixels, focal lengths and principal point in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeCamera {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl PinholeCamera {
    /// A checked camera (see [`PinholeCamera::validate`]).
    pub fn new(
        width: u32,
        height: u32,
        [fx, fy]: [f64; 2],
        [cx, cy]: [f64; 2],
    ) -> Result<Self, CameraError> {
        let cam = PinholeCamera {
            width,
            height,
            fx,
            fy,
            cx,
            cy,
        };
        cam.validate()?;
        Ok(cam)
    }

    /// From a row-major 3x3 `K` with zero skew and last row `[0 0 1]`.
    pub fn from_k(width: u32, height: u32, k: &[f64; 9]) -> Result<Self, CameraError> {
        let pinhole_shape = k[1] == 0.0 && k[3] == 0.0 && k[6] == 0.0 && k[7] == 0.0 && k[8] == 1.0;
        if !pinhole_shape {
            return Err(CameraError::NotPinhole { k: *k });
        }
        Self::new(width, height, [k[0], k[4]], [k[2], k[5]])
    }

    /// From a `sensor_msgs/CameraInfo`: its `width`, `height` and `K`.
    pub fn from_camera_info(info: &CameraInfo) -> Result<Self, CameraError> {
        Self::from_k(info.width, info.height, &info.k)
    }

    /// The `sensor_msgs/CameraInfo` of this camera under `header`: plumb_bob with zero
    /// distortion, identity `R`, `P = [K | 0]` (monocular), no binning, full-image ROI.
    pub fn camera_info(&self, header: Header) -> CameraInfo {
        CameraInfo {
            header,
            height: self.height,
            width: self.width,
            distortion_model: "plumb_bob".to_string(),
            d: vec![0.0; 5],
            k: self.k(),
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: self.p(),
            binning_x: 0,
            binning_y: 0,
            roi: RegionOfInterest {
                x_offset: 0,
                y_offset: 0,
                height: 0,
                width: 0,
                do_rectify: false,
            },
        }
    }

    /// K, row-major 3x3.
    pub fn k(&self) -> [f64; 9] {
        [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]
    }

    /// P, row-major 3x4 (monocular: Tx = Ty = 0).
    pub fn p(&self) -> [f64; 12] {
        [
            self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ]
    }

    /// Pixel coordinates (u, v) of a point in the optical frame; `None` behind the camera
    /// (z <= 0) or for a non-finite point.
    pub fn project(&self, point_in_optical: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = point_in_optical;
        let uv = [self.fx * x / z + self.cx, self.fy * y / z + self.cy];
        (z > 0.0 && uv.iter().all(|c| c.is_finite())).then_some(uv)
    }

    /// The point in the optical frame seen at pixel (u, v) with optical depth `z_m`.
    pub fn back_project(&self, uv: [f64; 2], z_m: f64) -> [f64; 3] {
        [
            (uv[0] - self.cx) / self.fx * z_m,
            (uv[1] - self.cy) / self.fy * z_m,
            z_m,
        ]
    }

    /// The pixel (column, row) whose centre is nearest (u, v); `None` outside the image.
    pub fn pixel_at(&self, uv: [f64; 2]) -> Option<[u32; 2]> {
        let [u, v] = uv.map(f64::round);
        let inside =
            u >= 0.0 && v >= 0.0 && u < f64::from(self.width) && v < f64::from(self.height);
        inside.then_some([u as u32, v as u32])
    }

    /// Checks a size of 1..=[`MAX_IMAGE_SIDE_PX`] on both sides, finite positive focal
    /// lengths and a finite principal point.
    pub fn validate(&self) -> Result<(), CameraError> {
        let side_ok = |s: u32| (1..=MAX_IMAGE_SIDE_PX).contains(&s);
        if !side_ok(self.width) || !side_ok(self.height) {
            return Err(CameraError::ImageSize {
                width: self.width,
                height: self.height,
                max_side: MAX_IMAGE_SIDE_PX,
            });
        }
        for (name, value) in [("fx", self.fx), ("fy", self.fy)] {
            if !value.is_finite() || value <= 0.0 {
                return Err(CameraError::NotPositive { name, value });
            }
        }
        for (name, value) in [("cx", self.cx), ("cy", self.cy)] {
            if !value.is_finite() {
                return Err(CameraError::NotFinite { name, value });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vga() -> PinholeCamera {
        PinholeCamera::new(640, 480, [615.0, 615.0], [320.0, 240.0]).unwrap()
    }

    #[test]
    fn camera_info_round_trips_through_k_width_and_height() {
        let cam = PinholeCamera::new(320, 240, [300.5, 301.25], [159.5, 120.0]).unwrap();
        let header = Header {
            stamp_nanos: 7,
            frame_id: "camera_color_optical_frame".into(),
            seq: None,
        };
        let info = cam.camera_info(header.clone());
        assert_eq!(info.header, header);
        assert_eq!(
            info.k,
            [300.5, 0.0, 159.5, 0.0, 301.25, 120.0, 0.0, 0.0, 1.0]
        );
        assert_eq!(
            (info.p[0], info.p[2], info.p[10], info.p[3]),
            (300.5, 159.5, 1.0, 0.0)
        );
        assert_eq!(PinholeCamera::from_camera_info(&info), Ok(cam));
    }

    #[test]
    fn projection_and_back_projection_invert_each_other() {
        let cam = vga();
        assert_eq!(cam.project([0.0, 0.0, 1.0]), Some([320.0, 240.0]));
        let p = [0.1, -0.05, 0.8];
        let uv = cam.project(p).unwrap();
        let back = cam.back_project(uv, p[2]);
        assert!(back.iter().zip(&p).all(|(a, b)| (a - b).abs() < 1e-12));
        assert_eq!(cam.project([0.0, 0.0, -1.0]), None);
        assert_eq!(cam.project([f64::NAN, 0.0, 1.0]), None);
        assert_eq!(cam.pixel_at([639.4, 0.0]), Some([639, 0]));
        assert_eq!(cam.pixel_at([639.6, 0.0]), None);
        assert_eq!(cam.pixel_at([-0.6, 3.0]), None);
    }

    #[test]
    fn bad_intrinsics_are_errors() {
        assert!(matches!(
            PinholeCamera::new(0, 480, [615.0; 2], [0.0; 2]),
            Err(CameraError::ImageSize { .. })
        ));
        assert!(matches!(
            PinholeCamera::new(9000, 480, [615.0; 2], [0.0; 2]),
            Err(CameraError::ImageSize { .. })
        ));
        assert_eq!(
            PinholeCamera::new(64, 48, [f64::INFINITY, 1.0], [0.0; 2]),
            Err(CameraError::NotPositive {
                name: "fx",
                value: f64::INFINITY
            })
        );
        assert!(matches!(
            PinholeCamera::new(64, 48, [1.0; 2], [0.0, f64::NAN]),
            Err(CameraError::NotFinite { name: "cy", .. })
        ));
        let mut k = vga().k();
        k[1] = 0.5;
        assert!(matches!(
            PinholeCamera::from_k(640, 480, &k),
            Err(CameraError::NotPinhole { .. })
        ));
    }
}
