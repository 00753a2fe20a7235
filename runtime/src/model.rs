//! Model files (`models/*.toml`): parsing, validation, and the numeric tree they describe.
//!
//! The format is documented in `docs/model-format.md`. A [`Model`] keeps every numeric field
//! symbolic ([`Scalar`]: a literal or a parameter), so that one file serves the parametric code,
//! the fixed code and Newton-Euler at any parameter values; [`Model::mechanism`] and
//! [`Model::drivetrain`] resolve it to numbers and check the physics.
//!
//! Architecture invariant: this module shares no code with the Python deriver; the two parse the
//! same format independently and the tests hold them to the same answers.

use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use sha2::{Digest, Sha256};
use toml::{Table, Value};

/// A bad model file: names the file, the field, the value and the reason.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {field} = {value}: {reason}")]
pub struct ModelError {
    /// The model file as given.
    pub file: String,
    /// Field path, e.g. `bodies[2].mass`.
    pub field: String,
    /// The offending value as written (or resolved), e.g. `-0.8 (parameter m2)`.
    pub value: String,
    /// Why it is refused.
    pub reason: String,
}

/// A numeric field of a model: a literal (folded into generated code) or a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scalar {
    /// A number written in the file.
    Literal(f64),
    /// Index into [`Model::parameters`].
    Parameter(usize),
}

/// A named parameter with its default value.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub default: f64,
}

/// The base body 0 and its prescribed motion.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseSpec {
    /// Axes (0 = x, 1 = y, 2 = z) of `ᴳT⁰ = R_{s1}(a1) R_{s2}(a2) R_{s3}(a3)`, (2.11).
    pub sequence: [usize; 3],
    /// Names of `a1, a2, a3` (the thesis: δ, ψ, γ).
    pub angles: [String; 3],
    /// `g`, m/s².
    pub gravity: Scalar,
}

/// One body of the tree, as written (symbolic).
#[derive(Clone, Debug, PartialEq)]
pub struct BodySpec {
    pub name: String,
    /// `None` for a child of the base, else the index of a body listed earlier.
    pub parent: Option<usize>,
    /// A massless frame has mass, centre of mass and inertia all zero.
    pub massless: bool,
    pub mass: Scalar,
    /// Centre of mass in the body frame.
    pub com: [Scalar; 3],
    /// Inertia about the centre of mass, body frame: `xx, yy, zz, xy, xz, yz`.
    pub inertia: [Scalar; 6],
    /// The joint coordinate's name.
    pub coordinate: String,
    /// Unit joint axis (parent and child frame components alike).
    pub axis: [f64; 3],
    /// Joint point in parent-frame components.
    pub origin: [Scalar; 3],
}

/// A DC motor, (2.59)-(2.69), (2.142)-(2.145).
#[derive(Clone, Debug, PartialEq)]
pub struct MotorSpec {
    pub name: String,
    pub joint: usize,
    pub resistance: Scalar,
    pub inductance: Scalar,
    pub torque_constant: Scalar,
    pub back_emf_constant: Scalar,
    pub current_limit: Option<Scalar>,
    pub voltage_limit: Option<Scalar>,
}

/// A flexible gear with damping and backlash, (2.74)-(2.93).
#[derive(Clone, Debug, PartialEq)]
pub struct GearSpec {
    pub name: String,
    pub rotor: usize,
    pub load: usize,
    pub ratio: Scalar,
    pub stiffness: Scalar,
    pub damping: Scalar,
    pub backlash: Scalar,
}

/// Viscous and dry friction on one joint, (2.94)-(2.106).
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionSpec {
    pub joint: usize,
    pub viscous: Scalar,
    pub dynamic: Scalar,
    pub static_max: Scalar,
    pub stick_velocity: Option<Scalar>,
    pub numerical_damping: Scalar,
}

/// An elastic joint, flexible-manipulator paper (4.5).
#[derive(Clone, Debug, PartialEq)]
pub struct SpringSpec {
    pub joint: usize,
    pub stiffness: Scalar,
    pub rest: Scalar,
}

/// A parsed and validated model file.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub description: String,
    /// Derivation route asked of the deriver: `lagrange`, `newton-euler` or `auto`.
    pub strategy: String,
    /// The file as given (used in every error message).
    pub source: PathBuf,
    /// Hex SHA-256 of the file's bytes (the generated code records it).
    pub sha256: String,
    pub parameters: Vec<Parameter>,
    pub base: BaseSpec,
    pub bodies: Vec<BodySpec>,
    pub motors: Vec<MotorSpec>,
    pub gears: Vec<GearSpec>,
    pub friction: Vec<FrictionSpec>,
    pub springs: Vec<SpringSpec>,
}

/// A rigid body with numbers: the numeric tree that Newton-Euler walks.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBody {
    pub name: String,
    pub parent: Option<usize>,
    /// Unit joint axis.
    pub axis: Vector3<f64>,
    /// Joint point in the parent frame, m.
    pub origin: Vector3<f64>,
    /// kg (0 for a massless frame).
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass in the body frame, kg m².
    pub inertia: Matrix3<f64>,
}

