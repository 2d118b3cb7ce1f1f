//! Scene → triangles in the camera's optical frame.
//!
//! This module owns the tessellation: boxes (12 triangles), studs and flanges as low-poly
//! cylinders ([`CYLINDER_SIDES`] facets plus an end disc), each triangle with its outward face
//! normal and material, already transformed into `camera_color_optical_frame` (f32, which is
//! ample at workspace scale). It also owns the gripper dimensions of each model and the checks
//! that a scene is drawable (finite poses, sane sizes) before anything is allocated for it.

use nalgebra::{Isometry3, Point3, Vector3};

use super::RenderError;
use crate::robot::GripperModel;
use crate::synth::camera::check_pose;
use crate::synth::scene::{
    BrickView, FrameScene, GripperView, PLATE_THICKNESS_M, Plate, STUD_HEIGHT_M, STUD_RADIUS_M,
    Table, Workspace,
};

/// Facets of a stud or flange cylinder.
pub const CYLINDER_SIDES: usize = 12;
/// Thickness drawn for the table top (m).
pub const TABLE_THICKNESS_M: f64 = 0.04;
/// Most studs along one side of a plate.
pub const MAX_PLATE_STUDS: u32 = 128;
/// Most studs along one side of a brick.
pub const MAX_BRICK_STUDS: u32 = 32;
/// Largest length the renderer accepts for a table extent, pitch or brick height (m).
pub const MAX_LENGTH_M: f64 = 100.0;
/// Slack on a gripper opening beyond the model's stroke (m).
const OPENING_SLACK_M: f64 = 1e-6;

/// How a surface reflects: its colour (0–255 per channel, sRGB treated as linear) and whether
/// it gets a Blinn-Phong highlight (shiny ABS plastic) when specular rendering is on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub rgb: [f32; 3],
    pub shiny: bool,
}

impl Material {
    pub fn plastic(rgb: [u8; 3]) -> Self {
        Material {
            rgb: rgb.map(f32::from),
            shiny: true,
        }
    }

    pub fn matte(rgb: [u8; 3]) -> Self {
        Material {
            rgb: rgb.map(f32::from),
            shiny: false,
        }
    }
}

/// One triangle in the optical frame with its outward unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    pub p: [Vector3<f32>; 3],
    pub normal: Vector3<f32>,
    pub material: Material,
}

/// Gripper body sizes (m) in the TCP frame, for one model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperDims {
    /// Finger (pad) width along TCP x.
    pub finger_width_m: f64,
    /// Finger thickness along TCP y (outwards from the pad face).
    pub finger_thickness_m: f64,
    /// Fingertip: TCP z of the finger's lower end (the pad reaches this far past the TCP).
    pub finger_tip_z_m: f64,
    /// TCP z where the fingers meet the palm (negative: above the TCP).
    pub palm_bottom_z_m: f64,
    /// TCP z of the palm's top, where the flange starts.
    pub palm_top_z_m: f64,
    pub palm_size_m: [f64; 2],
    pub flange_radius_m: f64,
    /// TCP z of the flange face (robot side).
    pub flange_z_m: f64,
    pub finger_rgb: [u8; 3],
    pub palm_rgb: [u8; 3],
    pub flange_rgb: [u8; 3],
}

/// Dimensions of each gripper model, after their data sheets (rounded; the 2F-85 TCP sits
/// 0.15 m from the flange, the Franka Hand's 0.1034 m). Pads are 40 mm long, centred on the TCP.
pub fn gripper_dims(model: GripperModel) -> GripperDims {
    match model {
        GripperModel::Robotiq2F85 => GripperDims {
            finger_width_m: 0.022,
            finger_thickness_m: 0.008,
            finger_tip_z_m: 0.02,
            palm_bottom_z_m: -0.06,
            palm_top_z_m: -0.14,
            palm_size_m: [0.075, 0.13],
            flange_radius_m: 0.0375,
            flange_z_m: -0.15,
            finger_rgb: [30, 30, 34],
            palm_rgb: [55, 55, 60],
            flange_rgb: [150, 150, 155],
        },
        GripperModel::PandaHand => GripperDims {
            finger_width_m: 0.02,
            finger_thickness_m: 0.008,
            finger_tip_z_m: 0.02,
            palm_bottom_z_m: -0.045,
            palm_top_z_m: -0.0934,
            palm_size_m: [0.06, 0.2],
            flange_radius_m: 0.0315,
            flange_z_m: -0.1034,
            finger_rgb: [70, 70, 75],
            palm_rgb: [228, 228, 224],
            flange_rgb: [150, 150, 155],
        },
    }
}

