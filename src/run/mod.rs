//! Running a scenario: the one implementation behind `eomgen simulate` and the Python package's
//! `Scenario.run` (and the sweep). [`ScenarioRun::new`] checks everything that can be checked
//! before any work (the backend, the simulation's start-up checks); [`ScenarioRun::execute`]
//! runs it, handing every row to a sink, and returns the report (or the failure of a blow-up);
//! [`ScenarioRun::summary`] and [`plot_data`] give the JSON summary and the figure.

mod plot_panels;
mod summary;

use eomgen_runtime::drivetrain::StepWarning;
use eomgen_runtime::scenario::Backend;
use eomgen_runtime::simulation::{RunFailure, RunReport, Simulation, SinkError};
use eomgen_runtime::{Dynamics, Scenario};
use serde_json::Value;

use crate::backend::{SimulationBackend, simulation_backend};

pub use plot_panels::{GearLayout, PLOT_POINTS, PlotLayout, PlotRows, plot_data};
pub use summary::{OutputNames, summary};

/// Bad input found before any work started (the CLI's exit status 2).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RunInputError(pub String);

/// Shortens `scenario` to `duration` s (`--duration`; `name` is the option's name in messages):
/// a finite number > 0, not longer than the scenario's duration, not shorter than one step.
pub fn shorten(scenario: &mut Scenario, duration: f64, name: &str) -> Result<(), RunInputError> {
    let d = duration;
    if !(d.is_finite() && d > 0.0) {
        return Err(RunInputError(format!(
            "{name} {d}: must be a finite number > 0 (s)"
        )));
    }
    if d > scenario.duration {
        return Err(RunInputError(format!(
            "{name} {d}: longer than the scenario's duration ({} s); {name} only shortens a run (tables are checked against the scenario's)",
            scenario.duration
        )));
    }
    if d < scenario.integrator.step {
        return Err(RunInputError(format!(
            "{name} {d}: shorter than one integration step ({} s)",
            scenario.integrator.step
        )));
    }
    scenario.duration = d;
    Ok(())
}

/// The warnings of a completed run whose step broke a step-size rule along the way (not only at
/// start-up): one line per broken rule, as `eomgen simulate` prints them (`source`: the scenario).
pub fn step_rule_break_warnings(report: &RunReport, source: &str) -> Vec<String> {
    let Some((t, warnings)) = &report.first_step_rule_break else {
        return Vec::new();
    };
    warnings
        .iter()
        .map(|w| {
            format!(
                "eomgen: warning: {source}: along the run ({} control periods), first at t = {t} s: {w}",
                report.step_rule_breaks
            )
        })
        .collect()
}

/// A scenario ready to run: its backend chosen and its simulation set up.
pub struct ScenarioRun {
    scenario: Scenario,
    simulation: Simulation<Box<dyn Dynamics>>,
    backend: String,
    notice: Option<String>,
}

/// A run that completed.
pub struct RunOutput {
    pub report: RunReport,
    /// The rows kept for the plot ([`PlotRows`]), when asked for.
    pub plot_rows: Option<Vec<f64>>,
}

/// A run that blew up: the failure (time, state, cause, the report so far) and the rows kept
/// for the plot until then.
pub struct RunFailed {
    pub failure: RunFailure,
    pub plot_rows: Option<Vec<f64>>,
}

impl ScenarioRun {
    /// Chooses the backend (`requested`, the scenario's `backend` or an override) and sets up
    /// the simulation; errors are bad input (the CLI's exit 2).
    pub fn new(scenario: Scenario, requested: Backend) -> Result<ScenarioRun, RunInputError> {
        let SimulationBackend {
            dynamics,
            name,
            notice,
        } = simulation_backend(&scenario, requested).map_err(|e| RunInputError(e.to_string()))?;
        let simulation = Simulation::new(&scenario, dynamics)
            .map_err(|e| RunInputError(format!("{}: {e}", scenario.source.display())))?;
        Ok(ScenarioRun {
            scenario,
            simulation,
            backend: name,
            notice,
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The CSV's column names (one value per column in every row).
    pub fn columns(&self) -> &[String] {
        self.simulation.columns()
    }

    /// The names of the state components (`alpha`, `alpha_dot`, `i_R1`, `theta_b_gear1`, …).
    pub fn state_names(&self) -> &[String] {
        self.simulation.state_names()
    }

    /// `generated (fixed)`, `generated (parametric)` or `newton-euler`.
    pub fn backend_name(&self) -> &str {
        &self.backend
    }

    /// One line for stderr when `auto` fell back to Newton-Euler.
    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    /// The start-up warnings of the step (docs/scenario-format.md).
    pub fn step_warnings(&self) -> &[StepWarning] {
        self.simulation.step_warnings()
    }

    /// About how many rows the run writes (sets the plot's stride, [`PlotRows::new`]).
    pub fn expected_rows(&self) -> u64 {
        self.simulation.expected_rows()
    }

    /// What the plot needs besides the rows.
    pub fn plot_layout(&self) -> PlotLayout {
        PlotLayout::of(&self.scenario, &self.simulation)
    }

    /// Runs the scenario: `sink(row)` receives every row (an error from it stops the run),
    /// `progress(t)` the simulated time once per control period; `keep_plot`: keep the rows of
    /// the plot.
    pub fn execute<S, P>(
        &mut self,
        mut sink: S,
        progress: P,
        keep_plot: bool,
    ) -> Result<RunOutput, Box<RunFailed>>
    where
        S: FnMut(&[f64]) -> Result<(), SinkError>,
        P: FnMut(f64),
    {
        let width = self.columns().len();
        let mut plot = keep_plot.then(|| PlotRows::new(width, self.simulation.expected_rows()));
        let result = self.simulation.run(
            |row| {
                sink(row)?;
                if let Some(p) = plot.as_mut() {
                    p.push(row);
                }
                Ok(())
            },
            progress,
        );
        let plot_rows = plot.map(PlotRows::finish);
        match result {
            Ok(report) => Ok(RunOutput { report, plot_rows }),
            Err(failure) => Err(Box::new(RunFailed { failure, plot_rows })),
        }
    }

    /// The JSON summary of `report` (and `failure`, for a blown-up run).
    pub fn summary(
        &self,
        report: &RunReport,
        outputs: &OutputNames,
        failure: Option<&RunFailure>,
    ) -> Value {
        summary(
            &self.scenario,
            &self.simulation,
            report,
            &self.backend,
            outputs,
            failure,
        )
    }
}
