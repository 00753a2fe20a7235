//! Table files of scenarios: CSV, a header row of column names (`t` first), then numbers.
//! Lines starting with `#` and blank lines are skipped.

use std::path::Path;

use super::ScenarioError;

/// A numeric table: named columns of equal length, `t` strictly increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names, `t` first.
    pub names: Vec<String>,
    /// `columns[j][i]`: row i of column j.
    pub columns: Vec<Vec<f64>>,
}

impl Table {
    /// The column of that name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|j| self.columns[j].as_slice())
    }

    /// The time column.
    pub fn time(&self) -> &[f64] {
        &self.columns[0]
    }
}

/// Reads a table file; `field` is the scenario field that names it (for messages, which name the
/// table file and its line).
pub fn read_table(path: &Path, field: &str) -> Result<Table, ScenarioError> {
    let file = path.display().to_string();
    let err = |field: String, value: String, reason: String| ScenarioError {
        file: file.clone(),
        field,
        value,
        reason,
    };
    let text = crate::input::read_input_file(path).map_err(|reason| {
        err(
            field.into(),
            format!("{file:?}"),
            reason.replacen("cannot read: ", "cannot read table file: ", 1),
        )
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(err(
            "(header)".into(),
            "-".into(),
            "empty table: expected a header line \"t,NAME,...\"".into(),
        ));
    };
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    if names[0] != "t" {
        return Err(err(
            format!("line {hline}"),
            format!("{:?}", names[0]),
            "the first column must be \"t\" (time, s)".into(),
        ));
    }
    if names.len() < 2 {
        return Err(err(
            format!("line {hline}"),
            format!("{header:?}"),
            "expected at least one column after t".into(),
        ));
    }
    for (j, n) in names.iter().enumerate() {
        if n.is_empty() || names[..j].contains(n) {
            return Err(err(
                format!("line {hline}"),
                format!("{n:?}"),
                "column names must be non-empty and unique".into(),
            ));
        }
    }
    let mut columns = vec![Vec::new(); names.len()];
    for (ln, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(err(
                format!("line {ln}"),
                format!("{line:?}"),
                format!(
                    "expected {} values (columns: {}), found {}",
                    names.len(),
                    names.join(","),
                    cells.len()
                ),
            ));
        }
        for (j, c) in cells.iter().enumerate() {
            let x: f64 = c
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| {
                    err(
                        format!("line {ln}, column {}", names[j]),
                        format!("{c:?}"),
                        "expected a finite number".into(),
                    )
                })?;
            columns[j].push(x);
        }
        let t = &columns[0];
        let k = t.len();
        if k >= 2 && t[k - 1] <= t[k - 2] {
            return Err(err(
                format!("line {ln}, column t"),
                format!("{}", t[k - 1]),
                format!(
                    "t must be strictly increasing (previous row has t = {})",
                    t[k - 2]
                ),
            ));
        }
    }
    if columns[0].len() < 2 {
        return Err(err(
            "(rows)".into(),
            format!("{}", columns[0].len()),
            "a table needs at least 2 rows".into(),
        ));
    }
    Ok(Table { names, columns })
}
