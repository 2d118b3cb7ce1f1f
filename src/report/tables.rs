//! The report's numbers, aggregated from a [`Batch`]: the tier table (the reference work's
//! Table 5.2 columns and Table 5.3's trials succeeded and mean runtime, per tier and on
//! average), failure modes per tier, attempts and retries per tier, phase durations, and the
//! label agreement of a batch made with `--evaluate`. Also `tables.json`, the tier table and
//! failure modes for scripts.
//!
//! Definitions:
//! - every tier column is the mean over the tier's runs of the `runs` column of the same name;
//!   `runtime_s` (the full pipeline's runtime) is the run's whole duration, `end - start`
//!   ([`Run::runtime_s`]); `success_rate` is `succeeded / runs` (the `success` column);
//! - the average row pools every run of the batch (with equal runs per tier, as in the
//!   reference, this is the mean of the tier rows);
//! - a failure mode's `count` is every label of it (primary and secondary) in the tier, `runs`
//!   the tier's runs with at least one, `rate_per_run` = count / the tier's runs and
//!   `rate_per_step` = count / the tier's executed steps.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

use super::read::{Batch, Run};
use crate::replay::Label;
use crate::replay::phases::State;

/// The tier table's columns for a set of runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub runs: usize,
    pub succeeded: usize,
    pub success_rate: f64,
    pub execution_accuracy: f64,
    pub planning_time_s: f64,
    pub manipulation_time_s: f64,
    pub stability_violation_rate: f64,
    pub runtime_s: f64,
}

/// A row of the tier table: a tier (`None`: runs whose recording names no tier) or the average.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TierRow {
    pub tier: Option<String>,
    #[serde(flatten)]
    pub metrics: Metrics,
}

/// One failure mode in one tier.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureMode {
    pub tier: Option<String>,
    pub label: String,
    pub count: usize,
    pub runs: usize,
    pub rate_per_run: f64,
    #[serde(skip)]
    pub primary: usize,
    #[serde(skip)]
    pub rate_per_step: f64,
}

/// Attempts and retries of one tier's steps.
#[derive(Debug, Clone, PartialEq)]
pub struct Attempts {
    pub tier: Option<String>,
    pub steps: usize,
    pub attempts: u64,
    /// Attempts beyond the first, summed.
    pub retries: u64,
    pub steps_retried: usize,
    /// Steps by attempts: 1, 2, 3 or more.
    pub by_attempts: [usize; 3],
    /// Steps by outcome (completed, grasp_failed, ...).
    pub outcomes: BTreeMap<String, usize>,
}

/// Durations of one phase over every attempt of every run.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseStats {
    pub phase: String,
    pub count: usize,
    pub mean_s: f64,
    pub min_s: f64,
    pub q1_s: f64,
    pub median_s: f64,
    pub q3_s: f64,
    pub max_s: f64,
    pub total_s: f64,
}

/// Replay's primary label against the ground truth's, per tier (batches made with `--evaluate`).
#[derive(Debug, Clone, PartialEq)]
pub struct Agreement {
    pub tier: Option<String>,
    pub steps: usize,
    pub agree: usize,
}

/// Every table of one batch.
#[derive(Debug, Clone)]
pub struct Tables {
    pub tiers: Vec<TierRow>,
    pub average: TierRow,
    pub failure_modes: Vec<FailureMode>,
    pub attempts: Vec<Attempts>,
    pub phases: Vec<PhaseStats>,
    pub agreement: Option<Vec<Agreement>>,
    /// Runs per robot.
    pub robots: BTreeMap<String, usize>,
}

/// The tables of `batch`.
pub fn aggregate(batch: &Batch) -> Tables {
    let by_tier = runs_by_tier(&batch.runs);
    Tables {
        tiers: by_tier
            .iter()
            .map(|(key, runs)| TierRow {
                tier: key.tier(),
                metrics: metrics(runs),
            })
            .collect(),
        average: TierRow {
            tier: Some("average".into()),
            metrics: metrics(&batch.runs.iter().collect::<Vec<_>>()),
        },
        failure_modes: failure_modes(batch, &by_tier),
        attempts: attempts(batch, &by_tier),
        phases: phase_stats(batch),
        agreement: batch.evaluation.as_ref().map(|e| agreement(e, &by_tier)),
        robots: robots(&batch.runs),
    }
}

