//! `eomgen eval MODEL [--backend generated|newton-euler|ir] [--fixed]`: evaluates `J`, `f`, `K`,
//! `U` for JSON lines on stdin, one JSON line out per line in. Format: `docs/eval.md`.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use eomgen::eval_input::parse_line;
use eomgen::evaluate::{Evaluator, ParametersRefused};
use eomgen_runtime::{Backend, Model};

use super::{CliError, backend_parser};

#[derive(clap::Args)]
pub struct Args {
    /// Model file (TOML).
    pub model: PathBuf,
    /// Backend that evaluates the model.
    #[arg(
        long,
        value_parser = backend_parser(Backend::EVALUATOR_NAMES),
        default_value_t = Backend::NewtonEuler
    )]
    pub backend: Backend,
    /// Evaluate the fixed-mode model (every parameter at its default; "params" refused).
    #[arg(long)]
    pub fixed: bool,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let model = Model::from_file(&args.model)?;
    let mut evaluator = Evaluator::new(&model, args.backend, args.fixed)
        .map_err(|reason| CliError::Input(format!("--backend {}: {reason}", args.backend)))?;
    let n = model.dof();
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for (index, line) in stdin.lock().lines().enumerate() {
        let number = index + 1;
        let line =
            line.map_err(|e| CliError::Input(format!("stdin line {number}: cannot read: {e}")))?;
        if line.trim().is_empty() {
            continue;
        }
        let bad = |e: ParametersRefused| CliError::Input(format!("stdin line {number}: {e}"));
        let request = parse_line(&model, &line, number, args.fixed)
            .map_err(|e| CliError::Input(e.to_string()))?;
        let (q, qd, base, parameters) =
            (&request.q, &request.qd, &request.base, &request.parameters);
        evaluator
            .mass_matrix_and_bias(q, qd, base, parameters)
            .map_err(bad)?;
        let e = evaluator.energies(q, qd, base, parameters).map_err(bad)?;
        if !(evaluator.mass_matrix_and_bias_finite()
            && e.kinetic.is_finite()
            && e.potential.is_finite())
        {
            return Err(CliError::Failed(format!(
                "stdin line {number}: the result is not finite (J, f, K or U)"
            )));
        }
        let (j, f) = (&evaluator.mass_matrix, &evaluator.bias);
        let rows: Vec<Vec<f64>> = (0..n).map(|r| j.row(r).iter().copied().collect()).collect();
        writeln!(
            out,
            "{{\"J\": {}, \"f\": {}, \"K\": {}, \"U\": {}}}",
            json(&rows),
            json(f.as_slice()),
            json(&e.kinetic),
            json(&e.potential)
        )
        .map_err(|e| CliError::Failed(format!("stdout: {e}")))?;
    }
    out.flush()
        .map_err(|e| CliError::Failed(format!("stdout: {e}")))?;
    Ok(ExitCode::SUCCESS)
}

/// JSON text of numbers in shortest round-trip form (serde_json prints f64 with ryu).
fn json<T: serde::Serialize + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).expect("finite numbers serialize")
}
