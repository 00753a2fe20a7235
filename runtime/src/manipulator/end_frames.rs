//! The end frame of each member (the paper's "referencial terminal", Fig. 6c): the distal end of
//! the member's last segment, in G components, along a run.
//!
//! Members and segments are found by the generator's body names (`docs/flexible-manipulators.md`,
//! "Names"): segment `j` of member `i` is the body `m{i}s{j}`, massless frames `m{i}s{j}_{k}` are
//! not segments. The end frame of member `i` is the body frame of its last segment moved by the
//! segment's length along the member, `(0, 0, −l)` at rest: every segment of a member is alike, so
//! `l` is read from the origin of any joint that hangs on a segment of member `i` (the next passive
//! joint, or the next member's active joint); for a member of one segment with nothing after it,
//! from twice its centre of mass (`c = −l/2`, uniform segment).
//!
//! Output columns, per member in order: `x_end_m{i}`, `y_end_m{i}`, `z_end_m{i}` (m), the end
//! point relative to point a (the base's reference point), G components: `p_end = p_last +
//! ᴳT^last · tip`. The structure swings in the x-z plane; `y` leaves it only for T2/T3.
//!
//! Their derivatives by `q` and by the base angles ([`EndFrames::jacobian`], the linearization's
//! end-frame outputs, docs/linearize.md) are the complex step through the same forward
//! kinematics (`newton_euler::forward_kinematics` runs on any `NewtonEulerScalar`): exact to
//! rounding, as `runtime/src/newton_euler_derivatives.rs` explains.

use nalgebra::{Complex, DMatrix, Vector3};

use crate::model::Mechanism;
use crate::newton_euler::{BodyPose, forward_kinematics};
use crate::newton_euler_derivatives::COMPLEX_STEP;

/// One member's end: the body of its last segment and the end point in that body's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct MemberEnd {
    /// Member name as in the columns, `m{i}`.
    pub name: String,
    /// Index of the last segment's body (= its coordinate) in the mechanism.
    pub last_segment: usize,
    /// The end point in the last segment's frame, m (`(0, 0, −l)` for the generator's models).
    pub tip: Vector3<f64>,
}

/// The end frames of a flexible manipulator, with the forward-kinematics scratch (allocated once).
#[derive(Clone, Debug)]
pub struct EndFrames {
    mechanism: Mechanism,
    members: Vec<MemberEnd>,
    poses: Vec<BodyPose>,
}

/// `Some((i, j))` for a segment body `m{i}s{j}` (digits only, no suffix).
fn segment_indices(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix('m')?;
    let (i, j) = rest.split_once('s')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if !digits(i) || !digits(j) {
        return None;
    }
    Some((i.parse().ok()?, j.parse().ok()?))
}

/// Member index `i` of a body named `m{i}s{j}` or `m{i}s{j}_{k}`.
fn member_of(name: &str) -> Option<usize> {
    let base = name.split_once('_').map_or(name, |(b, _)| b);
    segment_indices(base).map(|(i, _)| i)
}

/// Why a mechanism has no end frames ([`EndFrames::new`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum EndFramesError {
    /// No body is a segment of a member.
    #[error(
        "not a flexible-manipulator model: no body named m{{i}}s{{j}} \
         (docs/flexible-manipulators.md, \"Names\")"
    )]
    NoMembers,
    /// A member's last segment has no length to put the end frame at.
    #[error("member m{member}: segment length is 0 (no joint offset, centre of mass at the joint)")]
    ZeroLength { member: usize },
}

impl EndFrames {
    /// Finds the members of `mechanism` by body names; an error names what is missing.
    pub fn new(mechanism: &Mechanism) -> Result<EndFrames, EndFramesError> {
        let bodies = &mechanism.bodies;
        // last segment per member: the body m{i}s{j} with the largest j
        let mut last: Vec<(usize, usize, usize)> = Vec::new(); // (i, j, body)
        for (b, body) in bodies.iter().enumerate() {
            if let Some((i, j)) = segment_indices(&body.name) {
                match last.iter_mut().find(|e| e.0 == i) {
                    Some(e) if j > e.1 => *e = (i, j, b),
                    Some(_) => {}
                    None => last.push((i, j, b)),
                }
            }
        }
        if last.is_empty() {
            return Err(EndFramesError::NoMembers);
        }
        last.sort_by_key(|e| e.0);
        let mut members = Vec::with_capacity(last.len());
        for &(i, _, b) in &last {
            // a joint hanging on a segment of member i, away from its parent's origin
            let hanging = bodies.iter().find(|c| {
                c.parent
                    .is_some_and(|p| member_of(&bodies[p].name) == Some(i))
                    && c.origin.norm() > 0.0
            });
            let tip = match hanging {
                Some(c) => c.origin,
                None => bodies[b].com * 2.0,
            };
            if tip.norm() == 0.0 {
                return Err(EndFramesError::ZeroLength { member: i });
            }
            members.push(MemberEnd {
                name: format!("m{i}"),
                last_segment: b,
                tip,
            });
        }
        Ok(EndFrames {
            mechanism: mechanism.clone(),
            members,
            poses: vec![BodyPose::default(); bodies.len()],
        })
    }

