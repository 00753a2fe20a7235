//! Joint rotations, prismatic and fixed joints in the runtime (docs/model-format.md, "Joints"):
//! Newton-Euler against closed forms and against the same mechanism written without fixed
//! joints (load points included); its complex-step derivatives against central differences on
//! such a tree. The deriver's IR is held to Newton-Euler on random trees with these joints in
//! `tests/eomgen/random_trees.rs`, both to Pinocchio in `python/tests/test_pinocchio.py`.

use eomgen_runtime::newton_euler::{BodyPose, forward_kinematics, welded_frame_pose};
use eomgen_runtime::newton_euler_derivatives::NewtonEulerDerivatives;
use eomgen_runtime::verify::{self, BackendError};
use eomgen_runtime::{BaseMotion, Dynamics, Model, NewtonEuler};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// A Newton-Euler backend factory for `model` (parameters → backend).
fn newton_euler_factory(
    model: &Model,
) -> impl FnMut(&[f64]) -> Result<Box<dyn Dynamics>, BackendError> + '_ {
    move |values: &[f64]| {
        let mechanism = model.mechanism(values)?;
        Ok(Box::new(NewtonEuler::new(mechanism)) as Box<dyn Dynamics>)
    }
}

fn model(text: &str) -> Model {
    Model::from_toml_str(text, "test.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn newton_euler(text: &str) -> NewtonEuler {
    let m = model(text);
    NewtonEuler::new(m.mechanism(&m.default_values()).unwrap())
}

fn evaluate(
    ne: &mut NewtonEuler,
    q: &[f64],
    qd: &[f64],
    base: &BaseMotion,
) -> (DMatrix<f64>, DVector<f64>) {
    let n = q.len();
    let (mut j, mut f) = (DMatrix::zeros(n, n), DVector::zeros(n));
    ne.mass_matrix_and_bias(q, qd, base, &mut j, &mut f);
    (j, f)
}

/// A model file of `tests/models/`.
fn shared(name: &str) -> String {
    let path = format!("{}/../tests/models/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn a_slider_on_an_incline_feels_gravity_along_it() {
    // the joint frame pitched by 0.3 about y: a positive slide goes down the incline
    let mut ne = newton_euler(&shared("slider_incline.toml"));
    let mut base = BaseMotion::default();
    for up in [0.0, 1.7] {
        base.acceleration = [0.0, 0.0, up];
        for (s, sd) in [(0.0, 0.0), (0.4, -2.0)] {
            let (j, f) = evaluate(&mut ne, &[s], &[sd], &base);
            assert!((j[(0, 0)] - 2.0).abs() <= 1e-15);
            let expected = 2.0 * (9.81 + up) * 0.3f64.sin();
            assert!(
                (f[0] - expected).abs() <= 1e-14 * expected,
                "{} vs {expected}",
                f[0]
            );
        }
    }
    let m = model(&shared("slider_incline.toml"));
    assert_eq!(m.dof(), 1);
    assert_eq!(m.coordinates(), ["s"]);
}

/// `tests/models/welded_tool.toml` (a massive tool welded between two arms, yawed by `a` = 0.7,
/// the lower arm's joint frame yawed by `b` = −0.4), and the same mechanism written without the
/// fixed joints: the tool merged into the upper arm by hand, the lower arm and the load point
/// re-hung with the composed transforms.
fn welded_and_merged() -> (String, String) {
    let (a, b) = (0.7, -0.4);
    let welded = shared("welded_tool.toml");
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), a).into_inner();
    let o = Vector3::new(0.0, 0.3, 0.0);
    let (m1, c1) = (1.0, Vector3::new(0.0, 0.1, 0.0));
    let i1 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.012, 0.014));
    let (m2, c2) = (0.5, o + r * Vector3::new(0.02, 0.0, 0.03));
    let i2 =
        r * Matrix3::new(0.002, 0.0001, 0.0, 0.0001, 0.003, 0.0, 0.0, 0.0, 0.004) * r.transpose();
    let m = m1 + m2;
    let c = (c1 * m1 + c2 * m2) / m;
    let shift = |mk: f64, ck: Vector3<f64>| {
        let d = ck - c;
        (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mk
    };
    let i = i1 + shift(m1, c1) + i2 + shift(m2, c2);
    let origin = o + r * Vector3::new(0.05, 0.0, 0.1);
    let tip = o + r * Vector3::new(0.01, 0.02, 0.03);
    let merged = format!(
        r#"
name = "merged"
[base]
gravity = 9.81
[[bodies]]
name = "upper"
parent = "base"
mass = {m:?}
com = [{:?}, {:?}, {:?}]
inertia = {{ xx = {:?}, yy = {:?}, zz = {:?}, xy = {:?}, xz = {:?}, yz = {:?} }}
joint = {{ coordinate = "q1", axis = "x" }}
[[bodies]]
name = "lower"
parent = "upper"
mass = 0.8
com = [0.0, 0.0, -0.2]
inertia = {{ xx = 0.011, yy = 0.009, zz = 0.004 }}
joint = {{ coordinate = "q2", axis = "y", origin = [{:?}, {:?}, {:?}], rotation = {{ quaternion = [{:?}, 0, 0, {:?}] }} }}
[[load_points]]
name = "tip"
body = "upper"
position = [{:?}, {:?}, {:?}]
"#,
        c.x,
        c.y,
        c.z,
        i[(0, 0)],
        i[(1, 1)],
        i[(2, 2)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 2)],
        origin.x,
        origin.y,
        origin.z,
        ((a + b) / 2.0).cos(),
        ((a + b) / 2.0).sin(),
        tip.x,
        tip.y,
        tip.z,
    );
    (welded, merged)
}

