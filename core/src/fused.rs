//! Fused multiply-adds chosen at run time: the emitted equations (and any kernel written over
//! [`MulAdd`]) are compiled twice, once portable and once for x86-64 CPUs with FMA and AVX2, and
//! [`fma_enabled`] picks the second where the CPU has it. A default `cargo build --release`
//! (baseline x86-64, no `target-cpu=native`) thus gets one rounding per multiply-add on a
//! machine with FMA, and the portable variant keeps the same bits on every machine.
//!
//! - **Portable** ([`Unfused`]): `a b + c` as a product and a sum, two roundings, exactly the
//!   IR's value; identical on every machine and build (Rust never contracts `a * b + c` itself).
//! - **Fused** ([`Fused`]): `a.mul_add(b, c)`, one rounding; only ever called inside a function
//!   compiled with `#[target_feature(enable = "avx2,fma")]`, where it is one `vfmadd` instruction.
//! - **Sines and cosines** ([`MulAdd::sin_cos_x4`]): the same bits in both variants (plain
//!   operations only); the fused variant's in AVX2 instructions.
//! - **AVX-512** ([`avx512_enabled`]): the emitted functions whose bodies run out of the sixteen
//!   vector registers of AVX2 (`docs/ir.md` says which) have a third variant, `_avx512`: the
//!   fused variant's operations compiled for AVX-512F and VL as well, so that the compiler has 32
//!   registers, and it takes the sines of eight values at once ([`FusedAvx512`]). The same
//!   operations, so the same bits as the fused variant (tested); it runs
//!   where the CPU has AVX-512F and VL, unless `EOMGEN_NO_AVX512` is set.
//! - **Choice**: fused when the CPU reports FMA and AVX2, unless the environment variable
//!   `EOMGEN_PORTABLE` is set (to anything) when the process first asks: then portable
//!   everywhere, for runs that must give the same bits on every machine. Decided once per process
//!   ([`variant`]).

use std::sync::atomic::{AtomicU8, Ordering};

use crate::lanes::LANES;
use crate::trig;

/// A multiply-add `a b + c` and its sign variants, fused or not (the emitted code's helpers).
pub trait MulAdd {
    /// `a b + c`.
    fn mul_add(a: f64, b: f64, c: f64) -> f64;
    /// `a b − c`.
    fn mul_sub(a: f64, b: f64, c: f64) -> f64;
    /// `c − a b`.
    fn neg_mul_add(a: f64, b: f64, c: f64) -> f64;

