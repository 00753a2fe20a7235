//! [`Simulation::run`]: the loop over control periods, section 2.5 (i)-(v).

use std::time::Instant;

use super::switch_log::Logged;
use super::{RunFailure, RunReport, Simulation, SinkError};
use crate::control::Measurement;
use crate::drivetrain::StepWarning;
use crate::dynamics::Dynamics;
use crate::inputs::BaseMotionSource;
use crate::integrate::IntervalSettings;

/// Why a period stopped: `(time, cause)`; the state is the simulation's `x`.
type Stop = (f64, String);

impl<D: Dynamics> Simulation<D> {
    /// Runs the scenario to its end. `sink(row)` receives every output row (one value per
    /// [`Simulation::columns`]); an error from it stops the run. `progress(t)` is called once per
    /// control period with the simulated time.
    ///
    /// On a blow-up (an integration error: non-finite state, singular `J`, …) the run stops with
    /// the last good time and state and the cause; the rows handed to `sink` so far stand.
    // the failure carries the whole report of the run so far, once per run
    #[allow(clippy::result_large_err)]
    pub fn run<S, P>(&mut self, mut sink: S, mut progress: P) -> Result<RunReport, RunFailure>
    where
        S: FnMut(&[f64]) -> Result<(), SinkError>,
        P: FnMut(f64),
    {
        let started = Instant::now();
        let result = if self.adaptive {
            self.run_adaptive(&mut sink, &mut progress)
        } else {
            self.run_fixed(&mut sink, &mut progress)
        };
        let wall_time = started.elapsed().as_secs_f64();
        match result {
            Ok(t_end) => Ok(self.report(true, t_end, wall_time)),
            Err((time, cause)) => {
                let report = self.report(false, time, wall_time);
                Err(RunFailure {
                    time,
                    state: report.final_state.clone(),
                    cause,
                    report,
                })
            }
        }
    }

    fn report(&self, completed: bool, t_end: f64, wall_time: f64) -> RunReport {
        RunReport {
            completed,
            t_end,
            final_state: self
                .system
                .state_names()
                .iter()
                .cloned()
                .zip(self.x.iter().copied())
                .collect(),
            tracking: self.tracking.clone(),
            switches: self.log.counts,
            switch_log: self.log.records.clone(),
            switches_not_logged: self.log.dropped,
            stats: self.stats,
            rows: self.rows,
            wall_time,
            rhs_timing: *self.system.rhs_timing(),
            step_rule_breaks: self.step_rule_breaks,
            first_step_rule_break: self.first_step_rule_break.clone(),
        }
    }

    /// The step-size rules that depend on `J`, at the sample instant `t` with the current `J`
    /// (fixed-step methods): counted; the first break is recorded with its rules (allocating
    /// once). An evaluation error is left to the integration, which reports it.
    fn check_step_rules(&mut self, t: f64) {
        let broken = self
            .system
            .count_inertia_step_rule_breaks(t, &self.x, self.step)
            .unwrap_or(0);
        if broken == 0 {
            return;
        }
        self.step_rule_breaks += 1;
        if self.first_step_rule_break.is_none() {
            let warnings = self
                .system
                .check_step_size(t, &self.x, self.step)
                .unwrap_or_default()
                .into_iter()
                .filter(|w| {
                    !matches!(
                        w,
                        StepWarning::ElectricalTimeConstant { .. }
                            | StepWarning::StickBand {
                                cause: "acceleration at the initial state",
                                ..
                            }
                    )
                })
                .collect();
            self.first_step_rule_break = Some((t, warnings));
        }
    }

