//! Reading a batch OUT back: every table's Parquet parts (the layout of `batch`, hive
//! partitions `robot=<robot>/tier=<tier>`), with `robot` and `tier` taken from the part's path
//! (`__HIVE_DEFAULT_PARTITION__`: none), into plain rows of the columns the report uses.
//!
//! The manifest is the index: a run counts when its manifest row says `ok`, and each of its
//! tables must then hold its part `<table>/robot=…/tier=…/<run_id>.parquet` (a missing one is an
//! error naming the file). Parts of runs the manifest does not list as ok (an interrupted
//! batch's leftovers) are counted and ignored. Hidden entries (`.staging/`, `*.tmp`) are never
//! read. `evaluation/` is read only where the batch has one (`batch --evaluate`), and only for
//! the runs it holds (a recording without ground truth has none).

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray,
    TimestampNanosecondArray, UInt32Array,
};
use arrow::datatypes::{DataType, TimeUnit};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use super::error::ReportError;

/// The hive partition value of a missing robot or tier (the one `batch` writes).
pub use crate::replay::tables::NO_PARTITION as DEFAULT_PARTITION;

/// A part's hive partition, from its path.
#[derive(Debug, Clone, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Partition {
    pub robot: Option<String>,
    pub tier: Option<String>,
}

/// One row of `runs`: the run's metrics.
#[derive(Debug, Clone)]
pub struct Run {
    pub run_id: String,
    pub robot: Option<String>,
    pub tier: Option<String>,
    pub recording: String,
    pub pipeline: String,
    pub success: bool,
    pub execution_accuracy: f64,
    pub planning_time_s: f64,
    pub manipulation_time_s: f64,
    pub stability_violation_rate: f64,
    pub steps: u32,
    pub start_ns: i64,
    pub end_ns: i64,
}

impl Run {
    /// The full pipeline's runtime: the run's whole duration, first to last joint-state
    /// sample (`end - start`), which holds perception, planning and every motion.
    pub fn runtime_s(&self) -> f64 {
        self.end_ns.saturating_sub(self.start_ns) as f64 * 1e-9
    }
}

/// One row of `steps`.
#[derive(Debug, Clone)]
pub struct Step {
    pub run_id: String,
    pub tier: Option<String>,
    pub step: u32,
    pub outcome: String,
    pub attempts: u32,
    pub primary_label: String,
}

/// One row of `phases`.
#[derive(Debug, Clone)]
pub struct Phase {
    pub run_id: String,
    pub tier: Option<String>,
    pub step: u32,
    pub attempt: u32,
    pub phase: String,
    pub result: String,
    pub start_ns: i64,
    pub end_ns: i64,
    pub duration_s: f64,
}

/// One row of `failures`: a label with its evidence.
#[derive(Debug, Clone)]
pub struct Failure {
    pub run_id: String,
    pub tier: Option<String>,
    pub step: u32,
    pub brick: String,
    pub label: String,
    pub primary: bool,
    pub value: Option<f64>,
    pub threshold: Option<f64>,
    pub unit: String,
    pub evidence_time_ns: i64,
}

/// One row of the manifest: what happened to one input.
#[derive(Debug, Clone)]
pub struct ManifestEntry {
    pub input: String,
    pub run_id: Option<String>,
    pub status: String,
    pub error: Option<String>,
    /// The partition the batch wrote the run's parts into.
    pub partition: Partition,
}

/// One step row of `evaluation`: the truth's label beside replay's.
#[derive(Debug, Clone)]
pub struct EvaluationStep {
    pub run_id: String,
    pub tier: Option<String>,
    pub truth_label: String,
    pub predicted_label: String,
}

/// A batch OUT, read back.
#[derive(Debug, Clone)]
pub struct Batch {
    pub root: PathBuf,
    pub manifest: Vec<ManifestEntry>,
    /// Sorted by tier, then run id.
    pub runs: Vec<Run>,
    pub steps: Vec<Step>,
    pub phases: Vec<Phase>,
    pub failures: Vec<Failure>,
    /// `None` when the batch has no `evaluation/` folder.
    pub evaluation: Option<Vec<EvaluationStep>>,
    /// Parts of runs the manifest does not list as ok (left by an interrupted batch).
    pub ignored_parts: usize,
}

impl Batch {
    /// The manifest row of a run.
    pub fn input_of(&self, run_id: &str) -> Option<&ManifestEntry> {
        self.manifest
            .iter()
            .find(|m| m.status == "ok" && m.run_id.as_deref() == Some(run_id))
    }
}

