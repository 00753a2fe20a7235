//! Profiles (values and derivatives), the PID (limits, anti-windup) and the delayed hold.

use std::f64::consts::PI;

use eomgen_runtime::BaseMotionSource;
use eomgen_runtime::control::{AntiWindup, Controller, Measurement, Pid, PidGains};
use eomgen_runtime::profiles::{
    BaseMotionProfiles, CubicSpline, LaneBaseMotion, Profile, SineTerm,
};

/// Central differences of `f` at `t` with step `h`: first and second derivative.
fn finite_differences(f: impl Fn(f64) -> f64, t: f64, h: f64) -> (f64, f64) {
    (
        (f(t + h) - f(t - h)) / (2.0 * h),
        (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h),
    )
}

#[test]
fn sines_and_their_derivatives_are_exact() {
    // y = 0.3 + 0.5 t + 2 sin(2π 0.7 t + 0.4): y' = 0.5 + 2 w cos(.), y'' = −2 w² sin(.), w = 2π 0.7
    let p = Profile::Sines {
        offset: 0.3,
        rate: 0.5,
        terms: vec![SineTerm {
            amplitude: 2.0,
            frequency: 0.7,
            phase: 0.4,
        }],
    };
    let w = 2.0 * PI * 0.7;
    for t in [0.0, 0.37, 2.9] {
        let [y, yd, ydd] = p.evaluate(t);
        let arg = w * t + 0.4;
        assert_eq!(y, 0.3 + 0.5 * t + 2.0 * arg.sin());
        assert!((yd - (0.5 + 2.0 * w * arg.cos())).abs() < 1e-14);
        assert!((ydd + 2.0 * w * w * arg.sin()).abs() < 1e-13);
    }
}

#[test]
fn spline_interpolates_and_its_derivatives_match_finite_differences() {
    let t: Vec<f64> = (0..=30)
        .map(|k| k as f64 * 0.1 + 0.01 * (k as f64).sin())
        .collect();
    let y: Vec<f64> = t.iter().map(|&t| (1.3 * t).sin() + 0.2 * t * t).collect();
    let s = CubicSpline::natural(t.clone(), y.clone()).unwrap();
    // passes through every knot
    for (ti, yi) in t.iter().zip(&y) {
        assert!((s.evaluate(*ti)[0] - yi).abs() < 1e-12, "at t = {ti}");
    }
    // its own derivatives are those of its values (inside intervals, away from knots)
    for k in 0..200 {
        let tt = 0.05 + k as f64 * 0.0143;
        let (d, dd) = finite_differences(|x| s.evaluate(x)[0], tt, 1e-5);
        let [_, sd, sdd] = s.evaluate(tt);
        assert!((sd - d).abs() < 1e-6, "rate at t = {tt}: {sd} vs {d}");
        assert!(
            (sdd - dd).abs() < 1e-3,
            "acceleration at t = {tt}: {sdd} vs {dd}"
        );
    }
    // C²: the second derivative is continuous across a knot
    let knot = t[10];
    let (left, right) = (s.evaluate(knot - 1e-9)[2], s.evaluate(knot + 1e-9)[2]);
    assert!((left - right).abs() < 1e-6, "{left} vs {right}");
    // natural ends: s'' = 0 at both ends
    assert!(s.evaluate(t[0] + 1e-12)[2].abs() < 1e-9);
    // it approximates the sampled function's derivative (h = 0.1: a few 1e-3)
    let tt = 1.55;
    assert!((s.evaluate(tt)[1] - (1.3 * (1.3 * tt).cos() + 0.4 * tt)).abs() < 5e-3);
}

#[test]
fn spline_refuses_bad_tables() {
    use eomgen_runtime::profiles::SplineError;
    assert_eq!(
        CubicSpline::natural(vec![0.0], vec![1.0]),
        Err(SplineError::TooFewPoints)
    );
    assert_eq!(
        CubicSpline::natural(vec![0.0, 1.0, 1.0], vec![1.0, 2.0, 3.0]),
        Err(SplineError::NotIncreasing(2))
    );
    assert_eq!(
        CubicSpline::natural(vec![0.0, 1.0], vec![1.0, f64::NAN]),
        Err(SplineError::NonFinite(1))
    );
}

