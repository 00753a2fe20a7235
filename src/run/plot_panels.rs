//! The figure of a run: panels and mode bands from the kept rows (`eomgen simulate`'s plot,
//! `Run.plot` of the Python package).

use eomgen_runtime::simulation::Simulation;
use eomgen_runtime::{Dynamics, Scenario};

use crate::output::{ModeBand, Panel, PlotData, Series};

/// What the figure needs of a scenario and its simulation besides the rows (plain data: kept by
/// the Python package's `Run` after the simulation is gone).
#[derive(Clone, Debug)]
pub struct PlotLayout {
    /// `scenario stem: description`.
    pub title: String,
    /// The CSV's columns.
    pub columns: Vec<String>,
    /// The generalized coordinates.
    pub coordinates: Vec<String>,
    /// The motors' names.
    pub motors: Vec<String>,
    /// The gears: rotor coordinate and name.
    pub gears: Vec<GearLayout>,
}

/// A gear of [`PlotLayout`].
#[derive(Clone, Debug)]
pub struct GearLayout {
    /// Index of the rotor's coordinate.
    pub rotor: usize,
    pub name: String,
}

impl PlotLayout {
    /// The layout of `scenario` run by `sim`.
    pub fn of<D: Dynamics>(scenario: &Scenario, sim: &Simulation<D>) -> PlotLayout {
        let system = sim.system();
        let drivetrain = system.drivetrain();
        let name = scenario
            .source
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let title = if scenario.description.is_empty() {
            name
        } else {
            format!("{name}: {}", scenario.description)
        };
        PlotLayout {
            title,
            columns: sim.columns().to_vec(),
            coordinates: system.coordinates().iter().map(|c| c.to_string()).collect(),
            motors: drivetrain.motors.iter().map(|m| m.name.clone()).collect(),
            gears: drivetrain
                .gears
                .iter()
                .map(|g| GearLayout {
                    rotor: g.rotor,
                    name: g.name.clone(),
                })
                .collect(),
        }
    }
}

/// Most rows kept for the plot (the CSV has them all).
pub const PLOT_POINTS: u64 = 4000;

/// The rows of a run kept for its plot: every `stride`-th row and the last one, at most about
/// [`PLOT_POINTS`].
pub struct PlotRows {
    stride: u64,
    index: u64,
    kept: Vec<f64>,
    last: Vec<f64>,
}

impl PlotRows {
    /// Keeps rows of `width` columns of a run of about `expected_rows` rows.
    pub fn new(width: usize, expected_rows: u64) -> PlotRows {
        PlotRows {
            stride: expected_rows.div_ceil(PLOT_POINTS).max(1),
            index: 0,
            kept: Vec::with_capacity(width * (PLOT_POINTS as usize + 2)),
            last: vec![0.0; width],
        }
    }

    /// Sees the next row of the run.
    pub fn push(&mut self, row: &[f64]) {
        if self.index.is_multiple_of(self.stride) {
            self.kept.extend_from_slice(row);
        }
        self.last.copy_from_slice(row);
        self.index += 1;
    }

    /// The kept rows, flat row-major, the last row of the run included.
    pub fn finish(mut self) -> Vec<f64> {
        if self.index > 0 && !(self.index - 1).is_multiple_of(self.stride) {
            self.kept.extend_from_slice(&self.last);
        }
        self.kept
    }
}

