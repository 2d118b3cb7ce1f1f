//! The Arrow schema of a topic table, derived from the message type's resolved layout.
//!
//! | ROS | Arrow |
//! |---|---|
//! | `bool` | `Boolean` |
//! | `int8` … `uint64` (`byte`, `char` as `uint8`) | `Int8` … `UInt64` |
//! | `float32`, `float64` | `Float32`, `Float64` |
//! | `string`, `wstring` (bounded or not) | `Utf8` |
//! | ROS 1 `time` / `duration` | `Struct{sec: UInt32, nanosec: UInt32}` / `Struct{sec: Int32, nanosec: Int32}` |
//! | nested message (`builtin_interfaces/Time` too) | `Struct` of its fields |
//! | `uint8[]`, `uint8[N]`, `uint8[<=N]` (also `byte`, `char`) | `Binary` |
//! | `T[N]` | `FixedSizeList<T, N>` |
//! | `T[]`, `T[<=N]` | `List<T>` |
//!
//! Nothing is nullable: a decoded message has every field. A message type without fields
//! (`std_msgs/Empty`) has no Arrow counterpart (Parquet cannot store an empty group): a field of
//! such a type, or an array of them, is left out of the table.

use std::collections::HashMap;
use std::sync::Arc;

use arrow::datatypes::{DataType, Field, FieldRef, Fields, Schema, TimeUnit};

use crate::msg::msgdef::{ArrayKind, Primitive};
use crate::msg::{Elem, FieldLayout, StructLayout};

/// Version of the topic-table layout: the three leading columns and the type mapping above.
/// Bumped whenever either changes; written as `duplo.schema_version`.
pub const SCHEMA_VERSION: &str = "1";

/// Column of the log time (Timestamp(ns, UTC)).
pub const LOG_TIME: &str = "log_time";
/// Column of the publish time (Timestamp(ns, UTC)).
pub const PUBLISH_TIME: &str = "publish_time";
/// Column of the run id (Utf8, hex BLAKE3 of the log).
pub const RUN_ID: &str = "run_id";

/// The columns every topic table starts with.
pub const LEADING_COLUMNS: [&str; 3] = [LOG_TIME, PUBLISH_TIME, RUN_ID];

/// `Timestamp(Nanosecond, "UTC")`: the type of `log_time` and `publish_time`.
pub fn timestamp_type() -> DataType {
    DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into()))
}

/// The name list items carry (Arrow's default).
pub(crate) const ITEM: &str = "item";

/// The Arrow type of one element of `elem`, `None` for a message type without fields.
pub fn elem_type(elem: &Elem) -> Option<DataType> {
    match elem {
        Elem::Prim(p) => Some(primitive_type(*p)),
        Elem::String { .. } => Some(DataType::Utf8),
        Elem::Struct(layout) => {
            let fields = message_fields(layout);
            (!fields.is_empty()).then_some(DataType::Struct(fields))
        }
    }
}

/// The Arrow type of a primitive (ROS 1 `time` and `duration` as two-field structs).
pub fn primitive_type(p: Primitive) -> DataType {
    match p {
        Primitive::Bool => DataType::Boolean,
        Primitive::Int8 => DataType::Int8,
        Primitive::UInt8 => DataType::UInt8,
        Primitive::Int16 => DataType::Int16,
        Primitive::UInt16 => DataType::UInt16,
        Primitive::Int32 => DataType::Int32,
        Primitive::UInt32 => DataType::UInt32,
        Primitive::Int64 => DataType::Int64,
        Primitive::UInt64 => DataType::UInt64,
        Primitive::Float32 => DataType::Float32,
        Primitive::Float64 => DataType::Float64,
        Primitive::Time => DataType::Struct(time_fields(DataType::UInt32)),
        Primitive::Duration => DataType::Struct(time_fields(DataType::Int32)),
    }
}

/// `sec` and `nanosec` of type `ty`, as `builtin_interfaces/Time` names them.
pub(crate) fn time_fields(ty: DataType) -> Fields {
    Fields::from(vec![
        Field::new("sec", ty.clone(), false),
        Field::new("nanosec", ty, false),
    ])
}

/// Whether a field is a byte array (stored as `Binary`).
pub fn is_byte_array(field: &FieldLayout) -> bool {
    field.array.is_some() && field.elem == Elem::Prim(Primitive::UInt8)
}

/// The list item field of an array of `ty`.
pub(crate) fn item_field(ty: DataType) -> FieldRef {
    Arc::new(Field::new(ITEM, ty, false))
}

/// The Arrow type of a field, `None` where its element type has no fields.
pub fn field_type(field: &FieldLayout) -> Option<DataType> {
    if is_byte_array(field) {
        return Some(DataType::Binary);
    }
    let elem = elem_type(&field.elem)?;
    Some(match field.array {
        None => elem,
        Some(ArrayKind::Fixed(n)) => {
            DataType::FixedSizeList(item_field(elem), i32::try_from(n).ok()?)
        }
        Some(ArrayKind::Bounded(_) | ArrayKind::Unbounded) => DataType::List(item_field(elem)),
    })
}

/// The Arrow fields of a message type, in definition order (fields without an Arrow
/// counterpart left out).
pub fn message_fields(layout: &StructLayout) -> Fields {
    layout
        .fields
        .iter()
        .filter_map(|f| Some(Field::new(&*f.name, field_type(f)?, false)))
        .collect()
}

