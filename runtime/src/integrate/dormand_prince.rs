//! Dormand–Prince 5(4) with a PI step-size controller and Shampine's dense output.
//!
//! The fifth-order solution is propagated (local extrapolation); the embedded fourth-order one
//! only estimates the local error, `e = h Σ (b_i − b̂_i) k_i`, measured in the scaled RMS norm
//! `err = sqrt(1/d Σ (e_i / sc_i)²)`, `sc_i = atol_i + rtol_i max(|x_i|, |x_new,i|)`
//! (Hairer–Nørsett–Wanner, Solving ODEs I, 2nd ed., section II.4). A step is accepted when
//! `err ≤ 1`.
//!
//! Step size: the PI controller of K. Gustafsson ("Control theoretic techniques for stepsize
//! selection in explicit Runge-Kutta methods", ACM TOMS 17 (1991) 533-554; HNW I section II.4
//! and Hairer–Wanner, Solving ODEs II, section IV.2):
//! `h_new = h · safety · err_n^(−α) · err_(n−1)^β` with `α = 0.7/5`, `β = 0.4/5`, the factor
//! clipped to `[0.2, 10]`; after a rejection, `h_new = h · max(0.2, safety · err^(−1/5))` and
//! the next accepted step may not grow.
//!
//! Dense output (Shampine 1986, as in Hairer's DOPRI5), for `θ ∈ [0, 1]`:
//! `x(t + θh) ≈ r1 + θ (r2 + (1 − θ)(r3 + θ (r4 + (1 − θ) r5)))` with `r1 = x`,
//! `r2 = x_new − x`, `r3 = h k_1 − r2`, `r4 = r2 − h k_7 − r3`, `r5 = h Σ d_i k_i`.
//! It interpolates `x`, `x_new` and both end slopes, fourth order in between.

use super::Stats;
use super::explicit_rk::ExplicitRk;
use super::tableau::{DORMAND_PRINCE_5, DORMAND_PRINCE_5_DENSE, DORMAND_PRINCE_5_ERROR};
use crate::system::{OdeSystem, RhsError};

/// Safety factor of the step-size proposal.
const SAFETY: f64 = 0.9;
/// Smallest and largest factor by which one step may change the step size.
const FACTOR_MIN: f64 = 0.2;
const FACTOR_MAX: f64 = 10.0;
/// Gustafsson's PI exponents for an error estimate of order 5 (`k = 5`).
const ALPHA: f64 = 0.7 / 5.0;
const BETA: f64 = 0.4 / 5.0;

/// Tolerances and step limits of an adaptive method.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveOptions {
    /// Absolute tolerance `atol_i`, one value for all components or one per component.
    pub absolute_tolerance: Vec<f64>,
    /// Relative tolerance `rtol_i`, one value for all components or one per component.
    pub relative_tolerance: Vec<f64>,
    /// Smallest step the controller may ask for (s); below it the integration fails.
    pub min_step: f64,
    /// Largest step (s).
    pub max_step: f64,
}

impl Default for AdaptiveOptions {
    /// `atol = 1e-9`, `rtol = 1e-6` for every component (the defaults of scenario files).
    fn default() -> AdaptiveOptions {
        AdaptiveOptions::uniform(1e-9, 1e-6)
    }
}

impl AdaptiveOptions {
    /// Same absolute and relative tolerance for every component, steps in `[1e-14, ∞)`.
    pub fn uniform(absolute: f64, relative: f64) -> AdaptiveOptions {
        AdaptiveOptions {
            absolute_tolerance: vec![absolute],
            relative_tolerance: vec![relative],
            min_step: 1e-14,
            max_step: f64::INFINITY,
        }
    }

    /// Checks the options for a state of length `dimension`; the error names the field, the
    /// value and the reason.
    pub fn validate(&self, dimension: usize) -> Result<(), OptionsError> {
        for (name, v) in [
            ("absolute_tolerance", &self.absolute_tolerance),
            ("relative_tolerance", &self.relative_tolerance),
        ] {
            if v.len() != 1 && v.len() != dimension {
                return Err(OptionsError::Length {
                    name,
                    entries: v.len(),
                    dimension,
                });
            }
            if let Some((index, &value)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(**x >= 0.0 && x.is_finite()))
            {
                return Err(OptionsError::Tolerance { name, index, value });
            }
        }
        for i in 0..dimension {
            if tolerance(&self.absolute_tolerance, i) == 0.0
                && tolerance(&self.relative_tolerance, i) == 0.0
            {
                return Err(OptionsError::BothZero { component: i });
            }
        }
        if !(self.min_step > 0.0) {
            return Err(OptionsError::MinStep {
                min_step: self.min_step,
            });
        }
        if !(self.max_step >= self.min_step) {
            return Err(OptionsError::MaxStep {
                max_step: self.max_step,
                min_step: self.min_step,
            });
        }
        Ok(())
    }
}

/// Adaptive options that cannot be used for a state of a given dimension.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OptionsError {
    #[error("{name} has {entries} entries: expected 1 or the state dimension {dimension}")]
    Length {
        name: &'static str,
        entries: usize,
        dimension: usize,
    },
    #[error("{name}[{index}] = {value}: must be finite and >= 0")]
    Tolerance {
        name: &'static str,
        index: usize,
        value: f64,
    },
    #[error("component {component}: absolute and relative tolerance are both 0")]
    BothZero { component: usize },
    #[error("min_step = {min_step}: must be > 0")]
    MinStep { min_step: f64 },
    #[error("max_step = {max_step} < min_step = {min_step}")]
    MaxStep { max_step: f64, min_step: f64 },
}

pub(crate) fn tolerance(v: &[f64], i: usize) -> f64 {
    if v.len() == 1 { v[0] } else { v[i] }
}

