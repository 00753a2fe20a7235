//! The linearization (docs/linearize.md): Newton-Euler's complex-step derivatives against central
//! differences; the drivetrain's A, B, C, D against central differences of the full right-hand
//! side in every mode (gap, contact, stuck, slipping, limited); closed forms (a motor alone, a
//! single geared axis); the equilibrium.

use eomgen_runtime::drivetrain::DriveSystem;
use eomgen_runtime::integrate::SwitchingPolicy;
use eomgen_runtime::linearize::frequency::{frequency_response, log_grid};
use eomgen_runtime::linearize::modal::{named_poles, poles, two_inertia_frequency};
use eomgen_runtime::linearize::{LinearModel, Selection, hold_modes, linearize};
use eomgen_runtime::newton_euler::{Workspace, bias, mass_matrix};
use eomgen_runtime::newton_euler_derivatives::NewtonEulerDerivatives;
use eomgen_runtime::{BaseMotion, Model, NewtonEuler, NoTorque, OdeSystem, SwitchedSystem};
use nalgebra::{Complex, DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const GIMBAL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/gimbal.toml");
const MOTOR_ALONE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenarios/models/motor_alone.toml"
);

fn moving_base(rng: &mut ChaCha8Rng, size: f64) -> BaseMotion {
    let mut v = [0.0; 15];
    v.iter_mut()
        .for_each(|x| *x = size * rng.random_range(-1.0..1.0));
    BaseMotion::from_array(&v)
}

/// Largest `|a − b|` relative to the largest entry of `b` (or 1).
fn relative_difference(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let scale = b.amax().max(1.0);
    (a - b).amax() / scale
}

/// Central differences of `f` (a vector function of `z`) at `z`, step `h (1 + |z_k|)`.
fn central(z: &[f64], rows: usize, h: f64, mut f: impl FnMut(&[f64]) -> Vec<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(rows, z.len());
    for k in 0..z.len() {
        let step = h * (1.0 + z[k].abs());
        let (mut plus, mut minus) = (z.to_vec(), z.to_vec());
        plus[k] += step;
        minus[k] -= step;
        let (fp, fm) = (f(&plus), f(&minus));
        for r in 0..rows {
            out[(r, k)] = (fp[r] - fm[r]) / (2.0 * step);
        }
    }
    out
}

#[test]
fn complex_step_derivatives_of_newton_euler_match_central_differences() {
    let model = Model::from_file(GIMBAL).unwrap();
    let mechanism = model.mechanism(&model.default_values()).unwrap();
    let mut derivatives = NewtonEulerDerivatives::new(mechanism.clone());
    let mut ws = Workspace::new(&mechanism);
    let n = model.dof();
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    for _ in 0..5 {
        let q: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
        let a: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
        let base = moving_base(&mut rng, 0.5);
        let mut f_of = |q: &[f64], qd: &[f64], base: &BaseMotion| {
            let mut f = DVector::zeros(n);
            bias(&mechanism, &mut ws, q, qd, base, &mut f);
            f.as_slice().to_vec()
        };
        let exact = derivatives.bias_jacobian(&q, &qd, &base);
        let by_q = central(&q, n, 1e-6, |z| f_of(z, &qd, &base));
        let by_qd = central(&qd, n, 1e-6, |z| f_of(&q, z, &base));
        let b0 = base.to_array();
        let by_base = central(&b0, n, 1e-6, |z| {
            f_of(&q, &qd, &BaseMotion::from_array(z.try_into().unwrap()))
        });
        assert!(relative_difference(&exact.q, &by_q) < 1e-7, "∂f/∂q");
        assert!(relative_difference(&exact.qd, &by_qd) < 1e-7, "∂f/∂q̇");
        assert!(
            relative_difference(&exact.base, &by_base) < 1e-7,
            "∂f/∂base"
        );
        let jac = derivatives.mass_matrix_product_jacobian(&q, &a);
        let mut ws2 = Workspace::new(&mechanism);
        let by_q = central(&q, n, 1e-6, |z| {
            let mut j = DMatrix::zeros(n, n);
            mass_matrix(&mechanism, &mut ws2, z, &mut j);
            (j * DVector::from_column_slice(&a)).as_slice().to_vec()
        });
        assert!(relative_difference(&jac, &by_q) < 1e-7, "∂(J a)/∂q");
    }
}

