//! YAML parsing with the error located (line and column), shared by every YAML input of the
//! model (catalog, target specs). Uses `serde-saphyr`: pure Rust, panic-free on any input.

use serde::de::DeserializeOwned;

/// A YAML document that could not be read into the expected shape.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", format_location(*line, *column, message))]
pub struct YamlError {
    /// 1-based line, when the parser knows it.
    pub line: Option<u64>,
    /// 1-based column, when the parser knows it.
    pub column: Option<u64>,
    pub message: String,
}

fn format_location(line: Option<u64>, column: Option<u64>, message: &str) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!("line {l} column {c}: {message}"),
        (Some(l), None) => format!("line {l}: {message}"),
        _ => message.to_string(),
    }
}

/// Deserialize `text` as `T`, keeping where the parser stopped.
pub fn parse_yaml<T: DeserializeOwned>(text: &str) -> Result<T, YamlError> {
    serde_saphyr::from_str(text).map_err(|e| {
        let location = e.location();
        let message = one_line(&e.to_string());
        YamlError {
            line: location.map(|l| l.line()),
            column: location.map(|l| l.column()),
            message,
        }
    })
}

/// The parser's message on one line, without a location it already states.
fn one_line(message: &str) -> String {
    let first = message.lines().next().unwrap_or("malformed YAML").trim();
    first.to_string()
}
