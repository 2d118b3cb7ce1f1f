//! Replays a recording end to end (`replay::run::replay`, as `duplo-batch replay` does, without
//! writing tables) and prints its duration, the wall time, the speed against real time and memory
//! (issue 10, "10x faster than real time", "peak memory under 1 GB and flat in its length";
//! `reports/benchmarks.md`).
//!
//! Memory is read from `/proc/self/status` (Linux) every 20 ms on a side thread: the largest
//! anonymous resident set (`RssAnon`: the heap) and, at the end, the peak resident set (`VmHWM`,
//! `/usr/bin/time -v`'s maximum resident set size), which also counts the pages of the
//! memory-mapped recording once read (they grow with the file and belong to the page cache).
//!
//! `cargo run --release --example replay_recording -- LOG`

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::perception::command::choose_pipeline;
use duplo_batch::progress::NoProgress;
use duplo_batch::replay::{ReplayOptions, replay};

#[path = "common/proc_status.rs"]
mod proc_status;
use proc_status::status_kb;

fn main() -> Result<()> {
    let path = std::env::args()
        .nth(1)
        .context("usage: replay_recording LOG")?;
    let peak_anon = Arc::new(AtomicU64::new(0));
    let done = Arc::new(AtomicBool::new(false));
    let sampler = {
        let (peak, done) = (Arc::clone(&peak_anon), Arc::clone(&done));
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                peak.fetch_max(status_kb("RssAnon:"), Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(20));
            }
        })
    };
    let start = Instant::now();
    let rec = ingest::open(&path, &OpenOptions::default())?;
    let (pipeline, _) = choose_pipeline(&rec, None, &[])?;
    let r = replay(
        &rec,
        Catalog::embedded(),
        &pipeline,
        &ReplayOptions::default(),
        &NoProgress,
    )?;
    let wall = start.elapsed().as_secs_f64();
    done.store(true, Ordering::Relaxed);
    let _ = sampler.join();
    let duration =
        (r.timeline.end_ns - r.timeline.transitions.first().map_or(0, |t| t.t_ns)) as f64 / 1e9;
    println!(
        "{path}: {duration:.1} s recorded, {} of {} frames perceived, {} steps; {wall:.2} s wall ({:.1}x real time); peak RssAnon {} MiB, VmHWM {} MiB, RssFile {} MiB at the end",
        r.frames_perceived,
        r.frames_recorded,
        r.steps.len(),
        duration / wall,
        peak_anon.load(Ordering::Relaxed) / 1024,
        status_kb("VmHWM:") / 1024,
        status_kb("RssFile:") / 1024,
    );
    Ok(())
}
