//! The MCAP conformance suite (`../shared/external/mcap-conformance/`, foxglove/mcap's
//! `tests/conformance/data`): every variant read by our streaming reader gives exactly the
//! records of its expected `.json`; every variant the upstream indexed check applies to (features
//! ch, chx, mx, rch, rsh and at least one message) gives, through `Recording::messages`, the
//! indexed view: unique schemas and channels by id, messages stable-sorted by log time, and the
//! statistics record.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use duplo_batch::ingest::mcap_json::record_json;
use duplo_batch::ingest::mcap_reader::RecordStream;
use duplo_batch::ingest::{self, Format, OpenOptions, ReadFilter};
use mcap::records::{Channel, MessageHeader, Record, SchemaHeader};
use serde_json::{Value, json};

fn suite_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/external/mcap-conformance/data")
}

fn variants() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for input in std::fs::read_dir(suite_dir()).expect("conformance data missing") {
        let input = input.unwrap().path();
        for f in std::fs::read_dir(&input).unwrap() {
            let f = f.unwrap().path();
            if f.extension().is_some_and(|e| e == "mcap") {
                out.push(f);
            }
        }
    }
    out.sort();
    out
}

fn expected(mcap: &Path) -> Value {
    let text = std::fs::read_to_string(mcap.with_extension("json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn streamed(path: &Path) -> Result<Vec<Value>, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let mut stream = RecordStream::new(path, &bytes, true);
    let mut out = Vec::new();
    while let Some(item) = stream.next_record() {
        let r = item.map_err(|e| e.to_string())?;
        if !matches!(r.record, Record::MessageIndex(_)) {
            out.push(record_json(&r.record));
        }
    }
    if !stream.warnings().is_empty() {
        return Err(format!("warnings: {:?}", stream.warnings().as_slice()));
    }
    Ok(out)
}

#[test]
fn streaming_reader_matches_every_variant() {
    let all = variants();
    assert_eq!(all.len(), 416, "the suite has 416 variants");
    let mut failures = Vec::new();
    for path in &all {
        let want = expected(path)["records"].clone();
        match streamed(path) {
            Ok(got) if Value::Array(got.clone()) == want => {}
            Ok(got) => failures.push(format!(
                "{}: records differ: got {}",
                path.display(),
                Value::Array(got)
            )),
            Err(e) => failures.push(format!("{}: {e}", path.display())),
        }
    }
    let passed = all.len() - failures.len();
    println!(
        "mcap conformance, streaming reader: {passed}/{} pass",
        all.len()
    );
    assert!(
        failures.is_empty(),
        "{passed}/{} pass; failures:\n{}",
        all.len(),
        failures.join("\n")
    );
}

fn features(v: &Value) -> Vec<String> {
    v["meta"]["variant"]["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect()
}

fn field<'a>(record: &'a Value, name: &str) -> &'a Value {
    record["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f[0] == name)
        .map(|f| &f[1])
        .unwrap()
}

/// The upstream rule: unique schemas and channels by id (sorted), messages stable-sorted by log
/// time, statistics.
fn indexed_expectation(records: &[Value]) -> Value {
    let by_id = |t: &str| -> Vec<Value> {
        let mut m = BTreeMap::new();
        for r in records.iter().filter(|r| r["type"] == t) {
            let id: u64 = field(r, "id").as_str().unwrap().parse().unwrap();
            m.entry(id).or_insert_with(|| r.clone());
        }
        m.into_values().collect()
    };
    let mut messages: Vec<Value> = records
        .iter()
        .filter(|r| r["type"] == "Message")
        .cloned()
        .collect();
    messages.sort_by_key(|m| {
        field(m, "log_time")
            .as_str()
            .unwrap()
            .parse::<u64>()
            .unwrap()
    });
    let statistics: Vec<Value> = records
        .iter()
        .filter(|r| r["type"] == "Statistics")
        .cloned()
        .collect();
    json!({"schemas": by_id("Schema"), "channels": by_id("Channel"), "messages": messages, "statistics": statistics})
}

fn indexed_view(path: &Path) -> Result<Value, String> {
    let rec = ingest::open(path, &OpenOptions { strict: true }).map_err(|e| e.to_string())?;
    if rec.format() != Format::Mcap || !rec.info().indexed || !rec.warnings().is_empty() {
        return Err(format!(
            "not read through the summary index (warnings {:?})",
            rec.warnings().as_slice()
        ));
    }
    let mut schemas = BTreeMap::new();
    let mut channels = Vec::new();
    for c in rec.channels() {
        let schema_id = c.schema.as_ref().map_or(0, |s| s.id);
        if let Some(s) = &c.schema {
            let header = SchemaHeader {
                id: s.id,
                name: s.name.clone(),
                encoding: s.encoding.clone(),
            };
            schemas.insert(
                s.id,
                record_json(&Record::Schema {
                    header,
                    data: s.data.as_slice().into(),
                }),
            );
        }
        let ch = Channel {
            id: c.source_id as u16,
            schema_id,
            topic: c.topic.clone(),
            message_encoding: c.message_encoding.clone(),
            metadata: c.metadata.clone(),
        };
        channels.push(record_json(&Record::Channel(ch)));
    }
    let mut messages = Vec::new();
    let mut reader = rec.messages(&ReadFilter::all());
    for m in &mut reader {
        let m = m.map_err(|e| e.to_string())?;
        let header = MessageHeader {
            channel_id: rec.channels()[m.channel].source_id as u16,
            sequence: m.sequence,
            log_time: m.log_time_ns as u64,
            publish_time: m.publish_time_ns as u64,
        };
        messages.push(record_json(&Record::Message {
            header,
            data: m.data.as_slice().into(),
        }));
    }
    if !reader.warnings().is_empty() {
        return Err(format!("read warnings {:?}", reader.warnings().as_slice()));
    }
    let stats: Vec<Value> = rec
        .mcap_summary()
        .and_then(|s| s.stats.clone())
        .map(|s| record_json(&Record::Statistics(s)))
        .into_iter()
        .collect();
    Ok(
        json!({"schemas": schemas.into_values().collect::<Vec<_>>(), "channels": channels, "messages": messages, "statistics": stats}),
    )
}

#[test]
fn indexed_reader_matches_the_indexed_view() {
    let mut applicable = 0;
    let mut failures = Vec::new();
    for path in variants() {
        let want = expected(&path);
        let f = features(&want);
        let records = want["records"].as_array().unwrap();
        let has_message = records.iter().any(|r| r["type"] == "Message");
        if !["ch", "chx", "mx", "rch", "rsh"]
            .iter()
            .all(|x| f.iter().any(|g| g == x))
            || !has_message
        {
            continue;
        }
        applicable += 1;
        let want = indexed_expectation(records);
        match indexed_view(&path) {
            Ok(got) if got == want => {}
            Ok(got) => failures.push(format!("{}: got {got}\nwant {want}", path.display())),
            Err(e) => failures.push(format!("{}: {e}", path.display())),
        }
    }
    let passed = applicable - failures.len();
    println!("mcap conformance, indexed reader: {passed}/{applicable} pass");
    assert!(applicable > 0);
    assert!(
        failures.is_empty(),
        "{passed}/{applicable} pass; failures:\n{}",
        failures.join("\n")
    );
}

/// Every variant also opens through the one API with the same message count and order (log
/// time, ties in file order) as the expected records, whichever path (summary or scan) it takes.
#[test]
fn every_variant_opens_through_the_api() {
    let mut failures = Vec::new();
    let all = variants();
    for path in &all {
        let want = expected(path);
        let records = want["records"].as_array().unwrap();
        let mut times: Vec<u64> = records
            .iter()
            .filter(|r| r["type"] == "Message")
            .map(|m| field(m, "log_time").as_str().unwrap().parse().unwrap())
            .collect();
        times.sort();
        let attachments = records.iter().filter(|r| r["type"] == "Attachment").count();
        let metadata = records.iter().filter(|r| r["type"] == "Metadata").count();
        let result = ingest::open(path, &OpenOptions::default())
            .map_err(|e| e.to_string())
            .and_then(|rec| {
                let got: Vec<u64> = rec
                    .messages(&ReadFilter::all())
                    .map(|m| m.map(|m| m.log_time_ns as u64).map_err(|e| e.to_string()))
                    .collect::<Result<_, _>>()?;
                Ok((
                    got,
                    rec.message_count(),
                    rec.attachments().len(),
                    rec.metadata().len(),
                    rec.warnings().len(),
                ))
            });
        match result {
            Ok((got, n, a, m, 0))
                if got == times
                    && n as usize == times.len()
                    && a == attachments
                    && m == metadata => {}
            other => failures.push(format!("{}: {other:?}", path.display())),
        }
    }
    println!(
        "mcap conformance through ingest::open: {}/{} pass",
        all.len() - failures.len(),
        all.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
