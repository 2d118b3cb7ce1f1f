//! Helpers the peer tests share: the JSON cases the Python peers print, running a peer,
//! and the field-by-field comparison of our values with rosbags'.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use duplo_batch::msg::{ChannelSchema, Value};
use serde_json::Value as J;

/// One message as rosbags serialised (or read) it.
#[derive(Debug, serde::Deserialize)]
pub struct Case {
    #[serde(rename = "type")]
    pub type_name: String,
    pub format: String,
    pub big_endian: bool,
    pub schema_encoding: String,
    pub schema: String,
    pub hex: String,
    /// rosbags' decoding; `None` when rosbags could not decode it (see `error`).
    #[serde(default)]
    pub value: Option<J>,
    #[serde(default)]
    pub error: Option<String>,
    /// For messages read from a recording.
    #[serde(default)]
    pub path: String,
    #[serde(default)]
    pub topic: String,
}

impl Case {
    pub fn bytes(&self) -> Vec<u8> {
        (0..self.hex.len() / 2)
            .map(|i| u8::from_str_radix(&self.hex[2 * i..2 * i + 2], 16).unwrap_or(0))
            .collect()
    }

    pub fn label(&self) -> String {
        let order = if self.big_endian { "BE" } else { "LE" };
        format!("{} ({} {order})", self.type_name, self.format)
    }
}

/// Runs a peer script under `tests/peers/` with `DUPLO_PYTHON` and parses its JSON cases.
pub fn run_peer(script: &str, args: &[&str]) -> Result<Vec<Case>> {
    let python = std::env::var("DUPLO_PYTHON").context(
        "DUPLO_PYTHON is not set: run scripts/test, or point it at a Python with rosbags",
    )?;
    let script = format!("{}/tests/peers/{script}", env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(&python)
        .arg(&script)
        .args(args)
        .output()
        .with_context(|| format!("running {python} {script}"))?;
    if !out.status.success() {
        bail!("{script} failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(serde_json::from_slice(&out.stdout)?)
}

/// Differences between our value and rosbags' JSON, as `path: what` lines.
pub fn compare(ours: &Value, theirs: &J, path: &str, errs: &mut Vec<String>) {
    let mismatch =
        |errs: &mut Vec<String>| errs.push(format!("{path}: ours {ours:?}, rosbags {theirs}"));
    match (ours, theirs) {
        (Value::Struct(s), J::Object(m)) => {
            let dummy = "structure_needs_at_least_one_member";
            let ours_names: Vec<&str> = s
                .fields
                .iter()
                .map(|(n, _)| &**n)
                .filter(|n| *n != dummy)
                .collect();
            let mut theirs_names: Vec<&str> = m
                .keys()
                .map(String::as_str)
                .filter(|n| *n != dummy)
                .collect();
            let mut sorted = ours_names.clone();
            sorted.sort_unstable();
            theirs_names.sort_unstable();
            if sorted != theirs_names {
                errs.push(format!(
                    "{path}: fields {ours_names:?} vs rosbags {theirs_names:?}"
                ));
                return;
            }
            for (name, value) in &s.fields {
                if let Some(t) = m.get(&**name) {
                    compare(value, t, &format!("{path}.{name}"), errs);
                }
            }
        }
        (Value::Bytes(b), J::Array(a)) if b.len() == a.len() => {
            for (i, (v, t)) in b.iter().zip(a).enumerate() {
                compare(&Value::U8(*v), t, &format!("{path}[{i}]"), errs);
            }
        }
        (Value::Array(items), J::Array(a)) if items.len() == a.len() => {
            for (i, (v, t)) in items.iter().zip(a).enumerate() {
                compare(v, t, &format!("{path}[{i}]"), errs);
            }
        }
        (Value::Time { sec, nsec }, J::Object(m)) => {
            if m.get("sec").and_then(J::as_u64) != Some((*sec).into())
                || m.get("nanosec").and_then(J::as_u64) != Some((*nsec).into())
            {
                mismatch(errs);
            }
        }
        (Value::Duration { sec, nsec }, J::Object(m)) => {
            if m.get("sec").and_then(J::as_i64) != Some((*sec).into())
                || m.get("nanosec").and_then(J::as_i64) != Some((*nsec).into())
            {
                mismatch(errs);
            }
        }
        (Value::String(s), J::String(t)) if s == t => {}
        (Value::Bool(b), J::Bool(t)) if b == t => {}
        (Value::F32(v), J::Number(n)) if n.as_f64().map(|t| t as f32) == Some(*v) => {}
        (Value::F64(v), J::Number(n)) if n.as_f64().is_some_and(|t| close(t, *v)) => {}
        (Value::U64(v), J::Number(n)) if n.as_u64() == Some(*v) => {}
        // rosbags reads `byte` as int8, ROS 2 (and we) as an octet: compare the bit pattern.
        (Value::U8(v), J::Number(n))
            if n.as_i64()
                .is_some_and(|t| t == i64::from(*v) || t + 256 == i64::from(*v)) => {}
        (v, J::Number(n)) if v.as_i64().is_some() && v.as_i64() == n.as_i64() => {}
        _ => mismatch(errs),
    }
}

/// serde_json may parse a decimal one unit in the last place away from Python's `repr`.
pub fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= a.abs().max(b.abs()) * 4.0 * f64::EPSILON
}

pub fn channel(case: &Case) -> ChannelSchema<'_> {
    ChannelSchema {
        type_name: &case.type_name,
        message_encoding: &case.format,
        schema_encoding: &case.schema_encoding,
        schema: case.schema.as_bytes(),
    }
}

/// The Python of the peer tools (`DUPLO_PYTHON`, set by `scripts/test`; else the repository's
/// `.venv`), checked to import `modules` (e.g. `"rosbags, mcap"`). A missing peer fails the
/// test that asked; it is never skipped.
pub fn python(modules: &str) -> PathBuf {
    let py = std::env::var_os("DUPLO_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    let ok = Command::new(&py)
        .args(["-c", &format!("import {modules}")])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(
        ok,
        "Python peers ({modules}) missing at {}: run ./scripts/test (it installs tests/requirements.txt into .venv and sets DUPLO_PYTHON)",
        py.display()
    );
    py
}

/// A file of `../shared/external/` (public data beside the repository, as CI lays it out).
pub fn external(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/external")
        .join(rel)
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The real `duplo-batch` binary of this build.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
}

/// Runs the binary with `args` and waits for it.
pub fn run(args: &[&str]) -> std::process::Output {
    bin().args(args).output().expect("the binary runs")
}

pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("utf-8 stdout")
}

pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("utf-8 stderr")
}

