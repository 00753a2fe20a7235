//! DC motor with armature current limiter, (2.59)-(2.69), and voltage saturation (2.142)-(2.145).
//!
//! `T_ele = k_torque i` (2.59); `di/dt = (u − R i − k_fcm ω)/L` (2.62). The limiter holds
//! `di/dt = 0`, `T_ele = ±k_torque i_L` (2.63)-(2.64), (2.68)-(2.69) while the electrical steady
//! state `(u − k_fcm ω)/R` pushes beyond the limit, (2.66)-(2.67). The mode is decided at the start
//! of each step ([`decide_saturation`]); docs/conventions.md "Readings": clamp `i` to `±i_L` on entry, leave
//! when the inequality fails.

use crate::model::Motor;

/// Relative slack of the entry test `|i| ≥ i_L`: a located integrator lands on the limit from
/// either side, within rounding.
pub const LIMIT_SLACK: f64 = 1e-10;

/// Mode of a motor's current limiter, (2.63)-(2.69).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Saturation {
    /// `|i| < i_L` or the steady state pulls the current back inside: (2.62) applies.
    #[default]
    Off,
    /// `i = +i_L`, `di/dt = 0`, `T_ele = +k_torque i_L`, (2.63)-(2.66).
    Upper,
    /// `i = −i_L`, `di/dt = 0`, `T_ele = −k_torque i_L`, (2.67)-(2.69).
    Lower,
}

impl Saturation {
    /// `+1`, `−1`, or `0` when off (the CSV column `saturated_<motor>`).
    pub fn sign(self) -> f64 {
        match self {
            Saturation::Off => 0.0,
            Saturation::Upper => 1.0,
            Saturation::Lower => -1.0,
        }
    }
}

/// Voltage saturation (2.142)-(2.145): the commanded voltage clipped to `±u_max`.
#[doc(alias = "U_L")]
#[inline]
pub fn saturate_voltage(commanded: f64, voltage_limit: Option<f64>) -> f64 {
    match voltage_limit {
        Some(u_max) => commanded.clamp(-u_max, u_max),
        None => commanded,
    }
}

/// The electrical steady-state current `(u − k_fcm ω)/R` of (2.65)-(2.67).
#[inline]
pub fn steady_state_current(motor: &Motor, voltage: f64, rotor_rate: f64) -> f64 {
    (voltage - motor.back_emf_constant * rotor_rate) / motor.resistance
}

/// Electric torque `T_ele` (2.59) and current rate `di/dt` (2.62) in mode `mode`.
///
/// While off, a current beyond `i_L` (an overshoot inside a step, clamped at the next mode
/// update) drives the torque with the limit value: the limiter never lets more through.
#[doc(alias = "T_ele")]
#[inline]
pub fn electric_torque_and_current_rate(
    motor: &Motor,
    mode: Saturation,
    current: f64,
    voltage: f64,
    rotor_rate: f64,
) -> (f64, f64) {
    match (mode, motor.current_limit) {
        (Saturation::Upper, Some(i_l)) => (motor.torque_constant * i_l, 0.0),
        (Saturation::Lower, Some(i_l)) => (-motor.torque_constant * i_l, 0.0),
        (_, limit) => {
            let i_eff = match limit {
                Some(i_l) => current.clamp(-i_l, i_l),
                None => current,
            };
            let di = (voltage - motor.resistance * current - motor.back_emf_constant * rotor_rate)
                / motor.inductance;
            (motor.torque_constant * i_eff, di)
        }
    }
}

/// Decides the limiter mode at the start of a step and clamps the current onto `[−i_L, i_L]`.
///
/// Enter (or stay in) saturation on the side `s` when `s i ≥ i_L` and `s (u − k_fcm ω)/R ≥ i_L`
/// (2.66)/(2.67); otherwise off. A current found beyond the limit is clamped in either case, so
/// the state never holds `|i| > i_L`. Returns the mode and whether `current` was changed.
pub fn decide_saturation(
    motor: &Motor,
    current: &mut f64,
    voltage: f64,
    rotor_rate: f64,
) -> (Saturation, bool) {
    let Some(i_l) = motor.current_limit else {
        return (Saturation::Off, false);
    };
    let steady = steady_state_current(motor, voltage, rotor_rate);
    let at_limit = current.abs() >= i_l * (1.0 - LIMIT_SLACK);
    let side = if *current >= 0.0 { 1.0 } else { -1.0 };
    let before = *current;
    if at_limit {
        *current = side * i_l;
    }
    let mode = if at_limit && side * steady >= i_l {
        if side > 0.0 {
            Saturation::Upper
        } else {
            Saturation::Lower
        }
    } else {
        Saturation::Off
    };
    (mode, *current != before)
}

