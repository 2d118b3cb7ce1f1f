//! The two halves of ingest together: every message the readers hand out from the external
//! recordings (ROS 1 bags, rosbag2 sqlite and MCAP, plain MCAP) decodes with the decoder
//! the registry builds from that channel's own definition (or the shipped ones where the
//! file has none), and the undersized Image of the rosbags-rs bags still decodes as a message.

mod common;
use common::external;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
use duplo_batch::msg::{ChannelSchema, Decoder, Registry};

/// Opens `rel`, decodes every message, returns (messages, decoded).
fn decode_all(rel: &str) -> (usize, usize, Vec<String>) {
    let path = external(rel);
    let rec = ingest::open(&path, &OpenOptions::default()).unwrap_or_else(|e| panic!("{rel}: {e}"));
    let registry = Registry::shared().expect("shipped");
    let decoders: Vec<Result<Decoder, String>> = rec
        .channels()
        .iter()
        .map(|ch| {
            let (encoding, data) = ch
                .schema
                .as_ref()
                .map_or(("", &[][..]), |s| (s.encoding.as_str(), s.data.as_slice()));
            registry
                .decoder_for(&ChannelSchema {
                    type_name: &ch.message_type,
                    message_encoding: &ch.message_encoding,
                    schema_encoding: encoding,
                    schema: data,
                })
                .map_err(|e| format!("{}: {e}", ch.topic))
        })
        .collect();
    let (mut total, mut decoded, mut errors) = (0, 0, Vec::new());
    for msg in rec.messages(&ReadFilter::all()) {
        let msg = msg.unwrap_or_else(|e| panic!("{rel}: {e}"));
        total += 1;
        match &decoders[msg.channel] {
            Ok(d) => match d.decode(&msg.data) {
                Ok(_) => decoded += 1,
                Err(e) => errors.push(format!("{}: {e}", rec.channels()[msg.channel].topic)),
            },
            Err(e) => errors.push(e.clone()),
        }
    }
    (total, decoded, errors)
}

#[test]
fn every_message_of_the_external_recordings_decodes() {
    let recordings = [
        (
            "rosbags-rs-all-types/tests/test_bags/test_bag_mcap/test_bag_mcap.mcap",
            188,
        ),
        ("rosbags-rs-all-types/tests/test_bags/test_bag_sqlite3", 188),
        ("evo-tf-bags/test/data/tf_example.bag", 0),
        ("evo-tf-bags/test/data/tf_example", 0),
        ("evo-tf-bags/test/data/nav2_turtlebot.mcap", 0),
        (
            "fiducials-camera-bags/fiducial_slam/test/aruco_images.bag",
            16,
        ),
        ("robot-calibration-bags/launch/calibration_poses.bag", 0),
        ("rosbagjs-fixtures/fixtures/example.bag", 8647),
    ];
    for (rel, expected) in recordings {
        let (total, decoded, errors) = decode_all(rel);
        assert!(
            errors.is_empty(),
            "{rel}: {} of {total} failed:\n{}",
            errors.len(),
            errors[..errors.len().min(5)].join("\n")
        );
        assert!(total > 0, "{rel}: no messages");
        assert_eq!(decoded, total, "{rel}");
        if expected > 0 {
            assert_eq!(total, expected, "{rel}: message count");
        }
    }
}

/// webviz's bag whose led_array_msgs/Status connection has an empty definition: the reader
/// reports no schema for it and nothing is shipped for that type, so each of its messages is
/// a `NoDefinition` error naming the type — never a wrong value, never a panic.
#[test]
fn an_empty_ros1_definition_makes_its_messages_errors() {
    let (total, decoded, errors) = decode_all(
        "webviz-fixtures/packages/webviz-core/public/fixtures/bag-with-empty-message-definition.bag",
    );
    assert!(total > 0);
    assert_eq!(decoded + errors.len(), total);
    assert!(
        !errors.is_empty(),
        "the empty definition decoded everything"
    );
    for e in &errors {
        assert!(
            e.contains("no definition for led_array_msgs/msg/Status"),
            "{e}"
        );
    }
}
