//! Joint torque control toward a trajectory (scenario `[joint_control]`, the flexible-manipulator
//! paper's section 4.2 steps 3 and 5; docs/flexible-manipulators.md "Joint control") against
//! closed forms, through scenario files.

use eomgen_runtime::integrate::{Method, Stats};
use eomgen_runtime::manipulator::FreeRun;
use eomgen_runtime::{Model, NewtonEuler, Scenario};

const MASS: f64 = 0.7;
const COM: f64 = 0.3;
const INERTIA_YY: f64 = 0.02;

/// The arm, with viscous friction `viscous` (N m s/rad) on its joint.
fn model_text(gravity: f64, viscous: f64) -> String {
    format!(
        r#"
name = "arm"
[base]
gravity = {gravity}
[[bodies]]
name = "link"
parent = "base"
mass = {MASS}
com = [0, 0, {}]
inertia = {{ xx = 0.02, yy = {INERTIA_YY}, zz = 0.005 }}
joint = {{ coordinate = "a1", axis = "y" }}
[[friction]]
joint = "a1"
viscous = {viscous}
"#,
        -COM
    )
}

fn newton_euler(model: &Model) -> NewtonEuler {
    NewtonEuler::new(model.mechanism(&model.default_values()).unwrap())
}

/// Runs `scenario` (text after `model = "arm.toml"`) for its duration with RK4; `(t, x)` at every
/// step.
fn run(dir: &std::path::Path, gravity: f64, viscous: f64, scenario: &str) -> Vec<(f64, Vec<f64>)> {
    std::fs::write(dir.join("arm.toml"), model_text(gravity, viscous)).unwrap();
    let path = dir.join("track.toml");
    std::fs::write(&path, format!("model = \"arm.toml\"\n{scenario}")).unwrap();
    let s = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut run = FreeRun::from_scenario(&s, newton_euler(&s.model)).unwrap();
    let mut x = run.initial_state.clone();
    let mut stats = Stats::default();
    let mut rows = vec![(0.0, x.clone())];
    run.integrate(
        Method::Rk4,
        s.integrator.step,
        s.duration,
        &mut x,
        &mut stats,
        |t, x| rows.push((t, x.to_vec())),
    )
    .unwrap();
    rows
}

/// Without gravity the arm is `I θ̈ = T_EX` with `I = I_yy + m c²`; with the feedforward
/// `J_ff = I` the error `e = q_d − q` obeys `I ë + k_d ė + k_p e = 0`, so from `e(0) = ė(0) = 0`
/// the arm follows the reference exactly: the run's error is RK4's, far below the error of the
/// same gains without feedforward.
#[test]
fn exact_feedforward_tracks_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let inertia = INERTIA_YY + MASS * COM * COM;
    let (amplitude, frequency) = (0.3, 0.5);
    let rate0 = amplitude * std::f64::consts::TAU * frequency;
    let scenario = |feedforward: f64| {
        format!(
            "duration = 2.0\n[initial]\na1_dot = {rate0}\n[integrator]\nmethod = \"rk4\"\nstep = 1.0e-3\n\
             [joint_control.a1]\nkp = 4.0\nkd = 0.5\nfeedforward = {feedforward}\n\
             reference = {{ kind = \"sine\", amplitude = {amplitude}, frequency = {frequency} }}\n"
        )
    };
    let reference = |t: f64| amplitude * (std::f64::consts::TAU * frequency * t).sin();
    let worst = |rows: &[(f64, Vec<f64>)]| {
        rows.iter()
            .map(|(t, x)| (x[0] - reference(*t)).abs())
            .fold(0.0, f64::max)
    };
    let exact = worst(&run(dir.path(), 0.0, 0.0, &scenario(inertia)));
    let without = worst(&run(dir.path(), 0.0, 0.0, &scenario(0.0)));
    assert!(
        exact < 1e-9,
        "tracking error {exact:e} with the exact feedforward"
    );
    assert!(
        without > 1e-2,
        "tracking error {without:e} without feedforward"
    );
}

/// Under gravity a PD toward a constant reference rests where `k_p (q_d − θ) = m g c sin θ`
/// (solved by Newton's method here); the torque limit caps `T_EX` and moves the rest angle to
/// `sin θ = T_max / (m g c)`.
#[test]
fn pd_rests_where_the_spring_of_the_gain_balances_gravity() {
    let dir = tempfile::tempdir().unwrap();
    let (kp, target, g) = (5.0, 0.6, 9.81);
    let weight = MASS * g * COM;
    let mut theta: f64 = target;
    for _ in 0..50 {
        theta -= (kp * (target - theta) - weight * theta.sin()) / (-kp - weight * theta.cos());
    }
    let scenario = |limit: &str| {
        format!(
            "duration = 15.0\n[integrator]\nmethod = \"rk4\"\nstep = 1.0e-3\n\
             [joint_control.a1]\nkp = {kp}\nkd = 0.8\nreference = {target}\n{limit}"
        )
    };
    let rows = run(dir.path(), g, 0.0, &scenario(""));
    let x = &rows.last().unwrap().1;
    assert!((x[0] - theta).abs() < 1e-9, "{} vs {theta}", x[0]);
    // while the limit holds, k_d damps nothing: friction settles the arm
    let rows = run(dir.path(), g, 0.5, &scenario("torque_limit = 0.5\n"));
    let x = &rows.last().unwrap().1;
    let capped = (0.5 / weight).asin();
    assert!(kp * (target - capped) > 0.5, "the limit must bind at rest");
    assert!((x[0] - capped).abs() < 1e-9, "{} vs {capped}", x[0]);
}