#[test]
fn step_ramp_and_scaling() {
    let step = Profile::Step {
        before: 1.0,
        after: 3.0,
        time: 0.5,
    };
    assert_eq!(step.evaluate(0.49), [1.0, 0.0, 0.0]);
    assert_eq!(step.evaluate(0.5), [3.0, 0.0, 0.0]);
    let ramp = Profile::Ramp {
        from: 0.0,
        to: 2.0,
        start: 1.0,
        end: 2.0,
    };
    assert_eq!(ramp.evaluate(0.5), [0.0, 0.0, 0.0]);
    assert_eq!(ramp.evaluate(1.25), [0.5, 2.0, 0.0]);
    assert_eq!(ramp.evaluate(3.0), [2.0, 0.0, 0.0]);
    let deg = Profile::Constant(90.0).scaled(PI / 180.0);
    assert_eq!(deg.value(7.0), PI / 2.0);
    assert!(!step.is_smooth() && !ramp.is_smooth() && deg.is_smooth());
}

#[test]
fn base_motion_velocity_and_acceleration_are_the_derivatives_of_the_position() {
    let mut bm = BaseMotionProfiles::fixed();
    bm.position[2] = Profile::Sines {
        offset: 0.0,
        rate: 0.0,
        terms: vec![SineTerm {
            amplitude: 0.5,
            frequency: 0.2,
            phase: 0.1,
        }],
    };
    bm.position[0] = Profile::Sines {
        offset: 1.0,
        rate: 3.0,
        terms: vec![],
    };
    bm.angles[0] = Profile::Sines {
        offset: 0.0,
        rate: 0.0,
        terms: vec![SineTerm {
            amplitude: 0.05,
            frequency: 0.1,
            phase: 0.0,
        }],
    };
    for t in [0.3, 1.7] {
        let b = bm.base_motion(t);
        let (v, a) = finite_differences(|x| bm.position[2].value(x), t, 1e-4);
        assert!((b.velocity[2] - v).abs() < 1e-7 && (b.acceleration[2] - a).abs() < 1e-5);
        assert_eq!(b.velocity[0], 3.0);
        assert_eq!(b.acceleration[0], 0.0);
        let (r, ra) = finite_differences(|x| bm.angles[0].value(x), t, 1e-4);
        assert!((b.rates[0] - r).abs() < 1e-9 && (b.accelerations[0] - ra).abs() < 1e-6);
    }
}

#[test]
fn base_motion_in_lanes_is_the_profiles_bit_for_bit() {
    // 0 to 5 terms per profile (groups of four cut across profiles), offsets, rates, a
    // non-sine profile among them, times up to where the reduction takes three steps and
    // beyond the reduced range
    let mut bm = BaseMotionProfiles::fixed();
    let term = |k: usize| SineTerm {
        amplitude: 0.3 + 0.7 * k as f64,
        frequency: 0.05 + 0.37 * k as f64,
        phase: -1.0 + 0.45 * k as f64,
    };
    let sines = |first: usize, count: usize, rate: f64| Profile::Sines {
        offset: 0.1 * first as f64,
        rate,
        terms: (first..first + count).map(term).collect(),
    };
    bm.angles = [sines(0, 2, 0.0), sines(2, 1, 0.0), sines(3, 5, 0.02)];
    bm.position = [sines(8, 0, 4.0), Profile::Constant(2.0), sines(8, 3, 0.0)];
    let lanes = LaneBaseMotion::new(&bm);
    for k in 0..200 {
        let far = if k % 50 == 0 { 1e6 } else { 0.0 };
        let t = -3.0 + 0.731 * k as f64 + far;
        let (a, b) = (bm.base_motion(t), lanes.base_motion(t));
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "t = {t}");
    }
    let fixed = BaseMotionProfiles::fixed();
    assert_eq!(
        LaneBaseMotion::new(&fixed).base_motion(1.0),
        fixed.base_motion(1.0)
    );
}

fn pid(ki: f64, limit: f64, aw: AntiWindup) -> Pid {
    Pid::new(
        PidGains {
            kp: 2.0,
            ki,
            kd: 0.0,
            derivative_filter: 0.0,
        },
        limit,
        aw,
        0.01,
    )
}

#[test]
fn pid_unlimited_is_p_plus_forward_euler_integral() {
    // e = 1 constant: u_k = kp + ki Δt k (the integral used at sample k holds k previous samples)
    let mut c = pid(5.0, f64::INFINITY, AntiWindup::ConditionalIntegration);
    for k in 0..10 {
        let u = c.update(1.0, 0.0);
        assert!(
            (u - (2.0 + 5.0 * 0.01 * k as f64)).abs() < 1e-12,
            "k = {k}: {u}"
        );
    }
}

