//! The committed structures in `datasets/structures/` are what the generator makes (so one
//! documented command regenerates them) and all of them are feasible under the defaults.

use std::path::PathBuf;

use duplo_batch::model::{Catalog, TargetSpec};
use duplo_batch::plan::generate::{Family, family_structure, tier_structures};
use duplo_batch::plan::{PlanConfig, plan};

/// The seed the committed tier sets were made with (README: `structures --seed 2026`).
const SEED: u64 = 2026;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("datasets/structures")
}

#[test]
fn tier_sets_regenerate_byte_for_byte_and_are_feasible() {
    for tier in 1..=4 {
        let specs = tier_structures(tier, 30, SEED, Catalog::embedded()).unwrap();
        for (i, spec) in specs.iter().enumerate() {
            let path = root().join(format!("tier{tier}/task_{:03}.yaml", i + 1));
            let committed = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(committed, spec.to_reference_yaml(), "{}", path.display());
            let parsed = TargetSpec::from_yaml(&committed, Catalog::embedded()).unwrap();
            assert_eq!(
                &parsed.bricks,
                &spec.bricks,
                "{} parses back to itself",
                path.display()
            );
            assert!(
                plan(&parsed, &PlanConfig::default()).is_feasible(),
                "{}",
                path.display()
            );
        }
        let files = std::fs::read_dir(root().join(format!("tier{tier}")))
            .unwrap()
            .count();
        assert_eq!(
            files, 30,
            "tier {tier} holds exactly the 30 generated specs"
        );
    }
}

#[test]
fn large_families_regenerate_and_are_feasible() {
    for family in [Family::Wall, Family::Pyramid, Family::Tower] {
        for n in [10, 100, 1000] {
            let spec = family_structure(family, n, Catalog::embedded()).unwrap();
            let path = root().join(format!("large/{}-{n}.yaml", family.name()));
            let committed = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(committed, spec.to_reference_yaml(), "{}", path.display());
            assert!(
                plan(&spec, &PlanConfig::default()).is_feasible(),
                "{}",
                path.display()
            );
        }
    }
}
