//! Running a sweep (`docs/sweep-format.md`): the one implementation behind `eomgen sweep` and the
//! Python package's `eomgen.sweep.run` (threads, or chunks of samples as Ray tasks).
//!
//! [`SweepRunner::load`] reads the sweep file and checks its samples (all of them, or sample 0
//! only for a worker running a part of a sweep checked elsewhere); [`SweepRunner::run_samples`]
//! runs the samples of any set of indices on a rayon pool and returns their rows in the order
//! given — the unit of work of a Ray task; [`Outputs`] checks the output paths before any run
//! and writes the table (Parquet, CSV) and the summary plot. A sample's row depends only on the
//! sweep file and its index, so the rows of a part run anywhere equal those of the whole sweep.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use eomgen_runtime::Scenario;
use eomgen_runtime::simulation::RunReport;
use eomgen_sweep::table::TableLayout;
use eomgen_sweep::{
    Description, MetricLayout, Prepared, RowSink, RunError, Simulator, prepare,
    prepare_from_first_sample,
};

pub use eomgen_sweep::{Row, Status, Sweep, SweepError};

use crate::output::{AtomicFile, plot_sweep};
use crate::run::ScenarioRun;

/// Runs a sample's scenario as `eomgen simulate` does ([`ScenarioRun`]: the scenario's backend,
/// no progress, nothing kept but what the sink takes).
pub struct ScenarioSimulator;

impl Simulator for ScenarioSimulator {
    fn describe(&self, scenario: &Scenario) -> Result<Description, String> {
        let run = ScenarioRun::new(scenario.clone(), scenario.backend).map_err(|e| e.0)?;
        let columns = run.columns().to_vec();
        let axes = columns
            .iter()
            .filter_map(|c| c.strip_prefix("ref_").map(String::from))
            .collect();
        Ok(Description {
            columns,
            axes,
            states: run.state_names().to_vec(),
        })
    }

    fn run(&self, scenario: &Scenario, sink: &mut dyn RowSink) -> Result<RunReport, RunError> {
        let mut run = ScenarioRun::new(scenario.clone(), scenario.backend)
            .map_err(|e| RunError::Setup(e.0))?;
        match run.execute(|row| sink.row(row), |_| {}, false) {
            Ok(output) => Ok(output.report),
            Err(failed) => Err(RunError::Stopped(Box::new(failed.failure))),
        }
    }
}

/// How much of a sweep [`SweepRunner::load`] checks before returning.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// Every sample's scenario built and set up, on this many threads (the CLI, a driver).
    EverySample { jobs: usize },
    /// Sample 0 only (it gives the table's columns): a worker running a part of a sweep whose
    /// samples were all checked by its driver.
    FirstSample,
}

/// A sweep file read and checked, ready to run any of its samples.
pub struct SweepRunner {
    sweep: Sweep,
    metrics: MetricLayout,
    table: TableLayout,
}

/// Why [`SweepRunner::run_samples`] could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepRunError {
    #[error("sample {index}: not a sample of this sweep (it has {samples}: 0 … {})", samples.saturating_sub(1))]
    NoSuchSample { index: u64, samples: u64 },
    #[error("sample {index} given twice")]
    Repeated { index: u64 },
    #[error("cannot start the worker threads: {0}")]
    Threads(String),
}

impl SweepRunner {
    /// Reads the sweep file at `path` and checks it (`check`). Errors name the file, the field
    /// (the sample index for a refused sample), the value and the reason (the CLI's exit 2).
    pub fn load(path: &Path, check: Check) -> Result<SweepRunner, SweepError> {
        SweepRunner::new(Sweep::from_file(path)?, check)
    }

    /// Checks the sweep read from its file (`check`), as [`SweepRunner::load`].
    pub fn new(sweep: Sweep, check: Check) -> Result<SweepRunner, SweepError> {
        let Prepared { metrics, table } = match check {
            Check::EverySample { jobs } => prepare(&sweep, &ScenarioSimulator, jobs)?,
            Check::FirstSample => prepare_from_first_sample(&sweep, &ScenarioSimulator)?,
        };
        Ok(SweepRunner {
            sweep,
            metrics,
            table,
        })
    }

    pub fn sweep(&self) -> &Sweep {
        &self.sweep
    }

    /// The table's columns and identity (the sweep file's hash, the number of samples).
    pub fn table(&self) -> &TableLayout {
        &self.table
    }

    /// Runs the samples `indices` (each at most once, all below the sweep's size) on `jobs`
    /// threads; `done(row)` is called as each finishes (from its worker thread). Returns their
    /// rows in the order of `indices`, without the samples that `stop` stopped (Ctrl-C).
    pub fn run_samples(
        &self,
        indices: &[u64],
        jobs: usize,
        stop: &AtomicBool,
        done: &(dyn Fn(&Row) + Sync),
    ) -> Result<Vec<Row>, SweepRunError> {
        let samples = self.table.samples;
        let mut seen = std::collections::HashSet::with_capacity(indices.len());
        for &index in indices {
            if index >= samples {
                return Err(SweepRunError::NoSuchSample { index, samples });
            }
            if !seen.insert(index) {
                return Err(SweepRunError::Repeated { index });
            }
        }
        eomgen_sweep::run_samples(
            &self.sweep,
            &self.metrics,
            &ScenarioSimulator,
            indices,
            jobs,
            stop,
            done,
        )
        .map_err(|e| SweepRunError::Threads(e.to_string()))
    }
}

