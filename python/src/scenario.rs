//! `eomgen.Scenario` and `eomgen.Run`: a scenario file run through
//! `eomgen::run::ScenarioRun`, the same calls as `eomgen simulate`; the rows kept in memory as a
//! 2-D float64 array holding the CSV's numbers.

use std::path::PathBuf;

use eomgen::linearize::{Failure, Request, linearize_scenario};
use eomgen::output::{Progress, plot_run};
use eomgen::run::{
    OutputNames, PlotLayout, PlotRows, ScenarioRun, plot_data, shorten, step_rule_break_warnings,
};
use eomgen::runtime::Scenario as RuntimeScenario;
use eomgen::runtime::scenario::Backend;
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::exceptions::{PyKeyError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::errors::{guarded, input_error, raise, value_error};
use crate::model::Model;
use crate::overrides::load_scenario;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Run>()
}

/// A scenario file (docs/scenario-format.md), loaded, overridden and checked.
#[pyclass(module = "eomgen", frozen)]
pub struct Scenario {
    scenario: RuntimeScenario,
}

/// The rows and results of a run (complete, or up to a blow-up).
#[pyclass(module = "eomgen", frozen)]
pub struct Run {
    columns: Vec<String>,
    rows: usize,
    /// The data as a read-only (rows, columns) float64 ndarray.
    data: Py<PyAny>,
    summary: String,
    layout: PlotLayout,
    expected_rows: u64,
}

/// What a run gives back from outside the GIL.
struct Finished {
    columns: Vec<String>,
    data: Vec<f64>,
    summary: serde_json::Value,
    layout: PlotLayout,
    expected_rows: u64,
    messages: Vec<String>,
    failure: Option<Blowup>,
}

/// `(time, cause, state, message)` of a blow-up.
type Blowup = (f64, String, Vec<(String, f64)>, String);

#[pymethods]
impl Scenario {
    /// Loads and checks a scenario file, with `overrides` (dotted field path → value, the paths
    /// of the CLI's `--set`, docs/scenario-format.md "Overrides") applied and validated as a set.
    /// Raises `eomgen.InputError` for a bad file, path or value.
    #[staticmethod]
    #[pyo3(signature = (path, overrides = None))]
    fn load(
        py: Python<'_>,
        path: PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Scenario> {
        guarded(py, || {
            let scenario = load_scenario(py, &path, overrides)?;
            Ok(Scenario { scenario })
        })
    }

    /// The scenario file as given.
    #[getter]
    fn path(&self) -> String {
        self.scenario.source.display().to_string()
    }

    #[getter]
    fn description(&self) -> &str {
        &self.scenario.description
    }

    /// Simulated time, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.scenario.duration
    }

    /// The scenario's model, with the scenario's parameter and drivetrain values applied.
    #[getter]
    fn model(&self) -> Model {
        Model {
            model: self.scenario.model.clone(),
        }
    }

    /// Runs the scenario (the GIL released) and returns the `Run`. `progress`: the CLI's progress
    /// bar on a terminal; `backend`: "auto", "generated" or "newton-euler" instead of the
    /// scenario's; `duration` (s): a shorter run. Raises `eomgen.SimulationError` (carrying the
    /// partial run) on a blow-up; start-up notices and step warnings are Python warnings.
    #[pyo3(signature = (progress = false, backend = None, duration = None))]
    fn run(
        &self,
        py: Python<'_>,
        progress: bool,
        backend: Option<&str>,
        duration: Option<f64>,
    ) -> PyResult<Run> {
        guarded(py, || {
            let mut scenario = self.scenario.clone();
            let file = scenario.source.display().to_string();
            if let Some(d) = duration {
                shorten(&mut scenario, d, "duration")
                    .map_err(|e| input_error(py, &file, "duration", &d.to_string(), &e.0))?;
            }
            let requested = match backend {
                None => scenario.backend,
                Some("auto") => Backend::Auto,
                Some("generated") => Backend::Generated,
                Some("newton-euler") => Backend::NewtonEuler,
                Some(other) => {
                    return Err(value_error(format!(
                        "backend {other:?}: unknown (expected auto, generated, newton-euler)"
                    )));
                }
            };
            let finished = py
                .detach(|| run_outside_gil(scenario, requested, progress))
                .map_err(|reason| input_error(py, &file, "(run set-up)", "-", &reason))?;
            finish(py, finished)
        })
    }

