//! Step-size rules of the dry-friction model, checked at start-up and reported (docs/conventions.md
//! "Readings": not silently broken).
//!
//! - μ rule (2.104): the numerical damping `c_numerico = μ T_max/ω_min` decays a stuck joint's
//!   residual rate with time constant `J_eff / c_numerico`, which must be well above the step.
//!   The damping acts through the whole system: `J_eff = 1/(J⁻¹)_ss`, the Schur complement of
//!   `J` on the joint (the other joints free), not only `J_ss` as the thesis writes.
//! - band rule: a per-step stick decision sees the band `|ω| < ω_min` only if one step cannot
//!   jump it, `h |ω̇| < 2 ω_min`; checked with the dry-friction deceleration alone
//!   (`T_din / J_eff`) and with the acceleration at the given state.
//! - electrical rule: a motor's current relaxes with the time constant `L/R` (2.62); an explicit
//!   step longer than it is inaccurate and, beyond about 2 `L/R` (Euler) or 2.8 `L/R` (RK4),
//!   unstable — and a current limiter would hide that instability by clamping the current back
//!   onto `±i_L` at every step. Warned when `h ≥ L/R`.

use std::fmt;

/// `J_eff / c_numerico` must be at least this many steps.
pub const NUMERICAL_DAMPING_MARGIN: f64 = 10.0;

/// A broken step-size rule; the simulator prints these.
#[derive(Clone, Debug, PartialEq)]
pub enum StepWarning {
    /// μ rule (2.104): `J_eff / c_numerico < NUMERICAL_DAMPING_MARGIN · h`.
    NumericalDamping {
        joint: String,
        effective_inertia: f64,
        numerical_damping: f64,
        time_constant: f64,
        step: f64,
    },
    /// band rule: `h |ω̇| ≥ 2 ω_min`; `cause` says which acceleration.
    StickBand {
        joint: String,
        acceleration: f64,
        stick_velocity: f64,
        step: f64,
        cause: &'static str,
    },
    /// electrical rule: `L/R ≤ h` for a motor.
    ElectricalTimeConstant {
        motor: String,
        time_constant: f64,
        step: f64,
    },
}

impl fmt::Display for StepWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepWarning::NumericalDamping {
                joint,
                effective_inertia,
                numerical_damping,
                time_constant,
                step,
            } => write!(
                f,
                "joint {joint}: numerical damping time constant J_eff/c_numerico = {effective_inertia:.4e} kg m2 / {numerical_damping:.4e} N m s/rad = {time_constant:.4e} s \
                 is below {NUMERICAL_DAMPING_MARGIN} steps of {step:e} s (rule for mu, (2.104)); lower mu or the step"
            ),
            StepWarning::StickBand {
                joint,
                acceleration,
                stick_velocity,
                step,
                cause,
            } => write!(
                f,
                "joint {joint}: one step of {step:e} s changes the rate by {:.4e} rad/s ({cause}, |acceleration| = {:.4e} rad/s2), \
                 not less than the stick band 2 omega_min = {:.4e} rad/s; the stick decision can jump the band",
                step * acceleration.abs(),
                acceleration.abs(),
                2.0 * stick_velocity
            ),
            StepWarning::ElectricalTimeConstant {
                motor,
                time_constant,
                step,
            } => write!(
                f,
                "motor {motor}: electrical time constant L/R = {time_constant:.4e} s is not above the step {step:e} s (2.62): \
                 the current is inaccurate or unstable under an explicit step (a current limiter would hide it); lower the step"
            ),
        }
    }
}
