//! Unit tests of each planner rule of issue 2 on small hand-built structures. Every plan the
//! planner returns here also goes through the independent validator (`support/validator.rs`).

#[path = "support/validator.rs"]
mod validator;

use duplo_batch::model::{Catalog, Footprint, Placement, Structure, TargetSpec};
use duplo_batch::plan::{
    self, GraspMode, Outcome, PlanConfig, Rejection, Rule, Side, Stability, Status,
};

const PITCH: f64 = 0.016;

fn b(x: i32, y: i32, sx: u32, sy: u32, layer: u32) -> Placement {
    Placement {
        footprint: Footprint {
            min: [x, y],
            size: [sx, sy],
        },
        layer,
    }
}

/// Plan `bricks` (names ranked by index) and, if feasible, validate the plan.
fn run(bricks: Vec<Placement>, config: &PlanConfig) -> (Structure, Outcome) {
    let s = Structure::new(bricks).expect("test structure has no overlap");
    let rank: Vec<usize> = (0..s.len()).collect();
    let out = plan::plan_structure(&s, &rank, config, PITCH);
    if out.status == Status::Feasible
        && let Err(e) = validator::validate(&s, config, PITCH, &out)
    {
        panic!("validator rejects the plan: {e}\nplan: {:#?}", out.steps);
    }
    (s, out)
}

fn order(out: &Outcome) -> Vec<usize> {
    out.steps.iter().map(|s| s.brick).collect()
}

fn reason(out: &Outcome, brick: usize) -> Option<&Rejection> {
    out.reasons.iter().find(|r| r.brick == brick)
}

fn defaults() -> PlanConfig {
    PlanConfig::default()
}

fn singles() -> PlanConfig {
    PlanConfig {
        max_unit: 1,
        ..PlanConfig::default()
    }
}

fn sorted(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v
}

// ---------------------------------------------------------------------------------------------
// Rule 1: candidates top-down.

#[test]
fn tower_is_built_bottom_up() {
    let (_, out) = run(
        vec![b(0, 0, 2, 2, 2), b(0, 0, 2, 2, 0), b(0, 0, 2, 2, 1)],
        &defaults(),
    );
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(order(&out), vec![1, 2, 0]);
    assert_eq!(out.units(), 0);
}

#[test]
fn single_brick_on_the_plate_is_one_step() {
    let (_, out) = run(vec![b(3, -2, 2, 4, 0)], &defaults());
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(order(&out), vec![0]);
    let step = &out.steps[0];
    assert_eq!(step.layer, 0);
    assert_eq!(step.press_point_doubled, [8, 0]);
    assert_eq!(step.grasp.side, Side::Long);
    assert!(step.subassembly.is_empty());
}

// ---------------------------------------------------------------------------------------------
// Rule 2: grasp reachability.

/// A 4x2 brick (long along x) with a 2x2 brick against the middle of each long side: every
/// finger position of width 2 on either long side touches a neighbour.
fn boxed_in() -> Vec<Placement> {
    vec![b(0, 0, 4, 2, 0), b(1, -2, 2, 2, 0), b(1, 2, 2, 2, 0)]
}

#[test]
fn brick_boxed_in_on_both_long_sides_is_unreachable() {
    let (_, out) = run(boxed_in(), &singles());
    assert_eq!(out.status, Status::Feasible);
    // Brick 0 can only be placed before its neighbours close it in.
    assert_eq!(out.steps[0].brick, 0);
    assert_eq!(sorted(order(&out)[1..].to_vec()), vec![1, 2]);
    // And the planner says why it could not take brick 0 out while they stood.
    let r = out
        .rejections
        .iter()
        .find(|r| r.brick == 0)
        .expect("brick 0 rejected on the way");
    assert_eq!(r.rule, Rule::Grasp);
    assert_eq!(r.blocked_by, vec![1, 2]);
}

