//! Linear models of the drivetrain around an operating point (docs/linearize.md):
//! `ẋ ≈ A δx + B δv`, `y ≈ C δx + D δv` for the state `x = [q, q̇, i, θ_b]` of
//! [`DriveSystem`], inputs `v` chosen among the applied motor voltages `u_<motor>`, external
//! torques `T_ext_<coordinate>` and the 15 base inputs, outputs `y` chosen by CSV column name.
//!
//! The linearization holds the mode set in force at the operating point (contact or gap per gear,
//! stuck or slipping per dry-friction joint, limited or not per motor): within it the equations
//! are smooth and the matrices exact. The mechanism's part (`∂τ/∂(q, q̇, base)`) is the backend's
//! exact derivatives where it has them ([`Dynamics::derivatives`]: a generated model whose file
//! asks for them), else the complex step through Newton-Euler
//! ([`crate::newton_euler_derivatives`]); the drivetrain's part is written from its equations
//! ([`partials`]); `J ∂q̈ = ∂Ξ − ∂τ|_{q̈}` ties them ((2.121) differentiated).

pub mod equilibrium;
pub mod frequency;
pub mod modal;
pub mod partials;

use nalgebra::{DMatrix, DVector};

use crate::drivetrain::friction::{has_dry_friction, numerical_damping_coefficient};
use crate::drivetrain::{Contact, DriveOutputs, DriveSystem, Saturation};
use crate::dynamics::{BaseMotion, Dynamics, MechanismDerivatives};
use crate::integrate::SwitchingPolicy;
use crate::newton_euler::{Workspace, mass_matrix};
use crate::newton_euler_derivatives::{InverseDynamicsJacobian, NewtonEulerDerivatives};
use crate::system::{RhsError, SwitchedSystem};
use partials::{
    Columns, DrivetrainPartials, MechanicalPartials, StuckPartials, acceleration_partials,
    stuck_partials,
};

/// Why a linear model could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LinearizeError {
    #[error("input {name:?}: not an input of this model (inputs: {available})")]
    UnknownInput { name: String, available: String },
    #[error("output {name:?}: not a column of this model's CSV (columns: {available})")]
    UnknownOutput { name: String, available: String },
    #[error("output {name:?}: {reason}")]
    NotLinearizable { name: String, reason: String },
    #[error("the right-hand side at the operating point: {0}")]
    Rhs(#[from] RhsError),
    #[error("singular system at the operating point: {0}")]
    Singular(String),
}

/// Which inputs and outputs the model has (empty: the defaults, every motor voltage in; every
/// coordinate out).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Selection {
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
}

/// The point a model is linearized about.
#[derive(Clone, Debug, PartialEq)]
pub struct OperatingPoint {
    /// s.
    pub time: f64,
    /// `x = [q, q̇, i, θ_b]`.
    pub state: Vec<f64>,
    /// Applied voltages `u`, V.
    pub voltages: Vec<f64>,
    /// External torques, N m.
    pub external_torque: Vec<f64>,
    pub base: BaseMotion,
    /// `(element, mode)`: the fixed mode set (docs/linearize.md, "Modes").
    pub modes: Vec<(String, String)>,
}

/// `ẋ = A x + B v`, `y = C x + D v` in deviations from the operating point, with names.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearModel {
    pub state_names: Vec<String>,
    pub input_names: Vec<String>,
    pub output_names: Vec<String>,
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    pub operating_point: OperatingPoint,
    /// Where the mechanism's derivatives came from (docs/linearize.md, "What is exact").
    pub route: MechanismRoute,
}

/// The names of the 15 base inputs for the model's base angle names `a1, a2, a3`: the angles,
/// `<a>_dot`, `<a>_ddot`, `v_a_x…z`, `a_a_x…z` (the order of [`BaseMotion::to_array`]).
pub fn base_input_names(angles: &[String; 3]) -> Vec<String> {
    let mut names: Vec<String> = angles.to_vec();
    names.extend(angles.iter().map(|a| format!("{a}_dot")));
    names.extend(angles.iter().map(|a| format!("{a}_ddot")));
    for prefix in ["v_a", "a_a"] {
        names.extend(["x", "y", "z"].map(|c| format!("{prefix}_{c}")));
    }
    names
}

