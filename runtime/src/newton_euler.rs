//! Recursive Newton-Euler inverse dynamics `τ(q, q̇, q̈)` of a tree on a moving base, and the mass
//! matrix, bias, energies and forward kinematics built from it.
//!
//! This is the appendix of the flexible-manipulator paper, (1.1)-(1.28), with every segment a
//! rigid body on one revolute joint, generalized from a chain to a tree (each body has a parent
//! index; bodies are listed parents first) and started from the thesis's moving base: the base
//! angular velocity of (2.13) (for any `base.sequence`) and its time derivative, and the
//! acceleration of point a with gravity entering as the acceleration `a_a + g ẑ_G`, all in
//! frame-0 components.
//!
//! Frames (docs/conventions.md): a child turns by θ about the joint axis `e`, fixed in parent
//! and child alike, so `ᶜʰⁱˡᵈT^parent = R_e(θ)ᵀ` ((2.7)-(2.10)); the body frame's origin is the
//! joint point `o` (parent-frame components; for children of the base measured from point a); the
//! centre of mass `c` and the inertia `I` about it are in the body frame. A joint with a fixed
//! rotation `R0` has `ᶜʰⁱˡᵈT^parent = (R0 R_e(θ))ᵀ`; a prismatic joint slides the body by d along
//! `e` without turning it: `ᶜʰⁱˡᵈT^parent = R0ᵀ`, origin `o + R0 e d`, its force `τ = e · F`
//! and the sliding's Coriolis term `2 ω × e ḋ` ([`joint_transform`]). Fixed joints are merged away
//! by [`crate::Model::mechanism`]: the recursion sees one body per coordinate.
//!
//! `J` is computed as the paper's first method (section 4.1): column k is `τ(q, 0, e_k)` with
//! velocities, gravity and base motion off. `f = −τ(q, q̇, 0)` with everything on.
//!
//! Symbols of the recursion (body i, parent p, frame-i components):
//!
//! | code | paper | meaning |
//! | --- | --- | --- |
//! | `rot[i]` | `rot_i` | `ⁱT^p = R_e(θ_i)ᵀ` |
//! | `w[i]` | `w_i` | angular velocity of body i |
//! | `wd[i]` | `ẇ_i` | angular acceleration of body i |
//! | `a[i]` | `v̇_loc,i` | linear acceleration of the body origin (gravity included) |
//! | `acg` | `v̇_cg,i` | linear acceleration of the centre of mass |
//! | `force[i]` | `F_tot,i` | force of the parent on body i |
//! | `moment[i]` | `M_tot,i` | moment of the parent on body i, about its origin |
//!
//! Architecture invariant: this module shares no code with the Python deriver; it is the
//! independent check of the generated code.

use nalgebra::{Complex, ComplexField, DMatrix, DVector, Matrix3, Vector3};

use crate::dynamics::{BaseMotion, Dynamics, Energies};
use crate::model::{JointType, Mechanism, RigidBody};

/// The numbers the recursion runs on: `f64`, and `Complex<f64>` for the complex-step
/// derivatives of `runtime/src/newton_euler_derivatives.rs` (the recursion uses only `+`, `×`,
/// `sin` and `cos`, all analytic, so a complex step gives exact first derivatives).
pub trait NewtonEulerScalar: ComplexField<RealField = f64> + Copy {}

impl NewtonEulerScalar for f64 {}

impl NewtonEulerScalar for Complex<f64> {}

fn lift<T: NewtonEulerScalar>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(T::from_real)
}

/// Active rotation by `angle` about the unit vector `axis` (Rodrigues):
/// `R = cos θ I + sin θ [e]× + (1 − cos θ) e eᵀ`. Its transpose is the passive matrix of
/// (2.7)-(2.10).
pub fn axis_rotation<T: NewtonEulerScalar>(axis: &Vector3<f64>, angle: T) -> Matrix3<T> {
    let (s, c) = angle.sin_cos();
    let e = axis;
    let cross = Matrix3::new(0.0, -e.z, e.y, e.z, 0.0, -e.x, -e.y, e.x, 0.0).map(T::from_real);
    let outer = (e * e.transpose()).map(T::from_real);
    Matrix3::identity() * c + cross * s + outer * (T::one() - c)
}

