//! The assembly planner: Assembly-by-Disassembly (ABD) over the voxel structure, with grasp
//! reachability and press stability. It owns the rules (candidates top-down, finger
//! clearance, support, press point in the hull, subassemblies), the search, and the plan's
//! report (text, JSON, YAML). Hand-written: no crate plans Duplo assemblies.
//!
//! The rules, as the contract:
//! 1. Candidates: bricks with no brick of the state over their footprint in a higher layer,
//!    scanned from the highest layer down, ties by name.
//! 2. Grasp reachability: a pair of opposing fingers on the long sides (both pairs for a
//!    square brick), `finger_width` cells along the side and `finger_depth` cells outward, in
//!    the brick's layer and every layer above, free of every other brick of the state.
//! 3. Support: off the plate, a brick is placed only onto a brick of the layer below.
//! 4. Press stability: the press point (footprint centre) lies inside or on the convex hull of
//!    the plate-layer footprints of what is already built.
//! 5. Subassemblies: where no single brick works, a stud-connected unit of at most `max_unit`
//!    bricks, carried by one of its bricks g and pressed on as one step; it is planned on its
//!    own lowest layer, brick by brick (no unit inside a unit), and built on the pick plate.
//! 6. Backtracking; with nothing left to try, the structure is infeasible.

mod bitset;
pub mod folder;
pub mod generate;
pub mod geometry;
mod problem;
pub mod report;
mod search;

pub use problem::{Axis, Grasp, Side, grasps_of};
pub use report::PlanReport;

use crate::model::{Structure, TargetSpec};
use problem::Problem;
use search::{Move, Search, Verdict};

/// Which grasps the planner may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GraspMode {
    /// Long-side grasps only.
    #[default]
    Long,
    /// Also short-side grasps where the brick's long side fits the gripper's opening.
    All,
}

/// Which footprints carry a press (rule 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stability {
    /// The hull of the plate-layer footprints.
    #[default]
    GroundHull,
    /// The hull of every footprint already built, projected onto the plate.
    FootprintHull,
    /// No press check.
    Off,
}

/// Planner options; `Default` is the contract's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanConfig {
    pub finger_width: u32,
    pub finger_depth: u32,
    pub max_unit: usize,
    pub grasps: GraspMode,
    /// Gripper opening for short-side grasps (metres).
    pub max_opening_m: f64,
    pub stability: Stability,
    /// Search states explored before giving up (the verdict is then `limit_reached`).
    pub max_states: u64,
}

impl Default for PlanConfig {
    fn default() -> Self {
        PlanConfig {
            finger_width: 2,
            finger_depth: 1,
            max_unit: 3,
            grasps: GraspMode::Long,
            max_opening_m: 0.085,
            stability: Stability::GroundHull,
            max_states: 5_000_000,
        }
    }
}

/// The rule a brick failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rule {
    /// Rule 1: another brick stands over it.
    Covered,
    /// Rule 2: no grasp has both fingers free.
    Grasp,
    /// Rule 3: nothing below it to stand on.
    Support,
    /// Rule 4: its press point is outside the hull.
    Stability,
    /// Rule 6: it could be taken out, but no order goes on from there.
    DeadEnd,
}

impl Rule {
    /// The rule's number in the contract.
    pub fn number(self) -> u32 {
        match self {
            Rule::Covered => 1,
            Rule::Grasp => 2,
            Rule::Support => 3,
            Rule::Stability => 4,
            Rule::DeadEnd => 6,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Rule::Covered => "covered",
            Rule::Grasp => "grasp",
            Rule::Support => "support",
            Rule::Stability => "stability",
            Rule::DeadEnd => "dead_end",
        }
    }
}

/// The planner's verdict: the stage contract that synth and the CLI read (never the report's
/// serialised text).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Feasible,
    Infeasible,
    /// The search met `max_states` first: no verdict.
    LimitReached,
}

