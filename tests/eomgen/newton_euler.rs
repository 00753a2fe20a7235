//! Newton-Euler (`runtime::newton_euler`) against a closed form, and the backend-comparison helper
//! that holds the generated code to Newton-Euler.

use eomgen_runtime::newton_euler::{BodyPose, forward_kinematics};
use eomgen_runtime::verify::{self, BackendError, BackendFactory};
use eomgen_runtime::{BaseMotion, Dynamics, Model, NewtonEuler};
use nalgebra::{DMatrix, DVector};

/// A model file of the repository, from the package root.
pub fn model_path(relative: &str) -> String {
    format!("{}/{relative}", env!("CARGO_MANIFEST_DIR"))
}

pub fn load(relative: &str) -> Model {
    Model::from_file(model_path(relative)).unwrap_or_else(|e| panic!("{e}"))
}

/// A Newton-Euler backend factory for `model` (parameters → backend).
pub fn newton_euler_factory(
    model: &Model,
) -> impl FnMut(&[f64]) -> Result<Box<dyn Dynamics>, BackendError> + '_ {
    move |values: &[f64]| {
        let mechanism = model.mechanism(values)?;
        Ok(Box::new(NewtonEuler::new(mechanism)) as Box<dyn Dynamics>)
    }
}

/// Holds backend `candidate` to backend `reference` on `cases` random cases of `model` (random
/// physical parameters, states and base motion, fixed seed): every output (J, f, K, U) within
/// `max_rel` relative error (`verify::compare_backends` defines it). A failure prints the table and
/// the worst case in full.
///
/// The lead wires the generated code here: `candidate` = params → `eomgen_generated` backend,
/// `reference` = [`newton_euler_factory`], `cases` ≥ 1000, `max_rel` = 1e-11.
pub fn assert_backends_agree(
    model: &Model,
    names: (&str, &str),
    candidate: &mut BackendFactory<'_>,
    reference: &mut BackendFactory<'_>,
    cases: usize,
    max_rel: f64,
) {
    let comparison = verify::compare_backends(
        model,
        names,
        candidate,
        reference,
        cases,
        verify::DEFAULT_SEED,
    )
    .unwrap_or_else(|e| panic!("{}: comparison failed: {e}", model.name));
    assert!(
        comparison.max_rel() <= max_rel,
        "{}: {} vs {} differ beyond {max_rel:e}\n{comparison}{}",
        model.name,
        names.0,
        names.1,
        comparison.worst_case_report()
    );
}

/// Smoke test of the comparison machinery only (not a physics check): two independent instances
/// of Newton-Euler must agree exactly, over 1000 cases on every model.
#[test]
fn smoke_newton_euler_vs_second_newton_euler_instance() {
    for file in [
        "models/gimbal.toml",
        "tests/models/tree_branching.toml",
        "tests/models/double_pendulum.toml",
    ] {
        let model = load(file);
        let mut a = newton_euler_factory(&model);
        let mut b = newton_euler_factory(&model);
        assert_backends_agree(
            &model,
            ("newton-euler", "newton-euler (second instance)"),
            &mut a,
            &mut b,
            1000,
            0.0,
        );
    }
}

/// The comparison must see a wrong backend: Newton-Euler with one mass changed by 1e-6 relative
/// against the true one fails (so the check above cannot pass by construction).
#[test]
fn comparison_detects_a_perturbed_backend() {
    let model = load("models/gimbal.toml");
    let mut reference = newton_euler_factory(&model);
    let mut perturbed = |values: &[f64]| -> Result<Box<dyn Dynamics>, BackendError> {
        let mut mechanism = model.mechanism(values)?;
        mechanism.bodies[2].mass *= 1.0 + 1e-6;
        Ok(Box::new(NewtonEuler::new(mechanism)) as Box<dyn Dynamics>)
    };
    let c = verify::compare_backends(
        &model,
        ("perturbed", "newton-euler"),
        &mut perturbed,
        &mut reference,
        50,
        7,
    )
    .unwrap();
    for (name, s) in verify::OUTPUTS.iter().zip(&c.stats) {
        assert!(
            s.max_rel > 1e-9 && s.max_rel < 1e-5,
            "{name}: {:e}\n{c}",
            s.max_rel
        );
    }
    let report = c.worst_case_report();
    assert!(
        report.contains("params: m1 = ") && report.contains("delta_dot = "),
        "{report}"
    );
}

