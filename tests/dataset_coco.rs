//! `duplo-batch dataset --format coco` end to end on two fixture recordings: pycocotools loads
//! `annotations/instances.json`; every annotation's RLE decodes to exactly the brick's pixels in
//! the recording's own `/gt/instances` image (read in Python with `mcap` + `mcap_ros2`), with its
//! `area` and `bbox`; every painted brick of a written frame has its annotation; every PNG is the
//! recording's colour frame; COCOeval of the truth as detections gives AP 1.0 (segm and bbox).
//! Shards into one folder write one annotation file each (an empty shard too), with disjoint ids
//! that together are the unsharded dataset's.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use common::{peer_json, run, stderr};
use duplo_batch::batch::Shard;
use duplo_batch::output::run_id::run_id_of_files;
use serde_json::Value;

const PEERS: &str = "pycocotools, mcap, mcap_ros2, imageio, numpy";
const EVERY: u64 = 10;

fn fixtures() -> [String; 2] {
    ["tier1-ur5-clean.mcap", "tier3-ur5-tilt-insertion.mcap"]
        .map(|f| format!("{}/datasets/fixtures/{f}", env!("CARGO_MANIFEST_DIR")))
}

/// Runs the command on the fixtures into `out`, with `extra` arguments.
fn dataset(out: &Path, extra: &[&str]) {
    let [a, b] = fixtures();
    let every = EVERY.to_string();
    let out_arg = out.display().to_string();
    let mut args = vec![
        "dataset", &a, &b, "--format", "coco", "-o", &out_arg, "--every", &every, "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "dataset failed: {}", stderr(&o));
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn ids(json: &Value, list: &str) -> BTreeSet<u64> {
    json[list]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["id"].as_u64().unwrap())
        .collect()
}

#[test]
fn coco_of_two_fixtures_decodes_to_the_recorded_truth_and_scores_ap_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("coco");
    dataset(&out, &[]);
    let ann_file = out.join("annotations/instances.json");
    let json = read_json(&ann_file);

    // Every 10th frame of each recording, scene = input index + 1, ids from scene and frame.
    let images = json["images"].as_array().unwrap();
    for scene in [1u64, 2] {
        let frames: Vec<u64> = images
            .iter()
            .filter(|i| i["scene"] == scene)
            .map(|i| i["frame_index"].as_u64().unwrap())
            .collect();
        assert!(frames.len() >= 12, "scene {scene}: {frames:?}");
        assert!(
            frames
                .iter()
                .enumerate()
                .all(|(k, f)| *f == k as u64 * EVERY),
            "scene {scene}: {frames:?}"
        );
    }
    for i in images {
        let (scene, frame) = (
            i["scene"].as_u64().unwrap(),
            i["frame_index"].as_u64().unwrap(),
        );
        assert_eq!(i["id"], scene * 1_000_000 + frame);
        assert_eq!(i["file_name"], format!("{scene:06}_{frame:06}.png"));
        assert!(
            out.join("images")
                .join(i["file_name"].as_str().unwrap())
                .is_file()
        );
    }
    let categories = json["categories"].as_array().unwrap();
    let objects =
        duplo_batch::dataset::frame::objects(duplo_batch::model::catalog::Catalog::embedded());
    assert_eq!(categories.len(), objects.len());

    let r: Value = peer_json(PEERS, "peers/coco_check.py", &[&ann_file]);
    eprintln!("coco_check: {r}");
    let n = |k: &str| r[k].as_u64().unwrap_or_else(|| panic!("{k} in {r}"));
    let annotations = json["annotations"].as_array().unwrap().len() as u64;
    assert_eq!(n("images"), images.len() as u64);
    assert_eq!(n("annotations"), annotations);
    assert!(annotations > images.len() as u64, "{r}");
    assert_eq!(n("categories"), objects.len() as u64);
    assert_eq!(n("unique_image_ids"), n("images"));
    assert_eq!(n("unique_annotation_ids"), annotations);
    assert_eq!(n("compressed_rle"), annotations);
    assert_eq!(n("frames_without_truth"), 0, "{r}");
    assert_eq!(n("png_mismatch"), 0, "{r}");
    assert_eq!(n("masks_checked"), annotations);
    assert_eq!(n("mask_mismatch_pixels"), 0, "{r}");
    assert!(n("visible_pixels") > 0);
    assert_eq!(n("area_mismatch"), 0, "{r}");
    assert_eq!(n("bbox_mismatch"), 0, "{r}");
    assert_eq!(n("missing"), 0, "{r}");
    assert_eq!(n("extra"), 0, "{r}");
    assert_eq!(r["ap_segm"].as_f64(), Some(1.0), "{r}");
    assert_eq!(r["ap_bbox"].as_f64(), Some(1.0), "{r}");
}

/// The smallest shard count that gives the two fixtures to different shards (shards share
/// inputs out by run id).
fn splitting_shard_count() -> u64 {
    let keys = fixtures().map(|f| run_id_of_files(&[Path::new(&f)]).unwrap());
    let shard_of = |count: u64, key: &str| {
        (1..=count)
            .find(|&index| Shard { index, count }.takes(key))
            .unwrap()
    };
    (2..=16)
        .find(|&n| shard_of(n, &keys[0]) != shard_of(n, &keys[1]))
        .expect("two run ids split among at most 16 shards")
}

#[test]
fn shards_share_one_folder_and_together_are_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    dataset(&whole, &[]);
    let sharded: PathBuf = dir.path().join("sharded");
    let count = splitting_shard_count();
    for i in 1..=count {
        dataset(&sharded, &["--shard", &format!("{i}/{count}")]);
    }

    let annotations = sharded.join("annotations");
    assert!(!annotations.join("instances.json").exists());
    let parts: Vec<Value> = (1..=count)
        .map(|i| read_json(&annotations.join(format!("instances.shard-{i}-of-{count}.json"))))
        .collect();
    let all = read_json(&whole.join("annotations/instances.json"));
    for list in ["images", "annotations"] {
        let sets: Vec<BTreeSet<u64>> = parts.iter().map(|p| ids(p, list)).collect();
        assert_eq!(sets.iter().filter(|s| !s.is_empty()).count(), 2, "{list}");
        let mut union = BTreeSet::new();
        for s in &sets {
            assert!(union.is_disjoint(s), "{list}: shards share ids");
            union.extend(s);
        }
        assert_eq!(union, ids(&all, list), "{list}");
    }
    let png = |dir: &Path| -> BTreeSet<String> {
        std::fs::read_dir(dir.join("images"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(png(&sharded), png(&whole));
    assert_eq!(parts[0]["info"]["shard"], format!("1/{count}"));
}
