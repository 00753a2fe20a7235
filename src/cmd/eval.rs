//! `eomgen eval MODEL [--backend generated|newton-euler|ir] [--fixed]`: evaluates `J`, `f`, `K`,
//! `U` for JSON lines on stdin, one JSON line out per line in. Format: `docs/eval.md`.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use eomgen::backend::BackendKind;
use eomgen::evaluate::{BaseInput, Evaluator};
use eomgen_runtime::{BaseMotion, Model};
use serde_json::{Map, Value};

use super::CliError;

#[derive(clap::Args)]
pub struct Args {
    /// Model file (TOML).
    pub model: PathBuf,
    /// Backend that evaluates the model.
    #[arg(long, value_enum, default_value_t = BackendKind::NewtonEuler)]
    pub backend: BackendKind,
    /// Evaluate the fixed-mode model (every parameter at its default; "params" refused).
    #[arg(long)]
    pub fixed: bool,
}

/// One parsed input line.
struct Request {
    q: Vec<f64>,
    qd: Vec<f64>,
    base: BaseMotion,
    parameters: Vec<f64>,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let model = Model::from_file(&args.model)?;
    let mut evaluator = Evaluator::new(&model, args.backend, args.fixed).map_err(|reason| {
        CliError::Input(format!("--backend {}: {reason}", args.backend.name()))
    })?;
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
        let bad = |m: String| CliError::Input(format!("stdin line {number}: {m}"));
        let request = parse_line(&model, &line, args.fixed).map_err(bad)?;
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

/// A JSON value as messages echo it, cut to about 80 characters (on a character boundary).
fn show(v: &Value) -> String {
    eomgen_runtime::input::shown(&v.to_string())
}

fn number(v: &Value, field: &str) -> Result<f64, String> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(format!(
            "field {field} = {}: expected a finite number",
            show(v)
        )),
    }
}

fn numbers(v: &Value, field: &str, len: usize) -> Result<Vec<f64>, String> {
    match v.as_array() {
        Some(a) if a.len() == len => a
            .iter()
            .enumerate()
            .map(|(i, x)| number(x, &format!("{field}[{i}]")))
            .collect(),
        _ => Err(format!(
            "field {field} = {}: expected an array of {len} numbers",
            show(v)
        )),
    }
}

fn parse_line(model: &Model, line: &str, fixed: bool) -> Result<Request, String> {
    let value: Value = serde_json::from_str(line).map_err(|e| format!("not valid JSON: {e}"))?;
    let Value::Object(top) = value else {
        return Err(format!(
            "value {}: expected a JSON object {{\"q\": [...], \"qd\": [...], ...}}",
            show(&value)
        ));
    };
    for key in top.keys() {
        if !["q", "qd", "base", "params"].contains(&key.as_str()) {
            return Err(format!(
                "field {key} = {}: unknown field (expected q, qd, base, params)",
                show(&top[key])
            ));
        }
    }
    let n = model.dof();
    let coords = model.coordinates().join(", ");
    let get = |k: &str| {
        top.get(k)
            .ok_or_else(|| format!("field {k}: missing (an array of {n} numbers: {coords})"))
    };
    let q = numbers(get("q")?, "q", n)?;
    let qd = numbers(get("qd")?, "qd", n)?;
    let base = match top.get("base") {
        None => BaseMotion::FIXED,
        Some(Value::Object(b)) => parse_base(model, b)?,
        Some(other) => return Err(format!("field base = {}: expected an object", show(other))),
    };
    let mut parameters = model.default_values();
    match top.get("params") {
        None => {}
        Some(Value::Object(p)) => {
            if fixed && !p.is_empty() {
                return Err(
                    "field params: --fixed evaluates the model's defaults; leave params out".into(),
                );
            }
            for (name, v) in p {
                let i = model.parameter_index(name).ok_or_else(|| {
                    format!(
                        "field params.{name} = {}: no parameter of that name in model {}",
                        show(v),
                        model.name
                    )
                })?;
                parameters[i] = number(v, &format!("params.{name}"))?;
            }
        }
        Some(other) => {
            return Err(format!(
                "field params = {}: expected an object of name: number",
                show(other)
            ));
        }
    }
    Ok(Request {
        q,
        qd,
        base,
        parameters,
    })
}

fn parse_base(model: &Model, b: &Map<String, Value>) -> Result<BaseMotion, String> {
    let mut base = BaseMotion::FIXED;
    for (key, v) in b {
        let field = format!("base.{key}");
        let input = BaseInput::find(model, key)
            .map_err(|reason| format!("field {field} = {}: {reason}", show(v)))?;
        let values = match input.width() {
            1 => vec![number(v, &field)?],
            width => numbers(v, &field, width)?,
        };
        input.set(&mut base, &values);
    }
    Ok(base)
}
