//! The IR of `docs/ir.md` (schema `eomgen-ir/1`): serde types, loading and validation.
//!
//! [`IrFile::load`] refuses a file that is not a well-formed straight-line program: wrong arity,
//! an argument that does not refer to an earlier op, an input element out of range, shapes that
//! disagree with the coordinates and parameters, `nonzeros` and `values` of different lengths,
//! reference evaluations of the wrong shape. Every error names the file and where in it.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// The schema tag this crate reads.
pub const SCHEMA: &str = "eomgen-ir/1";

/// Number of base inputs (`docs/ir.md`: `base [15]`).
pub const BASE_INPUTS: usize = 15;

/// The outputs of `derivatives`, in order, and their columns (`None`: `n`, one per coordinate):
/// `∂f/∂q`, `∂f/∂q̇`, `∂(J a)/∂q` (n × n) and `∂f/∂base` (n × 15).
pub const DERIVATIVE_OUTPUTS: [(&str, Option<usize>); 4] = [
    ("df_dq", None),
    ("df_dqd", None),
    ("dJa_dq", None),
    ("df_dbase", Some(BASE_INPUTS)),
];

/// A refused IR file: the file, where in it, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct IrError {
    /// The file (or `<memory>` for a string).
    pub file: PathBuf,
    /// What is wrong, with the place in the file (function, op, output).
    pub message: String,
}

impl fmt::Display for IrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file.display(), self.message)
    }
}

impl std::error::Error for IrError {}

/// Generation mode (`docs/ir.md`, `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Named parameters stay runtime inputs.
    Parametric,
    /// Every parameter baked to its default.
    Fixed,
}

/// Versions of the tools that wrote the file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Generator {
    pub deriver: String,
    pub casadi: String,
}

/// One named parameter and its default value.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    pub name: String,
    pub default: f64,
}

/// A whole IR file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IrFile {
    pub schema: String,
    pub model: String,
    /// The Rust module name: `<model>` or `<model>_fixed`.
    pub module: String,
    pub mode: Mode,
    pub strategy: String,
    /// The model file, relative to the repository root.
    pub model_file: String,
    /// Hex SHA-256 of the model file's bytes.
    pub model_sha256: String,
    pub generator: Generator,
    pub coordinates: Vec<String>,
    pub base_inputs: Vec<String>,
    /// The `Params` fields, in IR order; empty in fixed mode.
    pub parameters: Vec<Parameter>,
    /// The model's load points (`[[load_points]]`), in order; absent (empty) for a model without.
    #[serde(default)]
    pub load_points: Vec<String>,
    /// Whether the model asked for `derivatives` (`derivatives = true`); absent (false) otherwise.
    #[serde(default)]
    pub derivatives: bool,
    /// Whether the module has `forward_dynamics` (`q̈` from `Ξ` by the articulated-body
    /// algorithm; the deriver keeps it where it is cheaper than `J` + `f` and an `L D Lᵀ` solve);
    /// absent (false) otherwise.
    #[serde(default)]
    pub forward_dynamics: bool,
    /// Exactly `mass_matrix_and_bias`, then `energies`, then — only when there are load points —
    /// `load_generalized_force`, then — only with `derivatives` — `derivatives`, then — only
    /// with `forward_dynamics` — `forward_dynamics`.
    pub functions: Vec<Function>,
}

/// One input of a function.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Input {
    pub name: String,
    pub shape: Vec<usize>,
}

/// One output of a function and where its non-zero entries come from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    pub name: String,
    pub shape: Vec<usize>,
    /// Only the entries with `i ≤ j` are listed; `(j, i)` equals `(i, j)`.
    pub symmetric: bool,
    /// The structurally non-zero entries (row-major order); every other entry is exactly 0.
    pub nonzeros: Vec<Vec<usize>>,
    /// `values[k]` is the op whose value is entry `nonzeros[k]`.
    pub values: Vec<usize>,
}

impl Output {
    /// Number of entries of the dense output (1 for a scalar).
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether the dense output has no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat row-major position of `nonzeros[k]`, and of its mirror `(j, i)` when symmetric.
    pub fn positions(&self, k: usize) -> (usize, Option<usize>) {
        let index = &self.nonzeros[k];
        match (self.shape.as_slice(), index.as_slice()) {
            ([_, cols], [i, j]) => {
                let mirror = (self.symmetric && i != j).then_some(j * cols + i);
                (i * cols + j, mirror)
            }
            (_, [i]) => (*i, None),
            _ => (0, None),
        }
    }
}

