//! Reads and decodes every message of a recording through `duplo_batch::ingest` and prints
//! what it did, as one JSON object: messages, bytes (message data), file_bytes (on disk),
//! open_s, read_s, seconds (open + read), mb_s and msgs_s (file bytes and messages per second
//! of `seconds`), warnings, and a checksum over the decoded fields.
//!
//! Each channel is decoded with the typed fast path where its type has one (`Image`,
//! `CompressedImage`, `CameraInfo`, `JointState`, `TFMessage`), else with the dynamic decoder
//! built from its schema; `--dynamic` uses the dynamic decoder for every channel. `--topic T`
//! (repeatable) reads only those topics. Messages are read with the borrowing
//! `Messages::next_ref` and raw images decoded as `ImageView` (pixels borrowed from the
//! decompressed chunk or the file map, no copy); `--owned` reads them as owned `RawMessage`s
//! through the `Iterator` and decodes owned `Image`s instead (two copies of each image).
//! Chunks are decompressed on the rayon pool (`RAYON_NUM_THREADS` sets its size). Decoded values feed the checksum and
//! `std::hint::black_box`, so nothing is optimised away. For throughput and memory
//! (`/usr/bin/time -v`), e.g.
//! `cargo run --release --example read_all -- run.mcap`.
//! The ingest benchmark (`benches/ingest_vs_python.sh`) runs it.

use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

use duplo_batch::ingest::{self, Channel, OpenOptions, ReadFilter};
use duplo_batch::msg::{
    CameraInfo, ChannelSchema, CompressedImage, Decoder, Image, ImageView, JointState, Registry,
    TfMessage, TypedMessage, Value, WireFormat,
};

/// How one channel's messages are decoded.
enum Decode {
    Image(WireFormat),
    ImageOwned(WireFormat),
    CompressedImage(WireFormat),
    CameraInfo(WireFormat),
    JointState(WireFormat),
    Tf(WireFormat),
    Dynamic(Box<Decoder>),
}

fn decoder_for(ch: &Channel, dynamic: bool, owned: bool) -> Result<Decode, String> {
    let (schema_encoding, schema): (&str, &[u8]) = match &ch.schema {
        Some(s) => (&s.encoding, &s.data),
        None => ("", b""),
    };
    let cs = ChannelSchema {
        type_name: &ch.message_type,
        message_encoding: &ch.message_encoding,
        schema_encoding,
        schema,
    };
    let wire = Registry::wire_format(&cs).map_err(|e| e.to_string())?;
    let short = ch.message_type.replace("/msg/", "/");
    if !dynamic {
        match short.as_str() {
            "sensor_msgs/Image" if owned => return Ok(Decode::ImageOwned(wire)),
            "sensor_msgs/Image" => return Ok(Decode::Image(wire)),
            "sensor_msgs/CompressedImage" => return Ok(Decode::CompressedImage(wire)),
            "sensor_msgs/CameraInfo" => return Ok(Decode::CameraInfo(wire)),
            "sensor_msgs/JointState" => return Ok(Decode::JointState(wire)),
            "tf2_msgs/TFMessage" => return Ok(Decode::Tf(wire)),
            _ => {}
        }
    }
    let registry = Registry::shared().map_err(|e| e.to_string())?;
    let d = registry.decoder_for(&cs).map_err(|e| e.to_string())?;
    Ok(Decode::Dynamic(Box::new(d)))
}

/// A cheap fold over a value tree: counts leaves, adds scalars and byte lengths.
fn touch(v: &Value) -> u64 {
    match v {
        Value::Struct(s) => s.fields.iter().map(|(_, v)| touch(v)).sum(),
        Value::Array(items) => items.iter().map(touch).sum::<u64>() + 1,
        Value::Bytes(b) => b.len() as u64 + u64::from(b.last().copied().unwrap_or(0)),
        Value::String(s) => s.len() as u64,
        Value::F64(x) => x.to_bits() & 0xff,
        Value::F32(x) => u64::from(x.to_bits() & 0xff),
        other => other.as_f64().map_or(1, |x| x as u64 & 0xff),
    }
}

