//! Zero-order hold with delay, the digital control of section 2.5 (i)-(v).
//!
//! The controller computes its outputs at the sample instants `t_k = k Δt`; the voltage applied
//! during `[t_k, t_k + Δt)` is the one computed `delay` periods earlier (the thesis: one period,
//! "tensões constantes que foram calculadas em (t − Δt)"). Before any output exists the initial
//! voltage (0 unless the scenario gives one, docs/conventions.md) is applied.

use std::fmt;

/// Relative tolerance of "a whole number of integration steps per control period".
const WHOLE_STEPS_TOLERANCE: f64 = 1e-9;

/// A zero-order hold with a delay of a whole number of control periods, over `channels` outputs.
#[derive(Clone, Debug)]
pub struct ZeroOrderHold {
    channels: usize,
    delay: usize,
    /// Ring of `delay` pending output vectors (row-major, `delay × channels`), oldest at `head`.
    pending: Vec<f64>,
    head: usize,
    /// What [`ZeroOrderHold::push`] returns.
    applied: Vec<f64>,
}

impl ZeroOrderHold {
    /// A hold of `channels` outputs delayed by `delay` periods, holding `initial` (one value per
    /// channel) until the first delayed output arrives.
    pub fn new(channels: usize, delay: usize, initial: &[f64]) -> ZeroOrderHold {
        assert_eq!(initial.len(), channels, "one initial value per channel");
        let mut pending = Vec::with_capacity(delay * channels);
        for _ in 0..delay {
            pending.extend_from_slice(initial);
        }
        ZeroOrderHold {
            channels,
            delay,
            pending,
            head: 0,
            applied: initial.to_vec(),
        }
    }

    /// The thesis's hold: one period of delay, 0 V before the first output.
    pub fn thesis(channels: usize) -> ZeroOrderHold {
        ZeroOrderHold::new(channels, 1, &vec![0.0; channels])
    }

    /// Number of periods of delay.
    pub fn delay(&self) -> usize {
        self.delay
    }

    /// Takes the outputs computed at the current sample instant `t_k` and returns the values to
    /// apply during `[t_k, t_k + Δt)`: those pushed `delay` calls earlier (or the initial ones).
    /// Does not allocate.
    pub fn push(&mut self, outputs: &[f64]) -> &[f64] {
        assert_eq!(outputs.len(), self.channels, "one output per channel");
        if self.delay == 0 {
            self.applied.copy_from_slice(outputs);
        } else {
            let c = self.channels;
            let slot = &mut self.pending[self.head * c..(self.head + 1) * c];
            self.applied.copy_from_slice(slot);
            slot.copy_from_slice(outputs);
            self.head = (self.head + 1) % self.delay;
        }
        &self.applied
    }

    /// The values currently applied (the last [`ZeroOrderHold::push`] result).
    pub fn applied(&self) -> &[f64] {
        &self.applied
    }
}

/// A control period that the integration step does not divide.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlPeriodError {
    pub control_period: f64,
    pub step: f64,
    pub reason: String,
}

impl fmt::Display for ControlPeriodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "control period {} s and integration step {} s: {}",
            self.control_period, self.step, self.reason
        )
    }
}

impl std::error::Error for ControlPeriodError {}

/// The number of integration steps per control period; an error naming both numbers when the
/// period is not a whole number (≥ 1) of steps, or either is not finite and positive.
pub fn steps_per_control_period(
    control_period: f64,
    step: f64,
) -> Result<usize, ControlPeriodError> {
    let err = |reason: String| ControlPeriodError {
        control_period,
        step,
        reason,
    };
    if !(control_period.is_finite() && control_period > 0.0 && step.is_finite() && step > 0.0) {
        return Err(err("both must be finite and > 0".into()));
    }
    let ratio = control_period / step;
    let whole = ratio.round();
    if ratio < 1.0 - WHOLE_STEPS_TOLERANCE {
        return Err(err("the step is larger than the control period".into()));
    }
    if (ratio - whole).abs() > WHOLE_STEPS_TOLERANCE * whole {
        return Err(err(format!(
            "the period is {ratio} steps, not a whole number"
        )));
    }
    Ok(whole as usize)
}
