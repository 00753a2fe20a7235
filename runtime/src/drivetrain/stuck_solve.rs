//! The stuck joints of section 2.4.4, steps (i)-(v), (2.99)-(2.106) whole: `T_outros` from the
//! column-replaced system, each stuck joint's `T_as` from it, and the accelerations.
//!
//! `J q̈ = F + T_as`. Every stuck joint `s` is held (`q̈_s = 0`); its column of `J` is replaced by
//! the unit column `e_s` and its unknown becomes `T_outros,s` (2.105): the solve of
//! `A z = F + T_as(slipping joints)` (2.106) gives the other joints' accelerations and, for each
//! stuck joint, `T_outros,s = F_s + T_as,s(slip terms) − Σ_{j not stuck} J_sj q̈_j`: every torque on
//! the joint but its own dry friction, the inertial coupling with the moving joints included. Any
//! number of joints may be stuck at once; all of them are held in the same solve
//! (docs/conventions.md: while one breaks away the others' `T_outros` are computed with it still
//! held).
//!
//! The simulator solves (2.106) by its block structure ([`StuckSolver`]): with the moving joints
//! M and the stuck joints S, the rows of M read `J_MM z_M = F_M` (the replaced columns `e_s` are
//! zero there) and the rows of S then give `z_s = F_s − J_sM z_M` directly. `J` is factored once,
//! with its rows and columns ordered M before S, so that the leading blocks of its `L D Lᵀ`
//! factors are `J_MM`'s: one factorization, which also proves `J` positive definite, serves the held
//! solve and the correction of the breaking-away joints. [`solve_with_stuck_joints`] is (2.106)
//! as the thesis writes it, the column-replaced matrix by Gaussian elimination
//! ([`super::linear_solve`]); the tests hold the two equal.

use nalgebra::DMatrix;

use super::friction::stuck_torque;
use super::linear_solve::solve_in_place;
use super::outputs::DriveOutputs;
use crate::constant_size::with_constant_size;
use crate::forward_dynamics::{factorize, substitute, substitute_leading};
use crate::model::JointFriction;

/// Why the accelerations with stuck joints could not be solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StuckSolveError {
    /// `J` has no `L D Lᵀ` factorization with positive pivots (then neither has `J_MM`: the
    /// column-replaced system is singular only with `J`).
    #[error("mass matrix J (2.121) not positive definite")]
    NotPositiveDefinite,
}

/// Preallocated workspace of the stuck joints' solve for `n` coordinates.
#[derive(Clone, Debug)]
pub struct StuckSolver {
    n: usize,
    /// The coordinates in solve order: the moving ones ascending, then the stuck ones.
    order: Vec<usize>,
    /// `J` in solve order, column-major (only the lower triangle is read).
    ordered: Vec<f64>,
    /// Its `L D Lᵀ` factors (`forward_dynamics`: `L` below the diagonal, `1 / D_ii` on it).
    factor: Vec<f64>,
    /// Right-hand sides in solve order.
    work: Vec<f64>,
}

impl StuckSolver {
    /// A solver for `n` coordinates (allocates once).
    pub fn new(n: usize) -> StuckSolver {
        StuckSolver {
            n,
            order: vec![0; n],
            ordered: vec![0.0; n * n],
            factor: vec![0.0; n * n],
            work: vec![0.0; n],
        }
    }

    /// `q̈` (2.121) with the stuck joints held, and their `T_outros` and `T_as` (2.99)-(2.104),
    /// into `out` (`acceleration`, `other_torque`, `breaking_away`, `dry_friction_torque`, and
    /// `generalized_torque` gains the stuck joints' `T_as`).
    ///
    /// `rhs` holds `F + T_as(slipping joints)` (the right-hand side of (2.106) with the stuck
    /// joints' `T_as` left out); `dry` are the indices into `friction` of the joints with dry
    /// friction, `qd` the rates.
    ///
    /// The column-replaced solve z gives `J [z_M; 0] = F − Σ_s T_outros,s e_s`, so with
    /// `r_s = T_as,s + T_outros,s`
    ///   `q̈ = J⁻¹ (F + Σ_s T_as,s e_s) = [z_M; 0] + J⁻¹ Σ_s r_s e_s`,
    /// which is (2.121) itself, written so that the stuck joints' accelerations come from the
    /// same solve as their `T_outros`: a joint held exactly (`r_s = 0`, i.e. `ω = 0` and no
    /// clipping) gets `q̈_s = 0` exactly and the moving joints exactly the accelerations the
    /// column-replaced solve implies; the second substitution runs only when some `r_s ≠ 0`.
    /// `J` is factored in every call, so that a `J` that is not positive definite is always
    /// reported. No allocation.
    #[allow(clippy::too_many_arguments)]
    pub fn accelerations(
        &mut self,
        mass_matrix: &DMatrix<f64>,
        stuck: &[bool],
        dry: &[usize],
        friction: &[JointFriction],
        qd: &[f64],
        rhs: &[f64],
        out: &mut DriveOutputs,
    ) -> Result<(), StuckSolveError> {
        let n = self.n;
        assert!(
            mass_matrix.nrows() == n
                && stuck.len() == n
                && rhs.len() == n
                && qd.len() == n
                && out.acceleration.len() == n,
            "stuck solve built for {n} coordinates"
        );
        let j = mass_matrix.as_slice();
        with_constant_size!(n, |n| self
            .solve_n(n, j, stuck, dry, friction, qd, rhs, out))
    }