/// Reads the batch at `out`.
pub fn read_batch(out: &Path) -> Result<Batch, ReportError> {
    let manifest = read_manifest(&out.join("manifest"))?;
    let done: BTreeMap<&str, &Partition> = manifest
        .iter()
        .filter(|m| m.status == "ok")
        .filter_map(|m| Some((m.run_id.as_deref()?, &m.partition)))
        .collect();
    if done.is_empty() {
        return Err(ReportError::NoRuns {
            path: out.join("manifest"),
        });
    }
    let mut ignored = 0;
    let mut table = |name: &str, required: bool| -> Result<Option<Vec<Part>>, ReportError> {
        let dir = out.join(name);
        if !required && !dir.exists() {
            return Ok(None);
        }
        let (parts, extra) = parts_of(&dir, &done, required)?;
        ignored += extra;
        Ok(Some(parts))
    };
    let run_parts = table("runs", true)?.unwrap_or_default();
    let step_parts = table("steps", true)?.unwrap_or_default();
    let phase_parts = table("phases", true)?.unwrap_or_default();
    let failure_parts = table("failures", true)?.unwrap_or_default();
    let evaluation_parts = table("evaluation", false)?;
    let mut runs = read_rows(&run_parts, run_row)?;
    runs.sort_by(|a, b| (&a.tier, &a.run_id).cmp(&(&b.tier, &b.run_id)));
    Ok(Batch {
        root: out.to_path_buf(),
        manifest,
        runs,
        steps: read_rows(&step_parts, step_row)?,
        phases: read_rows(&phase_parts, phase_row)?,
        failures: read_rows(&failure_parts, failure_row)?,
        evaluation: evaluation_parts
            .map(|p| read_rows(&p, evaluation_row))
            .transpose()?
            .map(|rows| rows.into_iter().flatten().collect()),
        ignored_parts: ignored,
    })
}

/// A part file of one run.
#[derive(Debug, Clone)]
struct Part {
    path: PathBuf,
    run_id: String,
    partition: Partition,
}

/// The parts of `dir` for the runs in `done`, one per run (with `every_run`, a missing one is an
/// error), and how many other parts it holds.
fn parts_of(
    dir: &Path,
    done: &BTreeMap<&str, &Partition>,
    every_run: bool,
) -> Result<(Vec<Part>, usize), ReportError> {
    if !dir.is_dir() {
        return Err(ReportError::NoTable {
            path: dir.to_path_buf(),
        });
    }
    let mut files = Vec::new();
    walk(dir, &mut files)?;
    let mut by_run: BTreeMap<String, Part> = BTreeMap::new();
    let mut extra = 0;
    for path in files {
        let Some(run_id) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        if !done.contains_key(run_id) {
            extra += 1;
            continue;
        }
        let part = Part {
            run_id: run_id.to_string(),
            partition: partition_of(dir, &path),
            path,
        };
        by_run.insert(part.run_id.clone(), part);
    }
    let missing = done
        .iter()
        .find(|(id, _)| every_run && !by_run.contains_key(**id));
    if let Some((id, partition)) = missing {
        return Err(ReportError::MissingPart {
            path: part_path(dir, partition, id),
            run_id: (*id).to_string(),
        });
    }
    Ok((by_run.into_values().collect(), extra))
}

/// Where `batch` writes a run's part of the table at `dir`.
fn part_path(dir: &Path, partition: &Partition, run_id: &str) -> PathBuf {
    let value = |v: &Option<String>| v.clone().unwrap_or_else(|| DEFAULT_PARTITION.to_string());
    dir.join(format!("robot={}", value(&partition.robot)))
        .join(format!("tier={}", value(&partition.tier)))
        .join(format!("{run_id}.parquet"))
}

/// Every `*.parquet` file under `dir`, sorted, skipping hidden entries.
fn walk(dir: &Path, files: &mut Vec<PathBuf>) -> Result<(), ReportError> {
    let read = |e| ReportError::Read {
        path: dir.to_path_buf(),
        error: e,
    };
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(read)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .map_err(read)?;
    entries.sort();
    for path in entries {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') {
            continue;
        }
        if path.is_dir() {
            walk(&path, files)?;
        } else if name.ends_with(".parquet") {
            files.push(path);
        }
    }
    Ok(())
}

/// The `robot=` and `tier=` folders between `table_dir` and the part.
fn partition_of(table_dir: &Path, part: &Path) -> Partition {
    let mut partition = Partition::default();
    let rel = part.strip_prefix(table_dir).unwrap_or(part);
    for component in rel.parent().into_iter().flat_map(Path::components) {
        let text = component.as_os_str().to_string_lossy();
        let Some((key, value)) = text.split_once('=') else {
            continue;
        };
        let value = (value != DEFAULT_PARTITION && !value.is_empty()).then(|| value.to_string());
        match key {
            "robot" => partition.robot = value,
            "tier" => partition.tier = value,
            _ => {}
        }
    }
    partition
}