/// Collects triangles, transforming from a local frame into the optical frame.
pub struct MeshSink<'a> {
    pub out: &'a mut Vec<Triangle>,
    pub optical_from_base: Isometry3<f64>,
}

impl MeshSink<'_> {
    /// An axis-aligned box `[min, max]` in the local frame `base_from_local`.
    pub fn push_box(
        &mut self,
        base_from_local: &Isometry3<f64>,
        min: [f64; 3],
        max: [f64; 3],
        material: Material,
    ) {
        let optical_from_local = self.optical_from_base * base_from_local;
        let corner = |ix: usize, iy: usize, iz: usize| {
            let x = if ix == 0 { min[0] } else { max[0] };
            let y = if iy == 0 { min[1] } else { max[1] };
            let z = if iz == 0 { min[2] } else { max[2] };
            to_f32(&(optical_from_local * Point3::new(x, y, z)).coords)
        };
        // For each axis and side, the four corners of the face in cyclic order.
        for axis in 0..3 {
            for side in 0..2usize {
                let mut normal = Vector3::zeros();
                normal[axis] = if side == 0 { -1.0 } else { 1.0 };
                let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                let quad = [(0, 0), (1, 0), (1, 1), (0, 1)].map(|(ua, ub)| {
                    let mut idx = [0usize; 3];
                    idx[axis] = side;
                    idx[a] = ua;
                    idx[b] = ub;
                    corner(idx[0], idx[1], idx[2])
                });
                let n = to_f32(&(optical_from_local.rotation * normal));
                self.push_quad(quad, n, material);
            }
        }
    }

    /// A cylinder of `radius` along local z from `z0` to `z1` around local (x, y), with its
    /// end disc at `z1` (the disc at `z0` is never seen: it sits on a face).
    pub fn push_cylinder(
        &mut self,
        base_from_local: &Isometry3<f64>,
        center_xy: [f64; 2],
        radius: f64,
        z0: f64,
        z1: f64,
        material: Material,
    ) {
        let optical_from_local = self.optical_from_base * base_from_local;
        let rim = |k: usize, z: f64| {
            let a = std::f64::consts::TAU * k as f64 / CYLINDER_SIDES as f64;
            let p = Point3::new(
                center_xy[0] + radius * a.cos(),
                center_xy[1] + radius * a.sin(),
                z,
            );
            to_f32(&(optical_from_local * p).coords)
        };
        let bottom: [Vector3<f32>; CYLINDER_SIDES] = std::array::from_fn(|k| rim(k, z0));
        let top: [Vector3<f32>; CYLINDER_SIDES] = std::array::from_fn(|k| rim(k, z1));
        for k in 0..CYLINDER_SIDES {
            let next = (k + 1) % CYLINDER_SIDES;
            let mid = std::f64::consts::TAU * (k as f64 + 0.5) / CYLINDER_SIDES as f64;
            let n_local = Vector3::new(mid.cos(), mid.sin(), 0.0);
            let n = to_f32(&(optical_from_local.rotation * n_local));
            self.push_quad([bottom[k], bottom[next], top[next], top[k]], n, material);
        }
        let axis = if z1 >= z0 { 1.0 } else { -1.0 };
        let n_top = to_f32(&(optical_from_local.rotation * Vector3::new(0.0, 0.0, axis)));
        for k in 1..CYLINDER_SIDES - 1 {
            self.push_triangle([top[0], top[k], top[k + 1]], n_top, material);
        }
    }

    fn push_quad(&mut self, q: [Vector3<f32>; 4], normal: Vector3<f32>, material: Material) {
        self.push_triangle([q[0], q[1], q[2]], normal, material);
        self.push_triangle([q[0], q[2], q[3]], normal, material);
    }

    fn push_triangle(&mut self, p: [Vector3<f32>; 3], normal: Vector3<f32>, material: Material) {
        self.out.push(Triangle {
            p,
            normal,
            material,
        });
    }

    /// The table top as a slab of [`TABLE_THICKNESS_M`] below `top_z_m`.
    pub fn push_table(&mut self, table: &Table) {
        let [cx, cy] = table.center_m;
        let [hx, hy] = table.half_extent_m;
        let min = [cx - hx, cy - hy, table.top_z_m - TABLE_THICKNESS_M];
        let max = [cx + hx, cy + hy, table.top_z_m];
        self.push_box(&Isometry3::identity(), min, max, Material::matte(table.rgb));
    }

    /// A baseplate: its body below z = 0 over all cells, and a stud on every cell.
    pub fn push_plate(&mut self, plate: &Plate) {
        let material = Material::plastic(plate.rgb);
        let [ox, oy] = plate.grid_origin_m;
        let size = plate.studs.map(|n| f64::from(n) * plate.stud_pitch_m);
        let min = [ox, oy, -PLATE_THICKNESS_M];
        let max = [ox + size[0], oy + size[1], 0.0];
        self.push_box(&plate.base_from_plate, min, max, material);
        for i in 0..plate.studs[0] {
            for j in 0..plate.studs[1] {
                let c = plate.cell_center_m(i, j);
                self.push_cylinder(
                    &plate.base_from_plate,
                    c,
                    STUD_RADIUS_M,
                    0.0,
                    STUD_HEIGHT_M,
                    material,
                );
            }
        }
    }

    /// A brick: its body box centred on `base_from_body` and its studs on the top face.
    pub fn push_brick(&mut self, brick: &BrickView) {
        let material = Material::plastic(brick.rgb);
        let half = [
            0.5 * f64::from(brick.studs[0]) * brick.stud_pitch_m,
            0.5 * f64::from(brick.studs[1]) * brick.stud_pitch_m,
            0.5 * brick.height_m,
        ];
        let min = half.map(|h| -h);
        self.push_box(&brick.base_from_body, min, half, material);
        for i in 0..brick.studs[0] {
            for j in 0..brick.studs[1] {
                let c = [
                    -half[0] + (f64::from(i) + 0.5) * brick.stud_pitch_m,
                    -half[1] + (f64::from(j) + 0.5) * brick.stud_pitch_m,
                ];
                self.push_cylinder(
                    &brick.base_from_body,
                    c,
                    STUD_RADIUS_M,
                    half[2],
                    half[2] + STUD_HEIGHT_M,
                    material,
                );
            }
        }
    }

    /// The gripper: two finger boxes with their pad faces at TCP y = ±opening/2, the palm
    /// above them and the flange above the palm.
    pub fn push_gripper(&mut self, gripper: &GripperView) {
        let d = gripper_dims(gripper.model);
        let pose = &gripper.base_from_tcp;
        let half_open = 0.5 * gripper.opening_m;
        let fx = 0.5 * d.finger_width_m;
        let finger = Material::matte(d.finger_rgb);
        let z = [d.palm_bottom_z_m, d.finger_tip_z_m];
        let t = d.finger_thickness_m;
        self.push_box(
            pose,
            [-fx, -half_open - t, z[0]],
            [fx, -half_open, z[1]],
            finger,
        );
        self.push_box(
            pose,
            [-fx, half_open, z[0]],
            [fx, half_open + t, z[1]],
            finger,
        );
        let [px, py] = d.palm_size_m.map(|s| 0.5 * s);
        self.push_box(
            pose,
            [-px, -py, d.palm_top_z_m],
            [px, py, d.palm_bottom_z_m],
            Material::plastic(d.palm_rgb),
        );
        self.push_cylinder(
            pose,
            [0.0, 0.0],
            d.flange_radius_m,
            d.palm_top_z_m,
            d.flange_z_m,
            Material::plastic(d.flange_rgb),
        );
    }
}

