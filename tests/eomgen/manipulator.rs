//! Flexible manipulators (issue 8): the section-5 scenarios, end frames against an independent
//! planar calculation, energy conservation of the free pendulum at RK4's order, the models' mass
//! matrices, the reproducibility of `eomgen compare`, and the helpers that hold the generated code
//! to Newton-Euler on these models.

use std::process::Command;

use eomgen_runtime::integrate::Method;
use eomgen_runtime::manipulator::{
    Candidate, EndFrames, FreeRun, mechanical_energy, natural_frequencies, run_candidate,
};
use eomgen_runtime::verify::{self, BackendError, BackendFactory};
use eomgen_runtime::{BaseMotion, Dynamics, Model, NewtonEuler, Scenario};
use nalgebra::{DMatrix, DVector, Vector3};

use super::newton_euler::{assert_backends_agree, load, model_path, newton_euler_factory};

/// The flexible-manipulator models: T1 and T3 of the example, the T2 test model.
pub const MANIPULATOR_MODELS: [&str; 3] = [
    "models/pendulum_t1.toml",
    "models/manip_t2.toml",
    "models/pendulum_t3.toml",
];

/// The section-5 scenarios.
pub const PENDULUM_SCENARIOS: [&str; 3] = [
    "scenarios/pendulum_t1.toml",
    "scenarios/pendulum_t3.toml",
    "scenarios/pendulum_t1_torque.toml",
];

fn scenario(relative: &str) -> Scenario {
    Scenario::from_file(model_path(relative)).unwrap_or_else(|e| panic!("{e}"))
}

fn newton_euler(model: &Model) -> NewtonEuler {
    NewtonEuler::new(model.mechanism(&model.default_values()).unwrap())
}

/// Member length of the example (`codegen/manipulator/specs/pendulum.toml`): 0.5 m, four
/// segments of 0.125 m.
const MEMBER_LENGTH: f64 = 0.5;
const SEGMENT_LENGTH: f64 = 0.125;

#[test]
fn section_5_scenarios_parse_with_the_papers_initial_state() {
    for relative in PENDULUM_SCENARIOS {
        let s = scenario(relative);
        let names = s.model.coordinates();
        let torque = relative.ends_with("_torque.toml");
        for (k, name) in names.iter().enumerate() {
            // (5.1a): a1 = +10°, a2 = −10°, every other angle 0; (5.1b): every rate 0. The driven
            // scenario starts hanging straight.
            let expected = match (*name, torque) {
                ("a1", false) => 10f64.to_radians(),
                ("a2", false) => (-10f64).to_radians(),
                _ => 0.0,
            };
            assert!(
                (s.initial.q[k] - expected).abs() < 1e-15,
                "{relative}: {name} = {}",
                s.initial.q[k]
            );
            assert_eq!(s.initial.qd[k], 0.0, "{relative}: {name}_dot");
            // T_EX only on the active joints, and only in the driven scenario
            let driven = s.disturbances.per_joint.get(k).is_some_and(|p| p.is_some());
            assert_eq!(
                driven,
                torque && name.starts_with('a'),
                "{relative}: T_EX on {name}"
            );
        }
        assert!(
            s.model.friction.is_empty(),
            "{relative}: the example has no friction (T_FR = 0)"
        );
        assert!(s.controller.axes.is_empty());
    }
    assert_eq!(scenario("scenarios/pendulum_t1.toml").model.dof(), 8);
    assert_eq!(scenario("scenarios/pendulum_t3.toml").model.dof(), 20);
}

