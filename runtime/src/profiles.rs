//! Signals of time used by scenarios: voltages, references, disturbance torques, base motion.
//!
//! A [`Profile`] is a value evaluable at any `t` together with its first and second time
//! derivatives. Evaluation never allocates (a table is searched by bisection in place), so profiles
//! may be evaluated inside every right-hand-side call.
//!
//! Kinds (the scenario format, `docs/scenario-format.md`, writes each one):
//! - constant `c`;
//! - step from `before` to `after` at `time` (derivatives 0: a step has no usable derivative, so a
//!   PID reference step gives no derivative kick);
//! - ramp from `from` at `start` to `to` at `end`, held before and after (first derivative the
//!   slope inside, 0 outside; second derivative 0 — the kinks are not differentiable);
//! - sines `offset + rate·t + Σ_k A_k sin(2π f_k t + φ_k)`, exact derivatives (the sines and
//!   cosines by [`crate::trig`], as the emitted code takes them: within an ulp of glibc's; the
//!   simulator evaluates the base motion's terms four at a time, [`LaneBaseMotion`]);
//! - table: a natural C² cubic spline through `(t_i, y_i)`; its own first and second derivatives
//!   are the ones reported, so that value, rate and acceleration are consistent. Outside the
//!   table's range the end value is held with zero derivatives (scenarios require tables to cover
//!   the whole run).

use std::f64::consts::PI;

use crate::dynamics::BaseMotion;
use crate::inputs::{BaseMotionSource, LoadSource, TorqueSource};
use crate::lanes::{F64x4, LANES};
use crate::trig;

/// One term `A sin(2π f t + φ)` of a sum of sines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineTerm {
    /// `A`, in the profile's unit.
    pub amplitude: f64,
    /// `f`, Hz.
    pub frequency: f64,
    /// `φ`, rad.
    pub phase: f64,
}

/// A natural cubic spline through sample points: C² everywhere, second derivative 0 at both ends.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives `M_i = s''(t_i)`.
    m: Vec<f64>,
}

/// Why a spline cannot be built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SplineError {
    /// Fewer than 2 points.
    TooFewPoints,
    /// `t` and `y` have different lengths.
    LengthMismatch,
    /// `t[i] <= t[i-1]`; holds `i`.
    NotIncreasing(usize),
    /// A non-finite number at index `i`.
    NonFinite(usize),
}

impl CubicSpline {
    /// The natural spline through `(t_i, y_i)`, `t` strictly increasing.
    ///
    /// Solves the tridiagonal system for the knot curvatures `M_i` (Thomas algorithm):
    /// `h_{i-1} M_{i-1} + 2(h_{i-1}+h_i) M_i + h_i M_{i+1} = 6((y_{i+1}-y_i)/h_i − (y_i-y_{i-1})/h_{i-1})`,
    /// `M_0 = M_{n-1} = 0`.
    pub fn natural(t: Vec<f64>, y: Vec<f64>) -> Result<CubicSpline, SplineError> {
        if t.len() != y.len() {
            return Err(SplineError::LengthMismatch);
        }
        let n = t.len();
        if n < 2 {
            return Err(SplineError::TooFewPoints);
        }
        for i in 0..n {
            if !t[i].is_finite() || !y[i].is_finite() {
                return Err(SplineError::NonFinite(i));
            }
            if i > 0 && t[i] <= t[i - 1] {
                return Err(SplineError::NotIncreasing(i));
            }
        }
        let mut m = vec![0.0; n];
        if n > 2 {
            // interior unknowns M_1 … M_{n-2}
            let k = n - 2;
            let mut diag = vec![0.0; k];
            let mut upper = vec![0.0; k];
            let mut rhs = vec![0.0; k];
            for j in 0..k {
                let i = j + 1;
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                diag[j] = 2.0 * (h0 + h1);
                upper[j] = h1;
                rhs[j] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
            }
            // forward elimination; the sub-diagonal entry of row j is h_{j} = t[j+1]-t[j]
            for j in 1..k {
                let lower = t[j + 1] - t[j];
                let w = lower / diag[j - 1];
                diag[j] -= w * upper[j - 1];
                rhs[j] -= w * rhs[j - 1];
            }
            m[k] = rhs[k - 1] / diag[k - 1];
            for j in (0..k - 1).rev() {
                m[j + 1] = (rhs[j] - upper[j] * m[j + 2]) / diag[j];
            }
        }
        Ok(CubicSpline { t, y, m })
    }