/// The mechanism at given parameter values.
#[derive(Clone, Debug, PartialEq)]
pub struct Mechanism {
    pub gravity: f64,
    pub base_sequence: [usize; 3],
    pub bodies: Vec<RigidBody>,
}

/// DC motor with numbers; see [`MotorSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct Motor {
    pub name: String,
    /// Coordinate index of the rotor.
    pub joint: usize,
    /// `R`, Ω.
    pub resistance: f64,
    /// `L`, H.
    pub inductance: f64,
    /// `k_torque`, N m/A (2.59).
    pub torque_constant: f64,
    /// `k_fcm`, V s/rad (2.61).
    pub back_emf_constant: f64,
    /// `i_L`, A (2.63); `None`: no limiter.
    pub current_limit: Option<f64>,
    /// `u_max`, V (2.142); `None`: no saturation.
    pub voltage_limit: Option<f64>,
}

/// Gear with numbers; see [`GearSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct Gear {
    pub name: String,
    pub rotor: usize,
    pub load: usize,
    /// `N = θ_rotor / θ_load` (2.74).
    pub ratio: f64,
    /// `k_s`, N m/rad (2.77).
    pub stiffness: f64,
    /// `c_s`, N m s/rad (2.77).
    pub damping: f64,
    /// `η`, rad (2.81).
    pub backlash: f64,
}

/// Friction on one joint with numbers; see [`FrictionSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct JointFriction {
    pub joint: usize,
    /// `c`, N m s/rad (2.94).
    pub viscous: f64,
    /// `T_din`, N m (2.98).
    pub dynamic: f64,
    /// `T_max`, N m (2.99); 0: no dry friction.
    pub static_max: f64,
    /// `ω_min`, rad/s (section 2.4.4); 0 when the joint has no dry friction.
    pub stick_velocity: f64,
    /// `μ` (2.104).
    pub numerical_damping: f64,
}

/// Elastic joint with numbers; see [`SpringSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct Spring {
    pub joint: usize,
    /// `k`, N m/rad.
    pub stiffness: f64,
    /// rad.
    pub rest: f64,
}

/// The drivetrain at given parameter values.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drivetrain {
    pub motors: Vec<Motor>,
    pub gears: Vec<Gear>,
    pub friction: Vec<JointFriction>,
    pub springs: Vec<Spring>,
}

const DEFAULT_NUMERICAL_DAMPING: f64 = 0.5;
const TRIANGLE_SLACK: f64 = 1e-9;

