//! Pose helpers every stage shares: checks (finite, rigid), the distance between two poses, the
//! few pose constructors the cell needs (a yaw about base z, a tool pointing down), and the
//! conversion to and from the `(position, [x, y, z, w])` pairs ROS messages carry.
//!
//! Poses are `nalgebra::Isometry3<f64>` named `frame_from_frame` (DESIGN.md). Nothing here
//! panics: a non-finite input gives `false` or `None`, or a non-finite pose that
//! [`pose_is_rigid`] rejects.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// How far a quaternion's norm may be from 1 in a rigid pose (rounding in a writer or reader).
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

/// True when every translation and quaternion component is finite.
pub fn pose_is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
}

/// True when the pose is finite and its quaternion (nearly) unit: a rigid motion.
pub fn pose_is_rigid(pose: &Isometry3<f64>) -> bool {
    pose_is_finite(pose) && (pose.rotation.coords.norm() - 1.0).abs() < UNIT_QUATERNION_TOLERANCE
}

/// Position distance (m) and rotation angle (rad) between two poses.
pub fn pose_distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let position_m = (a.translation.vector - b.translation.vector).norm();
    let rotation_rad = a.rotation.angle_to(&b.rotation);
    (position_m, rotation_rad)
}

/// A rotation of `angle_rad` about x.
pub fn rot_x(angle_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle_rad)
}

/// A rotation of `angle_rad` about z.
pub fn rot_z(angle_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle_rad)
}

/// The pose at `point_m` turned `yaw_rad` about z (a brick lying flat, a plate).
pub fn yaw_pose(point_m: [f64; 3], yaw_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(Vector3::from(point_m)), rot_z(yaw_rad))
}

/// A tool pose at `point_m` pointing straight down: a half turn about x, then `yaw_rad` about
/// the parent's z (its z is the parent's −z, its x the parent's x turned by the yaw).
pub fn tool_down_pose(point_m: [f64; 3], yaw_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(point_m)),
        rot_z(yaw_rad) * rot_x(PI),
    )
}

/// Position and quaternion `[x, y, z, w]`, as `geometry_msgs/Pose` and `Transform` carry them.
pub fn to_position_xyzw(pose: &Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    let t = pose.translation.vector;
    let q = pose.rotation.coords;
    ([t.x, t.y, t.z], [q.x, q.y, q.z, q.w])
}

/// The pose of a position and quaternion `[x, y, z, w]`; the quaternion is normalised.
/// `None` when anything is non-finite or the quaternion is (nearly) zero.
pub fn from_position_xyzw(position: [f64; 3], xyzw: [f64; 4]) -> Option<Isometry3<f64>> {
    if position.iter().chain(&xyzw).any(|v| !v.is_finite()) {
        return None;
    }
    let [x, y, z, w] = xyzw;
    let q = Quaternion::new(w, x, y, z);
    let norm = q.norm();
    if norm < 1e-9 {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::from(Vector3::from(position)),
        UnitQuaternion::new_unchecked(q / norm),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_and_rigid_checks_reject_nan_and_non_unit_quaternions() {
        let good = yaw_pose([0.1, 0.2, 0.3], 0.4);
        assert!(pose_is_finite(&good) && pose_is_rigid(&good));
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(!pose_is_finite(&nan) && !pose_is_rigid(&nan));
        let stretched = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::new_unchecked(Quaternion::new(2.0, 0.0, 0.0, 0.0)),
        );
        assert!(pose_is_finite(&stretched) && !pose_is_rigid(&stretched));
    }

    #[test]
    fn tool_down_points_z_down_and_turns_its_x_by_the_yaw() {
        let tool = tool_down_pose([0.4, 0.0, 0.2], 0.5);
        assert!((tool.rotation * Vector3::z() - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        let x = tool.rotation * Vector3::x();
        assert!((x - Vector3::new(0.5f64.cos(), 0.5f64.sin(), 0.0)).norm() < 1e-12);
        assert_eq!(tool.translation.vector, Vector3::new(0.4, 0.0, 0.2));
    }

    #[test]
    fn yaw_pose_turns_about_z_only() {
        let p = yaw_pose([1.0, 2.0, 3.0], 0.3);
        assert!((p.rotation.angle() - 0.3).abs() < 1e-12);
        assert!((p.rotation * Vector3::z() - Vector3::z()).norm() < 1e-15);
        let (dp, dr) = pose_distance(&p, &yaw_pose([1.0, 2.0, 3.05], 0.3));
        assert!((dp - 0.05).abs() < 1e-12 && dr == 0.0);
    }

    #[test]
    fn position_xyzw_round_trips_and_refuses_garbage() {
        let p = tool_down_pose([0.3, -0.2, 0.1], 1.1);
        let (t, q) = to_position_xyzw(&p);
        let back = from_position_xyzw(t, q).unwrap();
        let (dp, dr) = pose_distance(&p, &back);
        assert!(dp < 1e-15 && dr < 1e-12);
        assert!(from_position_xyzw([0.0; 3], [0.0; 4]).is_none());
        assert!(from_position_xyzw([f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]).is_none());
        let scaled = from_position_xyzw([0.0; 3], [0.0, 0.0, 0.0, 2.0]).unwrap();
        assert!(pose_is_rigid(&scaled));
    }
}