/// Names of the input columns of `p` after the state: `u_<motor>`, `T_ext_<coordinate>`, base.
fn input_names<D: Dynamics>(system: &DriveSystem<D>, base_angles: &[String; 3]) -> Vec<String> {
    let mut names: Vec<String> = system
        .drivetrain()
        .motors
        .iter()
        .map(|m| format!("u_{}", m.name))
        .collect();
    names.extend(system.coordinates().iter().map(|c| format!("T_ext_{c}")));
    names.extend(base_input_names(base_angles));
    names
}

/// The Jacobian of `τ` spread over the columns of `p` (zero in `i`, `θ_b`, `u`, `T_ext`).
fn spread(jacobian: &InverseDynamicsJacobian, c: &Columns) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(c.state.dof(), c.total());
    for j in 0..c.state.dof() {
        out.set_column(c.q(j), &jacobian.q.column(j));
        out.set_column(c.qd(j), &jacobian.qd.column(j));
    }
    for k in 0..15 {
        out.set_column(c.base(k), &jacobian.base.column(k));
    }
    out
}

/// Where the mechanism's derivatives (`∂τ/∂(q, q̇, base)` and `J`) came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MechanismRoute {
    /// The backend's own exact derivatives ([`Dynamics::derivatives`]) and its `J`.
    Backend,
    /// The complex step through Newton-Euler on the model's mechanism, and its `J`.
    NewtonEulerComplexStep,
}

impl MechanismRoute {
    /// As the report names it.
    pub fn name(self) -> &'static str {
        match self {
            MechanismRoute::Backend => "backend",
            MechanismRoute::NewtonEulerComplexStep => "newton-euler complex step",
        }
    }
}

/// `∂τ/∂(q, q̇, base)` of `τ = J(q) a − f(q, q̇, base)` and `J(q)` from the backend of
/// `system`, if it has exact derivatives: `∂τ/∂q = ∂(J a)/∂q − ∂f/∂q`, `∂τ/∂q̇ = −∂f/∂q̇`,
/// `∂τ/∂base = −∂f/∂base`.
fn backend_jacobian<D: Dynamics>(
    system: &mut DriveSystem<D>,
    q: &[f64],
    qd: &[f64],
    a: &[f64],
    base: &BaseMotion,
) -> Option<(InverseDynamicsJacobian, DMatrix<f64>)> {
    let n = q.len();
    let mut d = MechanismDerivatives::zeros(n);
    if !system.dynamics_mut().derivatives(q, qd, base, a, &mut d) {
        return None;
    }
    let (mut mass, mut bias) = (DMatrix::zeros(n, n), DVector::zeros(n));
    system
        .dynamics_mut()
        .mass_matrix_and_bias(q, qd, base, &mut mass, &mut bias);
    let jacobian = InverseDynamicsJacobian {
        q: d.dja_dq - d.df_dq,
        qd: -d.df_dqd,
        base: -d.df_dbase,
    };
    Some((jacobian, mass))
}

/// The mechanism's derivatives at `q̈ = a` by the route decided at the operating point's `q̈`
/// (see [`MechanismRoute`]).
struct MechanismSource<'a> {
    complex_step: &'a mut NewtonEulerDerivatives,
    route: MechanismRoute,
}

impl MechanismSource<'_> {
    fn jacobian<D: Dynamics>(
        &mut self,
        system: &mut DriveSystem<D>,
        q: &[f64],
        qd: &[f64],
        a: &[f64],
        base: &BaseMotion,
    ) -> InverseDynamicsJacobian {
        if self.route == MechanismRoute::Backend
            && let Some((jacobian, _)) = backend_jacobian(system, q, qd, a, base)
        {
            return jacobian;
        }
        self.complex_step.inverse_dynamics_jacobian(q, qd, a, base)
    }
}

/// Everything the linearization computes at one operating point: the partials of `ẋ` and of
/// every drivetrain quantity with respect to `p = [x, u, T_ext, base]`.
pub struct PlantJacobian {
    pub columns: Columns,
    /// `∂ẋ/∂p` (N × P).
    pub derivative: DMatrix<f64>,
    pub drivetrain: DrivetrainPartials,
    pub stuck: Option<StuckPartials>,
    pub outputs: DriveOutputs,
    pub stuck_set: Vec<bool>,
    pub mass_matrix: DMatrix<f64>,
    /// Where the mechanism's derivatives and `J` came from.
    pub route: MechanismRoute,
}

