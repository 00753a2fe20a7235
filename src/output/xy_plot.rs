//! Plots of y against x (not time): a path in a plane (the end frames of Fig. 6c of the
//! flexible-manipulator paper, equal scales on both axes) or a work–precision diagram (error
//! against function evaluations, log–log). Panels side by side; PNG or SVG by the extension;
//! the same font and colours as [`super::plot_run`].

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::plot::{COLOURS, DrawResult, Figure, render};
use super::{OutputError, StagedFile, write_one};

/// One curve: points `(x, y)`; non-finite points (and non-positive ones on a log axis) are left out.
#[derive(Clone, Debug, PartialEq)]
pub struct XySeries {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Draw a marker at every point (work–precision), not only the line.
    pub markers: bool,
}

/// One panel.
#[derive(Clone, Debug, PartialEq)]
pub struct XyPanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    /// One unit on x spans as many pixels as one unit on y (a path in a plane).
    pub equal_scales: bool,
    pub series: Vec<XySeries>,
    /// Vertical marker lines `(x, label)` across the panel (a resonance on a Bode plot).
    pub vertical_lines: Vec<(f64, String)>,
}

const PANEL_WIDTH: u32 = 760;
const PANEL_HEIGHT: u32 = 560;
const X_LABEL_AREA: u32 = 40;
const Y_LABEL_AREA: u32 = 80;
const MARGIN: u32 = 10;
const CAPTION: u32 = 28;

/// Draws `panels` side by side under `title` into `path` (`.png` or `.svg`), atomically.
pub fn plot_xy(path: &Path, title: &str, panels: &[XyPanel]) -> Result<(), OutputError> {
    write_one(path, |file| plot_xy_into(file, title, panels))
}

/// Draws `panels` side by side under `title` into a staged output (`.png` or `.svg`).
pub fn plot_xy_into(file: &StagedFile, title: &str, panels: &[XyPanel]) -> Result<(), OutputError> {
    if panels.is_empty() {
        return Err(OutputError::new(file.path(), "nothing to plot: no panel"));
    }
    render(file, &XyFigure { title, panels })
}

struct XyFigure<'a> {
    title: &'a str,
    panels: &'a [XyPanel],
}

impl Figure for XyFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (PANEL_WIDTH * self.panels.len() as u32, PANEL_HEIGHT + 40)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw(root, self.title, self.panels)
    }
}

fn keep(log: bool, v: f64) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

/// Data range of one axis, padded (a decade-aligned range on a log axis).
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|&v| keep(log, v)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1e-1, 1e1) } else { (-1.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.log10().floor(), hi.log10().ceil());
        let b = if b <= a { a + 1.0 } else { b };
        (10f64.powf(a), 10f64.powf(b))
    } else {
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1e-9)
        };
        (lo - pad, hi + pad)
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[XyPanel],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let areas = root.split_evenly((1, panels.len()));
    for (panel, area) in panels.iter().zip(&areas) {
        let xs = panel.series.iter().flat_map(|s| {
            s.points
                .iter()
                .filter(|p| keep(panel.log_y, p.1))
                .map(|p| p.0)
        });
        let ys = panel.series.iter().flat_map(|s| {
            s.points
                .iter()
                .filter(|p| keep(panel.log_x, p.0))
                .map(|p| p.1)
        });
        let (mut x0, mut x1) = axis_range(xs, panel.log_x);
        let (mut y0, mut y1) = axis_range(ys, panel.log_y);
        if panel.equal_scales && !panel.log_x && !panel.log_y {
            // widen the narrower range so that both axes have the same metres per pixel
            let (w, h) = area.dim_in_pixel();
            let plot_w = w.saturating_sub(Y_LABEL_AREA + 2 * MARGIN).max(1) as f64;
            let plot_h = h.saturating_sub(X_LABEL_AREA + 2 * MARGIN + CAPTION).max(1) as f64;
            let per_pixel = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h);
            let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
            (x0, x1) = (cx - 0.5 * per_pixel * plot_w, cx + 0.5 * per_pixel * plot_w);
            (y0, y1) = (cy - 0.5 * per_pixel * plot_h, cy + 0.5 * per_pixel * plot_h);
        }
        match (panel.log_x, panel.log_y) {
            (false, false) => draw_panel(area, panel, x0..x1, y0..y1)?,
            (true, false) => draw_panel(area, panel, (x0..x1).log_scale(), y0..y1)?,
            (false, true) => draw_panel(area, panel, x0..x1, (y0..y1).log_scale())?,
            (true, true) => draw_panel(area, panel, (x0..x1).log_scale(), (y0..y1).log_scale())?,
        }
    }
    Ok(())
}

