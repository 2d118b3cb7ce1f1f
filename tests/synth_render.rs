//! The synth renderer against the pinhole model and the depth-noise model: projection and
//! depth of a known brick, colours and occlusion, the D435-like noise (σ ∝ z², edges, steep
//! faces, determinism), the gripper's fingers, the arm's links where forward kinematics puts
//! them and hiding the bricks behind them, smooth shading of curved links, batch = sequential,
//! bad input as errors, and the instance ids: every id-k pixel back-projected onto brick k, the
//! table, plates, arm and gripper 0, a hidden brick without pixels, glare leaving ids alone.

use duplo_batch::model::camera::{CameraError, PinholeCamera};
use duplo_batch::model::pose::tool_down_pose;
use duplo_batch::robot::body;
use duplo_batch::robot::{GripperModel, RobotModel};
use duplo_batch::synth::camera::CameraModel;
use duplo_batch::synth::render::{
    BACKGROUND_RGB, DepthNoise, RenderConfig, RenderError, RgbdFrame, render_frame, render_frames,
};
use duplo_batch::synth::scene::{
    ArmView, BrickView, DUPLO_BRICK_HEIGHT_M, FrameScene, Glare, GripperView, STUD_HEIGHT_M,
    Workspace, colors, duplo_brick,
};
use nalgebra::{Isometry3, Point3};

/// The example workspace with both plates moved to the far end of the table, leaving plain
/// table around (0.15, 0).
fn open_workspace() -> Workspace {
    let mut ws = Workspace::example();
    let z = ws.assembly_plate.base_from_plate.translation.z;
    ws.assembly_plate.base_from_plate = Isometry3::translation(0.8, -0.4, z);
    ws.pick_plate.base_from_plate = Isometry3::translation(0.8, 0.1, z);
    ws
}

fn camera(eye: [f64; 3], target: [f64; 3], width: u32, height: u32) -> CameraModel {
    CameraModel::d435(width, height, 30.0, CameraModel::look_at(eye, target)).unwrap()
}

fn clean() -> RenderConfig {
    RenderConfig {
        specular: true,
        depth_noise: DepthNoise::off(),
        seed: 0,
    }
}

/// Pixel coordinates and optical z of a base point, by the pinhole formula.
fn pinhole(cam: &CameraModel, point: [f64; 3]) -> (usize, usize, f64) {
    let p = cam.base_from_optical.inverse() * Point3::from(point);
    let k = &cam.intrinsics;
    let u = k.fx * p.x / p.z + k.cx;
    let v = k.fy * p.y / p.z + k.cy;
    (u.round() as usize, v.round() as usize, p.z)
}

fn pixel(frame: &RgbdFrame, x: usize, y: usize) -> ([u8; 3], u16) {
    let i = y * frame.width as usize + x;
    let rgb = [frame.rgb[3 * i], frame.rgb[3 * i + 1], frame.rgb[3 * i + 2]];
    (rgb, frame.depth_mm[i])
}

