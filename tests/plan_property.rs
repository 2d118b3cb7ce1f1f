//! Property tests of the planner against the contract of issue 2.
//!
//! 1. Random LEGAL build sequences (each placement legal in the build direction under rules
//!    1–4 against what is already built) must be planned, and the validator must accept the
//!    plan (completeness).
//! 2. For any random connected structure, whenever the planner says Feasible, the validator
//!    accepts the plan; an infeasible verdict names a real rule for every stuck brick.
//! 3. The verdict equals a brute-force search over the same rules (`support/oracle.rs`,
//!    exactness), with single bricks and with units of up to 2 bricks.
//!
//! Grid: 8x8 cells, layers 0..4, brick sizes 2x2, 4x2, 2x4, 1x2, 2x1, 2x3, 3x2.

#[path = "support/oracle.rs"]
mod oracle;
#[path = "support/validator.rs"]
mod validator;

use duplo_batch::model::{Footprint, Placement, Structure};
use duplo_batch::plan::{self, GraspMode, Outcome, PlanConfig, Rejection, Rule, Stability, Status};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::{RngSeed, TestCaseError};

const PITCH: f64 = 0.016;
/// Cases per property (each property is one `proptest!` test).
const CASES: u32 = 1000;
const GRID: i32 = 8;
const LAYERS: u32 = 4;
const SIZES: [[u32; 2]; 7] = [[2, 2], [4, 2], [2, 4], [1, 2], [2, 1], [2, 3], [3, 2]];

/// `n` cases, or `PROPTEST_CASES` where set (for a longer hunt).
fn cases(n: u32) -> ProptestConfig {
    cases_seeded(n, 0x00d0_b1e5)
}

