//! The whole drivetrain around a mechanism: its state, modes and the right-hand side
//! (2.117)-(2.141), with the stick-slip procedure of section 2.4.4.
//!
//! State `x = [q, q̇, i (one per motor, model order), θ_b (one per gear, model order)]`
//! ([`StateLayout`]). `Ξ = T_ele + T_acopl + T_av + T_as + T_spring + T_ext` (2.55)-(2.58);
//! `q̈ = J⁻¹(Ξ + f)` (2.121). The stuck joints' solve is in [`super::stuck_solve`], the
//! step-size rules in [`super::step_checks`], the outputs and their CSV columns in
//! [`super::outputs`].

use std::time::{Duration, Instant};

use nalgebra::{DMatrix, DVector};

use super::base_motion_cache::BaseMotionCache;
use super::friction::{has_dry_friction, is_stuck, slip_torque, viscous_torque};
use super::gear::{
    Contact, contact_event, contact_from_state, decide_contact, gear_deflection,
    shaft_torque_and_backlash_rate,
};
use super::motor::{
    Saturation, decide_saturation, electric_torque_and_current_rate, saturate_voltage,
    saturation_event, saturation_from_state,
};
use super::outputs::DriveOutputs;
use super::rhs_timing::RhsTiming;
use super::state_layout::StateLayout;
use super::stuck_solve::{StuckSolveError, StuckSolver};
use crate::constant_size::with_constant_size;
use crate::control::JointTorqueControl;
use crate::dynamics::{BaseMotion, Dynamics};
use crate::forward_dynamics::ForwardDynamics;
use crate::inputs::{BaseMotionSource, LoadSource, TorqueSource};
use crate::integrate::SwitchingPolicy;
use crate::model::{Drivetrain, InputError, Model};
use crate::names::{Named, impl_named};
use crate::scenario::InitialState;
use crate::system::{ModeUpdate, OdeSystem, RhsError, SwitchedSystem};

/// How one evaluation gets `q̈` ([`DriveSystem::evaluate_by`]).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Route {
    /// The mechanism's forward dynamics, no joint stuck.
    Direct,
    /// `J + f` and the `L D Lᵀ` solve, no joint stuck.
    Solve,
    /// `J + f` and the stuck joints' solve ([`StuckSolver::accelerations`]).
    Stuck,
}

/// How the integrator's evaluations get `q̈` (scenario `[integrator] accelerations`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AccelerationRoute {
    /// From the mechanism's direct forward dynamics ([`Dynamics::forward_dynamics`], the emitted
    /// articulated-body recursion) in the evaluations with no joint stuck, where the backend has
    /// it; else as [`AccelerationRoute::MassMatrix`]. The default.
    #[default]
    Auto,
    /// Always `J + f` and the `L D Lᵀ` solve of (2.121), the thesis's route: the run does not
    /// depend on whether the backend has the forward dynamics.
    MassMatrix,
}

impl Named for AccelerationRoute {
    const WHAT: &'static str = "acceleration route";
    const NAMES: &'static [&'static str] = &["auto", "mass-matrix"];

    fn name(&self) -> &'static str {
        match self {
            AccelerationRoute::Auto => "auto",
            AccelerationRoute::MassMatrix => "mass-matrix",
        }
    }

    fn from_name(name: &str) -> Option<AccelerationRoute> {
        match name {
            "auto" => Some(AccelerationRoute::Auto),
            "mass-matrix" => Some(AccelerationRoute::MassMatrix),
            _ => None,
        }
    }
}

impl_named!(AccelerationRoute);

/// The index of the first entry of `v` that is not finite. The common case (none) is one pass
/// without an early exit: `x − x` is 0 for a finite `x` and NaN otherwise, summed in four
/// independent lanes, which the compiler vectorizes; the search runs only when the sum is not 0.
#[inline]
#[allow(
    clippy::eq_op,
    reason = "x − x is NaN for a NaN or infinite x: the test itself"
)]
fn first_non_finite(v: &[f64]) -> Option<usize> {
    let mut lanes = [0.0; 4];
    let mut chunks = v.chunks_exact(4);
    for chunk in &mut chunks {
        for (lane, x) in lanes.iter_mut().zip(chunk) {
            *lane += x - x;
        }
    }
    let rest: f64 = chunks.remainder().iter().map(|x| x - x).sum();
    if lanes.iter().sum::<f64>() + rest == 0.0 {
        None
    } else {
        v.iter().position(|x| !x.is_finite())
    }
}

