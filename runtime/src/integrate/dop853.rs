//! DOP853: Dormand–Prince 8(5,3) with step-size control and dense output of order 7, as in
//! Hairer's `dop853.f` (Hairer–Nørsett–Wanner, *Solving ODEs I*, 2nd ed., section II.10).
//! Coefficients in [`super::dop853_tableau`].
//!
//! Error estimate (HNW I, section II.10): with `e5 = h Σ E5_i k_i` (fifth order) and
//! `e3 = h (Σ b_i k_i − Σ bhh_i k_i)` (third order), each component scaled by
//! `sc_i = atol_i + rtol_i max(|x_i|, |x_new,i|)`,
//! `err = |h| S5 / sqrt(d (S5 + 0.01 S3))`, `S5 = Σ (e5_i/(h sc_i))²`, `S3 = Σ (e3_i/(h sc_i))²`:
//! of order 8 asymptotically, with the third-order estimate guarding against an accidentally
//! small fifth-order one. Accepted when `err ≤ 1`.
//!
//! Step control as `dop853.f` with its defaults (`BETA = 0`, `FAC1 = 0.333`, `FAC2 = 6`,
//! `SAFE = 0.9`): `h_new = h / clip(err^(1/8) / 0.9, 1/6, 3)`, i.e. the step changes by a factor
//! in `[1/3, 6]`; after a rejection the next accepted step may not grow.
//!
//! Dense output of order 7: three more stages (13-15, using `F(t + h, x_new)` as stage 12), then
//! `x(t + θh) = r0 + θ(r1 + θ'(r2 + θ(r3 + θ'(r4 + θ(r5 + θ'(r6 + θ r7))))))`, `θ' = 1 − θ`,
//! `r0 = x`, `r1 = x_new − x`, `r2 = h k_0 − r1`, `r3 = r1 − h k_12 − r2`,
//! `r(4+m) = h Σ_j d_(4+m),j k_j`. Computed only when asked ([`Dop853::prepare_dense_output`]):
//! 3 evaluations, plus `F(t + h, x_new)`, which then also starts the next step.

use super::Stats;
use super::dop853_tableau::{A, A_EXTRA, B, C, C_EXTRA, DENSE, ERROR_5, STAGES, THIRD_ORDER};
use super::dormand_prince::{AdaptiveOptions, Attempt, tolerance};
use super::explicit_rk::ExplicitRk;
use super::tableau::ButcherTableau;
use crate::system::{OdeSystem, RhsError};

/// The main twelve-stage method as a Butcher tableau (order 8).
pub const DOP853: ButcherTableau = ButcherTableau {
    name: "dop853",
    order: 8,
    c: &C,
    a: &A,
    b: &B,
};

const SAFETY: f64 = 0.9;
/// Smallest and largest factor of one step-size change (`FAC1`, `FAC2` of `dop853.f`).
const FACTOR_MIN: f64 = 0.333;
const FACTOR_MAX: f64 = 6.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FirstStage {
    Unknown,
    /// `k_0` holds `F(t, x)` (after a rejection).
    InFirst,
    /// `k_new` holds `F(t, x)` of the next step's start (computed for the dense output).
    InNew,
}

/// Workspace and controller state of DOP853.
#[derive(Clone, Debug)]
pub struct Dop853 {
    rk: ExplicitRk,
    dimension: usize,
    x_old: Vec<f64>,
    x_new: Vec<f64>,
    t_old: f64,
    h: f64,
    /// Stages 12-15: `F(t + h, x_new)` and the three extra stages of the dense output.
    k_extra: Vec<f64>,
    x_stage: Vec<f64>,
    /// `r0 … r7` of the dense output, `r_m` in `dense[m d .. (m + 1) d]`.
    dense: Vec<f64>,
    /// The dense output of the last accepted step is computed.
    dense_ready: bool,
    first_stage: FirstStage,
    after_rejection: bool,
}

impl Dop853 {
    /// Allocates the buffers for a state of length `dimension`.
    pub fn new(dimension: usize) -> Dop853 {
        Dop853 {
            rk: ExplicitRk::new(DOP853, dimension),
            dimension,
            x_old: vec![0.0; dimension],
            x_new: vec![0.0; dimension],
            t_old: 0.0,
            h: 0.0,
            k_extra: vec![0.0; 4 * dimension],
            x_stage: vec![0.0; dimension],
            dense: vec![0.0; 8 * dimension],
            dense_ready: false,
            first_stage: FirstStage::Unknown,
            after_rejection: false,
        }
    }

    /// Forgets `F(t, x)` of the next step's start (the state or the modes changed).
    pub fn invalidate_first_stage(&mut self) {
        self.first_stage = FirstStage::Unknown;
    }

    /// `F(t, x)` at the start of the next attempt, into stage 0, unless known.
    pub fn first_stage_mut(&mut self) -> &mut [f64] {
        self.first_stage = FirstStage::InFirst;
        self.rk.stage_mut(0)
    }

    /// The end state of the last attempted step.
    pub fn new_state(&self) -> &[f64] {
        &self.x_new
    }

    /// Start time and size of the last attempted step.
    pub fn last_step(&self) -> (f64, f64) {
        (self.t_old, self.h)
    }

    /// Whether [`Dop853::dense_output`] is available for the last accepted step.
    pub fn dense_output_ready(&self) -> bool {
        self.dense_ready
    }

    fn stage(&self, j: usize) -> &[f64] {
        if j < STAGES {
            self.rk.stage(j)
        } else {
            let d = self.dimension;
            &self.k_extra[(j - STAGES) * d..(j - STAGES + 1) * d]
        }
    }

