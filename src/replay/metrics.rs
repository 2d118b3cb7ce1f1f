//! A run's metrics, with the reference definitions (Table 5.1 of the reference work) and the
//! reference benchmark code's per-brick test beside them:
//!
//! - **success**: every target brick placed (the per-brick test below) and none off the main
//!   structure;
//! - **execution accuracy**: the fraction of the target's connections (brick on brick, and a
//!   bottom-layer brick on the plate, which is a Duplo plate's connection too) whose realized
//!   relative pose matches the target's within `replay.connection_*`: a brick mounted with an
//!   offset or not fully pressed down is inaccurate;
//! - **planning time**: the PLAN and PERCEIVE phases (the robot still while it perceives,
//!   reasons and plans motions); **manipulation time**: from the first motion to the end of the
//!   last release;
//! - **stability violation rate**: the fraction of the bricks in the assembly area that are not
//!   connected to the main structure;
//! - the benchmark's **completion** (placed / total, placed when xy ≤ `placed_xy_m`, |dz| ≤
//!   `placed_dz_m`, yaw ≤ `placed_yaw_deg`) and **benchmark success** (completion 1 and the
//!   in-hand slip while carried within `slip_xy_m` and `slip_yaw_deg`).
//!
//! The same functions score the truth in `--evaluate`, so that both sides use one definition.

use crate::model::{Catalog, TargetSpec};
use crate::pipeline::ReplaySettings;

use super::realized::{self, Brick};

/// The final realized state of one target brick.
#[derive(Debug, Clone, PartialEq)]
pub struct FinalBrick {
    /// Spec index and name.
    pub target: usize,
    pub name: String,
    pub color: String,
    pub brick_type: String,
    /// The realized brick matched to it.
    pub realized: Option<Brick>,
    pub error: Option<realized::Error>,
    /// The benchmark's per-brick test.
    pub placed: bool,
    /// Connected to the plate through the main structure.
    pub connected: bool,
}

/// The run's metrics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Metrics {
    pub success: bool,
    pub execution_accuracy: f64,
    pub planning_time_s: f64,
    pub manipulation_time_s: f64,
    pub stability_violation_rate: f64,
    pub completion: f64,
    pub benchmark_success: bool,
    /// Largest in-hand drift (m) and turn (degrees) measured while carrying.
    pub max_slip_m: Option<f64>,
    pub max_slip_deg: Option<f64>,
    pub bricks_in_area: usize,
    pub bricks_off_structure: usize,
    pub connections: usize,
    pub accurate_connections: usize,
}

/// The structural part of the metrics, from the final realized bricks (plate frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Structural {
    pub bricks: Vec<FinalBrick>,
    pub success: bool,
    pub execution_accuracy: f64,
    pub stability_violation_rate: f64,
    pub completion: f64,
    pub bricks_in_area: usize,
    pub bricks_off_structure: usize,
    pub connections: usize,
    pub accurate_connections: usize,
}

