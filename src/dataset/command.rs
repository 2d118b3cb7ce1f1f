//! `duplo-batch dataset INPUT... --format bop|coco|lerobot -o OUT`: inputs as `batch` takes
//! them ([`crate::batch::inputs`]), a deterministic share by run id under `--shard I/N`
//! ([`crate::batch::Shard`], the same share `batch` takes), each recording's frames labelled
//! ([`super::source`]) and handed to the format's writer, one recording after another (frames
//! in parallel within a recording), so memory holds one batch of frames whatever the number of
//! recordings. A recording that cannot be read is named in the outcome and the others go on;
//! the frames of a recording that fails midway stay written. `main.rs` only parses and prints.

use std::path::PathBuf;
use std::time::Instant;

use super::error::DatasetError;
use super::frame::LabelSource;
use super::source::{SourceOptions, SourceSummary, for_each_batch, recording_info};
use super::{DatasetWriter, WriteSummary, WriterOptions};
use crate::batch::Shard;
use crate::batch::inputs::{Input, expand};
use crate::ingest::{self, OpenOptions};
use crate::model::Catalog;
use crate::progress::Progress;

/// The three formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DatasetFormat {
    Bop,
    Coco,
    LeRobot,
}

impl DatasetFormat {
    pub fn as_str(self) -> &'static str {
        match self {
            DatasetFormat::Bop => "bop",
            DatasetFormat::Coco => "coco",
            DatasetFormat::LeRobot => "lerobot",
        }
    }

    /// Whether the format carries per-instance labels (LeRobot carries images and state).
    fn labels_instances(self) -> bool {
        !matches!(self, DatasetFormat::LeRobot)
    }
}

/// What `dataset` was asked for.
#[derive(Debug, Clone)]
pub struct DatasetJob {
    pub inputs: Vec<String>,
    pub output: PathBuf,
    pub format: DatasetFormat,
    /// Frames and labels (`with_labels` is set from the format).
    pub source: SourceOptions,
    pub writer: WriterOptions,
    pub pipeline: Option<PathBuf>,
    pub sets: Vec<String>,
}

/// What happened to one input.
#[derive(Debug, Clone, PartialEq)]
pub struct InputOutcome {
    pub input: String,
    pub run_id: Option<String>,
    pub source: SourceSummary,
    /// Why the input gave no (or not all of its) frames.
    pub error: Option<String>,
}

/// What the whole command did.
#[derive(Debug, Clone)]
pub struct DatasetOutcome {
    pub written: WriteSummary,
    pub inputs: Vec<InputOutcome>,
    /// Inputs left to other shards.
    pub other_shards: usize,
    pub seconds: f64,
}

impl DatasetOutcome {
    /// The inputs that failed.
    pub fn failures(&self) -> impl Iterator<Item = &InputOutcome> {
        self.inputs.iter().filter(|i| i.error.is_some())
    }

    /// The summary printed by the command.
    pub fn to_text(&self, job: &DatasetJob) -> String {
        let skipped: u64 = self.inputs.iter().map(|i| i.source.skipped).sum();
        let mut out = format!(
            "dataset {} ({} labels): {} recordings, {} frames, {} instances, {} files in {:.2} s ({:.1} frames/s) -> {}\n",
            job.format.as_str(),
            job.source.labels.as_str(),
            self.written.recordings,
            self.written.frames,
            self.written.instances,
            self.written.files,
            self.seconds,
            self.written.frames as f64 / self.seconds.max(1e-9),
            self.written.output.display(),
        );
        if self.other_shards > 0 {
            out += &format!(
                "shard {}: {} inputs left to the other shards\n",
                job.writer.shard, self.other_shards
            );
        }
        if skipped > 0 {
            out += &format!("{skipped} frames skipped:\n");
            for i in self.inputs.iter().filter(|i| i.source.skipped > 0) {
                if let Some(reason) = &i.source.first_skip {
                    out += &format!(
                        "  {} frames of {}: first: {reason}\n",
                        i.source.skipped, i.input
                    );
                }
            }
        }
        for f in self.failures() {
            out += &format!("failed: {}\n", f.error.as_deref().unwrap_or_default());
        }
        out
    }
}

/// The writer of `format` into `out`.
fn writer_of(job: &DatasetJob, catalog: &Catalog) -> Result<Box<dyn DatasetWriter>, DatasetError> {
    let out = &job.output;
    Ok(match job.format {
        DatasetFormat::Bop => Box::new(super::bop::BopWriter::create(out, catalog, &job.writer)?),
        DatasetFormat::Coco => {
            Box::new(super::coco::CocoWriter::create(out, catalog, &job.writer)?)
        }
        DatasetFormat::LeRobot => Box::new(super::lerobot::LeRobotWriter::create(
            out,
            catalog,
            &job.writer,
        )?),
    })
}

