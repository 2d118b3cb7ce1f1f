//! `duplo-batch report` end to end on a batch OUT of the four fixture recordings: the tier
//! table against the runs read independently by pyarrow, the figures as PNGs of their size
//! that are not blank, the HTML self-contained with every figure inlined (and drawn by a real
//! headless Chromium), the baseline's deltas, the failure gallery's cases, and the one-line
//! error of a broken or missing part.
//!
//! The batch is `duplo-batch batch datasets/fixtures -o OUT --evaluate`.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{peer_json, run, stderr, stdout};
use serde_json::Value;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("datasets/fixtures/{name}.mcap"))
}

/// `batch INPUT -o OUT --evaluate`, checked to succeed.
fn run_batch(input: &Path, out: &Path) {
    let o = run(&[
        "batch",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--evaluate",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The batch OUT of the four fixtures, made once for every test of this file.
fn batch() -> &'static Path {
    static OUT: OnceLock<tempfile::TempDir> = OnceLock::new();
    OUT.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/fixtures");
        run_batch(&fixtures, &tmp.path().join("out"));
        tmp
    })
    .path()
    .join("out")
    .leak()
}

/// `report OUT -o DIR` (plus `extra`), checked to succeed.
fn report(out: &Path, dir: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "report",
        out.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "-q",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
}

/// The report of the fixture batch, made once.
fn reported() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        report(batch(), dir.path(), &[]);
        dir
    })
    .path()
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn close(a: &Value, b: &Value, what: &str) {
    let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
    assert!(
        (a - b).abs() <= 1e-6 * b.abs().max(1.0),
        "{what}: {a} vs {b}"
    );
}

const METRICS: [&str; 8] = [
    "runs",
    "succeeded",
    "success_rate",
    "execution_accuracy",
    "planning_time_s",
    "manipulation_time_s",
    "stability_violation_rate",
    "runtime_s",
];

#[test]
fn the_tier_table_matches_the_runs_read_by_pyarrow() {
    let ours = json(&reported().join("tables.json"));
    let out = batch().to_str().unwrap().to_string();
    let theirs: Value = peer_json("pyarrow", "peers/report_tiers.py", &[out]);
    let tiers = ours["tiers"].as_array().unwrap();
    let names: Vec<&str> = tiers.iter().map(|t| t["tier"].as_str().unwrap()).collect();
    assert_eq!(names, ["1", "2", "3"]);
    for row in tiers {
        let tier = row["tier"].as_str().unwrap();
        for key in METRICS {
            close(
                &row[key],
                &theirs["tiers"][tier][key],
                &format!("tier {tier} {key}"),
            );
        }
    }
    assert_eq!(ours["average"]["tier"], "average");
    for key in METRICS {
        close(&ours["average"][key], &theirs["average"][key], key);
    }
    // The fixtures: tier 3 has one failed run of two, four runs in all.
    assert_eq!(tiers[2]["succeeded"], 1);
    assert_eq!(ours["average"]["runs"], 4);
    let modes = |v: &Value| -> BTreeMap<(String, String), (u64, u64, f64)> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|m| {
                let key = (
                    m["tier"].as_str().unwrap().into(),
                    m["label"].as_str().unwrap().into(),
                );
                let n = (m["count"].as_u64().unwrap(), m["runs"].as_u64().unwrap());
                (key, (n.0, n.1, m["rate_per_run"].as_f64().unwrap()))
            })
            .collect()
    };
    assert_eq!(
        modes(&ours["failure_modes"]),
        modes(&theirs["failure_modes"])
    );
    assert!(!ours["failure_modes"].as_array().unwrap().is_empty());
    let keys: Vec<&String> = ours["failure_modes"][0]
        .as_object()
        .unwrap()
        .keys()
        .collect();
    assert_eq!(keys, ["count", "label", "rate_per_run", "runs", "tier"]);
}

/// Decoded PNG's size and its fraction of non-white pixels.
fn png_facts(bytes: &[u8]) -> ((u32, u32), f64) {
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .expect("a valid PNG")
        .to_rgb8();
    let inked = img
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 240))
        .count();
    (img.dimensions(), inked as f64 / img.pixels().len() as f64)
}

fn figures_of(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_str().unwrap().to_string();
            (name, std::fs::read(&p).unwrap())
        })
        .collect()
}

