//! The plan as its users read it: brick names, types, colours, metres in the `assembly_plate`
//! frame. Serialises to the JSON contract documented in the README (and to YAML); renders the
//! text form of `duplo-batch plan`.

use serde::Serialize;

use crate::model::TargetSpec;

use super::{Axis, Grasp, Outcome, Rejection, Rule, Side, Status};

/// A plan with names and metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanReport {
    /// The planner's verdict (serialised `feasible`, `infeasible` or `limit_reached`).
    pub status: Status,
    pub bricks: usize,
    /// Steps that place a subassembly.
    pub units: usize,
    pub steps: Vec<StepReport>,
    pub rejections: Vec<RejectionReport>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub reasons: Vec<RejectionReport>,
    /// For an infeasible structure: the bricks left where no step was possible.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stuck: Vec<String>,
    pub search: SearchReport,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepReport {
    pub step: usize,
    /// The brick placed, or for a unit the brick grasped.
    pub brick: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub color: String,
    pub layer: u32,
    /// All bricks of a unit (the grasped one included) in their build order.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub subassembly: Option<Vec<String>>,
    pub grasp: GraspReport,
    /// Where the press acts: the footprint centre on top of the brick (metres).
    pub press_point: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspReport {
    /// Which pair of sides the fingers close on (`long` or `short`).
    pub side: Side,
    /// The axis the fingers close along, in the plate frame (`x` or `y`).
    pub closing_axis: Axis,
    /// Finger offset along the side from the footprint's corner, in studs.
    pub offset_studs: i32,
    /// Between the fingers, at the brick's body centre (metres).
    pub point: [f64; 3],
    /// Distance between the fingers when closed on the brick (metres).
    pub opening_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RejectionReport {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<usize>,
    pub brick: String,
    pub rule: u32,
    pub rule_name: &'static str,
    pub blocked_by: Vec<String>,
    pub detail: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchReport {
    pub states: u64,
    pub failed_states: usize,
}

fn round(v: f64) -> f64 {
    let r = (v * 1e5).round() / 1e5;
    if r == 0.0 { 0.0 } else { r }
}

fn point3(spec: &TargetSpec, doubled: [i64; 2], z: f64) -> [f64; 3] {
    let [x, y] = spec.doubled_to_m(doubled);
    [round(x), round(y), round(z)]
}

impl PlanReport {
    pub fn new(spec: &TargetSpec, outcome: &Outcome) -> PlanReport {
        let name = |i: usize| spec.bricks[i].name.clone();
        let steps = outcome
            .steps
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let b = &spec.bricks[s.brick];
                let bottom = spec.layer_bottom_m(s.layer);
                StepReport {
                    step: k,
                    brick: b.name.clone(),
                    type_name: b.type_name.clone(),
                    color: b.color.clone(),
                    layer: s.layer,
                    subassembly: (!s.subassembly.is_empty())
                        .then(|| s.subassembly.iter().map(|&i| name(i)).collect()),
                    grasp: grasp_report(spec, &s.grasp, bottom + b.height_m / 2.0),
                    press_point: point3(spec, s.press_point_doubled, bottom + b.height_m),
                }
            })
            .collect();
        let rejection = |r: &Rejection| rejection_report(spec, r);
        PlanReport {
            status: outcome.status,
            bricks: spec.bricks.len(),
            units: outcome.units(),
            steps,
            rejections: outcome.rejections.iter().map(rejection).collect(),
            reasons: outcome.reasons.iter().map(rejection).collect(),
            stuck: outcome.stuck.iter().map(|&i| name(i)).collect(),
            search: SearchReport {
                states: outcome.states_explored,
                failed_states: outcome.failed_states,
            },
        }
    }

    pub fn is_feasible(&self) -> bool {
        self.status == Status::Feasible
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a plan report serialises")
    }

    pub fn to_yaml(&self) -> String {
        serde_saphyr::to_string(self).expect("a plan report serialises")
    }

    /// The text form: the order, one step a line, then the rejections (or reasons).
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        out.push_str(&format!(
            "{}: {} bricks in {} steps ({} with a subassembly); {} search states\n",
            self.status,
            self.bricks,
            self.steps.len(),
            self.units,
            self.search.states
        ));
        for s in &self.steps {
            out.push_str(&step_line(s));
        }
        if !self.rejections.is_empty() {
            out.push_str("rejected on the way:\n");
            for r in &self.rejections {
                out.push_str(&format!("  {}\n", rejection_line(r)));
            }
        }
        if !self.reasons.is_empty() {
            out.push_str(&format!(
                "no brick can be taken out of {{{}}}:\n",
                self.stuck.join(", ")
            ));
            for r in &self.reasons {
                out.push_str(&format!("  {}\n", rejection_line(r)));
            }
        }
        out
    }
}

fn step_line(s: &StepReport) -> String {
    let what = match &s.subassembly {
        Some(unit) => format!("{} (unit {})", s.brick, unit.join(" + ")),
        None => s.brick.clone(),
    };
    let g = &s.grasp;
    format!(
        "{:>3}. {what:<16} {:<10} {:<7} layer {}  grasp {} sides closing {} at ({:.3}, {:.3}, {:.4})  press ({:.3}, {:.3}, {:.4})\n",
        s.step + 1,
        s.type_name,
        s.color,
        s.layer,
        g.side,
        g.closing_axis,
        g.point[0],
        g.point[1],
        g.point[2],
        s.press_point[0],
        s.press_point[1],
        s.press_point[2],
    )
}

fn rejection_line(r: &RejectionReport) -> String {
    match r.step {
        Some(step) => format!(
            "step {}: {}: rule {} ({}): {}",
            step + 1,
            r.brick,
            r.rule,
            r.rule_name,
            r.detail
        ),
        None => format!(
            "{}: rule {} ({}): {}",
            r.brick, r.rule, r.rule_name, r.detail
        ),
    }
}

fn grasp_report(spec: &TargetSpec, g: &Grasp, z: f64) -> GraspReport {
    GraspReport {
        side: g.side,
        closing_axis: g.closing_axis,
        offset_studs: g.offset,
        point: point3(spec, g.point_doubled, z),
        opening_m: round(g.opening_cells as f64 * spec.stud_pitch_m),
    }
}

fn rejection_report(spec: &TargetSpec, r: &Rejection) -> RejectionReport {
    let blocked_by: Vec<String> = r
        .blocked_by
        .iter()
        .map(|&i| spec.bricks[i].name.clone())
        .collect();
    let b = &spec.bricks[r.brick];
    let detail = match r.rule {
        Rule::Covered => format!("covered by {}", blocked_by.join(", ")),
        Rule::Grasp => format!(
            "every grasp has a finger blocked, by {}",
            blocked_by.join(", ")
        ),
        Rule::Support => format!(
            "nothing in layer {} below it to stand on",
            b.layer.saturating_sub(1)
        ),
        Rule::Stability => {
            let [x, y] = spec.doubled_to_m(b.footprint.centre_doubled());
            format!(
                "press point ({:.3}, {:.3}) is outside the hull of the footprints that carry it",
                x, y
            )
        }
        Rule::DeadEnd => "could be taken out, but no order goes on from there".to_string(),
    };
    RejectionReport {
        step: r.at_step,
        brick: b.name.clone(),
        rule: r.rule.number(),
        rule_name: r.rule.name(),
        blocked_by,
        detail,
    }
}
