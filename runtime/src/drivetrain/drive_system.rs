//! The whole drivetrain around a mechanism: state, modes, torques and the right-hand side
//! (2.117)-(2.141), with the stick-slip procedure of section 2.4.4.
//!
//! State `x = [q, q̇, i (one per motor, model order), θ_b (one per gear, model order)]`.
//! `Ξ = T_ele + T_acopl + T_av + T_as + T_spring + T_ext` (2.55)-(2.58); `q̈ = J⁻¹(Ξ + f)` (2.121).

use nalgebra::{DMatrix, DVector};

use super::base_motion_cache::BaseMotionCache;
use super::friction::{
    has_dry_friction, is_stuck, numerical_damping_coefficient, slip_torque, stuck_torque,
    viscous_torque,
};
use super::gear::{
    Contact, contact_event, contact_from_state, decide_contact, gear_deflection,
    shaft_torque_and_backlash_rate,
};
use super::linear_solve::solve_in_place;
use super::motor::{
    Saturation, decide_saturation, electric_torque_and_current_rate, saturate_voltage,
    saturation_event, saturation_from_state,
};
use super::step_checks::{NUMERICAL_DAMPING_MARGIN, StepWarning};
use super::stuck_solve::solve_with_stuck_joints;
use crate::dynamics::{BaseMotion, Dynamics};
use crate::forward_dynamics::ForwardDynamics;
use crate::inputs::{BaseMotionSource, TorqueSource};
use crate::integrate::SwitchingPolicy;
use crate::model::{Drivetrain, InputError, Model};
use crate::system::{ModeUpdate, OdeSystem, RhsError, SwitchedSystem};

/// A drivetrain that does not fit the mechanism it is put on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DriveSetupError {
    #[error(transparent)]
    Model(#[from] InputError),
    #[error("drivetrain: {0}")]
    Mismatch(String),
}

/// The modes of the switching elements, decided at the start of each step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Modes {
    /// Per coordinate: stuck (`|ω| < ω_min`, dry friction only), section 2.4.4.
    pub stuck: Vec<bool>,
    /// Per motor: the current limiter's mode, (2.63)-(2.69).
    pub saturation: Vec<Saturation>,
    /// Per gear: the backlash contact side, (2.81).
    pub contact: Vec<Contact>,
    /// Per coordinate: a stuck joint breaking away (`|T_outros| > T_max`, (2.99)) at the
    /// state of the last mode decision (`located` policy only; else false).
    pub breaking_away: Vec<bool>,
}

/// Every torque and rate of the drivetrain at one state (under the current modes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DriveOutputs {
    /// Per motor: `T_ele`, N m (2.59), (2.64), (2.69).
    #[doc(alias = "T_ele")]
    pub electric_torque: Vec<f64>,
    /// Per motor: `di/dt`, A/s (2.62); 0 while saturated.
    pub current_rate: Vec<f64>,
    /// Per gear: `θ_d`, rad (2.79).
    #[doc(alias = "theta_d")]
    pub gear_deflection: Vec<f64>,
    /// Per gear: `T_E`, N m (2.77).
    #[doc(alias = "T_E")]
    pub shaft_torque: Vec<f64>,
    /// Per gear: `θ̇_b`, rad/s (2.81).
    pub backlash_rate: Vec<f64>,
    /// Per coordinate: `T_acopl`, N m: `−T_E/N` on a rotor, `T_E` on a load (2.75)-(2.76).
    #[doc(alias = "T_acopl")]
    pub coupling_torque: Vec<f64>,
    /// Per coordinate: `T_av = −c ω`, N m (2.94)-(2.97).
    #[doc(alias = "T_av")]
    pub viscous_torque: Vec<f64>,
    /// Per coordinate: `−k (q − rest)` of the elastic joints, N m.
    pub spring_torque: Vec<f64>,
    /// Per coordinate: `T_as`, N m (2.98)-(2.102); `|T_as| ≤ T_max`.
    #[doc(alias = "T_as")]
    pub dry_friction_torque: Vec<f64>,
    /// Per coordinate: `T_outros` of a stuck joint, N m (section 2.4.4 step (v)); 0 when not stuck.
    #[doc(alias = "T_outros")]
    pub other_torque: Vec<f64>,
    /// Per coordinate: the stuck joint breaks away (`|T_outros| > T_max`, (2.99)).
    pub breaking_away: Vec<bool>,
    /// Per coordinate: external torque from the [`TorqueSource`], N m.
    pub external_torque: Vec<f64>,
    /// Per coordinate: `Ξ`, the sum of all the above, N m (2.55)-(2.58).
    #[doc(alias = "Xi")]
    pub generalized_torque: Vec<f64>,
    /// Per coordinate: `f`, N m (2.54).
    pub bias: Vec<f64>,
    /// Per coordinate: `q̈`, rad/s² (2.121).
    pub acceleration: Vec<f64>,
    /// Per gear: the contact side in force at this state (the held mode, or under the
    /// `thesis` policy the side the state gives).
    pub contact: Vec<Contact>,
    /// Per motor: the limiter mode in force at this state (as `contact`).
    pub saturation: Vec<Saturation>,
}

