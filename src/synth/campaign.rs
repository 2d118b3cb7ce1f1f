//! A benchmark campaign of simulated runs (`duplo-batch synth-campaign`): the first N tier
//! structures of each chosen tier (all four by default; the shipped ones of `datasets/structures/tier1..4`, embedded in the
//! binary, or a folder's `tier1..4`), each run once with the campaign profile's robot, speeds and
//! fault rates, one seed per run, written as `DIR/tierK/<spec>.mcap` with a `DIR/campaign.csv`
//! manifest.
//!
//! A campaign never stops on one run: every spec gets one row of the manifest, written as soon
//! as its run ends, whatever happened. The row's `status` is one word ([`CampaignStatus`]) and
//! its `reason` says why a run is not `done`; `file` is empty where no recording was written.
//! Only a missing structures folder stops a campaign, before any run; runs that could not be
//! made are counted at the end ([`check_runs`]).

use std::fs::File;
use std::path::{Path, PathBuf};

use crate::model::{Catalog, TargetSpec};

use super::SynthError;
use super::profile::CampaignProfile;
use super::recording::{Progress, RunSummary, synthesize};
use super::run::{CameraSettings, DEFAULT_TIME_LIMIT_S, RunConfig};
use super::tier_specs::TIER_STRUCTURES;

/// The tiers of the shipped structures.
pub const ALL_TIERS: [u32; 4] = [1, 2, 3, 4];

/// The manifest's columns.
pub const MANIFEST_COLUMNS: [&str; 11] = [
    "file",
    "tier",
    "spec",
    "robot",
    "profile",
    "seed",
    "status",
    "reason",
    "duration_s",
    "steps",
    "faults",
];

/// A campaign's settings.
#[derive(Debug, Clone)]
pub struct CampaignConfig {
    pub profile: CampaignProfile,
    pub per_tier: usize,
    /// The tiers to run (each 1 to 4), in order.
    pub tiers: Vec<u32>,
    /// Folder holding `tier1` … `tier4` with the specs; `None`: the shipped tier structures.
    pub structures: Option<PathBuf>,
    pub output: PathBuf,
    pub camera: CameraSettings,
    /// Seed of the first run; run k gets `seed + k`.
    pub seed: u64,
    /// Each run stops at this time limit (s).
    pub time_limit_s: f64,
    /// Render the camera (`false`: recordings without images).
    pub render: bool,
}

impl CampaignConfig {
    /// A campaign of `profile` into `output`: 5 shipped structures of each of the four tiers,
    /// the default camera, seed 0, the default time limit, rendered.
    pub fn new(profile: CampaignProfile, output: PathBuf) -> CampaignConfig {
        CampaignConfig {
            profile,
            per_tier: 5,
            tiers: ALL_TIERS.to_vec(),
            structures: None,
            output,
            camera: CameraSettings::default(),
            seed: 0,
            time_limit_s: DEFAULT_TIME_LIMIT_S,
            render: true,
        }
    }
}

/// How one run of a campaign ended: the manifest's `status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CampaignStatus {
    /// Built as planned.
    Done,
    /// Recorded, but the run failed (a fault, the time limit).
    Failed,
    /// The planner found no assembly order: nothing recorded.
    Infeasible,
    /// The run could not be made (an unreadable spec, a motion the arm cannot make, a write
    /// that failed): nothing recorded.
    Error,
}

impl CampaignStatus {
    pub fn name(self) -> &'static str {
        match self {
            CampaignStatus::Done => "done",
            CampaignStatus::Failed => "failed",
            CampaignStatus::Infeasible => "infeasible",
            CampaignStatus::Error => "error",
        }
    }
}

/// One run of the campaign as listed in the manifest.
#[derive(Debug)]
pub struct CampaignRun {
    /// The recording, relative to the output folder (`None`: nothing was written).
    pub file: Option<PathBuf>,
    pub tier: u32,
    pub spec: String,
    pub seed: u64,
    pub status: CampaignStatus,
    /// Why the run is not `done` (empty when it is).
    pub reason: String,
    /// What was recorded (`None` when nothing was).
    pub summary: Option<RunSummary>,
    /// Why the run could not be made (status `error`).
    pub error: Option<SynthError>,
}

