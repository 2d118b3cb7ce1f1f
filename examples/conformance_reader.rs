//! Prints the records that the streaming MCAP reader of `duplo_batch::ingest` sees in FILE, in
//! the JSON form of the MCAP conformance suite (`{"records": [...]}`, MessageIndex records
//! left out as the suite does). Exit 1 with a one-line error when the file cannot be read.
//!
//! `cargo run --release --example conformance_reader -- FILE`

use std::path::PathBuf;
use std::process::ExitCode;

use duplo_batch::ingest::mcap_json::record_json;
use duplo_batch::ingest::mcap_reader::RecordStream;
use mcap::records::Record;

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: conformance_reader FILE");
        return ExitCode::FAILURE;
    };
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
    };
    let mut records = Vec::new();
    let mut stream = RecordStream::new(&path, &bytes, true);
    while let Some(item) = stream.next_record() {
        match item {
            Ok(r) if matches!(r.record, Record::MessageIndex(_)) => {}
            Ok(r) => records.push(record_json(&r.record)),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    for w in stream.warnings().as_slice() {
        eprintln!("warning: {w}");
    }
    let out = serde_json::json!({ "records": records });
    match serde_json::to_string_pretty(&out) {
        Ok(s) => println!("{s}"),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