/// Body `body`'s joint at coordinate value `x`: `ⁱT^p` (parent-frame components to body-frame
/// components) and the body-frame origin in parent-frame components. Revolute:
/// `ⁱT^p = (R0 R_e(θ))ᵀ` and the joint point `o`; prismatic: `ⁱT^p = R0ᵀ` and `o + R0 e d`
/// (`R0` the joint's fixed rotation, identity when the file gives none).
pub fn joint_transform<T: NewtonEulerScalar>(body: &RigidBody, x: T) -> (Matrix3<T>, Vector3<T>) {
    let o: Vector3<T> = lift(&body.origin);
    match (body.joint, body.rotation) {
        (JointType::Prismatic, r0) => {
            let r0 = r0.unwrap_or_else(Matrix3::identity);
            let slide: Vector3<T> = lift(&(r0 * body.axis));
            (r0.transpose().map(T::from_real), o + slide * x)
        }
        (_, None) => (axis_rotation(&body.axis, x).transpose(), o),
        (_, Some(r0)) => {
            let rot = axis_rotation(&body.axis, x).transpose() * r0.transpose().map(T::from_real);
            (rot, o)
        }
    }
}

fn unit(k: usize) -> Vector3<f64> {
    let mut e = Vector3::zeros();
    e[k] = 1.0;
    e
}

/// Orientation of the base `ᴳT⁰ = R_{s1}(a1) R_{s2}(a2) R_{s3}(a3)`, (2.11), for the axis sequence
/// `sequence` (0 = x, 1 = y, 2 = z).
#[doc(alias = "G_T_0")]
pub fn base_orientation<T: NewtonEulerScalar>(
    sequence: &[usize; 3],
    angles: &[T; 3],
) -> Matrix3<T> {
    axis_rotation(&unit(sequence[0]), angles[0])
        * axis_rotation(&unit(sequence[1]), angles[1])
        * axis_rotation(&unit(sequence[2]), angles[2])
}

/// The motion of frame 0 that the recursion starts from, all in frame-0 components.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootMotion<T: NewtonEulerScalar = f64> {
    /// `⁰ω₀`, base angular velocity, (2.13) generalized to the model's sequence.
    pub angular_velocity: Vector3<T>,
    /// `⁰ω̇₀`, its time derivative (the derivative of the frame-0 components, which equals the
    /// frame-0 components of the inertial angular acceleration).
    pub angular_acceleration: Vector3<T>,
    /// `ᴳT⁰ᵀ (a_a + g ẑ_G)`: acceleration of point a with gravity entered as an upward
    /// acceleration of the base.
    pub linear_acceleration: Vector3<T>,
}

impl RootMotion<f64> {
    /// Base at rest and no gravity: the state in which the mass matrix is computed.
    pub const AT_REST: RootMotion = RootMotion {
        angular_velocity: Vector3::new(0.0, 0.0, 0.0),
        angular_acceleration: Vector3::new(0.0, 0.0, 0.0),
        linear_acceleration: Vector3::new(0.0, 0.0, 0.0),
    };

    /// The root motion for prescribed base inputs and the mechanism's gravity.
    ///
    /// The three base rotations are treated as a chain of three joints about `e_{s1}, e_{s2},
    /// e_{s3}` and run through (1.1) and (1.7), which gives (2.13) and its derivative:
    /// `ω = R_{s3}ᵀ (R_{s2}ᵀ e_{s1} ȧ1 + e_{s2} ȧ2) + e_{s3} ȧ3`.
    pub fn from_base(mechanism: &Mechanism, base: &BaseMotion) -> RootMotion {
        RootMotion::from_base_inputs(mechanism, &base.to_array())
    }
}

