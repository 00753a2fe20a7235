//! Habits that keep the tree tidy (as rust-analyzer's `tidy` test): the repository stands alone.
//!
//! Over every tracked text file (`git ls-files`; the generated crate's emitted code and this file,
//! which spells the patterns, excluded):
//! - no absolute path of a machine (a token starting with `/` and one of `MACHINE_FOLDERS`);
//! - no citation of a document outside the repository (the project's design notes live in
//!   `docs/conventions.md`);
//! - every cited repository path exists, read from the repository root or from the citing file's
//!   folder or one of its ancestors (`tests/data/x.py` cited in `codegen/emitter/src/` means
//!   `codegen/emitter/tests/data/x.py`). Placeholders (`models/X.toml`, `models/chain_*`) and the
//!   few citations of other repositories' files, listed in `EXTERNAL` with their reason, are not
//!   paths of this repository.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Top-level folders whose paths are checked when a file cites them.
const TOP_LEVEL: &[&str] = &[
    ".ci/",
    "benches/",
    "codegen/",
    "core/",
    "docs/",
    "examples/",
    "fuzz/",
    "generated/",
    "models/",
    "python/",
    "runtime/",
    "scenarios/",
    "scripts/",
    "xtask/",
    "src/",
    "sweep/",
    "tests/",
];

/// `(citing file, cited path, reason)`: cited paths that are not files of this repository.
const EXTERNAL: &[(&str, &str, &str)] = &[
    (
        "runtime/data/rk10_tableau.toml",
        "src/ode_tableaus.jl",
        "file of the Julia package the numbers come from (provenance)",
    ),
    (
        "runtime/data/rk10_tableau.toml",
        "src/odeRKH10.m",
        "file of the MATLAB copy that was not used (provenance)",
    ),
    (
        "runtime/data/README.md",
        "src/ode_tableaus.jl",
        "file of the Julia package the numbers come from (provenance)",
    ),
    (
        "runtime/data/README.md",
        "src/odeRKH10.m",
        "file of the MATLAB copy that was not used (provenance)",
    ),
    (
        "docs/scenario-format.md",
        "scenarios/x.toml",
        "an example error message",
    ),
    (
        "docs/scenario-format.md",
        "scenarios/data/ship.csv",
        "an example error message",
    ),
    (
        "codegen/emitter/src/emit.rs",
        "models/tiny.toml",
        "the model name recorded in a test IR",
    ),
    (
        "codegen/emitter/tests/data/tiny.json",
        "models/tiny.toml",
        "the model name recorded in a test IR",
    ),
    (
        "codegen/emitter/tests/data/make_tiny.py",
        "models/tiny.toml",
        "the model name recorded in a test IR",
    ),
];

/// Folders of emitted files (their citations are the emitter's, tested where it is).
const EMITTED: &[&str] = &["generated/src/", "generated/ir/", "generated/casadi/"];

/// This file: it names the patterns it looks for.
const THIS_FILE: &str = "tests/eomgen/tidy.rs";

/// Top-level folders of a machine that no tracked file may name as `/FOLDER/…`.
const MACHINE_FOLDERS: &[&str] = &["work", "tmp", "home", "root"];

/// Documents outside the repository: the project's design notes and the folder beside it.
fn outside_documents() -> [String; 3] {
    [
        ["..", "shared"].join("/"),
        ["DESIGN", "md"].join("."),
        ["STYLE", "md"].join("."),
    ]
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Tracked text files, paths relative to the root; the emitted Rust, IR and C are left out.
fn tracked_text_files() -> Vec<(String, String)> {
    let out = Command::new("git")
        .arg("ls-files")
        .current_dir(root())
        .output()
        .expect("the tidy test runs `git ls-files` (git must be installed)");
    assert!(out.status.success(), "git ls-files failed");
    let listing = String::from_utf8(out.stdout).expect("UTF-8 file names");
    listing
        .lines()
        .filter(|f| !f.ends_with(".lock"))
        .filter(|f| *f != THIS_FILE && !EMITTED.iter().any(|folder| f.starts_with(folder)))
        .filter_map(|f| {
            let text = std::fs::read_to_string(root().join(f)).ok()?;
            Some((f.to_string(), text))
        })
        .collect()
}

fn is_path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '/' | '-')
}

/// Occurrences of `needle` in `text` that start a token (not preceded by a path character).
fn token_starts(text: &str, needle: &str) -> Vec<usize> {
    text.match_indices(needle)
        .map(|(i, _)| i)
        .filter(|&i| !text[..i].chars().next_back().is_some_and(is_path_char))
        .collect()
}

fn line_of(text: &str, at: usize) -> usize {
    text[..at].matches('\n').count() + 1
}

#[test]
fn no_absolute_machine_paths() {
    let mut found = Vec::new();
    for (file, text) in tracked_text_files() {
        for folder in MACHINE_FOLDERS {
            let prefix = format!("/{folder}/");
            for at in token_starts(&text, &prefix) {
                found.push(format!("{file}:{}: {prefix}…", line_of(&text, at)));
            }
        }
    }
    assert!(
        found.is_empty(),
        "absolute paths of a machine in tracked files:\n{}",
        found.join("\n")
    );
}

