//! The report's figures, drawn with plotters into an RGB buffer (`BitMapBackend`) and encoded
//! as PNG with `image`; text in the shipped DejaVu Sans subset (`assets/fonts`), registered
//! with plotters' ab_glyph font table, so no system font is needed.
//!
//! Failure modes per tier (stacked bars), steps by attempts per tier (stacked bars, the
//! retries written above), phase durations (box plots: quartiles, the median, whiskers to the
//! extremes) and a timeline per failed run (each step a lane, its phases as coloured spans, a
//! phase that ended in `retry` or `failed` outlined, each failure label's evidence time marked).
//! With a baseline the bar figures show both batches side by side on one scale, and the box
//! plots pair each phase's boxes.

use std::error::Error;
use std::io::Cursor;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::error::ReportError;
use super::read::{Batch, Failure, Phase, Run};
use super::tables::{Tables, phase_order, tier_name};

/// The shipped font.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");
/// The family name the font is registered under.
const FAMILY: &str = "sans-serif";

/// A drawn figure.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name under `figures/`.
    pub file: String,
    pub title: String,
    pub png: Vec<u8>,
    pub width: u32,
    pub height: u32,
}

/// One batch's data for a figure: its caption ("this batch", "baseline") and its tables.
pub struct Panel<'a> {
    pub caption: &'a str,
    pub tables: &'a Tables,
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type Drawn = Result<(), Box<dyn Error>>;

/// Categorical colours (tab10, then darker variants).
const PALETTE: [RGBColor; 14] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(57, 59, 121),
    RGBColor(132, 60, 57),
    RGBColor(99, 121, 57),
    RGBColor(123, 65, 115),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn font(size: f64) -> TextStyle<'static> {
    register_font_once();
    (FAMILY, size).into_font().color(&BLACK)
}

fn register_font_once() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The font is ours and parses (a test draws with it); nothing to do if not.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Draws a `width` x `height` figure with `draw` and encodes it.
fn render(
    file: String,
    title: String,
    (width, height): (u32, u32),
    draw: impl FnOnce(&Area) -> Drawn,
) -> Result<Figure, ReportError> {
    let path = Path::new("figures").join(&file);
    let mut rgb = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        let drawn = root
            .fill(&WHITE)
            .map_err(Into::into)
            .and_then(|()| draw(&root))
            .and_then(|()| root.present().map_err(Into::into));
        drawn.map_err(|e| ReportError::Draw {
            path: path.clone(),
            message: e.to_string(),
        })?;
    }
    let png = encode_png(&rgb, width, height).map_err(|error| ReportError::Png { path, error })?;
    Ok(Figure {
        file,
        title,
        png,
        width,
        height,
    })
}

/// An RGB buffer as PNG bytes.
pub fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, image::ImageError> {
    use image::ImageEncoder;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(Cursor::new(&mut png)).write_image(
        rgb,
        width,
        height,
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(png)
}

/// The panels' areas: one, or side by side.
fn panel_areas<'a>(root: &Area<'a>, n: usize) -> Vec<Area<'a>> {
    let n = n.max(1);
    let width = root.dim_in_pixel().0 as usize;
    (0..n)
        .map(|i| {
            let x0 = (width * i / n) as i32;
            let x1 = (width * (i + 1) / n) as i32;
            root.clone()
                .shrink((x0, 0), ((x1 - x0) as u32, root.dim_in_pixel().1))
        })
        .collect()
}

/// Names under the x positions 0, 1, ... of a chart (staggered when they are many), drawn on
/// the root in pixels.
fn x_names(root: &Area, chart: &Chart, names: &[String], y: f64) -> Drawn {
    let style = font(13.0).pos(Pos::new(HPos::Center, VPos::Top));
    let stagger = names.len() > 6;
    for (i, name) in names.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64, y));
        let dy = if stagger && i % 2 == 1 { 20 } else { 6 };
        root.draw(&Text::new(name.clone(), (px, py + dy), style.clone()))?;
    }
    Ok(())
}

/// A chart over x `-0.5 .. n - 0.5` (categories) and y `0 .. y_max` in `area`.
fn category_chart<'a, 'b>(
    area: &'a Area<'b>,
    caption: &str,
    n: usize,
    y_max: f64,
    y_desc: &str,
) -> Result<Chart<'a, 'b>, Box<dyn Error>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, font(20.0))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(-0.5..(n.max(1) as f64 - 0.5), 0.0..y_max.max(1e-9) * 1.1)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .x_label_formatter(&|_| String::new())
        .y_desc(y_desc)
        .light_line_style(WHITE)
        .label_style(font(13.0))
        .axis_desc_style(font(14.0))
        .draw()?;
    Ok(chart)
}

