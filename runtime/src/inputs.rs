//! Time-varying inputs of a simulation that are not states: the prescribed base motion and the
//! external torques on the joints (disturbances, or the actuator torque `T_EX` of the
//! flexible-manipulator paper (4.7)). Scenario profiles implement these; the drivetrain system
//! evaluates them at every right-hand-side call. Implementations must not allocate.

use crate::dynamics::BaseMotion;

/// The prescribed motion of the base body 0 as a function of time.
pub trait BaseMotionSource: Send + Sync {
    /// Base angles, rates, accelerations and the motion of point a at time `t` (s).
    fn base_motion(&self, t: f64) -> BaseMotion;
}

/// A base that keeps one motion forever (e.g. [`BaseMotion::FIXED`]).
impl BaseMotionSource for BaseMotion {
    fn base_motion(&self, _t: f64) -> BaseMotion {
        *self
    }
}

/// External generalized torques on the joints as a function of time, N m, one per coordinate.
pub trait TorqueSource: Send + Sync {
    /// Writes the torque on each coordinate at time `t` into `out` (length `n`); they add to `Ξ`.
    fn torques(&self, t: f64, out: &mut [f64]);

    /// Whether every torque is 0 at every time, so that a caller may skip
    /// [`TorqueSource::torques`] (the simulator then zeroes `out` itself). The default, `false`,
    /// is always correct.
    fn is_zero(&self) -> bool {
        false
    }
}

/// No external torque.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoTorque;

impl TorqueSource for NoTorque {
    fn torques(&self, _t: f64, out: &mut [f64]) {
        out.fill(0.0);
    }

    fn is_zero(&self) -> bool {
        true
    }
}

/// External forces and moments at the model's load points as a function of time: six numbers per
/// load point (`F_x F_y F_z` N, `M_x M_y M_z` N m, G components), the `load` input of
/// [`crate::Dynamics::load_generalized_force`].
pub trait LoadSource: Send + Sync {
    /// Writes the loads at time `t` into `out` (length 6 × load points).
    fn loads(&self, t: f64, out: &mut [f64]);
}
