//! Perception's Parquet tables: `detections.parquet` (every region a frame's detector looked
//! at, with its verdict), `poses.parquet` (one row per accepted detection, its pose in the base
//! and camera frames, fit quality and track) and `tracks.parquet` (one row per track and fusion
//! window). Column names, types and units are in `schemas/perception/*.json`, whose version
//! ([`SCHEMA_VERSION`]) every file also carries as `duplo.schema_version`; every row carries the
//! run id.
//!
//! Errors are the output stage's ([`OutputError`]: the file and what failed). Each table is
//! written to a temporary name and renamed when complete
//! ([`RowTable`]), in row groups of at most [`crate::output::rows::BATCH_ROWS`] rows, so memory
//! holds one batch per table whatever the recording's length.

use std::path::Path;

use arrow::datatypes::{DataType, Field};

use super::detection::Detection;
use super::frame::{Rejected, Rejection};
use super::track::FusedPose;
use crate::output::OutputError;
use crate::output::rows::{Cell, RowTable, pose_cells, pose_fields, time_field};

/// Version of the three tables' layout; bumped whenever a column changes.
pub const SCHEMA_VERSION: &str = "1";

/// The schema files, embedded (the tests check the written tables against them).
pub const SCHEMA_FILES: [(&str, &str); 3] = [
    (
        "detections",
        include_str!("../../schemas/perception/detections.json"),
    ),
    ("poses", include_str!("../../schemas/perception/poses.json")),
    (
        "tracks",
        include_str!("../../schemas/perception/tracks.json"),
    ),
];

/// The `detections` table's columns.
pub fn detection_fields() -> Vec<Field> {
    let s = |n: &str, null| Field::new(n, DataType::Utf8, null);
    let f = |n: &str, null| Field::new(n, DataType::Float64, null);
    vec![
        s("run_id", false),
        time_field("log_time"),
        Field::new("frame_index", DataType::UInt64, false),
        Field::new("region_index", DataType::UInt32, false),
        s("verdict", false),
        Field::new("accepted", DataType::Boolean, false),
        Field::new("track_id", DataType::UInt64, true),
        s("color", false),
        s("type", false),
        s("region", false),
        s("gripper", false),
        f("score", true),
        f("color_delta_e", true),
        f("box_long_m", true),
        f("box_short_m", true),
        Field::new("pixels", DataType::UInt32, false),
        Field::new("bbox_u0", DataType::UInt32, false),
        Field::new("bbox_v0", DataType::UInt32, false),
        Field::new("bbox_u1", DataType::UInt32, false),
        Field::new("bbox_v1", DataType::UInt32, false),
    ]
}

/// The `poses` table's columns.
pub fn pose_table_fields() -> Vec<Field> {
    let s = |n: &str| Field::new(n, DataType::Utf8, false);
    let f = |n: &str| Field::new(n, DataType::Float64, false);
    let mut v = vec![
        s("run_id"),
        time_field("log_time"),
        Field::new("frame_index", DataType::UInt64, false),
        Field::new("track_id", DataType::UInt64, true),
        s("color"),
        s("type"),
        s("region"),
        s("gripper"),
    ];
    v.extend(pose_fields("base", true));
    v.extend(pose_fields("cam", false));
    v.extend([
        f("tilt_deg"),
        f("bottom_height_m"),
        f("inlier_fraction"),
        f("rmse_m"),
        Field::new("icp_iterations", DataType::UInt32, false),
        f("visible_fraction"),
        f("score"),
    ]);
    v
}

/// The `tracks` table's columns.
pub fn track_fields() -> Vec<Field> {
    let s = |n: &str| Field::new(n, DataType::Utf8, false);
    let f = |n: &str| Field::new(n, DataType::Float64, false);
    let mut v = vec![
        s("run_id"),
        Field::new("track_id", DataType::UInt64, false),
        s("color"),
        s("type"),
        s("region"),
        s("state"),
        time_field("window_start"),
        time_field("window_end"),
        Field::new("observations", DataType::UInt32, false),
    ];
    v.extend(pose_fields("base", false));
    v.extend(pose_fields("cam", false));
    v.extend(pose_fields("tcp", true));
    v.extend([
        f("translation_spread_m"),
        f("rotation_spread_deg"),
        f("mean_inlier_fraction"),
        f("mean_visible_fraction"),
    ]);
    v
}

/// The name a rejection is written under.
pub fn verdict_name(r: Rejection) -> &'static str {
    match r {
        Rejection::NoTopFace => "no_top_face",
        Rejection::NoCatalogType => "no_catalog_type",
        Rejection::OnGripper => "on_gripper",
        Rejection::ColorNotInType => "color_not_in_type",
        Rejection::PoorFit => "poor_fit",
        Rejection::TooLow => "too_low",
        Rejection::Implausible => "implausible",
        Rejection::SeenThrough => "seen_through",
    }
}

/// Rows written per table.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TableRows {
    pub detections: u64,
    pub poses: u64,
    pub tracks: u64,
}

/// The three tables of one `perceive` run in `dir`.
pub struct PerceptionTables {
    run_id: String,
    detections: RowTable,
    poses: RowTable,
    tracks: RowTable,
}

