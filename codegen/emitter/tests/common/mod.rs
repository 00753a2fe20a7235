//! Helpers of the emitter's integration tests: the repository root and its IR files.

use std::path::{Path, PathBuf};

use eomgen_codegen::IrFile;

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every IR of `generated/ir` (sorted by file name) that `keep` keeps.
pub fn generated_irs(keep: impl Fn(&IrFile) -> bool) -> Vec<IrFile> {
    let dir = root().join("generated/ir");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| IrFile::load(p).unwrap_or_else(|e| panic!("{e}")))
        .filter(|ir| keep(ir))
        .collect()
}
