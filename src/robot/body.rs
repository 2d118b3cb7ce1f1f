//! The arms' bodies as simple solids on their link frames: what a camera sees of a UR5 or a
//! Panda, close enough that the links cross the view and hide what is behind them where the
//! real ones would.
//!
//! This module owns which solid ([`Shape`]: cylinder, capsule, box) sits where on which link
//! frame, with its colour ([`LinkSolid`], [`solids`]), and the link frames themselves at a
//! joint configuration ([`base_from_links`]), so that [`placed_solids`] gives every solid in
//! `base`. The gripper is not here: its sizes are [`super::GripperModel::dims`].
//!
//! **UR5 (CB3)**, on the DH frames 0..=6 of [`super::ur5`] (0 = `base`, 6 = `tool0`): the base
//! and shoulder-pan housing (Ø 150 / 120 mm), the shoulder housing and its 135.85 mm offset
//! along joint 2, the upper arm (Ø 85 mm, 425 mm), the elbow housing, the forearm (Ø 75 mm,
//! 392.25 mm, offset back 119.7 mm), the three wrist housings (Ø 75 mm) and the tool flange
//! (Ø 63 mm), after the UR5 CB3 data sheet and `ur_description`'s link offsets.
//!
//! **Panda**, on the link frames 0..=8 of [`super::panda::fk_base_from_links`]: the capsules of
//! `franka_description`'s collision model (radius 60 mm on links 1–5, 50 mm on link 6, 40 mm on
//! link 7) and a base column with its rear box.
//!
//! Sizes are metres in the link frame; colours are sRGB as the camera sees them (the UR5's grey
//! housings, aluminium tubes and light-blue joint caps; the Panda's white shell).

use nalgebra::{Isometry3, Point3};

use super::panda::{PandaJoints, fk_base_from_links};
use super::ur5::{
    UR5_A2_M, UR5_A3_M, UR5_D1_M, UR5_D4_M, UR5_D5_M, UR5_D6_M, UR5_JOINT_NAMES, Ur5Joints,
    fk_base_from_frames,
};
use super::{RobotError, RobotModel, check_joints, panda::PANDA_JOINT_NAMES};

/// A solid in its link's frame (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A cylinder of `radius_m` whose axis runs from `from_m` to `to_m`, both ends closed.
    Cylinder {
        radius_m: f64,
        from_m: [f64; 3],
        to_m: [f64; 3],
    },
    /// A capsule: the cylinder from `from_m` to `to_m` with a hemisphere on each end.
    Capsule {
        radius_m: f64,
        from_m: [f64; 3],
        to_m: [f64; 3],
    },
    /// A box from `min_m` to `max_m` along the link frame's axes.
    Cuboid { min_m: [f64; 3], max_m: [f64; 3] },
}

/// One solid of an arm: on link frame `link`, with its colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSolid {
    pub link: usize,
    pub shape: Shape,
    pub rgb: [u8; 3],
}

/// A solid placed in `base`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedSolid {
    pub base_from_link: Isometry3<f64>,
    pub shape: Shape,
    pub rgb: [u8; 3],
}

/// UR5 joint housings (light grey).
pub const UR5_HOUSING_RGB: [u8; 3] = [196, 198, 202];
/// UR5 tubes (anodised aluminium).
pub const UR5_TUBE_RGB: [u8; 3] = [168, 172, 178];
/// UR5 (CB3) joint caps (light blue).
pub const UR5_CAP_RGB: [u8; 3] = [96, 160, 208];
/// Panda shell (white).
pub const PANDA_SHELL_RGB: [u8; 3] = [234, 234, 230];
/// Panda ring between link 7 and the flange (dark grey).
pub const PANDA_DARK_RGB: [u8; 3] = [62, 62, 66];

