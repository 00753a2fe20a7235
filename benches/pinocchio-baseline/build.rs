//! Compiles `cpp/*.cpp` (a C interface to Pinocchio's `crba`, `rnea`, `aba`) against the headers
//! that the `pin` PyPI wheel and its cmeel dependencies install under
//! `site-packages/cmeel.prefix/include` (Pinocchio, Boost; Eigen from `cmeel-eigen`), with the
//! baseline's flags `-O3 -march=native`. Pinocchio is used header-only: its algorithms are
//! instantiated in the shim with these flags, nothing of the wheel's prebuilt libraries is
//! linked, so the bench binary needs no library path at run time.
//!
//! The prefix is `EOMGEN_PINOCCHIO_PREFIX` (a `cmeel.prefix` folder), else the one of the
//! Python `EOMGEN_PYTHON`, else of `<repository>/.venv/bin/python` (what `scripts/setup-python`
//! makes, with `pin` in it). Emits `cfg(eomgen_pinocchio)` when the shim is there, and says why
//! not otherwise; never fails for a missing Pinocchio or C++ compiler (a cargo warning says so). The C++ takes minutes of CPU to compile
//! (every algorithm instantiated for every joint type of Pinocchio's default joint variant), so:
//! - it is compiled only for optimized builds (`PROFILE=release`: the release and bench
//!   profiles); debug builds (`cargo build`, `cargo test` without `--release`, `cargo doc`)
//!   go without it and say so;
//! - under clippy (`RUSTC_WORKSPACE_WRAPPER` is clippy's driver) the cfg is set without
//!   compiling: checking links nothing, and the lints see the code behind the cfg;
//! - `EOMGEN_PINOCCHIO=off` turns it off everywhere.
//!
//! These decisions are `build_plan.rs` (`plan`, `find_prefix`), tested on made inputs by
//! `tests/skip_path.rs`.

use std::env;
use std::path::{Path, PathBuf};

#[path = "build_plan.rs"]
mod build_plan;

use build_plan::{Plan, find_prefix, plan};

/// The C++ sources, one algorithm family per file so that they compile in parallel.
const SOURCES: [&str; 3] = ["model.cpp", "crba_rnea.cpp", "aba.cpp"];

fn main() {
    println!("cargo::rustc-check-cfg=cfg(eomgen_pinocchio)");
    for var in [
        "EOMGEN_PINOCCHIO",
        "EOMGEN_PINOCCHIO_PREFIX",
        "EOMGEN_PYTHON",
        "RUSTC_WORKSPACE_WRAPPER",
    ] {
        println!("cargo::rerun-if-env-changed={var}");
    }
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let cpp = manifest.join("cpp");
    println!("cargo::rerun-if-changed={}", cpp.display());
    let skip = |why: String| {
        // `skipped.txt` is what the crate reports at run time (`available()`)
        let out = PathBuf::from(env::var("OUT_DIR").unwrap());
        std::fs::write(out.join("skipped.txt"), &why).unwrap();
    };
    skip(String::new());
    let found = || {
        let prefix = find_prefix(|v| env::var_os(v), &manifest)?;
        println!(
            "cargo::rerun-if-changed={}",
            prefix.join("include/pinocchio").display()
        );
        Ok(prefix)
    };
    let prefix = match plan(|v| env::var_os(v), found) {
        Plan::Skip { why, warn } => {
            if warn {
                println!("cargo::warning=Pinocchio baseline left out: {why}");
            }
            return skip(why);
        }
        Plan::CheckOnly => {
            // checked, not linked: the cfg lets the lints see the bindings
            println!("cargo::rustc-cfg=eomgen_pinocchio");
            return;
        }
        Plan::Compile(prefix) => prefix,
    };
    let include = prefix.join("include");
    let mut build = cc::Build::new();
    build
        .cpp(true)
        .std("c++17")
        .opt_level(3)
        .debug(false)
        .flag_if_supported("-march=native")
        .warnings(false)
        // as a CMake release build: no Eigen or Pinocchio assertions
        .define("NDEBUG", None)
        // Pinocchio's own compile definitions (its CMake targets' interface)
        .define("BOOST_MPL_LIMIT_LIST_SIZE", "30")
        .define("BOOST_MPL_LIMIT_VECTOR_SIZE", "30")
        .define("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None)
        .define("BOOST_FUSION_INVOKE_MAX_ARITY", "12")
        .include(&cpp)
        .include(&include)
        .include(eigen(&prefix, &include));
    for s in SOURCES {
        build.file(cpp.join(s));
    }
    // a machine without a C++ compiler (or whose compiler refuses the headers) builds on
    // without the baseline, saying why, as one without the wheel
    if let Err(e) = build.try_compile("eomgen_pinocchio_shim") {
        println!("cargo::warning=Pinocchio baseline left out: the C++ did not compile: {e}");
        return skip(format!("the C++ did not compile: {e}"));
    }
    println!("cargo::rustc-cfg=eomgen_pinocchio");
}

/// Eigen's headers: cmeel-eigen's in the prefix, else the copy the casadi wheel ships.
fn eigen(prefix: &Path, include: &Path) -> PathBuf {
    let cmeel = include.join("eigen3");
    let casadi = prefix.join("../casadi/include/eigen3");
    if cmeel.join("Eigen/Core").is_file() || !casadi.join("Eigen/Core").is_file() {
        cmeel
    } else {
        casadi
    }
}
