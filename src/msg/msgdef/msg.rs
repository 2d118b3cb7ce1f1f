//! The `.msg` language (`ros2msg` and `ros1msg`), with dependency blocks.
//!
//! A schema is the root type's text, then for each dependency a separator line of `=`, a
//! `MSG: pkg/Type` line and that type's text. A line is blank, a comment (`#`), a constant
//! (`TYPE NAME=VALUE`) or a field (`TYPE NAME [DEFAULT]`), where TYPE is a primitive, `string`,
//! `string<=N`, or a message name, optionally followed by `[]`, `[N]` or `[<=N]`. ROS 1 string
//! constants run to the end of the line (a `#` is part of the value); ROS 2 ones may be quoted.
//! Errors carry the line (counted over the whole schema text) and column (in characters).

use super::{
    ArrayKind, BaseType, Constant, DefinitionError, Field, FieldType, Flavor, Literal, MsgDef,
    Primitive, TypeDict, canonical_name, check_literal, package_of,
};

/// One type's lines, with their line numbers in the whole text.
struct Block<'a> {
    name: String,
    lines: Vec<(usize, &'a str)>,
}

/// A syntax problem inside one line: (byte offset in the line, message).
type LineError = (usize, String);

/// Parses a `.msg` schema whose first block defines `type_name`.
pub fn parse_msg(text: &str, type_name: &str, flavor: Flavor) -> Result<TypeDict, DefinitionError> {
    let root = canonical_name(type_name, "");
    let mut dict = TypeDict::default();
    for block in split_blocks(text, &root)? {
        let def = parse_block(&block, flavor)?;
        dict.insert(def);
    }
    Ok(dict)
}

fn is_separator(line: &str) -> bool {
    let t = line.trim();
    t.len() >= 3 && t.bytes().all(|b| b == b'=')
}

fn split_blocks<'a>(text: &'a str, root: &str) -> Result<Vec<Block<'a>>, DefinitionError> {
    let mut blocks = vec![Block {
        name: root.to_owned(),
        lines: Vec::new(),
    }];
    let mut awaiting_header = false;
    for (index, line) in text.lines().enumerate() {
        let line_no = index + 1;
        if is_separator(line) {
            awaiting_header = true;
            continue;
        }
        if awaiting_header {
            let t = line.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let Some(name) = t.strip_prefix("MSG:") else {
                return Err(syntax(
                    root,
                    line_no,
                    line,
                    0,
                    "expected `MSG: pkg/Type` after a separator",
                ));
            };
            blocks.push(Block {
                name: canonical_name(name.trim(), ""),
                lines: Vec::new(),
            });
            awaiting_header = false;
            continue;
        }
        if let Some(block) = blocks.last_mut() {
            block.lines.push((line_no, line));
        }
    }
    if awaiting_header {
        let last = text.lines().count().max(1);
        return Err(DefinitionError::Syntax {
            type_name: root.to_owned(),
            line: last,
            column: 1,
            message: "separator without a `MSG:` block after it".to_owned(),
        });
    }
    Ok(blocks)
}

fn syntax(
    type_name: &str,
    line_no: usize,
    line: &str,
    byte: usize,
    message: &str,
) -> DefinitionError {
    let byte = byte.min(line.len());
    let column = line.get(..byte).map_or(byte, |s| s.chars().count()) + 1;
    DefinitionError::Syntax {
        type_name: type_name.to_owned(),
        line: line_no,
        column,
        message: message.to_owned(),
    }
}

fn parse_block(block: &Block<'_>, flavor: Flavor) -> Result<MsgDef, DefinitionError> {
    let pkg = package_of(&block.name).to_owned();
    let mut def = MsgDef {
        name: block.name.clone(),
        ..MsgDef::default()
    };
    for &(line_no, line) in &block.lines {
        let item = parse_line(line, &pkg, flavor)
            .map_err(|(byte, msg)| syntax(&block.name, line_no, line, byte, &msg))?;
        match item {
            Some(Item::Field(field, at)) => {
                if def.fields.iter().any(|f| f.name == field.name) {
                    return Err(syntax(
                        &block.name,
                        line_no,
                        line,
                        at,
                        "duplicate field name",
                    ));
                }
                def.fields.push(field);
            }
            Some(Item::Constant(constant)) => def.constants.push(constant),
            None => {}
        }
    }
    Ok(def)
}

enum Item {
    /// A field and the byte offset of its name (for duplicate errors).
    Field(Field, usize),
    Constant(Constant),
}