/// Outcome of one attempted step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attempt {
    /// Scaled error norm; accepted when `≤ 1`.
    pub error_norm: f64,
    /// Whether the step is accepted.
    pub accepted: bool,
    /// The step size the controller proposes next (not clipped to `[min_step, max_step]`).
    pub next_step: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FirstStage {
    Unknown,
    /// `k_1` holds it (after a rejected attempt from the same start).
    InFirst,
    /// `k_7` holds it (after an accepted step: first same as last).
    InLast,
}

/// Workspace and controller state of Dormand–Prince 5(4).
#[derive(Clone, Debug)]
pub struct DormandPrince {
    rk: ExplicitRk,
    /// Start of the last attempted step.
    x_old: Vec<f64>,
    /// End of the last attempted step.
    x_new: Vec<f64>,
    t_old: f64,
    h: f64,
    /// Where `F(t, x)` of the next step's start is already known.
    first_stage: FirstStage,
    /// Error norm of the previous accepted step (PI memory).
    previous_error: f64,
    /// The previous attempt was rejected: the next accepted step may not grow.
    after_rejection: bool,
}

impl DormandPrince {
    /// Allocates the buffers for a state of length `dimension`.
    pub fn new(dimension: usize) -> DormandPrince {
        DormandPrince {
            rk: ExplicitRk::new(DORMAND_PRINCE_5, dimension),
            x_old: vec![0.0; dimension],
            x_new: vec![0.0; dimension],
            t_old: 0.0,
            h: 0.0,
            first_stage: FirstStage::Unknown,
            previous_error: 1e-4,
            after_rejection: false,
        }
    }

    /// Forgets `F(t, x)` of the last step: call when the state or the modes changed between
    /// steps (the right-hand side is no longer the one `k_7` was computed with).
    pub fn invalidate_first_stage(&mut self) {
        self.first_stage = FirstStage::Unknown;
    }

    /// `F(t, x)` at the start of the next attempt, into stage 0 (then not re-evaluated).
    pub fn first_stage_mut(&mut self) -> &mut [f64] {
        self.first_stage = FirstStage::InFirst;
        self.rk.stage_mut(0)
    }

    /// The end state of the last attempted step.
    pub fn new_state(&self) -> &[f64] {
        &self.x_new
    }

    /// Attempts a step of size `h` from `(t, x)`; on acceptance the end state is
    /// [`DormandPrince::new_state`] and the dense output covers `[t, t + h]`.
    pub fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        options: &AdaptiveOptions,
        stats: &mut Stats,
    ) -> Result<Attempt, RhsError> {
        let d = x.len();
        let known = match self.first_stage {
            FirstStage::Unknown => false,
            FirstStage::InFirst => true,
            FirstStage::InLast => {
                self.rk.copy_stage(6, 0);
                true
            }
        };
        self.rk.stages(system, t, h, x, known, stats)?;
        self.x_old.copy_from_slice(x);
        self.t_old = t;
        self.h = h;
        self.rk.combine(x, h, DORMAND_PRINCE_5.b, &mut self.x_new);
        let mut sum = 0.0;
        for i in 0..d {
            let mut e = 0.0;
            for (j, &w) in DORMAND_PRINCE_5_ERROR.iter().enumerate() {
                if w != 0.0 {
                    e += w * self.rk.stage(j)[i];
                }
            }
            let sc = tolerance(&options.absolute_tolerance, i)
                + tolerance(&options.relative_tolerance, i) * x[i].abs().max(self.x_new[i].abs());
            let r = h * e / sc;
            sum += r * r;
        }
        let error_norm = (sum / d.max(1) as f64).sqrt();
        let accepted = error_norm <= 1.0;
        let next_step = if accepted {
            let mut factor = if error_norm == 0.0 {
                FACTOR_MAX
            } else {
                SAFETY * error_norm.powf(-ALPHA) * self.previous_error.powf(BETA)
            };
            factor = factor.clamp(FACTOR_MIN, FACTOR_MAX);
            if self.after_rejection {
                factor = factor.min(1.0);
            }
            self.previous_error = error_norm.max(1e-4);
            self.after_rejection = false;
            // The last stage was evaluated at (t + h, x + h Σ a_7j k_j) = (t + h, x_new): it is
            // F at the next step's start (FSAL).
            self.first_stage = FirstStage::InLast;
            h * factor
        } else {
            self.after_rejection = true;
            // k_1 is still F(t, x): kept for the retry.
            self.first_stage = FirstStage::InFirst;
            stats.rejected_steps += 1;
            h * (SAFETY * error_norm.powf(-0.2)).clamp(FACTOR_MIN, 1.0)
        };
        Ok(Attempt {
            error_norm,
            accepted,
            next_step,
        })
    }

    /// Dense output at `t_old + θ h`, `θ ∈ [0, 1]`, over the last attempted step.
    pub fn dense_output(&self, theta: f64, out: &mut [f64]) {
        let h = self.h;
        let k1 = self.rk.stage(0);
        let k7 = self.rk.stage(6);
        for i in 0..out.len() {
            let r1 = self.x_old[i];
            let r2 = self.x_new[i] - r1;
            let r3 = h * k1[i] - r2;
            let r4 = r2 - h * k7[i] - r3;
            let mut s = 0.0;
            for (j, &dj) in DORMAND_PRINCE_5_DENSE.iter().enumerate() {
                if dj != 0.0 {
                    s += dj * self.rk.stage(j)[i];
                }
            }
            let r5 = h * s;
            out[i] = r1 + theta * (r2 + (1.0 - theta) * (r3 + theta * (r4 + (1.0 - theta) * r5)));
        }
    }

    /// Start time and size of the last attempted step.
    pub fn last_step(&self) -> (f64, f64) {
        (self.t_old, self.h)
    }
}