#[test]
fn pid_output_is_limited_and_conditional_integration_freezes_the_integral() {
    let mut c = pid(50.0, 3.0, AntiWindup::ConditionalIntegration);
    // saturate: e = 10 gives kp e = 20 > 3. The integral must not grow while saturated.
    for _ in 0..100 {
        assert_eq!(c.update(10.0, 0.0), 3.0);
    }
    assert_eq!(c.integral(), 0.0, "frozen from the first saturated sample");
    // an error that pulls back integrates at once
    let u = c.update(-0.5, 0.0);
    assert_eq!(u, -1.0);
    assert!((c.integral() - 50.0 * -0.5 * 0.01).abs() < 1e-15);
    // without anti-windup the same history would leave ∫ = 50·10·0.01·100 = 500 (windup);
    // recovery is immediate here instead: the next output has the sign of the error
    assert!(c.update(-0.5, 0.0) < 0.0);
}

#[test]
fn pid_back_calculation_settles_at_its_closed_form_integral() {
    // Saturated steady state of I += (ki e + (u − v)/Tt) Δt with v = kp e + I:
    // ki e + (u − kp e − I*)/Tt = 0  =>  I* = u − kp e + ki e Tt = 3 − 20 + 50·10·0.05 = 8.
    let mut c = pid(
        50.0,
        3.0,
        AntiWindup::BackCalculation {
            tracking_time: 0.05,
        },
    );
    for _ in 0..5000 {
        assert_eq!(c.update(10.0, 0.0), 3.0);
    }
    assert!((c.integral() - 8.0).abs() < 1e-9, "{}", c.integral());
}

#[test]
fn pid_derivative_uses_the_rate_and_its_filter_converges() {
    // unfiltered: u = kd ė exactly
    let g = PidGains {
        kp: 0.0,
        ki: 0.0,
        kd: 0.5,
        derivative_filter: 0.0,
    };
    let mut c = Pid::new(g, f64::INFINITY, AntiWindup::ConditionalIntegration, 1e-3);
    assert_eq!(c.update(0.0, 4.0), 2.0);
    // filtered, T_f = 9 Δt: after a jump of ė from 0 to 1, D_k = kd (1 − (T_f/(T_f+Δt))^k)
    let g = PidGains {
        derivative_filter: 9e-3,
        ..g
    };
    let mut c = Pid::new(g, f64::INFINITY, AntiWindup::ConditionalIntegration, 1e-3);
    c.update(0.0, 0.0);
    let a: f64 = 0.9;
    for k in 1..=20 {
        let u = c.update(0.0, 1.0);
        assert!((u - 0.5 * (1.0 - a.powi(k))).abs() < 1e-12, "k = {k}");
    }
}

#[test]
fn scenario_pid_drives_its_motor_with_the_gear_sign() {
    use eomgen_runtime::control::{OpenLoop, PidAxis, ScenarioController};
    let p = Pid::new(
        PidGains {
            kp: 10.0,
            ki: 0.0,
            kd: 1.0,
            derivative_filter: 0.0,
        },
        24.0,
        AntiWindup::ConditionalIntegration,
        1e-3,
    );
    let mut c = ScenarioController {
        open_loop: OpenLoop {
            voltages: vec![Some(Profile::Constant(1.5)), None],
        },
        axes: vec![PidAxis {
            joint: 0,
            joint_name: "alpha".into(),
            motor: 1,
            sign: -1.0,
            reference: Profile::Constant(0.2),
            pid: p,
        }],
    };
    let (q, qd) = ([0.1, 0.0], [0.3, 0.0]);
    let m = Measurement {
        t: 0.0,
        q: &q,
        qd: &qd,
        currents: &[0.0, 0.0],
        backlash: &[],
    };
    let mut u = [0.0; 2];
    c.sample(&m, &mut u);
    // u_PID = 10 (0.2 − 0.1) + 1 (0 − 0.3) = 0.7, times sign(N) = −1
    assert_eq!(u[0], 1.5);
    assert!((u[1] + 0.7).abs() < 1e-12);
    let mut r = [0.0];
    c.references(0.0, &mut r);
    assert_eq!(
        (c.reference_names(), r[0]),
        (vec!["alpha".to_string()], 0.2)
    );
}
