//! `eomgen sweep SWEEP.toml -o results.parquet [--jobs N] [--resume] [--csv results.csv]
//! [--plot summary.png|.svg] [--plot-metric NAME]`: many runs of one scenario with varied
//! fields (`docs/sweep-format.md`), one table row per sample.
//!
//! Everything — the sweep file, every sample's scenario, the outputs, a resumed table — is
//! checked before any run (exit 2, nothing written). SIGINT (Ctrl-C) or SIGTERM stops at the next
//! output row of each running sample and writes the samples done so far (a valid table; exit 130
//! or 143); `--resume` runs the rest.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use eomgen::sweep::{Check, Outputs, SweepRunner};
use eomgen_sweep::{Row, Status, Sweep};

use super::CliError;
use super::interrupt::Interrupt;

#[derive(clap::Args)]
pub struct Args {
    /// Sweep file (TOML, docs/sweep-format.md).
    pub sweep: PathBuf,
    /// Results table, Apache Parquet (.parquet).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Worker threads [default: every core].
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u16).range(1..=1024))]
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

/// The outputs the flags name.
fn outputs(args: &Args) -> Outputs {
    Outputs {
        parquet: Some(args.output.clone()),
        csv: args.csv.clone(),
        plot: args.plot.clone(),
        plot_metric: args.plot_metric.clone(),
    }
}

/// How the flags are spelled in messages about the outputs.
const OUTPUT_FLAGS: [&str; 4] = ["-o", "--csv", "--plot", "--plot-metric"];

/// The rows already in the table (with `--resume`), checked to be this sweep's.
fn resumed_rows(args: &Args, runner: &SweepRunner) -> Result<Vec<Row>, CliError> {
    let table = runner.table();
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
    let jobs = args.jobs.map(usize::from).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let started = Instant::now();
    let sweep = Sweep::from_file(&args.sweep).map_err(|e| input(e.to_string()))?;
    let outputs = outputs(&args);
    outputs
        .check_paths(&sweep, OUTPUT_FLAGS)
        .map_err(|e| input(e.to_string()))?;
    let runner =
        SweepRunner::new(sweep, Check::EverySample { jobs }).map_err(|e| input(e.to_string()))?;
    outputs
        .check_plot_metric(&runner, OUTPUT_FLAGS[3])
        .map_err(|e| input(e.to_string()))?;
    let samples = runner.table().samples;
    let mut rows = resumed_rows(&args, &runner)?;
    let done: BTreeSet<u64> = rows.iter().map(|r| r.index).collect();
    let todo: Vec<u64> = (0..samples).filter(|i| !done.contains(i)).collect();
    eprintln!(
        "{}: {samples} samples checked in {:.1} s; {} to run on {jobs} thread(s){}",
        args.sweep.display(),
        started.elapsed().as_secs_f64(),
        todo.len(),
        if done.is_empty() {
            String::new()
        } else {
            format!(" ({} already in {})", done.len(), args.output.display())
        }
    );

    // --- the runs
    let interrupt = Interrupt::install()?;
    let progress = eomgen::output::SampleProgress::new(todo.len() as u64);
    let run_started = Instant::now();
    let new_rows = runner
        .run_samples(&todo, jobs, interrupt.flag(), &|_| progress.advance())
        .map_err(|e| CliError::Failed(e.to_string()))?;
    progress.finish();
    let elapsed = run_started.elapsed().as_secs_f64();
    let ran = new_rows.len();
    rows.extend(new_rows);
    rows.sort_by_key(|r| r.index);

    // --- outputs
    outputs
        .write(&runner, &rows)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    report(&args, &rows, ran, elapsed, jobs);
    if let Some(signal) = interrupt.received()
        && rows.len() < samples as usize
    {
        eprintln!(
            "eomgen: interrupted by {}: {} of {samples} samples in {}; run again with --resume for the rest",
            signal.name(),
            rows.len(),
            args.output.display()
        );
        return Ok(ExitCode::from(signal.exit_status()));
    }
    Ok(ExitCode::SUCCESS)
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