impl DriveOutputs {
    fn new(n: usize, motors: usize, gears: usize) -> DriveOutputs {
        let z = |k| vec![0.0; k];
        DriveOutputs {
            electric_torque: z(motors),
            current_rate: z(motors),
            gear_deflection: z(gears),
            shaft_torque: z(gears),
            backlash_rate: z(gears),
            coupling_torque: z(n),
            viscous_torque: z(n),
            spring_torque: z(n),
            dry_friction_torque: z(n),
            other_torque: z(n),
            breaking_away: vec![false; n],
            external_torque: z(n),
            generalized_torque: z(n),
            bias: z(n),
            acceleration: z(n),
            contact: vec![Contact::Free; gears],
            saturation: vec![Saturation::Off; motors],
        }
    }
}

/// A mechanism `D` with its drivetrain: motors, gears, friction, springs, and the inputs
/// (base motion, external torques, applied voltages). Implements [`OdeSystem`] and
/// [`SwitchedSystem`]; allocates nothing per right-hand-side call.
pub struct DriveSystem<D: Dynamics> {
    dynamics: D,
    drivetrain: Drivetrain,
    coordinates: Vec<String>,
    base: Box<dyn BaseMotionSource>,
    external: Box<dyn TorqueSource>,
    n: usize,
    /// Indices into `drivetrain.friction` of the joints with dry friction.
    dry: Vec<usize>,
    commanded: Vec<f64>,
    applied: Vec<f64>,
    modes: Modes,
    /// The `thesis` policy: contact and limiter decided from the state in every evaluation.
    modes_from_state: bool,
    base_cache: BaseMotionCache,
    // workspace
    mass_matrix: DMatrix<f64>,
    bias: DVector<f64>,
    forward: ForwardDynamics,
    scratch_matrix: Vec<f64>,
    scratch_vector: Vec<f64>,
    out: DriveOutputs,
}

