//! Drivetrain physics against closed-form results (each test derives the result it checks).
//! Integration: fixed-step RK4 under the thesis policy (modes updated before each step).

mod drivetrain_support;

use drivetrain_support::*;
use eomgen_runtime::drivetrain::{Contact, Saturation};
use eomgen_runtime::model::Drivetrain;
use eomgen_runtime::{OdeSystem, SwitchedSystem};

/// Single rotor of inertia J with a DC motor (no limiter) and viscous friction c, u = 6 V from
/// rest. `J ω̇ = k_t i − c ω`, `L di/dt = u − R i − k_e ω` (2.59)-(2.62), (2.94).
/// Laplace with zero initial state: `Ω(s) = k_t U/(s (J s + c)(L s + R) + k_t k_e s)`, i.e.
/// `s² + (c/J + R/L) s + (c R + k_t k_e)/(J L) = 0` with real roots λ1, λ2 (overdamped here) and
/// `ω(t) = ω_ss [1 + (λ2 e^{λ1 t} − λ1 e^{λ2 t})/(λ1 − λ2)]` (ω(0) = 0, ω̇(0) = k_t i(0)/J = 0),
/// `ω_ss = k_t u/(c R + k_t k_e)`, `i_ss = c ω_ss / k_t`.
#[test]
fn motor_step_response_and_steady_state_speed() {
    let (j, c, u) = (1e-4, 1e-4, 6.0);
    let m = motor(0, None);
    let (r, l, kt, ke) = (
        m.resistance,
        m.inductance,
        m.torque_constant,
        m.back_emf_constant,
    );
    let drivetrain = Drivetrain {
        motors: vec![m],
        friction: vec![friction(0, c, 0.0, 0.0, 0.0, 0.5)],
        ..Default::default()
    };
    let mut sys = system(ConstantMassMatrix::diagonal(&[j]), drivetrain, no_torque());
    sys.set_voltages(&[u]);
    let a = c / j + r / l;
    let b = (c * r + kt * ke) / (j * l);
    let disc = (a * a - 4.0 * b).sqrt();
    let (l1, l2) = ((-a + disc) / 2.0, (-a - disc) / 2.0);
    let w_ss = kt * u / (c * r + kt * ke);
    let omega = |t: f64| w_ss * (1.0 + (l2 * (l1 * t).exp() - l1 * (l2 * t).exp()) / (l1 - l2));
    // i = (J ω̇ + c ω)/k_t with ω̇ = ω_ss λ1 λ2 (e^{λ1 t} − e^{λ2 t})/(λ1 − λ2)
    let current = |t: f64| {
        (j * w_ss * l1 * l2 * ((l1 * t).exp() - (l2 * t).exp()) / (l1 - l2) + c * omega(t)) / kt
    };
    let mut x = sys.initial_state(&[0.0], &[0.0]);
    let h = 1e-4;
    let (mut worst_w, mut worst_i): (f64, f64) = (0.0, 0.0);
    run(&mut sys, &mut x, h, 10000, |k, t, x, _| {
        if k % 100 == 0 {
            worst_w = worst_w.max((x[1] - omega(t)).abs() / w_ss);
            worst_i = worst_i.max((x[2] - current(t)).abs());
        }
    });
    assert!(
        worst_w < 1e-8,
        "ω(t) off the closed form by {worst_w:e} of ω_ss"
    );
    assert!(worst_i < 1e-8, "i(t) off the closed form by {worst_i:e} A");
    // after 1 s = 14.5 slow time constants (|λ1| = 14.5/s): the steady state to 1e-5
    assert!(
        (x[1] - w_ss).abs() < 1e-5 * w_ss,
        "ω = {} vs ω_ss = {w_ss}",
        x[1]
    );
    let i_ss = c * w_ss / kt;
    assert!(
        (x[2] - i_ss).abs() < 1e-4 * i_ss,
        "i = {} vs i_ss = {i_ss}",
        x[2]
    );
}