/// The limiter mode the state gives by itself, (2.63)-(2.69) read in every right-hand-side
/// evaluation (the `thesis` policy): `s i ≥ i_L` and `s (u − k_fcm ω)/R ≥ i_L` on the side `s`;
/// no projection. A current that a step carried past the limit is held there while the push
/// lasts (`di/dt = 0`, (2.63)) and drives the torque with `±i_L`; once the push ends (2.62)
/// brings it back.
#[inline]
pub fn saturation_from_state(
    motor: &Motor,
    current: f64,
    voltage: f64,
    rotor_rate: f64,
) -> Saturation {
    let Some(i_l) = motor.current_limit else {
        return Saturation::Off;
    };
    // the steady-state current (a division) only where the current is at a limit: in every
    // right-hand-side evaluation under `thesis`, and rarely needed
    let steady = || steady_state_current(motor, voltage, rotor_rate);
    if current >= i_l && steady() >= i_l {
        Saturation::Upper
    } else if current <= -i_l && steady() <= -i_l {
        Saturation::Lower
    } else {
        Saturation::Off
    }
}

/// Event function of the limiter under mode `mode`: off, `i_L − |i|` (zero when the limit is
/// reached); saturated on side `s`, `s (u − k_fcm ω)/R − i_L` (negative once (2.66)/(2.67)
/// fails). `1` for a motor without a limiter.
pub fn saturation_event(
    motor: &Motor,
    mode: Saturation,
    current: f64,
    voltage: f64,
    rotor_rate: f64,
) -> f64 {
    let Some(i_l) = motor.current_limit else {
        return 1.0;
    };
    match mode {
        Saturation::Off => {
            let g = i_l - current.abs();
            // Off exactly at the limit (just left it, the current falling back): inside, as the
            // mode decision says, not a zero that a located cut would take for a crossing.
            let inward = current.signum() * steady_state_current(motor, voltage, rotor_rate) < i_l;
            if g == 0.0 && inward {
                f64::MIN_POSITIVE
            } else {
                g
            }
        }
        m => m.sign() * steady_state_current(motor, voltage, rotor_rate) - i_l,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motor() -> Motor {
        Motor {
            name: "M".into(),
            joint: 0,
            resistance: 2.0,
            inductance: 1e-3,
            torque_constant: 0.05,
            back_emf_constant: 0.05,
            current_limit: Some(1.5),
            voltage_limit: Some(12.0),
        }
    }

    #[test]
    fn voltage_saturates_symmetrically() {
        assert_eq!(saturate_voltage(15.0, Some(12.0)), 12.0);
        assert_eq!(saturate_voltage(-15.0, Some(12.0)), -12.0);
        assert_eq!(saturate_voltage(5.0, Some(12.0)), 5.0);
        assert_eq!(saturate_voltage(-500.0, None), -500.0);
    }

    #[test]
    fn limiter_enters_clamps_and_leaves() {
        let m = motor();
        // u = 10 V at rest: steady state 5 A > 1.5 A, current overshot to 1.6 A → clamp, Upper
        let mut i = 1.6;
        assert_eq!(
            decide_saturation(&m, &mut i, 10.0, 0.0),
            (Saturation::Upper, true)
        );
        assert_eq!(i, 1.5);
        let (t, di) = electric_torque_and_current_rate(&m, Saturation::Upper, i, 10.0, 0.0);
        assert_eq!((t, di), (0.05 * 1.5, 0.0));
        // voltage drops to 2 V: steady state 1 A < 1.5 A → leaves; di/dt = (2 − 3)/1e-3 < 0
        assert_eq!(
            decide_saturation(&m, &mut i, 2.0, 0.0),
            (Saturation::Off, false)
        );
        let (_, di) = electric_torque_and_current_rate(&m, Saturation::Off, i, 2.0, 0.0);
        assert!((di + 1000.0).abs() < 1e-9);
        // negative side
        let mut i = -1.5;
        assert_eq!(
            decide_saturation(&m, &mut i, -10.0, 0.0).0,
            Saturation::Lower
        );
        assert!(saturation_event(&m, Saturation::Lower, i, -10.0, 0.0) > 0.0);
        assert!(saturation_event(&m, Saturation::Lower, i, -2.0, 0.0) < 0.0);
    }
}
