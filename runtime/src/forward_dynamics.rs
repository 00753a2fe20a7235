//! Forward dynamics: `q̈ = J⁻¹ (Ξ + f)` by a Cholesky solve, never an explicit inverse
//! (flexible-manipulator paper (4.8) and step 7 of section 4.2).
//!
//! The paper solves (4.8) by LU decomposition. `J` is symmetric positive definite (DESIGN.md,
//! "Conventions"), so a Cholesky factorization does the same job in half the operations and
//! doubles as the check of that property: a `J` that is not positive definite is a wrong model or
//! a wrong derivation, and is reported as an error instead of being solved by a fallback.

use nalgebra::{Cholesky, DMatrix, DVector};

/// `J` was not positive definite, so `J q̈ = Ξ + f` has no physical solution.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("mass matrix J is not positive definite (Cholesky failed; diagonal {diagonal:?})")]
pub struct NotPositiveDefinite {
    /// The diagonal of the offending `J`, for the message.
    pub diagonal: Vec<f64>,
}

/// Preallocated solver of `J q̈ = Ξ + f`, (4.8).
#[derive(Clone, Debug)]
pub struct ForwardDynamics {
    /// Holds the copy of `J` that the factorization overwrites with its factor `L`.
    factor: DMatrix<f64>,
}

impl ForwardDynamics {
    /// A solver for `n` coordinates (allocates once).
    pub fn new(n: usize) -> ForwardDynamics {
        ForwardDynamics { factor: DMatrix::zeros(n, n) }
    }

    /// Writes `q̈` solving `J q̈ = Ξ + f` ((2.54), (4.8)). Reads only the lower triangle of `J`.
    /// No heap allocation when `J` is positive definite.
    #[doc(alias = "qdd")]
    pub fn solve(
        &mut self,
        mass_matrix: &DMatrix<f64>,
        generalized_torque: &[f64],
        bias: &DVector<f64>,
        accelerations: &mut DVector<f64>,
    ) -> Result<(), NotPositiveDefinite> {
        let n = self.factor.nrows();
        assert!(
            mass_matrix.nrows() == n && mass_matrix.ncols() == n && generalized_torque.len() == n && bias.len() == n && accelerations.len() == n,
            "forward dynamics built for {n} coordinates"
        );
        for i in 0..n {
            accelerations[i] = generalized_torque[i] + bias[i]; // Ξ + f, (4.8)
        }
        // The factorization consumes its matrix; take ours out (an empty matrix does not
        // allocate) and put it back after the solve.
        let mut factor = std::mem::replace(&mut self.factor, DMatrix::zeros(0, 0));
        factor.copy_from(mass_matrix);
        match Cholesky::new(factor) {
            Some(cholesky) => {
                cholesky.solve_mut(accelerations);
                self.factor = cholesky.unpack_dirty();
                Ok(())
            }
            None => {
                self.factor = DMatrix::zeros(n, n);
                Err(NotPositiveDefinite { diagonal: mass_matrix.diagonal().iter().copied().collect() })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_system_and_refuses_an_indefinite_one() {
        // J = [[4, 2], [2, 3]], Ξ + f = [2, 1] + [0, 1] = [2, 2]: q̈ = J⁻¹ [2, 2] = [1/4, 1/2]
        // (det 8, J⁻¹ = [[3, −2], [−2, 4]] / 8).
        let j = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 3.0]);
        let mut fd = ForwardDynamics::new(2);
        let mut qdd = DVector::zeros(2);
        fd.solve(&j, &[2.0, 1.0], &DVector::from_vec(vec![0.0, 1.0]), &mut qdd).unwrap();
        assert!((qdd[0] - 0.25).abs() < 1e-15 && (qdd[1] - 0.5).abs() < 1e-15, "{qdd}");
        let bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let err = fd.solve(&bad, &[0.0, 0.0], &DVector::zeros(2), &mut qdd).unwrap_err();
        assert!(err.to_string().contains("not positive definite"), "{err}");
        // and it still works afterwards
        fd.solve(&j, &[2.0, 1.0], &DVector::from_vec(vec![0.0, 1.0]), &mut qdd).unwrap();
        assert!((qdd[1] - 0.5).abs() < 1e-15);
    }
}