/// The planar double pendulum of `tests/models/double_pendulum.toml` in closed form.
///
/// Source: Spong, Hutchinson, Vidyasagar, *Robot Modeling and Control* (Wiley, 2006), chapter 7,
/// the two-link planar elbow manipulator (their `d_ij`, Christoffel symbols `c_ijk` with
/// `h = −m2 l1 lc2 sin q2`, and gravity terms `φ_i`, angles from the horizontal). Derived again
/// here in this model's frames:
///
/// Link k points along `u(φ) = (0, cos φ, sin φ)` in G with `φ1 = θ1`, `φ2 = θ1 + θ2` (both joints
/// about x; the body y axes along the links). Centres of mass `r1 = lc1 u(φ1)`,
/// `r2 = l1 u(φ1) + lc2 u(φ2)` (measured from joint 1), angular velocities `φ̇k x̂`. So
/// `|ṙ1|² = lc1² θ̇1²`, `|ṙ2|² = l1² θ̇1² + lc2² (θ̇1 + θ̇2)² + 2 l1 lc2 θ̇1 (θ̇1 + θ̇2) cos θ2` and
/// `K = ½ q̇ᵀ J q̇` with
///   `J11 = m1 lc1² + I1 + m2 (l1² + lc2² + 2 l1 lc2 cos θ2) + I2`,
///   `J12 = J21 = m2 (lc2² + l1 lc2 cos θ2) + I2`, `J22 = m2 lc2² + I2`;
/// `U = g [(m1 lc1 + m2 l1) sin θ1 + m2 lc2 sin(θ1 + θ2)]` (heights from joint 1).
/// With `s = m2 l1 lc2 sin θ2`: `∂K/∂θ2 = −s θ̇1 (θ̇1 + θ̇2)`, `d/dt ∂K/∂θ̇1 |_{q̈=0} = −s (2 θ̇1 θ̇2 + θ̇2²)`,
/// `d/dt ∂K/∂θ̇2 |_{q̈=0} = −s θ̇1 θ̇2`, hence `f = ∂L/∂q − d/dt ∂L/∂q̇`:
///   `f1 = s (2 θ̇1 θ̇2 + θ̇2²) − g [(m1 lc1 + m2 l1) cos θ1 + m2 lc2 cos(θ1 + θ2)]`,
///   `f2 = −s θ̇1² − g m2 lc2 cos(θ1 + θ2)`.
/// (Spong's `τ = D q̈ + C q̇ + φ` is `τ = J q̈ − f`.)
#[test]
fn double_pendulum_matches_closed_form() {
    let model = load("tests/models/double_pendulum.toml");
    let p = |name: &str| model.parameters[model.parameter_index(name).unwrap()].default;
    let (m1, m2, l1, lc1, lc2, i1, i2, g) = (
        p("m1"),
        p("m2"),
        p("l1"),
        p("lc1"),
        p("lc2"),
        p("I1"),
        p("I2"),
        p("g"),
    );
    let mut ne = NewtonEuler::new(model.mechanism(&model.default_values()).unwrap());
    let mut rng = verify::rng(42);
    let (mut j, mut f) = (DMatrix::zeros(2, 2), DVector::zeros(2));
    let mut poses = [BodyPose::default(); 2];
    for case in 0..200 {
        let (q, qd) = verify::random_state(2, &mut rng);
        ne.mass_matrix_and_bias(&q, &qd, &BaseMotion::FIXED, &mut j, &mut f);
        let (c2, s) = (q[1].cos(), m2 * l1 * lc2 * q[1].sin());
        let j11 = m1 * lc1 * lc1 + i1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i2;
        let j12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let j22 = m2 * lc2 * lc2 + i2;
        let f1 = s * (2.0 * qd[0] * qd[1] + qd[1] * qd[1])
            - g * ((m1 * lc1 + m2 * l1) * q[0].cos() + m2 * lc2 * (q[0] + q[1]).cos());
        let f2 = -s * qd[0] * qd[0] - g * m2 * lc2 * (q[0] + q[1]).cos();
        let expected_j = DMatrix::from_row_slice(2, 2, &[j11, j12, j12, j22]);
        let expected_f = DVector::from_vec(vec![f1, f2]);
        let ej = (&j - &expected_j).amax() / expected_j.amax();
        let ef = (&f - &expected_f).amax() / expected_f.amax().max(g * m2 * lc2);
        assert!(
            ej < 1e-12 && ef < 1e-12,
            "case {case}: q = {q:?}, qd = {qd:?}\nJ = {j}expected {expected_j}f = {f}expected {expected_f}"
        );

        let e = ne.energies(&q, &qd, &BaseMotion::FIXED);
        let k = 0.5 * (j11 * qd[0] * qd[0] + 2.0 * j12 * qd[0] * qd[1] + j22 * qd[1] * qd[1]);
        let u = g * ((m1 * lc1 + m2 * l1) * q[0].sin() + m2 * lc2 * (q[0] + q[1]).sin());
        assert!(
            (e.kinetic - k).abs() < 1e-12 * k.max(1e-3),
            "case {case}: K = {} expected {k}",
            e.kinetic
        );
        assert!(
            (e.potential - u).abs() < 1e-12 * (g * (m1 + m2) * (l1 + lc2)),
            "case {case}: U = {} expected {u}",
            e.potential
        );

        // forward kinematics: joint 2 at h0 ẑ + l1 u(θ1), link 2's y axis along u(θ1 + θ2)
        forward_kinematics(ne.mechanism(), &q, &[0.0; 3], &mut poses);
        let h0 = p("h0");
        let joint2 = poses[1].position;
        assert!(
            (joint2 - nalgebra::Vector3::new(0.0, l1 * q[0].cos(), h0 + l1 * q[0].sin())).norm()
                < 1e-15
        );
        let y2 = poses[1].orientation.column(1).into_owned();
        let phi2 = q[0] + q[1];
        assert!((y2 - nalgebra::Vector3::new(0.0, phi2.cos(), phi2.sin())).norm() < 1e-15);
    }
}