/// Where a spec of the campaign comes from.
enum SpecSource {
    Embedded(&'static str),
    File(PathBuf),
}

/// One spec to run.
struct Job {
    tier: u32,
    name: String,
    source: SpecSource,
}

/// The first `n` shipped structures of each of `tiers`.
fn embedded_jobs(n: usize, tiers: &[u32]) -> Vec<Job> {
    tiers
        .iter()
        .flat_map(|&tier| {
            TIER_STRUCTURES
                .iter()
                .filter(move |(t, _, _)| *t == tier)
                .take(n)
                .map(|&(tier, name, text)| Job {
                    tier,
                    name: name.to_string(),
                    source: SpecSource::Embedded(text),
                })
        })
        .collect()
}

/// The specs (`.yaml`, `.yml`) of one tier folder, sorted by file name, at most `n`.
fn tier_files(dir: &Path, n: usize) -> Result<Vec<PathBuf>, SynthError> {
    if !dir.is_dir() {
        return Err(SynthError::MissingFolder {
            path: dir.to_path_buf(),
        });
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| SynthError::Io {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yaml" || x == "yml"))
        .collect();
    files.sort();
    files.truncate(n);
    Ok(files)
}

/// The first `n` specs of each `tierK` folder under `root` for K in `tiers`; every one of those
/// folders must exist.
fn folder_jobs(root: &Path, n: usize, tiers: &[u32]) -> Result<Vec<Job>, SynthError> {
    if !root.is_dir() {
        return Err(SynthError::MissingFolder {
            path: root.to_path_buf(),
        });
    }
    let mut jobs = Vec::new();
    for &tier in tiers {
        for path in tier_files(&root.join(format!("tier{tier}")), n)? {
            jobs.push(Job {
                tier,
                name: path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                source: SpecSource::File(path),
            });
        }
    }
    Ok(jobs)
}

/// The spec of a job, with its text.
fn read_spec(job: &Job, catalog: &Catalog) -> Result<(TargetSpec, String), SynthError> {
    let (text, path) = match &job.source {
        SpecSource::Embedded(text) => (
            text.to_string(),
            PathBuf::from(format!(
                "datasets/structures/tier{}/{}.yaml",
                job.tier, job.name
            )),
        ),
        SpecSource::File(path) => (
            std::fs::read_to_string(path).map_err(|e| SynthError::Io {
                path: path.clone(),
                message: e.to_string(),
            })?,
            path.clone(),
        ),
    };
    let spec =
        TargetSpec::from_yaml(&text, catalog).map_err(|cause| SynthError::Spec { path, cause })?;
    Ok((spec, text))
}

/// The manifest, written row by row so that it holds every run that has ended.
struct Manifest {
    path: PathBuf,
    writer: csv::Writer<File>,
}

impl Manifest {
    fn create(path: PathBuf) -> Result<Manifest, SynthError> {
        let mut writer = csv::Writer::from_path(&path).map_err(|e| csv_error(&path, e))?;
        writer
            .write_record(MANIFEST_COLUMNS)
            .map_err(|e| csv_error(&path, e))?;
        Ok(Manifest { path, writer })
    }

    fn push(&mut self, run: &CampaignRun, profile: &CampaignProfile) -> Result<(), SynthError> {
        self.writer
            .write_record(manifest_record(run, profile))
            .map_err(|e| csv_error(&self.path, e))?;
        self.writer.flush().map_err(|e| SynthError::Io {
            path: self.path.clone(),
            message: e.to_string(),
        })
    }
}

fn csv_error(path: &Path, e: csv::Error) -> SynthError {
    SynthError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// One manifest row, in the order of [`MANIFEST_COLUMNS`].
pub fn manifest_record(run: &CampaignRun, profile: &CampaignProfile) -> [String; 11] {
    let (duration, steps, faults) = match &run.summary {
        Some(s) => (
            format!("{:.3}", s.duration_s),
            s.steps.to_string(),
            s.faults
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(" "),
        ),
        None => (String::new(), String::new(), String::new()),
    };
    [
        run.file
            .as_ref()
            .map(|f| f.display().to_string())
            .unwrap_or_default(),
        run.tier.to_string(),
        run.spec.clone(),
        profile.robot.name().to_string(),
        profile.name.to_string(),
        run.seed.to_string(),
        run.status.name().to_string(),
        run.reason.clone(),
        duration,
        steps,
        faults,
    ]
}

/// The run of one job, as a manifest row.
fn run_job(
    config: &CampaignConfig,
    catalog: &Catalog,
    job: &Job,
    seed: u64,
    frame_progress: &dyn Progress,
) -> CampaignRun {
    let relative = PathBuf::from(format!("tier{}/{}.mcap", job.tier, job.name));
    let file = config.output.join(&relative);
    let result = read_spec(job, catalog).and_then(|(spec, text)| {
        let mut run = RunConfig::new(spec, text, job.name.clone());
        run.tier = Some(job.tier);
        run.robot = config.profile.robot;
        run.profile = config.profile.motion.clone();
        run.fault_rates = config.profile.rates.clone();
        run.camera = config.camera.clone();
        run.seed = seed;
        run.time_limit_s = config.time_limit_s;
        run.render = config.render;
        if let Some(dir) = file.parent() {
            std::fs::create_dir_all(dir).map_err(|e| SynthError::Io {
                path: dir.to_path_buf(),
                message: e.to_string(),
            })?;
        }
        synthesize(&run, catalog, &file, frame_progress)
    });
    let row = |status, reason: String, summary, error| CampaignRun {
        file: None,
        tier: job.tier,
        spec: job.name.clone(),
        seed,
        status,
        reason,
        summary,
        error,
    };
    match result {
        Ok(summary) => {
            let status = match summary.status.name() {
                "done" => CampaignStatus::Done,
                _ => CampaignStatus::Failed,
            };
            CampaignRun {
                file: Some(relative),
                ..row(
                    status,
                    summary.status.reason().to_string(),
                    Some(summary),
                    None,
                )
            }
        }
        Err(SynthError::Infeasible { reason, .. }) => {
            row(CampaignStatus::Infeasible, reason, None, None)
        }
        Err(e) => {
            // A write that failed part way leaves no half recording behind.
            let _ = std::fs::remove_file(&file);
            row(CampaignStatus::Error, e.to_string(), None, Some(e))
        }
    }
}

/// Runs the campaign; `progress` is told about each run as it starts (index, total, name).
/// Every spec gets a row of `DIR/campaign.csv` (and of the result) whatever its run does; only
/// a missing structures folder or an unwritable manifest stops the campaign.
pub fn run_campaign(
    config: &CampaignConfig,
    catalog: &Catalog,
    progress: &dyn Fn(usize, usize, &str),
    frame_progress: &dyn Progress,
) -> Result<Vec<CampaignRun>, SynthError> {
    let jobs = match &config.structures {
        Some(root) => folder_jobs(root, config.per_tier, &config.tiers)?,
        None => embedded_jobs(config.per_tier, &config.tiers),
    };
    std::fs::create_dir_all(&config.output).map_err(|e| SynthError::Io {
        path: config.output.clone(),
        message: e.to_string(),
    })?;
    let mut manifest = Manifest::create(config.output.join("campaign.csv"))?;
    let mut runs = Vec::with_capacity(jobs.len());
    for (k, job) in jobs.iter().enumerate() {
        progress(k, jobs.len(), &format!("tier{}/{}", job.tier, job.name));
        let run = run_job(config, catalog, job, config.seed + k as u64, frame_progress);
        manifest.push(&run, &config.profile)?;
        runs.push(run);
    }
    Ok(runs)
}

/// `Ok` when every run of a finished campaign was made (done, failed or infeasible), else the
/// error that says how many could not be, pointing at the manifest `manifest`.
pub fn check_runs(runs: &[CampaignRun], manifest: &Path) -> Result<(), SynthError> {
    let errors: Vec<&SynthError> = runs.iter().filter_map(|r| r.error.as_ref()).collect();
    if errors.is_empty() {
        return Ok(());
    }
    Err(SynthError::CampaignRuns {
        errors: errors.len(),
        runs: runs.len(),
        manifest: manifest.to_path_buf(),
        bad_input: errors.iter().any(|e| e.is_bad_input()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_jobs_take_the_first_of_each_tier_in_order() {
        let jobs = embedded_jobs(2, &ALL_TIERS);
        let names: Vec<_> = jobs
            .iter()
            .map(|j| format!("tier{}/{}", j.tier, j.name))
            .collect();
        assert_eq!(
            names,
            [
                "tier1/task_001",
                "tier1/task_002",
                "tier2/task_001",
                "tier2/task_002",
                "tier3/task_001",
                "tier3/task_002",
                "tier4/task_001",
                "tier4/task_002"
            ]
        );
    }

    #[test]
    fn embedded_jobs_take_only_the_chosen_tiers() {
        let jobs = embedded_jobs(3, &[1, 3]);
        let tiers: Vec<u32> = jobs.iter().map(|j| j.tier).collect();
        assert_eq!(tiers, [1, 1, 1, 3, 3, 3]);
    }

    #[test]
    fn a_folder_campaign_needs_only_the_chosen_tier_folders() {
        let root = std::env::temp_dir().join(format!("duplo-tiers-{}", std::process::id()));
        let tier2 = root.join("tier2");
        std::fs::create_dir_all(&tier2).unwrap();
        std::fs::write(tier2.join("b.yaml"), "blocks: []").unwrap();
        std::fs::write(tier2.join("a.yaml"), "blocks: []").unwrap();
        let jobs = folder_jobs(&root, 5, &[2]).unwrap();
        let names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        let err = folder_jobs(&root, 5, &[1, 2]).err().unwrap();
        assert!(err.to_string().ends_with("tier1: no such folder"), "{err}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn runs_that_could_not_be_made_are_counted_bad_input_first() {
        let row = |status, error: Option<SynthError>| CampaignRun {
            file: None,
            tier: 1,
            spec: "a".into(),
            seed: 0,
            status,
            reason: String::new(),
            summary: None,
            error,
        };
        let io = || SynthError::Io {
            path: "out/tier1/a.mcap".into(),
            message: "disk full".into(),
        };
        let manifest = Path::new("out/campaign.csv");
        let made = [
            row(CampaignStatus::Infeasible, None),
            row(CampaignStatus::Failed, None),
        ];
        assert!(check_runs(&made, manifest).is_ok());
        let err = check_runs(
            &[
                row(CampaignStatus::Error, Some(io())),
                row(CampaignStatus::Done, None),
            ],
            manifest,
        )
        .unwrap_err();
        assert!(!err.is_bad_input());
        assert_eq!(
            err.to_string(),
            "1 of 2 runs could not be made (status error in out/campaign.csv)"
        );
        let spec = SynthError::Config("bad".into());
        let err = check_runs(
            &[
                row(CampaignStatus::Error, Some(io())),
                row(CampaignStatus::Error, Some(spec)),
            ],
            manifest,
        )
        .unwrap_err();
        assert!(err.is_bad_input());
    }

    #[test]
    fn a_missing_folder_is_named() {
        let err = folder_jobs(Path::new("/nonexistent/structures"), 1, &ALL_TIERS)
            .err()
            .unwrap();
        assert!(err.is_bad_input());
        assert_eq!(err.to_string(), "/nonexistent/structures: no such folder");
    }
}
