//! Held-out inputs written only from `docs/model-format.md` and `docs/scenario-format.md`
//! (files in `tests/heldout/`), run through the CLI: closed-form drivetrain results and a set of
//! malformed inputs that must be refused with exit 2, a message naming file, field, value and
//! reason, and no output file.

use super::simulate_support::{Csv, ROOT, run_ok, simulate, stderr};
use std::path::PathBuf;

fn heldout(name: &str) -> String {
    PathBuf::from(ROOT)
        .join("tests/heldout")
        .join(name)
        .to_string_lossy()
        .to_string()
}

fn last(v: &[f64]) -> f64 {
    *v.last().unwrap()
}

/// (a) Open-loop 1 V step on one rotor with a DC motor and viscous friction.
/// At steady state di/dt = 0 and dω/dt = 0: R i = u − k_e ω and k_t i = c ω, so
/// ω_ss = k_t u / (k_t k_e + R c) and i_ss = (u − k_e ω_ss)/R. With k_t = k_e = 0.05, R = 2,
/// c = 1e-4, u = 1: ω_ss = 0.05/0.0027 = 18.5185… rad/s, i_ss = 0.037037… A. The slowest time
/// constant is J/(c + k_t k_e/R) = 1e-5/1.35e-3 = 7.4 ms, so after 0.2 s (27 time constants) the
/// remaining transient is below 1e-11 relative.
#[test]
fn voltage_step_reaches_the_closed_form_speed_and_current() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = run_ok(dir.path(), &heldout("rotor_step.toml"), &[]);
    let (kt, ke, r, c, u) = (0.05, 0.05, 2.0, 1.0e-4, 1.0);
    let omega_ss = kt * u / (kt * ke + r * c);
    let i_ss = (u - ke * omega_ss) / r;
    let omega = last(&csv.col("theta_dot"));
    let i = last(&csv.col("i_M"));
    assert!(
        (omega - omega_ss).abs() < 1e-9 * omega_ss,
        "ω = {omega}, closed form {omega_ss}"
    );
    assert!(
        (i - i_ss).abs() < 1e-9 * i_ss,
        "i = {i}, closed form {i_ss}"
    );
    assert_eq!(last(&csv.col("u_M")), u);
}

/// (b) A stuck rotor (viscous c = 1e-4 and dry friction, no motor) under a disturbance ramp
/// T(t) = s t, s = 0.04 N m/s, with T_max = 0.02 N m. While held, T_as = −T_outros = −s t (ω = 0);
/// breakaway when s t exceeds T_max, at t_b = T_max/s = 0.5 s. After it, with τ = t − t_b and
/// T_as = −T_max while the joint is still in the stuck set, J ω̇ = s τ − c ω, ω(0) = 0, so
/// ω(τ) = (s/c) (τ − (J/c)(1 − e^{−cτ/J})) (≈ s τ²/(2J)); the stuck flag clears when ω reaches
/// ω_min = 1e-3 rad/s, about 7.08e-4 s after t_b; `switching = "located"` places that switch.
#[test]
fn disturbance_ramp_breaks_the_joint_away_at_t_max_over_slope() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, summary) = run_ok(dir.path(), &heldout("rotor_breakaway.toml"), &[]);
    let (s, t_max, j, c, omega_min) = (0.04, 0.02, 1.0e-5, 1.0e-4, 1.0e-3);
    let t_b = t_max / s;
    let (t, w, t_as, stuck) = (
        csv.col("t"),
        csv.col("theta_dot"),
        csv.col("T_as_theta"),
        csv.col("stuck_theta"),
    );
    for k in 0..t.len() {
        if t[k] <= t_b {
            assert_eq!(w[k], 0.0, "moving before breakaway at t = {}", t[k]);
            assert_eq!(stuck[k], 1.0, "not stuck at t = {}", t[k]);
            assert!(
                (t_as[k] + s * t[k]).abs() < 1e-12,
                "T_as = {} at t = {}, expected {}",
                t_as[k],
                t[k],
                -s * t[k]
            );
        } else {
            assert!(w[k] > 0.0, "not moving after breakaway at t = {}", t[k]);
        }
    }
    let log = summary["switch_log"].as_array().unwrap();
    assert_eq!(log.len(), 2, "{log:?}");
    // the breakaway itself, located at t_b (issue 14: every switch kind is logged)
    assert_eq!(log[0]["kind"], "breakaway");
    assert_eq!(log[0]["element"], "theta");
    let t_away = log[0]["t"].as_f64().unwrap();
    assert!(
        (t_away - t_b).abs() < 1e-9,
        "breakaway at {t_away}, closed form {t_b}"
    );
    let log = &log[1..];
    assert_eq!(log[0]["column"], "stuck_theta");
    assert_eq!(log[0]["kind"], "slip");
    // ω(τ) is increasing: bisect ω(τ) = ω_min on [0, 1e-2].
    let omega = |tau: f64| (s / c) * (tau - (j / c) * (1.0 - (-c * tau / j).exp()));
    let (mut lo, mut hi) = (0.0, 1.0e-2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if omega(mid) < omega_min {
            lo = mid
        } else {
            hi = mid
        }
    }
    let t_release = t_b + 0.5 * (lo + hi);
    let t_logged = log[0]["t"].as_f64().unwrap();
    assert!(
        (t_logged - t_release).abs() < 1e-9,
        "stuck flag cleared at {t_logged}, closed form {t_release}"
    );
}

