//! The simulator's direct route to `q̈` (`DriveSystem::set_direct_forward_dynamics`,
//! docs/drivetrain.md): where the mechanism has the emitted `forward_dynamics` (the
//! articulated-body recursion, docs/ir.md), the integrator's evaluations with no joint stuck take
//! `q̈` from it instead of `J + f` and the `L D Lᵀ` solve.
//!
//! - On by default exactly where the backend has the function: the generated gimbal (fixed and
//!   parametric) yes, the numeric Newton-Euler no.
//! - A right-hand side of the gimbal's drivetrain by either route, at states with every joint
//!   slipping: the accelerations agree to `TOLERANCE · κ(J) · max(1, |q̈|_∞)` (each route solves
//!   the same system backward stably), every other component bit for bit. With a rotor stuck
//!   the route is the solve's whichever is asked: bit for bit.
//! - The main job (`scenarios/gimbal_ship_los.toml`, its first 0.5 s, the CLI's backend) by
//!   either route: the same rows, every column within 1e-9 of its largest value (the switching
//!   decisions the same: as many switches).
//! - The scenario key `[integrator] accelerations`: `auto` (the default) leaves the route on,
//!   `mass-matrix` turns it off: the run's rows are those of the route turned off in code, bit
//!   for bit.

use eomgen::backend::simulation_backend;
use eomgen_generated::gimbal::{Gimbal, Params};
use eomgen_generated::gimbal_fixed::GimbalFixed;
use eomgen_runtime::drivetrain::{AccelerationRoute, DriveSystem};
use eomgen_runtime::inputs::{BaseMotionSource, NoTorque};
use eomgen_runtime::scenario::Override;
use eomgen_runtime::simulation::Simulation;
use eomgen_runtime::{
    BaseMotion, Dynamics, Emitted, Model, NewtonEuler, OdeSystem, Scenario, SwitchedSystem,
};
use nalgebra::{DMatrix, DVector};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::simulate_support::ROOT;

/// Allowed difference per unit of `κ(J)` and of `max(1, |q̈|_∞)`: a few hundred roundings.
const TOLERANCE: f64 = 256.0 * f64::EPSILON;

/// A base pitching, yawing, rolling and heaving (values with their exact derivatives).
struct Rocking;

impl BaseMotionSource for Rocking {
    fn base_motion(&self, t: f64) -> BaseMotion {
        let (s, c) = (1.3 * t).sin_cos();
        BaseMotion {
            angles: [0.05 * s, -0.03 * c, 0.08 * s],
            rates: [0.065 * c, 0.039 * s, 0.104 * c],
            accelerations: [-0.0845 * s, 0.0507 * c, -0.1352 * s],
            velocity: [4.0, 0.1 * c, 0.6 * s],
            acceleration: [0.0, -0.13 * s, 0.78 * c],
        }
    }
}

fn gimbal() -> Model {
    Model::from_file(format!("{ROOT}/models/gimbal.toml")).unwrap()
}

fn drive<D: Dynamics>(dynamics: D) -> DriveSystem<D> {
    let m = gimbal();
    let mut system = DriveSystem::from_model(
        &m,
        &m.default_values(),
        dynamics,
        Box::new(Rocking),
        Box::new(NoTorque),
    )
    .unwrap();
    system.set_voltages(&[3.0, -2.0]);
    system
}

/// `κ₂(J)` of the gimbal's `J` at `x` (its first four entries `q`, the next four `q̇`).
fn condition(x: &[f64], t: f64) -> f64 {
    let mut dynamics = Emitted(GimbalFixed);
    let (mut j, mut f) = (DMatrix::zeros(4, 4), DVector::zeros(4));
    dynamics.mass_matrix_and_bias(&x[..4], &x[4..8], &Rocking.base_motion(t), &mut j, &mut f);
    let eigen = j.symmetric_eigen().eigenvalues;
    eigen.max() / eigen.min()
}

#[test]
fn the_direct_route_is_on_exactly_where_the_backend_has_forward_dynamics() {
    assert!(drive(Emitted(GimbalFixed)).set_direct_forward_dynamics(true));
    let parametric = Emitted(Gimbal {
        params: Params::default(),
    });
    assert!(drive(parametric).set_direct_forward_dynamics(true));
    let newton_euler = NewtonEuler::new(gimbal().mechanism(&gimbal().default_values()).unwrap());
    assert!(!drive(newton_euler).set_direct_forward_dynamics(true));
    // and off on request
    assert!(!drive(Emitted(GimbalFixed)).set_direct_forward_dynamics(false));
}