impl Model {
    /// Reads, parses and validates a model file (parameters at their defaults).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| ModelError {
            file: path.display().to_string(),
            field: "(file)".into(),
            value: "-".into(),
            reason: format!("cannot read: {e}"),
        })?;
        let text = String::from_utf8(bytes).map_err(|_| ModelError {
            file: path.display().to_string(),
            field: "(file)".into(),
            value: "-".into(),
            reason: "not UTF-8 text".into(),
        })?;
        Model::from_toml_str(&text, path)
    }

    /// Parses and validates model text; `path` is used in messages and recorded as the source.
    pub fn from_toml_str(text: &str, path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let table: Table = text.parse().map_err(|e: toml::de::Error| ModelError {
            file: file.clone(),
            field: "(syntax)".into(),
            value: "-".into(),
            reason: e.to_string().trim().replace('\n', " "),
        })?;
        let mut p = Parser { file: file.clone() };
        let mut model = p.model(table)?;
        model.source = path.to_path_buf();
        model.sha256 = sha256_hex(text.as_bytes());
        let values = model.default_values();
        model.mechanism(&values)?;
        model.drivetrain(&values)?;
        Ok(model)
    }

    /// Number of generalized coordinates.
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// Coordinate names in state order.
    pub fn coordinates(&self) -> Vec<&str> {
        self.bodies.iter().map(|b| b.coordinate.as_str()).collect()
    }

    /// Index of a coordinate by name.
    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.coordinate == name)
    }

    /// Index of a parameter by name.
    pub fn parameter_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    /// Default values of all parameters, in file order.
    pub fn default_values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }

    /// Indices of the parameters that the mechanism (base and bodies) uses, in file order: the
    /// inputs of the parametric generated code.
    pub fn mechanism_parameters(&self) -> Vec<usize> {
        let mut used = vec![false; self.parameters.len()];
        let mut mark = |s: &Scalar| {
            if let Scalar::Parameter(i) = s {
                used[*i] = true;
            }
        };
        mark(&self.base.gravity);
        for b in &self.bodies {
            if !b.massless {
                mark(&b.mass);
                b.com.iter().for_each(&mut mark);
                b.inertia.iter().for_each(&mut mark);
            }
            b.origin.iter().for_each(&mut mark);
        }
        (0..used.len()).filter(|&i| used[i]).collect()
    }

    /// Changes a parameter's default (a scenario override) and re-validates the model.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), ModelError> {
        let file = self.source.display().to_string();
        let Some(i) = self.parameter_index(name) else {
            return Err(ModelError {
                file,
                field: format!("parameters.{name}"),
                value: format!("{value}"),
                reason: "no parameter of that name in the model".into(),
            });
        };
        if !value.is_finite() {
            return Err(ModelError {
                file,
                field: format!("parameters.{name}"),
                value: format!("{value}"),
                reason: "must be finite".into(),
            });
        }
        self.parameters[i].default = value;
        let values = self.default_values();
        self.mechanism(&values)?;
        self.drivetrain(&values)?;
        Ok(())
    }

    fn value(&self, s: &Scalar, values: &[f64]) -> f64 {
        match *s {
            Scalar::Literal(x) => x,
            Scalar::Parameter(i) => values[i],
        }
    }

    fn describe(&self, s: &Scalar, values: &[f64]) -> String {
        match *s {
            Scalar::Literal(x) => format!("{x}"),
            Scalar::Parameter(i) => {
                format!("{} (parameter {})", values[i], self.parameters[i].name)
            }
        }
    }

    fn err(&self, field: String, value: String, reason: &str) -> ModelError {
        ModelError {
            file: self.source.display().to_string(),
            field,
            value,
            reason: reason.into(),
        }
    }

    /// The numeric tree at parameter values `values` (one per [`Model::parameters`]), checked:
    /// masses > 0, inertias positive definite and obeying the triangle inequality, finite numbers.
    pub fn mechanism(&self, values: &[f64]) -> Result<Mechanism, ModelError> {
        assert_eq!(
            values.len(),
            self.parameters.len(),
            "one value per parameter"
        );
        let gravity = self.value(&self.base.gravity, values);
        if !gravity.is_finite() {
            return Err(self.err(
                "base.gravity".into(),
                self.describe(&self.base.gravity, values),
                "must be finite",
            ));
        }
        let mut bodies = Vec::with_capacity(self.bodies.len());
        for (k, b) in self.bodies.iter().enumerate() {
            let vec3 = |v: &[Scalar; 3], what: &str| -> Result<Vector3<f64>, ModelError> {
                let x = Vector3::from_fn(|i, _| self.value(&v[i], values));
                if x.iter().all(|c| c.is_finite()) {
                    Ok(x)
                } else {
                    let shown: Vec<String> = v.iter().map(|s| self.describe(s, values)).collect();
                    Err(self.err(
                        format!("bodies[{k}].{what}"),
                        format!("[{}]", shown.join(", ")),
                        "must be finite",
                    ))
                }
            };
            let origin = vec3(&b.origin, "joint.origin")?;
            let (mass, com, inertia) = if b.massless {
                (0.0, Vector3::zeros(), Matrix3::zeros())
            } else {
                let mass = self.value(&b.mass, values);
                if !(mass > 0.0 && mass.is_finite()) {
                    return Err(self.err(
                        format!("bodies[{k}].mass"),
                        self.describe(&b.mass, values),
                        "mass must be > 0 and finite",
                    ));
                }
                let com = vec3(&b.com, "com")?;
                let [xx, yy, zz, xy, xz, yz] = b.inertia.map(|s| self.value(&s, values));
                let inertia = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
                let shown = || {
                    let names = ["xx", "yy", "zz", "xy", "xz", "yz"];
                    let parts: Vec<String> = names
                        .iter()
                        .zip(&b.inertia)
                        .map(|(n, s)| format!("{n} = {}", self.describe(s, values)))
                        .collect();
                    format!("{{ {} }}", parts.join(", "))
                };
                if !inertia.iter().all(|c| c.is_finite()) {
                    return Err(self.err(
                        format!("bodies[{k}].inertia"),
                        shown(),
                        "must be finite",
                    ));
                }
                let mut moments = SymmetricEigen::new(inertia).eigenvalues;
                moments.as_mut_slice().sort_by(f64::total_cmp);
                if moments[0] <= 0.0 {
                    return Err(self.err(
                        format!("bodies[{k}].inertia"),
                        shown(),
                        &format!(
                            "not positive definite (principal moments {:.6e}, {:.6e}, {:.6e})",
                            moments[0], moments[1], moments[2]
                        ),
                    ));
                }
                if moments[0] + moments[1] < moments[2] * (1.0 - TRIANGLE_SLACK) {
                    return Err(self.err(
                        format!("bodies[{k}].inertia"),
                        shown(),
                        &format!(
                            "principal moments {:.6e}, {:.6e}, {:.6e} violate the triangle inequality I_a + I_b >= I_c",
                            moments[0], moments[1], moments[2]
                        ),
                    ));
                }
                (mass, com, inertia)
            };
            bodies.push(RigidBody {
                name: b.name.clone(),
                parent: b.parent,
                axis: Vector3::from(b.axis),
                origin,
                mass,
                com,
                inertia,
            });
        }
        Ok(Mechanism {
            gravity,
            base_sequence: self.base.sequence,
            bodies,
        })
    }

    /// The drivetrain at parameter values `values`, checked (R, L > 0, ω_min > 0, …).
    pub fn drivetrain(&self, values: &[f64]) -> Result<Drivetrain, ModelError> {
        // value, check `ok`, or an error naming the field
        let get = |s: &Scalar,
                   field: String,
                   ok: fn(f64) -> bool,
                   reason: &str|
         -> Result<f64, ModelError> {
            let x = self.value(s, values);
            if x.is_finite() && ok(x) {
                Ok(x)
            } else {
                Err(self.err(field, self.describe(s, values), reason))
            }
        };
        let positive: fn(f64) -> bool = |x| x > 0.0;
        let non_negative: fn(f64) -> bool = |x| x >= 0.0;
        let any: fn(f64) -> bool = |_| true;
        let mut out = Drivetrain::default();
        for (k, m) in self.motors.iter().enumerate() {
            let f = |n: &str| format!("motors[{k}].{n}");
            let opt = |s: &Option<Scalar>, n: &str| -> Result<Option<f64>, ModelError> {
                s.as_ref()
                    .map(|s| get(s, f(n), positive, "must be > 0"))
                    .transpose()
            };
            out.motors.push(Motor {
                name: m.name.clone(),
                joint: m.joint,
                resistance: get(
                    &m.resistance,
                    f("resistance"),
                    positive,
                    "resistance R must be > 0",
                )?,
                inductance: get(
                    &m.inductance,
                    f("inductance"),
                    positive,
                    "inductance L must be > 0",
                )?,
                torque_constant: get(
                    &m.torque_constant,
                    f("torque_constant"),
                    positive,
                    "must be > 0",
                )?,
                back_emf_constant: get(
                    &m.back_emf_constant,
                    f("back_emf_constant"),
                    non_negative,
                    "must be >= 0",
                )?,
                current_limit: opt(&m.current_limit, "current_limit")?,
                voltage_limit: opt(&m.voltage_limit, "voltage_limit")?,
            });
        }
        for (k, g) in self.gears.iter().enumerate() {
            let f = |n: &str| format!("gears[{k}].{n}");
            out.gears.push(Gear {
                name: g.name.clone(),
                rotor: g.rotor,
                load: g.load,
                ratio: get(&g.ratio, f("ratio"), |x| x != 0.0, "ratio N must not be 0")?,
                stiffness: get(
                    &g.stiffness,
                    f("stiffness"),
                    positive,
                    "stiffness k_s must be > 0",
                )?,
                damping: get(
                    &g.damping,
                    f("damping"),
                    non_negative,
                    "damping c_s must be >= 0",
                )?,
                backlash: get(
                    &g.backlash,
                    f("backlash"),
                    non_negative,
                    "backlash eta must be >= 0",
                )?,
            });
        }
        for (k, fr) in self.friction.iter().enumerate() {
            let f = |n: &str| format!("friction[{k}].{n}");
            let viscous = get(&fr.viscous, f("viscous"), non_negative, "must be >= 0")?;
            let dynamic = get(&fr.dynamic, f("dynamic"), non_negative, "must be >= 0")?;
            let static_max = get(
                &fr.static_max,
                f("static_max"),
                non_negative,
                "must be >= 0",
            )?;
            let numerical_damping = get(
                &fr.numerical_damping,
                f("numerical_damping"),
                positive,
                "mu must be > 0",
            )?;
            if static_max < dynamic {
                return Err(self.err(
                    f("static_max"),
                    self.describe(&fr.static_max, values),
                    &format!("must be >= dynamic ({dynamic})"),
                ));
            }
            if dynamic > 0.0 && static_max == 0.0 {
                return Err(self.err(
                    f("static_max"),
                    "0".into(),
                    "dry friction (dynamic > 0) needs static_max > 0",
                ));
            }
            let stick_velocity = match (&fr.stick_velocity, static_max > 0.0) {
                (Some(s), _) => get(
                    s,
                    f("stick_velocity"),
                    positive,
                    "stick velocity omega_min must be > 0",
                )?,
                (None, true) => {
                    return Err(self.err(
                        f("stick_velocity"),
                        "(missing)".into(),
                        "required when static_max > 0",
                    ));
                }
                (None, false) => 0.0,
            };
            out.friction.push(JointFriction {
                joint: fr.joint,
                viscous,
                dynamic,
                static_max,
                stick_velocity,
                numerical_damping,
            });
        }
        for (k, s) in self.springs.iter().enumerate() {
            let f = |n: &str| format!("springs[{k}].{n}");
            out.springs.push(Spring {
                joint: s.joint,
                stiffness: get(
                    &s.stiffness,
                    f("stiffness"),
                    non_negative,
                    "stiffness must be >= 0",
                )?,
                rest: get(&s.rest, f("rest"), any, "must be finite")?,
            });
        }
        Ok(out)
    }
}