/// A drive system on Newton-Euler of `model`, base held at `base`.
fn drive_system(model: &Model, base: BaseMotion) -> DriveSystem<NewtonEuler> {
    let values = model.default_values();
    let mechanism = model.mechanism(&values).unwrap();
    DriveSystem::from_model(
        model,
        &values,
        NewtonEuler::new(mechanism),
        Box::new(base),
        Box::new(NoTorque),
    )
    .unwrap()
}

fn derivatives_of(model: &Model) -> NewtonEulerDerivatives {
    NewtonEulerDerivatives::new(model.mechanism(&model.default_values()).unwrap())
}

fn base_angles(model: &Model) -> [String; 3] {
    model.base.angles.clone()
}

/// Every output column of the drivetrain a linear model can give.
fn drivetrain_outputs(system: &DriveSystem<NewtonEuler>) -> Vec<String> {
    eomgen_runtime::linearize::output_names(system)
}

/// Checks A, B (every input), C, D (every output) of `system` at `(0, x)` with voltages `u`
/// against central differences of the right-hand side and of the output row, modes held.
fn check_against_central_differences(
    model: &Model,
    base: BaseMotion,
    x: &[f64],
    u: &[f64],
    policy: SwitchingPolicy,
    expect_modes: &[&str],
) -> LinearModel {
    let mut system = drive_system(model, base);
    system.set_voltages(u);
    let mut x = x.to_vec();
    hold_modes(&mut system, policy, 0.0, &mut x);
    let n = system.dof();
    let m = u.len();
    let mut inputs: Vec<String> = model
        .motors
        .iter()
        .map(|m| format!("u_{}", m.name))
        .collect();
    inputs.extend(eomgen_runtime::linearize::base_input_names(&base_angles(
        model,
    )));
    let selection = Selection {
        inputs: inputs.clone(),
        outputs: drivetrain_outputs(&system),
    };
    let mut derivatives = derivatives_of(model);
    let lin = linearize(
        &mut system,
        &mut derivatives,
        &base_angles(model),
        0.0,
        &x,
        &selection,
    )
    .unwrap();
    let modes: Vec<String> = lin
        .operating_point
        .modes
        .iter()
        .map(|(e, m)| format!("{e}: {m}"))
        .collect();
    for want in expect_modes {
        assert!(
            modes.iter().any(|m| m == want),
            "mode {want:?} not among {modes:?}"
        );
    }
    let size = x.len();
    let outputs = lin.output_names.clone();
    let row_of = |s: &mut DriveSystem<NewtonEuler>, x: &[f64]| -> Vec<f64> {
        let mut all = vec![0.0; s.output_names().len()];
        s.write_outputs(0.0, x, &mut all).unwrap();
        let names = s.output_names();
        let mut row: Vec<f64> = x[..2 * n].to_vec();
        row.extend(
            names
                .iter()
                .zip(&all)
                .filter(|(o, _)| !o.starts_with("u_cmd_"))
                .map(|(_, v)| *v),
        );
        row
    };
    // A and C: the state
    let a_fd = central(&x, size, 1e-7, |z| {
        let mut dx = vec![0.0; size];
        system.derivative(0.0, z, &mut dx).unwrap();
        dx
    });
    let c_fd = central(&x, outputs.len(), 1e-7, |z| row_of(&mut system, z));
    // B and D: the voltages, then the base inputs
    let mut z0 = u.to_vec();
    z0.extend(base.to_array());
    let evaluate = |s: &mut DriveSystem<NewtonEuler>, z: &[f64]| {
        s.set_voltages(&z[..m]);
        s.set_base_motion_source(Box::new(BaseMotion::from_array(
            &z[m..].try_into().unwrap(),
        )));
        let mut dx = vec![0.0; size];
        s.derivative(0.0, &x, &mut dx).unwrap();
        dx.extend(row_of(s, &x));
        dx
    };
    let bd_fd = central(&z0, size + outputs.len(), 1e-7, |z| {
        evaluate(&mut system, z)
    });
    let b_fd = bd_fd.rows(0, size).clone_owned();
    let d_fd = bd_fd.rows(size, outputs.len()).clone_owned();
    for (what, exact, fd) in [
        ("A", &lin.a, &a_fd),
        ("B", &lin.b, &b_fd),
        ("C", &lin.c, &c_fd),
        ("D", &lin.d, &d_fd),
    ] {
        for r in 0..exact.nrows() {
            let scale = exact.row(r).amax().max(fd.row(r).amax()).max(1e-3);
            for k in 0..exact.ncols() {
                let e = (exact[(r, k)] - fd[(r, k)]).abs() / scale;
                assert!(
                    e < 1e-5,
                    "{what}[{r}, {k}]: exact {} vs central difference {} (rows {:?}; modes {modes:?})",
                    exact[(r, k)],
                    fd[(r, k)],
                    if what == "A" || what == "B" {
                        lin.state_names.get(r)
                    } else {
                        outputs.get(r)
                    }
                );
            }
        }
    }
    lin
}