#[test]
fn the_figures_are_pngs_of_their_size_and_not_blank() {
    let figures = figures_of(reported());
    let names: Vec<&str> = figures.keys().map(String::as_str).collect();
    let timelines = names.iter().filter(|n| n.starts_with("timeline-")).count();
    assert_eq!(timelines, 1, "one failed run among the fixtures: {names:?}");
    for (name, size) in [
        ("failure_modes.png", (800, 540)),
        ("attempts.png", (800, 540)),
        ("phase_durations.png", (1200, 560)),
    ] {
        let (dims, inked) = png_facts(&figures[name]);
        assert_eq!(dims, size, "{name}");
        assert!(inked > 0.03, "{name}: {:.1} % inked", inked * 100.0);
    }
    let timeline = names.iter().find(|n| n.starts_with("timeline-")).unwrap();
    let (dims, inked) = png_facts(&figures[*timeline]);
    // The failed run (tier3-ur5-tilt-insertion) has four steps: 160 + 44 px per lane.
    assert_eq!(dims, (1200, 160 + 44 * 4), "{timeline}");
    assert!(inked > 0.1, "{timeline}: {:.1} % inked", inked * 100.0);
}

#[test]
fn the_html_is_self_contained_and_inlines_every_figure() {
    use base64::Engine as _;
    let dir = reported();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let text = without_data_uris(&html);
    for external in [
        "http:", "https:", "//", "url(", "@import", "<script", "<link",
    ] {
        let at = text
            .find(external)
            .map(|i| &text[i.saturating_sub(60)..(i + 60).min(text.len())]);
        assert_eq!(at, None, "{external} in report.html");
    }
    let srcs: Vec<&str> = html.split("src=\"").skip(1).collect();
    assert!(srcs.iter().all(|s| s.starts_with("data:image/png;base64,")));
    let figures = figures_of(dir);
    assert_eq!(srcs.len(), figures.len(), "one inlined image per figure");
    for (name, png) in &figures {
        let data = base64::engine::general_purpose::STANDARD.encode(png);
        assert!(html.contains(&data), "{name} is not inlined");
        assert!(
            md.contains(&format!("](figures/{name})")),
            "{name} is not linked"
        );
    }
    for section in [
        "Table 5.2",
        "Table 5.3",
        "Failure modes per tier",
        "Failure gallery",
    ] {
        assert!(md.contains(section) && html.contains(section), "{section}");
    }
}

/// The page with the payload of every `data:` URI removed (base64 holds `//`).
fn without_data_uris(html: &str) -> String {
    let mut parts = html.split("data:image/png;base64,");
    let mut text = parts.next().unwrap_or_default().to_string();
    for part in parts {
        let payload = part
            .find(|c: char| !(c.is_ascii_alphanumeric() || "+/=".contains(c)))
            .unwrap_or(part.len());
        text.push_str("data:");
        text.push_str(&part[payload..]);
    }
    text
}

#[test]
fn chromium_renders_the_report() {
    let dir = reported();
    let shot = dir.join("screenshot.png");
    let url = format!("file://{}", dir.join("report.html").display());
    let o = std::process::Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            &format!("--screenshot={}", shot.display()),
            "--window-size=1280,2000",
            &url,
        ])
        .output()
        .expect("chromium runs (scripts/test installs it where missing)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (dims, inked) = png_facts(&std::fs::read(&shot).unwrap());
    assert_eq!(dims, (1280, 2000));
    assert!(inked > 0.05, "{:.1} % of the page drawn", inked * 100.0);
}

/// The cells of the Markdown table rows whose first cells are `key`.
fn md_rows<'a>(md: &'a str, key: &[&str]) -> Vec<Vec<&'a str>> {
    md.lines()
        .filter(|l| l.starts_with("| "))
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(str::trim)
                .collect::<Vec<_>>()
        })
        .filter(|cells| cells.len() > key.len() && cells[..key.len()] == *key)
        .collect()
}

