//! The one adapter between an emitted module and [`Dynamics`].
//!
//! An emitted module (`generated/src/<module>.rs`) holds its model's equations as functions over
//! arrays of its size `N` and implements [`EmittedModel<N>`] by forwarding to them; nothing else.
//! [`Emitted<M, N>`] makes any such model a [`Dynamics`]: it checks the lengths of the caller's
//! slices, converts them to arrays, and copies the results into the caller's buffers. A slice of
//! the wrong length is a caller's bug and panics naming the lengths (the library's entry points,
//! `eomgen eval` and the Python package, check lengths before and report them as input errors);
//! it is never padded or cut.

use nalgebra::{DMatrix, DVector};

use crate::lanes::{self, BaseMotionX4, F64x4, LANES};
use crate::{BaseMotion, Dynamics, Energies, MechanismDerivatives};

/// The equations of one emitted module over arrays of its `N` coordinates.
pub trait EmittedModel<const N: usize> {
    /// `J` (row-major) and `f` at `(q, q̇)` and the base motion. Every entry of both is
    /// assigned (the emitted functions assign the whole arrays): [`Emitted`] hands it
    /// nalgebra's storage itself.
    fn mass_matrix_and_bias(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        base: &BaseMotion,
        mass_matrix: &mut [[f64; N]; N],
        bias: &mut [f64; N],
    );

    /// `K` and `U` at `(q, q̇)` and the base motion.
    fn energies(&self, q: &[f64; N], qd: &[f64; N], base: &BaseMotion) -> Energies;

    /// Whether the module has an emitted four-state function
    /// ([`EmittedModel::mass_matrix_and_bias_x4`] overridden); without one [`Emitted`] makes the
    /// four scalar calls into the caller's buffers directly, with no lanes to gather and
    /// scatter.
    const HAS_FOUR_STATE_FUNCTION: bool = false;

    /// [`EmittedModel::mass_matrix_and_bias`] of four states, lane `k` of every value state
    /// `k`'s. Modules with an emitted four-state function forward to it (every shipped module);
    /// the default (a module above the emitter's `FOUR_STATE_OP_LIMIT`, where no four-state body
    /// has been measured) makes the four scalar calls, so each lane has the scalar function's
    /// bits either way.
    fn mass_matrix_and_bias_x4(
        &self,
        q: &[F64x4; N],
        qd: &[F64x4; N],
        base: &BaseMotionX4,
        mass_matrix: &mut [[F64x4; N]; N],
        bias: &mut [F64x4; N],
    ) {
        lanes::four_scalar_calls(q, qd, base, mass_matrix, bias, |q, qd, base, j, f| {
            self.mass_matrix_and_bias(q, qd, base, j, f)
        });
    }

    /// Number of load points; 0 for a model without `[[load_points]]`.
    const LOAD_POINT_COUNT: usize = 0;

    /// `Q` of the loads at the load points (`load`: 6 entries per point, checked by the
    /// caller), written to `generalized_force`. A model without load points has no such force.
    fn load_generalized_force(
        &self,
        q: &[f64; N],
        base: &BaseMotion,
        load: &[f64],
        generalized_force: &mut [f64; N],
    ) {
        let _ = (q, base, load);
        *generalized_force = [0.0; N];
    }

    /// Whether the module has [`EmittedModel::derivatives`] (its model's file says
    /// `derivatives = true`).
    const HAS_DERIVATIVES: bool = false;

    /// `∂f/∂q`, `∂f/∂q̇`, `∂(J a)/∂q` (row-major, `[i][j]`: row `i` by coordinate `j`) and
    /// `∂f/∂base` (by the 15 base inputs) at `(q, q̇)`, the base motion and `a`. The default (a
    /// module without derivatives, [`EmittedModel::HAS_DERIVATIVES`] false) writes nothing.
    #[allow(clippy::too_many_arguments)]
    fn derivatives(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        base: &BaseMotion,
        a: &[f64; N],
        df_dq: &mut [[f64; N]; N],
        df_dqd: &mut [[f64; N]; N],
        dja_dq: &mut [[f64; N]; N],
        df_dbase: &mut [[f64; 15]; N],
    ) {
        let _ = (q, qd, base, a, df_dq, df_dqd, dja_dq, df_dbase);
    }