/// The accelerations `[z_M; 0]` of the column-replaced solve: `J_MM z_M = (Ξ' + f)_M`.
fn held_accelerations(
    mass: &DMatrix<f64>,
    out: &DriveOutputs,
    stuck: &[bool],
) -> Result<Vec<f64>, LinearizeError> {
    let n = stuck.len();
    let moving: Vec<usize> = (0..n).filter(|&j| !stuck[j]).collect();
    let mut z = vec![0.0; n];
    if moving.is_empty() {
        return Ok(z);
    }
    let f: Vec<f64> = moving
        .iter()
        .map(|&j| out.generalized_torque[j] + out.bias[j])
        .collect();
    let jmm = mass.select_rows(&moving).select_columns(&moving);
    let zm = jmm
        .lu()
        .solve(&DVector::from_vec(f))
        .ok_or_else(|| LinearizeError::Singular("the moving joints' block of J (2.106)".into()))?;
    for (k, &j) in moving.iter().enumerate() {
        z[j] = zm[k];
    }
    Ok(z)
}

/// Decides the modes at `(t, x)` as a run under `policy` would ([`SwitchedSystem::update_modes`];
/// under `located` it may project `x` onto the limits) and holds them: the system's policy becomes
/// `located`, whose evaluations use the held modes. The fixed mode set of a linearization.
pub fn hold_modes<D: Dynamics>(
    system: &mut DriveSystem<D>,
    policy: SwitchingPolicy,
    t: f64,
    x: &mut [f64],
) {
    system.set_switching_policy(policy);
    system.update_modes(t, x);
    system.set_switching_policy(SwitchingPolicy::located());
}

/// The partials of the whole right-hand side at `(t, x)` under the modes held by `system` (see
/// [`hold_modes`]). The mechanism's derivatives are the backend's where it has them
/// ([`Dynamics::derivatives`]), else the complex step of `derivatives`, which runs on the
/// mechanism of `system`.
pub fn plant_jacobian<D: Dynamics>(
    system: &mut DriveSystem<D>,
    derivatives: &mut NewtonEulerDerivatives,
    t: f64,
    x: &[f64],
) -> Result<PlantJacobian, LinearizeError> {
    plant_jacobian_by(system, derivatives, MechanismRoute::Backend, t, x)
}