#[test]
fn t1_t2_t3_models_load_and_their_mass_matrices_are_spd() {
    let expected_dof = [8, 10, 20]; // 2 + 2·3 (T1); 2 + 2·2·2 (T2, 3 segments); 2 + 2·3·3 (T3)
    for (relative, dof) in MANIPULATOR_MODELS.iter().zip(expected_dof) {
        let model = load(relative);
        assert_eq!(model.dof(), dof, "{relative}");
        let mut ne = newton_euler(&model);
        let mut rng = verify::rng(8);
        let (mut j, mut f) = (DMatrix::zeros(dof, dof), DVector::zeros(dof));
        for case in 0..50 {
            let (q, qd) = verify::random_state(dof, &mut rng);
            ne.mass_matrix_and_bias(&q, &qd, &BaseMotion::FIXED, &mut j, &mut f);
            let asym = (&j - j.transpose()).amax();
            assert!(
                asym <= 1e-14 * j.amax(),
                "{relative} case {case}: J not symmetric ({asym:e})"
            );
            let eig = nalgebra::SymmetricEigen::new(j.clone()).eigenvalues;
            assert!(
                eig.min() > 0.0,
                "{relative} case {case}: J not positive definite, eigenvalues {eig}"
            );
            assert!(
                nalgebra::Cholesky::new(j.clone()).is_some(),
                "{relative} case {case}"
            );
        }
    }
}

/// End of a planar chain, the independent calculation: every joint of T1 turns about the model's
/// y, the members hang along −z, so a segment whose absolute angle (the sum of all joint angles
/// up to it) is φ runs from its joint by `l (−sin φ, 0, −cos φ)` (`R_y(φ) (0, 0, −l)`, with
/// `R_y(φ) = [[c, 0, s], [0, 1, 0], [−s, 0, c]]`). Member i ends after its fourth segment.
fn planar_ends(q: &[f64]) -> [Vector3<f64>; 2] {
    let mut phi = 0.0;
    let mut p = Vector3::zeros();
    let mut ends = [Vector3::zeros(); 2];
    for (k, angle) in q.iter().enumerate() {
        phi += angle;
        p += SEGMENT_LENGTH * Vector3::new(-phi.sin(), 0.0, -phi.cos());
        if k % 4 == 3 {
            ends[k / 4] = p;
        }
    }
    ends
}

#[test]
fn end_frames_against_the_planar_chain() {
    let model = load("models/pendulum_t1.toml");
    let mut ends = EndFrames::new(&model.mechanism(&model.default_values()).unwrap()).unwrap();
    assert_eq!(
        ends.column_names(),
        [
            "x_end_m1", "y_end_m1", "z_end_m1", "x_end_m2", "y_end_m2", "z_end_m2"
        ]
    );
    let mut p = [Vector3::zeros(); 2];
    // all passive angles 0: the ends at the member lengths, rotated by the active angles
    let (a1, a2) = (10f64.to_radians(), (-10f64).to_radians());
    let mut q = [0.0; 8];
    (q[0], q[4]) = (a1, a2);
    ends.positions(&q, &[0.0; 3], &mut p);
    let e1 = MEMBER_LENGTH * Vector3::new(-a1.sin(), 0.0, -a1.cos());
    let e2 = e1 + MEMBER_LENGTH * Vector3::new(-(a1 + a2).sin(), 0.0, -(a1 + a2).cos());
    assert!(
        (p[0] - e1).norm() < 1e-15 && (p[1] - e2).norm() < 1e-15,
        "{p:?} vs {e1}, {e2}"
    );
    // random bent configurations against the planar chain, through write_columns
    let mut rng = verify::rng(88);
    let mut row = [0.0; 6];
    for _ in 0..20 {
        let (q, _) = verify::random_state(8, &mut rng);
        ends.write_columns(&q, &[0.0; 3], &mut row);
        let expected = planar_ends(&q);
        for m in 0..2 {
            let got = Vector3::new(row[3 * m], row[3 * m + 1], row[3 * m + 2]);
            assert!(
                (got - expected[m]).norm() < 1e-14,
                "q = {q:?}: member {m} end {got} vs {}",
                expected[m]
            );
        }
    }
    // a base turned by γ about y (the base's last angle, sequence x, z, y) adds γ to every angle
    let gamma = 0.3;
    ends.positions(&q, &[0.0, 0.0, gamma], &mut p);
    let mut q_turned = q;
    q_turned[0] += gamma;
    let expected = planar_ends(&q_turned);
    assert!((p[0] - expected[0]).norm() < 1e-15 && (p[1] - expected[1]).norm() < 1e-15);
}