/// Current-limit plateau: rotor J without friction, 12 V from rest, i_L = 2 A.
/// Before the limit, `I(s) = (u/L)/((s − λ1)(s − λ2))` with `s² + (R/L)s + k_t k_e/(J L) = 0`:
/// `i(t) = (u/L)(e^{λ1 t} − e^{λ2 t})/(λ1 − λ2)`, `ω(t) = (k_t/J)∫i`
/// `= (k_t u/(J L (λ1 − λ2)))[(e^{λ1 t} − 1)/λ1 − (e^{λ2 t} − 1)/λ2]`. The plateau starts at
/// t_s with i(t_s) = i_L (solved by bisection on the closed form). On it (2.63)-(2.66):
/// `J ω̇ = k_t i_L`, so `ω = ω(t_s) + k_t i_L (t − t_s)/J`, and it ends when (2.66) fails,
/// `(u − k_e ω)/R < i_L`, i.e. at `ω_exit = (u − R i_L)/k_e`:
/// `t_e = t_s + (ω_exit − ω(t_s)) J/(k_t i_L)`.
#[test]
fn current_limit_plateau_starts_and_ends_on_time() {
    let (j, u, i_l) = (1e-3, 12.0, 2.0);
    let m = motor(0, Some(i_l));
    let (r, l, kt, ke) = (
        m.resistance,
        m.inductance,
        m.torque_constant,
        m.back_emf_constant,
    );
    let drivetrain = Drivetrain {
        motors: vec![m],
        ..Default::default()
    };
    let mut sys = system(ConstantMassMatrix::diagonal(&[j]), drivetrain, no_torque());
    sys.set_voltages(&[u]);
    let a = r / l;
    let b = kt * ke / (j * l);
    let disc = (a * a - 4.0 * b).sqrt();
    let (l1, l2) = ((-a + disc) / 2.0, (-a - disc) / 2.0);
    let current = |t: f64| u / l * ((l1 * t).exp() - (l2 * t).exp()) / (l1 - l2);
    let omega = |t: f64| {
        kt * u / (j * l * (l1 - l2)) * (((l1 * t).exp() - 1.0) / l1 - ((l2 * t).exp() - 1.0) / l2)
    };
    let (mut lo, mut hi) = (0.0, 0.01);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if current(mid) < i_l {
            lo = mid
        } else {
            hi = mid
        }
    }
    let t_s = lo;
    let w_exit = (u - r * i_l) / ke;
    let t_e = t_s + (w_exit - omega(t_s)) * j / (kt * i_l);
    let h = 1e-5;
    let steps = ((t_e + 0.2) / h) as usize;
    let mut x = sys.initial_state(&[0.0], &[0.0]);
    let (mut start, mut end) = (None, None);
    run(&mut sys, &mut x, h, steps, |_, t, x, sys| {
        assert!(x[2].abs() <= i_l, "|i| = {} > i_L at t = {t}", x[2]);
        let saturated = sys.modes().saturation[0] == Saturation::Upper;
        if saturated {
            assert_eq!(x[2], i_l, "current held at i_L on the plateau (t = {t})");
            start.get_or_insert(t);
        } else if start.is_some() && end.is_none() {
            end = Some(t);
        }
    });
    let (start, end) = (
        start.expect("the current never saturated"),
        end.expect("the plateau never ended"),
    );
    assert!(
        start >= t_s && start <= t_s + h * 1.0001,
        "plateau starts at {start}, closed form {t_s}"
    );
    assert!(
        (end - t_e).abs() <= 3.0 * h,
        "plateau ends at {end}, closed form {t_e}"
    );
}

