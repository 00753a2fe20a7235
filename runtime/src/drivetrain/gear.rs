//! Gear with flexibility, damping and backlash, (2.74)-(2.93).
//!
//! `θ_d = θ_rotor/N − θ_load` (2.79), `T_E = k_s(θ_d − θ_b) + c_s(θ̇_d − θ̇_b)` (2.77), the
//! backlash angle `θ_b ∈ [−η, η]` a state with the switching rate (2.81). Writing
//! `v = θ̇_d + (k_s/c_s)(θ_d − θ_b)`, (2.77) is `T_E = c_s (v − θ̇_b)`: zero inside the gap
//! (`θ̇_b = v`), `c_s max(v, 0) ≥ 0` at `θ_b = +η`, `c_s min(v, 0) ≤ 0` at `θ_b = −η`
//! (docs/conventions.md "Readings": the sides follow (2.81) itself).
//!
//! Limits (docs/conventions.md): `η = 0` gives `θ̇_b = 0`, a plain spring-damper; `c_s = 0` is the limit of
//! (2.81) as `c_s → 0`, where `θ_b` follows `clip(θ_d, −η, η)` at once and
//! `T_E = k_s dz(θ_d, η)`, a dead-zone spring.

use crate::model::Gear;

/// Relative slack of the contact tests `θ_b ≥ η`, `θ_b ≤ −η`.
pub const CONTACT_SLACK: f64 = 1e-10;

/// Which side of the backlash gap a gear is on, decided at the start of each step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Contact {
    /// `|θ_b| < η`: passing through the gap, `T_E = 0`.
    #[default]
    Free,
    /// `θ_b = +η`: `T_E ≥ 0`, third line of (2.81) (`min(0, ·)`).
    Upper,
    /// `θ_b = −η`: `T_E ≤ 0`, first line of (2.81) (`max(0, ·)`).
    Lower,
    /// `η = 0`: no gap, always engaged, `T_E` of either sign.
    NoGap,
}

impl Contact {
    /// The CSV column `contact_<gear>`: 0 free, +1 upper, −1 lower, 2 no gap.
    pub fn code(self) -> f64 {
        match self {
            Contact::Free => 0.0,
            Contact::Upper => 1.0,
            Contact::Lower => -1.0,
            Contact::NoGap => 2.0,
        }
    }
}

/// Gear deflection `θ_d = θ_rotor/N − θ_load` (2.79) and its rate (2.80).
#[doc(alias = "theta_d")]
#[inline]
pub fn gear_deflection(gear: &Gear, q: &[f64], qd: &[f64]) -> (f64, f64) {
    (
        q[gear.rotor] / gear.ratio - q[gear.load],
        qd[gear.rotor] / gear.ratio - qd[gear.load],
    )
}

/// Dead zone `dz(x, η)`: 0 on `[−η, η]`, `x ∓ η` outside.
#[inline]
pub fn dead_zone(x: f64, eta: f64) -> f64 {
    if x > eta {
        x - eta
    } else if x < -eta {
        x + eta
    } else {
        0.0
    }
}

/// Shaft torque `T_E` (2.77) and backlash rate `θ̇_b` (2.81) at deflection `(θ_d, θ̇_d)`,
/// backlash angle `θ_b` and contact mode `contact`.
#[doc(alias = "T_E")]
#[inline]
pub fn shaft_torque_and_backlash_rate(
    gear: &Gear,
    contact: Contact,
    theta_d: f64,
    theta_d_rate: f64,
    theta_b: f64,
) -> (f64, f64) {
    let (k_s, c_s, eta) = (gear.stiffness, gear.damping, gear.backlash);
    if eta == 0.0 {
        return (k_s * (theta_d - theta_b) + c_s * theta_d_rate, 0.0);
    }
    if c_s == 0.0 {
        // limit c_s → 0: θ_b = clip(θ_d, −η, η), θ̇_b its derivative
        let rate = if theta_d.abs() < eta {
            theta_d_rate
        } else {
            0.0
        };
        return (k_s * dead_zone(theta_d, eta), rate);
    }
    let v = theta_d_rate + k_s / c_s * (theta_d - theta_b);
    let rate = match contact {
        Contact::Free => v,
        Contact::Upper => v.min(0.0),
        Contact::Lower => v.max(0.0),
        Contact::NoGap => 0.0,
    };
    (c_s * (v - rate), rate)
}

