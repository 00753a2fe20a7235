//! The summary plot of a sweep: a histogram of every metric over the completed samples, then a
//! scatter of every varied field against one chosen metric. Panels in rows of four; PNG or SVG
//! by the extension; the font and colours of [`super::plot_run`].

use std::path::Path;

use eomgen_sweep::table::TableLayout;
use eomgen_sweep::{Row, Status};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::plot::{COLOURS, DrawResult, Figure, render};
use super::{OutputError, StagedFile, write_one};

const PANEL_WIDTH: u32 = 420;
const PANEL_HEIGHT: u32 = 300;
const COLUMNS: usize = 4;
const BINS: usize = 30;

/// One panel of the summary.
enum Panel {
    /// Values of one metric.
    Histogram { name: String, values: Vec<f64> },
    /// `(field value, metric value)` per sample.
    Scatter {
        field: String,
        metric: String,
        points: Vec<(f64, f64)>,
    },
}

/// Draws the summary of `rows` into `path` (`.png` or `.svg`), atomically. `scatter_metric`:
/// the metric of the scatter plots (none: no scatter plots).
pub fn plot_sweep(
    path: &Path,
    title: &str,
    table: &TableLayout,
    rows: &[Row],
    scatter_metric: Option<&str>,
) -> Result<(), OutputError> {
    write_one(path, |file| {
        plot_sweep_into(file, title, table, rows, scatter_metric)
    })
}

/// Draws the summary of `rows` into a staged output, as [`plot_sweep`].
pub fn plot_sweep_into(
    file: &StagedFile,
    title: &str,
    table: &TableLayout,
    rows: &[Row],
    scatter_metric: Option<&str>,
) -> Result<(), OutputError> {
    let panels = panels(table, rows, scatter_metric);
    if panels.is_empty() {
        return Err(OutputError::new(
            file.path(),
            "nothing to plot: the sweep keeps no metric",
        ));
    }
    let ok = rows.iter().filter(|r| r.status == Status::Ok).count();
    let title = format!("{title}: {ok} of {} samples completed", rows.len());
    render(file, &SweepFigure { title, panels })
}

struct SweepFigure {
    title: String,
    panels: Vec<Panel>,
}

impl Figure for SweepFigure {
    fn size(&self) -> (u32, u32) {
        let grid_rows = self.panels.len().div_ceil(COLUMNS);
        (
            PANEL_WIDTH * COLUMNS as u32,
            PANEL_HEIGHT * grid_rows as u32 + 40,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw(root, &self.title, &self.panels)
    }
}

fn panels(table: &TableLayout, rows: &[Row], scatter_metric: Option<&str>) -> Vec<Panel> {
    let ok: Vec<&Row> = rows.iter().filter(|r| r.status == Status::Ok).collect();
    let metric_values = |k: usize| -> Vec<f64> {
        ok.iter()
            .filter_map(|r| r.metrics[k])
            .filter(|v| v.is_finite())
            .collect()
    };
    let mut panels: Vec<Panel> = table
        .metrics
        .iter()
        .enumerate()
        .map(|(k, name)| Panel::Histogram {
            name: name.clone(),
            values: metric_values(k),
        })
        .collect();
    let chosen = scatter_metric.and_then(|m| table.metrics.iter().position(|n| n == m));
    if let Some(k) = chosen {
        for (f, field) in table.fields.iter().enumerate() {
            let points = ok
                .iter()
                .filter_map(|r| r.metrics[k].map(|m| (r.values[f], m)))
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            panels.push(Panel::Scatter {
                field: field.clone(),
                metric: table.metrics[k].clone(),
                points,
            });
        }
    }
    panels
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let grid_rows = panels.len().div_ceil(COLUMNS);
    let areas = root.split_evenly((grid_rows, COLUMNS));
    for (panel, area) in panels.iter().zip(&areas) {
        match panel {
            Panel::Histogram { name, values } => histogram(area, name, values)?,
            Panel::Scatter {
                field,
                metric,
                points,
            } => scatter(area, field, metric, points)?,
        }
    }
    Ok(())
}

/// `(low, high)` of the values, widened when they are all equal.
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi > lo {
        let pad = 0.03 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let pad = 0.5 * lo.abs().max(1e-12);
        (lo - pad, hi + pad)
    }
}

fn histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    name: &str,
    values: &[f64],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = span(values.iter().copied());
    let width = (hi - lo) / BINS as f64;
    let mut counts = [0u32; BINS];
    for &v in values {
        let b = (((v - lo) / width) as usize).min(BINS - 1);
        counts[b] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(0).max(1);
    let mut chart = ChartBuilder::on(area)
        .caption(name, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(lo..hi, 0u32..top + top / 10 + 1)?;
    chart
        .configure_mesh()
        .x_labels(4)
        .y_labels(4)
        .x_label_formatter(&|x| format!("{x:.3e}"))
        .label_style(("sans-serif", 11))
        .draw()?;
    chart.draw_series(counts.iter().enumerate().map(|(b, &c)| {
        let x0 = lo + b as f64 * width;
        Rectangle::new([(x0, 0), (x0 + width, c)], COLOURS[0].mix(0.7).filled())
    }))?;
    Ok(())
}

fn scatter<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    field: &str,
    metric: &str,
    points: &[(f64, f64)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (x0, x1) = span(points.iter().map(|p| p.0));
    let (y0, y1) = span(points.iter().map(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{metric} vs {field}"), ("sans-serif", 13))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_labels(4)
        .y_labels(4)
        .x_label_formatter(&|x| format!("{x:.3e}"))
        .y_label_formatter(&|y| format!("{y:.2e}"))
        .label_style(("sans-serif", 11))
        .draw()?;
    chart.draw_series(
        points
            .iter()
            .map(|&p| Circle::new(p, 2, COLOURS[1].mix(0.6).filled())),
    )?;
    Ok(())
}
