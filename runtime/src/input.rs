//! The one error type of user input (model files, scenario files, table files, overrides, eval's
//! JSON lines), and the bounded reading of input files.

use std::io::Read;
use std::path::Path;

/// Largest input file read (model, scenario or table file), bytes: a larger one is refused before
/// it is read whole (`/dev/zero` included).
pub const MAX_INPUT_FILE_BYTES: u64 = 64 << 20;

/// Bad user input: names the file, the field, the value and the reason.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {field} = {value}: {reason}")]
pub struct InputError {
    /// The file as given (or `(override)`, `stdin line N`).
    pub file: String,
    /// Field path, e.g. `bodies[2].mass`, `control.pid.alpha.kp`.
    pub field: String,
    /// The offending value as written (or resolved), e.g. `-0.8 (parameter m2)`.
    pub value: String,
    /// Why it is refused.
    pub reason: String,
}

/// The text of an input file, or why it cannot be had: not found, a folder, not a regular file
/// of at most [`MAX_INPUT_FILE_BYTES`], unreadable, or not UTF-8. The reason starts with
/// `cannot read: ` (or is `not UTF-8 text`).
pub fn read_input_file(path: &Path) -> Result<String, String> {
    let metadata = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    if metadata.is_dir() {
        return Err("cannot read: it is a folder, not a file".into());
    }
    if metadata.len() > MAX_INPUT_FILE_BYTES {
        return Err(too_large());
    }
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    // a device or pipe reports no length: read at most one byte past the limit
    let mut bytes = Vec::new();
    file.take(MAX_INPUT_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read: {e}"))?;
    if bytes.len() as u64 > MAX_INPUT_FILE_BYTES {
        return Err(too_large());
    }
    String::from_utf8(bytes).map_err(|_| "not UTF-8 text".into())
}

fn too_large() -> String {
    format!(
        "cannot read: larger than {} MiB, the limit of input files",
        MAX_INPUT_FILE_BYTES >> 20
    )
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
    serde_path_to_error::deserialize(toml::Value::Table(doc.clone())).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let (field, value, reason) = plain_serde_error(&path, e.inner().message(), doc_page);
        let value = value.unwrap_or_else(|| value_at(doc, &field).map_or("-".into(), show));
        InputError {
            file: file.into(),
            field,
            value,
            reason,
        }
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
    let reason = match expected {
        Some(e) if message.starts_with("invalid type") || message.starts_with("invalid length") => {
            format!("expected {e}")
        }
        _ => message.to_string(),
    };
    (path.to_string(), None, reason)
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
        assert!(
            read_input_file(dir.path())
                .unwrap_err()
                .contains("is a folder")
        );
        let missing = read_input_file(&dir.path().join("nope.toml")).unwrap_err();
        assert!(missing.starts_with("cannot read: ") && !missing.contains("folder"));
        if Path::new("/dev/zero").exists() {
            let zero = read_input_file(Path::new("/dev/zero")).unwrap_err();
            assert!(zero.contains("larger than 64 MiB"), "{zero}");
        }
        let bad = dir.path().join("latin1.toml");
        std::fs::write(&bad, b"name = \"\xe9\"").unwrap();
        assert_eq!(read_input_file(&bad).unwrap_err(), "not UTF-8 text");
    }
}
