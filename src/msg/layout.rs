//! A type dictionary resolved into the plan the decoders walk.
//!
//! [`resolve`] turns the definition of one root type and everything it references into a tree
//! of [`StructLayout`]s with nested types linked (shared by `Arc`, so a type used twice is
//! resolved once). Unknown types, types that contain themselves and nesting deeper than
//! [`MAX_DEPTH`] are errors here, so decoding never recurses without bound.

use std::collections::HashMap;
use std::sync::Arc;

use super::msgdef::{ArrayKind, BaseType, DefinitionError, Primitive, TypeDict, canonical_name};

/// Deepest nesting of message types accepted (real ROS types nest fewer than 10 levels).
pub const MAX_DEPTH: usize = 64;

/// A resolved message type.
#[derive(Debug, Clone, PartialEq)]
pub struct StructLayout {
    /// Canonical `pkg/msg/Type`.
    pub type_name: Arc<str>,
    pub fields: Vec<FieldLayout>,
    /// Fewest bytes one value of this type takes on the wire (ignoring CDR padding).
    pub min_size: usize,
}

/// A resolved field.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldLayout {
    pub name: Arc<str>,
    pub elem: Elem,
    pub array: Option<ArrayKind>,
}

/// A resolved element type.
#[derive(Debug, Clone, PartialEq)]
pub enum Elem {
    Prim(Primitive),
    String { bound: Option<usize>, wide: bool },
    Struct(Arc<StructLayout>),
}

impl Elem {
    /// Fewest bytes one element takes (a string at least its 4-byte length).
    pub fn min_size(&self) -> usize {
        match self {
            Elem::Prim(p) => p.size(),
            Elem::String { .. } => 4,
            Elem::Struct(s) => s.min_size,
        }
    }
}

/// Resolves `root` and its dependencies from `dict`.
pub fn resolve(dict: &TypeDict, root: &str) -> Result<Arc<StructLayout>, DefinitionError> {
    let mut resolver = Resolver {
        dict,
        done: HashMap::new(),
        stack: Vec::new(),
    };
    let root = canonical_name(root, "");
    resolver.resolve(&root, "the channel")
}

struct Resolver<'a> {
    dict: &'a TypeDict,
    done: HashMap<String, Arc<StructLayout>>,
    stack: Vec<String>,
}

impl Resolver<'_> {
    fn resolve(&mut self, name: &str, used_by: &str) -> Result<Arc<StructLayout>, DefinitionError> {
        if let Some(done) = self.done.get(name) {
            return Ok(Arc::clone(done));
        }
        if self.stack.iter().any(|s| s == name) {
            return Err(DefinitionError::Recursive {
                type_name: name.to_owned(),
            });
        }
        if self.stack.len() >= MAX_DEPTH {
            return Err(DefinitionError::TooDeep {
                type_name: self.stack.first().cloned().unwrap_or_default(),
                max_depth: MAX_DEPTH,
            });
        }
        let def = self
            .dict
            .get(name)
            .ok_or_else(|| DefinitionError::UnknownType {
                missing: name.to_owned(),
                used_by: used_by.to_owned(),
            })?;
        self.stack.push(name.to_owned());
        let mut fields = Vec::with_capacity(def.fields.len());
        for field in &def.fields {
            let elem = match &field.ty.base {
                BaseType::Primitive(p) => Elem::Prim(*p),
                BaseType::String { bound } => Elem::String {
                    bound: *bound,
                    wide: false,
                },
                BaseType::WString { bound } => Elem::String {
                    bound: *bound,
                    wide: true,
                },
                BaseType::Named(n) => Elem::Struct(self.resolve(n, name)?),
            };
            fields.push(FieldLayout {
                name: field.name.as_str().into(),
                elem,
                array: field.ty.array,
            });
        }
        self.stack.pop();
        let min_size = fields
            .iter()
            .map(field_min_size)
            .fold(0usize, usize::saturating_add);
        let layout = Arc::new(StructLayout {
            type_name: name.into(),
            fields,
            min_size,
        });
        self.done.insert(name.to_owned(), Arc::clone(&layout));
        Ok(layout)
    }
}

fn field_min_size(field: &FieldLayout) -> usize {
    match field.array {
        None => field.elem.min_size(),
        Some(ArrayKind::Fixed(n)) => field.elem.min_size().saturating_mul(n),
        Some(_) => 4,
    }
}

#[cfg(test)]
mod tests {
    use super::super::msgdef::{Flavor, parse_msg};
    use super::*;

    #[test]
    fn resolves_shared_types_once_and_sizes_them() {
        let text = "A a\nA b\nfloat64[3] c\nstring s\n===\nMSG: p/A\nint32 x\n";
        let dict = parse_msg(text, "p/Root", Flavor::Ros2).expect("parses");
        let root = resolve(&dict, "p/Root").expect("resolves");
        let (Elem::Struct(a), Elem::Struct(b)) = (&root.fields[0].elem, &root.fields[1].elem)
        else {
            panic!("expected structs");
        };
        assert!(Arc::ptr_eq(a, b));
        assert_eq!(root.min_size, 4 + 4 + 24 + 4);
    }

    #[test]
    fn unknown_recursive_and_deep_types_are_errors() {
        let dict = parse_msg("Missing m\n", "p/R", Flavor::Ros2).expect("parses");
        assert!(
            matches!(resolve(&dict, "p/R"), Err(DefinitionError::UnknownType { missing, .. }) if missing == "p/msg/Missing")
        );
        let dict = parse_msg("B b\n===\nMSG: p/B\nR r\n", "p/R", Flavor::Ros2).expect("parses");
        assert!(matches!(
            resolve(&dict, "p/R"),
            Err(DefinitionError::Recursive { .. })
        ));
        let mut text = String::from("T0 t\n");
        for i in 0..=MAX_DEPTH {
            text.push_str(&format!("===\nMSG: p/T{i}\nT{} t\n", i + 1));
        }
        text.push_str(&format!("===\nMSG: p/T{}\nint8 x\n", MAX_DEPTH + 1));
        let dict = parse_msg(&text, "p/R", Flavor::Ros2).expect("parses");
        assert!(matches!(
            resolve(&dict, "p/R"),
            Err(DefinitionError::TooDeep { .. })
        ));
    }
}
