//! `duplo-batch report OUT -o DIR`: the report of a batch (the layout `batch` writes).
//!
//! Reads every table of the batch back ([`read`]), aggregates them ([`tables`]: the reference
//! work's Table 5.2 columns per tier and on average, Table 5.3's trials succeeded and mean
//! full-pipeline runtime — the run's whole duration `end - start` of the runs table — failure
//! modes, attempts and retries, phase durations), draws the figures ([`figures`]), chooses and
//! renders the failure gallery ([`cases`], drawn by [`gallery`]), and writes into `DIR`:
//! `report.md` (figures linked), `report.html` (self-contained, figures inlined), `figures/*.png`
//! and `tables.json` (the tier table and failure modes for scripts).
//!
//! With a baseline batch (`--baseline OUT2`), every table lists value, baseline and delta
//! (value - baseline), the bar figures show both batches side by side, the box plots pair each
//! phase's boxes, and the baseline's failed runs get their timelines too.

pub mod cases;
pub mod check;
pub mod doc;
pub mod error;
pub mod figures;
pub mod gallery;
pub mod html;
pub mod markdown;
pub mod read;
pub mod tables;

use std::path::{Path, PathBuf};

pub use error::ReportError;

use crate::model::Catalog;
use crate::output::atomic::write_atomically;
use crate::progress::Progress;
use cases::Gallery;
use doc::{Block, Cell, Grid, Image};
use figures::{Figure, Panel};
use read::Batch;
use tables::{Tables, tier_name};

/// Failed runs that get a timeline figure, per batch (the rest are named).
pub const MAX_TIMELINES: usize = 40;

/// What to report on and where.
pub struct ReportJob<'a> {
    /// The batch OUT.
    pub out: PathBuf,
    /// The report folder.
    pub dir: PathBuf,
    pub baseline: Option<PathBuf>,
    pub catalog: &'a Catalog,
}

/// What the report wrote.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    pub runs: usize,
    pub baseline_runs: Option<usize>,
    pub figures: usize,
    pub gallery_cases: usize,
    pub gallery_errors: usize,
    pub files: Vec<PathBuf>,
}

/// A batch with its tables.
struct Side {
    batch: Batch,
    tables: Tables,
}

fn side(out: &Path) -> Result<Side, ReportError> {
    let batch = read::read_batch(out)?;
    let tables = tables::aggregate(&batch);
    Ok(Side { batch, tables })
}

/// Makes the report of `job.out` in `job.dir`.
pub fn write_report(
    job: &ReportJob,
    progress: &dyn Progress,
) -> Result<ReportSummary, ReportError> {
    let ours = side(&job.out)?;
    let baseline = job.baseline.as_deref().map(side).transpose()?;
    let figures = draw_figures(&ours, baseline.as_ref())?;
    let gallery = cases::gallery(&ours.batch, job.catalog, progress);
    let blocks = document(job, &ours, baseline.as_ref(), &figures, &gallery);
    let files = write_files(&job.dir, &ours, baseline.as_ref(), &blocks)?;
    let shown = gallery.modes.iter().flat_map(|(_, s)| s);
    Ok(ReportSummary {
        runs: ours.batch.runs.len(),
        baseline_runs: baseline.as_ref().map(|b| b.batch.runs.len()),
        figures: files
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
            .count(),
        gallery_cases: shown.clone().count(),
        gallery_errors: shown.filter(|s| s.image.is_err()).count(),
        files,
    })
}

/// The figures: the summary ones, then the timelines of our failed runs and the baseline's.
struct Drawn {
    summary: Vec<Figure>,
    timelines: Vec<Figure>,
    baseline_timelines: Vec<Figure>,
}

fn draw_figures(ours: &Side, baseline: Option<&Side>) -> Result<Drawn, ReportError> {
    let mut panels = vec![Panel {
        caption: "this batch",
        tables: &ours.tables,
    }];
    if let Some(b) = baseline {
        panels.push(Panel {
            caption: "baseline",
            tables: &b.tables,
        });
    }
    let summary = vec![
        figures::failure_modes(&panels)?,
        figures::attempts(&panels)?,
        figures::phase_durations(&panels)?,
    ];
    let timelines = |side: &Side, prefix: &str| -> Result<Vec<Figure>, ReportError> {
        figures::failed_runs(&side.batch)
            .into_iter()
            .take(MAX_TIMELINES)
            .map(|run| figures::timeline(&side.batch, run, prefix))
            .collect()
    };
    Ok(Drawn {
        summary,
        timelines: timelines(ours, "")?,
        baseline_timelines: baseline
            .map(|b| timelines(b, "baseline-"))
            .transpose()?
            .unwrap_or_default(),
    })
}