#[test]
fn no_citations_outside_the_repository() {
    let mut found = Vec::new();
    for (file, text) in tracked_text_files() {
        for needle in outside_documents() {
            for (at, _) in text.match_indices(&needle) {
                found.push(format!("{file}:{}: {needle}", line_of(&text, at)));
            }
        }
    }
    assert!(
        found.is_empty(),
        "citations of documents outside the repository (write what they say into docs/):\n{}",
        found.join("\n")
    );
}

/// A cited path is a placeholder when it is cut by a glob or template character or names an
/// all-capitals stem (`X`, `Y`, `NAME`).
fn is_placeholder(path: &str, next: Option<char>) -> bool {
    if matches!(next, Some('*' | '<' | '{' | '$' | '[')) {
        return true;
    }
    path.split('/').any(|segment| {
        let stem = segment.split('.').next().unwrap_or("");
        !stem.is_empty() && stem.chars().all(|c| c.is_ascii_uppercase())
    })
}

fn exists_from(file: &str, cited: &str) -> bool {
    let mut folder = Path::new(file).parent();
    while let Some(dir) = folder {
        if root().join(dir).join(cited).exists() {
            return true;
        }
        folder = dir.parent();
    }
    root().join(cited).exists()
}

/// The repository paths cited in `text`: `(byte offset, path, next character)`.
fn cited_paths(text: &str) -> Vec<(usize, String, Option<char>)> {
    let mut out = Vec::new();
    for top in TOP_LEVEL {
        for at in token_starts(text, top) {
            let rest = &text[at..];
            let len = rest.find(|c: char| !is_path_char(c)).unwrap_or(rest.len());
            let path = rest[..len].trim_end_matches(['.', '/']).to_string();
            out.push((at, path, rest[len..].chars().next()));
        }
    }
    out
}

#[test]
fn every_cited_path_exists() {
    let mut missing = Vec::new();
    for (file, text) in tracked_text_files() {
        for (at, path, next) in cited_paths(&text) {
            let external = EXTERNAL.iter().any(|(f, p, _)| *f == file && *p == path);
            if external || is_placeholder(&path, next) || exists_from(&file, &path) {
                continue;
            }
            missing.push(format!("{file}:{}: {path}", line_of(&text, at)));
        }
    }
    assert!(
        missing.is_empty(),
        "cited paths that do not exist (fix the citation, or list it in EXTERNAL with a reason):\n{}",
        missing.join("\n")
    );
}

/// The items a NOTATION.md "where" cell names, as `(file, item)`: `path.rs::Type::method`,
/// `path.py::Class.method`, `::other` (another item of the file before it); a bare `file.rs` is
/// `runtime/src/file.rs`. Cells with placeholders (`<model>`) are left out.
fn notation_items(cell: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut file = String::new();
    for token in cell.split('`').skip(1).step_by(2) {
        if token.contains(['<', '{']) || !token.contains("::") {
            continue;
        }
        let (path, items) = token.split_once("::").unwrap();
        if !path.is_empty() {
            if !(path.ends_with(".rs") || path.ends_with(".py")) {
                continue; // a Rust path of the code column's kind, not a file
            }
            file = if path.contains('/') {
                path.to_string()
            } else {
                format!("runtime/src/{path}")
            };
        }
        let item = items.rsplit(['.', ':']).next().unwrap_or_default();
        if !file.is_empty() && !item.is_empty() {
            out.push((file.clone(), item.to_string()));
        }
    }
    out
}

/// Whether `text` defines `item` (a Rust fn, type, trait, const or field; a Python def or class).
fn defines(text: &str, item: &str) -> bool {
    let keywords = [
        "fn ", "struct ", "enum ", "trait ", "type ", "const ", "def ", "class ",
    ];
    keywords.iter().any(|k| {
        token_starts(text, &format!("{k}{item}"))
            .into_iter()
            .any(|at| {
                let after = text[at + k.len() + item.len()..].chars().next();
                !after.is_some_and(|c| c.is_alphanumeric() || c == '_')
            })
    }) || text.contains(&format!("pub {item}:"))
}

/// NOTATION.md's "where" column: every `file::function` it names exists, so an equation's
/// implementation is one hop away.
#[test]
fn every_function_notation_names_exists() {
    let text = std::fs::read_to_string(root().join("NOTATION.md")).unwrap();
    let mut checked = 0;
    let mut missing = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let cells: Vec<&str> = line.split(" | ").collect();
        if !line.starts_with('|') || cells.len() < 5 {
            continue;
        }
        for (file, item) in notation_items(cells[cells.len() - 1]) {
            checked += 1;
            let defined = std::fs::read_to_string(root().join(&file))
                .is_ok_and(|source| defines(&source, &item));
            if !defined {
                missing.push(format!("NOTATION.md:{}: {file}::{item}", k + 1));
            }
        }
    }
    assert!(
        checked > 50,
        "only {checked} items found: has the table's layout changed?"
    );
    assert!(
        missing.is_empty(),
        "NOTATION.md names functions that are not there:\n{}",
        missing.join("\n")
    );
}
