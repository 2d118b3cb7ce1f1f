//! The `duplo-batch` command line: parse arguments, call the library, print, and map errors to
//! exit codes (2 bad input, 3 infeasible plan, 1 anything else). Every error is printed once,
//! on one line, naming the file and the place.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::ValueEnum;
use clap::{Parser, Subcommand};
use duplo_batch::ingest::{self, IngestError, OpenOptions, report::InspectReport};
use duplo_batch::model::{Catalog, CatalogError, SpecError, TargetSpec};
use duplo_batch::output::{self, ExportOptions, OutputError};
use duplo_batch::plan::{self, GraspMode, PlanConfig, PlanReport, Stability};
use duplo_batch::robot::RobotModel;
use duplo_batch::synth::SynthError;
use duplo_batch::synth::campaign::{CampaignConfig, CampaignStatus, check_runs, run_campaign};
use duplo_batch::synth::fault::Fault;
use duplo_batch::synth::layout::initial_from_yaml;
use duplo_batch::synth::profile::{CampaignProfile, MotionProfile};
use duplo_batch::synth::recording::{Progress, synthesize};
use duplo_batch::synth::run::{CameraSettings, RunConfig};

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
        /// Print the report as JSON (the contract in README.md, `inspect`).
        #[arg(long)]
        json: bool,
        /// Fail on a damaged chunk instead of skipping it with a warning.
        #[arg(long)]
        strict: bool,
    },
    /// Write every topic of a recording (or the chosen ones) to its own Parquet file: log and
    /// publish time, run id, then the message's fields (the contract in README.md, `export`).
    Export(ExportArgs),
    /// Plan an assembly order for a target spec (or every spec in a folder).
    Plan(PlanArgs),
    /// Write target specs: random ones in the character of a benchmark tier, or one large
    /// structure of a family.
    Structures(StructuresArgs),
    /// Simulate an assembly run (plan, motion, faults, RGB-D rendering) and record it as MCAP
    /// with the ground truth on /gt/*; prints a summary read back through our reader.
    Synth(SynthArgs),
    /// A whole campaign of simulated runs over the tier structures, with the profile's robot
    /// and fault rates, and a campaign.csv manifest.
    SynthCampaign(CampaignArgs),
}

#[derive(clap::Args)]
struct CameraArgs {
    /// Image width in pixels.
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(16..=4096))]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 480, value_parser = clap::value_parser!(u32).range(16..=4096))]
    height: u32,
    /// Camera rate in Hz.
    #[arg(long, default_value_t = 15.0)]
    rate: f64,
    /// No specular highlights on the bricks.
    #[arg(long)]
    no_specular: bool,
    /// Noise-free depth.
    #[arg(long)]
    no_depth_noise: bool,
}

impl CameraArgs {
    fn settings(&self) -> CameraSettings {
        CameraSettings {
            width: self.width,
            height: self.height,
            rate_hz: self.rate,
            specular: !self.no_specular,
            depth_noise: !self.no_depth_noise,
        }
    }
}

#[derive(clap::Args)]
struct SynthArgs {
    /// Target spec (YAML). Default: the embedded reference 7-brick structure.
    #[arg(long)]
    spec: Option<PathBuf>,
    /// Loose bricks' initial layout: a WorkBenchMark ground-truth file's `initial_blocks`.
    /// Default: drawn (flat, at least 3 cm apart, random yaw, on the pick plate).
    #[arg(long)]
    initial: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = RobotArg::Ur5)]
    robot: RobotArg,
    /// Execution speeds: `sim`, or the slower, safety-limited `real`.
    #[arg(long, value_enum, default_value_t = ProfileArg::Sim)]
    profile: ProfileArg,
    #[command(flatten)]
    camera: CameraArgs,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Inject a fault: MODE@STEP[:MAG], STEP the 0-based index in the executed plan
    /// (repeatable). Modes: off_center_closure, high_grasp_point, small_part_tilt,
    /// accumulated_offset, grasp_slip, missed_grasp, incomplete_insertion, press_topple,
    /// phantom_detection, timeout.
    #[arg(long = "fault", value_name = "MODE@STEP[:MAG]")]
    faults: Vec<String>,
    /// Also draw faults at random with the rates of a campaign profile.
    #[arg(long, value_enum)]
    fault_rates: Option<CampaignProfileArg>,
    /// The run stops at this time limit (s).
    #[arg(long, default_value_t = 200.0)]
    time_limit: f64,
    /// Benchmark tier, recorded in the metadata.
    #[arg(long)]
    tier: Option<u32>,
    /// Largest subassembly the planner may use, in bricks (1: none).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=8))]
    max_unit: u32,
    /// zstd level of the chunks (1 is fastest; higher levels make smaller files, slower).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(i32).range(1..=22))]
    zstd_level: i32,
    /// Simulate and record the motion, events and truth without rendering the camera (no
    /// images in the recording).
    #[arg(long)]
    no_render: bool,
    /// Output MCAP file. Default: out/<spec name>.mcap.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

