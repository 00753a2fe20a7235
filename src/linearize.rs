//! A scenario's plant linearized around an operating point (docs/linearize.md): the one library
//! call of `eomgen linearize` and of the Python package's `eomgen.linearize`.
//!
//! The operating point is the scenario's state at time `T`, simulated (the same run as
//! `eomgen simulate`), or an equilibrium found by Newton's method with the base at rest. The
//! model holds the modes in force there. [`check`] refuses what can be refused before any work;
//! [`linearize_scenario`] does the work and gives the model, its poles and the plant.json
//! document ([`Linearized::plant_json`]).

use eomgen_runtime::drivetrain::DriveSystem;
use eomgen_runtime::linearize::equilibrium::{Equilibrium, find_equilibrium};
use eomgen_runtime::linearize::modal::{
    NamedPole, Pole, named_poles, poles, two_inertia_frequency,
};
use eomgen_runtime::linearize::{LinearModel, LinearizeError, Selection, hold_modes, linearize};
use eomgen_runtime::model::Drivetrain;
use eomgen_runtime::newton_euler_derivatives::NewtonEulerDerivatives;
use eomgen_runtime::simulation::Simulation;
use eomgen_runtime::{Backend, BaseMotion, Dynamics, Scenario};
use serde_json::{Map, Value, json};

use crate::backend::simulation_backend;
use crate::run::shorten;

/// What to linearize: the operating point, the inputs and outputs by name, the backend.
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// The scenario's state at this time, s (simulated; 0: the initial state).
    pub at: Option<f64>,
    /// An equilibrium with the base at rest (`at` must then be `None`).
    pub equilibrium: bool,
    /// Inputs (empty: every motor voltage).
    pub inputs: Vec<String>,
    /// Outputs, CSV column names (empty: every coordinate).
    pub outputs: Vec<String>,
    /// The backend of the run and of the plant (None: the scenario's).
    pub backend: Option<Backend>,
}

/// Why there is no linear model.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// Bad input, refused before any work (the CLI's exit status 2): `field` names the argument
    /// (`at`, `inputs`, `outputs`, `backend`, or the scenario's section), `message` as the CLI
    /// prints it.
    Input { field: String, message: String },
    /// The work failed (a run that blew up before `T`, Newton's method, a singular system):
    /// exit status 1.
    Failed(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Input { message, .. } | Failure::Failed(message) => f.write_str(message),
        }
    }
}

fn input(field: &str, message: impl Into<String>) -> Failure {
    Failure::Input {
        field: field.into(),
        message: message.into(),
    }
}

/// How the operating point was found.
#[derive(Clone, Debug)]
pub enum Found {
    Time,
    Equilibrium(Equilibrium),
}

/// The linear model at the operating point and what the report says about it.
pub struct Linearized {
    pub model: LinearModel,
    pub found: Found,
    /// By natural frequency (`modal::poles`).
    pub poles: Vec<Pole>,
    /// The electrical poles and gear resonances among them.
    pub named: Vec<NamedPole>,
    /// Per gear, `√(k_s (1/(N² J_rr) + 1/J_ll))` from `J` at the operating point.
    pub two_inertia_frequency: Vec<f64>,
    pub drivetrain: Drivetrain,
    /// One line for stderr (or a Python warning) when `auto` fell back to Newton-Euler.
    pub notice: Option<String>,
}

/// The drive system that is linearized.
type Plant = DriveSystem<Box<dyn Dynamics>>;

