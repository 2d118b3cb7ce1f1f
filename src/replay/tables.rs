//! Replay's Parquet tables: `runs.parquet` (one row: the run's metrics), `steps.parquet` (one
//! row per executed step: outcome, evidence, errors, labels), `phases.parquet` (one row per
//! phase of every attempt), `bricks.parquet` (each target brick's final realized state),
//! `failures.parquet` (one row per label with its evidence) and, with `--evaluate`,
//! `evaluation.parquet` (each step's truth and label, each metric against the truth). Each column is described once, in
//! [`COLUMNS`]: the Arrow fields and the schema files `schemas/replay/*.json` (version
//! [`SCHEMA_VERSION`], checked against this list by the tests) come from it. Every row carries
//! the run id; each file is written whole or not at all ([`RowTable`]).

use std::path::{Path, PathBuf};

use arrow::datatypes::{DataType, Field, TimeUnit};
use nalgebra::Isometry3;

use crate::model::pose::to_position_xyzw;
use crate::output::OutputError;
use crate::output::rows::{Cell, RowTable};

use super::labels::Failure;
use super::run::Replay;

/// Version of the five tables' layout; bumped whenever a column changes.
pub const SCHEMA_VERSION: &str = "1";

/// A column's type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Str,
    Time,
    U32,
    F64,
    Bool,
}

