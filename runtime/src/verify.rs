//! Verification problems shared by the tests and `eomgen check`: random physical parameter sets,
//! random states and base motion from a seeded RNG, and the comparison of two [`Dynamics`]
//! backends over many cases.
//!
//! Every case is drawn from `ChaCha8Rng::seed_from_u64(seed)`, so a failure is reproducible from
//! the seed and the case index; the worst case is kept whole (parameters, state, base) so that a
//! failure message can print it.

use std::fmt;

use nalgebra::{DMatrix, DVector, Matrix3, Quaternion, SymmetricEigen, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::dynamics::{BaseMotion, Dynamics};
use crate::model::{InputError, Model, Scalar};
use crate::newton_euler::{BodyPose, forward_kinematics};

/// The fixed seed of the verification suite (tests and `eomgen check`).
pub const DEFAULT_SEED: u64 = 0x5eed_e0e6_2024;

/// A source of backends: parameter values (one per [`Model::parameters`], file order) → a
/// backend evaluating the model at those values.
pub type BackendFactory<'a> = dyn FnMut(&[f64]) -> Result<Box<dyn Dynamics>, BackendError> + 'a;

/// Why a backend cannot evaluate a model at given parameter values.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// A fixed-mode backend was asked for other values than the model's defaults.
    #[error("fixed mode evaluates the model's default parameters only")]
    FixedDefaultsOnly,
    /// The model's numbers are refused at these values.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The backend does not exist for this model (no generated code or IR for it, or one
    /// derived from another version of the file): why.
    #[error("not available for this model: {0}")]
    Unavailable(String),
    /// The backend exists but could not be built (its IR file unreadable, another number of
    /// parameters).
    #[error(transparent)]
    Failed(Box<dyn std::error::Error + Send + Sync>),
    /// Generated code cannot run a scenario whose overrides change the mechanism itself (its
    /// file's hash): the code was derived from the file as written.
    #[error(
        "not available: the overrides change the mechanism of {file} (sha256 {as_run} as run vs \
         {as_written} as written), and generated code is derived from the file as written"
    )]
    MechanismEdited {
        file: String,
        /// The first 12 hex digits of each hash.
        as_run: String,
        as_written: String,
    },
    /// The backend a scenario or `--backend` asks for cannot run it.
    #[error("backend {backend}: {cause}")]
    Requested {
        backend: crate::names::Backend,
        cause: Box<BackendError>,
    },
}

/// Why two backends could not be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// One backend could not be built for a case.
    #[error("{backend}: {cause}")]
    Backend {
        backend: String,
        cause: BackendError,
    },
    /// A backend has another number of coordinates than the model.
    #[error("backends have {candidate} and {reference} coordinates, the model {model}")]
    Coordinates {
        candidate: usize,
        reference: usize,
        model: usize,
    },
    /// A backend has another number of load points than the model.
    #[error("backends have {candidate} and {reference} load points, the model {model}")]
    LoadPoints {
        candidate: usize,
        reference: usize,
        model: usize,
    },
    /// The model's numbers are refused at a case's parameter values.
    #[error(transparent)]
    Input(#[from] InputError),
}

impl CompareError {
    fn backend(name: &str, cause: BackendError) -> CompareError {
        CompareError::Backend {
            backend: name.to_string(),
            cause,
        }
    }
}

/// The seeded RNG of the suite.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// One verification case: parameter values (all of the model's, file order), state, base motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub parameters: Vec<f64>,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub base: BaseMotion,
}

/// Where a parameter is used first, which decides how it is drawn.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Unused,
    Gravity,
    Mass,
    Offset,
    Inertia,
}