#[test]
fn narrower_fingers_reach_past_the_neighbours() {
    let config = PlanConfig {
        finger_width: 1,
        max_unit: 1,
        ..PlanConfig::default()
    };
    let (_, out) = run(boxed_in(), &config);
    assert_eq!(out.status, Status::Feasible);
    // Now brick 0 (first in scan order) comes out first: it is placed last.
    assert_eq!(out.steps[2].brick, 0);
    assert!(out.rejections.iter().all(|r| r.brick != 0));
    let f = out.steps[2].grasp.fingers;
    assert!(f.iter().all(|f| f.size == [1, 1]), "{f:?}");
}

#[test]
fn three_bricks_in_a_row_block_each_other() {
    // Three 4x2 bricks stacked along y on the plate: each long side touches a neighbour or
    // (the outer ones) is free on one side only.
    let (_, out) = run(
        vec![b(0, 0, 4, 2, 0), b(0, -2, 4, 2, 0), b(0, 2, 4, 2, 0)],
        &defaults(),
    );
    assert_eq!(out.status, Status::Infeasible);
    assert!(out.steps.is_empty());
    assert_eq!(sorted(out.stuck.clone()), vec![0, 1, 2]);
    assert_eq!(out.reasons.len(), 3);
    for (brick, by) in [(0, vec![1, 2]), (1, vec![0]), (2, vec![0])] {
        let r = reason(&out, brick).expect("every stuck brick has a reason");
        assert_eq!(r.rule, Rule::Grasp, "brick {brick}");
        assert_eq!(r.blocked_by, by, "brick {brick}");
        assert_eq!(r.at_step, None);
    }
}

#[test]
fn two_2x4_touching_along_long_sides_are_infeasible() {
    // brick_2x4 at yaw 0: 2 cells along x, 4 along y; they touch along x = 2.
    let pair = vec![b(0, 0, 2, 4, 0), b(2, 0, 2, 4, 0)];
    let (_, out) = run(pair.clone(), &defaults());
    assert_eq!(out.status, Status::Infeasible);
    assert_eq!(sorted(out.stuck.clone()), vec![0, 1]);
    for (brick, by) in [(0, vec![1]), (1, vec![0])] {
        let r = reason(&out, brick).unwrap();
        assert_eq!((r.rule, r.blocked_by.clone()), (Rule::Grasp, by));
    }
    // Deeper or narrower fingers do not help: the whole long side is covered.
    for (w, d) in [(1, 1), (2, 2), (1, 3)] {
        let config = PlanConfig {
            finger_width: w,
            finger_depth: d,
            ..PlanConfig::default()
        };
        let (_, out) = run(pair.clone(), &config);
        assert_eq!(out.status, Status::Infeasible, "finger {w}x{d}");
    }
}

#[test]
fn one_stud_gap_lets_default_fingers_in_but_not_deeper_ones() {
    let pair = vec![b(0, 0, 2, 4, 0), b(3, 0, 2, 4, 0)];
    let (_, out) = run(pair.clone(), &defaults());
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(sorted(order(&out)), vec![0, 1]);
    // Both long-side fingers of the second brick fit in the gap (depth 1)...
    let (_, out) = run(
        pair.clone(),
        &PlanConfig {
            finger_depth: 2,
            ..PlanConfig::default()
        },
    );
    // ... but 2-cell-deep fingers reach into the neighbour.
    assert_eq!(out.status, Status::Infeasible);
    for (brick, by) in [(0, vec![1]), (1, vec![0])] {
        let r = reason(&out, brick).unwrap();
        assert_eq!((r.rule, r.blocked_by.clone()), (Rule::Grasp, by));
    }
}

#[test]
fn fingers_are_blocked_by_bricks_in_higher_layers_too() {
    // Brick 0 (2x4, long along y) on the plate; brick 2 (2x4) on layer 1 stands on a pillar
    // (1) and overhangs the whole cell column x = 2 just right of brick 0, one layer up: brick
    // 0's right finger, which rises through every layer above, hits it.
    let bricks = vec![b(0, 0, 2, 4, 0), b(3, 0, 2, 4, 0), b(2, 0, 2, 4, 1)];
    let config = singles();
    let (s, out) = run(bricks, &config);
    assert_eq!(out.status, Status::Feasible);
    let pos = |brick: usize| order(&out).iter().position(|&x| x == brick).unwrap();
    assert!(pos(0) < pos(2), "{:?}", order(&out));
    // Building brick 0 after brick 2 is a rule-2 violation naming brick 2.
    let mut late = out.clone();
    let i = pos(0);
    let step = late.steps.remove(i);
    late.steps.push(step);
    let e = validator::validate(&s, &config, PITCH, &late).unwrap_err();
    assert!(e.contains("step 2: rule 2") && e.contains("[2]"), "{e}");
}

