//! `plan DIR`: every target spec under a folder planned, the bad ones kept as entries with their
//! error, counted per folder and in all; rendered as text (a verdict a line), JSON or YAML.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_INFEASIBLE, InputError, one_line};
use crate::model::{Catalog, read_spec};

use super::{PlanConfig, PlanReport, Status, plan};

/// One spec of the folder: its plan, or why it could not be read.
#[derive(Debug)]
pub struct FolderEntry {
    pub spec: PathBuf,
    pub outcome: Result<PlanReport, InputError>,
}

/// Counts of verdicts.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Tally {
    pub feasible: usize,
    /// Feasible specs whose order uses a subassembly.
    pub with_units: usize,
    pub infeasible: usize,
    pub no_verdict: usize,
    pub bad: usize,
}

impl Tally {
    pub fn total(&self) -> usize {
        self.feasible + self.infeasible + self.no_verdict + self.bad
    }

    fn count(&mut self, outcome: &Result<PlanReport, InputError>) {
        match outcome {
            Err(_) => self.bad += 1,
            Ok(r) => match r.status {
                Status::Feasible => {
                    self.feasible += 1;
                    self.with_units += usize::from(r.units > 0);
                }
                Status::Infeasible => self.infeasible += 1,
                Status::LimitReached => self.no_verdict += 1,
            },
        }
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} specs: {} feasible ({} with a subassembly), {} infeasible, {} without verdict, {} bad input",
            self.total(),
            self.feasible,
            self.with_units,
            self.infeasible,
            self.no_verdict,
            self.bad
        )
    }
}

/// Every spec of a folder, planned.
#[derive(Debug)]
pub struct FolderPlan {
    pub dir: PathBuf,
    pub entries: Vec<FolderEntry>,
}

/// How an entry serialises: `{spec, plan}` or `{spec, error}`.
#[derive(Serialize)]
#[serde(untagged)]
enum EntryOut<'a> {
    Plan { spec: String, plan: &'a PlanReport },
    Error { spec: String, error: String },
}

impl FolderPlan {
    /// Counts per folder that holds specs, and in all.
    pub fn tallies(&self) -> (BTreeMap<&Path, Tally>, Tally) {
        let mut by_folder: BTreeMap<&Path, Tally> = BTreeMap::new();
        let mut total = Tally::default();
        for e in &self.entries {
            let folder = e.spec.parent().unwrap_or(&self.dir);
            by_folder.entry(folder).or_default().count(&e.outcome);
            total.count(&e.outcome);
        }
        (by_folder, total)
    }

    /// 2 when a spec was bad, else 1 when a search gave no verdict, else 3 when a structure is
    /// infeasible, else 0.
    pub fn exit_code(&self) -> u8 {
        let (_, total) = self.tallies();
        if total.bad > 0 {
            EXIT_BAD_INPUT
        } else if total.no_verdict > 0 {
            EXIT_FAILURE
        } else if total.infeasible > 0 {
            EXIT_INFEASIBLE
        } else {
            0
        }
    }

    /// A verdict a line, then the counts per folder (when more than one) and in all.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        for e in &self.entries {
            out.push_str(&format!(
                "{}: {}\n",
                e.spec.display(),
                verdict_line(&e.outcome)
            ));
        }
        let (by_folder, total) = self.tallies();
        if by_folder.len() > 1 {
            for (folder, tally) in &by_folder {
                out.push_str(&format!("{}: {tally}\n", folder.display()));
            }
        }
        out.push_str(&format!("total: {total}\n"));
        out
    }

    fn entries_out(&self) -> Vec<EntryOut<'_>> {
        self.entries
            .iter()
            .map(|e| {
                let spec = e.spec.display().to_string();
                match &e.outcome {
                    Ok(plan) => EntryOut::Plan { spec, plan },
                    Err(err) => EntryOut::Error {
                        spec,
                        error: one_line(err),
                    },
                }
            })
            .collect()
    }

    /// A JSON array: `{"spec": PATH, "plan": {…}}` or `{"spec": PATH, "error": "…"}` per spec.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.entries_out()).expect("plans serialise")
    }

    /// The same list as YAML.
    pub fn to_yaml(&self) -> String {
        serde_saphyr::to_string(&self.entries_out()).expect("plans serialise")
    }
}

fn verdict_line(outcome: &Result<PlanReport, InputError>) -> String {
    match outcome {
        Err(e) => format!("bad input: {}", spec_error_text(e)),
        Ok(r) if r.status == Status::Feasible => format!(
            "feasible, {} steps, {} with a subassembly",
            r.steps.len(),
            r.units
        ),
        Ok(r) => format!("{}, stuck with {} bricks", r.status, r.stuck.len()),
    }
}

/// A bad spec's error without its path (the line already starts with it).
fn spec_error_text(e: &InputError) -> String {
    match e {
        InputError::Spec { error, .. } => one_line(error),
        InputError::Read { error, .. } => format!("cannot read: {error}"),
        other => one_line(other),
    }
}

/// Every `.yaml`/`.yml` file under `dir` (recursively), sorted.
pub fn spec_files(dir: &Path) -> Result<Vec<PathBuf>, InputError> {
    if !dir.is_dir() {
        return Err(InputError::NoFolder {
            path: dir.to_path_buf(),
        });
    }
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| InputError::read(&d, e))?;
        for entry in entries {
            let path = entry.map_err(|e| InputError::read(&d, e))?.path();
            if path.is_dir() {
                stack.push(path);
            } else if matches!(
                path.extension().and_then(|e| e.to_str()),
                Some("yaml" | "yml")
            ) {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Plan every spec under `dir`. A folder without specs is an error (`EmptyFolder`).
pub fn plan_folder(
    dir: &Path,
    config: &PlanConfig,
    catalog: &Catalog,
) -> Result<FolderPlan, InputError> {
    let files = spec_files(dir)?;
    if files.is_empty() {
        return Err(InputError::EmptyFolder {
            path: dir.to_path_buf(),
            what: ".yaml specs",
        });
    }
    let entries = files
        .into_iter()
        .map(|spec| {
            let outcome = read_spec(&spec, catalog).map(|s| plan(&s, config));
            FolderEntry { spec, outcome }
        })
        .collect();
    Ok(FolderPlan {
        dir: dir.to_path_buf(),
        entries,
    })
}
