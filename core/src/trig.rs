//! `sin x` and `cos x` as the emitted code evaluates them: one generic body for one `f64` and for
//! the four lanes of an [`F64x4`], so that a four-state function gives each lane the bits of the
//! scalar function (`tests/eomgen/four_states.rs`), and vectorized in its four-lane form.
//!
//! The emitted functions take a handful of sines and cosines per state (the gimbal seven: its
//! four coordinates and three base angles). Called lane by lane, glibc's `sincos` cost as much as
//! the whole rest of the four-state function; evaluated on four lanes at once it costs little
//! more than one call. The algorithm is fdlibm's (Sun Microsystems, 1993; its constants are the
//! values of `e_rem_pio2.c`, `k_sin.c` and `k_cos.c`, as FreeBSD's msun and musl ship them):
//! `x = n π/2 + y` by one to three Cody–Waite steps, as the cancellation of the step before
//! needs (step 1 alone unless some lane needs more: then all three, chosen per lane), `y`
//! carried as `y0 + y1`;
//! then the two polynomial kernels on `[−π/4, π/4]`, both evaluated, and `n mod 4` picks
//! `±sin y` or `±cos y`. Plain (unfused) operations only: the portable and the FMA builds give
//! the same bits. Results are within one ulp of glibc's (which are nearly correctly rounded);
//! the two differ in about 2.6 % of the results of random arguments (tested). Arguments beyond `2²⁰ π/2` and
//! non-finite ones are `std`'s, lane by lane.
//!
//! The interpreter of the IR and the emitter's plan evaluate `sin` and `cos` by these functions
//! too: the portable emitted code stays the interpreter's value bit for bit.

use std::ops::{Add, Mul, Sub};

use crate::lanes::{F64x4, LANES};

/// Largest `|x|` reduced here, `2²⁰ π/2` rounded down: the quadrant `n` has at most 20 bits,
/// so `n` times each 33-bit piece of `π/2` is exact. Beyond (and NaN, ±∞): `std`.
pub const REDUCED_LIMIT: f64 = 1_647_099.0;

/// Constants of fdlibm's argument reduction and kernels, written with the digits its sources
/// give (more than an `f64` holds: each rounds to the intended double).
#[allow(clippy::excessive_precision, clippy::approx_constant)]
mod fdlibm {
    /// `2/π`.
    pub const INVPIO2: f64 = 6.36619772367581382433e-01;
    /// `π/2` in pieces: `PIO2_1` (33 bits) `+ PIO2_2` (33 bits) `+ PIO2_3` (33 bits) `+ PIO2_3T`,
    /// and the tails `PIO2_1T ≈ π/2 − PIO2_1`, `PIO2_2T ≈ π/2 − PIO2_1 − PIO2_2`.
    pub const PIO2_1: f64 = 1.57079632673412561417e+00;
    pub const PIO2_1T: f64 = 6.07710050650619224932e-11;
    pub const PIO2_2: f64 = 6.07710050630396597660e-11;
    pub const PIO2_2T: f64 = 2.02226624879595063154e-21;
    pub const PIO2_3: f64 = 2.02226624871116645580e-21;
    pub const PIO2_3T: f64 = 8.47842766036889956997e-32;
    /// `sin y ≈ y + S1 y³ + … + S6 y¹³` on `[−π/4, π/4]`.
    pub const S: [f64; 6] = [
        -1.66666666666666324348e-01,
        8.33333333332248946124e-03,
        -1.98412698298579493134e-04,
        2.75573137070700676789e-06,
        -2.50507602534068634195e-08,
        1.58969099521155010221e-10,
    ];
    /// `cos y ≈ 1 − y²/2 + C1 y⁴ + … + C6 y¹⁴` on `[−π/4, π/4]`.
    pub const C: [f64; 6] = [
        4.16666666666666019037e-02,
        -1.38888888888741095749e-03,
        2.48015872894767294178e-05,
        -2.75573143513906633035e-07,
        2.08757232129817482790e-09,
        -1.13596475577881948265e-11,
    ];
}

