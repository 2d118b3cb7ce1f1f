//! Scene → triangles in the camera's optical frame.
//!
//! This module owns the tessellation: boxes (12 flat triangles); studs as low-poly flat
//! cylinders ([`CYLINDER_SIDES`] facets plus an end disc); the arm's links and the gripper's
//! flange as smooth cylinders and capsules ([`LINK_SIDES`] facets, [`CAPSULE_BANDS`] bands on
//! each hemisphere) whose vertices carry the true surface normal, so that the rasteriser
//! shades them per pixel; the gripper's fingers, palm and flange after
//! [`crate::robot::GripperModel::dims`]. Each triangle has its outward face normal, material and
//! instance id (k for the k-th brick of the frame, 1-based, in the order of `/gt/bricks`; 0 for
//! the table, plates, arm and gripper) and is already in `camera_color_optical_frame` (f32,
//! which is ample at workspace scale). It
//! also owns the checks that a scene is drawable (finite poses, sane sizes, the arm's joint
//! values) before anything is allocated for it.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use super::RenderError;
use crate::model::pose::{pose_is_rigid, rot_x};
use crate::robot::body::{self, PlacedSolid, Shape};
use crate::synth::scene::{
    ArmView, BrickView, FrameScene, GripperView, PLATE_THICKNESS_M, Plate, STUD_HEIGHT_M,
    STUD_RADIUS_M, Table, Workspace,
};

/// Facets of a stud cylinder.
pub const CYLINDER_SIDES: usize = 12;
/// Facets around a smooth cylinder or capsule (arm links, the gripper's flange).
pub const LINK_SIDES: usize = 24;
/// Latitude bands on each hemisphere of a capsule.
pub const CAPSULE_BANDS: usize = 4;
/// Thickness drawn for the table top (m).
pub const TABLE_THICKNESS_M: f64 = 0.04;
/// Most studs along one side of a plate.
pub const MAX_PLATE_STUDS: u32 = 128;
/// Most studs along one side of a brick.
pub const MAX_BRICK_STUDS: u32 = 32;
/// Most bricks in a frame: one instance id (u16, 0 for none) each.
pub const MAX_BRICKS: usize = u16::MAX as usize;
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

/// One triangle in the optical frame with its outward unit face normal (what back-face
/// culling tests), on a curved surface the unit surface normals at its vertices (what smooth
/// shading interpolates; `None` on a flat face, shaded by the face normal), and the instance it
/// belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    pub p: [Vector3<f32>; 3],
    pub normal: Vector3<f32>,
    pub vertex_normals: Option<[Vector3<f32>; 3]>,
    pub material: Material,
    /// k for the k-th brick of the frame (1-based), [`NO_INSTANCE`] for everything else.
    pub instance: u16,
}

/// The instance id of what is not a brick (table, plates, arm, gripper) and of empty pixels.
pub const NO_INSTANCE: u16 = 0;