/// The gimbal state `[α, α_m, β, β_m, rates, i_R1, i_R2, θ_b1, θ_b2]`.
fn gimbal_state(q: [f64; 4], qd: [f64; 4], i: [f64; 2], theta_b: [f64; 2]) -> Vec<f64> {
    let mut x = q.to_vec();
    x.extend(qd);
    x.extend(i);
    x.extend(theta_b);
    x
}

#[test]
fn gimbal_slipping_in_the_gap_on_a_moving_base() {
    let model = Model::from_file(GIMBAL).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let base = moving_base(&mut rng, 0.3);
    // rotors slipping (|ω| > ω_min = 0.05), gears in the gap (|θ_b| < η = 5e-4)
    let x = gimbal_state(
        [0.3, 12.0, -0.2, -8.0],
        [0.4, 20.0, -0.3, -15.0],
        [0.5, -0.3],
        [1e-4, -2e-4],
    );
    check_against_central_differences(
        &model,
        base,
        &x,
        &[3.0, -2.0],
        SwitchingPolicy::located(),
        &[
            "gear gear1: in the gap",
            "joint alpha_m: slipping",
            "motor R1: limiter off",
        ],
    );
}

#[test]
fn gimbal_in_contact_with_both_rotors_stuck() {
    let model = Model::from_file(GIMBAL).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let base = moving_base(&mut rng, 0.02);
    let eta = 5e-4;
    // θ_d = α_m/40 − α just above η on gear1 (pushing at +η), below −η on gear2 (pushing at
    // −η); small currents and a slow base keep T_outros within T_max (held). Thesis policy:
    // θ_b a step's overshoot beyond ±η, the modes read from the state.
    let x = gimbal_state(
        [
            0.1,
            40.0 * (0.1 + eta + 1e-5),
            0.05,
            40.0 * (0.05 - eta - 1e-5),
        ],
        [0.0, 0.02, 0.0, 0.01],
        [0.01, -0.01],
        [eta + 1e-6, -eta - 1e-6],
    );
    check_against_central_differences(
        &model,
        base,
        &x,
        &[0.1, 0.0],
        SwitchingPolicy::Thesis,
        &[
            "gear gear1: in contact at +eta",
            "gear gear2: in contact at -eta",
            "joint alpha_m: stuck, held",
            "joint beta_m: stuck, held",
        ],
    );
}

#[test]
fn gimbal_with_a_limited_current_and_one_rotor_stuck() {
    let model = Model::from_file(GIMBAL).unwrap();
    let base = BaseMotion::FIXED;
    // i_R1 a step's overshoot beyond i_L = 2.5 A with 20 V: (u − k ω)/R ≈ 10 A > i_L,
    // limited (thesis policy: read from the state); β_m stuck
    let x = gimbal_state(
        [0.0, 0.0, 0.2, 40.0 * 0.2],
        [0.1, 4.0, 0.0, 0.01],
        [2.5001, 0.001],
        [0.0, 0.0],
    );
    let lin = check_against_central_differences(
        &model,
        base,
        &x,
        &[20.0, 0.0],
        SwitchingPolicy::Thesis,
        &["motor R1: limited at +i_L", "joint beta_m: stuck, held"],
    );
    // a saturated current's row of A is zero, and its motor's voltage column of B too
    let i = lin.state_names.iter().position(|s| s == "i_R1").unwrap();
    assert!(lin.a.row(i).iter().all(|&v| v == 0.0));
    assert!(lin.b.column(0).iter().all(|&v| v == 0.0));
}

