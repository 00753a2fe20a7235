//! Bench-only baseline: CasADi's own generated C code of each model's `mass_matrix_and_bias`
//! (`generated/casadi/<module>.c`, written by the deriver beside the IR), compiled by `build.rs`
//! with `-O3 -march=native`, called through CasADi's standard calling convention
//! `f(arg, res, iw, w, mem)`.
//!
//! It is the in-run baseline of the criterion benches (`benches/README.md`): the generated Rust
//! must match it in speed, and [`Function::call`] must match the generated Rust in value (see
//! `tests/agrees_with_generated.rs`).

use std::fmt;

type EvalFn =
    unsafe extern "C" fn(*const *const f64, *const *mut f64, *mut i64, *mut f64, i32) -> i32;
type WorkFn = unsafe extern "C" fn(*mut i64, *mut i64, *mut i64, *mut i64) -> i32;
type SparsityFn = unsafe extern "C" fn(i64) -> *const i64;

/// One compiled C file: the entry points of its `<module>_mass_matrix_and_bias`.
pub struct Module {
    /// The module name (`gimbal`, `gimbal_fixed`, `chain_24`, …), the C file's stem.
    pub name: &'static str,
    eval: EvalFn,
    work: WorkFn,
    sparsity_in: SparsityFn,
    sparsity_out: SparsityFn,
}

impl fmt::Debug for Module {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Module")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

include!(concat!(env!("OUT_DIR"), "/modules.rs"));

/// A CasADi sparsity pattern, decoded from its compressed-column form
/// `[nrow, ncol, colptr[0..=ncol], row[0..nnz]]` (or `[nrow, ncol, 1]` for dense).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Sparsity {
    pub rows: usize,
    pub columns: usize,
    /// `(row, column)` of each stored nonzero, in storage order (column-major).
    pub entries: Vec<(usize, usize)>,
}

impl Sparsity {
    /// # Safety
    /// `p` must point at a CasADi sparsity array.
    unsafe fn decode(p: *const i64) -> Sparsity {
        // SAFETY: the caller's promise: the header is two numbers and a flag or column pointers.
        unsafe {
            let (rows, columns) = (*p as usize, *p.add(1) as usize);
            // CasADi's compact dense form is exactly `[nrow, ncol, 1]`; a compressed pattern
            // starts its column pointers with 0.
            let dense = *p.add(2) == 1;
            let mut entries = Vec::new();
            if dense {
                for c in 0..columns {
                    for r in 0..rows {
                        entries.push((r, c));
                    }
                }
            } else {
                let colptr = p.add(2);
                let row = p.add(3 + columns);
                for c in 0..columns {
                    for k in *colptr.add(c)..*colptr.add(c + 1) {
                        entries.push((*row.add(k as usize) as usize, c));
                    }
                }
            }
            Sparsity {
                rows,
                columns,
                entries,
            }
        }
    }
}

/// Why a module could not be set up.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BaselineError(pub String);

impl fmt::Display for BaselineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BaselineError {}

/// A module's `mass_matrix_and_bias` with its work arrays: `(q, q̇, base, params) ↦ (J nonzeros, f)`.
pub struct Function {
    module: &'static Module,
    dof: usize,
    parameter_count: usize,
    mass_matrix: Sparsity,
    iw: Vec<i64>,
    w: Vec<f64>,
}