/// Random drivetrain states of the gimbal: rotor rates either well clear of `ω_min = 0.05`
/// rad/s (slipping) or below it (stuck), gears near contact, currents of a few amperes.
fn states(stuck: bool, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = eomgen_runtime::verify::rng(seed);
    let system = drive(Emitted(GimbalFixed));
    (0..100)
        .map(|_| {
            let (alpha, beta) = (rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
            let q = [
                alpha,
                40.0 * alpha + rng.random_range(-0.05..0.05),
                beta,
                40.0 * beta + rng.random_range(-0.05..0.05),
            ];
            let sign = |rng: &mut ChaCha8Rng| if rng.random() { 1.0 } else { -1.0 };
            let rotor = |rng: &mut ChaCha8Rng| {
                if stuck {
                    rng.random_range(-0.04..0.04)
                } else {
                    sign(rng) * rng.random_range(1.0..20.0)
                }
            };
            let qd = [
                rng.random_range(-0.5..0.5),
                rotor(&mut rng),
                rng.random_range(-0.5..0.5),
                rotor(&mut rng),
            ];
            let mut x = system.initial_state(&q, &qd);
            x[8] = rng.random_range(-3.0..3.0);
            x[9] = rng.random_range(-3.0..3.0);
            x
        })
        .collect()
}

/// `[q̇, q̈, di/dt, θ̇_b]` at `(t, x)` with the modes decided at `x`, by the route asked.
fn derivative(direct: bool, t: f64, x: &[f64]) -> Vec<f64> {
    let mut system = drive(Emitted(GimbalFixed));
    system.set_direct_forward_dynamics(direct);
    let mut x = x.to_vec();
    system.update_modes(t, &mut x);
    let mut dx = vec![0.0; x.len()];
    system.derivative(t, &x, &mut dx).unwrap();
    dx
}

#[test]
fn slipping_right_hand_sides_agree_by_either_route_and_stuck_ones_bit_for_bit() {
    let slipping = states(false, 11);
    let mut different = 0;
    for (k, x) in slipping.iter().enumerate() {
        let t = 0.1 * k as f64;
        let (direct, solved) = (derivative(true, t, x), derivative(false, t, x));
        let (qdd_d, qdd_s) = (&direct[4..8], &solved[4..8]);
        let scale = qdd_s.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
        let allowed = TOLERANCE * condition(x, t) * scale;
        for j in 0..4 {
            assert!(
                (qdd_d[j] - qdd_s[j]).abs() <= allowed,
                "state {k}, q̈_{j}: direct {} vs solved {} (allowed {allowed:e})",
                qdd_d[j],
                qdd_s[j]
            );
        }
        assert_eq!(&direct[..4], &solved[..4], "state {k}: q̇");
        assert_eq!(&direct[8..], &solved[8..], "state {k}: di/dt, θ̇_b");
        different += usize::from(qdd_d != qdd_s);
    }
    // the direct route was taken: its roundoff differs from the solve's in most states
    assert!(
        different > slipping.len() / 2,
        "{different} of {} states differ",
        slipping.len()
    );
    for (k, x) in states(true, 12).iter().enumerate() {
        let t = 0.1 * k as f64;
        assert_eq!(
            derivative(true, t, x),
            derivative(false, t, x),
            "stuck state {k}"
        );
    }
}

/// The main job's rows over `duration`, with `overrides`; the route set in code after the
/// scenario's own choice where `direct` is given. Also the mode switches and whether the route
/// was on.
fn main_job(duration: f64, overrides: &[&str], direct: Option<bool>) -> (Vec<Vec<f64>>, u64, bool) {
    let overrides: Vec<Override> = overrides.iter().map(|o| o.parse().unwrap()).collect();
    let path = format!("{ROOT}/scenarios/gimbal_ship_los.toml");
    let mut scenario = Scenario::from_file_with_overrides(path, &overrides).unwrap();
    scenario.duration = duration;
    let backend = simulation_backend(&scenario, scenario.backend).unwrap();
    let mut simulation = Simulation::new(&scenario, backend.dynamics).unwrap();
    let system = simulation.system_mut();
    let on = match direct {
        Some(direct) => {
            let on = system.set_direct_forward_dynamics(direct);
            assert_eq!(
                on, direct,
                "the CLI's backend for the main job has forward dynamics"
            );
            on
        }
        None => system.direct_forward_dynamics(),
    };
    let mut rows = Vec::new();
    let report = simulation
        .run(
            |row: &[f64]| {
                rows.push(row.to_vec());
                Ok(())
            },
            |_| {},
        )
        .unwrap();
    (rows, report.stats.mode_switches, on)
}

#[test]
fn the_scenario_key_chooses_the_route() {
    let (auto_rows, _, auto_on) = main_job(0.5, &[], None);
    assert!(auto_on, "accelerations defaults to auto: the route on");
    let (off_rows, _, off_on) = main_job(0.5, &["integrator.accelerations=mass-matrix"], None);
    assert!(!off_on, "mass-matrix turns the route off");
    let (code_off, _, _) = main_job(0.5, &[], Some(false));
    let bits = |rows: &[Vec<f64>]| -> Vec<Vec<u64>> {
        rows.iter()
            .map(|r| r.iter().map(|v| v.to_bits()).collect())
            .collect()
    };
    assert_eq!(
        bits(&off_rows),
        bits(&code_off),
        "mass-matrix is the route turned off in code"
    );
    assert_ne!(
        bits(&auto_rows),
        bits(&off_rows),
        "the routes differ by roundoff somewhere"
    );
    let scenario = Scenario::from_file(format!("{ROOT}/scenarios/gimbal_ship_los.toml")).unwrap();
    assert_eq!(scenario.integrator.accelerations, AccelerationRoute::Auto);
}

#[test]
fn the_main_job_runs_the_same_by_either_route() {
    let ((direct, switches_direct, _), (solved, switches_solved, _)) = (
        main_job(0.5, &[], Some(true)),
        main_job(0.5, &[], Some(false)),
    );
    assert_eq!(switches_direct, switches_solved, "mode switches");
    assert_eq!(direct.len(), solved.len(), "rows");
    for c in 0..solved[0].len() {
        let largest = solved.iter().fold(0.0_f64, |m, r| m.max(r[c].abs()));
        for (r, (a, b)) in direct.iter().zip(&solved).enumerate() {
            assert!(
                (a[c] - b[c]).abs() <= 1e-9 * largest.max(f64::MIN_POSITIVE),
                "row {r}, column {c}: {} vs {}",
                a[c],
                b[c]
            );
        }
    }
}
