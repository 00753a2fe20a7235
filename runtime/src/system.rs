//! The first-order systems the integrators advance, and the hooks of switching systems.
//!
//! The state is `x = [q, q̇, z]`: `n` coordinates, their `n` rates (`dq/dt = q̇`), then the
//! first-order states `z` (motor currents, backlash angles, …). Knowing `n` lets the paper's
//! constant-acceleration step (4.9a)-(4.9b) treat the second-order part apart.
//!
//! A switching system (stick-slip, backlash contact, current limit) holds its *modes* as explicit
//! values. Under the `thesis` policy the integrator calls [`SwitchedSystem::update_modes`] before
//! every step and holds the modes over it (sections 2.4.4 and 2.5); under the `located` policy it
//! also watches [`SwitchedSystem::events`] and cuts the step where one changes sign.

use std::fmt;

use crate::integrate::SwitchingPolicy;

/// Why the right-hand side could not be evaluated (the simulation stops with time and state).
#[derive(Clone, Debug, PartialEq)]
pub enum RhsError {
    /// A non-finite value appeared; names the quantity.
    NonFinite(String),
    /// The linear system of the accelerations is singular (or not positive definite).
    Singular(String),
}

impl fmt::Display for RhsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RhsError::NonFinite(what) => write!(f, "non-finite value in {what}"),
            RhsError::Singular(what) => write!(f, "singular system: {what}"),
        }
    }
}

impl std::error::Error for RhsError {}

/// `ẋ = F(t, x)` with the modes of a switching system held fixed.
pub trait OdeSystem {
    /// Length of the state vector.
    fn dimension(&self) -> usize;

    /// Number `n` of coordinates: `x[0..n] = q`, `x[n..2n] = q̇`, `dq/dt = q̇`. 0 for a plain
    /// first-order system.
    fn second_order_dimension(&self) -> usize {
        0
    }

    /// Writes `ẋ` into `dx` (same length as `x`). Must not allocate.
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError>;
}

/// What [`SwitchedSystem::update_modes`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModeUpdate {
    /// Number of modes that changed.
    pub switches: usize,
    /// The state was projected (e.g. a current clamped to `±i_L`, `θ_b` clamped to `±η`).
    pub state_changed: bool,
}

/// A system whose right-hand side switches between modes.
pub trait SwitchedSystem: OdeSystem {
    /// Decides the modes from the state at the start of a step and may project the state onto
    /// the new mode's constraint. Called before every step.
    fn update_modes(&mut self, t: f64, x: &mut [f64]) -> ModeUpdate;

    /// Number of event functions.
    fn event_count(&self) -> usize {
        0
    }

    /// Event functions `g_k(t, x)` under the current modes: a sign change of `g_k` inside a step
    /// marks a mode switch there (|ω| crossing ω_min, |T_outros| crossing T_max, θ_b reaching
    /// ±η, the current reaching ±i_L, …). Must not allocate.
    fn events(&mut self, _t: f64, _x: &[f64], _g: &mut [f64]) {}

    /// Told by the integrator at the start of every call which policy it applies, so that a
    /// system may decide some of its modes differently under it (the drivetrain, under
    /// [`SwitchingPolicy::Thesis`], decides backlash contact and current limiting from the state
    /// in every right-hand-side evaluation, docs/drivetrain.md). Default: nothing.
    fn set_switching_policy(&mut self, _policy: SwitchingPolicy) {}
}
