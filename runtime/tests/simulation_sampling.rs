//! The simulator's controller sees the state a sensor would (issue 14, item 4): currents and
//! backlash angles projected onto their limits at every sample, whatever the output settings —
//! the same scenario with output decimation 1 and 10 applies bit-identical voltages; and the
//! step-size rules that depend on `J` are checked along the run (item 5).

use std::sync::{Arc, Mutex};

use eomgen_runtime::control::{Controller, Measurement};
use eomgen_runtime::simulation::Simulation;
use eomgen_runtime::{NewtonEuler, Scenario};

const COARSE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/heldout/rotor_limited_coarse.toml"
);

/// A current loop `u = 4 (0.8 − i)` on the one motor, recording every voltage it computes and
/// the currents it is shown.
struct CurrentLoop(Arc<Mutex<Vec<(f64, f64)>>>);

impl Controller for CurrentLoop {
    fn sample(&mut self, m: &Measurement<'_>, out: &mut [f64]) {
        out[0] = 4.0 * (0.8 - m.currents[0]);
        self.0.lock().unwrap().push((m.currents[0], out[0]));
    }
}

fn voltages(decimation: usize) -> Vec<(f64, f64)> {
    let mut scenario = Scenario::from_file(COARSE).unwrap();
    scenario.output.decimation = decimation;
    let mechanism = scenario
        .model
        .mechanism(&scenario.model.default_values())
        .unwrap();
    let mut sim = Simulation::new(&scenario, NewtonEuler::new(mechanism)).unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    sim.set_controller(Box::new(CurrentLoop(seen.clone())));
    sim.run(|_| Ok(()), |_| {}).unwrap();
    seen.lock().unwrap().clone()
}

/// The coarse limited rotor (Euler, a step 20 times L/R: every step overshoots the limit)
/// under a current loop: decimation 1 and 10 give bit-identical samples and voltages, and
/// the controller never sees `|i| > i_L`.
#[test]
fn applied_voltages_do_not_depend_on_the_output_decimation() {
    let (a, b) = (voltages(1), voltages(10));
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(
            x.0.to_bits(),
            y.0.to_bits(),
            "sample {k}: current {} vs {}",
            x.0,
            y.0
        );
        assert_eq!(
            x.1.to_bits(),
            y.1.to_bits(),
            "sample {k}: voltage {} vs {}",
            x.1,
            y.1
        );
        assert!(
            x.0.abs() <= 1.0,
            "sample {k}: the controller saw |i| = {}",
            x.0
        );
    }
    assert!(
        a.iter().any(|s| s.0.abs() == 1.0),
        "the limit is never reached"
    );
}