impl Status {
    /// The name the JSON contract and the text form use.
    pub fn name(self) -> &'static str {
        match self {
            Status::Feasible => "feasible",
            Status::Infeasible => "infeasible",
            Status::LimitReached => "limit_reached",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One assembly step, by brick index.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The brick placed, or for a unit the brick grasped.
    pub brick: usize,
    /// For a unit: all its bricks in their build order (the grasped one included).
    pub subassembly: Vec<usize>,
    pub layer: u32,
    pub grasp: Grasp,
    /// Press point (the grasped brick's footprint centre) in half-cell units.
    pub press_point_doubled: [i64; 2],
}

impl Step {
    /// The bricks this step puts in place: the brick, or the unit's bricks in build order.
    pub fn placed(&self) -> &[usize] {
        if self.subassembly.is_empty() {
            std::slice::from_ref(&self.brick)
        } else {
            &self.subassembly
        }
    }
}

/// A brick that could not be taken at some point, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rejection {
    /// The assembly step being chosen when it was rejected (none for an infeasible verdict).
    pub at_step: Option<usize>,
    pub brick: usize,
    pub rule: Rule,
    /// The bricks in the way (rules 1 and 2).
    pub blocked_by: Vec<usize>,
}

/// What the planner found, by brick index.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub status: Status,
    /// The assembly order (empty unless feasible).
    pub steps: Vec<Step>,
    /// Bricks rejected along the way of the order found.
    pub rejections: Vec<Rejection>,
    /// For an infeasible structure: every brick left where the search got stuck, and why.
    pub reasons: Vec<Rejection>,
    /// Bricks left in that stuck state.
    pub stuck: Vec<usize>,
    pub states_explored: u64,
    pub failed_states: usize,
}

impl Outcome {
    pub fn is_feasible(&self) -> bool {
        self.status == Status::Feasible
    }

    /// Number of steps that place a subassembly.
    pub fn units(&self) -> usize {
        self.steps
            .iter()
            .filter(|s| !s.subassembly.is_empty())
            .count()
    }
}

/// Plan a target spec; the report carries names and metres.
pub fn plan(spec: &TargetSpec, config: &PlanConfig) -> PlanReport {
    let structure = spec.structure();
    let outcome = plan_structure(&structure, &name_ranks(spec), config, spec.stud_pitch_m);
    PlanReport::new(spec, &outcome)
}

/// Whether the planner would allow the executed step that placed `brick` onto the bricks
/// `present` (spec indices, `brick` among them): the reverse of that step, taking `brick` out of
/// that state, must pass rules 1–4 (nothing over it, a grasp with both fingers free, support, a
/// stable press). `None` when it would; the rule it breaks, with the bricks in the way, when the
/// planner would have refused the step.
pub fn check_placement(
    spec: &TargetSpec,
    config: &PlanConfig,
    present: &[usize],
    brick: usize,
) -> Option<Rejection> {
    let structure = spec.structure();
    if brick >= structure.len() {
        return None;
    }
    let problem = Problem::new(&structure, &name_ranks(spec), config, spec.stud_pitch_m);
    let mut universe: Vec<usize> = present
        .iter()
        .copied()
        .filter(|&b| b < structure.len())
        .collect();
    if !universe.contains(&brick) {
        universe.push(brick);
    }
    let mut search = Search::new(&problem, config, &universe, 1).with_base_layer(0);
    search.blocked(brick).map(|b| Rejection {
        at_step: None,
        brick,
        rule: b.rule,
        blocked_by: b.by,
    })
}

/// Rank of each brick's name (ties in the scan order are broken by name).
pub fn name_ranks(spec: &TargetSpec) -> Vec<usize> {
    let mut by_name: Vec<usize> = (0..spec.bricks.len()).collect();
    by_name.sort_by(|&a, &b| spec.bricks[a].name.cmp(&spec.bricks[b].name));
    let mut rank = vec![0; by_name.len()];
    for (r, &i) in by_name.iter().enumerate() {
        rank[i] = r;
    }
    rank
}