#[test]
fn grasps_all_adds_short_side_grasps_where_the_long_side_fits() {
    let pair = vec![b(0, 0, 2, 4, 0), b(2, 0, 2, 4, 0)];
    let all = PlanConfig {
        grasps: GraspMode::All,
        ..PlanConfig::default()
    };
    // 4 studs = 64 mm fits the default 85 mm opening: the short sides are free.
    let (_, out) = run(pair.clone(), &all);
    assert_eq!(out.status, Status::Feasible);
    assert!(out.steps.iter().any(|s| s.grasp.side == Side::Short));
    // With a 60 mm opening it does not fit: infeasible as with long-side grasps only.
    let narrow = PlanConfig {
        max_opening_m: 0.060,
        ..all.clone()
    };
    let (_, out) = run(pair, &narrow);
    assert_eq!(out.status, Status::Infeasible);
    // A 2x3 brick (48 mm) still fits a 60 mm opening.
    let (_, out) = run(vec![b(0, 0, 2, 3, 0), b(2, 0, 2, 3, 0)], &narrow);
    assert_eq!(out.status, Status::Feasible);
    assert!(out.steps.iter().any(|s| s.grasp.side == Side::Short));
    // Exactly at the opening (64 mm) counts as fitting.
    let exact = PlanConfig {
        max_opening_m: 0.064,
        ..all
    };
    let (_, out) = run(vec![b(0, 0, 4, 2, 0), b(0, 2, 4, 2, 0)], &exact);
    assert_eq!(out.status, Status::Feasible);
}

#[test]
fn long_grasps_never_use_short_sides() {
    let (_, out) = run(vec![b(0, 0, 2, 4, 0), b(3, 0, 2, 3, 0)], &defaults());
    assert_eq!(out.status, Status::Feasible);
    for s in &out.steps {
        assert_eq!(s.grasp.side, Side::Long);
    }
}

// ---------------------------------------------------------------------------------------------
// Rule 3: support.

/// A brick (3) hanging under a top brick (2) beside a pillar (0, 1): it has nothing of its
/// own below, so it can only come with the brick it hangs from.
fn hanging() -> Vec<Placement> {
    vec![
        b(0, 0, 2, 2, 0),
        b(0, 0, 2, 2, 1),
        b(0, 0, 4, 2, 2),
        b(2, 0, 2, 2, 1),
    ]
}

#[test]
fn hanging_brick_has_no_single_brick_order() {
    let (_, out) = run(hanging(), &singles());
    assert_eq!(out.status, Status::Infeasible);
    let r = reason(&out, 3).expect("the hanging brick is stuck");
    assert_eq!(r.rule, Rule::Support);
    assert!(out.stuck.contains(&3));
}

/// The contract (rule 5) allows this unit: U = {3, 2} grasped by 2, resting on brick 1, with
/// its own plan on layer 1 (3, then 2). Regression: the planner once panicked here.
#[test]
fn regression_unit_off_the_plate_hanging_brick() {
    let (_, out) = run(hanging(), &defaults());
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(out.units(), 1);
    let unit = out
        .steps
        .iter()
        .find(|s| !s.subassembly.is_empty())
        .unwrap();
    assert_eq!(unit.brick, 2);
    assert!(unit.subassembly.contains(&3));
    assert_eq!(unit.subassembly.last(), Some(&2));
    assert_eq!(&order(&out)[..2], &[0, 1]);
}

