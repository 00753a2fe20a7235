//! Criterion benches of the equations of motion and the drivetrain (issue 7; `benches/README.md`).
//!
//! Groups are named `model/function`; each bench function is one backend or variant. Inputs are
//! drawn before timing: 16 distinct states (and moving-base inputs) cycled through, so that no
//! backend is timed on one memorized state; every input and output passes `black_box`.
//!
//! In-run baselines: CasADi's own generated C (`eomgen-casadi-baseline`, gcc `-O3 -march=native`)
//! and Pinocchio's C++ `crba` + `rnea` and `aba` (`eomgen-pinocchio-baseline`, the same flags).

mod support;

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, criterion_group, criterion_main};
use eomgen_casadi_baseline::Function as CasadiFunction;
use eomgen_codegen::interp::IrDynamics;
use eomgen_generated as generated;
use eomgen_pinocchio_baseline::Pinocchio;
use eomgen_runtime::integrate::tableau::{RK4, RK10};
use eomgen_runtime::integrate::{ExplicitRk, Integrator, IntervalSettings, Method, Stats};
use eomgen_runtime::{Dynamics, Model, NewtonEuler, SwitchedSystem};
use nalgebra::{DMatrix, DVector};
use support::{STATES, State, drive_states, gimbal_drive, ir, model, states};

/// Benches a [`Dynamics`] through the trait (Newton-Euler, the interpreter).
fn bench_dynamics<const N: usize>(
    group: &mut BenchmarkGroup<WallTime>,
    name: &str,
    dynamics: &mut dyn Dynamics,
    states: &[State<N>],
) {
    let (mut j, mut f) = (DMatrix::zeros(N, N), DVector::zeros(N));
    let mut i = 0;
    group.bench_function(name, |b| {
        b.iter(|| {
            let s = &states[i % STATES];
            i += 1;
            dynamics.mass_matrix_and_bias(
                black_box(&s.q),
                black_box(&s.qd),
                black_box(&s.base),
                &mut j,
                &mut f,
            );
            black_box((&j, &f));
        })
    });
}

/// Benches CasADi's C code of `module` at parameter values `params` (IR order).
fn bench_casadi<const N: usize>(
    group: &mut BenchmarkGroup<WallTime>,
    name: &str,
    module: &str,
    params: &[f64],
    states: &[State<N>],
) {
    let mut c = CasadiFunction::new(module).unwrap();
    let mut nonzeros = vec![0.0; c.mass_matrix_sparsity().entries.len()];
    let mut f = [0.0; N];
    let mut i = 0;
    group.bench_function(name, |b| {
        b.iter(|| {
            let s = &states[i % STATES];
            i += 1;
            c.call(
                black_box(&s.q),
                black_box(&s.qd),
                black_box(&s.base_array),
                black_box(params),
                &mut nonzeros,
                &mut f,
            );
            black_box((&nonzeros, &f));
        })
    });
}

/// Pinocchio's C++ on the model (fixed base: the states' base motion is not used, which does not
/// change the straight-line work of the generated code): `crba` + `rnea` (what `J + f` is), and
/// `aba`. Skipped, saying why, where the build has no Pinocchio.
fn bench_pinocchio<const N: usize>(
    group: &mut BenchmarkGroup<WallTime>,
    model: &Model,
    states: &[State<N>],
) {
    let mechanism = model.mechanism(&model.default_values()).unwrap();
    let mut pin = match Pinocchio::new(&mechanism) {
        Ok(p) => p,
        Err(why) => {
            eprintln!("{}: Pinocchio benches skipped: {why}", model.name);
            return;
        }
    };
    let mut i = 0;
    group.bench_function("pinocchio_crba_rnea", |b| {
        b.iter(|| {
            let s = &states[i % STATES];
            i += 1;
            pin.crba_rnea(black_box(&s.q), black_box(&s.qd));
            black_box(&pin);
        })
    });
    let mut qdd = [0.0; N];
    group.bench_function("pinocchio_aba", |b| {
        b.iter(|| {
            let s = &states[i % STATES];
            i += 1;
            // the rates as torques: any numbers of the right size serve
            pin.aba(
                black_box(&s.q),
                black_box(&s.qd),
                black_box(&s.qd),
                &mut qdd,
            );
            black_box(&qdd);
        })
    });
}