    /// Attempts a step of size `h` from `(t, x)`.
    pub fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        options: &AdaptiveOptions,
        stats: &mut Stats,
    ) -> Result<Attempt, RhsError> {
        let d = self.dimension;
        let known = match self.first_stage {
            FirstStage::Unknown => false,
            FirstStage::InFirst => true,
            FirstStage::InNew => {
                self.rk.stage_mut(0).copy_from_slice(&self.k_extra[..d]);
                true
            }
        };
        self.dense_ready = false;
        self.rk.stages(system, t, h, x, known, stats)?;
        self.x_old.copy_from_slice(x);
        self.t_old = t;
        self.h = h;
        self.rk.combine(x, h, &B, &mut self.x_new);
        let error_norm = self.error_norm(x, h, options);
        // k_0 is F(t, x) in either case: kept for a retry; after acceptance the next start is
        // x_new, whose F is not yet known.
        self.first_stage = FirstStage::InFirst;
        let fac11 = error_norm.powf(1.0 / 8.0);
        let accepted = error_norm <= 1.0;
        let next_step = if accepted {
            let mut factor = (SAFETY / fac11).clamp(FACTOR_MIN, FACTOR_MAX);
            if !factor.is_finite() || error_norm == 0.0 {
                factor = FACTOR_MAX;
            }
            if self.after_rejection {
                factor = factor.min(1.0);
            }
            self.after_rejection = false;
            self.first_stage = FirstStage::Unknown;
            h * factor
        } else {
            self.after_rejection = true;
            stats.rejected_steps += 1;
            h * (SAFETY / fac11).clamp(FACTOR_MIN, 1.0)
        };
        Ok(Attempt {
            error_norm,
            accepted,
            next_step,
        })
    }

    /// `err` of the module documentation.
    fn error_norm(&self, x: &[f64], h: f64, options: &AdaptiveOptions) -> f64 {
        let (mut s5, mut s3) = (0.0, 0.0);
        for i in 0..self.dimension {
            let sc = tolerance(&options.absolute_tolerance, i)
                + tolerance(&options.relative_tolerance, i) * x[i].abs().max(self.x_new[i].abs());
            let (mut e5, mut e3) = (0.0, 0.0);
            for j in 0..STAGES {
                let k = self.rk.stage(j)[i];
                e5 += ERROR_5[j] * k;
                e3 += B[j] * k;
            }
            for (j, w) in THIRD_ORDER {
                e3 -= w * self.rk.stage(j)[i];
            }
            s5 += (e5 / sc).powi(2);
            s3 += (e3 / sc).powi(2);
        }
        let mut denominator = s5 + 0.01 * s3;
        if denominator <= 0.0 {
            denominator = 1.0;
        }
        h.abs() * s5 * (1.0 / (self.dimension.max(1) as f64 * denominator)).sqrt()
    }

    /// Computes the dense output of the last accepted step: `F(t + h, x_new)` (which also
    /// starts the next step) and the three extra stages, with the modes of that step. Call
    /// right after the acceptance, before the modes change.
    pub fn prepare_dense_output<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        stats: &mut Stats,
    ) -> Result<(), RhsError> {
        if self.dense_ready {
            return Ok(());
        }
        let (d, h, t) = (self.dimension, self.h, self.t_old);
        system.derivative(t + h, &self.x_new, &mut self.k_extra[..d])?;
        stats.rhs_evaluations += 1;
        for (m, (row, c)) in A_EXTRA.iter().zip(C_EXTRA).enumerate() {
            self.x_stage.copy_from_slice(&self.x_old);
            for (j, &a) in row.iter().enumerate().take(STAGES + 1 + m) {
                if a != 0.0 {
                    for i in 0..d {
                        self.x_stage[i] += h * a * self.stage(j)[i];
                    }
                }
            }
            let (_, rest) = self.k_extra.split_at_mut((m + 1) * d);
            system.derivative(t + c * h, &self.x_stage, &mut rest[..d])?;
            stats.rhs_evaluations += 1;
        }
        for i in 0..d {
            let r1 = self.x_new[i] - self.x_old[i];
            let r2 = h * self.rk.stage(0)[i] - r1;
            self.dense[i] = self.x_old[i];
            self.dense[d + i] = r1;
            self.dense[2 * d + i] = r2;
            self.dense[3 * d + i] = r1 - h * self.k_extra[i] - r2;
            for (m, row) in DENSE.iter().enumerate() {
                let mut s = 0.0;
                for (j, &w) in row.iter().enumerate() {
                    if w != 0.0 {
                        s += w * self.stage(j)[i];
                    }
                }
                self.dense[(4 + m) * d + i] = h * s;
            }
        }
        self.dense_ready = true;
        self.first_stage = FirstStage::InNew;
        Ok(())
    }

    /// Dense output at `t_old + θ h`, `θ ∈ [0, 1]`, of the last accepted step (after
    /// [`Dop853::prepare_dense_output`]).
    pub fn dense_output(&self, theta: f64, out: &mut [f64]) {
        debug_assert!(self.dense_ready, "DOP853 dense output not prepared");
        let d = self.dimension;
        let r = |m: usize, i: usize| self.dense[m * d + i];
        let (s, s1) = (theta, 1.0 - theta);
        for (i, o) in out.iter_mut().enumerate().take(d) {
            let inner = r(4, i) + s * (r(5, i) + s1 * (r(6, i) + s * r(7, i)));
            *o = r(0, i) + s * (r(1, i) + s1 * (r(2, i) + s * (r(3, i) + s1 * inner)));
        }
    }
}
