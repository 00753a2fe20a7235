//! `eomgen sweep SWEEP.toml -o results.parquet [--jobs N] [--resume] [--csv results.csv]
//! [--plot summary.png|.svg] [--plot-metric NAME]`: many runs of one scenario with varied
//! fields (`docs/sweep-format.md`), one table row per sample.
//!
//! Everything — the sweep file, every sample's scenario, the outputs, a resumed table — is
//! checked before any run (exit 2, nothing written). Ctrl-C stops at the next output row of each
//! running sample and writes the samples done so far (a valid table; exit 130); `--resume`
//! runs the rest.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use eomgen::output::{AtomicFile, plot_sweep};
use eomgen_runtime::Scenario;
use eomgen_runtime::simulation::{RunReport, Simulation};
use eomgen_sweep::table::TableLayout;
use eomgen_sweep::{
    Description, Prepared, Row, RowSink, RunError, Simulator, Status, Sweep, prepare, run_samples,
};

use super::CliError;
use eomgen::backend::simulation_backend;

/// Runs a sample's scenario as `eomgen simulate` does (the scenario's backend, no progress).
struct ScenarioSimulator;

impl Simulator for ScenarioSimulator {
    fn describe(&self, scenario: &Scenario) -> Result<Description, String> {
        let backend = simulation_backend(scenario, scenario.backend)?;
        let sim = Simulation::new(scenario, backend.dynamics).map_err(|e| e.to_string())?;
        let columns = sim.columns().to_vec();
        let axes = columns
            .iter()
            .filter_map(|c| c.strip_prefix("ref_").map(String::from))
            .collect();
        Ok(Description {
            columns,
            axes,
            states: sim.state_names().to_vec(),
        })
    }

    fn run(&self, scenario: &Scenario, sink: &mut dyn RowSink) -> Result<RunReport, RunError> {
        let backend = simulation_backend(scenario, scenario.backend).map_err(RunError::Setup)?;
        let mut sim = Simulation::new(scenario, backend.dynamics)
            .map_err(|e| RunError::Setup(e.to_string()))?;
        sim.run(|row| sink.row(row), |_| {})
            .map_err(|f| RunError::Stopped(Box::new(f)))
    }
}

#[derive(clap::Args)]
pub struct Args {
    /// Sweep file (TOML, docs/sweep-format.md).
    pub sweep: PathBuf,
    /// Results table, Apache Parquet (.parquet).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Worker threads [default: every core].
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub jobs: Option<u16>,
    /// Keep the samples already in the table given by -o and run only the others.
    #[arg(long)]
    pub resume: bool,
    /// The same table as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Summary plot (.png or .svg): histograms of the metrics, scatter of each field.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The metric of the scatter plots [default: the sweep file's `[plot] metric`, else the
    /// first metric].
    #[arg(long)]
    pub plot_metric: Option<String>,
}

