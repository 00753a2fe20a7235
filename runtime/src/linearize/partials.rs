//! The partial derivatives of every drivetrain quantity with respect to the linearization's
//! variables `p = [x, u, T_ext, base]`, within the fixed mode set of the operating point.
//!
//! The drivetrain's equations are piecewise linear in the state (docs/drivetrain.md), so their
//! partials are written by hand from the same equations as `runtime/src/drivetrain/`, branch by
//! branch as the mode selects it; the mechanism's `∂τ/∂(q, q̇, base)` comes exact from the
//! complex step through Newton-Euler (`runtime/src/newton_euler_derivatives.rs`). Every row is
//! checked against central differences of the full right-hand side (runtime/tests/linearize.rs).

use nalgebra::DMatrix;

use crate::drivetrain::friction::numerical_damping_coefficient;
use crate::drivetrain::{Contact, DriveOutputs, Saturation, StateLayout};
use crate::model::{Drivetrain, Gear, Motor};

/// Column indices of `p = [q (n), q̇ (n), i (m), θ_b (g), u (m), T_ext (n), base (15)]`: the state
/// as [`StateLayout`] lays it out, then the inputs.
#[derive(Clone, Copy, Debug)]
pub struct Columns {
    pub state: StateLayout,
}

impl Columns {
    pub fn q(&self, j: usize) -> usize {
        self.state.position(j)
    }
    pub fn qd(&self, j: usize) -> usize {
        self.state.rate(j)
    }
    pub fn current(&self, k: usize) -> usize {
        self.state.current(k)
    }
    pub fn backlash(&self, k: usize) -> usize {
        self.state.backlash_angle(k)
    }
    /// Number of state components `N = 2n + m + g`.
    pub fn states(&self) -> usize {
        self.state.dimension()
    }
    pub fn voltage(&self, k: usize) -> usize {
        self.states() + k
    }
    pub fn external(&self, j: usize) -> usize {
        self.states() + self.state.motors() + j
    }
    pub fn base(&self, k: usize) -> usize {
        self.states() + self.state.motors() + self.state.dof() + k
    }
    pub fn total(&self) -> usize {
        self.states() + self.state.motors() + self.state.dof() + 15
    }
}

/// Rows of partials `∂(quantity)/∂p`, one row per element, everything but the accelerations.
#[derive(Clone, Debug)]
pub struct DrivetrainPartials {
    /// Per coordinate: `Ξ'`, the generalized torque without the stuck joints' `T_as` (n × P).
    pub torque: DMatrix<f64>,
    /// Per motor: `T_ele` (m × P).
    pub electric_torque: DMatrix<f64>,
    /// Per motor: `di/dt` (m × P).
    pub current_rate: DMatrix<f64>,
    /// Per gear: `T_E` (g × P).
    pub shaft_torque: DMatrix<f64>,
    /// Per gear: `θ̇_b` (g × P).
    pub backlash_rate: DMatrix<f64>,
}

/// A sparse row of two entries `(column, value)`.
type SparsePair = [(usize, f64); 2];

/// `∂θ_d/∂p` and `∂θ̇_d/∂p` of (2.79)-(2.80) as sparse pairs.
fn deflection_partials(gear: &Gear, c: &Columns) -> (SparsePair, SparsePair) {
    let inv = 1.0 / gear.ratio;
    (
        [(c.q(gear.rotor), inv), (c.q(gear.load), -1.0)],
        [(c.qd(gear.rotor), inv), (c.qd(gear.load), -1.0)],
    )
}

/// Adds `scale · Σ value e_column` to row `r` of `m`.
fn add_sparse(m: &mut DMatrix<f64>, r: usize, scale: f64, entries: &[(usize, f64)]) {
    for &(col, v) in entries {
        m[(r, col)] += scale * v;
    }
}

/// `T_ele` and `di/dt` of motor `k` in mode `mode` (2.59)-(2.69): off, `T_ele = k_t clip(i)`
/// (slope `k_t` while `|i| ≤ i_L`) and `di/dt = (u − R i − k_fcm ω)/L`; saturated, both
/// constant (`±k_t i_L`, 0): the current's row of A is zero and the motor's torque no longer
/// depends on anything.
fn motor_partials(
    motor: &Motor,
    k: usize,
    mode: Saturation,
    current: f64,
    c: &Columns,
    out: &mut DrivetrainPartials,
) {
    if mode != Saturation::Off {
        return;
    }
    let inside = motor.current_limit.is_none_or(|i_l| current.abs() <= i_l);
    if inside {
        out.electric_torque[(k, c.current(k))] = motor.torque_constant;
    }
    let l = motor.inductance;
    out.current_rate[(k, c.current(k))] = -motor.resistance / l;
    out.current_rate[(k, c.qd(motor.joint))] = -motor.back_emf_constant / l;
    out.current_rate[(k, c.voltage(k))] = 1.0 / l;
}

