//! `eomgen simulate` through the command line: the shipped scenarios, determinism, and closed-form
//! drivetrain cases with model and scenario files written here.

use crate::simulate_support::*;

// ---------------------------------------------------------------------------------------------
// shipped scenarios

/// Runs a shipped scenario for `duration` s into a temporary folder; checks exit 0, a complete
/// summary, finite numbers, and the columns every run has.
fn shipped(name: &str, duration: &str) -> (Csv, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let scenario = format!("{ROOT}/scenarios/{name}.toml");
    let (csv, s) = run_ok(
        dir.path(),
        &scenario,
        &["--duration", duration, "--backend", "newton-euler"],
    );
    assert_eq!(s["completed"], true);
    assert!(csv.rows.len() >= 2 && csv.names[0] == "t");
    assert!(
        csv.rows.iter().flatten().all(|v| v.is_finite()),
        "{name}: non-finite value in the CSV"
    );
    let t = csv.col("t");
    let d: f64 = duration.parse().unwrap();
    assert!(
        (t[t.len() - 1] - d).abs() < 1e-9,
        "{name}: last row at t = {}",
        t[t.len() - 1]
    );
    (csv, s)
}

#[test]
fn default_scenario_holds_the_line_of_sight() {
    let (csv, s) = shipped("gimbal_ship_los", "1.0");
    for c in [
        "alpha",
        "alpha_dot",
        "beta_m_dot",
        "i_R1",
        "theta_b_gear2",
        "u_R1",
        "T_ele_R2",
        "T_E_gear1",
        "T_as_alpha_m",
        "stuck_beta_m",
        "saturated_R1",
        "contact_gear1",
        "ref_alpha",
        "ref_beta",
    ] {
        csv.col(c);
    }
    // the gains are tuned for a tracking error well below 1 mrad (0.057 deg)
    for axis in s["tracking"].as_array().unwrap() {
        let rms = axis["rms_rad"].as_f64().unwrap();
        assert!(rms < 1e-3, "{}: tracking RMS {rms} rad", axis["axis"]);
    }
    assert_eq!(s["tracking"].as_array().unwrap().len(), 2);
}

#[test]
fn other_shipped_scenarios_run() {
    let (_, s) = shipped("gimbal_step", "0.3");
    // the 10 deg step of alpha at t = 0.1 s is in the error (the axis has barely moved then)
    let max = s["tracking"][0]["max_abs_deg"].as_f64().unwrap();
    assert!(max > 9.9 && max < 10.5, "{max}");
    shipped("gimbal_table_base", "0.5");
    shipped("motor_position_pid", "1.0");
}

/// motor_step: the steady speed of the comment, k_t u / (k_t k_e + R c) = 148.1 rad/s, and the
/// current limiter engaged then released.
#[test]
fn motor_step_scenario_reaches_its_steady_speed() {
    let (csv, s) = shipped("motor_step", "0.2");
    let w = csv.col("theta_dot");
    let expected = 0.04 * 6.0 / (0.04 * 0.04 + 2.0 * 1e-5);
    assert!(
        (w[w.len() - 1] - expected).abs() < 1e-3 * expected,
        "{} vs {expected}",
        w[w.len() - 1]
    );
    let sat = switches(&s, "saturated_M");
    assert_eq!(
        sat.iter().map(|x| x.1).collect::<Vec<_>>(),
        [1.0, 0.0],
        "{sat:?}"
    );
    assert!(csv.col("i_M").iter().all(|i| *i <= 2.0 + 1e-9));
}

/// friction_ramp: stuck until the ramp reaches T_max = 0.05 N m at t = 1 s, slipping after.
#[test]
fn friction_ramp_scenario_breaks_away_after_one_second() {
    let (_, s) = shipped("friction_ramp", "2.0");
    let st = switches(&s, "stuck_phi");
    assert_eq!(st.len(), 1, "{st:?}");
    assert!(st[0].1 == 0.0 && st[0].0 > 1.0 && st[0].0 < 1.1, "{st:?}");
}

/// stick_slip: a staircase: the load sticks and slips repeatedly.
#[test]
fn stick_slip_scenario_sticks_and_slips_repeatedly() {
    let (csv, s) = shipped("stick_slip", "3.0");
    let st = switches(&s, "stuck_theta");
    assert!(st.len() >= 10, "{st:?}");
    let theta = csv.col("theta");
    assert!(
        theta.windows(2).all(|w| w[1] >= w[0] - 1e-6),
        "the load only moves forward"
    );
}

