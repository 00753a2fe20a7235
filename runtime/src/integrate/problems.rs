//! Test problems with known solutions, shared by the tests and benches: each one states the
//! closed form (or the cited reference value) it is checked against.

use crate::dynamics::{BaseMotion, Dynamics, Energies};
use crate::system::{ModeUpdate, OdeSystem, RhsError, SwitchedSystem};
use nalgebra::{DMatrix, DVector};

/// Problem A of `runtime/data/README.md`: `y' = −y² + sin t`, `y(0) = 1` on `[0, 2]`.
#[derive(Clone, Copy, Debug, Default)]
pub struct ProblemA;

impl ProblemA {
    /// `y(2)`, from mpmath's Taylor-series `odefun` at 60 and 70 digits (agreeing to 2e-62),
    /// as cited in `runtime/data/README.md`; the f64 nearest to
    /// 0.953661621831861437452424066329….
    pub const Y_AT_2: f64 = 0.953_661_621_831_861_437_452_424_066_329;
}

impl OdeSystem for ProblemA {
    fn dimension(&self) -> usize {
        1
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        dx[0] = -x[0] * x[0] + t.sin();
        Ok(())
    }
}

/// Harmonic oscillator `q̈ = −ω² q`, `x = [q, q̇]`: `q(t) = q0 cos ωt + (q̇0/ω) sin ωt`.
#[derive(Clone, Copy, Debug)]
pub struct HarmonicOscillator {
    /// Angular frequency ω (rad/s).
    pub omega: f64,
}

impl HarmonicOscillator {
    /// The exact state at `t` from `x0` at 0.
    pub fn exact(&self, x0: [f64; 2], t: f64) -> [f64; 2] {
        let (s, c) = (self.omega * t).sin_cos();
        let w = self.omega;
        [x0[0] * c + x0[1] / w * s, -x0[0] * w * s + x0[1] * c]
    }
}

impl OdeSystem for HarmonicOscillator {
    fn dimension(&self) -> usize {
        2
    }
    fn second_order_dimension(&self) -> usize {
        1
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        dx[0] = x[1];
        dx[1] = -self.omega * self.omega * x[0];
        Ok(())
    }
}

/// Kepler's problem `q̈ = −q/|q|³` in the plane, `x = [q1, q2, q̇1, q̇2]`. From
/// [`Kepler::initial_state`] (pericentre of an orbit of eccentricity `e`, semi-major axis 1)
/// the period is `2π` and the exact state after one period is the initial one.
#[derive(Clone, Copy, Debug)]
pub struct Kepler;

impl Kepler {
    /// `q = (1 − e, 0)`, `q̇ = (0, sqrt((1 + e)/(1 − e)))` (vis-viva at the pericentre).
    pub fn initial_state(e: f64) -> [f64; 4] {
        [1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()]
    }
}

impl OdeSystem for Kepler {
    fn dimension(&self) -> usize {
        4
    }
    fn second_order_dimension(&self) -> usize {
        2
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let r3 = r2 * r2.sqrt();
        dx[0] = x[2];
        dx[1] = x[3];
        dx[2] = -x[0] / r3;
        dx[3] = -x[1] / r3;
        Ok(())
    }
}

/// The Arenstorf orbit of the restricted three-body problem (earth, moon and a satellite),
/// Hairer–Nørsett–Wanner, *Solving ODEs I*, 2nd ed., section II.0, (0.1)-(0.2):
/// `y1'' = y1 + 2 y2' − μ' (y1 + μ)/D1 − μ (y1 − μ')/D2`,
/// `y2'' = y2 − 2 y1' − μ' y2/D1 − μ y2/D2`, `D1 = ((y1 + μ)² + y2²)^(3/2)`,
/// `D2 = ((y1 − μ')² + y2²)^(3/2)`, `μ = 0.012277471`, `μ' = 1 − μ`; `x = [y1, y2, y1', y2']`.
/// From [`Arenstorf::INITIAL`] the orbit is periodic with period [`Arenstorf::PERIOD`]: the exact
/// state after one period is the initial one. A non-stiff problem whose step must vary by
/// orders of magnitude along the orbit (the satellite passes close to both bodies).
#[derive(Clone, Copy, Debug, Default)]
pub struct Arenstorf;

impl Arenstorf {
    /// `μ`, the moon's share of the mass.
    pub const MU: f64 = 0.012277471;
    /// `y(0) = (0.994, 0)`, `y'(0) = (0, −2.00158510637908252240537862224)` (HNW I, (0.2)).
    #[allow(clippy::excessive_precision)] // the digits of the source; they round to the f64
    pub const INITIAL: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_522_405_378_622_24];
    /// The period `T = 17.0652165601579625588917206249` (HNW I, (0.2)).
    pub const PERIOD: f64 = 17.065_216_560_157_962_558_891_720_624_9;
}