/// A binary op.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

/// A unary op.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum UnaryOp {
    Neg,
    Sq,
    Twice,
    Inv,
    Sqrt,
    Sin,
    Cos,
    Tan,
    Abs,
}

/// One instruction: defines the value `w<i>` of its own index `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Op {
    /// Element `index` (flat, row-major) of input `input`.
    Input {
        input: usize,
        index: usize,
    },
    /// A literal.
    Const(f64),
    Binary(BinaryOp, usize, usize),
    Unary(UnaryOp, usize),
}

impl Op {
    /// The earlier ops it reads.
    pub fn args(&self) -> impl Iterator<Item = usize> {
        let (a, b) = match *self {
            Op::Input { .. } | Op::Const(_) => (None, None),
            Op::Binary(_, a, b) => (Some(a), Some(b)),
            Op::Unary(_, a) => (Some(a), None),
        };
        a.into_iter().chain(b)
    }

    /// Whether it is an arithmetic operation (every op but `input` and `const`).
    pub fn is_arithmetic(&self) -> bool {
        matches!(self, Op::Binary(..) | Op::Unary(..))
    }
}

/// A dense value of a reference evaluation, flattened row-major.
pub type Dense = Vec<f64>;

/// One evaluation of a function by CasADi itself, all outputs dense.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// One dense vector per input, in the function's input order.
    pub inputs: Vec<Dense>,
    /// One dense vector per output, in the function's output order.
    pub outputs: Vec<Dense>,
}

/// One function: inputs, outputs, the straight-line program, CasADi's op count and references.
#[derive(Debug, Clone, PartialEq)]
pub struct Function {
    pub name: String,
    pub inputs: Vec<Input>,
    pub outputs: Vec<Output>,
    pub ops: Vec<Op>,
    /// Arithmetic operations in CasADi's own algorithm after CSE.
    pub casadi_op_count: usize,
    pub reference: Vec<Reference>,
}

impl Function {
    /// The number of arithmetic ops of the IR itself (dead ones included).
    pub fn ir_op_count(&self) -> usize {
        self.ops.iter().filter(|op| op.is_arithmetic()).count()
    }

    /// Index of the output named `name`.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|o| o.name == name)
    }
}

// The raw JSON form of a function; turned into `Function` by `Function::from_raw`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFunction {
    name: String,
    inputs: Vec<Input>,
    outputs: Vec<Output>,
    ops: Vec<Vec<serde_json::Value>>,
    casadi_op_count: usize,
    reference: Vec<RawReference>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReference {
    inputs: BTreeMap<String, serde_json::Value>,
    outputs: BTreeMap<String, serde_json::Value>,
}

impl<'de> Deserialize<'de> for Function {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let raw = RawFunction::deserialize(d)?;
        Function::from_raw(raw).map_err(serde::de::Error::custom)
    }
}