/// A stacked bar: `segments` (colour index, height) from 0 up at category `x`.
fn stacked_bar(chart: &mut Chart, x: f64, segments: &[(usize, f64)]) -> Drawn {
    let mut y0 = 0.0;
    for &(c, h) in segments.iter().filter(|(_, h)| *h > 0.0) {
        let rect = Rectangle::new([(x - 0.35, y0), (x + 0.35, y0 + h)], color(c).filled());
        chart.draw_series(std::iter::once(rect))?;
        y0 += h;
    }
    Ok(())
}

/// Width of the legend column at the right of a figure.
const LEGEND_WIDTH: u32 = 190;

/// The plot's area and the legend column beside it.
fn with_legend<'a>(area: &Area<'a>) -> (Area<'a>, Area<'a>) {
    let width = area.dim_in_pixel().0;
    area.split_horizontally(width.saturating_sub(LEGEND_WIDTH))
}

/// The legend's entry of an outlined span (a phase that ended in retry or failed).
const OUTLINED: usize = usize::MAX;

/// Legend entries (name, colour index), a swatch and a name a line, in a legend column.
fn legend(area: &Area, entries: &[(String, usize)]) -> Drawn {
    let style = font(13.0).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, (name, c)) in entries.iter().enumerate() {
        let y = 56 + 20 * i as i32;
        let swatch = [(4, y - 6), (16, y + 6)];
        if *c == OUTLINED {
            area.draw(&Rectangle::new(swatch, BLACK.stroke_width(2)))?;
        } else {
            area.draw(&Rectangle::new(swatch, color(*c).filled()))?;
        }
        area.draw(&Text::new(name.clone(), (22, y), style.clone()))?;
    }
    Ok(())
}

/// The labels present in any panel, in the reference's order.
fn labels_of(panels: &[Panel]) -> Vec<String> {
    let mut labels: Vec<String> = panels
        .iter()
        .flat_map(|p| p.tables.failure_modes.iter().map(|f| f.label.clone()))
        .collect();
    labels.sort_by_key(|l| super::tables::label_order(l));
    labels.dedup();
    labels
}