#[test]
fn a_motor_alone_has_the_closed_form_poles() {
    let model = Model::from_file(MOTOR_ALONE).unwrap();
    let mut system = drive_system(&model, BaseMotion::FIXED);
    let mut x = system.initial_state(&[0.3], &[10.0]);
    x[2] = 0.5;
    hold_modes(&mut system, SwitchingPolicy::Thesis, 0.0, &mut x);
    let mut derivatives = derivatives_of(&model);
    let lin = linearize(
        &mut system,
        &mut derivatives,
        &base_angles(&model),
        0.0,
        &x,
        &Selection::default(),
    )
    .unwrap();
    let (j, c, r, l, k) = (2.0e-5, 1.0e-5, 2.0, 1.0e-3, 0.04);
    let a = DMatrix::from_row_slice(
        3,
        3,
        &[0.0, 1.0, 0.0, 0.0, -c / j, k / j, 0.0, -k / l, -r / l],
    );
    assert!(relative_difference(&lin.a, &a) < 1e-12, "A = {}", lin.a);
    let b = DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0 / l]);
    assert!(relative_difference(&lin.b, &b) < 1e-12);
    // poles: 0 and the roots of s² + (c/J + R/L) s + (cR + k²)/(JL)
    let (p, q) = (c / j + r / l, (c * r + k * k) / (j * l));
    let disc = (p * p - 4.0 * q).sqrt();
    let expected = [0.0, (-p + disc) / 2.0, (-p - disc) / 2.0];
    let found = poles(&lin.a);
    for (pole, want) in found.iter().zip(expected) {
        assert!(
            (pole.value - Complex::new(want, 0.0)).norm() <= 1e-9 * want.abs().max(1.0),
            "pole {} vs {want}",
            pole.value
        );
    }
    let named = named_poles(&lin, system.drivetrain(), &found);
    assert_eq!(named[0].name, "electrical pole of motor M");
    assert!((found[named[0].pole].value.re - expected[2]).abs() < 1e-9 * expected[2].abs());
}

/// A single geared axis: motor on a rotor, gear (no gap or in contact), load; no friction.
fn geared_axis(backlash: f64, damping: f64, back_emf: f64) -> Model {
    let text = format!(
        r#"
name = "geared_axis"
[base]
[[bodies]]
name = "rotor"
parent = "base"
mass = 0.1
com = [0, 0, 0]
inertia = {{ xx = 1.2e-5, yy = 1.2e-5, zz = 2.0e-5 }}
joint = {{ coordinate = "theta_m", axis = "z" }}
[[bodies]]
name = "load"
parent = "base"
mass = 1.0
com = [0, 0, 0]
inertia = {{ xx = 2.0e-3, yy = 2.0e-3, zz = 4.0e-3 }}
joint = {{ coordinate = "theta", axis = "z" }}
[[motors]]
name = "M"
joint = "theta_m"
resistance = 2.0
inductance = 1.0e-3
torque_constant = 0.04
back_emf_constant = {back_emf}
[[gears]]
name = "g"
rotor = "theta_m"
load = "theta"
ratio = 20.0
stiffness = 2.0
damping = {damping}
backlash = {backlash}
"#
    );
    Model::from_toml_str(&text, "geared_axis.toml").unwrap()
}