/// One column: name, type, nullable, unit, description.
pub type Column = (&'static str, Kind, bool, &'static str, &'static str);

const RUN: Column = (
    "run_id",
    Kind::Str,
    false,
    "",
    "hex BLAKE3 of the recording (joins every table of a run)",
);

/// The tables: name, description, columns.
pub const COLUMNS: [(&str, &str, &[Column]); 6] = [
    ("runs", "one row per replayed run: its metrics", RUNS),
    ("steps", "one row per executed step", STEPS),
    (
        "phases",
        "one row per phase of every attempt of every step",
        PHASES,
    ),
    (
        "bricks",
        "one row per target brick: its final realized state",
        BRICKS,
    ),
    (
        "failures",
        "one row per failure label, with its evidence",
        FAILURES,
    ),
    (
        "evaluation",
        "replay --evaluate only: one row per step (truth and primary label) and per metric (replay and truth)",
        EVALUATION,
    ),
];

const EVALUATION: &[Column] = &[
    RUN,
    ("kind", Kind::Str, false, "", "step or metric"),
    (
        "step",
        Kind::U32,
        true,
        "",
        "the step (kind step; null for a metric)",
    ),
    (
        "name",
        Kind::Str,
        false,
        "",
        "the metric's name (kind metric; empty for a step)",
    ),
    (
        "truth_label",
        Kind::Str,
        false,
        "",
        "the label the ground truth expects (empty: a clean step)",
    ),
    (
        "predicted_label",
        Kind::Str,
        false,
        "",
        "replay's primary label (empty: none)",
    ),
    (
        "labels",
        Kind::Str,
        false,
        "",
        "every label replay gave the step, comma-separated",
    ),
    (
        "replay_value",
        Kind::F64,
        true,
        "",
        "replay's value of the metric",
    ),
    (
        "truth_value",
        Kind::F64,
        true,
        "",
        "the ground truth's value of the metric",
    ),
];

const RUNS: &[Column] = &[
    RUN,
    (
        "recording",
        Kind::Str,
        false,
        "",
        "the recording's path as given",
    ),
    (
        "robot",
        Kind::Str,
        false,
        "",
        "the pipeline's arm (ur5, panda)",
    ),
    (
        "tier",
        Kind::Str,
        false,
        "",
        "benchmark tier of the duplo metadata (empty when not recorded)",
    ),
    ("pipeline", Kind::Str, false, "", "the pipeline file used"),
    (
        "phase_source",
        Kind::Str,
        false,
        "",
        "events (from /assembly/event) or inferred (from the gripper and the TCP)",
    ),
    (
        "success",
        Kind::Bool,
        false,
        "",
        "every target brick placed and none off the main structure (reference definition)",
    ),
    (
        "execution_accuracy",
        Kind::F64,
        false,
        "",
        "fraction of the target's connections realized within replay.connection_* of the target's relative pose",
    ),
    (
        "planning_time_s",
        Kind::F64,
        false,
        "s",
        "PLAN and PERCEIVE phases: perception, reasoning and motion planning, no robot motion",
    ),
    (
        "manipulation_time_s",
        Kind::F64,
        false,
        "s",
        "first motion to the end of the last release",
    ),
    (
        "stability_violation_rate",
        Kind::F64,
        false,
        "",
        "fraction of the bricks in the assembly area not connected to the main structure",
    ),
    (
        "completion",
        Kind::F64,
        false,
        "",
        "placed / total by the benchmark's per-brick test (xy, dz, yaw)",
    ),
    (
        "benchmark_success",
        Kind::Bool,
        false,
        "",
        "completion 1 and the in-hand slip within replay.slip_xy_m and slip_yaw_deg",
    ),
    (
        "max_slip_m",
        Kind::F64,
        true,
        "m",
        "largest drift of a carried brick relative to the TCP (null: no whole view of one)",
    ),
    (
        "max_slip_deg",
        Kind::F64,
        true,
        "deg",
        "largest turn of a carried brick relative to the TCP",
    ),
    ("steps", Kind::U32, false, "", "executed steps"),
    (
        "steps_completed",
        Kind::U32,
        false,
        "",
        "steps that placed and released their brick",
    ),
    ("bricks", Kind::U32, false, "", "target bricks"),
    (
        "bricks_placed",
        Kind::U32,
        false,
        "",
        "target bricks placed by the benchmark's test",
    ),
    (
        "bricks_in_area",
        Kind::U32,
        false,
        "",
        "bricks seen in the assembly area at the end",
    ),
    (
        "bricks_off_structure",
        Kind::U32,
        false,
        "",
        "of those, not connected to the main structure",
    ),
    (
        "connections",
        Kind::U32,
        false,
        "",
        "the target's connections (brick on brick, bottom bricks on the plate)",
    ),
    (
        "accurate_connections",
        Kind::U32,
        false,
        "",
        "of those, realized accurately",
    ),
    (
        "order_matches_plan",
        Kind::Bool,
        false,
        "",
        "the assembly placements came in the planner's order",
    ),
    (
        "failures",
        Kind::U32,
        false,
        "",
        "failure labels (primary and secondary)",
    ),
    (
        "frames_recorded",
        Kind::U32,
        false,
        "",
        "RGB-D pairs in the recording",
    ),
    (
        "frames_perceived",
        Kind::U32,
        false,
        "",
        "of those, perceived (replay.frame_rate_hz)",
    ),
    (
        "tcp_tf_max_error_m",
        Kind::F64,
        true,
        "m",
        "largest distance between the TCP by kinematics and by /tf (null: no tool0 in /tf)",
    ),
    ("warnings", Kind::U32, false, "", "warnings replay printed"),
    ("start", Kind::Time, false, "ns", "first joint-state sample"),
    ("end", Kind::Time, false, "ns", "last joint-state sample"),
];

const STEPS: &[Column] = &[
    RUN,
    (
        "step",
        Kind::U32,
        false,
        "",
        "index in the executed plan, from 0",
    ),
    (
        "brick",
        Kind::Str,
        false,
        "",
        "the brick the events name, else the target the placed brick matched (empty: neither)",
    ),
    (
        "outcome",
        Kind::Str,
        false,
        "",
        "completed, grasp_failed, object_lost, timed_out or cut",
    ),
    (
        "attempts",
        Kind::U32,
        false,
        "",
        "grasp attempts (1 plus local retries)",
    ),
    (
        "start",
        Kind::Time,
        false,
        "ns",
        "the step's first transition",
    ),
    (
        "end",
        Kind::Time,
        false,
        "ns",
        "the next step's first transition, or the run's end",
    ),
    ("duration_s", Kind::F64, false, "s", "end - start"),
    (
        "in_assembly",
        Kind::Bool,
        false,
        "",
        "released in the assembly area (false: a staging move or no release)",
    ),
    (
        "grasp_offset_m",
        Kind::F64,
        true,
        "m",
        "TCP minus the grasped brick's perceived centre along the closing axis, at closure",
    ),
    (
        "grasp_height_m",
        Kind::F64,
        true,
        "m",
        "TCP above the grasped brick's perceived body centre, at closure",
    ),
    (
        "closed_opening_m",
        Kind::F64,
        true,
        "m",
        "opening the fingers closed to on the last attempt",
    ),
    (
        "narrowing_m",
        Kind::F64,
        true,
        "m",
        "how much the fingers narrowed while carrying",
    ),
    (
        "slip_m",
        Kind::F64,
        true,
        "m",
        "drift of the carried brick relative to the TCP",
    ),
    (
        "slip_deg",
        Kind::F64,
        true,
        "deg",
        "turn of the carried brick relative to the TCP",
    ),
    (
        "tilt_deg",
        Kind::F64,
        true,
        "deg",
        "tilt of the brick found where it was released",
    ),
    (
        "seat_gap_m",
        Kind::F64,
        true,
        "m",
        "its lowest bottom corner above its seat",
    ),
    (
        "target",
        Kind::Str,
        false,
        "",
        "the target it matched (empty: none)",
    ),
    (
        "xy_error_m",
        Kind::F64,
        true,
        "m",
        "horizontal error against that target (plate frame)",
    ),
    ("dz_m", Kind::F64, true, "m", "vertical error (body centre)"),
    (
        "yaw_error_deg",
        Kind::F64,
        true,
        "deg",
        "yaw error modulo the type's symmetry",
    ),
    (
        "primary_label",
        Kind::Str,
        false,
        "",
        "the step's primary failure label (empty: none)",
    ),
    (
        "labels",
        Kind::Str,
        false,
        "",
        "every label of the step, primary first, comma-separated",
    ),
    (
        "frames",
        Kind::U32,
        false,
        "",
        "frames perceived during the step",
    ),
];

const PHASES: &[Column] = &[
    RUN,
    ("step", Kind::U32, false, "", "index in the executed plan"),
    (
        "attempt",
        Kind::U32,
        false,
        "",
        "1 plus the retries before it",
    ),
    (
        "phase",
        Kind::Str,
        false,
        "",
        "state machine state (PLAN, PERCEIVE, PREGRASP, ...)",
    ),
    ("result", Kind::Str, false, "", "ok, retry or failed"),
    (
        "start",
        Kind::Time,
        false,
        "ns",
        "transition into the phase",
    ),
    ("end", Kind::Time, false, "ns", "the next transition"),
    ("duration_s", Kind::F64, false, "s", "end - start"),
    ("source", Kind::Str, false, "", "events or inferred"),
];

const BRICKS: &[Column] = &[
    RUN,
    ("brick", Kind::Str, false, "", "target brick name"),
    ("type", Kind::Str, false, "", "catalog type of the target"),
    ("color", Kind::Str, false, "", "colour name"),
    (
        "matched",
        Kind::Bool,
        false,
        "",
        "a realized brick was paired with it",
    ),
    (
        "placed",
        Kind::Bool,
        false,
        "",
        "the benchmark's per-brick test",
    ),
    ("connected", Kind::Bool, false, "", "on the main structure"),
    (
        "xy_error_m",
        Kind::F64,
        true,
        "m",
        "horizontal error against the target",
    ),
    ("dz_m", Kind::F64, true, "m", "vertical error"),
    (
        "yaw_error_deg",
        Kind::F64,
        true,
        "deg",
        "yaw error modulo the type's symmetry",
    ),
    ("tilt_deg", Kind::F64, true, "deg", "tilt"),
    (
        "seat_gap_m",
        Kind::F64,
        true,
        "m",
        "lowest bottom corner above its seat",
    ),
    (
        "plate_x",
        Kind::F64,
        true,
        "m",
        "realized body centre, assembly_plate frame",
    ),
    ("plate_y", Kind::F64, true, "m", ""),
    ("plate_z", Kind::F64, true, "m", ""),
    (
        "plate_qx",
        Kind::F64,
        true,
        "",
        "realized orientation (unit quaternion), assembly_plate frame",
    ),
    ("plate_qy", Kind::F64, true, "", ""),
    ("plate_qz", Kind::F64, true, "", ""),
    ("plate_qw", Kind::F64, true, "", ""),
];

const FAILURES: &[Column] = &[
    RUN,
    ("step", Kind::U32, false, "", "index in the executed plan"),
    (
        "brick",
        Kind::Str,
        false,
        "",
        "the step's brick, or the brick the label is about (stability_violation)",
    ),
    (
        "label",
        Kind::Str,
        false,
        "",
        "small_part_tilt, off_center_closure, inaccurate_stack, high_grasp_point, grasp_slip, missed_grasp, incomplete_insertion, press_instability, stability_violation, perception_error, infeasible_step, timeout or unknown",
    ),
    (
        "primary",
        Kind::Bool,
        false,
        "",
        "the step's primary label (first in the cause order)",
    ),
    ("value", Kind::F64, true, "unit", "the measured value"),
    (
        "threshold",
        Kind::F64,
        true,
        "unit",
        "the threshold it crossed (the pipeline file's replay.*)",
    ),
    (
        "unit",
        Kind::Str,
        false,
        "",
        "unit of value and threshold (mm, deg, s, bricks)",
    ),
    (
        "evidence_time",
        Kind::Time,
        false,
        "ns",
        "when the evidence was measured",
    ),
    ("evidence", Kind::Str, false, "", "the evidence in words"),
];

fn field(c: &Column) -> Field {
    let dt = match c.1 {
        Kind::Str => DataType::Utf8,
        Kind::Time => DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())),
        Kind::U32 => DataType::UInt32,
        Kind::F64 => DataType::Float64,
        Kind::Bool => DataType::Boolean,
    };
    Field::new(c.0, dt, c.2)
}

