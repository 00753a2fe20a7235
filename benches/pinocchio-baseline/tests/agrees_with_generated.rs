//! The baseline computes what it is timed against: on the shipped arm (`models/ur5.toml`) and
//! the bench chains, at random states with the base at rest, Pinocchio's `crba` equals the
//! generated `J` and `rnea(q, q̇, 0)` equals `−f`, every entry to 1e-10 of the largest; and
//! `aba(q, q̇, τ)` equals `J⁻¹ (f + τ)` to 1e-9 relative. Skipped, saying why, where the build
//! has no Pinocchio (`eomgen_pinocchio_baseline::available`).

use std::path::Path;

use eomgen_generated::MODELS;
use eomgen_pinocchio_baseline::{Pinocchio, available};
use eomgen_runtime::{BaseMotion, Model};
use nalgebra::{DMatrix, DVector};

/// splitmix64, so that this test needs no random crate.
fn uniform(seed: &mut u64, lo: f64, hi: f64) -> f64 {
    *seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
}

fn check(module: &str, seed: &mut u64) {
    let generated = MODELS
        .iter()
        .find(|m| m.module == module)
        .unwrap_or_else(|| panic!("no generated module {module}"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let model = Model::from_file(root.join(generated.model_file)).unwrap();
    let mechanism = model.mechanism(&model.default_values()).unwrap();
    let mut pin = Pinocchio::new(&mechanism).unwrap();
    let n = pin.dof();
    let mut rust = (generated.construct)(generated.parameter_defaults).unwrap();
    assert_eq!(rust.dof(), n, "{module}");
    let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
    let (mut m, mut tau) = (vec![0.0; n * n], vec![0.0; n]);
    let mut qdd = vec![0.0; n];
    for case in 0..50 {
        let q: Vec<f64> = (0..n).map(|_| uniform(seed, -3.0, 3.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| uniform(seed, -2.0, 2.0)).collect();
        rust.mass_matrix_and_bias(&q, &qd, &BaseMotion::default(), &mut j, &mut f);
        let scale = j.amax().max(f.amax());
        // crba in its WORLD and LOCAL (default) conventions, both timed by the bench; WORLD
        // first, so that it finds the workspace holding another state's results (the last
        // case's), which it must overwrite
        for (convention, run) in [
            (
                "WORLD",
                Pinocchio::crba_world_rnea as fn(&mut Pinocchio, &[f64], &[f64]),
            ),
            ("LOCAL", Pinocchio::crba_rnea),
        ] {
            run(&mut pin, &q, &qd);
            pin.read(&mut m, &mut tau);
            for r in 0..n {
                for c in 0..n {
                    let (p, g) = (m[r * n + c], j[(r, c)]);
                    assert!(
                        (p - g).abs() <= 1e-10 * scale,
                        "{module} case {case}: J[{r}][{c}] Pinocchio ({convention}) {p:e}, generated {g:e}"
                    );
                }
                assert!(
                    (tau[r] + f[r]).abs() <= 1e-10 * scale,
                    "{module} case {case}: f[{r}] -rnea {:e}, generated {:e}",
                    -tau[r],
                    f[r]
                );
            }
        }
        let torque: Vec<f64> = (0..n).map(|_| uniform(seed, -5.0, 5.0)).collect();
        pin.aba(&q, &qd, &torque, &mut qdd);
        let want = j
            .clone()
            .cholesky()
            .expect("J is positive definite")
            .solve(&(&f + DVector::from_column_slice(&torque)));
        let big = want.amax().max(1.0);
        for r in 0..n {
            assert!(
                (qdd[r] - want[r]).abs() <= 1e-9 * big,
                "{module} case {case}: q̈[{r}] aba {:e}, J⁻¹(f + τ) {:e}",
                qdd[r],
                want[r]
            );
        }
    }
}

#[test]
fn pinocchio_equals_the_generated_code_on_the_arm_and_the_chains() {
    if let Err(why) = available() {
        eprintln!("skipped: {why}");
        return;
    }
    let mut seed = 0x0dd5_eed5u64;
    for module in ["ur5", "ur5_fixed", "chain_4", "chain_24_fixed", "chain_24"] {
        check(module, &mut seed);
    }
}