    /// First and last sample times.
    pub fn range(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// `[s(t), s'(t), s''(t)]`; outside the range the end value with zero derivatives.
    pub fn evaluate(&self, t: f64) -> [f64; 3] {
        let n = self.t.len();
        if t <= self.t[0] {
            return [self.y[0], 0.0, 0.0];
        }
        if t >= self.t[n - 1] {
            return [self.y[n - 1], 0.0, 0.0];
        }
        // interval i with t_i <= t < t_{i+1}
        let i = self.t.partition_point(|&ti| ti <= t) - 1;
        let h = self.t[i + 1] - self.t[i];
        let a = (self.t[i + 1] - t) / h;
        let b = (t - self.t[i]) / h;
        let (m0, m1, y0, y1) = (self.m[i], self.m[i + 1], self.y[i], self.y[i + 1]);
        let value = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let rate =
            (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0 + (3.0 * b * b - 1.0) / 6.0 * h * m1;
        let accel = a * m0 + b * m1;
        [value, rate, accel]
    }
}

/// A scalar signal of time with its first and second derivatives.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// A constant value.
    Constant(f64),
    /// `before` for `t < time`, `after` from `time` on.
    Step { before: f64, after: f64, time: f64 },
    /// `from` until `start`, linear to `to` at `end`, then `to`.
    Ramp {
        from: f64,
        to: f64,
        start: f64,
        end: f64,
    },
    /// `offset + rate·t + Σ A sin(2π f t + φ)`.
    Sines {
        offset: f64,
        rate: f64,
        terms: Vec<SineTerm>,
    },
    /// A natural cubic spline through a table, times `scale` (e.g. degrees to radians).
    Table { spline: CubicSpline, scale: f64 },
}

impl Profile {
    /// The profile scaled by `k` (values and derivatives), e.g. `PI/180` for a profile in degrees.
    pub fn scaled(self, k: f64) -> Profile {
        match self {
            Profile::Constant(c) => Profile::Constant(c * k),
            Profile::Step {
                before,
                after,
                time,
            } => Profile::Step {
                before: before * k,
                after: after * k,
                time,
            },
            Profile::Ramp {
                from,
                to,
                start,
                end,
            } => Profile::Ramp {
                from: from * k,
                to: to * k,
                start,
                end,
            },
            Profile::Sines {
                offset,
                rate,
                terms,
            } => Profile::Sines {
                offset: offset * k,
                rate: rate * k,
                terms: terms
                    .into_iter()
                    .map(|s| SineTerm {
                        amplitude: s.amplitude * k,
                        ..s
                    })
                    .collect(),
            },
            Profile::Table { spline, scale } => Profile::Table {
                spline,
                scale: scale * k,
            },
        }
    }

    /// The value at `t`.
    pub fn value(&self, t: f64) -> f64 {
        self.evaluate(t)[0]
    }

    /// `[value, first derivative, second derivative]` at `t`. Does not allocate.
    pub fn evaluate(&self, t: f64) -> [f64; 3] {
        match self {
            Profile::Constant(c) => [*c, 0.0, 0.0],
            Profile::Step {
                before,
                after,
                time,
            } => [if t < *time { *before } else { *after }, 0.0, 0.0],
            Profile::Ramp {
                from,
                to,
                start,
                end,
            } => {
                if t <= *start {
                    [*from, 0.0, 0.0]
                } else if t >= *end {
                    [*to, 0.0, 0.0]
                } else {
                    let slope = (to - from) / (end - start);
                    [from + slope * (t - start), slope, 0.0]
                }
            }
            Profile::Sines {
                offset,
                rate,
                terms,
            } => {
                let mut out = [offset + rate * t, *rate, 0.0];
                for s in terms {
                    let w = 2.0 * PI * s.frequency;
                    let (sin, cos) = trig::sin_cos(w * t + s.phase);
                    out[0] += s.amplitude * sin;
                    out[1] += s.amplitude * w * cos;
                    out[2] -= s.amplitude * w * w * sin;
                }
                out
            }
            Profile::Table { spline, scale } => {
                let [v, d, dd] = spline.evaluate(t);
                [v * scale, d * scale, dd * scale]
            }
        }
    }

