//! `eomgen simulate SCENARIO [-o run.csv] [--plot run.png|run.svg] [--summary run.json]
//! [--backend auto|generated|newton-euler] [--duration S] [--no-plot]`: runs a scenario
//! (`docs/scenario-format.md`, "Running a simulation").
//!
//! Everything is validated before any work starts (exit 2, nothing written); a run that blows up
//! stops with the time, the state and the cause (exit 1), its rows kept in `NAME.partial.csv`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use eomgen::output::{CsvWriter, Progress, partial_path, plot_run, write_summary};
use eomgen::run::{
    OutputNames, RunOutput, ScenarioRun, plot_data, shorten, step_rule_break_warnings,
};
use eomgen_runtime::Scenario;
use eomgen_runtime::scenario::{Backend, Override};
use eomgen_runtime::simulation::RunReport;

use super::CliError;

/// `--backend` of `eomgen simulate`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendChoice {
    Auto,
    Generated,
    NewtonEuler,
}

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
    #[arg(long, value_enum)]
    pub backend: Option<BackendChoice>,
    /// Simulated time, s; overrides the scenario's `duration` (shorter runs only).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Override a field of the scenario or its model, PATH=VALUE (repeatable; `model.` paths
    /// address the model file; validated as a set): --set control.pid.alpha.kp=400
    /// --set model.parameters.m2=1.2 (docs/scenario-format.md "Overrides").
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub overrides: Vec<Override>,
}

/// The three output files.
struct Outputs {
    csv: PathBuf,
    plot: Option<PathBuf>,
    summary: PathBuf,
}

fn input(m: impl Into<String>) -> CliError {
    CliError::Input(m.into())
}

fn with_extension(path: &Path, ext: &str) -> PathBuf {
    path.with_extension(ext)
}

/// Output paths from the flags and defaults, checked: plot format, distinct names, folders exist.
fn outputs(args: &Args) -> Result<Outputs, CliError> {
    let csv = match &args.output {
        Some(p) => p.clone(),
        None => {
            let stem = args
                .scenario
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_else(|| "run".into());
            let dir = PathBuf::from("out");
            if !dir.is_dir() {
                std::fs::create_dir_all(&dir).map_err(|e| {
                    input(format!(
                        "out/: cannot create the default output folder: {e}"
                    ))
                })?;
            }
            dir.join(format!("{stem}.csv"))
        }
    };
    let summary = args
        .summary
        .clone()
        .unwrap_or_else(|| with_extension(&csv, "json"));
    let plot = if args.no_plot {
        None
    } else {
        Some(
            args.plot
                .clone()
                .unwrap_or_else(|| with_extension(&csv, "png")),
        )
    };
    if let Some(p) = &plot {
        let ext = p
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        if ext != "png" && ext != "svg" {
            return Err(input(format!(
                "--plot {}: unknown plot format {ext:?}: use .png or .svg",
                p.display()
            )));
        }
    }
    let mut named: Vec<(&str, &Path)> = vec![("-o", &csv), ("--summary", &summary)];
    if let Some(p) = &plot {
        named.push(("--plot", p));
    }
    for (i, (flag, path)) in named.iter().enumerate() {
        if let Some((other, _)) = named[..i].iter().find(|(_, q)| q == path) {
            return Err(input(format!(
                "{flag} {}: the same file as {other}",
                path.display()
            )));
        }
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !dir.is_dir() {
            return Err(input(format!(
                "{flag} {}: folder {} does not exist",
                path.display(),
                dir.display()
            )));
        }
        if path.is_dir() {
            return Err(input(format!("{flag} {}: is a folder", path.display())));
        }
        if *path == args.scenario.as_path() {
            return Err(input(format!(
                "{flag} {}: would overwrite the scenario file",
                path.display()
            )));
        }
    }
    Ok(Outputs { csv, plot, summary })
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    // --- validation: nothing is written before all of it passes (except the default out/ folder)
    let mut scenario = Scenario::from_file_with_overrides(&args.scenario, &args.overrides)
        .map_err(|e| input(e.to_string()))?;
    if let Some(d) = args.duration {
        shorten(&mut scenario, d, "--duration").map_err(|e| input(e.0))?;
    }
    let requested = match args.backend {
        None => scenario.backend,
        Some(BackendChoice::Auto) => Backend::Auto,
        Some(BackendChoice::Generated) => Backend::Generated,
        Some(BackendChoice::NewtonEuler) => Backend::NewtonEuler,
    };
    let outputs = outputs(&args)?;
    let mut run = ScenarioRun::new(scenario, requested).map_err(|e| input(e.0))?;
    let mut csv =
        CsvWriter::create(&outputs.csv, run.columns()).map_err(|e| input(e.to_string()))?;

    // --- start-up messages
    if let Some(n) = run.notice() {
        eprintln!("{n}");
    }
    for w in run.step_warnings() {
        eprintln!("eomgen: warning: {}: {w}", args.scenario.display());
    }

    // --- the run
    let mut progress = Progress::new(run.scenario().duration);
    let result = run.execute(
        |row| csv.write_row(row).map_err(|e| e.to_string()),
        |t| progress.update(t),
        outputs.plot.is_some(),
    );
    progress.finish();
    let names = output_names(&outputs);
    match result {
        Ok(RunOutput { report, plot_rows }) => {
            for line in step_rule_break_warnings(&report, &args.scenario.display().to_string()) {
                eprintln!("{line}");
            }
            let csv_path = csv.finish().map_err(|e| CliError::Failed(e.to_string()))?;
            if let (Some(plot), Some(kept)) = (&outputs.plot, plot_rows) {
                let data = plot_data(&run.plot_layout(), &kept);
                plot_run(plot, &data).map_err(|e| CliError::Failed(e.to_string()))?;
            }
            let summary = run.summary(&report, &names, None);
            write_summary(&outputs.summary, &summary)
                .map_err(|e| CliError::Failed(e.to_string()))?;
            print_report(&args, &report, run.backend_name(), &csv_path, &outputs);
            Ok(ExitCode::SUCCESS)
        }
        Err(failed) => {
            let failure = &failed.failure;
            let reason = failure.to_string();
            let partial = csv.finish_partial(&reason).map_err(|e| {
                CliError::Failed(format!("{reason}; and the partial file failed: {e}"))
            })?;
            let summary_path = partial_path(&outputs.summary);
            let summary = run.summary(&failure.report, &names, Some(failure));
            let _ = write_summary(&summary_path, &summary);
            Err(CliError::Failed(format!(
                "{}: {reason}\nthe {} rows computed so far are in {} (summary {})",
                args.scenario.display(),
                failure.report.rows,
                partial.display(),
                summary_path.display()
            )))
        }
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

fn print_report(args: &Args, r: &RunReport, backend: &str, csv: &Path, outputs: &Outputs) {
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
        csv.display().to_string(),
        outputs.summary.display().to_string(),
    ];
    if let Some(p) = &outputs.plot {
        written.push(p.display().to_string());
    }
    println!("  wrote {}", written.join(", "));
}
