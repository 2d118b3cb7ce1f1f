//! `GeometricDetector::detect_with_icp_cases` (what the Open3D side-by-side reads): one case per
//! detection, in order, whose ICP `frame::register` repeats, and detections the same as
//! `Detector::detect`'s.

use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::perception::frame::{Detector, FrameInput, GeometricDetector, register};
use duplo_batch::perception::run::Context;
use duplo_batch::pipeline::Pipeline;

#[test]
fn each_detection_has_the_icp_case_that_register_repeats() {
    let rec = ingest::open(
        "datasets/fixtures/tier1-ur5-clean.mcap",
        &OpenOptions::default(),
    )
    .unwrap();
    let pipeline = Pipeline::embedded("ur5-realsense").unwrap();
    let ctx = Context::new(&rec, &pipeline).unwrap();
    let det = GeometricDetector::new(Catalog::embedded(), &pipeline.perception);
    let mut cases_seen = 0;
    for pair in ctx.rgbd.pairs().iter().step_by(20).take(4) {
        let pixels = ctx.rgbd.decode_pair(&rec, pair).unwrap();
        let camera = ctx.rgbd.intrinsics(&rec, &pair.color).unwrap().camera;
        let base_from_camera = ctx
            .tf
            .lookup(
                &pipeline.frames.base,
                &pair.color.frame_id,
                pair.color.stamp_ns,
            )
            .ok();
        let input = FrameInput {
            stamp_ns: pair.color.stamp_ns,
            frame_index: 0,
            color: &pixels.color,
            depth: &pixels.depth,
            camera: &camera,
            base_from_camera,
            tcp_in_camera: None,
            flange_in_camera: None,
            gripper: None,
            plates: ctx.plates(),
            plate_anchors: ctx.anchors(),
        };
        let plain = det.detect(&input).unwrap();
        let (traced, cases) = det.detect_with_icp_cases(&input).unwrap();
        assert_eq!(cases.len(), traced.detections.len());
        assert_eq!(traced.detections.len(), plain.detections.len());
        for ((d, p), case) in traced.detections.iter().zip(&plain.detections).zip(&cases) {
            assert_eq!(d.camera_pose, p.camera_pose);
            let model = &det.models()[case.model];
            // A partial view has no type of its own; ICP fitted the part seen.
            if d.partial {
                assert!(d.brick_type.is_empty(), "{d:?}");
            } else {
                assert_eq!(model.type_name, d.brick_type);
            }
            assert!(!case.scene.is_empty());
            let (pose, _) = register(model, &case.scene, case.start);
            assert_eq!(pose, case.pose);
            // The yaw fold turns the pose about its own z only: the centre is ICP's.
            assert_eq!(
                case.pose.translation.vector,
                d.camera_pose.translation.vector
            );
        }
        cases_seen += cases.len();
    }
    assert!(cases_seen > 0, "no detection on the fixture's frames");
}
