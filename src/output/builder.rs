//! Column builders that append one decoded [`Value`] per row.
//!
//! A [`MessageColumns`] is built from the same resolved layout as the decoder (and as the
//! schema, [`super::schema`]), so the decoded values of a channel always fit it; a value that
//! does not is an error naming the field, never a panic. Builders are pre-sized: the first batch
//! for the batch's row limit, every later one for what the previous batch held, so a steady
//! stream of messages does not reallocate.

use std::sync::Arc;

use arrow::array::{
    Array, ArrayBuilder, ArrayRef, ArrowPrimitiveType, BinaryBuilder, BooleanBuilder,
    FixedSizeListArray, Float32Builder, Float64Builder, Int8Builder, Int16Builder, Int32Builder,
    Int64Builder, ListArray, PrimitiveBuilder, StringBuilder, StructArray, UInt8Builder,
    UInt16Builder, UInt32Builder, UInt64Builder,
};
use arrow::buffer::OffsetBuffer;
use arrow::datatypes::{DataType, FieldRef, Fields};

use super::schema::{field_type, is_byte_array, item_field, message_fields, time_fields};
use crate::msg::msgdef::{ArrayKind, Primitive};
use crate::msg::{Elem, FieldLayout, StructLayout, Value};

/// Why a value did not fit its column: the field path and what was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch(pub String);

fn mismatch(path: &str, expected: &str, found: &Value) -> Mismatch {
    let kind = match found {
        Value::Struct(s) => format!("a {} struct", s.type_name),
        Value::Array(a) => format!("an array of {}", a.len()),
        Value::Bytes(b) => format!("{} bytes", b.len()),
        other => format!("{other:?}"),
    };
    Mismatch(format!("field `{path}`: expected {expected}, found {kind}"))
}

/// A builder for one column (or one list's values, or one struct's child).
enum Column {
    Bool(BooleanBuilder),
    I8(Int8Builder),
    U8(UInt8Builder),
    I16(Int16Builder),
    U16(UInt16Builder),
    I32(Int32Builder),
    U32(UInt32Builder),
    I64(Int64Builder),
    U64(UInt64Builder),
    F32(Float32Builder),
    F64(Float64Builder),
    Utf8(StringBuilder),
    Binary(BinaryBuilder),
    /// ROS 1 `time`.
    Time(UInt32Builder, UInt32Builder),
    /// ROS 1 `duration`.
    Duration(Int32Builder, Int32Builder),
    Struct(StructColumn),
    List(ListColumn),
    FixedList(FixedListColumn),
}

/// A nested message: the children of the fields that have an Arrow counterpart.
struct StructColumn {
    fields: Fields,
    /// (index of the field in the layout, its column).
    children: Vec<(usize, Column)>,
    /// Fields in the layout (a decoded struct has exactly as many).
    layout_len: usize,
    len: usize,
}

struct ListColumn {
    item: FieldRef,
    offsets: Vec<i32>,
    values: Box<Column>,
}

struct FixedListColumn {
    item: FieldRef,
    size: usize,
    values: Box<Column>,
    len: usize,
}

macro_rules! prim_new {
    ($p:expr, $cap:expr, $( $prim:ident => $var:ident($b:ident) ),* $(,)?) => {
        match $p {
            $( Primitive::$prim => Column::$var($b::with_capacity($cap)), )*
            Primitive::Time => Column::Time(UInt32Builder::with_capacity($cap), UInt32Builder::with_capacity($cap)),
            Primitive::Duration => Column::Duration(Int32Builder::with_capacity($cap), Int32Builder::with_capacity($cap)),
        }
    };
}

/// Arrow's builders hand their buffers to the array and start empty: finish, and start over
/// with room for as many elements again.
fn finish_prim<T: ArrowPrimitiveType>(b: &mut PrimitiveBuilder<T>) -> ArrayRef {
    let n = b.len();
    Arc::new(std::mem::replace(b, PrimitiveBuilder::with_capacity(n)).finish())
}

