//! YAML parsing with the error located (line and column) and named (the key on that line),
//! shared by every YAML input of the model (catalog, target specs). Uses `serde-saphyr`: pure
//! Rust, panic-free on any input. An unknown key is named with the known key it is closest to.

use serde::de::DeserializeOwned;

/// A YAML document that could not be read into the expected shape.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", format_location(*line, *column, field.as_deref(), message))]
pub struct YamlError {
    /// 1-based line, when the parser knows it.
    pub line: Option<u64>,
    /// 1-based column, when the parser knows it.
    pub column: Option<u64>,
    /// The key written on that line, when there is one (a wrong type names its field).
    pub field: Option<String>,
    pub message: String,
}

fn format_location(
    line: Option<u64>,
    column: Option<u64>,
    field: Option<&str>,
    message: &str,
) -> String {
    let place = match (line, column) {
        (Some(l), Some(c)) => format!("line {l} column {c}: "),
        (Some(l), None) => format!("line {l}: "),
        _ => String::new(),
    };
    match field {
        Some(f) => format!("{place}field {f}: {message}"),
        None => format!("{place}{message}"),
    }
}

/// Deserialize `text` as `T`, keeping where the parser stopped and which key it was reading.
pub fn parse_yaml<T: DeserializeOwned>(text: &str) -> Result<T, YamlError> {
    serde_saphyr::from_str(text).map_err(|e| {
        let location = e.location();
        let line = location.map(|l| l.line());
        let raw = one_line(&e.to_string());
        let message = match unknown_field(&raw) {
            Some((key, known)) => unknown_field_message(&key, &known),
            None => raw,
        };
        // An unknown key names itself; any other error names the key on its line.
        let field = if message.starts_with("unknown field") {
            None
        } else {
            line.and_then(|l| key_before(text, l, location.map(|c| c.column())))
        };
        YamlError {
            line,
            column: location.map(|l| l.column()),
            field,
            message,
        }
    })
}

/// The parser's message on one line, without the `error: line L column C:` prefix it may carry
/// (the location is kept apart and printed once).
fn one_line(message: &str) -> String {
    let first = message.lines().next().unwrap_or("malformed YAML").trim();
    let mut rest = first.strip_prefix("error:").unwrap_or(first).trim_start();
    if let Some(after) = rest.strip_prefix("line ") {
        // "line 6 column 11: ..." → "..."
        if let Some((_, tail)) = after.split_once(": ") {
            rest = tail;
        }
    }
    rest.to_string()
}

/// `unknown field `colour`, expected one of color, name` → ("colour", ["color", "name"]) (the
/// known names with or without backticks, as serde and serde-saphyr write them).
fn unknown_field(message: &str) -> Option<(String, Vec<String>)> {
    let rest = message.split_once("unknown field `")?.1;
    let (key, tail) = rest.split_once('`')?;
    let known = match tail.split_once("expected one of ") {
        Some((_, list)) => list
            .split(", ")
            .map(|k| k.trim().trim_matches('`'))
            .collect(),
        None => match tail.split_once("expected ") {
            Some((_, one)) if !one.starts_with("nothing") => vec![one.trim().trim_matches('`')],
            _ => Vec::new(),
        },
    };
    let known = known
        .into_iter()
        .filter(|k| !k.is_empty())
        .map(str::to_string)
        .collect();
    Some((key.to_string(), known))
}

fn unknown_field_message(key: &str, known: &[String]) -> String {
    match closest_known(key, known.iter().map(String::as_str)) {
        Some(k) => format!("unknown field {key:?} (did you mean {k:?}?)"),
        None if known.is_empty() => format!("unknown field {key:?}"),
        None => format!(
            "unknown field {key:?} (known: {})",
            known
                .iter()
                .map(|k| format!("{k:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The known name closest to `word` by edit distance, when it is a near miss (at most 2 edits,
/// or a third of the name's length for longer names); the first of equally close names. The
/// "did you mean" of every unknown name a user writes (YAML keys, perception queries).
pub(crate) fn closest_known<'a>(
    word: &str,
    known: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    known
        .into_iter()
        .map(|k| (edit_distance(word, k), k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

/// Levenshtein distance between two short keys.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = (above + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != cb));
            diagonal = above;
        }
    }
    row[b.len()]
}

/// The key whose value the parser was reading at 1-based `line`, `column` of `text`: the last
/// `key:` before that column on the line (`  pos: abc` and `- {name: a, pos: [0` give `pos`).
fn key_before(text: &str, line: u64, column: Option<u64>) -> Option<String> {
    let source = text
        .lines()
        .nth(usize::try_from(line).ok()?.checked_sub(1)?)?;
    let upto = column
        .and_then(|c| usize::try_from(c).ok())
        .map_or(source.len(), |c| {
            source
                .char_indices()
                .nth(c.saturating_sub(1))
                .map_or(source.len(), |(i, _)| i)
        });
    let prefix = &source[..upto];
    let bytes = prefix.as_bytes();
    let mut found = None;
    for (i, _) in prefix.match_indices(':') {
        let followed_by_space = bytes.get(i + 1).is_none_or(|b| b.is_ascii_whitespace());
        let key: String = prefix[..i]
            .trim_end()
            .trim_end_matches(['"', '\''])
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '-')
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        if followed_by_space && !key.is_empty() {
            found = Some(key);
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_known_key_is_suggested() {
        let known = ["name", "type", "color", "pos"].map(String::from);
        assert_eq!(
            unknown_field_message("colour", &known),
            r#"unknown field "colour" (did you mean "color"?)"#
        );
        assert_eq!(
            unknown_field_message("zzzzzz", &known[..1]),
            r#"unknown field "zzzzzz" (known: "name")"#
        );
    }

    #[test]
    fn key_before_the_error_in_block_and_flow_style() {
        let text = "blocks:\n- name: a\n  pos: abc\n- {name: b, pos: [0, 0\n";
        assert_eq!(key_before(text, 3, Some(8)).as_deref(), Some("pos"));
        assert_eq!(key_before(text, 2, None).as_deref(), Some("name"));
        assert_eq!(key_before(text, 4, Some(23)).as_deref(), Some("pos"));
        assert_eq!(key_before(text, 4, Some(5)), None);
        assert_eq!(key_before(text, 9, None), None);
    }

    #[test]
    fn unknown_field_lists_in_both_spellings() {
        let (key, known) =
            unknown_field("unknown field `colour`, expected one of color, name").unwrap();
        assert_eq!(
            (key.as_str(), known),
            ("colour", vec!["color".to_string(), "name".into()])
        );
        let (_, known) = unknown_field("unknown field `x`, expected one of `a`, `b`").unwrap();
        assert_eq!(known, vec!["a".to_string(), "b".into()]);
    }

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("colour", "color"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("pos", "pos"), 0);
    }
}