/// Random physical parameter values for `model` (one per parameter, file order).
///
/// Masses in [0.05, 3] kg; gravity in [1, 20] m/s²; offsets (centres of mass, joint origins) in
/// [−0.3, 0.3] m; inertias drawn whole per body as `Q diag(I₁, I₂, I₃) Qᵀ` with a random rotation
/// `Q` and principal moments obeying the triangle inequality strictly, then only the entries that
/// are parameters take the drawn values (literal entries stay as written). If a body's literal
/// entries make the drawn matrix invalid, its products of inertia are shrunk and redrawn; after 60
/// tries its inertia parameters keep their defaults. Parameters the mechanism does not use keep
/// their defaults. The result always passes [`Model::mechanism`] (falling back to the defaults,
/// which the model's validation accepted, in the worst case).
pub fn random_parameters(model: &Model, rng: &mut ChaCha8Rng) -> Vec<f64> {
    for _ in 0..20 {
        let values = draw_parameters(model, rng);
        if model.mechanism(&values).is_ok() {
            return values;
        }
    }
    model.default_values()
}

fn draw_parameters(model: &Model, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut values = model.default_values();
    let mut role = vec![Role::Unused; values.len()];
    let claim = |s: &Scalar, r: Role, role: &mut Vec<Role>| -> Option<usize> {
        match *s {
            Scalar::Parameter(i) if role[i] == Role::Unused => {
                role[i] = r;
                Some(i)
            }
            _ => None,
        }
    };
    if let Some(i) = claim(&model.base.gravity, Role::Gravity, &mut role) {
        values[i] = rng.random_range(1.0..20.0);
    }
    for body in &model.bodies {
        if !body.massless {
            if let Some(i) = claim(&body.mass, Role::Mass, &mut role) {
                values[i] = rng.random_range(0.05..3.0);
            }
            for s in &body.com {
                if let Some(i) = claim(s, Role::Offset, &mut role) {
                    values[i] = rng.random_range(-0.3..0.3);
                }
            }
            let mine: Vec<Option<usize>> = body
                .inertia
                .iter()
                .map(|s| claim(s, Role::Inertia, &mut role))
                .collect();
            if mine.iter().any(Option::is_some) {
                draw_inertia(model, &body.inertia, &mine, &mut values, rng);
            }
        }
        for s in &body.origin {
            if let Some(i) = claim(s, Role::Offset, &mut role) {
                values[i] = rng.random_range(-0.3..0.3);
            }
        }
    }
    values
}

/// Draws the parameter entries `mine` of one inertia `entries` (`xx yy zz xy xz yz`).
fn draw_inertia(
    model: &Model,
    entries: &[Scalar; 6],
    mine: &[Option<usize>],
    values: &mut [f64],
    rng: &mut ChaCha8Rng,
) {
    let mut shrink = 1.0;
    for _ in 0..60 {
        let full = random_inertia(rng, shrink);
        let drawn = [
            full[(0, 0)],
            full[(1, 1)],
            full[(2, 2)],
            full[(0, 1)],
            full[(0, 2)],
            full[(1, 2)],
        ];
        for (k, slot) in mine.iter().enumerate() {
            if let Some(i) = slot {
                values[*i] = drawn[k];
            }
        }
        let [xx, yy, zz, xy, xz, yz] = entries.map(|s| match s {
            Scalar::Literal(x) => x,
            Scalar::Parameter(i) => values[i],
        });
        if inertia_is_physical(&Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)) {
            return;
        }
        shrink *= 0.7;
    }
    for slot in mine.iter().flatten() {
        values[*slot] = model.parameters[*slot].default;
    }
}

