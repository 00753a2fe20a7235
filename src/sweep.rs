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
    Description, MetricLayout, Prepared, RowSink, RunError, SetupError, Simulator, prepare,
    prepare_from_first_sample,
};

pub use eomgen_sweep::{Row, Status, Sweep, SweepError};

pub use crate::output::OutputPathError;
use crate::output::{Format, OutputError, OutputPlan, Slot, StagedFile, plot_sweep_into};
use crate::run::ScenarioRun;

/// Runs a sample's scenario as `eomgen simulate` does ([`ScenarioRun`]: the scenario's backend,
/// no progress, nothing kept but what the sink takes).
pub struct ScenarioSimulator;

impl Simulator for ScenarioSimulator {
    fn describe(&self, scenario: &Scenario) -> Result<Description, SetupError> {
        let run = ScenarioRun::new(scenario.clone(), scenario.backend)?;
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
            .map_err(|e| RunError::Setup(e.into()))?;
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
        let [parquet_name, csv_name, _, _] = names;
        if let Some(p) = &self.parquet
            && extension(p) != "parquet"
        {
            return Err(OutputPathError::new(
                parquet_name,
                p,
                format!(
                    "the table is written as Apache Parquet: name it .parquet ({csv_name} writes CSV)"
                ),
            ));
        }
        self.plan(sweep, names).map(|_| ())
    }

    /// The output plan: the table, its CSV and the plot, checked against each other and the
    /// sweep's inputs (the sweep file, its scenario, the scenario's model); the slots of the
    /// planned outputs in that order.
    fn plan(
        &self,
        sweep: &Sweep,
        names: [&str; 4],
    ) -> Result<(OutputPlan, [Option<Slot>; 3]), OutputPathError> {
        let mut plan = OutputPlan::new();
        plan.input("sweep file", &sweep.source);
        plan.input("scenario file", &sweep.scenario);
        // the scenario, its model and tables (a scenario that does not load is refused later)
        if let Ok(scenario) = Scenario::from_file(&sweep.scenario) {
            plan.scenario_inputs(&scenario);
        }
        let mut slots = [None; 3];
        let outputs = [&self.parquet, &self.csv, &self.plot];
        let formats = [Format::ANY, Format::ANY, Format::PLOT];
        for (k, path) in outputs.into_iter().enumerate() {
            if let Some(path) = path {
                slots[k] = Some(plan.output(names[k], path, formats[k])?);
            }
        }
        Ok((plan, slots))
    }

    /// Checks the plot's metric against the metrics of the checked sweep (`option`: how the
    /// caller spells the plot-metric option).
    pub fn check_plot_metric(
        &self,
        runner: &SweepRunner,
        option: &str,
    ) -> Result<(), SweepOutputError> {
        self.chosen_plot_metric(runner, option).map(|_| ())
    }

    /// The scatter plots' metric: given, the file's `[plot] metric`, or the first metric.
    fn chosen_plot_metric(
        &self,
        runner: &SweepRunner,
        option: &str,
    ) -> Result<Option<String>, SweepOutputError> {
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
        if let Some(m) = &chosen
            && !origin.is_empty()
            && !metrics.contains(m)
        {
            return Err(SweepOutputError::UnknownPlotMetric {
                origin,
                metric: m.clone(),
                metrics: metrics.clone(),
            });
        }
        Ok(chosen)
    }

    /// Writes `rows` (sorted by index) to every output, checked again (as
    /// [`Outputs::check_paths`]), each through a temporary file, all renamed at the end.
    pub fn write(&self, runner: &SweepRunner, rows: &[Row]) -> Result<(), SweepOutputError> {
        let table = &runner.table;
        let (plan, [parquet, csv, plot]) =
            self.plan(&runner.sweep, ["parquet", "csv", "plot", ""])?;
        let metric = self.chosen_plot_metric(runner, "plot metric")?;
        let staging = plan.start()?;
        if let Some(slot) = parquet {
            write_with(staging.file(slot), |w| table.write_parquet(rows, w))?;
        }
        if let Some(slot) = csv {
            write_with(staging.file(slot), |w| table.write_csv(rows, w))?;
        }
        if let Some(slot) = plot {
            let title = runner.sweep.source.display().to_string();
            plot_sweep_into(staging.file(slot), &title, table, rows, metric.as_deref())?;
        }
        Ok(staging.commit()?)
    }
}

/// Why a sweep's outputs cannot be written (or its plot drawn).
#[derive(Debug, thiserror::Error)]
pub enum SweepOutputError {
    /// The plot's metric, as `origin` gives it, is none of the sweep's metrics.
    #[error("{origin} = {metric:?}: not a metric of this sweep (metrics: {})", .metrics.join(", "))]
    UnknownPlotMetric {
        origin: String,
        metric: String,
        metrics: Vec<String>,
    },
    #[error(transparent)]
    Path(#[from] OutputPathError),
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Writing the table into `file` failed.
    #[error("{file}: {cause}")]
    Table {
        file: String,
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Writes a staged file with `write`, flushed; the error names the file.
fn write_with<E: Into<Box<dyn std::error::Error + Send + Sync>>>(
    file: &StagedFile,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<(), E>,
) -> Result<(), SweepOutputError> {
    let mut w = file.writer()?;
    let failed = |cause: Box<dyn std::error::Error + Send + Sync>| SweepOutputError::Table {
        file: file.path().display().to_string(),
        cause,
    };
    write(&mut w).map_err(|e| failed(e.into()))?;
    std::io::Write::flush(&mut w).map_err(|e| failed(e.into()))
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}