impl<T: NewtonEulerScalar> RootMotion<T> {
    /// [`RootMotion::from_base`] from the 15 base inputs in the order of
    /// [`BaseMotion::to_array`], in any [`NewtonEulerScalar`] (the complex step differentiates
    /// through it).
    pub fn from_base_inputs(mechanism: &Mechanism, base: &[T; 15]) -> RootMotion<T> {
        let s = &mechanism.base_sequence;
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        for k in 0..3 {
            let e: Vector3<T> = lift(&unit(s[k]));
            let rot = axis_rotation(&unit(s[k]), base[k]).transpose();
            let w_in = rot * w;
            let rate = e * base[3 + k];
            wd = rot * wd + w_in.cross(&rate) + e * base[6 + k]; // (1.7)
            w = w_in + rate; // (1.1)
        }
        let g_t_0 = base_orientation(s, &[base[0], base[1], base[2]]);
        let up = Vector3::new(T::zero(), T::zero(), T::from_real(mechanism.gravity));
        let a_g = Vector3::new(base[12], base[13], base[14]) + up;
        RootMotion {
            angular_velocity: w,
            angular_acceleration: wd,
            linear_acceleration: g_t_0.transpose() * a_g,
        }
    }
}

/// Per-evaluation scratch of the recursion, one entry per body; allocated once by
/// [`Workspace::new`], never resized by the algorithms.
#[derive(Clone, Debug)]
pub struct Workspace<T: NewtonEulerScalar = f64> {
    /// `ⁱT^p = R_e(θ_i)ᵀ`, (2.7)-(2.10), (3.1) of the paper.
    rot: Vec<Matrix3<T>>,
    /// `w_i`, (1.1).
    w: Vec<Vector3<T>>,
    /// `ẇ_i`, (1.7).
    wd: Vec<Vector3<T>>,
    /// `v̇_loc,i`, acceleration of the body origin, (1.13).
    a: Vec<Vector3<T>>,
    /// Velocity of the body origin (for the kinetic energy).
    v: Vec<Vector3<T>>,
    /// The body origin in parent-frame components ([`joint_transform`]; moves if prismatic).
    origin: Vec<Vector3<T>>,
    /// `F_tot,i`, (1.18)-(1.19).
    force: Vec<Vector3<T>>,
    /// `M_tot,i` about the body origin, (1.20)-(1.21).
    moment: Vec<Vector3<T>>,
    /// Unit acceleration vector for the columns of `J`.
    qdd: Vec<T>,
    /// `τ` of one column of `J`.
    tau: Vec<T>,
    /// Zero velocities for the columns of `J`.
    zeros: Vec<T>,
}

impl<T: NewtonEulerScalar> Workspace<T> {
    /// Scratch for `mechanism` (allocates; do it once).
    pub fn new(mechanism: &Mechanism) -> Workspace<T> {
        let n = mechanism.bodies.len();
        let v3 = vec![Vector3::zeros(); n];
        Workspace {
            rot: vec![Matrix3::identity(); n],
            w: v3.clone(),
            wd: v3.clone(),
            a: v3.clone(),
            v: v3.clone(),
            origin: v3.clone(),
            force: v3.clone(),
            moment: v3,
            qdd: vec![T::zero(); n],
            tau: vec![T::zero(); n],
            zeros: vec![T::zero(); n],
        }
    }
}

