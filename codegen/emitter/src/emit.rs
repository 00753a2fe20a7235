//! IR → Rust: one module per IR file, and the crate root (`lib.rs`) with the model registry.
//!
//! Built with `quote!`, formatted with `prettyplease::unparse`. The emitted functions are
//! straight-line `let` temporaries over fixed-size arrays: no allocation, no indexing that can
//! fail, inputs read once (destructured at the top), constants as exact literals, dead ops
//! dropped, sines and cosines by `eomgen_core::trig` (one `sin_cos` wherever both of one
//! value are taken; the same bits in the scalar and the four-state functions), each
//! symmetric pair of `J` computed once and assigned to both entries, structural zeros written
//! as `0.0`, a product used once paired with its sum into a multiply-add (`A::mul_add`, over
//! `eomgen_core::fused::MulAdd`). Each function is emitted once as a generic body and
//! compiled twice: `_portable` (two roundings per multiply-add, the IR's bits) and `_fma`
//! (compiled for FMA and AVX2, one rounding), the public function choosing at run time.
//!
//! Before returning any source, [`emit_module`] evaluates the IR with the interpreter and the
//! emitted statements with [`Plan::eval`] at the IR's CasADi reference points: the interpreter must agree with CasADi to [`REFERENCE_TOLERANCE`] relative to each output's
//! largest entry (it runs CasADi's own operations, with eomgen's `sin` and `cos`; for
//! `forward_dynamics`, a solve with `J`, times `J`'s condition number there), and the statements, portable and fused, within a few times
//! each entry's rounding-error bound ([`crate::rounding`]; a fixed tolerance would refuse an
//! entry that is the near-cancellation of larger terms).

use std::collections::BTreeSet;
use std::fmt;

use proc_macro2::{Ident, Span, TokenStream};
use quote::{ToTokens, format_ident, quote};

use crate::clusters::{
    CLUSTER_STATEMENTS, Clusters, FIXED_SCALAR_CLUSTER_STATEMENTS, operands, temp_of,
};
use crate::interp::check_references;
use crate::ir::{BinaryOp, Function, IrFile, Mode, UnaryOp};
use crate::plan::{Operand, Plan, Stmt};
use crate::rounding::{BOUND_FACTOR, output_bounds, within_bound};

/// Largest disagreement with CasADi's own evaluations, relative to each output's largest entry.
pub const REFERENCE_TOLERANCE: f64 = 1e-13;

/// Arithmetic-op counts of one function.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OpCount {
    pub function: String,
    /// Operations in the emitted code (a fused `sin_cos` counts 2).
    pub emitted: usize,
    /// Fused `sin_cos` calls among them.
    pub fused_sin_cos: usize,
    /// Multiply-add pairs among them (counted 2 each).
    pub fused_mul_add: usize,
    /// Arithmetic ops of the IR as written (dead ones included).
    pub ir: usize,
    /// CasADi's own count (`casadi_op_count`).
    pub casadi: usize,
}

impl fmt::Display for OpCount {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} ops emitted ({} sin_cos fused, {} multiply-adds, counted 2 each), CasADi {}, IR {}",
            self.function,
            self.emitted,
            self.fused_sin_cos,
            self.fused_mul_add,
            self.casadi,
            self.ir
        )
    }
}

/// One emitted module.
#[derive(Debug, Clone)]
pub struct EmittedModule {
    /// `<module>.rs`.
    pub file_name: String,
    pub source: String,
    pub counts: Vec<OpCount>,
}

/// Why no source was emitted.
#[derive(Debug, Clone, PartialEq)]
pub struct EmitError {
    pub module: String,
    pub message: String,
}

impl fmt::Display for EmitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "emitting `{}`: {}", self.module, self.message)
    }
}

impl std::error::Error for EmitError {}

/// The struct implementing `EmittedModel`: `gimbal` → `Gimbal`, `gimbal_fixed` → `GimbalFixed`.
pub fn struct_name(module: &str) -> String {
    let camel: String = module
        .split('_')
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut c = s.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect();
    match camel.as_str() {
        "Params" | "Energies" | "BaseMotion" | "BaseMotionX4" | "F64x4" | "Dynamics"
        | "EmittedModel" | "MulAdd" | "Fused" | "Unfused" | "" => camel + "Model",
        _ => camel,
    }
}

/// An exact f64 literal: the shortest round-trip form, `-` as a separate token.
fn literal(x: f64) -> TokenStream {
    let text = format!("{:?}", x.abs());
    let lit = syn::LitFloat::new(&text, Span::call_site());
    if x.is_sign_negative() {
        quote!(-#lit)
    } else {
        quote!(#lit)
    }
}

/// Identifiers of the input elements of one module's functions.
#[derive(Clone)]
struct Names {
    /// `inputs[i][k]`: identifier of element `k` of input `i` (q, qd, base, params, and the
    /// loads of `load_generalized_force`: empty for a model without load points).
    inputs: [Vec<Ident>; 5],
    /// The argument of the fifth input (`load`; `a` in [`Names::for_derivatives`]).
    fifth: Ident,
    /// The elements of `a`, the fifth input of `derivatives` (empty for a model without).
    accelerations: Vec<Ident>,
    /// The elements of `xi`, the fifth input of `forward_dynamics` (empty for a module without).
    forces: Vec<Ident>,
}

impl Names {
    fn new(ir: &IrFile) -> Names {
        let n = ir.dof();
        let reserved = [
            "p",
            "q",
            "qd",
            "base",
            "mass_matrix",
            "bias",
            "values",
            "self",
            "DOF",
            "PARAMETER_COUNT",
            "MODEL_NAME",
            "MODEL_FILE",
            "MODEL_SHA256",
            "COORDINATES",
            "PARAMETER_NAMES",
            // items in scope in every module: a binding of a unit or tuple struct's name would
            // be a pattern, not a new name
            "Fused",
            "Unfused",
            "F64x4",
            "BaseMotionX4",
            "MulAdd",
            "lanes",
        ];
        let mut taken: BTreeSet<String> = reserved.iter().map(|s| s.to_string()).collect();
        if !ir.load_points.is_empty() {
            // the arguments and items of `load_generalized_force`
            for s in [
                "load",
                "generalized_force",
                "LOAD_POINTS",
                "LOAD_POINT_COUNT",
            ] {
                taken.insert(s.into());
            }
        }
        if ir.derivatives {
            // the arguments of `derivatives` and the locals of its `Dynamics` method
            for s in DERIVATIVE_ARGUMENTS.iter().chain(&["a", "out"]) {
                taken.insert(s.to_string());
            }
        }
        if ir.forward_dynamics {
            // the arguments of `forward_dynamics`
            for s in ["xi", "qdd"] {
                taken.insert(s.to_string());
            }
        }
        taken.insert(struct_name(&ir.module));
        let is_temp = |s: &str| {
            s.len() > 1 && s.starts_with('w') && s[1..].bytes().all(|b| b.is_ascii_digit())
        };
        let mut claim = |candidates: &[String]| -> Ident {
            for c in candidates {
                if !is_temp(c) && syn::parse_str::<Ident>(c).is_ok() && taken.insert(c.clone()) {
                    return Ident::new(c, Span::call_site());
                }
            }
            let base = candidates.last().cloned().unwrap_or_else(|| "v".into());
            let mut k = 1;
            loop {
                let c = format!("{base}_{k}");
                if taken.insert(c.clone()) {
                    return Ident::new(&c, Span::call_site());
                }
                k += 1;
            }
        };
        let q = (0..n).map(|k| claim(&[format!("q{k}")])).collect();
        let qd = (0..n).map(|k| claim(&[format!("qd{k}")])).collect();
        let base = ir
            .base_inputs
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let lower = name.to_ascii_lowercase();
                claim(&[lower.clone(), format!("base_{lower}"), format!("base{k}")])
            })
            .collect();
        let params = ir
            .parameters
            .iter()
            .map(|p| claim(&[p.name.clone(), format!("param_{}", p.name)]))
            .collect();
        let load = (0..6 * ir.load_points.len())
            .map(|k| claim(&[format!("load{k}")]))
            .collect();
        let accelerations = if ir.derivatives {
            (0..n).map(|k| claim(&[format!("a{k}")])).collect()
        } else {
            Vec::new()
        };
        let forces = if ir.forward_dynamics {
            (0..n).map(|k| claim(&[format!("xi{k}")])).collect()
        } else {
            Vec::new()
        };
        Names {
            inputs: [q, qd, base, params, load],
            fifth: Ident::new("load", Span::call_site()),
            accelerations,
            forces,
        }
    }

    /// The names of `derivatives`, whose fifth input is `a`.
    fn for_derivatives(&self) -> Names {
        let mut names = self.clone();
        names.inputs[4] = self.accelerations.clone();
        names.fifth = Ident::new("a", Span::call_site());
        names
    }

    /// The names of `forward_dynamics`, whose fifth input is `xi`.
    fn for_forward_dynamics(&self) -> Names {
        let mut names = self.clone();
        names.inputs[4] = self.forces.clone();
        names.fifth = Ident::new("xi", Span::call_site());
        names
    }
}

/// The output arguments of the emitted `derivatives`, in the IR's output order.
const DERIVATIVE_ARGUMENTS: [&str; 4] = ["df_dq", "df_dqd", "dja_dq", "df_dbase"];

fn temp(i: usize) -> Ident {
    format_ident!("w{}", i)
}