/// The manifest's rows, sorted by input.
fn read_manifest(dir: &Path) -> Result<Vec<ManifestEntry>, ReportError> {
    if !dir.is_dir() {
        return Err(ReportError::NoTable {
            path: dir.to_path_buf(),
        });
    }
    let mut files = Vec::new();
    walk(dir, &mut files)?;
    let parts: Vec<Part> = files
        .into_iter()
        .map(|path| Part {
            run_id: String::new(),
            partition: Partition::default(),
            path,
        })
        .collect();
    let mut rows = read_rows(&parts, manifest_row)?;
    rows.sort_by(|a, b| a.input.cmp(&b.input));
    Ok(rows)
}

/// Reads every part and turns each row into a `T` with `row`.
fn read_rows<T>(
    parts: &[Part],
    row: impl Fn(&Columns, usize) -> Result<T, ReportError>,
) -> Result<Vec<T>, ReportError> {
    let mut rows = Vec::new();
    for part in parts {
        for batch in read_part(&part.path)? {
            let columns = Columns {
                part,
                batch: &batch,
            };
            for i in 0..batch.num_rows() {
                rows.push(row(&columns, i)?);
            }
        }
    }
    Ok(rows)
}

/// A part's record batches.
fn read_part(path: &Path) -> Result<Vec<RecordBatch>, ReportError> {
    let file = File::open(path).map_err(|error| ReportError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    let parquet = |error| ReportError::Parquet {
        path: path.to_path_buf(),
        error,
    };
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .map_err(parquet)?;
    reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(|error| ReportError::Arrow {
            path: path.to_path_buf(),
            error,
        })
}

/// Typed access to one record batch of a part, each problem named by file and column.
struct Columns<'a> {
    part: &'a Part,
    batch: &'a RecordBatch,
}

impl Columns<'_> {
    fn problem(&self, column: &'static str, problem: impl Into<String>) -> ReportError {
        ReportError::Column {
            path: self.part.path.clone(),
            column,
            problem: problem.into(),
        }
    }

    /// The column cast to `want` when its type is another encoding of the same values
    /// (large or view strings, another timestamp unit).
    fn column(&self, name: &'static str, want: &DataType) -> Result<ArrayRef, ReportError> {
        let col = self
            .batch
            .column_by_name(name)
            .ok_or_else(|| self.problem(name, "missing"))?;
        let same_family = match (col.data_type(), want) {
            (a, b) if a == b => return Ok(col.clone()),
            (DataType::LargeUtf8 | DataType::Utf8View, DataType::Utf8) => true,
            (DataType::Timestamp(..), DataType::Timestamp(..)) => true,
            _ => false,
        };
        if !same_family {
            return Err(self.problem(name, format!("is {}, not {want}", col.data_type())));
        }
        arrow::compute::cast(col, want).map_err(|e| self.problem(name, e.to_string()))
    }

    fn typed<T: Array + Clone + 'static>(
        &self,
        name: &'static str,
        want: &DataType,
    ) -> Result<T, ReportError> {
        let col = self.column(name, want)?;
        col.as_any()
            .downcast_ref::<T>()
            .cloned()
            .ok_or_else(|| self.problem(name, format!("is not {want}")))
    }

    fn not_null<A: Array>(&self, name: &'static str, a: &A, i: usize) -> Result<(), ReportError> {
        if a.is_null(i) {
            return Err(self.problem(name, format!("null in row {i}")));
        }
        Ok(())
    }

    fn opt_str(&self, name: &'static str, i: usize) -> Result<Option<String>, ReportError> {
        let a: StringArray = self.typed(name, &DataType::Utf8)?;
        Ok((!a.is_null(i)).then(|| a.value(i).to_string()))
    }

    fn str(&self, name: &'static str, i: usize) -> Result<String, ReportError> {
        self.opt_str(name, i)
            .and_then(|v| v.ok_or_else(|| self.problem(name, format!("null in row {i}"))))
    }

    fn opt_f64(&self, name: &'static str, i: usize) -> Result<Option<f64>, ReportError> {
        let a: Float64Array = self.typed(name, &DataType::Float64)?;
        Ok((!a.is_null(i)).then(|| a.value(i)))
    }

    fn f64(&self, name: &'static str, i: usize) -> Result<f64, ReportError> {
        self.opt_f64(name, i)
            .and_then(|v| v.ok_or_else(|| self.problem(name, format!("null in row {i}"))))
    }

    fn u32(&self, name: &'static str, i: usize) -> Result<u32, ReportError> {
        let a: UInt32Array = self.typed(name, &DataType::UInt32)?;
        self.not_null(name, &a, i)?;
        Ok(a.value(i))
    }

    fn bool(&self, name: &'static str, i: usize) -> Result<bool, ReportError> {
        let a: BooleanArray = self.typed(name, &DataType::Boolean)?;
        self.not_null(name, &a, i)?;
        Ok(a.value(i))
    }

    fn time_ns(&self, name: &'static str, i: usize) -> Result<i64, ReportError> {
        let want = DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into()));
        let col = self.column(name, &want)?;
        let a = col
            .as_any()
            .downcast_ref::<TimestampNanosecondArray>()
            .ok_or_else(|| self.problem(name, "is not a timestamp"))?;
        self.not_null(name, a, i)?;
        Ok(a.value(i))
    }
}

