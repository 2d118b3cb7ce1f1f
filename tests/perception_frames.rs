//! The per-frame detector on fixture frames changed in ways a real camera changes them: a
//! specular highlight, another depth and colour encoding.

use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::msg::image::{Gray32FImage, Pixels};
use duplo_batch::perception::frame::{Detector, FrameInput, GeometricDetector};
use duplo_batch::perception::run::Context;
use duplo_batch::pipeline::Pipeline;
use image::{Luma, Rgba, RgbaImage};

fn frame(
    name: &str,
    pipe: &str,
    index: usize,
) -> (
    Pixels,
    Pixels,
    duplo_batch::model::camera::PinholeCamera,
    Pipeline,
) {
    let path = format!(
        "{}/datasets/fixtures/{name}.mcap",
        env!("CARGO_MANIFEST_DIR")
    );
    let rec = ingest::open(path, &OpenOptions::default()).unwrap();
    let pipeline = Pipeline::embedded(pipe).unwrap();
    let ctx = Context::new(&rec, &pipeline).unwrap();
    let pair = ctx.rgbd.pairs()[index].clone();
    let px = ctx.rgbd.decode_pair(&rec, &pair).unwrap();
    let cam = ctx.rgbd.intrinsics(&rec, &pair.color).unwrap().camera;
    (px.color, px.depth, cam, pipeline)
}

fn detect(
    color: &Pixels,
    depth: &Pixels,
    cam: &duplo_batch::model::camera::PinholeCamera,
    p: &Pipeline,
) -> Vec<(String, String, [f64; 3])> {
    let det = GeometricDetector::new(Catalog::embedded(), &p.perception);
    let input = FrameInput {
        stamp_ns: 0,
        frame_index: 0,
        color,
        depth,
        camera: cam,
        base_from_camera: None,
        tcp_in_camera: None,
        flange_in_camera: None,
        gripper: None,
        plates: &[],
        plate_anchors: &[],
    };
    let mut out: Vec<_> = det
        .detect(&input)
        .unwrap()
        .detections
        .into_iter()
        .map(|d| {
            let t = d.camera_pose.translation.vector;
            (d.color, d.brick_type, [t.x, t.y, t.z])
        })
        .collect();
    out.sort_by(|a, b| a.2[0].total_cmp(&b.2[0]));
    out
}

#[test]
fn specular_highlights_on_the_plates_and_on_a_brick_make_no_phantom_and_lose_no_brick() {
    let (color, depth, cam, p) = frame("tier3-panda-offcenter-offset", "panda-sim", 0);
    let before = detect(&color, &depth, &cam, &p);
    assert!(before.len() >= 4, "{before:?}");
    let Pixels::Rgb8(mut img) = color else {
        panic!("rgb8 fixture")
    };
    // Saturated white discs, 5 px across, on a grid over the whole frame: on plates, table and
    // brick tops alike (the reference system's real-robot false positives).
    let (w, h) = img.dimensions();
    for cy in (10..h).step_by(37) {
        for cx in (10..w).step_by(41) {
            for y in cy.saturating_sub(2)..(cy + 3).min(h) {
                for x in cx.saturating_sub(2)..(cx + 3).min(w) {
                    img.put_pixel(x, y, image::Rgb([255, 255, 255]));
                }
            }
        }
    }
    let after = detect(&Pixels::Rgb8(img), &depth, &cam, &p);
    assert_eq!(after.len(), before.len(), "{before:?}\n{after:?}");
    for (a, b) in after.iter().zip(&before) {
        assert_eq!((&a.0, &a.1), (&b.0, &b.1));
        let d = ((a.2[0] - b.2[0]).powi(2) + (a.2[1] - b.2[1]).powi(2) + (a.2[2] - b.2[2]).powi(2))
            .sqrt();
        assert!(d < 0.002, "{a:?} vs {b:?}");
    }
}

#[test]
fn metres_in_32fc1_and_rgba8_colour_give_the_same_bricks_as_millimetres_and_rgb8() {
    let (color, depth, cam, p) = frame("tier1-ur5-clean", "ur5-realsense", 0);
    let reference = detect(&color, &depth, &cam, &p);
    assert_eq!(reference.len(), 2, "{reference:?}");
    let Pixels::Depth16(mm) = &depth else {
        panic!("16UC1 fixture")
    };
    let metres = Gray32FImage::from_fn(mm.width(), mm.height(), |x, y| {
        let v = mm.get_pixel(x, y).0[0];
        Luma([if v == 0 {
            f32::NAN
        } else {
            f32::from(v) * 1e-3
        }])
    });
    let Pixels::Rgb8(rgb) = &color else {
        panic!("rgb8 fixture")
    };
    let rgba = RgbaImage::from_fn(rgb.width(), rgb.height(), |x, y| {
        let c = rgb.get_pixel(x, y).0;
        Rgba([c[0], c[1], c[2], 255])
    });
    let other = detect(&Pixels::Rgba8(rgba), &Pixels::Depth32F(metres), &cam, &p);
    assert_eq!(other.len(), reference.len());
    for (a, b) in other.iter().zip(&reference) {
        assert_eq!((&a.0, &a.1), (&b.0, &b.1));
        for k in 0..3 {
            assert!((a.2[k] - b.2[k]).abs() < 1e-5, "{a:?} vs {b:?}");
        }
    }
}