/// A tier as a sort key: numbered tiers in order, then named ones, then none.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct TierKey(bool, u64, String);

impl TierKey {
    pub fn of(tier: &Option<String>) -> TierKey {
        match tier {
            Some(t) => TierKey(false, t.parse().unwrap_or(u64::MAX), t.clone()),
            None => TierKey(true, u64::MAX, String::new()),
        }
    }

    pub fn tier(&self) -> Option<String> {
        (!self.0).then(|| self.2.clone())
    }
}

/// A tier's name in tables and figures.
pub fn tier_name(tier: &Option<String>) -> String {
    match tier.as_deref() {
        Some("average") => "average".into(),
        Some(t) => format!("tier {t}"),
        None => "no tier".into(),
    }
}

fn runs_by_tier(runs: &[Run]) -> BTreeMap<TierKey, Vec<&Run>> {
    let mut by: BTreeMap<TierKey, Vec<&Run>> = BTreeMap::new();
    for run in runs {
        by.entry(TierKey::of(&run.tier)).or_default().push(run);
    }
    by
}

fn robots(runs: &[Run]) -> BTreeMap<String, usize> {
    let mut by = BTreeMap::new();
    for run in runs {
        let name = run.robot.clone().unwrap_or_else(|| "none".into());
        *by.entry(name).or_insert(0) += 1;
    }
    by
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (n, sum) = values.fold((0usize, 0.0), |(n, s), v| (n + 1, s + v));
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// The tier table's columns over `runs`.
pub fn metrics(runs: &[&Run]) -> Metrics {
    let succeeded = runs.iter().filter(|r| r.success).count();
    Metrics {
        runs: runs.len(),
        succeeded,
        success_rate: if runs.is_empty() {
            f64::NAN
        } else {
            succeeded as f64 / runs.len() as f64
        },
        execution_accuracy: mean(runs.iter().map(|r| r.execution_accuracy)),
        planning_time_s: mean(runs.iter().map(|r| r.planning_time_s)),
        manipulation_time_s: mean(runs.iter().map(|r| r.manipulation_time_s)),
        stability_violation_rate: mean(runs.iter().map(|r| r.stability_violation_rate)),
        runtime_s: mean(runs.iter().map(|r| r.runtime_s())),
    }
}

/// Labels in the order of the reference's error analysis (the [`Label`] order), unknown
/// names after them.
pub fn label_order(name: &str) -> (usize, String) {
    let rank = Label::from_name(name)
        .and_then(|l| {
            let mut all = Label::ALL;
            all.sort();
            all.iter().position(|x| *x == l)
        })
        .unwrap_or(usize::MAX);
    (rank, name.to_string())
}

/// Phases in the state machine's order, unknown names after them.
pub fn phase_order(name: &str) -> (usize, String) {
    let rank = State::from_name(name).map_or(usize::MAX, |s| s as usize);
    (rank, name.to_string())
}

fn failure_modes(batch: &Batch, by_tier: &BTreeMap<TierKey, Vec<&Run>>) -> Vec<FailureMode> {
    // (tier, label) -> (count, primary, runs with it)
    type Tally<'a> = (usize, usize, BTreeSet<&'a str>);
    let mut tally: BTreeMap<(TierKey, (usize, String)), Tally> = BTreeMap::new();
    for f in &batch.failures {
        let entry = tally
            .entry((TierKey::of(&f.tier), label_order(&f.label)))
            .or_default();
        entry.0 += 1;
        entry.1 += usize::from(f.primary);
        entry.2.insert(&f.run_id);
    }
    let steps = steps_by_tier(batch);
    tally
        .into_iter()
        .map(|((tier, (_, label)), (count, primary, runs))| {
            let tier_runs = by_tier.get(&tier).map_or(0, Vec::len);
            let tier_steps = steps.get(&tier).copied().unwrap_or(0);
            FailureMode {
                tier: tier.tier(),
                label,
                count,
                runs: runs.len(),
                rate_per_run: ratio(count, tier_runs),
                primary,
                rate_per_step: ratio(count, tier_steps),
            }
        })
        .collect()
}

fn steps_by_tier(batch: &Batch) -> BTreeMap<TierKey, usize> {
    let mut by = BTreeMap::new();
    for s in &batch.steps {
        *by.entry(TierKey::of(&s.tier)).or_insert(0) += 1;
    }
    by
}

