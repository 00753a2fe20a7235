//! `Scenario::from_file_with_overrides`: every kind of path, precedence over the files, a set of
//! values valid only together, and bad paths refused with the override named.

use eomgen_runtime::Scenario;
use eomgen_runtime::model::Scalar;
use eomgen_runtime::profiles::Profile;
use eomgen_runtime::scenario::Override;

const SCENARIOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios");

fn scenario_path(name: &str) -> String {
    format!("{SCENARIOS}/{name}")
}

fn ov(text: &str) -> Override {
    text.parse().unwrap_or_else(|e| panic!("{text}: {e}"))
}

fn load(name: &str, overrides: &[&str]) -> Result<Scenario, String> {
    let overrides: Vec<Override> = overrides.iter().map(|t| ov(t)).collect();
    Scenario::from_file_with_overrides(scenario_path(name), &overrides).map_err(|e| e.to_string())
}

fn literal(s: Scalar) -> f64 {
    match s {
        Scalar::Literal(x) => x,
        Scalar::Parameter(i) => panic!("parameter {i}, expected a literal"),
    }
}

fn parameter(s: &Scenario, name: &str) -> f64 {
    let i = s.model.parameter_index(name).unwrap();
    s.model.parameters[i].default
}

#[test]
fn no_overrides_is_from_file() {
    for name in [
        "gimbal_step.toml",
        "stick_slip.toml",
        "gimbal_ship_los.toml",
    ] {
        let plain = Scenario::from_file(scenario_path(name)).unwrap();
        let none = load(name, &[]).unwrap();
        assert_eq!(format!("{plain:?}"), format!("{none:?}"), "{name}");
    }
}

#[test]
fn scenario_paths_set_scenario_fields() {
    let s = load(
        "gimbal_step.toml",
        &[
            "control.pid.alpha.kp=123",
            "integrator.step=5e-5",
            "duration=0.75",
            "initial.alpha_deg=2",
            "integrator.method=rk10",
        ],
    )
    .unwrap();
    assert_eq!(s.controller.axes[0].joint_name, "alpha");
    assert_eq!(s.controller.axes[0].pid.gains.kp, 123.0);
    assert_eq!(s.integrator.step, 5e-5);
    assert_eq!(s.duration, 0.75);
    assert_eq!(s.integrator.method.name(), "rk10");
    let alpha = s.model.coordinate_index("alpha").unwrap();
    assert!((s.initial.q[alpha] - 2f64.to_radians()).abs() < 1e-15);
}

#[test]
fn an_array_index_addresses_a_profile_term() {
    let s = load(
        "gimbal_ship_los.toml",
        &["base_motion.delta_deg.terms[0].amplitude=7"],
    )
    .unwrap();
    let Profile::Sines { terms, .. } = &s.base_motion.angles[0] else {
        panic!("delta is a sines profile in gimbal_ship_los.toml");
    };
    assert!((terms[0].amplitude - 7f64.to_radians()).abs() < 1e-15);
}

#[test]
fn model_paths_set_model_fields_by_entry_name_or_index() {
    let s = load(
        "gimbal_step.toml",
        &[
            "model.parameters.m2=0.7",
            "model.gears.gear1.backlash=1e-3",
            "model.motors.R1.resistance=3",
            "model.motors[1].inductance=2e-3",
            "model.friction.alpha_m.static_max=4e-3",
            "model.bodies.R1.mass=0.2",
        ],
    )
    .unwrap();
    let m = &s.model;
    assert_eq!(parameter(&s, "m2"), 0.7);
    assert_eq!(literal(m.gears[0].backlash), 1e-3);
    assert_eq!(literal(m.motors[0].resistance), 3.0);
    assert_eq!(literal(m.motors[1].inductance), 2e-3);
    let alpha_m = m.coordinate_index("alpha_m").unwrap();
    let friction = m.friction.iter().find(|f| f.joint == alpha_m).unwrap();
    assert_eq!(literal(friction.static_max), 4e-3);
    assert_eq!(literal(m.bodies[1].mass), 0.2);
}

#[test]
fn only_mechanism_edits_change_the_model_hash() {
    let plain = Scenario::from_file(scenario_path("gimbal_step.toml")).unwrap();
    let values = load(
        "gimbal_step.toml",
        &["model.parameters.m2=0.7", "model.gears.gear1.ratio=30"],
    )
    .unwrap();
    assert_eq!(values.model.sha256, plain.model.sha256);
    let mechanism = load("gimbal_step.toml", &["model.bodies.body2.mass=0.7"]).unwrap();
    assert_ne!(mechanism.model.sha256, plain.model.sha256);
}

#[test]
fn user_overrides_win_over_the_scenarios_own_overrides() {
    // stick_slip.toml sets [drivetrain.friction.theta] static_max = 0.12
    let file = load("stick_slip.toml", &[]).unwrap();
    let theta = file.model.coordinate_index("theta").unwrap();
    let static_max = |s: &Scenario| {
        literal(
            s.model
                .friction
                .iter()
                .find(|f| f.joint == theta)
                .unwrap()
                .static_max,
        )
    };
    assert_eq!(static_max(&file), 0.12);
    let s = load("stick_slip.toml", &["model.friction.theta.static_max=0.2"]).unwrap();
    assert_eq!(static_max(&s), 0.2);
    // ... and by index the same
    let s = load("stick_slip.toml", &["model.friction[0].static_max=0.3"]).unwrap();
    assert_eq!(static_max(&s), 0.3);
}