    /// The plant's linear model (docs/linearize.md) as the text of the plant.json document that
    /// `eomgen linearize` writes (the GIL released): `eomgen.linearize` turns it into numpy
    /// arrays. Raises `eomgen.InputError` for what the CLI refuses with exit status 2 (`field`:
    /// `at`, `inputs`, `outputs`, `backend`, …), `RuntimeError` for a failed run or solve.
    #[pyo3(signature = (at = None, equilibrium = false, inputs = None, outputs = None, backend = None))]
    fn _linearize(
        &self,
        py: Python<'_>,
        at: Option<f64>,
        equilibrium: bool,
        inputs: Option<Vec<String>>,
        outputs: Option<Vec<String>>,
        backend: Option<&str>,
    ) -> PyResult<(String, Option<String>)> {
        guarded(py, || {
            let file = self.scenario.source.display().to_string();
            let backend = match backend {
                None => None,
                Some("auto") => Some(Backend::Auto),
                Some("generated") => Some(Backend::Generated),
                Some("newton-euler") => Some(Backend::NewtonEuler),
                Some(other) => {
                    return Err(value_error(format!(
                        "backend {other:?}: unknown (expected auto, generated, newton-euler)"
                    )));
                }
            };
            let request = Request {
                at,
                equilibrium,
                inputs: inputs.unwrap_or_default(),
                outputs: outputs.unwrap_or_default(),
                backend,
            };
            let scenario = &self.scenario;
            let result = py.detach(|| {
                linearize_scenario(scenario, &request).map(|found| {
                    (
                        found.plant_json(&file, scenario, None).to_string(),
                        found.notice,
                    )
                })
            });
            match result {
                Ok(done) => Ok(done),
                Err(Failure::Input { field, message }) => {
                    Err(input_error(py, &file, &field, "-", &message))
                }
                Err(Failure::Failed(message)) => Err(PyRuntimeError::new_err(message)),
            }
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "eomgen.Scenario({:?}, {} s)",
            self.path(),
            self.scenario.duration
        )
    }
}

/// Sets up and runs `scenario`: every row kept (the CSV's numbers: −0 as 0, as the CSV prints it).
fn run_outside_gil(
    scenario: RuntimeScenario,
    requested: Backend,
    progress: bool,
) -> Result<Finished, String> {
    let mut run = ScenarioRun::new(scenario, requested).map_err(|e| e.0)?;
    let mut messages: Vec<String> = run.notice().map(|n| n.to_string()).into_iter().collect();
    let source = run.scenario().source.display().to_string();
    messages.extend(
        run.step_warnings()
            .iter()
            .map(|w| format!("eomgen: warning: {source}: {w}")),
    );
    let columns = run.columns().to_vec();
    let mut data: Vec<f64> = Vec::with_capacity(columns.len() * run.expected_rows() as usize);
    let mut bar = progress.then(|| Progress::new(run.scenario().duration));
    let result = run.execute(
        |row| {
            data.extend(row.iter().map(|&x| if x == 0.0 { 0.0 } else { x }));
            Ok(())
        },
        |t| {
            if let Some(b) = bar.as_mut() {
                b.update(t)
            }
        },
        false,
    );
    if let Some(b) = bar {
        b.finish();
    }
    let names = OutputNames::default();
    let (summary, failure) = match &result {
        Ok(output) => {
            messages.extend(step_rule_break_warnings(&output.report, &source));
            (run.summary(&output.report, &names, None), None)
        }
        Err(failed) => {
            let f = &failed.failure;
            let message = format!("{source}: {f}");
            (
                run.summary(&f.report, &names, Some(f)),
                Some((f.time, f.cause.clone(), f.state.clone(), message)),
            )
        }
    };
    Ok(Finished {
        columns,
        data,
        summary,
        layout: run.plot_layout(),
        expected_rows: run.expected_rows(),
        messages,
        failure,
    })
}

/// The `Run` of `finished`, or `SimulationError` carrying it for a blow-up.
fn finish(py: Python<'_>, finished: Finished) -> PyResult<Run> {
    let warn = py.import("warnings")?;
    for message in &finished.messages {
        warn.call_method1("warn", (message,))?;
    }
    let width = finished.columns.len();
    let rows = finished.data.len() / width.max(1);
    let array = Array2::from_shape_vec((rows, width), finished.data)
        .map_err(|e| value_error(format!("internal: {e}")))?
        .into_pyarray(py);
    array.call_method1("setflags", (false,))?;
    let run = Run {
        columns: finished.columns,
        rows,
        data: array.into_any().unbind(),
        summary: finished.summary.to_string(),
        layout: finished.layout,
        expected_rows: finished.expected_rows,
    };
    match finished.failure {
        None => Ok(run),
        Some((time, cause, state, message)) => {
            let state_dict = PyDict::new(py);
            for (name, value) in state {
                state_dict.set_item(name, value)?;
            }
            let run = Py::new(py, run)?;
            let args = PyTuple::new(
                py,
                [
                    message.into_pyobject(py)?.into_any(),
                    time.into_pyobject(py)?.into_any(),
                    cause.into_pyobject(py)?.into_any(),
                    state_dict.into_any(),
                    run.into_bound(py).into_any(),
                ],
            )?;
            Err(raise(py, "SimulationError", args))
        }
    }
}

#[pymethods]
impl Run {
    /// The CSV's column names, in order (`t` first).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.columns.clone()
    }