impl OdeSystem for Arenstorf {
    fn dimension(&self) -> usize {
        4
    }
    fn second_order_dimension(&self) -> usize {
        2
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        let (mu, mu1) = (Self::MU, 1.0 - Self::MU);
        let (y1, y2) = (x[0], x[1]);
        let d1 = ((y1 + mu).powi(2) + y2 * y2).powf(1.5);
        let d2 = ((y1 - mu1).powi(2) + y2 * y2).powf(1.5);
        dx[0] = x[2];
        dx[1] = x[3];
        dx[2] = y1 + 2.0 * x[3] - mu1 * (y1 + mu) / d1 - mu * (y1 - mu1) / d2;
        dx[3] = y2 - 2.0 * x[2] - mu1 * y2 / d1 - mu * y2 / d2;
        Ok(())
    }
}

/// Planar double pendulum of two point masses on massless rods, joints about the G y axis,
/// angles `θ1, θ2` absolute from the downward vertical; a closed-form [`Dynamics`] on a fixed
/// base (the base motion is ignored).
///
/// Positions (x horizontal, z up): `p1 = l1 (sin θ1, −cos θ1)`, `p2 = p1 + l2 (sin θ2, −cos θ2)`.
/// With `Δ = θ1 − θ2`:
/// `K = ½ (m1 + m2) l1² θ̇1² + ½ m2 l2² θ̇2² + m2 l1 l2 cos Δ θ̇1 θ̇2`,
/// `U = −(m1 + m2) g l1 cos θ1 − m2 g l2 cos θ2`.
/// So `J = [[(m1 + m2) l1², m2 l1 l2 cos Δ], [m2 l1 l2 cos Δ, m2 l2²]]`. The Lagrange terms
/// without `q̈`: `d/dt ∂K/∂θ̇1 |_{q̈=0} = −m2 l1 l2 sin Δ (θ̇1 − θ̇2) θ̇2`,
/// `∂L/∂θ1 = −m2 l1 l2 sin Δ θ̇1 θ̇2 − (m1 + m2) g l1 sin θ1`, hence
/// `f1 = ∂L/∂θ1 − d/dt ∂K/∂θ̇1 |_{q̈=0} = −m2 l1 l2 sin Δ θ̇2² − (m1 + m2) g l1 sin θ1`;
/// likewise `d/dt ∂K/∂θ̇2 |_{q̈=0} = −m2 l1 l2 sin Δ (θ̇1 − θ̇2) θ̇1`,
/// `∂L/∂θ2 = m2 l1 l2 sin Δ θ̇1 θ̇2 − m2 g l2 sin θ2`, so
/// `f2 = m2 l1 l2 sin Δ θ̇1² − m2 g l2 sin θ2`.
#[derive(Clone, Copy, Debug)]
pub struct DoublePendulum {
    /// Masses `m1, m2` (kg).
    pub masses: [f64; 2],
    /// Rod lengths `l1, l2` (m).
    pub lengths: [f64; 2],
    /// Gravity `g` (m/s²).
    pub gravity: f64,
}

impl Dynamics for DoublePendulum {
    fn dof(&self) -> usize {
        2
    }
    fn mass_matrix_and_bias(
        &mut self,
        q: &[f64],
        qd: &[f64],
        _base: &BaseMotion,
        mass_matrix: &mut DMatrix<f64>,
        bias: &mut DVector<f64>,
    ) {
        let ([m1, m2], [l1, l2], g) = (self.masses, self.lengths, self.gravity);
        let (s, c) = (q[0] - q[1]).sin_cos();
        mass_matrix[(0, 0)] = (m1 + m2) * l1 * l1;
        mass_matrix[(0, 1)] = m2 * l1 * l2 * c;
        mass_matrix[(1, 0)] = m2 * l1 * l2 * c;
        mass_matrix[(1, 1)] = m2 * l2 * l2;
        bias[0] = -m2 * l1 * l2 * s * qd[1] * qd[1] - (m1 + m2) * g * l1 * q[0].sin();
        bias[1] = m2 * l1 * l2 * s * qd[0] * qd[0] - m2 * g * l2 * q[1].sin();
    }
    fn energies(&mut self, q: &[f64], qd: &[f64], _base: &BaseMotion) -> Energies {
        let ([m1, m2], [l1, l2], g) = (self.masses, self.lengths, self.gravity);
        let c = (q[0] - q[1]).cos();
        Energies {
            kinetic: 0.5 * (m1 + m2) * l1 * l1 * qd[0] * qd[0]
                + 0.5 * m2 * l2 * l2 * qd[1] * qd[1]
                + m2 * l1 * l2 * c * qd[0] * qd[1],
            potential: -(m1 + m2) * g * l1 * q[0].cos() - m2 * g * l2 * q[1].cos(),
        }
    }
}

/// A mechanism left to itself: `x = [q, q̇]`, `q̈ = J⁻¹ f` (no generalized torque Ξ, a fixed
/// base motion), `J` factored by Cholesky in preallocated buffers. Conservative when `D` is,
/// so `K + U` is a first integral: the energy-drift test of every integrator runs on it.
#[derive(Clone, Debug)]
pub struct UnforcedMechanism<D> {
    /// The mechanism.
    pub dynamics: D,
    /// The (constant) base motion.
    pub base: BaseMotion,
    mass_matrix: DMatrix<f64>,
    bias: DVector<f64>,
}

