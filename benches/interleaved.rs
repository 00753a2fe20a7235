//! Backends timed side by side in one process, in short interleaved batches, reported as medians
//! of paired ratios with their spread (`benches/README.md`, "Interleaved ratios").
//!
//! Criterion times one backend after another; on a shared machine whose speed drifts between
//! seconds, the ratio of two such figures is noise. Here every round times a short batch of each
//! backend in the order A B C … and then again in the reverse order … C B A (ABBA), so a drift
//! within a round weighs on every backend alike; a backend's time in a round is the mean of its
//! two batches, and its ratio to the group's reference is taken round by round. The report gives
//! the median of those paired ratios and their quartiles and extremes over the rounds.
//!
//! Groups: `J + f` of the gimbal, the chains and the arm against CasADi's C; the gimbal's
//! right-hand side against its `J + f`; `MODEL vs Pinocchio C++` for the arm and the chains
//! against Pinocchio's `crba` + `rnea` (with `aba` and the generated forward dynamics), and
//! `MODEL forward dynamics vs Pinocchio aba` for the modules with the emitted articulated-body
//! `forward_dynamics`, printed as skipped where the build has no Pinocchio
//! (`eomgen-pinocchio-baseline`).
//!
//! ```sh
//! cargo bench --bench interleaved                        # every group, ~1 min
//! cargo bench --bench interleaved -- gimbal              # groups whose name contains "gimbal"
//! cargo bench --bench interleaved -- --markdown out.md   # also write the tables to a file
//! ```

mod support;

use std::hint::black_box;
use std::time::{Duration, Instant};

use eomgen_casadi_baseline::Function as CasadiFunction;
use eomgen_generated as generated;
use eomgen_pinocchio_baseline::Pinocchio;
use eomgen_runtime::forward_dynamics::ForwardDynamics;
use eomgen_runtime::lanes::{BaseMotionX4, F64x4};
use eomgen_runtime::model::Mechanism;
use eomgen_runtime::{
    BaseMotion, Dynamics, Emitted, EmittedModel, NewtonEuler, OdeSystem, SwitchedSystem,
};
use nalgebra::{DMatrix, DVector};
use support::{STATES, State, drive_states, gimbal_drive, model, states};

/// Rounds per group (each round: every backend twice).
const ROUNDS: usize = 41;
/// Target length of one batch.
const BATCH: Duration = Duration::from_micros(500);

/// Untimed calls of every backend of a group before its calibration and rounds. Without it the
/// first group of a run after an idle pause sometimes timed its reference, CasADi's C gimbal, at
/// 1.4–4× its usual time in most rounds while no other backend slowed (benches/README.md, "The
/// bench runs of the fourteenth session").
const WARM_UP: Duration = Duration::from_millis(50);

/// A backend under test: runs `calls` evaluations on the bench's states.
trait Timed {
    fn name(&self) -> &str;
    fn run(&mut self, calls: usize) -> Duration;
}

struct Backend<F: FnMut(usize)> {
    name: &'static str,
    call: F,
}

impl<F: FnMut(usize)> Timed for Backend<F> {
    fn name(&self) -> &str {
        self.name
    }
    fn run(&mut self, calls: usize) -> Duration {
        let start = Instant::now();
        for i in 0..calls {
            (self.call)(i);
        }
        start.elapsed()
    }
}

fn backend<F: FnMut(usize) + 'static>(name: &'static str, call: F) -> Box<dyn Timed> {
    Box::new(Backend { name, call })
}

/// The four states of one call of a four-state function: `q`, `q̇` and the base motion.
type Lanes<const N: usize> = ([F64x4; N], [F64x4; N], BaseMotionX4);

/// A four-state function `call` timed per state: every fourth call evaluates the group of four
/// states it starts (the groups cycled).
fn lanes_backend<const N: usize>(
    name: &'static str,
    groups: Vec<Lanes<N>>,
    mut call: impl FnMut(&[F64x4; N], &[F64x4; N], &BaseMotionX4, &mut [[F64x4; N]; N], &mut [F64x4; N])
    + 'static,
) -> Box<dyn Timed> {
    let (mut j, mut f) = ([[F64x4::ZERO; N]; N], [F64x4::ZERO; N]);
    backend(name, move |i| {
        if i % 4 == 0 {
            let (q, qd, base) = &groups[(i / 4) % groups.len()];
            call(black_box(q), black_box(qd), black_box(base), &mut j, &mut f);
            black_box((&j, &f));
        }
    })
}

