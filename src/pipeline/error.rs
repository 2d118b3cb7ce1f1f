//! Why a pipeline file or a `--set` override was refused. Every variant is bad input (exit 2).

use crate::error::InputError;
use crate::model::yaml::YamlError;

/// A pipeline file that could not be read, parsed or validated, or an override that could not
/// be applied. Each message is one line naming the file (or the `--set` argument), the key and
/// the value.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The file is missing or unreadable.
    #[error(transparent)]
    Read(#[from] InputError),
    /// The text is not a pipeline (malformed YAML, an unknown key, a wrong type).
    #[error("{origin}: {error}")]
    Yaml { origin: String, error: YamlError },
    /// A value outside its rule.
    #[error("{origin}: {key} = {value}: {rule}")]
    Invalid {
        origin: String,
        key: String,
        value: String,
        rule: &'static str,
    },
    /// A `--set KEY=VALUE` that names no key or gives a value of the wrong type.
    #[error("--set {assignment}: {message}")]
    Set { assignment: String, message: String },
    /// No shipped pipeline has this name.
    #[error("no shipped pipeline {name:?} (shipped: \"ur5-realsense\", \"panda-sim\")")]
    UnknownEmbedded { name: String },
}
