//! Property tests of the drivetrain invariants over random parameters and inputs:
//! `|θ_b| ≤ η`, `|i| ≤ i_L` (states at every step start, after the mode update), `|T_as| ≤ T_max`
//! and the sign of `T_E` at each contact side (`≥ 0` upper, `≤ 0` lower, `= 0` in the gap).

mod drivetrain_support;

use drivetrain_support::*;
use eomgen_runtime::drivetrain::Contact;
use eomgen_runtime::model::Drivetrain;
use proptest::prelude::*;

#[derive(Debug, Clone)]
struct Case {
    inertias: [f64; 2],
    ratio: f64,
    stiffness: f64,
    damping: f64,
    backlash: f64,
    current_limit: f64,
    t_max: [f64; 2],
    stick_velocity: f64,
    mu: f64,
    voltages: Vec<f64>,
    rates: [f64; 2],
    load_torque: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        (
            1e-4..1e-3f64,
            1e-3..1e-2f64,
            5.0..20.0f64,
            1.0..20.0f64,
            prop_oneof![Just(0.0), 0.01..0.1f64],
            prop_oneof![Just(0.0), 1e-3..0.02f64],
        ),
        (
            0.3..2.0f64,
            1e-3..1e-2f64,
            0.0..1e-2f64,
            0.05..0.2f64,
            0.1..0.5f64,
        ),
        (
            prop::collection::vec(-12.0..12.0f64, 8),
            -20.0..20.0f64,
            -2.0..2.0f64,
            -0.05..0.05f64,
        ),
    )
        .prop_map(
            |(
                (jr, jl, ratio, stiffness, damping, backlash),
                (il, tm0, tm1, wmin, mu),
                (voltages, wr, wl, tl),
            )| Case {
                inertias: [jr, jl],
                ratio,
                stiffness,
                damping,
                backlash,
                current_limit: il,
                t_max: [tm0, tm1],
                stick_velocity: wmin,
                mu,
                voltages,
                rates: [wr, wl],
                load_torque: tl,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn invariants_hold_along_random_runs(c in case()) {
        let mut fr = vec![friction(0, 1e-5, 0.8 * c.t_max[0], c.t_max[0], c.stick_velocity, c.mu)];
        if c.t_max[1] > 0.0 {
            fr.push(friction(1, 1e-4, 0.5 * c.t_max[1], c.t_max[1], c.stick_velocity, c.mu));
        }
        let drivetrain = Drivetrain {
            motors: vec![motor(0, Some(c.current_limit))],
            gears: vec![gear(0, 1, c.ratio, c.stiffness, c.damping, c.backlash)],
            friction: fr,
            ..Default::default()
        };
        let torque = LinearTorque { offset: [0.0, c.load_torque, 0.0, 0.0], ..Default::default() };
        let mut sys = system(ConstantMassMatrix::diagonal(&c.inertias), drivetrain, Box::new(torque));
        let mut x = sys.initial_state(&[0.0, 0.0], &c.rates);
        let (h, per_voltage) = (2e-5, 100);
        let mut rk = Rk4::new(x.len());
        for (k, &u) in c.voltages.iter().enumerate() {
            sys.set_voltages(&[u]);
            for s in 0..per_voltage {
                let t = (k * per_voltage + s) as f64 * h;
                eomgen_runtime::SwitchedSystem::update_modes(&mut sys, t, &mut x);
                prop_assert!(x[5].abs() <= c.backlash, "|θ_b| = {} > η = {} at t = {t}", x[5], c.backlash);
                prop_assert!(x[4].abs() <= c.current_limit, "|i| = {} > i_L = {} at t = {t}", x[4], c.current_limit);
                let contact = sys.modes().contact[0];
                let out = sys.outputs(t, &x).unwrap().clone();
                for j in 0..2 {
                    prop_assert!(out.dry_friction_torque[j].abs() <= c.t_max[j], "|T_as[{j}]| = {} > T_max", out.dry_friction_torque[j]);
                }
                let t_e = out.shaft_torque[0];
                match contact {
                    Contact::Upper => prop_assert!(t_e >= 0.0, "T_E = {t_e} < 0 at +η"),
                    Contact::Lower => prop_assert!(t_e <= 0.0, "T_E = {t_e} > 0 at −η"),
                    Contact::Free => prop_assert!(t_e == 0.0, "T_E = {t_e} in the gap"),
                    Contact::NoGap => prop_assert!(c.backlash == 0.0),
                }
                rk.step(&mut sys, t, &mut x, h).unwrap();
            }
        }
    }
}
