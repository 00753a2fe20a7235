//! Seeded mutation tests of every input format (the stable-Rust half of issue 11's "a fuzz target
//! per format"; the `cargo fuzz` targets are in `fuzz/`, `docs/fuzzing.md`). A few hundred
//! mutations per format of the shipped files — byte flips, deleted, duplicated and swapped
//! lines, numbers replaced by edge values (1e308, -0, nan, inf, huge integers…), truncation —
//! go through the library's parse and resolve functions (not the binary). Each must end within
//! a bounded time without a panic, as a valid result or as an input error that names its file
//! and field. The seed is fixed: the same mutations on every run.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use eomgen::eval_input::parse_line;
use eomgen::evaluate::Evaluator;
use eomgen::run::ScenarioRun;
use eomgen::sweep::{Check, Sweep, SweepRunner};
use eomgen_runtime::scenario::Backend;
use eomgen_runtime::{Model, Scenario};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::simulate_support::ROOT;

/// Mutations per format.
const MUTATIONS: usize = 300;

/// Far above the time any input takes (milliseconds): a mutation that runs longer hangs.
const TIME_LIMIT: Duration = Duration::from_secs(20);

/// Numbers a mutation writes in place of a number of the file.
const EDGE_VALUES: [&str; 18] = [
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "5e-324",
    "-0",
    "-0.0",
    "0",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "99999999999999999999999999",
    "1e-300",
    "-1",
];

/// One mutation of `text`, chosen by `rng`.
fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let line = rng.random_range(0..lines.len().max(1));
    let with_lines = |lines: Vec<&str>| lines.join("\n") + "\n";
    match rng.random_range(0..7) {
        0 => flip_byte(text, rng),
        1 => with_lines([&lines[..line], &lines[(line + 1).min(lines.len())..]].concat()),
        2 => with_lines(
            [
                &lines[..line],
                &lines[line..=line.min(lines.len() - 1)],
                &lines[line..],
            ]
            .concat(),
        ),
        3 => {
            let mut lines = lines.clone();
            let other = rng.random_range(0..lines.len());
            lines.swap(line, other);
            with_lines(lines)
        }
        4 => text[..floor_char_boundary(text, rng.random_range(0..=text.len()))].to_string(),
        _ => replace_number(text, rng),
    }
}

/// `text` with one byte replaced by a random one (invalid UTF-8 replaced, as a reader would).
fn flip_byte(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut bytes = text.as_bytes().to_vec();
    if bytes.is_empty() {
        return String::new();
    }
    let at = rng.random_range(0..bytes.len());
    bytes[at] = match rng.random_range(0..3) {
        0 => rng.random_range(0..=255),
        1 => b"[]{}=\",.#\n"[rng.random_range(0..10)],
        _ => bytes[at] ^ (1 << rng.random_range(0..8)),
    };
    String::from_utf8_lossy(&bytes).into_owned()
}

fn floor_char_boundary(text: &str, mut at: usize) -> usize {
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

/// `text` with one of its numbers (a digit run with sign, point and exponent, not inside a
/// name) replaced by an edge value.
fn replace_number(text: &str, rng: &mut ChaCha8Rng) -> String {
    let bytes = text.as_bytes();
    let mut numbers = Vec::new();
    let mut k = 0;
    while k < bytes.len() {
        let starts = bytes[k].is_ascii_digit()
            && (k == 0 || !(bytes[k - 1].is_ascii_alphanumeric() || bytes[k - 1] == b'_'));
        if !starts {
            k += 1;
            continue;
        }
        let start = if k > 0 && bytes[k - 1] == b'-' {
            k - 1
        } else {
            k
        };
        let mut end = k;
        while end < bytes.len()
            && (bytes[end].is_ascii_alphanumeric() || b".+-_".contains(&bytes[end]))
        {
            end += 1;
        }
        numbers.push((start, end));
        k = end;
    }
    if numbers.is_empty() {
        return flip_byte(text, rng);
    }
    let (start, end) = numbers[rng.random_range(0..numbers.len())];
    let value = EDGE_VALUES[rng.random_range(0..EDGE_VALUES.len())];
    format!("{}{value}{}", &text[..start], &text[end..])
}

/// What became of one input.
enum Outcome {
    Accepted,
    /// An input error: its file and field, and the whole message.
    Refused {
        file: String,
        field: String,
        message: String,
    },
}

/// Runs `check` on a thread, bounded by [`TIME_LIMIT`]: a panic or a hang is an `Err` naming it.
fn bounded(check: impl FnOnce() -> Outcome + Send + 'static) -> Result<Outcome, String> {
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || {
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(check));
        let _ = send.send(outcome.map_err(|payload| {
            payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "a panic".into())
        }));
    });
    match receive.recv_timeout(TIME_LIMIT) {
        Ok(Ok(outcome)) => Ok(outcome),
        Ok(Err(panic)) => Err(format!("panicked: {panic}")),
        Err(_) => Err(format!("did not finish within {TIME_LIMIT:?}")),
    }
}

fn refused(file: &str, field: &str, message: String) -> Outcome {
    Outcome::Refused {
        file: file.to_string(),
        field: field.to_string(),
        message,
    }
}