#[test]
fn same_scenario_twice_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = format!("{ROOT}/scenarios/stick_slip.toml");
    let mut bytes = Vec::new();
    for out in ["a.csv", "b.csv"] {
        let o = simulate(
            dir.path(),
            &[&scenario, "-o", out, "--no-plot", "--duration", "0.8"],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        bytes.push(std::fs::read(dir.path().join(out)).unwrap());
    }
    assert!(bytes[0].len() > 1000);
    assert!(bytes[0] == bytes[1], "two runs of one scenario differ");
}

#[test]
fn plot_and_summary_are_written_where_asked() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = format!("{ROOT}/scenarios/motor_step.toml");
    let o = simulate(
        dir.path(),
        &[
            &scenario,
            "-o",
            "m.csv",
            "--plot",
            "m.svg",
            "--summary",
            "s.json",
            "--duration",
            "0.05",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let svg = std::fs::read_to_string(dir.path().join("m.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("current (A)") && svg.contains("M current limited")
    );
    let s = summary(&dir.path().join("s.json"));
    assert_eq!(s["backend"], "newton-euler");
    // the default route, which Newton-Euler cannot take: it has no direct forward dynamics
    assert_eq!(s["accelerations"], "auto");
    assert_eq!(s["direct_forward_dynamics"], false);
    assert!(
        s["integrator"]["steps"].as_u64().unwrap() == 5000
            && s["integrator"]["rhs_evaluations"].as_u64().unwrap() == 20000
    );
    // one in 32 of the integrator's evaluations timed; J + f is part of each
    let timing = &s["rhs_timing"];
    assert_eq!(timing["evaluations_timed"], 20000 / 32, "{timing}");
    let share = timing["mass_matrix_and_bias_share"].as_f64().unwrap();
    assert!(share > 0.0 && share < 1.0, "{timing}");
    assert!(
        timing["seconds_per_evaluation"].as_f64().unwrap() > 0.0,
        "{timing}"
    );
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.contains("µs per evaluation"), "{printed}");
    // default names: out/<scenario>.csv, .json, .png in the working folder
    let o = simulate(dir.path(), &[&scenario, "--duration", "0.02"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in [
        "out/motor_step.csv",
        "out/motor_step.json",
        "out/motor_step.png",
    ] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
}

// ---------------------------------------------------------------------------------------------
// closed forms

/// A one-joint motor model: rotor inertia J about z, motor R, L, k_t = k_e = k, viscous c.
fn motor_model(j: f64, r: f64, l: f64, k: f64, c: f64, limit: &str) -> String {
    format!(
        "name = \"m\"\n[base]\n[[bodies]]\nname = \"rotor\"\nparent = \"base\"\nmass = 0.1\ncom = [0, 0, 0]\n\
         inertia = {{ xx = 1e-5, yy = 1e-5, zz = {j:e} }}\njoint = {{ coordinate = \"theta\", axis = \"z\" }}\n\
         [[motors]]\nname = \"M\"\njoint = \"theta\"\nresistance = {r:e}\ninductance = {l:e}\ntorque_constant = {k:e}\n\
         back_emf_constant = {k:e}\n{limit}\n[[friction]]\njoint = \"theta\"\nviscous = {c:e}\n"
    )
}

/// A scenario of `model.toml` with a constant voltage `u` applied from t = 0 (delay 0).
fn voltage_scenario(u: f64, duration: f64, h: f64, switching: &str, decimation: usize) -> String {
    format!(
        "model = \"model.toml\"\nbackend = \"newton-euler\"\nduration = {duration}\n[control]\nperiod = {h:e}\ndelay = 0\n\
         [control.open_loop]\nM = {u}\n[integrator]\nmethod = \"rk4\"\nstep = {h:e}\nswitching = \"{switching}\"\n\
         [output]\ndecimation = {decimation}\n"
    )
}

/// The motor from rest under constant u: `J ω̇ = k i − c ω`, `L i̇ = u − R i − k ω`, a linear
/// system `ẋ = A x + b` with `x = (ω, i)`. Its solution from x(0) = 0 is
/// `x(t) = x_ss + Σ_m a_m v_m e^{λ_m t}` with `x_ss = −A⁻¹ b`, giving
/// `ω_ss = k u / (k² + R c)` and the eigenvalues λ of A (real and negative here: overdamped).
struct MotorClosedForm {
    lambda: [f64; 2],
    /// `ω(t) = ω_ss + w[0] e^{λ0 t} + w[1] e^{λ1 t}`, likewise `i`.
    w: [f64; 2],
    i: [f64; 2],
    omega_ss: f64,
    i_ss: f64,
}

impl MotorClosedForm {
    fn new(j: f64, r: f64, l: f64, k: f64, c: f64, u: f64) -> MotorClosedForm {
        let a = [[-c / j, k / j], [-k / l, -r / l]];
        let (tr, det) = (a[0][0] + a[1][1], a[0][0] * a[1][1] - a[0][1] * a[1][0]);
        let disc = (tr * tr / 4.0 - det).sqrt();
        let lambda = [tr / 2.0 - disc, tr / 2.0 + disc];
        let omega_ss = k * u / (k * k + r * c);
        let i_ss = c * omega_ss / k;
        // eigenvector of λ: (a01, λ − a00); x(0) − x_ss = −x_ss = α0 v0 + α1 v1
        let v = lambda.map(|lm| [a[0][1], lm - a[0][0]]);
        let d = v[0][0] * v[1][1] - v[1][0] * v[0][1];
        let (rw, ri) = (-omega_ss, -i_ss);
        let alpha = [
            (rw * v[1][1] - v[1][0] * ri) / d,
            (v[0][0] * ri - rw * v[0][1]) / d,
        ];
        MotorClosedForm {
            lambda,
            w: [alpha[0] * v[0][0], alpha[1] * v[1][0]],
            i: [alpha[0] * v[0][1], alpha[1] * v[1][1]],
            omega_ss,
            i_ss,
        }
    }
    fn omega(&self, t: f64) -> f64 {
        self.omega_ss
            + self.w[0] * (self.lambda[0] * t).exp()
            + self.w[1] * (self.lambda[1] * t).exp()
    }
    fn current(&self, t: f64) -> f64 {
        self.i_ss + self.i[0] * (self.lambda[0] * t).exp() + self.i[1] * (self.lambda[1] * t).exp()
    }
}

/// Motor step response: the speed follows the closed form above at every row and ends at
/// ω_ss = k u/(k² + R c); the slow eigenvalue is the mechanical time constant, close to
/// J R/(k² + R c) when L/R is small.
#[test]
fn motor_step_response_matches_the_closed_form() {
    let (j, r, l, k, c, u) = (2e-5, 2.0, 1e-3, 0.04, 1e-5, 6.0);
    let dir = folder(&[
        ("model.toml", &motor_model(j, r, l, k, c, "")),
        ("s.toml", &voltage_scenario(u, 0.2, 1e-5, "thesis", 100)),
    ]);
    let (csv, _) = run_ok(dir.path(), "s.toml", &[]);
    let cf = MotorClosedForm::new(j, r, l, k, c, u);
    let (t, w, i) = (csv.col("t"), csv.col("theta_dot"), csv.col("i_M"));
    for n in 0..t.len() {
        assert!(
            (w[n] - cf.omega(t[n])).abs() < 1e-8 * cf.omega_ss,
            "omega at t = {}: {} vs {}",
            t[n],
            w[n],
            cf.omega(t[n])
        );
        assert!(
            (i[n] - cf.current(t[n])).abs() < 1e-8 * 3.0,
            "i at t = {}",
            t[n]
        );
    }
    let tau = -1.0 / cf.lambda[1];
    let tau_mech = j * r / (k * k + r * c);
    assert!(
        (tau - tau_mech).abs() < 0.03 * tau_mech,
        "slow time constant {tau} vs J R/(k^2 + R c) = {tau_mech}"
    );
    // after 0.2 s = 8.1 time constants the speed is within e^-8.1 = 3e-4 of omega_ss
    assert!(
        (w[w.len() - 1] - cf.omega_ss).abs() < 4e-4 * cf.omega_ss,
        "omega_ss"
    );
    assert!((cf.omega_ss - 0.04 * 6.0 / (0.0016 + 2e-5)).abs() < 1e-12);
}

/// Current-limit plateau: with i_L = 2 A below the peak, the current rises as the closed form
/// until i = i_L at t_s (the first root of i(t) = i_L, found by bisection); then i = i_L and
/// `J ω̇ = k i_L` (c = 0), so ω rises linearly, and the limiter lets go when the steady-state
/// current (u − k ω)/R falls to i_L, at ω_e = (u − R i_L)/k: t_e = t_s + J (ω_e − ω(t_s))/(k i_L).
/// Located switching: both times to 1e-9 s.
#[test]
fn current_limit_plateau_starts_and_ends_at_the_closed_form_times() {
    let (j, r, l, k, u, il) = (2e-5, 2.0, 1e-3, 0.04, 6.0, 2.0);
    let model = motor_model(j, r, l, k, 0.0, &format!("current_limit = {il}"));
    let dir = folder(&[
        ("model.toml", &model),
        ("s.toml", &voltage_scenario(u, 0.05, 1e-5, "located", 100)),
    ]);
    let (_, s) = run_ok(dir.path(), "s.toml", &[]);
    let cf = MotorClosedForm::new(j, r, l, k, 0.0, u);
    let (mut lo, mut hi) = (0.0, 2e-3);
    assert!(cf.current(hi) > il);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cf.current(mid) < il {
            lo = mid
        } else {
            hi = mid
        }
    }
    let t_s = 0.5 * (lo + hi);
    let omega_e = (u - r * il) / k;
    let t_e = t_s + j * (omega_e - cf.omega(t_s)) / (k * il);
    let sat = switches(&s, "saturated_M");
    assert_eq!(sat.len(), 2, "{sat:?}");
    assert_eq!((sat[0].1, sat[1].1), (1.0, 0.0));
    assert!(
        (sat[0].0 - t_s).abs() < 1e-9,
        "plateau start {} vs {t_s}",
        sat[0].0
    );
    assert!(
        (sat[1].0 - t_e).abs() < 1e-9,
        "plateau end {} vs {t_e}",
        sat[1].0
    );
}

/// A wheel with dry friction only (no viscous friction): inertia J about z.
fn wheel_model(j: f64, viscous: f64, t_din: f64, t_max: f64, w_min: f64) -> String {
    format!(
        "name = \"w\"\n[base]\n[[bodies]]\nname = \"wheel\"\nparent = \"base\"\nmass = 0.5\ncom = [0, 0, 0]\n\
         inertia = {{ xx = 1e-3, yy = 1e-3, zz = {j:e} }}\njoint = {{ coordinate = \"phi\", axis = \"z\" }}\n\
         [[friction]]\njoint = \"phi\"\nviscous = {viscous:e}\ndynamic = {t_din}\nstatic_max = {t_max}\n\
         stick_velocity = {w_min:e}\nnumerical_damping = 0.05\n"
    )
}

/// Friction ramp: `T_ext = s t` on a stuck wheel (c = 0). It holds while `T_ext ≤ T_max`, breaks
/// away at t_b = T_max/s with `T_as = −T_max` (2.99), so `J ω̇ = s (t − t_b)`,
/// `ω = s (t − t_b)²/(2J)`, and it leaves the stick band |ω| < ω_min at
/// `t_b + sqrt(2 J ω_min / s)`. Located switching: to 1e-9 s. Before t_b, ω stays exactly 0 and
/// `T_as = −T_ext`.
#[test]
fn friction_ramp_breaks_away_at_t_max_over_slope() {
    let (j, t_din, t_max, w_min, slope) = (2e-3, 0.03, 0.05, 0.01, 0.05);
    let scenario = format!(
        "model = \"model.toml\"\nbackend = \"newton-euler\"\nduration = 1.5\n[disturbances]\n\
         phi = {{ kind = \"ramp\", from = 0.0, to = {}, start = 0.0, end = 2.0 }}\n\
         [integrator]\nmethod = \"rk4\"\nstep = 1e-3\nswitching = \"located\"\n",
        2.0 * slope
    );
    let dir = folder(&[
        ("model.toml", &wheel_model(j, 0.0, t_din, t_max, w_min)),
        ("s.toml", &scenario),
    ]);
    let (csv, s) = run_ok(dir.path(), "s.toml", &[]);
    let t_b = t_max / slope;
    let t_slip = t_b + (2.0 * j * w_min / slope).sqrt();
    let st = switches(&s, "stuck_phi");
    assert_eq!(st.len(), 1, "{st:?}");
    assert!(
        (st[0].0 - t_slip).abs() < 1e-9,
        "slip at {} vs {t_slip}",
        st[0].0
    );
    let (t, w, tas) = (csv.col("t"), csv.col("phi_dot"), csv.col("T_as_phi"));
    for n in 0..t.len() {
        if t[n] < t_b - 1e-9 {
            assert_eq!(w[n], 0.0, "held at t = {}", t[n]);
            assert!(
                (tas[n] + slope * t[n]).abs() < 1e-12,
                "T_as = -T_ext at t = {}",
                t[n]
            );
        }
        if t[n] > t_b + 1e-9 && t[n] < t_slip {
            let expected = slope * (t[n] - t_b).powi(2) / (2.0 * j);
            assert!(
                (w[n] - expected).abs() < 1e-9,
                "omega at t = {}: {} vs {expected}",
                t[n],
                w[n]
            );
        }
    }
}

/// Spin-down: from ω0 with viscous c and dry T_din, `J ω̇ = −c ω − T_din`, so
/// `ω(t) = (ω0 + T_din/c) e^{−c t/J} − T_din/c`, and the wheel enters the stick band at
/// `t = (J/c) ln((ω0 + T_din/c)/(ω_min + T_din/c))`. Located: to 1e-9 s.
#[test]
fn spin_down_stops_at_the_closed_form_time() {
    let (j, c, t_din, t_max, w_min, w0) = (2e-3, 1e-3, 0.03, 0.05, 0.01, 20.0);
    let scenario = "model = \"model.toml\"\nbackend = \"newton-euler\"\nduration = 2.0\n[initial]\nphi_dot = 20.0\n\
                    [integrator]\nmethod = \"rk4\"\nstep = 1e-4\nswitching = \"located\"\n[output]\ndecimation = 100\n";
    let dir = folder(&[
        ("model.toml", &wheel_model(j, c, t_din, t_max, w_min)),
        ("s.toml", scenario),
    ]);
    let (csv, s) = run_ok(dir.path(), "s.toml", &[]);
    let b = t_din / c;
    let t_stop = (j / c) * ((w0 + b) / (w_min + b)).ln();
    let st = switches(&s, "stuck_phi");
    assert_eq!(st.len(), 1, "{st:?}");
    assert_eq!(st[0].1, 1.0);
    assert!(
        (st[0].0 - t_stop).abs() < 1e-9,
        "stop at {} vs {t_stop}",
        st[0].0
    );
    let w = csv.col("phi_dot");
    assert!(w[w.len() - 1].abs() < w_min, "stays stuck");
}

/// Two joints, rotor and load, coupled by a gear of ratio N with backlash η, no motor and no
/// friction. The rotor spins at ω0, the load is at rest: in the gap no torque acts, so
/// θ_d = θ_rotor/N − θ_load = ω0 t/N and θ_b follows it from 0; contact when θ_b = η, at
/// t = N η / ω0. Located: to 1e-9 s.
#[test]
fn backlash_contact_at_n_eta_over_omega() {
    let (n, eta, w0) = (4.0, 2e-3, 0.5);
    let model = format!(
        "name = \"g\"\n[base]\n\
         [[bodies]]\nname = \"rotor\"\nparent = \"base\"\nmass = 0.1\ncom = [0, 0, 0]\ninertia = {{ xx = 1e-5, yy = 1e-5, zz = 2e-5 }}\njoint = {{ coordinate = \"theta_m\", axis = \"z\" }}\n\
         [[bodies]]\nname = \"load\"\nparent = \"base\"\nmass = 1.0\ncom = [0, 0, 0]\ninertia = {{ xx = 2e-3, yy = 2e-3, zz = 4e-3 }}\njoint = {{ coordinate = \"theta\", axis = \"z\" }}\n\
         [[gears]]\nname = \"g\"\nrotor = \"theta_m\"\nload = \"theta\"\nratio = {n}\nstiffness = 50.0\ndamping = 0.01\nbacklash = {eta:e}\n"
    );
    let scenario = format!(
        "model = \"model.toml\"\nbackend = \"newton-euler\"\nduration = 0.03\n[initial]\ntheta_m_dot = {w0}\n\
         [integrator]\nmethod = \"rk4\"\nstep = 1e-4\nswitching = \"located\"\n"
    );
    let dir = folder(&[("model.toml", &model), ("s.toml", &scenario)]);
    let (csv, s) = run_ok(dir.path(), "s.toml", &[]);
    let contact = switches(&s, "contact_g");
    assert!(!contact.is_empty(), "no contact");
    assert_eq!(contact[0].1, 1.0, "upper side: theta_b = +eta");
    let expected = n * eta / w0;
    assert!(
        (contact[0].0 - expected).abs() < 1e-9,
        "contact at {} vs {expected}",
        contact[0].0
    );
    // before contact the load has not moved and T_E = 0
    let (t, load, te) = (csv.col("t"), csv.col("theta"), csv.col("T_E_g"));
    for k in 0..t.len() {
        if t[k] < expected {
            assert_eq!((load[k], te[k]), (0.0, 0.0), "t = {}", t[k]);
        }
    }
}

/// The zero-order hold: the voltage applied over `[t_k, t_k + Δt)` is the one computed at
/// `t_{k−delay}` (section 2.5), 0 before any. With a ramp profile u(t) every period differs, so the
/// `u_M` column of the first row after each sample instant t_k (the row at t_k + h) must equal
/// `ramp(t_{k−delay})`, for delay 0, 1 and 2.
#[test]
fn zero_order_hold_delays_by_whole_periods() {
    let (period, h) = (1e-3, 1e-4);
    let ramp = |t: f64| {
        if t <= 0.002 {
            0.0
        } else if t >= 0.012 {
            5.0
        } else {
            5.0 * (t - 0.002) / 0.010
        }
    };
    for delay in [0usize, 1, 2] {
        let scenario = format!(
            "model = \"model.toml\"\nbackend = \"newton-euler\"\nduration = 0.015\n[control]\nperiod = {period:e}\ndelay = {delay}\n\
             [control.open_loop]\nM = {{ kind = \"ramp\", from = 0.0, to = 5.0, start = 0.002, end = 0.012 }}\n\
             [integrator]\nmethod = \"rk4\"\nstep = {h:e}\n"
        );
        let dir = folder(&[
            ("model.toml", &motor_model(2e-5, 2.0, 1e-3, 0.04, 1e-5, "")),
            ("s.toml", &scenario),
        ]);
        let (csv, _) = run_ok(dir.path(), "s.toml", &[]);
        let (u, ucmd) = (csv.col("u_M"), csv.col("u_cmd_M"));
        assert_eq!(csv.rows.len(), 151);
        for k in 0..15 {
            // row index of t_k + h is 10 k + 1
            let expected = if k >= delay {
                ramp((k - delay) as f64 * period)
            } else {
                0.0
            };
            let row = 10 * k + 1;
            assert!(
                (u[row] - expected).abs() < 1e-12,
                "delay {delay}, period {k}: u = {} vs {expected}",
                u[row]
            );
            // held constant over the whole period
            for r in row..row + 10 {
                assert_eq!(u[r], u[row], "delay {delay}: not held over period {k}");
            }
            assert_eq!(ucmd[row], u[row], "no saturation at these voltages");
        }
    }
}

/// A linear motor on a prismatic joint (docs/model-format.md, "Drivetrain": the torque constant
/// a force constant N/A, the back-EMF V s/m) pushing a cart along a horizontal slider whose joint
/// frame is yawed (gravity does not act along it) against viscous friction: the steady speed
/// `v = k u / (k k_e + R c)`, the current `c v / k`.
#[test]
fn a_linear_motor_drives_a_prismatic_joint_to_its_steady_speed() {
    let model = r#"
name = "linear_drive"
[base]
gravity = 9.81
[[bodies]]
name = "cart"
parent = "base"
mass = 2.0
com = [0.05, 0.01, 0.02]
inertia = { xx = 0.01, yy = 0.02, zz = 0.015 }
joint = { type = "prismatic", coordinate = "s", axis = "x", rotation = { rpy = [0.0, 0.0, 0.8] } }
[[motors]]
name = "L"
joint = "s"
resistance = 3.0
inductance = 2.0e-3
torque_constant = 5.0
back_emf_constant = 5.0
[[friction]]
joint = "s"
viscous = 0.3
"#;
    let scenario = r#"
model = "linear_drive.toml"
backend = "newton-euler"
duration = 4.0
[control]
period = 1.0e-3
delay = 0
[control.open_loop]
L = { kind = "step", before = 0.0, after = 6.0, time = 0.0 }
[integrator]
method = "rk4"
step = 1.0e-4
[output]
decimation = 10
"#;
    let dir = folder(&[("linear_drive.toml", model), ("drive.toml", scenario)]);
    let (csv, s) = run_ok(dir.path(), "drive.toml", &[]);
    assert_eq!(s["completed"], true);
    let (k, r, c, u) = (5.0, 3.0, 0.3, 6.0);
    let expected = k * u / (k * k + r * c);
    let v = csv.col("s_dot");
    let i = csv.col("i_L");
    let last = v.len() - 1;
    assert!(
        (v[last] - expected).abs() < 1e-6 * expected,
        "{} vs {expected}",
        v[last]
    );
    assert!((i[last] - c * expected / k).abs() < 1e-6, "{}", i[last]);
}