fn image(figure: &Figure) -> Block {
    Block::Image(Image {
        file: format!("figures/{}", figure.file),
        caption: figure.title.clone(),
        png: figure.png.clone(),
        width: figure.width,
        height: figure.height,
    })
}

/// A grid alone, or against the baseline's.
fn grid_block(ours: Grid, baseline: Option<Grid>) -> Block {
    Block::Table(match baseline {
        Some(b) => ours.compare(&b),
        None => ours.table(),
    })
}

/// The same grid of both sides.
fn both(ours: &Side, baseline: Option<&Side>, grid: fn(&Tables) -> Grid) -> Block {
    grid_block(grid(&ours.tables), baseline.map(|b| grid(&b.tables)))
}

fn document(
    job: &ReportJob,
    ours: &Side,
    baseline: Option<&Side>,
    figures: &Drawn,
    gallery: &Gallery,
) -> Vec<Block> {
    let mut blocks = vec![Block::Heading(1, "duplo-batch report".into())];
    blocks.extend(overview(job, ours, baseline));
    blocks.push(Block::Heading(2, "Tier table (Table 5.2 layout)".into()));
    blocks.push(Block::Text(
        "Means over each tier's runs of the runs table's columns; the average row pools every run."
            .into(),
    ));
    blocks.push(both(ours, baseline, table_5_2));
    blocks.push(Block::Heading(
        2,
        "Trials and runtime (Table 5.3 layout)".into(),
    ));
    blocks.push(Block::Text(
        "Runtime: the full pipeline's, each run's whole duration (end - start: first to last joint-state sample), averaged.".into(),
    ));
    blocks.push(both(ours, baseline, table_5_3));
    blocks.push(Block::Heading(2, "Failure modes per tier".into()));
    blocks.push(Block::Text(
        "Count: every label (primary and secondary); runs: the tier's runs with one; rate per run: count / the tier's runs; rate per step: count / the tier's steps.".into(),
    ));
    blocks.push(both(ours, baseline, failure_grid));
    blocks.push(image(&figures.summary[0]));
    blocks.push(Block::Heading(2, "Attempts and retries".into()));
    blocks.push(both(ours, baseline, attempts_grid));
    blocks.push(image(&figures.summary[1]));
    blocks.push(Block::Heading(2, "Phase durations".into()));
    blocks.push(both(ours, baseline, phase_grid));
    blocks.push(image(&figures.summary[2]));
    if ours.tables.agreement.is_some() {
        blocks.push(Block::Heading(
            2,
            "Labels against the ground truth (--evaluate)".into(),
        ));
        blocks.push(both(ours, baseline, agreement_grid));
    }
    blocks.extend(timeline_blocks(
        "Phase timelines of failed runs",
        &ours.batch,
        &figures.timelines,
    ));
    if let Some(b) = baseline {
        blocks.extend(timeline_blocks(
            "Phase timelines of the baseline's failed runs",
            &b.batch,
            &figures.baseline_timelines,
        ));
    }
    blocks.extend(gallery_blocks(gallery));
    blocks
}

fn overview(job: &ReportJob, ours: &Side, baseline: Option<&Side>) -> Vec<Block> {
    let mut blocks = vec![Block::Text(format!(
        "Batch {}: {}.",
        job.out.display(),
        batch_facts(ours)
    ))];
    if let (Some(path), Some(b)) = (&job.baseline, baseline) {
        blocks.push(Block::Text(format!(
            "Baseline {}: {}.",
            path.display(),
            batch_facts(b)
        )));
    }
    let errors: Vec<String> = ours
        .batch
        .manifest
        .iter()
        .filter(|m| m.status == "error")
        .map(|m| format!("{}: {}", m.input, m.error.as_deref().unwrap_or("error")))
        .collect();
    if !errors.is_empty() {
        blocks.push(Block::Heading(2, "Inputs that failed".into()));
        blocks.push(Block::Table(doc::Table {
            header: vec!["Input and error".into()],
            rows: errors.into_iter().map(|e| vec![e]).collect(),
        }));
    }
    blocks
}