    /// [`StuckSolver::accelerations`] for `n` coordinates (a constant up to 8, so that the
    /// loops unroll), `j` the column-major `J`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn solve_n(
        &mut self,
        n: usize,
        j: &[f64],
        stuck: &[bool],
        dry: &[usize],
        friction: &[JointFriction],
        qd: &[f64],
        rhs: &[f64],
        out: &mut DriveOutputs,
    ) -> Result<(), StuckSolveError> {
        let (j, stuck, rhs) = (&j[..n * n], &stuck[..n], &rhs[..n]);
        // solve order: the moving joints, then the stuck ones
        let mut next = 0;
        for k in 0..n {
            if !stuck[k] {
                self.order[next] = k;
                next += 1;
            }
        }
        let moving = next;
        for k in 0..n {
            if stuck[k] {
                self.order[next] = k;
                next += 1;
            }
        }
        let order = &self.order[..n];
        for b in 0..n {
            for a in b..n {
                self.ordered[b * n + a] = j[order[b] * n + order[a]];
            }
        }
        if !factorize(&self.ordered, n, &mut self.factor) {
            return Err(StuckSolveError::NotPositiveDefinite);
        }
        // z_M = J_MM⁻¹ F_M
        for (w, &k) in self.work.iter_mut().zip(&self.order[..moving]) {
            *w = rhs[k];
        }
        substitute_leading(&self.factor, n, moving, &mut self.work);
        out.acceleration.fill(0.0);
        for (&w, &k) in self.work.iter().zip(&self.order[..moving]) {
            out.acceleration[k] = w;
        }
        // z_s = F_s − J_sM z_M, then each stuck joint's T_as from its T_outros (2.99)-(2.104)
        let mut correct = false;
        self.work[moving..].fill(0.0);
        for &k in dry {
            let friction = &friction[k];
            let s = friction.joint;
            if stuck[s] {
                let coupling: f64 = self.order[..moving]
                    .iter()
                    .zip(&self.work[..moving])
                    .map(|(&m, z)| j[m * n + s] * z)
                    .sum();
                let t_outros = rhs[s] - coupling;
                let (t_as, away) = stuck_torque(friction, t_outros, qd[s]);
                out.other_torque[s] = t_outros;
                out.breaking_away[s] = away;
                out.dry_friction_torque[s] = t_as;
                out.generalized_torque[s] += t_as;
                let r = t_as + t_outros;
                if r != 0.0 {
                    let position = self.order[moving..].iter().position(|&o| o == s);
                    self.work[moving + position.expect("a stuck joint is in the stuck set")] = r;
                    correct = true;
                }
            }
        }
        if correct {
            // J⁻¹ Σ_s r_s e_s, in solve order
            self.work[..moving].fill(0.0);
            substitute(&self.factor, n, &mut self.work);
            for (&w, &k) in self.work.iter().zip(&self.order) {
                out.acceleration[k] += w;
            }
        }
        Ok(())
    }
}