impl<D: Dynamics> DriveSystem<D> {
    /// Puts `drivetrain` on the mechanism `dynamics` whose coordinates are `coordinates`.
    pub fn new(
        dynamics: D,
        drivetrain: Drivetrain,
        coordinates: Vec<String>,
        base: Box<dyn BaseMotionSource>,
        external: Box<dyn TorqueSource>,
    ) -> Result<DriveSystem<D>, DriveSetupError> {
        let n = dynamics.dof();
        let bad = |s: String| Err(DriveSetupError::Mismatch(s));
        if coordinates.len() != n {
            return bad(format!(
                "{} coordinate names for a mechanism of {n} coordinates",
                coordinates.len()
            ));
        }
        let check = |what: String, j: usize| {
            if j < n {
                Ok(())
            } else {
                Err(DriveSetupError::Mismatch(format!(
                    "{what}: joint index {j} out of range 0..{n}"
                )))
            }
        };
        for m in &drivetrain.motors {
            check(format!("motor {}", m.name), m.joint)?;
        }
        for g in &drivetrain.gears {
            check(format!("gear {} rotor", g.name), g.rotor)?;
            check(format!("gear {} load", g.name), g.load)?;
        }
        for (k, f) in drivetrain.friction.iter().enumerate() {
            check(format!("friction[{k}]"), f.joint)?;
            if drivetrain.friction[..k].iter().any(|o| o.joint == f.joint) {
                return bad(format!(
                    "friction[{k}]: a second friction entry on joint {}",
                    coordinates[f.joint]
                ));
            }
        }
        for (k, s) in drivetrain.springs.iter().enumerate() {
            check(format!("springs[{k}]"), s.joint)?;
        }
        let dry: Vec<usize> = (0..drivetrain.friction.len())
            .filter(|&k| has_dry_friction(&drivetrain.friction[k]))
            .collect();
        let (m, g) = (drivetrain.motors.len(), drivetrain.gears.len());
        Ok(DriveSystem {
            dynamics,
            coordinates,
            base,
            external,
            n,
            dry,
            commanded: vec![0.0; m],
            applied: vec![0.0; m],
            modes: Modes {
                stuck: vec![false; n],
                saturation: vec![Saturation::Off; m],
                contact: vec![Contact::Free; g],
                breaking_away: vec![false; n],
            },
            modes_from_state: false,
            base_cache: BaseMotionCache::default(),
            mass_matrix: DMatrix::zeros(n, n),
            bias: DVector::zeros(n),
            forward: ForwardDynamics::new(n),
            scratch_matrix: vec![0.0; n * n],
            scratch_vector: vec![0.0; n],
            out: DriveOutputs::new(n, m, g),
            drivetrain,
        })
    }

    /// The drivetrain of `model` at parameter values `values` on the mechanism `dynamics`.
    pub fn from_model(
        model: &Model,
        values: &[f64],
        dynamics: D,
        base: Box<dyn BaseMotionSource>,
        external: Box<dyn TorqueSource>,
    ) -> Result<DriveSystem<D>, DriveSetupError> {
        let drivetrain = model.drivetrain(values)?;
        let coordinates = model.coordinates().into_iter().map(String::from).collect();
        DriveSystem::new(dynamics, drivetrain, coordinates, base, external)
    }

    /// Number of coordinates `n`.
    pub fn dof(&self) -> usize {
        self.n
    }

    pub fn drivetrain(&self) -> &Drivetrain {
        &self.drivetrain
    }

    pub fn coordinates(&self) -> &[String] {
        &self.coordinates
    }

    /// The mechanism.
    pub fn dynamics_mut(&mut self) -> &mut D {
        &mut self.dynamics
    }

    /// Index of motor `k`'s current in the state.
    pub fn current_index(&self, k: usize) -> usize {
        2 * self.n + k
    }

    /// Index of gear `k`'s backlash angle in the state.
    pub fn backlash_index(&self, k: usize) -> usize {
        2 * self.n + self.drivetrain.motors.len() + k
    }

