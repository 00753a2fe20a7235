//! The simulation loop: a scenario's mechanism, drivetrain, controller and integrator run
//! together, the digital control of the gimbal thesis, section 2.5 (i)-(v).
//!
//! At each control sample instant `t_k = k Δt`:
//! 1. the controller samples the state `x(t_k)` and computes the motor voltages (i)-(ii);
//! 2. the zero-order hold ([`crate::drivetrain::ZeroOrderHold`]) gives the voltages applied over
//!    `[t_k, t_k + Δt)`: those computed `delay` periods earlier (default 1, the thesis), or the
//!    scenario's initial voltages (0 by default) before any exists (iii);
//! 3. the drivetrain saturates them to `±u_max` (2.142)-(2.145) and the integrator advances the
//!    state over the period with the modes decided before every step (iv)-(v): fixed-step methods
//!    take `Δt/h` whole steps, `dopri5` runs to the next sample instant with `max_step = h ≤ Δt`.
//!
//! Output rows are written every `decimation` integration steps (`dopri5`: every `decimation`
//! control periods), and always at t = 0 and at the end. Columns: [`Simulation::columns`].
//! A row at time t shows the state at t and the voltages and modes held over the step that ends
//! at t (the first row: those applied from t = 0).
//!
//! Generic over [`Dynamics`] (monomorphized; `Box<dyn Dynamics>` works too). No allocation per
//! step: every buffer is made in [`Simulation::new`].

mod run;
mod switch_log;
mod tracking;

use crate::control::Controller;
use crate::drivetrain::{
    DriveSystem, RhsTiming, StepWarning, ZeroOrderHold, steps_per_control_period,
};
use crate::dynamics::Dynamics;
use crate::integrate::{Integrator, Stats, SwitchingPolicy};
use crate::manipulator::EndFrames;
use crate::profiles::{BaseMotionProfiles, LaneBaseMotion};
use crate::scenario::Scenario;
use crate::system::{OdeSystem, SwitchedSystem};

pub use switch_log::{SwitchCounts, SwitchKind, SwitchLog, SwitchRecord};

/// Why a row sink stopped a run (a write that failed, a stop that was asked for): its message
/// becomes the cause of the run's [`RunFailure`].
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;
pub use tracking::TrackingError;

/// Most mode switches kept in the log of a run (all are counted).
pub const SWITCH_LOG_CAPACITY: usize = 10_000;

/// A scenario that cannot be set up on its mechanism (bad input: nothing has run).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SetupError(pub String);

/// What a run did (complete or stopped).
#[derive(Clone, Debug)]
pub struct RunReport {
    /// The run reached the end of the scenario.
    pub completed: bool,
    /// Time of the last state, s.
    pub t_end: f64,
    /// `(name, value)` of every state component at `t_end` (names as the output columns).
    pub final_state: Vec<(String, f64)>,
    /// Per controlled axis (a controller reference on a coordinate).
    pub tracking: Vec<TrackingError>,
    /// Mode switches per kind.
    pub switches: SwitchCounts,
    /// The first [`SWITCH_LOG_CAPACITY`] switches, in time order.
    pub switch_log: Vec<SwitchRecord>,
    /// Switches not in the log (it was full).
    pub switches_not_logged: u64,
    /// Integrator work: steps, evaluations, rejected steps, located switches, chattering fallbacks.
    pub stats: Stats,
    /// Output rows handed to the sink.
    pub rows: u64,
    /// Wall time of the run, s.
    pub wall_time: f64,
    /// The sampled time per right-hand-side evaluation and the share of `J + f` in it.
    pub rhs_timing: RhsTiming,
    /// Fixed-step methods: control periods after t = 0 at whose start a step-size rule of the
    /// dry friction that depends on `J` (μ rule, band rule) was broken, checked against the
    /// current `J` ([`DriveSystem::count_inertia_step_rule_breaks`]).
    pub step_rule_breaks: u64,
    /// The first such break: its time and the broken rules.
    pub first_step_rule_break: Option<(f64, Vec<StepWarning>)>,
}

