//! `duplo-batch batch`: many recordings replayed into one output folder, as a campaign, a week
//! of robot logs or CI's fixtures need.
//!
//! - [`inputs`]: what the command line names (recordings, ROS 2 bag folders, folders searched
//!   recursively, globs) expanded into recordings;
//! - [`shard`]: `--shard I/N`, a deterministic share of the inputs by run id;
//! - [`manifest`]: one manifest row per input (what happened to it), and whether a run is
//!   already done (resume);
//! - [`run`]: the batch itself: each input identified (run id, pipeline), the done ones skipped,
//!   the rest replayed `--jobs` at a time, each run's tables staged under `OUT/.staging/` and
//!   moved into their hive partitions (`OUT/<table>/robot=R/tier=T/<run_id>.parquet`, see
//!   [`crate::replay::tables::Layout`]) before its manifest row is written.
//!
//! The layout lets pyarrow, polars and DuckDB read `OUT/<table>` as one table with `robot` and
//! `tier` columns; `report` and `check` read it back.

pub mod error;
pub mod inputs;
pub mod manifest;
pub mod run;
pub mod shard;

pub use error::BatchError;
pub use run::{BatchOptions, BatchSummary, run_batch};
pub use shard::Shard;
