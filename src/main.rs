//! The `duplo-batch` command line: parse the arguments ([`duplo_batch::cli`]), call the library,
//! print. The exit code and the one-line message of an error are the library's
//! ([`duplo_batch::error`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use duplo_batch::cli::{
    BatchArgs, CampaignArgs, CheckArgs, Cli, Command, DatasetArgs, ExportArgs, FamilyArg, Format,
    InspectArgs, PerceiveArgs, PlanArgs, ReplayArgs, ReportArgs, StructuresArgs, SynthArgs,
};
use duplo_batch::error::{EXIT_BAD_INPUT, InputError, exit_code, one_line, read_text};
use duplo_batch::ingest::{self, OpenOptions, report::InspectReport};
use duplo_batch::model::{Catalog, TargetSpec, parse_spec, read_catalog, read_spec};
use duplo_batch::output::atomic::write_atomically;
use duplo_batch::output::{self, ExportOptions};
use duplo_batch::plan::{self, Status, folder::plan_folder};
use duplo_batch::progress::Bar;
use duplo_batch::synth::campaign::{CampaignConfig, CampaignStatus, check_runs, run_campaign};
use duplo_batch::synth::fault::Fault;
use duplo_batch::synth::layout::initial_from_yaml;
use duplo_batch::synth::recording::synthesize;
use duplo_batch::synth::run::RunConfig;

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

/// A failed command: its error (any stage's, typed underneath) or an exit code already chosen.
enum Failure {
    Error(anyhow::Error),
    Code(u8),
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Error(e.into())
    }
}

