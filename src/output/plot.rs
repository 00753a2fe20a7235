//! The plot of a run: stacked panels sharing the time axis (angles with their references, rates,
//! currents, voltages, …) and a band panel that shades the modes (stuck, saturated, contact) over
//! time. SVG or PNG by the file extension. PNG text uses the DejaVu Sans font shipped in
//! `src/output/fonts/` (its licence beside it), so no system font library is needed.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{OutputError, StagedFile, write_one};

/// One line: its legend name and one value per time sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub values: Vec<f64>,
}

/// One panel: a y-axis label with its unit (e.g. `"angle (deg)"`), solid lines, and dashed lines
/// (references) drawn in the colour of the solid line of the same index.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    pub title: String,
    pub y_label: String,
    pub lines: Vec<Series>,
    pub dashed: Vec<Series>,
}

/// A mode over time: `active[k]` at sample k (e.g. `stuck alpha_m`, `i_R1 limited`, `gear1 contact`).
#[derive(Clone, Debug, PartialEq)]
pub struct ModeBand {
    pub name: String,
    pub active: Vec<bool>,
}

/// Everything one plot shows; every series has one value per entry of `time`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotData {
    pub title: String,
    /// Sample times, s.
    pub time: Vec<f64>,
    pub panels: Vec<Panel>,
    /// Shown as shaded lanes under the panels; empty: no band panel.
    pub modes: Vec<ModeBand>,
}

pub(crate) const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

const FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // the shipped font is valid; a failure would only lose the text
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Draws `data` to `path` (`.svg` or `.png`, by the extension), atomically.
pub fn plot_run(path: &Path, data: &PlotData) -> Result<(), OutputError> {
    write_one(path, |file| plot_run_into(file, data))
}

/// Draws `data` into a staged output (`.svg` or `.png`, by its final extension).
pub fn plot_run_into(file: &StagedFile, data: &PlotData) -> Result<(), OutputError> {
    let path = file.path();
    let n = data.time.len();
    for p in &data.panels {
        for s in p.lines.iter().chain(&p.dashed) {
            if s.values.len() != n {
                return Err(OutputError::new(
                    path,
                    format!(
                        "series {} has {} values for {n} times",
                        s.name,
                        s.values.len()
                    ),
                ));
            }
        }
    }
    if data.modes.iter().any(|m| m.active.len() != n) {
        return Err(OutputError::new(
            path,
            "a mode band has not one value per time",
        ));
    }
    render(file, &RunFigure(data))
}

/// A figure drawable on any plotters backend (the run plot, the x–y plots, the sweep summary).
pub(crate) trait Figure {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Draws `figure` into `file`: SVG or PNG by the extension of its final path.
pub(crate) fn render(file: &StagedFile, figure: &impl Figure) -> Result<(), OutputError> {
    register_font();
    let path = file.path();
    let size = figure.size();
    match file.extension().as_str() {
        "svg" => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                figure.draw(&root).map_err(|e| OutputError::new(path, e))?;
                root.present().map_err(|e| OutputError::new(path, e))?;
            }
            file.write_all(text.as_bytes())
        }
        "png" => {
            let root = BitMapBackend::new(file.temporary_path(), size).into_drawing_area();
            figure.draw(&root).map_err(|e| OutputError::new(path, e))?;
            root.present().map_err(|e| OutputError::new(path, e))
        }
        other => Err(OutputError::new(
            path,
            format!("unknown plot format {other:?}: use .svg or .png"),
        )),
    }
}

/// The plot of a run.
struct RunFigure<'a>(&'a PlotData);

impl Figure for RunFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let data = self.0;
        let height = 40
            + 260 * data.panels.len() as u32
            + if data.modes.is_empty() {
                0
            } else {
                40 + 28 * data.modes.len() as u32
            };
        (1100, height.max(300))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw(root, self.0)
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-9)
    };
    (lo - pad, hi + pad)
}

pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &PlotData) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(&data.title, ("sans-serif", 22))?;
    let (t0, t1) = match (data.time.first(), data.time.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        (Some(&a), _) => (a, a + 1.0),
        _ => (0.0, 1.0),
    };
    let band_height = if data.modes.is_empty() {
        0
    } else {
        40 + 28 * data.modes.len() as u32
    };
    let (panels_area, band_area) = root.split_vertically(root.dim_in_pixel().1 - band_height);
    let areas = panels_area.split_evenly((data.panels.len().max(1), 1));
    for (panel, area) in data.panels.iter().zip(&areas) {
        let (lo, hi) = range(
            panel
                .lines
                .iter()
                .chain(&panel.dashed)
                .flat_map(|s| s.values.iter().copied()),
        );
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (k, s) in panel.lines.iter().enumerate() {
            let c = COLOURS[k % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    data.time.iter().copied().zip(s.values.iter().copied()),
                    c.stroke_width(2),
                ))?
                .label(s.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        for (k, s) in panel.dashed.iter().enumerate() {
            let c = COLOURS[k % COLOURS.len()];
            let pts: Vec<(f64, f64)> = data
                .time
                .iter()
                .copied()
                .zip(s.values.iter().copied())
                .collect();
            chart
                .draw_series(DashedLineSeries::new(pts, 6, 4, c.stroke_width(1)))?
                .label(s.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 6, y), (x + 10, y), (x + 16, y)],
                        c.stroke_width(1),
                    )
                });
        }
        if !panel.lines.is_empty() || !panel.dashed.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .label_font(("sans-serif", 13))
                .draw()?;
        }
    }
    if !data.modes.is_empty() {
        let m = data.modes.len() as f64;
        let mut chart = ChartBuilder::on(&band_area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, 0.0..m)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_y_axis()
            .x_desc("time (s)")
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()?;
        for (k, band) in data.modes.iter().enumerate() {
            let y0 = m - 1.0 - k as f64;
            let c = COLOURS[k % COLOURS.len()];
            // shade each run of active samples, from its first sample to the next sample
            let mut start: Option<usize> = None;
            for i in 0..=band.active.len() {
                let on = i < band.active.len() && band.active[i];
                match (on, start) {
                    (true, None) => start = Some(i),
                    (false, Some(s)) => {
                        let end = data.time[i.min(data.time.len() - 1)];
                        chart.draw_series(std::iter::once(Rectangle::new(
                            [(data.time[s], y0 + 0.15), (end, y0 + 0.85)],
                            c.mix(0.45).filled(),
                        )))?;
                        start = None;
                    }
                    _ => {}
                }
            }
            chart.draw_series(std::iter::once(Text::new(
                band.name.clone(),
                (t0, y0 + 0.5),
                ("sans-serif", 13).into_font().color(&BLACK),
            )))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Synthetic run: a step response with its reference, rates, currents, voltages, two modes.
    pub(crate) fn synthetic() -> PlotData {
        let time: Vec<f64> = (0..=500).map(|k| k as f64 * 0.004).collect();
        let resp = |t: f64, a: f64| {
            if t < 0.1 {
                0.0
            } else {
                a * (1.0 - (-(t - 0.1) / 0.08).exp() * (12.0 * (t - 0.1)).cos())
            }
        };
        let series = |name: &str, f: &dyn Fn(f64) -> f64| Series {
            name: name.into(),
            values: time.iter().map(|&t| f(t)).collect(),
        };
        PlotData {
            title: "gimbal_step: synthetic data".into(),
            panels: vec![
                Panel {
                    title: "Load angles".into(),
                    y_label: "angle (deg)".into(),
                    lines: vec![
                        series("alpha", &|t| resp(t, 10.0)),
                        series("beta", &|t| resp(t, -5.0)),
                    ],
                    dashed: vec![
                        series("ref alpha", &|t| if t < 0.1 { 0.0 } else { 10.0 }),
                        series("ref beta", &|t| if t < 0.1 { 0.0 } else { -5.0 }),
                    ],
                },
                Panel {
                    title: "Rates".into(),
                    y_label: "rate (deg/s)".into(),
                    lines: vec![series("alpha_dot", &|t| {
                        (resp(t + 1e-4, 10.0) - resp(t, 10.0)) / 1e-4
                    })],
                    dashed: vec![],
                },
                Panel {
                    title: "Motor currents".into(),
                    y_label: "current (A)".into(),
                    lines: vec![series("i_R1", &|t| {
                        (2.5 * (-(t - 0.1).abs() / 0.05).exp()).min(2.0)
                    })],
                    dashed: vec![],
                },
                Panel {
                    title: "Motor voltages".into(),
                    y_label: "voltage (V)".into(),
                    lines: vec![series("u_R1", &|t| {
                        if (0.1..0.2).contains(&t) {
                            24.0
                        } else {
                            3.0 * (-t).exp()
                        }
                    })],
                    dashed: vec![],
                },
            ],
            modes: vec![
                ModeBand {
                    name: "alpha_m stuck".into(),
                    active: time.iter().map(|&t| !(0.1..=1.4).contains(&t)).collect(),
                },
                ModeBand {
                    name: "R1 current limited".into(),
                    active: time.iter().map(|&t| (0.1..0.16).contains(&t)).collect(),
                },
                ModeBand {
                    name: "gear1 contact".into(),
                    active: time
                        .iter()
                        .map(|&t| t > 0.12 && ((t * 7.0) as i64) % 2 == 0)
                        .collect(),
                },
            ],
            time,
        }
    }

    #[test]
    fn plots_render_to_svg_and_png() {
        let dir = std::env::var_os("EOMGEN_PLOT_DIR").map(std::path::PathBuf::from);
        let tmp = tempfile::tempdir().unwrap();
        let dir = dir.unwrap_or_else(|| tmp.path().to_path_buf());
        let data = synthetic();
        let svg = dir.join("synthetic.svg");
        plot_run(&svg, &data).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.starts_with("<svg")
                && text.contains("angle (deg)")
                && text.contains("R1 current limited")
        );
        let png = dir.join("synthetic.png");
        plot_run(&png, &data).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let bad = Series {
            name: "short".into(),
            values: vec![0.0],
        };
        let mut broken = data.clone();
        broken.panels[0].lines.push(bad);
        assert!(
            plot_run(&dir.join("x.svg"), &broken)
                .unwrap_err()
                .to_string()
                .contains("series short has 1 values")
        );
        assert!(plot_run(&dir.join("x.pdf"), &data).is_err());
    }
}
