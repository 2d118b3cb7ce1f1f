//! `duplo-batch check OUT --expect FILE`: a batch's outcomes against an expectations file, for
//! CI on fixture logs. The file (YAML) names recordings (by file name, or a path suffix, or a
//! run id) and what each must show:
//!
//! ```yaml
//! runs:
//!   tier3-ur5-tilt-insertion.mcap:
//!     success: false                       # the run's success (runs table)
//!     labels: [small_part_tilt, incomplete_insertion]   # exactly the labels of its failures
//!     metrics:                             # bounds on the runs table's metrics
//!       execution_accuracy: {min: 0.5}
//!       planning_time_s: {max: 30}
//! ```
//!
//! Metrics a bound may name: [`METRICS`]; labels: replay's ([`crate::replay::labels`]). A
//! recording the batch lacks, or whose input failed there, differs. Runs of the batch that the
//! file does not name are listed as unchecked, never a difference.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::model::yaml::{YamlError, parse_yaml};
use crate::replay::labels::CAUSE_ORDER;

use super::ReportError;
use super::read::{Batch, ManifestEntry, Run, read_batch};

/// What a check could not do at all (the expectations file, the batch).
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error(transparent)]
    Read(#[from] crate::error::InputError),
    #[error("{}: {error}", path.display())]
    Yaml { path: PathBuf, error: YamlError },
    #[error("{}: runs.{recording}: {what}", path.display())]
    Expectation {
        path: PathBuf,
        recording: String,
        what: String,
    },
    #[error(transparent)]
    Batch(#[from] ReportError),
}

impl CheckError {
    /// Whether the input (the file, the batch), not the machine, is at fault.
    pub fn is_bad_input(&self) -> bool {
        match self {
            CheckError::Batch(e) => e.is_bad_input(),
            _ => true,
        }
    }
}

/// The metrics a bound may name, with how each is read from a run.
pub const METRICS: [(&str, fn(&Run) -> f64); 6] = [
    ("execution_accuracy", |r| r.execution_accuracy),
    ("planning_time_s", |r| r.planning_time_s),
    ("manipulation_time_s", |r| r.manipulation_time_s),
    ("stability_violation_rate", |r| r.stability_violation_rate),
    ("runtime_s", Run::runtime_s),
    ("steps", |r| f64::from(r.steps)),
];

/// The expectations file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expectations {
    pub runs: BTreeMap<String, Expected>,
}

/// What one recording must show.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expected {
    pub success: Option<bool>,
    pub labels: Option<Vec<String>>,
    #[serde(default)]
    pub metrics: BTreeMap<String, Bound>,
}

/// Bounds on one metric (inclusive).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bound {
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// A recording whose outcome differs.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    pub recording: String,
    pub run_id: Option<String>,
    /// Each thing that differs: what was expected and what was measured.
    pub problems: Vec<String>,
}

/// The check's result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CheckReport {
    pub expected: usize,
    pub differences: Vec<Difference>,
    /// Inputs of the batch the file does not name.
    pub unchecked: Vec<String>,
}

impl CheckReport {
    pub fn passed(&self) -> bool {
        self.differences.is_empty()
    }

    /// For the screen: the counts, then one line per differing recording.
    pub fn to_text(&self, expect: &Path) -> String {
        let mut text = format!(
            "check: {} recordings expected ({}), {} as expected, {} differ\n",
            self.expected,
            expect.display(),
            self.expected - self.differences.len(),
            self.differences.len()
        );
        for d in &self.differences {
            let id = d
                .run_id
                .as_deref()
                .map(|id| format!(" (run {})", id.get(..12).unwrap_or(id)))
                .unwrap_or_default();
            text.push_str(&format!(
                "differs: {}{id}: {}\n",
                d.recording,
                d.problems.join("; ")
            ));
        }
        if !self.unchecked.is_empty() {
            text.push_str(&format!(
                "unchecked (no expectations): {}\n",
                self.unchecked.join(", ")
            ));
        }
        text
    }
}

/// Reads and validates the expectations file at `path`.
pub fn read_expectations(path: &Path) -> Result<Expectations, CheckError> {
    let text = crate::error::read_text(path)?;
    let file: Expectations = parse_yaml(&text).map_err(|error| CheckError::Yaml {
        path: path.to_path_buf(),
        error,
    })?;
    for (recording, expected) in &file.runs {
        validate(path, recording, expected)?;
    }
    Ok(file)
}

fn validate(path: &Path, recording: &str, expected: &Expected) -> Result<(), CheckError> {
    let bad = |what: String| CheckError::Expectation {
        path: path.to_path_buf(),
        recording: recording.to_string(),
        what,
    };
    let known: Vec<&str> = CAUSE_ORDER.iter().map(|l| l.name()).collect();
    for label in expected.labels.iter().flatten() {
        if !known.contains(&label.as_str()) {
            return Err(bad(format!(
                "unknown label {label:?} (known: {})",
                known.join(", ")
            )));
        }
    }
    for (name, bound) in &expected.metrics {
        if !METRICS.iter().any(|(m, _)| m == name) {
            let names: Vec<&str> = METRICS.iter().map(|(m, _)| *m).collect();
            return Err(bad(format!(
                "unknown metric {name:?} (known: {})",
                names.join(", ")
            )));
        }
        if bound.min.is_none() && bound.max.is_none() {
            return Err(bad(format!("metrics.{name}: give min, max or both")));
        }
    }
    Ok(())
}

/// Checks the batch at `out` against the expectations file at `expect`.
pub fn check(out: &Path, expect: &Path) -> Result<CheckReport, CheckError> {
    let expectations = read_expectations(expect)?;
    let batch = read_batch(out)?;
    Ok(compare(&batch, &expectations))
}

