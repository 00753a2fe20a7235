//! The CSV of a run: a header of named columns, then one row of numbers per written step.
//!
//! Numbers are printed in Rust's shortest round-trip form (`{}` for 1e-4 ≤ |x| < 1e15 and 0, `{:e}`
//! otherwise): the same value gives the same bytes on every run and machine, and parses back to
//! the same `f64`. Non-finite values print as `NaN`, `inf`, `-inf`.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::{AtomicFile, OutputError};

/// Appends the deterministic text of `x` to `out` (no allocation once `out` has capacity).
pub fn format_number(out: &mut String, x: f64) {
    let a = x.abs();
    if x == 0.0 {
        out.push('0');
    } else if !x.is_finite() || (1e-4..1e15).contains(&a) {
        let _ = write!(out, "{x}");
    } else {
        let _ = write!(out, "{x:e}");
    }
}

/// Writes rows of a fixed number of columns; the file appears only at [`CsvWriter::finish`].
pub struct CsvWriter {
    file: AtomicFile,
    columns: usize,
    line: String,
    rows: usize,
}

impl CsvWriter {
    /// Opens the writer and writes the header (`columns`, e.g. `t, alpha, alpha_dot, i_R1, …`).
    pub fn create(path: &Path, columns: &[String]) -> Result<CsvWriter, OutputError> {
        assert!(!columns.is_empty());
        let mut file = AtomicFile::create(path)?;
        let header = columns.join(",");
        writeln!(file, "{header}").map_err(|e| OutputError::new(path, e))?;
        Ok(CsvWriter { file, columns: columns.len(), line: String::with_capacity(32 * columns.len()), rows: 0 })
    }

    /// Writes one row (one value per column). Does not allocate after the first rows.
    pub fn write_row(&mut self, values: &[f64]) -> Result<(), OutputError> {
        assert_eq!(values.len(), self.columns, "one value per column");
        self.line.clear();
        for (k, &x) in values.iter().enumerate() {
            if k > 0 {
                self.line.push(',');
            }
            format_number(&mut self.line, x);
        }
        self.line.push('\n');
        self.rows += 1;
        self.file.write_all(self.line.as_bytes()).map_err(|e| OutputError::new(self.file.path(), e))
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Completes the file under its final name.
    pub fn finish(self) -> Result<PathBuf, OutputError> {
        let path = self.file.path().to_path_buf();
        self.file.commit()?;
        Ok(path)
    }

    /// Completes a run that stopped early: appends `# PARTIAL RUN: {reason}` and writes the file as
    /// `NAME.partial.EXT` beside the final name (which is left untouched). Returns that path.
    pub fn finish_partial(mut self, reason: &str) -> Result<PathBuf, OutputError> {
        let path = partial_path(self.file.path());
        let reason = reason.replace('\n', " ");
        writeln!(self.file, "# PARTIAL RUN: {reason}").map_err(|e| OutputError::new(&path, e))?;
        self.file.commit_as(&path)?;
        Ok(path)
    }
}

/// `dir/run.csv` → `dir/run.partial.csv`.
pub fn partial_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.partial.{}", ext.to_string_lossy()),
        None => format!("{stem}.partial"),
    };
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_are_deterministic() {
        for x in [0.0, 1.0, -2.5, 1e-4, 9.99e-5, 123456.789, 1e15, -3.0e-300, 0.1 + 0.2, f64::MAX, f64::MIN_POSITIVE] {
            let mut s = String::new();
            format_number(&mut s, x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
        let mut s = String::new();
        for x in [0.5, 1e-7, f64::NAN, f64::NEG_INFINITY] {
            format_number(&mut s, x);
            s.push(' ');
        }
        assert_eq!(s, "0.5 1e-7 NaN -inf ");
    }

    #[test]
    fn file_appears_only_when_finished_and_partial_runs_are_marked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.csv");
        let mut w = CsvWriter::create(&path, &["t".into(), "alpha".into()]).unwrap();
        w.write_row(&[0.0, 0.25]).unwrap();
        w.write_row(&[1e-3, -1e-9]).unwrap();
        assert!(!path.exists(), "not visible before finish");
        w.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,alpha\n0,0.25\n0.001,-1e-9\n");
        // same bytes again
        let mut w = CsvWriter::create(&path, &["t".into(), "alpha".into()]).unwrap();
        w.write_row(&[0.0, 0.25]).unwrap();
        w.write_row(&[1e-3, -1e-9]).unwrap();
        w.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,alpha\n0,0.25\n0.001,-1e-9\n");
        // partial
        let mut w = CsvWriter::create(&path, &["t".into()]).unwrap();
        w.write_row(&[0.5]).unwrap();
        let p = w.finish_partial("non-finite state at t = 0.5").unwrap();
        assert_eq!(p, dir.path().join("run.partial.csv"));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t\n0.5\n# PARTIAL RUN: non-finite state at t = 0.5\n");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,alpha\n0,0.25\n0.001,-1e-9\n", "the complete file is untouched");
        // a dropped writer leaves nothing behind
        let other = dir.path().join("dropped.csv");
        drop(CsvWriter::create(&other, &["t".into()]).unwrap());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }
}