#[test]
fn end_frames_of_t3_follow_the_torsion_of_member_1() {
    // Member 1 straight but twisted by τ at its first passive joint (p1_1x, about the paper's x =
    // model −z): every frame after it is turned by R_z(−τ), so member 2's active axis is
    // R_z(−τ) ŷ = (sin τ, cos τ, 0) and member 2 (straight, turned by β about that axis u) ends at
    // (0, 0, −L) + R_u(β)(0, 0, −L) = (0, 0, −L) + v cos β + (u × v) sin β with v = (0, 0, −L),
    // u × v = (−L cos τ, L sin τ, 0).
    let model = load("models/pendulum_t3.toml");
    let mut ends = EndFrames::new(&model.mechanism(&model.default_values()).unwrap()).unwrap();
    let (tau, beta) = (0.4, -0.7);
    let mut q = vec![0.0; 20];
    q[model.coordinate_index("p1_1x").unwrap()] = tau;
    q[model.coordinate_index("a2").unwrap()] = beta;
    let mut p = [Vector3::zeros(); 2];
    ends.positions(&q, &[0.0; 3], &mut p);
    let l = MEMBER_LENGTH;
    let e2 = Vector3::new(
        -l * tau.cos() * beta.sin(),
        l * tau.sin() * beta.sin(),
        -l - l * beta.cos(),
    );
    assert!(
        (p[0] - Vector3::new(0.0, 0.0, -l)).norm() < 1e-15,
        "{}",
        p[0]
    );
    assert!((p[1] - e2).norm() < 1e-15, "{} vs {e2}", p[1]);
    // and the non-manipulator models are refused with a reason
    let gimbal = load("models/gimbal.toml");
    let err = EndFrames::new(&gimbal.mechanism(&gimbal.default_values()).unwrap()).unwrap_err();
    assert!(err.to_string().contains("no body named m{i}s{j}"), "{err}");
}

/// `|Ẽ(T) − Ẽ(0)|` of a T1 run under RK4 at step `h`, with a fixed base and
/// `Ẽ = K + U + ½ Σ k θ² − work(q)` (`work` the potential of constant loads, with its sign: 0 for
/// the free pendulum).
fn rk4_energy_drift(
    run: &mut FreeRun<NewtonEuler>,
    h: f64,
    t_end: f64,
    work: &mut dyn FnMut(&[f64]) -> f64,
) -> f64 {
    let n = run.system.dof();
    let springs = run.system.drivetrain().springs.clone();
    let mut total = |run: &mut FreeRun<NewtonEuler>, x: &[f64]| {
        let e = mechanical_energy(
            run.system.dynamics_mut(),
            &springs,
            &x[..n],
            &x[n..2 * n],
            &BaseMotion::FIXED,
        );
        e - work(&x[..n])
    };
    let x0 = run.initial_state.clone();
    let e0 = total(run, &x0);
    let out = run_candidate(
        run,
        &Candidate::Fixed {
            method: Method::Rk4,
            step: h,
        },
        t_end,
    );
    let x = out.final_state.unwrap();
    (total(run, &x) - e0).abs()
}

