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
    let v = seen.lock().unwrap().clone();
    v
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