    /// Every row as a read-only (rows, columns) float64 array: the numbers of the CSV.
    #[getter]
    fn data(&self, py: Python<'_>) -> Py<PyAny> {
        self.data.clone_ref(py)
    }

    /// The time of each row, s (the column `t`).
    #[getter]
    fn time(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.column(py, "t")
    }

    /// One column by name (a read-only view of `data`); KeyError for an unknown name.
    fn column(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        let j = self.columns.iter().position(|c| c == name).ok_or_else(|| {
            PyKeyError::new_err(format!(
                "column {name:?}: not a column of this run (see Run.columns)"
            ))
        })?;
        let data = self.data.bind(py);
        let slice = pyo3::types::PySlice::full(py);
        Ok(data.get_item((slice, j))?.unbind())
    }

    /// The JSON summary of the run (as `eomgen simulate` writes it; output files `None`).
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(py
            .import("json")?
            .call_method1("loads", (&self.summary,))?
            .unbind())
    }

    /// The logged mode switches: dicts `{"t": s, "column": name, "to": new value}`.
    #[getter]
    fn switch_log(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        Ok(self.summary(py)?.bind(py).get_item("switch_log")?.unbind())
    }

    /// Number of rows.
    fn __len__(&self) -> usize {
        self.rows
    }

    /// The data as a pandas DataFrame (one column per CSV column); needs pandas installed.
    fn to_pandas(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let pandas = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "Run.to_pandas needs pandas (pip install pandas): {e}"
            ))
        })?;
        let keywords = PyDict::new(py);
        keywords.set_item("columns", self.columns.clone())?;
        Ok(pandas
            .call_method("DataFrame", (self.data.bind(py),), Some(&keywords))?
            .unbind())
    }

    /// Writes the CLI's figure of the run to `path` (.png or .svg).
    fn plot(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        guarded(py, || {
            let ext = path
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            if ext != "png" && ext != "svg" {
                return Err(value_error(format!(
                    "{}: unknown plot format {ext:?}: use .png or .svg",
                    path.display()
                )));
            }
            let array: numpy::PyReadonlyArray2<f64> = self.data.bind(py).extract()?;
            let data = array.as_slice()?;
            let width = self.columns.len();
            py.detach(|| {
                let mut kept = PlotRows::new(width, self.expected_rows);
                for row in data.chunks_exact(width) {
                    kept.push(row);
                }
                plot_run(&path, &plot_data(&self.layout, &kept.finish())).map_err(|e| e.to_string())
            })
            .map_err(pyo3::exceptions::PyOSError::new_err)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "eomgen.Run({} rows, {} columns)",
            self.rows,
            self.columns.len()
        )
    }
}