/// A random physical inertia tensor `Q diag(I₁, I₂, I₃) Qᵀ`: moments of a log-uniform size in
/// [1e-4, 1e-1] kg m², the third strictly inside `[|I₁ − I₂|, I₁ + I₂]`; the rotation `Q` is drawn
/// uniformly and then pulled toward the identity by `shrink` (1: any rotation, 0: diagonal).
pub fn random_inertia(rng: &mut ChaCha8Rng, shrink: f64) -> Matrix3<f64> {
    let size = 10f64.powf(rng.random_range(-4.0..-1.0));
    let i1 = size * rng.random_range(0.5..2.0);
    let i2 = size * rng.random_range(0.5..2.0);
    let (lo, hi) = ((i1 - i2).abs(), i1 + i2);
    let i3 = lo + (hi - lo) * rng.random_range(0.05..0.95);
    let quaternion = loop {
        let v: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let norm2: f64 = v.iter().map(|x| x * x).sum();
        if norm2 > 1e-4 && norm2 <= 1.0 {
            break UnitQuaternion::from_quaternion(Quaternion::new(v[0], v[1], v[2], v[3]));
        }
    };
    let q = UnitQuaternion::identity().slerp(&quaternion, shrink.clamp(0.0, 1.0));
    let r = q.to_rotation_matrix().into_inner();
    r * Matrix3::from_diagonal(&Vector3::new(i1, i2, i3)) * r.transpose()
}

/// Positive definite with principal moments obeying `I_a + I_b ≥ I_c` with a relative margin of
/// 1e-6 (stricter than the model validation's 1e-9 slack).
fn inertia_is_physical(m: &Matrix3<f64>) -> bool {
    if !m.iter().all(|x| x.is_finite()) {
        return false;
    }
    let mut e = SymmetricEigen::new(*m).eigenvalues;
    e.as_mut_slice().sort_by(f64::total_cmp);
    e[0] > 1e-12 * e[2].abs() && e[0] > 0.0 && e[0] + e[1] >= e[2] * (1.0 + 1e-6)
}

/// Random joint angles in [−π, π] and rates in [−3, 3] rad/s.
pub fn random_state(n: usize, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let pi = std::f64::consts::PI;
    let q = (0..n).map(|_| rng.random_range(-pi..pi)).collect();
    let qd = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
    (q, qd)
}

/// Random base motion: angles in [−π, π], rates in [−2, 2] rad/s, angular accelerations in
/// [−5, 5] rad/s², `v_a` in [−2, 2] m/s, `a_a` in [−5, 5] m/s² per component.
pub fn random_base_motion(rng: &mut ChaCha8Rng) -> BaseMotion {
    let pi = std::f64::consts::PI;
    let mut draw = |r: f64| -> [f64; 3] { std::array::from_fn(|_| rng.random_range(-r..r)) };
    BaseMotion {
        angles: draw(pi),
        rates: draw(2.0),
        accelerations: draw(5.0),
        velocity: draw(2.0),
        acceleration: draw(5.0),
    }
}

/// A whole random case: parameters, state and base motion.
pub fn random_case(model: &Model, rng: &mut ChaCha8Rng) -> Case {
    let parameters = random_parameters(model, rng);
    let (q, qd) = random_state(model.dof(), rng);
    let base = random_base_motion(rng);
    Case {
        parameters,
        q,
        qd,
        base,
    }
}

/// The outputs compared: `J`, `f`, `K`, `U`.
pub const OUTPUTS: [&str; 4] = ["J", "f", "K", "U"];

/// Errors of one output over all cases.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Largest `|a − b|` over the entries and cases.
    pub max_abs: f64,
    /// Largest `|a − b| / max(|b|, scale)` over the entries and cases.
    pub max_rel: f64,
    /// Index of the case with the largest relative error, and that case.
    pub worst: Option<(usize, Case)>,
}

/// The result of [`compare_backends`].
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Names of the two backends, candidate first, reference second.
    pub pair: (String, String),
    pub cases: usize,
    pub seed: u64,
    /// Per output, in the order of [`OUTPUTS`].
    pub stats: [ErrorStats; 4],
    /// Parameter names (file order) and base input names, for printing cases.
    parameter_names: Vec<String>,
    base_names: Vec<String>,
}

impl Comparison {
    /// The largest relative error over all outputs.
    pub fn max_rel(&self) -> f64 {
        self.stats.iter().map(|s| s.max_rel).fold(0.0, f64::max)
    }

