//! The `ros2idl` subset that rosbag2 and `rosidl_adapter` write.
//!
//! A schema is one or more IDL files, each after a `====` separator line and an
//! `IDL: pkg/msg/Type` line. Understood: `#include` and other preprocessor lines (skipped),
//! `//` and `/* */` comments, nested `module`s, `struct`s with members, `typedef`s (with one
//! array dimension), `const` declarations (a `Type_Constants` module holds the constants of
//! `Type`), `sequence<T>` / `sequence<T, N>`, `string<N>` / `wstring<N>`, member arrays
//! `T name[N]`, the IDL integer spellings (`unsigned long long` …), and annotations, of which
//! `@default (value=…)` is kept and the rest (`@verbatim`, `@key`, `@unit` …) skipped.
//! Not understood (an error with line and column): unions, enums, multi-dimensional arrays,
//! `long double`, nested sequences.

use std::collections::HashMap;

use super::{
    ArrayKind, BaseType, Constant, DefinitionError, Field, FieldType, Literal, MsgDef, Primitive,
    TypeDict, canonical_name, check_literal, msg::parse_scalar,
};

/// Deepest module nesting accepted (rosidl writes 2 or 3).
const MAX_MODULE_DEPTH: usize = 32;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Number(String),
    Str(String),
    Punct(&'static str),
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    line: usize,
    column: usize,
}

/// Parses a `ros2idl` schema; `type_name` (the channel's type) only labels errors.
pub fn parse_idl(text: &str, type_name: &str) -> Result<TypeDict, DefinitionError> {
    let label = canonical_name(type_name, "");
    let toks = lex(text).map_err(|(line, column, message)| DefinitionError::Syntax {
        type_name: label.clone(),
        line,
        column,
        message,
    })?;
    let mut parser = Parser {
        toks,
        pos: 0,
        label,
        scope: Vec::new(),
        typedefs: HashMap::new(),
        constants: Vec::new(),
        dict: TypeDict::default(),
        end: end_position(text),
    };
    parser.definitions(0)?;
    if parser.pos < parser.toks.len() {
        return Err(parser.error_here("unexpected `}`"));
    }
    Ok(parser.finish())
}

/// (line, column) just after the last character of the text.
fn end_position(text: &str) -> (usize, usize) {
    let lines = text.lines().count().max(1);
    let last = text.lines().last().map_or(0, |l| l.chars().count());
    (lines, last + 1)
}

/// Whether a line is a block separator or an `IDL:` header (both outside the IDL grammar).
fn is_frame_line(line: &str) -> bool {
    let t = line.trim();
    (t.len() >= 3 && t.bytes().all(|b| b == b'=')) || t.starts_with("IDL:")
}

type LexError = (usize, usize, String);

fn lex(text: &str) -> Result<Vec<Token>, LexError> {
    let mut out = Vec::new();
    let mut in_block_comment = false;
    for (index, line) in text.lines().enumerate() {
        let line_no = index + 1;
        if !in_block_comment && (is_frame_line(line) || line.trim_start().starts_with('#')) {
            continue;
        }
        in_block_comment = lex_line(line, line_no, in_block_comment, &mut out)?;
    }
    Ok(out)
}

/// Lexes one line; returns whether a `/* */` comment is still open at its end.
fn lex_line(
    line: &str,
    line_no: usize,
    mut in_comment: bool,
    out: &mut Vec<Token>,
) -> Result<bool, LexError> {
    let chars: Vec<char> = line.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if in_comment {
            if c == '*' && next == Some('/') {
                in_comment = false;
                i += 1;
            }
            i += 1;
            continue;
        }
        let column = i + 1;
        let push = |out: &mut Vec<Token>, tok| {
            out.push(Token {
                tok,
                line: line_no,
                column,
            })
        };
        match c {
            _ if c.is_whitespace() => i += 1,
            '/' if next == Some('/') => break,
            '/' if next == Some('*') => {
                in_comment = true;
                i += 2;
            }
            ':' if next == Some(':') => {
                push(out, Tok::Punct("::"));
                i += 2;
            }
            '"' | '\'' => {
                let (s, len) = lex_string(&chars[i..]).ok_or((
                    line_no,
                    column,
                    "unterminated string".to_owned(),
                ))?;
                push(out, Tok::Str(s));
                i += len;
            }
            _ if c.is_ascii_alphabetic() || c == '_' => {
                let len = chars[i..]
                    .iter()
                    .take_while(|c| c.is_ascii_alphanumeric() || **c == '_')
                    .count();
                push(out, Tok::Ident(chars[i..i + len].iter().collect()));
                i += len;
            }
            _ if c.is_ascii_digit() || (c == '.' && next.is_some_and(|n| n.is_ascii_digit())) => {
                let len = number_len(&chars[i..]);
                push(out, Tok::Number(chars[i..i + len].iter().collect()));
                i += len;
            }
            _ => {
                let p = punct(c).ok_or((line_no, column, format!("unexpected character `{c}`")))?;
                push(out, Tok::Punct(p));
                i += 1;
            }
        }
    }
    Ok(in_comment)
}

