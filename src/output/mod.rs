//! Output: Arrow schemas and Parquet writers.
//!
//! This module owns turning decoded data into files: the Arrow schema of a table, the builders
//! that fill its columns, the Parquet writer (zstd, bounded batches and row groups, a temporary
//! name renamed when complete), the run id every row carries, and `export` (one table per
//! topic of a recording). It reads recordings only through [`crate::ingest`].
//!
//! | module | owns |
//! |---|---|
//! | [`schema`] | ROS message layout → Arrow schema, the leading columns, the key-value metadata |
//! | [`builder`] | [`MessageColumns`]: one decoded [`Value`](crate::msg::Value) per row |
//! | [`writer`] | [`TopicWriter`]: batches → `NAME.parquet.tmp` → `NAME.parquet` |
//! | [`atomic`] | [`atomic::Pending`]: the one write-then-rename every written file goes through |
//! | [`rows`] | [`rows::RowTable`]: a stage's small table, pushed row by row, same write-then-rename |
//! | [`run_id`] | the run id: hex BLAKE3 of the log's bytes |
//! | [`export`] | [`export()`](export::export): every selected topic to its table |
//! | [`error`] | [`OutputError`] |
//!
//! The column contract of a topic table (README.md, `duplo-batch export`): `log_time` and
//! `publish_time` (Timestamp(ns, "UTC")), `run_id` (Utf8), then the message's fields as
//! [`schema`] maps them. The Parquet key-value metadata holds `duplo.schema_version`
//! ([`schema::SCHEMA_VERSION`]), `duplo.topic`, `duplo.ros_type`, `duplo.message_encoding`,
//! `duplo.ros_definition`, `duplo.ros_definition_encoding` and `duplo.run_id`.
//!
//! ```no_run
//! use duplo_batch::ingest::{self, OpenOptions};
//! use duplo_batch::output::{ExportOptions, export};
//! let rec = ingest::open("run.mcap", &OpenOptions::default())?;
//! let report = export(&rec, "out".as_ref(), &ExportOptions::default())?;
//! for w in &report.warnings {
//!     eprintln!("warning: {w}");
//! }
//! for t in &report.topics {
//!     println!("{}: {} rows", t.topic, t.rows);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod atomic;
pub mod builder;
pub mod error;
pub mod export;
pub mod rows;
pub mod run_id;
pub mod schema;
pub mod writer;

pub use builder::MessageColumns;
pub use error::OutputError;
pub use export::{
    ExportOptions, ExportReport, TopicExport, export, export_with_progress, file_name,
};
pub use run_id::run_id;
pub use writer::{BatchLimits, TopicWriter, WriterStats};
