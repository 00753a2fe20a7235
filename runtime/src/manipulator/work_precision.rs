//! One point of a work–precision study: a method at a step size (or tolerance), run over the
//! horizon, with its work (steps, right-hand-side evaluations, wall time) and its final state.
//! The comparison of the flexible-manipulator paper (section 4.3, conclusion in section 5) is a
//! set of these against a reference run.

use std::time::{Duration, Instant};

use super::free_run::FreeRun;
use crate::drivetrain::StateLayout;
use crate::dynamics::Dynamics;
use crate::integrate::{AdaptiveOptions, IntegrationError, Method, Stats};

/// A method with its step size or tolerance.
#[derive(Clone, Debug, PartialEq)]
pub enum Candidate {
    /// A fixed-step method (not an adaptive one) at step `h`, s.
    Fixed { method: Method, step: f64 },
    /// An adaptive method (`dop853`: DOP853, else Dormand–Prince 5(4)) with
    /// `rtol = atol = tolerance`, its first step at most `initial_step` (s).
    Adaptive {
        dop853: bool,
        tolerance: f64,
        initial_step: f64,
    },
}

impl Candidate {
    /// The method's name as on the command line: `euler`, `constant-acceleration`, `heun`,
    /// `rk4`, `rk10`, `dopri5`, `dop853`.
    pub fn method_name(&self) -> &'static str {
        match self {
            Candidate::Fixed { method, .. } => method.name(),
            Candidate::Adaptive { .. } => self.method_and_step().0.name(),
        }
    }

    /// The integrator method and the step it starts with.
    pub fn method_and_step(&self) -> (Method, f64) {
        match self {
            Candidate::Fixed { method, step } => (method.clone(), *step),
            Candidate::Adaptive {
                dop853,
                tolerance,
                initial_step,
            } => {
                let options = AdaptiveOptions::uniform(*tolerance, *tolerance);
                let method = if *dop853 {
                    Method::Dop853(options)
                } else {
                    Method::DormandPrince5(options)
                };
                (method, *initial_step)
            }
        }
    }
}

/// What one run gave.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub candidate: Candidate,
    /// Steps and right-hand-side evaluations (counted up to a failure, if any).
    pub stats: Stats,
    /// Wall time of the integration (setup excluded).
    pub wall_time: Duration,
    /// The state at the end of the horizon, or why the run stopped (with its time).
    pub final_state: Result<Vec<f64>, IntegrationError>,
}

/// Runs `candidate` from the initial state of `run` over `[0, t_end]`.
pub fn run_candidate<D: Dynamics>(
    run: &mut FreeRun<D>,
    candidate: &Candidate,
    t_end: f64,
) -> Outcome {
    let (method, h) = candidate.method_and_step();
    let mut x = run.initial_state.clone();
    let mut stats = Stats::default();
    let start = Instant::now();
    let result = run.integrate(method, h, t_end, &mut x, &mut stats, |_, _| {});
    let wall_time = start.elapsed();
    Outcome {
        candidate: candidate.clone(),
        stats,
        wall_time,
        final_state: result.map(|()| x),
    }
}

/// `[max_i |q_i − q_ref,i|, max_i |q̇_i − q̇_ref,i|]` of two states of the layout `layout`
/// (rad, rad/s). NaN in either state gives NaN.
pub fn state_error(x: &[f64], reference: &[f64], layout: &StateLayout) -> [f64; 2] {
    let (x, reference) = (layout.parts(x), layout.parts(reference));
    let max_diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, |m: f64, d| {
                if d.is_nan() || m.is_nan() {
                    f64::NAN
                } else {
                    m.max(d)
                }
            })
    };
    [max_diff(x.q, reference.q), max_diff(x.qd, reference.qd)]
}
