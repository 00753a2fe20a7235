//! An equilibrium of the drivetrain with the base at rest: `q̇ = 0` and `ẋ = 0`, found by
//! Newton's method on `z = [q, i, θ_b]` with the residual `[q̈, di/dt, θ̇_b]`.
//!
//! The Jacobian is the linearization's own (`A` restricted to those rows and columns, exact).
//! It is singular wherever the equilibria form a family (a free rotor at any angle, a stuck
//! joint anywhere in its friction's hold), so each step is the least-squares step of smallest
//! norm (the pseudo-inverse by SVD): Newton converges to the equilibrium nearest the start in
//! those directions. The modes are decided again at every iterate.

use nalgebra::DVector;

use super::{LinearizeError, hold_modes, plant_jacobian};
use crate::drivetrain::DriveSystem;
use crate::dynamics::Dynamics;
use crate::integrate::SwitchingPolicy;
use crate::newton_euler_derivatives::NewtonEulerDerivatives;
use crate::system::OdeSystem;

/// Most Newton iterations.
pub const MAX_ITERATIONS: usize = 60;

/// Converged when the residual's largest entry is below this, relative to the scale of the
/// residual at the start (or absolute when that is below 1).
pub const RESIDUAL_TOLERANCE: f64 = 1e-10;

/// An equilibrium found, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Equilibrium {
    pub state: Vec<f64>,
    pub iterations: usize,
    /// `max |ẋ|` at the equilibrium.
    pub residual: f64,
}

/// Newton's method from `start` (its rates are set to 0) at time `t`, with the voltages and
/// base motion `system` holds (hold the base at rest with
/// [`DriveSystem::set_base_motion_source`] first). The modes at each iterate are those a run
/// under `policy` would decide there.
pub fn find_equilibrium<D: Dynamics>(
    system: &mut DriveSystem<D>,
    derivatives: &mut NewtonEulerDerivatives,
    policy: SwitchingPolicy,
    t: f64,
    start: &[f64],
) -> Result<Equilibrium, LinearizeError> {
    let n = system.dof();
    let size = system.dimension();
    let mut x = start.to_vec();
    x[n..2 * n].iter_mut().for_each(|v| *v = 0.0);
    // z = [q, i, θ_b]: every state but the rates; residual rows: every rate of change but dq/dt
    let unknowns: Vec<usize> = (0..n).chain(2 * n..size).collect();
    let rows: Vec<usize> = (n..size).collect();
    let mut dx = vec![0.0; size];
    let mut scale = None;
    for iteration in 0..=MAX_ITERATIONS {
        hold_modes(system, policy, t, &mut x);
        system.derivative(t, &x, &mut dx)?;
        let residual: Vec<f64> = rows.iter().map(|&r| dx[r]).collect();
        let largest = residual.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let reference = *scale.get_or_insert(largest.max(1.0));
        if largest <= RESIDUAL_TOLERANCE * reference {
            return Ok(Equilibrium {
                state: x,
                iterations: iteration,
                residual: largest,
            });
        }
        if iteration == MAX_ITERATIONS {
            break;
        }
        let jac = plant_jacobian(system, derivatives, t, &x)?;
        let block = jac.derivative.select_rows(&rows).select_columns(&unknowns);
        let svd = block.svd(true, true);
        let tolerance = 1e-12 * svd.singular_values.max();
        let step = svd
            .solve(&DVector::from_vec(residual), tolerance)
            .map_err(|e| LinearizeError::Singular(format!("Newton step: {e}")))?;
        for (k, &u) in unknowns.iter().enumerate() {
            x[u] -= step[k];
        }
    }
    Err(LinearizeError::Singular(format!(
        "Newton's method did not reach an equilibrium in {MAX_ITERATIONS} iterations from the start state"
    )))
}