fn kind_name(k: Kind) -> &'static str {
    match k {
        Kind::Str => "utf8",
        Kind::Time => "timestamp[ns, UTC]",
        Kind::U32 => "uint32",
        Kind::F64 => "double",
        Kind::Bool => "bool",
    }
}

/// The schema file of table `name` as JSON text (what `schemas/replay/NAME.json` holds).
pub fn schema_json(name: &str) -> Option<String> {
    let (_, description, columns) = COLUMNS.iter().find(|(n, _, _)| *n == name)?;
    let columns: Vec<serde_json::Value> = columns
        .iter()
        .map(|c| {
            serde_json::json!({
                "name": c.0,
                "type": kind_name(c.1),
                "nullable": c.2,
                "unit": c.3,
                "description": c.4,
            })
        })
        .collect();
    let doc = serde_json::json!({
        "table": name,
        "schema_version": SCHEMA_VERSION,
        "written_by": "duplo-batch replay",
        "description": description,
        "columns": columns,
    });
    serde_json::to_string_pretty(&doc).ok().map(|s| s + "\n")
}

/// Where a run's tables go.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Layout {
    /// `DIR/NAME.parquet`, every column (`replay`).
    #[default]
    Flat,
    /// `DIR/NAME/robot=R/tier=T/RUN_ID.parquet` (a batch's hive partitions), without the
    /// `robot` and `tier` columns: the path holds them, as pyarrow, polars and DuckDB read
    /// partitions. A run naming no tier goes to `tier=__HIVE_DEFAULT_PARTITION__` (null to
    /// those readers).
    Partitioned,
}