/// Also on the plate: brick 2 stands on two touching pillars 0 and 1; the two 2x4 bricks 3 and
/// 4 block each other, so the structure is infeasible. Regression: the planner once panicked
/// while it tried the units {2, 0} / {2, 1} (each stands on the other pillar).
#[test]
fn regression_unit_standing_on_a_neighbour_on_the_plate() {
    let bricks = vec![
        b(0, 0, 2, 2, 0),
        b(2, 0, 2, 2, 0),
        b(0, 0, 4, 2, 1),
        b(10, 0, 2, 4, 0),
        b(12, 0, 2, 4, 0),
    ];
    let (_, out) = run(bricks, &defaults());
    assert_eq!(out.status, Status::Infeasible);
    assert_eq!(sorted(out.stuck.clone()), vec![3, 4]);
    for (brick, by) in [(3, vec![4]), (4, vec![3])] {
        let r = reason(&out, brick).unwrap();
        assert_eq!((r.rule, r.blocked_by.clone()), (Rule::Grasp, by));
    }
}

/// Three 2x4 bricks in a row on the plate (3 | 1 | 0) block each other; 2, 4 and 5 stand on
/// 1, 3 and 0. With units of 2 and no press check, the first candidate in scan order is brick
/// 2, and an order goes on without it (the planner's own verdict on the rest is Feasible,
/// through units {0, 5} and {3, 4}). The planner labels brick 2 a dead end instead and takes
/// 4 and 5 out first, to use 2 as the handle of unit {1, 2}.
#[test]
fn regression_dead_end_from_which_an_order_goes_on() {
    let bricks = vec![
        b(6, 4, 2, 4, 0),
        b(4, 3, 2, 4, 0),
        b(4, 5, 1, 2, 1),
        b(2, 2, 2, 4, 0),
        b(2, 1, 1, 2, 1),
        b(6, 1, 2, 4, 1),
    ];
    let config = PlanConfig {
        max_unit: 2,
        stability: Stability::Off,
        ..PlanConfig::default()
    };
    let mut rest = bricks.clone();
    rest.remove(2);
    assert_eq!(run(rest, &config).1.status, Status::Feasible);
    let (_, out) = run(bricks, &config);
    assert_eq!(out.status, Status::Feasible);
    let dead = out
        .rejections
        .iter()
        .find(|r| r.brick == 2 && r.rule == Rule::DeadEnd);
    assert_eq!(dead, None, "brick 2 is no dead end");
    let last = out.steps.last().unwrap();
    assert_eq!((last.brick, last.subassembly.len()), (2, 0));
}

/// Fingers 3 wide and 2 deep, units of 2: in the full structure brick 5 (on 3) passes rules
/// 1–4 and an order goes on without it (the planner's own verdict on the rest is Feasible,
/// through units {1, 4} and {0, 2}), yet the planner labels it a dead end and takes the unit
/// {3, 5} out first. (Its order has one unit where the contract's search would use two: the
/// planner seems to minimise units over the whole order rather than prefer single bricks
/// state by state.)
#[test]
fn regression_unit_used_where_a_single_brick_leads_on() {
    let bricks = vec![
        b(3, 6, 2, 1, 0),
        b(3, 1, 4, 2, 0),
        b(3, 6, 4, 2, 1),
        b(3, 3, 3, 2, 0),
        b(4, 1, 2, 1, 1),
        b(3, 3, 2, 2, 1),
    ];
    let config = PlanConfig {
        finger_width: 3,
        finger_depth: 2,
        max_unit: 2,
        ..PlanConfig::default()
    };
    let mut rest = bricks.clone();
    rest.remove(5);
    assert_eq!(run(rest, &config).1.status, Status::Feasible);
    let (_, out) = run(bricks, &config);
    assert_eq!(out.status, Status::Feasible);
    let last = out.steps.last().unwrap();
    assert_eq!(
        (last.brick, last.subassembly.len()),
        (5, 0),
        "{:?}",
        out.steps
    );
    assert!(
        !out.rejections
            .iter()
            .any(|r| r.brick == 5 && r.rule == Rule::DeadEnd)
    );
}

