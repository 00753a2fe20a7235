//! Four states in one call: [`F64x4`], four `f64` lanes, and [`BaseMotionX4`], four base
//! motions, the types of the emitted `mass_matrix_and_bias_x4` (`docs/ir.md`, "Four states per
//! call").
//!
//! Every operation is the `f64` operation applied lane by lane, written as a loop over the four
//! lanes that the compiler turns into one vector instruction (AVX2's 256-bit registers inside the
//! emitted `_fma` variants, SSE2's pairs in the portable ones). Lane `k` of any result is
//! therefore the bits of the scalar operation on lane `k` of the operands: the emitted four-state
//! function gives each state the bits of the scalar function of the same variant. `tan` and
//! `powf` call the scalar functions of `std` lane by lane; `sin_cos`, `sin` and `cos` are
//! [`crate::trig`]'s, one generic body whose four-lane form is vectorized and whose lanes are
//! the bits of its scalar form — the one the emitted scalar code calls.

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::BaseMotion;
use crate::fused::MulAdd;

/// Number of lanes of [`F64x4`].
pub const LANES: usize = 4;

/// Four `f64`, lane `k` belonging to state `k` of a group of four.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; LANES]);

impl F64x4 {
    /// All lanes `0.0`.
    pub const ZERO: F64x4 = F64x4([0.0; LANES]);

    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f64) -> F64x4 {
        F64x4([x; LANES])
    }

    /// `f` of each lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> F64x4 {
        F64x4(std::array::from_fn(|k| f(self.0[k])))
    }

    /// `f` of each pair of lanes.
    #[inline(always)]
    pub fn zip(self, other: F64x4, f: impl Fn(f64, f64) -> f64) -> F64x4 {
        F64x4(std::array::from_fn(|k| f(self.0[k], other.0[k])))
    }

    /// `a b + c` lane by lane, rounded as `A` rounds ([`MulAdd::mul_add`]).
    #[inline(always)]
    pub fn mul_add<A: MulAdd>(a: F64x4, b: F64x4, c: F64x4) -> F64x4 {
        F64x4(std::array::from_fn(|k| A::mul_add(a.0[k], b.0[k], c.0[k])))
    }

    /// `a b - c` lane by lane ([`MulAdd::mul_sub`]).
    #[inline(always)]
    pub fn mul_sub<A: MulAdd>(a: F64x4, b: F64x4, c: F64x4) -> F64x4 {
        F64x4(std::array::from_fn(|k| A::mul_sub(a.0[k], b.0[k], c.0[k])))
    }

    /// `c - a b` lane by lane ([`MulAdd::neg_mul_add`]).
    #[inline(always)]
    pub fn neg_mul_add<A: MulAdd>(a: F64x4, b: F64x4, c: F64x4) -> F64x4 {
        F64x4(std::array::from_fn(|k| {
            A::neg_mul_add(a.0[k], b.0[k], c.0[k])
        }))
    }

    /// `(sin, cos)` of each lane: [`crate::trig::sin_cos`], the four lanes at once, each lane
    /// the bits of the scalar [`crate::trig::sin_cos`] of it.
    #[inline(always)]
    pub fn sin_cos(self) -> (F64x4, F64x4) {
        crate::trig::sin_cos(self)
    }

    /// Sine of each lane ([`crate::trig::sin`]).
    #[inline(always)]
    pub fn sin(self) -> F64x4 {
        crate::trig::sin(self)
    }

    /// Cosine of each lane ([`crate::trig::cos`]).
    #[inline(always)]
    pub fn cos(self) -> F64x4 {
        crate::trig::cos(self)
    }

    /// Tangent of each lane.
    #[inline(always)]
    pub fn tan(self) -> F64x4 {
        self.map(f64::tan)
    }

    /// Square root of each lane (correctly rounded, as `f64::sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> F64x4 {
        self.map(f64::sqrt)
    }

    /// Absolute value of each lane.
    #[inline(always)]
    pub fn abs(self) -> F64x4 {
        self.map(f64::abs)
    }

    /// `self` to the power `y`, lane by lane.
    #[inline(always)]
    pub fn powf(self, y: F64x4) -> F64x4 {
        self.zip(y, f64::powf)
    }

    /// The `N` elements of four rows as lanes: element `i` of the result holds element `i` of
    /// row `k` of `rows` (four rows of `N`, row-major) in lane `k`.
    #[inline(always)]
    pub fn gather<const N: usize>(rows: &[f64]) -> [F64x4; N] {
        assert_eq!(rows.len(), LANES * N, "four rows of {N}");
        std::array::from_fn(|i| F64x4(std::array::from_fn(|k| rows[k * N + i])))
    }
}

impl From<f64> for F64x4 {
    #[inline(always)]
    fn from(x: f64) -> F64x4 {
        F64x4::splat(x)
    }
}