/// The hive partition columns of [`Layout::Partitioned`].
pub const PARTITION_COLUMNS: [&str; 2] = ["robot", "tier"];

/// The partition value of a run naming no tier.
pub const NO_PARTITION: &str = "__HIVE_DEFAULT_PARTITION__";

/// The path of table `name` of the run `facts` under `dir` in `layout`.
pub fn table_path(dir: &Path, layout: Layout, facts: &RunFacts<'_>, name: &str) -> PathBuf {
    match layout {
        Layout::Flat => dir.join(format!("{name}.parquet")),
        Layout::Partitioned => {
            let value = |v: &str| {
                if v.is_empty() {
                    NO_PARTITION.to_string()
                } else {
                    v.to_string()
                }
            };
            dir.join(name)
                .join(format!("robot={}", value(facts.robot)))
                .join(format!("tier={}", value(facts.tier)))
                .join(format!("{}.parquet", facts.run_id))
        }
    }
}

fn create(
    dir: &Path,
    layout: Layout,
    facts: &RunFacts<'_>,
    name: &str,
) -> Result<RowTable, OutputError> {
    let columns = COLUMNS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map_or(&[][..], |(_, _, c)| *c);
    let path = table_path(dir, layout, facts, name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| OutputError::io(parent, "cannot create the output folder", e))?;
    }
    let omit: &[&str] = match layout {
        Layout::Flat => &[],
        Layout::Partitioned => &PARTITION_COLUMNS,
    };
    RowTable::create_omitting(
        &path,
        columns.iter().map(field).collect(),
        omit,
        facts.run_id,
        name,
        SCHEMA_VERSION,
    )
}

