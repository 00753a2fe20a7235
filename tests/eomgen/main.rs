//! Integration tests of eomgen: one binary, one module per concern.

/// Regenerating from `models/` reproduces `generated/` byte for byte.
mod freshness;
/// Compiled gimbal modules vs the IR interpreter vs CasADi's reference evaluations.
mod generated_vs_reference;
