//! The IR interpreter: evaluates an IR function op by op, in the order CasADi's algorithm does.
//!
//! [`IrFunction`] owns a work buffer with one slot per op, allocated once at construction;
//! [`IrFunction::eval`] does not allocate. [`IrDynamics`] is an IR plus parameter values, a
//! [`Dynamics`] that needs no generated code (slow, but available the moment the IR exists).

use eomgen_runtime::{BaseMotion, Dynamics, Energies, MechanismDerivatives};
use nalgebra::{DMatrix, DVector};

use crate::ir::{BinaryOp, Function, IrFile, Op, Output, UnaryOp};

/// Value of one binary op, exactly as the emitted code computes it.
pub fn binary(op: BinaryOp, a: f64, b: f64) -> f64 {
    match op {
        BinaryOp::Add => a + b,
        BinaryOp::Sub => a - b,
        BinaryOp::Mul => a * b,
        BinaryOp::Div => a / b,
        BinaryOp::Pow => a.powf(b),
    }
}

/// Value of one unary op, exactly as the emitted code computes it.
pub fn unary(op: UnaryOp, a: f64) -> f64 {
    match op {
        UnaryOp::Neg => -a,
        UnaryOp::Sq => a * a,
        UnaryOp::Twice => a + a,
        UnaryOp::Inv => 1.0 / a,
        UnaryOp::Sqrt => a.sqrt(),
        // the emitted code's sine and cosine (`eomgen_runtime::trig`), so that the portable
        // emitted functions are this interpreter's value bit for bit
        UnaryOp::Sin => eomgen_runtime::trig::sin(a),
        UnaryOp::Cos => eomgen_runtime::trig::cos(a),
        UnaryOp::Tan => a.tan(),
        UnaryOp::Abs => a.abs(),
    }
}

/// One IR function ready to evaluate: its ops, outputs and a preallocated work buffer.
#[derive(Debug, Clone)]
pub struct IrFunction {
    ops: Vec<Op>,
    outputs: Vec<Output>,
    input_lens: Vec<usize>,
    work: Vec<f64>,
}

impl IrFunction {
    /// Prepares `function` (validated by [`IrFile::load`]) for evaluation.
    pub fn new(function: &Function) -> IrFunction {
        IrFunction {
            ops: function.ops.clone(),
            outputs: function.outputs.clone(),
            input_lens: function
                .inputs
                .iter()
                .map(|i| i.shape.iter().product())
                .collect(),
            work: vec![0.0; function.ops.len()],
        }
    }

    /// Dense length of each output (row-major), in output order.
    pub fn output_lens(&self) -> Vec<usize> {
        self.outputs.iter().map(Output::len).collect()
    }

    /// Evaluates the function: `inputs` one flat slice per input, `outputs` one dense row-major
    /// slice per output. Structural zeros are written as 0 and the mirror `(j, i)` of every
    /// listed entry of a symmetric output is filled in. Does not allocate.
    ///
    /// # Panics
    /// If the number or lengths of `inputs` / `outputs` differ from the function's shapes.
    pub fn eval(&mut self, inputs: &[&[f64]], outputs: &mut [&mut [f64]]) {
        assert_eq!(
            inputs.len(),
            self.input_lens.len(),
            "IR function: number of inputs"
        );
        for (k, (input, &len)) in inputs.iter().zip(&self.input_lens).enumerate() {
            assert_eq!(input.len(), len, "IR function: length of input {k}");
        }
        assert_eq!(
            outputs.len(),
            self.outputs.len(),
            "IR function: number of outputs"
        );
        for (i, op) in self.ops.iter().enumerate() {
            let value = match *op {
                Op::Input { input, index } => inputs[input][index],
                Op::Const(x) => x,
                Op::Binary(b, x, y) => binary(b, self.work[x], self.work[y]),
                Op::Unary(u, x) => unary(u, self.work[x]),
            };
            self.work[i] = value;
        }
        for (spec, out) in self.outputs.iter().zip(outputs.iter_mut()) {
            assert_eq!(
                out.len(),
                spec.len(),
                "IR function: length of output `{}`",
                spec.name
            );
            out.fill(0.0);
            for (k, &v) in spec.values.iter().enumerate() {
                let (at, mirror) = spec.positions(k);
                out[at] = self.work[v];
                if let Some(m) = mirror {
                    out[m] = self.work[v];
                }
            }
        }
    }
}

