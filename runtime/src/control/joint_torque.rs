//! Joint torque control toward a trajectory: the actuator torques `T_EX` (4.7) of the
//! flexible-manipulator paper computed from the state, the paper's section 4.2 steps 3 (the
//! desired trajectories `q_d`, `q̇_d`, `q̈_d`) and 5 (the control demands on the joints give
//! `T_EX`).
//!
//! The paper does not say which law; this one (docs/flexible-manipulators.md, "Joint control") is
//! a PD on the joint with acceleration feedforward, per controlled joint j:
//!
//! `T_EX,j = clamp(k_p (q_d − q_j) + k_d (q̇_d − q̇_j) + J_ff q̈_d, ±T_max)`
//!
//! with `q_d` the reference profile and `q̇_d`, `q̈_d` its exact derivatives. As in the paper's
//! loop (Fig. 5: step 5 is inside the loop, from the state of step 4) it is evaluated at every
//! evaluation of the right-hand side, stages included: a continuous-time law, no sampling, no
//! hold. The torque adds to the external torques `Ξ`.

use crate::profiles::Profile;

/// One controlled joint.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTorqueAxis {
    /// Coordinate index of the joint.
    pub joint: usize,
    /// Its name (CSV columns `T_EX_<name>`, `ref_<name>`).
    pub joint_name: String,
    /// `k_p`, N m/rad.
    pub kp: f64,
    /// `k_d`, N m s/rad.
    pub kd: f64,
    /// `J_ff`, kg m² (N m s²/rad): the feedforward of the reference's acceleration.
    pub feedforward: f64,
    /// `T_max`, N m (`f64::INFINITY`: none).
    pub torque_limit: f64,
    /// `q_d(t)`, rad, with its exact derivatives.
    pub reference: Profile,
}

impl JointTorqueAxis {
    /// `T_EX` of this joint at time `t` and state `(q, q̇)`, N m.
    pub fn torque(&self, t: f64, q: &[f64], qd: &[f64]) -> f64 {
        let [r, rd, rdd] = self.reference.evaluate(t);
        let j = self.joint;
        let u = self.kp * (r - q[j]) + self.kd * (rd - qd[j]) + self.feedforward * rdd;
        u.clamp(-self.torque_limit, self.torque_limit)
    }
}

/// The scenario's `[joint_control]`: the controlled joints, sorted by coordinate.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointTorqueControl {
    pub axes: Vec<JointTorqueAxis>,
}

impl JointTorqueControl {
    /// Whether any joint is controlled.
    pub fn is_active(&self) -> bool {
        !self.axes.is_empty()
    }

    /// Adds each controlled joint's `T_EX` at `(t, q, q̇)` to `out` (per coordinate). No
    /// allocation.
    pub fn add_torques(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        for axis in &self.axes {
            out[axis.joint] += axis.torque(t, q, qd);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profiles::SineTerm;

    #[test]
    fn pd_with_feedforward_and_limit() {
        let axis = JointTorqueAxis {
            joint: 1,
            joint_name: "a1".into(),
            kp: 10.0,
            kd: 2.0,
            feedforward: 0.5,
            torque_limit: 3.0,
            reference: Profile::Sines {
                offset: 0.0,
                rate: 0.0,
                terms: vec![SineTerm {
                    amplitude: 0.2,
                    frequency: 1.0,
                    phase: 0.0,
                }],
            },
        };
        let t = 0.1;
        let w = std::f64::consts::TAU;
        let (r, rd, rdd) = (
            0.2 * (w * t).sin(),
            0.2 * w * (w * t).cos(),
            -0.2 * w * w * (w * t).sin(),
        );
        let (q, qd) = ([9.0, 0.05, 9.0], [9.0, -0.1, 9.0]);
        let want = 10.0 * (r - 0.05) + 2.0 * (rd + 0.1) + 0.5 * rdd;
        assert!((axis.torque(t, &q, &qd) - want.clamp(-3.0, 3.0)).abs() < 1e-12);
        let mut out = [1.0, 1.0, 1.0];
        JointTorqueControl {
            axes: vec![axis.clone()],
        }
        .add_torques(t, &q, &qd, &mut out);
        assert_eq!(out[0], 1.0);
        assert_eq!(out[2], 1.0);
        assert!((out[1] - 1.0 - axis.torque(t, &q, &qd)).abs() < 1e-15);
        // far from the reference the limit holds
        assert_eq!(axis.torque(t, &[0.0, 5.0, 0.0], &[0.0; 3]), -3.0);
    }
}
