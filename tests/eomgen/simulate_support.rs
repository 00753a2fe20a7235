//! Helpers of the `eomgen simulate` tests: run the command, read its CSV and summary.

use std::path::{Path, PathBuf};
use std::process::Output;

pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Runs `eomgen simulate ARGS` in `dir`.
pub fn simulate(dir: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .arg("simulate")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("eomgen runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Runs and asserts exit 0; returns the CSV and the summary of `run.csv` / `run.json` in `dir`.
pub fn run_ok(dir: &Path, scenario: &str, extra: &[&str]) -> (Csv, serde_json::Value) {
    let mut args = vec![scenario, "-o", "run.csv", "--no-plot"];
    args.extend_from_slice(extra);
    let o = simulate(dir, &args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "eomgen simulate {args:?} failed: {}",
        stderr(&o)
    );
    (
        Csv::read(&dir.join("run.csv")),
        summary(&dir.join("run.json")),
    )
}

pub fn summary(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A CSV read back: header and rows of numbers.
pub struct Csv {
    pub names: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    pub fn read(path: &Path) -> Csv {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines().filter(|l| !l.starts_with('#'));
        let names = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect())
            .collect();
        Csv { names, rows }
    }

    /// The column of that name.
    pub fn col(&self, name: &str) -> Vec<f64> {
        let j = self
            .names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.names));
        self.rows.iter().map(|r| r[j]).collect()
    }
}

/// A temporary folder holding the given files.
pub fn folder(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

/// The switch log entries `(t, to)` of one column (e.g. `stuck_phi`).
pub fn switches(summary: &serde_json::Value, column: &str) -> Vec<(f64, f64)> {
    summary["switch_log"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["column"] == column)
        .map(|s| (s["t"].as_f64().unwrap(), s["to"].as_f64().unwrap()))
        .collect()
}

/// Every file in `dir`.
pub fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}
