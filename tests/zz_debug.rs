use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::msg::duplo::BrickStateArray;
use duplo_batch::perception::debug;
use duplo_batch::perception::evaluate::Evaluator;
use duplo_batch::perception::frame::GeometricDetector;
use duplo_batch::perception::plane::DepthRange;
use duplo_batch::perception::run::{Context, PerceiveOptions, perceive};
use duplo_batch::perception::segment::Cloud;
use duplo_batch::pipeline::Pipeline;

#[test]
fn dump() {
    let name = std::env::var("FIX").unwrap_or("tier1-ur5-clean".into());
    let pipe = std::env::var("PIPE").unwrap_or("ur5-realsense".into());
    let frames: Vec<u64> = std::env::var("FRAMES")
        .unwrap_or("0".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let rec = ingest::open(
        format!("datasets/fixtures/{name}.mcap"),
        &OpenOptions::default(),
    )
    .unwrap();
    let pipeline = Pipeline::embedded(&pipe).unwrap();
    let det = GeometricDetector::new(Catalog::embedded(), &pipeline.perception);
    let ctx = Context::new(&rec, &pipeline).unwrap();
    let truth: Vec<BrickStateArray> =
        duplo_batch::sync::typed_series::<BrickStateArray>(&rec, "/gt/bricks")
            .unwrap()
            .into_iter()
            .map(|x| x.1)
            .collect();
    let plate_z = ctx
        .plates()
        .iter()
        .find(|p| p.0 == "assembly_plate")
        .map(|p| p.1.translation.vector.z)
        .unwrap_or(0.0);
    let mut ev = Evaluator::new(Catalog::embedded(), truth, plate_z);
    let range = DepthRange {
        min_m: 0.2,
        max_m: 1.5,
    };
    perceive::<Box<dyn std::error::Error>>(&ctx, &det, &PerceiveOptions::default(), &duplo_batch::progress::NoProgress, |f, px| {
        if !frames.contains(&f.frame_index) { return Ok(()); }
        let cloud = Cloud::from_depth(&px.depth, &f.camera, range).unwrap();
        let truth = ev.truth_at(&f, &cloud).unwrap();
        println!("frame {} plates {:?}", f.frame_index, ctx.plates().iter().map(|p| (&p.0, p.1.translation.vector)).collect::<Vec<_>>());
        for t in &truth { println!("  GT {} {} {} vis {:.2} tilt {:.1} gap {:.4} at {:?}", t.name, t.color, t.brick_type, t.visible_fraction, t.tilt_deg, t.seat_gap_m, t.camera_pose.translation.vector.as_slice()); }
        for d in &f.detections { println!("  DET {} {} box {:?} score {:.2} fit {:.2}/{:.4} vis {:.2} tilt {:.1} bot {:.4} {:?} at {:?}", d.color, d.brick_type, d.box_size_m, d.score, d.fit.inlier_fraction, d.fit.rmse_m, d.visible_fraction, d.tilt_deg, d.bottom_height_m, d.gripper, d.camera_pose.translation.vector.as_slice()); }
        println!("  rejected {:?}", f.rejected);
        let mut img = debug::to_rgb(&px.color).unwrap();
        let dets: Vec<_> = f.detections.iter().map(|d| (d.clone(), None)).collect();
        debug::draw_detections(&mut img, &f.camera, &dets, |t| { let c = Catalog::embedded().get(t)?; Some([c.studs[0] as f64*0.016, c.studs[1] as f64*0.016, 0.0192]) });
        for t in &truth { debug::axes(&mut img, &f.camera, &t.camera_pose, 0.015); }
        let img = image::imageops::resize(&img, img.width()*3, img.height()*3, image::imageops::FilterType::Nearest);
        img.save(format!("/tmp/dbg_{}.png", f.frame_index)).unwrap();
        Ok(())
    }).unwrap();
}