/// UR5 shoulder offset along joint 2 (`ur_description`'s `shoulder_offset`).
const UR5_SHOULDER_OFFSET_M: f64 = 0.13585;
/// Where the UR5 forearm runs along joint 3: the shoulder offset less `elbow_offset` 0.1197.
const UR5_FOREARM_OFFSET_M: f64 = UR5_SHOULDER_OFFSET_M - 0.1197;
/// UR5 wrist housing radius (Ø 75 mm).
const UR5_WRIST_R_M: f64 = 0.0375;

const fn cylinder(
    link: usize,
    radius_m: f64,
    from_m: [f64; 3],
    to_m: [f64; 3],
    rgb: [u8; 3],
) -> LinkSolid {
    LinkSolid {
        link,
        shape: Shape::Cylinder {
            radius_m,
            from_m,
            to_m,
        },
        rgb,
    }
}

const fn capsule(
    link: usize,
    radius_m: f64,
    from_m: [f64; 3],
    to_m: [f64; 3],
    rgb: [u8; 3],
) -> LinkSolid {
    LinkSolid {
        link,
        shape: Shape::Capsule {
            radius_m,
            from_m,
            to_m,
        },
        rgb,
    }
}

/// The UR5's solids. DH frame 1 has z along joint 2 and y up the base axis; frames 2 and 3 have
/// z along joints 3 and 4 with the previous joint at x = −a; frames 4, 5 have z along joints 5,
/// 6; `tool0` is 6.
const UR5_SOLIDS: [LinkSolid; 14] = [
    // Base ring on the table, then the shoulder-pan housing up to the shoulder.
    cylinder(0, 0.075, [0.0, 0.0, 0.0], [0.0, 0.0, 0.05], UR5_HOUSING_RGB),
    cylinder(
        1,
        0.06,
        [0.0, 0.05 - UR5_D1_M, 0.0],
        [0.0, 0.06, 0.0],
        UR5_HOUSING_RGB,
    ),
    // Shoulder housing along joint 2 out to the upper arm, capped.
    cylinder(
        1,
        0.06,
        [0.0, 0.0, 0.0],
        [0.0, 0.0, UR5_SHOULDER_OFFSET_M + 0.055],
        UR5_HOUSING_RGB,
    ),
    cylinder(
        1,
        0.055,
        [0.0, 0.0, UR5_SHOULDER_OFFSET_M + 0.055],
        [0.0, 0.0, UR5_SHOULDER_OFFSET_M + 0.065],
        UR5_CAP_RGB,
    ),
    // Upper arm from the shoulder to the elbow, and the elbow housing along joint 3.
    cylinder(
        2,
        0.0425,
        [-UR5_A2_M, 0.0, UR5_SHOULDER_OFFSET_M],
        [0.0, 0.0, UR5_SHOULDER_OFFSET_M],
        UR5_TUBE_RGB,
    ),
    cylinder(
        2,
        0.045,
        [0.0, 0.0, -0.03],
        [0.0, 0.0, UR5_SHOULDER_OFFSET_M + 0.045],
        UR5_HOUSING_RGB,
    ),
    cylinder(
        2,
        0.04,
        [0.0, 0.0, UR5_SHOULDER_OFFSET_M + 0.045],
        [0.0, 0.0, UR5_SHOULDER_OFFSET_M + 0.055],
        UR5_CAP_RGB,
    ),
    // Forearm from the elbow to wrist 1, and the wrist-1 housing along joint 4.
    cylinder(
        3,
        0.0375,
        [-UR5_A3_M, 0.0, UR5_FOREARM_OFFSET_M],
        [0.0, 0.0, UR5_FOREARM_OFFSET_M],
        UR5_TUBE_RGB,
    ),
    cylinder(
        3,
        UR5_WRIST_R_M,
        [0.0, 0.0, -0.02],
        [0.0, 0.0, UR5_D4_M + UR5_WRIST_R_M],
        UR5_HOUSING_RGB,
    ),
    // Wrist 2 along joint 5 out to wrist 3, capped on its far side.
    cylinder(
        4,
        UR5_WRIST_R_M,
        [0.0, 0.0, 0.0],
        [0.0, 0.0, UR5_D5_M],
        UR5_HOUSING_RGB,
    ),
    cylinder(
        4,
        0.033,
        [0.0, 0.0, -0.045],
        [0.0, 0.0, -0.035],
        UR5_CAP_RGB,
    ),
    // Wrist 3 along joint 6 up to the tool flange.
    cylinder(
        5,
        UR5_WRIST_R_M,
        [0.0, 0.0, -UR5_WRIST_R_M],
        [0.0, 0.0, UR5_D6_M - 0.012],
        UR5_HOUSING_RGB,
    ),
    cylinder(
        5,
        0.033,
        [0.0, 0.0, UR5_D6_M - 0.012],
        [0.0, 0.0, UR5_D6_M - 0.008],
        UR5_CAP_RGB,
    ),
    cylinder(6, 0.0315, [0.0, 0.0, -0.008], [0.0, 0.0, 0.0], UR5_TUBE_RGB),
];

