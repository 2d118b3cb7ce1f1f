//! A benchmark campaign of simulated runs (`duplo-batch synth-campaign`): the first N tier
//! structures of `datasets/structures/tier1..4`, each run once with the campaign profile's robot,
//! speeds and fault rates, one seed per run, written as `DIR/tierK/<spec>.mcap` with a
//! `DIR/campaign.csv` manifest (one row per run: file, tier, spec, robot, profile, seed, status,
//! duration, faults). A run the arm cannot make (a motion error) is listed with status
//! `error: …` and no file; bad input stops the campaign.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::model::{Catalog, TargetSpec};

use super::SynthError;
use super::profile::CampaignProfile;
use super::recording::{Progress, RunSummary, synthesize};
use super::run::{CameraSettings, RunConfig};

/// A campaign's settings.
#[derive(Debug, Clone)]
pub struct CampaignConfig {
    pub profile: CampaignProfile,
    pub per_tier: usize,
    /// Folder holding `tier1` … `tier4` with the specs.
    pub structures: PathBuf,
    pub output: PathBuf,
    pub camera: CameraSettings,
    /// Seed of the first run; run k gets `seed + k`.
    pub seed: u64,
}

/// One run of the campaign as listed in the manifest.
#[derive(Debug, Clone)]
pub struct CampaignRun {
    pub file: PathBuf,
    pub tier: u32,
    pub spec: String,
    pub seed: u64,
    pub summary: RunSummary,
}

/// The specs of one tier folder, sorted by file name, at most `n`.
fn tier_specs(dir: &Path, n: usize) -> Result<Vec<PathBuf>, SynthError> {
    let io = |e: std::io::Error| SynthError::Io {
        path: dir.to_path_buf(),
        message: e.to_string(),
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yaml" || x == "yml"))
        .collect();
    files.sort();
    files.truncate(n);
    Ok(files)
}

fn read_spec(path: &Path, catalog: &Catalog) -> Result<(TargetSpec, String), SynthError> {
    let text = std::fs::read_to_string(path).map_err(|e| SynthError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let spec = TargetSpec::from_yaml(&text, catalog).map_err(|e| SynthError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok((spec, text))
}

/// The manifest's CSV text.
pub fn manifest_csv(runs: &[CampaignRun], profile: &CampaignProfile) -> String {
    let mut out =
        String::from("file,tier,spec,robot,profile,seed,status,duration_s,steps,faults\n");
    for r in runs {
        let faults: Vec<String> = r
            .summary
            .faults
            .iter()
            .map(|f| format!("{}@{}:{}", f.mode, f.step, f.magnitude))
            .collect();
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{:.3},{},{}",
            r.file.display(),
            r.tier,
            r.spec,
            profile.robot.name(),
            profile.name,
            r.seed,
            r.summary.status,
            r.summary.duration_s,
            r.summary.steps,
            faults.join(" ")
        );
    }
    out
}

/// Runs the campaign; `progress` is told about each run as it starts (index, total, name).
pub fn run_campaign(
    config: &CampaignConfig,
    catalog: &Catalog,
    progress: &dyn Fn(usize, usize, &str),
    frame_progress: &dyn Progress,
) -> Result<Vec<CampaignRun>, SynthError> {
    let mut jobs = Vec::new();
    for tier in 1..=4u32 {
        for path in tier_specs(
            &config.structures.join(format!("tier{tier}")),
            config.per_tier,
        )? {
            jobs.push((tier, path));
        }
    }
    let mut runs = Vec::new();
    for (k, (tier, path)) in jobs.iter().enumerate() {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        progress(k, jobs.len(), &format!("tier{tier}/{name}"));
        let (spec, text) = read_spec(path, catalog)?;
        let mut run = RunConfig::new(spec, text, name.clone());
        run.tier = Some(*tier);
        run.robot = config.profile.robot;
        run.profile = config.profile.motion.clone();
        run.fault_rates = config.profile.rates.clone();
        run.camera = config.camera.clone();
        run.seed = config.seed + k as u64;
        let dir = config.output.join(format!("tier{tier}"));
        std::fs::create_dir_all(&dir).map_err(|e| SynthError::Io {
            path: dir.clone(),
            message: e.to_string(),
        })?;
        let file = dir.join(format!("{name}.mcap"));
        // A run the arm cannot make is a row of the campaign, not the end of it.
        let summary = match synthesize(&run, catalog, &file, frame_progress) {
            Ok(summary) => summary,
            Err(e @ SynthError::Motion { .. }) => RunSummary {
                path: file.clone(),
                status: format!("error: {e}").replace(',', ";"),
                duration_s: 0.0,
                manipulation_s: 0.0,
                steps: 0,
                frames: 0,
                joint_states: 0,
                events: 0,
                faults: Vec::new(),
                bytes: 0,
            },
            Err(e) => return Err(e),
        };
        runs.push(CampaignRun {
            file: PathBuf::from(format!("tier{tier}/{name}.mcap")),
            tier: *tier,
            spec: name,
            seed: run.seed,
            summary,
        });
    }
    let manifest = config.output.join("campaign.csv");
    std::fs::write(&manifest, manifest_csv(&runs, &config.profile)).map_err(|e| {
        SynthError::Io {
            path: manifest,
            message: e.to_string(),
        }
    })?;
    Ok(runs)
}
