//! Forward dynamics: `q̈ = J⁻¹ (Ξ + f)` by an `L D Lᵀ` solve, never an explicit inverse
//! (flexible-manipulator paper (4.8) and step 7 of section 4.2).
//!
//! The paper solves (4.8) by LU decomposition. `J` is symmetric positive definite (docs/conventions.md,
//! "Conventions"), so a symmetric factorization (`L D Lᵀ`, Cholesky's without square roots)
//! does the same job in half the operations and doubles as the check of that property: a `J`
//! that is not positive definite is a wrong model or
//! a wrong derivation, and is reported as an error instead of being solved by a fallback.

use nalgebra::{DMatrix, DVector};

use crate::constant_size::with_constant_size;

/// `J` was not positive definite, so `J q̈ = Ξ + f` has no physical solution.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("mass matrix J is not positive definite (a pivot of L D Lᵀ ≤ 0; diagonal {diagonal:?})")]
pub struct NotPositiveDefinite {
    /// The diagonal of the offending `J`, for the message.
    pub diagonal: Vec<f64>,
}

/// Preallocated solver of `J q̈ = Ξ + f`, (4.8).
#[derive(Clone, Debug)]
pub struct ForwardDynamics {
    n: usize,
    /// The factors of the last `J = L D Lᵀ`, row-major: `L` below the diagonal, `1 / D_ii` on it.
    factor: Vec<f64>,
}

impl ForwardDynamics {
    /// A solver for `n` coordinates (allocates once).
    pub fn new(n: usize) -> ForwardDynamics {
        ForwardDynamics {
            n,
            factor: vec![0.0; n * n],
        }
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
        let n = self.n;
        assert!(
            mass_matrix.nrows() == n
                && mass_matrix.ncols() == n
                && generalized_torque.len() == n
                && bias.len() == n
                && accelerations.len() == n,
            "forward dynamics built for {n} coordinates"
        );
        for i in 0..n {
            accelerations[i] = generalized_torque[i] + bias[i]; // Ξ + f, (4.8)
        }
        self.solve_in_place(mass_matrix, accelerations.as_mut_slice())
    }

    /// Solves `J y = b` in place: `rhs` holds `b` on entry and `y` on return. Reads only the
    /// lower triangle of `J`. No heap allocation when `J` is positive definite.
    pub fn solve_in_place(
        &mut self,
        mass_matrix: &DMatrix<f64>,
        rhs: &mut [f64],
    ) -> Result<(), NotPositiveDefinite> {
        let n = self.n;
        assert!(
            mass_matrix.nrows() == n && mass_matrix.ncols() == n && rhs.len() == n,
            "forward dynamics built for {n} coordinates"
        );
        if !factorize(mass_matrix.as_slice(), n, &mut self.factor) {
            return Err(NotPositiveDefinite {
                diagonal: mass_matrix.diagonal().iter().copied().collect(),
            });
        }
        substitute(&self.factor, n, rhs);
        Ok(())
    }
}

/// Factorization `J = L D Lᵀ` (row by row; `L` unit lower triangular, `D` diagonal) of the
/// column-major `j` (nalgebra's storage; `J_ik = j[k n + i]`, only `i ≥ k` read) into the
/// row-major `l`: `L` strictly below the diagonal, `1 / D_ii` on it. False when a pivot
/// `D_ii = J_ii − Σ_k L_ik² D_kk` is not positive (or not a number): `J` is not positive
/// definite.
///
/// The square-root-free form with reciprocal pivots (was: Cholesky, `J = L Lᵀ`): a square root
/// and a division per row are a chain of dependent long-latency operations through the whole
/// factorization, and the substitutions divided once more per row, twice; here one division
/// per row, none in the substitutions (`perf` put the 4 × 4 factorization and solve of the
/// gimbal at 70 % of its `J + f`).
pub(crate) fn factorize(j: &[f64], n: usize, l: &mut [f64]) -> bool {
    with_constant_size!(n, |n| factorize_n(j, n, l))
}

#[inline(always)]
fn factorize_n(j: &[f64], n: usize, l: &mut [f64]) -> bool {
    let (j, l) = (&j[..n * n], &mut l[..n * n]);
    for i in 0..n {
        let (done, rest) = l.split_at_mut(i * n);
        let row_i = &mut rest[..n];
        // a_ik = L_ik D_kk = J_ik − Σ_{m<k} a_im L_km, kept in the row first
        for k in 0..i {
            let row_k = &done[k * n..k * n + k];
            let dot: f64 = row_i[..k].iter().zip(row_k).map(|(a, l)| a * l).sum();
            row_i[k] = j[k * n + i] - dot;
        }
        // L_ik = a_ik / D_kk and D_ii = J_ii − Σ_k a_ik L_ik
        let mut pivot = j[i * n + i];
        for k in 0..i {
            let a = row_i[k];
            let l_ik = a * done[k * n + k];
            pivot -= a * l_ik;
            row_i[k] = l_ik;
        }
        if !(pivot > 0.0) {
            return false;
        }
        row_i[i] = 1.0 / pivot;
    }
    true
}

