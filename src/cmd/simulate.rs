//! `eomgen simulate SCENARIO [-o run.csv] [--plot run.png|run.svg] [--summary run.json]
//! [--backend auto|generated|newton-euler] [--duration S] [--no-plot]`: runs a scenario
//! (`docs/scenario-format.md`, "Running a simulation").
//!
//! Everything is validated before any work starts, the outputs included (exit 2, nothing
//! written); a run that blows up stops with the time, the state and the cause (exit 1), its rows
//! kept in `NAME.partial.csv` and its summary in `NAME.partial.json`. SIGINT or SIGTERM stops the
//! run at the next output row, removes the temporary files and exits 130 or 143.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;

use eomgen::output::{
    CsvWriter, Format, OutputPlan, Progress, Slot, Staging, plot_run_into, write_summary_into,
};
use eomgen::run::{
    OutputNames, RunFailed, RunOutput, ScenarioRun, plot_data, shorten, step_rule_break_warnings,
};
use eomgen_runtime::Backend;
use eomgen_runtime::Scenario;
use eomgen_runtime::scenario::Override;
use eomgen_runtime::simulation::RunReport;

use super::interrupt::Interrupt;
use super::{CliError, backend_parser};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML, docs/scenario-format.md).
    pub scenario: PathBuf,
    /// CSV of the run [default: out/<scenario name>.csv, out/ created if missing].
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Plot, .png or .svg [default: the CSV path with .png].
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Do not draw a plot.
    #[arg(long, conflicts_with = "plot")]
    pub no_plot: bool,
    /// JSON summary [default: the CSV path with .json].
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Backend of J and f; overrides the scenario's `backend`.
    #[arg(long, value_parser = backend_parser(Backend::SIMULATION_NAMES))]
    pub backend: Option<Backend>,
    /// Simulated time, s; overrides the scenario's `duration` (shorter runs only).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Override a field of the scenario or its model, PATH=VALUE (repeatable; `model.` paths
    /// address the model file; validated as a set): --set control.pid.alpha.kp=400
    /// --set model.parameters.m2=1.2 (docs/scenario-format.md "Overrides").
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub overrides: Vec<Override>,
}

/// The three output files, and their slots in the output plan.
struct Outputs {
    csv: PathBuf,
    plot: Option<PathBuf>,
    summary: PathBuf,
    csv_slot: Slot,
    plot_slot: Option<Slot>,
    summary_slot: Slot,
}

fn input(m: impl Into<String>) -> CliError {
    CliError::Input(m.into())
}

/// The output paths from the flags and defaults, planned: checked against each other, the
/// scenario and its model (`docs/scenario-format.md`, "Running a simulation"). The default
/// folder `out/` is created only when the run starts.
fn outputs(args: &Args, scenario: &Scenario) -> Result<(OutputPlan, Outputs), CliError> {
    let mut plan = OutputPlan::new();
    plan.scenario_inputs(scenario);
    let csv = match &args.output {
        Some(p) => p.clone(),
        None => {
            let stem = args
                .scenario
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_else(|| "run".into());
            plan.folder("out/ (the default output folder)", Path::new("out"))?;
            Path::new("out").join(format!("{stem}.csv"))
        }
    };
    let summary = args
        .summary
        .clone()
        .unwrap_or_else(|| csv.with_extension("json"));
    let plot = match args.no_plot {
        true => None,
        false => Some(
            args.plot
                .clone()
                .unwrap_or_else(|| csv.with_extension("png")),
        ),
    };
    let csv_slot = plan.output_with_partial("-o", &csv, Format::ANY)?;
    let summary_slot = plan.output_with_partial("--summary", &summary, Format::ANY)?;
    let plot_slot = match &plot {
        Some(p) => Some(plan.output("--plot", p, Format::PLOT)?),
        None => None,
    };
    let outputs = Outputs {
        csv,
        plot,
        summary,
        csv_slot,
        plot_slot,
        summary_slot,
    };
    Ok((plan, outputs))
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    // --- validation: nothing is written (no folder created) before all of it passes
    let mut scenario = Scenario::from_file_with_overrides(&args.scenario, &args.overrides)
        .map_err(|e| input(e.to_string()))?;
    if let Some(d) = args.duration {
        shorten(&mut scenario, d, "--duration").map_err(|e| input(e.0))?;
    }
    let requested = args.backend.unwrap_or(scenario.backend);
    let (plan, outputs) = outputs(&args, &scenario)?;
    let origin = match args.backend {
        Some(_) => "--backend".to_string(),
        None => format!("{}: backend =", args.scenario.display()),
    };
    let mut run = ScenarioRun::new(scenario, requested).map_err(|e| {
        // the backend's refusal names where the backend was asked for: the flag or the field
        match e.0.strip_prefix("backend generated: ") {
            Some(reason) => input(format!("{origin} \"generated\": {reason}")),
            None => input(e.0),
        }
    })?;

    // --- start-up: the signal handlers, then the temporary files
    let interrupt = Interrupt::install()?;
    let staging = plan.start()?;
    let mut csv = CsvWriter::create(staging.file(outputs.csv_slot), run.columns())?;
    if let Some(n) = run.notice() {
        eprintln!("{n}");
    }
    for w in run.step_warnings() {
        eprintln!("eomgen: warning: {}: {w}", args.scenario.display());
    }

    // --- the run: a signal stops it at the next output row
    let mut progress = Progress::new(run.scenario().duration);
    let result = run.execute(
        |row| {
            if interrupt.flag().load(Ordering::Relaxed) {
                return Err("interrupted".into());
            }
            Ok(csv.write_row(row)?)
        },
        |t| progress.update(t),
        outputs.plot.is_some(),
    );
    progress.finish();
    interrupt.check("nothing written")?;
    match result {
        Ok(output) => finish_run(&args, &run, output, csv, staging, &outputs),
        Err(failed) => Err(finish_blow_up(&args, &run, &failed, csv, staging, &outputs)),
    }
}