/// Calls per batch so that a batch of `b` lasts about [`BATCH`].
fn calibrate(b: &mut dyn Timed) -> usize {
    let mut calls = 16;
    loop {
        let t = b.run(calls);
        if t >= BATCH / 4 || calls > 1 << 24 {
            let per_call = t.as_secs_f64() / calls as f64;
            return ((BATCH.as_secs_f64() / per_call) as usize).max(1);
        }
        calls *= 4;
    }
}

/// Quantile `p` of sorted values (linear interpolation).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let x = p * (sorted.len() - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (x - lo as f64)
}

struct Summary {
    name: String,
    /// Median time per call, ns.
    median_ns: f64,
    /// Paired ratios to the reference: min, 25 %, median, 75 %, max.
    ratio: [f64; 5],
}

/// Times every backend of a group in ABBA rounds; the first backend is the reference.
fn run_group(backends: &mut [Box<dyn Timed>]) -> Vec<Summary> {
    for b in backends.iter_mut() {
        let start = Instant::now();
        while start.elapsed() < WARM_UP {
            b.run(16);
        }
    }
    let calls: Vec<usize> = backends.iter_mut().map(|b| calibrate(b.as_mut())).collect();
    let mut per_call: Vec<Vec<f64>> = vec![Vec::with_capacity(ROUNDS); backends.len()];
    for _ in 0..ROUNDS {
        let mut seconds = vec![0.0; backends.len()];
        let forward: Vec<usize> = (0..backends.len()).collect();
        for &k in forward.iter().chain(forward.iter().rev()) {
            seconds[k] += backends[k].run(calls[k]).as_secs_f64() / (2 * calls[k]) as f64;
        }
        for (k, s) in seconds.into_iter().enumerate() {
            per_call[k].push(s);
        }
    }
    let reference = per_call[0].clone();
    backends
        .iter()
        .zip(&per_call)
        .map(|(b, times)| {
            let mut ratios: Vec<f64> = times.iter().zip(&reference).map(|(t, r)| t / r).collect();
            ratios.sort_by(f64::total_cmp);
            let mut sorted = times.clone();
            sorted.sort_by(f64::total_cmp);
            Summary {
                name: b.name().to_string(),
                median_ns: quantile(&sorted, 0.5) * 1e9,
                ratio: [0.0, 0.25, 0.5, 0.75, 1.0].map(|p| quantile(&ratios, p)),
            }
        })
        .collect()
}

/// A group of backends timed against each other: its name and the backends, the first the
/// reference of the ratios.
type Group = (&'static str, Vec<Box<dyn Timed>>);

/// A parametric generated `J + f`, `$call(params, q, q̇, base, J, f)` at `$params`, on the states
/// `$states` (moved in), as the backend `$name`.
macro_rules! generated_backend {
    ($name:expr, $call:expr, $params:expr, $states:expr) => {{
        let (call, params, s) = ($call, $params, $states);
        let (mut j, mut f) = ([[0.0; N]; N], [0.0; N]);
        backend($name, move |i| {
            let x = &s[i % STATES];
            call(
                black_box(&params),
                black_box(&x.q),
                black_box(&x.qd),
                black_box(&x.base),
                &mut j,
                &mut f,
            );
            black_box((&j, &f));
        })
    }};
}

/// The fixed-mode generated `J + f` of module `$fixed` on the states `$states` (moved in), as the
/// backend `generated_fixed`; with `avx2`, its AVX2 variant as `generated_fixed_avx2` (only where
/// the CPU has AVX2 and FMA).
macro_rules! generated_fixed_backend {
    ($fixed:ident, $states:expr) => {
        fixed_backend(
            "generated_fixed",
            $states,
            generated::$fixed::mass_matrix_and_bias,
        )
    };
    ($fixed:ident, $states:expr, avx2) => {{
        const N: usize = generated::$fixed::DOF;
        let call = |q: &[f64; N], qd: &_, b: &_, j: &mut _, f: &mut _| {
            // SAFETY: the caller checked that the CPU has FMA and AVX2
            unsafe { generated::$fixed::mass_matrix_and_bias_fma(q, qd, b, j, f) }
        };
        fixed_backend("generated_fixed_avx2", $states, call)
    }};
}

/// A fixed module's `J + f`, `call`, on the states `s`.
fn fixed_backend<const N: usize>(
    name: &'static str,
    s: Vec<State<N>>,
    mut call: impl FnMut(&[f64; N], &[f64; N], &BaseMotion, &mut [[f64; N]; N], &mut [f64; N]) + 'static,
) -> Box<dyn Timed> {
    let (mut j, mut f) = ([[0.0; N]; N], [0.0; N]);
    backend(name, move |i| {
        call_at(&mut call, &s[i % STATES], &mut j, &mut f)
    })
}

/// One call of an array-typed `J + f`, `call`, at `x`, its inputs and outputs opaque.
fn call_at<const N: usize>(
    call: &mut impl FnMut(&[f64; N], &[f64; N], &BaseMotion, &mut [[f64; N]; N], &mut [f64; N]),
    x: &State<N>,
    j: &mut [[f64; N]; N],
    f: &mut [f64; N],
) {
    call(black_box(&x.q), black_box(&x.qd), black_box(&x.base), j, f);
    black_box((&*j, &*f));
}

/// One `J + f` call of `dynamics` at `x` through the `Dynamics` trait, its inputs opaque.
fn mass_matrix_and_bias<D: Dynamics, const N: usize>(
    dynamics: &mut D,
    x: &State<N>,
    j: &mut DMatrix<f64>,
    f: &mut DVector<f64>,
) {
    dynamics.mass_matrix_and_bias(black_box(&x.q), black_box(&x.qd), black_box(&x.base), j, f);
}

/// `J` and `f` by `dynamics` through the `Dynamics` trait (nalgebra's storage, as the simulator
/// calls it).
fn dynamics_backend<D: Dynamics + 'static, const N: usize>(
    name: &'static str,
    mut dynamics: D,
    s: Vec<State<N>>,
) -> Box<dyn Timed> {
    let (mut j, mut f) = (DMatrix::zeros(N, N), DVector::zeros(N));
    backend(name, move |i| {
        let x = &s[i % STATES];
        mass_matrix_and_bias(&mut dynamics, x, &mut j, &mut f);
        black_box((&j, &f));
    })
}