impl Function {
    /// The compiled module `name` (a file stem of `generated/casadi/`).
    pub fn new(name: &str) -> Result<Function, BaselineError> {
        let module = MODULES.iter().find(|m| m.name == name).ok_or_else(|| {
            let known: Vec<&str> = MODULES.iter().map(|m| m.name).collect();
            BaselineError(format!(
                "no CasADi C module `{name}` (generated/casadi/ has: {})",
                known.join(", ")
            ))
        })?;
        let (mut n_arg, mut n_res, mut n_iw, mut n_w) = (0i64, 0i64, 0i64, 0i64);
        // SAFETY: CasADi's `_work` writes four integers through the pointers it is given, and its
        // `_sparsity_*` return pointers to static arrays for valid indices (inputs 0..4, outputs 0..2).
        let (q, params, mass_matrix, bias) = unsafe {
            (module.work)(&mut n_arg, &mut n_res, &mut n_iw, &mut n_w);
            (
                Sparsity::decode((module.sparsity_in)(0)),
                Sparsity::decode((module.sparsity_in)(3)),
                Sparsity::decode((module.sparsity_out)(0)),
                Sparsity::decode((module.sparsity_out)(1)),
            )
        };
        let bad = |what: String| Err(BaselineError(format!("generated/casadi/{name}.c: {what}")));
        if n_arg != 4 || n_res != 2 {
            return bad(format!(
                "expected 4 inputs and 2 outputs, found {n_arg} and {n_res}"
            ));
        }
        let dof = q.rows;
        if mass_matrix.rows != dof || mass_matrix.columns != dof || bias.entries.len() != dof {
            return bad(format!(
                "J is {}x{} and f has {} entries for {dof} coordinates",
                mass_matrix.rows,
                mass_matrix.columns,
                bias.entries.len()
            ));
        }
        Ok(Function {
            module,
            dof,
            parameter_count: params.rows * params.columns,
            mass_matrix,
            iw: vec![0; n_iw as usize],
            w: vec![0.0; n_w as usize],
        })
    }

    pub fn name(&self) -> &'static str {
        self.module.name
    }

    /// Number of coordinates `n`.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Number of runtime parameters (0 for a fixed module).
    pub fn parameter_count(&self) -> usize {
        self.parameter_count
    }

    /// The structural nonzeros of `J` that [`Function::call`] writes, in CasADi's order.
    pub fn mass_matrix_sparsity(&self) -> &Sparsity {
        &self.mass_matrix
    }

    /// Evaluates `J` (its structural nonzeros, [`Function::mass_matrix_sparsity`]) and `f` at
    /// `(q, q̇)`, the 15 base inputs (IR order) and the parameters (IR order). No allocation.
    ///
    /// Panics if a slice has the wrong length.
    #[inline]
    pub fn call(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &[f64; 15],
        params: &[f64],
        mass_matrix_nonzeros: &mut [f64],
        bias: &mut [f64],
    ) {
        assert!(
            q.len() == self.dof && qd.len() == self.dof && bias.len() == self.dof,
            "q, q̇, f need {} entries",
            self.dof
        );
        assert_eq!(
            params.len(),
            self.parameter_count,
            "parameter count of {}",
            self.module.name
        );
        assert_eq!(
            mass_matrix_nonzeros.len(),
            self.mass_matrix.entries.len(),
            "nonzeros of J in {}",
            self.module.name
        );
        let arg = [q.as_ptr(), qd.as_ptr(), base.as_ptr(), params.as_ptr()];
        let res = [mass_matrix_nonzeros.as_mut_ptr(), bias.as_mut_ptr()];
        // SAFETY: every pointer covers the length CasADi's sparsity declares (checked above), the
        // work arrays have the sizes its `_work` asked for, and the function keeps no pointer.
        let status = unsafe {
            (self.module.eval)(
                arg.as_ptr(),
                res.as_ptr(),
                self.iw.as_mut_ptr(),
                self.w.as_mut_ptr(),
                0,
            )
        };
        debug_assert_eq!(status, 0, "{} returned {status}", self.module.name);
    }

    /// Writes the nonzeros of `J` from [`Function::call`] into a dense row-major `n·n` slice
    /// (zeros elsewhere).
    pub fn scatter(&self, mass_matrix_nonzeros: &[f64], dense: &mut [f64]) {
        dense.fill(0.0);
        for (&(r, c), &v) in self.mass_matrix.entries.iter().zip(mass_matrix_nonzeros) {
            dense[r * self.dof + c] = v;
        }
    }
}
