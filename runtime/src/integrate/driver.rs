//! The driver: advances a switching system over `[t0, t_end]` with a method and a switching
//! policy, calling an observer after every accepted step.

use super::adaptive::{AdaptiveStepper, AdaptiveWorkspace};
use super::constant_acceleration::ConstantAcceleration;
use super::dop853::Dop853;
use super::dormand_prince::{AdaptiveOptions, DormandPrince};
use super::explicit_rk::ExplicitRk;
use super::locate::{EventBuffers, locate};
use super::tableau::{EULER, HEUN, RK4, RK10};
use super::{Failure, IntegrationError, InvalidMethod, Method, Stats, SwitchingPolicy};
use crate::system::{OdeSystem, RhsError, SwitchedSystem};

/// Relative slack allowed when checking that `t_end − t0` is a whole number of steps.
const WHOLE_STEPS_SLACK: f64 = 1e-9;

/// What one call of [`Integrator::integrate`] does: the interval, the step, the switching
/// policy, and whether the adaptive methods compute their dense output after every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntervalSettings {
    /// Start time (s).
    pub t0: f64,
    /// End time (s), `≥ t0`.
    pub t_end: f64,
    /// Fixed-step methods: the step `h` (s), which must divide `t_end − t0`. Adaptive methods:
    /// the bound of the first step of the first call (Hairer's initial step, at most this).
    pub step: f64,
    /// How mode switches are placed in time.
    pub policy: SwitchingPolicy,
    /// Adaptive methods: have the dense output of every accepted step ready for the observer
    /// ([`Accepted::state_at`]); DOP853 spends 3 evaluations per step on it. Dormand–Prince
    /// 5(4) always has it. Fixed-step methods have none.
    pub dense_output: bool,
}

impl IntervalSettings {
    /// `[t0, t_end]` with step `step`, the `thesis` policy, no dense output.
    pub fn new(t0: f64, t_end: f64, step: f64) -> IntervalSettings {
        IntervalSettings {
            t0,
            t_end,
            step,
            policy: SwitchingPolicy::Thesis,
            dense_output: false,
        }
    }

    /// The same with policy `policy`.
    pub fn with_policy(mut self, policy: SwitchingPolicy) -> IntervalSettings {
        self.policy = policy;
        self
    }

    /// The same with the dense output of the adaptive methods computed after every step.
    pub fn with_dense_output(mut self) -> IntervalSettings {
        self.dense_output = true;
        self
    }
}

/// Why a state inside a step cannot be given.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum DenseOutputError {
    /// A fixed-step method: only the end of each step is known.
    #[error("{method} has no dense output: only the ends of its steps are known")]
    FixedStep { method: &'static str },
    /// No step has been taken.
    #[error("no step has been taken yet")]
    NoStep,
    /// The time is outside the step.
    #[error("t = {t} s is outside the last step [{start}, {end}] s")]
    OutsideStep { t: f64, start: f64, end: f64 },
    /// DOP853 computes its dense output only when asked.
    #[error(
        "the dense output of dop853 was not computed for this step (IntervalSettings::dense_output)"
    )]
    NotPrepared,
}

/// An accepted step, as the observer sees it.
pub struct Accepted<'a> {
    /// End of the step (s).
    pub t: f64,
    /// The state at `t`.
    pub x: &'a [f64],
    /// Start of the step (the time of the previous observation, or `t0`), s.
    pub t_start: f64,
    dense: Option<&'a AdaptiveStepper>,
    method: &'static str,
}

impl Accepted<'_> {
    /// The state at `t ∈ [t_start, t]`: the step end itself, or (adaptive methods) the dense
    /// output of the step.
    pub fn state_at(&self, t: f64, out: &mut [f64]) -> Result<(), DenseOutputError> {
        if t == self.t {
            out.copy_from_slice(self.x);
            return Ok(());
        }
        if !(t >= self.t_start && t <= self.t) {
            return Err(DenseOutputError::OutsideStep {
                t,
                start: self.t_start,
                end: self.t,
            });
        }
        match self.dense {
            None => Err(DenseOutputError::FixedStep {
                method: self.method,
            }),
            Some(stepper) => dense_at(stepper, t, out),
        }
    }
}