/// `J` and `f` of `$module` (parametric) and `${module}_fixed` against Newton-Euler and CasADi's
/// C code; the gimbal adds the IR interpreter.
macro_rules! mass_matrix_and_bias_group {
    ($c:expr, $name:literal, $module:ident, $fixed:ident, $interpreter:expr) => {{
        const N: usize = generated::$module::DOF;
        let states = states::<N>(0x5eed ^ N as u64);
        let mut group = $c.benchmark_group(concat!($name, "/mass_matrix_and_bias"));
        let params = generated::$module::Params::default();
        let (mut j, mut f) = ([[0.0; N]; N], [0.0; N]);
        let mut i = 0;
        group.bench_function("generated", |b| {
            b.iter(|| {
                let s = &states[i % STATES];
                i += 1;
                generated::$module::mass_matrix_and_bias(
                    black_box(&params),
                    black_box(&s.q),
                    black_box(&s.qd),
                    black_box(&s.base),
                    &mut j,
                    &mut f,
                );
                black_box((&j, &f));
            })
        });
        group.bench_function("generated_fixed", |b| {
            b.iter(|| {
                let s = &states[i % STATES];
                i += 1;
                generated::$fixed::mass_matrix_and_bias(
                    black_box(&s.q),
                    black_box(&s.qd),
                    black_box(&s.base),
                    &mut j,
                    &mut f,
                );
                black_box((&j, &f));
            })
        });
        let m = model($name);
        let mut newton_euler = NewtonEuler::new(m.mechanism(&m.default_values()).unwrap());
        bench_dynamics(&mut group, "newton_euler", &mut newton_euler, &states);
        if $interpreter {
            let mut interpreter = IrDynamics::new(&ir(stringify!($module)));
            bench_dynamics(&mut group, "interpreter", &mut interpreter, &states);
        }
        bench_casadi(
            &mut group,
            "casadi_c",
            stringify!($module),
            &params.to_values(),
            &states,
        );
        bench_casadi(
            &mut group,
            "casadi_c_fixed",
            stringify!($fixed),
            &[],
            &states,
        );
        bench_pinocchio(&mut group, &m, &states);
        group.finish();
    }};
}

fn gimbal_mass_matrix_and_bias(c: &mut Criterion) {
    mass_matrix_and_bias_group!(c, "gimbal", gimbal, gimbal_fixed, true);
}

fn chains_mass_matrix_and_bias(c: &mut Criterion) {
    mass_matrix_and_bias_group!(c, "chain_4", chain_4, chain_4_fixed, false);
    mass_matrix_and_bias_group!(c, "chain_8", chain_8, chain_8_fixed, false);
    mass_matrix_and_bias_group!(c, "chain_16", chain_16, chain_16_fixed, false);
    mass_matrix_and_bias_group!(c, "chain_24", chain_24, chain_24_fixed, false);
}

fn arm_mass_matrix_and_bias(c: &mut Criterion) {
    mass_matrix_and_bias_group!(c, "ur5", ur5, ur5_fixed, false);
}

fn gimbal_drivetrain(c: &mut Criterion) {
    let mut group = c.benchmark_group("gimbal/drive_rhs");
    for (name, stuck) in [("slipping", false), ("stuck", true)] {
        let mut system = gimbal_drive();
        let mut states = drive_states(&system, stuck, 7);
        system.update_modes(0.0, &mut states[0]);
        assert_eq!(
            system.modes().stuck,
            [false, stuck, false, stuck],
            "stuck set of the {name} states"
        );
        let mut dx = vec![0.0; states[0].len()];
        let mut i = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                let x = &states[i % STATES];
                i += 1;
                system.derivative_checked(black_box(0.3), black_box(x), &mut dx);
                black_box(&dx);
            })
        });
    }
    group.finish();

    for (group_name, tableau) in [("gimbal/rk4_step", RK4), ("gimbal/rk10_step", RK10)] {
        let mut group = c.benchmark_group(group_name);
        let mut system = gimbal_drive();
        let states = drive_states(&system, true, 11);
        let mut rk = ExplicitRk::new(tableau, states[0].len());
        let (mut x, mut out) = (states[0].clone(), states[0].clone());
        let mut stats = Stats::default();
        let mut i = 0;
        // one step as the integrator takes it: decide the modes, then the stages and the update
        group.bench_function("generated", |b| {
            b.iter(|| {
                x.copy_from_slice(&states[i % STATES]);
                i += 1;
                system.update_modes(0.3, &mut x);
                rk.step(
                    &mut system,
                    black_box(0.3),
                    black_box(1e-4),
                    black_box(&x),
                    &mut out,
                    &mut stats,
                )
                .unwrap();
                black_box(&out);
            })
        });
        group.finish();
    }
}

/// 1 s of the gimbal: RK4, h = 1e-4, the thesis switching policy, full drivetrain, moving base,
/// fixed voltages (no controller), from rest with both rotors in the stuck set.
fn gimbal_simulate(c: &mut Criterion) {
    let mut group = c.benchmark_group("gimbal/simulate_1s");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    let mut system = gimbal_drive();
    let x0 = system.initial_state(&[0.0; 4], &[0.0; 4]);
    let mut integrator = Integrator::new(Method::Rk4, x0.len(), system.event_count()).unwrap();
    let mut x = x0.clone();
    group.bench_function("generated_rk4", |b| {
        b.iter(|| {
            x.copy_from_slice(&x0);
            let mut stats = Stats::default();
            integrator
                .integrate(
                    &mut system,
                    IntervalSettings::new(0.0, 1.0, 1e-4),
                    &mut x,
                    &mut stats,
                    |_| {},
                )
                .unwrap();
            black_box((&x, stats.steps));
        })
    });
    group.finish();
}

/// Unwraps a right-hand side that must succeed on the bench states.
trait CheckedDerivative {
    fn derivative_checked(&mut self, t: f64, x: &[f64], dx: &mut [f64]);
}

impl<S: eomgen_runtime::OdeSystem> CheckedDerivative for S {
    #[inline]
    fn derivative_checked(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.derivative(t, x, dx).unwrap();
    }
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50)
}

criterion_group! {
    name = benches;
    config = config();
    targets = gimbal_mass_matrix_and_bias, gimbal_drivetrain, gimbal_simulate, chains_mass_matrix_and_bias,
        arm_mass_matrix_and_bias
}
criterion_main!(benches);
