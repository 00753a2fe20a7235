//! Integrators: explicit Euler, the constant-acceleration step (4.9), Heun, RK4, Hairer's
//! order-10 RK, adaptive Dormand–Prince 5(4) and 8(5,3) (DOP853), and two policies for
//! switching systems.
//!
//! One [`Integrator`] holds the method and every buffer it needs (allocated once, in
//! [`Integrator::new`]); [`Integrator::integrate`] advances a [`SwitchedSystem`] over
//! `[t0, t_end]` (the simulator calls it once per control period). Plain ODEs go through
//! [`Unswitched`]. See `docs/integrators.md` for which method to use when.

mod adaptive;
mod constant_acceleration;
mod dop853;
pub mod dop853_tableau;
mod dormand_prince;
mod driver;
mod explicit_rk;
mod initial_step;
pub mod locate;
pub mod problems;
#[rustfmt::skip]
pub mod rk10_tableau;
pub mod tableau;

pub use constant_acceleration::ConstantAcceleration;
pub use dop853::{DOP853, Dop853};
pub use dormand_prince::{AdaptiveOptions, Attempt, DormandPrince, OptionsError};
pub use driver::{Accepted, DenseOutputError, Integrator, IntervalSettings};
pub use explicit_rk::ExplicitRk;
pub use tableau::ButcherTableau;

use crate::names::{Named, impl_named};
use crate::system::{ModeUpdate, OdeSystem, RhsError, SwitchedSystem};
use std::fmt;

/// Default time tolerance of located switches (s).
pub const EVENT_TIME_TOLERANCE: f64 = 1e-12;

/// An integration method. Its name (`Display`, `FromStr`, serde) is the one of scenario files,
/// `--methods`, summaries and docs ([`Named`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Explicit Euler: 1 evaluation per step, order 1.
    Euler,
    /// The paper's constant-acceleration step (4.9a)-(4.9b) on `[q, q̇]`, Euler on `z`:
    /// 1 evaluation per step, order 1 (exact for constant `q̈`).
    #[doc(alias = "4.9")]
    ConstantAcceleration,
    /// Heun (explicit trapezoidal, RK2): 2 evaluations per step, order 2.
    Heun,
    /// Classic Runge-Kutta: 4 evaluations per step, order 4.
    Rk4,
    /// Hairer's 17-stage method of order 10 (1978): 17 evaluations per step.
    Rk10,
    /// Adaptive Dormand–Prince 5(4) with PI control and dense output: 6 evaluations per
    /// accepted step (FSAL).
    DormandPrince5(AdaptiveOptions),
    /// Adaptive Dormand–Prince 8(5,3) (Hairer's DOP853) with dense output of order 7: 12
    /// evaluations per accepted step, 3 more when its dense output is asked for.
    Dop853(AdaptiveOptions),
}

impl Named for Method {
    const WHAT: &'static str = "integration method";
    const NAMES: &'static [&'static str] = &[
        "euler",
        "constant-acceleration",
        "heun",
        "rk4",
        "rk10",
        "dopri5",
        "dop853",
    ];

    /// The name of scenario files, `--methods`, summaries and docs.
    fn name(&self) -> &'static str {
        match self {
            Method::Euler => "euler",
            Method::ConstantAcceleration => "constant-acceleration",
            Method::Heun => "heun",
            Method::Rk4 => "rk4",
            Method::Rk10 => "rk10",
            Method::DormandPrince5(_) => "dopri5",
            Method::Dop853(_) => "dop853",
        }
    }

    /// The method of a name; the adaptive ones with [`AdaptiveOptions::default`].
    fn from_name(name: &str) -> Option<Method> {
        Some(match name {
            "euler" => Method::Euler,
            "constant-acceleration" => Method::ConstantAcceleration,
            "heun" => Method::Heun,
            "rk4" => Method::Rk4,
            "rk10" => Method::Rk10,
            "dopri5" => Method::DormandPrince5(AdaptiveOptions::default()),
            "dop853" => Method::Dop853(AdaptiveOptions::default()),
            _ => return None,
        })
    }
}

impl_named!(Method);

