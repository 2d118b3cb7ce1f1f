//! One topic table written to one Parquet file, in batches of bounded size.
//!
//! Rows gather in [`MessageColumns`] until the batch holds [`BatchLimits::max_rows`] rows or
//! [`BatchLimits::max_bytes`] message bytes, then go to the Parquet writer as one record
//! batch; the writer closes a row group at [`BatchLimits::row_group_rows`] rows or
//! [`BatchLimits::row_group_bytes`] encoded bytes. So memory follows those limits, not the
//! recording's length. Compression is zstd (parquet's default level). The file is written as
//! `NAME.parquet.tmp` and renamed to `NAME.parquet` by [`TopicWriter::finish`]; a writer dropped
//! before that (an error, a skipped topic) removes its temporary file.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, StringArray, TimestampNanosecondArray};
use arrow::datatypes::{Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use super::builder::MessageColumns;
use super::error::OutputError;
use super::schema::TableMeta;
use crate::msg::{StructLayout, Value};

/// The largest message a table takes (its bytes must fit Arrow's 32-bit offsets in one batch).
pub const MAX_MESSAGE_BYTES: usize = 1 << 30;

/// How much a writer holds before it writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BatchLimits {
    /// Rows in one record batch.
    pub max_rows: usize,
    /// Serialized message bytes in one record batch (a message larger than this is a batch
    /// of its own).
    pub max_bytes: usize,
    /// Rows in one Parquet row group.
    pub row_group_rows: usize,
    /// Estimated encoded bytes in one Parquet row group.
    pub row_group_bytes: usize,
}

impl Default for BatchLimits {
    /// 4096 rows or 16 MiB a batch, 65536 rows or 64 MiB a row group: an image topic holds
    /// at most about 16 MiB of messages and one row group of encoded pages at a time.
    fn default() -> Self {
        BatchLimits {
            max_rows: 4096,
            max_bytes: 16 << 20,
            row_group_rows: 65536,
            row_group_bytes: 64 << 20,
        }
    }
}

impl BatchLimits {
    /// The same limits with every zero raised to one.
    fn sane(self) -> Self {
        BatchLimits {
            max_rows: self.max_rows.max(1),
            max_bytes: self.max_bytes.max(1),
            row_group_rows: self.row_group_rows.max(1),
            row_group_bytes: self.row_group_bytes.max(1),
        }
    }
}

/// What a writer wrote.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriterStats {
    pub rows: u64,
    /// Record batches handed to the Parquet writer.
    pub batches: u64,
    /// Most rows in one record batch.
    pub max_batch_rows: usize,
    /// Most serialized message bytes in one record batch.
    pub max_batch_bytes: usize,
    /// Most bytes the Parquet writer held for an unfinished row group after a batch.
    pub max_buffered_bytes: usize,
    /// Row groups in the file.
    pub row_groups: usize,
}

/// Writes one topic table.
pub struct TopicWriter {
    pending: super::atomic::Pending,
    topic: String,
    schema: SchemaRef,
    writer: Option<ArrowWriter<File>>,
    columns: MessageColumns,
    log_time: Vec<i64>,
    publish_time: Vec<i64>,
    batch_bytes: usize,
    run_id: Arc<str>,
    limits: BatchLimits,
    stats: WriterStats,
}

pub use super::atomic::tmp_path;

fn properties(meta: &TableMeta, limits: &BatchLimits) -> WriterProperties {
    let kv = meta
        .pairs()
        .into_iter()
        .map(|(k, v)| KeyValue::new(k, v))
        .collect();
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_max_row_group_row_count(Some(limits.row_group_rows))
        .set_max_row_group_bytes(Some(limits.row_group_bytes))
        .set_key_value_metadata(Some(kv))
        .build()
}

impl TopicWriter {
    /// Starts `path` (written as `path.tmp` until [`finish`](Self::finish)) for messages of
    /// `layout` with the table schema `schema`.
    pub fn create(
        path: &Path,
        schema: Schema,
        layout: &StructLayout,
        meta: &TableMeta,
        limits: BatchLimits,
    ) -> Result<Self, OutputError> {
        let limits = limits.sane();
        let (pending, file) = super::atomic::Pending::create(path)
            .map_err(|e| OutputError::io(tmp_path(path), "cannot create", e))?;
        let schema = Arc::new(schema);
        let writer =
            ArrowWriter::try_new(file, Arc::clone(&schema), Some(properties(meta, &limits)))
                .map_err(|e| OutputError::parquet(pending.tmp(), e))?;
        Ok(TopicWriter {
            pending,
            topic: meta.topic.clone(),
            schema,
            writer: Some(writer),
            columns: MessageColumns::new(layout, limits.max_rows),
            log_time: Vec::with_capacity(limits.max_rows),
            publish_time: Vec::with_capacity(limits.max_rows),
            batch_bytes: 0,
            run_id: meta.run_id.as_str().into(),
            limits,
            stats: WriterStats::default(),
        })
    }