impl Function {
    fn from_raw(raw: RawFunction) -> Result<Function, String> {
        let name = raw.name;
        let ops = raw
            .ops
            .iter()
            .enumerate()
            .map(|(i, op)| parse_op(op).map_err(|e| format!("function `{name}`, op {i}: {e}")))
            .collect::<Result<Vec<_>, _>>()?;
        let reference = raw
            .reference
            .iter()
            .enumerate()
            .map(|(r, reference)| {
                let inputs = dense_values(&reference.inputs, &raw.inputs, |i| (&i.name, &i.shape))
                    .map_err(|e| format!("function `{name}`, reference {r}, inputs: {e}"))?;
                let outputs =
                    dense_values(&reference.outputs, &raw.outputs, |o| (&o.name, &o.shape))
                        .map_err(|e| format!("function `{name}`, reference {r}, outputs: {e}"))?;
                Ok(Reference { inputs, outputs })
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Function {
            name,
            inputs: raw.inputs,
            outputs: raw.outputs,
            ops,
            casadi_op_count: raw.casadi_op_count,
            reference,
        })
    }
}

fn parse_op(op: &[serde_json::Value]) -> Result<Op, String> {
    let Some(name) = op.first().and_then(|v| v.as_str()) else {
        return Err(format!("expected [\"<op name>\", …], found {}", show(op)));
    };
    let index = |k: usize| -> Result<usize, String> {
        op.get(k)
            .and_then(|v| v.as_u64())
            .and_then(|v| usize::try_from(v).ok())
            .ok_or_else(|| {
                format!(
                    "`{name}`: argument {k} must be a non-negative integer, found {}",
                    show(op)
                )
            })
    };
    let arity = |n: usize| -> Result<(), String> {
        if op.len() == n + 1 {
            Ok(())
        } else {
            Err(format!(
                "`{name}` takes {n} argument(s), found {}",
                show(op)
            ))
        }
    };
    let binary = |b: BinaryOp| -> Result<Op, String> {
        arity(2)?;
        Ok(Op::Binary(b, index(1)?, index(2)?))
    };
    let unary = |u: UnaryOp| -> Result<Op, String> {
        arity(1)?;
        Ok(Op::Unary(u, index(1)?))
    };
    match name {
        "input" => {
            arity(2)?;
            Ok(Op::Input {
                input: index(1)?,
                index: index(2)?,
            })
        }
        "const" => {
            arity(1)?;
            match op[1].as_f64() {
                Some(x) if x.is_finite() => Ok(Op::Const(x)),
                _ => Err(format!("`const` needs a finite number, found {}", show(op))),
            }
        }
        "add" => binary(BinaryOp::Add),
        "sub" => binary(BinaryOp::Sub),
        "mul" => binary(BinaryOp::Mul),
        "div" => binary(BinaryOp::Div),
        "pow" => binary(BinaryOp::Pow),
        "neg" => unary(UnaryOp::Neg),
        "sq" => unary(UnaryOp::Sq),
        "twice" => unary(UnaryOp::Twice),
        "inv" => unary(UnaryOp::Inv),
        "sqrt" => unary(UnaryOp::Sqrt),
        "sin" => unary(UnaryOp::Sin),
        "cos" => unary(UnaryOp::Cos),
        "tan" => unary(UnaryOp::Tan),
        "abs" => unary(UnaryOp::Abs),
        other => Err(format!(
            "unknown op `{other}` (docs/ir.md lists the ops of eomgen-ir/1)"
        )),
    }
}

fn show(op: &[serde_json::Value]) -> String {
    serde_json::to_string(op).unwrap_or_else(|_| "<op>".into())
}

/// The dense values of a reference map, in the order of `ports`, each flattened and checked
/// against its shape.
fn dense_values<T>(
    values: &BTreeMap<String, serde_json::Value>,
    ports: &[T],
    name_shape: impl Fn(&T) -> (&String, &Vec<usize>),
) -> Result<Vec<Dense>, String> {
    for key in values.keys() {
        if !ports.iter().any(|p| name_shape(p).0 == key) {
            return Err(format!("unknown name `{key}`"));
        }
    }
    ports
        .iter()
        .map(|p| {
            let (name, shape) = name_shape(p);
            let value = values
                .get(name)
                .ok_or_else(|| format!("`{name}` is missing"))?;
            let mut out = Vec::with_capacity(shape.iter().product());
            flatten(value, shape, &mut out).map_err(|e| format!("`{name}`: {e}"))?;
            Ok(out)
        })
        .collect()
}

fn flatten(value: &serde_json::Value, shape: &[usize], out: &mut Vec<f64>) -> Result<(), String> {
    match (shape.split_first(), value) {
        (None, serde_json::Value::Number(n)) => {
            out.push(n.as_f64().ok_or("not an f64")?);
            Ok(())
        }
        // A scalar written as a 1×1 array.
        (None, serde_json::Value::Array(a)) if a.len() == 1 => flatten(&a[0], shape, out),
        (Some((&len, rest)), serde_json::Value::Array(a)) if a.len() == len => {
            a.iter().try_for_each(|v| flatten(v, rest, out))
        }
        _ => Err(format!(
            "expected a dense value of shape {shape:?}, found {value}"
        )),
    }
}

impl IrFile {
    /// Reads, parses and validates an IR file.
    pub fn load(path: &Path) -> Result<IrFile, IrError> {
        let text = std::fs::read_to_string(path).map_err(|e| IrError {
            file: path.to_path_buf(),
            message: format!("cannot read: {e}"),
        })?;
        IrFile::parse(&text, path)
    }

