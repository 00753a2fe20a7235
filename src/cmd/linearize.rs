//! `eomgen linearize SCENARIO (--at T | --equilibrium) [--inputs …] [--outputs …] -o plant.json
//! [--bode bode.png]`: the plant's linear model around an operating point (docs/linearize.md).
//!
//! The operating point is the scenario's state at time `T`, simulated (the same run as
//! `eomgen simulate`), or an equilibrium found by Newton's method with the base at rest. The
//! model holds the modes in force there. Everything that can be checked is checked before any
//! work (exit 2, nothing written); a run that blows up before `T` stops with its time, state and
//! cause (exit 1).

use std::path::PathBuf;
use std::process::ExitCode;

use eomgen::backend::simulation_backend;
use eomgen::output::{
    Format, OutputPlan, Slot, StagedFile, XyPanel, XySeries, plot_xy_into, write_summary_into,
};
use eomgen::run::shorten;
use eomgen_runtime::Backend;
use eomgen_runtime::drivetrain::DriveSystem;
use eomgen_runtime::linearize::equilibrium::{Equilibrium, find_equilibrium};
use eomgen_runtime::linearize::frequency::{frequency_response, grid_around};
use eomgen_runtime::linearize::modal::{
    NamedPole, Pole, named_poles, poles, two_inertia_frequency,
};
use eomgen_runtime::linearize::{LinearModel, LinearizeError, Selection, hold_modes, linearize};
use eomgen_runtime::newton_euler_derivatives::NewtonEulerDerivatives;
use eomgen_runtime::scenario::Override;
use eomgen_runtime::simulation::Simulation;
use eomgen_runtime::{BaseMotion, Dynamics, Scenario};
use serde_json::{Map, Value, json};

use super::{CliError, backend_parser};

/// Points of the Bode plot's frequency grid.
const BODE_POINTS: usize = 600;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML, docs/scenario-format.md).
    pub scenario: PathBuf,
    /// Operating point: the scenario's state at this time, s (simulated; 0 = the initial state).
    #[arg(
        long,
        required_unless_present = "equilibrium",
        conflicts_with = "equilibrium"
    )]
    pub at: Option<f64>,
    /// Operating point: an equilibrium (q̇ = 0, ẋ = 0) with the base at rest at its t = 0
    /// attitude and the scenario's initial voltages, by Newton's method from the initial state.
    #[arg(long)]
    pub equilibrium: bool,
    /// Inputs, comma-separated: u_<motor>, T_ext_<coordinate>, base inputs [default: every
    /// motor voltage].
    #[arg(long, value_delimiter = ',')]
    pub inputs: Vec<String>,
    /// Outputs, comma-separated CSV column names [default: every coordinate].
    #[arg(long, value_delimiter = ',')]
    pub outputs: Vec<String>,
    /// The linear model, JSON (docs/linearize.md, "plant.json").
    #[arg(short, long)]
    pub output: PathBuf,
    /// Bode plot (.png or .svg) of every input to every output.
    #[arg(long)]
    pub bode: Option<PathBuf>,
    /// Frequency range of the Bode plot, Hz: LOW,HIGH [default: a decade beyond the poles].
    #[arg(long, value_delimiter = ',', num_args = 2)]
    pub frequency_range: Option<Vec<f64>>,
    /// Backend of J and f for the run to T; overrides the scenario's `backend`.
    #[arg(long, value_parser = backend_parser(Backend::SIMULATION_NAMES))]
    pub backend: Option<Backend>,
    /// Override a field of the scenario or its model, PATH=VALUE (as `eomgen simulate --set`).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub overrides: Vec<Override>,
}

fn input(m: impl Into<String>) -> CliError {
    CliError::Input(m.into())
}

/// The output plan of `-o` and `--bode` (the slot of `--bode`, if given), checked against each
/// other, the scenario and its model.
fn output_plan(
    args: &Args,
    scenario: &Scenario,
) -> Result<(OutputPlan, Slot, Option<Slot>), CliError> {
    let mut plan = OutputPlan::new();
    plan.scenario_inputs(scenario);
    let json = plan.output("-o", &args.output, Format::JSON)?;
    let bode = match &args.bode {
        Some(path) => Some(plan.output("--bode", path, Format::PLOT)?),
        None => None,
    };
    Ok((plan, json, bode))
}