#[test]
fn a_fixed_joint_is_its_body_merged_into_the_parent() {
    let (welded, merged) = welded_and_merged();
    let (w, m) = (model(&welded), model(&merged));
    assert_eq!(w.dof(), 2);
    assert_eq!(w.coordinates(), ["q1", "q2"]);
    assert_eq!(w.bodies.len(), 4);
    let mut reference = newton_euler_factory(&m);
    let mut candidate = newton_euler_factory(&w);
    let c = verify::compare_backends_at_defaults(
        &w,
        ("welded", "merged"),
        &mut candidate,
        &mut reference,
        200,
        verify::DEFAULT_SEED,
    )
    .unwrap();
    assert!(c.max_rel() <= 1e-13, "{c}\n{}", c.worst_case_report());
    // the load point on the massless fixed frame is the merged model's point on the upper arm
    let (mut a, mut b) = (newton_euler(&welded), newton_euler(&merged));
    let base = BaseMotion {
        angles: [0.3, -0.2, 0.9],
        ..BaseMotion::default()
    };
    let load = [1.0, -2.0, 0.5, 0.3, 0.2, -0.1];
    for q in [[0.0, 0.0], [0.4, -1.3], [2.0, 0.7]] {
        let (mut qa, mut qb) = ([0.0; 2], [0.0; 2]);
        a.load_generalized_force(&q, &base, &load, &mut qa);
        b.load_generalized_force(&q, &base, &load, &mut qb);
        for k in 0..2 {
            assert!((qa[k] - qb[k]).abs() <= 1e-13, "{qa:?} vs {qb:?}");
        }
    }
}