/// Two touching 2x4 bricks 0 | 1 on the plate; 2 (4x2) stands on 1 overhanging to the left, 3
/// on 2. The only way to free 1 is the unit {1, 2, 3}, but the unit's own plan cannot press 2
/// onto 1 (2's centre, x = 2, lies outside 1's footprint, x 3..5): the structure is infeasible.
/// Regression: the planner once answered Feasible with the build order [1, 2, 3] (planning
/// {2, 3} as a unit inside the unit, which the flat build order cannot show); a unit's own
/// plan now uses single bricks only.
#[test]
fn regression_unit_build_order_breaks_rule_4() {
    let bricks = vec![
        b(5, 0, 2, 4, 0),
        b(3, 0, 2, 4, 0),
        b(0, 0, 4, 2, 1),
        b(1, 0, 4, 2, 2),
    ];
    let (_, out) = run(bricks, &defaults());
    assert_eq!(out.status, Status::Infeasible, "{:?}", out.steps);
}

/// Reference-7 lifted by one layer onto an 8x8 base brick: the same unit as on the plate,
/// one layer up. Regression: the planner once panicked here.
#[test]
fn regression_reference_7_on_a_base_brick() {
    let lifted = vec![
        b(-1, 8, 2, 2, 1),
        b(1, 8, 2, 2, 1),
        b(-1, 6, 4, 2, 1),
        b(-3, 6, 2, 2, 1),
        b(-1, 6, 2, 2, 2),
        b(1, 8, 2, 2, 2),
        b(-1, 8, 2, 2, 2),
        b(-4, 4, 8, 8, 0),
    ];
    assert_eq!(run(lifted.clone(), &singles()).1.status, Status::Infeasible);
    let (_, out) = run(lifted, &defaults());
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(out.units(), 1);
    assert_eq!(out.steps[0].brick, 7);
}

// ---------------------------------------------------------------------------------------------
// Rule 4: press stability.

#[test]
fn bridge_needs_both_pillars_first() {
    let bricks = vec![b(1, 0, 4, 2, 1), b(0, 0, 2, 2, 0), b(4, 0, 2, 2, 0)];
    let (_, out) = run(bricks, &defaults());
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(out.steps.len(), 3);
    assert_eq!(sorted(order(&out)[..2].to_vec()), vec![1, 2]);
    assert_eq!(out.steps[2].brick, 0);
    assert_eq!(out.steps[2].press_point_doubled, [6, 2]);
}

#[test]
fn press_outside_the_hull_is_rejected() {
    // A 4x2 brick on a 2x2 brick, overhanging it by 3 cells: its centre (x = 3) lies outside
    // the base (x 0..2).
    let bricks = vec![b(0, 0, 2, 2, 0), b(1, 0, 4, 2, 1)];
    let (_, out) = run(bricks.clone(), &defaults());
    assert_eq!(out.status, Status::Infeasible);
    let r = reason(&out, 1).unwrap();
    assert_eq!(r.rule, Rule::Stability);
    assert_eq!(r.blocked_by, Vec::<usize>::new());
    let r = reason(&out, 0).unwrap();
    assert_eq!((r.rule, r.blocked_by.clone()), (Rule::Covered, vec![1]));
    // The footprint hull of a lone base is the same hull.
    let fh = PlanConfig {
        stability: Stability::FootprintHull,
        ..PlanConfig::default()
    };
    assert_eq!(run(bricks.clone(), &fh).1.status, Status::Infeasible);
    // Without the press check it is fine.
    let off = PlanConfig {
        stability: Stability::Off,
        ..PlanConfig::default()
    };
    let (_, out) = run(bricks, &off);
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(order(&out), vec![0, 1]);
}

#[test]
fn press_on_the_hull_boundary_is_accepted() {
    // Centre x = 2 is exactly the base's right edge.
    let (_, out) = run(vec![b(0, 0, 2, 2, 0), b(0, 0, 4, 2, 1)], &defaults());
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(order(&out), vec![0, 1]);
}