    /// Whether the module has [`EmittedModel::forward_dynamics`] (the deriver emits it where
    /// the articulated-body algorithm takes fewer operations than `J` + `f` and a symmetric
    /// solve).
    const HAS_FORWARD_DYNAMICS: bool = false;

    /// `q̈` of `J q̈ = Ξ + f` at `(q, q̇)`, the base motion and `xi` (`Ξ`), by the emitted
    /// articulated-body algorithm. The default (a module without it,
    /// [`EmittedModel::HAS_FORWARD_DYNAMICS`] false) writes nothing.
    fn forward_dynamics(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        base: &BaseMotion,
        xi: &[f64; N],
        qdd: &mut [f64; N],
    ) {
        let _ = (q, qd, base, xi, qdd);
    }
}

/// An emitted model as a [`Dynamics`] (the registry `eomgen_generated::MODELS` builds these).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Emitted<M, const N: usize>(pub M);

/// `v` as an array of `N`, or a panic naming the lengths.
fn array<'a, const N: usize>(v: &'a [f64], what: &str) -> &'a [f64; N] {
    v.try_into()
        .unwrap_or_else(|_| wrong_length(what, v.len(), N))
}

/// `v` as a mutable array of `N` (a buffer the call writes), or a panic naming the lengths.
fn array_mut<'a, const N: usize>(v: &'a mut [f64], what: &str) -> &'a mut [f64; N] {
    let entries = v.len();
    v.try_into()
        .unwrap_or_else(|_| wrong_length(what, entries, N))
}

/// `entries` (N·N of them, checked) as a row-major `N × N` array, written in place.
fn matrix_mut<const N: usize>(entries: &mut [f64]) -> &mut [[f64; N]; N] {
    assert_eq!(entries.len(), N * N);
    // SAFETY: `[[f64; N]; N]` is N·N contiguous `f64`s with `f64`'s alignment, and the
    // slice holds exactly N·N of them, borrowed mutably for the returned lifetime only
    unsafe { &mut *entries.as_mut_ptr().cast::<[[f64; N]; N]>() }
}

/// Panics naming `what` unless `v` holds four states of `per_state` entries.
fn check_four_states(v: &[f64], what: &str, per_state: usize) {
    if v.len() != LANES * per_state {
        wrong_four_states(what, v.len(), per_state);
    }
}

/// The panic of [`array`] and [`array_mut`]: a caller's slice of the wrong length.
#[cold]
#[track_caller]
fn wrong_length(what: &str, entries: usize, n: usize) -> ! {
    panic!("{what} has {entries} entries; the model has {n} coordinates")
}

/// The panic of the four-state buffers: `per_state` entries each, four states.
#[cold]
#[track_caller]
fn wrong_four_states(what: &str, entries: usize, per_state: usize) -> ! {
    panic!("{what} of four states has {entries} entries, not 4 × {per_state}")
}

impl<M: EmittedModel<N>, const N: usize> Emitted<M, N> {
    /// [`Dynamics::mass_matrix_and_bias_x4`] of a module with the emitted four-state function,
    /// the states' layouts changed by AVX2 transposes (`lanes::avx2`: the same values, each lane
    /// vector stored whole, so that the emitted function's loads of them are forwarded).
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn four_states_avx2(
        &self,
        q: &[f64],
        qd: &[f64],
        base: &[BaseMotion; 4],
        mass_matrix: &mut [f64],
        bias: &mut [f64],
    ) {
        let (mut j, mut f) = ([[F64x4::ZERO; N]; N], [F64x4::ZERO; N]);
        // SAFETY: AVX2 by the caller
        let (q, qd, base) = unsafe {
            (
                lanes::avx2::gather(q),
                lanes::avx2::gather(qd),
                lanes::avx2::from_motions(base),
            )
        };
        self.0
            .mass_matrix_and_bias_x4(&q, &qd, &base, &mut j, &mut f);
        // SAFETY: AVX2 by the caller
        unsafe { lanes::avx2::scatter(&j, &f, mass_matrix, bias) };
    }
}

impl<M: EmittedModel<N>, const N: usize> Dynamics for Emitted<M, N> {
    fn dof(&self) -> usize {
        N
    }