/// `J` and `f` of a generated model (parametric and fixed) against CasADi's C of the same
/// functions (the reference) and Newton-Euler.
macro_rules! mass_matrix_and_bias_backends {
    ($name:literal, $module:ident, $model:ident, $fixed:ident) => {{
        const N: usize = generated::$module::DOF;
        let s = states::<N>(0x5eed ^ N as u64);
        let params = generated::$module::Params::default();
        let values = params.to_values();
        let mut list: Vec<Box<dyn Timed>> = Vec::new();
        for (name, module, fixed) in [
            ("casadi_c", stringify!($module), false),
            ("casadi_c_fixed", stringify!($fixed), true),
        ] {
            let mut c = CasadiFunction::new(module).unwrap();
            let mut nonzeros = vec![0.0; c.mass_matrix_sparsity().entries.len()];
            let mut f = [0.0; N];
            let (s, p) = (s.clone(), if fixed { Vec::new() } else { values.to_vec() });
            list.push(backend(name, move |i| {
                let x = &s[i % STATES];
                c.call(
                    black_box(&x.q),
                    black_box(&x.qd),
                    black_box(&x.base_array),
                    black_box(&p),
                    &mut nonzeros,
                    &mut f,
                );
                black_box((&nonzeros, &f));
            }));
        }
        let (s2, s3) = (s.clone(), s.clone());
        // the public function (fused where the CPU has FMA) and the portable variant
        let variants: [(&'static str, fn(&_, &_, &_, &_, &mut _, &mut _)); 2] = [
            ("generated", generated::$module::mass_matrix_and_bias),
            (
                "generated_portable",
                generated::$module::mass_matrix_and_bias_portable,
            ),
        ];
        for (name, call) in variants {
            list.push(generated_backend!(name, call, params, s.clone()));
        }
        // where the public function runs an AVX-512 variant, the AVX2 one beside it
        if eomgen_runtime::fused::avx512_enabled() {
            type Params = generated::$module::Params;
            let avx2 = |p: &Params,
                        q: &[f64; N],
                        qd: &[f64; N],
                        b: &BaseMotion,
                        j: &mut [[f64; N]; N],
                        f: &mut [f64; N]| {
                // SAFETY: `avx512_enabled` implies a CPU with FMA and AVX2
                unsafe { generated::$module::mass_matrix_and_bias_fma(p, q, qd, b, j, f) }
            };
            list.push(generated_backend!(
                "generated_avx2",
                avx2,
                params,
                s.clone()
            ));
        }
        // four states per call (`EmittedModel::mass_matrix_and_bias_x4`: the emitted function,
        // or for the long chains, which have none, four scalar calls), timed per state: every
        // fourth call evaluates the group of four states it starts
        let groups: Vec<_> = (0..STATES / 4)
            .map(|g| {
                let x = |k: usize| &s[4 * g + k];
                let q: [F64x4; N] =
                    std::array::from_fn(|e| F64x4(std::array::from_fn(|k| x(k).q[e])));
                let qd: [F64x4; N] =
                    std::array::from_fn(|e| F64x4(std::array::from_fn(|k| x(k).qd[e])));
                let base = BaseMotionX4::from_motions(&std::array::from_fn(|k| x(k).base));
                (q, qd, base)
            })
            .collect();
        let fixed_groups = groups.clone();
        let emitted = generated::$module::$model { params };
        list.push(lanes_backend(
            "generated_x4",
            groups.clone(),
            move |q, qd, b, j, f| {
                EmittedModel::<N>::mass_matrix_and_bias_x4(black_box(&emitted), q, qd, b, j, f)
            },
        ));
        // where the four-state function may run an AVX-512 variant, its AVX2 one beside it
        if eomgen_runtime::fused::avx512_enabled() {
            let call = move |q: &_, qd: &_, b: &_, j: &mut _, f: &mut _| {
                // SAFETY: `avx512_enabled` implies a CPU with FMA and AVX2
                unsafe { generated::$module::mass_matrix_and_bias_x4_fma(&params, q, qd, b, j, f) }
            };
            list.push(lanes_backend("generated_x4_avx2", groups, call));
        }
        // the same four states through `Dynamics` (row-major buffers, as the Python package's
        // batched evaluation calls it): the module's lanes with their gathering and scattering,
        // or for a module without a four-state function four scalar calls in place
        let rows: Vec<_> = (0..STATES / 4)
            .map(|g| {
                let x = |k: usize| &s[4 * g + k];
                let q: Vec<f64> = (0..4).flat_map(|k| x(k).q).collect();
                let qd: Vec<f64> = (0..4).flat_map(|k| x(k).qd).collect();
                let base: [BaseMotion; 4] = std::array::from_fn(|k| x(k).base);
                (q, qd, base)
            })
            .collect();
        let (mut j4, mut f4) = (vec![0.0; 4 * N * N], vec![0.0; 4 * N]);
        let mut through = Emitted(generated::$module::$model { params });
        list.push(backend("generated_x4_dynamics", move |i| {
            if i % 4 == 0 {
                let (q, qd, base) = &rows[(i / 4) % rows.len()];
                Dynamics::mass_matrix_and_bias_x4(
                    &mut through,
                    black_box(q),
                    black_box(qd),
                    black_box(base),
                    &mut j4,
                    &mut f4,
                );
                black_box((&j4, &f4));
            }
        }));
        list.push(generated_fixed_backend!($fixed, s2.clone()));
        if eomgen_runtime::fused::avx512_enabled() {
            list.push(generated_fixed_backend!($fixed, s2, avx2));
        }
        // the fixed module's four-state function, and where it may run an AVX-512 variant its
        // AVX2 one beside it
        let fixed_x4 = generated::$fixed::mass_matrix_and_bias_x4;
        list.push(lanes_backend(
            "generated_fixed_x4",
            fixed_groups.clone(),
            fixed_x4,
        ));
        if eomgen_runtime::fused::avx512_enabled() {
            let call = |q: &_, qd: &_, b: &_, j: &mut _, f: &mut _| {
                // SAFETY: `avx512_enabled` implies a CPU with FMA and AVX2
                unsafe { generated::$fixed::mass_matrix_and_bias_x4_fma(q, qd, b, j, f) }
            };
            list.push(lanes_backend("generated_fixed_x4_avx2", fixed_groups, call));
        }
        let m = model($name);
        let ne = NewtonEuler::new(m.mechanism(&m.default_values()).unwrap());
        list.push(dynamics_backend("newton_euler", ne, s3));
        (concat!($name, " J + f"), list)
    }};
}

/// Pinocchio's C++ (`crba` + `rnea`, the reference, and `aba`) against the generated code of
/// the same model at a fixed base: `J + f` (public and fixed), and forward dynamics as the
/// simulator does it (`J + f` into the `Dynamics` matrices, then `ForwardDynamics`' `L D Lᵀ`
/// solve of `J q̈ = f + τ`) beside `aba`, and the emitted articulated-body `forward_dynamics`
/// where the module has it (docs/ir.md). Pinocchio's model is built from the model file's
/// numeric tree (`eomgen_pinocchio_baseline`); states are the bench's, with the base at rest.
/// With a second group, forward dynamics alone against `aba`, for the modules that have the
/// emitted `forward_dynamics`. None where the build has no Pinocchio (the reason is printed).
macro_rules! pinocchio_backends {
    ($name:literal, $module:ident, $fixed:ident) => {{
        const N: usize = generated::$module::DOF;
        let mut s = states::<N>(0x5eed ^ N as u64);
        for x in &mut s {
            x.base = BaseMotion::default();
        }
        let m = model($name);
        let mechanism = m.mechanism(&m.default_values()).unwrap();
        match Pinocchio::new(&mechanism) {
            Err(why) => {
                println!("### {} vs Pinocchio C++\n\nskipped: {why}\n", $name);
                Vec::new()
            }
            Ok(mut pin) => {
                let torques: Vec<[f64; N]> = {
                    let mut d = support::Draw(0x7a0 ^ N as u64);
                    (0..STATES)
                        .map(|_| std::array::from_fn(|_| d.uniform(-5.0, 5.0)))
                        .collect()
                };
                let mut list: Vec<Box<dyn Timed>> = Vec::new();
                let s1 = s.clone();
                list.push(backend("pinocchio_crba_rnea", move |i| {
                    let x = &s1[i % STATES];
                    pin.crba_rnea(black_box(&x.q), black_box(&x.qd));
                    black_box(&pin);
                }));
                let mut world = Pinocchio::new(&mechanism).unwrap();
                let s4 = s.clone();
                list.push(backend("pinocchio_crba_world_rnea", move |i| {
                    let x = &s4[i % STATES];
                    world.crba_world_rnea(black_box(&x.q), black_box(&x.qd));
                    black_box(&world);
                }));
                let (s2, s3) = (s.clone(), s.clone());
                let params = generated::$module::Params::default();
                let call = generated::$module::mass_matrix_and_bias;
                list.push(generated_backend!("generated", call, params, s2));
                list.push(generated_fixed_backend!($fixed, s3.clone()));
                if eomgen_runtime::fused::avx512_enabled() {
                    list.push(generated_fixed_backend!($fixed, s3, avx2));
                }
                let g = generated::find(&m.sha256, generated::Mode::Fixed).unwrap();
                list.extend(forward_dynamics_backends(&mechanism, g, &s, &torques));
                let mut groups = vec![(concat!($name, " vs Pinocchio C++"), list)];
                // forward dynamics alone, Pinocchio's `aba` the reference of the paired ratios
                let alone = forward_dynamics_backends(&mechanism, g, &s, &torques);
                if alone.len() == 3 {
                    groups.push((concat!($name, " forward dynamics vs Pinocchio aba"), alone));
                }
                groups
            }
        }
    }};
}

/// Forward dynamics of a fixed-base model three ways, `q̈` from the same states and torques:
/// Pinocchio's `aba` (first), the generated fixed `J + f` through `Dynamics` and the runtime's
/// `L D Lᵀ` solve of `J q̈ = f + τ` (as the simulator does it), and the emitted articulated-body
/// `forward_dynamics` where the module has it (docs/ir.md).
fn forward_dynamics_backends<const N: usize>(
    mechanism: &Mechanism,
    g: &generated::GeneratedModel,
    s: &[State<N>],
    torques: &[[f64; N]],
) -> Vec<Box<dyn Timed>> {
    let mut list: Vec<Box<dyn Timed>> = Vec::new();
    let mut aba = Pinocchio::new(mechanism).unwrap();
    let (s1, t1) = (s.to_vec(), torques.to_vec());
    let mut qdd = [0.0; N];
    list.push(backend("pinocchio_aba", move |i| {
        let x = &s1[i % STATES];
        aba.aba(
            black_box(&x.q),
            black_box(&x.qd),
            black_box(&t1[i % STATES]),
            &mut qdd,
        );
        black_box(&qdd);
    }));
    list.push(solve_backend(
        "generated_fixed + LDLᵀ",
        (g.construct)(&[]).unwrap(),
        s,
        torques,
    ));
    list.extend(direct_backend((g.construct)(&[]).unwrap(), s, torques));
    list
}

/// `q̈` by `dynamics`' `J + f` and the runtime's `L D Lᵀ` solve of `J q̈ = f + τ`, as the
/// simulator's right-hand side does it when it forms `J`.
fn solve_backend<D: Dynamics + 'static, const N: usize>(
    name: &'static str,
    mut dynamics: D,
    s: &[State<N>],
    torques: &[[f64; N]],
) -> Box<dyn Timed> {
    let (s, torques) = (s.to_vec(), torques.to_vec());
    let mut solver = ForwardDynamics::new(N);
    let (mut j, mut f) = (DMatrix::zeros(N, N), DVector::zeros(N));
    let mut accelerations = DVector::zeros(N);
    backend(name, move |i| {
        let x = &s[i % STATES];
        mass_matrix_and_bias(&mut dynamics, x, &mut j, &mut f);
        solver
            .solve(&j, black_box(&torques[i % STATES]), &f, &mut accelerations)
            .unwrap();
        black_box(&accelerations);
    })
}

