//! The controller a scenario file describes: open-loop voltages plus PID axes on load angles.

use super::{Controller, Measurement, OpenLoop, Pid};
use crate::profiles::Profile;

/// One PID loop: the angle of `joint` follows `reference` by driving `motor`.
#[derive(Clone, Debug, PartialEq)]
pub struct PidAxis {
    /// Controlled coordinate (model order), e.g. the load angle `alpha`.
    pub joint: usize,
    /// Its name (for the reference column `ref_<name>`).
    pub joint_name: String,
    /// The motor that drives it: the one whose gear's load is `joint`, or the one on `joint`.
    pub motor: usize,
    /// `sign(N)` of that gear (+1 without a gear): a positive voltage turns the rotor positive and
    /// the load by `θ_rotor/N`, so the PID output is multiplied by it.
    pub sign: f64,
    /// `r(t)`, rad; its rate `ṙ` enters the derivative term.
    pub reference: Profile,
    pub pid: Pid,
}

/// Open-loop voltages for some motors and PID axes for others (a motor has at most one source).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScenarioController {
    pub open_loop: OpenLoop,
    pub axes: Vec<PidAxis>,
}

impl Controller for ScenarioController {
    fn sample(&mut self, m: &Measurement<'_>, out: &mut [f64]) {
        self.open_loop.sample(m, out);
        for axis in &mut self.axes {
            let [r, rd, _] = axis.reference.evaluate(m.t);
            let u = axis.pid.update(r - m.q[axis.joint], rd - m.qd[axis.joint]);
            out[axis.motor] = axis.sign * u;
        }
    }

    fn reference_count(&self) -> usize {
        self.axes.len()
    }

    fn reference_names(&self) -> Vec<String> {
        self.axes.iter().map(|a| a.joint_name.clone()).collect()
    }

    fn references(&self, t: f64, out: &mut [f64]) {
        for (o, a) in out.iter_mut().zip(&self.axes) {
            *o = a.reference.value(t);
        }
    }
}
