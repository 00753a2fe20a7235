//! Sweep files (`docs/sweep-format.md`): the scenario, the varied fields with their
//! distributions or grid axes, the number of samples, the seed and the metrics kept.
//!
//! Parsing is serde on raw structs that mirror the file (`deny_unknown_fields`), the error path
//! from `serde_path_to_error`; then `resolve` checks every number and builds the
//! [`Sweep`]. Every refusal is a [`SweepError`] naming file, field, value and reason.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use eomgen_runtime::scenario::Override;
use serde::Deserialize;

use crate::SweepError;
use crate::distribution::{Distribution, GridAxis, MIN_TRUNCATED_MASS};

/// Largest number of samples a sweep may have (rows are kept in memory until written).
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Largest sweep file read, bytes.
const MAX_FILE_BYTES: u64 = 1 << 20;

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    scenario: String,
    #[serde(default)]
    description: String,
    samples: Option<u64>,
    seed: u64,
    #[serde(default)]
    set: BTreeMap<String, toml::Value>,
    #[serde(default)]
    vary: BTreeMap<String, RawField>,
    #[serde(default)]
    metrics: RawMetrics,
    #[serde(default)]
    plot: RawPlot,
}

/// One varied field: a distribution (`kind`) and its numbers.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
enum RawField {
    Uniform {
        low: f64,
        high: f64,
    },
    Normal {
        mean: f64,
        std: f64,
    },
    TruncatedNormal {
        mean: f64,
        std: f64,
        low: f64,
        high: f64,
    },
    Lognormal {
        median: f64,
        sigma: f64,
    },
    Values {
        values: Vec<f64>,
    },
    Grid(RawGrid),
}

/// A grid axis: listed values, or `count` evenly spaced values from `start` to `stop`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    values: Option<Vec<f64>>,
    start: Option<f64>,
    stop: Option<f64>,
    count: Option<u64>,
}

/// `[metrics]`: which metric groups each row keeps.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMetrics {
    #[serde(default = "yes")]
    tracking: bool,
    #[serde(default = "yes")]
    max_current: bool,
    #[serde(default = "yes")]
    current_limited_time: bool,
    #[serde(default = "yes")]
    mode_switches: bool,
    #[serde(default = "yes")]
    max_backlash: bool,
    #[serde(default)]
    final_state: bool,
    #[serde(default)]
    columns: Vec<RawColumnMetric>,
}

impl Default for RawMetrics {
    fn default() -> Self {
        RawMetrics {
            tracking: true,
            max_current: true,
            current_limited_time: true,
            mode_switches: true,
            max_backlash: true,
            final_state: false,
            columns: Vec::new(),
        }
    }
}

fn yes() -> bool {
    true
}

/// `[[metrics.columns]]`: statistics of one output column.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawColumnMetric {
    column: String,
    stats: Vec<ColumnStat>,
}

/// `[plot]`: the metric the scatter plots show against each varied field.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlot {
    metric: Option<String>,
}

/// A statistic of one output column over the rows of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnStat {
    Min,
    Max,
    Rms,
    Final,
}

impl ColumnStat {
    pub fn name(self) -> &'static str {
        match self {
            ColumnStat::Min => "min",
            ColumnStat::Max => "max",
            ColumnStat::Rms => "rms",
            ColumnStat::Final => "final",
        }
    }
}

/// The metric groups kept per run (`[metrics]`).
#[derive(Clone, Debug, PartialEq)]
pub struct MetricChoice {
    pub tracking: bool,
    pub max_current: bool,
    pub current_limited_time: bool,
    pub mode_switches: bool,
    pub max_backlash: bool,
    pub final_state: bool,
    /// `(column, statistics)` in file order.
    pub columns: Vec<(String, Vec<ColumnStat>)>,
}

/// One varied field: its dotted path and how its values are chosen.
#[derive(Clone, Debug, PartialEq)]
pub enum Varied {
    Random(Distribution),
    Grid(GridAxis),
}

/// A checked sweep file.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The sweep file as given.
    pub source: PathBuf,
    /// The scenario file, resolved against the sweep file's folder.
    pub scenario: PathBuf,
    pub description: String,
    /// Random draws per grid point (the whole sweep when there is no grid axis).
    pub samples_per_point: u64,
    pub seed: u64,
    /// `[set]`: overrides applied to every sample (before the varied fields), sorted by path.
    pub fixed: Vec<Override>,
    /// `(path, how)`, sorted by path (the column order of the table).
    pub fields: Vec<(String, Varied)>,
    pub metrics: MetricChoice,
    /// The metric of the scatter plots, if chosen.
    pub plot_metric: Option<String>,
    /// SHA-256 of the sweep file's text: `--resume` refuses a table written by another file.
    pub sha256: String,
}

