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
/// `repr(C)`: 15 [`F64x4`] in the order of [`BaseMotion::to_array`] (the AVX2 layouts rely on it).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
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

/// `J` and `f` of four states by four calls of a scalar function, lane `k` of every input and
/// output state `k`'s: each lane gets the scalar function's bits. The default of
/// `EmittedModel::mass_matrix_and_bias_x4`, and the emitted four-state function's fallback on a
/// module whose four-state function exists only in its AVX-512 variant (docs/ir.md, "Four states
/// per call").
#[inline]
pub fn four_scalar_calls<const N: usize>(
    q: &[F64x4; N],
    qd: &[F64x4; N],
    base: &BaseMotionX4,
    mass_matrix: &mut [[F64x4; N]; N],
    bias: &mut [F64x4; N],
    mut scalar: impl FnMut(&[f64; N], &[f64; N], &BaseMotion, &mut [[f64; N]; N], &mut [f64; N]),
) {
    let (mut j, mut f) = ([[0.0; N]; N], [0.0; N]);
    for k in 0..LANES {
        let lane = |v: &[F64x4; N]| v.map(|x| x.0[k]);
        scalar(&lane(q), &lane(qd), &base.lane(k), &mut j, &mut f);
        for (row_lanes, row) in mass_matrix.iter_mut().zip(&j) {
            for (x, value) in row_lanes.iter_mut().zip(row) {
                x.0[k] = *value;
            }
        }
        for (x, value) in bias.iter_mut().zip(&f) {
            x.0[k] = *value;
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

/// The four-state adapter's layouts ([`F64x4::gather`], [`BaseMotionX4::from_motions`],
/// [`scatter`]) in AVX2 instructions, the same values: 4 × 4 blocks of `f64` transposed in
/// registers, each lane vector written to memory by one 32-byte store. Element by element, each
/// lane was written by its own 8-byte store, and the emitted function's 32-byte load of it could
/// not be forwarded from the store buffer (the load waits for the stores to reach the cache).
/// Columns beyond the last block of four are moved element by element.
#[cfg(target_arch = "x86_64")]
pub mod avx2 {
    use std::arch::x86_64::*;

    use super::{BaseMotionX4, F64x4, LANES};
    use crate::BaseMotion;

    // the pointer views below: `BaseMotion` is 15 `f64` in a row, `BaseMotionX4` 15 `F64x4`
    const _: () = assert!(size_of::<BaseMotion>() == 15 * size_of::<f64>());
    const _: () = assert!(size_of::<BaseMotionX4>() == 15 * size_of::<F64x4>());

    /// The transpose of four rows of four.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn transpose([r0, r1, r2, r3]: [__m256d; 4]) -> [__m256d; 4] {
        // (r0₀ r1₀ r0₂ r1₂), (r0₁ r1₁ r0₃ r1₃), and the same of rows 2 and 3
        let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
        let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    }

    /// Element `i` of four rows of `N` at `rows` (row `k` at `k stride`) as lane `k` of
    /// `out[i]`.
    ///
    /// # Safety
    /// AVX2; `rows` valid for reads of `3 stride + N` elements.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn gather_rows<const N: usize>(rows: *const f64, stride: usize, out: &mut [F64x4; N]) {
        let blocks = N / LANES * LANES;
        let mut c = 0;
        // SAFETY: every read is within the four rows the caller vouches for; `F64x4` is aligned
        // to 32 bytes for the stores
        unsafe {
            while c < blocks {
                let row = |k: usize| _mm256_loadu_pd(rows.add(k * stride + c));
                let lanes = transpose([row(0), row(1), row(2), row(3)]);
                for (i, lane) in lanes.into_iter().enumerate() {
                    _mm256_store_pd(out[c + i].0.as_mut_ptr(), lane);
                }
                c += LANES;
            }
            for (i, lane) in out.iter_mut().enumerate().skip(blocks) {
                *lane = F64x4([0, 1, 2, 3].map(|k| *rows.add(k * stride + i)));
            }
        }
    }

    /// [`F64x4::gather`] in AVX2 instructions (the same lanes).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn gather<const N: usize>(rows: &[f64]) -> [F64x4; N] {
        assert_eq!(rows.len(), LANES * N, "four rows of {N}");
        let mut out = [F64x4::ZERO; N];
        // SAFETY: AVX2 by the caller; four rows of N checked above
        unsafe { gather_rows(rows.as_ptr(), N, &mut out) };
        out
    }

    /// [`BaseMotionX4::from_motions`] in AVX2 instructions (the same lanes).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn from_motions(motions: &[BaseMotion; LANES]) -> BaseMotionX4 {
        let mut out = [F64x4::ZERO; 15];
        // SAFETY: AVX2 by the caller; a `BaseMotion` is 15 `f64` (five `[f64; 3]`, `repr(C)`,
        // asserted above), so the four are four rows of 15
        unsafe { gather_rows(motions.as_ptr().cast::<f64>(), 15, &mut out) };
        // SAFETY: `BaseMotionX4` is `repr(C)`, five `[F64x4; 3]`: 15 `F64x4` in order
        unsafe { std::mem::transmute::<[F64x4; 15], BaseMotionX4>(out) }
    }

    /// Lane `k` of `row[i]` to `out[k stride + i]`.
    ///
    /// # Safety
    /// AVX2; `out` valid for writes of `3 stride + N` elements.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn scatter_row<const N: usize>(row: &[F64x4; N], out: *mut f64, stride: usize) {
        let blocks = N / LANES * LANES;
        let mut c = 0;
        // SAFETY: every write is within the four rows the caller vouches for; `F64x4` is
        // aligned to 32 bytes for the loads
        unsafe {
            while c < blocks {
                let lane = |i: usize| _mm256_load_pd(row[c + i].0.as_ptr());
                let states = transpose([lane(0), lane(1), lane(2), lane(3)]);
                for (k, state) in states.into_iter().enumerate() {
                    _mm256_storeu_pd(out.add(k * stride + c), state);
                }
                c += LANES;
            }
            for (i, lane) in row.iter().enumerate().skip(blocks) {
                for (k, x) in lane.0.iter().enumerate() {
                    *out.add(k * stride + i) = *x;
                }
            }
        }
    }

    /// [`super::scatter`] in AVX2 instructions (the same values).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn scatter<const N: usize>(
        lanes_matrix: &[[F64x4; N]; N],
        lanes_vector: &[F64x4; N],
        mass_matrix: &mut [f64],
        bias: &mut [f64],
    ) {
        assert!(mass_matrix.len() == LANES * N * N && bias.len() == LANES * N);
        // SAFETY: AVX2 by the caller; state k's row r of J is at k N² + r N, its f at k N, all
        // within the lengths checked above
        unsafe {
            for (r, row) in lanes_matrix.iter().enumerate() {
                scatter_row(row, mass_matrix.as_mut_ptr().add(r * N), N * N);
            }
            scatter_row(lanes_vector, bias.as_mut_ptr(), N);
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

    /// The AVX2 layouts are the element-by-element ones, for every size up to 9 (blocks of four
    /// and the columns after them) and the base motions; on a CPU without AVX2 there is nothing
    /// they could run on, and the test says so.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_layouts_are_the_element_by_element_ones() {
        if !std::is_x86_feature_detected!("avx2") {
            eprintln!("this CPU has no AVX2: lanes::avx2 cannot run here, nothing to compare");
            return;
        }
        fn check<const N: usize>() {
            let value = |i: usize| (i as f64 * 0.37).sin() * 1e3 + i as f64;
            let rows: Vec<f64> = (0..LANES * N).map(value).collect();
            // SAFETY: the CPU has AVX2 (checked above)
            let lanes: [F64x4; N] = unsafe { avx2::gather(&rows) };
            assert_eq!(lanes, F64x4::gather::<N>(&rows), "gather of {N}");
            let matrix: [[F64x4; N]; N] = std::array::from_fn(|r| {
                std::array::from_fn(|c| {
                    F64x4(std::array::from_fn(|k| value(1000 + 97 * r + 13 * c + k)))
                })
            });
            let (mut j, mut f) = (vec![0.0; LANES * N * N], vec![0.0; LANES * N]);
            let (mut j_avx2, mut f_avx2) = (j.clone(), f.clone());
            scatter(&matrix, &lanes, &mut j, &mut f);
            // SAFETY: as above
            unsafe { avx2::scatter(&matrix, &lanes, &mut j_avx2, &mut f_avx2) };
            assert_eq!((j, f), (j_avx2, f_avx2), "scatter of {N}");
        }
        check::<1>();
        check::<2>();
        check::<3>();
        check::<4>();
        check::<5>();
        check::<6>();
        check::<7>();
        check::<8>();
        check::<9>();
        let motions: [BaseMotion; LANES] = std::array::from_fn(|k| {
            let part = |p: usize| std::array::from_fn(|i| (100 * k + 10 * p + i) as f64);
            BaseMotion {
                angles: part(0),
                rates: part(1),
                accelerations: part(2),
                velocity: part(3),
                acceleration: part(4),
            }
        });
        // SAFETY: as above
        let lanes = unsafe { avx2::from_motions(&motions) };
        assert_eq!(lanes, BaseMotionX4::from_motions(&motions));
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