/// What a run's tables say besides the replay itself.
pub struct RunFacts<'a> {
    pub run_id: &'a str,
    pub recording: &'a str,
    pub robot: &'a str,
    pub tier: &'a str,
    pub pipeline: &'a str,
}

/// Writes the evaluation table of `facts`' run into `dir` in `layout` (replay `--evaluate`).
pub fn write_evaluation(
    dir: &Path,
    layout: Layout,
    facts: &RunFacts<'_>,
    e: &super::evaluate::Evaluation,
) -> Result<u64, OutputError> {
    let run_id = facts.run_id;
    let mut table = create(dir, layout, facts, "evaluation")?;
    for s in &e.steps {
        table.push(&[
            Cell::Str(run_id),
            Cell::Str("step"),
            Cell::U32Opt(Some(s.step as u32)),
            Cell::Str(""),
            Cell::Str(s.truth.unwrap_or("")),
            Cell::Str(s.predicted.unwrap_or("")),
            Cell::Text(s.all.join(",")),
            Cell::F64(None),
            Cell::F64(None),
        ])?;
    }
    for m in &e.metrics {
        table.push(&[
            Cell::Str(run_id),
            Cell::Str("metric"),
            Cell::U32Opt(None),
            Cell::Str(m.name),
            Cell::Str(""),
            Cell::Str(""),
            Cell::Str(""),
            Cell::F64(Some(m.replay)),
            Cell::F64(Some(m.truth)),
        ])?;
    }
    table.finish()
}

/// Rows written per table (runs, steps, phases, bricks, failures).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rows {
    pub runs: u64,
    pub steps: u64,
    pub phases: u64,
    pub bricks: u64,
    pub failures: u64,
}