/// Runs the peer script `tests/<script>` under [`python`] (checked to import `modules`) with
/// `args` and parses the JSON it prints; a failing script fails the test with its stderr.
pub fn peer_json<T: serde::de::DeserializeOwned, S: AsRef<std::ffi::OsStr>>(
    modules: &str,
    script: &str,
    args: &[S],
) -> T {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(script);
    let out = Command::new(python(modules))
        .arg(&script)
        .args(args)
        .output()
        .expect("the peer runs");
    assert!(
        out.status.success(),
        "{} failed: {}",
        script.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the peer prints JSON")
}

/// Copies the recording `src` to `out` without the topics (prefixes) and attachments (`@name`)
/// in `drop`, and without the generator's verdicts, with the `mcap` package
/// (`tests/peers/mcap_strip.py`); returns the message count of each topic kept.
pub fn strip_recording(
    src: &str,
    out: &Path,
    drop: &[&str],
) -> std::collections::BTreeMap<String, u64> {
    let out = out.to_str().expect("a UTF-8 path");
    let mut args = vec![src, out];
    args.extend_from_slice(drop);
    peer_json("mcap", "peers/mcap_strip.py", &args)
}

/// Writes `bytes` to `dir/name` and returns the path as text (for command lines).
pub fn write_file(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> String {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write a test file");
    path.display().to_string()
}

/// Messages in [`good_mcap`].
pub const N: u64 = 200;

/// A good MCAP: 200 messages of 64 bytes on two channels, small chunks, an attachment and a
/// metadata record. Returns the bytes and the chunk indexes the writer made.
pub fn good_mcap(
    compression: Option<mcap::Compression>,
) -> (Vec<u8>, Vec<mcap::records::ChunkIndex>) {
    let options = mcap::WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(2048))
        .profile("ros2");
    let mut w = options.create(std::io::Cursor::new(Vec::new())).unwrap();
    let schema = w
        .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
        .unwrap();
    let a = w
        .add_channel(schema, "/a", "cdr", &Default::default())
        .unwrap();
    let b = w
        .add_channel(schema, "/b", "cdr", &Default::default())
        .unwrap();
    for i in 0..N {
        let header = mcap::records::MessageHeader {
            channel_id: if i % 2 == 0 { a } else { b },
            sequence: i as u32,
            log_time: 1_000 + i * 10,
            publish_time: 1_000 + i * 10,
        };
        w.write_to_known_channel(&header, &payload(i)).unwrap();
    }
    w.attach(&mcap::Attachment {
        log_time: 5,
        create_time: 6,
        name: "target.yaml".into(),
        media_type: "application/yaml".into(),
        data: b"blocks: []\n".as_slice().into(),
    })
    .unwrap();
    let summary = w.finish().unwrap();
    let chunks = summary.chunk_indexes.clone();
    drop(summary);
    (w.into_inner().into_inner(), chunks)
}

pub fn payload(i: u64) -> Vec<u8> {
    (0..64)
        .map(|k| (i as u8).wrapping_mul(7).wrapping_add(k))
        .collect()
}

/// Columns as (name, nullable).
pub type Columns = Vec<(String, bool)>;

/// The columns (name, nullable) of a table as a peer script reads it (`[[name, type,
/// nullable], ...]`) and as its schema file lists them, for comparing the two.
pub fn table_and_schema_columns(
    table: &serde_json::Value,
    schema: &serde_json::Value,
) -> (Columns, Columns) {
    let got = table["columns"]
        .as_array()
        .expect("the peer lists columns")
        .iter()
        .map(|c| {
            (
                c[0].as_str().unwrap_or("").to_string(),
                c[2].as_bool().unwrap_or(false),
            )
        })
        .collect();
    let want = schema["columns"]
        .as_array()
        .expect("the schema lists columns")
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap_or("").to_string(),
                c["nullable"].as_bool().unwrap_or(false),
            )
        })
        .collect();
    (got, want)
}
