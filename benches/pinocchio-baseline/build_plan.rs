//! What `build.rs` does with the C++ shim, decided from the build's environment: leave it out
//! saying why, set the cfg without compiling (clippy), or compile it against a `cmeel.prefix`.
//!
//! A module of the build script (`#[path]` in `build.rs`) that takes its environment as a
//! function, so that `tests/skip_path.rs` runs the same decisions on inputs it makes (no
//! Pinocchio is compiled for them).

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The decision of the build script.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Plan {
    /// The C++ is left out: `why` is what the crate reports at run time (`available()`), and
    /// `warn` whether cargo prints it as a warning as well (an optimized build that could not
    /// find the wheel: one the user expected to have it).
    Skip { why: String, warn: bool },
    /// Under clippy: the cfg is set so that the lints see the bindings; nothing is compiled
    /// or linked.
    CheckOnly,
    /// Compile the shim against the headers of this `cmeel.prefix`.
    Compile(PathBuf),
}

/// The plan for a build whose environment variables are `var` (cargo's `PROFILE`, clippy's
/// `RUSTC_WORKSPACE_WRAPPER`, `EOMGEN_PINOCCHIO`), and `prefix` the search for the headers
/// ([`find_prefix`]; not run when `EOMGEN_PINOCCHIO=off`).
pub fn plan(
    var: impl Fn(&str) -> Option<OsString>,
    prefix: impl FnOnce() -> Result<PathBuf, String>,
) -> Plan {
    if var("EOMGEN_PINOCCHIO").is_some_and(|v| v == "off") {
        return Plan::Skip {
            why: "EOMGEN_PINOCCHIO=off at build time".into(),
            warn: false,
        };
    }
    let release = var("PROFILE").is_some_and(|p| p == "release");
    let prefix = match prefix() {
        Ok(p) => p,
        Err(why) => return Plan::Skip { why, warn: release },
    };
    let clippy =
        var("RUSTC_WORKSPACE_WRAPPER").is_some_and(|w| w.to_string_lossy().contains("clippy"));
    if clippy {
        return Plan::CheckOnly;
    }
    if !release {
        return Plan::Skip {
            why: "a debug build (the C++ is compiled for optimized builds only: --release, bench)"
                .into(),
            warn: false,
        };
    }
    Plan::Compile(prefix)
}

/// The `cmeel.prefix` folder with Pinocchio's headers in it: `EOMGEN_PINOCCHIO_PREFIX`, else
/// the one of the Python `EOMGEN_PYTHON`, else of `<repository>/.venv/bin/python` (`manifest`
/// is this crate's folder), asked for its `purelib` folder.
pub fn find_prefix(
    var: impl Fn(&str) -> Option<OsString>,
    manifest: &Path,
) -> Result<PathBuf, String> {
    let has_headers = |p: &Path| p.join("include/pinocchio/algorithm/crba.hpp").is_file();
    if let Some(p) = var("EOMGEN_PINOCCHIO_PREFIX") {
        let p = PathBuf::from(p);
        return if has_headers(&p) {
            Ok(p)
        } else {
            Err(format!(
                "EOMGEN_PINOCCHIO_PREFIX={}: no include/pinocchio/algorithm/crba.hpp in it",
                p.display()
            ))
        };
    }
    let python = var("EOMGEN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join("../../.venv/bin/python"));
    if !python.exists() {
        return Err(format!(
            "no Python at {} (scripts/setup-python makes .venv with pin)",
            python.display()
        ));
    }
    let out = Command::new(&python)
        .args([
            "-c",
            "import sysconfig; print(sysconfig.get_paths()['purelib'])",
        ])
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    let site = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    let p = site.join("cmeel.prefix");
    if has_headers(&p) {
        Ok(p)
    } else {
        Err(format!(
            "no Pinocchio headers under {} (the pin wheel: pip install pin)",
            p.display()
        ))
    }
}