/// `T_E` (2.77) and `θ̇_b` (2.81) of gear `k` in mode `contact`, with
/// `v = θ̇_d + (k_s/c_s)(θ_d − θ_b)`: in the gap `θ̇_b = v`, `T_E = 0`; in contact (the side's
/// `min`/`max` on the branch where the gear pushes, `v ≥ 0` at `+η`, `v ≤ 0` at `−η`)
/// `θ̇_b = 0`, `T_E = c_s v`; at a side while pulling away, as in the gap. `η = 0`:
/// `T_E = k_s(θ_d − θ_b) + c_s θ̇_d`, `θ̇_b = 0`. `c_s = 0`: `T_E = k_s dz(θ_d, η)`, slope `k_s`
/// outside the gap, and `θ̇_b = θ̇_d` inside it.
fn gear_partials(
    gear: &Gear,
    k: usize,
    contact: Contact,
    (theta_d, theta_d_rate, theta_b): (f64, f64, f64),
    c: &Columns,
    out: &mut DrivetrainPartials,
) {
    let (k_s, c_s, eta) = (gear.stiffness, gear.damping, gear.backlash);
    let (d_theta, d_rate) = deflection_partials(gear, c);
    let (t_e, rate) = (&mut out.shaft_torque, &mut out.backlash_rate);
    if eta == 0.0 {
        add_sparse(t_e, k, k_s, &d_theta);
        t_e[(k, c.backlash(k))] -= k_s;
        add_sparse(t_e, k, c_s, &d_rate);
        return;
    }
    if c_s == 0.0 {
        if theta_d.abs() > eta {
            add_sparse(t_e, k, k_s, &d_theta);
        }
        if theta_d.abs() < eta {
            add_sparse(rate, k, 1.0, &d_rate);
        }
        return;
    }
    let v = theta_d_rate + k_s / c_s * (theta_d - theta_b);
    let pushing = match contact {
        Contact::Free => false,
        Contact::Upper => v >= 0.0,
        Contact::Lower => v <= 0.0,
        Contact::NoGap => true,
    };
    // ∂v = ∂θ̇_d + (k_s/c_s)(∂θ_d − ∂θ_b)
    let target = if pushing { t_e } else { rate };
    let scale = if pushing { c_s } else { 1.0 };
    add_sparse(target, k, scale, &d_rate);
    add_sparse(target, k, scale * k_s / c_s, &d_theta);
    target[(k, c.backlash(k))] -= scale * k_s / c_s;
}

impl DrivetrainPartials {
    /// The partials at the state `x` whose drivetrain quantities (and modes in force) are `out`.
    /// Stuck joints' `T_as` are left out of `torque` (they come from the stuck solve).
    pub fn new(
        drivetrain: &Drivetrain,
        x: &[f64],
        out: &DriveOutputs,
        c: &Columns,
    ) -> DrivetrainPartials {
        let p = c.total();
        let mut d = DrivetrainPartials {
            torque: DMatrix::zeros(c.state.dof(), p),
            electric_torque: DMatrix::zeros(c.state.motors(), p),
            current_rate: DMatrix::zeros(c.state.motors(), p),
            shaft_torque: DMatrix::zeros(c.state.gears(), p),
            backlash_rate: DMatrix::zeros(c.state.gears(), p),
        };
        for (k, motor) in drivetrain.motors.iter().enumerate() {
            motor_partials(motor, k, out.saturation[k], x[c.current(k)], c, &mut d);
            let row = d.electric_torque.row(k).clone_owned();
            let mut torque = d.torque.row_mut(motor.joint);
            torque += row;
        }
        for (k, gear) in drivetrain.gears.iter().enumerate() {
            let deflection = (
                out.gear_deflection[k],
                x[c.qd(gear.rotor)] / gear.ratio - x[c.qd(gear.load)],
                x[c.backlash(k)],
            );
            gear_partials(gear, k, out.contact[k], deflection, c, &mut d);
            let row = d.shaft_torque.row(k).clone_owned();
            let mut rotor = d.torque.row_mut(gear.rotor);
            rotor -= &row / gear.ratio; // T_acopl,rotor = −T_E/N (2.75)
            let mut load = d.torque.row_mut(gear.load);
            load += &row; // T_acopl,load = T_E (2.76)
        }
        for friction in &drivetrain.friction {
            // T_av = −c ω (2.94); a slipping joint's −T_din sign(ω) (2.98) is constant
            d.torque[(friction.joint, c.qd(friction.joint))] -= friction.viscous;
        }
        for spring in &drivetrain.springs {
            d.torque[(spring.joint, c.q(spring.joint))] -= spring.stiffness;
        }
        for j in 0..c.state.dof() {
            d.torque[(j, c.external(j))] += 1.0;
        }
        d
    }
}