/// `eomgen eval` prints exactly what Newton-Euler computes (shortest round-trip numbers parse back
/// to the same f64), with parameters by name and base inputs by the model's angle names.
#[test]
fn eval_command_reproduces_newton_euler_bit_for_bit() {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let model = load("models/gimbal.toml");
    let input = r#"{"q": [0.1, -0.2, 0.3, 1.4], "qd": [1, 2, -3, 4], "base": {"delta": 0.1, "psi": -0.7, "gamma_dot": 0.5, "psi_ddot": -2, "v_a": [1, 2, 3], "a_a": [0, 0.5, 1]}, "params": {"m2": 1.25, "d_d_y": 0.03}}"#;
    let mut child = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .args(["eval", &model_path("models/gimbal.toml")])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(format!("{input}\n\n{input}\n").as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    let got: serde_json::Value = serde_json::from_str(lines[0]).unwrap();

    let mut values = model.default_values();
    values[model.parameter_index("m2").unwrap()] = 1.25;
    values[model.parameter_index("d_d_y").unwrap()] = 0.03;
    let mut ne = NewtonEuler::new(model.mechanism(&values).unwrap());
    let base = BaseMotion {
        angles: [0.1, -0.7, 0.0],
        rates: [0.0, 0.0, 0.5],
        accelerations: [0.0, -2.0, 0.0],
        velocity: [1.0, 2.0, 3.0],
        acceleration: [0.0, 0.5, 1.0],
    };
    let (q, qd) = ([0.1, -0.2, 0.3, 1.4], [1.0, 2.0, -3.0, 4.0]);
    let (mut j, mut f) = (DMatrix::zeros(4, 4), DVector::zeros(4));
    ne.mass_matrix_and_bias(&q, &qd, &base, &mut j, &mut f);
    let e = ne.energies(&q, &qd, &base);
    for r in 0..4 {
        for c in 0..4 {
            assert_eq!(got["J"][r][c].as_f64().unwrap(), j[(r, c)], "J[{r}][{c}]");
        }
        assert_eq!(got["f"][r].as_f64().unwrap(), f[r], "f[{r}]");
    }
    assert_eq!(got["K"].as_f64().unwrap(), e.kinetic);
    assert_eq!(got["U"].as_f64().unwrap(), e.potential);
}

/// Bad input exits 2 with a message naming the line, the field and the value; `check` passes on
/// the gimbal (exit 0) and refuses `--cases 0` (exit 2).
#[test]
fn eval_and_check_exit_codes() {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let eval = |input: &str, extra: &[&str]| {
        let model = if extra.contains(&"ir") {
            "tests/models/double_pendulum.toml"
        } else {
            "models/gimbal.toml"
        };
        let mut child = Command::new(env!("CARGO_BIN_EXE_eomgen"))
            .args(["eval", &model_path(model)])
            .args(extra)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // eval may refuse its arguments and exit before reading stdin: a broken pipe is fine here
        let _ = child.stdin.take().unwrap().write_all(input.as_bytes());
        let out = child.wait_with_output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let ok = r#"{"q": [0, 0, 0, 0], "qd": [0, 0, 0, 0]}"#;
    for (input, extra, expected) in [
        (
            format!("{ok}\n{{\"q\": [0, 0, 0], \"qd\": [0, 0, 0, 0]}}\n"),
            &[][..],
            "stdin line 2: q = [0,0,0]: expected an array of 4 numbers",
        ),
        (
            r#"{"q": [0, 0, 0, 0], "qd": [0, 0, 0, 0], "params": {"nope": 1}}"#.to_string(),
            &[][..],
            "stdin line 1: params.nope = 1: no parameter of that name",
        ),
        (
            r#"{"q": [0, 0, 0, 0], "qd": [0, 0, 0, 0], "base": {"delta_dot": "x"}}"#.to_string(),
            &[][..],
            "base.delta_dot = \"x\": expected a finite number",
        ),
        (
            r#"{"q": [0, 0, 0, 0], "qd": [0, 0, 0, 0], "qdd": 1}"#.to_string(),
            &[][..],
            "stdin line 1: qdd = 1: unknown field (expected one of q, qd, base, params",
        ),
        (
            r#"{"q": [0, 0, 0, 0], "qd": [0, 0, "x", 0]}"#.to_string(),
            &[][..],
            "stdin line 1: qd[2] = \"x\": expected a number",
        ),
        (
            r#"{"qd": [0, 0, 0, 0]}"#.to_string(),
            &[][..],
            "stdin line 1: q = (missing): required field",
        ),
        (
            r#"{"q": [0, 0, 0, 0], "qd": [0, 0, 0, 0], "params": {"m1": 2}}"#.to_string(),
            &["--fixed"][..],
            "--fixed",
        ),
        // a model that has not been generated: no IR for it
        (
            r#"{"q": [0, 0], "qd": [0, 0]}"#.to_string(),
            &["--backend", "ir"][..],
            "not available for this model",
        ),
    ] {
        let (code, stderr) = eval(&input, extra);
        assert_eq!(code, Some(2), "{input}: {stderr}");
        assert!(
            stderr.contains(expected),
            "{input}: expected {expected:?} in {stderr}"
        );
    }
    let check = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_eomgen"))
            .arg("check")
            .args(args)
            .output()
            .unwrap()
    };
    let out = check(&[&model_path("models/gimbal.toml"), "--cases", "20"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    for pair in [
        "generated vs newton-euler",
        "ir vs newton-euler",
        "generated (fixed, default parameters) vs newton-euler",
    ] {
        assert!(stdout.contains(pair), "{pair:?} missing in {stdout}");
    }
    // a model without generated code: Newton-Euler against a second instance of itself
    let out = check(&[
        &model_path("tests/models/double_pendulum.toml"),
        "--cases",
        "20",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains("newton-euler vs newton-euler (second instance)")
            && stdout.contains("generated: not available"),
        "{stdout}"
    );
    assert_eq!(
        check(&[&model_path("models/gimbal.toml"), "--cases", "0"])
            .status
            .code(),
        Some(2)
    );
}