    /// The output with the largest relative error and its worst case, printed in full.
    pub fn worst_case_report(&self) -> String {
        let (k, s) = self
            .stats
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.max_rel.total_cmp(&b.1.max_rel))
            .unwrap_or((0, &self.stats[0]));
        match &s.worst {
            None => "no cases".into(),
            Some((index, case)) => {
                let params: Vec<String> = self
                    .parameter_names
                    .iter()
                    .zip(&case.parameters)
                    .map(|(n, v)| format!("{n} = {v:e}"))
                    .collect();
                let base: Vec<String> = self
                    .base_names
                    .iter()
                    .zip(case.base.to_array())
                    .map(|(n, v)| format!("{n} = {v:e}"))
                    .collect();
                format!(
                    "worst {} (rel {:.3e}, abs {:.3e}) at case {index} of seed {:#x}:\n  q = {:?}\n  qd = {:?}\n  base: {}\n  params: {}",
                    OUTPUTS[k],
                    s.max_rel,
                    s.max_abs,
                    self.seed,
                    case.q,
                    case.qd,
                    base.join(", "),
                    params.join(", ")
                )
            }
        }
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} vs {}: {} cases, seed {:#x}",
            self.pair.0, self.pair.1, self.cases, self.seed
        )?;
        writeln!(f, "  output    max abs      max rel")?;
        for (name, s) in OUTPUTS.iter().zip(&self.stats) {
            writeln!(f, "  {name:<6} {:>11.3e}  {:>11.3e}", s.max_abs, s.max_rel)?;
        }
        Ok(())
    }
}

/// The result of [`compare_load_generalized_force`]: the largest relative difference of `Q` and
/// the case where it occurred.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadComparison {
    pub cases: usize,
    /// Largest `max_i |Q_a,i − Q_b,i| / max_i |Q_b,i|` over the cases.
    pub max_rel: f64,
    /// The worst case: its index, parameters, `q`, base angles and loads.
    pub worst: String,
}

/// Compares the generalized force of end loads, [`Dynamics::load_generalized_force`], of
/// `candidate` against `reference` over `cases` random cases (seed `seed`): random parameters
/// (or the defaults, for fixed-mode backends, when `random_parameters` is false), random `q` and
/// base motion ([`random_case`]) and loads uniform in [−5, 5] N, N m per component. The relative
/// error of a case is judged against the largest `|Q_i|` of the reference.
pub fn compare_load_generalized_force(
    model: &Model,
    candidate: &mut BackendFactory<'_>,
    reference: &mut BackendFactory<'_>,
    cases: usize,
    seed: u64,
    random_parameters: bool,
) -> Result<LoadComparison, CompareError> {
    let n = model.dof();
    let points = model.load_points.len();
    let mut rng = rng(seed);
    let mut out = LoadComparison {
        cases,
        max_rel: 0.0,
        worst: String::new(),
    };
    for index in 0..cases {
        let mut case = random_case(model, &mut rng);
        if !random_parameters {
            case.parameters = model.default_values();
        }
        let load: Vec<f64> = (0..6 * points)
            .map(|_| rng.random_range(-5.0..5.0))
            .collect();
        let mut a =
            candidate(&case.parameters).map_err(|e| CompareError::backend("candidate", e))?;
        let mut b =
            reference(&case.parameters).map_err(|e| CompareError::backend("reference", e))?;
        if a.load_point_count() != points || b.load_point_count() != points {
            return Err(CompareError::LoadPoints {
                candidate: a.load_point_count(),
                reference: b.load_point_count(),
                model: points,
            });
        }
        let (mut qa, mut qb) = (vec![0.0; n], vec![0.0; n]);
        a.load_generalized_force(&case.q, &case.base, &load, &mut qa);
        b.load_generalized_force(&case.q, &case.base, &load, &mut qb);
        let scale = qb.iter().fold(f64::MIN_POSITIVE, |m, x| m.max(x.abs()));
        let diff = qa.iter().zip(&qb).fold(0.0f64, |m, (x, y)| {
            let d = (x - y).abs();
            if d.is_nan() { f64::INFINITY } else { m.max(d) }
        });
        let rel = diff / scale;
        if index == 0 || rel > out.max_rel {
            out.max_rel = rel;
            out.worst = format!(
                "case {index}: parameters {:?}, q {:?}, base angles {:?}, load {load:?}: Q {qa:?} vs {qb:?}",
                case.parameters, case.q, case.base.angles
            );
        }
    }
    Ok(out)
}