/// Failure labels per tier, stacked by mode.
pub fn failure_modes(panels: &[Panel]) -> Result<Figure, ReportError> {
    let labels = labels_of(panels);
    let totals = |t: &Tables| {
        t.tiers
            .iter()
            .map(|row| {
                t.failure_modes
                    .iter()
                    .filter(|f| f.tier == row.tier)
                    .map(|f| f.count as f64)
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    };
    let y_max = panels.iter().map(|p| totals(p.tables)).fold(1.0, f64::max);
    let size = (800 * panels.len().max(1) as u32, 540);
    render(
        "failure_modes.png".into(),
        "Failure labels per tier, by mode".into(),
        size,
        |root| {
            for (area, panel) in panel_areas(root, panels.len()).iter().zip(panels) {
                let t = panel.tables;
                let caption = format!("Failure modes per tier ({})", panel.caption);
                let (plot, side) = with_legend(area);
                let mut chart = category_chart(&plot, &caption, t.tiers.len(), y_max, "labels")?;
                for (x, row) in t.tiers.iter().enumerate() {
                    let segments: Vec<(usize, f64)> = labels
                        .iter()
                        .enumerate()
                        .map(|(c, l)| {
                            let f = t
                                .failure_modes
                                .iter()
                                .find(|f| f.tier == row.tier && &f.label == l);
                            (c, f.map_or(0.0, |f| f.count as f64))
                        })
                        .collect();
                    stacked_bar(&mut chart, x as f64, &segments)?;
                }
                let entries: Vec<(String, usize)> = labels.iter().cloned().zip(0..).collect();
                legend(&side, &entries)?;
                let names: Vec<String> = t.tiers.iter().map(|r| tier_name(&r.tier)).collect();
                x_names(root, &chart, &names, 0.0)?;
            }
            Ok(())
        },
    )
}

/// Steps per tier by their attempts (1, 2, 3 or more), the tier's retries above each bar.
pub fn attempts(panels: &[Panel]) -> Result<Figure, ReportError> {
    let y_max = panels
        .iter()
        .flat_map(|p| p.tables.attempts.iter().map(|a| a.steps as f64))
        .fold(1.0, f64::max);
    let size = (800 * panels.len().max(1) as u32, 540);
    render(
        "attempts.png".into(),
        "Steps by grasp attempts per tier, with retries".into(),
        size,
        |root| {
            for (area, panel) in panel_areas(root, panels.len()).iter().zip(panels) {
                let t = panel.tables;
                let caption = format!("Attempts per step ({})", panel.caption);
                let (plot, side) = with_legend(area);
                let mut chart = category_chart(&plot, &caption, t.attempts.len(), y_max, "steps")?;
                for (x, a) in t.attempts.iter().enumerate() {
                    let segments: Vec<(usize, f64)> = a
                        .by_attempts
                        .iter()
                        .map(|&n| n as f64)
                        .enumerate()
                        .collect();
                    stacked_bar(&mut chart, x as f64, &segments)?;
                    let note = match a.retries {
                        1 => "1 retry".to_string(),
                        n => format!("{n} retries"),
                    };
                    let style = font(13.0).pos(Pos::new(HPos::Center, VPos::Bottom));
                    chart.draw_series(std::iter::once(Text::new(
                        note,
                        (x as f64, a.steps as f64 + y_max * 0.01),
                        style,
                    )))?;
                }
                let entries = ["1 attempt", "2 attempts", "3+ attempts"].map(|s| s.to_string());
                legend(&side, &entries.into_iter().zip(0..).collect::<Vec<_>>())?;
                let names: Vec<String> = t.attempts.iter().map(|a| tier_name(&a.tier)).collect();
                x_names(root, &chart, &names, 0.0)?;
            }
            Ok(())
        },
    )
}

/// Box plots of each phase's durations; with a baseline, each phase's two boxes side by side.
pub fn phase_durations(panels: &[Panel]) -> Result<Figure, ReportError> {
    let mut phases: Vec<String> = panels
        .iter()
        .flat_map(|p| p.tables.phases.iter().map(|s| s.phase.clone()))
        .collect();
    phases.sort_by_key(|p| phase_order(p));
    phases.dedup();
    let y_max = panels
        .iter()
        .flat_map(|p| p.tables.phases.iter().map(|s| s.max_s))
        .fold(0.1, f64::max);
    let n = panels.len().max(1);
    render(
        "phase_durations.png".into(),
        "Phase durations (box: quartiles and median, whiskers: min and max)".into(),
        (1200, 560),
        |root| {
            let (plot, side) = with_legend(root);
            let mut chart =
                category_chart(&plot, "Phase durations", phases.len(), y_max, "seconds")?;
            let width = 0.7 / n as f64;
            for (k, panel) in panels.iter().enumerate() {
                for s in &panel.tables.phases {
                    let Some(x) = phases.iter().position(|p| *p == s.phase) else {
                        continue;
                    };
                    let centre = x as f64 - 0.35 + width * (k as f64 + 0.5);
                    draw_box(&mut chart, centre, width * 0.8, s, color(k))?;
                }
            }
            if panels.len() > 1 {
                let entries: Vec<(String, usize)> = panels
                    .iter()
                    .map(|p| p.caption.to_string())
                    .zip(0..)
                    .collect();
                legend(&side, &entries)?;
            }
            x_names(root, &chart, &phases, 0.0)
        },
    )
}

/// One box of a box plot at `x`, `width` wide.
fn draw_box(
    chart: &mut Chart,
    x: f64,
    width: f64,
    s: &super::tables::PhaseStats,
    c: RGBColor,
) -> Drawn {
    let (l, r) = (x - width / 2.0, x + width / 2.0);
    let line = c.stroke_width(2);
    chart.draw_series(std::iter::once(Rectangle::new(
        [(l, s.q1_s), (r, s.q3_s)],
        c.mix(0.35).filled(),
    )))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(l, s.q1_s), (r, s.q3_s)],
        line,
    )))?;
    let segments = [
        vec![(l, s.median_s), (r, s.median_s)],
        vec![(x, s.q3_s), (x, s.max_s)],
        vec![(x, s.q1_s), (x, s.min_s)],
        vec![(x - width / 4.0, s.max_s), (x + width / 4.0, s.max_s)],
        vec![(x - width / 4.0, s.min_s), (x + width / 4.0, s.min_s)],
    ];
    chart.draw_series(segments.into_iter().map(|p| PathElement::new(p, line)))?;
    Ok(())
}

