//! A scenario file (docs/scenario-format.md), read as if it were in `scenarios/` so that the
//! shipped models and tables resolve: parsed, resolved, its run set up on Newton-Euler.
#![no_main]

use eomgen_runtime::Scenario;
use eomgen_runtime::scenario::Backend;
use libfuzzer_sys::fuzz_target;

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/fuzz.toml");

fuzz_target!(|text: &str| {
    if let Ok(scenario) = Scenario::from_toml_str(text, PATH) {
        let _ = eomgen::run::ScenarioRun::new(scenario, Backend::NewtonEuler);
    }
});