/// What the algorithm needs of `f64` and of [`F64x4`]: the arithmetic (lane by lane), and the
/// few per-lane decisions, as masks.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
{
    /// One `bool` per lane.
    type Mask: Copy;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Whether every lane lies in `[−limit, limit]` (false for NaN).
    fn all_within(self, limit: f64) -> bool;
    /// Per lane: the binary exponent of `a` exceeds that of `b` by at most `bits`.
    fn exponent_gap_at_most(a: Self, b: Self, bits: i64) -> Self::Mask;
    /// Whether the mask is set in every lane.
    fn all(mask: Self::Mask) -> bool;
    /// Lane of `a` where the mask is set, of `b` elsewhere.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Per lane, from `n` in the low bits of `shifted`: `[n odd, n mod 4 ∈ {2, 3},
    /// (n + 1) mod 4 ∈ {2, 3}]`.
    fn quadrant(shifted: Self) -> [Self::Mask; 3];
    /// The lanes with their sign flipped where the mask is set.
    fn negate_where(mask: Self::Mask, x: Self) -> Self;
    /// `(sin, cos)` with `std`'s result in the lanes beyond `limit` or not finite.
    fn std_beyond(x: Self, limit: f64, sin_cos: (Self, Self)) -> (Self, Self);
}

/// The biased exponent field of `x`.
#[inline(always)]
fn exponent(x: f64) -> i64 {
    ((x.to_bits() >> 52) & 0x7ff) as i64
}

/// `x` with its sign flipped if `flip`.
#[inline(always)]
fn negate_if(flip: bool, x: f64) -> f64 {
    f64::from_bits(x.to_bits() ^ (u64::from(flip) << 63))
}

/// `[n odd, n mod 4 ∈ {2, 3}, (n + 1) mod 4 ∈ {2, 3}]` from the low bits of `shifted`.
#[inline(always)]
fn quadrant_of(shifted: f64) -> [bool; 3] {
    let n = shifted.to_bits() & 3;
    [n & 1 == 1, n & 2 == 2, (n + 1) & 2 == 2]
}

impl Lanes for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn all_within(self, limit: f64) -> bool {
        self.abs() <= limit
    }
    #[inline(always)]
    fn exponent_gap_at_most(a: f64, b: f64, bits: i64) -> bool {
        exponent(a) - exponent(b) <= bits
    }
    #[inline(always)]
    fn all(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        if mask { a } else { b }
    }
    #[inline(always)]
    fn quadrant(shifted: f64) -> [bool; 3] {
        quadrant_of(shifted)
    }
    #[inline(always)]
    fn negate_where(mask: bool, x: f64) -> f64 {
        negate_if(mask, x)
    }
    #[inline(always)]
    fn std_beyond(x: f64, limit: f64, sin_cos: (f64, f64)) -> (f64, f64) {
        if x.abs() <= limit {
            sin_cos
        } else {
            x.sin_cos()
        }
    }
}

/// A lane mask of [`F64x4`]: all ones where set, zero elsewhere. Written as integer lanes (not
/// `bool`s) so that every mask operation is one vector instruction on the four lanes: with
/// `bool` masks the compiler took the lanes apart, and the four-lane `sin_cos` cost more than
/// four scalar ones.
type LaneMask = [u64; LANES];

/// Each lane of `bits` (0 or 1) as a mask.
#[inline(always)]
fn spread(bits: [u64; LANES]) -> LaneMask {
    bits.map(|b| b.wrapping_neg())
}

impl Lanes for F64x4 {
    type Mask = LaneMask;
    #[inline(always)]
    fn splat(x: f64) -> F64x4 {
        F64x4::splat(x)
    }
    #[inline(always)]
    fn all_within(self, limit: f64) -> bool {
        self.0.iter().fold(true, |all, v| all & (v.abs() <= limit))
    }
    #[inline(always)]
    fn exponent_gap_at_most(a: F64x4, b: F64x4, bits: i64) -> LaneMask {
        spread(std::array::from_fn(|k| {
            u64::from(exponent(a.0[k]) - exponent(b.0[k]) <= bits)
        }))
    }
    #[inline(always)]
    fn all(mask: LaneMask) -> bool {
        mask.iter().fold(true, |all, &m| all & (m != 0))
    }
    #[inline(always)]
    fn select(mask: LaneMask, a: F64x4, b: F64x4) -> F64x4 {
        F64x4(std::array::from_fn(|k| {
            f64::from_bits((a.0[k].to_bits() & mask[k]) | (b.0[k].to_bits() & !mask[k]))
        }))
    }
    #[inline(always)]
    fn quadrant(shifted: F64x4) -> [LaneMask; 3] {
        let n = shifted.0.map(|v| v.to_bits() & 3);
        [
            spread(n.map(|n| n & 1)),
            spread(n.map(|n| (n >> 1) & 1)),
            spread(n.map(|n| ((n + 1) >> 1) & 1)),
        ]
    }
    #[inline(always)]
    fn negate_where(mask: LaneMask, x: F64x4) -> F64x4 {
        F64x4(std::array::from_fn(|k| {
            f64::from_bits(x.0[k].to_bits() ^ (mask[k] & (1 << 63)))
        }))
    }
    #[inline(always)]
    fn std_beyond(x: F64x4, limit: f64, sin_cos: (F64x4, F64x4)) -> (F64x4, F64x4) {
        std_lanes(x, limit, sin_cos)
    }
}