/// The Panda's solids, on `panda_link0` (0) .. `panda_link8` (8, the flange).
const PANDA_SOLIDS: [LinkSolid; 11] = [
    LinkSolid {
        link: 0,
        shape: Shape::Cuboid {
            min_m: [-0.16, -0.055, 0.0],
            max_m: [-0.04, 0.055, 0.1],
        },
        rgb: PANDA_SHELL_RGB,
    },
    cylinder(0, 0.075, [0.0, 0.0, 0.0], [0.0, 0.0, 0.12], PANDA_SHELL_RGB),
    capsule(
        1,
        0.06,
        [0.0, 0.0, -0.283],
        [0.0, 0.0, -0.05],
        PANDA_SHELL_RGB,
    ),
    capsule(
        2,
        0.06,
        [0.0, 0.0, -0.06],
        [0.0, 0.0, 0.06],
        PANDA_SHELL_RGB,
    ),
    capsule(
        3,
        0.06,
        [0.0, 0.0, -0.22],
        [0.0, 0.0, -0.02],
        PANDA_SHELL_RGB,
    ),
    capsule(
        4,
        0.06,
        [0.0, 0.0, -0.06],
        [0.0, 0.0, 0.06],
        PANDA_SHELL_RGB,
    ),
    capsule(
        5,
        0.06,
        [0.0, 0.0, -0.31],
        [0.0, 0.0, -0.21],
        PANDA_SHELL_RGB,
    ),
    capsule(
        5,
        0.025,
        [0.0, 0.08, -0.2],
        [0.0, 0.08, -0.06],
        PANDA_SHELL_RGB,
    ),
    capsule(
        6,
        0.05,
        [0.0, 0.0, -0.07],
        [0.0, 0.0, 0.01],
        PANDA_SHELL_RGB,
    ),
    capsule(
        7,
        0.04,
        [0.0, 0.0, -0.06],
        [0.0, 0.0, 0.067],
        PANDA_SHELL_RGB,
    ),
    // The dark ring below joint 7, above the flange.
    cylinder(
        7,
        0.0415,
        [0.0, 0.0, 0.05],
        [0.0, 0.0, 0.07],
        PANDA_DARK_RGB,
    ),
];

/// Every solid of `robot`'s arm, on its link frames (the gripper not included).
pub fn solids(robot: RobotModel) -> &'static [LinkSolid] {
    match robot {
        RobotModel::Ur5 => &UR5_SOLIDS,
        RobotModel::Panda => &PANDA_SOLIDS,
    }
}

