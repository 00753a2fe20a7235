//! Integration tests of eomgen: one binary, one module per concern.

/// Newton-Euler against a closed form; the backend-comparison helper.
mod newton_euler;
/// Physics identities of Newton-Euler on the gimbal and random trees.
mod identities;
/// Scenario files refused with file, field, value and reason.
mod scenario_errors;
/// Flexible manipulators: scenarios, end frames, energy, compare, generated-vs-NE helper.
mod manipulator;
