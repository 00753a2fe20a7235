//! From an IR function to the statements the emitter writes: value numbering, dead-op removal,
//! `sin_cos` fusion and multiply-add pairing, with the arithmetic-op count of the result.
//!
//! Every rewrite keeps the value bit for bit: value numbering only merges ops that compute the
//! same operation on the same values (`a + b` and `b + a` are the same IEEE result), fusion
//! replaces `sin x` and `cos x` by `trig::sin_cos(x)`, which returns exactly both
//! (`eomgen_runtime::trig`: `sin` and `cos` are its two halves, bit for bit).
//!
//! Multiply-add pairing ([`Stmt::MulAdd`]) joins a product used once with the sum or difference
//! that uses it. The emitted code computes it over `eomgen_runtime::fused::MulAdd`: with two
//! roundings in the portable variant (`a * b + c`, bit for bit the interpreter's value), with one
//! in the variant compiled for FMA, whose values differ from the interpreter's by rounding only
//! (the emitter bounds the difference entry by entry, [`crate::rounding`]).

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
    Unary {
        dst: usize,
        op: UnaryOp,
        a: Operand,
    },
    Binary {
        dst: usize,
        op: BinaryOp,
        a: Operand,
        b: Operand,
    },
    /// `let (sin, cos) = trig::sin_cos(a);`: counts as two operations.
    SinCos {
        sin: usize,
        cos: usize,
        a: Operand,
    },
    /// `let dst = mul_add(a, b, c);` and its sign variants ([`Fused`]): a product and the sum or
    /// difference that was its only use. Counts as two operations, like the pair it replaces.
    MulAdd {
        dst: usize,
        kind: Fused,
        a: Operand,
        b: Operand,
        c: Operand,
    },
}

/// The three shapes of a product paired with a sum or difference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fused {
    /// `a b + c` (from `a*b + c` or `c + a*b`).
    MulAdd,
    /// `a b − c` (from `a*b - c`).
    MulSub,
    /// `c − a b` (from `c - a*b`).
    NegMulAdd,
}

impl Fused {
    /// The helper function the emitted code calls.
    pub fn helper(self) -> &'static str {
        match self {
            Fused::MulAdd => "mul_add",
            Fused::MulSub => "mul_sub",
            Fused::NegMulAdd => "neg_mul_add",
        }
    }

    /// With two roundings, as the IR computes it.
    pub fn unfused(self, a: f64, b: f64, c: f64) -> f64 {
        match self {
            Fused::MulAdd => a * b + c,
            Fused::MulSub => a * b - c,
            Fused::NegMulAdd => c - a * b,
        }
    }

    /// With one rounding, as an FMA computes it (negations are exact).
    pub fn fused(self, a: f64, b: f64, c: f64) -> f64 {
        match self {
            Fused::MulAdd => a.mul_add(b, c),
            Fused::MulSub => a.mul_add(b, -c),
            Fused::NegMulAdd => (-a).mul_add(b, c),
        }
    }
}

