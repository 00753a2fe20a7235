//! The emitted four-state `mass_matrix_and_bias_x4` (`eomgen_runtime::lanes`): each of its four
//! states gets the bits of the scalar `mass_matrix_and_bias` of the same variant, for every
//! generated module (through `Dynamics`, the variant the process chose), and for the gimbal's
//! portable and FMA variants called by name.

use eomgen::runtime::fused::cpu_has_fma;
use eomgen::runtime::lanes::{BaseMotionX4, F64x4};
use eomgen::runtime::{BaseMotion, Dynamics};
use eomgen_generated::{MODELS, gimbal};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Four random states of `n` coordinates (state-major) and their base motions: angles in
/// [−π, π], rates in [−5, 5], the rest in [−3, 3].
fn random_group(rng: &mut ChaCha8Rng, n: usize) -> (Vec<f64>, Vec<f64>, [BaseMotion; 4]) {
    let pi = std::f64::consts::PI;
    let q = (0..4 * n).map(|_| rng.random_range(-pi..pi)).collect();
    let qd = (0..4 * n).map(|_| rng.random_range(-5.0..5.0)).collect();
    let base = std::array::from_fn(|_| {
        let values: [f64; 15] = std::array::from_fn(|k| match k {
            0..3 => rng.random_range(-pi..pi),
            3..6 => rng.random_range(-5.0..5.0),
            _ => rng.random_range(-3.0..3.0),
        });
        BaseMotion::from_array(&values)
    });
    (q, qd, base)
}

fn assert_same_bits(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (a, b)) in got.iter().zip(want).enumerate() {
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "{what}: entry {k}: {a:e} against {b:e}"
        );
    }
}

#[test]
fn four_states_per_call_equal_four_scalar_calls_bit_for_bit_in_every_module() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for model in MODELS {
        let mut dynamics = (model.construct)(model.parameter_defaults).expect("defaults");
        let n = dynamics.dof();
        let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
        for group in 0..25 {
            let (q, qd, base) = random_group(&mut rng, n);
            let (mut j4, mut f4) = (vec![f64::NAN; 4 * n * n], vec![f64::NAN; 4 * n]);
            dynamics.mass_matrix_and_bias_x4(&q, &qd, &base, &mut j4, &mut f4);
            for k in 0..4 {
                let state = k * n..(k + 1) * n;
                dynamics.mass_matrix_and_bias(
                    &q[state.clone()],
                    &qd[state],
                    &base[k],
                    &mut j,
                    &mut f,
                );
                let what = format!("{} group {group} state {k}", model.module);
                let j_rows: Vec<f64> = (0..n * n).map(|e| j[(e / n, e % n)]).collect();
                assert_same_bits(
                    &format!("{what}: J"),
                    &j4[k * n * n..(k + 1) * n * n],
                    &j_rows,
                );
                assert_same_bits(&format!("{what}: f"), &f4[k * n..(k + 1) * n], f.as_slice());
            }
        }
    }
}

/// The flag by which `Emitted` picks the lanes or four scalar calls in place: since the
/// four-state bodies are in clusters, every shipped module has the four-state function in every
/// variant (the emitter's `FOUR_STATE_OP_LIMIT`, 14 000 operations, above chain_24's 13 250).
/// Checked when the tests compile.
#[test]
fn the_four_state_flags_are_set_where_the_function_is_emitted() {
    use eomgen::runtime::EmittedModel;
    use eomgen_generated::{chain_8, chain_16, chain_24, chain_24_fixed};
    const {
        assert!(<gimbal::Gimbal as EmittedModel<4>>::HAS_FOUR_STATE_FUNCTION);
        assert!(<chain_8::Chain8 as EmittedModel<8>>::HAS_FOUR_STATE_FUNCTION);
        assert!(<chain_16::Chain16 as EmittedModel<16>>::HAS_FOUR_STATE_FUNCTION);
        assert!(<chain_24::Chain24 as EmittedModel<24>>::HAS_FOUR_STATE_FUNCTION);
        assert!(<chain_24_fixed::Chain24Fixed as EmittedModel<24>>::HAS_FOUR_STATE_FUNCTION);
    }
}

