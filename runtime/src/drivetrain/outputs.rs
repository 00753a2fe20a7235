//! What the drivetrain outputs at a state: every torque and rate ([`DriveOutputs`], filled by
//! the right-hand side) and the CSV columns written from them
//! ([`DriveSystem::output_names`], [`DriveSystem::write_outputs`]).

use super::drive_system::DriveSystem;
use super::gear::Contact;
use super::motor::Saturation;
use crate::dynamics::Dynamics;
use crate::system::RhsError;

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
    /// Per coordinate: external torque from the [`crate::inputs::TorqueSource`], plus the
    /// generalized force of the end loads (`Q` of [`Dynamics::load_generalized_force`]) and the
    /// joint control torques, N m.
    pub external_torque: Vec<f64>,
    /// Per axis of the joint control ([`DriveSystem::set_joint_control`]): its `T_EX`, N m.
    pub joint_control_torque: Vec<f64>,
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
    pub(super) fn new(n: usize, motors: usize, gears: usize) -> DriveOutputs {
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
            joint_control_torque: Vec::new(),
            generalized_torque: z(n),
            bias: z(n),
            acceleration: z(n),
            contact: vec![Contact::Free; gears],
            saturation: vec![Saturation::Off; motors],
        }
    }

    /// The start of an evaluation's per-coordinate torques (`n` coordinates, a constant where
    /// the caller dispatches on it: the loop then unrolls): the drivetrain's own torques 0, `Ξ`
    /// the external torques, `f` copied from `bias` if given.
    #[inline(always)]
    pub(super) fn start_coordinate_torques(&mut self, n: usize, bias: Option<&[f64]>) {
        let (coupling, viscous) = (
            &mut self.coupling_torque[..n],
            &mut self.viscous_torque[..n],
        );
        let (spring, dry) = (
            &mut self.spring_torque[..n],
            &mut self.dry_friction_torque[..n],
        );
        let (other, away) = (&mut self.other_torque[..n], &mut self.breaking_away[..n]);
        let (xi, external) = (
            &mut self.generalized_torque[..n],
            &self.external_torque[..n],
        );
        for j in 0..n {
            coupling[j] = 0.0;
            viscous[j] = 0.0;
            spring[j] = 0.0;
            dry[j] = 0.0;
            other[j] = 0.0;
            away[j] = false;
            xi[j] = external[j];
        }
        if let Some(bias) = bias {
            self.bias[..n].copy_from_slice(&bias[..n]);
        }
    }

    /// `Ξ` completed with the coupling, viscous, spring and dry-friction torques (motors' `T_ele`
    /// already in; `n` as in [`DriveOutputs::start_coordinate_torques`]).
    #[inline(always)]
    pub(super) fn complete_generalized_torque(&mut self, n: usize) {
        let (coupling, viscous) = (&self.coupling_torque[..n], &self.viscous_torque[..n]);
        let (spring, dry) = (&self.spring_torque[..n], &self.dry_friction_torque[..n]);
        let xi = &mut self.generalized_torque[..n];
        for j in 0..n {
            xi[j] += coupling[j] + viscous[j] + spring[j] + dry[j];
        }
    }

    /// `Ξ` completed with the coupling, viscous, spring and dry-friction torques (motors' `T_ele`
    /// already in), and `rhs = Ξ + f` (`n` as in [`DriveOutputs::start_coordinate_torques`]).
    #[inline(always)]
    pub(super) fn sum_generalized_torque(&mut self, n: usize, rhs: &mut [f64]) {
        self.complete_generalized_torque(n);
        let (xi, f, rhs) = (
            &self.generalized_torque[..n],
            &self.bias[..n],
            &mut rhs[..n],
        );
        for j in 0..n {
            rhs[j] = xi[j] + f[j];
        }
    }
}

impl<D: Dynamics> DriveSystem<D> {
    /// Names of the CSV columns of [`DriveSystem::write_outputs`], in order: `i_<motor>`,
    /// `theta_b_<gear>` (the state's names), `u_cmd_<motor>`, `u_<motor>`, `T_ele_<motor>`,
    /// `T_E_<gear>`, `T_as_<joint>`, `T_outros_<joint>`, `stuck_<joint>` (dry-friction joints),
    /// `saturated_<motor>`, `contact_<gear>`, and per joint-control axis `T_EX_<joint>`,
    /// `ref_<joint>`.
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
        names.extend_from_slice(&self.state_names[self.layout.currents()]);
        names.extend_from_slice(&self.state_names[self.layout.backlash_angles()]);
        let mut add = |prefix: &str, list: &[&str]| {
            names.extend(list.iter().map(|s| format!("{prefix}_{s}")))
        };
        add("u_cmd", &motors);
        add("u", &motors);
        add("T_ele", &motors);
        add("T_E", &gears);
        add("T_as", &dry);
        add("T_outros", &dry);
        add("stuck", &dry);
        add("saturated", &motors);
        add("contact", &gears);
        for axis in &self.joint_control.axes {
            names.push(format!("T_EX_{}", axis.joint_name));
            names.push(format!("ref_{}", axis.joint_name));
        }
        names
    }

    /// Writes the columns named by [`DriveSystem::output_names`] at `(t, x)` into `row`.
    /// Flags: `stuck` 1/0, `saturated` +1/−1/0, `contact` as [`Contact::code`], the modes in
    /// force at that state. The state columns `i_<motor>`, `theta_b_<gear>` are the state
    /// projected onto `[−i_L, i_L]`, `[−η, η]` ([`DriveSystem::project_onto_limits`]: what the
    /// limiter lets through and the gap allows); the torques are those of the state itself.
    pub fn write_outputs(&mut self, t: f64, x: &[f64], row: &mut [f64]) -> Result<(), RhsError> {
        self.evaluate(t, x)?;
        let layout = self.layout;
        let mut c = 0;
        let mut put = |v: f64| {
            row[c] = v;
            c += 1;
        };
        for (k, motor) in self.drivetrain.motors.iter().enumerate() {
            let i_l = motor.current_limit.unwrap_or(f64::INFINITY);
            put(x[layout.current(k)].clamp(-i_l, i_l));
        }
        for (k, gear) in self.drivetrain.gears.iter().enumerate() {
            put(x[layout.backlash_angle(k)].clamp(-gear.backlash, gear.backlash));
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
        for (k, axis) in self.joint_control.axes.iter().enumerate() {
            put(self.out.joint_control_torque[k]);
            put(axis.reference.value(t));
        }
        Ok(())
    }
}