/// Whether `dynamics` computes `q̈` directly ([`Dynamics::forward_dynamics`] answers `true`; a
/// backend that has it answers so for any input, here the rest state).
fn has_forward_dynamics<D: Dynamics>(dynamics: &mut D) -> bool {
    let zeros = vec![0.0; dynamics.dof()];
    let mut qdd = zeros.clone();
    dynamics.forward_dynamics(&zeros, &zeros, &BaseMotion::FIXED, &zeros, &mut qdd)
}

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

/// A mechanism `D` with its drivetrain: motors, gears, friction, springs, and the inputs
/// (base motion, external torques, applied voltages). Implements [`OdeSystem`] and
/// [`SwitchedSystem`]; allocates nothing per right-hand-side call.
pub struct DriveSystem<D: Dynamics> {
    dynamics: D,
    pub(super) drivetrain: Drivetrain,
    pub(super) coordinates: Vec<String>,
    base: Box<dyn BaseMotionSource>,
    external: Box<dyn TorqueSource>,
    /// `external` says its torques are 0 at every time ([`TorqueSource::is_zero`]): not asked.
    external_is_zero: bool,
    /// The integrator's evaluations with no joint stuck take `q̈` from the mechanism's
    /// [`Dynamics::forward_dynamics`] (`J` neither formed nor factored; on where the backend
    /// has it, [`DriveSystem::set_direct_forward_dynamics`]).
    direct: bool,
    pub(super) layout: StateLayout,
    /// The name of each state component ([`StateLayout::names`]).
    pub(super) state_names: Vec<String>,
    /// Forces and moments at the load points and their values at the current time (6 per
    /// point); `None` without end loads.
    end_loads: Option<(Box<dyn LoadSource>, Vec<f64>)>,
    /// Torque laws toward trajectories on joints (scenario `[joint_control]`).
    pub(super) joint_control: JointTorqueControl,
    /// Indices into `drivetrain.friction` of the joints with dry friction.
    pub(super) dry: Vec<usize>,
    pub(super) commanded: Vec<f64>,
    pub(super) applied: Vec<f64>,
    pub(super) modes: Modes,
    /// The `thesis` policy: contact and limiter decided from the state in every evaluation.
    modes_from_state: bool,
    base_cache: BaseMotionCache,
    /// The sampled timing of the integrator's evaluations, and whether the one under way is
    /// timed (its `J + f` time so far).
    timing: RhsTiming,
    timing_mass_matrix_and_bias: Option<Duration>,
    // workspace
    pub(super) mass_matrix: DMatrix<f64>,
    bias: DVector<f64>,
    pub(super) forward: ForwardDynamics,
    stuck_solver: StuckSolver,
    pub(super) scratch_vector: Vec<f64>,
    pub(super) out: DriveOutputs,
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
        let mut dynamics = dynamics;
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
        let layout = StateLayout::new(n, m, g);
        let direct = has_forward_dynamics(&mut dynamics);
        let state_names = layout.names(
            &coordinates,
            drivetrain.motors.iter().map(|m| m.name.as_str()),
            drivetrain.gears.iter().map(|g| g.name.as_str()),
        );
        Ok(DriveSystem {
            dynamics,
            coordinates,
            base,
            external_is_zero: external.is_zero(),
            direct,
            external,
            layout,
            state_names,
            end_loads: None,
            joint_control: JointTorqueControl::default(),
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
            timing: RhsTiming::default(),
            timing_mass_matrix_and_bias: None,
            mass_matrix: DMatrix::zeros(n, n),
            bias: DVector::zeros(n),
            forward: ForwardDynamics::new(n),
            stuck_solver: StuckSolver::new(n),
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

    /// Applies external forces and moments at the mechanism's load points (scenario
    /// `[end_loads]`): their generalized force is added to the external torques at every
    /// evaluation. Refused for a backend without load points.
    pub fn set_end_loads(&mut self, loads: Box<dyn LoadSource>) -> Result<(), DriveSetupError> {
        let count = self.dynamics.load_point_count();
        if count == 0 {
            return Err(DriveSetupError::Mismatch(
                "end loads on a mechanism without load points".into(),
            ));
        }
        self.end_loads = Some((loads, vec![0.0; 6 * count]));
        Ok(())
    }

    /// Puts torque laws toward trajectories on joints (scenario `[joint_control]`): their
    /// `T_EX` adds to the external torques at every evaluation, and the outputs gain the columns
    /// `T_EX_<joint>` and `ref_<joint>` per axis.
    pub fn set_joint_control(
        &mut self,
        control: JointTorqueControl,
    ) -> Result<(), DriveSetupError> {
        let n = self.layout.dof();
        if let Some(a) = control.axes.iter().find(|a| a.joint >= n) {
            return Err(DriveSetupError::Mismatch(format!(
                "joint control of {}: joint index {} out of range 0..{n}",
                a.joint_name, a.joint
            )));
        }
        self.out.joint_control_torque = vec![0.0; control.axes.len()];
        self.joint_control = control;
        Ok(())
    }

    /// Number of coordinates `n`.
    pub fn dof(&self) -> usize {
        self.layout.dof()
    }

    /// Where each part of the state lies.
    pub fn layout(&self) -> &StateLayout {
        &self.layout
    }

    /// The name of each state component: `COORD`, `COORD_dot`, `i_MOTOR`, `theta_b_GEAR` (the
    /// output columns' and `[initial]`'s spelling).
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    pub fn drivetrain(&self) -> &Drivetrain {
        &self.drivetrain
    }

    pub fn coordinates(&self) -> &[String] {
        &self.coordinates
    }

    /// Whether the integrator's evaluations with no joint stuck take `q̈` from the mechanism's
    /// direct forward dynamics ([`Dynamics::forward_dynamics`], the emitted articulated-body
    /// recursion: `J` neither formed nor factored) instead of `J + f` and the `L D Lᵀ` solve;
    /// on by default where the backend has it. Asking for it where the backend has none leaves
    /// it off. Returns whether it is on. Every other evaluation (outputs, events, the step rules,
    /// the stuck joints' solve) forms `J`.
    pub fn set_direct_forward_dynamics(&mut self, on: bool) -> bool {
        self.direct = on && has_forward_dynamics(&mut self.dynamics);
        self.direct
    }

    /// Whether the direct route is on ([`DriveSystem::set_direct_forward_dynamics`]).
    pub fn direct_forward_dynamics(&self) -> bool {
        self.direct
    }

    /// [`DriveSystem::set_direct_forward_dynamics`] as a scenario names it: on for
    /// [`AccelerationRoute::Auto`]. Returns whether the direct route is on.
    pub fn set_acceleration_route(&mut self, route: AccelerationRoute) -> bool {
        self.set_direct_forward_dynamics(route == AccelerationRoute::Auto)
    }

    /// The mechanism.
    pub fn dynamics_mut(&mut self) -> &mut D {
        &mut self.dynamics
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
                let i = &mut x[self.layout.current(k)];
                *i = i.clamp(-i_l, i_l);
            }
        }
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            let b = &mut x[self.layout.backlash_angle(k)];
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
        let n = self.layout.dof();
        assert!(q.len() == n && qd.len() == n, "q and q̇ need {n} entries");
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

    /// The state a scenario's `[initial]` gives: [`DriveSystem::initial_state`] of its `q`, `q̇`,
    /// with its currents, and its backlash angles where given.
    pub fn scenario_initial_state(&self, initial: &InitialState) -> Vec<f64> {
        let mut x = self.initial_state(&initial.q, &initial.qd);
        for (k, &i) in initial.currents.iter().enumerate() {
            x[self.layout.current(k)] = i;
        }
        for (k, b) in initial.backlash.iter().enumerate() {
            if let Some(b) = b {
                x[self.layout.backlash_angle(k)] = *b;
            }
        }
        x
    }

    /// Evaluates every torque and the accelerations at `(t, x)` under the current modes into
    /// `self.out`, in the order of (2.55)-(2.58): external torques, motors, gears, friction and
    /// springs, then `q̈` (2.121), with `J` and `f` formed. No allocation except on error.
    pub(super) fn evaluate(&mut self, t: f64, x: &[f64]) -> Result<(), RhsError> {
        self.evaluate_by(t, x, self.route(false))
    }

    /// How an evaluation gets `q̈` under the current stuck set: [`Route::Direct`] only where
    /// `direct` is allowed and no joint is stuck. The stuck set is read once per evaluation.
    fn route(&self, direct: bool) -> Route {
        match (self.any_stuck(), direct) {
            (true, _) => Route::Stuck,
            (false, true) => Route::Direct,
            (false, false) => Route::Solve,
        }
    }

    /// [`DriveSystem::evaluate`] by `route`; [`Route::Direct`]: `q̈` from the mechanism's forward
    /// dynamics, `J` and `f` not formed (`out.bias` keeps its last value).
    fn evaluate_by(&mut self, t: f64, x: &[f64], route: Route) -> Result<(), RhsError> {
        if let Some(k) = first_non_finite(x) {
            return Err(RhsError::NonFinite(format!(
                "state {} = {}",
                self.state_names[k], x[k]
            )));
        }
        let x = self.layout.parts(x);
        let direct = route == Route::Direct;
        if !direct {
            self.mechanism(t, x.q, x.qd)?;
        }
        self.external_torques(t, x.q, x.qd, !direct)?;
        self.motor_torques(x.currents, x.qd);
        self.gear_torques(x.q, x.qd, x.backlash);
        self.friction_and_spring_torques(x.q, x.qd);
        match route {
            Route::Direct => self.direct_accelerations(t, x.q, x.qd),
            Route::Solve => self.accelerations(t, x.qd, false),
            Route::Stuck => self.accelerations(t, x.qd, true),
        }
    }

    /// Whether a joint with dry friction is in the stuck set.
    fn any_stuck(&self) -> bool {
        self.dry
            .iter()
            .any(|&k| self.modes.stuck[self.drivetrain.friction[k].joint])
    }

    /// `J` and `f` at `(q, q̇)` and the base motion at `t` (2.54).
    fn mechanism(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<(), RhsError> {
        let base = self.base_cache.get(self.base.as_ref(), t);
        let start = self
            .timing_mass_matrix_and_bias
            .is_some()
            .then(Instant::now);
        self.dynamics
            .mass_matrix_and_bias(q, qd, base, &mut self.mass_matrix, &mut self.bias);
        if let (Some(start), Some(spent)) = (start, &mut self.timing_mass_matrix_and_bias) {
            *spent += start.elapsed();
        }
        let (j, f) = (self.mass_matrix.as_slice(), self.bias.as_slice());
        let n = f.len();
        if with_constant_size!(n, |n: usize| first_non_finite(&j[..n * n])).is_some() {
            return Err(RhsError::NonFinite(format!("mass matrix J at t = {t}")));
        }
        if with_constant_size!(n, |n: usize| first_non_finite(&f[..n])).is_some() {
            return Err(RhsError::NonFinite(format!("bias f at t = {t}")));
        }
        Ok(())
    }

    /// `T_ext` at `t`, plus the end loads' generalized force and the joint control torques at
    /// `(q, q̇)`; every per-coordinate torque reset, `Ξ` starting from them; `f` copied into the
    /// outputs when `with_bias` (formed by [`DriveSystem::mechanism`]).
    fn external_torques(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        with_bias: bool,
    ) -> Result<(), RhsError> {
        let n = self.layout.dof();
        let out = &mut self.out;
        if self.external_is_zero {
            with_constant_size!(n, |n: usize| out.external_torque[..n].fill(0.0));
        } else {
            self.external.torques(t, &mut out.external_torque);
            if let Some(j) = first_non_finite(&out.external_torque) {
                return Err(RhsError::NonFinite(format!(
                    "external torque on {} at t = {t}",
                    self.coordinates[j]
                )));
            }
        }
        if let Some((source, values)) = &mut self.end_loads {
            source.loads(t, values);
            if let Some(k) = first_non_finite(values) {
                return Err(RhsError::NonFinite(format!(
                    "end load {} of load point {} at t = {t}",
                    crate::profiles::END_LOAD_COMPONENTS[k % 6],
                    k / 6
                )));
            }
            let base = self.base_cache.get(self.base.as_ref(), t);
            self.dynamics
                .load_generalized_force(q, base, values, &mut out.external_torque);
        }
        for (k, axis) in self.joint_control.axes.iter().enumerate() {
            let torque = axis.torque(t, q, qd);
            out.joint_control_torque[k] = torque;
            out.external_torque[axis.joint] += torque;
        }
        let bias = with_bias.then_some(self.bias.as_slice());
        with_constant_size!(n, |n: usize| out.start_coordinate_torques(n, bias));
        Ok(())
    }

    /// The motors (2.59)-(2.69): `T_ele` added to `Ξ`, `di/dt`.
    fn motor_torques(&mut self, currents: &[f64], qd: &[f64]) {
        let out = &mut self.out;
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
    }

    /// The gears (2.74)-(2.93): `T_E`, `θ̇_b`, the coupling torques `T_acopl`.
    fn gear_torques(&mut self, q: &[f64], qd: &[f64], backlash: &[f64]) {
        let out = &mut self.out;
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
    }

    /// Viscous friction (2.94)-(2.97), the slipping joints' dry friction (2.98), the elastic
    /// joints' springs.
    fn friction_and_spring_torques(&mut self, q: &[f64], qd: &[f64]) {
        let out = &mut self.out;
        for friction in &self.drivetrain.friction {
            let j = friction.joint;
            out.viscous_torque[j] = viscous_torque(friction, qd[j]);
            if has_dry_friction(friction) && !self.modes.stuck[j] {
                out.dry_friction_torque[j] = slip_torque(friction, qd[j]);
            }
        }
        for spring in &self.drivetrain.springs {
            out.spring_torque[spring.joint] -= spring.stiffness * (q[spring.joint] - spring.rest);
        }
    }

    /// `Ξ` summed and `q̈ = J⁻¹ (Ξ + f)` (2.121) by an `L D Lᵀ` solve (`J` is symmetric
    /// positive definite); with stuck joints (`any_stuck`), their `T_outros` and `T_as` first
    /// ([`StuckSolver::accelerations`], (2.99)-(2.106)).
    fn accelerations(&mut self, t: f64, qd: &[f64], any_stuck: bool) -> Result<(), RhsError> {
        let n = self.layout.dof();
        let out = &mut self.out;
        // F + T_as(slipping): the right-hand side of (2.106) with the stuck joints' T_as left out
        let rhs = &mut self.scratch_vector;
        with_constant_size!(n, |n: usize| out.sum_generalized_torque(n, rhs));
        let solved = if any_stuck {
            self.stuck_solver.accelerations(
                &self.mass_matrix,
                &self.modes.stuck,
                &self.dry,
                &self.drivetrain.friction,
                qd,
                rhs,
                out,
            )
        } else {
            with_constant_size!(n, |n: usize| out.acceleration[..n]
                .copy_from_slice(&rhs[..n]));
            self.forward
                .solve_in_place(&self.mass_matrix, &mut out.acceleration)
                .map_err(|_| StuckSolveError::NotPositiveDefinite)
        };
        solved.map_err(|StuckSolveError::NotPositiveDefinite| {
            RhsError::Singular(format!(
                "mass matrix J (2.121) not positive definite at t = {t}"
            ))
        })?;
        if let Some(j) = with_constant_size!(n, |n: usize| first_non_finite(&out.acceleration[..n]))
        {
            return Err(RhsError::NonFinite(format!(
                "acceleration of {} at t = {t}",
                self.coordinates[j]
            )));
        }
        Ok(())
    }

    /// `Ξ` summed and `q̈` of `J q̈ = Ξ + f` (2.121) from the mechanism's forward dynamics
    /// ([`Dynamics::forward_dynamics`]): no joint is stuck, so `Ξ` is the whole right-hand side
    /// but `f`, which the recursion adds itself. Timed as the `J + f` call it replaces.
    fn direct_accelerations(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<(), RhsError> {
        let n = self.layout.dof();
        let out = &mut self.out;
        with_constant_size!(n, |n: usize| out.complete_generalized_torque(n));
        let base = self.base_cache.get(self.base.as_ref(), t);
        let start = self
            .timing_mass_matrix_and_bias
            .is_some()
            .then(Instant::now);
        let computed = self.dynamics.forward_dynamics(
            q,
            qd,
            base,
            &out.generalized_torque,
            &mut out.acceleration,
        );
        if let (Some(start), Some(spent)) = (start, &mut self.timing_mass_matrix_and_bias) {
            *spent += start.elapsed();
        }
        assert!(
            computed,
            "the mechanism's forward dynamics answered at setup and not now"
        );
        if let Some(j) = with_constant_size!(n, |n: usize| first_non_finite(&out.acceleration[..n]))
        {
            return Err(RhsError::NonFinite(format!(
                "acceleration of {} at t = {t} (forward dynamics)",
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

    /// The contact and limiter part of [`SwitchedSystem::update_modes`].
    fn update_contacts_and_limiters(&mut self, x: &mut [f64]) -> ModeUpdate {
        let layout = self.layout;
        let mut update = ModeUpdate::default();
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            let (theta_d, theta_d_rate) =
                gear_deflection(gear, &x[layout.positions()], &x[layout.rates()]);
            let theta_b = &mut x[layout.backlash_angle(k)];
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
            let rate = x[layout.rate(motor.joint)];
            let current = &mut x[layout.current(k)];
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
}

impl<D: Dynamics> OdeSystem for DriveSystem<D> {
    fn dimension(&self) -> usize {
        self.layout.dimension()
    }

    fn second_order_dimension(&self) -> usize {
        self.layout.dof()
    }

    /// (2.117)-(2.141): `[q̇, q̈, di/dt, θ̇_b]` under the current modes; one in
    /// [`rhs_timing::SAMPLE_EVERY`](super::rhs_timing::SAMPLE_EVERY) timed.
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        let Some(start) = self.timing.start() else {
            return self.derivative_untimed(t, x, dx);
        };
        self.timing_mass_matrix_and_bias = Some(Duration::ZERO);
        let result = self.derivative_untimed(t, x, dx);
        let spent = self.timing_mass_matrix_and_bias.take().unwrap_or_default();
        self.timing.finish(start, spent);
        result
    }
}

impl<D: Dynamics> DriveSystem<D> {
    /// The sampled time per right-hand-side evaluation of the integrator so far, and the share
    /// of `J + f` in it.
    pub fn rhs_timing(&self) -> &RhsTiming {
        &self.timing
    }

    fn derivative_untimed(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        self.evaluate_by(t, x, self.route(self.direct))?;
        let layout = self.layout;
        let acceleration = &self.out.acceleration;
        with_constant_size!(layout.dof(), |n: usize| {
            let (positions, rest) = dx.split_at_mut(n);
            positions.copy_from_slice(&x[n..2 * n]);
            rest[..n].copy_from_slice(&acceleration[..n]);
        });
        dx[layout.currents()].copy_from_slice(&self.out.current_rate);
        dx[layout.backlash_angles()].copy_from_slice(&self.out.backlash_rate);
        if let Some(k) = first_non_finite(dx) {
            return Err(RhsError::NonFinite(format!(
                "derivative of {} at t = {t}",
                self.state_names[k]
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
        let mut any_stuck = false;
        for &k in &self.dry {
            let friction = &self.drivetrain.friction[k];
            let j = friction.joint;
            let stuck = is_stuck(friction, x[self.layout.rate(j)]);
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
        let layout = self.layout;
        let d = self.dry.len();
        let ok = !self.any_stuck() || self.evaluate(t, x).is_ok();
        for (e, &k) in self.dry.iter().enumerate() {
            let friction = &self.drivetrain.friction[k];
            let j = friction.joint;
            g[e] = x[layout.rate(j)].abs() - friction.stick_velocity;
            g[d + e] = match (self.modes.stuck[j], ok) {
                (false, _) => 1.0,
                (true, true) => friction.static_max - self.out.other_torque[j].abs(),
                (true, false) => f64::NAN,
            };
        }
        let mut c = 2 * d;
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            let (theta_d, theta_d_rate) =
                gear_deflection(gear, &x[layout.positions()], &x[layout.rates()]);
            g[c] = contact_event(
                gear,
                self.modes.contact[k],
                theta_d,
                theta_d_rate,
                x[layout.backlash_angle(k)],
            );
            c += 1;
        }
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            g[c] = saturation_event(
                motor,
                self.modes.saturation[k],
                x[layout.current(k)],
                self.applied[k],
                x[layout.rate(motor.joint)],
            );
            c += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::first_non_finite;

    #[test]
    fn the_first_non_finite_entry_is_found_at_every_position_and_length() {
        for n in 0..11 {
            let mut v: Vec<f64> = (0..n).map(|k| 1e300 * (k as f64 - 4.5)).collect();
            assert_eq!(first_non_finite(&v), None, "n = {n}");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for k in 0..n {
                    let keep = v[k];
                    v[k] = bad;
                    if k + 1 < n {
                        v[n - 1] = f64::NAN;
                    }
                    assert_eq!(first_non_finite(&v), Some(k), "n = {n}, {bad} at {k}");
                    v[k] = keep;
                    v[n - 1] = 1e300 * (n as f64 - 5.5);
                }
            }
        }
    }
}
