//! The drivetrain physics of the gimbal thesis, sections 2.4-2.5: everything outside the
//! Lagrangian, for any model's drivetrain and any [`crate::Dynamics`].
//!
//! - [`motor`]: DC motor and current limiter (2.59)-(2.69), voltage saturation (2.142)-(2.145).
//! - [`gear`]: flexible, damped gear with backlash (2.74)-(2.93).
//! - [`friction`]: viscous (2.94)-(2.97) and stick-slip dry friction (2.98)-(2.104).
//! - [`stuck_solve`]: the stuck joints, section 2.4.4 and (2.99)-(2.106) whole: `T_outros` from
//!   the column-replaced system (solved by its blocks), their `T_as`, the accelerations.
//! - [`base_motion_cache`]: the base motion remembered at the last two instants.
//! - [`linear_solve`]: the in-place Gaussian elimination of the column-replaced system as written
//!   (the tests' reference for the block solve).
//! - [`step_checks`]: the step-size rules of the dry friction and the motors, reported as
//!   warnings.
//! - [`zoh`]: the zero-order hold with delay of section 2.5 (i)-(v).
//! - [`state_layout`]: where `q`, `q̇`, `i`, `θ_b` lie in the state, and their names.
//! - [`outputs`]: every torque and rate at a state, and the CSV columns written from them.
//! - [`rhs_timing`]: the time per right-hand side and the share of `J + f` in it, sampled.
//! - [`drive_system`]: modes and the right-hand side (2.117)-(2.141).
//!
//! Equations, readings and mode logic: `docs/drivetrain.md`.

pub mod base_motion_cache;
pub mod drive_system;
pub mod friction;
pub mod gear;
pub mod linear_solve;
pub mod motor;
pub mod outputs;
pub mod rhs_timing;
pub mod state_layout;
pub mod step_checks;
pub mod stuck_solve;
pub mod zoh;

pub use drive_system::{AccelerationRoute, DriveSetupError, DriveSystem, Modes};
pub use gear::Contact;
pub use motor::{Saturation, saturate_voltage};
pub use outputs::DriveOutputs;
pub use rhs_timing::RhsTiming;
pub use state_layout::{StateLayout, StateParts};
pub use step_checks::StepWarning;
pub use zoh::{ControlPeriodError, ZeroOrderHold, steps_per_control_period};
