//! Test support for the drivetrain tests: analytic mechanisms, simple input sources, builders,
//! and a fixed-step RK4 loop under the thesis policy (modes updated before every step).
#![allow(dead_code)]

use eomgen_runtime::drivetrain::DriveSystem;
use eomgen_runtime::model::{Drivetrain, Gear, JointFriction, Motor};
use eomgen_runtime::{
    BaseMotion, BaseMotionSource, Dynamics, Energies, NoTorque, OdeSystem, RhsError,
    SwitchedSystem, TorqueSource,
};
use nalgebra::{DMatrix, DVector};

/// A mechanism with a constant mass matrix and zero bias: `J q̈ = Ξ`.
#[derive(Clone, Debug)]
pub struct ConstantMassMatrix {
    pub mass_matrix: DMatrix<f64>,
}

impl ConstantMassMatrix {
    pub fn diagonal(inertias: &[f64]) -> ConstantMassMatrix {
        ConstantMassMatrix {
            mass_matrix: DMatrix::from_diagonal(&DVector::from_column_slice(inertias)),
        }
    }
    /// From rows.
    pub fn rows(n: usize, entries: &[f64]) -> ConstantMassMatrix {
        ConstantMassMatrix {
            mass_matrix: DMatrix::from_row_slice(n, n, entries),
        }
    }
}

impl Dynamics for ConstantMassMatrix {
    fn dof(&self) -> usize {
        self.mass_matrix.nrows()
    }
    fn mass_matrix_and_bias(
        &mut self,
        _q: &[f64],
        _qd: &[f64],
        _base: &BaseMotion,
        j: &mut DMatrix<f64>,
        f: &mut DVector<f64>,
    ) {
        j.copy_from(&self.mass_matrix);
        f.fill(0.0);
    }
    fn energies(&mut self, _q: &[f64], qd: &[f64], _base: &BaseMotion) -> Energies {
        let v = DVector::from_column_slice(qd);
        Energies {
            kinetic: 0.5 * v.dot(&(&self.mass_matrix * &v)),
            potential: 0.0,
        }
    }
}

/// External torques `offset + slope t` per joint (at most 4 joints).
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearTorque {
    pub offset: [f64; 4],
    pub slope: [f64; 4],
}

impl TorqueSource for LinearTorque {
    fn torques(&self, t: f64, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.offset[j] + self.slope[j] * t;
        }
    }
}

pub fn motor(joint: usize, current_limit: Option<f64>) -> Motor {
    Motor {
        name: format!("M{joint}"),
        joint,
        resistance: 2.0,
        inductance: 1e-3,
        torque_constant: 0.05,
        back_emf_constant: 0.05,
        current_limit,
        voltage_limit: None,
    }
}

pub fn gear(
    rotor: usize,
    load: usize,
    ratio: f64,
    stiffness: f64,
    damping: f64,
    backlash: f64,
) -> Gear {
    Gear {
        name: format!("G{rotor}{load}"),
        rotor,
        load,
        ratio,
        stiffness,
        damping,
        backlash,
    }
}

pub fn friction(
    joint: usize,
    viscous: f64,
    dynamic: f64,
    static_max: f64,
    stick_velocity: f64,
    mu: f64,
) -> JointFriction {
    JointFriction {
        joint,
        viscous,
        dynamic,
        static_max,
        stick_velocity,
        numerical_damping: mu,
    }
}

pub fn system(
    dynamics: ConstantMassMatrix,
    drivetrain: Drivetrain,
    torque: Box<dyn TorqueSource>,
) -> DriveSystem<ConstantMassMatrix> {
    let n = dynamics.dof();
    let names = (0..n).map(|j| format!("q{j}")).collect();
    DriveSystem::new(
        dynamics,
        drivetrain,
        names,
        Box::new(BaseMotion::FIXED) as Box<dyn BaseMotionSource>,
        torque,
    )
    .unwrap()
}

pub fn no_torque() -> Box<dyn TorqueSource> {
    Box::new(NoTorque)
}

/// Fixed-step classical RK4 with preallocated stages.
pub struct Rk4 {
    k: [Vec<f64>; 4],
    stage: Vec<f64>,
}

impl Rk4 {
    pub fn new(dimension: usize) -> Rk4 {
        Rk4 {
            k: std::array::from_fn(|_| vec![0.0; dimension]),
            stage: vec![0.0; dimension],
        }
    }

    /// One step of size `h` from `(t, x)`, modes held.
    pub fn step<S: OdeSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &mut [f64],
        h: f64,
    ) -> Result<(), RhsError> {
        let n = x.len();
        let [k1, k2, k3, k4] = &mut self.k;
        sys.derivative(t, x, k1)?;
        for i in 0..n {
            self.stage[i] = x[i] + 0.5 * h * k1[i];
        }
        sys.derivative(t + 0.5 * h, &self.stage, k2)?;
        for i in 0..n {
            self.stage[i] = x[i] + 0.5 * h * k2[i];
        }
        sys.derivative(t + 0.5 * h, &self.stage, k3)?;
        for i in 0..n {
            self.stage[i] = x[i] + h * k3[i];
        }
        sys.derivative(t + h, &self.stage, k4)?;
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }
}

/// Runs `steps` RK4 steps of size `h` from `t = 0` under the thesis policy: before each step
/// `update_modes` (which may project the state), then `observe(k, t_k, x, sys)` with the state
/// and modes the step starts from, then the step. `observe` is called once more at the end.
pub fn run<S: SwitchedSystem>(
    sys: &mut S,
    x: &mut [f64],
    h: f64,
    steps: usize,
    mut observe: impl FnMut(usize, f64, &[f64], &mut S),
) {
    let mut rk = Rk4::new(x.len());
    for k in 0..steps {
        let t = k as f64 * h;
        sys.update_modes(t, x);
        observe(k, t, x, sys);
        rk.step(sys, t, x, h)
            .unwrap_or_else(|e| panic!("RK4 step at t = {t}: {e}"));
    }
    let t = steps as f64 * h;
    sys.update_modes(t, x);
    observe(steps, t, x, sys);
}
