//! `eomgen linearize` (docs/linearize.md): closed forms through the command (a motor alone, a
//! single geared axis), held-out operating points of the shipped scenarios against a
//! finite-difference linearization of the simulator, the Bode plot, bad input.

use std::path::Path;
use std::process::Output;

use eomgen::backend::simulation_backend;
use eomgen::run::shorten;
use eomgen_runtime::drivetrain::DriveSystem;
use eomgen_runtime::linearize::hold_modes;
use eomgen_runtime::simulation::Simulation;
use eomgen_runtime::{NewtonEuler, OdeSystem, Scenario};
use nalgebra::{Complex, DMatrix};
use serde_json::Value;

use super::simulate_support::{ROOT, stderr, summary};

fn linearize(dir: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .arg("linearize")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("eomgen runs")
}

fn linearize_ok(dir: &Path, args: &[&str]) -> Value {
    let o = linearize(dir, args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "eomgen linearize {args:?}: {}",
        stderr(&o)
    );
    summary(&dir.join("plant.json"))
}

fn scenario(path: &str) -> String {
    format!("{ROOT}/{path}")
}

fn poles_of(plant: &Value) -> Vec<Complex<f64>> {
    plant["poles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Complex::new(p["re"].as_f64().unwrap(), p["im"].as_f64().unwrap()))
        .collect()
}

fn named_pole<'a>(plant: &'a Value, name: &str) -> &'a Value {
    plant["poles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no pole named {name}: {}", plant["poles"]))
}

fn matrix(plant: &Value, key: &str) -> DMatrix<f64> {
    let rows = plant[key].as_array().unwrap();
    let cols = rows.first().map_or(0, |r| r.as_array().unwrap().len());
    DMatrix::from_fn(rows.len(), cols, |r, c| rows[r][c].as_f64().unwrap())
}

#[test]
fn a_motor_alone_before_its_step_has_the_closed_form_poles() {
    let tmp = tempfile::tempdir().unwrap();
    let plant = linearize_ok(
        tmp.path(),
        &[
            &scenario("scenarios/motor_step.toml"),
            "--at",
            "0.005",
            "-o",
            "plant.json",
        ],
    );
    assert_eq!(
        plant["states"],
        serde_json::json!(["theta", "theta_dot", "i_M"])
    );
    assert_eq!(plant["inputs"], serde_json::json!(["u_M"]));
    assert_eq!(plant["operating_point"]["modes"]["motor M"], "limiter off");
    // scenarios/models/motor_alone.toml: 0 and the roots of s² + (c/J + R/L) s + (cR + k²)/(JL)
    let (j, c, r, l, k): (f64, f64, f64, f64, f64) = (2.0e-5, 1.0e-5, 2.0, 1.0e-3, 0.04);
    let (p, q) = (c / j + r / l, (c * r + k * k) / (j * l));
    let disc = (p * p - 4.0 * q).sqrt();
    let expected = [0.0, (-p + disc) / 2.0, (-p - disc) / 2.0];
    for (pole, want) in poles_of(&plant).iter().zip(expected) {
        assert!(
            (pole - Complex::new(want, 0.0)).norm() <= 1e-9 * want.abs().max(1.0),
            "{pole} vs {want}"
        );
    }
    let electrical = named_pole(&plant, "electrical pole of motor M");
    assert!((electrical["re"].as_f64().unwrap() - expected[2]).abs() < 1e-9 * expected[2].abs());
}

