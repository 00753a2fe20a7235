//! `eomgen.sweep.Sweep`: a sweep file (docs/sweep-format.md) read and checked through
//! `eomgen::sweep::SweepRunner`, the same calls as `eomgen sweep`; its samples run by index
//! (any set of them: the unit of a Ray task) into rows, and rows written as the CLI's table.
//!
//! A row crosses into Python as a plain tuple `(index, values, status, failure_time, message,
//! metrics, wall_time)` (lists of floats, `None` for the nulls of the table), so that Ray can
//! send it between processes as it is.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

use eomgen::output::SampleProgress;
use eomgen::sweep::{Check, Outputs, Row, Status, SweepError, SweepRunner};
use pyo3::exceptions::{PyIndexError, PyOSError};
use pyo3::prelude::*;

use crate::errors::{guarded, input_error, value_error};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Sweep>()
}

/// A row as Python sees it.
type PyRow = (
    u64,
    Vec<f64>,
    String,
    Option<f64>,
    Option<String>,
    Vec<Option<f64>>,
    f64,
);

/// How the options of `write` and `check_outputs` are named in errors.
const OPTIONS: [&str; 4] = ["output", "csv", "plot", "plot_metric"];

/// A sweep file, read and checked, ready to run any of its samples.
#[pyclass(module = "eomgen.sweep", frozen)]
pub struct Sweep {
    runner: SweepRunner,
}

fn sweep_error(py: Python<'_>, e: SweepError) -> PyErr {
    input_error(py, &e.file, &e.field, &e.value, &e.reason)
}

#[pymethods]
impl Sweep {
    /// Reads the sweep file at `path` and checks every sample's scenario (on `jobs` threads,
    /// default every core; the GIL released), as `eomgen sweep` does before any run;
    /// `check=False` checks sample 0 only (a worker running part of a sweep checked by its
    /// driver). Raises `eomgen.InputError` naming the file, the field (with the sample index),
    /// the drawn value and the reason.
    #[staticmethod]
    #[pyo3(signature = (path, check = true, jobs = None))]
    fn load(py: Python<'_>, path: PathBuf, check: bool, jobs: Option<usize>) -> PyResult<Sweep> {
        guarded(py, || {
            let jobs = threads(jobs)?;
            let check = if check {
                Check::EverySample { jobs }
            } else {
                Check::FirstSample
            };
            let runner = py
                .detach(|| SweepRunner::load(&path, check))
                .map_err(|e| sweep_error(py, e))?;
            Ok(Sweep { runner })
        })
    }

    /// The sweep file as given.
    #[getter]
    fn path(&self) -> String {
        self.runner.sweep().source.display().to_string()
    }

    /// SHA-256 of the sweep file's text (the table's `eomgen.sweep.sha256`).
    #[getter]
    fn sha256(&self) -> String {
        self.runner.table().sweep_sha256.clone()
    }

    /// Number of samples (indices 0 … samples − 1).
    #[getter]
    fn samples(&self) -> u64 {
        self.runner.table().samples
    }

    /// The varied fields' paths, in the table's order.
    #[getter]
    fn fields(&self) -> Vec<String> {
        self.runner.table().fields.clone()
    }

    /// The metric names, in the table's order.
    #[getter]
    fn metrics(&self) -> Vec<String> {
        self.runner.table().metrics.clone()
    }

    /// Every column of the table, in order (docs/sweep-format.md, "The results table").
    #[getter]
    fn columns(&self) -> Vec<String> {
        let schema = self.runner.table().schema();
        schema.fields().iter().map(|f| f.name().clone()).collect()
    }

    /// The drawn value of each varied field in sample `index` (in `fields` order).
    fn values(&self, index: u64) -> PyResult<Vec<f64>> {
        if index >= self.samples() {
            return Err(PyIndexError::new_err(format!(
                "sample {index}: the sweep has {} samples",
                self.samples()
            )));
        }
        Ok(self.runner.sweep().sample(index))
    }

    /// Runs the samples `indices` (each at most once) on `jobs` threads (default 1), the GIL
    /// released, and returns their rows in the order given: tuples `(index, values, status,
    /// failure_time, message, metrics, wall_time)`. `progress`: the CLI's progress bar (on a
    /// terminal). Ctrl-C stops the runs at their next output row and raises KeyboardInterrupt.
    #[pyo3(signature = (indices, jobs = 1, progress = false))]
    fn run_samples(
        &self,
        py: Python<'_>,
        indices: Vec<u64>,
        jobs: usize,
        progress: bool,
    ) -> PyResult<Vec<PyRow>> {
        guarded(py, || {
            if jobs == 0 {
                return Err(value_error("jobs 0: must be at least 1"));
            }
            let rows = run_interruptibly(py, &self.runner, &indices, jobs, progress)?;
            Ok(rows.into_iter().map(py_row).collect())
        })
    }

    /// Checks the outputs before any run, as `eomgen sweep` does: `.parquet`, `.csv`, `.png` or
    /// `.svg`, distinct, in existing folders, not an input file; a known `plot_metric`. Raises
    /// `eomgen.InputError` (field: the option's name).
    #[pyo3(signature = (output = None, csv = None, plot = None, plot_metric = None))]
    fn check_outputs(
        &self,
        py: Python<'_>,
        output: Option<PathBuf>,
        csv: Option<PathBuf>,
        plot: Option<PathBuf>,
        plot_metric: Option<String>,
    ) -> PyResult<()> {
        let outputs = Outputs {
            parquet: output,
            csv,
            plot,
            plot_metric,
        };
        self.check(py, &outputs)
    }

