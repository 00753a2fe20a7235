//! `eomgen linearize SCENARIO (--at T | --equilibrium) [--inputs …] [--outputs …] -o plant.json
//! [--bode bode.png]`: the plant's linear model around an operating point (docs/linearize.md).
//!
//! The work is the library's (`eomgen::linearize`, which the Python package calls too); this
//! file has the flags, the output files and the Bode plot. Everything that can be checked is
//! checked before any work (exit 2, nothing written); a run that blows up before `T` stops with
//! its time, state and cause (exit 1).

use std::path::PathBuf;
use std::process::ExitCode;

use eomgen::linearize::{
    Failure, Request, check, linearize_scenario, refuse_unlinearized_sections,
};
use eomgen::output::{
    Format, OutputPlan, Slot, StagedFile, XyPanel, XySeries, plot_xy_into, write_summary_into,
};
use eomgen_runtime::linearize::LinearModel;
use eomgen_runtime::linearize::frequency::{frequency_response, grid_around};
use eomgen_runtime::linearize::modal::{NamedPole, Pole};
use eomgen_runtime::scenario::Override;
use eomgen_runtime::{Backend, Scenario};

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

/// The flags of the Bode plot checked (the library checks the rest, [`check`]).
fn check_frequency_range(args: &Args) -> Result<(), CliError> {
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

impl From<Failure> for CliError {
    fn from(f: Failure) -> CliError {
        match f {
            Failure::Input { message, .. } => CliError::Input(message),
            Failure::Failed(message) => CliError::Failed(message),
        }
    }
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    // --- validation: nothing is written before all of it passes
    let scenario = Scenario::from_file_with_overrides(&args.scenario, &args.overrides)
        .map_err(|e| input(e.to_string()))?;
    refuse_unlinearized_sections(&scenario)?;
    let (plan, json_slot, bode_slot) = output_plan(&args, &scenario)?;
    let request = Request {
        at: args.at,
        equilibrium: args.equilibrium,
        inputs: args.inputs.clone(),
        outputs: args.outputs.clone(),
        backend: args.backend,
    };
    check(&scenario, &request)?;
    check_frequency_range(&args)?;

    // --- the operating point and the model
    let found = linearize_scenario(&scenario, &request)?;
    if let Some(n) = &found.notice {
        eprintln!("{n}");
    }
    let label = args.scenario.display().to_string();
    let bode = args.bode.as_ref().map(|p| p.display().to_string());
    let report = found.plant_json(&label, &scenario, bode.as_deref());
    let staging = plan.start()?;
    if let Some(slot) = bode_slot {
        bode_plot(
            staging.file(slot),
            &args,
            &found.model,
            &found.poles,
            &found.named,
        )?;
    }
    write_summary_into(staging.file(json_slot), &report)?;
    staging.commit()?;
    for path in args.bode.iter().chain([&args.output]) {
        println!("wrote {}", path.display());
    }
    print_poles(&found.poles, &found.named);
    Ok(ExitCode::SUCCESS)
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