/// `q̈` by `dynamics`' emitted articulated-body `forward_dynamics` (docs/ir.md), where it has
/// one (else nothing).
fn direct_backend<D: Dynamics + 'static, const N: usize>(
    mut dynamics: D,
    s: &[State<N>],
    torques: &[[f64; N]],
) -> Option<Box<dyn Timed>> {
    let (s, torques) = (s.to_vec(), torques.to_vec());
    let mut qdd = [0.0; N];
    let x = &s[0];
    if !dynamics.forward_dynamics(&x.q, &x.qd, &x.base, &torques[0], &mut qdd) {
        return None;
    }
    Some(backend("generated_fixed forward_dynamics", move |i| {
        let x = &s[i % STATES];
        dynamics.forward_dynamics(
            black_box(&x.q),
            black_box(&x.qd),
            black_box(&x.base),
            black_box(&torques[i % STATES]),
            &mut qdd,
        );
        black_box(&qdd);
    }))
}

/// The gimbal's right-hand side (slipping, by the direct route and with it off; stuck) against
/// its generated `J + f` alone: the split between the equations of motion and everything else a
/// right-hand side does.
fn drive_split() -> (&'static str, Vec<Box<dyn Timed>>) {
    const N: usize = generated::gimbal::DOF;
    let s = states::<N>(0x5eed ^ N as u64);
    let params = generated::gimbal::Params::default();
    let (mut j, mut f) = ([[0.0; N]; N], [0.0; N]);
    let mut list: Vec<Box<dyn Timed>> = vec![backend("generated J + f", move |i| {
        let x = &s[i % STATES];
        generated::gimbal::mass_matrix_and_bias(
            black_box(&params),
            black_box(&x.q),
            black_box(&x.qd),
            black_box(&x.base),
            &mut j,
            &mut f,
        );
        black_box((&j, &f));
    })];
    // the slipping right-hand side also without its direct route (J + f and the solve)
    let cases = [
        ("rhs slipping", false, true),
        ("rhs slipping, direct route off", false, false),
        ("rhs stuck", true, true),
    ];
    for (name, stuck, direct) in cases {
        let mut system = gimbal_drive();
        system.set_direct_forward_dynamics(direct);
        let mut xs = drive_states(&system, stuck, 7);
        system.update_modes(0.0, &mut xs[0]);
        let mut dx = vec![0.0; xs[0].len()];
        list.push(backend(name, move |i| {
            let x = &xs[i % STATES];
            system
                .derivative(black_box(0.3), black_box(x), &mut dx)
                .unwrap();
            black_box(&dx);
        }));
    }
    ("gimbal right-hand side vs J + f", list)
}