fn to_f32(v: &Vector3<f64>) -> Vector3<f32> {
    v.map(|c| c as f32)
}

/// Triangles of the static workspace (table, both plates with their studs).
pub fn workspace_triangles(ws: &Workspace, optical_from_base: Isometry3<f64>) -> Vec<Triangle> {
    let mut out = Vec::new();
    let mut sink = MeshSink {
        out: &mut out,
        optical_from_base,
    };
    sink.push_table(&ws.table);
    sink.push_plate(&ws.assembly_plate);
    sink.push_plate(&ws.pick_plate);
    out
}

/// Triangles of what moves in one frame (bricks, gripper), appended to `out`.
pub fn frame_triangles(
    scene: &FrameScene,
    optical_from_base: Isometry3<f64>,
    out: &mut Vec<Triangle>,
) {
    let mut sink = MeshSink {
        out,
        optical_from_base,
    };
    for brick in &scene.bricks {
        sink.push_brick(brick);
    }
    if let Some(gripper) = &scene.gripper {
        sink.push_gripper(gripper);
    }
}

fn check_length(what: &'static str, value: f64) -> Result<(), RenderError> {
    if value.is_finite() && value > 0.0 && value <= MAX_LENGTH_M {
        Ok(())
    } else {
        Err(RenderError::BadSize { what, value })
    }
}