/// [`plant_jacobian`] with the route asked for: [`MechanismRoute::Backend`] (the backend's
/// derivatives where it has them, else the complex step) or
/// [`MechanismRoute::NewtonEulerComplexStep`] (the complex step whatever the backend).
pub fn plant_jacobian_by<D: Dynamics>(
    system: &mut DriveSystem<D>,
    derivatives: &mut NewtonEulerDerivatives,
    route: MechanismRoute,
    t: f64,
    x: &[f64],
) -> Result<PlantJacobian, LinearizeError> {
    let out = system.outputs(t, x)?.clone();
    let base = system.base_motion_at(t);
    let d = system.drivetrain().clone();
    let n = system.dof();
    let c = Columns {
        state: *system.layout(),
    };
    let stuck_set: Vec<bool> = (0..n)
        .map(|j| {
            system.modes().stuck.get(j).copied().unwrap_or(false)
                && d.friction
                    .iter()
                    .any(|f| f.joint == j && has_dry_friction(f))
        })
        .collect();
    let drivetrain = DrivetrainPartials::new(&d, x, &out, &c);
    let (q, qd) = (&x[c.state.positions()], &x[c.state.rates()]);
    let backend = match route {
        MechanismRoute::Backend => backend_jacobian(system, q, qd, &out.acceleration, &base),
        MechanismRoute::NewtonEulerComplexStep => None,
    };
    let route = if backend.is_some() {
        MechanismRoute::Backend
    } else {
        MechanismRoute::NewtonEulerComplexStep
    };
    let mut source = MechanismSource {
        complex_step: derivatives,
        route,
    };
    let (at_acceleration, mass) = match backend {
        Some((jacobian, mass)) => (jacobian, mass),
        None => {
            let mechanism = source.complex_step.mechanism().clone();
            let mut mass = DMatrix::zeros(n, n);
            mass_matrix(&mechanism, &mut Workspace::new(&mechanism), q, &mut mass);
            let jacobian = source.jacobian(system, q, qd, &out.acceleration, &base);
            (jacobian, mass)
        }
    };
    let at_acceleration = spread(&at_acceleration, &c);
    let any_stuck = stuck_set.iter().any(|&s| s);
    let held_jacobian = if any_stuck {
        let mut without_stuck = out.clone();
        for j in (0..n).filter(|&j| stuck_set[j]) {
            without_stuck.generalized_torque[j] -= out.dry_friction_torque[j];
        }
        let z = held_accelerations(&mass, &without_stuck, &stuck_set)?;
        Some(spread(&source.jacobian(system, q, qd, &z, &base), &c))
    } else {
        None
    };
    let mechanics = MechanicalPartials {
        mass_matrix: &mass,
        at_acceleration: &at_acceleration,
        at_held_acceleration: held_jacobian.as_ref(),
    };
    let stuck = if any_stuck {
        Some(
            stuck_partials(&d, &stuck_set, qd, &out, &drivetrain.torque, &mechanics, &c)
                .ok_or_else(|| {
                    LinearizeError::Singular("the moving joints' block of J (2.106)".into())
                })?,
        )
    } else {
        None
    };
    let acceleration = acceleration_partials(&drivetrain.torque, stuck.as_ref(), &mechanics)
        .ok_or_else(|| LinearizeError::Singular("mass matrix J (2.121)".into()))?;
    let mut derivative = DMatrix::zeros(c.states(), c.total());
    for j in 0..n {
        derivative[(c.q(j), c.qd(j))] = 1.0;
        derivative.set_row(c.qd(j), &acceleration.row(j));
    }
    for k in 0..c.state.motors() {
        derivative.set_row(c.current(k), &drivetrain.current_rate.row(k));
    }
    for k in 0..c.state.gears() {
        derivative.set_row(c.backlash(k), &drivetrain.backlash_rate.row(k));
    }
    Ok(PlantJacobian {
        columns: c,
        derivative,
        drivetrain,
        stuck,
        outputs: out,
        stuck_set,
        mass_matrix: mass,
        route,
    })
}

/// The mode set in force, as `(element, mode)` pairs for the report.
fn describe_modes<D: Dynamics>(
    system: &DriveSystem<D>,
    jac: &PlantJacobian,
    x: &[f64],
) -> Vec<(String, String)> {
    let d = system.drivetrain();
    let out = &jac.outputs;
    let mut modes = Vec::new();
    for (k, m) in d.motors.iter().enumerate() {
        let mode = match (out.saturation[k], m.current_limit) {
            (_, None) => "no limiter",
            (Saturation::Off, _) => "limiter off",
            (Saturation::Upper, _) => "limited at +i_L",
            (Saturation::Lower, _) => "limited at -i_L",
        };
        modes.push((format!("motor {}", m.name), mode.to_string()));
    }
    for (k, g) in d.gears.iter().enumerate() {
        let mode = match out.contact[k] {
            Contact::Free => "in the gap",
            Contact::Upper => "in contact at +eta",
            Contact::Lower => "in contact at -eta",
            Contact::NoGap => "no gap (spring-damper)",
        };
        modes.push((format!("gear {}", g.name), mode.to_string()));
    }
    for f in d.friction.iter().filter(|f| has_dry_friction(f)) {
        let j = f.joint;
        let mode = if !jac.stuck_set[j] {
            "slipping".to_string()
        } else if out.breaking_away[j] {
            "stuck, breaking away (T_as = -T_max sign T_outros)".to_string()
        } else {
            let rate = x[system.layout().rate(j)];
            let unclipped = -out.other_torque[j] - numerical_damping_coefficient(f) * rate;
            if unclipped.abs() > f.static_max {
                "stuck, T_as clipped to T_max".to_string()
            } else {
                "stuck, held".to_string()
            }
        };
        modes.push((format!("joint {}", system.coordinates()[j]), mode));
    }
    modes
}

