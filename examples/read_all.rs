//! Reads every message of a recording through `duplo_batch::ingest` and prints what it read:
//! `{"messages": N, "bytes": B, "open_s": .., "read_s": .., "warnings": W}`. For measuring
//! throughput and memory (`/usr/bin/time -v`), e.g.
//! `cargo run --release --example read_all -- run.mcap`.

use std::process::ExitCode;
use std::time::Instant;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter};

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: read_all RECORDING");
        return ExitCode::FAILURE;
    };
    let t0 = Instant::now();
    let rec = match ingest::open(&path, &OpenOptions::default()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let open_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let (mut n, mut bytes) = (0u64, 0u64);
    let mut messages = rec.messages(&ReadFilter::all());
    for m in &mut messages {
        match m {
            Ok(m) => {
                n += 1;
                bytes += m.data.len() as u64;
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let read_s = t1.elapsed().as_secs_f64();
    let warnings = rec.warnings().len() + messages.warnings().len();
    println!(
        "{{\"messages\": {n}, \"bytes\": {bytes}, \"open_s\": {open_s:.3}, \"read_s\": {read_s:.3}, \"warnings\": {warnings}}}"
    );
    ExitCode::SUCCESS
}
