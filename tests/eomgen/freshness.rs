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

#[test]
fn generated_files_are_fresh() {
    let root = root();
    let python = std::env::var_os("EOMGEN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join(".venv/bin/python"));
    assert!(
        python.is_file(),
        "no Python for the deriver at {} (EOMGEN_PYTHON or <repo>/.venv/bin/python): run scripts/setup-python",
        python.display()
    );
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
        let (fresh, checked_in) = (files(&out.path().join(part)), files(&root.join("generated").join(part)));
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
    assert!(stale.is_empty(), "generated/ is stale ({}); regenerate with `{REGENERATE}`", stale.join("; "));
}