/// Mutates the files `sources` [`MUTATIONS`] times (seed `seed`) and checks each mutation with
/// `check(path, text)`; fails listing the mutations that panicked, hung, or were refused
/// without naming a file and a field. Returns (accepted, refused) counts.
fn mutation_test(
    seed: u64,
    sources: &[PathBuf],
    check: fn(PathBuf, String) -> Outcome,
) -> (usize, usize) {
    let texts: Vec<String> = sources
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut accepted, mut refusals, mut failures) = (0, 0, Vec::new());
    for k in 0..MUTATIONS {
        let which = k % sources.len();
        let mutated = mutate(&texts[which], &mut rng);
        let path = sources[which].clone();
        let shown = format!("mutation {k} of {}", path.display());
        match bounded({
            let mutated = mutated.clone();
            move || check(path, mutated)
        }) {
            Ok(Outcome::Accepted) => accepted += 1,
            Ok(Outcome::Refused {
                file,
                field,
                message,
            }) => {
                refusals += 1;
                if file.is_empty() || field.is_empty() || !message.contains(&file) {
                    failures.push(format!(
                        "{shown}: refused without file and field: {message}"
                    ));
                }
            }
            Err(e) => failures.push(format!("{shown}: {e}\n--- input:\n{mutated}\n---")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    (accepted, refusals)
}

/// The files of `folder` (under the repository) ending in `.toml`, sorted.
fn toml_files(folder: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(Path::new(ROOT).join(folder))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// A model: parsed, then resolved to its mechanism and drivetrain at the default values.
fn check_model(path: PathBuf, text: String) -> Outcome {
    let resolved = Model::from_toml_str(&text, &path).and_then(|m| {
        let values = m.default_values();
        m.mechanism(&values)?;
        m.drivetrain(&values).map(|_| ())
    });
    match resolved {
        Ok(()) => Outcome::Accepted,
        Err(e) => refused(&e.file, &e.field, e.to_string()),
    }
}

#[test]
fn mutated_model_files_give_a_model_or_an_input_error() {
    let mut sources = toml_files("models");
    sources.retain(|p| !p.ends_with("chain_16.toml") && !p.ends_with("chain_24.toml"));
    sources.extend(toml_files("scenarios/models"));
    sources.extend(toml_files("tests/models"));
    let (accepted, refused) = mutation_test(11, &sources, check_model);
    assert!(
        accepted > 20 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}

/// A scenario (read as if it were the shipped file, so its model and tables resolve): parsed,
/// resolved, and its run set up on Newton-Euler.
fn check_scenario(path: PathBuf, text: String) -> Outcome {
    match Scenario::from_toml_str(&text, &path) {
        Err(e) => refused(&e.file, &e.field, e.to_string()),
        Ok(scenario) => match ScenarioRun::new(scenario, Backend::NewtonEuler) {
            Ok(_) => Outcome::Accepted,
            // a set-up refusal names the scenario (its file), the reason the field
            Err(e) => refused(
                &path.display().to_string(),
                "(set-up)",
                format!("{}: {}", path.display(), e.0),
            ),
        },
    }
}

#[test]
fn mutated_scenario_files_give_a_scenario_or_an_input_error() {
    let mut sources = toml_files("scenarios");
    sources.retain(|p| !p.ends_with("gimbal_monte_carlo.toml"));
    let (accepted, refused) = mutation_test(12, &sources, check_scenario);
    assert!(
        accepted > 20 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}

/// A sweep file: parsed, then sample 0 built and set up (the check of a sweep worker).
fn check_sweep(path: PathBuf, text: String) -> Outcome {
    match Sweep::from_toml_str(&text, &path).and_then(|s| SweepRunner::new(s, Check::FirstSample)) {
        Ok(_) => Outcome::Accepted,
        Err(e) => refused(&e.file, &e.field, e.to_string()),
    }
}

#[test]
fn mutated_sweep_files_give_a_sweep_or_an_input_error() {
    let sources = [Path::new(ROOT).join("scenarios/gimbal_monte_carlo.toml")];
    let (accepted, refused) = mutation_test(13, &sources, check_sweep);
    assert!(
        accepted > 20 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}

/// An eval line (the JSON spread over lines, so that line mutations apply), for the gimbal
/// model: parsed and checked, then evaluated on Newton-Euler.
fn check_eval_line(_: PathBuf, text: String) -> Outcome {
    let model = Model::from_file(Path::new(ROOT).join("models/gimbal.toml")).unwrap();
    match parse_line(&model, &text, 1, false) {
        Err(e) => refused(&e.file, &e.field, e.to_string()),
        Ok(r) => {
            let mut evaluator = Evaluator::new(&model, Backend::NewtonEuler, false).unwrap();
            // a state far outside the physical range may evaluate to non-finite numbers (the
            // CLI's exit 1), but without a panic
            match evaluator.mass_matrix_and_bias(&r.q, &r.qd, &r.base, &r.parameters) {
                Ok(()) => Outcome::Accepted,
                Err(reason) => refused(
                    "stdin line 1",
                    "(evaluation)",
                    format!("stdin line 1: {reason}"),
                ),
            }
        }
    }
}

#[test]
fn mutated_eval_lines_give_a_request_or_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let line = r#"{"q": [0.1, 0.2, 0.3, 0.4], "qd": [1, 2, 3, 4],
 "base": {"delta": 0.1, "psi": 0, "gamma": 0, "delta_dot": 0, "psi_dot": 0.5,
  "gamma_dot": 0, "delta_ddot": 0, "psi_ddot": 0, "gamma_ddot": 0,
  "v_a": [0, 0, 0], "a_a": [0, 0, 1]},
 "params": {"m1": 1.5}}
"#;
    let path = dir.path().join("line.json");
    std::fs::write(&path, line).unwrap();
    assert!(matches!(
        check_eval_line(path.clone(), line.into()),
        Outcome::Accepted
    ));
    let (accepted, refused) = mutation_test(14, &[path], check_eval_line);
    assert!(
        accepted > 20 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}
