//! Dense linear solve `A x = b` by Gaussian elimination with partial pivoting, in place.
//!
//! The column-replaced system of the stuck joints (2.106) as the thesis writes it, whose matrix
//! is not symmetric ([`super::stuck_solve::solve_with_stuck_joints`]): the reference the tests
//! hold the simulator's block solve to ([`super::stuck_solve::StuckSolver`]). `J` itself is
//! solved by its `L D Lᵀ` factors, [`crate::forward_dynamics`]. No allocation: the caller owns
//! `a` and `b`.

use crate::constant_size::with_constant_size;

/// Relative pivot threshold: a pivot below `PIVOT_TOLERANCE · max|A|` counts as singular.
const PIVOT_TOLERANCE: f64 = 1e-13;

/// Solves `A x = b` for `x`, overwriting `b` with `x` and `a` with its eliminated form.
///
/// `a` is n × n, row-major (`a[i * n + j] = A_ij`). Returns `Err(k)` when elimination column `k`
/// has no usable pivot (the matrix is singular to working precision) or holds a non-finite entry.
pub fn solve_in_place(a: &mut [f64], b: &mut [f64], n: usize) -> Result<(), usize> {
    debug_assert_eq!(a.len(), n * n);
    debug_assert_eq!(b.len(), n);
    with_constant_size!(n, |n| solve_n(a, b, n))
}

#[inline(always)]
fn solve_n(a: &mut [f64], b: &mut [f64], n: usize) -> Result<(), usize> {
    let (a, b) = (&mut a[..n * n], &mut b[..n]);
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if !scale.is_finite() {
        return Err(0);
    }
    let tiny = PIVOT_TOLERANCE * scale;
    for k in 0..n {
        // pivot row: largest |a_ik| for i >= k
        let mut p = k;
        for i in k + 1..n {
            if a[i * n + k].abs() > a[p * n + k].abs() {
                p = i;
            }
        }
        let pivot = a[p * n + k];
        if !(pivot.abs() > tiny) {
            return Err(k);
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
        }
        for i in k + 1..n {
            let factor = a[i * n + k] / pivot;
            if factor != 0.0 {
                a[i * n + k] = 0.0;
                for j in k + 1..n {
                    a[i * n + j] -= factor * a[k * n + j];
                }
                b[i] -= factor * b[k];
            }
        }
    }
    // back substitution
    for k in (0..n).rev() {
        let mut s = b[k];
        for j in k + 1..n {
            s -= a[k * n + j] * b[j];
        }
        b[k] = s / a[k * n + k];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_system_that_needs_pivoting() {
        // A = [[0, 2, 1], [1, 1, 0], [3, 0, 1]], x = [1, -2, 3] → b = A x = [-1, -1, 6]
        let mut a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let mut b = [-1.0, -1.0, 6.0];
        solve_in_place(&mut a, &mut b, 3).unwrap();
        for (x, e) in b.iter().zip([1.0, -2.0, 3.0]) {
            assert!((x - e).abs() < 1e-14, "{x} vs {e}");
        }
    }

    #[test]
    fn singular_matrix_is_reported_with_its_column() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        let mut b = [1.0, 1.0];
        assert_eq!(solve_in_place(&mut a, &mut b, 2), Err(1));
    }
}