/// `v = θ̇_d + (k_s/c_s)(θ_d − θ_b)`, the rate (2.81) gives `θ_b` in the gap (`c_s > 0`).
fn gap_rate(gear: &Gear, theta_d: f64, theta_d_rate: f64, theta_b: f64) -> f64 {
    theta_d_rate + gear.stiffness / gear.damping * (theta_d - theta_b)
}

/// Decides the contact side at the start of a step and projects `θ_b` onto `[−η, η]` (the
/// `located` policy). `θ_b ≥ η` → upper while the gear pushes (`v ≥ 0`), `θ_b ≤ −η` → lower
/// while `v ≤ 0`, `θ_b` clamped onto the side; a gear at a side that pulls away (`v` of the
/// other sign: `T_E` would change sign) is free — the sign of the contact event `s v`, so that
/// a separation located by that event is decided where it is located. For `c_s = 0`, `θ_b` is
/// set to `clip(θ_d)` and the side read from `θ_d`. Returns the mode and whether `θ_b` changed.
pub fn decide_contact(
    gear: &Gear,
    theta_d: f64,
    theta_d_rate: f64,
    theta_b: &mut f64,
) -> (Contact, bool) {
    let eta = gear.backlash;
    let before = *theta_b;
    let contact = if eta == 0.0 {
        *theta_b = 0.0;
        Contact::NoGap
    } else if gear.damping == 0.0 {
        *theta_b = theta_d.clamp(-eta, eta);
        if theta_d >= eta * (1.0 - CONTACT_SLACK) {
            Contact::Upper
        } else if theta_d <= -eta * (1.0 - CONTACT_SLACK) {
            Contact::Lower
        } else {
            Contact::Free
        }
    } else {
        let x = *theta_b;
        let side = if x >= eta * (1.0 - CONTACT_SLACK) {
            1.0
        } else if x <= -eta * (1.0 - CONTACT_SLACK) {
            -1.0
        } else {
            0.0
        };
        if side != 0.0 {
            *theta_b = side * eta;
        }
        let v = gap_rate(gear, theta_d, theta_d_rate, *theta_b);
        match side {
            s if s > 0.0 && v >= 0.0 => Contact::Upper,
            s if s < 0.0 && v <= 0.0 => Contact::Lower,
            _ => Contact::Free,
        }
    };
    (contact, *theta_b != before)
}

/// The contact side the state gives by itself, (2.81) read in every right-hand-side evaluation
/// (the `thesis` policy): `θ_b ≥ η` upper, `θ_b ≤ −η` lower, else free (`c_s = 0`: from `θ_d`);
/// no projection. At a side (2.81) holds `θ_b` while the gear pushes and lets it go back into
/// the gap when it pulls, so `θ_b` passes `±η` by no more than the entering step's overshoot.
#[inline]
pub fn contact_from_state(gear: &Gear, theta_d: f64, theta_b: f64) -> Contact {
    let eta = gear.backlash;
    if eta == 0.0 {
        return Contact::NoGap;
    }
    let x = if gear.damping == 0.0 {
        theta_d
    } else {
        theta_b
    };
    if x >= eta {
        Contact::Upper
    } else if x <= -eta {
        Contact::Lower
    } else {
        Contact::Free
    }
}