/// Hue in degrees (0 = red), `None` for greys.
fn hue_deg(rgb: [u8; 3]) -> Option<f64> {
    let [r, g, b] = rgb.map(|c| f64::from(c) / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    if delta < 0.05 {
        return None;
    }
    let h = if max == r {
        ((g - b) / delta).rem_euclid(6.0)
    } else if max == g {
        (b - r) / delta + 2.0
    } else {
        (r - g) / delta + 4.0
    };
    Some(60.0 * h)
}

fn is_red(rgb: [u8; 3]) -> bool {
    hue_deg(rgb).is_some_and(|h| !(20.0..=340.0).contains(&h))
}

fn brick_on_table(studs: [u32; 2], rgb: [u8; 3], x: f64, y: f64, z_bottom: f64) -> BrickView {
    let pose = Isometry3::translation(x, y, z_bottom + 0.5 * DUPLO_BRICK_HEIGHT_M);
    duplo_brick(studs, rgb, pose)
}

fn scene_of(bricks: Vec<BrickView>) -> FrameScene {
    FrameScene {
        bricks,
        arm: None,
        gripper: None,
        glare: Vec::new(),
    }
}

/// How many pixels of `frame` show instance `id`.
fn id_count(frame: &RgbdFrame, id: u16) -> usize {
    frame.instance.iter().filter(|&&k| k == id).count()
}

/// The base point seen at pixel `i` of `frame`, back-projected with its depth; `None` where
/// there is no depth.
fn back_project(cam: &CameraModel, frame: &RgbdFrame, i: usize) -> Option<Point3<f64>> {
    let d = frame.depth_mm[i];
    let w = frame.width as usize;
    let uv = [(i % w) as f64, (i / w) as f64];
    (d > 0).then(|| {
        let p = cam.intrinsics.back_project(uv, f64::from(d) / 1000.0);
        cam.base_from_optical * Point3::from(p)
    })
}

/// Whether the base point `p` lies in `brick`'s body box grown by `grow_m` on every side
/// (negative: shrunk), with the stud layer on top when `with_studs`.
fn in_brick(brick: &BrickView, p: &Point3<f64>, grow_m: f64, with_studs: bool) -> bool {
    let q = brick.base_from_body.inverse_transform_point(p);
    let half = brick
        .studs
        .map(|n| 0.5 * f64::from(n) * brick.stud_pitch_m + grow_m);
    let hz = 0.5 * brick.height_m;
    let top = hz + if with_studs { STUD_HEIGHT_M } else { 0.0 } + grow_m;
    q.x.abs() <= half[0] && q.y.abs() <= half[1] && q.z >= -hz - grow_m && q.z <= top
}

#[test]
fn brick_top_centre_projects_by_the_pinhole_model_with_its_optical_z() {
    let ws = open_workspace();
    let cam = camera([0.25, 0.05, 0.7], [0.15, 0.0, 0.0], 640, 480);
    let brick = brick_on_table([2, 2], colors::RED, 0.15, 0.0, 0.0);
    let top_centre = [0.15, 0.0, DUPLO_BRICK_HEIGHT_M];
    let frame = render_frame(&ws, &cam, &scene_of(vec![brick]), &clean(), 0).unwrap();
    let (u, v, z) = pinhole(&cam, top_centre);
    let (rgb, depth_mm) = pixel(&frame, u, v);
    assert!(is_red(rgb), "top centre pixel {rgb:?} is not the red brick");
    assert!(
        (f64::from(depth_mm) - z * 1000.0).abs() <= 1.0,
        "depth {depth_mm} mm, optical z {:.1} mm",
        z * 1000.0
    );
    // 5 cm beside the brick: the table, not the brick.
    let (u, v, _) = pinhole(&cam, [0.15, 0.07, 0.0]);
    let (rgb, depth_mm) = pixel(&frame, u, v);
    assert!(!is_red(rgb) && depth_mm > 0);
}

#[test]
fn pixels_beyond_the_table_show_the_background_with_no_depth() {
    let ws = open_workspace();
    let cam = camera([0.9, 0.0, 0.5], [1.2, 0.0, 0.0], 320, 240);
    let frame = render_frame(&ws, &cam, &FrameScene::default(), &clean(), 0).unwrap();
    let (u, v, _) = pinhole(&cam, [1.35, 0.0, 0.0]);
    assert_eq!(pixel(&frame, u, v), (BACKGROUND_RGB, 0));
    // And the table, nearer, is drawn.
    let (u, v, _) = pinhole(&cam, [1.05, 0.0, 0.0]);
    assert_ne!(pixel(&frame, u, v).0, BACKGROUND_RGB);
    assert!(pixel(&frame, u, v).1 > 0);
}

#[test]
fn visible_pixels_of_a_red_brick_are_red() {
    let ws = open_workspace();
    let cam = camera([0.45, 0.2, 0.6], [0.15, 0.0, 0.0], 320, 240);
    let empty = render_frame(&ws, &cam, &FrameScene::default(), &clean(), 0).unwrap();
    let bricks = vec![brick_on_table([2, 4], colors::RED, 0.15, 0.0, 0.0)];
    let frame = render_frame(&ws, &cam, &scene_of(bricks), &clean(), 0).unwrap();
    let changed: Vec<usize> = (0..empty.depth_mm.len())
        .filter(|&i| empty.depth_mm[i] != frame.depth_mm[i])
        .collect();
    assert!(changed.len() > 200, "brick covers {} px", changed.len());
    for i in changed {
        let rgb = [frame.rgb[3 * i], frame.rgb[3 * i + 1], frame.rgb[3 * i + 2]];
        assert!(is_red(rgb), "brick pixel {i} is {rgb:?}");
    }
}

#[test]
fn a_brick_behind_a_nearer_one_is_hidden() {
    let ws = open_workspace();
    let cam = camera([0.15, 0.02, 0.7], [0.15, 0.0, 0.0], 320, 240);
    let blue = brick_on_table([2, 2], colors::BLUE, 0.15, 0.0, 0.0);
    let red_above = brick_on_table([4, 4], colors::RED, 0.15, 0.0, 0.1);
    let is_blue = |rgb: [u8; 3]| hue_deg(rgb).is_some_and(|h| (200.0..=250.0).contains(&h));
    let count_blue = |f: &RgbdFrame| {
        f.rgb
            .chunks_exact(3)
            .filter(|c| is_blue([c[0], c[1], c[2]]))
            .count()
    };
    let alone = render_frame(&ws, &cam, &scene_of(vec![blue.clone()]), &clean(), 0).unwrap();
    assert!(
        count_blue(&alone) > 100,
        "the blue brick is visible on its own"
    );
    assert_eq!(id_count(&alone, 1), count_blue(&alone));
    // Drawn in either order, the nearer red brick wins, in colour and in the ids: the blue
    // brick's id (its place in the list) has no pixel, the red one's has them all.
    for (bricks, blue_id, red_id) in [
        (vec![blue.clone(), red_above.clone()], 1, 2),
        (vec![red_above, blue], 2, 1),
    ] {
        let frame = render_frame(&ws, &cam, &scene_of(bricks), &clean(), 0).unwrap();
        assert_eq!(count_blue(&frame), 0);
        assert_eq!(id_count(&frame, blue_id), 0);
        assert!(id_count(&frame, red_id) > count_blue(&alone));
    }
}

/// Std (mm) of noisy − clean depth over the central 80 x 80 px of a top-down view of the bare
/// table from `height_m`.
fn noise_std_mm(height_m: f64) -> f64 {
    let ws = open_workspace();
    let cam = camera([0.15, 0.0, height_m], [0.15, 0.0, 0.0], 320, 240);
    let scene = FrameScene::default();
    let clean_frame = render_frame(&ws, &cam, &scene, &clean(), 0).unwrap();
    let noisy_cfg = RenderConfig {
        depth_noise: DepthNoise::default(),
        seed: 11,
        ..clean()
    };
    let noisy = render_frame(&ws, &cam, &scene, &noisy_cfg, 3).unwrap();
    let mut diffs = Vec::new();
    for y in 80..160 {
        for x in 120..200 {
            let i = y * 320 + x;
            let (c, n) = (clean_frame.depth_mm[i], noisy.depth_mm[i]);
            assert!(
                (f64::from(c) - height_m * 1000.0).abs() <= 1.0,
                "table at {c} mm"
            );
            if n > 0 {
                diffs.push(f64::from(n) - f64::from(c));
            }
        }
    }
    assert!(diffs.len() > 6000, "only {} valid pixels", diffs.len());
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let var = diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / diffs.len() as f64;
    var.sqrt()
}

#[test]
fn depth_noise_std_grows_with_the_square_of_the_distance() {
    let near = noise_std_mm(0.7);
    let far = noise_std_mm(1.4);
    // σ = 0.0015 · z²: 0.74 mm and 2.94 mm (plus the 1 mm quantisation); linear would be 2x.
    let ratio = far / near;
    assert!(
        (3.0..=5.0).contains(&ratio),
        "std {near:.2} → {far:.2} mm, ratio {ratio:.2}"
    );
    assert!((2.4..=3.5).contains(&far), "std at 1.4 m {far:.2} mm");
}

#[test]
fn depth_is_zero_on_the_far_side_of_edges() {
    let ws = open_workspace();
    let cam = camera([0.15, 0.0, 0.7], [0.15, 0.0, 0.0], 320, 240);
    let scene = scene_of(vec![brick_on_table([2, 2], colors::RED, 0.15, 0.0, 0.0)]);
    let clean_frame = render_frame(&ws, &cam, &scene, &clean(), 0).unwrap();
    let noisy_cfg = RenderConfig {
        depth_noise: DepthNoise {
            dropout_rate: 0.0,
            ..DepthNoise::default()
        },
        ..clean()
    };
    let noisy = render_frame(&ws, &cam, &scene, &noisy_cfg, 0).unwrap();
    let top_mm = 700 - 19; // brick top (studs reach 4.5 mm higher)
    let (w, h) = (320usize, 240usize);
    let (mut ring, mut ring_zero, mut table, mut table_valid) = (0, 0, 0, 0);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            if clean_frame.depth_mm[i] < 695 {
                continue; // not the table
            }
            let touches_brick = [i - 1, i + 1, i - w, i + w]
                .iter()
                .any(|&j| clean_frame.depth_mm[j] > 0 && clean_frame.depth_mm[j] <= top_mm + 5);
            if touches_brick {
                ring += 1;
                ring_zero += usize::from(noisy.depth_mm[i] == 0);
            } else {
                table += 1;
                table_valid += usize::from(noisy.depth_mm[i] > 0);
            }
        }
    }
    assert!(ring > 50, "ring of {ring} px");
    assert_eq!(
        ring_zero, ring,
        "every table pixel next to the brick reads 0"
    );
    assert!(
        table_valid as f64 > 0.99 * table as f64,
        "{table_valid} of {table}"
    );
}

