//! The failure gallery's cases: which steps show each failure mode, and their images.
//!
//! Per failure label, up to [`CASES_PER_MODE`] of its rows: primary labels before secondary
//! ones, then the rows whose measured value lies furthest from its threshold (the factor
//! between them either way, `|ln(|value| / |threshold|)|`, a zero value counting as furthest,
//! rows without both last), then by run id and step. The recording is the manifest's input for
//! the run (the runs table's path when that one is gone); the pipeline file is the runs
//! table's when it names a file that exists (embedded pipelines: none). A case that does not
//! render keeps its error, and the report goes on.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::gallery::{GalleryCase, GalleryImage, render_case};
use super::read::{Batch, Failure};
use super::tables::{label_order, tier_name};
use crate::model::Catalog;
use crate::progress::Progress;

/// Cases shown per failure mode.
pub const CASES_PER_MODE: usize = 3;

/// A case of the gallery with its image or why there is none.
pub struct Shown {
    pub case: GalleryCase,
    pub tier: Option<String>,
    pub primary: bool,
    pub image: Result<GalleryImage, String>,
}

/// The gallery's cases by failure mode, in the reference's order.
pub struct Gallery {
    pub modes: Vec<(String, Vec<Shown>)>,
}

/// How far a label's value lies from its threshold (larger: more representative).
pub fn severity(f: &Failure) -> f64 {
    match (f.value, f.threshold) {
        (Some(v), Some(t)) if t != 0.0 && v.is_finite() && t.is_finite() => {
            if v == 0.0 {
                f64::INFINITY
            } else {
                (v.abs() / t.abs()).ln().abs()
            }
        }
        _ => f64::NEG_INFINITY,
    }
}

/// Up to [`CASES_PER_MODE`] failure rows per label, most representative first.
pub fn choose(batch: &Batch) -> Vec<(String, Vec<&Failure>)> {
    let mut labels: Vec<&str> = batch.failures.iter().map(|f| f.label.as_str()).collect();
    labels.sort_by_key(|l| label_order(l));
    labels.dedup();
    labels
        .into_iter()
        .map(|label| {
            let mut rows: Vec<&Failure> =
                batch.failures.iter().filter(|f| f.label == label).collect();
            rows.sort_by(|a, b| {
                b.primary
                    .cmp(&a.primary)
                    .then(severity(b).total_cmp(&severity(a)))
                    .then((&a.run_id, a.step).cmp(&(&b.run_id, b.step)))
            });
            rows.truncate(CASES_PER_MODE);
            (label.to_string(), rows)
        })
        .collect()
}

/// The recording of a run: the manifest's input, else the runs table's path.
fn recording_of(batch: &Batch, run_id: &str) -> PathBuf {
    let from_manifest = batch.input_of(run_id).map(|m| PathBuf::from(&m.input));
    let from_runs = batch
        .runs
        .iter()
        .find(|r| r.run_id == run_id)
        .map(|r| PathBuf::from(&r.recording));
    match (from_manifest, from_runs) {
        (Some(m), Some(r)) if !m.exists() && r.exists() => r,
        (Some(m), _) => m,
        (None, Some(r)) => r,
        (None, None) => PathBuf::new(),
    }
}

/// The pipeline file of a run, when the runs table names one that exists.
fn pipeline_of(batch: &Batch, run_id: &str) -> Option<PathBuf> {
    let run = batch.runs.iter().find(|r| r.run_id == run_id)?;
    let path = Path::new(&run.pipeline);
    path.is_file().then(|| path.to_path_buf())
}

fn case_of(batch: &Batch, f: &Failure) -> GalleryCase {
    GalleryCase {
        recording: recording_of(batch, &f.run_id),
        run_id: f.run_id.clone(),
        step: f.step,
        brick: f.brick.clone(),
        label: f.label.clone(),
        value: f.value,
        threshold: f.threshold,
        unit: f.unit.clone(),
        evidence_time_ns: f.evidence_time_ns,
    }
}

/// Chooses the cases and renders them (in parallel), reporting each one done to `progress`.
pub fn gallery(batch: &Batch, catalog: &Catalog, progress: &dyn Progress) -> Gallery {
    let chosen = choose(batch);
    let total: usize = chosen.iter().map(|(_, rows)| rows.len()).sum();
    progress.start(total as u64, "gallery");
    let modes = chosen
        .into_iter()
        .map(|(label, rows)| {
            let shown = rows
                .par_iter()
                .map(|f| {
                    let case = case_of(batch, f);
                    let pipeline = pipeline_of(batch, &f.run_id);
                    let image =
                        render_case(&case, catalog, pipeline.as_deref()).map_err(|e| e.to_string());
                    progress.advance(1);
                    Shown {
                        case,
                        tier: f.tier.clone(),
                        primary: f.primary,
                        image,
                    }
                })
                .collect();
            (label, shown)
        })
        .collect();
    progress.finish();
    Gallery { modes }
}

/// A case's tier and whether its label is the step's primary one (`tier 3, primary label`).
pub fn context(shown: &Shown) -> String {
    let kind = if shown.primary {
        "primary"
    } else {
        "secondary"
    };
    format!("{}, {kind} label", tier_name(&shown.tier))
}

/// A case in words: run, tier, step, brick, the value against its threshold.
pub fn describe(shown: &Shown) -> String {
    let c = &shown.case;
    let short = &c.run_id[..c.run_id.len().min(12)];
    let measured = match (c.value, c.threshold) {
        (Some(v), Some(t)) => format!(", {v:.2} {} against {t:.2} {}", c.unit, c.unit),
        (Some(v), None) => format!(", {v:.2} {}", c.unit),
        _ => String::new(),
    };
    let kind = if shown.primary {
        "primary"
    } else {
        "secondary"
    };
    format!(
        "{}: run {short} ({}), step {}, brick {}{measured} ({kind})",
        c.label,
        tier_name(&shown.tier),
        c.step,
        c.brick
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn failure(value: Option<f64>, threshold: Option<f64>) -> Failure {
        Failure {
            run_id: "r".into(),
            tier: None,
            step: 0,
            brick: "b".into(),
            label: "small_part_tilt".into(),
            primary: true,
            value,
            threshold,
            unit: "deg".into(),
            evidence_time_ns: 0,
        }
    }

    #[test]
    fn severity_is_the_factor_from_the_threshold_either_way() {
        let above = severity(&failure(Some(10.0), Some(2.5)));
        let below = severity(&failure(Some(0.625), Some(2.5)));
        assert!((above - 4f64.ln()).abs() < 1e-12);
        assert!((below - 4f64.ln()).abs() < 1e-12);
        assert!(severity(&failure(Some(0.0), Some(8.0))).is_infinite());
        assert_eq!(severity(&failure(None, Some(8.0))), f64::NEG_INFINITY);
    }
}
