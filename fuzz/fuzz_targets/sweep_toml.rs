//! A sweep file (docs/sweep-format.md), read as if it were in `scenarios/`: parsed, then its
//! sample 0 built and set up (the check of a sweep worker).
#![no_main]

use eomgen::sweep::{Check, Sweep, SweepRunner};
use libfuzzer_sys::fuzz_target;

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/fuzz.toml");

fuzz_target!(|text: &str| {
    if let Ok(sweep) = Sweep::from_toml_str(text, std::path::Path::new(PATH)) {
        let _ = SweepRunner::new(sweep, Check::FirstSample);
    }
});