/// Refuses the sections whose partials the linear model does not have (the end loads' `Q(q)`,
/// the joint control's feedback): linearizing without them would be silently wrong.
pub fn refuse_unlinearized_sections(scenario: &Scenario) -> Result<(), Failure> {
    for (active, section) in [
        (scenario.end_loads.is_active(), "end_loads"),
        (scenario.joint_control.is_active(), "joint_control"),
    ] {
        if active {
            return Err(input(
                section,
                format!(
                    "{}: {section}: the linear model does not include [{section}] yet; remove it to linearize",
                    scenario.source.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Everything of `request` that can be checked without work: the sections, `at` within the run,
/// one operating point.
pub fn check(scenario: &Scenario, request: &Request) -> Result<(), Failure> {
    refuse_unlinearized_sections(scenario)?;
    match (request.at, request.equilibrium) {
        (Some(_), true) => {
            return Err(input(
                "at",
                "--at and --equilibrium: give one operating point",
            ));
        }
        (None, false) => {
            return Err(input(
                "at",
                "no operating point: give --at T or --equilibrium",
            ));
        }
        _ => {}
    }
    if let Some(t) = request.at
        && !(t.is_finite() && t >= 0.0 && t <= scenario.duration)
    {
        return Err(input(
            "at",
            format!(
                "--at {t}: must be a time within the scenario's run, 0 to {} s",
                scenario.duration
            ),
        ));
    }
    Ok(())
}

/// The drive system to linearize: the scenario's model on `dynamics` (a second instance of the
/// simulation's backend) with the scenario's base motion and disturbances. The mechanism's
/// derivatives are the backend's where it has them (a generated model whose file says
/// `derivatives = true`), else the complex step through Newton-Euler (docs/linearize.md).
fn plant_system(scenario: &Scenario, dynamics: Box<dyn Dynamics>) -> Result<Plant, Failure> {
    let model = &scenario.model;
    let values = model.default_values();
    DriveSystem::from_model(
        model,
        &values,
        dynamics,
        Box::new(scenario.base_motion.clone()),
        Box::new(scenario.disturbances.clone()),
    )
    .map_err(|e| input("scenario", format!("{}: {e}", scenario.source.display())))
}

/// The operating point: `(t, x)` with the modes held on `system`, which holds the voltages.
/// `at`: the simulation run to `T`, its final state and held voltages; `equilibrium`: Newton's
/// method from the initial state with the base at rest.
fn operating_point(
    request: &Request,
    scenario: &Scenario,
    sim: &mut Simulation<Box<dyn Dynamics>>,
    system: &mut Plant,
    derivatives: &mut NewtonEulerDerivatives,
) -> Result<(f64, Vec<f64>, Found), Failure> {
    let policy = scenario.integrator.switching;
    let source = scenario.source.display();
    if request.equilibrium {
        let attitude = system.base_motion_at(0.0).angles;
        system.set_base_motion_source(Box::new(BaseMotion {
            angles: attitude,
            ..BaseMotion::FIXED
        }));
        system.set_voltages(&scenario.control.initial_voltages);
        let start = sim.system().scenario_initial_state(&scenario.initial);
        let eq = find_equilibrium(system, derivatives, policy, 0.0, &start)
            .map_err(|e| Failure::Failed(format!("{source}: --equilibrium: {e}")))?;
        let mut x = eq.state.clone();
        hold_modes(system, policy, 0.0, &mut x);
        return Ok((0.0, x, Found::Equilibrium(eq)));
    }
    let (t, mut x) = if request.at == Some(0.0) {
        system.set_voltages(&scenario.control.initial_voltages);
        (0.0, sim.system().scenario_initial_state(&scenario.initial))
    } else {
        let report = sim
            .run(|_| Ok(()), |_| {})
            .map_err(|failure| Failure::Failed(format!("{source}: {failure}")))?;
        system.set_voltages(sim.system().commanded_voltages());
        let x = report.final_state.iter().map(|(_, v)| *v).collect();
        (report.t_end, x)
    };
    hold_modes(system, policy, t, &mut x);
    Ok((t, x, Found::Time))
}

/// The input and output names refused before any work: a linearization of the initial state
/// `x0` answers for the names; its other errors, if any, are left to the real one.
fn check_names(
    system: &mut Plant,
    derivatives: &mut NewtonEulerDerivatives,
    scenario: &Scenario,
    selection: &Selection,
    x0: &[f64],
) -> Result<(), Failure> {
    let angles = scenario.model.base.angles.clone();
    let field = match linearize(system, derivatives, &angles, 0.0, x0, selection) {
        Err(e @ LinearizeError::UnknownInput { .. }) => ("inputs", e),
        Err(
            e @ (LinearizeError::UnknownOutput { .. } | LinearizeError::NotLinearizable { .. }),
        ) => ("outputs", e),
        _ => return Ok(()),
    };
    Err(input(
        field.0,
        format!("{}: {}", scenario.source.display(), field.1),
    ))
}

/// `J(q)` of Newton-Euler at the state `x`.
fn mass_matrix_at(
    mechanism: &eomgen_runtime::model::Mechanism,
    x: &[f64],
    n: usize,
) -> nalgebra::DMatrix<f64> {
    let mut j = nalgebra::DMatrix::zeros(n, n);
    let mut ws = eomgen_runtime::newton_euler::Workspace::new(mechanism);
    eomgen_runtime::newton_euler::mass_matrix(mechanism, &mut ws, &x[..n], &mut j);
    j
}

/// Linearizes `scenario` as `request` asks (checked first by [`check`]).
pub fn linearize_scenario(scenario: &Scenario, request: &Request) -> Result<Linearized, Failure> {
    check(scenario, request)?;
    let mut scenario = scenario.clone();
    if let Some(t) = request.at.filter(|&t| t > 0.0) {
        shorten(&mut scenario, t, "--at").map_err(|e| input("at", e.0))?;
    }
    let requested = request.backend.unwrap_or(scenario.backend);
    let backend =
        simulation_backend(&scenario, requested).map_err(|e| input("backend", e.to_string()))?;
    let mut sim = Simulation::new(&scenario, backend.dynamics)
        .map_err(|e| input("scenario", format!("{}: {e}", scenario.source.display())))?;
    // the same choice again (it is deterministic): the plant's own instance of the backend
    let plant_backend =
        simulation_backend(&scenario, requested).map_err(|e| input("backend", e.to_string()))?;
    let mut system = plant_system(&scenario, plant_backend.dynamics)?;
    let model = &scenario.model;
    let mechanism = model
        .mechanism(&model.default_values())
        .map_err(|e| input("scenario", e.to_string()))?;
    let mut derivatives = NewtonEulerDerivatives::new(mechanism);
    let selection = Selection {
        inputs: request.inputs.clone(),
        outputs: request.outputs.clone(),
    };
    let x0 = sim.system().scenario_initial_state(&scenario.initial);
    check_names(&mut system, &mut derivatives, &scenario, &selection, &x0)?;

    let (t, x, found) =
        operating_point(request, &scenario, &mut sim, &mut system, &mut derivatives)?;
    let angles = model.base.angles.clone();
    let lin = linearize(&mut system, &mut derivatives, &angles, t, &x, &selection)
        .map_err(|e| Failure::Failed(format!("{}: {e}", scenario.source.display())))?;
    let found_poles = poles(&lin.a);
    let drivetrain = system.drivetrain().clone();
    let named = named_poles(&lin, &drivetrain, &found_poles);
    let mass = mass_matrix_at(derivatives.mechanism(), &x, system.dof());
    let references = two_inertia_frequency(&drivetrain, &mass);
    Ok(Linearized {
        model: lin,
        found,
        poles: found_poles,
        named,
        two_inertia_frequency: references,
        drivetrain,
        notice: backend.notice,
    })
}

/// Rows of a matrix as JSON arrays.
fn rows(m: &nalgebra::DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|r| Value::Array(m.row(r).iter().map(|&v| json!(v)).collect()))
            .collect(),
    )
}

fn named_values(names: &[String], values: &[f64]) -> Value {
    let mut map = Map::new();
    for (n, v) in names.iter().zip(values) {
        map.insert(n.clone(), json!(v));
    }
    Value::Object(map)
}

/// The state with the largest participation in `pole`.
fn dominant_state<'a>(lin: &'a LinearModel, pole: &Pole) -> &'a str {
    let k = pole
        .participation
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(k, _)| k);
    &lin.state_names[k]
}

fn pole_json(lin: &LinearModel, k: usize, pole: &Pole, named: &[NamedPole]) -> Value {
    let name = named.iter().find(|p| p.pole == k).map(|p| p.name.clone());
    json!({
        "re": pole.value.re,
        "im": pole.value.im,
        "natural_frequency_rad_s": pole.natural_frequency,
        "natural_frequency_hz": pole.natural_frequency / std::f64::consts::TAU,
        "damping_ratio": pole.damping_ratio,
        "dominant_state": dominant_state(lin, pole),
        "name": name,
    })
}

impl Linearized {
    /// The plant.json document (docs/linearize.md): `scenario` as given, the Bode plot's file.
    pub fn plant_json(
        &self,
        scenario_label: &str,
        scenario: &Scenario,
        bode: Option<&str>,
    ) -> Value {
        let lin = &self.model;
        let op = &lin.operating_point;
        let motors: Vec<String> = self
            .drivetrain
            .motors
            .iter()
            .map(|m| format!("u_{}", m.name))
            .collect();
        let base_names = eomgen_runtime::linearize::base_input_names(&scenario.model.base.angles);
        let kind = match self.found {
            Found::Time => "time",
            Found::Equilibrium(_) => "equilibrium",
        };
        let mut point = json!({
            "kind": kind,
            "time": op.time,
            "state": named_values(&lin.state_names, &op.state),
            "voltages": named_values(&motors, &op.voltages),
            "base": named_values(&base_names, &op.base.to_array()),
            "modes": Value::Object(op.modes.iter().map(|(e, m)| (e.clone(), json!(m))).collect()),
        });
        if let Found::Equilibrium(eq) = &self.found {
            point["newton"] = json!({"iterations": eq.iterations, "residual": eq.residual});
        }
        let gears: Vec<Value> = self
            .drivetrain
            .gears
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let label = format!("resonance of gear {}", g.name);
                let resonance = self
                    .named
                    .iter()
                    .find(|p| p.name == label)
                    .map(|p| self.poles[p.pole].natural_frequency);
                json!({
                    "name": g.name,
                    "resonance_rad_s": resonance,
                    "two_inertia_frequency_rad_s": self.two_inertia_frequency[k],
                })
            })
            .collect();
        let found_poles = self.poles.iter().enumerate();
        json!({
            "scenario": scenario_label,
            "model": scenario.model.name,
            "operating_point": point,
            "states": lin.state_names,
            "inputs": lin.input_names,
            "outputs": lin.output_names,
            "A": rows(&lin.a),
            "B": rows(&lin.b),
            "C": rows(&lin.c),
            "D": rows(&lin.d),
            "mechanism_derivatives": lin.route.name(),
            "poles": found_poles.map(|(k, p)| pole_json(lin, k, p, &self.named)).collect::<Vec<_>>(),
            "gears": gears,
            "bode": bode,
        })
    }
}