fn check_studs(what: &'static str, studs: [u32; 2], max: u32) -> Result<(), RenderError> {
    if studs.iter().all(|s| (1..=max).contains(s)) {
        Ok(())
    } else {
        Err(RenderError::BadStuds { what, studs, max })
    }
}

/// Checks that the workspace can be drawn: finite poses, sizes in range, a bounded stud count.
pub fn check_workspace(ws: &Workspace) -> Result<(), RenderError> {
    let t = &ws.table;
    if !t.top_z_m.is_finite() || t.center_m.iter().any(|v| !v.is_finite()) {
        return Err(RenderError::BadSize {
            what: "table position",
            value: f64::NAN,
        });
    }
    for h in t.half_extent_m {
        check_length("table half extent", h)?;
    }
    for (what, plate) in [
        ("assembly plate", &ws.assembly_plate),
        ("pick plate", &ws.pick_plate),
    ] {
        check_pose(what, &plate.base_from_plate)?;
        check_studs(what, plate.studs, MAX_PLATE_STUDS)?;
        check_length("plate stud pitch", plate.stud_pitch_m)?;
        if plate.grid_origin_m.iter().any(|v| !v.is_finite()) {
            return Err(RenderError::BadSize {
                what: "plate grid origin",
                value: f64::NAN,
            });
        }
    }
    Ok(())
}

/// Checks that a frame's scene can be drawn.
pub fn check_frame_scene(scene: &FrameScene) -> Result<(), RenderError> {
    for (index, brick) in scene.bricks.iter().enumerate() {
        check_brick(brick).map_err(|source| RenderError::Brick {
            index,
            source: Box::new(source),
        })?;
    }
    if let Some(gripper) = &scene.gripper {
        check_gripper(gripper)?;
    }
    for glare in &scene.glare {
        if glare.base_point_m.iter().any(|v| !v.is_finite()) {
            return Err(RenderError::BadSize {
                what: "glare point",
                value: f64::NAN,
            });
        }
        check_length("glare radius", glare.radius_m)?;
    }
    Ok(())
}

fn check_brick(brick: &BrickView) -> Result<(), RenderError> {
    check_pose("brick base_from_body", &brick.base_from_body)?;
    check_studs("brick", brick.studs, MAX_BRICK_STUDS)?;
    check_length("brick stud pitch", brick.stud_pitch_m)?;
    check_length("brick height", brick.height_m)
}

fn check_gripper(gripper: &GripperView) -> Result<(), RenderError> {
    check_pose("gripper base_from_tcp", &gripper.base_from_tcp)?;
    let max = gripper.model.max_opening_m();
    let w = gripper.opening_m;
    if w.is_finite() && (0.0..=max + OPENING_SLACK_M).contains(&w) {
        Ok(())
    } else {
        Err(RenderError::BadOpening {
            opening_m: w,
            max_opening_m: max,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count_for(f: impl FnOnce(&mut MeshSink)) -> Vec<Triangle> {
        let mut out = Vec::new();
        let mut sink = MeshSink {
            out: &mut out,
            optical_from_base: Isometry3::identity(),
        };
        f(&mut sink);
        out
    }

    #[test]
    fn box_normals_point_outwards() {
        let tris = count_for(|s| {
            s.push_box(
                &Isometry3::translation(1.0, 2.0, 3.0),
                [-0.5, -1.0, -2.0],
                [0.5, 1.0, 2.0],
                Material::matte([1, 2, 3]),
            )
        });
        assert_eq!(tris.len(), 12);
        let centre = Vector3::new(1.0f32, 2.0, 3.0);
        for t in &tris {
            let c = (t.p[0] + t.p[1] + t.p[2]) / 3.0;
            assert!(t.normal.dot(&(c - centre)) > 0.0);
            let face = (t.p[1] - t.p[0]).cross(&(t.p[2] - t.p[0]));
            assert!(face.cross(&t.normal).norm() < 1e-4, "normal ⟂ face");
        }
    }

    #[test]
    fn brick_has_box_plus_studs() {
        let brick = crate::synth::scene::duplo_brick([2, 4], [1, 1, 1], Isometry3::identity());
        let tris = count_for(|s| s.push_brick(&brick));
        let per_stud = 2 * CYLINDER_SIDES + CYLINDER_SIDES - 2;
        assert_eq!(tris.len(), 12 + 8 * per_stud);
    }
}
