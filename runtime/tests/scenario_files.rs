//! Every shipped scenario (`scenarios/*.toml`) parses and validates, and its contents read back as
//! written (names resolved, degrees converted, PID motors and signs found).

use eomgen_runtime::BaseMotionSource;
use eomgen_runtime::integrate::{AdaptiveOptions, Method, SwitchingPolicy};
use eomgen_runtime::profiles::Profile;
use eomgen_runtime::scenario::{Backend, Scenario};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios");

fn load(name: &str) -> Scenario {
    Scenario::from_file(format!("{DIR}/{name}")).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_shipped_scenario_parses() {
    let mut count = 0;
    for entry in std::fs::read_dir(DIR).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            // sweep files (docs/sweep-format.md) sit beside the scenarios they vary and name one
            let text = std::fs::read_to_string(&path).unwrap();
            if text
                .parse::<toml::Table>()
                .is_ok_and(|t| t.contains_key("scenario"))
            {
                continue;
            }
            Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            count += 1;
        }
    }
    assert!(count >= 7, "expected the shipped scenarios, found {count}");
}

#[test]
fn default_gimbal_scenario_reads_back() {
    let s = load("gimbal_ship_los.toml");
    assert_eq!(s.model.name, "gimbal");
    assert_eq!(s.backend, Backend::Auto);
    assert_eq!(s.duration, 5.0);
    assert_eq!(s.integrator.method, Method::Rk4);
    assert_eq!(s.integrator.switching, SwitchingPolicy::Thesis);
    assert_eq!(s.steps_per_period(), 10);
    assert_eq!(s.period_count(), 5000);
    assert_eq!(s.control.delay, 1);
    assert_eq!(s.output.decimation, 10);
    // [initial] in degrees: alpha_deg = -1.5, alpha_m_deg = -60 (index order alpha, alpha_m, beta, beta_m)
    let deg = std::f64::consts::PI / 180.0;
    assert!((s.initial.q[0] + 1.5 * deg).abs() < 1e-15);
    assert!((s.initial.q[1] + 60.0 * deg).abs() < 1e-15);
    assert_eq!(s.initial.backlash, vec![None, None]);
    // PID axes: alpha (coordinate 0) drives R1 (motor 0) through gear1 (N = 40 > 0), beta drives R2
    let axes: Vec<(usize, usize, f64)> = s
        .controller
        .axes
        .iter()
        .map(|a| (a.joint, a.motor, a.sign))
        .collect();
    assert_eq!(axes, vec![(0, 0, 1.0), (2, 1, 1.0)]);
    assert_eq!(
        s.controller.axes[0].pid.output_limit, 24.0,
        "defaults to the motor's voltage_limit"
    );
    // base motion: x drifts at 4 m/s: v_a = (4, 0, 0) + heave rate on z
    let b = s.base_motion.base_motion(1.0);
    assert_eq!(b.velocity[0], 4.0);
    assert_eq!(b.velocity[1], 0.0);
    // the alpha reference is -psi: their sum vanishes at any t
    for t in [0.0, 0.7, 3.3] {
        let psi = s.base_motion.base_motion(t).angles[1];
        let r = s.controller.axes[0].reference.value(t);
        assert!((psi + r).abs() < 1e-12, "t = {t}: psi {psi} ref {r}");
    }
}

#[test]
fn overrides_and_tables_are_applied() {
    let s = load("stick_slip.toml");
    let d = s.model.drivetrain(&s.model.default_values()).unwrap();
    assert_eq!(
        d.friction[0].static_max, 0.12,
        "override of drivetrain.friction.theta.static_max"
    );
    assert!(matches!(s.controller.open_loop.voltages[0], Some(Profile::Constant(v)) if v == 0.4));
    let t = load("gimbal_table_base.toml");
    assert_eq!(
        t.integrator.method,
        Method::DormandPrince5(AdaptiveOptions::uniform(1.0e-10, 1.0e-7))
    );
    assert_eq!(t.backend, Backend::NewtonEuler);
    // the table's roll column at a sample time: 4 sin(2 pi 0.1 t + 0.5) deg, printed to 6 decimals
    let gamma = t.base_motion.base_motion(1.0).angles[2];
    let expected = (4.0 * (2.0 * std::f64::consts::PI * 0.1 + 0.5).sin() * 1e6).round() / 1e6;
    assert!((gamma.to_degrees() - expected).abs() < 1e-9, "{gamma}");
    let f = load("friction_ramp.toml");
    assert!(f.disturbances.per_joint[0].is_some());
    assert_eq!(f.controller.axes.len(), 0);
    assert_eq!(
        f.control.period, f.integrator.step,
        "no [control]: period = step"
    );
}
