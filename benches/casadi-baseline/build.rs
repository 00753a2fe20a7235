//! Compiles every `generated/casadi/<module>.c` (CasADi's own code generation of the same
//! functions the emitter turns into Rust) into one static library, with the flags of the
//! baseline: `-O3 -march=native` (gcc's default `-ffp-contract=fast` lets it fuse multiply-adds).
//! Writes `$OUT_DIR/modules.rs`: the extern declarations and the table [`MODULES`].

use std::env;
use std::fmt::Write as _;
use std::fs;
use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let dir = manifest.join("../../generated/casadi");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut modules: Vec<String> = fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: cannot list the CasADi C files: {e}", dir.display()))
        .filter_map(|entry| {
            let path = entry.ok()?.path();
            (path.extension()? == "c").then(|| path.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    modules.sort();
    assert!(!modules.is_empty(), "{}: no CasADi C files", dir.display());

    let mut build = cc::Build::new();
    build
        .opt_level(3)
        .flag_if_supported("-march=native")
        .warnings(false);
    for m in &modules {
        let file = dir.join(format!("{m}.c"));
        println!("cargo:rerun-if-changed={}", file.display());
        build.file(&file);
    }
    build.compile("eomgen_casadi_baseline");

    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    fs::write(out.join("modules.rs"), bindings(&modules)).unwrap();
}

/// Rust source declaring each module's `mass_matrix_and_bias` entry points and listing them.
fn bindings(modules: &[String]) -> String {
    let mut s = String::from("unsafe extern \"C\" {\n");
    for m in modules {
        let f = format!("{m}_mass_matrix_and_bias");
        writeln!(s, "    fn {f}(arg: *const *const f64, res: *const *mut f64, iw: *mut i64, w: *mut f64, mem: i32) -> i32;").unwrap();
        writeln!(s, "    fn {f}_work(sz_arg: *mut i64, sz_res: *mut i64, sz_iw: *mut i64, sz_w: *mut i64) -> i32;").unwrap();
        writeln!(s, "    fn {f}_sparsity_in(i: i64) -> *const i64;").unwrap();
        writeln!(s, "    fn {f}_sparsity_out(i: i64) -> *const i64;").unwrap();
    }
    s.push_str(
        "}\n\n/// Every compiled module, sorted by name.\npub static MODULES: &[Module] = &[\n",
    );
    for m in modules {
        let f = format!("{m}_mass_matrix_and_bias");
        writeln!(
            s,
            "    Module {{ name: \"{m}\", eval: {f}, work: {f}_work, sparsity_in: {f}_sparsity_in, sparsity_out: {f}_sparsity_out }},"
        )
        .unwrap();
    }
    s.push_str("];\n");
    s
}
