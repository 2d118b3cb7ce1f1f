//! The executed plan: the planner's steps as pick-and-place actions on concrete poses.
//!
//! A plain step is one action (pick the brick from the pick plate, place it at its target).
//! A step that places a subassembly becomes one action per unit brick that builds the unit on
//! the pick plate's staging area (on its studs, in the plan's build order), then one action
//! that carries the whole unit by the planned brick to the structure. Faults and
//! `/assembly/event` steps count actions, so `--fault MODE@STEP` names an index in this list.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::model::pose::yaw_pose;
use crate::model::{SpecBrick, TargetSpec};
use crate::plan::PlanReport;
use crate::plan::report::StepReport;

use super::layout::Layout;

/// Where an action leaves the bricks it carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Destination {
    Assembly,
    Staging,
}

/// One pick-and-place cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct Action {
    /// Spec index of the brick the fingers close on.
    pub grasped: usize,
    /// Every brick that moves (the grasped one first).
    pub carried: Vec<usize>,
    /// Where each carried brick ends (body centre in `base`), in the order of `carried`.
    pub targets: Vec<Isometry3<f64>>,
    pub destination: Destination,
    /// The grasp point in the grasped brick's body frame.
    pub grasp_in_body: Vector3<f64>,
    /// The closing axis in the grasped brick's body frame (unit, horizontal).
    pub closing_in_body: Vector3<f64>,
    /// Width of the brick across the fingers (m).
    pub width_m: f64,
}

/// Target body pose of a spec brick in `base`.
pub fn target_pose(spec: &TargetSpec, layout: &Layout, brick: &SpecBrick) -> Isometry3<f64> {
    let [x, y, z] = spec.brick_position_m(brick);
    layout.base_from_assembly_plate
        * yaw_pose(
            [x, y, z + brick.height_m / 2.0],
            f64::from(brick.yaw_deg).to_radians(),
        )
}

/// A grasp across the brick's narrower side, at its centre (for staging moves).
fn centre_grasp(brick: &SpecBrick, pitch_m: f64) -> (Vector3<f64>, Vector3<f64>, f64) {
    let [nx, ny] = brick.studs;
    if nx < ny {
        (Vector3::zeros(), Vector3::x(), nx as f64 * pitch_m)
    } else {
        (Vector3::zeros(), Vector3::y(), ny as f64 * pitch_m)
    }
}

/// The planned grasp in the brick's body frame.
fn planned_grasp(
    step: &StepReport,
    target: &Isometry3<f64>,
    layout: &Layout,
) -> (Vector3<f64>, Vector3<f64>, f64) {
    let [x, y, z] = step.grasp.point;
    let point = layout.base_from_assembly_plate * Point3::new(x, y, z);
    let in_body = target.inverse() * point;
    let axis_plate = if step.grasp.closing_axis == crate::plan::Axis::X {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let axis_base = layout.base_from_assembly_plate.rotation * axis_plate;
    let axis_body = target.rotation.inverse() * axis_base;
    (in_body.coords, axis_body, step.grasp.opening_m)
}

/// Body poses of a unit's bricks built on the staging area, in spec order of `unit`.
fn staging_poses(spec: &TargetSpec, layout: &Layout, unit: &[usize]) -> Vec<Isometry3<f64>> {
    let p = spec.stud_pitch_m;
    let lo = [0, 1].map(|a| {
        unit.iter()
            .map(|&i| spec.bricks[i].footprint.min[a])
            .min()
            .unwrap_or(0)
    });
    let low_layer = unit
        .iter()
        .map(|&i| spec.bricks[i].layer)
        .min()
        .unwrap_or(0);
    unit.iter()
        .map(|&i| {
            let b = &spec.bricks[i];
            let cell = [0, 1].map(|a| b.footprint.min[a] - lo[a] + layout.staging_min_cell[a]);
            let centre = [0, 1].map(|a| {
                layout.pick_grid.grid_origin_m[a]
                    + (cell[a] as f64 + b.footprint.size[a] as f64 / 2.0) * p
            });
            let z = (b.layer - low_layer) as f64 * spec.layer_height_m + b.height_m / 2.0;
            layout.base_from_pick_plate
                * yaw_pose([centre[0], centre[1], z], f64::from(b.yaw_deg).to_radians())
        })
        .collect()
}

/// The unit's bricks in the report, as spec indices (build order).
fn unit_indices(spec: &TargetSpec, names: &[String]) -> Vec<usize> {
    names
        .iter()
        .filter_map(|n| spec.bricks.iter().position(|b| &b.name == n))
        .collect()
}

/// The subassemblies of a plan, as spec indices.
pub fn plan_units(spec: &TargetSpec, report: &PlanReport) -> Vec<Vec<usize>> {
    report
        .steps
        .iter()
        .filter_map(|s| s.subassembly.as_ref().map(|u| unit_indices(spec, u)))
        .collect()
}

/// The executed plan of a feasible report.
pub fn actions_from_plan(spec: &TargetSpec, report: &PlanReport, layout: &Layout) -> Vec<Action> {
    let index = |name: &str| spec.bricks.iter().position(|b| b.name == name).unwrap_or(0);
    let mut out = Vec::new();
    for step in &report.steps {
        let grasped = index(&step.brick);
        let unit = step
            .subassembly
            .as_ref()
            .map(|u| unit_indices(spec, u))
            .unwrap_or_else(|| vec![grasped]);
        if unit.len() > 1 {
            for (&i, staged) in unit.iter().zip(staging_poses(spec, layout, &unit)) {
                let (grasp_in_body, closing_in_body, width_m) =
                    centre_grasp(&spec.bricks[i], spec.stud_pitch_m);
                out.push(Action {
                    grasped: i,
                    carried: vec![i],
                    targets: vec![staged],
                    destination: Destination::Staging,
                    grasp_in_body,
                    closing_in_body,
                    width_m,
                });
            }
        }
        let mut carried = vec![grasped];
        carried.extend(unit.iter().copied().filter(|&i| i != grasped));
        let targets: Vec<_> = carried
            .iter()
            .map(|&i| target_pose(spec, layout, &spec.bricks[i]))
            .collect();
        let (grasp_in_body, closing_in_body, width_m) = planned_grasp(step, &targets[0], layout);
        out.push(Action {
            grasped,
            carried,
            targets,
            destination: Destination::Assembly,
            grasp_in_body,
            closing_in_body,
            width_m,
        });
    }
    out
}