#[test]
fn depth_is_zero_where_the_surface_is_steep_to_the_ray() {
    let ws = open_workspace();
    let cfg = RenderConfig {
        depth_noise: DepthNoise {
            dropout_rate: 0.0,
            ..DepthNoise::default()
        },
        ..clean()
    };
    // The table seen at 6° elevation (incidence 84°) and at 40° (incidence 50°).
    for (eye, expect_valid) in [([1.15, 0.0, 0.105], false), ([0.95, 0.0, 0.67], true)] {
        let cam = camera(eye, [0.15, 0.0, 0.0], 320, 240);
        let frame = render_frame(&ws, &cam, &FrameScene::default(), &cfg, 0).unwrap();
        let clean_frame = render_frame(&ws, &cam, &FrameScene::default(), &clean(), 0).unwrap();
        let (u, v, _) = pinhole(&cam, [0.15, 0.0, 0.0]);
        assert!(pixel(&clean_frame, u, v).1 > 0, "the table is there");
        assert_eq!(pixel(&frame, u, v).1 > 0, expect_valid, "eye {eye:?}");
    }
}

#[test]
fn noise_depends_on_seed_and_frame_index_only() {
    let ws = Workspace::example();
    let cam = camera([0.95, 0.0, 0.75], [0.45, 0.0, 0.0], 160, 120);
    let scene = FrameScene::example(&ws, 0);
    let cfg = RenderConfig {
        seed: 5,
        ..RenderConfig::default()
    };
    let a = render_frame(&ws, &cam, &scene, &cfg, 7).unwrap();
    let b = render_frame(&ws, &cam, &scene, &cfg, 7).unwrap();
    assert_eq!(a, b);
    let other_index = render_frame(&ws, &cam, &scene, &cfg, 8).unwrap();
    assert_ne!(a.depth_mm, other_index.depth_mm);
    assert_eq!(a.rgb, other_index.rgb, "colour has no noise");
    let other_seed = RenderConfig { seed: 6, ..cfg };
    assert_ne!(
        a.depth_mm,
        render_frame(&ws, &cam, &scene, &other_seed, 7)
            .unwrap()
            .depth_mm
    );
}