/// The gimbal's accelerations `q̈` two ways on the backend the simulator takes for its main job
/// (`gimbal_fixed`), from the same states and torques: its `J + f` and the runtime's `L D Lᵀ`
/// solve (as the right-hand side does it), and the emitted articulated-body
/// `forward_dynamics`; the `J + f` call alone is the reference.
fn gimbal_forward_dynamics() -> (&'static str, Vec<Box<dyn Timed>>) {
    use generated::gimbal_fixed::{DOF as N, GimbalFixed};
    let s = states::<N>(0x5eed ^ N as u64);
    let torques: Vec<[f64; N]> = (0..STATES)
        .map(|k| std::array::from_fn(|j| ((k * N + j) as f64 * 0.37).sin()))
        .collect();
    let alone = dynamics_backend("generated_fixed J + f", Emitted(GimbalFixed), s.clone());
    let mut list = vec![alone];
    let name = "generated_fixed J + f + LDLᵀ";
    list.push(solve_backend(name, Emitted(GimbalFixed), &s, &torques));
    list.extend(direct_backend(Emitted(GimbalFixed), &s, &torques));
    assert_eq!(list.len(), 3, "the gimbal has forward dynamics");
    ("gimbal forward dynamics: J + f + LDLᵀ vs direct", list)
}