/// The closed-form state-space of the geared axis, state `[θ_m, θ, θ̇_m, θ̇, i, θ_b]`.
fn geared_axis_closed_form(damping: f64, back_emf: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (jr, jl, n, ks, cs) = (2.0e-5, 4.0e-3, 20.0, 2.0, damping);
    let (r, l, kt, ke) = (2.0, 1.0e-3, 0.04, back_emf);
    // T_E = ks (θ_m/N − θ − θ_b) + cs (θ̇_m/N − θ̇)
    let te = [ks / n, -ks, cs / n, -cs, 0.0, -ks];
    let mut a = DMatrix::zeros(6, 6);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for k in 0..6 {
        a[(2, k)] = -te[k] / (n * jr);
        a[(3, k)] = te[k] / jl;
    }
    a[(2, 4)] += kt / jr;
    a[(4, 2)] = -ke / l;
    a[(4, 4)] = -r / l;
    let mut b = DMatrix::zeros(6, 1);
    b[(4, 0)] = 1.0 / l;
    (a, b)
}

/// `θ(s)/u(s)` of the geared axis in closed form (docs/linearize.md, "Verification").
fn geared_axis_transfer(s: Complex<f64>, damping: f64, back_emf: f64) -> Complex<f64> {
    let (jr, jl, n, ks, cs) = (2.0e-5, 4.0e-3, 20.0, 2.0, damping);
    let (r, l, kt, ke) = (2.0, 1.0e-3, 0.04, back_emf);
    let k = Complex::new(ks, 0.0) + s * cs;
    let p = s * s * jl + k;
    let den = (s * s * (n * jr) * p + s * s * (jl / n) * k) * (s * l + r) + s * (kt * ke * n) * p;
    k * kt / den
}

fn linearize_geared_axis(backlash: f64, damping: f64, back_emf: f64) -> (LinearModel, Model) {
    let model = geared_axis(backlash, damping, back_emf);
    let mut system = drive_system(&model, BaseMotion::FIXED);
    // in contact at +η and pushing: θ_d = θ_m/N − θ above η
    let q = [20.0 * (0.1 + backlash + 1e-3), 0.1];
    let mut x = system.initial_state(&q, &[2.0, 0.1]);
    x[4] = 0.2;
    hold_modes(&mut system, SwitchingPolicy::located(), 0.0, &mut x);
    let mut derivatives = derivatives_of(&model);
    let selection = Selection {
        inputs: vec!["u_M".into()],
        outputs: vec!["theta".into()],
    };
    let lin = linearize(
        &mut system,
        &mut derivatives,
        &base_angles(&model),
        0.0,
        &x,
        &selection,
    )
    .unwrap();
    (lin, model)
}

#[test]
fn a_single_geared_axis_matches_its_closed_form() {
    for backlash in [0.0, 1e-3] {
        let (lin, _) = linearize_geared_axis(backlash, 0.005, 0.04);
        let (a, b) = geared_axis_closed_form(0.005, 0.04);
        assert!(
            relative_difference(&lin.a, &a) < 1e-12,
            "η = {backlash}: A = {}",
            lin.a
        );
        assert!(relative_difference(&lin.b, &b) < 1e-12);
        let mut c = DMatrix::zeros(1, 6);
        c[(0, 1)] = 1.0;
        assert_eq!(lin.c, c);
        assert_eq!(lin.d, DMatrix::zeros(1, 1));
        let grid = log_grid(1.0, 1e5, 200);
        let response = frequency_response(&lin, &grid).unwrap();
        for (w, g) in grid.iter().zip(&response.response) {
            let want = geared_axis_transfer(Complex::new(0.0, *w), 0.005, 0.04);
            assert!(
                (g[(0, 0)] - want).norm() <= 1e-9 * want.norm(),
                "ω = {w}: {} vs {want}",
                g[(0, 0)]
            );
        }
    }
}

