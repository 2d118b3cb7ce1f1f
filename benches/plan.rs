//! Planning time against brick count: the reference 7-brick structure, and the large families
//! (staggered wall, stepped pyramid, towers with bridges) at 10, 100 and 1000 bricks.
//! Figures go to `reports/benchmarks.md` (`cargo bench --bench plan`).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use duplo_batch::model::{Catalog, TargetSpec};
use duplo_batch::plan::generate::{Family, family_structure};
use duplo_batch::plan::{PlanConfig, name_ranks, plan_structure};
use std::hint::black_box;

fn bench_spec(c: &mut Criterion, group: &str, id: BenchmarkId, spec: &TargetSpec) {
    let structure = spec.structure();
    let ranks = name_ranks(spec);
    let config = PlanConfig::default();
    c.benchmark_group(group)
        .bench_with_input(id, &structure, |b, s| {
            b.iter(|| {
                let outcome = plan_structure(black_box(s), &ranks, &config, spec.stud_pitch_m);
                assert!(outcome.is_feasible());
                outcome
            })
        });
}

fn planning(c: &mut Criterion) {
    let catalog = Catalog::embedded();
    let reference =
        TargetSpec::from_yaml(duplo_batch::REFERENCE_7_YAML, catalog).expect("reference-7 parses");
    bench_spec(c, "plan", BenchmarkId::new("reference", 7), &reference);
    for family in [Family::Wall, Family::Pyramid, Family::Tower] {
        for n in [10, 100, 1000] {
            let spec = family_structure(family, n, catalog).expect("family structure");
            bench_spec(c, "plan", BenchmarkId::new(family.name(), n), &spec);
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2));
    targets = planning
}
criterion_main!(benches);
