//! From an IR function to the statements the emitter writes: value numbering, dead-op removal
//! and `sin_cos` fusion, with the arithmetic-op count of the result.
//!
//! Every rewrite keeps the value bit for bit: value numbering only merges ops that compute the
//! same operation on the same values (`a + b` and `b + a` are the same IEEE result), fusion
//! replaces `sin x` and `cos x` by `x.sin_cos()`, which returns exactly both.

use std::collections::HashMap;

use crate::interp::{binary, unary};
use crate::ir::{BinaryOp, Function, Op, UnaryOp};

/// What a statement reads or an output entry is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operand {
    /// Element `index` of input `input` (read once, at the top of the function).
    Input { input: usize, index: usize },
    /// A literal.
    Const(f64),
    /// The temporary defined by the statement of IR op `op`.
    Temp(usize),
}

/// One `let` of the emitted code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stmt {
    Unary { dst: usize, op: UnaryOp, a: Operand },
    Binary { dst: usize, op: BinaryOp, a: Operand, b: Operand },
    /// `let (sin, cos) = a.sin_cos();`: counts as two operations.
    SinCos { sin: usize, cos: usize, a: Operand },
}

impl Stmt {
    /// Arithmetic operations of the statement (a fused `sin_cos` counts 2).
    pub fn op_count(&self) -> usize {
        match self {
            Stmt::SinCos { .. } => 2,
            _ => 1,
        }
    }
}

/// The statements of one function and the operand of every listed output entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub stmts: Vec<Stmt>,
    /// `outputs[o][k]`: the value of entry `nonzeros[k]` of output `o`.
    pub outputs: Vec<Vec<Operand>>,
    /// Which elements of each input are read, `used_inputs[i][k]`.
    pub used_inputs: Vec<Vec<bool>>,
}

impl Plan {
    /// Arithmetic operations of the emitted code (a fused `sin_cos` counts 2).
    pub fn op_count(&self) -> usize {
        self.stmts.iter().map(Stmt::op_count).sum()
    }

    /// Number of `sin_cos` fusions.
    pub fn fused_sin_cos(&self) -> usize {
        self.stmts.iter().filter(|s| matches!(s, Stmt::SinCos { .. })).count()
    }

    /// Builds the plan of `f` (validated by [`crate::ir::IrFile::load`]).
    pub fn new(f: &Function) -> Plan {
        // Value numbering: canon[i] is the first op computing what op i computes.
        #[derive(PartialEq, Eq, Hash)]
        enum Key {
            Input(usize, usize),
            Const(u64),
            Binary(BinaryOp, usize, usize),
            Unary(UnaryOp, usize),
        }
        let mut canon = Vec::with_capacity(f.ops.len());
        let mut seen: HashMap<Key, usize> = HashMap::new();
        for (i, op) in f.ops.iter().enumerate() {
            let key = match *op {
                Op::Input { input, index } => Key::Input(input, index),
                Op::Const(x) => Key::Const(x.to_bits()),
                Op::Binary(b, x, y) => {
                    let (x, y) = (canon[x], canon[y]);
                    let commutes = matches!(b, BinaryOp::Add | BinaryOp::Mul);
                    if commutes && y < x { Key::Binary(b, y, x) } else { Key::Binary(b, x, y) }
                }
                Op::Unary(u, x) => Key::Unary(u, canon[x]),
            };
            canon.push(*seen.entry(key).or_insert(i));
        }

        // Liveness, from the output entries back.
        let mut live = vec![false; f.ops.len()];
        let mut stack: Vec<usize> = f.outputs.iter().flat_map(|o| o.values.iter().map(|&v| canon[v])).collect();
        while let Some(i) = stack.pop() {
            if !live[i] {
                live[i] = true;
                stack.extend(f.ops[i].args().map(|a| canon[a]));
            }
        }

        let operand = |i: usize| -> Operand {
            let i = canon[i];
            match f.ops[i] {
                Op::Input { input, index } => Operand::Input { input, index },
                Op::Const(x) => Operand::Const(x),
                _ => Operand::Temp(i),
            }
        };

        // sin/cos pairs of one live argument: the later of the two is folded into the earlier.
        let mut sin_of: HashMap<usize, usize> = HashMap::new();
        let mut cos_of: HashMap<usize, usize> = HashMap::new();
        for (i, op) in f.ops.iter().enumerate() {
            match *op {
                Op::Unary(UnaryOp::Sin, a) if live[i] && canon[i] == i => {
                    sin_of.insert(canon[a], i);
                }
                Op::Unary(UnaryOp::Cos, a) if live[i] && canon[i] == i => {
                    cos_of.insert(canon[a], i);
                }
                _ => {}
            }
        }

        let mut stmts = Vec::new();
        for (i, op) in f.ops.iter().enumerate() {
            if !live[i] || canon[i] != i {
                continue;
            }
            match *op {
                Op::Input { .. } | Op::Const(_) => {}
                Op::Unary(u @ (UnaryOp::Sin | UnaryOp::Cos), a) => {
                    let (s, c) = (sin_of.get(&canon[a]), cos_of.get(&canon[a]));
                    match (s, c) {
                        (Some(&s), Some(&c)) if s.min(c) == i => {
                            stmts.push(Stmt::SinCos { sin: s, cos: c, a: operand(a) })
                        }
                        (Some(_), Some(_)) => {} // emitted with its partner
                        _ => stmts.push(Stmt::Unary { dst: i, op: u, a: operand(a) }),
                    }
                }
                Op::Unary(u, a) => stmts.push(Stmt::Unary { dst: i, op: u, a: operand(a) }),
                Op::Binary(b, x, y) => {
                    stmts.push(Stmt::Binary { dst: i, op: b, a: operand(x), b: operand(y) })
                }
            }
        }

        let outputs = f.outputs.iter().map(|o| o.values.iter().map(|&v| operand(v)).collect()).collect();
        let mut used_inputs: Vec<Vec<bool>> =
            f.inputs.iter().map(|i| vec![false; i.shape.iter().product()]).collect();
        for (i, op) in f.ops.iter().enumerate() {
            if let Op::Input { input, index } = *op {
                if live[i] && canon[i] == i {
                    used_inputs[input][index] = true;
                }
            }
        }
        Plan { stmts, outputs, used_inputs }
    }

    /// Evaluates the plan as the emitted code does (dense row-major outputs, like
    /// [`crate::interp::IrFunction::eval`]); `work` needs one slot per IR op. For checks, not
    /// for speed.
    pub fn eval(&self, f: &Function, inputs: &[&[f64]], work: &mut [f64], outputs: &mut [Vec<f64>]) {
        let value = |work: &[f64], o: Operand| match o {
            Operand::Input { input, index } => inputs[input][index],
            Operand::Const(x) => x,
            Operand::Temp(i) => work[i],
        };
        for s in &self.stmts {
            match *s {
                Stmt::Unary { dst, op, a } => work[dst] = unary(op, value(work, a)),
                Stmt::Binary { dst, op, a, b } => work[dst] = binary(op, value(work, a), value(work, b)),
                Stmt::SinCos { sin, cos, a } => {
                    let (s, c) = value(work, a).sin_cos();
                    work[sin] = s;
                    work[cos] = c;
                }
            }
        }
        for ((spec, entries), out) in f.outputs.iter().zip(&self.outputs).zip(outputs.iter_mut()) {
            out.clear();
            out.resize(spec.len(), 0.0);
            for (k, &e) in entries.iter().enumerate() {
                let (at, mirror) = spec.positions(k);
                out[at] = value(work, e);
                if let Some(m) = mirror {
                    out[m] = out[at];
                }
            }
        }
    }
}
