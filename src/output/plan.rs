//! The output plan of a command: every file it may write, checked before any work, then written
//! under temporary names in the destination folders and renamed into place together at the end.
//!
//! [`OutputPlan`] collects the run's inputs (scenario, model, sweep, table files…) and its
//! outputs (each with the flag that named it) and refuses, with the flag, the path and the
//! reason: a destination whose folder is missing, not a folder or not writable; a destination
//! that is a folder; one that is the same file as an input or as another output. Files are
//! compared by identity, not by spelling: the canonical path of the existing folder joined with
//! the file name (so `./x/../out.csv` is `out.csv`), and for files that exist, device and inode
//! (`same-file`: a symbolic or hard link to an input is that input). A folder the command creates
//! (`simulate`'s default `out/`) is planned too, and created only by [`OutputPlan::start`].
//!
//! [`OutputPlan::start`] creates those folders and one temporary file per output, hidden
//! (`.NAME.XXXXXX.tmp.EXT`) in the output's own folder so that the final rename is atomic;
//! writers fill them through [`StagedFile`]. [`Staging::commit`] renames every file to its final
//! name after all of them are written; [`Staging::commit_partial`] renames the chosen ones to
//! their partial names (`NAME.partial.EXT`, checked with the plan) and drops the rest. A
//! [`Staging`] dropped without commit (a late failure, an interrupted run) removes its temporary
//! files, so no final name is touched.

use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

use super::OutputError;

/// A refused output: the option (as the caller spells it), the path given, the reason.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{option} {path}: {reason}")]
pub struct OutputPathError {
    pub option: String,
    pub path: String,
    pub reason: String,
}

impl OutputPathError {
    pub fn new(option: &str, path: &Path, reason: impl Into<String>) -> OutputPathError {
        OutputPathError {
            option: option.into(),
            path: path.display().to_string(),
            reason: reason.into(),
        }
    }
}

/// The file formats an output accepts, by extension (lower case, without the dot).
#[derive(Clone, Copy, Debug)]
pub struct Format {
    /// What the file is, for the message: "plot", "summary".
    pub what: &'static str,
    /// The accepted extensions; empty: any.
    pub extensions: &'static [&'static str],
}

impl Format {
    pub const ANY: Format = Format {
        what: "output",
        extensions: &[],
    };
    pub const PLOT: Format = Format {
        what: "plot",
        extensions: &["png", "svg"],
    };
    pub const JSON: Format = Format {
        what: "JSON",
        extensions: &["json"],
    };
}

/// One output of a plan, as returned by [`OutputPlan::output`]: its place in the [`Staging`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot(usize);

/// A destination checked by the plan: the option naming it, the path given, its identity.
struct Destination {
    option: String,
    path: PathBuf,
    identity: PathBuf,
}

/// An output: its destination, and that of its partial file (`NAME.partial.EXT`) if it has one.
struct PlannedOutput {
    file: Destination,
    partial: Option<Destination>,
}

/// The inputs and outputs of one run (see the module documentation).
#[derive(Default)]
pub struct OutputPlan {
    inputs: Vec<(String, PathBuf)>,
    outputs: Vec<PlannedOutput>,
    /// Folders to create at [`OutputPlan::start`], with their identities.
    folders: Vec<(PathBuf, PathBuf)>,
}

impl OutputPlan {
    pub fn new() -> OutputPlan {
        OutputPlan::default()
    }

    /// Declares a file the run reads (`what`: "scenario file", "model file"…); no output may
    /// be it. Call before the outputs.
    pub fn input(&mut self, what: &str, path: &Path) {
        self.inputs.push((what.to_string(), path.to_path_buf()));
    }

    /// Declares the files of a scenario as inputs: the scenario file, its model, its tables.
    pub fn scenario_inputs(&mut self, scenario: &eomgen_runtime::Scenario) {
        self.input("scenario file", &scenario.source);
        self.input("model file", &scenario.model_path);
        for table in &scenario.table_files {
            self.input("table file", table);
        }
    }

