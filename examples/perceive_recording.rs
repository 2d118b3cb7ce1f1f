//! Perceives every frame of a recording with the geometric detector (`perception::run::perceive`,
//! the rayon pool, default batches) and prints the frames, detections, wall time, frames per
//! second and memory (issue 9, "memory flat in the recording's length";
//! `reports/benchmarks.md`).
//!
//! Memory is read from `/proc/self/status` (Linux): the peak resident set (`VmHWM`, what
//! `/usr/bin/time -v` calls the maximum resident set size) and the largest anonymous resident
//! set seen after each frame (`RssAnon`: the heap, without the pages of the memory-mapped
//! recording, which count as resident once read and grow with the file, not with what
//! perception holds).
//!
//! `cargo run --release --example perceive_recording -- LOG [--pipeline NAME]`

use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::perception::frame::GeometricDetector;
use duplo_batch::perception::run::{Context, PerceiveOptions, perceive};
use duplo_batch::pipeline::Pipeline;

#[path = "common/proc_status.rs"]
mod proc_status;
use proc_status::status_kb;

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let log = args
        .next()
        .context("usage: perceive_recording LOG [--pipeline NAME]")?;
    let pipeline = match (args.next().as_deref(), args.next()) {
        (None, _) => "ur5-realsense".to_string(),
        (Some("--pipeline"), Some(name)) => name,
        (Some(a), _) => bail!("unexpected argument {a:?}"),
    };
    let started = Instant::now();
    let rec = ingest::open(&log, &OpenOptions::default())?;
    let pipeline = Pipeline::embedded(&pipeline)?;
    let det = GeometricDetector::new(Catalog::embedded(), &pipeline.perception);
    let ctx = Context::new(&rec, &pipeline)?;
    let mut anon_peak_kb = 0u64;
    let summary = perceive::<anyhow::Error>(
        &ctx,
        &det,
        &PerceiveOptions::default(),
        &duplo_batch::progress::NoProgress,
        |_, _| {
            anon_peak_kb = anon_peak_kb.max(status_kb("RssAnon:"));
            Ok(())
        },
    )?;
    let wall_s = started.elapsed().as_secs_f64();
    println!(
        "{log}: {} frames, {} detections, {} skipped, {wall_s:.2} s ({:.1} frames/s, decoding included); peak RSS {} MB, peak anonymous RSS {} MB, file-backed RSS at the end {} MB",
        summary.frames,
        summary.detections,
        summary.skipped,
        summary.frames as f64 / wall_s,
        status_kb("VmHWM:") / 1024,
        anon_peak_kb / 1024,
        status_kb("RssFile:") / 1024,
    );
    Ok(())
}
