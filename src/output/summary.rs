//! The JSON summary of a run, written atomically.

use std::io::Write;
use std::path::Path;

use super::{AtomicFile, OutputError};

/// Writes `summary` as pretty JSON (keys in the order the value holds them) to `path`, atomically.
pub fn write_summary(path: &Path, summary: &impl serde::Serialize) -> Result<(), OutputError> {
    let text = serde_json::to_string_pretty(summary).map_err(|e| OutputError::new(path, e))?;
    let mut f = AtomicFile::create(path)?;
    f.write_all(text.as_bytes())
        .and_then(|_| f.write_all(b"\n"))
        .map_err(|e| OutputError::new(path, e))?;
    f.commit()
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
