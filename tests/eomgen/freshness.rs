//! The checked-in `generated/{ir,casadi,src}` are what `eomgen generate` writes today from
//! `models/`: this test regenerates everything into a temporary directory (`--out`) and compares
//! the file sets and every file byte for byte.
//!
//! Needs the deriver's Python (`EOMGEN_PYTHON`, else `<repo>/.venv/bin/python`) and FAILS, not
//! skips, without it.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const REGENERATE: &str = "cargo run --release -- generate";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for entry in fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_file() {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            out.insert(name, fs::read(&path).unwrap());
        }
    }
    out
}

/// The deriver's Python; panics (the test fails) when there is none.
fn python(root: &Path) -> PathBuf {
    let python = std::env::var_os("EOMGEN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join(".venv/bin/python"));
    assert!(
        python.is_file(),
        "no Python for the deriver at {} (EOMGEN_PYTHON or <repo>/.venv/bin/python): run scripts/setup-python",
        python.display()
    );
    python
}

#[test]
fn generated_files_are_fresh() {
    let root = root();
    let python = python(&root);
    let out = tempfile::tempdir().unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .current_dir(&root)
        .env("EOMGEN_PYTHON", &python)
        .arg("generate")
        .arg("--out")
        .arg(out.path())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "`eomgen generate --out {}` failed ({}):\n{}{}",
        out.path().display(),
        run.status,
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let mut stale = Vec::new();
    for part in ["ir", "casadi", "src"] {
        let (fresh, checked_in) = (
            files(&out.path().join(part)),
            files(&root.join("generated").join(part)),
        );
        for (name, bytes) in &fresh {
            match checked_in.get(name) {
                None => stale.push(format!("generated/{part}/{name} is missing")),
                Some(old) if old != bytes => stale.push(format!("generated/{part}/{name} differs")),
                Some(_) => {}
            }
        }
        for name in checked_in.keys().filter(|n| !fresh.contains_key(*n)) {
            stale.push(format!("generated/{part}/{name} is not generated any more"));
        }
    }
    assert!(
        stale.is_empty(),
        "generated/ is stale ({}); regenerate with `{REGENERATE}`",
        stale.join("; ")
    );
}

/// A bad model file: the deriver's message, exit status 2, nothing written.
#[test]
fn bad_model_writes_nothing() {
    let root = root();
    let python = python(&root);
    let dir = tempfile::tempdir().unwrap();
    let text = fs::read_to_string(root.join("models/gimbal.toml")).unwrap();
    let bad = text.replacen("\nm1 = 1.2\n", "\nm1 = -1.2\n", 1);
    assert_ne!(bad, text, "models/gimbal.toml no longer has `m1 = 1.2`");
    let model = dir.path().join("bad.toml");
    fs::write(&model, bad).unwrap();
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .current_dir(&root)
        .env("EOMGEN_PYTHON", &python)
        .arg("generate")
        .arg(&model)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("bad.toml") && stderr.contains("-1.2"),
        "{stderr}"
    );
    let written: Vec<_> = fs::read_dir(&out)
        .map(|d| d.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    assert!(written.is_empty(), "written: {written:?}");
}
