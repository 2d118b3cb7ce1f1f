//! `duplo-batch batch` end to end on the fixture recordings: two shards into one output folder
//! are the whole batch, which pyarrow, polars and DuckDB each read as one table per stage with
//! `robot` and `tier` from the hive partitions; a rerun has nothing to do, a pipeline change
//! replays again; a batch killed midway leaves no partial part and resumes where it stopped;
//! bad inputs are error rows with their one-line messages while the rest go on.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use arrow::array::RecordBatch;
use common::{bin, peer_json, run, stderr, stdout};
use duplo_batch::output::run_id::run_id_of_files;
use serde_json::Value;

const TABLES: [&str; 6] = [
    "runs",
    "steps",
    "phases",
    "bricks",
    "failures",
    "evaluation",
];

fn fixtures_dir() -> String {
    format!("{}/datasets/fixtures", env!("CARGO_MANIFEST_DIR"))
}

fn fixtures() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(fixtures_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    v.sort();
    v
}

fn run_id(path: &Path) -> String {
    run_id_of_files(&[path]).unwrap()
}

fn batch(args: &[&str]) -> std::process::Output {
    let mut all = vec!["batch", "-q"];
    all.extend_from_slice(args);
    run(&all)
}

fn ok_batch(args: &[&str]) -> String {
    let o = batch(args);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    stdout(&o)
}

/// The first line of a batch summary, without its duration and output folder.
fn counts(summary: &str) -> String {
    let line = summary.lines().next().unwrap_or("");
    line.split(" in ").next().unwrap_or("").to_string()
}

fn read_dataset(out: &Path, tables: &[&str]) -> Value {
    peer_json(
        "pyarrow, polars, duckdb",
        "peers/batch_dataset.py",
        &[out.to_str().unwrap(), &tables.join(",")],
    )
}

fn schema_columns(table: &str) -> BTreeSet<String> {
    let path = format!("{}/schemas/replay/{table}.json", env!("CARGO_MANIFEST_DIR"));
    let schema: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut cols: BTreeSet<String> = schema["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect();
    cols.insert("robot".into());
    cols.insert("tier".into());
    cols
}

fn read_parquet(path: &Path) -> RecordBatch {
    let file = std::fs::File::open(path).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let schema = arrow::array::RecordBatchReader::schema(&reader);
    let batches: Vec<RecordBatch> = reader.map(|b| b.unwrap()).collect();
    arrow::compute::concat_batches(&schema, &batches).unwrap()
}

fn without_partition_columns(b: RecordBatch) -> RecordBatch {
    let keep: Vec<usize> = b
        .schema()
        .fields()
        .iter()
        .enumerate()
        .filter(|(_, f)| f.name() != "robot" && f.name() != "tier")
        .map(|(i, _)| i)
        .collect();
    b.project(&keep).unwrap()
}

/// Every table part under `out` (not the manifest, not staging).
fn parts(out: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, found: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, found);
            } else {
                found.push(p);
            }
        }
    }
    let mut found = Vec::new();
    for t in TABLES {
        walk(&out.join(t), &mut found);
    }
    found.sort();
    found
}

fn manifest_ids(out: &Path) -> BTreeSet<String> {
    std::fs::read_dir(out.join("manifest"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            name.strip_suffix(".parquet").map(str::to_string)
        })
        .collect()
}

