//! The one error type of user input (model files, scenario files, table files, overrides, eval's
//! JSON lines), and the bounded reading of input files.

use std::io::Read;
use std::path::Path;

/// Largest input file read (model, scenario or table file), bytes: a larger one is refused before
/// it is read whole (`/dev/zero` included).
pub const MAX_INPUT_FILE_BYTES: u64 = 64 << 20;

/// Bad user input: names the file, the field, the value and the reason, and where the value is
/// written in the file when that is known.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct InputError {
    /// The file as given (or `(override)`, `stdin line N`).
    pub file: String,
    /// Field path, e.g. `bodies[2].mass`, `control.pid.alpha.kp`.
    pub field: String,
    /// The offending value as written (or resolved), e.g. `-0.8 (parameter m2)`.
    pub value: String,
    /// Why it is refused.
    pub reason: String,
    /// Line and column (from 1, in characters) of the value in the file, when the field is
    /// written there ([`InputError::located_in`]).
    pub location: Option<Location>,
}

/// A place in a text file: line and column, both from 1, the column in characters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

impl std::fmt::Display for InputError {
    /// `FILE:LINE:COLUMN: field = value: reason` (`FILE: …` when the place is not known).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(Location { line, column }) = self.location {
            write!(f, ":{line}:{column}")?;
        }
        write!(f, ": {} = {}: {}", self.field, self.value, self.reason)
    }
}

impl InputError {
    /// An error without a place in the file.
    pub fn new(
        file: impl Into<String>,
        field: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> InputError {
        InputError {
            file: file.into(),
            field: field.into(),
            value: value.into(),
            reason: reason.into(),
            location: None,
        }
    }

    /// The error with the place of its field in `text`, when the error is about the file `file`
    /// (an error about another file, or one already placed, is returned as it is). A field that
    /// is not written (a required field left out) is placed at the table that lacks it.
    pub fn located_in(mut self, file: &str, text: &str) -> InputError {
        if self.file == file && self.location.is_none() {
            self.location = locate(text, &self.field);
        }
        self
    }
}

/// Where the value at a field path (`a.b[2].c`) of a TOML text is written, or the nearest
/// table on the way to it; `None` for the whole document or a text that does not parse.
pub fn locate(text: &str, field: &str) -> Option<Location> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut span = None;
    let mut node: &DeValue = &DeValue::Table(root.into_inner());
    for part in field.split('.') {
        let (key, indices) = part.split_at(part.find('[').unwrap_or(part.len()));
        let Some(child) = node.get(key) else { break };
        span = Some(child.span());
        node = child.get_ref();
        for i in indices.split('[').skip(1) {
            let index = i.strip_suffix(']').and_then(|i| i.parse::<usize>().ok());
            let Some(item) = index.and_then(|i| node.get(i)) else {
                return span.map(|s| location_of(text, s.start));
            };
            span = Some(item.span());
            node = item.get_ref();
        }
    }
    span.map(|s| location_of(text, s.start))
}

/// Line and column (from 1, in characters) of byte offset `offset` of `text`.
pub fn location_of(text: &str, offset: usize) -> Location {
    let before = text.get(..offset).unwrap_or(text);
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    Location {
        line: before.matches('\n').count() + 1,
        column: before[line_start..].chars().count() + 1,
    }
}

/// Why an input file cannot be had.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    #[error("cannot read: it is a folder, not a file")]
    Folder,
    #[error(
        "cannot read: larger than {} MiB, the limit of input files",
        MAX_INPUT_FILE_BYTES >> 20
    )]
    TooLarge,
    #[error("not UTF-8 text")]
    NotUtf8,
}