/// Collects triangles, transforming from a local frame into the optical frame; every triangle
/// pushed gets the sink's current `instance`.
pub struct MeshSink<'a> {
    pub out: &'a mut Vec<Triangle>,
    pub optical_from_base: Isometry3<f64>,
    pub instance: u16,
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
            vertex_normals: None,
            material,
            instance: self.instance,
        });
    }

    /// A curved-surface triangle from local points and their unit surface normals: its face
    /// normal from the points, turned to the side the surface normals are on. A degenerate
    /// triangle (a capsule's pole) is left out.
    fn push_smooth_triangle(
        &mut self,
        optical_from_local: &Isometry3<f64>,
        p: [Point3<f64>; 3],
        n: [Vector3<f64>; 3],
        material: Material,
    ) {
        let face = (p[1] - p[0]).cross(&(p[2] - p[0]));
        let Some(face) = face.try_normalize(1e-12) else {
            return;
        };
        let face = if face.dot(&(n[0] + n[1] + n[2])) < 0.0 {
            -face
        } else {
            face
        };
        self.out.push(Triangle {
            p: p.map(|q| to_f32(&(optical_from_local * q).coords)),
            normal: to_f32(&(optical_from_local.rotation * face)),
            vertex_normals: Some(n.map(|v| to_f32(&(optical_from_local.rotation * v)))),
            material,
            instance: self.instance,
        });
    }

    /// A smooth quad `a0 a1 b1 b0` as two triangles, each vertex with its surface normal.
    fn push_smooth_quad(
        &mut self,
        optical_from_local: &Isometry3<f64>,
        p: [Point3<f64>; 4],
        n: [Vector3<f64>; 4],
        material: Material,
    ) {
        self.push_smooth_triangle(
            optical_from_local,
            [p[0], p[1], p[2]],
            [n[0], n[1], n[2]],
            material,
        );
        self.push_smooth_triangle(
            optical_from_local,
            [p[0], p[2], p[3]],
            [n[0], n[2], n[3]],
            material,
        );
    }

    /// The flat disc inside `rim` facing `outward` (unit), as a fan.
    fn push_disc(
        &mut self,
        optical_from_local: &Isometry3<f64>,
        rim: &[Point3<f64>; LINK_SIDES],
        outward: Vector3<f64>,
        material: Material,
    ) {
        let n = to_f32(&(optical_from_local.rotation * outward));
        let rim = rim.map(|q| to_f32(&(optical_from_local * q).coords));
        for k in 1..LINK_SIDES - 1 {
            self.push_triangle([rim[0], rim[k], rim[k + 1]], n, material);
        }
    }

    /// A smooth cylinder or capsule of `radius_m` around the segment `from`–`to` of the local
    /// frame `base_from_local`: flat end discs on a cylinder, hemispheres on a capsule.
    /// Nothing for a zero-length axis.
    pub fn push_round(
        &mut self,
        base_from_local: &Isometry3<f64>,
        radius_m: f64,
        [from, to]: [Point3<f64>; 2],
        capped_round: bool,
        material: Material,
    ) {
        let Some(axis) = (to - from).try_normalize(1e-12) else {
            return;
        };
        let optical_from_local = self.optical_from_base * base_from_local;
        let helper = if axis.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = axis.cross(&helper).normalize();
        let v = axis.cross(&u);
        let radial: [Vector3<f64>; LINK_SIDES] = std::array::from_fn(|k| {
            let a = std::f64::consts::TAU * k as f64 / LINK_SIDES as f64;
            u * a.cos() + v * a.sin()
        });
        let ring = |centre: Point3<f64>| radial.map(|n| centre + n * radius_m);
        let (bottom, top) = (ring(from), ring(to));
        for k in 0..LINK_SIDES {
            let j = (k + 1) % LINK_SIDES;
            self.push_smooth_quad(
                &optical_from_local,
                [bottom[k], bottom[j], top[j], top[k]],
                [radial[k], radial[j], radial[j], radial[k]],
                material,
            );
        }
        if capped_round {
            self.push_hemisphere(&optical_from_local, to, axis, &radial, radius_m, material);
            self.push_hemisphere(
                &optical_from_local,
                from,
                -axis,
                &radial,
                radius_m,
                material,
            );
        } else {
            self.push_disc(&optical_from_local, &top, axis, material);
            self.push_disc(&optical_from_local, &bottom, -axis, material);
        }
    }

    /// A hemisphere of `radius_m` on `centre`, bulging along the unit `pole`, in
    /// [`CAPSULE_BANDS`] latitude bands from the equator (`radial`) to the pole.
    fn push_hemisphere(
        &mut self,
        optical_from_local: &Isometry3<f64>,
        centre: Point3<f64>,
        pole: Vector3<f64>,
        radial: &[Vector3<f64>; LINK_SIDES],
        radius_m: f64,
        material: Material,
    ) {
        let normals_at = |band: usize| {
            let lat = std::f64::consts::FRAC_PI_2 * band as f64 / CAPSULE_BANDS as f64;
            radial.map(|r| r * lat.cos() + pole * lat.sin())
        };
        let mut lower = normals_at(0);
        for band in 1..=CAPSULE_BANDS {
            let upper = normals_at(band);
            for k in 0..LINK_SIDES {
                let j = (k + 1) % LINK_SIDES;
                let n = [lower[k], lower[j], upper[j], upper[k]];
                let p = n.map(|v| centre + v * radius_m);
                self.push_smooth_quad(optical_from_local, p, n, material);
            }
            lower = upper;
        }
    }

    /// One of the arm's solids.
    pub fn push_solid(&mut self, solid: &PlacedSolid) {
        let material = Material::matte(solid.rgb);
        let pose = &solid.base_from_link;
        match solid.shape {
            Shape::Cylinder {
                radius_m,
                from_m,
                to_m,
            } => self.push_round(
                pose,
                radius_m,
                [from_m, to_m].map(Point3::from),
                false,
                material,
            ),
            Shape::Capsule {
                radius_m,
                from_m,
                to_m,
            } => self.push_round(
                pose,
                radius_m,
                [from_m, to_m].map(Point3::from),
                true,
                material,
            ),
            Shape::Cuboid { min_m, max_m } => self.push_box(pose, min_m, max_m, material),
        }
    }

    /// The arm: every solid of [`body::solids`] at forward kinematics. Nothing for joint values
    /// [`check_frame_scene`] rejects.
    pub fn push_arm(&mut self, arm: &ArmView) {
        for solid in body::placed_solids(arm.robot, &arm.q_rad).unwrap_or_default() {
            self.push_solid(&solid);
        }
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

    /// The gripper: two fingers with their pad faces at TCP y = ±opening/2 (the 2F-85's pads
    /// hang from a linkage bar to its pivot on the palm, the hand's fingers run straight up to
    /// the palm), the palm above them and the flange above the palm.
    pub fn push_gripper(&mut self, gripper: &GripperView) {
        let d = gripper.model.dims();
        let pose = &gripper.base_from_tcp;
        let half_open = 0.5 * gripper.opening_m;
        let fx = 0.5 * d.finger_width_m;
        let t = d.finger_thickness_m;
        let finger = Material::matte(d.finger_rgb);
        for side in [-1.0, 1.0] {
            let (inner, outer) = (side * half_open, side * (half_open + t));
            let (y0, y1) = (inner.min(outer), inner.max(outer));
            self.push_box(
                pose,
                [-fx, y0, d.pad_top_z_m],
                [fx, y1, d.finger_tip_z_m],
                finger,
            );
            match d.linkage_pivot_half_span_m {
                None => self.push_box(
                    pose,
                    [-fx, y0, d.palm_bottom_z_m],
                    [fx, y1, d.pad_top_z_m],
                    finger,
                ),
                Some(pivot_m) => {
                    let pad_top = [0.5 * (y0 + y1), d.pad_top_z_m];
                    let pivot = [side * pivot_m, d.palm_bottom_z_m];
                    let bar = pose * linkage_bar_frame(pad_top, pivot);
                    let half_len = 0.5 * (pivot[0] - pad_top[0]).hypot(pivot[1] - pad_top[1]);
                    self.push_box(
                        &bar,
                        [-fx, -0.5 * t, -half_len],
                        [fx, 0.5 * t, half_len],
                        finger,
                    );
                }
            }
        }
        let [px, py] = d.palm_size_m.map(|s| 0.5 * s);
        self.push_box(
            pose,
            [-px, -py, d.palm_top_z_m],
            [px, py, d.palm_bottom_z_m],
            Material::plastic(d.palm_rgb),
        );
        self.push_round(
            pose,
            d.flange_radius_m,
            [
                Point3::new(0.0, 0.0, d.palm_top_z_m),
                Point3::new(0.0, 0.0, d.flange_z_m),
            ],
            false,
            Material::plastic(d.flange_rgb),
        );
    }
}

