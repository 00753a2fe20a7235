//! eomgen runtime: what the Lagrangian leaves out, and everything that runs the equations.
//!
//! - [`model`]: model files (`docs/model-format.md`), parsed and validated; the numeric tree.
//! - [`dynamics`]: the [`Dynamics`] trait (mass matrix and bias at a state) and [`BaseMotion`].

pub mod dynamics;
pub mod model;

pub use dynamics::{BaseMotion, Dynamics, Energies, BASE_INPUT_NAMES};
pub use model::{Model, ModelError};