/// Linearizes `system` at `(t, x)` under the modes it holds, with the inputs and outputs of
/// `selection`. `base_angles`: the model's base angle names (for the base inputs' names). The
/// mechanism's derivatives are the backend's where it has them, else the complex step of
/// `derivatives` ([`plant_jacobian`]).
pub fn linearize<D: Dynamics>(
    system: &mut DriveSystem<D>,
    derivatives: &mut NewtonEulerDerivatives,
    base_angles: &[String; 3],
    t: f64,
    x: &[f64],
    selection: &Selection,
) -> Result<LinearModel, LinearizeError> {
    linearize_by(
        system,
        derivatives,
        MechanismRoute::Backend,
        base_angles,
        t,
        x,
        selection,
    )
}

/// [`linearize`] with the mechanism's route asked for (see [`plant_jacobian_by`]).
pub fn linearize_by<D: Dynamics>(
    system: &mut DriveSystem<D>,
    derivatives: &mut NewtonEulerDerivatives,
    route: MechanismRoute,
    base_angles: &[String; 3],
    t: f64,
    x: &[f64],
    selection: &Selection,
) -> Result<LinearModel, LinearizeError> {
    let jac = plant_jacobian_by(system, derivatives, route, t, x)?;
    let c = jac.columns;
    let all_inputs = input_names(system, base_angles);
    let inputs = if selection.inputs.is_empty() {
        all_inputs[..c.state.motors()].to_vec()
    } else {
        selection.inputs.clone()
    };
    let mut input_columns = Vec::new();
    for name in &inputs {
        let k = all_inputs.iter().position(|a| a == name).ok_or_else(|| {
            LinearizeError::UnknownInput {
                name: name.clone(),
                available: all_inputs.join(", "),
            }
        })?;
        input_columns.push(c.states() + k);
    }
    let outputs = if selection.outputs.is_empty() {
        system.coordinates().to_vec()
    } else {
        selection.outputs.clone()
    };
    let angles = system.base_motion_at(t).angles;
    let end_frames = end_frame_rows(derivatives.mechanism(), &c, x, &angles);
    let mut rows = DMatrix::zeros(outputs.len(), c.total());
    for (r, name) in outputs.iter().enumerate() {
        rows.set_row(r, &output_row(system, &jac, end_frames.as_ref(), x, name)?);
    }
    let states: Vec<usize> = (0..c.states()).collect();
    let operating_point = OperatingPoint {
        time: t,
        state: x.to_vec(),
        voltages: system.applied_voltages().to_vec(),
        external_torque: jac.outputs.external_torque.clone(),
        base: system.base_motion_at(t),
        modes: describe_modes(system, &jac, x),
    };
    Ok(LinearModel {
        state_names: system.state_names().to_vec(),
        input_names: inputs,
        output_names: outputs,
        a: jac.derivative.select_columns(&states),
        b: jac.derivative.select_columns(&input_columns),
        c: rows.select_columns(&states),
        d: rows.select_columns(&input_columns),
        operating_point,
        route: jac.route,
    })
}

/// The end-frame columns of a flexible manipulator (`runtime/src/manipulator/end_frames.rs`)
/// and their rows `∂p_end/∂p`: the complex step through the forward kinematics, on the columns
/// of `q` and of the base angles.
struct EndFrameRows {
    names: Vec<String>,
    rows: DMatrix<f64>,
}

/// The end-frame rows, for a flexible manipulator (whose CSV has the end-frame columns).
fn end_frame_rows(
    mechanism: &crate::model::Mechanism,
    c: &Columns,
    x: &[f64],
    base_angles: &[f64; 3],
) -> Option<EndFrameRows> {
    let frames = crate::manipulator::end_frames::EndFrames::new(mechanism).ok()?;
    let q = &x[c.state.positions()];
    // the end points are relative to point a: the base angles enter, its translation does not
    let (by_q, by_angles) = frames.jacobian(q, base_angles);
    let mut rows = DMatrix::zeros(frames.column_count(), c.total());
    for j in 0..q.len() {
        rows.set_column(c.q(j), &by_q.column(j));
    }
    for k in 0..3 {
        rows.set_column(c.base(k), &by_angles.column(k));
    }
    Some(EndFrameRows {
        names: frames.column_names(),
        rows,
    })
}