/// The double pendulum of `tests/models/double_pendulum.toml` with dry friction on joint 1:
/// `J_eff = 1/(J⁻¹)_11` is 0.215 kg m2 at θ2 = 90° and 0.094 at θ2 = 0° or 180°. With
/// `c_numerico = μ T_max/ω_min = 15` and h = 1 ms the μ rule `J_eff/c_numerico ≥ 10 h` holds at
/// the start (θ2 = 90°: 14 ms) and breaks once link 2 swings away (6 ms): not at t = 0, but
/// along the run, with the time of the first break.
#[test]
fn step_rules_are_checked_along_the_run_against_the_current_mass_matrix() {
    let dir = std::env::temp_dir().join(format!("eomgen-rules-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/models/double_pendulum.toml"
    ))
    .unwrap();
    let friction = "\n[[friction]]\njoint = \"theta1\"\ndynamic = 0.1\nstatic_max = 0.15\nstick_velocity = 0.01\nnumerical_damping = 1.0\n";
    std::fs::write(dir.join("pendulum.toml"), model + friction).unwrap();
    let scenario_text = "model = \"pendulum.toml\"\nbackend = \"newton-euler\"\nduration = 1.0\n\
        [initial]\ntheta2_deg = 90.0\n[integrator]\nmethod = \"rk4\"\nstep = 1.0e-3\n\
        [control]\nperiod = 1.0e-3\n";
    let path = dir.join("run.toml");
    let scenario = Scenario::from_toml_str(scenario_text, &path).unwrap();
    let mechanism = scenario
        .model
        .mechanism(&scenario.model.default_values())
        .unwrap();
    let mut sim = Simulation::new(&scenario, NewtonEuler::new(mechanism)).unwrap();
    // at t = 0 only the band rule with the gravity acceleration is broken, not the μ rule
    assert!(
        !sim.step_warnings()
            .iter()
            .any(|w| w.to_string().contains("numerical damping")),
        "{:?}",
        sim.step_warnings()
    );
    let report = sim.run(|_| Ok(()), |_| {}).unwrap();
    let (t, warnings) = report
        .first_step_rule_break
        .expect("no break along the run");
    eprintln!(
        "first break at t = {t} s ({} periods): {}",
        report.step_rule_breaks, warnings[0]
    );
    assert!(t > 0.0 && report.step_rule_breaks > 0);
    assert!(
        warnings[0]
            .to_string()
            .contains("joint theta1: numerical damping"),
        "{}",
        warnings[0]
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `[output] interval` gives rows at the same times `k · interval` (and the end) under every
/// method: RK4 (a whole number of steps), dopri5 and dop853 (dense output); the adaptive runs
/// agree with RK4 at those rows. An interval that is not a whole number of RK4 steps is refused.
#[test]
fn output_interval_gives_the_same_row_times_under_every_method() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/heldout/interval.toml"
    );
    let text = |method: &str, interval: f64| {
        format!(
            "model = \"rotor_limited.toml\"\nbackend = \"newton-euler\"\nduration = 0.0105\n\
             [control]\nperiod = 1.0e-3\nopen_loop = {{ M = 1.0 }}\n\
             [integrator]\nmethod = \"{method}\"\nstep = 1.0e-4\n\
             [output]\ninterval = {interval:e}\n"
        )
    };
    let rows = |method: &str| {
        let scenario = Scenario::from_toml_str(&text(method, 5e-4), path).unwrap();
        let dt = scenario.duration;
        assert_eq!(dt, 0.0105);
        let mechanism = scenario
            .model
            .mechanism(&scenario.model.default_values())
            .unwrap();
        let mut sim = Simulation::new(&scenario, NewtonEuler::new(mechanism)).unwrap();
        let expected = sim.expected_rows();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        sim.run(
            |r| {
                rows.push(r.to_vec());
                Ok(())
            },
            |_| {},
        )
        .unwrap();
        assert_eq!(rows.len() as u64, expected, "{method}");
        rows
    };
    let (rk4, dp5, dp8) = (rows("rk4"), rows("dopri5"), rows("dop853"));
    let times: Vec<f64> = rk4.iter().map(|r| r[0]).collect();
    // 0.0105 s = 21 intervals: rows at 0, 0.5 ms, …, 10.5 ms
    assert_eq!(times.len(), 22, "{times:?}");
    assert!((times[21] - 0.0105).abs() < 1e-15, "{times:?}");
    for other in [&dp5, &dp8] {
        let t: Vec<f64> = other.iter().map(|r| r[0]).collect();
        for (a, b) in times.iter().zip(&t) {
            assert!((a - b).abs() < 1e-15, "{times:?} vs {t:?}");
        }
        for (a, b) in rk4.iter().zip(other.iter()) {
            // theta_dot, in rad/s (~1e1): the methods agree to their accuracy
            assert!(
                (a[2] - b[2]).abs() < 1e-4 * (1.0 + a[2].abs()),
                "{a:?} vs {b:?}"
            );
        }
    }
    let scenario = Scenario::from_toml_str(&text("rk4", 2.5e-4), path).unwrap();
    let mechanism = scenario
        .model
        .mechanism(&scenario.model.default_values())
        .unwrap();
    let err = Simulation::new(&scenario, NewtonEuler::new(mechanism))
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("output.interval = 0.00025 s: must be a whole number"),
        "{err}"
    );
}
