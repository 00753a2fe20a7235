//! An input line of `eomgen eval` (docs/eval.md) for the gimbal model: parsed and checked, then
//! evaluated on Newton-Euler.
#![no_main]

use std::sync::OnceLock;

use eomgen::eval_input::parse_line;
use eomgen::evaluate::Evaluator;
use eomgen_runtime::{Backend, Model};
use libfuzzer_sys::fuzz_target;

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/gimbal.toml");

fn model() -> &'static Model {
    static MODEL_ONCE: OnceLock<Model> = OnceLock::new();
    MODEL_ONCE.get_or_init(|| Model::from_file(MODEL).expect("the shipped gimbal model loads"))
}

fuzz_target!(|text: &str| {
    let model = model();
    if let Ok(r) = parse_line(model, text, 1, false) {
        let mut evaluator = Evaluator::new(model, Backend::NewtonEuler, false).unwrap();
        let _ = evaluator.mass_matrix_and_bias(&r.q, &r.qd, &r.base, &r.parameters);
    }
});