/// An IR and parameter values: a [`Dynamics`] evaluated by the interpreter.
#[derive(Debug, Clone)]
pub struct IrDynamics {
    dof: usize,
    mass_matrix_and_bias: IrFunction,
    energies: IrFunction,
    /// `load_generalized_force` and its number of load points, for a model with load points.
    load: Option<(IrFunction, usize)>,
    /// `derivatives` and its four dense row-major outputs, for a model that asked for it.
    derivatives: Option<(IrFunction, [Vec<f64>; 4])>,
    /// `forward_dynamics`, for a module the deriver kept it for (docs/ir.md).
    forward_dynamics: Option<IrFunction>,
    /// Parameter values in IR order (empty in fixed mode).
    params: Vec<f64>,
    j: Vec<f64>,
    f: Vec<f64>,
}

impl IrDynamics {
    /// The IR with its parameters at their defaults.
    pub fn new(ir: &IrFile) -> IrDynamics {
        IrDynamics {
            dof: ir.dof(),
            mass_matrix_and_bias: IrFunction::new(ir.mass_matrix_and_bias()),
            energies: IrFunction::new(ir.energies()),
            load: ir
                .load_generalized_force()
                .map(|f| (IrFunction::new(f), ir.load_points.len())),
            derivatives: ir.derivatives().map(|f| {
                let function = IrFunction::new(f);
                let outs: Vec<Vec<f64>> = function
                    .output_lens()
                    .into_iter()
                    .map(|len| vec![0.0; len])
                    .collect();
                let outs: [Vec<f64>; 4] = outs.try_into().expect("four outputs (validated)");
                (function, outs)
            }),
            forward_dynamics: ir.forward_dynamics().map(IrFunction::new),
            params: ir.parameter_values(),
            j: vec![0.0; ir.dof() * ir.dof()],
            f: vec![0.0; ir.dof()],
        }
    }

    /// The IR with the given parameter values (IR order); `None` if their number is wrong.
    pub fn with_parameters(ir: &IrFile, params: &[f64]) -> Option<IrDynamics> {
        (params.len() == ir.parameters.len()).then(|| {
            let mut d = IrDynamics::new(ir);
            d.params.copy_from_slice(params);
            d
        })
    }

    /// The parameter values in IR order.
    pub fn parameters(&self) -> &[f64] {
        &self.params
    }

    /// Dense row-major `J` and `f` into plain slices (`n·n` and `n`).
    pub fn eval_dense(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        j: &mut [f64],
        f: &mut [f64],
    ) {
        let b = base.to_array();
        self.mass_matrix_and_bias
            .eval(&[q, qd, &b, &self.params], &mut [j, f]);
    }
}

impl Dynamics for IrDynamics {
    fn dof(&self) -> usize {
        self.dof
    }

    /// `mass_matrix` / `bias` are resized if they do not have the model's size (allocating
    /// only then); `q`, `qd` must have length [`Dynamics::dof`] (panics otherwise).
    fn mass_matrix_and_bias(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        mass_matrix: &mut DMatrix<f64>,
        bias: &mut DVector<f64>,
    ) {
        let b = base.to_array();
        self.mass_matrix_and_bias
            .eval(&[q, qd, &b, &self.params], &mut [&mut self.j, &mut self.f]);
        let n = self.dof;
        if mass_matrix.shape() != (n, n) {
            mass_matrix.resize_mut(n, n, 0.0);
        }
        if bias.len() != n {
            bias.resize_vertically_mut(n, 0.0);
        }
        for i in 0..n {
            for k in 0..n {
                mass_matrix[(i, k)] = self.j[i * n + k];
            }
            bias[i] = self.f[i];
        }
    }

    fn energies(&mut self, q: &[f64], qd: &[f64], base: &BaseMotion) -> Energies {
        let b = base.to_array();
        let (mut k, mut u) = ([0.0], [0.0]);
        self.energies
            .eval(&[q, qd, &b, &self.params], &mut [&mut k, &mut u]);
        Energies {
            kinetic: k[0],
            potential: u[0],
        }
    }

    fn load_point_count(&self) -> usize {
        self.load.as_ref().map_or(0, |(_, m)| *m)
    }