/// Recursive Newton-Euler inverse dynamics: the joint torques `τ` that give accelerations `q̈` at
/// `(q, q̇)` with the base moving as `root` (gravity included there), appendix (1.1)-(1.28).
///
/// Writes `tau` (n). No heap allocation. Runs on any [`NewtonEulerScalar`]: `f64`, or
/// `Complex<f64>` for the complex-step derivatives.
#[doc(alias = "DINE")]
pub fn inverse_dynamics<T: NewtonEulerScalar>(
    mechanism: &Mechanism,
    ws: &mut Workspace<T>,
    q: &[T],
    qd: &[T],
    qdd: &[T],
    root: &RootMotion<T>,
    tau: &mut [T],
) {
    let bodies = &mechanism.bodies;
    let n = bodies.len();
    assert!(
        q.len() == n && qd.len() == n && qdd.len() == n && tau.len() == n,
        "one entry per coordinate"
    );
    assert!(ws.w.len() == n, "workspace built for another mechanism");

    // Forward pass, base to leaves: velocities and accelerations.
    for i in 0..n {
        let body = &bodies[i];
        let e: Vector3<T> = lift(&body.axis);
        let (rot, o) = joint_transform(body, q[i]);
        let (w_p, wd_p, a_p) = match body.parent {
            None => (
                root.angular_velocity,
                root.angular_acceleration,
                root.linear_acceleration,
            ),
            Some(p) => (ws.w[p], ws.wd[p], ws.a[p]),
        };
        let w_in = rot * w_p;
        let qd_i = e * qd[i]; // (1.2)
        let qdd_i = e * qdd[i]; // (1.10)
        let a_o = rot * (a_p + wd_p.cross(&o) + w_p.cross(&w_p.cross(&o))); // (1.13)
        if body.joint == JointType::Prismatic {
            // the body slides along e: no relative turn, the sliding's Coriolis and acceleration
            ws.w[i] = w_in;
            ws.wd[i] = rot * wd_p;
            ws.a[i] = a_o + w_in.cross(&qd_i) * T::from_real(2.0) + qdd_i;
        } else {
            ws.w[i] = w_in + qd_i; // (1.1)
            ws.wd[i] = rot * wd_p + w_in.cross(&qd_i) + qdd_i; // (1.7)
            ws.a[i] = a_o;
        }
        ws.rot[i] = rot;
        ws.origin[i] = o;

        // Forces and moments at the centre of mass.
        let (w, wd, c) = (ws.w[i], ws.wd[i], lift::<T>(&body.com));
        let inertia = body.inertia.map(T::from_real);
        let acg = ws.a[i] + wd.cross(&c) + w.cross(&w.cross(&c)); // (1.15)
        let f_loc = acg * T::from_real(body.mass); // (1.16)
        let m_loc = inertia * wd + w.cross(&(inertia * w)); // (1.17)
        // Start the backward-pass sums with the body's own terms of (1.18) and (1.20).
        ws.force[i] = f_loc;
        ws.moment[i] = c.cross(&f_loc) + m_loc;
    }

    backward_pass(mechanism, ws, tau);
}

/// The backward pass of the recursion, leaves to base, (1.18)-(1.22): `ws.force[i]`,
/// `ws.moment[i]` hold body i's own terms (and any external load, negated); each body's totals
/// are complete once all its children (listed after it) have been added; then they pass to the
/// parent. Writes `tau`.
fn backward_pass<T: NewtonEulerScalar>(
    mechanism: &Mechanism,
    ws: &mut Workspace<T>,
    tau: &mut [T],
) {
    let bodies = &mechanism.bodies;
    for i in (0..bodies.len()).rev() {
        let body = &bodies[i];
        let along = match body.joint {
            JointType::Prismatic => &ws.force[i],
            _ => &ws.moment[i],
        };
        tau[i] = lift::<T>(&body.axis).dot(along); // (1.22)
        if let Some(p) = body.parent {
            let f_in_p = ws.rot[i].transpose() * ws.force[i];
            let m_in_p = ws.rot[i].transpose() * ws.moment[i];
            ws.force[p] += f_in_p; // (1.18)
            ws.moment[p] += m_in_p + ws.origin[i].cross(&f_in_p); // (1.20)
        }
    }
}

