//! `ingest::open` and a full read over arbitrary files. The first byte picks what the file
//! starts with (MCAP magic, ROS 1 bag line, nothing), so each reader gets its share.
#![no_main]

use std::io::Write;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let prefix: &[u8] = match pick % 3 {
        0 => duplo_batch::ingest::mcap_reader::MAGIC,
        1 => duplo_batch::ingest::rosbag1::MAGIC,
        _ => b"",
    };
    let dir = std::env::temp_dir();
    let path = dir.join(format!("duplo-fuzz-{}.bin", std::process::id()));
    let mut f = std::fs::File::create(&path).unwrap();
    f.write_all(prefix).unwrap();
    f.write_all(rest).unwrap();
    drop(f);
    for strict in [false, true] {
        if let Ok(rec) = ingest::open(&path, &OpenOptions { strict }) {
            let _ = rec.channels().len() + rec.attachments().len() + rec.metadata().len();
            for m in rec.messages(&ReadFilter::all()) {
                if m.is_err() {
                    break;
                }
            }
        }
    }
});
