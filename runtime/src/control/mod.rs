//! Digital control: the [`Controller`] trait, the PID of a load axis, the open-loop voltages (the
//! zero-order hold with delay of section 2.5 is `crate::drivetrain::ZeroOrderHold`).
//!
//! The simulation loop samples the state every control period `Δt` (an integer number of
//! integration steps), calls [`Controller::sample`], and pushes the voltages into the
//! [`crate::drivetrain::ZeroOrderHold`] (the one hold of the crate); the voltages applied during
//! `[t, t+Δt)` are those computed `delay` periods earlier (docs/conventions.md, "Zero-order hold"). Voltage saturation at the motor (2.142)-(2.145) belongs to
//! the drivetrain; a controller may limit its own output before that.

mod joint_torque;
mod open_loop;
mod pid;
mod scenario;

pub use joint_torque::{JointTorqueAxis, JointTorqueControl};
pub use open_loop::OpenLoop;
pub use pid::{AntiWindup, Pid, PidGains};
pub use scenario::{PidAxis, ScenarioController};

/// The state at a sampling instant, as a controller sees it (the whole state: a real controller
/// would measure less; it chooses what it reads).
#[derive(Clone, Copy, Debug)]
pub struct Measurement<'a> {
    /// Sample time, s.
    pub t: f64,
    /// Joint coordinates `q`, rad, in model order.
    pub q: &'a [f64],
    /// Joint rates `q̇`, rad/s.
    pub qd: &'a [f64],
    /// Motor currents, A, in model motor order.
    pub currents: &'a [f64],
    /// Backlash angles `θ_b`, rad, in model gear order (2.81).
    pub backlash: &'a [f64],
}

/// A digital controller: called once per control period with the sampled state; writes one
/// voltage per motor (model motor order). Implementations must not allocate in `sample`.
pub trait Controller: Send {
    /// Computes the motor voltages `out_voltages` (V) from the state sampled at `t`.
    fn sample(&mut self, measurement: &Measurement<'_>, out_voltages: &mut [f64]);

    /// Number of reference signals this controller follows (output columns `ref_<name>`).
    fn reference_count(&self) -> usize {
        0
    }

    /// Names of the references (e.g. the controlled coordinates), `reference_count()` of them.
    fn reference_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// The references at time `t` into `out` (length `reference_count()`), for outputs and plots.
    fn references(&self, _t: f64, _out: &mut [f64]) {}
}
