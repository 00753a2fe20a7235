//! An equilibrium of the drivetrain with the base at rest: `q̇ = 0` and `ẋ = 0`, found by
//! Newton's method on `z = [q, i, θ_b]` with the residual `[q̈, di/dt, θ̇_b]`.
//!
//! The Jacobian is the linearization's own (`A` restricted to those rows and columns, exact).
//! It is singular wherever the equilibria form a family (a free rotor at any angle, a stuck
//! joint anywhere in its friction's hold), so each step is the least-squares step of smallest
//! norm (the pseudo-inverse by SVD): Newton converges to the equilibrium nearest the start in
//! those directions. Each step is shortened by halving until the residual's 2-norm decreases
//! (backtracking), so that a start far from the equilibrium (a pendulum a quarter turn away) does
//! not throw the iterates about. The modes are decided again at every iterate.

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

/// Shortest fraction of a Newton step the backtracking tries.
pub const MIN_STEP_LENGTH: f64 = 1e-6;

fn largest(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// The residual `ẋ` on `rows` at `x` with the modes a run under `policy` decides there (which may
/// project `x`), and its 2-norm.
fn residual_at<D: Dynamics>(
    system: &mut DriveSystem<D>,
    policy: SwitchingPolicy,
    t: f64,
    x: &mut [f64],
    rows: &[usize],
) -> Result<(Vec<f64>, f64), LinearizeError> {
    hold_modes(system, policy, t, x);
    let mut dx = vec![0.0; x.len()];
    system.derivative(t, x, &mut dx)?;
    let r: Vec<f64> = rows.iter().map(|&k| dx[k]).collect();
    let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    Ok((r, norm))
}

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
    let layout = *system.layout();
    let mut x = start.to_vec();
    x[layout.rates()].iter_mut().for_each(|v| *v = 0.0);
    // z = [q, i, θ_b]: every state but the rates, and but the backlash angles that are not free
    // (no gap: θ_b ≡ 0; c_s = 0: θ_b = clip(θ_d) is set by the mode update); residual rows:
    // every rate of change but dq/dt
    let gears = &system.drivetrain().gears;
    let free_backlash = |k: usize| gears[k].backlash > 0.0 && gears[k].damping > 0.0;
    let unknowns: Vec<usize> = layout
        .positions()
        .chain(layout.currents())
        .chain(
            (0..gears.len())
                .filter(|&k| free_backlash(k))
                .map(|k| layout.backlash_angle(k)),
        )
        .collect();
    let rows: Vec<usize> = (layout.rates().start..layout.dimension()).collect();
    let (mut residual, mut norm) = residual_at(system, policy, t, &mut x, &rows)?;
    let reference = largest(&residual).max(1.0);
    for iteration in 0..=MAX_ITERATIONS {
        if largest(&residual) <= RESIDUAL_TOLERANCE * reference {
            return Ok(Equilibrium {
                state: x,
                iterations: iteration,
                residual: largest(&residual),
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
            .solve(&DVector::from_column_slice(&residual), tolerance)
            .map_err(|e| LinearizeError::Singular(format!("Newton step: {e}")))?;
        // backtracking: halve the step until the residual's 2-norm decreases
        let mut length = 1.0;
        loop {
            let mut trial = x.clone();
            for (k, &u) in unknowns.iter().enumerate() {
                trial[u] -= length * step[k];
            }
            let (r, m) = residual_at(system, policy, t, &mut trial, &rows)?;
            if m < norm || length < MIN_STEP_LENGTH {
                (x, residual, norm) = (trial, r, m);
                break;
            }
            length *= 0.5;
        }
    }
    Err(LinearizeError::Singular(format!(
        "Newton's method did not reach an equilibrium in {MAX_ITERATIONS} iterations from the start state"
    )))
}
