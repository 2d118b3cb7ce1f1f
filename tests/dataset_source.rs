//! The dataset's frames and labels from the fixture recordings: truth masks agree with the
//! models rendered at the true poses, and perception's auto-labels agree with the truth.

use duplo_batch::dataset::LabelSource;
mod common;

use duplo_batch::dataset::frame::{LabeledFrame, Mask};
use duplo_batch::dataset::render::silhouette;
use duplo_batch::dataset::source::{SourceOptions, for_each_batch, recording_info};
use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::Catalog;
use duplo_batch::perception::command::choose_pipeline;
use duplo_batch::progress::NoProgress;

fn fixture(name: &str) -> String {
    format!(
        "{}/datasets/fixtures/{name}.mcap",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn frames(name: &str, labels: LabelSource, every: u64) -> Vec<LabeledFrame> {
    frames_of(&fixture(name), labels, every)
}

fn frames_of(path: &str, labels: LabelSource, every: u64) -> Vec<LabeledFrame> {
    let rec = ingest::open(path, &OpenOptions::default()).unwrap();
    let (pipeline, _) = choose_pipeline(&rec, None, &[]).unwrap();
    let info = recording_info(&rec, 0, labels).unwrap();
    let options = SourceOptions {
        labels,
        every,
        ..SourceOptions::default()
    };
    let mut out = Vec::new();
    let summary = for_each_batch(
        &rec,
        &info,
        &pipeline,
        Catalog::embedded(),
        &options,
        &NoProgress,
        |f| {
            out.extend(f);
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(summary.skipped, 0, "{:?}", summary.first_skip);
    assert_eq!(summary.frames as usize, out.len());
    out
}

fn iou(a: &Mask, b: &Mask) -> f64 {
    let [w, h] = a.image_size;
    let (mut inter, mut union) = (0u64, 0u64);
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (a.get(x, y), b.get(x, y));
            inter += u64::from(p && q);
            union += u64::from(p || q);
        }
    }
    if union == 0 {
        0.0
    } else {
        inter as f64 / union as f64
    }
}

/// The silhouette at the recorded pose matches the simulator's painting of every brick that
/// nothing hides; a pose 4 mm off does not.
#[test]
fn truth_masks_match_the_models_at_the_true_poses() {
    let frames = frames("tier3-ur5-tilt-insertion", LabelSource::Truth, 10);
    assert_eq!(frames.len(), 22, "219 pairs, every 10th");
    let (mut ious, mut shifted) = (Vec::new(), Vec::new());
    for f in &frames {
        assert!(!f.instances.is_empty());
        for i in &f.instances {
            assert!(i.px_count_visib() <= i.px_count_all());
            assert!(i.px_count_valid <= i.px_count_all());
            let s = silhouette(&i.object, &i.camera_from_model, &f.camera).unwrap();
            if (i.px_count_visib() as f64) < 0.98 * s.mask.area() as f64 || s.mask.area() < 50 {
                continue;
            }
            ious.push(iou(&s.mask, &i.mask_visib));
            let off = nalgebra::Isometry3::translation(0.004, 0.0, 0.0) * i.camera_from_model;
            shifted.push(iou(
                &silhouette(&i.object, &off, &f.camera).unwrap().mask,
                &i.mask_visib,
            ));
        }
    }
    ious.sort_by(f64::total_cmp);
    shifted.sort_by(f64::total_cmp);
    println!(
        "unoccluded bricks: {}, IoU min {:.3} median {:.3}; 4 mm off: median {:.3}",
        ious.len(),
        ious[0],
        ious[ious.len() / 2],
        shifted[shifted.len() / 2]
    );
    assert!(ious.len() >= 20, "{}", ious.len());
    assert!(ious[0] > 0.9, "worst IoU {}", ious[0]);
    assert!(shifted[shifted.len() / 2] < 0.9);
}

/// Perception's labels on the same frames: each truth brick in clear view has a perceived
/// label of its colour whose visible mask overlaps it.
#[test]
fn perception_labels_agree_with_the_truth() {
    let truth = frames("tier1-ur5-clean", LabelSource::Truth, 8);
    let perceived = frames("tier1-ur5-clean", LabelSource::Perception, 8);
    assert_eq!(truth.len(), perceived.len());
    let mut ious = Vec::new();
    let mut missed = 0;
    for (t, p) in truth.iter().zip(&perceived) {
        assert_eq!(t.stamp_ns, p.stamp_ns);
        for ti in t
            .instances
            .iter()
            .filter(|i| i.visib_fract() > 0.9 && i.px_count_visib() > 100 && !i.held)
        {
            let best = p
                .instances
                .iter()
                .filter(|pi| pi.color == ti.color)
                .map(|pi| iou(&pi.mask_visib, &ti.mask_visib))
                .fold(0.0, f64::max);
            if best < 0.5 {
                missed += 1;
            }
            ious.push(best);
        }
        for pi in &p.instances {
            assert_eq!(pi.quality.source, LabelSource::Perception);
            assert!(pi.quality.track_id.is_some());
            assert!((0.0..=1.0).contains(&pi.quality.depth_agreement));
        }
    }
    ious.sort_by(f64::total_cmp);
    println!(
        "bricks in clear view: {}, perceived IoU median {:.3}, missed {missed}",
        ious.len(),
        ious[ious.len() / 2]
    );
    assert!(ious.len() >= 10);
    assert!(
        ious[ious.len() / 2] > 0.8,
        "median {}",
        ious[ious.len() / 2]
    );
    assert!(missed * 10 <= ious.len(), "{missed} of {}", ious.len());
}

/// Perception's labels read only what a robot records: the same recording with `/gt/*`,
/// `/assembly/event` and the generator's verdicts removed (by the `mcap` package) gives the
/// same labels, pose for pose and pixel for pixel.
#[test]
fn perception_labels_need_no_truth_and_no_events() {
    let tmp = tempfile::tempdir().unwrap();
    let src = fixture("tier1-ur5-clean");
    let out = tmp.path().join("robot-only.mcap");
    let kept = common::strip_recording(&src, &out, &["/gt/", "/assembly/event"]);
    assert!(
        kept.keys()
            .all(|t| !t.starts_with("/gt/") && t != "/assembly/event"),
        "{kept:?}"
    );
    let full = frames("tier1-ur5-clean", LabelSource::Perception, 8);
    let robot_only = frames_of(out.to_str().unwrap(), LabelSource::Perception, 8);
    assert_eq!(full.len(), robot_only.len());
    let labels = |f: &LabeledFrame| {
        f.instances
            .iter()
            .map(|i| {
                (
                    i.instance_id,
                    i.color.clone(),
                    i.camera_from_model,
                    i.mask_visib.clone(),
                )
            })
            .collect::<Vec<_>>()
    };
    let mut count = 0;
    for (a, b) in full.iter().zip(&robot_only) {
        assert_eq!(a.stamp_ns, b.stamp_ns);
        assert_eq!(labels(a), labels(b));
        count += a.instances.len();
    }
    assert!(
        count >= 10,
        "{count} labels: the comparison must cover labels"
    );
}
