//! What the per-frame stages hand the tracker, the queries and the writers: one [`Detection`]
//! per brick instance of one RGB-D frame, with its class, its 6D pose (camera and base frames),
//! the quality of the fit and its relation to the gripper.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// How a detection relates to the gripper, whose pose in the camera frame is known from TF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GripperRelation {
    /// Nowhere near the gripper.
    Free,
    /// Between the fingers: the brick being carried.
    Held,
    /// Next to the gripper's silhouette: partly hidden by it, so its visible fraction is low
    /// for a reason that is not the brick's absence.
    Occluded,
}

impl GripperRelation {
    /// The name written in the tables.
    pub fn as_str(self) -> &'static str {
        match self {
            GripperRelation::Free => "free",
            GripperRelation::Held => "held",
            GripperRelation::Occluded => "occluded",
        }
    }
}

/// Quality of a model-to-depth registration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FitQuality {
    /// Fraction of the instance's points within the ICP inlier distance of the model.
    pub inlier_fraction: f64,
    /// Root mean square point-to-plane distance of the inliers (m).
    pub rmse_m: f64,
    /// ICP iterations run.
    pub iterations: u32,
}

/// One brick instance found in one RGB-D frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The colour image's header stamp (ns since the Unix epoch).
    pub stamp_ns: i64,
    /// Index of the RGB-D pair in the recording (0-based, before `--every`).
    pub frame_index: u64,
    /// Index of the detection within its frame.
    pub index: u32,
    /// Palette colour name (catalog).
    pub color: String,
    /// Catalog type name. Types of the same footprint turned a quarter (`brick_2x4` and
    /// `brick_4x2`) are one shape to a camera: perception names the one whose first stud
    /// count is the larger, and the pose's x runs along it.
    pub brick_type: String,
    /// CIE76 difference between the instance's corrected colour and the palette colour.
    pub color_delta_e: f64,
    /// The mean colour in linear RGB of the instance's pixels that no channel clips, as the
    /// camera saw them (black where all clip): the evidence [`super::white_balance`] fits the
    /// light to.
    pub color_linear: [f64; 3],
    /// Sides of the top face's oriented box as measured (m), longer first.
    pub box_size_m: [f64; 2],
    /// Combined colour and geometry score in [0, 1] (1: colour and box exactly as the catalog).
    pub score: f64,
    /// Body-centre pose in the camera's optical frame.
    pub camera_pose: Isometry3<f64>,
    /// Body-centre pose in the base frame, when TF gave the camera's pose at the frame stamp.
    pub base_pose: Option<Isometry3<f64>>,
    /// Angle between the brick's z axis and the support plane's normal (degrees).
    pub tilt_deg: f64,
    /// Height of the brick's bottom above the plane it stands on (m); about 0 when seated on
    /// the plate, one layer (0.0192 m) when on a brick, and the seat gap on top of that.
    pub bottom_height_m: f64,
    pub fit: FitQuality,
    /// Fraction of the model's camera-facing surface points that the depth image shows.
    pub visible_fraction: f64,
    /// Pixels of the instance.
    pub pixels: u32,
    /// Pixel bounding box `[u_min, v_min, u_max, v_max]` (inclusive).
    pub bbox: [u32; 4],
    pub gripper: GripperRelation,
    /// Only part of the brick is seen (between the fingers; beside the gripper, the arm, or a
    /// brick standing on or beside it, which hide some of it, so that a larger type would fit
    /// what is hidden): its type is not known from this frame and `brick_type` is empty until a
    /// track names it; the pose is that of the part seen (ICP against the type the visible
    /// part fits).
    pub partial: bool,
    /// Region it stands in: `assembly_plate`, `pick_plate` or `table` (from the plates' TF
    /// frames), empty when the base frame is unknown.
    pub region: String,
}

/// How many yaw turns map a brick type onto itself: 4 for a square footprint (2x2), 2 for any
/// other (2x4). A brick's yaw is only defined modulo `2π / order`.
pub fn yaw_symmetry_order(studs: [u32; 2]) -> u32 {
    if studs[0] == studs[1] { 4 } else { 2 }
}

/// The rotation among `rotation`'s symmetric twins (turns of `2π k / order` about its own z)
/// closest to `reference`.
pub fn closest_symmetric(
    rotation: &UnitQuaternion<f64>,
    reference: &UnitQuaternion<f64>,
    order: u32,
) -> UnitQuaternion<f64> {
    let order = order.max(1);
    let step = std::f64::consts::TAU / f64::from(order);
    (0..order)
        .map(|k| {
            rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), step * f64::from(k))
        })
        .min_by(|a, b| a.angle_to(reference).total_cmp(&b.angle_to(reference)))
        .unwrap_or(*rotation)
}

/// The smallest rotation angle (rad) between two brick orientations, over the twins of
/// `a` under the type's yaw symmetry.
pub fn symmetric_angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, order: u32) -> f64 {
    closest_symmetric(a, b, order).angle_to(b)
}

/// The median of `values` (the mean of the middle two for an even count), `None` for none.
pub fn median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some(0.5 * (values[n / 2 - 1] + values[n / 2])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::pose::rot_z;

    #[test]
    fn a_square_brick_turned_a_quarter_is_the_same_brick_and_an_oblong_one_is_not() {
        let a = rot_z(0.1);
        let b = rot_z(0.1 + std::f64::consts::FRAC_PI_2);
        assert!(symmetric_angle(&a, &b, 4) < 1e-9);
        assert!((symmetric_angle(&a, &b, 2) - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let c = rot_z(0.1 + std::f64::consts::PI + 0.02);
        assert!((symmetric_angle(&a, &c, 2) - 0.02).abs() < 1e-9);
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(vec![]), None);
    }

    #[test]
    fn symmetry_orders_follow_the_footprint() {
        assert_eq!(yaw_symmetry_order([2, 2]), 4);
        assert_eq!(yaw_symmetry_order([2, 4]), 2);
        assert_eq!(yaw_symmetry_order([4, 2]), 2);
    }
}