/// [`Lanes::std_beyond`] of [`F64x4`], kept out of line: inlined, the compiler treated glibc's
/// `sincos` as free of side effects and called it for every lane of every four-lane `sin_cos`
/// so as to select without a branch, which cost more than the rest of the function.
#[cold]
#[inline(never)]
fn std_lanes(x: F64x4, limit: f64, (sin, cos): (F64x4, F64x4)) -> (F64x4, F64x4) {
    let lane = |k: usize| f64::std_beyond(x.0[k], limit, (sin.0[k], cos.0[k]));
    let pairs: [(f64, f64); LANES] = std::array::from_fn(lane);
    (F64x4(pairs.map(|p| p.0)), F64x4(pairs.map(|p| p.1)))
}

/// `x = n π/2 + (y0 + y1)` with `|y0 + y1| ≲ π/4`, `y1` the tail of `y0` (fdlibm's reduction of
/// medium arguments, `|x| ≤ REDUCED_LIMIT`); returns `y0`, `y1` and the quadrant masks.
#[inline(always)]
fn reduce<T: Lanes>(x: T) -> (T, T, [T::Mask; 3]) {
    use fdlibm::*;
    // round to nearest through the significand of 1.5·2⁵², whose low bits are then n
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let shifted = x * INVPIO2 + SHIFT;
    let n = shifted - SHIFT;
    // step 1: π/2 to 33 + 53 bits
    let r1 = x - n * PIO2_1;
    let w1 = n * PIO2_1T;
    let y1 = r1 - w1;
    // fdlibm's test: step 2 where step 1 cancelled more than 16 bits (rare: within ~2⁻¹⁶ |x|
    // of a multiple of π/2), out of line
    let first = T::exponent_gap_at_most(x, y1, 16);
    let (y0, tail) = if T::all(first) {
        (y1, (r1 - y1) - w1)
    } else {
        reduce_further(x, n, [r1, w1, y1], first)
    };
    (y0, tail, T::quadrant(shifted))
}

/// Steps 2 and 3 of [`reduce`] where some lane needs them (step 3 where step 2 cancelled more
/// than 49 bits); each lane takes the first step that did not cancel too much, so every lane
/// has the bits it would have alone.
#[inline(always)]
fn reduce_further<T: Lanes>(x: T, n: T, [r1, w1, y1]: [T; 3], first: T::Mask) -> (T, T) {
    use fdlibm::*;
    // step 2: to 33 + 33 + 53 bits, the rounding of r1 − n PIO2_2 carried in w
    let p2 = n * PIO2_2;
    let r2 = r1 - p2;
    let w2 = n * PIO2_2T - ((r1 - r2) - p2);
    let y2 = r2 - w2;
    // step 3: to 33 + 33 + 33 + 53 bits
    let p3 = n * PIO2_3;
    let r3 = r2 - p3;
    let w3 = n * PIO2_3T - ((r2 - r3) - p3);
    let y3 = r3 - w3;
    let second = T::exponent_gap_at_most(x, y2, 49);
    let pick = |a: T, b: T, c: T| T::select(first, a, T::select(second, b, c));
    let (r, w, y0) = (pick(r1, r2, r3), pick(w1, w2, w3), pick(y1, y2, y3));
    (y0, (r - y0) - w)
}

/// `sin(x + y)` for `|x + y| ≲ π/4`, `y` the tail of `x` (fdlibm's `__kernel_sin`).
#[inline(always)]
fn kernel_sin<T: Lanes>(x: T, y: T) -> T {
    let s = fdlibm::S;
    let z = x * x;
    let w = z * z;
    let r = z * (z * s[3] + s[2]) + s[1] + z * w * (z * s[5] + s[4]);
    let v = z * x;
    x - ((z * (y * 0.5 - v * r) - y) - v * s[0])
}