/// What the Parquet key-value metadata says about a topic table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TableMeta {
    pub topic: String,
    /// The message type as the recording names it.
    pub ros_type: String,
    /// `cdr` or `ros1`.
    pub message_encoding: String,
    /// The definition text as the recording carries it (empty where it carries none and the
    /// shipped definitions decoded it).
    pub definition: String,
    /// `ros2msg`, `ros2idl`, `ros1msg`, or `shipped`.
    pub definition_encoding: String,
    pub run_id: String,
}

impl TableMeta {
    /// The key-value pairs, all under `duplo.`.
    pub fn pairs(&self) -> Vec<(String, String)> {
        [
            ("duplo.schema_version", SCHEMA_VERSION),
            ("duplo.topic", &self.topic),
            ("duplo.ros_type", &self.ros_type),
            ("duplo.message_encoding", &self.message_encoding),
            ("duplo.ros_definition", &self.definition),
            ("duplo.ros_definition_encoding", &self.definition_encoding),
            ("duplo.run_id", &self.run_id),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v.to_owned()))
        .collect()
    }
}

/// The full schema of a topic table: `log_time`, `publish_time`, `run_id`, then the message's
/// fields; the metadata of `meta` in the schema's metadata. `Err` names a message field that
/// collides with a leading column.
pub fn table_schema(layout: &StructLayout, meta: &TableMeta) -> Result<Schema, String> {
    let mut fields = vec![
        Field::new(LOG_TIME, timestamp_type(), false),
        Field::new(PUBLISH_TIME, timestamp_type(), false),
        Field::new(RUN_ID, DataType::Utf8, false),
    ];
    for field in message_fields(layout).iter() {
        if LEADING_COLUMNS.contains(&field.name().as_str()) {
            return Err(format!(
                "{} has a field `{}`, the name of an export column",
                layout.type_name,
                field.name()
            ));
        }
        fields.push(field.as_ref().clone());
    }
    let metadata: HashMap<String, String> = meta.pairs().into_iter().collect();
    Ok(Schema::new(fields).with_metadata(metadata))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::layout::resolve;
    use crate::msg::msgdef::{Flavor, parse_msg};

    fn layout(text: &str) -> Arc<StructLayout> {
        let dict = parse_msg(text, "p/msg/T", Flavor::Ros2).expect("parses");
        resolve(&dict, "p/msg/T").expect("resolves")
    }

    #[test]
    fn every_kind_of_field_maps_to_its_arrow_type() {
        let l = layout(
            "bool b\nint16 i\nfloat64 f\nstring s\nstring<=5 bs\nuint8[] data\nbyte[4] id\n\
             float64[9] k\nint32[] xs\nint32[<=3] ys\nIn inner\nIn[] inners\n\
             ===\nMSG: p/In\nuint32 x\n",
        );
        let fields = message_fields(&l);
        let types: Vec<(&str, &DataType)> = fields
            .iter()
            .map(|f| (f.name().as_str(), f.data_type()))
            .collect();
        let inner = DataType::Struct(Fields::from(vec![Field::new("x", DataType::UInt32, false)]));
        assert_eq!(
            types,
            [
                ("b", &DataType::Boolean),
                ("i", &DataType::Int16),
                ("f", &DataType::Float64),
                ("s", &DataType::Utf8),
                ("bs", &DataType::Utf8),
                ("data", &DataType::Binary),
                ("id", &DataType::Binary),
                (
                    "k",
                    &DataType::FixedSizeList(item_field(DataType::Float64), 9)
                ),
                ("xs", &DataType::List(item_field(DataType::Int32))),
                ("ys", &DataType::List(item_field(DataType::Int32))),
                ("inner", &inner),
                ("inners", &DataType::List(item_field(inner.clone()))),
            ]
        );
        assert!(fields.iter().all(|f| !f.is_nullable()));
    }

    #[test]
    fn ros1_time_is_a_struct_and_empty_messages_are_left_out() {
        let dict = parse_msg(
            "time t\nduration d\nE e\nE[] es\n===\nMSG: p/E\n",
            "p/T",
            Flavor::Ros1,
        )
        .expect("parses");
        let l = resolve(&dict, "p/T").expect("resolves");
        let fields = message_fields(&l);
        assert_eq!(fields.len(), 2);
        assert_eq!(
            fields[0].data_type(),
            &DataType::Struct(time_fields(DataType::UInt32))
        );
        assert_eq!(
            fields[1].data_type(),
            &DataType::Struct(time_fields(DataType::Int32))
        );
    }

    #[test]
    fn the_table_leads_with_times_and_run_id_and_carries_its_metadata() {
        let meta = TableMeta {
            topic: "/t".into(),
            ros_type: "p/msg/T".into(),
            message_encoding: "cdr".into(),
            definition: "int8 a\n".into(),
            definition_encoding: "ros2msg".into(),
            run_id: "ab".into(),
        };
        let schema = table_schema(&layout("int8 a\n"), &meta).expect("no clash");
        let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
        assert_eq!(names, ["log_time", "publish_time", "run_id", "a"]);
        assert_eq!(schema.field(0).data_type(), &timestamp_type());
        assert_eq!(schema.metadata()["duplo.schema_version"], SCHEMA_VERSION);
        assert_eq!(schema.metadata()["duplo.ros_type"], "p/msg/T");
        let clash = table_schema(&layout("int64 log_time\n"), &meta).expect_err("clash");
        assert!(clash.contains("`log_time`"), "{clash}");
    }
}