    /// [`trig::sin_cos_x4`] as this variant's code computes it, the same bits in both (the
    /// emitted scalar functions' sines and cosines of their inputs): [`Unfused`]'s is the
    /// generic form, [`Fused`]'s its AVX2 form ([`trig::sin_cos_x4_avx2`]) on x86-64.
    ///
    /// # Safety
    /// [`Fused`]'s runs AVX2 instructions: the CPU must have AVX2, as it has wherever [`Fused`]
    /// is used at all (inside functions compiled with `#[target_feature(enable = "avx2,fma")]`,
    /// called only where [`cpu_has_fma`] holds). [`Unfused`]'s may be called anywhere.
    #[inline(always)]
    unsafe fn sin_cos_x4(x: [f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
        trig::sin_cos_x4(x)
    }

    /// `(sin, cos)` of eight unrelated values: [`MulAdd::sin_cos_x4`] of each half, the same
    /// bits (the emitted scalar functions' sines of inputs, eight at a time); [`FusedAvx512`]'s
    /// in AVX-512 instructions on one 512-bit vector.
    ///
    /// # Safety
    /// As [`MulAdd::sin_cos_x4`]; [`FusedAvx512`]'s runs AVX-512F instructions: the CPU must
    /// have AVX-512F, as it has inside the emitted `_avx512` variants (called only where
    /// [`cpu_has_avx512`] holds).
    #[inline(always)]
    unsafe fn sin_cos_x8(x: [f64; 2 * LANES]) -> ([f64; 2 * LANES], [f64; 2 * LANES]) {
        let half = |k: usize| std::array::from_fn(|i| x[k * LANES + i]);
        // SAFETY: the caller's guarantee, passed on
        let ((s0, c0), (s1, c1)) =
            unsafe { (Self::sin_cos_x4(half(0)), Self::sin_cos_x4(half(1))) };
        let join = |a: [f64; LANES], b: [f64; LANES]| {
            std::array::from_fn(|i| if i < LANES { a[i] } else { b[i - LANES] })
        };
        (join(s0, s1), join(c0, c1))
    }
}

/// Two roundings (product, then sum): the portable variant.
pub struct Unfused;

/// One rounding: for functions compiled with FMA enabled only (elsewhere `f64::mul_add` is a
/// slow software routine).
pub struct Fused;

/// [`Fused`], with the sines of eight values in AVX-512 instructions: for functions compiled
/// with AVX-512F enabled too (the emitted `_avx512` variants). The same bits as [`Fused`].
pub struct FusedAvx512;

impl MulAdd for Unfused {
    #[inline(always)]
    fn mul_add(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
    #[inline(always)]
    fn mul_sub(a: f64, b: f64, c: f64) -> f64 {
        a * b - c
    }
    #[inline(always)]
    fn neg_mul_add(a: f64, b: f64, c: f64) -> f64 {
        c - a * b
    }
}

impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
    #[inline(always)]
    fn mul_sub(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, -c)
    }
    #[inline(always)]
    fn neg_mul_add(a: f64, b: f64, c: f64) -> f64 {
        (-a).mul_add(b, c)
    }
    #[inline(always)]
    unsafe fn sin_cos_x4(x: [f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: the caller guarantees AVX2 (the trait method's contract)
            unsafe { trig::sin_cos_x4_avx2(x) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            trig::sin_cos_x4(x)
        }
    }
}

impl MulAdd for FusedAvx512 {
    #[inline(always)]
    fn mul_add(a: f64, b: f64, c: f64) -> f64 {
        Fused::mul_add(a, b, c)
    }
    #[inline(always)]
    fn mul_sub(a: f64, b: f64, c: f64) -> f64 {
        Fused::mul_sub(a, b, c)
    }
    #[inline(always)]
    fn neg_mul_add(a: f64, b: f64, c: f64) -> f64 {
        Fused::neg_mul_add(a, b, c)
    }
    #[inline(always)]
    unsafe fn sin_cos_x4(x: [f64; LANES]) -> ([f64; LANES], [f64; LANES]) {
        // SAFETY: the caller guarantees AVX-512F, hence AVX2
        unsafe { Fused::sin_cos_x4(x) }
    }
    #[inline(always)]
    unsafe fn sin_cos_x8(x: [f64; 2 * LANES]) -> ([f64; 2 * LANES], [f64; 2 * LANES]) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: the caller guarantees AVX-512F (the trait method's contract for this type)
            unsafe { trig::sin_cos_x8_avx512(x) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            trig::generic_sin_cos_x8(x)
        }
    }
}

/// The environment variable that forces the portable variant.
pub const PORTABLE_VARIABLE: &str = "EOMGEN_PORTABLE";

/// The environment variable that keeps the AVX2 variant where the AVX-512 one could run.
pub const NO_AVX512_VARIABLE: &str = "EOMGEN_NO_AVX512";

/// Which compiled variant of the emitted functions runs in this process ([`variant`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// Two roundings per multiply-add: the IR's bits on every machine ([`Unfused`]).
    Portable,
    /// One rounding per multiply-add, compiled for FMA and AVX2 ([`Fused`]).
    Fused,
    /// [`Variant::Fused`]'s operations compiled for AVX-512F and VL too (32 vector registers),
    /// where a function has that variant; the same bits.
    FusedAvx512,
}

impl Variant {
    /// The choice for a CPU with (or without) FMA and AVX2, and AVX-512F and VL, and the two
    /// environment variables set (or not).
    pub fn for_machine(fma: bool, avx512: bool, portable: bool, no_avx512: bool) -> Variant {
        match (fma && !portable, avx512 && !no_avx512) {
            (false, _) => Variant::Portable,
            (true, false) => Variant::Fused,
            (true, true) => Variant::FusedAvx512,
        }
    }