fn batch_facts(side: &Side) -> String {
    let b = &side.batch;
    let count = |s: &str| b.manifest.iter().filter(|m| m.status == s).count();
    let robots: Vec<String> = side
        .tables
        .robots
        .iter()
        .map(|(r, n)| format!("{r} {n}"))
        .collect();
    let mut facts = format!(
        "{} runs ({}), manifest {} ok, {} error, {} skipped",
        b.runs.len(),
        robots.join(", "),
        count("ok"),
        count("error"),
        count("skipped")
    );
    if b.ignored_parts > 0 {
        facts.push_str(&format!(
            ", {} parts of runs the manifest does not list as ok ignored",
            b.ignored_parts
        ));
    }
    facts
}

fn tier_rows(t: &Tables) -> impl Iterator<Item = &tables::TierRow> {
    t.tiers.iter().chain(std::iter::once(&t.average))
}

fn table_5_2(t: &Tables) -> Grid {
    Grid {
        keys: vec!["Tier".into()],
        columns: [
            "Success rate",
            "Execution accuracy",
            "Planning time (s)",
            "Manipulation time (s)",
            "Stability violation rate",
        ]
        .map(String::from)
        .to_vec(),
        rows: tier_rows(t)
            .map(|r| {
                let m = &r.metrics;
                let cells = vec![
                    Cell::Num(m.success_rate, 2),
                    Cell::Num(m.execution_accuracy, 3),
                    Cell::Num(m.planning_time_s, 2),
                    Cell::Num(m.manipulation_time_s, 2),
                    Cell::Num(m.stability_violation_rate, 3),
                ];
                (vec![tier_name(&r.tier)], cells)
            })
            .collect(),
    }
}

fn table_5_3(t: &Tables) -> Grid {
    Grid {
        keys: vec!["Tier".into()],
        columns: vec!["Trials succeeded".into(), "Mean runtime (s)".into()],
        rows: tier_rows(t)
            .map(|r| {
                let m = &r.metrics;
                let cells = vec![Cell::Frac(m.succeeded, m.runs), Cell::Num(m.runtime_s, 2)];
                (vec![tier_name(&r.tier)], cells)
            })
            .collect(),
    }
}

fn failure_grid(t: &Tables) -> Grid {
    Grid {
        keys: vec!["Tier".into(), "Mode".into()],
        columns: ["Count", "Primary", "Runs", "Rate per run", "Rate per step"]
            .map(String::from)
            .to_vec(),
        rows: t
            .failure_modes
            .iter()
            .map(|f| {
                let cells = vec![
                    Cell::Num(f.count as f64, 0),
                    Cell::Num(f.primary as f64, 0),
                    Cell::Num(f.runs as f64, 0),
                    Cell::Num(f.rate_per_run, 3),
                    Cell::Num(f.rate_per_step, 3),
                ];
                (vec![tier_name(&f.tier), f.label.clone()], cells)
            })
            .collect(),
    }
}

fn attempts_grid(t: &Tables) -> Grid {
    let mut outcomes: Vec<&String> = t.attempts.iter().flat_map(|a| a.outcomes.keys()).collect();
    outcomes.sort();
    outcomes.dedup();
    let mut columns: Vec<String> = [
        "Steps",
        "Attempts",
        "Retries",
        "Steps retried",
        "Attempts per step",
    ]
    .map(String::from)
    .to_vec();
    columns.extend(outcomes.iter().map(|o| format!("Outcome {o}")));
    Grid {
        keys: vec!["Tier".into()],
        columns,
        rows: t
            .attempts
            .iter()
            .map(|a| {
                let mut cells = vec![
                    Cell::Num(a.steps as f64, 0),
                    Cell::Num(a.attempts as f64, 0),
                    Cell::Num(a.retries as f64, 0),
                    Cell::Num(a.steps_retried as f64, 0),
                    Cell::Num(a.attempts as f64 / a.steps as f64, 2),
                ];
                cells.extend(
                    outcomes
                        .iter()
                        .map(|o| Cell::Num(a.outcomes.get(*o).copied().unwrap_or(0) as f64, 0)),
                );
                (vec![tier_name(&a.tier)], cells)
            })
            .collect(),
    }
}

