//! The reference benchmark's own layouts (`../shared/external/workbenchmark/`): every task the
//! planner finds feasible with the default settings is simulated with its ground truth's
//! `initial_blocks` (as `synth --spec TASK --initial TRUTH` does) on both robots, without
//! rendering, and must finish DONE with every brick seated at its target, no arm link under the
//! table.

use std::path::{Path, PathBuf};

use duplo_batch::model::{Catalog, TargetSpec};
use duplo_batch::plan::{PlanConfig, plan};
use duplo_batch::robot::{RobotModel, panda, ur5};
use duplo_batch::synth::execute::{Attached, LINK_CLEARANCE_M, RunStatus, Timeline};
use duplo_batch::synth::layout::initial_from_yaml;
use duplo_batch::synth::run::{RunConfig, simulate, target_poses};
use rayon::prelude::*;

/// Tasks of the 400 that `plan` finds feasible with the default settings.
const FEASIBLE_TASKS: usize = 367;

fn benchmark() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/external/workbenchmark")
}

/// Every task as (tier/name, spec text, ground-truth text), by tier and name.
fn tasks() -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    for tier in 1..=4 {
        let dir = benchmark().join(format!("benchmark_tasks/tier{tier}"));
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for f in files {
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            let truth = benchmark().join(format!("ground_truth/tier{tier}/{name}"));
            out.push((
                format!("tier{tier}/{name}"),
                std::fs::read_to_string(&f).unwrap(),
                std::fs::read_to_string(&truth).unwrap(),
            ));
        }
    }
    out
}

/// The lowest of the arm's joint frames from the elbow on over the run (m, base frame, table top
/// z = 0).
fn lowest_joint_z(robot: RobotModel, t: &Timeline) -> f64 {
    let mut lowest = f64::INFINITY;
    for row in &t.joints {
        let q = &row.position;
        let zs: Vec<f64> = match robot {
            RobotModel::Ur5 => {
                let q: [f64; 6] = q[..6].try_into().unwrap();
                ur5::fk_base_from_frames(&q)[2..]
                    .iter()
                    .map(|f| f.translation.z)
                    .collect()
            }
            RobotModel::Panda => {
                let q: [f64; 7] = q[..7].try_into().unwrap();
                panda::fk_base_from_joint_frames(&q)[2..]
                    .iter()
                    .map(|f| f.translation.z)
                    .collect()
            }
        };
        lowest = zs.into_iter().fold(lowest, f64::min);
    }
    lowest
}

/// How low the arm's joints may come: the UR5 keeps its links [`LINK_CLEARANCE_M`] above the
/// table; the Panda's shoulder sits at the table, its elbow above it.
fn min_link_z_m(robot: RobotModel) -> f64 {
    match robot {
        RobotModel::Ur5 => LINK_CLEARANCE_M - 1e-9,
        RobotModel::Panda => 0.0,
    }
}

/// Why a run of `spec` from its `truth` layout on `robot` is not a clean build, if it is not.
fn check_run(name: &str, spec_text: &str, truth: &str, robot: RobotModel) -> Option<String> {
    let spec = TargetSpec::from_yaml(spec_text, Catalog::embedded()).unwrap();
    let mut config = RunConfig::new(spec, spec_text.to_string(), name.to_string());
    config.robot = robot;
    config.render = false;
    config.initial = Some(initial_from_yaml(truth, name, &config.spec).unwrap());
    let sim = match simulate(&config) {
        Ok(sim) => sim,
        Err(e) => return Some(format!("{name} {robot:?}: {e}")),
    };
    if sim.timeline.status != RunStatus::Done {
        return Some(format!("{name} {robot:?}: {}", sim.timeline.status));
    }
    let last = sim.timeline.frames.last()?;
    for (i, want) in target_poses(&config, &sim.layout).iter().enumerate() {
        let got = &last.bricks[i];
        let off = (got.base_from_body.translation.vector - want.translation.vector).norm();
        if got.attached != Attached::Assembly || off > 1e-9 {
            let brick = &config.spec.bricks[i].name;
            return Some(format!(
                "{name} {robot:?}: {brick} not seated ({off:.4} m off)"
            ));
        }
    }
    let lowest_tcp = sim
        .timeline
        .joints
        .iter()
        .map(|j| j.base_from_tcp.translation.z)
        .fold(f64::INFINITY, f64::min);
    if lowest_tcp < 0.0 {
        return Some(format!(
            "{name} {robot:?}: the TCP goes {:.3} m under the table",
            -lowest_tcp
        ));
    }
    let lowest = lowest_joint_z(robot, &sim.timeline);
    if lowest < min_link_z_m(robot) {
        return Some(format!(
            "{name} {robot:?}: an arm joint comes down to {lowest:.3} m above the table"
        ));
    }
    None
}

#[test]
fn every_feasible_benchmark_task_is_built_from_its_initial_layout_by_both_robots() {
    let feasible: Vec<_> = tasks()
        .into_par_iter()
        .filter(|(_, text, _)| {
            let spec = TargetSpec::from_yaml(text, Catalog::embedded()).unwrap();
            plan(&spec, &PlanConfig::default()).is_feasible()
        })
        .collect();
    assert_eq!(feasible.len(), FEASIBLE_TASKS);
    let runs: Vec<_> = feasible
        .iter()
        .flat_map(|task| [(task, RobotModel::Ur5), (task, RobotModel::Panda)])
        .collect();
    let mut failures: Vec<String> = runs
        .par_iter()
        .filter_map(|((name, text, truth), robot)| check_run(name, text, truth, *robot))
        .collect();
    failures.sort();
    assert!(
        failures.is_empty(),
        "{} of {} runs not built:\n{}",
        failures.len(),
        runs.len(),
        failures.join("\n")
    );
    assert_eq!(runs.len(), 2 * FEASIBLE_TASKS);
}