/// Backlash gap crossing: rotor (J_r) spinning at ω0, load (J_l) at rest, gear N with gap ±η.
/// In the gap T_E = 0 (2.81), so the rotor coasts and the load stays at rest:
/// `θ_d = ω0 t / N`; with `θ_b(0) = θ_d(0) = 0`, `e = θ_d − θ_b` obeys `ė = −(k_s/c_s) e`, so
/// `θ_b = θ_d` until `θ_b = η` at `t_c = N η / ω0`. After contact `T_E ≥ 0` drives the load.
/// The same time holds for `c_s = 0` (θ_b = clip(θ_d) reaches η when θ_d does).
#[test]
fn backlash_gap_crossing_reaches_contact_at_n_eta_over_omega() {
    for damping in [0.1, 0.0] {
        let (omega0, ratio, eta) = (5.0, 10.0, 0.01);
        let t_c = ratio * eta / omega0;
        let drivetrain = Drivetrain {
            gears: vec![gear(0, 1, ratio, 50.0, damping, eta)],
            ..Default::default()
        };
        let mut sys = system(
            ConstantMassMatrix::diagonal(&[1e-4, 1e-2]),
            drivetrain,
            no_torque(),
        );
        let mut x = sys.initial_state(&[0.0, 0.0], &[omega0, 0.0]);
        let h = 1e-4;
        let mut contact_at = None;
        run(&mut sys, &mut x, h, 400, |_, t, x, sys| {
            assert!(x[4].abs() <= eta, "|θ_b| = {} > η", x[4]);
            let contact = sys.modes().contact[0];
            if contact == Contact::Free {
                assert!(contact_at.is_none(), "left contact at {t}");
                assert_eq!(
                    (x[1], x[3]),
                    (0.0, 0.0),
                    "load moved inside the gap at t = {t}"
                );
                assert_eq!(x[2], omega0, "rotor slowed inside the gap at t = {t}");
            } else {
                assert_eq!(contact, Contact::Upper);
                contact_at.get_or_insert(t);
                let t_e = sys.outputs(t, x).unwrap().shaft_torque[0];
                assert!(t_e >= 0.0, "T_E = {t_e} < 0 at the upper side");
            }
        });
        let at = contact_at.expect("never reached contact");
        assert!(
            (at - t_c).abs() <= 1.0001 * h,
            "c_s = {damping}: contact at {at}, closed form {t_c}"
        );
        assert!(x[3] > 0.0, "the load is driven after contact");
    }
}

/// Torque ramp `T = s t` on a stuck body (J, T_max = T_din): held while `|T_outros| = s t ≤
/// T_max` (2.100)-(2.101), so ω ≡ 0 exactly until `t_b = T_max/s`; afterwards `T_as = −T_max`
/// (2.99), then `−T_din sign ω` (2.98) = the same, so `J ω̇ = s (t − t_b)`,
/// `ω = s (t − t_b)² / (2J)` — a polynomial RK4 integrates exactly (t_b is a step boundary).
#[test]
fn torque_ramp_breaks_away_at_t_max_over_slope() {
    let (j, t_max, slope) = (0.01, 0.5, 1.0);
    let t_b = t_max / slope;
    let drivetrain = Drivetrain {
        friction: vec![friction(0, 0.0, t_max, t_max, 1e-3, 0.5)],
        ..Default::default()
    };
    let torque = LinearTorque {
        slope: [slope, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[j]),
        drivetrain,
        Box::new(torque),
    );
    let mut x = sys.initial_state(&[0.0], &[0.0]);
    let h = 1.0 / 1024.0; // t_b = 512 h exactly
    run(&mut sys, &mut x, h, 700, |_, t, x, sys| {
        let out = sys.outputs(t, x).unwrap();
        assert!(out.dry_friction_torque[0].abs() <= t_max);
        if t <= t_b {
            assert_eq!((x[0], x[1]), (0.0, 0.0), "moved before t_b at t = {t}");
            assert!(sys.modes().stuck[0]);
        } else {
            let expected = slope * (t - t_b).powi(2) / (2.0 * j);
            assert!(
                (x[1] - expected).abs() < 1e-12,
                "ω({t}) = {} vs {expected}",
                x[1]
            );
        }
    });
    assert!(!sys.modes().stuck[0], "slipping at the end");
}