/// Names of the 15 base inputs for `model` (its `base.angles` names, `<name>_dot`, `<name>_ddot`,
/// then `v_a_x … a_a_z`).
pub fn base_input_names(model: &Model) -> Vec<String> {
    let a = &model.base.angles;
    let mut names: Vec<String> = a.to_vec();
    names.extend(a.iter().map(|n| format!("{n}_dot")));
    names.extend(a.iter().map(|n| format!("{n}_ddot")));
    for v in ["v_a", "a_a"] {
        names.extend(["x", "y", "z"].iter().map(|c| format!("{v}_{c}")));
    }
    names
}

/// Compares backend `candidate` against backend `reference` over `cases` random cases
/// ([`random_case`], seed `seed`), a fresh pair of backends per case (the parameters change).
///
/// Relative error of an entry: `|a − b| / max(|b|, scale)` with `b` the reference and the scale
/// per output and case:
/// - `J`: the largest `|J_ij|` (a structural or cancelling zero is judged against the matrix);
/// - `f`: the largest `|f_i|`;
/// - `K`: `|K|` (a sum of non-negative terms, no cancellation);
/// - `U`: `g Σ m_i |r_i − o_root(i)|`, the size its terms could have (the sum of heights cancels);
///
/// each floored at `f64::MIN_POSITIVE`.
pub fn compare_backends(
    model: &Model,
    names: (&str, &str),
    candidate: &mut BackendFactory<'_>,
    reference: &mut BackendFactory<'_>,
    cases: usize,
    seed: u64,
) -> Result<Comparison, CompareError> {
    compare(model, names, candidate, reference, cases, seed, true)
}

/// As [`compare_backends`], with the parameters at the model's defaults in every case (random
/// states and base motion only): the comparison for fixed-mode backends.
pub fn compare_backends_at_defaults(
    model: &Model,
    names: (&str, &str),
    candidate: &mut BackendFactory<'_>,
    reference: &mut BackendFactory<'_>,
    cases: usize,
    seed: u64,
) -> Result<Comparison, CompareError> {
    compare(model, names, candidate, reference, cases, seed, false)
}