/// `tcp_from_bar` of a bar in the TCP's y–z plane from `a` to `b` (both `[y, z]`): centred
/// between them, its z along the bar.
fn linkage_bar_frame(a: [f64; 2], b: [f64; 2]) -> Isometry3<f64> {
    let (dy, dz) = (b[0] - a[0], b[1] - a[1]);
    // Rx(θ) takes z to (0, −sin θ, cos θ).
    let angle = (-dy).atan2(dz);
    Isometry3::from_parts(
        Translation3::new(0.0, 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])),
        rot_x(angle),
    )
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
        instance: NO_INSTANCE,
    };
    sink.push_table(&ws.table);
    sink.push_plate(&ws.assembly_plate);
    sink.push_plate(&ws.pick_plate);
    out
}

/// Triangles of what moves in one frame (bricks, arm, gripper), appended to `out`: brick k of
/// `scene.bricks` (0-based) with instance k + 1, the rest with [`NO_INSTANCE`]. Bricks beyond
/// [`MAX_BRICKS`] (which [`check_frame_scene`] rejects) are left out.
pub fn frame_triangles(
    scene: &FrameScene,
    optical_from_base: Isometry3<f64>,
    out: &mut Vec<Triangle>,
) {
    let mut sink = MeshSink {
        out,
        optical_from_base,
        instance: NO_INSTANCE,
    };
    for (brick, instance) in scene.bricks.iter().zip(1..=u16::MAX) {
        sink.instance = instance;
        sink.push_brick(brick);
    }
    sink.instance = NO_INSTANCE;
    if let Some(arm) = &scene.arm {
        sink.push_arm(arm);
    }
    if let Some(gripper) = &scene.gripper {
        sink.push_gripper(gripper);
    }
}