impl Method {
    /// The name of scenario files, `--methods`, summaries and docs: `euler`,
    /// `constant-acceleration`, `heun`, `rk4`, `rk10`, `dopri5`, `dop853` (also `Display`).
    pub fn name(&self) -> &'static str {
        Named::name(self)
    }

    /// The options of an adaptive method (`None` for a fixed-step one).
    pub fn adaptive_options_mut(&mut self) -> Option<&mut AdaptiveOptions> {
        match self {
            Method::DormandPrince5(options) | Method::Dop853(options) => Some(options),
            _ => None,
        }
    }

    /// Classical order of the propagated solution.
    pub fn order(&self) -> u32 {
        match self {
            Method::Euler | Method::ConstantAcceleration => 1,
            Method::Heun => 2,
            Method::Rk4 => 4,
            Method::Rk10 => 10,
            Method::DormandPrince5(_) => 5,
            Method::Dop853(_) => 8,
        }
    }

    /// Whether the step size is chosen by error control (then `t_end − t0` need not be a
    /// whole number of steps).
    pub fn is_adaptive(&self) -> bool {
        matches!(self, Method::DormandPrince5(_) | Method::Dop853(_))
    }
}

/// How mode switches of a [`SwitchedSystem`] are placed in time; named `thesis` and `located` in
/// scenario files and summaries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SwitchingPolicy {
    /// The thesis (sections 2.4.4 and 2.5): [`SwitchedSystem::update_modes`] before each step,
    /// modes held over the step; a switch happens at the first step start after the crossing.
    Thesis,
    /// Also watch [`SwitchedSystem::events`]: when one changes sign over a trial step, locate
    /// the crossing to `time_tolerance`, cut the step just past it, update the modes there and
    /// continue (fixed-step methods then finish the grid step with a shorter step). After
    /// `max_switches_per_step` located switches within one step, the rest of that step holds
    /// the modes as [`SwitchingPolicy::Thesis`] does (counted in
    /// [`Stats::chattering_fallbacks`]).
    Located {
        /// Guard against chattering: located switches allowed within one step.
        max_switches_per_step: u32,
        /// Width of the final bracket around a crossing (s).
        time_tolerance: f64,
    },
}

impl Named for SwitchingPolicy {
    const WHAT: &'static str = "switching policy";
    const NAMES: &'static [&'static str] = &["thesis", "located"];

    fn name(&self) -> &'static str {
        match self {
            SwitchingPolicy::Thesis => "thesis",
            SwitchingPolicy::Located { .. } => "located",
        }
    }

    /// The policy of a name; `located` with [`SwitchingPolicy::located`]'s guard and tolerance.
    fn from_name(name: &str) -> Option<SwitchingPolicy> {
        match name {
            "thesis" => Some(SwitchingPolicy::Thesis),
            "located" => Some(SwitchingPolicy::located()),
            _ => None,
        }
    }
}

impl_named!(SwitchingPolicy);

impl Default for SwitchingPolicy {
    /// [`SwitchingPolicy::Thesis`], the default of scenario files.
    fn default() -> SwitchingPolicy {
        SwitchingPolicy::Thesis
    }
}

impl SwitchingPolicy {
    /// [`SwitchingPolicy::Located`] with 8 switches per step and [`EVENT_TIME_TOLERANCE`].
    pub const fn located() -> SwitchingPolicy {
        SwitchingPolicy::Located {
            max_switches_per_step: 8,
            time_tolerance: EVENT_TIME_TOLERANCE,
        }
    }
}

/// Work counters, accumulated over calls (reset by the caller).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps, partial steps cut at a located switch included.
    pub steps: u64,
    /// Steps rejected by the error control (adaptive methods).
    pub rejected_steps: u64,
    /// Evaluations of the right-hand side `F(t, x)`.
    pub rhs_evaluations: u64,
    /// Evaluations of the event functions.
    pub event_evaluations: u64,
    /// Mode changes reported by [`SwitchedSystem::update_modes`].
    pub mode_switches: u64,
    /// Calls of [`SwitchedSystem::update_modes`] that projected the state.
    pub projections: u64,
    /// Switches located inside a step (policy `Located`).
    pub located_switches: u64,
    /// Steps in which the located-switch guard tripped and the modes were held.
    pub chattering_fallbacks: u64,
}

