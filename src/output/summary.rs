//! The JSON summary of a run, written atomically.

use std::path::Path;

use super::{OutputError, StagedFile, write_one};

/// Writes `summary` as pretty JSON (keys in the order the value holds them) to `path`, atomically.
pub fn write_summary(path: &Path, summary: &impl serde::Serialize) -> Result<(), OutputError> {
    write_one(path, |file| write_summary_into(file, summary))
}

/// Writes `summary` as pretty JSON into a staged output.
pub fn write_summary_into(
    file: &StagedFile,
    summary: &impl serde::Serialize,
) -> Result<(), OutputError> {
    let mut text =
        serde_json::to_string_pretty(summary).map_err(|e| OutputError::new(file.path(), e))?;
    text.push('\n');
    file.write_all(text.as_bytes())
}

#[cfg(test)]
mod tests {
    #[test]
    fn summary_is_written_as_json() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.json");
        super::write_summary(&p, &serde_json::json!({"steps": 10, "t_end": 1.5})).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(v["steps"], 10);
    }
}