fn punct(c: char) -> Option<&'static str> {
    Some(match c {
        '{' => "{",
        '}' => "}",
        '(' => "(",
        ')' => ")",
        '<' => "<",
        '>' => ">",
        '[' => "[",
        ']' => "]",
        ';' => ";",
        ',' => ",",
        '=' => "=",
        '@' => "@",
        '-' => "-",
        '+' => "+",
        ':' => ":",
        _ => return None,
    })
}

fn number_len(chars: &[char]) -> usize {
    let mut len = 0;
    while len < chars.len() {
        let c = chars[len];
        let sign_after_exp = (c == '+' || c == '-')
            && len > 0
            && matches!(chars[len - 1], 'e' | 'E')
            && !chars[..len].iter().any(|c| matches!(c, 'x' | 'X'));
        if c.is_ascii_alphanumeric() || c == '.' || sign_after_exp {
            len += 1;
        } else {
            break;
        }
    }
    len
}

/// A quoted string at the start of `chars`: its value and the characters consumed.
fn lex_string(chars: &[char]) -> Option<(String, usize)> {
    let quote = *chars.first()?;
    let mut out = String::new();
    let mut i = 1;
    while i < chars.len() {
        match chars[i] {
            '\\' => {
                let c = *chars.get(i + 1)?;
                out.push(match c {
                    'n' => '\n',
                    't' => '\t',
                    other => other,
                });
                i += 2;
            }
            c if c == quote => return Some((out, i + 1)),
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    None
}

struct Parser {
    toks: Vec<Token>,
    pos: usize,
    label: String,
    scope: Vec<String>,
    /// Fully qualified (`pkg::msg::name`) typedefs.
    typedefs: HashMap<String, FieldType>,
    /// (owning struct's canonical name, constant).
    constants: Vec<(String, Constant)>,
    dict: TypeDict,
    /// Position reported for errors at the end of the text.
    end: (usize, usize),
}

impl Parser {
    fn error_at(&self, index: usize, message: &str) -> DefinitionError {
        let (line, column) = self
            .toks
            .get(index)
            .map_or(self.end, |t| (t.line, t.column));
        DefinitionError::Syntax {
            type_name: self.label.clone(),
            line,
            column,
            message: message.to_owned(),
        }
    }

    fn error_here(&self, message: &str) -> DefinitionError {
        self.error_at(self.pos, message)
    }

    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|t| &t.tok)
    }

    fn is_punct(&self, p: &str) -> bool {
        matches!(self.peek(), Some(Tok::Punct(q)) if *q == p)
    }

    fn is_ident(&self, word: &str) -> bool {
        matches!(self.peek(), Some(Tok::Ident(w)) if w == word)
    }

    fn expect_punct(&mut self, p: &str) -> Result<(), DefinitionError> {
        if self.is_punct(p) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.error_here(&format!("expected `{p}`")))
        }
    }

    fn ident(&mut self) -> Result<String, DefinitionError> {
        match self.peek() {
            Some(Tok::Ident(w)) => {
                let w = w.clone();
                self.pos += 1;
                Ok(w)
            }
            _ => Err(self.error_here("expected a name")),
        }
    }

    fn integer(&mut self) -> Result<usize, DefinitionError> {
        match self.peek() {
            Some(Tok::Number(n)) => {
                let v = n
                    .parse()
                    .map_err(|_| self.error_here("expected a non-negative integer"))?;
                self.pos += 1;
                Ok(v)
            }
            _ => Err(self.error_here("expected an integer")),
        }
    }

    /// Definitions until a `}` (left for the caller) or the end.
    fn definitions(&mut self, depth: usize) -> Result<(), DefinitionError> {
        if depth > MAX_MODULE_DEPTH {
            return Err(self.error_here("modules nest too deeply"));
        }
        loop {
            self.annotations()?;
            match self.peek() {
                None => return Ok(()),
                Some(Tok::Punct("}")) => return Ok(()),
                Some(Tok::Ident(w)) => match w.as_str() {
                    "module" => self.module(depth)?,
                    "struct" => self.structure()?,
                    "typedef" => self.typedef()?,
                    "const" => self.constant()?,
                    other => {
                        return Err(self.error_here(&format!("`{other}` is not supported here")));
                    }
                },
                Some(_) => return Err(self.error_here("expected a definition")),
            }
        }
    }

    fn module(&mut self, depth: usize) -> Result<(), DefinitionError> {
        self.pos += 1;
        let name = self.ident()?;
        self.expect_punct("{")?;
        self.scope.push(name);
        self.definitions(depth + 1)?;
        self.expect_punct("}")?;
        self.expect_punct(";")?;
        self.scope.pop();
        Ok(())
    }

    /// `@name` or `@name (…)`; returns the `@default` value if any.
    fn annotations(&mut self) -> Result<Option<Literal>, DefinitionError> {
        let mut default = None;
        while self.is_punct("@") {
            self.pos += 1;
            let name = self.ident()?;
            if !self.is_punct("(") {
                continue;
            }
            let open = self.pos;
            self.pos += 1;
            if name == "default" && self.is_ident("value") {
                self.pos += 1;
                self.expect_punct("=")?;
                default = Some(self.literal()?);
            }
            self.skip_to_close(open)?;
        }
        Ok(default)
    }

    /// Skips to just after the `)` matching the `(` at `open`.
    fn skip_to_close(&mut self, open: usize) -> Result<(), DefinitionError> {
        let mut depth = 1usize;
        while let Some(tok) = self.peek() {
            match tok {
                Tok::Punct("(") => depth += 1,
                Tok::Punct(")") => depth -= 1,
                _ => {}
            }
            self.pos += 1;
            if depth == 0 {
                return Ok(());
            }
        }
        Err(self.error_at(open, "unclosed `(`"))
    }

    fn literal(&mut self) -> Result<Literal, DefinitionError> {
        let negative = self.is_punct("-");
        if negative || self.is_punct("+") {
            self.pos += 1;
        }
        let lit = match self.peek() {
            Some(Tok::Number(n)) => number_literal(n, negative).map_err(|m| self.error_here(&m))?,
            Some(Tok::Ident(w)) if w == "TRUE" || w == "true" => Literal::Bool(true),
            Some(Tok::Ident(w)) if w == "FALSE" || w == "false" => Literal::Bool(false),
            Some(Tok::Str(s)) if !negative => Literal::String(s.clone()),
            _ => return Err(self.error_here("expected a value")),
        };
        self.pos += 1;
        Ok(lit)
    }

    fn structure(&mut self) -> Result<(), DefinitionError> {
        self.pos += 1;
        let name = self.ident()?;
        let full = self.qualified(&name);
        self.expect_punct("{")?;
        let mut def = MsgDef {
            name: full,
            ..MsgDef::default()
        };
        while !self.is_punct("}") {
            let field = self.member()?;
            if def.fields.iter().any(|f| f.name == field.name) {
                return Err(self.error_at(self.pos.saturating_sub(2), "duplicate member name"));
            }
            def.fields.push(field);
        }
        self.pos += 1;
        self.expect_punct(";")?;
        self.dict.insert(def);
        Ok(())
    }

    /// `pkg/msg/Name` for a name declared in the current scope.
    fn qualified(&self, name: &str) -> String {
        let mut parts = self.scope.clone();
        parts.push(name.to_owned());
        parts.join("/")
    }

    fn member(&mut self) -> Result<Field, DefinitionError> {
        let default = self.annotations()?;
        if self.peek().is_none() {
            return Err(self.error_here("unexpected end inside a struct"));
        }
        let ty_at = self.pos;
        let mut ty = self.type_spec()?;
        let name = self.ident()?;
        if let Some(n) = self.array_suffix()? {
            if ty.array.is_some() {
                return Err(self.error_at(ty_at, "arrays of arrays are not supported"));
            }
            ty.array = Some(ArrayKind::Fixed(n));
        }
        self.expect_punct(";")?;
        let default = default.map(|d| coerce_default(d, &ty));
        Ok(Field { name, ty, default })
    }

    fn array_suffix(&mut self) -> Result<Option<usize>, DefinitionError> {
        if !self.is_punct("[") {
            return Ok(None);
        }
        self.pos += 1;
        let n = self.integer()?;
        self.expect_punct("]")?;
        if self.is_punct("[") {
            return Err(self.error_here("multi-dimensional arrays are not supported"));
        }
        Ok(Some(n))
    }

    fn typedef(&mut self) -> Result<(), DefinitionError> {
        self.pos += 1;
        let ty_at = self.pos;
        let mut ty = self.type_spec()?;
        let name = self.ident()?;
        if let Some(n) = self.array_suffix()? {
            if ty.array.is_some() {
                return Err(self.error_at(ty_at, "arrays of arrays are not supported"));
            }
            ty.array = Some(ArrayKind::Fixed(n));
        }
        self.expect_punct(";")?;
        let key = self.qualified(&name).replace('/', "::");
        self.typedefs.insert(key, ty);
        Ok(())
    }

    fn constant(&mut self) -> Result<(), DefinitionError> {
        self.pos += 1;
        let ty_at = self.pos;
        let ty = self.type_spec()?;
        let name = self.ident()?;
        self.expect_punct("=")?;
        let value_at = self.pos;
        let value = self.literal()?;
        self.expect_punct(";")?;
        if ty.array.is_some() || matches!(ty.base, BaseType::Named(_)) {
            return Err(self.error_at(ty_at, "a constant must be a primitive or a string"));
        }
        let value = match (&ty.base, value) {
            (BaseType::Primitive(p), v) => {
                check_literal(*p, &v).map_err(|m| self.error_at(value_at, &m))?;
                v
            }
            (_, Literal::String(s)) => Literal::String(s),
            _ => return Err(self.error_at(value_at, "a string constant needs a quoted value")),
        };
        let owner = self.constants_owner();
        let constant = Constant {
            name,
            ty: ty.base,
            value,
        };
        self.constants.push((owner, constant));
        Ok(())
    }

    /// Constants in `module Foo_Constants` belong to `Foo` beside that module.
    fn constants_owner(&self) -> String {
        let mut parts = self.scope.clone();
        if let Some(last) = parts.last_mut()
            && let Some(owner) = last.strip_suffix("_Constants")
        {
            *last = owner.to_owned();
        }
        parts.join("/")
    }

    fn type_spec(&mut self) -> Result<FieldType, DefinitionError> {
        let at = self.pos;
        let word = self.ident()?;
        let plain = |base| Ok(FieldType { base, array: None });
        match word.as_str() {
            "sequence" => self.sequence(at),
            "string" => plain(BaseType::String {
                bound: self.string_bound()?,
            }),
            "wstring" => plain(BaseType::WString {
                bound: self.string_bound()?,
            }),
            "unsigned" => {
                let w = self.ident()?;
                let p = match (w.as_str(), self.is_ident("long")) {
                    ("short", _) => Primitive::UInt16,
                    ("long", true) => {
                        self.pos += 1;
                        Primitive::UInt64
                    }
                    ("long", false) => Primitive::UInt32,
                    _ => return Err(self.error_at(at, "unknown unsigned type")),
                };
                plain(BaseType::Primitive(p))
            }
            "long" if self.is_ident("long") => {
                self.pos += 1;
                plain(BaseType::Primitive(Primitive::Int64))
            }
            "long" if self.is_ident("double") => {
                Err(self.error_at(at, "`long double` is not supported"))
            }
            _ => match idl_primitive(&word) {
                Some(p) => plain(BaseType::Primitive(p)),
                None => self.scoped_type(word),
            },
        }
    }

    fn string_bound(&mut self) -> Result<Option<usize>, DefinitionError> {
        if !self.is_punct("<") {
            return Ok(None);
        }
        self.pos += 1;
        let n = self.integer()?;
        self.expect_punct(">")?;
        Ok(Some(n))
    }

    fn sequence(&mut self, at: usize) -> Result<FieldType, DefinitionError> {
        self.expect_punct("<")?;
        let inner = self.type_spec()?;
        if inner.array.is_some() {
            return Err(self.error_at(at, "sequences of sequences or arrays are not supported"));
        }
        let array = if self.is_punct(",") {
            self.pos += 1;
            ArrayKind::Bounded(self.integer()?)
        } else {
            ArrayKind::Unbounded
        };
        self.expect_punct(">")?;
        Ok(FieldType {
            base: inner.base,
            array: Some(array),
        })
    }

    /// A (possibly `::`-scoped) name: a typedef if one is visible, else a message type.
    fn scoped_type(&mut self, first: String) -> Result<FieldType, DefinitionError> {
        let mut parts = vec![first];
        while self.is_punct("::") {
            self.pos += 1;
            parts.push(self.ident()?);
        }
        let written = parts.join("::");
        for depth in (0..=self.scope.len()).rev() {
            let mut key: Vec<String> = self.scope[..depth].to_vec();
            key.push(written.clone());
            if let Some(ty) = self.typedefs.get(&key.join("::")) {
                return Ok(ty.clone());
            }
        }
        let name = if parts.len() == 1 {
            self.qualified(&written)
        } else {
            canonical_name(&written, "")
        };
        Ok(FieldType {
            base: BaseType::Named(name),
            array: None,
        })
    }

    fn finish(mut self) -> TypeDict {
        for (owner, constant) in std::mem::take(&mut self.constants) {
            let mut def = self.dict.get(&owner).cloned().unwrap_or_else(|| MsgDef {
                name: owner.clone(),
                ..MsgDef::default()
            });
            def.constants.push(constant);
            self.dict.insert(def);
        }
        self.dict
    }
}

