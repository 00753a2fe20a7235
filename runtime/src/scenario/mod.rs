//! Scenario files (`scenarios/*.toml`): what to simulate, how, and for how long.
//!
//! The format is documented in `docs/scenario-format.md`. [`Scenario::from_file`] reads the file,
//! loads the model it names (with the parameter and drivetrain overrides applied), reads every
//! table file, and checks everything before any work starts; every refusal is a
//! [`InputError`] `FILE: field = value: reason`.

mod overrides;
mod parse;
mod raw;
mod resolve_control;
mod resolve_profiles;
mod table;

use std::path::{Path, PathBuf};

use crate::control::{JointTorqueControl, ScenarioController};
use crate::drivetrain::AccelerationRoute;
use crate::integrate::{Method, SwitchingPolicy};
use crate::model::Model;
use crate::profiles::{BaseMotionProfiles, EndLoadProfiles, JointTorqueProfiles};

pub use crate::names::Backend;
pub use overrides::Override;
pub use parse::{MAX_DELAY, MAX_STEPS};
pub use table::{Table, read_table};

pub use crate::input::InputError;

/// `[integrator]`.
#[derive(Clone, Debug, PartialEq)]
pub struct IntegratorSettings {
    /// The method; for `dopri5`/`dop853` with the file's tolerances (defaults `rtol = 1e-6`,
    /// `atol = 1e-9`) and no bound on the step ([`IntegratorSettings::method`] sets it).
    pub method: Method,
    /// `h`, s: the fixed step; for `dopri5`/`dop853` the largest step (and the bound of the
    /// first one).
    pub step: f64,
    pub switching: SwitchingPolicy,
    /// How the evaluations get `q̈`: the direct forward dynamics where the backend has it
    /// (`auto`, the default), or always `J + f` and the solve (`mass-matrix`).
    pub accelerations: AccelerationRoute,
}

impl IntegratorSettings {
    /// The integrator of these settings; `dopri5`'s largest step is `max_step` (the simulator
    /// bounds it by the control period, docs/integrators.md).
    pub fn method(&self, max_step: f64) -> Method {
        let mut method = self.method.clone();
        if let Some(options) = method.adaptive_options_mut() {
            options.max_step = max_step;
        }
        method
    }
}

/// `[control]` timing: the zero-order hold of section 2.5.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlSettings {
    /// `Δt`, s: a whole number of integration steps (fixed-step methods).
    pub period: f64,
    /// Delay in periods (default 1): the voltage applied during `[t, t+Δt)` was computed at
    /// `t − delay·Δt`.
    pub delay: usize,
    /// Voltages (V, per motor) held before the first delayed output exists (default 0).
    pub initial_voltages: Vec<f64>,
}

/// `[initial]`: the state at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialState {
    /// `q(0)`, rad, model order (default 0).
    pub q: Vec<f64>,
    /// `q̇(0)`, rad/s (default 0).
    pub qd: Vec<f64>,
    /// Motor currents, A, model motor order (default 0).
    pub currents: Vec<f64>,
    /// Backlash angles `θ_b(0)`, rad, model gear order; `None`: the drivetrain's default
    /// `clip(θ_d(0), −η, η)`.
    pub backlash: Vec<Option<f64>>,
}

/// `[output]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputSettings {
    /// Write every k-th integration step (default 1); the first and last states are always written.
    pub decimation: usize,
    /// Rows at `t = k · interval` (s) under every method instead (fixed-step methods: a whole
    /// number of steps; the adaptive methods: by their dense output).
    pub interval: Option<f64>,
}

/// A parsed and validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The scenario file as given.
    pub source: PathBuf,
    pub description: String,
    /// The model file, resolved against the scenario's folder.
    pub model_path: PathBuf,
    /// The model with the scenario's parameter and drivetrain overrides applied.
    pub model: Model,
    pub backend: Backend,
    /// Simulated time, s (> 0).
    pub duration: f64,
    pub initial: InitialState,
    /// `[base_motion]`: the base angles and the position of point a in G.
    pub base_motion: BaseMotionProfiles,
    /// `[disturbances]`: external torques per joint, N m.
    pub disturbances: JointTorqueProfiles,
    /// `[end_loads]`: external forces and moments at the model's load points (G components).
    pub end_loads: EndLoadProfiles,
    /// `[joint_control]`: torque laws toward trajectories on joints (the actuator torques
    /// `T_EX` of the flexible manipulators, section 4.2 steps 3 and 5).
    pub joint_control: JointTorqueControl,
    /// `[control.open_loop]` and `[control.pid]`.
    pub controller: ScenarioController,
    pub control: ControlSettings,
    pub integrator: IntegratorSettings,
    pub output: OutputSettings,
    /// The table files the profiles read, resolved against the scenario's folder (sorted): inputs
    /// that no output of a command may overwrite.
    pub table_files: Vec<PathBuf>,
}

impl Scenario {
    /// Reads and validates a scenario file and everything it names.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scenario, InputError> {
        Scenario::from_file_with_overrides(path, &[])
    }

    /// Parses and validates scenario text; `path` names it in messages, and relative file names
    /// in it (model, tables) are resolved against `path`'s folder.
    pub fn from_toml_str(text: &str, path: impl AsRef<Path>) -> Result<Scenario, InputError> {
        overrides::load(text, path.as_ref(), &[])
    }

    /// Puts the scenario's `[end_loads]` and `[joint_control]` (if any) on `system`, the
    /// scenario's model on some backend.
    pub fn put_loads_and_joint_control<D: crate::Dynamics>(
        &self,
        system: &mut crate::drivetrain::DriveSystem<D>,
    ) -> Result<(), crate::drivetrain::DriveSetupError> {
        if self.end_loads.is_active() {
            system.set_end_loads(Box::new(self.end_loads.clone()))?;
        }
        if self.joint_control.is_active() {
            system.set_joint_control(self.joint_control.clone())?;
        }
        Ok(())
    }

    /// Integration steps per control period (fixed-step methods; 1 for dopri5's bookkeeping is
    /// not meaningful, it must land on every sample instant instead).
    pub fn steps_per_period(&self) -> usize {
        (self.control.period / self.integrator.step)
            .round()
            .max(1.0) as usize
    }

    /// Number of control periods in the run (the last may end past `duration`).
    pub fn period_count(&self) -> usize {
        (self.duration / self.control.period - 1e-9).ceil().max(1.0) as usize
    }
}
