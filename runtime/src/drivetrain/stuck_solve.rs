//! The column-replaced linear solve of the stuck joints, section 2.4.4 steps (i)-(v) and (2.106).
//!
//! `J q̈ = F + T_as`. Every stuck joint `s` is held (`q̈_s = 0`); its column of `J` is replaced by
//! the unit column `e_s` and its unknown becomes `T_outros,s`: the solve of
//! `A z = F + T_as(slipping joints)` gives the other joints' accelerations and, for each stuck
//! joint, `T_outros,s = F_s + T_as,s(slip terms) − Σ_{j not stuck} J_sj q̈_j`: every torque on the
//! joint but its own dry friction, the inertial coupling with the moving joints included. Any
//! number of joints may be stuck at once; all of them are held in the same solve (docs/conventions.md:
//! while one breaks away the others' `T_outros` are computed with it still held).

use super::linear_solve::solve_in_place;

/// Solves the column-replaced system. `mass_matrix` is `J` (n × n, column-major as nalgebra
/// stores it), `stuck[j]` the stuck set, `rhs` the right-hand side `F` with the slip friction of
/// the moving joints added. On return `z[j]` is `q̈_j` for a moving joint and `T_outros,j` for a
/// stuck one. `a` is scratch of length n². Err(k): singular at elimination column `k`.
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
