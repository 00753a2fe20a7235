//! Per-run metrics: which the table has ([`MetricLayout`], from the sweep's `[metrics]` and the
//! scenario's output columns) and their values, accumulated row by row as the run streams its
//! output ([`MetricSink`]) and completed from the run's report.
//!
//! From the rows: max |i| per motor (`i_M`), the time each motor is current-limited
//! (`saturated_M` ≠ 0, rectangle rule: a row's flag holds until the next row), max |θ_b| per gear
//! (`theta_b_G`), and min / max / RMS / final of any named column (RMS over the rows, equally
//! weighted). From the report (the same numbers `eomgen simulate` prints and writes in its
//! summary): the tracking RMS and max per controlled axis, the mode switches, the final state.

use eomgen_runtime::simulation::RunReport;

use crate::SweepError;
use crate::spec::{ColumnStat, MetricChoice};

/// Where a metric's value comes from.
#[derive(Clone, Debug, PartialEq)]
enum Source {
    /// max |column|.
    MaxAbs(usize),
    /// Time with column ≠ 0 (s).
    TimeNonZero(usize),
    /// A statistic of a column.
    Column(usize, ColumnStat),
    TrackingRms(String),
    TrackingMax(String),
    SwitchesTotal,
    SwitchesStuck,
    SwitchesCurrentLimit,
    SwitchesContact,
    FinalState(String),
}

/// The metric columns of a sweep's table, in order, and how each is computed.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricLayout {
    /// Metric names (table columns), e.g. `tracking_rms_alpha_rad`.
    pub names: Vec<String>,
    sources: Vec<Source>,
    /// The output columns of the run the layout was made for.
    columns: Vec<String>,
}

impl MetricLayout {
    /// The metrics `choice` asks for on a run with output `columns`, tracked axes `axes` and
    /// state components `states`. An unknown column in `[[metrics.columns]]` is refused.
    pub fn new(
        choice: &MetricChoice,
        columns: &[String],
        axes: &[String],
        states: &[String],
        file: &str,
    ) -> Result<MetricLayout, SweepError> {
        let mut layout = MetricLayout {
            names: Vec::new(),
            sources: Vec::new(),
            columns: columns.to_vec(),
        };
        let find = |name: &str| columns.iter().position(|c| c == name);
        let suffixed = |prefix: &str| -> Vec<(usize, String)> {
            columns
                .iter()
                .enumerate()
                .filter_map(|(j, c)| c.strip_prefix(prefix).map(|n| (j, n.to_string())))
                .collect()
        };
        if choice.tracking {
            for axis in axes {
                layout.push(
                    format!("tracking_rms_{axis}_rad"),
                    Source::TrackingRms(axis.clone()),
                );
                layout.push(
                    format!("tracking_max_{axis}_rad"),
                    Source::TrackingMax(axis.clone()),
                );
            }
        }
        let motors: Vec<(usize, String)> = suffixed("saturated_");
        if choice.max_current {
            for (_, m) in &motors {
                if let Some(j) = find(&format!("i_{m}")) {
                    layout.push(format!("max_abs_i_{m}_A"), Source::MaxAbs(j));
                }
            }
        }
        if choice.current_limited_time {
            for (j, m) in &motors {
                layout.push(format!("current_limited_{m}_s"), Source::TimeNonZero(*j));
            }
        }
        if choice.mode_switches {
            layout.push("mode_switches".into(), Source::SwitchesTotal);
            layout.push("stuck_switches".into(), Source::SwitchesStuck);
            layout.push(
                "current_limit_switches".into(),
                Source::SwitchesCurrentLimit,
            );
            layout.push("contact_switches".into(), Source::SwitchesContact);
        }
        if choice.max_backlash {
            for (j, g) in suffixed("theta_b_") {
                layout.push(format!("max_abs_theta_b_{g}_rad"), Source::MaxAbs(j));
            }
        }
        if choice.final_state {
            for s in states {
                layout.push(format!("final_{s}"), Source::FinalState(s.clone()));
            }
        }
        for (k, (column, stats)) in choice.columns.iter().enumerate() {
            let j = find(column).ok_or_else(|| {
                SweepError::new(
                    file,
                    &format!("metrics.columns[{k}].column"),
                    &format!("{column:?}"),
                    format!(
                        "the scenario has no output column of this name (columns: {})",
                        columns.join(", ")
                    ),
                )
            })?;
            for &s in stats {
                layout.push(format!("{column}_{}", s.name()), Source::Column(j, s));
            }
        }
        Ok(layout)
    }

