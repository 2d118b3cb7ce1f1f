//! Small Parquet tables written row by row: the stage tables (perception's, replay's) whose
//! columns a stage lists as Arrow [`Field`]s and whose rows it pushes as [`Cell`]s. Each table is
//! written to a temporary name and renamed when complete ([`crate::output::atomic::Pending`]),
//! in batches of at most [`BATCH_ROWS`] rows, so memory holds one batch per table whatever the
//! run's length. Every file carries `duplo.schema_version`, `duplo.table` and `duplo.run_id` in
//! its key-value metadata.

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

use crate::model::pose::to_position_xyzw;
use crate::output::OutputError;
use crate::output::atomic::Pending;

/// Rows buffered per table before a batch is written.
pub const BATCH_ROWS: usize = 4096;

/// One column's values while a batch fills.
enum Col {
    Time(Vec<i64>),
    U64(Vec<Option<u64>>),
    U32(Vec<Option<u32>>),
    F64(Vec<Option<f64>>),
    Str(Vec<Option<String>>),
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
    /// A nullable `u32`.
    U32Opt(Option<u32>),
    F64(Option<f64>),
    Str(&'a str),
    /// A nullable string.
    StrOpt(Option<&'a str>),
    /// An owned string (a value made for the row).
    Text(String),
    Bool(bool),
}

/// One Parquet table written in batches to a temporary name.
pub struct RowTable {
    name: String,
    pending: Pending,
    schema: Arc<Schema>,
    writer: Option<ArrowWriter<File>>,
    cols: Vec<Col>,
    /// Per pushed cell: whether its column is written (see [`RowTable::create_omitting`]).
    keep: Vec<bool>,
    rows: usize,
    written: u64,
}

impl RowTable {
    /// Starts the table `name` at `path` with `fields`, tagged with `run_id` and the layout's
    /// `schema_version`.
    pub fn create(
        path: &Path,
        fields: Vec<Field>,
        run_id: &str,
        name: &str,
        schema_version: &str,
    ) -> Result<RowTable, OutputError> {
        RowTable::create_omitting(path, fields, &[], run_id, name, schema_version)
    }

    /// As [`RowTable::create`], without the columns named in `omit`: rows are still pushed
    /// with every field's cell, and those cells are dropped (a batch's partition columns, which
    /// its path holds).
    pub fn create_omitting(
        path: &Path,
        fields: Vec<Field>,
        omit: &[&str],
        run_id: &str,
        name: &str,
        schema_version: &str,
    ) -> Result<RowTable, OutputError> {
        let keep: Vec<bool> = fields
            .iter()
            .map(|f| !omit.contains(&f.name().as_str()))
            .collect();
        let fields: Vec<Field> = fields
            .into_iter()
            .zip(&keep)
            .filter_map(|(f, k)| k.then_some(f))
            .collect();
        let schema = Arc::new(Schema::new(fields));
        let (pending, file) = Pending::create(path).map_err(|e| {
            OutputError::io(crate::output::atomic::tmp_path(path), "cannot create", e)
        })?;
        let kv = vec![
            KeyValue::new("duplo.schema_version".into(), schema_version.to_string()),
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
        Ok(RowTable {
            name: name.to_string(),
            pending,
            schema,
            writer: Some(writer),
            cols,
            keep,
            rows: 0,
            written: 0,
        })
    }

    /// Appends one row (cells in the order of the fields).
    pub fn push(&mut self, row: &[Cell<'_>]) -> Result<(), OutputError> {
        let kept = row
            .iter()
            .zip(&self.keep)
            .filter_map(|(c, k)| k.then_some(c));
        for (col, cell) in self.cols.iter_mut().zip(kept) {
            match (col, cell) {
                (Col::Time(v), Cell::Time(x)) => v.push(*x),
                (Col::U64(v), Cell::U64(x)) => v.push(*x),
                (Col::U32(v), Cell::U32(x)) => v.push(Some(*x)),
                (Col::U32(v), Cell::U32Opt(x)) => v.push(*x),
                (Col::F64(v), Cell::F64(x)) => v.push(*x),
                (Col::Str(v), Cell::Str(x)) => v.push(Some((*x).to_string())),
                (Col::Str(v), Cell::StrOpt(x)) => v.push(x.map(str::to_string)),
                (Col::Str(v), Cell::Text(x)) => v.push(Some(x.clone())),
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

    /// Writes what is buffered, closes the file and renames it into place: the rows written.
    pub fn finish(mut self) -> Result<u64, OutputError> {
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

/// A non-null `Timestamp(ns, "UTC")` column.
pub fn time_field(name: &str) -> Field {
    Field::new(
        name,
        DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())),
        false,
    )
}

/// The seven columns `PREFIX_x … PREFIX_qw` of a pose (metres, unit quaternion).
pub fn pose_fields(prefix: &str, nullable: bool) -> Vec<Field> {
    ["x", "y", "z", "qx", "qy", "qz", "qw"]
        .iter()
        .map(|c| Field::new(format!("{prefix}_{c}"), DataType::Float64, nullable))
        .collect()
}

/// The cells of [`pose_fields`]; all null for `None`.
pub fn pose_cells(pose: Option<&Isometry3<f64>>) -> Vec<Cell<'static>> {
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