/// The failed runs (success false) of a batch, in the batch's order.
pub fn failed_runs(batch: &Batch) -> Vec<&Run> {
    batch.runs.iter().filter(|r| !r.success).collect()
}

/// A failed run's phases over time: a lane per step, a span per phase, failure evidence marked.
pub fn timeline(batch: &Batch, run: &Run, prefix: &str) -> Result<Figure, ReportError> {
    let phases: Vec<&Phase> = batch
        .phases
        .iter()
        .filter(|p| p.run_id == run.run_id)
        .collect();
    let failures: Vec<&Failure> = batch
        .failures
        .iter()
        .filter(|f| f.run_id == run.run_id)
        .collect();
    let lanes = phases
        .iter()
        .map(|p| p.step + 1)
        .max()
        .unwrap_or(1)
        .max(run.steps) as usize;
    let mut names: Vec<String> = phases.iter().map(|p| p.phase.clone()).collect();
    names.sort_by_key(|p| phase_order(p));
    names.dedup();
    let short = &run.run_id[..run.run_id.len().min(12)];
    let height = (160 + 44 * lanes).min(1400) as u32;
    let seconds = |t: i64| t.saturating_sub(run.start_ns) as f64 * 1e-9;
    render(
        format!("{prefix}timeline-{short}.png"),
        format!(
            "Phase timeline of failed run {short} ({})",
            tier_name(&run.tier)
        ),
        (1200, height),
        |root| {
            let x_max = run
                .runtime_s()
                .max(phases.iter().map(|p| seconds(p.end_ns)).fold(0.1, f64::max));
            let caption = format!("Run {short} ({}): phases over time", tier_name(&run.tier));
            let (plot, side) = with_legend(root);
            let mut chart = ChartBuilder::on(&plot)
                .caption(caption, font(20.0))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..x_max * 1.02, (lanes as f64 - 0.5)..-0.5)?;
            chart
                .configure_mesh()
                .disable_y_mesh()
                .y_labels(lanes.min(40))
                .y_label_formatter(&|y| step_name(*y))
                .x_desc("seconds since the run's start")
                .light_line_style(WHITE)
                .label_style(font(13.0))
                .axis_desc_style(font(14.0))
                .draw()?;
            for p in &phases {
                let c = color(names.iter().position(|n| *n == p.phase).unwrap_or(0));
                let (x0, x1, y) = (seconds(p.start_ns), seconds(p.end_ns), p.step as f64);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0, y - 0.35), (x1, y + 0.35)],
                    c.filled(),
                )))?;
                if p.result != "ok" {
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x0, y - 0.35), (x1, y + 0.35)],
                        BLACK.stroke_width(2),
                    )))?;
                }
            }
            for f in &failures {
                let (x, y) = (seconds(f.evidence_time_ns), f.step as f64);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x, y - 0.45), (x, y + 0.45)],
                    BLACK.stroke_width(3),
                )))?;
                let style = font(12.0).pos(Pos::new(HPos::Left, VPos::Bottom));
                chart.draw_series(std::iter::once(Text::new(
                    f.label.clone(),
                    (x, y - 0.45),
                    style,
                )))?;
            }
            let mut entries: Vec<(String, usize)> = names.iter().cloned().zip(0..).collect();
            entries.push(("retry or failed".into(), OUTLINED));
            legend(&side, &entries)
        },
    )
}

/// `step k` at integer lane positions, nothing between.
fn step_name(y: f64) -> String {
    if (y - y.round()).abs() < 1e-6 && y >= 0.0 {
        format!("step {}", y.round() as u64)
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_is_a_png_of_its_size_with_text() {
        let fig = render("t.png".into(), "t".into(), (200, 100), |root| {
            root.draw(&Text::new("Tier 1", (10, 10), font(30.0)))?;
            Ok(())
        })
        .unwrap();
        let img = image::load_from_memory(&fig.png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (200, 100));
        let dark = img
            .pixels()
            .filter(|p| p.0.iter().all(|&c| c < 128))
            .count();
        assert!(dark > 50, "the font drew {dark} dark pixels");
    }

    #[test]
    fn steps_are_named_on_whole_lanes_only() {
        assert_eq!(step_name(2.0), "step 2");
        assert_eq!(step_name(1.5), "");
        assert_eq!(step_name(-0.5), "");
    }
}