    /// "portable", "fused (FMA, AVX2)" or "fused (FMA, AVX-512)", for summaries and reports.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Portable => "portable",
            Variant::Fused => "fused (FMA, AVX2)",
            Variant::FusedAvx512 => "fused (FMA, AVX-512)",
        }
    }

    /// The code [`CHOICE`] stores for this variant once decided (never [`UNDECIDED`]).
    const fn code(self) -> u8 {
        match self {
            Variant::Portable => 1,
            Variant::Fused => 2,
            Variant::FusedAvx512 => 3,
        }
    }

    /// The variant [`Variant::code`] gave `code`; `None` for [`UNDECIDED`] (and any other).
    #[inline]
    const fn decoded(code: u8) -> Option<Variant> {
        match code {
            1 => Some(Variant::Portable),
            2 => Some(Variant::Fused),
            3 => Some(Variant::FusedAvx512),
            _ => None,
        }
    }
}

/// [`CHOICE`] before the first call of [`variant`]; after it, [`Variant::code`] of the choice.
const UNDECIDED: u8 = 0;

static CHOICE: AtomicU8 = AtomicU8::new(UNDECIDED);

/// Whether the CPU has FMA and AVX2 (x86-64 only; `false` elsewhere).
pub fn cpu_has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("fma") && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU has FMA, AVX2, AVX-512F and AVX-512VL (x86-64 only; `false` elsewhere): what
/// the `_avx512` variants are compiled for.
pub fn cpu_has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        cpu_has_fma()
            && std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The variant the emitted functions run in this process: [`Variant::for_machine`] of this CPU
/// and environment, decided at the first call. One atomic load after it.
#[inline]
pub fn variant() -> Variant {
    Variant::decoded(CHOICE.load(Ordering::Relaxed)).unwrap_or_else(decide)
}

#[cold]
fn decide() -> Variant {
    let set = |name: &str| std::env::var_os(name).is_some();
    let chosen = Variant::for_machine(
        cpu_has_fma(),
        cpu_has_avx512(),
        set(PORTABLE_VARIABLE),
        set(NO_AVX512_VARIABLE),
    );
    CHOICE.store(chosen.code(), Ordering::Relaxed);
    chosen
}

/// Whether the fused variants run in this process: the CPU has FMA and AVX2 and
/// [`PORTABLE_VARIABLE`] is not set.
#[inline]
pub fn fma_enabled() -> bool {
    variant() != Variant::Portable
}

/// Whether the `_avx512` variants run where a function has one: [`fma_enabled`], the CPU has
/// AVX-512F and VL, and [`NO_AVX512_VARIABLE`] is not set.
#[inline]
pub fn avx512_enabled() -> bool {
    variant() == Variant::FusedAvx512
}