#[derive(clap::Args)]
struct CampaignArgs {
    /// Robot, speeds and fault rates of the campaign.
    #[arg(long, value_enum)]
    profile: CampaignProfileArg,
    /// Runs per tier (the first N structures of each tier folder).
    #[arg(long, default_value_t = 5)]
    per_tier: usize,
    /// Folder with tier1..tier4 of target specs. Default: the shipped tier structures
    /// (datasets/structures/tier1..4, built into the binary).
    #[arg(long)]
    structures: Option<PathBuf>,
    #[command(flatten)]
    camera: CameraArgs,
    /// Seed of the first run (run k gets seed + k).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Each run stops at this time limit (s).
    #[arg(long, default_value_t = 200.0)]
    time_limit: f64,
    /// Record the runs without rendering the camera (no images in the recordings).
    #[arg(long)]
    no_render: bool,
    /// Output folder.
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Clone, Copy, ValueEnum)]
enum RobotArg {
    Ur5,
    Panda,
}

#[derive(Clone, Copy, ValueEnum)]
enum ProfileArg {
    Sim,
    Real,
}

#[derive(Clone, Copy, ValueEnum)]
enum CampaignProfileArg {
    RealUr5,
    SimPanda,
}

impl CampaignProfileArg {
    fn profile(self) -> CampaignProfile {
        match self {
            CampaignProfileArg::RealUr5 => CampaignProfile::real_ur5(),
            CampaignProfileArg::SimPanda => CampaignProfile::sim_panda(),
        }
    }
}

#[derive(clap::Args)]
struct ExportArgs {
    /// The recording: an .mcap file, a ROS 2 bag directory or .db3 file, a ROS 1 .bag.
    log: PathBuf,
    /// Output folder (created if missing); one TOPIC.parquet per topic.
    #[arg(short, long)]
    output: PathBuf,
    /// Only this topic (repeatable); default: every topic.
    #[arg(long = "topic", value_name = "TOPIC")]
    topics: Vec<String>,
    /// First log time exported, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    start: Option<i64>,
    /// Last log time exported, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    end: Option<i64>,
    /// Fail on a damaged chunk instead of skipping it with a warning.
    #[arg(long)]
    strict: bool,
}

#[derive(clap::Args)]
struct StructuresArgs {
    /// Benchmark tier (1: 2 bricks; 2: 3; 3: 4-7, multi-layer; 4: 6-12, dense).
    #[arg(long, conflicts_with = "family", required_unless_present = "family",
          value_parser = clap::value_parser!(u32).range(1..=4))]
    tier: Option<u32>,
    /// How many specs of the tier.
    #[arg(long, default_value_t = 30)]
    count: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A large structure instead: wall, pyramid or tower.
    #[arg(long, value_enum)]
    family: Option<FamilyArg>,
    /// Bricks in the family structure.
    #[arg(long, default_value_t = 100)]
    bricks: usize,
    /// Output folder.
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Clone, Copy, ValueEnum)]
enum FamilyArg {
    Wall,
    Pyramid,
    Tower,
}

