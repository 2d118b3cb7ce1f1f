//! The `duplo-batch` command line: parse arguments, call the library, print, and map errors to
//! exit codes (2 bad input, 3 infeasible plan, 1 anything else). Every error is printed once,
//! on one line, naming the file and the place.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use duplo_batch::ingest::{self, IngestError, OpenOptions, report::InspectReport};
use duplo_batch::model::{Catalog, CatalogError};

#[derive(Parser)]
#[command(
    name = "duplo-batch",
    version,
    about = "Batch processing of recorded LEGO Duplo assembly runs"
)]
struct Cli {
    /// Brick catalog to use instead of the embedded `datasets/catalog.yaml`.
    #[arg(long, global = true)]
    catalog: Option<PathBuf>,
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the brick types of the catalog.
    Catalog,
    /// Show what a recording holds (MCAP, ROS 2 bag, ROS 1 bag): format, size, duration,
    /// compression, topics with type, count and frequency, attachments, metadata.
    Inspect {
        /// The recording: an .mcap file, a ROS 2 bag directory or .db3 file, a ROS 1 .bag.
        log: PathBuf,
        /// Print the report as JSON (the contract in README.md, `## inspect`).
        #[arg(long)]
        json: bool,
        /// Fail on a damaged chunk instead of skipping it with a warning.
        #[arg(long)]
        strict: bool,
    },
}

/// An error already turned into its exit code.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        let error = e.into();
        Failure {
            code: exit_code(&error),
            error,
        }
    }
}

/// Bad input is 2; everything unforeseen is 1.
fn exit_code(error: &anyhow::Error) -> u8 {
    let bad_input = error.chain().any(|e| {
        e.is::<CatalogError>() || e.is::<duplo_batch::model::SpecError>() || e.is::<IngestError>()
    });
    if bad_input { 2 } else { 1 }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(failure) => {
            eprintln!("error: {:#}", failure.error);
            ExitCode::from(failure.code)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, Failure> {
    let catalog = load_catalog(cli.catalog.as_deref())?;
    match cli.command {
        Command::Catalog => cmd_catalog(&catalog),
        Command::Inspect { log, json, strict } => cmd_inspect(&log, json, strict),
    }
}

fn load_catalog(path: Option<&std::path::Path>) -> Result<Catalog, Failure> {
    match path {
        None => Ok(Catalog::embedded().clone()),
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read", path.display()))?;
            Catalog::from_yaml(&text)
                .with_context(|| path.display().to_string())
                .map_err(Failure::from)
        }
    }
}

fn cmd_catalog(catalog: &Catalog) -> Result<ExitCode, Failure> {
    println!(
        "{:<12} {:>7} {:>9} {:>8}  colours",
        "type", "studs", "height_m", "mass_kg"
    );
    for t in catalog.types() {
        println!(
            "{:<12} {:>7} {:>9} {:>8}  {}",
            t.name,
            format!("{}x{}", t.studs[0], t.studs[1]),
            t.height_m,
            t.mass_kg,
            t.colors.join(", ")
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_inspect(log: &std::path::Path, json: bool, strict: bool) -> Result<ExitCode, Failure> {
    let recording = ingest::open(log, &OpenOptions { strict })?;
    let report = InspectReport::of(&recording);
    for warning in &report.warnings {
        eprintln!("warning: {warning}");
    }
    let text = if json {
        serde_json::to_string_pretty(&report)? + "\n"
    } else {
        report.to_text()
    };
    write_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}

/// Writes to stdout; a closed pipe (`| head`) ends the output quietly.
fn write_stdout(text: &str) -> Result<(), Failure> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