/// The dense output of `stepper`'s last step at `t`, refusing a time outside that step (beyond
/// a few units of rounding of its ends).
fn dense_at(stepper: &AdaptiveStepper, t: f64, out: &mut [f64]) -> Result<(), DenseOutputError> {
    let (t_old, h) = stepper.last_step();
    if h == 0.0 {
        return Err(DenseOutputError::NoStep);
    }
    if !stepper.dense_output_ready() {
        return Err(DenseOutputError::NotPrepared);
    }
    let end = t_old + h;
    let slack = 4.0 * f64::EPSILON * t_old.abs().max(end.abs());
    if !(t >= t_old - slack && t <= end + slack) {
        return Err(DenseOutputError::OutsideStep {
            t,
            start: t_old,
            end,
        });
    }
    stepper.dense_output(((t - t_old) / h).clamp(0.0, 1.0), out);
    Ok(())
}

// one per integrator, built once: the adaptive variant's size costs nothing per step
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
enum Stepper {
    RungeKutta(ExplicitRk),
    ConstantAcceleration(ConstantAcceleration),
    Adaptive(AdaptiveWorkspace, AdaptiveOptions),
}

impl Stepper {
    /// One fixed step of size `h` from `(t, x)` into `out` (not for the adaptive methods).
    fn fixed_step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
        x: &[f64],
        out: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), RhsError> {
        match self {
            Stepper::RungeKutta(rk) => rk.step(system, t, h, x, out, stats),
            Stepper::ConstantAcceleration(ca) => ca.step(system, t, h, x, out, stats),
            Stepper::Adaptive(..) => unreachable!("fixed_step on an adaptive method"),
        }
    }
}

/// A method with its preallocated buffers; integrates any [`SwitchedSystem`] of the dimension
/// and event count it was built for, with no allocation per step.
#[derive(Clone, Debug)]
pub struct Integrator {
    method: Method,
    stepper: Stepper,
    dimension: usize,
    event_count: usize,
    /// End of the full trial step.
    x_trial: Vec<f64>,
    /// States probed while locating a crossing.
    x_probe: Vec<f64>,
    events: EventBuffers,
    /// Step size the adaptive controller proposed last (carried across calls).
    next_step: Option<f64>,
}

fn stopped(t: f64, x: &[f64], cause: Failure) -> IntegrationError {
    IntegrationError {
        time: t,
        state: x.to_vec(),
        cause,
    }
}

fn first_non_finite(x: &[f64]) -> Option<(usize, f64)> {
    x.iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
        .map(|(i, v)| (i, *v))
}

/// Fails with the first non-finite component of `x_new`, the step from `(t, x)` ending at `end`.
fn check_finite(x_new: &[f64], t: f64, x: &[f64], end: f64) -> Result<(), IntegrationError> {
    match first_non_finite(x_new) {
        Some((component, value)) => Err(stopped(
            t,
            x,
            Failure::NonFiniteState {
                component,
                value,
                step_end: end,
            },
        )),
        None => Ok(()),
    }
}

/// The guard and tolerance of the located policy (`(0, 0)`: switches are not located).
fn located(policy: SwitchingPolicy, event_count: usize) -> (u32, f64) {
    match policy {
        SwitchingPolicy::Located {
            max_switches_per_step,
            time_tolerance,
        } if event_count > 0 => (max_switches_per_step, time_tolerance),
        _ => (0, 0.0),
    }
}

