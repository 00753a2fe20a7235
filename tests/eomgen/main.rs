//! Integration tests of eomgen: one binary, one module per concern.

/// The simulator's direct route to q̈ (the emitted forward dynamics) against J + f and a solve.
mod direct_forward_dynamics;
/// The Python package's build resolves the features of the test build (no second compile).
mod feature_parity;
/// The emitted four-state functions against four scalar calls, bit for bit.
mod four_states;
/// `eomgen generate` on a bad model: exit status 2, nothing written.
mod generate_errors;
/// The emitted derivatives of the gimbal against CasADi, the interpreter and the complex step.
mod generated_derivatives;
/// The emitted forward dynamics (articulated-body algorithm) against a solve with `J`.
mod generated_forward_dynamics;
/// Generated code of every model in models/ against Newton-Euler, 1000 random cases.
mod generated_vs_newton_euler;
/// Compiled gimbal modules vs the IR interpreter vs CasADi's reference evaluations.
mod generated_vs_reference;
/// Energy drift of every integrator on the conservative generated gimbal.
mod gimbal_energy_drift;
/// Held-out models and scenarios written from the format docs only (tests/heldout/).
mod heldout;
/// Physics identities of Newton-Euler on the gimbal and random trees.
mod identities;
/// `eomgen import`: URDF files to model files, refusals.
mod import;
/// `eomgen linearize`: closed forms, held-out operating points against finite differences, bad input.
mod linearize;
/// Flexible manipulators: scenarios, end frames, energy, compare, generated-vs-NE helper.
mod manipulator;
/// Seeded mutations of every input format: no panic, no hang, a result or a named input error.
mod mutations;
/// Newton-Euler against a closed form; the backend-comparison helper.
mod newton_euler;
/// Outputs: same file by any spelling, no final file on a late failure, SIGINT/SIGTERM.
mod outputs;
/// `eomgen generate` on every model file of the repository and on random valid trees.
mod random_trees;
/// Scenario files refused with file, field, value and reason.
mod scenario_errors;
/// `eomgen simulate`: shipped scenarios, determinism, closed-form drivetrain cases, the ZOH.
mod simulate;
/// `eomgen simulate` on bad input (exit 2, nothing written) and on a blow-up (exit 1, partial file).
mod simulate_errors;
/// Helpers of the `eomgen simulate` tests.
mod simulate_support;
/// `eomgen sweep`: equal tables on 1 and 2 threads, a sample against simulate, blow-ups, resume, bad files.
mod sweep;
/// The repository stands alone: no absolute paths, no outside citations, cited paths exist.
mod tidy;
/// The shipped UR5: its geared scenario model carries the same links, and the pick scenario tracks.
mod ur5_scenario;