/// Scores the final `realized` bricks against `spec`.
pub fn structural(
    realized: &[Brick],
    spec: &TargetSpec,
    catalog: &Catalog,
    settings: &ReplaySettings,
) -> Structural {
    let mut in_area: Vec<Brick> = realized
        .iter()
        .filter(|b| realized::in_assembly_area(b, spec))
        .cloned()
        .collect();
    let targets = realized::targets(spec);
    let mut pairs = realized::match_to_targets(&in_area, &targets, catalog, settings);
    // Bricks no view showed but a seated brick stands on: they are there (a brick does not sit
    // seated on nothing), and the studs of the seated brick above hold them where the target
    // puts them relative to it: a stack built off-centre carries its hidden bricks along.
    // Twice, for a hidden brick under a hidden brick.
    for _ in 0..2 {
        let hidden = hidden_supports(&in_area, &pairs, &targets, spec, catalog, settings);
        if hidden.is_empty() {
            break;
        }
        for (t, upper) in hidden {
            let above = &in_area[upper.1];
            let pose = realized::aligned_pose(above, &targets[upper.0], catalog)
                * targets[upper.0].pose.inverse()
                * targets[t].pose;
            in_area.push(Brick {
                name: format!("inferred {}", targets[t].name),
                pose,
                ..targets[t].clone()
            });
        }
        pairs = realized::match_to_targets(&in_area, &targets, catalog, settings);
    }
    let main = realized::main_structure(&in_area, spec, catalog);
    let bricks: Vec<FinalBrick> = targets
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let r = pairs[i].map(|k| &in_area[k]);
            let error = r.and_then(|r| realized::error(r, t, catalog));
            let placed = error
                .as_ref()
                .is_some_and(|e| settings.is_placed(e.xy_m, e.dz_m, e.yaw_deg));
            FinalBrick {
                target: i,
                name: t.name.clone(),
                color: t.color.clone(),
                brick_type: t.brick_type.clone(),
                realized: r.cloned(),
                error,
                placed,
                connected: pairs[i].is_some_and(|k| main[k]),
            }
        })
        .collect();
    let matched: Vec<Option<&Brick>> = pairs.iter().map(|p| p.map(|k| &in_area[k])).collect();
    let connections = realized::target_connections(spec);
    let accurate = connections
        .iter()
        .filter(|&&c| realized::connection_accurate(c, &matched, &targets, catalog, settings))
        .count();
    let off = main.iter().filter(|m| !**m).count();
    let placed = bricks.iter().filter(|b| b.placed).count();
    let completion = if bricks.is_empty() {
        0.0
    } else {
        placed as f64 / bricks.len() as f64
    };
    let rate = if in_area.is_empty() {
        0.0
    } else {
        off as f64 / in_area.len() as f64
    };
    Structural {
        success: placed == bricks.len() && off == 0,
        execution_accuracy: if connections.is_empty() {
            0.0
        } else {
            accurate as f64 / connections.len() as f64
        },
        stability_violation_rate: rate,
        completion,
        bricks_in_area: in_area.len(),
        bricks_off_structure: off,
        connections: connections.len(),
        accurate_connections: accurate,
        bricks,
    }
}

/// The unmatched targets that a matched, seated (seat gap within `replay.seat_gap_m`) target
/// brick of the layer above stands on, each with the first such brick above (its target index
/// and its index in `in_area`).
fn hidden_supports(
    in_area: &[Brick],
    pairs: &[Option<usize>],
    targets: &[Brick],
    spec: &TargetSpec,
    catalog: &Catalog,
    settings: &ReplaySettings,
) -> Vec<(usize, (usize, usize))> {
    realized::target_connections(spec)
        .into_iter()
        .filter_map(|(upper, lower)| {
            let lower = lower?;
            if pairs[lower].is_some() {
                return None;
            }
            let k = pairs[upper]?;
            let e = realized::error(&in_area[k], &targets[upper], catalog)?;
            let seated = e.seat_gap_m.abs() <= settings.seat_gap_m
                && e.tilt_deg <= settings.tilt_deg
                && settings.is_placed(e.xy_m, e.dz_m, e.yaw_deg);
            seated.then_some((lower, (upper, k)))
        })
        .fold(Vec::new(), |mut v, (t, above)| {
            if !v.iter().any(|(u, _)| *u == t) {
                v.push((t, above));
            }
            v
        })
}

impl Metrics {
    /// The run's metrics from its structural score, its times and the largest in-hand slip.
    pub fn new(
        s: &Structural,
        planning_time_s: f64,
        manipulation_time_s: f64,
        slip: (Option<f64>, Option<f64>),
        settings: &ReplaySettings,
    ) -> Metrics {
        let slip_ok = slip.0.is_none_or(|m| m <= settings.slip_xy_m)
            && slip.1.is_none_or(|d| d <= settings.slip_yaw_deg);
        Metrics {
            success: s.success,
            execution_accuracy: s.execution_accuracy,
            planning_time_s,
            manipulation_time_s,
            stability_violation_rate: s.stability_violation_rate,
            completion: s.completion,
            benchmark_success: s.completion >= 1.0 && slip_ok,
            max_slip_m: slip.0,
            max_slip_deg: slip.1,
            bricks_in_area: s.bricks_in_area,
            bricks_off_structure: s.bricks_off_structure,
            connections: s.connections,
            accurate_connections: s.accurate_connections,
        }
    }
}
