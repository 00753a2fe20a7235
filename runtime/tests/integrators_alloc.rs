//! No heap allocation per step: after `Integrator::new`, a whole `integrate` call of every
//! method, under both switching policies, allocates nothing (a counting global allocator; a
//! test binary of its own so that no other test's allocations are counted).

use eomgen_runtime::BaseMotion;
use eomgen_runtime::integrate::problems::{
    DoublePendulum, Relay, ThresholdSwitch, UnforcedMechanism,
};
use eomgen_runtime::integrate::{
    AdaptiveOptions, Integrator, IntervalSettings, Method, Stats, SwitchingPolicy, Unswitched,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Allocations are counted on the test's own thread only (the test harness allocates on
    /// its main thread while a test runs, which made the count flaky).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count_this_thread() {
    COUNTED.with(|c| c.set(true));
}

fn counted() -> bool {
    COUNTED.try_with(|c| c.get()).unwrap_or(false)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counted() {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counted() {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn methods() -> Vec<Method> {
    let mut dp5 = AdaptiveOptions::uniform(1e-9, 1e-9);
    dp5.max_step = 0.01;
    vec![
        Method::Euler,
        Method::ConstantAcceleration,
        Method::Heun,
        Method::Rk4,
        Method::Rk10,
        Method::DormandPrince5(dp5.clone()),
        Method::Dop853(dp5),
    ]
}

#[test]
fn integrate_does_not_allocate() {
    count_this_thread();
    let pendulum = DoublePendulum {
        masses: [1.0, 0.7],
        lengths: [0.8, 0.5],
        gravity: 9.81,
    };
    for method in methods() {
        for policy in [SwitchingPolicy::Thesis, SwitchingPolicy::located()] {
            let name = method.name();
            // A mechanism through the Cholesky wrapper.
            let mut sys = Unswitched(UnforcedMechanism::new(pendulum, BaseMotion::FIXED));
            let mut integ = Integrator::new(method.clone(), 4, 0).unwrap();
            let mut x = vec![1.2, -0.6, 0.0, 1.5];
            let mut stats = Stats::default();
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            integ
                .integrate(
                    &mut sys,
                    IntervalSettings::new(0.0, 0.5, 0.01).with_policy(policy),
                    &mut x,
                    &mut stats,
                    |_| {},
                )
                .unwrap();
            assert_eq!(
                ALLOCATIONS.load(Ordering::SeqCst),
                before,
                "{name} {policy:?}: pendulum allocated"
            );
            // Located switches (ThresholdSwitch) and chattering (Relay).
            let mut sw = ThresholdSwitch::default();
            let mut integ = Integrator::new(method.clone(), 1, 1).unwrap();
            let mut y = vec![1.0];
            let mut relay = Relay::default();
            let mut r = vec![0.0155];
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            integ
                .integrate(
                    &mut sw,
                    IntervalSettings::new(0.0, 1.0, 0.01).with_policy(policy),
                    &mut y,
                    &mut stats,
                    |_| {},
                )
                .unwrap();
            integ
                .integrate(
                    &mut relay,
                    IntervalSettings::new(0.0, 0.1, 0.01).with_policy(policy),
                    &mut r,
                    &mut stats,
                    |_| {},
                )
                .unwrap();
            assert_eq!(
                ALLOCATIONS.load(Ordering::SeqCst),
                before,
                "{name} {policy:?}: switching allocated"
            );
            assert!(stats.steps > 0);
        }
    }
}