    /// Parses and validates IR text; `path` is used in error messages only.
    pub fn parse(text: &str, path: &Path) -> Result<IrFile, IrError> {
        let err = |message: String| IrError {
            file: path.to_path_buf(),
            message,
        };
        let ir: IrFile = serde_json::from_str(text).map_err(|e| err(e.to_string()))?;
        ir.validate().map_err(err)?;
        Ok(ir)
    }

    /// Number of generalized coordinates.
    pub fn dof(&self) -> usize {
        self.coordinates.len()
    }

    /// `mass_matrix_and_bias` (validated to be the first function).
    pub fn mass_matrix_and_bias(&self) -> &Function {
        &self.functions[0]
    }

    /// `energies` (validated to be the second function).
    pub fn energies(&self) -> &Function {
        &self.functions[1]
    }

    /// `load_generalized_force` (validated to be the third function), for a model with load
    /// points.
    pub fn load_generalized_force(&self) -> Option<&Function> {
        self.function("load_generalized_force")
    }

    /// `derivatives` (validated to be the last function), for a model that asked for it.
    pub fn derivatives(&self) -> Option<&Function> {
        self.function("derivatives")
    }

    /// `forward_dynamics` (validated to be the last function), for a module that has it.
    pub fn forward_dynamics(&self) -> Option<&Function> {
        self.function("forward_dynamics")
    }

    /// The function named `name`, if the IR has it.
    pub fn function(&self, name: &str) -> Option<&Function> {
        self.functions.iter().find(|f| f.name == name)
    }

    /// The parameter defaults in IR order.
    pub fn parameter_values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }

    fn validate(&self) -> Result<(), String> {
        if self.schema != SCHEMA {
            return Err(format!("schema: `{}` is not `{SCHEMA}`", self.schema));
        }
        check_identifier("module", &self.module)?;
        if self.model_sha256.len() != 64
            || !self.model_sha256.bytes().all(|b| b.is_ascii_hexdigit())
        {
            return Err(format!(
                "model_sha256: `{}` is not 64 hex digits",
                self.model_sha256
            ));
        }
        let n = self.dof();
        if n == 0 {
            return Err("coordinates: empty".into());
        }
        unique("coordinates", self.coordinates.iter())?;
        if self.base_inputs.len() != BASE_INPUTS {
            return Err(format!(
                "base_inputs: {} names, the schema has {BASE_INPUTS}",
                self.base_inputs.len()
            ));
        }
        if self.mode == Mode::Fixed && !self.parameters.is_empty() {
            return Err(format!(
                "parameters: fixed mode bakes every parameter, found {}",
                self.parameters.len()
            ));
        }
        for p in &self.parameters {
            check_identifier("parameters", &p.name)?;
            if !p.default.is_finite() {
                return Err(format!(
                    "parameters: `{}` default {} is not finite",
                    p.name, p.default
                ));
            }
        }
        unique("parameters", self.parameters.iter().map(|p| &p.name))?;
        let p = self.parameters.len();
        for name in &self.load_points {
            check_identifier("load_points", name)?;
        }
        unique("load_points", self.load_points.iter())?;
        let names: Vec<&str> = self.functions.iter().map(|f| f.name.as_str()).collect();
        let mut want = vec!["mass_matrix_and_bias", "energies"];
        if !self.load_points.is_empty() {
            want.push("load_generalized_force");
        }
        if self.derivatives {
            want.push("derivatives");
        }
        if self.forward_dynamics {
            want.push("forward_dynamics");
        }
        if names != want {
            return Err(format!(
                "functions: expected {want:?} ({} load points, derivatives {}, forward_dynamics {}), found {names:?}",
                self.load_points.len(),
                self.derivatives,
                self.forward_dynamics
            ));
        }
        let common = [
            ("q", vec![n]),
            ("qd", vec![n]),
            ("base", vec![BASE_INPUTS]),
            ("params", vec![p]),
        ];
        for f in &self.functions {
            // the signature of each function by its name (docs/ir.md)
            let mut inputs = common.to_vec();
            let outputs: Vec<(&str, Vec<usize>, bool)> = match f.name.as_str() {
                "mass_matrix_and_bias" => vec![("J", vec![n, n], true), ("f", vec![n], false)],
                "energies" => vec![("K", vec![], false), ("U", vec![], false)],
                "load_generalized_force" => {
                    inputs.push(("load", vec![6 * self.load_points.len()]));
                    vec![("Q", vec![n], false)]
                }
                "forward_dynamics" => {
                    inputs.push(("xi", vec![n]));
                    vec![("qdd", vec![n], false)]
                }
                _ => {
                    inputs.push(("a", vec![n]));
                    DERIVATIVE_OUTPUTS
                        .iter()
                        .map(|&(name, columns)| (name, vec![n, columns.unwrap_or(n)], false))
                        .collect()
                }
            };
            validate_function(f, &inputs, &outputs)
                .map_err(|e| format!("function `{}`: {e}", f.name))?;
        }
        Ok(())
    }
}

