//! The build script's decisions (`build_plan.rs`, the same module `build.rs` runs) on
//! environments made here: without the `pin` wheel, or with `EOMGEN_PINOCCHIO=off`, the C++ is
//! left out and the reason is what the crate then reports; with the headers it is compiled
//! (optimized builds) or only checked (clippy). Nothing of Pinocchio is compiled for these
//! tests: the wheel is stood in for by folders and a stand-in Python that prints its
//! `purelib` folder.

use std::collections::HashMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

use eomgen_pinocchio_baseline::{Unavailable, available};

#[path = "../build_plan.rs"]
mod build_plan;

use build_plan::{Plan, find_prefix, plan};

/// An environment of the given variables only.
fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<OsString> + Clone + use<> {
    let vars: HashMap<String, OsString> = vars
        .iter()
        .map(|(k, v)| (k.to_string(), OsString::from(v)))
        .collect();
    move |name| vars.get(name).cloned()
}

const RELEASE: (&str, &str) = ("PROFILE", "release");
const DEBUG: (&str, &str) = ("PROFILE", "debug");

/// A `cmeel.prefix` with the one header the search looks for.
fn prefix_with_headers(dir: &Path) -> PathBuf {
    let prefix = dir.join("cmeel.prefix");
    let algorithm = prefix.join("include/pinocchio/algorithm");
    std::fs::create_dir_all(&algorithm).unwrap();
    std::fs::write(algorithm.join("crba.hpp"), "// stand-in\n").unwrap();
    prefix
}

#[test]
fn off_skips_saying_so_without_looking_for_the_wheel() {
    for profile in [RELEASE, DEBUG] {
        let got = plan(env(&[("EOMGEN_PINOCCHIO", "off"), profile]), || {
            panic!("looked for the wheel although EOMGEN_PINOCCHIO=off")
        });
        assert_eq!(
            got,
            Plan::Skip {
                why: "EOMGEN_PINOCCHIO=off at build time".into(),
                warn: false
            }
        );
    }
    // only `off` turns it off
    let dir = tempfile::tempdir().unwrap();
    let prefix = prefix_with_headers(dir.path());
    let got = plan(env(&[("EOMGEN_PINOCCHIO", "on"), RELEASE]), || {
        Ok(prefix.clone())
    });
    assert_eq!(got, Plan::Compile(prefix));
}

#[test]
fn a_missing_wheel_is_skipped_with_the_reason_and_warned_of_in_optimized_builds() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    // a prefix given that has no headers: named
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let shown = empty.display().to_string();
    let vars = env(&[("EOMGEN_PINOCCHIO_PREFIX", &shown)]);
    let why = find_prefix(vars, manifest).unwrap_err();
    assert_eq!(
        why,
        format!("EOMGEN_PINOCCHIO_PREFIX={shown}: no include/pinocchio/algorithm/crba.hpp in it")
    );
    // no Python where it is looked for
    let nowhere = dir.path().join("no/python");
    let shown = nowhere.display().to_string();
    let why = find_prefix(env(&[("EOMGEN_PYTHON", &shown)]), manifest).unwrap_err();
    assert_eq!(
        why,
        format!("no Python at {shown} (scripts/setup-python makes .venv with pin)")
    );
    // the plan: skipped with that reason, a warning only where the build is optimized
    for (profile, warn) in [(RELEASE, true), (DEBUG, false)] {
        let got = plan(env(&[profile]), || Err(why.clone()));
        assert_eq!(
            got,
            Plan::Skip {
                why: why.clone(),
                warn
            }
        );
    }
}

/// A stand-in Python: a script that prints `site` as `sysconfig`'s `purelib` would.
#[cfg(unix)]
fn python_printing(dir: &Path, site: &Path) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let python = dir.join("python");
    std::fs::write(
        &python,
        format!("#!/bin/sh\nprintf '%s\\n' '{}'\n", site.display()),
    )
    .unwrap();
    std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    python
}

/// Both sides of the wheel's search through a Python's `site-packages`, in one test (the
/// stand-in scripts are written and run by this thread alone).
#[cfg(unix)]
#[test]
fn the_wheel_is_found_through_the_python_or_its_absence_said() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    // a Python without the wheel
    let bare = dir.path().join("bare");
    std::fs::create_dir(&bare).unwrap();
    let python = python_printing(dir.path(), &bare);
    let vars = env(&[("EOMGEN_PYTHON", &python.display().to_string())]);
    let why = find_prefix(vars.clone(), manifest).unwrap_err();
    assert_eq!(
        why,
        format!(
            "no Pinocchio headers under {} (the pin wheel: pip install pin)",
            bare.join("cmeel.prefix").display()
        )
    );
    let got = plan(env(&[RELEASE]), || find_prefix(vars, manifest));
    assert!(
        matches!(&got, Plan::Skip { why: w, warn: true } if *w == why),
        "{got:?}"
    );
    // a Python with it: compiled in optimized builds, checked only under clippy, left out of
    // debug builds saying so
    let site = dir.path().join("site");
    let prefix = prefix_with_headers(&site);
    let other = dir.path().join("with");
    std::fs::create_dir(&other).unwrap();
    let python = python_printing(&other, &site);
    let vars = env(&[("EOMGEN_PYTHON", &python.display().to_string())]);
    assert_eq!(find_prefix(vars.clone(), manifest), Ok(prefix.clone()));
    let found = || find_prefix(vars.clone(), manifest);
    assert_eq!(plan(env(&[RELEASE]), found), Plan::Compile(prefix.clone()));
    let clippy = ("RUSTC_WORKSPACE_WRAPPER", "/somewhere/clippy-driver");
    assert_eq!(plan(env(&[RELEASE, clippy]), found), Plan::CheckOnly);
    assert_eq!(
        plan(env(&[DEBUG]), found),
        Plan::Skip {
            why: "a debug build (the C++ is compiled for optimized builds only: --release, bench)"
                .into(),
            warn: false
        }
    );
    // EOMGEN_PINOCCHIO_PREFIX comes before the Python
    let vars = env(&[
        ("EOMGEN_PINOCCHIO_PREFIX", &prefix.display().to_string()),
        ("EOMGEN_PYTHON", "/no/such/python"),
    ]);
    assert_eq!(find_prefix(vars, manifest), Ok(prefix));
}

/// This build's own answer: either the C++ is in, or the reason the build script recorded is
/// what `available()` says (never an empty or unrecorded reason).
#[test]
fn this_build_reports_the_recorded_reason_when_the_cpp_is_out() {
    match available() {
        Ok(()) => {}
        Err(Unavailable(why)) => {
            assert!(!why.is_empty() && why != "no reason recorded", "{why:?}");
            let shown = Unavailable(why.clone()).to_string();
            assert_eq!(shown, format!("Pinocchio C++ baseline not built: {why}"));
        }
    }
}
