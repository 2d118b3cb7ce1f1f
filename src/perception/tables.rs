//! Perception's Parquet tables: `detections.parquet` (every region a frame's detector looked
//! at, with its verdict), `poses.parquet` (one row per accepted detection, its pose in the base
//! and camera frames, fit quality and track) and `tracks.parquet` (one row per track and fusion
//! window). Column names, types and units are in `schemas/perception/*.json`, whose version
//! ([`SCHEMA_VERSION`]) every file also carries as `duplo.schema_version`; every row carries the
//! run id.
//!
//! Errors are the output stage's ([`OutputError`]: the file and what failed). Each table is
//! written to a temporary name and renamed when complete
//! ([`crate::output::atomic::Pending`]), in row groups of at most [`BATCH_ROWS`] rows, so memory
//! holds one batch per table whatever the recording's length.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, TimestampNanosecondArray,
    UInt32Array, UInt64Array,
};
use arrow::datatypes::{DataType, Field, Schema, TimeUnit};
use nalgebra::Isometry3;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use super::detection::Detection;
use super::frame::Rejection;
use super::track::FusedPose;
use crate::model::pose::to_position_xyzw;
use crate::output::OutputError;
use crate::output::atomic::Pending;

/// Version of the three tables' layout; bumped whenever a column changes.
pub const SCHEMA_VERSION: &str = "1";
/// Rows buffered per table before a batch is written.
pub const BATCH_ROWS: usize = 4096;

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

/// One column's values while a batch fills.
enum Col {
    Time(Vec<i64>),
    U64(Vec<Option<u64>>),
    U32(Vec<u32>),
    F64(Vec<Option<f64>>),
    Str(Vec<String>),
    Bool(Vec<bool>),
}

impl Col {
    fn of(dt: &DataType) -> Col {
        match dt {
            DataType::Timestamp(_, _) => Col::Time(Vec::new()),
            DataType::UInt64 => Col::U64(Vec::new()),
            DataType::UInt32 => Col::U32(Vec::new()),
            DataType::Float64 => Col::F64(Vec::new()),
            DataType::Boolean => Col::Bool(Vec::new()),
            _ => Col::Str(Vec::new()),
        }
    }

    fn take(&mut self) -> ArrayRef {
        match self {
            Col::Time(v) => {
                Arc::new(TimestampNanosecondArray::from(std::mem::take(v)).with_timezone("UTC"))
            }
            Col::U64(v) => Arc::new(UInt64Array::from(std::mem::take(v))),
            Col::U32(v) => Arc::new(UInt32Array::from(std::mem::take(v))),
            Col::F64(v) => Arc::new(Float64Array::from(std::mem::take(v))),
            Col::Str(v) => Arc::new(StringArray::from(std::mem::take(v))),
            Col::Bool(v) => Arc::new(BooleanArray::from(std::mem::take(v))),
        }
    }
}

/// A value of one cell.
pub enum Cell<'a> {
    Time(i64),
    U64(Option<u64>),
    U32(u32),
    F64(Option<f64>),
    Str(&'a str),
    Bool(bool),
}

/// One Parquet table written in batches to a temporary name.
struct Table {
    name: String,
    pending: Pending,
    schema: Arc<Schema>,
    writer: Option<ArrowWriter<File>>,
    cols: Vec<Col>,
    rows: usize,
    written: u64,
}

impl Table {
    fn create(
        path: &Path,
        fields: Vec<Field>,
        run_id: &str,
        name: &str,
    ) -> Result<Table, OutputError> {
        let schema = Arc::new(Schema::new(fields));
        let (pending, file) = Pending::create(path).map_err(|e| {
            OutputError::io(crate::output::atomic::tmp_path(path), "cannot create", e)
        })?;
        let kv = vec![
            KeyValue::new("duplo.schema_version".into(), SCHEMA_VERSION.to_string()),
            KeyValue::new("duplo.table".into(), name.to_string()),
            KeyValue::new("duplo.run_id".into(), run_id.to_string()),
        ];
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .set_key_value_metadata(Some(kv))
            .build();
        let writer = ArrowWriter::try_new(file, Arc::clone(&schema), Some(props))
            .map_err(|e| OutputError::parquet(pending.tmp(), e))?;
        let cols = schema
            .fields()
            .iter()
            .map(|f| Col::of(f.data_type()))
            .collect();
        Ok(Table {
            name: name.to_string(),
            pending,
            schema,
            writer: Some(writer),
            cols,
            rows: 0,
            written: 0,
        })
    }