    /// Steps (i)-(iii) at the sample instant `t`: sample, compute, hold, apply. The controller
    /// samples the state as a sensor would: currents and backlash angles projected onto their
    /// limits ([`crate::drivetrain::DriveSystem::project_onto_limits`]), whatever the output settings (the run
    /// itself continues from the state as integrated).
    fn control_sample(&mut self, t: f64) {
        self.measured.copy_from_slice(&self.x);
        self.system.project_onto_limits(&mut self.measured);
        let x = self.system.layout().parts(&self.measured);
        let measurement = Measurement {
            t,
            q: x.q,
            qd: x.qd,
            currents: x.currents,
            backlash: x.backlash,
        };
        self.controller.sample(&measurement, &mut self.computed);
        let applied = self.hold.push(&self.computed);
        self.system.set_voltages(applied);
        if !self.tracking.is_empty() {
            self.controller.references(t, &mut self.references);
            for (axis, r) in self.tracking.iter_mut().zip(&self.references) {
                axis.add(t, r - self.x[axis.coordinate]);
            }
        }
    }

    /// Writes the row of time `t` to `sink`.
    fn write_row<S: FnMut(&[f64]) -> Result<(), SinkError>>(
        &mut self,
        t: f64,
        sink: &mut S,
    ) -> Result<(), Stop> {
        let mechanism = self.system.layout().mechanism();
        self.row[0] = t;
        self.row[1..self.drive_column].copy_from_slice(&self.x[mechanism]);
        let (drive, rest) =
            self.row[self.drive_column..].split_at_mut(self.end_column - self.drive_column);
        let (ends, references) = rest.split_at_mut(self.reference_column - self.end_column);
        self.system
            .write_outputs(t, &self.x, drive)
            .map_err(|e| (t, e.to_string()))?;
        if let Some(end_frames) = &mut self.end_frames {
            let q = &self.x[self.system.layout().positions()];
            end_frames.write_columns(q, &self.base.base_motion(t).angles, ends);
        }
        self.controller.references(t, references);
        sink(&self.row).map_err(|e| (t, format!("output: {e}")))?;
        self.rows += 1;
        Ok(())
    }

    /// Integrates over `[t0, t1]` (one fixed step, or one control period for dopri5).
    fn advance(&mut self, t0: f64, t1: f64, h: f64) -> Result<(), Stop> {
        let mut logged = Logged {
            system: &mut self.system,
            log: &mut self.log,
        };
        self.integrator
            .integrate(
                &mut logged,
                IntervalSettings::new(t0, t1, h).with_policy(self.policy),
                &mut self.x,
                &mut self.stats,
                |_| {},
            )
            .map_err(|e| (e.time, e.cause.to_string()))
    }

    fn run_fixed<S, P>(&mut self, sink: &mut S, progress: &mut P) -> Result<f64, Stop>
    where
        S: FnMut(&[f64]) -> Result<(), SinkError>,
        P: FnMut(f64),
    {
        let h = self.step;
        let total = self.total_steps();
        let per = self.steps_per_period as u64;
        // grid instants are computed from the step index, never accumulated
        let time = |i: u64| i as f64 * h;
        self.control_sample(0.0);
        self.write_row(0.0, sink)?;
        let mut since_row = 0;
        let mut start = 0;
        while start < total {
            if start > 0 {
                self.control_sample(time(start));
                self.check_step_rules(time(start));
            }
            let end = (start + per).min(total);
            for i in start..end {
                let (t0, t1) = (time(i), time(i + 1));
                self.advance(t0, t1, t1 - t0)?;
                since_row += 1;
                if since_row == self.decimation || i + 1 == total {
                    self.write_row(t1, sink)?;
                    since_row = 0;
                }
            }
            progress(time(end));
            start = end;
        }
        Ok(time(total))
    }

