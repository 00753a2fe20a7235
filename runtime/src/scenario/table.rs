//! Table files of scenarios: CSV, a header row of column names (`t` first), then numbers.
//! Lines starting with `#` and blank lines are skipped.

use std::path::Path;

use super::InputError;
use crate::input::quoted;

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
pub fn read_table(path: &Path, field: &str) -> Result<Table, InputError> {
    let file = path.display().to_string();
    let err = |field: String, value: String, reason: String| {
        InputError::new(file.clone(), field, value, reason)
    };
    let text = crate::input::read_input_file(path).map_err(|e| {
        let reason = e
            .to_string()
            .replacen("cannot read: ", "cannot read table file: ", 1);
        err(field.into(), quoted(&file), reason)
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((number, header)) = lines.next() else {
        let reason = "empty table: expected a header line \"t,NAME,...\"";
        return Err(err("(header)".into(), "-".into(), reason.into()));
    };
    let names = column_names(header).map_err(|(v, r)| err(format!("line {number}"), v, r))?;
    let mut columns = vec![Vec::new(); names.len()];
    for (number, line) in lines {
        row(line, &names, &mut columns)
            .map_err(|(column, v, r)| err(format!("line {number}{column}"), v, r))?;
    }
    if columns[0].len() < 2 {
        let rows = format!("{}", columns[0].len());
        return Err(err(
            "(rows)".into(),
            rows,
            "a table needs at least 2 rows".into(),
        ));
    }
    Ok(Table { names, columns })
}

/// The column names of the header line: `t` first, at least one more, non-empty and unique; or
/// the value and reason of the refusal.
fn column_names(header: &str) -> Result<Vec<String>, (String, String)> {
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    if names[0] != "t" {
        return Err((
            quoted(&names[0]),
            "the first column must be \"t\" (time, s)".into(),
        ));
    }
    if names.len() < 2 {
        return Err((
            quoted(header),
            "expected at least one column after t".into(),
        ));
    }
    for (j, n) in names.iter().enumerate() {
        if n.is_empty() || names[..j].contains(n) {
            return Err((
                quoted(n),
                "column names must be non-empty and unique".into(),
            ));
        }
    }
    Ok(names)
}

/// Appends one data line to the columns: as many finite numbers as names, `t` strictly
/// increasing; or the column (`, column NAME`), value and reason of the refusal.
fn row(
    line: &str,
    names: &[String],
    columns: &mut [Vec<f64>],
) -> Result<(), (String, String, String)> {
    let cells: Vec<&str> = line.split(',').map(str::trim).collect();
    if cells.len() != names.len() {
        let (n, found) = (names.len(), cells.len());
        let reason = format!(
            "expected {n} values (columns: {}), found {found}",
            names.join(",")
        );
        return Err((String::new(), quoted(line), reason));
    }
    for (j, c) in cells.iter().enumerate() {
        let x = c.parse::<f64>().ok().filter(|x| x.is_finite());
        let Some(x) = x else {
            let column = format!(", column {}", names[j]);
            return Err((column, quoted(c), "expected a finite number".into()));
        };
        columns[j].push(x);
    }
    let t = &columns[0];
    let k = t.len();
    if k >= 2 && t[k - 1] <= t[k - 2] {
        let reason = format!(
            "t must be strictly increasing (previous row has t = {})",
            t[k - 2]
        );
        return Err((", column t".into(), format!("{}", t[k - 1]), reason));
    }
    Ok(())
}