/// What the stuck joints contribute: `∂T_outros` and `∂T_as` per coordinate (zero rows for the
/// joints that are not stuck), n × P each.
#[derive(Clone, Debug)]
pub struct StuckPartials {
    pub other_torque: DMatrix<f64>,
    pub dry_friction_torque: DMatrix<f64>,
}

/// The mechanism's side of the linearization at one operating point: `J` and the Jacobians of
/// `τ` (n × P, zero in the columns `τ` does not depend on) at the accelerations it needs.
pub struct MechanicalPartials<'a> {
    pub mass_matrix: &'a DMatrix<f64>,
    /// `∂τ/∂p` at `(q, q̇, q̈, base)`.
    pub at_acceleration: &'a DMatrix<f64>,
    /// `∂τ/∂p` at `(q, q̇, [z_M; 0], base)`, the column-replaced solve's accelerations (only
    /// with stuck joints).
    pub at_held_acceleration: Option<&'a DMatrix<f64>>,
}

/// Solves `A X = B` for a small dense SPD or general `A` (LU with partial pivoting).
fn solve(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    a.clone().lu().solve(b)
}

/// The stuck joints' partials (section 2.4.4, (2.99)-(2.106)), with `M` the moving joints and
/// `S` the stuck ones, from `τ_M(q, q̇, [z_M; 0]) = Ξ'_M` and `T_outros = Ξ'_S − τ_S(…, [z_M; 0])`:
/// `∂z_M = J_MM⁻¹ (∂Ξ'_M − ∂τ_M)`, `∂T_outros = ∂Ξ'_S − ∂τ_S − J_SM ∂z_M`; a held joint's
/// `T_as = −T_outros − c_num ω` gives `∂T_as = −∂T_outros − c_num ∂ω`, a joint breaking away or
/// clipped to `±T_max` a constant `T_as` (zero row).
pub fn stuck_partials(
    drivetrain: &Drivetrain,
    stuck: &[bool],
    rates: &[f64],
    out: &DriveOutputs,
    torque: &DMatrix<f64>,
    mechanics: &MechanicalPartials<'_>,
    c: &Columns,
) -> Option<StuckPartials> {
    let n = c.state.dof();
    let p = c.total();
    let mut result = StuckPartials {
        other_torque: DMatrix::zeros(n, p),
        dry_friction_torque: DMatrix::zeros(n, p),
    };
    let held = mechanics.at_held_acceleration?;
    let moving: Vec<usize> = (0..n).filter(|&j| !stuck[j]).collect();
    let j = mechanics.mass_matrix;
    let residual = torque - held;
    let dz = if moving.is_empty() {
        DMatrix::zeros(0, p)
    } else {
        let jmm = j.select_rows(&moving).select_columns(&moving);
        solve(&jmm, &residual.select_rows(&moving))?
    };
    for s in (0..n).filter(|&s| stuck[s]) {
        let coupling = j.select_rows(&[s]).select_columns(&moving) * &dz;
        let row = residual.row(s) - coupling.row(0);
        result.other_torque.set_row(s, &row);
        let friction = drivetrain.friction.iter().find(|f| f.joint == s)?;
        let c_num = numerical_damping_coefficient(friction);
        let unclipped = -out.other_torque[s] - c_num * rates[s];
        let clipped = unclipped.abs() > friction.static_max;
        if !out.breaking_away[s] && !clipped {
            let mut t_as = -row;
            t_as[c.qd(s)] -= c_num;
            result.dry_friction_torque.set_row(s, &t_as);
        }
    }
    Some(result)
}

/// `J ∂q̈ = ∂Ξ − ∂τ|_{q̈}` (2.121) differentiated, with `∂Ξ = ∂Ξ' + ∂T_as(stuck)`.
pub fn acceleration_partials(
    torque: &DMatrix<f64>,
    stuck: Option<&StuckPartials>,
    mechanics: &MechanicalPartials<'_>,
) -> Option<DMatrix<f64>> {
    let mut rhs = torque - mechanics.at_acceleration;
    if let Some(s) = stuck {
        rhs += &s.dry_friction_torque;
    }
    solve(mechanics.mass_matrix, &rhs)
}