/// Solves `L D Lᵀ y = b` in place: forward substitution with `L`, the scaling by `D⁻¹`, back
/// substitution with `Lᵀ`.
pub(crate) fn substitute(l: &[f64], n: usize, b: &mut [f64]) {
    with_constant_size!(n, |n| substitute_n(l, n, n, b))
}

/// Solves `L_m D_m L_mᵀ y = b` in place for the leading `m × m` blocks of the n × n factor `l`
/// (row-major, stride `n`), `b` of length `m`: the factors of a leading principal submatrix of
/// `J` are the leading blocks of `J`'s own.
pub(crate) fn substitute_leading(l: &[f64], n: usize, m: usize, b: &mut [f64]) {
    assert!(m <= n && l.len() >= n * n && b.len() >= m);
    with_constant_size!(m, |m| substitute_n(l, n, m, b))
}

/// The substitutions with the leading `m × m` blocks of the row-major factor `l` of stride `n`.
#[inline(always)]
fn substitute_n(l: &[f64], n: usize, m: usize, b: &mut [f64]) {
    let b = &mut b[..m];
    for i in 0..m {
        let row = &l[i * n..i * n + i];
        let dot: f64 = row.iter().zip(&b[..i]).map(|(a, y)| a * y).sum();
        b[i] -= dot;
    }
    for (i, y) in b.iter_mut().enumerate() {
        *y *= l[i * n + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Random symmetric positive definite `J = A Aᵀ + n I` of every size through the constant
    /// sizes and past them: `J y = b` solved to within 1e-12 relative (its condition is below
    /// ~10), and the leading-block solve equal to a solve with the leading block itself.
    #[test]
    fn solves_random_positive_definite_systems_and_their_leading_blocks() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for n in 1..=12 {
            for _ in 0..20 {
                let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
                let j = &a * a.transpose() + DMatrix::identity(n, n) * n as f64;
                let b: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let mut y = b.clone();
                ForwardDynamics::new(n).solve_in_place(&j, &mut y).unwrap();
                let residual = &j * DVector::from_column_slice(&y) - DVector::from_column_slice(&b);
                assert!(residual.amax() < 1e-12 * j.amax(), "n = {n}: {residual}");
                let mut factor = vec![0.0; n * n];
                assert!(factorize(j.as_slice(), n, &mut factor));
                for m in 1..=n {
                    let mut lead = b[..m].to_vec();
                    substitute_leading(&factor, n, m, &mut lead);
                    let mut alone = b[..m].to_vec();
                    let block = j.view((0, 0), (m, m)).clone_owned();
                    ForwardDynamics::new(m)
                        .solve_in_place(&block, &mut alone)
                        .unwrap();
                    assert_eq!(lead, alone, "n = {n}, m = {m}");
                }
            }
        }
    }

    #[test]
    fn solves_a_known_system_and_refuses_an_indefinite_one() {
        // J = [[4, 2], [2, 3]], Ξ + f = [2, 1] + [0, 1] = [2, 2]: q̈ = J⁻¹ [2, 2] = [1/4, 1/2]
        // (det 8, J⁻¹ = [[3, −2], [−2, 4]] / 8).
        let j = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 3.0]);
        let mut fd = ForwardDynamics::new(2);
        let mut qdd = DVector::zeros(2);
        fd.solve(
            &j,
            &[2.0, 1.0],
            &DVector::from_vec(vec![0.0, 1.0]),
            &mut qdd,
        )
        .unwrap();
        assert!(
            (qdd[0] - 0.25).abs() < 1e-15 && (qdd[1] - 0.5).abs() < 1e-15,
            "{qdd}"
        );
        let bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let err = fd
            .solve(&bad, &[0.0, 0.0], &DVector::zeros(2), &mut qdd)
            .unwrap_err();
        assert!(err.to_string().contains("not positive definite"), "{err}");
        // and it still works afterwards
        fd.solve(
            &j,
            &[2.0, 1.0],
            &DVector::from_vec(vec![0.0, 1.0]),
            &mut qdd,
        )
        .unwrap();
        assert!((qdd[1] - 0.5).abs() < 1e-15);
    }
}
