//! One step of an explicit Runge-Kutta method given by its Butcher tableau, with preallocated
//! stage buffers (no allocation per step).
//!
//! `k_i = F(t + c_i h, x + h Σ_{j<i} a_ij k_j)`, `x_new = x + h Σ_i b_i k_i`
//! (Hairer–Nørsett–Wanner, Solving ODEs I, section II.1, (1.8)).

use super::Stats;
use super::tableau::ButcherTableau;
use crate::system::{OdeSystem, RhsError};

/// Stage buffers of an explicit Runge-Kutta method for a state of fixed dimension.
#[derive(Clone, Debug)]
pub struct ExplicitRk {
    tableau: ButcherTableau,
    dimension: usize,
    /// `k_i` for stage `i` in `k[i d .. (i + 1) d]`.
    k: Vec<f64>,
    /// The argument of the current stage.
    x_stage: Vec<f64>,
}

impl ExplicitRk {
    /// Allocates the stage buffers for `tableau` and a state of length `dimension`.
    pub fn new(tableau: ButcherTableau, dimension: usize) -> ExplicitRk {
        ExplicitRk {
            tableau,
            dimension,
            k: vec![0.0; tableau.stages() * dimension],
            x_stage: vec![0.0; dimension],
        }
    }

    /// The tableau.
    pub fn tableau(&self) -> &ButcherTableau {
        &self.tableau
    }

    /// Stage derivative `k_i` of the last step.
    pub fn stage(&self, i: usize) -> &[f64] {
        &self.k[i * self.dimension..(i + 1) * self.dimension]
    }

    /// Mutable stage derivative `k_i` (to hand in a known `k_0 = F(t, x)`, e.g. FSAL).
    pub fn stage_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.k[i * self.dimension..(i + 1) * self.dimension]
    }

    /// Copies stage `from` into stage `to` (first-same-as-last reuse).
    pub fn copy_stage(&mut self, from: usize, to: usize) {
        let d = self.dimension;
        self.k.copy_within(from * d..(from + 1) * d, to * d);
    }

    /// Computes the stages of a step of size `h` from `(t, x)`. If `first_stage_known`, `k_0`
    /// already holds `F(t, x)` and is not re-evaluated.
    pub fn stages<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        first_stage_known: bool,
        stats: &mut Stats,
    ) -> Result<(), RhsError> {
        let d = self.dimension;
        let tab = self.tableau;
        for i in 0..tab.stages() {
            if i == 0 && first_stage_known {
                continue;
            }
            self.x_stage.copy_from_slice(x);
            for (j, &a) in tab.row(i).iter().enumerate() {
                if a == 0.0 {
                    continue;
                }
                let ha = h * a;
                let kj = &self.k[j * d..(j + 1) * d];
                for (xs, &kv) in self.x_stage.iter_mut().zip(kj) {
                    *xs += ha * kv;
                }
            }
            let (_, rest) = self.k.split_at_mut(i * d);
            system.derivative(t + tab.c[i] * h, &self.x_stage, &mut rest[..d])?;
            stats.rhs_evaluations += 1;
        }
        Ok(())
    }

    /// `out = x + h Σ_i w_i k_i` over the stages of the last step, for any weights `w`
    /// (the tableau's `b`, an error estimator, or dense-output weights).
    pub fn combine(&self, x: &[f64], h: f64, weights: &[f64], out: &mut [f64]) {
        out.copy_from_slice(x);
        let d = self.dimension;
        for (i, &w) in weights.iter().enumerate() {
            if w == 0.0 {
                continue;
            }
            let hw = h * w;
            for (o, &kv) in out.iter_mut().zip(&self.k[i * d..(i + 1) * d]) {
                *o += hw * kv;
            }
        }
    }

    /// A full step: `out = x + h Σ b_i k_i`.
    pub fn step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        out: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), RhsError> {
        self.stages(system, t, h, x, false, stats)?;
        let b = self.tableau.b;
        self.combine(x, h, b, out);
        Ok(())
    }
}
