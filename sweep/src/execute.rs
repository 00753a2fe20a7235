//! Running the samples of a sweep on a rayon pool: each sample's scenario is built from the sweep
//! file, run by a [`Simulator`] with a [`MetricSink`] taking its rows, and turned into a [`Row`].
//!
//! A sample's row depends only on the sweep file and its index (its draws have their own random
//! streams, and a run is deterministic), so the table is the same whatever the number of threads
//! and the order of completion. A blow-up is one row with status `blow-up`; the sweep goes on.
//! The stop flag (Ctrl-C) makes every worker stop at its next output row; the samples stopped
//! that way are left out of the result (they were not done) and run again by `--resume`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use eomgen_runtime::Scenario;
use eomgen_runtime::simulation::{RunFailure, RunReport, SinkError};
use rayon::prelude::*;

use crate::metrics::{MetricLayout, MetricSink};
use crate::spec::Sweep;
use crate::table::{Row, Status};

/// Receives a run's output rows; an error stops the run.
pub trait RowSink {
    fn row(&mut self, row: &[f64]) -> Result<(), SinkError>;
}

/// Why a scenario could not be set up on a backend (the root crate's run set-up errors).
pub type SetupError = Box<dyn std::error::Error + Send + Sync>;

/// Why a run did not complete.
#[derive(Debug)]
pub enum RunError {
    /// The scenario could not be set up on a backend: nothing ran.
    Setup(SetupError),
    /// The run stopped (an integration failure, or the sink stopped it).
    Stopped(Box<RunFailure>),
}

/// Runs scenarios: the root crate wires the backends of `J` and `f` and the simulation loop.
pub trait Simulator: Sync {
    /// The output columns, tracked axes and state components of `scenario`, set up without
    /// running (also the check that it can be set up).
    fn describe(&self, scenario: &Scenario) -> Result<Description, SetupError>;

    /// Runs `scenario`, handing every output row to `sink`.
    fn run(&self, scenario: &Scenario, sink: &mut dyn RowSink) -> Result<RunReport, RunError>;
}

/// What a scenario's runs output.
#[derive(Clone, Debug, PartialEq)]
pub struct Description {
    pub columns: Vec<String>,
    pub axes: Vec<String>,
    pub states: Vec<String>,
}

/// A metric sink that also watches the stop flag.
struct StoppableSink<'a, 'l> {
    metrics: MetricSink<'l>,
    stop: &'a AtomicBool,
}

/// The message of a run stopped by the stop flag.
const STOPPED: &str = "stopped by the user";

impl RowSink for StoppableSink<'_, '_> {
    fn row(&mut self, row: &[f64]) -> Result<(), SinkError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(STOPPED.into());
        }
        self.metrics.row(row);
        Ok(())
    }
}

/// Runs sample `index`; `None` when the stop flag stopped it.
pub fn run_sample(
    sweep: &Sweep,
    layout: &MetricLayout,
    simulator: &dyn Simulator,
    index: u64,
    stop: &AtomicBool,
) -> Option<Row> {
    let started = Instant::now();
    let values = sweep.sample(index);
    let row = |status: Status, metrics: Vec<Option<f64>>| Row {
        index,
        values: values.clone(),
        status,
        metrics,
        wall_time: started.elapsed().as_secs_f64(),
    };
    let nulls = vec![None; layout.names.len()];
    let scenario = match sweep.scenario(index, &values) {
        Ok(s) => s,
        Err(e) => return Some(row(Status::Error(e.reason), nulls)),
    };
    let mut sink = StoppableSink {
        metrics: layout.sink(),
        stop,
    };
    match simulator.run(&scenario, &mut sink) {
        Ok(report) => {
            let metrics = sink.metrics.finish(&report).into_iter().map(Some).collect();
            Some(row(Status::Ok, metrics))
        }
        Err(_) if stop.load(Ordering::Relaxed) => None,
        Err(RunError::Setup(e)) => Some(row(Status::Error(e.to_string()), nulls)),
        Err(RunError::Stopped(f)) => Some(row(
            Status::BlowUp {
                time: f.time,
                cause: f.cause.clone(),
            },
            nulls,
        )),
    }
}