    fn push(&mut self, name: String, source: Source) {
        self.names.push(name);
        self.sources.push(source);
    }

    /// Whether a run's output columns are those the layout was made for.
    pub fn fits(&self, columns: &[String]) -> bool {
        self.columns == columns
    }

    /// A fresh accumulator for one run.
    pub fn sink(&self) -> MetricSink<'_> {
        MetricSink {
            layout: self,
            accumulators: vec![Accumulator::default(); self.columns.len()],
            rows: 0,
        }
    }
}

/// Running statistics of one column.
#[derive(Clone, Copy, Debug)]
struct Accumulator {
    min: f64,
    max: f64,
    max_abs: f64,
    sum_squares: f64,
    last: f64,
    /// Time with a non-zero value (rectangle rule up to the latest row).
    time_non_zero: f64,
}

impl Default for Accumulator {
    fn default() -> Self {
        Accumulator {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            max_abs: 0.0,
            sum_squares: 0.0,
            last: 0.0,
            time_non_zero: 0.0,
        }
    }
}

/// The metrics of one run, accumulated row by row (column 0 is the time).
pub struct MetricSink<'l> {
    layout: &'l MetricLayout,
    accumulators: Vec<Accumulator>,
    rows: u64,
}

impl MetricSink<'_> {
    /// Takes one output row (one value per column of the layout).
    pub fn row(&mut self, row: &[f64]) {
        let dt = if self.rows == 0 {
            0.0
        } else {
            row[0] - self.accumulators[0].last
        };
        for (a, &x) in self.accumulators.iter_mut().zip(row) {
            if self.rows > 0 && a.last != 0.0 {
                a.time_non_zero += dt;
            }
            a.min = a.min.min(x);
            a.max = a.max.max(x);
            a.max_abs = a.max_abs.max(x.abs());
            a.sum_squares += x * x;
            a.last = x;
        }
        self.rows += 1;
    }

    /// The metric values of the finished run whose report is `report`, in layout order.
    pub fn finish(&self, report: &RunReport) -> Vec<f64> {
        let tracking = |axis: &str| report.tracking.iter().find(|t| t.name == axis);
        let rows = self.rows.max(1) as f64;
        self.layout
            .sources
            .iter()
            .map(|s| match s {
                Source::MaxAbs(j) => self.accumulators[*j].max_abs,
                Source::TimeNonZero(j) => self.accumulators[*j].time_non_zero,
                Source::Column(j, stat) => {
                    let a = &self.accumulators[*j];
                    match stat {
                        ColumnStat::Min => a.min,
                        ColumnStat::Max => a.max,
                        ColumnStat::Rms => (a.sum_squares / rows).sqrt(),
                        ColumnStat::Final => a.last,
                    }
                }
                Source::TrackingRms(axis) => tracking(axis).map_or(f64::NAN, |t| t.rms),
                Source::TrackingMax(axis) => tracking(axis).map_or(f64::NAN, |t| t.max_abs),
                Source::SwitchesTotal => report.stats.mode_switches as f64,
                Source::SwitchesStuck => report.switches.stuck as f64,
                Source::SwitchesCurrentLimit => report.switches.current_limit as f64,
                Source::SwitchesContact => report.switches.contact as f64,
                Source::FinalState(name) => report
                    .final_state
                    .iter()
                    .find(|(n, _)| n == name)
                    .map_or(f64::NAN, |(_, v)| *v),
            })
            .collect()
    }
}