impl Stmt {
    /// Arithmetic operations of the statement (a fused `sin_cos` counts 2).
    pub fn op_count(&self) -> usize {
        match self {
            Stmt::SinCos { .. } | Stmt::MulAdd { .. } => 2,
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
        self.stmts
            .iter()
            .filter(|s| matches!(s, Stmt::SinCos { .. }))
            .count()
    }

    /// Number of multiply-add pairs.
    pub fn fused_mul_add(&self) -> usize {
        self.stmts
            .iter()
            .filter(|s| matches!(s, Stmt::MulAdd { .. }))
            .count()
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
                    if commutes && y < x {
                        Key::Binary(b, y, x)
                    } else {
                        Key::Binary(b, x, y)
                    }
                }
                Op::Unary(u, x) => Key::Unary(u, canon[x]),
            };
            canon.push(*seen.entry(key).or_insert(i));
        }

        // Liveness, from the output entries back.
        let mut live = vec![false; f.ops.len()];
        let mut stack: Vec<usize> = f
            .outputs
            .iter()
            .flat_map(|o| o.values.iter().map(|&v| canon[v]))
            .collect();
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
                        (Some(&s), Some(&c)) if s.min(c) == i => stmts.push(Stmt::SinCos {
                            sin: s,
                            cos: c,
                            a: operand(a),
                        }),
                        (Some(_), Some(_)) => {} // emitted with its partner
                        _ => stmts.push(Stmt::Unary {
                            dst: i,
                            op: u,
                            a: operand(a),
                        }),
                    }
                }
                Op::Unary(u, a) => stmts.push(Stmt::Unary {
                    dst: i,
                    op: u,
                    a: operand(a),
                }),
                Op::Binary(b, x, y) => stmts.push(Stmt::Binary {
                    dst: i,
                    op: b,
                    a: operand(x),
                    b: operand(y),
                }),
            }
        }

        let outputs: Vec<Vec<Operand>> = f
            .outputs
            .iter()
            .map(|o| o.values.iter().map(|&v| operand(v)).collect())
            .collect();
        let stmts = pair_multiply_adds(stmts, &outputs);
        let mut used_inputs: Vec<Vec<bool>> = f
            .inputs
            .iter()
            .map(|i| vec![false; i.shape.iter().product()])
            .collect();
        for (i, op) in f.ops.iter().enumerate() {
            if let Op::Input { input, index } = *op
                && live[i]
                && canon[i] == i
            {
                used_inputs[input][index] = true;
            }
        }
        Plan {
            stmts,
            outputs,
            used_inputs,
        }
    }

    /// Evaluates the plan as the emitted code does (dense row-major outputs, like
    /// [`crate::interp::IrFunction::eval`]); `work` needs one slot per IR op. `fused`: the
    /// multiply-adds with one rounding (a build with FMA) instead of two. For checks, not for
    /// speed.
    pub fn eval(
        &self,
        f: &Function,
        inputs: &[&[f64]],
        fused: bool,
        work: &mut [f64],
        outputs: &mut [Vec<f64>],
    ) {
        let value = |work: &[f64], o: Operand| match o {
            Operand::Input { input, index } => inputs[input][index],
            Operand::Const(x) => x,
            Operand::Temp(i) => work[i],
        };
        for s in &self.stmts {
            match *s {
                Stmt::Unary { dst, op, a } => work[dst] = unary(op, value(work, a)),
                Stmt::Binary { dst, op, a, b } => {
                    work[dst] = binary(op, value(work, a), value(work, b))
                }
                Stmt::SinCos { sin, cos, a } => {
                    let (s, c) = eomgen_runtime::trig::sin_cos(value(work, a));
                    work[sin] = s;
                    work[cos] = c;
                }
                Stmt::MulAdd { dst, kind, a, b, c } => {
                    let (a, b, c) = (value(work, a), value(work, b), value(work, c));
                    work[dst] = if fused {
                        kind.fused(a, b, c)
                    } else {
                        kind.unfused(a, b, c)
                    };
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

/// Joins each product whose only use is a sum or difference with that use into one
/// [`Stmt::MulAdd`]; the product's own statement goes.
fn pair_multiply_adds(stmts: Vec<Stmt>, outputs: &[Vec<Operand>]) -> Vec<Stmt> {
    let mut uses: HashMap<usize, usize> = HashMap::new();
    let mut count = |o: Operand| {
        if let Operand::Temp(t) = o {
            *uses.entry(t).or_insert(0) += 1;
        }
    };
    for s in &stmts {
        match *s {
            Stmt::Unary { a, .. } | Stmt::SinCos { a, .. } => count(a),
            Stmt::Binary { a, b, .. } => {
                count(a);
                count(b);
            }
            Stmt::MulAdd { a, b, c, .. } => {
                count(a);
                count(b);
                count(c);
            }
        }
    }
    outputs.iter().flatten().for_each(|&o| count(o));

    // the products that may be paired: defined by a Mul statement, used exactly once
    let products: HashMap<usize, (Operand, Operand)> = stmts
        .iter()
        .filter_map(|s| match *s {
            Stmt::Binary {
                dst,
                op: BinaryOp::Mul,
                a,
                b,
            } if uses.get(&dst) == Some(&1) => Some((dst, (a, b))),
            _ => None,
        })
        .collect();
    let product = |o: Operand| match o {
        Operand::Temp(t) => products.get(&t).map(|&(a, b)| (t, a, b)),
        _ => None,
    };
    let mut paired: Vec<usize> = Vec::new();
    let mut out: Vec<Stmt> = stmts
        .iter()
        .map(|s| match *s {
            Stmt::Binary {
                dst,
                op: BinaryOp::Add,
                a,
                b,
            } => match (product(a), product(b)) {
                (Some((t, x, y)), _) => {
                    paired.push(t);
                    Stmt::MulAdd {
                        dst,
                        kind: Fused::MulAdd,
                        a: x,
                        b: y,
                        c: b,
                    }
                }
                (None, Some((t, x, y))) => {
                    paired.push(t);
                    Stmt::MulAdd {
                        dst,
                        kind: Fused::MulAdd,
                        a: x,
                        b: y,
                        c: a,
                    }
                }
                _ => *s,
            },
            Stmt::Binary {
                dst,
                op: BinaryOp::Sub,
                a,
                b,
            } => match (product(a), product(b)) {
                (Some((t, x, y)), _) => {
                    paired.push(t);
                    Stmt::MulAdd {
                        dst,
                        kind: Fused::MulSub,
                        a: x,
                        b: y,
                        c: b,
                    }
                }
                (None, Some((t, x, y))) => {
                    paired.push(t);
                    Stmt::MulAdd {
                        dst,
                        kind: Fused::NegMulAdd,
                        a: x,
                        b: y,
                        c: a,
                    }
                }
                _ => *s,
            },
            _ => *s,
        })
        .collect();
    paired.sort_unstable();
    out.retain(|s| !matches!(*s, Stmt::Binary { dst, op: BinaryOp::Mul, .. } if paired.binary_search(&dst).is_ok()));
    out
}

#[cfg(test)]
mod tests {
    use super::Fused;

    /// `a = 1 + 2⁻³⁰`, `b = 1 − 2⁻³⁰`: `a b = 1 − 2⁻⁶⁰` exactly, which rounds to 1. With
    /// `c = −1` the unfused forms give exactly 0, the fused ones keep `∓2⁻⁶⁰`.
    #[test]
    fn fused_and_unfused_differ_by_the_product_rounding_only() {
        let e = 2f64.powi(-30);
        let (a, b) = (1.0 + e, 1.0 - e);
        let tiny = 2f64.powi(-60);
        assert_eq!(Fused::MulAdd.unfused(a, b, -1.0), 0.0);
        assert_eq!(Fused::MulAdd.fused(a, b, -1.0), -tiny);
        assert_eq!(Fused::MulSub.unfused(a, b, 1.0), 0.0);
        assert_eq!(Fused::MulSub.fused(a, b, 1.0), -tiny);
        assert_eq!(Fused::NegMulAdd.unfused(a, b, 1.0), 0.0);
        assert_eq!(Fused::NegMulAdd.fused(a, b, 1.0), tiny);
        // away from cancellation both agree with the plain expression
        assert_eq!(Fused::NegMulAdd.unfused(3.0, 0.5, 2.0), 2.0 - 3.0 * 0.5);
    }
}