#[test]
fn a_geared_axis_at_equilibrium_resonates_at_the_two_inertia_frequency() {
    let tmp = tempfile::tempdir().unwrap();
    let plant = linearize_ok(
        tmp.path(),
        &[
            &scenario("tests/linearize/geared_axis.toml"),
            "--equilibrium",
            "--outputs",
            "theta,T_E_g",
            "-o",
            "plant.json",
            "--bode",
            "bode.png",
        ],
    );
    let omega = (2.0_f64 * (1.0 / (400.0 * 2.0e-5) + 1.0 / 4.0e-3)).sqrt();
    let resonance = named_pole(&plant, "resonance of gear g");
    assert!((resonance["im"].as_f64().unwrap() - omega).abs() < 1e-9 * omega);
    assert!(resonance["re"].as_f64().unwrap().abs() < 1e-9 * omega);
    let gear = &plant["gears"][0];
    let reference = gear["two_inertia_frequency_rad_s"].as_f64().unwrap();
    assert!((reference - omega).abs() < 1e-12 * omega);
    let electrical = named_pole(&plant, "electrical pole of motor M");
    assert!((electrical["re"].as_f64().unwrap() + 2000.0).abs() < 1e-9 * 2000.0);
    assert_eq!(plant["operating_point"]["kind"], "equilibrium");
    assert_eq!(matrix(&plant, "C").nrows(), 2);
    let png = std::fs::read(tmp.path().join("bode.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

/// The exact A of `eomgen linearize --at T` and a central-difference A of the simulator's
/// right-hand side at the same state, modes held: the same eigenvalues to 1e-6 relative.
fn check_against_finite_differences(path: &str, at: f64) {
    let tmp = tempfile::tempdir().unwrap();
    let text = at.to_string();
    let plant = linearize_ok(
        tmp.path(),
        &[&scenario(path), "--at", &text, "-o", "plant.json"],
    );
    let exact = matrix(&plant, "A");
    let mut sc = Scenario::from_file(scenario(path)).unwrap();
    shorten(&mut sc, at, "--at").unwrap();
    let backend = simulation_backend(&sc, sc.backend).unwrap();
    let mut sim = Simulation::new(&sc, backend.dynamics).unwrap();
    let report = sim.run(|_| Ok(()), |_| {}).unwrap();
    let mut x: Vec<f64> = report.final_state.iter().map(|(_, v)| *v).collect();
    let policy = sc.integrator.switching;
    let values = sc.model.default_values();
    let mut drive = DriveSystem::from_model(
        &sc.model,
        &values,
        sc.model.mechanism(&values).map(NewtonEuler::new).unwrap(),
        Box::new(sc.base_motion.clone()),
        Box::new(sc.disturbances.clone()),
    )
    .unwrap();
    drive.set_voltages(sim.system().commanded_voltages());
    let system = &mut drive;
    hold_modes(system, policy, report.t_end, &mut x);
    let size = x.len();
    let mut fd = DMatrix::zeros(size, size);
    for k in 0..size {
        let h = 1e-6 * (1.0 + x[k].abs());
        let (mut plus, mut minus) = (x.clone(), x.clone());
        plus[k] += h;
        minus[k] -= h;
        let (mut dp, mut dm) = (vec![0.0; size], vec![0.0; size]);
        system.derivative(report.t_end, &plus, &mut dp).unwrap();
        system.derivative(report.t_end, &minus, &mut dm).unwrap();
        for r in 0..size {
            fd[(r, k)] = (dp[r] - dm[r]) / (2.0 * h);
        }
    }
    let by_differences: Vec<Complex<f64>> = fd.complex_eigenvalues().iter().copied().collect();
    for lambda in eigen_of(&exact) {
        let nearest = by_differences
            .iter()
            .map(|m| (m - lambda).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest <= 1e-6 * lambda.norm().max(1.0),
            "{path} at {at} s: eigenvalue {lambda}: nearest by differences {nearest} away (modes {})",
            plant["operating_point"]["modes"]
        );
    }
}

fn eigen_of(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    a.complex_eigenvalues().iter().copied().collect()
}

#[test]
fn held_out_operating_points_agree_with_finite_differences_of_the_simulator() {
    check_against_finite_differences("scenarios/gimbal_ship_los.toml", 1.37);
    check_against_finite_differences("scenarios/gimbal_step.toml", 0.213);
    check_against_finite_differences("scenarios/stick_slip.toml", 0.61);
}

#[test]
fn bad_input_is_refused_and_nothing_written() {
    let tmp = tempfile::tempdir().unwrap();
    let motor = scenario("scenarios/motor_step.toml");
    let tracking = scenario("scenarios/pendulum_t1_tracking.toml");
    for (args, expect) in [
        (
            vec![tracking.as_str(), "--at", "0.1", "-o", "plant.json"],
            "end_loads: the linear model does not include [end_loads] yet",
        ),
        (
            vec![motor.as_str(), "--at", "5", "-o", "plant.json"],
            "--at 5",
        ),
        (
            vec![
                motor.as_str(),
                "--at",
                "0.01",
                "--outputs",
                "omega",
                "-o",
                "plant.json",
            ],
            "output \"omega\"",
        ),
        (
            vec![
                motor.as_str(),
                "--at",
                "0.01",
                "--inputs",
                "u_X",
                "-o",
                "plant.json",
            ],
            "input \"u_X\"",
        ),
        (
            vec![motor.as_str(), "--at", "0.01", "-o", "plant.txt"],
            "-o plant.txt: unknown JSON format \"txt\": use .json",
        ),
        (
            vec![
                motor.as_str(),
                "--at",
                "0.01",
                "-o",
                "plant.json",
                "--bode",
                "b.gif",
            ],
            "--bode b.gif",
        ),
    ] {
        let o = linearize(tmp.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expect), "{args:?}: {}", stderr(&o));
        assert_eq!(
            std::fs::read_dir(tmp.path()).unwrap().count(),
            0,
            "{args:?} wrote a file"
        );
    }
}

/// The linearization of the generated gimbal by its emitted derivatives and by the complex step
/// through Newton-Euler at the same operating point: the same A and B to 1e-10 of each row's
/// largest entry (plus 1e-14 of the matrix's, for a row of roundoff), in motion (gears in contact, rotors slipping, base moving) and at rest
/// (rotors stuck, held: the held accelerations' second derivative too).
#[test]
fn the_emitted_derivatives_and_the_complex_step_give_the_same_model() {
    use eomgen_runtime::linearize::{MechanismRoute, Selection, linearize_by};
    use eomgen_runtime::newton_euler_derivatives::NewtonEulerDerivatives;
    for (path, at) in [
        ("scenarios/gimbal_ship_los.toml", 1.0),
        ("scenarios/gimbal_step.toml", 0.0),
    ] {
        let mut sc = Scenario::from_file(scenario(path)).unwrap();
        let x = if at > 0.0 {
            shorten(&mut sc, at, "--at").unwrap();
            let backend = simulation_backend(&sc, sc.backend).unwrap();
            let mut sim = Simulation::new(&sc, backend.dynamics).unwrap();
            let report = sim.run(|_| Ok(()), |_| {}).unwrap();
            report.final_state.iter().map(|(_, v)| *v).collect()
        } else {
            let backend = simulation_backend(&sc, sc.backend).unwrap();
            let sim = Simulation::new(&sc, backend.dynamics).unwrap();
            sim.system().scenario_initial_state(&sc.initial)
        };
        let backend = simulation_backend(&sc, eomgen_runtime::Backend::Generated).unwrap();
        assert!(backend.name.starts_with("generated"), "{}", backend.name);
        let values = sc.model.default_values();
        let mut system = DriveSystem::from_model(
            &sc.model,
            &values,
            backend.dynamics,
            Box::new(sc.base_motion.clone()),
            Box::new(sc.disturbances.clone()),
        )
        .unwrap();
        let mut x = x;
        hold_modes(&mut system, sc.integrator.switching, at, &mut x);
        let mut complex_step = NewtonEulerDerivatives::new(sc.model.mechanism(&values).unwrap());
        let mut inputs: Vec<String> = system
            .drivetrain()
            .motors
            .iter()
            .map(|m| format!("u_{}", m.name))
            .collect();
        inputs.extend(eomgen_runtime::linearize::base_input_names(
            &sc.model.base.angles,
        ));
        let selection = Selection {
            inputs,
            outputs: Vec::new(),
        };
        let angles = sc.model.base.angles.clone();
        let mut by = |route| {
            linearize_by(
                &mut system,
                &mut complex_step,
                route,
                &angles,
                at,
                &x,
                &selection,
            )
            .unwrap()
        };
        let emitted = by(MechanismRoute::Backend);
        let stepped = by(MechanismRoute::NewtonEulerComplexStep);
        assert_eq!(emitted.route, MechanismRoute::Backend, "{path}");
        assert_eq!(
            stepped.route,
            MechanismRoute::NewtonEulerComplexStep,
            "{path}"
        );
        let modes = &emitted.operating_point.modes;
        for (name, a, b) in [("A", &emitted.a, &stepped.a), ("B", &emitted.b, &stepped.b)] {
            // a row whose entries are all rounding (a stuck rotor's, ~1e-16) is held to the
            // matrix's scale: 1e-14 of it is roundoff on either route
            let floor = 1e-14 * a.amax().max(b.amax());
            for r in 0..a.nrows() {
                let scale = a.row(r).amax().max(b.row(r).amax());
                for c in 0..a.ncols() {
                    let d = (a[(r, c)] - b[(r, c)]).abs();
                    assert!(
                        d <= 1e-10 * scale + floor,
                        "{path} at {at} s: {name}[{r}, {c}]: {:e} vs {:e} (row scale {scale:e}; modes {modes:?})",
                        a[(r, c)],
                        b[(r, c)]
                    );
                }
            }
        }
    }
}
