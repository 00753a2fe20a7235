//! eomgen: equations of motion for motor-driven tree mechanisms.
pub use eomgen_runtime as runtime;

pub mod output;
