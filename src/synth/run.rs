//! One simulated run from its inputs: plan the target spec, lay out the workspace, draw or take
//! the faults, execute. [`simulate`] is pure (no I/O); the recording is written by
//! [`super::recording`].

use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::model::TargetSpec;
use crate::plan::{PlanConfig, PlanReport, plan};
use crate::robot::RobotModel;

use super::SynthError;
use super::actions::{Action, actions_from_plan, plan_units};
use super::execute::{BrickInfo, ExecSettings, Timeline, execute};
use super::fault::{Fault, FaultRate, draw_faults};
use super::layout::{Layout, LoosePose, layout, staging_cells};
use super::profile::MotionProfile;

/// Version of the generator, recorded in the `duplo` metadata: bump it when the same inputs
/// would give different bytes.
pub const GENERATOR_VERSION: &str = "2";
/// Log time of the first message of every run: 2026-01-01T00:00:00Z (a fixed start keeps runs
/// byte-identical).
pub const DEFAULT_START_NS: i64 = 1_767_225_600_000_000_000;
/// The default time limit (s).
pub const DEFAULT_TIME_LIMIT_S: f64 = 200.0;

/// Camera settings of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSettings {
    pub width: u32,
    pub height: u32,
    pub rate_hz: f64,
    pub specular: bool,
    pub depth_noise: bool,
    /// The camera moved from its fixed placement along its own optical axes (m; x right,
    /// y down, z forward), a perturbation for testing perception: see
    /// [`super::camera::CameraModel::moved`].
    pub shift_m: [f64; 3],
    /// Then pitched about its own x axis (rad; positive turns the view up).
    pub tilt_rad: f64,
}

impl CameraSettings {
    /// Whether the camera is moved or tilted from its fixed placement.
    pub fn is_moved(&self) -> bool {
        self.shift_m != [0.0; 3] || self.tilt_rad != 0.0
    }
}

impl Default for CameraSettings {
    /// 640x480 at 15 Hz, specular, default depth noise, at the fixed placement.
    fn default() -> Self {
        CameraSettings {
            width: 640,
            height: 480,
            rate_hz: 15.0,
            specular: true,
            depth_noise: true,
            shift_m: [0.0; 3],
            tilt_rad: 0.0,
        }
    }
}

/// Everything a run is made from.
#[derive(Debug, Clone)]
pub struct RunConfig {
    pub spec: TargetSpec,
    /// The spec's text as given (the `target.yaml` attachment).
    pub spec_yaml: String,
    pub spec_name: String,
    pub tier: Option<u32>,
    pub robot: RobotModel,
    pub profile: MotionProfile,
    pub camera: CameraSettings,
    pub seed: u64,
    /// Faults at chosen steps.
    pub faults: Vec<Fault>,
    /// Rates to draw further faults from (none: only `faults`).
    pub fault_rates: Vec<FaultRate>,
    /// Loose bricks given (`--initial`), else drawn.
    pub initial: Option<Vec<LoosePose>>,
    pub time_limit_s: f64,
    pub start_ns: i64,
    pub plan: PlanConfig,
    /// zstd level of the recording's chunks (1: fastest; the fixtures use more).
    pub zstd_level: i32,
    /// Render and record the camera (`false`, `--no-render`: the recording holds the motion,
    /// events and truth, and no images).
    pub render: bool,
}

impl RunConfig {
    /// A run of `spec` with the defaults: UR5, `sim` profile, 640x480 at 15 Hz, no faults.
    pub fn new(spec: TargetSpec, spec_yaml: String, spec_name: String) -> RunConfig {
        RunConfig {
            spec,
            spec_yaml,
            spec_name,
            tier: None,
            robot: RobotModel::Ur5,
            profile: MotionProfile::sim(),
            camera: CameraSettings::default(),
            seed: 0,
            faults: Vec::new(),
            fault_rates: Vec::new(),
            initial: None,
            time_limit_s: DEFAULT_TIME_LIMIT_S,
            start_ns: DEFAULT_START_NS,
            plan: PlanConfig::default(),
            zstd_level: 1,
            render: true,
        }
    }
}