#[test]
fn model_parameter_overrides_win_over_the_scenarios_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenario_path("gimbal_step.toml"))
        .unwrap()
        .replace(
            "../models/gimbal.toml",
            &format!("{SCENARIOS}/../models/gimbal.toml"),
        )
        .replace("[initial]", "[parameters]\nm2 = 0.9\n\n[initial]");
    let path = dir.path().join("with_parameters.toml");
    std::fs::write(&path, text).unwrap();
    let own = Scenario::from_file(&path).unwrap();
    assert_eq!(parameter(&own, "m2"), 0.9);
    let s = Scenario::from_file_with_overrides(&path, &[ov("model.parameters.m2=0.5")]).unwrap();
    assert_eq!(parameter(&s, "m2"), 0.5);
}

#[test]
fn a_later_override_of_the_same_path_wins() {
    let s = load("gimbal_step.toml", &["duration=2", "duration=0.5"]).unwrap();
    assert_eq!(s.duration, 0.5);
}

#[test]
fn values_valid_only_as_a_set_are_accepted() {
    // body2's principal moments (4, 3, 5)e-3: zz = 10e-3 alone breaks I_xx + I_yy >= I_zz
    let alone = load("gimbal_step.toml", &["model.parameters.I2_zz=1.0e-2"]).unwrap_err();
    assert!(alone.contains("triangle inequality"), "{alone}");
    assert!(
        alone.contains("override model.parameters.I2_zz = 0.01"),
        "{alone}"
    );
    let s = load(
        "gimbal_step.toml",
        &[
            "model.parameters.I2_zz=1.0e-2",
            "model.parameters.I2_xx=6.0e-3",
            "model.parameters.I2_yy=5.0e-3",
        ],
    )
    .unwrap();
    assert_eq!(parameter(&s, "I2_zz"), 1.0e-2);
}

#[test]
fn errors_caused_by_an_override_name_it() {
    let e = load("gimbal_step.toml", &["control.pid.alpha.kp=-1"]).unwrap_err();
    assert!(
        e.contains("gimbal_step.toml (override control.pid.alpha.kp = -1): control.pid.alpha.kp = -1: must be >= 0"),
        "{e}"
    );
    let e = load("gimbal_step.toml", &["model.motors.R1.resistance=-2"]).unwrap_err();
    assert!(
        e.contains("gimbal.toml (override model.motors.R1.resistance = -2)"),
        "{e}"
    );
    assert!(e.contains("motors[0].resistance"), "{e}");
    // an unknown leaf key is created, then refused by the parser as usual
    let e = load("gimbal_step.toml", &["integrator.stepp=1e-4"]).unwrap_err();
    assert!(
        e.contains("(override integrator.stepp = 0.0001): integrator.stepp"),
        "{e}"
    );
    assert!(e.contains("unknown field"), "{e}");
    // a cross-field check names the field it checks, with the overridden value in its reason
    let e = load("gimbal_step.toml", &["duration=1e-5"]).unwrap_err();
    assert!(
        e.ends_with(
            "gimbal_step.toml: integrator.step = 0.0001: must not exceed the duration (0.00001 s)"
        ),
        "{e}"
    );
}

#[test]
fn missing_tables_are_created() {
    let s = load(
        "stick_slip.toml",
        &["model.gears.g.damping=0.01", "disturbances.theta=0.001"],
    )
    .unwrap();
    let theta = s.model.coordinate_index("theta").unwrap();
    assert!(matches!(s.disturbances.per_joint[theta], Some(Profile::Constant(x)) if x == 0.001));
}

#[test]
fn bad_paths_are_refused_with_the_override_named() {
    let cases: [(&str, &str); 6] = [
        ("duration.x=1", "duration is a float"),
        (
            "model.bodies.nobody.mass=1",
            "has no entry named \"nobody\"",
        ),
        ("model.motors[7].resistance=1", "index [7] is out of range"),
        ("control[0]=1", "control is a table, not an array"),
        ("base_motion.delta_deg.terms[5].amplitude=1", "out of range"),
        ("model.parameters.m2.x=1", "parameters.m2 is a float"),
    ];
    for (text, reason) in cases {
        let name = if text.starts_with("base_motion") {
            "gimbal_ship_los.toml"
        } else {
            "gimbal_step.toml"
        };
        let e = load(name, &[text]).unwrap_err();
        let (path, _) = text.split_once('=').unwrap();
        assert!(e.contains(&format!("(override {path} = ")), "{text}: {e}");
        assert!(e.contains(reason), "{text}: {e}");
    }
    for bad in ["a..b=1", "=1", "a[x]=1", "kp"] {
        let e = bad.parse::<Override>().unwrap_err().to_string();
        assert!(e.contains("(override)"), "{bad}: {e}");
    }
}
