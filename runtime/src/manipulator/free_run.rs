//! A scenario without control loops, integrated as one piece: the simulation loop of the
//! flexible-manipulator paper (section 4.2, Fig. 5) with the actuator torques `T_EX` (4.7) given as
//! profiles (`[disturbances]` of the scenario) instead of a controller.
//!
//! Steps 4-8 of section 4.2 are the drivetrain's right-hand side (`J`, `f` from the [`Dynamics`]
//! backend, springs, friction, `T_EX`, then the solve of (4.8)) and one step of the chosen method;
//! the loop (step 9) is [`Integrator::integrate`]. The backend is a parameter, so the same run goes
//! through Newton-Euler or generated code.

use crate::InputError;
use crate::drivetrain::{DriveSetupError, DriveSystem};
use crate::dynamics::Dynamics;
use crate::integrate::{
    Failure, IntegrationError, Integrator, IntervalSettings, Method, Stats, SwitchingPolicy,
};
use crate::profiles::LaneBaseMotion;
use crate::scenario::Scenario;
use crate::system::OdeSystem;
use crate::system::SwitchedSystem;

/// A scenario's mechanism, drivetrain, inputs and initial state, ready to integrate.
pub struct FreeRun<D: Dynamics> {
    /// The mechanism with its drivetrain and inputs (base motion, `T_EX`).
    pub system: DriveSystem<D>,
    /// `x(0) = [q, q̇, i, θ_b]` of the scenario.
    pub initial_state: Vec<f64>,
    /// Simulated time of the scenario, s.
    pub duration: f64,
    /// The scenario's switching policy.
    pub policy: SwitchingPolicy,
    /// The scenario's own method and step.
    pub method: Method,
    /// The scenario's step (for dopri5: the initial and largest step), s.
    pub step: f64,
}

/// Why a scenario cannot be run free ([`FreeRun::from_scenario`]).
#[derive(Debug, thiserror::Error)]
pub enum FreeRunError {
    /// The scenario asks for what a free run does not have (a sampled controller).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The backend evaluates another number of coordinates than the scenario's model.
    #[error("{file}: backend has {backend} coordinates, model {model} has {dof}")]
    Coordinates {
        file: String,
        backend: usize,
        model: String,
        dof: usize,
    },
    /// The drivetrain, loads or joint control could not be set up on the backend.
    #[error("{file}: {cause}")]
    Setup {
        file: String,
        cause: DriveSetupError,
    },
}

impl<D: Dynamics> FreeRun<D> {
    /// Puts the scenario's drivetrain and inputs on `dynamics` (which must evaluate the
    /// scenario's model at its parameter values). Refuses a scenario with open-loop voltages or
    /// PID loops: a free run has no controller (the message says so, naming the file).
    pub fn from_scenario(scenario: &Scenario, dynamics: D) -> Result<FreeRun<D>, FreeRunError> {
        let file = scenario.source.display().to_string();
        if scenario
            .controller
            .open_loop
            .voltages
            .iter()
            .any(Option::is_some)
            || !scenario.controller.axes.is_empty()
        {
            return Err(FreeRunError::Input(InputError::new(
                file,
                "control",
                "[control.open_loop]/[control.pid]",
                "a free run has no sampled controller; give the actuator torques T_EX as \
                 [disturbances] profiles or [joint_control] laws",
            )));
        }
        if dynamics.dof() != scenario.model.dof() {
            return Err(FreeRunError::Coordinates {
                file,
                backend: dynamics.dof(),
                model: scenario.model.name.clone(),
                dof: scenario.model.dof(),
            });
        }
        let values = scenario.model.default_values();
        let mut system = DriveSystem::from_model(
            &scenario.model,
            &values,
            dynamics,
            Box::new(LaneBaseMotion::new(&scenario.base_motion)),
            Box::new(scenario.disturbances.clone()),
        )
        .map_err(|cause| FreeRunError::Setup {
            file: file.clone(),
            cause,
        })?;
        scenario
            .put_loads_and_joint_control(&mut system)
            .map_err(|cause| FreeRunError::Setup { file, cause })?;
        let x = system.scenario_initial_state(&scenario.initial);
        system.set_acceleration_route(scenario.integrator.accelerations);
        let policy = scenario.integrator.switching;
        Ok(FreeRun {
            system,
            initial_state: x,
            duration: scenario.duration,
            policy,
            method: scenario.integrator.method(scenario.integrator.step),
            step: scenario.integrator.step,
        })
    }

    /// Integrates `x` (start it from [`FreeRun::initial_state`]) over `[0, t_end]` with `method`
    /// and step `h` (for the adaptive method the initial step), calling `observer(t, x)` after
    /// every accepted step. `stats` counts the work even when the run fails; on failure `x` holds
    /// the last good state.
    pub fn integrate<O: FnMut(f64, &[f64])>(
        &mut self,
        method: Method,
        h: f64,
        t_end: f64,
        x: &mut [f64],
        stats: &mut Stats,
        mut observer: O,
    ) -> Result<(), IntegrationError> {
        let events = SwitchedSystem::event_count(&self.system);
        let mut integrator =
            Integrator::new(method, self.system.dimension(), events).map_err(|e| {
                IntegrationError {
                    time: 0.0,
                    state: x.to_vec(),
                    cause: Failure::InvalidMethod(e),
                }
            })?;
        integrator.integrate(
            &mut self.system,
            IntervalSettings::new(0.0, t_end, h).with_policy(self.policy),
            x,
            stats,
            |step| observer(step.t, step.x),
        )
    }
}
