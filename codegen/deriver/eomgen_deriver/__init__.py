"""eomgen deriver: model file (TOML) -> Lagrangian equations of motion in CasADi SX -> IR (JSON).

Reads the mechanism part of a model file (docs/model-format.md), derives the mass matrix J and
the bias f of `J q̈ = Ξ + f` (gimbal thesis, chapter 2, (2.7)-(2.54)) and writes the straight-line
IR of docs/ir.md plus CasADi's own C code.

Architecture invariant: shares no code with the Rust runtime (`runtime/src/model.rs`); both parse
the same format independently and the tests hold them to the same messages.
"""

__version__ = "0.1.0"
