//! Exact first derivatives of the Newton-Euler inverse dynamics `τ(q, q̇, q̈, base)` by the
//! complex step: `∂τ/∂z · d = Im τ(z + i h d) / h`.
//!
//! The recursion of `runtime/src/newton_euler.rs` uses only `+`, `×`, `sin` and `cos`, all
//! analytic, so evaluating it on `Complex<f64>` with a step `h = 1e-20` along one input gives
//! that input's derivative with a truncation error of order `h² |τ'''|` (far below rounding) and
//! no subtraction, hence no cancellation: exact to rounding, whatever the scale of the input.
//! (Chosen over dual numbers because the maintained dual-number crate, `num-dual`, in its
//! newest release that builds with the project's Rust 1.85 depends on nalgebra 0.33, and the
//! project is on nalgebra 0.35; `Complex<f64>` is nalgebra's own `ComplexField`.)
//!
//! From `τ = J(q) q̈ − f(q, q̇, base)` (2.54):
//! - `∂f/∂q = −∂τ/∂q`, `∂f/∂q̇ = −∂τ/∂q̇`, `∂f/∂base = −∂τ/∂base` at `q̈ = 0`
//!   ([`NewtonEulerDerivatives::bias_jacobian`]);
//! - `∂(J(q) a)/∂q = ∂τ/∂q` at `q̇ = 0`, `q̈ = a`, base at rest and no gravity
//!   ([`NewtonEulerDerivatives::mass_matrix_product_jacobian`]);
//! - at the accelerations `q̈` of a state, `∂τ/∂(q, q̇, base)` is what the linearization of
//!   `J q̈ = Ξ + f` needs: `J ∂q̈ = ∂Ξ − ∂τ` ([`NewtonEulerDerivatives::inverse_dynamics_jacobian`]).

use nalgebra::{Complex, DMatrix};

use crate::dynamics::BaseMotion;
use crate::model::Mechanism;
use crate::newton_euler::{RootMotion, Workspace, inverse_dynamics};

/// The complex step `h`: any value far below `√ε` relative to the inputs gives the same result.
pub const COMPLEX_STEP: f64 = 1e-20;

/// `∂τ/∂q` (n × n), `∂τ/∂q̇` (n × n) and `∂τ/∂base` (n × 15, base inputs in the order of
/// [`BaseMotion::to_array`]) at one `(q, q̇, q̈, base)`.
#[derive(Clone, Debug, PartialEq)]
pub struct InverseDynamicsJacobian {
    pub q: DMatrix<f64>,
    pub qd: DMatrix<f64>,
    pub base: DMatrix<f64>,
}

/// `∂f/∂q`, `∂f/∂q̇`, `∂f/∂base` of the bias `f` (2.54), same shapes as
/// [`InverseDynamicsJacobian`].
pub type BiasJacobian = InverseDynamicsJacobian;

/// Which inputs of `τ` a complex-step pass perturbs.
#[derive(Clone, Copy)]
enum Direction {
    Coordinate(usize),
    Rate(usize),
    Base(usize),
}

/// The complex-step differentiation of Newton-Euler on one mechanism, with its complex
/// workspace (allocated once; each Jacobian allocates only its result).
#[derive(Clone, Debug)]
pub struct NewtonEulerDerivatives {
    mechanism: Mechanism,
    workspace: Workspace<Complex<f64>>,
    q: Vec<Complex<f64>>,
    qd: Vec<Complex<f64>>,
    qdd: Vec<Complex<f64>>,
    tau: Vec<Complex<f64>>,
}

impl NewtonEulerDerivatives {
    pub fn new(mechanism: Mechanism) -> NewtonEulerDerivatives {
        let n = mechanism.bodies.len();
        let zero = vec![Complex::new(0.0, 0.0); n];
        NewtonEulerDerivatives {
            workspace: Workspace::new(&mechanism),
            mechanism,
            q: zero.clone(),
            qd: zero.clone(),
            qdd: zero.clone(),
            tau: zero,
        }
    }

    pub fn mechanism(&self) -> &Mechanism {
        &self.mechanism
    }