fn operand(names: &Names, o: Operand) -> TokenStream {
    match o {
        Operand::Input { input, index } => {
            let id = &names.inputs[input][index];
            quote!(#id)
        }
        Operand::Const(x) => literal(x),
        Operand::Temp(i) => {
            let id = temp(i);
            quote!(#id)
        }
    }
}

/// `eomgen_core::trig::NAME(operand)`: the sine and cosine of the emitted code, the same
/// bits for one `f64` and in each lane of an `F64x4` (`core/src/trig.rs`).
fn trig(names: &Names, a: Operand, name: &str) -> TokenStream {
    let f = Ident::new(name, Span::call_site());
    let x = operand(names, a);
    quote!(eomgen_core::trig::#f(#x))
}

/// A method call on an operand: `w3.sqrt()`, or `f64::sqrt(0.5)` on a literal.
fn method(names: &Names, a: Operand, name: &str, extra: Option<TokenStream>) -> TokenStream {
    let m = Ident::new(name, Span::call_site());
    let a_tokens = operand(names, a);
    match (a, extra) {
        (Operand::Const(_), None) => quote!(f64::#m(#a_tokens)),
        (Operand::Const(_), Some(b)) => quote!(f64::#m(#a_tokens, #b)),
        (_, None) => quote!(#a_tokens.#m()),
        (_, Some(b)) => quote!(#a_tokens.#m(#b)),
    }
}

/// One statement of a body. With `lanes` (the four-state `_x4` functions) the operands are
/// [`F64x4`](eomgen_core::lanes::F64x4) or `f64` (values of the parameters and literals
/// alone): the arithmetic operators and methods take either, and the multiply-adds and `powf`,
/// which take lanes, have their operands splatted (`F64x4::from`).
fn statement(names: &Names, s: &Stmt, lanes: bool) -> TokenStream {
    let splat = |t: TokenStream| if lanes { quote!(F64x4::from(#t)) } else { t };
    match *s {
        Stmt::Unary { dst, op, a } => {
            let d = temp(dst);
            let x = operand(names, a);
            let e = match op {
                UnaryOp::Neg => quote!(-#x),
                UnaryOp::Sq => quote!(#x * #x),
                UnaryOp::Twice => quote!(2.0 * #x),
                UnaryOp::Inv => quote!(1.0 / #x),
                UnaryOp::Sqrt => method(names, a, "sqrt", None),
                UnaryOp::Sin => trig(names, a, "sin"),
                UnaryOp::Cos => trig(names, a, "cos"),
                UnaryOp::Tan => method(names, a, "tan", None),
                UnaryOp::Abs => method(names, a, "abs", None),
            };
            quote!(let #d = #e;)
        }
        Stmt::Binary { dst, op, a, b } => {
            let d = temp(dst);
            let (x, y) = (operand(names, a), operand(names, b));
            let e = match op {
                BinaryOp::Add => quote!(#x + #y),
                BinaryOp::Sub => quote!(#x - #y),
                BinaryOp::Mul => quote!(#x * #y),
                BinaryOp::Div => quote!(#x / #y),
                BinaryOp::Pow if lanes => {
                    let (x, y) = (splat(x), splat(y));
                    quote!(#x.powf(#y))
                }
                BinaryOp::Pow => method(names, a, "powf", Some(y)),
            };
            quote!(let #d = #e;)
        }
        Stmt::SinCos { sin, cos, a } => {
            let (s, c) = (temp(sin), temp(cos));
            let e = trig(names, a, "sin_cos");
            quote!(let (#s, #c) = #e;)
        }
        Stmt::MulAdd { dst, kind, a, b, c } => {
            let d = temp(dst);
            let h = Ident::new(kind.helper(), Span::call_site());
            let (x, y, z) = (operand(names, a), operand(names, b), operand(names, c));
            if lanes {
                let (x, y, z) = (splat(x), splat(y), splat(z));
                quote!(let #d = F64x4::#h::<A>(#x, #y, #z);)
            } else {
                quote!(let #d = A::#h(#x, #y, #z);)
            }
        }
    }
}

/// One emitted function in its variants: `name` dispatches at run time to `name_fma` (compiled
/// for FMA and AVX2, one rounding per multiply-add) where the CPU has them
/// (`eomgen_core::fused::fma_enabled`), else to `name_portable` (two roundings, the IR's bits
/// on every machine); both call the one generic body `name_with::<A: MulAdd>`, inlined. With
/// `avx512` also `name_avx512`, the fused body compiled for AVX-512F and VL as well (32 vector
/// registers, the same operations and bits), run where `eomgen_core::fused::avx512_enabled`.
fn variants(
    doc_text: &str,
    name: &str,
    avx512: bool,
    params: &TokenStream,
    args: &TokenStream,
    ret: &TokenStream,
    body: &TokenStream,
) -> TokenStream {
    let ident = Ident::new(name, Span::call_site());
    let portable = format_ident!("{name}_portable");
    let fma = format_ident!("{name}_fma");
    let wide = format_ident!("{name}_avx512");
    let with = format_ident!("{name}_with");
    let d = if avx512 {
        doc(&format!(
            "{doc_text} Runs [`{name}_avx512`] where the CPU has AVX-512F and VL besides FMA and AVX2, [`{name}_fma`] where it has FMA and AVX2, else [`{name}_portable`] (`eomgen_core::fused`; the environment variable `EOMGEN_PORTABLE` forces the last, `EOMGEN_NO_AVX512` the second)."
        ))
    } else {
        doc(&format!(
            "{doc_text} Runs [`{name}_fma`] where the CPU has FMA and AVX2, else [`{name}_portable`] (`eomgen_core::fused`; the environment variable `EOMGEN_PORTABLE` forces the latter)."
        ))
    };
    let portable_doc = doc(&format!(
        "[`{name}`] with each multiply-add rounded twice (product, then sum): the IR's value, the same bits on every machine and build."
    ));
    let fma_doc = doc(&format!(
        "[`{name}`] with each multiply-add rounded once, compiled for FMA and AVX2."
    ));
    let dispatch = if avx512 {
        quote! {
            #[cfg(target_arch = "x86_64")]
            match eomgen_core::fused::variant() {
                // SAFETY: `variant` chooses `FusedAvx512` only when the CPU has AVX-512F, VL,
                // FMA and AVX2, and `Fused` only when it has FMA and AVX2.
                eomgen_core::fused::Variant::FusedAvx512 => return unsafe { #wide(#args) },
                eomgen_core::fused::Variant::Fused => return unsafe { #fma(#args) },
                eomgen_core::fused::Variant::Portable => {}
            }
        }
    } else {
        quote! {
            #[cfg(target_arch = "x86_64")]
            if eomgen_core::fused::fma_enabled() {
                // SAFETY: `fma_enabled` is true only when the CPU has FMA and AVX2.
                return unsafe { #fma(#args) };
            }
        }
    };
    let wide_item = if avx512 {
        let wide_doc = doc(&format!(
            "[`{name}_fma`] compiled for AVX-512F and VL as well: 32 vector registers for its live values, the sines of eight inputs in one call, the same operations and bits."
        ));
        avx512_item(wide_doc, &wide, &with, params, args, ret)
    } else {
        TokenStream::new()
    };
    quote! {
        #d
        #[inline]
        pub fn #ident(#params) #ret {
            #dispatch
            #portable(#args)
        }

        #portable_doc
        pub fn #portable(#params) #ret {
            #with::<Unfused>(#args)
        }

        #fma_doc
        ///
        /// # Safety
        /// The CPU must have FMA and AVX2 (`eomgen_core::fused::cpu_has_fma`).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        pub unsafe fn #fma(#params) #ret {
            #with::<Fused>(#args)
        }

        #wide_item

        #[inline(always)]
        fn #with<A: MulAdd>(#params) #ret #body
    }
}

/// `let [q0, _, q2] = *q;` and the like: each input element that `used` flags read once.
fn input_reads(ir: &IrFile, names: &Names, used_inputs: &[Vec<bool>]) -> TokenStream {
    let pattern = |input: usize, range: std::ops::Range<usize>| -> Vec<TokenStream> {
        range
            .map(|k| {
                if used_inputs[input][k] {
                    let id = &names.inputs[input][k];
                    quote!(#id)
                } else {
                    quote!(_)
                }
            })
            .collect()
    };
    let mut out = TokenStream::new();
    let n = ir.dof();
    for (input, arg) in [(0usize, quote!(q)), (1, quote!(qd))] {
        if used_inputs[input].iter().any(|&u| u) {
            let elems = pattern(input, 0..n);
            out.extend(quote!(let [#(#elems),*] = *#arg;));
        } else {
            out.extend(quote!(let _ = #arg;));
        }
    }
    let fields = [
        "angles",
        "rates",
        "accelerations",
        "velocity",
        "acceleration",
    ];
    let mut any_base = false;
    for (k, &used) in used_inputs[2].iter().enumerate() {
        if used {
            any_base = true;
            let field = Ident::new(fields[k / 3], Span::call_site());
            let element = proc_macro2::Literal::usize_unsuffixed(k % 3);
            let id = &names.inputs[2][k];
            out.extend(quote!(let #id = base.#field[#element];));
        }
    }
    if !any_base {
        out.extend(quote!(let _ = base;));
    }
    if let Some(used) = used_inputs.get(4) {
        let fifth = &names.fifth;
        if used.iter().any(|&u| u) {
            let elems = pattern(4, 0..used.len());
            out.extend(quote!(let [#(#elems),*] = *#fifth;));
        } else {
            out.extend(quote!(let _ = #fifth;));
        }
    }
    if ir.mode == Mode::Parametric {
        let used: Vec<TokenStream> = ir
            .parameters
            .iter()
            .enumerate()
            .filter(|&(k, _)| used_inputs[3][k])
            .map(|(k, p)| {
                let field = Ident::new(&p.name, Span::call_site());
                let id = &names.inputs[3][k];
                if *id == field {
                    quote!(#field)
                } else {
                    quote!(#field: #id)
                }
            })
            .collect();
        if used.is_empty() {
            out.extend(quote!(let _ = p;));
        } else {
            out.extend(quote!(let Params { #(#used,)* .. } = *p;));
        }
    }
    out
}

fn body(ir: &IrFile, names: &Names, plan: &Plan, lanes: bool) -> TokenStream {
    let reads = input_reads(ir, names, &plan.used_inputs);
    if lanes {
        let stmts = plan.stmts.iter().map(|s| statement(names, s, true));
        return quote!(#reads #(#stmts)*);
    }
    let (groups, rest) = input_sin_cos_groups(plan);
    let calls = sin_cos_calls(names, &groups);
    let stmts = rest.iter().map(|s| statement(names, s, false));
    quote!(#reads #calls #(#stmts)*)
}

/// The calls of `A::sin_cos_x8` (two groups of four) and `A::sin_cos_x4` (a lone last group)
/// of [`input_sin_cos_groups`].
fn sin_cos_calls(names: &Names, groups: &[Vec<InputSinCos>]) -> TokenStream {
    // two groups of four to a call of eight, a lone last group of four on its own
    let calls = groups.chunks(2).map(|pair| {
        let lanes: Vec<Option<InputSinCos>> = pair
            .iter()
            .flat_map(|group| (0..LANES).map(|k| group.get(k).copied()))
            .collect();
        let args = lanes
            .iter()
            .map(|lane| lane.map_or(quote!(0.0), |(a, ..)| operand(names, a)));
        let ident = |t: Option<usize>| t.map_or(quote!(_), |t| temp(t).to_token_stream());
        let sins = lanes.iter().map(|lane| ident(lane.map(|(_, sin, _)| sin)));
        let coss = lanes.iter().map(|lane| ident(lane.map(|(.., cos)| cos)));
        let call = if pair.len() == 2 {
            quote!(A::sin_cos_x8)
        } else {
            quote!(A::sin_cos_x4)
        };
        // SAFETY: the generic body runs with `Fused` only inside the `_fma` variant, compiled
        // for AVX2 and called where the CPU has it, and with `FusedAvx512` only inside the
        // `_avx512` variant (`MulAdd::sin_cos_x4`, `MulAdd::sin_cos_x8`)
        quote!(let ([#(#sins),*], [#(#coss),*]) = unsafe { #call([#(#args),*]) };)
    });
    quote!(#(#calls)*)
}

/// Marks in `used` (shaped as [`Plan::used_inputs`]) the inputs that `operands` read.
fn mark_inputs(used: &mut [Vec<bool>], operands: impl IntoIterator<Item = Operand>) {
    for o in operands {
        if let Operand::Input { input, index } = o {
            used[input][index] = true;
        }
    }
}

/// `J + f` in clusters of outputs ([`crate::clusters`]), scalar or with `lanes` the four-state
/// body: the body of `mass_matrix_and_bias_with` (or `_x4_with`: a local array of the shared
/// values, then one call per function) and the functions themselves,
/// `mass_matrix_and_bias_shared` and one `mass_matrix_and_bias_cluster_K` per cluster (`_x4_`
/// in their names for lanes), all inlined into each variant.
fn clustered_mass_matrix_and_bias(
    ir: &IrFile,
    names: &Names,
    plan: &Plan,
    mb: &Function,
    (j, f): (usize, usize),
    (p_arg, p_names): (&TokenStream, &TokenStream),
    lanes: bool,
) -> (TokenStream, TokenStream) {
    let n = ir.dof();
    let temps = mb.ops.len();
    // the four-state body has no grouped sines: each `sin_cos` is four lanes already (pairs of
    // them in one call of `A::sin_cos_x8` measured no faster: benches/README.md)
    let (groups, rest) = if lanes {
        (Vec::new(), plan.stmts.clone())
    } else {
        input_sin_cos_groups(plan)
    };
    let prefix = if lanes {
        "mass_matrix_and_bias_x4"
    } else {
        "mass_matrix_and_bias"
    };
    let (scalar, base_type) = if lanes {
        (quote!(F64x4), quote!(BaseMotionX4))
    } else {
        (quote!(f64), quote!(BaseMotion))
    };
    // lanes: a value of the parameters and literals alone is an `f64`, splatted where it is
    // stored into the shared array or the outputs (the same bits in every lane)
    let lane = |v: TokenStream| if lanes { quote!(F64x4::from(#v)) } else { v };
    let given: Vec<usize> = groups
        .iter()
        .flatten()
        .flat_map(|&(_, s, c)| [s, c])
        .collect();
    let (jd, fd) = (dense_operands(mb, plan, j), dense_operands(mb, plan, f));
    // the entries of column c: (r, c) and (c, r) for r ≤ c
    let in_column = |c: usize| (0..=c).flat_map(move |r| [(r, c), (c, r)]);
    let column_entries: Vec<Vec<usize>> = (0..n)
        .map(|c| {
            in_column(c)
                .filter_map(|(r, k)| temp_of(jd[r * n + k]))
                .collect()
        })
        .collect();
    let bias: Vec<usize> = fd.iter().copied().filter_map(temp_of).collect();
    // a fixed module's scalar body (chain_24_fixed) in larger clusters than the rest
    let statements = if ir.mode == Mode::Fixed && !lanes {
        FIXED_SCALAR_CLUSTER_STATEMENTS
    } else {
        CLUSTER_STATEMENTS
    };
    let clusters = Clusters::of(&rest, n, &column_entries, &bias, temps, statements);
    let slots = clusters.slots(&rest, &given, &column_entries, &bias, temps);
    let mut slot = vec![None; temps];
    for (k, &t) in slots.iter().enumerate() {
        slot[t] = Some(k);
    }
    let k_lit = proc_macro2::Literal::usize_unsuffixed(slots.len());
    let unused = || -> Vec<Vec<bool>> {
        plan.used_inputs
            .iter()
            .map(|u| vec![false; u.len()])
            .collect()
    };
    let ins = quote!(#p_arg q: &[#scalar; DOF], qd: &[#scalar; DOF], base: &#base_type,);
    let mut items = TokenStream::new();
    // the first function: the grouped sines and cosines, the shared statements, the slots
    let mut used = unused();
    mark_inputs(&mut used, groups.iter().flatten().map(|&(a, ..)| a));
    mark_inputs(
        &mut used,
        clusters.shared.iter().flat_map(|&i| operands(&rest[i])),
    );
    let reads = input_reads(ir, names, &used);
    let calls = sin_cos_calls(names, &groups);
    let stmts = clusters
        .shared
        .iter()
        .map(|&i| statement(names, &rest[i], lanes));
    let stores = slots.iter().enumerate().map(|(k, &t)| {
        let (k, w) = (proc_macro2::Literal::usize_unsuffixed(k), temp(t));
        let w = lane(quote!(#w));
        quote!(shared[#k] = #w;)
    });
    let shared_name = format_ident!("{prefix}_shared");
    let d = doc(&format!(
        "[`{prefix}`]: the values that two of its clusters read, into `shared`."
    ));
    items.extend(quote! {
        #d
        #[inline(always)]
        fn #shared_name<A: MulAdd>(#ins shared: &mut [#scalar; #k_lit]) {
            #reads #calls #(#stmts)* #(#stores)*
        }
    });
    let mut calls = Vec::new();
    for (k, (own, columns)) in clusters.own.iter().zip(&clusters.columns).enumerate() {
        let name = format_ident!("{prefix}_cluster_{k}");
        let is_f = columns.is_empty();
        let writes: Vec<(TokenStream, Operand)> = if is_f {
            (0..n)
                .map(|r| {
                    let r_lit = proc_macro2::Literal::usize_unsuffixed(r);
                    (quote!(bias[#r_lit]), fd[r])
                })
                .collect()
        } else {
            columns
                .clone()
                .flat_map(in_column)
                .collect::<BTreeSet<_>>()
                .into_iter()
                .map(|(r, c)| {
                    let (r_lit, c_lit) = (
                        proc_macro2::Literal::usize_unsuffixed(r),
                        proc_macro2::Literal::usize_unsuffixed(c),
                    );
                    (quote!(mass_matrix[#r_lit][#c_lit]), jd[r * n + c])
                })
                .collect()
        };
        let mut used = unused();
        mark_inputs(&mut used, own.iter().flat_map(|&i| operands(&rest[i])));
        mark_inputs(&mut used, writes.iter().map(|(_, o)| *o));
        let reads = input_reads(ir, names, &used);
        let mut from_shared = BTreeSet::new();
        let read_temps = own
            .iter()
            .flat_map(|&i| operands(&rest[i]))
            .chain(writes.iter().map(|(_, o)| *o));
        for t in read_temps.filter_map(temp_of) {
            if let Some(k) = slot[t] {
                from_shared.insert((k, t));
            }
        }
        let loads = from_shared.iter().map(|&(k, t)| {
            let (k, w) = (proc_macro2::Literal::usize_unsuffixed(k), temp(t));
            quote!(let #w = shared[#k];)
        });
        let unread = from_shared.is_empty().then(|| quote!(let _ = shared;));
        let stmts = own.iter().map(|&i| statement(names, &rest[i], lanes));
        let stores = writes.iter().map(|(place, o)| {
            let v = lane(operand(names, *o));
            quote!(#place = #v;)
        });
        let (out_param, out_arg, what) = if is_f {
            (
                quote!(bias: &mut [#scalar; DOF]),
                quote!(bias),
                "`f`".to_string(),
            )
        } else {
            let what = format!(
                "columns {}..{} of `J` and their mirrors",
                columns.start, columns.end
            );
            (
                quote!(mass_matrix: &mut [[#scalar; DOF]; DOF]),
                quote!(mass_matrix),
                what,
            )
        };
        let d = doc(&format!("[`{prefix}`], cluster {k}: {what}."));
        items.extend(quote! {
            #d
            #[inline(always)]
            fn #name<A: MulAdd>(#ins shared: &[#scalar; #k_lit], #out_param) {
                #reads #unread #(#loads)* #(#stmts)* #(#stores)*
            }
        });
        calls.push(quote!(#name::<A>(#p_names q, qd, base, &shared, #out_arg);));
    }
    let zero = lane(quote!(0.0f64));
    let body = quote!({
        let mut shared = [#zero; #k_lit];
        #shared_name::<A>(#p_names q, qd, base, &mut shared);
        #(#calls)*
    });
    (body, items)
}

/// Lanes of one `MulAdd::sin_cos_x4` call (`eomgen_core::trig::sin_cos_x4`).
const LANES: usize = 4;

/// One `sin_cos` of an input: its argument, the sine's and the cosine's temporaries.
type InputSinCos = (Operand, usize, usize);

/// The scalar body's `sin_cos` of inputs (a coordinate, a base angle), in groups of four for
/// `A::sin_cos_x4` (`trig::sin_cos_x4`; the fused variant's in AVX2 instructions) at the top of
/// the body (the last group padded with `0.0`; a lone one left a scalar call), and two groups
/// to a call of `A::sin_cos_x8` (the same bits; the AVX-512 variant's one 512-bit vector): each
/// lane is the bits of the scalar `sin_cos` (`core/src/trig.rs`), at about the cost of one call.
/// Returns the groups and the statements left, in order.
fn input_sin_cos_groups(plan: &Plan) -> (Vec<Vec<InputSinCos>>, Vec<Stmt>) {
    let of_input = |s: &Stmt| match *s {
        Stmt::SinCos {
            sin,
            cos,
            a: a @ Operand::Input { .. },
        } => Some((a, sin, cos)),
        _ => None,
    };
    let count = plan.stmts.iter().filter_map(of_input).count();
    // a lone last one stays where it is, a scalar call
    let mut room = count - usize::from(count % LANES == 1);
    let mut grouped: Vec<InputSinCos> = Vec::new();
    let mut rest: Vec<Stmt> = Vec::new();
    for s in &plan.stmts {
        match of_input(s) {
            Some(g) if room > 0 => {
                grouped.push(g);
                room -= 1;
            }
            _ => rest.push(*s),
        }
    }
    (grouped.chunks(LANES).map(<[_]>::to_vec).collect(), rest)
}

/// Dense operands of output `o`: the operand of each listed entry (and of its mirror), `0.0`
/// for every structural zero.
fn dense_operands(f: &Function, plan: &Plan, o: usize) -> Vec<Operand> {
    let spec = &f.outputs[o];
    let mut entries = vec![Operand::Const(0.0); spec.len().max(1)];
    for (k, &e) in plan.outputs[o].iter().enumerate() {
        let (at, mirror) = spec.positions(k);
        entries[at] = e;
        if let Some(m) = mirror {
            entries[m] = e;
        }
    }
    entries
}

/// [`dense_operands`] as the emitted expressions.
fn dense_entries(f: &Function, plan: &Plan, names: &Names, o: usize) -> Vec<TokenStream> {
    let operands = dense_operands(f, plan, o);
    operands.into_iter().map(|e| operand(names, e)).collect()
}

/// Checks the interpreter (the IR as written) and the plan (what is emitted) against CasADi.
fn check_against_casadi(ir: &IrFile, plans: &[Plan]) -> Result<(), String> {
    let check = check_references(ir);
    if check.worst_relative > REFERENCE_TOLERANCE {
        return Err(format!(
            "the IR interpreter disagrees with CasADi's reference evaluation: relative {:e} > {REFERENCE_TOLERANCE:e} at {:?} (function, reference, output, entry, interpreter, CasADi)",
            check.worst_relative, check.worst_at
        ));
    }
    for (f, plan) in ir.functions.iter().zip(plans) {
        let mut work = vec![0.0; f.ops.len()];
        let mut bound_work = vec![0.0; f.ops.len()];
        let mut outs = vec![Vec::new(); f.outputs.len()];
        let mut bounds = vec![Vec::new(); f.outputs.len()];
        for (r, reference) in f.reference.iter().enumerate() {
            let inputs: Vec<&[f64]> = reference.inputs.iter().map(Vec::as_slice).collect();
            for fused in [false, true] {
                plan.eval(f, &inputs, false, &mut work, &mut outs);
                output_bounds(plan, f, &inputs, &work, &mut bound_work, &mut bounds);
                if fused {
                    plan.eval(f, &inputs, true, &mut work, &mut outs);
                }
                let entries = f
                    .outputs
                    .iter()
                    .zip(&outs)
                    .zip(&bounds)
                    .zip(&reference.outputs);
                for (((spec, got), bound), want) in entries {
                    for (k, ((&a, &e), &b)) in got.iter().zip(bound).zip(want).enumerate() {
                        if !within_bound(a, b, e) {
                            let variant = if fused { "fused" } else { "portable" };
                            return Err(format!(
                                "the emitted statements ({variant}) disagree with CasADi: function `{}`, reference {r}, output `{}`, entry {k}: {a:e} vs {b:e}, beyond {BOUND_FACTOR} times its rounding-error bound {e:e}",
                                f.name, spec.name
                            ));
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// The Rust module of one IR file, checked against the IR's CasADi references first.
pub fn emit_module(ir: &IrFile) -> Result<EmittedModule, EmitError> {
    let err = |message: String| EmitError {
        module: ir.module.clone(),
        message,
    };
    let plans: Vec<Plan> = ir.functions.iter().map(Plan::new).collect();
    check_against_casadi(ir, &plans).map_err(err)?;
    let counts: Vec<OpCount> = ir
        .functions
        .iter()
        .zip(&plans)
        .map(|(f, p)| OpCount {
            function: f.name.clone(),
            emitted: p.op_count(),
            fused_sin_cos: p.fused_sin_cos(),
            fused_mul_add: p.fused_mul_add(),
            ir: f.ir_op_count(),
            casadi: f.casadi_op_count,
        })
        .collect();
    for c in &counts {
        if c.emitted > c.casadi {
            return Err(err(format!("{c}: more operations than CasADi's algorithm")));
        }
    }
    let tokens = module_tokens(ir, &plans, &counts);
    let file: syn::File =
        syn::parse2(tokens).map_err(|e| err(format!("emitted tokens do not parse: {e}")))?;
    let header = format!(
        "// @generated by `eomgen generate {}`. Do not edit.\n",
        ir.model_file
    );
    Ok(EmittedModule {
        file_name: format!("{}.rs", ir.module),
        source: header + &prettyplease::unparse(&file),
        counts,
    })
}

/// Operations of `mass_matrix_and_bias` up to which the four-state function is emitted in every
/// variant. In one piece the four-lane form spilled on the long chains and ran slower than four
/// scalar calls with AVX2 on chain_16 and chain_24 (6575-13 250 operations), hence a limit of
/// 5000 until the sixteenth session; in clusters ("`J + f` in clusters" in docs/ir.md) it takes
/// 0.27-0.36 of the time of four AVX2 scalar calls on chain_16 and chain_24, parametric and
/// fixed, and 0.29-0.39 of four AVX-512 ones (benches/README.md, "Four states in clusters on the
/// long chains"). Every shipped module is below this limit; above it nothing is measured.
pub const FOUR_STATE_OP_LIMIT: usize = 14_000;

/// Operations of `mass_matrix_and_bias` up to which a parametric module's scalar function and
/// every module's four-state function get the `_avx512` variant (a fixed module's scalar
/// function always does). The four-state lanes of chain_24 and chain_24_fixed in clusters took
/// 0.41-0.53 of the time of four scalar calls in the AVX-512 variant and 0.29-0.39 in the AVX2
/// one (scratch harness; benches/README.md, "Four states in clusters on the long chains").
/// Measured against the AVX2 variant (benches/README.md, "A third variant
/// for AVX-512" and "AVX-512 `J + f` on the long chains too"): 0.92-0.96 of its time on the
/// gimbal, chain_4, chain_8 and the UR5, 0.94-0.99 on chain_16 (since the eight-lane sines); on
/// chain_24 (12 235-13 250 operations) in one piece 0.94-1.04, a wash, and in clusters 1.01-1.03
/// for the parametric module, not worth the compile time, while chain_24_fixed's clusters with
/// it took 0.93-0.98 of its AVX2 one-piece time (benches/README.md, "Four-state clusters, and
/// chain_24_fixed in clusters with AVX-512").
pub const AVX512_PARAMETRIC_OP_LIMIT: usize = 8000;

/// Operations of a fixed module's `mass_matrix_and_bias` above which its four-state body is
/// emitted in clusters: chain_8_fixed 0.87-0.92 of its one-piece time, chain_16_fixed 0.72,
/// while gimbal_fixed (517) took 1.00-1.01 and chain_4_fixed (965) 0.97-1.13 (benches/README.md,
/// "Four states in clusters on the long chains"). A parametric module's bodies are always in
/// clusters.
pub const FIXED_FOUR_STATE_CLUSTER_OPS: usize = 2000;

/// Operations of a fixed module's `mass_matrix_and_bias` above which its scalar body is emitted
/// in clusters (of `clusters::FIXED_SCALAR_CLUSTER_STATEMENTS`): chain_24_fixed alone, whose
/// clusters with its AVX-512 variant took 0.93-0.98 of its AVX2 one-piece time; below it the
/// fixed modules gained nothing, 1.00-1.03 (benches/README.md, "Four-state clusters, and
/// chain_24_fixed in clusters with AVX-512").
pub const FIXED_SCALAR_CLUSTER_OPS: usize = 8000;

/// The operations of `mass_matrix_and_bias`.
fn mass_matrix_and_bias_ops(counts: &[OpCount]) -> usize {
    counts
        .iter()
        .find(|c| c.function == "mass_matrix_and_bias")
        .map_or(0, |c| c.emitted)
}

/// Operations of a parametric module's `mass_matrix_and_bias` up to which its four-state
/// function gets the `_avx512` variant. Its AVX2 lanes against its AVX-512 ones, the bench's
/// interleaved runs (benches/README.md, "The four-state functions' AVX2 and AVX-512 lanes"):
/// the AVX-512 lanes took 0.94 of the AVX2 time on the gimbal (581 operations) and 0.94-0.97 on
/// the UR5 (813), but 1.06-1.12 on chain_4 (1080), 1.46-1.55 on chain_8 (2746) and 1.22-1.23 on
/// chain_16 (7230), while the fixed modules' AVX-512 lanes held up to chain_8_fixed (2451:
/// 0.94-0.95) and broke even on chain_16_fixed (6575: 1.01-1.02). The fixed modules'
/// four-state functions follow [`AVX512_PARAMETRIC_OP_LIMIT`].
pub const AVX512_PARAMETRIC_FOUR_STATE_OP_LIMIT: usize = 1000;

/// Whether `mass_matrix_and_bias` gets the `_avx512` variant: a fixed module's scalar function
/// always; a parametric module's scalar function and a fixed module's four-state function up
/// to [`AVX512_PARAMETRIC_OP_LIMIT`]; a parametric module's four-state function up to
/// [`AVX512_PARAMETRIC_FOUR_STATE_OP_LIMIT`]. `forward_dynamics`, one deep recursion, gets it
/// on every module (0.90-0.93 on chain_16 and chain_24, 0.98-1.01 on the gimbal and
/// pendulum_t3).
fn avx512_variant(counts: &[OpCount], parametric: bool, lanes: bool) -> bool {
    let limit = match (parametric, lanes) {
        (false, false) => return true,
        (true, true) => AVX512_PARAMETRIC_FOUR_STATE_OP_LIMIT,
        _ => AVX512_PARAMETRIC_OP_LIMIT,
    };
    mass_matrix_and_bias_ops(counts) <= limit
}

/// Whether a module gets the four-state function, in every variant ([`FOUR_STATE_OP_LIMIT`]);
/// without it, `EmittedModel`'s default makes four scalar calls.
fn has_four_state(counts: &[OpCount]) -> bool {
    mass_matrix_and_bias_ops(counts) <= FOUR_STATE_OP_LIMIT
}

/// The `_avx512` item of a function: `wide` runs its generic body `with` compiled for AVX-512F
/// and VL, FMA and AVX2, under `wide_doc` and the safety contract (`ret` its return type, empty
/// for none).
fn avx512_item(
    wide_doc: TokenStream,
    wide: &Ident,
    with: &Ident,
    params: &TokenStream,
    args: &TokenStream,
    ret: &TokenStream,
) -> TokenStream {
    quote! {
        #wide_doc
        ///
        /// # Safety
        /// The CPU must have AVX-512F, AVX-512VL, FMA and AVX2 (`eomgen_core::fused::cpu_has_avx512`).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma,avx512f,avx512vl")]
        pub unsafe fn #wide(#params) #ret {
            #with::<FusedAvx512>(#args)
        }
    }
}

fn doc(text: &str) -> TokenStream {
    let text = format!(" {text}");
    quote!(#[doc = #text])
}

fn module_tokens(ir: &IrFile, plans: &[Plan], counts: &[OpCount]) -> TokenStream {
    let names = Names::new(ir);
    let n = ir.dof();
    let parametric = ir.mode == Mode::Parametric;
    let mode = if parametric {
        "parametric: the model's parameters are runtime inputs"
    } else {
        "fixed: every parameter baked to its default"
    };
    let module_doc = [
        format!("Equations of motion of `{}` ({mode}), emitted from the IR `generated/ir/{}.json`.", ir.model, ir.module),
        String::new(),
        "`J(q) q̈ = Ξ + f(q, q̇, base)`, (2.54): [`mass_matrix_and_bias`] and [`energies`], straight-line".into(),
        format!("code without allocation; [`{}`] implements [`EmittedModel`] (`eomgen_core::Emitted` makes it a `Dynamics`).", struct_name(&ir.module)),
    ]
    .into_iter()
    .chain(ir.derivatives.then(|| {
        "[`derivatives`]: their exact first derivatives (the model's file says `derivatives = true`).".to_string()
    }))
    .chain(ir.forward_dynamics.then(|| {
        "[`forward_dynamics`]: `q̈` from `Ξ` directly, by the articulated-body algorithm (fewer operations than `J` + `f` and an `L D Lᵀ` solve).".to_string()
    }))
    .chain([
        String::new(),
        format!(
            "Derivation: {}, deriver {}, CasADi {}. Arithmetic operations (a fused `sin_cos` or multiply-add counts 2):",
            ir.strategy, ir.generator.deriver, ir.generator.casadi
        ),
    ])
    .chain(counts.iter().map(|c| {
        format!("- `{}`: {} (CasADi: {}), of which {} in {} multiply-adds", c.function, c.emitted, c.casadi, 2 * c.fused_mul_add, c.fused_mul_add)
    }))
    .chain((!has_four_state(counts)).then(|| {
        [String::new(), format!("No four-state function: above {FOUR_STATE_OP_LIMIT} operations, where no four-state body has been measured; the `EmittedModel` default makes four scalar calls (docs/ir.md, \"Four states per call\").")]
    }).into_iter().flatten())
    .map(|line| {
        let line = if line.is_empty() { line } else { format!(" {line}") };
        quote!(#![doc = #line])
    });

    let model_name = &ir.model;
    let model_file = &ir.model_file;
    let model_sha = &ir.model_sha256;
    let coordinates = &ir.coordinates;
    let parameter_names: Vec<&String> = ir.parameters.iter().map(|p| &p.name).collect();
    let p_count = proc_macro2::Literal::usize_unsuffixed(parameter_names.len());
    let n_lit = proc_macro2::Literal::usize_unsuffixed(n);
    let struct_ident = Ident::new(&struct_name(&ir.module), Span::call_site());

    let (params_items, p_arg, p_pass, struct_def) = if parametric {
        let fields: Vec<Ident> = ir
            .parameters
            .iter()
            .map(|p| Ident::new(&p.name, Span::call_site()))
            .collect();
        let bindings = &names.inputs[3];
        let inits = fields
            .iter()
            .zip(bindings)
            .map(|(f, b)| if f == b { quote!(#f) } else { quote!(#f: #b) });
        let field_docs = ir
            .parameters
            .iter()
            .map(|p| doc(&format!("Default: `{:?}`.", p.default)));
        let defaults = ir.parameters.iter().map(|p| literal(p.default));
        let struct_doc = doc(&format!(
            "The parameters of `{}` (the model file's `[parameters]`), in IR order.",
            ir.model
        ));
        let items = quote! {
            #struct_doc
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Params {
                #(#field_docs pub #fields: f64,)*
            }
            impl Default for Params {
                /// The model file's values.
                fn default() -> Params {
                    Params { #(#fields: #defaults,)* }
                }
            }
            impl Params {
                /// From values in the order of [`PARAMETER_NAMES`].
                pub fn from_values(values: &[f64; PARAMETER_COUNT]) -> Params {
                    let [#(#bindings),*] = *values;
                    Params { #(#inits,)* }
                }
                /// The values in the order of [`PARAMETER_NAMES`].
                pub fn to_values(&self) -> [f64; PARAMETER_COUNT] {
                    [#(self.#fields),*]
                }
            }
        };
        let struct_def = quote! {
            /// The model with its parameters, evaluated by the emitted code ([`EmittedModel`]).
            #[derive(Clone, Copy, Debug, Default, PartialEq)]
            pub struct #struct_ident {
                pub params: Params,
            }
        };
        (
            items,
            quote!(p: &Params,),
            quote!(&self.params,),
            struct_def,
        )
    } else {
        let struct_def = quote! {
            /// The model with every parameter at its default, evaluated by the emitted code ([`EmittedModel`]).
            #[derive(Clone, Copy, Debug, Default, PartialEq)]
            pub struct #struct_ident;
        };
        (
            TokenStream::new(),
            TokenStream::new(),
            TokenStream::new(),
            struct_def,
        )
    };

    let mb = ir.mass_matrix_and_bias();
    let en = ir.energies();
    // `J + f` in clusters (docs/ir.md, "`J + f` in clusters"): a parametric module's, scalar and
    // four-state; a fixed module's four-state body above `FIXED_FOUR_STATE_CLUSTER_OPS`, its
    // scalar one above `FIXED_SCALAR_CLUSTER_OPS` (chain_24_fixed); else in one piece
    let ops = mass_matrix_and_bias_ops(counts);
    let mb_body_x4 = (!parametric && ops <= FIXED_FOUR_STATE_CLUSTER_OPS)
        .then(|| body(ir, &names, &plans[0], true));
    let mb_body = (!parametric && ops <= FIXED_SCALAR_CLUSTER_OPS)
        .then(|| body(ir, &names, &plans[0], false));
    let en_body = body(ir, &names, &plans[1], false);
    let j = mb.output_index("J").unwrap_or(0);
    let f = mb.output_index("f").unwrap_or(1);
    let j_entries = dense_entries(mb, &plans[0], &names, j);
    let f_entries = dense_entries(mb, &plans[0], &names, f);
    let k_entry = &dense_entries(en, &plans[1], &names, en.output_index("K").unwrap_or(0))[0];
    let u_entry = &dense_entries(en, &plans[1], &names, en.output_index("U").unwrap_or(1))[0];
    let dof_doc = doc(&format!("Number of generalized coordinates: {n}."));
    let p_names = if parametric {
        quote!(p,)
    } else {
        TokenStream::new()
    };
    // the scalar function and its four-state form: the same statements on `f64` or on lanes
    let mass_matrix_and_bias_variants = |lanes: bool| {
        let (name, doc_text, scalar) = if lanes {
            (
                "mass_matrix_and_bias_x4",
                "[`mass_matrix_and_bias`] of four states at once, lane `k` of every [`F64x4`] belonging to state `k`: each state gets the bits of [`mass_matrix_and_bias`] of the same variant (`eomgen_core::lanes`; the sines and cosines of the four lanes at once, by `eomgen_core::trig`).",
                quote!(F64x4),
            )
        } else {
            (
                "mass_matrix_and_bias",
                "Mass matrix `J` and bias `f` of `J q̈ = Ξ + f`, (2.54), at `(q, q̇)` and the base motion.",
                quote!(f64),
            )
        };
        let base = if lanes {
            quote!(BaseMotionX4)
        } else {
            quote!(BaseMotion)
        };
        let wrap = |entry: &TokenStream| {
            if lanes {
                quote!(F64x4::from(#entry))
            } else {
                entry.clone()
            }
        };
        let j_rows = j_entries.chunks(n).map(|row| {
            let row = row.iter().map(wrap);
            quote!([#(#row),*])
        });
        let f_entries = f_entries.iter().map(wrap);
        let params = quote!(#p_arg q: &[#scalar; DOF], qd: &[#scalar; DOF], base: &#base, mass_matrix: &mut [[#scalar; DOF]; DOF], bias: &mut [#scalar; DOF],);
        let args = quote!(#p_names q, qd, base, mass_matrix, bias);
        let one_piece = if lanes {
            mb_body_x4.as_ref()
        } else {
            mb_body.as_ref()
        };
        let (body, clusters) = match one_piece {
            Some(statements) => {
                let body = quote!({
                    #statements
                    *mass_matrix = [#(#j_rows),*];
                    *bias = [#(#f_entries),*];
                });
                (body, TokenStream::new())
            }
            None => clustered_mass_matrix_and_bias(
                ir,
                &names,
                &plans[0],
                mb,
                (j, f),
                (&p_arg, &p_names),
                lanes,
            ),
        };
        let items = variants(
            doc_text,
            name,
            avx512_variant(counts, parametric, lanes),
            &params,
            &args,
            &TokenStream::new(),
            &body,
        );
        quote!(#items #clusters)
    };
    let mass_matrix_and_bias_items = mass_matrix_and_bias_variants(false);
    let (mass_matrix_and_bias_x4_items, x4_impl, x4_use) = if has_four_state(counts) {
        (
            mass_matrix_and_bias_variants(true),
            quote! {
                const HAS_FOUR_STATE_FUNCTION: bool = true;

                fn mass_matrix_and_bias_x4(&self, q: &[F64x4; DOF], qd: &[F64x4; DOF], base: &BaseMotionX4, mass_matrix: &mut [[F64x4; DOF]; DOF], bias: &mut [F64x4; DOF]) {
                    mass_matrix_and_bias_x4(#p_pass q, qd, base, mass_matrix, bias)
                }
            },
            quote!(
                use eomgen_core::lanes::{BaseMotionX4, F64x4};
            ),
        )
    } else {
        (TokenStream::new(), TokenStream::new(), TokenStream::new())
    };
    let energies_items = variants(
        "Kinetic and potential energy at `(q, q̇)` and the base motion.",
        "energies",
        false,
        &quote!(#p_arg q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion),
        &quote!(#p_names q, qd, base),
        &quote!(-> Energies),
        &quote!({
            #en_body
            Energies { kinetic: #k_entry, potential: #u_entry }
        }),
    );

    let optional = Optional {
        ir,
        names: &names,
        plans,
        p_arg: &p_arg,
        p_names: &p_names,
        p_pass: &p_pass,
    };
    let (load_items, load_impl) = load_items(&optional);
    let (derivative_items, derivative_impl) = derivative_items(&optional);
    let (forward_dynamics_items, forward_dynamics_impl) = forward_dynamics_items(&optional);
    let four_state_avx512 = has_four_state(counts) && avx512_variant(counts, parametric, true);
    let fused_use =
        if avx512_variant(counts, parametric, false) || four_state_avx512 || ir.forward_dynamics {
            quote!(
                use eomgen_core::fused::{Fused, FusedAvx512};
            )
        } else {
            quote!(
                use eomgen_core::fused::Fused;
            )
        };

    quote! {
        #(#module_doc)*
        #![allow(non_snake_case, clippy::all)]

        #[cfg(target_arch = "x86_64")]
        #fused_use
        use eomgen_core::fused::{MulAdd, Unfused};
        #x4_use
        use eomgen_core::{BaseMotion, EmittedModel, Energies};

        /// The model's name.
        pub const MODEL_NAME: &str = #model_name;
        /// The model file, relative to the repository root.
        pub const MODEL_FILE: &str = #model_file;
        /// Hex SHA-256 of the model file this module was emitted from.
        pub const MODEL_SHA256: &str = #model_sha;
        #dof_doc
        pub const DOF: usize = #n_lit;
        /// The generalized coordinates `q`, in order.
        pub const COORDINATES: [&str; DOF] = [#(#coordinates),*];
        /// Number of runtime parameters.
        pub const PARAMETER_COUNT: usize = #p_count;
        /// The runtime parameters, in IR order (empty in fixed mode).
        pub const PARAMETER_NAMES: [&str; PARAMETER_COUNT] = [#(#parameter_names),*];

        #params_items

        #mass_matrix_and_bias_items
        #mass_matrix_and_bias_x4_items
        #energies_items
        #load_items
        #derivative_items
        #forward_dynamics_items

        #struct_def

        impl EmittedModel<DOF> for #struct_ident {
            fn mass_matrix_and_bias(&self, q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion, mass_matrix: &mut [[f64; DOF]; DOF], bias: &mut [f64; DOF]) {
                mass_matrix_and_bias(#p_pass q, qd, base, mass_matrix, bias)
            }

            fn energies(&self, q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion) -> Energies {
                energies(#p_pass q, qd, base)
            }

            #x4_impl
            #load_impl
            #derivative_impl
            #forward_dynamics_impl
        }
    }
}

/// What the builders of a module's optional functions (load points, derivatives, forward
/// dynamics) read: the IR, the input names, the plans, and the parameter argument as declared,
/// named and passed (`p: &Params,`, `p,`, `&self.params,`; empty in fixed mode).
#[derive(Clone, Copy)]
struct Optional<'a> {
    ir: &'a IrFile,
    names: &'a Names,
    plans: &'a [Plan],
    p_arg: &'a TokenStream,
    p_names: &'a TokenStream,
    p_pass: &'a TokenStream,
}

/// For a model with load points: the constants and the variants of `load_generalized_force`,
/// and the items of the `EmittedModel` impl that call it. Empty for a model without (its module
/// is then what it was before load points existed).
fn load_items(cx: &Optional<'_>) -> (TokenStream, TokenStream) {
    let Optional {
        ir,
        names,
        plans,
        p_arg,
        p_names,
        p_pass,
    } = *cx;
    let Some(lf) = ir.load_generalized_force() else {
        return (TokenStream::new(), TokenStream::new());
    };
    let plan = &plans[2];
    let body = body(ir, names, plan, false);
    let q_entries = dense_entries(lf, plan, names, lf.output_index("Q").unwrap_or(0));
    let count = proc_macro2::Literal::usize_unsuffixed(ir.load_points.len());
    let points = &ir.load_points;
    let items = variants(
        "Generalized force `Q` (N m) of external forces and moments at the load points, G components, `load` = `F_x F_y F_z M_x M_y M_z` per point in the order of [`LOAD_POINTS`] (N, N m): `Q = Σ (∂p/∂q)ᵀ F + (∂ω/∂q̇)ᵀ M`, added to `Ξ`. Depends on `q` and the base angles only.",
        "load_generalized_force",
        false,
        &quote!(#p_arg q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion, load: &[f64; 6 * LOAD_POINT_COUNT], generalized_force: &mut [f64; DOF],),
        &quote!(#p_names q, qd, base, load, generalized_force),
        &TokenStream::new(),
        &quote!({
            #body
            *generalized_force = [#(#q_entries),*];
        }),
    );
    let items = quote! {
        /// Number of load points (the model's `[[load_points]]`).
        pub const LOAD_POINT_COUNT: usize = #count;
        /// The load points, in the order of the `load` input.
        pub const LOAD_POINTS: [&str; LOAD_POINT_COUNT] = [#(#points),*];
        #items
    };
    let dynamics = quote! {
        const LOAD_POINT_COUNT: usize = LOAD_POINT_COUNT;

        fn load_generalized_force(&self, q: &[f64; DOF], base: &BaseMotion, load: &[f64], generalized_force: &mut [f64; DOF]) {
            let load: &[f64; 6 * LOAD_POINT_COUNT] = load.try_into().expect("six load entries per load point");
            load_generalized_force(#p_pass q, &[0.0; DOF], base, load, generalized_force)
        }
    };
    (items, dynamics)
}

/// For a model with `derivatives`: the variants of `derivatives` and the items of the
/// `EmittedModel` impl that call it. Empty for a model without (its module is then what it was
/// before derivatives existed).
fn derivative_items(cx: &Optional<'_>) -> (TokenStream, TokenStream) {
    let Optional {
        ir,
        names,
        plans,
        p_arg,
        p_names,
        p_pass,
    } = *cx;
    let Some(k) = ir.functions.iter().position(|f| f.name == "derivatives") else {
        return (TokenStream::new(), TokenStream::new());
    };
    let (f, plan) = (&ir.functions[k], &plans[k]);
    let names = names.for_derivatives();
    let body = body(ir, &names, plan, false);
    let n = ir.dof();
    let outs: Vec<Ident> = DERIVATIVE_ARGUMENTS
        .iter()
        .map(|a| Ident::new(a, Span::call_site()))
        .collect();
    let assignments = outs.iter().enumerate().map(|(o, out)| {
        let entries = dense_entries(f, plan, &names, o);
        let columns = entries.len() / n;
        let rows = entries.chunks(columns).map(|row| quote!([#(#row),*]));
        quote!(*#out = [#(#rows),*];)
    });
    let [dq, dqd, dja, db] = [&outs[0], &outs[1], &outs[2], &outs[3]];
    let items = variants(
        "The exact first derivatives of `f` and `J a` at `(q, q̇)`, the base motion and the vector `a` (CasADi's `jacobian` of the deriver's expressions, docs/ir.md): `df_dq` = `∂f/∂q`, `df_dqd` = `∂f/∂q̇`, `dja_dq` = `∂(J a)/∂q` (`[i][j]`: row `i` by coordinate `j`), `df_dbase` = `∂f/∂base` (by the 15 base inputs in the order of `BaseMotion::to_array`).",
        "derivatives",
        false,
        &quote!(#p_arg q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion, a: &[f64; DOF], #dq: &mut [[f64; DOF]; DOF], #dqd: &mut [[f64; DOF]; DOF], #dja: &mut [[f64; DOF]; DOF], #db: &mut [[f64; 15]; DOF],),
        &quote!(#p_names q, qd, base, a, #dq, #dqd, #dja, #db),
        &TokenStream::new(),
        &quote!({
            #body
            #(#assignments)*
        }),
    );
    let dynamics = quote! {
        const HAS_DERIVATIVES: bool = true;

        fn derivatives(&self, q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion, a: &[f64; DOF], #dq: &mut [[f64; DOF]; DOF], #dqd: &mut [[f64; DOF]; DOF], #dja: &mut [[f64; DOF]; DOF], #db: &mut [[f64; 15]; DOF]) {
            derivatives(#p_pass q, qd, base, a, #dq, #dqd, #dja, #db)
        }
    };
    (items, dynamics)
}

/// For a module with `forward_dynamics`: its variants and the items of the `EmittedModel` impl
/// that call it. Empty for a module without (its module is then what it was before).
fn forward_dynamics_items(cx: &Optional<'_>) -> (TokenStream, TokenStream) {
    let Optional {
        ir,
        names,
        plans,
        p_arg,
        p_names,
        p_pass,
    } = *cx;
    let Some(k) = ir
        .functions
        .iter()
        .position(|f| f.name == "forward_dynamics")
    else {
        return (TokenStream::new(), TokenStream::new());
    };
    let (f, plan) = (&ir.functions[k], &plans[k]);
    let names = names.for_forward_dynamics();
    let body = body(ir, &names, plan, false);
    let entries = dense_entries(f, plan, &names, f.output_index("qdd").unwrap_or(0));
    let items = variants(
        "The accelerations `q̈` of `J q̈ = Ξ + f` at `(q, q̇)`, the base motion and the generalized force `xi` = `Ξ` (N m, N on a prismatic joint), by the articulated-body algorithm: `J` is never formed or factored (docs/ir.md).",
        "forward_dynamics",
        true,
        &quote!(#p_arg q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion, xi: &[f64; DOF], qdd: &mut [f64; DOF],),
        &quote!(#p_names q, qd, base, xi, qdd),
        &TokenStream::new(),
        &quote!({
            #body
            *qdd = [#(#entries),*];
        }),
    );
    let dynamics = quote! {
        const HAS_FORWARD_DYNAMICS: bool = true;

        fn forward_dynamics(&self, q: &[f64; DOF], qd: &[f64; DOF], base: &BaseMotion, xi: &[f64; DOF], qdd: &mut [f64; DOF]) {
            forward_dynamics(#p_pass q, qd, base, xi, qdd)
        }
    };
    (items, dynamics)
}

/// `generated/src/lib.rs`: module declarations and the registry `MODELS` of every IR in `irs`
/// (sorted by module name).
pub fn emit_registry(irs: &[&IrFile]) -> Result<String, EmitError> {
    let mut irs: Vec<&IrFile> = irs.to_vec();
    irs.sort_by(|a, b| a.module.cmp(&b.module));
    let modules: Vec<Ident> = irs
        .iter()
        .map(|ir| Ident::new(&ir.module, Span::call_site()))
        .collect();
    let constructors: Vec<Ident> = irs
        .iter()
        .map(|ir| format_ident!("construct_{}", ir.module))
        .collect();
    let constructor_fns = irs.iter().zip(&modules).zip(&constructors).map(|((ir, m), c)| {
        let s = Ident::new(&struct_name(&ir.module), Span::call_site());
        let module = &ir.module;
        match ir.mode {
            Mode::Parametric => quote! {
                fn #c(values: &[f64]) -> Result<Box<dyn Dynamics + Send>, ParameterCountError> {
                    let values: &[f64; #m::PARAMETER_COUNT] = values.try_into().map_err(|_| ParameterCountError {
                        module: #module,
                        expected: #m::PARAMETER_COUNT,
                        found: values.len(),
                    })?;
                    Ok(Box::new(Emitted::<_, { #m::DOF }>(#m::#s { params: #m::Params::from_values(values) })))
                }
            },
            Mode::Fixed => quote! {
                fn #c(_values: &[f64]) -> Result<Box<dyn Dynamics + Send>, ParameterCountError> {
                    Ok(Box::new(Emitted::<_, { #m::DOF }>(#m::#s)))
                }
            },
        }
    });
    let entries = irs
        .iter()
        .zip(&modules)
        .zip(&constructors)
        .map(|((ir, m), c)| {
            let name = &ir.model;
            let module = &ir.module;
            let mode = match ir.mode {
                Mode::Parametric => quote!(Mode::Parametric),
                Mode::Fixed => quote!(Mode::Fixed),
            };
            let defaults = ir.parameters.iter().map(|p| literal(p.default));
            quote! {
                GeneratedModel {
                    name: #name,
                    module: #module,
                    mode: #mode,
                    model_sha256: #m::MODEL_SHA256,
                    model_file: #m::MODEL_FILE,
                    coordinates: &#m::COORDINATES,
                    parameter_names: &#m::PARAMETER_NAMES,
                    parameter_defaults: &[#(#defaults),*],
                    construct: #c,
                }
            }
        });
    let tokens = quote! {
        //! Emitted models, one module per IR file of `generated/ir/`, and their registry
        //! [`MODELS`], through which the simulator picks generated code for a model file whose
        //! SHA-256 matches.
        #![allow(clippy::all)]

        use std::fmt;

        use eomgen_core::{Dynamics, Emitted};

        #(pub mod #modules;)*

        /// Generation mode of a module.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Mode {
            /// The model's parameters are runtime inputs.
            Parametric,
            /// Every parameter baked to its default.
            Fixed,
        }

        /// A parametric model was given the wrong number of parameter values.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct ParameterCountError {
            pub module: &'static str,
            pub expected: usize,
            pub found: usize,
        }

        impl fmt::Display for ParameterCountError {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "generated model `{}` takes {} parameter values, found {}", self.module, self.expected, self.found)
            }
        }

        impl std::error::Error for ParameterCountError {}

        /// One emitted module.
        #[derive(Clone, Copy, Debug)]
        pub struct GeneratedModel {
            /// The model's name (`name` of the model file).
            pub name: &'static str,
            /// The module: `<model>` or `<model>_fixed`.
            pub module: &'static str,
            pub mode: Mode,
            /// Hex SHA-256 of the model file it was emitted from.
            pub model_sha256: &'static str,
            /// The model file, relative to the repository root.
            pub model_file: &'static str,
            /// The generalized coordinates, in order.
            pub coordinates: &'static [&'static str],
            /// The runtime parameters in IR order (empty in fixed mode).
            pub parameter_names: &'static [&'static str],
            /// Their defaults, the model file's values (empty in fixed mode).
            pub parameter_defaults: &'static [f64],
            /// Parametric: from parameter values in the order of `parameter_names`. Fixed: ignores them.
            pub construct: fn(&[f64]) -> Result<Box<dyn Dynamics + Send>, ParameterCountError>,
        }

        /// Every emitted module, sorted by module name.
        pub static MODELS: &[GeneratedModel] = &[#(#entries),*];

        /// The emitted module of a model file (by the SHA-256 of its bytes) in the given mode.
        pub fn find(model_sha256: &str, mode: Mode) -> Option<&'static GeneratedModel> {
            MODELS.iter().find(|m| m.mode == mode && m.model_sha256.eq_ignore_ascii_case(model_sha256))
        }

        #(#constructor_fns)*
    };
    let file: syn::File = syn::parse2(tokens).map_err(|e| EmitError {
        module: "lib".into(),
        message: format!("emitted tokens do not parse: {e}"),
    })?;
    Ok(
        "// @generated by `eomgen generate`. Do not edit.\n".to_string()
            + &prettyplease::unparse(&file),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::tests::tiny_ir_text;
    use std::path::Path;
    use syn::visit::Visit;

    fn tiny() -> IrFile {
        IrFile::parse(&tiny_ir_text(), Path::new("tiny.json")).unwrap()
    }

    /// Counts arithmetic in function bodies the way [`Plan::op_count`] claims to: each binary
    /// `+ - * /`, each unary `-` on a non-literal, each math method call and `trig` call,
    /// `sin_cos` and each multiply-add (scalar or of lanes) twice.
    #[derive(Default)]
    struct Counter {
        ops: usize,
        sin_cos: usize,
        sin_cos_x4: usize,
        sin_cos_x8: usize,
        mul_add: usize,
    }

    impl<'ast> Visit<'ast> for Counter {
        fn visit_expr_binary(&mut self, e: &'ast syn::ExprBinary) {
            if matches!(
                e.op,
                syn::BinOp::Add(_) | syn::BinOp::Sub(_) | syn::BinOp::Mul(_) | syn::BinOp::Div(_)
            ) {
                self.ops += 1;
            }
            syn::visit::visit_expr_binary(self, e);
        }
        fn visit_expr_unary(&mut self, e: &'ast syn::ExprUnary) {
            if matches!(e.op, syn::UnOp::Neg(_)) && !matches!(*e.expr, syn::Expr::Lit(_)) {
                self.ops += 1;
            }
            syn::visit::visit_expr_unary(self, e);
        }
        fn visit_expr_call(&mut self, e: &'ast syn::ExprCall) {
            let f = text(&e.func);
            // the scalar bodies' `A::mul_add(..)`, the four-state ones' `F64x4::mul_add::<A>(..)`
            // (which prettyplease may break as `::<\n A,\n>`)
            let path = f.replace(' ', "").replace(",>", ">");
            let fused = ["mul_add", "mul_sub", "neg_mul_add"]
                .iter()
                .any(|h| path == format!("A::{h}") || path == format!("F64x4::{h}::<A>"));
            if fused {
                self.ops += 2;
                self.mul_add += 1;
            } else if f == "eomgen_core :: trig :: sin_cos" {
                self.ops += 2;
                self.sin_cos += 1;
            } else if f == "A :: sin_cos_x4" || f == "A :: sin_cos_x8" {
                // four or eight lanes, the padding `0.0` literals not counted
                let Some(syn::Expr::Array(lanes)) = e.args.first() else {
                    panic!("{f} of a non-array");
                };
                let taken = lanes
                    .elems
                    .iter()
                    .filter(|x| !matches!(x, syn::Expr::Lit(_)))
                    .count();
                self.ops += 2 * taken;
                self.sin_cos += taken;
                if f == "A :: sin_cos_x4" {
                    self.sin_cos_x4 += 1;
                } else {
                    self.sin_cos_x8 += 1;
                }
            } else if ["sin", "cos"]
                .map(|m| format!("eomgen_core :: trig :: {m}"))
                .contains(&f)
            {
                self.ops += 1;
            }
            syn::visit::visit_expr_call(self, e);
        }
        fn visit_expr_method_call(&mut self, e: &'ast syn::ExprMethodCall) {
            let m = e.method.to_string();
            assert!(
                !["sin", "cos", "sin_cos"].contains(&m.as_str()),
                "std's {m} emitted"
            );
            if ["tan", "sqrt", "abs", "powf"].contains(&m.as_str()) {
                self.ops += 1;
            }
            syn::visit::visit_expr_method_call(self, e);
        }
    }

    /// The generic body of emitted function `name` (`name_with`), where the statements are.
    fn function<'a>(file: &'a syn::File, name: &str) -> &'a syn::ItemFn {
        let name = format!("{name}_with");
        file.items
            .iter()
            .find_map(|i| match i {
                syn::Item::Fn(f) if f.sig.ident == name => Some(f),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no fn {name}"))
    }

    fn text(e: &syn::Expr) -> String {
        quote!(#e).to_string()
    }

    /// The functions of the scalar `J + f` body: `mass_matrix_and_bias_with`, its
    /// `_shared` function and its clusters (`crate::clusters`).
    fn scalar_mass_matrix_and_bias(file: &syn::File) -> Vec<&syn::ItemFn> {
        pieces(file, "mass_matrix_and_bias")
    }

    /// The functions of the body of `prefix` (`mass_matrix_and_bias` or its four-state
    /// `mass_matrix_and_bias_x4`): `{prefix}_with`, and in clusters also `{prefix}_shared` and
    /// `{prefix}_cluster_K`.
    fn pieces<'a>(file: &'a syn::File, prefix: &str) -> Vec<&'a syn::ItemFn> {
        file.items
            .iter()
            .filter_map(|i| match i {
                syn::Item::Fn(f) => {
                    let name = f.sig.ident.to_string();
                    let part = name.strip_prefix(prefix).is_some_and(|rest| {
                        rest == "_with"
                            || rest == "_shared"
                            || rest.strip_prefix("_cluster_").is_some_and(|k| {
                                !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit())
                            })
                    });
                    part.then_some(f)
                }
                _ => None,
            })
            .collect()
    }

    /// What the clusters write to `target[i][j]` (or `target[i]`), row-major, as strings; every
    /// entry written exactly once.
    fn written(fns: &[&syn::ItemFn], target: &str, len: usize, n: usize) -> Vec<String> {
        let mut out: Vec<Option<String>> = vec![None; len];
        for f in fns {
            for s in &f.block.stmts {
                let syn::Stmt::Expr(syn::Expr::Assign(a), _) = s else {
                    continue;
                };
                let left = text(&a.left).replace(' ', "");
                let Some(index) = left.strip_prefix(&format!("{target}[")) else {
                    continue;
                };
                let k: Vec<usize> = index
                    .trim_end_matches(']')
                    .split("][")
                    .map(|x| x.parse().unwrap())
                    .collect();
                let at = if k.len() == 2 { k[0] * n + k[1] } else { k[0] };
                assert!(out[at].is_none(), "{target}{k:?} written twice");
                out[at] = Some(text(&a.right));
            }
        }
        out.into_iter()
            .enumerate()
            .map(|(k, e)| e.unwrap_or_else(|| panic!("{target} entry {k} not written")))
            .collect()
    }

    #[test]
    fn emitted_tiny_module_parses_and_is_optimized() {
        let ir = tiny();
        let m = emit_module(&ir).unwrap();
        assert!(
            m.source
                .starts_with("// @generated by `eomgen generate models/tiny.toml`. Do not edit.\n")
        );
        let file: syn::File = syn::parse_str(&m.source).unwrap();

        // Op counts: the syntax tree holds exactly what the plan says, and no more than CasADi.
        let mut total = 0;
        let scalar = scalar_mass_matrix_and_bias(&file);
        for (fns, count) in [
            (scalar.clone(), &m.counts[0]),
            (vec![function(&file, "energies")], &m.counts[1]),
        ] {
            let mut c = Counter::default();
            fns.iter().for_each(|f| c.visit_item_fn(f));
            assert_eq!(c.ops, count.emitted, "{}", m.source);
            assert!(count.emitted <= count.casadi);
            total += c.sin_cos;
        }
        let lanes = count(&pieces(&file, "mass_matrix_and_bias_x4"));
        assert_eq!(lanes.ops, m.counts[0].emitted, "{}", m.source);
        // sin b and cos b fused once; the duplicate cos (op 21) merged, the dead tan (op 17) gone.
        assert_eq!(total, 1, "{}", m.source);
        assert_eq!(m.counts[0].fused_sin_cos, 1);
        // op 23 = op 19 + op 22, both products used once: the first is paired with the sum
        // (`mul_add`, counted 2 like the pair), the second stays a product.
        assert_eq!(m.counts[0].fused_mul_add, 1, "{}", m.source);
        assert_eq!(m.counts[1].fused_mul_add, 0, "{}", m.source);
        assert!(m.source.contains("A::mul_add("), "{}", m.source);
        assert!(m.source.contains("F64x4::mul_add::<A>("), "{}", m.source);
        assert!(!m.source.contains("A::mul_sub("), "{}", m.source);
        for variant in [
            "fn mass_matrix_and_bias_portable(",
            "unsafe fn mass_matrix_and_bias_fma(",
            "fn energies_with<A: MulAdd>(",
            "unsafe fn mass_matrix_and_bias_x4_fma(",
            "fn mass_matrix_and_bias_x4_with<A: MulAdd>(",
        ] {
            assert!(m.source.contains(variant), "{variant}: {}", m.source);
        }
        assert!(!m.source.contains("tan"), "{}", m.source);
        // its impl says it has the four-state function (`Emitted` then takes the lanes)
        assert!(
            m.source
                .contains("const HAS_FOUR_STATE_FUNCTION: bool = true;"),
            "{}",
            m.source
        );
        // The IR of mass_matrix_and_bias holds 17 arithmetic ops (3-8, 10, 11, 13-17, 19, 21-23);
        // the tan (17) is dead and the second cos (21) merges with the first: 15 remain, the
        // sin/cos pair of ops 3-4 fused into one sin_cos counted 2.
        assert_eq!(m.counts[0].ir, 17);
        assert_eq!(m.counts[0].emitted, 15, "{}", m.source);

        // the scalar body writes each entry once, from the cluster that computes it
        let j = written(&scalar, "mass_matrix", 9, 3);
        // The symmetric pair (0,1)/(1,0) is one temporary, defined once.
        assert_eq!(j[1], j[3]);
        assert!(j[1].starts_with('w'), "{j:?}");
        let defs: usize = scalar
            .iter()
            .map(|f| {
                quote!(#f)
                    .to_string()
                    .matches(&format!("let {} =", j[1]))
                    .count()
            })
            .sum();
        assert_eq!(defs, 1, "{}", m.source);
        // Structural zeros are literals.
        for k in [2, 5, 6, 7] {
            assert_eq!(j[k], "0.0", "entry {k}: {j:?}");
        }
        // the four-state body, in clusters too, writes the same entries, the literals splatted
        let lanes = written(
            &pieces(&file, "mass_matrix_and_bias_x4"),
            "mass_matrix",
            9,
            3,
        );
        assert_eq!(lanes[1], format!("F64x4 :: from ({})", j[1]));
        assert_eq!(lanes[5], "F64x4 :: from (0.0)");
        let f = written(&scalar, "bias", 3, 3);
        assert_eq!(f.len(), 3);
        // Each input element read once per function: q[1] (b) appears twice in the IR, once in
        // the four-state body and at most once in each function of the scalar one.
        assert_eq!(
            m.source.matches("let [_, q1, _] = *q;").count(),
            1 + scalar
                .iter()
                .filter(|f| quote!(#f)
                    .to_string()
                    .replace(' ', "")
                    .contains("let[_,q1,_]=*q;"))
                .count(),
            "{}",
            m.source
        );
        // The 0.5 constant is inline.
        assert!(m.source.contains("0.5 * m"), "{}", m.source);
    }

    /// The gimbal's seven `sin_cos`, all of inputs (four coordinates, three base angles): in
    /// the scalar body one `sin_cos_x8` of a group of four and one of three padded, no scalar
    /// call; the four-state body keeps its seven four-lane calls; the syntax tree still holds
    /// the plan's op count.
    /// The shipped module `generated/ir/<module>.json` emitted, and its syntax tree.
    fn emitted(module: &str) -> (EmittedModule, syn::File) {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../generated/ir/{module}.json"));
        let m = emit_module(&IrFile::load(&path).unwrap()).unwrap();
        let file = syn::parse_str(&m.source).unwrap();
        (m, file)
    }

    /// The operations counted over `fns`.
    fn count(fns: &[&syn::ItemFn]) -> Counter {
        let mut c = Counter::default();
        fns.iter().for_each(|f| c.visit_item_fn(f));
        c
    }

    #[test]
    fn sines_and_cosines_of_inputs_are_taken_eight_at_a_time() {
        let (m, file) = emitted("gimbal");
        let fns = scalar_mass_matrix_and_bias(&file);
        let scalar = count(&fns);
        assert_eq!(
            (scalar.sin_cos, scalar.sin_cos_x4, scalar.sin_cos_x8),
            (7, 0, 1)
        );
        assert_eq!(scalar.ops, m.counts[0].emitted);
        let lanes = count(&pieces(&file, "mass_matrix_and_bias_x4"));
        assert_eq!(
            (lanes.sin_cos, lanes.sin_cos_x4, lanes.sin_cos_x8),
            (7, 0, 0)
        );
        assert_eq!(lanes.ops, m.counts[0].emitted);
        // in the function of the shared values, which every cluster reads
        let shared = fns
            .iter()
            .find(|f| f.sig.ident == "mass_matrix_and_bias_shared")
            .unwrap();
        let text = quote!(#shared)
            .to_string()
            .replace(' ', "")
            .replace(",]", "]");
        assert!(
            text.contains("sin_cos_x8([q3,q2,q0,gamma,psi,delta,q1,0.0])"),
            "{text}"
        );
    }

    /// Which four-state functions get the AVX-512 variant: a parametric module's up to
    /// `AVX512_PARAMETRIC_FOUR_STATE_OP_LIMIT` (the gimbal, 581 operations, but not chain_4,
    /// 1080, nor chain_8), a fixed module's up to `AVX512_PARAMETRIC_OP_LIMIT` (chain_8_fixed,
    /// chain_16_fixed, not chain_24_fixed); the scalar functions of all but chain_24 have it.
    #[test]
    fn the_avx512_variants_follow_the_limits() {
        for (module, scalar, lanes) in [
            ("gimbal", true, true),
            ("chain_4", true, false),
            ("chain_8", true, false),
            ("chain_24", false, false),
            ("chain_8_fixed", true, true),
            ("chain_16_fixed", true, true),
            ("chain_24_fixed", true, false),
        ] {
            let (m, _) = emitted(module);
            let has = |name: &str| m.source.contains(&format!("pub unsafe fn {name}_avx512("));
            assert_eq!(has("mass_matrix_and_bias"), scalar, "{module}: scalar");
            assert_eq!(
                has("mass_matrix_and_bias_x4"),
                lanes,
                "{module}: four states"
            );
        }
    }

    /// chain_24's `J + f` in clusters, parametric and fixed (the one fixed module above
    /// `FIXED_SCALAR_CLUSTER_OPS`), scalar and four-state: several of consecutive columns
    /// covering all 24, then `f`; every operation emitted once across the functions, every entry
    /// written once. The fixed module's scalar function has an AVX-512 variant, the parametric
    /// one's does not.
    #[test]
    fn a_long_chain_is_emitted_in_clusters_of_columns() {
        for (module, avx512) in [("chain_24", false), ("chain_24_fixed", true)] {
            let (m, file) = emitted(module);
            let fns = scalar_mass_matrix_and_bias(&file);
            assert_eq!(count(&fns).ops, m.counts[0].emitted, "{module}");
            let docs: Vec<String> = fns
                .iter()
                .filter(|f| {
                    f.sig
                        .ident
                        .to_string()
                        .starts_with("mass_matrix_and_bias_cluster_")
                })
                .map(|f| quote!(#f).to_string())
                .collect();
            assert!(docs.len() > 4, "{module}: {} clusters", docs.len());
            assert!(docs.last().unwrap().contains("`f`"), "{module}");
            written(&fns, "mass_matrix", 24 * 24, 24);
            written(&fns, "bias", 24, 24);
            assert_eq!(
                m.source
                    .contains("pub unsafe fn mass_matrix_and_bias_avx512("),
                avx512,
                "{module}"
            );
            let lanes = pieces(&file, "mass_matrix_and_bias_x4");
            assert!(
                lanes.len() > 4,
                "{module}: {} four-state pieces",
                lanes.len()
            );
            assert_eq!(count(&lanes).ops, m.counts[0].emitted, "{module}");
            written(&lanes, "mass_matrix", 24 * 24, 24);
            written(&lanes, "bias", 24, 24);
        }
        // chain_16_fixed: the scalar body in one piece, the four-state one in clusters;
        // gimbal_fixed: both in one piece
        let (fixed, _) = emitted("chain_16_fixed");
        assert!(!fixed.source.contains("fn mass_matrix_and_bias_cluster_"));
        assert!(fixed.source.contains("fn mass_matrix_and_bias_x4_cluster_"));
        let (small, _) = emitted("gimbal_fixed");
        assert!(!small.source.contains("_cluster_"));
        assert_eq!(small.source.matches("*mass_matrix = [").count(), 2);
    }

    #[test]
    fn literals_are_exact() {
        for x in [
            0.1,
            -1e-7,
            1.3e-5,
            123456789.0,
            2.0f64.sqrt(),
            -0.0,
            5e-324,
            1e300,
        ] {
            let t = literal(x).to_string().replace(' ', "");
            let back: f64 = t.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{t}");
        }
    }

    #[test]
    fn disagreement_with_casadi_refuses_to_emit() {
        let mut ir = tiny();
        ir.functions[0].reference[0].outputs[0][1] *= 1.0 + 1e-10;
        let e = emit_module(&ir).unwrap_err();
        assert!(e.message.contains("disagrees with CasADi"), "{e}");
    }

    #[test]
    fn registry_lists_modules() {
        let ir = tiny();
        let mut fixed = tiny();
        fixed.module = "tiny_fixed".into();
        fixed.mode = Mode::Fixed;
        fixed.parameters.clear();
        let lib = emit_registry(&[&fixed, &ir]).unwrap();
        syn::parse_str::<syn::File>(&lib).unwrap();
        let tiny_at = lib.find("pub mod tiny;").unwrap();
        assert!(tiny_at < lib.find("pub mod tiny_fixed;").unwrap());
        assert!(lib.contains("construct: construct_tiny_fixed"), "{lib}");
        assert!(lib.contains("tiny::Params::from_values(values)"), "{lib}");
    }

    #[test]
    fn struct_names() {
        assert_eq!(struct_name("gimbal"), "Gimbal");
        assert_eq!(struct_name("gimbal_fixed"), "GimbalFixed");
        assert_eq!(struct_name("params"), "ParamsModel");
    }
}
