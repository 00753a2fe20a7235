//! Newton-Euler, energies, forward kinematics and the forward-dynamics solve allocate nothing per
//! call after construction (ARCHITECTURE.md: hot paths do not allocate).
//!
//! A separate test binary, because it installs a counting global allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use eomgen_runtime::forward_dynamics::ForwardDynamics;
use eomgen_runtime::newton_euler::{BodyPose, forward_kinematics};
use eomgen_runtime::{BaseMotion, Dynamics, Model, NewtonEuler};
use nalgebra::{DMatrix, DVector};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn hot_paths_do_not_allocate() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/gimbal.toml");
    let model = Model::from_file(path).unwrap();
    let mut ne = NewtonEuler::new(model.mechanism(&model.default_values()).unwrap());
    let (mut j, mut f, mut qdd) = (DMatrix::zeros(4, 4), DVector::zeros(4), DVector::zeros(4));
    let mut solver = ForwardDynamics::new(4);
    let mut poses = [BodyPose::default(); 4];
    let (q, qd, xi) = (
        [0.1, 0.2, 0.3, 0.4],
        [1.0, -2.0, 0.5, 3.0],
        [0.01, 0.0, -0.02, 0.0],
    );
    let base = BaseMotion {
        angles: [0.1, 0.2, 0.3],
        rates: [0.4, 0.5, 0.6],
        accelerations: [1.0, 2.0, 3.0],
        velocity: [1.0; 3],
        acceleration: [2.0; 3],
    };
    // the counter sees allocations at all
    let probe = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > probe);
    drop(v);
    let before = allocations();
    for _ in 0..10 {
        ne.mass_matrix_and_bias(&q, &qd, &base, &mut j, &mut f);
        let _ = ne.energies(&q, &qd, &base);
        forward_kinematics(ne.mechanism(), &q, &base.angles, &mut poses);
        solver.solve(&j, &xi, &f, &mut qdd).unwrap();
    }
    assert_eq!(
        allocations() - before,
        0,
        "heap allocations in the hot path"
    );
    assert!(qdd.iter().all(|x| x.is_finite()));
}
