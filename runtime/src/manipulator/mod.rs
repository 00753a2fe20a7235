//! Flexible manipulators (flexible-manipulator paper, sections 4-5; `docs/flexible-manipulators.md`):
//! what is specific to the models that `codegen/manipulator` writes.
//!
//! - [`end_frames`]: Cartesian position of each member's end frame (Fig. 6c), as output columns.
//! - [`energy`]: mechanical energy with the elastic joints, `K + U + ½ Σ k θ²`.
//! - [`free_run`]: a scenario without control loops (the paper's Fig. 5 loop with `T_EX` as a
//!   profile), integrated with any method and step over any `Dynamics` backend.
//! - [`linear_modes`]: natural frequencies about the hanging configuration (what sets the step).
//! - [`stability`]: the stability interval of an explicit Runge-Kutta method on the imaginary axis.
//! - [`work_precision`]: one run of a method at a step or tolerance, its cost and its final state.

pub mod end_frames;
pub mod energy;
pub mod free_run;
pub mod linear_modes;
pub mod stability;
pub mod work_precision;

pub use end_frames::{EndFrames, EndFramesError, MemberEnd};
pub use energy::{mechanical_energy, spring_energy};
pub use free_run::{FreeRun, FreeRunError};
pub use linear_modes::natural_frequencies;
pub use stability::imaginary_stability_limit;
pub use work_precision::{Candidate, Outcome, run_candidate, state_error};
