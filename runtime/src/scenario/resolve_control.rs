//! `[control]` of a scenario: the zero-order hold's period and delay, the initial voltages, the
//! open-loop voltages and the PID loops, each motor driven by at most one source.

use super::parse::{DEG, MAX_DELAY, R, Resolver};
use super::raw::{Named, RawAntiWindup, RawControl, RawJointControl, RawPid, RawProfile};
use super::{ControlSettings, IntegratorSettings};
use crate::control::{
    AntiWindup, JointTorqueAxis, JointTorqueControl, OpenLoop, Pid, PidAxis, PidGains,
    ScenarioController,
};
use crate::input::Number;
use crate::model::{Drivetrain, Model};
use crate::profiles::Profile;

impl Resolver {
    /// The hold settings and the controller; without `[control]` the period is the step and every
    /// motor gets 0 V.
    pub(super) fn control(
        &mut self,
        raw: Option<RawControl>,
        model: &Model,
        drivetrain: &Drivetrain,
        integrator: &IntegratorSettings,
    ) -> R<(ControlSettings, ScenarioController)> {
        let motors: Vec<String> = model.motors.iter().map(|m| m.name.clone()).collect();
        let mut control = ControlSettings {
            period: integrator.step,
            delay: 1,
            initial_voltages: vec![0.0; motors.len()],
        };
        let mut controller = ScenarioController {
            open_loop: OpenLoop {
                voltages: vec![None; motors.len()],
            },
            axes: Vec::new(),
        };
        let Some(raw) = raw else {
            return Ok((control, controller));
        };
        control.period = self.period(raw.period, integrator)?;
        if let Some(delay) = raw.delay {
            control.delay = self.delay(self.whole("control.delay", delay, 0)?, control.period)?;
        }
        for (name, x) in &raw.initial_voltage {
            let field = format!("control.initial_voltage.{name}");
            let Some(i) = motors.iter().position(|m| m == name) else {
                return Err(self.err(
                    &field,
                    self.written(&field),
                    format!("no motor of that name (motors: {})", motors.join(", ")),
                ));
            };
            control.initial_voltages[i] = x.0;
        }
        controller.open_loop.voltages =
            self.named_profiles("control.open_loop", raw.open_loop, &motors, "motor", false)?;
        controller.axes = self.pid_axes(raw.pid, model, drivetrain, &controller, control.period)?;
        Ok((control, controller))
    }

    /// `control.period`: > 0, not below the step, a whole number of steps (fixed-step methods).
    fn period(&self, period: Number, integrator: &IntegratorSettings) -> R<f64> {
        let period = self.positive("control.period", period)?;
        let h = integrator.step;
        if h > period {
            return Err(self.err(
                "integrator.step",
                format!("{h}"),
                format!("must not exceed the control period ({period} s)"),
            ));
        }
        let ratio = period / h;
        if !integrator.method.is_adaptive() && (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err(self.err(
                "control.period",
                format!("{period}"),
                format!(
                    "must be a whole number of integration steps (step {h} s gives {ratio} steps)"
                ),
            ));
        }
        Ok(period)
    }

    /// `control.delay`: at most the run's number of periods and [`MAX_DELAY`].
    fn delay(&self, delay: usize, period: f64) -> R<usize> {
        let periods = (self.duration / period).ceil();
        if delay as f64 > periods.min(MAX_DELAY as f64) {
            return Err(self.err(
                "control.delay",
                format!("{delay}"),
                format!(
                    "must not exceed the run's {periods} control periods nor {MAX_DELAY} \
                     (the hold stores every pending output)"
                ),
            ));
        }
        Ok(delay)
    }

    /// `[control.pid.COORD]` loops, sorted by joint; each drives one motor no other source
    /// drives.
    fn pid_axes(
        &mut self,
        raw: Named<RawPid>,
        model: &Model,
        drivetrain: &Drivetrain,
        controller: &ScenarioController,
        period: f64,
    ) -> R<Vec<PidAxis>> {
        let mut driven: Vec<Option<String>> = controller
            .open_loop
            .voltages
            .iter()
            .map(|v| {
                v.as_ref()
                    .map(|_| "an open-loop voltage (control.open_loop)".into())
            })
            .collect();
        let mut axes = Vec::new();
        for (joint_name, pid) in raw {
            let path = format!("control.pid.{joint_name}");
            let (joint, motor, sign) = self.pid_motor(&path, &joint_name, model, drivetrain)?;
            if let Some(by) = &driven[motor] {
                return Err(self.err(
                    path,
                    "{...}",
                    format!(
                        "motor {} is already driven by {by}",
                        model.motors[motor].name
                    ),
                ));
            }
            driven[motor] = Some(format!("the PID of {joint_name}"));
            let voltage_limit = drivetrain.motors[motor].voltage_limit;
            let (gains, limit, anti_windup, reference) = self.pid(&path, pid, voltage_limit)?;
            axes.push(PidAxis {
                joint,
                joint_name,
                motor,
                sign,
                reference,
                pid: Pid::new(gains, limit, anti_windup, period),
            });
        }
        axes.sort_by_key(|a| a.joint);
        Ok(axes)
    }

