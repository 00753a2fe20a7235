//! The shipped arm `models/ur5.toml` (imported from example-robot-data's UR5) driven by motors and
//! gears: `scenarios/models/ur5_geared.toml` carries the same links as the shipped model, and
//! `scenarios/ur5_pick.toml` runs end to end and tracks its ramps, with the currents inside the
//! motors' limits, and the arm comes to rest with its gears carrying gravity.

use eomgen_runtime::{BaseMotion, Dynamics, Model, NewtonEuler};
use nalgebra::{DMatrix, DVector};

use crate::simulate_support::*;

/// The six joints of the arm.
const JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

#[test]
fn the_geared_model_carries_the_shipped_arm_unchanged() {
    let arm = Model::from_file(format!("{ROOT}/models/ur5.toml")).unwrap();
    let geared = Model::from_file(format!("{ROOT}/scenarios/models/ur5_geared.toml")).unwrap();
    assert_eq!(arm.base, geared.base);
    // the links first, as in the shipped model, then one rotor per joint
    let (links, rotors) = geared.bodies.split_at(arm.bodies.len());
    assert_eq!(
        links,
        &arm.bodies[..],
        "the links differ from models/ur5.toml"
    );
    assert_eq!(rotors.len(), 6);
    assert_eq!(arm.coordinates(), JOINTS);
    for (rotor, joint) in rotors.iter().zip(JOINTS) {
        let load = arm
            .bodies
            .iter()
            .find(|b| b.coordinate.as_deref() == Some(joint))
            .unwrap();
        assert_eq!(rotor.coordinate.as_deref(), Some(&*format!("{joint}_m")));
        assert_eq!(
            (rotor.parent, &rotor.origin, rotor.rotation, rotor.axis),
            (load.parent, &load.origin, load.rotation, load.axis),
            "{joint}: the rotor sits on the link's housing at its joint"
        );
    }
    assert_eq!((geared.motors.len(), geared.gears.len()), (6, 6));
}

#[test]
fn the_pick_scenario_tracks_its_ramps_within_the_motor_limits() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, s) = run_ok(
        dir.path(),
        &format!("{ROOT}/scenarios/ur5_pick.toml"),
        &["--summary", "run.json"],
    );
    assert_eq!(s["completed"], true);
    let t = csv.col("t");
    assert!((t[t.len() - 1] - 1.5).abs() < 1e-9);
    for joint in JOINTS {
        let (q, r) = (csv.col(joint), csv.col(&format!("ref_{joint}")));
        let error = |k: usize| (q[k] - r[k]).abs().to_degrees();
        // the moving ramps (0.1 s to 0.9 s): a lag of under 2 degrees (the back-EMF against
        // a proportional loop, the integral catching up)
        let worst = (0..t.len()).map(error).fold(0.0, f64::max);
        assert!(worst < 2.0, "{joint}: tracking error up to {worst} deg");
        // held from 0.9 s: within a degree from 1.1 s on, and settling
        let after: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= 1.1).collect();
        let held = after.iter().map(|&k| error(k)).fold(0.0, f64::max);
        assert!(
            held < 1.0,
            "{joint}: {held} deg off the held pose after 1.1 s"
        );
        let last = error(t.len() - 1);
        assert!(
            last < 0.8 * error(after[0]) + 1e-3,
            "{joint}: not settling ({} deg at 1.1 s, {last} deg at the end)",
            error(after[0])
        );
        let rate = csv.col(&format!("{joint}_dot"));
        assert!(
            rate[rate.len() - 1].abs() < 0.02,
            "{joint}: still moving at {} rad/s at the end",
            rate[rate.len() - 1]
        );
        // the motor currents stay inside the limiters (20 A shoulder/elbow, 10 A wrist)
        let current = csv.col(&format!("i_M_{joint}"));
        let limit = if joint.starts_with("wrist") {
            10.0
        } else {
            20.0
        };
        assert!(current.iter().all(|i| i.abs() <= limit + 1e-9), "{joint}");
    }
    // at rest in the held pose the gears carry gravity: each shaft torque T_E (on the link's
    // coordinate) balances f of the link's coordinate at the final angles and q̇ = 0
    // (Newton-Euler of the scenario's model: the links and the rotors they carry),
    // J q̈ = f + T_E = 0, to 2 % of the largest
    let last = t.len() - 1;
    let geared = Model::from_file(format!("{ROOT}/scenarios/models/ur5_geared.toml")).unwrap();
    let q: Vec<f64> = (geared.coordinates().iter())
        .map(|c| csv.col(c)[last])
        .collect();
    let mut ne = NewtonEuler::new(geared.mechanism(&geared.default_values()).unwrap());
    let (mut j, mut f) = (DMatrix::zeros(12, 12), DVector::zeros(12));
    ne.mass_matrix_and_bias(&q, &[0.0; 12], &BaseMotion::default(), &mut j, &mut f);
    let shaft: Vec<f64> = JOINTS
        .iter()
        .map(|j| csv.col(&format!("T_E_G_{j}"))[last])
        .collect();
    let scale = f.amax();
    assert!(scale > 10.0, "gravity loads the arm: max |f| = {scale} N m");
    for k in 0..6 {
        assert!(
            (shaft[k] + f[k]).abs() <= 0.02 * scale,
            "{}: shaft torque {} N m against gravity's f = {} N m",
            JOINTS[k],
            shaft[k],
            f[k]
        );
    }
}