fn finish_bool(b: &mut BooleanBuilder) -> ArrayRef {
    let n = b.len();
    Arc::new(std::mem::replace(b, BooleanBuilder::with_capacity(n)).finish())
}

impl Column {
    /// A builder for elements of `elem`, room for `cap` of them; `None` without fields.
    fn for_elem(elem: &Elem, cap: usize) -> Option<Column> {
        Some(match elem {
            Elem::Prim(p) => prim_new!(*p, cap,
                Bool => Bool(BooleanBuilder), Int8 => I8(Int8Builder), UInt8 => U8(UInt8Builder),
                Int16 => I16(Int16Builder), UInt16 => U16(UInt16Builder),
                Int32 => I32(Int32Builder), UInt32 => U32(UInt32Builder),
                Int64 => I64(Int64Builder), UInt64 => U64(UInt64Builder),
                Float32 => F32(Float32Builder), Float64 => F64(Float64Builder),
            ),
            Elem::String { .. } => Column::Utf8(StringBuilder::with_capacity(cap, cap * 8)),
            Elem::Struct(layout) => Column::Struct(StructColumn::new(layout, cap)?),
        })
    }

    /// A builder for a field, room for `cap` rows; `None` where it has no Arrow counterpart.
    fn for_field(field: &FieldLayout, cap: usize) -> Option<Column> {
        if is_byte_array(field) {
            return Some(Column::Binary(BinaryBuilder::with_capacity(cap, cap * 16)));
        }
        field_type(field)?;
        let item = || super::schema::elem_type(&field.elem).map(item_field);
        Some(match field.array {
            None => Column::for_elem(&field.elem, cap)?,
            Some(ArrayKind::Fixed(n)) => Column::FixedList(FixedListColumn {
                item: item()?,
                size: n,
                values: Box::new(Column::for_elem(&field.elem, cap.saturating_mul(n))?),
                len: 0,
            }),
            Some(_) => Column::List(ListColumn {
                item: item()?,
                offsets: offsets_with_capacity(cap),
                values: Box::new(Column::for_elem(&field.elem, cap)?),
            }),
        })
    }

    fn append(&mut self, v: &Value, path: &str) -> Result<(), Mismatch> {
        match (self, v) {
            (Column::Bool(b), Value::Bool(x)) => b.append_value(*x),
            (Column::I8(b), Value::I8(x)) => b.append_value(*x),
            (Column::U8(b), Value::U8(x)) => b.append_value(*x),
            (Column::I16(b), Value::I16(x)) => b.append_value(*x),
            (Column::U16(b), Value::U16(x)) => b.append_value(*x),
            (Column::I32(b), Value::I32(x)) => b.append_value(*x),
            (Column::U32(b), Value::U32(x)) => b.append_value(*x),
            (Column::I64(b), Value::I64(x)) => b.append_value(*x),
            (Column::U64(b), Value::U64(x)) => b.append_value(*x),
            (Column::F32(b), Value::F32(x)) => b.append_value(*x),
            (Column::F64(b), Value::F64(x)) => b.append_value(*x),
            (Column::Utf8(b), Value::String(s)) => b.append_value(s),
            (Column::Binary(b), Value::Bytes(x)) => b.append_value(x),
            (Column::Time(s, n), Value::Time { sec, nsec }) => {
                s.append_value(*sec);
                n.append_value(*nsec);
            }
            (Column::Duration(s, n), Value::Duration { sec, nsec }) => {
                s.append_value(*sec);
                n.append_value(*nsec);
            }
            (Column::Struct(c), Value::Struct(s)) => c.append(s, path)?,
            (Column::List(c), Value::Array(items)) => c.append(items, path)?,
            (Column::FixedList(c), Value::Array(items)) => c.append(items, path)?,
            (column, other) => return Err(mismatch(path, column.kind(), other)),
        }
        Ok(())
    }