/// Hex SHA-256 of bytes (the model hash recorded in the IR and the generated code).
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

// ---------------------------------------------------------------------------------------------
// Parsing: TOML values to specs, every unknown key and wrong type an error with its path.

struct Parser {
    file: String,
}

/// The keys of one TOML table, taken one by one; leftovers are unknown fields.
struct Fields {
    path: String,
    table: Table,
}

fn show(v: &Value) -> String {
    match v {
        Value::String(s) => format!("{s:?}"),
        other => other.to_string(),
    }
}

impl Parser {
    fn err(
        &self,
        field: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> ModelError {
        ModelError {
            file: self.file.clone(),
            field: field.into(),
            value: value.into(),
            reason: reason.into(),
        }
    }

    fn fields(&self, path: &str, v: Value) -> Result<Fields, ModelError> {
        match v {
            Value::Table(table) => Ok(Fields {
                path: path.into(),
                table,
            }),
            other => Err(self.err(path, show(&other), "expected a table")),
        }
    }

    /// Refuses any key not in `allowed` before the fields are read, so that a typo is reported
    /// as an unknown field rather than as a missing one.
    fn known(&self, f: &Fields, allowed: &[&str]) -> Result<(), ModelError> {
        if let Some((k, v)) = f.table.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
            return Err(self.err(
                Self::path(f, k),
                show(v),
                format!(
                    "unknown field (expected one of: {}; see docs/model-format.md)",
                    allowed.join(", ")
                ),
            ));
        }
        Ok(())
    }

