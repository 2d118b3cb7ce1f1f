//! `scripts/ray_batch.py` on a real Ray cluster: a local head on 127.0.0.1 (the venv's `ray`
//! beside `DUPLO_PYTHON`, its own port, temp dir and auth token, so parallel tests do not
//! clash), the driver run on two fixture recordings and one unreadable input, and its output
//! compared with a local `duplo-batch batch` of the same inputs: the same parts in the same hive
//! partitions with equal rows (read by pyarrow), the same manifest rows apart from when and how
//! long, and the same failed input named in both summaries.
//!
//! The head is started with `ray start --block` as this test's child and stopped by SIGTERM (its
//! own shutdown: every Ray process it started), then its process group is killed, so nothing is
//! left running even when an assertion fails. `ray stop` is not used: it stops every Ray
//! instance on the machine, also ones that other tests or users started.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{bin, peer_json, python, stderr, stdout};
use serde_json::Value;

const FIXTURES: [&str; 2] = ["tier1-ur5-clean", "tier2-panda-missed-grasp"];

/// How long the head may take to come up (it is slow on a loaded 2-core machine).
const HEAD_START: Duration = Duration::from_secs(120);

fn fixture(name: &str) -> String {
    format!(
        "{}/datasets/fixtures/{name}.mcap",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// A port free on 127.0.0.1 now (the OS picks it).
fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a free port");
    listener.local_addr().expect("its address").port()
}

/// A token for this cluster alone (Ray 2.61 requires token authentication on every cluster).
fn fresh_token() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    blake3::hash(format!("{}-{nanos}", std::process::id()).as_bytes())
        .to_hex()
        .to_string()
}

/// A local Ray head, stopped when dropped (also when the test panics).
struct RayHead {
    child: Child,
    address: String,
    token: String,
    log: PathBuf,
}

impl RayHead {
    /// Starts `ray start --head --block` with everything under `dir` and waits until it is up.
    fn start(ray: &Path, dir: &Path) -> RayHead {
        let port = free_port();
        let token = fresh_token();
        let log = dir.join("ray-start.log");
        let out = std::fs::File::create(&log).expect("create the head's log");
        let child = Command::new(ray)
            .args(["start", "--head", "--block", "--node-ip-address=127.0.0.1"])
            .arg(format!("--port={port}"))
            .arg(format!("--dashboard-agent-listen-port={}", free_port()))
            .args([
                "--num-cpus=2",
                "--disable-usage-stats",
                "--include-dashboard=false",
            ])
            .arg(format!("--temp-dir={}", dir.join("ray").display()))
            .env("RAY_AUTH_TOKEN", &token)
            .stdin(Stdio::null())
            .stdout(out.try_clone().expect("the log again"))
            .stderr(out)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {}: {e}", ray.display()));
        let mut head = RayHead {
            child,
            address: format!("127.0.0.1:{port}"),
            token,
            log,
        };
        head.wait_until_up();
        head
    }

    fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Waits for `ray start --block` to say it blocks (the cluster is up), or fails the test
    /// with its log when it exits or takes longer than [`HEAD_START`].
    fn wait_until_up(&mut self) {
        let started = Instant::now();
        loop {
            if self.log_text().contains("block forever") {
                return;
            }
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!("ray start exited {status}:\n{}", self.log_text());
            }
            assert!(
                started.elapsed() < HEAD_START,
                "the Ray head was not up after {HEAD_START:?}:\n{}",
                self.log_text()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for RayHead {
    fn drop(&mut self) {
        let pid = self.child.id().to_string();
        // SIGTERM: Ray drains and stops every process it started (a few seconds).
        let _ = Command::new("kill").args(["-TERM", &pid]).status();
        let deadline = Instant::now() + Duration::from_secs(40);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        // `ray start` made itself a process group leader: whatever of it is left goes too.
        let _ = Command::new("kill")
            .args(["-KILL", "--", &format!("-{pid}")])
            .stderr(Stdio::null())
            .status();
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The venv's `ray` command, beside the Python the peers run under.
fn ray_command() -> PathBuf {
    let py = python("ray, pyarrow");
    let ray = py.with_file_name("ray");
    assert!(
        ray.is_file(),
        "no ray beside {} (tests/requirements.txt installs it)",
        py.display()
    );
    ray
}

fn summary_lines(text: &str, prefix: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.starts_with(prefix))
        .map(str::to_string)
        .collect()
}

#[test]
fn the_ray_driver_writes_what_a_local_batch_writes() {
    let started = Instant::now();
    let ray = ray_command();
    let dir = tempfile::tempdir().expect("a temp dir");
    let bad = dir.path().join("not-a-recording.mcap");
    std::fs::write(&bad, b"this is not an MCAP file\n").expect("write the bad input");
    let mut inputs: Vec<String> = FIXTURES.iter().map(|f| fixture(f)).collect();
    inputs.push(bad.display().to_string());
    let ray_out = dir.path().join("ray-out");
    let local_out = dir.path().join("local-out");

    let head = RayHead::start(&ray, dir.path());
    let up = started.elapsed();
    let driver = Command::new(python("ray"))
        .arg(format!(
            "{}/scripts/ray_batch.py",
            env!("CARGO_MANIFEST_DIR")
        ))
        .args(&inputs)
        .arg("-o")
        .arg(&ray_out)
        .args(["--address", &head.address, "--evaluate", "--binary"])
        .arg(env!("CARGO_BIN_EXE_duplo-batch"))
        .env("RAY_AUTH_TOKEN", &head.token)
        .output()
        .expect("the driver runs");
    let driven = started.elapsed();
    drop(head);

    let local = bin()
        .arg("batch")
        .args(&inputs)
        .arg("-o")
        .arg(&local_out)
        .args(["--evaluate", "-q"])
        .output()
        .expect("the local batch runs");

    // One input failed: both exit 1 and name it, the rest were replayed.
    let (ray_text, local_text) = (stdout(&driver), stdout(&local));
    assert_eq!(
        driver.status.code(),
        Some(1),
        "driver: {ray_text}{}",
        stderr(&driver)
    );
    assert_eq!(local.status.code(), Some(1), "local: {local_text}");
    let ray_summary = summary_lines(&ray_text, "ray batch: ");
    assert_eq!(ray_summary.len(), 1, "{ray_text}");
    assert!(
        ray_summary[0].starts_with(
            "ray batch: 3 inputs in 3 tasks: 2 replayed, 0 already done (skipped), 0 duplicate, 1 failed in "
        ),
        "{ray_text}"
    );
    let ray_failed = summary_lines(&ray_text, "failed: ");
    assert_eq!(ray_failed, summary_lines(&local_text, "failed: "));
    assert_eq!(ray_failed.len(), 1, "{ray_text}");
    assert!(ray_failed[0].contains("not-a-recording.mcap"), "{ray_text}");

    let compared: Value = peer_json("pyarrow", "peers/batch_compare.py", &[&ray_out, &local_out]);
    for (table, parts) in compared["tables"].as_object().expect("tables") {
        assert_eq!(
            parts["parts_a"], parts["parts_b"],
            "{table}: the Ray batch's parts against the local batch's"
        );
        assert_eq!(
            parts["parts_a"].as_array().map(Vec::len),
            Some(FIXTURES.len()),
            "{table}: one part per replayed run"
        );
        assert!(parts["rows"].as_u64() > Some(0), "{table}: no rows");
        assert_eq!(
            parts["unequal"],
            Value::Array(vec![]),
            "{table}: rows differ"
        );
    }
    let manifest = &compared["manifest"];
    assert_eq!(manifest["a"], manifest["b"], "manifest rows");
    let statuses: Vec<&str> = manifest["a"]
        .as_array()
        .expect("manifest rows")
        .iter()
        .filter_map(|row| row["status"].as_str())
        .collect();
    assert_eq!(statuses.iter().filter(|s| **s == "ok").count(), 2);
    assert_eq!(statuses.iter().filter(|s| **s == "error").count(), 1);
    eprintln!(
        "ray test: head up {:.1} s, driver done {:.1} s, all {:.1} s",
        up.as_secs_f64(),
        driven.as_secs_f64(),
        started.elapsed().as_secs_f64()
    );
}