/// `∂y/∂p` of the CSV column `name` (docs/linearize.md, "Outputs").
fn output_row<D: Dynamics>(
    system: &DriveSystem<D>,
    jac: &PlantJacobian,
    end_frames: Option<&EndFrameRows>,
    x: &[f64],
    name: &str,
) -> Result<nalgebra::RowDVector<f64>, LinearizeError> {
    let c = &jac.columns;
    let d = system.drivetrain();
    let mut row = nalgebra::RowDVector::zeros(c.total());
    let unit = |row: &mut nalgebra::RowDVector<f64>, k: usize| row[k] = 1.0;
    let coordinate = |s: &str| system.coordinates().iter().position(|q| q == s);
    let motor = |s: &str| d.motors.iter().position(|m| m.name == s);
    let gear = |s: &str| d.gears.iter().position(|g| g.name == s);
    let dry = |s: &str| {
        coordinate(s).filter(|&j| {
            d.friction
                .iter()
                .any(|f| f.joint == j && has_dry_friction(f))
        })
    };
    let not = |reason: &str| {
        Err(LinearizeError::NotLinearizable {
            name: name.to_string(),
            reason: reason.to_string(),
        })
    };
    if let Some(j) = coordinate(name) {
        unit(&mut row, c.q(j));
    } else if let Some(j) = name.strip_suffix("_dot").and_then(coordinate) {
        unit(&mut row, c.qd(j));
    } else if let Some(k) = name.strip_prefix("i_").and_then(motor) {
        // the column is the current projected onto [−i_L, i_L]: slope 1 strictly inside, 0 at
        // or beyond the limit (where the projection holds it while the mode lasts)
        let inside = d.motors[k]
            .current_limit
            .is_none_or(|i_l| x[c.current(k)].abs() < i_l);
        if inside {
            unit(&mut row, c.current(k));
        }
    } else if let Some(k) = name.strip_prefix("theta_b_").and_then(gear) {
        let eta = d.gears[k].backlash;
        if x[c.backlash(k)].abs() < eta {
            unit(&mut row, c.backlash(k));
        }
    } else if name.starts_with("u_cmd_") && motor(&name[6..]).is_some() {
        return not(
            "the controller's command, not a function of the plant (the linear model is open-loop; its input is the applied voltage u_<motor>)",
        );
    } else if let Some(k) = name.strip_prefix("u_").and_then(motor) {
        unit(&mut row, c.voltage(k));
    } else if let Some(k) = name.strip_prefix("T_ele_").and_then(motor) {
        row.copy_from(&jac.drivetrain.electric_torque.row(k));
    } else if let Some(k) = name.strip_prefix("T_E_").and_then(gear) {
        row.copy_from(&jac.drivetrain.shaft_torque.row(k));
    } else if let Some(j) = name.strip_prefix("T_as_").and_then(dry) {
        if let Some(s) = &jac.stuck {
            row.copy_from(&s.dry_friction_torque.row(j));
        }
    } else if let Some(j) = name.strip_prefix("T_outros_").and_then(dry) {
        if let Some(s) = &jac.stuck {
            row.copy_from(&s.other_torque.row(j));
        }
    } else if ["stuck_", "saturated_", "contact_"]
        .iter()
        .any(|p| name.starts_with(p))
        && known_flag(system, name)
    {
        // a mode flag: constant within the fixed mode set (zero row)
    } else if name == "t" {
        return not("time is not an output of the plant");
    } else if name.starts_with("ref_") {
        return not("a controller reference, not a function of the plant (open-loop model)");
    } else if let Some((e, k)) =
        end_frames.and_then(|e| Some((e, e.names.iter().position(|n| n == name)?)))
    {
        row.copy_from(&e.rows.row(k));
    } else {
        let mut available = output_names(system);
        available.extend(end_frames.iter().flat_map(|e| e.names.iter().cloned()));
        return Err(LinearizeError::UnknownOutput {
            name: name.to_string(),
            available: available.join(", "),
        });
    }
    Ok(row)
}

/// Whether `name` is one of the mode-flag columns of `system`.
fn known_flag<D: Dynamics>(system: &DriveSystem<D>, name: &str) -> bool {
    system.output_names().iter().any(|o| o == name)
}

/// Every output name the model accepts: the state columns and the drivetrain's columns except
/// the commanded voltages.
pub fn output_names<D: Dynamics>(system: &DriveSystem<D>) -> Vec<String> {
    let mut names: Vec<String> = system.state_names()[system.layout().mechanism()].to_vec();
    names.extend(
        system
            .output_names()
            .into_iter()
            .filter(|o| !o.starts_with("u_cmd_")),
    );
    names
}