/// Plan a bare structure. `name_rank` breaks ties within a layer; `pitch_m` sizes the
/// gripper opening check.
pub fn plan_structure(
    structure: &Structure,
    name_rank: &[usize],
    config: &PlanConfig,
    pitch_m: f64,
) -> Outcome {
    let problem = Problem::new(structure, name_rank, config, pitch_m);
    let all: Vec<usize> = (0..structure.len()).collect();
    let mut search = Search::new(&problem, config, &all, config.max_unit.max(1));
    let verdict = search.run();
    let mut outcome = Outcome {
        status: match verdict {
            Verdict::Feasible => Status::Feasible,
            Verdict::Infeasible => Status::Infeasible,
            Verdict::LimitReached => Status::LimitReached,
        },
        steps: Vec::new(),
        rejections: Vec::new(),
        reasons: Vec::new(),
        stuck: Vec::new(),
        states_explored: search.states,
        failed_states: search.failed_states(),
    };
    if let Some(moves) = search.solution().map(<[Move]>::to_vec) {
        outcome.steps = assembly_steps(&problem, &moves);
        outcome.rejections = path_rejections(&mut search, &problem, &moves);
    } else if let Some(stuck) = search.stuck_state().cloned() {
        outcome.stuck = stuck.iter().collect();
        outcome.reasons = stuck_reasons(&mut search, &problem, &stuck);
    }
    outcome
}

fn assembly_steps(problem: &Problem, moves: &[Move]) -> Vec<Step> {
    moves
        .iter()
        .rev()
        .map(|m| {
            let (brick, candidate, subassembly) = match m {
                Move::Single { brick, candidate } => (*brick, *candidate, Vec::new()),
                Move::Unit {
                    grasped,
                    candidate,
                    build,
                } => (*grasped, *candidate, build.clone()),
            };
            let rel = &problem.bricks[brick];
            Step {
                brick,
                subassembly,
                layer: rel.layer,
                grasp: problem.candidates[candidate].grasp,
                press_point_doubled: rel.footprint.centre_doubled(),
            }
        })
        .collect()
}

/// Along the order found: every candidate scanned before the one taken, and why it was not.
fn path_rejections(search: &mut Search<'_>, problem: &Problem, moves: &[Move]) -> Vec<Rejection> {
    let total = moves.len();
    let mut out: Vec<Rejection> = Vec::new();
    search.replay(moves, |s, i, m| {
        let limit = match m {
            Move::Single { brick, .. } => problem.rank[*brick],
            Move::Unit { .. } => problem.order.len(),
        };
        for &b in &problem.order[..limit] {
            if !s.present().contains(b) || s.is_covered(b) {
                continue;
            }
            let (rule, by) = match s.blocked(b) {
                Some(blocked) => (blocked.rule, blocked.by),
                None => (Rule::DeadEnd, Vec::new()),
            };
            let seen = out
                .iter()
                .any(|r| r.brick == b && r.rule == rule && r.blocked_by == by);
            if !seen {
                out.push(Rejection {
                    at_step: Some(total - 1 - i),
                    brick: b,
                    rule,
                    blocked_by: by,
                });
            }
        }
    });
    out
}

/// Every brick of the stuck state, in scan order, with the rule that holds it.
fn stuck_reasons(
    search: &mut Search<'_>,
    problem: &Problem,
    stuck: &bitset::BrickSet,
) -> Vec<Rejection> {
    let leave: Vec<usize> = search
        .present()
        .iter()
        .filter(|&b| !stuck.contains(b))
        .collect();
    let mut reasons = Vec::new();
    search.with_taken_out(&leave, |s| {
        for &b in &problem.order {
            if !s.present().contains(b) {
                continue;
            }
            let (rule, by) = match s.blocked(b) {
                Some(blocked) => (blocked.rule, blocked.by),
                None => (Rule::DeadEnd, Vec::new()),
            };
            reasons.push(Rejection {
                at_step: None,
                brick: b,
                rule,
                blocked_by: by,
            });
        }
    });
    reasons
}
