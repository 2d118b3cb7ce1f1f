//! The streaming MCAP record reader over arbitrary bytes (after the magic): it must end, with
//! records, warnings or one error, and never panic.
#![no_main]

use std::path::Path;

use duplo_batch::ingest::mcap_reader::{MAGIC, RecordStream};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(data);
    for strict in [false, true] {
        let mut stream = RecordStream::new(Path::new("fuzz.mcap"), &bytes, strict);
        while let Some(r) = stream.next_record() {
            if r.is_err() {
                break;
            }
        }
    }
});
