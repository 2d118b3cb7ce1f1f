//! The batch: inputs identified (run id, pipeline and its hash) in parallel, this shard's kept,
//! repeated content skipped, runs already done skipped (resume), and the rest replayed by
//! `jobs` workers. Each worker replays one run at a time (so memory holds at most `jobs` runs)
//! on a rayon pool of at least as many threads as cores, so that a run's own parallel
//! perception keeps both cores busy when `jobs` is 1.
//!
//! A run's tables are written under `OUT/.staging/<run_id>/`, then renamed into their
//! partitions, then its manifest part is written: a batch killed during a replay leaves only
//! the hidden staging folder, and the next batch, which finds that run not done, first removes
//! every part of it (also those a kill between two renames, a window of microseconds, left
//! behind), then replays it. A recording that fails (or a replay that panics) is an `error` row
//! and the batch goes on.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use crate::ingest::{self, OpenOptions, Recording};
use crate::model::Catalog;
use crate::perception::command::choose_pipeline;
use crate::pipeline::Pipeline;
use crate::progress::Progress;
use crate::replay::command::{ReplayJob, metadata, run_replay};
use crate::replay::tables::{COLUMNS, Layout};

use super::BatchError;
use super::inputs::{Input, expand};
use super::manifest::{self, Entry, Status};
use super::shard::Shard;

/// What `batch` was asked for besides the inputs.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    pub output: PathBuf,
    /// Runs replayed at once (at least 1).
    pub jobs: usize,
    pub shard: Shard,
    /// One pipeline file for every input; `None`: each recording's robot's shipped one.
    pub pipeline: Option<PathBuf>,
    /// `KEY=VALUE` pipeline overrides.
    pub sets: Vec<String>,
    /// Also write the evaluation table for recordings that carry ground truth.
    pub evaluate: bool,
}

/// What a batch did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BatchSummary {
    /// Inputs the command line expanded to.
    pub inputs: usize,
    /// Of those, this shard's.
    pub in_shard: usize,
    /// Runs done by an earlier batch with the same pipeline and tool version.
    pub already_done: usize,
    /// Runs replayed now.
    pub replayed: usize,
    /// Inputs of the same content as an earlier input.
    pub duplicates: usize,
    /// Failed inputs: the input and the one-line message.
    pub errors: Vec<(String, String)>,
    pub seconds: f64,
}

impl BatchSummary {
    /// The summary for the screen: counts, then every failed input on its own line.
    pub fn to_text(&self, options: &BatchOptions) -> String {
        let shard = if options.shard == Shard::ALL {
            String::new()
        } else {
            format!(" (shard {}: {})", options.shard, self.in_shard)
        };
        let mut text = format!(
            "batch: {} inputs{shard}: {} replayed, {} already done (skipped), {} duplicate, {} failed in {:.1} s -> {}\n",
            self.inputs,
            self.replayed,
            self.already_done,
            self.duplicates,
            self.errors.len(),
            self.seconds,
            options.output.display()
        );
        for (input, message) in &self.errors {
            if message.starts_with(input.as_str()) {
                text.push_str(&format!("failed: {message}\n"));
            } else {
                text.push_str(&format!("failed: {input}: {message}\n"));
            }
        }
        text
    }
}

/// A run to replay.
struct Job {
    input: String,
    path: PathBuf,
    run_id: String,
    pipeline: Pipeline,
    pipeline_name: String,
    pipeline_hash: String,
    robot: String,
    tier: Option<String>,
    evaluate: bool,
}

/// An input identified: a run, or its error row.
enum Identified {
    Job(Box<Job>),
    Failed(Entry),
}

/// An input after identification.
enum Planned {
    Replay(Box<Job>),
    /// Its manifest row is known now (an unreadable input, a duplicate).
    Settled(Entry),
    /// Done by an earlier batch.
    Done,
}

/// Replays every recording `args` name into `options.output` (see the module doc).
pub fn run_batch(
    args: &[String],
    catalog: &Catalog,
    options: &BatchOptions,
    progress: &dyn Progress,
) -> Result<BatchSummary, BatchError> {
    let started = Instant::now();
    let out = &options.output;
    std::fs::create_dir_all(out)
        .map_err(|e| BatchError::io(out, "cannot create the output folder", e))?;
    let jobs = options.jobs.max(1);
    let threads = jobs.max(std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BatchError::Threads {
            jobs,
            reason: e.to_string(),
        })?;
    let inputs = expand(args);
    let planned = pool.install(|| plan(&inputs, options));
    let mut summary = BatchSummary {
        inputs: inputs.len(),
        in_shard: planned.len(),
        ..BatchSummary::default()
    };
    let mut to_run = Vec::new();
    let mut entries = Vec::new();
    for p in planned {
        match p {
            Planned::Replay(job) => to_run.push(*job),
            Planned::Done => summary.already_done += 1,
            Planned::Settled(entry) => entries.push(publish_entry(out, entry)),
        }
    }
    entries.extend(pool.install(|| replay_all(&to_run, catalog, options, jobs, progress)));
    let order: std::collections::HashMap<String, usize> = inputs
        .iter()
        .enumerate()
        .map(|(i, input)| (input.name(), i))
        .collect();
    entries.sort_by_key(|e| order.get(&e.input).copied().unwrap_or(usize::MAX));
    for entry in entries {
        count(&entry, &mut summary);
    }
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}