    /// Writes `rows` (every sample exactly once, in any order) as the CLI's table: Parquet to
    /// `output`, CSV to `csv`, the summary plot to `plot`; each file written whole or not at all.
    #[pyo3(signature = (rows, output = None, csv = None, plot = None, plot_metric = None))]
    fn write(
        &self,
        py: Python<'_>,
        rows: Vec<PyRow>,
        output: Option<PathBuf>,
        csv: Option<PathBuf>,
        plot: Option<PathBuf>,
        plot_metric: Option<String>,
    ) -> PyResult<()> {
        guarded(py, || {
            let outputs = Outputs {
                parquet: output,
                csv,
                plot,
                plot_metric,
            };
            self.check(py, &outputs)?;
            let rows = self.table_rows(rows)?;
            py.detach(|| outputs.write(&self.runner, &rows))
                .map_err(|e| PyOSError::new_err(e.to_string()))
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "eomgen.sweep.Sweep({:?}, {} samples)",
            self.path(),
            self.samples()
        )
    }
}

impl Sweep {
    fn check(&self, py: Python<'_>, outputs: &Outputs) -> PyResult<()> {
        outputs
            .check_paths(self.runner.sweep(), OPTIONS)
            .map_err(|e| input_error(py, &e.path, &e.option, &e.path, &e.reason))?;
        outputs
            .check_plot_metric(&self.runner, OPTIONS[3])
            .map_err(|reason| {
                let metric = outputs.plot_metric.as_deref().unwrap_or("-");
                input_error(py, &self.path(), "plot_metric", metric, &reason.to_string())
            })
    }

    /// The rows of Python tuples, checked against the table (every sample once, the widths of
    /// the fields and metrics, a known status), sorted by index.
    fn table_rows(&self, rows: Vec<PyRow>) -> PyResult<Vec<Row>> {
        let table = self.runner.table();
        let mut seen = vec![false; table.samples as usize];
        let mut out = Vec::with_capacity(rows.len());
        for (index, values, status, failure, message, metrics, wall_time) in rows {
            let slot = seen.get_mut(index as usize).ok_or_else(|| {
                value_error(format!(
                    "row of sample {index}: the sweep has {} samples",
                    table.samples
                ))
            })?;
            if std::mem::replace(slot, true) {
                return Err(value_error(format!("sample {index}: two rows")));
            }
            if values.len() != table.fields.len() || metrics.len() != table.metrics.len() {
                return Err(value_error(format!(
                    "row of sample {index}: {} values and {} metrics, the table has {} fields and {} metrics",
                    values.len(),
                    metrics.len(),
                    table.fields.len(),
                    table.metrics.len()
                )));
            }
            let status = match (status.as_str(), failure) {
                ("ok", _) => Status::Ok,
                ("blow-up", Some(time)) => Status::BlowUp {
                    time,
                    cause: message.unwrap_or_default(),
                },
                ("error", _) => Status::Error(message.unwrap_or_default()),
                (other, _) => {
                    return Err(value_error(format!(
                        "row of sample {index}: status {other:?} (expected ok, blow-up with a failure time, error)"
                    )));
                }
            };
            out.push(Row {
                index,
                values,
                status,
                metrics,
                wall_time,
            });
        }
        if let Some(missing) = seen.iter().position(|&s| !s) {
            return Err(value_error(format!(
                "no row of sample {missing}: a table has every sample of the sweep"
            )));
        }
        out.sort_by_key(|r| r.index);
        Ok(out)
    }
}

/// `jobs`, or every core.
fn threads(jobs: Option<usize>) -> PyResult<usize> {
    match jobs {
        Some(0) => Err(value_error("jobs 0: must be at least 1")),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)),
    }
}

fn py_row(r: Row) -> PyRow {
    let (name, failure, message) = match r.status {
        Status::Ok => ("ok", None, None),
        Status::BlowUp { time, cause } => ("blow-up", Some(time), Some(cause)),
        Status::Error(e) => ("error", None, Some(e)),
    };
    (
        r.index,
        r.values,
        name.to_string(),
        failure,
        message,
        r.metrics,
        r.wall_time,
    )
}

/// Runs `indices` on a thread of its own while this thread, holding the GIL only briefly every
/// 100 ms, checks for Ctrl-C: on KeyboardInterrupt the stop flag stops the runs at their next
/// output row, and the interrupt is raised once they have stopped.
fn run_interruptibly(
    py: Python<'_>,
    runner: &SweepRunner,
    indices: &[u64],
    jobs: usize,
    progress: bool,
) -> PyResult<Vec<Row>> {
    let stop = AtomicBool::new(false);
    let bar = progress.then(|| SampleProgress::new(indices.len() as u64));
    let (sender, mut receiver) = channel();
    std::thread::scope(|scope| {
        let (stop, bar) = (&stop, &bar);
        let worker = scope.spawn(move || {
            let done = |_: &Row| bar.iter().for_each(SampleProgress::advance);
            let result = runner.run_samples(indices, jobs, stop, &done);
            let _ = sender.send(());
            result
        });
        let mut interrupted = None;
        loop {
            let (back, finished) = py.detach(move || wait_for(receiver));
            receiver = back;
            if finished {
                break;
            }
            if let Err(e) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                interrupted = Some(e);
                py.detach(move || {
                    let _ = receiver.recv();
                });
                break;
            }
        }
        let result = worker
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        if let Some(b) = bar {
            b.finish();
        }
        match interrupted {
            Some(e) => Err(e),
            None => result.map_err(|e| value_error(e.to_string())),
        }
    })
}

/// Waits up to 100 ms for the worker's message; whether it has finished (or is gone).
fn wait_for(receiver: Receiver<()>) -> (Receiver<()>, bool) {
    let finished = !matches!(
        receiver.recv_timeout(Duration::from_millis(100)),
        Err(RecvTimeoutError::Timeout)
    );
    (receiver, finished)
}