/// mimalloc keeps freed pages for reuse: the system allocator maps and unmaps every buffer above
/// its threshold (a recording's chunks and images are megabytes each), and the page faults of
/// that cost as much as decompressing them (reports/benchmarks.md, dataset).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(Failure::Code(code)) => ExitCode::from(code),
        Err(Failure::Error(error)) => {
            let error: &(dyn std::error::Error + 'static) = error.as_ref();
            eprintln!("error: {}", one_line(error));
            ExitCode::from(exit_code(error))
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, Failure> {
    match cli.command {
        Command::Catalog(args) => cmd_catalog(&read_catalog(args.catalog.catalog.as_deref())?),
        Command::Inspect(args) => cmd_inspect(&args),
        Command::Export(args) => cmd_export(&args),
        Command::Perceive(args) => cmd_perceive(&args),
        Command::Replay(args) => cmd_replay(&args),
        Command::Report(args) => cmd_report(&args),
        Command::Check(args) => cmd_check(&args),
        Command::Batch(args) => cmd_batch(&args),
        Command::Dataset(args) => cmd_dataset(&args),
        Command::Plan(args) => cmd_plan(&args),
        Command::Structures(args) => cmd_structures(&args),
        Command::Synth(args) => cmd_synth(&args),
        Command::SynthCampaign(args) => cmd_synth_campaign(&args),
    }
}

fn cmd_catalog(catalog: &Catalog) -> Result<ExitCode, Failure> {
    say!("{}", catalog.to_text());
    Ok(ExitCode::SUCCESS)
}

fn cmd_inspect(args: &InspectArgs) -> Result<ExitCode, Failure> {
    let recording = ingest::open(
        &args.log,
        &OpenOptions {
            strict: args.strict,
        },
    )?;
    if args.strict {
        recording.verify()?;
    }
    let report = InspectReport::of(&recording);
    for warning in &report.warnings {
        eprintln!("warning: {warning}");
    }
    if args.json {
        sayln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        say!("{}", report.to_text());
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_perceive(args: &PerceiveArgs) -> Result<ExitCode, Failure> {
    use duplo_batch::perception::command::{PerceiveJob, choose_pipeline, run_perceive};
    use duplo_batch::perception::run::PerceiveOptions;
    let recording = ingest::open(&args.log, &OpenOptions::default())?;
    let (pipeline, name) = choose_pipeline(&recording, args.pipeline.as_deref(), &args.sets)?;
    let job = PerceiveJob {
        output: args.output.clone(),
        frames: PerceiveOptions {
            every: args.every,
            start_ns: args.start,
            end_ns: args.end,
            perturb: args.perturb,
            ..PerceiveOptions::default()
        },
        evaluate: args.evaluate,
        query: args.query.clone(),
        frozen: args.frozen,
        debug_images: args.debug_images.clone(),
    };
    let bar = Bar::new(args.quiet.quiet, "frames");
    let catalog = read_catalog(args.catalog.catalog.as_deref())?;
    let out = run_perceive(&recording, &catalog, &pipeline, &name, &job, &bar)?;
    let s = &out.summary;
    if let Some(e) = &s.first_skip {
        eprintln!(
            "warning: {} frames skipped; the first: {}",
            s.skipped,
            one_line(e)
        );
    }
    if s.without_base_pose > 0 {
        eprintln!(
            "warning: {} frames without the camera's pose in the base frame (no base poses, no tracks)",
            s.without_base_pose
        );
    }
    sayln!("pipeline {}", out.pipeline);
    sayln!(
        "{} of {} RGB-D frames perceived: {} detections ({} selected), {} regions set aside, {} track windows",
        s.frames,
        s.pairs,
        s.detections,
        out.selected,
        s.rejected,
        out.rows.tracks
    );
    if let Some(wb) = &s.white_balance {
        sayln!(
            "white balance: channel gains {:.3} {:.3} {:.3}, from {} detections of {} colours in the first frames",
            wb.gains[0],
            wb.gains[1],
            wb.gains[2],
            wb.bricks,
            wb.colors
        );
    }
    for (color, brick_type, region, track) in &out.frozen_answer {
        let track = track.map_or_else(String::new, |t| format!(" (track {t})"));
        sayln!("frozen: {color} {brick_type} on {region}{track}");
    }
    if let Some(e) = &out.evaluation {
        sayln!("evaluation {}", serde_json::to_string(e)?);
    }
    if out.debug_images > 0 {
        sayln!("{} debug images", out.debug_images);
    }
    sayln!(
        "run {}: detections.parquet ({} rows), poses.parquet ({}), tracks.parquet ({}) -> {}",
        out.run_id,
        out.rows.detections,
        out.rows.poses,
        out.rows.tracks,
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The fixture `replay` takes when no recording is named.
const DEFAULT_REPLAY_LOG: &str = "datasets/fixtures/tier3-ur5-tilt-insertion.mcap";

fn cmd_replay(args: &ReplayArgs) -> Result<ExitCode, Failure> {
    use duplo_batch::perception::command::choose_pipeline;
    use duplo_batch::replay::command::{ReplayJob, run_replay};
    let log = args
        .log
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from(DEFAULT_REPLAY_LOG));
    let recording = ingest::open(&log, &OpenOptions::default())?;
    let (pipeline, name) = choose_pipeline(&recording, args.pipeline.as_deref(), &args.sets)?;
    let catalog = read_catalog(args.catalog.catalog.as_deref())?;
    let spec = args
        .spec
        .as_deref()
        .map(|p| duplo_batch::model::read_spec(p, &catalog))
        .transpose()?;
    let job = ReplayJob {
        output: args.output.clone(),
        layout: duplo_batch::replay::tables::Layout::Flat,
        options: duplo_batch::replay::ReplayOptions {
            spec,
            ignore_events: args.ignore_events,
        },
        evaluate: args.evaluate,
    };
    let bar = Bar::new(args.quiet.quiet, "frames");
    let out = run_replay(&recording, &catalog, &pipeline, &name, &job, &bar)?;
    if args.json {
        sayln!("{}", serde_json::to_string_pretty(&out.summary())?);
        return Ok(ExitCode::SUCCESS);
    }
    for w in &out.replay.warnings {
        eprintln!("warning: {}", w.message);
    }
    say!("{}", out.to_text());
    if let Some(e) = &out.evaluation {
        sayln!("evaluation {}", serde_json::to_string(e)?);
    }
    sayln!(
        "pipeline {}; runs.parquet, steps.parquet ({} rows), phases.parquet ({}), bricks.parquet ({}), failures.parquet ({}) -> {}",
        out.pipeline,
        out.rows.steps,
        out.rows.phases,
        out.rows.bricks,
        out.rows.failures,
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_report(args: &ReportArgs) -> Result<ExitCode, Failure> {
    use duplo_batch::report::{ReportJob, write_report};
    let catalog = read_catalog(args.catalog.catalog.as_deref())?;
    let job = ReportJob {
        out: args.batch.clone(),
        dir: args.output.clone(),
        baseline: args.baseline.clone(),
        catalog: &catalog,
    };
    let bar = Bar::new(args.quiet.quiet, "cases");
    let summary = write_report(&job, &bar)?;
    let baseline = summary
        .baseline_runs
        .map_or(String::new(), |n| format!(" against {n} baseline runs"));
    sayln!(
        "{} runs{baseline}; {} figures, gallery {} cases ({} not rendered) -> {}",
        summary.runs,
        summary.figures,
        summary.gallery_cases,
        summary.gallery_errors,
        args.output.join("report.html").display()
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_check(args: &CheckArgs) -> Result<ExitCode, Failure> {
    let report = duplo_batch::report::check::check(&args.batch, &args.expect)?;
    say!("{}", report.to_text(&args.expect));
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn cmd_batch(args: &BatchArgs) -> Result<ExitCode, Failure> {
    use duplo_batch::batch::{BatchOptions, Shard, run_batch};
    let shard = match &args.shard {
        Some(text) => Shard::parse(text)?,
        None => Shard::ALL,
    };
    let options = BatchOptions {
        output: args.output.clone(),
        jobs: usize::try_from(args.jobs).unwrap_or(1),
        shard,
        pipeline: args.pipeline.clone(),
        sets: args.sets.clone(),
        evaluate: args.evaluate,
    };
    let catalog = read_catalog(args.catalog.catalog.as_deref())?;
    let bar = Bar::new(args.quiet.quiet, "runs");
    let summary = run_batch(&args.inputs, &catalog, &options, &bar)?;
    say!("{}", summary.to_text(&options));
    Ok(if summary.errors.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn cmd_dataset(args: &DatasetArgs) -> Result<ExitCode, Failure> {
    use duplo_batch::cli::{DatasetFormatArg, LabelsArg};
    use duplo_batch::dataset::command::{DatasetFormat, DatasetJob, parse_shard, run_dataset};
    use duplo_batch::dataset::source::SourceOptions;
    use duplo_batch::dataset::{LabelSource, WriterOptions};
    let job = DatasetJob {
        inputs: args.inputs.clone(),
        output: args.output.clone(),
        format: match args.format {
            DatasetFormatArg::Bop => DatasetFormat::Bop,
            DatasetFormatArg::Coco => DatasetFormat::Coco,
            DatasetFormatArg::Lerobot => DatasetFormat::LeRobot,
        },
        source: SourceOptions {
            labels: match args.labels {
                LabelsArg::Truth => LabelSource::Truth,
                LabelsArg::Perception => LabelSource::Perception,
            },
            with_labels: true,
            every: args.every,
            start_ns: args.start,
            end_ns: args.end,
            batch: usize::try_from(args.batch).unwrap_or(16),
        },
        writer: WriterOptions {
            shard: parse_shard(args.shard.as_deref())?,
            depth: args.depth,
            video: args.video,
            fps: args.fps,
        },
        pipeline: args.pipeline.clone(),
        sets: args.sets.clone(),
    };
    let catalog = read_catalog(args.catalog.catalog.as_deref())?;
    let bar = Bar::new(args.quiet.quiet, "frames");
    let outcome = run_dataset(&job, &catalog, &bar)?;
    say!("{}", outcome.to_text(&job));
    Ok(if outcome.failures().next().is_none() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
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
    let bar = Bar::new(args.quiet.quiet, "messages");
    let report = output::export_with_progress(&recording, &args.output, &options, &bar)?;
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
        eprintln!(
            "error: {}: none of its {} topics could be exported (see the warnings)",
            args.log.display(),
            report.topics.len()
        );
        return Err(Failure::Code(EXIT_BAD_INPUT));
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
fn plan_exit(status: Status) -> u8 {
    match status {
        Status::Feasible => 0,
        Status::Infeasible => duplo_batch::error::EXIT_INFEASIBLE,
        Status::LimitReached => duplo_batch::error::EXIT_FAILURE,
    }
}

fn embedded_reference(catalog: &Catalog) -> Result<TargetSpec, Failure> {
    Ok(
        TargetSpec::from_yaml(duplo_batch::REFERENCE_7_YAML, catalog)
            .context("embedded reference-7.yaml")?,
    )
}

fn cmd_plan(args: &PlanArgs) -> Result<ExitCode, Failure> {
    let catalog = read_catalog(args.catalog.catalog.as_deref())?;
    let config = args.config();
    let spec = match &args.spec {
        Some(path) if path.is_dir() => return cmd_plan_folder(path, args, &catalog),
        Some(path) => read_spec(path, &catalog)?,
        None => embedded_reference(&catalog)?,
    };
    let report = plan::plan(&spec, &config);
    match args.format {
        Format::Text => say!("{}", report.to_text()),
        Format::Json => sayln!("{}", report.to_json()),
        Format::Yaml => say!("{}", report.to_yaml()),
    }
    Ok(ExitCode::from(plan_exit(report.status)))
}

/// `plan DIR`: every spec's verdict (bad ones included), then the counts.
fn cmd_plan_folder(dir: &Path, args: &PlanArgs, catalog: &Catalog) -> Result<ExitCode, Failure> {
    let folder = match plan_folder(dir, &args.config(), catalog) {
        Err(e @ InputError::EmptyFolder { .. }) => {
            eprintln!("warning: {e}");
            return Err(Failure::Code(EXIT_BAD_INPUT));
        }
        other => other?,
    };
    match args.format {
        Format::Text => say!("{}", folder.to_text()),
        Format::Json => sayln!("{}", folder.to_json()),
        Format::Yaml => say!("{}", folder.to_yaml()),
    }
    Ok(ExitCode::from(folder.exit_code()))
}

fn cmd_structures(args: &StructuresArgs) -> Result<ExitCode, Failure> {
    use duplo_batch::plan::generate::{self, Family};
    let catalog = &read_catalog(args.catalog.catalog.as_deref())?;
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create", args.output.display()))?;
    let named: Vec<(String, TargetSpec)> = match (args.tier, args.family) {
        (Some(tier), _) => {
            generate::tier_structures(tier, args.count as usize, args.seed, catalog)?
                .into_iter()
                .enumerate()
                .map(|(i, spec)| (format!("task_{:03}.yaml", i + 1), spec))
                .collect()
        }
        (None, Some(family)) => {
            let family = match family {
                FamilyArg::Wall => Family::Wall,
                FamilyArg::Pyramid => Family::Pyramid,
                FamilyArg::Tower => Family::Tower,
            };
            let spec = generate::family_structure(family, args.bricks as usize, catalog)?;
            vec![(format!("{}-{}.yaml", family.name(), args.bricks), spec)]
        }
        (None, None) => unreachable!("clap requires --tier or --family"),
    };
    for (name, spec) in &named {
        let path = args.output.join(name);
        write_atomically(&path, spec.to_reference_yaml().as_bytes())
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    eprintln!("wrote {} specs to {}", named.len(), args.output.display());
    Ok(ExitCode::SUCCESS)
}

fn synth_config(args: &SynthArgs, catalog: &Catalog) -> Result<RunConfig, Failure> {
    let (spec, text, name) = match &args.spec {
        Some(path) => {
            let text = read_text(path)?;
            let spec = parse_spec(path, &text, catalog)?;
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "spec".into());
            (spec, text, name)
        }
        None => (
            embedded_reference(catalog)?,
            duplo_batch::REFERENCE_7_YAML.to_string(),
            "reference-7".to_string(),
        ),
    };
    let mut config = RunConfig::new(spec, text, name);
    config.robot = args.robot.model();
    config.profile = args.profile.motion();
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
        let text = read_text(path)?;
        config.initial = Some(initial_from_yaml(
            &text,
            &path.display().to_string(),
            &config.spec,
        )?);
    }
    Ok(config)
}

fn cmd_synth(args: &SynthArgs) -> Result<ExitCode, Failure> {
    let catalog = &read_catalog(args.catalog.catalog.as_deref())?;
    let quiet = args.quiet.quiet;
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
    let summary = synthesize(&config, catalog, &output, &Bar::new(quiet, "frames"))?;
    let wall_s = started.elapsed().as_secs_f64();
    sayln!("{summary} ({wall_s:.1} s to write)");
    // Read it back: what any consumer of the recording sees.
    let recording = ingest::open(&output, &OpenOptions { strict: true })?;
    say!("{}", InspectReport::of(&recording).to_text());
    Ok(ExitCode::SUCCESS)
}

fn cmd_synth_campaign(args: &CampaignArgs) -> Result<ExitCode, Failure> {
    let catalog = &read_catalog(args.catalog.catalog.as_deref())?;
    let quiet = args.quiet.quiet;
    let config = CampaignConfig {
        per_tier: args.per_tier as usize,
        tiers: args.tiers.0.clone(),
        structures: args.structures.clone(),
        camera: args.camera.settings(),
        seed: args.seed,
        time_limit_s: args.time_limit,
        render: !args.no_render,
        ..CampaignConfig::new(args.profile.profile(), args.output.clone())
    };
    let bar = Bar::new(quiet, "frames");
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