/// The column-replaced solve (2.105)-(2.106) as the thesis writes it: the matrix with the stuck
/// joints' columns replaced by unit columns, by Gaussian elimination (the simulator uses the
/// block form of [`StuckSolver`]; the tests hold the two equal). `mass_matrix` is `J` (n × n, column-major as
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
    use proptest::prelude::*;

    /// The accelerations and `T_outros` by the literal column-replaced solve (2.106) and a
    /// separate solve with `J` of the correction, as the simulator computed them before the
    /// block form.
    fn literal(
        j: &DMatrix<f64>,
        stuck: &[bool],
        friction: &[JointFriction],
        qd: &[f64],
        rhs: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let n = stuck.len();
        let (mut a, mut z) = (vec![0.0; n * n], vec![0.0; n]);
        solve_with_stuck_joints(j.as_slice(), stuck, rhs, &mut a, &mut z).unwrap();
        let mut other = vec![0.0; n];
        let mut r = nalgebra::DVector::zeros(n);
        for f in friction.iter().filter(|f| stuck[f.joint]) {
            let s = f.joint;
            other[s] = z[s];
            let (t_as, _) = stuck_torque(f, z[s], qd[s]);
            r[s] = t_as + z[s];
            z[s] = 0.0;
        }
        let correction = j.clone().cholesky().unwrap().solve(&r);
        let accel = z
            .iter()
            .zip(correction.iter())
            .map(|(z, c)| z + c)
            .collect();
        (accel, other)
    }

    proptest! {
        /// The block form equals (2.106) as written, at roundoff, for any stuck set (none,
        /// some, all), with joints held, clipped and breaking away.
        #[test]
        fn block_form_equals_the_column_replaced_solve(
            n in 1usize..7,
            entries in prop::collection::vec(-1.0f64..1.0, 49),
            stuck_bits in 0u32..64,
            torques in prop::collection::vec(-2.0f64..2.0, 7),
            rates in prop::collection::vec(-1e-3f64..1e-3, 7),
            limits in prop::collection::vec(0.0f64..1.5, 7),
        ) {
            // J = A Aᵀ + I: symmetric positive definite
            let a = DMatrix::from_fn(n, n, |i, k| entries[i * 7 + k]);
            let j = &a * a.transpose() + DMatrix::identity(n, n);
            let stuck: Vec<bool> = (0..n).map(|k| stuck_bits & (1 << k) != 0).collect();
            let friction: Vec<JointFriction> = (0..n)
                .map(|k| JointFriction {
                    joint: k,
                    viscous: 0.0,
                    dynamic: 0.5 * limits[k],
                    static_max: limits[k],
                    stick_velocity: 1e-3,
                    numerical_damping: 0.5,
                })
                .collect();
            let dry: Vec<usize> = (0..n).collect();
            let (qd, rhs) = (&rates[..n], &torques[..n]);
            let mut out = DriveOutputs::new(n, 0, 0);
            StuckSolver::new(n)
                .accelerations(&j, &stuck, &dry, &friction, qd, rhs, &mut out)
                .unwrap();
            let (accel, other) = literal(&j, &stuck, &friction, qd, rhs);
            let scale = 1.0 + rhs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..n {
                prop_assert!((out.acceleration[k] - accel[k]).abs() <= 1e-12 * scale,
                    "q̈_{}: {} vs {}", k, out.acceleration[k], accel[k]);
                prop_assert!((out.other_torque[k] - other[k]).abs() <= 1e-12 * scale,
                    "T_outros_{}: {} vs {}", k, out.other_torque[k], other[k]);
            }
        }
    }

    /// `J = [[j00, 0.5], [0.5, 1]]` with joint 0 stuck at rest (`T_max = 2`), `F = [0, 3]`.
    fn one_of_two_held(j00: f64) -> (Result<(), StuckSolveError>, DriveOutputs) {
        let j = DMatrix::from_row_slice(2, 2, &[j00, 0.5, 0.5, 1.0]);
        let friction = [JointFriction {
            joint: 0,
            viscous: 0.0,
            dynamic: 1.0,
            static_max: 2.0,
            stick_velocity: 1e-3,
            numerical_damping: 0.5,
        }];
        let mut out = DriveOutputs::new(2, 0, 0);
        let (stuck, rates, rhs) = ([true, false], [0.0, 0.0], [0.0, 3.0]);
        let result =
            StuckSolver::new(2).accelerations(&j, &stuck, &[0], &friction, &rates, &rhs, &mut out);
        (result, out)
    }

    #[test]
    fn a_joint_held_exactly_has_zero_acceleration_and_the_rest_the_reduced_solve() {
        // J_00 = 2: q̈_1 = 3 / J_11 = 3, T_outros = 0 − 0.5·3 = −1.5 (|T_outros| < T_max),
        // T_as = 1.5, q̈_0 = 0 exactly
        let (result, out) = one_of_two_held(2.0);
        result.unwrap();
        assert_eq!(out.acceleration, [0.0, 3.0]);
        assert_eq!(out.other_torque[0], -1.5);
        assert_eq!(out.dry_friction_torque[0], 1.5);
        assert!(!out.breaking_away[0]);
    }

    #[test]
    fn a_mass_matrix_that_is_not_positive_definite_is_reported() {
        // J_00 = 0.2: det J = 0.2 − 0.25 < 0, though J_MM = J_11 = 1 is positive
        let (result, _) = one_of_two_held(0.2);
        assert_eq!(result, Err(StuckSolveError::NotPositiveDefinite));
    }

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