/// Writes `entry`'s manifest part (and, for a run now done, removes the part of an earlier
/// failure to read it); a part that cannot be written makes the entry an error.
fn publish_entry(out: &Path, mut entry: Entry) -> Entry {
    let path = manifest::part_path(out, &entry.input, primary_id(&entry));
    if let Err(e) = manifest::write(&path, &entry) {
        entry.status = Status::Error;
        entry.error = Some(e.to_string());
        return entry;
    }
    if entry.status == Status::Ok {
        remove_file(&manifest::part_path(out, &entry.input, None));
    }
    entry
}

/// Counts `entry` into `summary`.
fn count(entry: &Entry, summary: &mut BatchSummary) {
    match entry.status {
        Status::Ok => summary.replayed += 1,
        Status::Skipped => summary.duplicates += 1,
        Status::Error => summary
            .errors
            .push((entry.input.clone(), entry.error.clone().unwrap_or_default())),
    }
}

/// The run id naming `entry`'s manifest part (none for a skipped duplicate: its part is named
/// by its path, the run's belongs to the first input of that content).
fn primary_id(entry: &Entry) -> Option<&str> {
    match entry.status {
        Status::Skipped => None,
        _ => entry.run_id.as_deref(),
    }
}

/// Identifies every input (in parallel) and decides what to do with this shard's.
fn plan(inputs: &[Input], options: &BatchOptions) -> Vec<Planned> {
    let identified: Vec<Identified> = inputs
        .par_iter()
        .map(|input| match identify(input, options) {
            Ok(job) => Identified::Job(Box::new(job)),
            Err(entry) => Identified::Failed(*entry),
        })
        .collect();
    let mut first_of: std::collections::HashMap<String, String> = Default::default();
    let mut planned = Vec::new();
    for item in identified {
        let key = match &item {
            Identified::Job(job) => job.run_id.clone(),
            Identified::Failed(entry) => entry
                .run_id
                .clone()
                .unwrap_or_else(|| manifest::input_key(&entry.input)),
        };
        if !options.shard.takes(&key) {
            continue;
        }
        let job = match item {
            Identified::Job(job) => job,
            Identified::Failed(entry) => {
                planned.push(Planned::Settled(entry));
                continue;
            }
        };
        if let Some(first) = first_of.get(&job.run_id) {
            let message = format!("the same recording (run id) as {first}");
            planned.push(Planned::Settled(job.entry(
                Status::Skipped,
                Some(message),
                0.0,
            )));
            continue;
        }
        first_of.insert(job.run_id.clone(), job.input.clone());
        let part = manifest::part_path(&options.output, &job.input, Some(&job.run_id));
        if manifest::is_done(&part, &job.pipeline_hash) {
            planned.push(Planned::Done);
        } else {
            planned.push(Planned::Replay(job));
        }
    }
    planned
}

/// The run id and pipeline of `input`, or its error row.
fn identify(input: &Input, options: &BatchOptions) -> Result<Job, Box<Entry>> {
    let path = match input {
        Input::Recording(path) => path,
        Input::Unusable { input, reason } => {
            return Err(error_entry(input, None, reason.clone()));
        }
    };
    let name = input.name();
    let rec = open(path).map_err(|e| error_entry(&name, None, e))?;
    let run_id =
        crate::output::run_id(&rec).map_err(|e| error_entry(&name, None, e.to_string()))?;
    let (pipeline, pipeline_name) =
        choose_pipeline(&rec, options.pipeline.as_deref(), &options.sets)
            .map_err(|e| error_entry(&name, Some(&run_id), e.to_string()))?;
    let tier = Some(metadata(&rec, "tier")).filter(|t| !t.is_empty());
    Ok(Job {
        input: name,
        path: path.clone(),
        pipeline_hash: pipeline_hash(&pipeline),
        robot: pipeline.robot_model().name().to_string(),
        evaluate: options.evaluate && has_truth(&rec),
        pipeline,
        pipeline_name,
        run_id,
        tier,
    })
}

fn open(path: &Path) -> Result<Recording, String> {
    ingest::open(path, &OpenOptions::default()).map_err(|e| e.to_string())
}

/// Whether `--evaluate` can score the recording (a synth recording's truth).
fn has_truth(rec: &Recording) -> bool {
    ["/gt/bricks", "/assembly/event"]
        .iter()
        .all(|t| rec.channels_on(t).next().is_some())
}

/// Hex BLAKE3 of the effective pipeline (after `--set`) as JSON.
pub fn pipeline_hash(pipeline: &Pipeline) -> String {
    let json = serde_json::to_vec(pipeline).unwrap_or_default();
    blake3::hash(&json).to_hex().to_string()
}

fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

fn error_entry(input: &str, run_id: Option<&str>, message: String) -> Box<Entry> {
    Box::new(Entry {
        input: input.to_string(),
        run_id: run_id.map(str::to_string),
        status: Status::Error,
        error: Some(message),
        seconds: 0.0,
        pipeline: String::new(),
        pipeline_hash: String::new(),
        robot: None,
        tier: None,
        finished_at_ns: now_ns(),
    })
}

impl Job {
    fn entry(&self, status: Status, error: Option<String>, seconds: f64) -> Entry {
        Entry {
            input: self.input.clone(),
            run_id: Some(self.run_id.clone()),
            status,
            error,
            seconds,
            pipeline: self.pipeline_name.clone(),
            pipeline_hash: self.pipeline_hash.clone(),
            robot: Some(self.robot.clone()),
            tier: self.tier.clone(),
            finished_at_ns: now_ns(),
        }
    }
}

/// Replays `jobs` with `workers` workers, each one run at a time, each run's manifest part
/// written as soon as it ends; the manifest rows in the order the runs finished.
fn replay_all(
    jobs: &[Job],
    catalog: &Catalog,
    options: &BatchOptions,
    workers: usize,
    progress: &dyn Progress,
) -> Vec<Entry> {
    progress.start(jobs.len() as u64, "replay");
    let next = AtomicUsize::new(0);
    let done = Mutex::new(Vec::with_capacity(jobs.len()));
    let failed = AtomicUsize::new(0);
    rayon::scope(|s| {
        for _ in 0..workers.min(jobs.len()) {
            s.spawn(|_| {
                while let Some(job) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let entry =
                        publish_entry(&options.output, replay_one(job, catalog, &options.output));
                    if entry.status == Status::Error {
                        let n = failed.fetch_add(1, Ordering::Relaxed) + 1;
                        progress.note(&format!("replay, {n} failed"));
                    }
                    progress.advance(1);
                    if let Ok(mut done) = done.lock() {
                        done.push(entry);
                    }
                }
            });
        }
    });
    progress.finish();
    done.into_inner().unwrap_or_default()
}

/// One run replayed into its partitions: its manifest row.
fn replay_one(job: &Job, catalog: &Catalog, out: &Path) -> Entry {
    let started = Instant::now();
    let staging = out.join(".staging").join(&job.run_id);
    remove_dir(&staging);
    remove_parts(out, &job.run_id);
    let replayed = catch_unwind(AssertUnwindSafe(|| replay_into(job, catalog, &staging)))
        .unwrap_or_else(|panic| Err(format!("internal error (panic): {}", panic_text(&panic))));
    let published = replayed.and_then(|()| publish(&staging, &staging, out));
    remove_dir(&staging);
    let seconds = started.elapsed().as_secs_f64();
    match published {
        Ok(()) => job.entry(Status::Ok, None, seconds),
        Err(message) => {
            remove_parts(out, &job.run_id);
            job.entry(Status::Error, Some(message), seconds)
        }
    }
}

fn replay_into(job: &Job, catalog: &Catalog, staging: &Path) -> Result<(), String> {
    let rec = open(&job.path)?;
    let replay_job = ReplayJob {
        output: staging.to_path_buf(),
        layout: Layout::Partitioned,
        options: Default::default(),
        evaluate: job.evaluate,
    };
    run_replay(
        &rec,
        catalog,
        &job.pipeline,
        &job.pipeline_name,
        &replay_job,
        &crate::progress::NoProgress,
    )
    .map(|_| ())
    .map_err(|e| e.to_string())
}

fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".to_string())
}

/// Moves every file under `dir` (inside `staging`) to the same place under `out`.
fn publish(staging: &Path, dir: &Path, out: &Path) -> Result<(), String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries.filter_map(Result::ok) {
        let path = entry.path();
        if path.is_dir() {
            publish(staging, &path, out)?;
            continue;
        }
        let Ok(relative) = path.strip_prefix(staging) else {
            continue;
        };
        let dest = out.join(relative);
        if let Some(parent) = dest.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        std::fs::rename(&path, &dest).map_err(|e| format!("{}: {e}", dest.display()))?;
    }
    Ok(())
}

/// Removes every table part of run `run_id` under `out` (any partition).
fn remove_parts(out: &Path, run_id: &str) {
    let name = format!("{run_id}.parquet");
    for (table, _, _) in COLUMNS {
        for robot in subfolders(&out.join(table)) {
            for tier in subfolders(&robot) {
                remove_file(&tier.join(&name));
            }
        }
    }
}

fn subfolders(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.is_dir())
                .collect()
        })
        .unwrap_or_default()
}

fn remove_file(path: &Path) {
    if path.exists() {
        let _ = std::fs::remove_file(path);
    }
}

fn remove_dir(path: &Path) {
    if path.exists() {
        let _ = std::fs::remove_dir_all(path);
    }
}