    /// Adds `Q` to `out`; uses the `f` buffer and zero rates (`Q` does not depend on `q̇`).
    fn load_generalized_force(
        &mut self,
        q: &[f64],
        base: &BaseMotion,
        load: &[f64],
        out: &mut [f64],
    ) {
        let Some((function, _)) = self.load.as_mut() else {
            assert!(
                load.is_empty(),
                "load_generalized_force: the IR has no load points"
            );
            return;
        };
        let b = base.to_array();
        self.j.fill(0.0); // n·n ≥ n zeros for the rates
        let n = self.dof;
        function.eval(
            &[q, &self.j[..n], &b, &self.params, load],
            &mut [&mut self.f],
        );
        out.iter_mut().zip(&self.f).for_each(|(o, x)| *o += x);
    }

    /// The IR's `derivatives`, for a model that asked for it (else `false`); `out`'s matrices
    /// are resized if they do not have the model's shapes (allocating only then).
    fn derivatives(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        a: &[f64],
        out: &mut MechanismDerivatives,
    ) -> bool {
        let Some((function, outs)) = self.derivatives.as_mut() else {
            return false;
        };
        let b = base.to_array();
        let [df_dq, df_dqd, dja_dq, df_dbase] = outs;
        function.eval(
            &[q, qd, &b, &self.params, a],
            &mut [df_dq, df_dqd, dja_dq, df_dbase],
        );
        out.set_row_major(self.dof, [df_dq, df_dqd, dja_dq, df_dbase]);
        true
    }

    /// The IR's `forward_dynamics` (`q̈` from `Ξ` by the articulated-body algorithm), for a
    /// module that has it (else `false`, nothing written).
    fn forward_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        xi: &[f64],
        qdd: &mut [f64],
    ) -> bool {
        let Some(function) = self.forward_dynamics.as_mut() else {
            return false;
        };
        let b = base.to_array();
        function.eval(&[q, qd, &b, &self.params, xi], &mut [qdd]);
        true
    }
}

/// Worst disagreement of the interpreter with the IR's CasADi reference evaluations, relative
/// to the largest entry of each output: CasADi's `sin` and `cos` are glibc's, the
/// interpreter's `eomgen_runtime::trig`'s, an ulp apart at times, and an entry that is a
/// cancellation of larger terms carries the terms' differences, not its own magnitude's. The
/// accelerations of `forward_dynamics` solve `J q̈ = Ξ + f`, which magnifies those ulps by up
/// to `J`'s condition number: their difference is divided by `κ(J)` at the point (from
/// `mass_matrix_and_bias`'s reference there, [`reference_condition`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceCheck {
    /// Largest `|a − b| / max_k max(|a_k|, |b_k|)` over every entry of an output (0 where the
    /// output is all zeros, infinite where a value is NaN), divided by `κ(J)` for
    /// `forward_dynamics`.
    pub worst_relative: f64,
    /// Where: function, reference index, output, flat entry, interpreter value, CasADi value.
    pub worst_at: Option<(String, usize, String, usize, f64, f64)>,
}

/// `|a − b| / scale`, 0 when `a == b`, infinite when one is NaN.
fn normwise_difference(a: f64, b: f64, scale: f64) -> f64 {
    if a == b {
        return 0.0;
    }
    let d = (a - b).abs() / scale;
    if d.is_nan() { f64::INFINITY } else { d }
}

/// `κ₂(J)` (at least 1) of `mass_matrix_and_bias`'s reference `r`, for a reference of
/// `function` at the same `q`, `q̇`, base motion and parameters; 1 for any other function (or
/// a reference at other inputs).
pub fn reference_condition(ir: &IrFile, function: &Function, r: usize) -> f64 {
    let mb = ir.mass_matrix_and_bias();
    let (Some(here), Some(there)) = (function.reference.get(r), mb.reference.get(r)) else {
        return 1.0;
    };
    let j = mb.output_index("J").map(|k| &there.outputs[k]);
    match j {
        Some(j) if function.name == "forward_dynamics" && here.inputs[..4] == there.inputs[..] => {
            let n = ir.dof();
            let eigen = DMatrix::from_row_slice(n, n, j).symmetric_eigenvalues();
            let (lo, hi) = eigen.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &x| {
                (lo.min(x.abs()), hi.max(x.abs()))
            });
            (hi / lo).max(1.0)
        }
        _ => 1.0,
    }
}

