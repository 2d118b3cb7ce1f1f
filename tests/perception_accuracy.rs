//! Perception against the truth of the fixture recordings.

mod common;

use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::perception::evaluate::evaluate_recording;
use duplo_batch::perception::frame::GeometricDetector;
use duplo_batch::perception::run::PerceiveOptions;
use duplo_batch::pipeline::Pipeline;

#[test]
fn fixtures_report() {
    for (name, pipe) in [
        ("tier1-ur5-clean", "ur5-realsense"),
        ("tier2-panda-missed-grasp", "panda-sim"),
        ("tier3-ur5-tilt-insertion", "ur5-realsense"),
        ("tier3-panda-offcenter-offset", "panda-sim"),
    ] {
        let path = format!("datasets/fixtures/{name}.mcap");
        let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
        let pipeline = Pipeline::embedded(pipe).unwrap();
        let det = GeometricDetector::new(Catalog::embedded(), &pipeline.perception);
        let e = evaluate_recording(&rec, &pipeline, &det, &PerceiveOptions::default()).unwrap();
        let (mt, mr) = e.median_errors();
        println!(
            "{name}: frames {} det {} P {:.3} R {:.3} ({}/{}) med {:.2} mm {:.2} deg adds {:.3} tilt {}/{} gap {}/{} phantoms {:?}",
            e.frames,
            e.detections,
            e.precision(),
            e.recall(),
            e.true_visible_found,
            e.true_visible,
            mt * 1e3,
            mr,
            e.adds_recall(),
            e.tilted_found,
            e.tilted,
            e.gapped_found,
            e.gapped,
            e.phantoms
        );
    }
}