/// Generalized force of external loads at the load points, `Q` (n, N m), by the recursion of
/// the appendix started at the terminal frames: with `q̇ = q̈ = 0`, the base at rest and no
/// gravity every body's own terms vanish, and a force `F` and moment `M` applied to the body at
/// point `r` enter as the body's totals `F_tot = −F`, `M_tot = −(M + r × F)` (the force and moment
/// the body passes on to what it carries, (1.18), (1.20), with the environment as the next
/// segment); the backward pass (1.18)-(1.22) then gives the joint torques `τ` that balance the
/// loads, and `Q = −τ` (the load's share of `f`). `load` holds `F_x F_y F_z M_x M_y M_z` per load
/// point (`mechanism.load_points` order), G components, turned into each body's frame with the
/// base angles' `ᴳT⁰` (2.11) and the joint rotations. No heap allocation.
#[doc(alias = "T_GC")]
pub fn load_generalized_force(
    mechanism: &Mechanism,
    ws: &mut Workspace,
    q: &[f64],
    base_angles: &[f64; 3],
    load: &[f64],
    out: &mut [f64],
) {
    let bodies = &mechanism.bodies;
    let n = bodies.len();
    assert!(
        q.len() == n && out.len() == n && load.len() == 6 * mechanism.load_points.len(),
        "one entry per coordinate, six per load point"
    );
    // ᴳTⁱᵀ of every body in `ws.rot` (G components to body-frame components)
    let g_t_0 = base_orientation(&mechanism.base_sequence, base_angles);
    for i in 0..n {
        let (rot, _) = joint_transform(&bodies[i], q[i]);
        ws.rot[i] = match bodies[i].parent {
            None => rot * g_t_0.transpose(),
            Some(p) => rot * ws.rot[p],
        };
        ws.force[i] = Vector3::zeros();
        ws.moment[i] = Vector3::zeros();
    }
    for (k, point) in mechanism.load_points.iter().enumerate() {
        let to_body = ws.rot[point.body];
        let f = to_body * Vector3::new(load[6 * k], load[6 * k + 1], load[6 * k + 2]);
        let m = to_body * Vector3::new(load[6 * k + 3], load[6 * k + 4], load[6 * k + 5]);
        ws.force[point.body] -= f;
        ws.moment[point.body] -= m + point.position.cross(&f);
    }
    // the backward pass needs the joint rotations `ⁱT^p` themselves
    for i in 0..n {
        (ws.rot[i], ws.origin[i]) = joint_transform(&bodies[i], q[i]);
    }
    backward_pass(mechanism, ws, out);
    out.iter_mut().for_each(|x| *x = -*x);
}

/// Mass matrix `J(q)`, (2.54), by columns: `J e_k = τ(q, 0, e_k)` with gravity and base motion
/// off (section 4.1, first method). No heap allocation.
#[doc(alias = "J")]
pub fn mass_matrix(mechanism: &Mechanism, ws: &mut Workspace, q: &[f64], out: &mut DMatrix<f64>) {
    let n = mechanism.bodies.len();
    assert!(
        out.nrows() == n && out.ncols() == n,
        "mass matrix must be n x n"
    );
    let mut qdd = std::mem::take(&mut ws.qdd);
    let mut tau = std::mem::take(&mut ws.tau);
    let zeros = std::mem::take(&mut ws.zeros);
    for k in 0..n {
        qdd.iter_mut().for_each(|x| *x = 0.0);
        qdd[k] = 1.0;
        inverse_dynamics(
            mechanism,
            ws,
            q,
            &zeros,
            &qdd,
            &RootMotion::AT_REST,
            &mut tau,
        );
        for i in 0..n {
            out[(i, k)] = tau[i];
        }
    }
    ws.qdd = qdd;
    ws.tau = tau;
    ws.zeros = zeros;
}