    fn kind(&self) -> &'static str {
        match self {
            Column::Bool(_) => "bool",
            Column::I8(_) => "int8",
            Column::U8(_) => "uint8",
            Column::I16(_) => "int16",
            Column::U16(_) => "uint16",
            Column::I32(_) => "int32",
            Column::U32(_) => "uint32",
            Column::I64(_) => "int64",
            Column::U64(_) => "uint64",
            Column::F32(_) => "float32",
            Column::F64(_) => "float64",
            Column::Utf8(_) => "a string",
            Column::Binary(_) => "a byte array",
            Column::Time(..) => "a time",
            Column::Duration(..) => "a duration",
            Column::Struct(_) => "a struct",
            Column::List(_) | Column::FixedList(_) => "an array",
        }
    }

    /// The array built so far; the builder is left empty, sized for as many again.
    fn finish(&mut self) -> Result<ArrayRef, Mismatch> {
        Ok(match self {
            Column::Bool(b) => finish_bool(b),
            Column::I8(b) => finish_prim(b),
            Column::U8(b) => finish_prim(b),
            Column::I16(b) => finish_prim(b),
            Column::U16(b) => finish_prim(b),
            Column::I32(b) => finish_prim(b),
            Column::U32(b) => finish_prim(b),
            Column::I64(b) => finish_prim(b),
            Column::U64(b) => finish_prim(b),
            Column::F32(b) => finish_prim(b),
            Column::F64(b) => finish_prim(b),
            Column::Utf8(b) => {
                let a = b.finish();
                *b = StringBuilder::with_capacity(a.len(), a.value_data().len());
                Arc::new(a)
            }
            Column::Binary(b) => {
                let a = b.finish();
                *b = BinaryBuilder::with_capacity(a.len(), a.value_data().len());
                Arc::new(a)
            }
            Column::Time(s, n) => pair_array(DataType::UInt32, finish_prim(s), finish_prim(n))?,
            Column::Duration(s, n) => pair_array(DataType::Int32, finish_prim(s), finish_prim(n))?,
            Column::Struct(c) => Arc::new(c.finish()?),
            Column::List(c) => c.finish()?,
            Column::FixedList(c) => c.finish()?,
        })
    }

    /// Elements appended since the last `finish`.
    fn len(&self) -> usize {
        match self {
            Column::Bool(b) => b.len(),
            Column::I8(b) => b.len(),
            Column::U8(b) => b.len(),
            Column::I16(b) => b.len(),
            Column::U16(b) => b.len(),
            Column::I32(b) => b.len(),
            Column::U32(b) => b.len(),
            Column::I64(b) => b.len(),
            Column::U64(b) => b.len(),
            Column::F32(b) => b.len(),
            Column::F64(b) => b.len(),
            Column::Utf8(b) => b.len(),
            Column::Binary(b) => b.len(),
            Column::Time(s, _) => s.len(),
            Column::Duration(s, _) => s.len(),
            Column::Struct(c) => c.len,
            Column::List(c) => c.offsets.len() - 1,
            Column::FixedList(c) => c.len,
        }
    }
}

fn pair_array(ty: DataType, sec: ArrayRef, nsec: ArrayRef) -> Result<ArrayRef, Mismatch> {
    let arrays = vec![sec, nsec];
    StructArray::try_new(time_fields(ty), arrays, None)
        .map(|a| Arc::new(a) as ArrayRef)
        .map_err(|e| Mismatch(e.to_string()))
}

fn offsets_with_capacity(cap: usize) -> Vec<i32> {
    let mut offsets = Vec::with_capacity(cap.saturating_add(1));
    offsets.push(0);
    offsets
}

impl StructColumn {
    /// `None` for a type with no field that has an Arrow counterpart.
    fn new(layout: &StructLayout, cap: usize) -> Option<StructColumn> {
        let children: Vec<(usize, Column)> = layout
            .fields
            .iter()
            .enumerate()
            .filter_map(|(i, f)| Some((i, Column::for_field(f, cap)?)))
            .collect();
        (!children.is_empty()).then(|| StructColumn {
            fields: message_fields(layout),
            children,
            layout_len: layout.fields.len(),
            len: 0,
        })
    }