impl Stats {
    pub(crate) fn record(&mut self, update: ModeUpdate) {
        self.mode_switches += update.switches as u64;
        self.projections += update.state_changed as u64;
    }
}

/// Why an integration stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// The method's options cannot be used for this system (a run that builds its own
    /// integrator: `manipulator::FreeRun::integrate`).
    InvalidMethod(InvalidMethod),
    /// The right-hand side could not be evaluated.
    Rhs(RhsError),
    /// A step produced a non-finite state component.
    NonFiniteState {
        /// Index of the first non-finite component.
        component: usize,
        /// Its value.
        value: f64,
        /// End time of the step that produced it (s).
        step_end: f64,
    },
    /// The error control asked for a step below the minimum.
    StepTooSmall {
        /// The proposed step (s).
        step: f64,
        /// `min_step` of the options (s).
        min_step: f64,
    },
    /// A fixed-step method was given an interval that is not a whole number of steps.
    NotWholeSteps {
        /// `t_end − t0` (s).
        span: f64,
        /// The step `h` (s).
        step: f64,
    },
    /// The step is not finite and positive, or `t_end < t0`.
    InvalidInterval {
        /// `t_end` (s).
        t_end: f64,
        /// The step `h` (s).
        step: f64,
    },
    /// The system's dimension or event count differs from the integrator's buffers.
    DimensionMismatch {
        /// What differs ("state dimension", "event count").
        what: &'static str,
        /// Size the integrator was built for.
        expected: usize,
        /// Size the system or the state has.
        found: usize,
    },
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::InvalidMethod(e) => write!(f, "{e}"),
            Failure::Rhs(e) => write!(f, "right-hand side failed: {e}"),
            Failure::NonFiniteState {
                component,
                value,
                step_end,
            } => {
                write!(
                    f,
                    "state component {component} became {value} in the step ending at t = {step_end} s"
                )
            }
            Failure::StepTooSmall { step, min_step } => {
                write!(
                    f,
                    "step size {step:e} s fell below min_step = {min_step:e} s"
                )
            }
            Failure::NotWholeSteps { span, step } => write!(
                f,
                "t_end - t0 = {span} s is not a whole number of steps h = {step} s ({} steps)",
                span / step
            ),
            Failure::InvalidInterval { t_end, step } => {
                write!(
                    f,
                    "invalid interval: t_end = {t_end} s, step h = {step} s (need h > 0 finite, t_end >= t0)"
                )
            }
            Failure::DimensionMismatch {
                what,
                expected,
                found,
            } => {
                write!(
                    f,
                    "{what} is {found}, the integrator was built for {expected}"
                )
            }
        }
    }
}

/// A method whose adaptive options cannot be used for the system's state
/// ([`Integrator::new`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("integrator {method}: {cause}")]
pub struct InvalidMethod {
    /// The method's name.
    pub method: &'static str,
    pub cause: OptionsError,
}

/// An integration that stopped: the time and state at the start of the step that failed (the
/// last good state), and the cause.
#[derive(Clone, Debug, PartialEq)]
pub struct IntegrationError {
    /// Time of the last good state (s).
    pub time: f64,
    /// The last good state.
    pub state: Vec<f64>,
    /// What went wrong.
    pub cause: Failure,
}

impl IntegrationError {
    /// `integration stopped at t = T s: CAUSE`, without the state.
    pub fn without_state(&self) -> String {
        format!("integration stopped at t = {} s: {}", self.time, self.cause)
    }
}

impl fmt::Display for IntegrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}; state = {:?}", self.without_state(), self.state)
    }
}

impl std::error::Error for IntegrationError {}

/// A plain ODE seen as a switching system without modes or events.
#[derive(Clone, Debug)]
pub struct Unswitched<S>(pub S);

impl<S: OdeSystem> OdeSystem for Unswitched<S> {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn second_order_dimension(&self) -> usize {
        self.0.second_order_dimension()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        self.0.derivative(t, x, dx)
    }
}

impl<S: OdeSystem> SwitchedSystem for Unswitched<S> {
    fn update_modes(&mut self, _t: f64, _x: &mut [f64]) -> ModeUpdate {
        ModeUpdate::default()
    }
}