impl Integrator {
    /// Allocates the buffers of `method` for a state of length `dimension` and `event_count`
    /// event functions. Fails (naming the method, the field and value) on invalid adaptive
    /// options.
    pub fn new(
        method: Method,
        dimension: usize,
        event_count: usize,
    ) -> Result<Integrator, InvalidMethod> {
        let adaptive = |options: &AdaptiveOptions, stepper| {
            options.validate(dimension).map_err(|cause| InvalidMethod {
                method: method.name(),
                cause,
            })?;
            Ok::<Stepper, InvalidMethod>(Stepper::Adaptive(
                AdaptiveWorkspace::new(stepper, dimension),
                options.clone(),
            ))
        };
        let stepper = match &method {
            Method::Euler => Stepper::RungeKutta(ExplicitRk::new(EULER, dimension)),
            Method::Heun => Stepper::RungeKutta(ExplicitRk::new(HEUN, dimension)),
            Method::Rk4 => Stepper::RungeKutta(ExplicitRk::new(RK4, dimension)),
            Method::Rk10 => Stepper::RungeKutta(ExplicitRk::new(RK10, dimension)),
            Method::ConstantAcceleration => {
                Stepper::ConstantAcceleration(ConstantAcceleration::new(dimension))
            }
            Method::DormandPrince5(options) => adaptive(
                options,
                AdaptiveStepper::Dopri5(DormandPrince::new(dimension)),
            )?,
            Method::Dop853(options) => adaptive(
                options,
                AdaptiveStepper::Dop853(Box::new(Dop853::new(dimension))),
            )?,
        };
        Ok(Integrator {
            method,
            stepper,
            dimension,
            event_count,
            x_trial: vec![0.0; dimension],
            x_probe: vec![0.0; dimension],
            events: EventBuffers::new(event_count),
            next_step: None,
        })
    }

    /// The method.
    pub fn method(&self) -> &Method {
        &self.method
    }

    /// The step size the adaptive controller will try next, if it has run.
    pub fn next_step(&self) -> Option<f64> {
        self.next_step
    }

    /// The dense output of the last accepted step of an adaptive method at time `t`, into
    /// `out`. Refuses a fixed-step method, a time outside that step, and (DOP853) a step whose
    /// dense output was not computed.
    pub fn dense_output(&self, t: f64, out: &mut [f64]) -> Result<(), DenseOutputError> {
        match &self.stepper {
            Stepper::Adaptive(workspace, _) => dense_at(&workspace.stepper, t, out),
            _ => Err(DenseOutputError::FixedStep {
                method: self.method.name(),
            }),
        }
    }