    /// Plans a folder the run creates (one level, its parent must exist) unless it exists.
    pub fn folder(&mut self, option: &str, folder: &Path) -> Result<(), OutputPathError> {
        let refuse = |reason: String| Err(OutputPathError::new(option, folder, reason));
        match folder.metadata() {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) => return refuse("exists and is not a folder".into()),
            Err(_) => {}
        }
        let Some(name) = folder.file_name() else {
            return refuse("not a folder name".into());
        };
        let parent = existing_folder(option, folder, parent_of(folder))?;
        self.folders.push((folder.to_path_buf(), parent.join(name)));
        Ok(())
    }

    /// Plans an output named by `option` (`-o`, `--plot`…), checked as the module says.
    pub fn output(
        &mut self,
        option: &str,
        path: &Path,
        format: Format,
    ) -> Result<Slot, OutputPathError> {
        check_format(option, path, format)?;
        let file = self.destination(option, path)?;
        self.outputs.push(PlannedOutput {
            file,
            partial: None,
        });
        Ok(Slot(self.outputs.len() - 1))
    }

    /// The destination `path` of `option`, checked against the folder, the inputs and the
    /// outputs planned so far.
    fn destination(&self, option: &str, path: &Path) -> Result<Destination, OutputPathError> {
        let identity = self.identity(option, path)?;
        self.check_distinct(option, path, &identity)?;
        Ok(Destination {
            option: option.to_string(),
            path: path.to_path_buf(),
            identity,
        })
    }

    /// Plans an output that a failed run writes as `NAME.partial.EXT` instead (both checked).
    pub fn output_with_partial(
        &mut self,
        option: &str,
        path: &Path,
        format: Format,
    ) -> Result<Slot, OutputPathError> {
        let slot = self.output(option, path, format)?;
        let what = format!("{option} (its partial file)");
        let partial = self.destination(&what, &super::partial_path(path))?;
        self.outputs[slot.0].partial = Some(partial);
        Ok(slot)
    }

    /// The canonical folder of `path` joined with its file name; refuses a missing, unwritable
    /// folder and a path that is a folder.
    fn identity(&self, option: &str, path: &Path) -> Result<PathBuf, OutputPathError> {
        let refuse = |reason: String| Err(OutputPathError::new(option, path, reason));
        let Some(name) = path.file_name() else {
            return refuse("not a file name".into());
        };
        if path.is_dir() {
            return refuse("is a folder".into());
        }
        let folder = parent_of(path);
        if let Some((_, identity)) = self.folders.iter().find(|(f, _)| f == folder) {
            return Ok(identity.join(name));
        }
        Ok(existing_folder(option, path, folder)?.join(name))
    }

    /// Refuses `path` if it is an input or an output planned before.
    fn check_distinct(
        &self,
        option: &str,
        path: &Path,
        identity: &Path,
    ) -> Result<(), OutputPathError> {
        for (what, input) in &self.inputs {
            if same_file(identity, path, input) {
                return Err(OutputPathError::new(
                    option,
                    path,
                    format!(
                        "the same file as the {what} {}: it would be overwritten",
                        input.display()
                    ),
                ));
            }
        }
        let planned = self
            .outputs
            .iter()
            .flat_map(|o| std::iter::once(&o.file).chain(&o.partial));
        for other in planned {
            if other.identity == identity || same_existing_file(&other.path, path) {
                return Err(OutputPathError::new(
                    option,
                    path,
                    format!("the same file as {} {}", other.option, other.path.display()),
                ));
            }
        }
        Ok(())
    }

    /// Creates the planned folders and a temporary file for every output.
    pub fn start(self) -> Result<Staging, OutputError> {
        for (folder, _) in &self.folders {
            match std::fs::create_dir(folder) {
                Err(e) if e.kind() != io::ErrorKind::AlreadyExists => {
                    return Err(OutputError::new(folder, format!("cannot create: {e}")));
                }
                _ => {}
            }
        }
        let files = self
            .outputs
            .iter()
            .map(|o| StagedFile::create(&o.file.path, o.partial.as_ref().map(|p| p.path.clone())))
            .collect::<Result<_, _>>()?;
        Ok(Staging { files })
    }
}

/// The folder part of `path` (`.` for a bare file name).
fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// The canonical path of `folder`, refused (for `path`) if missing, not a folder or not
/// writable (a temporary file is created and removed to find out).
fn existing_folder(option: &str, path: &Path, folder: &Path) -> Result<PathBuf, OutputPathError> {
    let refuse = |reason: String| Err(OutputPathError::new(option, path, reason));
    match folder.metadata() {
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return refuse(format!("folder {} does not exist", folder.display()));
        }
        Err(e) => return refuse(format!("folder {}: {e}", folder.display())),
        Ok(m) if !m.is_dir() => return refuse(format!("{} is not a folder", folder.display())),
        Ok(_) => {}
    }
    if let Err(e) = tempfile::Builder::new()
        .prefix(".eomgen-probe.")
        .tempfile_in(folder)
    {
        return refuse(format!("cannot write in folder {}: {e}", folder.display()));
    }
    folder
        .canonicalize()
        .or_else(|e| refuse(format!("folder {}: {e}", folder.display())))
}

/// Whether the output (`identity`, as given `path`) is the input file `input`.
fn same_file(identity: &Path, path: &Path, input: &Path) -> bool {
    input.canonicalize().is_ok_and(|c| c == identity) || same_existing_file(path, input)
}

/// Whether both paths exist and are one file (device and inode).
fn same_existing_file(a: &Path, b: &Path) -> bool {
    same_file::is_same_file(a, b).unwrap_or(false)
}