    /// Resizes `mass_matrix` / `bias` if they do not have the model's size (allocates only
    /// then).
    fn mass_matrix_and_bias(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        mass_matrix: &mut DMatrix<f64>,
        bias: &mut DVector<f64>,
    ) {
        if mass_matrix.shape() != (N, N) {
            mass_matrix.resize_mut(N, N, 0.0);
        }
        if bias.len() != N {
            bias.resize_vertically_mut(N, 0.0);
        }
        // written in place (the emitted functions assign every entry): J is symmetric, so its
        // row-major entries are also the column-major ones nalgebra stores
        let j = matrix_mut(mass_matrix.as_mut_slice());
        let f = array_mut(bias.as_mut_slice(), "f");
        self.0
            .mass_matrix_and_bias(array(q, "q"), array(qd, "q̇"), base, j, f);
    }

    fn energies(&mut self, q: &[f64], qd: &[f64], base: &BaseMotion) -> Energies {
        self.0.energies(array(q, "q"), array(qd, "q̇"), base)
    }

    /// Through the module's four-state function where it has one; else four scalar calls, each
    /// writing its state's rows in place (the bits of [`EmittedModel::mass_matrix_and_bias_x4`]'s
    /// default, which makes the same calls, without its lanes). Panics on lengths other than
    /// four states' (`q`, `qd`: 4 N, `mass_matrix`: 4 N², `bias`: 4 N).
    fn mass_matrix_and_bias_x4(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &[BaseMotion; 4],
        mass_matrix: &mut [f64],
        bias: &mut [f64],
    ) {
        if !M::HAS_FOUR_STATE_FUNCTION {
            check_four_states(q, "q", N);
            check_four_states(qd, "q̇", N);
            check_four_states(mass_matrix, "J", N * N);
            check_four_states(bias, "f", N);
            let states = q.chunks_exact(N).zip(qd.chunks_exact(N)).zip(base);
            let outputs = mass_matrix
                .chunks_exact_mut(N * N)
                .zip(bias.chunks_exact_mut(N));
            for (((q, qd), base), (j, f)) in states.zip(outputs) {
                self.0.mass_matrix_and_bias(
                    array(q, "q"),
                    array(qd, "q̇"),
                    base,
                    matrix_mut(j),
                    array_mut(f, "f"),
                );
            }
            return;
        }
        check_four_states(q, "q", N);
        check_four_states(qd, "q̇", N);
        check_four_states(mass_matrix, "J", N * N);
        check_four_states(bias, "f", N);
        #[cfg(target_arch = "x86_64")]
        if crate::fused::fma_enabled() {
            // SAFETY: the fused variants run only where the CPU has FMA and AVX2
            return unsafe { self.four_states_avx2(q, qd, base, mass_matrix, bias) };
        }
        let (mut j, mut f) = ([[F64x4::ZERO; N]; N], [F64x4::ZERO; N]);
        let (q, qd) = (F64x4::gather(q), F64x4::gather(qd));
        let base = BaseMotionX4::from_motions(base);
        self.0
            .mass_matrix_and_bias_x4(&q, &qd, &base, &mut j, &mut f);
        lanes::scatter(&j, &f, mass_matrix, bias);
    }

    fn load_point_count(&self) -> usize {
        M::LOAD_POINT_COUNT
    }

    /// Adds `Q` to `out`; panics if `load` does not have 6 entries per load point.
    fn load_generalized_force(
        &mut self,
        q: &[f64],
        base: &BaseMotion,
        load: &[f64],
        out: &mut [f64],
    ) {
        assert_eq!(
            load.len(),
            6 * M::LOAD_POINT_COUNT,
            "load_generalized_force: six load entries per load point"
        );
        let mut generalized_force = [0.0; N];
        self.0
            .load_generalized_force(array(q, "q"), base, load, &mut generalized_force);
        let out: &mut [f64; N] = array_mut(out, "Q");
        out.iter_mut()
            .zip(&generalized_force)
            .for_each(|(o, x)| *o += x);
    }