fn check_pose(what: &'static str, pose: &Isometry3<f64>) -> Result<(), RenderError> {
    if pose_is_rigid(pose) {
        Ok(())
    } else {
        Err(RenderError::BadPose { what })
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

/// Checks that a frame's scene can be drawn: at most [`MAX_BRICKS`] bricks (each has its own
/// instance id), each drawable, the arm's joint values, the gripper and the glare.
pub fn check_frame_scene(scene: &FrameScene) -> Result<(), RenderError> {
    if scene.bricks.len() > MAX_BRICKS {
        return Err(RenderError::TooManyBricks {
            count: scene.bricks.len(),
            max: MAX_BRICKS,
        });
    }
    for (index, brick) in scene.bricks.iter().enumerate() {
        check_brick(brick).map_err(|source| RenderError::Brick {
            index,
            source: Box::new(source),
        })?;
    }
    if let Some(arm) = &scene.arm {
        body::base_from_links(arm.robot, &arm.q_rad).map_err(RenderError::Arm)?;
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
            instance: NO_INSTANCE,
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
    fn smooth_cylinder_and_capsule_carry_outward_surface_normals() {
        let pose = Isometry3::translation(0.3, -0.1, 0.2) * rot_x(0.7);
        let ends = [Point3::new(0.0, 0.0, -0.1), Point3::new(0.05, 0.0, 0.2)];
        let axis = (ends[1] - ends[0]).normalize();
        let r = 0.04;
        for round in [false, true] {
            let tris = count_for(|s| s.push_round(&pose, r, ends, round, Material::matte([9; 3])));
            let smooth: Vec<_> = tris.iter().filter(|t| t.vertex_normals.is_some()).collect();
            let sides = 2 * LINK_SIDES;
            let expected = if round {
                // Each hemisphere: two triangles a quad, less the one per pole quad that vanishes.
                sides + 2 * (2 * CAPSULE_BANDS - 1) * LINK_SIDES
            } else {
                sides
            };
            assert_eq!(smooth.len(), expected, "round {round}");
            assert_eq!(
                tris.len() - smooth.len(),
                if round { 0 } else { 2 * (LINK_SIDES - 2) }
            );
            for t in &smooth {
                let ns = t.vertex_normals.unwrap();
                for (p, n) in t.p.iter().zip(ns) {
                    // Back in the local frame: the normal points from the axis (or the end
                    // centre) through the vertex, and the vertex lies at the radius.
                    let local = pose.inverse() * Point3::new(p.x as f64, p.y as f64, p.z as f64);
                    let n_local = pose.inverse().rotation * n.map(|c| c as f64);
                    let along = (local - ends[0])
                        .dot(&axis)
                        .clamp(0.0, (ends[1] - ends[0]).norm());
                    let centre = ends[0] + axis * along;
                    let out = (local - centre).normalize();
                    assert!(
                        (out - n_local).norm() < 1e-5,
                        "normal {n_local:?} vs {out:?}"
                    );
                    assert!(((local - centre).norm() - r).abs() < 1e-6);
                    assert!(
                        t.normal.dot(&n) > 0.0,
                        "face normal on the side of the surface's"
                    );
                }
            }
        }
    }

    #[test]
    fn linkage_bar_runs_from_pad_to_pivot() {
        let (a, b) = ([0.016, -0.02], [0.03, -0.06]);
        let frame = linkage_bar_frame(a, b);
        let half = 0.5 * (b[0] - a[0]).hypot(b[1] - a[1]);
        let end = frame * Point3::new(0.0, 0.0, half);
        let start = frame * Point3::new(0.0, 0.0, -half);
        assert!(
            (end - Point3::new(0.0, b[0], b[1])).norm() < 1e-12,
            "{end:?}"
        );
        assert!((start - Point3::new(0.0, a[0], a[1])).norm() < 1e-12);
    }

    #[test]
    fn brick_has_box_plus_studs() {
        let brick = crate::synth::scene::duplo_brick([2, 4], [1, 1, 1], Isometry3::identity());
        let tris = count_for(|s| s.push_brick(&brick));
        let per_stud = 2 * CYLINDER_SIDES + CYLINDER_SIDES - 2;
        assert_eq!(tris.len(), 12 + 8 * per_stud);
    }

    #[test]
    fn bricks_get_their_1_based_index_and_the_rest_no_instance() {
        let ws = Workspace::example();
        let scene = FrameScene::example(&ws, 0);
        assert!(scene.bricks.len() >= 2 && scene.arm.is_some() && scene.gripper.is_some());
        let mut tris = Vec::new();
        frame_triangles(&scene, Isometry3::identity(), &mut tris);
        // Bricks first, in order, each with its own triangles; then the arm and gripper.
        let mut start = 0;
        for (k, brick) in scene.bricks.iter().enumerate() {
            let n = count_for(|s| s.push_brick(brick)).len();
            let ids: Vec<u16> = tris[start..start + n].iter().map(|t| t.instance).collect();
            assert!(ids.iter().all(|&id| usize::from(id) == k + 1), "brick {k}");
            start += n;
        }
        assert!(start < tris.len());
        assert!(tris[start..].iter().all(|t| t.instance == NO_INSTANCE));
        let statics = workspace_triangles(&ws, Isometry3::identity());
        assert!(statics.iter().all(|t| t.instance == NO_INSTANCE));
    }

    #[test]
    fn more_bricks_than_instance_ids_is_an_error() {
        let brick = crate::synth::scene::duplo_brick([2, 2], [1, 1, 1], Isometry3::identity());
        let mut scene = FrameScene {
            bricks: vec![brick; MAX_BRICKS],
            ..FrameScene::default()
        };
        assert_eq!(check_frame_scene(&scene), Ok(()));
        scene.bricks.push(scene.bricks[0].clone());
        assert_eq!(
            check_frame_scene(&scene),
            Err(RenderError::TooManyBricks {
                count: MAX_BRICKS + 1,
                max: MAX_BRICKS
            })
        );
    }
}
