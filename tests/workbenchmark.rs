//! The 400 tasks of the reference benchmark (`../shared/external/workbenchmark/`): the planner
//! must reproduce the feasibility counts of an exhaustive search over the contract's rules,
//! and explain every infeasible verdict brick by brick.

use std::path::PathBuf;

#[path = "support/validator.rs"]
mod validator;

use duplo_batch::model::{Catalog, TargetSpec};
use duplo_batch::plan::{
    GraspMode, Outcome, PlanConfig, Rule, Stability, Status, name_ranks, plan_structure,
};

fn tasks(tier: u32) -> Vec<(PathBuf, TargetSpec)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!(
        "../shared/external/workbenchmark/benchmark_tasks/tier{tier}"
    ));
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 100, "tier {tier}");
    files
        .into_iter()
        .map(|f| {
            let text = std::fs::read_to_string(&f).unwrap();
            let spec = TargetSpec::from_yaml(&text, Catalog::embedded())
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            (f, spec)
        })
        .collect()
}

fn plan_all(specs: &[(PathBuf, TargetSpec)], config: &PlanConfig) -> Vec<Outcome> {
    specs
        .iter()
        .map(|(_, s)| plan_structure(&s.structure(), &name_ranks(s), config, s.stud_pitch_m))
        .collect()
}

fn with_units(max_unit: usize) -> PlanConfig {
    PlanConfig {
        max_unit,
        ..PlanConfig::default()
    }
}

fn feasible(outcomes: &[Outcome]) -> usize {
    outcomes.iter().filter(|o| o.is_feasible()).count()
}

/// A feasible plan passes the independent validator (every brick once, rules 1-5 at every
/// step); an infeasible verdict explains every brick left.
fn check_explained(spec: &TargetSpec, config: &PlanConfig, outcome: &Outcome) {
    match outcome.status {
        Status::Feasible => {
            validator::validate(&spec.structure(), config, spec.stud_pitch_m, outcome)
                .unwrap_or_else(|e| panic!("invalid plan: {e}"));
            let mut placed: Vec<usize> = outcome
                .steps
                .iter()
                .flat_map(|s| s.placed().to_vec())
                .collect();
            placed.sort_unstable();
            assert_eq!(placed, (0..spec.bricks.len()).collect::<Vec<_>>());
        }
        Status::Infeasible => {
            assert!(!outcome.stuck.is_empty());
            let mut explained: Vec<usize> = outcome.reasons.iter().map(|r| r.brick).collect();
            explained.sort_unstable();
            assert_eq!(explained, outcome.stuck);
            for r in &outcome.reasons {
                if matches!(r.rule, Rule::Covered | Rule::Grasp) {
                    assert!(
                        !r.blocked_by.is_empty(),
                        "{} has no blockers",
                        spec.bricks[r.brick].name
                    );
                }
            }
        }
        Status::LimitReached => panic!("no verdict"),
    }
}

#[test]
fn counts_with_units_of_two_match_the_exhaustive_search() {
    let expected = [(1, 100, 0), (2, 100, 0), (3, 97, 28), (4, 46, 23)];
    for (tier, want, want_needing_unit) in expected {
        let specs = tasks(tier);
        let two = plan_all(&specs, &with_units(2));
        let one = plan_all(&specs, &with_units(1));
        let three = plan_all(&specs, &with_units(3));
        assert_eq!(feasible(&two), want, "tier {tier} with --max-unit 2");
        let needing: usize = one
            .iter()
            .zip(&two)
            .filter(|(a, b)| !a.is_feasible() && b.is_feasible())
            .count();
        assert_eq!(
            needing, want_needing_unit,
            "tier {tier}: feasible only through a unit"
        );
        for (((path, spec), small), big) in specs.iter().zip(&two).zip(&three) {
            assert!(
                !small.is_feasible() || big.is_feasible(),
                "{}: --max-unit 3 lost it",
                path.display()
            );
            check_explained(spec, &with_units(2), small);
            check_explained(spec, &with_units(3), big);
            // A unit is only used where no single-brick order exists.
            let singles = one[specs.iter().position(|(p, _)| p == path).unwrap()].is_feasible();
            assert_eq!(
                singles,
                small.is_feasible() && small.units() == 0,
                "{}",
                path.display()
            );
        }
    }
}

#[test]
fn all_400_with_short_grasps_and_the_footprint_hull() {
    let config = PlanConfig {
        max_unit: 2,
        grasps: GraspMode::All,
        stability: Stability::FootprintHull,
        ..PlanConfig::default()
    };
    for tier in 1..=4 {
        let specs = tasks(tier);
        let outcomes = plan_all(&specs, &config);
        assert_eq!(feasible(&outcomes), 100, "tier {tier}");
        for ((_, spec), o) in specs.iter().zip(&outcomes) {
            check_explained(spec, &config, o);
        }
    }
}