/// Decodes one message and folds some of its fields into a number.
fn decode(d: &Decode, bytes: &[u8]) -> Result<u64, String> {
    let e = |e: duplo_batch::msg::DecodeError| e.to_string();
    Ok(match d {
        Decode::Image(w) => {
            let m = black_box(ImageView::decode(bytes, *w).map_err(e)?);
            let last = m.data.last().copied().unwrap_or(0);
            m.data.len() as u64 + u64::from(last) + u64::from(m.width) + m.header.stamp_nanos as u64
        }
        Decode::ImageOwned(w) => {
            let m = black_box(Image::decode(bytes, *w).map_err(e)?);
            let last = m.data.last().copied().unwrap_or(0);
            m.data.len() as u64 + u64::from(last) + u64::from(m.width) + m.header.stamp_nanos as u64
        }
        Decode::CompressedImage(w) => {
            let m = black_box(CompressedImage::decode(bytes, *w).map_err(e)?);
            m.data.len() as u64 + m.header.stamp_nanos as u64
        }
        Decode::CameraInfo(w) => {
            let m = black_box(CameraInfo::decode(bytes, *w).map_err(e)?);
            m.k[0].to_bits() + u64::from(m.width)
        }
        Decode::JointState(w) => {
            let m = black_box(JointState::decode(bytes, *w).map_err(e)?);
            let p: f64 = m.position.iter().chain(&m.velocity).chain(&m.effort).sum();
            m.name.len() as u64 + (p.to_bits() & 0xff) + m.header.stamp_nanos as u64
        }
        Decode::Tf(w) => {
            let m = black_box(TfMessage::decode(bytes, *w).map_err(e)?);
            let z: f64 = m
                .transforms
                .iter()
                .map(|t| t.translation[2] + t.rotation[3])
                .sum();
            m.transforms.len() as u64 + (z.to_bits() & 0xff)
        }
        Decode::Dynamic(d) => touch(&black_box(d.decode(bytes).map_err(e)?)),
    })
}

fn main() -> ExitCode {
    let mut path = None;
    let mut dynamic = false;
    let mut owned = false;
    let mut topics = Vec::new();
    let mut args = std::env::args_os().skip(1);
    while let Some(a) = args.next() {
        match a.to_str() {
            Some("--dynamic") => dynamic = true,
            Some("--owned") => owned = true,
            Some("--topic") => match args.next().and_then(|t| t.into_string().ok()) {
                Some(t) => topics.push(t),
                None => path = None,
            },
            _ => path = Some(a),
        }
    }
    let Some(path) = path else {
        eprintln!("usage: read_all RECORDING [--dynamic] [--owned] [--topic T]...");
        return ExitCode::FAILURE;
    };
    let t0 = Instant::now();
    let rec = match ingest::open(&path, &OpenOptions::default()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let decoders: Vec<Result<Decode, String>> = rec
        .channels()
        .iter()
        .map(|ch| decoder_for(ch, dynamic, owned))
        .collect();
    let open_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let (mut n, mut bytes, mut checksum) = (0u64, 0u64, 0u64);
    let filter = ReadFilter {
        topics,
        ..ReadFilter::all()
    };
    let mut messages = rec.messages(&filter);
    let mut one = |channel: usize, log_time_ns: i64, data: &[u8]| -> Result<(), ExitCode> {
        let decoded = match &decoders[channel] {
            Ok(d) => decode(d, data),
            Err(e) => Err(e.clone()),
        };
        match decoded {
            Ok(c) => checksum = checksum.wrapping_add(c),
            Err(e) => {
                let topic = &rec.channels()[channel].topic;
                eprintln!("error: {topic} at {log_time_ns}: {e}");
                return Err(ExitCode::from(2));
            }
        }
        n += 1;
        bytes += data.len() as u64;
        Ok(())
    };
    let read = if owned {
        messages.try_for_each(|m| match m {
            Ok(m) => one(m.channel, m.log_time_ns, &m.data),
            Err(e) => {
                eprintln!("error: {e}");
                Err(ExitCode::from(2))
            }
        })
    } else {
        loop {
            match messages.next_ref() {
                None => break Ok(()),
                Some(Ok(m)) => {
                    if let Err(code) = one(m.channel, m.log_time_ns, m.data) {
                        break Err(code);
                    }
                }
                Some(Err(e)) => {
                    eprintln!("error: {e}");
                    break Err(ExitCode::from(2));
                }
            }
        }
    };
    if let Err(code) = read {
        return code;
    }
    let read_s = t1.elapsed().as_secs_f64();
    let seconds = t0.elapsed().as_secs_f64();
    let warnings = rec.warnings().len() + messages.warnings().len();
    let file_bytes = rec.info().size_bytes;
    println!(
        "{{\"messages\": {n}, \"bytes\": {bytes}, \"file_bytes\": {file_bytes}, \"open_s\": {open_s:.3}, \"read_s\": {read_s:.3}, \"seconds\": {seconds:.3}, \"mb_s\": {:.1}, \"msgs_s\": {:.0}, \"warnings\": {warnings}, \"checksum\": {checksum}}}",
        file_bytes as f64 / 1e6 / seconds,
        n as f64 / seconds
    );
    ExitCode::SUCCESS
}
