//! `ros2msg` schema texts for the types the recorder writes, with their dependency blocks.
//!
//! A schema is the root type's `.msg` text, then for each type it uses (depth first, in field
//! order, each once) a line of 80 `=`, a line `MSG: pkg/Type` and that type's text — the layout
//! rosbag2 and Foxglove write and `mcap-ros2-support`, rosbags and our own registry parse. The
//! texts are those shipped in `schemas/ros/` (embedded here for the types this module encodes;
//! `ingest::decode::registry` embeds the whole directory for decoding).

use crate::ingest::decode::msgdef::{BaseType, Flavor, parse_msg};

/// (canonical type name, `.msg` text) of every type a recorded message may contain.
const DEFINITIONS: &[(&str, &str)] = &[
    (
        "builtin_interfaces/msg/Time",
        include_str!("../../../schemas/ros/builtin_interfaces/msg/Time.msg"),
    ),
    (
        "std_msgs/msg/Header",
        include_str!("../../../schemas/ros/std_msgs/msg/Header.msg"),
    ),
    (
        "geometry_msgs/msg/Point",
        include_str!("../../../schemas/ros/geometry_msgs/msg/Point.msg"),
    ),
    (
        "geometry_msgs/msg/Quaternion",
        include_str!("../../../schemas/ros/geometry_msgs/msg/Quaternion.msg"),
    ),
    (
        "geometry_msgs/msg/Pose",
        include_str!("../../../schemas/ros/geometry_msgs/msg/Pose.msg"),
    ),
    (
        "geometry_msgs/msg/Vector3",
        include_str!("../../../schemas/ros/geometry_msgs/msg/Vector3.msg"),
    ),
    (
        "geometry_msgs/msg/Transform",
        include_str!("../../../schemas/ros/geometry_msgs/msg/Transform.msg"),
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        include_str!("../../../schemas/ros/geometry_msgs/msg/TransformStamped.msg"),
    ),
    (
        "tf2_msgs/msg/TFMessage",
        include_str!("../../../schemas/ros/tf2_msgs/msg/TFMessage.msg"),
    ),
    (
        "sensor_msgs/msg/Image",
        include_str!("../../../schemas/ros/sensor_msgs/msg/Image.msg"),
    ),
    (
        "sensor_msgs/msg/RegionOfInterest",
        include_str!("../../../schemas/ros/sensor_msgs/msg/RegionOfInterest.msg"),
    ),
    (
        "sensor_msgs/msg/CameraInfo",
        include_str!("../../../schemas/ros/sensor_msgs/msg/CameraInfo.msg"),
    ),
    (
        "sensor_msgs/msg/JointState",
        include_str!("../../../schemas/ros/sensor_msgs/msg/JointState.msg"),
    ),
    (
        "duplo_msgs/msg/ExecutionEvent",
        include_str!("../../../schemas/ros/duplo_msgs/msg/ExecutionEvent.msg"),
    ),
    (
        "duplo_msgs/msg/BrickState",
        include_str!("../../../schemas/ros/duplo_msgs/msg/BrickState.msg"),
    ),
    (
        "duplo_msgs/msg/BrickStateArray",
        include_str!("../../../schemas/ros/duplo_msgs/msg/BrickStateArray.msg"),
    ),
    (
        "duplo_msgs/msg/FaultLabel",
        include_str!("../../../schemas/ros/duplo_msgs/msg/FaultLabel.msg"),
    ),
];

/// The separator line rosbag2 writes between definitions.
const SEPARATOR: &str =
    "================================================================================";

fn text_of(type_name: &str) -> Option<&'static str> {
    DEFINITIONS
        .iter()
        .find(|(name, _)| *name == type_name)
        .map(|(_, text)| *text)
}

/// The message types `type_name`'s fields name directly, in field order.
fn direct_dependencies(type_name: &str, text: &str) -> Option<Vec<String>> {
    let dict = parse_msg(text, type_name, Flavor::Ros2).ok()?;
    let def = dict.get(type_name)?;
    Some(
        def.fields
            .iter()
            .filter_map(|f| match &f.ty.base {
                BaseType::Named(name) => Some(name.clone()),
                _ => None,
            })
            .collect(),
    )
}

/// Appends the dependencies of `type_name` depth first, each once.
fn collect_dependencies(type_name: &str, seen: &mut Vec<String>) -> Option<()> {
    let text = text_of(type_name)?;
    for dep in direct_dependencies(type_name, text)? {
        if !seen.contains(&dep) {
            seen.push(dep.clone());
            collect_dependencies(&dep, seen)?;
        }
    }
    Some(())
}

/// `pkg/msg/Type` → `pkg/Type`, the spelling of rosbag2's `MSG:` lines.
fn short_name(type_name: &str) -> String {
    type_name.replacen("/msg/", "/", 1)
}

/// The `ros2msg` schema of `type_name` with every dependency block, or `None` for a type
/// whose definition is not embedded here (or does not parse).
pub fn ros2msg_schema(type_name: &str) -> Option<String> {
    let mut text = text_of(type_name)?.to_owned();
    let mut deps = Vec::new();
    collect_dependencies(type_name, &mut deps)?;
    for dep in deps {
        let dep_text = text_of(&dep)?;
        if !text.ends_with('\n') {
            text.push('\n');
        }
        text.push_str(SEPARATOR);
        text.push_str("\nMSG: ");
        text.push_str(&short_name(&dep));
        text.push('\n');
        text.push_str(dep_text);
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::decode::{ChannelSchema, Registry};

    #[test]
    fn every_embedded_type_has_a_complete_schema_that_our_registry_resolves() {
        let registry = Registry::shared().expect("shipped");
        for (name, _) in DEFINITIONS {
            let schema = ros2msg_schema(name).unwrap_or_else(|| panic!("{name}"));
            // Decoding from the schema alone: the registry fills nothing we forgot, because a
            // fresh dictionary built from the text must contain every dependency.
            let dict = registry
                .dictionary_for(&ChannelSchema {
                    type_name: name,
                    message_encoding: "cdr",
                    schema_encoding: "ros2msg",
                    schema: schema.as_bytes(),
                })
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(dict.get(name).is_some(), "{name}");
            let own = parse_msg(&schema, name, Flavor::Ros2).expect("parses");
            let mut deps = Vec::new();
            collect_dependencies(name, &mut deps).expect("deps");
            for dep in deps {
                assert!(
                    own.get(&dep).is_some(),
                    "{name}: {dep} missing from its schema"
                );
            }
        }
    }

    #[test]
    fn tf_schema_lists_dependencies_depth_first() {
        let schema = ros2msg_schema("tf2_msgs/msg/TFMessage").expect("known");
        let order: Vec<&str> = schema
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        assert_eq!(
            order,
            [
                "geometry_msgs/TransformStamped",
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/Transform",
                "geometry_msgs/Vector3",
                "geometry_msgs/Quaternion",
            ]
        );
        assert!(ros2msg_schema("no_pkg/msg/Nothing").is_none());
    }
}