    /// The members, in order of their index.
    pub fn members(&self) -> &[MemberEnd] {
        &self.members
    }

    /// Number of columns of [`EndFrames::write_columns`]: three per member.
    pub fn column_count(&self) -> usize {
        3 * self.members.len()
    }

    /// Column names: per member `x_end_m{i}`, `y_end_m{i}`, `z_end_m{i}`.
    pub fn column_names(&self) -> Vec<String> {
        self.members
            .iter()
            .flat_map(|m| ["x", "y", "z"].map(|c| format!("{c}_end_{}", m.name)))
            .collect()
    }

    /// Positions of the end frames relative to point a, G components (m), one per member, at
    /// coordinates `q` and base angles (`ᴳT⁰` of (2.11)). No heap allocation.
    pub fn positions(&mut self, q: &[f64], base_angles: &[f64; 3], out: &mut [Vector3<f64>]) {
        assert_eq!(out.len(), self.members.len(), "one position per member");
        forward_kinematics(&self.mechanism, q, base_angles, &mut self.poses);
        for (o, m) in out.iter_mut().zip(&self.members) {
            let pose = &self.poses[m.last_segment];
            *o = pose.position + pose.orientation * m.tip;
        }
    }

    /// Writes the columns named by [`EndFrames::column_names`] into `row` (length
    /// [`EndFrames::column_count`]). No heap allocation.
    pub fn write_columns(&mut self, q: &[f64], base_angles: &[f64; 3], row: &mut [f64]) {
        assert_eq!(row.len(), self.column_count(), "three columns per member");
        forward_kinematics(&self.mechanism, q, base_angles, &mut self.poses);
        for (k, m) in self.members.iter().enumerate() {
            let pose = &self.poses[m.last_segment];
            let p = pose.position + pose.orientation * m.tip;
            row[3 * k..3 * k + 3].copy_from_slice(p.as_slice());
        }
    }
}

impl EndFrames {
    /// The Jacobians of the end points (rows `3k..3k + 3`: member `k`'s `x, y, z`, the order of
    /// [`EndFrames::column_names`]) by the coordinates (`3m × n`) and by the base angles
    /// (`3m × 3`; the end points are relative to point a, so `v_a`, `a_a` and the rates do not
    /// enter), at `q` and `base_angles`: one complex forward-kinematics pass per input.
    /// Allocates its scratch and results.
    pub fn jacobian(&self, q: &[f64], base_angles: &[f64; 3]) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = q.len();
        let rows = self.column_count();
        let (mut by_q, mut by_angles) = (DMatrix::zeros(rows, n), DMatrix::zeros(rows, 3));
        let mut poses = vec![BodyPose::<Complex<f64>>::default(); self.mechanism.bodies.len()];
        let real = |x: f64| Complex::new(x, 0.0);
        for k in 0..n + 3 {
            let mut qc: Vec<Complex<f64>> = q.iter().map(|&x| real(x)).collect();
            let mut angles = base_angles.map(real);
            let stepped = if k < n {
                &mut qc[k]
            } else {
                &mut angles[k - n]
            };
            stepped.im = COMPLEX_STEP;
            forward_kinematics(&self.mechanism, &qc, &angles, &mut poses);
            let mut out = if k < n {
                by_q.column_mut(k)
            } else {
                by_angles.column_mut(k - n)
            };
            for (m, member) in self.members.iter().enumerate() {
                let pose = &poses[member.last_segment];
                let tip = member.tip.map(real);
                let p = pose.position + pose.orientation * tip;
                for c in 0..3 {
                    out[3 * m + c] = p[c].im / COMPLEX_STEP;
                }
            }
        }
        (by_q, by_angles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_names() {
        assert_eq!(segment_indices("m1s0"), Some((1, 0)));
        assert_eq!(segment_indices("m12s3"), Some((12, 3)));
        assert_eq!(segment_indices("m1s1_x"), None);
        assert_eq!(segment_indices("ms1"), None);
        assert_eq!(segment_indices("base"), None);
        assert_eq!(member_of("m2s1_y"), Some(2));
        assert_eq!(member_of("rotor"), None);
    }
}
