//! The emitted code does not allocate: the free functions never, the `Dynamics` adapter
//! (`Emitted`) not when the output buffers already have the model's size, nor its four-state
//! calls (emitted, or four scalar calls for a module without an emitted one). Counted with a global allocator that
//! counts every allocation of this test binary (one test only, so nothing else runs beside it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use eomgen_core::{BaseMotion, Dynamics, Emitted};
use eomgen_generated::{chain_16, gimbal, gimbal_fixed};
use nalgebra::{DMatrix, DVector};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn evaluations_do_not_allocate() {
    let (q, qd) = ([0.1, -0.2, 0.3, 0.4], [1.0, -2.0, 0.5, 3.0]);
    let base = BaseMotion::from_array(&std::array::from_fn(|k| 0.1 * k as f64 - 0.7));
    let (mut jd, mut fd) = (DMatrix::zeros(4, 4), DVector::zeros(4));
    let mut parametric = Emitted::<_, 4>(gimbal::Gimbal::default());
    let mut fixed = Emitted::<_, 4>(gimbal_fixed::GimbalFixed);
    let mut chain = Emitted::<_, 16>(chain_16::Chain16::default());
    let bases = [base; 4];
    let (q4, qd4) = ([0.3; 16], [-0.5; 16]);
    let (q64, qd64) = ([0.2; 64], [0.7; 64]);
    let (mut j4, mut f4) = ([0.0; 64], [0.0; 16]);
    let (mut j256, mut f64s) = ([0.0; 1024], [0.0; 64]);
    let (mut j, mut f) = ([[0.0; 4]; 4], [0.0; 4]);
    let mut sink = 0.0;
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..10 {
        gimbal::mass_matrix_and_bias(&parametric.0.params, &q, &qd, &base, &mut j, &mut f);
        sink += j[0][0] + f[3] + gimbal::energies(&parametric.0.params, &q, &qd, &base).kinetic;
        gimbal_fixed::mass_matrix_and_bias(&q, &qd, &base, &mut j, &mut f);
        sink += j[0][0] + f[3] + gimbal_fixed::energies(&q, &qd, &base).potential;
        parametric.mass_matrix_and_bias(&q, &qd, &base, &mut jd, &mut fd);
        sink += jd[(0, 0)] + parametric.energies(&q, &qd, &base).kinetic;
        fixed.mass_matrix_and_bias(&q, &qd, &base, &mut jd, &mut fd);
        sink += fd[3] + fixed.energies(&q, &qd, &base).potential;
        parametric.mass_matrix_and_bias_x4(&q4, &qd4, &bases, &mut j4, &mut f4);
        chain.mass_matrix_and_bias_x4(&q64, &qd64, &bases, &mut j256, &mut f64s);
        sink += j4[5] + f4[15] + j256[1000] + f64s[63];
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sink.is_finite());
    assert_eq!(after - before, 0, "allocations during 60 evaluations");
}