#[test]
fn gripper_fingers_stand_at_plus_minus_half_the_opening_along_tcp_y() {
    let ws = open_workspace();
    // A side view along −x, level with the TCP, so both fingers and the gap are seen.
    let cam = camera([0.75, 0.0, 0.2], [0.15, 0.0, 0.2], 640, 480);
    for model in [GripperModel::Robotiq2F85, GripperModel::PandaHand] {
        let dims = model.dims();
        let opening_m = 0.05;
        let base_from_tcp = tool_down_pose([0.15, 0.0, 0.2], 0.0);
        let scene = FrameScene {
            gripper: Some(GripperView {
                model,
                base_from_tcp,
                opening_m,
            }),
            ..FrameScene::default()
        };
        let frame = render_frame(&ws, &cam, &scene, &clean(), 0).unwrap();
        let y_finger = 0.5 * opening_m + 0.5 * dims.finger_thickness_m;
        for side in [-1.0, 1.0] {
            // The finger's face towards the camera, at the TCP's height, in TCP coordinates.
            let in_tcp = Point3::new(0.5 * dims.finger_width_m, side * y_finger, 0.0);
            let p = base_from_tcp * in_tcp;
            let (u, v, z) = pinhole(&cam, [p.x, p.y, p.z]);
            let (rgb, depth_mm) = pixel(&frame, u, v);
            for (c, f) in rgb.iter().zip(dims.finger_rgb) {
                assert!(
                    f64::from(*c) <= f64::from(f) + 1.0 && f64::from(*c) >= 0.3 * f64::from(f),
                    "{model:?} finger at y {side}: {rgb:?}"
                );
            }
            assert!((f64::from(depth_mm) - z * 1000.0).abs() <= 1.0);
        }
        // Between the pads: nothing (the ray passes over the table to the background).
        let (u, v, _) = pinhole(&cam, [0.15, 0.0, 0.2]);
        assert_eq!(pixel(&frame, u, v), (BACKGROUND_RGB, 0), "{model:?} gap");
    }
}

#[test]
fn glare_is_bright_and_keeps_the_surface_depth() {
    let ws = open_workspace();
    let cam = camera([0.15, 0.0, 0.7], [0.15, 0.0, 0.0], 320, 240);
    let plain = render_frame(&ws, &cam, &FrameScene::default(), &clean(), 0).unwrap();
    let scene = FrameScene {
        glare: vec![Glare {
            base_point_m: [0.15, 0.0, 0.0],
            radius_m: 0.02,
        }],
        ..FrameScene::default()
    };
    let frame = render_frame(&ws, &cam, &scene, &clean(), 0).unwrap();
    let (u, v, _) = pinhole(&cam, [0.15, 0.0, 0.0]);
    let (rgb, depth) = pixel(&frame, u, v);
    assert!(rgb.iter().all(|&c| c >= 240), "glare centre {rgb:?}");
    assert_eq!(depth, pixel(&plain, u, v).1);
    assert_eq!(frame.depth_mm, plain.depth_mm);
}