    /// The joint of a PID on `joint_name` and the motor that drives it with the sign of its
    /// gear: the motor on the rotor of the gear whose load is the joint, else the motor on it.
    fn pid_motor(
        &self,
        path: &str,
        joint_name: &str,
        model: &Model,
        drivetrain: &Drivetrain,
    ) -> R<(usize, usize, f64)> {
        let Some(joint) = model.coordinate_index(joint_name) else {
            return Err(self.err(
                path,
                "{...}",
                format!(
                    "no joint coordinate of that name (coordinates: {})",
                    model.coordinates().join(", ")
                ),
            ));
        };
        let motor_on = |j: usize| drivetrain.motors.iter().position(|m| m.joint == j);
        let via_gear = drivetrain
            .gears
            .iter()
            .find(|g| g.load == joint)
            .and_then(|g| motor_on(g.rotor).map(|k| (k, g.ratio.signum())));
        let direct = motor_on(joint).map(|k| (k, 1.0));
        let Some((motor, sign)) = via_gear.or(direct) else {
            return Err(self.err(
                path,
                "{...}",
                "no motor drives this joint (neither a motor on it nor a gear whose load it is, \
                 with a motor on the rotor)",
            ));
        };
        Ok((joint, motor, sign))
    }

    /// `[joint_control.COORD]`: a torque law per joint coordinate (not one a PID loop controls:
    /// both would write `ref_COORD`), sorted by joint.
    pub(super) fn joint_control(
        &mut self,
        raw: Named<RawJointControl>,
        model: &Model,
        controller: &ScenarioController,
    ) -> R<JointTorqueControl> {
        let mut axes = Vec::new();
        for (joint_name, c) in raw {
            let path = format!("joint_control.{joint_name}");
            let at = |key: &str| format!("{path}.{key}");
            let Some(joint) = model.coordinate_index(&joint_name) else {
                return Err(self.err(
                    &path,
                    "{...}",
                    format!(
                        "no joint coordinate of that name (coordinates: {})",
                        model.coordinates().join(", ")
                    ),
                ));
            };
            if controller.axes.iter().any(|a| a.joint == joint) {
                return Err(self.err(
                    &path,
                    "{...}",
                    format!("control.pid.{joint_name} already controls this joint"),
                ));
            }
            let gain = |key: &str, x: Option<Number>| {
                x.map_or(Ok(0.0), |x| self.non_negative(&at(key), x))
            };
            let torque_limit = match c.torque_limit {
                Some(x) => self.positive(&at("torque_limit"), x)?,
                None => f64::INFINITY,
            };
            axes.push(JointTorqueAxis {
                joint,
                kp: self.non_negative(&at("kp"), c.kp)?,
                kd: gain("kd", c.kd)?,
                feedforward: gain("feedforward", c.feedforward)?,
                torque_limit,
                reference: self.reference(&path, c.reference, c.reference_deg)?,
                joint_name,
            });
        }
        axes.sort_by_key(|a| a.joint);
        Ok(JointTorqueControl { axes })
    }

    /// `reference` or `reference_deg` at `path` (default 0 rad), not both.
    fn reference(
        &mut self,
        path: &str,
        radians: Option<RawProfile>,
        degrees: Option<RawProfile>,
    ) -> R<Profile> {
        let at = |key: &str| format!("{path}.{key}");
        Ok(match (radians, degrees) {
            (Some(_), Some(_)) => {
                let field = at("reference_deg");
                return Err(self.err(
                    &field,
                    self.written(&field),
                    "give reference or reference_deg, not both",
                ));
            }
            (Some(v), None) => self.profile(&at("reference"), v, 1.0)?,
            (None, Some(v)) => self.profile(&at("reference_deg"), v, DEG)?,
            (None, None) => Profile::Constant(0.0),
        })
    }

    /// Gains, output limit, anti-windup and reference of one loop at `path`.
    fn pid(
        &mut self,
        path: &str,
        raw: RawPid,
        voltage_limit: Option<f64>,
    ) -> R<(PidGains, f64, AntiWindup, Profile)> {
        let at = |key: &str| format!("{path}.{key}");
        let gain =
            |key: &str, x: Option<Number>| x.map_or(Ok(0.0), |x| self.non_negative(&at(key), x));
        let gains = PidGains {
            kp: self.non_negative(&at("kp"), raw.kp)?,
            ki: gain("ki", raw.ki)?,
            kd: gain("kd", raw.kd)?,
            derivative_filter: gain("derivative_filter", raw.derivative_filter)?,
        };
        let limit = match raw.output_limit {
            Some(x) => self.positive(&at("output_limit"), x)?,
            None => voltage_limit.unwrap_or(f64::INFINITY),
        };
        let tracking = raw
            .tracking_time
            .map(|t| self.positive(&at("tracking_time"), t))
            .transpose()?;
        let anti_windup = match (raw.anti_windup, tracking) {
            (RawAntiWindup::Conditional, None) => AntiWindup::ConditionalIntegration,
            (RawAntiWindup::Conditional, Some(t)) => {
                return Err(self.err(
                    at("tracking_time"),
                    format!("{t}"),
                    "applies to anti_windup = \"back-calculation\" only",
                ));
            }
            (RawAntiWindup::BackCalculation, Some(t)) => {
                AntiWindup::BackCalculation { tracking_time: t }
            }
            (RawAntiWindup::BackCalculation, None) => {
                return Err(self.err(
                    at("tracking_time"),
                    "(missing)",
                    "required with anti_windup = \"back-calculation\" (s)",
                ));
            }
        };
        let reference = self.reference(path, raw.reference, raw.reference_deg)?;
        Ok((gains, limit, anti_windup, reference))
    }
}