/// chain_24_fixed's public four-state function, in clusters (whichever variant this CPU runs)
/// against its public scalar function, in clusters too, lane by lane.
#[test]
fn a_long_chain_four_state_function_gives_every_lane_the_scalar_bits() {
    use eomgen_generated::chain_24_fixed::{DOF, mass_matrix_and_bias, mass_matrix_and_bias_x4};
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for _ in 0..20 {
        let (q, qd, base) = random_group(&mut rng, DOF);
        let (mut j4, mut f4) = ([[F64x4::ZERO; DOF]; DOF], [F64x4::ZERO; DOF]);
        let lanes = (F64x4::gather(&q), F64x4::gather(&qd));
        let base4 = BaseMotionX4::from_motions(&base);
        mass_matrix_and_bias_x4(&lanes.0, &lanes.1, &base4, &mut j4, &mut f4);
        for k in 0..4 {
            let (mut j, mut f) = ([[0.0; DOF]; DOF], [0.0; DOF]);
            let state = |v: &[f64]| -> [f64; DOF] { v[DOF * k..DOF * (k + 1)].try_into().unwrap() };
            mass_matrix_and_bias(&state(&q), &state(&qd), &base[k], &mut j, &mut f);
            let lane_j: Vec<f64> = j4.as_flattened().iter().map(|x| x.0[k]).collect();
            let lane_f: Vec<f64> = f4.iter().map(|x| x.0[k]).collect();
            assert_same_bits(&format!("J lane {k}"), &lane_j, j.as_flattened());
            assert_same_bits(&format!("f lane {k}"), &lane_f, &f);
        }
    }
}

/// The gimbal's lanes of each named variant against the scalar function of that variant.
#[test]
fn gimbal_variants_keep_their_rounding_in_every_lane() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let p = gimbal::Params::default();
    let mut variants: Vec<(&str, Variant)> = vec![(
        "portable",
        (
            gimbal::mass_matrix_and_bias_portable,
            gimbal::mass_matrix_and_bias_x4_portable,
        ),
    )];
    if cpu_has_fma() {
        variants.push(("fma", (fma_scalar, fma_x4)));
    }
    for (name, (scalar, four)) in variants {
        for _ in 0..50 {
            let (q, qd, base) = random_group(&mut rng, 4);
            let (mut j4, mut f4) = ([[F64x4::ZERO; 4]; 4], [F64x4::ZERO; 4]);
            let lanes = (F64x4::gather(&q), F64x4::gather(&qd));
            four(
                &p,
                &lanes.0,
                &lanes.1,
                &BaseMotionX4::from_motions(&base),
                &mut j4,
                &mut f4,
            );
            for k in 0..4 {
                let (mut j, mut f) = ([[0.0; 4]; 4], [0.0; 4]);
                let state = |v: &[f64]| -> [f64; 4] { v[4 * k..4 * k + 4].try_into().unwrap() };
                scalar(&p, &state(&q), &state(&qd), &base[k], &mut j, &mut f);
                let lane_j: Vec<f64> = j4.as_flattened().iter().map(|x| x.0[k]).collect();
                let lane_f: Vec<f64> = f4.iter().map(|x| x.0[k]).collect();
                assert_same_bits(&format!("{name} J lane {k}"), &lane_j, j.as_flattened());
                assert_same_bits(&format!("{name} f lane {k}"), &lane_f, &f);
            }
        }
    }
}

type Scalar =
    fn(&gimbal::Params, &[f64; 4], &[f64; 4], &BaseMotion, &mut [[f64; 4]; 4], &mut [f64; 4]);
type Four = fn(
    &gimbal::Params,
    &[F64x4; 4],
    &[F64x4; 4],
    &BaseMotionX4,
    &mut [[F64x4; 4]; 4],
    &mut [F64x4; 4],
);
type Variant = (Scalar, Four);

fn fma_scalar(
    p: &gimbal::Params,
    q: &[f64; 4],
    qd: &[f64; 4],
    base: &BaseMotion,
    j: &mut [[f64; 4]; 4],
    f: &mut [f64; 4],
) {
    assert!(cpu_has_fma());
    // SAFETY: the CPU has FMA and AVX2 (checked above).
    unsafe { gimbal::mass_matrix_and_bias_fma(p, q, qd, base, j, f) }
}

fn fma_x4(
    p: &gimbal::Params,
    q: &[F64x4; 4],
    qd: &[F64x4; 4],
    base: &BaseMotionX4,
    j: &mut [[F64x4; 4]; 4],
    f: &mut [F64x4; 4],
) {
    assert!(cpu_has_fma());
    // SAFETY: the CPU has FMA and AVX2 (checked above).
    unsafe { gimbal::mass_matrix_and_bias_x4_fma(p, q, qd, base, j, f) }
}