#[test]
fn render_frames_equals_sequential_render_frame() {
    let ws = Workspace::example();
    let cam = camera([0.95, 0.0, 0.75], [0.45, 0.0, 0.0], 160, 120);
    let scenes: Vec<FrameScene> = (0..6).map(|k| FrameScene::example(&ws, 40 * k)).collect();
    let cfg = RenderConfig {
        seed: 42,
        ..RenderConfig::default()
    };
    let batch = render_frames(&ws, &cam, &scenes, &cfg, 100).unwrap();
    assert_eq!(batch.len(), scenes.len());
    for (k, (scene, frame)) in scenes.iter().zip(&batch).enumerate() {
        let one = render_frame(&ws, &cam, scene, &cfg, 100 + k as u64).unwrap();
        assert!(one == *frame, "frame {k} differs");
    }
    assert_ne!(batch[0], batch[1]);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let ws = Workspace::example();
    let good = camera([0.95, 0.0, 0.75], [0.45, 0.0, 0.0], 64, 48);
    let scene = FrameScene::example(&ws, 0);
    let cfg = RenderConfig::default();
    for (width, height) in [
        (0, 48),
        (64, 0),
        (8193, 48),
        (64, 100_000),
        (u32::MAX, u32::MAX),
    ] {
        let cam = CameraModel {
            intrinsics: PinholeCamera {
                width,
                height,
                ..good.intrinsics
            },
            ..good.clone()
        };
        assert!(matches!(
            render_frame(&ws, &cam, &scene, &cfg, 0),
            Err(RenderError::Camera(CameraError::ImageSize { .. }))
        ));
    }
    let nan_cam = CameraModel {
        base_from_optical: Isometry3::translation(f64::NAN, 0.0, 1.0),
        ..good.clone()
    };
    assert!(matches!(
        render_frame(&ws, &nan_cam, &scene, &cfg, 0),
        Err(RenderError::Camera(CameraError::BadPose { .. }))
    ));
    let inf_fx = CameraModel {
        intrinsics: PinholeCamera {
            fx: f64::INFINITY,
            ..good.intrinsics
        },
        ..good.clone()
    };
    assert!(render_frame(&ws, &inf_fx, &scene, &cfg, 0).is_err());

    let mut bad_brick = scene.clone();
    bad_brick.bricks[2].base_from_body = Isometry3::translation(0.0, f64::INFINITY, 0.0);
    assert!(matches!(
        render_frame(&ws, &good, &bad_brick, &cfg, 0),
        Err(RenderError::Brick { index: 2, .. })
    ));
    let mut huge = scene.clone();
    huge.bricks[0].studs = [u32::MAX, u32::MAX];
    assert!(render_frame(&ws, &good, &huge, &cfg, 0).is_err());
    let mut flat = scene.clone();
    flat.bricks[0].height_m = -0.01;
    assert!(render_frame(&ws, &good, &flat, &cfg, 0).is_err());

    let mut bad_gripper = scene.clone();
    if let Some(g) = bad_gripper.gripper.as_mut() {
        g.base_from_tcp = Isometry3::translation(f64::NAN, 0.0, 0.0);
    }
    assert!(matches!(
        render_frame(&ws, &good, &bad_gripper, &cfg, 0),
        Err(RenderError::BadPose { .. })
    ));
    let mut wide = scene.clone();
    if let Some(g) = wide.gripper.as_mut() {
        g.opening_m = 0.5;
    }
    assert!(matches!(
        render_frame(&ws, &good, &wide, &cfg, 0),
        Err(RenderError::BadOpening { .. })
    ));
    for q_rad in [vec![0.0; 5], vec![f64::NAN; 6]] {
        let mut bad_arm = scene.clone();
        if let Some(arm) = bad_arm.arm.as_mut() {
            arm.q_rad = q_rad;
        }
        assert!(matches!(
            render_frame(&ws, &good, &bad_arm, &cfg, 0),
            Err(RenderError::Arm(_))
        ));
    }
    let mut glare = scene.clone();
    glare.glare.push(Glare {
        base_point_m: [0.4, 0.0, 0.0],
        radius_m: f64::NAN,
    });
    assert!(render_frame(&ws, &good, &glare, &cfg, 0).is_err());

    let mut bad_ws = ws.clone();
    bad_ws.pick_plate.studs = [0, 12];
    assert!(render_frame(&bad_ws, &good, &scene, &cfg, 0).is_err());
    let bad_noise = RenderConfig {
        depth_noise: DepthNoise {
            dropout_rate: f64::NAN,
            ..DepthNoise::default()
        },
        ..cfg.clone()
    };
    assert!(render_frame(&ws, &good, &scene, &bad_noise, 0).is_err());

    // One bad frame fails the batch; an index past u64::MAX is an error.
    let scenes = vec![scene.clone(), bad_brick];
    assert!(render_frames(&ws, &good, &scenes, &cfg, 0).is_err());
    assert!(matches!(
        render_frames(&ws, &good, &[scene.clone(), scene], &cfg, u64::MAX),
        Err(RenderError::FrameIndexOverflow { .. })
    ));
}

/// Whether `rgb` is `base` under some shading in [ambient, full light] (each channel the same
/// fraction of the base colour, within 2 grey levels).
fn is_shade_of(rgb: [u8; 3], base: [u8; 3]) -> bool {
    let ratio = |k: usize| f64::from(rgb[k]) / f64::from(base[k]);
    let s = (ratio(0) + ratio(1) + ratio(2)) / 3.0;
    (0.34..=1.01).contains(&s)
        && (0..3).all(|k| (f64::from(rgb[k]) - s * f64::from(base[k])).abs() <= 2.0)
}