    /// The module's emitted derivatives where it has them (else `false`, nothing written);
    /// `out`'s matrices are resized if they do not have the model's shapes (allocating only
    /// then).
    fn derivatives(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        a: &[f64],
        out: &mut MechanismDerivatives,
    ) -> bool {
        if !M::HAS_DERIVATIVES {
            return false;
        }
        let (mut dq, mut dqd, mut dja) = ([[0.0; N]; N], [[0.0; N]; N], [[0.0; N]; N]);
        let mut db = [[0.0; 15]; N];
        self.0.derivatives(
            array(q, "q"),
            array(qd, "q̇"),
            base,
            array(a, "a"),
            &mut dq,
            &mut dqd,
            &mut dja,
            &mut db,
        );
        out.set_rows(&dq, &dqd, &dja, &db);
        true
    }

    /// The module's emitted forward dynamics where it has them (else `false`, nothing written);
    /// panics if a slice does not have the model's length.
    fn forward_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        xi: &[f64],
        qdd: &mut [f64],
    ) -> bool {
        if !M::HAS_FORWARD_DYNAMICS {
            return false;
        }
        let qdd = array_mut(qdd, "q̈");
        self.0
            .forward_dynamics(array(q, "q"), array(qd, "q̇"), base, array(xi, "Ξ"), qdd);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-coordinate model whose equations are easy to read back: `J = [[q0, qd0], [qd0,
    /// q1]]`, `f = base angles 0 and 1 + q̇`.
    struct Toy;

    impl EmittedModel<2> for Toy {
        fn mass_matrix_and_bias(
            &self,
            q: &[f64; 2],
            qd: &[f64; 2],
            base: &BaseMotion,
            mass_matrix: &mut [[f64; 2]; 2],
            bias: &mut [f64; 2],
        ) {
            *mass_matrix = [[q[0], qd[0]], [qd[0], q[1]]];
            *bias = [base.angles[0] + qd[0], base.angles[1] + qd[1]];
        }
        fn energies(&self, q: &[f64; 2], qd: &[f64; 2], _: &BaseMotion) -> Energies {
            Energies {
                kinetic: qd[0] * qd[1],
                potential: q[0] - q[1],
            }
        }
    }

    /// [`Toy`] with a four-state function of its own: the same equations on lanes.
    struct ToyWithLanes;

    impl EmittedModel<2> for ToyWithLanes {
        fn mass_matrix_and_bias(
            &self,
            q: &[f64; 2],
            qd: &[f64; 2],
            base: &BaseMotion,
            mass_matrix: &mut [[f64; 2]; 2],
            bias: &mut [f64; 2],
        ) {
            Toy.mass_matrix_and_bias(q, qd, base, mass_matrix, bias);
        }
        fn energies(&self, q: &[f64; 2], qd: &[f64; 2], base: &BaseMotion) -> Energies {
            Toy.energies(q, qd, base)
        }
        const HAS_FOUR_STATE_FUNCTION: bool = true;
        fn mass_matrix_and_bias_x4(
            &self,
            q: &[F64x4; 2],
            qd: &[F64x4; 2],
            base: &BaseMotionX4,
            mass_matrix: &mut [[F64x4; 2]; 2],
            bias: &mut [F64x4; 2],
        ) {
            *mass_matrix = [[q[0], qd[0]], [qd[0], q[1]]];
            *bias = [base.angles[0] + qd[0], base.angles[1] + qd[1]];
        }
    }

    /// Four states of two coordinates and their base motions.
    fn four_states_of_two() -> (Vec<f64>, Vec<f64>, [BaseMotion; 4]) {
        let q: Vec<f64> = (0..8).map(|k| k as f64 + 1.0).collect();
        let qd: Vec<f64> = (0..8).map(|k| 0.25 * k as f64 - 1.0).collect();
        let base: [BaseMotion; 4] = std::array::from_fn(|k| BaseMotion {
            angles: [k as f64, -(k as f64), 0.5],
            ..BaseMotion::FIXED
        });
        (q, qd, base)
    }

    #[test]
    fn four_states_by_lanes_or_by_scalar_calls_are_the_same() {
        let (q, qd, base) = four_states_of_two();
        let (mut j, mut f) = (vec![0.0; 16], vec![0.0; 8]);
        Emitted(Toy).mass_matrix_and_bias_x4(&q, &qd, &base, &mut j, &mut f);
        let (mut j_lanes, mut f_lanes) = (vec![0.0; 16], vec![0.0; 8]);
        Emitted(ToyWithLanes).mass_matrix_and_bias_x4(&q, &qd, &base, &mut j_lanes, &mut f_lanes);
        assert_eq!((j, f), (j_lanes, f_lanes));
    }

    #[test]
    #[should_panic(expected = "J of four states has 15 entries, not 4 × 4")]
    fn four_states_in_a_buffer_of_the_wrong_length_are_refused() {
        let (q, qd, base) = four_states_of_two();
        Emitted(Toy).mass_matrix_and_bias_x4(&q, &qd, &base, &mut [0.0; 15], &mut [0.0; 8]);
    }

    #[test]
    #[should_panic(expected = "q of four states has 7 entries, not 4 × 2")]
    fn four_states_of_the_wrong_length_are_refused() {
        let (q, qd, base) = four_states_of_two();
        Emitted(Toy).mass_matrix_and_bias_x4(&q[..7], &qd, &base, &mut [0.0; 16], &mut [0.0; 8]);
    }

    /// The lanes path names the argument as the scalar calls' path does.
    #[test]
    #[should_panic(expected = "f of four states has 9 entries, not 4 × 2")]
    fn four_states_in_lanes_of_the_wrong_length_are_refused() {
        let (q, qd, base) = four_states_of_two();
        let mut model = Emitted(ToyWithLanes);
        model.mass_matrix_and_bias_x4(&q, &qd, &base, &mut [0.0; 16], &mut [0.0; 9]);
    }

    #[test]
    fn the_four_state_default_is_four_scalar_calls() {
        let mut model = Emitted(Toy);
        let (q, qd, base) = four_states_of_two();
        let (mut j4, mut f4) = (vec![0.0; 16], vec![0.0; 8]);
        model.mass_matrix_and_bias_x4(&q, &qd, &base, &mut j4, &mut f4);
        let (mut j, mut f) = (DMatrix::zeros(2, 2), DVector::zeros(2));
        for (k, base) in base.iter().enumerate() {
            let s = 2 * k..2 * k + 2;
            model.mass_matrix_and_bias(&q[s.clone()], &qd[s.clone()], base, &mut j, &mut f);
            assert_eq!(&j4[4 * k..4 * k + 4], j.transpose().as_slice(), "state {k}");
            assert_eq!(&f4[s], f.as_slice(), "state {k}");
        }
        assert_eq!(j4[4..8], [3.0, -0.5, -0.5, 4.0]);
    }

    #[test]
    fn a_module_without_forward_dynamics_says_so_and_writes_nothing() {
        let mut qdd = [7.0; 2];
        let direct = Emitted(Toy).forward_dynamics(
            &[1.0, 2.0],
            &[0.0; 2],
            &BaseMotion::FIXED,
            &[1.0; 2],
            &mut qdd,
        );
        assert!(!direct);
        assert_eq!(qdd, [7.0; 2]);
    }

    #[test]
    #[should_panic(expected = "q has 3 entries; the model has 2 coordinates")]
    fn a_slice_of_the_wrong_length_is_refused_not_padded() {
        Emitted(Toy).energies(&[1.0, 2.0, 3.0], &[0.0, 0.0], &BaseMotion::FIXED);
    }

    #[test]
    #[should_panic(expected = "Q has 3 entries; the model has 2 coordinates")]
    fn a_buffer_of_the_wrong_length_is_refused_naming_it() {
        Emitted(Toy).load_generalized_force(&[0.0; 2], &BaseMotion::FIXED, &[], &mut [0.0; 3]);
    }

    #[test]
    #[should_panic(expected = "q̈ has 3 entries; the model has 2 coordinates")]
    fn the_mutable_conversion_names_its_argument() {
        array_mut::<2>(&mut [0.0; 3], "q̈");
    }

    #[test]
    #[should_panic(expected = "six load entries per load point")]
    fn a_model_without_load_points_takes_no_load() {
        Emitted(Toy).load_generalized_force(
            &[0.0; 2],
            &BaseMotion::FIXED,
            &[1.0; 6],
            &mut [0.0; 2],
        );
    }
}
