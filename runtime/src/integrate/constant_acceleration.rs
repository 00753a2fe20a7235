//! The constant-acceleration step of the flexible-manipulator paper, (4.9a)-(4.9b), for the
//! second-order part of `x = [q, q̇, z]`, with explicit Euler for the first-order part `z`.
//!
//! With `q̈(t)` held constant over `[t, t + Δt]`:
//! `q̇(t + Δt) = q̇(t) + Δt q̈(t)` (4.9a), `q(t + Δt) = q(t) + Δt q̇(t) + Δt²/2 q̈(t)` (4.9b),
//! `z(t + Δt) = z(t) + Δt ż(t)`.
//!
//! Order: one evaluation per step; the global order is **1**, like Euler. The position update
//! matches the Taylor series of `q` to `Δt²` (local error `O(Δt³)`), but the velocity update
//! (4.9a) is Euler's: its local error is `Δt²/2 q⃛ = O(Δt²)`, which accumulates to `O(Δt)` over
//! a fixed horizon and feeds back into `q` through `q̇` (and into `q̈` through the state), so
//! both `q` and `q̇` carry `O(Δt)` global error. It is exact when `q̈` is constant along the
//! solution (free fall), which Euler is not for `q`.

use super::Stats;
use crate::system::{OdeSystem, RhsError};

/// Buffer of the constant-acceleration step (the derivative at the start of the step).
#[derive(Clone, Debug)]
pub struct ConstantAcceleration {
    dx: Vec<f64>,
}

impl ConstantAcceleration {
    /// Allocates the buffer for a state of length `dimension`.
    pub fn new(dimension: usize) -> ConstantAcceleration {
        ConstantAcceleration {
            dx: vec![0.0; dimension],
        }
    }

    /// One step of size `h` from `(t, x)` into `out`, (4.9a)-(4.9b).
    #[doc(alias = "4.9")]
    pub fn step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        out: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), RhsError> {
        let n = system.second_order_dimension();
        system.derivative(t, x, &mut self.dx)?;
        stats.rhs_evaluations += 1;
        let (q, rest) = x.split_at(n);
        let qd = &rest[..n];
        let qdd = &self.dx[n..2 * n];
        for i in 0..n {
            out[i] = q[i] + h * qd[i] + 0.5 * h * h * qdd[i]; // (4.9b)
            out[n + i] = qd[i] + h * qdd[i]; // (4.9a)
        }
        for i in 2 * n..x.len() {
            out[i] = x[i] + h * self.dx[i]; // Euler on z
        }
        Ok(())
    }
}