/// A tree with every kind of joint and rotated frames, for the derivative check.
const MIXED: &str = r#"
name = "mixed"
[base]
gravity = 9.81
[[bodies]]
name = "a"
parent = "base"
mass = 1.2
com = [0.05, 0.02, 0.1]
inertia = { xx = 0.02, yy = 0.03, zz = 0.025, xy = 0.001 }
joint = { coordinate = "q1", axis = "z", rotation = { rpy = [0.2, -0.3, 0.4] } }
[[bodies]]
name = "b"
parent = "a"
mass = 0.7
com = [0.0, 0.05, -0.02]
inertia = { xx = 0.01, yy = 0.012, zz = 0.011 }
joint = { type = "prismatic", coordinate = "s", axis = [1, 1, 0], origin = [0.1, 0.0, 0.2], rotation = { quaternion = [0.9, 0.1, -0.3, 0.2] } }
[[bodies]]
name = "c"
parent = "b"
mass = 0.3
com = [0.01, 0.0, 0.03]
inertia = { xx = 0.002, yy = 0.002, zz = 0.003 }
joint = { type = "fixed", origin = [0.0, 0.1, 0.0], rotation = { rpy = [1.0, 0.0, 0.5] } }
[[bodies]]
name = "d"
parent = "c"
mass = 0.4
com = [0.0, 0.0, 0.1]
inertia = { xx = 0.004, yy = 0.005, zz = 0.003 }
joint = { coordinate = "q3", axis = "x", origin = [0.02, 0.03, 0.05] }
"#;

#[test]
fn the_complex_step_derivatives_hold_on_prismatic_fixed_and_rotated_joints() {
    let m = model(MIXED);
    let mechanism = m.mechanism(&m.default_values()).unwrap();
    assert_eq!(mechanism.bodies.len(), 3);
    let mut derivatives = NewtonEulerDerivatives::new(mechanism.clone());
    let mut ne = NewtonEuler::new(mechanism);
    let (q, qd) = ([0.4, -0.2, 1.1], [0.7, -1.3, 0.5]);
    let base = BaseMotion {
        angles: [0.1, 0.2, -0.3],
        rates: [0.3, -0.1, 0.2],
        accelerations: [0.5, 0.2, -0.4],
        velocity: [0.1, 0.0, -0.2],
        acceleration: [0.3, -0.5, 1.0],
    };
    let jac = derivatives.bias_jacobian(&q, &qd, &base);
    let h = 1e-6;
    for k in 0..3 {
        for (which, exact) in [("q", &jac.q), ("qd", &jac.qd)] {
            let (mut plus, mut minus) = ((q, qd), (q, qd));
            if which == "q" {
                plus.0[k] += h;
                minus.0[k] -= h;
            } else {
                plus.1[k] += h;
                minus.1[k] -= h;
            }
            let (_, fp) = evaluate(&mut ne, &plus.0, &plus.1, &base);
            let (_, fm) = evaluate(&mut ne, &minus.0, &minus.1, &base);
            for i in 0..3 {
                let central = (fp[i] - fm[i]) / (2.0 * h);
                let err = (exact[(i, k)] - central).abs();
                assert!(
                    err <= 1e-7 * (1.0 + central.abs()),
                    "d f{i}/d {which}{k}: {} vs {central}",
                    exact[(i, k)]
                );
            }
        }
    }
}

#[test]
fn the_frames_of_welded_bodies_follow_their_moving_body() {
    // tests/models/welded_tool.toml: the tool at [0, 0.3, 0] of the upper arm, yawed by 0.7; the
    // massless frame on it; the lower arm's joint point [0.05, 0, 0.1] in the tool's frame
    let m = model(&shared("welded_tool.toml"));
    let mechanism = m.mechanism(&m.default_values()).unwrap();
    let names: Vec<&str> = mechanism.frames.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["tool", "frame"]);
    let (q, angles) = ([0.6, -0.9], [0.2, -0.1, 0.4]);
    let mut poses = vec![BodyPose::default(); 2];
    forward_kinematics(&mechanism, &q, &angles, &mut poses);
    let tool = welded_frame_pose(&mechanism, &mechanism.frames[0], &angles, &poses);
    let upper = poses[0];
    let expected = upper.position + upper.orientation * Vector3::new(0.0, 0.3, 0.0);
    assert!((tool.position - expected).norm() <= 1e-15);
    let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7).into_inner();
    assert!((tool.orientation - upper.orientation * yaw).abs().max() <= 1e-15);
    // the lower arm's joint point, seen from the tool frame, is its origin in the file
    let seen = tool.orientation.transpose() * (poses[1].position - tool.position);
    assert!(
        (seen - Vector3::new(0.05, 0.0, 0.1)).norm() <= 1e-15,
        "{seen}"
    );
}