fn draw_panel<DB, X, Y>(area: &DrawingArea<DB, Shift>, panel: &XyPanel, x: X, y: Y) -> DrawResult
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x, y)?;
    let decade = |v: &f64| format!("{v:.0e}");
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235));
    // powers of ten as 1e-8, not 0.00000001 or 9.999999e-9
    if panel.log_x {
        mesh.x_label_formatter(&decade);
    }
    if panel.log_y {
        mesh.y_label_formatter(&decade);
    }
    mesh.draw()?;
    for (k, s) in panel.series.iter().enumerate() {
        let c = COLOURS[k % COLOURS.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| keep(panel.log_x, p.0) && keep(panel.log_y, p.1))
            .collect();
        let markers = s.markers;
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
            .label(s.name.as_str())
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (18, 0)], c.stroke_width(2))
                    + Circle::new((9, 0), if markers { 4 } else { 0 }, c.filled())
            });
        if markers {
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
        }
    }
    let (y_range, x_range) = (chart.y_range(), chart.x_range());
    // labels stepped down the panel so that lines close together stay readable
    for (k, (x, label)) in panel
        .vertical_lines
        .iter()
        .filter(|(x, _)| x_range.contains(x))
        .enumerate()
    {
        let grey = RGBColor(110, 110, 110);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(*x, y_range.start), (*x, y_range.end)],
            grey.stroke_width(1),
        )))?;
        let top = y_range.end - (0.03 + 0.045 * k as f64) * (y_range.end - y_range.start);
        chart.draw_series(std::iter::once(Text::new(
            format!(" {label}"),
            (*x, top),
            ("sans-serif", 12).into_font().color(&grey),
        )))?;
    }
    if !panel.series.is_empty() {
        chart
            .configure_series_labels()
            .position(if panel.vertical_lines.is_empty() {
                SeriesLabelPosition::UpperRight
            } else {
                SeriesLabelPosition::LowerLeft
            })
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 13))
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_paths_and_log_log() {
        let tmp = tempfile::tempdir().unwrap();
        let circle: Vec<(f64, f64)> = (0..=100)
            .map(|k| (k as f64 * 0.0628).cos())
            .zip((0..=100).map(|k| (k as f64 * 0.0628).sin()))
            .collect();
        let path = XyPanel {
            title: "path".into(),
            x_label: "x (m)".into(),
            y_label: "z (m)".into(),
            log_x: false,
            log_y: false,
            equal_scales: true,
            series: vec![XySeries {
                name: "circle".into(),
                points: circle,
                markers: false,
            }],
            vertical_lines: vec![(0.5, "marker".into())],
        };
        let wp = XyPanel {
            title: "work".into(),
            x_label: "evaluations".into(),
            y_label: "error".into(),
            log_x: true,
            log_y: true,
            equal_scales: false,
            // the 0 and the NaN are left out on the log axes
            series: vec![XySeries {
                name: "rk4".into(),
                points: vec![(1e3, 1e-4), (2e3, 6e-6), (4e3, 0.0), (8e3, f64::NAN)],
                markers: true,
            }],
            vertical_lines: Vec::new(),
        };
        let svg = tmp.path().join("xy.svg");
        plot_xy(&svg, "test", &[path.clone(), wp.clone()]).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("z (m)") && text.contains("evaluations") && text.contains("rk4"));
        assert!(text.contains("marker"));
        let png = tmp.path().join("xy.png");
        plot_xy(&png, "test", &[path, wp]).unwrap();
        assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
        assert!(plot_xy(&tmp.path().join("x.svg"), "t", &[]).is_err());
    }
}
