//! Mechanical energy of a mechanism with elastic joints: `E = K + U + ½ Σ k (θ − θ_rest)²`.
//!
//! `K` and `U` come from the [`Dynamics`] backend; the springs (the passive joints of the
//! flexible-manipulator paper, (4.5)) are the drivetrain's. Without friction, external torques or
//! base motion, `E` is a first integral of the motion.

use crate::dynamics::{BaseMotion, Dynamics};
use crate::model::Spring;

/// `½ Σ k (q_j − rest)²` over the springs, J (the elastic energy of (4.5)).
pub fn spring_energy(springs: &[Spring], q: &[f64]) -> f64 {
    springs
        .iter()
        .map(|s| 0.5 * s.stiffness * (q[s.joint] - s.rest).powi(2))
        .sum()
}

/// `K + U + ½ Σ k θ²` at `(q, q̇)` and base motion, J.
pub fn mechanical_energy<D: Dynamics + ?Sized>(
    dynamics: &mut D,
    springs: &[Spring],
    q: &[f64],
    qd: &[f64],
    base: &BaseMotion,
) -> f64 {
    let e = dynamics.energies(q, qd, base);
    e.kinetic + e.potential + spring_energy(springs, q)
}