/// Writes the five tables of `replay` into `dir` (created) in `layout`. Each file is whole or
/// absent.
pub fn write(
    dir: &Path,
    layout: Layout,
    facts: &RunFacts<'_>,
    replay: &Replay,
) -> Result<Rows, OutputError> {
    let id = facts.run_id;
    let mut runs = create(dir, layout, facts, "runs")?;
    runs.push(&run_row(facts, replay))?;
    let mut steps = create(dir, layout, facts, "steps")?;
    for row in step_rows(id, replay) {
        steps.push(&row)?;
    }
    let mut phases = create(dir, layout, facts, "phases")?;
    let source = replay.timeline.source.name();
    for p in replay.timeline.phases() {
        phases.push(&[
            Cell::Str(id),
            Cell::U32(p.step as u32),
            Cell::U32(p.attempt),
            Cell::Str(p.state.name()),
            Cell::Str(p.result.name()),
            Cell::Time(p.start_ns),
            Cell::Time(p.end_ns),
            Cell::F64(Some(p.seconds())),
            Cell::Str(source),
        ])?;
    }
    let mut bricks = create(dir, layout, facts, "bricks")?;
    for b in &replay.structural.bricks {
        let e = b.error.as_ref();
        let mut row = vec![
            Cell::Str(id),
            Cell::Str(&b.name),
            Cell::Str(&b.brick_type),
            Cell::Str(&b.color),
            Cell::Bool(b.realized.is_some()),
            Cell::Bool(b.placed),
            Cell::Bool(b.connected),
            Cell::F64(e.map(|e| e.xy_m)),
            Cell::F64(e.map(|e| e.dz_m)),
            Cell::F64(e.map(|e| e.yaw_deg)),
            Cell::F64(e.map(|e| e.tilt_deg)),
            Cell::F64(e.map(|e| e.seat_gap_m)),
        ];
        row.extend(pose_cells(b.realized.as_ref().map(|r| &r.pose)));
        bricks.push(&row)?;
    }
    let mut failures = create(dir, layout, facts, "failures")?;
    for f in &replay.failures {
        failures.push(&failure_row(id, f))?;
    }
    Ok(Rows {
        runs: runs.finish()?,
        steps: steps.finish()?,
        phases: phases.finish()?,
        bricks: bricks.finish()?,
        failures: failures.finish()?,
    })
}

fn pose_cells(pose: Option<&Isometry3<f64>>) -> Vec<Cell<'static>> {
    match pose {
        Some(p) => {
            let (t, q) = to_position_xyzw(p);
            t.iter().chain(&q).map(|v| Cell::F64(Some(*v))).collect()
        }
        None => (0..7).map(|_| Cell::F64(None)).collect(),
    }
}

fn run_row<'a>(facts: &'a RunFacts<'a>, r: &'a Replay) -> Vec<Cell<'a>> {
    let m = &r.metrics;
    let completed = r
        .steps
        .iter()
        .filter(|s| s.end == super::phases::StepEnd::Completed)
        .count();
    let placed = r.structural.bricks.iter().filter(|b| b.placed).count();
    let start = r.timeline.transitions.first().map_or(0, |t| t.t_ns);
    vec![
        Cell::Str(facts.run_id),
        Cell::Str(facts.recording),
        Cell::Str(facts.robot),
        Cell::Str(facts.tier),
        Cell::Str(facts.pipeline),
        Cell::Str(r.timeline.source.name()),
        Cell::Bool(m.success),
        Cell::F64(Some(m.execution_accuracy)),
        Cell::F64(Some(m.planning_time_s)),
        Cell::F64(Some(m.manipulation_time_s)),
        Cell::F64(Some(m.stability_violation_rate)),
        Cell::F64(Some(m.completion)),
        Cell::Bool(m.benchmark_success),
        Cell::F64(m.max_slip_m),
        Cell::F64(m.max_slip_deg),
        Cell::U32(r.steps.len() as u32),
        Cell::U32(completed as u32),
        Cell::U32(r.structural.bricks.len() as u32),
        Cell::U32(placed as u32),
        Cell::U32(m.bricks_in_area as u32),
        Cell::U32(m.bricks_off_structure as u32),
        Cell::U32(m.connections as u32),
        Cell::U32(m.accurate_connections as u32),
        Cell::Bool(r.order_matches_plan()),
        Cell::U32(r.failures.len() as u32),
        Cell::U32(r.frames_recorded as u32),
        Cell::U32(r.frames_perceived as u32),
        Cell::F64(r.tf_max_error_m),
        Cell::U32(r.warnings.len() as u32),
        Cell::Time(start),
        Cell::Time(r.timeline.end_ns),
    ]
}

