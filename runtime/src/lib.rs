//! eomgen runtime: what the Lagrangian leaves out, and everything that runs the equations.
//!
//! - [`model`]: model files (`docs/model-format.md`), parsed and validated; the numeric tree.
//! - [`dynamics`]: the [`Dynamics`] trait (mass matrix and bias at a state) and [`BaseMotion`];
//!   with [`emitted`], [`fused`], [`lanes`] and [`trig`] re-exported from the crate
//!   `eomgen-core` (`core/`), the only one the generated crate depends on.
//! - [`inputs`]: base motion and external torques as functions of time.
//! - [`drivetrain`]: motors, gears, friction, stick-slip, ZOH; the switched system they make.
//! - [`system`]: first-order systems and switching hooks, as the integrators see them.
//! - [`integrate`]: Euler, constant acceleration (4.9), Heun, RK4, RK10, Dormand–Prince 5(4);
//!   switching policies (`docs/integrators.md`).
//! - [`newton_euler`]: numeric recursive Newton-Euler (the independent check of the generated code).
//! - [`manipulator`]: flexible manipulators: end frames, energy with springs, free runs,
//!   linear modes, stability limits, work–precision runs (`docs/flexible-manipulators.md`).
//! - [`forward_dynamics`]: `q̈ = J⁻¹(Ξ + f)` by an `L D Lᵀ` solve.
//! - [`verify`]: random cases and the comparison of two backends (tests, `eomgen check`).
//! - [`profiles`]: signals of time (constant, step, ramp, sines, spline tables) with derivatives.
//! - [`control`]: the `Controller` trait, PID, open loop, zero-order hold with delay.
//! - [`scenario`]: scenario files (`docs/scenario-format.md`), parsed and validated.
//! - [`simulation`]: the simulation loop (section 2.5): control samples, hold, integration, rows.

mod constant_size;
pub mod control;
pub mod drivetrain;
pub mod forward_dynamics;
pub mod input;
pub mod inputs;
pub mod integrate;
pub mod linearize;
pub mod manipulator;
pub mod model;
pub mod names;
pub mod newton_euler;
pub mod newton_euler_derivatives;
pub mod profiles;
pub mod scenario;
pub mod simulation;
pub mod system;
pub mod verify;

// What emitted code needs lives in `eomgen-core` (so that runtime edits do not recompile the
// generated crate); the runtime re-exports it under the same paths.
pub use eomgen_core::{BASE_INPUT_NAMES, BaseMotion, Dynamics, Emitted, EmittedModel, Energies};
pub use eomgen_core::{MechanismDerivatives, dynamics, emitted, fused, lanes, trig};
pub use input::InputError;
pub use inputs::{BaseMotionSource, LoadSource, NoTorque, TorqueSource};
pub use model::Model;
pub use names::{Backend, Named, UnknownName};
pub use newton_euler::NewtonEuler;
pub use scenario::Scenario;
pub use system::{ModeUpdate, OdeSystem, RhsError, SwitchedSystem};
