//! Switching as issue 14 asks: under the `thesis` policy the backlash contact and the current
//! limiter are decided from the state in every right-hand-side evaluation (no after-step clamp,
//! so no energy is injected at contact entry); under `located` every switch of every element —
//! contact entry and separation, limiter entry and exit, stick, slip and breakaway — is placed
//! at its closed-form time to 1e-9 s.

mod drivetrain_support;

use drivetrain_support::{
    ConstantMassMatrix, LinearTorque, friction, gear, motor, no_torque, system,
};
use eomgen_runtime::drivetrain::{Contact, DriveSystem, Modes};
use eomgen_runtime::integrate::{Integrator, IntervalSettings, Method, Stats, SwitchingPolicy};
use eomgen_runtime::model::{Drivetrain, Spring};
use eomgen_runtime::{Dynamics, OdeSystem, RhsError, SwitchedSystem};

/// A drive system that records the time of every mode change the integrator's `update_modes`
/// makes: `(t, modes after)`.
struct Recorder<'a, D: Dynamics> {
    system: &'a mut DriveSystem<D>,
    changes: Vec<(f64, Modes)>,
}

impl<D: Dynamics> OdeSystem for Recorder<'_, D> {
    fn dimension(&self) -> usize {
        self.system.dimension()
    }
    fn second_order_dimension(&self) -> usize {
        self.system.second_order_dimension()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        self.system.derivative(t, x, dx)
    }
}

impl<D: Dynamics> SwitchedSystem for Recorder<'_, D> {
    fn update_modes(&mut self, t: f64, x: &mut [f64]) -> eomgen_runtime::ModeUpdate {
        let before = self.system.modes().clone();
        let update = self.system.update_modes(t, x);
        if *self.system.modes() != before {
            self.changes.push((t, self.system.modes().clone()));
        }
        update
    }
    fn event_count(&self) -> usize {
        self.system.event_count()
    }
    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64]) {
        self.system.events(t, x, g)
    }
    fn set_switching_policy(&mut self, policy: SwitchingPolicy) {
        self.system.set_switching_policy(policy)
    }
}

/// Runs `sys` from `x` over `[0, t_end]` with RK4 at step `h` under `policy`; returns the mode
/// changes with their times.
fn run_recorded<D: Dynamics>(
    sys: &mut DriveSystem<D>,
    x: &mut [f64],
    h: f64,
    t_end: f64,
    policy: SwitchingPolicy,
) -> Vec<(f64, Modes)> {
    let mut recorder = Recorder {
        system: sys,
        changes: Vec::new(),
    };
    let mut integ =
        Integrator::new(Method::Rk4, recorder.dimension(), recorder.event_count()).unwrap();
    let t_end = (t_end / h).ceil() * h;
    integ
        .integrate(
            &mut recorder,
            IntervalSettings::new(0.0, t_end, h).with_policy(policy),
            x,
            &mut Stats::default(),
            |_| {},
        )
        .unwrap();
    recorder.changes
}

/// The first change after which `pick(modes)` holds, and its time.
fn first_time(changes: &[(f64, Modes)], pick: impl Fn(&Modes) -> bool) -> f64 {
    changes
        .iter()
        .find(|(_, m)| pick(m))
        .map(|(t, _)| *t)
        .expect("switch not found")
}

fn assert_close(what: &str, located: f64, exact: f64) {
    eprintln!(
        "{what}: located {located:.15}, closed form {exact:.15}, off {:.1e}",
        located - exact
    );
    assert!(
        (located - exact).abs() <= 1e-9,
        "{what}: located at {located}, closed form {exact}"
    );
}

// ---------------------------------------------------------------------------------------------
// located: every switch kind against a closed form