impl PerceptionTables {
    /// Starts `detections.parquet`, `poses.parquet` and `tracks.parquet` in `dir` (created).
    pub fn create(dir: &Path, run_id: &str) -> Result<PerceptionTables, OutputError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| OutputError::io(dir, "cannot create the output folder", e))?;
        Ok(PerceptionTables {
            run_id: run_id.to_string(),
            detections: RowTable::create(
                &dir.join("detections.parquet"),
                detection_fields(),
                run_id,
                "detections",
                SCHEMA_VERSION,
            )?,
            poses: RowTable::create(
                &dir.join("poses.parquet"),
                pose_table_fields(),
                run_id,
                "poses",
                SCHEMA_VERSION,
            )?,
            tracks: RowTable::create(
                &dir.join("tracks.parquet"),
                track_fields(),
                run_id,
                "tracks",
                SCHEMA_VERSION,
            )?,
        })
    }

    /// One frame's accepted detections (with their track ids) and rejected regions.
    pub fn frame(
        &mut self,
        stamp_ns: i64,
        frame_index: u64,
        detections: &[(Detection, Option<u64>)],
        rejected: &[Rejected],
    ) -> Result<(), OutputError> {
        let run = self.run_id.clone();
        for (k, (d, track)) in detections.iter().enumerate() {
            let row = [
                Cell::Str(&run),
                Cell::Time(stamp_ns),
                Cell::U64(Some(frame_index)),
                Cell::U32(k as u32),
                Cell::Str("accepted"),
                Cell::Bool(true),
                Cell::U64(*track),
                Cell::Str(&d.color),
                Cell::Str(&d.brick_type),
                Cell::Str(&d.region),
                Cell::Str(d.gripper.as_str()),
                Cell::F64(Some(d.score)),
                Cell::F64(Some(d.color_delta_e)),
                Cell::F64(Some(d.box_size_m[0])),
                Cell::F64(Some(d.box_size_m[1])),
                Cell::U32(d.pixels),
                Cell::U32(d.bbox[0]),
                Cell::U32(d.bbox[1]),
                Cell::U32(d.bbox[2]),
                Cell::U32(d.bbox[3]),
            ];
            self.detections.push(&row)?;
            let mut row = vec![
                Cell::Str(&run),
                Cell::Time(stamp_ns),
                Cell::U64(Some(frame_index)),
                Cell::U64(*track),
                Cell::Str(&d.color),
                Cell::Str(&d.brick_type),
                Cell::Str(&d.region),
                Cell::Str(d.gripper.as_str()),
            ];
            row.extend(pose_cells(d.base_pose.as_ref()));
            row.extend(pose_cells(Some(&d.camera_pose)));
            row.extend([
                Cell::F64(Some(d.tilt_deg)),
                Cell::F64(Some(d.bottom_height_m)),
                Cell::F64(Some(d.fit.inlier_fraction)),
                Cell::F64(Some(d.fit.rmse_m)),
                Cell::U32(d.fit.iterations),
                Cell::F64(Some(d.visible_fraction)),
                Cell::F64(Some(d.score)),
            ]);
            self.poses.push(&row)?;
        }
        for (k, r) in rejected.iter().enumerate() {
            let row = [
                Cell::Str(&run),
                Cell::Time(stamp_ns),
                Cell::U64(Some(frame_index)),
                Cell::U32((detections.len() + k) as u32),
                Cell::Str(verdict_name(r.why)),
                Cell::Bool(false),
                Cell::U64(None),
                Cell::Str(&r.color),
                Cell::Str(""),
                Cell::Str(""),
                Cell::Str(""),
                Cell::F64(None),
                Cell::F64(None),
                Cell::F64(None),
                Cell::F64(None),
                Cell::U32(r.pixels),
                Cell::U32(r.bbox[0]),
                Cell::U32(r.bbox[1]),
                Cell::U32(r.bbox[2]),
                Cell::U32(r.bbox[3]),
            ];
            self.detections.push(&row)?;
        }
        Ok(())
    }

    /// Fused track windows.
    pub fn tracks(&mut self, fused: &[FusedPose]) -> Result<(), OutputError> {
        let run = self.run_id.clone();
        for t in fused {
            let mut row = vec![
                Cell::Str(&run),
                Cell::U64(Some(t.track_id)),
                Cell::Str(&t.color),
                Cell::Str(&t.brick_type),
                Cell::Str(&t.region),
                Cell::Str(t.state.as_str()),
                Cell::Time(t.window_start_ns),
                Cell::Time(t.window_end_ns),
                Cell::U32(t.observations),
            ];
            row.extend(pose_cells(Some(&t.base_pose)));
            row.extend(pose_cells(Some(&t.camera_pose)));
            row.extend(pose_cells(t.brick_in_tcp.as_ref()));
            row.extend([
                Cell::F64(Some(t.translation_spread_m)),
                Cell::F64(Some(t.rotation_spread_deg)),
                Cell::F64(Some(t.mean_inlier_fraction)),
                Cell::F64(Some(t.mean_visible_fraction)),
            ]);
            self.tracks.push(&row)?;
        }
        Ok(())
    }

    /// Writes what is buffered and renames the three files to their final names.
    pub fn finish(self) -> Result<TableRows, OutputError> {
        Ok(TableRows {
            detections: self.detections.finish()?,
            poses: self.poses.finish()?,
            tracks: self.tracks.finish()?,
        })
    }
}
