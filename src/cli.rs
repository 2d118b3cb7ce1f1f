//! The command line's grammar (clap derive): every subcommand with its options, each option
//! described with its unit and valid range, and only the options the subcommand uses. The
//! conversions from arguments into the library's settings live here too; `main.rs` parses and
//! dispatches. Kept in the library so tests can walk the whole command tree.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

use crate::plan::{GraspMode, PlanConfig, Stability};
use crate::robot::RobotModel;
use crate::synth::profile::{CampaignProfile, MotionProfile};
use crate::synth::run::CameraSettings;

#[derive(Parser)]
#[command(
    name = "duplo-batch",
    version,
    about = "Batch processing of recorded LEGO Duplo assembly runs"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// List the brick types of the catalog (studs, height, mass, colours, mesh).
    Catalog(CatalogArgs),
    /// Show what a recording holds (MCAP, ROS 2 bag, ROS 1 bag): format, size, duration,
    /// compression, topics with type, count and frequency, attachments, metadata.
    Inspect(InspectArgs),
    /// Write every topic of a recording (or the chosen ones) to its own Parquet file: log and
    /// publish time, run id, then the message's fields (the contract in README.md, `export`).
    Export(ExportArgs),
    /// Plan an assembly order for a target spec (or every spec in a folder).
    Plan(PlanArgs),
    /// Write target specs: random ones in the character of a benchmark tier, or one large
    /// structure of a family.
    Structures(StructuresArgs),
    /// Find every brick and its 6D pose in a recording's RGB-D frames, track them over time,
    /// and write detections.parquet, poses.parquet and tracks.parquet.
    Perceive(PerceiveArgs),
    /// Replay a recorded assembly run against its plan: steps and phases, the realized
    /// structure, the run's metrics and per-step failure labels with their evidence; writes
    /// runs, steps, phases, bricks and failures .parquet and prints the summary.
    Replay(ReplayArgs),
    /// Replay many recordings (files, ROS 2 bag folders, folders searched recursively, globs)
    /// into OUT/<table>/robot=R/tier=T/<run_id>.parquet with a manifest of every input;
    /// resumable (runs already done are skipped), shardable (--shard I/N), parallel (--jobs).
    Batch(BatchArgs),
    /// Training data from recordings (the same inputs and shards as batch): BOP (6D pose),
    /// COCO (instance segmentation) or LeRobot v3.0 (episodes of state, action and images),
    /// labelled from the simulator's truth or, on real recordings, by perception.
    Dataset(DatasetArgs),
    /// Simulate an assembly run (plan, motion, faults, RGB-D rendering) and record it as MCAP
    /// with the ground truth on /gt/*; prints a summary read back through our reader.
    Synth(SynthArgs),
    /// The report of a batch OUT: the tier tables (Table 5.2 and 5.3 layouts), failure modes,
    /// attempts, phase durations, failed runs' timelines and the failure gallery, as
    /// report.md, a self-contained report.html, figures/*.png and tables.json.
    Report(ReportArgs),
    /// Check a batch's outcomes against an expectations file (per recording: success, labels,
    /// metric bounds); exits 1 listing every recording that differs, 0 when all hold (for CI).
    Check(CheckArgs),
    /// A whole campaign of simulated runs over the tier structures, with the profile's robot
    /// and fault rates, and a campaign.csv manifest.
    SynthCampaign(CampaignArgs),
}

/// The brick catalog option, on the subcommands that use a catalog.
#[derive(clap::Args)]
pub struct CatalogOpt {
    /// Brick catalog (YAML) to use instead of the embedded `datasets/catalog.yaml`.
    #[arg(long, value_name = "FILE")]
    pub catalog: Option<PathBuf>,
}