/// A solid of the arm with the axis of a cylinder or capsule: its link frame in `base`, radius
/// and end points (link frame).
struct Round {
    base_from_link: Isometry3<f64>,
    radius_m: f64,
    ends: [[f64; 3]; 2],
    rgb: [u8; 3],
}

/// The `index`-th round solid of `robot`'s body on `link`, placed at `q_rad`.
fn round_solid(robot: RobotModel, q_rad: &[f64], link: usize, index: usize) -> Round {
    let links = body::base_from_links(robot, q_rad).unwrap();
    let solid = body::solids(robot)
        .iter()
        .filter(|s| s.link == link && s.shape.axis().is_some())
        .nth(index)
        .expect("a round solid on that link");
    let (radius_m, ends) = solid.shape.axis().expect("filtered to round solids");
    Round {
        base_from_link: links[link],
        radius_m,
        ends,
        rgb: solid.rgb,
    }
}

impl Round {
    /// The point a fraction `t` along the axis, in `base`.
    fn axis_point(&self, t: f64) -> [f64; 3] {
        let [a, b] = self.ends;
        let local = Point3::from([0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t));
        let p = self.base_from_link * local;
        [p.x, p.y, p.z]
    }

    /// Optical z (m) where the ray through pixel (u, v) first meets the (infinite) cylinder
    /// around this solid's axis; `None` where it misses.
    fn front_z_at_pixel(&self, cam: &CameraModel, u: usize, v: usize) -> Option<f64> {
        let optical_from_link = cam.base_from_optical.inverse() * self.base_from_link;
        let [a, b] = self.ends.map(|e| optical_from_link * Point3::from(e));
        let axis = (b - a).normalize();
        let k = &cam.intrinsics;
        let d = nalgebra::Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
        // |t·d − a|⊥ = r with ⊥ the part across the axis: (w·w) t² + 2 (w·m) t + m·m − r² = 0.
        let w = d - axis * d.dot(&axis);
        let m = -a.coords + axis * a.coords.dot(&axis);
        let (qa, qb, qc) = (
            w.dot(&w),
            2.0 * w.dot(&m),
            m.dot(&m) - self.radius_m.powi(2),
        );
        let disc = qb * qb - 4.0 * qa * qc;
        (disc >= 0.0).then(|| (-qb - disc.sqrt()) / (2.0 * qa))
    }
}

fn arm_scene(robot: RobotModel, q_rad: &[f64]) -> FrameScene {
    FrameScene {
        arm: Some(ArmView {
            robot,
            q_rad: q_rad.to_vec(),
        }),
        ..FrameScene::default()
    }
}

/// A UR5 reaching over the table towards +x, elbow up, and a Panda leaning forward.
const UR5_Q: [f64; 6] = [2.7, -1.25, 1.6, -1.9, -1.57, 0.2];
const PANDA_Q: [f64; 7] = [0.3, 0.4, 0.1, -2.0, 0.1, 2.4, 0.8];

/// The points checked on each arm: (link, which round solid on it, fraction along its axis).
fn checked_points(robot: RobotModel) -> &'static [(usize, usize, f64)] {
    match robot {
        // Upper arm and forearm tubes; the wrist-3 housing.
        RobotModel::Ur5 => &[(2, 0, 0.5), (3, 0, 0.4), (5, 0, 0.5)],
        // Link 3 and the forearm's elbow end; link 1 above the base.
        RobotModel::Panda => &[(3, 0, 0.5), (5, 0, 0.5), (1, 0, 0.7)],
    }
}

/// For each checked point: whether the pixel it projects to shows its solid's colour at the
/// depth where that pixel's ray meets the solid (within 2 mm).
fn arm_pixels_match_fk(
    robot: RobotModel,
    frame: &RgbdFrame,
    cam: &CameraModel,
    fk_q: &[f64],
) -> Vec<bool> {
    checked_points(robot)
        .iter()
        .map(|&(link, index, t)| {
            let solid = round_solid(robot, fk_q, link, index);
            let (u, v, _) = pinhole(cam, solid.axis_point(t));
            let (rgb, depth_mm) = pixel(frame, u, v);
            let Some(z) = solid.front_z_at_pixel(cam, u, v) else {
                return false;
            };
            is_shade_of(rgb, solid.rgb) && (f64::from(depth_mm) - 1000.0 * z).abs() <= 2.0
        })
        .collect()
}