#[derive(clap::Args)]
struct PlanArgs {
    /// Target spec (YAML), or a folder of specs (searched recursively). Default: the embedded
    /// reference 7-brick structure.
    spec: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// Finger width along the brick's side, in studs.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=16))]
    finger_width: u32,
    /// Finger depth outward from the brick's side, in studs.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=16))]
    finger_depth: u32,
    /// Largest subassembly, in bricks (1: no subassemblies).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=8))]
    max_unit: u32,
    /// `long`: long-side grasps only; `all`: also short-side grasps that fit the opening.
    #[arg(long, value_enum, default_value_t = GraspArg::Long)]
    grasps: GraspArg,
    /// Gripper opening for short-side grasps, in millimetres.
    #[arg(long, default_value_t = 85.0)]
    max_opening: f64,
    /// Which footprints carry a press.
    #[arg(long, value_enum, default_value_t = StabilityArg::GroundHull)]
    stability: StabilityArg,
    /// Give up after this many search states.
    #[arg(long, default_value_t = 5_000_000)]
    max_states: u64,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Text,
    Json,
    Yaml,
}

#[derive(Clone, Copy, ValueEnum)]
enum GraspArg {
    Long,
    All,
}

#[derive(Clone, Copy, ValueEnum)]
enum StabilityArg {
    GroundHull,
    FootprintHull,
    Off,
}

impl PlanArgs {
    fn config(&self) -> PlanConfig {
        PlanConfig {
            finger_width: self.finger_width,
            finger_depth: self.finger_depth,
            max_unit: self.max_unit as usize,
            grasps: match self.grasps {
                GraspArg::Long => GraspMode::Long,
                GraspArg::All => GraspMode::All,
            },
            max_opening_m: self.max_opening / 1000.0,
            stability: match self.stability {
                StabilityArg::GroundHull => Stability::GroundHull,
                StabilityArg::FootprintHull => Stability::FootprintHull,
                StabilityArg::Off => Stability::Off,
            },
            max_states: self.max_states,
        }
    }
}

/// Write to stdout; a reader that went away (`| head`) ends the program quietly, as `cat` does.
fn write_stdout(args: std::fmt::Arguments) {
    use std::io::Write;
    if let Err(e) = std::io::stdout().lock().write_fmt(args) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(1);
    }
}

macro_rules! say {
    ($($arg:tt)*) => { write_stdout(format_args!($($arg)*)) };
}

