//! The emitted code does not allocate: the free functions never, the `Dynamics` impls not when
//! the output buffers already have the model's size. Counted with a global allocator that
//! counts every allocation of this test binary (one test only, so nothing else runs beside it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use eomgen_generated::{gimbal, gimbal_fixed};
use eomgen_runtime::{BaseMotion, Dynamics};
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
    let mut parametric = gimbal::Gimbal::default();
    let mut fixed = gimbal_fixed::GimbalFixed;
    let (mut j, mut f) = ([[0.0; 4]; 4], [0.0; 4]);
    let mut sink = 0.0;
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..10 {
        gimbal::mass_matrix_and_bias(&parametric.params, &q, &qd, &base, &mut j, &mut f);
        sink += j[0][0] + f[3] + gimbal::energies(&parametric.params, &q, &qd, &base).kinetic;
        gimbal_fixed::mass_matrix_and_bias(&q, &qd, &base, &mut j, &mut f);
        sink += j[0][0] + f[3] + gimbal_fixed::energies(&q, &qd, &base).potential;
        parametric.mass_matrix_and_bias(&q, &qd, &base, &mut jd, &mut fd);
        sink += jd[(0, 0)] + parametric.energies(&q, &qd, &base).kinetic;
        fixed.mass_matrix_and_bias(&q, &qd, &base, &mut jd, &mut fd);
        sink += fd[3] + fixed.energies(&q, &qd, &base).potential;
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sink.is_finite());
    assert_eq!(after - before, 0, "allocations during 40 evaluations");
}
