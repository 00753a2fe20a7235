//! The stuck joints of section 2.4.4, steps (i)-(v), (2.99)-(2.106) whole: `T_outros` by the
//! column-replaced solve, each stuck joint's `T_as` from it, and the accelerations.
//!
//! `J q̈ = F + T_as`. Every stuck joint `s` is held (`q̈_s = 0`); its column of `J` is replaced by
//! the unit column `e_s` and its unknown becomes `T_outros,s` (2.105): the solve of
//! `A z = F + T_as(slipping joints)` (2.106) gives the other joints' accelerations and, for each
//! stuck joint, `T_outros,s = F_s + T_as,s(slip terms) − Σ_{j not stuck} J_sj q̈_j`: every torque on
//! the joint but its own dry friction, the inertial coupling with the moving joints included. Any
//! number of joints may be stuck at once; all of them are held in the same solve
//! (docs/conventions.md: while one breaks away the others' `T_outros` are computed with it still
//! held). The column-replaced matrix is not symmetric: it is solved by Gaussian elimination
//! ([`super::linear_solve`]); `J` itself by its Cholesky factor ([`ForwardDynamics`]).

use nalgebra::DMatrix;

use super::friction::stuck_torque;
use super::linear_solve::solve_in_place;
use super::outputs::DriveOutputs;
use crate::forward_dynamics::ForwardDynamics;
use crate::model::JointFriction;

/// Why the accelerations with stuck joints could not be solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StuckSolveError {
    /// The column-replaced matrix of (2.106) is singular (at elimination column `column`).
    #[error("column-replaced system of the stuck joints (2.106) is singular")]
    ColumnReplacedSingular { column: usize },
    /// `J` has no Cholesky factor.
    #[error("mass matrix J (2.121) not positive definite")]
    NotPositiveDefinite,
}

/// `q̈` (2.121) with the stuck joints held, and their `T_outros` and `T_as` (2.99)-(2.104),
/// into `out` (`acceleration`, `other_torque`, `breaking_away`, `dry_friction_torque`, and
/// `generalized_torque` gains the stuck joints' `T_as`).
///
/// `rhs` holds `F + T_as(slipping joints)` (the right-hand side of (2.106) with the stuck
/// joints' `T_as` left out) and is scratch afterwards; `dry` are the indices into `friction` of
/// the joints with dry friction, `qd` the rates; `scratch` has n² entries.
///
/// The column-replaced solve z gives `J [z_M; 0] = F − Σ_s T_outros,s e_s` (rows of the moving
/// joints M and of the stuck joints s), so with `r_s = T_as,s + T_outros,s`
///   `q̈ = J⁻¹ (F + Σ_s T_as,s e_s) = [z_M; 0] + J⁻¹ Σ_s r_s e_s`,
/// which is (2.121) itself, written so that the stuck joints' accelerations come from the same
/// solve as their `T_outros`: a joint held exactly (`r_s = 0`, i.e. `ω = 0` and no clipping)
/// gets `q̈_s = 0` exactly and the moving joints exactly the accelerations the column-replaced
/// solve implies. A separate solve of `J q̈ = F + T_as` would leave roundoff in `q̈_s`, which
/// grows when μ violates the (2.104) rule. `J` is factored even when every `r_s` is 0, so that
/// a `J` that is not positive definite is always reported. No allocation.
#[allow(clippy::too_many_arguments)]
pub fn accelerations_with_stuck_joints(
    mass_matrix: &DMatrix<f64>,
    stuck: &[bool],
    dry: &[usize],
    friction: &[JointFriction],
    qd: &[f64],
    rhs: &mut [f64],
    scratch: &mut [f64],
    forward: &mut ForwardDynamics,
    out: &mut DriveOutputs,
) -> Result<(), StuckSolveError> {
    solve_with_stuck_joints(
        mass_matrix.as_slice(),
        stuck,
        rhs,
        scratch,
        &mut out.acceleration,
    )
    .map_err(|column| StuckSolveError::ColumnReplacedSingular { column })?;
    rhs.fill(0.0);
    for &k in dry {
        let friction = &friction[k];
        let j = friction.joint;
        if stuck[j] {
            let t_outros = out.acceleration[j];
            let (t_as, away) = stuck_torque(friction, t_outros, qd[j]);
            out.other_torque[j] = t_outros;
            out.breaking_away[j] = away;
            out.dry_friction_torque[j] = t_as;
            out.generalized_torque[j] += t_as;
            out.acceleration[j] = 0.0;
            rhs[j] = t_as + t_outros;
        }
    }
    forward
        .solve_in_place(mass_matrix, rhs)
        .map_err(|_| StuckSolveError::NotPositiveDefinite)?;
    for (a, r) in out.acceleration.iter_mut().zip(rhs.iter()) {
        *a += r;
    }
    Ok(())
}

/// The column-replaced solve (2.105)-(2.106). `mass_matrix` is `J` (n × n, column-major as
/// nalgebra stores it), `stuck[j]` the stuck set, `rhs` the right-hand side `F` with the slip
/// friction of the moving joints added. On return `z[j]` is `q̈_j` for a moving joint and
/// `T_outros,j` for a stuck one. `a` is scratch of length n². Err(k): singular at elimination
/// column `k`.
#[doc(alias = "2.106")]
pub fn solve_with_stuck_joints(
    mass_matrix: &[f64],
    stuck: &[bool],
    rhs: &[f64],
    a: &mut [f64],
    z: &mut [f64],
) -> Result<(), usize> {
    let n = stuck.len();
    for i in 0..n {
        for j in 0..n {
            a[i * n + j] = if stuck[j] {
                if i == j { 1.0 } else { 0.0 }
            } else {
                mass_matrix[j * n + i]
            };
        }
    }
    z.copy_from_slice(rhs);
    solve_in_place(a, z, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_stuck_joint_of_two_feels_the_coupling() {
        // J = [[2, 0.5], [0.5, 1]], joint 0 stuck, F = [0, τ = 3]:
        // row 1: 1·q̈_1 = 3 → q̈_1 = 3; row 0: T_outros + 0.5·3 = 0 → T_outros = −1.5
        let j = [2.0, 0.5, 0.5, 1.0];
        let mut a = [0.0; 4];
        let mut z = [0.0; 2];
        solve_with_stuck_joints(&j, &[true, false], &[0.0, 3.0], &mut a, &mut z).unwrap();
        assert!(
            (z[0] + 1.5).abs() < 1e-14 && (z[1] - 3.0).abs() < 1e-14,
            "{z:?}"
        );
    }

    #[test]
    fn all_joints_stuck_gives_the_torques_themselves() {
        let j = [2.0, 0.5, 0.5, 1.0];
        let mut a = [0.0; 4];
        let mut z = [0.0; 2];
        solve_with_stuck_joints(&j, &[true, true], &[0.7, -0.2], &mut a, &mut z).unwrap();
        assert_eq!(z, [0.7, -0.2]);
    }
}
