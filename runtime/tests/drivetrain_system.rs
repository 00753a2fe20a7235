//! The drive system as the simulator sees it: no allocation per right-hand-side call, errors
//! that name the quantity, the gimbal model's drivetrain and its output columns.

mod drivetrain_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use drivetrain_support::*;
use eomgen_runtime::drivetrain::DriveSystem;
use eomgen_runtime::model::Drivetrain;
use eomgen_runtime::{BaseMotion, Model, OdeSystem, RhsError, SwitchedSystem};

/// Counts allocations of this thread while `COUNTING` is set.
struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const GIMBAL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/gimbal.toml");

/// The gimbal's drivetrain on a constant, coupled 4 × 4 mass matrix (J_01 etc. nonzero so that
/// the stuck solve couples).
fn gimbal_like() -> DriveSystem<ConstantMassMatrix> {
    let model = Model::from_file(GIMBAL).unwrap();
    let j = ConstantMassMatrix::rows(
        4,
        &[
            2e-2, 1e-5, 1e-3, 2e-6, 1e-5, 3e-5, 0.0, 1e-6, 1e-3, 0.0, 5e-3, 1e-6, 2e-6, 1e-6, 1e-6,
            2e-5,
        ],
    );
    DriveSystem::from_model(
        &model,
        &model.default_values(),
        j,
        Box::new(BaseMotion::FIXED),
        no_torque(),
    )
    .unwrap()
}

#[test]
fn right_hand_side_events_and_mode_updates_do_not_allocate() {
    let mut sys = gimbal_like();
    sys.set_voltages(&[3.0, -2.0]);
    // rotors at rest (stuck), loads moving, a current near the limit
    let mut x = sys.initial_state(&[0.1, 0.0, -0.2, 0.0], &[0.3, 0.0, -0.1, 0.0]);
    let mut dx = vec![0.0; x.len()];
    let mut g = vec![0.0; sys.event_count()];
    let mut row = vec![0.0; sys.output_names().len()];
    sys.update_modes(0.0, &mut x);
    assert!(
        sys.modes().stuck[1] && sys.modes().stuck[3],
        "test setup: rotors stuck"
    );
    sys.derivative(0.0, &x, &mut dx).unwrap();
    let mut rk = Rk4::new(x.len());
    COUNTING.with(|c| c.set(true));
    for k in 0..50 {
        let t = k as f64 * 1e-5;
        sys.update_modes(t, &mut x);
        sys.events(t, &x, &mut g);
        sys.write_outputs(t, &x, &mut row).unwrap();
        rk.step(&mut sys, t, &mut x, 1e-5).unwrap();
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        0,
        "allocations in the hot path"
    );
}

#[test]
fn gimbal_drivetrain_output_columns() {
    let sys = gimbal_like();
    assert_eq!(sys.dimension(), 12);
    assert_eq!(
        sys.output_names(),
        [
            "i_R1",
            "i_R2",
            "theta_b_gear1",
            "theta_b_gear2",
            "u_cmd_R1",
            "u_cmd_R2",
            "u_R1",
            "u_R2",
            "T_ele_R1",
            "T_ele_R2",
            "T_E_gear1",
            "T_E_gear2",
            "T_as_alpha_m",
            "T_as_beta_m",
            "T_outros_alpha_m",
            "T_outros_beta_m",
            "stuck_alpha_m",
            "stuck_beta_m",
            "saturated_R1",
            "saturated_R2",
            "contact_gear1",
            "contact_gear2"
        ]
    );
    assert_eq!(sys.event_count(), 2 * 2 + 2 + 2);
}

/// Voltage saturation (2.142)-(2.145): commanded and applied both reported.
#[test]
fn commanded_and_applied_voltages() {
    let mut m = motor(0, None);
    m.voltage_limit = Some(12.0);
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[1e-3]),
        Drivetrain {
            motors: vec![m],
            ..Default::default()
        },
        no_torque(),
    );
    sys.set_voltages(&[-20.0]);
    assert_eq!(
        (sys.commanded_voltages(), sys.applied_voltages()),
        (&[-20.0][..], &[-12.0][..])
    );
    let x = sys.initial_state(&[0.0], &[0.0]);
    let names = sys.output_names();
    let mut row = vec![0.0; names.len()];
    sys.write_outputs(0.0, &x, &mut row).unwrap();
    let col = |n: &str| row[names.iter().position(|c| c == n).unwrap()];
    assert_eq!((col("u_cmd_M0"), col("u_M0")), (-20.0, -12.0));
    // di/dt(0) = u/L with the applied voltage
    let mut dx = vec![0.0; 3];
    sys.derivative(0.0, &x, &mut dx).unwrap();
    assert!((dx[2] + 12.0 / 1e-3).abs() < 1e-9);
}

#[test]
fn errors_name_the_quantity() {
    let mut sys = system(
        ConstantMassMatrix::rows(2, &[1.0, 1.0, 1.0, 1.0]),
        Drivetrain::default(),
        no_torque(),
    );
    let x = [0.0; 4];
    let mut dx = [0.0; 4];
    match sys.derivative(0.0, &x, &mut dx) {
        Err(RhsError::Singular(what)) => assert!(what.contains("mass matrix J"), "{what}"),
        other => panic!("{other:?}"),
    }
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[1.0, 1.0]),
        Drivetrain::default(),
        no_torque(),
    );
    match sys.derivative(0.0, &[0.0, 0.0, f64::NAN, 0.0], &mut dx) {
        Err(RhsError::NonFinite(what)) => assert!(what.contains("state q0_dot = NaN"), "{what}"),
        other => panic!("{other:?}"),
    }
    // joint 0 stuck on a singular J: the column-replaced matrix [[1, 1], [0, 1]] is regular, the
    // final solve (2.121) is not, and says so
    let f = friction(0, 0.0, 0.1, 0.1, 1e-3, 0.5);
    let drivetrain = Drivetrain {
        friction: vec![f],
        ..Default::default()
    };
    let mut sys = system(
        ConstantMassMatrix::rows(2, &[1.0, 1.0, 1.0, 1.0]),
        drivetrain,
        no_torque(),
    );
    let mut x = [0.0; 4];
    sys.update_modes(0.0, &mut x);
    match sys.derivative(0.0, &x, &mut dx) {
        Err(RhsError::Singular(what)) => assert!(what.contains("(2.121)"), "{what}"),
        other => panic!("{other:?}"),
    }
}