fn idl_primitive(word: &str) -> Option<Primitive> {
    Some(match word {
        "boolean" => Primitive::Bool,
        "octet" | "char" | "uint8" => Primitive::UInt8,
        "int8" => Primitive::Int8,
        "short" | "int16" => Primitive::Int16,
        "wchar" | "uint16" => Primitive::UInt16,
        "long" | "int32" => Primitive::Int32,
        "uint32" => Primitive::UInt32,
        "int64" => Primitive::Int64,
        "uint64" => Primitive::UInt64,
        "float" => Primitive::Float32,
        "double" => Primitive::Float64,
        _ => return None,
    })
}

fn number_literal(text: &str, negative: bool) -> Result<Literal, String> {
    let is_hex = text.starts_with("0x") || text.starts_with("0X");
    if !is_hex && text.contains(['.', 'e', 'E']) {
        let v: f64 = text
            .parse()
            .map_err(|_| format!("`{text}` is not a number"))?;
        return Ok(Literal::Float(if negative { -v } else { v }));
    }
    let signed = if negative {
        format!("-{text}")
    } else {
        text.to_owned()
    };
    parse_scalar(Primitive::Int64, &signed).or_else(|_| parse_scalar(Primitive::UInt64, &signed))
}

/// rosidl writes array defaults as a string `"(1, 2)"` and bools as `TRUE`: bring a default
/// into the shape of its field where that is unambiguous, else keep it as written.
fn coerce_default(lit: Literal, ty: &FieldType) -> Literal {
    match (lit, ty.array, &ty.base) {
        (Literal::String(s), Some(_), BaseType::Primitive(p)) => {
            let body = s
                .trim()
                .trim_start_matches(['(', '['])
                .trim_end_matches([')', ']']);
            let items: Result<Vec<Literal>, String> = body
                .split(',')
                .map(str::trim)
                .filter(|t| !t.is_empty())
                .map(|t| parse_scalar(*p, t))
                .collect();
            items.map(Literal::Array).unwrap_or(Literal::String(s))
        }
        (lit, _, _) => lit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const POSE_IDL: &str = "\
================================================================================
IDL: geometry_msgs/msg/Pose
// generated from rosidl_adapter/resource/msg.idl.em
#include \"geometry_msgs/msg/Point.idl\"

module geometry_msgs {
  module msg {
    typedef double double__9[9];
    module Pose_Constants {
      const uint8 KIND = 3;
      const string NAME = \"pose\";
    };
    @verbatim (language=\"comment\", text=
      \"A pose\" \"(two lines)\")
    struct Pose {
      geometry_msgs::msg::Point position;
      @default (value=1.0)
      double w;
      double__9 k;
      sequence<float, 4> bounded;
      sequence<geometry_msgs::msg::Point> points;
      string<8> short_name;
      unsigned long long big;
      int16 fixed[3];
      /* block
         comment */ boolean flag;
    };
  };
};
================================================================================
IDL: geometry_msgs/msg/Point
module geometry_msgs { module msg { struct Point { double x; double y; double z; }; }; };
";

    #[test]
    fn parses_the_rosidl_subset() {
        let dict = parse_idl(POSE_IDL, "geometry_msgs/msg/Pose").expect("parses");
        let pose = dict.get("geometry_msgs/msg/Pose").expect("pose");
        let ty = |i: usize| pose.fields[i].ty.clone();
        assert_eq!(
            ty(0).base,
            BaseType::Named("geometry_msgs/msg/Point".into())
        );
        assert_eq!(pose.fields[1].default, Some(Literal::Float(1.0)));
        assert_eq!(ty(2).array, Some(ArrayKind::Fixed(9)));
        assert_eq!(ty(2).base, BaseType::Primitive(Primitive::Float64));
        assert_eq!(ty(3).array, Some(ArrayKind::Bounded(4)));
        assert_eq!(ty(4).array, Some(ArrayKind::Unbounded));
        assert_eq!(ty(5).base, BaseType::String { bound: Some(8) });
        assert_eq!(ty(6).base, BaseType::Primitive(Primitive::UInt64));
        assert_eq!(ty(7).array, Some(ArrayKind::Fixed(3)));
        assert_eq!(ty(8).base, BaseType::Primitive(Primitive::Bool));
        assert_eq!(
            pose.constant("KIND").map(|c| &c.value),
            Some(&Literal::Int(3))
        );
        assert_eq!(
            pose.constant("NAME").map(|c| &c.value),
            Some(&Literal::String("pose".into()))
        );
        assert_eq!(
            dict.get("geometry_msgs/msg/Point").map(|p| p.fields.len()),
            Some(3)
        );
    }

    #[test]
    fn array_defaults_written_as_strings_become_lists() {
        let text = "module p { module msg { struct T {\n @default (value=\"(1, 2)\")\n int32 a[2]; }; }; };";
        let dict = parse_idl(text, "p/msg/T").expect("parses");
        let d = dict
            .get("p/msg/T")
            .and_then(|t| t.fields[0].default.clone());
        assert_eq!(
            d,
            Some(Literal::Array(vec![Literal::Int(1), Literal::Int(2)]))
        );
    }

    fn syntax_at(text: &str) -> (usize, usize) {
        match parse_idl(text, "p/msg/T") {
            Err(DefinitionError::Syntax { line, column, .. }) => (line, column),
            other => panic!("expected a syntax error, got {other:?}"),
        }
    }

    #[test]
    fn malformed_idl_gives_line_and_column() {
        assert_eq!(
            syntax_at("module p {\n  struct T { double x }; };\n"),
            (2, 23)
        );
        assert_eq!(syntax_at("module p {\n  union U { };\n};"), (2, 3));
        assert_eq!(
            syntax_at("module p { struct T {\n long double x; }; };"),
            (2, 2)
        );
        assert_eq!(
            syntax_at("module p { struct T { int32 a[2][3]; }; };"),
            (1, 33)
        );
        assert_eq!(syntax_at("module p { const uint8 X = 300; };"), (1, 28));
        assert_eq!(
            syntax_at("module p { struct T { string s = \"x; }; };"),
            (1, 34)
        );
        assert_eq!(syntax_at("module p { struct T { int32 a; };"), (1, 34));
    }
}
