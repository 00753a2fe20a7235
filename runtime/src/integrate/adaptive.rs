//! The adaptive methods behind one interface: Dormand–Prince 5(4) and DOP853, with Hairer's
//! initial step and their dense outputs.

use super::Stats;
use super::dop853::Dop853;
use super::dormand_prince::{AdaptiveOptions, Attempt, DormandPrince};
use super::initial_step::{InitialStepInputs, initial_step};
use crate::system::{OdeSystem, RhsError};

/// An adaptive embedded pair with its workspace.
#[derive(Clone, Debug)]
pub(crate) enum AdaptiveStepper {
    Dopri5(DormandPrince),
    Dop853(Box<Dop853>),
}

/// Scratch of the initial-step heuristic.
#[derive(Clone, Debug)]
pub(crate) struct AdaptiveWorkspace {
    pub stepper: AdaptiveStepper,
    x1: Vec<f64>,
    f1: Vec<f64>,
    f0: Vec<f64>,
}

impl AdaptiveWorkspace {
    pub fn new(stepper: AdaptiveStepper, dimension: usize) -> AdaptiveWorkspace {
        AdaptiveWorkspace {
            stepper,
            x1: vec![0.0; dimension],
            f1: vec![0.0; dimension],
            f0: vec![0.0; dimension],
        }
    }

    /// Hairer's initial step at `(t, x)`, at most `h_max`; `F(t, x)` is kept as the first stage.
    pub fn initial_step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        x: &[f64],
        options: &AdaptiveOptions,
        h_max: f64,
        stats: &mut Stats,
    ) -> Result<f64, RhsError> {
        system.derivative(t, x, &mut self.f0)?;
        stats.rhs_evaluations += 1;
        let order = self.stepper.error_order();
        let buffers = InitialStepInputs {
            x,
            f0: &self.f0,
            x1: &mut self.x1,
            f1: &mut self.f1,
        };
        let h = initial_step(system, t, buffers, options, order, h_max, stats)?;
        self.stepper.first_stage_mut().copy_from_slice(&self.f0);
        Ok(h)
    }
}

impl AdaptiveStepper {
    /// The order `IORD` of Hairer's initial-step heuristic: 5 for DOPRI5, 8 for DOP853.
    pub fn error_order(&self) -> i32 {
        match self {
            AdaptiveStepper::Dopri5(_) => 5,
            AdaptiveStepper::Dop853(_) => 8,
        }
    }

    pub fn attempt<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        options: &AdaptiveOptions,
        stats: &mut Stats,
    ) -> Result<Attempt, RhsError> {
        match self {
            AdaptiveStepper::Dopri5(dp) => dp.attempt(system, t, h, x, options, stats),
            AdaptiveStepper::Dop853(dp) => dp.attempt(system, t, h, x, options, stats),
        }
    }

    pub fn new_state(&self) -> &[f64] {
        match self {
            AdaptiveStepper::Dopri5(dp) => dp.new_state(),
            AdaptiveStepper::Dop853(dp) => dp.new_state(),
        }
    }

    pub fn invalidate_first_stage(&mut self) {
        match self {
            AdaptiveStepper::Dopri5(dp) => dp.invalidate_first_stage(),
            AdaptiveStepper::Dop853(dp) => dp.invalidate_first_stage(),
        }
    }

    fn first_stage_mut(&mut self) -> &mut [f64] {
        match self {
            AdaptiveStepper::Dopri5(dp) => dp.first_stage_mut(),
            AdaptiveStepper::Dop853(dp) => dp.first_stage_mut(),
        }
    }

    /// Start time and size of the last attempted step (size 0 before any).
    pub fn last_step(&self) -> (f64, f64) {
        match self {
            AdaptiveStepper::Dopri5(dp) => dp.last_step(),
            AdaptiveStepper::Dop853(dp) => dp.last_step(),
        }
    }

    /// Makes the dense output of the last accepted step available (DOP853: 4 evaluations).
    pub fn prepare_dense_output<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        stats: &mut Stats,
    ) -> Result<(), RhsError> {
        match self {
            AdaptiveStepper::Dopri5(_) => Ok(()),
            AdaptiveStepper::Dop853(dp) => dp.prepare_dense_output(system, stats),
        }
    }

    pub fn dense_output_ready(&self) -> bool {
        match self {
            AdaptiveStepper::Dopri5(_) => true,
            AdaptiveStepper::Dop853(dp) => dp.dense_output_ready(),
        }
    }

    /// Dense output at step fraction `theta` of the last accepted step.
    pub fn dense_output(&self, theta: f64, out: &mut [f64]) {
        match self {
            AdaptiveStepper::Dopri5(dp) => dp.dense_output(theta, out),
            AdaptiveStepper::Dop853(dp) => dp.dense_output(theta, out),
        }
    }
}
