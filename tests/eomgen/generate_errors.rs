//! `eomgen generate` on a bad model file: the deriver's message, exit status 2, nothing written.
//! (That the checked-in `generated/` is what `eomgen generate` writes today is checked, with the
//! other generators, by `cargo xtask codegen --check` in the test command.)
//!
//! Needs the deriver's Python (`EOMGEN_PYTHON`, else `<repo>/.venv/bin/python`) and FAILS, not
//! skips, without it.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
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