/// The quiet option, on the subcommands that show progress.
#[derive(clap::Args)]
pub struct QuietOpt {
    /// No progress bars (they are also hidden when stderr is not a terminal).
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct CatalogArgs {
    #[command(flatten)]
    pub catalog: CatalogOpt,
}

#[derive(clap::Args)]
pub struct InspectArgs {
    /// The recording: an .mcap file, a ROS 2 bag directory or .db3 file, a ROS 1 .bag.
    pub log: PathBuf,
    /// Print the report as JSON (the contract in README.md, `inspect`).
    #[arg(long)]
    pub json: bool,
    /// Read the whole recording to verify the report: every chunk decompressed and
    /// CRC-checked, every channel's count checked against the index; any damage, a file cut
    /// short included, fails (exit 2).
    #[arg(long)]
    pub strict: bool,
}

#[derive(clap::Args)]
pub struct CameraArgs {
    /// Image width in pixels (16 to 4096).
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(16..=4096))]
    pub width: u32,
    /// Image height in pixels (16 to 4096).
    #[arg(long, default_value_t = 480, value_parser = clap::value_parser!(u32).range(16..=4096))]
    pub height: u32,
    /// Camera rate in Hz (0.1 to 120).
    #[arg(long, default_value_t = 15.0, value_parser = rate_hz)]
    pub rate: f64,
    /// No specular highlights on the bricks.
    #[arg(long)]
    pub no_specular: bool,
    /// Noise-free depth.
    #[arg(long)]
    pub no_depth_noise: bool,
    /// Move the camera from its fixed placement by X,Y,Z metres along its own optical axes
    /// (x right, y down, z forward in the image), each -0.5 to 0.5; /tf_static records the
    /// moved pose. A perturbation for testing perception.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = shift_m)]
    pub camera_shift: Option<[f64; 3]>,
    /// Then tilt (pitch) the camera about its own x axis by DEG degrees, -30 to 30; positive
    /// turns the view up.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true, value_parser = tilt_deg)]
    pub camera_tilt: Option<f64>,
}

/// A perturbation by name.
fn perturbation(text: &str) -> Result<crate::perception::perturb::Perturbation, String> {
    use crate::perception::perturb::Perturbation;
    Perturbation::from_name(text).ok_or_else(|| {
        let known: Vec<&str> = Perturbation::ALL.iter().map(|p| p.name()).collect();
        format!(
            "unknown perturbation {text:?} (known: {})",
            known.join(", ")
        )
    })
}

/// The number `text` if `ok` holds for it, else a message naming it with `unit` and the
/// valid range `range` (NaN fails every range).
fn number_in(text: &str, ok: fn(f64) -> bool, unit: &str, range: &str) -> Result<f64, String> {
    let v: f64 = text
        .parse()
        .map_err(|_| format!("{text:?} is not a number"))?;
    if ok(v) {
        Ok(v)
    } else {
        Err(format!("{v} {unit} is outside {range}"))
    }
}

/// A camera rate in Hz, 0.1 to 120.
fn rate_hz(text: &str) -> Result<f64, String> {
    number_in(text, |v| (0.1..=120.0).contains(&v), "Hz", "0.1 to 120")
}

/// A camera shift: three comma-separated numbers in metres, each -0.5 to 0.5.
fn shift_m(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').collect();
    let [x, y, z] = parts[..] else {
        return Err(format!("{text:?} is not X,Y,Z (three numbers)"));
    };
    let each = |t: &str| number_in(t.trim(), |v| (-0.5..=0.5).contains(&v), "m", "-0.5 to 0.5");
    Ok([each(x)?, each(y)?, each(z)?])
}

/// A camera tilt in degrees, -30 to 30.
fn tilt_deg(text: &str) -> Result<f64, String> {
    number_in(text, |v| (-30.0..=30.0).contains(&v), "deg", "-30 to 30")
}

/// A time limit in seconds, above 0 and at most a day.
fn seconds(text: &str) -> Result<f64, String> {
    number_in(text, |v| v > 0.0 && v <= 86_400.0, "s", "(0, 86400]")
}

/// The tiers of a campaign, ascending, each once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TierList(pub Vec<u32>);

/// One tier number of a tier list, 1 to 4.
fn tier_number(text: &str) -> Result<u32, String> {
    match text.trim().parse::<u32>() {
        Ok(t @ 1..=4) => Ok(t),
        _ => Err(format!("{:?} is not a tier (1 to 4)", text.trim())),
    }
}

