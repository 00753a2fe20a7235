//! Hairer's automatic initial step for the adaptive methods (E. Hairer, S. P. Nørsett,
//! G. Wanner, *Solving ODEs I*, 2nd ed., section II.4, "Automatic step size control", and
//! function `HINIT` of `dopri5.f`/`dop853.f`):
//!
//! 1. `d0 = ‖x0‖`, `d1 = ‖f(t0, x0)‖` in the scaled RMS norm (`sc_i = atol_i + rtol_i |x0_i|`);
//!    `h0 = 0.01 d0/d1` (1e-6 if either is below 1e-10);
//! 2. one explicit Euler step `x1 = x0 + h0 f0`, `f1 = f(t0 + h0, x1)`, `d2 = ‖f1 − f0‖ / h0`;
//! 3. `h1 = (0.01 / max(d1, d2))^(1/p)` for an error estimate of order `p` (1e-6 ∨ 1e-3 h0 if
//!    `max(d1, d2) ≤ 1e-15`); the step is `min(100 h0, h1, h_max)`.
//!
//! One evaluation of `f` beyond `f0` (which starts the first step).

use super::Stats;
use super::dormand_prince::{AdaptiveOptions, tolerance};
use crate::system::{OdeSystem, RhsError};

/// Buffers and inputs of [`initial_step`].
pub struct InitialStepInputs<'a> {
    /// `x0`.
    pub x: &'a [f64],
    /// `f(t0, x0)`.
    pub f0: &'a [f64],
    /// Scratch: the Euler state `x1`.
    pub x1: &'a mut [f64],
    /// Scratch: `f(t0 + h0, x1)`.
    pub f1: &'a mut [f64],
}

fn scaled_rms(v: impl Iterator<Item = (usize, f64)>, x: &[f64], options: &AdaptiveOptions) -> f64 {
    let mut sum = 0.0;
    for (i, value) in v {
        let sc = tolerance(&options.absolute_tolerance, i)
            + tolerance(&options.relative_tolerance, i) * x[i].abs();
        sum += (value / sc).powi(2);
    }
    (sum / x.len().max(1) as f64).sqrt()
}

/// Hairer's initial step for an error estimate of order `order` at `(t, x)`, at most `h_max`.
pub fn initial_step<S: OdeSystem + ?Sized>(
    system: &mut S,
    t: f64,
    buffers: InitialStepInputs<'_>,
    options: &AdaptiveOptions,
    order: i32,
    h_max: f64,
    stats: &mut Stats,
) -> Result<f64, RhsError> {
    let InitialStepInputs { x, f0, x1, f1 } = buffers;
    let d0 = scaled_rms(x.iter().copied().enumerate(), x, options);
    let d1 = scaled_rms(f0.iter().copied().enumerate(), x, options);
    let h0 = if d0 <= 1e-10 || d1 <= 1e-10 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(h_max);
    for i in 0..x.len() {
        x1[i] = x[i] + h0 * f0[i];
    }
    system.derivative(t + h0, x1, f1)?;
    stats.rhs_evaluations += 1;
    let d2 = scaled_rms((0..x.len()).map(|i| (i, f1[i] - f0[i])), x, options) / h0;
    let d12 = d1.max(d2);
    let h1 = if d12 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d12).powf(1.0 / order as f64)
    };
    Ok((100.0 * h0).min(h1).min(h_max))
}