/// What [`variant`] chose ([`Variant::name`]), for summaries and bench reports.
pub fn variant_name() -> &'static str {
    variant().name()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `0.1 · 10 − 1`: two roundings give exactly 0, one rounding keeps the product's error.
    #[test]
    fn fused_keeps_the_product_rounding_the_portable_variant_drops() {
        assert_eq!(Unfused::mul_sub(0.1, 10.0, 1.0), 0.0);
        assert_eq!(Fused::mul_sub(0.1, 10.0, 1.0), 0.1f64.mul_add(10.0, -1.0));
        assert_ne!(Fused::mul_sub(0.1, 10.0, 1.0), 0.0);
        assert_eq!(
            Fused::neg_mul_add(0.1, 10.0, 1.0),
            -Fused::mul_sub(0.1, 10.0, 1.0)
        );
    }

    /// Both variants' `sin_cos_x4` are the generic form's bits (on a CPU with AVX2, where the
    /// fused one may run; `trig`'s tests compare the two forms on many more arguments).
    #[test]
    fn both_variants_take_the_same_sines() {
        // a lane beyond the reduced range and one that needs the further reduction steps: the AVX2
        // form's out-of-line path
        let x = [0.3, -2.0, 1.0e7, std::f64::consts::FRAC_PI_2];
        let bits =
            |(s, c): ([f64; LANES], [f64; LANES])| (s.map(f64::to_bits), c.map(f64::to_bits));
        let generic = bits(trig::sin_cos_x4(x));
        // SAFETY: Unfused's may be called anywhere
        assert_eq!(bits(unsafe { Unfused::sin_cos_x4(x) }), generic);
        if cpu_has_fma() {
            // SAFETY: the CPU has AVX2
            assert_eq!(bits(unsafe { Fused::sin_cos_x4(x) }), generic);
        } else {
            eprintln!("this CPU has no FMA and AVX2: the fused variant cannot run here");
        }
        // eight at a time: the two halves' four-lane bits, in every variant
        let eight = [
            0.3,
            -2.0,
            1.0e7,
            std::f64::consts::FRAC_PI_2,
            0.5,
            -0.7,
            3.0,
            0.0,
        ];
        let want = trig::generic_sin_cos_x8(eight);
        let same = |(s, c): ([f64; 8], [f64; 8])| {
            assert_eq!(s.map(f64::to_bits), want.0.map(f64::to_bits));
            assert_eq!(c.map(f64::to_bits), want.1.map(f64::to_bits));
        };
        // SAFETY: Unfused's may be called anywhere
        same(unsafe { Unfused::sin_cos_x8(eight) });
        if cpu_has_fma() {
            // SAFETY: the CPU has AVX2
            same(unsafe { Fused::sin_cos_x8(eight) });
        }
        if cpu_has_avx512() {
            // SAFETY: the CPU has AVX-512F
            same(unsafe { FusedAvx512::sin_cos_x8(eight) });
        } else {
            eprintln!("this CPU has no AVX-512: the AVX-512 variant cannot run here");
        }
    }

    #[test]
    fn the_choice_follows_the_cpu() {
        let set = |name: &str| std::env::var_os(name).is_some();
        if set(PORTABLE_VARIABLE) {
            assert!(!fma_enabled());
        } else {
            assert_eq!(fma_enabled(), cpu_has_fma());
        }
        assert_eq!(
            avx512_enabled(),
            fma_enabled() && cpu_has_avx512() && !set(NO_AVX512_VARIABLE)
        );
        assert!(!cpu_has_avx512() || cpu_has_fma());
    }

    /// Every combination of the CPU's features and the two variables.
    #[test]
    fn the_variables_override_the_cpu() {
        use Variant::*;
        for (fma, avx512, portable, no_avx512, want) in [
            (false, false, false, false, Portable),
            (true, false, false, false, Fused),
            (true, true, false, false, FusedAvx512),
            (true, true, true, false, Portable),
            (true, true, false, true, Fused),
            (true, true, true, true, Portable),
            (true, false, false, true, Fused),
            (false, false, true, true, Portable),
        ] {
            assert_eq!(
                Variant::for_machine(fma, avx512, portable, no_avx512),
                want,
                "fma {fma}, avx512 {avx512}, portable {portable}, no_avx512 {no_avx512}"
            );
        }
        assert_eq!(FusedAvx512.name(), "fused (FMA, AVX-512)");
        // the codes `variant` stores decode to the variants stored
        assert_eq!(Variant::decoded(UNDECIDED), None);
        for v in [Portable, Fused, FusedAvx512] {
            assert_ne!(v.code(), UNDECIDED);
            assert_eq!(Variant::decoded(v.code()), Some(v));
        }
    }
}
