//! Integration tests of eomgen: one binary, one module per concern.
mod scenario_errors;