    fn finish(&self, f: Fields) -> Result<(), ModelError> {
        if let Some((k, v)) = f.table.into_iter().next() {
            let field = if f.path.is_empty() {
                k
            } else {
                format!("{}.{k}", f.path)
            };
            return Err(self.err(field, show(&v), "unknown field (see docs/model-format.md)"));
        }
        Ok(())
    }

    fn path(f: &Fields, key: &str) -> String {
        if f.path.is_empty() {
            key.into()
        } else {
            format!("{}.{key}", f.path)
        }
    }

    fn required(&self, f: &mut Fields, key: &str) -> Result<Value, ModelError> {
        f.table
            .remove(key)
            .ok_or_else(|| self.err(Self::path(f, key), "(missing)", "required field"))
    }

    fn string(&self, f: &mut Fields, key: &str) -> Result<Option<String>, ModelError> {
        match f.table.remove(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(self.err(Self::path(f, key), show(&other), "expected a string")),
        }
    }

    fn required_string(&self, f: &mut Fields, key: &str) -> Result<String, ModelError> {
        self.string(f, key)?
            .ok_or_else(|| self.err(Self::path(f, key), "(missing)", "required field"))
    }

    fn scalar_value(
        &self,
        path: &str,
        v: Value,
        params: &[Parameter],
    ) -> Result<Scalar, ModelError> {
        match v {
            Value::Float(x) if x.is_finite() => Ok(Scalar::Literal(x)),
            Value::Float(x) => Err(self.err(path, format!("{x}"), "must be finite")),
            Value::Integer(i) => Ok(Scalar::Literal(i as f64)),
            Value::String(name) => params
                .iter()
                .position(|p| p.name == name)
                .map(Scalar::Parameter)
                .ok_or_else(|| {
                    self.err(
                        path,
                        format!("{name:?}"),
                        "no parameter of that name in [parameters]",
                    )
                }),
            other => Err(self.err(path, show(&other), "expected a number or a parameter name")),
        }
    }

    fn scalar(
        &self,
        f: &mut Fields,
        key: &str,
        params: &[Parameter],
    ) -> Result<Option<Scalar>, ModelError> {
        let path = Self::path(f, key);
        f.table
            .remove(key)
            .map(|v| self.scalar_value(&path, v, params))
            .transpose()
    }

    fn required_scalar(
        &self,
        f: &mut Fields,
        key: &str,
        params: &[Parameter],
    ) -> Result<Scalar, ModelError> {
        let path = Self::path(f, key);
        let v = self.required(f, key)?;
        self.scalar_value(&path, v, params)
    }

    fn vec3(
        &self,
        f: &mut Fields,
        key: &str,
        params: &[Parameter],
    ) -> Result<Option<[Scalar; 3]>, ModelError> {
        let path = Self::path(f, key);
        match f.table.remove(key) {
            None => Ok(None),
            Some(Value::Array(items)) if items.len() == 3 => {
                let mut out = [Scalar::Literal(0.0); 3];
                for (i, v) in items.into_iter().enumerate() {
                    out[i] = self.scalar_value(&format!("{path}[{i}]"), v, params)?;
                }
                Ok(Some(out))
            }
            Some(other) => Err(self.err(
                path,
                show(&other),
                "expected an array of 3 numbers or parameter names",
            )),
        }
    }

    fn coordinate(
        &self,
        f: &mut Fields,
        key: &str,
        coordinates: &[String],
    ) -> Result<usize, ModelError> {
        let path = Self::path(f, key);
        let name = self.required_string(f, key)?;
        coordinates.iter().position(|c| *c == name).ok_or_else(|| {
            self.err(
                path,
                format!("{name:?}"),
                format!(
                    "no joint coordinate of that name (coordinates: {})",
                    coordinates.join(", ")
                ),
            )
        })
    }

    fn array_of_tables(
        &self,
        top: &mut Fields,
        key: &str,
    ) -> Result<Vec<(String, Fields)>, ModelError> {
        match top.table.remove(key) {
            None => Ok(Vec::new()),
            Some(Value::Array(items)) => items
                .into_iter()
                .enumerate()
                .map(|(i, v)| {
                    let path = format!("{key}[{i}]");
                    self.fields(&path, v).map(|f| (path, f))
                })
                .collect(),
            Some(other) => {
                Err(self.err(key, show(&other), "expected an array of tables ([[...]])"))
            }
        }
    }