/// The link frames of `robot` at `q_rad` in `base`: the UR5's DH frames 0..=6, the Panda's
/// `panda_link0`..`panda_link8`. Wrong length or non-finite joints are an error.
pub fn base_from_links(
    robot: RobotModel,
    q_rad: &[f64],
) -> Result<Vec<Isometry3<f64>>, RobotError> {
    match robot {
        RobotModel::Ur5 => {
            check_joints("ur5", &UR5_JOINT_NAMES, q_rad)?;
            let mut q: Ur5Joints = [0.0; 6];
            q.copy_from_slice(q_rad);
            Ok(fk_base_from_frames(&q).to_vec())
        }
        RobotModel::Panda => {
            check_joints("panda", &PANDA_JOINT_NAMES, q_rad)?;
            let mut q: PandaJoints = [0.0; 7];
            q.copy_from_slice(q_rad);
            Ok(fk_base_from_links(&q).to_vec())
        }
    }
}

/// Every solid of `robot`'s arm at `q_rad`, placed in `base`.
pub fn placed_solids(robot: RobotModel, q_rad: &[f64]) -> Result<Vec<PlacedSolid>, RobotError> {
    let links = base_from_links(robot, q_rad)?;
    Ok(solids(robot)
        .iter()
        .filter_map(|s| {
            links.get(s.link).map(|&base_from_link| PlacedSolid {
                base_from_link,
                shape: s.shape,
                rgb: s.rgb,
            })
        })
        .collect())
}

impl Shape {
    /// The radius and axis ends (link frame) of a cylinder or capsule; `None` for a box.
    pub fn axis(&self) -> Option<(f64, [[f64; 3]; 2])> {
        match *self {
            Shape::Cylinder {
                radius_m,
                from_m,
                to_m,
            }
            | Shape::Capsule {
                radius_m,
                from_m,
                to_m,
            } => Some((radius_m, [from_m, to_m])),
            Shape::Cuboid { .. } => None,
        }
    }
}

