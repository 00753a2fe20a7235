//! The Python package's build reuses what the Rust tests compiled.
//!
//! `scripts/test` runs `cargo test --workspace --release`, then `maturin develop --release` on
//! `python/Cargo.toml` with the same target folder. Cargo resolves features per build: the test
//! build unifies the dev-dependencies' features (criterion's), maturin's resolves eomgen-python's
//! tree alone. Any crate whose features differ between the two is compiled again, with every
//! crate above it — for `serde` that is the runtime and the whole generated crate, about half of
//! the suite's time. This test holds every crate of the Python package's tree to the feature set
//! it has in the test build.

use std::collections::BTreeMap;
use std::process::Command;

/// `package version → enabled features`, as `cargo tree` resolves them for `args`.
fn features(args: &[&str]) -> BTreeMap<String, String> {
    let root = env!("CARGO_MANIFEST_DIR");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let out = Command::new(cargo)
        .current_dir(root)
        .args([
            "tree",
            "--offline",
            "--locked",
            "--prefix",
            "none",
            "--format",
            "{p}|{f}",
        ])
        .args(args)
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut map = BTreeMap::new();
    // a blank line separates the workspace members' trees
    let lines = String::from_utf8(out.stdout).expect("utf-8");
    for line in lines.lines().filter(|l| !l.trim().is_empty()) {
        // ` (*)` ends the line of a subtree shown before
        let line = line.trim_end().trim_end_matches(" (*)");
        let (package, features) = line.split_once('|').expect("{p}|{f}");
        map.insert(package.trim().to_owned(), features.trim().to_owned());
    }
    map
}

#[test]
fn python_build_resolves_the_features_of_the_test_build() {
    let tests = features(&["--workspace", "--edges", "normal,build,dev"]);
    let python = features(&["--package", "eomgen-python", "--edges", "normal,build"]);
    assert!(
        python.len() > 20,
        "the Python package's tree was read: {python:?}"
    );
    let differing: Vec<String> = python
        .iter()
        .filter_map(|(package, f)| match tests.get(package) {
            Some(t) if t == f => None,
            Some(t) => Some(format!("{package}: tests [{t}], python [{f}]")),
            None => Some(format!("{package}: not in the test build")),
        })
        .collect();
    assert!(
        differing.is_empty(),
        "maturin would recompile these crates and everything above them; name the missing \
         features in the root Cargo.toml's [workspace.dependencies]:\n{}",
        differing.join("\n")
    );
}