/// Spin-down under viscous and dry friction from ω0: slipping, `J ω̇ = −c ω − T_din` (2.94),
/// (2.98), so `ω(t) = (ω0 + T_din/c) e^{−c t/J} − T_din/c` (zero at
/// `t_stop = (J/c) ln(1 + c ω0/T_din)`), and it sticks when ω falls below ω_min at
/// `t_stick = (J/c) ln((ω0 + T_din/c)/(ω_min + T_din/c))`. Stuck: `T_outros = −c ω`,
/// `T_as = c ω − c_num ω` (2.101)-(2.104), so `J ω̇ = −c_num ω`: ω decays as `e^{−c_num t/J}`.
#[test]
fn spin_down_sticks_on_time_and_the_residual_rate_decays() {
    let (j, c, t_din, t_max, w_min, mu, omega0) = (0.01, 0.02, 0.05, 0.08, 0.01, 0.5, 10.0);
    let drivetrain = Drivetrain {
        friction: vec![friction(0, c, t_din, t_max, w_min, mu)],
        ..Default::default()
    };
    let mut sys = system(ConstantMassMatrix::diagonal(&[j]), drivetrain, no_torque());
    let mut x = sys.initial_state(&[0.0], &[omega0]);
    let slip = |t: f64| (omega0 + t_din / c) * (-c * t / j).exp() - t_din / c;
    let t_stop = j / c * (1.0 + c * omega0 / t_din).ln();
    let t_stick = j / c * ((omega0 + t_din / c) / (w_min + t_din / c)).ln();
    assert!(t_stick < t_stop);
    let c_num = mu * t_max / w_min;
    let h = 1e-4;
    sys.update_modes(0.0, &mut x);
    assert!(sys.check_step_size(0.0, &x, h).unwrap().is_empty());
    let mut stuck_at: Option<(f64, f64)> = None;
    run(
        &mut sys,
        &mut x,
        h,
        ((t_stop + 0.06) / h) as usize,
        |_, t, x, sys| {
            let out = sys.outputs(t, x).unwrap();
            assert!(out.dry_friction_torque[0].abs() <= t_max);
            match (sys.modes().stuck[0], stuck_at) {
                (false, None) => assert!(
                    (x[1] - slip(t)).abs() < 1e-9,
                    "ω({t}) = {} vs {}",
                    x[1],
                    slip(t)
                ),
                (true, None) => stuck_at = Some((t, x[1])),
                (true, Some((t0, w0))) => {
                    let expected = w0 * (-c_num * (t - t0) / j).exp();
                    assert!(
                        (x[1] - expected).abs() < 1e-6 * w0,
                        "residual ω({t}) = {} vs {expected}",
                        x[1]
                    );
                }
                (false, Some(_)) => panic!("unstuck again at {t}"),
            }
        },
    );
    let (t0, _) = stuck_at.expect("never stuck");
    assert!(
        t0 > t_stick && t0 <= t_stick + 1.0001 * h,
        "stuck at {t0}, closed form {t_stick}"
    );
    // ≥ 0.058 s stuck = 23 time constants J/c_num = 2.5 ms: ω < e^{-23} ω_min ≈ 1e-10 ω_min
    assert!(
        x[1].abs() < 1e-9 * w_min,
        "residual rate {} not damped out",
        x[1]
    );
}