impl Sweep {
    /// Reads and checks a sweep file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Sweep, SweepError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let unreadable = |reason: String| SweepError::new(&file, "(file)", "-", reason);
        let meta = std::fs::metadata(path).map_err(|e| unreadable(format!("cannot read: {e}")))?;
        if meta.is_dir() {
            return Err(unreadable("is a folder, not a sweep file".into()));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(unreadable(format!(
                "{} bytes: larger than the {MAX_FILE_BYTES} bytes a sweep file may have",
                meta.len()
            )));
        }
        let text =
            std::fs::read_to_string(path).map_err(|e| unreadable(format!("cannot read: {e}")))?;
        Sweep::from_toml_str(&text, path)
    }

    /// Parses and checks sweep text; `path` names it in messages and anchors the scenario path.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Sweep, SweepError> {
        let file = path.display().to_string();
        let deserializer = toml::Deserializer::parse(text)
            .map_err(|e| SweepError::new(&file, "(syntax)", "-", one_line(&e.to_string())))?;
        let raw: RawSweep = serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let field = e.path().to_string();
            let field = if field == "." { "(file)".into() } else { field };
            SweepError::new(&file, &field, "-", one_line(&e.into_inner().to_string()))
        })?;
        let sha256 = eomgen_runtime::model::sha256_hex(text.as_bytes());
        resolve(raw, path, sha256)
    }

    /// Number of grid points (1 without grid axes).
    pub fn grid_points(&self) -> u64 {
        self.fields
            .iter()
            .map(|(_, v)| match v {
                Varied::Grid(g) => g.values.len() as u64,
                Varied::Random(_) => 1,
            })
            .product()
    }

    /// Number of samples: grid points × draws per point.
    pub fn total_samples(&self) -> u64 {
        self.grid_points() * self.samples_per_point
    }
}

/// A toml or serde message on one line (they quote the offending line with line breaks).
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

fn resolve(raw: RawSweep, path: &Path, sha256: String) -> Result<Sweep, SweepError> {
    let file = path.display().to_string();
    let scenario = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
        .join(&raw.scenario);
    if !scenario.is_file() {
        return Err(SweepError::new(
            &file,
            "scenario",
            &format!("{:?}", raw.scenario),
            format!(
                "no scenario file {} (the path is relative to the sweep file's folder)",
                scenario.display()
            ),
        ));
    }
    let mut fixed = Vec::new();
    for (name, value) in raw.set {
        let o = Override::parse(&name, value)
            .map_err(|e| SweepError::new(&file, &format!("set.{name:?}"), &e.value, e.reason))?;
        fixed.push(o);
    }
    let mut fields = Vec::new();
    for (name, field) in raw.vary {
        if let Err(e) = Override::parse(&name, toml::Value::Float(0.0)) {
            return Err(SweepError::new(
                &file,
                &format!("vary.{name:?}"),
                "-",
                e.reason,
            ));
        }
        if fixed.iter().any(|o| o.path == name) {
            return Err(SweepError::new(
                &file,
                &format!("vary.{name:?}"),
                "-",
                "this path is also in [set]: a field is either set or varied",
            ));
        }
        let at = format!("vary.{name:?}");
        if name.trim().is_empty() {
            return Err(SweepError::new(&file, &at, "-", "an empty field path"));
        }
        let varied = resolve_field(field).map_err(|(sub, value, reason)| {
            SweepError::new(&file, &format!("{at}.{sub}"), &value, reason)
        })?;
        fields.push((name, varied));
    }
    let has_grid = fields.iter().any(|(_, v)| matches!(v, Varied::Grid(_)));
    let samples_per_point = match (raw.samples, has_grid) {
        (Some(n), _) => n,
        (None, true) => 1,
        (None, false) => {
            return Err(SweepError::new(
                &file,
                "samples",
                "-",
                "missing: the number of samples (optional only when there are grid axes: then 1 per grid point)",
            ));
        }
    };
    let sweep = Sweep {
        source: path.to_path_buf(),
        scenario,
        description: raw.description,
        samples_per_point,
        seed: raw.seed,
        fixed,
        fields,
        metrics: resolve_metrics(raw.metrics, &file)?,
        plot_metric: raw.plot.metric,
        sha256,
    };
    check_sizes(&sweep, &file)?;
    Ok(sweep)
}

/// The sample count: at least 1 and at most [`MAX_SAMPLES`].
fn check_sizes(sweep: &Sweep, file: &str) -> Result<(), SweepError> {
    if sweep.samples_per_point == 0 {
        return Err(SweepError::new(
            file,
            "samples",
            "0",
            "a sweep needs at least one sample",
        ));
    }
    let total = sweep
        .fields
        .iter()
        .filter_map(|(_, v)| match v {
            Varied::Grid(g) => Some(g.values.len() as u64),
            Varied::Random(_) => None,
        })
        .try_fold(sweep.samples_per_point, |acc, n| acc.checked_mul(n));
    match total {
        Some(n) if n <= MAX_SAMPLES => Ok(()),
        _ => Err(SweepError::new(
            file,
            "samples",
            &sweep.samples_per_point.to_string(),
            format!(
                "samples × grid points exceeds {MAX_SAMPLES} samples (the table is kept in memory)"
            ),
        )),
    }
}