#[test]
fn baseline_deltas_are_value_minus_baseline() {
    // The baseline: the same batch without its tier 3 failed run.
    let tmp = tempfile::tempdir().unwrap();
    let baseline = tmp.path().join("baseline");
    copy_dir(batch(), &baseline);
    let ours = json(&reported().join("tables.json"));
    let tier3_runs = ours["tiers"][2]["runs"].as_u64().unwrap();
    assert_eq!(tier3_runs, 2);
    let manifest = baseline.join("manifest");
    let victim = std::fs::read_dir(batch().join("runs/robot=ur5/tier=3"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .file_name();
    std::fs::remove_file(manifest.join(&victim)).unwrap();
    let dir = tmp.path().join("report");
    let said = report(batch(), &dir, &["--baseline", baseline.to_str().unwrap()]);
    assert!(said.contains("against 3 baseline runs"), "{said}");
    let tables = json(&dir.join("tables.json"));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let value = tables["tiers"][2]["runtime_s"].as_f64().unwrap();
    let base = tables["baseline"]["tiers"][2]["runtime_s"]
        .as_f64()
        .unwrap();
    assert!((value - base).abs() > 0.1, "the baseline differs in tier 3");
    let row = &md_rows(&md, &["tier 3", "Mean runtime (s)"])[0];
    let (v, b, d): (f64, f64, f64) = (
        row[2].parse().unwrap(),
        row[3].parse().unwrap(),
        row[4].parse().unwrap(),
    );
    assert!(
        (v - value).abs() < 0.006 && (b - base).abs() < 0.006,
        "{row:?}"
    );
    assert!(
        (d - (value - base)).abs() < 0.006,
        "{row:?}: delta {d} vs {}",
        value - base
    );
    let row = &md_rows(&md, &["tier 3", "Trials succeeded"])[0];
    assert_eq!(row[2..], ["1/2", "1/1", "+0"]);
    for key in ["Success rate", "Execution accuracy", "Planning time (s)"] {
        let row = &md_rows(&md, &["average", key])[0];
        let (v, b, d): (f64, f64, f64) = (
            row[2].parse().unwrap(),
            row[3].parse().unwrap(),
            row[4].parse().unwrap(),
        );
        assert!((d - (v - b)).abs() < 0.0011, "{key}: {row:?}");
    }
    // Both batches side by side in the bar figures, the baseline's failed run gone.
    let figures = figures_of(&dir);
    assert_eq!(png_facts(&figures["failure_modes.png"]).0, (1600, 540));
    assert_eq!(png_facts(&figures["attempts.png"]).0, (1600, 540));
    assert!(!figures.keys().any(|n| n.starts_with("baseline-timeline-")));
    assert!(md.contains("Phase timelines of the baseline's failed runs"));
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

#[test]
fn every_failure_mode_has_its_gallery_cases_listed() {
    let md = std::fs::read_to_string(reported().join("report.md")).unwrap();
    let gallery = md
        .split("## Failure gallery")
        .nth(1)
        .expect("a gallery section");
    let tables = json(&reported().join("tables.json"));
    for mode in tables["failure_modes"].as_array().unwrap() {
        let label = mode["label"].as_str().unwrap();
        assert!(
            gallery.contains(&format!("### {label}")),
            "{label} in the gallery"
        );
    }
    // One case per label of the fixtures, each drawn from its recording.
    let images = gallery.matches("](figures/gallery-").count();
    assert_eq!(images, 5, "{gallery}");
    assert!(!gallery.contains("not shown"), "{gallery}");
    let figures = figures_of(reported());
    let (dims, inked) = png_facts(&figures["gallery-missed_grasp-1.png"]);
    assert!(
        dims.0 >= 200 && dims.1 >= 200 && inked > 0.5,
        "{dims:?} {inked}"
    );
}

#[test]
fn a_gone_recording_is_listed_with_its_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let copy = tmp.path().join("tier2-panda-missed-grasp.mcap");
    std::fs::copy(fixture("tier2-panda-missed-grasp"), &copy).unwrap();
    run_batch(&copy, &out);
    std::fs::remove_file(&copy).unwrap();
    let dir = tmp.path().join("report");
    report(&out, &dir, &[]);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let line = md
        .lines()
        .find(|l| l.starts_with("missed_grasp: run "))
        .expect("the missed grasp case");
    assert!(line.contains("not shown: "), "{line}");
    assert!(line.contains(copy.to_str().unwrap()), "{line}");
}

#[test]
fn a_broken_part_is_named_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    copy_dir(batch(), &out);
    let part = std::fs::read_dir(out.join("failures/robot=panda/tier=2"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::write(&part, b"PAR1 not really parquet").unwrap();
    let o = run(&[
        "report",
        out.to_str().unwrap(),
        "-o",
        tmp.path().join("r").to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!(
            "error: {}: not a readable Parquet part: ",
            part.display()
        )),
        "{err}"
    );

    std::fs::remove_file(&part).unwrap();
    let o = run(&[
        "report",
        out.to_str().unwrap(),
        "-o",
        tmp.path().join("r").to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let run_id = part.file_stem().unwrap().to_str().unwrap();
    assert_eq!(
        stderr(&o),
        format!(
            "error: {}: missing (the manifest says run {run_id} is ok)\n",
            part.display()
        )
    );
}

#[test]
fn a_folder_that_is_no_batch_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let o = run(&[
        "report",
        tmp.path().to_str().unwrap(),
        "-o",
        tmp.path().join("r").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        stderr(&o),
        format!(
            "error: {}: no such folder (not a batch output?)\n",
            tmp.path().join("manifest").display()
        )
    );
}