fn input(m: impl Into<String>) -> CliError {
    CliError::Input(m.into())
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

/// The output paths, checked: extensions, distinct, folders exist, no input overwritten.
fn check_outputs(args: &Args, sweep: &Sweep) -> Result<(), CliError> {
    if extension(&args.output) != "parquet" {
        return Err(input(format!(
            "-o {}: the table is written as Apache Parquet: name it .parquet (--csv writes CSV)",
            args.output.display()
        )));
    }
    if let Some(p) = &args.plot {
        if !matches!(extension(p).as_str(), "png" | "svg") {
            return Err(input(format!(
                "--plot {}: unknown plot format {:?}: use .png or .svg",
                p.display(),
                extension(p)
            )));
        }
    }
    let mut named: Vec<(&str, &Path)> = vec![("-o", &args.output)];
    named.extend(args.csv.as_deref().map(|p| ("--csv", p)));
    named.extend(args.plot.as_deref().map(|p| ("--plot", p)));
    let inputs = [&sweep.source, &sweep.scenario];
    for (i, (flag, path)) in named.iter().enumerate() {
        if let Some((other, _)) = named[..i].iter().find(|(_, q)| same_file(q, path)) {
            return Err(input(format!(
                "{flag} {}: the same file as {other}",
                path.display()
            )));
        }
        if inputs.iter().any(|q| same_file(q, path)) {
            return Err(input(format!(
                "{flag} {}: would overwrite an input file",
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
    }
    Ok(())
}

/// Whether two paths name one file (by identity when both exist, else by spelling).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// The rows already in the table (with `--resume`), checked to be this sweep's.
fn resumed_rows(args: &Args, table: &TableLayout) -> Result<Vec<Row>, CliError> {
    if !args.resume {
        return Ok(Vec::new());
    }
    if !args.output.is_file() {
        return Err(input(format!(
            "-o {}: --resume: no table to resume (run without --resume to start the sweep)",
            args.output.display()
        )));
    }
    let rows = table
        .read_parquet(&args.output)
        .map_err(|e| input(format!("-o {}: --resume: {e}", args.output.display())))?;
    let total = table.samples;
    if let Some(r) = rows.iter().find(|r| r.index >= total) {
        return Err(input(format!(
            "-o {}: --resume: row of sample {} but the sweep has {total} samples",
            args.output.display(),
            r.index
        )));
    }
    Ok(rows)
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    // --- validation: nothing is written before all of it passes
    let sweep = Sweep::from_file(&args.sweep).map_err(|e| input(e.to_string()))?;
    check_outputs(&args, &sweep)?;
    let jobs = args.jobs.map(usize::from).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let simulator = ScenarioSimulator;
    let started = Instant::now();
    let Prepared { metrics, table } =
        prepare(&sweep, &simulator, jobs).map_err(|e| input(e.to_string()))?;
    let plot_metric = chosen_plot_metric(&args, &sweep, &table)?;
    let mut rows = resumed_rows(&args, &table)?;
    let done: BTreeSet<u64> = rows.iter().map(|r| r.index).collect();
    let todo: Vec<u64> = (0..table.samples).filter(|i| !done.contains(i)).collect();
    eprintln!(
        "{}: {} samples checked in {:.1} s; {} to run on {jobs} thread(s){}",
        args.sweep.display(),
        table.samples,
        started.elapsed().as_secs_f64(),
        todo.len(),
        if done.is_empty() {
            String::new()
        } else {
            format!(" ({} already in {})", done.len(), args.output.display())
        }
    );

    // --- the runs
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .map_err(|e| CliError::Failed(format!("cannot install the Ctrl-C handler: {e}")))?;
    let progress = eomgen::output::SampleProgress::new(todo.len() as u64);
    let run_started = Instant::now();
    let new_rows = run_samples(&sweep, &metrics, &simulator, &todo, jobs, &stop, &|_| {
        progress.advance()
    })
    .map_err(|e| CliError::Failed(e.to_string()))?;
    progress.finish();
    let elapsed = run_started.elapsed().as_secs_f64();
    let ran = new_rows.len();
    rows.extend(new_rows);
    rows.sort_by_key(|r| r.index);

    // --- outputs
    write_outputs(&args, &table, &rows, plot_metric.as_deref())?;
    report(&args, &rows, ran, elapsed, jobs);
    if stop.load(Ordering::Relaxed) && rows.len() < table.samples as usize {
        eprintln!(
            "eomgen: interrupted: {} of {} samples in {}; run again with --resume for the rest",
            rows.len(),
            table.samples,
            args.output.display()
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// The scatter plots' metric: `--plot-metric`, the file's `[plot] metric`, or the first metric.
fn chosen_plot_metric(
    args: &Args,
    sweep: &Sweep,
    table: &TableLayout,
) -> Result<Option<String>, CliError> {
    let (chosen, origin) = match (&args.plot_metric, &sweep.plot_metric) {
        (Some(m), _) => (Some(m.clone()), "--plot-metric".to_string()),
        (None, Some(m)) => (
            Some(m.clone()),
            format!("{}: plot.metric", sweep.source.display()),
        ),
        (None, None) => (table.metrics.first().cloned(), String::new()),
    };
    if let Some(m) = &chosen {
        if !origin.is_empty() && !table.metrics.contains(m) {
            return Err(input(format!(
                "{origin} = {m:?}: not a metric of this sweep (metrics: {})",
                table.metrics.join(", ")
            )));
        }
    }
    Ok(chosen)
}

fn write_outputs(
    args: &Args,
    table: &TableLayout,
    rows: &[Row],
    plot_metric: Option<&str>,
) -> Result<(), CliError> {
    let failed = |e: &dyn std::fmt::Display| CliError::Failed(e.to_string());
    let mut parquet = AtomicFile::create(&args.output).map_err(|e| failed(&e))?;
    table
        .write_parquet(rows, &mut parquet)
        .map_err(|e| failed(&format!("{}: {e}", args.output.display())))?;
    parquet.commit().map_err(|e| failed(&e))?;
    if let Some(path) = &args.csv {
        let mut csv = AtomicFile::create(path).map_err(|e| failed(&e))?;
        table
            .write_csv(rows, &mut csv)
            .map_err(|e| failed(&format!("{}: {e}", path.display())))?;
        csv.commit().map_err(|e| failed(&e))?;
    }
    if let Some(path) = &args.plot {
        plot_sweep(
            path,
            &args.sweep.display().to_string(),
            table,
            rows,
            plot_metric,
        )
        .map_err(|e| failed(&e))?;
    }
    Ok(())
}

fn report(args: &Args, rows: &[Row], ran: usize, elapsed: f64, jobs: usize) {
    let count = |name: &str| rows.iter().filter(|r| r.status.name() == name).count();
    println!(
        "{}: {} samples in the table: {} ok, {} blow-up, {} error; ran {ran} in {elapsed:.1} s on {jobs} thread(s) ({:.2} samples/s)",
        args.sweep.display(),
        rows.len(),
        count("ok"),
        count("blow-up"),
        count("error"),
        if elapsed > 0.0 {
            ran as f64 / elapsed
        } else {
            0.0
        },
    );
    for r in rows.iter().filter(|r| r.status != Status::Ok).take(5) {
        let (what, text) = match &r.status {
            Status::BlowUp { time, cause } => ("blow-up", format!("at t = {time} s: {cause}")),
            Status::Error(e) => ("error", e.clone()),
            Status::Ok => continue,
        };
        println!("  sample {}: {what} {text}", r.index);
    }
    let mut written = vec![args.output.display().to_string()];
    written.extend(args.csv.iter().map(|p| p.display().to_string()));
    written.extend(args.plot.iter().map(|p| p.display().to_string()));
    println!("  wrote {}", written.join(", "));
}
