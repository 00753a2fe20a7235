//! Every model under `models/` has generated code, and it equals Newton-Euler's `J`, `f`, `K`, `U`
//! to 1e-11 relative over 1000 random cases: random physical parameters (parametric code), random
//! states and random base motion, fixed seed. Fixed-mode code is compared at the default
//! parameters. Failures print the table and the worst case in full.

use eomgen_generated::{GeneratedModel, Mode};
use eomgen_runtime::verify::{self, BackendError, BackendFactory};
use eomgen_runtime::{Dynamics, Model};

use crate::newton_euler::newton_euler_factory;

const CASES: usize = 1000;
const MAX_REL: f64 = 1e-11;

fn models() -> Vec<Model> {
    let dir = format!("{}/models", env!("CARGO_MANIFEST_DIR"));
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    paths.retain(|p| p.extension().is_some_and(|e| e == "toml"));
    paths.sort();
    assert!(!paths.is_empty(), "no model files in {dir}");
    paths
        .iter()
        .map(|p| Model::from_file(p).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

fn generated(model: &Model, mode: Mode) -> &'static GeneratedModel {
    eomgen_generated::find(&model.sha256, mode).unwrap_or_else(|| {
        panic!(
            "{}: no {mode:?} generated code for this file's sha256; run `cargo run --release -- generate`",
            model.source.display()
        )
    })
}

fn generated_factory(
    model: &Model,
    g: &'static GeneratedModel,
) -> impl FnMut(&[f64]) -> Result<Box<dyn Dynamics>, BackendError> {
    let used = model.mechanism_parameters();
    move |values: &[f64]| {
        let params: Vec<f64> = used.iter().map(|&i| values[i]).collect();
        (g.construct)(&params)
            .map(|d| d as Box<dyn Dynamics>)
            .map_err(|e| BackendError::Failed(e.into()))
    }
}

fn assert_within(c: &verify::Comparison) {
    assert!(
        c.max_rel() <= MAX_REL,
        "{} vs {}: max rel {:.3e} > {MAX_REL:e}\n{c}\n{}",
        c.pair.0,
        c.pair.1,
        c.max_rel(),
        c.worst_case_report()
    );
}

#[test]
fn parametric_generated_code_equals_newton_euler_on_every_model() {
    for model in models() {
        let g = generated(&model, Mode::Parametric);
        let mut candidate = generated_factory(&model, g);
        let mut reference = newton_euler_factory(&model);
        let names = ("generated", "newton-euler");
        let c = verify::compare_backends(
            &model,
            names,
            &mut candidate as &mut BackendFactory<'_>,
            &mut reference,
            CASES,
            verify::DEFAULT_SEED,
        )
        .unwrap_or_else(|e| panic!("{}: {e}", model.name));
        assert_within(&c);
    }
}

#[test]
fn fixed_generated_code_equals_newton_euler_at_the_defaults_on_every_model() {
    for model in models() {
        let g = generated(&model, Mode::Fixed);
        let mut candidate = generated_factory(&model, g);
        let mut reference = newton_euler_factory(&model);
        let names = ("generated (fixed)", "newton-euler");
        let c = verify::compare_backends_at_defaults(
            &model,
            names,
            &mut candidate as &mut BackendFactory<'_>,
            &mut reference,
            CASES,
            verify::DEFAULT_SEED,
        )
        .unwrap_or_else(|e| panic!("{}: {e}", model.name));
        assert_within(&c);
    }
}