    fn append(&mut self, s: &crate::msg::Struct, path: &str) -> Result<(), Mismatch> {
        if s.fields.len() != self.layout_len {
            return Err(Mismatch(format!(
                "field `{path}`: {} has {} fields, its definition {}",
                s.type_name,
                s.fields.len(),
                self.layout_len
            )));
        }
        for (i, column) in &mut self.children {
            let (name, value) = &s.fields[*i];
            column.append(value, &join(path, name))?;
        }
        self.len += 1;
        Ok(())
    }

    fn finish_children(&mut self) -> Result<Vec<ArrayRef>, Mismatch> {
        self.len = 0;
        self.children.iter_mut().map(|(_, c)| c.finish()).collect()
    }

    fn finish(&mut self) -> Result<StructArray, Mismatch> {
        let arrays = self.finish_children()?;
        StructArray::try_new(self.fields.clone(), arrays, None).map_err(|e| Mismatch(e.to_string()))
    }
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_owned()
    } else {
        format!("{path}.{name}")
    }
}

impl ListColumn {
    fn append(&mut self, items: &[Value], path: &str) -> Result<(), Mismatch> {
        for (i, item) in items.iter().enumerate() {
            self.values.append(item, &format!("{path}[{i}]"))?;
        }
        let end = i32::try_from(self.values.len())
            .map_err(|_| Mismatch(format!("field `{path}`: over 2^31 list items in one batch")))?;
        self.offsets.push(end);
        Ok(())
    }

    fn finish(&mut self) -> Result<ArrayRef, Mismatch> {
        let rows = self.offsets.len() - 1;
        let offsets = std::mem::replace(&mut self.offsets, offsets_with_capacity(rows));
        let values = self.values.finish()?;
        let offsets = OffsetBuffer::new(offsets.into());
        ListArray::try_new(self.item.clone(), offsets, values, None)
            .map(|a| Arc::new(a) as ArrayRef)
            .map_err(|e| Mismatch(e.to_string()))
    }
}

impl FixedListColumn {
    fn append(&mut self, items: &[Value], path: &str) -> Result<(), Mismatch> {
        if items.len() != self.size {
            return Err(Mismatch(format!(
                "field `{path}`: {} items in a fixed array of {}",
                items.len(),
                self.size
            )));
        }
        for (i, item) in items.iter().enumerate() {
            self.values.append(item, &format!("{path}[{i}]"))?;
        }
        self.len += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<ArrayRef, Mismatch> {
        let size = i32::try_from(self.size).map_err(|_| Mismatch("fixed array too long".into()))?;
        self.len = 0;
        let values = self.values.finish()?;
        FixedSizeListArray::try_new(self.item.clone(), size, values, None)
            .map(|a| Arc::new(a) as ArrayRef)
            .map_err(|e| Mismatch(e.to_string()))
    }
}

/// The columns of a message's fields: one row per appended [`Value::Struct`].
pub struct MessageColumns {
    root: Option<StructColumn>,
    rows: usize,
}

impl MessageColumns {
    /// Columns for messages of `layout`, room for `rows` rows.
    pub fn new(layout: &StructLayout, rows: usize) -> Self {
        MessageColumns {
            root: StructColumn::new(layout, rows),
            rows: 0,
        }
    }

    /// Appends one decoded message. On `Err` the columns may hold part of the row: the
    /// batch is no longer usable (the writer gives the topic up).
    pub fn append(&mut self, message: &Value) -> Result<(), Mismatch> {
        match (&mut self.root, message) {
            (Some(root), Value::Struct(s)) => root.append(s, "")?,
            (None, Value::Struct(_)) => {}
            (_, other) => return Err(mismatch("", "a message", other)),
        }
        self.rows += 1;
        Ok(())
    }