/// Bias `f = −τ(q, q̇, q̈ = 0)` with gravity and base motion on, (2.54), (4.1)-(4.4). No heap
/// allocation.
#[doc(alias = "f")]
pub fn bias(
    mechanism: &Mechanism,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    base: &BaseMotion,
    out: &mut DVector<f64>,
) {
    let n = mechanism.bodies.len();
    assert!(out.len() == n, "bias must have n entries");
    let root = RootMotion::from_base(mechanism, base);
    let zeros = std::mem::take(&mut ws.zeros);
    inverse_dynamics(mechanism, ws, q, qd, &zeros, &root, out.as_mut_slice());
    ws.zeros = zeros;
    out.neg_mut();
}

/// Position and orientation of one body frame (in any [`NewtonEulerScalar`]: the complex step
/// differentiates the end frames, `runtime/src/manipulator/end_frames.rs`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPose<T: NewtonEulerScalar = f64> {
    /// Origin of the body frame (its joint point) relative to point a, G components, m.
    pub position: Vector3<T>,
    /// `ᴳTⁱ`: maps body-frame components to G components.
    pub orientation: Matrix3<T>,
}

impl<T: NewtonEulerScalar> Default for BodyPose<T> {
    fn default() -> Self {
        BodyPose {
            position: Vector3::zeros(),
            orientation: Matrix3::identity(),
        }
    }
}

/// Forward kinematics: every body frame's pose at `q` and base angles (`ᴳT⁰` of (2.11)),
/// `ᴳTⁱ = ᴳT^p R_e(θ_i)` and `p_i = p_p + ᴳT^p o_i`. Writes `poses` (one per body). No heap
/// allocation. Runs on any [`NewtonEulerScalar`].
pub fn forward_kinematics<T: NewtonEulerScalar>(
    mechanism: &Mechanism,
    q: &[T],
    base_angles: &[T; 3],
    poses: &mut [BodyPose<T>],
) {
    let n = mechanism.bodies.len();
    assert!(q.len() == n && poses.len() == n, "one entry per body");
    let g_t_0 = base_orientation(&mechanism.base_sequence, base_angles);
    for (i, body) in mechanism.bodies.iter().enumerate() {
        let (p_p, t_p) = match body.parent {
            None => (Vector3::zeros(), g_t_0),
            Some(p) => (poses[p].position, poses[p].orientation),
        };
        let (rot, origin) = joint_transform(body, q[i]);
        poses[i] = BodyPose {
            position: p_p + t_p * origin,
            orientation: t_p * rot.transpose(),
        };
    }
}

/// The pose of a welded frame ([`crate::model::WeldedFrame`], a body on a fixed joint) from the
/// poses of [`forward_kinematics`] at the same `q` and base angles.
pub fn welded_frame_pose(
    mechanism: &Mechanism,
    frame: &crate::model::WeldedFrame,
    base_angles: &[f64; 3],
    poses: &[BodyPose],
) -> BodyPose {
    let on = match frame.body {
        Some(b) => poses[b],
        None => BodyPose {
            position: Vector3::zeros(),
            orientation: base_orientation(&mechanism.base_sequence, base_angles),
        },
    };
    BodyPose {
        position: on.position + on.orientation * frame.origin,
        orientation: on.orientation * frame.rotation,
    }
}

