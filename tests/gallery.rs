//! The failure gallery ([`duplo_batch::report::gallery`]) on a fixture: every failure replay
//! finds in `tier3-ur5-tilt-insertion` rendered as a PNG of the stated size whose overlay (the
//! perceived pose's pure red, green and blue axes, the yellow target box) lies around the
//! brick at the crop's centre, where the recorded frame has none of those colours; a case
//! whose brick perception does not see still gives its crop; each bad case gives its exact
//! one-line error.

use std::path::{Path, PathBuf};

use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::Catalog;
use duplo_batch::perception::command::choose_pipeline;
use duplo_batch::perception::debug::to_rgb;
use duplo_batch::perception::run::Context;
use duplo_batch::progress::NoProgress;
use duplo_batch::replay::command::{ReplayJob, run_replay};
use duplo_batch::report::gallery::{BAND_PX, CROP_PX, GalleryCase, SCALE, render_case};
use image::RgbImage;

const FIXTURE: &str = "tier3-ur5-tilt-insertion";

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("datasets/fixtures/{name}.mcap"))
}

/// The failures replay finds in `name`, as gallery cases.
fn replayed_cases(name: &str) -> Vec<GalleryCase> {
    let path = fixture(name);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap();
    let (pipeline, pipeline_name) = choose_pipeline(&rec, None, &[]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let job = ReplayJob {
        output: dir.path().to_path_buf(),
        ..ReplayJob::default()
    };
    let outcome = run_replay(
        &rec,
        Catalog::embedded(),
        &pipeline,
        &pipeline_name,
        &job,
        &NoProgress,
    )
    .unwrap();
    outcome
        .replay
        .failures
        .iter()
        .map(|f| GalleryCase {
            recording: path.clone(),
            run_id: outcome.run_id.clone(),
            step: u32::try_from(f.step).unwrap(),
            brick: f.brick.clone(),
            label: f.label.name().to_string(),
            value: f.value,
            threshold: f.threshold,
            unit: f.unit.to_string(),
            evidence_time_ns: f.t_ns,
        })
        .collect()
}

/// The recorded colour frame nearest `t_ns`.
fn recorded_frame(name: &str, t_ns: i64) -> RgbImage {
    let rec = ingest::open(fixture(name), &OpenOptions::default()).unwrap();
    let (pipeline, _) = choose_pipeline(&rec, None, &[]).unwrap();
    let ctx = Context::new(&rec, &pipeline).unwrap();
    let pair = ctx
        .rgbd
        .pairs()
        .iter()
        .min_by_key(|p| p.color.stamp_ns.abs_diff(t_ns))
        .unwrap();
    to_rgb(&ctx.rgbd.decode_pair(&rec, pair).unwrap().color).unwrap()
}

/// Pixels of exactly `rgb` in the rectangle `[x0, y0, x1, y1)`.
fn count(img: &RgbImage, rgb: [u8; 3], [x0, y0, x1, y1]: [u32; 4]) -> usize {
    (y0..y1.min(img.height()))
        .flat_map(|y| (x0..x1.min(img.width())).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0 == rgb)
        .count()
}

const RED: [u8; 3] = [255, 0, 0];
const GREEN: [u8; 3] = [0, 255, 0];
const BLUE: [u8; 3] = [0, 0, 255];
const YELLOW: [u8; 3] = [255, 255, 0];

#[test]
fn every_failure_of_the_fixture_renders_as_a_png_with_the_pose_axes_around_the_brick() {
    let cases = replayed_cases(FIXTURE);
    assert!(!cases.is_empty(), "the fixture has failures");
    let (w, h) = (CROP_PX[0] * SCALE, CROP_PX[1] * SCALE);
    for case in &cases {
        let img = render_case(case, Catalog::embedded(), None).unwrap();
        assert_eq!((img.width, img.height), (w, h + BAND_PX));
        assert!(img.png.starts_with(b"\x89PNG\r\n\x1a\n"));
        let decoded = image::load_from_memory(&img.png).unwrap().to_rgb8();
        assert_eq!(decoded.dimensions(), (img.width, img.height));
        // The brick is at the crop's centre: its axes start there and are about 50 px long.
        let centre = [w / 2 - 90, h / 2 - 90, w / 2 + 90, h / 2 + 90];
        for rgb in [RED, GREEN, BLUE] {
            let n = count(&decoded, rgb, centre);
            assert!(n >= 20, "{rgb:?}: {n} px near the centre; {}", img.caption);
        }
        assert!(
            count(&decoded, YELLOW, [0, 0, w, h]) >= 20,
            "{}",
            img.caption
        );
        let raw = recorded_frame(FIXTURE, case.evidence_time_ns);
        let everywhere = [0, 0, raw.width(), raw.height()];
        for rgb in [RED, GREEN, BLUE, YELLOW] {
            assert_eq!(count(&raw, rgb, everywhere), 0, "{rgb:?} in the recording");
        }
        assert!(img.caption.contains(&case.label), "{}", img.caption);
        assert!(img.caption.contains("perceived pose"), "{}", img.caption);
    }
    let insertion = cases
        .iter()
        .find(|c| c.label == "incomplete_insertion")
        .unwrap();
    let img = render_case(insertion, Catalog::embedded(), None).unwrap();
    assert!(
        img.caption
            .contains("incomplete_insertion  seat gap 5.0 mm > 1.5 mm"),
        "{}",
        img.caption
    );
    if let Some(out) = std::env::var_os("DUPLO_GALLERY_EXAMPLE") {
        std::fs::write(out, &img.png).unwrap();
    }
}

/// A case of the fixture with its brick and time replaced.
fn probe(brick: &str, evidence_time_ns: i64) -> GalleryCase {
    GalleryCase {
        recording: fixture(FIXTURE),
        run_id: "probe".to_string(),
        step: 3,
        brick: brick.to_string(),
        label: "incomplete_insertion".to_string(),
        value: Some(5.0),
        threshold: Some(1.5),
        unit: "mm".to_string(),
        evidence_time_ns,
    }
}

#[test]
fn a_brick_not_seen_near_its_target_still_gives_the_crop_around_the_target() {
    let rec = ingest::open(fixture(FIXTURE), &OpenOptions::default()).unwrap();
    // A second in, the brick still lies on the pick plate: nothing is near its target.
    let early = rec.start_ns().unwrap() + 1_000_000_000;
    let img = render_case(&probe("2x2_brick_2", early), Catalog::embedded(), None).unwrap();
    assert!(
        img.caption
            .contains("the brick was not perceived near it: the crop shows its target"),
        "{}",
        img.caption
    );
    let decoded = image::load_from_memory(&img.png).unwrap().to_rgb8();
    let (w, h) = (CROP_PX[0] * SCALE, CROP_PX[1] * SCALE);
    assert_eq!(decoded.dimensions(), (w, h + BAND_PX));
    let centre = [w / 2 - 90, h / 2 - 90, w / 2 + 90, h / 2 + 90];
    assert!(count(&decoded, YELLOW, centre) >= 20, "{}", img.caption);
    for rgb in [RED, GREEN, BLUE] {
        assert_eq!(count(&decoded, rgb, [0, 0, w, h]), 0, "{rgb:?}");
    }
}

#[test]
fn bad_cases_give_one_line_errors_naming_the_recording_and_the_case() {
    let cases = replayed_cases(FIXTURE);
    let case = &cases[0];
    let path = fixture(FIXTURE).display().to_string();
    let rec = ingest::open(fixture(FIXTURE), &OpenOptions::default()).unwrap();
    let (pipeline, _) = choose_pipeline(&rec, None, &[]).unwrap();
    let ctx = Context::new(&rec, &pipeline).unwrap();
    let stamps: Vec<i64> = ctx.rgbd.pairs().iter().map(|p| p.color.stamp_ns).collect();
    let (first, last) = (stamps[0], stamps[stamps.len() - 1]);

    let missing = GalleryCase {
        recording: PathBuf::from("/nonexistent/run.mcap"),
        ..case.clone()
    };
    let t = case.evidence_time_ns;
    let e = render_case(&missing, Catalog::embedded(), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "/nonexistent/run.mcap: cannot read: No such file or directory (os error 2) (gallery case: step {}, brick {}, evidence time {t} ns)",
            case.step, case.brick
        )
    );

    let late = last + 5_000_000_000;
    let e = render_case(&probe("2x2_brick_2", late), Catalog::embedded(), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{path}: gallery case (step 3, brick 2x2_brick_2, evidence time {late} ns): no colour frame within 1 s of it (frames from {first} to {last} ns)"
        )
    );

    let e = render_case(&probe("no_such_brick", t), Catalog::embedded(), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{path}: gallery case (step 3, brick no_such_brick, evidence time {t} ns): the brick is not in the target spec"
        )
    );
}