    fn push(&mut self, row: &[Cell<'_>]) -> Result<(), OutputError> {
        for (col, cell) in self.cols.iter_mut().zip(row) {
            match (col, cell) {
                (Col::Time(v), Cell::Time(x)) => v.push(*x),
                (Col::U64(v), Cell::U64(x)) => v.push(*x),
                (Col::U32(v), Cell::U32(x)) => v.push(*x),
                (Col::F64(v), Cell::F64(x)) => v.push(*x),
                (Col::Str(v), Cell::Str(x)) => v.push((*x).to_string()),
                (Col::Bool(v), Cell::Bool(x)) => v.push(*x),
                _ => unreachable!("rows are built in schema order (checked by the tests)"),
            }
        }
        self.rows += 1;
        if self.rows >= BATCH_ROWS {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        if self.rows == 0 {
            return Ok(());
        }
        let arrays: Vec<ArrayRef> = self.cols.iter_mut().map(Col::take).collect();
        let batch = RecordBatch::try_new(Arc::clone(&self.schema), arrays).map_err(|e| {
            OutputError::Arrow {
                path: self.pending.tmp().to_path_buf(),
                topic: self.name.clone(),
                reason: e.to_string(),
            }
        })?;
        if let Some(w) = self.writer.as_mut() {
            w.write(&batch)
                .map_err(|e| OutputError::parquet(self.pending.tmp(), e))?;
        }
        self.written += self.rows as u64;
        self.rows = 0;
        Ok(())
    }

    fn finish(mut self) -> Result<u64, OutputError> {
        self.flush()?;
        if let Some(w) = self.writer.take() {
            w.close()
                .map_err(|e| OutputError::parquet(self.pending.tmp(), e))?;
        }
        let path = self.pending.path().to_path_buf();
        self.pending
            .commit()
            .map_err(|e| OutputError::io(path, "cannot rename the finished file to", e))?;
        Ok(self.written)
    }
}

fn time_field(name: &str) -> Field {
    Field::new(
        name,
        DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())),
        false,
    )
}

fn pose_fields(prefix: &str, nullable: bool) -> Vec<Field> {
    ["x", "y", "z", "qx", "qy", "qz", "qw"]
        .iter()
        .map(|c| Field::new(format!("{prefix}_{c}"), DataType::Float64, nullable))
        .collect()
}

fn pose_cells(pose: Option<&Isometry3<f64>>) -> Vec<Cell<'static>> {
    match pose {
        Some(p) => {
            let (t, q) = to_position_xyzw(p);
            t.iter()
                .chain(q.iter())
                .map(|v| Cell::F64(Some(*v)))
                .collect()
        }
        None => (0..7).map(|_| Cell::F64(None)).collect(),
    }
}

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
        Rejection::ColorNotInType => "color_not_in_type",
        Rejection::PoorFit => "poor_fit",
        Rejection::Truncated => "truncated",
        Rejection::TooLow => "too_low",
        Rejection::Implausible => "implausible",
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
    detections: Table,
    poses: Table,
    tracks: Table,
}

impl PerceptionTables {
    /// Starts `detections.parquet`, `poses.parquet` and `tracks.parquet` in `dir` (created).
    pub fn create(dir: &Path, run_id: &str) -> Result<PerceptionTables, OutputError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| OutputError::io(dir, "cannot create the output folder", e))?;
        Ok(PerceptionTables {
            run_id: run_id.to_string(),
            detections: Table::create(
                &dir.join("detections.parquet"),
                detection_fields(),
                run_id,
                "detections",
            )?,
            poses: Table::create(
                &dir.join("poses.parquet"),
                pose_table_fields(),
                run_id,
                "poses",
            )?,
            tracks: Table::create(
                &dir.join("tracks.parquet"),
                track_fields(),
                run_id,
                "tracks",
            )?,
        })
    }

    /// One frame's accepted detections (with their track ids) and rejected regions.
    pub fn frame(
        &mut self,
        stamp_ns: i64,
        frame_index: u64,
        detections: &[(Detection, Option<u64>)],
        rejected: &[(Rejection, u32)],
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
        for (k, (why, pixels)) in rejected.iter().enumerate() {
            let row = [
                Cell::Str(&run),
                Cell::Time(stamp_ns),
                Cell::U64(Some(frame_index)),
                Cell::U32((detections.len() + k) as u32),
                Cell::Str(verdict_name(*why)),
                Cell::Bool(false),
                Cell::U64(None),
                Cell::Str(""),
                Cell::Str(""),
                Cell::Str(""),
                Cell::Str(""),
                Cell::F64(None),
                Cell::F64(None),
                Cell::F64(None),
                Cell::F64(None),
                Cell::U32(*pixels),
                Cell::U32(0),
                Cell::U32(0),
                Cell::U32(0),
                Cell::U32(0),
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
