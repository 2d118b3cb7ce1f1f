//! The batch manifest: one Parquet part per input, `OUT/manifest/<name>.parquet`, saying what
//! happened to it (`ok`, `error` with the one-line message, `skipped` for an input of the same
//! content as an earlier one), how long it took, and with which tool version and pipeline.
//! A run's part is named by its run id; an input that could not be read (no run id) or that
//! was skipped is named `input-<BLAKE3 of its path>`, so every input has a part of its own and
//! shards never write the same file. A run is done (resume skips it) when its part says `ok`
//! with the same pipeline hash and tool version.

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::{Array, StringArray};
use arrow::datatypes::{DataType, Field};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::output::OutputError;
use crate::output::rows::{Cell, RowTable, time_field};

/// The manifest's folder under a batch's output.
pub const FOLDER: &str = "manifest";

/// Layout version of the manifest.
pub const SCHEMA_VERSION: &str = "1";

/// What the tool calls itself in the manifest (a rerun with another version replays again).
pub const TOOL_VERSION: &str = concat!("duplo-batch ", env!("CARGO_PKG_VERSION"));

/// What happened to an input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Error,
    Skipped,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Error => "error",
            Status::Skipped => "skipped",
        }
    }
}

/// One manifest row.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub input: String,
    pub run_id: Option<String>,
    pub status: Status,
    pub error: Option<String>,
    pub seconds: f64,
    pub pipeline: String,
    pub pipeline_hash: String,
    pub robot: Option<String>,
    pub tier: Option<String>,
    pub finished_at_ns: i64,
}

fn fields() -> Vec<Field> {
    let text = |name: &str, nullable| Field::new(name, DataType::Utf8, nullable);
    vec![
        text("input", false),
        text("run_id", true),
        text("status", false),
        text("error", true),
        Field::new("seconds", DataType::Float64, false),
        text("tool_version", false),
        text("pipeline", false),
        text("pipeline_hash", false),
        text("robot", true),
        text("tier", true),
        time_field("finished_at"),
    ]
}

/// The part of the input `input` with run id `run_id` (see the module doc).
pub fn part_path(out: &Path, input: &str, run_id: Option<&str>) -> PathBuf {
    let name = match run_id {
        Some(id) => id.to_string(),
        None => input_key(input),
    };
    out.join(FOLDER).join(format!("{name}.parquet"))
}

/// `input-<BLAKE3 of the path>`: the key of an input without a run id.
pub fn input_key(input: &str) -> String {
    format!("input-{}", blake3::hash(input.as_bytes()).to_hex())
}

/// Writes `entry` as its own part (atomically) at `path`.
pub fn write(path: &Path, entry: &Entry) -> Result<(), OutputError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| OutputError::io(parent, "cannot create the output folder", e))?;
    }
    let id = entry.run_id.as_deref().unwrap_or("");
    let mut table = RowTable::create(path, fields(), id, FOLDER, SCHEMA_VERSION)?;
    table.push(&[
        Cell::Str(&entry.input),
        nullable(entry.run_id.as_deref()),
        Cell::Str(entry.status.name()),
        nullable(entry.error.as_deref()),
        Cell::F64(Some(entry.seconds)),
        Cell::Str(TOOL_VERSION),
        Cell::Str(&entry.pipeline),
        Cell::Str(&entry.pipeline_hash),
        nullable(entry.robot.as_deref()),
        nullable(entry.tier.as_deref()),
        Cell::Time(entry.finished_at_ns),
    ])?;
    table.finish()?;
    Ok(())
}

fn nullable(v: Option<&str>) -> Cell<'_> {
    Cell::StrOpt(v)
}

/// Whether the part at `path` records a finished run made with `pipeline_hash` by this tool
/// version. An unreadable part is not done (the run is replayed and the part rewritten).
pub fn is_done(path: &Path, pipeline_hash: &str) -> bool {
    let Ok(values) = read_first_row(path, &["status", "pipeline_hash", "tool_version"]) else {
        return false;
    };
    values
        == [
            Some("ok".to_string()),
            Some(pipeline_hash.to_string()),
            Some(TOOL_VERSION.to_string()),
        ]
}

/// The first row's values of the text columns `columns` of the Parquet file at `path`.
fn read_first_row(path: &Path, columns: &[&str]) -> Result<Vec<Option<String>>, String> {
    let file = File::open(path).map_err(|e| e.to_string())?;
    let mut reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.with_batch_size(1).build())
        .map_err(|e| e.to_string())?;
    let batch = reader.next().ok_or("no rows")?.map_err(|e| e.to_string())?;
    columns
        .iter()
        .map(|name| {
            let col = batch.column_by_name(name).ok_or("no such column")?;
            let text = col
                .as_any()
                .downcast_ref::<StringArray>()
                .ok_or("not text")?;
            Ok((!text.is_empty() && text.is_valid(0)).then(|| text.value(0).to_string()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(status: Status, hash: &str) -> Entry {
        Entry {
            input: "logs/a.mcap".into(),
            run_id: Some("ab".repeat(32)),
            status,
            error: None,
            seconds: 1.5,
            pipeline: "p".into(),
            pipeline_hash: hash.into(),
            robot: Some("ur5".into()),
            tier: None,
            finished_at_ns: 1,
        }
    }

    #[test]
    fn a_part_is_done_only_when_ok_with_the_same_pipeline_and_version() {
        let dir = tempfile::tempdir().unwrap();
        let path = part_path(dir.path(), "logs/a.mcap", Some(&"ab".repeat(32)));
        assert!(!is_done(&path, "h1"), "no part yet");
        write(&path, &entry(Status::Ok, "h1")).unwrap();
        assert!(is_done(&path, "h1"));
        assert!(!is_done(&path, "h2"), "another pipeline");
        write(&path, &entry(Status::Error, "h1")).unwrap();
        assert!(!is_done(&path, "h1"), "an error is retried");
        std::fs::write(&path, b"not parquet").unwrap();
        assert!(!is_done(&path, "h1"), "a damaged part is redone");
    }

    #[test]
    fn inputs_without_a_run_id_get_a_part_of_their_own() {
        let out = Path::new("OUT");
        let a = part_path(out, "x/a.mcap", None);
        let b = part_path(out, "x/b.mcap", None);
        assert_ne!(a, b);
        assert!(a.starts_with("OUT/manifest"));
        assert!(
            a.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("input-")
        );
    }
}