    fn model(&mut self, table: Table) -> Result<Model, ModelError> {
        let mut top = Fields {
            path: String::new(),
            table,
        };
        self.known(
            &top,
            &[
                "name",
                "description",
                "strategy",
                "parameters",
                "base",
                "bodies",
                "motors",
                "gears",
                "friction",
                "springs",
            ],
        )?;
        let name = self.required_string(&mut top, "name")?;
        let valid_name = name.chars().next().is_some_and(|c| c.is_ascii_lowercase())
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if !valid_name {
            return Err(self.err(
                "name",
                format!("{name:?}"),
                "must match [a-z][a-z0-9_]* (it names a Rust module)",
            ));
        }
        let description = self.string(&mut top, "description")?.unwrap_or_default();
        let strategy = self
            .string(&mut top, "strategy")?
            .unwrap_or_else(|| "auto".into());
        if !["lagrange", "newton-euler", "auto"].contains(&strategy.as_str()) {
            return Err(self.err(
                "strategy",
                format!("{strategy:?}"),
                "must be \"lagrange\", \"newton-euler\" or \"auto\"",
            ));
        }

        // [parameters]
        let mut parameters = Vec::new();
        if let Some(v) = top.table.remove("parameters") {
            let Value::Table(t) = v else {
                return Err(self.err("parameters", show(&v), "expected a table of name = number"));
            };
            for (k, v) in t {
                let field = format!("parameters.{k}");
                let valid = k
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                    && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                if !valid {
                    return Err(self.err(
                        field,
                        show(&v),
                        "parameter names must match [A-Za-z_][A-Za-z0-9_]*",
                    ));
                }
                let default = match v {
                    Value::Float(x) if x.is_finite() => x,
                    Value::Integer(i) => i as f64,
                    other => return Err(self.err(field, show(&other), "expected a finite number")),
                };
                parameters.push(Parameter { name: k, default });
            }
        }

        // [base]
        let base_value = self.required(&mut top, "base")?;
        let mut bf = self.fields("base", base_value)?;
        self.known(&bf, &["sequence", "angles", "gravity"])?;
        let sequence = match bf.table.remove("sequence") {
            None => [0, 2, 1],
            Some(v) => {
                let parsed = match &v {
                    Value::Array(a) if a.len() == 3 => a
                        .iter()
                        .map(|x| match x.as_str() {
                            Some("x") => Some(0),
                            Some("y") => Some(1),
                            Some("z") => Some(2),
                            _ => None,
                        })
                        .collect::<Option<Vec<usize>>>(),
                    _ => None,
                };
                let Some(s) = parsed else {
                    return Err(self.err(
                        "base.sequence",
                        show(&v),
                        "expected 3 axis names out of \"x\", \"y\", \"z\"",
                    ));
                };
                if s[0] == s[1] || s[1] == s[2] {
                    return Err(self.err("base.sequence", show(&v), "adjacent axes must differ"));
                }
                [s[0], s[1], s[2]]
            }
        };
        let angles = match bf.table.remove("angles") {
            None => ["delta".to_string(), "psi".to_string(), "gamma".to_string()],
            Some(v) => match &v {
                Value::Array(a) if a.len() == 3 && a.iter().all(|x| x.is_str()) => {
                    let n: Vec<String> = a
                        .iter()
                        .map(|x| x.as_str().unwrap_or_default().to_string())
                        .collect();
                    [n[0].clone(), n[1].clone(), n[2].clone()]
                }
                _ => return Err(self.err("base.angles", show(&v), "expected 3 names")),
            },
        };
        let gravity = self
            .scalar(&mut bf, "gravity", &parameters)?
            .unwrap_or(Scalar::Literal(9.81));
        self.finish(bf)?;
        let base = BaseSpec {
            sequence,
            angles,
            gravity,
        };

        // [[bodies]]
        let mut bodies: Vec<BodySpec> = Vec::new();
        let raw_bodies = self.array_of_tables(&mut top, "bodies")?;
        if raw_bodies.is_empty() {
            return Err(self.err(
                "bodies",
                "(missing)",
                "at least one [[bodies]] entry is required",
            ));
        }
        for (path, mut f) in raw_bodies {
            self.known(
                &f,
                &[
                    "name", "parent", "massless", "mass", "com", "inertia", "joint",
                ],
            )?;
            let name = self.required_string(&mut f, "name")?;
            if name == "base" || bodies.iter().any(|b| b.name == name) {
                return Err(self.err(
                    format!("{path}.name"),
                    format!("{name:?}"),
                    "body names must be unique and not \"base\"",
                ));
            }
            let parent_name = self.required_string(&mut f, "parent")?;
            let parent = if parent_name == "base" {
                None
            } else {
                Some(
                    bodies
                        .iter()
                        .position(|b| b.name == parent_name)
                        .ok_or_else(|| {
                            self.err(
                                format!("{path}.parent"),
                                format!("{parent_name:?}"),
                                "no body of that name is listed before this one",
                            )
                        })?,
                )
            };
            let massless = match f.table.remove("massless") {
                None => false,
                Some(Value::Boolean(b)) => b,
                Some(other) => {
                    return Err(self.err(
                        format!("{path}.massless"),
                        show(&other),
                        "expected true or false",
                    ));
                }
            };
            let zero = Scalar::Literal(0.0);
            let (mass, com, inertia) = if massless {
                for key in ["mass", "com", "inertia"] {
                    if let Some(v) = f.table.remove(key) {
                        return Err(self.err(
                            format!("{path}.{key}"),
                            show(&v),
                            "a massless body has no mass, com or inertia",
                        ));
                    }
                }
                (zero, [zero; 3], [zero; 6])
            } else {
                let mass = self.required_scalar(&mut f, "mass", &parameters)?;
                let com = self.vec3(&mut f, "com", &parameters)?.unwrap_or([zero; 3]);
                let inertia_value = self.required(&mut f, "inertia")?;
                let mut inf = self.fields(&format!("{path}.inertia"), inertia_value)?;
                self.known(&inf, &["xx", "yy", "zz", "xy", "xz", "yz"])?;
                let mut inertia = [zero; 6];
                for (i, key) in ["xx", "yy", "zz", "xy", "xz", "yz"].iter().enumerate() {
                    inertia[i] = self.scalar(&mut inf, key, &parameters)?.unwrap_or(zero);
                }
                self.finish(inf)?;
                (mass, com, inertia)
            };
            let joint_value = self.required(&mut f, "joint")?;
            let mut jf = self.fields(&format!("{path}.joint"), joint_value)?;
            self.known(&jf, &["coordinate", "axis", "origin"])?;
            let coordinate = self.required_string(&mut jf, "coordinate")?;
            if bodies.iter().any(|b| b.coordinate == coordinate)
                || parameters.iter().any(|p| p.name == coordinate)
            {
                return Err(self.err(
                    format!("{path}.joint.coordinate"),
                    format!("{coordinate:?}"),
                    "coordinate names must be unique and differ from parameter names",
                ));
            }
            let axis_value = self.required(&mut jf, "axis")?;
            let axis = self.axis(&format!("{path}.joint.axis"), axis_value)?;
            let origin = self
                .vec3(&mut jf, "origin", &parameters)?
                .unwrap_or([zero; 3]);
            self.finish(jf)?;
            self.finish(f)?;
            bodies.push(BodySpec {
                name,
                parent,
                massless,
                mass,
                com,
                inertia,
                coordinate,
                axis,
                origin,
            });
        }
        for (k, b) in bodies.iter().enumerate() {
            if b.massless && !bodies.iter().any(|c| c.parent == Some(k)) {
                return Err(self.err(
                    format!("bodies[{k}].massless"),
                    "true",
                    "a massless body must carry at least one child (else its coordinate has no inertia)",
                ));
            }
        }
        let coordinates: Vec<String> = bodies.iter().map(|b| b.coordinate.clone()).collect();

        // drivetrain
        let mut motors = Vec::new();
        for (path, mut f) in self.array_of_tables(&mut top, "motors")? {
            self.known(
                &f,
                &[
                    "name",
                    "joint",
                    "resistance",
                    "inductance",
                    "torque_constant",
                    "back_emf_constant",
                    "current_limit",
                    "voltage_limit",
                ],
            )?;
            let name = self.required_string(&mut f, "name")?;
            if motors.iter().any(|m: &MotorSpec| m.name == name) {
                return Err(self.err(
                    format!("{path}.name"),
                    format!("{name:?}"),
                    "motor names must be unique",
                ));
            }
            let m = MotorSpec {
                name,
                joint: self.coordinate(&mut f, "joint", &coordinates)?,
                resistance: self.required_scalar(&mut f, "resistance", &parameters)?,
                inductance: self.required_scalar(&mut f, "inductance", &parameters)?,
                torque_constant: self.required_scalar(&mut f, "torque_constant", &parameters)?,
                back_emf_constant: self.required_scalar(
                    &mut f,
                    "back_emf_constant",
                    &parameters,
                )?,
                current_limit: self.scalar(&mut f, "current_limit", &parameters)?,
                voltage_limit: self.scalar(&mut f, "voltage_limit", &parameters)?,
            };
            if motors.iter().any(|o: &MotorSpec| o.joint == m.joint) {
                return Err(self.err(
                    format!("{path}.joint"),
                    format!("{:?}", coordinates[m.joint]),
                    "another motor already drives this joint",
                ));
            }
            self.finish(f)?;
            motors.push(m);
        }
        let mut gears = Vec::new();
        for (path, mut f) in self.array_of_tables(&mut top, "gears")? {
            self.known(
                &f,
                &[
                    "name",
                    "rotor",
                    "load",
                    "ratio",
                    "stiffness",
                    "damping",
                    "backlash",
                ],
            )?;
            let name = self.required_string(&mut f, "name")?;
            if gears.iter().any(|g: &GearSpec| g.name == name) {
                return Err(self.err(
                    format!("{path}.name"),
                    format!("{name:?}"),
                    "gear names must be unique",
                ));
            }
            let rotor = self.coordinate(&mut f, "rotor", &coordinates)?;
            let load = self.coordinate(&mut f, "load", &coordinates)?;
            if rotor == load {
                return Err(self.err(
                    format!("{path}.load"),
                    format!("{:?}", coordinates[load]),
                    "load must differ from rotor",
                ));
            }
            let g = GearSpec {
                name,
                rotor,
                load,
                ratio: self.required_scalar(&mut f, "ratio", &parameters)?,
                stiffness: self.required_scalar(&mut f, "stiffness", &parameters)?,
                damping: self
                    .scalar(&mut f, "damping", &parameters)?
                    .unwrap_or(Scalar::Literal(0.0)),
                backlash: self
                    .scalar(&mut f, "backlash", &parameters)?
                    .unwrap_or(Scalar::Literal(0.0)),
            };
            self.finish(f)?;
            gears.push(g);
        }
        let mut friction = Vec::new();
        for (path, mut f) in self.array_of_tables(&mut top, "friction")? {
            self.known(
                &f,
                &[
                    "joint",
                    "viscous",
                    "dynamic",
                    "static_max",
                    "stick_velocity",
                    "numerical_damping",
                ],
            )?;
            let joint = self.coordinate(&mut f, "joint", &coordinates)?;
            if friction.iter().any(|o: &FrictionSpec| o.joint == joint) {
                return Err(self.err(
                    format!("{path}.joint"),
                    format!("{:?}", coordinates[joint]),
                    "at most one [[friction]] entry per joint",
                ));
            }
            let zero = Scalar::Literal(0.0);
            let fr = FrictionSpec {
                joint,
                viscous: self.scalar(&mut f, "viscous", &parameters)?.unwrap_or(zero),
                dynamic: self.scalar(&mut f, "dynamic", &parameters)?.unwrap_or(zero),
                static_max: self
                    .scalar(&mut f, "static_max", &parameters)?
                    .unwrap_or(zero),
                stick_velocity: self.scalar(&mut f, "stick_velocity", &parameters)?,
                numerical_damping: self
                    .scalar(&mut f, "numerical_damping", &parameters)?
                    .unwrap_or(Scalar::Literal(DEFAULT_NUMERICAL_DAMPING)),
            };
            self.finish(f)?;
            friction.push(fr);
        }
        let mut springs = Vec::new();
        for (path, mut f) in self.array_of_tables(&mut top, "springs")? {
            self.known(&f, &["joint", "stiffness", "rest"])?;
            let joint = self.coordinate(&mut f, "joint", &coordinates)?;
            if springs.iter().any(|o: &SpringSpec| o.joint == joint) {
                return Err(self.err(
                    format!("{path}.joint"),
                    format!("{:?}", coordinates[joint]),
                    "at most one [[springs]] entry per joint",
                ));
            }
            let s = SpringSpec {
                joint,
                stiffness: self.required_scalar(&mut f, "stiffness", &parameters)?,
                rest: self
                    .scalar(&mut f, "rest", &parameters)?
                    .unwrap_or(Scalar::Literal(0.0)),
            };
            self.finish(f)?;
            springs.push(s);
        }
        self.finish(top)?;
        Ok(Model {
            name,
            description,
            strategy,
            source: PathBuf::new(),
            sha256: String::new(),
            parameters,
            base,
            bodies,
            motors,
            gears,
            friction,
            springs,
        })
    }