impl<D: Dynamics> UnforcedMechanism<D> {
    /// Wraps `dynamics` with buffers for its `n` coordinates.
    pub fn new(dynamics: D, base: BaseMotion) -> UnforcedMechanism<D> {
        let n = dynamics.dof();
        UnforcedMechanism {
            dynamics,
            base,
            mass_matrix: DMatrix::zeros(n, n),
            bias: DVector::zeros(n),
        }
    }

    /// `K + U` at the state `x = [q, q̇]`.
    pub fn energy(&mut self, x: &[f64]) -> f64 {
        let n = self.dynamics.dof();
        let e = self.dynamics.energies(&x[..n], &x[n..2 * n], &self.base);
        e.kinetic + e.potential
    }
}

/// Solves `A y = b` in place (`b` becomes `y`) for symmetric positive definite `A`, which is
/// overwritten by its Cholesky factor `L` (lower triangle, `A = L Lᵀ`).
fn cholesky_solve(a: &mut DMatrix<f64>, b: &mut DVector<f64>) -> Result<(), RhsError> {
    let n = b.len();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0) {
            return Err(RhsError::Singular(format!(
                "mass matrix not positive definite at pivot {j} ({d})"
            )));
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[(i, k)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[(k, i)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    Ok(())
}

impl<D: Dynamics> OdeSystem for UnforcedMechanism<D> {
    fn dimension(&self) -> usize {
        2 * self.dynamics.dof()
    }
    fn second_order_dimension(&self) -> usize {
        self.dynamics.dof()
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        let n = self.dynamics.dof();
        let (q, qd) = (&x[..n], &x[n..2 * n]);
        self.dynamics.mass_matrix_and_bias(
            q,
            qd,
            &self.base,
            &mut self.mass_matrix,
            &mut self.bias,
        );
        cholesky_solve(&mut self.mass_matrix, &mut self.bias)?;
        dx[..n].copy_from_slice(qd);
        dx[n..2 * n].copy_from_slice(self.bias.as_slice());
        Ok(())
    }
}

/// A switch at a known time: `y' = y` (mode "growing") from `y(0) = 1` until `y` reaches 2,
/// then `y' = −y` ("decaying") for good. Exact: the switch is at `t* = ln 2`, after it
/// `y(t) = 2 e^{−(t − ln 2)}`. Event function: `y − 2` while growing, 1 after.
#[derive(Clone, Debug, Default)]
pub struct ThresholdSwitch {
    /// The mode: false while growing.
    pub decaying: bool,
    /// Time at which [`SwitchedSystem::update_modes`] switched the mode.
    pub switched_at: Option<f64>,
}

impl ThresholdSwitch {
    /// The switch time `ln 2`.
    pub const SWITCH_TIME: f64 = std::f64::consts::LN_2;

    /// Exact `y(t)` from `y(0) = 1`.
    pub fn exact(t: f64) -> f64 {
        if t <= Self::SWITCH_TIME {
            t.exp()
        } else {
            2.0 * (-(t - Self::SWITCH_TIME)).exp()
        }
    }
}

impl OdeSystem for ThresholdSwitch {
    fn dimension(&self) -> usize {
        1
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        dx[0] = if self.decaying { -x[0] } else { x[0] };
        Ok(())
    }
}

impl SwitchedSystem for ThresholdSwitch {
    fn update_modes(&mut self, t: f64, x: &mut [f64]) -> ModeUpdate {
        if !self.decaying && x[0] >= 2.0 {
            self.decaying = true;
            self.switched_at = Some(t);
            return ModeUpdate {
                switches: 1,
                state_changed: false,
            };
        }
        ModeUpdate::default()
    }
    fn event_count(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, x: &[f64], g: &mut [f64]) {
        g[0] = if self.decaying { 1.0 } else { x[0] - 2.0 };
    }
}

/// A relay that chatters: `ẋ = −1` while `x ≥ 0`, `ẋ = +1` while `x < 0` (mode chosen before
/// each step). From `x(0) > 0` it reaches 0 at `t = x(0)` and then switches without end
/// (a sliding mode at `x = 0`). Event function: `x` (its sign tells the mode's boundary).
#[derive(Clone, Debug, Default)]
pub struct Relay {
    /// The mode: true while `ẋ = +1`.
    pub rising: bool,
}

impl OdeSystem for Relay {
    fn dimension(&self) -> usize {
        1
    }
    fn derivative(&mut self, _t: f64, _x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        dx[0] = if self.rising { 1.0 } else { -1.0 };
        Ok(())
    }
}

impl SwitchedSystem for Relay {
    fn update_modes(&mut self, _t: f64, x: &mut [f64]) -> ModeUpdate {
        let rising = x[0] < 0.0;
        let switches = (rising != self.rising) as usize;
        self.rising = rising;
        ModeUpdate {
            switches,
            state_changed: false,
        }
    }
    fn event_count(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, x: &[f64], g: &mut [f64]) {
        g[0] = x[0];
    }
}