/// Every named recording against the batch.
pub fn compare(batch: &Batch, expectations: &Expectations) -> CheckReport {
    let mut report = CheckReport {
        expected: expectations.runs.len(),
        ..CheckReport::default()
    };
    let mut named = BTreeSet::new();
    for (recording, expected) in &expectations.runs {
        let entries: Vec<&ManifestEntry> = batch
            .manifest
            .iter()
            .filter(|m| names(recording, m))
            .collect();
        named.extend(entries.iter().map(|m| m.input.clone()));
        let (run_id, problems) = match entries.as_slice() {
            [] => (None, vec!["not in the batch".to_string()]),
            [entry] => outcome(batch, entry, expected),
            several => (
                None,
                vec![format!(
                    "names {} inputs of the batch ({}): name one",
                    several.len(),
                    several
                        .iter()
                        .map(|m| m.input.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )],
            ),
        };
        if !problems.is_empty() {
            report.differences.push(Difference {
                recording: recording.clone(),
                run_id,
                problems,
            });
        }
    }
    report.unchecked = batch
        .manifest
        .iter()
        .filter(|m| !named.contains(&m.input))
        .map(|m| m.input.clone())
        .collect();
    report
}

/// Whether the expectations key `recording` names the manifest entry: its run id, its input,
/// a path suffix of it or its file name.
fn names(recording: &str, entry: &ManifestEntry) -> bool {
    let input = Path::new(&entry.input);
    entry.run_id.as_deref() == Some(recording)
        || entry.input == recording
        || input.ends_with(recording)
}

/// The run id of the entry's run and what differs from `expected`.
fn outcome(
    batch: &Batch,
    entry: &ManifestEntry,
    expected: &Expected,
) -> (Option<String>, Vec<String>) {
    let id = entry.run_id.clone();
    if entry.status == "error" {
        let why = entry.error.as_deref().unwrap_or("no message");
        return (id, vec![format!("failed in the batch: {why}")]);
    }
    let Some(run) = id
        .as_deref()
        .and_then(|id| batch.runs.iter().find(|r| r.run_id == id))
    else {
        return (id, vec![format!("no runs row (status {})", entry.status)]);
    };
    let mut problems = Vec::new();
    if let Some(want) = expected.success
        && want != run.success
    {
        problems.push(format!(
            "success: expected {want}, measured {}",
            run.success
        ));
    }
    if let Some(want) = &expected.labels {
        let want: BTreeSet<&str> = want.iter().map(String::as_str).collect();
        let got: BTreeSet<&str> = batch
            .failures
            .iter()
            .filter(|f| f.run_id == run.run_id)
            .map(|f| f.label.as_str())
            .collect();
        if want != got {
            problems.push(label_difference(&want, &got));
        }
    }
    for (name, bound) in &expected.metrics {
        let Some((_, read)) = METRICS.iter().find(|(m, _)| m == name) else {
            continue;
        };
        let value = read(run);
        if let Some(problem) = bound_problem(name, bound, value) {
            problems.push(problem);
        }
    }
    (id, problems)
}

fn label_difference(want: &BTreeSet<&str>, got: &BTreeSet<&str>) -> String {
    let list = |s: &BTreeSet<&str>| {
        if s.is_empty() {
            "none".to_string()
        } else {
            s.iter().copied().collect::<Vec<_>>().join(", ")
        }
    };
    let missing: BTreeSet<&str> = want.difference(got).copied().collect();
    let extra: BTreeSet<&str> = got.difference(want).copied().collect();
    let mut detail = Vec::new();
    if !missing.is_empty() {
        detail.push(format!("missing {}", list(&missing)));
    }
    if !extra.is_empty() {
        detail.push(format!("extra {}", list(&extra)));
    }
    format!(
        "labels: expected {}, measured {} ({})",
        list(want),
        list(got),
        detail.join(", ")
    )
}

fn bound_problem(name: &str, bound: &Bound, value: f64) -> Option<String> {
    let below = bound.min.is_some_and(|m| !(value >= m));
    let above = bound.max.is_some_and(|m| !(value <= m));
    if !(below || above) {
        return None;
    }
    let range = match (bound.min, bound.max) {
        (Some(lo), Some(hi)) => format!("between {lo} and {hi}"),
        (Some(lo), None) => format!("at least {lo}"),
        (None, Some(hi)) => format!("at most {hi}"),
        (None, None) => String::new(),
    };
    Some(format!("{name}: expected {range}, measured {value:.4}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_say_what_was_expected_and_measured() {
        let b = Bound {
            min: Some(0.5),
            max: Some(1.0),
        };
        assert_eq!(bound_problem("x", &b, 0.75), None);
        assert_eq!(
            bound_problem("x", &b, 0.25).unwrap(),
            "x: expected between 0.5 and 1, measured 0.2500"
        );
        let nan = Bound {
            min: None,
            max: Some(3.0),
        };
        assert!(
            bound_problem("x", &nan, f64::NAN).is_some(),
            "NaN is never within"
        );
    }

    #[test]
    fn label_sets_name_what_is_missing_and_extra() {
        let want: BTreeSet<&str> = ["a", "b"].into();
        let got: BTreeSet<&str> = ["b", "c"].into();
        assert_eq!(
            label_difference(&want, &got),
            "labels: expected a, b, measured b, c (missing a, extra c)"
        );
        assert_eq!(
            label_difference(&BTreeSet::new(), &["c"].into()),
            "labels: expected none, measured c (extra c)"
        );
    }
}