fn skip_ws(line: &str, mut at: usize) -> usize {
    let bytes = line.as_bytes();
    while at < bytes.len() && (bytes[at] == b' ' || bytes[at] == b'\t' || bytes[at] == b'\r') {
        at += 1;
    }
    at
}

fn token_end(line: &str, at: usize, stop: impl Fn(u8) -> bool) -> usize {
    let bytes = line.as_bytes();
    let mut end = at;
    while end < bytes.len() && !stop(bytes[end]) {
        end += 1;
    }
    end
}

fn parse_line(line: &str, pkg: &str, flavor: Flavor) -> Result<Option<Item>, LineError> {
    let start = skip_ws(line, 0);
    if start >= line.len() || line[start..].starts_with('#') {
        return Ok(None);
    }
    let type_end = token_end(line, start, |b| b.is_ascii_whitespace());
    let ty = parse_type(&line[start..type_end], pkg, flavor).map_err(|(o, m)| (start + o, m))?;
    let name_start = skip_ws(line, type_end);
    if name_start == type_end {
        return Err((
            type_end,
            "expected whitespace and a name after the type".to_owned(),
        ));
    }
    let name_end = token_end(line, name_start, |b| {
        !(b.is_ascii_alphanumeric() || b == b'_')
    });
    let name = &line[name_start..name_end];
    check_name(name).map_err(|m| (name_start, m))?;
    let after = skip_ws(line, name_end);
    if line[after..].starts_with('=') {
        let constant = parse_constant(line, after + 1, name, ty, flavor)?;
        return Ok(Some(Item::Constant(constant)));
    }
    if after == name_end && after < line.len() && !line[after..].starts_with('#') {
        return Err((
            after,
            format!("unexpected character after field name `{name}`"),
        ));
    }
    let default = parse_default(line, after, &ty, flavor)?;
    let field = Field {
        name: name.to_owned(),
        ty,
        default,
    };
    Ok(Some(Item::Field(field, name_start)))
}

fn check_name(name: &str) -> Result<(), String> {
    match name.as_bytes().first() {
        None => Err("expected a name".to_owned()),
        Some(b) if !b.is_ascii_alphabetic() => {
            Err(format!("name `{name}` must start with a letter"))
        }
        Some(_) => Ok(()),
    }
}

/// Parses `base[array]`; errors carry the byte offset inside the token.
fn parse_type(token: &str, pkg: &str, flavor: Flavor) -> Result<FieldType, LineError> {
    let (base_str, array) = match token.rfind('[') {
        Some(open) if token.ends_with(']') => {
            let inner = &token[open + 1..token.len() - 1];
            (
                &token[..open],
                Some(parse_array(inner).map_err(|m| (open + 1, m))?),
            )
        }
        Some(open) => return Err((open, "unclosed `[` in type".to_owned())),
        None if token.contains(']') => return Err((0, "`]` without `[` in type".to_owned())),
        None => (token, None),
    };
    let base = parse_base(base_str, pkg, flavor)?;
    Ok(FieldType { base, array })
}

fn parse_array(inner: &str) -> Result<ArrayKind, String> {
    if inner.is_empty() {
        return Ok(ArrayKind::Unbounded);
    }
    let (digits, bounded) = match inner.strip_prefix("<=") {
        Some(rest) => (rest, true),
        None => (inner, false),
    };
    let n: usize = digits
        .parse()
        .map_err(|_| format!("array size `{inner}` is not a number"))?;
    Ok(if bounded {
        ArrayKind::Bounded(n)
    } else {
        ArrayKind::Fixed(n)
    })
}

fn parse_bound(rest: &str, offset: usize) -> Result<Option<usize>, LineError> {
    if rest.is_empty() {
        return Ok(None);
    }
    let digits = rest.strip_prefix("<=").ok_or_else(|| {
        (
            offset,
            format!("expected `<=N` after the string type, found `{rest}`"),
        )
    })?;
    digits.parse().map(Some).map_err(|_| {
        (
            offset + 2,
            format!("string bound `{digits}` is not a number"),
        )
    })
}

/// The primitive a `.msg` type name stands for in this flavor.
fn primitive_named(name: &str, flavor: Flavor) -> Option<Primitive> {
    Some(match (name, flavor) {
        ("bool", _) => Primitive::Bool,
        ("byte", Flavor::Ros1) | ("int8", _) => Primitive::Int8,
        ("byte", Flavor::Ros2) | ("char", _) | ("uint8", _) => Primitive::UInt8,
        ("int16", _) => Primitive::Int16,
        ("uint16", _) => Primitive::UInt16,
        ("int32", _) => Primitive::Int32,
        ("uint32", _) => Primitive::UInt32,
        ("int64", _) => Primitive::Int64,
        ("uint64", _) => Primitive::UInt64,
        ("float32", _) => Primitive::Float32,
        ("float64", _) => Primitive::Float64,
        ("time", Flavor::Ros1) => Primitive::Time,
        ("duration", Flavor::Ros1) => Primitive::Duration,
        _ => return None,
    })
}