    /// Advances `x` over `[settings.t0, settings.t_end]`.
    ///
    /// Fixed-step methods take `(t_end − t0) / h` steps of size `h` (an error, naming both
    /// numbers, if that is not a whole number); the adaptive methods start with Hairer's initial
    /// step (at most `h`) on their first call and with their own proposal afterwards.
    /// `observer` runs after every accepted step (partial steps at located switches included).
    /// On failure `x` holds the last good state, which the error repeats with its time.
    pub fn integrate<S, O>(
        &mut self,
        system: &mut S,
        settings: IntervalSettings,
        x: &mut [f64],
        stats: &mut Stats,
        mut observer: O,
    ) -> Result<(), IntegrationError>
    where
        S: SwitchedSystem + ?Sized,
        O: FnMut(&Accepted<'_>),
    {
        let IntervalSettings {
            t0, t_end, step: h, ..
        } = settings;
        for (what, expected, found) in [
            ("state dimension", self.dimension, system.dimension()),
            ("state length", self.dimension, x.len()),
            ("event count", self.event_count, system.event_count()),
        ] {
            if expected != found {
                return Err(stopped(
                    t0,
                    x,
                    Failure::DimensionMismatch {
                        what,
                        expected,
                        found,
                    },
                ));
            }
        }
        if !(h > 0.0 && h.is_finite() && t_end >= t0 && t_end.is_finite() && t0.is_finite()) {
            return Err(stopped(t0, x, Failure::InvalidInterval { t_end, step: h }));
        }
        system.set_switching_policy(settings.policy);
        if t_end == t0 {
            return Ok(());
        }
        if self.method.is_adaptive() {
            self.integrate_adaptive(system, &settings, x, stats, &mut observer)
        } else {
            self.integrate_fixed(system, &settings, x, stats, &mut observer)
        }
    }

    fn integrate_fixed<S, O>(
        &mut self,
        system: &mut S,
        settings: &IntervalSettings,
        x: &mut [f64],
        stats: &mut Stats,
        observer: &mut O,
    ) -> Result<(), IntegrationError>
    where
        S: SwitchedSystem + ?Sized,
        O: FnMut(&Accepted<'_>),
    {
        let IntervalSettings {
            t0, t_end, step: h, ..
        } = *settings;
        let span = t_end - t0;
        let steps = (span / h).round();
        if steps < 1.0 || (span / h - steps).abs() > WHOLE_STEPS_SLACK * steps {
            return Err(stopped(t0, x, Failure::NotWholeSteps { span, step: h }));
        }
        let steps = steps as u64;
        let (max_switches, tol) = located(settings.policy, self.event_count);
        let method = self.method.name();
        let Integrator {
            stepper,
            x_trial,
            x_probe,
            events,
            ..
        } = self;
        let mut t = t0;
        for k in 1..=steps {
            // Grid instants are computed, not accumulated, so sample times stay on the grid.
            let target = if k == steps { t_end } else { t0 + k as f64 * h };
            let mut switches_here = 0;
            loop {
                stats.record(system.update_modes(t, x));
                let hs = target - t;
                let watch = switches_here < max_switches;
                if watch {
                    system.events(t, x, &mut events.start);
                    stats.event_evaluations += 1;
                }
                stepper
                    .fixed_step(system, t, hs, x, x_trial, stats)
                    .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
                check_finite(x_trial, t, x, target)?;
                let mut end = target;
                if watch {
                    system.events(target, x_trial, &mut events.end);
                    stats.event_evaluations += 1;
                    if events.first_crossing().is_some() {
                        let xs: &[f64] = x;
                        let crossing = locate(events, hs, tol, |tau, g| {
                            stepper.fixed_step(system, t, tau, xs, x_probe, stats)?;
                            system.events(t + tau, x_probe, g);
                            Ok::<(), RhsError>(())
                        })
                        .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
                        stats.event_evaluations += crossing.evaluations;
                        if crossing.offset < hs && t + crossing.offset < target {
                            let tau = crossing.offset;
                            stepper
                                .fixed_step(system, t, tau, x, x_trial, stats)
                                .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
                            check_finite(x_trial, t, x, t + tau)?;
                            end = t + tau;
                            stats.located_switches += 1;
                            switches_here += 1;
                            if switches_here == max_switches {
                                stats.chattering_fallbacks += 1;
                            }
                        }
                        // A crossing at the end of the step: the next step start sees it.
                    }
                }
                x.copy_from_slice(x_trial);
                stats.steps += 1;
                observer(&Accepted {
                    t: end,
                    x,
                    t_start: t,
                    dense: None,
                    method,
                });
                t = end;
                if end == target {
                    break;
                }
            }
        }
        Ok(())
    }

    fn integrate_adaptive<S, O>(
        &mut self,
        system: &mut S,
        settings: &IntervalSettings,
        x: &mut [f64],
        stats: &mut Stats,
        observer: &mut O,
    ) -> Result<(), IntegrationError>
    where
        S: SwitchedSystem + ?Sized,
        O: FnMut(&Accepted<'_>),
    {
        let IntervalSettings {
            t0,
            t_end,
            step: h_first,
            dense_output,
            ..
        } = *settings;
        let (max_switches, tol) = located(settings.policy, self.event_count);
        let watch = max_switches > 0;
        let method = self.method.name();
        let Integrator {
            stepper,
            x_probe,
            events,
            next_step,
            ..
        } = self;
        let Stepper::Adaptive(workspace, options) = stepper else {
            unreachable!()
        };
        let mut h = next_step.map(|h| h.clamp(options.min_step, options.max_step));
        // Inputs (e.g. the held control voltage) may have changed since the last call.
        workspace.stepper.invalidate_first_stage();
        let mut t = t0;
        // The step in which the current run of located switches began: [.., window_end).
        let mut window_end = f64::NEG_INFINITY;
        let mut window_switches = 0;
        while t < t_end {
            let update = system.update_modes(t, x);
            stats.record(update);
            if update.switches > 0 || update.state_changed {
                workspace.stepper.invalidate_first_stage();
            }
            let mut h_now = match h {
                Some(h) => h,
                None => workspace
                    .initial_step(system, t, x, options, h_first.min(options.max_step), stats)
                    .map_err(|e| stopped(t, x, Failure::Rhs(e)))?
                    .max(options.min_step),
            };
            if watch {
                system.events(t, x, &mut events.start);
                stats.event_evaluations += 1;
            }
            let dp = &mut workspace.stepper;
            // Attempt until accepted.
            let (hs, last) = loop {
                let remaining = t_end - t;
                let (hs, last) = if h_now >= remaining {
                    (remaining, true)
                } else {
                    (h_now, false)
                };
                let attempt = dp
                    .attempt(system, t, hs, x, options, stats)
                    .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
                if !attempt.error_norm.is_finite() {
                    let (component, value) =
                        first_non_finite(dp.new_state()).unwrap_or((0, attempt.error_norm));
                    return Err(stopped(
                        t,
                        x,
                        Failure::NonFiniteState {
                            component,
                            value,
                            step_end: t + hs,
                        },
                    ));
                }
                h_now = attempt.next_step.min(options.max_step);
                if attempt.accepted {
                    break (hs, last);
                }
                if h_now < options.min_step {
                    return Err(stopped(
                        t,
                        x,
                        Failure::StepTooSmall {
                            step: h_now,
                            min_step: options.min_step,
                        },
                    ));
                }
            };
            h = Some(h_now);
            check_finite(dp.new_state(), t, x, t + hs)?;
            if dense_output {
                dp.prepare_dense_output(system, stats)
                    .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
            }
            if watch {
                system.events(t + hs, dp.new_state(), &mut events.end);
                stats.event_evaluations += 1;
                if events.first_crossing().is_some() {
                    if t >= window_end {
                        window_end = t + hs;
                        window_switches = 0;
                    }
                    if window_switches < max_switches {
                        dp.prepare_dense_output(system, stats)
                            .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
                        let dp_ref: &AdaptiveStepper = dp;
                        let crossing = locate(events, hs, tol, |tau, g| {
                            dp_ref.dense_output(tau / hs, x_probe);
                            system.events(t + tau, x_probe, g);
                            Ok::<(), RhsError>(())
                        })
                        .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
                        stats.event_evaluations += crossing.evaluations;
                        if crossing.offset < hs {
                            dp.dense_output(crossing.offset / hs, x_probe);
                            x.copy_from_slice(x_probe);
                            let t_start = t;
                            t += crossing.offset;
                            stats.steps += 1;
                            stats.located_switches += 1;
                            window_switches += 1;
                            if window_switches == max_switches {
                                stats.chattering_fallbacks += 1;
                            }
                            observer(&Accepted {
                                t,
                                x,
                                t_start,
                                dense: Some(&*dp),
                                method,
                            });
                            dp.invalidate_first_stage();
                            continue;
                        }
                    }
                }
            }
            x.copy_from_slice(dp.new_state());
            let t_start = t;
            t = if last { t_end } else { t + hs };
            stats.steps += 1;
            observer(&Accepted {
                t,
                x,
                t_start,
                dense: Some(&*dp),
                method,
            });
        }
        *next_step = h;
        Ok(())
    }
}