    /// Whether the first and second derivatives are those of the value everywhere (constant, sines,
    /// table): required of base motion, whose rates and accelerations enter the dynamics.
    pub fn is_smooth(&self) -> bool {
        matches!(
            self,
            Profile::Constant(_) | Profile::Sines { .. } | Profile::Table { .. }
        )
    }
}

/// Prescribed base motion from six profiles: the three base angles and the position of point a in
/// G components. `v_a` and `a_a` are the exact first and second derivatives of the position.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseMotionProfiles {
    /// `a1, a2, a3` (for the gimbal δ, ψ, γ of (2.11)), rad.
    pub angles: [Profile; 3],
    /// Position of point a in G, x, y, z, m (only its derivatives enter the dynamics).
    pub position: [Profile; 3],
}

impl BaseMotionProfiles {
    /// A base at rest with `ᴳT⁰ = I`.
    pub fn fixed() -> BaseMotionProfiles {
        let c = || Profile::Constant(0.0);
        BaseMotionProfiles {
            angles: [c(), c(), c()],
            position: [c(), c(), c()],
        }
    }
}

impl BaseMotionSource for BaseMotionProfiles {
    fn base_motion(&self, t: f64) -> BaseMotion {
        let mut b = BaseMotion::FIXED;
        for k in 0..3 {
            let [a, ad, add] = self.angles[k].evaluate(t);
            b.angles[k] = a;
            b.rates[k] = ad;
            b.accelerations[k] = add;
            let [_, v, acc] = self.position[k].evaluate(t);
            b.velocity[k] = v;
            b.acceleration[k] = acc;
        }
        b
    }
}

/// [`BaseMotionProfiles`] with the sine terms of all six profiles evaluated four at a time
/// ([`crate::trig::sin_cos`] on [`F64x4`] lanes, compiled for AVX2 where the CPU has it): the
/// base motion the simulator asks for at every new instant, at a fraction of the cost of the
/// terms one by one. Each lane is the scalar function's and each profile's terms are summed in
/// their own order, so the values are [`BaseMotionProfiles::base_motion`]'s bit for bit (tested).
#[derive(Clone, Debug, PartialEq)]
pub struct LaneBaseMotion {
    /// Per profile (the angles, then the position): what is not a sine term, `[value, rate,
    /// acceleration]` at `t`.
    rest: [Rest; 6],
    /// The terms, four per group, in profile order (angles, then position) and term order.
    groups: Vec<SineGroup>,
}

/// The part of a profile of [`LaneBaseMotion`] that is not a sine term.
#[derive(Clone, Debug, PartialEq)]
enum Rest {
    /// `offset + rate·t` of a sum of sines, evaluated as [`Profile::evaluate`] does.
    Line { offset: f64, rate: f64 },
    /// Any other profile, whole.
    Profile(Profile),
}

/// Four sine terms `A sin(ω t + φ)` with their derivatives' factors `A ω`, `A ω²`.
#[derive(Clone, Debug, PartialEq)]
struct SineGroup {
    /// Per lane: the profile (0-2 the angles, 3-5 the position).
    profile: [usize; LANES],
    /// The lanes in use (the last group may have fewer than four terms).
    lanes: usize,
    omega: F64x4,
    phase: F64x4,
    amplitude: F64x4,
    amplitude_omega: F64x4,
    amplitude_omega2: F64x4,
}

impl LaneBaseMotion {
    /// The profiles' sine terms grouped by four.
    pub fn new(profiles: &BaseMotionProfiles) -> LaneBaseMotion {
        let mut terms = Vec::new();
        let profiles: Vec<&Profile> = profiles.angles.iter().chain(&profiles.position).collect();
        let rest = std::array::from_fn(|k| match profiles[k] {
            Profile::Sines {
                offset,
                rate,
                terms: own,
            } => {
                terms.extend(own.iter().map(|term| (k, *term)));
                Rest::Line {
                    offset: *offset,
                    rate: *rate,
                }
            }
            other => Rest::Profile(other.clone()),
        });
        let groups = terms
            .chunks(LANES)
            .map(|chunk| {
                let lane = |f: &dyn Fn(&SineTerm) -> f64| {
                    F64x4(std::array::from_fn(|i| {
                        chunk.get(i).map_or(0.0, |(_, t)| f(t))
                    }))
                };
                // the operations of `Profile::evaluate`, so its bits
                let omega = |t: &SineTerm| 2.0 * PI * t.frequency;
                SineGroup {
                    profile: std::array::from_fn(|i| chunk.get(i).map_or(0, |(k, _)| *k)),
                    lanes: chunk.len(),
                    omega: lane(&omega),
                    phase: lane(&|t| t.phase),
                    amplitude: lane(&|t| t.amplitude),
                    amplitude_omega: lane(&|t| t.amplitude * omega(t)),
                    amplitude_omega2: lane(&|t| t.amplitude * omega(t) * omega(t)),
                }
            })
            .collect();
        LaneBaseMotion { rest, groups }
    }