/// Evaluates every function of `ir` at its reference points and compares entry by entry.
pub fn check_references(ir: &IrFile) -> ReferenceCheck {
    let mut check = ReferenceCheck {
        worst_relative: 0.0,
        worst_at: None,
    };
    for function in &ir.functions {
        let mut f = IrFunction::new(function);
        let mut outs: Vec<Vec<f64>> = f.output_lens().into_iter().map(|n| vec![0.0; n]).collect();
        for (r, reference) in function.reference.iter().enumerate() {
            let inputs: Vec<&[f64]> = reference.inputs.iter().map(Vec::as_slice).collect();
            let mut out_slices: Vec<&mut [f64]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
            f.eval(&inputs, &mut out_slices);
            let condition = reference_condition(ir, function, r);
            for ((spec, got), want) in function.outputs.iter().zip(&outs).zip(&reference.outputs) {
                let scale = condition * got.iter().chain(want).fold(0.0f64, |m, x| m.max(x.abs()));
                for (k, (&a, &b)) in got.iter().zip(want).enumerate() {
                    let d = normwise_difference(a, b, scale);
                    if d > check.worst_relative || (d.is_infinite() && check.worst_at.is_none()) {
                        check.worst_relative = d;
                        check.worst_at =
                            Some((function.name.clone(), r, spec.name.clone(), k, a, b));
                    }
                }
            }
        }
    }
    check
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::tests::tiny_ir_text;
    use std::path::Path;

    fn tiny() -> IrFile {
        IrFile::parse(&tiny_ir_text(), Path::new("tiny.json")).unwrap()
    }

    /// The tiny IR (see `tests/data/make_tiny.py`) computes, with params `[m, l]`:
    /// `J = [[m l², m l cos b, 0], [m l cos b, m/2, 0], [0, 0, 2m]]`,
    /// `f = [m l sin b ȧ², −m l sin b ȧ², δ m + m cos b]`, `K = m (ȧ² + ḃ²)/2`,
    /// `U = (√|c|/l − |c|^0.5)/l`; its references are those closed forms evaluated by Python.
    #[test]
    fn interpreter_matches_closed_form_references() {
        let check = check_references(&tiny());
        assert!(check.worst_relative <= 1e-15, "{check:?}");
    }

    #[test]
    fn dynamics_fills_mirror_and_zeros() {
        let ir = tiny();
        let mut d = IrDynamics::with_parameters(&ir, &[2.0, 0.5]).unwrap();
        assert!(IrDynamics::with_parameters(&ir, &[2.0]).is_none());
        let mut j = DMatrix::from_element(3, 3, f64::NAN);
        let mut f = DVector::from_element(3, f64::NAN);
        let q = [0.0, 0.4, -0.25];
        let qd = [1.0, 2.0, 0.0];
        let mut base = BaseMotion::FIXED;
        base.angles[0] = 0.5;
        d.mass_matrix_and_bias(&q, &qd, &base, &mut j, &mut f);
        let (m, l, b) = (2.0_f64, 0.5_f64, 0.4_f64);
        assert_eq!(j[(0, 0)], m * l * l);
        assert_eq!(j[(0, 1)], j[(1, 0)]);
        assert!((j[(1, 0)] - m * l * b.cos()).abs() < 1e-15);
        assert_eq!(
            (j[(0, 2)], j[(2, 0)], j[(1, 2)], j[(2, 1)]),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert_eq!(j[(2, 2)], 2.0 * m);
        assert!((f[0] - m * l * b.sin()).abs() < 1e-15 && f[1] == -f[0]);
        assert!((f[2] - (0.5 * m + m * b.cos())).abs() < 1e-15);
        let e = d.energies(&q, &qd, &base);
        assert_eq!(e.kinetic, 0.5 * m * 5.0);
        // √|c|/l − |c|^0.5 = 0.5/0.5 − 0.5 = 0.5, times 1/l = 1.
        assert!((e.potential - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_wrong_reference_is_found() {
        let mut ir = tiny();
        ir.functions[1].reference[0].outputs[1][0] *= 1.0 + 1e-12;
        let check = check_references(&ir);
        assert!(check.worst_relative > 9e-13, "{check:?}");
        assert_eq!(check.worst_at.unwrap().2, "U");
    }
}
