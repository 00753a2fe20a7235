//! The driver: advances a switching system over `[t0, t_end]` with a method and a switching
//! policy, calling an observer after every accepted step.

use super::constant_acceleration::ConstantAcceleration;
use super::dormand_prince::{AdaptiveOptions, DormandPrince};
use super::explicit_rk::ExplicitRk;
use super::locate::{EventBuffers, locate};
use super::tableau::{EULER, HEUN, RK4, RK10};
use super::{Failure, IntegrationError, Method, Stats, SwitchingPolicy};
use crate::system::{OdeSystem, RhsError, SwitchedSystem};

/// Relative slack allowed when checking that `t_end − t0` is a whole number of steps.
const WHOLE_STEPS_SLACK: f64 = 1e-9;

#[derive(Clone, Debug)]
enum Stepper {
    RungeKutta(ExplicitRk),
    ConstantAcceleration(ConstantAcceleration),
    DormandPrince(DormandPrince, AdaptiveOptions),
}

impl Stepper {
    /// One fixed step of size `h` from `(t, x)` into `out` (not for the adaptive method).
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
            Stepper::DormandPrince(..) => unreachable!("fixed_step on the adaptive method"),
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

impl Integrator {
    /// Allocates the buffers of `method` for a state of length `dimension` and `event_count`
    /// event functions. Fails (naming the field and value) on invalid adaptive options.
    pub fn new(method: Method, dimension: usize, event_count: usize) -> Result<Integrator, String> {
        let stepper = match &method {
            Method::Euler => Stepper::RungeKutta(ExplicitRk::new(EULER, dimension)),
            Method::Heun => Stepper::RungeKutta(ExplicitRk::new(HEUN, dimension)),
            Method::Rk4 => Stepper::RungeKutta(ExplicitRk::new(RK4, dimension)),
            Method::Rk10 => Stepper::RungeKutta(ExplicitRk::new(RK10, dimension)),
            Method::ConstantAcceleration => {
                Stepper::ConstantAcceleration(ConstantAcceleration::new(dimension))
            }
            Method::DormandPrince5(options) => {
                options
                    .validate(dimension)
                    .map_err(|e| format!("integrator dp5: {e}"))?;
                Stepper::DormandPrince(DormandPrince::new(dimension), options.clone())
            }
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

    /// The dense output of the last accepted Dormand–Prince step at time `t` (within that
    /// step), into `out`; `None` for fixed-step methods or before any step.
    pub fn dense_output(&self, t: f64, out: &mut [f64]) -> Option<()> {
        match &self.stepper {
            Stepper::DormandPrince(dp, _) => {
                let (t_old, h) = dp.last_step();
                if h == 0.0 {
                    return None;
                }
                dp.dense_output((t - t_old) / h, out);
                Some(())
            }
            _ => None,
        }
    }

    /// Advances `x` from `t0` to `t_end`.
    ///
    /// Fixed-step methods take `(t_end − t0) / h` steps of size `h` (an error, naming both
    /// numbers, if that is not a whole number); the adaptive method starts with `h` on its first
    /// call and with its own proposal afterwards. `observer(t, x)` runs after every accepted
    /// step (partial steps at located switches included). On failure `x` holds the last good
    /// state, which the error repeats with its time.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate<S, O>(
        &mut self,
        system: &mut S,
        policy: SwitchingPolicy,
        t0: f64,
        t_end: f64,
        h: f64,
        x: &mut [f64],
        stats: &mut Stats,
        mut observer: O,
    ) -> Result<(), IntegrationError>
    where
        S: SwitchedSystem + ?Sized,
        O: FnMut(f64, &[f64]),
    {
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
        if t_end == t0 {
            return Ok(());
        }
        if self.method.is_adaptive() {
            self.integrate_adaptive(system, policy, t0, t_end, h, x, stats, &mut observer)
        } else {
            self.integrate_fixed(system, policy, t0, t_end, h, x, stats, &mut observer)
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn integrate_fixed<S, O>(
        &mut self,
        system: &mut S,
        policy: SwitchingPolicy,
        t0: f64,
        t_end: f64,
        h: f64,
        x: &mut [f64],
        stats: &mut Stats,
        observer: &mut O,
    ) -> Result<(), IntegrationError>
    where
        S: SwitchedSystem + ?Sized,
        O: FnMut(f64, &[f64]),
    {
        let span = t_end - t0;
        let steps = (span / h).round();
        if steps < 1.0 || (span / h - steps).abs() > WHOLE_STEPS_SLACK * steps {
            return Err(stopped(t0, x, Failure::NotWholeSteps { span, step: h }));
        }
        let steps = steps as u64;
        let (max_switches, tol) = match policy {
            SwitchingPolicy::Located {
                max_switches_per_step,
                time_tolerance,
            } if self.event_count > 0 => (max_switches_per_step, time_tolerance),
            _ => (0, 0.0),
        };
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
                if let Some((component, value)) = first_non_finite(x_trial) {
                    return Err(stopped(
                        t,
                        x,
                        Failure::NonFiniteState {
                            component,
                            value,
                            step_end: target,
                        },
                    ));
                }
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
                                .fixed_step(system, t, tau, x, x_probe, stats)
                                .map_err(|e| stopped(t, x, Failure::Rhs(e)))?;
                            if let Some((component, value)) = first_non_finite(x_probe) {
                                return Err(stopped(
                                    t,
                                    x,
                                    Failure::NonFiniteState {
                                        component,
                                        value,
                                        step_end: t + tau,
                                    },
                                ));
                            }
                            x.copy_from_slice(x_probe);
                            t += tau;
                            stats.steps += 1;
                            stats.located_switches += 1;
                            switches_here += 1;
                            if switches_here == max_switches {
                                stats.chattering_fallbacks += 1;
                            }
                            observer(t, x);
                            continue;
                        }
                        // The crossing is at the end of the step: the next step start sees it.
                    }
                }
                x.copy_from_slice(x_trial);
                t = target;
                stats.steps += 1;
                observer(t, x);
                break;
            }
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn integrate_adaptive<S, O>(
        &mut self,
        system: &mut S,
        policy: SwitchingPolicy,
        t0: f64,
        t_end: f64,
        h_initial: f64,
        x: &mut [f64],
        stats: &mut Stats,
        observer: &mut O,
    ) -> Result<(), IntegrationError>
    where
        S: SwitchedSystem + ?Sized,
        O: FnMut(f64, &[f64]),
    {
        let (max_switches, tol) = match policy {
            SwitchingPolicy::Located {
                max_switches_per_step,
                time_tolerance,
            } if self.event_count > 0 => (max_switches_per_step, time_tolerance),
            _ => (0, 0.0),
        };
        let watch = max_switches > 0;
        let Integrator {
            stepper,
            x_probe,
            events,
            next_step,
            ..
        } = self;
        let Stepper::DormandPrince(dp, options) = stepper else {
            unreachable!()
        };
        let mut h = next_step
            .unwrap_or(h_initial)
            .clamp(options.min_step, options.max_step);
        // Inputs (e.g. the held control voltage) may have changed since the last call.
        dp.invalidate_first_stage();
        let mut t = t0;
        // The step in which the current run of located switches began: [.., window_end).
        let mut window_end = f64::NEG_INFINITY;
        let mut window_switches = 0;
        while t < t_end {
            let update = system.update_modes(t, x);
            stats.record(update);
            if update.switches > 0 || update.state_changed {
                dp.invalidate_first_stage();
            }
            if watch {
                system.events(t, x, &mut events.start);
                stats.event_evaluations += 1;
            }
            // Attempt until accepted.
            let (hs, last) = loop {
                let remaining = t_end - t;
                let (hs, last) = if h >= remaining {
                    (remaining, true)
                } else {
                    (h, false)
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
                h = attempt.next_step.min(options.max_step);
                if attempt.accepted {
                    break (hs, last);
                }
                if h < options.min_step {
                    return Err(stopped(
                        t,
                        x,
                        Failure::StepTooSmall {
                            step: h,
                            min_step: options.min_step,
                        },
                    ));
                }
            };
            if let Some((component, value)) = first_non_finite(dp.new_state()) {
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
            if watch {
                system.events(t + hs, dp.new_state(), &mut events.end);
                stats.event_evaluations += 1;
                if events.first_crossing().is_some() {
                    if t >= window_end {
                        window_end = t + hs;
                        window_switches = 0;
                    }
                    if window_switches < max_switches {
                        let dp_ref: &DormandPrince = dp;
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
                            t += crossing.offset;
                            dp.invalidate_first_stage();
                            stats.steps += 1;
                            stats.located_switches += 1;
                            window_switches += 1;
                            if window_switches == max_switches {
                                stats.chattering_fallbacks += 1;
                            }
                            observer(t, x);
                            continue;
                        }
                    }
                }
            }
            x.copy_from_slice(dp.new_state());
            t = if last { t_end } else { t + hs };
            stats.steps += 1;
            observer(t, x);
        }
        *next_step = Some(h);
        Ok(())
    }
}