/// A refused output: the option (as the caller spells it), the path given, the reason.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{option} {path}: {reason}")]
pub struct OutputPathError {
    pub option: String,
    pub path: String,
    pub reason: String,
}

impl OutputPathError {
    fn new(option: &str, path: &Path, reason: impl Into<String>) -> OutputPathError {
        OutputPathError {
            option: option.into(),
            path: path.display().to_string(),
            reason: reason.into(),
        }
    }
}

/// The files a sweep writes: the table as Parquet, and optionally as CSV and the summary plot.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub parquet: Option<PathBuf>,
    pub csv: Option<PathBuf>,
    pub plot: Option<PathBuf>,
    /// The metric of the plot's scatters: given (`--plot-metric`), else the sweep file's
    /// `[plot] metric`, else the first metric.
    pub plot_metric: Option<String>,
}

impl Outputs {
    /// Checks the output paths before any run (and before the samples are checked):
    /// extensions, distinct files, existing folders, no input file overwritten. The error is a
    /// sentence naming the option (`names`: how the caller spells the parquet, csv, plot and
    /// plot-metric options).
    pub fn check_paths(&self, sweep: &Sweep, names: [&str; 4]) -> Result<(), OutputPathError> {
        let [parquet_name, csv_name, plot_name, _] = names;
        if let Some(p) = &self.parquet {
            if extension(p) != "parquet" {
                return Err(OutputPathError::new(
                    parquet_name,
                    p,
                    format!(
                        "the table is written as Apache Parquet: name it .parquet ({csv_name} writes CSV)"
                    ),
                ));
            }
        }
        if let Some(p) = &self.plot {
            if !matches!(extension(p).as_str(), "png" | "svg") {
                return Err(OutputPathError::new(
                    plot_name,
                    p,
                    format!("unknown plot format {:?}: use .png or .svg", extension(p)),
                ));
            }
        }
        let named: Vec<(&str, &Path)> = [
            (parquet_name, &self.parquet),
            (csv_name, &self.csv),
            (plot_name, &self.plot),
        ]
        .into_iter()
        .filter_map(|(flag, p)| p.as_deref().map(|p| (flag, p)))
        .collect();
        check_paths(&named, &[&sweep.source, &sweep.scenario])
    }

    /// Checks the plot's metric against the metrics of the checked sweep (`option`: how the
    /// caller spells the plot-metric option).
    pub fn check_plot_metric(&self, runner: &SweepRunner, option: &str) -> Result<(), String> {
        self.chosen_plot_metric(runner, option).map(|_| ())
    }

    /// The scatter plots' metric: given, the file's `[plot] metric`, or the first metric.
    fn chosen_plot_metric(
        &self,
        runner: &SweepRunner,
        option: &str,
    ) -> Result<Option<String>, String> {
        let sweep = &runner.sweep;
        let metrics = &runner.table.metrics;
        let (chosen, origin) = match (&self.plot_metric, &sweep.plot_metric) {
            (Some(m), _) => (Some(m.clone()), option.to_string()),
            (None, Some(m)) => (
                Some(m.clone()),
                format!("{}: plot.metric", sweep.source.display()),
            ),
            (None, None) => (metrics.first().cloned(), String::new()),
        };
        if let Some(m) = &chosen {
            if !origin.is_empty() && !metrics.contains(m) {
                return Err(format!(
                    "{origin} = {m:?}: not a metric of this sweep (metrics: {})",
                    metrics.join(", ")
                ));
            }
        }
        Ok(chosen)
    }

    /// Writes `rows` (sorted by index) to every output, each through a temporary file renamed at
    /// the end.
    pub fn write(&self, runner: &SweepRunner, rows: &[Row]) -> Result<(), String> {
        let table = &runner.table;
        if let Some(path) = &self.parquet {
            let mut file = AtomicFile::create(path).map_err(|e| e.to_string())?;
            table
                .write_parquet(rows, &mut file)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            file.commit().map_err(|e| e.to_string())?;
        }
        if let Some(path) = &self.csv {
            let mut file = AtomicFile::create(path).map_err(|e| e.to_string())?;
            table
                .write_csv(rows, &mut file)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            file.commit().map_err(|e| e.to_string())?;
        }
        if let Some(path) = &self.plot {
            let metric = self.chosen_plot_metric(runner, "plot metric")?;
            let title = runner.sweep.source.display().to_string();
            plot_sweep(path, &title, table, rows, metric.as_deref()).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

/// Each named output path: distinct from the others, not an input, in an existing folder, not a
/// folder itself.
fn check_paths(named: &[(&str, &Path)], inputs: &[&PathBuf]) -> Result<(), OutputPathError> {
    for (i, &(flag, path)) in named.iter().enumerate() {
        let refuse = |reason: String| Err(OutputPathError::new(flag, path, reason));
        if let Some((other, _)) = named[..i].iter().find(|(_, q)| same_file(q, path)) {
            return refuse(format!("the same file as {other}"));
        }
        if inputs.iter().any(|q| same_file(q, path)) {
            return refuse("would overwrite an input file".into());
        }
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !dir.is_dir() {
            return refuse(format!("folder {} does not exist", dir.display()));
        }
        if path.is_dir() {
            return refuse("is a folder".into());
        }
    }
    Ok(())
}

/// Whether two paths name one file (by identity when both exist, else by spelling).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}