/// Rotor (J_r) at ω0, load (J_l) at rest, gear N, stiffness k_s, damping c_s, gap η, no friction.
/// Entry: `θ_b = θ_d = ω0 t/N` until `t_c = N η/ω0` (T_E = 0 in the gap). In contact
/// `δ = θ_d − η` obeys `δ̈ = −m (k_s δ + c_s δ̇)`, `m = 1/(N² J_r) + 1/J_l`, `δ(0) = 0`,
/// `δ̇(0) = V = ω0/N`: `δ = (V/Ω_d) e^{−ατ} sin Ω_d τ`, `Ω² = m k_s`, `α = m c_s/2`,
/// `Ω_d² = Ω² − α²`. Separation where `T_E = k_s δ + c_s δ̇ = 0` (the contact event `v = T_E/c_s`):
/// `tan Ω_d τ = −c_s Ω_d/(k_s − c_s α)`, `τ_s = (π − atan(c_s Ω_d/(k_s − c_s α)))/Ω_d`.
#[test]
fn located_contact_entry_and_separation_at_their_closed_forms() {
    let (j_r, j_l, n, k_s, c_s, eta, omega0) = (1e-4, 1e-2, 10.0, 50.0, 0.02, 0.01, 7.0);
    let drivetrain = Drivetrain {
        gears: vec![gear(0, 1, n, k_s, c_s, eta)],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[j_r, j_l]),
        drivetrain,
        no_torque(),
    );
    let mut x = sys.initial_state(&[0.0, 0.0], &[omega0, 0.0]);
    let t_c = n * eta / omega0;
    let m = 1.0 / (n * n * j_r) + 1.0 / j_l;
    let (omega2, alpha) = (m * k_s, m * c_s / 2.0);
    let omega_d = (omega2 - alpha * alpha).sqrt();
    let tau_s = (std::f64::consts::PI - (c_s * omega_d / (k_s - c_s * alpha)).atan()) / omega_d;
    let changes = run_recorded(
        &mut sys,
        &mut x,
        1e-4,
        t_c + tau_s + 0.01,
        SwitchingPolicy::located(),
    );
    let entry = first_time(&changes, |m| m.contact[0] == Contact::Upper);
    assert_close("contact entry", entry, t_c);
    let separation = changes
        .iter()
        .find(|(t, m)| *t > entry && m.contact[0] == Contact::Free)
        .map(|(t, _)| *t)
        .expect("no separation");
    assert_close("separation", separation, t_c + tau_s);
}

/// A motor on an inertia J under u = 12 V with limit i_L = 2 A (no friction). Unlimited,
/// `i(t) = (u/L)(e^{λ1 t} − e^{λ2 t})/(λ1 − λ2)` (λ the roots of `λ² + (R/L) λ + k_t k_e/(J L)`);
/// entry where `i = i_L` (bisected). On the limit `T = k_t i_L`, ω grows linearly; exit where the
/// steady current `(u − k_e ω)/R` falls to i_L, `ω = (u − R i_L)/k_e`.
#[test]
fn located_limiter_entry_and_exit_at_their_closed_forms() {
    let (j, u, i_l) = (1e-3, 12.0, 2.0);
    let mtr = motor(0, Some(i_l));
    let (r, l, kt, ke) = (
        mtr.resistance,
        mtr.inductance,
        mtr.torque_constant,
        mtr.back_emf_constant,
    );
    let drivetrain = Drivetrain {
        motors: vec![mtr],
        ..Default::default()
    };
    let mut sys = system(ConstantMassMatrix::diagonal(&[j]), drivetrain, no_torque());
    sys.set_voltages(&[u]);
    let a = r / l;
    let b = kt * ke / (j * l);
    let disc = (a * a - 4.0 * b).sqrt();
    let (l1, l2) = ((-a + disc) / 2.0, (-a - disc) / 2.0);
    let current = |t: f64| u / l * ((l1 * t).exp() - (l2 * t).exp()) / (l1 - l2);
    let omega = |t: f64| {
        kt * u / (j * l * (l1 - l2)) * (((l1 * t).exp() - 1.0) / l1 - ((l2 * t).exp() - 1.0) / l2)
    };
    let (mut lo, mut hi) = (0.0, 0.01);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if current(mid) < i_l {
            lo = mid
        } else {
            hi = mid
        }
    }
    let t_s = 0.5 * (lo + hi);
    let t_e = t_s + ((u - r * i_l) / ke - omega(t_s)) * j / (kt * i_l);
    let mut x = sys.initial_state(&[0.0], &[0.0]);
    let changes = run_recorded(
        &mut sys,
        &mut x,
        1e-5,
        t_e + 0.01,
        SwitchingPolicy::located(),
    );
    let entry = first_time(&changes, |m| m.saturation[0].sign() == 1.0);
    assert_close("limiter entry", entry, t_s);
    let exit = changes
        .iter()
        .find(|(t, m)| *t > entry && m.saturation[0].sign() == 0.0)
        .map(|(t, _)| *t)
        .expect("no exit");
    assert_close("limiter exit", exit, t_e);
}