fn phase_grid(t: &Tables) -> Grid {
    Grid {
        keys: vec!["Phase".into()],
        columns: [
            "Count",
            "Mean (s)",
            "Median (s)",
            "Q1 (s)",
            "Q3 (s)",
            "Min (s)",
            "Max (s)",
            "Total (s)",
        ]
        .map(String::from)
        .to_vec(),
        rows: t
            .phases
            .iter()
            .map(|p| {
                let cells = [
                    p.count as f64,
                    p.mean_s,
                    p.median_s,
                    p.q1_s,
                    p.q3_s,
                    p.min_s,
                    p.max_s,
                    p.total_s,
                ]
                .iter()
                .enumerate()
                .map(|(i, &v)| Cell::Num(v, if i == 0 { 0 } else { 3 }))
                .collect();
                (vec![p.phase.clone()], cells)
            })
            .collect(),
    }
}

fn agreement_grid(t: &Tables) -> Grid {
    Grid {
        keys: vec!["Tier".into()],
        columns: ["Steps", "Primary label as the truth's", "Fraction"]
            .map(String::from)
            .to_vec(),
        rows: t
            .agreement
            .iter()
            .flatten()
            .map(|a| {
                let cells = vec![
                    Cell::Num(a.steps as f64, 0),
                    Cell::Num(a.agree as f64, 0),
                    Cell::Num(a.agree as f64 / a.steps as f64, 3),
                ];
                (vec![tier_name(&a.tier)], cells)
            })
            .collect(),
    }
}

fn timeline_blocks(title: &str, batch: &Batch, drawn: &[Figure]) -> Vec<Block> {
    let failed = figures::failed_runs(batch);
    let mut blocks = vec![Block::Heading(2, title.into())];
    if failed.is_empty() {
        blocks.push(Block::Text("No run failed.".into()));
    }
    blocks.extend(drawn.iter().map(image));
    if failed.len() > drawn.len() {
        let rest: Vec<&str> = failed[drawn.len()..]
            .iter()
            .map(|r| r.run_id.as_str())
            .collect();
        blocks.push(Block::Text(format!(
            "{} more failed runs without a timeline: {}.",
            rest.len(),
            rest.join(", ")
        )));
    }
    blocks
}

fn gallery_blocks(gallery: &Gallery) -> Vec<Block> {
    let mut blocks = vec![
        Block::Heading(2, "Failure gallery".into()),
        Block::Text(format!(
            "Per failure mode, up to {} steps: primary labels first, then the values furthest from their thresholds.",
            cases::CASES_PER_MODE
        )),
    ];
    if gallery.modes.is_empty() {
        blocks.push(Block::Text("No failure labels.".into()));
    }
    for (label, shown) in &gallery.modes {
        blocks.push(Block::Heading(3, label.clone()));
        for (i, s) in shown.iter().enumerate() {
            blocks.push(match &s.image {
                Ok(img) => Block::Image(Image {
                    file: format!("figures/gallery-{label}-{}.png", i + 1),
                    caption: format!("{}: {}", cases::context(s), img.caption),
                    png: img.png.clone(),
                    width: img.width,
                    height: img.height,
                }),
                Err(e) => Block::Text(format!("{}: not shown: {e}", cases::describe(s))),
            });
        }
    }
    blocks
}

/// Writes the figures, `tables.json`, `report.md` and `report.html` into `dir`.
fn write_files(
    dir: &Path,
    ours: &Side,
    baseline: Option<&Side>,
    blocks: &[Block],
) -> Result<Vec<PathBuf>, ReportError> {
    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir).map_err(|e| ReportError::write(&figures_dir, e))?;
    let mut files = Vec::new();
    let mut write = |path: PathBuf, bytes: &[u8]| -> Result<(), ReportError> {
        write_atomically(&path, bytes).map_err(|e| ReportError::write(&path, e))?;
        files.push(path);
        Ok(())
    };
    for block in blocks {
        if let Block::Image(image) = block {
            write(dir.join(&image.file), &image.png)?;
        }
    }
    let json = tables::tables_json(&ours.tables, baseline.map(|b| &b.tables));
    let json = serde_json::to_string_pretty(&json).unwrap_or_default();
    write(dir.join("tables.json"), json.as_bytes())?;
    write(dir.join("report.md"), markdown::markdown(blocks).as_bytes())?;
    write(
        dir.join("report.html"),
        html::html("duplo-batch report", blocks).as_bytes(),
    )?;
    Ok(files)
}
