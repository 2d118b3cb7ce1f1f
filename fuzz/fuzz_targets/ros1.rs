//! ROS 1 decoding (dynamic, typed, pixels) of arbitrary bytes; the first byte picks the type.
#![no_main]

mod decode_common;

use duplo_batch::msg::WireFormat;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| decode_common::decode_all(data, WireFormat::Ros1));