/// A stuck body (J, T_max = T_din, no viscous friction) under the ramp `T = s t`: held while
/// `|T_outros| = s t ≤ T_max`, breakaway at `t_b = T_max/s`; then `J ω̇ = s (t − t_b)`, so the
/// joint slips (leaves the band) where `ω = ω_min`: `t_slip = t_b + sqrt(2 J ω_min / s)`.
/// Spin-down from ω0 under viscous c and dry T_din: slipping `ω = (ω0 + T_din/c) e^{−ct/J} −
/// T_din/c`; it sticks where ω falls to ω_min, `t_stick = (J/c) ln((ω0 + T_din/c)/(ω_min +
/// T_din/c))`.
#[test]
fn located_breakaway_slip_and_stick_at_their_closed_forms() {
    let (j, t_max, slope, w_min) = (0.01, 0.5, 1.0, 1e-3);
    let drivetrain = Drivetrain {
        friction: vec![friction(0, 0.0, t_max, t_max, w_min, 0.5)],
        ..Default::default()
    };
    let torque = LinearTorque {
        slope: [slope, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[j]),
        drivetrain,
        Box::new(torque),
    );
    let mut x = sys.initial_state(&[0.0], &[0.0]);
    let t_b = t_max / slope;
    let t_slip = t_b + (2.0 * j * w_min / slope).sqrt();
    // h = 0.003 does not land on t_b
    let changes = run_recorded(&mut sys, &mut x, 0.003, 0.6, SwitchingPolicy::located());
    let away = first_time(&changes, |m| m.breaking_away[0]);
    assert_close("breakaway", away, t_b);
    let slip = first_time(&changes, |m| !m.stuck[0]);
    assert_close("slip", slip, t_slip);

    let (c, t_din, omega0) = (0.02, 0.05, 10.0);
    let drivetrain = Drivetrain {
        friction: vec![friction(0, c, t_din, 0.08, 0.01, 0.5)],
        ..Default::default()
    };
    let mut sys = system(ConstantMassMatrix::diagonal(&[j]), drivetrain, no_torque());
    let mut x = sys.initial_state(&[0.0], &[omega0]);
    let t_stick = j / c * ((omega0 + t_din / c) / (0.01 + t_din / c)).ln();
    let changes = run_recorded(
        &mut sys,
        &mut x,
        1e-3,
        t_stick + 0.01,
        SwitchingPolicy::located(),
    );
    let stick = first_time(&changes, |m| m.stuck[0]);
    assert_close("stick", stick, t_stick);
}

// ---------------------------------------------------------------------------------------------
// thesis: no energy injected at contact entry

/// `E = ½ J_r ω_r² + ½ J_l ω_l² + ½ k_l q_l² + ½ k_s (θ_d − θ_b)²` of the axis below.
fn energy(j_r: f64, j_l: f64, k_l: f64, k_s: f64, n: f64, x: &[f64]) -> f64 {
    let theta_d = x[0] / n - x[1];
    0.5 * j_r * x[2] * x[2]
        + 0.5 * j_l * x[3] * x[3]
        + 0.5 * k_l * x[1] * x[1]
        + 0.5 * k_s * (theta_d - x[4]).powi(2)
}

