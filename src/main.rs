//! The `eomgen` command line. Each subcommand lives in `src/cmd/<name>.rs`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

/// eomgen: equations of motion for motor-driven tree mechanisms.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Derive a model with CasADi and emit its Rust code into generated/.
    Generate(cmd::generate::Args),
    /// Write a model file from a URDF file (docs/import.md).
    Import(cmd::import::Args),
    /// Compare the backends of a model (generated, Newton-Euler, IR) on random cases.
    Check(cmd::check::Args),
    /// Evaluate J, f, K, U for JSON lines on stdin (docs/eval.md).
    Eval(cmd::eval::Args),
    /// Run a scenario: CSV, plot and JSON summary of the simulation (docs/scenario-format.md).
    Simulate(cmd::simulate::Args),
    /// Compare integrators (error, work) on a scenario or model (docs/integrator-comparison.md).
    Compare(cmd::compare::Args),
    /// Linear model of the plant around an operating point: A, B, C, D, poles, Bode (docs/linearize.md).
    Linearize(cmd::linearize::Args),
    /// Run a scenario many times with varied fields: Parquet table of metrics (docs/sweep-format.md).
    Sweep(cmd::sweep::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Generate(args) => cmd::generate::run(args),
        Command::Import(args) => cmd::import::run(args),
        Command::Check(args) => cmd::check::run(args),
        Command::Eval(args) => cmd::eval::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Linearize(args) => cmd::linearize::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("eomgen: {e}");
            e.exit_code()
        }
    }
}