    /// Rows appended since the last `finish`.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// One array per field column; the builders start over, sized for as many rows again.
    pub fn finish(&mut self) -> Result<Vec<ArrayRef>, Mismatch> {
        self.rows = 0;
        match &mut self.root {
            Some(root) => root.finish_children(),
            None => Ok(Vec::new()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::layout::resolve;
    use crate::msg::msgdef::{Flavor, parse_msg};
    use arrow::array::{Array, AsArray};
    use arrow::datatypes::{Float64Type, UInt32Type};

    fn layout(text: &str) -> Arc<StructLayout> {
        let dict = parse_msg(text, "p/msg/T", Flavor::Ros2).expect("parses");
        resolve(&dict, "p/msg/T").expect("resolves")
    }

    fn s(name: &str, fields: Vec<(&str, Value)>) -> Value {
        Value::Struct(crate::msg::Struct {
            type_name: name.into(),
            fields: fields.into_iter().map(|(n, v)| (n.into(), v)).collect(),
        })
    }

    fn row(x: u32, k: [f64; 2], ys: &[u32], data: &[u8]) -> Value {
        s(
            "p/msg/T",
            vec![
                ("inner", s("p/msg/In", vec![("x", Value::U32(x))])),
                (
                    "k",
                    Value::Array(k.iter().map(|v| Value::F64(*v)).collect()),
                ),
                (
                    "ys",
                    Value::Array(ys.iter().map(|v| Value::U32(*v)).collect()),
                ),
                ("data", Value::Bytes(data.to_vec())),
                ("e", s("p/msg/E", vec![])),
            ],
        )
    }

    const TEXT: &str = "In inner\nfloat64[2] k\nuint32[] ys\nuint8[] data\nE e\n===\nMSG: p/In\nuint32 x\n===\nMSG: p/E\n";

    #[test]
    fn rows_become_struct_list_and_binary_columns_over_several_batches() {
        let mut cols = MessageColumns::new(&layout(TEXT), 2);
        for batch in 0..3u32 {
            cols.append(&row(batch, [1.0, 2.0], &[batch; 3], b"ab"))
                .expect("fits");
            cols.append(&row(7, [3.0, 4.0], &[], b"")).expect("fits");
            assert_eq!(cols.rows(), 2);
            let arrays = cols.finish().expect("finishes");
            assert_eq!(cols.rows(), 0);
            assert_eq!(arrays.len(), 4, "the empty struct is left out");
            let inner = arrays[0].as_struct();
            assert_eq!(
                inner.column(0).as_primitive::<UInt32Type>().values(),
                &[batch, 7]
            );
            let k = arrays[1].as_fixed_size_list();
            assert_eq!(
                k.values().as_primitive::<Float64Type>().values(),
                &[1.0, 2.0, 3.0, 4.0]
            );
            let ys = arrays[2].as_list::<i32>();
            assert_eq!(ys.value_offsets(), &[0, 3, 3]);
            let data = arrays[3].as_binary::<i32>();
            assert_eq!((data.value(0), data.value(1)), (&b"ab"[..], &b""[..]));
            assert!(arrays.iter().all(|a| a.len() == 2 && a.null_count() == 0));
        }
    }

    #[test]
    fn values_that_do_not_fit_are_errors_naming_the_field() {
        let mut cols = MessageColumns::new(&layout(TEXT), 1);
        let bad = s(
            "p/msg/T",
            vec![
                ("inner", s("p/msg/In", vec![("x", Value::I8(1))])),
                ("k", Value::Array(vec![])),
                ("ys", Value::Array(vec![])),
                ("data", Value::Bytes(vec![])),
                ("e", s("p/msg/E", vec![])),
            ],
        );
        let err = cols.append(&bad).expect_err("int8 in a uint32 column");
        assert!(err.0.contains("`inner.x`"), "{}", err.0);
        let mut cols = MessageColumns::new(&layout("float64[2] k\n"), 1);
        let short = s("p/msg/T", vec![("k", Value::Array(vec![Value::F64(1.0)]))]);
        assert!(
            cols.append(&short)
                .expect_err("short")
                .0
                .contains("fixed array of 2")
        );
        assert!(cols.append(&Value::U8(1)).is_err());
    }
}