#[test]
fn shards_make_one_table_for_pyarrow_polars_and_duckdb_and_a_rerun_has_nothing_to_do() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let dir = fixtures_dir();
    let first = ok_batch(&[&dir, "-o", o, "--evaluate", "--shard", "1/2"]);
    let second = ok_batch(&[&dir, "-o", o, "--evaluate", "--shard", "2/2", "--jobs", "2"]);
    let taken = |s: &str| -> usize {
        let c = counts(s);
        let n = c
            .split("(shard ")
            .nth(1)
            .unwrap()
            .split(')')
            .next()
            .unwrap();
        n.split(": ").nth(1).unwrap().parse().unwrap()
    };
    let (a, b) = (taken(&first), taken(&second));
    assert_eq!(a + b, 4, "{first}{second}");
    assert_eq!(
        counts(&first),
        format!(
            "batch: 4 inputs (shard 1/2: {a}): {a} replayed, 0 already done (skipped), 0 duplicate, 0 failed"
        )
    );
    let whole = ok_batch(&[&dir, "-o", o, "--evaluate"]);
    assert_eq!(
        counts(&whole),
        "batch: 4 inputs: 0 replayed, 4 already done (skipped), 0 duplicate, 0 failed",
        "the two shards were the whole batch"
    );

    let ids: BTreeSet<String> = fixtures().iter().map(|p| run_id(p)).collect();
    let seen = read_dataset(&out, &TABLES);
    for table in TABLES {
        let t = &seen[table];
        assert_eq!(
            t["pyarrow"], t["polars"],
            "{table}: pyarrow and polars agree"
        );
        assert_eq!(
            t["pyarrow"], t["duckdb"],
            "{table}: pyarrow and DuckDB agree"
        );
        let p = &t["pyarrow"];
        let run_ids: BTreeSet<String> = serde_json::from_value(p["run_ids"].clone()).unwrap();
        if table == "failures" {
            let clean = run_id(&fixtures()[0]);
            let mut faulty = ids.clone();
            faulty.remove(&clean);
            assert_eq!(run_ids, faulty, "failures: every run but the clean one");
        } else {
            assert_eq!(run_ids, ids, "{table}: every run");
        }
        assert_eq!(p["robots"], serde_json::json!(["panda", "ur5"]), "{table}");
        let tiers = if table == "failures" {
            serde_json::json!(["2", "3"])
        } else {
            serde_json::json!(["1", "2", "3"])
        };
        assert_eq!(p["tiers"], tiers, "{table}");
        let cols: BTreeSet<String> = serde_json::from_value(p["columns"].clone()).unwrap();
        assert_eq!(cols, schema_columns(table), "{table}: the schema's columns");
    }
    assert_eq!(seen["runs"]["pyarrow"]["rows"], 4);
    let manifest = seen["manifest"].as_array().unwrap();
    assert_eq!(manifest.len(), 4);
    for (m, f) in manifest.iter().zip(fixtures()) {
        assert_eq!(m["input"], f.display().to_string());
        assert_eq!(m["run_id"], run_id(&f));
        assert_eq!(m["status"], "ok");
        assert_eq!(m["error"], Value::Null);
        assert_eq!(
            m["tool_version"],
            concat!("duplo-batch ", env!("CARGO_PKG_VERSION"))
        );
        assert_eq!(m["pipeline_hash"].as_str().unwrap().len(), 64);
        assert!(m["seconds"].as_f64().unwrap() > 0.0);
    }

    // A part holds what `replay` writes for that run, less the partition columns.
    let one = &fixtures()[0];
    let single = tmp.path().join("single");
    let r = run(&[
        "replay",
        one.to_str().unwrap(),
        "-o",
        single.to_str().unwrap(),
        "--evaluate",
        "-q",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let id = run_id(one);
    for table in TABLES {
        let part = parts(&out)
            .into_iter()
            .find(|p| p.starts_with(out.join(table)) && p.ends_with(format!("{id}.parquet")))
            .unwrap();
        assert!(
            part.to_string_lossy().contains("/robot=ur5/tier=1/"),
            "{}",
            part.display()
        );
        let flat =
            without_partition_columns(read_parquet(&single.join(format!("{table}.parquet"))));
        assert_eq!(read_parquet(&part), flat, "{table}");
    }

    // Another pipeline is another run: replayed again, its manifest row says so.
    let hash_before = manifest[0]["pipeline_hash"].clone();
    let again = ok_batch(&[one.to_str().unwrap(), "-o", o, "--set", "replay.tilt_deg=3"]);
    assert_eq!(
        counts(&again),
        "batch: 1 inputs: 1 replayed, 0 already done (skipped), 0 duplicate, 0 failed"
    );
    let seen = read_dataset(&out, &["runs"]);
    assert_ne!(seen["manifest"][0]["pipeline_hash"], hash_before);
    assert_eq!(
        seen["runs"]["pyarrow"]["rows"], 4,
        "the run's parts were replaced, not added"
    );
}

#[test]
fn a_killed_batch_leaves_no_partial_part_and_resumes_where_it_stopped() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let dir = fixtures_dir();
    let mut child = bin()
        .args(["batch", "-q", &dir, "-o", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while manifest_ids(&out).is_empty() {
        assert!(
            started.elapsed().as_secs() < 600,
            "the first run never finished"
        );
        assert!(child.try_wait().unwrap().is_none(), "the batch ended early");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();

    let done = manifest_ids(&out);
    assert!(done.len() < 4, "killed midway: {} runs done", done.len());
    for part in parts(&out) {
        let name = part.file_name().unwrap().to_string_lossy().to_string();
        let id = name.strip_suffix(".parquet").unwrap_or(&name);
        assert!(
            done.contains(id),
            "{}: a part of a run that did not finish",
            part.display()
        );
    }
    let resumed = ok_batch(&[&dir, "-o", out.to_str().unwrap()]);
    assert_eq!(
        counts(&resumed),
        format!(
            "batch: 4 inputs: {} replayed, {} already done (skipped), 0 duplicate, 0 failed",
            4 - done.len(),
            done.len()
        )
    );
    assert_eq!(manifest_ids(&out).len(), 4);
    assert_eq!(
        parts(&out).len(),
        4 * 5,
        "five tables per run, nothing left over"
    );
}

#[test]
fn bad_inputs_are_error_rows_and_the_rest_go_on() {
    let tmp = tempfile::tempdir().unwrap();
    let logs = tmp.path().join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let garbage = logs.join("garbage.mcap");
    std::fs::write(&garbage, b"garbage").unwrap();
    let good = &fixtures()[0];
    let copy = logs.join("copy.mcap");
    std::fs::copy(good, &copy).unwrap();
    let bag = common::external("rosbag2-test-bags/rosbag2_tests/resources/sqlite3/cdr_test");
    let missing = tmp.path().join("nope.mcap");
    let glob = format!("{}/*.bag", logs.display());
    let out = tmp.path().join("out");
    let o = batch(&[
        good.to_str().unwrap(),
        logs.to_str().unwrap(),
        bag.to_str().unwrap(),
        missing.to_str().unwrap(),
        &glob,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let text = stdout(&o);
    let (g, b, m) = (garbage.display(), bag.display(), missing.display());
    assert_eq!(
        text.lines().skip(1).collect::<Vec<_>>(),
        [
            format!(
                "failed: {g}: not a recording (no MCAP magic, ROS 1 bag header, sqlite header or rosbag2 metadata)"
            ),
            format!(
                "failed: {b}: no target spec: the recording has no target.yaml attachment; give one with --spec"
            ),
            format!("failed: {m}: no such file or folder"),
            format!("failed: {glob}: the glob matches no recording"),
        ],
        "{text}"
    );
    assert_eq!(
        counts(&text),
        "batch: 6 inputs: 1 replayed, 0 already done (skipped), 1 duplicate, 4 failed"
    );
    let seen = read_dataset(&out, &["runs"]);
    let rows: Vec<(String, String)> = seen["manifest"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["input"].as_str().unwrap().to_string(),
                m["status"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let mut want = vec![
        (good.display().to_string(), "ok".to_string()),
        (copy.display().to_string(), "skipped".to_string()),
        (g.to_string(), "error".to_string()),
        (b.to_string(), "error".to_string()),
        (m.to_string(), "error".to_string()),
        (glob.clone(), "error".to_string()),
    ];
    want.sort();
    assert_eq!(rows, want);
    assert_eq!(
        seen["runs"]["pyarrow"]["rows"], 1,
        "the good run's tables are there"
    );
}