/// (c) Rotor at ω0 = 7 rad/s, load at rest, no motor, gear ratio N = 50, backlash η = 2e-3 rad.
/// While free, T_E = 0, so both bodies keep their rates and θ_d = θ_m/N − θ = ω0 t/N; it reaches
/// η at t = N η/ω0 = 0.0142857… s (off the 1e-5 s step grid), where the contact flag turns to +1.
#[test]
fn backlash_gap_closes_at_n_eta_over_omega0() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, summary) = run_ok(dir.path(), &heldout("geared_contact.toml"), &[]);
    let (n, eta, omega0) = (50.0, 2.0e-3, 7.0);
    let t_contact = n * eta / omega0;
    let log = summary["switch_log"].as_array().unwrap();
    assert_eq!(log.len(), 1, "{log:?}");
    assert_eq!(log[0]["column"], "contact_g");
    assert_eq!(log[0]["to"], 1.0);
    let t_logged = log[0]["t"].as_f64().unwrap();
    assert!(
        (t_logged - t_contact).abs() < 1e-9,
        "contact at {t_logged}, closed form {t_contact}"
    );
    let (t, theta, contact) = (csv.col("t"), csv.col("theta"), csv.col("contact_g"));
    for k in 0..t.len() {
        if t[k] < t_contact {
            assert_eq!(theta[k], 0.0, "load moved before contact at t = {}", t[k]);
            assert_eq!(contact[k], 0.0);
        }
    }
    assert_eq!(last(&contact), 1.0);
    assert!(last(&theta) > 0.0, "load not driven after contact");
}

/// (d) Malformed inputs: (scenario in tests/heldout/bad, file named, field, value, reason).
const BAD: &[(&str, &str, &str, &str, &str)] = &[
    (
        "key_typo",
        "key_typo.toml",
        "durration",
        "0.2",
        "unknown field",
    ),
    (
        "wrong_type",
        "wrong_type.toml",
        "duration",
        "\"0.2\"",
        "expected a number",
    ),
    (
        "unknown_coordinate",
        "unknown_coordinate.toml",
        "initial.thta",
        "1.0",
        "no coordinate",
    ),
    (
        "negative_inductance",
        "files/neg_l.toml",
        "motors[0].inductance",
        "-0.001",
        "must be > 0",
    ),
    (
        "step_above_period",
        "step_above_period.toml",
        "integrator.step",
        "0.0002",
        "must not exceed the control period",
    ),
    (
        "period_not_multiple",
        "period_not_multiple.toml",
        "control.period",
        "0.000015",
        "whole number of integration steps",
    ),
    (
        "missing_model",
        "missing_model.toml",
        "model",
        "\"no_such_model.toml\"",
        "not found",
    ),
    (
        "nan_duration",
        "nan_duration.toml",
        "duration",
        "NaN",
        "finite",
    ),
    (
        "nan_in_model",
        "files/nan_mass.toml",
        "bodies[0].mass",
        "NaN",
        "finite",
    ),
    (
        "table_t_not_increasing",
        "files/bad_t.csv",
        "column t",
        "0.05",
        "strictly increasing",
    ),
    (
        "table_too_short",
        "table_too_short.toml",
        "disturbances.theta.file",
        "\"files/short.csv\"",
        "must cover the whole run",
    ),
    (
        "deg_and_plain",
        "deg_and_plain.toml",
        "initial.theta_deg",
        "5.0",
        "also given as theta",
    ),
    (
        "deg_on_current",
        "deg_on_current.toml",
        "initial.i_M_deg",
        "1.0",
        "no coordinate",
    ),
    (
        "unknown_method",
        "unknown_method.toml",
        "integrator.method",
        "\"rk5\"",
        "must be one of",
    ),
    (
        "pid_unknown_coordinate",
        "pid_unknown_coordinate.toml",
        "control.pid.phi",
        "{...}",
        "no joint coordinate",
    ),
    (
        "step_in_base_motion",
        "step_in_base_motion.toml",
        "base_motion.psi",
        "\"step\"",
        "base motion needs",
    ),
    (
        "override_unknown_motor",
        "override_unknown_motor.toml",
        "drivetrain.motors.X",
        "{...}",
        "no motors entry",
    ),
    (
        "negative_duration",
        "negative_duration.toml",
        "duration",
        "-1",
        "must be > 0",
    ),
    (
        "zero_decimation",
        "zero_decimation.toml",
        "output.decimation",
        "0",
        "whole number >= 1",
    ),
    (
        "unknown_profile_kind",
        "unknown_profile_kind.toml",
        "control.open_loop.M.kind",
        "\"square\"",
        "must be one of",
    ),
    (
        "model_key_typo",
        "files/typo_key.toml",
        "motors[0].torque_constnt",
        "0.05",
        "unknown field",
    ),
    (
        "dry_below_dynamic",
        "files/dry_bad.toml",
        "friction[0].static_max",
        "0.01",
        "must be >= dynamic",
    ),
    (
        "open_loop_unknown_motor",
        "open_loop_unknown_motor.toml",
        "control.open_loop.M2",
        "1.0",
        "no motor of that name",
    ),
];