/// The panels of the plot: load angles with their references, tracking errors, rates, currents,
/// voltages, shaft and friction torques (when present), and the mode bands.
pub fn plot_data(layout: &PlotLayout, kept: &[f64]) -> PlotData {
    let columns = &layout.columns;
    let width = columns.len();
    let rows = kept.len() / width;
    let col = |name: &str| columns.iter().position(|c| c == name);
    let values = |j: usize, scale: f64| -> Vec<f64> {
        (0..rows).map(|r| kept[r * width + j] * scale).collect()
    };
    let series = |name: &str, scale: f64, label: &str| {
        col(name).map(|j| Series {
            name: label.to_string(),
            values: values(j, scale),
        })
    };
    let deg = 180.0 / std::f64::consts::PI;
    let coordinates = &layout.coordinates;
    // rotor angles are N times their loads: show the coordinates that are not a gear's rotor,
    // the controlled ones first so that each reference (dashed) takes its angle's colour
    let references: Vec<&str> = columns
        .iter()
        .filter_map(|c| c.strip_prefix("ref_"))
        .collect();
    let mut shown: Vec<&str> = references
        .iter()
        .copied()
        .filter(|r| coordinates.iter().any(|c| c == r))
        .collect();
    for (j, c) in coordinates.iter().enumerate() {
        if !layout.gears.iter().any(|g| g.rotor == j) && !shown.contains(&c.as_str()) {
            shown.push(c);
        }
    }
    let mut panels = Vec::new();
    let lines = |suffix: &str, scale: f64| -> Vec<Series> {
        shown
            .iter()
            .filter_map(|c| series(&format!("{c}{suffix}"), scale, &format!("{c}{suffix}")))
            .collect()
    };
    panels.push(Panel {
        title: if references.is_empty() {
            "Angles".into()
        } else {
            "Angles (dashed: references)".into()
        },
        y_label: "angle (deg)".into(),
        lines: lines("", deg),
        dashed: references
            .iter()
            .filter_map(|r| series(&format!("ref_{r}"), deg, &format!("ref {r}")))
            .collect(),
    });
    if !references.is_empty() {
        let errors: Vec<Series> = references
            .iter()
            .filter_map(|r| {
                let (jr, jq) = (col(&format!("ref_{r}"))?, col(r)?);
                Some(Series {
                    name: format!("{r} error"),
                    values: (0..rows)
                        .map(|k| (kept[k * width + jr] - kept[k * width + jq]) * deg)
                        .collect(),
                })
            })
            .collect();
        panels.push(Panel {
            title: "Tracking error r - q".into(),
            y_label: "error (deg)".into(),
            lines: errors,
            dashed: vec![],
        });
    }
    panels.push(Panel {
        title: "Rates".into(),
        y_label: "rate (deg/s)".into(),
        lines: lines("_dot", deg),
        dashed: vec![],
    });
    let per_motor = |prefix: &str| -> Vec<Series> {
        layout
            .motors
            .iter()
            .filter_map(|m| series(&format!("{prefix}_{m}"), 1.0, &format!("{prefix}_{m}")))
            .collect()
    };
    if !layout.motors.is_empty() {
        panels.push(Panel {
            title: "Motor currents".into(),
            y_label: "current (A)".into(),
            lines: per_motor("i"),
            dashed: vec![],
        });
        panels.push(Panel {
            title: "Applied motor voltages".into(),
            y_label: "voltage (V)".into(),
            lines: per_motor("u"),
            dashed: vec![],
        });
    }
    if !layout.gears.is_empty() {
        let lines = layout
            .gears
            .iter()
            .filter_map(|g| series(&format!("T_E_{}", g.name), 1.0, &format!("T_E_{}", g.name)))
            .collect();
        panels.push(Panel {
            title: "Gear shaft torques".into(),
            y_label: "torque (N m)".into(),
            lines,
            dashed: vec![],
        });
    }
    let dry: Vec<&String> = columns.iter().filter(|c| c.starts_with("T_as_")).collect();
    if !dry.is_empty() {
        let lines = dry.iter().filter_map(|c| series(c, 1.0, c)).collect();
        panels.push(Panel {
            title: "Dry friction torques".into(),
            y_label: "torque (N m)".into(),
            lines,
            dashed: vec![],
        });
    }
    let mut modes = Vec::new();
    for (j, c) in columns.iter().enumerate() {
        let label = if let Some(name) = c.strip_prefix("stuck_") {
            format!("{name} stuck")
        } else if let Some(name) = c.strip_prefix("saturated_") {
            format!("{name} current limited")
        } else if let Some(name) = c.strip_prefix("contact_") {
            // a gear without backlash (code 2) is always engaged: no band
            if (0..rows).all(|r| kept[r * width + j] == 2.0) {
                continue;
            }
            format!("{name} in contact")
        } else {
            continue;
        };
        modes.push(ModeBand {
            name: label,
            active: (0..rows).map(|r| kept[r * width + j] != 0.0).collect(),
        });
    }
    PlotData {
        title: layout.title.clone(),
        time: values(0, 1.0),
        panels,
        modes,
    }
}