/// The step-size rules are reported: `J_eff/c_num = 0.01/4 = 2.5 ms`, below 10 steps of 1 ms;
/// `h T_din/J = 5e-3 · 5 = 0.025 ≥ 2 ω_min = 0.02` for h = 5 ms.
#[test]
fn step_size_rules_are_reported() {
    let drivetrain = Drivetrain {
        friction: vec![friction(0, 0.0, 0.05, 0.08, 0.01, 0.5)],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[0.01]),
        drivetrain,
        no_torque(),
    );
    let mut x = sys.initial_state(&[0.0], &[1.0]);
    sys.update_modes(0.0, &mut x);
    let w = sys.check_step_size(0.0, &x, 1e-3).unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].to_string().contains("(2.104)"), "{}", w[0]);
    let w = sys.check_step_size(0.0, &x, 5e-3).unwrap();
    assert!(
        w.iter()
            .filter(|w| w.to_string().contains("stick band"))
            .count()
            == 2,
        "{w:?}"
    );
}

/// μ rule with coupling: J = [[a, b], [b, d]]; the numerical damping on joint 0 acts with joint 1
/// free, effective inertia `a − b²/d` (Schur complement), not `a`. With a = 0.02, b = 0.012,
/// d = 0.01: J_eff = 0.02 − 0.0144 = 0.0056; c_num = 0.5·0.08/0.01 = 4 → τ = 1.4 ms: h = 0.2 ms
/// passes with J_ii (5 ms/0.2 = 25 steps) but fails with J_eff (7 steps < 10).
#[test]
fn numerical_damping_rule_uses_the_effective_inertia() {
    let drivetrain = Drivetrain {
        friction: vec![friction(0, 0.0, 0.05, 0.08, 0.01, 0.5)],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::rows(2, &[0.02, 0.012, 0.012, 0.01]),
        drivetrain,
        no_torque(),
    );
    let mut x = sys.initial_state(&[0.0, 0.0], &[0.0, 0.0]);
    sys.update_modes(0.0, &mut x);
    let w = sys.check_step_size(0.0, &x, 2e-4).unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    match &w[0] {
        eomgen_runtime::drivetrain::StepWarning::NumericalDamping {
            effective_inertia, ..
        } => {
            assert!(
                (effective_inertia - 0.0056).abs() < 1e-12,
                "J_eff = {effective_inertia}"
            )
        }
        other => panic!("{other}"),
    }
}

/// Two coupled joints, J = [[a, b], [b, d]], joint 0 stuck (dry friction), constant torque τ on
/// joint 1. Column-replaced solve (2.106): `[[1, b], [0, d]] [T_outros, q̈_1] = [0, τ]` gives
/// `q̈_1 = τ/d`, `T_outros,0 = −b τ/d` — the inertial coupling. Held (|T_outros| ≤ T_max):
/// `T_as,0 = b τ/d`, and `J q̈ = [bτ/d, τ]` gives `q̈_0 = 0`, `q̈_1 = τ/d`: `q_1 = τ t²/(2d)`.
/// Breakaway (T_max < bτ/d): `T_as,0 = −T_max sign(T_outros) = T_max`,
/// `q̈_0 = (d T_max − b τ)/(a d − b²)`.
#[test]
fn stuck_joint_other_torque_includes_the_inertial_coupling() {
    let (a, b, d, tau) = (0.02, 0.005, 0.01, 0.2);
    for t_max in [1.0, 0.05] {
        let drivetrain = Drivetrain {
            friction: vec![friction(0, 0.0, t_max, t_max, 1e-3, 0.5)],
            ..Default::default()
        };
        let torque = LinearTorque {
            offset: [0.0, tau, 0.0, 0.0],
            ..Default::default()
        };
        let mut sys = system(
            ConstantMassMatrix::rows(2, &[a, b, b, d]),
            drivetrain,
            Box::new(torque),
        );
        let mut x = sys.initial_state(&[0.0, 0.0], &[0.0, 0.0]);
        sys.update_modes(0.0, &mut x);
        assert!(sys.modes().stuck[0] && !sys.modes().stuck[1]);
        let out = sys.outputs(0.0, &x).unwrap();
        assert!(
            (out.other_torque[0] + b * tau / d).abs() < 1e-15,
            "T_outros = {}",
            out.other_torque[0]
        );
        if t_max == 1.0 {
            assert!((out.dry_friction_torque[0] - b * tau / d).abs() < 1e-15);
            assert!(
                out.acceleration[0].abs() < 1e-12 && (out.acceleration[1] - tau / d).abs() < 1e-12
            );
            let t_end = 1.0;
            run(&mut sys, &mut x, 1e-3, 1000, |_, _, _, _| {});
            assert!(
                x[0].abs() < 1e-12 && x[2].abs() < 1e-12,
                "joint 0 moved: {x:?}"
            );
            assert!(
                (x[1] - tau * t_end * t_end / (2.0 * d)).abs() < 1e-10,
                "q_1 = {}",
                x[1]
            );
        } else {
            assert!(out.breaking_away[0]);
            assert_eq!(out.dry_friction_torque[0], t_max);
            let expected = (d * t_max - b * tau) / (a * d - b * b);
            assert!(
                (out.acceleration[0] - expected).abs() < 1e-12,
                "q̈_0 = {} vs {expected}",
                out.acceleration[0]
            );
        }
    }
}