/// A scenario's run (setup and rows included, the rows dropped) on the emitted module `model`
/// with the right-hand side's direct route off (the reference: `J + f` and the solve in every
/// evaluation) and on (the default), over `duration` if given, else the scenario's.
fn direct_route_runs<M, const N: usize>(
    model: M,
    scenario: &str,
    duration: Option<f64>,
    names: [&'static str; 2],
) -> Vec<Box<dyn Timed>>
where
    M: EmittedModel<N> + Copy + Send + Sync + 'static,
{
    use eomgen_runtime::simulation::Simulation;
    let path = format!("{}/scenarios/{scenario}", env!("CARGO_MANIFEST_DIR"));
    let mut scenario = eomgen_runtime::Scenario::from_file(path).unwrap();
    scenario.duration = duration.unwrap_or(scenario.duration);
    let [off, on] = names;
    [(off, false), (on, true)]
        .map(|(name, direct)| {
            let scenario = scenario.clone();
            backend(name, move |_| {
                let mut simulation = Simulation::new(&scenario, Emitted(model)).unwrap();
                let system = simulation.system_mut();
                assert_eq!(system.set_direct_forward_dynamics(direct), direct);
                let sink = |row: &[f64]| {
                    black_box(row);
                    Ok(())
                };
                black_box(simulation.run(sink, |_| {}).unwrap());
            })
        })
        .into()
}

/// The flexible pendulum of the manipulator paper (`scenarios/pendulum_t3.toml`: 20
/// coordinates, elastic joints, no dry friction, so no joint is ever stuck) over its first
/// 0.01 s (100 RK4 steps), on the backend the CLI takes (`pendulum_t3_fixed`), by `J + f` and
/// the `L D Lᵀ` solve and by the direct route.
fn pendulum_direct_route() -> (&'static str, Vec<Box<dyn Timed>>) {
    let names = ["run by J + f and the solve", "run by forward_dynamics"];
    let model = generated::pendulum_t3_fixed::PendulumT3Fixed;
    let list = direct_route_runs(model, "pendulum_t3.toml", Some(0.01), names);
    (
        "pendulum_t3 run: J + f and the solve vs the direct route",
        list,
    )
}

/// The whole main job (`scenarios/gimbal_ship_los.toml`, its 5 s) on the CLI's backend
/// (`gimbal_fixed`) with the direct route off and on: what the route takes off a run whose
/// rotors stick at every reversal.
fn main_job_direct_route() -> (&'static str, Vec<Box<dyn Timed>>) {
    let names = ["main job, direct route off", "main job"];
    let model = generated::gimbal_fixed::GimbalFixed;
    let list = direct_route_runs(model, "gimbal_ship_los.toml", None, names);
    ("gimbal main job, whole: direct route off vs on", list)
}

/// Simulated time of one run of the main job in [`main_job_split`], s: 500 RK4 steps.
const MAIN_JOB_STRETCH: f64 = 0.05;

/// The main job (`scenarios/gimbal_ship_los.toml`: RK4, h = 1e-4, the full drivetrain, PID at
/// its zero-order hold, the output rows computed and handed to a sink that drops them) over
/// [`MAIN_JOB_STRETCH`] from its start, setup included, on the backend the CLI takes for it
/// (`gimbal_fixed`), against as many calls of that `J + f` as the run evaluates right-hand
/// sides: the ratio is the run's time over (evaluations × `J + f`). The same run with the
/// right-hand side's direct route off (`J + f` and the solve in every evaluation) shows what the
/// route takes off; the setup (`Simulation::new`) is timed alone as well, to show its share.
fn main_job_split() -> (&'static str, Vec<Box<dyn Timed>>) {
    use eomgen_runtime::simulation::Simulation;
    use generated::gimbal_fixed::{DOF as N, GimbalFixed, mass_matrix_and_bias};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/gimbal_ship_los.toml"
    );
    let mut scenario = eomgen_runtime::Scenario::from_file(path).unwrap();
    scenario.duration = MAIN_JOB_STRETCH;
    let for_setup = scenario.clone();
    let run = move |direct: bool| {
        let mut simulation = Simulation::new(&scenario, Emitted(GimbalFixed)).unwrap();
        simulation.system_mut().set_direct_forward_dynamics(direct);
        let sink = |row: &[f64]| {
            black_box(row);
            Ok(())
        };
        simulation.run(sink, |_| {}).unwrap()
    };
    let evaluations = run(true).stats.rhs_evaluations as usize;
    let without = run.clone();
    let s = states::<N>(0x5eed ^ N as u64);
    let (mut j, mut f) = ([[0.0; N]; N], [0.0; N]);
    let list: Vec<Box<dyn Timed>> = vec![
        backend("evaluations × J + f", move |_| {
            for k in 0..evaluations {
                call_at(&mut mass_matrix_and_bias, &s[k % STATES], &mut j, &mut f);
            }
        }),
        backend("main job", move |_| {
            black_box(run(true));
        }),
        backend("main job, direct route off", move |_| {
            black_box(without(false));
        }),
        backend("its setup alone", move |_| {
            black_box(Simulation::new(&for_setup, Emitted(GimbalFixed)).unwrap());
        }),
    ];
    ("gimbal main job vs its right-hand sides' J + f", list)
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load: Vec<&str> = load.split_whitespace().take(3).collect();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!(
        "{cpu}, {cores} cores, load average {} at the start; RUSTFLAGS = {:?}; generated code: {}",
        load.join(" "),
        option_env!("RUSTFLAGS").unwrap_or(""),
        eomgen_runtime::fused::variant_name()
    )
}

