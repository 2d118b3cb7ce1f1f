//! The target-spec reader never panics: arbitrary text, and the reference spec with random
//! bytes replaced, deleted or inserted, either parse or give an error that names a brick, a
//! field or a YAML position, on one line.

use duplo_batch::model::{Catalog, SpecError, TargetSpec};
use proptest::prelude::*;

fn check(text: &str) {
    match TargetSpec::from_yaml(text, Catalog::embedded()) {
        Ok(spec) => assert!(!spec.bricks.is_empty()),
        Err(e) => {
            let message = e.to_string();
            assert_eq!(message.lines().count(), 1, "{message:?}");
            let located = match &e {
                SpecError::Yaml(_) => message.starts_with("malformed YAML"),
                SpecError::UnknownField(_) => message.contains("unknown field \""),
                SpecError::Field { .. }
                | SpecError::DuplicateName { .. }
                | SpecError::Disconnected { .. } => message.starts_with("brick "),
                SpecError::Overlap { .. } => message.starts_with("bricks "),
                SpecError::Empty | SpecError::UnsupportedVersion(_) => {
                    message.starts_with("field ")
                }
            };
            assert!(located, "{message:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        check(&text);
    }

    #[test]
    fn mutated_reference_never_panics(
        edits in prop::collection::vec((0usize..1000, any::<u8>(), 0u8..3), 1..8)
    ) {
        let mut bytes = duplo_batch::REFERENCE_7_YAML.as_bytes().to_vec();
        for (at, byte, kind) in edits {
            let at = at % (bytes.len() + 1);
            match kind {
                0 if at < bytes.len() => bytes[at] = byte,
                1 if at < bytes.len() => { bytes.remove(at); }
                _ => bytes.insert(at, byte),
            }
        }
        check(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_numbers_in_a_block_never_panic(
        x in prop::num::f64::ANY, y in prop::num::f64::ANY, z in prop::num::f64::ANY,
        yaw in prop::num::f64::ANY,
    ) {
        let text = format!(
            "blocks:\n- {{name: a, type: brick_2x2, color: red, pos: [{x:?}, {y:?}, {z:?}], rotation: [0, 0, {yaw:?}]}}\n"
        );
        check(&text);
    }
}