/// `impl Op for (F64x4, F64x4)`, `(F64x4, f64)` and `(f64, F64x4)`, lane by lane.
macro_rules! lane_wise {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl $trait for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $method(self, other: F64x4) -> F64x4 {
                self.zip(other, |a, b| a $op b)
            }
        }
        impl $trait<f64> for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $method(self, other: f64) -> F64x4 {
                self.map(|a| a $op other)
            }
        }
        impl $trait<F64x4> for f64 {
            type Output = F64x4;
            #[inline(always)]
            fn $method(self, other: F64x4) -> F64x4 {
                other.map(|b| self $op b)
            }
        }
    )*};
}

lane_wise!(Add add +, Sub sub -, Mul mul *, Div div /);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        self.map(|a| -a)
    }
}

/// Four base motions, field by field as [`BaseMotion`]: lane `k` of each is state `k`'s.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BaseMotionX4 {
    /// `δ, ψ, γ` (rad), (2.11).
    pub angles: [F64x4; 3],
    /// `δ̇, ψ̇, γ̇` (rad/s).
    pub rates: [F64x4; 3],
    /// `δ̈, ψ̈, γ̈` (rad/s²).
    pub accelerations: [F64x4; 3],
    /// `ᴳv_a` (m/s).
    pub velocity: [F64x4; 3],
    /// `ᴳa_a` (m/s²).
    pub acceleration: [F64x4; 3],
}

impl BaseMotionX4 {
    /// The four motions as lanes.
    pub fn from_motions(motions: &[BaseMotion; LANES]) -> BaseMotionX4 {
        let lanes = |field: fn(&BaseMotion) -> &[f64; 3]| -> [F64x4; 3] {
            std::array::from_fn(|i| F64x4(std::array::from_fn(|k| field(&motions[k])[i])))
        };
        BaseMotionX4 {
            angles: lanes(|m| &m.angles),
            rates: lanes(|m| &m.rates),
            accelerations: lanes(|m| &m.accelerations),
            velocity: lanes(|m| &m.velocity),
            acceleration: lanes(|m| &m.acceleration),
        }
    }

    /// State `k`'s motion (lane `k` of every field).
    pub fn lane(&self, k: usize) -> BaseMotion {
        let take = |field: &[F64x4; 3]| field.map(|x| x.0[k]);
        BaseMotion {
            angles: take(&self.angles),
            rates: take(&self.rates),
            accelerations: take(&self.accelerations),
            velocity: take(&self.velocity),
            acceleration: take(&self.acceleration),
        }
    }
}

/// Scatters four `n × n` row-major matrices and four `n`-vectors of lanes to state-major
/// output: state `k`'s matrix at `mass_matrix[k n² ..]`, its vector at `bias[k n ..]`.
pub fn scatter<const N: usize>(
    lanes_matrix: &[[F64x4; N]; N],
    lanes_vector: &[F64x4; N],
    mass_matrix: &mut [f64],
    bias: &mut [f64],
) {
    assert!(mass_matrix.len() == LANES * N * N && bias.len() == LANES * N);
    for k in 0..LANES {
        for (r, row) in lanes_matrix.iter().enumerate() {
            for (c, x) in row.iter().enumerate() {
                mass_matrix[k * N * N + r * N + c] = x.0[k];
            }
        }
        for (r, x) in lanes_vector.iter().enumerate() {
            bias[k * N + r] = x.0[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fused::{Fused, Unfused};

    #[test]
    fn every_lane_is_the_scalar_operation() {
        let a = F64x4([0.1, -2.5, 3.0e-300, 7.0]);
        let b = F64x4([10.0, 0.3, 1.0e10, -0.0]);
        for k in 0..LANES {
            let (x, y) = (a.0[k], b.0[k]);
            assert_eq!((a + b).0[k].to_bits(), (x + y).to_bits());
            assert_eq!((a - 2.0).0[k].to_bits(), (x - 2.0).to_bits());
            assert_eq!((2.0 / b).0[k].to_bits(), (2.0 / y).to_bits());
            assert_eq!((-a * b).0[k].to_bits(), (-x * y).to_bits());
            let fused = F64x4::mul_sub::<Fused>(a, b, a).0[k];
            assert_eq!(fused.to_bits(), x.mul_add(y, -x).to_bits());
            let unfused = F64x4::neg_mul_add::<Unfused>(a, b, b).0[k];
            assert_eq!(unfused.to_bits(), (y - x * y).to_bits());
        }
    }

    #[test]
    fn gather_and_scatter_are_inverse_layouts() {
        let rows: Vec<f64> = (0..8).map(f64::from).collect();
        let lanes: [F64x4; 2] = F64x4::gather(&rows);
        assert_eq!(lanes[0], F64x4([0.0, 2.0, 4.0, 6.0]));
        assert_eq!(lanes[1], F64x4([1.0, 3.0, 5.0, 7.0]));
        let matrix = [[lanes[0], lanes[1]], [lanes[1], lanes[0]]];
        let (mut j, mut f) = (vec![0.0; 16], vec![0.0; 8]);
        scatter(&matrix, &lanes, &mut j, &mut f);
        assert_eq!(f, rows);
        assert_eq!(&j[4..8], &[2.0, 3.0, 3.0, 2.0]);
    }
}