#[test]
fn the_gear_resonance_is_at_the_two_inertia_frequency() {
    // no gear damping, no back-EMF: the resonance is undamped at √(k_s (1/(N² J_r) + 1/J_l))
    // and the electrical pole is −R/L exactly
    let (lin, model) = linearize_geared_axis(0.0, 0.0, 0.0);
    let found = poles(&lin.a);
    let named = named_poles(
        &lin,
        &model.drivetrain(&model.default_values()).unwrap(),
        &found,
    );
    let omega = (2.0_f64 * (1.0 / (400.0 * 2.0e-5) + 1.0 / 4.0e-3)).sqrt();
    let resonance = named
        .iter()
        .find(|p| p.name == "resonance of gear g")
        .unwrap();
    let value = found[resonance.pole].value;
    assert!(
        (value.im - omega).abs() < 1e-9 * omega,
        "{value} vs {omega}"
    );
    assert!(value.re.abs() < 1e-9 * omega);
    let electrical = named
        .iter()
        .find(|p| p.name == "electrical pole of motor M")
        .unwrap();
    assert!((found[electrical.pole].value.re + 2000.0).abs() < 1e-9 * 2000.0);
    let mass = DMatrix::from_diagonal(&DVector::from_vec(vec![2.0e-5, 4.0e-3]));
    let estimate =
        two_inertia_frequency(&model.drivetrain(&model.default_values()).unwrap(), &mass);
    assert!((estimate[0] - omega).abs() < 1e-12 * omega);
}

#[test]
fn an_equilibrium_under_a_constant_voltage_balances_the_spring() {
    use eomgen_runtime::linearize::equilibrium::find_equilibrium;
    let mut text = std::fs::read_to_string(MOTOR_ALONE).unwrap();
    text.push_str("\n[[springs]]\njoint = \"theta\"\nstiffness = 0.5\nrest = 0.1\n");
    let model = Model::from_toml_str(&text, "motor_spring.toml").unwrap();
    let mut system = drive_system(&model, BaseMotion::FIXED);
    system.set_voltages(&[1.0]);
    let start = system.initial_state(&[0.0], &[0.0]);
    let mut derivatives = derivatives_of(&model);
    let eq = find_equilibrium(
        &mut system,
        &mut derivatives,
        SwitchingPolicy::Thesis,
        0.0,
        &start,
    )
    .unwrap();
    // i = u/R = 0.5 A; k_t i = k (θ − rest) → θ = 0.1 + 0.04·0.5/0.5 = 0.14
    assert!((eq.state[2] - 0.5).abs() < 1e-12, "{:?}", eq.state);
    assert!((eq.state[0] - 0.14).abs() < 1e-12, "{:?}", eq.state);
    assert!(
        eq.iterations <= 3,
        "a linear problem: {} iterations",
        eq.iterations
    );
}

#[test]
fn unknown_names_are_refused_with_the_available_ones() {
    let model = Model::from_file(MOTOR_ALONE).unwrap();
    let mut system = drive_system(&model, BaseMotion::FIXED);
    let mut x = system.initial_state(&[0.0], &[0.0]);
    hold_modes(&mut system, SwitchingPolicy::Thesis, 0.0, &mut x);
    let mut derivatives = derivatives_of(&model);
    let angles = base_angles(&model);
    let mut try_with = |inputs: &[&str], outputs: &[&str]| {
        let selection = Selection {
            inputs: inputs.iter().map(|s| s.to_string()).collect(),
            outputs: outputs.iter().map(|s| s.to_string()).collect(),
        };
        linearize(&mut system, &mut derivatives, &angles, 0.0, &x, &selection)
            .unwrap_err()
            .to_string()
    };
    let e = try_with(&["u_X"], &[]);
    assert!(
        e.contains("\"u_X\"") && e.contains("u_M, T_ext_theta"),
        "{e}"
    );
    let e = try_with(&[], &["omega"]);
    assert!(e.contains("\"omega\"") && e.contains("theta_dot"), "{e}");
    let e = try_with(&[], &["u_cmd_M"]);
    assert!(e.contains("open-loop"), "{e}");
}

const PENDULUM_T3: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/pendulum_t3.toml");