    fn axis(&self, path: &str, v: Value) -> Result<[f64; 3], ModelError> {
        let named = |s: &str| -> Option<[f64; 3]> {
            let (sign, letter) = match s.strip_prefix('-') {
                Some(rest) => (-1.0, rest),
                None => (1.0, s),
            };
            let k = match letter {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                _ => return None,
            };
            let mut a = [0.0; 3];
            a[k] = sign;
            Some(a)
        };
        let raw = match &v {
            Value::String(s) => named(s),
            Value::Array(a) if a.len() == 3 => a
                .iter()
                .map(|x| match x {
                    Value::Float(f) => Some(*f),
                    Value::Integer(i) => Some(*i as f64),
                    _ => None,
                })
                .collect::<Option<Vec<f64>>>()
                .map(|x| [x[0], x[1], x[2]]),
            _ => None,
        };
        let Some(a) = raw else {
            return Err(self.err(
                path,
                show(&v),
                "expected \"x\", \"y\", \"z\" (optionally with -) or 3 literal numbers",
            ));
        };
        let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if !norm.is_finite() {
            return Err(self.err(path, show(&v), "must be finite"));
        }
        if norm < 1e-12 {
            return Err(self.err(path, show(&v), "axis must not be zero"));
        }
        Ok(a.map(|c| c / norm))
    }
}

impl fmt::Display for Scalar {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scalar::Literal(x) => write!(f, "{x}"),
            Scalar::Parameter(i) => write!(f, "parameter #{i}"),
        }
    }
}
