//! `dataset --format bop` end to end: two fixture recordings (`--every 10`) written by the real
//! binary, the layout checked here, then read back by the BOP toolkit's own reader
//! (`tests/peers/bop_check.py`, `bop_toolkit_lib.inout`), which checks every annotation against
//! its images and the model at its pose and prints what it measured; the numbers are asserted
//! here. Without the peer (numpy, scipy, imageio, pypng under `DUPLO_PYTHON`) it fails, it
//! does not skip.

mod common;
use common::{peer_json, run, stderr};

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

const FIXTURES: [&str; 2] = ["tier1-ur5-clean", "tier2-panda-missed-grasp"];
const EVERY: u64 = 10;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("datasets/fixtures/{name}.mcap"))
}

/// The BOP dataset of [`FIXTURES`], written once for every test of this file.
fn dataset() -> &'static Path {
    static OUT: OnceLock<tempfile::TempDir> = OnceLock::new();
    OUT.get_or_init(|| {
        let tmp = tempfile::tempdir().expect("tempdir");
        let out = tmp.path().join("bop");
        let [a, b] = FIXTURES.map(fixture);
        let o = run(&[
            "dataset",
            a.to_str().expect("utf-8"),
            b.to_str().expect("utf-8"),
            "--format",
            "bop",
            "-o",
            out.to_str().expect("utf-8"),
            "--every",
            &EVERY.to_string(),
            "--quiet",
        ]);
        assert!(o.status.success(), "dataset failed: {}", stderr(&o));
        tmp
    })
    .path()
    .join("bop")
    .leak()
}

fn read_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn two_recordings_become_two_scenes_of_bops_layout() {
    let out = dataset();
    assert!(out.join("camera.json").is_file());
    let models = files_in(&out.join("models"));
    assert_eq!(
        models,
        [
            "models_info.json",
            "obj_000001.ply",
            "obj_000002.ply",
            "obj_000003.ply",
            "obj_000004.ply"
        ]
    );
    // Nothing else: no staging left behind.
    assert_eq!(files_in(out), ["camera.json", "models", "train"]);
    // Scene ids are the inputs' indices + 1.
    assert_eq!(files_in(&out.join("train")), ["000001", "000002"]);
    for scene in ["000001", "000002"] {
        let dir = out.join("train").join(scene);
        assert_eq!(
            files_in(&dir),
            [
                "depth",
                "mask",
                "mask_visib",
                "rgb",
                "scene_camera.json",
                "scene_gt.json",
                "scene_gt_info.json",
                "scene_gt_quality.json"
            ]
        );
        let gt = read_json(&dir.join("scene_gt.json"));
        let gt = gt.as_object().expect("an object");
        // Image ids are the frames' indices in the recording: every 10th, from 0.
        let ids: Vec<u64> = gt.keys().map(|k| k.parse().expect("numeric id")).collect();
        assert!(ids.len() >= 10, "{scene}: {ids:?}");
        assert_eq!(ids[0], 0);
        assert!(ids.iter().all(|i| i % EVERY == 0), "{scene}: {ids:?}");
        let rgb: Vec<String> = ids.iter().map(|i| format!("{i:06}.png")).collect();
        let mut sorted = rgb.clone();
        sorted.sort();
        assert_eq!(files_in(&dir.join("rgb")), sorted);
        assert_eq!(files_in(&dir.join("depth")), sorted);
        let annotations: usize = gt.values().map(|v| v.as_array().expect("list").len()).sum();
        assert!(annotations > 0);
        assert_eq!(files_in(&dir.join("mask")).len(), annotations);
        assert_eq!(files_in(&dir.join("mask_visib")).len(), annotations);
        let quality = read_json(&dir.join("scene_gt_quality.json"));
        let first = &quality[ids[0].to_string()][0];
        assert_eq!(first["label_source"], "truth");
        assert_eq!(first["inlier_fraction"], 1.0);
        assert!(first["color"].is_string() && first["name"].is_string());
    }
}

#[test]
fn the_bop_toolkit_reads_it_back_and_every_mask_fits_its_pose() {
    let report: Value = peer_json(
        "numpy, scipy, imageio, png",
        "peers/bop_check.py",
        &[dataset().as_os_str()],
    );
    eprintln!("bop_check: {report}");

    let models = report["models"].as_object().expect("models");
    assert_eq!(models.len(), 4);
    for (id, m) in models {
        assert!(
            m["pts"].as_u64() > Some(0) && m["faces"].as_u64() > Some(0),
            "{id}: {m}"
        );
        assert_eq!(m["unit_normals"], true, "{id}");
        assert!(m["diameter_err"].as_f64() < Some(1e-3), "{id}: {m}");
        assert!(m["extent_err"].as_f64() < Some(1e-3), "{id}: {m}");
    }
    // brick_2x2 (obj 1) turns onto itself every quarter, the others every half turn.
    assert_eq!(models["1"]["symmetries"], 3);
    for id in ["2", "3", "4"] {
        assert_eq!(models[id]["symmetries"], 1, "{id}");
    }

    let scenes = report["scenes"].as_array().expect("scenes");
    assert_eq!(scenes.len(), 2);
    for s in scenes {
        assert_eq!(s["split"], "train");
        assert_eq!(s["same_ids"], true, "{s}");
        assert_eq!(s["size_mismatches"], 0, "{s}");
        assert_eq!(s["depth_not_uint16"], 0, "{s}");
        assert_eq!(s["k_mismatches"], 0, "{s}");
        assert_eq!(s["depth_scale"], serde_json::json!([1.0]));
        assert_eq!(s["label_sources"], serde_json::json!(["truth"]));
    }

    let g = &report["gt"];
    let f = |k: &str| g[k].as_f64().unwrap_or(f64::NAN);
    assert!(f("count") > 0.0, "{g}");
    // The source labels only bricks with pixels in view.
    assert_eq!(f("in_view"), f("count"), "{g}");
    assert_eq!(f("bad_mask_png"), 0.0, "{g}");
    assert_eq!(
        f("visib_outside_mask_px"),
        0.0,
        "mask_visib within mask: {g}"
    );
    assert_eq!(
        f("count_mismatches"),
        0.0,
        "px_count_* are the PNGs' counts: {g}"
    );
    assert!(f("max_visib_fract_err") < 1e-9, "{g}");
    assert_eq!(f("bbox_visib_mismatches"), 0.0, "{g}");
    // The model at its pose covers its mask: projected vertices span the mask's box to 2 px
    // and land on it; the visible pixels lie inside the projection, at the model's depth.
    assert!(f("max_bbox_err_px") <= 2.0, "{g}");
    assert!(f("max_bbox_obj_err_px") <= 2.0, "{g}");
    assert!(f("min_vertex_on_mask") >= 0.99, "{g}");
    assert!(f("min_visib_in_projection") >= 1.0, "{g}");
    assert!(f("min_depth_agreement") >= 0.99, "{g}");
}