    /// Projects a state onto the limits that the next mode decision enforces: each current into
    /// `[−i_L, i_L]`, each backlash angle into `[−η, η]` — exactly the clamps of
    /// [`SwitchedSystem::update_modes`], without changing any mode. A fixed step under the
    /// `thesis` policy may end beyond a limit (the modes are held over it); the next step starts
    /// from the projected state, and the simulator records that one, so no output row shows
    /// `|i| > i_L` or `|θ_b| > η`.
    pub fn project_onto_limits(&self, x: &mut [f64]) {
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            if let Some(i_l) = motor.current_limit {
                let i = &mut x[self.current_index(k)];
                *i = i.clamp(-i_l, i_l);
            }
        }
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            let b = &mut x[self.backlash_index(k)];
            *b = b.clamp(-gear.backlash, gear.backlash);
        }
    }

    /// The base motion at `t`, as the right-hand side sees it.
    pub fn base_motion_at(&mut self, t: f64) -> BaseMotion {
        *self.base_cache.get(self.base.as_ref(), t)
    }

    /// Replaces the source of the base motion (e.g. a base held at rest for an equilibrium).
    pub fn set_base_motion_source(&mut self, base: Box<dyn BaseMotionSource>) {
        self.base = base;
        self.base_cache = BaseMotionCache::default();
    }

    /// The modes decided by the last [`SwitchedSystem::update_modes`].
    pub fn modes(&self) -> &Modes {
        &self.modes
    }

    /// Sets the commanded motor voltages (one per motor, model order) for the coming control
    /// period; the applied ones are saturated to `±u_max` (2.142)-(2.145).
    pub fn set_voltages(&mut self, commanded: &[f64]) {
        assert_eq!(
            commanded.len(),
            self.commanded.len(),
            "one voltage per motor"
        );
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            self.commanded[k] = commanded[k];
            self.applied[k] = saturate_voltage(commanded[k], motor.voltage_limit);
        }
    }

    /// The commanded voltages, before saturation.
    pub fn commanded_voltages(&self) -> &[f64] {
        &self.commanded
    }

    /// The applied voltages `u`, after saturation (2.142)-(2.145).
    pub fn applied_voltages(&self) -> &[f64] {
        &self.applied
    }

    /// The initial state for coordinates `q` and rates `qd`: currents 0 and, per docs/conventions.md,
    /// `θ_b(0) = clip(θ_d(0), −η, η)` so that no hidden deflection relaxes at t = 0.
    pub fn initial_state(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        assert!(
            q.len() == self.n && qd.len() == self.n,
            "q and q̇ need {} entries",
            self.n
        );
        let mut x = Vec::with_capacity(self.dimension());
        x.extend_from_slice(q);
        x.extend_from_slice(qd);
        x.extend(std::iter::repeat_n(0.0, self.drivetrain.motors.len()));
        for gear in &self.drivetrain.gears {
            let (theta_d, _) = gear_deflection(gear, q, qd);
            x.push(theta_d.clamp(-gear.backlash, gear.backlash));
        }
        x
    }

    fn state_name(&self, k: usize) -> String {
        let (n, m) = (self.n, self.drivetrain.motors.len());
        if k < n {
            format!("q[{}]", self.coordinates[k])
        } else if k < 2 * n {
            format!("q_dot[{}]", self.coordinates[k - n])
        } else if k < 2 * n + m {
            format!("i_{}", self.drivetrain.motors[k - 2 * n].name)
        } else {
            format!("theta_b_{}", self.drivetrain.gears[k - 2 * n - m].name)
        }
    }

    /// Evaluates every torque and the accelerations at `(t, x)` under the current modes into
    /// `self.out`. No allocation except on error.
    fn evaluate(&mut self, t: f64, x: &[f64]) -> Result<(), RhsError> {
        let n = self.n;
        let m = self.drivetrain.motors.len();
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(RhsError::NonFinite(format!(
                "state {} = {}",
                self.state_name(k),
                x[k]
            )));
        }
        let q = &x[..n];
        let qd = &x[n..2 * n];
        let currents = &x[2 * n..2 * n + m];
        let backlash = &x[2 * n + m..];
        let base = self.base_cache.get(self.base.as_ref(), t);
        self.dynamics
            .mass_matrix_and_bias(q, qd, base, &mut self.mass_matrix, &mut self.bias);
        if self.mass_matrix.as_slice().iter().any(|v| !v.is_finite()) {
            return Err(RhsError::NonFinite(format!("mass matrix J at t = {t}")));
        }
        if self.bias.as_slice().iter().any(|v| !v.is_finite()) {
            return Err(RhsError::NonFinite(format!("bias f at t = {t}")));
        }
        let out = &mut self.out;
        self.external.torques(t, &mut out.external_torque);
        if let Some(j) = out.external_torque.iter().position(|v| !v.is_finite()) {
            return Err(RhsError::NonFinite(format!(
                "external torque on {} at t = {t}",
                self.coordinates[j]
            )));
        }
        for j in 0..n {
            out.coupling_torque[j] = 0.0;
            out.viscous_torque[j] = 0.0;
            out.spring_torque[j] = 0.0;
            out.dry_friction_torque[j] = 0.0;
            out.other_torque[j] = 0.0;
            out.breaking_away[j] = false;
            out.generalized_torque[j] = out.external_torque[j];
            out.bias[j] = self.bias[j];
        }
        // motors (2.59)-(2.69)
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            let mode = if self.modes_from_state {
                saturation_from_state(motor, currents[k], self.applied[k], qd[motor.joint])
            } else {
                self.modes.saturation[k]
            };
            out.saturation[k] = mode;
            let (t_ele, di) = electric_torque_and_current_rate(
                motor,
                mode,
                currents[k],
                self.applied[k],
                qd[motor.joint],
            );
            out.electric_torque[k] = t_ele;
            out.current_rate[k] = di;
            out.generalized_torque[motor.joint] += t_ele;
        }
        // gears (2.74)-(2.93)
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            let (theta_d, theta_d_rate) = gear_deflection(gear, q, qd);
            let contact = if self.modes_from_state {
                contact_from_state(gear, theta_d, backlash[k])
            } else {
                self.modes.contact[k]
            };
            out.contact[k] = contact;
            let (t_e, rate) =
                shaft_torque_and_backlash_rate(gear, contact, theta_d, theta_d_rate, backlash[k]);
            out.gear_deflection[k] = theta_d;
            out.shaft_torque[k] = t_e;
            out.backlash_rate[k] = rate;
            out.coupling_torque[gear.rotor] -= t_e / gear.ratio;
            out.coupling_torque[gear.load] += t_e;
        }
        // viscous friction (2.94)-(2.97) and slip dry friction (2.98)
        for friction in &self.drivetrain.friction {
            let j = friction.joint;
            out.viscous_torque[j] = viscous_torque(friction, qd[j]);
            if has_dry_friction(friction) && !self.modes.stuck[j] {
                out.dry_friction_torque[j] = slip_torque(friction, qd[j]);
            }
        }
        // elastic joints
        for spring in &self.drivetrain.springs {
            out.spring_torque[spring.joint] -= spring.stiffness * (q[spring.joint] - spring.rest);
        }
        // F + T_as(slipping): the right-hand side of (2.106) with the stuck joints' T_as left out
        let rhs = &mut self.scratch_vector;
        for j in 0..n {
            out.generalized_torque[j] += out.coupling_torque[j]
                + out.viscous_torque[j]
                + out.spring_torque[j]
                + out.dry_friction_torque[j];
            rhs[j] = out.generalized_torque[j] + out.bias[j];
        }
        // q̈ = J⁻¹ (F + T_as)  (2.121), by a Cholesky solve (J is symmetric positive definite).
        if self
            .dry
            .iter()
            .any(|&k| self.modes.stuck[self.drivetrain.friction[k].joint])
        {
            // Stuck joints: T_outros from the column-replaced solve, then T_as (2.99)-(2.104).
            // The column-replaced solve z gives J [z_M; 0] = F − Σ_s T_outros,s e_s (rows of the
            // moving joints M and of the stuck joints s), so with r_s = T_as,s + T_outros,s
            //   q̈ = J⁻¹ (F + Σ_s T_as,s e_s) = [z_M; 0] + J⁻¹ Σ_s r_s e_s,
            // which is (2.121) itself, written so that the stuck joints' accelerations come from
            // the same solve as their T_outros: a joint held exactly (r_s = 0, i.e. ω = 0 and no
            // clipping) gets q̈_s = 0 exactly and the moving joints exactly the accelerations the
            // column-replaced solve implies. A separate solve of J q̈ = F + T_as would leave
            // roundoff in q̈_s, which grows when μ violates the (2.104) rule. J is factored even
            // when every r_s is 0, so that a J that is not positive definite is always reported.
            solve_with_stuck_joints(
                self.mass_matrix.as_slice(),
                &self.modes.stuck,
                rhs,
                &mut self.scratch_matrix,
                &mut out.acceleration,
            )
            .map_err(|_| {
                RhsError::Singular(format!(
                    "column-replaced system of the stuck joints (2.106) at t = {t}"
                ))
            })?;
            rhs.fill(0.0);
            for &k in &self.dry {
                let friction = &self.drivetrain.friction[k];
                let j = friction.joint;
                if self.modes.stuck[j] {
                    let t_outros = out.acceleration[j];
                    let (t_as, away) = stuck_torque(friction, t_outros, qd[j]);
                    out.other_torque[j] = t_outros;
                    out.breaking_away[j] = away;
                    out.dry_friction_torque[j] = t_as;
                    out.generalized_torque[j] += t_as;
                    out.acceleration[j] = 0.0;
                    rhs[j] = t_as + t_outros;
                }
            }
            self.forward
                .solve_in_place(&self.mass_matrix, rhs)
                .map_err(|_| {
                    RhsError::Singular(format!(
                        "mass matrix J (2.121) not positive definite at t = {t}"
                    ))
                })?;
            for (a, r) in out.acceleration.iter_mut().zip(rhs.iter()) {
                *a += r;
            }
        } else {
            out.acceleration.copy_from_slice(rhs);
            self.forward
                .solve_in_place(&self.mass_matrix, &mut out.acceleration)
                .map_err(|_| {
                    RhsError::Singular(format!(
                        "mass matrix J (2.121) not positive definite at t = {t}"
                    ))
                })?;
        }
        if let Some(j) = out.acceleration.iter().position(|v| !v.is_finite()) {
            return Err(RhsError::NonFinite(format!(
                "acceleration of {} at t = {t}",
                self.coordinates[j]
            )));
        }
        Ok(())
    }

    /// Every torque and rate at `(t, x)` under the current modes.
    pub fn outputs(&mut self, t: f64, x: &[f64]) -> Result<&DriveOutputs, RhsError> {
        self.evaluate(t, x)?;
        Ok(&self.out)
    }

    /// Names of the CSV columns of [`DriveSystem::write_outputs`], in order: `i_<motor>`,
    /// `theta_b_<gear>`, `u_cmd_<motor>`, `u_<motor>`, `T_ele_<motor>`, `T_E_<gear>`,
    /// `T_as_<joint>`, `T_outros_<joint>`, `stuck_<joint>` (dry-friction joints),
    /// `saturated_<motor>`, `contact_<gear>`.
    pub fn output_names(&self) -> Vec<String> {
        let motors: Vec<&str> = self
            .drivetrain
            .motors
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        let gears: Vec<&str> = self
            .drivetrain
            .gears
            .iter()
            .map(|g| g.name.as_str())
            .collect();
        let dry: Vec<&str> = self
            .dry
            .iter()
            .map(|&k| self.coordinates[self.drivetrain.friction[k].joint].as_str())
            .collect();
        let mut names = Vec::new();
        let mut add = |prefix: &str, list: &[&str]| {
            names.extend(list.iter().map(|s| format!("{prefix}_{s}")))
        };
        add("i", &motors);
        add("theta_b", &gears);
        add("u_cmd", &motors);
        add("u", &motors);
        add("T_ele", &motors);
        add("T_E", &gears);
        add("T_as", &dry);
        add("T_outros", &dry);
        add("stuck", &dry);
        add("saturated", &motors);
        add("contact", &gears);
        names
    }

    /// Writes the columns named by [`DriveSystem::output_names`] at `(t, x)` into `row`.
    /// Flags: `stuck` 1/0, `saturated` +1/−1/0, `contact` as [`Contact::code`], the modes in
    /// force at that state. The state columns `i_<motor>`, `theta_b_<gear>` are the state
    /// projected onto `[−i_L, i_L]`, `[−η, η]` ([`DriveSystem::project_onto_limits`]: what the
    /// limiter lets through and the gap allows); the torques are those of the state itself.
    pub fn write_outputs(&mut self, t: f64, x: &[f64], row: &mut [f64]) -> Result<(), RhsError> {
        self.evaluate(t, x)?;
        let n = self.n;
        let m = self.drivetrain.motors.len();
        let mut c = 0;
        let mut put = |v: f64| {
            row[c] = v;
            c += 1;
        };
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            let i_l = motor.current_limit.unwrap_or(f64::INFINITY);
            put(x[2 * n + k].clamp(-i_l, i_l));
        }
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            put(x[2 * n + m + k].clamp(-gear.backlash, gear.backlash));
        }
        self.commanded.iter().for_each(|&v| put(v));
        self.applied.iter().for_each(|&v| put(v));
        self.out.electric_torque.iter().for_each(|&v| put(v));
        self.out.shaft_torque.iter().for_each(|&v| put(v));
        let joints = self.dry.iter().map(|&k| self.drivetrain.friction[k].joint);
        joints
            .clone()
            .for_each(|j| put(self.out.dry_friction_torque[j]));
        joints.clone().for_each(|j| put(self.out.other_torque[j]));
        joints.for_each(|j| put(if self.modes.stuck[j] { 1.0 } else { 0.0 }));
        self.out.saturation.iter().for_each(|s| put(s.sign()));
        self.out.contact.iter().for_each(|c| put(c.code()));
        Ok(())
    }

    /// The contact and limiter part of [`SwitchedSystem::update_modes`].
    fn update_contacts_and_limiters(&mut self, x: &mut [f64]) -> ModeUpdate {
        let n = self.n;
        let m = self.drivetrain.motors.len();
        let mut update = ModeUpdate::default();
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            let (theta_d, theta_d_rate) = gear_deflection(gear, &x[..n], &x[n..2 * n]);
            let theta_b = &mut x[2 * n + m + k];
            let (contact, changed) = if self.modes_from_state {
                (contact_from_state(gear, theta_d, *theta_b), false)
            } else {
                decide_contact(gear, theta_d, theta_d_rate, theta_b)
            };
            update.switches += usize::from(contact != self.modes.contact[k]);
            update.state_changed |= changed;
            self.modes.contact[k] = contact;
        }
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            let rate = x[n + motor.joint];
            let current = &mut x[2 * n + k];
            let (mode, changed) = if self.modes_from_state {
                let mode = saturation_from_state(motor, *current, self.applied[k], rate);
                (mode, false)
            } else {
                decide_saturation(motor, current, self.applied[k], rate)
            };
            update.switches += usize::from(mode != self.modes.saturation[k]);
            update.state_changed |= changed;
            self.modes.saturation[k] = mode;
        }
        update
    }

    /// `T_outros` of joint `j` at the last evaluation (0 unless stuck), N m.
    pub fn last_other_torque(&self, j: usize) -> f64 {
        self.out.other_torque[j]
    }

    /// `J_eff = 1/(J⁻¹)_jj` of joint `j` from the mass matrix of the last evaluation (the Schur
    /// complement of `J` on the joint, the others free): solves `J y = e_j`.
    fn effective_inertia(&mut self, j: usize, t: f64) -> Result<f64, RhsError> {
        let n = self.n;
        for r in 0..n {
            for c in 0..n {
                self.scratch_matrix[r * n + c] = self.mass_matrix[(r, c)];
            }
            self.scratch_vector[r] = if r == j { 1.0 } else { 0.0 };
        }
        solve_in_place(&mut self.scratch_matrix, &mut self.scratch_vector, n)
            .map_err(|_| RhsError::Singular(format!("mass matrix J at t = {t}")))?;
        Ok(1.0 / self.scratch_vector[j])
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

    /// Checks the step-size rules (`step_checks.rs`) at `(t, x)` under the current modes (call
    /// after [`SwitchedSystem::update_modes`]): of the dry friction (μ rule of (2.104) with the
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
            let friction = &self.drivetrain.friction[k];
            let j = friction.joint;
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

impl<D: Dynamics> OdeSystem for DriveSystem<D> {
    fn dimension(&self) -> usize {
        2 * self.n + self.drivetrain.motors.len() + self.drivetrain.gears.len()
    }

    fn second_order_dimension(&self) -> usize {
        self.n
    }

    /// (2.117)-(2.141): `[q̇, q̈, di/dt, θ̇_b]` under the current modes.
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        self.evaluate(t, x)?;
        let n = self.n;
        let m = self.drivetrain.motors.len();
        dx[..n].copy_from_slice(&x[n..2 * n]);
        dx[n..2 * n].copy_from_slice(&self.out.acceleration);
        dx[2 * n..2 * n + m].copy_from_slice(&self.out.current_rate);
        dx[2 * n + m..].copy_from_slice(&self.out.backlash_rate);
        if let Some(k) = dx.iter().position(|v| !v.is_finite()) {
            return Err(RhsError::NonFinite(format!(
                "derivative of {} at t = {t}",
                self.state_name(k)
            )));
        }
        Ok(())
    }
}