/// `cos(x + y)` for `|x + y| ≲ π/4` (fdlibm's `__kernel_cos`, FreeBSD's revision).
#[inline(always)]
fn kernel_cos<T: Lanes>(x: T, y: T) -> T {
    let c = fdlibm::C;
    let z = x * x;
    let w = z * z;
    let r = z * (z * (z * c[2] + c[1]) + c[0]) + w * w * (z * (z * c[5] + c[4]) + c[3]);
    let hz = z * 0.5;
    let one = T::splat(1.0);
    let one_minus = one - hz;
    one_minus + (((one - one_minus) - hz) + (z * r - x * y))
}

/// `(sin x, cos x)` of each lane (module documentation).
#[inline(always)]
pub fn sin_cos<T: Lanes>(x: T) -> (T, T) {
    let (y0, y1, [odd, sin_negative, cos_negative]) = reduce(x);
    let (s, c) = (kernel_sin(y0, y1), kernel_cos(y0, y1));
    // x = nπ/2 + y: sin x = sin y, cos y, −sin y, −cos y and cos x = cos y, −sin y, −cos y,
    // sin y for n mod 4 = 0, 1, 2, 3
    let sin = T::negate_where(sin_negative, T::select(odd, c, s));
    let cos = T::negate_where(cos_negative, T::select(odd, s, c));
    if x.all_within(REDUCED_LIMIT) {
        (sin, cos)
    } else {
        T::std_beyond(x, REDUCED_LIMIT, (sin, cos))
    }
}

