//! `cargo xtask codegen [--check]`: every generator of the repository, in the order their outputs
//! feed each other, written in place or (`--check`) run into a temporary folder and compared byte
//! for byte with what is checked in.
//!
//! 1. the bench chains `models/chain_*.toml` (`scripts/chain_models.py`);
//! 2. the flexible-manipulator models `models/*.toml` written by `eomgen_manipulator` (each
//!    file's first line records its command);
//! 3. the RK10 constants `runtime/src/integrate/rk10_tableau.rs` (`scripts/rk10_constants.py`);
//! 4. the generated crate `generated/{ir,casadi,src}` from `models/` (`eomgen generate`, the
//!    release binary built by `cargo build --release --workspace --bin eomgen`).
//!
//! Python is `EOMGEN_PYTHON`, else `.venv/bin/python` (`scripts/setup-python` makes it). A
//! missing tool is an error (exit status 1), never a skipped step; so is a stale file under
//! `--check`, each one named with the command that regenerates it.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const USAGE: &str = "usage: cargo xtask codegen [--check]";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let check = match args
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .as_slice()
    {
        ["codegen"] => false,
        ["codegen", "--check"] => true,
        _ => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match codegen(&root(), check) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask codegen: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The repository root (this crate's parent folder).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask/ lies in the repository")
        .to_path_buf()
}

/// The four generators, in order; under `check`, every stale file is listed before failing.
fn codegen(root: &Path, check: bool) -> Result<(), String> {
    let python = python(root)?;
    let mut stale = Vec::new();
    let steps: [(&str, Step); 4] = [
        ("chain models", chain_models),
        ("manipulator models", manipulator_models),
        ("RK10 constants", rk10_constants),
        ("generated crate", generated_crate),
    ];
    for (name, step) in steps {
        eprintln!("xtask codegen: {name}");
        stale.extend(step(root, &python, check)?);
    }
    if stale.is_empty() {
        Ok(())
    } else {
        Err(format!("stale:\n  {}", stale.join("\n  ")))
    }
}

/// One generator: writes in place, or under `check` returns the stale files (with the command
/// that regenerates them).
type Step = fn(&Path, &Path, bool) -> Result<Vec<String>, String>;

fn python(root: &Path) -> Result<PathBuf, String> {
    let python = std::env::var_os("EOMGEN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join(".venv/bin/python"));
    if python.is_file() {
        Ok(python)
    } else {
        Err(format!(
            "no Python at {} (EOMGEN_PYTHON or .venv/bin/python): run scripts/setup-python",
            python.display()
        ))
    }
}

/// Runs `command` in `root`; its output is shown only when it fails.
fn run(root: &Path, command: &mut Command) -> Result<(), String> {
    let shown = format!("{command:?}");
    let out = command
        .current_dir(root)
        .output()
        .map_err(|e| format!("{shown}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{shown} failed ({}):\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

fn temporary() -> Result<tempfile::TempDir, String> {
    tempfile::tempdir().map_err(|e| format!("temporary folder: {e}"))
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    fs::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Files of `dir` (not recursive) by name.
fn files(dir: &Path) -> Result<BTreeMap<String, Vec<u8>>, String> {
    let mut out = BTreeMap::new();
    let entries = fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries {
        let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        if path.is_file() {
            let name = path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            out.insert(name, read(&path)?);
        }
    }
    Ok(out)
}

fn chain_models(root: &Path, python: &Path, check: bool) -> Result<Vec<String>, String> {
    const REGENERATE: &str = "python scripts/chain_models.py";
    let script = root.join("scripts/chain_models.py");
    if !check {
        return run(root, Command::new(python).arg(&script)).map(|()| Vec::new());
    }
    let out = temporary()?;
    run(
        root,
        Command::new(python)
            .arg(&script)
            .arg("--out")
            .arg(out.path()),
    )?;
    let mut stale = Vec::new();
    for (name, fresh) in files(out.path())? {
        let committed = root.join("models").join(&name);
        if !committed.is_file() || read(&committed)? != fresh {
            stale.push(format!("models/{name} ({REGENERATE})"));
        }
    }
    Ok(stale)
}

/// The model files whose first line records an `eomgen_manipulator` command, with the words of
/// that command after the module name.
fn manipulator_commands(root: &Path) -> Result<Vec<(String, Vec<String>)>, String> {
    const PREFIX: &str = "# Written by `python -m eomgen_manipulator ";
    let mut out = Vec::new();
    for (name, bytes) in files(&root.join("models"))? {
        let text = String::from_utf8_lossy(&bytes);
        let first = text.lines().next().unwrap_or_default();
        let Some(rest) = first.strip_prefix(PREFIX) else {
            continue;
        };
        let command = rest.split('`').next().unwrap_or_default();
        if command.contains(['"', '\'']) {
            return Err(format!(
                "models/{name}: a quoted word in its recorded command"
            ));
        }
        out.push((name, command.split_whitespace().map(String::from).collect()));
    }
    Ok(out)
}

fn manipulator_models(root: &Path, python: &Path, check: bool) -> Result<Vec<String>, String> {
    let commands = manipulator_commands(root)?;
    if commands.is_empty() {
        return Err("no model file records an eomgen_manipulator command".into());
    }
    let out = temporary()?;
    let mut stale = Vec::new();
    for (name, mut words) in commands {
        let regenerate = format!(
            "PYTHONPATH=codegen/manipulator python -m eomgen_manipulator {}",
            words.join(" ")
        );
        let o = words
            .iter()
            .position(|w| w == "-o")
            .filter(|&k| k + 1 < words.len())
            .ok_or_else(|| format!("models/{name}: its recorded command has no `-o FILE`"))?;
        let target = words[o + 1].clone();
        let fresh_path = out.path().join(&name);
        if check {
            words[o + 1] = fresh_path.display().to_string();
        }
        run(
            root,
            Command::new(python)
                .args(["-m", "eomgen_manipulator"])
                .args(&words)
                .env("PYTHONPATH", root.join("codegen/manipulator")),
        )?;
        if check {
            // the file records the command that wrote it, output path included
            let fresh = String::from_utf8_lossy(&read(&fresh_path)?)
                .replace(&fresh_path.display().to_string(), &target);
            if fresh.as_bytes() != read(&root.join("models").join(&name))? {
                stale.push(format!("models/{name} ({regenerate})"));
            }
        }
    }
    Ok(stale)
}

fn rk10_constants(root: &Path, python: &Path, check: bool) -> Result<Vec<String>, String> {
    let mut command = Command::new(python);
    command.arg(root.join("scripts/rk10_constants.py"));
    if !check {
        return run(root, &mut command).map(|()| Vec::new());
    }
    // exit status 1: stale (the script says which file); anything else is a failure
    let shown = format!("{command:?} --check");
    let status = command
        .arg("--check")
        .current_dir(root)
        .status()
        .map_err(|e| format!("{shown}: {e}"))?;
    match status.code() {
        Some(0) => Ok(Vec::new()),
        Some(1) => Ok(vec![
            "runtime/src/integrate/rk10_tableau.rs (python scripts/rk10_constants.py)".into(),
        ]),
        _ => Err(format!("{shown} failed ({status})")),
    }
}

/// The release `eomgen`, built as the test command builds it (`--workspace`: the same features,
/// so nothing is recompiled after `cargo test --workspace --release`).
fn eomgen_binary(root: &Path) -> Result<PathBuf, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    run(
        root,
        Command::new(cargo).args([
            "build",
            "--quiet",
            "--release",
            "--workspace",
            "--bin",
            "eomgen",
        ]),
    )?;
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let target = if target.is_absolute() {
        target
    } else {
        root.join(target)
    };
    Ok(target.join("release/eomgen"))
}

fn generated_crate(root: &Path, python: &Path, check: bool) -> Result<Vec<String>, String> {
    const REGENERATE: &str = "cargo run --release -- generate";
    let eomgen = eomgen_binary(root)?;
    let mut command = Command::new(eomgen);
    command.arg("generate").env("EOMGEN_PYTHON", python);
    if !check {
        return run(root, &mut command).map(|()| Vec::new());
    }
    let out = temporary()?;
    run(root, command.arg("--out").arg(out.path()))?;
    let mut stale = Vec::new();
    for part in ["ir", "casadi", "src"] {
        let fresh = files(&out.path().join(part))?;
        let committed = files(&root.join("generated").join(part))?;
        for (name, bytes) in &fresh {
            match committed.get(name) {
                None => stale.push(format!("generated/{part}/{name} is missing ({REGENERATE})")),
                Some(old) if old != bytes => {
                    stale.push(format!("generated/{part}/{name} differs ({REGENERATE})"))
                }
                Some(_) => {}
            }
        }
        for name in committed.keys().filter(|n| !fresh.contains_key(*n)) {
            stale.push(format!(
                "generated/{part}/{name} is not generated any more ({REGENERATE})"
            ));
        }
    }
    Ok(stale)
}