impl<D: Dynamics> SwitchedSystem for DriveSystem<D> {
    /// Decides, from the state at the start of a step: each gear's contact side and each
    /// motor's limiter mode, and the stuck set (`|ω| < ω_min`). Under the `located` policy the
    /// contact and limiter decisions project `θ_b` onto `±η` and `i` onto `±i_L`, and the stuck
    /// joints' breakaway flags are evaluated (for the switch log); under `thesis` the contact and
    /// limiter modes are only recorded (the right-hand side decides them from the state in every
    /// evaluation) and nothing is projected.
    fn update_modes(&mut self, t: f64, x: &mut [f64]) -> ModeUpdate {
        let mut update = self.update_contacts_and_limiters(x);
        let n = self.n;
        let mut any_stuck = false;
        for &k in &self.dry {
            let friction = &self.drivetrain.friction[k];
            let j = friction.joint;
            let stuck = is_stuck(friction, x[n + j]);
            update.switches += usize::from(stuck != self.modes.stuck[j]);
            self.modes.stuck[j] = stuck;
            any_stuck |= stuck;
        }
        let evaluated = any_stuck && !self.modes_from_state && self.evaluate(t, x).is_ok();
        for &k in &self.dry {
            let j = self.drivetrain.friction[k].joint;
            let away = evaluated && self.modes.stuck[j] && self.out.breaking_away[j];
            // leaving the stuck set clears the flag silently (the stuck switch says it)
            update.switches +=
                usize::from(away != self.modes.breaking_away[j] && self.modes.stuck[j]);
            self.modes.breaking_away[j] = away;
        }
        update
    }