/// A tier list: comma-separated tiers (1 to 4) and ranges `A-B` with A ≤ B, e.g. `1-3`,
/// `1,2,4`.
pub fn tier_list(text: &str) -> Result<TierList, String> {
    let mut tiers = Vec::new();
    for part in text.split(',') {
        let (lo, hi) = match part.split_once('-') {
            Some((a, b)) => (tier_number(a)?, tier_number(b)?),
            None => {
                let t = tier_number(part)?;
                (t, t)
            }
        };
        if lo > hi {
            return Err(format!("range {:?} runs backwards", part.trim()));
        }
        tiers.extend(lo..=hi);
    }
    tiers.sort_unstable();
    tiers.dedup();
    Ok(TierList(tiers))
}

/// A gripper opening in millimetres, above 0 and at most 1000.
fn millimetres(text: &str) -> Result<f64, String> {
    number_in(text, |v| v > 0.0 && v <= 1000.0, "mm", "(0, 1000]")
}

impl CameraArgs {
    pub fn settings(&self) -> CameraSettings {
        CameraSettings {
            width: self.width,
            height: self.height,
            rate_hz: self.rate,
            specular: !self.no_specular,
            depth_noise: !self.no_depth_noise,
            shift_m: self.camera_shift.unwrap_or([0.0; 3]),
            tilt_rad: self.camera_tilt.unwrap_or(0.0).to_radians(),
        }
    }
}