fn unique<'a>(field: &str, names: impl Iterator<Item = &'a String>) -> Result<(), String> {
    let mut seen = std::collections::BTreeSet::new();
    for name in names {
        if !seen.insert(name) {
            return Err(format!("{field}: `{name}` appears twice"));
        }
    }
    Ok(())
}

/// Parameter and module names become Rust identifiers in the emitted code.
fn check_identifier(field: &str, name: &str) -> Result<(), String> {
    let mut chars = name.chars();
    let first_ok = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    let rest_ok = chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !first_ok || !rest_ok || name == "_" || syn::parse_str::<syn::Ident>(name).is_err() {
        return Err(format!(
            "{field}: `{name}` is not a Rust identifier (ASCII letters, digits, `_`; no keyword)"
        ));
    }
    Ok(())
}

fn validate_function(
    f: &Function,
    inputs: &[(&str, Vec<usize>)],
    outputs: &[(&str, Vec<usize>, bool)],
) -> Result<(), String> {
    let found: Vec<(&str, &Vec<usize>)> = f
        .inputs
        .iter()
        .map(|i| (i.name.as_str(), &i.shape))
        .collect();
    let want: Vec<(&str, &Vec<usize>)> = inputs.iter().map(|(n, s)| (*n, s)).collect();
    if found != want {
        return Err(format!("inputs: expected {want:?}, found {found:?}"));
    }
    let found: Vec<_> = f
        .outputs
        .iter()
        .map(|o| (o.name.as_str(), &o.shape, o.symmetric))
        .collect();
    let want: Vec<_> = outputs.iter().map(|(n, s, y)| (*n, s, *y)).collect();
    if found != want {
        return Err(format!(
            "outputs (name, shape, symmetric): expected {want:?}, found {found:?}"
        ));
    }
    for (i, op) in f.ops.iter().enumerate() {
        if let Op::Input { input, index } = *op {
            let Some(port) = f.inputs.get(input) else {
                return Err(format!(
                    "op {i}: input {input} does not exist ({} inputs)",
                    f.inputs.len()
                ));
            };
            let len: usize = port.shape.iter().product();
            if index >= len {
                return Err(format!(
                    "op {i}: element {index} of input `{}` (length {len})",
                    port.name
                ));
            }
        }
        for a in op.args() {
            if a >= i {
                return Err(format!(
                    "op {i}: argument {a} is not an earlier op (SSA order)"
                ));
            }
        }
    }
    for o in &f.outputs {
        validate_output(o, f.ops.len()).map_err(|e| format!("output `{}`: {e}", o.name))?;
    }
    if f.reference.is_empty() {
        return Err("reference: no CasADi evaluation to check against".into());
    }
    Ok(())
}