#[test]
fn the_arm_is_drawn_where_its_forward_kinematics_puts_it() {
    let ws = open_workspace();
    let cam = camera([0.3, -1.3, 0.6], [0.1, 0.0, 0.3], 640, 480);
    for (robot, q) in [
        (RobotModel::Ur5, UR5_Q.to_vec()),
        (RobotModel::Panda, PANDA_Q.to_vec()),
    ] {
        let frame = render_frame(&ws, &cam, &arm_scene(robot, &q), &clean(), 0).unwrap();
        let matched = arm_pixels_match_fk(robot, &frame, &cam, &q);
        assert!(matched.iter().all(|&m| m), "{robot:?}: {matched:?}");
        // Drawn with joint 2 moved by 0.3 rad, the links after it (frames 2 on) are elsewhere:
        // the same check fails on their points (what this test reports for an arm drawn off
        // its FK), and still holds on link 1, before the joint.
        let mut moved = q.clone();
        moved[1] += 0.3;
        let frame = render_frame(&ws, &cam, &arm_scene(robot, &moved), &clean(), 0).unwrap();
        let matched = arm_pixels_match_fk(robot, &frame, &cam, &q);
        let before_joint_2: Vec<bool> = checked_points(robot).iter().map(|p| p.0 < 2).collect();
        assert_eq!(matched, before_joint_2, "{robot:?} with joint 2 moved");
    }
}

#[test]
fn the_arm_hides_a_brick_below_it_in_colour_and_depth() {
    let ws = open_workspace();
    let robot = RobotModel::Ur5;
    let forearm = round_solid(robot, &UR5_Q, 3, 0);
    let [x, y, z_arm] = forearm.axis_point(0.5);
    assert!(z_arm > 0.2, "the forearm passes well above the table");
    let brick = brick_on_table([2, 2], colors::RED, x, y, 0.0);
    let top = [x, y, DUPLO_BRICK_HEIGHT_M];
    let cam = camera([x + 0.05, y, 0.9], [x, y, 0.0], 320, 240);
    let (u, v, z_top) = pinhole(&cam, top);
    let alone = render_frame(&ws, &cam, &scene_of(vec![brick.clone()]), &clean(), 0).unwrap();
    let (rgb, depth_mm) = pixel(&alone, u, v);
    assert!(is_red(rgb), "without the arm the brick shows: {rgb:?}");
    assert!((f64::from(depth_mm) - 1000.0 * z_top).abs() <= 1.0);
    let scene = FrameScene {
        bricks: vec![brick],
        ..arm_scene(robot, &UR5_Q)
    };
    let hidden = render_frame(&ws, &cam, &scene, &clean(), 0).unwrap();
    let (rgb, depth_mm) = pixel(&hidden, u, v);
    let z_front = forearm
        .front_z_at_pixel(&cam, u, v)
        .expect("the ray meets the forearm");
    assert!(is_shade_of(rgb, forearm.rgb) && !is_red(rgb), "{rgb:?}");
    assert!((f64::from(depth_mm) - 1000.0 * z_front).abs() <= 2.0);
    assert!(
        f64::from(depth_mm) < 1000.0 * z_top - 150.0,
        "depth is the arm's, not the brick's"
    );
    let red = |f: &RgbdFrame| {
        f.rgb
            .chunks_exact(3)
            .filter(|c| is_red([c[0], c[1], c[2]]))
            .count()
    };
    assert!(
        red(&hidden) < red(&alone) / 2,
        "{} of {} red px",
        red(&hidden),
        red(&alone)
    );
    // The instance ids agree: the brick's id where it shows, 0 (the arm) where the forearm
    // covers it, and fewer id pixels behind the arm, as many as red pixels.
    let id_at = |f: &RgbdFrame| f.instance[v * f.width as usize + u];
    assert_eq!((id_at(&alone), id_at(&hidden)), (1, 0));
    assert_eq!(id_count(&alone, 1), red(&alone));
    assert!(id_count(&hidden, 1) < id_count(&alone, 1) / 2);
    assert_eq!(id_count(&hidden, 1), red(&hidden));
}

#[test]
fn instance_ids_back_project_onto_their_brick_and_are_0_elsewhere() {
    // The example frame (16 bricks on the plates and in the gripper, the UR5, the 2F-85),
    // noise-free: every pixel with id k lies, by its depth, on brick k (box and studs, within
    // 2 mm: the depth is rounded to 1 mm); no pixel with id 0 lies inside a brick; the table
    // and the plates' tops are id 0; every brick, all partly in view, has its id.
    let ws = Workspace::example();
    let cam = camera([0.95, 0.0, 0.75], [0.45, 0.0, 0.0], 320, 240);
    let scene = FrameScene::example(&ws, 100);
    assert!(scene.arm.is_some() && scene.gripper.is_some());
    let frame = render_frame(&ws, &cam, &scene, &clean(), 0).unwrap();
    let n = scene.bricks.len();
    let mut per_id = vec![0usize; n + 1];
    let (mut table, mut plate_tops) = (0, 0);
    for (i, &id) in frame.instance.iter().enumerate() {
        let k = usize::from(id);
        assert!(k <= n, "pixel {i}: id {k} of {n} bricks");
        per_id[k] += 1;
        let Some(p) = back_project(&cam, &frame, i) else {
            assert_eq!(k, 0, "pixel {i}: a brick without depth");
            continue;
        };
        if k > 0 {
            assert!(
                in_brick(&scene.bricks[k - 1], &p, 0.002, true),
                "pixel {i}: id {k} at {p} off its brick"
            );
        } else {
            let inside = scene
                .bricks
                .iter()
                .position(|b| in_brick(b, &p, -0.002, false));
            assert_eq!(inside, None, "pixel {i}: id 0 at {p} inside a brick");
        }
        // The table top (z = 0) and the plates' tops (z = 9.6 mm), away from the bricks
        // standing on them, are never a brick's.
        let near_a_brick = scene.bricks.iter().any(|b| in_brick(b, &p, 0.002, true));
        if p.z.abs() < 0.001 && !near_a_brick {
            assert_eq!(k, 0, "table pixel {i}");
            table += 1;
        }
        if (p.z - 0.0096).abs() < 0.0005 && !near_a_brick {
            assert_eq!(k, 0, "plate pixel {i}");
            plate_tops += 1;
        }
    }
    assert!(
        table > 5000 && plate_tops > 2000,
        "{table} table, {plate_tops} plate px"
    );
    // Even the layer-0 bricks under the structure show a side (28 px at least).
    assert!(
        per_id[1..].iter().all(|&c| c >= 20),
        "ids per brick: {per_id:?}"
    );
}

