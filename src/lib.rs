//! eomgen: equations of motion for motor-driven tree mechanisms.
//!
//! The library behind the `eomgen` command line and the Python package (`python/`): backends
//! ([`backend`]), evaluation of `J`, `f`, `K`, `U` ([`evaluate`]), running a scenario ([`run`]), linearizing it
//! ([`linearize`]), running a sweep ([`sweep`]) and the output files ([`output`]).
pub use eomgen_runtime as runtime;

pub mod backend;
pub mod eval_input;
pub mod evaluate;
pub mod linearize;
pub mod output;
pub mod run;
pub mod sweep;