fn parse_base(base: &str, pkg: &str, flavor: Flavor) -> Result<BaseType, LineError> {
    if let Some(rest) = base.strip_prefix("wstring") {
        return Ok(BaseType::WString {
            bound: parse_bound(rest, 7)?,
        });
    }
    if let Some(rest) = base.strip_prefix("string") {
        return Ok(BaseType::String {
            bound: parse_bound(rest, 6)?,
        });
    }
    if let Some(p) = primitive_named(base, flavor) {
        return Ok(BaseType::Primitive(p));
    }
    let valid = base
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'/');
    let starts_well = base.as_bytes().first().is_some_and(u8::is_ascii_alphabetic);
    if base.is_empty() || !valid || !starts_well || base.ends_with('/') {
        return Err((0, format!("`{base}` is not a type name")));
    }
    Ok(BaseType::Named(canonical_name(base, pkg)))
}

fn parse_constant(
    line: &str,
    value_at: usize,
    name: &str,
    ty: FieldType,
    flavor: Flavor,
) -> Result<Constant, LineError> {
    if ty.array.is_some() {
        return Err((value_at - 1, "a constant cannot be an array".to_owned()));
    }
    let raw = &line[value_at..];
    let value = match &ty.base {
        BaseType::String { .. } | BaseType::WString { .. } => match flavor {
            Flavor::Ros1 => Literal::String(raw.trim().to_owned()),
            Flavor::Ros2 => parse_string_value(raw, value_at)?,
        },
        BaseType::Primitive(p) => {
            let text = strip_comment(raw).trim();
            let lit = parse_scalar(*p, text).map_err(|m| (value_at, m))?;
            check_literal(*p, &lit).map_err(|m| (value_at, m))?;
            lit
        }
        BaseType::Named(n) => return Err((0, format!("constant of message type `{n}`"))),
    };
    Ok(Constant {
        name: name.to_owned(),
        ty: ty.base,
        value,
    })
}

fn strip_comment(s: &str) -> &str {
    s.split('#').next().unwrap_or("")
}

/// A ROS 2 string value: quoted (`"a # b"`, `'x'`) or bare up to a comment.
fn parse_string_value(raw: &str, at: usize) -> Result<Literal, LineError> {
    let lead = raw.len() - raw.trim_start().len();
    let t = raw.trim_start();
    if t.starts_with('"') || t.starts_with('\'') {
        let (s, used) = parse_quoted(t).map_err(|m| (at + lead, m))?;
        let rest = t[used..].trim_start();
        if !rest.is_empty() && !rest.starts_with('#') {
            return Err((
                at + lead + used,
                "unexpected text after the quoted string".to_owned(),
            ));
        }
        return Ok(Literal::String(s));
    }
    Ok(Literal::String(strip_comment(t).trim().to_owned()))
}

/// Parses a quoted string at the start of `s`; returns it and the bytes consumed.
fn parse_quoted(s: &str) -> Result<(String, usize), String> {
    let mut chars = s.char_indices();
    let Some((_, quote)) = chars.next() else {
        return Err("expected a quote".to_owned());
    };
    let mut out = String::new();
    let mut escaped = false;
    for (i, c) in chars {
        if escaped {
            out.push(match c {
                'n' => '\n',
                't' => '\t',
                other => other,
            });
            escaped = false;
        } else if c == '\\' {
            escaped = true;
        } else if c == quote {
            return Ok((out, i + c.len_utf8()));
        } else {
            out.push(c);
        }
    }
    Err("unterminated string".to_owned())
}

/// A number or bool literal for a primitive.
pub(super) fn parse_scalar(p: Primitive, text: &str) -> Result<Literal, String> {
    if text.is_empty() {
        return Err("expected a value".to_owned());
    }
    match p {
        Primitive::Bool => match text {
            "true" | "True" | "TRUE" | "1" => Ok(Literal::Bool(true)),
            "false" | "False" | "FALSE" | "0" => Ok(Literal::Bool(false)),
            _ => Err(format!("`{text}` is not a bool")),
        },
        Primitive::Float32 | Primitive::Float64 => text
            .parse::<f64>()
            .map(Literal::Float)
            .map_err(|_| format!("`{text}` is not a number")),
        Primitive::Time | Primitive::Duration => Err("time and duration take no value".to_owned()),
        _ => parse_int(text).map(Literal::Int),
    }
}

