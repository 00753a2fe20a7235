//! Step-size rules of the dry-friction model and of the motors: checked at start-up
//! ([`DriveSystem::check_step_size`]) and along a run ([`DriveSystem::count_inertia_step_rule_breaks`]),
//! and reported (docs/conventions.md "Readings": not silently broken).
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

use super::drive_system::DriveSystem;
use super::friction::numerical_damping_coefficient;
use crate::dynamics::Dynamics;
use crate::system::RhsError;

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

impl<D: Dynamics> DriveSystem<D> {
    /// `J_eff = 1/(J⁻¹)_jj` of joint `j` from the mass matrix of the last evaluation (the Schur
    /// complement of `J` on the joint, the others free): solves `J y = e_j` by the `L D Lᵀ`
    /// factors of `J`.
    fn effective_inertia(&mut self, j: usize, t: f64) -> Result<f64, RhsError> {
        let y = &mut self.scratch_vector;
        y.fill(0.0);
        y[j] = 1.0;
        self.forward
            .solve_in_place(&self.mass_matrix, y)
            .map_err(|_| RhsError::Singular(format!("mass matrix J at t = {t}")))?;
        Ok(1.0 / y[j])
    }

    /// The rules of the dry friction that depend on `J` — the μ rule of (2.104) and the band
    /// rule with the dry-friction deceleration `T_din/J_eff` — at `(t, x)` with the current `J`:
    /// the number broken. For checks along a run (the simulator, at every control period): no
    /// allocation.
    pub fn count_inertia_step_rule_breaks(
        &mut self,
        t: f64,
        x: &[f64],
        step: f64,
    ) -> Result<u32, RhsError> {
        if self.dry.is_empty() {
            return Ok(0);
        }
        self.evaluate(t, x)?;
        let mut broken = 0;
        for e in 0..self.dry.len() {
            let friction = &self.drivetrain.friction[self.dry[e]];
            let (j, c_num) = (friction.joint, numerical_damping_coefficient(friction));
            let (t_din, w_min) = (friction.dynamic, friction.stick_velocity);
            let effective_inertia = self.effective_inertia(j, t)?;
            broken += u32::from(effective_inertia / c_num < NUMERICAL_DAMPING_MARGIN * step);
            broken += u32::from(step * t_din / effective_inertia >= 2.0 * w_min);
        }
        Ok(broken)
    }

    /// Checks the step-size rules at `(t, x)` under the current modes (call after
    /// [`crate::SwitchedSystem::update_modes`]): of the dry friction (μ rule of (2.104) with the
    /// effective inertia, band rule `h|ω̇| < 2ω_min`) and of the motors (`h < L/R`). For
    /// start-up: allocates.
    pub fn check_step_size(
        &mut self,
        t: f64,
        x: &[f64],
        step: f64,
    ) -> Result<Vec<StepWarning>, RhsError> {
        self.evaluate(t, x)?;
        let mut warnings = Vec::new();
        for e in 0..self.dry.len() {
            let k = self.dry[e];
            let j = self.drivetrain.friction[k].joint;
            let name = self.coordinates[j].clone();
            let effective_inertia = self.effective_inertia(j, t)?;
            let friction = &self.drivetrain.friction[k];
            let c_num = numerical_damping_coefficient(friction);
            let time_constant = effective_inertia / c_num;
            if time_constant < NUMERICAL_DAMPING_MARGIN * step {
                warnings.push(StepWarning::NumericalDamping {
                    joint: name.clone(),
                    effective_inertia,
                    numerical_damping: c_num,
                    time_constant,
                    step,
                });
            }
            let w_min = friction.stick_velocity;
            let dry_deceleration = friction.dynamic / effective_inertia;
            if step * dry_deceleration >= 2.0 * w_min {
                warnings.push(StepWarning::StickBand {
                    joint: name.clone(),
                    acceleration: dry_deceleration,
                    stick_velocity: w_min,
                    step,
                    cause: "dry friction T_din / J_eff alone",
                });
            }
            let a = self.out.acceleration[j];
            if step * a.abs() >= 2.0 * w_min {
                warnings.push(StepWarning::StickBand {
                    joint: name,
                    acceleration: a,
                    stick_velocity: w_min,
                    step,
                    cause: "acceleration at the initial state",
                });
            }
        }
        for motor in &self.drivetrain.motors {
            let time_constant = motor.inductance / motor.resistance;
            if time_constant <= step {
                warnings.push(StepWarning::ElectricalTimeConstant {
                    motor: motor.name.clone(),
                    time_constant,
                    step,
                });
            }
        }
        Ok(warnings)
    }
}