/// Every flag checked against the scenario: the files, `--at` within the run, the range.
fn check_args(args: &Args, scenario: &Scenario) -> Result<(), CliError> {
    if let Some(t) = args.at {
        if !(t.is_finite() && t >= 0.0 && t <= scenario.duration) {
            return Err(input(format!(
                "--at {t}: must be a time within the scenario's run, 0 to {} s",
                scenario.duration
            )));
        }
    }
    if let Some(range) = &args.frequency_range {
        let ok = range.iter().all(|f| f.is_finite() && *f > 0.0) && range[0] < range[1];
        if !ok {
            return Err(input(format!(
                "--frequency-range {},{}: must be two frequencies 0 < LOW < HIGH, Hz",
                range[0], range[1]
            )));
        }
    }
    Ok(())
}

/// Refuses the sections whose partials the linear model does not have (the end loads' `Q(q)`,
/// the joint control's feedback): linearizing without them would be silently wrong.
fn refuse_unlinearized_sections(scenario: &Scenario) -> Result<(), CliError> {
    for (active, section) in [
        (scenario.end_loads.is_active(), "end_loads"),
        (scenario.joint_control.is_active(), "joint_control"),
    ] {
        if active {
            return Err(input(format!(
                "{}: {section}: the linear model does not include [{section}] yet; remove it to linearize",
                scenario.source.display()
            )));
        }
    }
    Ok(())
}

/// The drive system that is linearized.
type Plant = DriveSystem<Box<dyn Dynamics>>;

/// How the operating point was found, for the report.
enum Found {
    Time,
    Equilibrium(Equilibrium),
}

/// The drive system to linearize: the scenario's model on `dynamics` (a second instance of the
/// simulation's backend) with the scenario's base motion and disturbances. The mechanism's
/// derivatives are the backend's where it has them (a generated model whose file says
/// `derivatives = true`), else the complex step through Newton-Euler (docs/linearize.md).
fn plant_system(
    scenario: &Scenario,
    dynamics: Box<dyn Dynamics>,
) -> Result<Plant, CliError> {
    let model = &scenario.model;
    let values = model.default_values();
    DriveSystem::from_model(
        model,
        &values,
        dynamics,
        Box::new(scenario.base_motion.clone()),
        Box::new(scenario.disturbances.clone()),
    )
    .map_err(|e| input(format!("{}: {e}", scenario.source.display())))
}

