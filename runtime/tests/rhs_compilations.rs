//! The right-hand side's two compilations (`DriveSystem::set_compiled_for_avx2`): the one for
//! AVX2 and FMA, which the integrator runs where the CPU has them, and the baseline x86-64 one
//! give the same bits. Each scenario below runs twice on the numeric Newton-Euler mechanism,
//! once with each, and every row of the two runs (states, torques, modes, voltages) is compared
//! bit for bit. Between them the scenarios take every route of the evaluation: stuck and
//! slipping rotors, backlash contact, the current limiter, both switching policies with located
//! events, joint control toward a trajectory, and the solves from 1 to 20 coordinates.

use eomgen_runtime::fused::cpu_has_fma;
use eomgen_runtime::simulation::Simulation;
use eomgen_runtime::{NewtonEuler, Scenario};

/// Every row of `scenario` (shortened to `duration` if given), the right-hand side compiled for
/// AVX2 (`avx2`) or for baseline x86-64.
fn rows(file: &str, duration: Option<f64>, avx2: bool) -> Vec<Vec<f64>> {
    let path = format!("{}/../{file}", env!("CARGO_MANIFEST_DIR"));
    let mut scenario = Scenario::from_file(&path).unwrap();
    if let Some(d) = duration {
        scenario.duration = d;
    }
    let values = scenario.model.default_values();
    let mechanism = scenario.model.mechanism(&values).unwrap();
    let mut sim = Simulation::new(&scenario, NewtonEuler::new(mechanism)).unwrap();
    let on = sim.system_mut().set_compiled_for_avx2(avx2);
    assert_eq!(
        on,
        avx2 && cpu_has_fma(),
        "{file}: the compilation asked for"
    );
    assert_eq!(sim.system_mut().compiled_for_avx2(), on);
    let mut rows = Vec::new();
    sim.run(
        |row: &[f64]| {
            rows.push(row.to_vec());
            Ok(())
        },
        |_| {},
    )
    .unwrap();
    rows
}

#[test]
fn both_compilations_give_the_same_rows() {
    if !cpu_has_fma() {
        // the AVX2 compilation cannot run here: asking for it must leave it off (checked in
        // `rows`), and the runs below then compare the baseline compilation with itself
        eprintln!("this CPU lacks FMA or AVX2: only the baseline compilation runs");
    }
    for (file, duration) in [
        ("scenarios/gimbal_ship_los.toml", Some(0.3)),
        ("scenarios/stick_slip.toml", Some(0.6)),
        ("scenarios/ur5_pick.toml", Some(0.05)),
        ("scenarios/pendulum_t1_tracking.toml", Some(0.02)),
        ("scenarios/pendulum_t3.toml", Some(0.002)),
        ("tests/heldout/geared_contact.toml", None),
        ("tests/heldout/rotor_limited_coarse.toml", None),
        ("tests/heldout/rotor_breakaway.toml", None),
    ] {
        let (fast, baseline) = (rows(file, duration, true), rows(file, duration, false));
        assert!(fast.len() > 1, "{file}: {} rows", fast.len());
        assert_eq!(fast.len(), baseline.len(), "{file}: row counts");
        for (k, (a, b)) in fast.iter().zip(&baseline).enumerate() {
            assert_eq!(a.len(), b.len(), "{file}: row {k} lengths");
            for (c, (x, y)) in a.iter().zip(b).enumerate() {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "{file}: row {k}, column {c}: {x} (AVX2) vs {y} (baseline)"
                );
            }
        }
    }
}