fn check_format(option: &str, path: &Path, format: Format) -> Result<(), OutputPathError> {
    if format.extensions.is_empty() {
        return Ok(());
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if format.extensions.contains(&ext.as_str()) {
        return Ok(());
    }
    let allowed: Vec<String> = format.extensions.iter().map(|e| format!(".{e}")).collect();
    Err(OutputPathError::new(
        option,
        path,
        format!(
            "unknown {} format {ext:?}: use {}",
            format.what,
            allowed.join(" or ")
        ),
    ))
}

/// The temporary files of a started plan, one per output, in the order planned.
pub struct Staging {
    files: Vec<StagedFile>,
}

impl Staging {
    /// One file written through a temporary file in its folder (no plan checks): the helpers
    /// that write a single file, such as [`super::write_summary`].
    pub fn single(path: &Path) -> Result<Staging, OutputError> {
        Ok(Staging {
            files: vec![StagedFile::create(path, None)?],
        })
    }

    /// The staged file of `slot`.
    pub fn file(&self, slot: Slot) -> &StagedFile {
        &self.files[slot.0]
    }

    /// Renames every file to its final name, once all are written (a rename within one folder;
    /// an error names the file and leaves the ones not yet renamed out).
    pub fn commit(self) -> Result<(), OutputError> {
        for f in &self.files {
            f.sync()?;
        }
        for f in self.files {
            let path = f.path.clone();
            f.temp
                .persist(&path)
                .map_err(|e| OutputError::new(&path, e.error))?;
        }
        Ok(())
    }

    /// Renames the files of `slots` to their partial names and removes the others. Returns the
    /// partial paths, in the order of `slots`.
    pub fn commit_partial(mut self, slots: &[Slot]) -> Result<Vec<PathBuf>, OutputError> {
        let mut written = Vec::new();
        for slot in slots {
            let f = &self.files[slot.0];
            f.sync()?;
            let partial = f
                .partial
                .clone()
                .unwrap_or_else(|| super::partial_path(&f.path));
            written.push((slot.0, partial));
        }
        let mut files: Vec<Option<StagedFile>> = self.files.drain(..).map(Some).collect();
        for (index, partial) in &written {
            if let Some(f) = files[*index].take() {
                f.temp
                    .persist(partial)
                    .map_err(|e| OutputError::new(partial, e.error))?;
            }
        }
        Ok(written.into_iter().map(|(_, p)| p).collect())
    }
}

/// One output being written: a temporary file in the folder of its final path.
pub struct StagedFile {
    path: PathBuf,
    partial: Option<PathBuf>,
    temp: tempfile::NamedTempFile,
}

impl StagedFile {
    fn create(path: &Path, partial: Option<PathBuf>) -> Result<StagedFile, OutputError> {
        let folder = parent_of(path);
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        // the extension kept last: plotters chooses the image format by it
        let suffix = match path.extension() {
            Some(ext) => format!(".tmp.{}", ext.to_string_lossy()),
            None => ".tmp".to_string(),
        };
        let mut builder = tempfile::Builder::new();
        let prefix = format!(".{name}.");
        builder.prefix(&prefix).suffix(&suffix);
        // tempfile creates its files 0600; an output is a file like any other the user writes:
        // 0666 less the umask, as `File::create` would make it (the rename keeps the mode)
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let temp = builder.tempfile_in(folder).map_err(|e| {
            OutputError::new(
                path,
                format!(
                    "cannot create a temporary file in {}: {e}",
                    folder.display()
                ),
            )
        })?;
        Ok(StagedFile {
            path: path.to_path_buf(),
            partial,
            temp,
        })
    }

    /// The final path (for messages, and the format by its extension).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file's path, for writers that open a file by name.
    pub fn temporary_path(&self) -> &Path {
        self.temp.path()
    }

    /// The lower-case extension of the final path.
    pub fn extension(&self) -> String {
        self.path
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default()
    }

    /// A buffered writer into the temporary file (flush it, or drop it, before the commit).
    pub fn writer(&self) -> Result<BufWriter<File>, OutputError> {
        let file = self
            .temp
            .as_file()
            .try_clone()
            .map_err(|e| OutputError::new(&self.path, e))?;
        Ok(BufWriter::with_capacity(1 << 16, file))
    }

    /// Writes `bytes` as the whole file.
    pub fn write_all(&self, bytes: &[u8]) -> Result<(), OutputError> {
        let mut w = self.writer()?;
        io::Write::write_all(&mut w, bytes)
            .and_then(|_| io::Write::flush(&mut w))
            .map_err(|e| OutputError::new(&self.path, e))
    }

    fn sync(&self) -> Result<(), OutputError> {
        self.temp
            .as_file()
            .sync_all()
            .map_err(|e| OutputError::new(&self.path, e))
    }
}

/// Writes one file through a temporary file in its folder, renamed into place if `write`
/// succeeds (no plan checks: the helpers that write a single file).
pub fn write_one(
    path: &Path,
    write: impl FnOnce(&StagedFile) -> Result<(), OutputError>,
) -> Result<(), OutputError> {
    let staging = Staging::single(path)?;
    write(staging.file(Slot(0)))?;
    staging.commit()
}