/// `n` cases from `seed`; `PROPTEST_CASES` and `PROPTEST_SEED` override them.
fn cases_seeded(n: u32, seed: u64) -> ProptestConfig {
    let n = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(n);
    // A fixed seed keeps the suite deterministic; PROPTEST_SEED=N explores other cases.
    let seed = std::env::var("PROPTEST_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(seed);
    ProptestConfig {
        cases: n,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Planner options; every index shrinks to 0, the contract default.
fn configs(max_units: &'static [usize]) -> impl Strategy<Value = PlanConfig> {
    (
        0..max_units.len(),
        0..3usize,
        0..2usize,
        0..2usize,
        0..3usize,
        0..2usize,
    )
        .prop_map(move |(mu, fw, fd, grasps, stab, opening)| PlanConfig {
            max_unit: max_units[mu],
            finger_width: [2, 1, 3][fw],
            finger_depth: [1, 2][fd],
            grasps: [GraspMode::Long, GraspMode::All][grasps],
            stability: [
                Stability::GroundHull,
                Stability::FootprintHull,
                Stability::Off,
            ][stab],
            max_opening_m: [0.085, 0.050][opening],
            ..PlanConfig::default()
        })
}

fn place(kind: usize, x: i32, y: i32, layer: u32) -> Placement {
    let size = SIZES[kind];
    Placement {
        footprint: Footprint {
            min: [x.min(GRID - size[0] as i32), y.min(GRID - size[1] as i32)],
            size,
        },
        layer,
    }
}

/// Play `attempts` as a build sequence: each brick drops onto its columns (the only layer
/// where rules 1 and 3 and no-overlap can all hold) and is kept only if the placement is legal
/// under rules 1–4 against what is already built.
fn legal_sequence(attempts: &[(usize, i32, i32)], config: &PlanConfig) -> Vec<Placement> {
    let mut grid = validator::Grid::with_bounds([0, 0], [GRID, GRID], LAYERS + 1);
    let mut built: Vec<Placement> = Vec::new();
    for &(kind, x, y) in attempts {
        let p0 = place(kind, x, y, 0);
        let g = &grid;
        let layer = validator::cells(&p0.footprint)
            .iter()
            .flat_map(|&(cx, cy)| (0..LAYERS).filter(move |&z| g.get(cx, cy, z).is_some()))
            .max()
            .map_or(0, |z| z + 1);
        if layer >= LAYERS {
            continue;
        }
        let p = Placement { layer, ..p0 };
        let ids: Vec<usize> = (0..built.len()).collect();
        if validator::legal_placement(&grid, &built, &ids, &p, config, PITCH) {
            grid.put(built.len(), &p).unwrap();
            built.push(p);
        }
    }
    built
}

/// Random connected structures, not necessarily buildable: a brick is kept at its own layer
/// if it does not overlap and touches the plate or a kept brick directly below or above it
/// (so it hangs on to the plate through a chain); otherwise it drops onto its columns.
fn connected_structure(attempts: &[(usize, i32, i32, u32)], layers: u32) -> Vec<Placement> {
    let mut built: Vec<Placement> = Vec::new();
    for &(kind, x, y, layer) in attempts {
        let p = place(kind, x, y, layer.min(layers - 1));
        let clash = built
            .iter()
            .any(|q| q.layer == p.layer && validator::overlap(&q.footprint, &p.footprint));
        let touches = p.layer == 0
            || built.iter().any(|q| {
                (q.layer + 1 == p.layer || p.layer + 1 == q.layer)
                    && validator::overlap(&q.footprint, &p.footprint)
            });
        if !clash && touches {
            built.push(p);
            continue;
        }
        let drop = built
            .iter()
            .filter(|q| validator::overlap(&q.footprint, &p.footprint))
            .map(|q| q.layer + 1)
            .max()
            .unwrap_or(0);
        if drop < layers {
            built.push(Placement { layer: drop, ..p });
        }
    }
    built
}

fn run(bricks: &[Placement], config: &PlanConfig) -> (Structure, Outcome) {
    let s = Structure::new(bricks.to_vec()).expect("generated without overlap");
    let rank: Vec<usize> = (0..s.len()).collect();
    let out = plan::plan_structure(&s, &rank, config, PITCH);
    (s, out)
}

/// Whether rejection `r` really holds in the disassembly state `state` (the bricks present).
/// With `dead_end_exact` a dead end is checked to be one (no order goes on from the state
/// without the brick, by the oracle).
fn check_rejection(
    bricks: &[Placement],
    config: &PlanConfig,
    state: &[usize],
    r: &Rejection,
    dead_end_exact: bool,
) -> Result<(), String> {
    let set: u64 = state.iter().map(|&b| 1u64 << b).sum();
    let b = r.brick;
    if !state.contains(&b) {
        return Err(format!("{r:?}: brick not in the state {state:?}"));
    }
    if r.blocked_by.iter().any(|x| !state.contains(x) || *x == b) {
        return Err(format!(
            "{r:?}: blocked by bricks not in the state {state:?}"
        ));
    }
    let p = bricks[b];
    let others = || state.iter().copied().filter(move |&q| q != b);
    let holds = match r.rule {
        Rule::Covered => {
            let above: Vec<usize> = others()
                .filter(|&q| {
                    bricks[q].layer > p.layer
                        && validator::overlap(&bricks[q].footprint, &p.footprint)
                })
                .collect();
            !above.is_empty() && sorted(r.blocked_by.clone()) == sorted(above)
        }
        Rule::Grasp => {
            // Every candidate blocked; "the bricks in the way" = every brick in some finger.
            let mut in_way: Vec<usize> = Vec::new();
            for c in validator::candidates(&p.footprint, config, PITCH) {
                for q in others() {
                    if bricks[q].layer >= p.layer
                        && c.fingers
                            .iter()
                            .any(|f| validator::overlap(f, &bricks[q].footprint))
                        && !in_way.contains(&q)
                    {
                        in_way.push(q);
                    }
                }
            }
            oracle::single_blocked(bricks, set, b, 0, config, PITCH) == Some(2)
                && sorted(r.blocked_by.clone()) == sorted(in_way)
        }
        Rule::Support => oracle::single_blocked(bricks, set, b, 0, config, PITCH) == Some(3),
        Rule::Stability => oracle::single_blocked(bricks, set, b, 0, config, PITCH) == Some(4),
        Rule::DeadEnd => {
            oracle::single_blocked(bricks, set, b, 0, config, PITCH).is_none()
                && (!dead_end_exact
                    || !oracle::Oracle::new(bricks, config, PITCH).solve_from(set & !(1u64 << b)))
        }
    };
    if holds {
        Ok(())
    } else {
        Err(format!("{r:?} does not hold in the state {state:?}"))
    }
}

fn sorted(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v
}

/// An infeasible verdict: every stuck brick has one reason, that rule really holds it in the
/// stuck state, and (with `exact`) the stuck state has no order.
fn check_reasons(
    bricks: &[Placement],
    config: &PlanConfig,
    out: &Outcome,
    exact: bool,
    dead_end_exact: bool,
) -> Result<(), String> {
    if out.stuck.is_empty() {
        return Err("infeasible with no stuck bricks".into());
    }
    for &b in &out.stuck {
        let n = out.reasons.iter().filter(|r| r.brick == b).count();
        if n != 1 {
            return Err(format!("stuck brick {b} has {n} reasons"));
        }
    }
    if out.reasons.len() != out.stuck.len() {
        return Err(format!(
            "{} reasons for {} stuck bricks",
            out.reasons.len(),
            out.stuck.len()
        ));
    }
    for r in &out.reasons {
        if r.at_step.is_some() {
            return Err(format!(
                "{r:?}: a reason of an infeasible verdict has a step"
            ));
        }
        check_rejection(bricks, config, &out.stuck, r, dead_end_exact)?;
    }
    let set: u64 = out.stuck.iter().map(|&b| 1u64 << b).sum();
    if exact && oracle::Oracle::new(bricks, config, PITCH).solve_from(set) {
        return Err(format!("stuck state {:?} has an order", out.stuck));
    }
    Ok(())
}

/// A feasible plan's rejections: each holds in the state of the step it names.
fn check_rejections(
    bricks: &[Placement],
    config: &PlanConfig,
    out: &Outcome,
    dead_end_exact: bool,
) -> Result<(), String> {
    for r in &out.rejections {
        let k = r
            .at_step
            .ok_or_else(|| format!("{r:?}: a rejection on the way has no step"))?;
        if k >= out.steps.len() {
            return Err(format!("{r:?}: no step {k}"));
        }
        let state: Vec<usize> = out.steps[..=k]
            .iter()
            .flat_map(|s| {
                if s.subassembly.is_empty() {
                    vec![s.brick]
                } else {
                    s.subassembly.clone()
                }
            })
            .collect();
        check_rejection(bricks, config, &state, r, dead_end_exact)?;
    }
    Ok(())
}

/// Property 2's check on one structure: a Feasible plan validates and its rejections hold, an
/// infeasible verdict has true reasons; with `oracle` the verdict must also match the brute
/// force. Dead ends are checked against the oracle with single bricks only, or everywhere with
/// `strict` (with units the planner labels bricks dead ends from which an order goes on: see
/// `plan_rules::regression_dead_end_from_which_an_order_goes_on`).
fn check_any(
    bricks: &[Placement],
    config: &PlanConfig,
    oracle: bool,
    strict: bool,
) -> Result<(), TestCaseError> {
    let exact = config.max_unit <= 2;
    let dead_end_exact = exact && (config.max_unit == 1 || strict);
    let (s, out) = run(bricks, config);
    match out.status {
        Status::Feasible => {
            validator::validate(&s, config, PITCH, &out).map_err(|e| {
                TestCaseError::fail(format!("{e}\nbricks {bricks:?}\nplan {:?}", out.steps))
            })?;
            check_rejections(bricks, config, &out, dead_end_exact).map_err(|e| {
                TestCaseError::fail(format!("{e}\nbricks {bricks:?}\nplan {:?}", out.steps))
            })?;
        }
        Status::Infeasible => {
            check_reasons(bricks, config, &out, exact, dead_end_exact).map_err(|e| {
                TestCaseError::fail(format!("{e}\nbricks {bricks:?}\nreasons {:?}", out.reasons))
            })?
        }
        Status::LimitReached => {
            return Err(TestCaseError::fail(format!("limit reached on {bricks:?}")));
        }
    }
    if oracle {
        let expected = oracle::Oracle::new(bricks, config, PITCH).feasible();
        prop_assert_eq!(
            out.status == Status::Feasible,
            expected,
            "planner vs brute force on {:?}",
            bricks
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(cases(CASES))]

    /// Completeness: a structure built by legal placements always has an order.
    #[test]
    fn legal_build_sequences_are_planned(
        attempts in vec((0..SIZES.len(), 0..GRID, 0..GRID), 1..20),
        config in configs(&[3, 1, 2]),
    ) {
        let bricks = legal_sequence(&attempts, &config);
        let (s, out) = run(&bricks, &config);
        prop_assert_eq!(out.status, Status::Feasible, "bricks {:?}", bricks);
        validator::validate(&s, &config, PITCH, &out)
            .map_err(|e| TestCaseError::fail(format!("{e}\nbricks {bricks:?}\nplan {:?}", out.steps)))?;
    }

    /// Soundness: a Feasible verdict always comes with a plan that obeys every rule, and an
    /// infeasible one names a rule that holds for every stuck brick. Single bricks here; units
    /// in the next two properties.
    #[test]
    fn feasible_verdicts_come_with_valid_plans(
        attempts in vec((0..SIZES.len(), 0..GRID, 0..GRID, 0..LAYERS), 1..24),
        config in configs(&[1]),
    ) {
        check_any(&connected_structure(&attempts, LAYERS), &config, false, false)?;
    }

    /// Exactness: the verdict is the brute-force verdict under the same rules.
    #[test]
    fn verdict_matches_brute_force_single_bricks(
        attempts in vec((0..SIZES.len(), 0..GRID, 0..GRID, 0..LAYERS), 1..16),
        config in configs(&[1]),
    ) {
        check_any(&connected_structure(&attempts, LAYERS), &config, true, false)?;
    }

    /// Determinism: with single bricks, the order found is the first one of a depth-first
    /// search scanning from the highest layer down, ties by name (a random name ranking).
    #[test]
    fn order_is_the_first_in_scan_order(
        attempts in vec((0..SIZES.len(), 0..GRID, 0..GRID, 0..LAYERS), 1..16),
        keys in vec(0..1000u32, 16),
        config in configs(&[1]),
    ) {
        let bricks = connected_structure(&attempts, LAYERS);
        let mut by_key: Vec<usize> = (0..bricks.len()).collect();
        by_key.sort_by_key(|&i| (keys[i], i));
        let mut rank = vec![0; bricks.len()];
        for (r, &i) in by_key.iter().enumerate() {
            rank[i] = r;
        }
        let s = Structure::new(bricks.clone()).unwrap();
        let out = plan::plan_structure(&s, &rank, &config, PITCH);
        let expected = oracle::Oracle::new(&bricks, &config, PITCH).first_order(&rank);
        let got = (out.status == Status::Feasible)
            .then(|| out.steps.iter().map(|s| s.brick).collect::<Vec<_>>());
        prop_assert_eq!(got, expected, "bricks {:?} rank {:?}", bricks, rank);
    }

    /// Units on any connected structure, wherever the planner returns: plans validate,
    /// infeasible verdicts have true reasons, and with units of at most 2 the verdict is the
    /// brute-force verdict. A panic fails the case.
    #[test]
    fn units_are_sound_and_exact_where_the_planner_returns(
        attempts in vec((0..SIZES.len(), 0..GRID, 0..GRID, 0..LAYERS), 1..16),
        config in configs(&[2, 3]),
    ) {
        let bricks = connected_structure(&attempts, LAYERS);
        check_any(&bricks, &config, config.max_unit == 2, false)?;
    }

    /// Units on any connected structure, dead-end labels included. Regression: the planner once
    /// panicked (cover counters of bricks outside a unit), returned nested unit orders that
    /// break rules 2 and 4 when flattened, and labelled bricks dead ends from which an order
    /// with units went on; see the `regression_` tests of `plan_rules.rs`.
    #[test]
    fn regression_connected_structures_with_units(
        attempts in vec((0..SIZES.len(), 0..GRID, 0..GRID, 0..LAYERS), 1..16),
        config in configs(&[2, 3]),
    ) {
        let exact = config.max_unit == 2;
        check_any(&connected_structure(&attempts, LAYERS), &config, exact, true)?;
    }
}

proptest! {
    #![proptest_config(cases_seeded(20_000, 1))]

    /// Units only where no single brick works: at every unit step of a returned plan, no
    /// single brick that passes rules 1–4 in that state leads to a complete disassembly.
    /// Regression: it failed rarely (about 1 case in 20000) when the planner minimised units
    /// over the whole order, so it runs 20000 cases on a seed that found one; see
    /// `plan_rules::regression_unit_used_where_a_single_brick_leads_on`.
    #[test]
    fn regression_units_only_where_no_single_brick_works(
        attempts in vec((0..SIZES.len(), 0..GRID, 0..GRID, 0..LAYERS), 1..16),
        config in configs(&[2, 3]),
    ) {
        let bricks = connected_structure(&attempts, LAYERS);
        let (_, out) = run(&bricks, &config);
        if out.status != Status::Feasible {
            return Ok(());
        }
        let mut o = oracle::Oracle::new(&bricks, &config, PITCH);
        // The disassembly state in which a step's bricks come out = the bricks built by the
        // end of that assembly step.
        let mut state: u64 = 0;
        for step in &out.steps {
            let unit: Vec<usize> = if step.subassembly.is_empty() {
                vec![step.brick]
            } else {
                step.subassembly.clone()
            };
            for &u in &unit {
                state |= 1u64 << u;
            }
            if !step.subassembly.is_empty() {
                for p in 0..bricks.len() {
                    if state & (1u64 << p) != 0 && o.single_ok(state, p) {
                        prop_assert!(
                            !o.solve_from(state & !(1u64 << p)),
                            "unit {:?} used where single brick {} works; bricks {:?}",
                            step.subassembly, p, bricks
                        );
                    }
                }
            }
        }
    }
}