fn ratio(n: usize, d: usize) -> f64 {
    if d == 0 {
        f64::NAN
    } else {
        n as f64 / d as f64
    }
}

fn attempts(batch: &Batch, by_tier: &BTreeMap<TierKey, Vec<&Run>>) -> Vec<Attempts> {
    let mut by: BTreeMap<TierKey, Attempts> = by_tier
        .keys()
        .map(|k| {
            let empty = Attempts {
                tier: k.tier(),
                steps: 0,
                attempts: 0,
                retries: 0,
                steps_retried: 0,
                by_attempts: [0; 3],
                outcomes: BTreeMap::new(),
            };
            (k.clone(), empty)
        })
        .collect();
    for s in &batch.steps {
        let Some(a) = by.get_mut(&TierKey::of(&s.tier)) else {
            continue;
        };
        a.steps += 1;
        a.attempts += u64::from(s.attempts);
        a.retries += u64::from(s.attempts.saturating_sub(1));
        a.steps_retried += usize::from(s.attempts > 1);
        a.by_attempts[(s.attempts.max(1) as usize - 1).min(2)] += 1;
        *a.outcomes.entry(s.outcome.clone()).or_insert(0) += 1;
    }
    by.into_values().collect()
}

fn phase_stats(batch: &Batch) -> Vec<PhaseStats> {
    let mut by: BTreeMap<(usize, String), Vec<f64>> = BTreeMap::new();
    for p in &batch.phases {
        by.entry(phase_order(&p.phase))
            .or_default()
            .push(p.duration_s);
    }
    by.into_iter()
        .map(|((_, phase), mut d)| {
            d.sort_by(f64::total_cmp);
            PhaseStats {
                phase,
                count: d.len(),
                mean_s: mean(d.iter().copied()),
                min_s: quantile(&d, 0.0),
                q1_s: quantile(&d, 0.25),
                median_s: quantile(&d, 0.5),
                q3_s: quantile(&d, 0.75),
                max_s: quantile(&d, 1.0),
                total_s: d.iter().sum(),
            }
        })
        .collect()
}

/// The `q` quantile of sorted values, linearly interpolated (numpy's default); NaN when empty.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let Some(last) = sorted.len().checked_sub(1) else {
        return f64::NAN;
    };
    let pos = q.clamp(0.0, 1.0) * last as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

fn agreement(
    evaluation: &[super::read::EvaluationStep],
    by_tier: &BTreeMap<TierKey, Vec<&Run>>,
) -> Vec<Agreement> {
    let mut by: BTreeMap<TierKey, Agreement> = BTreeMap::new();
    for e in evaluation {
        let key = TierKey::of(&e.tier);
        if !by_tier.contains_key(&key) {
            continue;
        }
        let a = by.entry(key).or_insert_with(|| Agreement {
            tier: e.tier.clone(),
            steps: 0,
            agree: 0,
        });
        a.steps += 1;
        a.agree += usize::from(e.truth_label == e.predicted_label);
    }
    by.into_values().collect()
}

/// `tables.json`: the tier table, its average and the failure modes (and, with a baseline,
/// the same of the baseline under `"baseline"`).
pub fn tables_json(tables: &Tables, baseline: Option<&Tables>) -> serde_json::Value {
    let one = |t: &Tables| {
        serde_json::json!({
            "tiers": t.tiers,
            "average": t.average,
            "failure_modes": t.failure_modes,
        })
    };
    let mut json = one(tables);
    if let (Some(b), Some(map)) = (baseline, json.as_object_mut()) {
        map.insert("baseline".into(), one(b));
    }
    json
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 0.25), 1.75);
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn tiers_sort_by_number_and_none_last() {
        let mut keys = [
            TierKey::of(&None),
            TierKey::of(&Some("10".into())),
            TierKey::of(&Some("2".into())),
        ];
        keys.sort();
        let names: Vec<_> = keys.iter().map(|k| tier_name(&k.tier())).collect();
        assert_eq!(names, ["tier 2", "tier 10", "no tier"]);
    }

    #[test]
    fn the_reference_modes_come_first() {
        let mut labels = ["timeout", "zzz", "small_part_tilt", "high_grasp_point"];
        labels.sort_by_key(|l| label_order(l));
        assert_eq!(
            labels,
            ["small_part_tilt", "high_grasp_point", "timeout", "zzz"]
        );
    }
}