#[test]
fn footprint_hull_counts_upper_layers() {
    // Base 0 on the plate, 1 on it reaching right to x = 4, 2 on top of 1's right half: 2's
    // centre (x = 3) is outside the plate-layer hull (x 0..2) but inside 0 ∪ 1 (x 0..4).
    let bricks = vec![b(0, 0, 2, 2, 0), b(0, 0, 4, 2, 1), b(2, 0, 2, 2, 2)];
    let (_, out) = run(bricks.clone(), &defaults());
    assert_eq!(out.status, Status::Infeasible);
    let r = reason(&out, 2).unwrap();
    assert_eq!(r.rule, Rule::Stability);
    let fh = PlanConfig {
        stability: Stability::FootprintHull,
        ..PlanConfig::default()
    };
    let (_, out) = run(bricks.clone(), &fh);
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(order(&out), vec![0, 1, 2]);
    let off = PlanConfig {
        stability: Stability::Off,
        ..PlanConfig::default()
    };
    assert_eq!(run(bricks, &off).1.status, Status::Feasible);
}

// ---------------------------------------------------------------------------------------------
// Rule 5 and the reference structure.

fn reference_7() -> (TargetSpec, Structure) {
    let spec = TargetSpec::from_yaml(duplo_batch::REFERENCE_7_YAML, Catalog::embedded()).unwrap();
    let s = spec.structure();
    (spec, s)
}

fn plan_spec(spec: &TargetSpec, s: &Structure, config: &PlanConfig) -> Outcome {
    let out = plan::plan_structure(s, &plan::name_ranks(spec), config, spec.stud_pitch_m);
    if out.status == Status::Feasible
        && let Err(e) = validator::validate(s, config, spec.stud_pitch_m, &out)
    {
        panic!("validator rejects the plan: {e}\nplan: {:#?}", out.steps);
    }
    out
}

fn index_of(spec: &TargetSpec, name: &str) -> usize {
    spec.bricks.iter().position(|b| b.name == name).unwrap()
}

#[test]
fn reference_7_has_no_single_brick_order() {
    let (spec, s) = reference_7();
    let out = plan_spec(&spec, &s, &singles());
    assert_eq!(out.status, Status::Infeasible);
    let [b1, b2, b3] = ["2x2_brick_1", "2x2_brick_2", "4x2_brick_3"].map(|n| index_of(&spec, n));
    assert_eq!(sorted(out.stuck.clone()), sorted(vec![b1, b2, b3]));
    assert_eq!(out.reasons.len(), 3);
    for (brick, by) in [(b1, [b2, b3]), (b2, [b1, b3]), (b3, [b1, b2])] {
        let r = reason(&out, brick).unwrap();
        assert_eq!(r.rule, Rule::Grasp, "{}", spec.bricks[brick].name);
        assert_eq!(
            r.blocked_by,
            sorted(by.to_vec()),
            "{}",
            spec.bricks[brick].name
        );
    }
}

#[test]
fn reference_7_is_feasible_with_one_two_brick_unit() {
    let (spec, s) = reference_7();
    for max_unit in [2, 3] {
        let config = PlanConfig {
            max_unit,
            ..PlanConfig::default()
        };
        let out = plan_spec(&spec, &s, &config);
        assert_eq!(out.status, Status::Feasible, "max_unit {max_unit}");
        assert_eq!(out.units(), 1);
        let unit = out
            .steps
            .iter()
            .find(|s| !s.subassembly.is_empty())
            .unwrap();
        assert_eq!(unit.subassembly.len(), 2);
        assert_eq!(out.steps.len(), 6);
    }
    // The public spec-level entry point agrees.
    let report = plan::plan(&spec, &PlanConfig::default());
    assert_eq!(report.status, Status::Feasible);
    assert_eq!(report.units, 1);
}

#[test]
fn reference_7_with_grasps_all() {
    // Short-side grasps free the 4x2 brick: no unit needed.
    let (spec, s) = reference_7();
    let config = PlanConfig {
        grasps: GraspMode::All,
        ..singles()
    };
    let out = plan_spec(&spec, &s, &config);
    assert_eq!(out.status, Status::Feasible);
    assert_eq!(out.units(), 0);
    assert!(out.steps.iter().any(|s| s.grasp.side == Side::Short));
}

// ---------------------------------------------------------------------------------------------
// The validator itself must reject broken plans.