macro_rules! sayln {
    ($($arg:tt)*) => { write_stdout(format_args!("{}\n", format_args!($($arg)*))) };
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
        e.is::<CatalogError>()
            || e.is::<SpecError>()
            || e.is::<IngestError>()
            || e.downcast_ref::<SynthError>()
                .is_some_and(SynthError::is_bad_input)
            || e.downcast_ref::<OutputError>()
                .is_some_and(OutputError::is_bad_input)
    });
    let infeasible = error.chain().any(|e| {
        matches!(
            e.downcast_ref::<SynthError>(),
            Some(SynthError::Infeasible { .. })
        )
    });
    if bad_input {
        2
    } else if infeasible {
        3
    } else {
        1
    }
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
        Command::Export(args) => cmd_export(&args),
        Command::Plan(args) => cmd_plan(&args, &catalog),
        Command::Structures(args) => cmd_structures(&args, &catalog),
        Command::Synth(args) => cmd_synth(&args, &catalog, cli.quiet),
        Command::SynthCampaign(args) => cmd_synth_campaign(&args, &catalog, cli.quiet),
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
    sayln!(
        "{:<12} {:>7} {:>9} {:>8}  colours",
        "type",
        "studs",
        "height_m",
        "mass_kg"
    );
    for t in catalog.types() {
        sayln!(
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
    if json {
        sayln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        say!("{}", report.to_text());
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_export(args: &ExportArgs) -> Result<ExitCode, Failure> {
    let recording = ingest::open(
        &args.log,
        &OpenOptions {
            strict: args.strict,
        },
    )?;
    let options = ExportOptions {
        topics: args.topics.clone(),
        start_ns: args.start,
        end_ns: args.end,
        ..ExportOptions::default()
    };
    let report = output::export(&recording, &args.output, &options)?;
    for warning in &report.warnings {
        eprintln!("warning: {warning}");
    }
    for t in &report.topics {
        match &t.file {
            Some(file) if t.failed > 0 => sayln!(
                "{}: {} rows, {} messages not decoded -> {}",
                t.topic,
                t.rows,
                t.failed,
                file.display()
            ),
            Some(file) => sayln!("{}: {} rows -> {}", t.topic, t.rows, file.display()),
            None => sayln!("{}: skipped", t.topic),
        }
    }
    let written = report.topics.iter().filter(|t| t.file.is_some()).count();
    if written == 0 && !report.topics.is_empty() {
        return Err(Failure {
            code: 2,
            error: anyhow::anyhow!(
                "{}: none of its {} topics could be exported (see the warnings)",
                args.log.display(),
                report.topics.len()
            ),
        });
    }
    sayln!(
        "run {}: {written} of {} topics written to {}",
        report.run_id,
        report.topics.len(),
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Exit code of a plan: 0 feasible, 3 infeasible, 1 no verdict within the search limit.
fn plan_exit(report: &PlanReport) -> u8 {
    match report.status {
        "feasible" => 0,
        "infeasible" => 3,
        _ => 1,
    }
}

fn read_spec(path: &std::path::Path, catalog: &Catalog) -> Result<TargetSpec, Failure> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    TargetSpec::from_yaml(&text, catalog)
        .with_context(|| path.display().to_string())
        .map_err(Failure::from)
}

fn cmd_plan(args: &PlanArgs, catalog: &Catalog) -> Result<ExitCode, Failure> {
    let config = args.config();
    let spec = match &args.spec {
        Some(path) if path.is_dir() => return plan_folder(path, args, &config, catalog),
        Some(path) => read_spec(path, catalog)?,
        None => TargetSpec::from_yaml(duplo_batch::REFERENCE_7_YAML, catalog)
            .context("embedded reference-7.yaml")?,
    };
    let report = plan::plan(&spec, &config);
    match args.format {
        Format::Text => say!("{}", report.to_text()),
        Format::Json => sayln!("{}", report.to_json()),
        Format::Yaml => say!("{}", report.to_yaml()),
    }
    Ok(ExitCode::from(plan_exit(&report)))
}

/// Every `.yaml`/`.yml` file under `dir`, sorted.
fn spec_files(dir: &std::path::Path) -> Result<Vec<PathBuf>, Failure> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in
            std::fs::read_dir(&d).with_context(|| format!("{}: cannot list", d.display()))?
        {
            let path = entry
                .with_context(|| format!("{}: cannot list", d.display()))?
                .path();
            if path.is_dir() {
                stack.push(path);
            } else if matches!(
                path.extension().and_then(|e| e.to_str()),
                Some("yaml" | "yml")
            ) {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

#[derive(Default)]
struct FolderTally {
    feasible: usize,
    with_units: usize,
    infeasible: usize,
    no_verdict: usize,
    bad: usize,
}

impl FolderTally {
    fn total(&self) -> usize {
        self.feasible + self.infeasible + self.no_verdict + self.bad
    }

    fn line(&self) -> String {
        format!(
            "{} specs: {} feasible ({} with a subassembly), {} infeasible, {} without verdict, {} bad input",
            self.total(),
            self.feasible,
            self.with_units,
            self.infeasible,
            self.no_verdict,
            self.bad
        )
    }
}

/// `plan DIR`: a one-line verdict per spec, then counts per folder and in all.
fn plan_folder(
    dir: &std::path::Path,
    args: &PlanArgs,
    config: &PlanConfig,
    catalog: &Catalog,
) -> Result<ExitCode, Failure> {
    let files = spec_files(dir)?;
    let mut total = FolderTally::default();
    let mut by_folder: std::collections::BTreeMap<PathBuf, FolderTally> = Default::default();
    let mut json_lines = Vec::new();
    for path in &files {
        let folder = by_folder
            .entry(path.parent().unwrap_or(dir).to_path_buf())
            .or_default();
        let verdict = match read_spec(path, catalog) {
            Err(f) => {
                folder.bad += 1;
                total.bad += 1;
                format!("bad input: {:#}", f.error)
            }
            Ok(spec) => {
                let report = plan::plan(&spec, config);
                let tally = |t: &mut FolderTally| match report.status {
                    "feasible" => {
                        t.feasible += 1;
                        t.with_units += usize::from(report.units > 0);
                    }
                    "infeasible" => t.infeasible += 1,
                    _ => t.no_verdict += 1,
                };
                tally(folder);
                tally(&mut total);
                if matches!(args.format, Format::Json) {
                    json_lines.push(
                        serde_json::json!({"spec": path.display().to_string(), "plan": report}),
                    );
                }
                match report.status {
                    "feasible" => format!(
                        "feasible, {} steps, {} with a subassembly",
                        report.steps.len(),
                        report.units
                    ),
                    status => format!("{status}, stuck with {} bricks", report.stuck.len()),
                }
            }
        };
        if !matches!(args.format, Format::Json) {
            sayln!("{}: {verdict}", path.display());
        }
    }
    if matches!(args.format, Format::Json) {
        sayln!(
            "{}",
            serde_json::to_string_pretty(&json_lines).context("serialising plans")?
        );
    } else {
        if by_folder.len() > 1 {
            for (folder, tally) in &by_folder {
                sayln!("{}: {}", folder.display(), tally.line());
            }
        }
        sayln!("total: {}", total.line());
    }
    let code = if total.bad > 0 {
        2
    } else if total.no_verdict > 0 {
        1
    } else if total.infeasible > 0 {
        3
    } else {
        0
    };
    Ok(ExitCode::from(code))
}

/// Write `text` to `path` through a temporary name, renamed when complete.
fn write_atomically(path: &std::path::Path, text: &str) -> Result<(), Failure> {
    let tmp = path.with_extension("yaml.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("{}: cannot write", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot rename", path.display()))?;
    Ok(())
}

fn cmd_structures(args: &StructuresArgs, catalog: &Catalog) -> Result<ExitCode, Failure> {
    use duplo_batch::plan::generate::{self, Family};
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create", args.output.display()))?;
    let named: Vec<(String, TargetSpec)> = match (args.tier, args.family) {
        (Some(tier), _) => generate::tier_structures(tier, args.count, args.seed, catalog)?
            .into_iter()
            .enumerate()
            .map(|(i, spec)| (format!("task_{:03}.yaml", i + 1), spec))
            .collect(),
        (None, Some(family)) => {
            let family = match family {
                FamilyArg::Wall => Family::Wall,
                FamilyArg::Pyramid => Family::Pyramid,
                FamilyArg::Tower => Family::Tower,
            };
            let spec = generate::family_structure(family, args.bricks, catalog)?;
            vec![(format!("{}-{}.yaml", family.name(), args.bricks), spec)]
        }
        (None, None) => unreachable!("clap requires --tier or --family"),
    };
    for (name, spec) in &named {
        write_atomically(&args.output.join(name), &spec.to_reference_yaml())?;
    }
    eprintln!("wrote {} specs to {}", named.len(), args.output.display());
    Ok(ExitCode::SUCCESS)
}

/// A progress bar on stderr: hidden under `--quiet` and when stderr is not a terminal.
struct Bar(indicatif::ProgressBar);

impl Bar {
    fn new(quiet: bool) -> Bar {
        let bar = if quiet {
            indicatif::ProgressBar::hidden()
        } else {
            indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr())
        };
        Bar(bar)
    }
}

impl Progress for Bar {
    fn start(&self, total: u64, what: &str) {
        self.0.reset();
        self.0.set_length(total);
        self.0.set_message(what.to_string());
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{msg:>12} [{bar:40}] {pos}/{len} frames ({per_sec}, eta {eta})",
        ) {
            self.0.set_style(style.progress_chars("=> "));
        }
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

fn synth_config(args: &SynthArgs, catalog: &Catalog) -> Result<RunConfig, Failure> {
    let (spec, text, name) = match &args.spec {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read", path.display()))?;
            let spec = TargetSpec::from_yaml(&text, catalog)
                .with_context(|| path.display().to_string())?;
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "spec".into());
            (spec, text, name)
        }
        None => (
            TargetSpec::from_yaml(duplo_batch::REFERENCE_7_YAML, catalog)
                .context("embedded reference-7.yaml")?,
            duplo_batch::REFERENCE_7_YAML.to_string(),
            "reference-7".to_string(),
        ),
    };
    let mut config = RunConfig::new(spec, text, name);
    config.robot = match args.robot {
        RobotArg::Ur5 => RobotModel::Ur5,
        RobotArg::Panda => RobotModel::Panda,
    };
    config.profile = match args.profile {
        ProfileArg::Sim => MotionProfile::sim(),
        ProfileArg::Real => MotionProfile::real(),
    };
    config.camera = args.camera.settings();
    config.seed = args.seed;
    config.tier = args.tier;
    config.time_limit_s = args.time_limit;
    config.zstd_level = args.zstd_level;
    config.render = !args.no_render;
    config.plan.max_unit = args.max_unit as usize;
    config.faults = args
        .faults
        .iter()
        .map(|f| Fault::parse(f))
        .collect::<Result<_, _>>()?;
    config.fault_rates = args
        .fault_rates
        .map(|p| p.profile().rates)
        .unwrap_or_default();
    if let Some(path) = &args.initial {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        config.initial = Some(initial_from_yaml(
            &text,
            &path.display().to_string(),
            &config.spec,
        )?);
    }
    Ok(config)
}

fn cmd_synth(args: &SynthArgs, catalog: &Catalog, quiet: bool) -> Result<ExitCode, Failure> {
    let config = synth_config(args, catalog)?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/{}.mcap", config.spec_name)));
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
    }
    let started = std::time::Instant::now();
    let summary = synthesize(&config, catalog, &output, &Bar::new(quiet))?;
    let wall_s = started.elapsed().as_secs_f64();
    sayln!("{summary} ({wall_s:.1} s to write)");
    // Read it back: what any consumer of the recording sees.
    let recording = ingest::open(&output, &OpenOptions { strict: true })?;
    say!("{}", InspectReport::of(&recording).to_text());
    Ok(ExitCode::SUCCESS)
}

fn cmd_synth_campaign(
    args: &CampaignArgs,
    catalog: &Catalog,
    quiet: bool,
) -> Result<ExitCode, Failure> {
    let config = CampaignConfig {
        per_tier: args.per_tier,
        structures: args.structures.clone(),
        camera: args.camera.settings(),
        seed: args.seed,
        time_limit_s: args.time_limit,
        render: !args.no_render,
        ..CampaignConfig::new(args.profile.profile(), args.output.clone())
    };
    let bar = Bar::new(quiet);
    let announce = |k: usize, n: usize, name: &str| {
        if !quiet {
            eprintln!("run {}/{n}: {name}", k + 1);
        }
    };
    let runs = run_campaign(&config, catalog, &announce, &bar)?;
    for r in &runs {
        match &r.summary {
            Some(summary) => sayln!("tier{} {:<14} {summary}", r.tier, r.spec),
            None => sayln!(
                "tier{} {:<14} {}: {}",
                r.tier,
                r.spec,
                r.status.name(),
                r.reason
            ),
        }
    }
    let count = |status: CampaignStatus| runs.iter().filter(|r| r.status == status).count();
    sayln!(
        "{} runs ({} done, {} failed, {} infeasible, {} error) -> {}",
        runs.len(),
        count(CampaignStatus::Done),
        count(CampaignStatus::Failed),
        count(CampaignStatus::Infeasible),
        count(CampaignStatus::Error),
        config.output.join("campaign.csv").display()
    );
    // Every run has its row; runs that could not be made decide the exit code.
    check_runs(&runs, &config.output.join("campaign.csv"))?;
    Ok(ExitCode::SUCCESS)
}
