//! `eomgen simulate SCENARIO [-o run.csv] [--plot run.png|run.svg] [--summary run.json]
//! [--backend auto|generated|newton-euler] [--duration S] [--no-plot]`: runs a scenario
//! (`docs/scenario-format.md`, "Running a simulation").
//!
//! Everything is validated before any work starts (exit 2, nothing written); a run that blows up
//! stops with the time, the state and the cause (exit 1), its rows kept in `NAME.partial.csv`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use eomgen::output::{
    CsvWriter, ModeBand, Panel, PlotData, Progress, Series, partial_path, plot_run, write_summary,
};
use eomgen_runtime::scenario::Backend;
use eomgen_runtime::simulation::{RunReport, Simulation};
use eomgen_runtime::{Dynamics, Scenario};
use serde_json::{Value, json};

use super::CliError;
use super::backend::{SimulationBackend, simulation_backend};

/// Most rows kept in memory for the plot (the CSV has them all).
const PLOT_POINTS: u64 = 4000;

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
    let mut scenario = Scenario::from_file(&args.scenario).map_err(|e| input(e.to_string()))?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(input(format!(
                "--duration {d}: must be a finite number > 0 (s)"
            )));
        }
        if d > scenario.duration {
            return Err(input(format!(
                "--duration {d}: longer than the scenario's duration ({} s); --duration only shortens a run (tables are checked against the scenario's)",
                scenario.duration
            )));
        }
        if d < scenario.integrator.step {
            return Err(input(format!(
                "--duration {d}: shorter than one integration step ({} s)",
                scenario.integrator.step
            )));
        }
        scenario.duration = d;
    }
    let requested = match args.backend {
        None => scenario.backend,
        Some(BackendChoice::Auto) => Backend::Auto,
        Some(BackendChoice::Generated) => Backend::Generated,
        Some(BackendChoice::NewtonEuler) => Backend::NewtonEuler,
    };
    let outputs = outputs(&args)?;
    let SimulationBackend {
        dynamics,
        name: backend_name,
        notice,
    } = simulation_backend(&scenario, requested).map_err(input)?;
    let mut sim = Simulation::new(&scenario, dynamics)
        .map_err(|e| input(format!("{}: {e}", args.scenario.display())))?;
    let mut csv =
        CsvWriter::create(&outputs.csv, sim.columns()).map_err(|e| input(e.to_string()))?;

    // --- start-up messages
    if let Some(n) = notice {
        eprintln!("{n}");
    }
    for w in sim.step_warnings() {
        eprintln!("eomgen: warning: {}: {w}", args.scenario.display());
    }

    // --- the run
    let stride = sim.expected_rows().div_ceil(PLOT_POINTS).max(1);
    let width = sim.columns().len();
    let mut kept: Vec<f64> = Vec::with_capacity(width * (PLOT_POINTS as usize + 2));
    let mut last: Vec<f64> = vec![0.0; width];
    let mut index: u64 = 0;
    let mut progress = Progress::new(scenario.duration);
    let result = sim.run(
        |row| {
            csv.write_row(row).map_err(|e| e.to_string())?;
            if plot_wanted(&outputs) {
                if index % stride == 0 {
                    kept.extend_from_slice(row);
                }
                last.copy_from_slice(row);
            }
            index += 1;
            Ok(())
        },
        |t| progress.update(t),
    );
    progress.finish();
    if plot_wanted(&outputs) && index > 0 && (index - 1) % stride != 0 {
        kept.extend_from_slice(&last);
    }

    match result {
        Ok(report) => {
            if let Some((t, warnings)) = &report.first_step_rule_break {
                for w in warnings {
                    eprintln!(
                        "eomgen: warning: {}: along the run ({} control periods), first at t = {t} s: {w}",
                        args.scenario.display(),
                        report.step_rule_breaks
                    );
                }
            }
            let csv_path = csv.finish().map_err(|e| CliError::Failed(e.to_string()))?;
            if let Some(plot) = &outputs.plot {
                let data = plot_data(&scenario, &sim, &kept);
                plot_run(plot, &data).map_err(|e| CliError::Failed(e.to_string()))?;
            }
            let summary = summary(
                &args,
                &scenario,
                &sim,
                &report,
                &backend_name,
                &outputs,
                None,
            );
            write_summary(&outputs.summary, &summary)
                .map_err(|e| CliError::Failed(e.to_string()))?;
            print_report(&args, &report, &backend_name, &csv_path, &outputs);
            Ok(ExitCode::SUCCESS)
        }
        Err(failure) => {
            let reason = failure.to_string();
            let partial = csv.finish_partial(&reason).map_err(|e| {
                CliError::Failed(format!("{reason}; and the partial file failed: {e}"))
            })?;
            let summary_path = partial_path(&outputs.summary);
            let summary = summary(
                &args,
                &scenario,
                &sim,
                &failure.report,
                &backend_name,
                &outputs,
                Some(&failure),
            );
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

fn plot_wanted(outputs: &Outputs) -> bool {
    outputs.plot.is_some()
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

fn summary<D: Dynamics>(
    args: &Args,
    scenario: &Scenario,
    sim: &Simulation<D>,
    r: &RunReport,
    backend: &str,
    outputs: &Outputs,
    failure: Option<&eomgen_runtime::simulation::RunFailure>,
) -> Value {
    let final_state: serde_json::Map<String, Value> = r
        .final_state
        .iter()
        .map(|(n, v)| (n.clone(), json!(v)))
        .collect();
    let tracking: Vec<Value> = r
        .tracking
        .iter()
        .map(|a| {
            json!({
                "axis": a.name, "rms_rad": a.rms, "rms_deg": a.rms.to_degrees(), "max_abs_rad": a.max_abs,
                "max_abs_deg": a.max_abs.to_degrees(), "time_of_max_s": a.time_of_max, "samples": a.samples(),
            })
        })
        .collect();
    let log: Vec<Value> = r
        .switch_log
        .iter()
        .map(|s| json!({"t": s.time, "column": format!("{}_{}", s.kind.column_prefix(), sim.switch_element_name(s)), "to": s.to,
            "element": sim.switch_element_name(s), "kind": s.kind.description(s.to), "state": s.state, "state_of": s.kind.state_name()}))
        .collect();
    json!({
        "scenario": args.scenario.display().to_string(),
        "description": scenario.description,
        "model": scenario.model_path.display().to_string(),
        "model_name": scenario.model.name,
        "model_sha256": scenario.model.sha256,
        "backend": backend,
        "method": scenario.integrator.method.name(),
        "switching": match scenario.integrator.switching { eomgen_runtime::scenario::SwitchingPolicy::Thesis => "thesis", _ => "located" },
        "step_s": scenario.integrator.step,
        "control_period_s": scenario.control.period,
        "delay_periods": scenario.control.delay,
        "duration_s": scenario.duration,
        "completed": r.completed,
        "t_end_s": r.t_end,
        "wall_time_s": r.wall_time,
        "rows": r.rows,
        "outputs": {
            "csv": outputs.csv.display().to_string(),
            "plot": outputs.plot.as_ref().map(|p| p.display().to_string()),
            "summary": outputs.summary.display().to_string(),
        },
        "final_state": final_state,
        "tracking": tracking,
        "mode_switches": {
            "total": r.stats.mode_switches,
            "stuck": r.switches.stuck,
            "current_limit": r.switches.current_limit,
            "contact": r.switches.contact,
            "breakaway": r.switches.breakaway,
        },
        "switch_log": log,
        "switches_not_logged": r.switches_not_logged,
        "integrator": {
            "steps": r.stats.steps,
            "rhs_evaluations": r.stats.rhs_evaluations,
            "rejected_steps": r.stats.rejected_steps,
            "event_evaluations": r.stats.event_evaluations,
            "projections": r.stats.projections,
            "located_switches": r.stats.located_switches,
            "chattering_fallbacks": r.stats.chattering_fallbacks,
        },
        "step_warnings": sim.step_warnings().iter().map(|w| w.to_string()).collect::<Vec<_>>(),
        "step_rule_breaks_along_run": r.step_rule_breaks,
        "first_step_rule_break": r.first_step_rule_break.as_ref().map(|(t, w)| json!({"t": t, "warnings": w.iter().map(|w| w.to_string()).collect::<Vec<_>>()})),
        "failure": failure.map(|f| json!({"time_s": f.time, "cause": f.cause, "state": f.state.iter().map(|(n, v)| (n.clone(), json!(v))).collect::<serde_json::Map<_, _>>()})),
    })
}

/// The panels of the plot: load angles with their references, tracking errors, rates, currents,
/// voltages, shaft and friction torques (when present), and the mode bands.
fn plot_data<D: Dynamics>(scenario: &Scenario, sim: &Simulation<D>, kept: &[f64]) -> PlotData {
    let columns = sim.columns();
    let width = columns.len();
    let rows = kept.len() / width;
    let col = |name: &str| columns.iter().position(|c| c == name);
    let values = |j: usize, scale: f64| -> Vec<f64> {
        (0..rows).map(|r| kept[r * width + j] * scale).collect()
    };
    let series = |name: &str, scale: f64, label: &str| {
        col(name).map(|j| Series {
            name: label.to_string(),
            values: values(j, scale),
        })
    };
    let deg = 180.0 / std::f64::consts::PI;
    let system = sim.system();
    let drivetrain = system.drivetrain();
    let coordinates = system.coordinates();
    // rotor angles are N times their loads: show the coordinates that are not a gear's rotor,
    // the controlled ones first so that each reference (dashed) takes its angle's colour
    let references: Vec<&str> = columns
        .iter()
        .filter_map(|c| c.strip_prefix("ref_"))
        .collect();
    let mut shown: Vec<&str> = references
        .iter()
        .copied()
        .filter(|r| coordinates.iter().any(|c| c == r))
        .collect();
    for (j, c) in coordinates.iter().enumerate() {
        if !drivetrain.gears.iter().any(|g| g.rotor == j) && !shown.contains(&c.as_str()) {
            shown.push(c);
        }
    }
    let mut panels = Vec::new();
    let lines = |suffix: &str, scale: f64| -> Vec<Series> {
        shown
            .iter()
            .filter_map(|c| series(&format!("{c}{suffix}"), scale, &format!("{c}{suffix}")))
            .collect()
    };
    panels.push(Panel {
        title: if references.is_empty() {
            "Angles".into()
        } else {
            "Angles (dashed: references)".into()
        },
        y_label: "angle (deg)".into(),
        lines: lines("", deg),
        dashed: references
            .iter()
            .filter_map(|r| series(&format!("ref_{r}"), deg, &format!("ref {r}")))
            .collect(),
    });
    if !references.is_empty() {
        let errors: Vec<Series> = references
            .iter()
            .filter_map(|r| {
                let (jr, jq) = (col(&format!("ref_{r}"))?, col(r)?);
                Some(Series {
                    name: format!("{r} error"),
                    values: (0..rows)
                        .map(|k| (kept[k * width + jr] - kept[k * width + jq]) * deg)
                        .collect(),
                })
            })
            .collect();
        panels.push(Panel {
            title: "Tracking error r - q".into(),
            y_label: "error (deg)".into(),
            lines: errors,
            dashed: vec![],
        });
    }
    panels.push(Panel {
        title: "Rates".into(),
        y_label: "rate (deg/s)".into(),
        lines: lines("_dot", deg),
        dashed: vec![],
    });
    let per_motor = |prefix: &str| -> Vec<Series> {
        drivetrain
            .motors
            .iter()
            .filter_map(|m| {
                series(
                    &format!("{prefix}_{}", m.name),
                    1.0,
                    &format!("{prefix}_{}", m.name),
                )
            })
            .collect()
    };
    if !drivetrain.motors.is_empty() {
        panels.push(Panel {
            title: "Motor currents".into(),
            y_label: "current (A)".into(),
            lines: per_motor("i"),
            dashed: vec![],
        });
        panels.push(Panel {
            title: "Applied motor voltages".into(),
            y_label: "voltage (V)".into(),
            lines: per_motor("u"),
            dashed: vec![],
        });
    }
    if !drivetrain.gears.is_empty() {
        let lines = drivetrain
            .gears
            .iter()
            .filter_map(|g| series(&format!("T_E_{}", g.name), 1.0, &format!("T_E_{}", g.name)))
            .collect();
        panels.push(Panel {
            title: "Gear shaft torques".into(),
            y_label: "torque (N m)".into(),
            lines,
            dashed: vec![],
        });
    }
    let dry: Vec<&String> = columns.iter().filter(|c| c.starts_with("T_as_")).collect();
    if !dry.is_empty() {
        let lines = dry.iter().filter_map(|c| series(c, 1.0, c)).collect();
        panels.push(Panel {
            title: "Dry friction torques".into(),
            y_label: "torque (N m)".into(),
            lines,
            dashed: vec![],
        });
    }
    let mut modes = Vec::new();
    for (j, c) in columns.iter().enumerate() {
        let label = if let Some(name) = c.strip_prefix("stuck_") {
            format!("{name} stuck")
        } else if let Some(name) = c.strip_prefix("saturated_") {
            format!("{name} current limited")
        } else if let Some(name) = c.strip_prefix("contact_") {
            // a gear without backlash (code 2) is always engaged: no band
            if (0..rows).all(|r| kept[r * width + j] == 2.0) {
                continue;
            }
            format!("{name} in contact")
        } else {
            continue;
        };
        modes.push(ModeBand {
            name: label,
            active: (0..rows).map(|r| kept[r * width + j] != 0.0).collect(),
        });
    }
    let name = scenario
        .source
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let title = if scenario.description.is_empty() {
        name
    } else {
        format!("{name}: {}", scenario.description)
    };
    PlotData {
        title,
        time: values(0, 1.0),
        panels,
        modes,
    }
}