/// Event function of a gear under `contact`: free, `η − |θ_b|` (zero on reaching a side; the
/// smallest positive number when free exactly at a side and moving back in); in contact on
/// side `s`, `s v` (negative once the gear pulls away: `T_E` would change sign).
/// For `c_s = 0` the same with `θ_d` in place of `θ_b` and `s θ_d − η` in contact. `1` if `η = 0`.
pub fn contact_event(
    gear: &Gear,
    contact: Contact,
    theta_d: f64,
    theta_d_rate: f64,
    theta_b: f64,
) -> f64 {
    let (k_s, c_s, eta) = (gear.stiffness, gear.damping, gear.backlash);
    if eta == 0.0 {
        return 1.0;
    }
    let side = match contact {
        Contact::Upper => 1.0,
        Contact::Lower => -1.0,
        Contact::Free if c_s == 0.0 => return eta - theta_d.abs(),
        Contact::Free => {
            let g = eta - theta_b.abs();
            // Free exactly at a side (just separated, θ_b moving back into the gap): inside, as
            // the mode decision says, not a zero that a located cut would take for a crossing.
            let pulling_in = theta_b.signum() * (theta_d_rate + k_s / c_s * (theta_d - theta_b));
            return if g == 0.0 && pulling_in < 0.0 {
                f64::MIN_POSITIVE
            } else {
                g
            };
        }
        Contact::NoGap => return 1.0,
    };
    if c_s == 0.0 {
        side * theta_d - eta
    } else {
        side * (theta_d_rate + k_s / c_s * (theta_d - theta_b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gear(damping: f64, backlash: f64) -> Gear {
        Gear {
            name: "g".into(),
            rotor: 0,
            load: 1,
            ratio: 10.0,
            stiffness: 100.0,
            damping,
            backlash,
        }
    }

    #[test]
    fn torque_is_zero_in_the_gap_and_signed_at_the_sides() {
        let g = gear(0.5, 0.01);
        let (t, _) = shaft_torque_and_backlash_rate(&g, Contact::Free, 0.005, 3.0, 0.0);
        assert_eq!(t, 0.0);
        // upper side, pushing: v = 1 + 200 (0.02 − 0.01) = 3 → T_E = 0.5·3 = 1.5, θ̇_b = 0
        let (t, r) = shaft_torque_and_backlash_rate(&g, Contact::Upper, 0.02, 1.0, 0.01);
        assert!((t - 1.5).abs() < 1e-12 && r == 0.0);
        // upper side, pulling away: v < 0 → T_E = 0, θ̇_b = v
        let (t, r) = shaft_torque_and_backlash_rate(&g, Contact::Upper, 0.01, -1.0, 0.01);
        assert!(t == 0.0 && r == -1.0);
    }

    #[test]
    fn zero_damping_is_a_dead_zone_spring() {
        let g = gear(0.0, 0.01);
        let (t, r) = shaft_torque_and_backlash_rate(&g, Contact::Free, 0.03, 2.0, 0.0);
        assert!((t - 100.0 * 0.02).abs() < 1e-12 && r == 0.0);
        let (t, r) = shaft_torque_and_backlash_rate(&g, Contact::Free, -0.004, 2.0, 0.0);
        assert!(t == 0.0 && r == 2.0);
        let mut tb = 0.0;
        assert_eq!(
            decide_contact(&g, -0.03, 0.0, &mut tb),
            (Contact::Lower, true)
        );
        assert_eq!(tb, -0.01);
    }

    /// At a side the located decision follows the sign of `v`: pushing stays in contact,
    /// pulling away is free (the contact event `s v` changes sign there).
    #[test]
    fn a_gear_pulling_away_from_a_side_is_free() {
        let g = gear(0.5, 0.01);
        let mut tb = 0.01;
        // v = θ̇_d + 200 (θ_d − θ_b): θ_d = 0.01, θ̇_d = 1 → v = 1 > 0: contact
        assert_eq!(decide_contact(&g, 0.01, 1.0, &mut tb).0, Contact::Upper);
        assert_eq!(decide_contact(&g, 0.01, -1.0, &mut tb).0, Contact::Free);
        assert_eq!(tb, 0.01);
        let e = contact_event(&g, Contact::Free, 0.01, -1.0, tb);
        assert!(e > 0.0, "free at the side moving in: event {e}");
        assert_eq!(contact_from_state(&g, 0.0, 0.0100001), Contact::Upper);
        assert_eq!(contact_from_state(&g, 0.0, 0.0099), Contact::Free);
    }

    #[test]
    fn no_backlash_is_a_spring_damper() {
        let g = gear(0.5, 0.0);
        let (t, r) = shaft_torque_and_backlash_rate(&g, Contact::NoGap, -0.02, 1.0, 0.0);
        assert!((t - (-2.0 + 0.5)).abs() < 1e-12 && r == 0.0);
    }
}