fn compare(
    model: &Model,
    names: (&str, &str),
    candidate: &mut BackendFactory<'_>,
    reference: &mut BackendFactory<'_>,
    cases: usize,
    seed: u64,
    random_parameters: bool,
) -> Result<Comparison, CompareError> {
    let n = model.dof();
    let defaults = model.default_values();
    let mut rng = rng(seed);
    let mut stats: [ErrorStats; 4] = Default::default();
    let (mut ja, mut jb) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    let (mut fa, mut fb) = (DVector::zeros(n), DVector::zeros(n));
    let mut poses = vec![BodyPose::default(); n];
    for index in 0..cases {
        let mut case = random_case(model, &mut rng);
        if !random_parameters {
            case.parameters.clone_from(&defaults);
        }
        let mut a = candidate(&case.parameters).map_err(|e| CompareError::backend(names.0, e))?;
        let mut b = reference(&case.parameters).map_err(|e| CompareError::backend(names.1, e))?;
        if a.dof() != n || b.dof() != n {
            return Err(CompareError::Coordinates {
                candidate: a.dof(),
                reference: b.dof(),
                model: n,
            });
        }
        a.mass_matrix_and_bias(&case.q, &case.qd, &case.base, &mut ja, &mut fa);
        b.mass_matrix_and_bias(&case.q, &case.qd, &case.base, &mut jb, &mut fb);
        let ea = a.energies(&case.q, &case.qd, &case.base);
        let eb = b.energies(&case.q, &case.qd, &case.base);
        let u_scale = potential_scale(model, &case, &mut poses)?;
        let floor = f64::MIN_POSITIVE;
        let scale_j = jb.amax().max(floor);
        let scale_f = fb.amax().max(floor);
        let outputs: [(&[f64], &[f64], f64); 4] = [
            (ja.as_slice(), jb.as_slice(), scale_j),
            (fa.as_slice(), fb.as_slice(), scale_f),
            (&[ea.kinetic], &[eb.kinetic], eb.kinetic.abs().max(floor)),
            (&[ea.potential], &[eb.potential], u_scale.max(floor)),
        ];
        for (s, (xa, xb, scale)) in stats.iter_mut().zip(outputs) {
            for (x, y) in xa.iter().zip(xb) {
                let abs = (x - y).abs();
                // NaN counts as infinitely wrong
                let abs = if abs.is_nan() { f64::INFINITY } else { abs };
                let rel = abs / y.abs().max(scale);
                s.max_abs = s.max_abs.max(abs);
                if s.worst.is_none() || rel > s.max_rel {
                    s.max_rel = rel;
                    s.worst = Some((index, case.clone()));
                }
            }
        }
    }
    Ok(Comparison {
        pair: (names.0.to_string(), names.1.to_string()),
        cases,
        seed,
        stats,
        parameter_names: model.parameters.iter().map(|p| p.name.clone()).collect(),
        base_names: base_input_names(model),
    })
}

/// `g Σ m_i |r_i − o_root(i)|`: the scale of the potential energy's terms at a case.
fn potential_scale(model: &Model, case: &Case, poses: &mut [BodyPose]) -> Result<f64, InputError> {
    let mechanism = model.mechanism(&case.parameters)?;
    forward_kinematics(&mechanism, &case.q, &case.base.angles, poses);
    let mut sum = 0.0;
    for (i, body) in mechanism.bodies.iter().enumerate() {
        let mut root = i;
        while let Some(p) = mechanism.bodies[root].parent {
            root = p;
        }
        let root_origin = poses[root].position;
        let com = poses[i].position + poses[i].orientation * body.com;
        sum += body.mass * (com - root_origin).norm();
    }
    Ok(mechanism.gravity.abs() * sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
name = "mixed"
[parameters]
m = 1.0
Ixx = 0.01
Iyy = 0.012
Ixy = 0.001
g = 9.81
spare = 3.0
[base]
gravity = "g"
[[bodies]]
name = "b"
parent = "base"
mass = "m"
inertia = { xx = "Ixx", yy = "Iyy", zz = 0.015, xy = "Ixy" }
joint = { coordinate = "q", axis = "z" }
"#;

    /// Drawn parameters are physical, respect literal entries (zz = 0.015 stays, so only inertias
    /// compatible with it are drawn), leave unused parameters at their defaults, and vary.
    #[test]
    fn random_parameters_are_physical_and_vary() {
        let model = Model::from_toml_str(TEXT, "mixed.toml").unwrap();
        let mut rng = rng(1);
        let spare = model.parameter_index("spare").unwrap();
        let mut distinct = 0;
        for _ in 0..200 {
            let v = random_parameters(&model, &mut rng);
            let mechanism = model.mechanism(&v).expect("physical");
            assert_eq!(mechanism.bodies[0].inertia[(2, 2)], 0.015);
            assert_eq!(v[spare], 3.0);
            if v != model.default_values() {
                distinct += 1;
            }
        }
        assert!(
            distinct > 190,
            "only {distinct} of 200 draws differ from the defaults"
        );
    }

    #[test]
    fn random_inertias_are_physical() {
        let mut rng = rng(2);
        for shrink in [0.0, 0.5, 1.0] {
            for _ in 0..500 {
                assert!(inertia_is_physical(&random_inertia(&mut rng, shrink)));
            }
        }
    }
}
