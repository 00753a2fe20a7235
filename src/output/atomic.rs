//! A file written under a temporary name in its target folder and renamed into place at the end.

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::OutputError;

/// A buffered file that appears under `path` only when [`AtomicFile::commit`] succeeds; dropped
/// without commit, the temporary file is removed.
pub struct AtomicFile {
    path: PathBuf,
    writer: BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    /// Opens a temporary file next to `path` (same folder, so the final rename is atomic).
    pub fn create(path: &Path) -> Result<AtomicFile, OutputError> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".tmp")
            .tempfile_in(&dir)
            .map_err(|e| {
                OutputError::new(
                    path,
                    format!("cannot create a temporary file in {}: {e}", dir.display()),
                )
            })?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            writer: BufWriter::with_capacity(1 << 16, tmp),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes and renames the file to `target` (normally [`AtomicFile::path`]).
    pub fn commit_as(self, target: &Path) -> Result<(), OutputError> {
        let tmp = self
            .writer
            .into_inner()
            .map_err(|e| OutputError::new(target, e.error()))?;
        tmp.as_file()
            .sync_all()
            .map_err(|e| OutputError::new(target, e))?;
        tmp.persist(target)
            .map_err(|e| OutputError::new(target, e.error))?;
        Ok(())
    }

    /// Flushes and renames the file to its final path.
    pub fn commit(self) -> Result<(), OutputError> {
        let target = self.path.clone();
        self.commit_as(&target)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}