/// A simulated run: the plan, where things stood, what was done, and its timeline.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub report: PlanReport,
    pub layout: Layout,
    pub actions: Vec<Action>,
    /// The faults injected (given and drawn), by step: only those whose step the run reached
    /// (a run that fails early never injects the later ones).
    pub faults: Vec<Fault>,
    pub timeline: Timeline,
}

/// The first rejection's words, for an infeasible plan.
fn infeasible_reason(report: &PlanReport) -> String {
    report
        .reasons
        .first()
        .or(report.rejections.first())
        .map(|r| format!("brick {:?}: {}", r.brick, r.detail))
        .unwrap_or_else(|| format!("stuck: {}", report.stuck.join(", ")))
}

fn brick_infos(spec: &TargetSpec) -> Vec<BrickInfo> {
    spec.bricks
        .iter()
        .map(|b| BrickInfo {
            name: b.name.clone(),
            studs: b.studs,
            height_m: b.height_m,
        })
        .collect()
}

/// Given faults must name steps of the executed plan.
fn check_fault_steps(faults: &[Fault], steps: usize) -> Result<(), SynthError> {
    match faults.iter().find(|f| f.step >= steps) {
        Some(f) => Err(SynthError::Fault {
            spec: format!("{}@{}", f.mode, f.step),
            message: format!(
                "step {} is beyond the executed plan's {steps} steps (0-based)",
                f.step
            ),
        }),
        None => Ok(()),
    }
}

/// Plans, lays out and executes one run.
pub fn simulate(config: &RunConfig) -> Result<Simulation, SynthError> {
    let report = plan(&config.spec, &config.plan);
    if !report.is_feasible() {
        return Err(SynthError::Infeasible {
            status: report.status,
            reason: infeasible_reason(&report),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let staging = staging_cells(&plan_units(&config.spec, &report), &config.spec);
    let layout = layout(&config.spec, config.initial.as_deref(), staging, &mut rng);
    let actions = actions_from_plan(&config.spec, &report, &layout);
    check_fault_steps(&config.faults, actions.len())?;
    let mut faults = config.faults.clone();
    let given_steps: Vec<usize> = faults.iter().map(|f| f.step).collect();
    faults.extend(
        draw_faults(&config.fault_rates, actions.len(), &mut rng)
            .into_iter()
            .filter(|f| !given_steps.contains(&f.step)),
    );
    faults.sort_by(|a, b| a.step.cmp(&b.step).then(a.mode.cmp(&b.mode)));
    let settings = ExecSettings {
        robot: config.robot,
        profile: &config.profile,
        camera_rate_hz: config.camera.rate_hz,
        time_limit_s: config.time_limit_s,
        start_ns: config.start_ns,
        faults: &faults,
        seed: config.seed,
        base_from_assembly_plate: layout.base_from_assembly_plate,
        pitch_m: config.spec.stud_pitch_m,
    };
    let timeline = execute(
        &actions,
        &layout.initial,
        &brick_infos(&config.spec),
        &settings,
    )?;
    let faults = injected(faults, &timeline);
    Ok(Simulation {
        report,
        layout,
        actions,
        faults,
        timeline,
    })
}

/// Of the scheduled faults, those the run injected: the ones labelled on `/gt/fault`.
fn injected(scheduled: Vec<Fault>, timeline: &Timeline) -> Vec<Fault> {
    scheduled
        .into_iter()
        .filter(|f| {
            timeline
                .faults
                .iter()
                .any(|l| l.step as usize == f.step && l.mode == f.mode.name())
        })
        .collect()
}

/// Target body poses of every spec brick in `base` (for evaluation).
pub fn target_poses(config: &RunConfig, layout: &Layout) -> Vec<Isometry3<f64>> {
    config
        .spec
        .bricks
        .iter()
        .map(|b| super::actions::target_pose(&config.spec, layout, b))
        .collect()
}