/// The text of an input file, or why it cannot be had: not found, a folder, not a regular file
/// of at most [`MAX_INPUT_FILE_BYTES`], unreadable, or not UTF-8. The message starts with
/// `cannot read: ` (or is `not UTF-8 text`).
pub fn read_input_file(path: &Path) -> Result<String, ReadError> {
    let metadata = std::fs::metadata(path)?;
    if metadata.is_dir() {
        return Err(ReadError::Folder);
    }
    if metadata.len() > MAX_INPUT_FILE_BYTES {
        return Err(ReadError::TooLarge);
    }
    let file = std::fs::File::open(path)?;
    // a device or pipe reports no length: read at most one byte past the limit
    let mut bytes = Vec::new();
    file.take(MAX_INPUT_FILE_BYTES + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_FILE_BYTES {
        return Err(ReadError::TooLarge);
    }
    String::from_utf8(bytes).map_err(|_| ReadError::NotUtf8)
}

/// The text of a model or scenario file, or the input error `FILE: (file) = -: why`.
pub fn read_input_text(path: &Path) -> Result<String, InputError> {
    read_input_file(path)
        .map_err(|e| InputError::new(path.display().to_string(), "(file)", "-", e.to_string()))
}

/// Longest echo of a value in a message, in characters.
pub const SHOWN_VALUE_CHARS: usize = 80;

/// A TOML value as messages echo it (strings quoted), cut to [`SHOWN_VALUE_CHARS`].
pub fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => shown(&format!("{s:?}")),
        other => shown(&other.to_string()),
    }
}

/// A string as messages echo it: quoted, cut to [`SHOWN_VALUE_CHARS`].
pub fn quoted(text: &str) -> String {
    shown(&format!("{text:?}"))
}

/// `text` cut to [`SHOWN_VALUE_CHARS`] characters (an ellipsis marks the cut).
pub fn shown(text: &str) -> String {
    if text.chars().count() <= SHOWN_VALUE_CHARS {
        return text.into();
    }
    let cut: String = text.chars().take(SHOWN_VALUE_CHARS).collect();
    format!("{cut}…")
}

/// Deserializes a raw format struct from a TOML document; a refusal names the field by its path
/// (`bodies[2].mas`), echoes the value found there and says why in plain words (`doc` names the
/// format's documentation page).
pub fn deserialize_document<T: serde::de::DeserializeOwned>(
    doc: &toml::Table,
    file: &str,
    doc_page: &str,
) -> Result<T, InputError> {
    let value_of = |field: &str| value_at(doc, field).map(show);
    deserialize_with_path(toml::Value::Table(doc.clone()), file, doc_page, value_of)
}

/// Deserializes `T` from any serde deserializer (a TOML document, a JSON value); a refusal names
/// the field by its path, the value there (`value_of(path)`, else `-`) and the reason in plain
/// words.
pub fn deserialize_with_path<'de, T, D>(
    input: D,
    file: &str,
    doc_page: &str,
    value_of: impl Fn(&str) -> Option<String>,
) -> Result<T, InputError>
where
    T: serde::Deserialize<'de>,
    D: serde::Deserializer<'de>,
    D::Error: std::fmt::Display,
{
    serde_path_to_error::deserialize(input).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        // the first line: toml's errors add the key path on a line of its own
        let message = e.inner().to_string();
        let message = message.lines().next().unwrap_or_default();
        let (field, value, reason) = plain_serde_error(&path, message.trim(), doc_page);
        let value = value.unwrap_or_else(|| value_of(&field).unwrap_or_else(|| "-".into()));
        InputError::new(file, field, value, reason)
    })
}

