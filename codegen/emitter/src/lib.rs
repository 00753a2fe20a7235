//! The eomgen IR (`docs/ir.md`) and everything that reads it.
//!
//! - [`ir`]: serde types of schema `eomgen-ir/1`, loading with validation.
//! - [`interp`]: the IR interpreter ([`interp::IrFunction`], [`interp::IrDynamics`]).
//! - [`plan`]: value numbering, dead-op removal and `sin_cos` fusion; the emitted op count.
//! - [`clusters`]: the scalar `J + f` split by the columns of `J` and `f` it computes.
//! - [`rounding`]: a rounding-error bound of each output, for the emitter's self-check.
//! - [`emit`]: the Rust emitter (`quote!` + `prettyplease`) and the registry `lib.rs`.

pub mod clusters;
pub mod emit;
pub mod interp;
pub mod ir;
pub mod plan;
pub mod rounding;

pub use emit::{EmitError, EmittedModule, OpCount, emit_module, emit_registry};
pub use interp::{IrDynamics, IrFunction};
pub use ir::{IrError, IrFile, Mode};
