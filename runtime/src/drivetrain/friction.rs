//! Viscous (2.94)-(2.97) and dry stick-slip friction (2.98)-(2.104) of one joint.
//!
//! Slip: `T_as = −T_din sign(ω)` (2.98). Stuck (`|ω| < ω_min`, decided before each step): with
//! `T_outros` the sum of all other torques on the joint, inertial coupling included (from
//! [`super::stuck_solve`]), breakaway `T_as = −T_max sign(T_outros)` when `|T_outros| > T_max`
//! (2.99), else `T_as = −T_outros + T_numerico`, `T_numerico = −(μ T_max/ω_min) ω`
//! (2.101)-(2.104), clipped to `±T_max` (2.102). `|T_as| ≤ T_max` always.

use crate::model::JointFriction;

/// Viscous friction torque `T_av = −c ω` (2.94)-(2.97).
#[doc(alias = "T_av")]
#[inline]
pub fn viscous_torque(friction: &JointFriction, rate: f64) -> f64 {
    -friction.viscous * rate
}

/// Whether the joint takes part in the stick rule: it has dry friction (`T_max > 0`).
#[inline]
pub fn has_dry_friction(friction: &JointFriction) -> bool {
    friction.static_max > 0.0
}

/// The stick test of section 2.4.4: `|ω| < ω_min` (never for a joint without dry friction).
#[inline]
pub fn is_stuck(friction: &JointFriction, rate: f64) -> bool {
    has_dry_friction(friction) && rate.abs() < friction.stick_velocity
}

/// Numerical damping coefficient `c_numerico = μ T_max / ω_min` (2.104).
#[doc(alias = "c_numerico")]
#[inline]
pub fn numerical_damping_coefficient(friction: &JointFriction) -> f64 {
    friction.numerical_damping * friction.static_max / friction.stick_velocity
}

/// Slip dry friction `T_as = −T_din sign(ω)` (2.98); 0 at `ω = 0`.
#[inline]
pub fn slip_torque(friction: &JointFriction, rate: f64) -> f64 {
    if rate > 0.0 {
        -friction.dynamic
    } else if rate < 0.0 {
        friction.dynamic
    } else {
        0.0
    }
}

/// Dry friction of a stuck joint from its other torques, (2.99)-(2.104).
///
/// Returns `T_as` and whether the joint breaks away (`|T_outros| > T_max`; equality holds).
#[doc(alias = "T_as")]
#[inline]
pub fn stuck_torque(friction: &JointFriction, other_torque: f64, rate: f64) -> (f64, bool) {
    let t_max = friction.static_max;
    if other_torque.abs() > t_max {
        return (-t_max * other_torque.signum(), true);
    }
    let numerical = -numerical_damping_coefficient(friction) * rate;
    ((-other_torque + numerical).clamp(-t_max, t_max), false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fr() -> JointFriction {
        JointFriction {
            joint: 0,
            viscous: 0.1,
            dynamic: 0.2,
            static_max: 0.3,
            stick_velocity: 1e-3,
            numerical_damping: 0.5,
        }
    }

    #[test]
    fn stuck_torque_holds_breaks_away_and_clips() {
        let f = fr();
        // held: T_as = −T_outros − (0.5·0.3/1e-3)·ω = −0.1 − 150·1e-4 = −0.115
        let (t, away) = stuck_torque(&f, 0.1, 1e-4);
        assert!(!away && (t + 0.115).abs() < 1e-12);
        // at exactly T_max: still held
        assert!(!stuck_torque(&f, -0.3, 0.0).1);
        // breakaway
        assert_eq!(stuck_torque(&f, -0.31, 0.0), (0.3, true));
        // clipped by (2.102): −0.29 − 150·5e-4 → −0.3
        assert_eq!(stuck_torque(&f, 0.29, 5e-4), (-0.3, false));
        assert_eq!(slip_torque(&f, -2.0), 0.2);
        assert!(is_stuck(&f, 5e-4) && !is_stuck(&f, 1e-3));
    }
}