/// The free pendulum without friction conserves `E = K + U + ½ Σ k θ²`: no friction, `T_EX = 0`,
/// a fixed base, and the springs are the only non-Lagrangian force, conservative with potential
/// `½ k θ²`. RK4 has global error `‖x_h(T) − x(T)‖ ≤ C h⁴` (for `h` inside its stability interval,
/// here `ω_max h ≤ 0.28 < 2.83`), and E is smooth, so `|E(x_h(T)) − E(x(T))| ≤ ‖∇E‖ C h⁴ + O(h⁸)`
/// with `E(x(T)) = E(0)`: the drift falls by at least 2⁴ = 16 when h halves (on the nearly linear
/// passive modes RK4 is dissipative, `|R(iωh)|² = 1 − (ωh)⁶/72 + …`, i.e. `ΔE/E ≈ T ω⁶ h⁵/72`,
/// one order more). Checked: a ratio above 16/2 (slack for the next term of the expansion), and
/// the drift at the larger step below 1e-6 of the energy that the swing exchanges (`U` at the
/// start minus `U` hanging straight, 7.5e-3 J). That bound is loose for RK4 (it gives ~5e-8) but
/// fails if any energy term is missing: the spring energy alone varies by ~1e-5 J (passive
/// angles ~1e-3 rad, `½ k θ²` with `k` = 9.2 N m/rad on six joints).
#[test]
fn free_pendulum_conserves_energy_at_rk4_order() {
    let s = scenario("scenarios/pendulum_t1.toml");
    let model = &s.model;
    let mut run = FreeRun::from_scenario(&s, newton_euler(model)).unwrap();
    let n = model.dof();
    let (t_end, h) = (0.25, 2.5e-4);
    let x0 = run.initial_state.clone();
    let hanging = run
        .system
        .dynamics_mut()
        .energies(&vec![0.0; n], &vec![0.0; n], &BaseMotion::FIXED)
        .potential;
    let start = run
        .system
        .dynamics_mut()
        .energies(&x0[..n], &vec![0.0; n], &BaseMotion::FIXED)
        .potential;
    let exchanged = start - hanging;
    assert!(exchanged > 1e-3, "swing energy {exchanged}");
    let coarse = rk4_energy_drift(&mut run, h, t_end, &mut |_| 0.0);
    let fine = rk4_energy_drift(&mut run, h / 2.0, t_end, &mut |_| 0.0);
    assert!(
        coarse < 1e-6 * exchanged,
        "drift {coarse:e} J at h = {h} (swing energy {exchanged:e} J)"
    );
    eprintln!(
        "energy drift {coarse:e} J at h = {h}, {fine:e} J at h/2, ratio {}",
        coarse / fine
    );
    assert!(
        coarse / fine > 8.0,
        "drift ratio {} (drifts {coarse:e}, {fine:e} J): expected ≈ 16 for order 4",
        coarse / fine
    );
}

#[test]
fn the_fastest_t1_mode_is_the_documented_one() {
    // docs/flexible-manipulators.md: the free T1 pendulum's modes 0.60, 1.62, 21.6, …, 178 Hz
    // (computed there by the Python generator's own planar model, independently of this code).
    let model = load("models/pendulum_t1.toml");
    let mut ne = newton_euler(&model);
    let springs = model.drivetrain(&model.default_values()).unwrap().springs;
    let w2 = natural_frequencies(&mut ne, &springs, &[0.0; 8], &BaseMotion::FIXED).unwrap();
    let hz: Vec<f64> = w2
        .iter()
        .map(|w| w.sqrt() / std::f64::consts::TAU)
        .collect();
    for (got, want) in hz
        .iter()
        .zip([0.60, 1.62, 21.6, 37.1, 79.0, 104.0, 160.0, 178.0])
    {
        assert!((got - want).abs() < 0.006 * want.max(1.0), "{hz:?}");
    }
}

fn compare_table(dir: &std::path::Path, name: &str) -> String {
    let md = dir.join(format!("{name}.md"));
    let out = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .args([
            "compare",
            &model_path("scenarios/pendulum_t1.toml"),
            "--duration",
            "0.05",
            "--halvings",
            "1",
        ])
        .args([
            "--methods",
            "heun,rk4,rk10,dopri5",
            "--tolerances",
            "1e-6",
            "--markdown",
        ])
        .arg(&md)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(&md).unwrap()
}

