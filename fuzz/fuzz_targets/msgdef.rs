//! Definition parser (ros2msg, ros1msg, ros2idl) and resolver on arbitrary text, then the
//! dynamic decoders on arbitrary bytes with whatever definition came out. Input: one
//! selector byte, the definition text, a NUL, the message bytes.
#![no_main]

use duplo_batch::msg::layout::resolve;
use duplo_batch::msg::msgdef::{Flavor, parse_idl, parse_msg};
use duplo_batch::msg::{Decoder, WireFormat};
use libfuzzer_sys::fuzz_target;

const ROOT: &str = "fuzz/msg/Root";

fuzz_target!(|data: &[u8]| {
    let Some((&selector, rest)) = data.split_first() else {
        return;
    };
    let (text, bytes) = match rest.iter().position(|&b| b == 0) {
        Some(nul) => (&rest[..nul], &rest[nul + 1..]),
        None => (rest, &[][..]),
    };
    let text = String::from_utf8_lossy(text);
    let dict = match selector % 3 {
        0 => parse_msg(&text, ROOT, Flavor::Ros2),
        1 => parse_msg(&text, ROOT, Flavor::Ros1),
        _ => parse_idl(&text, ROOT),
    };
    let Ok(dict) = dict else { return };
    for def in dict.iter() {
        let _ = resolve(&dict, &def.name);
    }
    if let Ok(layout) = resolve(&dict, ROOT) {
        for format in [WireFormat::Cdr, WireFormat::Ros1] {
            let _ = Decoder::new(layout.clone(), format).decode(bytes);
        }
    }
});