#[test]
fn glare_changes_the_colour_of_a_brick_but_not_its_instance_ids() {
    let ws = open_workspace();
    let cam = camera([0.15, 0.0, 0.7], [0.15, 0.0, 0.0], 320, 240);
    let brick = brick_on_table([4, 4], colors::BLUE, 0.15, 0.0, 0.0);
    let plain = scene_of(vec![brick]);
    let top = [0.15, 0.0, DUPLO_BRICK_HEIGHT_M + STUD_HEIGHT_M];
    let glared = FrameScene {
        glare: vec![Glare {
            base_point_m: top,
            radius_m: 0.02,
        }],
        ..plain.clone()
    };
    let without = render_frame(&ws, &cam, &plain, &clean(), 0).unwrap();
    let with = render_frame(&ws, &cam, &glared, &clean(), 0).unwrap();
    let (u, v, _) = pinhole(&cam, top);
    assert!(
        pixel(&with, u, v).0.iter().all(|&c| c >= 240),
        "glare on the brick"
    );
    assert_ne!(with.rgb, without.rgb);
    assert_eq!(with.instance[v * 320 + u], 1);
    assert_eq!(with.instance, without.instance);
    assert_eq!(with.depth_mm, without.depth_mm);
}

#[test]
fn a_cylinder_link_is_shaded_smoothly_across_its_silhouette() {
    // The UR5 stretched out along −x (q = 0): its upper arm is a level tube along base x, seen
    // from straight above, so a row of the image crosses it from one silhouette edge to the
    // other. The light comes from above, a little from +y: the shade rises from each edge to
    // one highlight, strictly at every third pixel outside the highlight's flat top; a faceted
    // tube would give plateaus.
    let ws = open_workspace();
    let q = [0.0; 6];
    let tube = round_solid(RobotModel::Ur5, &q, 2, 0);
    let centre = tube.axis_point(0.5);
    let cam = camera(
        [centre[0], centre[1], 0.6],
        [centre[0], centre[1], 0.0],
        640,
        480,
    );
    let frame = render_frame(&ws, &cam, &arm_scene(RobotModel::Ur5, &q), &clean(), 0).unwrap();
    let (u, v, z_axis) = pinhole(&cam, centre);
    let width = frame.width as usize;
    let on_tube = |x: usize| {
        let d = frame.depth_mm[v * width + x];
        d > 0 && f64::from(d) < 1000.0 * z_axis
    };
    let (mut left, mut right) = (u, u);
    while left > 0 && on_tube(left - 1) {
        left -= 1;
    }
    while right + 1 < width && on_tube(right + 1) {
        right += 1;
    }
    let radius_px = cam.intrinsics.fx * tube.radius_m / (z_axis - tube.radius_m);
    assert!(
        (right - left) as f64 > 1.8 * radius_px,
        "tube {left}..{right} px, radius {radius_px:.1} px"
    );
    let green = |x: usize| frame.rgb[3 * (v * width + x) + 1];
    let peak = (left..=right).max_by_key(|&x| green(x)).unwrap();
    assert!(
        peak > left + 10 && peak + 10 < right,
        "highlight inside: {left} {peak} {right}"
    );
    // Near the highlight the shade is flat by nature (the cosine at its top): leave 12 px.
    let rising: Vec<u8> = (left + 2..peak - 12).step_by(3).map(green).collect();
    let falling: Vec<u8> = (peak + 12..right - 1).rev().step_by(3).map(green).collect();
    for side in [&rising, &falling] {
        assert!(side.len() >= 8, "{side:?}");
        assert!(
            side.windows(2).all(|w| w[1] > w[0]),
            "not strictly brighter towards the highlight: {side:?}"
        );
    }
}
