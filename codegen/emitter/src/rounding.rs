//! A rounding-error bound of each output of a [`Plan`], for the emitter's self-check.
//!
//! The emitted code, evaluated portable or fused, and CasADi's own evaluation compute the same
//! expression graph with different roundings (a fused multiply-add rounds once, `sin_cos` and
//! CasADi's separate calls may differ by an ulp). How far apart they may lie depends on the
//! entry: a sum of large terms that nearly cancel carries the terms' rounding, far more than its
//! own magnitude's. So instead of one fixed tolerance the check bounds each output entry by a
//! first-order running error bound (forward error analysis, as in Higham, *Accuracy and
//! Stability of Numerical Algorithms*, 2nd ed., §3.1): every operation adds its own rounding,
//! `u |result|` with `u = 2⁻⁵³`, to the propagated bounds of its operands, weighted by the
//! operation's partial derivatives. Inputs and literals are exact. Library functions (`sin`,
//! `cos`, `tan`, `powf`) are charged a few ulps of their result.
//!
//! [`within_bound`] accepts a difference up to [`BOUND_FACTOR`] times the bound: one bound for
//! each side's rounding, and a factor 2 of margin for the first-order terms left out.

use crate::ir::{BinaryOp, Function, UnaryOp};
use crate::plan::{Operand, Plan, Stmt};

/// Unit roundoff of f64.
const U: f64 = f64::EPSILON / 2.0;

/// Rounding of a libm function, in units of its result (`sin`, `cos`, `tan`, `powf` are
/// faithful or nearly so; 2 ulps is generous).
const LIBM: f64 = 4.0 * U;

/// Accepted difference between two evaluations, in units of the bound.
pub const BOUND_FACTOR: f64 = 4.0;

/// `|b| e_a + |a| e_b`: the first-order error of a product.
fn product_error(a: f64, ea: f64, b: f64, eb: f64) -> f64 {
    b.abs() * ea + a.abs() * eb
}

fn unary_bound(op: UnaryOp, a: f64, ea: f64, r: f64) -> f64 {
    match op {
        UnaryOp::Neg | UnaryOp::Abs => ea,
        UnaryOp::Twice => 2.0 * ea,
        UnaryOp::Sq => 2.0 * a.abs() * ea + U * r.abs(),
        UnaryOp::Inv => ea * r * r + U * r.abs(),
        // d√a = da / (2√a); at a = 0 the bound is √e_a
        UnaryOp::Sqrt if r > 0.0 => ea / (2.0 * r) + U * r,
        UnaryOp::Sqrt => ea.sqrt(),
        UnaryOp::Sin | UnaryOp::Cos => ea + LIBM * r.abs(),
        UnaryOp::Tan => (1.0 + r * r) * ea + LIBM * r.abs(),
    }
}

fn binary_bound(op: BinaryOp, (a, ea): (f64, f64), (b, eb): (f64, f64), r: f64) -> f64 {
    match op {
        BinaryOp::Add | BinaryOp::Sub => ea + eb + U * r.abs(),
        BinaryOp::Mul => product_error(a, ea, b, eb) + U * r.abs(),
        BinaryOp::Div => (ea + r.abs() * eb) / b.abs() + U * r.abs(),
        // ∂aᵇ/∂a = b aᵇ / a, ∂aᵇ/∂b = aᵇ ln a
        BinaryOp::Pow => {
            let da = if a == 0.0 { 0.0 } else { (b * r / a).abs() };
            da * ea + (r * a.abs().ln()).abs() * eb + LIBM * r.abs()
        }
    }
}

/// The rounding-error bound of every output entry of `plan` at `inputs` (dense, row-major, as
/// [`Plan::eval`] gives the values). `work` must hold the plan's portable values at `inputs`
/// (from `Plan::eval(.., false, work, ..)`), `bounds` one slot per IR op.
pub fn output_bounds(
    plan: &Plan,
    f: &Function,
    inputs: &[&[f64]],
    work: &[f64],
    bounds: &mut [f64],
    outputs: &mut [Vec<f64>],
) {
    let value = |o: Operand| match o {
        Operand::Input { input, index } => inputs[input][index],
        Operand::Const(x) => x,
        Operand::Temp(i) => work[i],
    };
    let bound = |bounds: &[f64], o: Operand| match o {
        Operand::Temp(i) => bounds[i],
        _ => 0.0,
    };
    for s in &plan.stmts {
        match *s {
            Stmt::Unary { dst, op, a } => {
                bounds[dst] = unary_bound(op, value(a), bound(bounds, a), work[dst]);
            }
            Stmt::Binary { dst, op, a, b } => {
                let (x, y) = ((value(a), bound(bounds, a)), (value(b), bound(bounds, b)));
                bounds[dst] = binary_bound(op, x, y, work[dst]);
            }
            Stmt::SinCos { sin, cos, a } => {
                let ea = bound(bounds, a);
                bounds[sin] = ea + LIBM * work[sin].abs();
                bounds[cos] = ea + LIBM * work[cos].abs();
            }
            Stmt::MulAdd { dst, a, b, c, .. } => {
                let (x, y) = (value(a), value(b));
                let product = product_error(x, bound(bounds, a), y, bound(bounds, b));
                let rounding = U * ((x * y).abs() + work[dst].abs());
                bounds[dst] = product + bound(bounds, c) + rounding;
            }
        }
    }
    for ((spec, entries), out) in f.outputs.iter().zip(&plan.outputs).zip(outputs.iter_mut()) {
        out.clear();
        out.resize(spec.len(), 0.0);
        for (k, &e) in entries.iter().enumerate() {
            let (at, mirror) = spec.positions(k);
            out[at] = bound(bounds, e);
            if let Some(m) = mirror {
                out[m] = out[at];
            }
        }
    }
}

/// Whether `a` and `b`, two evaluations of one entry whose rounding-error bound is `bound`, lie
/// within [`BOUND_FACTOR`] bounds of each other (plus the smallest normal, for entries at 0).
pub fn within_bound(a: f64, b: f64, bound: f64) -> bool {
    a == b || (a - b).abs() <= BOUND_FACTOR * bound + f64::MIN_POSITIVE
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sum of large terms that cancels: the bound follows the terms, not the result.
    #[test]
    fn cancellation_keeps_the_terms_rounding() {
        let (x, ex) = (1.0e8, 0.0);
        let r = x * 1.000_000_1;
        let e_product = binary_bound(BinaryOp::Mul, (x, ex), (1.000_000_1, 0.0), r);
        let diff = r - x;
        let e_diff = binary_bound(BinaryOp::Sub, (r, e_product), (x, 0.0), diff);
        assert!(e_diff >= U * r && e_diff > 100.0 * U * diff.abs());
    }

    #[test]
    fn exact_operations_add_nothing() {
        assert_eq!(unary_bound(UnaryOp::Neg, 3.0, 0.0, -3.0), 0.0);
        assert_eq!(unary_bound(UnaryOp::Twice, 3.0, 1e-16, 6.0), 2e-16);
        assert!(within_bound(0.0, 0.0, 0.0) && !within_bound(1.0, 1.0 + 1e-15, 1e-17));
    }
}