/// The error columns of a compare table (method, setting, steps, evaluations, errors, ΔE; the
/// wall time dropped).
fn deterministic_columns(markdown: &str) -> Vec<String> {
    markdown
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| method") && !l.starts_with("| ---"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            [1, 2, 3, 4, 6, 7, 8].map(|k| cells[k]).join(" | ")
        })
        .collect()
}

#[test]
fn compare_table_is_reproducible_and_refuses_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let first = compare_table(tmp.path(), "a");
    let second = compare_table(tmp.path(), "b");
    let (a, b) = (
        deterministic_columns(&first),
        deterministic_columns(&second),
    );
    assert_eq!(a.len(), 2 * 3 + 1, "{first}");
    assert_eq!(a, b);
    assert!(
        first.contains("<!-- eomgen compare: pendulum_t1 begin -->")
            && first.contains("reference: rk10")
    );
    // rk4 converges: its error falls when h halves
    let rk4: Vec<f64> = a
        .iter()
        .filter(|r| r.starts_with("rk4"))
        .map(|r| r.split(" | ").nth(4).unwrap().parse().unwrap())
        .collect();
    assert!(rk4[1] < rk4[0] / 4.0, "{rk4:?}");
    // a second run into the same file replaces its section instead of adding one
    let md = tmp.path().join("a.md");
    std::fs::write(&md, format!("# title\n\n{first}\nprose after\n")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .args([
            "compare",
            &model_path("scenarios/pendulum_t1.toml"),
            "--duration",
            "0.05",
            "--halvings",
            "0",
            "--methods",
            "rk4",
            "--markdown",
        ])
        .arg(&md)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = std::fs::read_to_string(&md).unwrap();
    assert_eq!(
        text.matches("eomgen compare: pendulum_t1 begin").count(),
        1,
        "{text}"
    );
    assert!(text.starts_with("# title") && text.ends_with("prose after\n"));

    let refused = |args: &[&str], needle: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_eomgen"))
            .arg("compare")
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let t1 = model_path("scenarios/pendulum_t1.toml");
    refused(
        &[&t1, "--duration", "1", "--steps", "0.3"],
        "does not divide the horizon",
    );
    refused(&[&t1, "--methods", "rk5"], "unknown method");
    refused(&[&t1, "--steps=-1e-3"], "must be a positive number");
    refused(&[&t1, "--steps=0"], "must be a positive number");
    refused(&[&t1, "--tolerances", "2"], "must be in (0, 1)");
    refused(
        &[&model_path("models/pendulum_t1.toml")],
        "needs --duration",
    );
    refused(
        &[
            &model_path("models/pendulum_t1.toml"),
            "--duration",
            "0.1",
            "--initial",
            "b7=1",
        ],
        "b7",
    );
    refused(&[&t1, "--initial", "a1=0.1"], "only for a model input");
}

