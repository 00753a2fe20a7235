//! The CSV of a run: a header of named columns, then one row of numbers per written step.
//!
//! Numbers are printed in Rust's shortest round-trip form (`{}` for 1e-4 ≤ |x| < 1e15 and 0, `{:e}`
//! otherwise): the same value gives the same bytes on every run and machine, and parses back to
//! the same `f64`. Non-finite values print as `NaN`, `inf`, `-inf`.
//!
//! The shortest digits come from the `zmij` crate (Schubfach, several times faster than the
//! standard library's formatting), laid out as `{}` / `{:e}`. The bytes are the standard
//! library's (tested on random values) except at an exact tie, a value midway between its two
//! shortest candidates (e.g. 1 + 2⁻¹⁷ = 1.00000762939453125): zmij takes the even last digit
//! (`1.0000076293945312`), the standard library the upper one (`…313`); both round-trip.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::{OutputError, StagedFile};

/// Appends the deterministic text of `x` to `out` (no allocation once `out` has capacity): the
/// bytes of `{x}` for 1e-4 ≤ |x| < 1e15, `0` for ±0, `{x:e}` otherwise.
pub fn format_number(out: &mut String, x: f64) {
    if x == 0.0 {
        out.push('0');
        return;
    }
    if !x.is_finite() {
        let _ = write!(out, "{x}");
        return;
    }
    let mut buffer = zmij::Buffer::new();
    let a = x.abs();
    if (1e-4..1e15).contains(&a) {
        // zmij prints fixed notation here too, as `{}` but with `.0` after a whole number
        let text = buffer.format_finite(x);
        out.push_str(text.strip_suffix(".0").unwrap_or(text));
    } else if !(1e-5..1e16).contains(&a) {
        // zmij prints `{:e}` here but with `e+` before a positive exponent
        let text = buffer.format_finite(x);
        match text.split_once("e+") {
            Some((mantissa, exponent)) => {
                out.push_str(mantissa);
                out.push('e');
                out.push_str(exponent);
            }
            None => out.push_str(text),
        }
    } else {
        // 1e-5 ≤ |x| < 1e-4 and 1e15 ≤ |x| < 1e16, where zmij prints fixed notation and we
        // want `{:e}`: rare in a run, so the standard library prints these
        let _ = write!(out, "{x:e}");
    }
}

/// Writes rows of a fixed number of columns into a staged output (which appears under its final
/// name only when the staging is committed).
pub struct CsvWriter {
    file: BufWriter<File>,
    path: PathBuf,
    columns: usize,
    line: String,
    rows: usize,
}