/// A conservative geared axis with backlash: a free rotor geared to a load on a torsion spring,
/// no friction, the gear's damper acting only in contact (T_E = 0 in the gap). Its energy can only
/// fall (dE/dt = −c_s (θ̇_d − θ̇_b)² in every mode of (2.81)). Under the thesis policy
/// (contact decided from the state in every evaluation, no clamp) E never rises from one step to
/// the next by more than roundoff over 10 s with thousands of contacts. The old scheme — the
/// contact decided before each step and held, θ_b clamped onto ±η after the step overshot —
/// raises it at contact entry (shown, with the same step).
#[test]
fn thesis_policy_injects_no_energy_at_contact_entry() {
    let (j_r, j_l, n, k_s, c_s, eta) = (1e-4, 1e-2, 10.0, 100.0, 0.002, 0.01);
    let k_l = j_l * (2.0 * std::f64::consts::PI * 60.0_f64).powi(2);
    let drivetrain = Drivetrain {
        gears: vec![gear(0, 1, n, k_s, c_s, eta)],
        springs: vec![Spring {
            joint: 1,
            stiffness: k_l,
            rest: 0.0,
        }],
        ..Default::default()
    };
    let (h, t_end) = (2e-5, 10.0);
    let build = || {
        system(
            ConstantMassMatrix::diagonal(&[j_r, j_l]),
            drivetrain.clone(),
            no_torque(),
        )
    };
    // thesis policy through the integrator
    let mut sys = build();
    let mut x = sys.initial_state(&[0.0, 0.2], &[0.0, 0.0]);
    let e0 = energy(j_r, j_l, k_l, k_s, n, &x);
    let mut integ = Integrator::new(Method::Rk4, x.len(), sys.event_count()).unwrap();
    let (mut previous, mut worst_rise, mut contacts, mut last_contact) = (e0, 0.0f64, 0, 0.0);
    let mut max_overshoot = 0.0f64;
    integ
        .integrate(
            &mut sys,
            IntervalSettings::new(0.0, t_end, h),
            &mut x,
            &mut Stats::default(),
            |step| {
                let e = energy(j_r, j_l, k_l, k_s, n, step.x);
                worst_rise = worst_rise.max(e - previous);
                previous = e;
                let side = if step.x[4].abs() >= eta {
                    step.x[4].signum()
                } else {
                    0.0
                };
                if side != 0.0 && side != last_contact {
                    contacts += 1;
                }
                last_contact = side;
                max_overshoot = max_overshoot.max(step.x[4].abs() - eta);
            },
        )
        .unwrap();
    eprintln!(
        "thesis: {contacts} contacts, E {e0:.6e} -> {previous:.6e} J, largest rise over a step {worst_rise:.3e} J ({:.1e} E0), θ_b past η by at most {max_overshoot:.2e} rad",
        worst_rise / e0
    );
    assert!(contacts > 1000, "{contacts} contacts");
    assert!(previous < e0);
    assert!(
        worst_rise <= 1e-13 * e0,
        "E rose by {worst_rise:e} J over a step"
    );

    // the held mode with the after-step clamp (the drive system alone keeps the held modes)
    let mut sys = build();
    let mut x = sys.initial_state(&[0.0, 0.2], &[0.0, 0.0]);
    let (mut previous, mut worst_clamped) = (e0, 0.0f64);
    drivetrain_support::run(&mut sys, &mut x, h, (1.0 / h) as usize, |_, _, x, _| {
        let e = energy(j_r, j_l, k_l, k_s, n, x);
        worst_clamped = worst_clamped.max(e - previous);
        previous = e;
    });
    eprintln!(
        "held and clamped: largest rise over a step {worst_clamped:.3e} J ({:.1e} E0)",
        worst_clamped / e0
    );
    assert!(worst_clamped > 1e3 * worst_rise.max(1e-16 * e0));
}