    fn set_switching_policy(&mut self, policy: SwitchingPolicy) {
        self.modes_from_state = policy == SwitchingPolicy::Thesis;
    }

    /// Per dry-friction joint `|ω| − ω_min`; per dry-friction joint `T_max − |T_outros|` while
    /// stuck (else 1); per gear [`contact_event`]; per motor [`saturation_event`].
    fn event_count(&self) -> usize {
        2 * self.dry.len() + self.drivetrain.gears.len() + self.drivetrain.motors.len()
    }

    /// On an evaluation error the `T_outros` entries are NaN (the next derivative call reports it).
    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64]) {
        let n = self.n;
        let m = self.drivetrain.motors.len();
        let d = self.dry.len();
        let any_stuck = self
            .dry
            .iter()
            .any(|&k| self.modes.stuck[self.drivetrain.friction[k].joint]);
        let ok = !any_stuck || self.evaluate(t, x).is_ok();
        for (e, &k) in self.dry.iter().enumerate() {
            let friction = &self.drivetrain.friction[k];
            let j = friction.joint;
            g[e] = x[n + j].abs() - friction.stick_velocity;
            g[d + e] = match (self.modes.stuck[j], ok) {
                (false, _) => 1.0,
                (true, true) => friction.static_max - self.out.other_torque[j].abs(),
                (true, false) => f64::NAN,
            };
        }
        let mut c = 2 * d;
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            let (theta_d, theta_d_rate) = gear_deflection(gear, &x[..n], &x[n..2 * n]);
            g[c] = contact_event(
                gear,
                self.modes.contact[k],
                theta_d,
                theta_d_rate,
                x[2 * n + m + k],
            );
            c += 1;
        }
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            g[c] = saturation_event(
                motor,
                self.modes.saturation[k],
                x[2 * n + k],
                self.applied[k],
                x[n + motor.joint],
            );
            c += 1;
        }
    }
}