fn parse_int(text: &str) -> Result<i128, String> {
    let (neg, body) = match text.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, text.strip_prefix('+').unwrap_or(text)),
    };
    let parsed = match body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        Some(hex) => i128::from_str_radix(hex, 16),
        None => body.parse::<i128>(),
    };
    parsed
        .map(|v| if neg { -v } else { v })
        .map_err(|_| format!("`{text}` is not an integer"))
}

fn parse_default(
    line: &str,
    at: usize,
    ty: &FieldType,
    flavor: Flavor,
) -> Result<Option<Literal>, LineError> {
    let rest = &line[at..];
    if rest.trim().is_empty() || rest.starts_with('#') {
        return Ok(None);
    }
    if flavor == Flavor::Ros1 {
        return Err((at, "ROS 1 fields take no default value".to_owned()));
    }
    let lit = match (&ty.base, ty.array) {
        (_, Some(_)) => parse_list(rest, at, &ty.base)?,
        (BaseType::String { .. } | BaseType::WString { .. }, None) => parse_string_value(rest, at)?,
        (BaseType::Primitive(p), None) => scalar_checked(*p, strip_comment(rest).trim(), at)?,
        (BaseType::Named(_), None) => {
            return Err((at, "a message field takes no default".to_owned()));
        }
    };
    Ok(Some(lit))
}

fn scalar_checked(p: Primitive, text: &str, at: usize) -> Result<Literal, LineError> {
    let lit = parse_scalar(p, text).map_err(|m| (at, m))?;
    check_literal(p, &lit).map_err(|m| (at, m))?;
    Ok(lit)
}

/// `[a, b, "c"]` for an array default.
fn parse_list(rest: &str, at: usize, base: &BaseType) -> Result<Literal, LineError> {
    let t = rest.trim_start();
    let mut pos = at + (rest.len() - t.len());
    let Some(mut body) = t.strip_prefix('[') else {
        return Err((
            pos,
            "an array default must be written `[a, b, ...]`".to_owned(),
        ));
    };
    pos += 1;
    let mut items = Vec::new();
    loop {
        let trimmed = body.trim_start();
        pos += body.len() - trimmed.len();
        body = trimmed;
        if let Some(after) = body.strip_prefix(']') {
            let tail = after.trim_start();
            if !tail.is_empty() && !tail.starts_with('#') {
                return Err((
                    pos + 1,
                    "unexpected text after the array default".to_owned(),
                ));
            }
            return Ok(Literal::Array(items));
        }
        let (item, used) = list_item(body, pos, base)?;
        items.push(item);
        body = body[used..].trim_start_matches([' ', '\t']);
        pos += used;
        if let Some(after) = body.strip_prefix(',') {
            body = after;
            pos += 1;
        } else if !body.starts_with(']') {
            return Err((pos, "expected `,` or `]` in the array default".to_owned()));
        }
    }
}

