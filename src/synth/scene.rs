//! The world as the synth camera sees it, all in the robot `base` frame unless noted.
//!
//! This module owns the plain geometry types the simulation fills in and the renderer draws:
//! the static [`Workspace`] (a [`Table`] and two baseplates, [`Plate`]) and, per camera frame,
//! a [`FrameScene`] (the bricks where they are, the arm at its joint values, the gripper, glare
//! spots). It holds no motion and no rendering; it only describes, plus [`Workspace::example`]
//! and [`FrameScene::example`], a realistic layout for tests, benchmarks and docs (the
//! simulation places its own).
//!
//! Conventions (see `docs/architecture.md`): SI units; a brick pose is its body centre (centre of the box
//! without studs, z up through the studs, x along its first stud count); stud pitch 16 mm.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::Isometry3;

use crate::model::pose::{rot_x, tool_down_pose};
use crate::robot::{GripperModel, Robot, RobotModel, Ur5};

/// Duplo stud radius (m): diameter about 9.4 mm.
pub const STUD_RADIUS_M: f64 = 0.0047;
/// Duplo stud height above the brick's top face (m).
pub const STUD_HEIGHT_M: f64 = 0.0045;
/// Duplo stud pitch (m).
pub const DUPLO_STUD_PITCH_M: f64 = 0.016;
/// Duplo brick height without studs (m).
pub const DUPLO_BRICK_HEIGHT_M: f64 = 0.0192;
/// Baseplate thickness below its top surface (m): half a brick, a thick Duplo baseplate.
pub const PLATE_THICKNESS_M: f64 = 0.0096;

/// The table the plates stand on: its top surface at `top_z_m`, a rectangle of half extents
/// `half_extent_m` (x, y) around `center_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub top_z_m: f64,
    pub center_m: [f64; 2],
    pub half_extent_m: [f64; 2],
    pub rgb: [u8; 3],
}

/// A baseplate. Plate frame: z up, its top surface at z = 0 (a brick sitting on it has its
/// bottom at z = 0). Stud cell (i, j), 0 <= i < studs[0], 0 <= j < studs[1], spans
/// [grid_origin_m + (i, j) * pitch, grid_origin_m + (i+1, j+1) * pitch] in plate x, y; its
/// stud stands at the cell centre. The plate body covers all cells, with thickness
/// [`PLATE_THICKNESS_M`] below z = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Plate {
    pub base_from_plate: Isometry3<f64>,
    pub studs: [u32; 2],
    pub grid_origin_m: [f64; 2],
    pub stud_pitch_m: f64,
    pub rgb: [u8; 3],
}

impl Plate {
    /// Centre of stud cell (i, j) in plate x, y (m). Cells outside the grid are extrapolated.
    pub fn cell_center_m(&self, i: u32, j: u32) -> [f64; 2] {
        [
            self.grid_origin_m[0] + (f64::from(i) + 0.5) * self.stud_pitch_m,
            self.grid_origin_m[1] + (f64::from(j) + 0.5) * self.stud_pitch_m,
        ]
    }

    /// `base_from_body` of a brick of `studs` whose lowest cell is (i, j), lying at `layer`
    /// (0 = on the plate) with yaw 0 in the plate frame, `height_m` tall.
    pub fn base_from_brick_body(
        &self,
        cell: [u32; 2],
        studs: [u32; 2],
        layer: u32,
        height_m: f64,
    ) -> Isometry3<f64> {
        let first = self.cell_center_m(cell[0], cell[1]);
        let x = first[0] + 0.5 * f64::from(studs[0].saturating_sub(1)) * self.stud_pitch_m;
        let y = first[1] + 0.5 * f64::from(studs[1].saturating_sub(1)) * self.stud_pitch_m;
        let z = (f64::from(layer) + 0.5) * height_m;
        self.base_from_plate * Isometry3::translation(x, y, z)
    }
}

/// The static part of the world: it does not move during a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Workspace {
    pub table: Table,
    pub assembly_plate: Plate,
    pub pick_plate: Plate,
}

/// One brick as the camera sees it: a box studs[0]*pitch x studs[1]*pitch x height_m centred on
/// `base_from_body` (body centre, z up through the studs, x along studs[0]), with
/// studs[0]*studs[1] studs on its top face (cylinders radius [`STUD_RADIUS_M`], height
/// [`STUD_HEIGHT_M`] at the cell centres).
#[derive(Debug, Clone, PartialEq)]
pub struct BrickView {
    pub studs: [u32; 2],
    pub stud_pitch_m: f64,
    pub height_m: f64,
    pub rgb: [u8; 3],
    pub base_from_body: Isometry3<f64>,
}