/// Runs the samples `indices` on `jobs` threads; `done(row)` is called as each finishes (from
/// the worker thread). Returns the rows in the order of `indices`, without the samples stopped by
/// `stop`.
pub fn run_samples(
    sweep: &Sweep,
    layout: &MetricLayout,
    simulator: &dyn Simulator,
    indices: &[u64],
    jobs: usize,
    stop: &AtomicBool,
    done: &(dyn Fn(&Row) + Sync),
) -> Result<Vec<Row>, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
    let rows: Vec<Option<Row>> = pool.install(|| {
        indices
            .par_iter()
            // one sample per task: runs are long and their lengths differ (blow-ups)
            .with_max_len(1)
            .map(|&i| {
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
                let row = run_sample(sweep, layout, simulator, i, stop)?;
                done(&row);
                Some(row)
            })
            .collect()
    });
    Ok(rows.into_iter().flatten().collect())
}

/// A sweep checked and ready to run: its metric columns and its table layout.
pub struct Prepared {
    pub metrics: MetricLayout,
    pub table: crate::table::TableLayout,
}

/// Checks every sample before any run, on `jobs` threads: its scenario builds (the overrides
/// validated as a set) and sets up on a backend, with the same output columns as sample 0. The
/// first refused sample (lowest index) is the error: it names the sample, the field and the
/// drawn value.
pub fn prepare(
    sweep: &Sweep,
    simulator: &dyn Simulator,
    jobs: usize,
) -> Result<Prepared, crate::SweepError> {
    let file = sweep.source.display().to_string();
    let (prepared, first) = layout_of_first_sample(sweep, simulator)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| crate::SweepError::new(&file, "--jobs", &jobs.to_string(), e.to_string()))?;
    let check = |i: u64| -> Result<(), crate::SweepError> {
        if describe_sample(sweep, simulator, i)?.columns == first.columns {
            return Ok(());
        }
        Err(sweep.sample_error(
            i,
            &sweep.sample(i),
            "its scenario has other output columns than sample 0's: a sweep varies numbers, not the structure of the outputs",
        ))
    };
    // every sample is checked; the refused one of lowest index is reported
    let refused = pool.install(|| {
        (1..sweep.total_samples())
            .into_par_iter()
            .filter_map(|i| check(i).err().map(|e| (i, e)))
            .min_by_key(|(i, _)| *i)
    });
    match refused {
        Some((_, e)) => Err(e),
        None => Ok(prepared),
    }
}

/// The table layout from sample 0 alone, without checking the others: for a worker running a
/// part of a sweep whose every sample was checked by [`prepare`] elsewhere (the Ray engine's
/// tasks). A sample of that part that does not build is then an `error` row, not a refusal.
pub fn prepare_from_first_sample(
    sweep: &Sweep,
    simulator: &dyn Simulator,
) -> Result<Prepared, crate::SweepError> {
    Ok(layout_of_first_sample(sweep, simulator)?.0)
}

/// Sample `index`'s scenario, built and described (set up, not run).
fn describe_sample(
    sweep: &Sweep,
    simulator: &dyn Simulator,
    index: u64,
) -> Result<Description, crate::SweepError> {
    let values = sweep.sample(index);
    let scenario = sweep.scenario(index, &values)?;
    simulator
        .describe(&scenario)
        .map_err(|e| sweep.sample_error(index, &values, &e.to_string()))
}

/// The metric and table layouts of sample 0's outputs, and its description.
fn layout_of_first_sample(
    sweep: &Sweep,
    simulator: &dyn Simulator,
) -> Result<(Prepared, Description), crate::SweepError> {
    let first = describe_sample(sweep, simulator, 0)?;
    let metrics = MetricLayout::new(
        &sweep.metrics,
        &first.columns,
        &first.axes,
        &first.states,
        &sweep.source.display().to_string(),
    )?;
    let table = crate::table::TableLayout {
        fields: sweep.fields.iter().map(|(p, _)| p.clone()).collect(),
        metrics: metrics.names.clone(),
        sweep_sha256: sweep.sha256.clone(),
        samples: sweep.total_samples(),
    };
    Ok((Prepared { metrics, table }, first))
}