impl PlacedSolid {
    /// A point given in the solid's link frame, in `base`.
    pub fn point_in_base(&self, point_in_link: [f64; 3]) -> [f64; 3] {
        let p = self.base_from_link * Point3::from(point_in_link);
        [p.x, p.y, p.z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{panda, ur5};

    /// The distance from `p` to the segment a–b.
    fn to_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
        let (p, a, b) = (Point3::from(p), Point3::from(a), Point3::from(b));
        let ab = b - a;
        let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
        (p - (a + ab * t)).norm()
    }

    /// Whether some solid of the placed arm covers `point` (within `slack_m`).
    fn covered(placed: &[PlacedSolid], point: [f64; 3], slack_m: f64) -> bool {
        placed.iter().any(|s| {
            let local = s.base_from_link.inverse() * Point3::from(point);
            let l = [local.x, local.y, local.z];
            match (s.shape.axis(), s.shape) {
                (Some((radius_m, [a, b])), _) => to_segment(l, a, b) <= radius_m + slack_m,
                (None, Shape::Cuboid { min_m, max_m }) => {
                    (0..3).all(|a| l[a] >= min_m[a] - slack_m && l[a] <= max_m[a] + slack_m)
                }
                (None, _) => false,
            }
        })
    }

    #[test]
    fn link_frames_end_at_the_arm_flange() {
        let q = [0.3, -1.2, 1.4, -1.7, -1.57, 0.3];
        let links = base_from_links(RobotModel::Ur5, &q).unwrap();
        assert_eq!(links.len(), 7);
        assert_eq!(links[6], ur5::fk_base_from_tool0(&q));
        let qp = panda::PANDA_READY_RAD;
        let links = base_from_links(RobotModel::Panda, &qp).unwrap();
        assert_eq!(links.len(), 9);
        assert_eq!(links[0], Isometry3::identity());
        assert_eq!(links[8], panda::fk_base_from_flange(&qp));
        assert!(matches!(
            base_from_links(RobotModel::Panda, &q),
            Err(RobotError::JointCount {
                expected: 7,
                got: 6,
                ..
            })
        ));
        assert!(placed_solids(RobotModel::Ur5, &[f64::NAN; 6]).is_err());
    }

    #[test]
    fn every_solid_is_on_an_existing_link_with_a_positive_size() {
        for (robot, links) in [(RobotModel::Ur5, 7), (RobotModel::Panda, 9)] {
            for s in solids(robot) {
                assert!(s.link < links, "{robot:?}: link {}", s.link);
                match (s.shape.axis(), s.shape) {
                    (Some((radius_m, [a, b])), _) => assert!(radius_m > 0.0 && a != b),
                    (None, Shape::Cuboid { min_m, max_m }) => {
                        assert!((0..3).all(|a| min_m[a] < max_m[a]))
                    }
                    (None, shape) => panic!("{shape:?} has no axis"),
                }
            }
        }
    }

    /// The arm's body runs through its kinematic chain: every point of the straight segments
    /// between consecutive joint points lies inside some solid, at several configurations. The
    /// UR5's chain goes through its offsets along the joint axes; the Panda's skips the forearm
    /// (links 4 to 5), whose real shell bends away from the straight line. A solid left on the
    /// wrong frame, or a link left out, fails this.
    #[test]
    fn the_solids_cover_the_chain_from_base_to_flange() {
        let configs: [(RobotModel, Vec<f64>); 4] = [
            (RobotModel::Ur5, ur5::UR5_HOME_RAD.to_vec()),
            (RobotModel::Ur5, vec![2.8, -1.1, 1.9, -2.3, -1.5, 0.7]),
            (RobotModel::Panda, panda::PANDA_READY_RAD.to_vec()),
            (RobotModel::Panda, vec![0.4, 0.3, -0.2, -1.9, 0.3, 2.2, 0.1]),
        ];
        for (robot, q) in configs {
            let links = base_from_links(robot, &q).unwrap();
            let placed = placed_solids(robot, &q).unwrap();
            let at = |k: usize, p: [f64; 3]| {
                let v = links[k] * Point3::from(p);
                [v.x, v.y, v.z]
            };
            let origin = |k: usize| at(k, [0.0; 3]);
            let segments: Vec<([f64; 3], [f64; 3])> = match robot {
                RobotModel::Ur5 => {
                    let chain = [
                        origin(0),
                        origin(1),
                        at(1, [0.0, 0.0, UR5_SHOULDER_OFFSET_M]),
                        at(2, [0.0, 0.0, UR5_SHOULDER_OFFSET_M]),
                        at(2, [0.0, 0.0, UR5_FOREARM_OFFSET_M]),
                        at(3, [0.0, 0.0, UR5_FOREARM_OFFSET_M]),
                        origin(4),
                        origin(5),
                        origin(6),
                    ];
                    chain.windows(2).map(|w| (w[0], w[1])).collect()
                }
                RobotModel::Panda => [(0, 1), (2, 3), (3, 4), (5, 6), (6, 7), (7, 8)]
                    .map(|(a, b)| (origin(a), origin(b)))
                    .to_vec(),
            };
            for (a, b) in segments {
                for k in 0..=20 {
                    let t = f64::from(k) / 20.0;
                    let p = [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t);
                    assert!(
                        covered(&placed, p, 0.005),
                        "{robot:?} {q:?}: {p:?} uncovered"
                    );
                }
            }
        }
    }

    #[test]
    fn placed_solids_follow_the_robots_fk() {
        let robot = RobotModel::Ur5.robot();
        let q = [0.1, -1.2, 1.4, -1.7, -1.57, 0.3];
        let placed = placed_solids(RobotModel::Ur5, &q).unwrap();
        let flange = placed.last().unwrap();
        let tool0 = robot.fk(&q).unwrap();
        let p = flange.point_in_base([0.0; 3]);
        assert!((Point3::from(p) - Point3::from(tool0.translation.vector)).norm() < 1e-12);
        assert_eq!(placed.len(), solids(RobotModel::Ur5).len());
    }
}