/// Checks the options that no parser checks.
fn check_options(job: &DatasetJob) -> Result<(), DatasetError> {
    if let (Some(s), Some(e)) = (job.source.start_ns, job.source.end_ns)
        && s > e
    {
        return Err(DatasetError::Options(format!(
            "--start {s} is after --end {e}: no frame is taken"
        )));
    }
    if job.format != DatasetFormat::LeRobot && (job.writer.video || job.writer.depth) {
        return Err(DatasetError::Options(format!(
            "--video and --depth are LeRobot options; --format {} always writes depth (BOP) or none (COCO)",
            job.format.as_str()
        )));
    }
    if job.format != DatasetFormat::LeRobot && job.writer.fps.is_some() {
        return Err(DatasetError::Options(
            "--fps is a LeRobot option (BOP and COCO take the recorded frames; use --every)".into(),
        ));
    }
    Ok(())
}

/// Runs the command (see the module doc).
pub fn run_dataset(
    job: &DatasetJob,
    catalog: &Catalog,
    progress: &dyn Progress,
) -> Result<DatasetOutcome, DatasetError> {
    check_options(job)?;
    let started = Instant::now();
    let mut source = job.source.clone();
    source.with_labels = job.format.labels_instances();
    let mut writer = writer_of(job, catalog)?;
    let mut outcomes = Vec::new();
    let mut other_shards = 0;
    for (index, input) in expand(&job.inputs).into_iter().enumerate() {
        let outcome = match input {
            Input::Unusable { input, reason } => InputOutcome {
                error: Some(format!("{input}: {reason}")),
                input,
                run_id: None,
                source: SourceSummary::default(),
            },
            Input::Recording(path) => {
                match one_recording(
                    job,
                    &source,
                    catalog,
                    writer.as_mut(),
                    index,
                    &path,
                    progress,
                ) {
                    Ok(None) => {
                        other_shards += 1;
                        continue;
                    }
                    Ok(Some(o)) => o,
                    Err(e) => InputOutcome {
                        input: path.display().to_string(),
                        run_id: None,
                        source: SourceSummary::default(),
                        error: Some(e.to_string()),
                    },
                }
            }
        };
        outcomes.push(outcome);
    }
    let written = writer.finish()?;
    Ok(DatasetOutcome {
        written,
        inputs: outcomes,
        other_shards,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// One recording into the writer; `None` when it is another shard's.
fn one_recording(
    job: &DatasetJob,
    source: &SourceOptions,
    catalog: &Catalog,
    writer: &mut dyn DatasetWriter,
    index: usize,
    path: &std::path::Path,
    progress: &dyn Progress,
) -> Result<Option<InputOutcome>, DatasetError> {
    let rec = ingest::open(path, &OpenOptions::default())?;
    let info = recording_info(&rec, index, source.labels)?;
    if !job.writer.shard.takes(&info.run_id) {
        return Ok(None);
    }
    let (pipeline, _) =
        crate::perception::command::choose_pipeline(&rec, job.pipeline.as_deref(), &job.sets)?;
    writer.begin(&info, &rec)?;
    let result = for_each_batch(
        &rec,
        &info,
        &pipeline,
        catalog,
        source,
        progress,
        |frames| writer.frames(&info, frames),
    );
    let ended = writer.end(&info);
    let (summary, error) = match (result, ended) {
        (Ok(s), Ok(())) => (s, None),
        (Ok(s), Err(e)) => (s, Some(e.to_string())),
        (Err(e), _) => (SourceSummary::default(), Some(e.to_string())),
    };
    Ok(Some(InputOutcome {
        input: path.display().to_string(),
        run_id: Some(info.run_id),
        source: summary,
        error,
    }))
}

/// The shard of `--shard I/N`, or the whole dataset.
pub fn parse_shard(text: Option<&str>) -> Result<Shard, DatasetError> {
    Ok(match text {
        Some(t) => Shard::parse(t)?,
        None => Shard::ALL,
    })
}

/// Label source from its name.
pub fn parse_labels(text: &str) -> Option<LabelSource> {
    match text {
        "truth" => Some(LabelSource::Truth),
        "perception" => Some(LabelSource::Perception),
        _ => None,
    }
}