    /// `∂τ/∂(q, q̇, base)` at `(q, q̇, q̈, base)`, gravity on: one complex evaluation per input.
    pub fn inverse_dynamics_jacobian(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        base: &BaseMotion,
    ) -> InverseDynamicsJacobian {
        self.jacobian(q, qd, qdd, Some(base))
    }

    /// `∂f/∂q`, `∂f/∂q̇`, `∂f/∂base` at `(q, q̇, base)`: `−∂τ` at `q̈ = 0`.
    pub fn bias_jacobian(&mut self, q: &[f64], qd: &[f64], base: &BaseMotion) -> BiasJacobian {
        let zeros = vec![0.0; q.len()];
        let mut jacobian = self.jacobian(q, qd, &zeros, Some(base));
        jacobian.q.neg_mut();
        jacobian.qd.neg_mut();
        jacobian.base.neg_mut();
        jacobian
    }

    /// `∂(J(q) a)/∂q` (n × n): `∂τ/∂q` at `q̇ = 0`, `q̈ = a`, base at rest, no gravity.
    pub fn mass_matrix_product_jacobian(&mut self, q: &[f64], a: &[f64]) -> DMatrix<f64> {
        let zeros = vec![0.0; q.len()];
        self.jacobian(q, &zeros, a, None).q
    }

    /// The Jacobian of `τ`; `base = None`: the root at rest without gravity (`J` alone).
    fn jacobian(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        base: Option<&BaseMotion>,
    ) -> InverseDynamicsJacobian {
        let n = self.mechanism.bodies.len();
        assert!(
            q.len() == n && qd.len() == n && qdd.len() == n,
            "one entry per coordinate"
        );
        let mut out = InverseDynamicsJacobian {
            q: DMatrix::zeros(n, n),
            qd: DMatrix::zeros(n, n),
            base: DMatrix::zeros(n, 15),
        };
        let base_inputs = base.map(BaseMotion::to_array);
        for k in 0..n {
            self.column(q, qd, qdd, base_inputs.as_ref(), Direction::Coordinate(k));
            self.store(&mut out.q, k);
            self.column(q, qd, qdd, base_inputs.as_ref(), Direction::Rate(k));
            self.store(&mut out.qd, k);
        }
        if base_inputs.is_some() {
            for k in 0..15 {
                self.column(q, qd, qdd, base_inputs.as_ref(), Direction::Base(k));
                self.store(&mut out.base, k);
            }
        }
        out
    }

    /// One complex evaluation of `τ` with the step along `direction`, into `self.tau`.
    fn column(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        base: Option<&[f64; 15]>,
        direction: Direction,
    ) {
        let real = |x: f64| Complex::new(x, 0.0);
        let stepped = |x: f64| Complex::new(x, COMPLEX_STEP);
        for j in 0..q.len() {
            self.q[j] = real(q[j]);
            self.qd[j] = real(qd[j]);
            self.qdd[j] = real(qdd[j]);
        }
        let mut inputs = [Complex::new(0.0, 0.0); 15];
        if let Some(b) = base {
            inputs = b.map(real);
        }
        match direction {
            Direction::Coordinate(k) => self.q[k] = stepped(q[k]),
            Direction::Rate(k) => self.qd[k] = stepped(qd[k]),
            Direction::Base(k) => inputs[k] = stepped(inputs[k].re),
        }
        let root = match base {
            Some(_) => RootMotion::from_base_inputs(&self.mechanism, &inputs),
            None => RootMotion {
                angular_velocity: nalgebra::Vector3::zeros(),
                angular_acceleration: nalgebra::Vector3::zeros(),
                linear_acceleration: nalgebra::Vector3::zeros(),
            },
        };
        inverse_dynamics(
            &self.mechanism,
            &mut self.workspace,
            &self.q,
            &self.qd,
            &self.qdd,
            &root,
            &mut self.tau,
        );
    }

    /// Column `k` of `out` from the imaginary parts of the last evaluation.
    fn store(&self, out: &mut DMatrix<f64>, k: usize) {
        for (i, t) in self.tau.iter().enumerate() {
            out[(i, k)] = t.im / COMPLEX_STEP;
        }
    }
}