fn validate_output(o: &Output, n_ops: usize) -> Result<(), String> {
    if o.nonzeros.len() != o.values.len() {
        return Err(format!(
            "{} nonzeros but {} values",
            o.nonzeros.len(),
            o.values.len()
        ));
    }
    let mut previous: Option<&Vec<usize>> = None;
    for (k, index) in o.nonzeros.iter().enumerate() {
        if index.len() != o.shape.len() {
            return Err(format!(
                "nonzeros[{k}] = {index:?} does not index shape {:?}",
                o.shape
            ));
        }
        if index.iter().zip(&o.shape).any(|(i, len)| i >= len) {
            return Err(format!(
                "nonzeros[{k}] = {index:?} is outside shape {:?}",
                o.shape
            ));
        }
        if o.symmetric && index[0] > index[1] {
            return Err(format!(
                "nonzeros[{k}] = {index:?}: a symmetric output lists only i ≤ j"
            ));
        }
        if previous.is_some_and(|p| p >= index) {
            return Err(format!(
                "nonzeros[{k}] = {index:?}: not in increasing row-major order"
            ));
        }
        previous = Some(index);
        if o.values[k] >= n_ops {
            return Err(format!(
                "values[{k}] = {} is not an op ({n_ops} ops)",
                o.values[k]
            ));
        }
    }
    if o.symmetric && (o.shape.len() != 2 || o.shape[0] != o.shape[1]) {
        return Err(format!(
            "symmetric output of non-square shape {:?}",
            o.shape
        ));
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A hand-written IR of a 2-dof mechanism; see `tiny_ir_text` in the interpreter tests for
    /// what it computes.
    pub(crate) fn tiny_ir_text() -> String {
        include_str!("../tests/data/tiny.json").to_string()
    }

    #[test]
    fn tiny_ir_loads() {
        let ir = IrFile::parse(&tiny_ir_text(), Path::new("tiny.json")).unwrap();
        assert_eq!(ir.dof(), 3);
        assert_eq!(ir.mass_matrix_and_bias().outputs[0].values.len(), 4);
        assert_eq!(ir.energies().reference.len(), 1);
    }

    fn refused(edit: impl Fn(&mut serde_json::Value)) -> String {
        let mut v: serde_json::Value = serde_json::from_str(&tiny_ir_text()).unwrap();
        edit(&mut v);
        let text = serde_json::to_string(&v).unwrap();
        let e = IrFile::parse(&text, Path::new("bad.json")).unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("bad.json: "), "{s}");
        s
    }

    #[test]
    fn bad_files_are_refused_with_the_place() {
        let s = refused(|v| v["functions"][0]["ops"][3] = serde_json::json!(["mul", 3, 0]));
        assert!(s.contains("op 3: argument 3 is not an earlier op"), "{s}");
        let s = refused(|v| v["functions"][0]["ops"][3] = serde_json::json!(["sin", 0, 1]));
        assert!(s.contains("op 3: `sin` takes 1 argument"), "{s}");
        let s = refused(|v| v["functions"][0]["ops"][0] = serde_json::json!(["input", 0, 7]));
        assert!(s.contains("op 0: element 7 of input `q`"), "{s}");
        let s = refused(|v| v["functions"][0]["ops"][0] = serde_json::json!(["exp", 0]));
        assert!(s.contains("unknown op `exp`"), "{s}");
        let s = refused(|v| v["functions"][0]["outputs"][0]["values"] = serde_json::json!([1]));
        assert!(s.contains("output `J`: 4 nonzeros but 1 values"), "{s}");
        let s = refused(|v| {
            v["functions"][0]["outputs"][0]["nonzeros"] =
                serde_json::json!([[0, 0], [1, 0], [1, 1], [2, 2]])
        });
        assert!(s.contains("lists only i ≤ j"), "{s}");
        let s = refused(|v| {
            v["functions"][0]["inputs"][0]["shape"] = serde_json::json!([2]);
            v["functions"][0]["reference"] = serde_json::json!([]);
        });
        assert!(s.contains("inputs: expected"), "{s}");
        let s = refused(|v| {
            v["functions"][0]["reference"][0]["outputs"]["f"] = serde_json::json!([1.0])
        });
        assert!(s.contains("reference 0, outputs: `f`"), "{s}");
        let s = refused(|v| v["parameters"][0]["name"] = serde_json::json!("fn"));
        assert!(s.contains("`fn` is not a Rust identifier"), "{s}");
        let s = refused(|v| v["forward_dynamics"] = serde_json::json!(true));
        assert!(s.contains("forward_dynamics true), found"), "{s}");
        let s = refused(|v| v["schema"] = serde_json::json!("eomgen-ir/2"));
        assert!(s.contains("schema"), "{s}");
    }
}