/// Two joints stuck at once (0 and 2 of three), torque τ on joint 1, J with couplings
/// J_01 = b, J_21 = e, J_02 = g: both held in one solve, `q̈_1 = τ/J_11`,
/// `T_outros,0 = −b τ/J_11`, `T_outros,2 = −e τ/J_11`.
#[test]
fn several_stuck_joints_are_held_in_one_solve() {
    let (b, e, g, j11, tau) = (0.004, -0.003, 0.002, 0.01, 0.3);
    let jm = [0.02, b, g, b, j11, e, g, e, 0.03];
    let drivetrain = Drivetrain {
        friction: vec![
            friction(0, 0.0, 1.0, 1.0, 1e-3, 0.5),
            friction(2, 0.0, 1.0, 1.0, 1e-3, 0.5),
        ],
        ..Default::default()
    };
    let torque = LinearTorque {
        offset: [0.0, tau, 0.0, 0.0],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::rows(3, &jm),
        drivetrain,
        Box::new(torque),
    );
    let mut x = sys.initial_state(&[0.0; 3], &[0.0; 3]);
    sys.update_modes(0.0, &mut x);
    let out = sys.outputs(0.0, &x).unwrap();
    assert!((out.other_torque[0] + b * tau / j11).abs() < 1e-15);
    assert!((out.other_torque[2] + e * tau / j11).abs() < 1e-15);
    assert!(out.acceleration[0].abs() < 1e-12 && out.acceleration[2].abs() < 1e-12);
    assert!((out.acceleration[1] - tau / j11).abs() < 1e-12);
}

/// The state vector layout and the derivative of the first-order part: `dq/dt = q̇`.
#[test]
fn state_layout_is_q_qdot_currents_backlash() {
    let drivetrain = Drivetrain {
        motors: vec![motor(0, None)],
        gears: vec![gear(0, 1, 4.0, 10.0, 0.1, 0.02)],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[1e-3, 1e-2]),
        drivetrain,
        no_torque(),
    );
    assert_eq!((sys.dimension(), sys.second_order_dimension()), (6, 2));
    let layout = sys.layout();
    assert_eq!((layout.current(0), layout.backlash_angle(0)), (4, 5));
    assert_eq!(
        sys.state_names(),
        ["q0", "q1", "q0_dot", "q1_dot", "i_M0", "theta_b_G01"]
    );
    // θ_d(0) = 0.2/4 − 0.01 = 0.04 → θ_b(0) = clip(0.04, ±0.02) = 0.02
    let x = sys.initial_state(&[0.2, 0.01], &[1.0, -2.0]);
    assert_eq!(x, vec![0.2, 0.01, 1.0, -2.0, 0.0, 0.02]);
    let mut dx = vec![0.0; 6];
    sys.derivative(0.0, &x, &mut dx).unwrap();
    assert_eq!(&dx[..2], &[1.0, -2.0]);
}
