//! `eomgen generate [MODEL...]`: runs the Python deriver, then the Rust emitter, and installs the
//! IR, CasADi's C code and the Rust modules into `generated/{ir,casadi,src}` — all or nothing.
//!
//! Everything is first written to a staging directory next to the target; the target is touched
//! only once the deriver succeeded, every IR loaded and every module passed the emitter's check
//! against CasADi's reference evaluations. Without MODEL arguments every `models/*.toml` is
//! derived and stale files (of models no longer in `models/`) are removed; with MODEL arguments
//! only their files are replaced and `lib.rs` lists them with the modules already there.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use eomgen::output::OutputPlan;
use eomgen_codegen::{IrFile, emit_module, emit_registry};

use super::CliError;

#[derive(clap::Args)]
pub struct Args {
    /// Model files to derive (default: every models/*.toml).
    pub models: Vec<PathBuf>,
    /// Write the complete generated tree (ir/, casadi/, src/) into DIR instead of generated/.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// The three directories of a generated tree, with the extension of their files.
const PARTS: [(&str, &str); 3] = [("ir", "json"), ("casadi", "c"), ("src", "rs")];

pub use eomgen::backend::repo_root;

/// The Python of the deriver: `$EOMGEN_PYTHON`, else `<root>/.venv/bin/python`.
pub fn python(root: &Path) -> Result<PathBuf, CliError> {
    let (path, from) = match std::env::var_os("EOMGEN_PYTHON") {
        Some(p) => (PathBuf::from(p), "EOMGEN_PYTHON"),
        None => (root.join(".venv/bin/python"), "the default"),
    };
    if path.is_file() {
        Ok(path)
    } else {
        Err(CliError::Failed(format!(
            "no Python for the deriver at {} ({from}); run scripts/setup-python, or set EOMGEN_PYTHON to a Python with casadi",
            path.display()
        )))
    }
}

/// The deriver package's directory (put on PYTHONPATH): `$EOMGEN_DERIVER_PATH`, else
/// `<root>/codegen/deriver`.
fn deriver_path(root: &Path) -> PathBuf {
    std::env::var_os("EOMGEN_DERIVER_PATH")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("codegen/deriver"))
}

fn io_error(what: &str, path: &Path, e: std::io::Error) -> CliError {
    CliError::Failed(format!("{what} {}: {e}", path.display()))
}

/// Files of `dir` with extension `ext`, by file name.
fn files_with_extension(dir: &Path, ext: &str) -> Result<BTreeMap<String, PathBuf>, CliError> {
    let mut out = BTreeMap::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    for entry in fs::read_dir(dir).map_err(|e| io_error("cannot list", dir, e))? {
        let path = entry.map_err(|e| io_error("cannot list", dir, e))?.path();
        if path.is_file()
            && path.extension().is_some_and(|x| x == ext)
            && let Some(name) = path.file_name().and_then(|n| n.to_str())
        {
            out.insert(name.to_string(), path);
        }
    }
    Ok(out)
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let root = repo_root();
    let all_models = args.models.is_empty();
    let models: Vec<PathBuf> = if all_models {
        files_with_extension(&root.join("models"), "toml")?
            .into_values()
            .collect()
    } else {
        args.models.clone()
    };
    if models.is_empty() {
        return Err(CliError::Input(format!(
            "no model files in {}",
            root.join("models").display()
        )));
    }
    for m in &models {
        if !m.is_file() {
            return Err(CliError::Input(format!(
                "{}: no such model file",
                m.display()
            )));
        }
    }
    let target = args.out.clone().unwrap_or_else(|| root.join("generated"));
    let mut plan = OutputPlan::new();
    plan.folder("--out", &target)?;
    let python = python(&root)?;
    // the target folder (one level, its parent must exist) is created only now
    plan.start()?;

    // Stage everything next to the target, so that installing is a rename.
    let stage = tempfile::Builder::new()
        .prefix(".eomgen-generate-")
        .tempdir_in(&target)
        .map_err(|e| io_error("cannot create a staging directory in", &target, e))?;
    let staged = |part: &str| stage.path().join(part);
    for (part, _) in PARTS {
        fs::create_dir_all(staged(part))
            .map_err(|e| io_error("cannot create", &staged(part), e))?;
    }

    // 1. The deriver: model files -> IR + CasADi C.
    let mut pythonpath = OsString::from(deriver_path(&root));
    if let Some(old) = std::env::var_os("PYTHONPATH") {
        pythonpath.push(":");
        pythonpath.push(old);
    }
    let output = Command::new(&python)
        .current_dir(&root)
        .env("PYTHONPATH", pythonpath)
        .args(["-m", "eomgen_deriver", "derive"])
        .args(&models)
        .arg("--out-dir")
        .arg(staged("ir"))
        .arg("--c-dir")
        .arg(staged("casadi"))
        .arg("--root")
        .arg(&root)
        .output()
        .map_err(|e| io_error("cannot run the deriver with", &python, e))?;
    if !output.status.success() {
        let message = String::from_utf8_lossy(&output.stderr).trim().to_string();
        return Err(match output.status.code() {
            Some(2) => CliError::Input(message),
            _ => CliError::Failed(format!("the deriver failed ({}): {message}", output.status)),
        });
    }

    // 2. The emitter: IR -> Rust, checked against CasADi's reference evaluations.
    let new_irs = files_with_extension(&staged("ir"), "json")?;
    if new_irs.is_empty() {
        return Err(CliError::Failed("the deriver wrote no IR file".into()));
    }
    let mut registry: BTreeMap<String, IrFile> = BTreeMap::new();
    if !all_models {
        for (name, path) in files_with_extension(&target.join("ir"), "json")? {
            if !new_irs.contains_key(&name) {
                let ir = IrFile::load(&path).map_err(|e| CliError::Failed(e.to_string()))?;
                registry.insert(ir.module.clone(), ir);
            }
        }
    }
    for path in new_irs.values() {
        let ir = IrFile::load(path).map_err(|e| CliError::Failed(e.to_string()))?;
        let module = emit_module(&ir).map_err(|e| CliError::Failed(e.to_string()))?;
        for c in &module.counts {
            println!("{}::{c}", ir.module);
        }
        let file = staged("src").join(&module.file_name);
        fs::write(&file, &module.source).map_err(|e| io_error("cannot write", &file, e))?;
        registry.insert(ir.module.clone(), ir);
    }
    let irs: Vec<&IrFile> = registry.values().collect();
    let lib = emit_registry(&irs).map_err(|e| CliError::Failed(e.to_string()))?;
    let lib_path = staged("src").join("lib.rs");
    fs::write(&lib_path, lib).map_err(|e| io_error("cannot write", &lib_path, e))?;

    // 3. Install: stale files out (when regenerating everything), staged files in.
    for (part, ext) in PARTS {
        let dir = target.join(part);
        fs::create_dir_all(&dir).map_err(|e| io_error("cannot create", &dir, e))?;
        let fresh = files_with_extension(&staged(part), ext)?;
        if all_models {
            for (name, path) in files_with_extension(&dir, ext)? {
                if !fresh.contains_key(&name) {
                    fs::remove_file(&path)
                        .map_err(|e| io_error("cannot remove stale", &path, e))?;
                    println!("removed {}", path.display());
                }
            }
        }
        for (name, path) in fresh {
            let to = dir.join(&name);
            fs::rename(&path, &to).map_err(|e| io_error("cannot install", &to, e))?;
            println!("wrote {}", to.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