    /// The file it writes (once finished).
    pub fn path(&self) -> &Path {
        self.pending.path()
    }

    /// Appends one decoded message; `size` is its serialized length (which bounds the bytes
    /// its strings and byte arrays take).
    pub fn append(
        &mut self,
        log_time_ns: i64,
        publish_time_ns: i64,
        message: &Value,
        size: usize,
    ) -> Result<(), OutputError> {
        if self.columns.rows() > 0 && self.batch_bytes.saturating_add(size) > self.limits.max_bytes
        {
            self.write_batch()?;
        }
        self.columns
            .append(message)
            .map_err(|m| self.arrow_error(m.0))?;
        self.log_time.push(log_time_ns);
        self.publish_time.push(publish_time_ns);
        self.batch_bytes = self.batch_bytes.saturating_add(size);
        if self.columns.rows() >= self.limits.max_rows {
            self.write_batch()?;
        }
        Ok(())
    }

    fn arrow_error(&self, reason: String) -> OutputError {
        OutputError::Arrow {
            path: self.pending.path().to_path_buf(),
            topic: self.topic.clone(),
            reason,
        }
    }

    fn time_array(&self, values: Vec<i64>) -> ArrayRef {
        Arc::new(TimestampNanosecondArray::from(values).with_timezone("UTC"))
    }

    /// Hands the rows gathered so far to the Parquet writer as one record batch.
    fn write_batch(&mut self) -> Result<(), OutputError> {
        let rows = self.columns.rows();
        if rows == 0 {
            return Ok(());
        }
        let cap = self.limits.max_rows;
        let log = std::mem::replace(&mut self.log_time, Vec::with_capacity(cap));
        let publish = std::mem::replace(&mut self.publish_time, Vec::with_capacity(cap));
        let mut arrays = vec![
            self.time_array(log),
            self.time_array(publish),
            Arc::new(StringArray::from_iter_values(std::iter::repeat_n(
                &*self.run_id,
                rows,
            ))) as ArrayRef,
        ];
        arrays.extend(self.columns.finish().map_err(|m| self.arrow_error(m.0))?);
        let batch = RecordBatch::try_new(Arc::clone(&self.schema), arrays)
            .map_err(|e| self.arrow_error(e.to_string()))?;
        let writer = self.writer.as_mut().ok_or_else(|| OutputError::Arrow {
            path: self.pending.path().to_path_buf(),
            topic: self.topic.clone(),
            reason: "writer already closed".into(),
        })?;
        writer
            .write(&batch)
            .map_err(|e| OutputError::parquet(self.pending.tmp(), e))?;
        let stats = &mut self.stats;
        stats.rows += rows as u64;
        stats.batches += 1;
        stats.max_batch_rows = stats.max_batch_rows.max(rows);
        stats.max_batch_bytes = stats.max_batch_bytes.max(self.batch_bytes);
        stats.max_buffered_bytes = stats.max_buffered_bytes.max(writer.in_progress_size());
        self.batch_bytes = 0;
        Ok(())
    }

    /// Writes what is left, closes the file and renames it to its final name.
    pub fn finish(mut self) -> Result<WriterStats, OutputError> {
        self.write_batch()?;
        let Some(mut writer) = self.writer.take() else {
            return Err(self.arrow_error("writer already closed".into()));
        };
        let metadata = writer
            .finish()
            .map_err(|e| OutputError::parquet(self.pending.tmp(), e))?;
        writer
            .inner()
            .sync_all()
            .map_err(|e| OutputError::io(self.pending.tmp(), "cannot sync", e))?;
        drop(writer);
        let path = self.pending.path().to_path_buf();
        self.pending
            .commit()
            .map_err(|e| OutputError::io(&path, "cannot rename the finished file to", e))?;
        self.stats.row_groups = metadata.num_row_groups();
        Ok(self.stats)
    }
}