/// A completed run: the CSV, the plot and the summary written and renamed together.
fn finish_run(
    args: &Args,
    run: &ScenarioRun,
    output: RunOutput,
    csv: CsvWriter,
    staging: Staging,
    outputs: &Outputs,
) -> Result<ExitCode, CliError> {
    let RunOutput { report, plot_rows } = output;
    for line in step_rule_break_warnings(&report, &args.scenario.display().to_string()) {
        eprintln!("{line}");
    }
    csv.finish()?;
    if let (Some(slot), Some(kept)) = (outputs.plot_slot, plot_rows) {
        let data = plot_data(&run.plot_layout(), &kept);
        plot_run_into(staging.file(slot), &data)?;
    }
    let summary = run.summary(&report, &output_names(outputs), None);
    write_summary_into(staging.file(outputs.summary_slot), &summary)?;
    staging.commit()?;
    print_report(args, &report, run.backend_name(), outputs);
    Ok(ExitCode::SUCCESS)
}

/// A blown-up run: the rows so far and the summary with the failure, as `NAME.partial.csv` and
/// `NAME.partial.json` (no plot); the final names are left untouched. The error to report.
fn finish_blow_up(
    args: &Args,
    run: &ScenarioRun,
    failed: &RunFailed,
    csv: CsvWriter,
    staging: Staging,
    outputs: &Outputs,
) -> CliError {
    let failure = &failed.failure;
    let reason = failure.to_string();
    let summary = run.summary(&failure.report, &output_names(outputs), Some(failure));
    let written = csv
        .finish_partial(&reason)
        .and_then(|()| write_summary_into(staging.file(outputs.summary_slot), &summary))
        .and_then(|()| staging.commit_partial(&[outputs.csv_slot, outputs.summary_slot]));
    match written {
        Err(e) => CliError::Failed(format!("{reason}; and the partial files failed: {e}")),
        Ok(paths) => CliError::Failed(format!(
            "{}: {reason}\nthe {} rows computed so far are in {} (summary {})",
            args.scenario.display(),
            failure.report.rows,
            paths[0].display(),
            paths[1].display()
        )),
    }
}

/// The output files as the summary names them.
fn output_names(outputs: &Outputs) -> OutputNames {
    OutputNames {
        csv: Some(outputs.csv.display().to_string()),
        plot: outputs.plot.as_ref().map(|p| p.display().to_string()),
        summary: Some(outputs.summary.display().to_string()),
    }
}

fn print_report(args: &Args, r: &RunReport, backend: &str, outputs: &Outputs) {
    println!(
        "{}: simulated {} s in {:.3} s wall ({backend}): {} steps, {} evaluations, {} rejected, {} mode switches ({} located)",
        args.scenario.display(),
        r.t_end,
        r.wall_time,
        r.stats.steps,
        r.stats.rhs_evaluations,
        r.stats.rejected_steps,
        r.stats.mode_switches,
        r.stats.located_switches
    );
    let timing = &r.rhs_timing;
    if let (Some(seconds), Some(share)) = (
        timing.seconds_per_evaluation(),
        timing.mass_matrix_and_bias_share(),
    ) {
        println!(
            "  right-hand side: {:.3} µs per evaluation, {:.0} % of it in J + f or the forward dynamics ({} of {} evaluations timed)",
            seconds * 1e6,
            share * 100.0,
            timing.timed,
            timing.evaluations
        );
    }
    for a in &r.tracking {
        println!(
            "  tracking {}: rms {:.4e} rad ({:.4} deg), max {:.4e} rad at t = {} s",
            a.name,
            a.rms,
            a.rms.to_degrees(),
            a.max_abs,
            a.time_of_max
        );
    }
    let mut written = vec![
        outputs.csv.display().to_string(),
        outputs.summary.display().to_string(),
    ];
    if let Some(p) = &outputs.plot {
        written.push(p.display().to_string());
    }
    println!("  wrote {}", written.join(", "));
}