/// `(sin, cos)` of four unrelated values at once, e.g. the coordinates and base angles at the
/// top of an emitted scalar function: [`sin_cos`] of their lanes, so element `k` of each result
/// is the bits of the scalar [`sin_cos`] of `x[k]` (tested), at about the cost of one scalar
/// call where the caller is compiled for AVX2 (`#[inline(always)]`: it takes the caller's
/// target features).
#[inline(always)]
pub fn sin_cos_x4(x: [f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
    let (s, c) = sin_cos(F64x4(x));
    (s.0, c.0)
}

/// [`sin_cos_x4`] written in AVX2 instructions, the same bits (tested): the same operations in
/// the same order, no fused multiply-add. For the emitted functions compiled for AVX2 (their
/// `_fma` variants, through [`crate::fused::MulAdd::sin_cos_x4`]): there the compiler splits the
/// four lanes of the generic form, once inlined among the scalar statements, into pairs with
/// shuffles between them, about 95 instructions more per call than this form (callgrind, the
/// gimbal's `J + f`: 1122 → 930 per call; benches/README.md). The common case only (step 1 of the
/// reduction enough, every lane within [`REDUCED_LIMIT`]); otherwise it returns the generic
/// form's result, computed out of line.
///
/// # Safety
/// The CPU must have AVX2 (`is_x86_feature_detected!("avx2")`).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
pub unsafe fn sin_cos_x4_avx2(x: [f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
    use fdlibm::*;
    use std::arch::x86_64::*;
    // SAFETY (every intrinsic below): the caller guarantees AVX2; the loads and stores are
    // unaligned ones of the four-element arrays they name
    unsafe {
        let (mul, add, sub) = (
            |a, b| _mm256_mul_pd(a, b),
            |a, b| _mm256_add_pd(a, b),
            |a, b| _mm256_sub_pd(a, b),
        );
        let splat = |v: f64| _mm256_set1_pd(v);
        let lanes = _mm256_loadu_pd(x.as_ptr());
        // every lane in [−limit, limit] (false for NaN), as `Lanes::all_within`
        let magnitude = _mm256_andnot_pd(splat(-0.0), lanes);
        let within = _mm256_cmp_pd::<_CMP_LE_OQ>(magnitude, splat(REDUCED_LIMIT));
        // `reduce`, step 1
        const SHIFT: f64 = 6_755_399_441_055_744.0;
        let shifted = add(mul(lanes, splat(INVPIO2)), splat(SHIFT));
        let n = sub(shifted, splat(SHIFT));
        let r1 = sub(lanes, mul(n, splat(PIO2_1)));
        let w1 = mul(n, splat(PIO2_1T));
        let y1 = sub(r1, w1);
        let exponent = |v: __m256d| {
            let bits = _mm256_srli_epi64::<52>(_mm256_castpd_si256(v));
            _mm256_and_si256(bits, _mm256_set1_epi64x(0x7ff))
        };
        let gap = _mm256_sub_epi64(exponent(lanes), exponent(y1));
        let further = _mm256_cmpgt_epi64(gap, _mm256_set1_epi64x(16));
        if _mm256_movemask_pd(within) != 0b1111 || _mm256_testz_si256(further, further) == 0 {
            return generic_sin_cos_x4(x);
        }
        let (y0, y1) = (y1, sub(sub(r1, y1), w1));
        // `kernel_sin`
        let z = mul(y0, y0);
        let w = mul(z, z);
        let s = S;
        let r = add(
            add(mul(z, add(mul(z, splat(s[3])), splat(s[2]))), splat(s[1])),
            mul(mul(z, w), add(mul(z, splat(s[5])), splat(s[4]))),
        );
        let v = mul(z, y0);
        let inner = sub(mul(y1, splat(0.5)), mul(v, r));
        let sine = sub(y0, sub(sub(mul(z, inner), y1), mul(v, splat(s[0]))));
        // `kernel_cos`
        let c = C;
        let r = add(
            mul(
                z,
                add(mul(z, add(mul(z, splat(c[2])), splat(c[1]))), splat(c[0])),
            ),
            mul(
                mul(w, w),
                add(mul(z, add(mul(z, splat(c[5])), splat(c[4]))), splat(c[3])),
            ),
        );
        let hz = mul(z, splat(0.5));
        let one_minus = sub(splat(1.0), hz);
        let tail = add(
            sub(sub(splat(1.0), one_minus), hz),
            sub(mul(z, r), mul(y0, y1)),
        );
        let cosine = add(one_minus, tail);
        // the quadrant `n mod 4` from the low bits of `shifted`, as sign bits: n odd (bit 0),
        // sin y negative (bit 1 of n), cos y negative (bit 1 of n + 1)
        let quadrant = _mm256_and_si256(_mm256_castpd_si256(shifted), _mm256_set1_epi64x(3));
        let sign = _mm256_set1_epi64x(i64::MIN);
        let odd = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(quadrant));
        let sign_of = |bits: __m256i| _mm256_castsi256_pd(_mm256_and_si256(bits, sign));
        let sin_negative = sign_of(_mm256_slli_epi64::<62>(quadrant));
        let next = _mm256_add_epi64(quadrant, _mm256_set1_epi64x(1));
        let cos_negative = sign_of(_mm256_slli_epi64::<62>(next));
        let sin = _mm256_xor_pd(_mm256_blendv_pd(sine, cosine, odd), sin_negative);
        let cos = _mm256_xor_pd(_mm256_blendv_pd(cosine, sine, odd), cos_negative);
        let (mut sin_out, mut cos_out) = ([0.0; LANES], [0.0; LANES]);
        _mm256_storeu_pd(sin_out.as_mut_ptr(), sin);
        _mm256_storeu_pd(cos_out.as_mut_ptr(), cos);
        (sin_out, cos_out)
    }
}

/// `(sin, cos)` of eight unrelated values: [`sin_cos_x4`] of each half, written in AVX-512
/// instructions on one 512-bit vector, the same bits (tested): the operations of
/// [`sin_cos_x4_avx2`] in the same order, no fused multiply-add. For the emitted functions'
/// `_avx512` variants (through [`crate::fused::MulAdd::sin_cos_x8`]), where it takes the place of
/// two four-lane calls: the gimbal's seven sines in one call, its `J + f` 0.95-0.96 of the time
/// with two (benches/README.md, "A third variant for AVX-512"). The common case only; otherwise
/// the generic form's result, computed out of line.
///
/// # Safety
/// The CPU must have AVX-512F (`is_x86_feature_detected!("avx512f")`).
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
pub unsafe fn sin_cos_x8_avx512(x: [f64; 2 * LANES]) -> ([f64; 2 * LANES], [f64; 2 * LANES]) {
    use fdlibm::*;
    use std::arch::x86_64::*;
    // SAFETY (every intrinsic below): the caller guarantees AVX-512F; the loads and stores are
    // unaligned ones of the eight-element arrays they name
    unsafe {
        let (mul, add, sub) = (
            |a, b| _mm512_mul_pd(a, b),
            |a, b| _mm512_add_pd(a, b),
            |a, b| _mm512_sub_pd(a, b),
        );
        let splat = |v: f64| _mm512_set1_pd(v);
        let lanes = _mm512_loadu_pd(x.as_ptr());
        // every lane in [−limit, limit] (false for NaN), as `Lanes::all_within`
        let within = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(_mm512_abs_pd(lanes), splat(REDUCED_LIMIT));
        // `reduce`, step 1
        const SHIFT: f64 = 6_755_399_441_055_744.0;
        let shifted = add(mul(lanes, splat(INVPIO2)), splat(SHIFT));
        let n = sub(shifted, splat(SHIFT));
        let r1 = sub(lanes, mul(n, splat(PIO2_1)));
        let w1 = mul(n, splat(PIO2_1T));
        let y1 = sub(r1, w1);
        let exponent = |v: __m512d| {
            let bits = _mm512_srli_epi64::<52>(_mm512_castpd_si512(v));
            _mm512_and_si512(bits, _mm512_set1_epi64(0x7ff))
        };
        let gap = _mm512_sub_epi64(exponent(lanes), exponent(y1));
        let further = _mm512_cmpgt_epi64_mask(gap, _mm512_set1_epi64(16));
        if within != 0xff || further != 0 {
            return generic_sin_cos_x8(x);
        }
        let (y0, y1) = (y1, sub(sub(r1, y1), w1));
        // `kernel_sin`
        let z = mul(y0, y0);
        let w = mul(z, z);
        let s = S;
        let r = add(
            add(mul(z, add(mul(z, splat(s[3])), splat(s[2]))), splat(s[1])),
            mul(mul(z, w), add(mul(z, splat(s[5])), splat(s[4]))),
        );
        let v = mul(z, y0);
        let inner = sub(mul(y1, splat(0.5)), mul(v, r));
        let sine = sub(y0, sub(sub(mul(z, inner), y1), mul(v, splat(s[0]))));
        // `kernel_cos`
        let c = C;
        let r = add(
            mul(
                z,
                add(mul(z, add(mul(z, splat(c[2])), splat(c[1]))), splat(c[0])),
            ),
            mul(
                mul(w, w),
                add(mul(z, add(mul(z, splat(c[5])), splat(c[4]))), splat(c[3])),
            ),
        );
        let hz = mul(z, splat(0.5));
        let one_minus = sub(splat(1.0), hz);
        let tail = add(
            sub(sub(splat(1.0), one_minus), hz),
            sub(mul(z, r), mul(y0, y1)),
        );
        let cosine = add(one_minus, tail);
        // the quadrant `n mod 4` from the low bits of `shifted`: n odd as a lane mask, sin y
        // negative (bit 1 of n) and cos y negative (bit 1 of n + 1) as sign bits
        let quadrant = _mm512_and_si512(_mm512_castpd_si512(shifted), _mm512_set1_epi64(3));
        let sign = _mm512_set1_epi64(i64::MIN);
        let odd = _mm512_test_epi64_mask(quadrant, _mm512_set1_epi64(1));
        let sign_of = |bits: __m512i| _mm512_castsi512_pd(_mm512_and_si512(bits, sign));
        let sin_negative = sign_of(_mm512_slli_epi64::<62>(quadrant));
        let next = _mm512_add_epi64(quadrant, _mm512_set1_epi64(1));
        let cos_negative = sign_of(_mm512_slli_epi64::<62>(next));
        let sin = _mm512_xor_pd(_mm512_mask_blend_pd(odd, sine, cosine), sin_negative);
        let cos = _mm512_xor_pd(_mm512_mask_blend_pd(odd, cosine, sine), cos_negative);
        let (mut sin_out, mut cos_out) = ([0.0; 2 * LANES], [0.0; 2 * LANES]);
        _mm512_storeu_pd(sin_out.as_mut_ptr(), sin);
        _mm512_storeu_pd(cos_out.as_mut_ptr(), cos);
        (sin_out, cos_out)
    }
}

/// [`sin_cos_x4`] of each half of `x`, the two results joined: what [`sin_cos_x8_avx512`]
/// computes (its rare cases, out of line).
#[cold]
#[inline(never)]
pub fn generic_sin_cos_x8(x: [f64; 2 * LANES]) -> ([f64; 2 * LANES], [f64; 2 * LANES]) {
    let half = |k: usize| std::array::from_fn(|i| x[k * LANES + i]);
    let ((s0, c0), (s1, c1)) = (sin_cos_x4(half(0)), sin_cos_x4(half(1)));
    let join = |a: [f64; LANES], b: [f64; LANES]| {
        std::array::from_fn(|i| if i < LANES { a[i] } else { b[i - LANES] })
    };
    (join(s0, s1), join(c0, c1))
}

/// [`sin_cos_x4`] out of line: [`sin_cos_x4_avx2`]'s rare cases.
#[cfg(target_arch = "x86_64")]
#[cold]
#[inline(never)]
fn generic_sin_cos_x4(x: [f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
    sin_cos_x4(x)
}

/// `sin x` of each lane: the sine of [`sin_cos`], bit for bit.
#[inline(always)]
pub fn sin<T: Lanes>(x: T) -> T {
    sin_cos(x).0
}

/// `cos x` of each lane: the cosine of [`sin_cos`], bit for bit.
#[inline(always)]
pub fn cos<T: Lanes>(x: T) -> T {
    sin_cos(x).1
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::seq::SliceRandom;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Distance in ulps between `a` and `b`.
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |x: f64| {
            let bits = x.to_bits() as i64;
            if bits < 0 { i64::MIN - bits } else { bits }
        };
        key(a).abs_diff(key(b))
    }

    fn bits((s, c): (f64, f64)) -> (u64, u64) {
        (s.to_bits(), c.to_bits())
    }

    /// `xs` four at a time: every lane of the four-lane form is the scalar form's bits, and
    /// within `max_ulps` of `std`'s; returns how many results differ from `std`'s at all.
    fn check(xs: &[f64], max_ulps: u64) -> usize {
        let mut differing = 0;
        for group in xs.chunks_exact(LANES) {
            let x = F64x4(group.try_into().unwrap());
            let (s4, c4) = sin_cos(x);
            let (sa, ca) = sin_cos_x4(x.0);
            for k in 0..LANES {
                let scalar = sin_cos(x.0[k]);
                assert_eq!(bits((s4.0[k], c4.0[k])), bits(scalar), "x = {:e}", x.0[k]);
                assert_eq!(bits((sa[k], ca[k])), bits(scalar), "x = {:e}", x.0[k]);
                let want = x.0[k].sin_cos();
                for (got, want) in [(scalar.0, want.0), (scalar.1, want.1)] {
                    let d = ulps(got, want);
                    assert!(d <= max_ulps, "x = {:e}: {got:e} against {want:e}", x.0[k]);
                    differing += usize::from(d > 0);
                }
            }
        }
        differing
    }

    /// The arguments of the tests, in groups of four: random ones at several scales, magnitudes
    /// spread over the exponents (tiny and subnormal included), the doubles nearest multiples
    /// of π/2 (where the reduction cancels most), and each kind beside every other in a group
    /// of four (lanes that need the second and third reduction steps beside lanes that do not).
    fn arguments() -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut xs: Vec<f64> = (0..400_000).map(|_| rng.random_range(-7.0..7.0)).collect();
        xs.extend((0..100_000).map(|_| rng.random_range(-1.0e5..1.0e5)));
        xs.extend((0..100_000).map(|_| rng.random_range(-REDUCED_LIMIT..REDUCED_LIMIT)));
        xs.extend((0..100_000).map(|_| {
            let x = 2f64.powf(rng.random_range(-1074.0..20.0));
            if rng.random_bool(0.5) { x } else { -x }
        }));
        for n in (1..1_048_576).step_by(997).chain([1, 2, 3, 4, 1_048_575]) {
            let m = n as f64 * std::f64::consts::FRAC_PI_2;
            let (up, down) = (
                f64::from_bits(m.to_bits() + 1),
                f64::from_bits(m.to_bits() - 1),
            );
            xs.extend([m, up, down, -m]);
        }
        xs.extend([
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            1e-300,
            REDUCED_LIMIT,
            -REDUCED_LIMIT,
        ]);
        xs.resize(xs.len().next_multiple_of(LANES), 0.5);
        xs.shuffle(&mut rng);
        xs
    }

    #[test]
    fn within_an_ulp_of_std_and_the_lanes_are_the_scalar_bits() {
        let xs = arguments();
        let differing = check(&xs, 1);
        // glibc's results are nearly correctly rounded, fdlibm's kernels err by up to ~0.9 ulp:
        // they differ by one ulp in about 2.6 % of these results (measured), never more
        let results = 2 * xs.len();
        assert!(differing * 20 < results, "{differing} of {results} differ");
    }

    /// The AVX2 form is the generic one's bits, on the arguments above and on groups that
    /// take its out-of-line path (a lane beyond the reduced range, NaN, ±∞); on a CPU without
    /// AVX2 there is nothing it could run on, and the test says so.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_form_is_the_generic_bits() {
        if !std::is_x86_feature_detected!("avx2") {
            eprintln!("this CPU has no AVX2: sin_cos_x4_avx2 cannot run here, nothing to compare");
            return;
        }
        let mut xs = arguments();
        xs.extend([
            0.3,
            1.0e7,
            f64::INFINITY,
            -2.0e300,
            f64::NAN,
            0.1,
            -0.2,
            f64::NEG_INFINITY,
        ]);
        for group in xs.chunks_exact(LANES) {
            let x: [f64; LANES] = group.try_into().unwrap();
            // SAFETY: the CPU has AVX2 (checked above)
            let (s, c) = unsafe { sin_cos_x4_avx2(x) };
            let (gs, gc) = sin_cos_x4(x);
            assert_eq!(s.map(f64::to_bits), gs.map(f64::to_bits), "sin of {x:?}");
            assert_eq!(c.map(f64::to_bits), gc.map(f64::to_bits), "cos of {x:?}");
        }
    }

    /// The AVX-512 form of eight values is the generic form's bits, on the arguments above and
    /// on groups that take its out-of-line path; on a CPU without AVX-512F the test says so.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx512_form_is_the_generic_bits() {
        if !std::is_x86_feature_detected!("avx512f") {
            eprintln!(
                "this CPU has no AVX-512F: sin_cos_x8_avx512 cannot run here, nothing to compare"
            );
            return;
        }
        let mut xs = arguments();
        xs.extend([
            0.3,
            1.0e7,
            f64::INFINITY,
            -2.0e300,
            f64::NAN,
            0.1,
            -0.2,
            f64::NEG_INFINITY,
        ]);
        xs.extend([
            0.5,
            1.0,
            -1.0,
            2.0,
            3.0,
            -3.0,
            0.25,
            1.0e6 * std::f64::consts::PI,
        ]);
        xs.resize(xs.len().next_multiple_of(2 * LANES), 0.5);
        for group in xs.chunks_exact(2 * LANES) {
            let x: [f64; 2 * LANES] = group.try_into().unwrap();
            // SAFETY: the CPU has AVX-512F (checked above)
            let (s, c) = unsafe { sin_cos_x8_avx512(x) };
            let (gs, gc) = generic_sin_cos_x8(x);
            assert_eq!(s.map(f64::to_bits), gs.map(f64::to_bits), "sin of {x:?}");
            assert_eq!(c.map(f64::to_bits), gc.map(f64::to_bits), "cos of {x:?}");
        }
        // the generic form of eight is the scalar form lane by lane
        let x = [0.1, -7.0, 1.0e7, f64::NAN, 2.5, -0.0, 1.0e-300, 4.0];
        let (s, c) = generic_sin_cos_x8(x);
        for k in 0..2 * LANES {
            let (want_s, want_c) = sin_cos(x[k]);
            assert_eq!(
                (s[k].to_bits(), c[k].to_bits()),
                (want_s.to_bits(), want_c.to_bits())
            );
        }
    }

    #[test]
    fn signs_of_zero_and_std_beyond_the_reduced_range() {
        let (s, c) = sin_cos(F64x4([-0.0, 0.0, 1e-310, -1e-310]));
        assert_eq!(
            s.0.map(f64::to_bits),
            [-0.0, 0.0, 1e-310, -1e-310f64].map(f64::to_bits)
        );
        assert_eq!(c.0, [1.0; LANES]);
        // lanes beyond the range, or not finite, are std's; the others keep their own bits
        let x = F64x4([0.3, 1.0e7, f64::INFINITY, -2.0e300]);
        let (s, c) = sin_cos(x);
        assert_eq!(bits((s.0[0], c.0[0])), bits(sin_cos(0.3)));
        assert_eq!(bits((s.0[1], c.0[1])), bits(1.0e7f64.sin_cos()));
        assert!(s.0[2].is_nan() && c.0[2].is_nan());
        assert_eq!(bits((s.0[3], c.0[3])), bits((-2.0e300f64).sin_cos()));
        assert!(sin(f64::NAN).is_nan() && cos(f64::NEG_INFINITY).is_nan());
        assert_eq!((sin(x).0[0], cos(x).0[1]), (sin(0.3), 1.0e7f64.cos()));
    }
}