/// The standard output of `eomgen compare ARGS`, which must succeed.
fn compare_stdout(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .arg("compare")
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn compare_runs_a_model_with_an_initial_state() {
    let text = compare_stdout(&[
        &model_path("models/pendulum_t1.toml"),
        "--duration",
        "0.02",
        "--halvings",
        "0",
        "--initial",
        "a1_deg=10,a2_deg=-10",
        "--methods",
        "rk4",
    ]);
    assert!(
        text.contains("| rk4 |") && text.contains("fastest 178.2 Hz"),
        "{text}"
    );
}

/// For the lead, once generated code exists: holds a backend factory (params → generated
/// backend) to Newton-Euler on every flexible-manipulator model, over `cases` random cases
/// (random parameters, states, base motion) to `max_rel` (1e-11 as for every model), and then
/// along the free-pendulum trajectory: the final states of RK4 runs (h = 1e-4 s) of
/// `scenarios/pendulum_t1.toml` and `pendulum_t3.toml` over `trajectory_time` (0.1 s) agree to
/// `trajectory_tolerance` (rad, rad/s; ~1e-9).
/// `candidate_for(model)` returns the generated factory of that model.
pub fn assert_generated_matches_newton_euler_on_manipulators(
    candidate_for: &mut dyn FnMut(&Model) -> Box<BackendFactory<'static>>,
    cases: usize,
    max_rel: f64,
    trajectory_time: f64,
    trajectory_tolerance: f64,
) {
    for relative in MANIPULATOR_MODELS {
        let model = load(relative);
        let mut candidate = candidate_for(&model);
        let mut reference = newton_euler_factory(&model);
        assert_backends_agree(
            &model,
            ("generated", "newton-euler"),
            &mut *candidate,
            &mut reference,
            cases,
            max_rel,
        );
    }
    for relative in ["scenarios/pendulum_t1.toml", "scenarios/pendulum_t3.toml"] {
        let s = scenario(relative);
        let mut factory = candidate_for(&s.model);
        let generated = factory(&s.model.default_values()).unwrap();
        let step = Candidate::Fixed {
            method: Method::Rk4,
            step: 1e-4,
        };
        let mut generated_run = FreeRun::from_scenario(&s, generated).unwrap();
        let layout = *generated_run.system.layout();
        let a = run_candidate(&mut generated_run, &step, trajectory_time)
            .final_state
            .unwrap();
        let b = run_candidate(
            &mut FreeRun::from_scenario(&s, newton_euler(&s.model)).unwrap(),
            &step,
            trajectory_time,
        )
        .final_state
        .unwrap();
        let d = eomgen_runtime::manipulator::state_error(&a, &b, &layout);
        assert!(
            d[0] <= trajectory_tolerance && d[1] <= trajectory_tolerance,
            "{relative}: generated vs Newton-Euler after {trajectory_time} s: {d:?}"
        );
    }
}

/// The generated segment models (T1, T2, T3) against Newton-Euler: 1000 random cases each, then
/// the free-pendulum trajectories over 0.1 s.
#[test]
fn generated_segment_models_match_newton_euler() {
    let mut generated_for = |model: &Model| -> Box<BackendFactory<'static>> {
        let g = eomgen_generated::find(&model.sha256, eomgen_generated::Mode::Parametric)
            .unwrap_or_else(|| {
                panic!(
                    "{}: no generated code for this file; run `cargo run --release -- generate`",
                    model.source.display()
                )
            });
        let used = model.mechanism_parameters();
        Box::new(move |values: &[f64]| {
            let params: Vec<f64> = used.iter().map(|&i| values[i]).collect();
            (g.construct)(&params)
                .map(|d| d as Box<dyn Dynamics>)
                .map_err(|e| BackendError::Failed(e.into()))
        })
    };
    assert_generated_matches_newton_euler_on_manipulators(
        &mut generated_for,
        1000,
        1e-11,
        0.1,
        1e-9,
    );
}

/// The generated `load_generalized_force` of every manipulator model (parametric with random
/// parameters, fixed at the defaults) against Newton-Euler's recursion started with the loads at
/// the member ends: 1000 random cases each (`q`, base angles, loads), to roundoff.
#[test]
fn generated_end_load_force_matches_newton_euler() {
    for relative in MANIPULATOR_MODELS {
        let model = load(relative);
        assert_eq!(model.load_points.len(), 2, "{relative}: end_m1, end_m2");
        for mode in [
            eomgen_generated::Mode::Parametric,
            eomgen_generated::Mode::Fixed,
        ] {
            let g = eomgen_generated::find(&model.sha256, mode)
                .unwrap_or_else(|| panic!("{relative}: no {mode:?} generated code"));
            let used = model.mechanism_parameters();
            let parametric = mode == eomgen_generated::Mode::Parametric;
            let mut candidate = |values: &[f64]| -> Result<Box<dyn Dynamics>, BackendError> {
                let params: Vec<f64> = if parametric {
                    used.iter().map(|&i| values[i]).collect()
                } else {
                    Vec::new()
                };
                (g.construct)(&params)
                    .map(|d| d as Box<dyn Dynamics>)
                    .map_err(|e| BackendError::Failed(e.into()))
            };
            let mut reference = newton_euler_factory(&model);
            let c = verify::compare_load_generalized_force(
                &model,
                &mut candidate,
                &mut reference,
                1000,
                verify::DEFAULT_SEED,
                parametric,
            )
            .unwrap();
            eprintln!("{relative} {mode:?}: Q max rel {:.2e}", c.max_rel);
            assert!(
                c.max_rel <= 1e-12,
                "{relative} {mode:?}: {:e}\n{}",
                c.max_rel,
                c.worst
            );
        }
    }
}