/// The gripper where it is. TCP frame convention used by the whole synth: z axis = approach
/// direction (pointing down, into the brick, when grasping from above), y axis = closing axis
/// (the two fingers sit at y = ±opening_m/2, their pads facing each other), TCP origin = the
/// point between the fingertip pads, halfway up the pads. Rendered as two finger boxes, a palm
/// box above them and the flange (see `render` for the dimensions of each model).
#[derive(Debug, Clone, PartialEq)]
pub struct GripperView {
    pub model: GripperModel,
    pub base_from_tcp: Isometry3<f64>,
    pub opening_m: f64,
}

/// The arm where it is: its joint values (rad, in the robot's joint order), its base at the
/// `base` frame. Rendered as the solids of [`crate::robot::body`] at forward kinematics.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmView {
    pub robot: RobotModel,
    pub q_rad: Vec<f64>,
}

/// A specular glare spot (used by the `phantom_detection` fault: a highlight a detector can
/// take for a white brick): a bright, nearly white, roughly brick-sized blob on a surface at
/// `base_point_m`. The depth there stays that of the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Glare {
    pub base_point_m: [f64; 3],
    pub radius_m: f64,
}

/// What moves, per camera frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameScene {
    pub bricks: Vec<BrickView>,
    pub arm: Option<ArmView>,
    pub gripper: Option<GripperView>,
    pub glare: Vec<Glare>,
}

/// Duplo colours of the catalog, as rendered (sRGB).
pub mod colors {
    pub const RED: [u8; 3] = [200, 30, 35];
    pub const BLUE: [u8; 3] = [20, 80, 190];
    pub const YELLOW: [u8; 3] = [245, 200, 20];
    pub const GREEN: [u8; 3] = [40, 150, 60];
    pub const WHITE: [u8; 3] = [240, 240, 235];
    pub const ORANGE: [u8; 3] = [240, 120, 20];
    pub const PLATE_GREEN: [u8; 3] = [60, 160, 70];
    pub const PLATE_GREY: [u8; 3] = [150, 150, 155];
    pub const TABLE_WOOD: [u8; 3] = [175, 145, 105];
}

impl Workspace {
    /// A realistic layout for tests, benchmarks and docs: a 1.2 m x 1.2 m table with its top at
    /// the robot base (z = 0), a 16x16 assembly plate at x = 0.45, y = -0.2 and a 12x12 pick
    /// plate at x = 0.45, y = 0.2, both standing on the table.
    pub fn example() -> Self {
        let plate_at = |x: f64, y: f64, studs: u32| {
            let half = 0.5 * f64::from(studs) * DUPLO_STUD_PITCH_M;
            Isometry3::translation(x - half, y - half, PLATE_THICKNESS_M)
        };
        Workspace {
            table: Table {
                top_z_m: 0.0,
                center_m: [0.5, 0.0],
                half_extent_m: [0.6, 0.6],
                rgb: colors::TABLE_WOOD,
            },
            assembly_plate: Plate {
                base_from_plate: plate_at(0.45, -0.2, 16),
                studs: [16, 16],
                grid_origin_m: [0.0, 0.0],
                stud_pitch_m: DUPLO_STUD_PITCH_M,
                rgb: colors::PLATE_GREEN,
            },
            pick_plate: Plate {
                base_from_plate: plate_at(0.45, 0.2, 12),
                studs: [12, 12],
                grid_origin_m: [0.0, 0.0],
                stud_pitch_m: DUPLO_STUD_PITCH_M,
                rgb: colors::PLATE_GREY,
            },
        }
    }
}

/// A Duplo brick of `studs` at `base_from_body`.
pub fn duplo_brick(studs: [u32; 2], rgb: [u8; 3], base_from_body: Isometry3<f64>) -> BrickView {
    BrickView {
        studs,
        stud_pitch_m: DUPLO_STUD_PITCH_M,
        height_m: DUPLO_BRICK_HEIGHT_M,
        rgb,
        base_from_body,
    }
}

/// The UR5 configuration the example arm starts its IK from: home turned to face +x, elbow
/// up, wrist down.
const EXAMPLE_UR5_SEED_RAD: [f64; 6] = [PI, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0];