#[test]
fn validator_rejects_broken_plans() {
    let config = defaults();
    let bricks = vec![b(1, 0, 4, 2, 1), b(0, 0, 2, 2, 0), b(4, 0, 2, 2, 0)];
    let (s, out) = run(bricks, &config);
    assert!(validator::validate(&s, &config, PITCH, &out).is_ok());

    let mut reversed = out.clone();
    reversed.steps.reverse();
    let e = validator::validate(&s, &config, PITCH, &reversed).unwrap_err();
    assert!(e.contains("step 0") && e.contains("rule 3"), "{e}");

    let mut short = out.clone();
    short.steps.pop();
    let e = validator::validate(&s, &config, PITCH, &short).unwrap_err();
    assert!(e.contains("never placed"), "{e}");

    let mut twice = out.clone();
    twice.steps.push(out.steps[0].clone());
    let e = validator::validate(&s, &config, PITCH, &twice).unwrap_err();
    assert!(e.contains("placed twice"), "{e}");

    let mut moved = out.clone();
    moved.steps[2].grasp.offset += 1;
    let e = validator::validate(&s, &config, PITCH, &moved).unwrap_err();
    assert!(e.contains("step 2: rule 2"), "{e}");

    let mut pressed = out.clone();
    pressed.steps[2].press_point_doubled[0] += 1;
    assert!(validator::validate(&s, &config, PITCH, &pressed).is_err());

    // One pillar first, then the bridge: rule 4 (the second pillar is built under it: rule 1).
    let mut early = out.clone();
    early.steps.swap(1, 2);
    let e = validator::validate(&s, &config, PITCH, &early).unwrap_err();
    assert!(e.contains("step 1: rule 4"), "{e}");
}

#[test]
fn validator_rejects_blocked_fingers_and_bad_units() {
    let config = defaults();
    // Boxed-in brick placed last: its fingers are blocked.
    let (s, out) = run(boxed_in(), &config);
    let mut late = out.clone();
    let first = late.steps.remove(0);
    late.steps.push(first);
    let e = validator::validate(&s, &config, PITCH, &late).unwrap_err();
    assert!(e.contains("step 2: rule 2"), "{e}");

    // A unit over max_unit, or with a build order that is not a plan of its own.
    let (spec, s) = reference_7();
    let out = plan_spec(&spec, &s, &config);
    let tight = PlanConfig {
        max_unit: 1,
        ..config.clone()
    };
    let e = validator::validate(&s, &tight, PITCH, &out).unwrap_err();
    assert!(e.contains("rule 5"), "{e}");
    let mut loose = out.clone();
    let unit = loose
        .steps
        .iter_mut()
        .find(|s| !s.subassembly.is_empty())
        .unwrap();
    unit.subassembly.push(index_of(&spec, "2x2_brick_4"));
    let e = validator::validate(&s, &config, PITCH, &loose).unwrap_err();
    assert!(e.contains("rule 5"), "{e}");
    let mut wrong_order = out.clone();
    let unit = wrong_order
        .steps
        .iter_mut()
        .find(|s| !s.subassembly.is_empty())
        .unwrap();
    unit.subassembly.reverse();
    let e = validator::validate(&s, &config, PITCH, &wrong_order).unwrap_err();
    assert!(e.contains("build order"), "{e}");
}

#[test]
fn validator_hull_is_inclusive_and_exact() {
    let sq = [Footprint {
        min: [0, 0],
        size: [2, 2],
    }];
    assert!(validator::in_hull(&sq, [4, 4]));
    assert!(validator::in_hull(&sq, [2, 0]));
    assert!(!validator::in_hull(&sq, [5, 2]));
    assert!(!validator::in_hull(&[], [0, 0]));
    // Two diagonal squares: the hull is a hexagon; its notch corner is outside.
    let diag = [
        Footprint {
            min: [0, 0],
            size: [1, 1],
        },
        Footprint {
            min: [3, 3],
            size: [1, 1],
        },
    ];
    assert!(validator::in_hull(&diag, [4, 4]));
    assert!(validator::in_hull(&diag, [1, 0]));
    assert!(!validator::in_hull(&diag, [8, 0]));
    assert!(!validator::in_hull(&diag, [6, 1]));
}
