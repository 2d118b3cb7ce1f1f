//! `ros2msg` schema texts for the types the recorder writes, with their dependency blocks.
//!
//! A schema is the root type's `.msg` text, then for each type it uses (depth first, in field
//! order, each once) a line of 80 `=`, a line `MSG: pkg/Type` and that type's text — the layout
//! rosbag2 and Foxglove write and `mcap-ros2-support`, rosbags and our own registry parse. The
//! texts are the shipped ones of `schemas/ros/` ([`super::shipped`], the table the registry
//! decodes with).

use super::msgdef::{BaseType, Flavor, parse_msg};

/// The types a recorded message may contain (their texts are [`super::shipped`]'s).
#[cfg(test)]
const RECORDED: &[&str] = &[
    "builtin_interfaces/msg/Time",
    "std_msgs/msg/Header",
    "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Quaternion",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/Vector3",
    "geometry_msgs/msg/Transform",
    "geometry_msgs/msg/TransformStamped",
    "tf2_msgs/msg/TFMessage",
    "sensor_msgs/msg/Image",
    "sensor_msgs/msg/RegionOfInterest",
    "sensor_msgs/msg/CameraInfo",
    "sensor_msgs/msg/JointState",
    "duplo_msgs/msg/ExecutionEvent",
    "duplo_msgs/msg/BrickState",
    "duplo_msgs/msg/BrickStateArray",
    "duplo_msgs/msg/FaultLabel",
];

/// The separator line rosbag2 writes between definitions.
const SEPARATOR: &str =
    "================================================================================";

fn text_of(type_name: &str) -> Option<&'static str> {
    super::shipped::definition(type_name)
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
    use crate::msg::{ChannelSchema, Registry};

    #[test]
    fn every_embedded_type_has_a_complete_schema_that_our_registry_resolves() {
        let registry = Registry::shared().expect("shipped");
        for name in RECORDED {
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