/// Field, value (when not to be looked up) and reason of a serde message at `path`.
fn plain_serde_error(
    path: &str,
    message: &str,
    doc_page: &str,
) -> (String, Option<String>, String) {
    let quoted = |prefix: &str| {
        let rest = message.strip_prefix(prefix)?;
        rest.split_once('`').map(|(key, _)| key.to_string())
    };
    let join = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else if path == key || path.ends_with(&format!(".{key}")) {
            path.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    let expected = message
        .rsplit_once("expected ")
        .map(|(_, e)| plain_expectation(&e.replace('`', "")));
    if let Some(key) = quoted("missing field `") {
        let field = if path.is_empty() {
            key
        } else {
            format!("{path}.{key}")
        };
        return (field, Some("(missing)".into()), "required field".into());
    }
    if let Some(key) = quoted("unknown field `") {
        let known = expected.unwrap_or_default();
        return (
            join(&key),
            None,
            format!("unknown field (expected {known}; see {doc_page})"),
        );
    }
    if message.starts_with("unknown variant") {
        return (path.to_string(), None, one_of(message));
    }
    let reason = match expected {
        Some(e) if message.starts_with("invalid type") || message.starts_with("invalid length") => {
            format!("expected {e}")
        }
        _ => message.to_string(),
    };
    (path.to_string(), None, reason)
}

/// `must be one of "a", "b"` from serde's `unknown variant `x`, expected `a` or `b``.
fn one_of(message: &str) -> String {
    let expected = message.split_once("expected").map_or("", |(_, e)| e);
    let names: Vec<String> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|name| format!("{name:?}"))
        .collect();
    format!("must be one of {}", names.join(", "))
}

/// Serde's names of expectations in plain words.
fn plain_expectation(e: &str) -> String {
    let e = e.trim_end_matches('.');
    if e.starts_with("struct ") || e == "a map" {
        return "a table".into();
    }
    match e {
        "a sequence" => "an array".into(),
        "a boolean" => "true or false".into(),
        "f64" | "a float" => "a number".into(),
        other => other.into(),
    }
}

/// A finite number of an input file (an integer is taken as a float); NaN and infinities are
/// refused with the field's path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl<'de> serde::Deserialize<'de> for Number {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Number, D::Error> {
        let x = f64::deserialize(d)?;
        match x {
            x if x.is_finite() => Ok(Number(x)),
            x if x.is_nan() => Err(serde::de::Error::custom("must be a finite number, not NaN")),
            _ => Err(serde::de::Error::custom(
                "must be a finite number, not infinite",
            )),
        }
    }
}

/// A whole number of an input file (any sign: the resolve functions check the range); a number
/// with a fraction is refused as "expected a whole number".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Whole(pub i64);

impl<'de> serde::Deserialize<'de> for Whole {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Whole, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Whole;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a whole number")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Whole, E> {
                Ok(Whole(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Whole, E> {
                i64::try_from(v)
                    .map(Whole)
                    .map_err(|_| E::custom("must be at most 2^63 - 1"))
            }
        }
        d.deserialize_i64(Visitor)
    }
}

/// The value at a field path (`a.b[2].c`) of a document, if there is one.
pub fn value_at<'t>(doc: &'t toml::Table, path: &str) -> Option<&'t toml::Value> {
    let mut parts = path.split('.');
    let first = parts.next()?;
    let (key, indices) = first.split_at(first.find('[').unwrap_or(first.len()));
    let mut node = index(doc.get(key)?, indices)?;
    for part in parts {
        let (key, indices) = part.split_at(part.find('[').unwrap_or(part.len()));
        node = index(node.as_table()?.get(key)?, indices)?;
    }
    Some(node)
}

/// `[i][j]…` applied to a value.
fn index<'t>(mut node: &'t toml::Value, indices: &str) -> Option<&'t toml::Value> {
    for i in indices.split('[').skip(1) {
        let i: usize = i.strip_suffix(']')?.parse().ok()?;
        node = node.as_array()?.get(i)?;
    }
    Some(node)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_devices_and_missing_files_are_told_apart() {
        let dir = tempfile::tempdir().unwrap();
        let message = |path: &Path| read_input_file(path).unwrap_err().to_string();
        assert!(message(dir.path()).contains("is a folder"));
        let missing = message(&dir.path().join("nope.toml"));
        assert!(missing.starts_with("cannot read: ") && !missing.contains("folder"));
        if Path::new("/dev/zero").exists() {
            let zero = message(Path::new("/dev/zero"));
            assert!(zero.contains("larger than 64 MiB"), "{zero}");
        }
        let bad = dir.path().join("latin1.toml");
        std::fs::write(&bad, b"name = \"\xe9\"").unwrap();
        assert_eq!(message(&bad), "not UTF-8 text");
    }
}