fn list_item(body: &str, pos: usize, base: &BaseType) -> Result<(Literal, usize), LineError> {
    if body.starts_with('"') || body.starts_with('\'') {
        let (s, used) = parse_quoted(body).map_err(|m| (pos, m))?;
        return Ok((Literal::String(s), used));
    }
    let used = body.find([',', ']']).unwrap_or(body.len());
    let text = body[..used].trim();
    let lit = match base {
        BaseType::Primitive(p) => scalar_checked(*p, text, pos)?,
        BaseType::String { .. } | BaseType::WString { .. } => Literal::String(text.to_owned()),
        BaseType::Named(_) => return Err((pos, "a message array takes no default".to_owned())),
    };
    Ok((lit, used))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ros2(text: &str, name: &str) -> TypeDict {
        parse_msg(text, name, Flavor::Ros2).expect("parses")
    }

    #[test]
    fn parses_fields_arrays_bounds_and_defaults() {
        let dict = ros2(
            "# comment\nint32 a 5\nfloat64[] b [1.5, 2]\nstring<=10 c \"x # y\"\nuint8[4] d\n\
             int16[<=3] e\nstring<=4[<=2] f\nbool g true\n",
            "pkg/msg/T",
        );
        let def = dict.get("pkg/msg/T").expect("root");
        let names: Vec<&str> = def.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["a", "b", "c", "d", "e", "f", "g"]);
        assert_eq!(def.fields[0].default, Some(Literal::Int(5)));
        assert_eq!(
            def.fields[1].default,
            Some(Literal::Array(vec![
                Literal::Float(1.5),
                Literal::Float(2.0)
            ]))
        );
        assert_eq!(def.fields[2].ty.base, BaseType::String { bound: Some(10) });
        assert_eq!(def.fields[2].default, Some(Literal::String("x # y".into())));
        assert_eq!(def.fields[3].ty.array, Some(ArrayKind::Fixed(4)));
        assert_eq!(def.fields[4].ty.array, Some(ArrayKind::Bounded(3)));
        assert_eq!(def.fields[5].ty.base, BaseType::String { bound: Some(4) });
        assert_eq!(def.fields[5].ty.array, Some(ArrayKind::Bounded(2)));
        assert_eq!(def.fields[6].default, Some(Literal::Bool(true)));
    }

    #[test]
    fn parses_constants_in_both_flavors() {
        let d2 = ros2(
            "uint8 A=1\nint8 B = -2 # c\nstring S=\"hi # there\"\n",
            "p/T",
        );
        let def = d2.get("p/T").expect("root");
        assert_eq!(def.constant("A").map(|c| &c.value), Some(&Literal::Int(1)));
        assert_eq!(def.constant("B").map(|c| &c.value), Some(&Literal::Int(-2)));
        assert_eq!(
            def.constant("S").map(|c| &c.value),
            Some(&Literal::String("hi # there".into()))
        );
        let d1 = parse_msg("string S = raw # kept\n", "p/T", Flavor::Ros1).expect("parses");
        let s = d1
            .get("p/T")
            .and_then(|d| d.constant("S"))
            .map(|c| c.value.clone());
        assert_eq!(s, Some(Literal::String("raw # kept".into())));
    }

    #[test]
    fn splits_dependency_blocks_and_resolves_relative_names() {
        let text = "Header header\nPoint p\n====\nMSG: geometry_msgs/Point\nfloat64 x\n\
                    ================\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n";
        let dict = parse_msg(text, "geometry_msgs/PointStamped", Flavor::Ros1).expect("parses");
        assert_eq!(dict.len(), 3);
        let root = dict.get("geometry_msgs/msg/PointStamped").expect("root");
        assert_eq!(
            root.fields[0].ty.base,
            BaseType::Named("std_msgs/msg/Header".into())
        );
        assert_eq!(
            root.fields[1].ty.base,
            BaseType::Named("geometry_msgs/msg/Point".into())
        );
        let header = dict.get("std_msgs/Header").expect("header");
        assert_eq!(
            header.fields[1].ty.base,
            BaseType::Primitive(Primitive::Time)
        );
        assert_eq!(
            ros2("byte b\n", "p/T")
                .get("p/T")
                .map(|d| d.fields[0].ty.base.clone()),
            Some(BaseType::Primitive(Primitive::UInt8))
        );
    }

    fn syntax_at(text: &str) -> (usize, usize) {
        match parse_msg(text, "p/T", Flavor::Ros2) {
            Err(DefinitionError::Syntax { line, column, .. }) => (line, column),
            other => panic!("expected a syntax error, got {other:?}"),
        }
    }

    #[test]
    fn malformed_definitions_give_line_and_column() {
        assert_eq!(syntax_at("int32 a\nint32[x] b\n"), (2, 7));
        assert_eq!(syntax_at("int32 a\n  float64\n"), (2, 10));
        assert_eq!(syntax_at("uint8 A=300\n"), (1, 9));
        assert_eq!(syntax_at("int32 a\nint32 a\n"), (2, 7));
        assert_eq!(syntax_at("int32 a\n===\nnot a header\n"), (3, 1));
        assert_eq!(syntax_at("9bad x\n"), (1, 1));
        assert_eq!(syntax_at("string<5 s\n"), (1, 7));
        assert_eq!(syntax_at("int32 a 1 2\n"), (1, 9));
        let err = parse_msg("int32 a\nint32[x] b\n", "p/T", Flavor::Ros2).expect_err("bad");
        assert_eq!(
            err.to_string(),
            "definition of p/msg/T: line 2, column 7: array size `x` is not a number"
        );
        let ros1 = parse_msg("int32 a 5\n", "p/T", Flavor::Ros1);
        assert!(matches!(
            ros1,
            Err(DefinitionError::Syntax {
                line: 1,
                column: 9,
                ..
            })
        ));
    }
}
