//! eomgen runtime: what the Lagrangian leaves out, and everything that runs the equations.
//!
//! - [`model`]: model files (`docs/model-format.md`), parsed and validated; the numeric tree.
//! - [`dynamics`]: the [`Dynamics`] trait (mass matrix and bias at a state) and [`BaseMotion`].
//! - [`inputs`]: base motion and external torques as functions of time.
//! - [`system`]: first-order systems and switching hooks, as the integrators see them.
//! - [`profiles`]: signals of time (constant, step, ramp, sines, spline tables) with derivatives.
//! - [`control`]: the `Controller` trait, PID, open loop, zero-order hold with delay.
//! - [`scenario`]: scenario files (`docs/scenario-format.md`), parsed and validated.

pub mod control;
pub mod dynamics;
pub mod inputs;
pub mod model;
pub mod profiles;
pub mod scenario;
pub mod system;

pub use dynamics::{BaseMotion, Dynamics, Energies, BASE_INPUT_NAMES};
pub use inputs::{BaseMotionSource, NoTorque, TorqueSource};
pub use model::{Model, ModelError};
pub use scenario::{Scenario, ScenarioError};
pub use system::{ModeUpdate, OdeSystem, RhsError, SwitchedSystem};