#[test]
fn end_frame_jacobians_match_central_differences() {
    use eomgen_runtime::manipulator::end_frames::EndFrames;
    let model = Model::from_file(PENDULUM_T3).unwrap();
    let mechanism = model.mechanism(&model.default_values()).unwrap();
    let frames = EndFrames::new(&mechanism).unwrap();
    let n = model.dof();
    let rows = frames.column_count();
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let columns = |q: &[f64], angles: &[f64; 3]| {
        let mut f = EndFrames::new(&mechanism).unwrap();
        let mut row = vec![0.0; rows];
        f.write_columns(q, angles, &mut row);
        row
    };
    for _ in 0..5 {
        let q: Vec<f64> = (0..n).map(|_| rng.random_range(-0.5..0.5)).collect();
        let angles: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let (by_q, by_angles) = frames.jacobian(&q, &angles);
        let fd_q = central(&q, rows, 1e-6, |z| columns(z, &angles));
        let fd_angles = central(&angles, rows, 1e-6, |z| columns(&q, z.try_into().unwrap()));
        // T3 leaves the x-z plane: every column of y is exercised too
        assert!(by_q.rows(1, 1).amax() > 1e-3, "{by_q}");
        assert!(relative_difference(&by_q, &fd_q) < 1e-8, "∂p_end/∂q");
        assert!(
            relative_difference(&by_angles, &fd_angles) < 1e-8,
            "∂p_end/∂(base angles)"
        );
    }
}

#[test]
fn end_frame_outputs_are_rows_of_c_and_d() {
    use eomgen_runtime::manipulator::end_frames::EndFrames;
    let model = Model::from_file(PENDULUM_T3).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let mut v = [0.0; 15];
    v[..3]
        .iter_mut()
        .for_each(|a| *a = rng.random_range(-0.3..0.3));
    let base = BaseMotion::from_array(&v);
    let mut system = drive_system(&model, base);
    let n = system.dof();
    let q: Vec<f64> = (0..n).map(|_| rng.random_range(-0.3..0.3)).collect();
    let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut x = system.initial_state(&q, &qd);
    hold_modes(&mut system, SwitchingPolicy::Thesis, 0.0, &mut x);
    let mut derivatives = derivatives_of(&model);
    let mechanism = model.mechanism(&model.default_values()).unwrap();
    let mut frames = EndFrames::new(&mechanism).unwrap();
    let names = frames.column_names();
    let angles = base_angles(&model);
    let selection = Selection {
        inputs: angles.to_vec(),
        outputs: names.clone(),
    };
    let lin = linearize(&mut system, &mut derivatives, &angles, 0.0, &x, &selection).unwrap();
    assert_eq!(lin.output_names, names);
    let rows = names.len();
    let fd_c = central(&x, rows, 1e-6, |z| {
        let mut row = vec![0.0; rows];
        frames.write_columns(&z[..n], &base.angles, &mut row);
        row
    });
    assert!(relative_difference(&lin.c, &fd_c) < 1e-8, "C: {}", lin.c);
    // the rates, currents and backlash angles do not move the end frames
    assert!(lin.c.columns(n, x.len() - n).iter().all(|&c| c == 0.0));
    let fd_d = central(&base.angles, rows, 1e-6, |z| {
        let mut row = vec![0.0; rows];
        frames.write_columns(&x[..n], z.try_into().unwrap(), &mut row);
        row
    });
    assert!(relative_difference(&lin.d, &fd_d) < 1e-8, "D: {}", lin.d);
    // an unknown member is refused with the columns that exist
    let selection = Selection {
        inputs: Vec::new(),
        outputs: vec!["x_end_m9".into()],
    };
    let e = linearize(&mut system, &mut derivatives, &angles, 0.0, &x, &selection)
        .unwrap_err()
        .to_string();
    assert!(e.contains("\"x_end_m9\"") && e.contains("z_end_m2"), "{e}");
}