/// The operating point: `(t, x)` with the modes held on `system`, which holds the voltages.
/// `--at T`: the simulation run to `T`, its final state and held voltages; `--equilibrium`:
/// Newton's method from the initial state with the base at rest.
fn operating_point(
    args: &Args,
    scenario: &Scenario,
    sim: &mut Simulation<Box<dyn Dynamics>>,
    system: &mut Plant,
    derivatives: &mut NewtonEulerDerivatives,
) -> Result<(f64, Vec<f64>, Found), CliError> {
    let policy = scenario.integrator.switching;
    let source = args.scenario.display();
    if args.equilibrium {
        let attitude = system.base_motion_at(0.0).angles;
        system.set_base_motion_source(Box::new(BaseMotion {
            angles: attitude,
            ..BaseMotion::FIXED
        }));
        system.set_voltages(&scenario.control.initial_voltages);
        let start = sim.system().scenario_initial_state(&scenario.initial);
        let eq = find_equilibrium(system, derivatives, policy, 0.0, &start)
            .map_err(|e| CliError::Failed(format!("{source}: --equilibrium: {e}")))?;
        let mut x = eq.state.clone();
        hold_modes(system, policy, 0.0, &mut x);
        return Ok((0.0, x, Found::Equilibrium(eq)));
    }
    let (t, mut x) = if args.at == Some(0.0) {
        system.set_voltages(&scenario.control.initial_voltages);
        (0.0, sim.system().scenario_initial_state(&scenario.initial))
    } else {
        let report = sim
            .run(|_| Ok(()), |_| {})
            .map_err(|failure| CliError::Failed(format!("{source}: {failure}")))?;
        system.set_voltages(sim.system().commanded_voltages());
        let x = report.final_state.iter().map(|(_, v)| *v).collect();
        (report.t_end, x)
    };
    hold_modes(system, policy, t, &mut x);
    Ok((t, x, Found::Time))
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    // --- validation: nothing is written before all of it passes
    let mut scenario = Scenario::from_file_with_overrides(&args.scenario, &args.overrides)
        .map_err(|e| input(e.to_string()))?;
    refuse_unlinearized_sections(&scenario)?;
    let (plan, json_slot, bode_slot) = output_plan(&args, &scenario)?;
    check_args(&args, &scenario)?;
    if let Some(t) = args.at.filter(|&t| t > 0.0) {
        shorten(&mut scenario, t, "--at").map_err(|e| input(e.0))?;
    }
    let requested = args.backend.unwrap_or(scenario.backend);
    let backend = simulation_backend(&scenario, requested).map_err(|e| input(e.to_string()))?;
    let mut sim = Simulation::new(&scenario, backend.dynamics)
        .map_err(|e| input(format!("{}: {e}", args.scenario.display())))?;
    // the same choice again (it is deterministic): the plant's own instance of the backend
    let plant_backend =
        simulation_backend(&scenario, requested).map_err(|e| input(e.to_string()))?;
    let mut system = plant_system(&scenario, plant_backend.dynamics)?;
    let model = &scenario.model;
    let mechanism = model
        .mechanism(&model.default_values())
        .map_err(|e| input(e.to_string()))?;
    let mut derivatives = NewtonEulerDerivatives::new(mechanism);
    let selection = Selection {
        inputs: args.inputs.clone(),
        outputs: args.outputs.clone(),
    };
    let x0 = sim.system().scenario_initial_state(&scenario.initial);
    check_names(&mut system, &mut derivatives, &scenario, &selection, &x0)?;
    if let Some(n) = backend.notice {
        eprintln!("{n}");
    }

    // --- the operating point and the model
    let (t, x, found) = operating_point(&args, &scenario, &mut sim, &mut system, &mut derivatives)?;
    let angles = model.base.angles.clone();
    let lin = linearize(&mut system, &mut derivatives, &angles, t, &x, &selection)
        .map_err(|e| CliError::Failed(format!("{}: {e}", args.scenario.display())))?;
    let found_poles = poles(&lin.a);
    let drivetrain = system.drivetrain().clone();
    let named = named_poles(&lin, &drivetrain, &found_poles);
    let mass = mass_matrix_at(derivatives.mechanism(), &x, system.dof());
    let references = two_inertia_frequency(&drivetrain, &mass);
    let report = plant_json(
        &args,
        &scenario,
        &lin,
        &found,
        &found_poles,
        &named,
        &references,
        &drivetrain,
    );
    let staging = plan.start()?;
    if let Some(slot) = bode_slot {
        bode_plot(staging.file(slot), &args, &lin, &found_poles, &named)?;
    }
    write_summary_into(staging.file(json_slot), &report)?;
    staging.commit()?;
    for path in args.bode.iter().chain([&args.output]) {
        println!("wrote {}", path.display());
    }
    print_poles(&found_poles, &named);
    Ok(ExitCode::SUCCESS)
}

/// The input and output names refused before any work (exit 2): a linearization of the initial
/// state `x0` answers for the names; its other errors, if any, are left to the real one.
fn check_names(
    system: &mut Plant,
    derivatives: &mut NewtonEulerDerivatives,
    scenario: &Scenario,
    selection: &Selection,
    x0: &[f64],
) -> Result<(), CliError> {
    let angles = scenario.model.base.angles.clone();
    match linearize(system, derivatives, &angles, 0.0, x0, selection) {
        Err(
            e @ (LinearizeError::UnknownInput { .. }
            | LinearizeError::UnknownOutput { .. }
            | LinearizeError::NotLinearizable { .. }),
        ) => Err(input(format!("{}: {e}", scenario.source.display()))),
        _ => Ok(()),
    }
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

#[allow(clippy::too_many_arguments)]
fn plant_json(
    args: &Args,
    scenario: &Scenario,
    lin: &LinearModel,
    found: &Found,
    found_poles: &[Pole],
    named: &[NamedPole],
    references: &[f64],
    drivetrain: &eomgen_runtime::model::Drivetrain,
) -> Value {
    let op = &lin.operating_point;
    let motors: Vec<String> = drivetrain
        .motors
        .iter()
        .map(|m| format!("u_{}", m.name))
        .collect();
    let base_names = eomgen_runtime::linearize::base_input_names(&scenario.model.base.angles);
    let kind = match found {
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
    if let Found::Equilibrium(eq) = found {
        point["newton"] = json!({"iterations": eq.iterations, "residual": eq.residual});
    }
    let gears: Vec<Value> = drivetrain
        .gears
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let label = format!("resonance of gear {}", g.name);
            let resonance = named
                .iter()
                .find(|p| p.name == label)
                .map(|p| found_poles[p.pole].natural_frequency);
            json!({
                "name": g.name,
                "resonance_rad_s": resonance,
                "two_inertia_frequency_rad_s": references[k],
            })
        })
        .collect();
    json!({
        "scenario": args.scenario.display().to_string(),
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
        "poles": found_poles.iter().enumerate().map(|(k, p)| pole_json(lin, k, p, named)).collect::<Vec<_>>(),
        "gears": gears,
        "bode": args.bode.as_ref().map(|p| p.display().to_string()),
    })
}