/// A run that blew up: the last good time and state, the cause, and what was done until then.
#[derive(Clone, Debug)]
pub struct RunFailure {
    /// s.
    pub time: f64,
    /// `(name, value)` of the last good state.
    pub state: Vec<(String, f64)>,
    pub cause: String,
    pub report: RunReport,
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state: Vec<String> = self
            .state
            .iter()
            .map(|(n, v)| format!("{n} = {}", readable(*v)))
            .collect();
        write!(
            f,
            "simulation stopped at t = {} s: {}; state: {}",
            self.time,
            self.cause,
            state.join(", ")
        )
    }
}

/// `{}` for 0 and 1e-4 ≤ |x| < 1e15, else `{:e}`: a blown-up state of 1e300 prints as `1e300`,
/// not as 301 digits (the CSV's rule); both forms parse back to the same f64.
fn readable(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

impl std::error::Error for RunFailure {}

/// A scenario ready to run on the mechanism `D`.
pub struct Simulation<D: Dynamics> {
    system: DriveSystem<D>,
    controller: Box<dyn Controller>,
    hold: ZeroOrderHold,
    integrator: Integrator,
    policy: SwitchingPolicy,
    adaptive: bool,
    /// `h`, s (dopri5: the initial and largest step).
    step: f64,
    /// `Δt`, s.
    period: f64,
    /// Fixed-step methods: steps per control period.
    steps_per_period: usize,
    duration: f64,
    decimation: usize,
    x: Vec<f64>,
    columns: Vec<String>,
    warnings: Vec<StepWarning>,
    step_rule_breaks: u64,
    first_step_rule_break: Option<(f64, Vec<StepWarning>)>,
    log: SwitchLog,
    tracking: Vec<TrackingError>,
    /// Column index of the first `ref_` column.
    reference_column: usize,
    /// Column index of the first drivetrain column.
    drive_column: usize,
    /// Column index of the first end-frame column (`x_end_m1`, …; none unless the model is a
    /// segment model of docs/flexible-manipulators.md).
    end_column: usize,
    /// Forward kinematics of the members' end frames, for segment models.
    end_frames: Option<EndFrames>,
    /// The base motion, for the base angles of the end-frame positions.
    base: BaseMotionProfiles,
    row: Vec<f64>,
    /// The state the controller samples (projected onto the limits).
    measured: Vec<f64>,
    /// Adaptive methods with `[output] interval`: `(t, x)` of the rows inside the current
    /// control period, from the dense output (preallocated).
    pending: Vec<f64>,
    /// Scratch: the state of a pending row.
    row_state: Vec<f64>,
    /// `[output] interval` of an adaptive method, s.
    output_interval: Option<f64>,
    /// Index `k` of the next row time `k · interval`.
    next_output: u64,
    computed: Vec<f64>,
    references: Vec<f64>,
    stats: Stats,
    rows: u64,
}

impl<D: Dynamics> Simulation<D> {
    /// Sets `scenario` up on `dynamics` (which must evaluate the scenario's model at the
    /// scenario's parameter values): the drivetrain, the initial state, the hold, the integrator,
    /// the initial modes, and the step-size checks of the dry friction at t = 0.
    pub fn new(scenario: &Scenario, dynamics: D) -> Result<Simulation<D>, SetupError> {
        let model = &scenario.model;
        if dynamics.dof() != model.dof() {
            return Err(SetupError(format!(
                "the backend has {} coordinates, model {} has {}",
                dynamics.dof(),
                model.name,
                model.dof()
            )));
        }
        let values = model.default_values();
        let mut system = DriveSystem::from_model(
            model,
            &values,
            dynamics,
            Box::new(LaneBaseMotion::new(&scenario.base_motion)),
            Box::new(scenario.disturbances.clone()),
        )
        .map_err(|e| SetupError(e.to_string()))?;
        scenario
            .put_loads_and_joint_control(&mut system)
            .map_err(|e| SetupError(format!("{}: {e}", scenario.source.display())))?;
        let motors = system.drivetrain().motors.len();
        let mut x = system.scenario_initial_state(&scenario.initial);
        let settings = &scenario.integrator;
        system.set_acceleration_route(settings.accelerations);
        let step = settings.step;
        let period = scenario.control.period;
        // dopri5: the step bounded by the control period (docs/integrators.md)
        let method = settings.method(step.min(period));
        let adaptive = method.is_adaptive();
        let steps_per_period = if adaptive {
            1
        } else {
            steps_per_control_period(period, step)
                .map_err(|e| SetupError(format!("{}: {e}", scenario.source.display())))?
        };
        let policy = settings.switching;
        let (decimation, output_interval) = match scenario.output.interval {
            None => (scenario.output.decimation, None),
            Some(dt) if adaptive => (1, Some(dt)),
            Some(dt) => {
                let k = (dt / step).round();
                if k < 1.0 || (dt / step - k).abs() > 1e-9 * k {
                    return Err(SetupError(format!(
                        "{}: output.interval = {dt} s: must be a whole number of integration steps (step = {step} s)",
                        scenario.source.display()
                    )));
                }
                (k as usize, None)
            }
        };
        let rows_per_period = output_interval.map_or(0, |dt| (period / dt).ceil() as usize + 2);
        let integrator = Integrator::new(method, system.dimension(), system.event_count())
            .map_err(|e| SetupError(e.to_string()))?;
        let hold = ZeroOrderHold::new(
            motors,
            scenario.control.delay,
            &scenario.control.initial_voltages,
        );
        system.set_voltages(&scenario.control.initial_voltages);
        system.update_modes(0.0, &mut x);
        let log = SwitchLog::new(system.modes(), SWITCH_LOG_CAPACITY);
        // a failed evaluation here is reported by the run itself, at t = 0, with the state
        // The rules of (2.104) and of the stick band concern a fixed step; dopri5's error control
        // shrinks its step where the numerical damping or the band need it.
        let warnings = if adaptive {
            Vec::new()
        } else {
            system.check_step_size(0.0, &x, step).unwrap_or_default()
        };

        let controller: Box<dyn Controller> = Box::new(scenario.controller.clone());
        let coordinates: Vec<String> = system.coordinates().to_vec();
        let state_names = system.state_names();
        let mut columns = vec!["t".to_string()];
        columns.extend_from_slice(&state_names[system.layout().mechanism()]);
        let drive_column = columns.len();
        columns.extend(system.output_names());
        let end_column = columns.len();
        // segment models (bodies m{i}s{j}): the Cartesian path of each member's end frame
        let end_frames = model
            .mechanism(&values)
            .ok()
            .and_then(|m| EndFrames::new(&m).ok());
        if let Some(ends) = &end_frames {
            columns.extend(ends.column_names());
        }
        let reference_column = columns.len();
        let reference_names = controller.reference_names();
        columns.extend(reference_names.iter().map(|r| format!("ref_{r}")));
        let tracking = reference_names
            .iter()
            .filter_map(|r| {
                coordinates
                    .iter()
                    .position(|c| c == r)
                    .map(|j| TrackingError::new(r.clone(), j))
            })
            .collect();
        Ok(Simulation {
            row: vec![0.0; columns.len()],
            measured: vec![0.0; x.len()],
            pending: Vec::with_capacity(rows_per_period * (x.len() + 1)),
            row_state: vec![0.0; x.len()],
            output_interval,
            next_output: 1,
            computed: vec![0.0; motors],
            references: vec![0.0; reference_names.len()],
            system,
            controller,
            hold,
            integrator,
            policy,
            adaptive,
            step,
            period,
            steps_per_period,
            duration: scenario.duration,
            decimation,
            x,
            columns,
            warnings,
            step_rule_breaks: 0,
            first_step_rule_break: None,
            log,
            tracking,
            reference_column,
            drive_column,
            end_column,
            end_frames,
            base: scenario.base_motion.clone(),
            stats: Stats::default(),
            rows: 0,
        })
    }

    /// Replaces the scenario's controller by `controller` (a user's own, e.g. from Rust code).
    /// Call before [`Simulation::run`]; the `ref_` columns follow the new controller.
    pub fn set_controller(&mut self, controller: Box<dyn Controller>) {
        let names = controller.reference_names();
        self.columns.truncate(self.reference_column);
        self.columns
            .extend(names.iter().map(|r| format!("ref_{r}")));
        let coordinates = self.system.coordinates();
        self.tracking = names
            .iter()
            .filter_map(|r| {
                coordinates
                    .iter()
                    .position(|c| c == r)
                    .map(|j| TrackingError::new(r.clone(), j))
            })
            .collect();
        self.row = vec![0.0; self.columns.len()];
        self.references = vec![0.0; names.len()];
        self.controller = controller;
    }

    /// Names of the output columns, in order: `t`; each coordinate (`alpha`, …) then each rate
    /// (`alpha_dot`, …); `i_<motor>`, `theta_b_<gear>`, `u_cmd_<motor>` (held, before
    /// saturation), `u_<motor>` (applied), `T_ele_<motor>`, `T_E_<gear>`, `T_as_<joint>`,
    /// `T_outros_<joint>`, `stuck_<joint>` (dry-friction joints), `saturated_<motor>`,
    /// `contact_<gear>`; `ref_<coordinate>` per controller reference.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Index of the first drivetrain column (`i_…`) in [`Simulation::columns`].
    pub fn drive_column(&self) -> usize {
        self.drive_column
    }

    /// Names of the state components (`alpha`, …, `alpha_dot`, …, `i_<motor>`, `theta_b_<gear>`).
    pub fn state_names(&self) -> &[String] {
        self.system.state_names()
    }

    /// The step-size warnings of the dry friction at t = 0 (`DriveSystem::check_step_size`).
    pub fn step_warnings(&self) -> &[StepWarning] {
        &self.warnings
    }

    /// The drive system (its drivetrain, coordinates, modes).
    pub fn system(&self) -> &DriveSystem<D> {
        &self.system
    }

    /// The drive system, to change before the run (e.g.
    /// [`DriveSystem::set_direct_forward_dynamics`]).
    pub fn system_mut(&mut self) -> &mut DriveSystem<D> {
        &mut self.system
    }

    /// Simulated time of the run, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Number of rows the run will write (when it completes).
    pub fn expected_rows(&self) -> u64 {
        if let Some(dt) = self.output_interval {
            let whole = (self.duration / dt * (1.0 + 1e-12)).floor() as u64;
            let end = u64::from((whole as f64) * dt < self.duration * (1.0 - 1e-12));
            return whole + 1 + end;
        }
        let units = if self.adaptive {
            self.period_count()
        } else {
            self.total_steps()
        };
        units.div_ceil(self.decimation as u64) + 1
    }

    /// The name of the element a switch record is about (a coordinate, motor or gear name).
    pub fn switch_element_name(&self, record: &SwitchRecord) -> &str {
        let d = self.system.drivetrain();
        match record.kind {
            SwitchKind::Stuck | SwitchKind::Breakaway => &self.system.coordinates()[record.element],
            SwitchKind::CurrentLimit => &d.motors[record.element].name,
            SwitchKind::Contact => &d.gears[record.element].name,
        }
    }

    /// Fixed-step methods: the number of steps, `duration / h` rounded up.
    fn total_steps(&self) -> u64 {
        ((self.duration / self.step) - 1e-9).ceil().max(1.0) as u64
    }

    /// Number of control periods, `duration / Δt` rounded up (the last may be shorter, dopri5).
    fn period_count(&self) -> u64 {
        ((self.duration / self.period) - 1e-9).ceil().max(1.0) as u64
    }
}