#[test]
fn malformed_inputs_exit_2_with_file_field_value_reason_and_write_nothing() {
    let mut failures = Vec::new();
    for (case, file, field, value, reason) in BAD {
        let dir = tempfile::tempdir().unwrap();
        let scenario = heldout(&format!("bad/{case}.toml"));
        let o = simulate(dir.path(), &[&scenario, "-o", "run.csv"]);
        let err = stderr(&o);
        let written: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        let file_path = format!("tests/heldout/bad/{file}");
        let field_value = format!("{field} = ");
        let ok = o.status.code() == Some(2)
            && err.contains(&file_path)
            && err.contains(&field_value)
            && err[err.find(&field_value).unwrap_or(0)..].contains(value)
            && err.contains(reason)
            && written.is_empty();
        if !ok {
            failures.push(format!(
                "{case}: status {:?}, written {written:?}, stderr: {err}",
                o.status.code()
            ));
        }
    }
    assert!(BAD.len() >= 15);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A CSV of the held-out step run parses with the documented column order: t, coordinates,
/// rates, currents, held and applied voltages, motor torque.
#[test]
fn csv_columns_follow_the_documented_order() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _) = run_ok(dir.path(), &heldout("rotor_step.toml"), &[]);
    let csv = Csv::read(&dir.path().join("run.csv"));
    assert_eq!(
        csv.names,
        [
            "t",
            "theta",
            "theta_dot",
            "i_M",
            "u_cmd_M",
            "u_M",
            "T_ele_M",
            "saturated_M"
        ]
    );
}

/// A blow-up (forward Euler at h R/L = 20 on the electrical mode: the current multiplies by
/// about −19 per step) exits 1, and the message gives the last state in readable numbers:
/// values of 1e300 print as `1.69e305`-style exponents (as in the CSV), not as 300 digits,
/// and each parses back.
#[test]
fn blow_up_message_prints_the_state_in_exponent_form() {
    let dir = tempfile::tempdir().unwrap();
    let o = simulate(
        dir.path(),
        &[&heldout("rotor_blowup.toml"), "-o", "run.csv", "--no-plot"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    let state = &err[err.find("; state: ").expect("state in message") + 9..];
    let state = state.lines().next().unwrap();
    for part in state.split(", ") {
        let (name, value) = part.split_once(" = ").unwrap_or_else(|| panic!("{part}"));
        assert!(
            value.len() < 30,
            "{name} printed as {} characters: {value}",
            value.len()
        );
        let v: f64 = value
            .parse()
            .unwrap_or_else(|e| panic!("{name} = {value}: {e}"));
        assert!(v.is_finite());
    }
    assert!(dir.path().join("run.partial.csv").exists());
    assert!(!dir.path().join("run.csv").exists());
}

/// Regression: under the thesis policy a step may end beyond the current limit (the modes are
/// held over it); the next mode decision clamps the current to ±i_L and the run continues from
/// there. The CSV records that state: |i| ≤ i_L in every row, here with i_L = 1 A and a step so
/// coarse that every step overshoots.
#[test]
fn no_row_shows_a_current_beyond_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, summary) = run_ok(dir.path(), &heldout("rotor_limited_coarse.toml"), &[]);
    // the start-up check names the broken rule: h = 1e-2 s against L/R = 5e-4 s
    let warnings = summary["step_warnings"].to_string();
    assert!(
        warnings.contains("motor M: electrical time constant L/R = 5.0000e-4 s"),
        "{warnings}"
    );
    let i = csv.col("i_M");
    assert!(
        i.iter().any(|v| v.abs() == 1.0),
        "the run should reach the limit: {i:?}"
    );
    for (t, v) in csv.col("t").iter().zip(&i) {
        assert!(v.abs() <= 1.0, "|i_M| = {} > i_L at t = {t}", v.abs());
    }
}