/// Magnitude and phase of every input to every output, with the named poles marked at their
/// natural frequencies.
fn bode_plot(
    file: &StagedFile,
    args: &Args,
    lin: &LinearModel,
    found_poles: &[Pole],
    named: &[NamedPole],
) -> Result<(), CliError> {
    let tau = std::f64::consts::TAU;
    let grid = match &args.frequency_range {
        Some(r) => {
            eomgen_runtime::linearize::frequency::log_grid(r[0] * tau, r[1] * tau, BODE_POINTS)
        }
        None => {
            let w: Vec<f64> = found_poles.iter().map(|p| p.natural_frequency).collect();
            grid_around(&w, BODE_POINTS)
        }
    };
    let response = frequency_response(lin, &grid).map_err(|e| CliError::Failed(e.to_string()))?;
    let hz: Vec<f64> = grid.iter().map(|w| w / tau).collect();
    let mut magnitude = Vec::new();
    let mut phase = Vec::new();
    for (o, out) in lin.output_names.iter().enumerate() {
        for (i, inp) in lin.input_names.iter().enumerate() {
            let name = format!("{inp} → {out}");
            let zip = |v: Vec<f64>| hz.iter().copied().zip(v).collect();
            magnitude.push(XySeries {
                name: name.clone(),
                points: zip(response.magnitude_db(o, i)),
                markers: false,
            });
            phase.push(XySeries {
                name,
                points: zip(response.phase_deg(o, i)),
                markers: false,
            });
        }
    }
    let lines: Vec<(f64, String)> = named
        .iter()
        .map(|p| {
            let f = found_poles[p.pole].natural_frequency / tau;
            (f, format!("{} ({f:.3} Hz)", p.name))
        })
        .collect();
    let panel = |title: &str, y: &str, series| XyPanel {
        title: title.into(),
        x_label: "frequency (Hz)".into(),
        y_label: y.into(),
        log_x: true,
        log_y: false,
        equal_scales: false,
        series,
        vertical_lines: lines.clone(),
    };
    let title = format!(
        "{}: linear model at {}",
        args.scenario.display(),
        if args.equilibrium {
            "the equilibrium".to_string()
        } else {
            format!("t = {} s", lin.operating_point.time)
        }
    );
    plot_xy_into(
        file,
        &title,
        &[
            panel("magnitude", "|G| (dB)", magnitude),
            panel("phase", "phase (deg)", phase),
        ],
    )
    .map_err(CliError::from)
}

/// The poles on stdout, one line each.
fn print_poles(found_poles: &[Pole], named: &[NamedPole]) {
    for (k, p) in found_poles.iter().enumerate() {
        let name = named
            .iter()
            .find(|n| n.pole == k)
            .map(|n| format!("  {}", n.name))
            .unwrap_or_default();
        let zeta = p
            .damping_ratio
            .map_or("-".to_string(), |z| format!("{z:.4}"));
        println!(
            "pole {:>+12.5e} {:>+12.5e}i  ω_n = {:.5e} rad/s  ζ = {zeta}{name}",
            p.value.re, p.value.im, p.natural_frequency
        );
    }
}