#[derive(clap::Args)]
pub struct SynthArgs {
    /// Target spec (YAML). Default: the embedded reference 7-brick structure.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Loose bricks' initial layout: a WorkBenchMark ground-truth file's `initial_blocks`.
    /// Default: drawn (flat, at least 3 cm apart, random yaw, on the pick plate).
    #[arg(long, value_name = "FILE")]
    pub initial: Option<PathBuf>,
    /// The arm and its gripper: UR5 + Robotiq 2F-85, or Franka Panda + Franka Hand.
    #[arg(long, value_enum, default_value_t = RobotArg::Ur5)]
    pub robot: RobotArg,
    /// Execution speeds: `sim`, or the slower, safety-limited `real`.
    #[arg(long, value_enum, default_value_t = ProfileArg::Sim)]
    pub profile: ProfileArg,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Random seed of the layout, noise and drawn faults (any 64-bit unsigned integer).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Inject a fault: MODE@STEP[:MAG], STEP the 0-based index in the executed plan
    /// (repeatable). Modes: off_center_closure, high_grasp_point, small_part_tilt,
    /// accumulated_offset, grasp_slip, missed_grasp, incomplete_insertion, press_topple,
    /// phantom_detection, timeout.
    #[arg(long = "fault", value_name = "MODE@STEP[:MAG]")]
    pub faults: Vec<String>,
    /// Also draw faults at random with the rates of a campaign profile.
    #[arg(long, value_enum)]
    pub fault_rates: Option<CampaignProfileArg>,
    /// The run stops (FAILED, timeout) at this time, in seconds of run time (above 0, at most
    /// 86400).
    #[arg(long, default_value_t = 200.0, value_parser = seconds)]
    pub time_limit: f64,
    /// Benchmark tier recorded in the metadata (1 to 4).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4))]
    pub tier: Option<u32>,
    /// Largest subassembly the planner may use, in bricks (1: none; at most 8).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub max_unit: u32,
    /// zstd level of the chunks (1 to 22; 1 is fastest, higher levels make smaller files).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(i32).range(1..=22))]
    pub zstd_level: i32,
    /// Simulate and record the motion, events and truth without rendering the camera (no
    /// images in the recording).
    #[arg(long)]
    pub no_render: bool,
    /// Output MCAP file. Default: out/<spec name>.mcap.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub catalog: CatalogOpt,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

#[derive(clap::Args)]
pub struct CampaignArgs {
    /// Robot, speeds and fault rates of the campaign.
    #[arg(long, value_enum)]
    pub profile: CampaignProfileArg,
    /// Runs per tier: the first N structures of each tier folder (1 to 10000).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub per_tier: u64,
    /// Tiers to run: a list of tiers 1 to 4 and ranges, e.g. `1-3` or `1,2,4`. Default: all.
    #[arg(long, value_name = "LIST", default_value = "1-4", value_parser = tier_list)]
    pub tiers: TierList,
    /// Folder with tier1..tier4 of target specs. Default: the shipped tier structures
    /// (datasets/structures/tier1..4, built into the binary).
    #[arg(long, value_name = "DIR")]
    pub structures: Option<PathBuf>,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Seed of the first run; run k gets seed + k (any 64-bit unsigned integer).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Each run stops (FAILED, timeout) at this time, in seconds of run time (above 0, at most
    /// 86400).
    #[arg(long, default_value_t = 200.0, value_parser = seconds)]
    pub time_limit: f64,
    /// Record the runs without rendering the camera (no images in the recordings).
    #[arg(long)]
    pub no_render: bool,
    /// Output folder (created if missing): tierK/<spec>.mcap and campaign.csv.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    #[command(flatten)]
    pub catalog: CatalogOpt,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum RobotArg {
    Ur5,
    Panda,
}

impl RobotArg {
    pub fn model(self) -> RobotModel {
        match self {
            RobotArg::Ur5 => RobotModel::Ur5,
            RobotArg::Panda => RobotModel::Panda,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum ProfileArg {
    Sim,
    Real,
}

impl ProfileArg {
    pub fn motion(self) -> MotionProfile {
        match self {
            ProfileArg::Sim => MotionProfile::sim(),
            ProfileArg::Real => MotionProfile::real(),
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum CampaignProfileArg {
    RealUr5,
    SimPanda,
}

impl CampaignProfileArg {
    pub fn profile(self) -> CampaignProfile {
        match self {
            CampaignProfileArg::RealUr5 => CampaignProfile::real_ur5(),
            CampaignProfileArg::SimPanda => CampaignProfile::sim_panda(),
        }
    }
}

#[derive(clap::Args)]
pub struct ExportArgs {
    /// The recording: an .mcap file, a ROS 2 bag directory or .db3 file, a ROS 1 .bag.
    pub log: PathBuf,
    /// Output folder (created if missing); one TOPIC.parquet per topic.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Only this topic (repeatable); default: every topic.
    #[arg(long = "topic", value_name = "TOPIC")]
    pub topics: Vec<String>,
    /// First log time exported, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    pub start: Option<i64>,
    /// Last log time exported, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    pub end: Option<i64>,
    /// Fail on a damaged chunk instead of skipping it with a warning.
    #[arg(long)]
    pub strict: bool,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

#[derive(clap::Args)]
pub struct PerceiveArgs {
    /// The recording: an .mcap file, a ROS 2 bag directory or .db3 file, a ROS 1 .bag.
    pub log: PathBuf,
    /// Output folder (created if missing) for detections.parquet, poses.parquet, tracks.parquet.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Pipeline file (topics, frames, tolerances); default: the shipped one of the robot the
    /// recording's metadata names (pipelines/ur5-realsense.yaml or pipelines/panda-sim.yaml).
    #[arg(long, value_name = "FILE")]
    pub pipeline: Option<PathBuf>,
    /// Override one pipeline key, e.g. `--set perception.plane_inlier_m=0.004` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Perceive every N-th RGB-D frame (1 to 1000000).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub every: u64,
    /// First colour-image stamp perceived, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    pub start: Option<i64>,
    /// Last colour-image stamp perceived, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    pub end: Option<i64>,
    /// Keep only the detections a query selects: colour, type and region words, e.g.
    /// "red 2x4 on pick_plate" (known colours and types of the catalog, not a learned model).
    #[arg(long, value_name = "QUERY")]
    pub query: Option<String>,
    /// Answer --query from the first observation of the scene, leaving out bricks picked
    /// since (the reference system's asynchronous schedule).
    #[arg(long, requires = "query")]
    pub frozen: bool,
    /// Write a PNG overlay per perceived frame (outline, box, pose axes, label) to this folder.
    #[arg(long, value_name = "DIR")]
    pub debug_images: Option<PathBuf>,
    /// Score perception against the recording's ground truth (/gt/bricks, synth recordings
    /// only; perception itself never reads it) and print the figures as one JSON line.
    #[arg(long)]
    pub evaluate: bool,
    /// With --evaluate: perturb each frame first (brightness+30, brightness-30, white-balance,
    /// blur1, jpeg80, depth-noise-2x, depth-holes-5).
    #[arg(long, value_name = "NAME", requires = "evaluate", value_parser = perturbation)]
    pub perturb: Option<crate::perception::perturb::Perturbation>,
    #[command(flatten)]
    pub catalog: CatalogOpt,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The recording: an .mcap file, a ROS 2 bag directory or .db3 file, a ROS 1 .bag.
    /// Default: the shipped fixture datasets/fixtures/tier3-ur5-tilt-insertion.mcap.
    pub log: Option<PathBuf>,
    /// Output folder (created if missing) for the five tables.
    #[arg(short, long, value_name = "DIR", default_value = "out/replay")]
    pub output: PathBuf,
    /// Target spec (YAML) instead of the recording's target.yaml attachment.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Pipeline file (topics, frames, tolerances, failure thresholds); default: the shipped one
    /// of the robot the recording's metadata names.
    #[arg(long, value_name = "FILE")]
    pub pipeline: Option<PathBuf>,
    /// Override one pipeline key, e.g. `--set replay.tilt_deg=3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Infer steps and phases from the gripper and the TCP even where /assembly/event was
    /// recorded.
    #[arg(long)]
    pub ignore_events: bool,
    /// Score replay against the recording's ground truth (/gt/*, synth recordings only; replay
    /// itself never reads it).
    #[arg(long)]
    pub evaluate: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub catalog: CatalogOpt,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

#[derive(clap::Args)]
pub struct CheckArgs {
    /// The batch's output folder (what `batch -o OUT` wrote).
    #[arg(value_name = "OUT")]
    pub batch: PathBuf,
    /// The expectations file (YAML: runs: <recording>: success, labels, metrics bounds), e.g.
    /// datasets/fixtures/expected.yaml.
    #[arg(long, value_name = "FILE")]
    pub expect: PathBuf,
}

#[derive(clap::Args)]
pub struct ReportArgs {
    /// The batch output folder (`duplo-batch batch ... -o OUT`).
    pub batch: PathBuf,
    /// Report folder (created if missing): report.md, report.html, figures/, tables.json.
    #[arg(short, long, value_name = "DIR", default_value = "out/report")]
    pub output: PathBuf,
    /// A second batch to compare with: every table gets baseline and delta columns, every
    /// figure the baseline beside it.
    #[arg(long, value_name = "OUT2")]
    pub baseline: Option<PathBuf>,
    #[command(flatten)]
    pub catalog: CatalogOpt,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

#[derive(clap::Args)]
pub struct BatchArgs {
    /// Recordings, ROS 2 bag folders, folders (searched recursively for .mcap, .bag, .db3 and
    /// bag folders) and globs (quote them: "logs/**/*.mcap").
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<String>,
    /// Output folder (created if missing): one Parquet part per run and table, and the manifest.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Runs replayed at once (1 to 256; each run also uses every core for perception); memory
    /// grows with it, about one run's peak per job.
    #[arg(long, short = 'j', default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: u64,
    /// Take only shard I of N (1-based), a deterministic share of the inputs by run id, so N
    /// machines can run one batch into one OUT.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// One pipeline file for every input; default: the shipped one of each recording's robot.
    #[arg(long, value_name = "FILE")]
    pub pipeline: Option<PathBuf>,
    /// Override one pipeline key, e.g. `--set replay.tilt_deg=3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Also score each synth recording against its ground truth (the evaluation table).
    #[arg(long)]
    pub evaluate: bool,
    #[command(flatten)]
    pub catalog: CatalogOpt,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DatasetFormatArg {
    Bop,
    Coco,
    Lerobot,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LabelsArg {
    /// The simulator's truth (/gt/bricks, /gt/instances): exact; synth recordings only.
    Truth,
    /// Perception's fused tracks rendered from the brick models: estimates, each label with
    /// its fit quality; any recording.
    Perception,
}

#[derive(clap::Args)]
pub struct DatasetArgs {
    /// Recordings, ROS 2 bag folders, folders (searched recursively) and globs, as batch takes
    /// them.
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<String>,
    /// Dataset format.
    #[arg(long, value_enum)]
    pub format: DatasetFormatArg,
    /// Output folder (created if missing).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Where labels come from.
    #[arg(long, value_enum, default_value = "truth")]
    pub labels: LabelsArg,
    /// Take every N-th RGB-D frame (1 to 1000000).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub every: u64,
    /// First colour-image stamp taken, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    pub start: Option<i64>,
    /// Last colour-image stamp taken, integer nanoseconds since the Unix epoch (inclusive).
    #[arg(long, value_name = "NS", allow_negative_numbers = true)]
    pub end: Option<i64>,
    /// Take only shard I of N (1-based), the same share of the inputs by run id as batch takes.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// One pipeline file (topics, frames) for every input; default: the shipped one of each
    /// recording's robot.
    #[arg(long, value_name = "FILE")]
    pub pipeline: Option<PathBuf>,
    /// Override one pipeline key, e.g. `--set topics.color=/cam/image` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// LeRobot: also store the depth image of each frame (observation.images.depth).
    #[arg(long)]
    pub depth: bool,
    /// LeRobot: MP4 videos under videos/ instead of images in the data files (needs ffmpeg).
    #[arg(long)]
    pub video: bool,
    /// LeRobot: frames per second of the episode's time line (0.1 to 1000; default: the
    /// camera's rate).
    #[arg(long, value_parser = parse_fps)]
    pub fps: Option<f64>,
    /// Frames decoded and labelled at once (1 to 1024): memory holds this many frames.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub batch: u64,
    #[command(flatten)]
    pub catalog: CatalogOpt,
    #[command(flatten)]
    pub quiet: QuietOpt,
}

fn parse_fps(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .parse()
        .map_err(|_| format!("{text:?} is not a number"))?;
    if (0.1..=1000.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside 0.1 to 1000"))
    }
}

#[derive(clap::Args)]
pub struct StructuresArgs {
    /// Benchmark tier (1: 2 bricks; 2: 3; 3: 4-7, multi-layer; 4: 6-12, dense).
    #[arg(long, conflicts_with = "family", required_unless_present = "family",
          value_parser = clap::value_parser!(u32).range(1..=4))]
    pub tier: Option<u32>,
    /// How many specs of the tier (1 to 10000).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub count: u64,
    /// Random seed of the drafts (any 64-bit unsigned integer).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A large structure instead: wall, pyramid or tower.
    #[arg(long, value_enum)]
    pub family: Option<FamilyArg>,
    /// Bricks in the family structure (1 to 100000).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub bricks: u64,
    /// Output folder (created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    #[command(flatten)]
    pub catalog: CatalogOpt,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum FamilyArg {
    Wall,
    Pyramid,
    Tower,
}

#[derive(clap::Args)]
pub struct PlanArgs {
    /// Target spec (YAML), or a folder of specs (searched recursively). Default: the embedded
    /// reference 7-brick structure.
    pub spec: Option<PathBuf>,
    /// Output form: a text report, or the JSON/YAML contract (README.md, `plan`).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Finger width along the brick's side, in studs (1 to 16).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub finger_width: u32,
    /// Finger depth outward from the brick's side, in studs (1 to 16).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub finger_depth: u32,
    /// Largest subassembly, in bricks (1: no subassemblies; at most 8).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub max_unit: u32,
    /// `long`: long-side grasps only; `all`: also short-side grasps that fit the opening.
    #[arg(long, value_enum, default_value_t = GraspArg::Long)]
    pub grasps: GraspArg,
    /// Gripper opening for short-side grasps, in millimetres (above 0, at most 1000).
    #[arg(long, default_value_t = 85.0, value_parser = millimetres)]
    pub max_opening: f64,
    /// Which footprints carry a press: the plate layer's hull, every footprint's hull, or no
    /// check.
    #[arg(long, value_enum, default_value_t = StabilityArg::GroundHull)]
    pub stability: StabilityArg,
    /// Give up after this many search states (1 to 10^12; then exit 1, `limit_reached`).
    #[arg(long, default_value_t = 5_000_000,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000_000_000))]
    pub max_states: u64,
    #[command(flatten)]
    pub catalog: CatalogOpt,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Format {
    Text,
    Json,
    Yaml,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum GraspArg {
    Long,
    All,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum StabilityArg {
    GroundHull,
    FootprintHull,
    Off,
}

impl PlanArgs {
    pub fn config(&self) -> PlanConfig {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn tiers_of(args: &[&str]) -> Result<Vec<u32>, clap::Error> {
        let mut argv = vec![
            "duplo-batch",
            "synth-campaign",
            "--profile",
            "real-ur5",
            "-o",
            "x",
        ];
        argv.extend(args);
        match Cli::try_parse_from(argv)?.command {
            Command::SynthCampaign(a) => Ok(a.tiers.0),
            _ => unreachable!("parsed as synth-campaign"),
        }
    }

    #[test]
    fn campaign_tiers_take_lists_and_ranges_and_default_to_all() {
        assert_eq!(tiers_of(&[]).unwrap(), [1, 2, 3, 4]);
        assert_eq!(tiers_of(&["--tiers", "1-3"]).unwrap(), [1, 2, 3]);
        assert_eq!(tiers_of(&["--tiers", "3,1, 2"]).unwrap(), [1, 2, 3]);
        assert_eq!(tiers_of(&["--tiers=4,2-3,3"]).unwrap(), [2, 3, 4]);
    }

    #[test]
    fn campaign_tiers_out_of_range_or_malformed_are_refused_naming_the_part() {
        for (list, want) in [
            ("1-5", "\"5\" is not a tier (1 to 4)"),
            ("0", "\"0\" is not a tier (1 to 4)"),
            ("1,,2", "\"\" is not a tier (1 to 4)"),
            ("a", "\"a\" is not a tier (1 to 4)"),
            ("3-1", "range \"3-1\" runs backwards"),
        ] {
            let err = tiers_of(&["--tiers", list]).err().unwrap().to_string();
            assert!(err.contains(want), "{list}: {err}");
        }
    }

    fn camera_of(args: &[&str]) -> Result<CameraSettings, clap::Error> {
        let mut argv = vec!["duplo-batch", "synth"];
        argv.extend(args);
        match Cli::try_parse_from(argv)?.command {
            Command::Synth(a) => Ok(a.camera.settings()),
            _ => unreachable!("parsed as synth"),
        }
    }

    #[test]
    fn camera_shift_and_tilt_parse_with_their_sign_and_default_to_none() {
        let none = camera_of(&[]).unwrap();
        assert_eq!((none.shift_m, none.tilt_rad), ([0.0; 3], 0.0));
        assert!(!none.is_moved());
        let moved = camera_of(&["--camera-shift", "-0.1,0, 0.05", "--camera-tilt", "-10"]).unwrap();
        assert_eq!(moved.shift_m, [-0.1, 0.0, 0.05]);
        assert_eq!(moved.tilt_rad, (-10f64).to_radians());
        assert!(moved.is_moved());
        let tilt_only = camera_of(&["--camera-tilt=30"]).unwrap();
        assert_eq!(
            (tilt_only.shift_m, tilt_only.tilt_rad),
            ([0.0; 3], 30f64.to_radians())
        );
    }

    #[test]
    fn camera_shift_and_tilt_out_of_range_are_refused_naming_the_range() {
        for (args, want) in [
            (
                ["--camera-shift", "0.6,0,0"],
                "0.6 m is outside -0.5 to 0.5",
            ),
            (
                ["--camera-shift", "0,0,nan"],
                "NaN m is outside -0.5 to 0.5",
            ),
            (
                ["--camera-shift", "0.1,0"],
                "\"0.1,0\" is not X,Y,Z (three numbers)",
            ),
            (["--camera-shift", "0.1,x,0"], "\"x\" is not a number"),
            (["--camera-tilt", "31"], "31 deg is outside -30 to 30"),
            (["--camera-tilt", "-30.5"], "-30.5 deg is outside -30 to 30"),
            (
                ["--camera-tilt=-inf", "-q"],
                "-inf deg is outside -30 to 30",
            ),
        ] {
            let err = camera_of(&args).expect_err("refused").to_string();
            assert!(err.contains(want), "{args:?}: {err}");
        }
    }
}