/// `E − F₁·p₁ − F₂·p₂ − M_y Σ q` at the end of an RK4 run of the T1 arm (no friction, fixed base)
/// under constant end loads: a constant force is the gradient of `−F·p` and a constant moment
/// about G's y (the axis of every joint of T1) that of `−M_y φ`, φ = Σ q the angle of member 2's
/// last segment, so this total is a first integral; its drift falls at RK4's order.
fn loaded_energy_drift(h: f64, t_end: f64) -> f64 {
    let overrides: Vec<eomgen_runtime::scenario::Override> = [
        "end_loads.end_m1.force_x=0.03",
        "end_loads.end_m1.force_z=-0.02",
        "end_loads.end_m2.force_x=-0.05",
        "end_loads.end_m2.force_z=-0.1",
        "end_loads.end_m2.moment_y=0.01",
    ]
    .iter()
    .map(|o| o.parse().unwrap())
    .collect();
    let s =
        Scenario::from_file_with_overrides(model_path("scenarios/pendulum_t1.toml"), &overrides)
            .unwrap_or_else(|e| panic!("{e}"));
    let model = &s.model;
    let mechanism = model.mechanism(&model.default_values()).unwrap();
    let mut ends = EndFrames::new(&mechanism).unwrap();
    let mut run = FreeRun::from_scenario(&s, newton_euler(model)).unwrap();
    let mut work = |q: &[f64]| {
        let mut p = [Vector3::zeros(); 2];
        ends.positions(q, &[0.0; 3], &mut p);
        Vector3::new(0.03, 0.0, -0.02).dot(&p[0])
            + Vector3::new(-0.05, 0.0, -0.1).dot(&p[1])
            + 0.01 * q.iter().sum::<f64>()
    };
    rk4_energy_drift(&mut run, h, t_end, &mut work)
}

#[test]
fn constant_end_loads_conserve_energy_with_their_potential_at_rk4_order() {
    let (t_end, h) = (0.25, 2.5e-4);
    let coarse = loaded_energy_drift(h, t_end);
    let fine = loaded_energy_drift(h / 2.0, t_end);
    eprintln!("loaded drift {coarse:e} J at h = {h}, {fine:e} at h/2");
    // the loads do work of order 1e-3 J over the run; a sign or frame error would leave that
    assert!(coarse < 1e-8, "drift {coarse:e} J");
    assert!(coarse / fine > 8.0, "ratio {}", coarse / fine);
}

/// `eomgen compare` on the controlled, loaded scenario: the comparison runs (joint control and
/// end loads are part of the right-hand side) and RK4 converges at its order (at steps where the
/// control's fast mode, `k_d / J` of the first segment, is resolved).
#[test]
fn compare_runs_a_scenario_with_joint_control_and_end_loads() {
    let text = compare_stdout(&[
        &model_path("scenarios/pendulum_t1_tracking.toml"),
        "--duration",
        "0.05",
        "--steps",
        "2.5e-4,1.25e-4",
        "--methods",
        "rk4",
    ]);
    let errors: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with("| rk4 |"))
        .map(|l| l.split('|').map(str::trim).nth(6).unwrap().parse().unwrap())
        .collect();
    assert_eq!(errors.len(), 2, "{text}");
    // fourth order: 16 per halving (measured 16.4)
    assert!(errors[1] < errors[0] / 8.0, "{errors:?}\n{text}");
    assert!(text.contains("not conserved"), "{text}");
}