/// One RK4 step of `f` from `x` over `h`.
fn rk4_step(x: &mut [f64], h: f64, mut f: impl FnMut(&[f64], &mut [f64])) {
    let n = x.len();
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut y = vec![0.0; n];
    f(x, &mut k1);
    (0..n).for_each(|i| y[i] = x[i] + 0.5 * h * k1[i]);
    f(&y, &mut k2);
    (0..n).for_each(|i| y[i] = x[i] + 0.5 * h * k2[i]);
    f(&y, &mut k3);
    (0..n).for_each(|i| y[i] = x[i] + h * k3[i]);
    f(&y, &mut k4);
    (0..n).for_each(|i| x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
}

/// The largest difference over the load angles between the nonlinear response to a voltage
/// step `amplitude · [1, 1]` V from `x0` and the linear model's, both integrated by the same RK4.
fn step_response_error(
    system: &mut DriveSystem<NewtonEuler>,
    lin: &LinearModel,
    x0: &[f64],
    amplitude: f64,
) -> f64 {
    let (h, steps) = (1e-5, 20_000);
    let loads = [0usize, 2];
    system.set_voltages(&[amplitude, amplitude]);
    let mut x = x0.to_vec();
    let mut dx = vec![0.0; x.len()];
    let u = DVector::from_element(2, amplitude);
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        rk4_step(&mut x, h, |y, d| system.derivative(0.0, y, d).unwrap());
        rk4_step(&mut dx, h, |y, d| {
            let rate = &lin.a * DVector::from_column_slice(y) + &lin.b * &u;
            d.copy_from_slice(rate.as_slice());
        });
        for &j in &loads {
            worst = worst.max((x[j] - x0[j] - dx[j]).abs());
        }
    }
    // the run stayed in the operating point's mode set
    let mut end = x.clone();
    assert_eq!(system.update_modes(0.0, &mut end).switches, 0);
    worst
}

#[test]
fn the_gimbals_step_response_matches_the_nonlinear_one_to_second_order() {
    use eomgen_runtime::Scenario;
    use eomgen_runtime::linearize::equilibrium::find_equilibrium;
    use eomgen_runtime::scenario::Override;
    // the full gimbal on a fixed base, hanging at its equilibrium; without the backlash and
    // the rotors' dry friction, whose gap and stiction any step from rest would cross
    let overrides: Vec<Override> = [
        "model.gears.gear1.backlash=0",
        "model.gears.gear2.backlash=0",
        "model.friction.alpha_m.static_max=0",
        "model.friction.alpha_m.dynamic=0",
        "model.friction.beta_m.static_max=0",
        "model.friction.beta_m.dynamic=0",
    ]
    .iter()
    .map(|s| s.parse().unwrap())
    .collect();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/gimbal_step.toml");
    let scenario = Scenario::from_file_with_overrides(path, &overrides).unwrap();
    let model = &scenario.model;
    let mut system = drive_system(model, BaseMotion::FIXED);
    system.set_voltages(&[0.0, 0.0]);
    let start = system.initial_state(&[0.0; 4], &[0.0; 4]);
    let mut derivatives = derivatives_of(model);
    let eq = find_equilibrium(
        &mut system,
        &mut derivatives,
        SwitchingPolicy::located(),
        0.0,
        &start,
    )
    .unwrap();
    let selection = Selection {
        inputs: vec!["u_R1".into(), "u_R2".into()],
        outputs: Vec::new(),
    };
    let lin = linearize(
        &mut system,
        &mut derivatives,
        &base_angles(model),
        0.0,
        &eq.state,
        &selection,
    )
    .unwrap();
    // hanging (β ≈ −1.14 rad): the stable equilibrium, every pole in the closed left half-plane
    assert!(eq.state[2] < -1.0 && eq.state[2] > -1.3, "{:?}", eq.state);
    assert!(poles(&lin.a).iter().all(|p| p.value.re < 1e-9));
    check_against_central_differences(
        model,
        BaseMotion::FIXED,
        &eq.state,
        &[0.0, 0.0],
        SwitchingPolicy::located(),
        &["gear gear1: no gap (spring-damper)"],
    );
    // errors measured: 0.4 V 2.3e-4, 0.2 V 9.1e-5, 0.1 V 2.7e-5, … 0.0125 V 4.7e-7 rad: ratios
    // 2.6, 3.4, 3.7, 3.9, 3.9 → 4 as the amplitude shrinks (the third-order terms fade)
    let large = step_response_error(&mut system, &lin, &eq.state, 0.02);
    let small = step_response_error(&mut system, &lin, &eq.state, 0.01);
    let ratio = large / small;
    assert!(
        (3.8..4.2).contains(&ratio),
        "errors {large:e} and {small:e}: ratio {ratio}, not second order"
    );
}