impl CsvWriter {
    /// Opens the writer and writes the header (`columns`, e.g. `t, alpha, alpha_dot, i_R1, …`).
    pub fn create(staged: &StagedFile, columns: &[String]) -> Result<CsvWriter, OutputError> {
        assert!(!columns.is_empty());
        let path = staged.path().to_path_buf();
        let mut file = staged.writer()?;
        let header = columns.join(",");
        writeln!(file, "{header}").map_err(|e| OutputError::new(&path, e))?;
        Ok(CsvWriter {
            file,
            path,
            columns: columns.len(),
            line: String::with_capacity(32 * columns.len()),
            rows: 0,
        })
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
        self.file
            .write_all(self.line.as_bytes())
            .map_err(|e| OutputError::new(&self.path, e))
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Completes the file (flushed into its staged file).
    pub fn finish(mut self) -> Result<(), OutputError> {
        self.file
            .flush()
            .map_err(|e| OutputError::new(&self.path, e))
    }

    /// Completes a run that stopped early: appends `# PARTIAL RUN: {reason}` (the staging then
    /// writes the file as `NAME.partial.EXT`, [`super::Staging::commit_partial`]).
    pub fn finish_partial(mut self, reason: &str) -> Result<(), OutputError> {
        let reason = reason.replace('\n', " ");
        writeln!(self.file, "# PARTIAL RUN: {reason}")
            .map_err(|e| OutputError::new(&self.path, e))?;
        self.finish()
    }
}

/// `dir/run.csv` → `dir/run.partial.csv`.
pub fn partial_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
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
        for x in [
            0.0,
            1.0,
            -2.5,
            1e-4,
            9.99e-5,
            123456.789,
            1e15,
            -3.0e-300,
            0.1 + 0.2,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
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

    /// The old formatter, the standard library's: the reference for the bytes.
    fn std_format(x: f64) -> String {
        let a = x.abs();
        if x == 0.0 {
            "0".into()
        } else if !x.is_finite() || (1e-4..1e15).contains(&a) {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    }

    #[test]
    fn bytes_are_those_of_the_standard_library() {
        // random bit patterns (every exponent), random values in the ranges a run prints, and
        // the edges of the fixed-notation range
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut values = vec![
            1e-4,
            1e15,
            999999999999999.9,
            9.999999999999999e-5,
            1e-5,
            1e16,
            123.0,
            -0.0,
            5e-324,
            1e21,
            -1.5e15,
            2.5e-5,
        ];
        values.extend([1e-4_f64, 1e15, 1e-5, 1e16].iter().flat_map(|&v| {
            [
                f64::from_bits(v.to_bits() - 1),
                f64::from_bits(v.to_bits() + 1),
            ]
        }));
        for _ in 0..200_000 {
            let bits = next();
            values.push(f64::from_bits(bits));
            // |x| in [1e-12, 1e6) with a random sign, and short decimals like 0.001·k
            let u = (bits >> 11) as f64 / (1u64 << 53) as f64;
            values.push(if bits & 1 == 0 { 1.0 } else { -1.0 } * 10f64.powf(-12.0 + 18.0 * u));
            values.push((bits % 100_000) as f64 * 1e-3);
        }
        let mut s = String::new();
        let mut ties = 0;
        for x in values {
            s.clear();
            format_number(&mut s, x);
            let reference = std_format(x);
            if s != reference {
                // only an exact tie: same length, both round-trip, ours ends in the even digit
                let last =
                    s.as_bytes()[s.len() - s.trim_start_matches(|c: char| c != 'e').len() - 1];
                let ok = s.len() == reference.len()
                    && s.parse::<f64>() == Ok(x)
                    && reference.parse::<f64>() == Ok(x);
                assert!(
                    ok && last.is_multiple_of(2),
                    "bits {:#x}: {s} vs {reference}",
                    x.to_bits()
                );
                ties += 1;
            }
        }
        assert!(ties < 1000, "{ties} ties");
    }

    /// Writes a CSV of `rows` through a one-file plan; `partial`: as a stopped run.
    fn write_csv(path: &Path, columns: &[&str], rows: &[&[f64]], partial: Option<&str>) {
        let before = std::fs::read_to_string(path).ok();
        let mut plan = crate::output::OutputPlan::new();
        let slot = plan
            .output_with_partial("-o", path, crate::output::Format::ANY)
            .unwrap();
        let staging = plan.start().unwrap();
        let columns: Vec<String> = columns.iter().map(|c| c.to_string()).collect();
        let mut w = CsvWriter::create(staging.file(slot), &columns).unwrap();
        for row in rows {
            w.write_row(row).unwrap();
        }
        let now = std::fs::read_to_string(path).ok();
        assert_eq!(now, before, "not visible before the commit");
        match partial {
            None => {
                w.finish().unwrap();
                staging.commit().unwrap();
            }
            Some(reason) => {
                w.finish_partial(reason).unwrap();
                staging.commit_partial(&[slot]).unwrap();
            }
        }
    }

    #[test]
    fn file_appears_only_when_committed_and_partial_runs_are_marked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.csv");
        let rows: [&[f64]; 2] = [&[0.0, 0.25], &[1e-3, -1e-9]];
        write_csv(&path, &["t", "alpha"], &rows, None);
        let expected = "t,alpha\n0,0.25\n0.001,-1e-9\n";
        assert_eq!(std::fs::read_to_string(&path).unwrap(), expected);
        // same bytes again
        write_csv(&path, &["t", "alpha"], &rows, None);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), expected);
        // partial
        write_csv(
            &path,
            &["t"],
            &[&[0.5]],
            Some("non-finite state at t = 0.5"),
        );
        let p = dir.path().join("run.partial.csv");
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "t\n0.5\n# PARTIAL RUN: non-finite state at t = 0.5\n"
        );
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            expected,
            "the complete file is untouched"
        );
        // a staging dropped without commit leaves nothing behind
        let mut plan = crate::output::OutputPlan::new();
        let slot = plan
            .output(
                "-o",
                &dir.path().join("dropped.csv"),
                crate::output::Format::ANY,
            )
            .unwrap();
        let staging = plan.start().unwrap();
        drop(CsvWriter::create(staging.file(slot), &["t".into()]).unwrap());
        drop(staging);
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }
}