    /// Adds the sine terms at `t` to `values` (per profile: value, rate, acceleration).
    #[inline(always)]
    fn add_sines(&self, t: f64, values: &mut [[f64; 3]; 6]) {
        for g in &self.groups {
            let (sin, cos) = trig::sin_cos(g.omega * t + g.phase);
            let (value, rate, accel) = (
                g.amplitude * sin,
                g.amplitude_omega * cos,
                g.amplitude_omega2 * sin,
            );
            for i in 0..g.lanes {
                let v = &mut values[g.profile[i]];
                v[0] += value.0[i];
                v[1] += rate.0[i];
                v[2] -= accel.0[i];
            }
        }
    }

    /// [`LaneBaseMotion::add_sines`] compiled for AVX2: four lanes per instruction. The
    /// operations are the same (no fused multiply-add: Rust never contracts), so are the bits.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn add_sines_avx2(&self, t: f64, values: &mut [[f64; 3]; 6]) {
        self.add_sines(t, values)
    }
}

impl BaseMotionSource for LaneBaseMotion {
    fn base_motion(&self, t: f64) -> BaseMotion {
        // written in place, entry by entry: an `array::map` returning each profile's `[f64; 3]`
        // went through a temporary whose 16-byte reload spans two stores, a store-forwarding
        // stall per profile (`perf`); a line's acceleration stays 0
        let mut values = [[0.0; 3]; 6];
        for (v, r) in values.iter_mut().zip(&self.rest) {
            match r {
                Rest::Line { offset, rate } => [v[0], v[1]] = [offset + rate * t, *rate],
                Rest::Profile(p) => *v = p.evaluate(t),
            }
        }
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            unsafe { self.add_sines_avx2(t, &mut values) };
        } else {
            self.add_sines(t, &mut values);
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.add_sines(t, &mut values);
        let mut b = BaseMotion::FIXED;
        for k in 0..3 {
            [b.angles[k], b.rates[k], b.accelerations[k]] = values[k];
            [_, b.velocity[k], b.acceleration[k]] = values[k + 3];
        }
        b
    }
}

/// External torques on the joints, one optional profile per coordinate (N m). These add to `Ξ`;
/// they also serve as the actuator torque `T_EX` of the flexible-manipulator paper (4.7).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointTorqueProfiles {
    /// Indexed by coordinate; `None`: no external torque on that joint.
    pub per_joint: Vec<Option<Profile>>,
}

impl TorqueSource for JointTorqueProfiles {
    fn torques(&self, t: f64, out: &mut [f64]) {
        out.fill(0.0);
        for (o, p) in out.iter_mut().zip(&self.per_joint) {
            if let Some(p) = p {
                *o = p.value(t);
            }
        }
    }

    /// No joint has a profile.
    fn is_zero(&self) -> bool {
        self.per_joint.iter().all(Option::is_none)
    }
}

/// The six components of a load at a load point, in the order of the `load` input of
/// [`crate::Dynamics::load_generalized_force`]: force (N) then moment (N m), G components.
pub const END_LOAD_COMPONENTS: [&str; 6] = [
    "force_x", "force_y", "force_z", "moment_x", "moment_y", "moment_z",
];

/// `[end_loads]` of a scenario: six profiles per load point of the model (`None`: 0).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EndLoadProfiles {
    /// `6 k + c`: component `c` ([`END_LOAD_COMPONENTS`]) at load point `k`.
    pub per_entry: Vec<Option<Profile>>,
}

impl EndLoadProfiles {
    /// Whether any component has a profile (a scenario without `[end_loads]` has none).
    pub fn is_active(&self) -> bool {
        self.per_entry.iter().any(Option::is_some)
    }
}

impl LoadSource for EndLoadProfiles {
    fn loads(&self, t: f64, out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.per_entry) {
            *o = p.as_ref().map_or(0.0, |p| p.value(t));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_point_spline_is_the_straight_line() {
        let s = CubicSpline::natural(vec![0.0, 2.0], vec![1.0, 5.0]).unwrap();
        let [v, d, dd] = s.evaluate(0.5);
        assert!((v - 2.0).abs() < 1e-15 && (d - 2.0).abs() < 1e-15 && dd == 0.0);
    }
}
