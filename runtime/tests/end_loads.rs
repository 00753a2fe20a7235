//! External loads at a load point (scenario `[end_loads]`, docs/flexible-manipulators.md "End
//! loads") on a single pendulum, against closed forms: Newton-Euler's generalized force of a tip
//! force and moment, and the static equilibrium a damped pendulum settles at under a constant
//! tip force or moment, run through a scenario file like any other input.

use eomgen_runtime::integrate::{Method, Stats};
use eomgen_runtime::manipulator::FreeRun;
use eomgen_runtime::{Dynamics, Model, NewtonEuler, Scenario};

const MASS: f64 = 0.7;
const COM: f64 = 0.3;
const LENGTH: f64 = 0.5;
const GRAVITY: f64 = 9.81;

/// A pendulum turning about y (the tip `(0, 0, −l)` moves towards −x for θ > 0), with viscous
/// friction near critical damping about the hanging position.
fn model_text() -> String {
    format!(
        r#"
name = "tip_pendulum"
[base]
gravity = {GRAVITY}
[[bodies]]
name = "link"
parent = "base"
mass = {MASS}
com = [0, 0, {}]
inertia = {{ xx = 0.02, yy = 0.02, zz = 0.005 }}
joint = {{ coordinate = "theta", axis = "y" }}
[[friction]]
joint = "theta"
viscous = 0.85
[[load_points]]
name = "tip"
body = "link"
position = [0, 0, {}]
"#,
        -COM, -LENGTH
    )
}

fn newton_euler(model: &Model) -> NewtonEuler {
    NewtonEuler::new(model.mechanism(&model.default_values()).unwrap())
}

/// `Q = −F_x l cos φ + F_z l sin φ + M_y` at φ = θ + γ (the base rolled by γ about y as well:
/// `ᴳT⁰ = Rx(δ) Rz(ψ) Ry(γ)`); `F_y`, `M_x`, `M_z` do no work.
#[test]
fn newton_euler_load_force_is_the_closed_form() {
    let model = Model::from_toml_str(&model_text(), "tip_pendulum.toml").unwrap();
    let mut ne = newton_euler(&model);
    assert_eq!(ne.load_point_count(), 1);
    let mut rng = eomgen_runtime::verify::rng(11);
    for _ in 0..50 {
        let mut base = eomgen_runtime::verify::random_base_motion(&mut rng);
        base.angles[0] = 0.0;
        base.angles[1] = 0.0;
        let (q, _) = eomgen_runtime::verify::random_state(1, &mut rng);
        let load: Vec<f64> = eomgen_runtime::verify::random_state(6, &mut rng).0;
        let mut out = [0.25]; // the force is added to what is there
        ne.load_generalized_force(&q, &base, &load, &mut out);
        let phi = q[0] + base.angles[2];
        let want = -load[0] * LENGTH * phi.cos() + load[2] * LENGTH * phi.sin() + load[4];
        assert!(
            (out[0] - 0.25 - want).abs() < 1e-14,
            "{} vs {want}",
            out[0] - 0.25
        );
    }
}

/// The angle the damped pendulum rests at after 12 s (RK4, h = 1 ms) under the scenario's
/// `[end_loads.tip]` entries.
fn resting_angle(dir: &std::path::Path, loads: &str) -> f64 {
    std::fs::write(dir.join("tip_pendulum.toml"), model_text()).unwrap();
    let scenario = format!(
        "model = \"tip_pendulum.toml\"\nduration = 12.0\n[integrator]\nmethod = \"rk4\"\nstep = 1.0e-3\n[end_loads.tip]\n{loads}\n"
    );
    let path = dir.join("push.toml");
    std::fs::write(&path, scenario).unwrap();
    let s = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut run = FreeRun::from_scenario(&s, newton_euler(&s.model)).unwrap();
    let mut x = run.initial_state.clone();
    let mut stats = Stats::default();
    run.integrate(Method::Rk4, 1e-3, 12.0, &mut x, &mut stats, |_, _| {})
        .unwrap();
    assert!(x[1].abs() < 1e-9, "still moving: {}", x[1]);
    x[0]
}

/// At rest the load's `Q` balances gravity's `−m g c sin θ`: a horizontal tip force `F_x`
/// gives `tan θ = −F_x l / (m g c)` (pushed towards −x, the pendulum turns positive); a moment
/// `M_y` alone gives `sin θ = M_y / (m g c)`. The run starts hanging straight at rest.
#[test]
fn a_damped_pendulum_settles_where_the_end_load_balances_gravity() {
    let dir = tempfile::tempdir().unwrap();
    let weight = MASS * GRAVITY * COM;
    let pushed = resting_angle(dir.path(), "force_x = -1.0");
    let want = (1.0 * LENGTH / weight).atan();
    assert!((pushed - want).abs() < 1e-9, "{pushed} vs {want}");
    let turned = resting_angle(
        dir.path(),
        "moment_y = { kind = \"step\", after = 0.5, time = 0.1 }",
    );
    let want = (0.5 / weight).asin();
    assert!((turned - want).abs() < 1e-9, "{turned} vs {want}");
    // the hanging pendulum stays put without loads, and F_y, M_x, M_z do no work on it
    let still = resting_angle(dir.path(), "force_y = 3.0\nmoment_x = 1.0\nmoment_z = -2.0");
    assert!(still.abs() < 1e-12, "{still}");
}
