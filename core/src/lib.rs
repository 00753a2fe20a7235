//! What emitted code needs, and nothing else: the generated crate depends on this crate only,
//! so that a change to the runtime does not recompile the emitted equations.
//!
//! - [`dynamics`]: the [`Dynamics`] trait (mass matrix and bias at a state), [`BaseMotion`],
//!   [`Energies`].
//! - [`emitted`]: [`EmittedModel`], what each emitted module implements over arrays of its
//!   size, and [`Emitted`], the one adapter that makes it a [`Dynamics`].
//! - [`fused`]: multiply-adds fused at run time where the CPU has FMA (the emitted code's two
//!   variants, portable and fused, and the choice between them).
//! - [`lanes`]: four states per call (`F64x4`, `BaseMotionX4`).
//! - [`trig`]: the sine and cosine of all emitted code and of the IR interpreter.
//!
//! The runtime re-exports all of it (`eomgen_runtime::dynamics`, `eomgen_runtime::trig`, …).

pub mod dynamics;
pub mod emitted;
pub mod fused;
pub mod lanes;
pub mod trig;

pub use dynamics::{BASE_INPUT_NAMES, BaseMotion, Dynamics, Energies, MechanismDerivatives};
pub use emitted::{Emitted, EmittedModel};