/// Kinetic and potential energy at `(q, q̇)` and base motion.
///
/// `K = Σ ½ m |v_c|² + ½ ωᵀ I ω` with the full base motion (inertial velocities, (2.14)-(2.32)).
/// `U = Σ m g ẑ_G · ᴳT⁰ (r_i − o_root(i))`: heights measured from the origin of the joint by which
/// body i's branch hangs on the base (docs/model-format.md, "Potential energy"; (2.46)-(2.49)).
/// No heap allocation.
pub fn energies(
    mechanism: &Mechanism,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    base: &BaseMotion,
) -> Energies {
    let bodies = &mechanism.bodies;
    let n = bodies.len();
    assert!(q.len() == n && qd.len() == n, "one entry per coordinate");
    let root = RootMotion::from_base(mechanism, base);
    let g_t_0 = base_orientation(&mechanism.base_sequence, &base.angles);
    let v_a = g_t_0.transpose() * Vector3::from(base.velocity); // (2.18), frame 0
    // Reuse `a` for the position of the body origin relative to its root joint's origin (frame
    // i components), and `rot` for `⁰Tⁱ`.
    let (mut kinetic, mut potential) = (0.0, 0.0);
    for i in 0..n {
        let body = &bodies[i];
        let (rot, o) = joint_transform(body, q[i]);
        let (w_p, v_p, r_p, t_p) = match body.parent {
            // the root joint's origin is the reference point of the heights
            None => (
                root.angular_velocity,
                v_a,
                -body.origin,
                Matrix3::identity(),
            ),
            Some(p) => (ws.w[p], ws.v[p], ws.a[p], ws.rot[p]),
        };
        if body.joint == JointType::Prismatic {
            ws.w[i] = rot * w_p;
            ws.v[i] = rot * (v_p + w_p.cross(&o)) + body.axis * qd[i];
        } else {
            ws.w[i] = rot * w_p + body.axis * qd[i]; // (2.15), (2.24)
            ws.v[i] = rot * (v_p + w_p.cross(&o)); // (2.18), (2.26)
        }
        ws.a[i] = rot * (r_p + o);
        ws.rot[i] = t_p * rot.transpose();
        let (w, c) = (ws.w[i], body.com);
        let v_c = ws.v[i] + w.cross(&c); // (2.17)
        kinetic += 0.5 * body.mass * v_c.norm_squared() + 0.5 * w.dot(&(body.inertia * w)); // (2.14)
        let height = (g_t_0 * ws.rot[i] * (ws.a[i] + c)).z; // (2.46)-(2.49)
        potential += body.mass * mechanism.gravity * height; // (2.33)
    }
    Energies { kinetic, potential }
}

/// Newton-Euler as a [`Dynamics`] backend: the mechanism (model data, never modified) and its
/// workspace.
#[derive(Clone, Debug)]
pub struct NewtonEuler {
    mechanism: Mechanism,
    workspace: Workspace,
}

impl NewtonEuler {
    /// A backend for `mechanism` (from [`crate::Model::mechanism`]); allocates its workspace once.
    pub fn new(mechanism: Mechanism) -> NewtonEuler {
        let workspace = Workspace::new(&mechanism);
        NewtonEuler {
            mechanism,
            workspace,
        }
    }

    /// The mechanism it evaluates.
    pub fn mechanism(&self) -> &Mechanism {
        &self.mechanism
    }
}

impl Dynamics for NewtonEuler {
    fn dof(&self) -> usize {
        self.mechanism.bodies.len()
    }

    fn mass_matrix_and_bias(
        &mut self,
        q: &[f64],
        qd: &[f64],
        base: &BaseMotion,
        mass_matrix_out: &mut DMatrix<f64>,
        bias_out: &mut DVector<f64>,
    ) {
        mass_matrix(&self.mechanism, &mut self.workspace, q, mass_matrix_out);
        bias(&self.mechanism, &mut self.workspace, q, qd, base, bias_out);
    }

    fn energies(&mut self, q: &[f64], qd: &[f64], base: &BaseMotion) -> Energies {
        energies(&self.mechanism, &mut self.workspace, q, qd, base)
    }

    fn load_point_count(&self) -> usize {
        self.mechanism.load_points.len()
    }

    /// [`load_generalized_force`], added to `out`; uses the workspace's `tau` as scratch.
    fn load_generalized_force(
        &mut self,
        q: &[f64],
        base: &BaseMotion,
        load: &[f64],
        out: &mut [f64],
    ) {
        let mut tau = std::mem::take(&mut self.workspace.tau);
        load_generalized_force(
            &self.mechanism,
            &mut self.workspace,
            q,
            &base.angles,
            load,
            &mut tau,
        );
        out.iter_mut().zip(&tau).for_each(|(o, t)| *o += t);
        self.workspace.tau = tau;
    }
}
