//! `eomgen check MODEL [--cases N]`: compares the available backends of a model on random cases
//! and prints the max abs and rel errors per output (J, f, K, U), and for a model with load points
//! the max rel error of the generalized force `Q` of random loads at them.

use std::path::PathBuf;
use std::process::ExitCode;

use eomgen_runtime::verify::{self, BackendFactory, Comparison, LoadComparison};
use eomgen_runtime::{Backend, Model, Named};

use super::CliError;
use eomgen::backend;

/// Largest relative error accepted between two backends.
pub const TOLERANCE: f64 = 1e-11;

#[derive(clap::Args)]
pub struct Args {
    /// Model file (TOML).
    pub model: PathBuf,
    /// Number of random cases (parameters, state, base motion).
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true)]
    pub cases: usize,
    /// Seed of the random cases.
    #[arg(long, default_value_t = verify::DEFAULT_SEED, allow_negative_numbers = true)]
    pub seed: u64,
}

/// A failure of the check itself (exit 1).
fn failed(e: impl std::fmt::Display) -> CliError {
    CliError::Failed(e.to_string())
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    if args.cases == 0 {
        return Err(CliError::Input(
            "--cases = 0: need at least one case".into(),
        ));
    }
    let model = Model::from_file(&args.model)?;
    let reference = Backend::NewtonEuler;
    println!(
        "model {} ({}, sha256 {}): {} random cases, seed {:#x}, tolerance {TOLERANCE:e} relative",
        model.name,
        args.model.display(),
        &model.sha256[..12.min(model.sha256.len())],
        args.cases,
        args.seed
    );
    let mut comparisons: Vec<Comparison> = Vec::new();
    let mut loads: Vec<(String, LoadComparison)> = Vec::new();
    let mut reference_factory = backend::factory(&model, reference, false).map_err(failed)?;
    // `Q` of the load points, for a model that has them
    let mut compare_loads = |name: String,
                             candidate: &mut BackendFactory<'_>,
                             reference: &mut BackendFactory<'_>,
                             random_parameters: bool|
     -> Result<(), CliError> {
        if !model.load_points.is_empty() {
            let c = verify::compare_load_generalized_force(
                &model,
                candidate,
                reference,
                args.cases,
                args.seed,
                random_parameters,
            )
            .map_err(failed)?;
            loads.push((name, c));
        }
        Ok(())
    };
    for kind in Backend::EVALUATORS.into_iter().filter(|k| *k != reference) {
        match backend::factory(&model, kind, false) {
            Err(reason) => println!("{}: {reason}", kind.name()),
            Ok(mut candidate) => {
                comparisons.push(
                    verify::compare_backends(
                        &model,
                        (kind.name(), reference.name()),
                        &mut *candidate,
                        &mut *reference_factory,
                        args.cases,
                        args.seed,
                    )
                    .map_err(failed)?,
                );
                let name = format!("{} vs {}", kind.name(), reference.name());
                compare_loads(name, &mut *candidate, &mut *reference_factory, true)?;
            }
        }
    }
    // fixed-mode code is compared at the model's default parameters (random states and base motion)
    for kind in [Backend::Generated, Backend::Ir] {
        if let Ok(mut candidate) = backend::factory(&model, kind, true) {
            let name = format!("{} (fixed, default parameters)", kind.name());
            comparisons.push(
                verify::compare_backends_at_defaults(
                    &model,
                    (&name, reference.name()),
                    &mut *candidate,
                    &mut *reference_factory,
                    args.cases,
                    args.seed,
                )
                .map_err(failed)?,
            );
            let name = format!("{name} vs {}", reference.name());
            compare_loads(name, &mut *candidate, &mut *reference_factory, false)?;
        }
    }
    if comparisons.is_empty() {
        println!(
            "only {} is available: comparing it with a second instance of itself (a smoke test of the check)",
            reference.name()
        );
        let mut second = backend::factory(&model, reference, false).map_err(failed)?;
        let names = (reference.name(), "newton-euler (second instance)");
        comparisons.push(
            verify::compare_backends(
                &model,
                names,
                &mut *second,
                &mut *reference_factory,
                args.cases,
                args.seed,
            )
            .map_err(failed)?,
        );
    }
    println!();
    println!(
        "{:<48} {:<6} {:>11} {:>11}",
        "pair", "output", "max abs", "max rel"
    );
    for c in &comparisons {
        let pair = format!("{} vs {}", c.pair.0, c.pair.1);
        for (name, s) in verify::OUTPUTS.iter().zip(&c.stats) {
            println!(
                "{pair:<48} {name:<6} {:>11.3e} {:>11.3e}",
                s.max_abs, s.max_rel
            );
        }
    }
    for (pair, c) in &loads {
        println!("{pair:<48} {:<6} {:>11} {:>11.3e}", "Q", "-", c.max_rel);
    }
    let failed: Vec<&Comparison> = comparisons
        .iter()
        .filter(|c| !(c.max_rel() <= TOLERANCE))
        .collect();
    let failed_loads: Vec<&(String, LoadComparison)> = loads
        .iter()
        .filter(|(_, c)| !(c.max_rel <= TOLERANCE))
        .collect();
    for (pair, c) in &failed_loads {
        println!(
            "\nFAILED {pair}, Q of the loads: max rel {:.3e} > {TOLERANCE:e}\n{}",
            c.max_rel, c.worst
        );
    }
    if failed.is_empty() && failed_loads.is_empty() {
        println!("\nok: every pair within {TOLERANCE:e}");
        return Ok(ExitCode::SUCCESS);
    }
    for c in &failed {
        println!(
            "\nFAILED {} vs {}: max rel {:.3e} > {TOLERANCE:e}\n{}",
            c.pair.0,
            c.pair.1,
            c.max_rel(),
            c.worst_case_report()
        );
    }
    Err(CliError::Failed(format!(
        "{}: {} pair(s) differ beyond {TOLERANCE:e}",
        args.model.display(),
        failed.len() + failed_loads.len()
    )))
}