fn table(title: &str, rows: &[Summary]) -> String {
    let mut out = format!(
        "### {title}\n\nreference: `{}`; ratio = time / reference time in the same round\n\n",
        rows[0].name
    );
    out.push_str("| backend | median per call | ratio median | quartiles | min – max |\n");
    out.push_str("| --- | ---: | ---: | ---: | ---: |\n");
    for r in rows {
        let [lo, q1, med, q3, hi] = r.ratio;
        let time = if r.median_ns >= 1000.0 {
            format!("{:.2} µs", r.median_ns / 1000.0)
        } else {
            format!("{:.0} ns", r.median_ns)
        };
        out.push_str(&format!(
            "| `{}` | {time} | {med:.3} | {q1:.3} – {q3:.3} | {lo:.3} – {hi:.3} |\n",
            r.name
        ));
    }
    out
}

fn main() {
    // `cargo bench` passes `--bench`; the rest are group filters and `--markdown PATH`
    let (mut markdown, mut filters) = (None, Vec::new());
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--markdown" => markdown = args.next(),
            flag if flag.starts_with("--") => {}
            _ => filters.push(a),
        }
    }
    let groups: Vec<fn() -> Group> = vec![
        || mass_matrix_and_bias_backends!("gimbal", gimbal, Gimbal, gimbal_fixed),
        || mass_matrix_and_bias_backends!("chain_4", chain_4, Chain4, chain_4_fixed),
        || mass_matrix_and_bias_backends!("chain_8", chain_8, Chain8, chain_8_fixed),
        || mass_matrix_and_bias_backends!("chain_16", chain_16, Chain16, chain_16_fixed),
        || mass_matrix_and_bias_backends!("chain_24", chain_24, Chain24, chain_24_fixed),
        || mass_matrix_and_bias_backends!("ur5", ur5, Ur5, ur5_fixed),
        drive_split,
        gimbal_forward_dynamics,
        pendulum_direct_route,
        main_job_split,
        main_job_direct_route,
    ];
    // Pinocchio C++ against the generated code (skipped, saying so, without the wheel)
    let versus: Vec<fn() -> Vec<Group>> = vec![
        || pinocchio_backends!("ur5", ur5, ur5_fixed),
        || pinocchio_backends!("chain_4", chain_4, chain_4_fixed),
        || pinocchio_backends!("chain_8", chain_8, chain_8_fixed),
        || pinocchio_backends!("chain_16", chain_16, chain_16_fixed),
        || pinocchio_backends!("chain_24", chain_24, chain_24_fixed),
    ];
    let mut report = format!(
        "{ROUNDS} ABBA rounds per group, batches of ~{} µs. Machine: {}\n\n",
        BATCH.as_micros(),
        machine()
    );
    let wanted = |title: &str| filters.is_empty() || filters.iter().any(|f| title.contains(f));
    let mut run = |title: &str, backends: &mut [Box<dyn Timed>]| {
        let text = table(title, &run_group(backends));
        println!("{text}");
        report.push_str(&text);
        report.push('\n');
    };
    for make in groups {
        let (title, mut backends) = make();
        if wanted(title) {
            run(title, &mut backends);
        }
    }
    for make in versus {
        for (title, mut backends) in make() {
            if wanted(title) {
                run(title, &mut backends);
            }
        }
    }
    if let Some(path) = markdown {
        std::fs::write(&path, report).unwrap_or_else(|e| panic!("{path}: {e}"));
        eprintln!("wrote {path}");
    }
}