/// `(sub-field, value, reason)` of a refused field.
type FieldError = (String, String, String);

fn field_error(sub: &str, value: impl ToString, reason: impl Into<String>) -> FieldError {
    (sub.into(), value.to_string(), reason.into())
}

fn resolve_field(raw: RawField) -> Result<Varied, FieldError> {
    let finite = |name: &str, x: f64| {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(field_error(name, x, "must be a finite number"))
        }
    };
    let positive = |name: &str, x: f64| {
        finite(name, x)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(field_error(name, x, "must be > 0"))
        }
    };
    let ordered = |low: f64, high: f64| {
        if low < high {
            Ok(())
        } else {
            Err(field_error(
                "high",
                high,
                format!("must be greater than low ({low})"),
            ))
        }
    };
    let d = match raw {
        RawField::Uniform { low, high } => {
            finite("low", low)?;
            finite("high", high)?;
            ordered(low, high)?;
            Distribution::Uniform { low, high }
        }
        RawField::Normal { mean, std } => Distribution::Normal {
            mean: finite("mean", mean)?,
            std: positive("std", std)?,
        },
        RawField::TruncatedNormal {
            mean,
            std,
            low,
            high,
        } => {
            finite("mean", mean)?;
            positive("std", std)?;
            finite("low", low)?;
            finite("high", high)?;
            ordered(low, high)?;
            let mass = Distribution::normal_mass(mean, std, low, high);
            if mass < MIN_TRUNCATED_MASS {
                return Err(field_error(
                    "low",
                    low,
                    format!(
                        "[{low}, {high}] holds a probability of {mass:.3e} under Normal({mean}, {std}): below {MIN_TRUNCATED_MASS}, almost no draw would fall inside"
                    ),
                ));
            }
            Distribution::TruncatedNormal {
                mean,
                std,
                low,
                high,
            }
        }
        RawField::Lognormal { median, sigma } => Distribution::LogNormal {
            median: positive("median", median)?,
            sigma: positive("sigma", sigma)?,
        },
        RawField::Values { values } => Distribution::Values(listed(values)?),
        RawField::Grid(g) => return Ok(Varied::Grid(resolve_grid(g)?)),
    };
    Ok(Varied::Random(d))
}

/// A non-empty list of finite numbers.
fn listed(values: Vec<f64>) -> Result<Vec<f64>, FieldError> {
    if values.is_empty() {
        return Err(field_error("values", "[]", "needs at least one value"));
    }
    if let Some((k, x)) = values.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(field_error(
            &format!("values[{k}]"),
            x,
            "must be a finite number",
        ));
    }
    Ok(values)
}

fn resolve_grid(g: RawGrid) -> Result<GridAxis, FieldError> {
    match (g.values, g.start, g.stop, g.count) {
        (Some(values), None, None, None) => Ok(GridAxis {
            values: listed(values)?,
        }),
        (None, Some(start), Some(stop), Some(count)) => {
            if !start.is_finite() {
                return Err(field_error("start", start, "must be a finite number"));
            }
            if !stop.is_finite() {
                return Err(field_error("stop", stop, "must be a finite number"));
            }
            if !(1..=MAX_SAMPLES).contains(&count) || (count == 1 && start != stop) {
                return Err(field_error(
                    "count",
                    count,
                    format!(
                        "must be 2 to {MAX_SAMPLES} (or 1 with start = stop): the number of values from start to stop"
                    ),
                ));
            }
            Ok(GridAxis::evenly_spaced(start, stop, count as usize))
        }
        _ => Err(field_error(
            "kind",
            "\"grid\"",
            "a grid axis has either `values = [...]` or all of `start`, `stop` and `count`",
        )),
    }
}

fn resolve_metrics(raw: RawMetrics, file: &str) -> Result<MetricChoice, SweepError> {
    let mut columns = Vec::new();
    for (k, c) in raw.columns.into_iter().enumerate() {
        let at = format!("metrics.columns[{k}]");
        if c.column.trim().is_empty() {
            return Err(SweepError::new(
                file,
                &format!("{at}.column"),
                "\"\"",
                "an empty column name",
            ));
        }
        if c.stats.is_empty() {
            return Err(SweepError::new(
                file,
                &format!("{at}.stats"),
                "[]",
                "name at least one of \"min\", \"max\", \"rms\", \"final\"",
            ));
        }
        columns.push((c.column, c.stats));
    }
    Ok(MetricChoice {
        tracking: raw.tracking,
        max_current: raw.max_current,
        current_limited_time: raw.current_limited_time,
        mode_switches: raw.mode_switches,
        max_backlash: raw.max_backlash,
        final_state: raw.final_state,
        columns,
    })
}
