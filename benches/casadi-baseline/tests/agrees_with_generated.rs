//! The baseline computes the same functions as the generated Rust: on the gimbal and the chains,
//! at random states and moving-base inputs, every entry of `J` and `f` agrees to 1e-10 relative
//! (both are CasADi's expression graph; only rounding, e.g. gcc's fused multiply-adds, differs).

use eomgen_casadi_baseline::Function;
use eomgen_generated::MODELS;
use eomgen_runtime::BaseMotion;
use nalgebra::{DMatrix, DVector};

/// A small deterministic generator (xorshift), so that this test needs no extra crate.
fn uniform(seed: &mut u64, lo: f64, hi: f64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    lo + (hi - lo) * ((*seed >> 11) as f64 / (1u64 << 53) as f64)
}

#[test]
fn every_module_matches_its_generated_rust() {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    for model in MODELS {
        let mut c = Function::new(model.module).unwrap();
        let n = c.dof();
        let mut rust = (model.construct)(model.parameter_defaults).unwrap();
        assert_eq!(rust.dof(), n, "{}", model.module);
        assert_eq!(
            c.parameter_count(),
            model.parameter_defaults.len(),
            "{}",
            model.module
        );
        let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
        let mut nonzeros = vec![0.0; c.mass_matrix_sparsity().entries.len()];
        let (mut dense, mut bias) = (vec![0.0; n * n], vec![0.0; n]);
        for _ in 0..8 {
            let q: Vec<f64> = (0..n).map(|_| uniform(&mut seed, -3.0, 3.0)).collect();
            let qd: Vec<f64> = (0..n).map(|_| uniform(&mut seed, -2.0, 2.0)).collect();
            let b: [f64; 15] = std::array::from_fn(|_| uniform(&mut seed, -0.5, 0.5));
            rust.mass_matrix_and_bias(&q, &qd, &BaseMotion::from_array(&b), &mut j, &mut f);
            c.call(
                &q,
                &qd,
                &b,
                model.parameter_defaults,
                &mut nonzeros,
                &mut bias,
            );
            c.scatter(&nonzeros, &mut dense);
            let scale = j.amax().max(f.amax()).max(1e-300);
            for r in 0..n {
                for k in 0..n {
                    let d = (dense[r * n + k] - j[(r, k)]).abs();
                    assert!(
                        d <= 1e-10 * scale,
                        "{}: J[{r}][{k}] C {} vs Rust {}",
                        model.module,
                        dense[r * n + k],
                        j[(r, k)]
                    );
                }
                let d = (bias[r] - f[r]).abs();
                assert!(
                    d <= 1e-10 * scale,
                    "{}: f[{r}] C {} vs Rust {}",
                    model.module,
                    bias[r],
                    f[r]
                );
            }
        }
    }
}

#[test]
fn unknown_module_names_the_known_ones() {
    let e = Function::new("nope").err().unwrap();
    assert!(e.0.contains("gimbal_fixed"), "{e}");
}
