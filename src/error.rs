//! What every command does with an error: the exit code, chosen here and nowhere else from the
//! stages' typed errors (2 bad input, 3 infeasible plan, 1 anything else), and the one line the
//! user reads, in which each part of the error chain is said once.
//!
//! Also the errors of reading a user-named input (a spec, a catalog, a folder), which are the
//! user's input whatever the stage that asked for it.

use std::error::Error;
use std::path::{Path, PathBuf};

use crate::ingest::IngestError;
use crate::model::{CatalogError, SpecError};
use crate::output::OutputError;
use crate::pipeline::PipelineError;
use crate::synth::SynthError;

/// Exit code for bad input: a file that is missing, unreadable or malformed, a bad argument.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a structure that has no feasible assembly order.
pub const EXIT_INFEASIBLE: u8 = 3;
/// Exit code for everything unforeseen (and a plan search without verdict).
pub const EXIT_FAILURE: u8 = 1;

/// A user-named input that could not be read or understood.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file is missing or unreadable.
    #[error("{}: cannot read: {error}", path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The folder is missing or is not a folder.
    #[error("{}: no such folder", path.display())]
    NoFolder { path: PathBuf },
    /// A folder that holds none of the files asked for.
    #[error("{}: no {what} in this folder", path.display())]
    EmptyFolder { path: PathBuf, what: &'static str },
    /// A target spec that does not parse or describes no valid structure.
    #[error("{}: {error}", path.display())]
    Spec { path: PathBuf, error: SpecError },
    /// A brick catalog that does not parse.
    #[error("{}: {error}", path.display())]
    Catalog { path: PathBuf, error: CatalogError },
}

impl InputError {
    pub fn read(path: &Path, error: std::io::Error) -> InputError {
        InputError::Read {
            path: path.to_path_buf(),
            error,
        }
    }
}

/// Read a user-named text file.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    std::fs::read_to_string(path).map_err(|e| InputError::read(path, e))
}

/// The exit code of a failed command: bad input anywhere in the chain wins, then an infeasible
/// plan, then 1.
pub fn exit_code(error: &(dyn Error + 'static)) -> u8 {
    if chain(error).any(is_bad_input) {
        EXIT_BAD_INPUT
    } else if chain(error).any(is_infeasible) {
        EXIT_INFEASIBLE
    } else {
        EXIT_FAILURE
    }
}

/// The error and its sources, outermost first.
fn chain<'a>(error: &'a (dyn Error + 'static)) -> impl Iterator<Item = &'a (dyn Error + 'static)> {
    std::iter::successors(Some(error), |&e| e.source())
}

fn is_bad_input(e: &(dyn Error + 'static)) -> bool {
    e.is::<InputError>()
        || e.is::<CatalogError>()
        || e.is::<SpecError>()
        || e.is::<IngestError>()
        || e.is::<crate::model::yaml::YamlError>()
        || e.is::<PipelineError>()
        || e.downcast_ref::<SynthError>()
            .is_some_and(SynthError::is_bad_input)
        || e.downcast_ref::<OutputError>()
            .is_some_and(OutputError::is_bad_input)
        || e.downcast_ref::<crate::perception::command::PerceiveError>()
            .is_some_and(crate::perception::command::PerceiveError::is_bad_input)
        || e.is::<crate::perception::run::PerceptionError>()
        || e.downcast_ref::<crate::replay::ReplayError>()
            .is_some_and(crate::replay::ReplayError::is_bad_input)
        || e.downcast_ref::<crate::report::ReportError>()
            .is_some_and(crate::report::ReportError::is_bad_input)
        || e.downcast_ref::<crate::report::check::CheckError>()
            .is_some_and(crate::report::check::CheckError::is_bad_input)
        || e.downcast_ref::<crate::dataset::DatasetError>()
            .is_some_and(crate::dataset::DatasetError::is_bad_input)
}

fn is_infeasible(e: &(dyn Error + 'static)) -> bool {
    matches!(
        e.downcast_ref::<SynthError>(),
        Some(SynthError::Infeasible { .. })
    )
}

/// The error and its causes on one line, each said once: a cause whose text the line already
/// holds (an error that prints its source, wrapped by one that does too) is not repeated.
pub fn one_line(error: &(dyn Error + 'static)) -> String {
    let mut line = flatten(&error.to_string());
    let mut cause = error.source();
    while let Some(e) = cause {
        let text = flatten(&e.to_string());
        if !text.is_empty() && !line.contains(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
        cause = e.source();
    }
    line
}

/// A message on one line (a multi-line message keeps its lines, joined by "; ").
fn flatten(text: &str) -> String {
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    lines.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {inner}")]
    struct Echoing {
        #[source]
        inner: std::io::Error,
    }

    #[test]
    fn a_cause_already_printed_is_not_repeated() {
        let e = Echoing {
            inner: std::io::Error::new(std::io::ErrorKind::NotFound, "gone"),
        };
        assert_eq!(one_line(&e), "outer: gone");
    }

    #[test]
    fn a_missing_input_file_is_bad_input_and_named_once() {
        let e = read_text(Path::new("/nonexistent/spec.yaml")).unwrap_err();
        assert_eq!(exit_code(&e), EXIT_BAD_INPUT);
        let line = one_line(&e);
        assert!(
            line.starts_with("/nonexistent/spec.yaml: cannot read: "),
            "{line}"
        );
        assert_eq!(line.matches("os error 2").count(), 1, "{line}");
    }

    #[test]
    fn an_unforeseen_error_is_one() {
        let e = std::io::Error::other("disk on fire");
        assert_eq!(exit_code(&e), EXIT_FAILURE);
    }
}
