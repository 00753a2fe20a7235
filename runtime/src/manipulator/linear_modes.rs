//! Natural frequencies of a mechanism with elastic joints, linearized about a configuration at
//! rest: `J δq̈ + K δq = 0` with `K = −∂(f + T_spring)/∂q` at `q̇ = 0` (symmetric at an equilibrium
//! such as the hanging structure `q = 0`), so `ω²` are the eigenvalues of `L⁻¹ K L⁻ᵀ`, `J = L Lᵀ`.
//!
//! The fastest mode sets the step of explicit integrators: an undamped mode has its eigenvalues
//! `±iω` on the imaginary axis, and a method is stable for it only while `ω h` stays inside the
//! method's imaginary stability interval ([`super::imaginary_stability_limit`]).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::dynamics::{BaseMotion, Dynamics};
use crate::model::Spring;

/// Relative step of the central differences of `f` (rad).
const DIFFERENCE_STEP: f64 = 1e-6;

/// The mass matrix has no Cholesky factor with an inverse at the linearization point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("mass matrix J is not positive definite at the linearization point")]
pub struct NotPositiveDefinite;

/// `ω_k²` (rad²/s², ascending) of the linearization about `q0` at rest with the base `base` fixed in
/// that motion. A negative value marks an unstable direction (an inverted configuration).
/// Allocates: for reports, not for hot paths.
pub fn natural_frequencies<D: Dynamics + ?Sized>(
    dynamics: &mut D,
    springs: &[Spring],
    q0: &[f64],
    base: &BaseMotion,
) -> Result<Vec<f64>, NotPositiveDefinite> {
    let n = dynamics.dof();
    assert_eq!(q0.len(), n, "one coordinate per degree of freedom");
    let zeros = vec![0.0; n];
    let mut j = DMatrix::zeros(n, n);
    let mut scratch = DMatrix::zeros(n, n);
    let (mut f_plus, mut f_minus) = (DVector::zeros(n), DVector::zeros(n));
    dynamics.mass_matrix_and_bias(q0, &zeros, base, &mut j, &mut f_plus);
    // K column k: −(g(q + h e_k) − g(q − h e_k)) / 2h with g = f + T_spring
    let mut k_matrix = DMatrix::zeros(n, n);
    let mut q = q0.to_vec();
    for k in 0..n {
        q[k] = q0[k] + DIFFERENCE_STEP;
        dynamics.mass_matrix_and_bias(&q, &zeros, base, &mut scratch, &mut f_plus);
        q[k] = q0[k] - DIFFERENCE_STEP;
        dynamics.mass_matrix_and_bias(&q, &zeros, base, &mut scratch, &mut f_minus);
        q[k] = q0[k];
        for i in 0..n {
            k_matrix[(i, k)] = -(f_plus[i] - f_minus[i]) / (2.0 * DIFFERENCE_STEP);
        }
    }
    for s in springs {
        k_matrix[(s.joint, s.joint)] += s.stiffness; // −∂(−k θ)/∂θ
    }
    let k_matrix = (&k_matrix + k_matrix.transpose()) * 0.5;
    let l = nalgebra::Cholesky::new(j).ok_or(NotPositiveDefinite)?.l();
    let l_inv = l.try_inverse().ok_or(NotPositiveDefinite)?;
    let s = &l_inv * k_matrix * l_inv.transpose();
    let mut w2: Vec<f64> = SymmetricEigen::new((&s + s.transpose()) * 0.5)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    w2.sort_by(f64::total_cmp);
    Ok(w2)
}