fn step_rows<'a>(id: &'a str, r: &'a Replay) -> Vec<Vec<Cell<'a>>> {
    r.steps
        .iter()
        .map(|s| {
            let grasp = s.grasps.iter().rev().find(|g| !g.empty).or(s.grasps.last());
            let place = s.place.as_ref();
            let error = place.and_then(|p| p.error.as_ref());
            let target = place
                .and_then(|p| p.target)
                .map_or("", |t| r.spec.bricks[t].name.as_str());
            let labels = r.step_labels(s.step);
            vec![
                Cell::Str(id),
                Cell::U32(s.step as u32),
                Cell::Str(&s.brick),
                Cell::Str(s.end.name()),
                Cell::U32(s.attempts),
                Cell::Time(s.start_ns),
                Cell::Time(s.end_ns),
                Cell::F64(Some((s.end_ns - s.start_ns) as f64 / 1e9)),
                Cell::Bool(place.is_some_and(|p| p.in_assembly)),
                Cell::F64(grasp.and_then(|g| g.offset_m)),
                Cell::F64(grasp.and_then(|g| g.height_m)),
                Cell::F64(grasp.map(|g| g.closed_m)),
                Cell::F64(s.carry.as_ref().map(|c| c.narrowing_m)),
                Cell::F64(s.carry.as_ref().and_then(|c| c.drift_m)),
                Cell::F64(s.carry.as_ref().and_then(|c| c.turn_deg)),
                Cell::F64(place.and_then(|p| p.tilt_deg)),
                Cell::F64(place.and_then(|p| p.seat_gap_m)),
                Cell::Str(target),
                Cell::F64(error.map(|e| e.xy_m)),
                Cell::F64(error.map(|e| e.dz_m)),
                Cell::F64(error.map(|e| e.yaw_deg)),
                Cell::Str(labels.first().map_or("", |l| l.name())),
                Cell::Text(
                    labels
                        .iter()
                        .map(|l| l.name())
                        .collect::<Vec<_>>()
                        .join(","),
                ),
                Cell::U32(s.frames as u32),
            ]
        })
        .collect()
}

fn failure_row<'a>(id: &'a str, f: &'a Failure) -> Vec<Cell<'a>> {
    vec![
        Cell::Str(id),
        Cell::U32(f.step as u32),
        Cell::Str(&f.brick),
        Cell::Str(f.label.name()),
        Cell::Bool(f.primary),
        Cell::F64(f.value),
        Cell::F64(f.threshold),
        Cell::Str(f.unit),
        Cell::Time(f.t_ns),
        Cell::Str(&f.evidence),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed schema files are what [`COLUMNS`] says (`DUPLO_WRITE_SCHEMAS=1` rewrites
    /// them after a change of the columns).
    #[test]
    fn the_schema_files_match_the_columns() {
        for (name, _, _) in COLUMNS {
            let want = schema_json(name).unwrap();
            let path = format!("{}/schemas/replay/{name}.json", env!("CARGO_MANIFEST_DIR"));
            if std::env::var_os("DUPLO_WRITE_SCHEMAS").is_some() {
                std::fs::write(&path, &want).unwrap();
            }
            let have = std::fs::read_to_string(&path).unwrap_or_default();
            assert_eq!(
                have, want,
                "{path} is stale: rerun with DUPLO_WRITE_SCHEMAS=1"
            );
        }
    }

    #[test]
    fn every_column_name_is_unique_within_its_table() {
        for (name, _, columns) in COLUMNS {
            let mut names: Vec<&str> = columns.iter().map(|c| c.0).collect();
            names.sort_unstable();
            let before = names.len();
            names.dedup();
            assert_eq!(names.len(), before, "{name}");
        }
    }
}