    /// Integrates one control period `[t0, t1]` of an adaptive method with the dense output on,
    /// and keeps `(t, x)` of every row time `k · dt` the steps pass in `self.pending`.
    fn advance_sampling(&mut self, t0: f64, t1: f64, dt: f64) -> Result<(), Stop> {
        let Simulation {
            integrator,
            system,
            log,
            x,
            stats,
            pending,
            next_output,
            policy,
            step,
            duration,
            ..
        } = self;
        let mut logged = Logged { system, log };
        pending.clear();
        let (dim, end) = (x.len(), *duration * (1.0 + 1e-12));
        let settings = IntervalSettings::new(t0, t1, *step)
            .with_policy(*policy)
            .with_dense_output();
        integrator
            .integrate(&mut logged, settings, x, stats, |accepted| {
                loop {
                    let t = *next_output as f64 * dt;
                    if t > accepted.t || t > end || pending.len() + 1 + dim > pending.capacity() {
                        break;
                    }
                    let at = pending.len();
                    pending.push(t);
                    pending.resize(at + 1 + dim, 0.0);
                    if accepted.state_at(t, &mut pending[at + 1..]).is_err() {
                        pending.truncate(at);
                        break;
                    }
                    *next_output += 1;
                }
            })
            .map_err(|e| (e.time, e.cause.to_string()))
    }

    /// Writes the rows kept by [`Simulation::advance_sampling`]; returns the time of the last.
    fn write_pending_rows<S: FnMut(&[f64]) -> Result<(), SinkError>>(
        &mut self,
        sink: &mut S,
    ) -> Result<Option<f64>, Stop> {
        let pending = std::mem::take(&mut self.pending);
        let mut last = None;
        let mut result = Ok(());
        for row in pending.chunks_exact(1 + self.x.len()) {
            self.row_state.copy_from_slice(&row[1..]);
            std::mem::swap(&mut self.x, &mut self.row_state);
            result = self.write_row(row[0], sink);
            std::mem::swap(&mut self.x, &mut self.row_state);
            if result.is_err() {
                break;
            }
            last = Some(row[0]);
        }
        self.pending = pending;
        result.map(|()| last)
    }

    /// Adaptive methods with `[output] interval`: rows at `k · dt` from the dense output, and
    /// at the end.
    fn run_adaptive_sampled<S, P>(
        &mut self,
        dt: f64,
        sink: &mut S,
        progress: &mut P,
    ) -> Result<f64, Stop>
    where
        S: FnMut(&[f64]) -> Result<(), SinkError>,
        P: FnMut(f64),
    {
        let periods = self.period_count();
        let (period, duration) = (self.period, self.duration);
        let time = |k: u64| (k as f64 * period).min(duration);
        self.control_sample(0.0);
        self.write_row(0.0, sink)?;
        let mut last_row = 0.0;
        for k in 0..periods {
            let (t0, t1) = (time(k), time(k + 1));
            if k > 0 {
                self.control_sample(t0);
            }
            self.advance_sampling(t0, t1, dt)?;
            if let Some(t) = self.write_pending_rows(sink)? {
                last_row = t;
            }
            progress(t1);
        }
        if last_row < duration * (1.0 - 1e-12) {
            self.write_row(duration, sink)?;
        }
        Ok(duration)
    }

    fn run_adaptive<S, P>(&mut self, sink: &mut S, progress: &mut P) -> Result<f64, Stop>
    where
        S: FnMut(&[f64]) -> Result<(), SinkError>,
        P: FnMut(f64),
    {
        if let Some(dt) = self.output_interval {
            return self.run_adaptive_sampled(dt, sink, progress);
        }
        let periods = self.period_count();
        let time = |k: u64, period: f64, duration: f64| (k as f64 * period).min(duration);
        let (period, duration) = (self.period, self.duration);
        self.control_sample(0.0);
        self.write_row(0.0, sink)?;
        let mut since_row = 0;
        for k in 0..periods {
            let (t0, t1) = (time(k, period, duration), time(k + 1, period, duration));
            if k > 0 {
                self.control_sample(t0);
            }
            self.advance(t0, t1, self.step)?;
            since_row += 1;
            if since_row == self.decimation || k + 1 == periods {
                self.write_row(t1, sink)?;
                since_row = 0;
            }
            progress(t1);
        }
        Ok(duration)
    }
}