impl FrameScene {
    /// A realistic frame for tests and benchmarks: 16 bricks (a small structure on the
    /// assembly plate, the rest waiting on the pick plate), a UR5 with a Robotiq 2F-85 carrying
    /// a 2x4 brick along a path parametrised by `frame` (so consecutive frames differ; the arm
    /// at the IK solution nearest [`EXAMPLE_UR5_SEED_RAD`], none where there is none), and no
    /// glare.
    pub fn example(ws: &Workspace, frame: u64) -> Self {
        let palette = [
            colors::RED,
            colors::BLUE,
            colors::YELLOW,
            colors::GREEN,
            colors::WHITE,
            colors::ORANGE,
        ];
        let h = DUPLO_BRICK_HEIGHT_M;
        let mut bricks = Vec::new();
        let structure: [([u32; 2], [u32; 2], u32); 6] = [
            ([4, 4], [2, 4], 0),
            ([6, 4], [2, 4], 0),
            ([4, 8], [4, 2], 0),
            ([5, 5], [2, 2], 1),
            ([4, 7], [4, 2], 1),
            ([5, 6], [2, 2], 2),
        ];
        for (k, (cell, studs, layer)) in structure.into_iter().enumerate() {
            let pose = ws
                .assembly_plate
                .base_from_brick_body(cell, studs, layer, h);
            bricks.push(duplo_brick(studs, palette[k % palette.len()], pose));
        }
        for k in 0..9u32 {
            let cell = [1 + 4 * (k % 3), 1 + 4 * (k / 3)];
            let studs = if k % 2 == 0 { [2, 4] } else { [2, 2] };
            let pose = ws.pick_plate.base_from_brick_body(cell, studs, 0, h);
            bricks.push(duplo_brick(
                studs,
                palette[(k as usize + 2) % palette.len()],
                pose,
            ));
        }
        let s = (frame % 300) as f64 / 300.0;
        let tcp_point = [0.45, 0.2 - 0.4 * s, 0.12 + 0.06 * (PI * s).sin()];
        let base_from_tcp = tool_down_pose(tcp_point, 0.3 * s);
        // Held between the pads, studs up: body z = -TCP z, body x = TCP x.
        let carried = base_from_tcp * rot_x(PI);
        bricks.push(duplo_brick([4, 2], colors::RED, carried));
        let gripper = GripperModel::Robotiq2F85;
        let arm = Ur5::with_tcp(gripper.flange_from_tcp())
            .ik(&base_from_tcp, &EXAMPLE_UR5_SEED_RAD)
            .ok()
            .map(|q_rad| ArmView {
                robot: RobotModel::Ur5,
                q_rad,
            });
        FrameScene {
            bricks,
            arm,
            gripper: Some(GripperView {
                model: gripper,
                base_from_tcp,
                opening_m: 2.0 * DUPLO_STUD_PITCH_M - 0.0005,
            }),
            glare: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brick_on_plate_cell_sits_on_the_plate_top() {
        let ws = Workspace::example();
        let plate = &ws.assembly_plate;
        let pose = plate.base_from_brick_body([0, 0], [2, 2], 0, DUPLO_BRICK_HEIGHT_M);
        let in_plate = plate.base_from_plate.inverse() * pose;
        let t = in_plate.translation.vector;
        assert!((t.x - DUPLO_STUD_PITCH_M).abs() < 1e-12);
        assert!((t.y - DUPLO_STUD_PITCH_M).abs() < 1e-12);
        assert!((t.z - 0.5 * DUPLO_BRICK_HEIGHT_M).abs() < 1e-12);
    }

    #[test]
    fn the_example_arm_holds_the_gripper_where_the_example_puts_it() {
        let ws = Workspace::example();
        for frame in [0, 100, 299] {
            let scene = FrameScene::example(&ws, frame);
            let arm = scene.arm.expect("the example path is in reach");
            let gripper = scene.gripper.unwrap();
            let ur5 = Ur5::with_tcp(gripper.model.flange_from_tcp());
            let (dp, dr) = crate::model::pose::pose_distance(
                &ur5.fk(&arm.q_rad).unwrap(),
                &gripper.base_from_tcp,
            );
            assert!(dp < 1e-9 && dr < 1e-9, "frame {frame}: {dp} m, {dr} rad");
            let links = crate::robot::body::base_from_links(RobotModel::Ur5, &arm.q_rad).unwrap();
            assert!(
                links[2].translation.z > links[1].translation.z + 0.1,
                "frame {frame}: the elbow stands above the shoulder"
            );
        }
    }
}