fn run_row(c: &Columns, i: usize) -> Result<Run, ReportError> {
    Ok(Run {
        run_id: c.part.run_id.clone(),
        robot: c.part.partition.robot.clone(),
        tier: c.part.partition.tier.clone(),
        recording: c.str("recording", i)?,
        pipeline: c.str("pipeline", i)?,
        success: c.bool("success", i)?,
        execution_accuracy: c.f64("execution_accuracy", i)?,
        planning_time_s: c.f64("planning_time_s", i)?,
        manipulation_time_s: c.f64("manipulation_time_s", i)?,
        stability_violation_rate: c.f64("stability_violation_rate", i)?,
        steps: c.u32("steps", i)?,
        start_ns: c.time_ns("start", i)?,
        end_ns: c.time_ns("end", i)?,
    })
}

fn step_row(c: &Columns, i: usize) -> Result<Step, ReportError> {
    Ok(Step {
        run_id: c.part.run_id.clone(),
        tier: c.part.partition.tier.clone(),
        step: c.u32("step", i)?,
        outcome: c.str("outcome", i)?,
        attempts: c.u32("attempts", i)?,
        primary_label: c.str("primary_label", i)?,
    })
}

fn phase_row(c: &Columns, i: usize) -> Result<Phase, ReportError> {
    Ok(Phase {
        run_id: c.part.run_id.clone(),
        tier: c.part.partition.tier.clone(),
        step: c.u32("step", i)?,
        attempt: c.u32("attempt", i)?,
        phase: c.str("phase", i)?,
        result: c.str("result", i)?,
        start_ns: c.time_ns("start", i)?,
        end_ns: c.time_ns("end", i)?,
        duration_s: c.f64("duration_s", i)?,
    })
}

fn failure_row(c: &Columns, i: usize) -> Result<Failure, ReportError> {
    Ok(Failure {
        run_id: c.part.run_id.clone(),
        tier: c.part.partition.tier.clone(),
        step: c.u32("step", i)?,
        brick: c.str("brick", i)?,
        label: c.str("label", i)?,
        primary: c.bool("primary", i)?,
        value: c.opt_f64("value", i)?,
        threshold: c.opt_f64("threshold", i)?,
        unit: c.str("unit", i)?,
        evidence_time_ns: c.time_ns("evidence_time", i)?,
    })
}

fn manifest_row(c: &Columns, i: usize) -> Result<ManifestEntry, ReportError> {
    Ok(ManifestEntry {
        input: c.str("input", i)?,
        run_id: c.opt_str("run_id", i)?,
        status: c.str("status", i)?,
        error: c.opt_str("error", i)?,
        partition: Partition {
            robot: c.opt_str("robot", i)?,
            tier: c.opt_str("tier", i)?,
        },
    })
}

/// A step row of `evaluation` (metric rows are `None`).
fn evaluation_row(c: &Columns, i: usize) -> Result<Option<EvaluationStep>, ReportError> {
    if c.str("kind", i)? != "step" {
        return Ok(None);
    }
    Ok(Some(EvaluationStep {
        run_id: c.part.run_id.clone(),
        tier: c.part.partition.tier.clone(),
        truth_label: c.str("truth_label", i)?,
        predicted_label: c.str("predicted_label", i)?,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_partition_comes_from_the_path_and_the_default_is_none() {
        let dir = Path::new("/o/runs");
        let p = partition_of(dir, Path::new("/o/runs/robot=ur5/tier=3/abc.parquet"));
        assert_eq!(p.robot.as_deref(), Some("ur5"));
        assert_eq!(p.tier.as_deref(), Some("3"));
        let p = partition_of(
            dir,
            Path::new("/o/runs/robot=panda/tier=__HIVE_DEFAULT_PARTITION__/abc.parquet"),
        );
        assert_eq!(p.robot.as_deref(), Some("panda"));
        assert_eq!(p.tier, None);
    }

    #[test]
    fn runtime_is_the_whole_duration() {
        let run = Run {
            run_id: "r".into(),
            robot: None,
            tier: None,
            recording: String::new(),
            pipeline: String::new(),
            success: true,
            execution_accuracy: 1.0,
            planning_time_s: 1.0,
            manipulation_time_s: 2.0,
            stability_violation_rate: 0.0,
            steps: 1,
            start_ns: 1_000_000_000,
            end_ns: 3_500_000_000,
        };
        assert!((run.runtime_s() - 2.5).abs() < 1e-12);
    }
}
