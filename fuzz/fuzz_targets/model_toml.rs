//! A model file (docs/model-format.md): parsed, then resolved at its default values. Any input
//! must give a model or an input error, never a panic or a hang.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    if let Ok(model) = eomgen_runtime::Model::from_toml_str(text, "fuzz.toml") {
        let values = model.default_values();
        let _ = model.mechanism(&values);
        let _ = model.drivetrain(&values);
    }
});
